//! The 32-byte BVH node and the bits of its `meta` word.

use bytemuck::{Pod, Zeroable};
use core::fmt;

/// Number of bits of [`Node::meta`] below the leaf triangle count.
const COUNT_SHIFT: u32 = 4;
/// Largest triangle count one leaf can hold (28 bits).
pub const MAX_LEAF_TRIANGLES: u32 = u32::MAX >> COUNT_SHIFT;

/// Order in which an inner node's two children are visited by an any-hit query.
///
/// The SRDH paper's kernel `κ(r)` is the probability of visiting the left child
/// first; every kernel here is deterministic, so `κ(r)` is 0 or 1 for each ray.
/// The two direction-dependent kernels read the sign of the ray's direction on
/// the node's *kernel axis* (the [`Axis`] in [`Node::meta`]). Builds store the
/// split axis there, where the left child holds the low side, so
/// front-to-back means nearer child first; a kernel choice may store another
/// axis, on which the same rule orders the children by where the ray heads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[repr(u8)]
pub enum Kernel {
    /// `κ(r) = 1`: left child first.
    LeftFirst = 0b00,
    /// `κ(r) = 0`: right child first.
    RightFirst = 0b01,
    /// Left first when the ray's direction on the kernel axis is positive
    /// (sign bit clear): on the split axis, the child nearer the ray origin.
    FrontToBack = 0b10,
    /// Right first when the ray's direction on the kernel axis is positive
    /// (sign bit clear): on the split axis, the child farther from the origin.
    BackToFront = 0b11,
}

impl Kernel {
    /// All four kernels, in bit order.
    pub const ALL: [Kernel; 4] = [
        Kernel::LeftFirst,
        Kernel::RightFirst,
        Kernel::FrontToBack,
        Kernel::BackToFront,
    ];

    /// The kernel stored in the two low bits of `bits`.
    #[inline]
    #[must_use]
    pub const fn from_bits(bits: u32) -> Kernel {
        match bits & 0b11 {
            0b00 => Kernel::LeftFirst,
            0b01 => Kernel::RightFirst,
            0b10 => Kernel::FrontToBack,
            _ => Kernel::BackToFront,
        }
    }

    /// Whether this kernel visits the right child first for a ray whose
    /// direction on the node's kernel axis has sign bit `negative`.
    ///
    /// Bit 1 of the kernel says "depends on the direction", bit 0 says
    /// "invert": `right_first = (bit1 & negative) ^ bit0`.
    #[inline]
    #[must_use]
    pub const fn right_first(self, negative: bool) -> bool {
        let bits = self as u32;
        ((bits >> 1) & negative as u32) ^ (bits & 1) != 0
    }

    /// Short lowercase name, as used on the command line.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Kernel::LeftFirst => "left-first",
            Kernel::RightFirst => "right-first",
            Kernel::FrontToBack => "front-to-back",
            Kernel::BackToFront => "back-to-front",
        }
    }
}

impl fmt::Display for Kernel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A coordinate axis: the kernel axis of an inner node.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Axis {
    /// x
    X = 0,
    /// y
    Y = 1,
    /// z
    Z = 2,
}

impl Axis {
    /// The axis with index `i` (0, 1 or 2).
    #[inline]
    #[must_use]
    pub const fn from_index(i: usize) -> Option<Axis> {
        match i {
            0 => Some(Axis::X),
            1 => Some(Axis::Y),
            2 => Some(Axis::Z),
            _ => None,
        }
    }

    /// 0, 1 or 2.
    #[inline]
    #[must_use]
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// One node of the flat BVH array: 32 bytes, `#[repr(C)]`, `Pod`.
///
/// Layout (little-endian on disk, identical in memory):
///
/// | bytes  | field   | inner node                  | leaf                          |
/// |--------|---------|-----------------------------|-------------------------------|
/// | 0..12  | `min`   | box lower corner            | box lower corner              |
/// | 12..16 | `index` | index of the left child; the right child is `index + 1` | index of the first triangle |
/// | 16..28 | `max`   | box upper corner            | box upper corner              |
/// | 28..32 | `meta`  | see below                   | see below                     |
///
/// `meta` bits, most significant first:
///
/// ```text
///  31 ............................ 4   3 2   1 0
/// [ triangle count (28 bits)        | axis | kernel ]
/// ```
///
/// - Leaf: `count >= 1`, axis and kernel bits are zero. Example: a leaf of 3
///   triangles has `meta = 0b0011_00_00`.
/// - Inner: `count == 0`; axis is 0 (x), 1 (y) or 2 (z), never 3: the kernel
///   axis, whose ray-direction sign front-to-back and back-to-front read (the
///   split axis unless a kernel choice picked another); kernel is a
///   [`Kernel`] (`00` left-first, `01` right-first, `10` front-to-back, `11`
///   back-to-front). Example: back-to-front on z: `meta = 0b0000_10_11`.
///
/// The tree is stored in *pair preorder*: the root is node 0, the two children
/// of an inner node are adjacent, and pairs are allocated in preorder (the left
/// subtree's pairs before the right subtree's). Leaves' triangle ranges are
/// consecutive in the same order. [`crate::BvhView`] checks all of this.
#[derive(Clone, Copy, PartialEq, Pod, Zeroable)]
#[repr(C)]
pub struct Node {
    /// Lower corner of the node's bounding box.
    pub min: [f32; 3],
    /// Inner node: left child index (right child is `index + 1`).
    /// Leaf: first triangle index.
    pub index: u32,
    /// Upper corner of the node's bounding box.
    pub max: [f32; 3],
    /// Triangle count (leaf), kernel axis and kernel (inner): see the type docs.
    pub meta: u32,
}

const _: () = assert!(core::mem::size_of::<Node>() == 32);
const _: () = assert!(core::mem::align_of::<Node>() == 4);

impl Node {
    /// A leaf over triangles `first .. first + count` (`1 <= count <= MAX_LEAF_TRIANGLES`).
    #[inline]
    #[must_use]
    pub const fn leaf(min: [f32; 3], max: [f32; 3], first: u32, count: u32) -> Node {
        Node {
            min,
            index: first,
            max,
            meta: count << COUNT_SHIFT,
        }
    }

    /// An inner node whose children are `left` and `left + 1`.
    #[inline]
    #[must_use]
    pub const fn inner(min: [f32; 3], max: [f32; 3], left: u32, axis: Axis, kernel: Kernel) -> Node {
        Node {
            min,
            index: left,
            max,
            meta: ((axis as u32) << 2) | kernel as u32,
        }
    }

    /// Number of triangles of a leaf; 0 for an inner node.
    #[inline]
    #[must_use]
    pub const fn triangle_count(&self) -> u32 {
        self.meta >> COUNT_SHIFT
    }

    /// Whether this node is a leaf.
    #[inline]
    #[must_use]
    pub const fn is_leaf(&self) -> bool {
        self.triangle_count() != 0
    }

    /// The raw two axis bits (3 is invalid for an inner node).
    #[inline]
    #[must_use]
    pub const fn axis_bits(&self) -> u32 {
        (self.meta >> 2) & 0b11
    }

    /// The kernel axis of an inner node (`None` for the invalid value 3).
    #[inline]
    #[must_use]
    pub const fn axis(&self) -> Option<Axis> {
        Axis::from_index(self.axis_bits() as usize)
    }

    /// The traversal kernel of an inner node.
    #[inline]
    #[must_use]
    pub const fn kernel(&self) -> Kernel {
        Kernel::from_bits(self.meta)
    }

    /// This node with its kernel bits replaced (inner nodes only; a leaf is
    /// returned unchanged, its kernel bits must stay zero).
    #[inline]
    #[must_use]
    pub const fn with_kernel(self, kernel: Kernel) -> Node {
        if self.is_leaf() {
            return self;
        }
        Node {
            meta: (self.meta & !0b11) | kernel as u32,
            ..self
        }
    }

    /// This node with its kernel and kernel axis replaced (inner nodes only;
    /// a leaf is returned unchanged).
    #[inline]
    #[must_use]
    pub const fn with_kernel_on(self, kernel: Kernel, axis: Axis) -> Node {
        if self.is_leaf() {
            return self;
        }
        Node {
            meta: (self.meta & !0b1111) | ((axis as u32) << 2) | kernel as u32,
            ..self
        }
    }
}

impl fmt::Debug for Node {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut s = f.debug_struct("Node");
        s.field("min", &self.min).field("max", &self.max);
        if self.is_leaf() {
            s.field("first_triangle", &self.index)
                .field("triangle_count", &self.triangle_count());
        } else {
            s.field("left_child", &self.index)
                .field("axis", &self.axis_bits())
                .field("kernel", &self.kernel());
        }
        s.field("meta", &format_args!("{:#034b}", self.meta)).finish()
    }
}

#[cfg(test)]
// Binary literals are grouped by field (count | axis | kernel), as documented.
#[allow(clippy::unusual_byte_groupings)]
mod tests {
    use super::*;

    #[test]
    fn meta_bits_match_the_documented_examples() {
        let leaf = Node::leaf([0.0; 3], [1.0; 3], 7, 3);
        assert_eq!(leaf.meta, 0b0011_00_00);
        assert!(leaf.is_leaf());
        assert_eq!(leaf.triangle_count(), 3);
        let inner = Node::inner([0.0; 3], [1.0; 3], 1, Axis::Z, Kernel::BackToFront);
        assert_eq!(inner.meta, 0b0000_10_11);
        assert!(!inner.is_leaf());
        assert_eq!(inner.axis(), Some(Axis::Z));
        assert_eq!(inner.kernel(), Kernel::BackToFront);
        assert_eq!(inner.with_kernel(Kernel::LeftFirst).meta, 0b0000_10_00);
        assert_eq!(leaf.with_kernel(Kernel::RightFirst), leaf);
        assert_eq!(
            inner.with_kernel_on(Kernel::FrontToBack, Axis::Y).meta,
            0b0000_01_10
        );
        assert_eq!(leaf.with_kernel_on(Kernel::FrontToBack, Axis::Y), leaf);
    }

    #[test]
    fn kernel_order_follows_the_paper() {
        for negative in [false, true] {
            assert!(!Kernel::LeftFirst.right_first(negative));
            assert!(Kernel::RightFirst.right_first(negative));
        }
        // A ray going +axis meets the low (left) child first.
        assert!(!Kernel::FrontToBack.right_first(false));
        assert!(Kernel::FrontToBack.right_first(true));
        assert!(Kernel::BackToFront.right_first(false));
        assert!(!Kernel::BackToFront.right_first(true));
    }
}
