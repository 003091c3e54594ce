//! What a bake is asked for: the method, the presets, and the
//! configuration every bake and auto read.

use crate::error::BuildError;
use crate::srdh::{Fallback, HitExponents, KernelAxes, KernelSet, SrdhConfig, TopKernels};
use crate::wide::{WideOpening, WideOrder};

/// How a blob's tree and kernels are made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Method {
    /// Stage 1 only: the SAH tree, every node with one kernel (the SAH
    /// configuration's, left-first by default).
    Sah,
    /// The SAH tree with each node's kernel chosen from the training rays
    /// (one tree can serve radiance and shadow rays).
    Ordered,
    /// All three stages: the SRDH tree and kernels from the training rays.
    Srdh,
    /// The cheapest on validation rays of the SAH tree under its best fixed
    /// order, ordered, srdh with the lr kernels and srdh with all four: a
    /// richer one only where it wins by a margin, and a larger training
    /// pre-render only while it pays.
    Auto,
}

impl Method {
    /// Every method: the three stages in order, then auto, which weighs them.
    pub const ALL: [Method; 4] = [Method::Sah, Method::Ordered, Method::Srdh, Method::Auto];

    /// `sah`, `ordered`, `srdh` or `auto`, as the command line spells it.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Method::Sah => "sah",
            Method::Ordered => "ordered",
            Method::Srdh => "srdh",
            Method::Auto => "auto",
        }
    }
}

/// A named bake configuration ([`BakeConfig::preset`]): how much bake time
/// to spend, instead of the build's individual switches.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Preset {
    /// One SRDH build of one tree top (hit exponent 0.9) from a 16×16
    /// pre-render: the shortest trained bake.
    Fast,
    /// Auto: the smallest model and training pre-render (8×8 or 16×16)
    /// that validation rays find worth it.
    Default,
    /// The SRDH paper's own build: a 16×16 pre-render, the four kernels,
    /// one tree top priced as the paper prices it, no fallback.
    Paper,
    /// Auto with the richer SRDH builds (kernel axes and top kernels both)
    /// and pre-renders up to 64×64: the longest bake.
    Thorough,
}

impl Preset {
    /// Every preset, the fastest bake first.
    pub const ALL: [Preset; 4] = [Preset::Fast, Preset::Default, Preset::Paper, Preset::Thorough];

    /// `fast`, `default`, `paper` or `thorough`, as the command line spells it.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Preset::Fast => "fast",
            Preset::Default => "default",
            Preset::Paper => "paper",
            Preset::Thorough => "thorough",
        }
    }
}

/// Parameters of a bake.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BakeConfig {
    /// What to bake.
    pub method: Method,
    /// Resolution N of the training pre-render (N×N) `Ordered` and `Srdh`
    /// train on; for `Auto`, the largest it may raise its pre-render to
    /// (from [`crate::auto::FIRST_RES`], doubling).
    pub train_res: u32,
    /// Seed of the training render's area-light samples.
    pub train_seed: u64,
    /// Build parameters, the SAH's among them, and `srdh.kernels`, the
    /// kernels every trained method chooses from (with `lr`, auto's
    /// candidates are those the lr kernels can make).
    pub srdh: SrdhConfig,
    /// Rounds of bottom-up kernel re-choice on the finished tree.
    pub kernel_passes: usize,
    /// Which binary nodes the wide nodes merge (trained bakes).
    pub wide_opening: WideOpening,
    /// Where the wide tree's child orders come from (trained bakes).
    pub wide_order: WideOrder,
}

impl BakeConfig {
    /// The `srdh` method from a 16×16 pre-render with the default build
    /// ([`SrdhConfig::DEFAULT`]): the building block the benchmarks, refit
    /// and the moves suite train with. `srdh bake` bakes
    /// [`Preset::Default`] instead, which is [`Method::Auto`].
    pub const DEFAULT: BakeConfig = BakeConfig {
        method: Method::Srdh,
        train_res: 16,
        train_seed: 1,
        srdh: SrdhConfig::DEFAULT,
        kernel_passes: 2,
        wide_opening: WideOpening::Rays,
        wide_order: WideOrder::Kernels,
    };

    /// The configuration of `preset`; each is tested to bake a valid tree.
    /// `paper` is the build docs/results.md measures as the paper's own
    /// (one tree top at the paper's hit price and one-level estimate, no
    /// fallback); it keeps the bottom-up kernel re-choice, the look-ahead
    /// and the SAH prior, with which those figures were measured.
    #[must_use]
    pub const fn preset(preset: Preset) -> BakeConfig {
        let d = BakeConfig::DEFAULT;
        match preset {
            Preset::Fast => BakeConfig {
                srdh: SrdhConfig {
                    hit_exponents: HitExponents::single(0.9),
                    ..d.srdh
                },
                ..d
            },
            Preset::Default => BakeConfig {
                method: Method::Auto,
                ..d
            },
            Preset::Paper => BakeConfig {
                srdh: SrdhConfig {
                    hit_exponents: HitExponents::single(1.0),
                    two_level_levels: 0,
                    fallback: Fallback::None,
                    ..d.srdh
                },
                ..d
            },
            Preset::Thorough => BakeConfig {
                method: Method::Auto,
                train_res: 64,
                srdh: SrdhConfig {
                    kernel_axes: KernelAxes::Both,
                    top_kernels: TopKernels::Both,
                    ..d.srdh
                },
                ..d
            },
        }
    }

    /// This configuration with the kernel set `kernels`
    /// ([`SrdhConfig::with_kernels`]).
    #[must_use]
    pub const fn with_kernels(self, kernels: KernelSet) -> BakeConfig {
        BakeConfig {
            srdh: self.srdh.with_kernels(kernels),
            ..self
        }
    }

    /// Refuse settings that contradict each other ([`SrdhConfig::check`]);
    /// every bake checks first.
    ///
    /// # Errors
    /// [`BuildError::Conflict`].
    pub fn check(&self) -> Result<(), BuildError> {
        Ok(self.srdh.check()?)
    }
}

impl Default for BakeConfig {
    /// [`BakeConfig::DEFAULT`].
    fn default() -> Self {
        BakeConfig::DEFAULT
    }
}
