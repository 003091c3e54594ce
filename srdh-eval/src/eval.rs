//! Measuring a tree on a ray set: deterministic counts from the counted
//! traversal, wall-clock time from the uncounted one.

use crate::parallel::trace_par;
use rayon::prelude::*;
use srdh_core::{
    occluded, occluded_binary, occluded_counted, occluded_counted_wide, BvhView, Ray, TraversalStats,
    WideStats,
};
use std::time::{Duration, Instant};

/// Totals of a counted trace over a ray set. Identical on every run and
/// thread count.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    /// Rays traced.
    pub rays: u64,
    /// Rays found occluded.
    pub occluded: u64,
    /// Binary nodes visited and triangles tested, summed over the rays: the
    /// SRDH paper's cost measure.
    pub stats: TraversalStats,
    /// What the traced (wide) traversal did, summed over the rays.
    pub wide: WideStats,
}

impl Counts {
    /// Occluded rays over all rays (0 for no rays).
    #[must_use]
    pub fn occluded_fraction(&self) -> f64 {
        ratio(self.occluded, self.rays)
    }

    /// Nodes visited (box tests) per ray.
    #[must_use]
    pub fn nodes_per_ray(&self) -> f64 {
        ratio(self.stats.nodes, self.rays)
    }

    /// Triangle tests per ray.
    #[must_use]
    pub fn triangles_per_ray(&self) -> f64 {
        ratio(self.stats.triangles, self.rays)
    }

    /// Wide nodes visited per ray (binary nodes for a view without a wide
    /// tree).
    #[must_use]
    pub fn wide_nodes_per_ray(&self) -> f64 {
        ratio(self.wide.nodes, self.rays)
    }

    /// Child boxes tested per ray in the wide traversal.
    #[must_use]
    pub fn wide_boxes_per_ray(&self) -> f64 {
        ratio(self.wide.boxes, self.rays)
    }

    /// Triangle tests per ray in the wide traversal (the binary traversal's
    /// unless a binary leaf was too big for one wide slot).
    #[must_use]
    pub fn wide_triangles_per_ray(&self) -> f64 {
        ratio(self.wide.triangles, self.rays)
    }

    /// Box plus triangle tests per ray: the cost the SRDH evaluation compares.
    #[must_use]
    pub fn cost_per_ray(&self) -> f64 {
        ratio(self.stats.nodes + self.stats.triangles, self.rays)
    }
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 {
        0.0
    } else {
        a as f64 / b as f64
    }
}

/// Trace every ray with the counted traversals, binary and wide (in
/// parallel), returning the totals and each ray's answer (the wide one's,
/// which [`occluded`] gives).
#[must_use]
pub fn count(bvh: &BvhView<'_>, rays: &[Ray]) -> (Counts, Vec<bool>) {
    let per_ray: Vec<(bool, TraversalStats, WideStats)> =
        rays.par_iter().map(|r| count_ray(bvh, r)).collect();
    let mut counts = Counts {
        rays: rays.len() as u64,
        ..Counts::default()
    };
    let answers = per_ray
        .iter()
        .map(|&(hit, stats, wide)| {
            counts.occluded += u64::from(hit);
            counts.stats += stats;
            counts.wide += wide;
            hit
        })
        .collect();
    (counts, answers)
}

/// One ray's answer (the wide traversal's, which [`occluded`] gives) with
/// both traversals' counts.
#[must_use]
pub fn count_ray(bvh: &BvhView<'_>, ray: &Ray) -> (bool, TraversalStats, WideStats) {
    let (binary_hit, stats) = occluded_counted(bvh, ray);
    let (hit, wide) = occluded_counted_wide(bvh, ray);
    debug_assert_eq!(hit, binary_hit, "the binary and wide trees disagree on {ray:?}");
    (hit, stats, wide)
}

/// Wall-clock throughput of the uncounted traversal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Timing {
    /// Median time of one pass over all rays.
    pub median_pass: Duration,
    /// Passes timed.
    pub passes: usize,
    /// Threads per pass.
    pub threads: usize,
    /// Rays per pass.
    pub rays: usize,
}

impl Timing {
    /// Millions of rays per second at the median pass.
    #[must_use]
    pub fn mrays_per_s(&self) -> f64 {
        mrays_per_s(self.rays, self.median_pass)
    }
}

/// Millions of rays per second for `rays` rays in `pass` (0 for no time).
#[must_use]
pub fn mrays_per_s(rays: usize, pass: Duration) -> f64 {
    let s = pass.as_secs_f64();
    if s > 0.0 {
        rays as f64 / s / 1e6
    } else {
        0.0
    }
}

/// One pass of `hit` over `rays` on the calling thread, timed. The answers
/// are counted into a black box so the work cannot be optimised away.
/// Generic, so the tracer is called directly in the loop.
pub fn time_pass(rays: &[Ray], hit: impl Fn(&Ray) -> bool) -> Duration {
    let start = Instant::now();
    std::hint::black_box(rays.iter().filter(|r| hit(r)).count());
    start.elapsed()
}

/// The pass times of one tracer, sorted.
#[derive(Clone, Debug, PartialEq)]
pub struct PassTimes {
    /// Every pass's time, fastest first (at least one).
    pub sorted: Vec<Duration>,
    /// Rays per pass.
    pub rays: usize,
}

impl PassTimes {
    /// The fastest pass.
    #[must_use]
    pub fn best(&self) -> Duration {
        self.sorted.first().copied().unwrap_or_default()
    }

    /// The median pass (the upper one of an even count).
    #[must_use]
    pub fn median(&self) -> Duration {
        self.sorted
            .get(self.sorted.len() / 2)
            .copied()
            .unwrap_or_default()
    }

    /// Mrays/s at the fastest pass.
    #[must_use]
    pub fn best_mrays_per_s(&self) -> f64 {
        mrays_per_s(self.rays, self.best())
    }

    /// Mrays/s at the median pass.
    #[must_use]
    pub fn median_mrays_per_s(&self) -> f64 {
        mrays_per_s(self.rays, self.median())
    }
}

/// Time `tracers` tracers over `rays` rays, `passes` passes each, taken
/// round-robin (pass k of tracer 0, 1, …, then pass k + 1), so that drift in
/// the machine's speed falls on every tracer alike. `pass(i)` runs and times
/// one pass of tracer `i` (usually with [`time_pass`]).
#[must_use]
pub fn time_interleaved(
    tracers: usize,
    rays: usize,
    passes: usize,
    mut pass: impl FnMut(usize) -> Duration,
) -> Vec<PassTimes> {
    let passes = passes.max(1);
    let mut times = vec![Vec::with_capacity(passes); tracers];
    for _ in 0..passes {
        for (i, t) in times.iter_mut().enumerate() {
            t.push(pass(i));
        }
    }
    times
        .into_iter()
        .map(|mut sorted| {
            sorted.sort();
            PassTimes { sorted, rays }
        })
        .collect()
}

/// Which loop a timed trace runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Traversal {
    /// [`occluded`]: the wide tree where the view has one.
    #[default]
    Wide,
    /// [`occluded_binary`]: the binary tree, one node at a time.
    Binary,
}

/// Trace all rays `passes` times on `threads` threads (1: on the calling
/// thread) with the wide traversal and keep the median pass.
///
/// # Errors
/// When a thread pool of `threads` threads cannot be made.
pub fn time_passes(
    bvh: &BvhView<'_>,
    rays: &[Ray],
    passes: usize,
    threads: usize,
) -> Result<Timing, rayon::ThreadPoolBuildError> {
    time_traversal(bvh, rays, passes, threads, Traversal::Wide)
}

/// [`time_passes`] with the loop chosen. Answers are summed into a black box
/// so the work cannot be optimised away.
///
/// # Errors
/// When a thread pool of `threads` threads cannot be made.
pub fn time_traversal(
    bvh: &BvhView<'_>,
    rays: &[Ray],
    passes: usize,
    threads: usize,
    traversal: Traversal,
) -> Result<Timing, rayon::ThreadPoolBuildError> {
    // Each loop monomorphised, so the tracer is inlined into the pass.
    match traversal {
        Traversal::Wide => time_with(bvh, rays, passes, threads, occluded),
        Traversal::Binary => time_with(bvh, rays, passes, threads, occluded_binary),
    }
}

fn time_with(
    bvh: &BvhView<'_>,
    rays: &[Ray],
    passes: usize,
    threads: usize,
    trace: impl Fn(&BvhView<'_>, &Ray) -> bool + Sync,
) -> Result<Timing, rayon::ThreadPoolBuildError> {
    let passes = passes.max(1);
    let threads = threads.max(1);
    let pool = (threads > 1)
        .then(|| rayon::ThreadPoolBuilder::new().num_threads(threads).build())
        .transpose()?;
    let mut answers = vec![false; rays.len()];
    let mut one_pass = || match &pool {
        None => time_pass(rays, |r| trace(bvh, r)),
        Some(pool) => {
            let start = Instant::now();
            pool.install(|| trace_par(rays, &mut answers, |ray| trace(bvh, ray)));
            std::hint::black_box(&answers);
            start.elapsed()
        }
    };
    let mut times: Vec<Duration> = (0..passes).map(|_| one_pass()).collect();
    times.sort();
    Ok(Timing {
        median_pass: times[times.len() / 2],
        passes,
        threads,
        rays: rays.len(),
    })
}
