//! Any-hit traversal: the entry points over the binary tree (the loop of
//! [`crate::visit`]) and the wide one, a batch entry point and a recursive
//! reference.

use crate::geometry::PreparedRay;
use crate::view::BvhView;
use crate::visit::{any_hit, traverse, CallerOrder, KernelOrder};
use crate::wide::{self, WideStats};
use crate::{Node, Ray, Triangle};
use core::fmt;

/// What a counted traversal did: the SRDH paper's cost measure.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TraversalStats {
    /// Nodes visited, i.e. ray/box tests (a node is tested when it is visited,
    /// hit or not).
    pub nodes: u64,
    /// Ray/triangle tests.
    pub triangles: u64,
}

impl core::ops::AddAssign for TraversalStats {
    fn add_assign(&mut self, rhs: TraversalStats) {
        self.nodes += rhs.nodes;
        self.triangles += rhs.triangles;
    }
}

/// A binary traversal's counts as a wide traversal's: each node one visit
/// and one box test.
impl From<TraversalStats> for WideStats {
    fn from(stats: TraversalStats) -> WideStats {
        WideStats {
            nodes: stats.nodes,
            boxes: stats.nodes,
            triangles: stats.triangles,
        }
    }
}

/// Whether anything in `bvh` blocks `ray` (any hit in `[tmin, tmax]`).
///
/// Traces the view's wide tree when it has one (every blob does), else the
/// binary tree. Each inner node's [`Kernel`](crate::Kernel), or each wide
/// node's stored order, decides which child is visited first; the answer
/// does not depend on it, the cost does. A degenerate ray (see
/// [`Ray::is_traceable`]) is never occluded. No allocation, no panic.
#[inline]
#[must_use]
pub fn occluded(bvh: &BvhView<'_>, ray: &Ray) -> bool {
    let mut prepared = PreparedRay::new(ray);
    if bvh.wide_nodes().is_empty() {
        traverse(bvh, &mut prepared, &mut (), &mut KernelOrder, any_hit)
    } else {
        wide::traverse(bvh.wide_nodes(), bvh.triangles(), &prepared, &mut ())
    }
}

/// What [`occluded`] does, counted: wide nodes visited, child boxes tested
/// and triangles tested. A view without a wide tree walks the binary one,
/// each node one visit and one box test.
#[inline]
#[must_use]
pub fn occluded_counted_wide(bvh: &BvhView<'_>, ray: &Ray) -> (bool, WideStats) {
    let mut prepared = PreparedRay::new(ray);
    if bvh.wide_nodes().is_empty() {
        let mut stats = TraversalStats::default();
        let hit = traverse(bvh, &mut prepared, &mut stats, &mut KernelOrder, any_hit);
        return (hit, stats.into());
    }
    let mut stats = WideStats::default();
    let hit = wide::traverse(bvh.wide_nodes(), bvh.triangles(), &prepared, &mut stats);
    (hit, stats)
}

/// What [`occluded_counted_wide`] does in the subtree of one wide child:
/// `child_word` is a [`WideNode::child`](crate::WideNode::child) entry of
/// `bvh`'s wide tree (an inner child's or a leaf's), whose subtree is
/// traced as if the ray had reached it; `None` when it is no such entry.
/// For choosing orders from rays, bottom-up.
#[must_use]
pub fn occluded_counted_wide_subtree(
    bvh: &BvhView<'_>,
    child_word: u32,
    ray: &Ray,
) -> Option<(bool, WideStats)> {
    let (wide, triangles) = (bvh.wide_nodes(), bvh.triangles());
    let (index, count) = (child_word & wide::MAX_WIDE_INDEX, child_word >> wide::INDEX_BITS);
    let in_bounds = if count == 0 {
        (index as usize) < wide.len()
    } else {
        index as usize + count as usize <= triangles.len()
    };
    if !in_bounds {
        return None;
    }
    let prepared = PreparedRay::new(ray);
    let mut stats = WideStats::default();
    let hit =
        prepared.is_traceable() && wide::traverse_from(wide, triangles, child_word, &prepared, &mut stats);
    Some((hit, stats))
}

/// The binary tree's any-hit traversal, counted: the nodes visited and
/// triangles tested, the SRDH paper's cost measure. The answer is
/// [`occluded`]'s.
#[inline]
#[must_use]
pub fn occluded_counted(bvh: &BvhView<'_>, ray: &Ray) -> (bool, TraversalStats) {
    let mut stats = TraversalStats::default();
    let hit = traverse(
        bvh,
        &mut PreparedRay::new(ray),
        &mut stats,
        &mut KernelOrder,
        any_hit,
    );
    (hit, stats)
}

/// [`occluded_counted`] with the child order chosen by the caller instead of
/// the nodes' kernels: `right_first(node_index, node)` is asked at every inner
/// node the ray's segment reaches and says whether its right child goes
/// first. For baselines no stored kernel can express, such as a fair coin per
/// ray and node. The answer never depends on the order; the counts do.
#[must_use]
pub fn occluded_counted_with_order(
    bvh: &BvhView<'_>,
    ray: &Ray,
    right_first: impl FnMut(u32, &Node) -> bool,
) -> (bool, TraversalStats) {
    let mut stats = TraversalStats::default();
    let hit = traverse(
        bvh,
        &mut PreparedRay::new(ray),
        &mut stats,
        &mut CallerOrder(right_first),
        any_hit,
    );
    (hit, stats)
}

/// The output slice of [`occluded_batch`] is not as long as the ray slice.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BatchLengthMismatch {
    /// Rays given.
    pub rays: usize,
    /// Answer slots given.
    pub answers: usize,
}

impl fmt::Display for BatchLengthMismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} rays but {} answer slots", self.rays, self.answers)
    }
}

impl core::error::Error for BatchLengthMismatch {}

impl BatchLengthMismatch {
    /// `Ok` when there is one answer slot per ray: what every batch call
    /// checks before it writes anything.
    ///
    /// # Errors
    /// [`BatchLengthMismatch`] naming both lengths.
    pub fn check(rays: &[Ray], answers: &[bool]) -> Result<(), BatchLengthMismatch> {
        if rays.len() == answers.len() {
            Ok(())
        } else {
            Err(BatchLengthMismatch {
                rays: rays.len(),
                answers: answers.len(),
            })
        }
    }
}

/// Trace every ray of `rays`, writing `answers[i] = occluded(bvh, &rays[i])`.
///
/// # Errors
/// [`BatchLengthMismatch`] when the slices differ in length (nothing is
/// written).
pub fn occluded_batch(
    bvh: &BvhView<'_>,
    rays: &[Ray],
    answers: &mut [bool],
) -> Result<(), BatchLengthMismatch> {
    BatchLengthMismatch::check(rays, answers)?;
    for (ray, answer) in rays.iter().zip(answers) {
        *answer = occluded(bvh, ray);
    }
    Ok(())
}

/// [`occluded`] over the binary tree alone, whatever the view carries: the
/// loop the wide traversal is measured and tested against.
#[inline]
#[must_use]
pub fn occluded_binary(bvh: &BvhView<'_>, ray: &Ray) -> bool {
    traverse(
        bvh,
        &mut PreparedRay::new(ray),
        &mut (),
        &mut KernelOrder,
        any_hit,
    )
}

/// The obviously correct any-hit traversal the fast loop is tested against:
/// recursive, following the SRDH paper's pseudocode line by line. Visits and
/// counts exactly what [`occluded_counted`] does.
#[must_use]
pub fn occluded_reference(bvh: &BvhView<'_>, ray: &Ray) -> (bool, TraversalStats) {
    fn visit(bvh: &BvhView<'_>, index: u32, ray: &PreparedRay, stats: &mut TraversalStats) -> bool {
        let Some(node) = bvh.nodes().get(index as usize) else {
            return false;
        };
        stats.nodes += 1;
        if !ray.hits_box(&node.min, &node.max) {
            return false;
        }
        if node.is_leaf() {
            let first = node.index as usize;
            let last = first + node.triangle_count() as usize;
            return bvh.triangles().get(first..last).unwrap_or(&[]).iter().any(|t| {
                stats.triangles += 1;
                t.intersect(ray).is_some()
            });
        }
        let (first, second) = if ray.right_first(node.meta) == 1 {
            (node.index + 1, node.index)
        } else {
            (node.index, node.index + 1)
        };
        visit(bvh, first, ray, stats) || visit(bvh, second, ray, stats)
    }
    let prepared = PreparedRay::new(ray);
    let mut stats = TraversalStats::default();
    let hit = !bvh.is_empty() && prepared.is_traceable() && visit(bvh, 0, &prepared, &mut stats);
    (hit, stats)
}

/// Any hit by testing every triangle: no tree at all.
#[must_use]
pub fn occluded_brute_force(triangles: &[Triangle], ray: &Ray) -> bool {
    let prepared = PreparedRay::new(ray);
    prepared.is_traceable() && triangles.iter().any(|t| t.intersect(&prepared).is_some())
}
