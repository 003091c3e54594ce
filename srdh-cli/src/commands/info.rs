//! `srdh info`

use crate::output::outln;
use anyhow::Context;
use srdh_core::{BvhView, Kernel};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Describe a blob.
#[derive(clap::Args)]
pub struct Args {
    /// The blob.
    blob: PathBuf,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let map = super::map_file(&args.blob)?;
    let bvh = BvhView::from_bytes(&map)
        .with_context(|| format!("{} is not a valid srdh blob", args.blob.display()))?;
    let nodes = bvh.nodes();
    let leaves: Vec<u32> = nodes
        .iter()
        .filter(|n| n.is_leaf())
        .map(|n| n.triangle_count())
        .collect();
    let mut leaf_sizes = BTreeMap::new();
    for &size in &leaves {
        *leaf_sizes.entry(size).or_insert(0u64) += 1;
    }
    let mut kernels = [0u64; 4];
    for n in nodes.iter().filter(|n| !n.is_leaf()) {
        kernels[n.kernel() as usize] += 1;
    }
    let triangles = bvh.triangles().len();
    outln!("blob            {}", args.blob.display());
    outln!(
        "bytes           {} ({})",
        map.len(),
        super::human_bytes(map.len() as u64)
    );
    outln!("triangles       {triangles}");
    outln!(
        "bytes/triangle  {:.1}",
        if triangles == 0 {
            0.0
        } else {
            map.len() as f64 / triangles as f64
        }
    );
    outln!(
        "nodes           {} ({} inner, {} leaves)",
        nodes.len(),
        nodes.len() - leaves.len(),
        leaves.len()
    );
    outln!("depth           {}", bvh.depth());
    outln!("leaf sizes      (triangles: leaves)");
    for (size, count) in &leaf_sizes {
        outln!("  {size:>5}: {count}");
    }
    outln!("kernels         (inner nodes)");
    for kernel in Kernel::ALL {
        outln!("  {:>13}: {}", kernel.name(), kernels[kernel as usize]);
    }
    Ok(())
}
