//! Pricing one node for the training rays that visit it: every binned
//! split under every kernel of the set by the SRDH cost model (one pass
//! over the rays per axis: each ray's contribution is a step function of
//! the split position, accumulated in difference arrays), a would-be leaf
//! by the triangle tests its rays make, and the routing of the rays to a
//! split's children. It reads the settings and the layers below the SRDH
//! build (binning, all hits, the tree), and no shaping step.

use super::config::{octant_set, CostModel, SrdhConfig};
use crate::allhits::AllHits;
use crate::binning::{self, partition, Bin, Binning, Bins, Prim};
use crate::tree::{doubled_area, leaf_order, Aabb};
use glam::Vec3A;
use srdh_core::{Axis, Kernel, PreparedRay, Triangle};
use std::ops::RangeInclusive;
use std::sync::atomic::{AtomicU32, Ordering};

/// Children of fewer triangles than this take their hit price from a table.
pub(super) const HIT_PRICES: usize = 4096;

/// What pricing and shaping read while one top is shaped: the settings,
/// the top's variant, the training rays, their hits, and where each
/// triangle now is.
pub(super) struct Context<'a> {
    pub(super) config: &'a SrdhConfig,
    /// This candidate's hit price exponent.
    pub(super) hit_exponent: f64,
    /// `n^hit_exponent` for `n` below [`HIT_PRICES`], where most children's
    /// counts fall: a table read instead of a `powf` (docs/decisions.md,
    /// *Hit prices from a table*).
    pub(super) hit_prices: Vec<f64>,
    /// Whether this candidate's direction-dependent kernels may read any axis.
    pub(super) any_axis: bool,
    /// The levels whose nodes this top chooses by the two-level estimate
    /// (0 for none).
    pub(super) two_level_levels: usize,
    pub(super) rays: &'a [PreparedRay],
    pub(super) hits: &'a AllHits,
    /// The input triangles (their areas order a leaf's triangles the rays do
    /// not tell apart).
    pub(super) triangles: &'a [Triangle],
    /// Input triangle → its current index in the primitive array. Each subtree
    /// writes only its own triangles' entries, which always stay inside the
    /// subtree's range, so readers elsewhere can tell "not mine" regardless of
    /// timing.
    pub(super) position: Vec<AtomicU32>,
}

impl Context<'_> {
    pub(super) fn position(&self, triangle: u32) -> usize {
        self.position[triangle as usize].load(Ordering::Relaxed) as usize
    }

    pub(super) fn record_positions(&self, prims: &[Prim], start: u32) {
        for (i, p) in prims.iter().enumerate() {
            self.position[p.index as usize].store(start + i as u32, Ordering::Relaxed);
        }
    }
}

/// Whether `ray`'s segment crosses `b` (an empty box it never does).
pub(super) fn crosses(ray: &PreparedRay, b: &Aabb) -> bool {
    b.min.cmple(b.max).all() && ray.hits_box(&b.min.to_array(), &b.max.to_array())
}

/// The cheapest candidate found at a node.
#[derive(Clone, Copy, Debug)]
pub(super) struct Choice {
    pub(super) binning: Binning,
    pub(super) last_left_bin: usize,
    pub(super) kernel: Kernel,
    /// The axis whose direction sign the kernel reads.
    pub(super) kernel_axis: Axis,
    pub(super) cost: f64,
}

/// At one split position `i` (left = bins `..=i`), summed over rays:
/// `a` left visits, `b` left visits that cross the left box, `c` right visits,
/// `d` right visits that cross the right box.
#[derive(Clone, Copy, Default)]
struct Tally {
    a: f64,
    b: f64,
    c: f64,
    d: f64,
    /// Of `b`, the rays that hit a triangle of the left child.
    e: f64,
    /// Of `d`, the rays that hit a triangle of the right child.
    f: f64,
}

impl Tally {
    fn plus(self, o: Tally) -> Tally {
        Tally {
            a: self.a + o.a,
            b: self.b + o.b,
            c: self.c + o.c,
            d: self.d + o.d,
            e: self.e + o.e,
            f: self.f + o.f,
        }
    }
}

/// A [`Tally`] per split position, stored as a difference array until
/// [`Steps::integrate`] (one allocation per kernel and ray direction: a
/// node prices up to 256 bins on three axes, and most nodes have few rays).
#[derive(Clone, Default)]
struct Steps {
    rows: Vec<Tally>,
}

impl Steps {
    /// Zero, for `splits` split positions.
    fn reset(&mut self, splits: usize) {
        self.rows.clear();
        self.rows.resize(splits + 1, Tally::default());
    }

    /// Add 1 to `field` on `lo..hi` (clamped to the split range).
    fn add(&mut self, field: fn(&mut Tally) -> &mut f64, lo: usize, hi: usize) {
        let hi = hi.min(self.rows.len() - 1);
        if lo < hi {
            *field(&mut self.rows[lo]) += 1.0;
            *field(&mut self.rows[hi]) -= 1.0;
        }
    }

    fn integrate(&mut self) {
        let mut acc = Tally::default();
        for row in &mut self.rows {
            acc = acc.plus(*row);
            *row = acc;
        }
    }
}

/// Where one ray's step functions change, on one axis.
/// Positions index the node's priced splits, in order.
struct RaySplitFacts {
    /// First split whose left box the ray crosses (`splits` if none).
    first_left_cross: usize,
    /// One past the last split whose right box the ray crosses (0 if none).
    right_cross_end: usize,
    /// First split whose left side holds a triangle the ray hits
    /// (`usize::MAX` if none).
    first_left_hit: usize,
    /// The splits below this one hold a hit on their right side (0 if none).
    right_hit_end: usize,
}

/// The `keep` cheapest candidates, cheapest first (the first found of
/// equals first; a NaN cost, which no valid configuration makes, counts as
/// infinite).
struct Cheapest {
    keep: usize,
    choices: Vec<Choice>,
}

impl Cheapest {
    fn offer(&mut self, choice: Choice) {
        let key = |cost: f64| if cost.is_nan() { f64::INFINITY } else { cost };
        // Most candidates lose to a full shortlist's last: reject them at once.
        if self.choices.len() == self.keep
            && self
                .choices
                .last()
                .is_some_and(|last| key(last.cost) <= key(choice.cost))
        {
            return;
        }
        let at = self.choices.partition_point(|c| key(c.cost) <= key(choice.cost));
        if at < self.keep {
            self.choices.insert(at, choice);
            self.choices.truncate(self.keep);
        }
    }
}

/// The `keep` cheapest (split, kernel) candidates of the node, cheapest
/// first; empty when its centroids cannot be binned.
pub(super) fn price_splits(
    ctx: &Context<'_>,
    prims: &[Prim],
    start: usize,
    rays: &[u32],
    (bounds, centroids): (&Aabb, &Aabb),
    keep: usize,
) -> Vec<Choice> {
    let Some(binnings) = Binning::per_axis(centroids, ctx.config.sah.bins) else {
        return Vec::new();
    };
    let bins = Bins::of(prims, &binnings);
    let rows = binnings.map(|b| b.map(|b| (b, bins.row(&b))));
    let members = Members {
        prims,
        start,
        side: None,
    };
    price_binned(ctx, &members, rays, bounds, &rows, keep)
}

/// The triangles a pricing covers: those at positions `start..` of
/// `prims`, or of them the ones whose bin on `side`'s binning falls in its
/// range (a child of a split not made yet,
/// [`two_level_choice`](super::two_level::two_level_choice)).
pub(super) struct Members<'p> {
    pub(super) prims: &'p [Prim],
    pub(super) start: usize,
    pub(super) side: Option<(Binning, RangeInclusive<usize>)>,
}

impl Members<'_> {
    /// The centroid of the triangle at position `p`, if it is a member.
    pub(super) fn centroid(&self, p: usize) -> Option<Vec3A> {
        let c = self.prims.get(p.checked_sub(self.start)?)?.centroid();
        match &self.side {
            Some((binning, range)) if !range.contains(&binning.bin(c)) => None,
            _ => Some(c),
        }
    }
}

/// [`price_splits`] over `members`, binned in `rows` (their bins on each
/// binnable axis), within `bounds`.
pub(super) fn price_binned(
    ctx: &Context<'_>,
    members: &Members<'_>,
    rays: &[u32],
    bounds: &Aabb,
    rows: &[Option<(Binning, &[Bin])>; 3],
    keep: usize,
) -> Vec<Choice> {
    let config = ctx.config;
    let (cb, cp) = (
        f64::from(config.sah.traversal_cost),
        f64::from(config.sah.triangle_cost),
    );
    let parent_area = f64::from(bounds.half_area()).max(f64::MIN_POSITIVE);
    let mut best = Cheapest {
        keep,
        choices: Vec::with_capacity(keep + 1),
    };
    // Per split position, refilled for each axis rather than allocated anew.
    let mut split_row = SplitRow::default();
    let mut hit_price: Vec<(f64, f64)> = Vec::new();
    let mut prior: Vec<f64> = Vec::new();
    let headings = Headings::of(ctx, rays);
    let Headings {
        both_ways,
        by_octant,
        group_octant,
        groups,
        ..
    } = headings;
    // [left-first, right-first] × group.
    let mut steps: [[Steps; 8]; 2] = Default::default();
    let Some(total) = rows
        .iter()
        .flatten()
        .next()
        .map(|(_, row)| row.iter().map(|b| b.count).sum::<u32>())
    else {
        return Vec::new();
    };
    for &(binning, row) in rows.iter().flatten() {
        split_row.fill(row, keep);
        let any_hit = tally_rays(ctx, members, rays, &binning, &split_row, &headings, &mut steps);
        let SplitRow {
            cut,
            left_box,
            left_count,
            right_box,
        } = &split_row;
        let splits = cut.len();
        let split_axis = Axis::from_index(binning.axis).unwrap_or(Axis::X);
        // What a ray that hits inside each candidate child pays for it (only
        // read where one does; from the table, see `Context::hit_prices`).
        let price = |n: u32| {
            if ctx.hit_exponent == 1.0 {
                f64::from(n)
            } else {
                ctx.hit_prices
                    .get(n as usize)
                    .copied()
                    .unwrap_or_else(|| f64::from(n).powf(ctx.hit_exponent))
            }
        };
        hit_price.clear();
        hit_price.extend((0..splits).map(|i| {
            if any_hit {
                (price(left_count[i]), price(total - left_count[i]))
            } else {
                (0.0, 0.0)
            }
        }));
        // The SAH prior of each split, the same for every kernel.
        prior.clear();
        prior.extend((0..splits).map(|i| {
            let (nl, nr) = (f64::from(left_count[i]), f64::from(total - left_count[i]));
            let sah_cost = 2.0 * cb
                + cp * (nl * f64::from(left_box[i].half_area()) + nr * f64::from(right_box[i].half_area()))
                    / parent_area;
            config.sah_weight * sah_cost
        }));
        for &kernel in config.kernels.kernels() {
            let direction = matches!(kernel, Kernel::FrontToBack | Kernel::BackToFront);
            // The axes the kernel is priced on: the split's, first (it wins
            // ties), and with `by_octant` the others for direction kernels.
            // Where every ray heads one way on an axis, a direction kernel on
            // it orders the node as left- or right-first, offered before it,
            // does: it prices exactly the same and cannot displace them from
            // a shortlist of one.
            let mut axes = [split_axis; 3];
            let mut n_axes = 0;
            let others = [Axis::X, Axis::Y, Axis::Z]
                .into_iter()
                .filter(|&a| a != split_axis);
            for axis in std::iter::once(split_axis).chain(others) {
                let wanted = axis == split_axis || (direction && by_octant);
                let differs = !direction || both_ways[axis.index()] || (keep > 1 && axis == split_axis);
                if wanted && differs {
                    axes[n_axes] = axis;
                    n_axes += 1;
                }
            }
            if n_axes == 0 {
                continue;
            }
            // Per axis, the tally each group takes: [left-first, right-first].
            let picks = axes.map(|axis| {
                let mut kinds = [0usize; 8];
                for (g, kind) in kinds[..groups].iter_mut().enumerate() {
                    let negative = if by_octant {
                        (group_octant[g] >> axis.index()) & 1 != 0
                    } else {
                        g == 1
                    };
                    *kind = usize::from(kernel.right_first(negative));
                }
                kinds
            });
            for i in 0..splits {
                let (nl, nr) = (f64::from(left_count[i]), f64::from(total - left_count[i]));
                if nl == 0.0 || nr == 0.0 {
                    continue;
                }
                let rays_cost = |kinds: &[usize; 8]| {
                    let s = if by_octant {
                        kinds[..groups]
                            .iter()
                            .enumerate()
                            .fold(Tally::default(), |s, (g, &kind)| s.plus(steps[kind][g].rows[i]))
                    } else {
                        steps[kinds[0]][0].rows[i].plus(steps[kinds[1]][1].rows[i])
                    };
                    match config.cost_model {
                        CostModel::Gated => {
                            // The hitting rays are a subset of the crossing ones.
                            debug_assert!(s.e <= s.b && s.f <= s.d, "split {i}");
                            let (hl, hr) = hit_price[i];
                            cb * (s.a + s.c)
                                + cp * (nl * (s.b - s.e) + hl * s.e + nr * (s.d - s.f) + hr * s.f)
                        }
                        CostModel::Literal => cp * (nl * s.a + nr * s.c),
                    }
                };
                // The kernel on its cheapest axis (the first of equals).
                let (mut kernel_axis, mut cost) = (axes[0], rays_cost(&picks[0]));
                for (&axis, kinds) in axes[1..n_axes].iter().zip(&picks[1..]) {
                    let c = rays_cost(kinds);
                    if c < cost {
                        (kernel_axis, cost) = (axis, c);
                    }
                }
                best.offer(Choice {
                    binning,
                    last_left_bin: cut[i],
                    kernel,
                    kernel_axis,
                    cost: cost + prior[i],
                });
            }
        }
    }
    best.choices
}

/// How a node's rays are grouped by heading for [`price_binned`]'s tallies.
#[derive(Clone, Copy)]
struct Headings {
    /// Per axis, whether some rays head each way on it: where all head one
    /// way, a direction kernel on it orders the node as left- or right-first.
    both_ways: [bool; 3],
    /// Rays are tallied per group of headings: by their sign on the split
    /// axis (groups 0 and 1, positive and negative), or, where direction
    /// kernels may read any axis and the rays head into several octants, by
    /// octant (each group then one octant, `group_octant`).
    by_octant: bool,
    group_octant: [u32; 8],
    groups: usize,
    /// Where each octant's rays are tallied (only read where `by_octant`).
    group_of_octant: [usize; 8],
}

impl Headings {
    /// The groups of the node's `rays`.
    fn of(ctx: &Context<'_>, rays: &[u32]) -> Headings {
        let octants = octant_set(rays.iter().map(|&r| &ctx.rays[r as usize]));
        let both_ways = [0, 1, 2].map(|axis| {
            let negative = (0..8)
                .filter(|o| octants & (1 << o) != 0 && (o >> axis) & 1 != 0)
                .count();
            negative > 0 && negative < octants.count_ones() as usize
        });
        let by_octant = ctx.any_axis && octants.count_ones() > 1;
        let mut group_octant = [0u32; 8];
        let groups = if by_octant {
            let mut n = 0;
            for o in (0..8).filter(|o| octants & (1 << o) != 0) {
                group_octant[n] = o;
                n += 1;
            }
            n
        } else {
            2
        };
        let mut group_of_octant = [0usize; 8];
        for (g, &o) in group_octant[..groups].iter().enumerate() {
            group_of_octant[o as usize] = g;
        }
        Headings {
            both_ways,
            by_octant,
            group_octant,
            groups,
            group_of_octant,
        }
    }

    /// The group `ray` is tallied in, for splits on `axis`.
    fn group(&self, ray: &PreparedRay, axis: usize) -> usize {
        if self.by_octant {
            self.group_of_octant[(ray.negative_bits() & 7) as usize]
        } else {
            ((ray.negative_bits() >> axis) & 1) as usize
        }
    }
}

/// The splits [`price_binned`] prices on one axis, with each split's left
/// box and count and right box.
#[derive(Default)]
struct SplitRow {
    cut: Vec<usize>,
    left_box: Vec<Aabb>,
    left_count: Vec<u32>,
    right_box: Vec<Aabb>,
}

impl SplitRow {
    /// Refill for the bins `row` and a shortlist of `keep`.
    fn fill(&mut self, row: &[Bin], keep: usize) {
        // The splits priced, by the last bin of their left side. With a
        // shortlist of one, only those after a non-empty bin but the last: a
        // split after an empty bin is the one before it, every count the
        // same, and cannot displace it; outside these a side is empty. (Most
        // bins of a small node are empty.) A longer shortlist, the
        // look-ahead's, prices every position, equal ones included.
        self.cut.clear();
        if keep == 1 {
            let last = row.iter().rposition(|b| b.count > 0).unwrap_or(0);
            self.cut.extend((0..last).filter(|&b| row[b].count > 0));
        } else {
            self.cut.extend(0..row.len() - 1);
        }
        let splits = self.cut.len();
        // Left boxes grow and right boxes shrink with the split position.
        self.left_box.clear();
        self.left_count.clear();
        let mut acc = binning::EMPTY_BIN;
        let mut next = 0;
        for &last_left in &self.cut {
            while next <= last_left {
                acc.bounds = acc.bounds.union(row[next].bounds);
                acc.count += row[next].count;
                next += 1;
            }
            self.left_box.push(acc.bounds);
            self.left_count.push(acc.count);
        }
        self.right_box.clear();
        self.right_box.resize(splits, Aabb::EMPTY);
        let mut acc = binning::EMPTY_BIN;
        let mut next = row.len();
        for i in (0..splits).rev() {
            while next > self.cut[i] + 1 {
                next -= 1;
                acc.bounds = acc.bounds.union(row[next].bounds);
            }
            self.right_box[i] = acc.bounds;
        }
    }

    /// Split position of the first split whose left side holds `bin`.
    fn position_of(&self, bin: usize) -> usize {
        self.cut.partition_point(|&b| b < bin)
    }
}

/// Tally `rays` for the splits of `row` on `binning`'s axis into `steps`
/// ([left-first, right-first] × heading group), integrated; whether any of
/// them hits a triangle of `members`.
fn tally_rays(
    ctx: &Context<'_>,
    members: &Members<'_>,
    rays: &[u32],
    binning: &Binning,
    row: &SplitRow,
    headings: &Headings,
    steps: &mut [[Steps; 8]; 2],
) -> bool {
    let splits = row.cut.len();
    for s in steps.iter_mut().flat_map(|kind| &mut kind[..headings.groups]) {
        s.reset(splits);
    }
    let mut any_hit = false;
    for &r in rays {
        let ray = &ctx.rays[r as usize];
        let mut hit_bins: Option<(usize, usize)> = None;
        for &t in ctx.hits.hits(r as usize) {
            if let Some(centroid) = members.centroid(ctx.position(t)) {
                let bin = binning.bin(centroid);
                let (low, high) = hit_bins.get_or_insert((bin, bin));
                *low = (*low).min(bin);
                *high = (*high).max(bin);
                any_hit = true;
            }
        }
        let facts = RaySplitFacts {
            first_left_cross: row.left_box.partition_point(|b| !crosses(ray, b)),
            right_cross_end: row.right_box.partition_point(|b| crosses(ray, b)),
            first_left_hit: hit_bins.map_or(usize::MAX, |(low, _)| row.position_of(low)),
            right_hit_end: hit_bins.map_or(0, |(_, high)| row.position_of(high)),
        };
        let group = headings.group(ray, binning.axis);
        let [lf, rf] = &mut *steps;
        let (lf, rf) = (&mut lf[group], &mut rf[group]);
        let f = &facts;
        // Left first: the left child is always visited; the right one
        // unless the left held a hit (i >= first_left_hit).
        lf.add(|t| &mut t.a, 0, splits);
        lf.add(|t| &mut t.b, f.first_left_cross, splits);
        lf.add(|t| &mut t.c, 0, f.first_left_hit);
        lf.add(|t| &mut t.d, 0, f.first_left_hit.min(f.right_cross_end));
        // The right child holds a hit below `right_hit_end`, the left
        // one from `first_left_hit` on.
        lf.add(|t| &mut t.e, f.first_left_cross.max(f.first_left_hit), splits);
        lf.add(
            |t| &mut t.f,
            0,
            f.first_left_hit.min(f.right_cross_end).min(f.right_hit_end),
        );
        // Right first: the mirror image; the left child is visited once
        // the right one holds no hit.
        let left_visited_from = f.right_hit_end;
        rf.add(|t| &mut t.c, 0, splits);
        rf.add(|t| &mut t.d, 0, f.right_cross_end);
        rf.add(|t| &mut t.a, left_visited_from, splits);
        rf.add(|t| &mut t.b, left_visited_from.max(f.first_left_cross), splits);
        rf.add(|t| &mut t.f, 0, f.right_cross_end.min(f.right_hit_end));
        rf.add(
            |t| &mut t.e,
            left_visited_from.max(f.first_left_cross).max(f.first_left_hit),
            splits,
        );
    }
    for s in steps.iter_mut().flat_map(|kind| &mut kind[..headings.groups]) {
        s.integrate();
    }
    any_hit
}

/// Sort a would-be leaf's triangles most-hit first (by the node's rays; among
/// equals the larger first, as
/// [`Bvh::order_leaves_by_hits`](crate::tree::Bvh::order_leaves_by_hits) does) and
/// price it: the triangle tests its rays would make, times `c_p` (without
/// the SAH prior; see [`leaf_prior`]).
pub(super) fn price_leaf(ctx: &Context<'_>, prims: &mut [Prim], start: usize, rays: &[u32]) -> f64 {
    let end = start + prims.len();
    let mut frequency = vec![0u32; prims.len()];
    for &r in rays {
        for &t in ctx.hits.hits(r as usize) {
            let p = ctx.position(t);
            if (start..end).contains(&p) {
                frequency[p - start] += 1;
            }
        }
    }
    let mut keyed: Vec<((u32, f32), Prim)> = frequency
        .into_iter()
        .zip(prims.iter())
        .map(|(f, p)| ((f, doubled_area(&ctx.triangles[p.index as usize])), *p))
        .collect();
    keyed.sort_by(|(ka, a), (kb, b)| leaf_order(*ka, *kb).then(a.index.cmp(&b.index)));
    for (slot, (_, p)) in prims.iter_mut().zip(keyed) {
        *slot = p;
    }
    ctx.record_positions(prims, start as u32);
    let cp = f64::from(ctx.config.sah.triangle_cost);
    let n = prims.len();
    let tests: usize = rays
        .iter()
        .map(|&r| {
            ctx.hits
                .hits(r as usize)
                .iter()
                .map(|&t| ctx.position(t))
                .filter(|p| (start..end).contains(p))
                .map(|p| p - start + 1)
                .min()
                .unwrap_or(n)
        })
        .sum();
    cp * tests as f64
}

/// The SAH prior's share of a leaf's price, on the scale of a split's
/// [`Choice::cost`].
pub(super) fn leaf_prior(ctx: &Context<'_>, n: usize) -> f64 {
    ctx.config.sah_weight * f64::from(ctx.config.sah.triangle_cost) * n as f64
}

/// Split `rays` (visiting and crossing the parent) into the rays that visit
/// and cross each child under `kernel`; also how many visit each child
/// (test its box), crossing it or not. `side_of`: the child (0 left, 1
/// right) of the triangle at a position, `None` outside the parent.
pub(super) fn route_rays(
    ctx: &Context<'_>,
    rays: &[u32],
    side_of: impl Fn(usize) -> Option<usize>,
    boxes: [&Aabb; 2],
    axis: Axis,
    kernel: Kernel,
) -> ([Vec<u32>; 2], [usize; 2]) {
    let mut out = [Vec::new(), Vec::new()];
    let mut box_tests = [0, 0];
    for &r in rays {
        let ray = &ctx.rays[r as usize];
        let (mut hit_left, mut hit_right) = (false, false);
        for &t in ctx.hits.hits(r as usize) {
            match side_of(ctx.position(t)) {
                Some(0) => hit_left = true,
                Some(_) => hit_right = true,
                None => {}
            }
        }
        let right_first = kernel.right_first((ray.negative_bits() >> axis.index()) & 1 != 0);
        // A child is skipped when the other one goes first and holds a hit.
        let skip_left = right_first && hit_right;
        let skip_right = !right_first && hit_left;
        let visits = [!skip_left, !skip_right];
        for side in 0..2 {
            if visits[side] {
                box_tests[side] += 1;
                if crosses(ray, boxes[side]) {
                    out[side].push(r);
                }
            }
        }
    }
    (out, box_tests)
}

/// A partition of a node's primitives and the kernel that orders it.
#[derive(Clone, Copy)]
pub(super) struct Split {
    /// Primitives `..mid` go left.
    pub(super) mid: usize,
    /// The kernel axis: the split's, or with
    /// [`KernelAxes::Any`](super::KernelAxes::Any) the one the
    /// direction kernel was priced on.
    pub(super) axis: Axis,
    pub(super) kernel: Kernel,
}

impl Choice {
    /// Partition `prims` by this choice.
    pub(super) fn apply(&self, prims: &mut [Prim]) -> Split {
        let b = self.binning;
        Split {
            mid: partition(prims, |p| b.bin(p.centroid()) <= self.last_left_bin),
            axis: self.kernel_axis,
            kernel: self.kernel,
        }
    }
}
