//! The embedded demo scene: a furnished bedroom, generated in code.
//!
//! `srdh demo` needs a scene that ships inside the binary and shows what SRDH
//! is for: shadow rays that are mostly blocked. Like the paper's "Bedroom"
//! (93% occluded), this is a closed, cluttered room whose three point lights
//! sit where real ones do — inside a table lamp's drum shade, inside a
//! pendant's bell shade, and in the gap behind the bed's headboard — so most
//! surface points the camera sees cannot see most lights.
//!
//! Everything is built from a few small primitives (boxes, surfaces of
//! revolution, parametric grids), tessellated finely where real scenes are
//! dense (bedding, cushions, curtains, rug, book rows), so the tree's quality
//! matters. No randomness: book sizes come from a fixed hash, so every call
//! returns the same triangles. Units are metres, y is up; the room spans
//! `[0, 4.2] × [0, 2.6] × [0, 4.6]` with the bed against the back wall
//! `z = 0` and the camera near the front wall, looking at the bed.
//!
//! The scene's layout (room, lights, camera) and its exports are here; the
//! geometry primitives and the furniture built from them are submodules.

mod furniture;
mod mesh;
#[cfg(test)]
mod tests;

use furniture::{
    bed, bedside_clutter, bookcase, chair, curtains, desk, nightstand, pendant_lamp, room, rug, table_lamp,
    wall_shelves, wardrobe, window,
};
use mesh::{placement, Mesh};

use std::collections::HashMap;
use std::io::{self, Write};

use glam::{vec3, DVec3, Quat, Vec3};
use srdh_core::Triangle;

use srdh_build::scene::{Camera, Light, Scene};

/// Inner size of the room: x width, y height, z depth.
const ROOM: Vec3 = Vec3::new(4.2, 2.6, 4.6);

/// The window in the right wall (`x = ROOM.x`): z range and y range.
const WINDOW_Z: (f32, f32) = (3.0, 4.1);
const WINDOW_Y: (f32, f32) = (0.9, 2.2);

/// Where the table lamp stands: the top of the left nightstand.
const TABLE_LAMP_BASE: Vec3 = Vec3::new(0.87, 0.56, 0.26);
/// Bulb of the table lamp: inside its drum shade, 3 cm above the socket.
const TABLE_LAMP_LIGHT: DVec3 = DVec3::new(0.87, 1.06, 0.26);
/// Centre of the pendant's bottom rim.
const PENDANT_RIM: Vec3 = Vec3::new(2.1, 1.82, 1.75);
/// Bulb of the pendant: inside its bell shade (open only at the bottom),
/// 4 cm below the socket and 21 cm above the rim.
const PENDANT_LIGHT: DVec3 = DVec3::new(2.1, 2.03, 1.75);
/// A cove light in the 4 cm gap between the back wall and the headboard: its
/// light leaks out only sideways along the wall and under the headboard.
const HEADBOARD_LIGHT: DVec3 = DVec3::new(2.1, 0.9, 0.022);

/// The lights, each with the sentence `demo_scene_toml` writes beside it.
const LIGHTS: [(DVec3, &str); 3] = [
    (
        TABLE_LAMP_LIGHT,
        "bulb inside the table lamp's drum shade (open top and bottom)",
    ),
    (
        PENDANT_LIGHT,
        "bulb inside the pendant's bell shade (open only at the bottom)",
    ),
    (
        HEADBOARD_LIGHT,
        "cove light between the back wall and the headboard",
    ),
];

/// The camera: standing near the front wall, looking at the bed and lamps.
const CAMERA: Camera = Camera {
    eye: [2.3, 1.65, 4.45],
    target: [2.0, 0.8, 0.8],
    up: [0.0, 1.0, 0.0],
    fov_y_deg: 60.0,
};

/// The demo bedroom: about 92k triangles, a camera and three point lights.
///
/// Deterministic: every call returns the same scene.
#[must_use]
pub fn demo_scene() -> Scene {
    let mut m = Mesh::default();
    room(&mut m);
    window(&mut m);
    bed(&mut m);
    nightstand(&mut m, 0.62);
    nightstand(&mut m, 3.08);
    table_lamp(&mut m, TABLE_LAMP_BASE);
    bedside_clutter(&mut m, vec3(3.33, 0.56, 0.26));
    pendant_lamp(&mut m, PENDANT_RIM);
    wardrobe(&mut m);
    bookcase(&mut m);
    desk(&mut m);
    m.extend_mapped(
        chair(),
        placement(Quat::from_rotation_y(-0.17), vec3(1.02, 0.0, 3.1)),
    );
    wall_shelves(&mut m);
    rug(&mut m);
    curtains(&mut m);
    Scene {
        triangles: m.triangles,
        camera: CAMERA,
        lights: demo_lights(),
    }
}

/// The demo's lights, in the order `demo_scene` and `demo_scene_toml` list them.
fn demo_lights() -> Vec<Light> {
    LIGHTS
        .iter()
        .map(|(p, _)| Light::Point {
            position: p.to_array(),
        })
        .collect()
}

/// Write `scene_triangles` as a Wavefront OBJ: shared vertices (by exact bit
/// pattern, in order of first use), one `f` line per triangle in order, so
/// loading it back gives the same triangle list.
///
/// Coordinates are printed in Rust's shortest round-trip form, so they read
/// back bit-exact.
pub fn write_obj(scene_triangles: &[Triangle], w: &mut impl Write) -> io::Result<()> {
    let mut out = io::BufWriter::new(w);
    writeln!(out, "# written by srdh: {} triangles", scene_triangles.len())?;
    writeln!(out, "o demo")?;
    let mut index: HashMap<[u32; 3], usize> = HashMap::new();
    let mut faces = Vec::with_capacity(scene_triangles.len());
    for t in scene_triangles {
        let mut face = [0usize; 3];
        for (slot, v) in face.iter_mut().zip(&t.v) {
            let key = v.map(f32::to_bits);
            let next = index.len() + 1;
            *slot = *index.entry(key).or_insert_with(|| next);
            if *slot == next {
                writeln!(out, "v {} {} {}", v[0], v[1], v[2])?;
            }
        }
        faces.push(face);
    }
    for [a, b, c] in faces {
        writeln!(out, "f {a} {b} {c}")?;
    }
    out.flush()
}

/// A `scene.toml` (the format of `FORMATS.md`) for the demo's camera and
/// lights, naming `mesh_file_name` (relative to the TOML file) as the mesh;
/// write the mesh there with [`write_obj`].
#[must_use]
pub fn demo_scene_toml(mesh_file_name: &str) -> String {
    let list = |v: [f64; 3]| format!("[{:?}, {:?}, {:?}]", v[0], v[1], v[2]);
    // A TOML string literal, escaped by the toml crate so any file name works.
    let mesh = toml::Value::String(mesh_file_name.to_owned());
    let c = CAMERA;
    let mut s = String::new();
    s.push_str("# srdh demo scene: a furnished bedroom (`srdh demo`), metres, y up\n");
    s.push_str(&format!("mesh = {mesh}\n"));
    s.push_str("[camera]\n");
    s.push_str(&format!("eye = {}\n", list(c.eye)));
    s.push_str(&format!("target = {}\n", list(c.target)));
    s.push_str(&format!("up = {}\n", list(c.up)));
    s.push_str(&format!("fov_y_deg = {:?}\n", c.fov_y_deg));
    for (light, (_, why)) in demo_lights().iter().zip(LIGHTS) {
        s.push_str(&format!("[[lights]]  # {why}\n"));
        match *light {
            Light::Point { position } => {
                s.push_str("kind = \"point\"\n");
                s.push_str(&format!("position = {}\n", list(position)));
            }
            Light::Quad {
                corner,
                edge_u,
                edge_v,
            } => {
                s.push_str("kind = \"quad\"\n");
                s.push_str(&format!("corner = {}\n", list(corner)));
                s.push_str(&format!("edge_u = {}\n", list(edge_u)));
                s.push_str(&format!("edge_v = {}\n", list(edge_v)));
            }
        }
    }
    s
}
