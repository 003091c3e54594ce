//! `srdh bench`

use crate::output::outln;
use indicatif::{ProgressBar, ProgressStyle};
use srdh_eval::bench::{run_bench, BenchConfig, BenchReport, Progress, SrdhKept};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Compare every method on a scene: train on a small pre-render, test on a
/// larger one.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    scene: super::SceneArg,
    /// Resolution N of the N×N training pre-render.
    #[arg(long, default_value_t = 16, value_parser = super::resolution())]
    train_res: u32,
    /// Train on this ray file instead of a pre-render, e.g. a renderer's own
    /// representative shadow rays.
    #[arg(long, value_name = "RAYS", conflicts_with = "train_res")]
    train_rays: Option<PathBuf>,
    /// Timed passes per method (median reported).
    #[arg(long, default_value_t = 5)]
    passes: usize,
    /// Skip `srdh-perfect`, `ordered-perfect` and `oracle-sah` (the slow bounds).
    #[arg(long)]
    no_perfect: bool,
    /// Time the SAH build, training render, all-hits trace and SRDH stage this
    /// many rounds, one after another, and report the median and range of
    /// their ratios to the SAH build, each taken within a round.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=1000))]
    stage_rounds: u32,
    /// Also draw cost per ray against preprocessing time, per method, as an SVG here.
    #[arg(long, value_name = "SVG")]
    chart: Option<PathBuf>,
    #[command(flatten)]
    report: super::ReportArgs,
    #[command(flatten)]
    eval: super::EvalArgs,
}

/// A spinner on stderr naming the running stage (hidden when stderr is not a
/// terminal).
pub struct Spinner(ProgressBar);

impl Spinner {
    pub fn new() -> Spinner {
        let bar = ProgressBar::new_spinner();
        bar.set_style(
            ProgressStyle::with_template("{spinner} {elapsed:>4} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        bar.enable_steady_tick(Duration::from_millis(120));
        Spinner(bar)
    }
}

impl Progress for Spinner {
    fn stage(&mut self, name: &str) {
        self.0.set_message(name.to_owned());
    }
}

impl Drop for Spinner {
    fn drop(&mut self) {
        self.0.finish_and_clear();
    }
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let mut inputs = args.scene.files()?;
    if let Some(path) = &args.train_rays {
        super::check_input(path)?;
    }
    inputs.extend(args.eval.test_rays.iter().chain(&args.train_rays).cloned());
    args.report.check(args.chart.as_deref(), &inputs)?;
    let scene = args.scene.load()?;
    let name = args.scene.name();
    let train_rays = match &args.train_rays {
        Some(path) => Some(srdh_build::rayfile::read_rays(path)?),
        None => {
            super::check_render("--train-res", args.train_res, scene.lights.len())?;
            None
        }
    };
    let config = BenchConfig {
        train_res: args.train_res,
        train_rays,
        timed_passes: args.passes,
        perfect: !args.no_perfect,
        stage_rounds: args.stage_rounds as usize,
        ..args.eval.config(scene.lights.len())?
    };
    let report = run_bench(&scene, &name, &config, &mut Spinner::new())?;
    let trained_on = match &args.train_rays {
        Some(path) => TrainedOn::File(path),
        None => TrainedOn::PreRender(args.train_res),
    };
    print_report(&report, &trained_on)?;
    args.report
        .write(&report, args.chart.as_deref(), super::chart::write_chart)?;
    Ok(())
}

/// The scene's name: its directory's name for `…/NAME/scene.toml`, else the
/// file stem.
pub fn scene_name(path: &Path) -> String {
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned());
    match (stem.as_deref(), path.parent().and_then(Path::file_name)) {
        (Some("scene"), Some(dir)) => dir.to_string_lossy().into_owned(),
        (Some(stem), _) => stem.to_owned(),
        _ => "scene".to_owned(),
    }
}

/// Where the training rays came from, for [`print_report`].
pub enum TrainedOn<'a> {
    /// An N×N pre-render.
    PreRender(u32),
    /// A ray file (`--train-rays`).
    File(&'a Path),
}

impl std::fmt::Display for TrainedOn<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TrainedOn::PreRender(n) => write!(f, "{n}×{n} pre-render"),
            TrainedOn::File(path) => write!(f, "from {}", path.display()),
        }
    }
}

/// The comparison table.
pub fn print_report(report: &BenchReport, trained_on: &TrainedOn<'_>) -> anyhow::Result<()> {
    outln!(
        "{}: {} triangles; {} test rays, {:.1}% occluded; trained on {} rays ({trained_on})",
        report.scene,
        report.triangles,
        report.test_rays,
        100.0 * report.occluded_fraction,
        report.train_rays
    );
    let best = report.best_fixed_sah().map_or(f64::NAN, |m| m.cost_per_ray);
    // As wide as the longest method name (`ordered-perfect`), so columns align.
    let width = report
        .methods
        .iter()
        .map(|m| m.name.len())
        .max()
        .unwrap_or(0)
        .max("method".len());
    outln!(
        "{:<width$} {:>9} {:>9} {:>9} {:>10} {:>9} {:>8} {:>8} {:>10}",
        "method",
        "nodes/ray",
        "tris/ray",
        "cost/ray",
        "vs best",
        "wide/ray",
        "Mrays/s",
        "build s",
        "bytes"
    );
    for m in &report.methods {
        outln!(
            "{:<width$} {:>9.2} {:>9.2} {:>9.2} {:>+9.1}% {:>9} {:>8} {:>8.3} {:>10}",
            m.name,
            m.nodes_per_ray,
            m.tris_per_ray,
            m.cost_per_ray,
            100.0 * (m.cost_per_ray / best - 1.0),
            m.wide_nodes_per_ray.map_or("-".to_owned(), |v| format!("{v:.2}")),
            m.mrays_per_s.map_or("-".to_owned(), |v| format!("{v:.2}")),
            m.build_s,
            m.bytes.map_or("-".to_owned(), |b| b.to_string()),
        );
    }
    let s = &report.stages;
    let all = s.sah_s + s.train_rays_s + s.all_hits_s + s.srdh_all_s;
    let training = match trained_on {
        TrainedOn::PreRender(_) => format!("training render {:.3} s", s.train_rays_s),
        TrainedOn::File(_) => "training rays given".to_owned(),
    };
    outln!(
        "stages: SAH {:.3} s, {training}, all-hits {:.3} s, SRDH(all) {:.3} s = {:.2}× SAH; all preprocessing {:.3} s = {:.2}× SAH",
        s.sah_s,
        s.all_hits_s,
        s.srdh_all_s,
        s.srdh_all_s / s.sah_s,
        all,
        all / s.sah_s
    );
    let ratios = &report.stage_ratios;
    if ratios.rounds > 1 {
        let (stage, all) = (&ratios.srdh_stage, &ratios.all_preprocessing);
        outln!(
            "over {} rounds, median (range): SRDH(all) stage {:.2}× ({:.2}–{:.2}×) SAH; all preprocessing {:.2}× ({:.2}–{:.2}×) SAH",
            ratios.rounds, stage.median, stage.min, stage.max, all.median, all.min, all.max
        );
    }
    let kept = &report.kept;
    let (lr, all, perfect_kept) = (&kept.srdh_lr, &kept.srdh_all, kept.srdh_perfect.as_ref());
    let axis = |k: &SrdhKept| k.kernel_axes.unwrap_or("split");
    outln!(
        "hit exponent kept: srdh-lr {}, srdh-all {} ({} axis){}",
        lr.hit_exponent,
        all.hit_exponent,
        axis(all),
        perfect(perfect_kept.map(|p| format!("{} ({} axis)", p.hit_exponent, axis(p))))
    );
    if let Some(estimate) = all.estimate {
        outln!(
            "estimate kept: srdh-lr {}, srdh-all {estimate}{}",
            lr.estimate.unwrap_or("one-level"),
            perfect(perfect_kept.and_then(|p| p.estimate))
        );
    }
    if let Some(shaped_with) = all.shaped_with {
        outln!(
            "shaped with: srdh-all {shaped_with}{}",
            perfect(perfect_kept.and_then(|p| p.shaped_with))
        );
    }
    let kept_sah_tree: Vec<&str> = [
        ("srdh-lr", lr.sah_tree),
        ("srdh-all", all.sah_tree),
        ("srdh-perfect", perfect_kept.is_some_and(|p| p.sah_tree)),
    ]
    .iter()
    .filter_map(|&(name, kept)| kept.then_some(name))
    .collect();
    if !kept_sah_tree.is_empty() {
        outln!(
            "kept the SAH tree with kernels chosen from the rays (the restructured tree cost them more): {}",
            kept_sah_tree.join(", ")
        );
    }
    outln!("cost = box tests + triangle tests per ray; \"vs best\" compares with the cheapest fixed-order SAH baseline");
    Ok(())
}

/// `, srdh-perfect WHAT` when `srdh-perfect` was built, else nothing.
fn perfect(what: Option<impl std::fmt::Display>) -> String {
    what.map_or(String::new(), |w| format!(", srdh-perfect {w}"))
}
