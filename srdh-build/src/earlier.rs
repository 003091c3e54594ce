//! Copies of an earlier SAH tree's subtrees: where a later SAH build over
//! some of the same triangles reaches a node whose triangles are exactly
//! those of one of the earlier tree's subtrees, it takes a copy of that
//! subtree instead of building it again.

use crate::binning::Prim;
use crate::tree::{Aabb, BuildNode, Bvh};
use glam::Vec3A;
use srdh_core::{Axis, Kernel, Node};

/// The limits of the build a copy goes into: a subtree is copied only
/// where it keeps them.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CopyLimits {
    /// Most levels of the whole tree.
    pub(crate) max_depth: usize,
    /// Most triangles in a leaf.
    pub(crate) max_leaf_size: u32,
    /// Kernel written into every copied inner node.
    pub(crate) kernel: Kernel,
}

/// A finished SAH tree whose subtrees a later SAH build over some of the
/// same triangles copies (see [`crate::sah::build_subtree`]): the SRDH build's subtrees no
/// training ray reaches often hold exactly the triangles of a stage-1
/// subtree, and the binned SAH build of a set of triangles depends only on
/// the set (bins are unions and counts), so the copy is the tree the build
/// would make, up to the order of triangles within a leaf.
pub(crate) struct EarlierTree<'t> {
    nodes: &'t [Node],
    /// Per node: where its triangles start in the tree's order (they end
    /// where its parent's next child's start, or with the parent's), its
    /// height and its largest leaf; 8 bytes a node, as the tree it shadows
    /// can have tens of millions.
    spans: Vec<Span>,
    /// The tree's triangles: the root's span ends here.
    triangles: u32,
}

#[derive(Clone, Copy, Default)]
struct Span {
    lo: u32,
    height: u16,
    /// Saturated at `u16::MAX`, which no leaf limit then admits.
    largest_leaf: u16,
}

impl<'t> EarlierTree<'t> {
    /// `tree`'s subtrees, for builds over `prims`, whose
    /// [`Prim::earlier_position`]s this sets; `None` when `tree` is not over
    /// as many triangles as `prims` (then it cannot be of the same input).
    pub(crate) fn new(tree: &'t Bvh, prims: &mut [Prim]) -> Option<EarlierTree<'t>> {
        if tree.source_index().len() != prims.len() {
            return None;
        }
        let position = tree.positions();
        for p in prims.iter_mut() {
            p.earlier_position = *position.get(p.index as usize)?;
        }
        let spans = tree.fold_up(
            |leaf| Span {
                lo: leaf.index,
                height: 1,
                largest_leaf: u16::try_from(leaf.triangle_count()).unwrap_or(u16::MAX),
            },
            |_, l, r| Span {
                lo: l.lo,
                height: 1 + l.height.max(r.height),
                largest_leaf: l.largest_leaf.max(r.largest_leaf),
            },
        );
        Some(EarlierTree {
            nodes: tree.nodes(),
            spans,
            triangles: prims.len() as u32,
        })
    }

    /// The node whose triangles are exactly positions `lo..hi`, if any.
    fn find(&self, lo: u32, hi: u32) -> Option<usize> {
        let (mut i, mut range) = (0, (self.spans.first()?.lo, self.triangles));
        loop {
            if range == (lo, hi) {
                return Some(i);
            }
            let node = &self.nodes[i];
            if node.is_leaf() {
                return None;
            }
            let left = node.index as usize;
            let split = self.spans[left + 1].lo;
            (i, range) = if hi <= split {
                (left, (range.0, split))
            } else {
                (left + 1, (split, range.1))
            };
            if !(range.0 <= lo && hi <= range.1) {
                return None;
            }
        }
    }

    /// A copy of the subtree holding exactly `prims`' triangles, placed at
    /// positions `start..` and `level` (with `prims` put in its order),
    /// where there is one that keeps `limits`.
    pub(crate) fn copy_for(
        &self,
        prims: &mut [Prim],
        start: u32,
        level: usize,
        limits: CopyLimits,
    ) -> Option<BuildNode> {
        let (lo, hi) = prims.iter().fold((u32::MAX, 0), |(lo, hi), p| {
            (lo.min(p.earlier_position), hi.max(p.earlier_position))
        });
        // Positions are distinct, so as many as the range is wide fill it.
        if prims.is_empty() || (hi - lo) as usize + 1 != prims.len() {
            return None;
        }
        let found = self.find(lo, hi + 1)?;
        let span = self.spans[found];
        if level - 1 + usize::from(span.height) > limits.max_depth
            || span.largest_leaf == u16::MAX
            || u32::from(span.largest_leaf) > limits.max_leaf_size
        {
            return None;
        }
        // Into the earlier tree's order, in place: each swap puts one
        // primitive where it belongs (positions fill `lo..=hi` exactly). A
        // position held twice, which `EarlierTree::new` never sets, would swap
        // forever: it ends the copy instead (the order is no part of the set).
        for i in 0..prims.len() {
            loop {
                let home = (prims[i].earlier_position - lo) as usize;
                if home == i {
                    break;
                }
                if prims[home].earlier_position == prims[i].earlier_position {
                    return None;
                }
                prims.swap(i, home);
            }
        }
        self.copy(found, prims, (start, lo), limits.kernel)
    }

    /// Node `i` and its subtree, over `prims` (in its order, from position
    /// `lo` of the earlier tree, placed at `start`); `None` where a leaf's box
    /// is not exactly its triangles' (an earlier tree over other triangles).
    fn copy(&self, i: usize, prims: &[Prim], (start, lo): (u32, u32), kernel: Kernel) -> Option<BuildNode> {
        let node = &self.nodes[i];
        let bounds = Aabb {
            min: Vec3A::from_array(node.min),
            max: Vec3A::from_array(node.max),
        };
        if node.is_leaf() {
            let first = (node.index - lo) as usize;
            let own = prims
                .get(first..first + node.triangle_count() as usize)?
                .iter()
                .fold(Aabb::EMPTY, |b, p| b.union(p.bounds));
            return (own.min == bounds.min && own.max == bounds.max).then_some(BuildNode::Leaf {
                bounds,
                start: start + first as u32,
                count: node.triangle_count(),
            });
        }
        let left = node.index as usize;
        Some(BuildNode::Inner {
            bounds,
            axis: node.axis().unwrap_or(Axis::X),
            kernel,
            children: Box::new([
                self.copy(left, prims, (start, lo), kernel)?,
                self.copy(left + 1, prims, (start, lo), kernel)?,
            ]),
        })
    }
}
