//! Collapsing a binary tree into 4-wide nodes that keep its child order.
//!
//! Each wide node takes the place of a binary inner node and up to two
//! levels of its descendants: starting from the node's two children, the
//! inner child the most training rays visit (with no rays, the one of
//! largest surface area: the likeliest to be hit) is replaced by its own
//! two children until there are four ([`Opening`]). For each of the
//! eight direction octants, the wide node stores the order in which the
//! merged nodes' kernels reach its children, so the wide traversal tests the
//! binary traversal's triangles in the binary traversal's order. A binary leaf of more than
//! [`MAX_WIDE_LEAF_TRIANGLES`] triangles becomes a wide node of chunks.

use crate::aabb::Aabb;
use srdh_core::wide::{MAX_WIDE_INDEX, MAX_WIDE_LEAF_TRIANGLES, WIDTH};
use srdh_core::{
    occluded_counted_wide_subtree, occluded_counted_with_order, BvhView, Node, PreparedRay, Ray, Triangle,
    WideNode,
};

/// Which inner child a wide node opens first while it has room.
#[derive(Clone, Copy, Debug)]
pub enum Opening<'a> {
    /// The one of largest surface area: the likeliest to be hit by a ray
    /// through its parent, with no rays to tell.
    Area,
    /// The one the most rays visit (`visits[binary node]`), of equals the
    /// larger: the nodes a training set walks through most become the ones
    /// a wide visit skips. See [`visits`].
    Visits(&'a [u32]),
}

/// How many of `rays` the binary traversal (with the stored kernels) visits
/// each binary node of `view` with: the weights of [`Opening::Visits`].
#[must_use]
pub fn visits(view: &BvhView<'_>, rays: &[Ray]) -> Vec<u32> {
    let mut visits = vec![0u32; view.nodes().len()];
    for ray in rays {
        let negative = PreparedRay::new(ray).negative_bits();
        let _ = occluded_counted_with_order(view, ray, |index, node| {
            if let Some(v) = visits.get_mut(index as usize) {
                *v = v.saturating_add(1);
            }
            node.kernel().right_first(negative >> node.axis_bits() & 1 != 0)
        });
    }
    visits
}

/// The wide tree of the binary tree `nodes` over `triangles` (which must be
/// a valid pair-preorder tree, as [`srdh_core::BvhView::new`] proves), in
/// preorder, opening children as `opening` says. Empty for an empty tree;
/// `None` for a tree whose triangles or wide nodes outnumber what a child
/// word indexes ([`MAX_WIDE_INDEX`], far past what a blob holds), which is
/// then traced through its binary nodes.
#[must_use]
pub fn collapse(nodes: &[Node], triangles: &[Triangle], opening: Opening<'_>) -> Option<Vec<WideNode>> {
    if triangles.len() > MAX_WIDE_INDEX as usize {
        return None;
    }
    let mut out = Vec::with_capacity(nodes.len() / 2 + 1);
    let Some(root) = nodes.first() else {
        return Some(out);
    };
    if root.is_leaf() && root.triangle_count() <= MAX_WIDE_LEAF_TRIANGLES {
        let mut wide = WideNode::EMPTY;
        wide.arity = 1;
        wide.set_slot_box(0, root.min, root.max);
        wide.child[0] = WideNode::leaf_word(root.index, root.triangle_count());
        out.push(wide);
    } else if root.is_leaf() {
        emit_chunks(0, root.index, root.triangle_count(), triangles, &mut out);
    } else {
        // Visits first, area among equals: a visit count is exact in f64.
        let priority = |b: u32| -> (f64, f32) {
            let visits = match opening {
                Opening::Area => 0.0,
                Opening::Visits(v) => f64::from(v.get(b as usize).copied().unwrap_or(0)),
            };
            (visits, half_area(&nodes[b as usize]))
        };
        emit(nodes, 0, triangles, &mut out, &priority);
    }
    (out.len() <= MAX_WIDE_INDEX as usize).then_some(out)
}

/// The fewest wide nodes a tree with `leaves` binary leaves of at most
/// [`MAX_WIDE_LEAF_TRIANGLES`] triangles collapses into: `W` nodes have at
/// most `4W` slots, which hold the leaves and the `W - 1` non-root nodes.
#[must_use]
pub const fn fewest_wide_nodes(leaves: usize) -> usize {
    match leaves {
        0 => 0,
        1 => 1,
        _ => (leaves - 1).div_ceil(WIDTH - 1),
    }
}

/// Levels of a wide tree in preorder (0 when empty): children come after
/// their parent, so one reverse sweep sees every child's depth first.
#[must_use]
pub fn depth(wide: &[WideNode]) -> u32 {
    let mut depths = vec![0u32; wide.len()];
    for n in (0..wide.len()).rev() {
        let node = &wide[n];
        let below = (0..usize::from(node.arity))
            .filter(|&s| node.slot_count(s) == 0)
            .filter_map(|s| depths.get(node.slot_index(s) as usize).copied())
            .max()
            .unwrap_or(0);
        depths[n] = below + 1;
    }
    depths.first().copied().unwrap_or(0)
}

/// Half the surface area of a binary node's box: which child to open next.
fn half_area(node: &Node) -> f32 {
    Aabb {
        min: glam::Vec3A::from_array(node.min),
        max: glam::Vec3A::from_array(node.max),
    }
    .half_area()
}

/// Write the wide node replacing binary inner node `index`, then its
/// subtrees in slot order (preorder); returns its wide index.
fn emit(
    nodes: &[Node],
    index: u32,
    triangles: &[Triangle],
    out: &mut Vec<WideNode>,
    priority: &dyn Fn(u32) -> (f64, f32),
) -> u32 {
    let node = &nodes[index as usize];
    let mut slots: Vec<u32> = vec![node.index, node.index + 1];
    // Binary inner nodes merged into this wide node, the root among them.
    let mut merged: Vec<u32> = vec![index];
    while slots.len() < WIDTH {
        let widest = slots
            .iter()
            .enumerate()
            .filter(|(_, &b)| !nodes[b as usize].is_leaf())
            .max_by(|(_, &a), (_, &b)| {
                let ((va, aa), (vb, ab)) = (priority(a), priority(b));
                va.total_cmp(&vb).then(aa.total_cmp(&ab))
            })
            .map(|(position, _)| position);
        let Some(position) = widest else { break };
        let opened = slots[position];
        let left = nodes[opened as usize].index;
        slots.splice(position..=position, [left, left + 1]);
        merged.push(opened);
    }
    let mut wide = WideNode::EMPTY;
    wide.arity = slots.len() as u8;
    wide.binary = index;
    for octant in 0..8u32 {
        let mut visit = Vec::with_capacity(WIDTH);
        visiting_order(nodes, index, octant, &merged, &slots, &mut visit);
        let mut byte = 0u8;
        // Empty slots go last; their place in the order is never reached.
        for slot in 0..WIDTH {
            if !visit.contains(&slot) {
                visit.push(slot);
            }
        }
        for (k, &slot) in visit.iter().enumerate() {
            byte |= (slot as u8) << (2 * k);
        }
        wide.order[octant as usize] = byte;
    }
    let at = out.len();
    out.push(wide);
    for (slot, &b) in slots.iter().enumerate() {
        let child = &nodes[b as usize];
        out[at].set_slot_box(slot, child.min, child.max);
        if child.is_leaf() && child.triangle_count() <= MAX_WIDE_LEAF_TRIANGLES {
            out[at].child[slot] = WideNode::leaf_word(child.index, child.triangle_count());
        } else {
            let sub = if child.is_leaf() {
                emit_chunks(b, child.index, child.triangle_count(), triangles, out)
            } else {
                emit(nodes, b, triangles, out, priority)
            };
            out[at].child[slot] = WideNode::inner_word(sub);
        }
    }
    at as u32
}

/// Append, in DFS order from binary node `at`, the slots the kernels of
/// the `merged` nodes reach for a ray in `octant`.
fn visiting_order(
    nodes: &[Node],
    at: u32,
    octant: u32,
    merged: &[u32],
    slots: &[u32],
    visit: &mut Vec<usize>,
) {
    if let Some(slot) = slots.iter().position(|&s| s == at) {
        visit.push(slot);
        return;
    }
    if !merged.contains(&at) {
        return;
    }
    let node = &nodes[at as usize];
    let axis = node.axis_bits();
    let negative = (octant >> axis) & 1 != 0;
    let right_first = u32::from(node.kernel().right_first(negative));
    visiting_order(nodes, node.index + right_first, octant, merged, slots, visit);
    visiting_order(nodes, node.index + 1 - right_first, octant, merged, slots, visit);
}

/// Write a wide node over triangles `first .. first + count` of binary
/// leaf `leaf`, split into up to four consecutive chunks (each a leaf slot
/// of at most [`MAX_WIDE_LEAF_TRIANGLES`], or a further node of chunks),
/// each slot boxed tightly; returns its wide index.
fn emit_chunks(leaf: u32, first: u32, count: u32, triangles: &[Triangle], out: &mut Vec<WideNode>) -> u32 {
    let parts = count.clamp(1, WIDTH as u32);
    let at = out.len();
    let mut wide = WideNode::EMPTY;
    wide.arity = parts as u8;
    wide.binary = leaf;
    out.push(wide);
    let mut start = first;
    for part in 0..parts {
        let size = count / parts + u32::from(part < count % parts);
        let bounds = triangles[start as usize..(start + size) as usize]
            .iter()
            .fold(Aabb::EMPTY, |b, t| b.union(Aabb::of_triangle(t)));
        let slot = part as usize;
        out[at].set_slot_box(slot, bounds.min.to_array(), bounds.max.to_array());
        if size <= MAX_WIDE_LEAF_TRIANGLES {
            out[at].child[slot] = WideNode::leaf_word(start, size);
        } else {
            let sub = emit_chunks(leaf, start, size, triangles, out);
            out[at].child[slot] = WideNode::inner_word(sub);
        }
        start += size;
    }
    at as u32
}

/// Which binary nodes a trained bake's wide nodes merge: by area
/// ([`Opening::Area`]) or by the training rays' visits
/// ([`Opening::Visits`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum WideOpening {
    /// Open the children of largest surface area (what an SAH bake does).
    Area,
    /// Open the children the training rays visit most, so their frequent
    /// paths take the fewest wide steps.
    #[default]
    Rays,
}

/// Where a wide node's per-octant child orders come from: the kernels'
/// ([`collapse`]) or the training rays' ([`choose_orders`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum WideOrder {
    /// The order the merged binary nodes' kernels give: the wide traversal
    /// tests the binary traversal's triangles in its order.
    #[default]
    Kernels,
    /// Per node and octant, the permutation of its children that costs the
    /// training rays least.
    Rays,
}

/// Per slot of a wide node, for one ray: if the ray touches the slot, its
/// subtree's cost and whether it holds a hit.
type SlotCosts = [Option<(u64, bool)>; WIDTH];

/// The 24 orders of four slots, as order bytes.
fn permutations() -> Vec<u8> {
    let mut all = Vec::with_capacity(24);
    for byte in 0..=u8::MAX {
        let mut seen = 0u8;
        for k in 0..WIDTH {
            seen |= 1 << ((byte >> (2 * k)) & 3);
        }
        if seen == 0b1111 {
            all.push(byte);
        }
    }
    all
}

/// Re-choose, bottom-up, every wide node's order for each direction octant
/// from `rays`: the SRDH kernel choice for a node of four children. For
/// the rays of that octant whose segment touches the node's box, each
/// child's cost (wide nodes visited plus triangles tested in its subtree,
/// under the orders already chosen below) and whether it holds a hit are
/// traced once; the permutation with the least summed cost, each ray
/// stopping at its first child that holds a hit, replaces the stored one
/// where it is strictly cheaper. The answers never change.
///
/// `view` must carry the wide tree `wide` came from (validated), whose
/// order bytes are then replaced by the chosen ones.
pub fn choose_orders(view: BvhView<'_>, rays: &[Ray]) -> Vec<[u8; 8]> {
    let wide = view.wide_nodes();
    let mut orders: Vec<[u8; 8]> = wide.iter().map(|n| n.order).collect();
    if wide.is_empty() {
        return orders;
    }
    let permutations = permutations();
    let prepared: Vec<PreparedRay> = rays.iter().map(PreparedRay::new).collect();
    // Top-down, the rays whose segment touches each node's box (the box its
    // parent gives it; every traceable ray at the root).
    let mut reach: Vec<Vec<u32>> = vec![Vec::new(); wide.len()];
    reach[0] = (0..rays.len() as u32)
        .filter(|&r| prepared[r as usize].is_traceable())
        .collect();
    for n in 0..wide.len() {
        let node = &wide[n];
        for slot in 0..usize::from(node.arity) {
            if node.slot_count(slot) != 0 {
                continue;
            }
            let (min, max) = node.slot_box(slot);
            let child = node.slot_index(slot) as usize;
            reach[child] = reach[n]
                .iter()
                .copied()
                .filter(|&r| prepared[r as usize].hits_box(&min, &max))
                .collect();
        }
    }
    // Children come after their parent: a reverse sweep sees them first.
    let mut current = wide.to_vec();
    for n in (0..wide.len()).rev() {
        // SAFETY: `current` is `view`'s wide tree with order bytes replaced
        // by permutations, which keeps every invariant `BvhView` proved.
        let sub = unsafe {
            BvhView::with_wide_unchecked(
                view.nodes(),
                view.triangles(),
                view.depth(),
                &current,
                view.wide_depth(),
            )
        };
        let node = &current[n];
        // Per ray: its octant, and per slot, if the ray touches it, the
        // subtree's cost and whether it holds a hit.
        let per_ray: Vec<(usize, SlotCosts)> = reach[n]
            .iter()
            .map(|&r| {
                let (ray, p) = (&rays[r as usize], &prepared[r as usize]);
                let mut slots = [None; WIDTH];
                for (slot, out) in slots.iter_mut().enumerate().take(usize::from(node.arity)) {
                    let (min, max) = node.slot_box(slot);
                    if p.hits_box(&min, &max) {
                        let (hit, stats) =
                            occluded_counted_wide_subtree(&sub, node.child[slot], ray).unwrap_or_default();
                        *out = Some((stats.nodes + stats.triangles, hit));
                    }
                }
                ((p.negative_bits() & 0b111) as usize, slots)
            })
            .collect();
        let mut chosen = node.order;
        for (octant, order) in chosen.iter_mut().enumerate() {
            let cost_of = |byte: u8| -> u64 {
                let mut total = 0;
                for (_, slots) in per_ray.iter().filter(|(o, _)| *o == octant) {
                    for k in 0..WIDTH {
                        if let Some((cost, hit)) = slots[usize::from((byte >> (2 * k)) & 3)] {
                            total += cost;
                            if hit {
                                break;
                            }
                        }
                    }
                }
                total
            };
            let mut best = (cost_of(*order), *order);
            for &byte in &permutations {
                let cost = cost_of(byte);
                if cost < best.0 {
                    best = (cost, byte);
                }
            }
            *order = best.1;
        }
        current[n].order = chosen;
        orders[n] = chosen;
    }
    orders
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sah::{build_sah, SahConfig};
    use srdh_core::{occluded_binary, occluded_counted, occluded_counted_wide, BvhView, Kernel, Ray};

    fn scatter(n: usize, seed: u64) -> Vec<Triangle> {
        let mut state = seed;
        let mut next = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            ((state >> 40) as f32) / (1u64 << 24) as f32
        };
        (0..n)
            .map(|_| {
                let c = [next() * 10.0, next() * 10.0, next() * 10.0];
                let mut p = |k: f32| [c[0] + next() * k, c[1] + next() * k, c[2] + next() * k];
                Triangle::new(c, p(1.0), p(1.0))
            })
            .collect()
    }

    fn rays(n: usize, seed: u64) -> Vec<Ray> {
        let tris = scatter(n, seed);
        tris.iter()
            .map(|t| {
                let [a, b, _] = t.v;
                Ray::new(
                    a,
                    [b[0] - a[0] + 3.0, b[1] - a[1] - 2.0, b[2] - a[2] + 1.0],
                    0.0,
                    4.0,
                )
            })
            .collect()
    }

    /// Opening the children the training rays visit most keeps the answers
    /// and the triangle tests (the binary order), makes a valid tree, and
    /// walks those rays in fewer wide steps than opening by area here.
    #[test]
    fn opening_by_visits_shortens_the_trained_paths_and_keeps_the_answers() {
        let tris = scatter(3000, 9);
        let mut bvh = build_sah(&tris, &SahConfig::default()).unwrap();
        bvh.set_kernels(|i, _| Kernel::ALL[(i * 3) % 4]);
        let by_area = bvh.clone();
        let training = rays(800, 21);
        bvh.collapse_by_visits(&training);
        let view = bvh.view();
        let checked = BvhView::with_wide(view.nodes(), view.triangles(), view.wide_nodes()).unwrap();
        assert_eq!(checked.wide_depth(), view.wide_depth());
        assert_eq!(depth(view.wide_nodes()), view.wide_depth());
        assert_ne!(view.wide_nodes(), by_area.wide_nodes(), "another shape");
        let steps = |bvh: &crate::tree::Bvh, rays: &[Ray]| -> u64 {
            rays.iter()
                .map(|r| occluded_counted_wide(&bvh.view(), r).1.nodes)
                .sum()
        };
        assert!(steps(&bvh, &training) < steps(&by_area, &training));
        for ray in rays(3000, 23) {
            let (hit, wide) = occluded_counted_wide(&view, &ray);
            let (area_hit, area) = occluded_counted_wide(&by_area.view(), &ray);
            assert_eq!((hit, wide.triangles), (area_hit, area.triangles), "{ray:?}");
            assert_eq!(hit, occluded_binary(&view, &ray));
        }
        // A kernel change collapses again by the same visits.
        let mut changed = bvh.clone();
        changed.set_kernels(|i, _| Kernel::ALL[(i * 3) % 4]);
        assert_eq!(changed.wide_nodes(), bvh.wide_nodes());
    }

    /// Orders chosen from rays keep every answer and the tree valid, and
    /// cost the rays they were chosen from no more than the kernels' orders
    /// on these scenes; a training set that always meets one triangle first
    /// makes the root lead with its slot.
    #[test]
    fn orders_chosen_from_rays_keep_the_answers_and_cost_their_rays_less() {
        let tris = scatter(2000, 3);
        let mut bvh = build_sah(&tris, &SahConfig::default()).unwrap();
        bvh.set_kernels(|i, _| Kernel::ALL[i % 4]);
        let training = rays(600, 5);
        let cost = |bvh: &crate::tree::Bvh, rays: &[Ray]| -> u64 {
            rays.iter()
                .map(|r| {
                    let (_, s) = occluded_counted_wide(&bvh.view(), r);
                    s.nodes + s.triangles
                })
                .sum()
        };
        let before = cost(&bvh, &training);
        let kernels = bvh.clone();
        bvh.choose_wide_orders(&training);
        let view = bvh.view();
        BvhView::with_wide(view.nodes(), view.triangles(), view.wide_nodes()).unwrap();
        assert!(
            cost(&bvh, &training) < before,
            "{} {before}",
            cost(&bvh, &training)
        );
        for ray in rays(3000, 17) {
            assert_eq!(occluded_binary(&view, &ray), occluded_counted_wide(&view, &ray).0);
            assert_eq!(
                occluded_counted_wide(&kernels.view(), &ray).0,
                occluded_counted_wide(&view, &ray).0
            );
        }
        // Every ray heads +x into the triangle at the far corner.
        let target = view
            .triangles()
            .iter()
            .position(|t| t.v[0][0] > 9.0 && t.v[0][1] > 9.0)
            .unwrap() as u32;
        let [a, ..] = view.triangles()[target as usize].v;
        let aimed: Vec<Ray> = (0..50)
            .map(|i| {
                let o = [
                    a[0] - 0.5,
                    a[1] + 0.01 * (i % 5) as f32,
                    a[2] + 0.01 * (i / 5) as f32,
                ];
                Ray::new(o, [1.0, 0.3, 0.3], 0.0, 2.0)
            })
            .filter(|r| occluded_binary(&view, r))
            .collect();
        assert!(aimed.len() > 10, "{}", aimed.len());
        let mut aimed_bvh = kernels.clone();
        aimed_bvh.choose_wide_orders(&aimed);
        let root = aimed_bvh.wide_nodes()[0];
        let first = root.visiting_order(0)[0];
        let holds = |slot: usize| {
            let (index, count) = (root.slot_index(slot), root.slot_count(slot));
            let range = if count > 0 {
                index..index + count
            } else {
                let mut lo = u32::MAX;
                let mut hi = 0;
                let mut stack = vec![index];
                while let Some(n) = stack.pop() {
                    let node = aimed_bvh.wide_nodes()[n as usize];
                    for s in 0..usize::from(node.arity) {
                        if node.slot_count(s) > 0 {
                            lo = lo.min(node.slot_index(s));
                            hi = hi.max(node.slot_index(s) + node.slot_count(s));
                        } else {
                            stack.push(node.slot_index(s));
                        }
                    }
                }
                lo..hi
            };
            range.contains(&target)
        };
        assert!(holds(first), "slot {first} leads, the target is elsewhere");
        assert!(cost(&aimed_bvh, &aimed) <= cost(&kernels, &aimed));
    }

    /// The wide traversal answers as the binary one and tests exactly the
    /// same triangles, for every kernel and for leaves too big for a byte.
    #[test]
    fn the_wide_tree_tests_the_binary_trees_triangles_in_its_order() {
        let tris = scatter(3000, 7);
        for (max_leaf, kernels) in [(8, 0usize), (8, 1), (1, 2), (200, 3)] {
            let config = SahConfig {
                max_leaf_size: max_leaf,
                traversal_cost: if max_leaf > 8 { 1e6 } else { 1.0 },
                ..SahConfig::default()
            };
            let mut bvh = build_sah(&tris, &config).unwrap();
            bvh.set_kernels(|i, _| Kernel::ALL[(i * 7 + kernels) % 4]);
            let view = bvh.view();
            assert!(!view.wide_nodes().is_empty());
            let checked = BvhView::with_wide(view.nodes(), view.triangles(), view.wide_nodes()).unwrap();
            assert_eq!(
                Some(view.wide_nodes().to_vec()),
                collapse(view.nodes(), view.triangles(), Opening::Area)
            );
            assert_eq!(checked.wide_depth(), view.wide_depth());
            if max_leaf <= MAX_WIDE_LEAF_TRIANGLES {
                assert!(view.wide_depth() <= view.depth(), "{max_leaf}");
            }
            let (mut binary_nodes, mut wide_nodes) = (0, 0);
            for ray in rays(4000, 11) {
                let (hit, binary) = occluded_counted(&view, &ray);
                let (wide_hit, wide) = occluded_counted_wide(&view, &ray);
                assert_eq!(hit, wide_hit, "{ray:?}");
                assert_eq!(hit, occluded_binary(&view, &ray));
                if max_leaf <= MAX_WIDE_LEAF_TRIANGLES {
                    assert_eq!(binary.triangles, wide.triangles, "{ray:?}");
                } else {
                    // Chunks of a large leaf are boxed tightly: some are skipped.
                    assert!(wide.triangles <= binary.triangles, "{ray:?}");
                }
                binary_nodes += binary.nodes;
                wide_nodes += wide.nodes;
            }
            if max_leaf <= MAX_WIDE_LEAF_TRIANGLES {
                assert!(wide_nodes * 2 < binary_nodes, "{wide_nodes} {binary_nodes}");
            }
        }
    }
}
