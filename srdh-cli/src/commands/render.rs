//! `srdh render`

use crate::figure::Figure;
use crate::output::outln;
use anyhow::{bail, Context};
use srdh_build::atomic::write_atomic;
use srdh_build::raygen::shadow_rays_with_pixels;
use srdh_build::sah::{build_sah, SahConfig};
use srdh_build::scene::Scene;
use srdh_core::MappedBvh;
use srdh_eval::render::{render, Render, RenderError, MAX_RENDER_RES};
use std::path::{Path, PathBuf};

/// Draw a scene's shadows and, per blob, where its shadow rays spend their
/// box and triangle tests, side by side in one PNG.
#[derive(clap::Args)]
pub struct Args {
    /// The scene description (`scene.toml`) the blobs were baked from.
    scene: PathBuf,
    /// The blobs, the first the baseline the others are compared with.
    #[arg(required = true, value_name = "BLOB")]
    blobs: Vec<PathBuf>,
    /// Where to write the PNG (replaced atomically).
    #[arg(short, long)]
    output: PathBuf,
    /// Resolution N of the N×N render (the rays `srdh rays --res N` makes).
    #[arg(long, default_value_t = 256, value_parser = clap::value_parser!(u32).range(1..=i64::from(MAX_RENDER_RES)))]
    res: u32,
    /// Seed of the area-light samples (as `srdh rays --seed`).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// A blob's name in the picture, once per blob in order (default: each
    /// file's stem, e.g. `sah` for `sah.srdh`).
    #[arg(long, value_name = "NAME")]
    label: Vec<String>,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let inputs: Vec<&Path> = std::iter::once(args.scene.as_path())
        .chain(args.blobs.iter().map(PathBuf::as_path))
        .collect();
    super::check_output(&args.output, &inputs)?;
    if !args.label.is_empty() && args.label.len() != args.blobs.len() {
        bail!(
            "{} --label for {} blobs: give one per blob, or none",
            args.label.len(),
            args.blobs.len()
        );
    }
    let labels: Vec<String> = if args.label.is_empty() {
        args.blobs.iter().map(|p| stem(p)).collect()
    } else {
        args.label.clone()
    };
    let scene = Scene::load(&args.scene)?;
    super::check_render("--res", args.res, scene.lights.len())?;
    let maps = args
        .blobs
        .iter()
        .map(MappedBvh::open)
        .collect::<Result<Vec<_>, _>>()?;
    let views: Vec<_> = maps.iter().map(MappedBvh::view).collect();
    // The scene's own SAH tree makes the rays, as `srdh rays` does.
    let sah = build_sah(&scene.triangles, &SahConfig::default()).context("SAH build failed")?;
    let rays = shadow_rays_with_pixels(&scene, &sah.view(), args.res, args.seed);
    let picture = render(&sah.view(), &rays, &views).map_err(|e| match e {
        RenderError::TriangleCount { tree, .. } | RenderError::AnswersDiffer { tree, .. } => {
            anyhow::Error::new(e).context(format!("cannot render {}", args.blobs[tree].display()))
        }
        e => anyhow::Error::new(e),
    })?;
    let name = super::bench::scene_name(&args.scene);
    let caption = caption(&name, &picture);
    let figure = Figure {
        render: &picture,
        labels: &labels,
        caption: &caption,
    };
    let png = figure.png()?;
    write_atomic(&args.output, |w| w.write_all(&png))
        .with_context(|| format!("cannot write {}", args.output.display()))?;
    outln!("{caption}");
    print_costs(&picture, &labels)?;
    let l = figure.layout();
    outln!(
        "wrote {} ({}×{} pixels, {}): the shadows, a cost heatmap per blob{}",
        args.output.display(),
        l.width,
        l.height,
        super::human_bytes(png.len() as u64),
        if labels.len() > 1 {
            ", and each blob's difference from the first"
        } else {
            ""
        }
    );
    Ok(())
}

/// `sah` for `dir/sah.srdh`.
fn stem(path: &Path) -> String {
    path.file_stem().map_or_else(
        || path.display().to_string(),
        |s| s.to_string_lossy().into_owned(),
    )
}

/// The picture's first line: the scene, the image, the rays.
pub fn caption(scene: &str, picture: &Render) -> String {
    let n = picture.resolution;
    let rays = picture.trees.first().map_or(0, |t| t.counts.rays);
    let reach = picture
        .trees
        .first()
        .map_or(0.0, |t| 1.0 - t.counts.occluded_fraction());
    format!(
        "{scene}: {n}×{n} render, {rays} shadow rays, {:.1}% of them reach their light",
        100.0 * reach
    )
}

/// One line per blob: its tests per ray, and its exact totals (those `srdh
/// trace` counts on the same rays).
pub fn print_costs(picture: &Render, labels: &[String]) -> anyhow::Result<()> {
    let width = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0);
    let base = picture.trees.first().map_or(f64::NAN, |t| t.cost_per_ray());
    for (i, (tree, label)) in picture.trees.iter().zip(labels).enumerate() {
        let c = &tree.counts;
        let change = if i == 0 {
            String::new()
        } else {
            format!(
                ", {:+.1}% vs {}",
                100.0 * (tree.cost_per_ray() / base - 1.0),
                labels[0]
            )
        };
        outln!(
            "{label:<width$}  {:.2} tests per ray{change} ({} box + {} triangle tests over {} rays)",
            tree.cost_per_ray(),
            c.stats.nodes,
            c.stats.triangles,
            c.rays
        );
    }
    Ok(())
}
