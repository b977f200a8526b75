//! Randomized quasi-Monte Carlo: the two-dimensional Sobol (0,2)-sequence in base 2, randomized by hash-based
//! Owen scrambling, one independently scrambled copy per dimension slot ("padding", as pbrt-v4's
//! PaddedSobolSampler, but with an index shuffle that needs no sample count in advance).
//!
//! References: A. B. Owen, "Randomly permuted (t,m,s)-nets and (t,s)-sequences" (1995) and "Scrambling Sobol'
//! and Niederreiter–Xing points" (1998); B. Burley, "Practical Hash-based Owen Scrambling", JCGT 9(4), 2020
//! (hash-based nested uniform scrambling, §3, and the index shuffle of padded sequences, §4);
//! S. Laine and T. Karras, "Stratified sampling for stochastic transparency" (2011, the hash family);
//! N. Vegdahl, "Building a better LK hash" (2021, the constants of [`lk_hash`]).
//!
//! Bit conventions. A 32-bit value `x` read as the binary fraction 0.x₃₁x₃₀…x₀ (bit 31 the most significant
//! digit) is a point in [0, 1). An Owen (nested uniform) scramble flips each digit by a random function of the
//! digits before it (more significant ones); [`lk_hash`] flips each bit by a function of the *less*
//! significant bits, so it acts as an Owen scramble on the bit-reversed value ([`owen_scramble`]).
//!
//! Sobol dimension 0 is the van der Corput sequence: the point of index i is reverse_bits(i). Dimension 1's
//! generator matrix is Pascal's triangle mod 2: digit k (counted from the most significant, k = 0..31) of the
//! point is ⊕_j i_j·C(j, k) mod 2, and by Lucas' theorem C(j, k) is odd iff the bits of k are a subset of
//! those of j. So the bit reversal of the dimension-1 point has bit k = ⊕_{j ⊇ k} i_j (j, k bit positions
//! 0..31, ⊇ on their 5-bit binary forms): the superset-sum (zeta) transform over the 5 bits of the position,
//! 5 shift-xor steps ([`sobol_dim1_reversed`]) instead of a loop over the index bits; written on the
//! dimension-0 point instead, it is the subset-sum transform ([`sobol_dim1_from_dim0`]).
//!
//! A slot's point for sample index i: the index is shuffled by a nested uniform scramble (Burley §4):
//! i' = reverse(lk_hash(reverse(i), s)); since every aligned block of 2^m indices maps onto an aligned block
//! of 2^m indices, the first 2^m samples of a pixel (or any aligned block of them) are a permuted aligned block
//! of the sequence, and an aligned block of 2^m points of a (0,2)-sequence is a (0,m,2)-net. Each coordinate
//! is then Owen-scrambled with its own seed; Owen scrambling keeps the net property and makes every single
//! point uniform. Both scrambles work on bit-reversed values, which for dimension 0 is i' itself and for
//! dimension 1 the superset transform of i', so a 2D slot costs three bit reversals (reverse(i) is computed
//! once per sample): x86 has no bit-reverse instruction, and they are about half of a slot's ~120
//! instructions.

/// Multiply-xor hash in which bit k of the result is bit k of `x` flipped by a function of the bits below k
/// and of `seed`: a bijection, and an Owen scramble of the bit-reversed value (Laine and Karras 2011; the
/// constants are Vegdahl's 2021 improvement of Burley 2020's, listing 3).
#[inline(always)]
pub fn lk_hash(mut x: u32, seed: u32) -> u32 {
    x ^= x.wrapping_mul(0x3d20_adea);
    x = x.wrapping_add(seed);
    x = x.wrapping_mul((seed >> 16) | 1);
    x ^= x.wrapping_mul(0x0552_6c56);
    x ^= x.wrapping_mul(0x53a2_2864);
    x
}

/// Nested uniform (Owen) scramble of the binary fraction `x` (Burley 2020, listing 2).
#[inline(always)]
pub fn owen_scramble(x: u32, seed: u32) -> u32 {
    lk_hash(x.reverse_bits(), seed).reverse_bits()
}

/// Sobol dimension 1 of the index whose dimension-0 point (its bit reversal) is `x0` (see the module docs).
#[inline(always)]
pub fn sobol_dim1_from_dim0(x0: u32) -> u32 {
    let mut x = x0;
    x ^= (x << 1) & 0xaaaa_aaaa;
    x ^= (x << 2) & 0xcccc_cccc;
    x ^= (x << 4) & 0xf0f0_f0f0;
    x ^= (x << 8) & 0xff00_ff00;
    x ^= (x << 16) & 0xffff_0000;
    x
}

/// Sobol dimension 1 of index `i` from its direction numbers (rows of Pascal's triangle mod 2), the slow
/// textbook way; for tests.
pub fn sobol_dim1_reference(i: u32) -> u32 {
    let mut x = 0u32;
    for j in 0..32 {
        if i >> j & 1 == 1 {
            // direction number j: digit k (from the most significant) is C(j, k) mod 2
            let mut v = 0u32;
            for k in 0..=j {
                if k & !j == 0 {
                    v |= 1 << (31 - k);
                }
            }
            x ^= v;
        }
    }
    x
}

/// SplitMix64 finalizer: a bijective mixing of 64 bits.
#[inline(always)]
pub(crate) fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
    z ^ (z >> 31)
}

/// The three 32-bit seeds of slot `dim` of a sampler keyed by `key`: index shuffle, dimension-0 scramble,
/// dimension-1 scramble.
#[inline(always)]
fn slot_seeds(key: u64, dim: u32) -> (u32, u32, u32) {
    let h = mix64(key ^ (dim as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15));
    let h2 = h.wrapping_mul(0xd134_2543_de82_ef95);
    (h as u32, (h >> 32) as u32, (h2 >> 32) as u32)
}

/// Sobol dimension 1 of index `i`, bit-reversed: bit k is ⊕_{j ⊇ k} i_j (the superset-sum transform; the
/// mirror image of [`sobol_dim1_from_dim0`]).
#[inline(always)]
pub fn sobol_dim1_reversed(i: u32) -> u32 {
    let mut x = i;
    x ^= (x >> 1) & 0x5555_5555;
    x ^= (x >> 2) & 0x3333_3333;
    x ^= (x >> 4) & 0x0f0f_0f0f;
    x ^= (x >> 8) & 0x00ff_00ff;
    x ^= (x >> 16) & 0x0000_ffff;
    x
}

/// The scrambled 2D point (as 32-bit binary fractions) of slot `dim` for the sample whose bit-reversed index
/// is `rev_index`, under sampler key `key`. Three bit reversals: the shuffled index
/// i' = reverse(lk_hash(reverse(i), s)), and one per output coordinate; each coordinate's Owen scramble
/// works on its bit reversal, which is i' itself for dimension 0 and [`sobol_dim1_reversed`]`(i')` for
/// dimension 1.
#[inline(always)]
pub fn slot_2d(key: u64, rev_index: u32, dim: u32) -> (u32, u32) {
    let (s, a, b) = slot_seeds(key, dim);
    let i = lk_hash(rev_index, s).reverse_bits();
    (
        lk_hash(i, a).reverse_bits(),
        lk_hash(sobol_dim1_reversed(i), b).reverse_bits(),
    )
}

/// The scrambled 1D point of slot `dim` (dimension 0 of the slot's sequence).
#[inline(always)]
pub fn slot_1d(key: u64, rev_index: u32, dim: u32) -> u32 {
    let (s, a, _) = slot_seeds(key, dim);
    lk_hash(lk_hash(rev_index, s).reverse_bits(), a).reverse_bits()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dim1_matches_direction_numbers() {
        let mut r = 0x1234_5678u32;
        for i in (0..4096u32).chain((0..4096).map(|_| {
            r ^= r << 13;
            r ^= r >> 17;
            r ^= r << 5;
            r
        })) {
            assert_eq!(
                sobol_dim1_from_dim0(i.reverse_bits()),
                sobol_dim1_reference(i),
                "index {i}"
            );
            assert_eq!(
                sobol_dim1_reversed(i).reverse_bits(),
                sobol_dim1_reference(i),
                "index {i}"
            );
        }
        // the first points of Sobol dimension 1 in natural (not Gray-code) order
        let first: Vec<f64> = (0..8)
            .map(|i| sobol_dim1_reference(i) as f64 / 4294967296.0)
            .collect();
        assert_eq!(first, [0.0, 0.5, 0.75, 0.25, 0.625, 0.125, 0.375, 0.875]);
    }

    #[test]
    fn lk_hash_is_nested() {
        // bit k of the output depends only on bits 0..=k of the input: changing bit k changes no lower bit
        // and always flips bit k
        let mut r = 0x9e37_79b9u32;
        for _ in 0..2000 {
            r ^= r << 13;
            r ^= r >> 17;
            r ^= r << 5;
            let seed = r.rotate_left(7) ^ 0x5bd1_e995;
            for k in 0..32 {
                let a = lk_hash(r, seed);
                let b = lk_hash(r ^ (1 << k), seed);
                let low = if k == 0 { 0 } else { u32::MAX >> (32 - k) };
                assert_eq!(a & low, b & low);
                assert_eq!((a ^ b) >> k & 1, 1);
            }
        }
    }
}
