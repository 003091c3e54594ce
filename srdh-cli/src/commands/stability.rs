//! `srdh stability`

use super::bench::Spinner;
use crate::output::outln;
use srdh_build::bake::BakeConfig;
use srdh_build::scene::Scene;
use srdh_build::srdh::SrdhConfig;
use srdh_eval::moves::{multi_views, run_moves, MovesConfig, MovesReport};
use srdh_eval::predict::{run_prediction, Fit, PredictConfig, PredictionReport};
use srdh_eval::stability::{run_stability, StabilityReport};
use std::path::PathBuf;

/// The trained methods across training sets of several sizes: their cost
/// against the cheapest fixed-order SAH baseline per set, mean and spread.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    scene: super::SceneArg,
    /// With `--predict`, more scene descriptions (`scene.toml`): one table,
    /// JSON and chart over every scene.
    #[arg(value_name = "MORE_SCENES", requires = "predict")]
    more_scenes: Vec<PathBuf>,
    /// Resolutions N of the N×N training pre-renders, comma-separated; each
    /// samples other pixels, so each is another training set [default:
    /// 12,14,15,16,17,18,20; with `--predict`, 4,8,16,32].
    #[arg(long, value_delimiter = ',', num_args = 1.., value_parser = super::resolution())]
    train_res: Option<Vec<u32>>,
    /// Instead of training sets, the setups a blob meets in use: the camera
    /// walked 5/20/50% to its target, turned 30/90/180° about its up axis
    /// and raised; each light moved 5% and 20% of the scene's diagonal
    /// towards the scene's centre; the first light removed (of several); a
    /// light added half-way from the eye to the first light; training sets
    /// of 1×1, 2×2 and 4×4. Methods, baked for the original setup at 16×16:
    /// sah-best, ordered, srdh; refit (srdh's tree with kernels and leaf
    /// orders re-chosen on a 16×16 pre-render of the changed setup); select
    /// (of srdh refitted, SAH refitted and the SAH tree under each fixed
    /// order, the cheapest on a 32×32 render, which shares no pixel with
    /// the first nor with the test render); multi (srdh baked on the union
    /// of 16×16 pre-renders of the original camera, turned ±45° and ±135°
    /// and walked 35% to its target: views no case tests; no refit); auto
    /// (what `srdh bake --method auto` keeps, its ladder up to 16×16). Each
    /// cost is divided by the best fixed SAH order's on a 64×64 render of
    /// the changed setup (`--test-res`).
    #[arg(long, conflicts_with_all = ["train_res", "test_rays"])]
    moves: bool,
    /// Instead of training sets, how well a bake's cost predicts its cost in
    /// use: per training size (`--train-res`) and method (sah-best under
    /// the fixed order cheapest on the training rays, ordered, srdh,
    /// multi as with `--moves`), the tests per training ray (what the bake
    /// minimised) against the tests per test ray of a 64×64 render
    /// (`--test-res`) of the unchanged setup and of each moved setup of
    /// `--moves`; with R² about measured = predicted and the worst
    /// measured/predicted, per scene and method and over all scenes.
    #[arg(long, conflicts_with_all = ["moves", "test_rays"])]
    predict: bool,
    /// Also draw each method's cost per training set, by its training rays, as an SVG here
    /// (with `--moves`: each method's ratio per case, with lines at 1.0 and 1.02; with
    /// `--predict`: measured against predicted cost, every scene on one chart).
    #[arg(long, value_name = "SVG")]
    chart: Option<PathBuf>,
    #[command(flatten)]
    report: super::ReportArgs,
    #[command(flatten)]
    eval: super::EvalArgs,
}

/// The training sizes of a sweep without `--train-res`.
const DEFAULT_TRAIN_RES: [u32; 7] = [12, 14, 15, 16, 17, 18, 20];

pub fn run(args: &Args) -> anyhow::Result<()> {
    let more: Vec<super::SceneArg> = args
        .more_scenes
        .iter()
        .map(|path| super::SceneArg {
            scene: Some(path.clone()),
            procedural: None,
        })
        .collect();
    let mut inputs = args.scene.files()?;
    for scene in &more {
        inputs.extend(scene.files()?);
    }
    inputs.extend(args.eval.test_rays.iter().cloned());
    args.report.check(args.chart.as_deref(), &inputs)?;
    if args.predict {
        let scenes: Vec<&super::SceneArg> = std::iter::once(&args.scene).chain(&more).collect();
        return run_prediction_suite(args, &scenes);
    }
    let scene = args.scene.load()?;
    let name = args.scene.name();
    let train_res = args.train_res.as_deref().unwrap_or(&DEFAULT_TRAIN_RES);
    for &res in train_res {
        super::check_render("--train-res", res, scene.lights.len())?;
    }
    if args.moves {
        return run_moves_suite(args, &scene, &name);
    }
    let config = args.eval.config(scene.lights.len())?;
    let report = run_stability(&scene, &name, &config, train_res, &mut Spinner::new())?;
    print_report(&report)?;
    args.report.write(
        &report,
        args.chart.as_deref(),
        super::chart::write_stability_chart,
    )?;
    Ok(())
}

fn print_report(report: &StabilityReport) -> anyhow::Result<()> {
    outln!(
        "{}: {} triangles; {} test rays; cost against {} ({:.2} tests per ray), the cheapest fixed-order SAH baseline",
        report.scene, report.triangles, report.test_rays, report.baseline, report.baseline_cost_per_ray
    );
    let width = "training rays".len();
    let mut header = format!("{:<width$}", "method");
    let mut rays = format!("{:<width$}", "training rays");
    for set in &report.training_sets {
        let size = format!("{0}×{0}", set.train_res);
        header.push_str(&format!(" {size:>8}"));
        rays.push_str(&format!(" {:>8}", set.train_rays));
    }
    outln!("{header} {:>8} {:>15}", "mean", "spread (points)");
    outln!("{rays}");
    for m in &report.methods {
        let mut line = format!("{:<width$}", m.name);
        for v in &m.vs_best_percent {
            line.push_str(&format!(" {v:>+7.1}%"));
        }
        outln!(
            "{line} {:>+7.1}% {:>15.1}",
            m.mean_vs_best_percent,
            m.spread_points
        );
    }
    outln!("cost = box tests + triangle tests per test ray; negative is better");
    Ok(())
}

/// The bakes' configuration from the build options, at the bake's default
/// training size.
fn bake_config(args: &Args) -> anyhow::Result<BakeConfig> {
    Ok(BakeConfig {
        srdh: args.eval.build.apply(SrdhConfig::DEFAULT)?,
        kernel_passes: args.eval.kernel_passes,
        ..BakeConfig::default()
    })
}

/// Check that the test renders of the moves suite's setups fit a ray set:
/// a light added makes one more ray per pixel.
fn check_test_res(test_res: u32, scene: &Scene) -> anyhow::Result<()> {
    super::check_render("--test-res", test_res, scene.lights.len() + 1)
}

/// `srdh stability --moves`.
fn run_moves_suite(args: &Args, scene: &Scene, name: &str) -> anyhow::Result<()> {
    let test_res = args.eval.test_res.unwrap_or(MovesConfig::default().test_res);
    check_test_res(test_res, scene)?;
    let config = MovesConfig {
        test_res,
        bake: bake_config(args)?,
        ..MovesConfig::default()
    };
    let report = run_moves(scene, name, &config, &mut Spinner::new())?;
    print_moves(&report, &config)?;
    args.report
        .write(&report, args.chart.as_deref(), super::chart::write_moves_chart)?;
    Ok(())
}

fn print_moves(report: &MovesReport, config: &MovesConfig) -> anyhow::Result<()> {
    outln!(
        "{}: {} triangles; per changed setup, cost per test ray ({2}×{2} render) over the best fixed SAH order's; below 1 is better",
        report.scene,
        report.triangles,
        config.test_res
    );
    let width = report
        .cases
        .iter()
        .map(|c| c.case.chars().count())
        .max()
        .unwrap_or(4)
        .max(4);
    let mut header = format!("{:<width$} {:>10} {:>9}", "case", "test rays", "best");
    for m in srdh_eval::moves::METHODS {
        header.push_str(&format!(" {m:>8}"));
    }
    outln!("{header}  select kept (ms)");
    for c in &report.cases {
        let mut line = format!(
            "{:<width$} {:>10} {:>9}",
            c.case,
            c.test_rays,
            c.best_fixed.name.trim_start_matches("sah-")
        );
        for m in &c.methods {
            line.push_str(&format!(" {:>8.3}", m.ratio));
        }
        outln!("{line}  {} ({:.1} ms)", c.selected, c.select_ms);
    }
    let worst = |name: &str| {
        report
            .cases
            .iter()
            .filter(|c| c.test_rays > 0)
            .flat_map(|c| c.methods.iter().filter(|m| m.name == name))
            .map(|m| m.ratio)
            .fold(0.0_f64, f64::max)
    };
    outln!(
        "worst case: srdh {:.3}, refit {:.3}, select {:.3}, multi {:.3}, auto {:.3}; select's time includes its {pre}×{pre} pre-render and {choose}×{choose} choosing render",
        worst("srdh"),
        worst("refit"),
        worst("select"),
        worst("multi"),
        worst("auto"),
        pre = config.refit_res,
        choose = config.refit_res * 2
    );
    outln!("multi trained on: {}", report.multi_views.join(", "));
    Ok(())
}

/// `srdh stability --predict`: each scene in turn, loaded only while it
/// runs.
fn run_prediction_suite(args: &Args, scenes: &[&super::SceneArg]) -> anyhow::Result<()> {
    let defaults = PredictConfig::default();
    let config = PredictConfig {
        train_resolutions: args.train_res.clone().unwrap_or(defaults.train_resolutions),
        test_res: args.eval.test_res.unwrap_or(defaults.test_res),
        bake: bake_config(args)?,
        ..defaults
    };
    let mut results = Vec::with_capacity(scenes.len());
    for arg in scenes {
        let scene = arg.load()?;
        check_test_res(config.test_res, &scene)?;
        // multi renders every one of its views at each training size.
        let views = multi_views(scene.camera).len();
        for &res in &config.train_resolutions {
            super::check_render("--train-res", res, scene.lights.len() * views)?;
        }
        results.push(run_prediction(&scene, &arg.name(), &config, &mut Spinner::new())?);
    }
    let report = PredictionReport::new(results);
    print_prediction(&report, &config)?;
    args.report.write(
        &report,
        args.chart.as_deref(),
        super::chart::write_prediction_chart,
    )?;
    Ok(())
}

/// One row of the prediction table.
fn fit_row(scene: &str, method: &str, fit: &Fit) -> String {
    let r2 = |v: Option<f64>| v.map_or_else(|| "-".to_owned(), |v| format!("{v:.3}"));
    let worst = fit.worst.as_ref().map_or_else(String::new, |w| {
        format!("{:.3} ({} {2}×{2}, {3})", w.ratio, w.method, w.train_res, w.setup)
    });
    format!(
        "{scene:<14} {method:<8} {:>6} {:>8} {:>9} {:>7}  {worst}",
        fit.points,
        r2(fit.r_squared),
        r2(fit.unchanged_r_squared),
        fit.median_ratio
            .map_or_else(|| "-".to_owned(), |v| format!("{v:.3}"))
    )
}

fn print_prediction(report: &PredictionReport, config: &PredictConfig) -> anyhow::Result<()> {
    let sizes: Vec<String> = config
        .train_resolutions
        .iter()
        .map(|r| format!("{r}×{r}"))
        .collect();
    outln!(
        "predicted: tests per training ray ({} training); measured: tests per test ray ({1}×{1} renders of the unchanged and each moved setup)",
        sizes.join(", "),
        config.test_res
    );
    outln!(
        "R²: of measured against predicted, about measured = predicted (all points; the unchanged setup's); median and worst: of measured/predicted"
    );
    outln!(
        "{:<14} {:<8} {:>6} {:>8} {:>9} {:>7}  worst (method, training, setup)",
        "scene",
        "method",
        "points",
        "R²",
        "unchanged",
        "median"
    );
    for s in &report.scenes {
        for m in &s.methods {
            outln!("{}", fit_row(&s.scene, &m.name, &m.fit));
        }
        outln!("{}", fit_row(&s.scene, "all", &s.fit));
    }
    if report.scenes.len() > 1 {
        for m in &report.methods {
            outln!("{}", fit_row("all scenes", &m.name, &m.fit));
        }
        outln!("{}", fit_row("all scenes", "all", &report.fit));
    }
    Ok(())
}
