//! The wide tree's invariants: what [`validate`] proves of a wide node
//! array before anything is traced, and the error naming the first it
//! breaks.

use super::{WideNode, INDEX_BITS, MAX_WIDE_INDEX, STACK, WIDTH};
use crate::view::MAX_DEPTH;
use crate::Triangle;
use core::fmt;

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
    /// The binary node a wide node names is past the binary node array.
    BinaryOutOfRange {
        /// The wide node.
        node: u32,
        /// The binary node it names.
        binary: u32,
        /// Binary nodes in the array.
        count: usize,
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
            WideTreeError::BinaryOutOfRange { node, binary, count } => write!(
                f,
                "wide node {node} stands for binary node {binary}, past the {count} binary nodes"
            ),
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
/// invariant traversal relies on, and that each node's `binary` is one of
/// `binary_nodes`; returns its depth (0 when empty).
pub(crate) fn validate(
    wide: &[WideNode],
    triangles: &[Triangle],
    binary_nodes: usize,
) -> Result<u32, WideTreeError> {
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
        if node.reserved != [0; 3] {
            return Err(WideTreeError::ReservedNotZero { node: index });
        }
        if node.binary as usize >= binary_nodes {
            return Err(WideTreeError::BinaryOutOfRange {
                node: index,
                binary: node.binary,
                count: binary_nodes,
            });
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
    use crate::wide::IN_SLOT_ORDER;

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
