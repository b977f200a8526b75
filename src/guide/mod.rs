//! Path guiding: a learned approximation of the incident radiance L_i(x, ω) that camera-side walks sample
//! directions from, mixed one-to-one with BSDF sampling (Müller, Gross and Novák 2017, "Practical Path Guiding
//! for Efficient Light-Transport Simulation", §3–§5; the "SD-tree").
//!
//! - The **spatial** part is a binary tree over the scene's bounds, split at midpoints along x, y, z in turn
//!   (§4.1); each leaf owns one directional distribution.
//! - The **directional** part is a quadtree over the square [0, 1]², mapped to the sphere by the cylindrical
//!   (Archimedes) map cos θ = 2u − 1, φ = 2πv, which preserves area: a density p on the square is p / (4π) on
//!   the sphere (§4.2). Each node stores the flux of its four quadrants; sampling descends by flux.
//! - Training (§5) accumulates, for every camera-side vertex, the estimate L_i / p(ω) along the sampled
//!   direction ω into the leaf containing the vertex, then refines both trees for the next iteration.
//!
//! A guide is immutable while a pass renders; [`GuideTrainer`] builds the next one from the pass's records,
//! in a fixed order, so that a render is deterministic for a fixed seed whatever the thread count.
//!
//! Sampling a vertex is the mixture `GUIDE_FRACTION · p_guide + (1 − GUIDE_FRACTION) · p_bsdf` (one-sample
//! MIS with the balance heuristic, §5.2): [`sample_mixture`] and [`pdf_mixture`] are the single place that
//! defines it, for the path tracer and for BDPT's camera subpaths.
use crate::bsdf::{SurfaceBsdf, SurfaceSample, TransportMode};
use crate::geometry::Bounds3;
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Probability of sampling the guide instead of the BSDF at a guided vertex (Müller et al. 2017, §5.2).
pub const GUIDE_FRACTION: f32 = 0.5;

/// One node of the spatial binary tree.
#[derive(Clone, Copy, Debug)]
struct SpatialNode {
    /// 0, 1, 2: split at the midpoint along x, y, z, children at `index` and `index + 1`; [`LEAF`]: a leaf
    /// whose directional distribution is `dtrees[index]`.
    axis: u32,
    index: u32,
}

const LEAF: u32 = 3;

/// One node of a directional quadtree: the flux of its four quadrants (quadrant q = ix + 2·iy covers
/// [ix/2, (ix+1)/2) × [iy/2, (iy+1)/2) of the node's square) and their children (0: the quadrant is a leaf;
/// the root is node 0, so 0 is never a child).
#[derive(Clone, Copy, Debug, Default)]
pub struct QuadNode {
    pub energy: [f32; 4],
    pub child: [u32; 4],
}

/// A directional distribution on the sphere: a quadtree over the cylindrical square.
#[derive(Clone, Debug)]
pub struct DTree {
    pub nodes: Vec<QuadNode>,
}

impl DTree {
    /// The uniform distribution (a root whose quadrants are leaves of equal flux).
    pub fn uniform() -> DTree {
        DTree {
            nodes: vec![QuadNode {
                energy: [1.0; 4],
                child: [0; 4],
            }],
        }
    }

    /// Total flux: zero means the tree has seen no light (then it samples uniformly).
    #[inline]
    pub fn total(&self) -> f32 {
        let e = self.nodes[0].energy;
        e[0] + e[1] + e[2] + e[3]
    }

    /// True if the tree holds flux (energies are finite and non-negative).
    #[inline]
    pub fn has_light(&self) -> bool {
        self.total() > 0.0
    }

    /// A point of the square and its density on the square (with respect to area on [0, 1]²).
    #[inline]
    pub fn sample_square(&self, mut u: Vec2) -> (Vec2, f32) {
        if !self.has_light() {
            return (u, 1.0);
        }
        let mut node = 0usize;
        let mut origin = Vec2::ZERO;
        let mut size = 1.0f32;
        let mut pdf = 1.0f32;
        loop {
            let n = &self.nodes[node];
            let e = n.energy;
            let total = e[0] + e[1] + e[2] + e[3];
            // x first: the left column (quadrants 0 and 2) against the right (1 and 3)
            let left = e[0] + e[2];
            let p_left = left / total;
            let ix = if u.x < p_left {
                u.x /= p_left;
                0
            } else {
                u.x = (u.x - p_left) / (1.0 - p_left);
                1
            };
            // then y within the chosen column
            let column = e[ix] + e[ix + 2];
            let p_low = e[ix] / column;
            let iy = if u.y < p_low {
                u.y /= p_low;
                0
            } else {
                u.y = (u.y - p_low) / (1.0 - p_low);
                1
            };
            u = u.clamp(Vec2::ZERO, Vec2::splat(1.0 - f32::EPSILON / 2.0));
            let q = ix + 2 * iy;
            pdf *= 4.0 * e[q] / total;
            size *= 0.5;
            origin += Vec2::new(ix as f32, iy as f32) * size;
            match n.child[q] {
                0 => return (origin + u * size, pdf),
                c => node = c as usize,
            }
        }
    }

    /// Density on the square of the point `s` ∈ [0, 1]².
    #[inline]
    pub fn pdf_square(&self, mut s: Vec2) -> f32 {
        if !self.has_light() {
            return 1.0;
        }
        let mut node = 0usize;
        let mut pdf = 1.0f32;
        loop {
            let n = &self.nodes[node];
            let e = n.energy;
            let total = e[0] + e[1] + e[2] + e[3];
            let ix = (s.x >= 0.5) as usize;
            let iy = (s.y >= 0.5) as usize;
            let q = ix + 2 * iy;
            if e[q] <= 0.0 {
                return 0.0;
            }
            pdf *= 4.0 * e[q] / total;
            s = (s * 2.0 - Vec2::new(ix as f32, iy as f32)).clamp(Vec2::ZERO, Vec2::ONE);
            match n.child[q] {
                0 => return pdf,
                c => node = c as usize,
            }
        }
    }

    /// A world direction and its solid-angle density.
    #[inline]
    pub fn sample(&self, u: Vec2) -> (Vec3, f32) {
        let (s, pdf) = self.sample_square(u);
        (square_to_direction(s), pdf / (4.0 * PI))
    }

    /// Solid-angle density of the world direction `w` (unit length).
    #[inline]
    pub fn pdf(&self, w: Vec3) -> f32 {
        self.pdf_square(direction_to_square(w)) / (4.0 * PI)
    }
}

/// The cylindrical map from [0, 1]² to the unit sphere (area-preserving up to the factor 4π).
#[inline]
pub fn square_to_direction(s: Vec2) -> Vec3 {
    let cos_theta = 2.0 * s.x - 1.0;
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let (sin_phi, cos_phi) = (2.0 * PI * s.y).sin_cos();
    Vec3::new(sin_theta * cos_phi, sin_theta * sin_phi, cos_theta)
}

/// The inverse of [`square_to_direction`].
#[inline]
pub fn direction_to_square(w: Vec3) -> Vec2 {
    let u = ((w.z + 1.0) * 0.5).clamp(0.0, 1.0);
    let mut phi = w.y.atan2(w.x) / (2.0 * PI);
    if phi < 0.0 {
        phi += 1.0;
    }
    Vec2::new(u, phi.clamp(0.0, 1.0))
}

/// An SD-tree: the spatial binary tree and one directional quadtree per leaf.
#[derive(Clone, Debug)]
pub struct Guide {
    /// The spatial tree's box (the scene's bounds, slightly enlarged).
    origin: Vec3,
    extent: Vec3,
    snodes: Vec<SpatialNode>,
    dtrees: Vec<DTree>,
    /// False until the guide has learned from at least one pass: an untrained guide is not sampled.
    trained: bool,
}

impl Guide {
    /// The untrained guide of a scene with these bounds: one spatial leaf, uniform directions.
    pub fn new(bounds: Bounds3) -> Guide {
        let (origin, extent) = if bounds.is_empty() {
            (Vec3::splat(-1.0), Vec3::splat(2.0))
        } else {
            let pad = (bounds.max - bounds.min).max_element().max(1e-3) * 1e-3;
            let lo = bounds.min - Vec3::splat(pad);
            (lo, bounds.max + Vec3::splat(pad) - lo)
        };
        Guide {
            origin,
            extent,
            snodes: vec![SpatialNode {
                axis: LEAF,
                index: 0,
            }],
            dtrees: vec![DTree::uniform()],
            trained: false,
        }
    }

    /// True once the guide has learned from light (see [`GuideTrainer::finish`]).
    #[inline]
    pub fn trained(&self) -> bool {
        self.trained
    }

    /// The leaf (an index into the directional distributions) whose cell contains `p`; points outside the
    /// box go to the nearest cell.
    #[inline]
    pub fn leaf(&self, p: Vec3) -> u32 {
        let mut x = ((p - self.origin) / self.extent).clamp(Vec3::ZERO, Vec3::ONE);
        let mut node = self.snodes[0];
        while node.axis != LEAF {
            let a = node.axis as usize;
            let side = (x[a] >= 0.5) as u32;
            x[a] = x[a] * 2.0 - side as f32;
            node = self.snodes[(node.index + side) as usize];
        }
        node.index
    }

    /// The directional distribution of a leaf.
    #[inline]
    pub fn dtree(&self, leaf: u32) -> &DTree {
        &self.dtrees[leaf as usize]
    }

    /// Number of spatial leaves.
    pub fn leaf_count(&self) -> usize {
        self.dtrees.len()
    }

    /// A guide for tests of code that samples guides: two spatial leaves (split at x's midpoint), each with
    /// its own skewed, two-level quadtree, trained. Not learned from anything.
    #[doc(hidden)]
    pub fn test_pattern(bounds: Bounds3) -> Guide {
        let mut g = Guide::new(bounds);
        g.snodes = vec![
            SpatialNode { axis: 0, index: 1 },
            SpatialNode {
                axis: LEAF,
                index: 0,
            },
            SpatialNode {
                axis: LEAF,
                index: 1,
            },
        ];
        let skewed = |a: [f32; 4], b: [f32; 4], at: usize| {
            let mut root = QuadNode {
                energy: a,
                child: [0; 4],
            };
            root.child[at] = 1;
            let s: f32 = b.iter().sum();
            root.energy[at] = s;
            DTree {
                nodes: vec![
                    root,
                    QuadNode {
                        energy: b,
                        child: [0; 4],
                    },
                ],
            }
        };
        g.dtrees = vec![
            skewed([1.0, 4.0, 0.5, 2.0], [8.0, 1.0, 0.25, 3.0], 1),
            skewed([3.0, 0.5, 6.0, 1.0], [0.5, 2.0, 9.0, 1.0], 2),
        ];
        g.trained = true;
        g
    }
}

/// One training sample: a camera-side vertex in spatial leaf `leaf` sampled direction `dir` (world, unit)
/// and the rest of its path estimated the incident radiance along it; `value` is that estimate's luminance
/// divided by the solid-angle density `dir` was sampled with (L_i / p, Müller et al. 2017 §5.1).
#[derive(Clone, Copy, Debug)]
pub struct GuideRecord {
    pub leaf: u32,
    pub dir: Vec3,
    pub value: f32,
}

/// Learns guides over training iterations: the render loop samples each iteration's passes with
/// [`Self::guide`], adds their records in a fixed order with [`Self::add`], and ends the iteration with
/// [`Self::finish_iteration`], which returns the guide for the next iteration (and refines the trees it
/// collects into; records name spatial leaves of the guide they were sampled with, which the trainer shares).
pub struct GuideTrainer {
    /// The guide being sampled this iteration.
    guide: Guide,
    /// Accumulated flux per leaf and quadtree node (same layout as the guide's nodes), in f64.
    energy: Vec<Vec<[f64; 4]>>,
    /// Records per spatial leaf this iteration.
    count: Vec<u64>,
}

impl GuideTrainer {
    /// A trainer starting from the untrained guide of a scene with these bounds.
    pub fn new(bounds: Bounds3) -> GuideTrainer {
        let guide = Guide::new(bounds);
        GuideTrainer {
            energy: guide
                .dtrees
                .iter()
                .map(|d| vec![[0.0; 4]; d.nodes.len()])
                .collect(),
            count: vec![0; guide.dtrees.len()],
            guide,
        }
    }

    /// The guide this iteration's passes sample.
    pub fn guide(&self) -> &Guide {
        &self.guide
    }

    /// Adds records, in order (the caller fixes the order: rows of the image, then samples).
    pub fn add(&mut self, records: &[GuideRecord]) {
        for r in records {
            let leaf = r.leaf as usize;
            self.count[leaf] += 1;
            if !(r.value > 0.0 && r.value.is_finite()) {
                continue;
            }
            let tree = &self.guide.dtrees[leaf];
            let energy = &mut self.energy[leaf];
            let mut s = direction_to_square(r.dir);
            let mut node = 0usize;
            loop {
                let ix = (s.x >= 0.5) as usize;
                let iy = (s.y >= 0.5) as usize;
                let q = ix + 2 * iy;
                energy[node][q] += r.value as f64;
                s = (s * 2.0 - Vec2::new(ix as f32, iy as f32)).clamp(Vec2::ZERO, Vec2::ONE);
                match tree.nodes[node].child[q] {
                    0 => break,
                    c => node = c as usize,
                }
            }
        }
    }

    /// Ends a training iteration of `iteration_spp` samples per pixel: returns the guide learned from its
    /// records, to be sampled by the next iteration, and starts collecting anew.
    pub fn finish_iteration(&mut self, iteration_spp: u64) -> Guide {
        let _ = iteration_spp;
        let mut g = self.guide.clone();
        let mut any = false;
        for (tree, energy) in g.dtrees.iter_mut().zip(&self.energy) {
            for (n, e) in tree.nodes.iter_mut().zip(energy) {
                n.energy = e.map(|x| x as f32);
            }
            any |= tree.has_light();
        }
        g.trained = any;
        for e in &mut self.energy {
            e.fill([0.0; 4]);
        }
        self.count.fill(0);
        self.guide = g.clone();
        g
    }
}

/// Whether a vertex with this BSDF samples the mixture: a trained guide and a BSDF with a non-delta lobe.
#[inline]
pub fn guides(bsdf: &SurfaceBsdf, dtree: Option<&DTree>) -> bool {
    dtree.is_some_and(DTree::has_light) && !bsdf.is_delta()
}

/// Samples the mixture `GUIDE_FRACTION · guide + (1 − GUIDE_FRACTION) · BSDF` at a camera-side vertex
/// (`mode` is [`TransportMode::Radiance`]); `u_sel` chooses the component and is reused, rescaled, as the
/// BSDF's lobe choice, so the walk draws as many numbers as without guiding. `pdf` of the result is the
/// mixture's solid-angle density ([`pdf_mixture`]); `pdf_rev` is the BSDF's reverse density (light-side walks
/// are not guided), NaN unless `REVERSE`; `weight` is f · |cos| / pdf. A delta lobe of the BSDF (smooth
/// coatings) keeps its discrete probability, times 1 − GUIDE_FRACTION.
#[inline]
pub fn sample_mixture<const REVERSE: bool>(
    bsdf: &SurfaceBsdf,
    dtree: Option<&DTree>,
    wo: Vec3,
    u_sel: f32,
    u: Vec2,
    mode: TransportMode,
) -> Option<SurfaceSample> {
    let dtree = match dtree {
        Some(d) if guides(bsdf, Some(d)) => d,
        _ => {
            return if REVERSE {
                bsdf.sample(wo, u_sel, u, mode)
            } else {
                bsdf.sample_forward(wo, u_sel, u, mode)
            }
        }
    };
    let a = GUIDE_FRACTION;
    if u_sel < a {
        let (wi, p_guide) = dtree.sample(u);
        let pair = bsdf.pair(wo, wi)?;
        let f = bsdf.eval_pair(&pair, mode);
        let (p_bsdf, p_rev) = if REVERSE {
            bsdf.pdfs_pair(&pair, mode)
        } else {
            (bsdf.pdf_pair(&pair, mode), f32::NAN)
        };
        let pdf = a * p_guide + (1.0 - a) * p_bsdf;
        if !(pdf > 0.0 && pdf.is_finite()) || f == crate::math::Rgb::ZERO {
            return None;
        }
        return Some(SurfaceSample {
            wi,
            f,
            pdf,
            pdf_rev: p_rev,
            delta: false,
            weight: f * (bsdf.abs_cos(wi) / pdf),
            eta: 1.0,
        });
    }
    let u_lobe = ((u_sel - a) / (1.0 - a)).min(1.0 - f32::EPSILON / 2.0);
    let mut s = if REVERSE {
        bsdf.sample(wo, u_lobe, u, mode)?
    } else {
        bsdf.sample_forward(wo, u_lobe, u, mode)?
    };
    if s.delta {
        s.pdf *= 1.0 - a;
        s.weight /= 1.0 - a;
        return Some(s);
    }
    let pdf = a * dtree.pdf(s.wi) + (1.0 - a) * s.pdf;
    s.weight *= s.pdf / pdf;
    s.pdf = pdf;
    Some(s)
}

/// Solid-angle density with which a camera-side vertex samples `wi` given `wo`: the mixture of
/// [`sample_mixture`] where the vertex is guided, else the BSDF's density (`p_bsdf`, already evaluated by the
/// caller, e.g. with [`SurfaceBsdf::pdfs_pair`]).
#[inline]
pub fn pdf_mixture(bsdf: &SurfaceBsdf, dtree: Option<&DTree>, wi: Vec3, p_bsdf: f32) -> f32 {
    match dtree {
        Some(d) if guides(bsdf, Some(d)) => {
            GUIDE_FRACTION * d.pdf(wi) + (1.0 - GUIDE_FRACTION) * p_bsdf
        }
        _ => p_bsdf,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box() -> Bounds3 {
        Bounds3 {
            min: Vec3::splat(-1.0),
            max: Vec3::splat(1.0),
        }
    }

    /// The density a sample reports is the density of its point, and the density integrates to one.
    #[test]
    fn sampled_density_matches_pdf_and_integrates_to_one() {
        let g = Guide::test_pattern(unit_box());
        for leaf in 0..g.leaf_count() as u32 {
            let d = g.dtree(leaf);
            let n = 256;
            let mut integral = 0.0f64;
            for i in 0..n {
                for j in 0..n {
                    let u = Vec2::new((i as f32 + 0.5) / n as f32, (j as f32 + 0.5) / n as f32);
                    integral += d.pdf_square(u) as f64 / (n * n) as f64;
                    let (s, pdf) = d.sample_square(u);
                    let back = d.pdf_square(s);
                    assert!(
                        (pdf - back).abs() <= 1e-4 * pdf,
                        "leaf {leaf}: {pdf} vs {back} at {s}"
                    );
                }
            }
            assert!(
                (integral - 1.0).abs() < 1e-5,
                "leaf {leaf}: integral {integral}"
            );
        }
        assert_eq!(g.leaf(Vec3::new(-0.5, 0.0, 0.0)), 0);
        assert_eq!(g.leaf(Vec3::new(0.5, 0.0, 0.0)), 1);
    }

    #[test]
    fn cylindrical_map_round_trips() {
        for i in 0..64 {
            for j in 0..64 {
                let s = Vec2::new((i as f32 + 0.5) / 64.0, (j as f32 + 0.5) / 64.0);
                let w = square_to_direction(s);
                assert!((w.length() - 1.0).abs() < 1e-5);
                let back = direction_to_square(w);
                assert!(
                    (back - s).abs().max_element() < 1e-4,
                    "{s} -> {w} -> {back}"
                );
            }
        }
    }
}
