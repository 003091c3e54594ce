//! The public visitor traversal (`srdh_core::visit`) against brute force:
//! any hit, every hit and closest hit, under every child order, on seeded
//! soups whose SAH trees carry random kernels; and the top level's walk
//! against the instances' boxes.

use srdh_build::closest::{closest_hit, closest_hit_brute_force, Hit};
use srdh_build::sah::SahConfig;
use srdh_core::visit::{
    any_hit, traverse, traverse_top, CallerOrder, ChildOrder, KernelOrder, LeftFirst, NearFirst, Step,
};
use srdh_core::{
    instance, occluded_brute_force, occluded_counted, occluded_counted_with_order, BvhView, Instance, Kernel,
    Node, PreparedRay, Ray, TopLevelView, TraversalStats, Triangle,
};
use srdh_tests::{build, random_ray, random_soup, Rng};

/// Seeded soups, each as an SAH tree with a random kernel per node, and
/// rays through them.
fn cases(mut each: impl FnMut(&BvhView<'_>, &[Ray])) {
    for seed in 0..6 {
        let mut rng = Rng::new(seed);
        let triangles = random_soup(&mut rng, 40 + 60 * seed as usize, 10.0);
        let mut bvh = build(&triangles, &SahConfig::default());
        bvh.set_kernels(|_, _| rng.pick(&Kernel::ALL));
        let rays: Vec<Ray> = (0..400)
            .map(|_| random_ray(&mut rng, bvh.triangles(), 12.0))
            .collect();
        each(&bvh.view(), &rays);
    }
}

/// Every triangle of `view` that `ray` hits, by testing each one.
fn brute_hits(view: &BvhView<'_>, ray: &Ray) -> Vec<u32> {
    let prepared = PreparedRay::new(ray);
    (0..view.triangles().len() as u32)
        .filter(|&i| prepared.is_traceable() && view.triangles()[i as usize].intersect(&prepared).is_some())
        .collect()
}

/// The triangles `traverse` hands a visitor that never stops, in order.
fn every_hit(view: &BvhView<'_>, ray: &Ray, order: &mut impl ChildOrder) -> Vec<u32> {
    let mut hits = Vec::new();
    let stopped = traverse(
        view,
        &mut PreparedRay::new(ray),
        &mut (),
        order,
        |index, triangle, ray| {
            if triangle.intersect(ray).is_some() {
                hits.push(index);
            }
            Step::Continue
        },
    );
    assert!(!stopped, "a visitor that never stops stopped");
    hits
}

/// The closest hit under `order`, the tie to the lower index, and the hit
/// parameters the segment, as the traversal left it, still admits.
fn closest(view: &BvhView<'_>, ray: &Ray, order: &mut impl ChildOrder) -> (Option<Hit>, Vec<f32>) {
    let mut best: Option<Hit> = None;
    let mut prepared = PreparedRay::new(ray);
    traverse(
        view,
        &mut prepared,
        &mut (),
        order,
        |triangle, tested, ray| match tested.intersect(ray) {
            Some(t) if best.is_none_or(|b| t < b.t || (t == b.t && triangle < b.triangle)) => {
                best = Some(Hit { t, triangle });
                Step::Shrink(t)
            }
            _ => Step::Continue,
        },
    );
    (best, admitted(view, &prepared))
}

/// The hit parameters of every triangle of `view` that `prepared` hits.
fn admitted(view: &BvhView<'_>, prepared: &PreparedRay) -> Vec<f32> {
    view.triangles()
        .iter()
        .filter_map(|t| t.intersect(prepared))
        .collect()
}

#[test]
fn any_hit_is_the_counted_traversal_under_every_order() {
    let mut hits = 0;
    cases(|view, rays| {
        for ray in rays {
            let brute = occluded_brute_force(view.triangles(), ray);
            hits += usize::from(brute);
            let mut stats = TraversalStats::default();
            let hit = traverse(
                view,
                &mut PreparedRay::new(ray),
                &mut stats,
                &mut KernelOrder,
                any_hit,
            );
            assert_eq!((hit, stats), occluded_counted(view, ray), "{ray:?}");
            assert_eq!(hit, brute, "{ray:?}");
            // A caller's order: the answer stays, the counts are those of
            // the same order given as a closure.
            let coin = |index: u32, node: &Node| (index ^ node.index) & 1 == 1;
            for right_first in [|_: u32, _: &Node| false, |_: u32, _: &Node| true, coin] {
                let mut stats = TraversalStats::default();
                let hit = traverse(
                    view,
                    &mut PreparedRay::new(ray),
                    &mut stats,
                    &mut CallerOrder(right_first),
                    any_hit,
                );
                assert_eq!(
                    (hit, stats),
                    occluded_counted_with_order(view, ray, right_first),
                    "{ray:?}"
                );
            }
        }
    });
    assert!(hits > 500, "only {hits} rays hit");
}

#[test]
fn every_hit_is_brute_force_whatever_the_order() {
    let mut total = 0;
    cases(|view, rays| {
        for ray in rays {
            let brute = brute_hits(view, ray);
            total += brute.len();
            // Left first walks the tree in its own order: ascending.
            assert_eq!(every_hit(view, ray, &mut LeftFirst), brute, "{ray:?}");
            for mut hits in [
                every_hit(view, ray, &mut KernelOrder),
                every_hit(view, ray, &mut NearFirst),
            ] {
                hits.sort_unstable();
                assert_eq!(hits, brute, "{ray:?}");
            }
        }
    });
    assert!(total > 1000, "only {total} hits");
}

#[test]
fn closest_hit_is_brute_force_whatever_the_order() {
    let (mut hits, mut shrunk) = (0, 0);
    cases(|view, rays| {
        for ray in rays {
            let brute = closest_hit_brute_force(view.triangles(), ray);
            hits += usize::from(brute.is_some());
            assert_eq!(closest_hit(view, ray), brute, "{ray:?}");
            let before = admitted(view, &PreparedRay::new(ray));
            for (hit, after) in [
                closest(view, ray, &mut NearFirst),
                closest(view, ray, &mut KernelOrder),
                closest(view, ray, &mut LeftFirst),
            ] {
                assert_eq!(hit, brute, "{ray:?}");
                // The segment now ends at the closest hit: nothing beyond it
                // is admitted (the hit itself may round out of it).
                let t = brute.map_or(f32::INFINITY, |b| b.t);
                assert!(
                    after.iter().all(|&a| a == t),
                    "{after:?} after {brute:?}, {ray:?}"
                );
                shrunk += usize::from(after.len() < before.len());
            }
        }
    });
    assert!(
        hits > 500 && shrunk > 500,
        "{hits} rays hit, {shrunk} segments shrank"
    );
}

#[test]
fn a_shrink_never_widens_the_segment() {
    cases(|view, rays| {
        for ray in rays.iter().take(100) {
            for t in [f32::INFINITY, f32::NAN, ray.tmax * 2.0] {
                let mut hits = Vec::new();
                let mut prepared = PreparedRay::new(ray);
                traverse(
                    view,
                    &mut prepared,
                    &mut (),
                    &mut LeftFirst,
                    |index, triangle, ray| {
                        if triangle.intersect(ray).is_some() {
                            hits.push(index);
                        }
                        Step::Shrink(t)
                    },
                );
                assert_eq!(hits, brute_hits(view, ray), "Shrink({t}) on {ray:?}");
            }
        }
    });
}

#[test]
fn degenerate_rays_and_empty_trees_visit_nothing() {
    let triangles = [Triangle::new([0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0])];
    let nodes = [Node::leaf([0.0, 0.0, 1.0], [1.0, 1.0, 1.0], 0, 1)];
    let view = BvhView::new(&nodes, &triangles).unwrap();
    let empty = BvhView::new(&[], &[]).unwrap();
    let good = Ray::new([0.2, 0.2, 0.0], [0.0, 0.0, 1.0], 0.0, 2.0);
    let degenerate = [
        Ray::new([0.2, 0.2, 0.0], [0.0; 3], 0.0, 2.0),
        Ray::new([f32::NAN, 0.2, 0.0], [0.0, 0.0, 1.0], 0.0, 2.0),
        Ray::new([0.2, 0.2, 0.0], [0.0, 0.0, 1.0], 3.0, 2.0),
    ];
    let visit = |view: &BvhView<'_>, ray: &Ray| {
        let mut stats = TraversalStats::default();
        let mut seen = 0;
        let stopped = traverse(
            view,
            &mut PreparedRay::new(ray),
            &mut stats,
            &mut KernelOrder,
            |_, _, _| {
                seen += 1;
                Step::Stop
            },
        );
        (stopped, stats, seen)
    };
    let one = TraversalStats {
        nodes: 1,
        triangles: 1,
    };
    assert_eq!(visit(&view, &good), (true, one, 1));
    assert_eq!(visit(&empty, &good), (false, TraversalStats::default(), 0));
    for ray in &degenerate {
        assert_eq!(
            visit(&view, ray),
            (false, TraversalStats::default(), 0),
            "{ray:?}"
        );
    }
}

#[test]
fn the_top_level_walk_meets_the_instances_the_ray_meets() {
    // A row of unit soups placed along x, each shifted and scaled.
    let mut rng = Rng::new(11);
    let soup = random_soup(&mut rng, 30, 1.0);
    let prototype = build(&soup, &SahConfig::default());
    let prototypes = [prototype.view()];
    let instances: Vec<Instance> = (0..12)
        .map(|k| {
            let s = 0.5 + 0.1 * k as f32;
            let at = [3.0 * k as f32, rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)];
            let m = [[s, 0.0, 0.0, at[0]], [0.0, s, 0.0, at[1]], [0.0, 0.0, s, at[2]]];
            Instance::new(m, 0).unwrap()
        })
        .collect();
    let bounds: Vec<_> = instances
        .iter()
        .map(|i| i.world_bounds(&prototypes).unwrap())
        .collect();
    // A balanced top tree over the instances in order, in pair preorder.
    let mut nodes = vec![Node::leaf([0.0; 3], [0.0; 3], 0, 1)];
    fn build_top(
        nodes: &mut Vec<Node>,
        at: usize,
        bounds: &[([f32; 3], [f32; 3])],
        first: usize,
        kernel: Kernel,
    ) -> ([f32; 3], [f32; 3]) {
        let (mut min, mut max) = bounds[0];
        for (lo, hi) in bounds {
            min = [0, 1, 2].map(|k| min[k].min(lo[k]));
            max = [0, 1, 2].map(|k| max[k].max(hi[k]));
        }
        if bounds.len() == 1 {
            nodes[at] = Node::leaf(min, max, first as u32, 1);
            return (min, max);
        }
        let left = nodes.len();
        nodes.push(nodes[at]);
        nodes.push(nodes[at]);
        let mid = bounds.len() / 2;
        build_top(nodes, left, &bounds[..mid], first, kernel);
        build_top(nodes, left + 1, &bounds[mid..], first + mid, kernel);
        nodes[at] = Node::inner(min, max, left as u32, srdh_core::Axis::X, kernel);
        (min, max)
    }
    build_top(&mut nodes, 0, &bounds, 0, Kernel::RightFirst);
    let top = TopLevelView::new(&nodes, &instances, &prototypes).unwrap();
    let mut met_some = 0;
    for _ in 0..300 {
        let origin = [rng.range(-2.0, 36.0), rng.range(-3.0, 3.0), rng.range(-3.0, 3.0)];
        // Mostly towards an instance's centre, the segment long enough or not.
        let dir = if rng.chance(0.7) {
            let (min, max) = bounds[rng.below(bounds.len())];
            [0, 1, 2].map(|k| (min[k] + max[k]) / 2.0 + rng.range(-0.5, 0.5) - origin[k])
        } else {
            rng.point(-1.0, 1.0).map(|d| d * 20.0)
        };
        let ray = Ray::new(origin, dir, 0.0, rng.pick(&[0.2, 1.0, f32::INFINITY]));
        let prepared = PreparedRay::new(&ray);
        let expected: Vec<u32> = (0..instances.len() as u32)
            .filter(|&i| {
                let (min, max) = bounds[i as usize];
                prepared.is_traceable() && prepared.hits_box(&min, &max)
            })
            .collect();
        met_some += usize::from(!expected.is_empty());
        let mut met = Vec::new();
        let mut stats = TraversalStats::default();
        let stopped = traverse_top(
            &top,
            &mut prepared.clone(),
            &mut stats,
            &mut LeftFirst,
            |position, instance, view| {
                assert_eq!(instance, &instances[position as usize]);
                assert_eq!(view.triangles().len(), soup.len());
                met.push(position);
                Step::Continue
            },
        );
        assert!(!stopped);
        assert_eq!(met, expected, "{ray:?}");
        assert!(
            stats.nodes <= nodes.len() as u64 && stats.triangles == 0,
            "{stats:?}"
        );
        // Stopping at the first instance that occludes is `instance::occluded`.
        let hit = traverse_top(
            &top,
            &mut prepared.clone(),
            &mut (),
            &mut KernelOrder,
            |_, instance, view| Step::stop_if(srdh_core::occluded(view, &instance.object_ray(&ray))),
        );
        assert_eq!(hit, instance::occluded(&top, &ray), "{ray:?}");
        assert_eq!(hit, instance::occluded_reference(&top, &ray), "{ray:?}");
    }
    assert!(met_some > 150, "only {met_some} rays met an instance");
}
