//! What a bake reports: each stage's time, and what auto weighed and kept.

use crate::config::{BakeConfig, Method};
use crate::srdh::{KernelSet, TopChoice};
use serde::Serialize;
use srdh_core::Kernel;

/// Wall-clock seconds of each stage of a bake; zero for stages the method
/// skips.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BakeTimes {
    /// Stage 1, the SAH build.
    pub sah_s: f64,
    /// The training pre-render (primary rays through the SAH tree); zero
    /// when the training rays are given ([`bake_with_rays_timed`](crate::bake::bake_with_rays_timed)).
    pub train_rays_s: f64,
    /// All hits of the training rays in the SAH tree.
    pub all_hits_s: f64,
    /// The kernel choice (`ordered`) or the SRDH build with its kernel
    /// re-choice (`srdh`).
    pub final_s: f64,
    /// Training rays made or given.
    pub train_rays: usize,
    /// Of those, the rays that hit a triangle: a set that hits little
    /// teaches the build little (given rays of another scene hit nothing).
    pub train_rays_occluded: usize,
    /// Which tree top the SRDH build kept: its hit price and kernel axes
    /// (`srdh`, and `auto` where it kept an SRDH tree).
    pub top_kept: Option<TopChoice>,
    /// What auto weighed and kept (`auto` only); with it, the times above
    /// sum every training set's and the validation render's.
    pub auto: Option<AutoReport>,
}

/// How much a richer candidate, or a larger training pre-render, must save
/// to be kept: this share of the best fixed SAH order's validation cost,
/// one point in the units every result here is given in (cost against the
/// best fixed SAH order). A smaller difference is about what two disjoint
/// validation sets of one setup disagree by (docs/decisions.md, *Auto's
/// margin*), and does not pay for a model a moved camera can break.
pub const MARGIN: f64 = 0.01;

/// One of auto's candidates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Candidate {
    /// The SAH tree, every inner node under this kernel.
    Sah(Kernel),
    /// The SAH tree with kernels chosen from the training rays.
    Ordered,
    /// The SRDH stage with the lr kernels.
    SrdhLr,
    /// The SRDH stage with all four kernels.
    SrdhAll,
}

/// A candidate serializes as its name.
impl Serialize for Candidate {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

impl Candidate {
    /// `sah-left`, …, `sah-btf`, `ordered`, `srdh-lr` or `srdh-all`: the
    /// names of `srdh bench`'s rows of the same trees.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Candidate::Sah(Kernel::LeftFirst) => "sah-left",
            Candidate::Sah(Kernel::RightFirst) => "sah-right",
            Candidate::Sah(Kernel::FrontToBack) => "sah-ftb",
            Candidate::Sah(Kernel::BackToFront) => "sah-btf",
            Candidate::Ordered => "ordered",
            Candidate::SrdhLr => "srdh-lr",
            Candidate::SrdhAll => "srdh-all",
        }
    }

    /// Whether the candidate learns from training rays.
    #[must_use]
    pub const fn is_trained(self) -> bool {
        !matches!(self, Candidate::Sah(_))
    }

    /// The explicit bake of the same tree: `config` with this candidate's
    /// method, kernels, and for the SAH tree its kernel.
    #[must_use]
    pub const fn as_bake(self, config: &BakeConfig) -> BakeConfig {
        match self {
            Candidate::Sah(kernel) => {
                let mut bake = BakeConfig {
                    method: Method::Sah,
                    ..*config
                };
                bake.srdh.sah.kernel = kernel;
                bake
            }
            Candidate::Ordered => BakeConfig {
                method: Method::Ordered,
                ..*config
            },
            Candidate::SrdhLr => BakeConfig {
                method: Method::Srdh,
                ..config.with_kernels(KernelSet::Lr)
            },
            Candidate::SrdhAll => BakeConfig {
                method: Method::Srdh,
                ..config.with_kernels(KernelSet::All)
            },
        }
    }
}

/// A candidate and its box plus triangle tests per validation ray.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CandidateCost {
    /// Which candidate.
    pub candidate: Candidate,
    /// Its cost on the validation rays.
    pub cost_per_ray: f64,
}

/// One training set auto tried.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Level {
    /// N of the N×N pre-render the trained candidates learnt from; `None`
    /// for given rays.
    pub train_res: Option<u32>,
    /// Its rays.
    pub train_rays: usize,
    /// Of those, the rays a triangle blocks.
    pub train_rays_occluded: usize,
    /// The candidates, simplest first, each priced on the validation rays.
    pub candidates: Vec<CandidateCost>,
    /// The one the margin rule keeps ([`simplest_within`](crate::auto::simplest_within)).
    pub chosen: usize,
}

impl Level {
    /// The kept candidate and its cost.
    #[must_use]
    pub fn kept(&self) -> CandidateCost {
        self.candidates[self.chosen]
    }
}

/// Where auto's validation rays came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Validation {
    /// An N×N pre-render whose pixels no training render shares
    /// ([`validation_res`](crate::auto::validation_res)), with its seed.
    PreRender {
        /// N.
        res: u32,
        /// The seed of its area-light samples.
        seed: u64,
    },
    /// Given, beside the training rays.
    Given,
    /// Split off the given rays ([`split_validation`](crate::refit::split_validation)); the candidates
    /// trained on the rest, and the kept method then on all of them.
    Split,
}

/// What auto weighed and kept.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AutoReport {
    /// Each training set tried, in order.
    pub levels: Vec<Level>,
    /// The position in `levels` of the one kept.
    pub kept_level: usize,
    /// Where the validation rays came from.
    pub validation: Validation,
    /// How many there were.
    pub validation_rays: usize,
    /// [`MARGIN`] in tests per validation ray: its share of the best fixed
    /// SAH order's cost.
    pub margin_per_ray: f64,
    /// Rays the kept tree trained on (all the given rays where the
    /// validation was split off them; 0 for the SAH tree).
    pub final_train_rays: usize,
}

impl AutoReport {
    /// The kept candidate and its validation cost.
    #[must_use]
    pub fn kept(&self) -> CandidateCost {
        self.levels[self.kept_level].kept()
    }

    /// Why the kept candidate: each richer candidate of the kept level
    /// against the one kept before it.
    #[must_use]
    pub fn model_reason(&self) -> String {
        let level = &self.levels[self.kept_level];
        let mut kept = level.candidates[0];
        let mut steps = Vec::new();
        for &next in &level.candidates[1..] {
            let saves = kept.cost_per_ray - next.cost_per_ray;
            let verdict = if saves > self.margin_per_ray {
                "kept"
            } else {
                "not enough"
            };
            steps.push(format!(
                "{} saves {saves:.2} over {}: {verdict}",
                next.candidate.name(),
                kept.candidate.name()
            ));
            if saves > self.margin_per_ray {
                kept = next;
            }
        }
        format!(
            "{}: the simplest candidate that no richer one beats by the margin, {:.2} tests per validation ray ({}% of {}'s cost); {}",
            kept.candidate.name(),
            self.margin_per_ray,
            MARGIN * 100.0,
            level.candidates[0].candidate.name(),
            steps.join("; ")
        )
    }

    /// Why the kept training set: the next one's saving, or that it was the
    /// last allowed.
    #[must_use]
    pub fn resolution_reason(&self) -> Option<String> {
        let kept = &self.levels[self.kept_level];
        let res = kept.train_res?;
        Some(match self.levels.get(self.kept_level + 1) {
            Some(next) => format!(
                "{res}×{res}: {n}×{n} saved {:.2} tests per validation ray over it, not more than the margin, so the pre-render grew no further",
                kept.kept().cost_per_ray - next.kept().cost_per_ray,
                n = next.train_res.unwrap_or(0)
            ),
            None if self.levels.len() == 1 => {
                format!("{res}×{res}: the only pre-render allowed (train_res {res})")
            }
            None => format!(
                "{res}×{res}: each larger pre-render saved more than the margin, up to the largest allowed (train_res {res})"
            ),
        })
    }
}
