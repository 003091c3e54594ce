//! Shadow rays the way a renderer makes them, exactly as `FORMATS.md` in the
//! shared data specifies (that is how the reference `eval256.rays` were made).
//!
//! One primary ray per pixel of an N×N pinhole image; at its closest hit, one
//! shadow ray per light, from the hit point pushed off the surface towards the
//! camera by `1e-4·scale`, to the light.
//!
//! # Precision conventions
//!
//! `FORMATS.md` fixes the geometry but not the arithmetic. These choices were
//! recovered from the reference ray sets, and reproduce their records bit for
//! bit in 99.5–99.75 % of cases, the rest within 2–3 ulps but for a handful
//! of edge pixels (see the `raygen_reference` test):
//!
//! - The camera basis, pixel directions and light positions are computed in
//!   `f64` from the values of `scene.toml` (the scene keeps them in `f64`); the
//!   primary ray is then rounded to `f32` (origin and unit direction).
//! - The hit distance `t` comes from Embree's Möller–Trumbore variant in `f32`
//!   with fused multiply-adds: `Ng = (v2 − v0) × (v0 − v1)`,
//!   `t = (Ng·(v0 − o)) · (1 / (Ng·d))`; the reference ran Embree on AVX-512,
//!   whose approximate reciprocal rounds differently from `1 / x` in about
//!   0.3 % of hits, and those records then differ in the last bit or two.
//! - The hit point `o + t·d`, the unit normal and the offset origin are `f64`;
//!   the origin is rounded to `f32`, and the direction is
//!   `f32(light − origin_f32)`.
//! - Quad light jitter uses [`jitter`], this crate's own convention: the
//!   reference's exact hashing of `(seed, pixel, light)` through splitmix64
//!   could not be recovered, so quad-light records match the reference's
//!   origins but not its directions.

use crate::closest::closest_hit;
use crate::scene::{Light, Scene};
use glam::{DVec3, Vec3};
use rayon::prelude::*;
use srdh_core::{BvhView, Ray, Triangle};

/// `tmax` of every shadow ray: just short of the light, so that geometry that
/// is the light itself does not count (`f32(1 − 1e-4)`).
pub const SHADOW_TMAX: f32 = (1.0 - 1e-4) as f32;
/// The origin offset along the normal, as a fraction of the scene's
/// bounding-box diagonal.
pub const ORIGIN_OFFSET: f64 = 1e-4;
/// Quad lights are split into `QUAD_STRATA × QUAD_STRATA` strata.
pub const QUAD_STRATA: u32 = 4;

/// The `f64` value of the decimal that `x` was parsed from.
///
fn wide(v: [f32; 3]) -> DVec3 {
    DVec3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]))
}

/// splitmix64's output function applied to `x + γ` (Steele, Lea & Flood,
/// "Fast splittable pseudorandom number generators", 2014): one step of the
/// generator whose state is `x`.
#[inline]
#[must_use]
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A uniform in `[0, 1)` from the top 53 bits of `x`.
#[inline]
fn unit(x: u64) -> f64 {
    (x >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// The two jitter uniforms in `[0, 1)` for `light` seen from pixel `pixel`
/// (`py·N + px`): `h = splitmix64(splitmix64(splitmix64(seed) ^ pixel) ^ light)`,
/// then `unit(h)` and `unit(splitmix64(h))`, where `unit` takes the top 53
/// bits. Each input goes through a full splitmix64 round so that neighbouring
/// pixels and lights get unrelated samples.
#[must_use]
pub fn jitter(seed: u64, pixel: u64, light: u64) -> (f64, f64) {
    let h = splitmix64(splitmix64(splitmix64(seed) ^ pixel) ^ light);
    (unit(h), unit(splitmix64(h)))
}

/// The camera, in `f64`.
#[derive(Clone, Copy, Debug)]
struct Frame {
    eye: DVec3,
    forward: DVec3,
    right: DVec3,
    up: DVec3,
    tan_half_fov: f64,
}

impl Frame {
    /// `None` for a degenerate camera (which [`Scene::load`] rejects).
    fn new(scene: &Scene) -> Option<Frame> {
        let c = &scene.camera;
        let eye = DVec3::from_array(c.eye);
        let forward = (DVec3::from_array(c.target) - eye).try_normalize()?;
        let right = forward.cross(DVec3::from_array(c.up)).try_normalize()?;
        Some(Frame {
            eye,
            forward,
            right,
            up: right.cross(forward),
            tan_half_fov: (c.fov_y_deg.to_radians() * 0.5).tan(),
        })
    }

    /// The unit direction through the centre of pixel `(px, py)`.
    fn direction(&self, px: u32, py: u32, resolution: u32) -> DVec3 {
        let n = f64::from(resolution);
        let u = (f64::from(px) + 0.5) / n * 2.0 - 1.0;
        let v = 1.0 - (f64::from(py) + 0.5) / n * 2.0;
        (self.forward + self.right * (u * self.tan_half_fov) + self.up * (v * self.tan_half_fov)).normalize()
    }
}

fn cross_fma(a: Vec3, b: Vec3) -> Vec3 {
    Vec3::new(
        a.y.mul_add(b.z, -(a.z * b.y)),
        a.z.mul_add(b.x, -(a.x * b.z)),
        a.x.mul_add(b.y, -(a.y * b.x)),
    )
}

fn dot_fma(a: Vec3, b: Vec3) -> f32 {
    a.x.mul_add(b.x, a.y.mul_add(b.y, a.z * b.z))
}

/// The hit distance along `origin + t·dir` to the plane of `triangle`, in
/// `f32` as Embree's Möller–Trumbore intersector computes it (see the module
/// docs); `None` when the ray is parallel to the plane in `f32`.
fn embree_distance(origin: Vec3, dir: Vec3, triangle: &Triangle) -> Option<f32> {
    let [v0, v1, v2] = triangle.v.map(Vec3::from_array);
    let normal = cross_fma(v2 - v0, v0 - v1);
    let den = dot_fma(normal, dir);
    let t = dot_fma(normal, v0 - origin) * (1.0 / den);
    t.is_finite().then_some(t)
}

/// Where the shadow ray towards `light` (the `index`-th) from pixel
/// `(px, py)` (row-major index `pixel`) ends.
fn light_point(light: &Light, px: u32, py: u32, pixel: u64, index: u64, seed: u64) -> DVec3 {
    match *light {
        Light::Point { position } => DVec3::from_array(position),
        Light::Quad {
            corner,
            edge_u,
            edge_v,
        } => {
            let (ju, jv) = jitter(seed, pixel, index);
            let strata = f64::from(QUAD_STRATA);
            let a = (f64::from(px % QUAD_STRATA) + ju) / strata;
            let b = (f64::from(py % QUAD_STRATA) + jv) / strata;
            DVec3::from_array(corner) + DVec3::from_array(edge_u) * a + DVec3::from_array(edge_v) * b
        }
    }
}

/// The shadow rays of `scene` seen through a `resolution`×`resolution`
/// camera, as `FORMATS.md` specifies: pixels in row-major order (`py` outer,
/// `px` inner), and for each pixel whose primary ray hits `bvh`, one ray per
/// light in order. `seed` only affects quad-light samples.
///
/// `bvh` must be a tree over `scene.triangles` (any order). Rows are traced
/// in parallel; the output does not depend on the number of threads. A
/// degenerate camera gives no rays.
#[must_use]
pub fn shadow_rays(scene: &Scene, bvh: &BvhView<'_>, resolution: u32, seed: u64) -> Vec<Ray> {
    try_shadow_rays(scene, bvh, resolution, seed).unwrap_or_else(|e| e.abort())
}

/// [`shadow_rays`], reserving every array fallibly: a render too large for
/// the memory at hand is an [`OutOfMemory`] error, not an abort.
///
/// # Errors
/// [`OutOfMemory`] naming the array and its size in bytes.
pub fn try_shadow_rays(
    scene: &Scene,
    bvh: &BvhView<'_>,
    resolution: u32,
    seed: u64,
) -> Result<Vec<Ray>, OutOfMemory> {
    let origins = shadow_origins(scene, bvh, resolution)?;
    let count = origins.len().saturating_mul(scene.lights.len());
    let mut rays = Vec::new();
    rays.try_reserve_exact(count)
        .map_err(|_| OutOfMemory::of::<Ray>("shadow rays", count))?;
    each_shadow_ray(scene, &origins, resolution, seed, |_, ray| rays.push(ray));
    Ok(rays)
}

/// The rays of [`shadow_rays`] (the same, in the same order), each with the
/// row-major index `py·N + px` of the pixel it shades.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PixelRays {
    /// The image is `resolution`×`resolution`.
    pub resolution: u32,
    /// Lights per hit pixel: each pixel's rays are consecutive, one per light.
    pub lights: usize,
    /// `pixels[k]` is the pixel of `rays[k]`; pixels whose primary ray
    /// misses have no rays.
    pub pixels: Vec<u64>,
    /// The shadow rays.
    pub rays: Vec<Ray>,
}

/// [`shadow_rays`] with each ray's pixel, for pictures of per-pixel cost.
#[must_use]
pub fn shadow_rays_with_pixels(scene: &Scene, bvh: &BvhView<'_>, resolution: u32, seed: u64) -> PixelRays {
    let origins = shadow_origins(scene, bvh, resolution).unwrap_or_else(|e| e.abort());
    let mut out = PixelRays {
        resolution,
        lights: scene.lights.len(),
        ..PixelRays::default()
    };
    each_shadow_ray(scene, &origins, resolution, seed, |pixel, ray| {
        out.pixels.push(pixel);
        out.rays.push(ray);
    });
    out
}

/// Hand each shadow ray of the pixels `origins`, in [`shadow_rays`]' order,
/// to `emit` with its pixel.
fn each_shadow_ray(
    scene: &Scene,
    origins: &[(u64, [f32; 3])],
    resolution: u32,
    seed: u64,
    mut emit: impl FnMut(u64, Ray),
) {
    for &(pixel, origin) in origins {
        // Both fit: pixel < resolution², so each quotient is below resolution.
        let (px, py) = (
            (pixel % u64::from(resolution)) as u32,
            (pixel / u64::from(resolution)) as u32,
        );
        for (index, light) in scene.lights.iter().enumerate() {
            let target = light_point(light, px, py, pixel, index as u64, seed);
            let dir = (target - wide(origin)).as_vec3();
            emit(pixel, Ray::new(origin, dir.to_array(), 0.0, SHADOW_TMAX));
        }
    }
}

/// An array of a render could not be allocated.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the {what} need {bytes} bytes ({count} of them), more than can be allocated here")]
pub struct OutOfMemory {
    /// What the array holds.
    pub what: &'static str,
    /// Its elements.
    pub count: usize,
    /// Its bytes.
    pub bytes: u128,
}

impl OutOfMemory {
    fn of<T>(what: &'static str, count: usize) -> OutOfMemory {
        OutOfMemory {
            what,
            count,
            bytes: count as u128 * std::mem::size_of::<T>() as u128,
        }
    }

    /// End the process as an infallible allocation would.
    fn abort(&self) -> ! {
        let layout =
            std::alloc::Layout::from_size_align(usize::try_from(self.bytes).unwrap_or(usize::MAX) & !7, 8)
                .unwrap_or(std::alloc::Layout::new::<u8>());
        std::alloc::handle_alloc_error(layout)
    }
}

/// The row-major indices (`py·N + px`) of the pixels whose primary ray hits,
/// in the order [`shadow_rays`] emits their rays: record `k` of its output
/// belongs to pixel `hit_pixels(..)[k / lights]`.
#[must_use]
pub fn hit_pixels(scene: &Scene, bvh: &BvhView<'_>, resolution: u32) -> Vec<u64> {
    shadow_origins(scene, bvh, resolution)
        .unwrap_or_else(|e| e.abort())
        .into_iter()
        .map(|(pixel, _)| pixel)
        .collect()
}

/// `(pixel, shadow ray origin)` for every pixel that hits, in row-major order.
/// Pixel numbers are `u64`: `py·N + px` outgrows `u32` from `N = 65536`.
fn shadow_origins(
    scene: &Scene,
    bvh: &BvhView<'_>,
    resolution: u32,
) -> Result<Vec<(u64, [f32; 3])>, OutOfMemory> {
    let Some(frame) = Frame::new(scene) else {
        return Ok(Vec::new());
    };
    let scale = scene.bounds_diagonal();
    // Rows in parallel, collected in order: deterministic on any thread count.
    let rows: Vec<Vec<(u64, [f32; 3])>> = (0..resolution)
        .into_par_iter()
        .map(|py| {
            let mut row = Vec::new();
            row.try_reserve_exact(resolution as usize)
                .map_err(|_| OutOfMemory::of::<(u64, [f32; 3])>("pixels of a row", resolution as usize))?;
            row.extend((0..resolution).filter_map(|px| {
                let origin = shadow_origin(&frame, bvh, scale, px, py, resolution)?;
                Some((u64::from(py) * u64::from(resolution) + u64::from(px), origin))
            }));
            Ok(row)
        })
        .collect::<Result<_, OutOfMemory>>()?;
    let count = rows.iter().map(Vec::len).sum();
    let mut origins = Vec::new();
    origins
        .try_reserve_exact(count)
        .map_err(|_| OutOfMemory::of::<(u64, [f32; 3])>("shadow ray origins", count))?;
    for row in rows {
        origins.extend(row);
    }
    Ok(origins)
}

/// The shadow ray origin of pixel `(px, py)`, or `None` when its primary ray
/// misses.
fn shadow_origin(frame: &Frame, bvh: &BvhView<'_>, scale: f64, px: u32, py: u32, n: u32) -> Option<[f32; 3]> {
    let dir64 = frame.direction(px, py, n);
    let origin = frame.eye.as_vec3();
    let dir = dir64.as_vec3();
    let primary = Ray::new(origin.to_array(), dir.to_array(), 0.0, f32::INFINITY);
    let hit = closest_hit(bvh, &primary)?;
    let triangle = &bvh.triangles()[hit.triangle as usize];
    // The watertight test decides *which* triangle is hit; the distance is
    // recomputed the reference's way (it differs in the last bits).
    let t = embree_distance(origin, dir, triangle).unwrap_or(hit.t);
    let x = wide(origin.to_array()) + wide(dir.to_array()) * f64::from(t);
    let [v0, v1, v2] = triangle.v.map(wide);
    let mut normal = (v1 - v0).cross(v2 - v0).try_normalize()?;
    if normal.dot(dir64) > 0.0 {
        normal = -normal;
    }
    Some((x + normal * (ORIGIN_OFFSET * scale)).as_vec3().to_array())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Camera;
    use crate::tree::Aabb;
    use srdh_core::Node;

    /// A floor square at y = 0 and a smaller square at y = 1 over part of it,
    /// seen from above; one point and one quad light.
    fn tiny_scene() -> Scene {
        let sq = |y: f32, h: f32| {
            [
                Triangle::new([-h, y, -h], [h, y, -h], [h, y, h]),
                Triangle::new([-h, y, -h], [h, y, h], [-h, y, h]),
            ]
        };
        let mut triangles = sq(0.0, 2.0).to_vec();
        triangles.extend(sq(1.0, 0.5));
        Scene {
            triangles,
            camera: Camera {
                eye: [0.0, 5.0, 0.0],
                target: [0.0, 0.0, 0.0],
                up: [0.0, 0.0, -1.0],
                fov_y_deg: 60.0,
            },
            lights: vec![
                Light::Point {
                    position: [0.3, 4.0, 0.2],
                },
                Light::Quad {
                    corner: [-1.0, 3.0, -1.0],
                    edge_u: [2.0, 0.0, 0.0],
                    edge_v: [0.0, 0.0, 2.0],
                },
            ],
        }
    }

    fn one_leaf(triangles: &[Triangle]) -> Vec<Node> {
        let b = triangles
            .iter()
            .map(Aabb::of_triangle)
            .fold(Aabb::EMPTY, Aabb::union);
        vec![Node::leaf(
            b.min.to_array(),
            b.max.to_array(),
            0,
            triangles.len() as u32,
        )]
    }

    #[test]
    fn one_ray_per_hit_pixel_and_light_offset_towards_the_camera() {
        let scene = tiny_scene();
        let nodes = one_leaf(&scene.triangles);
        let bvh = BvhView::new(&nodes, &scene.triangles).unwrap();
        let n = 32;
        let rays = shadow_rays(&scene, &bvh, n, 7);
        // Count the pixels that hit, independently.
        let frame = Frame::new(&scene).unwrap();
        let mut hits = 0;
        for py in 0..n {
            for px in 0..n {
                let d = frame.direction(px, py, n).as_vec3().to_array();
                let ray = Ray::new(frame.eye.as_vec3().to_array(), d, 0.0, f32::INFINITY);
                hits += usize::from(closest_hit(&bvh, &ray).is_some());
            }
        }
        assert!(hits > 0 && hits < (n * n) as usize, "{hits}");
        assert_eq!(rays.len(), hits * scene.lights.len());
        let offset = (ORIGIN_OFFSET * scene.bounds_diagonal()) as f32;
        for pair in rays.chunks(2) {
            let o = pair[0].origin;
            assert_eq!(pair[1].origin, o);
            // Every surface is horizontal and faces the camera above, so the
            // origin is exactly `offset` above y = 0 or y = 1.
            let above = if o[1] > 0.5 { o[1] - 1.0 } else { o[1] };
            assert!((above - offset).abs() < 1e-6, "{o:?}");
            // The point light's ray ends at the light.
            let end = [0, 1, 2].map(|a| o[a] + pair[0].dir[a]);
            assert!(
                end.iter().zip([0.3, 4.0, 0.2]).all(|(e, l)| (e - l).abs() < 1e-5),
                "{end:?}"
            );
            // The quad light's ray ends on the quad, in the pixel's stratum.
            let end = [0, 1, 2].map(|a| o[a] + pair[1].dir[a]);
            assert!((end[1] - 3.0).abs() < 1e-5 && end[0].abs() <= 1.0 + 1e-5 && end[2].abs() <= 1.0 + 1e-5);
            for ray in pair {
                assert_eq!((ray.tmin, ray.tmax), (0.0, SHADOW_TMAX));
            }
        }
    }

    #[test]
    fn quad_samples_fill_their_stratum_and_only_they_depend_on_the_seed() {
        let scene = tiny_scene();
        let nodes = one_leaf(&scene.triangles);
        let bvh = BvhView::new(&nodes, &scene.triangles).unwrap();
        let a = shadow_rays(&scene, &bvh, 16, 1);
        let b = shadow_rays(&scene, &bvh, 16, 2);
        assert_eq!(a.len(), b.len());
        for (ra, rb) in a.chunks(2).zip(b.chunks(2)) {
            assert_eq!(ra[0], rb[0]);
            assert_eq!(ra[1].origin, rb[1].origin);
            assert_ne!(ra[1].dir, rb[1].dir);
        }
        // Stratum of pixel (px, py): a ∈ [px mod 4, px mod 4 + 1) / 4 along edge_u.
        let light = &scene.lights[1];
        for (px, py) in [(0, 0), (1, 0), (3, 2), (6, 7)] {
            let p = light_point(light, px, py, u64::from(py * 16 + px), 1, 9);
            let a = (p.x + 1.0) / 2.0 * 4.0 - f64::from(px % 4);
            let b = (p.z + 1.0) / 2.0 * 4.0 - f64::from(py % 4);
            assert!((0.0..1.0).contains(&a) && (0.0..1.0).contains(&b), "{a} {b}");
        }
    }

    #[test]
    fn output_is_deterministic_across_thread_counts() {
        let scene = tiny_scene();
        let nodes = one_leaf(&scene.triangles);
        let bvh = BvhView::new(&nodes, &scene.triangles).unwrap();
        let serial = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap()
            .install(|| shadow_rays(&scene, &bvh, 24, 3));
        assert_eq!(serial, shadow_rays(&scene, &bvh, 24, 3));
    }

    #[test]
    fn jitter_is_uniform_looking_and_input_sensitive() {
        let (mut sum, mut min, mut max) = (0.0, 1.0f64, 0.0f64);
        for p in 0..4096 {
            let (u, v) = jitter(0, p, 0);
            for x in [u, v] {
                assert!((0.0..1.0).contains(&x));
                sum += x;
                min = min.min(x);
                max = max.max(x);
            }
        }
        assert!((sum / 8192.0 - 0.5).abs() < 0.02 && min < 0.01 && max > 0.99);
        assert_ne!(jitter(0, 5, 0), jitter(0, 5, 1));
        assert_ne!(jitter(0, 5, 0), jitter(1, 5, 0));
        // splitmix64's published first output for state 0.
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
    }

    #[test]
    fn embree_distance_matches_the_plane_distance() {
        let tri = Triangle::new([0.0, 0.0, 2.0], [1.0, 0.0, 2.0], [0.0, 1.0, 2.0]);
        let t = embree_distance(Vec3::ZERO, Vec3::new(0.1, 0.1, 1.0), &tri).unwrap();
        assert_eq!(t, 2.0);
        assert_eq!(embree_distance(Vec3::ZERO, Vec3::X, &tri), None);
    }

    #[test]
    fn rays_with_pixels_are_the_shadow_rays_and_their_hit_pixels() {
        let scene = tiny_scene();
        let nodes = one_leaf(&scene.triangles);
        let bvh = BvhView::new(&nodes, &scene.triangles).unwrap();
        let with = shadow_rays_with_pixels(&scene, &bvh, 20, 5);
        assert_eq!(with.rays, shadow_rays(&scene, &bvh, 20, 5));
        let hit = hit_pixels(&scene, &bvh, 20);
        let expected: Vec<u64> = hit.iter().flat_map(|&p| [p, p]).collect();
        assert_eq!(with.pixels, expected);
        assert_eq!((with.resolution, with.lights), (20, 2));
    }

    #[test]
    fn a_camera_looking_at_nothing_makes_no_rays() {
        let mut scene = tiny_scene();
        scene.camera.target = [0.0, 10.0, 0.0];
        let nodes = one_leaf(&scene.triangles);
        let bvh = BvhView::new(&nodes, &scene.triangles).unwrap();
        assert!(shadow_rays(&scene, &bvh, 8, 0).is_empty());
    }
}
