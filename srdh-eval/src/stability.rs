//! How much a method's gain depends on the draw of its training set: the
//! comparison of [`run_bench`] repeated with pre-renders of several sizes,
//! each a different sample of pixels, against the same test rays. A single
//! 16×16 set can land far from its neighbours (docs/results.md, "Stability
//! across training sets"), so a claim about a
//! method is a claim about the mean and the spread of such sets.

use crate::bench::{run_bench, BenchConfig, BenchError, Progress, Spread};
use serde::Serialize;
use srdh_build::error::{BuildError, ConfigError};
use srdh_build::scene::Scene;

/// The methods whose cost depends on the training set.
pub const TRAINED_METHODS: [&str; 3] = ["ordered", "srdh-lr", "srdh-all"];

/// One training set of a sweep.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct TrainingSet {
    /// Resolution N of its N×N pre-render.
    pub train_res: u32,
    /// The shadow rays it made.
    pub train_rays: usize,
}

/// One trained method across the sweep's training sets.
#[derive(Clone, Debug, Serialize)]
pub struct MethodSpread {
    /// `ordered`, `srdh-lr` or `srdh-all`.
    pub name: String,
    /// Box plus triangle tests per test ray, per training set.
    pub cost_per_ray: Vec<f64>,
    /// Per training set, the cost against the cheapest fixed-order SAH
    /// baseline, in percent (negative is better).
    pub vs_best_percent: Vec<f64>,
    /// The mean of `vs_best_percent`.
    pub mean_vs_best_percent: f64,
    /// Its largest minus its smallest entry, in percentage points.
    pub spread_points: f64,
}

/// The whole sweep.
#[derive(Clone, Debug, Serialize)]
pub struct StabilityReport {
    /// Scene name.
    pub scene: String,
    /// Triangles in the scene.
    pub triangles: usize,
    /// Test rays.
    pub test_rays: usize,
    /// The cheapest fixed-order SAH baseline. The SAH tree and the test rays
    /// do not depend on the training set, so neither does it.
    pub baseline: String,
    /// Its box plus triangle tests per test ray.
    pub baseline_cost_per_ray: f64,
    /// The training sets, in the order given.
    pub training_sets: Vec<TrainingSet>,
    /// [`TRAINED_METHODS`], in that order.
    pub methods: Vec<MethodSpread>,
}

/// Names the running training set before each stage.
struct Prefixed<'p> {
    inner: &'p mut dyn Progress,
    prefix: String,
}

impl Progress for Prefixed<'_> {
    fn stage(&mut self, name: &str) {
        self.inner.stage(&format!("{}: {name}", self.prefix));
    }
}

/// Run [`run_bench`] once per resolution of `train_resolutions` (without
/// timing or the perfect-information bounds, which the training set does
/// not change) and collect the trained methods' costs. `config.train_res`
/// is ignored.
///
/// # Errors
/// No resolution to train at, or what [`run_bench`] reports for any of the
/// training sets.
pub fn run_stability(
    scene: &Scene,
    scene_name: &str,
    config: &BenchConfig,
    train_resolutions: &[u32],
    progress: &mut dyn Progress,
) -> Result<StabilityReport, BenchError> {
    if train_resolutions.is_empty() {
        return Err(BenchError::Build(BuildError::InvalidConfig(
            ConfigError::NoTrainingSet {
                setting: "train_resolutions",
            },
        )));
    }
    let mut training_sets = Vec::with_capacity(train_resolutions.len());
    let mut costs: Vec<Vec<f64>> = vec![Vec::new(); TRAINED_METHODS.len()];
    let mut baseline: Option<(String, f64)> = None;
    let mut test_rays = 0;
    for &train_res in train_resolutions {
        let run = BenchConfig {
            train_res,
            timed_passes: 0,
            perfect: false,
            stage_rounds: 1,
            ..config.clone()
        };
        let mut prefixed = Prefixed {
            inner: &mut *progress,
            prefix: format!("{train_res}×{train_res}"),
        };
        let report = run_bench(scene, scene_name, &run, &mut prefixed)?;
        test_rays = report.test_rays;
        if baseline.is_none() {
            baseline = report.best_fixed_sah().map(|m| (m.name.clone(), m.cost_per_ray));
        }
        training_sets.push(TrainingSet {
            train_res,
            train_rays: report.train_rays,
        });
        for (name, row) in TRAINED_METHODS.iter().zip(&mut costs) {
            row.push(report.method(name).map_or(f64::NAN, |m| m.cost_per_ray));
        }
    }
    let (baseline, baseline_cost_per_ray) = baseline.unwrap_or_else(|| (String::new(), f64::NAN));
    let methods = TRAINED_METHODS
        .iter()
        .zip(costs)
        .map(|(name, cost_per_ray)| {
            let vs_best_percent: Vec<f64> = cost_per_ray
                .iter()
                .map(|c| 100.0 * (c / baseline_cost_per_ray - 1.0))
                .collect();
            let range = Spread::of(&vs_best_percent);
            MethodSpread {
                name: (*name).to_owned(),
                mean_vs_best_percent: vs_best_percent.iter().sum::<f64>() / vs_best_percent.len() as f64,
                spread_points: range.max - range.min,
                vs_best_percent,
                cost_per_ray,
            }
        })
        .collect();
    Ok(StabilityReport {
        scene: scene_name.to_owned(),
        triangles: scene.triangles.len(),
        test_rays,
        baseline,
        baseline_cost_per_ray,
        training_sets,
        methods,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::run_bench;
    use crate::procedural::city;

    #[test]
    fn each_training_set_is_the_bench_of_that_size_and_the_summary_is_theirs() {
        let scene = city(3000, 1);
        let config = BenchConfig {
            test_res: 24,
            timed_passes: 0,
            perfect: false,
            ..BenchConfig::default()
        };
        let sizes = [4, 6, 8];
        let report = run_stability(&scene, "city", &config, &sizes, &mut ()).unwrap();
        assert_eq!(report.training_sets.len(), 3);
        assert_eq!(report.methods.len(), TRAINED_METHODS.len());
        for (i, &train_res) in sizes.iter().enumerate() {
            let alone = run_bench(
                &scene,
                "city",
                &BenchConfig {
                    train_res,
                    ..config.clone()
                },
                &mut (),
            )
            .unwrap();
            assert_eq!(report.training_sets[i].train_rays, alone.train_rays);
            let best = alone.best_fixed_sah().unwrap();
            assert_eq!(report.baseline, best.name);
            assert_eq!(report.baseline_cost_per_ray, best.cost_per_ray);
            for m in &report.methods {
                let cost = alone.method(&m.name).unwrap().cost_per_ray;
                assert_eq!(m.cost_per_ray[i], cost, "{} at {train_res}", m.name);
                let vs = 100.0 * (cost / best.cost_per_ray - 1.0);
                assert!((m.vs_best_percent[i] - vs).abs() < 1e-9);
            }
        }
        for m in &report.methods {
            let v = &m.vs_best_percent;
            let mean = v.iter().sum::<f64>() / 3.0;
            assert!((m.mean_vs_best_percent - mean).abs() < 1e-9);
            let (lo, hi) = (
                v.iter().copied().fold(f64::MAX, f64::min),
                v.iter().copied().fold(f64::MIN, f64::max),
            );
            assert!((m.spread_points - (hi - lo)).abs() < 1e-9);
        }
        assert!(run_stability(&scene, "city", &config, &[], &mut ()).is_err());
        // Different pixel samples make different training sets.
        let rays: Vec<usize> = report.training_sets.iter().map(|t| t.train_rays).collect();
        assert!(rays.windows(2).all(|w| w[0] < w[1]), "{rays:?}");
    }
}
