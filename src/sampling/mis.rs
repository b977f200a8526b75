/// Multiple importance sampling heuristics (Veach 1997, ch. 9).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum MisHeuristic {
    /// w_s = p_s / Σ p_i (eq. 9.6): provably close to optimal.
    #[default]
    Balance,
    /// w_s = p_s² / Σ p_i² (eq. 9.11, β = 2).
    Power,
    /// w_s = 1 / (number of strategies that can generate the path).
    Uniform,
}

impl MisHeuristic {
    /// The weight of a strategy with density `pdf_a` against one competing strategy with `pdf_b`.
    #[inline]
    pub fn weight2(self, pdf_a: f32, pdf_b: f32) -> f32 {
        match self {
            MisHeuristic::Balance => {
                if pdf_a + pdf_b > 0.0 {
                    pdf_a / (pdf_a + pdf_b)
                } else {
                    0.0
                }
            }
            MisHeuristic::Power => {
                let (a, b) = (pdf_a * pdf_a, pdf_b * pdf_b);
                if a + b > 0.0 && a.is_finite() && b.is_finite() {
                    a / (a + b)
                } else if pdf_a + pdf_b > 0.0 {
                    // squares overflowed: fall back to the balance weight's limit
                    if pdf_a >= pdf_b {
                        1.0
                    } else {
                        0.0
                    }
                } else {
                    0.0
                }
            }
            MisHeuristic::Uniform => {
                if pdf_a > 0.0 && pdf_b > 0.0 {
                    0.5
                } else if pdf_a > 0.0 {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }

    /// Maps a density ratio r = p_i / p_s to the term it adds to the weight's denominator.
    #[inline]
    pub fn ratio_term(self, r: f64) -> f64 {
        match self {
            MisHeuristic::Balance => r,
            MisHeuristic::Power => r * r,
            MisHeuristic::Uniform => {
                if r > 0.0 {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            MisHeuristic::Balance => "balance",
            MisHeuristic::Power => "power",
            MisHeuristic::Uniform => "uniform",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_strategy_weights_sum_to_one() {
        for h in [
            MisHeuristic::Balance,
            MisHeuristic::Power,
            MisHeuristic::Uniform,
        ] {
            for (a, b) in [(1.0, 2.0), (0.3, 1e-3), (5.0, 5.0), (1e30, 1e-30)] {
                let s = h.weight2(a, b) + h.weight2(b, a);
                assert!((s - 1.0).abs() < 1e-6, "{h:?} {a} {b}: {s}");
            }
            assert_eq!(h.weight2(1.0, 0.0), 1.0);
        }
    }
}
