//! The 4-wide node: four children's boxes as structure-of-arrays, tested by
//! one SIMD slab test, and a stored child order for each direction octant.
//!
//! A blob carries the binary tree (the SRDH paper's structure, whose counts
//! the cost model and `srdh bench` report) and this wide tree over the same
//! triangle array, which [`occluded`](crate::occluded) traces. The builder
//! collapses the binary tree into wide nodes and gives each wide node, per
//! octant of the ray's direction, the order in which the binary kernels it
//! replaced would have reached its children: the wide traversal then tests
//! the same triangles in the same order as the binary one, in fewer and
//! wider steps.

use crate::geometry::PreparedRay;
use crate::view::MAX_DEPTH;
use crate::Triangle;
use bytemuck::{Pod, Zeroable};
use core::fmt;
use core::mem::MaybeUninit;

/// Children per wide node.
pub const WIDTH: usize = 4;

/// Bits of a child word that hold its index; the six above hold a leaf's
/// triangle count.
pub const INDEX_BITS: u32 = 26;

/// Largest wide-node or triangle index a child word holds: more than a
/// blob's 2 GiB payload can reach (59.7 million triangles at most).
pub const MAX_WIDE_INDEX: u32 = (1 << INDEX_BITS) - 1;

/// Most triangles one leaf child of a wide node holds (six bits of its
/// child word); the builder splits larger binary leaves into several.
pub const MAX_WIDE_LEAF_TRIANGLES: u32 = u32::MAX >> INDEX_BITS;

/// One node of the wide array: 128 bytes, `#[repr(C)]`, `Pod`, 64-byte
/// aligned: two cache lines.
///
/// | bytes    | field    | meaning |
/// |----------|----------|---------|
/// | 0..96    | `bounds` | `bounds[2a]`: the children's lower corners on axis `a`, one lane per slot; `bounds[2a + 1]`: their upper corners |
/// | 96..112  | `child`  | per slot, a child word: see below; 0 for an empty slot |
/// | 112..120 | `order`  | per direction octant, the slots in visiting order, see below |
/// | 120      | `arity`  | children: slots `0..arity` are used (1 ..= 4) |
/// | 121..128 | `reserved` | zero |
///
/// A child word holds a leaf's triangle count (1 ..= 63) in its top six
/// bits and its first triangle in the low [`INDEX_BITS`]; an inner child's
/// word is its wide-node index, count 0. A leaf of 3 triangles from
/// triangle 40: `0b000011_00000000000000000000101000`. One word a child
/// makes each pending traversal entry one `u32`.
///
/// An empty slot (`arity <= slot`) has the box `[+inf, −inf]` on every
/// axis, which the slab test never accepts, so traversal needs no mask.
///
/// `order[octant]`, for the ray whose direction has sign bit `a` set exactly
/// when bit `a` of `octant` is (−0.0 counts as negative, as the binary
/// kernels read it), lists the slots two bits each, first visited in the
/// low bits: `0b00_01_11_10` visits slot 2, then 3, then 1, then 0. It is a
/// permutation of all four slots, empty ones included.
///
/// Nodes are stored in preorder: the root is node 0, and each node's
/// children (slot order) follow it depth first; leaf children's triangle
/// ranges are consecutive in the same order. [`crate::BvhView`] checks all
/// of this.
#[derive(Clone, Copy, PartialEq, Pod, Zeroable)]
#[repr(C, align(64))]
pub struct WideNode {
    /// Lower and upper corners per axis, one lane per child slot.
    pub bounds: [[f32; WIDTH]; 6],
    /// Per slot: the child word (see the type docs).
    pub child: [u32; WIDTH],
    /// Per direction octant: the slots in visiting order, two bits each.
    pub order: [u8; 8],
    /// Slots in use.
    pub arity: u8,
    /// Zero.
    pub reserved: [u8; 7],
}

const _: () = assert!(core::mem::size_of::<WideNode>() == 128);
const _: () = assert!(core::mem::align_of::<WideNode>() == 64);

/// The order byte that visits slots 0, 1, 2, 3 in turn.
pub const IN_SLOT_ORDER: u8 = 0b11_10_01_00;

impl WideNode {
    /// A node with no children yet: every slot empty, every order
    /// [`IN_SLOT_ORDER`].
    pub const EMPTY: WideNode = WideNode {
        bounds: [
            [f32::INFINITY; WIDTH],
            [f32::NEG_INFINITY; WIDTH],
            [f32::INFINITY; WIDTH],
            [f32::NEG_INFINITY; WIDTH],
            [f32::INFINITY; WIDTH],
            [f32::NEG_INFINITY; WIDTH],
        ],
        child: [0; WIDTH],
        order: [IN_SLOT_ORDER; 8],
        arity: 0,
        reserved: [0; 7],
    };

    /// The child word of a leaf over triangles `first .. first + count`
    /// (`count` in 1 ..= [`MAX_WIDE_LEAF_TRIANGLES`], `first` at most
    /// [`MAX_WIDE_INDEX`]; other bits are cut off).
    #[inline]
    #[must_use]
    pub const fn leaf_word(first: u32, count: u32) -> u32 {
        (count << INDEX_BITS) | (first & MAX_WIDE_INDEX)
    }

    /// The child word of inner node `index` (at most [`MAX_WIDE_INDEX`]).
    #[inline]
    #[must_use]
    pub const fn inner_word(index: u32) -> u32 {
        index & MAX_WIDE_INDEX
    }

    /// Slot `slot`'s index: a wide node, or a leaf's first triangle.
    #[inline]
    #[must_use]
    pub const fn slot_index(&self, slot: usize) -> u32 {
        self.child[slot % WIDTH] & MAX_WIDE_INDEX
    }

    /// Slot `slot`'s leaf triangle count; 0 for an inner child.
    #[inline]
    #[must_use]
    pub const fn slot_count(&self, slot: usize) -> u32 {
        self.child[slot % WIDTH] >> INDEX_BITS
    }

    /// The box of slot `slot` as `(min, max)`.
    #[inline]
    #[must_use]
    pub fn slot_box(&self, slot: usize) -> ([f32; 3], [f32; 3]) {
        let s = slot % WIDTH;
        (
            [self.bounds[0][s], self.bounds[2][s], self.bounds[4][s]],
            [self.bounds[1][s], self.bounds[3][s], self.bounds[5][s]],
        )
    }

    /// Set slot `slot`'s box.
    #[inline]
    pub fn set_slot_box(&mut self, slot: usize, min: [f32; 3], max: [f32; 3]) {
        let s = slot % WIDTH;
        for axis in 0..3 {
            self.bounds[2 * axis][s] = min[axis];
            self.bounds[2 * axis + 1][s] = max[axis];
        }
    }

    /// The slots of `order[octant]` in visiting order.
    #[inline]
    #[must_use]
    pub fn visiting_order(&self, octant: usize) -> [usize; WIDTH] {
        let byte = self.order[octant % 8];
        core::array::from_fn(|k| usize::from((byte >> (2 * k)) & 3))
    }
}

impl fmt::Debug for WideNode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut s = f.debug_struct("WideNode");
        s.field("arity", &self.arity);
        for slot in 0..usize::from(self.arity.min(WIDTH as u8)) {
            let (min, max) = self.slot_box(slot);
            let what = if self.slot_count(slot) == 0 {
                "inner"
            } else {
                "leaf"
            };
            s.field(what, &(self.slot_index(slot), self.slot_count(slot), min, max));
        }
        s.field(
            "order",
            &format_args!(
                "[{}]",
                self.order
                    .iter()
                    .map(|b| *b as u32)
                    .fold(0u64, |acc, b| acc << 8 | u64::from(b))
            ),
        )
        .finish()
    }
}

/// What a counted wide traversal did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WideStats {
    /// Wide nodes visited (one SIMD test of all their children each).
    pub nodes: u64,
    /// Child boxes tested: the visited nodes' arities, summed.
    pub boxes: u64,
    /// Ray/triangle tests.
    pub triangles: u64,
}

impl core::ops::AddAssign for WideStats {
    fn add_assign(&mut self, rhs: WideStats) {
        self.nodes += rhs.nodes;
        self.boxes += rhs.boxes;
        self.triangles += rhs.triangles;
    }
}

/// A sink for wide traversal events; the `()` sink compiles away.
pub(crate) trait WideCounter {
    fn node(&mut self, arity: u8);
    fn triangle(&mut self);
}

impl WideCounter for () {
    #[inline(always)]
    fn node(&mut self, _: u8) {}
    #[inline(always)]
    fn triangle(&mut self) {}
}

impl WideCounter for WideStats {
    #[inline(always)]
    fn node(&mut self, arity: u8) {
        self.nodes += 1;
        self.boxes += u64::from(arity);
    }
    #[inline(always)]
    fn triangle(&mut self) {
        self.triangles += 1;
    }
}

/// A pending child: its child word.
type Entry = u32;

/// Stack slots of the wide traversal. Each visited node leaves at most three
/// of its children pending beside the one it continues with, and inner
/// nodes sit above the deepest of at most [`MAX_DEPTH`] levels.
const STACK: usize = 3 * MAX_DEPTH + 1;

/// Any hit through the wide nodes. `wide` and `triangles` must satisfy the
/// invariants [`crate::BvhView`] proves of its wide array.
#[inline(always)]
pub(crate) fn traverse<C: WideCounter>(
    wide: &[WideNode],
    triangles: &[Triangle],
    ray: &PreparedRay,
    counter: &mut C,
) -> bool {
    if wide.is_empty() || !ray.is_traceable() {
        return false;
    }
    traverse_from(wide, triangles, WideNode::inner_word(0), ray, counter)
}

/// Any hit in the subtree of child word `start` (an inner node's or a
/// leaf's, valid in `wide`), for a traceable ray.
#[inline(always)]
pub(crate) fn traverse_from<C: WideCounter>(
    wide: &[WideNode],
    triangles: &[Triangle],
    start: u32,
    ray: &PreparedRay,
    counter: &mut C,
) -> bool {
    let lanes = WideRay::new(ray);
    let octant = (ray.negative_bits() & 0b111) as usize;
    // Uninitialised: zeroing 1.5 KiB per ray would cost more than a short
    // ray's whole traversal; only entries written are ever read.
    let mut stack = [MaybeUninit::<Entry>::uninit(); STACK];
    let mut len = 0usize;
    if start >> INDEX_BITS != 0 {
        return leaf_hits(triangles, start, ray, counter);
    }
    let mut index = start;
    loop {
        // SAFETY: `index` is 0 (the array is non-empty), `start` or an inner
        // child's index, which `BvhView` proved are in bounds.
        let node = unsafe { wide.get_unchecked(index as usize) };
        counter.node(node.arity);
        let hits = lanes.hit_mask(node);
        if hits != 0 {
            // SAFETY: `octant < 8`.
            let order = u32::from(unsafe { *node.order.get_unchecked(octant) });
            // Push the hit children last-visited first, so the first pops
            // first: every slot is written and only a hit one kept, without
            // a branch on the mask.
            for k in (0..WIDTH as u32).rev() {
                let slot = ((order >> (2 * k)) & 3) as usize;
                // SAFETY: `len + 3 < STACK` by the depth bound above, which
                // `BvhView` proved; `slot < WIDTH`.
                unsafe {
                    stack
                        .get_unchecked_mut(len)
                        .write(*node.child.get_unchecked(slot));
                }
                len += (hits >> slot & 1) as usize;
            }
        }
        loop {
            if len == 0 {
                return false;
            }
            len -= 1;
            // SAFETY: entries below `len` were written (each push writes
            // slot `len` before `len` passes it).
            let entry = unsafe { stack.get_unchecked(len).assume_init() };
            if entry >> INDEX_BITS == 0 {
                index = entry;
                break;
            }
            if leaf_hits(triangles, entry, ray, counter) {
                return true;
            }
        }
    }
}

/// Whether `ray` hits a triangle of the leaf whose child word is `leaf`
/// (its range valid in `triangles`), tested in order.
#[inline(always)]
fn leaf_hits<C: WideCounter>(triangles: &[Triangle], leaf: u32, ray: &PreparedRay, counter: &mut C) -> bool {
    let (first, count) = ((leaf & MAX_WIDE_INDEX) as usize, (leaf >> INDEX_BITS) as usize);
    // SAFETY: `BvhView` proved every leaf range is in bounds.
    let leaf = unsafe { triangles.get_unchecked(first..first + count) };
    for triangle in leaf {
        counter.triangle();
        if triangle.intersect(ray).is_some() {
            return true;
        }
    }
    false
}

/// A ray's constants for the four-lane slab test: each lane tests one child
/// with exactly the arithmetic of [`PreparedRay::hits_box`], the near and
/// far planes picked once per ray from the sign of `1/d` (for finite `1/d`
/// the sign picks the smaller product, as the binary test's min does; a
/// zero direction's `1/d` is `+inf` and picks the lower plane, which gives
/// the closed slab in both forms).
struct WideRay {
    origin: [f32; 3],
    inv: [f32; 3],
    /// Index into `bounds` of each axis's near and far planes.
    near: [usize; 3],
    far: [usize; 3],
    tmin: f32,
    tmax: f32,
}

impl WideRay {
    #[inline(always)]
    fn new(ray: &PreparedRay) -> WideRay {
        let (origin, inv) = ray.slab_constants();
        let upper_is_near = |a: usize| usize::from(inv[a].is_sign_negative());
        WideRay {
            origin,
            inv,
            near: core::array::from_fn(|a| 2 * a + upper_is_near(a)),
            far: core::array::from_fn(|a| 2 * a + 1 - upper_is_near(a)),
            tmin: ray.tmin(),
            tmax: ray.tmax(),
        }
    }

    /// Bit `slot` set when the segment touches that slot's box.
    #[cfg(all(target_arch = "x86_64", target_feature = "sse2", not(srdh_portable_slab)))]
    #[inline(always)]
    fn hit_mask(&self, node: &WideNode) -> u32 {
        use core::arch::x86_64::{
            __m128, _mm_add_ps, _mm_andnot_ps, _mm_cmple_ps, _mm_loadu_ps, _mm_max_ps, _mm_min_ps,
            _mm_movemask_ps, _mm_mul_ps, _mm_set1_ps, _mm_sub_ps,
        };
        // SAFETY: every plane is four `f32`s inside `node.bounds` (the
        // indices are below 6), and SSE2 is enabled (the `cfg`).
        unsafe {
            let plane = |i: usize| _mm_loadu_ps(node.bounds.get_unchecked(i).as_ptr());
            let slab = |a: usize, i: usize| -> __m128 {
                _mm_mul_ps(
                    _mm_sub_ps(plane(i), _mm_set1_ps(self.origin[a])),
                    _mm_set1_ps(self.inv[a]),
                )
            };
            // `_mm_max_ps(a, b)` is `a > b ? a : b`: a NaN lane (a plane
            // through the origin of a parallel ray) keeps the accumulator.
            let near = _mm_max_ps(
                slab(2, self.near[2]),
                _mm_max_ps(
                    slab(1, self.near[1]),
                    _mm_max_ps(slab(0, self.near[0]), _mm_set1_ps(self.tmin)),
                ),
            );
            let far = _mm_min_ps(
                slab(2, self.far[2]),
                _mm_min_ps(
                    slab(1, self.far[1]),
                    _mm_min_ps(slab(0, self.far[0]), _mm_set1_ps(self.tmax)),
                ),
            );
            let accept = if self.tmin >= 0.0 {
                _mm_cmple_ps(
                    _mm_mul_ps(near, _mm_set1_ps(crate::geometry::NEAR_SCALE)),
                    _mm_mul_ps(far, _mm_set1_ps(crate::geometry::FAR_SCALE)),
                )
            } else {
                let sign = _mm_set1_ps(-0.0);
                let widen = _mm_set1_ps(crate::geometry::WIDEN);
                let (near_abs, far_abs) = (_mm_andnot_ps(sign, near), _mm_andnot_ps(sign, far));
                _mm_cmple_ps(
                    _mm_sub_ps(near, _mm_mul_ps(near_abs, widen)),
                    _mm_add_ps(far, _mm_mul_ps(far_abs, widen)),
                )
            };
            _mm_movemask_ps(accept) as u32
        }
    }

    /// Bit `slot` set when the segment touches that slot's box: the portable
    /// form, lane by lane, and the reference the SSE2 path is tested against.
    #[cfg(not(all(target_arch = "x86_64", target_feature = "sse2", not(srdh_portable_slab))))]
    #[inline(always)]
    fn hit_mask(&self, node: &WideNode) -> u32 {
        self.hit_mask_portable(node)
    }

    #[cfg_attr(
        all(target_arch = "x86_64", target_feature = "sse2", not(srdh_portable_slab)),
        allow(dead_code)
    )]
    #[inline(always)]
    fn hit_mask_portable(&self, node: &WideNode) -> u32 {
        let mut mask = 0;
        for slot in 0..WIDTH {
            let (mut near, mut far) = (self.tmin, self.tmax);
            for a in 0..3 {
                let n = (node.bounds[self.near[a]][slot] - self.origin[a]) * self.inv[a];
                let f = (node.bounds[self.far[a]][slot] - self.origin[a]) * self.inv[a];
                // x86's `maxps(n, near)` and `minps(f, far)`, NaN rule included.
                near = if n > near { n } else { near };
                far = if f < far { f } else { far };
            }
            let accept = if self.tmin >= 0.0 {
                near * crate::geometry::NEAR_SCALE <= far * crate::geometry::FAR_SCALE
            } else {
                let widen = crate::geometry::WIDEN;
                near - near.abs() * widen <= far + far.abs() * widen
            };
            mask |= u32::from(accept) << slot;
        }
        mask
    }
}

/// An invariant that a wide node array breaks. Node numbers index the wide
/// array; slots are 0 ..= 3.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum WideTreeError {
    /// Wide nodes over no binary tree, or none over a non-empty one.
    EmptyMismatch {
        /// Wide nodes given.
        wide_nodes: usize,
        /// Triangles given.
        triangles: usize,
    },
    /// A node's arity is not 1 ..= 4.
    BadArity {
        /// The node.
        node: u32,
    },
    /// An empty slot is not `[+inf, −inf]` with child and count zero.
    SlotNotEmpty {
        /// The node.
        node: u32,
        /// The slot.
        slot: u8,
    },
    /// A used slot's box has a NaN or infinite coordinate, or `min > max`.
    BadBounds {
        /// The node.
        node: u32,
        /// The slot.
        slot: u8,
    },
    /// An inner child's boxes are not inside the box its parent gives it.
    ChildOutsideParent {
        /// The child node.
        node: u32,
    },
    /// An order byte is not a permutation of the four slots.
    BadOrder {
        /// The node.
        node: u32,
        /// The octant.
        octant: u8,
    },
    /// The reserved bytes are not zero.
    ReservedNotZero {
        /// The node.
        node: u32,
    },
    /// An inner child is not the next node in preorder.
    ChildOutOfOrder {
        /// The parent node.
        node: u32,
        /// The child index it names.
        found: u32,
        /// The index preorder requires.
        expected: u32,
    },
    /// A leaf child's triangles do not start where the previous leaf's ended.
    LeafOutOfOrder {
        /// The node holding the leaf.
        node: u32,
        /// Its first triangle.
        found: u32,
        /// The first triangle leaf order requires.
        expected: u32,
    },
    /// A leaf child's triangle range runs past the triangle array.
    LeafOutOfRange {
        /// The node holding the leaf.
        node: u32,
    },
    /// A triangle is not inside the box of the leaf child that holds it.
    TriangleOutsideLeaf {
        /// The triangle.
        triangle: u32,
        /// The node holding the leaf.
        node: u32,
    },
    /// The wide tree is deeper than [`MAX_DEPTH`].
    TooDeep {
        /// [`MAX_DEPTH`].
        limit: usize,
    },
    /// Some wide nodes are not reachable from the root.
    UnreachableNodes {
        /// Nodes the tree reaches.
        reached: u32,
        /// Nodes in the array.
        count: usize,
    },
    /// Some triangles are in no leaf child.
    UncoveredTriangles {
        /// Triangles the leaves cover.
        covered: u32,
        /// Triangles in the array.
        count: usize,
    },
}

impl fmt::Display for WideTreeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            WideTreeError::EmptyMismatch { wide_nodes, triangles } => write!(
                f,
                "{wide_nodes} wide nodes over {triangles} triangles: only an empty tree may have either count zero"
            ),
            WideTreeError::BadArity { node } => write!(f, "wide node {node} has an arity outside 1..=4"),
            WideTreeError::SlotNotEmpty { node, slot } => {
                write!(f, "wide node {node}'s unused slot {slot} is not empty")
            }
            WideTreeError::BadBounds { node, slot } => {
                write!(f, "wide node {node}'s slot {slot} has a non-finite or inverted box")
            }
            WideTreeError::ChildOutsideParent { node } => {
                write!(f, "wide node {node}'s boxes are not inside its parent's box for it")
            }
            WideTreeError::BadOrder { node, octant } => write!(
                f,
                "wide node {node}'s order for octant {octant} is not a permutation of its slots"
            ),
            WideTreeError::ReservedNotZero { node } => {
                write!(f, "wide node {node}'s reserved bytes are not zero")
            }
            WideTreeError::ChildOutOfOrder { node, found, expected } => write!(
                f,
                "wide node {node} names child {found}, preorder requires {expected}"
            ),
            WideTreeError::LeafOutOfOrder { node, found, expected } => write!(
                f,
                "a leaf of wide node {node} starts at triangle {found}, leaf order requires {expected}"
            ),
            WideTreeError::LeafOutOfRange { node } => {
                write!(f, "a leaf of wide node {node} runs past the triangle array")
            }
            WideTreeError::TriangleOutsideLeaf { triangle, node } => write!(
                f,
                "triangle {triangle} is not inside the box of its leaf in wide node {node}"
            ),
            WideTreeError::TooDeep { limit } => write!(f, "the wide tree is deeper than {limit} levels"),
            WideTreeError::UnreachableNodes { reached, count } => {
                write!(f, "the wide root reaches {reached} of {count} wide nodes")
            }
            WideTreeError::UncoveredTriangles { covered, count } => {
                write!(f, "the wide tree's leaves cover {covered} of {count} triangles")
            }
        }
    }
}

impl core::error::Error for WideTreeError {}

fn is_permutation(byte: u8) -> bool {
    let mut seen = 0u8;
    for k in 0..WIDTH {
        seen |= 1 << ((byte >> (2 * k)) & 3);
    }
    seen == 0b1111
}

fn finite_box(min: &[f32; 3], max: &[f32; 3]) -> bool {
    (0..3).all(|a| min[a].is_finite() && max[a].is_finite() && min[a] <= max[a])
}

fn inside(min: &[f32; 3], max: &[f32; 3], outer: &([f32; 3], [f32; 3])) -> bool {
    (0..3).all(|a| outer.0[a] <= min[a] && max[a] <= outer.1[a])
}

/// A pending child of the validating walk.
#[derive(Clone, Copy)]
struct Pending {
    entry: u32,
    level: u32,
    parent: u32,
    slot: u8,
}

/// Walk the wide tree in preorder with a fixed stack, checking every
/// invariant traversal relies on; returns its depth (0 when empty).
pub(crate) fn validate(wide: &[WideNode], triangles: &[Triangle]) -> Result<u32, WideTreeError> {
    if wide.is_empty() || triangles.is_empty() {
        if wide.is_empty() && triangles.is_empty() {
            return Ok(0);
        }
        return Err(WideTreeError::EmptyMismatch {
            wide_nodes: wide.len(),
            triangles: triangles.len(),
        });
    }
    let root = Pending {
        entry: 0,
        level: 1,
        parent: u32::MAX,
        slot: 0,
    };
    let mut stack = [root; STACK + 1];
    let mut len = 1usize;
    let mut next_node = 0u32;
    let mut next_triangle = 0u32;
    let mut depth = 0u32;
    while len > 0 {
        len -= 1;
        let Pending {
            entry,
            level,
            parent,
            slot,
        } = stack[len];
        let (entry_index, entry_count) = (entry & MAX_WIDE_INDEX, entry >> INDEX_BITS);
        if entry_count != 0 {
            let node = parent;
            if entry_index != next_triangle {
                return Err(WideTreeError::LeafOutOfOrder {
                    node,
                    found: entry_index,
                    expected: next_triangle,
                });
            }
            let end = match next_triangle.checked_add(entry_count) {
                Some(end) if end as usize <= triangles.len() => end,
                _ => return Err(WideTreeError::LeafOutOfRange { node }),
            };
            let leaf_box = wide[node as usize].slot_box(usize::from(slot));
            for t in next_triangle..end {
                let tri = &triangles[t as usize];
                // A non-finite triangle fails the containment: the box is finite.
                if !inside(&tri.min(), &tri.max(), &leaf_box) || !tri.is_finite() {
                    return Err(WideTreeError::TriangleOutsideLeaf { triangle: t, node });
                }
            }
            next_triangle = end;
            continue;
        }
        let index = entry_index;
        if index != next_node {
            return Err(WideTreeError::ChildOutOfOrder {
                node: parent,
                found: index,
                expected: next_node,
            });
        }
        let Some(node) = wide.get(index as usize) else {
            return Err(WideTreeError::UnreachableNodes {
                reached: next_node,
                count: wide.len(),
            });
        };
        next_node += 1;
        if level as usize > MAX_DEPTH {
            return Err(WideTreeError::TooDeep { limit: MAX_DEPTH });
        }
        depth = depth.max(level);
        let arity = usize::from(node.arity);
        if !(1..=WIDTH).contains(&arity) {
            return Err(WideTreeError::BadArity { node: index });
        }
        if node.reserved != [0; 7] {
            return Err(WideTreeError::ReservedNotZero { node: index });
        }
        for (octant, &byte) in node.order.iter().enumerate() {
            if !is_permutation(byte) {
                return Err(WideTreeError::BadOrder {
                    node: index,
                    octant: octant as u8,
                });
            }
        }
        let parent_box = (parent != u32::MAX).then(|| wide[parent as usize].slot_box(usize::from(slot)));
        for s in 0..WIDTH {
            let (min, max) = node.slot_box(s);
            if s >= arity {
                let empty = min == [f32::INFINITY; 3] && max == [f32::NEG_INFINITY; 3] && node.child[s] == 0;
                if !empty {
                    return Err(WideTreeError::SlotNotEmpty {
                        node: index,
                        slot: s as u8,
                    });
                }
                continue;
            }
            if !finite_box(&min, &max) {
                return Err(WideTreeError::BadBounds {
                    node: index,
                    slot: s as u8,
                });
            }
            if let Some(outer) = &parent_box {
                if !inside(&min, &max, outer) {
                    return Err(WideTreeError::ChildOutsideParent { node: index });
                }
            }
        }
        // Slots pushed last first, so slot 0's subtree is walked first.
        // At most `WIDTH` entries per level below `MAX_DEPTH`: within `STACK + 1`.
        for s in (0..arity).rev() {
            if len >= stack.len() {
                return Err(WideTreeError::TooDeep { limit: MAX_DEPTH });
            }
            stack[len] = Pending {
                entry: node.child[s],
                level: level + 1,
                parent: index,
                slot: s as u8,
            };
            len += 1;
        }
    }
    if next_node as usize != wide.len() {
        return Err(WideTreeError::UnreachableNodes {
            reached: next_node,
            count: wide.len(),
        });
    }
    if next_triangle as usize != triangles.len() {
        return Err(WideTreeError::UncoveredTriangles {
            covered: next_triangle,
            count: triangles.len(),
        });
    }
    Ok(depth)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Ray;

    /// Every lane of the wide slab test answers as the binary box test does
    /// for that lane's box, over axis-parallel, subnormal and ordinary rays
    /// and empty slots.
    #[test]
    fn each_lane_answers_as_the_binary_box_test() {
        let dirs = [0.0, -0.0, 1e-40, -1e-40, 1.0, -1.0, 0.37, -3.5];
        let origins = [-1.0, 0.0, 0.5, 1.0, 2.0];
        let boxes = [
            ([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]),
            ([0.0, 0.0, 1.0], [1.0, 1.0, 1.0]),
            ([0.5, -1.0, 0.0], [2.0, 0.5, 0.25]),
        ];
        let mut node = WideNode::EMPTY;
        node.arity = 3;
        for (slot, (min, max)) in boxes.iter().enumerate() {
            node.set_slot_box(slot, *min, *max);
        }
        let mut cases = 0;
        for (tmin, tmax) in [(0.0, 1.0), (0.0, f32::INFINITY), (-2.0, 0.75)] {
            for i in 0..40 * 40 * 40 {
                let pick = |k: usize| (origins[k % 5], dirs[k / 5 % 8]);
                let (ox, dx) = pick(i % 40);
                let (oy, dy) = pick(i / 40 % 40);
                let (oz, dz) = pick(i / 1600);
                let ray = Ray::new([ox, oy, oz], [dx, dy, dz], tmin, tmax);
                if !ray.is_traceable() {
                    continue;
                }
                let p = PreparedRay::new(&ray);
                let lanes = WideRay::new(&p);
                let mask = lanes.hit_mask(&node);
                assert_eq!(mask, lanes.hit_mask_portable(&node), "{ray:?}");
                for (slot, (min, max)) in boxes.iter().enumerate() {
                    assert_eq!(mask >> slot & 1 != 0, p.hits_box(min, max), "{ray:?} slot {slot}");
                }
                assert_eq!(mask >> 3, 0, "the empty slot is never hit: {ray:?}");
                cases += 1;
            }
        }
        assert!(cases > 100_000, "{cases}");
    }

    #[test]
    fn order_bytes_name_permutations() {
        assert!(is_permutation(IN_SLOT_ORDER));
        assert!(is_permutation(0b00_01_11_10));
        assert!(!is_permutation(0));
        assert!(!is_permutation(0b00_01_11_11));
        let mut node = WideNode::EMPTY;
        node.order[5] = 0b00_01_11_10;
        assert_eq!(node.visiting_order(5), [2, 3, 1, 0]);
        assert_eq!(node.visiting_order(0), [0, 1, 2, 3]);
    }
}
