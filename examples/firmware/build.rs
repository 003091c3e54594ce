//! Bakes the terrain the firmware traces into `OUT_DIR/terrain.srdh`, for
//! `srdh_core::include_blob!` to compile in: a 32 m square heightfield
//! with a ridge in the east (cut by a pass) and a hill in the north-west,
//! trained on shadow rays from its own surface to the sun through the day.

#[path = "src/sun.rs"]
mod sun;

use srdh_build::{bake_indexed, write_blob, BakeConfig, Ray};
use srdh_core::glam::{uvec3, vec3, UVec3, Vec3};
use std::path::PathBuf;

/// Vertices per side of the grid, 1 m apart.
const SIDE: u32 = 33;

/// The terrain's height at `(x, z)`.
fn height(x: f32, z: f32) -> f32 {
    let ridge = (12.0 - 2.0 * (x - 20.0).abs()).max(0.0);
    let ridge = if (13.0..=17.0).contains(&z) {
        ridge.min(3.0)
    } else {
        ridge
    };
    let hill = if z >= 20.0 { (8.0 - 2.0 * x).max(0.0) } else { 0.0 };
    ridge + hill
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=src/sun.rs");
    let positions: Vec<Vec3> = (0..SIDE * SIDE)
        .map(|i| {
            let (x, z) = ((i % SIDE) as f32, (i / SIDE) as f32);
            vec3(x, height(x, z), z)
        })
        .collect();
    let mut indices: Vec<UVec3> = Vec::new();
    for row in 0..SIDE - 1 {
        for column in 0..SIDE - 1 {
            let corner = row * SIDE + column;
            indices.push(uvec3(corner, corner + SIDE, corner + 1));
            indices.push(uvec3(corner + 1, corner + SIDE, corner + SIDE + 1));
        }
    }
    // Training rays: from every eighth vertex, 5 cm up, towards the sun at
    // each hour the firmware reads its panels.
    let mut rays = Vec::new();
    for p in positions.iter().step_by(8) {
        for hour in sun::HOURS {
            let to_sun = sun::sun_direction(hour as f32) * 100.0;
            rays.push(Ray::from_vec3(*p + vec3(0.0, 0.05, 0.0), to_sun, 0.0, 1.0));
        }
    }
    let bvh = bake_indexed(&positions, &indices, &rays, &BakeConfig::default())?;
    let out_dir = PathBuf::from(std::env::var_os("OUT_DIR").ok_or("cargo sets OUT_DIR for build scripts")?);
    write_blob(out_dir.join("terrain.srdh"), &bvh)?;
    Ok(())
}
