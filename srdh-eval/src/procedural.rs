//! Procedural scenes of any size, for scale tests: generated in memory, so a
//! ten-million-triangle bake needs no ten-million-triangle OBJ file.
//!
//! The one kind so far is a city ([`city`]): a grid of lots, each with a
//! box-shaped building (some with a narrower tower on top) whose facades are
//! tessellated into one quad per floor and bay, on a flat ground quad. It is
//! lit by a distant "sun", a square sky light and a street lamp, and seen
//! from above one corner, so shadow rays cross streets, facades and roofs.
//!
//! A scene is named by a [`ProceduralSpec`] such as `city:10M` or
//! `city:250000:7` (`KIND:TRIANGLES[:SEED]`), which is what
//! `srdh bake --procedural` takes.

use srdh_build::raygen::splitmix64;
use srdh_build::scene::{Camera, Light, Scene};
use srdh_core::{Triangle, MAX_TRIANGLES};
use std::collections::TryReserveError;
use std::fmt;
use std::str::FromStr;

/// Side of one square lot, metres (a building plus half a street each side).
const LOT: f32 = 40.0;
/// Half the width of a street: buildings keep this far from a lot's edge.
const HALF_STREET: f32 = 5.0;
/// Height of one storey: one row of facade quads.
const STOREY: f32 = 3.5;
/// Width of one bay: one column of facade quads.
const BAY: f32 = 4.0;

/// A kind of procedural scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ProceduralKind {
    /// [`city`].
    City,
}

impl ProceduralKind {
    /// The name used in a spec.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            ProceduralKind::City => "city",
        }
    }
}

/// Which procedural scene to make: `KIND:TRIANGLES[:SEED]`.
///
/// `TRIANGLES` is a count, optionally with `_` separators and a `k` (10³) or
/// `M` (10⁶) suffix; it may not exceed [`MAX_TRIANGLES`]. `SEED` defaults
/// to 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ProceduralSpec {
    /// The kind of scene.
    pub kind: ProceduralKind,
    /// Exactly this many triangles.
    pub triangles: usize,
    /// Varies the layout; the same spec always gives the same scene.
    pub seed: u64,
}

/// Why a procedural spec was not understood.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum SpecError {
    /// The text does not have the shape `KIND:TRIANGLES[:SEED]`.
    #[error("{0:?} is not a procedural scene; expected KIND:TRIANGLES[:SEED], e.g. city:10M")]
    Shape(String),
    /// An unknown kind.
    #[error("unknown procedural scene kind {0:?} (known: city)")]
    UnknownKind(String),
    /// The triangle count is not a number.
    #[error("triangle count {0:?} is not a number (digits, optionally with a k or M suffix)")]
    BadCount(String),
    /// More triangles than a tree can index.
    #[error("{count} triangles exceed the limit of {limit}")]
    TooManyTriangles {
        /// The count asked for.
        count: u64,
        /// [`MAX_TRIANGLES`].
        limit: u32,
    },
    /// The seed is not a number.
    #[error("seed {0:?} is not a number")]
    BadSeed(String),
}

fn parse_count(text: &str) -> Result<u64, SpecError> {
    let bad = || SpecError::BadCount(text.to_owned());
    let digits: String = text.chars().filter(|&c| c != '_').collect();
    let (number, scale) = match digits.strip_suffix(['k', 'K']) {
        Some(n) => (n, 1_000),
        None => match digits.strip_suffix('M') {
            Some(n) => (n, 1_000_000),
            None => (digits.as_str(), 1),
        },
    };
    if number.is_empty() || !number.bytes().all(|b| b.is_ascii_digit()) {
        return Err(bad());
    }
    // Too many digits for u64 is certainly too many triangles.
    let value = number.parse::<u64>().unwrap_or(u64::MAX);
    Ok(value.saturating_mul(scale))
}

impl FromStr for ProceduralSpec {
    type Err = SpecError;

    fn from_str(text: &str) -> Result<Self, SpecError> {
        let parts: Vec<&str> = text.split(':').collect();
        let (kind, count, seed) = match parts[..] {
            [kind, count] => (kind, count, None),
            [kind, count, seed] => (kind, count, Some(seed)),
            _ => return Err(SpecError::Shape(text.to_owned())),
        };
        let kind = match kind {
            "city" => ProceduralKind::City,
            other => return Err(SpecError::UnknownKind(other.to_owned())),
        };
        let count = parse_count(count)?;
        if count > u64::from(MAX_TRIANGLES) {
            return Err(SpecError::TooManyTriangles {
                count,
                limit: MAX_TRIANGLES,
            });
        }
        let seed = match seed {
            None => 0,
            Some(s) => s.parse().map_err(|_| SpecError::BadSeed(s.to_owned()))?,
        };
        Ok(ProceduralSpec {
            kind,
            triangles: count as usize,
            seed,
        })
    }
}

impl fmt::Display for ProceduralSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.kind.name(), self.triangles, self.seed)
    }
}

/// A procedural scene whose triangles do not fit in memory.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{spec}: its {triangles} triangles need {bytes} bytes, more than can be allocated here")]
pub struct OutOfMemory {
    /// The spec asked for.
    pub spec: String,
    /// Its triangle count.
    pub triangles: usize,
    /// The bytes its triangle array needs.
    pub bytes: u128,
}

impl ProceduralSpec {
    /// Generate the scene.
    ///
    /// # Errors
    /// [`OutOfMemory`] when its triangle array cannot be allocated (a
    /// `city:2000M` for `city:2M` is 72 GB): an error, where an infallible
    /// allocation would abort the process.
    pub fn generate(&self) -> Result<Scene, OutOfMemory> {
        let scene = match self.kind {
            ProceduralKind::City => try_city(self.triangles, self.seed),
        };
        scene.map_err(|_| OutOfMemory {
            spec: self.to_string(),
            triangles: self.triangles,
            bytes: self.triangles as u128 * std::mem::size_of::<Triangle>() as u128,
        })
    }
}

/// Uniform in `[0, 1)` from a hash of `(seed, lot, salt)`.
fn uniform(seed: u64, lot: u64, salt: u64) -> f32 {
    let h = splitmix64(splitmix64(seed ^ splitmix64(lot)) ^ salt);
    (h >> 40) as f32 / (1u64 << 24) as f32
}

/// Collects triangles until the budget is spent.
struct Budget {
    triangles: Vec<Triangle>,
    limit: usize,
}

impl Budget {
    fn full(&self) -> bool {
        self.triangles.len() >= self.limit
    }

    fn push(&mut self, t: Triangle) {
        if !self.full() {
            self.triangles.push(t);
        }
    }

    /// The quad `a, b, c, d` (in order around it) as two triangles.
    fn quad(&mut self, a: [f32; 3], b: [f32; 3], c: [f32; 3], d: [f32; 3]) {
        self.push(Triangle::new(a, b, c));
        self.push(Triangle::new(a, c, d));
    }

    /// The wall from `(x0, z0)` to `(x1, z1)` between heights `y0` and `y1`,
    /// one quad per storey and bay.
    fn facade(&mut self, (x0, z0): (f32, f32), (x1, z1): (f32, f32), y0: f32, y1: f32) {
        let width = (x1 - x0).hypot(z1 - z0);
        let bays = (width / BAY).ceil().max(1.0) as u32;
        let storeys = ((y1 - y0) / STOREY).ceil().max(1.0) as u32;
        let at = |i: u32, j: u32| {
            let s = i as f32 / bays as f32;
            let y = y0 + (y1 - y0) * (j as f32 / storeys as f32);
            [x0 + (x1 - x0) * s, y, z0 + (z1 - z0) * s]
        };
        for j in 0..storeys {
            for i in 0..bays {
                if self.full() {
                    return;
                }
                self.quad(at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            }
        }
    }

    /// A box over `[x0, x1] × [z0, z1]` from height `y0` to `y1`: four
    /// tessellated walls and a flat roof (no floor).
    fn block(&mut self, x0: f32, z0: f32, x1: f32, z1: f32, y0: f32, y1: f32) {
        self.facade((x0, z0), (x1, z0), y0, y1);
        self.facade((x1, z0), (x1, z1), y0, y1);
        self.facade((x1, z1), (x0, z1), y0, y1);
        self.facade((x0, z1), (x0, z0), y0, y1);
        self.quad([x0, y1, z0], [x0, y1, z1], [x1, y1, z1], [x1, y1, z0]);
    }
}

/// Lots per row of a city expected to hold `triangles` triangles: a square
/// with some room to spare (a city grows extra rows if it needs them).
fn lots_per_row(triangles: usize) -> u64 {
    // A lot averages about 470 triangles (measured).
    let lots = (triangles as f64 / 470.0).max(1.0);
    (lots.sqrt().ceil() as u64).max(1)
}

/// A city of exactly `triangles` triangles, the same for the same arguments.
///
/// Lots of 40 m × 40 m are filled in row-major order (`x` across a row, rows
/// along `z`), each with a building of 12–30 m × 12–30 m footprint and
/// 6–120 m height (mostly low), a tenth of the tall ones carrying a tower,
/// until the budget is spent; the last building may be left unfinished so
/// that the count is exact. The last two triangles are the ground, a quad
/// under the whole city (so fewer than three triangles are only ground).
/// About 470 triangles per building: 10M triangles make a city of about
/// 21 000 buildings, 6 km × 5.6 km. Units are metres, `y` is up.
///
/// The camera looks at the centre from above the `(−x, −z)` corner; the
/// lights are a point "sun" high beyond the `(+x, −z)` side, a square sky
/// light above the centre and a street lamp 6 m above the street nearest the
/// centre.
#[must_use]
pub fn city(triangles: usize, seed: u64) -> Scene {
    city_in(Vec::with_capacity(triangles), triangles, seed)
}

/// [`city`], or the allocation's error where its triangle array does not
/// fit in memory.
///
/// # Errors
/// The triangle array cannot be reserved.
pub fn try_city(triangles: usize, seed: u64) -> Result<Scene, TryReserveError> {
    let mut array = Vec::new();
    array.try_reserve_exact(triangles)?;
    Ok(city_in(array, triangles, seed))
}

/// [`city`] into `array`, whose capacity holds `triangles`.
fn city_in(array: Vec<Triangle>, triangles: usize, seed: u64) -> Scene {
    let per_row = lots_per_row(triangles);
    let mut budget = Budget {
        triangles: array,
        limit: triangles.saturating_sub(2),
    };
    let mut lot = 0u64;
    while !budget.full() {
        let (col, row) = (lot % per_row, lot / per_row);
        let (lx, lz) = (col as f32 * LOT, row as f32 * LOT);
        let u = |salt| uniform(seed, lot, salt);
        let room = LOT - 2.0 * HALF_STREET;
        let width = 12.0 + (room - 12.0) * u(1);
        let depth = 12.0 + (room - 12.0) * u(2);
        let x0 = lx + HALF_STREET + (room - width) * u(3);
        let z0 = lz + HALF_STREET + (room - depth) * u(4);
        let height = 6.0 + 114.0 * u(5).powi(3);
        budget.block(x0, z0, x0 + width, z0 + depth, 0.0, height);
        if height > 60.0 && u(6) < 0.1 {
            let (tw, td) = (width * 0.5, depth * 0.5);
            let (tx, tz) = (x0 + width * 0.25, z0 + depth * 0.25);
            budget.block(tx, tz, tx + tw, tz + td, height, height * 1.3);
        }
        lot += 1;
    }
    let rows = lot.div_ceil(per_row).max(1);
    let (size_x, size_z) = (per_row as f32 * LOT, rows as f32 * LOT);
    let mut triangles_out = budget.triangles;
    let ground = [
        [0.0, 0.0, 0.0],
        [0.0, 0.0, size_z],
        [size_x, 0.0, size_z],
        [size_x, 0.0, 0.0],
    ];
    for t in [
        Triangle::new(ground[0], ground[1], ground[2]),
        Triangle::new(ground[0], ground[2], ground[3]),
    ] {
        if triangles_out.len() < triangles {
            triangles_out.push(t);
        }
    }
    let (cx, cz) = (f64::from(size_x) / 2.0, f64::from(size_z) / 2.0);
    let size = f64::from(size_x.max(size_z));
    let street_x = (cx / f64::from(LOT)).round() * f64::from(LOT);
    Scene {
        triangles: triangles_out,
        camera: Camera {
            eye: [-0.15 * size, 0.35 * size + 30.0, -0.15 * size],
            target: [cx, 0.0, cz],
            up: [0.0, 1.0, 0.0],
            fov_y_deg: 50.0,
        },
        lights: vec![
            Light::Point {
                position: [cx + 0.6 * size, 1.2 * size + 100.0, cz - 0.3 * size],
            },
            Light::Quad {
                corner: [cx - 0.1 * size, 0.9 * size + 150.0, cz - 0.1 * size],
                edge_u: [0.2 * size, 0.0, 0.0],
                edge_v: [0.0, 0.0, 0.2 * size],
            },
            Light::Point {
                position: [street_x, 6.0, cz],
            },
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A triangle array no machine can hold is an error, before any
    /// allocation is tried (the capacity overflows), not an abort.
    #[test]
    fn a_city_too_big_for_memory_is_an_error() {
        assert!(try_city(usize::MAX, 0).is_err());
        let spec = ProceduralSpec {
            kind: ProceduralKind::City,
            triangles: usize::MAX,
            seed: 7,
        };
        let error = spec.generate().unwrap_err();
        assert_eq!(error.bytes, usize::MAX as u128 * 36);
        assert!(error
            .to_string()
            .starts_with(&format!("city:{}:7: its", usize::MAX)));
        assert_eq!(try_city(1000, 3).unwrap(), city(1000, 3));
    }

    #[test]
    fn exact_counts_and_deterministic() {
        for n in [0, 1, 2, 3, 7, 100, 1000, 12_345, 100_001] {
            let a = city(n, 3);
            assert_eq!(a.triangles.len(), n);
            assert!(a.triangles.iter().all(Triangle::is_finite));
            assert_eq!(a, city(n, 3), "{n}");
        }
        assert_ne!(city(5000, 1).triangles, city(5000, 2).triangles);
    }

    #[test]
    fn buildings_stand_on_the_ground_inside_the_city() {
        let scene = city(200_000, 0);
        let ground = &scene.triangles[scene.triangles.len() - 2..];
        let size_x = ground[0].v[2][0];
        let size_z = ground[0].v[1][2];
        assert!(size_x > 0.0 && size_z > 0.0);
        for t in &scene.triangles {
            for v in t.v {
                assert!(v[1] >= 0.0 && v[1] <= 120.0 * 1.3 + 1e-3, "{v:?}");
                assert!(
                    (0.0..=size_x).contains(&v[0]) && (0.0..=size_z).contains(&v[2]),
                    "{v:?}"
                );
            }
        }
    }

    #[test]
    fn specs_parse_and_reject_with_reasons() {
        let spec: ProceduralSpec = "city:10M".parse().unwrap();
        assert_eq!(
            spec,
            ProceduralSpec {
                kind: ProceduralKind::City,
                triangles: 10_000_000,
                seed: 0
            }
        );
        assert_eq!(
            "city:250k:7".parse::<ProceduralSpec>().unwrap().triangles,
            250_000
        );
        assert_eq!("city:1_000:7".parse::<ProceduralSpec>().unwrap().seed, 7);
        assert_eq!(spec.to_string(), "city:10000000:0");
        assert_eq!(spec.to_string().parse::<ProceduralSpec>().unwrap(), spec);
        for (text, needle) in [
            ("city", "expected KIND:TRIANGLES"),
            ("city:1:2:3", "expected KIND:TRIANGLES"),
            ("forest:10", "unknown procedural scene kind \"forest\""),
            ("city:ten", "not a number"),
            ("city:", "not a number"),
            ("city:-5", "not a number"),
            ("city:1:x", "seed \"x\""),
            ("city:2147483648", "exceed the limit of 2147483647"),
            ("city:99999999999999999999999M", "exceed the limit"),
        ] {
            let err = text.parse::<ProceduralSpec>().unwrap_err().to_string();
            assert!(err.contains(needle), "{text}: {err}");
        }
        assert!("city:2147483647".parse::<ProceduralSpec>().is_ok());
    }

    #[test]
    fn the_camera_sees_buildings_and_some_rays_are_shadowed() {
        use srdh_build::raygen::shadow_rays;
        use srdh_build::sah::{build_sah, SahConfig};
        let scene = city(50_000, 0);
        let bvh = build_sah(&scene.triangles, &SahConfig::default()).unwrap();
        let rays = shadow_rays(&scene, &bvh.view(), 32, 0);
        assert!(rays.len() > 32 * 32 * 3 / 2, "{} rays", rays.len());
        let occluded = rays
            .iter()
            .filter(|r| srdh_core::occluded(&bvh.view(), r))
            .count();
        assert!(
            occluded > rays.len() / 10 && occluded < rays.len(),
            "{occluded} of {}",
            rays.len()
        );
    }
}
