//! Statistics helpers shared by the renderer's reports and by the tests: running mean and standard error
//! over independent blocks, and rejection accounting of bad samples.

/// Mean and standard error of independent estimates (for example block means of a render).
#[derive(Clone, Copy, Debug, Default)]
pub struct MeanStderr {
    pub mean: f64,
    pub stderr: f64,
    pub n: usize,
}

impl MeanStderr {
    pub fn of(values: &[f64]) -> Self {
        let n = values.len();
        if n == 0 {
            return MeanStderr::default();
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        if n < 2 {
            return MeanStderr {
                mean,
                stderr: f64::INFINITY,
                n,
            };
        }
        let var = values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1) as f64;
        MeanStderr {
            mean,
            stderr: (var / n as f64).sqrt(),
            n,
        }
    }

    /// True if `expected` lies within k standard errors of the mean.
    pub fn contains(&self, expected: f64, k: f64) -> bool {
        (self.mean - expected).abs() <= k * self.stderr
    }
}

/// Samples rejected because their value was NaN, infinite or negative.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BadSamples {
    pub count: u64,
    /// (pixel x, pixel y, sample index) of the first one seen (lowest sample index, then pixel).
    pub first: Option<(u32, u32, u64)>,
}

impl BadSamples {
    pub fn record(&mut self, px: u32, py: u32, sample: u64) {
        self.count += 1;
        let key = (sample, py, px);
        match self.first {
            Some((x, y, s)) if (s, y, x) <= key => {}
            _ => self.first = Some((px, py, sample)),
        }
    }

    pub fn merge(&mut self, o: &BadSamples) {
        self.count += o.count;
        if let Some((x, y, s)) = o.first {
            let c = self.count;
            self.record(x, y, s);
            self.count = c;
        }
    }
}

/// Where a contribution was formed: the estimator (and for BDPT and light tracing the strategy) that a bad
/// sample is charged to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Estimator {
    /// The whole camera-side estimate of one sample (a sum of valid terms can still overflow).
    Sample,
    /// Path tracer: an emitter reached by a camera ray or a BSDF-sampled ray (MIS-weighted).
    PathEmission,
    /// Path tracer: the environment reached by an escaping ray (MIS-weighted).
    PathEnvironment,
    /// Path tracer: next-event estimation (a sampled light point, MIS-weighted).
    PathNextEvent,
    /// BDPT strategy (s, t) (Veach 1997, §10.2); the light tracer's splats are the strategies (s, 1).
    Strategy { s: u32, t: u32 },
}

impl Estimator {
    /// Largest s, and largest t, with a slot of its own in a [`BadSampleTable`]; longer strategies share
    /// one slot.
    pub const MAX_STRATEGY: u32 = 16;
    const FIXED: usize = 4;
    const STRATEGIES: usize = (Self::MAX_STRATEGY as usize + 1) * (Self::MAX_STRATEGY as usize);
    /// Slots in a [`BadSampleTable`]: the fixed estimators, the strategies with s ≤ 16 and 1 ≤ t ≤ 16, and
    /// one for all longer strategies.
    pub const SLOTS: usize = Self::FIXED + Self::STRATEGIES + 1;

    #[inline]
    fn slot(self) -> usize {
        match self {
            Estimator::Sample => 0,
            Estimator::PathEmission => 1,
            Estimator::PathEnvironment => 2,
            Estimator::PathNextEvent => 3,
            Estimator::Strategy { s, t } => {
                if s > Self::MAX_STRATEGY || t == 0 || t > Self::MAX_STRATEGY {
                    Self::SLOTS - 1
                } else {
                    Self::FIXED + s as usize * Self::MAX_STRATEGY as usize + (t as usize - 1)
                }
            }
        }
    }

    /// The estimator of a slot; None for the shared slot of long strategies.
    fn of_slot(i: usize) -> Option<Estimator> {
        Some(match i {
            0 => Estimator::Sample,
            1 => Estimator::PathEmission,
            2 => Estimator::PathEnvironment,
            3 => Estimator::PathNextEvent,
            i if i < Self::SLOTS - 1 => {
                let j = i - Self::FIXED;
                let m = Self::MAX_STRATEGY as usize;
                Estimator::Strategy {
                    s: (j / m) as u32,
                    t: (j % m) as u32 + 1,
                }
            }
            _ => return None,
        })
    }

    /// A short name for reports and EXR attribute names, e.g. `s2t3`, `next_event`.
    pub fn key(self) -> String {
        match self {
            Estimator::Sample => "sample".into(),
            Estimator::PathEmission => "emission".into(),
            Estimator::PathEnvironment => "environment".into(),
            Estimator::PathNextEvent => "next_event".into(),
            Estimator::Strategy { s, t } => format!("s{s}t{t}"),
        }
    }

    /// The estimator named by [`Estimator::key`].
    pub fn from_key(key: &str) -> Option<Estimator> {
        Some(match key {
            "sample" => Estimator::Sample,
            "emission" => Estimator::PathEmission,
            "environment" => Estimator::PathEnvironment,
            "next_event" => Estimator::PathNextEvent,
            _ => {
                let (s, t) = key.strip_prefix('s')?.split_once('t')?;
                Estimator::Strategy {
                    s: s.parse().ok()?,
                    t: t.parse().ok()?,
                }
            }
        })
    }

    /// A description for people, e.g. `strategy (s=2, t=3)`.
    pub fn describe(self) -> String {
        match self {
            Estimator::Sample => "the sample's total".into(),
            Estimator::PathEmission => "emission hit (BSDF sampling)".into(),
            Estimator::PathEnvironment => "environment hit (BSDF sampling)".into(),
            Estimator::PathNextEvent => "next-event estimation (light sampling)".into(),
            Estimator::Strategy { s, t } => format!("strategy (s={s}, t={t})"),
        }
    }
}

/// Bad samples per [`Estimator`]: a fixed table (no allocation when recording), one per render thread,
/// merged at the end of a render.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BadSampleTable {
    slots: Box<[BadSamples; Estimator::SLOTS]>,
    /// The first long strategy (s or t above [`Estimator::MAX_STRATEGY`]) seen, naming the shared slot.
    long_first: Option<(u32, u32)>,
}

impl Default for BadSampleTable {
    fn default() -> Self {
        BadSampleTable {
            slots: Box::new([BadSamples::default(); Estimator::SLOTS]),
            long_first: None,
        }
    }
}

/// One row of a bad-sample report.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct BadSampleRow {
    /// The estimator; for the shared slot of long strategies, the first such strategy seen.
    pub estimator: Estimator,
    /// True for the shared slot of strategies with s or t above [`Estimator::MAX_STRATEGY`].
    pub long_strategies: bool,
    pub bad: BadSamples,
}

impl BadSampleTable {
    #[inline]
    pub fn record(&mut self, e: Estimator, px: u32, py: u32, sample: u64) {
        let i = e.slot();
        if i == Estimator::SLOTS - 1 && self.long_first.is_none() {
            if let Estimator::Strategy { s, t } = e {
                self.long_first = Some((s, t));
            }
        }
        self.slots[i].record(px, py, sample);
    }

    pub fn merge(&mut self, o: &BadSampleTable) {
        for (a, b) in self.slots.iter_mut().zip(o.slots.iter()) {
            a.merge(b);
        }
        if self.long_first.is_none() {
            self.long_first = o.long_first;
        }
    }

    /// All bad samples together: the count and the first one.
    pub fn total(&self) -> BadSamples {
        let mut t = BadSamples::default();
        for s in self.slots.iter() {
            t.merge(s);
        }
        t
    }

    /// The bad samples of one estimator.
    pub fn get(&self, e: Estimator) -> BadSamples {
        self.slots[e.slot()]
    }

    /// The estimators with bad samples, in slot order.
    pub fn rows(&self) -> Vec<BadSampleRow> {
        self.slots
            .iter()
            .enumerate()
            .filter(|(_, b)| b.count > 0)
            .map(|(i, b)| match Estimator::of_slot(i) {
                Some(e) => BadSampleRow {
                    estimator: e,
                    long_strategies: false,
                    bad: *b,
                },
                None => {
                    let (s, t) = self.long_first.unwrap_or_default();
                    BadSampleRow {
                        estimator: Estimator::Strategy { s, t },
                        long_strategies: true,
                        bad: *b,
                    }
                }
            })
            .collect()
    }
}

/// True if a contribution may enter the film: every channel finite and non-negative.
#[inline]
pub fn is_valid_contribution(c: glam::Vec3) -> bool {
    c.x.is_finite() && c.y.is_finite() && c.z.is_finite() && c.x >= 0.0 && c.y >= 0.0 && c.z >= 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_stderr_by_hand() {
        let m = MeanStderr::of(&[1.0, 2.0, 3.0, 4.0]);
        assert!((m.mean - 2.5).abs() < 1e-12);
        // sample variance 5/3, stderr sqrt(5/12)
        assert!((m.stderr - (5.0f64 / 12.0).sqrt()).abs() < 1e-12);
        assert!(m.contains(3.0, 1.0) && !m.contains(4.0, 1.0));
    }

    #[test]
    fn bad_samples_keep_the_first() {
        let mut b = BadSamples::default();
        b.record(3, 4, 10);
        b.record(1, 1, 2);
        b.record(0, 0, 5);
        assert_eq!(b.count, 3);
        assert_eq!(b.first, Some((1, 1, 2)));
        assert!(!is_valid_contribution(glam::Vec3::new(1.0, f32::NAN, 0.0)));
        assert!(!is_valid_contribution(glam::Vec3::new(-1e-3, 0.0, 0.0)));
        assert!(is_valid_contribution(glam::Vec3::ZERO));
    }

    #[test]
    fn every_strategy_has_its_own_slot() {
        let mut seen = std::collections::HashSet::new();
        for s in 0..=Estimator::MAX_STRATEGY {
            for t in 1..=Estimator::MAX_STRATEGY {
                let e = Estimator::Strategy { s, t };
                assert!(seen.insert(e.slot()), "{e:?} shares a slot");
                assert_eq!(Estimator::of_slot(e.slot()), Some(e));
            }
        }
        for e in [
            Estimator::Sample,
            Estimator::PathEmission,
            Estimator::PathEnvironment,
            Estimator::PathNextEvent,
        ] {
            assert!(seen.insert(e.slot()), "{e:?} shares a slot");
            assert_eq!(Estimator::of_slot(e.slot()), Some(e));
        }
        assert_eq!(seen.len(), Estimator::SLOTS - 1);
        let long = Estimator::Strategy { s: 40, t: 2 };
        assert_eq!(long.slot(), Estimator::SLOTS - 1);
        let mut table = BadSampleTable::default();
        table.record(Estimator::Strategy { s: 2, t: 3 }, 5, 6, 7);
        table.record(Estimator::Strategy { s: 2, t: 3 }, 1, 1, 9);
        table.record(long, 0, 0, 1);
        table.record(Estimator::Strategy { s: 3, t: 40 }, 0, 0, 0);
        let rows = table.rows();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].estimator, Estimator::Strategy { s: 2, t: 3 });
        assert_eq!(rows[0].bad.count, 2);
        assert_eq!(rows[0].bad.first, Some((5, 6, 7)));
        assert!(rows[1].long_strategies && rows[1].bad.count == 2);
        assert_eq!(rows[1].estimator, long);
        let total = table.total();
        assert_eq!((total.count, total.first), (4, Some((0, 0, 0))));
    }
}
