//! `srdh trace`

use crate::output::outln;
use anyhow::Context;
use srdh_build::rayfile::{parse_rays, write_occ};
use srdh_core::MappedBvh;
use srdh_eval::eval::{count, time_traversal, Traversal};
use std::path::PathBuf;

/// Trace a ray set through a blob.
#[derive(clap::Args)]
pub struct Args {
    /// The blob (mapped, validated, then traced in place).
    blob: PathBuf,
    /// The rays (`*.rays`, mapped).
    rays: PathBuf,
    /// Write the answers here (`*.occ`: one byte per ray, 1 occluded): a
    /// file is replaced atomically (a symbolic link's target is), a
    /// character device or FIFO such as `/dev/null` is written into; never
    /// the blob or the rays.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Threads for the timed passes.
    #[arg(long, default_value_t = 1, value_parser = super::thread_count)]
    threads: usize,
    /// Timed passes; the median is reported.
    #[arg(long, default_value_t = 5, value_parser = super::at_least_one)]
    passes: usize,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
    /// The loop the timed passes run: `wide`, what `occluded` traces, or
    /// `binary`, the binary tree one node at a time (for comparison; the
    /// answers and counts are the same either way).
    #[arg(long, value_enum, default_value_t = Traversal::Wide)]
    traversal: Traversal,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    if let Some(path) = &args.output {
        super::check_output(path, &[&args.blob, &args.rays])?;
    }
    let mapped = MappedBvh::open(&args.blob)?;
    let bvh = mapped.view();
    let rays_map = super::map_file(&args.rays)?;
    let rays =
        parse_rays(&rays_map).with_context(|| format!("{} is not a valid ray file", args.rays.display()))?;
    let (counts, answers) = count(&bvh, rays);
    let timing = time_traversal(&bvh, rays, args.passes, args.threads, args.traversal)
        .context("cannot start the trace threads")?;
    if let Some(path) = &args.output {
        write_occ(path, &answers)?;
    }
    if args.json {
        let out = serde_json::json!({
            "rays": counts.rays,
            "occluded": counts.occluded,
            "occluded_fraction": counts.occluded_fraction(),
            "nodes_per_ray": counts.nodes_per_ray(),
            "tris_per_ray": counts.triangles_per_ray(),
            "wide_nodes_per_ray": counts.wide_nodes_per_ray(),
            "wide_boxes_per_ray": counts.wide_boxes_per_ray(),
            "wide_tris_per_ray": counts.wide_triangles_per_ray(),
            "mrays_per_s": timing.mrays_per_s(),
            "seconds": timing.median_pass.as_secs_f64(),
        });
        outln!("{out}");
    } else {
        outln!("rays            {}", counts.rays);
        outln!(
            "occluded        {} ({:.2}%)",
            counts.occluded,
            100.0 * counts.occluded_fraction()
        );
        outln!("nodes/ray       {:.2} (binary tree)", counts.nodes_per_ray());
        outln!("triangles/ray   {:.2}", counts.triangles_per_ray());
        outln!(
            "wide nodes/ray  {:.2} ({:.2} child boxes, {:.2} triangles)",
            counts.wide_nodes_per_ray(),
            counts.wide_boxes_per_ray(),
            counts.wide_triangles_per_ray()
        );
        outln!(
            "Mrays/s         {:.2} ({} thread{}, median of {} passes, {:.4} s/pass)",
            timing.mrays_per_s(),
            timing.threads,
            if timing.threads == 1 { "" } else { "s" },
            timing.passes,
            timing.median_pass.as_secs_f64()
        );
    }
    Ok(())
}
