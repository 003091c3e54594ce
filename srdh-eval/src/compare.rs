//! Bake a scene each way `srdh bake` offers, trace one test render through
//! every blob, and keep the per-pixel costs: what `srdh demo` prints and
//! draws. (`srdh bench` compares the research baselines as well.)

use crate::bench::Progress;
use crate::eval::time_passes;
use crate::render::{render, Render, RenderError};
use srdh_build::bake::{bake_timed, BakeConfig, Method};
use srdh_build::blob::{encode_blob, BlobWriteError};
use srdh_build::error::BuildError;
use srdh_build::raygen::shadow_rays_with_pixels;
use srdh_build::scene::Scene;
use std::time::{Duration, Instant};

/// What to run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompareConfig {
    /// Resolution of the training pre-render (N×N), as `srdh bake --train-res`.
    pub train_res: u32,
    /// Resolution of the test render (N×N) that is traced and drawn.
    pub test_res: u32,
    /// Seed of the test render's area-light samples (`srdh rays --seed`).
    pub test_seed: u64,
    /// One-thread timed passes per blob, taken in turn (median kept); 0
    /// skips timing.
    pub timed_passes: usize,
}

impl Default for CompareConfig {
    fn default() -> Self {
        CompareConfig {
            train_res: BakeConfig::default().train_res,
            test_res: 256,
            test_seed: 0,
            timed_passes: 3,
        }
    }
}

/// One method's blob on the test rays.
#[derive(Clone, Debug, PartialEq)]
pub struct MethodRow {
    /// How it was baked (`srdh bake --method`, every other option default).
    pub method: Method,
    /// Its bake, from the loaded scene to the tree, in seconds.
    pub bake_s: f64,
    /// Its blob's size in bytes.
    pub bytes: usize,
    /// One-thread throughput on the test rays; `None` untimed.
    pub mrays_per_s: Option<f64>,
    /// An SRDH bake that kept the SAH tree with kernels chosen from the
    /// rays (its restructured tree cost them more).
    pub kept_sah_tree: bool,
}

/// The comparison: rows in the order of [`METHODS`], and the render whose
/// `trees` are theirs in the same order.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    /// Per method.
    pub rows: Vec<MethodRow>,
    /// The shadows and per-pixel costs.
    pub render: Render,
    /// Training rays of the trained bakes.
    pub train_rays: usize,
    /// Test rays traced.
    pub test_rays: usize,
    /// Of those, the share blocked.
    pub occluded_fraction: f64,
}

/// The methods compared, in order: the baseline first.
pub const METHODS: [Method; 3] = [Method::Sah, Method::Ordered, Method::Srdh];

/// Why a comparison could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CompareError {
    /// A bake failed.
    #[error(transparent)]
    Build(#[from] BuildError),
    /// A blob could not be encoded.
    #[error(transparent)]
    Blob(#[from] BlobWriteError),
    /// The render failed (a resolution too large for a picture, or trees
    /// that disagree: a bug).
    #[error(transparent)]
    Render(#[from] RenderError),
    /// A timing thread pool could not be made.
    #[error("cannot start the timing thread: {0}")]
    Threads(#[from] rayon::ThreadPoolBuildError),
}

/// Bake `scene` with each of [`METHODS`] (defaults but for `train_res`),
/// render `test_res`×`test_res` shadow rays through its SAH tree exactly as
/// `srdh rays` makes them, and trace them through every blob.
///
/// # Errors
/// See [`CompareError`].
pub fn compare(
    scene: &Scene,
    config: &CompareConfig,
    progress: &mut dyn Progress,
) -> Result<Comparison, CompareError> {
    let mut trees = Vec::new();
    let mut rows = Vec::new();
    let mut train_rays = 0;
    for method in METHODS {
        progress.stage(&format!("baking: {}", method.name()));
        let bake = BakeConfig {
            method,
            train_res: config.train_res,
            ..BakeConfig::default()
        };
        let start = Instant::now();
        let (bvh, times) = bake_timed(scene, &bake)?;
        let bake_s = start.elapsed().as_secs_f64();
        train_rays = train_rays.max(times.train_rays);
        rows.push(MethodRow {
            method,
            bake_s,
            bytes: encode_blob(bvh.view())?.len(),
            mrays_per_s: None,
            kept_sah_tree: times.top_kept.as_ref().is_some_and(|c| c.kept_sah_tree),
        });
        trees.push(bvh);
    }
    progress.stage("rendering the test rays");
    // The SAH bake is `srdh rays`' own tree, so these are its rays.
    let rays = shadow_rays_with_pixels(scene, &trees[0].view(), config.test_res, config.test_seed);
    let views: Vec<_> = trees.iter().map(|t| t.view()).collect();
    progress.stage("tracing the test rays through each blob");
    let picture = render(&views[0], &rays, &views)?;
    if config.timed_passes > 0 {
        progress.stage("timing (one thread, blobs in turn)");
        let mut times: Vec<Vec<Duration>> = vec![Vec::new(); views.len()];
        for _ in 0..config.timed_passes {
            for (view, t) in views.iter().zip(&mut times) {
                t.push(time_passes(view, &rays.rays, 1, 1)?.median_pass);
            }
        }
        for (row, mut t) in rows.iter_mut().zip(times) {
            t.sort();
            let s = t[t.len() / 2].as_secs_f64();
            row.mrays_per_s = Some(if s > 0.0 {
                rays.rays.len() as f64 / s / 1e6
            } else {
                0.0
            });
        }
    }
    let occluded_fraction = picture.trees[0].counts.occluded_fraction();
    Ok(Comparison {
        rows,
        test_rays: rays.rays.len(),
        render: picture,
        train_rays,
        occluded_fraction,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::count;
    use srdh_build::bake::bake;
    use srdh_build::raygen::shadow_rays;

    /// Each row's tree is the plain bake of its method, and its costs are
    /// what counting the `srdh rays` rays through that bake gives.
    #[test]
    fn rows_are_the_bakes_and_their_counts() {
        let scene = crate::procedural::city(2000, 3);
        let config = CompareConfig {
            train_res: 8,
            test_res: 24,
            timed_passes: 1,
            ..CompareConfig::default()
        };
        let c = compare(&scene, &config, &mut ()).unwrap();
        assert_eq!(c.rows.iter().map(|r| r.method).collect::<Vec<_>>(), METHODS);
        let sah = bake(
            &scene,
            &BakeConfig {
                method: Method::Sah,
                ..BakeConfig::default()
            },
        )
        .unwrap();
        let rays = shadow_rays(&scene, &sah.view(), 24, 0);
        assert_eq!(c.test_rays, rays.len());
        for (row, cost) in c.rows.iter().zip(&c.render.trees) {
            let bvh = bake(
                &scene,
                &BakeConfig {
                    method: row.method,
                    train_res: 8,
                    ..BakeConfig::default()
                },
            )
            .unwrap();
            assert_eq!(row.bytes, encode_blob(bvh.view()).unwrap().len());
            assert_eq!(cost.counts, count(&bvh.view(), &rays).0, "{:?}", row.method);
            assert!(row.mrays_per_s.is_some_and(|m| m > 0.0));
        }
        assert!(c.train_rays > 0 && c.occluded_fraction > 0.0);
    }
}
