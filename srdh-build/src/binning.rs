//! The binned-SAH primitives the SAH and SRDH builds share (Wald, "On fast
//! construction of SAH-based bounding volume hierarchies", 2007): triangle
//! references, centroid bins on each axis, the sweep that gives a node's
//! best SAH split, and the partitions (binned and median) that make its
//! children. Both builds partition nodes alike, so both take these steps
//! from here, and neither reaches into the other.

use crate::tree::Aabb;
use glam::Vec3A;
use rayon::prelude::*;
use srdh_core::{Axis, Triangle};
use std::ops::RangeInclusive;

/// Most bins per axis a build may use.
pub const MAX_BINS: usize = 256;
/// Nodes with more triangles than this bin and recurse in parallel.
pub(crate) const PARALLEL_THRESHOLD: usize = 1 << 14;

/// A triangle's bounds and input position, which the build permutes.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Prim {
    pub(crate) bounds: Aabb,
    pub(crate) index: u32,
    /// The triangle's position in an earlier SAH tree over the same
    /// triangles whose subtrees this build may copy
    /// ([`EarlierTree`](crate::earlier::EarlierTree)); 0
    /// where there is none.
    pub(crate) earlier_position: u32,
}

impl Prim {
    #[inline]
    pub(crate) fn centroid(&self) -> Vec3A {
        self.bounds.center()
    }
}

/// The primitive references of `triangles`, in input order (the builds
/// check the input first).
pub(crate) fn prims_of(triangles: &[Triangle]) -> Vec<Prim> {
    triangles
        .iter()
        .enumerate()
        .map(|(i, t)| Prim {
            bounds: Aabb::of_triangle(t),
            index: i as u32,
            earlier_position: 0,
        })
        .collect()
}

/// Splits below a node of `n` triangles needed to reach leaves of at most
/// `max_leaf` if every split halved the count: `⌈log₂ ⌈n / max_leaf⌉⌉`.
pub(crate) fn levels_needed(n: usize, max_leaf: u32) -> usize {
    let leaves = n.div_ceil(max_leaf as usize);
    if leaves <= 1 {
        0
    } else {
        (leaves - 1).ilog2() as usize + 1
    }
}

/// Bounds of the primitives and of their centroids, in one pass.
pub(crate) fn bounds_of(prims: &[Prim]) -> (Aabb, Aabb) {
    let fold = |(b, c): (Aabb, Aabb), p: &Prim| (b.union(p.bounds), c.grow(p.centroid()));
    let merge = |(b1, c1): (Aabb, Aabb), (b2, c2): (Aabb, Aabb)| (b1.union(b2), c1.union(c2));
    let empty = (Aabb::EMPTY, Aabb::EMPTY);
    if prims.len() > PARALLEL_THRESHOLD {
        prims
            .par_chunks(PARALLEL_THRESHOLD / 4)
            .map(|chunk| chunk.iter().fold(empty, fold))
            .reduce(|| empty, merge)
    } else {
        prims.iter().fold(empty, fold)
    }
}

/// Maps a centroid coordinate to its bin on one axis.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Binning {
    pub(crate) axis: usize,
    origin: f32,
    scale: f32,
    pub(crate) bins: usize,
}

impl Binning {
    /// Binning of `centroids` on `axis`, or `None` when all centroids share
    /// that coordinate.
    pub(crate) fn new(centroids: &Aabb, axis: usize, bins: usize) -> Option<Binning> {
        let extent = centroids.max[axis] - centroids.min[axis];
        // The scale maps the extent to just under `bins`, so the largest
        // centroid lands in the last bin rather than one past it.
        (extent > 0.0).then(|| Binning {
            axis,
            origin: centroids.min[axis],
            scale: bins as f32 * (1.0 - f32::EPSILON) / extent,
            bins,
        })
    }

    /// A binning of `centroids` on each axis, `None` for an axis where they
    /// all share a coordinate; `None` when none can be binned.
    pub(crate) fn per_axis(centroids: &Aabb, bins: usize) -> Option<[Option<Binning>; 3]> {
        let binnings = [0, 1, 2].map(|axis| Binning::new(centroids, axis, bins));
        binnings.iter().any(Option::is_some).then_some(binnings)
    }

    /// The bin of `centroid`, clamped to `[0, bins − 1]` before the
    /// conversion, which then needs no saturation: the bin of converting
    /// first and bounding after (equal for an integral bound; a NaN product,
    /// of a centroid at the origin times an infinite scale, is bin 0 either
    /// way: `max` returns 0 and `as` maps NaN to 0).
    #[inline]
    pub(crate) fn bin(&self, centroid: Vec3A) -> usize {
        let clamped = ((centroid[self.axis] - self.origin) * self.scale)
            .max(0.0)
            .min((self.bins - 1) as f32);
        // SAFETY: `max` maps NaN to 0, so `clamped` is a finite number in
        // `[0, bins − 1]` (bins ≤ MAX_BINS), which truncates into a `u32`.
        unsafe { clamped.to_int_unchecked::<u32>() as usize }
    }
}

/// [`Binning::bin`] on the three axes at once: one vector subtraction,
/// product, clamp and conversion per triangle, the same bins (`_mm_max_ps`
/// returns its second operand, 0, for a NaN, as `f32::max` does).
struct BinLanes {
    origin: Vec3A,
    scale: Vec3A,
    last: Vec3A,
}

impl BinLanes {
    /// Lanes of `binnings`; an axis without one maps everything to bin 0.
    fn new(binnings: &[Option<Binning>; 3]) -> BinLanes {
        let lane = |f: fn(&Binning) -> f32| {
            Vec3A::from_array(binnings.each_ref().map(|b| b.as_ref().map_or(0.0, f)))
        };
        BinLanes {
            origin: lane(|b| b.origin),
            scale: lane(|b| b.scale),
            last: lane(|b| (b.bins - 1) as f32),
        }
    }

    #[inline]
    fn bins(&self, centroid: Vec3A) -> [u32; 3] {
        let clamped = ((centroid - self.origin) * self.scale)
            .max(Vec3A::ZERO)
            .min(self.last);
        truncate(clamped)
    }
}

/// The lanes of `v`, each in `[0, 2³¹)`, truncated: one SSE2 conversion
/// (baseline on x86-64) instead of three saturating ones.
#[cfg(all(target_arch = "x86_64", target_feature = "sse2"))]
#[inline]
fn truncate(v: Vec3A) -> [u32; 3] {
    use std::arch::x86_64::{__m128, _mm_cvttps_epi32};
    // SAFETY: SSE2 is enabled (the `cfg`); the conversion reads no memory.
    // Non-negative, so each `i32` lane reads as the same `u32`.
    let lanes: [u32; 4] = bytemuck::cast(unsafe { _mm_cvttps_epi32(__m128::from(v)) });
    [lanes[0], lanes[1], lanes[2]]
}

/// The lanes of `v`, each in `[0, 2³¹)`, truncated.
#[cfg(not(all(target_arch = "x86_64", target_feature = "sse2")))]
#[inline]
fn truncate(v: Vec3A) -> [u32; 3] {
    v.as_uvec3().to_array()
}

#[derive(Clone, Copy)]
pub(crate) struct Bin {
    pub(crate) bounds: Aabb,
    pub(crate) count: u32,
}

pub(crate) const EMPTY_BIN: Bin = Bin {
    bounds: Aabb::EMPTY,
    count: 0,
};

/// Counts and bounds per bin on each binnable axis, as many per row as the
/// node's binnings have, not [`MAX_BINS`]: a build fills one per node, and
/// filling unused bins is time lost (docs/decisions.md, *Bins sized to the
/// node*). The three rows share one allocation.
#[derive(Clone)]
pub(crate) struct Bins {
    bins: Vec<Bin>,
    /// Bins per row.
    stride: usize,
}

impl Bins {
    fn empty(binnings: &[Option<Binning>; 3]) -> Bins {
        // At least one bin a row: every row is filled (see `add`).
        let stride = binnings.iter().flatten().map(|b| b.bins).max().unwrap_or(1);
        Bins {
            bins: vec![EMPTY_BIN; 3 * stride],
            stride,
        }
    }

    /// The bins of `binning`'s axis.
    pub(crate) fn row(&self, binning: &Binning) -> &[Bin] {
        &self.bins[binning.axis * self.stride..][..binning.bins]
    }

    /// Bin `prims` (in parallel when there are many).
    pub(crate) fn of(prims: &[Prim], binnings: &[Option<Binning>; 3]) -> Bins {
        if prims.len() > PARALLEL_THRESHOLD {
            prims
                .par_chunks(PARALLEL_THRESHOLD / 4)
                .map(|chunk| {
                    let mut bins = Bins::empty(binnings);
                    bins.add(binnings, chunk);
                    bins
                })
                .reduce(|| Bins::empty(binnings), Bins::merge)
        } else {
            let mut bins = Bins::empty(binnings);
            bins.add(binnings, prims);
            bins
        }
    }

    fn add(&mut self, binnings: &[Option<Binning>; 3], prims: &[Prim]) {
        let lanes = BinLanes::new(binnings);
        let rows = [0, self.stride, 2 * self.stride];
        for p in prims {
            // An axis that cannot be binned fills bin 0 of its row, which
            // nothing reads: cheaper than a branch per axis.
            let bins = lanes.bins(p.centroid());
            for (row, bin) in rows.into_iter().zip(bins) {
                let bin = &mut self.bins[row + bin as usize];
                bin.bounds = bin.bounds.union(p.bounds);
                bin.count += 1;
            }
        }
    }

    fn merge(mut self, other: Bins) -> Bins {
        merge_bins(&mut self.bins, &other.bins);
        self
    }
}

/// Add each bin of `from` to the bin at its place in `into`.
fn merge_bins(into: &mut [Bin], from: &[Bin]) {
    for (a, b) in into.iter_mut().zip(from) {
        a.bounds = a.bounds.union(b.bounds);
        a.count += b.count;
    }
}

/// Counts and bounds per pair of bins on two axes, for each of the three
/// pairs of axes (an axis that cannot be binned counts as one bin). From them
/// come the node's own [`Bins`] rows and, for any split on the node's grid,
/// each child's rows on that grid, with no pass over the child's triangles:
/// a child's bin on axis `b` is the sum of the cells of its side's bins on
/// the split axis. Three cell updates per triangle, as [`Bins`] makes.
pub(crate) struct PairBins {
    /// `[pair][bin on its first axis][bin on its second]`, pairs (x, y),
    /// (x, z), (y, z).
    cells: Vec<Bin>,
    stride: usize,
    binnings: [Option<Binning>; 3],
}

const AXIS_PAIRS: [(usize, usize); 3] = [(0, 1), (0, 2), (1, 2)];

impl PairBins {
    fn empty(binnings: &[Option<Binning>; 3]) -> PairBins {
        let stride = binnings.iter().flatten().map(|b| b.bins).max().unwrap_or(1);
        PairBins {
            cells: vec![EMPTY_BIN; 3 * stride * stride],
            stride,
            binnings: *binnings,
        }
    }

    /// Bin `prims` (in parallel when there are many).
    pub(crate) fn of(prims: &[Prim], binnings: &[Option<Binning>; 3]) -> PairBins {
        if prims.len() > PARALLEL_THRESHOLD {
            prims
                .par_chunks(PARALLEL_THRESHOLD / 4)
                .fold(
                    || PairBins::empty(binnings),
                    |mut bins, chunk| {
                        bins.add(chunk);
                        bins
                    },
                )
                .reduce(|| PairBins::empty(binnings), PairBins::merge)
        } else {
            let mut bins = PairBins::empty(binnings);
            bins.add(prims);
            bins
        }
    }

    fn add(&mut self, prims: &[Prim]) {
        let square = self.stride * self.stride;
        let lanes = BinLanes::new(&self.binnings);
        for p in prims {
            let bins = lanes.bins(p.centroid()).map(|b| b as usize);
            for (pair, &(a, b)) in AXIS_PAIRS.iter().enumerate() {
                let cell = &mut self.cells[pair * square + bins[a] * self.stride + bins[b]];
                cell.bounds = cell.bounds.union(p.bounds);
                cell.count += 1;
            }
        }
    }

    fn merge(mut self, other: PairBins) -> PairBins {
        merge_bins(&mut self.cells, &other.cells);
        self
    }

    /// The bins on `binning`'s axis of the triangles whose bin on axis
    /// `side.0` lies in `side.1` (all of the node's, with `None`): exactly
    /// what [`Bins::of`] would give over those triangles on this grid.
    pub(crate) fn row(&self, binning: &Binning, side: Option<(usize, RangeInclusive<usize>)>) -> Vec<Bin> {
        let axis = binning.axis;
        let mut row = vec![EMPTY_BIN; binning.bins];
        // The pair with the constraining axis, or any pair with this one.
        let other = match &side {
            Some((a, _)) if *a != axis => *a,
            _ => (axis + 1) % 3,
        };
        // Pairs are ordered by their axes: (x, y) 0, (x, z) 1, (y, z) 2.
        let pair = axis.min(other) + axis.max(other) - 1;
        let axis_first = axis < other;
        let square = self.stride * self.stride;
        let other_bins = self.binnings[other].map_or(1, |b| b.bins);
        for (i, bin) in row.iter_mut().enumerate() {
            if let Some((a, range)) = &side {
                if *a == axis && !range.contains(&i) {
                    continue;
                }
            }
            for j in 0..other_bins {
                if let Some((a, range)) = &side {
                    if *a == other && !range.contains(&j) {
                        continue;
                    }
                }
                let (first, second) = if axis_first { (i, j) } else { (j, i) };
                let cell = &self.cells[pair * square + first * self.stride + second];
                bin.bounds = bin.bounds.union(cell.bounds);
                bin.count += cell.count;
            }
        }
        row
    }
}

/// What a split search reads of a build's settings.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SplitSearch {
    /// Bins per axis (2 ..= [`MAX_BINS`]).
    pub(crate) bins: usize,
    /// Cost of visiting a node (one ray/box test).
    pub(crate) traversal_cost: f32,
    /// Cost of one ray/triangle test.
    pub(crate) triangle_cost: f32,
}

/// The best binned split: the primitives in bins `..=last_left_bin` go left.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Split {
    binning: Binning,
    last_left_bin: usize,
    pub(crate) cost: f32,
}

impl Split {
    /// Partition `prims` by this split; the left side's length, and the
    /// split axis.
    pub(crate) fn apply(&self, prims: &mut [Prim]) -> (usize, Axis) {
        let binning = self.binning;
        let mid = partition(prims, |p| binning.bin(p.centroid()) <= self.last_left_bin);
        (mid, Axis::from_index(binning.axis).unwrap_or(Axis::X))
    }
}

/// The SAH's best binned split of the node over `prims` (bounds `bounds`,
/// centroid bounds `centroids`), `None` when its centroids cannot be binned.
pub(crate) fn best_split(
    prims: &[Prim],
    bounds: &Aabb,
    centroids: &Aabb,
    search: &SplitSearch,
) -> Option<Split> {
    let binnings = Binning::per_axis(centroids, search.bins)?;
    if prims.len() <= FEW_FOR_BINS {
        best_split_of_few(prims, bounds, &binnings, search)
    } else {
        best_split_of_rows(prims, bounds, &binnings, search)
    }
}

/// [`best_split`] from full rows of bins.
fn best_split_of_rows(
    prims: &[Prim],
    bounds: &Aabb,
    binnings: &[Option<Binning>; 3],
    search: &SplitSearch,
) -> Option<Split> {
    let bins = Bins::of(prims, binnings);
    let parent_area = bounds.half_area();
    let mut best: Option<Split> = None;
    // right_cost[i]: area × count of bins i.. (the right side of split i);
    // every entry read is written first, on each axis (on the stack: 1 KiB
    // to clear costs less than an allocation).
    let mut right_cost = [0.0f32; MAX_BINS];
    for binning in binnings.iter().flatten() {
        let row = bins.row(binning);
        // An empty bin changes neither side, so a split after it is the
        // split before it: both sweeps pass over it (most bins of a small
        // node are empty, and this sweep was the build's largest cost).
        let mut acc = EMPTY_BIN;
        let mut right = f32::NAN;
        for i in (1..row.len()).rev() {
            if row[i].count > 0 {
                acc.bounds = acc.bounds.union(row[i].bounds);
                acc.count += row[i].count;
                right = acc.bounds.half_area() * acc.count as f32;
            }
            right_cost[i] = right;
        }
        let mut left = EMPTY_BIN;
        for i in 0..row.len() - 1 {
            if row[i].count == 0 {
                continue;
            }
            left.bounds = left.bounds.union(row[i].bounds);
            left.count += row[i].count;
            let right = right_cost[i + 1];
            if left.count == 0 || right.is_nan() {
                continue;
            }
            offer_split(&mut best, search, parent_area, (&left, right), (binning, i));
        }
    }
    best
}

/// Price the split after `last_left_bin` of `binning`, whose left side is
/// `left` and whose right side's area times count is `right`, and keep it in
/// `best` if it is cheaper (the first of equals stays): the one formula both
/// sweeps use.
fn offer_split(
    best: &mut Option<Split>,
    search: &SplitSearch,
    parent_area: f32,
    (left, right): (&Bin, f32),
    (binning, last_left_bin): (&Binning, usize),
) {
    let cost = search.traversal_cost
        + search.triangle_cost * (left.bounds.half_area() * left.count as f32 + right)
            / parent_area.max(f32::MIN_POSITIVE);
    if best.is_none_or(|b| cost < b.cost) {
        *best = Some(Split {
            binning: *binning,
            last_left_bin,
            cost,
        });
    }
}

/// Nodes of at most this many triangles find their best split from their
/// own bins, not from full rows: below the top levels, most nodes have a few
/// triangles and full rows are mostly empty (docs/decisions.md, *Bins sized
/// to the node*).
const FEW_FOR_BINS: usize = 8;

/// [`best_split`] over at most [`FEW_FOR_BINS`] primitives: on each axis the
/// occupied bins alone, in order, priced exactly as the full rows price them
/// (the same unions, counts and comparisons, so the same split; a split after
/// an empty bin is the one before it, which the full sweep keeps too).
fn best_split_of_few(
    prims: &[Prim],
    bounds: &Aabb,
    binnings: &[Option<Binning>; 3],
    search: &SplitSearch,
) -> Option<Split> {
    let parent_area = bounds.half_area();
    let mut best: Option<Split> = None;
    let mut occupied = [(0usize, EMPTY_BIN); FEW_FOR_BINS];
    let mut right_cost = [0.0f32; FEW_FOR_BINS];
    for binning in binnings.iter().flatten() {
        let mut keyed = [(0usize, Aabb::EMPTY); FEW_FOR_BINS];
        for (slot, p) in keyed.iter_mut().zip(prims) {
            *slot = (binning.bin(p.centroid()), p.bounds);
        }
        let keyed = &mut keyed[..prims.len()];
        keyed.sort_unstable_by_key(|&(bin, _)| bin);
        // Occupied bins in increasing order, with their bounds and counts.
        let mut n = 0;
        for &(bin, b) in keyed.iter() {
            if n > 0 && occupied[n - 1].0 == bin {
                let last = &mut occupied[n - 1].1;
                last.bounds = last.bounds.union(b);
                last.count += 1;
            } else {
                occupied[n] = (bin, Bin { bounds: b, count: 1 });
                n += 1;
            }
        }
        let mut acc = EMPTY_BIN;
        for g in (1..n).rev() {
            acc.bounds = acc.bounds.union(occupied[g].1.bounds);
            acc.count += occupied[g].1.count;
            right_cost[g] = acc.bounds.half_area() * acc.count as f32;
        }
        let mut left = EMPTY_BIN;
        for g in 0..n.saturating_sub(1) {
            left.bounds = left.bounds.union(occupied[g].1.bounds);
            left.count += occupied[g].1.count;
            offer_split(
                &mut best,
                search,
                parent_area,
                (&left, right_cost[g + 1]),
                (binning, occupied[g].0),
            );
        }
    }
    best
}

/// Move the primitives for which `goes_left` holds to the front; returns how
/// many there are. Deterministic, in place.
pub(crate) fn partition(prims: &mut [Prim], goes_left: impl Fn(&Prim) -> bool) -> usize {
    let mut first_right = 0;
    for i in 0..prims.len() {
        if goes_left(&prims[i]) {
            prims.swap(i, first_right);
            first_right += 1;
        }
    }
    first_right
}

/// Split at the centroid median of the widest centroid axis (by input order
/// where all centroids coincide): both halves get at most `⌈n/2⌉` triangles,
/// which is what keeps the depth bound.
pub(crate) fn median_split(prims: &mut [Prim], centroids: &Aabb) -> (usize, Axis) {
    let extent = centroids.max - centroids.min;
    let axis = extent.max_position();
    let mid = prims.len() / 2;
    if extent[axis] > 0.0 {
        prims.select_nth_unstable_by(mid, |a, b| {
            a.centroid()[axis]
                .total_cmp(&b.centroid()[axis])
                .then(a.index.cmp(&b.index))
        });
    }
    (mid, Axis::from_index(axis).unwrap_or(Axis::X))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The three-lane binning and [`Binning::bin`] give each axis the bin of
    /// the plain form (a saturating conversion, then the bound):
    /// for every centroid of random nodes (their extremes among them), with
    /// 2 to 256 bins, an axis without a binning, and an extent so small that
    /// the scale is infinite (the smallest centroid then gives a NaN product).
    #[test]
    fn both_binnings_give_the_plain_forms_bins() {
        let mut checked = 0;
        for seed in 0..200u64 {
            let (mut soup, _) = crate::kernels::tests::scene(seed, 40, 0);
            match seed % 4 {
                // All in one plane: z cannot be binned.
                1 => soup
                    .iter_mut()
                    .for_each(|t| t.v.iter_mut().for_each(|v| v[2] = 1.0)),
                // Centroids a denormal apart on x: an infinite scale.
                2 => soup.iter_mut().enumerate().for_each(|(i, t)| {
                    let x = if i % 2 == 0 { 0.0 } else { f32::from_bits(1) };
                    t.v.iter_mut().for_each(|v| v[0] = x);
                }),
                _ => {}
            }
            let bins = [2, 3, 7, 32, 256][(seed as usize / 4) % 5];
            let prims = prims_of(&soup);
            let (_, centroids) = bounds_of(&prims);
            let Some(binnings) = Binning::per_axis(&centroids, bins) else {
                continue;
            };
            let lanes = BinLanes::new(&binnings);
            for p in &prims {
                let c = p.centroid();
                let three = lanes.bins(c);
                for (axis, binning) in binnings.iter().enumerate() {
                    // The plain form: a saturating conversion, then the bound.
                    let expected =
                        binning.map_or(0, |b| (((c[axis] - b.origin) * b.scale) as usize).min(b.bins - 1));
                    let context = format!("seed {seed}, axis {axis}, {c}, {bins} bins");
                    assert_eq!(three[axis] as usize, expected, "{context}");
                    if let Some(b) = binning {
                        assert_eq!(b.bin(c), expected, "{context}");
                    }
                    checked += 1;
                }
            }
        }
        assert!(checked > 20_000, "only {checked} bins compared");
    }

    /// A node of few triangles finds the split the full rows of bins find:
    /// the same axis, bin and cost, bit for bit, on random triangles, on
    /// triangles sharing a centroid or a plane, and with few or many bins.
    #[test]
    fn few_triangles_split_as_full_rows_split_them() {
        let mut splits = 0;
        for seed in 0..600u64 {
            let (mut soup, _) = crate::kernels::tests::scene(seed, FEW_FOR_BINS, 0);
            match seed % 4 {
                // Copies: several triangles per bin, and centroids that coincide.
                1 => {
                    let first = soup[0];
                    soup[1..4].fill(first);
                }
                // All in one plane: an axis that cannot be binned.
                2 => soup
                    .iter_mut()
                    .for_each(|t| t.v.iter_mut().for_each(|v| v[2] = 1.0)),
                _ => {}
            }
            let n = 1 + (seed as usize / 4) % FEW_FOR_BINS;
            let config = SplitSearch {
                bins: [2, 3, 7, 32, 256][(seed as usize / 3) % 5],
                traversal_cost: 1.0,
                triangle_cost: 1.0,
            };
            let prims = prims_of(&soup[..n]);
            let (bounds, centroids) = bounds_of(&prims);
            let Some(binnings) = Binning::per_axis(&centroids, config.bins) else {
                continue;
            };
            let key =
                |split: Option<Split>| split.map(|s| (s.binning.axis, s.last_left_bin, s.cost.to_bits()));
            let few = best_split_of_few(&prims, &bounds, &binnings, &config);
            assert_eq!(
                key(few),
                key(best_split_of_rows(&prims, &bounds, &binnings, &config)),
                "seed {seed}: {n} triangles, {} bins",
                config.bins
            );
            splits += usize::from(few.is_some());
        }
        assert!(splits > 300, "only {splits} nodes had a split to compare");
    }

    /// A child's rows from the node's pair bins are exactly what binning the
    /// child's own triangles on the node's grid gives, on every axis and at
    /// every split; also where an axis cannot be binned (a flat scene) and
    /// where the binning runs in parallel.
    #[test]
    fn pair_bins_give_each_child_the_bins_of_its_own_triangles() {
        let (soup, _) = crate::kernels::tests::scene(4, 20_000, 0);
        let flat: Vec<Triangle> = soup[..500]
            .iter()
            .map(|t| Triangle {
                v: t.v.map(|[x, y, _]| [x, y, 1.0]),
            })
            .collect();
        for (triangles, bins) in [(&soup, 32), (&flat, 7)] {
            let prims = prims_of(triangles);
            let (_, centroids) = bounds_of(&prims);
            let binnings = Binning::per_axis(&centroids, bins).unwrap();
            let pairs = PairBins::of(&prims, &binnings);
            let whole = Bins::of(&prims, &binnings);
            let same = |a: &[Bin], b: &[Bin]| {
                a.len() == b.len()
                    && a.iter()
                        .zip(b)
                        .all(|(x, y)| x.count == y.count && x.bounds == y.bounds)
            };
            for split in binnings.iter().flatten() {
                assert!(same(&pairs.row(split, None), whole.row(split)));
                for last_left in 0..split.bins - 1 {
                    for side in [0..=last_left, last_left + 1..=split.bins - 1] {
                        let child: Vec<Prim> = prims
                            .iter()
                            .filter(|p| side.contains(&split.bin(p.centroid())))
                            .copied()
                            .collect();
                        let own = Bins::of(&child, &binnings);
                        for binning in binnings.iter().flatten() {
                            let derived = pairs.row(binning, Some((split.axis, side.clone())));
                            assert!(
                                same(&derived, own.row(binning)),
                                "{bins} bins, split on {} after bin {last_left}, row {}",
                                split.axis,
                                binning.axis
                            );
                        }
                    }
                }
            }
            assert_eq!(binnings.iter().flatten().count(), if bins == 7 { 2 } else { 3 });
        }
    }
}
