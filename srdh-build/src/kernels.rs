//! Choosing kernels for a fixed tree from representative rays, with the SRDH
//! paper's exact recursive cost, and the per-ray oracle lower bound.
//!
//! For a ray `r` and node `N` (Feltman et al., HPG 2012):
//! `C(N,r) = c_b + I(N,r)·C′(N,r)`, with
//! `C′(N,r) = (1−κ̄(r)·H(R,r))·C(L,r) + (1−κ(r)·H(L,r))·C(R,r)`
//! for an inner node, and for a leaf the triangle tests until the first hit.
//! `I` says the ray's segment crosses the box, `H` that it hits a triangle of
//! the subtree. With `c_b = c_p = 1` this is exactly the box plus triangle
//! tests the traversal makes (tested below).

use crate::allhits::AllHits;
use crate::srdh::KernelSet;
use crate::tree::Bvh;
use rayon::prelude::*;
use srdh_core::{Axis, Kernel, Node, PreparedRay, Ray};
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};

/// Below this many rays a subtree is solved on one thread.
const PARALLEL_RAYS: usize = 256;

/// Box and triangle test costs of the cost model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Costs {
    /// One ray/box test (`c_b`).
    pub box_test: f64,
    /// One ray/triangle test (`c_p`).
    pub triangle_test: f64,
}

impl Default for Costs {
    fn default() -> Self {
        Costs {
            box_test: 1.0,
            triangle_test: 1.0,
        }
    }
}

/// What the cost model needs of a tree's leaves, for rays numbered by
/// their position in the ray slice: `H(N, r)`, and the tests a leaf makes.
/// Triangle leaves ([`HitIndex`]) are one kind; a top level's instances
/// ([`crate::instances`]) are another.
pub(crate) trait Leaves: Sync {
    /// `H(node, ray)`: whether `ray` hits anything under node `node`.
    fn hits_subtree(&self, node: u32, ray: u32) -> bool;

    /// The tests, each priced `Costs::triangle_test`, that `ray` makes in
    /// `leaf` once it has reached it (and its box test passed).
    fn leaf_tests(&self, leaf: &Node, ray: u32) -> f64;
}

/// The rays' hits as positions in `bvh`'s triangle array, per ray ascending,
/// and each node's triangle range: enough to answer `H(N, r)` by a binary
/// search.
struct HitIndex {
    offsets: Vec<usize>,
    positions: Vec<u32>,
    /// `range[n]`: the triangles under node `n` (consecutive in leaf order).
    range: Vec<(u32, u32)>,
}

impl HitIndex {
    fn new(bvh: &Bvh, hits: &AllHits) -> HitIndex {
        let position_of = bvh.positions();
        let mut offsets = Vec::with_capacity(hits.ray_count() + 1);
        offsets.push(0);
        let mut positions = Vec::with_capacity(hits.total_hits());
        for r in 0..hits.ray_count() {
            let first = positions.len();
            // A hit of a triangle this tree does not have (a record of
            // another scene) names nothing here.
            positions.extend(
                hits.hits(r)
                    .iter()
                    .filter_map(|&t| position_of.get(t as usize).copied()),
            );
            positions[first..].sort_unstable();
            offsets.push(positions.len());
        }
        let range = bvh.subtree_ranges();
        HitIndex {
            offsets,
            positions,
            range,
        }
    }

    /// The positions ray `ray` hits, ascending (none for a ray past the
    /// record's end: `rays` and `hits` of different lengths).
    fn hits(&self, ray: u32) -> &[u32] {
        match (self.offsets.get(ray as usize), self.offsets.get(ray as usize + 1)) {
            (Some(&a), Some(&b)) => &self.positions[a..b],
            _ => &[],
        }
    }
}

impl Leaves for HitIndex {
    fn hits_subtree(&self, node: u32, ray: u32) -> bool {
        let (lo, hi) = self.range[node as usize];
        let hits = self.hits(ray);
        let i = hits.partition_point(|&p| p < lo);
        i < hits.len() && hits[i] < hi
    }

    /// Triangle tests up to and including the first hit.
    fn leaf_tests(&self, leaf: &Node, ray: u32) -> f64 {
        let (lo, hi) = (leaf.index, leaf.index + leaf.triangle_count());
        let hits = self.hits(ray);
        let i = hits.partition_point(|&p| p < lo);
        f64::from(if i < hits.len() && hits[i] < hi {
            hits[i] - lo + 1
        } else {
            leaf.triangle_count()
        })
    }
}

struct Solver<'a, L> {
    nodes: &'a [Node],
    rays: &'a [PreparedRay],
    index: &'a L,
    kernels: Vec<AtomicU8>,
    /// Each node's kernel axis (index 0..3).
    axes: Vec<AtomicU8>,
    /// Whether the rays told the kernels apart at the node (not all of them
    /// priced it the same).
    informed: Vec<AtomicBool>,
    set: Option<KernelSet>,
    costs: Costs,
}

impl<L: Leaves> Solver<'_, L> {
    fn kernel(&self, node: u32) -> Kernel {
        Kernel::from_bits(u32::from(self.kernels[node as usize].load(Ordering::Relaxed)))
    }

    fn axis(&self, node: u32) -> Axis {
        Axis::from_index(usize::from(self.axes[node as usize].load(Ordering::Relaxed))).unwrap_or(Axis::X)
    }

    fn right_first(&self, (kernel, axis): (Kernel, Axis), ray: u32) -> bool {
        kernel.right_first((self.rays[ray as usize].negative_bits() >> axis.index()) & 1 != 0)
    }

    /// `C(node, r)` for every ray of `cross` (rays whose segment crosses the
    /// node's box, each with whether it visits the node under the current
    /// kernels). With a kernel set, first re-choose the node's kernel (and
    /// kernel axis) to minimise the cost summed over the rays that visit it,
    /// or over all crossing rays when none does.
    fn solve(&self, node_index: u32, cross: &[(u32, bool)]) -> Vec<f64> {
        let node = &self.nodes[node_index as usize];
        if cross.is_empty() {
            // No ray to price or to choose by: the subtree keeps its kernels
            // (and stays uninformed), and most of a tree is such subtrees.
            return Vec::new();
        }
        let cb = self.costs.box_test;
        if node.is_leaf() {
            return cross
                .iter()
                .map(|&(r, _)| cb + self.costs.triangle_test * self.index.leaf_tests(node, r))
                .collect();
        }
        let children = [node.index, node.index + 1];
        let current = (self.kernel(node_index), self.axis(node_index));
        // Per ray of `cross`: `H(child, r)` for each child (bits 0 and 1),
        // and whether its segment crosses each child's box (bits 2 and 3).
        // Per child: the rays that cross it, with whether they visit it under
        // the current kernel. Few buffers a node: most nodes have few rays.
        let mut flags: Vec<u8> = Vec::with_capacity(cross.len());
        let mut child_cross: [Vec<(u32, bool)>; 2] = [Vec::new(), Vec::new()];
        for &(r, visits) in cross {
            let ray = &self.rays[r as usize];
            let hits = children.map(|c| self.index.hits_subtree(c, r));
            let right_first = self.right_first(current, r);
            let mut f = u8::from(hits[0]) | u8::from(hits[1]) << 1;
            for side in 0..2 {
                let c = &self.nodes[children[side] as usize];
                if ray.hits_box(&c.min, &c.max) {
                    f |= 4 << side;
                    // Side 0 is skipped when the right child goes first and hits.
                    let skipped = if side == 0 {
                        right_first && hits[1]
                    } else {
                        !right_first && hits[0]
                    };
                    child_cross[side].push((r, visits && !skipped));
                }
            }
            flags.push(f);
        }
        let [cross_l, cross_r] = &child_cross;
        let (cost_l, cost_r) = if cross.len() > PARALLEL_RAYS {
            rayon::join(
                || self.solve(children[0], cross_l),
                || self.solve(children[1], cross_r),
            )
        } else {
            (self.solve(children[0], cross_l), self.solve(children[1], cross_r))
        };
        // The node's cost for each ray with the left child first, and with
        // the right child first (a child not crossed costs its box test).
        let mut child_costs = [cost_l.into_iter(), cost_r.into_iter()];
        let first_costs: Vec<(f64, f64)> = flags
            .iter()
            .map(|&f| {
                let [cl, cr] = [0, 1].map(|side| {
                    if f & 4 << side != 0 {
                        child_costs[side].next().unwrap_or(cb)
                    } else {
                        cb
                    }
                });
                (
                    cb + cl + if f & 1 != 0 { 0.0 } else { cr },
                    cb + cr + if f & 2 != 0 { 0.0 } else { cl },
                )
            })
            .collect();
        let mut order = current;
        if let Some(set) = self.set {
            // An order sends all rays of one octant (direction signs) the same
            // way, so it is priced from two sums per octant, not ray by ray.
            let any_visit = cross.iter().any(|&(_, v)| v);
            let mut by_octant = [None::<(f64, f64)>; 8];
            for (&(r, visits), &(left, right)) in cross.iter().zip(&first_costs) {
                if !any_visit || visits {
                    let octant = (self.rays[r as usize].negative_bits() & 7) as usize;
                    let sums = by_octant[octant].get_or_insert((0.0, 0.0));
                    sums.0 += left;
                    sums.1 += right;
                }
            }
            let total = |(kernel, axis): (Kernel, Axis)| -> f64 {
                by_octant
                    .iter()
                    .enumerate()
                    .filter_map(|(octant, sums)| {
                        sums.map(|(left, right)| {
                            if kernel.right_first((octant >> axis.index()) & 1 != 0) {
                                right
                            } else {
                                left
                            }
                        })
                    })
                    .sum()
            };
            let mut best = total(current);
            let mut worst = best;
            for candidate in set.orders(current.1) {
                let c = total(candidate);
                worst = worst.max(c);
                if c < best {
                    best = c;
                    order = candidate;
                }
            }
            if best < worst {
                self.informed[node_index as usize].store(true, Ordering::Relaxed);
            }
            self.kernels[node_index as usize].store(order.0 as u8, Ordering::Relaxed);
            self.axes[node_index as usize].store(order.1 as u8, Ordering::Relaxed);
        }
        cross
            .iter()
            .zip(first_costs)
            .map(|(&(r, _), (left, right))| if self.right_first(order, r) { right } else { left })
            .collect()
    }
}

fn solver<'a, L: Leaves>(
    nodes: &'a [Node],
    rays: &'a [PreparedRay],
    index: &'a L,
    set: Option<KernelSet>,
    costs: Costs,
) -> Solver<'a, L> {
    Solver {
        nodes,
        rays,
        index,
        kernels: nodes.iter().map(|n| AtomicU8::new(n.kernel() as u8)).collect(),
        axes: nodes.iter().map(|n| AtomicU8::new(n.axis_bits() as u8)).collect(),
        informed: nodes.iter().map(|_| AtomicBool::new(false)).collect(),
        set,
        costs,
    }
}

fn root_rays(nodes: &[Node], rays: &[PreparedRay]) -> Vec<u32> {
    let Some(root) = nodes.first() else {
        return Vec::new();
    };
    (0..rays.len() as u32)
        .filter(|&r| {
            let ray = &rays[r as usize];
            ray.is_traceable() && ray.hits_box(&root.min, &root.max)
        })
        .collect()
}

/// Re-choose every inner node's kernel from `set` (with `KernelSet::All`, the
/// direction-dependent kernels on any axis) to minimise the exact cost
/// of `rays` (whose every hit in `bvh` is `hits`), bottom-up: a node's
/// kernel is chosen knowing its subtrees' costs under their chosen kernels,
/// weighted by the rays that visit it under the kernels of the previous
/// pass. `passes` rounds (2 is plenty; each is one sweep).
///
/// Where the rays do not tell the kernels apart (no ray crosses the node, or
/// every kernel prices it the same), the node visits the child nearer the ray
/// origin first (front-to-back on its kernel axis) when the set has that
/// kernel: a shadow ray's occluder lies near its origin more often than not
/// (the surface shadowing itself; docs/decisions.md, *Front-to-back where
/// the rays do not tell*). With `lr` the node takes its parent's kernel.
///
/// `hits` should be of `rays` in a tree over `bvh`'s triangles
/// ([`AllHits::trace`]); a ray past its end counts as hitting nothing and a
/// hit of a triangle `bvh` lacks is ignored, so a mismatched record gives
/// poor kernels, never a panic.
pub fn choose_kernels(
    bvh: &mut Bvh,
    rays: &[Ray],
    hits: &AllHits,
    set: KernelSet,
    costs: Costs,
    passes: usize,
) {
    if bvh.nodes().is_empty() {
        return;
    }
    let prepared: Vec<PreparedRay> = rays.par_iter().map(PreparedRay::new).collect();
    // Kernels change between passes; the tree, and so the hits' positions, do not.
    let index = HitIndex::new(bvh, hits);
    let chosen = choose_orders(bvh.nodes(), &prepared, &index, set, costs, passes);
    bvh.set_kernels_on(|i, _| chosen[i]);
}

/// [`choose_kernels`] over any kind of leaves: each node's (kernel, kernel
/// axis), by node index, starting from those `nodes` carry.
pub(crate) fn choose_orders(
    nodes: &[Node],
    prepared: &[PreparedRay],
    index: &impl Leaves,
    set: KernelSet,
    costs: Costs,
    passes: usize,
) -> Vec<(Kernel, Axis)> {
    if nodes.is_empty() {
        return Vec::new();
    }
    // The solver's kernels are the tree's, carried from pass to pass.
    let s = solver(nodes, prepared, index, Some(set), costs);
    let cross: Vec<(u32, bool)> = root_rays(nodes, prepared)
        .into_iter()
        .map(|r| (r, true))
        .collect();
    let nearer_first = set.kernels().contains(&Kernel::FrontToBack);
    for _ in 0..passes {
        for informed in &s.informed {
            informed.store(false, Ordering::Relaxed);
        }
        s.solve(0, &cross);
        let informed = |n: usize| s.informed[n].load(Ordering::Relaxed);
        let set_kernel = |n: usize, kernel: Kernel| s.kernels[n].store(kernel as u8, Ordering::Relaxed);
        if nearer_first && !informed(0) {
            set_kernel(0, Kernel::FrontToBack);
        }
        // Parents precede children, so one forward sweep propagates.
        for (i, node) in nodes.iter().enumerate() {
            if !node.is_leaf() {
                for child in [node.index as usize, node.index as usize + 1] {
                    if !informed(child) {
                        if nearer_first {
                            set_kernel(child, Kernel::FrontToBack);
                        } else {
                            set_kernel(child, s.kernel(i as u32));
                            s.axes[child].store(s.axes[i].load(Ordering::Relaxed), Ordering::Relaxed);
                        }
                    }
                }
            }
        }
    }
    (0..nodes.len() as u32)
        .map(|n| (s.kernel(n), s.axis(n)))
        .collect()
}

/// `C(root, r)` of the cost model for every ray, under the tree's kernels
/// (degenerate rays and rays that miss the root: 0, as the traversal does no
/// work for a degenerate ray; a ray that misses the root costs one box test).
#[must_use]
pub fn model_costs(bvh: &Bvh, rays: &[Ray], hits: &AllHits, costs: Costs) -> Vec<f64> {
    let prepared: Vec<PreparedRay> = rays.par_iter().map(PreparedRay::new).collect();
    model_costs_of(bvh.nodes(), &prepared, &HitIndex::new(bvh, hits), costs)
}

/// [`model_costs`] over any kind of leaves.
pub(crate) fn model_costs_of(
    nodes: &[Node],
    prepared: &[PreparedRay],
    index: &impl Leaves,
    costs: Costs,
) -> Vec<f64> {
    let s = solver(nodes, prepared, index, None, costs);
    let cross: Vec<(u32, bool)> = root_rays(nodes, prepared)
        .into_iter()
        .map(|r| (r, true))
        .collect();
    let crossing = if nodes.is_empty() {
        Vec::new()
    } else {
        s.solve(0, &cross)
    };
    let mut out: Vec<f64> = prepared
        .iter()
        .map(|r| {
            if r.is_traceable() && !nodes.is_empty() {
                costs.box_test
            } else {
                0.0
            }
        })
        .collect();
    for (&(r, _), c) in cross.iter().zip(crossing) {
        out[r as usize] = c;
    }
    out
}

/// The cheapest any-hit traversal of `bvh` for one ray if the child order
/// could be chosen per ray and per node (a lower bound for every kernel
/// assignment of this tree): fewest nodes visited, then fewest triangle tests.
#[must_use]
pub fn oracle_stats(bvh: &Bvh, ray: &Ray) -> srdh_core::TraversalStats {
    fn visit(bvh: &Bvh, index: u32, ray: &PreparedRay) -> (bool, (u64, u64)) {
        let node = &bvh.nodes()[index as usize];
        if !ray.hits_box(&node.min, &node.max) {
            return (false, (1, 0));
        }
        if node.is_leaf() {
            let first = node.index as usize;
            let leaf = &bvh.triangles()[first..first + node.triangle_count() as usize];
            return match leaf.iter().position(|t| t.intersect(ray).is_some()) {
                Some(i) => (true, (1, i as u64 + 1)),
                None => (false, (1, leaf.len() as u64)),
            };
        }
        let (hl, cl) = visit(bvh, node.index, ray);
        let (hr, cr) = visit(bvh, node.index + 1, ray);
        let add = |a: (u64, u64), b: (u64, u64)| (a.0 + b.0, a.1 + b.1);
        let left_first = if hl { cl } else { add(cl, cr) };
        let right_first = if hr { cr } else { add(cl, cr) };
        (hl || hr, add((1, 0), left_first.min(right_first)))
    }
    let prepared = PreparedRay::new(ray);
    if bvh.nodes().is_empty() || !prepared.is_traceable() {
        return srdh_core::TraversalStats::default();
    }
    let (_, (nodes, triangles)) = visit(bvh, 0, &prepared);
    srdh_core::TraversalStats { nodes, triangles }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::sah::{build_sah, SahConfig};
    use srdh_core::{occluded_counted, Triangle};

    /// A hits record of another tree (more triangles) or of fewer rays gives
    /// kernels and costs, never a panic.
    #[test]
    fn mismatched_hit_records_are_survived() {
        let (small, _) = scene(1, 30, 0);
        let (big, rays) = scene(2, 300, 200);
        let mut tree = build_sah(&small, &SahConfig::default()).unwrap();
        let other = build_sah(&big, &SahConfig::default()).unwrap();
        let of_other = AllHits::trace(&other, &rays);
        assert!(of_other.total_hits() > 0);
        let fewer = AllHits::trace(&other, &rays[..10]);
        for hits in [&of_other, &fewer] {
            choose_kernels(&mut tree, &rays, hits, KernelSet::All, Costs::default(), 2);
            assert_eq!(
                model_costs(&tree, &rays, hits, Costs::default()).len(),
                rays.len()
            );
        }
    }

    /// A seeded soup of small triangles and rays through it.
    pub(crate) fn scene(seed: u64, n: usize, rays: usize) -> (Vec<Triangle>, Vec<Ray>) {
        let mut state = seed;
        let mut next = move || {
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32
        };
        let tris = (0..n)
            .map(|_| {
                let c = [next() * 10.0, next() * 10.0, next() * 10.0];
                let mut v = |c: [f32; 3], s: f32| {
                    [
                        c[0] + s * (next() - 0.5),
                        c[1] + s * (next() - 0.5),
                        c[2] + s * (next() - 0.5),
                    ]
                };
                Triangle::new(v(c, 2.0), v(c, 2.0), v(c, 2.0))
            })
            .collect();
        let rays = (0..rays)
            .map(|_| {
                let o = [next() * 12.0 - 1.0, next() * 12.0 - 1.0, next() * 12.0 - 1.0];
                let p = [next() * 12.0 - 1.0, next() * 12.0 - 1.0, next() * 12.0 - 1.0];
                Ray::new(o, [p[0] - o[0], p[1] - o[1], p[2] - o[2]], 0.0, 1.0)
            })
            .collect();
        (tris, rays)
    }

    #[test]
    fn cost_model_equals_the_tests_the_traversal_makes() {
        let (tris, rays) = scene(7, 600, 400);
        let mut bvh = build_sah(
            &tris,
            &SahConfig {
                max_leaf_size: 4,
                ..SahConfig::default()
            },
        )
        .unwrap();
        // Mixed kernels on mixed kernel axes (most not the split axis), so
        // every kernel's formula is exercised.
        let axes = [Axis::X, Axis::Y, Axis::Z];
        bvh.set_kernels_on(|i, _| (Kernel::ALL[(i * 7 + i / 3) % 4], axes[(i * 5 + i / 7) % 3]));
        let hits = AllHits::trace(&bvh, &rays);
        let model = model_costs(&bvh, &rays, &hits, Costs::default());
        for (r, ray) in rays.iter().enumerate() {
            let (_, stats) = occluded_counted(&bvh.view(), ray);
            assert_eq!(model[r], (stats.nodes + stats.triangles) as f64, "ray {r}");
        }
    }

    #[test]
    fn nodes_no_ray_tells_apart_visit_the_nearer_child_first() {
        let (tris, rays) = scene(5, 500, 0);
        let sah = build_sah(&tris, &SahConfig::default()).unwrap();
        let hits = AllHits::trace(&sah, &rays);
        let inner = |bvh: &Bvh| {
            bvh.nodes()
                .iter()
                .filter(|n| !n.is_leaf())
                .copied()
                .collect::<Vec<_>>()
        };
        let mut all = sah.clone();
        choose_kernels(&mut all, &rays, &hits, KernelSet::All, Costs::default(), 2);
        for (chosen, built) in inner(&all).iter().zip(inner(&sah)) {
            assert_eq!(chosen.kernel(), Kernel::FrontToBack);
            assert_eq!(chosen.axis_bits(), built.axis_bits(), "the split axis is kept");
        }
        // Without front-to-back in the set, they keep the root's kernel.
        let mut lr = sah.clone();
        lr.set_kernels(|_, _| Kernel::RightFirst);
        choose_kernels(&mut lr, &rays, &hits, KernelSet::Lr, Costs::default(), 2);
        assert!(inner(&lr).iter().all(|n| n.kernel() == Kernel::RightFirst));
    }

    #[test]
    fn chosen_kernels_never_cost_more_on_the_training_rays() {
        let (tris, rays) = scene(11, 2000, 1500);
        let mut bvh = build_sah(&tris, &SahConfig::default()).unwrap();
        let hits = AllHits::trace(&bvh, &rays);
        let total = |bvh: &Bvh| -> u64 {
            rays.iter()
                .map(|r| {
                    let s = occluded_counted(&bvh.view(), r).1;
                    s.nodes + s.triangles
                })
                .sum()
        };
        let before = total(&bvh);
        choose_kernels(&mut bvh, &rays, &hits, KernelSet::All, Costs::default(), 2);
        let after = total(&bvh);
        assert!(after <= before, "{after} > {before}");
        // Any-axis kernels are taken where the rays prefer them.
        let off_split = {
            let split = build_sah(&tris, &SahConfig::default()).unwrap();
            bvh.nodes()
                .iter()
                .zip(split.nodes())
                .filter(|(a, b)| !a.is_leaf() && a.axis_bits() != b.axis_bits())
                .count()
        };
        assert!(off_split > 0, "no node took another kernel axis");
        // And the oracle bounds every kernel assignment from below.
        let oracle: u64 = rays.iter().map(|r| oracle_stats(&bvh, r)).map(|s| s.nodes).sum();
        let nodes: u64 = rays
            .iter()
            .map(|r| occluded_counted(&bvh.view(), r).1.nodes)
            .sum();
        assert!(oracle <= nodes);
    }
}
