//! `srdh demo`: the main job on the embedded default scene.

use super::bench::{print_report, Spinner, TrainedOn};
use crate::output::outln;
use anyhow::Context;
use srdh_build::atomic::write_atomic;
use srdh_build::bench::{run_bench, BenchConfig};
use srdh_build::demo::{demo_scene, demo_scene_toml, write_obj};
use std::path::PathBuf;

/// Bake, render and trace the embedded demo scene (a furnished bedroom lit by
/// lamps inside shades and a light behind the headboard), comparing the SAH
/// baselines with SRDH. Needs no files.
#[derive(clap::Args)]
pub struct Args {
    /// Resolution N of the N×N training pre-render.
    #[arg(long, default_value_t = 16, value_parser = super::resolution())]
    train_res: u32,
    /// Resolution N of the N×N test render.
    #[arg(long, default_value_t = 256, value_parser = super::resolution())]
    test_res: u32,
    /// Timed passes per method (median reported).
    #[arg(long, default_value_t = 5)]
    passes: usize,
    /// Rounds of the stage timings, one after another, whose median ratios
    /// to the SAH build are printed (single rounds scatter widely).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=1000))]
    stage_rounds: u32,
    /// Instead of running, write the scene as `DIR/demo.obj` and `DIR/scene.toml`.
    #[arg(long, value_name = "DIR")]
    export: Option<PathBuf>,
}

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
        return Ok(());
    }
    super::check_render("--train-res", args.train_res, scene.lights.len())?;
    super::check_render("--test-res", args.test_res, scene.lights.len())?;
    let config = BenchConfig {
        train_res: args.train_res,
        test_res: args.test_res,
        timed_passes: args.passes,
        stage_rounds: args.stage_rounds as usize,
        ..BenchConfig::default()
    };
    let report = run_bench(&scene, "demo bedroom", &config, &mut Spinner::new())?;
    print_report(&report, &TrainedOn::PreRender(args.train_res))?;
    Ok(())
}
