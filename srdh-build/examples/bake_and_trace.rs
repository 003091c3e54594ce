//! Bake a scene, write its blob, map it, and trace a batch of shadow rays on
//! every core: `cargo run -p srdh-build --example bake_and_trace`.
//!
//! The scene is a small city of boxes made here, so nothing is downloaded.
//! The bake renders its own training rays from the scene's camera and
//! lights; the batch traced afterwards is a finer render of the same view,
//! as a renderer's frame would be.

mod common;

use rayon::prelude::*;
use srdh_build::raygen::{shadow_rays, splitmix64};
use srdh_build::{bake, write_blob, BakeConfig, Camera, Light, Scene};
use srdh_core::glam::vec3;
use srdh_core::{occluded_counted_wide, BvhView, MappedBvh, Ray, WideStats};

/// A 12×12 grid of buildings of hashed heights on a square of ground, seen
/// from above one side, under two point lights.
fn city() -> Scene {
    let mut triangles = common::quad(
        vec3(-20.0, 0.0, -20.0),
        vec3(0.0, 0.0, 40.0),
        vec3(40.0, 0.0, 0.0),
    )
    .to_vec();
    for (i, x) in (-6..6).map(|i| i as f32 * 3.0).enumerate() {
        for (j, z) in (-6..6).map(|j| j as f32 * 3.0).enumerate() {
            let height = 1.0 + (splitmix64((i * 12 + j) as u64) % 8) as f32;
            triangles.extend(common::cuboid(vec3(x, 0.0, z), vec3(x + 2.0, height, z + 2.0)));
        }
    }
    Scene {
        triangles,
        camera: Camera {
            eye: [0.0, 30.0, 40.0],
            target: [0.0, 0.0, 0.0],
            up: [0.0, 1.0, 0.0],
            fov_y_deg: 50.0,
        },
        lights: vec![
            Light::Point {
                position: [10.0, 25.0, -5.0],
            },
            Light::Point {
                position: [-15.0, 10.0, 12.0],
            },
        ],
    }
}

/// Trace `rays` on every core: each ray's answer, and the tests summed.
fn trace_batch(view: &BvhView<'_>, rays: &[Ray]) -> (Vec<bool>, WideStats) {
    let (answers, stats): (Vec<bool>, Vec<WideStats>) = rays
        .par_iter()
        .map(|ray| occluded_counted_wide(view, ray))
        .unzip();
    let total = stats.into_iter().fold(WideStats::default(), |mut sum, ray| {
        sum += ray;
        sum
    });
    (answers, total)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scene = city();
    let bvh = bake(&scene, &BakeConfig::default())?;
    // Written atomically (a temporary file renamed over the path), then
    // mapped and validated once.
    let dir = tempfile::tempdir()?;
    let path = dir.path().join("city.srdh");
    write_blob(&path, &bvh)?;
    let mapped = MappedBvh::open(&path)?;
    let view = mapped.view();
    println!(
        "city: {} triangles baked into a {}-byte blob ({} wide nodes)",
        view.triangles().len(),
        mapped.as_bytes().len(),
        view.wide_nodes().len()
    );

    let rays = shadow_rays(&scene, &view, 128, 0);
    let (answers, stats) = trace_batch(&view, &rays);
    let occluded = answers.iter().filter(|&&a| a).count();
    let per_ray = |n: u64| n as f64 / rays.len().max(1) as f64;
    println!(
        "{} shadow rays on {} threads: {occluded} occluded ({:.1}%)",
        rays.len(),
        rayon::current_num_threads(),
        100.0 * occluded as f64 / rays.len().max(1) as f64
    );
    println!(
        "per ray: {:.2} box tests, {:.2} triangle tests ({:.2} wide nodes)",
        per_ray(stats.boxes),
        per_ray(stats.triangles),
        per_ray(stats.nodes)
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use srdh_core::occluded_brute_force;

    #[test]
    fn the_example_runs() {
        main().unwrap();
    }

    /// The parallel batch answers as testing every triangle does, and both
    /// answers occur.
    #[test]
    fn the_batch_answers_as_brute_force() {
        let scene = city();
        let bvh = bake(&scene, &BakeConfig::default()).unwrap();
        let rays = shadow_rays(&scene, &bvh.view(), 48, 0);
        let (answers, stats) = trace_batch(&bvh.view(), &rays);
        for (ray, answer) in rays.iter().zip(&answers) {
            assert_eq!(*answer, occluded_brute_force(&scene.triangles, ray), "{ray:?}");
        }
        let occluded = answers.iter().filter(|&&a| a).count();
        assert!(
            occluded > 0 && occluded < rays.len(),
            "{occluded} of {}",
            rays.len()
        );
        assert!(stats.triangles > 0 && stats.boxes >= stats.nodes);
    }
}
