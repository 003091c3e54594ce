//! `srdh stability`

use super::bench::Spinner;
use crate::output::outln;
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
    /// Also draw each method's cost per training set, by its training rays, as an SVG here.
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
