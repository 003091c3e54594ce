//! Stage 1: a binned SAH build (Wald, "On fast construction of SAH-based
//! bounding volume hierarchies", 2007), parallel on large nodes, with a depth
//! bound it proves rather than hopes for.

use crate::tree::{Aabb, BuildNode, Bvh, BvhError};
use glam::Vec3A;
use rayon::prelude::*;
use srdh_core::{Axis, Kernel, Node, Triangle, MAX_DEPTH, MAX_LEAF_TRIANGLES, MAX_TRIANGLES};
use std::ops::RangeInclusive;

/// Most bins per axis a build may use.
pub const MAX_BINS: usize = 256;
/// Nodes with more triangles than this bin and recurse in parallel.
pub(crate) const PARALLEL_THRESHOLD: usize = 1 << 14;

/// Parameters of the SAH build.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SahConfig {
    /// Bins per axis (2 ..= [`MAX_BINS`]); the SRDH paper uses 32.
    pub bins: usize,
    /// Cost of visiting a node (one ray/box test).
    pub traversal_cost: f32,
    /// Cost of one ray/triangle test.
    pub triangle_cost: f32,
    /// Most triangles in a leaf (1 ..= [`MAX_LEAF_TRIANGLES`]).
    pub max_leaf_size: u32,
    /// Most levels (1 ..= [`MAX_DEPTH`]); near it the build falls back to
    /// balanced splits so that no leaf exceeds `max_leaf_size`.
    pub max_depth: usize,
    /// Kernel written into every inner node.
    pub kernel: Kernel,
}

impl SahConfig {
    /// 32 bins; box and triangle tests cost the same, which is the cost the
    /// evaluation counts (nodes + triangle tests per ray); leaves of at most 8.
    pub const DEFAULT: SahConfig = SahConfig {
        bins: 32,
        traversal_cost: 1.0,
        triangle_cost: 1.0,
        max_leaf_size: 8,
        max_depth: MAX_DEPTH,
        kernel: Kernel::LeftFirst,
    };
}

impl Default for SahConfig {
    /// [`SahConfig::DEFAULT`].
    fn default() -> Self {
        SahConfig::DEFAULT
    }
}

/// Why a tree could not be built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BuildError {
    /// More triangles than the blob format indexes.
    #[error("{count} triangles exceed the limit of {limit}")]
    TooManyTriangles {
        /// Triangles given.
        count: usize,
        /// [`MAX_TRIANGLES`].
        limit: u32,
    },
    /// A vertex coordinate is NaN or infinite.
    #[error("triangle {index} (0-based, in input order) has a non-finite vertex")]
    NonFiniteTriangle {
        /// Input position of the triangle.
        index: usize,
    },
    /// A triangle of an indexed mesh refers to a position the mesh does
    /// not have ([`bake_indexed`](crate::bake::bake_indexed)).
    #[error(transparent)]
    Index(#[from] crate::bake::IndexError),
    /// A parameter is out of range.
    #[error("invalid build parameter: {0}")]
    InvalidConfig(String),
    /// Two settings contradict each other.
    #[error("conflicting build settings: {0}")]
    Conflict(#[from] crate::srdh::ConfigConflict),
    /// `max_depth` levels cannot hold the triangles in leaves of `max_leaf_size`.
    #[error("{triangles} triangles do not fit in {max_depth} levels of leaves of at most {max_leaf_size}")]
    DepthTooSmall {
        /// Triangles given.
        triangles: usize,
        /// The configured depth limit.
        max_depth: usize,
        /// The configured leaf size limit.
        max_leaf_size: u32,
    },
    /// The flattened tree broke an invariant (a builder bug).
    #[error("the built tree is invalid: {0}")]
    Tree(#[from] BvhError),
}

/// A triangle's bounds and input position, which the build permutes.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Prim {
    pub(crate) bounds: Aabb,
    pub(crate) index: u32,
    /// The triangle's position in an earlier SAH tree over the same
    /// triangles whose subtrees this build may copy ([`EarlierTree`]); 0
    /// where there is none.
    pub(crate) earlier_position: u32,
}

impl Prim {
    #[inline]
    pub(crate) fn centroid(&self) -> Vec3A {
        self.bounds.center()
    }
}

/// Check the input and the parameters, and make the primitive references.
pub(crate) fn prepare(triangles: &[Triangle], config: &SahConfig) -> Result<Vec<Prim>, BuildError> {
    if triangles.len() > MAX_TRIANGLES as usize {
        return Err(BuildError::TooManyTriangles {
            count: triangles.len(),
            limit: MAX_TRIANGLES,
        });
    }
    if !(2..=MAX_BINS).contains(&config.bins) {
        return Err(BuildError::InvalidConfig(format!(
            "bins is {}, must be 2 to {MAX_BINS}",
            config.bins
        )));
    }
    if !(1..=MAX_LEAF_TRIANGLES).contains(&config.max_leaf_size) {
        return Err(BuildError::InvalidConfig(format!(
            "max_leaf_size is {}, must be 1 to {MAX_LEAF_TRIANGLES}",
            config.max_leaf_size
        )));
    }
    if !(1..=MAX_DEPTH).contains(&config.max_depth) {
        return Err(BuildError::InvalidConfig(format!(
            "max_depth is {}, must be 1 to {MAX_DEPTH}",
            config.max_depth
        )));
    }
    for (name, cost) in [
        ("traversal_cost", config.traversal_cost),
        ("triangle_cost", config.triangle_cost),
    ] {
        if !(cost.is_finite() && cost >= 0.0) {
            return Err(BuildError::InvalidConfig(format!(
                "{name} is {cost}, must be finite and non-negative"
            )));
        }
    }
    if let Some(index) = triangles.iter().position(|t| !t.is_finite()) {
        return Err(BuildError::NonFiniteTriangle { index });
    }
    if levels_needed(triangles.len(), config.max_leaf_size) >= config.max_depth {
        return Err(BuildError::DepthTooSmall {
            triangles: triangles.len(),
            max_depth: config.max_depth,
            max_leaf_size: config.max_leaf_size,
        });
    }
    Ok(triangles
        .iter()
        .enumerate()
        .map(|(i, t)| Prim {
            bounds: Aabb::of_triangle(t),
            index: i as u32,
            earlier_position: 0,
        })
        .collect())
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

/// Build a binned SAH tree over `triangles`.
///
/// Deterministic: the same input and configuration give the same tree, on any
/// number of threads.
///
/// # Errors
/// Non-finite input, too many triangles, or parameters out of range.
pub fn build_sah(triangles: &[Triangle], config: &SahConfig) -> Result<Bvh, BuildError> {
    let mut prims = prepare(triangles, config)?;
    let root = (!prims.is_empty()).then(|| build_node(&mut prims, 0, 1, config, None));
    let order = prims.iter().map(|p| p.index).collect();
    Ok(Bvh::from_build_tree(root.as_ref(), triangles, order)?)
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
/// node's binnings have (filling [`MAX_BINS`] per axis, 36 KiB, where 32 are
/// used was a third of the build's time). The three rows share one
/// allocation (a build makes one per node).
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

/// The best binned split: the primitives in bins `..=last_left_bin` go left.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Split {
    binning: Binning,
    last_left_bin: usize,
    pub(crate) cost: f32,
}

pub(crate) fn best_split(
    prims: &[Prim],
    bounds: &Aabb,
    centroids: &Aabb,
    config: &SahConfig,
) -> Option<Split> {
    let binnings = Binning::per_axis(centroids, config.bins)?;
    if prims.len() <= FEW_FOR_BINS {
        best_split_of_few(prims, bounds, &binnings, config)
    } else {
        best_split_of_rows(prims, bounds, &binnings, config)
    }
}

/// [`best_split`] from full rows of bins.
fn best_split_of_rows(
    prims: &[Prim],
    bounds: &Aabb,
    binnings: &[Option<Binning>; 3],
    config: &SahConfig,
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
            offer_split(&mut best, config, parent_area, (&left, right), (binning, i));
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
    config: &SahConfig,
    parent_area: f32,
    (left, right): (&Bin, f32),
    (binning, last_left_bin): (&Binning, usize),
) {
    let cost = config.traversal_cost
        + config.triangle_cost * (left.bounds.half_area() * left.count as f32 + right)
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
/// own bins, not from full rows: clearing and sweeping three rows of 32 bins
/// for a node of a few triangles was most of the build's time below the top
/// levels.
const FEW_FOR_BINS: usize = 8;

/// [`best_split`] over at most [`FEW_FOR_BINS`] primitives: on each axis the
/// occupied bins alone, in order, priced exactly as the full rows price them
/// (the same unions, counts and comparisons, so the same split; a split after
/// an empty bin is the one before it, which the full sweep keeps too).
fn best_split_of_few(
    prims: &[Prim],
    bounds: &Aabb,
    binnings: &[Option<Binning>; 3],
    config: &SahConfig,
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
                config,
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

/// The SAH subtree over `prims` (positions `start..`) at `level`. With an
/// `earlier` tree, a node whose triangles are exactly those of one of its
/// subtrees takes a copy of that subtree: the same build of the same
/// triangles, without redoing it.
pub(crate) fn build_node(
    prims: &mut [Prim],
    start: u32,
    level: usize,
    config: &SahConfig,
    earlier: Option<&EarlierTree<'_>>,
) -> BuildNode {
    if let Some(copy) = earlier.and_then(|tree| tree.copy_for(prims, start, level, config)) {
        return copy;
    }
    let (bounds, centroids) = bounds_of(prims);
    let n = prims.len();
    let leaf = BuildNode::Leaf {
        bounds,
        start,
        count: n as u32,
    };
    let fits_in_leaf = n <= config.max_leaf_size as usize;
    if n == 1 || level >= config.max_depth {
        return leaf;
    }
    // Invariant (checked at the root by `prepare`): levels_needed(n) is at
    // most the levels left below this node. With no slack left, only a
    // halving split keeps it for the children.
    let balanced = levels_needed(n, config.max_leaf_size) >= config.max_depth - level;
    let (mid, axis) = if balanced {
        if fits_in_leaf {
            return leaf;
        }
        median_split(prims, &centroids)
    } else {
        match best_split(prims, &bounds, &centroids, config) {
            Some(split) if !(fits_in_leaf && config.triangle_cost * n as f32 <= split.cost) => {
                let binning = split.binning;
                let mid = partition(prims, |p| binning.bin(p.centroid()) <= split.last_left_bin);
                (mid, Axis::from_index(binning.axis).unwrap_or(Axis::X))
            }
            _ if fits_in_leaf => return leaf,
            // All centroids coincide and the node is too big for a leaf.
            _ => median_split(prims, &centroids),
        }
    };
    let (left, right) = prims.split_at_mut(mid);
    let right_start = start + mid as u32;
    let (l, r) = if n > PARALLEL_THRESHOLD {
        rayon::join(
            || build_node(left, start, level + 1, config, earlier),
            || build_node(right, right_start, level + 1, config, earlier),
        )
    } else {
        (
            build_node(left, start, level + 1, config, earlier),
            build_node(right, right_start, level + 1, config, earlier),
        )
    };
    BuildNode::Inner {
        bounds,
        axis,
        kernel: config.kernel,
        children: Box::new([l, r]),
    }
}

/// A finished SAH tree whose subtrees a later SAH build over some of the
/// same triangles copies (see [`build_node`]): the SRDH build's subtrees no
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
    /// where there is one that `config`'s depth and leaf limits allow.
    fn copy_for(
        &self,
        prims: &mut [Prim],
        start: u32,
        level: usize,
        config: &SahConfig,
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
        if level - 1 + usize::from(span.height) > config.max_depth
            || span.largest_leaf == u16::MAX
            || u32::from(span.largest_leaf) > config.max_leaf_size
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
        self.copy(found, prims, (start, lo), config.kernel)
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

#[cfg(test)]
mod tests {
    use super::*;

    fn grid_soup(n: usize) -> Vec<Triangle> {
        (0..n)
            .map(|i| {
                let x = (i % 17) as f32;
                let y = ((i / 17) % 13) as f32;
                let z = (i / 221) as f32;
                Triangle::new([x, y, z], [x + 1.0, y, z], [x, y + 1.0, z + 0.5])
            })
            .collect()
    }

    /// A node's box, its axis (`None` for a leaf) and a leaf's triangles, sorted.
    type NodeShape = ([f32; 3], [f32; 3], Option<Axis>, Vec<u32>);

    /// Each node of `bvh` (box, leaf or inner, axis) and each leaf's
    /// triangles as a set: the tree up to the order within leaves.
    fn shape(bvh: &Bvh) -> Vec<NodeShape> {
        bvh.nodes()
            .iter()
            .map(|n| {
                let mut tris = Vec::new();
                if n.is_leaf() {
                    tris = bvh.source_index()[n.index as usize..(n.index + n.triangle_count()) as usize]
                        .to_vec();
                    tris.sort_unstable();
                }
                (n.min, n.max, (!n.is_leaf()).then(|| n.axis()).flatten(), tris)
            })
            .collect()
    }

    /// The SAH tree over the triangles `keep` selects, built from scratch
    /// and with `earlier`'s subtrees to copy.
    fn subset_trees(triangles: &[Triangle], earlier: &Bvh, keep: impl Fn(&Triangle) -> bool) -> [Bvh; 2] {
        let config = SahConfig::default();
        let built = |copying: bool| {
            let mut prims = prepare(triangles, &config).unwrap();
            let tree = copying.then(|| EarlierTree::new(earlier, &mut prims)).flatten();
            assert_eq!(
                tree.is_some(),
                copying,
                "the earlier tree is over as many triangles"
            );
            let mut subset: Vec<Prim> = prims
                .into_iter()
                .filter(|p| keep(&triangles[p.index as usize]))
                .collect();
            let root = build_node(&mut subset, 0, 1, &config, tree.as_ref());
            // The tree is over the kept triangles, numbered in input order.
            let kept: Vec<u32> = (0..triangles.len() as u32)
                .filter(|&i| keep(&triangles[i as usize]))
                .collect();
            let input: Vec<Triangle> = kept.iter().map(|&i| triangles[i as usize]).collect();
            let order = subset
                .iter()
                .map(|p| kept.partition_point(|&i| i < p.index) as u32)
                .collect();
            Bvh::from_build_tree(Some(&root), &input, order).unwrap()
        };
        [built(false), built(true)]
    }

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
            let prims = prepare(&soup, &SahConfig::default()).unwrap();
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
            let config = SahConfig {
                bins: [2, 3, 7, 32, 256][(seed as usize / 3) % 5],
                ..SahConfig::default()
            };
            let prims = prepare(&soup[..n], &config).unwrap();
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

    /// Primitives whose earlier positions repeat (which `EarlierTree::new`
    /// never sets, but a bug might) fill their range's width without filling
    /// the range: the copy gives up, and the build makes the tree itself.
    #[test]
    fn repeated_earlier_positions_are_built_not_copied() {
        let soup = grid_soup(40);
        let config = SahConfig::default();
        let earlier = build_sah(&soup, &config).unwrap();
        let mut prims = prepare(&soup, &config).unwrap();
        let tree = EarlierTree::new(&earlier, &mut prims).unwrap();
        let mut fresh = prepare(&soup, &config).unwrap();
        let own = build_node(&mut fresh, 0, 1, &config, None);
        // Positions 0, 0, 2, 3, …: as wide as the whole range, 1 missing.
        let zero = prims.iter().position(|p| p.earlier_position == 0).unwrap();
        let one = prims.iter().position(|p| p.earlier_position == 1).unwrap();
        prims[one].earlier_position = prims[zero].earlier_position;
        let root = build_node(&mut prims, 0, 1, &config, Some(&tree));
        let order: Vec<u32> = prims.iter().map(|p| p.index).collect();
        let built = Bvh::from_build_tree(Some(&root), &soup, order).unwrap();
        let own_order: Vec<u32> = fresh.iter().map(|p| p.index).collect();
        let own = Bvh::from_build_tree(Some(&own), &soup, own_order).unwrap();
        assert!(
            shape(&built) == shape(&own),
            "the tree the build makes over the same triangles"
        );
    }

    /// Copying an earlier SAH tree's subtrees gives the tree the build makes
    /// itself, up to the order within leaves: over all its triangles the
    /// earlier tree itself, over a part of them (cut by a plane no SAH split
    /// uses, as an SRDH top's splits cut) the same tree as from scratch; and
    /// an earlier tree over other triangles changes nothing.
    #[test]
    fn copied_subtrees_are_the_subtrees_the_build_makes() {
        let (soup, _) = crate::kernels::tests::scene(4, 5_000, 0);
        let sah = build_sah(&soup, &SahConfig::default()).unwrap();
        let [own, copied] = subset_trees(&soup, &sah, |_| true);
        assert_eq!(copied.nodes(), sah.nodes(), "a copy of the whole tree");
        assert_eq!(copied.source_index(), sah.source_index());
        assert_eq!(shape(&own), shape(&sah));
        let cut = |t: &Triangle| t.v[0][0] + 0.3 * t.v[0][1] < 6.1;
        let [own, copied] = subset_trees(&soup, &sah, cut);
        assert_eq!(shape(&copied), shape(&own));
        assert_ne!(
            copied.source_index(),
            own.source_index(),
            "the cut part was copied, in the earlier order"
        );
        let moved: Vec<Triangle> = soup
            .iter()
            .map(|t| {
                let shift = |v: [f32; 3]| [v[0] + 0.25, v[1], v[2]];
                Triangle::new(shift(t.v[0]), shift(t.v[1]), shift(t.v[2]))
            })
            .collect();
        let foreign = build_sah(&moved, &SahConfig::default()).unwrap();
        let [own, copied] = subset_trees(&soup, &foreign, cut);
        assert_eq!(shape(&copied), shape(&own));
        assert_eq!(
            copied.nodes(),
            own.nodes(),
            "nothing copied from a tree of other triangles"
        );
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
            let prims = prepare(triangles, &SahConfig::default()).unwrap();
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

    #[test]
    fn every_triangle_lands_in_exactly_one_leaf() {
        let input = grid_soup(5000);
        let bvh = build_sah(&input, &SahConfig::default()).unwrap();
        let mut seen = vec![false; input.len()];
        for (i, &src) in bvh.source_index().iter().enumerate() {
            assert!(!seen[src as usize]);
            seen[src as usize] = true;
            assert_eq!(bvh.triangles()[i], input[src as usize]);
        }
        assert!(seen.iter().all(|&s| s));
        assert!(bvh.nodes().iter().all(|n| n.triangle_count() <= 8));
    }

    #[test]
    fn depth_limit_is_kept_with_balanced_fallback() {
        let input = grid_soup(3000);
        for max_depth in [10, 11, 12, 20] {
            let config = SahConfig {
                max_depth,
                max_leaf_size: 8,
                ..SahConfig::default()
            };
            let bvh = build_sah(&input, &config).unwrap();
            assert!(
                bvh.depth() as usize <= max_depth,
                "depth {} > {max_depth}",
                bvh.depth()
            );
            assert!(bvh.nodes().iter().all(|n| n.triangle_count() <= 8));
        }
        // 375 leaves of 8 need 9 halvings below the root: 10 levels.
        let too_shallow = SahConfig {
            max_depth: 9,
            ..SahConfig::default()
        };
        assert!(matches!(
            build_sah(&input, &too_shallow),
            Err(BuildError::DepthTooSmall { .. })
        ));
    }

    #[test]
    fn coincident_triangles_are_split_to_the_leaf_limit() {
        let t = Triangle::new([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        let bvh = build_sah(&vec![t; 100], &SahConfig::default()).unwrap();
        assert!(bvh.nodes().iter().all(|n| n.triangle_count() <= 8));
        assert_eq!(bvh.triangles().len(), 100);
    }

    #[test]
    fn bad_input_and_parameters_are_errors() {
        let nan = Triangle::new([f32::NAN, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        let ok = Triangle::new([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        assert!(matches!(
            build_sah(&[ok, nan], &SahConfig::default()),
            Err(BuildError::NonFiniteTriangle { index: 1 })
        ));
        for config in [
            SahConfig {
                bins: 1,
                ..SahConfig::default()
            },
            SahConfig {
                max_leaf_size: 0,
                ..SahConfig::default()
            },
            SahConfig {
                max_depth: 0,
                ..SahConfig::default()
            },
            SahConfig {
                triangle_cost: f32::NAN,
                ..SahConfig::default()
            },
        ] {
            assert!(matches!(
                build_sah(&[ok], &config),
                Err(BuildError::InvalidConfig(_))
            ));
        }
        let empty = build_sah(&[], &SahConfig::default()).unwrap();
        assert!(empty.view().is_empty());
    }

    #[test]
    fn build_is_deterministic_across_thread_counts() {
        let input = grid_soup(40_000);
        let a = build_sah(&input, &SahConfig::default()).unwrap();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let b = pool.install(|| build_sah(&input, &SahConfig::default())).unwrap();
        assert_eq!(a.nodes(), b.nodes());
        assert_eq!(a.source_index(), b.source_index());
    }
}
