use super::sobol::{self, mix64};
use glam::Vec2;
use rand_core::Rng;
use rand_pcg::Pcg32;

/// Which random numbers a [`Sampler`] draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum SamplerKind {
    /// Independent uniform numbers (PCG32): every draw independent of every other.
    #[default]
    Independent,
    /// Randomized quasi-Monte Carlo: the first [`SOBOL_SLOTS`] draws of a sample are Owen-scrambled Sobol
    /// (0,2)-sequence points, stratified over the pixel's samples (see [`sobol`]); later draws are independent.
    Sobol,
}

impl SamplerKind {
    pub fn name(self) -> &'static str {
        match self {
            SamplerKind::Independent => "independent",
            SamplerKind::Sobol => "sobol",
        }
    }
}

/// How many draws (calls of [`Sampler::next_1d`] or [`Sampler::next_2d`]) of a sample the Sobol sampler
/// stratifies; later ones come from the sample's independent stream. Six covers the path tracer's pixel
/// position, lens, first light choice and light point, first lobe choice and BSDF direction. Measured
/// (benches/README.md, "Session 5: qmc"): 64 slots cut the relMSE no more than 6 on cornell-box,
/// cornell-caustic and veach-bidir but cost twice the instructions (a slot is ~120); 3 lost the gain.
pub const SOBOL_SLOTS: u32 = 6;

/// BDPT (src/integrators/bdpt): next-event estimation (the strategy s = 1) from the camera vertices
/// t = 2 .. 2 + this draws its light choice and light point from fixed Sobol slots of the camera stream
/// ([`bdpt_next_event_slot`]), so that they are stratified over the pixel's samples whatever the length of
/// the camera subpath drawn before them. Only the first camera vertex: measured (benches/README.md, "Sobol
/// strata for BDPT connections, session 7"), fixed slots cut the variance of the unweighted (1, 2) image to
/// 0.11 of independent's (0.42 without), but left (1, 3)'s at 0.22, whose vertex is already spread by the
/// stratified bounce before it.
pub const BDPT_NEXT_EVENT_VERTICES: usize = 1;

/// The first of the two Sobol slots (a 1D light choice, then a 2D light point, as
/// `direct::sample_light` draws them) of BDPT's next-event estimation from camera vertex `t`, if it is
/// stratified ([`BDPT_NEXT_EVENT_VERTICES`]): slots [`SOBOL_SLOTS`] + 2 (t − 2) and the one after, past
/// those the camera subpath draws in order, so that no slot serves two draws of one sample.
#[inline(always)]
pub fn bdpt_next_event_slot(t: usize) -> Option<u32> {
    (2..2 + BDPT_NEXT_EVENT_VERTICES)
        .contains(&t)
        .then(|| SOBOL_SLOTS + 2 * (t as u32 - 2))
}

/// The random-number stream of one sample, keyed by (seed, pixel, sample index, domain), so an image does not
/// depend on the number of threads or on the order in which work is scheduled.
///
/// Independent: a PCG32 generator whose state is keyed by all four. Sobol: draw number d of the sample (a
/// "slot") is the point of the sample index in the slot's own scrambled copy of the 2D Sobol sequence, the
/// scrambles keyed by (seed, pixel, domain, d) (see [`sobol`]), so the samples of one pixel are stratified in
/// every slot; draws after the first [`SOBOL_SLOTS`] come from the PCG32 stream, except those that
/// [`Sampler::use_slots`] directs to fixed slots further on.
pub struct Sampler {
    rng: Pcg32,
    /// Sobol: the hash of (seed, pixel, domain) that seeds the slots' scrambles.
    key: u64,
    /// Sobol: the bit-reversed sample index (the unshuffled dimension-0 point).
    rev_index: u32,
    /// Sobol: the next slot.
    dim: u32,
    /// Sobol: how many draws of the current run of slots are left ([`SOBOL_SLOTS`] at the start of a
    /// sample); while none, draws come from `rng`. The independent sampler keeps 0 (never scrambled).
    left: u32,
    /// Whether this is a Sobol sampler ([`Sampler::use_slots`] is a no-op otherwise).
    sobol: bool,
}

/// 24 random bits of `x` as a float: exactly representable and strictly below 1.
#[inline(always)]
fn to_unit(x: u32) -> f32 {
    (x >> 8) as f32 * (1.0 / 16_777_216.0)
}

impl Sampler {
    /// The independent stream for sample `sample_index` of pixel `pixel_index` under `seed`. `domain`
    /// separates independent uses of the same (pixel, sample) key, e.g. the camera and the light subpath of
    /// one BDPT sample.
    #[inline]
    pub fn new(seed: u64, pixel_index: u64, sample_index: u64, domain: u64) -> Self {
        let state = mix64(seed ^ mix64(sample_index.wrapping_add(0x9e3779b97f4a7c15)));
        let stream = mix64(pixel_index ^ mix64(domain.wrapping_mul(0x632be59bd9b4e019) ^ seed));
        Sampler {
            rng: Pcg32::new(state, stream),
            key: 0,
            rev_index: 0,
            dim: 0,
            left: 0,
            sobol: false,
        }
    }

    /// The stream of `kind` for sample `sample_index` of pixel `pixel_index` under `seed` (see [`Self::new`]).
    /// The Sobol sequence is indexed by the sample index itself (its low 32 bits), so sample ranges rendered
    /// apart (reference parts, resumed checkpoints) continue one sequence.
    #[inline]
    pub fn with_kind(
        kind: SamplerKind,
        seed: u64,
        pixel_index: u64,
        sample_index: u64,
        domain: u64,
    ) -> Self {
        let mut s = Self::new(seed, pixel_index, sample_index, domain);
        if kind == SamplerKind::Sobol {
            s.start_sobol(seed, pixel_index, sample_index, domain);
        }
        s
    }

    #[inline(never)]
    fn start_sobol(&mut self, seed: u64, pixel_index: u64, sample_index: u64, domain: u64) {
        self.key = mix64(
            mix64(seed ^ 0x2545_f491_4f6c_dd1d)
                ^ mix64(pixel_index.wrapping_add(domain.wrapping_mul(0xa076_1d64_78bd_642f))),
        );
        self.rev_index = (sample_index as u32).reverse_bits();
        self.dim = 0;
        self.left = SOBOL_SLOTS;
        self.sobol = true;
    }

    /// Sobol: the next `count` draws come from slots `first`, `first + 1`, … (one slot per draw, as
    /// always), later draws from the independent stream; the sequential slots 0..[`SOBOL_SLOTS`] not yet
    /// drawn are skipped. Fixed slots give a draw that does not always come at the same position in the
    /// sample (BDPT's connections, drawn after a camera subpath of random length) the same slot in every
    /// sample of the pixel, so that it is stratified. The caller keeps the runs of one sample disjoint (a
    /// slot drawn twice in one sample repeats its point). A no-op for the independent sampler, whose stream
    /// is unchanged.
    #[inline(always)]
    pub fn use_slots(&mut self, first: u32, count: u32) {
        if self.sobol {
            self.dim = first;
            self.left = count;
        }
    }

    /// A uniform number in [0, 1).
    ///
    /// The Sobol draws are out of line so that the independent sampler's draw stays a few inlined
    /// instructions (a branch more than before the Sobol sampler existed).
    #[inline(always)]
    pub fn next_1d(&mut self) -> f32 {
        if self.left != 0 {
            return to_unit(self.sobol_1d());
        }
        to_unit(self.rng.next_u32())
    }

    /// A uniform point of [0, 1)².
    #[inline(always)]
    pub fn next_2d(&mut self) -> Vec2 {
        if self.left != 0 {
            let (x, y) = self.sobol_2d();
            return Vec2::new(to_unit(x), to_unit(y));
        }
        let x = to_unit(self.rng.next_u32());
        Vec2::new(x, to_unit(self.rng.next_u32()))
    }

    #[inline(never)]
    fn sobol_1d(&mut self) -> u32 {
        let x = sobol::slot_1d(self.key, self.rev_index, self.dim);
        self.dim += 1;
        self.left -= 1;
        x
    }

    #[inline(never)]
    fn sobol_2d(&mut self) -> (u32, u32) {
        let p = sobol::slot_2d(self.key, self.rev_index, self.dim);
        self.dim += 1;
        self.left -= 1;
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<f32> = {
            let mut s = Sampler::new(7, 3, 11, 0);
            (0..8).map(|_| s.next_1d()).collect()
        };
        let b: Vec<f32> = {
            let mut s = Sampler::new(7, 3, 11, 0);
            (0..8).map(|_| s.next_1d()).collect()
        };
        assert_eq!(a, b);
        for (p, i, d) in [(4, 11, 0), (3, 12, 0), (3, 11, 1)] {
            let mut s = Sampler::new(7, p, i, d);
            let c: Vec<f32> = (0..8).map(|_| s.next_1d()).collect();
            assert_ne!(a, c);
        }
    }

    #[test]
    fn uniform_mean_and_range() {
        let mut s = Sampler::new(1, 2, 3, 0);
        let n = 100_000;
        let mut sum = 0.0f64;
        for _ in 0..n {
            let x = s.next_1d();
            assert!((0.0..1.0).contains(&x));
            sum += x as f64;
        }
        let mean = sum / n as f64;
        // standard error of the mean of U(0,1) is 1/sqrt(12 n)
        assert!((mean - 0.5).abs() < 4.0 / (12.0 * n as f64).sqrt());
    }
}
