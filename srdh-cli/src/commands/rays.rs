//! `srdh rays`

use super::SceneArg;
use crate::output::outln;
use anyhow::Context;
use srdh_build::rayfile::write_rays;
use srdh_build::raygen::try_shadow_rays;
use srdh_build::sah::{build_sah, SahConfig};
use std::path::PathBuf;

/// Generate the shadow rays of an N×N render.
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    scene: SceneArg,
    /// Image resolution N (N×N primary rays).
    #[arg(long, default_value_t = 256, value_parser = super::resolution())]
    res: u32,
    /// Where to write the rays: a file is replaced atomically (a symbolic
    /// link's target is), a character device or FIFO such as `/dev/null` is
    /// written into; never one of the inputs.
    #[arg(short, long)]
    output: PathBuf,
    /// Seed of the area-light samples.
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let inputs = args.scene.files()?;
    super::check_output(
        &args.output,
        &inputs.iter().map(PathBuf::as_path).collect::<Vec<_>>(),
    )?;
    let scene = args.scene.load()?;
    super::check_render("--res", args.res, scene.lights.len())?;
    let bvh = build_sah(&scene.triangles, &SahConfig::default()).context("SAH build failed")?;
    let rays = try_shadow_rays(&scene, &bvh.view(), args.res, args.seed)
        .with_context(|| format!("--res {}: the render does not fit in memory", args.res))?;
    write_rays(&args.output, &rays)?;
    outln!(
        "{} shadow rays ({}×{} render) written to {}",
        rays.len(),
        args.res,
        args.res,
        args.output.display()
    );
    Ok(())
}
