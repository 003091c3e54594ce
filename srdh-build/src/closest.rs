//! Closest-hit traversal, for the primary rays that shadow rays start from.
//!
//! The core only answers "is anything in the way?"; making shadow rays needs
//! the nearest surface along a camera ray. This is the core's traversal
//! ([`srdh_core::visit::traverse`]) front to back, each hit shrinking the
//! segment; speed matters little (one primary ray per pixel), determinism
//! does.

use srdh_core::visit::{traverse, NearFirst, Step};
use srdh_core::{BvhView, PreparedRay, Ray};

/// The nearest intersection of a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter of the hit: the point is `origin + t·dir`.
    pub t: f32,
    /// Index of the triangle into [`BvhView::triangles`].
    pub triangle: u32,
}

/// The hit with the smallest `t` in `[ray.tmin, ray.tmax]`, or `None`.
///
/// Ties (a ray through an edge shared by two triangles, or coplanar overlaps)
/// go to the lower triangle index, so the answer depends only on the triangle
/// order, not on the traversal order. A degenerate ray (see
/// [`Ray::is_traceable`]) hits nothing.
#[must_use]
pub fn closest_hit(bvh: &BvhView<'_>, ray: &Ray) -> Option<Hit> {
    let mut best: Option<Hit> = None;
    traverse(
        bvh,
        &mut PreparedRay::new(ray),
        &mut (),
        &mut NearFirst,
        |triangle, tested, ray| {
            let Some(t) = tested.intersect(ray) else {
                return Step::Continue;
            };
            if !best.is_none_or(|b| t < b.t || (t == b.t && triangle < b.triangle)) {
                return Step::Continue;
            }
            best = Some(Hit { t, triangle });
            // `tmax = t`, not below it, so that a triangle at the same distance
            // is still seen and the tie rule applies.
            Step::Shrink(t)
        },
    );
    best
}

/// [`closest_hit`] by testing every triangle: the reference it is tested
/// against, with the same tie rule.
#[must_use]
pub fn closest_hit_brute_force(triangles: &[srdh_core::Triangle], ray: &Ray) -> Option<Hit> {
    let prepared = PreparedRay::new(ray);
    let mut best: Option<Hit> = None;
    for (i, triangle) in triangles.iter().enumerate() {
        if let Some(t) = triangle.intersect(&prepared) {
            if best.is_none_or(|b| t < b.t) {
                best = Some(Hit {
                    t,
                    triangle: i as u32,
                });
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tree::Aabb;
    use srdh_core::{Axis, Kernel, Node, Triangle};

    /// A small deterministic generator for test geometry.
    struct Lcg(u64);

    impl Lcg {
        fn next(&mut self) -> f32 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 40) as f32 / (1u64 << 24) as f32
        }
    }

    /// A median-split tree over `tris` (reordering them) in pair preorder,
    /// enough to exercise the traversal without depending on a real builder.
    fn median_tree(tris: &mut [Triangle]) -> Vec<Node> {
        fn bounds(tris: &[Triangle]) -> ([f32; 3], [f32; 3]) {
            let b = tris.iter().map(Aabb::of_triangle).fold(Aabb::EMPTY, Aabb::union);
            (b.min.to_array(), b.max.to_array())
        }
        // Build node `at` over `tris[first..first + len]`; children pairs are
        // appended in preorder.
        fn build(nodes: &mut Vec<Node>, at: usize, tris: &mut [Triangle], first: usize) {
            let (min, max) = bounds(tris);
            if tris.len() <= 2 {
                nodes[at] = Node::leaf(min, max, first as u32, tris.len() as u32);
                return;
            }
            let axis = (0..3)
                .max_by(|&a, &b| (max[a] - min[a]).total_cmp(&(max[b] - min[b])))
                .unwrap();
            tris.sort_by(|p, q| (p.min()[axis] + p.max()[axis]).total_cmp(&(q.min()[axis] + q.max()[axis])));
            let left = nodes.len();
            nodes.push(Node::leaf(min, max, 0, 1));
            nodes.push(Node::leaf(min, max, 0, 1));
            nodes[at] = Node::inner(
                min,
                max,
                left as u32,
                Axis::from_index(axis).unwrap(),
                Kernel::LeftFirst,
            );
            let mid = tris.len() / 2;
            let (lo, hi) = tris.split_at_mut(mid);
            build(nodes, left, lo, first);
            build(nodes, left + 1, hi, first + mid);
        }
        let mut nodes = vec![Node::leaf([0.0; 3], [0.0; 3], 0, 1)];
        build(&mut nodes, 0, tris, 0);
        nodes
    }

    fn random_triangles(rng: &mut Lcg, n: usize) -> Vec<Triangle> {
        (0..n)
            .map(|_| {
                let c = [rng.next() * 10.0, rng.next() * 10.0, rng.next() * 10.0];
                let v = |rng: &mut Lcg| {
                    [
                        c[0] + rng.next() - 0.5,
                        c[1] + rng.next() - 0.5,
                        c[2] + rng.next() - 0.5,
                    ]
                };
                Triangle::new(v(rng), v(rng), v(rng))
            })
            .collect()
    }

    #[test]
    fn agrees_with_brute_force_on_random_soup() {
        let mut rng = Lcg(7);
        let mut tris = random_triangles(&mut rng, 300);
        let nodes = median_tree(&mut tris);
        let bvh = BvhView::new(&nodes, &tris).unwrap();
        let mut hits = 0;
        for _ in 0..3000 {
            let o = [
                rng.next() * 14.0 - 2.0,
                rng.next() * 14.0 - 2.0,
                rng.next() * 14.0 - 2.0,
            ];
            // Aim near a random triangle's centroid so that most rays hit.
            let t = &tris[(rng.next() * tris.len() as f32) as usize % tris.len()];
            let d =
                [0, 1, 2].map(|a| (t.v[0][a] + t.v[1][a] + t.v[2][a]) / 3.0 + rng.next() * 0.1 - 0.05 - o[a]);
            let ray = Ray::new(o, d, 0.0, f32::INFINITY);
            let fast = closest_hit(&bvh, &ray);
            assert_eq!(fast, closest_hit_brute_force(&tris, &ray), "{ray:?}");
            hits += usize::from(fast.is_some());
        }
        // The test means something only if many rays hit.
        assert!(hits > 2000, "{hits}");
    }

    #[test]
    fn respects_the_segment_and_breaks_ties_by_index() {
        // Two copies of the same triangle at z = 1 and one at z = 2.
        let near = Triangle::new([0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]);
        let far = Triangle::new([0.0, 0.0, 2.0], [1.0, 0.0, 2.0], [0.0, 1.0, 2.0]);
        let tris = [far, near, near];
        let nodes = [Node::leaf([0.0; 3], [1.0, 1.0, 2.0], 0, 3)];
        let bvh = BvhView::new(&nodes, &tris).unwrap();
        let ray = |tmin, tmax| Ray::new([0.25, 0.25, 0.0], [0.0, 0.0, 1.0], tmin, tmax);
        assert_eq!(
            closest_hit(&bvh, &ray(0.0, 10.0)),
            Some(Hit { t: 1.0, triangle: 1 })
        );
        assert_eq!(
            closest_hit(&bvh, &ray(1.5, 10.0)),
            Some(Hit { t: 2.0, triangle: 0 })
        );
        assert_eq!(closest_hit(&bvh, &ray(0.0, 0.5)), None);
        // Going the other way, the far one is nearest.
        let back = Ray::new([0.25, 0.25, 3.0], [0.0, 0.0, -1.0], 0.0, 10.0);
        assert_eq!(closest_hit(&bvh, &back), Some(Hit { t: 1.0, triangle: 0 }));
        let degenerate = Ray::new([0.25, 0.25, 0.0], [0.0; 3], 0.0, 10.0);
        assert_eq!(closest_hit(&bvh, &degenerate), None);
    }

    #[test]
    fn tie_rule_holds_through_the_tree() {
        // Many coincident triangles spread over leaves: the lowest index wins
        // whichever leaf is visited first.
        let t = Triangle::new([0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]);
        let mut tris = vec![t; 16];
        let nodes = median_tree(&mut tris);
        let bvh = BvhView::new(&nodes, &tris).unwrap();
        for dz in [1.0, -1.0] {
            let ray = Ray::new([0.25, 0.25, 1.0 - dz], [0.0, 0.0, dz], 0.0, 10.0);
            assert_eq!(closest_hit(&bvh, &ray), Some(Hit { t: 1.0, triangle: 0 }));
        }
    }
}
