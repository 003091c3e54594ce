//! The two-level estimate
//! ([`SrdhConfig::two_level_levels`](super::SrdhConfig::two_level_levels)): near the
//! root, where a child holds much of the scene and its triangle count says
//! little about what its rays will pay, a node's cheapest candidates by the
//! one-level estimate are priced again with each child at its own best
//! split, on the node's grid.

use super::config::TWO_LEVEL_CANDIDATES;
use super::price::{price_binned, route_rays, Choice, Context, Members, Split};
use crate::binning::{Bin, Binning, Bins, PairBins, Prim};
use crate::tree::Aabb;
use std::ops::RangeInclusive;

/// Of the node's [`TWO_LEVEL_CANDIDATES`] cheapest splits by the one-level
/// estimate, the one that is cheapest when each child is priced at its own
/// best split (its box tests for the visiting rays, plus that split's
/// price), with `prims` partitioned by it; `None` when there are fewer than
/// two to choose from. The one-level estimate prices a child by its triangle
/// count; at the top of the tree, where a child is large and its own split
/// decides what the rays pay, that misjudges (see
/// [`SrdhConfig::two_level_levels`](super::SrdhConfig::two_level_levels)).
///
/// A child's splits are priced on the node's grid ([`NodeGrid`]), not on a
/// grid of its own: at a large node, pricing sixteen children then costs no
/// pass over their triangles.
pub(super) fn two_level_choice(
    ctx: &Context<'_>,
    prims: &mut [Prim],
    start: u32,
    rays: &[u32],
    (bounds, centroids): (&Aabb, &Aabb),
) -> Option<Split> {
    let binnings = Binning::per_axis(centroids, ctx.config.sah.bins)?;
    let grid = NodeGrid::new(prims, binnings, ctx.config.sah.bins);
    let node_rows = grid.rows(None);
    let node = Members {
        prims,
        start: start as usize,
        side: None,
    };
    let candidates = price_binned(
        ctx,
        &node,
        rays,
        bounds,
        &borrowed(&node_rows),
        TWO_LEVEL_CANDIDATES,
    );
    if candidates.len() < 2 {
        return None;
    }
    let cb = f64::from(ctx.config.sah.traversal_cost);
    let cp = f64::from(ctx.config.sah.triangle_cost);
    let mut best: Option<(f64, &Choice)> = None;
    for candidate in &candidates {
        let split_binning = candidate.binning;
        let sides = [
            0..=candidate.last_left_bin,
            candidate.last_left_bin + 1..=split_binning.bins - 1,
        ];
        let child_rows = sides.clone().map(|side| grid.rows(Some((split_binning, side))));
        // A child's box: the union of its bins on the split axis.
        let child_box = |rows: &[Option<(Binning, Vec<Bin>)>; 3]| {
            rows[split_binning.axis]
                .as_ref()
                .map_or(Aabb::EMPTY, |(_, bins)| {
                    bins.iter().fold(Aabb::EMPTY, |b, bin| b.union(bin.bounds))
                })
        };
        let boxes = child_rows.each_ref().map(child_box);
        let (child_rays, box_tests) = route_rays(
            ctx,
            rays,
            |p| {
                node.centroid(p)
                    .map(|c| usize::from(split_binning.bin(c) > candidate.last_left_bin))
            },
            [&boxes[0], &boxes[1]],
            candidate.kernel_axis,
            candidate.kernel,
        );
        let mut cost = cb * (box_tests[0] + box_tests[1]) as f64;
        for (((side, rows), child_box), rays) in
            sides.into_iter().zip(&child_rows).zip(&boxes).zip(&child_rays)
        {
            let child = Members {
                side: Some((split_binning, side)),
                ..node
            };
            let count = rows[split_binning.axis]
                .as_ref()
                .map_or(0, |(_, bins)| bins.iter().map(|b| b.count).sum::<u32>());
            // A child that cannot be split on this grid is priced as the
            // one-level estimate would: every ray crossing it tests all its
            // triangles.
            cost += price_binned(ctx, &child, rays, child_box, &borrowed(rows), 1)
                .first()
                .map_or(cp * f64::from(count) * rays.len() as f64, |c| c.cost);
        }
        if best.is_none_or(|(c, _)| cost < c) {
            best = Some((cost, candidate));
        }
    }
    // `split` records the kept order's positions.
    best.map(|(_, choice)| choice.apply(prims))
}

/// A node's triangles binned on its grid, for the rows of the node and of
/// the children of any split on that grid: summed from [`PairBins`] where
/// the node has more triangles than a pair of axes has cells, else by
/// binning the child's triangles, whichever is cheaper (the rows are the
/// same: `binning::tests::pair_bins_give_each_child_the_bins_of_its_own_triangles`).
struct NodeGrid<'p> {
    prims: &'p [Prim],
    binnings: [Option<Binning>; 3],
    pairs: Option<PairBins>,
}

impl<'p> NodeGrid<'p> {
    fn new(prims: &'p [Prim], binnings: [Option<Binning>; 3], bins: usize) -> NodeGrid<'p> {
        let pairs = (prims.len() > bins * bins).then(|| PairBins::of(prims, &binnings));
        NodeGrid {
            prims,
            binnings,
            pairs,
        }
    }

    /// The bins of the triangles whose bin on `side`'s binning lies in its
    /// range (all the node's, with `None`).
    fn rows(&self, side: Option<(Binning, RangeInclusive<usize>)>) -> [Option<(Binning, Vec<Bin>)>; 3] {
        if let Some(pairs) = &self.pairs {
            let side = side.map(|(binning, range)| (binning.axis, range));
            return self.binnings.map(|b| b.map(|b| (b, pairs.row(&b, side.clone()))));
        }
        let bins = match &side {
            Some((binning, range)) => {
                let members: Vec<Prim> = self
                    .prims
                    .iter()
                    .filter(|p| range.contains(&binning.bin(p.centroid())))
                    .copied()
                    .collect();
                Bins::of(&members, &self.binnings)
            }
            None => Bins::of(self.prims, &self.binnings),
        };
        self.binnings.map(|b| b.map(|b| (b, bins.row(&b).to_vec())))
    }
}

/// Owned rows as [`price_binned`] reads them.
fn borrowed(rows: &[Option<(Binning, Vec<Bin>)>; 3]) -> [Option<(Binning, &[Bin])>; 3] {
    rows.each_ref()
        .map(|row| row.as_ref().map(|(b, bins)| (*b, bins.as_slice())))
}
