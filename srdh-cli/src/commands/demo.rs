//! `srdh demo`: the main job on the embedded default scene, explained.

use super::bench::{print_report, Spinner, TrainedOn};
use crate::figure::Figure;
use crate::output::outln;
use anyhow::Context;
use srdh_build::atomic::write_atomic;
use srdh_build::bake::Method;
use srdh_build::scene::Scene;
use srdh_eval::bench::{run_bench, BenchConfig};
use srdh_eval::compare::{compare, CompareConfig, Comparison, METHODS};
use srdh_eval::demo::{demo_scene, demo_scene_toml, write_obj};
use srdh_eval::render::Render;
use std::path::{Path, PathBuf};

/// Bake the embedded demo scene (a furnished bedroom lit by lamps inside
/// shades and a light behind the headboard) each way `srdh bake` offers,
/// trace a test render through each blob, print the costs and draw where
/// they fall. Needs no files.
#[derive(clap::Args)]
pub struct Args {
    /// Resolution N of the N×N training pre-render.
    #[arg(long, default_value_t = 16, value_parser = super::resolution())]
    train_res: u32,
    /// Resolution N of the N×N test render.
    #[arg(long, default_value_t = 256, value_parser = super::resolution())]
    test_res: u32,
    /// Timed passes per blob (median reported).
    #[arg(long, default_value_t = 3)]
    passes: usize,
    /// Where to write the picture, `srdh-demo.png`.
    #[arg(long, value_name = "DIR", default_value = ".")]
    out: PathBuf,
    /// Instead, print `srdh bench`'s full research table for the scene:
    /// every fixed-order baseline, both SRDH kernel sets, the bounds trained
    /// on the test rays (slower).
    #[arg(long)]
    full: bool,
    /// With `--full`: rounds of the stage timings, one after another, whose
    /// median ratios to the SAH build are printed (single rounds scatter
    /// widely).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=1000))]
    stage_rounds: u32,
    /// Instead of running, write the scene as `DIR/demo.obj` and `DIR/scene.toml`.
    #[arg(long, value_name = "DIR")]
    export: Option<PathBuf>,
}

/// The picture's file name in `--out`.
const PICTURE: &str = "srdh-demo.png";

pub fn run(args: &Args) -> anyhow::Result<()> {
    let scene = demo_scene();
    if let Some(dir) = &args.export {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let obj = dir.join("demo.obj");
        write_atomic(&obj, |mut w| write_obj(&scene.triangles, &mut w))
            .with_context(|| format!("cannot write {}", obj.display()))?;
        let toml = dir.join("scene.toml");
        super::write_text(&toml, &demo_scene_toml("demo.obj"))?;
        outln!("wrote {} and {}", obj.display(), toml.display());
        outln!(
            "next: srdh bake {} -o demo.srdh, then srdh info demo.srdh",
            toml.display()
        );
        return Ok(());
    }
    super::check_render("--train-res", args.train_res, scene.lights.len())?;
    super::check_render("--test-res", args.test_res, scene.lights.len())?;
    if args.full {
        let config = BenchConfig {
            train_res: args.train_res,
            test_res: args.test_res,
            timed_passes: args.passes,
            stage_rounds: args.stage_rounds as usize,
            ..BenchConfig::default()
        };
        let report = run_bench(&scene, "demo bedroom", &config, &mut Spinner::new())?;
        return print_report(&report, &TrainedOn::PreRender(args.train_res));
    }
    let picture = args.out.join(PICTURE);
    super::check_output(&picture, &[])?;
    let config = CompareConfig {
        train_res: args.train_res,
        test_res: args.test_res,
        timed_passes: args.passes,
        ..CompareConfig::default()
    };
    let c = compare(&scene, &config, &mut Spinner::new())?;
    // The picture: shadows, the SAH and SRDH heatmaps, and SRDH − SAH.
    let chosen = [0, METHODS.len() - 1];
    let shown = Render {
        trees: chosen.iter().map(|&i| c.render.trees[i].clone()).collect(),
        ..c.render.clone()
    };
    let labels = ["SAH".to_owned(), "SRDH".to_owned()];
    let caption = format!(
        "srdh demo bedroom: {}×{} render, {} shadow rays, {:.1}% blocked",
        args.test_res,
        args.test_res,
        c.test_rays,
        100.0 * c.occluded_fraction
    );
    let png = Figure {
        render: &shown,
        labels: &labels,
        caption: &caption,
    }
    .png()?;
    write_atomic(&picture, |w| w.write_all(&png))
        .with_context(|| format!("cannot write {}", picture.display()))?;
    print_summary(&scene, &c, args, &picture)?;
    Ok(())
}

/// The one-screen summary: the scene, a row per method, what the figures
/// mean, the picture, and what to run next.
fn print_summary(scene: &Scene, c: &Comparison, args: &Args, picture: &Path) -> anyhow::Result<()> {
    outln!(
        "srdh demo: a furnished bedroom of {} triangles, its {} lights inside lamp shades and behind the bed",
        scene.triangles.len(),
        scene.lights.len()
    );
    outln!(
        "baked three ways; each blob traced with the {} shadow rays of a {}×{} render ({:.1}% blocked)",
        c.test_rays,
        args.test_res,
        args.test_res,
        100.0 * c.occluded_fraction
    );
    outln!("");
    outln!(
        "  {:<9} {:>13} {:>8} {:>8} {:>7} {:>9}",
        "method",
        "tests per ray",
        "vs sah",
        "Mrays/s",
        "bake s",
        "size"
    );
    let base = c.render.trees[0].cost_per_ray();
    for (row, cost) in c.rows.iter().zip(&c.render.trees) {
        let change = if row.method == Method::Sah {
            "-".to_owned()
        } else {
            format!("{:+.1}%", 100.0 * (cost.cost_per_ray() / base - 1.0))
        };
        let note = match row.method {
            Method::Srdh if row.kept_sah_tree => "  <- --method srdh (kept the SAH tree: cheaper here)",
            Method::Srdh => "  <- --method srdh; srdh bake's default, auto, weighs it with the others",
            Method::Sah => "  (--method sah)",
            Method::Ordered => "  (--method ordered)",
            Method::Auto => "  (--method auto)",
        };
        outln!(
            "  {:<9} {:>13.2} {:>8} {:>8} {:>7.2} {:>9}{note}",
            row.method.name(),
            cost.cost_per_ray(),
            change,
            row.mrays_per_s.map_or("-".to_owned(), |m| format!("{m:.2}")),
            row.bake_s,
            super::human_bytes(row.bytes as u64),
        );
    }
    outln!("");
    outln!(
        "tests per ray: box + triangle tests to answer one shadow ray, fewer is faster; Mrays/s: one thread."
    );
    outln!(
        "wrote {}: the shadows, SAH's and SRDH's cost per pixel, and SRDH − SAH (blue saved, red paid)",
        picture.display()
    );
    outln!("");
    outln!("next:");
    outln!("  srdh demo --export demo                      this scene as demo/demo.obj + demo/scene.toml");
    outln!(
        "  srdh bake YOUR/scene.toml -o srdh.srdh       bake your OBJ (a scene.toml names it, like demo's)"
    );
    outln!("  srdh bench YOUR/scene.toml                   every method and baseline on your scene");
    outln!("  srdh render YOUR/scene.toml a.srdh b.srdh -o cmp.png   this picture for your blobs");
    outln!("  srdh demo --full                             the full research table for this scene");
    Ok(())
}
