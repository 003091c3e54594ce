//! Kernel invariance: the kernel bits of inner nodes decide the order in
//! which children are visited, so they change the cost of a query and never
//! its answer. And each kernel's order, checked on a hand-built tree.

use srdh_build::sah::SahConfig;
use srdh_core::{
    occluded, occluded_counted, occluded_reference, Axis, BvhView, Kernel, Node, Ray, TraversalStats,
    Triangle,
};
use srdh_tests::{assert_agree, build, random_ray, random_soup, Rng};

#[test]
fn random_kernel_bits_never_change_an_answer() {
    let mut cost_changed = 0;
    let mut rays_checked = 0;
    for seed in 0..24 {
        let mut rng = Rng::new(seed);
        let n = rng.int(2, 400) as usize;
        let triangles = random_soup(&mut rng, n, 10.0);
        let config = SahConfig {
            max_leaf_size: rng.int(1, 6) as u32,
            ..SahConfig::default()
        };
        let mut bvh = build(&triangles, &config);
        let rays: Vec<Ray> = (0..200).map(|_| random_ray(&mut rng, &triangles, 15.0)).collect();
        let baseline: Vec<(bool, TraversalStats)> =
            rays.iter().map(|r| occluded_counted(&bvh.view(), r)).collect();
        // Each kernel everywhere, then random kernels per node.
        let assignments: Vec<Vec<Kernel>> = Kernel::ALL
            .iter()
            .map(|&k| vec![k; bvh.nodes().len()])
            .chain((0..6).map(|_| (0..bvh.nodes().len()).map(|_| rng.pick(&Kernel::ALL)).collect()))
            .collect();
        for kernels in &assignments {
            bvh.set_kernels(|i, _| kernels[i]);
            for (i, node) in bvh.nodes().iter().enumerate() {
                if node.is_leaf() {
                    // Leaves keep zero kernel and axis bits.
                    assert_eq!(node.meta & 0b1111, 0, "{node:?}");
                } else {
                    assert_eq!(node.kernel(), kernels[i]);
                }
            }
            // Still a valid tree (the kernel bits are free).
            let checked = BvhView::new(bvh.nodes(), bvh.triangles()).unwrap();
            assert_eq!(checked.depth(), bvh.depth());
            let view = bvh.view();
            for (ray, &(answer, stats)) in rays.iter().zip(&baseline) {
                assert_eq!(assert_agree(&view, &triangles, ray), answer, "{ray:?}");
                let (_, new_stats) = occluded_counted(&view, ray);
                cost_changed += usize::from(new_stats != stats);
                // A miss visits the same nodes in any order.
                if !answer {
                    assert_eq!(new_stats, stats, "{ray:?}");
                }
                rays_checked += 1;
            }
        }
    }
    // The kernels did change the traversal, so the invariance means something.
    assert!(
        cost_changed * 20 > rays_checked,
        "costs changed for {cost_changed} of {rays_checked} rays"
    );
}

/// The root splits `[0, 2] × [0, 1]²` on x into a left leaf over x ∈ [0, 1]
/// and a right leaf over x ∈ [1, 2].
///
/// - Left: triangle 0, a small corner of the plane x = 0.25 (the rays below
///   miss it), then triangle 1, the half y + z ≤ 1 of the plane x = 0.5.
/// - Right: triangle 2, the half y + z ≤ 1 of the plane x = 1.5, then
///   triangle 3, in the plane z = 0.5 with an edge on x = 1.
fn two_leaf_tree(kernel: Kernel) -> ([Node; 3], [Triangle; 4]) {
    let triangles = [
        Triangle::new([0.25, 0.8, 0.8], [0.25, 1.0, 0.8], [0.25, 0.8, 1.0]),
        Triangle::new([0.5, 0.0, 0.0], [0.5, 1.0, 0.0], [0.5, 0.0, 1.0]),
        Triangle::new([1.5, 0.0, 0.0], [1.5, 1.0, 0.0], [1.5, 0.0, 1.0]),
        Triangle::new([1.0, 0.0, 0.5], [2.0, 0.0, 0.5], [1.0, 1.0, 0.5]),
    ];
    let nodes = [
        Node::inner([0.0; 3], [2.0, 1.0, 1.0], 1, Axis::X, kernel),
        Node::leaf([0.0; 3], [1.0; 3], 0, 2),
        Node::leaf([1.0, 0.0, 0.0], [2.0, 1.0, 1.0], 2, 2),
    ];
    (nodes, triangles)
}

fn stats(nodes: u64, triangles: u64) -> TraversalStats {
    TraversalStats { nodes, triangles }
}

#[test]
fn each_kernel_visits_children_in_its_order() {
    let inf = f32::INFINITY;
    // Through both leaves along +x and -x: left first finds triangle 1 after
    // testing triangle 0; right first finds triangle 2 at once.
    let plus_x = Ray::new([-1.0, 0.25, 0.25], [1.0, 0.0, 0.0], 0.0, inf);
    let minus_x = Ray::new([3.0, 0.25, 0.25], [-1.0, 0.0, 0.0], 0.0, inf);
    let left_hit = stats(2, 2);
    let right_hit = stats(2, 1);
    // Up the shared face x = 1, with a +0.0 or -0.0 x direction: in both
    // boxes, hitting only triangle 3 (on its edge). Left first tests all of
    // the left leaf first.
    let up = Ray::new([1.0, 0.25, -1.0], [0.0, 0.0, 1.0], 0.0, inf);
    let up_neg = Ray::new([1.0, 0.25, -1.0], [-0.0, 0.0, 1.0], 0.0, inf);
    let up_left_first = stats(3, 4);
    let up_right_first = stats(2, 2);
    let cases = [
        (
            Kernel::LeftFirst,
            [left_hit, left_hit, up_left_first, up_left_first],
        ),
        (
            Kernel::RightFirst,
            [right_hit, right_hit, up_right_first, up_right_first],
        ),
        // Front to back: the child nearer the origin, by the sign bit of the
        // direction on the split axis (x): -0.0 counts as negative.
        (
            Kernel::FrontToBack,
            [left_hit, right_hit, up_left_first, up_right_first],
        ),
        (
            Kernel::BackToFront,
            [right_hit, left_hit, up_right_first, up_left_first],
        ),
    ];
    for (kernel, expected) in cases {
        let (nodes, triangles) = two_leaf_tree(kernel);
        let view = BvhView::new(&nodes, &triangles).unwrap();
        for (ray, want) in [plus_x, minus_x, up, up_neg].iter().zip(expected) {
            assert_eq!(occluded_counted(&view, ray), (true, want), "{kernel} {ray:?}");
            assert_eq!(occluded_reference(&view, ray), (true, want), "{kernel} {ray:?}");
            assert!(occluded(&view, ray));
        }
        // Through both boxes, hitting nothing: every kernel tests everything.
        let through = Ray::new([-1.0, 0.75, 0.75], [1.0, 0.0, 0.0], 0.0, inf);
        assert_eq!(
            occluded_counted(&view, &through),
            (false, stats(3, 4)),
            "{kernel}"
        );
        // Only the left box is hit: the right child is still visited (its box
        // tested), its triangles are not.
        let left_only = Ray::new([0.75, 0.25, 2.0], [0.0, 0.0, -1.0], 0.0, inf);
        assert_eq!(
            occluded_counted(&view, &left_only),
            (false, stats(3, 2)),
            "{kernel}"
        );
        // The root box is missed: one node visited, nothing tested.
        let away = Ray::new([-1.0, 5.0, 0.5], [1.0, 0.0, 0.0], 0.0, inf);
        assert_eq!(occluded_counted(&view, &away), (false, stats(1, 0)), "{kernel}");
        // A segment stopping before the root box.
        let short = Ray { tmax: 0.5, ..plus_x };
        assert_eq!(occluded_counted(&view, &short), (false, stats(1, 0)), "{kernel}");
    }
}

/// Kernel order matters at every level: in a deep chain whose inner child
/// is the left one, left first and right first reach the only hit
/// (the deepest leaf's triangle) at very different costs.
#[test]
fn kernel_order_applies_at_every_level() {
    let depth = 20;
    // Triangles in leaf (preorder) order: the deepest left leaf first.
    let hit = Triangle::new([0.0, 0.0, 0.5], [1.0, 0.0, 0.5], [0.0, 1.0, 0.5]);
    let miss = Triangle::new([0.9, 0.9, 0.1], [1.0, 0.9, 0.1], [0.9, 1.0, 0.1]);
    for (kernel, first_is_inner) in [(Kernel::LeftFirst, true), (Kernel::RightFirst, false)] {
        let shape = srdh_tests::chain(depth - 1, true, kernel);
        let nodes = srdh_tests::layout(&shape, [0.0; 3], [1.0; 3]);
        let mut triangles = vec![miss; depth];
        triangles[0] = hit;
        let view = BvhView::new(&nodes, &triangles).unwrap();
        assert_eq!(view.depth() as usize, depth);
        let ray = Ray::new([0.2, 0.2, -1.0], [0.0, 0.0, 1.0], 0.0, f32::INFINITY);
        let (answer, s) = occluded_counted(&view, &ray);
        assert!(answer);
        assert_eq!(occluded_reference(&view, &ray), (answer, s));
        let depth = depth as u64;
        if first_is_inner {
            // Straight down the chain to the hit: one node per level.
            assert_eq!(s, stats(depth, 1), "{kernel}");
        } else {
            // Every leaf on the way is visited and tested first.
            assert_eq!(s, stats(2 * depth - 1, depth), "{kernel}");
        }
    }
}
