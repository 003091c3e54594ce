//! Measuring a tree on a ray set: deterministic counts from the counted
//! traversal, wall-clock time from the uncounted one.

use rayon::prelude::*;
use srdh_core::{occluded, occluded_counted, BvhView, Ray, TraversalStats};
use std::time::{Duration, Instant};

/// Totals of a counted trace over a ray set. Identical on every run and
/// thread count.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    /// Rays traced.
    pub rays: u64,
    /// Rays found occluded.
    pub occluded: u64,
    /// Nodes visited and triangles tested, summed over the rays.
    pub stats: TraversalStats,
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

/// Trace every ray with the counted traversal (in parallel), returning the
/// totals and each ray's answer.
#[must_use]
pub fn count(bvh: &BvhView<'_>, rays: &[Ray]) -> (Counts, Vec<bool>) {
    let per_ray: Vec<(bool, TraversalStats)> = rays.par_iter().map(|r| occluded_counted(bvh, r)).collect();
    let mut counts = Counts {
        rays: rays.len() as u64,
        ..Counts::default()
    };
    let answers = per_ray
        .iter()
        .map(|&(hit, stats)| {
            counts.occluded += u64::from(hit);
            counts.stats += stats;
            hit
        })
        .collect();
    (counts, answers)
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

/// Trace all rays `passes` times on `threads` threads (1: on the calling
/// thread) and keep the median pass. Answers are summed into a black box so
/// the work cannot be optimised away.
///
/// # Errors
/// When a thread pool of `threads` threads cannot be made.
pub fn time_passes(
    bvh: &BvhView<'_>,
    rays: &[Ray],
    passes: usize,
    threads: usize,
) -> Result<Timing, rayon::ThreadPoolBuildError> {
    let passes = passes.max(1);
    let threads = threads.max(1);
    let pool = (threads > 1)
        .then(|| rayon::ThreadPoolBuilder::new().num_threads(threads).build())
        .transpose()?;
    let one_pass = || match &pool {
        None => time_pass(rays, |r| occluded(bvh, r)),
        Some(pool) => {
            let start = Instant::now();
            std::hint::black_box(pool.install(|| {
                rays.par_chunks(1024)
                    .map(|chunk| chunk.iter().filter(|r| occluded(bvh, r)).count())
                    .sum::<usize>()
            }));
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
