//! An engine's shadow queries: `cargo run -p srdh-build --example engine`.
//!
//! - The level's blob is mapped once into an owned handle
//!   ([`MappedBvh`]) that lives in the engine's struct.
//! - Shadow rays are traced with an alpha test: an occlusion filter maps
//!   each candidate hit's primitive id to the triangle's material, and a
//!   chain-link fence lets light through its holes.
//! - When the light moves, the handle is refitted in place
//!   ([`MappedBvh::refit_in_place`], `srdh_core::refit`) from a small
//!   pre-render of the new light's rays, and the frame's cost is shown
//!   before and after.
//!
//! The level (a yard with crates and a fence) is made and baked here; an
//! engine would ship the blob `srdh bake` wrote.

mod common;

use srdh_build::raygen::shadow_rays;
use srdh_build::{bake, write_blob, BakeConfig, Camera, Light, Scene};
use srdh_core::glam::{vec3, Vec2};
use srdh_core::refit::{scratch_len, RefitError, RefitOptions, RefitSummary};
use srdh_core::{occluded_counted_wide_filtered, occluded_filtered, Hit, MapError, MappedBvh, Ray};
use std::path::Path;

/// What a triangle is made of.
enum Material {
    Opaque,
    /// Alpha-tested wire mesh: the texture coordinates of the triangle's
    /// three vertices; texels off the wires are transparent.
    ChainLink {
        uv: [Vec2; 3],
    },
}

impl Material {
    /// Whether a hit on this material blocks light.
    fn blocks(&self, hit: &Hit) -> bool {
        match self {
            Material::Opaque => true,
            Material::ChainLink { uv } => {
                // The hit's texture coordinate from its barycentrics.
                let texel = (1.0 - hit.u - hit.v) * uv[0] + hit.u * uv[1] + hit.v * uv[2];
                let cell = (texel * 16.0).fract();
                cell.x < 0.25 || cell.y < 0.25
            }
        }
    }
}

/// What a frame of shadow rays found and cost.
struct Frame {
    rays: usize,
    occluded: usize,
    /// Box plus triangle tests, summed over the rays.
    tests: u64,
}

impl Frame {
    fn tests_per_ray(&self) -> f64 {
        self.tests as f64 / self.rays.max(1) as f64
    }
}

struct Engine {
    level: MappedBvh,
    /// By primitive id: a triangle's position in the bake's input.
    materials: Vec<Material>,
    /// The refit's working memory, kept between refits.
    scratch: Vec<u32>,
}

impl Engine {
    fn load(path: &Path, materials: Vec<Material>) -> Result<Engine, MapError> {
        Ok(Engine {
            level: MappedBvh::open(path)?,
            materials,
            scratch: Vec::new(),
        })
    }

    /// The alpha test: a hit on a triangle without a material blocks.
    fn blocks(&self, hit: Hit) -> bool {
        self.materials
            .get(hit.primitive as usize)
            .is_none_or(|material| material.blocks(&hit))
    }

    fn in_shadow(&self, ray: &Ray) -> bool {
        occluded_filtered(&self.level.view(), ray, |hit| self.blocks(hit))
    }

    /// Trace a frame's rays: how many are in shadow, and what they cost
    /// (the count a profiler would show; a renderer calls `in_shadow`).
    fn frame(&self, rays: &[Ray]) -> Frame {
        let mut tests = 0;
        for ray in rays {
            let (_, stats) = occluded_counted_wide_filtered(&self.level.view(), ray, |hit| self.blocks(hit));
            tests += stats.boxes + stats.triangles;
        }
        Frame {
            rays: rays.len(),
            occluded: rays.iter().filter(|ray| self.in_shadow(ray)).count(),
            tests,
        }
    }

    /// Re-choose the level's kernels for a moved light's rays.
    fn light_moved(&mut self, rays: &[Ray]) -> Result<RefitSummary, RefitError> {
        self.scratch.resize(scratch_len(&self.level.view(), rays), 0);
        self.level
            .refit_in_place(rays, &mut self.scratch, &RefitOptions::default())
    }
}

/// Where the light starts, behind the fence, and where it is carried to,
/// low among the crates.
const LIGHT: [f64; 3] = [-4.0, 4.0, 8.0];
const MOVED_LIGHT: [f64; 3] = [-8.0, 1.0, 1.0];

/// A yard: the ground, a row of crates, and a chain-link fence behind
/// them, under a light beyond the fence. Each triangle's material, by its
/// index.
fn yard() -> (Scene, Vec<Material>) {
    let mut triangles = common::quad(
        vec3(-12.0, 0.0, -12.0),
        vec3(0.0, 0.0, 24.0),
        vec3(24.0, 0.0, 0.0),
    )
    .to_vec();
    for i in 0..6 {
        let x = -7.5 + 2.5 * i as f32;
        triangles.extend(common::cuboid(vec3(x, 0.0, -1.0), vec3(x + 1.5, 1.5, 0.5)));
    }
    let mut materials: Vec<Material> = triangles.iter().map(|_| Material::Opaque).collect();
    // The fence: panels 2 high along z = 2.
    for i in 0..5 {
        let corner = vec3(-10.0 + 4.0 * i as f32, 0.0, 2.0);
        let panel = common::quad(corner, vec3(4.0, 0.0, 0.0), vec3(0.0, 2.0, 0.0));
        for (triangle, uv) in panel.into_iter().zip(common::QUAD_UV) {
            triangles.push(triangle);
            materials.push(Material::ChainLink {
                uv: uv.map(Vec2::from_array),
            });
        }
    }
    let scene = Scene {
        triangles,
        camera: Camera {
            eye: [0.0, 7.0, -14.0],
            target: [0.0, 0.0, 1.0],
            up: [0.0, 1.0, 0.0],
            fov_y_deg: 60.0,
        },
        lights: vec![Light::Point { position: LIGHT }],
    };
    (scene, materials)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (mut scene, materials) = yard();
    let dir = tempfile::tempdir()?;
    let path = dir.path().join("yard.srdh");
    write_blob(&path, &bake(&scene, &BakeConfig::default())?)?;
    let mut engine = Engine::load(&path, materials)?;

    let rays = shadow_rays(&scene, &engine.level.view(), 64, 0);
    let frame = engine.frame(&rays);
    let opaque = rays
        .iter()
        .filter(|ray| srdh_core::occluded(&engine.level.view(), ray))
        .count();
    println!(
        "light at {LIGHT:?}: {} of {} rays in shadow ({opaque} if the fence were solid), {:.2} tests per ray",
        frame.occluded,
        frame.rays,
        frame.tests_per_ray()
    );

    // The light moves: this frame's rays, and a 16×16 pre-render of them
    // to refit from.
    scene.lights = vec![Light::Point {
        position: MOVED_LIGHT,
    }];
    let rays = shadow_rays(&scene, &engine.level.view(), 64, 0);
    let before = engine.frame(&rays);
    let summary = engine.light_moved(&shadow_rays(&scene, &engine.level.view(), 16, 1))?;
    let after = engine.frame(&rays);
    println!(
        "light moved to {MOVED_LIGHT:?}: {} of {} rays in shadow",
        after.occluded, after.rays
    );
    println!(
        "refit from {} rays: {:.2} tests per ray before, {:.2} after ({:+.1}%)",
        summary.rays,
        before.tests_per_ray(),
        after.tests_per_ray(),
        100.0 * (after.tests as f64 / before.tests.max(1) as f64 - 1.0)
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use srdh_core::occluded_brute_force_filtered;

    #[test]
    fn the_example_runs() {
        main().unwrap();
    }

    /// The alpha-tested answers are brute force's under the same test, the
    /// fence lets some light through, and the refit changes no answer.
    #[test]
    fn the_filter_answers_as_brute_force_before_and_after_the_refit() {
        let (mut scene, materials) = yard();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("yard.srdh");
        write_blob(&path, &bake(&scene, &BakeConfig::default()).unwrap()).unwrap();
        let mut engine = Engine::load(&path, materials).unwrap();
        let mut rays = shadow_rays(&scene, &engine.level.view(), 32, 0);
        let solid = rays
            .iter()
            .filter(|ray| srdh_core::occluded(&engine.level.view(), ray))
            .count();
        let shadowed = rays.iter().filter(|ray| engine.in_shadow(ray)).count();
        assert!(
            0 < shadowed && shadowed < solid,
            "{shadowed} in shadow, {solid} with a solid fence"
        );
        scene.lights = vec![Light::Point {
            position: MOVED_LIGHT,
        }];
        let moved = shadow_rays(&scene, &engine.level.view(), 32, 0);
        rays.extend_from_slice(&moved);
        let answers = |engine: &Engine| rays.iter().map(|ray| engine.in_shadow(ray)).collect::<Vec<_>>();
        let before = answers(&engine);
        for (ray, &answer) in rays.iter().zip(&before) {
            let brute = occluded_brute_force_filtered(&scene.triangles, ray, |hit| engine.blocks(hit));
            assert_eq!(answer, brute, "{ray:?}");
        }
        let file = std::fs::read(&path).unwrap();
        let summary = engine.light_moved(&moved).unwrap();
        assert_eq!(answers(&engine), before);
        // The refit changed the mapped blob, and not the file.
        assert!(engine.level.as_bytes() != file.as_slice());
        assert!(std::fs::read(&path).unwrap() == file);
        assert!(summary.fixed_tests.iter().all(|&fixed| summary.tests() <= fixed));
    }
}
