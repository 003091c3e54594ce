//! Instances against brute force over the transformed triangles.
//!
//! Transforms that `f32` applies exactly (axis permutations with sign
//! flips, mirrors among them, times a power of two, plus an integer shift)
//! on grid coordinates make the world and object-space tests the same
//! computation up to exact scalings, so there the top level must equal
//! brute force over the placed triangles ray for ray. General transforms
//! (rotations, uneven scales, mirrors) round: there the top level must
//! equal the instance-by-instance definition (`occluded_reference`)
//! exactly, and brute force over the placed triangles on every ray that an
//! `f64` test finds clear of rounding's reach.

use srdh_build::instances::TopLevel;
use srdh_build::sah::SahConfig;
use srdh_build::tree::Bvh;
use srdh_core::instance::{occluded, occluded_counted, occluded_reference};
use srdh_core::{
    occluded_brute_force, BvhView, Instance, InstanceError, Kernel, Node, Ray, TopLevelError, TopLevelView,
    Triangle,
};
use srdh_eval::procedural::city;
use srdh_tests::{build, Rng};

/// `triangle` placed by `m` (3×4 row-major) in `f32`, as a world-space
/// mesh would hold it.
fn place(m: &[[f32; 4]; 3], triangle: &Triangle) -> Triangle {
    let apply = |[x, y, z]: [f32; 3]| m.map(|r| r[0] * x + r[1] * y + r[2] * z + r[3]);
    Triangle {
        v: triangle.v.map(apply),
    }
}

/// Every prototype triangle of every instance, placed.
fn world_triangles(top: &TopLevelView<'_>) -> Vec<Triangle> {
    top.instances()
        .iter()
        .flat_map(|i| {
            let m = *i.world_from_object();
            top.prototypes()[i.prototype() as usize]
                .triangles()
                .iter()
                .map(move |t| place(&m, t))
        })
        .collect()
}

/// A tree over `triangles` whose kernels vary from node to node.
fn prototype(triangles: &[Triangle], seed: usize) -> Bvh {
    let mut bvh = build(triangles, &SahConfig::default());
    bvh.set_kernels(|i, _| Kernel::ALL[(i * 7 + seed) % 4]);
    bvh
}

/// Snapped to multiples of 1/4.
fn snapped(triangles: &[Triangle]) -> Vec<Triangle> {
    triangles
        .iter()
        .map(|t| Triangle {
            v: t.v.map(|p| p.map(|x| (x * 4.0).round() / 4.0)),
        })
        .collect()
}

/// A ray from a point of one instance's box (or near it) to a point of
/// another's, as a shadow ray between props goes, its coordinates made by
/// `coordinate`; a fifth of them start inside a box.
fn ray_between(
    rng: &mut Rng,
    boxes: &[([f32; 3], [f32; 3])],
    coordinate: &mut impl FnMut(&mut Rng, f32, f32) -> f32,
) -> Ray {
    let mut point = |rng: &mut Rng, inside: bool| {
        let (min, max) = boxes[rng.below(boxes.len())];
        let grow = if inside { 0.0 } else { 0.3 };
        core::array::from_fn(|k| {
            let pad = (max[k] - min[k]) * grow;
            coordinate(rng, min[k] - pad, max[k] + pad)
        })
    };
    let inside = rng.chance(0.2);
    let origin: [f32; 3] = point(rng, inside);
    let target: [f32; 3] = point(rng, false);
    let dir = core::array::from_fn(|k| target[k] - origin[k]);
    let tmax = rng.pick(&[1.0, 0.5, 2.0, f32::INFINITY]);
    Ray::new(origin, dir, 0.0, tmax)
}

/// The top level's leaf boxes: each instance's world bounds.
fn leaf_boxes(top: &TopLevel<'_>) -> Vec<([f32; 3], [f32; 3])> {
    top.nodes()
        .iter()
        .filter(|n| n.is_leaf())
        .map(|n| (n.min, n.max))
        .collect()
}

/// A signed permutation of the axes (mirrors among them) times `scale`,
/// then `shift`.
fn signed_permutation(rng: &mut Rng, scale: f32, shift: [f32; 3]) -> [[f32; 4]; 3] {
    let perms = [[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]];
    let perm = rng.pick(&perms);
    core::array::from_fn(|row| {
        let mut r = [0.0; 4];
        r[perm[row]] = if rng.chance(0.5) { -scale } else { scale };
        r[3] = shift[row];
        r
    })
}

#[test]
fn exact_transforms_answer_as_brute_force_over_the_placed_triangles() {
    let mut rng = Rng::new(27);
    // Two city blocks (closed buildings on their ground), one snapped soup
    // with zero-area triangles among them.
    let meshes = [
        snapped(&city(500, 1).triangles),
        snapped(&city(300, 2).triangles),
        snapped(&srdh_tests::random_soup(&mut rng, 300, 20.0)),
    ];
    let trees: Vec<Bvh> = meshes.iter().enumerate().map(|(k, m)| prototype(m, k)).collect();
    let views: Vec<BvhView<'_>> = trees.iter().map(Bvh::view).collect();
    let mut instances = vec![Instance::new(
        [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]],
        0,
    )
    .unwrap()];
    let mut mirrors = 0;
    while instances.len() < 40 {
        let scale = rng.pick(&[0.25, 0.5, 1.0, 2.0]);
        let shift = [0, 1, 2].map(|_| rng.int(-100, 100) as f32);
        let m = signed_permutation(&mut rng, scale, shift);
        let linear = determinant(&m);
        mirrors += usize::from(linear < 0.0);
        instances.push(Instance::new(m, rng.below(views.len()) as u32).unwrap());
    }
    assert!(mirrors > 5, "{mirrors} mirrors");
    let mut top = TopLevel::build(&views, &instances).unwrap();
    let boxes = leaf_boxes(&top);
    // Coordinates on a 1/16 grid (1/32 for midpoints), directions with one
    // largest component: every step of both tests then rounds alike up to
    // exact scalings, and the double-precision parts are exact.
    let mut on_grid = |rng: &mut Rng, lo: f32, hi: f32| {
        let (lo, hi) = ((lo * 16.0).floor() as i32, (hi * 16.0).ceil() as i32);
        rng.int(lo, hi) as f32 / 16.0
    };
    let world = world_triangles(&top.view());
    // Half the rays aim at a vertex or an edge's midpoint of a placed
    // triangle, ending there or beyond: decided on an edge, where the
    // slightest difference between the two computations would show.
    let mut rays = Vec::new();
    while rays.len() < 2000 {
        let mut ray = ray_between(&mut rng, &boxes, &mut on_grid);
        if rays.len() % 2 == 0 {
            let t = world[rng.below(world.len())];
            let (a, b) = (t.v[rng.below(3)], t.v[rng.below(3)]);
            let target: [f32; 3] = core::array::from_fn(|k| (a[k] + b[k]) * 0.5);
            ray.dir = core::array::from_fn(|k| target[k] - ray.origin[k]);
            ray.tmax = rng.pick(&[1.0, 1.0, 2.0, f32::INFINITY]);
        }
        let mut m = ray.dir.map(f32::abs);
        m.sort_by(f32::total_cmp);
        if m[2] > m[1] {
            rays.push(ray);
        }
    }
    let check = |top: &TopLevel<'_>| -> usize {
        let view = top.view();
        let mut hits = 0;
        for ray in &rays {
            let hit = occluded(&view, ray);
            assert_eq!(hit, occluded_brute_force(&world, ray), "{ray:?}");
            assert_eq!(hit, occluded_reference(&view, ray), "{ray:?}");
            assert_eq!(hit, occluded_counted(&view, ray).0, "{ray:?}");
            hits += usize::from(hit);
        }
        hits
    };
    let hits = check(&top);
    assert!(hits > 300 && hits < 1900, "{hits} of {} hit", rays.len());
    // The top level's own kernels, from half the rays: the same answers.
    top.choose_kernels(&rays[..1000]);
    assert_eq!(check(&top), hits);
}

/// The determinant of a transform's linear part.
fn determinant(m: &[[f32; 4]; 3]) -> f32 {
    let [a, b, c] = m.map(|r| [r[0], r[1], r[2]]);
    a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0])
        + a[2] * (b[0] * c[1] - b[1] * c[0])
}

/// A rotation (a random unit quaternion's) times uneven scales, each
/// mirrored at random, then `shift`.
fn general_transform(rng: &mut Rng, shift: [f32; 3]) -> [[f32; 4]; 3] {
    let q: [f32; 4] = core::array::from_fn(|_| rng.range(-1.0, 1.0));
    let n = q.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-3);
    let [w, x, y, z] = q.map(|c| c / n);
    let r = [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ];
    let scale: [f32; 3] = core::array::from_fn(|_| {
        let s = rng.range(0.3, 3.0);
        if rng.chance(0.3) {
            -s
        } else {
            s
        }
    });
    core::array::from_fn(|i| {
        [
            r[i][0] * scale[0],
            r[i][1] * scale[1],
            r[i][2] * scale[2],
            shift[i],
        ]
    })
}

/// How `ray` meets `triangle` (given in `f64`) by an `f64` test:
/// `(loose, strict)`, a hit with every margin widened and narrowed by
/// 10⁻³ (barycentric, relative `t`, and the sine of a grazing angle). A
/// ray that one meets and the other does not is within rounding's reach.
fn f64_hit(ray: &Ray, v: &[[f64; 3]; 3]) -> (bool, bool) {
    const EPS: f64 = 1e-3;
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let (o, d) = (ray.origin.map(f64::from), ray.dir.map(f64::from));
    let (e1, e2) = (sub(v[1], v[0]), sub(v[2], v[0]));
    let p = cross(d, e2);
    let det = dot(e1, p);
    let area = dot(cross(e1, e2), cross(e1, e2)).sqrt();
    let grazing = det.abs() <= EPS * area * dot(d, d).sqrt();
    if area == 0.0 || grazing {
        // Near its plane (or a triangle of no area, which the placed
        // copy's rounding may give some): in reach if near its box.
        let lo: [f64; 3] = core::array::from_fn(|k| v[0][k].min(v[1][k]).min(v[2][k]));
        let hi: [f64; 3] = core::array::from_fn(|k| v[0][k].max(v[1][k]).max(v[2][k]));
        let pad = EPS * (1.0 + (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max));
        let (mut near, mut far) = (f64::from(ray.tmin), f64::from(ray.tmax));
        for k in 0..3 {
            let (a, b) = ((lo[k] - pad - o[k]) / d[k], (hi[k] + pad - o[k]) / d[k]);
            if d[k] == 0.0 {
                if o[k] < lo[k] - pad || o[k] > hi[k] + pad {
                    return (false, false);
                }
                continue;
            }
            near = near.max(a.min(b));
            far = far.min(a.max(b));
        }
        return (near <= far, false);
    }
    let s = sub(o, v[0]);
    let u = dot(s, p) / det;
    let q = cross(s, e1);
    let w = dot(d, q) / det;
    let t = dot(e2, q) / det;
    let bary = u.min(w).min(1.0 - u - w);
    let dt = EPS * (1.0 + t.abs());
    let (tmin, tmax) = (f64::from(ray.tmin), f64::from(ray.tmax));
    let loose = bary >= -EPS && t >= tmin - dt && t <= tmax + dt;
    let strict = bary >= EPS && t >= tmin + dt && t <= tmax - dt;
    (loose, strict)
}

/// `ray` mapped into object space by the inverse of `m`, in `f64`: the
/// origin and direction, and for each coordinate of both the most an `f32`
/// evaluation may be off, `16ε·(Σⱼ|L⁻¹ᵢⱼ·xⱼ| + |t'ᵢ|)` (`t' = 0` for the
/// direction), with room for the inverse's own rounding.
fn exact_object_ray(m: &[[f32; 4]; 3], ray: &Ray) -> [([f64; 3], [f64; 3]); 2] {
    let l = m.map(|r| [r[0], r[1], r[2]].map(f64::from));
    let cof = |i: usize, j: usize| {
        let (r, c) = ([(i + 1) % 3, (i + 2) % 3], [(j + 1) % 3, (j + 2) % 3]);
        l[r[0]][c[0]] * l[r[1]][c[1]] - l[r[0]][c[1]] * l[r[1]][c[0]]
    };
    let det: f64 = (0..3).map(|j| l[0][j] * cof(0, j)).sum();
    let inv: [[f64; 3]; 3] = core::array::from_fn(|i| core::array::from_fn(|j| cof(j, i) / det));
    let t = m.map(|r| f64::from(r[3]));
    let shift: [f64; 3] = core::array::from_fn(|i| -(0..3).map(|j| inv[i][j] * t[j]).sum::<f64>());
    let map = |x: [f32; 3], shift: [f64; 3]| {
        let x = x.map(f64::from);
        let value = core::array::from_fn(|i| (0..3).map(|j| inv[i][j] * x[j]).sum::<f64>() + shift[i]);
        let reach = core::array::from_fn(|i| {
            let size: f64 = (0..3).map(|j| (inv[i][j] * x[j]).abs()).sum::<f64>() + shift[i].abs();
            16.0 * f64::from(f32::EPSILON) * size
        });
        (value, reach)
    };
    [map(ray.origin, shift), map(ray.dir, [0.0; 3])]
}

#[test]
fn general_transforms_answer_as_the_definition_and_as_brute_force_beyond_rounding() {
    let mut rng = Rng::new(8);
    let soup: Vec<Triangle> = (0..200)
        .map(|_| {
            let a = rng.point(-5.0, 5.0);
            let b = core::array::from_fn(|k| a[k] + rng.range(-2.0, 2.0));
            let c = core::array::from_fn(|k| a[k] + rng.range(-2.0, 2.0));
            Triangle::new(a, b, c)
        })
        .collect();
    let meshes = [city(400, 3).triangles, soup];
    let trees: Vec<Bvh> = meshes.iter().enumerate().map(|(k, m)| prototype(m, k)).collect();
    let views: Vec<BvhView<'_>> = trees.iter().map(Bvh::view).collect();
    let instances: Vec<Instance> = (0..30)
        .map(|_| {
            let shift = rng.point(-60.0, 60.0);
            let m = general_transform(&mut rng, shift);
            Instance::new(m, rng.below(views.len()) as u32).unwrap()
        })
        .collect();
    let mut top = TopLevel::build(&views, &instances).unwrap();
    let boxes = leaf_boxes(&top);
    let mut anywhere = |rng: &mut Rng, lo: f32, hi: f32| rng.range(lo, hi);
    let rays: Vec<Ray> = (0..1500)
        .map(|_| ray_between(&mut rng, &boxes, &mut anywhere))
        .collect();
    top.choose_kernels(&rays[..500]);
    let view = top.view();
    let world = world_triangles(&view);
    // The placed triangles in f64, from the f32 transform's exact entries.
    let exact: Vec<[[f64; 3]; 3]> = view
        .instances()
        .iter()
        .flat_map(|i| {
            let m = i.world_from_object().map(|r| r.map(f64::from));
            view.prototypes()[i.prototype() as usize]
                .triangles()
                .iter()
                .map(move |t| {
                    t.v.map(|p| {
                        let p = p.map(f64::from);
                        m.map(|r| r[0] * p[0] + r[1] * p[1] + r[2] * p[2] + r[3])
                    })
                })
        })
        .collect();
    // The object-space rays are the exact ones, rounded.
    for instance in view.instances() {
        for ray in &rays[..200] {
            let object = instance.object_ray(ray);
            let [origin, dir] = exact_object_ray(instance.world_from_object(), ray);
            for ((got, (want, reach)), what) in [(object.origin, origin), (object.dir, dir)]
                .into_iter()
                .zip(["origin", "direction"])
            {
                for k in 0..3 {
                    let error = (f64::from(got[k]) - want[k]).abs();
                    assert!(
                        error <= reach[k],
                        "{what} {k}: {error:e} > {:e}, {ray:?}",
                        reach[k]
                    );
                }
            }
            assert_eq!((object.tmin, object.tmax), (ray.tmin, ray.tmax));
        }
    }
    let (mut hits, mut in_reach, mut disagreements) = (0, 0, 0);
    for ray in &rays {
        let hit = occluded(&view, ray);
        assert_eq!(hit, occluded_reference(&view, ray), "{ray:?}");
        hits += usize::from(hit);
        let brute = occluded_brute_force(&world, ray);
        let (mut loose, mut strict) = (false, false);
        for t in &exact {
            let (l, s) = f64_hit(ray, t);
            loose |= l && !s;
            strict |= s;
        }
        // Clear of rounding: some triangle is hit by a margin, or none is
        // within reach of one.
        if strict || !loose {
            assert_eq!(hit, strict, "{ray:?}");
            assert_eq!(brute, strict, "{ray:?}");
        } else {
            in_reach += 1;
        }
        disagreements += usize::from(hit != brute);
    }
    assert!(hits > 200 && hits < 1300, "{hits} of {} hit", rays.len());
    assert!(
        in_reach * 50 < rays.len(),
        "{in_reach} rays within rounding's reach"
    );
    assert!(disagreements <= in_reach, "{disagreements} > {in_reach}");
}

#[test]
fn instance_records_from_arbitrary_bytes_are_checked_not_trusted() {
    let mut rng = Rng::new(3);
    let triangles = [Triangle::new([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])];
    let nodes = [Node::leaf([0.0; 3], [1.0, 1.0, 0.0], 0, 1)];
    let prototypes = [BvhView::new(&nodes, &triangles).unwrap()];
    let identity = Instance::new(
        [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]],
        0,
    )
    .unwrap();
    let (min, max) = identity.world_bounds(&prototypes).unwrap();
    let top = [Node::leaf(min, max, 0, 1)];
    let ray = Ray::new([0.25, 0.25, -1.0], [0.0, 0.0, 2.0], 0.0, 1.0);
    let (mut accepted, mut refused) = (0, 0);
    for round in 0..2000 {
        // The valid record, random words, or the valid record with one
        // word changed.
        let mut words: [u32; 25] = bytemuck::cast(identity);
        match round % 10 {
            0 => {}
            1..=5 => words = core::array::from_fn(|_| rng.next_u64() as u32),
            _ => words[rng.below(25)] = rng.next_u64() as u32,
        }
        let instances = [bytemuck::cast::<[u32; 25], Instance>(words)];
        match TopLevelView::new(&top, &instances, &prototypes) {
            Ok(view) => {
                accepted += 1;
                assert_eq!(occluded(&view, &ray), occluded_reference(&view, &ray));
            }
            Err(e) => {
                refused += 1;
                assert!(
                    matches!(
                        e,
                        TopLevelError::Instance { instance: 0, .. }
                            | TopLevelError::LeafNotInstanceBounds { node: 0, instance: 0 }
                    ),
                    "{e}"
                );
            }
        }
    }
    assert!(
        accepted >= 200 && refused >= 1700,
        "{accepted} accepted, {refused} refused"
    );
    // And degenerate transforms never make an instance.
    let flat = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]];
    assert_eq!(
        Instance::new(flat, 0),
        Err(InstanceError::Singular {
            condition: f64::INFINITY
        })
    );
    let mut nan = flat;
    nan[2][2] = f32::NAN;
    assert_eq!(
        Instance::new(nan, 0),
        Err(InstanceError::NonFinite { row: 2, column: 2 })
    );
}
