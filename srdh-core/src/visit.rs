//! The one traversal of a binary tree, generic over what happens at each
//! triangle (stop, go on, or shrink the ray's `tmax`), over the child order
//! and over a counter.
//!
//! [`occluded`](crate::occluded) on a view without a wide tree,
//! [`occluded_binary`](crate::occluded_binary), the counted and filtered
//! traversals, the refit's all-hits pass and the top level's walk
//! ([`traverse_top`]) are this loop with one visitor each; a closest-hit or
//! an every-hit query is a few lines more:
//!
//! ```
//! use srdh_core::visit::{traverse, NearFirst, Step};
//! use srdh_core::{BvhView, Node, PreparedRay, Ray, Triangle};
//! let triangles = [
//!     Triangle::new([0.0, 0.0, 2.0], [1.0, 0.0, 2.0], [0.0, 1.0, 2.0]),
//!     Triangle::new([0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]),
//! ];
//! let nodes = [Node::leaf([0.0, 0.0, 1.0], [1.0, 1.0, 2.0], 0, 2)];
//! let bvh = BvhView::new(&nodes, &triangles).unwrap();
//! let mut ray = PreparedRay::new(&Ray::new([0.2, 0.2, 0.0], [0.0, 0.0, 1.0], 0.0, 10.0));
//! // Closest hit: each hit ends the segment there, so farther ones are culled.
//! let mut nearest = None;
//! traverse(&bvh, &mut ray, &mut (), &mut NearFirst, |index, triangle, ray| {
//!     match triangle.intersect(ray) {
//!         Some(t) => {
//!             nearest = Some((index, t));
//!             Step::Shrink(t)
//!         }
//!         None => Step::Continue,
//!     }
//! });
//! assert_eq!(nearest, Some((1, 1.0)));
//! ```
//!
//! The wide traversal, which every blob is traced with, keeps its own loop
//! (`wide/traversal.rs`): its nodes, stack and counts are another shape, and
//! a visitor there cost the unfiltered loop (docs/decisions.md, *One binary
//! traversal*).

use crate::geometry::PreparedRay;
use crate::instance::{Instance, TopLevelView};
use crate::view::{BvhView, MAX_DEPTH};
use crate::{Node, TraversalStats, Triangle};

/// What the traversal does after a visitor has seen a triangle (or, at the
/// top level, an instance).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Step {
    /// Go on: a miss, or a hit passed over (every hit, a hit a filter
    /// rejects).
    Continue,
    /// End the traversal, which then returns `true` (any hit).
    Stop,
    /// Go on with the ray's segment ending at `t`: its `tmax` becomes the
    /// smaller of `tmax` and `t` (never larger; a NaN leaves it), so boxes
    /// and triangles beyond `t` are culled from here on (closest hit). The
    /// segment stays closed: a later hit at exactly `t` is still in range,
    /// for a visitor's tie rule.
    Shrink(f32),
}

impl Step {
    /// [`Step::Stop`] when `stop`, else [`Step::Continue`]: an any-hit
    /// visitor's answer.
    #[inline(always)]
    #[must_use]
    pub const fn stop_if(stop: bool) -> Step {
        if stop {
            Step::Stop
        } else {
            Step::Continue
        }
    }
}

/// A sink for traversal events; the `()` sink compiles away, and
/// [`TraversalStats`] counts them (the SRDH paper's cost measure).
pub trait Counter {
    /// A node was visited: its box tested against the ray.
    fn node(&mut self);
    /// A triangle of a leaf the ray reached was handed to the visitor.
    fn triangle(&mut self);
}

impl Counter for () {
    #[inline(always)]
    fn node(&mut self) {}
    #[inline(always)]
    fn triangle(&mut self) {}
}

impl Counter for TraversalStats {
    #[inline(always)]
    fn node(&mut self) {
        self.nodes += 1;
    }
    #[inline(always)]
    fn triangle(&mut self) {
        self.triangles += 1;
    }
}

/// Which child of an inner node the traversal visits first. Any hit, every
/// hit and a closest hit with a tie rule answer the same in every order;
/// the cost differs.
pub trait ChildOrder {
    /// Whether `ray` visits the right child of the inner node `node`, at
    /// `index` in the tree, before the left one.
    fn right_first(&mut self, index: u32, node: &Node, ray: &PreparedRay) -> bool;
}

/// The order each inner node's stored [`Kernel`](crate::Kernel) gives: what
/// blobs are traced with.
#[derive(Clone, Copy, Debug, Default)]
pub struct KernelOrder;

impl ChildOrder for KernelOrder {
    #[inline(always)]
    fn right_first(&mut self, _: u32, node: &Node, ray: &PreparedRay) -> bool {
        ray.right_first(node.meta) == 1
    }
}

/// The nearer child first on each node's kernel axis: the right child when
/// the ray's direction is negative on that axis. On the split axis, which
/// the SAH builds store there, the left child is the low side, so this is
/// front to back (any other axis only costs pruning); for closest hits.
#[derive(Clone, Copy, Debug, Default)]
pub struct NearFirst;

impl ChildOrder for NearFirst {
    #[inline(always)]
    fn right_first(&mut self, _: u32, node: &Node, ray: &PreparedRay) -> bool {
        (ray.negative_bits() >> node.axis_bits()) & 1 == 1
    }
}

/// The left child first everywhere: a depth-first walk in the tree's own
/// order, so leaves (and, in a view, triangles) come in ascending position.
#[derive(Clone, Copy, Debug, Default)]
pub struct LeftFirst;

impl ChildOrder for LeftFirst {
    #[inline(always)]
    fn right_first(&mut self, _: u32, _: &Node, _: &PreparedRay) -> bool {
        false
    }
}

/// An order the caller chooses per node: `right_first(index, node)`.
#[derive(Clone, Copy, Debug)]
pub struct CallerOrder<F>(pub F);

impl<F: FnMut(u32, &Node) -> bool> ChildOrder for CallerOrder<F> {
    #[inline(always)]
    fn right_first(&mut self, index: u32, node: &Node, _: &PreparedRay) -> bool {
        (self.0)(index, node)
    }
}

/// The any-hit visitor: the first triangle `ray` hits in `[tmin, tmax]`
/// ends the traversal.
#[inline(always)]
pub fn any_hit(_: u32, triangle: &Triangle, ray: &PreparedRay) -> Step {
    Step::stop_if(triangle.intersect(ray).is_some())
}

/// Trace `ray` through `bvh`'s binary tree, handing every triangle of every
/// leaf whose box the segment touches to `visit(index, triangle, ray)`
/// (`index` into [`BvhView::triangles`], `ray` with its current `tmax`),
/// which tests it as it needs to and says what happens next ([`Step`]).
/// Inner nodes are opened in `order`; `counter` hears of each node visited
/// and each triangle handed over.
///
/// Returns `true` when `visit` stopped the traversal, `false` when it ran
/// out of nodes (at once for an empty tree or a degenerate ray, see
/// [`PreparedRay::is_traceable`]). `ray` is left with the `tmax` the
/// [`Step::Shrink`]s gave it. No allocation; no panic unless `visit` or
/// `order` panics.
#[inline(always)]
pub fn traverse<C: Counter>(
    bvh: &BvhView<'_>,
    ray: &mut PreparedRay,
    counter: &mut C,
    order: &mut impl ChildOrder,
    mut visit: impl FnMut(u32, &Triangle, &PreparedRay) -> Step,
) -> bool {
    let triangles = bvh.triangles();
    let leaf = |leaf: &Node, ray: &mut PreparedRay, counter: &mut C| {
        let first = leaf.index as usize;
        // SAFETY: `BvhView` proved `first + count <= triangles.len()`.
        let leaf = unsafe { triangles.get_unchecked(first..first + leaf.triangle_count() as usize) };
        for (triangle, at) in leaf.iter().zip(first as u32..) {
            counter.triangle();
            match visit(at, triangle, ray) {
                Step::Continue => {}
                Step::Stop => return true,
                Step::Shrink(t) => ray.shrink_tmax(t),
            }
        }
        false
    };
    // SAFETY: `BvhView` proved the tree's child indices and depth.
    unsafe { walk(bvh.nodes(), ray, counter, order, leaf) }
}

/// [`traverse`] over a top level's tree: `visit(position, instance,
/// prototype)` at every leaf whose box the segment touches (the instance
/// at `position` in [`TopLevelView::instances`] and the prototype it
/// places), which traces the instance as it needs to (a [`Step::Shrink`]
/// culls the top-level boxes beyond `t`; the visitor traces each instance
/// with the segment it keeps). `counter` hears of each top-level node
/// visited (its `triangle` is never called).
///
/// Returns `true` when `visit` stopped the traversal. No allocation; no
/// panic unless `visit` or `order` panics.
#[inline(always)]
pub fn traverse_top<C: Counter>(
    top: &TopLevelView<'_>,
    ray: &mut PreparedRay,
    counter: &mut C,
    order: &mut impl ChildOrder,
    mut visit: impl FnMut(u32, &Instance, &BvhView<'_>) -> Step,
) -> bool {
    let (instances, prototypes) = (top.instances(), top.prototypes());
    let leaf = |leaf: &Node, ray: &mut PreparedRay, _: &mut C| {
        let instance = instances.get(leaf.index as usize);
        let prototype = instance.and_then(|i| prototypes.get(i.prototype() as usize));
        let (Some(instance), Some(prototype)) = (instance, prototype) else {
            return false;
        };
        match visit(leaf.index, instance, prototype) {
            Step::Continue => false,
            Step::Stop => true,
            Step::Shrink(t) => {
                ray.shrink_tmax(t);
                false
            }
        }
    };
    // SAFETY: `TopLevelView` proved the tree's child indices and depth as
    // `BvhView` does.
    unsafe { walk(top.nodes(), ray, counter, order, leaf) }
}

/// The stack loop: `leaf(node, ray, counter)` at every leaf whose box the
/// segment touches, inner nodes opened in `order`, until `leaf` says stop
/// (`true`, returned) or the nodes run out (`false`).
///
/// # Safety
/// `nodes` must be a tree as [`BvhView::new`] proves one: every child index
/// below `nodes.len()` and a depth of at most [`MAX_DEPTH`].
#[inline(always)]
unsafe fn walk<C: Counter>(
    nodes: &[Node],
    ray: &mut PreparedRay,
    counter: &mut C,
    order: &mut impl ChildOrder,
    mut leaf: impl FnMut(&Node, &mut PreparedRay, &mut C) -> bool,
) -> bool {
    if nodes.is_empty() || !ray.is_traceable() {
        return false;
    }
    // Pending second children. An inner node at level `L` has at most `L − 1`
    // pending entries below it, and inner nodes sit above the deepest level,
    // so at most `depth − 1 < MAX_DEPTH` entries are ever stored.
    let mut stack = [0u32; MAX_DEPTH];
    let mut len = 0usize;
    let mut index = 0u32;
    loop {
        // SAFETY: `index` is 0 (the tree is non-empty) or a child index, each
        // below `nodes.len()` (the caller's promise).
        let node = unsafe { nodes.get_unchecked(index as usize) };
        counter.node();
        if ray.hits_node(node) {
            if node.triangle_count() == 0 {
                let first_is_right = u32::from(order.right_first(index, node, ray));
                // SAFETY: `len < MAX_DEPTH` by the depth bound above (the
                // caller's promise).
                unsafe { *stack.get_unchecked_mut(len) = node.index + 1 - first_is_right };
                len += 1;
                index = node.index + first_is_right;
                continue;
            }
            if leaf(node, ray, counter) {
                return true;
            }
        }
        if len == 0 {
            return false;
        }
        len -= 1;
        // SAFETY: `len` is below the number of entries stored.
        index = unsafe { *stack.get_unchecked(len) };
    }
}
