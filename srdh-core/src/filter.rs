//! Occlusion filters: any-hit traversal in which a caller's function may
//! reject a hit (an alpha-tested texel of foliage or a fence), so that the
//! ray goes on as if the triangle were not there.
//!
//! ```
//! use srdh_core::{occluded, occluded_filtered, BvhView, Node, Ray, Triangle};
//! let triangles = [Triangle::new([0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0])];
//! let nodes = [Node::leaf([0.0, 0.0, 1.0], [1.0, 1.0, 1.0], 0, 1)];
//! let bvh = BvhView::new(&nodes, &triangles).unwrap();
//! let ray = Ray::new([0.2, 0.2, 0.0], [0.0, 0.0, 2.0], 0.0, 1.0);
//! assert!(occluded(&bvh, &ray));
//! // A leaf whose texture is cut out where u < 0.5: this hit is at u = 0.2.
//! assert!(!occluded_filtered(&bvh, &ray, |hit| hit.u >= 0.5));
//! assert!(occluded_filtered(&bvh, &ray, |hit| hit.primitive == 0));
//! ```

use crate::geometry::{PreparedRay, TriangleHit};
use crate::traverse::{BatchLengthMismatch, TraversalStats};
use crate::view::BvhView;
use crate::visit::{traverse, KernelOrder, Step};
use crate::wide::{self, WideStats};
use crate::{Ray, Triangle};

/// A candidate hit, as an occlusion filter sees it.
///
/// The hit point is `origin + t·dir`, and also
/// `(1 − u − v)·v[0] + u·v[1] + v·v[2]` over the hit triangle's vertices as
/// stored (which a bake keeps in its input's winding order): `u` is the
/// weight of vertex 1 and `v` that of vertex 2, as in Embree and OptiX, so
/// a texture coordinate is `(1 − u − v)·uv0 + u·uv1 + v·uv2`. See
/// [`TriangleHit`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// The hit triangle's primitive id ([`BvhView::primitive_id`]): in a
    /// baked blob, its position in the bake's input.
    pub primitive: u32,
    /// The hit parameter, `tmin <= t <= tmax`.
    pub t: f32,
    /// The barycentric weight of the triangle's vertex 1.
    pub u: f32,
    /// The barycentric weight of the triangle's vertex 2.
    pub v: f32,
}

impl Hit {
    /// The hit `hit` on the triangle whose primitive id is `primitive`.
    #[inline]
    #[must_use]
    pub const fn new(primitive: u32, hit: TriangleHit) -> Hit {
        Hit {
            primitive,
            t: hit.t,
            u: hit.u,
            v: hit.v,
        }
    }
}

/// `filter` as the traversals ask: by triangle index, answered with the
/// triangle's primitive id from `view`.
#[inline(always)]
fn by_index<'v>(
    view: &'v BvhView<'_>,
    mut filter: impl FnMut(Hit) -> bool + 'v,
) -> impl FnMut(u32, TriangleHit) -> bool + 'v {
    move |index, hit| filter(Hit::new(view.primitive_id(index), hit))
}

/// The binary tree's filtered traversal: [`traverse`] stopping at the first
/// hit `accept(triangle index, hit)` accepts.
#[inline(always)]
fn binary_filtered<C: crate::visit::Counter>(
    bvh: &BvhView<'_>,
    ray: &mut PreparedRay,
    counter: &mut C,
    mut accept: impl FnMut(u32, TriangleHit) -> bool,
) -> bool {
    traverse(bvh, ray, counter, &mut KernelOrder, |index, triangle, ray| {
        Step::stop_if(triangle.intersect_hit(ray).is_some_and(|hit| accept(index, hit)))
    })
}

/// Whether anything in `bvh` that `filter` accepts blocks `ray`: the
/// traversal of [`occluded`](crate::occluded) (the wide tree when the view
/// has one, else the binary tree), in which `filter` is asked about each
/// triangle hit in `[tmin, tmax]` as the traversal finds it. A rejected hit
/// does not end the ray; the first accepted one does, and answers `true`.
///
/// Hits come in traversal order, not by distance, each triangle at most
/// once per ray; after an accepted hit no more are offered. For a filter
/// that is a function of its [`Hit`] (an alpha mask), the answer is that of
/// testing every triangle with the same filter
/// ([`occluded_brute_force_filtered`]), whatever the tree; a filter with
/// state sees the hits the traversal reaches, which depend on the tree.
///
/// No allocation, and no panic unless `filter` panics.
#[inline]
pub fn occluded_filtered(bvh: &BvhView<'_>, ray: &Ray, filter: impl FnMut(Hit) -> bool) -> bool {
    let mut prepared = PreparedRay::new(ray);
    let mut accept = by_index(bvh, filter);
    if bvh.wide_nodes().is_empty() {
        binary_filtered(bvh, &mut prepared, &mut (), &mut accept)
    } else {
        wide::traverse_filtered(bvh.wide_nodes(), bvh.triangles(), &prepared, &mut (), &mut accept)
    }
}

/// Trace every ray of `rays` with one filter, writing
/// `answers[i] = occluded_filtered(bvh, &rays[i], &mut filter)`.
///
/// # Errors
/// [`BatchLengthMismatch`] when the slices differ in length (nothing is
/// written and the filter is not called).
pub fn occluded_filtered_batch(
    bvh: &BvhView<'_>,
    rays: &[Ray],
    answers: &mut [bool],
    mut filter: impl FnMut(Hit) -> bool,
) -> Result<(), BatchLengthMismatch> {
    BatchLengthMismatch::check(rays, answers)?;
    for (ray, answer) in rays.iter().zip(answers) {
        *answer = occluded_filtered(bvh, ray, &mut filter);
    }
    Ok(())
}

/// [`occluded_filtered`] over the binary tree, counted: the nodes visited
/// and triangles tested (rejected hits included), the SRDH paper's cost
/// measure, as [`occluded_counted`](crate::occluded_counted) counts them.
#[must_use]
pub fn occluded_counted_filtered(
    bvh: &BvhView<'_>,
    ray: &Ray,
    filter: impl FnMut(Hit) -> bool,
) -> (bool, TraversalStats) {
    let mut stats = TraversalStats::default();
    let hit = binary_filtered(bvh, &mut PreparedRay::new(ray), &mut stats, by_index(bvh, filter));
    (hit, stats)
}

/// [`occluded_filtered`], counted as
/// [`occluded_counted_wide`](crate::occluded_counted_wide) counts: wide
/// nodes visited, child boxes tested and triangles tested (a view without
/// a wide tree walks the binary one, each node one visit and one box).
#[must_use]
pub fn occluded_counted_wide_filtered(
    bvh: &BvhView<'_>,
    ray: &Ray,
    filter: impl FnMut(Hit) -> bool,
) -> (bool, WideStats) {
    if bvh.wide_nodes().is_empty() {
        let (hit, stats) = occluded_counted_filtered(bvh, ray, filter);
        return (hit, stats.into());
    }
    let mut stats = WideStats::default();
    let mut accept = by_index(bvh, filter);
    let prepared = PreparedRay::new(ray);
    let hit = wide::traverse_filtered(
        bvh.wide_nodes(),
        bvh.triangles(),
        &prepared,
        &mut stats,
        &mut accept,
    );
    (hit, stats)
}

/// Any hit that `filter` accepts, by testing every triangle of `triangles`
/// in order: no tree at all. A hit's primitive id is its triangle's index
/// in `triangles` (as `u32`), which for a bake's input is the id its blob
/// stores.
#[must_use]
pub fn occluded_brute_force_filtered(
    triangles: &[Triangle],
    ray: &Ray,
    mut filter: impl FnMut(Hit) -> bool,
) -> bool {
    let prepared = PreparedRay::new(ray);
    prepared.is_traceable()
        && triangles.iter().enumerate().any(|(index, triangle)| {
            triangle
                .intersect_hit(&prepared)
                .is_some_and(|hit| filter(Hit::new(index as u32, hit)))
        })
}
