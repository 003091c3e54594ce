//! [`BvhView`]: borrowed node and triangle arrays whose invariants are proven.

use crate::node::Node;
use crate::wide::{self, WideNode, WideTreeError};
use crate::Triangle;
use core::fmt;

/// Most levels a tree may have (a lone leaf has depth 1). The traversal stack
/// has this many slots; the builder never exceeds it and [`BvhView`] rejects a
/// deeper tree, so traversal never overflows its stack.
pub const MAX_DEPTH: usize = 64;

/// Most triangles a tree may hold: indices and counts are `u32`, and a tree
/// over `n` triangles has at most `2n − 1` nodes.
pub const MAX_TRIANGLES: u32 = i32::MAX as u32;

/// A tree invariant that a node or triangle array breaks.
///
/// Node and triangle numbers are indices into the arrays being checked.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum TreeError {
    /// More triangles than [`MAX_TRIANGLES`].
    TooManyTriangles {
        /// Triangles given.
        count: usize,
        /// [`MAX_TRIANGLES`].
        limit: u32,
    },
    /// No nodes but some triangles, or nodes but no triangles.
    EmptyMismatch {
        /// Nodes given.
        nodes: usize,
        /// Triangles given.
        triangles: usize,
    },
    /// A node's box has a NaN or infinite coordinate, or `min > max`.
    BadBounds {
        /// The node.
        node: u32,
    },
    /// A child's box is not inside its parent's.
    ChildOutsideParent {
        /// The child.
        node: u32,
    },
    /// An inner node has the invalid axis value 3.
    BadAxis {
        /// The node.
        node: u32,
    },
    /// A leaf has nonzero axis or kernel bits.
    LeafFlagsSet {
        /// The node.
        node: u32,
    },
    /// An inner node's child pair is not the next one in pair preorder: the
    /// array is not a tree in the canonical layout (this rejects cycles,
    /// shared subtrees and children before their parent).
    ChildOutOfOrder {
        /// The inner node.
        node: u32,
        /// Its left child index.
        found: u32,
        /// The index pair preorder requires.
        expected: u32,
    },
    /// An inner node's children lie past the end of the node array.
    ChildOutOfRange {
        /// The inner node.
        node: u32,
        /// Its left child index.
        index: u32,
    },
    /// A leaf's triangles do not start where the previous leaf's ended.
    LeafOutOfOrder {
        /// The leaf.
        node: u32,
        /// Its first triangle.
        found: u32,
        /// The first triangle leaf order requires.
        expected: u32,
    },
    /// A leaf's triangle range runs past the triangle array.
    LeafOutOfRange {
        /// The leaf.
        node: u32,
    },
    /// The tree is deeper than [`MAX_DEPTH`].
    TooDeep {
        /// [`MAX_DEPTH`].
        limit: usize,
    },
    /// Some nodes are not reachable from the root.
    UnreachableNodes {
        /// Nodes the tree reaches.
        reached: u32,
        /// Nodes in the array.
        count: usize,
    },
    /// Some triangles are in no leaf.
    UncoveredTriangles {
        /// Triangles the leaves cover.
        covered: u32,
        /// Triangles in the array.
        count: usize,
    },
    /// A triangle has a NaN or infinite coordinate.
    NonFiniteTriangle {
        /// The triangle.
        triangle: u32,
    },
    /// A triangle is not inside the box of the leaf that holds it.
    TriangleOutsideLeaf {
        /// The triangle.
        triangle: u32,
        /// Its leaf.
        node: u32,
    },
    /// The wide node array breaks an invariant.
    Wide(WideTreeError),
    /// The primitive ids are neither absent nor one per triangle.
    IdCount {
        /// Ids given.
        ids: usize,
        /// Triangles in the tree.
        triangles: usize,
    },
}

impl From<WideTreeError> for TreeError {
    fn from(e: WideTreeError) -> Self {
        TreeError::Wide(e)
    }
}

impl fmt::Display for TreeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            TreeError::TooManyTriangles { count, limit } => {
                write!(f, "{count} triangles exceed the limit of {limit}")
            }
            TreeError::EmptyMismatch { nodes, triangles } => {
                write!(
                    f,
                    "{nodes} nodes but {triangles} triangles: only an empty tree may have either count zero"
                )
            }
            TreeError::BadBounds { node } => write!(f, "node {node} has a non-finite or inverted box"),
            TreeError::ChildOutsideParent { node } => {
                write!(f, "node {node}'s box is not inside its parent's")
            }
            TreeError::BadAxis { node } => write!(f, "inner node {node} has axis bits 3"),
            TreeError::LeafFlagsSet { node } => write!(f, "leaf {node} has axis or kernel bits set"),
            TreeError::ChildOutOfOrder {
                node,
                found,
                expected,
            } => write!(
                f,
                "inner node {node} has children at {found}, pair preorder requires {expected}"
            ),
            TreeError::ChildOutOfRange { node, index } => {
                write!(
                    f,
                    "inner node {node} has children at {index}, past the node array"
                )
            }
            TreeError::LeafOutOfOrder {
                node,
                found,
                expected,
            } => write!(
                f,
                "leaf {node} starts at triangle {found}, leaf order requires {expected}"
            ),
            TreeError::LeafOutOfRange { node } => {
                write!(f, "leaf {node}'s triangles run past the triangle array")
            }
            TreeError::TooDeep { limit } => write!(f, "the tree is deeper than {limit} levels"),
            TreeError::UnreachableNodes { reached, count } => {
                write!(f, "the root reaches {reached} of {count} nodes")
            }
            TreeError::UncoveredTriangles { covered, count } => {
                write!(f, "the leaves cover {covered} of {count} triangles")
            }
            TreeError::NonFiniteTriangle { triangle } => {
                write!(f, "triangle {triangle} has a non-finite coordinate")
            }
            TreeError::TriangleOutsideLeaf { triangle, node } => {
                write!(f, "triangle {triangle} is not inside the box of its leaf {node}")
            }
            TreeError::Wide(e) => write!(f, "{e}"),
            TreeError::IdCount { ids, triangles } => {
                write!(
                    f,
                    "{ids} primitive ids for {triangles} triangles: give one per triangle, or none"
                )
            }
        }
    }
}

impl core::error::Error for TreeError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            TreeError::Wide(e) => Some(e),
            _ => None,
        }
    }
}

/// A BVH ready to trace: node and triangle arrays (borrowed, typically from a
/// mapped blob) whose invariants have been checked.
///
/// The only safe way to make one is [`BvhView::new`] (or
/// [`BvhView::from_bytes`](crate::BvhView::from_bytes)), which proves:
/// the nodes form one tree in pair preorder rooted at node 0, every child pair
/// and leaf range is in bounds, the leaves cover every triangle once in order,
/// the depth is at most [`MAX_DEPTH`], boxes are finite and nested, every
/// triangle is finite and inside its leaf's box, and inner nodes have a valid
/// axis. Traversal relies on these facts and indexes without checks.
///
/// A view may also carry a wide tree over the same triangles
/// ([`BvhView::with_wide`], and every blob): [`crate::occluded`] then
/// traces the wide nodes, while the counted queries keep walking the binary
/// tree, whose steps are the SRDH paper's cost measure.
///
/// Each triangle may carry a primitive id ([`BvhView::with_ids`], and every
/// blob a bake writes: the triangle's position in the bake's input), which
/// a filter receives to find the hit's material.
#[derive(Clone, Copy, Debug)]
pub struct BvhView<'a> {
    nodes: &'a [Node],
    triangles: &'a [Triangle],
    depth: u32,
    wide: &'a [WideNode],
    wide_depth: u32,
    ids: &'a [u32],
    provenance: &'a str,
}

impl<'a> BvhView<'a> {
    /// Check the invariants of `nodes` and `triangles` and make a view.
    ///
    /// Runs in `O(nodes + triangles)` time with no allocation.
    ///
    /// # Errors
    /// The first broken invariant, as a [`TreeError`].
    pub fn new(nodes: &'a [Node], triangles: &'a [Triangle]) -> Result<BvhView<'a>, TreeError> {
        let depth = validate(nodes, triangles)?;
        Ok(BvhView {
            nodes,
            triangles,
            depth,
            wide: &[],
            wide_depth: 0,
            ids: &[],
            provenance: "",
        })
    }

    /// [`BvhView::new`] with a wide tree over the same triangles, checked
    /// too: preorder layout, every index and leaf range in bounds, the
    /// leaves covering every triangle once in order, depth at most
    /// [`MAX_DEPTH`], finite nested boxes holding their triangles, empty
    /// slots empty, and every order byte a permutation.
    ///
    /// # Errors
    /// The first broken invariant of either tree, as a [`TreeError`].
    pub fn with_wide(
        nodes: &'a [Node],
        triangles: &'a [Triangle],
        wide: &'a [WideNode],
    ) -> Result<BvhView<'a>, TreeError> {
        BvhView::new(nodes, triangles)?.and_wide(wide)
    }

    /// This view with `wide` as its wide tree, whose invariants (those
    /// [`BvhView::with_wide`] lists) are checked against the view's
    /// triangles; the binary tree, checked when this view was made, is not
    /// checked again.
    ///
    /// # Errors
    /// The first broken invariant of the wide tree, as [`TreeError::Wide`].
    pub fn and_wide(self, wide: &'a [WideNode]) -> Result<BvhView<'a>, TreeError> {
        let wide_depth = wide::validate(wide, self.triangles, self.nodes.len())?;
        Ok(BvhView {
            wide,
            wide_depth,
            ..self
        })
    }

    /// This view with `ids[i]` as the primitive id of `triangles()[i]`
    /// (any values: the tree never reads them).
    ///
    /// # Errors
    /// [`TreeError::IdCount`] unless there is one id per triangle.
    pub fn with_ids(self, ids: &'a [u32]) -> Result<BvhView<'a>, TreeError> {
        if ids.len() != self.triangles.len() {
            return Err(TreeError::IdCount {
                ids: ids.len(),
                triangles: self.triangles.len(),
            });
        }
        Ok(BvhView { ids, ..self })
    }

    /// [`BvhView::with_ids`] without the length check, for a blob already
    /// validated ([`BvhView::primitive_id`] never indexes out of range).
    #[must_use]
    pub(crate) const fn with_ids_unchecked(self, ids: &'a [u32]) -> BvhView<'a> {
        BvhView { ids, ..self }
    }

    /// This view with `provenance`, a blob's record of how it was baked
    /// (see [`BvhView::provenance`]).
    #[must_use]
    pub const fn with_provenance(self, provenance: &'a str) -> BvhView<'a> {
        BvhView { provenance, ..self }
    }

    /// Make a view without checking anything.
    ///
    /// # Safety
    /// `nodes` and `triangles` must satisfy every invariant [`BvhView::new`]
    /// checks, and `depth` must be the tree's depth; traversal indexes without
    /// bounds checks, so a broken invariant is undefined behaviour. Arrays that
    /// `BvhView::new` accepted once, unchanged since, qualify.
    #[must_use]
    pub const unsafe fn new_unchecked(
        nodes: &'a [Node],
        triangles: &'a [Triangle],
        depth: u32,
    ) -> BvhView<'a> {
        // SAFETY: the caller's promise; an empty wide array is always valid.
        unsafe { BvhView::with_wide_unchecked(nodes, triangles, depth, &[], 0) }
    }

    /// [`BvhView::new_unchecked`] with a wide tree, checking nothing.
    ///
    /// # Safety
    /// As [`BvhView::new_unchecked`], and `wide` must satisfy every
    /// invariant [`BvhView::with_wide`] checks, with `wide_depth` its depth.
    #[must_use]
    pub const unsafe fn with_wide_unchecked(
        nodes: &'a [Node],
        triangles: &'a [Triangle],
        depth: u32,
        wide: &'a [WideNode],
        wide_depth: u32,
    ) -> BvhView<'a> {
        BvhView {
            nodes,
            triangles,
            depth,
            wide,
            wide_depth,
            ids: &[],
            provenance: "",
        }
    }

    /// The primitive id of triangle `triangle` (its index in
    /// [`BvhView::triangles`]): the stored id, or the index itself when the
    /// view has no ids or the index is out of range.
    #[inline]
    #[must_use]
    pub fn primitive_id(&self, triangle: u32) -> u32 {
        match self.ids.get(triangle as usize) {
            Some(&id) => id,
            None => triangle,
        }
    }

    /// The primitive ids, one per triangle; empty when the view has none.
    #[inline]
    #[must_use]
    pub const fn ids(&self) -> &'a [u32] {
        self.ids
    }

    /// How the blob was baked, as `key: value` lines written by the baker
    /// (the method, its training rays, and why it was chosen); empty for a
    /// view made from arrays.
    #[inline]
    #[must_use]
    pub const fn provenance(&self) -> &'a str {
        self.provenance
    }

    /// The wide node array, root first; empty when the view has no wide tree.
    #[inline]
    #[must_use]
    pub const fn wide_nodes(&self) -> &'a [WideNode] {
        self.wide
    }

    /// Levels of the wide tree (0 when there is none).
    #[inline]
    #[must_use]
    pub const fn wide_depth(&self) -> u32 {
        self.wide_depth
    }

    /// The node array, root first.
    #[inline]
    #[must_use]
    pub const fn nodes(&self) -> &'a [Node] {
        self.nodes
    }

    /// The triangle array, in leaf order.
    #[inline]
    #[must_use]
    pub const fn triangles(&self) -> &'a [Triangle] {
        self.triangles
    }

    /// Levels of the tree: 0 when empty, 1 for a lone leaf.
    #[inline]
    #[must_use]
    pub const fn depth(&self) -> u32 {
        self.depth
    }

    /// Whether the tree holds no triangles.
    #[inline]
    #[must_use]
    pub const fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
}

fn box_is_valid(n: &Node) -> bool {
    (0..3).all(|a| n.min[a].is_finite() && n.max[a].is_finite() && n.min[a] <= n.max[a])
}

fn box_contains(outer: &Node, min: &[f32; 3], max: &[f32; 3]) -> bool {
    (0..3).all(|a| outer.min[a] <= min[a] && max[a] <= outer.max[a])
}

/// Walk the tree in preorder with a fixed stack, checking every invariant;
/// returns the depth.
fn validate(nodes: &[Node], triangles: &[Triangle]) -> Result<u32, TreeError> {
    validate_structure(nodes, triangles.len(), |index, node, range| {
        for t in range {
            let tri = &triangles[t as usize];
            if !tri.is_finite() {
                return Err(TreeError::NonFiniteTriangle { triangle: t });
            }
            if !box_contains(node, &tri.min(), &tri.max()) {
                return Err(TreeError::TriangleOutsideLeaf {
                    triangle: t,
                    node: index,
                });
            }
        }
        Ok(())
    })
}

/// The walk of [`validate`] over a tree of `primitives` leaf items of any
/// kind (triangles, or a top level's instances): every invariant of the
/// node array, then `leaf(node_index, node, first..end)` on each leaf's
/// range, in leaf order, to check the items themselves. Returns the depth.
pub(crate) fn validate_structure<E: From<TreeError>>(
    nodes: &[Node],
    primitives: usize,
    mut leaf: impl FnMut(u32, &Node, core::ops::Range<u32>) -> Result<(), E>,
) -> Result<u32, E> {
    if primitives > MAX_TRIANGLES as usize {
        return Err(TreeError::TooManyTriangles {
            count: primitives,
            limit: MAX_TRIANGLES,
        }
        .into());
    }
    if nodes.is_empty() || primitives == 0 {
        if nodes.is_empty() && primitives == 0 {
            return Ok(0);
        }
        return Err(TreeError::EmptyMismatch {
            nodes: nodes.len(),
            triangles: primitives,
        }
        .into());
    }
    // A tree whose every leaf holds one triangle has 2n − 1 nodes, the most
    // possible; more nodes cannot all be reachable.
    let node_count = nodes.len();
    if node_count > 2 * primitives - 1 {
        return Err(TreeError::UnreachableNodes {
            reached: 0,
            count: node_count,
        }
        .into());
    }
    let root = &nodes[0];
    if !box_is_valid(root) {
        return Err(TreeError::BadBounds { node: 0 }.into());
    }
    // Entries: (node, its level). The stack holds at most one pending right
    // sibling per level plus the node being expanded.
    let mut stack = [(0u32, 0u32); MAX_DEPTH + 1];
    stack[0] = (0, 1);
    let mut len = 1usize;
    let mut next_pair: u32 = 1;
    let mut next_triangle: u32 = 0;
    let mut depth = 0u32;
    while len > 0 {
        len -= 1;
        let (index, level) = stack[len];
        let node = &nodes[index as usize];
        depth = depth.max(level);
        let count = node.triangle_count();
        if count > 0 {
            if node.meta & 0b1111 != 0 {
                return Err(TreeError::LeafFlagsSet { node: index }.into());
            }
            if node.index != next_triangle {
                return Err(TreeError::LeafOutOfOrder {
                    node: index,
                    found: node.index,
                    expected: next_triangle,
                }
                .into());
            }
            let end = match next_triangle.checked_add(count) {
                Some(end) if end as usize <= primitives => end,
                _ => return Err(TreeError::LeafOutOfRange { node: index }.into()),
            };
            leaf(index, node, next_triangle..end)?;
            next_triangle = end;
            continue;
        }
        if node.axis_bits() == 3 {
            return Err(TreeError::BadAxis { node: index }.into());
        }
        if node.index != next_pair {
            return Err(TreeError::ChildOutOfOrder {
                node: index,
                found: node.index,
                expected: next_pair,
            }
            .into());
        }
        // `next_pair + 1 < node_count <= 2^32 − 1`, so no overflow below.
        if next_pair as usize + 1 >= node_count {
            return Err(TreeError::ChildOutOfRange {
                node: index,
                index: node.index,
            }
            .into());
        }
        if level as usize >= MAX_DEPTH {
            return Err(TreeError::TooDeep { limit: MAX_DEPTH }.into());
        }
        let left = next_pair;
        next_pair += 2;
        for child in [left, left + 1] {
            let c = &nodes[child as usize];
            if !box_is_valid(c) {
                return Err(TreeError::BadBounds { node: child }.into());
            }
            if !box_contains(node, &c.min, &c.max) {
                return Err(TreeError::ChildOutsideParent { node: child }.into());
            }
        }
        // Right first so the left subtree is walked first (preorder).
        stack[len] = (left + 1, level + 1);
        stack[len + 1] = (left, level + 1);
        len += 2;
    }
    if next_pair as usize != node_count {
        return Err(TreeError::UnreachableNodes {
            reached: next_pair,
            count: node_count,
        }
        .into());
    }
    if next_triangle as usize != primitives {
        return Err(TreeError::UncoveredTriangles {
            covered: next_triangle,
            count: primitives,
        }
        .into());
    }
    Ok(depth)
}
