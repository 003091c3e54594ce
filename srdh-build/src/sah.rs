//! Stage 1: a binned SAH build (Wald, "On fast construction of SAH-based
//! bounding volume hierarchies", 2007), parallel on large nodes, with a depth
//! bound it proves rather than hopes for. Its binning and partitions are
//! the crate's `binning` module's, which the SRDH build shares.

use crate::binning::{
    best_split, bounds_of, levels_needed, median_split, prims_of, Prim, SplitSearch, PARALLEL_THRESHOLD,
};
use crate::earlier::{CopyLimits, EarlierTree};
use crate::error::ConfigError;
use crate::tree::{BuildNode, Bvh};
use srdh_core::{Kernel, Triangle, MAX_DEPTH, MAX_LEAF_TRIANGLES, MAX_TRIANGLES};

pub use crate::binning::MAX_BINS;
/// The build's error, re-exported where it used to be defined.
pub use crate::error::BuildError;

/// Parameters of the SAH build.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SahConfig {
    /// Bins per axis (2 ..= [`MAX_BINS`]); the SRDH paper uses 32.
    pub bins: usize,
    /// Cost of visiting a node (one ray/box test).
    pub traversal_cost: f32,
    /// Cost of one ray/triangle test.
    pub triangle_cost: f32,
    /// Most triangles in a leaf (1 ..= [`MAX_LEAF_TRIANGLES`]).
    pub max_leaf_size: u32,
    /// Most levels (1 ..= [`MAX_DEPTH`]); near it the build falls back to
    /// balanced splits so that no leaf exceeds `max_leaf_size`.
    pub max_depth: usize,
    /// Kernel written into every inner node.
    pub kernel: Kernel,
}

impl SahConfig {
    /// 32 bins; box and triangle tests cost the same, which is the cost the
    /// evaluation counts (nodes + triangle tests per ray); leaves of at most 8.
    pub const DEFAULT: SahConfig = SahConfig {
        bins: 32,
        traversal_cost: 1.0,
        triangle_cost: 1.0,
        max_leaf_size: 8,
        max_depth: MAX_DEPTH,
        kernel: Kernel::LeftFirst,
    };
}

impl Default for SahConfig {
    /// [`SahConfig::DEFAULT`].
    fn default() -> Self {
        SahConfig::DEFAULT
    }
}

impl SahConfig {
    /// Refuse `triangles` and this configuration where the build cannot
    /// make a valid tree of them: too many triangles, a setting out of
    /// range, a non-finite vertex, or too few levels for the leaves.
    pub(crate) fn check_input(&self, triangles: &[Triangle]) -> Result<(), BuildError> {
        if triangles.len() > MAX_TRIANGLES as usize {
            return Err(BuildError::TooManyTriangles {
                count: triangles.len(),
                limit: MAX_TRIANGLES,
            });
        }
        if !(2..=MAX_BINS).contains(&self.bins) {
            return Err(ConfigError::Bins(self.bins).into());
        }
        if !(1..=MAX_LEAF_TRIANGLES).contains(&self.max_leaf_size) {
            return Err(ConfigError::MaxLeafSize(self.max_leaf_size).into());
        }
        if !(1..=MAX_DEPTH).contains(&self.max_depth) {
            return Err(ConfigError::MaxDepth(self.max_depth).into());
        }
        let valid_cost = |cost: f32| cost.is_finite() && cost >= 0.0;
        if !valid_cost(self.traversal_cost) {
            return Err(ConfigError::TraversalCost(self.traversal_cost).into());
        }
        if !valid_cost(self.triangle_cost) {
            return Err(ConfigError::TriangleCost(self.triangle_cost).into());
        }
        if let Some(index) = triangles.iter().position(|t| !t.is_finite()) {
            return Err(BuildError::NonFiniteTriangle { index });
        }
        if levels_needed(triangles.len(), self.max_leaf_size) >= self.max_depth {
            return Err(BuildError::DepthTooSmall {
                triangles: triangles.len(),
                max_depth: self.max_depth,
                max_leaf_size: self.max_leaf_size,
            });
        }
        Ok(())
    }

    /// The settings a split search reads.
    pub(crate) fn split_search(&self) -> SplitSearch {
        SplitSearch {
            bins: self.bins,
            traversal_cost: self.traversal_cost,
            triangle_cost: self.triangle_cost,
        }
    }

    /// The limits a copied subtree must keep.
    fn copy_limits(&self) -> CopyLimits {
        CopyLimits {
            max_depth: self.max_depth,
            max_leaf_size: self.max_leaf_size,
            kernel: self.kernel,
        }
    }
}

/// Build a binned SAH tree over `triangles`.
///
/// Deterministic: the same input and configuration give the same tree, on any
/// number of threads.
///
/// # Errors
/// Non-finite input, too many triangles, or parameters out of range.
pub fn build_sah(triangles: &[Triangle], config: &SahConfig) -> Result<Bvh, BuildError> {
    config.check_input(triangles)?;
    let mut prims = prims_of(triangles);
    let root = (!prims.is_empty()).then(|| build_subtree(&mut prims, 0, 1, config, None));
    let order = prims.iter().map(|p| p.index).collect();
    Ok(Bvh::from_build_tree(root.as_ref(), triangles, order)?)
}

/// The SAH subtree over `prims` (positions `start..`) at `level`. With an
/// `earlier` tree, a node whose triangles are exactly those of one of its
/// subtrees takes a copy of that subtree: the same build of the same
/// triangles, without redoing it.
pub(crate) fn build_subtree(
    prims: &mut [Prim],
    start: u32,
    level: usize,
    config: &SahConfig,
    earlier: Option<&EarlierTree<'_>>,
) -> BuildNode {
    if let Some(copy) = earlier.and_then(|tree| tree.copy_for(prims, start, level, config.copy_limits())) {
        return copy;
    }
    let (bounds, centroids) = bounds_of(prims);
    let n = prims.len();
    let leaf = BuildNode::Leaf {
        bounds,
        start,
        count: n as u32,
    };
    let fits_in_leaf = n <= config.max_leaf_size as usize;
    if n == 1 || level >= config.max_depth {
        return leaf;
    }
    // Invariant (checked at the root by `SahConfig::check_input`): levels_needed(n) is at
    // most the levels left below this node. With no slack left, only a
    // halving split keeps it for the children.
    let balanced = levels_needed(n, config.max_leaf_size) >= config.max_depth - level;
    let (mid, axis) = if balanced {
        if fits_in_leaf {
            return leaf;
        }
        median_split(prims, &centroids)
    } else {
        match best_split(prims, &bounds, &centroids, &config.split_search()) {
            Some(split) if !(fits_in_leaf && config.triangle_cost * n as f32 <= split.cost) => {
                split.apply(prims)
            }
            _ if fits_in_leaf => return leaf,
            // All centroids coincide and the node is too big for a leaf.
            _ => median_split(prims, &centroids),
        }
    };
    let (left, right) = prims.split_at_mut(mid);
    let right_start = start + mid as u32;
    let (l, r) = if n > PARALLEL_THRESHOLD {
        rayon::join(
            || build_subtree(left, start, level + 1, config, earlier),
            || build_subtree(right, right_start, level + 1, config, earlier),
        )
    } else {
        (
            build_subtree(left, start, level + 1, config, earlier),
            build_subtree(right, right_start, level + 1, config, earlier),
        )
    };
    BuildNode::Inner {
        bounds,
        axis,
        kernel: config.kernel,
        children: Box::new([l, r]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use srdh_core::Axis;

    fn grid_soup(n: usize) -> Vec<Triangle> {
        (0..n)
            .map(|i| {
                let x = (i % 17) as f32;
                let y = ((i / 17) % 13) as f32;
                let z = (i / 221) as f32;
                Triangle::new([x, y, z], [x + 1.0, y, z], [x, y + 1.0, z + 0.5])
            })
            .collect()
    }

    /// A node's box, its axis (`None` for a leaf) and a leaf's triangles, sorted.
    type NodeShape = ([f32; 3], [f32; 3], Option<Axis>, Vec<u32>);

    /// Each node of `bvh` (box, leaf or inner, axis) and each leaf's
    /// triangles as a set: the tree up to the order within leaves.
    fn shape(bvh: &Bvh) -> Vec<NodeShape> {
        bvh.nodes()
            .iter()
            .map(|n| {
                let mut tris = Vec::new();
                if n.is_leaf() {
                    tris = bvh.source_index()[n.index as usize..(n.index + n.triangle_count()) as usize]
                        .to_vec();
                    tris.sort_unstable();
                }
                (n.min, n.max, (!n.is_leaf()).then(|| n.axis()).flatten(), tris)
            })
            .collect()
    }

    /// The SAH tree over the triangles `keep` selects, built from scratch
    /// and with `earlier`'s subtrees to copy.
    fn subset_trees(triangles: &[Triangle], earlier: &Bvh, keep: impl Fn(&Triangle) -> bool) -> [Bvh; 2] {
        let config = SahConfig::default();
        let built = |copying: bool| {
            let mut prims = prims_of(triangles);
            let tree = copying.then(|| EarlierTree::new(earlier, &mut prims)).flatten();
            assert_eq!(
                tree.is_some(),
                copying,
                "the earlier tree is over as many triangles"
            );
            let mut subset: Vec<Prim> = prims
                .into_iter()
                .filter(|p| keep(&triangles[p.index as usize]))
                .collect();
            let root = build_subtree(&mut subset, 0, 1, &config, tree.as_ref());
            // The tree is over the kept triangles, numbered in input order.
            let kept: Vec<u32> = (0..triangles.len() as u32)
                .filter(|&i| keep(&triangles[i as usize]))
                .collect();
            let input: Vec<Triangle> = kept.iter().map(|&i| triangles[i as usize]).collect();
            let order = subset
                .iter()
                .map(|p| kept.partition_point(|&i| i < p.index) as u32)
                .collect();
            Bvh::from_build_tree(Some(&root), &input, order).unwrap()
        };
        [built(false), built(true)]
    }

    /// Primitives whose earlier positions repeat (which `EarlierTree::new`
    /// never sets, but a bug might) fill their range's width without filling
    /// the range: the copy gives up, and the build makes the tree itself.
    #[test]
    fn repeated_earlier_positions_are_built_not_copied() {
        let soup = grid_soup(40);
        let config = SahConfig::default();
        let earlier = build_sah(&soup, &config).unwrap();
        let mut prims = prims_of(&soup);
        let tree = EarlierTree::new(&earlier, &mut prims).unwrap();
        let mut fresh = prims_of(&soup);
        let own = build_subtree(&mut fresh, 0, 1, &config, None);
        // Positions 0, 0, 2, 3, …: as wide as the whole range, 1 missing.
        let zero = prims.iter().position(|p| p.earlier_position == 0).unwrap();
        let one = prims.iter().position(|p| p.earlier_position == 1).unwrap();
        prims[one].earlier_position = prims[zero].earlier_position;
        let root = build_subtree(&mut prims, 0, 1, &config, Some(&tree));
        let order: Vec<u32> = prims.iter().map(|p| p.index).collect();
        let built = Bvh::from_build_tree(Some(&root), &soup, order).unwrap();
        let own_order: Vec<u32> = fresh.iter().map(|p| p.index).collect();
        let own = Bvh::from_build_tree(Some(&own), &soup, own_order).unwrap();
        assert!(
            shape(&built) == shape(&own),
            "the tree the build makes over the same triangles"
        );
    }

    /// Copying an earlier SAH tree's subtrees gives the tree the build makes
    /// itself, up to the order within leaves: over all its triangles the
    /// earlier tree itself, over a part of them (cut by a plane no SAH split
    /// uses, as an SRDH top's splits cut) the same tree as from scratch; and
    /// an earlier tree over other triangles changes nothing.
    #[test]
    fn copied_subtrees_are_the_subtrees_the_build_makes() {
        let (soup, _) = crate::kernels::tests::scene(4, 5_000, 0);
        let sah = build_sah(&soup, &SahConfig::default()).unwrap();
        let [own, copied] = subset_trees(&soup, &sah, |_| true);
        assert_eq!(copied.nodes(), sah.nodes(), "a copy of the whole tree");
        assert_eq!(copied.source_index(), sah.source_index());
        assert_eq!(shape(&own), shape(&sah));
        let cut = |t: &Triangle| t.v[0][0] + 0.3 * t.v[0][1] < 6.1;
        let [own, copied] = subset_trees(&soup, &sah, cut);
        assert_eq!(shape(&copied), shape(&own));
        assert_ne!(
            copied.source_index(),
            own.source_index(),
            "the cut part was copied, in the earlier order"
        );
        let moved: Vec<Triangle> = soup
            .iter()
            .map(|t| {
                let shift = |v: [f32; 3]| [v[0] + 0.25, v[1], v[2]];
                Triangle::new(shift(t.v[0]), shift(t.v[1]), shift(t.v[2]))
            })
            .collect();
        let foreign = build_sah(&moved, &SahConfig::default()).unwrap();
        let [own, copied] = subset_trees(&soup, &foreign, cut);
        assert_eq!(shape(&copied), shape(&own));
        assert_eq!(
            copied.nodes(),
            own.nodes(),
            "nothing copied from a tree of other triangles"
        );
    }

    #[test]
    fn every_triangle_lands_in_exactly_one_leaf() {
        let input = grid_soup(5000);
        let bvh = build_sah(&input, &SahConfig::default()).unwrap();
        let mut seen = vec![false; input.len()];
        for (i, &src) in bvh.source_index().iter().enumerate() {
            assert!(!seen[src as usize]);
            seen[src as usize] = true;
            assert_eq!(bvh.triangles()[i], input[src as usize]);
        }
        assert!(seen.iter().all(|&s| s));
        assert!(bvh.nodes().iter().all(|n| n.triangle_count() <= 8));
    }

    #[test]
    fn depth_limit_is_kept_with_balanced_fallback() {
        let input = grid_soup(3000);
        for max_depth in [10, 11, 12, 20] {
            let config = SahConfig {
                max_depth,
                max_leaf_size: 8,
                ..SahConfig::default()
            };
            let bvh = build_sah(&input, &config).unwrap();
            assert!(
                bvh.depth() as usize <= max_depth,
                "depth {} > {max_depth}",
                bvh.depth()
            );
            assert!(bvh.nodes().iter().all(|n| n.triangle_count() <= 8));
        }
        // 375 leaves of 8 need 9 halvings below the root: 10 levels.
        let too_shallow = SahConfig {
            max_depth: 9,
            ..SahConfig::default()
        };
        assert!(matches!(
            build_sah(&input, &too_shallow),
            Err(BuildError::DepthTooSmall { .. })
        ));
    }

    #[test]
    fn coincident_triangles_are_split_to_the_leaf_limit() {
        let t = Triangle::new([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        let bvh = build_sah(&vec![t; 100], &SahConfig::default()).unwrap();
        assert!(bvh.nodes().iter().all(|n| n.triangle_count() <= 8));
        assert_eq!(bvh.triangles().len(), 100);
    }

    #[test]
    fn bad_input_and_parameters_are_errors() {
        let nan = Triangle::new([f32::NAN, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        let ok = Triangle::new([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        assert!(matches!(
            build_sah(&[ok, nan], &SahConfig::default()),
            Err(BuildError::NonFiniteTriangle { index: 1 })
        ));
        for config in [
            SahConfig {
                bins: 1,
                ..SahConfig::default()
            },
            SahConfig {
                max_leaf_size: 0,
                ..SahConfig::default()
            },
            SahConfig {
                max_depth: 0,
                ..SahConfig::default()
            },
            SahConfig {
                triangle_cost: f32::NAN,
                ..SahConfig::default()
            },
        ] {
            assert!(matches!(
                build_sah(&[ok], &config),
                Err(BuildError::InvalidConfig(_))
            ));
        }
        let empty = build_sah(&[], &SahConfig::default()).unwrap();
        assert!(empty.view().is_empty());
    }

    #[test]
    fn build_is_deterministic_across_thread_counts() {
        let input = grid_soup(40_000);
        let a = build_sah(&input, &SahConfig::default()).unwrap();
        let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let b = pool.install(|| build_sah(&input, &SahConfig::default())).unwrap();
        assert_eq!(a.nodes(), b.nodes());
        assert_eq!(a.source_index(), b.source_index());
    }
}
