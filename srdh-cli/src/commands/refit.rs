//! `srdh refit`

use crate::output::outln;
use anyhow::Context;
use srdh_build::bake::BakeConfig;
use srdh_build::blob::write_blob;
use srdh_build::blob::BlobBytes;
use srdh_build::rayfile::read_rays;
use srdh_build::refit::{refit, Order};
use srdh_build::tree::Bvh;
use srdh_core::refit::{refit_in_place, scratch_len, RefitOptions};
use srdh_core::BvhView;
use srdh_core::MappedBvh;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Re-choose the kernels and leaf orders of baked trees from new rays, and
/// keep the cheapest candidate.
#[derive(clap::Args)]
pub struct Args {
    /// The blobs to refit: trees of one scene (the same triangles), e.g.
    /// its `srdh` and `sah` bakes.
    #[arg(required = true, num_args = 1..)]
    blobs: Vec<PathBuf>,
    /// The new shadow rays (`*.rays`), e.g. `srdh rays` of the moved camera
    /// or lights at 16×16.
    #[arg(long, value_name = "NEW.rays")]
    rays: PathBuf,
    /// Price the candidates on these rays. Without it, the new rays are
    /// split: ray i validates when bit 0 of splitmix64(i) is set (about
    /// half, whatever the lights per pixel), the rest are refitted from.
    #[arg(long, value_name = "VAL.rays", conflicts_with = "in_place")]
    validate: Option<PathBuf>,
    /// Refit the one blob with srdh-core's run-time refit, what an engine
    /// runs with no builder (`srdh_core::refit::refit_in_place`): its leaf
    /// orders and kernels re-chosen from all of NEW (or the fixed order
    /// that costs NEW less), with no other candidate and no validation, and
    /// the wide nodes keep their shape (a refit without it opens them again
    /// by NEW's visits, which the wide traversal prefers). The same bytes as
    /// the library's refit of that blob on NEW keeping the wide shape.
    #[arg(long)]
    in_place: bool,
    /// The kept tree (a file is replaced atomically, a symbolic link's
    /// target is, a character device or FIFO is written into; never an
    /// input).
    #[arg(short, long)]
    output: PathBuf,
}

/// The tree of the blob at `path`, owned, with its primitive ids.
fn load_tree(path: &Path) -> anyhow::Result<Bvh> {
    let mapped = MappedBvh::open(path)?;
    Bvh::from_view(&mapped.view()).with_context(|| format!("{}: its tree cannot be rebuilt", path.display()))
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let mut inputs: Vec<&Path> = args.blobs.iter().map(PathBuf::as_path).collect();
    inputs.push(&args.rays);
    inputs.extend(args.validate.as_deref());
    for path in &inputs {
        super::check_input(path)?;
    }
    super::check_output(&args.output, &inputs)?;
    if args.in_place {
        return run_in_place(args);
    }
    let start = Instant::now();
    let trees = args
        .blobs
        .iter()
        .map(|p| load_tree(p))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let new = read_rays(&args.rays)?;
    let validate = args.validate.as_deref().map(read_rays).transpose()?;
    let load_ms = start.elapsed().as_secs_f64() * 1e3;
    let refs: Vec<&Bvh> = trees.iter().collect();
    let out = refit(&refs, &new, validate.as_deref(), &BakeConfig::default()).map_err(|e| match e {
        srdh_build::refit::RefitError::TriangleCount { index, .. }
        | srdh_build::refit::RefitError::TrianglesDiffer { index } => anyhow::anyhow!(
            "{} and {}: {e}",
            args.blobs[0].display(),
            args.blobs[index].display()
        ),
        e => e.into(),
    })?;
    let r = &out.report;
    let start = Instant::now();
    write_blob(&args.output, &out.bvh)?;
    let write_ms = start.elapsed().as_secs_f64() * 1e3;
    let validation = if r.validate_split {
        format!(
            "the other {} of {} (split by splitmix64 of the ray index)",
            r.validate_rays,
            args.rays.display()
        )
    } else {
        format!(
            "{} rays of {}",
            r.validate_rays,
            args.validate.as_deref().unwrap_or(Path::new("")).display()
        )
    };
    outln!(
        "refitted from {} rays of {}; candidates priced on {validation}",
        r.train_rays,
        args.rays.display()
    );
    outln!("box + triangle tests per validation ray:");
    for (i, c) in r.candidates.iter().enumerate() {
        let note = match (c.order, r.refit_kept_fixed[c.input]) {
            (Order::Refitted, Some(kernel)) => {
                format!(" (the re-choice cost the new rays more than {kernel}, so it is {kernel})")
            }
            _ => String::new(),
        };
        outln!(
            "  {} {:<14} {:>8.3}{}{note}",
            args.blobs[c.input].display(),
            c.order.name(),
            c.cost_per_ray,
            if i == r.chosen { "  <- kept" } else { "" }
        );
    }
    let kept = r.candidates[r.chosen];
    outln!(
        "kept {} {} into {}",
        args.blobs[kept.input].display(),
        kept.order.name(),
        args.output.display()
    );
    outln!(
        "took {:.1} ms: refit {:.1} ms, pricing the candidates {:.1} ms (load {load_ms:.1} ms, write {write_ms:.1} ms)",
        r.refit_ms + r.select_ms,
        r.refit_ms,
        r.select_ms
    );
    Ok(())
}

/// `--in-place`: srdh-core's refit of the one blob, timed without the loading.
fn run_in_place(args: &Args) -> anyhow::Result<()> {
    let [path] = &args.blobs[..] else {
        anyhow::bail!("--in-place refits one blob, {} were given", args.blobs.len());
    };
    let mut blob = BlobBytes::new();
    blob.extend_from_slice(&super::map_file(path)?);
    let rays = read_rays(&args.rays)?;
    let view =
        BvhView::from_bytes(&blob).with_context(|| format!("{} is not a valid srdh blob", path.display()))?;
    let mut scratch = vec![0u32; scratch_len(&view, &rays)];
    let start = Instant::now();
    let summary = refit_in_place(&mut blob, &rays, &mut scratch, &RefitOptions::default())
        .with_context(|| format!("cannot refit {}", path.display()))?;
    let ms = start.elapsed().as_secs_f64() * 1e3;
    srdh_build::atomic::write_atomic(&args.output, |w| w.write_all(&blob))
        .with_context(|| format!("cannot write {}", args.output.display()))?;
    let per_ray = |tests: u64| tests as f64 / rays.len().max(1) as f64;
    outln!(
        "refitted {} in place from {} rays of {} ({} hits, {} words of scratch)",
        path.display(),
        rays.len(),
        args.rays.display(),
        summary.hits,
        scratch.len()
    );
    outln!("box + triangle tests per ray of {}:", args.rays.display());
    outln!("  refitted       {:>8.3}", per_ray(summary.refitted_tests));
    for (kernel, &tests) in srdh_core::Kernel::ALL.iter().zip(&summary.fixed_tests) {
        outln!("  {:<14} {:>8.3}", kernel.name(), per_ray(tests));
    }
    let kept = summary.kept_fixed.map_or("refitted", srdh_core::Kernel::name);
    outln!(
        "kept {kept} into {}; the refit took {ms:.1} ms",
        args.output.display()
    );
    Ok(())
}
