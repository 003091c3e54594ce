//! Coordinates up to f32's limit, against an independent reference: exact
//! integer arithmetic on the original coordinates (`srdh_fuzz_logic::exact`).
//! Near an edge or an end of the segment, within a few roundings, the
//! watertight f32 test may legitimately differ from exact arithmetic: such
//! rays are counted, not checked.

use srdh_build::sah::SahConfig;
use srdh_core::{occluded, occluded_brute_force, Ray, Triangle};
use srdh_fuzz_logic::exact::{segment_meets_soup, segment_meets_triangle, Exact};
use srdh_tests::{assert_agree, build, Rng};

const MAX: f32 = f32::MAX;

/// The tree, brute force and exact arithmetic on `ray`; returns whether
/// exact arithmetic decided.
fn check(view: &srdh_core::BvhView<'_>, triangles: &[Triangle], ray: &Ray) -> bool {
    let hit = assert_agree(view, triangles, ray);
    match segment_meets_soup(triangles, ray) {
        Exact::Near => false,
        exact => {
            assert_eq!(
                hit,
                exact == Exact::Hit,
                "occluded is {hit}, exact arithmetic says {exact:?}, for {ray:?}; by triangle: {:?}",
                triangles
                    .iter()
                    .map(|t| (
                        t,
                        segment_meets_triangle(t, ray),
                        t.intersect(&srdh_core::PreparedRay::new(ray))
                    ))
                    .filter(|(_, e, _)| *e != Exact::Miss)
                    .collect::<Vec<_>>()
            );
            true
        }
    }
}

#[test]
fn a_ray_far_outside_a_triangle_spanning_the_range_misses() {
    let triangle = Triangle::new(
        [-3.4e38, -3.4e38, 0.0],
        [3.4e38, -3.4e38, 0.0],
        [0.0, 3.4e38, 0.0],
    );
    let tree = build(&[triangle], &SahConfig::default());
    // Down onto the plane at (3e38, 3e38), outside the edge to the apex:
    // each vertex − origin overflows to infinity in f32.
    let outside = Ray::new([3e38, 3e38, 1e38], [0.0, 0.0, -1.0], 0.0, f32::INFINITY);
    // (Exact arithmetic leaves it undecided: the box test's differences
    // overflow too, though not here, where the ray runs parallel to x and y.)
    assert_ne!(segment_meets_triangle(&triangle, &outside), Exact::Hit);
    assert!(!occluded_brute_force(&[triangle], &outside), "{outside:?}");
    assert!(!assert_agree(&tree.view(), &[triangle], &outside), "{outside:?}");
    // And one through its middle hits, from as far as f32 reaches.
    let inside = Ray::new([-1e38, -1e38, MAX], [0.0, 0.0, -1.0], 0.0, f32::INFINITY);
    assert!(assert_agree(&tree.view(), &[triangle], &inside), "{inside:?}");
    // Within ±f32::MAX/2, where exact arithmetic decides.
    let half = triangle.v.map(|v| v.map(|x| x / 2.0));
    let half = Triangle::new(half[0], half[1], half[2]);
    let tree = build(&[half], &SahConfig::default());
    let outside = Ray::new([1.5e38, 1.5e38, 5e37], [0.0, 0.0, -1.0], 0.0, f32::INFINITY);
    assert!(!occluded_brute_force(&[half], &outside), "{outside:?}");
    assert!(check(&tree.view(), &[half], &outside));
    let aimed = Ray::new(
        [1.5e38, -1.5e38, 1e38],
        [-1.4e38, 1.6e38, -1e38],
        0.0,
        f32::INFINITY,
    );
    assert_eq!(segment_meets_triangle(&half, &aimed), Exact::Hit);
    assert!(check(&tree.view(), &[half], &aimed));
}

/// A coordinate of magnitude up to f32::MAX, log-uniform, either sign, with
/// the limits themselves among them, and ±f32::MAX/2, the largest whose
/// differences the box test computes without overflow.
fn coordinate(rng: &mut Rng) -> f32 {
    match rng.below(32) {
        0 => MAX,
        1 => -MAX,
        2 | 3 => MAX / 2.0,
        4 | 5 => -MAX / 2.0,
        6 => 0.0,
        _ => {
            let magnitude = 10f32.powf(rng.range(-5.0, 38.2));
            if rng.chance(0.5) {
                -magnitude
            } else {
                magnitude
            }
        }
    }
}

fn extreme_point(rng: &mut Rng) -> [f32; 3] {
    [coordinate(rng), coordinate(rng), coordinate(rng)]
}

/// A ray from an extreme origin: towards a point on or near a triangle
/// (the difference halved in double, so it stays finite), or anywhere.
fn extreme_ray(rng: &mut Rng, triangles: &[Triangle]) -> Ray {
    let origin = extreme_point(rng);
    let (dir, to_target) = if rng.chance(0.8) {
        let t = triangles[rng.below(triangles.len())];
        let (u, v) = (f64::from(rng.range(-0.2, 1.0)), f64::from(rng.range(-0.2, 1.0)));
        let (u, v) = if u + v > 1.0 { (1.0 - u, 1.0 - v) } else { (u, v) };
        let w = 1.0 - u - v;
        let target: [f64; 3] = core::array::from_fn(|k| {
            w * f64::from(t.v[0][k]) + u * f64::from(t.v[1][k]) + v * f64::from(t.v[2][k])
        });
        (
            core::array::from_fn(|k| ((target[k] - f64::from(origin[k])) * 0.5) as f32),
            true,
        )
    } else {
        (extreme_point(rng), false)
    };
    let tmax = if to_target {
        rng.pick(&[f32::INFINITY, 1.0, 3.0])
    } else {
        rng.pick(&[f32::INFINITY, 1.0, 1e30])
    };
    Ray::new(origin, dir, 0.0, tmax)
}

#[test]
fn random_triangles_and_rays_at_extreme_coordinates_agree_with_exact_arithmetic() {
    let mut rng = Rng::new(23);
    let (mut decided, mut undecided, mut hits) = (0u32, 0u32, 0u32);
    for _scene in 0..40 {
        let triangles: Vec<Triangle> = (0..rng.int(1, 12))
            .map(|_| {
                Triangle::new(
                    extreme_point(&mut rng),
                    extreme_point(&mut rng),
                    extreme_point(&mut rng),
                )
            })
            .collect();
        for max_leaf_size in [1, 4] {
            let config = SahConfig {
                max_leaf_size,
                ..SahConfig::default()
            };
            let tree = build(&triangles, &config);
            for _ in 0..150 {
                let ray = extreme_ray(&mut rng, &triangles);
                if check(&tree.view(), &triangles, &ray) {
                    decided += 1;
                    hits += u32::from(occluded(&tree.view(), &ray));
                } else {
                    undecided += 1;
                }
            }
        }
    }
    eprintln!("{decided} rays decided by exact arithmetic ({hits} hits), {undecided} within rounding of an edge or end");
    // Most random rays pass a sliver or start far away (see docs/blob.md,
    // "Where answers are exact") and are undecided; enough of both answers must remain.
    assert!(
        hits >= 400 && decided - hits >= 60,
        "{hits} hits, {decided} decided, {undecided} not"
    );
}
