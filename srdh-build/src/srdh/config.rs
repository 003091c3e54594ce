//! The SRDH build's settings: [`SrdhConfig`], the enums and limits of its
//! knobs, their defaults, and the checks that refuse a configuration out of
//! range or contradicting itself. The bottom layer of the SRDH build: it
//! reads no build step.

use crate::error::{ConfigConflict, ConfigError};
use crate::sah::SahConfig;
use srdh_core::{Axis, Kernel, PreparedRay};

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
/// The greedy build prices each split by an estimate, so where the rays are
/// few against the scene's size its finished tree can cost its own training
/// rays more than the SAH tree with chosen kernels; the stage then keeps the
/// cheaper, counted exactly (docs/decisions.md, *Fallback to the SAH tree*).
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
/// the few rays' headings (docs/decisions.md, *Top kernels: one shaping*).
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
    pub(super) fn estimates(self, hit_exponent: f64, levels: usize) -> &'static [bool] {
        match self {
            _ if levels == 0 => &[false],
            TwoLevelTops::BelowOne if hit_exponent < 1.0 => &[true],
            TwoLevelTops::BelowOne => &[false],
            TwoLevelTops::All => &[true],
            TwoLevelTops::Both => &[false, true],
        }
    }
}

/// Candidates [`SrdhConfig::two_level_levels`] prices again: the split that
/// wins by the two-level estimate need not rank in the first few by the
/// one-level one (docs/decisions.md, *Two-level top*).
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
    pub(super) fn applies(&self, triangles: usize, rays: usize, all_rays: usize) -> bool {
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
    pub(super) fn modes(self, kernels: KernelSet, rays: &[PreparedRay]) -> &'static [bool] {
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
pub(super) fn octant_set<'r>(rays: impl IntoIterator<Item = &'r PreparedRay>) -> u32 {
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
            return Err(ConfigConflict::TwoLevelTopsWithoutLevels(
                self.two_level_tops.name(),
            ));
        }
        Ok(())
    }

    /// Refuse a setting of the SRDH build's own out of its range (the
    /// SAH settings are checked with the input).
    pub(super) fn check_values(&self) -> Result<(), ConfigError> {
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
        if let Some(&bad) = self
            .hit_exponents
            .as_slice()
            .iter()
            .find(|&&e| !(e > 0.0 && e <= 1.0))
        {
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
