//! Unit tests of the ray, box and triangle tests.

use super::*;

fn ray(o: [f32; 3], d: [f32; 3]) -> PreparedRay {
    PreparedRay::new(&Ray::new(o, d, 0.0, f32::INFINITY))
}

/// The box test's fourth lane, a node's index or meta word read as an
/// `f32`, never makes a subnormal (a slow path on x86 cores) for any
/// word that is a subnormal or small normal float.
#[test]
fn the_unread_lane_computes_no_subnormal() {
    let r = ray([0.5, -2.0, 3.0], [1.0, 0.0, -1e-30]);
    let (origin, inv) = (r.origin.0[3], r.inv_dir.0[3]);
    for word in [
        0u32,
        1,
        15,
        12_345,
        (1 << 23) - 1,
        1 << 23,
        1 << 24,
        0x0100_0000 | 0b1011,
    ] {
        let lane = f32::from_bits(word);
        let difference = lane - origin;
        assert!(difference.is_normal(), "word {word}: {difference:e}");
        assert!((difference * inv).is_normal(), "word {word}");
    }
}

/// Each of the six ray frames (dominant axis, either sign) finds a hit
/// in front of it at the right distance and misses beside it.
#[test]
fn every_ray_frame_hits_and_misses_as_it_should() {
    let mut frames = [Frame::Xyz; 6];
    let mut made = 0;
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for sign in [1.0f32, -1.0] {
            let mut dir = [0.0; 3];
            (dir[axis], dir[u], dir[v]) = (sign, 0.25, -0.125);
            let corner = |du: f32, dv: f32| {
                let mut p = [0.0; 3];
                (p[axis], p[u], p[v]) = (2.0 * sign, 0.5 + du, -0.25 + dv);
                p
            };
            let tri = Triangle::new(corner(1.0, 0.0), corner(0.0, 1.0), corner(-1.0, -1.0));
            let hit = ray([0.0; 3], dir);
            frames[made] = hit.shear.frame;
            made += 1;
            assert_eq!(tri.intersect(&hit), Some(2.0), "axis {axis}, sign {sign}");
            let mut beside = [0.0; 3];
            beside[u] = 1.5;
            assert_eq!(tri.intersect(&ray(beside, dir)), None, "axis {axis}, sign {sign}");
        }
    }
    for (i, frame) in frames.iter().enumerate() {
        assert!(!frames[..i].contains(frame), "{frames:?}");
    }
}

#[test]
fn triangle_hit_reports_parameter_and_includes_edges() {
    let tri = Triangle::new([0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]);
    assert_eq!(tri.intersect(&ray([0.25, 0.25, 0.0], [0.0, 0.0, 2.0])), Some(0.5));
    // On the edge from v0 to v1, on a vertex, and just outside.
    assert!(tri.intersect(&ray([0.5, 0.0, 0.0], [0.0, 0.0, 1.0])).is_some());
    assert!(tri.intersect(&ray([0.0, 0.0, 0.0], [0.0, 0.0, 1.0])).is_some());
    assert!(tri.intersect(&ray([0.5, -1e-6, 0.0], [0.0, 0.0, 1.0])).is_none());
    // Both facings hit.
    assert!(tri.intersect(&ray([0.25, 0.25, 2.0], [0.0, 0.0, -1.0])).is_some());
}

/// `intersect_hit` finds `intersect`'s hits with its `t`, and
/// barycentrics that put the hit point where the ray meets the plane:
/// inside, on an edge and on a vertex (decided in double there), for
/// both facings and every ray frame.
#[test]
fn hit_barycentrics_locate_the_hit_point() {
    let tri = Triangle::new([0.0, 0.0, 1.0], [2.0, 0.0, 1.0], [0.0, 4.0, 1.0]);
    // (u, v) of the points the rays aim at: inside, on the edge v0–v1
    // (v = 0), on the edge v1–v2 (u + v = 1), on vertex 2.
    for (u, v) in [(0.25, 0.5), (0.5, 0.0), (0.5, 0.5), (0.0, 1.0), (0.125, 0.25)] {
        let target = [2.0 * u, 4.0 * v, 1.0];
        // Along ±z (exact, edges included), and obliquely (inside only:
        // a point on an edge is reached only within rounding).
        let axial = [[target[0], target[1], -1.0], [target[0], target[1], 3.0]];
        let oblique: &[[f32; 3]] = if u > 0.0 && v > 0.0 && u + v < 1.0 {
            &[[0.3, -0.7, -1.0], [1.0, 1.0, 3.0], [-5.0, 2.0, 1.5]]
        } else {
            &[]
        };
        for &origin in axial.iter().chain(oblique) {
            let dir = core::array::from_fn(|k| target[k] - origin[k]);
            let p = PreparedRay::new(&Ray::new(origin, dir, 0.0, 2.0));
            let hit = tri.intersect_hit(&p).expect("the ray aims at the triangle");
            assert_eq!(Some(hit.t), tri.intersect(&p));
            assert!((hit.t - 1.0).abs() < 1e-6, "{hit:?} from {origin:?}");
            assert!(
                (hit.u - u).abs() < 1e-6 && (hit.v - v).abs() < 1e-6,
                "{hit:?} for ({u}, {v})"
            );
        }
    }
    let miss = PreparedRay::new(&Ray::new([3.0, 3.0, 0.0], [0.0, 0.0, 1.0], 0.0, 2.0));
    assert_eq!(tri.intersect_hit(&miss), None);
}

#[test]
fn triangle_range_is_inclusive_at_both_ends() {
    let tri = Triangle::new([0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]);
    let at = |tmin, tmax| {
        tri.intersect(&PreparedRay::new(&Ray::new(
            [0.25, 0.25, 0.0],
            [0.0, 0.0, 1.0],
            tmin,
            tmax,
        )))
    };
    assert!(at(1.0, 1.0).is_some());
    assert!(at(0.0, 1.0).is_some());
    assert!(at(1.0, 2.0).is_some());
    assert!(at(1.0000001, 2.0).is_none());
    assert!(at(0.0, 0.9999999).is_none());
}

#[test]
fn box_test_handles_axis_parallel_rays_on_a_slab_plane() {
    // Origin on the x = 0 plane of the box, moving along +z only.
    let r = ray([0.0, 0.5, -1.0], [0.0, 0.0, 1.0]);
    assert!(r.hits_box(&[0.0, 0.0, 0.0], &[1.0, 1.0, 1.0]));
    let r = ray([-0.001, 0.5, -1.0], [0.0, 0.0, 1.0]);
    assert!(!r.hits_box(&[0.0, 0.0, 0.0], &[1.0, 1.0, 1.0]));
    // -0.0 direction components behave like +0.0.
    let r = ray([1.0, 0.5, -1.0], [-0.0, 0.0, 1.0]);
    assert!(r.hits_box(&[0.0, 0.0, 0.0], &[1.0, 1.0, 1.0]));
    // A flat box (a triangle in a plane) is hit.
    let r = ray([0.5, 0.5, -1.0], [0.0, 0.0, 1.0]);
    assert!(r.hits_box(&[0.0, 0.0, 0.0], &[1.0, 1.0, 0.0]));
}

/// The segment's overlap with the box in f64, a zero direction being the
/// closed slab: `(near, far)`, overlapping when `near <= far`.
fn overlap_f64(r: &Ray, min: [f32; 3], max: [f32; 3]) -> (f64, f64) {
    let (mut near, mut far) = (f64::from(r.tmin), f64::from(r.tmax));
    for a in 0..3 {
        let (o, d) = (f64::from(r.origin[a]), f64::from(r.dir[a]));
        let (lo, hi) = (f64::from(min[a]), f64::from(max[a]));
        if d == 0.0 {
            if o < lo || o > hi {
                return (f64::INFINITY, f64::NEG_INFINITY);
            }
            continue;
        }
        let (t0, t1) = ((lo - o) / d, (hi - o) / d);
        near = near.max(t0.min(t1));
        far = far.min(t0.max(t1));
    }
    (near, far)
}

/// Per axis: directions of both zeros, subnormal, unit and other sizes
/// of both signs; origins below, on, inside and above the slab `[0, 1]`.
/// Every combination over three axes, for three parameter ranges.
fn box_test_cases(mut check: impl FnMut(&Ray, [f32; 3], [f32; 3])) {
    let dirs = [0.0, -0.0, 1e-40, -1e-40, 1.0, -1.0, 0.37, -3.5];
    let origins = [-1.0, 0.0, 0.5, 1.0, 2.0];
    let mut axis = [(0.0, 0.0); 40];
    for (i, slot) in axis.iter_mut().enumerate() {
        *slot = (origins[i % 5], dirs[i / 5]);
    }
    for (tmin, tmax) in [(0.0, 1.0), (0.0, f32::INFINITY), (-2.0, 0.75)] {
        for &(ox, dx) in &axis {
            for &(oy, dy) in &axis {
                for &(oz, dz) in &axis {
                    let r = Ray::new([ox, oy, oz], [dx, dy, dz], tmin, tmax);
                    if r.is_traceable() {
                        check(&r, [0.0; 3], [1.0; 3]);
                        // A flat box, as a triangle in an axis plane has.
                        check(&r, [0.0, 0.0, 1.0], [1.0, 1.0, 1.0]);
                    }
                }
            }
        }
    }
}

#[test]
fn box_test_is_conservative_and_tight_against_f64() {
    let mut cases = 0;
    box_test_cases(|r, min, max| {
        let (near, far) = overlap_f64(r, min, max);
        // Parameters beyond f32's range are out of the test's reach (a
        // subnormal direction's `1/d` is `inf` in f32): skip those.
        if near.abs() > 1e30 && near.is_finite() || far.abs() > 1e30 && far.is_finite() {
            return;
        }
        let hit = PreparedRay::new(r).hits_box(&min, &max);
        if near <= far {
            assert!(hit, "missed a box the segment meets: {r:?} {min:?}–{max:?}");
        } else if near > far + 1e-5 * (1.0 + far.abs()) && !r.dir.iter().any(|d| d.is_subnormal()) {
            // (A subnormal component moves the ray by less than any f32
            // coordinate step over these ranges: the test may take it as
            // zero, which is tight in space if not in `t`.)
            assert!(!hit, "hit a box the segment misses: {r:?} {min:?}–{max:?}");
        }
        cases += 1;
    });
    assert!(cases > 100_000, "{cases}");
}

#[cfg(all(target_arch = "x86_64", target_feature = "sse2", not(srdh_portable_slab)))]
#[test]
fn sse2_slab_extremes_equal_the_portable_ones() {
    box_test_cases(|r, min, max| {
        let p = PreparedRay::new(r);
        let (min, max) = (
            Lanes([min[0], min[1], min[2], 0.0]),
            Lanes([max[0], max[1], max[2], 0.0]),
        );
        let simd = p.slab_extremes(&min.0, &max.0);
        let portable = slab_extremes_portable(&p.origin.0, &p.inv_dir.0, &min.0, &max.0, p.tmin, p.tmax);
        assert_eq!(simd, portable, "{r:?}");
    });
}

#[test]
fn tabled_child_order_is_each_kernels_order() {
    let axes = [crate::Axis::X, crate::Axis::Y, crate::Axis::Z];
    for signs in 0..8u32 {
        let sign = |a: u32| if signs >> a & 1 != 0 { -1.0 } else { 1.0 };
        let r = PreparedRay::new(&Ray::new(
            [0.0; 3],
            [sign(0) * 0.5, sign(1) * 2.0, sign(2)],
            0.0,
            1.0,
        ));
        for axis in axes {
            for kernel in Kernel::ALL {
                let node = Node::inner([0.0; 3], [1.0; 3], 1, axis, kernel);
                let negative = signs >> axis.index() & 1 != 0;
                assert_eq!(
                    r.right_first(node.meta) != 0,
                    kernel.right_first(negative),
                    "{kernel:?} on {axis:?}, signs {signs:03b}"
                );
            }
        }
    }
}

#[test]
fn degenerate_rays_are_not_traceable() {
    let ok = Ray::new([0.0; 3], [1.0, 0.0, 0.0], 0.0, 1.0);
    assert!(ok.is_traceable());
    for bad in [
        Ray { dir: [0.0; 3], ..ok },
        Ray {
            dir: [f32::NAN, 0.0, 1.0],
            ..ok
        },
        Ray {
            dir: [f32::INFINITY, 0.0, 1.0],
            ..ok
        },
        Ray {
            origin: [f32::NEG_INFINITY, 0.0, 0.0],
            ..ok
        },
        Ray { tmin: f32::NAN, ..ok },
        Ray { tmax: f32::NAN, ..ok },
        Ray { tmin: 2.0, ..ok },
    ] {
        assert!(!bad.is_traceable(), "{bad:?}");
    }
    assert!(Ray {
        tmax: f32::INFINITY,
        ..ok
    }
    .is_traceable());
}
