//! The greedy, top-down shaping of one tree top: at each node the rays that
//! visit it choose between a leaf and the cheapest priced split (built out
//! and counted exactly where it looks ahead, by the two-level estimate near
//! the root), the rays are routed to the children, and a subtree no ray
//! visits is left as a placeholder for an SAH build.

use super::config::LeafRule;
use super::price::{leaf_prior, price_leaf, price_splits, route_rays, Choice, Context, Split};
use super::two_level::two_level_choice;
use crate::binning::{self, bounds_of, levels_needed, median_split, Prim, PARALLEL_THRESHOLD};
use crate::tree::{Aabb, BuildNode};
use srdh_core::Kernel;

/// A subtree no training ray visits: triangles `start .. start + count` at
/// `level`, to be built by the SAH with the parent's kernel.
pub(super) struct Unreached {
    pub(super) start: u32,
    pub(super) count: u32,
    pub(super) level: usize,
    pub(super) kernel: Kernel,
}

/// A subtree of a top, with the cost of the rays that entered it (past its
/// box test).
pub(super) struct Shaped {
    pub(super) node: BuildNode,
    pub(super) cost_inside: f64,
    pub(super) unreached: Vec<Unreached>,
}

fn leaf(prims: &[Prim], start: u32, bounds: Aabb) -> BuildNode {
    BuildNode::Leaf {
        bounds,
        start,
        count: prims.len() as u32,
    }
}

/// Shape the subtree over `prims` (positions `start..`, their bounds and
/// centroid bounds `(bounds, centroids)`) for `rays`, the training rays that
/// visit it and cross its box. `look_ahead`: whether this subtree's nodes
/// may look ahead (not below a node that did).
pub(super) fn build_node(
    ctx: &Context<'_>,
    prims: &mut [Prim],
    (start, (bounds, centroids)): (u32, (Aabb, Aabb)),
    level: usize,
    rays: Vec<u32>,
    inherited: Kernel,
    look_ahead: bool,
) -> Shaped {
    let config = &ctx.config.sah;
    let n = prims.len();
    let leaf_of = |cost_inside: f64, prims: &[Prim]| Shaped {
        node: leaf(prims, start, bounds),
        cost_inside,
        unreached: Vec::new(),
    };
    if rays.is_empty() {
        // No representative ray reaches this subtree: the SAH is all we know,
        // and it is built only if this top wins.
        return Shaped {
            node: leaf(prims, start, bounds),
            cost_inside: 0.0,
            unreached: vec![Unreached {
                start,
                count: n as u32,
                level,
                kernel: inherited,
            }],
        };
    }
    let fits = n <= config.max_leaf_size as usize;
    if n == 1 || level >= config.max_depth {
        let tests = price_leaf(ctx, prims, start as usize, &rays);
        return leaf_of(tests, prims);
    }
    // The same depth guarantee as the SAH build: with no slack left, halve.
    let balanced = levels_needed(n, config.max_leaf_size) >= config.max_depth - level;
    let looks_here = look_ahead && ctx.config.look_ahead.applies(n, rays.len(), ctx.rays.len());
    // Where the look-ahead counts exactly, no estimate is needed.
    if !balanced && !fits && !looks_here && level <= ctx.two_level_levels {
        if let Some(chosen) = two_level_choice(ctx, prims, start, &rays, (&bounds, &centroids)) {
            return split(ctx, prims, (start, bounds), level, &rays, chosen, look_ahead);
        }
    }
    let candidates = if balanced {
        Vec::new()
    } else {
        let keep = if looks_here {
            ctx.config.look_ahead.candidates
        } else {
            1
        };
        price_splits(ctx, prims, start as usize, &rays, (&bounds, &centroids), keep)
    };
    let chosen = match candidates.first().copied() {
        Some(choice) => {
            if fits {
                let tests = price_leaf(ctx, prims, start as usize, &rays);
                let by_rays = tests + leaf_prior(ctx, n) <= choice.cost;
                let by_sah = || {
                    binning::best_split(prims, &bounds, &centroids, &config.split_search())
                        .is_none_or(|split| config.triangle_cost * n as f32 <= split.cost)
                };
                let leaf_is_cheaper = match ctx.config.leaf_rule {
                    LeafRule::Rays => by_rays,
                    LeafRule::Sah => by_sah(),
                };
                if leaf_is_cheaper {
                    return leaf_of(tests, prims);
                }
            }
            if let [first, others @ ..] = &candidates[..] {
                if !others.is_empty() {
                    return cheapest_built(ctx, prims, (start, bounds), level, &rays, (first, others));
                }
            }
            choice.apply(prims)
        }
        None if fits => {
            let tests = price_leaf(ctx, prims, start as usize, &rays);
            return leaf_of(tests, prims);
        }
        None => {
            let (mid, axis) = median_split(prims, &centroids);
            Split {
                mid,
                axis,
                kernel: inherited,
            }
        }
    };
    split(ctx, prims, (start, bounds), level, &rays, chosen, look_ahead)
}

/// Of `candidates`, the subtree that, built greedily on a copy of `prims`,
/// costs the node's training rays least, counted exactly (the first of
/// equals); `prims` take its order. The one-level estimate misjudges where
/// the children's own splits decide the cost (docs/decisions.md,
/// *Look-ahead*).
fn cheapest_built(
    ctx: &Context<'_>,
    prims: &mut [Prim],
    (start, bounds): (u32, Aabb),
    level: usize,
    rays: &[u32],
    (first, others): (&Choice, &[Choice]),
) -> Shaped {
    let build = |candidate: &Choice| {
        let mut scratch = prims.to_vec();
        let split_of = candidate.apply(&mut scratch);
        let shaped = split(ctx, &mut scratch, (start, bounds), level, rays, split_of, false);
        (shaped, scratch)
    };
    let mut best = build(first);
    for candidate in others {
        let next = build(candidate);
        if next.0.cost_inside < best.0.cost_inside {
            best = next;
        }
    }
    let (shaped, order) = best;
    prims.copy_from_slice(&order);
    // Each candidate moved this range's triangles; point at the kept order.
    ctx.record_positions(prims, start);
    shaped
}

/// Make the node over `prims` (positions `start..`, box `bounds`, already
/// partitioned as `split` says) inner: route its rays and shape both
/// children.
fn split(
    ctx: &Context<'_>,
    prims: &mut [Prim],
    (start, bounds): (u32, Aabb),
    level: usize,
    rays: &[u32],
    Split { mid, axis, kernel }: Split,
    look_ahead: bool,
) -> Shaped {
    let config = &ctx.config.sah;
    let n = prims.len();
    ctx.record_positions(prims, start);
    let (left, right) = prims.split_at_mut(mid);
    // Each child's bounds and centroid bounds: its box for routing the rays,
    // and what its own build starts from.
    let left_geometry = bounds_of(left);
    let right_geometry = bounds_of(right);
    let (left_bounds, right_bounds) = (left_geometry.0, right_geometry.0);
    let s = start as usize;
    let ([left_rays, right_rays], box_tests) = route_rays(
        ctx,
        rays,
        |p| (s..s + n).contains(&p).then(|| usize::from(p >= s + mid)),
        [&left_bounds, &right_bounds],
        axis,
        kernel,
    );
    let right_start = start + mid as u32;
    let level = level + 1;
    let build_left = || {
        build_node(
            ctx,
            left,
            (start, left_geometry),
            level,
            left_rays,
            kernel,
            look_ahead,
        )
    };
    let build_right = || {
        build_node(
            ctx,
            right,
            (right_start, right_geometry),
            level,
            right_rays,
            kernel,
            look_ahead,
        )
    };
    let (l, r) = if n > PARALLEL_THRESHOLD {
        rayon::join(build_left, build_right)
    } else {
        (build_left(), build_right())
    };
    let cb = f64::from(config.traversal_cost);
    let cost_inside = cb * (box_tests[0] + box_tests[1]) as f64 + l.cost_inside + r.cost_inside;
    let mut unreached = l.unreached;
    unreached.extend(r.unreached);
    Shaped {
        node: BuildNode::Inner {
            bounds,
            axis,
            kernel,
            children: Box::new([l.node, r.node]),
        },
        cost_inside,
        unreached,
    }
}
