//! `srdh stability`

use super::bench::Spinner;
use crate::output::outln;
use srdh_build::bake::BakeConfig;
use srdh_build::moves::{run_moves, MovesConfig, MovesReport};
use srdh_build::srdh::KernelSet;
use srdh_build::stability::{run_stability, StabilityReport};
use std::path::PathBuf;

/// The trained methods across training sets of several sizes: their cost
/// against the cheapest fixed-order SAH baseline per set, mean and spread.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    scene: super::SceneArg,
    /// Resolutions N of the N×N training pre-renders, comma-separated; each
    /// samples other pixels, so each is another training set.
    #[arg(
        long,
        value_delimiter = ',',
        num_args = 1..,
        default_values_t = [12, 14, 15, 16, 17, 18, 20],
        value_parser = super::resolution()
    )]
    train_res: Vec<u32>,
    /// Instead of training sets, the setups a blob meets in use: the camera
    /// walked 5/20/50% to its target, turned 30/90/180° about its up axis
    /// and raised; each light moved 5% and 20% of the scene's diagonal
    /// towards the scene's centre; the first light removed (of several); a
    /// light added half-way from the eye to the first light; training sets
    /// of 1×1, 2×2 and 4×4. Methods, baked for the original setup at 16×16:
    /// sah-best, ordered, srdh; refit (srdh's tree with kernels and leaf
    /// orders re-chosen on a 16×16 pre-render of the changed setup); select
    /// (of srdh refitted, SAH refitted and the SAH tree under each fixed
    /// order, the cheapest on a second 16×16 grid of pixels, the odd rows
    /// and columns of a 32×32 render, which shares no pixel with the
    /// first). Each cost is divided by the best fixed SAH order's on a
    /// 64×64 render of the changed setup (`--test-res`).
    #[arg(long, conflicts_with_all = ["train_res", "test_rays"])]
    moves: bool,
    /// Also draw each method's cost per training set, by its training rays, as an SVG here
    /// (with `--moves`: each method's ratio per case, with lines at 1.0 and 1.02).
    #[arg(long, value_name = "SVG")]
    chart: Option<PathBuf>,
    /// Also write the report as JSON here (a file is replaced atomically,
    /// a symbolic link's target is, a character device or FIFO is written
    /// into; never an input).
    #[arg(long)]
    json: Option<PathBuf>,
    #[command(flatten)]
    eval: super::EvalArgs,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let mut inputs = args.scene.files()?;
    inputs.extend(args.eval.test_rays.iter().cloned());
    for path in args.json.iter().chain(&args.chart) {
        super::check_output(path, &inputs.iter().map(PathBuf::as_path).collect::<Vec<_>>())?;
    }
    let scene = args.scene.load()?;
    let name = args.scene.name();
    for &res in &args.train_res {
        super::check_render("--train-res", res, scene.lights.len())?;
    }
    if args.moves {
        return run_moves_suite(args, &scene, &name);
    }
    let config = args.eval.config(scene.lights.len())?;
    let report = run_stability(&scene, &name, &config, &args.train_res, &mut Spinner::new())?;
    print_report(&report)?;
    if let Some(path) = &args.json {
        super::write_json(path, &report)?;
    }
    if let Some(path) = &args.chart {
        super::chart::write_stability_chart(&report, path)?;
    }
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

/// `srdh stability --moves`.
fn run_moves_suite(args: &Args, scene: &srdh_build::scene::Scene, name: &str) -> anyhow::Result<()> {
    let test_res = args.eval.test_res.unwrap_or(MovesConfig::default().test_res);
    // A light added makes one more ray per pixel.
    super::check_render("--test-res", test_res, scene.lights.len() + 1)?;
    let config = MovesConfig {
        test_res,
        bake: BakeConfig {
            srdh: args.eval.build.srdh_config(KernelSet::All)?,
            kernel_passes: args.eval.kernel_passes,
            ..BakeConfig::default()
        },
        ..MovesConfig::default()
    };
    let report = run_moves(scene, name, &config, &mut Spinner::new())?;
    print_moves(&report, &config)?;
    if let Some(path) = &args.json {
        super::write_json(path, &report)?;
    }
    if let Some(path) = &args.chart {
        super::chart::write_moves_chart(&report, path)?;
    }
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
    for m in srdh_build::moves::METHODS {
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
        "worst case: srdh {:.3}, refit {:.3}, select {:.3}; select's time includes both {}×{} pre-renders",
        worst("srdh"),
        worst("refit"),
        worst("select"),
        config.refit_res,
        config.refit_res
    );
    Ok(())
}
