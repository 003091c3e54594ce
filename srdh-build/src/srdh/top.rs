//! Tree tops: the variants an SRDH build shapes ([`TopVariant`]) and which
//! it kept ([`TopChoice`]); shaping one top for the training rays, and
//! completing the kept one by building its placeholders with the SAH.

use super::config::{KernelSet, SrdhConfig};
use super::price::{crosses, Context, HIT_PRICES};
use super::shape::{build_node, Unreached};
use crate::allhits::AllHits;
use crate::binning::{bounds_of, Prim};
use crate::earlier::EarlierTree;
use crate::sah::{self, SahConfig};
use crate::tree::BuildNode;
use rayon::prelude::*;
use srdh_core::{PreparedRay, Triangle};
use std::sync::atomic::AtomicU32;

/// How one tree top was shaped (see [`build_srdh_reported`](super::build_srdh_reported)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TopVariant {
    /// Its hit price exponent, one of [`SrdhConfig::hit_exponents`].
    pub hit_exponent: f64,
    /// Whether its front-to-back and back-to-front kernels were priced on
    /// any axis (see [`KernelAxes`](super::KernelAxes)).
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
    /// With [`TopKernels::Both`](super::TopKernels::Both), each kernel set's tree and the box and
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

/// One candidate's tree top (see [`build_srdh_reported`](super::build_srdh_reported)).
pub(super) struct Top {
    pub(super) root: Option<BuildNode>,
    /// The primitives in this top's order.
    pub(super) prims: Vec<Prim>,
    /// The placeholder leaves, to be replaced by SAH subtrees.
    pub(super) unreached: Vec<Unreached>,
    /// `Σ_r C(root, r)` over the training rays.
    pub(super) training_cost: f64,
}

/// Shape the top of `variant` over `prims` for `rays` (whose every hit
/// `hits` records), with its training rays' cost.
pub(super) fn build_top(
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
pub(super) fn complete(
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
