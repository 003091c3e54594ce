//! `srdh info`

use crate::output::outln;
use srdh_core::{Kernel, MappedBvh};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Describe a blob.
#[derive(clap::Args)]
pub struct Args {
    /// The blob.
    blob: PathBuf,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let mapped = MappedBvh::open(&args.blob)?;
    let (bvh, map) = (mapped.view(), mapped.as_bytes());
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
    let inner = nodes.len() - leaves.len();
    // The header's version field (bytes 8..12), which validation has checked.
    let version = map
        .get(8..12)
        .and_then(|b| <[u8; 4]>::try_from(b).ok())
        .map_or(0, u32::from_le_bytes);
    outln!(
        "{}: an srdh blob, format version {version}, {} ({} bytes, {:.1} per triangle)",
        args.blob.display(),
        super::human_bytes(map.len() as u64),
        map.len(),
        if triangles == 0 {
            0.0
        } else {
            map.len() as f64 / triangles as f64
        }
    );
    match nodes.first() {
        Some(root) => outln!(
            "scene    {triangles} triangles, within x {} to {}, y {} to {}, z {} to {}",
            root.min[0],
            root.max[0],
            root.min[1],
            root.max[1],
            root.min[2],
            root.max[2]
        ),
        None => outln!("scene    no triangles"),
    }
    outln!(
        "tree     {} nodes ({inner} inner, {} leaves), at most {} levels deep",
        nodes.len(),
        leaves.len(),
        bvh.depth()
    );
    let wide = bvh.wide_nodes();
    let slots: usize = wide.iter().map(|n| usize::from(n.arity)).sum();
    outln!(
        "wide     {} 4-wide nodes ({:.2} children on average), at most {} levels deep: what occluded traces",
        wide.len(),
        if wide.is_empty() {
            0.0
        } else {
            slots as f64 / wide.len() as f64
        },
        bvh.wide_depth()
    );
    // `14 leaves of 2, 2 of 4`: how many leaves hold each triangle count.
    let sizes: Vec<String> = leaf_sizes
        .iter()
        .enumerate()
        .map(|(i, (size, count))| match i {
            0 => format!("{count} leaves of {size}"),
            _ => format!("{count} of {size}"),
        })
        .collect();
    outln!(
        "leaves   {:.2} triangles on average: {}",
        if leaves.is_empty() {
            0.0
        } else {
            triangles as f64 / leaves.len() as f64
        },
        sizes.join(", ")
    );
    let orders: Vec<String> = Kernel::ALL
        .iter()
        .filter(|&&k| kernels[k as usize] > 0)
        .map(|&k| format!("{} {}", k.name(), kernels[k as usize]))
        .collect();
    outln!(
        "order    which child an inner node visits first: {}",
        if orders.is_empty() {
            "none (a single leaf)".to_owned()
        } else {
            orders.join(", ")
        }
    );
    outln!(
        "ids      {}",
        if bvh.ids().is_empty() {
            "none stored: a hit's primitive id is its position in the blob"
        } else {
            "each triangle's position in the baked input, passed to filters"
        }
    );
    if bvh.provenance().is_empty() {
        // A blob written from arrays, not by a bake: say what its orders show.
        let used = kernels.iter().filter(|&&k| k > 0).count();
        outln!(
            "method   not recorded in the blob; {}",
            match used {
                0 => "a single leaf has no order to choose",
                1 => "one order at every node, as --method sah bakes",
                _ => "orders chosen per node, as a trained bake chooses them",
            }
        );
    } else {
        for line in bvh.provenance().lines() {
            match line.split_once(": ") {
                Some((key, value)) => outln!("{key:<8} {value}"),
                None => outln!("         {line}"),
            }
        }
    }
    outln!(
        "next: srdh trace {0} RAYS (rays from: srdh rays SCENE -o RAYS), or srdh render SCENE {0} -o cost.png",
        args.blob.display()
    );
    Ok(())
}
