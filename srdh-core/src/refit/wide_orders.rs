//! The wide nodes: each one checked to stand for its binary node, and its
//! child orders derived again from the kernels it merged.

use super::{WideMismatch, KERNEL_BITS};
use crate::node::{Kernel, Node};
use crate::view::{BvhView, MAX_DEPTH};
use crate::wide::{WideNode, IN_SLOT_ORDER, MAX_WIDE_LEAF_TRIANGLES, WIDTH};
use crate::Triangle;
use core::ops::Range;

/// A wide node's binary nodes: the one it stands for and those it merged
/// below it (`merged[..merged_len]`, the first its own, in the walk's
/// order), and the binary node of each of its `arity` slots, in slot order.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Frontier {
    merged: [u32; WIDTH - 1],
    merged_len: usize,
    slots: [u32; WIDTH],
    arity: usize,
}

/// Whether binary node `b` is what slot `slot` of `node` holds: the same
/// leaf, or an inner slot whose wide child stands for `b`.
fn holds(nodes: &[Node], wide: &[WideNode], node: &WideNode, slot: usize, b: u32) -> bool {
    let (index, count) = (node.slot_index(slot), node.slot_count(slot));
    let binary = &nodes[b as usize];
    if count > 0 {
        binary.is_leaf() && binary.index == index && binary.triangle_count() == count
    } else {
        wide.get(index as usize).is_some_and(|child| child.binary == b)
    }
}

/// The frontier of wide node `w`, checked: walking down from its binary
/// node, left child first, every node either is the next slot or was
/// merged (at most three, inner ones), and a node of fewer than four slots
/// has no inner binary slot left to merge (the collapse would have). `None`
/// for a node over a leaf: a node of its chunks, or of the whole leaf (the
/// tree of one leaf).
fn frontier(nodes: &[Node], wide: &[WideNode], w: usize) -> Result<Option<Frontier>, WideMismatch> {
    let mismatch = WideMismatch { node: w as u32 };
    let node = &wide[w];
    let root = node.binary;
    if nodes[root as usize].is_leaf() {
        return Ok(None);
    }
    let mut f = Frontier {
        arity: usize::from(node.arity),
        ..Frontier::default()
    };
    let mut stack = [0u32; 2 * WIDTH];
    let mut len = 1usize;
    stack[0] = root;
    let mut next_slot = 0usize;
    while len > 0 {
        len -= 1;
        let b = stack[len];
        if b != root && next_slot < f.arity && holds(nodes, wide, node, next_slot, b) {
            f.slots[next_slot] = b;
            next_slot += 1;
            continue;
        }
        let binary = &nodes[b as usize];
        if binary.is_leaf() || f.merged_len == f.merged.len() || len + 2 > stack.len() {
            return Err(mismatch);
        }
        f.merged[f.merged_len] = b;
        f.merged_len += 1;
        stack[len] = binary.index + 1;
        stack[len + 1] = binary.index;
        len += 2;
    }
    let unopened = f.slots[..f.arity].iter().any(|&b| !nodes[b as usize].is_leaf());
    if next_slot != f.arity || (f.arity < WIDTH && unopened) {
        return Err(mismatch);
    }
    Ok(Some(f))
}

/// Which binary nodes below its own a wide node merged, as one of eight
/// shapes (`L`, `R`: its binary node's children; `LR`: `L`'s right child):
/// none, `L`, `R`, `L R`, `L LL`, `L LR`, `R RL`, `R RR`; or [`OVER_LEAF`].
pub(super) type Shape = u8;

/// The shape of a wide node over a binary leaf (its chunks, or the whole
/// leaf): no kernel orders it.
const OVER_LEAF: Shape = 8;

/// A part of a shape: merged node `k` (0 is the wide node's own binary
/// node, then the others in [`Shape`]'s order) or slot `k`.
#[derive(Clone, Copy)]
enum Part {
    Merged(usize),
    Slot(u8),
}

/// The children of each merged node of each shape, left then right.
const SHAPE_CHILDREN: [[[Part; 2]; 3]; 8] = {
    use Part::{Merged as M, Slot as S};
    let unused = [S(0), S(0)];
    [
        [[S(0), S(1)], unused, unused],
        [[M(1), S(2)], [S(0), S(1)], unused],
        [[S(0), M(1)], [S(1), S(2)], unused],
        [[M(1), M(2)], [S(0), S(1)], [S(2), S(3)]],
        [[M(1), S(3)], [M(2), S(2)], [S(0), S(1)]],
        [[M(1), S(3)], [S(0), M(2)], [S(1), S(2)]],
        [[S(0), M(1)], [M(2), S(3)], [S(1), S(2)]],
        [[S(0), M(1)], [S(1), M(2)], [S(2), S(3)]],
    ]
};

/// The binary nodes a shape merged below `root`: (merged node 1, 2), where
/// the shape has them.
fn shape_nodes(nodes: &[Node], root: u32, shape: Shape) -> [u32; 2] {
    let left = nodes[root as usize].index;
    let child = |b: u32, side: u32| nodes[b as usize].index + side;
    match shape {
        1 => [left, 0],
        2 => [left + 1, 0],
        3 => [left, left + 1],
        4 => [left, child(left, 0)],
        5 => [left, child(left, 1)],
        6 => [left + 1, child(left + 1, 0)],
        7 => [left + 1, child(left + 1, 1)],
        _ => [0, 0],
    }
}

/// The shape of a checked frontier (see [`Shape`]).
fn shape_of(nodes: &[Node], f: &Frontier) -> Option<Shape> {
    let root = f.merged[0];
    (0..OVER_LEAF).find(|&shape| {
        let expected = shape_nodes(nodes, root, shape);
        let extra = [0, 1, 1, 2, 2, 2, 2, 2][usize::from(shape)];
        f.merged_len == extra + 1 && f.merged[1..f.merged_len] == expected[..extra]
    })
}

/// The order byte of each shape for each choice of its merged nodes'
/// kernels (bit `k` of the index: merged node `k` visits its right child
/// first): the slots in the order the kernels reach them (srdh-build's
/// `wide::visiting_order`), then any slot not reached, ascending.
fn order_table() -> [[u8; 8]; 8] {
    let mut table = [[0u8; 8]; 8];
    for (shape, row) in table.iter_mut().enumerate() {
        for (right_first, byte) in row.iter_mut().enumerate() {
            let mut visit = [0u8; WIDTH];
            let mut n = 0usize;
            let mut stack = [Part::Merged(0); 2 * WIDTH];
            let mut len = 1usize;
            while len > 0 {
                len -= 1;
                match stack[len] {
                    Part::Slot(slot) => {
                        visit[n % WIDTH] = slot;
                        n += 1;
                    }
                    Part::Merged(k) => {
                        let [left, right] = SHAPE_CHILDREN[shape][k];
                        let (first, second) = if right_first >> k & 1 != 0 {
                            (right, left)
                        } else {
                            (left, right)
                        };
                        stack[len] = second;
                        stack[len + 1] = first;
                        len += 2;
                    }
                }
            }
            for slot in 0..WIDTH as u8 {
                if !visit[..n].contains(&slot) {
                    visit[n % WIDTH] = slot;
                    n += 1;
                }
            }
            *byte = visit
                .iter()
                .enumerate()
                .fold(0u8, |byte, (k, &slot)| byte | slot << (2 * k));
        }
    }
    table
}

/// Per kernel nibble (axis and kernel bits of an inner node's `meta`), bit
/// `o` set when the node visits its right child first for rays of
/// direction octant `o`.
const RIGHT_FIRST_OCTANTS: [u8; 16] = {
    let mut table = [0u8; 16];
    let mut nibble = 0;
    while nibble < 16 {
        let kernel = Kernel::from_bits(nibble as u32);
        let mut octant = 0;
        while octant < 8 {
            let negative = (octant >> (nibble >> 2)) & 1 != 0;
            table[nibble] |= (kernel.right_first(negative) as u8) << octant;
            octant += 1;
        }
        nibble += 1;
    }
    table
};

/// The triangles under wide child word `word` (a leaf's, or a wide node's
/// subtree: from its first slot's first to its last slot's last).
fn word_range(wide: &[WideNode], word: u32) -> Range<u32> {
    let leaf = |word: u32| word >> crate::wide::INDEX_BITS != 0;
    let (mut first, mut last) = (word, word);
    for _ in 0..=MAX_DEPTH {
        if leaf(first) {
            break;
        }
        first = wide[(first & crate::wide::MAX_WIDE_INDEX) as usize].child[0];
    }
    for _ in 0..=MAX_DEPTH {
        if leaf(last) {
            break;
        }
        let node = &wide[(last & crate::wide::MAX_WIDE_INDEX) as usize];
        last = node.child[usize::from(node.arity.clamp(1, WIDTH as u8)) - 1];
    }
    let start = first & crate::wide::MAX_WIDE_INDEX;
    let end = (last & crate::wide::MAX_WIDE_INDEX) + (last >> crate::wide::INDEX_BITS);
    start..end
}

/// Check that wide node `w` stands for its binary node, and give its
/// shape: its frontier (see [`frontier`]); a node of chunks has only chunks
/// of the same leaf below it, and the topmost covers exactly that leaf's
/// triangles; a node over a leaf small enough for one slot holds just that
/// leaf.
pub(super) fn check_wide(view: &BvhView<'_>, w: usize) -> Result<(Shape, Option<Frontier>), WideMismatch> {
    let (nodes, wide) = (view.nodes(), view.wide_nodes());
    let mismatch = WideMismatch { node: w as u32 };
    let node = &wide[w];
    let covers_leaf =
        |word: u32, leaf: &Node| word_range(wide, word) == (leaf.index..leaf.index + leaf.triangle_count());
    let Some(f) = frontier(nodes, wide, w)? else {
        let leaf = &nodes[node.binary as usize];
        if leaf.triangle_count() <= MAX_WIDE_LEAF_TRIANGLES {
            // A tree of one small leaf: one wide node, its one slot that leaf.
            let whole = node.arity == 1 && holds(nodes, wide, node, 0, node.binary);
            return if whole {
                Ok((OVER_LEAF, None))
            } else {
                Err(mismatch)
            };
        }
        for slot in 0..usize::from(node.arity) {
            let chunk_of_leaf =
                node.slot_count(slot) > 0 || wide[node.slot_index(slot) as usize].binary == node.binary;
            if !chunk_of_leaf {
                return Err(mismatch);
            }
        }
        if w == 0 && !covers_leaf(0, leaf) {
            return Err(mismatch);
        }
        return Ok((OVER_LEAF, None));
    };
    for slot in 0..f.arity {
        let binary = &nodes[f.slots[slot] as usize];
        if node.slot_count(slot) == 0 && binary.is_leaf() && !covers_leaf(node.child[slot], binary) {
            return Err(mismatch);
        }
    }
    let shape = shape_of(nodes, &f).ok_or(mismatch)?;
    Ok((shape, Some(f)))
}

/// After kernels or leaf orders changed: each wide node's orders from the
/// kernels it merged (its shape, from [`check_wide`], and the order table),
/// and each node of chunks' slot boxes tight around its triangles again (as
/// srdh-build's collapse boxes them), in order. The shape stays.
pub(super) fn derive_wide(nodes: &[Node], triangles: &[Triangle], wide: &mut [WideNode], shapes: &[u8]) {
    let table = order_table();
    for (w, &shape) in shapes.iter().enumerate().take(wide.len()) {
        let root = wide[w].binary;
        if shape == OVER_LEAF {
            let node = wide[w];
            // Chunks of a leaf are boxed tightly; a whole leaf has its own box.
            if nodes[root as usize].triangle_count() > MAX_WIDE_LEAF_TRIANGLES {
                for slot in 0..usize::from(node.arity) {
                    let range = word_range(wide, node.child[slot]);
                    let chunk = triangles
                        .get(range.start as usize..range.end as usize)
                        .unwrap_or(&[]);
                    let (min, max) = tight_box(chunk);
                    wide[w].set_slot_box(slot, min, max);
                }
            }
            wide[w].order = [IN_SLOT_ORDER; 8];
            continue;
        }
        let [first, second] = shape_nodes(nodes, root, shape);
        let mask = |b: u32| RIGHT_FIRST_OCTANTS[(nodes[b as usize].meta & KERNEL_BITS) as usize];
        let masks = [mask(root), mask(first), mask(second)];
        let row = &table[usize::from(shape % OVER_LEAF)];
        for (octant, byte) in wide[w].order.iter_mut().enumerate() {
            let choice = (0..3).fold(0usize, |c, k| c | usize::from(masks[k] >> octant & 1) << k);
            *byte = row[choice];
        }
    }
}

/// The box of `triangles`, folded in order from the empty box as
/// srdh-build's `Aabb` union does (the same lane operations, so the same
/// bits, signed zeros included).
fn tight_box(triangles: &[Triangle]) -> ([f32; 3], [f32; 3]) {
    use glam::Vec3A;
    let (mut min, mut max) = (Vec3A::splat(f32::INFINITY), Vec3A::splat(f32::NEG_INFINITY));
    for t in triangles {
        min = min.min(Vec3A::from_array(t.min()));
        max = max.max(Vec3A::from_array(t.max()));
    }
    (min.to_array(), max.to_array())
}

/// Which binary nodes wide node `w` of `view` merged below the one it
/// stands for: what a collapse must open to give it again (srdh-build
/// keeps a loaded blob's wide shape so). Empty for a node of chunks.
///
/// # Errors
/// [`WideMismatch`] when the node does not stand for its binary node.
pub fn opened_nodes(view: &BvhView<'_>, w: usize) -> Result<OpenedNodes, WideMismatch> {
    if w >= view.wide_nodes().len() {
        return Err(WideMismatch { node: w as u32 });
    }
    Ok(match check_wide(view, w)?.1 {
        Some(f) => OpenedNodes {
            nodes: [f.merged[1], f.merged[2]],
            len: f.merged_len - 1,
        },
        None => OpenedNodes::default(),
    })
}

/// The binary nodes a wide node opened below its own (at most two); see
/// [`opened_nodes`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OpenedNodes {
    nodes: [u32; 2],
    len: usize,
}

impl OpenedNodes {
    /// The opened binary nodes, in the order the walk met them.
    #[must_use]
    pub fn as_slice(&self) -> &[u32] {
        &self.nodes[..self.len]
    }
}
