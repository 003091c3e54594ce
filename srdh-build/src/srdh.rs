//! Stage 3: the greedy, top-down SRDH build (Feltman, Lee & Fatahalian,
//! "SRDH: Specializing BVH Construction and Traversal Order Using
//! Representative Shadow Ray Sets", HPG 2012).
//!
//! At each node, with its triangles and the representative rays that reach
//! it, every binned partition (the SAH's candidates) is priced under every
//! kernel of the kernel set, and the cheapest is kept. The paper's heuristic,
//! `Σ_r (1−κ̄(r)·H(R,r))·|L| + (1−κ(r)·H(L,r))·|R|`, estimates a child's
//! subtree by its triangle count, as the SAH does. The decisions made here,
//! each measured on every shared scene (the figures, and the alternatives
//! tried, are in docs/results.md: "The SRDH build's decisions" and the
//! sections after it):
//!
//! - **Which rays count at a node:** those that actually *visit* it. At the
//!   root, every ray that crosses its box; a child receives the rays the
//!   parent's kernel sends into it (a ray that hit in the first child never
//!   visits the second) and whose segment crosses the child's box.
//! - **Child terms are gated by the child's box** ([`CostModel::Gated`]): a
//!   visiting ray pays one box test per child visited, and the child's `|X|`
//!   only if its segment crosses the candidate child box. The formula
//!   verbatim ([`CostModel::Literal`]) charges `|X|` wherever a ray goes,
//!   which ignores spatial locality and loses to the SAH.
//! - **Rays that hit nothing** still count: they price the partition by which
//!   child boxes they cross, a ray-sampled SAH.
//! - **A ray that hits inside a child pays `|X|^p`**, not `|X|`: an any-hit
//!   ray stops at its hit, so the paper's price overprices the children that
//!   hold occluders. No exponent is best on every scene, so the build shapes
//!   one tree top per exponent of [`SrdhConfig::hit_exponents`] (0.9 and the
//!   paper's 1) and keeps the one whose training rays cost least, counted
//!   exactly ([`build_srdh_reported`]): that cost ranks the test rays' well,
//!   and the paper's top is what rescues the builds where the other goes
//!   wrong (armadillo at 16×16, crytek_sponza from an 8×8 pre-render).
//! - **Nodes few or no rays reach:** an SAH prior of `sah_weight`
//!   pseudo-rays, which cross the node, hit nothing, and cross a child with
//!   probability proportional to its surface area, is added to every price,
//!   so a node with few rays leans on the SAH. A node no ray reaches gets a
//!   plain SAH subtree with its parent's kernel (with the `all` kernels the
//!   re-choice then makes its nodes visit the nearer child first), copied from the stage-1
//!   tree wherever one of its nodes holds exactly a stage-1 subtree's
//!   triangles (see [`build_srdh`]); the stage-1 tree merely restricted to
//!   the node's triangles would cost no binning but builds worse trees.
//! - **Leaves** ([`LeafRule`]): a node that fits (`max_leaf_size`) becomes a
//!   leaf when the SAH says so; pricing the leaf by its rays instead loses
//!   9.8 points on cornell_box and gains at most 1.7 elsewhere. A leaf's triangles are stored
//!   most-hit first (among equals, the larger first).
//! - **Looking ahead where it is cheap** ([`LookAhead`]): at the topmost
//!   small nodes that many training rays visit, the cheapest candidates by
//!   the estimate are each built out and the subtree whose rays cost least,
//!   counted exactly, is kept. It never raises the training cost, and it is
//!   what makes cornell_box's build steady across training sets.
//! - **Looking deeper at the top** ([`SrdhConfig::two_level_levels`],
//!   [`TwoLevelTops`]): near the root, where a child holds much of the
//!   scene, its triangle count says little about what its rays will pay, so
//!   in the exponent-0.9 top the first three levels price the eight cheapest
//!   candidates again with each child at its own best split (on the parent's
//!   grid, so at about the cost of a one-level top). The paper's top keeps
//!   the paper's estimate, and the training rays choose between them.
//! - **Kernel axis** ([`KernelAxes`]): front-to-back and back-to-front are
//!   priced on the split axis, as the paper does; the bottom-up kernel
//!   re-choice that follows ([`crate::kernels::choose_kernels`]) may move
//!   them to any axis. Pricing them on every axis while shaping is an option:
//!   it helps where the rays part by their heading on another axis
//!   (sponza), at a second set of tops.
//! - **A restructured tree that does not pay** ([`Fallback`]): the greedy
//!   build prices by estimates, and on a large scene that few rays sample
//!   (the procedural city) its finished tree can cost its own training rays
//!   more than the SAH tree with kernels chosen from them; the stage then
//!   keeps that (`ordered`) tree, made alongside
//!   ([`crate::bake::srdh_stage`]). It never does on the shared scenes.
//!
//! Pricing all `bins − 1` splits × kernels on an axis takes one pass over the
//! node's rays plus `O(bins)`: each ray's contribution is a step function of
//! the split position, accumulated in difference arrays.

use crate::allhits::AllHits;
use crate::binning::{
    self, bounds_of, levels_needed, median_split, partition, prims_of, Bin, Binning, Bins, PairBins, Prim,
    PARALLEL_THRESHOLD,
};
use crate::earlier::EarlierTree;
/// The settings conflict, re-exported where it used to be defined.
pub use crate::error::ConfigConflict;
use crate::error::{BuildError, ConfigError};
use crate::sah::{self, SahConfig};
use crate::tree::{doubled_area, leaf_order, Aabb, BuildNode, Bvh};
use glam::Vec3A;
use rayon::prelude::*;
use srdh_core::{Axis, Kernel, PreparedRay, Ray, Triangle};
use std::ops::RangeInclusive;
use std::sync::atomic::{AtomicU32, Ordering};

/// The kernels a build may choose from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum KernelSet {
    /// Left-first and right-first: the paper found these enough, and they need
    /// no per-ray work at run time.
    Lr,
    /// All four kernels, adding front-to-back and back-to-front. The bottom-up
    /// kernel choice may have those two read the ray's direction on any of
    /// the three axes: the same run-time work, and a multi-light scene's rays
    /// often part by their heading on an axis other than the split's.
    All,
}

impl KernelSet {
    /// `"lr"` or `"all"`, as the command line spells it.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            KernelSet::Lr => "lr",
            KernelSet::All => "all",
        }
    }

    /// The kernels of the set.
    #[must_use]
    pub fn kernels(self) -> &'static [Kernel] {
        match self {
            KernelSet::Lr => &[Kernel::LeftFirst, Kernel::RightFirst],
            KernelSet::All => &Kernel::ALL,
        }
    }

    /// Every (kernel, kernel axis) the bottom-up choice offers a node whose
    /// kernel axis is now `axis`: left- and right-first keep it (they do not
    /// read it), the direction-dependent kernels may take any.
    pub fn orders(self, axis: Axis) -> impl Iterator<Item = (Kernel, Axis)> {
        const AXES: [Axis; 3] = [Axis::X, Axis::Y, Axis::Z];
        self.kernels().iter().flat_map(move |&kernel| {
            let axes = match kernel {
                Kernel::FrontToBack | Kernel::BackToFront => &AXES[..],
                Kernel::LeftFirst | Kernel::RightFirst => &AXES[axis.index()..=axis.index()],
            };
            axes.iter().map(move |&a| (kernel, a))
        })
    }
}

/// How a candidate child's cost for a ray is estimated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum CostModel {
    /// The paper's formula verbatim: every visiting ray charges `|X|`.
    Literal,
    /// A visiting ray pays a box test for the child, and `|X|` only when it
    /// crosses the child's box (`|X|^p`, `p` a hit exponent, when it also
    /// hits inside).
    Gated,
}

/// Parameters of the SRDH build.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SrdhConfig {
    /// Bins, costs, leaf size and depth limits (shared with the SAH build,
    /// whose partitions are the candidates here too).
    pub sah: SahConfig,
    /// Kernels to choose from at each node.
    pub kernels: KernelSet,
    /// How children are priced.
    pub cost_model: CostModel,
    /// Pseudo-rays of SAH prior added at every node.
    pub sah_weight: f64,
    /// With [`CostModel::Gated`], a ray that crosses a candidate child's box
    /// and hits one of its `n` triangles pays `n^p` (0 < p ≤ 1) instead of
    /// `n`: it stops at its hit. 1 is the paper's price. The build shapes
    /// a tree top per exponent (and per kernel-axes mode and estimate, see
    /// [`KernelAxes`] and [`TwoLevelTops`]) and keeps the one whose training
    /// rays cost least.
    pub hit_exponents: HitExponents,
    /// Which axis the build's front-to-back and back-to-front kernels read.
    pub kernel_axes: KernelAxes,
    /// When a node that fits in a leaf becomes one.
    pub leaf_rule: LeafRule,
    /// Where the greedy choice looks one level further.
    pub look_ahead: LookAhead,
    /// Where the two-level estimate chooses, in the tops [`TwoLevelTops`]
    /// says: at the nodes of the first this many levels (the root is level
    /// one) that do not look ahead, the [`TWO_LEVEL_CANDIDATES`] cheapest
    /// splits by the one-level estimate are priced again with each child at
    /// its own best split's price, and the cheapest by that kept; 0 shapes
    /// every top by the one-level estimate.
    pub two_level_levels: usize,
    /// Which tops the two-level estimate shapes.
    pub two_level_tops: TwoLevelTops,
    /// Which kernel sets shape a tree with [`KernelSet::All`]
    /// ([`crate::bake::srdh_stage`]).
    pub top_kernels: TopKernels,
    /// What [`crate::bake::srdh_stage`] keeps where the restructured tree
    /// costs the training rays more.
    pub fallback: Fallback,
}

/// What the SRDH stage keeps where its restructured tree costs the training
/// rays more than the SAH tree does with kernels chosen from them.
///
/// The greedy build prices each split by an estimate, and where the rays are
/// few against the scene's size (the procedural city: a few hundred rays, a
/// sun and a sky lighting a grid of buildings) the finished tree can cost its
/// own training rays more than the SAH tree with chosen kernels does: 3 of 24
/// cities of 50k–500k triangles at 16×16, where the test rays' cost falls
/// from +3.4% to −4.0%, +2.4% to −5.9% and −2.7% to −3.4% against the best
/// fixed SAH order (docs/results.md, "Where the SRDH build fails"). On the
/// shared scenes at 16×16 the restructured tree costs the training rays
/// 16–41% less (the demo's 4% less), and no build there from 4×4 to 32×32
/// kept the SAH tree.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Fallback {
    /// The SAH tree with kernels chosen from the rays (`ordered`), made
    /// alongside the SRDH tree, where the training rays find it cheaper.
    Ordered,
    /// The restructured tree always, as the paper builds.
    None,
}

/// The kernel sets an SRDH tree with [`KernelSet::All`] is shaped with.
///
/// The kernel re-choice on the finished tree reads the ray's direction on
/// any axis whichever set shaped it, so a tree shaped with `lr` may end the
/// cheaper one: with few rays at a node the richer set fits partitions to
/// the few rays' headings. On the shared scenes and the demo, over the
/// seven training sets of docs/results.md (12×12 to 20×20), 19 of the 56
/// builds kept the `lr`-shaped tree, 18 of them cheaper for the test rays
/// than the `all`-shaped one (by up to 4.54 tests per ray) and one dearer
/// (by 0.09).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum TopKernels {
    /// The tree is shaped with the kernels it is built for.
    Same,
    /// With the `all` kernels, a second tree is shaped with `lr` (its
    /// kernels then re-chosen from all four), and the tree whose training
    /// rays cost less after the re-choice kept, the first of equals being
    /// the one shaped with `all`: twice the SRDH stage's work.
    Both,
}

/// Which tree tops [`SrdhConfig::two_level_levels`] applies to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum TwoLevelTops {
    /// The tops whose hit exponent is below 1; the top of the paper's
    /// exponent keeps the paper's one-level estimate. So the paper's build is
    /// always a candidate, and the richer model is kept only where the
    /// training rays find it cheaper, at no extra top to shape.
    BelowOne,
    /// Every top.
    All,
    /// Every top twice, with the one-level and the two-level estimate: twice
    /// the tops to shape.
    Both,
}

impl TwoLevelTops {
    /// `below-one`, `all` or `both`, as the command line spells it.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            TwoLevelTops::BelowOne => "below-one",
            TwoLevelTops::All => "all",
            TwoLevelTops::Both => "both",
        }
    }

    /// Whether the top of `hit_exponent` is shaped by the one-level and by
    /// the two-level estimate (`false`, `true`), in the order that breaks
    /// ties; `levels` 0 shapes only one-level tops.
    fn estimates(self, hit_exponent: f64, levels: usize) -> &'static [bool] {
        match self {
            _ if levels == 0 => &[false],
            TwoLevelTops::BelowOne if hit_exponent < 1.0 => &[true],
            TwoLevelTops::BelowOne => &[false],
            TwoLevelTops::All => &[true],
            TwoLevelTops::Both => &[false, true],
        }
    }
}

/// Candidates [`SrdhConfig::two_level_levels`] prices again: on conference
/// the split that wins ranks third or fourth by the one-level estimate, and
/// four candidates miss it and cornell_box's better tree.
pub const TWO_LEVEL_CANDIDATES: usize = 8;

/// Where and how far the SRDH build looks past the one-level estimate: at
/// the topmost nodes of at most `max_triangles` triangles that at least a
/// `min_ray_share` of the training rays visit, the `candidates` cheapest
/// splits by the estimate are each built out greedily, and the subtree whose
/// training rays cost least, counted exactly, is kept. Such nodes are cheap
/// to build out and carry much of the training cost; a share rather than a
/// count keeps their number, and so the work, from growing with the ray set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LookAhead {
    /// Splits built out per node; 1 is the plain greedy choice.
    pub candidates: usize,
    /// Only at nodes of at most this many triangles.
    pub max_triangles: usize,
    /// Only at nodes at least this share of the training rays visit (0 to 1).
    pub min_ray_share: f64,
}

impl LookAhead {
    /// Eight candidates at nodes of at most 64 triangles that a quarter of
    /// the training rays visit.
    pub const DEFAULT: LookAhead = LookAhead {
        candidates: 8,
        max_triangles: 64,
        min_ray_share: 0.25,
    };

    /// Whether a node of `triangles` triangles that `rays` of `all_rays`
    /// training rays visit looks ahead.
    fn applies(&self, triangles: usize, rays: usize, all_rays: usize) -> bool {
        self.candidates > 1
            && triangles <= self.max_triangles
            && rays as f64 >= self.min_ray_share * all_rays as f64
    }
}

/// The hit prices an SRDH build tries: one to [`HitExponents::MAX`]
/// exponents, in order (the first wins ties).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HitExponents {
    values: [f64; HitExponents::MAX],
    len: usize,
}

impl HitExponents {
    /// Most exponents one build tries.
    pub const MAX: usize = 4;

    /// 0.9, then the paper's 1.
    pub const DEFAULT: HitExponents = HitExponents {
        values: [0.9, 1.0, 0.0, 0.0],
        len: 2,
    };

    /// The one exponent `value` (its range is checked by the build).
    #[must_use]
    pub const fn single(value: f64) -> HitExponents {
        HitExponents {
            values: [value, 0.0, 0.0, 0.0],
            len: 1,
        }
    }

    /// The exponents `values`, or `None` unless there are 1 to
    /// [`HitExponents::MAX`] of them (their range is checked by the build).
    #[must_use]
    pub fn new(values: &[f64]) -> Option<HitExponents> {
        if values.is_empty() || values.len() > HitExponents::MAX {
            return None;
        }
        let mut out = [0.0; HitExponents::MAX];
        out[..values.len()].copy_from_slice(values);
        Some(HitExponents {
            values: out,
            len: values.len(),
        })
    }

    /// The exponents, in order.
    #[must_use]
    pub fn as_slice(&self) -> &[f64] {
        &self.values[..self.len]
    }
}

impl std::fmt::Display for HitExponents {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (i, e) in self.as_slice().iter().enumerate() {
            if i > 0 {
                f.write_str(",")?;
            }
            write!(f, "{e}")?;
        }
        Ok(())
    }
}

/// Which axis the SRDH build's front-to-back and back-to-front kernels read
/// while it prices a node (the bottom-up kernel choice that follows may move
/// them to any axis in every case).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum KernelAxes {
    /// The split axis, as the paper does.
    Split,
    /// Any axis: each candidate split offers them on the axis whose
    /// direction sign orders the node's rays cheapest (the split's among
    /// equals). A richer model, which a small ray set can overfit.
    Any,
    /// Both: each top shaped both ways, and the one whose training rays cost
    /// least kept.
    Both,
}

impl KernelAxes {
    /// `split`, `any` or `both`, as the command line spells it.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            KernelAxes::Split => "split",
            KernelAxes::Any => "any",
            KernelAxes::Both => "both",
        }
    }

    /// The axis modes to shape tops for (`true`: any axis), given the kernel
    /// set and the training rays. Where the set has no direction kernels, or
    /// every ray heads into one octant (so the sign on every axis is the same
    /// for all of them), any axis prices exactly as the split axis does, and
    /// only that top is shaped.
    fn modes(self, kernels: KernelSet, rays: &[PreparedRay]) -> &'static [bool] {
        let one_octant = octant_set(rays.iter().filter(|r| r.is_traceable())).count_ones() <= 1;
        if kernels == KernelSet::Lr || one_octant {
            return &[false];
        }
        match self {
            KernelAxes::Split => &[false],
            KernelAxes::Any => &[true],
            KernelAxes::Both => &[false, true],
        }
    }
}

/// The octants (direction signs, [`PreparedRay::negative_bits`]) `rays` head
/// into, as a set of bits `1 << octant`.
fn octant_set<'r>(rays: impl IntoIterator<Item = &'r PreparedRay>) -> u32 {
    rays.into_iter()
        .fold(0, |set, ray| set | 1 << (ray.negative_bits() & 7))
}

/// The leaf criterion of the SRDH build.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum LeafRule {
    /// When the leaf's price for the node's rays is no more than the best
    /// split's.
    Rays,
    /// When the SAH says so (leaf cost no more than the best SAH split's).
    Sah,
}

impl SrdhConfig {
    /// The build the module docs describe: all four kernels, the gated
    /// model, 4 pseudo-rays of SAH prior, tops of hit exponents 0.9 and 1
    /// (the first three levels of the 0.9 top by the two-level estimate),
    /// the look-ahead, and the fallback to the `ordered` tree.
    pub const DEFAULT: SrdhConfig = SrdhConfig {
        sah: SahConfig::DEFAULT,
        kernels: KernelSet::All,
        cost_model: CostModel::Gated,
        sah_weight: 4.0,
        hit_exponents: HitExponents::DEFAULT,
        kernel_axes: KernelAxes::Split,
        leaf_rule: LeafRule::Sah,
        look_ahead: LookAhead::DEFAULT,
        two_level_levels: 3,
        two_level_tops: TwoLevelTops::BelowOne,
        top_kernels: TopKernels::Same,
        fallback: Fallback::Ordered,
    };

    /// This build with the kernel set `kernels`. The `lr` set has no
    /// direction kernels, so the options that shape with them
    /// ([`KernelAxes`], [`TopKernels`]) go back to their plain values:
    /// the build reads neither with `lr`, and [`SrdhConfig::check`] refuses
    /// a configuration that sets them for it.
    #[must_use]
    pub const fn with_kernels(self, kernels: KernelSet) -> SrdhConfig {
        match kernels {
            KernelSet::All => SrdhConfig { kernels, ..self },
            KernelSet::Lr => SrdhConfig {
                kernels,
                kernel_axes: KernelAxes::Split,
                top_kernels: TopKernels::Same,
                ..self
            },
        }
    }

    /// Refuse a configuration whose settings contradict each other: one
    /// the build would follow by ignoring a setting without a word.
    ///
    /// # Errors
    /// The first [`ConfigConflict`] found.
    pub fn check(&self) -> Result<(), ConfigConflict> {
        if self.kernels == KernelSet::Lr && self.top_kernels == TopKernels::Both {
            return Err(ConfigConflict::TopKernelsWithLr);
        }
        if self.kernels == KernelSet::Lr && self.kernel_axes != KernelAxes::Split {
            return Err(ConfigConflict::KernelAxesWithLr(self.kernel_axes.name()));
        }
        if self.two_level_levels == 0 && self.two_level_tops != TwoLevelTops::BelowOne {
            return Err(ConfigConflict::TwoLevelTopsWithoutLevels(self.two_level_tops.name()));
        }
        Ok(())
    }

    /// Refuse a setting of the SRDH build's own out of its range (the
    /// SAH settings are checked with the input).
    fn check_values(&self) -> Result<(), ConfigError> {
        if !(self.sah_weight.is_finite() && self.sah_weight >= 0.0) {
            return Err(ConfigError::SahWeight(self.sah_weight));
        }
        if self.look_ahead.candidates == 0 {
            return Err(ConfigError::LookAheadCandidates(self.look_ahead.candidates));
        }
        let share = self.look_ahead.min_ray_share;
        if !(0.0..=1.0).contains(&share) {
            return Err(ConfigError::LookAheadMinRayShare(share));
        }
        if let Some(&bad) = self.hit_exponents.as_slice().iter().find(|&&e| !(e > 0.0 && e <= 1.0)) {
            return Err(ConfigError::HitExponent(bad));
        }
        Ok(())
    }
}

impl Default for SrdhConfig {
    /// [`SrdhConfig::DEFAULT`].
    fn default() -> Self {
        SrdhConfig::DEFAULT
    }
}

/// Children of fewer triangles than this take their hit price from a table.
const HIT_PRICES: usize = 4096;

struct Context<'a> {
    config: &'a SrdhConfig,
    /// This candidate's hit price exponent.
    hit_exponent: f64,
    /// `n^hit_exponent` for `n` below [`HIT_PRICES`], where most children's
    /// counts fall (`powf` was 2% of the SRDH stage's instructions).
    hit_prices: Vec<f64>,
    /// Whether this candidate's direction-dependent kernels may read any axis.
    any_axis: bool,
    /// The levels whose nodes this top chooses by the two-level estimate
    /// (0 for none).
    two_level_levels: usize,
    rays: &'a [PreparedRay],
    hits: &'a AllHits,
    /// The input triangles (their areas order a leaf's triangles the rays do
    /// not tell apart).
    triangles: &'a [Triangle],
    /// Input triangle → its current index in the primitive array. Each subtree
    /// writes only its own triangles' entries, which always stay inside the
    /// subtree's range, so readers elsewhere can tell "not mine" regardless of
    /// timing.
    position: Vec<AtomicU32>,
}

impl Context<'_> {
    fn position(&self, triangle: u32) -> usize {
        self.position[triangle as usize].load(Ordering::Relaxed) as usize
    }

    fn record_positions(&self, prims: &[Prim], start: u32) {
        for (i, p) in prims.iter().enumerate() {
            self.position[p.index as usize].store(start + i as u32, Ordering::Relaxed);
        }
    }
}

/// Build an SRDH tree over `triangles` for the representative `rays`, whose
/// every hit `hits` records (stage 2, [`AllHits::trace`]) in `sah_tree`, the
/// stage-1 SAH tree of `triangles` built with `config.sah`.
///
/// A subtree no training ray reaches is an SAH build of its triangles;
/// where one of its nodes holds exactly the triangles of a `sah_tree`
/// subtree, that subtree is copied instead of built again (the same tree up
/// to the order within leaves: the binned SAH build of a set of triangles
/// depends only on the set). On the shared scenes the copies hold 80–98% of
/// the triangles, mostly in small subtrees near the leaves, where a build
/// spends most per triangle; the SRDH stage fell from 183 to 116 ms on
/// conference and by 1–8% on the other five timed scenes (docs/results.md,
/// the paper's claims: `srdh bench … --passes 0 --no-perfect`, each run
/// alternated with the build before). Whatever tree is
/// passed the result is valid: a subtree is copied only where its leaves'
/// boxes are exactly those of the triangles they would hold (not from a tree
/// of other triangles) and it fits `config.sah`'s depth and leaf limits (a
/// tree built with other bins then lends its own, different subtrees).
///
/// Deterministic on any number of threads.
///
/// # Errors
/// What [`sah::build_sah`] rejects, and a `hits` that is not of `rays` or
/// was traced through another number of triangles.
pub fn build_srdh(
    triangles: &[Triangle],
    sah_tree: &Bvh,
    rays: &[Ray],
    hits: &AllHits,
    config: &SrdhConfig,
) -> Result<Bvh, BuildError> {
    build_srdh_reported(triangles, sah_tree, rays, hits, config).map(|(bvh, _)| bvh)
}

/// How one tree top was shaped (see [`build_srdh_reported`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TopVariant {
    /// Its hit price exponent, one of [`SrdhConfig::hit_exponents`].
    pub hit_exponent: f64,
    /// Whether its front-to-back and back-to-front kernels were priced on
    /// any axis (see [`KernelAxes`]).
    pub any_axis: bool,
    /// Whether its first [`SrdhConfig::two_level_levels`] levels were chosen
    /// by the two-level estimate.
    pub two_level: bool,
}

/// `0.9 two-level`, `1 any-axis`: the hit exponent, then how the top
/// differs from the paper's (split-axis kernels, one-level estimate).
impl std::fmt::Display for TopVariant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.hit_exponent)?;
        if self.any_axis {
            write!(f, " any-axis")?;
        }
        if self.two_level {
            write!(f, " two-level")?;
        }
        Ok(())
    }
}

/// Which tree top an SRDH build kept, and of which.
#[derive(Clone, Debug, PartialEq)]
pub struct TopChoice {
    /// The top kept: the first of the cheapest in `shaped`.
    pub kept: TopVariant,
    /// Every top shaped, with the box and triangle tests of the training
    /// rays on it (the SRDH paper's `C(root, r)` summed, under the build's
    /// kernels), in the order that breaks ties: by exponent, then split axis
    /// before any axis, then the one-level estimate before the two-level one.
    pub shaped: Vec<(TopVariant, f64)>,
    /// The kernel set the kept tree was shaped with.
    pub shaped_with: KernelSet,
    /// With [`TopKernels::Both`], each kernel set's tree and the box and
    /// triangle tests of the training rays on it after the kernel re-choice
    /// (`all` first); empty otherwise.
    pub by_kernel_set: Vec<(KernelSet, f64)>,
    /// The box and triangle tests of the training rays on the finished
    /// tree and on the SAH tree with kernels chosen from them, when
    /// [`crate::bake::srdh_stage`] weighed the two.
    pub against_sah_tree: Option<(f64, f64)>,
    /// Whether the stage kept the SAH tree, the cheaper for the training
    /// rays; the tops above were then shaped and not kept.
    pub kept_sah_tree: bool,
}

impl TopChoice {
    /// `"any"` when the kept top's direction kernels were priced on any
    /// axis, else `"split"`.
    #[must_use]
    pub fn kernel_axes_name(&self) -> &'static str {
        if self.kept.any_axis {
            "any"
        } else {
            "split"
        }
    }

    /// `"two-level"` when the kept top's first levels were chosen by the
    /// two-level estimate, else `"one-level"`.
    #[must_use]
    pub fn estimate_name(&self) -> &'static str {
        if self.kept.two_level {
            "two-level"
        } else {
            "one-level"
        }
    }

    /// Whether tops were shaped with direction kernels on any axis as well as
    /// on the split axis, so the choice was between the two.
    #[must_use]
    pub fn chose_between_axes(&self) -> bool {
        self.chose_between(|v| v.any_axis)
    }

    /// Whether tops were shaped with the two-level estimate as well as
    /// without it.
    #[must_use]
    pub fn chose_between_estimates(&self) -> bool {
        self.chose_between(|v| v.two_level)
    }

    fn chose_between(&self, property: impl Fn(&TopVariant) -> bool) -> bool {
        let with = self.shaped.iter().filter(|(v, _)| property(v)).count();
        with > 0 && with < self.shaped.len()
    }

    /// The training rays' cost on the top shaped so, if one was.
    #[must_use]
    pub fn cost_of(&self, variant: TopVariant) -> Option<f64> {
        self.shaped
            .iter()
            .find(|(v, _)| *v == variant)
            .map(|&(_, cost)| cost)
    }
}

/// [`build_srdh`], also saying which tree top it kept.
///
/// For each [`TopVariant`] (hit exponent × kernel-axes mode × estimate, as
/// the configuration asks) the rays shape a tree *top*: every node some training
/// ray visits, with the subtrees no ray visits left as placeholders, whose
/// cost for the training rays is known without building them (none visits
/// them). The top whose training rays cost least wins, and only its
/// placeholders get their SAH subtrees. The tops are shaped in parallel; a
/// second exponent added 0.00–0.34× the time of an SAH build to the stage
/// on six of the shared scenes (cornell_box's 36 triangles are all fixed
/// cost), not a second build.
///
/// # Errors
/// What [`build_srdh`] rejects.
pub fn build_srdh_reported(
    triangles: &[Triangle],
    sah_tree: &Bvh,
    rays: &[Ray],
    hits: &AllHits,
    config: &SrdhConfig,
) -> Result<(Bvh, TopChoice), BuildError> {
    config.check()?;
    if hits.ray_count() != rays.len() {
        return Err(BuildError::HitsOfOtherRays {
            recorded: hits.ray_count(),
            rays: rays.len(),
        });
    }
    if hits.triangle_count() != triangles.len() {
        return Err(BuildError::HitsOfOtherScene {
            traced: hits.triangle_count(),
            triangles: triangles.len(),
        });
    }
    config.check_values()?;
    config.sah.check_input(triangles)?;
    let mut prims = prims_of(triangles);
    let earlier = EarlierTree::new(sah_tree, &mut prims);
    let prepared: Vec<PreparedRay> = rays.par_iter().map(PreparedRay::new).collect();
    let exponents = config.hit_exponents.as_slice();
    let axis_modes = config.kernel_axes.modes(config.kernels, &prepared);
    // In the order that breaks ties.
    let variants: Vec<TopVariant> = exponents
        .iter()
        .flat_map(|&hit_exponent| {
            let estimates = config
                .two_level_tops
                .estimates(hit_exponent, config.two_level_levels);
            axis_modes.iter().flat_map(move |&any_axis| {
                estimates.iter().map(move |&two_level| TopVariant {
                    hit_exponent,
                    any_axis,
                    two_level,
                })
            })
        })
        .collect();
    // Each top reorders its own copy of the primitives; the last takes the
    // original.
    let mut copies: Vec<Vec<Prim>> = (1..variants.len()).map(|_| prims.clone()).collect();
    copies.push(prims);
    let tops: Vec<Top> = copies
        .into_par_iter()
        .zip(&variants)
        .map(|(prims, variant)| build_top(config, variant, &prepared, hits, triangles, prims))
        .collect();
    let shaped: Vec<(TopVariant, f64)> = variants
        .iter()
        .zip(&tops)
        .map(|(&variant, top)| (variant, top.training_cost))
        .collect();
    // The cheapest, the first of equals; `HitExponents` is never empty.
    let Some((mut top, &kept)) = tops.into_iter().zip(&variants).reduce(|best, next| {
        if next.0.training_cost < best.0.training_cost {
            next
        } else {
            best
        }
    }) else {
        return Err(ConfigError::NoHitExponent.into());
    };
    let choice = TopChoice {
        kept,
        shaped,
        shaped_with: config.kernels,
        by_kernel_set: Vec::new(),
        against_sah_tree: None,
        kept_sah_tree: false,
    };
    let root = top
        .root
        .take()
        .map(|root| complete(root, &mut top.prims, top.unreached, config, earlier.as_ref()));
    let order = top.prims.iter().map(|p| p.index).collect();
    // Neither is read again: freed before the flat tree is made, the peak
    // of the build (the build tree and the flat one at once).
    drop(earlier);
    drop(top.prims);
    Ok((Bvh::from_build_tree(root.as_ref(), triangles, order)?, choice))
}

/// One candidate's tree top (see [`build_srdh_reported`]).
struct Top {
    root: Option<BuildNode>,
    /// The primitives in this top's order.
    prims: Vec<Prim>,
    /// The placeholder leaves, to be replaced by SAH subtrees.
    unreached: Vec<Unreached>,
    /// `Σ_r C(root, r)` over the training rays.
    training_cost: f64,
}

/// A subtree no training ray visits: triangles `start .. start + count` at
/// `level`, to be built by the SAH with the parent's kernel.
struct Unreached {
    start: u32,
    count: u32,
    level: usize,
    kernel: Kernel,
}

/// A subtree of a top, with the cost of the rays that entered it (past its
/// box test).
struct Shaped {
    node: BuildNode,
    cost_inside: f64,
    unreached: Vec<Unreached>,
}

fn build_top(
    config: &SrdhConfig,
    variant: &TopVariant,
    rays: &[PreparedRay],
    hits: &AllHits,
    triangles: &[Triangle],
    mut prims: Vec<Prim>,
) -> Top {
    let ctx = Context {
        config,
        hit_exponent: variant.hit_exponent,
        // Exponent 1 prices a child by its count, with no table.
        hit_prices: if variant.hit_exponent == 1.0 {
            Vec::new()
        } else {
            (0..HIT_PRICES.min(prims.len() + 1))
                .map(|n| (n as f64).powf(variant.hit_exponent))
                .collect()
        },
        any_axis: variant.any_axis,
        two_level_levels: if variant.two_level {
            config.two_level_levels
        } else {
            0
        },
        rays,
        hits,
        triangles,
        position: (0..prims.len() as u32).map(AtomicU32::new).collect(),
    };
    if prims.is_empty() {
        return Top {
            root: None,
            prims,
            unreached: Vec::new(),
            training_cost: 0.0,
        };
    }
    let geometry = bounds_of(&prims);
    let bounds = geometry.0;
    let root_rays: Vec<u32> = (0..rays.len() as u32)
        .filter(|&r| crosses(&rays[r as usize], &bounds))
        .collect();
    // Every traceable ray tests the root's box.
    let root_tests = rays.iter().filter(|r| r.is_traceable()).count() as f64;
    let shaped = build_node(
        &ctx,
        &mut prims,
        (0, geometry),
        1,
        root_rays,
        config.sah.kernel,
        true,
    );
    Top {
        root: Some(shaped.node),
        prims,
        unreached: shaped.unreached,
        training_cost: f64::from(config.sah.traversal_cost) * root_tests + shaped.cost_inside,
    }
}

/// Replace the placeholders of `root` by SAH subtrees over their triangles
/// (in parallel: their ranges of `prims` are disjoint).
fn complete(
    mut root: BuildNode,
    prims: &mut [Prim],
    mut unreached: Vec<Unreached>,
    config: &SrdhConfig,
    earlier: Option<&EarlierTree<'_>>,
) -> BuildNode {
    unreached.sort_by_key(|u| u.start);
    let mut slices = Vec::with_capacity(unreached.len());
    let mut rest = prims;
    let mut offset = 0u32;
    for u in &unreached {
        let (_, tail) = rest.split_at_mut((u.start - offset) as usize);
        let (mine, tail) = tail.split_at_mut(u.count as usize);
        slices.push((u, mine));
        rest = tail;
        offset = u.start + u.count;
    }
    let mut built: Vec<(u32, Option<BuildNode>)> = slices
        .into_par_iter()
        .map(|(u, slice)| {
            let sah_config = SahConfig {
                kernel: u.kernel,
                ..config.sah
            };
            (
                u.start,
                Some(sah::build_subtree(slice, u.start, u.level, &sah_config, earlier)),
            )
        })
        .collect();
    substitute(&mut root, &mut built);
    root
}

/// Put each built subtree of `built` (sorted by start) where the placeholder
/// leaf with its start is.
fn substitute(node: &mut BuildNode, built: &mut [(u32, Option<BuildNode>)]) {
    match node {
        BuildNode::Leaf { start, .. } => {
            if let Ok(i) = built.binary_search_by_key(start, |(s, _)| *s) {
                if let Some(subtree) = built[i].1.take() {
                    *node = subtree;
                }
            }
        }
        BuildNode::Inner { children, .. } => {
            let [left, right] = &mut **children;
            substitute(left, built);
            substitute(right, built);
        }
    }
}

fn crosses(ray: &PreparedRay, b: &Aabb) -> bool {
    b.min.cmple(b.max).all() && ray.hits_box(&b.min.to_array(), &b.max.to_array())
}

/// The cheapest candidate found at a node.
#[derive(Clone, Copy, Debug)]
struct Choice {
    binning: Binning,
    last_left_bin: usize,
    kernel: Kernel,
    /// The axis whose direction sign the kernel reads.
    kernel_axis: Axis,
    cost: f64,
}

/// At one split position `i` (left = bins `..=i`), summed over rays:
/// `a` left visits, `b` left visits that cross the left box, `c` right visits,
/// `d` right visits that cross the right box.
#[derive(Clone, Copy, Default)]
struct Tally {
    a: f64,
    b: f64,
    c: f64,
    d: f64,
    /// Of `b`, the rays that hit a triangle of the left child.
    e: f64,
    /// Of `d`, the rays that hit a triangle of the right child.
    f: f64,
}

impl Tally {
    fn plus(self, o: Tally) -> Tally {
        Tally {
            a: self.a + o.a,
            b: self.b + o.b,
            c: self.c + o.c,
            d: self.d + o.d,
            e: self.e + o.e,
            f: self.f + o.f,
        }
    }
}

/// A [`Tally`] per split position, stored as a difference array until
/// [`Steps::integrate`] (one allocation per kernel and ray direction: a
/// node prices up to 256 bins on three axes, and most nodes have few rays).
#[derive(Clone, Default)]
struct Steps {
    rows: Vec<Tally>,
}

impl Steps {
    /// Zero, for `splits` split positions.
    fn reset(&mut self, splits: usize) {
        self.rows.clear();
        self.rows.resize(splits + 1, Tally::default());
    }

    /// Add 1 to `field` on `lo..hi` (clamped to the split range).
    fn add(&mut self, field: fn(&mut Tally) -> &mut f64, lo: usize, hi: usize) {
        let hi = hi.min(self.rows.len() - 1);
        if lo < hi {
            *field(&mut self.rows[lo]) += 1.0;
            *field(&mut self.rows[hi]) -= 1.0;
        }
    }

    fn integrate(&mut self) {
        let mut acc = Tally::default();
        for row in &mut self.rows {
            acc = acc.plus(*row);
            *row = acc;
        }
    }
}

/// Where one ray's step functions change, on one axis.
/// Positions index the node's priced splits, in order.
struct RaySplitFacts {
    /// First split whose left box the ray crosses (`splits` if none).
    first_left_cross: usize,
    /// One past the last split whose right box the ray crosses (0 if none).
    right_cross_end: usize,
    /// First split whose left side holds a triangle the ray hits
    /// (`usize::MAX` if none).
    first_left_hit: usize,
    /// The splits below this one hold a hit on their right side (0 if none).
    right_hit_end: usize,
}

/// The `keep` cheapest candidates, cheapest first (the first found of
/// equals first; a NaN cost, which no valid configuration makes, counts as
/// infinite).
struct Cheapest {
    keep: usize,
    choices: Vec<Choice>,
}

impl Cheapest {
    fn offer(&mut self, choice: Choice) {
        let key = |cost: f64| if cost.is_nan() { f64::INFINITY } else { cost };
        // Most candidates lose to a full shortlist's last: reject them at once.
        if self.choices.len() == self.keep
            && self
                .choices
                .last()
                .is_some_and(|last| key(last.cost) <= key(choice.cost))
        {
            return;
        }
        let at = self.choices.partition_point(|c| key(c.cost) <= key(choice.cost));
        if at < self.keep {
            self.choices.insert(at, choice);
            self.choices.truncate(self.keep);
        }
    }
}

/// The `keep` cheapest (split, kernel) candidates of the node, cheapest
/// first; empty when its centroids cannot be binned.
fn price_splits(
    ctx: &Context<'_>,
    prims: &[Prim],
    start: usize,
    rays: &[u32],
    (bounds, centroids): (&Aabb, &Aabb),
    keep: usize,
) -> Vec<Choice> {
    let Some(binnings) = Binning::per_axis(centroids, ctx.config.sah.bins) else {
        return Vec::new();
    };
    let bins = Bins::of(prims, &binnings);
    let rows = binnings.map(|b| b.map(|b| (b, bins.row(&b))));
    let members = Members {
        prims,
        start,
        side: None,
    };
    price_binned(ctx, &members, rays, bounds, &rows, keep)
}

/// The triangles a pricing covers: those at positions `start..` of
/// `prims`, or of them the ones whose bin on `side`'s binning falls in its
/// range (a child of a split not made yet, [`two_level_choice`]).
struct Members<'p> {
    prims: &'p [Prim],
    start: usize,
    side: Option<(Binning, RangeInclusive<usize>)>,
}

impl Members<'_> {
    /// The centroid of the triangle at position `p`, if it is a member.
    fn centroid(&self, p: usize) -> Option<Vec3A> {
        let c = self.prims.get(p.checked_sub(self.start)?)?.centroid();
        match &self.side {
            Some((binning, range)) if !range.contains(&binning.bin(c)) => None,
            _ => Some(c),
        }
    }
}

/// [`price_splits`] over `members`, binned in `rows` (their bins on each
/// binnable axis), within `bounds`.
fn price_binned(
    ctx: &Context<'_>,
    members: &Members<'_>,
    rays: &[u32],
    bounds: &Aabb,
    rows: &[Option<(Binning, &[Bin])>; 3],
    keep: usize,
) -> Vec<Choice> {
    let config = ctx.config;
    let (cb, cp) = (
        f64::from(config.sah.traversal_cost),
        f64::from(config.sah.triangle_cost),
    );
    let parent_area = f64::from(bounds.half_area()).max(f64::MIN_POSITIVE);
    let mut best = Cheapest {
        keep,
        choices: Vec::with_capacity(keep + 1),
    };
    // Per split position, refilled for each axis rather than allocated anew.
    let mut cut: Vec<usize> = Vec::new();
    let mut left_box: Vec<Aabb> = Vec::new();
    let mut left_count: Vec<u32> = Vec::new();
    let mut right_box: Vec<Aabb> = Vec::new();
    let mut hit_price: Vec<(f64, f64)> = Vec::new();
    let mut prior: Vec<f64> = Vec::new();
    let octants = octant_set(rays.iter().map(|&r| &ctx.rays[r as usize]));
    // Per axis, whether some rays head each way on it: where all head one
    // way, a direction kernel on it orders the node as left- or right-first.
    let both_ways = [0, 1, 2].map(|axis| {
        let negative = (0..8)
            .filter(|o| octants & (1 << o) != 0 && (o >> axis) & 1 != 0)
            .count();
        negative > 0 && negative < octants.count_ones() as usize
    });
    // Rays are tallied per group of headings: by their sign on the split
    // axis (groups 0 and 1, positive and negative), or, where direction
    // kernels may read any axis and the rays head into several octants, by
    // octant (each group then one octant, `group_octant`).
    let by_octant = ctx.any_axis && octants.count_ones() > 1;
    let mut group_octant = [0u32; 8];
    let groups = if by_octant {
        let mut n = 0;
        for o in (0..8).filter(|o| octants & (1 << o) != 0) {
            group_octant[n] = o;
            n += 1;
        }
        n
    } else {
        2
    };
    // Where each octant's rays are tallied (only read where `by_octant`).
    let mut group_of_octant = [0usize; 8];
    for (g, &o) in group_octant[..groups].iter().enumerate() {
        group_of_octant[o as usize] = g;
    }
    // [left-first, right-first] × group.
    let mut steps: [[Steps; 8]; 2] = Default::default();
    let Some(total) = rows
        .iter()
        .flatten()
        .next()
        .map(|(_, row)| row.iter().map(|b| b.count).sum::<u32>())
    else {
        return Vec::new();
    };
    for &(binning, row) in rows.iter().flatten() {
        // The splits priced, by the last bin of their left side. With a
        // shortlist of one, only those after a non-empty bin but the last: a
        // split after an empty bin is the one before it, every count the
        // same, and cannot displace it; outside these a side is empty. (Most
        // bins of a small node are empty.) A longer shortlist, the
        // look-ahead's, prices every position, equal ones included.
        cut.clear();
        if keep == 1 {
            let last = row.iter().rposition(|b| b.count > 0).unwrap_or(0);
            cut.extend((0..last).filter(|&b| row[b].count > 0));
        } else {
            cut.extend(0..row.len() - 1);
        }
        let splits = cut.len();
        // Split position of the first split whose left side holds `bin`.
        let position_of = |bin: usize| cut.partition_point(|&b| b < bin);
        // Left boxes grow and right boxes shrink with the split position.
        left_box.clear();
        left_count.clear();
        let mut acc = binning::EMPTY_BIN;
        let mut next = 0;
        for &last_left in &cut {
            while next <= last_left {
                acc.bounds = acc.bounds.union(row[next].bounds);
                acc.count += row[next].count;
                next += 1;
            }
            left_box.push(acc.bounds);
            left_count.push(acc.count);
        }
        right_box.clear();
        right_box.resize(splits, Aabb::EMPTY);
        let mut acc = binning::EMPTY_BIN;
        let mut next = row.len();
        for i in (0..splits).rev() {
            while next > cut[i] + 1 {
                next -= 1;
                acc.bounds = acc.bounds.union(row[next].bounds);
            }
            right_box[i] = acc.bounds;
        }
        for s in steps.iter_mut().flat_map(|kind| &mut kind[..groups]) {
            s.reset(splits);
        }
        let mut any_hit = false;
        for &r in rays {
            let ray = &ctx.rays[r as usize];
            let mut hit_bins: Option<(usize, usize)> = None;
            for &t in ctx.hits.hits(r as usize) {
                if let Some(centroid) = members.centroid(ctx.position(t)) {
                    let bin = binning.bin(centroid);
                    let (low, high) = hit_bins.get_or_insert((bin, bin));
                    *low = (*low).min(bin);
                    *high = (*high).max(bin);
                    any_hit = true;
                }
            }
            let facts = RaySplitFacts {
                first_left_cross: left_box.partition_point(|b| !crosses(ray, b)),
                right_cross_end: right_box.partition_point(|b| crosses(ray, b)),
                first_left_hit: hit_bins.map_or(usize::MAX, |(low, _)| position_of(low)),
                right_hit_end: hit_bins.map_or(0, |(_, high)| position_of(high)),
            };
            let group = if by_octant {
                group_of_octant[(ray.negative_bits() & 7) as usize]
            } else {
                ((ray.negative_bits() >> binning.axis) & 1) as usize
            };
            let [lf, rf] = &mut steps;
            let (lf, rf) = (&mut lf[group], &mut rf[group]);
            let f = &facts;
            // Left first: the left child is always visited; the right one
            // unless the left held a hit (i >= first_left_hit).
            lf.add(|t| &mut t.a, 0, splits);
            lf.add(|t| &mut t.b, f.first_left_cross, splits);
            lf.add(|t| &mut t.c, 0, f.first_left_hit);
            lf.add(|t| &mut t.d, 0, f.first_left_hit.min(f.right_cross_end));
            // The right child holds a hit below `right_hit_end`, the left
            // one from `first_left_hit` on.
            lf.add(|t| &mut t.e, f.first_left_cross.max(f.first_left_hit), splits);
            lf.add(
                |t| &mut t.f,
                0,
                f.first_left_hit.min(f.right_cross_end).min(f.right_hit_end),
            );
            // Right first: the mirror image; the left child is visited once
            // the right one holds no hit.
            let left_visited_from = f.right_hit_end;
            rf.add(|t| &mut t.c, 0, splits);
            rf.add(|t| &mut t.d, 0, f.right_cross_end);
            rf.add(|t| &mut t.a, left_visited_from, splits);
            rf.add(|t| &mut t.b, left_visited_from.max(f.first_left_cross), splits);
            rf.add(|t| &mut t.f, 0, f.right_cross_end.min(f.right_hit_end));
            rf.add(
                |t| &mut t.e,
                left_visited_from.max(f.first_left_cross).max(f.first_left_hit),
                splits,
            );
        }
        for s in steps.iter_mut().flat_map(|kind| &mut kind[..groups]) {
            s.integrate();
        }
        let split_axis = Axis::from_index(binning.axis).unwrap_or(Axis::X);
        // What a ray that hits inside each candidate child pays for it (only
        // read where one does; `powf` was a tenth of the build's time).
        let price = |n: u32| {
            if ctx.hit_exponent == 1.0 {
                f64::from(n)
            } else {
                ctx.hit_prices
                    .get(n as usize)
                    .copied()
                    .unwrap_or_else(|| f64::from(n).powf(ctx.hit_exponent))
            }
        };
        hit_price.clear();
        hit_price.extend((0..splits).map(|i| {
            if any_hit {
                (price(left_count[i]), price(total - left_count[i]))
            } else {
                (0.0, 0.0)
            }
        }));
        // The SAH prior of each split, the same for every kernel.
        prior.clear();
        prior.extend((0..splits).map(|i| {
            let (nl, nr) = (f64::from(left_count[i]), f64::from(total - left_count[i]));
            let sah_cost = 2.0 * cb
                + cp * (nl * f64::from(left_box[i].half_area()) + nr * f64::from(right_box[i].half_area()))
                    / parent_area;
            config.sah_weight * sah_cost
        }));
        for &kernel in config.kernels.kernels() {
            let direction = matches!(kernel, Kernel::FrontToBack | Kernel::BackToFront);
            // The axes the kernel is priced on: the split's, first (it wins
            // ties), and with `by_octant` the others for direction kernels.
            // Where every ray heads one way on an axis, a direction kernel on
            // it orders the node as left- or right-first, offered before it,
            // does: it prices exactly the same and cannot displace them from
            // a shortlist of one.
            let mut axes = [split_axis; 3];
            let mut n_axes = 0;
            let others = [Axis::X, Axis::Y, Axis::Z]
                .into_iter()
                .filter(|&a| a != split_axis);
            for axis in std::iter::once(split_axis).chain(others) {
                let wanted = axis == split_axis || (direction && by_octant);
                let differs = !direction || both_ways[axis.index()] || (keep > 1 && axis == split_axis);
                if wanted && differs {
                    axes[n_axes] = axis;
                    n_axes += 1;
                }
            }
            if n_axes == 0 {
                continue;
            }
            // Per axis, the tally each group takes: [left-first, right-first].
            let picks = axes.map(|axis| {
                let mut kinds = [0usize; 8];
                for (g, kind) in kinds[..groups].iter_mut().enumerate() {
                    let negative = if by_octant {
                        (group_octant[g] >> axis.index()) & 1 != 0
                    } else {
                        g == 1
                    };
                    *kind = usize::from(kernel.right_first(negative));
                }
                kinds
            });
            for i in 0..splits {
                let (nl, nr) = (f64::from(left_count[i]), f64::from(total - left_count[i]));
                if nl == 0.0 || nr == 0.0 {
                    continue;
                }
                let rays_cost = |kinds: &[usize; 8]| {
                    let s = if by_octant {
                        kinds[..groups]
                            .iter()
                            .enumerate()
                            .fold(Tally::default(), |s, (g, &kind)| s.plus(steps[kind][g].rows[i]))
                    } else {
                        steps[kinds[0]][0].rows[i].plus(steps[kinds[1]][1].rows[i])
                    };
                    match config.cost_model {
                        CostModel::Gated => {
                            // The hitting rays are a subset of the crossing ones.
                            debug_assert!(s.e <= s.b && s.f <= s.d, "split {i}");
                            let (hl, hr) = hit_price[i];
                            cb * (s.a + s.c)
                                + cp * (nl * (s.b - s.e) + hl * s.e + nr * (s.d - s.f) + hr * s.f)
                        }
                        CostModel::Literal => cp * (nl * s.a + nr * s.c),
                    }
                };
                // The kernel on its cheapest axis (the first of equals).
                let (mut kernel_axis, mut cost) = (axes[0], rays_cost(&picks[0]));
                for (&axis, kinds) in axes[1..n_axes].iter().zip(&picks[1..]) {
                    let c = rays_cost(kinds);
                    if c < cost {
                        (kernel_axis, cost) = (axis, c);
                    }
                }
                best.offer(Choice {
                    binning,
                    last_left_bin: cut[i],
                    kernel,
                    kernel_axis,
                    cost: cost + prior[i],
                });
            }
        }
    }
    best.choices
}

/// Sort a would-be leaf's triangles most-hit first (by the node's rays; among
/// equals the larger first, as [`Bvh::order_leaves_by_hits`] does) and
/// price it: the triangle tests its rays would make, times `c_p` (without
/// the SAH prior; see [`leaf_prior`]).
fn price_leaf(ctx: &Context<'_>, prims: &mut [Prim], start: usize, rays: &[u32]) -> f64 {
    let end = start + prims.len();
    let mut frequency = vec![0u32; prims.len()];
    for &r in rays {
        for &t in ctx.hits.hits(r as usize) {
            let p = ctx.position(t);
            if (start..end).contains(&p) {
                frequency[p - start] += 1;
            }
        }
    }
    let mut keyed: Vec<((u32, f32), Prim)> = frequency
        .into_iter()
        .zip(prims.iter())
        .map(|(f, p)| ((f, doubled_area(&ctx.triangles[p.index as usize])), *p))
        .collect();
    keyed.sort_by(|(ka, a), (kb, b)| leaf_order(*ka, *kb).then(a.index.cmp(&b.index)));
    for (slot, (_, p)) in prims.iter_mut().zip(keyed) {
        *slot = p;
    }
    ctx.record_positions(prims, start as u32);
    let cp = f64::from(ctx.config.sah.triangle_cost);
    let n = prims.len();
    let tests: usize = rays
        .iter()
        .map(|&r| {
            ctx.hits
                .hits(r as usize)
                .iter()
                .map(|&t| ctx.position(t))
                .filter(|p| (start..end).contains(p))
                .map(|p| p - start + 1)
                .min()
                .unwrap_or(n)
        })
        .sum();
    cp * tests as f64
}

/// The SAH prior's share of a leaf's price, on the scale of a split's
/// [`Choice::cost`].
fn leaf_prior(ctx: &Context<'_>, n: usize) -> f64 {
    ctx.config.sah_weight * f64::from(ctx.config.sah.triangle_cost) * n as f64
}

/// Split `rays` (visiting and crossing the parent) into the rays that visit
/// and cross each child under `kernel`; also how many visit each child
/// (test its box), crossing it or not. `side_of`: the child (0 left, 1
/// right) of the triangle at a position, `None` outside the parent.
fn route_rays(
    ctx: &Context<'_>,
    rays: &[u32],
    side_of: impl Fn(usize) -> Option<usize>,
    boxes: [&Aabb; 2],
    axis: Axis,
    kernel: Kernel,
) -> ([Vec<u32>; 2], [usize; 2]) {
    let mut out = [Vec::new(), Vec::new()];
    let mut box_tests = [0, 0];
    for &r in rays {
        let ray = &ctx.rays[r as usize];
        let (mut hit_left, mut hit_right) = (false, false);
        for &t in ctx.hits.hits(r as usize) {
            match side_of(ctx.position(t)) {
                Some(0) => hit_left = true,
                Some(_) => hit_right = true,
                None => {}
            }
        }
        let right_first = kernel.right_first((ray.negative_bits() >> axis.index()) & 1 != 0);
        // A child is skipped when the other one goes first and holds a hit.
        let skip_left = right_first && hit_right;
        let skip_right = !right_first && hit_left;
        let visits = [!skip_left, !skip_right];
        for side in 0..2 {
            if visits[side] {
                box_tests[side] += 1;
                if crosses(ray, boxes[side]) {
                    out[side].push(r);
                }
            }
        }
    }
    (out, box_tests)
}

fn leaf(prims: &[Prim], start: u32, bounds: Aabb) -> BuildNode {
    BuildNode::Leaf {
        bounds,
        start,
        count: prims.len() as u32,
    }
}

/// Shape the subtree over `prims` (positions `start..`, their bounds and
/// centroid bounds `(bounds, centroids)`) for `rays`, the training rays that
/// visit it and cross its box. `look_ahead`: whether this subtree's nodes
/// may look ahead (not below a node that did).
fn build_node(
    ctx: &Context<'_>,
    prims: &mut [Prim],
    (start, (bounds, centroids)): (u32, (Aabb, Aabb)),
    level: usize,
    rays: Vec<u32>,
    inherited: Kernel,
    look_ahead: bool,
) -> Shaped {
    let config = &ctx.config.sah;
    let n = prims.len();
    let leaf_of = |cost_inside: f64, prims: &[Prim]| Shaped {
        node: leaf(prims, start, bounds),
        cost_inside,
        unreached: Vec::new(),
    };
    if rays.is_empty() {
        // No representative ray reaches this subtree: the SAH is all we know,
        // and it is built only if this top wins.
        return Shaped {
            node: leaf(prims, start, bounds),
            cost_inside: 0.0,
            unreached: vec![Unreached {
                start,
                count: n as u32,
                level,
                kernel: inherited,
            }],
        };
    }
    let fits = n <= config.max_leaf_size as usize;
    if n == 1 || level >= config.max_depth {
        let tests = price_leaf(ctx, prims, start as usize, &rays);
        return leaf_of(tests, prims);
    }
    // The same depth guarantee as the SAH build: with no slack left, halve.
    let balanced = levels_needed(n, config.max_leaf_size) >= config.max_depth - level;
    let looks_here = look_ahead && ctx.config.look_ahead.applies(n, rays.len(), ctx.rays.len());
    // Where the look-ahead counts exactly, no estimate is needed.
    if !balanced && !fits && !looks_here && level <= ctx.two_level_levels {
        if let Some(chosen) = two_level_choice(ctx, prims, start, &rays, (&bounds, &centroids)) {
            return split(ctx, prims, (start, bounds), level, &rays, chosen, look_ahead);
        }
    }
    let candidates = if balanced {
        Vec::new()
    } else {
        let keep = if looks_here {
            ctx.config.look_ahead.candidates
        } else {
            1
        };
        price_splits(ctx, prims, start as usize, &rays, (&bounds, &centroids), keep)
    };
    let chosen = match candidates.first().copied() {
        Some(choice) => {
            if fits {
                let tests = price_leaf(ctx, prims, start as usize, &rays);
                let by_rays = tests + leaf_prior(ctx, n) <= choice.cost;
                let by_sah = || {
                    binning::best_split(prims, &bounds, &centroids, &config.split_search())
                        .is_none_or(|split| config.triangle_cost * n as f32 <= split.cost)
                };
                let leaf_is_cheaper = match ctx.config.leaf_rule {
                    LeafRule::Rays => by_rays,
                    LeafRule::Sah => by_sah(),
                };
                if leaf_is_cheaper {
                    return leaf_of(tests, prims);
                }
            }
            if let [first, others @ ..] = &candidates[..] {
                if !others.is_empty() {
                    return cheapest_built(ctx, prims, (start, bounds), level, &rays, (first, others));
                }
            }
            choice.apply(prims)
        }
        None if fits => {
            let tests = price_leaf(ctx, prims, start as usize, &rays);
            return leaf_of(tests, prims);
        }
        None => {
            let (mid, axis) = median_split(prims, &centroids);
            Split {
                mid,
                axis,
                kernel: inherited,
            }
        }
    };
    split(ctx, prims, (start, bounds), level, &rays, chosen, look_ahead)
}

/// Of the node's [`TWO_LEVEL_CANDIDATES`] cheapest splits by the one-level
/// estimate, the one that is cheapest when each child is priced at its own
/// best split (its box tests for the visiting rays, plus that split's
/// price), with `prims` partitioned by it; `None` when there are fewer than
/// two to choose from. The one-level estimate prices a child by its triangle
/// count; at the top of the tree, where a child is large and its own split
/// decides what the rays pay, that misjudges (see [`SrdhConfig::two_level_levels`]).
///
/// A child's splits are priced on the node's grid ([`NodeGrid`]), not on a
/// grid of its own: at a large node, pricing sixteen children then costs no
/// pass over their triangles.
fn two_level_choice(
    ctx: &Context<'_>,
    prims: &mut [Prim],
    start: u32,
    rays: &[u32],
    (bounds, centroids): (&Aabb, &Aabb),
) -> Option<Split> {
    let binnings = Binning::per_axis(centroids, ctx.config.sah.bins)?;
    let grid = NodeGrid::new(prims, binnings, ctx.config.sah.bins);
    let node_rows = grid.rows(None);
    let node = Members {
        prims,
        start: start as usize,
        side: None,
    };
    let candidates = price_binned(
        ctx,
        &node,
        rays,
        bounds,
        &borrowed(&node_rows),
        TWO_LEVEL_CANDIDATES,
    );
    if candidates.len() < 2 {
        return None;
    }
    let cb = f64::from(ctx.config.sah.traversal_cost);
    let cp = f64::from(ctx.config.sah.triangle_cost);
    let mut best: Option<(f64, &Choice)> = None;
    for candidate in &candidates {
        let split_binning = candidate.binning;
        let sides = [
            0..=candidate.last_left_bin,
            candidate.last_left_bin + 1..=split_binning.bins - 1,
        ];
        let child_rows = sides.clone().map(|side| grid.rows(Some((split_binning, side))));
        // A child's box: the union of its bins on the split axis.
        let child_box = |rows: &[Option<(Binning, Vec<Bin>)>; 3]| {
            rows[split_binning.axis]
                .as_ref()
                .map_or(Aabb::EMPTY, |(_, bins)| {
                    bins.iter().fold(Aabb::EMPTY, |b, bin| b.union(bin.bounds))
                })
        };
        let boxes = child_rows.each_ref().map(child_box);
        let (child_rays, box_tests) = route_rays(
            ctx,
            rays,
            |p| {
                node.centroid(p)
                    .map(|c| usize::from(split_binning.bin(c) > candidate.last_left_bin))
            },
            [&boxes[0], &boxes[1]],
            candidate.kernel_axis,
            candidate.kernel,
        );
        let mut cost = cb * (box_tests[0] + box_tests[1]) as f64;
        for (((side, rows), child_box), rays) in
            sides.into_iter().zip(&child_rows).zip(&boxes).zip(&child_rays)
        {
            let child = Members {
                side: Some((split_binning, side)),
                ..node
            };
            let count = rows[split_binning.axis]
                .as_ref()
                .map_or(0, |(_, bins)| bins.iter().map(|b| b.count).sum::<u32>());
            // A child that cannot be split on this grid is priced as the
            // one-level estimate would: every ray crossing it tests all its
            // triangles.
            cost += price_binned(ctx, &child, rays, child_box, &borrowed(rows), 1)
                .first()
                .map_or(cp * f64::from(count) * rays.len() as f64, |c| c.cost);
        }
        if best.is_none_or(|(c, _)| cost < c) {
            best = Some((cost, candidate));
        }
    }
    // `split` records the kept order's positions.
    best.map(|(_, choice)| choice.apply(prims))
}

/// A node's triangles binned on its grid, for the rows of the node and of
/// the children of any split on that grid: summed from [`PairBins`] where
/// the node has more triangles than a pair of axes has cells, else by
/// binning the child's triangles, whichever is cheaper (the rows are the
/// same: `sah::tests::pair_bins_give_each_child_the_bins_of_its_own_triangles`).
struct NodeGrid<'p> {
    prims: &'p [Prim],
    binnings: [Option<Binning>; 3],
    pairs: Option<PairBins>,
}

impl<'p> NodeGrid<'p> {
    fn new(prims: &'p [Prim], binnings: [Option<Binning>; 3], bins: usize) -> NodeGrid<'p> {
        let pairs = (prims.len() > bins * bins).then(|| PairBins::of(prims, &binnings));
        NodeGrid {
            prims,
            binnings,
            pairs,
        }
    }

    /// The bins of the triangles whose bin on `side`'s binning lies in its
    /// range (all the node's, with `None`).
    fn rows(&self, side: Option<(Binning, RangeInclusive<usize>)>) -> [Option<(Binning, Vec<Bin>)>; 3] {
        if let Some(pairs) = &self.pairs {
            let side = side.map(|(binning, range)| (binning.axis, range));
            return self.binnings.map(|b| b.map(|b| (b, pairs.row(&b, side.clone()))));
        }
        let bins = match &side {
            Some((binning, range)) => {
                let members: Vec<Prim> = self
                    .prims
                    .iter()
                    .filter(|p| range.contains(&binning.bin(p.centroid())))
                    .copied()
                    .collect();
                Bins::of(&members, &self.binnings)
            }
            None => Bins::of(self.prims, &self.binnings),
        };
        self.binnings.map(|b| b.map(|b| (b, bins.row(&b).to_vec())))
    }
}

/// Owned rows as [`price_binned`] reads them.
fn borrowed(rows: &[Option<(Binning, Vec<Bin>)>; 3]) -> [Option<(Binning, &[Bin])>; 3] {
    rows.each_ref()
        .map(|row| row.as_ref().map(|(b, bins)| (*b, bins.as_slice())))
}

/// A partition of a node's primitives and the kernel that orders it.
#[derive(Clone, Copy)]
struct Split {
    /// Primitives `..mid` go left.
    mid: usize,
    /// The kernel axis: the split's, or with [`KernelAxes::Any`] the one the
    /// direction kernel was priced on.
    axis: Axis,
    kernel: Kernel,
}

impl Choice {
    /// Partition `prims` by this choice.
    fn apply(&self, prims: &mut [Prim]) -> Split {
        let b = self.binning;
        Split {
            mid: partition(prims, |p| b.bin(p.centroid()) <= self.last_left_bin),
            axis: self.kernel_axis,
            kernel: self.kernel,
        }
    }
}

/// Of `candidates`, the subtree that, built greedily on a copy of `prims`,
/// costs the node's training rays least, counted exactly (the first of
/// equals); `prims` take its order. The one-level estimate misjudges where
/// the children's own splits decide the cost: on cornell_box's 36 triangles
/// the greedy root split led to one of two trees, about −10% or −18%
/// against the best fixed SAH order, by the draw of the training set.
fn cheapest_built(
    ctx: &Context<'_>,
    prims: &mut [Prim],
    (start, bounds): (u32, Aabb),
    level: usize,
    rays: &[u32],
    (first, others): (&Choice, &[Choice]),
) -> Shaped {
    let build = |candidate: &Choice| {
        let mut scratch = prims.to_vec();
        let split_of = candidate.apply(&mut scratch);
        let shaped = split(ctx, &mut scratch, (start, bounds), level, rays, split_of, false);
        (shaped, scratch)
    };
    let mut best = build(first);
    for candidate in others {
        let next = build(candidate);
        if next.0.cost_inside < best.0.cost_inside {
            best = next;
        }
    }
    let (shaped, order) = best;
    prims.copy_from_slice(&order);
    // Each candidate moved this range's triangles; point at the kept order.
    ctx.record_positions(prims, start);
    shaped
}

/// Make the node over `prims` (positions `start..`, box `bounds`, already
/// partitioned as `split` says) inner: route its rays and shape both
/// children.
fn split(
    ctx: &Context<'_>,
    prims: &mut [Prim],
    (start, bounds): (u32, Aabb),
    level: usize,
    rays: &[u32],
    Split { mid, axis, kernel }: Split,
    look_ahead: bool,
) -> Shaped {
    let config = &ctx.config.sah;
    let n = prims.len();
    ctx.record_positions(prims, start);
    let (left, right) = prims.split_at_mut(mid);
    // Each child's bounds and centroid bounds: its box for routing the rays,
    // and what its own build starts from.
    let left_geometry = bounds_of(left);
    let right_geometry = bounds_of(right);
    let (left_bounds, right_bounds) = (left_geometry.0, right_geometry.0);
    let s = start as usize;
    let ([left_rays, right_rays], box_tests) = route_rays(
        ctx,
        rays,
        |p| (s..s + n).contains(&p).then(|| usize::from(p >= s + mid)),
        [&left_bounds, &right_bounds],
        axis,
        kernel,
    );
    let right_start = start + mid as u32;
    let level = level + 1;
    let build_left = || {
        build_node(
            ctx,
            left,
            (start, left_geometry),
            level,
            left_rays,
            kernel,
            look_ahead,
        )
    };
    let build_right = || {
        build_node(
            ctx,
            right,
            (right_start, right_geometry),
            level,
            right_rays,
            kernel,
            look_ahead,
        )
    };
    let (l, r) = if n > PARALLEL_THRESHOLD {
        rayon::join(build_left, build_right)
    } else {
        (build_left(), build_right())
    };
    let cb = f64::from(config.traversal_cost);
    let cost_inside = cb * (box_tests[0] + box_tests[1]) as f64 + l.cost_inside + r.cost_inside;
    let mut unreached = l.unreached;
    unreached.extend(r.unreached);
    Shaped {
        node: BuildNode::Inner {
            bounds,
            axis,
            kernel,
            children: Box::new([l.node, r.node]),
        },
        cost_inside,
        unreached,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels::tests::scene;
    use srdh_core::occluded_counted;

    /// [`scene`], its SAH tree and the rays' hits in it.
    fn traced_scene(seed: u64, n: usize, rays: usize) -> (Vec<Triangle>, Vec<Ray>, Bvh, AllHits) {
        let (triangles, rays) = scene(seed, n, rays);
        let sah = crate::sah::build_sah(&triangles, &SahConfig::default()).unwrap();
        let hits = AllHits::trace(&sah, &rays);
        (triangles, rays, sah, hits)
    }

    /// Box and triangle tests the traversal makes for `rays`.
    fn traced_cost(bvh: &Bvh, rays: &[Ray]) -> f64 {
        rays.iter()
            .map(|r| {
                let (_, s) = occluded_counted(&bvh.view(), r);
                (s.nodes + s.triangles) as f64
            })
            .sum()
    }

    #[test]
    fn each_top_is_priced_by_what_its_rays_pay_and_the_cheapest_is_kept() {
        let (triangles, rays, sah_tree, hits) = traced_scene(3, 3000, 700);
        let build = |exponents: &[f64]| {
            let config = SrdhConfig {
                hit_exponents: HitExponents::new(exponents).unwrap(),
                ..SrdhConfig::default()
            };
            build_srdh_reported(&triangles, &sah_tree, &rays, &hits, &config).unwrap()
        };
        let exponents = [0.5, 0.9, 1.0];
        let singles: Vec<(Bvh, TopChoice)> = exponents.iter().map(|&e| build(&[e])).collect();
        // The accounting is exact: a top's training cost is what the rays
        // pay in the finished tree (under the build's kernels).
        for (bvh, choice) in &singles {
            assert_eq!(choice.shaped, [(choice.kept, traced_cost(bvh, &rays))]);
        }
        let costs: Vec<f64> = singles.iter().map(|(_, c)| c.shaped[0].1).collect();
        assert!(
            costs.iter().any(|&c| c != costs[0]),
            "the exponents must build different trees for this test to mean anything"
        );
        let (bvh, choice) = build(&exponents);
        let shaped: Vec<(f64, f64)> = choice.shaped.iter().map(|(v, c)| (v.hit_exponent, *c)).collect();
        assert_eq!(
            shaped,
            exponents
                .iter()
                .copied()
                .zip(costs.iter().copied())
                .collect::<Vec<_>>()
        );
        let best = (0..costs.len()).fold(0, |b, i| if costs[i] < costs[b] { i } else { b });
        assert_eq!(choice.kept.hit_exponent, exponents[best]);
        assert!(
            bvh.nodes() == singles[best].0.nodes(),
            "the kept tree is that exponent's own"
        );
        assert_eq!(bvh.source_index(), singles[best].0.source_index());
    }

    #[test]
    fn both_kernel_axes_keep_the_cheaper_of_two_tops_that_differ() {
        let (triangles, rays, sah_tree, hits) = traced_scene(5, 2000, 600);
        let build = |kernel_axes: KernelAxes| {
            let config = SrdhConfig {
                hit_exponents: HitExponents::new(&[0.9]).unwrap(),
                kernel_axes,
                ..SrdhConfig::default()
            };
            build_srdh_reported(&triangles, &sah_tree, &rays, &hits, &config).unwrap()
        };
        let (split, split_choice) = build(KernelAxes::Split);
        let (any, any_choice) = build(KernelAxes::Any);
        let (both, both_choice) = build(KernelAxes::Both);
        let split_cost = traced_cost(&split, &rays);
        let any_cost = traced_cost(&any, &rays);
        let costs = |choice: &TopChoice| -> Vec<(bool, f64)> {
            choice.shaped.iter().map(|(v, c)| (v.any_axis, *c)).collect()
        };
        assert_eq!(costs(&split_choice), [(false, split_cost)]);
        assert_eq!(costs(&any_choice), [(true, any_cost)]);
        assert_eq!(costs(&both_choice), [(false, split_cost), (true, any_cost)]);
        assert!(!split_choice.chose_between_axes() && both_choice.chose_between_axes());
        assert_ne!(
            split_cost, any_cost,
            "the two must differ for this test to mean anything"
        );
        let (kept, kept_any) = if any_cost < split_cost {
            (&any, true)
        } else {
            (&split, false)
        };
        assert_eq!(both_choice.kept.any_axis, kept_any);
        assert!(both.nodes() == kept.nodes() && both.source_index() == kept.source_index());
        for bvh in [&split, &any, &both] {
            for r in &rays {
                assert_eq!(
                    srdh_core::occluded(&bvh.view(), r),
                    srdh_core::occluded(&sah_tree.view(), r),
                    "every tree answers alike"
                );
            }
        }
    }

    /// The training rays' cost on the kept top, the least of those shaped.
    fn kept_cost(choice: &TopChoice) -> f64 {
        let kept = choice.cost_of(choice.kept).expect("the kept top was shaped");
        assert_eq!(
            kept,
            choice
                .shaped
                .iter()
                .map(|&(_, c)| c)
                .fold(f64::INFINITY, f64::min)
        );
        kept
    }

    #[test]
    fn both_estimates_shape_second_tops_and_keep_the_cheapest() {
        let (triangles, rays, sah_tree, hits) = traced_scene(8, 3000, 600);
        // Without two-level levels no top is shaped by it, and asking for
        // both estimates then is a conflict.
        let build = |two_level_levels: usize| {
            let config = SrdhConfig {
                two_level_levels,
                two_level_tops: TwoLevelTops::Both,
                ..SrdhConfig::default()
            };
            if two_level_levels == 0 {
                let err = build_srdh_reported(&triangles, &sah_tree, &rays, &hits, &config).unwrap_err();
                assert!(
                    matches!(
                        err,
                        BuildError::Conflict(ConfigConflict::TwoLevelTopsWithoutLevels(_))
                    ),
                    "{err}"
                );
                let config = SrdhConfig {
                    two_level_tops: TwoLevelTops::BelowOne,
                    ..config
                };
                return build_srdh_reported(&triangles, &sah_tree, &rays, &hits, &config).unwrap();
            }
            build_srdh_reported(&triangles, &sah_tree, &rays, &hits, &config).unwrap()
        };
        let (one, one_choice) = build(0);
        let (two, choice) = build(3);
        assert!(!one_choice.chose_between_estimates() && choice.chose_between_estimates());
        // The one-level tops are shaped as without the two-level estimate.
        let one_level: Vec<_> = choice
            .shaped
            .iter()
            .filter(|(v, _)| !v.two_level)
            .copied()
            .collect();
        assert_eq!(one_level, one_choice.shaped);
        assert_eq!(
            kept_cost(&choice),
            traced_cost(&two, &rays),
            "the kept top's cost is what its rays pay"
        );
        let two_level = choice.shaped.iter().filter(|(v, _)| v.two_level);
        assert!(
            two_level.zip(&one_level).all(|((_, two), (_, one))| two != one),
            "the two-level estimate must choose differently here"
        );
        assert_eq!(one.nodes() == two.nodes(), !choice.kept.two_level);
        for r in &rays {
            assert_eq!(
                srdh_core::occluded(&two.view(), r),
                srdh_core::occluded(&sah_tree.view(), r)
            );
        }
    }

    /// By default the paper's top (exponent 1, one-level estimate) and a
    /// two-level top per exponent below 1 are shaped, each as it would be
    /// alone, and the cheapest kept.
    #[test]
    fn the_paper_top_and_two_level_tops_below_exponent_one_compete() {
        let (triangles, rays, sah_tree, hits) = traced_scene(8, 3000, 600);
        let build = |exponents: &[f64], two_level_tops: TwoLevelTops| {
            let config = SrdhConfig {
                hit_exponents: HitExponents::new(exponents).unwrap(),
                two_level_tops,
                ..SrdhConfig::default()
            };
            build_srdh_reported(&triangles, &sah_tree, &rays, &hits, &config).unwrap()
        };
        let (bvh, choice) = build(&[0.5, 0.9, 1.0], TwoLevelTops::BelowOne);
        let shaped: Vec<(f64, bool)> = choice
            .shaped
            .iter()
            .map(|(v, _)| (v.hit_exponent, v.two_level))
            .collect();
        assert_eq!(shaped, [(0.5, true), (0.9, true), (1.0, false)]);
        assert_eq!(kept_cost(&choice), traced_cost(&bvh, &rays));
        let (_, paper) = build(&[1.0], TwoLevelTops::BelowOne);
        let (_, forced) = build(&[0.9], TwoLevelTops::All);
        assert_eq!(choice.cost_of(paper.kept), Some(paper.shaped[0].1));
        assert_eq!(choice.cost_of(forced.kept), Some(forced.shaped[0].1));
    }

    #[test]
    fn rays_into_one_octant_shape_one_top_whatever_the_kernel_axes() {
        let (triangles, mut rays) = scene(6, 800, 300);
        for r in &mut rays {
            r.dir = r.dir.map(f32::abs);
        }
        let sah_tree = crate::sah::build_sah(&triangles, &SahConfig::default()).unwrap();
        let hits = AllHits::trace(&sah_tree, &rays);
        let build = |kernel_axes: KernelAxes| {
            let config = SrdhConfig {
                kernel_axes,
                ..SrdhConfig::default()
            };
            build_srdh_reported(&triangles, &sah_tree, &rays, &hits, &config).unwrap()
        };
        let (split, _) = build(KernelAxes::Split);
        for axes in [KernelAxes::Any, KernelAxes::Both] {
            let (bvh, choice) = build(axes);
            assert!(!choice.kept.any_axis && !choice.chose_between_axes(), "{axes:?}");
            assert!(bvh.nodes() == split.nodes(), "{axes:?}: the same tree");
        }
    }

    /// Building out the cheapest candidates and keeping the subtree its rays
    /// find cheapest can only lower the training cost: the plain greedy
    /// subtree is among them, and above such nodes the splits are the
    /// greedy build's. It must also lower it somewhere, or nothing was
    /// tested.
    #[test]
    fn looking_ahead_never_costs_the_training_rays_more() {
        let mut lowered = 0;
        for seed in 0..12 {
            let (triangles, rays, sah_tree, hits) = traced_scene(seed, 24 + 4 * seed as usize, 300);
            let cost = |candidates: usize| {
                // The two-level estimate steps aside where the look-ahead
                // applies, but not where it does not (one candidate).
                let config = SrdhConfig {
                    look_ahead: LookAhead {
                        candidates,
                        ..LookAhead::DEFAULT
                    },
                    two_level_levels: 0,
                    ..SrdhConfig::default()
                };
                let (bvh, choice) =
                    build_srdh_reported(&triangles, &sah_tree, &rays, &hits, &config).unwrap();
                let best = kept_cost(&choice);
                assert_eq!(best, traced_cost(&bvh, &rays), "seed {seed}: the kept top's cost");
                best
            };
            let greedy = cost(1);
            for candidates in [2, 8] {
                let looked = cost(candidates);
                assert!(
                    looked <= greedy,
                    "seed {seed}, {candidates} candidates: {looked} > greedy {greedy}"
                );
                lowered += usize::from(looked < greedy);
            }
        }
        assert!(
            lowered >= 4,
            "look-ahead lowered the training cost {lowered} times"
        );
    }

    /// Hits traced through another scene's tree are refused, not read.
    #[test]
    fn hits_of_another_scene_are_refused() {
        let (triangles, rays, sah_tree, _) = traced_scene(1, 40, 30);
        let (others, _) = scene(2, 50, 0);
        let other_tree = crate::sah::build_sah(&others, &SahConfig::default()).unwrap();
        let hits = AllHits::trace(&other_tree, &rays);
        match build_srdh(&triangles, &sah_tree, &rays, &hits, &SrdhConfig::default()) {
            Err(BuildError::HitsOfOtherScene {
                traced: 50,
                triangles: 40,
            }) => {}
            other => panic!("hits of 50 triangles for a scene of 40 were taken: {other:?}"),
        }
    }

    #[test]
    fn look_ahead_settings_out_of_range_are_refused() {
        let (triangles, rays, sah_tree, hits) = traced_scene(1, 20, 40);
        let refusal = |look_ahead: LookAhead| {
            let config = SrdhConfig {
                look_ahead,
                ..SrdhConfig::default()
            };
            match build_srdh(&triangles, &sah_tree, &rays, &hits, &config) {
                Err(BuildError::InvalidConfig(why)) => why,
                other => panic!("{look_ahead:?} was not refused: {other:?}"),
            }
        };
        let with = |candidates, min_ray_share| LookAhead {
            candidates,
            min_ray_share,
            ..LookAhead::DEFAULT
        };
        assert_eq!(refusal(with(0, 0.25)), ConfigError::LookAheadCandidates(0));
        for share in [-0.1, 1.5, f64::NAN] {
            assert!(matches!(
                refusal(with(8, share)),
                ConfigError::LookAheadMinRayShare(s) if s.to_bits() == share.to_bits()
            ));
        }
        for share in [0.0, 1.0] {
            assert!(build_srdh(
                &triangles,
                &sah_tree,
                &rays,
                &hits,
                &SrdhConfig {
                    look_ahead: with(8, share),
                    ..SrdhConfig::default()
                }
            )
            .is_ok());
        }
    }

    /// A leaf the rays shape puts its hit triangle first, then the ones no
    /// ray hits largest first (as `Bvh::order_leaves_by_hits` does).
    #[test]
    fn shaped_leaves_order_triangles_by_hits_then_area() {
        let (triangles, rays) = crate::tree::tests::stacked_triangles();
        let sah = SahConfig {
            max_leaf_size: 4,
            traversal_cost: 100.0,
            ..SahConfig::default()
        };
        let sah_tree = crate::sah::build_sah(&triangles, &sah).unwrap();
        let hits = AllHits::trace(&sah_tree, &rays);
        let config = SrdhConfig {
            sah,
            ..SrdhConfig::default()
        };
        let bvh = build_srdh(&triangles, &sah_tree, &rays, &hits, &config).unwrap();
        assert_eq!(bvh.nodes().len(), 1, "one leaf");
        assert_eq!(bvh.source_index(), [3, 1, 2, 0]);
    }

    #[test]
    fn hit_exponents_take_one_to_four_values() {
        assert!(HitExponents::new(&[]).is_none());
        assert!(HitExponents::new(&[0.5; 5]).is_none());
        let four = HitExponents::new(&[0.6, 0.7, 0.8, 1.0]).unwrap();
        assert_eq!(four.as_slice(), &[0.6, 0.7, 0.8, 1.0]);
        assert_eq!(four.to_string(), "0.6,0.7,0.8,1");
        assert_eq!(HitExponents::DEFAULT.as_slice(), &[0.9, 1.0]);
    }
}
