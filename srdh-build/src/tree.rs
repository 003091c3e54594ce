//! The builders' common output: a binary tree over a permutation of the input
//! triangles, flattened into the core's pair-preorder node array.

use crate::wide::Opening;
use bytemuck::Zeroable;
use srdh_core::{Axis, BvhView, Kernel, Node, TreeError, Triangle, WideNode};

/// The builders' box, defined below the tree and re-exported here.
pub use crate::aabb::Aabb;

/// A node of a tree under construction. Leaves refer to a range of the
/// builder's triangle permutation; flattening in preorder keeps those ranges
/// consecutive, which is the order the core requires.
#[derive(Debug)]
pub enum BuildNode {
    /// Triangles `start .. start + count` of the permutation.
    Leaf {
        /// Bounds of the triangles.
        bounds: Aabb,
        /// First position in the permutation.
        start: u32,
        /// Number of triangles (at least 1).
        count: u32,
    },
    /// Two children; `children[0]` is the low side of `axis`.
    Inner {
        /// Union of the children's bounds.
        bounds: Aabb,
        /// The node's kernel axis: the split axis, unless the build priced
        /// a direction kernel on another ([`crate::srdh::KernelAxes`]).
        axis: Axis,
        /// The traversal kernel.
        kernel: Kernel,
        /// Left (low side) and right child.
        children: Box<[BuildNode; 2]>,
    },
}

impl BuildNode {
    /// The node's bounds.
    #[must_use]
    pub fn bounds(&self) -> Aabb {
        match self {
            BuildNode::Leaf { bounds, .. } | BuildNode::Inner { bounds, .. } => *bounds,
        }
    }
}

/// A finished tree, owned, with its invariants proven: what the builders
/// return and what a blob is written from.
#[derive(Clone, Debug)]
pub struct Bvh {
    nodes: Vec<Node>,
    triangles: Vec<Triangle>,
    source_index: Vec<u32>,
    depth: u32,
    /// The binary tree collapsed ([`crate::wide::collapse`]), made again
    /// whenever kernels change; empty where the tree has no wide form.
    wide: Vec<WideNode>,
    wide_depth: u32,
    /// Per binary node, the training rays that visit it, when the wide
    /// tree opens by them ([`Bvh::collapse_by_visits`]); or 1 for the nodes
    /// a loaded blob's wide nodes opened ([`Bvh::from_view`]).
    visits: Option<Vec<u32>>,
    /// How the tree was baked, as the blob stores it
    /// ([`srdh_core::BvhView::provenance`]).
    provenance: String,
}

/// Why arrays do not make a [`Bvh`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum BvhError {
    /// The node and triangle arrays break a tree invariant.
    #[error("{0}")]
    Tree(#[from] TreeError),
    /// The source index is not as long as the triangle array.
    #[error("the source index has {entries} entries for {triangles} triangles")]
    SourceIndexLength {
        /// Entries of the source index.
        entries: usize,
        /// Triangles of the tree.
        triangles: usize,
    },
    /// A wide node of the view does not stand for its binary node, so its
    /// shape cannot be kept ([`Bvh::from_view`]).
    #[error("{0}")]
    Wide(#[from] srdh_core::refit::WideMismatch),
    /// The source index is not a permutation of `0..triangles`.
    #[error(
        "source index entry {position} is {index}: out of range or repeated, not a permutation of 0..{triangles}"
    )]
    NotAPermutation {
        /// The first offending entry.
        position: usize,
        /// Its value.
        index: u32,
        /// Triangles of the tree.
        triangles: usize,
    },
}

/// Whether `order` holds every index `0..n` exactly once.
fn check_permutation(order: &[u32], n: usize) -> Result<(), BvhError> {
    if order.len() != n {
        return Err(BvhError::SourceIndexLength {
            entries: order.len(),
            triangles: n,
        });
    }
    let mut seen = vec![false; n];
    for (position, &index) in order.iter().enumerate() {
        match seen.get_mut(index as usize) {
            Some(slot) if !*slot => *slot = true,
            _ => {
                return Err(BvhError::NotAPermutation {
                    position,
                    index,
                    triangles: n,
                })
            }
        }
    }
    Ok(())
}

impl Bvh {
    /// A tree from arrays in the core's layout; `source_index[i]` is the input
    /// position of `triangles[i]`, a permutation of `0..triangles.len()`.
    ///
    /// # Errors
    /// The first invariant the arrays break.
    pub fn new(nodes: Vec<Node>, triangles: Vec<Triangle>, source_index: Vec<u32>) -> Result<Bvh, BvhError> {
        check_permutation(&source_index, triangles.len())?;
        Bvh::from_permuted(nodes, triangles, source_index, None)
    }

    /// [`Bvh::new`] for a `source_index` already known to be a permutation,
    /// its wide tree opened by `visits` (by area without).
    fn from_permuted(
        nodes: Vec<Node>,
        triangles: Vec<Triangle>,
        source_index: Vec<u32>,
        visits: Option<Vec<u32>>,
    ) -> Result<Bvh, BvhError> {
        // `collapse` takes a valid binary tree: checked first, once.
        let binary = BvhView::new(&nodes, &triangles)?;
        let depth = binary.depth();
        let opening = match &visits {
            Some(visits) => Opening::Visits(visits),
            None => Opening::Area,
        };
        let wide = crate::wide::collapse(&nodes, &triangles, opening).unwrap_or_default();
        let wide_depth = if wide.is_empty() {
            0
        } else {
            binary.and_wide(&wide)?.wide_depth()
        };
        Ok(Bvh {
            nodes,
            triangles,
            source_index,
            depth,
            wide,
            wide_depth,
            visits,
            provenance: String::new(),
        })
    }

    /// An owned copy of `view`'s tree: its primitive ids become the source
    /// index (the identity when it has none), and its provenance is kept.
    /// The wide tree keeps the view's shape: it is collapsed again opening
    /// the binary nodes the view's wide nodes merged
    /// ([`srdh_core::refit::opened_nodes`]), now and after kernel changes,
    /// as srdh-core's run-time refit keeps it; by area when the view has
    /// no wide tree.
    ///
    /// # Errors
    /// [`BvhError::NotAPermutation`] when the ids are not a permutation of
    /// the triangles' positions, [`BvhError::Wide`] when a wide node does
    /// not stand for its binary node (neither written by a bake).
    pub fn from_view(view: &BvhView<'_>) -> Result<Bvh, BvhError> {
        let ids = if view.ids().is_empty() {
            (0..view.triangles().len() as u32).collect()
        } else {
            view.ids().to_vec()
        };
        check_permutation(&ids, view.triangles().len())?;
        // Opened nodes first, every other one after: a collapse opening by
        // these weights merges exactly the nodes the view's wide nodes did.
        let visits = if view.wide_nodes().is_empty() {
            None
        } else {
            let mut opened = vec![0u32; view.nodes().len()];
            for w in 0..view.wide_nodes().len() {
                for &b in srdh_core::refit::opened_nodes(view, w)?.as_slice() {
                    opened[b as usize] = 1;
                }
            }
            Some(opened)
        };
        let mut bvh = Bvh::from_permuted(view.nodes().to_vec(), view.triangles().to_vec(), ids, visits)?;
        bvh.provenance = view.provenance().to_owned();
        Ok(bvh)
    }

    /// Collapse the binary tree again, after its kernels or leaf orders
    /// changed: the same openings (by area, or by the stored visits), order
    /// tables that follow the kernels.
    fn recollapse(&mut self) {
        let opening = match &self.visits {
            Some(visits) => Opening::Visits(visits),
            None => Opening::Area,
        };
        self.wide = crate::wide::collapse(&self.nodes, &self.triangles, opening).unwrap_or_default();
        self.wide_depth = crate::wide::depth(&self.wide);
        debug_assert!(
            self.wide.is_empty()
                || BvhView::with_wide(&self.nodes, &self.triangles, &self.wide)
                    .is_ok_and(|v| v.wide_depth() == self.wide_depth)
        );
    }

    /// Collapse the binary tree again, each wide node opening the children
    /// that `rays` visit most (in the binary traversal with the stored
    /// kernels): the frequent paths become the short ones. Later kernel
    /// changes keep these counts. The answers and the triangle tests stay
    /// as they are; only the wide nodes change.
    pub fn collapse_by_visits(&mut self, rays: &[srdh_core::Ray]) {
        self.visits = Some(crate::wide::visits(&self.view(), rays));
        self.recollapse();
    }

    /// Flatten a build tree over `input` triangles, permuted by `order`
    /// (`order[i]` is the input index of the i-th triangle in leaf order).
    ///
    /// # Errors
    /// The first invariant the result breaks (a builder bug, or a tree deeper
    /// than [`srdh_core::MAX_DEPTH`]), or an `order` that is not a
    /// permutation of `0..input.len()`.
    pub fn from_build_tree(
        root: Option<&BuildNode>,
        input: &[Triangle],
        order: Vec<u32>,
    ) -> Result<Bvh, BvhError> {
        check_permutation(&order, input.len())?;
        // A binary tree over n triangles, each leaf holding one or more, has at
        // most 2n - 1 nodes: reserved at once, the array is never copied to
        // grow, and the pages a smaller tree leaves untouched cost nothing.
        let mut nodes = Vec::with_capacity((2 * input.len()).saturating_sub(1));
        if let Some(root) = root {
            nodes.push(Node::zeroed());
            flatten(root, 0, &mut nodes);
        }
        let triangles = order.iter().map(|&i| input[i as usize]).collect();
        Bvh::from_permuted(nodes, triangles, order, None)
    }

    /// The validated view that traversal takes.
    #[must_use]
    pub fn view(&self) -> BvhView<'_> {
        // SAFETY: the arrays are private and were validated in `Bvh::new`;
        // the only mutations keep every invariant: `set_kernels` changes the
        // kernel bits of inner nodes (every value is valid) and
        // `order_leaves_by_hits` permutes triangles within a leaf (which stay
        // inside its box); both collapse the binary tree again, which gives
        // a valid wide tree for any valid binary one; `choose_wide_orders`
        // replaces order bytes by permutations, which every one is.
        let view = unsafe {
            BvhView::with_wide_unchecked(
                &self.nodes,
                &self.triangles,
                self.depth,
                &self.wide,
                self.wide_depth,
            )
        };
        // The source index holds one id per triangle (`Bvh::new`).
        let view = view.with_ids(&self.source_index).unwrap_or(view);
        view.with_provenance(&self.provenance)
    }

    /// How the tree was baked: `key: value` lines, stored in its blob.
    #[must_use]
    pub fn provenance(&self) -> &str {
        &self.provenance
    }

    /// Record how the tree was baked (see [`Bvh::provenance`]).
    pub fn set_provenance(&mut self, provenance: impl Into<String>) {
        self.provenance = provenance.into();
    }

    /// The nodes, root first.
    #[must_use]
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// The triangles in leaf order.
    #[must_use]
    pub fn triangles(&self) -> &[Triangle] {
        &self.triangles
    }

    /// `source_index()[i]`: the input position of `triangles()[i]`.
    #[must_use]
    pub fn source_index(&self) -> &[u32] {
        &self.source_index
    }

    /// `positions()[t]`: where input triangle `t` sits in [`Bvh::triangles`]
    /// (the source index inverted; it is a permutation, [`Bvh::new`]).
    #[must_use]
    pub fn positions(&self) -> Vec<u32> {
        let mut position = vec![0u32; self.source_index.len()];
        for (pos, &triangle) in self.source_index.iter().enumerate() {
            position[triangle as usize] = pos as u32;
        }
        position
    }

    /// `subtree_ranges()[n]`: the positions `lo..hi` in the triangle array of
    /// the triangles under node `n` (a subtree's triangles are consecutive in
    /// leaf order).
    #[must_use]
    pub fn subtree_ranges(&self) -> Vec<(u32, u32)> {
        self.fold_up(
            |leaf| (leaf.index, leaf.index + leaf.triangle_count()),
            |_, (lo, _), (_, hi)| (lo, hi),
        )
    }

    /// A value per node, bottom-up: `leaf(node)` at a leaf, `inner(node,
    /// left, right)` from its children's values at an inner node.
    pub(crate) fn fold_up<T: Copy + Default>(
        &self,
        leaf: impl Fn(&Node) -> T,
        inner: impl Fn(&Node, T, T) -> T,
    ) -> Vec<T> {
        let mut values = vec![T::default(); self.nodes.len()];
        // Children come after their parent, so a reverse sweep sees them first.
        for (i, n) in self.nodes.iter().enumerate().rev() {
            values[i] = if n.is_leaf() {
                leaf(n)
            } else {
                inner(n, values[n.index as usize], values[n.index as usize + 1])
            };
        }
        values
    }

    /// Levels of the tree.
    #[must_use]
    pub fn depth(&self) -> u32 {
        self.depth
    }

    /// Within every leaf, put the triangles with the highest `count` (per
    /// input triangle) first, and among equals the larger first (see
    /// [`doubled_area`]; stable otherwise): the step of
    /// [`Bvh::order_leaves_by_hits`] that reorders, below the all-hits record.
    pub(crate) fn order_leaves_by_counts(&mut self, count: &[u32]) {
        // One buffer for every leaf: most leaves hold a few triangles.
        let mut leaf: Vec<((u32, f32), u32, Triangle)> = Vec::new();
        for node in self
            .nodes
            .iter()
            .filter(|n| n.is_leaf() && n.triangle_count() > 1)
        {
            let range = node.index as usize..(node.index + node.triangle_count()) as usize;
            leaf.clear();
            leaf.extend(
                self.source_index[range.clone()]
                    .iter()
                    .zip(&self.triangles[range.clone()])
                    .map(|(&source, t)| ((count[source as usize], doubled_area(t)), source, *t)),
            );
            leaf.sort_by(|x, y| leaf_order(x.0, y.0));
            for (i, &(_, source, triangle)) in range.zip(&leaf) {
                self.source_index[i] = source;
                self.triangles[i] = triangle;
            }
        }
        // A leaf too big for one wide slot is chunked with tight boxes,
        // which the new order may break.
        self.recollapse();
    }

    /// Replace every inner node's kernel and kernel axis by
    /// `order(node_index, node)`.
    pub fn set_kernels_on(&mut self, mut order: impl FnMut(usize, &Node) -> (Kernel, Axis)) {
        for (i, node) in self.nodes.iter_mut().enumerate() {
            if !node.is_leaf() {
                let (kernel, axis) = order(i, node);
                *node = node.with_kernel_on(kernel, axis);
            }
        }
        self.recollapse();
    }

    /// Replace every inner node's kernel by `kernel(node_index, node)`.
    pub fn set_kernels(&mut self, mut kernel: impl FnMut(usize, &Node) -> Kernel) {
        for (i, node) in self.nodes.iter_mut().enumerate() {
            if !node.is_leaf() {
                *node = node.with_kernel(kernel(i, node));
            }
        }
        self.recollapse();
    }

    /// Re-choose the wide tree's child orders from `rays`
    /// ([`crate::wide::choose_orders`]); the binary tree, the wide tree's
    /// shape and the answers stay as they are. A later kernel change
    /// collapses the tree again, with the orders its kernels give.
    pub fn choose_wide_orders(&mut self, rays: &[srdh_core::Ray]) {
        let orders = crate::wide::choose_orders(self.view(), rays);
        for (node, order) in self.wide.iter_mut().zip(orders) {
            node.order = order;
        }
    }

    /// The wide nodes, root first.
    #[must_use]
    pub fn wide_nodes(&self) -> &[WideNode] {
        &self.wide
    }
}

/// Write `node` at `slot` and its subtree after it, pairs in preorder.
fn flatten(node: &BuildNode, slot: usize, nodes: &mut Vec<Node>) {
    match node {
        BuildNode::Leaf { bounds, start, count } => {
            nodes[slot] = Node::leaf(bounds.min.to_array(), bounds.max.to_array(), *start, *count);
        }
        BuildNode::Inner {
            bounds,
            axis,
            kernel,
            children,
        } => {
            let pair = nodes.len();
            nodes.push(Node::zeroed());
            nodes.push(Node::zeroed());
            nodes[slot] = Node::inner(
                bounds.min.to_array(),
                bounds.max.to_array(),
                pair as u32,
                *axis,
                *kernel,
            );
            flatten(&children[0], pair, nodes);
            flatten(&children[1], pair + 1, nodes);
        }
    }
}

/// Twice a triangle's area. Where the training rays do not tell a leaf's
/// triangles apart, the larger goes first: a ray that crosses the leaf's box
/// meets a triangle with a probability that grows with its area (a convex
/// body's mean projected area is a quarter of its surface, Cauchy's formula;
/// docs/decisions.md, *Larger triangle first in a leaf*).
#[must_use]
pub fn doubled_area(triangle: &Triangle) -> f32 {
    triangle.doubled_area()
}

/// The order of a leaf's triangles, each keyed by (times hit, its
/// [`doubled_area`]): most hit first, then the larger.
pub(crate) fn leaf_order((hits_a, area_a): (u32, f32), (hits_b, area_b): (u32, f32)) -> std::cmp::Ordering {
    hits_b.cmp(&hits_a).then_with(|| area_b.total_cmp(&area_a))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::{Bvh, BvhError};
    use crate::allhits::AllHits;
    use crate::sah::{build_sah, SahConfig};
    use srdh_core::{occluded, BvhView, Node, Ray, Triangle};

    /// The core's `doubled_area` (glam's square root, libm's) is bit for bit
    /// std's square root of the squared length it replaced, so leaf orders
    /// and bakes stay as they were.
    #[test]
    fn doubled_area_is_std_sqrt_of_the_squared_length() {
        let mut state = 7u64;
        let mut next = move || {
            state = crate::raygen::splitmix64(state);
            f32::from_bits((state >> 32) as u32)
        };
        let mut checked = 0;
        for i in 0..200_000 {
            let scale = [1.0, 1e-20, 1e20, 3.0e38][i % 4];
            let mut v = || {
                let x = next();
                if x.is_finite() {
                    (x % 1.0) * scale
                } else {
                    0.0
                }
            };
            let t = Triangle::new([v(), v(), v()], [v(), v(), v()], [v(), v(), v()]);
            let [a, b, c] = t.v.map(glam::Vec3::from_array);
            let std = (b - a).cross(c - a).length_squared().sqrt();
            assert_eq!(super::doubled_area(&t).to_bits(), std.to_bits(), "{t:?}");
            checked += usize::from(std.is_finite() && std > 0.0);
        }
        assert!(checked > 40_000, "{checked}");
    }

    /// `Bvh::new` takes a source index only if it names every triangle once.
    #[test]
    fn a_source_index_that_is_no_permutation_is_refused() {
        let t = Triangle::new([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        let leaf = Node::leaf([0.0; 3], [1.0, 1.0, 0.0], 0, 2);
        let new = |order: Vec<u32>| Bvh::new(vec![leaf], vec![t; 2], order).map(|_| ());
        assert_eq!(new(vec![1, 0]), Ok(()));
        assert_eq!(
            new(vec![0]),
            Err(BvhError::SourceIndexLength {
                entries: 1,
                triangles: 2
            })
        );
        for (order, position, index) in [
            (vec![0, 2], 1, 2),
            (vec![1, 1], 1, 1),
            (vec![u32::MAX, 0], 0, u32::MAX),
        ] {
            assert_eq!(
                new(order),
                Err(BvhError::NotAPermutation {
                    position,
                    index,
                    triangles: 2
                })
            );
        }
        let err = Bvh::from_build_tree(None, &[t], vec![3]).map(|_| ());
        assert!(
            matches!(err, Err(BvhError::NotAPermutation { index: 3, .. })),
            "{err:?}"
        );
    }

    /// Four stacked right triangles that fit one leaf, and five rays that hit
    /// only the last (z = 3); the others (legs 1, 3 and 2) no ray meets, so a
    /// leaf of them in hit-then-area order is `[3, 1, 2, 0]`.
    pub(crate) fn stacked_triangles() -> (Vec<Triangle>, Vec<Ray>) {
        let legs = [1.0, 3.0, 2.0, 1.0];
        let triangles = (0..4)
            .map(|k| {
                let (z, leg) = (k as f32, legs[k]);
                let x = if k == 3 { 0.0 } else { 10.0 };
                Triangle::new([x, 0.0, z], [x + leg, 0.0, z], [x, leg, z])
            })
            .collect();
        let rays = (0..5)
            .map(|i| Ray::new([0.1 + 0.1 * i as f32, 0.1, 5.0], [0.0, 0.0, -4.0], 0.0, 1.0))
            .collect();
        (triangles, rays)
    }

    #[test]
    fn ordering_leaves_by_hits_keeps_the_tree_and_puts_the_frequent_occluder_first() {
        let (tris, rays) = stacked_triangles();
        let mut bvh = build_sah(
            &tris,
            &SahConfig {
                max_leaf_size: 4,
                traversal_cost: 100.0,
                ..SahConfig::default()
            },
        )
        .unwrap();
        assert_eq!(bvh.nodes().len(), 1, "one leaf");
        let hits = AllHits::trace(&bvh, &rays);
        let before: Vec<bool> = rays.iter().map(|r| occluded(&bvh.view(), r)).collect();
        bvh.order_leaves_by_hits(&hits);
        assert_eq!(
            bvh.source_index(),
            [3, 1, 2, 0],
            "the most-hit triangle leads its leaf, then the larger of those no ray hits"
        );
        assert!(BvhView::new(bvh.nodes(), bvh.triangles()).is_ok());
        let after: Vec<bool> = rays.iter().map(|r| occluded(&bvh.view(), r)).collect();
        assert_eq!(before, after);
        for (i, &src) in bvh.source_index().iter().enumerate() {
            assert_eq!(bvh.triangles()[i], tris[src as usize]);
        }
    }
}
