//! How well the cost a bake optimises predicts the cost in use. A trained
//! bake minimises the box and triangle tests of its training rays; that
//! figure per training ray is the prediction. Beside it stands the
//! measurement: the tests per ray of a test render of the same setup, and
//! of each changed setup of the moves suite ([`cases`]), through the same
//! tree. Where the two part, the model is wrong, and the chart shows where.

use crate::bench::Progress;
use crate::moves::{cases, Trained, FIXED};
use serde::Serialize;
use srdh_build::bake::BakeConfig;
use srdh_build::error::{BuildError, ConfigError};
use srdh_build::raygen::shadow_rays;
use srdh_build::refit::{cost_per_ray, fixed_cost_per_ray};
use srdh_build::sah::build_sah;
use srdh_build::scene::Scene;
use srdh_core::Ray;

/// The methods of a prediction report, in order.
pub const PREDICT_METHODS: [&str; 4] = ["sah-best", "ordered", "srdh", "multi"];

/// The training sizes a prediction bakes at by default (N of N×N).
pub const DEFAULT_TRAIN_RESOLUTIONS: [u32; 4] = [4, 8, 16, 32];

/// What to run.
#[derive(Clone, Debug)]
pub struct PredictConfig {
    /// Resolutions N of the N×N training pre-renders; each is one bake per
    /// method.
    pub train_resolutions: Vec<u32>,
    /// Resolution of the test render of each setup.
    pub test_res: u32,
    /// Seed of the test renders.
    pub test_seed: u64,
    /// The bakes (`train_res` is not read: `train_resolutions` replaces it).
    pub bake: BakeConfig,
}

impl Default for PredictConfig {
    fn default() -> Self {
        PredictConfig {
            train_resolutions: DEFAULT_TRAIN_RESOLUTIONS.to_vec(),
            test_res: 64,
            test_seed: 0,
            bake: BakeConfig::default(),
        }
    }
}

/// One bake on one setup: what its training rays cost against what the
/// setup's test rays cost.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Point {
    /// One of [`PREDICT_METHODS`].
    pub method: String,
    /// N of the N×N training pre-render (per view, for `multi`).
    pub train_res: u32,
    /// The rays the bake was trained on.
    pub train_rays: usize,
    /// The setup tested: `unchanged` or a case of the moves suite.
    pub setup: String,
    /// Its test rays.
    pub test_rays: usize,
    /// Box plus triangle tests per training ray: what the bake minimised.
    /// For `sah-best`, the SAH tree under the fixed order cheapest on the
    /// training rays, at that cost (the SAH build itself optimises an
    /// area estimate of every ray, not these rays).
    pub predicted: f64,
    /// Box plus triangle tests per test ray through the same tree.
    pub measured: f64,
}

/// The worst over-prediction: the point whose test rays cost most over
/// what its training rays did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Worst {
    /// `measured / predicted`.
    pub ratio: f64,
    /// The point's method.
    pub method: String,
    /// Its training size.
    pub train_res: u32,
    /// Its setup.
    pub setup: String,
}

/// How well predictions match measurements over a set of points.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Fit {
    /// Points in the set.
    pub points: usize,
    /// [`r_squared`] of all of them: none when the measurements do not
    /// vary.
    pub r_squared: Option<f64>,
    /// [`r_squared`] of the `unchanged` setup's points alone.
    pub unchanged_r_squared: Option<f64>,
    /// The median `measured / predicted` (of an even count, the mean of
    /// the middle two).
    pub median_ratio: Option<f64>,
    /// The largest `measured / predicted`.
    pub worst: Option<Worst>,
}

impl Fit {
    /// The fit of `points`.
    #[must_use]
    pub fn of<'a>(points: impl IntoIterator<Item = &'a Point> + Clone) -> Fit {
        let pairs = |unchanged_only: bool| -> Vec<(f64, f64)> {
            points
                .clone()
                .into_iter()
                .filter(|p| !unchanged_only || p.setup == "unchanged")
                .map(|p| (p.predicted, p.measured))
                .collect()
        };
        let worst = points
            .clone()
            .into_iter()
            .max_by(|a, b| (a.measured / a.predicted).total_cmp(&(b.measured / b.predicted)))
            .map(|p| Worst {
                ratio: p.measured / p.predicted,
                method: p.method.clone(),
                train_res: p.train_res,
                setup: p.setup.clone(),
            });
        let all = pairs(false);
        let mut ratios: Vec<f64> = all.iter().map(|&(p, m)| m / p).collect();
        ratios.sort_by(f64::total_cmp);
        let middle = ratios.len() / 2;
        let median_ratio = match ratios.len() {
            0 => None,
            n if n % 2 == 1 => Some(ratios[middle]),
            _ => Some(0.5 * (ratios[middle - 1] + ratios[middle])),
        };
        Fit {
            points: all.len(),
            median_ratio,
            r_squared: r_squared(&all),
            unchanged_r_squared: r_squared(&pairs(true)),
            worst,
        }
    }
}

/// One method's fit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MethodFit {
    /// One of [`PREDICT_METHODS`].
    pub name: String,
    /// Over its points.
    pub fit: Fit,
}

/// Every method's fit of `points`, in [`PREDICT_METHODS`]' order.
fn method_fits(points: &[&Point]) -> Vec<MethodFit> {
    PREDICT_METHODS
        .iter()
        .map(|name| MethodFit {
            name: (*name).to_owned(),
            fit: Fit::of(points.iter().copied().filter(|p| p.method == *name)),
        })
        .collect()
}

/// One scene's points.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ScenePrediction {
    /// Scene name.
    pub scene: String,
    /// Triangles in the scene.
    pub triangles: usize,
    /// Every point: per training size, per method, per setup with test
    /// rays (a setup that makes none, or a training set of no rays, has
    /// nothing to predict).
    pub points: Vec<Point>,
    /// Over all its points.
    pub fit: Fit,
    /// Per method.
    pub methods: Vec<MethodFit>,
}

/// Several scenes, each fitted alone and all together.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PredictionReport {
    /// In the order given.
    pub scenes: Vec<ScenePrediction>,
    /// Over every scene's points (their spread of cost between scenes
    /// counts in the R² too).
    pub fit: Fit,
    /// Per method, over every scene.
    pub methods: Vec<MethodFit>,
}

impl PredictionReport {
    /// Collect `scenes` and fit them together.
    #[must_use]
    pub fn new(scenes: Vec<ScenePrediction>) -> PredictionReport {
        let all: Vec<&Point> = scenes.iter().flat_map(|s| &s.points).collect();
        PredictionReport {
            fit: Fit::of(all.iter().copied()),
            methods: method_fits(&all),
            scenes,
        }
    }
}

/// The coefficient of determination of `measured` against `predicted`
/// about the line measured = predicted (not about a fitted line): 1 −
/// Σ(measured − predicted)² / Σ(measured − mean measured)², each pair
/// `(predicted, measured)`. 1 is exact; 0 is no better than the mean;
/// below 0, worse. None for no pairs or measurements that do not vary.
#[must_use]
pub fn r_squared(pairs: &[(f64, f64)]) -> Option<f64> {
    if pairs.is_empty() {
        return None;
    }
    let mean = pairs.iter().map(|&(_, m)| m).sum::<f64>() / pairs.len() as f64;
    let total: f64 = pairs.iter().map(|&(_, m)| (m - mean).powi(2)).sum();
    let residual: f64 = pairs.iter().map(|&(p, m)| (m - p).powi(2)).sum();
    (total > 0.0).then(|| 1.0 - residual / total)
}

/// A bake's tests per ray of the rays given.
type Price<'a> = dyn Fn(&[Ray]) -> f64 + 'a;

/// One setup's test rays.
struct Setup {
    name: String,
    rays: Vec<Ray>,
}

/// Bake `scene` at each training size, with each method, and price each
/// bake on its training rays and on each setup's test rays.
///
/// # Errors
/// A failed build, or no training size.
pub fn run_prediction(
    scene: &Scene,
    scene_name: &str,
    config: &PredictConfig,
    progress: &mut dyn Progress,
) -> Result<ScenePrediction, BuildError> {
    if config.train_resolutions.is_empty() {
        return Err(ConfigError::NoTrainingSet {
            setting: "train_resolutions",
        }
        .into());
    }
    let bake = &config.bake;
    progress.stage("SAH build");
    let sah = build_sah(&scene.triangles, &bake.srdh.sah)?;
    progress.stage("test renders");
    // The suite's training-set cases change no setup: the sizes here are
    // the training sets.
    let setups: Vec<Setup> = cases(scene)
        .into_iter()
        .filter(|c| c.train_res.is_none())
        .map(|c| Setup {
            rays: shadow_rays(&c.scene, &sah.view(), config.test_res, config.test_seed),
            name: c.name,
        })
        .filter(|s| !s.rays.is_empty())
        .collect();
    let mut points = Vec::new();
    for &train_res in &config.train_resolutions {
        progress.stage(&format!("bakes at {train_res}×{train_res}"));
        let trained = Trained::new(scene, &sah, &BakeConfig { train_res, ..*bake })?;
        // sah-best: the fixed order the training rays find cheapest (the
        // first of equals).
        let mut best = (0, f64::INFINITY);
        for (i, &(_, kernel)) in FIXED.iter().enumerate() {
            let cost = fixed_cost_per_ray(&sah, kernel, &trained.rays);
            if cost < best.1 {
                best = (i, cost);
            }
        }
        let sah_kernel = FIXED[best.0].1;
        let methods: [(&str, &[Ray], &Price<'_>); 4] = [
            ("sah-best", &trained.rays, &|rays| {
                fixed_cost_per_ray(&sah, sah_kernel, rays)
            }),
            ("ordered", &trained.rays, &|rays| {
                cost_per_ray(&trained.ordered, rays)
            }),
            ("srdh", &trained.rays, &|rays| cost_per_ray(&trained.srdh, rays)),
            ("multi", &trained.multi_rays, &|rays| {
                cost_per_ray(&trained.multi, rays)
            }),
        ];
        for (method, train_rays, price) in methods {
            if train_rays.is_empty() {
                continue;
            }
            let predicted = price(train_rays);
            for setup in &setups {
                points.push(Point {
                    method: method.to_owned(),
                    train_res,
                    train_rays: train_rays.len(),
                    setup: setup.name.clone(),
                    test_rays: setup.rays.len(),
                    predicted,
                    measured: price(&setup.rays),
                });
            }
        }
    }
    let all: Vec<&Point> = points.iter().collect();
    Ok(ScenePrediction {
        scene: scene_name.to_owned(),
        triangles: scene.triangles.len(),
        fit: Fit::of(all.iter().copied()),
        methods: method_fits(&all),
        points,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::procedural::city;
    use srdh_build::allhits::AllHits;
    use srdh_build::bake::srdh_stage;

    /// R² about y = x on numbers worked by hand.
    #[test]
    fn r_squared_is_about_the_diagonal() {
        // Exact predictions.
        assert_eq!(r_squared(&[(1.0, 1.0), (2.0, 2.0), (3.0, 3.0)]), Some(1.0));
        // Measured 2, 4, 6 (mean 4, Σ(m − mean)² = 8) against predicted
        // 1, 2, 3 (Σ(m − p)² = 1 + 4 + 9 = 14): 1 − 14/8. A fitted line
        // would give 1 here; the diagonal does not.
        assert_eq!(
            r_squared(&[(1.0, 2.0), (2.0, 4.0), (3.0, 6.0)]),
            Some(1.0 - 14.0 / 8.0)
        );
        // Predicting the mean everywhere: 0.
        assert_eq!(r_squared(&[(2.0, 1.0), (2.0, 3.0)]), Some(0.0));
        // Residuals 0.5, −0.5 against a spread of 2 (Σ = 2): 1 − 0.5/2.
        assert_eq!(r_squared(&[(0.5, 1.0), (3.5, 3.0)]), Some(0.75));
        // Nothing varies, or nothing at all.
        assert_eq!(r_squared(&[(1.0, 5.0), (2.0, 5.0)]), None);
        assert_eq!(r_squared(&[]), None);
    }

    /// The worst over-prediction is the largest measured / predicted, and
    /// the unchanged R² counts the unchanged points alone.
    #[test]
    fn a_fit_names_its_worst_point() {
        let point = |setup: &str, predicted: f64, measured: f64| Point {
            method: "srdh".to_owned(),
            train_res: 8,
            train_rays: 10,
            setup: setup.to_owned(),
            test_rays: 10,
            predicted,
            measured,
        };
        let points = [
            point("unchanged", 10.0, 11.0),
            point("turn 90°", 10.0, 19.0),
            point("unchanged", 20.0, 19.0),
            point("walk 5%", 30.0, 15.0),
        ];
        let fit = Fit::of(&points);
        assert_eq!(fit.points, 4);
        let worst = fit.worst.as_ref().unwrap();
        assert_eq!((worst.ratio, worst.setup.as_str()), (1.9, "turn 90°"));
        // Ratios 1.1, 1.9, 0.95, 0.5: the middle two are 0.95 and 1.1.
        assert!((fit.median_ratio.unwrap() - 1.025).abs() < 1e-12, "{fit:?}");
        assert_eq!(Fit::of(&points[..3]).median_ratio, Some(1.1));
        assert_eq!(Fit::of(&points[..0]).median_ratio, None);
        // Unchanged: measured 11, 19 (mean 15, Σ = 32), residuals 1, −1.
        assert_eq!(fit.unchanged_r_squared, Some(1.0 - 2.0 / 32.0));
        let pairs: Vec<(f64, f64)> = points.iter().map(|p| (p.predicted, p.measured)).collect();
        assert_eq!(fit.r_squared, r_squared(&pairs));
    }

    /// The prediction is the cost the bake weighed: for srdh, the training
    /// cost its stage kept (at unit costs, tests per training ray); every
    /// measurement is the tree's tests on that setup's test render; a run
    /// repeats exactly.
    #[test]
    fn the_prediction_is_the_bakes_own_training_cost_and_a_run_repeats() {
        let scene = city(2500, 3);
        let config = PredictConfig {
            train_resolutions: vec![4, 8],
            test_res: 16,
            ..PredictConfig::default()
        };
        let report = run_prediction(&scene, "city", &config, &mut ()).unwrap();
        assert_eq!(report, run_prediction(&scene, "city", &config, &mut ()).unwrap());
        let sah = build_sah(&scene.triangles, &config.bake.srdh.sah).unwrap();
        for &train_res in &config.train_resolutions {
            let bake = BakeConfig {
                train_res,
                ..config.bake
            };
            let rays = shadow_rays(&scene, &sah.view(), train_res, bake.train_seed);
            let hits = AllHits::trace(&sah, &rays);
            let (_, choice) = srdh_stage(&scene.triangles, &sah, &rays, &hits, &bake).unwrap();
            let (restructured, sah_tree) = choice.against_sah_tree.unwrap();
            let srdh: Vec<&Point> = report
                .points
                .iter()
                .filter(|p| p.method == "srdh" && p.train_res == train_res)
                .collect();
            assert!(!srdh.is_empty());
            for p in &srdh {
                assert_eq!(p.train_rays, rays.len());
                let kept = restructured.min(sah_tree) / rays.len() as f64;
                assert!((p.predicted - kept).abs() <= 1e-12 * kept, "{p:?} against {kept}");
            }
        }
        let unchanged = shadow_rays(&scene, &sah.view(), config.test_res, config.test_seed);
        let mut seen = std::collections::BTreeSet::new();
        for p in &report.points {
            seen.insert((p.method.as_str(), p.train_res));
            assert!(
                p.test_rays > 0 && p.predicted >= 1.0 && p.measured >= 1.0,
                "{p:?}"
            );
            if p.setup == "unchanged" {
                assert_eq!(p.test_rays, unchanged.len());
            }
            // multi trains on several views of the same size.
            let single = report
                .points
                .iter()
                .find(|q| q.method == "srdh" && q.train_res == p.train_res)
                .unwrap();
            if p.method == "multi" {
                assert!(p.train_rays > single.train_rays, "{p:?}");
            } else {
                assert_eq!(p.train_rays, single.train_rays, "{p:?}");
            }
        }
        assert_eq!(seen.len(), PREDICT_METHODS.len() * config.train_resolutions.len());
        assert_eq!(report.fit, Fit::of(&report.points));
        let names: Vec<&str> = report.methods.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, PREDICT_METHODS);
        let total: usize = report.methods.iter().map(|m| m.fit.points).sum();
        assert_eq!(total, report.points.len());
        let both = PredictionReport::new(vec![report.clone(), report.clone()]);
        assert_eq!(both.fit.points, 2 * report.points.len());
        let none = PredictConfig {
            train_resolutions: Vec::new(),
            ..config
        };
        assert!(run_prediction(&scene, "city", &none, &mut ()).is_err());
    }
}
