//! Shadow-ray generation against the reference ray sets: for every scene in
//! `../shared/rays`, `shadow_rays` at 256×256 with seed 0 must make exactly as
//! many rays as `eval256.rays`, in the same order, bit-identical for nearly
//! all records, and within a few ulps for the rest.
//!
//! Why not all: the reference took its hit distances from Embree on AVX-512,
//! whose approximate reciprocal rounds differently from `1 / x` in a fraction
//! of a percent of hits. Quad-light samples use this crate's own jitter
//! hashing (the reference's could not be recovered), so for quad lights only
//! the origins are compared bit for bit, and the directions are checked to end
//! in the pixel's stratum of the light.

use srdh_build::rayfile::read_rays;
use srdh_build::raygen::{hit_pixels, shadow_rays, QUAD_STRATA};
use srdh_build::sah::{build_sah, SahConfig};
use srdh_build::scene::{Light, Scene};
use srdh_core::Ray;

/// Bit-identical origins required, per scene (measured: 99.53 % on
/// cornell_box, 99.60–99.75 % elsewhere; the margin leaves room for another
/// tree, which can change which of two equally near triangles is found).
const MIN_IDENTICAL_ORIGINS: f64 = 0.99;
/// Bit-identical whole records required for point lights (measured: the
/// same as the origins, 99.60–99.75 %).
const MIN_IDENTICAL_RECORDS: f64 = 0.99;
/// Largest difference of a record that is not bit-identical, in ulps of the
/// magnitudes involved (see `max_ulps`).
const MAX_ORIGIN_ULPS: u32 = 16;
const MAX_DIR_ULPS: u32 = 16;
/// Fraction of records allowed beyond those bounds. Measured: 21 rays of
/// cornell_box (3.6e-4), whose camera looks exactly along the floor–wall
/// edge, so that both triangles are hit at the same distance and the
/// reference's tracer picks the wall where ours picks the floor; at most one
/// ray elsewhere.
const MAX_FAR: f64 = 5e-4;

/// The largest componentwise difference of `a` and `b`, in ulps of `size`:
/// the error relative to the magnitudes the computation went through, so a
/// near-zero component does not count its tiny ulps.
fn max_ulps(a: &[f32; 3], b: &[f32; 3], size: f32) -> u32 {
    let ulp = f64::from(f32::from_bits(size.to_bits() + 1) - size);
    let worst = (0..3)
        .map(|i| (f64::from(a[i]) - f64::from(b[i])).abs())
        .fold(0.0, f64::max);
    (worst / ulp).ceil() as u32
}

fn norm_inf(v: [f32; 3]) -> f32 {
    v.iter().fold(0f32, |m, x| m.max(x.abs()))
}

/// Whether `ray` ends in the stratum of `light` that pixel `(px, py)` samples.
fn ends_in_stratum(ray: &Ray, light: &Light, px: u32, py: u32) -> bool {
    let Light::Quad {
        corner,
        edge_u,
        edge_v,
    } = *light
    else {
        return false;
    };
    let (c, eu, ev) = (corner, edge_u, edge_v);
    let end: Vec<f64> = (0..3)
        .map(|i| f64::from(ray.origin[i]) + f64::from(ray.dir[i]) - c[i])
        .collect();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let (uu, uv, vv) = (dot(&eu, &eu), dot(&eu, &ev), dot(&ev, &ev));
    let (pu, pv) = (dot(&end, &eu), dot(&end, &ev));
    let det = uu * vv - uv * uv;
    let strata = f64::from(QUAD_STRATA);
    let a = (pu * vv - pv * uv) / det * strata - f64::from(px % QUAD_STRATA);
    let b = (pv * uu - pu * uv) / det * strata - f64::from(py % QUAD_STRATA);
    // Rounding of the f32 direction allows a hair outside.
    let inside = |x: f64| (-1e-4..1.0 + 1e-4).contains(&x);
    inside(a) && inside(b)
}

#[test]
fn generated_rays_reproduce_the_reference_ray_sets() {
    let Some(shared) = srdh_tests::shared_dir("generated_rays_reproduce_the_reference_ray_sets") else {
        return;
    };
    let scenes = srdh_tests::reference_scenes(&shared);
    assert!(
        !scenes.is_empty(),
        "no reference ray sets under {}",
        shared.display()
    );
    const N: u32 = 256;
    for name in scenes {
        let scene = Scene::load(shared.join("scenes").join(&name).join("scene.toml")).unwrap();
        let reference = read_rays(shared.join("rays").join(&name).join("eval256.rays")).unwrap();
        let bvh = build_sah(&scene.triangles, &SahConfig::default()).unwrap();
        let rays = shadow_rays(&scene, &bvh.view(), N, 0);
        assert_eq!(rays.len(), reference.len(), "{name}: ray count");

        let lights = scene.lights.len();
        let (mut same_origin, mut same_record, mut point_records) = (0usize, 0usize, 0usize);
        let (mut worst_origin, mut worst_dir) = (0u32, 0u32);
        // Records off by more than a few ulps: a primary ray through an edge
        // where the reference's tracer and ours pick different triangles.
        let mut far = 0usize;
        // The pixel of each record, for the quad strata.
        let pixels = hit_pixels(&scene, &bvh.view(), N);
        assert_eq!(pixels.len() * lights, rays.len(), "{name}");
        for (k, (ours, theirs)) in rays.iter().zip(&reference).enumerate() {
            assert_eq!(
                (ours.tmin, ours.tmax),
                (theirs.tmin, theirs.tmax),
                "{name} ray {k}"
            );
            let light = &scene.lights[k % lights];
            if ours.origin == theirs.origin {
                same_origin += 1;
            } else {
                // The hit point is `eye + t·d`: its error scales with the
                // distance from the eye as much as with the point's size.
                let from_eye = norm_inf([0, 1, 2].map(|i| theirs.origin[i] - scene.camera.eye[i] as f32));
                let size = norm_inf(theirs.origin).max(from_eye);
                let off = max_ulps(&ours.origin, &theirs.origin, size);
                if off > MAX_ORIGIN_ULPS {
                    far += 1;
                } else {
                    worst_origin = worst_origin.max(off);
                }
            }
            match light {
                Light::Point { .. } => {
                    point_records += 1;
                    if ours == theirs {
                        same_record += 1;
                    } else {
                        let off = max_ulps(&ours.dir, &theirs.dir, norm_inf(theirs.dir));
                        if off > MAX_DIR_ULPS {
                            far += usize::from(ours.origin == theirs.origin);
                        } else {
                            worst_dir = worst_dir.max(off);
                        }
                    }
                }
                Light::Quad { .. } => {
                    let pixel = pixels[k / lights];
                    let (px, py) = ((pixel % u64::from(N)) as u32, (pixel / u64::from(N)) as u32);
                    assert!(ends_in_stratum(ours, light, px, py), "{name} ray {k}: {ours:?}");
                    assert!(
                        ends_in_stratum(theirs, light, px, py),
                        "{name} ray {k}: reference {theirs:?}"
                    );
                }
            }
        }
        let origins = same_origin as f64 / rays.len() as f64;
        let records = if point_records == 0 {
            f64::NAN
        } else {
            same_record as f64 / point_records as f64
        };
        println!(
            "{name}: {} rays; bit-identical origins {:.4} %, bit-identical point-light records {:.4} %; \
             worst ulps otherwise: origin {worst_origin}, direction {worst_dir}; {far} further off",
            rays.len(),
            origins * 100.0,
            records * 100.0
        );
        assert!(
            origins >= MIN_IDENTICAL_ORIGINS,
            "{name}: only {origins} of origins identical"
        );
        assert!(
            point_records == 0 || records >= MIN_IDENTICAL_RECORDS,
            "{name}: only {records} identical"
        );
        assert!(
            far as f64 <= MAX_FAR * rays.len() as f64,
            "{name}: {far} rays are more than a few ulps off"
        );
    }
}
