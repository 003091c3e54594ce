//! Measuring a tree on a ray set: deterministic counts from the counted
//! traversal, wall-clock time from the uncounted one.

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
    let per_ray: Vec<(bool, TraversalStats, WideStats)> = rays
        .par_iter()
        .map(|r| {
            let (binary_hit, stats) = occluded_counted(bvh, r);
            let (hit, wide) = occluded_counted_wide(bvh, r);
            debug_assert_eq!(hit, binary_hit, "the binary and wide trees disagree on {r:?}");
            (hit, stats, wide)
        })
        .collect();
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
        let s = self.median_pass.as_secs_f64();
        if s > 0.0 {
            self.rays as f64 / s / 1e6
        } else {
            0.0
        }
    }
}

/// Which loop a timed trace runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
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
    let trace = match traversal {
        Traversal::Wide => occluded,
        Traversal::Binary => occluded_binary,
    };
    let passes = passes.max(1);
    let threads = threads.max(1);
    let pool = (threads > 1)
        .then(|| rayon::ThreadPoolBuilder::new().num_threads(threads).build())
        .transpose()?;
    let one_pass = || -> usize {
        match &pool {
            None => rays.iter().filter(|r| trace(bvh, r)).count(),
            Some(pool) => pool.install(|| {
                rays.par_chunks(1024)
                    .map(|chunk| chunk.iter().filter(|r| trace(bvh, r)).count())
                    .sum()
            }),
        }
    };
    let mut times: Vec<Duration> = (0..passes)
        .map(|_| {
            let start = Instant::now();
            std::hint::black_box(one_pass());
            start.elapsed()
        })
        .collect();
    times.sort();
    Ok(Timing {
        median_pass: times[times.len() / 2],
        passes,
        threads,
        rays: rays.len(),
    })
}
