//! veach's own wide BVH over triangles: a binary BVH built by obvhs (PLOC, Meister and Bittner, "Parallel
//! Locally-Ordered Clustering for Bounding Volume Hierarchy Construction", IEEE TVCG 2018, with obvhs's
//! reinsertion pass), one triangle per leaf, collapsed here into [`WIDTH`]-wide nodes whose child boxes are
//! plain `f32` in structure-of-arrays layout (min/max x, y, z of all children, then the child references),
//! so one node test is a handful of SIMD operations on all children with nothing to decode.
//!
//! **Collapse** (the greedy scheme of Wald, Benthin and Boulos, "Getting Rid of Packets", IRT 2008, §3, and
//! Embree's BVH-N builders, with leaf sizes chosen by the surface area heuristic of MacDonald and Booth 1990):
//! bottom-up over the binary tree, every subtree gets the SAH cost of the best choice between one leaf of
//! all its triangles (if at most [`MAX_LEAF`]) and an inner node over its two children's best choices; then,
//! top-down, a wide node starts from a binary node's two children and repeatedly opens the child of largest
//! surface area that is not a leaf, until it has [`WIDTH`] children; when only leaves are left and slots are
//! still free, the largest leaf of several triangles is split into its two binary children instead (a free
//! slot costs the node test nothing, a smaller leaf saves triangle tests). A leaf's triangles are stored
//! contiguously, in the order the traversal meets the leaves of the tree.
//!
//! **Traversal**: a stack of (child, entry distance); closest hit visits the entered children near to far
//! (the hit lanes sorted by entry distance, the nearest taken at once, the others pushed farthest first) and
//! drops popped children whose entry lies beyond the current closest hit; any hit (occlusion) stops at the
//! first triangle hit. The slab test is the robust one of Ize, "Robust BVH Ray Traversal", JCGT 2(2), 2013
//! (pbrt-v3 §3.9.2): exit distances are scaled up by 1 + 2γ₃ so floating-point rounding never lets a ray
//! slip between a box and the triangle it bounds.
use super::{TriangleData, WatertightRay};
use glam::Vec3;
use obvhs::{bvh2::Bvh2, triangle::Triangle, BvhBuildParams};
use std::mem::MaybeUninit;
use std::time::Duration;

/// Children per node.
pub const WIDTH: usize = 8;

/// Most triangles in one leaf (a child slot of a node): the SAH chooses the leaves up to this size (at most
/// 16, the leaf reference's count field).
pub const MAX_LEAF: usize = 12;

/// SAH cost of a binary node collapsed into a wide node, relative to one triangle test ([`SAH_TRIANGLE_COST`]).
/// Measured, not modelled (benches/README.md, "Ray queries, session 6"): on the 1M-triangle benchmark 5
/// (leaves of 3.2 triangles on average, 44,000 nodes, 10 MB) beat 1 (1.9 triangles, 176,000 nodes, 39 MB) on
/// every ray set, most on incoherent and shadow rays, whose node fetches miss the caches.
const SAH_NODE_COST: f32 = 5.0;
/// SAH cost of one ray/triangle test.
const SAH_TRIANGLE_COST: f32 = 1.0;

/// Largest inverse direction component used by the slab tests: |1/d| is clamped here so that a zero
/// component gives no NaN (0 · ∞) in `(plane − o) / d`; a component this small moves the ray by 1e-20 per
/// unit of `t`, i.e. not at all at any distance a scene can have.
pub const MAX_INV_DIR: f32 = 1e20;

/// 1 + 2γ₃ with γₙ = nε / (1 − nε), ε = 2⁻²⁴ (pbrt-v3 §3.9.2, Ize 2013): the slab test's exit distances
/// (and `t_max`) are multiplied by this, which covers the rounding of `(plane − o) · (1/d)` and of 1/d.
const ROBUST_EXIT: f32 = 1.0 + 2.0 * (3.0 * f32::EPSILON * 0.5) / (1.0 - 3.0 * f32::EPSILON * 0.5);

/// A child reference: an inner node (its index), a leaf (bit 31 set: first triangle slot in bits 0..27, the
/// number of triangles less one in bits 27..31) or an empty slot ([`EMPTY`], whose box no ray enters).
type ChildRef = u32;
const LEAF: u32 = 1 << 31;
const LEAF_FIRST_BITS: u32 = 27;

/// Most triangles one wide BVH holds: a leaf's first triangle has [`LEAF_FIRST_BITS`] bits.
pub const MAX_TRIANGLES: usize = (1 << LEAF_FIRST_BITS) - 1;
const EMPTY: ChildRef = u32::MAX;

/// One wide node: the boxes of its [`WIDTH`] children in structure-of-arrays layout and their references.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(32))]
pub struct Node {
    /// Rows min x, max x, min y, max y, min z, max z (row `2 · axis + is_max`), one column per child; an
    /// empty slot has min +∞ and max −∞.
    bounds: [[f32; WIDTH]; 6],
    children: [ChildRef; WIDTH],
}

const EMPTY_NODE: Node = Node {
    bounds: [
        [f32::INFINITY; WIDTH],
        [f32::NEG_INFINITY; WIDTH],
        [f32::INFINITY; WIDTH],
        [f32::NEG_INFINITY; WIDTH],
        [f32::INFINITY; WIDTH],
        [f32::NEG_INFINITY; WIDTH],
    ],
    children: [EMPTY; WIDTH],
};

/// The wide BVH over a set of triangles.
pub struct WideBvh {
    /// The nodes, the root first.
    pub nodes: Vec<Node>,
    /// For every triangle slot (the order leaves reference them), the index of the triangle given to
    /// [`build`].
    pub order: Vec<u32>,
    /// Stack entries the traversal needs at most ([`WIDTH`] − 1 per level below the root, and one).
    pub stack_size: usize,
}

/// Surface area over two (the SAH's relative probability of a ray hitting the box).
fn half_area(b: &obvhs::aabb::Aabb) -> f32 {
    let d = b.max - b.min;
    if d.x < 0.0 {
        return 0.0;
    }
    d.x * d.y + d.y * d.z + d.z * d.x
}

/// The wide BVH over `tris` (at least one). Primitive bounds only: the triangles are not split.
pub fn build(tris: &[Triangle]) -> WideBvh {
    assert!(!tris.is_empty());
    assert!(
        tris.len() <= MAX_TRIANGLES,
        "at most 2^27 - 1 triangles in one BVH"
    );
    let mut params = BvhBuildParams::medium_build();
    params.max_prims_per_leaf = 1;
    params.pre_split = false; // keep primitive_indices a permutation of the triangles
    let mut build_time = Duration::ZERO;
    let bvh2 = obvhs::bvh2::builder::build_bvh2_from_tris(tris, params, &mut build_time);
    collapse(&bvh2)
}

/// What the bottom-up SAH pass decided for one binary node.
#[derive(Clone, Copy, Default)]
struct Choice {
    /// Triangles in the subtree.
    count: u32,
    /// SAH cost of the subtree (unnormalised: surface areas times costs).
    cost: f32,
    /// Whether the subtree becomes one leaf.
    leaf: bool,
}

/// Children of binary inner node `n`.
fn bvh2_children(bvh2: &Bvh2, n: usize) -> [usize; 2] {
    let f = bvh2.nodes[n].first_index as usize;
    [f, f + 1]
}

fn collapse(bvh2: &Bvh2) -> WideBvh {
    let nodes2 = &bvh2.nodes;
    // Bottom-up SAH choices, over a post-order of the binary tree (explicit stack: no recursion depth limit).
    let mut choice = vec![Choice::default(); nodes2.len()];
    let mut todo = vec![(0usize, false)];
    while let Some((n, children_done)) = todo.pop() {
        let node = &nodes2[n];
        let area = half_area(node.aabb());
        if node.is_leaf() {
            let count = node.prim_count;
            choice[n] = Choice {
                count,
                cost: SAH_TRIANGLE_COST * count as f32 * area,
                leaf: true,
            };
        } else if !children_done {
            todo.push((n, true));
            for c in bvh2_children(bvh2, n) {
                todo.push((c, false));
            }
        } else {
            let [l, r] = bvh2_children(bvh2, n).map(|c| choice[c]);
            let count = l.count + r.count;
            let inner = SAH_NODE_COST * area + l.cost + r.cost;
            let leaf = SAH_TRIANGLE_COST * count as f32 * area;
            choice[n] = if count as usize <= MAX_LEAF && leaf <= inner {
                Choice {
                    count,
                    cost: leaf,
                    leaf: true,
                }
            } else {
                Choice {
                    count,
                    cost: inner,
                    leaf: false,
                }
            };
        }
    }

    let mut bvh = WideBvh {
        nodes: vec![EMPTY_NODE],
        order: Vec::with_capacity(bvh2.primitive_indices.len()),
        stack_size: 1,
    };
    // Top-down: (binary node, wide node it opens, depth of that wide node).
    let mut work = vec![(0usize, 0usize, 1usize)];
    let mut depth = 1;
    while let Some((n, wide, d)) = work.pop() {
        depth = depth.max(d);
        // the children of the wide node: open the largest non-leaf child until WIDTH
        // (binary node, whether it becomes a leaf)
        let mut kids: Vec<(usize, bool)> = if choice[n].leaf {
            vec![(n, true)]
        } else {
            bvh2_children(bvh2, n).map(|c| (c, choice[c].leaf)).to_vec()
        };
        let area = |k: usize| half_area(nodes2[k].aabb());
        while kids.len() < WIDTH {
            // open the largest inner child; when all are leaves, split the largest leaf of several triangles
            // (its slots would stay empty otherwise)
            let largest = |leaves: bool| {
                kids.iter()
                    .enumerate()
                    .filter(|(_, &(k, leaf))| leaf == leaves && !nodes2[k].is_leaf())
                    .max_by(|a, b| area(a.1 .0).total_cmp(&area(b.1 .0)))
                    .map(|(i, _)| i)
            };
            let Some(i) = largest(false).or_else(|| largest(true)) else {
                break;
            };
            let (k, leaf) = kids.swap_remove(i);
            kids.extend(bvh2_children(bvh2, k).map(|c| (c, leaf || choice[c].leaf)));
        }
        for (slot, &(k, leaf)) in kids.iter().enumerate() {
            let b = nodes2[k].aabb();
            for axis in 0..3 {
                bvh.nodes[wide].bounds[2 * axis][slot] = b.min[axis];
                bvh.nodes[wide].bounds[2 * axis + 1][slot] = b.max[axis];
            }
            bvh.nodes[wide].children[slot] = if leaf {
                let first = bvh.order.len() as u32;
                gather(bvh2, k, &mut bvh.order);
                let count = bvh.order.len() as u32 - first;
                assert!((1..=16).contains(&count), "a leaf of {count} triangles");
                LEAF | (count - 1) << LEAF_FIRST_BITS | first
            } else {
                let child = bvh.nodes.len();
                bvh.nodes.push(EMPTY_NODE);
                work.push((k, child, d + 1));
                child as u32
            };
        }
    }
    bvh.stack_size = depth * (WIDTH - 1) + 1;
    bvh
}

/// Appends the triangles of the binary subtree `n` to `out`, left to right.
fn gather(bvh2: &Bvh2, n: usize, out: &mut Vec<u32>) {
    let mut todo = vec![n];
    while let Some(n) = todo.pop() {
        let node = &bvh2.nodes[n];
        if node.is_leaf() {
            let f = node.first_index as usize;
            out.extend_from_slice(&bvh2.primitive_indices[f..f + node.prim_count as usize]);
        } else {
            let [l, r] = bvh2_children(bvh2, n);
            todo.push(r);
            todo.push(l);
        }
    }
}

/// What a traversal needs of the ray, computed once per ray.
#[derive(Clone, Copy)]
pub struct TraversalRay {
    o: [f32; 3],
    inv_d: [f32; 3],
    /// Per axis, the row of [`Node::bounds`] the ray enters a box by: the min row for a positive direction,
    /// the max row when the direction's sign bit is set (so −0 behaves like a tiny negative component); the
    /// exit row is `near ^ 1`.
    near: [usize; 3],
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
        let near = |axis: usize, x: f32| 2 * axis + x.is_sign_negative() as usize;
        TraversalRay {
            o: o.to_array(),
            inv_d: [inv(d.x), inv(d.y), inv(d.z)],
            near: [near(0, d.x), near(1, d.y), near(2, d.z)],
            tri: WatertightRay::new(o, d),
        }
    }
}

/// The node test of one kernel: which children of `node` the ray segment (0, t_max) enters (bit i for child
/// i), with every child's entry distance written to `t_enter` (meaningful for the entered ones). Implemented
/// by zero-sized tokens; a token's existence proves the CPU has what its method needs.
pub trait NodeTest: Copy {
    fn intersect(
        self,
        node: &Node,
        r: &TraversalRay,
        t_max: f32,
        t_enter: &mut [f32; WIDTH],
    ) -> u32;
}

/// The baseline kernel (always available): SSE2 on x86-64, four children at a time.
#[derive(Clone, Copy)]
pub struct BaselineTest;

impl NodeTest for BaselineTest {
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn intersect(
        self,
        node: &Node,
        r: &TraversalRay,
        t_max: f32,
        t_enter: &mut [f32; WIDTH],
    ) -> u32 {
        use std::arch::x86_64::*;
        let mut mask = 0;
        for c in (0..WIDTH).step_by(4) {
            // SAFETY: SSE2 is part of the x86-64 baseline; every load and store is of four floats inside a
            // row of WIDTH (a multiple of 4) floats.
            unsafe {
                let row = |i: usize| _mm_loadu_ps(node.bounds[i].as_ptr().add(c));
                let slab = |axis: usize, row_i: usize| {
                    _mm_mul_ps(
                        _mm_sub_ps(row(row_i), _mm_set1_ps(r.o[axis])),
                        _mm_set1_ps(r.inv_d[axis]),
                    )
                };
                let (nx, ny, nz) = (slab(0, r.near[0]), slab(1, r.near[1]), slab(2, r.near[2]));
                let (fx, fy, fz) = (
                    slab(0, r.near[0] ^ 1),
                    slab(1, r.near[1] ^ 1),
                    slab(2, r.near[2] ^ 1),
                );
                let enter = _mm_max_ps(_mm_max_ps(nx, ny), _mm_max_ps(nz, _mm_setzero_ps()));
                let leave = _mm_mul_ps(
                    _mm_min_ps(_mm_min_ps(fx, fy), _mm_min_ps(fz, _mm_set1_ps(t_max))),
                    _mm_set1_ps(ROBUST_EXIT),
                );
                _mm_storeu_ps(t_enter.as_mut_ptr().add(c), enter);
                mask |= (_mm_movemask_ps(_mm_cmple_ps(enter, leave)) as u32) << c;
            }
        }
        mask
    }

    /// Portable version of the SSE2 test: the same arithmetic, one child at a time.
    #[cfg(not(target_arch = "x86_64"))]
    #[inline(always)]
    fn intersect(
        self,
        node: &Node,
        r: &TraversalRay,
        t_max: f32,
        t_enter: &mut [f32; WIDTH],
    ) -> u32 {
        // `if a > b { a } else { b }`: the same as `maxps` (the second operand when either is NaN)
        let max = |a: f32, b: f32| if a > b { a } else { b };
        let min = |a: f32, b: f32| if a < b { a } else { b };
        let mut mask = 0;
        for i in 0..WIDTH {
            let slab = |axis: usize, row: usize| (node.bounds[row][i] - r.o[axis]) * r.inv_d[axis];
            let enter = max(
                max(slab(0, r.near[0]), slab(1, r.near[1])),
                max(slab(2, r.near[2]), 0.0),
            );
            let leave = min(
                min(slab(0, r.near[0] ^ 1), slab(1, r.near[1] ^ 1)),
                min(slab(2, r.near[2] ^ 1), t_max),
            ) * ROBUST_EXIT;
            t_enter[i] = enter;
            mask |= ((enter <= leave) as u32) << i;
        }
        mask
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

/// The AVX2 node test: eight children per 256-bit register, the operations (and operand order of every
/// `max`/`min`) of the SSE2 test, so both give bitwise the same masks and distances.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
#[inline]
fn intersect_avx2(node: &Node, r: &TraversalRay, t_max: f32, t_enter: &mut [f32; WIDTH]) -> u32 {
    use std::arch::x86_64::*;
    const { assert!(WIDTH.is_multiple_of(8)) };
    let mut mask = 0;
    for c in (0..WIDTH).step_by(8) {
        // SAFETY: every load and store is of eight floats inside a row of WIDTH (a multiple of 8) floats.
        unsafe {
            let row = |i: usize| _mm256_loadu_ps(node.bounds[i].as_ptr().add(c));
            let slab = |axis: usize, row_i: usize| {
                _mm256_mul_ps(
                    _mm256_sub_ps(row(row_i), _mm256_set1_ps(r.o[axis])),
                    _mm256_set1_ps(r.inv_d[axis]),
                )
            };
            let (nx, ny, nz) = (slab(0, r.near[0]), slab(1, r.near[1]), slab(2, r.near[2]));
            let (fx, fy, fz) = (
                slab(0, r.near[0] ^ 1),
                slab(1, r.near[1] ^ 1),
                slab(2, r.near[2] ^ 1),
            );
            let enter = _mm256_max_ps(
                _mm256_max_ps(nx, ny),
                _mm256_max_ps(nz, _mm256_setzero_ps()),
            );
            let leave = _mm256_mul_ps(
                _mm256_min_ps(
                    _mm256_min_ps(fx, fy),
                    _mm256_min_ps(fz, _mm256_set1_ps(t_max)),
                ),
                _mm256_set1_ps(ROBUST_EXIT),
            );
            _mm256_storeu_ps(t_enter.as_mut_ptr().add(c), enter);
            mask |= (_mm256_movemask_ps(_mm256_cmp_ps::<_CMP_LE_OQ>(enter, leave)) as u32) << c;
        }
    }
    mask
}

#[cfg(target_arch = "x86_64")]
impl NodeTest for Avx2Test {
    #[inline(always)]
    fn intersect(
        self,
        node: &Node,
        r: &TraversalRay,
        t_max: f32,
        t_enter: &mut [f32; WIDTH],
    ) -> u32 {
        // SAFETY: an `Avx2Test` exists only where the CPU has AVX2 (see `Avx2Test::new`).
        unsafe { intersect_avx2(node, r, t_max, t_enter) }
    }
}

/// Which node test the traversal uses, chosen once per [`super::Accel`] at run time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kernel {
    /// The baseline: SSE2 on x86-64 (part of every x86-64 CPU), a scalar loop on other targets.
    Baseline,
    /// AVX2, on x86-64 CPUs that have it, with FMA, BMI1/2, LZCNT and POPCNT (x86-64-v3 less F16C and MOVBE:
    /// every CPU with AVX2 has the others; `tzcnt` shortens the traversal loop's bit scans). The functions
    /// compiled for it say `#[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]`, the features
    /// [`Kernel::is_available`] checks.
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

/// A traversal stack entry: a child and the distance at which the ray enters its box.
pub type StackEntry = MaybeUninit<(ChildRef, f32)>;

/// Stack entries that fit every BVH no deeper than 36 levels without allocating (a million triangles give
/// about 10); deeper trees need a heap stack of [`WideBvh::stack_size`] entries.
pub const STACK_SIZE: usize = 36 * (WIDTH - 1) + 1;

/// The triangle slots of a leaf reference: `first..first + count`.
#[inline(always)]
fn leaf_range(c: ChildRef) -> (u32, u32) {
    (
        c & ((1 << LEAF_FIRST_BITS) - 1),
        ((c & !LEAF) >> LEAF_FIRST_BITS) + 1,
    )
}

/// The closest hit along the ray (0, t_max): walks `bvh` near to far, calling `leaf(first, count, t_max)`
/// for every entered leaf (triangle slots `first..first + count`), which returns the new (possibly
/// shortened) `t_max`. `stack` needs [`WideBvh::stack_size`] entries.
#[inline(always)]
pub fn closest<K: NodeTest>(
    kernel: K,
    bvh: &WideBvh,
    r: &TraversalRay,
    mut t_max: f32,
    stack: &mut [StackEntry],
    mut leaf: impl FnMut(u32, u32, f32) -> f32,
) {
    assert!(stack.len() >= bvh.stack_size);
    let mut t_enter = [0.0; WIDTH];
    let mut sp = 0usize;
    let mut cur: ChildRef = 0;
    loop {
        if cur & LEAF == 0 {
            let node = &bvh.nodes[cur as usize];
            let mut mask = kernel.intersect(node, r, t_max, &mut t_enter);
            if mask != 0 {
                let i = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                if mask == 0 {
                    cur = node.children[i];
                    continue;
                }
                // Two or more: onto the stack sorted by entry distance, the nearest on top (insertion sort).
                let base = sp;
                let mut push = |c: ChildRef, d: f32| {
                    let mut p = sp;
                    // SAFETY (both blocks): indices below `sp` were written; `sp` stays below
                    // `bvh.stack_size` (at most WIDTH − 1 entries per level, plus the one popped at once),
                    // which `stack.len()` is at least (asserted above).
                    unsafe {
                        while p > base && stack.get_unchecked(p - 1).assume_init().1 < d {
                            *stack.get_unchecked_mut(p) = *stack.get_unchecked(p - 1);
                            p -= 1;
                        }
                        stack.get_unchecked_mut(p).write((c, d));
                    }
                    sp += 1;
                };
                push(node.children[i], t_enter[i]);
                while mask != 0 {
                    let j = mask.trailing_zeros() as usize;
                    mask &= mask - 1;
                    push(node.children[j], t_enter[j]);
                }
                sp -= 1;
                // SAFETY: `sp` was just written (above).
                cur = unsafe { stack.get_unchecked(sp).assume_init().0 };
                continue;
            }
        } else {
            let (first, count) = leaf_range(cur);
            t_max = leaf(first, count, t_max);
        }
        // Pop the nearest child not beyond the closest hit so far.
        loop {
            if sp == 0 {
                return;
            }
            sp -= 1;
            // SAFETY: every entry below the old `sp` was written.
            let (c, d) = unsafe { stack.get_unchecked(sp).assume_init() };
            if d <= t_max * ROBUST_EXIT {
                cur = c;
                break;
            }
        }
    }
}

/// Whether `leaf(first, count, t_max)` returns true for any leaf the ray (0, t_max) enters (the occlusion
/// query: stops there). The walk is [`closest`]'s, near to far, which meets an occluder sooner than child
/// order does; a hit sets its `t_max` to −∞, which no box is entered by and every stacked child is dropped
/// at. `stack` needs [`WideBvh::stack_size`] entries.
#[inline(always)]
pub fn any<K: NodeTest>(
    kernel: K,
    bvh: &WideBvh,
    r: &TraversalRay,
    t_max: f32,
    stack: &mut [StackEntry],
    mut leaf: impl FnMut(u32, u32, f32) -> bool,
) -> bool {
    let mut hit = false;
    closest(kernel, bvh, r, t_max, stack, |first, count, t_max| {
        if leaf(first, count, t_max) {
            hit = true;
            f32::NEG_INFINITY
        } else {
            t_max
        }
    });
    hit
}

/// The triangle test of a leaf for closest hits: the triangles `first..first + count` of `tris` against
/// the ray, each with the `t_max` shortened by the hits before it; records the last (closest) hit in `found`
/// as (slot, t, b1, b2) and returns the new `t_max`.
#[inline(always)]
pub fn closest_in_leaf(
    tris: &[TriangleData],
    r: &WatertightRay,
    first: u32,
    count: u32,
    mut t_max: f32,
    found: &mut Option<(u32, f32, f32, f32)>,
) -> f32 {
    for slot in first..first + count {
        if let Some((t, b1, b2)) =
            super::intersect_triangle_watertight(&tris[slot as usize], r, t_max)
        {
            *found = Some((slot, t, b1, b2));
            t_max = t;
        }
    }
    t_max
}

/// The triangle test of a leaf for occlusion: whether any of the triangles `first..first + count` of `tris`
/// is hit on (0, t_max).
#[inline(always)]
pub fn any_in_leaf(
    tris: &[TriangleData],
    r: &WatertightRay,
    first: u32,
    count: u32,
    t_max: f32,
) -> bool {
    (first..first + count)
        .any(|slot| super::intersect_triangle_watertight(&tris[slot as usize], r, t_max).is_some())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` random small triangles in a cube of side 20 from a linear congruential generator, and that
    /// generator.
    fn random_tris(n: usize) -> (Vec<Triangle>, impl FnMut() -> f32) {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut p = || Vec3::new(next(), next(), next()) * 20.0 - 10.0;
        let tris = (0..n)
            .map(|_| {
                let c = p();
                Triangle {
                    v0: c.into(),
                    v1: (c + 0.1 * p()).into(),
                    v2: (c + 0.1 * p()).into(),
                }
            })
            .collect();
        (tris, next)
    }

    #[test]
    fn every_triangle_is_in_one_leaf_whose_boxes_contain_it() {
        let (tris, _) = random_tris(5000);
        let bvh = build(&tris);
        let mut seen = vec![0u32; tris.len()];
        for &i in &bvh.order {
            seen[i as usize] += 1;
        }
        assert!(
            seen.iter().all(|&s| s == 1),
            "a triangle not in exactly one slot"
        );
        // walk the tree: every leaf's triangles inside its box and every box inside its parent's
        let mut slots = vec![0u32; tris.len()];
        let mut todo = vec![(0u32, 1usize)];
        let mut deepest = 0;
        while let Some((n, depth)) = todo.pop() {
            deepest = deepest.max(depth);
            let node = &bvh.nodes[n as usize];
            for c in 0..WIDTH {
                let child = node.children[c];
                let lo = Vec3::new(node.bounds[0][c], node.bounds[2][c], node.bounds[4][c]);
                let hi = Vec3::new(node.bounds[1][c], node.bounds[3][c], node.bounds[5][c]);
                if child == EMPTY {
                    assert!(lo.x == f32::INFINITY && hi.x == f32::NEG_INFINITY);
                } else if child & LEAF != 0 {
                    let (first, count) = leaf_range(child);
                    assert!(count as usize <= MAX_LEAF);
                    for s in first..first + count {
                        slots[s as usize] += 1;
                        let t = &tris[bvh.order[s as usize] as usize];
                        for v in [t.v0, t.v1, t.v2] {
                            let v = Vec3::from(v);
                            assert!(
                                v.cmpge(lo).all() && v.cmple(hi).all(),
                                "{v} outside {lo}..{hi}"
                            );
                        }
                    }
                } else {
                    let inner = &bvh.nodes[child as usize];
                    for g in 0..WIDTH {
                        if inner.children[g] != EMPTY {
                            for axis in 0..3 {
                                assert!(inner.bounds[2 * axis][g] >= node.bounds[2 * axis][c]);
                                assert!(
                                    inner.bounds[2 * axis + 1][g] <= node.bounds[2 * axis + 1][c]
                                );
                            }
                        }
                    }
                    todo.push((child, depth + 1));
                }
            }
        }
        assert!(
            slots.iter().all(|&s| s == 1),
            "a slot not in exactly one leaf"
        );
        assert!(bvh.stack_size > deepest * (WIDTH - 1));
        assert!(bvh.nodes.len() > 50);
    }

    /// The masks and entry distances of every node for `rays` with the AVX2 kernel, compiled for it.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
    fn avx2_results(bvh: &WideBvh, rays: &[(TraversalRay, f32)]) -> Vec<(u32, [f32; WIDTH])> {
        let k = Avx2Test::new();
        let mut out = Vec::new();
        for (r, t_max) in rays {
            for n in &bvh.nodes {
                let mut t = [0.0; WIDTH];
                let m = k.intersect(n, r, *t_max, &mut t);
                out.push((m, t));
            }
        }
        out
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_node_test_gives_the_baseline_results_bitwise() {
        if !Kernel::Avx2.is_available() {
            eprintln!("no AVX2 on this CPU: nothing to compare");
            return;
        }
        let (tris, mut next) = random_tris(3000);
        let bvh = build(&tris);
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
        let mut base = Vec::new();
        for (r, t_max) in &rays {
            for n in &bvh.nodes {
                let mut t = [0.0; WIDTH];
                let m = BaselineTest.intersect(n, r, *t_max, &mut t);
                base.push((m, t));
            }
        }
        // SAFETY: the CPU has the features (checked above).
        let avx2 = unsafe { avx2_results(&bvh, &rays) };
        assert_eq!(base.len(), avx2.len());
        let differ = base
            .iter()
            .zip(&avx2)
            .filter(|(a, b)| a.0 != b.0 || a.1.map(f32::to_bits) != b.1.map(f32::to_bits))
            .count();
        assert_eq!(differ, 0, "{differ} of {} node results differ", base.len());
        // the comparison means something only if masks are mixed: some nodes entered, some not
        let entered = base.iter().filter(|r| r.0 != 0).count();
        assert!(
            entered > base.len() / 100 && entered < base.len() / 2,
            "{entered}"
        );
    }
}
