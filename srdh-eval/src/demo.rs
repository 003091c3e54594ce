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

use std::collections::HashMap;
use std::f32::consts::{FRAC_PI_2, PI, TAU};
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

// ---------------------------------------------------------------------------
// Primitives
// ---------------------------------------------------------------------------

/// A triangle soup under construction.
#[derive(Default)]
struct Mesh {
    triangles: Vec<Triangle>,
}

/// A rigid placement: rotate about the local origin, then move it to `origin`.
fn placement(rotation: Quat, origin: Vec3) -> impl Fn(Vec3) -> Vec3 {
    move |p| origin + rotation * p
}

impl Mesh {
    fn triangle(&mut self, a: Vec3, b: Vec3, c: Vec3) {
        self.triangles
            .push(Triangle::new(a.to_array(), b.to_array(), c.to_array()));
    }

    /// A planar (or nearly planar) quad `a b c d`, as two triangles.
    fn quad(&mut self, a: Vec3, b: Vec3, c: Vec3, d: Vec3) {
        self.triangle(a, b, c);
        self.triangle(a, c, d);
    }

    /// Append `part`, every vertex moved by `f`: build in local coordinates,
    /// place once.
    fn extend_mapped(&mut self, part: Mesh, f: impl Fn(Vec3) -> Vec3) {
        let map = |p: [f32; 3]| f(Vec3::from(p)).to_array();
        self.triangles.extend(
            part.triangles
                .iter()
                .map(|t| Triangle::new(map(t.v[0]), map(t.v[1]), map(t.v[2]))),
        );
    }

    /// A closed axis-aligned box, faces wound outwards.
    fn cuboid(&mut self, min: Vec3, max: Vec3) {
        let p = |i: usize| {
            vec3(
                if i & 1 != 0 { max.x } else { min.x },
                if i & 2 != 0 { max.y } else { min.y },
                if i & 4 != 0 { max.z } else { min.z },
            )
        };
        self.quad(p(0), p(4), p(6), p(2)); // -x
        self.quad(p(1), p(3), p(7), p(5)); // +x
        self.quad(p(0), p(1), p(5), p(4)); // -y
        self.quad(p(2), p(6), p(7), p(3)); // +y
        self.quad(p(0), p(2), p(3), p(1)); // -z
        self.quad(p(4), p(5), p(7), p(6)); // +z
    }

    /// A surface of revolution about the vertical axis through `base`: the
    /// polyline `profile` of `(radius, height)` points swept in `segments`
    /// steps. A profile point with radius 0 closes the surface there (a cap or
    /// a cone tip) without degenerate triangles; a profile that returns to its
    /// start is a closed solid (a lamp shade's thin wall, a mug).
    fn lathe(&mut self, base: Vec3, profile: &[(f32, f32)], segments: u32) {
        let point = |(r, y): (f32, f32), i: u32| {
            // `i % segments`: the seam reuses the first column exactly, so the
            // surface has no crack for a ray to slip through.
            let a = TAU * (i % segments) as f32 / segments as f32;
            base + vec3(r * a.cos(), y, -r * a.sin())
        };
        for pair in profile.windows(2) {
            let (p, q) = (pair[0], pair[1]);
            if p == q || (p.0 == 0.0 && q.0 == 0.0) {
                continue;
            }
            for i in 0..segments {
                let (p0, p1, q0, q1) = (point(p, i), point(p, i + 1), point(q, i), point(q, i + 1));
                // Of the quad's two triangles, drop the one that collapses
                // where the profile touches the axis.
                if p.0 > 0.0 {
                    self.triangle(p0, p1, q1);
                }
                if q.0 > 0.0 {
                    self.triangle(p0, q1, q0);
                }
            }
        }
    }

    /// A closed vertical cylinder standing on `base`.
    fn cylinder(&mut self, base: Vec3, radius: f32, height: f32, segments: u32) {
        self.lathe(
            base,
            &[(0.0, 0.0), (radius, 0.0), (radius, height), (0.0, height)],
            segments,
        );
    }

    /// A closed cylinder from `a` to `b` (legs, spindles, rails, cords).
    fn rod(&mut self, a: Vec3, b: Vec3, radius: f32, segments: u32) {
        let axis = b - a;
        let length = axis.length();
        let mut part = Mesh::default();
        part.cylinder(Vec3::ZERO, radius, length, segments);
        self.extend_mapped(
            part,
            placement(Quat::from_rotation_arc(Vec3::Y, axis / length), a),
        );
    }

    /// A closed ellipsoid (knobs, finials).
    fn ellipsoid(&mut self, centre: Vec3, radii: Vec3, around: u32, up: u32) {
        // Exact zero radius at the poles, so `lathe` closes them with fans.
        let profile: Vec<(f32, f32)> = (0..=up)
            .map(|j| match j {
                0 => (0.0, -1.0),
                j if j == up => (0.0, 1.0),
                j => {
                    let phi = -FRAC_PI_2 + PI * j as f32 / up as f32;
                    (phi.cos(), phi.sin())
                }
            })
            .collect();
        let mut part = Mesh::default();
        part.lathe(Vec3::ZERO, &profile, around);
        self.extend_mapped(part, |p| centre + p * radii);
    }

    /// A parametric surface: `f(s, t)` sampled on an `nu × nv` grid over
    /// `[0, 1]²`. `flip` reverses the winding (the underside of a cushion).
    fn grid(&mut self, nu: u32, nv: u32, flip: bool, f: impl Fn(f32, f32) -> Vec3) {
        let points: Vec<Vec3> = (0..=nv)
            .flat_map(|j| (0..=nu).map(move |i| (i, j)))
            .map(|(i, j)| f(i as f32 / nu as f32, j as f32 / nv as f32))
            .collect();
        let at = |i: u32, j: u32| points[(j * (nu + 1) + i) as usize];
        for j in 0..nv {
            for i in 0..nu {
                let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                if flip {
                    self.quad(a, d, c, b);
                } else {
                    self.quad(a, b, c, d);
                }
            }
        }
    }

    /// Rectangle in the plane `x = x`.
    fn rect_x(&mut self, x: f32, (y0, y1): (f32, f32), (z0, z1): (f32, f32)) {
        self.quad(vec3(x, y0, z0), vec3(x, y0, z1), vec3(x, y1, z1), vec3(x, y1, z0));
    }

    /// Rectangle in the plane `y = y`.
    fn rect_y(&mut self, y: f32, (x0, x1): (f32, f32), (z0, z1): (f32, f32)) {
        self.quad(vec3(x0, y, z0), vec3(x1, y, z0), vec3(x1, y, z1), vec3(x0, y, z1));
    }

    /// Rectangle in the plane `z = z`.
    fn rect_z(&mut self, z: f32, (x0, x1): (f32, f32), (y0, y1): (f32, f32)) {
        self.quad(vec3(x0, y0, z), vec3(x1, y0, z), vec3(x1, y1, z), vec3(x0, y1, z));
    }
}

/// A closed cushion in local coordinates: width along x, thickness along y,
/// depth along z (half extents `half`). Top and bottom are heightfields
/// `±half.y · bulge(u, v)` over `u, v ∈ [-1, 1]` that meet at the rim, where
/// `bulge` must be 0; their shared rim vertices are bit-identical, so the
/// seam is closed. The xz projection is a regular grid, so no triangle
/// collapses.
fn cushion(half: Vec3, nu: u32, nv: u32, bulge: fn(f32, f32) -> f32) -> Mesh {
    let mut m = Mesh::default();
    for (sign, flip) in [(1.0, false), (-1.0, true)] {
        m.grid(nu, nv, flip, |s, t| {
            let (u, v) = (2.0 * s - 1.0, 2.0 * t - 1.0);
            vec3(u * half.x, sign * half.y * bulge(u, v), v * half.z)
        });
    }
    m
}

/// A plump pillow: full in the middle, falling steeply to a seam at the rim.
fn pillow_bulge(u: f32, v: f32) -> f32 {
    ((1.0 - u.powi(4)) * (1.0 - v.powi(4))).max(0.0).sqrt()
}

/// Buttons of the tufted headboard, in its cushion's `(u, v)` coordinates.
fn tuft_buttons() -> impl Iterator<Item = (f32, f32)> {
    (0..7).flat_map(|i| [-0.45f32, 0.05, 0.55].map(move |v| (-0.75 + 0.25 * i as f32, v)))
}

/// The headboard's padding: a pillow pulled in at each button.
fn tufted_bulge(u: f32, v: f32) -> f32 {
    let dimples: f32 = tuft_buttons()
        .map(|(bu, bv)| (-((u - bu).powi(2) * 60.0 + (v - bv).powi(2) * 40.0)).exp())
        .sum();
    pillow_bulge(u, v) * (1.0 - 0.55 * dimples.min(1.0))
}

/// A cloth's cross-section along one axis, for a cloth lying on a flat top
/// of half-width `half` and hanging `hang[0]` (low end) and `hang[1]` (high
/// end) over the edges: the point at fraction `s` of the cloth's length lies
/// at `offset` from the top's centre, `drop` below it. The edges are rounded,
/// and the hanging parts slant slightly outwards so that `offset` is strictly
/// increasing in `s`, which keeps every grid cell of the cloth non-degenerate.
fn drape(s: f32, half: f32, hang: [f32; 2]) -> (f32, f32) {
    let arc = FRAC_PI_2 * DRAPE_ROUND;
    let flat = half - DRAPE_ROUND;
    let side = |h: f32| flat + arc + (h - DRAPE_ROUND);
    let (lo, hi) = (side(hang[0]), side(hang[1]));
    let d = s * (lo + hi) - lo; // signed distance along the cloth from the centre
    let (sign, e) = if d < 0.0 { (-1.0, -d) } else { (1.0, d) };
    let (offset, drop) = if e <= flat {
        (e, 0.0)
    } else if e <= flat + arc {
        let a = (e - flat) / DRAPE_ROUND;
        (flat + DRAPE_ROUND * a.sin(), DRAPE_ROUND * (1.0 - a.cos()))
    } else {
        let e = e - flat - arc;
        (half + 0.1 * e, DRAPE_ROUND + e)
    };
    (sign * offset, drop)
}

/// Radius of the rounded edge where a cloth turns over the edge of its top.
const DRAPE_ROUND: f32 = 0.04;

/// A cloth over a bed: top centre, half extents of the top (x, z), how far
/// it hangs over the sides (x) and over the head and foot ends (z), its grid
/// cells (x, z), and a phase that shifts its wrinkles so two cloths differ.
struct Cloth {
    top_centre: Vec3,
    half: [f32; 2],
    hang_x: f32,
    hang_z: [f32; 2],
    cells: [u32; 2],
    phase: f32,
}

/// A draped cloth (duvet, throw): one open grid, wrinkled on top, folded
/// where it hangs.
fn cloth(m: &mut Mesh, c: &Cloth) {
    m.grid(c.cells[0], c.cells[1], false, |s, t| {
        let (ox, dx) = drape(s, c.half[0], [c.hang_x, c.hang_x]);
        let (oz, dz) = drape(t, c.half[1], c.hang_z);
        let x = c.top_centre.x + ox;
        let z = c.top_centre.z + oz;
        let drop = dx.max(dz);
        // Soft wrinkles on the top, fading out over the rounded edge.
        let on_top = (1.0 - drop / DRAPE_ROUND).clamp(0.0, 1.0);
        let wrinkle = 0.009 * (5.3 * x + 1.7 * z + c.phase).sin() * (3.1 * z - 0.8 * x).sin()
            + 0.004 * (11.0 * x + 7.0 * z + c.phase).sin();
        // Hanging parts fold sideways instead; amplitude / hang stays below
        // the drape's outward slant, so the grid never folds onto itself.
        let fold_x = 0.012 * (9.0 * z + c.phase).sin() * (dx / c.hang_x).min(1.0);
        let fold_z = 0.012 * (9.0 * x + c.phase).sin() * (dz / c.hang_z[1]).min(1.0);
        vec3(
            x + fold_x * ox.signum(),
            c.top_centre.y - drop + wrinkle * on_top,
            z + fold_z * oz.signum(),
        )
    });
}

/// A uniform number in `[0, 1)` from two integers (splitmix64's finaliser):
/// the scene's only source of variety, fixed so the scene is reproducible.
fn hash01(a: u32, b: u32) -> f32 {
    let mut z = (u64::from(a) << 32 | u64::from(b)).wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 40) as f32 / (1u64 << 24) as f32
}

/// The thin wall of an open lamp shade as a closed lathe profile: a frustum
/// from radius `bottom` to `top` over `height`, `wall` thick, open at both
/// ends (light leaves only through the two openings).
fn drum_shade_profile(bottom: f32, top: f32, height: f32, wall: f32) -> [(f32, f32); 5] {
    [
        (bottom, 0.0),
        (top, height),
        (top - wall, height),
        (bottom - wall, 0.0),
        (bottom, 0.0),
    ]
}

// ---------------------------------------------------------------------------
// The room and its furniture
// ---------------------------------------------------------------------------

/// Floor, ceiling, four walls (the right one with the window opening), a
/// door, skirting boards and a picture above the bed.
fn room(m: &mut Mesh) {
    let Vec3 { x: w, y: h, z: d } = ROOM;
    m.rect_y(0.0, (0.0, w), (0.0, d));
    m.rect_y(h, (0.0, w), (0.0, d));
    m.rect_z(0.0, (0.0, w), (0.0, h));
    m.rect_z(d, (0.0, w), (0.0, h));
    m.rect_x(0.0, (0.0, h), (0.0, d));
    // Right wall, around the window opening.
    let (z0, z1) = WINDOW_Z;
    let (y0, y1) = WINDOW_Y;
    m.rect_x(w, (0.0, h), (0.0, z0));
    m.rect_x(w, (0.0, h), (z1, d));
    m.rect_x(w, (0.0, y0), (z0, z1));
    m.rect_x(w, (y1, h), (z0, z1));
    // Skirting boards.
    let (sk, t) = (0.08, 0.012);
    m.cuboid(vec3(0.0, 0.0, 0.0), vec3(w, sk, t));
    m.cuboid(vec3(0.0, 0.0, d - t), vec3(w, sk, d));
    m.cuboid(vec3(0.0, 0.0, t), vec3(t, sk, d - t));
    m.cuboid(vec3(w - t, 0.0, t), vec3(w, sk, d - t));
    // Door in the front wall, behind the camera.
    m.cuboid(vec3(0.35, 0.0, d - 0.04), vec3(1.25, 2.05, d - t));
    m.cuboid(vec3(0.28, 0.0, d - 0.03), vec3(0.35, 2.12, d));
    m.cuboid(vec3(1.25, 0.0, d - 0.03), vec3(1.32, 2.12, d));
    m.cuboid(vec3(0.35, 2.05, d - 0.03), vec3(1.25, 2.12, d));
    m.rod(vec3(1.15, 1.0, d - 0.04), vec3(1.15, 1.0, d - 0.1), 0.01, 10);
    m.rod(vec3(1.15, 1.0, d - 0.1), vec3(1.04, 1.0, d - 0.1), 0.01, 10);
    // A framed picture on the back wall above the headboard.
    let (px, py) = ((1.65, 2.55), (1.55, 2.1));
    m.cuboid(
        vec3(px.0 + 0.04, py.0 + 0.04, 0.002),
        vec3(px.1 - 0.04, py.1 - 0.04, 0.012),
    );
    m.cuboid(vec3(px.0, py.0, 0.002), vec3(px.1, py.0 + 0.04, 0.03));
    m.cuboid(vec3(px.0, py.1 - 0.04, 0.002), vec3(px.1, py.1, 0.03));
    m.cuboid(
        vec3(px.0, py.0 + 0.04, 0.002),
        vec3(px.0 + 0.04, py.1 - 0.04, 0.03),
    );
    m.cuboid(
        vec3(px.1 - 0.04, py.0 + 0.04, 0.002),
        vec3(px.1, py.1 - 0.04, 0.03),
    );
}

/// The window: the opening's reveal through the wall, a frame with a
/// mullion and transom at its outer face, and a sill inside.
fn window(m: &mut Mesh) {
    let w = ROOM.x;
    let (z0, z1) = WINDOW_Z;
    let (y0, y1) = WINDOW_Y;
    let depth = 0.2;
    m.rect_y(y0, (w, w + depth), (z0, z1));
    m.rect_y(y1, (w, w + depth), (z0, z1));
    m.rect_z(z0, (w, w + depth), (y0, y1));
    m.rect_z(z1, (w, w + depth), (y0, y1));
    let (fx0, fx1, f) = (w + 0.12, w + 0.17, 0.05);
    m.cuboid(vec3(fx0, y0, z0), vec3(fx1, y0 + f, z1));
    m.cuboid(vec3(fx0, y1 - f, z0), vec3(fx1, y1, z1));
    m.cuboid(vec3(fx0, y0 + f, z0), vec3(fx1, y1 - f, z0 + f));
    m.cuboid(vec3(fx0, y0 + f, z1 - f), vec3(fx1, y1 - f, z1));
    let zm = 0.5 * (z0 + z1);
    m.cuboid(vec3(fx0, y0 + f, zm - 0.02), vec3(fx1, y1 - f, zm + 0.02));
    m.cuboid(vec3(fx0, 1.55, z0 + f), vec3(fx1, 1.59, z1 - f));
    m.cuboid(
        vec3(w - 0.14, y0 - 0.04, z0 - 0.08),
        vec3(w + 0.02, y0, z1 + 0.08),
    );
}

/// Double bed against the back wall: frame, mattress, duvet and a throw,
/// pillows and cushions, and a tufted headboard with a shelf-like top ledge
/// that meets the wall, so the cove light behind it cannot shine straight up.
fn bed(m: &mut Mesh) {
    // Frame: side rails, foot rail, slat base, legs.
    m.cuboid(vec3(1.28, 0.12, 0.13), vec3(1.34, 0.32, 2.28));
    m.cuboid(vec3(2.86, 0.12, 0.13), vec3(2.92, 0.32, 2.28));
    m.cuboid(vec3(1.34, 0.12, 2.22), vec3(2.86, 0.32, 2.28));
    m.cuboid(vec3(1.34, 0.26, 0.14), vec3(2.86, 0.3, 2.22));
    for (x, z) in [(1.31, 2.25), (2.89, 2.25), (1.31, 1.2), (2.89, 1.2)] {
        m.lathe(
            vec3(x, 0.0, z),
            &[(0.0, 0.0), (0.03, 0.0), (0.035, 0.12), (0.0, 0.12)],
            16,
        );
    }
    m.cuboid(vec3(1.36, 0.3, 0.15), vec3(2.84, 0.54, 2.2));

    // Headboard: two posts, a panel standing 7 cm off the wall, and a top
    // ledge reaching back to the wall.
    m.cuboid(vec3(1.2, 0.0, 0.04), vec3(1.28, 1.3, 0.14));
    m.cuboid(vec3(2.92, 0.0, 0.04), vec3(3.0, 1.3, 0.14));
    m.cuboid(vec3(1.28, 0.15, 0.07), vec3(2.92, 1.25, 0.12));
    m.cuboid(vec3(1.15, 1.25, 0.0), vec3(3.05, 1.29, 0.2));
    // Tufted padding on the panel's front: local y (thickness) points to +z.
    let pad_half = vec3(0.8, 0.035, 0.5);
    let pad_place = placement(Quat::from_rotation_x(FRAC_PI_2), vec3(2.1, 0.72, 0.12));
    for (u, v) in tuft_buttons() {
        let local = vec3(u * pad_half.x, pad_half.y * tufted_bulge(u, v), v * pad_half.z);
        m.ellipsoid(pad_place(local), vec3(0.012, 0.012, 0.008), 10, 6);
    }
    m.extend_mapped(cushion(pad_half, 56, 32, tufted_bulge), pad_place);

    // Duvet from below the pillows to past the foot, then a throw across the foot.
    cloth(
        m,
        &Cloth {
            top_centre: vec3(2.1, 0.6, 1.395),
            half: [0.78, 0.845],
            hang_x: 0.26,
            hang_z: [0.05, 0.26],
            cells: [112, 112],
            phase: 0.0,
        },
    );
    cloth(
        m,
        &Cloth {
            top_centre: vec3(2.1, 0.615, 2.0),
            half: [0.8, 0.26],
            hang_x: 0.22,
            hang_z: [0.04, 0.22],
            cells: [110, 40],
            phase: 1.3,
        },
    );

    // Two pillows leaning on the headboard, two cushions leaning on them.
    let pillow = || cushion(vec3(0.32, 0.075, 0.21), 40, 28, pillow_bulge);
    let lean = Quat::from_rotation_x(-110f32.to_radians());
    for x in [1.72, 2.48] {
        m.extend_mapped(pillow(), placement(lean, vec3(x, 0.74, 0.34)));
    }
    let small = || cushion(vec3(0.2, 0.06, 0.2), 28, 28, pillow_bulge);
    for (x, yaw) in [(1.9f32, 0.18f32), (2.32, -0.12)] {
        let r = Quat::from_rotation_y(yaw) * Quat::from_rotation_x(-105f32.to_radians());
        m.extend_mapped(small(), placement(r, vec3(x, 0.79, 0.55)));
    }
}

/// A bedside table with two drawers, its left edge at `x0`, back to the wall.
fn nightstand(m: &mut Mesh, x0: f32) {
    let (z0, x1) = (0.04, x0 + 0.5);
    let z1 = z0 + 0.44;
    for (x, z) in [
        (x0 + 0.04, z0 + 0.04),
        (x1 - 0.04, z0 + 0.04),
        (x0 + 0.04, z1 - 0.04),
        (x1 - 0.04, z1 - 0.04),
    ] {
        m.lathe(
            vec3(x, 0.0, z),
            &[(0.0, 0.0), (0.016, 0.0), (0.022, 0.1), (0.0, 0.1)],
            12,
        );
    }
    m.cuboid(vec3(x0 + 0.01, 0.1, z0), vec3(x1 - 0.01, 0.53, z1));
    m.cuboid(vec3(x0, 0.53, z0), vec3(x1, 0.56, z1 + 0.02));
    for (ya, yb) in [(0.12, 0.31), (0.33, 0.51)] {
        m.cuboid(vec3(x0 + 0.03, ya, z1), vec3(x1 - 0.03, yb, z1 + 0.018));
        m.ellipsoid(
            vec3(0.5 * (x0 + x1), 0.5 * (ya + yb), z1 + 0.03),
            Vec3::splat(0.016),
            12,
            8,
        );
    }
}

/// Table lamp standing on `base`: a turned vase, a stem, a socket, and a
/// drum shade open at top and bottom held by three spokes. The bulb
/// ([`TABLE_LAMP_LIGHT`]) floats above the socket inside the shade.
fn table_lamp(m: &mut Mesh, base: Vec3) {
    let up = |y: f32| base + Vec3::Y * y;
    let vase = [
        (0.0, 0.0),
        (0.085, 0.0),
        (0.095, 0.02),
        (0.105, 0.08),
        (0.095, 0.15),
        (0.06, 0.21),
        (0.03, 0.24),
        (0.03, 0.27),
        (0.0, 0.27),
    ];
    m.lathe(base, &vase, 40);
    m.cylinder(up(0.27), 0.008, 0.15, 12);
    m.cylinder(up(0.42), 0.02, 0.05, 16);
    m.lathe(up(0.34), &drum_shade_profile(0.19, 0.13, 0.26, 0.005), 64);
    for k in 0..3 {
        let a = TAU * k as f32 / 3.0 + 0.4;
        let radial = vec3(a.cos(), 0.0, a.sin());
        m.rod(up(0.43) + radial * 0.02, up(0.36) + radial * 0.175, 0.003, 6);
    }
}

/// Things on the right nightstand: an alarm clock, a book stack, a glass.
fn bedside_clutter(m: &mut Mesh, top: Vec3) {
    m.cuboid(top + vec3(0.02, 0.0, -0.12), top + vec3(0.14, 0.09, -0.06));
    m.cylinder(top + vec3(0.08, 0.09, -0.09), 0.01, 0.012, 10);
    for (k, (w, d, h)) in [
        (0.17f32, 0.24f32, 0.035f32),
        (0.15, 0.22, 0.03),
        (0.16, 0.23, 0.04),
    ]
    .into_iter()
    .enumerate()
    {
        let y = top.y + [0.0, 0.035, 0.065][k];
        let c = top + vec3(-0.1, 0.0, 0.04 + 0.01 * k as f32);
        m.cuboid(
            vec3(c.x - 0.5 * w, y, c.z - 0.5 * d),
            vec3(c.x + 0.5 * w, y + h, c.z + 0.5 * d),
        );
    }
    let glass = [
        (0.0, 0.0),
        (0.03, 0.0),
        (0.034, 0.11),
        (0.031, 0.11),
        (0.027, 0.006),
        (0.0, 0.006),
    ];
    m.lathe(top + vec3(0.12, 0.0, 0.1), &glass, 24);
}

/// A pendant lamp: ceiling canopy, cord, a bell shade closed at the top and
/// open at the bottom rim `rim`, and a socket inside. The bulb
/// ([`PENDANT_LIGHT`]) hangs below the socket inside the bell.
fn pendant_lamp(m: &mut Mesh, rim: Vec3) {
    let ceiling = vec3(rim.x, ROOM.y, rim.z);
    m.cylinder(ceiling - Vec3::Y * 0.04, 0.06, 0.04, 24);
    m.rod(rim + Vec3::Y * 0.355, ceiling - Vec3::Y * 0.04, 0.004, 8);
    let bell = [
        (0.16, 0.0),
        (0.145, 0.1),
        (0.11, 0.24),
        (0.06, 0.33),
        (0.0, 0.36),
        (0.0, 0.35),
        (0.055, 0.322),
        (0.104, 0.236),
        (0.139, 0.098),
        (0.154, 0.0),
        (0.16, 0.0),
    ];
    m.lathe(rim, &bell, 64);
    m.cylinder(rim + Vec3::Y * 0.25, 0.022, 0.08, 16);
}

/// A two-door wardrobe against the right wall: carcass, hat shelf, hanging
/// rail with clothes on hangers, the left door shut and the right one ajar.
fn wardrobe(m: &mut Mesh) {
    let (x0, x1, z0, z1, top, t) = (3.62, ROOM.x, 1.0, 2.2, 2.1, 0.02);
    m.cuboid(vec3(x0, 0.0, z0), vec3(x1, top, z0 + t));
    m.cuboid(vec3(x0, 0.0, z1 - t), vec3(x1, top, z1));
    m.cuboid(vec3(x0, top - t, z0 + t), vec3(x1, top, z1 - t));
    m.cuboid(vec3(x0, 0.08, z0 + t), vec3(x1, 0.08 + t, z1 - t));
    m.cuboid(vec3(x0 + 0.03, 0.0, z0 + t), vec3(x1, 0.08, z1 - t));
    m.cuboid(vec3(x1 - t, 0.1, z0 + t), vec3(x1, top - t, z1 - t));
    m.cuboid(vec3(x0 + 0.02, 1.9, z0 + t), vec3(x1 - t, 1.92, z1 - t));
    let rail_x = 0.5 * (x0 + x1);
    m.rod(vec3(rail_x, 1.8, z0 + t), vec3(rail_x, 1.8, z1 - t), 0.012, 12);
    for k in 0..9 {
        let z = z0 + 0.1 + 0.125 * k as f32;
        let length = 0.6 + 0.5 * hash01(7, k);
        m.rod(vec3(rail_x, 1.74, z), vec3(rail_x, 1.81, z), 0.003, 6);
        m.rod(vec3(x0 + 0.08, 1.72, z), vec3(rail_x, 1.76, z), 0.005, 6);
        m.rod(vec3(x1 - 0.08, 1.72, z), vec3(rail_x, 1.76, z), 0.005, 6);
        m.cuboid(
            vec3(x0 + 0.07, 1.73 - length, z - 0.012),
            vec3(x1 - 0.07, 1.73, z + 0.012),
        );
    }
    // Doors hang in front of the carcass (x just below x0).
    let zm = 0.5 * (z0 + z1);
    m.cuboid(vec3(x0 - t, 0.09, z0), vec3(x0, top, zm - 0.002));
    m.rod(
        vec3(x0 - 0.05, 0.95, zm - 0.05),
        vec3(x0 - 0.05, 1.25, zm - 0.05),
        0.008,
        8,
    );
    let mut door = Mesh::default();
    door.cuboid(vec3(x0 - t, 0.09, zm + 0.002), vec3(x0, top, z1));
    door.rod(
        vec3(x0 - 0.05, 0.95, zm + 0.05),
        vec3(x0 - 0.05, 1.25, zm + 0.05),
        0.008,
        8,
    );
    // Ajar: swung 35° about the hinge at the door's outer corner.
    let hinge = vec3(x0 - t, 0.0, z1);
    let swing = Quat::from_rotation_y(35f32.to_radians());
    m.extend_mapped(door, |p| hinge + swing * (p - hinge));
}

/// A row of books (and the odd box or lying stack) standing on a shelf on
/// the left wall, spines flush with the shelf's `front` edge, between `z0`
/// and `z1`, on a shelf top at height `y`, at most `max_h` tall.
fn book_row(m: &mut Mesh, front: f32, (z0, z1): (f32, f32), y: f32, max_h: f32, seed: u32) {
    let mut z = z0 + 0.005;
    for k in 0.. {
        let r = |n: u32| hash01(seed, 8 * k + n);
        let kind = r(0);
        if kind < 0.08 {
            // A storage box.
            let d = (0.2 + 0.08 * r(3)).min(front - 0.01);
            let (w, h) = (0.16 + 0.1 * r(1), (0.1 + 0.1 * r(2)).min(max_h));
            if z + w > z1 {
                break;
            }
            m.cuboid(vec3(front - d, y, z), vec3(front - 0.005, y + h, z + w));
            z += w + 0.01;
        } else if kind < 0.15 {
            // A short stack of books lying flat.
            let w = 0.17 + 0.05 * r(1);
            if z + w > z1 {
                break;
            }
            let mut top = y;
            for j in 0..2 + (r(2) * 3.0) as u32 {
                let h = 0.025 + 0.025 * hash01(seed ^ 0x5a5a, 8 * k + j);
                let inset = 0.01 * j as f32;
                m.cuboid(
                    vec3(front - 0.2 + inset, top, z + inset),
                    vec3(front - inset, top + h, z + w - inset),
                );
                top += h;
            }
            z += w + 0.01;
        } else {
            let thick = 0.018 + 0.032 * r(1);
            let h = (0.17 + 0.11 * r(2)).min(max_h);
            let d = 0.14 + 0.07 * r(3);
            if z + thick > z1 {
                break;
            }
            m.cuboid(vec3(front - d, y, z), vec3(front, y + h, z + thick));
            z += thick + 0.002 + if r(4) < 0.1 { 0.04 + 0.05 * r(5) } else { 0.0 };
        }
    }
}

/// A tall bookcase against the left wall, five shelves full of books.
fn bookcase(m: &mut Mesh) {
    let (d, z0, z1, top, t) = (0.34, 0.85, 1.85, 1.95, 0.02);
    m.cuboid(vec3(0.0, 0.0, z0), vec3(d, top, z0 + t));
    m.cuboid(vec3(0.0, 0.0, z1 - t), vec3(d, top, z1));
    m.cuboid(vec3(0.0, 0.0, z0 + t), vec3(0.01, top, z1 - t));
    m.cuboid(vec3(0.0, top - t, z0 + t), vec3(d, top, z1 - t));
    m.cuboid(vec3(d - 0.02, 0.0, z0 + t), vec3(d, 0.06, z1 - t));
    let shelves = [0.06, 0.42, 0.78, 1.14, 1.5, top - t];
    for (i, pair) in shelves.windows(2).enumerate() {
        let (y, next) = (pair[0], pair[1]);
        m.cuboid(vec3(0.01, y, z0 + t), vec3(d, y + t, z1 - t));
        book_row(
            m,
            d - 0.01,
            (z0 + t, z1 - t),
            y + t,
            next - y - t - 0.02,
            i as u32,
        );
    }
    // On top: two boxes and a globe on a stand.
    m.cuboid(vec3(0.04, top, z0 + 0.05), vec3(0.3, top + 0.18, z0 + 0.35));
    m.cuboid(vec3(0.06, top + 0.18, z0 + 0.08), vec3(0.28, top + 0.3, z0 + 0.3));
    m.lathe(
        vec3(0.17, top, z1 - 0.2),
        &[(0.0, 0.0), (0.07, 0.0), (0.02, 0.03), (0.01, 0.1), (0.0, 0.1)],
        24,
    );
    m.ellipsoid(vec3(0.17, top + 0.22, z1 - 0.2), Vec3::splat(0.13), 32, 20);
}

/// A writing desk against the left wall, with a drawer pedestal, a monitor,
/// a keyboard, a mug and papers.
fn desk(m: &mut Mesh) {
    let (d, z0, z1, y) = (0.7, 2.45, 3.85, 0.72);
    m.cuboid(vec3(0.0, y, z0), vec3(d, y + 0.03, z1));
    m.cuboid(vec3(d - 0.05, 0.0, z0 + 0.01), vec3(d - 0.01, y, z0 + 0.05));
    m.cuboid(vec3(0.01, 0.0, z0 + 0.01), vec3(0.05, y, z0 + 0.05));
    m.cuboid(vec3(0.02, 0.3, z0 + 0.05), vec3(0.04, y, 3.38));
    m.cuboid(vec3(0.02, 0.0, 3.38), vec3(d - 0.02, y, z1 - 0.01));
    for (ya, yb) in [(0.03, 0.3), (0.32, 0.5), (0.52, 0.7)] {
        m.cuboid(vec3(d - 0.02, ya, 3.4), vec3(d, yb, z1 - 0.03));
        m.rod(
            vec3(d, 0.5 * (ya + yb), 3.55),
            vec3(d + 0.025, 0.5 * (ya + yb), 3.55),
            0.008,
            8,
        );
        m.rod(
            vec3(d + 0.025, 0.5 * (ya + yb), 3.55),
            vec3(d + 0.025, 0.5 * (ya + yb), 3.7),
            0.008,
            8,
        );
        m.rod(
            vec3(d, 0.5 * (ya + yb), 3.7),
            vec3(d + 0.025, 0.5 * (ya + yb), 3.7),
            0.008,
            8,
        );
    }
    let top = y + 0.03;
    m.cuboid(vec3(0.12, top, 2.85), vec3(0.3, top + 0.01, 3.05));
    m.cuboid(vec3(0.17, top + 0.01, 2.93), vec3(0.2, top + 0.2, 2.97));
    m.cuboid(vec3(0.2, top + 0.12, 2.68), vec3(0.23, top + 0.45, 3.22));
    m.cuboid(vec3(0.36, top, 2.72), vec3(0.52, top + 0.02, 3.18));
    let mug = [
        (0.0, 0.0),
        (0.04, 0.0),
        (0.042, 0.095),
        (0.037, 0.095),
        (0.035, 0.008),
        (0.0, 0.008),
    ];
    m.lathe(vec3(0.48, top, 3.5), &mug, 24);
    m.rod(
        vec3(0.48, top + 0.025, 3.54),
        vec3(0.48, top + 0.075, 3.54),
        0.006,
        6,
    );
    for k in 0..6 {
        let dz = 0.01 * hash01(11, k);
        m.cuboid(
            vec3(0.3, top + 0.003 * k as f32, 3.6 + dz),
            vec3(0.6, top + 0.003 * (k + 1) as f32, 3.81 + dz),
        );
    }
}

/// A spindle-back chair in local coordinates: seat centre over the origin,
/// front facing -x (towards the desk), back on the +x side.
fn chair() -> Mesh {
    let mut m = Mesh::default();
    let seat = 0.44;
    m.cuboid(vec3(-0.22, seat, -0.22), vec3(0.22, seat + 0.03, 0.22));
    let pad = cushion(vec3(0.2, 0.03, 0.2), 24, 24, pillow_bulge);
    m.extend_mapped(pad, |p| p + vec3(0.0, seat + 0.035, 0.0));
    // Splayed legs: their feet are cut square to the leg, so lift them 2 mm
    // to keep the tilted foot above the floor.
    let legs = [(-1.0, -1.0), (-1.0, 1.0), (1.0, 1.0), (1.0, -1.0)].map(|(sx, sz)| {
        (
            vec3(0.19 * sx, seat, 0.19 * sz),
            vec3(0.21 * sx, 0.002, 0.21 * sz),
        )
    });
    for (top, foot) in legs {
        m.rod(foot, top, 0.017, 12);
    }
    for k in 0..4 {
        let (a, b) = (
            legs[k].1.lerp(legs[k].0, 0.35),
            legs[(k + 1) % 4].1.lerp(legs[(k + 1) % 4].0, 0.35),
        );
        m.rod(a, b, 0.01, 10);
    }
    for sz in [-0.19, 0.19] {
        m.rod(vec3(0.19, seat + 0.03, sz), vec3(0.25, 0.98, sz), 0.017, 12);
    }
    m.rod(vec3(0.245, 0.93, -0.21), vec3(0.245, 0.93, 0.21), 0.025, 16);
    for k in 0..5 {
        let z = -0.12 + 0.06 * k as f32;
        m.rod(vec3(0.19, seat + 0.03, z), vec3(0.243, 0.91, z), 0.008, 10);
    }
    m
}

/// Two wall shelves above the desk, with brackets, books and boxes.
fn wall_shelves(m: &mut Mesh) {
    let (d, z0, z1, t) = (0.24, 2.5, 3.8, 0.025);
    for (i, y) in [1.32f32, 1.7].into_iter().enumerate() {
        m.cuboid(vec3(0.0, y, z0), vec3(d, y + t, z1));
        for z in [z0 + 0.15, z1 - 0.15] {
            m.cuboid(vec3(0.0, y - 0.15, z - 0.01), vec3(0.02, y, z + 0.01));
            m.cuboid(vec3(0.02, y - 0.02, z - 0.01), vec3(d - 0.04, y, z + 0.01));
        }
        book_row(m, d - 0.005, (z0 + 0.02, z1 - 0.02), y + t, 0.3, 10 + i as u32);
    }
}

/// A rug under the foot of the bed: a gently raised pile with a diamond
/// pattern, its edge sloping down to just above the floor, fringed at both
/// ends.
fn rug(m: &mut Mesh) {
    let (x0, x1, z0, z1) = (1.0, 3.2, 1.3, 3.5);
    m.grid(80, 72, false, |s, t| {
        let (x, z) = (x0 + (x1 - x0) * s, z0 + (z1 - z0) * t);
        let rim = ((x - x0).min(x1 - x).min(z - z0).min(z1 - z) / 0.03).min(1.0);
        let rim = 1.0 - (1.0 - rim).powi(2);
        let pattern = ((x - x0) * 28.0).cos() * ((z - z0) * 28.0).cos();
        vec3(x, 0.002 + rim * (0.01 + 0.0025 * pattern), z)
    });
    for z in [z0, z1] {
        let out = if z == z0 { -1.0 } else { 1.0 };
        for k in 0..44 {
            let x = x0 + 0.03 + 0.0495 * k as f32;
            let (za, zb) = (z, z + out * (0.05 + 0.02 * hash01(13, k)));
            m.cuboid(vec3(x, 0.0005, za.min(zb)), vec3(x + 0.008, 0.0035, za.max(zb)));
        }
    }
}

/// Two pleated curtains beside the window, on a rod with finials.
fn curtains(m: &mut Mesh) {
    let w = ROOM.x;
    for (z0, z1, phase) in [(2.6f32, 3.15f32, 0.0f32), (3.95, 4.5, 1.9)] {
        m.grid(36, 56, false, |s, t| {
            let z = z0 + (z1 - z0) * s;
            let y = 0.03 + 2.39 * t;
            let pleat = 0.5 + 0.5 * (TAU * 5.0 * s + phase).sin();
            // The hem swings out a little further than the gathered top.
            vec3(w - 0.05 - 0.07 * pleat - 0.03 * (1.0 - t), y, z)
        });
    }
    m.rod(vec3(w - 0.09, 2.45, 2.5), vec3(w - 0.09, 2.45, 4.55), 0.012, 12);
    for z in [2.5, 4.55] {
        m.ellipsoid(vec3(w - 0.09, 2.45, z), Vec3::splat(0.025), 12, 8);
        m.rod(
            vec3(w - 0.09, 2.45, z + if z < 3.0 { 0.1 } else { -0.1 }),
            vec3(w, 2.45, z),
            0.008,
            8,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;
    use srdh_core::{occluded_brute_force, PreparedRay, Ray};

    fn bounds(triangles: &[Triangle]) -> (Vec3, Vec3) {
        triangles
            .iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), t| {
                (lo.min(Vec3::from(t.min())), hi.max(Vec3::from(t.max())))
            })
    }

    fn inside_room(p: Vec3, margin: f32) -> bool {
        p.cmpgt(Vec3::splat(margin)).all() && p.cmplt(ROOM - Vec3::splat(margin)).all()
    }

    fn light_position(light: &Light) -> Vec3 {
        match *light {
            Light::Point { position } => DVec3::from(position).as_vec3(),
            Light::Quad {
                corner,
                edge_u,
                edge_v,
            } => (DVec3::from(corner) + 0.5 * (DVec3::from(edge_u) + DVec3::from(edge_v))).as_vec3(),
        }
    }

    /// Occlusion of the shadow rays of an `n × n` image, made as FORMATS.md
    /// says, all by brute force: (occluded, total) per light.
    fn shadow_ray_occlusion(scene: &Scene, n: u32) -> Vec<(usize, usize)> {
        let tris = &scene.triangles;
        let (lo, hi) = bounds(tris);
        let scale = (hi - lo).length();
        let cam = scene.camera;
        let eye = DVec3::from(cam.eye).as_vec3();
        let forward = (DVec3::from(cam.target).as_vec3() - eye).normalize();
        let right = forward.cross(DVec3::from(cam.up).as_vec3()).normalize();
        let up = right.cross(forward);
        let tan = (0.5 * cam.fov_y_deg).to_radians().tan() as f32;
        let lights: Vec<Vec3> = scene.lights.iter().map(light_position).collect();
        let per_pixel: Vec<Option<Vec<bool>>> = (0..n * n)
            .into_par_iter()
            .map(|p| {
                let (px, py) = (p % n, p / n);
                let sx = (2.0 * (px as f32 + 0.5) / n as f32 - 1.0) * tan;
                let sy = (1.0 - 2.0 * (py as f32 + 0.5) / n as f32) * tan;
                let dir = forward + sx * right + sy * up;
                let prepared =
                    PreparedRay::new(&Ray::new(eye.to_array(), dir.to_array(), 0.0, f32::INFINITY));
                let (t, hit) = tris
                    .iter()
                    .filter_map(|tri| tri.intersect(&prepared).map(|t| (t, tri)))
                    .min_by(|a, b| a.0.total_cmp(&b.0))?;
                let [a, b, c] = hit.v.map(Vec3::from);
                let mut normal = (b - a).cross(c - a).normalize();
                if normal.dot(dir) > 0.0 {
                    normal = -normal;
                }
                let origin = eye + t * dir + 1e-4 * scale * normal;
                Some(
                    lights
                        .iter()
                        .map(|&l| {
                            let ray = Ray::new(origin.to_array(), (l - origin).to_array(), 0.0, 1.0 - 1e-4);
                            occluded_brute_force(tris, &ray)
                        })
                        .collect(),
                )
            })
            .collect();
        (0..lights.len())
            .map(|l| {
                let hits = per_pixel.iter().flatten();
                (hits.clone().filter(|o| o[l]).count(), hits.count())
            })
            .collect()
    }

    #[test]
    fn triangle_count_is_in_the_intended_range() {
        let n = demo_scene().triangles.len();
        println!("demo scene: {n} triangles");
        assert!((30_000..=120_000).contains(&n), "{n} triangles");
    }

    #[test]
    fn triangles_are_finite_and_have_nonzero_area() {
        for (i, t) in demo_scene().triangles.iter().enumerate() {
            assert!(t.is_finite(), "triangle {i}: {t:?}");
            // Nonzero in f32, where traversal works, and not merely rounding
            // noise: at least a square millimetre's hundredth.
            let [a, b, c] = t.v.map(Vec3::from);
            assert!(
                (b - a).cross(c - a).length() > 0.0,
                "triangle {i} is degenerate: {t:?}"
            );
            let [a, b, c] = t.v.map(|v| glam::DVec3::from(v.map(f64::from)));
            let area = 0.5 * (b - a).cross(c - a).length();
            assert!(area > 1e-8, "triangle {i} has area {area:e}: {t:?}");
        }
    }

    #[test]
    fn lights_and_camera_are_inside_the_room() {
        let scene = demo_scene();
        assert!((2..=3).contains(&scene.lights.len()));
        for light in &scene.lights {
            assert!(matches!(light, Light::Point { .. }));
            assert!(inside_room(light_position(light), 0.01), "{light:?}");
        }
        assert!(inside_room(DVec3::from(scene.camera.eye).as_vec3(), 0.1));
        assert!(inside_room(DVec3::from(scene.camera.target).as_vec3(), 0.1));
        assert_eq!(scene.camera.fov_y_deg, 60.0);
        // The walls are the mesh's outer limits, except the window reveal.
        let (lo, hi) = bounds(&scene.triangles);
        assert_eq!(lo, Vec3::ZERO);
        assert!(hi.cmple(ROOM + vec3(0.21, 0.0, 0.0)).all(), "{hi}");
    }

    #[test]
    fn the_scene_is_deterministic() {
        assert_eq!(demo_scene(), demo_scene());
    }

    /// Each shaded bulb sees out through its shade's opening and is blocked
    /// sideways by the shade; the cove light escapes along the wall and is
    /// hidden from the room by the headboard.
    #[test]
    fn lights_see_out_only_where_intended() {
        let scene = demo_scene();
        let blocked = |from: Vec3, to: Vec3| {
            occluded_brute_force(
                &scene.triangles,
                &Ray::new(from.to_array(), (to - from).to_array(), 0.0, 1.0),
            )
        };
        let cases = [
            (TABLE_LAMP_LIGHT.as_vec3(), Vec3::Y * 0.5, Vec3::X * 0.5),
            (PENDANT_LIGHT.as_vec3(), Vec3::NEG_Y * 0.5, Vec3::Z * 0.5),
            (HEADBOARD_LIGHT.as_vec3(), Vec3::NEG_X * 0.5, Vec3::Z * 0.5),
        ];
        for (light, open, shut) in cases {
            assert!(
                !blocked(light, light + open),
                "{light} cannot see out along {open}"
            );
            assert!(blocked(light, light + shut), "{light} is not hidden along {shut}");
        }
        // Straight up, the socket and the bell's closed top are in the way.
        let pendant = PENDANT_LIGHT.as_vec3();
        assert!(blocked(pendant, pendant + Vec3::Y * 0.5));
    }

    /// Brute force over a coarse image: the share of shadow rays that are
    /// blocked must be in the band that makes this a high-occlusion scene
    /// (the paper's Bedroom is 93%), and every light must matter.
    #[test]
    fn shadow_rays_from_the_camera_are_mostly_occluded() {
        let n = 32;
        let per_light = shadow_ray_occlusion(&demo_scene(), n);
        let (occ, total) = per_light
            .iter()
            .fold((0, 0), |(o, t), &(lo, lt)| (o + lo, t + lt));
        let fraction = occ as f64 / total as f64;
        for (i, &(o, t)) in per_light.iter().enumerate() {
            println!(
                "light {i}: {o}/{t} occluded ({:.1}%)",
                100.0 * o as f64 / t as f64
            );
            assert!(o < t, "light {i} lights nothing the camera sees");
        }
        println!(
            "{n}x{n}: {occ}/{total} shadow rays occluded ({:.1}%)",
            100.0 * fraction
        );
        assert!(total > (n * n) as usize, "too few primary hits: {total}");
        assert!((0.75..=0.95).contains(&fraction), "occluded fraction {fraction}");
    }

    #[test]
    fn obj_export_round_trips_exactly() {
        let triangles = &demo_scene().triangles[..2000];
        let mut bytes = Vec::new();
        write_obj(triangles, &mut bytes).unwrap();
        let text = String::from_utf8(bytes).unwrap();
        let mut vertices: Vec<[f32; 3]> = Vec::new();
        let mut read = Vec::new();
        for line in text.lines() {
            let mut words = line.split_whitespace();
            match words.next() {
                Some("v") => {
                    let v: Vec<f32> = words.map(|w| w.parse().unwrap()).collect();
                    vertices.push([v[0], v[1], v[2]]);
                }
                Some("f") => {
                    let f: Vec<usize> = words.map(|w| w.parse().unwrap()).collect();
                    assert_eq!(f.len(), 3);
                    read.push(Triangle::new(
                        vertices[f[0] - 1],
                        vertices[f[1] - 1],
                        vertices[f[2] - 1],
                    ));
                }
                _ => {}
            }
        }
        assert_eq!(read, triangles);
        assert!(vertices.len() < 3 * triangles.len(), "vertices are shared");
    }

    #[test]
    fn toml_export_describes_the_camera_and_lights() {
        let scene = demo_scene();
        let text = demo_scene_toml("bed \"room\".obj");
        let value: toml::Value = toml::from_str(&text).unwrap();
        assert_eq!(value["mesh"].as_str(), Some("bed \"room\".obj"));
        let floats = |v: &toml::Value| -> [f64; 3] {
            let a = v.as_array().unwrap();
            assert_eq!(a.len(), 3);
            [0, 1, 2].map(|i| a[i].as_float().unwrap())
        };
        let cam = &value["camera"];
        assert_eq!(floats(&cam["eye"]), scene.camera.eye);
        assert_eq!(floats(&cam["target"]), scene.camera.target);
        assert_eq!(floats(&cam["up"]), scene.camera.up);
        assert_eq!(cam["fov_y_deg"].as_float().unwrap(), scene.camera.fov_y_deg);
        let lights = value["lights"].as_array().unwrap();
        assert_eq!(lights.len(), scene.lights.len());
        for (l, want) in lights.iter().zip(&scene.lights) {
            assert_eq!(l["kind"].as_str(), Some("point"));
            assert_eq!(
                Light::Point {
                    position: floats(&l["position"])
                },
                *want
            );
        }
    }
}
