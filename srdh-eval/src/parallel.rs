//! Tracing a batch of rays on every core: the parallel form of
//! [`srdh_core::occluded_batch`].

use rayon::prelude::*;
use srdh_core::{occluded, BatchLengthMismatch, BvhView, Ray};

/// Rays per parallel task: enough that scheduling costs little against
/// tracing them, few enough that two cores share a batch of a few thousand.
pub const RAYS_PER_TASK: usize = 1024;

/// Trace every ray of `rays` on rayon's current pool, writing
/// `answers[i] = occluded(bvh, &rays[i])`. The answers are those of the
/// one-thread [`srdh_core::occluded_batch`], whatever the thread count.
///
/// # Errors
/// [`BatchLengthMismatch`] when the slices differ in length (nothing is
/// written).
pub fn occluded_batch_par(
    bvh: &BvhView<'_>,
    rays: &[Ray],
    answers: &mut [bool],
) -> Result<(), BatchLengthMismatch> {
    BatchLengthMismatch::check(rays, answers)?;
    trace_par(rays, answers, |ray| occluded(bvh, ray));
    Ok(())
}

/// `answers[i] = trace(&rays[i])` for slices of one length, in tasks of
/// [`RAYS_PER_TASK`] rays on rayon's current pool.
pub(crate) fn trace_par(rays: &[Ray], answers: &mut [bool], trace: impl Fn(&Ray) -> bool + Sync) {
    rays.par_chunks(RAYS_PER_TASK)
        .zip(answers.par_chunks_mut(RAYS_PER_TASK))
        .for_each(|(rays, answers)| {
            for (ray, answer) in rays.iter().zip(answers) {
                *answer = trace(ray);
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use srdh_build::sah::{build_sah, SahConfig};
    use srdh_core::{occluded_batch, Triangle};

    #[test]
    fn the_parallel_batch_answers_as_the_serial_one() {
        let triangles: Vec<Triangle> = (0..500)
            .map(|i| {
                let (x, z) = ((i % 25) as f32, (i / 25) as f32);
                Triangle::new([x, 0.0, z], [x + 0.9, 0.3, z], [x, 0.6, z + 0.9])
            })
            .collect();
        let bvh = build_sah(&triangles, &SahConfig::default()).unwrap();
        let rays: Vec<Ray> = (0..5000)
            .map(|i| {
                let f = i as f32;
                Ray::new(
                    [f % 26.0, 2.0, (f * 0.37) % 21.0],
                    [0.3, -1.0, 0.1 * (f % 3.0)],
                    0.0,
                    3.0,
                )
            })
            .collect();
        let mut serial = vec![false; rays.len()];
        occluded_batch(&bvh.view(), &rays, &mut serial).unwrap();
        assert!(serial.iter().any(|&a| a) && !serial.iter().all(|&a| a));
        let pool = rayon::ThreadPoolBuilder::new().num_threads(3).build().unwrap();
        let mut parallel = vec![!serial[0]; rays.len()];
        pool.install(|| occluded_batch_par(&bvh.view(), &rays, &mut parallel))
            .unwrap();
        assert_eq!(serial, parallel);
        let mut short = vec![false; 3];
        assert_eq!(
            occluded_batch_par(&bvh.view(), &rays, &mut short),
            Err(BatchLengthMismatch {
                rays: rays.len(),
                answers: 3
            })
        );
        assert_eq!(short, [false; 3], "nothing written");
    }
}
