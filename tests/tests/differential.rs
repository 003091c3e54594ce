//! Differential tests: the traversal of an SAH tree against brute force over
//! the same triangles and against the recursive reference, on random soups
//! and random (often nasty) rays. Any-hit is a boolean: agreement is exact.

use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{Config, FileFailurePersistence, TestRunner};
use srdh_build::sah::SahConfig;
use srdh_core::{occluded_batch, occluded_brute_force, Kernel, Ray, Triangle, MAX_DEPTH};
use srdh_tests::{assert_agree, build, levels_needed};

/// A point in `[-1, 1]³` (scaled and shifted later).
fn unit_point() -> impl Strategy<Value = [f32; 3]> {
    [-1.0f32..=1.0, -1.0f32..=1.0, -1.0f32..=1.0]
}

/// A triangle in unit coordinates, of one of several awkward shapes.
fn unit_triangle() -> impl Strategy<Value = [[f32; 3]; 3]> {
    prop_oneof![
        // General position.
        3 => [unit_point(), unit_point(), unit_point()],
        // A sliver: the third vertex almost on the line of the first two.
        1 => (unit_point(), unit_point(), 0.0f32..1.0, -1e-6f32..1e-6).prop_map(|(a, b, s, e)| {
            let c = [0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * s + e);
            [a, b, c]
        }),
        // Zero area: a repeated vertex, or three collinear vertices.
        1 => (unit_point(), unit_point(), 0.0f32..1.0, any::<bool>()).prop_map(|(a, b, s, repeat)| {
            let c = if repeat { a } else { [0, 1, 2].map(|k| a[k] + (b[k] - a[k]) * s) };
            [a, b, c]
        }),
        // Flat on an axis: a zero-thickness box.
        1 => (unit_point(), unit_point(), unit_point(), 0usize..3).prop_map(|(a, mut b, mut c, axis)| {
            b[axis] = a[axis];
            c[axis] = a[axis];
            [a, b, c]
        }),
        // Tiny, around a point.
        1 => (unit_point(), unit_point(), unit_point()).prop_map(|(a, b, c)| {
            let tiny = |p: [f32; 3]| [0, 1, 2].map(|k| a[k] + p[k] * 1e-4);
            [a, tiny(b), tiny(c)]
        }),
    ]
}

#[derive(Clone, Debug)]
struct Scene {
    triangles: Vec<Triangle>,
    /// The scale of the coordinates, for making rays.
    scale: f32,
}

/// A soup: triangles in clusters around a few centres, at one of many scales.
fn scene() -> impl Strategy<Value = Scene> {
    let scale = prop::sample::select(vec![1e-18f32, 1e-6, 1e-2, 1.0, 1.0, 1.0, 7.5, 1e3, 1e8, 1e18]);
    let spread = prop::sample::select(vec![0.0f32, 0.05, 1.0, 10.0]);
    let centres = prop::collection::vec(unit_point(), 1..4);
    let triangles = prop::collection::vec((any::<prop::sample::Index>(), unit_triangle()), 0..48);
    (scale, spread, centres, triangles).prop_map(|(scale, spread, centres, triangles)| Scene {
        triangles: triangles
            .into_iter()
            .map(|(centre, v)| {
                let c = centre.get(&centres);
                let p = |p: [f32; 3]| [0, 1, 2].map(|k| (c[k] * spread + p[k]) * scale);
                Triangle::new(p(v[0]), p(v[1]), p(v[2]))
            })
            .collect(),
        scale,
    })
}

/// A point on the plane of a triangle: barycentric weights `(1 − u − v, u, v)`,
/// inside the triangle for `u, v ≥ 0, u + v ≤ 1`, outside otherwise.
#[derive(Clone, Copy, Debug)]
struct OnTriangle {
    triangle: prop::sample::Index,
    u: f32,
    v: f32,
}

impl OnTriangle {
    fn point(&self, triangles: &[Triangle]) -> Option<[f32; 3]> {
        if triangles.is_empty() {
            return None;
        }
        let t = self.triangle.get(triangles);
        let w = 1.0 - self.u - self.v;
        Some([0, 1, 2].map(|k| w * t.v[0][k] + self.u * t.v[1][k] + self.v * t.v[2][k]))
    }
}

fn on_triangle() -> impl Strategy<Value = OnTriangle> {
    let weight = prop_oneof![
        3 => -0.2f32..1.2,
        // Vertices and edges exactly.
        1 => prop::sample::select(vec![0.0f32, 0.5, 1.0]),
    ];
    (any::<prop::sample::Index>(), weight.clone(), weight).prop_map(|(triangle, u, v)| OnTriangle {
        triangle,
        u,
        v,
    })
}

#[derive(Clone, Copy, Debug)]
enum Origin {
    /// Anywhere in the scene's range.
    Free([f32; 3]),
    /// On the plane of a triangle (so possibly on the triangle itself).
    OnPlane(OnTriangle),
}

#[derive(Clone, Copy, Debug)]
enum Direction {
    Free([f32; 3]),
    /// Towards a point on (or near) a triangle, reached at `t = 1`.
    Towards(OnTriangle),
    /// Along one axis.
    Axis(usize, bool),
}

#[derive(Clone, Copy, Debug)]
enum Range {
    Unbounded,
    Unit,
    /// `tmin = tmax`.
    Point(f32),
    Between(f32, f32),
    Everything,
}

#[derive(Clone, Copy, Debug)]
struct RaySpec {
    origin: Origin,
    dir: Direction,
    /// Bit `k` replaces direction component `k` by a zero; bit `k + 3` makes
    /// that zero `-0.0`.
    zeros: u8,
    range: Range,
}

fn ray_spec() -> impl Strategy<Value = RaySpec> {
    let origin = prop_oneof![
        2 => [-2.0f32..2.0, -2.0f32..2.0, -2.0f32..2.0].prop_map(Origin::Free),
        1 => on_triangle().prop_map(Origin::OnPlane),
    ];
    let dir = prop_oneof![
        2 => unit_point().prop_map(Direction::Free),
        4 => on_triangle().prop_map(Direction::Towards),
        1 => (0usize..3, any::<bool>()).prop_map(|(a, s)| Direction::Axis(a, s)),
    ];
    let zeros = prop_oneof![3 => Just(0u8), 1 => 0u8..64];
    let range = prop_oneof![
        3 => Just(Range::Unbounded),
        2 => Just(Range::Unit),
        1 => prop::sample::select(vec![0.0f32, 0.5, 1.0, 2.0]).prop_map(Range::Point),
        1 => (-1.0f32..3.0, -1.0f32..3.0).prop_map(|(a, b)| Range::Between(a, b)),
        1 => Just(Range::Everything),
    ];
    (origin, dir, zeros, range).prop_map(|(origin, dir, zeros, range)| RaySpec {
        origin,
        dir,
        zeros,
        range,
    })
}

impl RaySpec {
    fn ray(&self, scene: &Scene) -> Ray {
        let s = scene.scale;
        let tris = &scene.triangles;
        let origin = match self.origin {
            Origin::Free(p) => p.map(|x| x * s),
            Origin::OnPlane(on) => on.point(tris).unwrap_or([0.0; 3]),
        };
        let mut dir = match self.dir {
            Direction::Free(d) => d.map(|x| x * s),
            Direction::Towards(on) => {
                let target = on.point(tris).unwrap_or([s; 3]);
                [0, 1, 2].map(|k| target[k] - origin[k])
            }
            Direction::Axis(axis, negative) => {
                let mut d = [0.0; 3];
                d[axis] = if negative { -s } else { s };
                d
            }
        };
        for (k, d) in dir.iter_mut().enumerate() {
            if self.zeros & (1 << k) != 0 {
                *d = if self.zeros & (8 << k) != 0 { -0.0 } else { 0.0 };
            }
        }
        let (tmin, tmax) = match self.range {
            Range::Unbounded => (0.0, f32::INFINITY),
            Range::Unit => (0.0, 1.0),
            Range::Point(t) => (t, t),
            Range::Between(a, b) => (a, b),
            Range::Everything => (f32::NEG_INFINITY, f32::INFINITY),
        };
        Ray::new(origin, dir, tmin, tmax)
    }
}

#[derive(Clone, Copy, Debug)]
struct ConfigSpec {
    max_leaf_size: u32,
    bins: usize,
    /// Levels beyond the fewest the build can use; `None` for [`MAX_DEPTH`].
    depth_slack: Option<usize>,
    kernel: Kernel,
    triangle_cost: f32,
}

impl ConfigSpec {
    fn config(&self, triangles: usize) -> SahConfig {
        let max_depth = match self.depth_slack {
            Some(slack) => (levels_needed(triangles, self.max_leaf_size) + 1 + slack).min(MAX_DEPTH),
            None => MAX_DEPTH,
        };
        SahConfig {
            bins: self.bins,
            traversal_cost: 1.0,
            triangle_cost: self.triangle_cost,
            max_leaf_size: self.max_leaf_size,
            max_depth,
            kernel: self.kernel,
        }
    }
}

fn config_spec() -> impl Strategy<Value = ConfigSpec> {
    (
        1u32..=8,
        2usize..=64,
        prop_oneof![Just(None), (0usize..3).prop_map(Some)],
        prop::sample::select(Kernel::ALL.to_vec()),
        prop::sample::select(vec![0.0f32, 0.25, 1.0, 4.0]),
    )
        .prop_map(
            |(max_leaf_size, bins, depth_slack, kernel, triangle_cost)| ConfigSpec {
                max_leaf_size,
                bins,
                depth_slack,
                kernel,
                triangle_cost,
            },
        )
}

/// Build, then check every ray; returns (hits, misses).
fn check_case(scene: &Scene, config: &ConfigSpec, rays: &[RaySpec]) -> (usize, usize) {
    let config = config.config(scene.triangles.len());
    let bvh = build(&scene.triangles, &config);
    let view = bvh.view();
    // The depth bound and leaf size hold, also when the balanced fallback ran.
    assert!(
        view.depth() as usize <= config.max_depth,
        "depth {} > {config:?}",
        view.depth()
    );
    for node in view.nodes() {
        assert!(
            node.triangle_count() <= config.max_leaf_size,
            "{node:?} with {config:?}"
        );
    }
    let rays: Vec<Ray> = rays.iter().map(|r| r.ray(scene)).collect();
    let mut batch = vec![false; rays.len()];
    occluded_batch(&view, &rays, &mut batch).unwrap();
    let mut hits = 0;
    for (ray, &answer) in rays.iter().zip(&batch) {
        let hit = assert_agree(&view, &scene.triangles, ray);
        assert_eq!(answer, hit, "occluded_batch for {ray:?}");
        // Brute force over the tree's permuted copy agrees too.
        assert_eq!(occluded_brute_force(view.triangles(), ray), hit, "{ray:?}");
        hits += usize::from(hit);
    }
    (hits, rays.len() - hits)
}

proptest! {
    // Cases found before are replayed first from the file (relative to the
    // tests crate, where cargo runs its tests).
    #![proptest_config(Config {
        cases: 2048,
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "proptest-regressions/differential.txt"
        ))),
        ..Config::default()
    })]

    #[test]
    fn sah_traversal_matches_brute_force_and_reference(
        scene in scene(),
        config in config_spec(),
        rays in prop::collection::vec(ray_spec(), 1..40),
    ) {
        check_case(&scene, &config, &rays);
    }
}

/// The generators are not vacuous: over a fixed-seed sample, plenty of rays
/// hit and plenty miss, rays with `tmin = tmax` and zero direction components
/// occur, and the balanced fallback is exercised.
#[test]
fn generators_produce_hits_misses_and_edge_cases() {
    let mut runner = TestRunner::deterministic();
    let strategy = (scene(), config_spec(), prop::collection::vec(ray_spec(), 1..40));
    let (mut hits, mut misses, mut point_ranges, mut zeros, mut shallow) = (0, 0, 0, 0, 0);
    for _ in 0..200 {
        let (scene, config, rays) = strategy.new_tree(&mut runner).unwrap().current();
        let (h, m) = check_case(&scene, &config, &rays);
        hits += h;
        misses += m;
        point_ranges += rays.iter().filter(|r| matches!(r.range, Range::Point(_))).count();
        zeros += rays.iter().filter(|r| r.zeros != 0).count();
        shallow += usize::from(config.depth_slack == Some(0) && scene.triangles.len() > 8);
    }
    let total = hits + misses;
    assert!(hits * 5 > total, "only {hits} of {total} rays hit");
    assert!(misses * 5 > total, "only {misses} of {total} rays missed");
    assert!(
        point_ranges > 50 && zeros > 50 && shallow > 5,
        "{point_ranges} {zeros} {shallow}"
    );
}

// Named cases the property test found (each failed before the fix in
// `srdh-core/src/geometry.rs` that it names).

fn lone_leaf(triangle: &Triangle) -> [srdh_core::Node; 1] {
    [srdh_core::Node::leaf(triangle.min(), triangle.max(), 0, 1)]
}

/// Edge functions below the f32 range: the double-precision retry must decide
/// with its own signs, not with values rounded back to (signless) zero.
#[test]
fn edge_functions_below_the_f32_range_keep_their_sign() {
    let s = 1.5e-45f64.sqrt() as f32;
    let triangle = Triangle::new([0.0; 3], [s, 0.0, 0.0], [0.0, s, 0.0]);
    let nodes = lone_leaf(&triangle);
    let view = srdh_core::BvhView::new(&nodes, std::slice::from_ref(&triangle)).unwrap();
    // Both points are inside the triangle's box; only the first is inside it.
    for (p, inside) in [(0.3, true), (0.6, false), (0.45, true), (0.55, false)] {
        let ray = Ray::new([p * s, p * s, 1.0], [0.0, 0.0, -1.0], 0.0, f32::INFINITY);
        let prepared = srdh_core::PreparedRay::new(&ray);
        assert_eq!(triangle.intersect(&prepared).is_some(), inside, "{p}");
        assert_eq!(assert_agree(&view, &[triangle], &ray), inside, "{p}");
    }
}

/// A hit exactly at `t = tmax` on a triangle that is flat on its box's face:
/// `105 · fl(1/56)` rounds above `105/56 = 1.875`, so the box test must
/// widen its near distance or cull the hit.
#[test]
fn hit_at_tmax_on_a_flat_box_face_is_not_culled() {
    let triangle = Triangle::new([0.0; 3], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]);
    let nodes = lone_leaf(&triangle);
    let view = srdh_core::BvhView::new(&nodes, std::slice::from_ref(&triangle)).unwrap();
    let ray = Ray::new([-105.0, 0.25, 0.25], [56.0, 0.0, 0.0], 0.0, 1.875);
    let (n, d) = std::hint::black_box((105.0f32, 56.0f32));
    assert!(n * (1.0 / d) > 1.875);
    assert!(assert_agree(&view, &[triangle], &ray));
    assert!(!assert_agree(
        &view,
        &[triangle],
        &Ray {
            tmax: 1.874_999_9,
            ..ray
        }
    ));
    // The same from the other side, and at `tmin`.
    let back = Ray::new([105.0, 0.25, 0.25], [-56.0, 0.0, 0.0], 0.0, 1.875);
    assert!(assert_agree(&view, &[triangle], &back));
    let at_tmin = Ray {
        tmin: 1.875,
        tmax: f32::INFINITY,
        ..ray
    };
    assert!(assert_agree(&view, &[triangle], &at_tmin));
}

/// The case that found the above: a shadow ray to a point just past a
/// triangle flat on a box face (the plane is at `t = 1 + 3.9e-8`). Tree and
/// brute force must agree on both sides of it.
#[test]
fn shadow_ray_ending_at_a_flat_box_face_agrees() {
    let triangle = Triangle::new(
        [-42175444.0, -60682490.0, 72243140.0],
        [-42175444.0, 16418685.0, -23109672.0],
        [-42175444.0, -49645360.0, 64081656.0],
    );
    let ray = Ray::new(
        [-144745500.0, 66602580.0, 150194430.0],
        [102570056.0, -122128984.0, -83496270.0],
        0.0,
        1.0,
    );
    let nodes = lone_leaf(&triangle);
    let view = srdh_core::BvhView::new(&nodes, std::slice::from_ref(&triangle)).unwrap();
    assert!(!assert_agree(&view, &[triangle], &ray));
    assert!(assert_agree(
        &view,
        &[triangle],
        &Ray {
            tmax: 1.000_000_1,
            ..ray
        }
    ));
}

/// An origin a rounding error above a triangle's plane, moving away from it:
/// the triangle test's `t` comes out positive, but the segment does not reach
/// the plane, so it is no hit (and the tree, which culls by boxes, agrees).
#[test]
fn origin_just_off_the_plane_moving_away_is_no_hit() {
    let triangle = Triangle::new(
        [-5.7515905e-7, -2.921815e-7, 4.5600504e-7],
        [5.828286e-7, 8.109258e-7, 4.5600504e-7],
        [2.6470394e-7, 4.4696654e-7, 4.5600504e-7],
    );
    let ray = Ray::new(
        [-2.9171034e-7, -2.3565475e-8, 4.560051e-7],
        [-9.3971425e-7, 2.9661803e-7, 8.4469843e-7],
        0.0,
        1.0,
    );
    let nodes = lone_leaf(&triangle);
    let view = srdh_core::BvhView::new(&nodes, std::slice::from_ref(&triangle)).unwrap();
    assert!(!assert_agree(&view, &[triangle], &ray));
    // Reversed, the segment does reach the plane, at `t ≈ 7e-8`, which is
    // below the triangle test's rounding error there: hit or not, the tree
    // must agree with brute force.
    let back = Ray::new(ray.origin, ray.dir.map(|d| -d), 0.0, 1.0);
    assert_agree(&view, &[triangle], &back);
}
