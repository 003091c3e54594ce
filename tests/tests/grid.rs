//! "Grid mode": triangles with (half-)integer coordinates and axis-parallel
//! rays with (half-)integer origins, where every quantity the intersection
//! test computes is exact, so the ground truth is known exactly. Trees must
//! match brute force and an independent integer oracle; closed meshes must be
//! watertight.

use srdh_build::sah::SahConfig;
use srdh_core::{occluded, Kernel, PreparedRay, Ray, Triangle};
use srdh_tests::{assert_agree, build, Rng};

/// `x` as an integer number of halves; panics if `x` is not a small multiple
/// of 1/2 (the oracle is exact only on such values).
fn halves(x: f32) -> i64 {
    let h = f64::from(x) * 2.0;
    assert!(h == h.round() && h.abs() < 1e6, "{x} is not a small half-integer");
    h as i64
}

fn cross(a: (i64, i64), b: (i64, i64), c: (i64, i64)) -> i64 {
    (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0)
}

/// Exact ray/triangle test for an axis-parallel ray with half-integer data:
/// the closed triangle, edges and vertices included; a ray parallel to the
/// triangle's plane (or a zero-area triangle) never hits; `tmin <= t <= tmax`
/// decided in integers.
fn exact_hit(triangle: &Triangle, ray: &Ray) -> bool {
    let axis = (0..3).find(|&k| ray.dir[k] != 0.0).expect("an axis-parallel ray");
    assert!(
        (0..3).all(|k| k == axis || ray.dir[k] == 0.0),
        "{ray:?} is not axis-parallel"
    );
    let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
    let p = (halves(ray.origin[i]), halves(ray.origin[j]));
    let v = triangle.v.map(|v| (halves(v[i]), halves(v[j]), halves(v[axis])));
    let (a, b, c) = ((v[0].0, v[0].1), (v[1].0, v[1].1), (v[2].0, v[2].1));
    let area = cross(a, b, c);
    if area == 0 {
        return false;
    }
    let weights = [cross(p, b, c), cross(a, p, c), cross(a, b, p)];
    if weights.iter().any(|w| w.signum() * area.signum() < 0) {
        return false;
    }
    // The hit's coordinate on `axis`, times `area`, in halves; then
    // t = (z − o) / d = num / den.
    let z_area: i64 = weights.iter().zip(&v).map(|(w, v)| w * v.2).sum();
    let num = z_area - halves(ray.origin[axis]) * area;
    let den = area * halves(ray.dir[axis]);
    let at_least = |bound: f32| -> bool {
        // num / den >= bound
        if bound == f32::NEG_INFINITY {
            return true;
        }
        if bound == f32::INFINITY {
            return false;
        }
        let scaled = i128::from(halves(bound)) * i128::from(den);
        let num = 2 * i128::from(num);
        if den > 0 {
            num >= scaled
        } else {
            num <= scaled
        }
    };
    let at_most = |bound: f32| -> bool {
        if bound == f32::INFINITY {
            return true;
        }
        if bound == f32::NEG_INFINITY {
            return false;
        }
        let scaled = i128::from(halves(bound)) * i128::from(den);
        let num = 2 * i128::from(num);
        if den > 0 {
            num <= scaled
        } else {
            num >= scaled
        }
    };
    at_least(ray.tmin) && at_most(ray.tmax)
}

/// Check one ray in grid mode: every traversal agrees with brute force, and
/// brute force, triangle by triangle, with the exact oracle.
fn check_exact(view: &srdh_core::BvhView<'_>, triangles: &[Triangle], ray: &Ray) -> bool {
    let prepared = PreparedRay::new(ray);
    for t in triangles {
        assert_eq!(
            t.intersect(&prepared).is_some(),
            exact_hit(t, ray),
            "{t:?} and {ray:?}"
        );
    }
    let exact = triangles.iter().any(|t| exact_hit(t, ray));
    assert_eq!(assert_agree(view, triangles, ray), exact, "{ray:?}");
    exact
}

fn integer_point(rng: &mut Rng, lo: i32, hi: i32) -> [f32; 3] {
    [0; 3].map(|_| rng.int(lo, hi) as f32)
}

/// An axis-parallel ray with an integer origin, a direction of ±1 or ±2 on
/// its axis (the other components ±0.0), and integer or infinite bounds.
fn grid_ray(rng: &mut Rng, lo: i32, hi: i32) -> Ray {
    let origin = integer_point(rng, lo, hi);
    let axis = rng.below(3);
    let mut dir = [0.0f32; 3].map(|z| if rng.chance(0.5) { -z } else { z });
    dir[axis] = rng.pick(&[1.0, -1.0, 2.0, -2.0]);
    let bound = |rng: &mut Rng| match rng.below(6) {
        0 => f32::NEG_INFINITY,
        1 => f32::INFINITY,
        _ => rng.int(-3, 10) as f32,
    };
    let (mut tmin, mut tmax) = (bound(rng), bound(rng));
    if rng.chance(0.8) && tmin > tmax {
        std::mem::swap(&mut tmin, &mut tmax);
    }
    if rng.chance(0.1) {
        tmax = tmin;
    }
    Ray::new(origin, dir, tmin, tmax)
}

fn random_config(rng: &mut Rng) -> SahConfig {
    SahConfig {
        bins: rng.int(2, 64) as usize,
        max_leaf_size: rng.int(1, 8) as u32,
        kernel: rng.pick(&Kernel::ALL),
        ..SahConfig::default()
    }
}

#[test]
fn integer_soups_match_the_exact_oracle() {
    let (mut hits, mut rays) = (0, 0);
    for seed in 0..300 {
        let mut rng = Rng::new(seed);
        let n = rng.int(1, 60) as usize;
        let span = rng.pick(&[1, 2, 4, 6]);
        let triangles: Vec<Triangle> = (0..n)
            .map(|_| {
                let a = integer_point(&mut rng, -span, span);
                let near = |rng: &mut Rng| a.map(|x| x + rng.int(-2, 2) as f32);
                Triangle::new(a, near(&mut rng), near(&mut rng))
            })
            .collect();
        let bvh = build(&triangles, &random_config(&mut rng));
        let view = bvh.view();
        for _ in 0..150 {
            let ray = grid_ray(&mut rng, -span - 3, span + 3);
            hits += usize::from(check_exact(&view, &triangles, &ray));
            rays += 1;
        }
    }
    assert!(
        hits * 10 > rays && hits * 10 < rays * 9,
        "{hits} of {rays} rays hit"
    );
}

/// The cube `[0, n]³`, each face cut into `n × n` unit squares, each square
/// into two triangles along a random diagonal, with random vertex order.
fn tessellated_cube(n: i32, rng: &mut Rng) -> Vec<Triangle> {
    let mut triangles = Vec::new();
    for axis in 0..3 {
        let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
        for side in [0, n] {
            for a in 0..n {
                for b in 0..n {
                    let corner = |da: i32, db: i32| {
                        let mut p = [0.0f32; 3];
                        p[axis] = side as f32;
                        p[i] = (a + da) as f32;
                        p[j] = (b + db) as f32;
                        p
                    };
                    let (p00, p10, p01, p11) = (corner(0, 0), corner(1, 0), corner(0, 1), corner(1, 1));
                    let halves = if rng.chance(0.5) {
                        [[p00, p10, p11], [p00, p11, p01]]
                    } else {
                        [[p00, p10, p01], [p10, p11, p01]]
                    };
                    for mut v in halves {
                        v.rotate_left(rng.below(3));
                        if rng.chance(0.5) {
                            v.swap(0, 1);
                        }
                        triangles.push(Triangle::new(v[0], v[1], v[2]));
                    }
                }
            }
        }
    }
    triangles
}

/// Every point `(a/2, b/2)` of the `[0, n]²` grid at half steps: vertices,
/// edge midpoints and square centres.
fn half_grid(n: i32) -> impl Iterator<Item = (f32, f32)> {
    (0..=2 * n).flat_map(move |a| (0..=2 * n).map(move |b| (a as f32 / 2.0, b as f32 / 2.0)))
}

#[test]
fn axis_parallel_rays_through_cube_vertices_and_edges_hit() {
    let n = 4;
    for seed in 0..4 {
        let mut rng = Rng::new(100 + seed);
        let triangles = tessellated_cube(n, &mut rng);
        let bvh = build(&triangles, &random_config(&mut rng));
        let view = bvh.view();
        for axis in 0..3 {
            let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
            for (x, y) in half_grid(n) {
                for (start, d) in [(-1.0, 1.0), (n as f32 + 1.0, -1.0), (-2.0, 2.0)] {
                    let mut origin = [0.0f32; 3];
                    origin[axis] = start;
                    origin[i] = x;
                    origin[j] = y;
                    let mut dir = [0.0f32; 3];
                    dir[axis] = d;
                    let ray = Ray::new(origin, dir, 0.0, f32::INFINITY);
                    // Through a vertex, an edge or a square of the near face
                    // (also on the cube's own edges and corners): a hit.
                    assert!(check_exact(&view, &triangles, &ray), "{ray:?}");
                    // Stopping one short of the face: no hit.
                    let short = Ray {
                        tmax: 1.0 / d.abs() - 0.5,
                        ..ray
                    };
                    assert!(!check_exact(&view, &triangles, &short), "{short:?}");
                }
            }
        }
    }
}

#[test]
fn rays_from_inside_a_closed_cube_always_hit() {
    let n = 4;
    let mut rng = Rng::new(7);
    let triangles = tessellated_cube(n, &mut rng);
    let bvh = build(&triangles, &SahConfig::default());
    let view = bvh.view();
    let centre = [n as f32 / 2.0; 3];
    // Aimed exactly at every vertex, edge midpoint and square centre of every
    // face, from the centre and from off-centre points.
    let origins = [centre, [0.5, 1.25, 3.75], [3.9, 0.1, 2.0], [1.0, 1.0, 1.0]];
    for origin in origins {
        for axis in 0..3 {
            let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
            for side in [0.0, n as f32] {
                for (x, y) in half_grid(n) {
                    let mut target = [0.0f32; 3];
                    target[axis] = side;
                    target[i] = x;
                    target[j] = y;
                    let dir = [0, 1, 2].map(|k| target[k] - origin[k]);
                    // (Not `tmax = 1`: the hit is exactly there, and off the
                    // exact grid its rounded `t` may land on either side.)
                    for tmax in [f32::INFINITY, 1.5] {
                        let ray = Ray::new(origin, dir, 0.0, tmax);
                        assert!(assert_agree(&view, &triangles, &ray), "{ray:?} to {target:?}");
                    }
                }
            }
        }
    }
    // And in random directions from random interior points.
    for _ in 0..20_000 {
        let origin = rng.point(0.01, n as f32 - 0.01);
        let mut dir = rng.point(-1.0, 1.0);
        if rng.chance(0.2) {
            dir[rng.below(3)] = 0.0;
        }
        if dir == [0.0; 3] {
            continue;
        }
        let ray = Ray::new(origin, dir, 0.0, f32::INFINITY);
        assert!(assert_agree(&view, &triangles, &ray), "{ray:?}");
    }
}

#[test]
fn rays_from_outside_through_cube_vertices_and_edges_hit() {
    let n = 4;
    let mut rng = Rng::new(8);
    let triangles = tessellated_cube(n, &mut rng);
    let bvh = build(&triangles, &SahConfig::default());
    let view = bvh.view();
    let mut rays = 0;
    for _ in 0..40 {
        for axis in 0..3 {
            let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
            for (side, outside) in [(0.0, -1.0), (n as f32, 1.0)] {
                // A generic point on the outer side of this face, so the ray
                // crosses the face's plane at the target and enters the cube
                // there (aimed at the cube's own edges from outside, a ray
                // may only touch it, which is no crossing).
                let mut origin = rng.point(-3.3, n as f32 + 3.3);
                origin[axis] = side + outside * rng.range(0.1, 3.0);
                for (x, y) in
                    half_grid(n).filter(|&(x, y)| x > 0.0 && y > 0.0 && x < n as f32 && y < n as f32)
                {
                    let mut target = [0.0f32; 3];
                    target[axis] = side;
                    target[i] = x;
                    target[j] = y;
                    let dir = [0, 1, 2].map(|k| target[k] - origin[k]);
                    let ray = Ray::new(origin, dir, 0.0, f32::INFINITY);
                    assert!(assert_agree(&view, &triangles, &ray), "{ray:?} to {target:?}");
                    rays += 1;
                }
            }
        }
    }
    // Interior vertices, edge midpoints and square centres of every face.
    assert_eq!(rays, 40 * 6 * 7 * 7);
}

/// A heightfield over `[0, n]²`: integer heights with neighbours at most one
/// apart, each unit square cut along a random diagonal.
fn heightfield(n: i32, rng: &mut Rng, flat: bool) -> Vec<Triangle> {
    let mut height = vec![vec![0i32; n as usize + 1]; n as usize + 1];
    if !flat {
        for (a, row) in height.iter_mut().enumerate() {
            for (b, h) in row.iter_mut().enumerate() {
                *h = i32::from((a + b) % 3 == 0) + i32::from(a % 4 == 1 && b % 2 == 0);
            }
        }
    }
    let p = |a: i32, b: i32| [a as f32, b as f32, height[a as usize][b as usize] as f32];
    let mut triangles = Vec::new();
    for a in 0..n {
        for b in 0..n {
            let (p00, p10, p01, p11) = (p(a, b), p(a + 1, b), p(a, b + 1), p(a + 1, b + 1));
            if rng.chance(0.5) {
                triangles.push(Triangle::new(p00, p10, p11));
                triangles.push(Triangle::new(p00, p11, p01));
            } else {
                triangles.push(Triangle::new(p00, p10, p01));
                triangles.push(Triangle::new(p10, p11, p01));
            }
        }
    }
    triangles
}

#[test]
fn rays_through_a_grid_of_quads_hit_at_every_vertex_and_edge() {
    let n = 8;
    for (seed, flat) in [(1, true), (2, false), (3, false)] {
        let mut rng = Rng::new(seed);
        let triangles = heightfield(n, &mut rng, flat);
        let bvh = build(&triangles, &random_config(&mut rng));
        let view = bvh.view();
        for (x, y) in half_grid(n) {
            // Straight down and straight up: exact.
            for (z, d) in [(5.0, -1.0), (-3.0, 1.0), (4.0, -2.0)] {
                let ray = Ray::new([x, y, z], [0.0, 0.0, d], 0.0, f32::INFINITY);
                assert!(check_exact(&view, &triangles, &ray), "{ray:?}");
                let neg_zero = Ray::new([x, y, z], [-0.0, -0.0, d], 0.0, f32::INFINITY);
                assert!(check_exact(&view, &triangles, &neg_zero), "{neg_zero:?}");
            }
            // Slanted, aimed exactly at an interior point of the surface: the
            // surface is a function of (x, y) and the slant is too shallow
            // to fold it, so the ray crosses it there. (At the boundary it
            // may only touch it.)
            let interior = x > 0.0 && y > 0.0 && x < n as f32 && y < n as f32;
            for _ in 0..if interior { 4 } else { 0 } {
                let target = [x, y, height_at(&triangles, x, y)];
                let dir = [rng.range(-0.15, 0.15), rng.range(-0.15, 0.15), -1.0];
                let origin = [0, 1, 2].map(|k| target[k] - 7.0 * dir[k]);
                let dir = [0, 1, 2].map(|k| target[k] - origin[k]);
                let ray = Ray::new(origin, dir, 0.0, f32::INFINITY);
                assert!(assert_agree(&view, &triangles, &ray), "{ray:?} to {target:?}");
            }
        }
    }
}

/// The height of the heightfield at a grid point (a vertex or an edge
/// midpoint lies on some triangle edge; any triangle containing it will do).
fn height_at(triangles: &[Triangle], x: f32, y: f32) -> f32 {
    let down = Ray::new([x, y, 100.0], [0.0, 0.0, -1.0], 0.0, f32::INFINITY);
    let prepared = PreparedRay::new(&down);
    let t = triangles
        .iter()
        .filter_map(|t| t.intersect(&prepared))
        .next()
        .expect("the heightfield covers its square");
    100.0 - t
}

#[test]
fn rays_along_shared_edges_match_the_oracle() {
    let n = 6;
    for (seed, flat) in [(4, true), (5, false)] {
        let mut rng = Rng::new(seed);
        let triangles = heightfield(n, &mut rng, flat);
        let bvh = build(&triangles, &random_config(&mut rng));
        let view = bvh.view();
        let mut hits = 0;
        for a in 0..=2 * n {
            for z in [0.0, 0.5, 1.0, 1.5, 2.0, 2.5] {
                let c = a as f32 / 2.0;
                // Along x at y = c and along y at x = c, both ways: on grid
                // lines these run along shared edges (in their plane).
                for (origin, dir) in [
                    ([-1.0, c, z], [1.0, 0.0, 0.0]),
                    ([n as f32 + 1.0, c, z], [-1.0, -0.0, 0.0]),
                    ([c, -1.0, z], [0.0, 1.0, 0.0]),
                    ([c, n as f32 + 1.0, z], [0.0, -1.0, -0.0]),
                ] {
                    let ray = Ray::new(origin, dir, 0.0, f32::INFINITY);
                    hits += usize::from(check_exact(&view, &triangles, &ray));
                }
            }
        }
        if flat {
            // Every such ray is parallel to the flat grid's plane: none hits.
            assert_eq!(hits, 0);
        } else {
            assert!(hits > 0);
        }
        // On a flat grid, a ray along a diagonal edge in the plane is in every
        // triangle's plane: no hit, from the tree either.
        if flat {
            for k in 0..n {
                let ray = Ray::new([k as f32 - 1.0, -1.0, 0.0], [1.0, 1.0, 0.0], 0.0, f32::INFINITY);
                assert!(!assert_agree(&view, &triangles, &ray));
                assert!(!occluded(&view, &ray));
            }
        }
    }
}
