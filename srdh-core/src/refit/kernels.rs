//! The bottom-up kernel choice, exact for the rays, over ray lists in the
//! scratch arena.

use super::hits::{any_in, hits_of, leaf_tests};
use super::{INFORMED, KERNEL_BITS};
use crate::geometry::PreparedRay;
use crate::node::{Kernel, Node};
use crate::view::{BvhView, MAX_DEPTH};
use crate::visit::{traverse, ChildOrder, Step};
use crate::TraversalStats;

/// Entry flags of the bottom-up choice: bits 0..27 are the ray's index.
const RAY: u32 = (1 << 27) - 1;
const VISITS: u32 = 1 << 27;
const HIT_LEFT: u32 = 1 << 28;
const HIT_RIGHT: u32 = 1 << 29;
const CROSS_LEFT: u32 = 1 << 30;
const CROSS_RIGHT: u32 = 1 << 31;

/// The arena ran out: [`Layout`](super::Layout)'s bound was wrong.
pub(super) struct Full;

/// The bottom-up kernel choice of srdh-build's `choose_kernels` with unit
/// costs, over ray lists in an arena: per node, the rays whose segment
/// crosses its box, each `[index | flags, cost]`.
pub(super) struct Solver<'a> {
    pub(super) nodes: &'a [Node],
    /// Triangles in the tree: the root's range ends there.
    pub(super) triangles: u32,
    pub(super) prepared: &'a [PreparedRay],
    pub(super) offsets: &'a [u32],
    pub(super) hits: &'a [u32],
    pub(super) bytes: &'a mut [u8],
    pub(super) arena: &'a mut [[u32; 2]],
    pub(super) all: bool,
}

/// Whether the node whose kernel nibble is `nibble` visits its right child
/// first for `ray`.
#[inline]
fn right_first(ray: &PreparedRay, nibble: u8) -> bool {
    ray.right_first(u32::from(nibble)) == 1
}

impl Solver<'_> {
    /// One sweep: solve from the root over the rays that cross it, then give
    /// each node no ray told apart front-to-back (or, with left/right only,
    /// its parent's kernel and axis).
    pub(super) fn pass(&mut self) -> Result<(), Full> {
        for byte in self.bytes.iter_mut() {
            *byte &= !INFORMED;
        }
        let root = self.nodes[0];
        let mut n = 0usize;
        for (r, ray) in self.prepared.iter().enumerate() {
            if ray.is_traceable() && ray.hits_box(&root.min, &root.max) {
                *self.arena.get_mut(n).ok_or(Full)? = [r as u32 | VISITS, 0];
                n += 1;
            }
        }
        self.solve(0, 0, self.triangles, 0, n)?;
        let informed = |b: u8| b & INFORMED != 0;
        if self.all {
            // Every node, the root too: no parent's kernel is read.
            for byte in self.bytes.iter_mut() {
                if !informed(*byte) {
                    *byte = (*byte & !0b11) | Kernel::FrontToBack as u8;
                }
            }
            return Ok(());
        }
        // Parents precede children, so one forward sweep propagates.
        for i in 0..self.nodes.len() {
            let node = self.nodes[i];
            if node.is_leaf() {
                continue;
            }
            for child in [node.index as usize, node.index as usize + 1] {
                let byte = self.bytes[child];
                if informed(byte) {
                    continue;
                }
                self.bytes[child] = (byte & !KERNEL_BITS as u8) | (self.bytes[i] & KERNEL_BITS as u8);
            }
        }
        Ok(())
    }

    /// The first triangle under node `index`.
    fn first_triangle(&self, mut index: u32) -> u32 {
        for _ in 0..MAX_DEPTH {
            let node = &self.nodes[index as usize];
            if node.is_leaf() {
                return node.index;
            }
            index = node.index;
        }
        0
    }

    /// `C(node, r)` for each ray of the `n` entries at `at` (the rays that
    /// cross the node's box, triangles `lo..hi`), into their cost words,
    /// first re-choosing the node's kernel to minimise the cost summed over
    /// the entries that visit it (over all of them when none does).
    fn solve(&mut self, index: u32, lo: u32, hi: u32, at: usize, n: usize) -> Result<(), Full> {
        if n == 0 {
            return Ok(());
        }
        let node = self.nodes[index as usize];
        let (offsets, hits) = (self.offsets, self.hits);
        if node.is_leaf() {
            for entry in &mut self.arena[at..at + n] {
                let ray_hits = hits_of(offsets, hits, entry[0] & RAY);
                entry[1] = 1 + leaf_tests(ray_hits, node.index, node.triangle_count());
            }
            return Ok(());
        }
        let (left, right) = (node.index, node.index + 1);
        let (left_box, right_box) = (self.nodes[left as usize], self.nodes[right as usize]);
        let mid = self.first_triangle(right);
        let current = self.bytes[index as usize] & KERNEL_BITS as u8;
        let (mut n_left, mut n_right, mut any_visit) = (0usize, 0usize, false);
        for entry in &mut self.arena[at..at + n] {
            let r = entry[0] & RAY;
            let ray = &self.prepared[r as usize];
            let ray_hits = hits_of(offsets, hits, r);
            let mut word = entry[0] & (RAY | VISITS);
            any_visit |= word & VISITS != 0;
            if any_in(ray_hits, lo, mid) {
                word |= HIT_LEFT;
            }
            if any_in(ray_hits, mid, hi) {
                word |= HIT_RIGHT;
            }
            if ray.hits_box(&left_box.min, &left_box.max) {
                word |= CROSS_LEFT;
                n_left += 1;
            }
            if ray.hits_box(&right_box.min, &right_box.max) {
                word |= CROSS_RIGHT;
                n_right += 1;
            }
            entry[0] = word;
        }
        let top = at + n;
        for (side, count) in [(0usize, n_left), (1, n_right)] {
            if self.arena.len() < top + count {
                return Err(Full);
            }
            let (cross, skipped_by) = if side == 0 {
                (CROSS_LEFT, HIT_RIGHT)
            } else {
                (CROSS_RIGHT, HIT_LEFT)
            };
            let mut k = top;
            for e in at..at + n {
                let word = self.arena[e][0];
                if word & cross == 0 {
                    continue;
                }
                let r = word & RAY;
                // A child is skipped when its sibling goes first and holds a hit.
                let sibling_first = right_first(&self.prepared[r as usize], current) == (side == 0);
                let skipped = sibling_first && word & skipped_by != 0;
                let visits = if word & VISITS != 0 && !skipped { VISITS } else { 0 };
                self.arena[k] = [r | visits, 0];
                k += 1;
            }
            let (child, child_lo, child_hi) = if side == 0 {
                (left, lo, mid)
            } else {
                (right, mid, hi)
            };
            self.solve(child, child_lo, child_hi, top, count)?;
            if side == 0 {
                // The left costs into the entries; the right list reuses the space.
                let mut k = top;
                for e in at..at + n {
                    self.arena[e][1] = if self.arena[e][0] & CROSS_LEFT != 0 {
                        k += 1;
                        self.arena[k - 1][1]
                    } else {
                        1
                    };
                }
            }
        }
        // Per entry, the node's cost left child first and right child first
        // (a child not crossed costs its box test).
        let first_costs = |arena: &[[u32; 2]], e: usize, k: &mut usize| -> (u32, u32) {
            let [word, cost_left] = arena[e];
            let cost_right = if word & CROSS_RIGHT != 0 {
                *k += 1;
                arena[*k - 1][1]
            } else {
                1
            };
            let miss = |hit: u32, cost: u32| if word & hit != 0 { 0 } else { cost };
            (
                1u32.saturating_add(cost_left)
                    .saturating_add(miss(HIT_LEFT, cost_right)),
                1u32.saturating_add(cost_right)
                    .saturating_add(miss(HIT_RIGHT, cost_left)),
            )
        };
        // An order sends all rays of one octant the same way: two sums each.
        let mut sums = [[0u64; 2]; 8];
        let mut present = 0u8;
        let mut k = top;
        for e in at..at + n {
            let (left_cost, right_cost) = first_costs(self.arena, e, &mut k);
            let word = self.arena[e][0];
            if !any_visit || word & VISITS != 0 {
                let octant = (self.prepared[(word & RAY) as usize].negative_bits() & 7) as usize;
                sums[octant][0] += u64::from(left_cost);
                sums[octant][1] += u64::from(right_cost);
                present |= 1 << octant;
            }
        }
        let total = |nibble: u8| -> u64 {
            let (kernel, axis) = (Kernel::from_bits(u32::from(nibble)), nibble >> 2);
            (0..8)
                .filter(|&o| present >> o & 1 != 0)
                .map(|o| sums[o][usize::from(kernel.right_first((o >> axis) & 1 != 0))])
                .sum()
        };
        let mut order = current;
        let mut best = total(current);
        let mut worst = best;
        for candidate in candidates(self.all, current >> 2) {
            let c = total(candidate);
            worst = worst.max(c);
            if c < best {
                best = c;
                order = candidate;
            }
        }
        let informed = if best < worst { INFORMED } else { 0 };
        self.bytes[index as usize] = informed | order;
        let mut k = top;
        for e in at..at + n {
            let (left_cost, right_cost) = first_costs(self.arena, e, &mut k);
            let r = self.arena[e][0] & RAY;
            self.arena[e][1] = if right_first(&self.prepared[r as usize], order) {
                right_cost
            } else {
                left_cost
            };
        }
        Ok(())
    }

    /// Tests of ray `r` through `view`'s tree (the solver's) as chosen: the
    /// binary traversal, with each node's chosen kernel and each leaf in its
    /// new order, a triangle hit when the ray's renumbered hits hold it.
    pub(super) fn tests(&self, view: &BvhView<'_>, r: u32) -> u64 {
        let ray_hits = hits_of(self.offsets, self.hits, r);
        let mut stats = TraversalStats::default();
        let mut ray = self.prepared[r as usize];
        traverse(
            view,
            &mut ray,
            &mut stats,
            &mut Chosen(self.bytes),
            |position, _, _| Step::stop_if(ray_hits.binary_search(&position).is_ok()),
        );
        stats.nodes + stats.triangles
    }
}

/// The child order of the kernel nibbles being chosen (a node byte's low
/// four bits, as `meta`'s).
struct Chosen<'b>(&'b [u8]);

impl ChildOrder for Chosen<'_> {
    #[inline]
    fn right_first(&mut self, index: u32, _: &Node, ray: &PreparedRay) -> bool {
        right_first(ray, self.0[index as usize] & 0xF)
    }
}

/// The (kernel, axis) nibbles a node whose kernel axis is `axis` may take,
/// in srdh-build's `KernelSet::orders` order: left- and right-first on
/// `axis`, then (with all kernels) front-to-back and back-to-front on x, y
/// and z.
fn candidates(all: bool, axis: u8) -> impl Iterator<Item = u8> {
    let nibble = |kernel: Kernel, axis: u8| axis << 2 | kernel as u8;
    let lr = [nibble(Kernel::LeftFirst, axis), nibble(Kernel::RightFirst, axis)];
    let directed = [Kernel::FrontToBack, Kernel::BackToFront]
        .into_iter()
        .flat_map(move |k| (0..3u8).map(move |a| nibble(k, a)))
        .filter(move |_| all);
    lr.into_iter().chain(directed)
}
