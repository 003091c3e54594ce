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

use crate::view::MAX_DEPTH;
use bytemuck::{Pod, Zeroable};
use core::fmt;

mod traversal;
mod validation;

pub(crate) use traversal::{traverse, traverse_filtered, traverse_from};
pub(crate) use validation::validate;
pub use validation::WideTreeError;

/// Stack slots of the wide traversal (which [`validate`] proves enough).
/// Each visited node leaves at most three of its children pending beside
/// the one it continues with, and inner nodes sit above the deepest of at
/// most [`MAX_DEPTH`] levels.
const STACK: usize = 3 * MAX_DEPTH + 1;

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
/// | 121..124 | `reserved` | zero |
/// | 124..128 | `binary` | the binary node this node stands for, see below |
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
/// `binary` names the binary node (in [`crate::BvhView::nodes`]) whose
/// subtree this node's children cover: the inner node it merged with up to
/// two of its descendants, or the leaf it splits into chunks. It lets a
/// refit re-derive the order bytes from new binary kernels; traversal
/// never reads it.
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
    pub reserved: [u8; 3],
    /// The binary node this node stands for (see the type docs).
    pub binary: u32,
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
        reserved: [0; 3],
        binary: 0,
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
