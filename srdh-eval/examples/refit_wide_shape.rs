//! What keeping the wide shape costs a refit, against reopening the wide
//! nodes by the new rays' visits:
//! `cargo run --release -p srdh-eval --example refit_wide_shape -- SCENE.toml`.
//!
//! Bakes SCENE with the defaults, then for each moved setup of
//! `srdh stability --moves` (not the training-size cases) refits the SRDH
//! tree on a 16×16 pre-render of the setup both ways (`RefitWide::Keep`,
//! what `srdh_core::refit` does in place, and `RefitWide::Reopen`, what
//! `srdh refit` does) and prints the wide traversal's cost (wide nodes plus
//! triangles per ray) on a 64×64 render of the setup. The binary trees are
//! the same; only the wide nodes differ.

use srdh_build::bake::{bake, BakeConfig};
use srdh_build::raygen::shadow_rays;
use srdh_build::refit::{refit_tree_with, RefitWide};
use srdh_build::scene::Scene;
use srdh_build::tree::Bvh;
use srdh_core::{occluded_counted_wide, Ray};
use srdh_eval::moves::cases;
use std::path::PathBuf;

/// Wide nodes plus triangles per ray of `rays` through `bvh`.
fn wide_cost(bvh: &Bvh, rays: &[Ray]) -> f64 {
    let view = bvh.view();
    let tests: u64 = rays
        .iter()
        .map(|r| {
            let stats = occluded_counted_wide(&view, r).1;
            stats.nodes + stats.triangles
        })
        .sum();
    tests as f64 / rays.len().max(1) as f64
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .ok_or("usage: refit_wide_shape SCENE.toml")?;
    let scene = Scene::load(&path)?;
    let config = BakeConfig::default();
    let srdh = bake(&scene, &config)?;
    let sah = srdh_build::sah::build_sah(&scene.triangles, &config.srdh.sah)?;
    println!("| case | test rays | kept | reopened | reopened ÷ kept |");
    println!("|---|---:|---:|---:|---:|");
    for case in cases(&scene).into_iter().filter(|c| c.train_res.is_none()) {
        let pre = shadow_rays(&case.scene, &sah.view(), 16, 1);
        let test = shadow_rays(&case.scene, &sah.view(), 64, 2);
        if pre.is_empty() || test.is_empty() {
            continue;
        }
        let (kept, _) = refit_tree_with(&srdh, &pre, &config, RefitWide::Keep);
        let (reopened, _) = refit_tree_with(&srdh, &pre, &config, RefitWide::Reopen);
        let (k, r) = (wide_cost(&kept, &test), wide_cost(&reopened, &test));
        println!(
            "| {} | {} | {k:.3} | {r:.3} | {:.3} |",
            case.name,
            test.len(),
            r / k
        );
    }
    Ok(())
}
