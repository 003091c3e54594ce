//! Rays no renderer should send (NaN, infinities, zero directions, inverted
//! or NaN ranges, huge and subnormal components) against a real tree: the
//! answer is defined (false for a ray that is not traceable, brute force's
//! answer otherwise), nothing panics, and the counted traversal stays within
//! the tree.

use srdh_build::sah::{build_sah, SahConfig};
use srdh_core::{
    occluded, occluded_batch, occluded_brute_force, occluded_counted, occluded_reference,
    BatchLengthMismatch, BvhView, PreparedRay, Ray, TraversalStats, Triangle,
};
use srdh_tests::{assert_agree, build, random_ray, random_soup, Rng};

const SPECIAL: [f32; 16] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    f32::NAN,
    -f32::NAN,
    f32::INFINITY,
    f32::NEG_INFINITY,
    1e38,
    -1e38,
    f32::MAX,
    1e-40,
    -1e-40,
    f32::MIN_POSITIVE,
    1e-30,
];

fn components(ray: &Ray) -> [f32; 8] {
    bytemuck::cast(*ray)
}

fn from_components(c: [f32; 8]) -> Ray {
    bytemuck::cast(c)
}

/// The scene: a random soup plus a big floor under everything, so that many
/// rays, even odd ones, hit something.
fn scene() -> Vec<Triangle> {
    let mut rng = Rng::new(21);
    let mut triangles = random_soup(&mut rng, 600, 10.0);
    triangles.push(Triangle::new(
        [-1e6, -1e6, -20.0],
        [1e6, -1e6, -20.0],
        [0.0, 1e6, -20.0],
    ));
    triangles
}

/// The defined answer for `ray`, checked against every traversal.
fn check(view: &BvhView<'_>, triangles: &[Triangle], ray: &Ray) -> bool {
    if ray.is_traceable() {
        return assert_agree(view, triangles, ray);
    }
    assert!(!PreparedRay::new(ray).is_traceable());
    assert!(!occluded(view, ray), "{ray:?}");
    // Rejected before the root is visited.
    assert_eq!(
        occluded_counted(view, ray),
        (false, TraversalStats::default()),
        "{ray:?}"
    );
    assert_eq!(
        occluded_reference(view, ray),
        (false, TraversalStats::default()),
        "{ray:?}"
    );
    assert!(!occluded_brute_force(triangles, ray), "{ray:?}");
    false
}

#[test]
fn traceability_follows_the_documented_rule() {
    let ok = Ray::new([0.0; 3], [0.0, 0.0, -1.0], 0.0, 1.0);
    assert!(ok.is_traceable());
    for value in SPECIAL {
        for k in 0..8 {
            let mut c = components(&ok);
            c[k] = value;
            let ray = from_components(c);
            let expected = match k {
                // Origin: any finite value.
                0..3 => value.is_finite(),
                // Direction: finite, and the vector not zero.
                4..7 => value.is_finite() && (value != 0.0 || c[4..7].iter().any(|&d| d != 0.0)),
                // tmin (1.0 = tmax): not NaN, at most tmax.
                3 => value <= 1.0,
                // tmax (tmin = 0): not NaN, at least tmin.
                _ => value >= 0.0,
            };
            assert_eq!(ray.is_traceable(), expected, "component {k} = {value}: {ray:?}");
        }
    }
    let zero = Ray { dir: [0.0; 3], ..ok };
    assert!(!zero.is_traceable());
    let neg_zero = Ray { dir: [-0.0; 3], ..ok };
    assert!(!neg_zero.is_traceable());
    let point = Ray { tmin: 1.0, ..ok };
    assert!(point.is_traceable());
    let unbounded = Ray {
        tmin: f32::NEG_INFINITY,
        tmax: f32::INFINITY,
        ..ok
    };
    assert!(unbounded.is_traceable());
    let empty_at_infinity = Ray {
        tmin: f32::INFINITY,
        tmax: f32::INFINITY,
        ..ok
    };
    assert!(empty_at_infinity.is_traceable());
}

#[test]
fn every_special_value_in_every_component_is_handled() {
    let triangles = scene();
    let bvh = build(&triangles, &SahConfig::default());
    let view = bvh.view();
    let mut rng = Rng::new(22);
    let mut bases: Vec<Ray> = (0..24).map(|_| random_ray(&mut rng, &triangles, 15.0)).collect();
    // Straight down onto the floor, and along it.
    bases.push(Ray::new([0.0, 0.0, 30.0], [0.0, 0.0, -1.0], 0.0, f32::INFINITY));
    bases.push(Ray::new([0.0, 0.0, -20.0], [1.0, 0.0, 0.0], 0.0, f32::INFINITY));
    let (mut traceable, mut not_traceable, mut hits) = (0, 0, 0);
    for base in &bases {
        for k in 0..8 {
            for value in SPECIAL {
                let mut c = components(base);
                c[k] = value;
                let ray = from_components(c);
                hits += usize::from(check(&view, &triangles, &ray));
                if ray.is_traceable() {
                    traceable += 1;
                } else {
                    not_traceable += 1;
                }
            }
        }
    }
    assert!(
        traceable > 1000 && not_traceable > 500 && hits > 300,
        "{traceable} {not_traceable} {hits}"
    );
}

#[test]
fn random_mixtures_of_special_values_are_handled() {
    let triangles = scene();
    let bvh = build(
        &triangles,
        &SahConfig {
            max_leaf_size: 2,
            ..SahConfig::default()
        },
    );
    let view = bvh.view();
    let mut rng = Rng::new(23);
    let mut rays = Vec::new();
    for _ in 0..30_000 {
        let mut c = components(&random_ray(&mut rng, &triangles, 15.0));
        for value in c.iter_mut() {
            if rng.chance(0.25) {
                *value = rng.pick(&SPECIAL);
            }
        }
        let ray = from_components(c);
        check(&view, &triangles, &ray);
        rays.push(ray);
    }
    // The batch entry point gives the same answers.
    let mut answers = vec![false; rays.len()];
    occluded_batch(&view, &rays, &mut answers).unwrap();
    for (ray, answer) in rays.iter().zip(&answers) {
        assert_eq!(*answer, occluded(&view, ray), "{ray:?}");
    }
}

#[test]
fn batch_length_mismatch_writes_nothing() {
    let triangles = scene();
    let bvh = build(&triangles, &SahConfig::default());
    let rays = vec![Ray::new([0.0, 0.0, 30.0], [0.0, 0.0, -1.0], 0.0, f32::INFINITY); 5];
    for len in [0, 4, 6] {
        let mut answers = vec![false; len];
        assert_eq!(
            occluded_batch(&bvh.view(), &rays, &mut answers),
            Err(BatchLengthMismatch {
                rays: 5,
                answers: len
            })
        );
        assert!(answers.iter().all(|&a| !a));
    }
    let mut answers = vec![false; 5];
    occluded_batch(&bvh.view(), &rays, &mut answers).unwrap();
    assert!(answers.iter().all(|&a| a));
}

#[test]
fn axis_parallel_rays_outside_a_slab_are_culled_at_the_root() {
    // A lone box [0, 1]³; rays with a zero x direction at x outside [0, 1],
    // on either side, with either sign of zero: only the root is visited.
    let triangles = [Triangle::new([0.0; 3], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0])];
    let bvh = build_sah(&triangles, &SahConfig::default()).unwrap();
    let view = bvh.view();
    for x in [-5.0, -0.001, 1.001, 5.0, 1e30] {
        for zero in [0.0, -0.0] {
            for dir in [[zero, 0.0, 1.0], [zero, 1.0, -1.0], [zero, -1.0, 0.0]] {
                let ray = Ray::new([x, 0.5, 0.5], dir, f32::NEG_INFINITY, f32::INFINITY);
                let prepared = PreparedRay::new(&ray);
                assert!(!prepared.hits_box(&[0.0; 3], &[1.0; 3]), "{ray:?}");
                let (hit, stats) = occluded_counted(&view, &ray);
                assert!(!hit);
                assert_eq!(
                    stats,
                    TraversalStats {
                        nodes: 1,
                        triangles: 0
                    },
                    "{ray:?}"
                );
            }
        }
    }
    // On the slab (boundaries included), the box is hit.
    for x in [0.0, 0.5, 1.0] {
        for zero in [0.0, -0.0] {
            let ray = Ray::new([x, 0.5, -1.0], [zero, 0.0, 1.0], 0.0, f32::INFINITY);
            assert!(PreparedRay::new(&ray).hits_box(&[0.0; 3], &[1.0; 3]), "{ray:?}");
        }
    }
}

#[test]
fn empty_and_degenerate_scenes_answer_false() {
    let empty = BvhView::new(&[], &[]).unwrap();
    // Zero-area triangles only (a repeated vertex, or three collinear
    // integer points): boxes are hit, triangles never.
    let flat: Vec<Triangle> = (0..60)
        .map(|i| {
            let a = [i as f32, (i % 7) as f32, 0.0];
            let b = [i as f32 + 1.5, 2.0, (i % 3) as f32];
            let step = [1.0, (i % 5) as f32 - 2.0, (i % 3) as f32];
            let along = |k: f32| [0, 1, 2].map(|j| a[j] + k * step[j]);
            match i % 5 {
                0 => Triangle::new(a, a, b),
                1 => Triangle::new(a, b, b),
                2 => Triangle::new(b, a, b),
                3 => Triangle::new(a, along(3.0), along(1.0)),
                _ => Triangle::new(a, a, a),
            }
        })
        .collect();
    let bvh = build(&flat, &SahConfig::default());
    let mut rng = Rng::new(24);
    for _ in 0..2000 {
        let mut ray = random_ray(&mut rng, &flat, 60.0);
        if rng.chance(0.3) {
            ray.origin = [rng.range(0.0, 60.0), 2.0, 0.0];
        }
        assert!(!occluded(&empty, &ray));
        assert_eq!(occluded_counted(&empty, &ray), (false, TraversalStats::default()));
        assert!(!check(&bvh.view(), &flat, &ray), "{ray:?}");
    }
}
