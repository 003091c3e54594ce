//! The geometry primitives: a triangle soup with boxes, surfaces of
//! revolution and parametric grids, and the cushions, cloths and shades
//! built from them.

use std::f32::consts::{FRAC_PI_2, PI, TAU};

use glam::{vec3, Quat, Vec3};
use srdh_core::Triangle;

/// A triangle soup under construction.
#[derive(Default)]
pub(super) struct Mesh {
    pub(super) triangles: Vec<Triangle>,
}

/// A rigid placement: rotate about the local origin, then move it to `origin`.
pub(super) fn placement(rotation: Quat, origin: Vec3) -> impl Fn(Vec3) -> Vec3 {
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
    pub(super) fn extend_mapped(&mut self, part: Mesh, f: impl Fn(Vec3) -> Vec3) {
        let map = |p: [f32; 3]| f(Vec3::from(p)).to_array();
        self.triangles.extend(
            part.triangles
                .iter()
                .map(|t| Triangle::new(map(t.v[0]), map(t.v[1]), map(t.v[2]))),
        );
    }

    /// A closed axis-aligned box, faces wound outwards.
    pub(super) fn cuboid(&mut self, min: Vec3, max: Vec3) {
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
    pub(super) fn lathe(&mut self, base: Vec3, profile: &[(f32, f32)], segments: u32) {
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
    pub(super) fn cylinder(&mut self, base: Vec3, radius: f32, height: f32, segments: u32) {
        self.lathe(
            base,
            &[(0.0, 0.0), (radius, 0.0), (radius, height), (0.0, height)],
            segments,
        );
    }

    /// A closed cylinder from `a` to `b` (legs, spindles, rails, cords).
    pub(super) fn rod(&mut self, a: Vec3, b: Vec3, radius: f32, segments: u32) {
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
    pub(super) fn ellipsoid(&mut self, centre: Vec3, radii: Vec3, around: u32, up: u32) {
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
    pub(super) fn grid(&mut self, nu: u32, nv: u32, flip: bool, f: impl Fn(f32, f32) -> Vec3) {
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
    pub(super) fn rect_x(&mut self, x: f32, (y0, y1): (f32, f32), (z0, z1): (f32, f32)) {
        self.quad(vec3(x, y0, z0), vec3(x, y0, z1), vec3(x, y1, z1), vec3(x, y1, z0));
    }

    /// Rectangle in the plane `y = y`.
    pub(super) fn rect_y(&mut self, y: f32, (x0, x1): (f32, f32), (z0, z1): (f32, f32)) {
        self.quad(vec3(x0, y, z0), vec3(x1, y, z0), vec3(x1, y, z1), vec3(x0, y, z1));
    }

    /// Rectangle in the plane `z = z`.
    pub(super) fn rect_z(&mut self, z: f32, (x0, x1): (f32, f32), (y0, y1): (f32, f32)) {
        self.quad(vec3(x0, y0, z), vec3(x1, y0, z), vec3(x1, y1, z), vec3(x0, y1, z));
    }
}

/// A closed cushion in local coordinates: width along x, thickness along y,
/// depth along z (half extents `half`). Top and bottom are heightfields
/// `±half.y · bulge(u, v)` over `u, v ∈ [-1, 1]` that meet at the rim, where
/// `bulge` must be 0; their shared rim vertices are bit-identical, so the
/// seam is closed. The xz projection is a regular grid, so no triangle
/// collapses.
pub(super) fn cushion(half: Vec3, nu: u32, nv: u32, bulge: fn(f32, f32) -> f32) -> Mesh {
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
pub(super) fn pillow_bulge(u: f32, v: f32) -> f32 {
    ((1.0 - u.powi(4)) * (1.0 - v.powi(4))).max(0.0).sqrt()
}

/// Buttons of the tufted headboard, in its cushion's `(u, v)` coordinates.
pub(super) fn tuft_buttons() -> impl Iterator<Item = (f32, f32)> {
    (0..7).flat_map(|i| [-0.45f32, 0.05, 0.55].map(move |v| (-0.75 + 0.25 * i as f32, v)))
}

/// The headboard's padding: a pillow pulled in at each button.
pub(super) fn tufted_bulge(u: f32, v: f32) -> f32 {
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
pub(super) struct Cloth {
    pub(super) top_centre: Vec3,
    pub(super) half: [f32; 2],
    pub(super) hang_x: f32,
    pub(super) hang_z: [f32; 2],
    pub(super) cells: [u32; 2],
    pub(super) phase: f32,
}

/// A draped cloth (duvet, throw): one open grid, wrinkled on top, folded
/// where it hangs.
pub(super) fn cloth(m: &mut Mesh, c: &Cloth) {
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
pub(super) fn hash01(a: u32, b: u32) -> f32 {
    let mut z = (u64::from(a) << 32 | u64::from(b)).wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 40) as f32 / (1u64 << 24) as f32
}

/// The thin wall of an open lamp shade as a closed lathe profile: a frustum
/// from radius `bottom` to `top` over `height`, `wall` thick, open at both
/// ends (light leaves only through the two openings).
pub(super) fn drum_shade_profile(bottom: f32, top: f32, height: f32, wall: f32) -> [(f32, f32); 5] {
    [
        (bottom, 0.0),
        (top, height),
        (top - wall, height),
        (bottom - wall, 0.0),
        (bottom, 0.0),
    ]
}
