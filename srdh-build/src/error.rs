//! The build's errors: [`BuildError`], why a tree could not be built, with
//! the typed [`ConfigError`] (a setting out of range) and [`ConfigConflict`]
//! (settings that contradict each other) inside it.
//!
//! This is the bottom layer of the builder: it names the tree's own error
//! and the limits it checks against, and no build step.

use crate::binning::MAX_BINS;
use crate::tree::BvhError;
use srdh_core::{MAX_DEPTH, MAX_LEAF_TRIANGLES};

/// Why a tree could not be built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BuildError {
    /// More triangles than the blob format indexes.
    #[error("{count} triangles exceed the limit of {limit}")]
    TooManyTriangles {
        /// Triangles given.
        count: usize,
        /// [`MAX_TRIANGLES`](srdh_core::MAX_TRIANGLES).
        limit: u32,
    },
    /// A vertex coordinate is NaN or infinite.
    #[error("triangle {index} (0-based, in input order) has a non-finite vertex")]
    NonFiniteTriangle {
        /// Input position of the triangle.
        index: usize,
    },
    /// A triangle of an indexed mesh refers to a position the mesh does
    /// not have ([`bake_indexed`](crate::bake::bake_indexed)).
    #[error(transparent)]
    Index(#[from] IndexError),
    /// A parameter is out of range.
    #[error("invalid build parameter: {0}")]
    InvalidConfig(#[from] ConfigError),
    /// Two settings contradict each other.
    #[error("conflicting build settings: {0}")]
    Conflict(#[from] ConfigConflict),
    /// The all-hits record given to the SRDH build is not of its rays.
    #[error("the all-hits record has {recorded} rays, the ray set {rays}")]
    HitsOfOtherRays {
        /// Rays the record holds.
        recorded: usize,
        /// Rays given.
        rays: usize,
    },
    /// The all-hits record given to the SRDH build was traced through
    /// another number of triangles than the scene has.
    #[error("the all-hits record was traced through {traced} triangles, the scene has {triangles}")]
    HitsOfOtherScene {
        /// Triangles of the tree the record was traced through.
        traced: usize,
        /// Triangles given.
        triangles: usize,
    },
    /// `max_depth` levels cannot hold the triangles in leaves of `max_leaf_size`.
    #[error("{triangles} triangles do not fit in {max_depth} levels of leaves of at most {max_leaf_size}")]
    DepthTooSmall {
        /// Triangles given.
        triangles: usize,
        /// The configured depth limit.
        max_depth: usize,
        /// The configured leaf size limit.
        max_leaf_size: u32,
    },
    /// `auto` kept a candidate it holds no trained tree for (a builder bug).
    #[error("auto kept candidate {candidate}, which it did not train")]
    AutoKeptUntrained {
        /// The candidate's position in the ladder's list.
        candidate: usize,
    },
    /// The flattened tree broke an invariant (a builder bug).
    #[error("the built tree is invalid: {0}")]
    Tree(#[from] BvhError),
}

/// A build setting out of range: the field, and the value it was given.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// `bins` (bins per axis) outside 2 ..= [`MAX_BINS`].
    #[error("bins is {0}, must be 2 to {MAX_BINS}")]
    Bins(usize),
    /// `max_leaf_size` outside 1 ..= [`MAX_LEAF_TRIANGLES`].
    #[error("max_leaf_size is {0}, must be 1 to {MAX_LEAF_TRIANGLES}")]
    MaxLeafSize(u32),
    /// `max_depth` outside 1 ..= [`MAX_DEPTH`].
    #[error("max_depth is {0}, must be 1 to {MAX_DEPTH}")]
    MaxDepth(usize),
    /// `traversal_cost` negative, NaN or infinite.
    #[error("traversal_cost is {0}, must be finite and non-negative")]
    TraversalCost(f32),
    /// `triangle_cost` negative, NaN or infinite.
    #[error("triangle_cost is {0}, must be finite and non-negative")]
    TriangleCost(f32),
    /// `sah_weight` (pseudo-rays of SAH prior) negative, NaN or infinite.
    #[error("sah_weight is {0}, must be finite and non-negative")]
    SahWeight(f64),
    /// `look_ahead.candidates` is 0.
    #[error("look_ahead.candidates is {0}, must be at least 1 (1 is the plain greedy choice)")]
    LookAheadCandidates(usize),
    /// `look_ahead.min_ray_share` outside `[0, 1]`.
    #[error("look_ahead.min_ray_share is {0}, must be in [0, 1]")]
    LookAheadMinRayShare(f64),
    /// One of `hit_exponents` outside `(0, 1]`.
    #[error("hit exponent {0} must be in (0, 1]")]
    HitExponent(f64),
    /// `hit_exponents` is empty.
    #[error("hit_exponents is empty: there is no hit exponent to build with")]
    NoHitExponent,
    /// A run that trains on one or more training sets was given none:
    /// `setting`, its list of training resolutions, is empty.
    #[error("{setting} is empty: at least one training resolution is needed")]
    NoTrainingSet {
        /// The setting that lists the training sets.
        setting: &'static str,
    },
}

/// Settings of one build that contradict each other
/// ([`SrdhConfig::check`](crate::srdh::SrdhConfig::check)).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigConflict {
    /// [`TopKernels::Both`](crate::srdh::TopKernels::Both) shapes a second
    /// tree with `lr` beside the one shaped with `all`; with the `lr`
    /// kernels there is no second.
    #[error("top kernels `both` shapes a second tree with the lr kernels beside the one shaped with all four; with kernels lr there is only one tree to shape (use kernels all, or top kernels same)")]
    TopKernelsWithLr,
    /// [`KernelAxes`](crate::srdh::KernelAxes) other than `split` (its name
    /// here, as [`KernelAxes::name`](crate::srdh::KernelAxes::name) spells
    /// it) moves the direction kernels to other axes; the `lr` kernels have
    /// none.
    #[error("kernel axes `{0}` prices front-to-back and back-to-front on other axes; kernels lr has neither (use kernels all, or kernel axes split)")]
    KernelAxesWithLr(&'static str),
    /// [`TwoLevelTops`](crate::srdh::TwoLevelTops) (its name here, as
    /// [`TwoLevelTops::name`](crate::srdh::TwoLevelTops::name) spells it)
    /// says which tops the two-level estimate shapes; with no two-level
    /// levels it shapes none.
    #[error("two-level tops `{0}` says which tops the two-level estimate shapes, but two-level levels is 0, so it shapes none (set the levels, or two-level tops below-one)")]
    TwoLevelTopsWithoutLevels(&'static str),
}

/// A triangle of an indexed mesh refers to a position the mesh does not
/// have.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("triangle {triangle} (0-based) refers to position {index}, and there are {positions}")]
pub struct IndexError {
    /// The triangle, in input order.
    pub triangle: usize,
    /// The index past the last position.
    pub index: u32,
    /// How many positions there are.
    pub positions: usize,
}
