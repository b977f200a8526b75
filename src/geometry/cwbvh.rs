//! Ray traversal of obvhs's compressed wide BVH (`CwBvh`), written here instead of using obvhs's
//! `ray_traverse` / `ray_traverse_miss`: the node layout and the traversal order are those of Ylitie, Karras
//! and Laine, "Efficient Incoherent Ray Traversal on GPUs Through Compressed Wide BVHs", HPG 2017 (§3.1
//! node format, §4 Algorithm 1: a stack of node groups, children visited in the order of the ray's octant),
//! as obvhs stores them (`obvhs::cwbvh::node::CwBvhNode`, 80 bytes, eight children with 8-bit quantized
//! planes). What differs from obvhs's own loop:
//!
//! - the eight quantized planes of a plane set are widened to floats with three SSE2 instructions
//!   (x86-64's baseline; a scalar loop elsewhere), where obvhs converts the bytes one by one; on CPUs with
//!   AVX2 (detected at run time, [`Kernel`]) all eight children are tested in one 256-bit register and the
//!   hit mask is assembled without a loop, with bitwise the same result;
//! - the slab test clamps entry distances at 0 (the ray origin), not at obvhs's absolute 1e-4, so boxes a
//!   ray leaves within 1e-4 of its origin are still entered, at any scene scale (obvhs needed the scene
//!   scaled by 2²⁰ for that);
//! - the near plane of each axis, the inverse direction and the child order all follow the sign bit of the
//!   direction, so a −0 component behaves like a tiny negative one (obvhs mixed `d < 0` with `signum`);
//! - the primitive test is a closure returning whether to stop (occlusion) or the new `t_max` (closest hit),
//!   so the shadow query leaves the traversal at its first hit.
use super::WatertightRay;
use glam::Vec3;
use obvhs::cwbvh::{node::CwBvhNode, CwBvh};

/// Largest inverse direction component used by the slab tests: |1/d| is clamped here so that a zero
/// component gives no NaN (0 · ∞) in `(plane − o) / d`; a component this small moves the ray by 1e-20 per
/// unit of `t`, i.e. not at all at any distance a scene can have.
const MAX_INV_DIR: f32 = 1e20;

/// Set bits of every byte: `u8::count_ones` compiles to a dozen bit operations on baseline x86-64, which
/// has no `popcnt` instruction; the traversal counts a node's inner children below a slot once per node.
static POPCOUNT8: [u8; 256] = {
    let mut t = [0u8; 256];
    let mut i = 0;
    while i < 256 {
        t[i] = (i as u8).count_ones() as u8;
        i += 1;
    }
    t
};

/// What a traversal needs of the ray, computed once per ray.
#[derive(Clone, Copy)]
pub struct TraversalRay {
    o: Vec3,
    inv_d: Vec3,
    /// Per axis, whether the direction's sign bit is set (the near plane is then the child's max plane).
    neg: [bool; 3],
    /// Ylitie et al.'s `oct_inv4`: the inverted octant of the direction in each byte, which reorders child
    /// slots so the highest set bit of a hit mask is the child nearest along the ray.
    oct_inv4: u32,
    /// The watertight triangle test's permutation and shear ([`WatertightRay`]), for the leaves.
    pub tri: WatertightRay,
}

impl TraversalRay {
    #[inline]
    pub fn new(o: Vec3, d: Vec3) -> Self {
        let inv = |x: f32| {
            let r = 1.0 / x;
            if r.abs() <= MAX_INV_DIR {
                r
            } else {
                MAX_INV_DIR.copysign(x)
            }
        };
        let neg = [
            d.x.is_sign_negative(),
            d.y.is_sign_negative(),
            d.z.is_sign_negative(),
        ];
        let oct_inv4 = (if neg[0] { 0 } else { 0x0404_0404 })
            | (if neg[1] { 0 } else { 0x0202_0202 })
            | (if neg[2] { 0 } else { 0x0101_0101 });
        TraversalRay {
            o,
            inv_d: Vec3::new(inv(d.x), inv(d.y), inv(d.z)),
            neg,
            oct_inv4,
            tri: WatertightRay::new(o, d),
        }
    }
}

/// Per axis, the child planes the ray enters by (`near`) and leaves by (`far`): the min planes for a
/// positive direction, the max planes for a negative one.
#[inline(always)]
fn near_far<'a>(neg: bool, lo: &'a [u8; 8], hi: &'a [u8; 8]) -> (&'a [u8; 8], &'a [u8; 8]) {
    if neg {
        (hi, lo)
    } else {
        (lo, hi)
    }
}

/// Which of the eight children of `node` the ray segment (0, t_max) enters: bit i for child slot i.
///
/// The child planes are p + q · 2^e per axis (q the 8-bit quantized plane), so the ray meets plane q at
/// t = q · (2^e / d) + (p − o) / d: one multiply-add per plane. Baseline SSE2 (every x86-64 CPU): the eight
/// bytes of a plane set are widened to two vectors of four floats each.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn entered_children(node: &CwBvhNode, r: &TraversalRay, t_max: f32) -> u32 {
    use std::arch::x86_64::*;
    let e = node.compute_extent();
    let a = Vec3::new(e.x, e.y, e.z) * r.inv_d;
    let b = (node.p - r.o) * r.inv_d;
    // SAFETY: the SSE2 intrinsics only need the CPU feature, and SSE2 is part of the x86-64 baseline (every
    // x86-64 target enables it); no pointer is dereferenced.
    unsafe {
        let zero = _mm_setzero_si128();
        // Two vectors of four floats from eight bytes.
        let widen = |q: &[u8; 8]| {
            let bytes = _mm_cvtsi64_si128(i64::from_le_bytes(*q));
            let words = _mm_unpacklo_epi8(bytes, zero);
            (
                _mm_cvtepi32_ps(_mm_unpacklo_epi16(words, zero)),
                _mm_cvtepi32_ps(_mm_unpackhi_epi16(words, zero)),
            )
        };
        // The entry and exit distances of one axis for the two halves of the children.
        let axis = |neg: bool, lo: &[u8; 8], hi: &[u8; 8], a: f32, b: f32| {
            let (near, far) = near_far(neg, lo, hi);
            let (n0, n1) = widen(near);
            let (f0, f1) = widen(far);
            let (va, vb) = (_mm_set1_ps(a), _mm_set1_ps(b));
            let t = |q| _mm_add_ps(_mm_mul_ps(q, va), vb);
            ((t(n0), t(n1)), (t(f0), t(f1)))
        };
        let (nx, fx) = axis(r.neg[0], &node.child_min_x, &node.child_max_x, a.x, b.x);
        let (ny, fy) = axis(r.neg[1], &node.child_min_y, &node.child_max_y, a.y, b.y);
        let (nz, fz) = axis(r.neg[2], &node.child_min_z, &node.child_max_z, a.z, b.z);
        let (t0, t1) = (_mm_setzero_ps(), _mm_set1_ps(t_max));
        let half = |nx, ny, nz, fx, fy, fz| {
            let enter = _mm_max_ps(_mm_max_ps(nx, ny), _mm_max_ps(nz, t0));
            let leave = _mm_min_ps(_mm_min_ps(fx, fy), _mm_min_ps(fz, t1));
            _mm_movemask_ps(_mm_cmple_ps(enter, leave)) as u32
        };
        half(nx.0, ny.0, nz.0, fx.0, fy.0, fz.0) | half(nx.1, ny.1, nz.1, fx.1, fy.1, fz.1) << 4
    }
}

/// Portable version of the SSE2 [`entered_children`] above: the same arithmetic, one child at a time.
#[cfg(not(target_arch = "x86_64"))]
#[inline(always)]
fn entered_children(node: &CwBvhNode, r: &TraversalRay, t_max: f32) -> u32 {
    let e = node.compute_extent();
    let a = Vec3::new(e.x, e.y, e.z) * r.inv_d;
    let b = (node.p - r.o) * r.inv_d;
    let (nx, fx) = near_far(r.neg[0], &node.child_min_x, &node.child_max_x);
    let (ny, fy) = near_far(r.neg[1], &node.child_min_y, &node.child_max_y);
    let (nz, fz) = near_far(r.neg[2], &node.child_min_z, &node.child_max_z);
    // `if a > b { a } else { b }` rather than f32::max: the same as `maxps`, no NaN handling.
    let max = |a: f32, b: f32| if a > b { a } else { b };
    let min = |a: f32, b: f32| if a < b { a } else { b };
    let t = |q: u8, a: f32, b: f32| f32::from(q) * a + b;
    let mut entered = 0u32;
    for i in 0..8 {
        let t0 = max(
            max(t(nx[i], a.x, b.x), t(ny[i], a.y, b.y)),
            max(t(nz[i], a.z, b.z), 0.0),
        );
        let t1 = min(
            min(t(fx[i], a.x, b.x), t(fy[i], a.y, b.y)),
            min(t(fz[i], a.z, b.z), t_max),
        );
        entered |= ((t0 <= t1) as u32) << i;
    }
    entered
}

/// Which children of `node` the ray segment (0, t_max) enters, as obvhs's hit mask: bits 24..32 for inner
/// children (at their octant-ordered slot), the unary primitive counts of leaf children in bits 0..24
/// (Ylitie et al. §3.1).
#[inline(always)]
fn intersect_node(node: &CwBvhNode, r: &TraversalRay, t_max: f32) -> u32 {
    let mut entered = entered_children(node, r, t_max);
    if entered == 0 {
        return 0;
    }
    let (child_bits8, bit_index8) = node.get_child_and_index_bits(r.oct_inv4);
    let mut hits = 0u32;
    while entered != 0 {
        let c = entered.trailing_zeros();
        entered &= entered - 1;
        let bits = ((child_bits8 >> (8 * c)) & 0xff) as u32;
        let index = ((bit_index8 >> (8 * c)) & 0xff) as u32;
        hits |= bits << index;
    }
    hits
}

// The AVX2 node test loads the node's fields by offset; these are obvhs's `repr(C)` layout.
#[cfg(target_arch = "x86_64")]
const _: () = {
    use std::mem::{offset_of, size_of};
    assert!(size_of::<CwBvhNode>() == 80);
    assert!(offset_of!(CwBvhNode, p) == 0 && offset_of!(CwBvhNode, e) == 12);
    assert!(offset_of!(CwBvhNode, child_meta) == 24);
    assert!(offset_of!(CwBvhNode, child_min_x) == 32 && offset_of!(CwBvhNode, child_max_x) == 40);
    assert!(offset_of!(CwBvhNode, child_min_y) == 48 && offset_of!(CwBvhNode, child_max_y) == 56);
    assert!(offset_of!(CwBvhNode, child_min_z) == 64 && offset_of!(CwBvhNode, child_max_z) == 72);
};

/// [`intersect_node`] with AVX2: the eight children in one 256-bit register. Each axis's 16 plane bytes
/// (min, max) are one load, ordered (near, far) by a byte shuffle that follows the direction's sign, and
/// widened to floats eight at a time; the node's origin and scale are transformed by the ray in one 4-wide
/// multiply; the hit mask is built without a loop from the eight `child_meta` bytes (obvhs's
/// `get_child_and_index_bits`, lane by lane): every child's bits shifted by its own index (`vpsllvd`),
/// masked by the slab test and OR-reduced. The arithmetic and the operand order of every `max`/`min` are
/// those of the SSE2 version (a multiply and an add, not a fused multiply-add), so both give bitwise the
/// same masks.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn intersect_node_avx2(node: &CwBvhNode, r: &TraversalRay, t_max: f32) -> u32 {
    use std::arch::x86_64::*;
    let base = (node as *const CwBvhNode).cast::<u8>();
    // SAFETY: every load reads 8 or 16 bytes inside the 80-byte node (layout asserted above).
    let (head, meta, x, y, z) = unsafe {
        let at = |offset: usize| base.add(offset).cast::<__m128i>();
        (
            _mm_loadu_si128(at(0)),
            _mm_loadl_epi64(at(24)),
            _mm_loadu_si128(at(32)),
            _mm_loadu_si128(at(48)),
            _mm_loadu_si128(at(64)),
        )
    };
    let inv_d = _mm_setr_ps(r.inv_d.x, r.inv_d.y, r.inv_d.z, 0.0);
    // The scale 2^e of each axis: its exponent byte (node bytes 12..15) shifted into a float's exponent.
    let e_bytes = _mm_setr_epi8(
        12, -1, -1, -1, 13, -1, -1, -1, 14, -1, -1, -1, -1, -1, -1, -1,
    );
    let extent = _mm_castsi128_ps(_mm_slli_epi32::<23>(_mm_shuffle_epi8(head, e_bytes)));
    let a = _mm_mul_ps(extent, inv_d);
    let origin = _mm_setr_ps(r.o.x, r.o.y, r.o.z, 0.0);
    let b = _mm_mul_ps(_mm_sub_ps(_mm_castsi128_ps(head), origin), inv_d);
    let lane = |v: __m128, i: i32| {
        _mm256_permutevar8x32_ps(_mm256_castps128_ps256(v), _mm256_set1_epi32(i))
    };
    // (entry, exit) distances of one axis: the plane bytes swapped to (max, min) for a negative direction.
    let axis = |planes: __m128i, neg: bool, i: i32| {
        let order = _mm_setr_epi8(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let s = _mm_shuffle_epi8(planes, _mm_xor_si128(order, _mm_set1_epi8(8 * neg as i8)));
        let (a, b) = (lane(a, i), lane(b, i));
        let t = |q: __m128i| {
            _mm256_add_ps(
                _mm256_mul_ps(_mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(q)), a),
                b,
            )
        };
        (t(s), t(_mm_unpackhi_epi64(s, s)))
    };
    let (nx, fx) = axis(x, r.neg[0], 0);
    let (ny, fy) = axis(y, r.neg[1], 1);
    let (nz, fz) = axis(z, r.neg[2], 2);
    let enter = _mm256_max_ps(
        _mm256_max_ps(nx, ny),
        _mm256_max_ps(nz, _mm256_setzero_ps()),
    );
    let leave = _mm256_min_ps(
        _mm256_min_ps(fx, fy),
        _mm256_min_ps(fz, _mm256_set1_ps(t_max)),
    );
    let entered = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LE_OQ>(enter, leave));
    // Per child (Ylitie et al. §3.1, obvhs's `child_meta`): an inner child (bits 3 and 4 set) contributes one
    // bit at its slot permuted by the octant, a leaf its unary primitive count at its primitive offset.
    let meta = _mm256_cvtepu8_epi32(meta);
    let inner = _mm256_cmpeq_epi32(
        _mm256_and_si256(meta, _mm256_set1_epi32(0x18)),
        _mm256_set1_epi32(0x18),
    );
    let octant = _mm256_set1_epi32((r.oct_inv4 & 0xff) as i32);
    let index = _mm256_and_si256(
        _mm256_xor_si256(meta, _mm256_and_si256(inner, octant)),
        _mm256_set1_epi32(0x1f),
    );
    let bits = _mm256_srli_epi32::<5>(meta);
    let h = _mm256_and_si256(_mm256_sllv_epi32(bits, index), entered);
    let h = _mm_or_si128(_mm256_castsi256_si128(h), _mm256_extracti128_si256::<1>(h));
    let h = _mm_or_si128(h, _mm_shuffle_epi32::<0b01_00_11_10>(h));
    let h = _mm_or_si128(h, _mm_shuffle_epi32::<0b10_11_00_01>(h));
    _mm_cvtsi128_si32(h) as u32
}

/// Which node test and bit-counting the traversal uses, chosen once per [`super::Accel`] at run time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// The baseline: SSE2 on x86-64 (part of every x86-64 CPU), a scalar loop on other targets.
    Baseline,
    /// AVX2, on x86-64 CPUs that have it, with FMA, BMI1/2, LZCNT and POPCNT (x86-64-v3 less F16C and MOVBE:
    /// every CPU with AVX2 has the others; `lzcnt`/`popcnt` shorten the traversal loop's bit scans). The
    /// functions compiled for it say `#[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]`, the
    /// features [`Kernel::is_available`] checks.
    Avx2,
}

impl Kernel {
    /// Whether this CPU can run the kernel.
    pub fn is_available(self) -> bool {
        match self {
            Kernel::Baseline => true,
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => {
                is_x86_feature_detected!("avx2")
                    && is_x86_feature_detected!("fma")
                    && is_x86_feature_detected!("bmi1")
                    && is_x86_feature_detected!("bmi2")
                    && is_x86_feature_detected!("lzcnt")
                    && is_x86_feature_detected!("popcnt")
            }
            #[cfg(not(target_arch = "x86_64"))]
            Kernel::Avx2 => false,
        }
    }

    /// Every kernel this CPU can run (for tests that compare them).
    pub fn available() -> Vec<Kernel> {
        [Kernel::Baseline, Kernel::Avx2]
            .into_iter()
            .filter(|k| k.is_available())
            .collect()
    }

    /// The fastest kernel this CPU can run, unless the environment variable `VEACH_BVH_KERNEL=baseline`
    /// asks for the baseline (to compare the two in a whole render).
    pub fn best() -> Kernel {
        if std::env::var_os("VEACH_BVH_KERNEL").is_some_and(|v| v == "baseline") {
            return Kernel::Baseline;
        }
        if Kernel::Avx2.is_available() {
            Kernel::Avx2
        } else {
            Kernel::Baseline
        }
    }
}

/// A node test, and a count of set bits in a byte, as [`traverse`] uses them. Implemented by zero-sized
/// tokens; a token's existence proves the CPU has what its methods need.
pub trait NodeTest: Copy {
    fn intersect_node(self, node: &CwBvhNode, r: &TraversalRay, t_max: f32) -> u32;
    fn count_ones8(self, x: u8) -> u32;
}

/// The baseline kernel (always available).
#[derive(Clone, Copy)]
pub struct BaselineTest;

impl NodeTest for BaselineTest {
    #[inline(always)]
    fn intersect_node(self, node: &CwBvhNode, r: &TraversalRay, t_max: f32) -> u32 {
        intersect_node(node, r, t_max)
    }
    #[inline(always)]
    fn count_ones8(self, x: u8) -> u32 {
        u32::from(POPCOUNT8[x as usize])
    }
}

/// The AVX2 kernel: only made by [`Avx2Test::new`] inside a function compiled with the features of
/// [`Kernel::Avx2`], so its methods run on a CPU with those features.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub struct Avx2Test(());

#[cfg(target_arch = "x86_64")]
impl Avx2Test {
    /// The token, which only a function compiled with the AVX2 features (and so only called on a CPU that
    /// has them) can make.
    #[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
    #[inline]
    pub fn new() -> Self {
        Avx2Test(())
    }
}

#[cfg(target_arch = "x86_64")]
impl NodeTest for Avx2Test {
    #[inline(always)]
    fn intersect_node(self, node: &CwBvhNode, r: &TraversalRay, t_max: f32) -> u32 {
        // SAFETY: an `Avx2Test` exists only where the CPU has AVX2 (see `Avx2Test::new`).
        unsafe { intersect_node_avx2(node, r, t_max) }
    }
    #[inline(always)]
    fn count_ones8(self, x: u8) -> u32 {
        x.count_ones()
    }
}

/// What the primitive callback tells the traversal.
pub enum Visit {
    /// Keep going with this (possibly shortened) segment end.
    Continue(f32),
    /// Stop: the query is answered (an occluder was found).
    Stop,
}

/// The depth of `bvh` (1 for a root alone), which bounds the traversal stack: an entry is pushed only when
/// descending from a node, and only for that node's group.
pub fn depth(bvh: &CwBvh) -> usize {
    if bvh.nodes.is_empty() {
        return 0;
    }
    let mut deepest = 0;
    let mut todo = vec![(0u32, 1usize)];
    while let Some((n, d)) = todo.pop() {
        deepest = deepest.max(d);
        let node = &bvh.nodes[n as usize];
        for c in 0..8 {
            if node.imask & (1 << c) != 0 {
                todo.push((node.child_node_index(c), d + 1));
            }
        }
    }
    deepest
}

/// A traversal stack entry: a node group (index of the first child node, hit mask).
pub type StackEntry = (u32, u32);

/// Stack entries that fit every BVH no deeper than this without allocating; deeper trees (none seen in
/// practice: a million triangles give about 10 levels) need a heap stack of [`depth`] entries.
pub const STACK_SIZE: usize = 32;

/// Walks `bvh` front to back along the ray (0, t_max), calling `prim(slot, t_max)` for every primitive slot
/// (an index into `bvh.primitive_indices`) in an entered leaf. `stack` needs [`depth`]`(bvh)` entries.
/// Returns true if a callback stopped the walk.
#[inline(always)]
pub fn traverse<K: NodeTest>(
    kernel: K,
    bvh: &CwBvh,
    r: &TraversalRay,
    mut t_max: f32,
    stack: &mut [StackEntry],
    mut prim: impl FnMut(u32, f32) -> Visit,
) -> bool {
    if bvh.nodes.is_empty() {
        return false;
    }
    let mut depth = 0usize;
    // The current node group, starting with the root alone as an inner child at the highest slot, and the
    // current primitive group: (first slot, unary mask of the slots to test).
    let mut group: StackEntry = (0, 0x8000_0000);
    let mut prims = (0u32, 0u32);
    loop {
        while prims.1 != 0 {
            let bit = 31 - prims.1.leading_zeros();
            prims.1 &= !(1u32 << bit);
            match prim(prims.0 + bit, t_max) {
                Visit::Continue(t) => t_max = t,
                Visit::Stop => return true,
            }
        }
        if group.1 & 0xff00_0000 != 0 {
            let hits = group.1;
            let bit = 31 - hits.leading_zeros();
            group.1 &= !(1u32 << bit);
            if group.1 & 0xff00_0000 != 0 {
                stack[depth] = group;
                depth += 1;
            }
            // Children are stored in slot order; the hit bit is the slot permuted by the octant, and the
            // node's inner children are counted below the slot (the low byte of the mask is its imask).
            let slot = (bit - 24) ^ (r.oct_inv4 & 0xff);
            let below = (hits & !(u32::MAX << slot)) as u8;
            let child = group.0 + kernel.count_ones8(below);
            let node = &bvh.nodes[child as usize];
            let h = kernel.intersect_node(node, r, t_max);
            group = (node.child_base_idx, (h & 0xff00_0000) | node.imask as u32);
            prims = (node.primitive_base_idx, h & 0x00ff_ffff);
        } else {
            group = (0, 0);
        }
        if prims.1 == 0 && group.1 & 0xff00_0000 == 0 {
            if depth == 0 {
                return false;
            }
            depth -= 1;
            group = stack[depth];
        }
    }
}

// The tests compare the AVX2 kernel with the baseline: x86-64 only.
#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;
    use obvhs::{triangle::Triangle, BvhBuildParams};
    use std::time::Duration;

    /// A CWBVH over `n` random triangles of a small linear congruential generator, and that generator.
    fn random_bvh(n: usize) -> (CwBvh, impl FnMut() -> f32) {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut p = || Vec3::new(next(), next(), next()) * 20.0 - 10.0;
        let tris: Vec<Triangle> = (0..n)
            .map(|_| {
                let c = p();
                Triangle {
                    v0: c.into(),
                    v1: (c + 0.1 * p()).into(),
                    v2: (c + 0.1 * p()).into(),
                }
            })
            .collect();
        let mut build_time = Duration::ZERO;
        let bvh = obvhs::cwbvh::builder::build_cwbvh_from_tris(
            &tris,
            BvhBuildParams::medium_build(),
            &mut build_time,
        );
        (bvh, next)
    }

    /// The hit masks of every node for `rays` with the AVX2 kernel, compiled for it.
    #[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
    fn avx2_masks(bvh: &CwBvh, rays: &[(TraversalRay, f32)]) -> Vec<u32> {
        let k = Avx2Test::new();
        let mut out = Vec::new();
        for (r, t_max) in rays {
            out.extend(bvh.nodes.iter().map(|n| k.intersect_node(n, r, *t_max)));
        }
        out
    }

    #[test]
    fn avx2_node_test_gives_the_baseline_masks() {
        if !Kernel::Avx2.is_available() {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        }
        let (bvh, mut next) = random_bvh(3000);
        assert!(bvh.nodes.len() > 100);
        let mut rays = Vec::new();
        for i in 0..300 {
            let o = Vec3::new(next(), next(), next()) * 24.0 - 12.0;
            let mut d = Vec3::new(next(), next(), next()) * 2.0 - 1.0;
            // every octant, and zero / negative-zero components
            match i % 5 {
                0 => d.x = 0.0,
                1 => d.y = -0.0,
                _ => {}
            }
            let t_max = [f32::INFINITY, 3.0 * next(), 0.0][i % 3];
            rays.push((TraversalRay::new(o, d), t_max));
        }
        let base: Vec<u32> = rays
            .iter()
            .flat_map(|(r, t_max)| {
                bvh.nodes
                    .iter()
                    .map(|n| BaselineTest.intersect_node(n, r, *t_max))
            })
            .collect();
        // SAFETY: the CPU has the features (checked above).
        let avx2 = unsafe { avx2_masks(&bvh, &rays) };
        assert_eq!(base.len(), avx2.len());
        let differ = base.iter().zip(&avx2).filter(|(a, b)| a != b).count();
        assert_eq!(differ, 0, "{differ} of {} node masks differ", base.len());
        // the comparison means something only if masks are mixed: some nodes entered, some not
        let entered = base.iter().filter(|&&m| m != 0).count();
        assert!(
            entered > base.len() / 100 && entered < base.len() / 2,
            "{entered}"
        );
    }
}
