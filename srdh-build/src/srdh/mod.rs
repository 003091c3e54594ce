//! Stage 3: the greedy, top-down SRDH build (Feltman, Lee & Fatahalian,
//! "SRDH: Specializing BVH Construction and Traversal Order Using
//! Representative Shadow Ray Sets", HPG 2012).
//!
//! At each node, with its triangles and the representative rays that visit
//! it, every binned partition (the SAH's candidates) is priced under every
//! kernel of the kernel set, and the cheapest is kept. The paper's
//! heuristic, `Σ_r (1−κ̄(r)·H(R,r))·|L| + (1−κ(r)·H(L,r))·|R|`, estimates a
//! child's subtree by its triangle count, as the SAH does. The rules this
//! build adds, each with what it was weighed against and the figures in
//! docs/decisions.md, section "The SRDH build":
//!
//! - A node's rays are those that *visit* it: a child receives the rays its
//!   parent's kernel sends into it and whose segment crosses its box
//!   (*Rays of a node*).
//! - A child's term is gated by its box ([`CostModel::Gated`]), and rays
//!   that hit nothing still price a split by the boxes they cross
//!   (*Gated cost model*).
//! - A ray that hits inside a child pays `|X|^p`: it stops at its hit. One
//!   tree top is shaped per exponent of [`SrdhConfig::hit_exponents`] and
//!   the one whose training rays cost least, counted exactly, is kept
//!   ([`build_srdh_reported`]; *Hit price: two tops*).
//! - An SAH prior of `sah_weight` pseudo-rays is added to every price, and
//!   a node no ray reaches gets a plain SAH subtree with its parent's kernel,
//!   copied from the stage-1 tree where it can be (*SAH prior*, *Copy the
//!   stage-1 subtrees*).
//! - A node that fits becomes a leaf when the SAH says so ([`LeafRule`];
//!   *Leaf rule*); a leaf's triangles are stored most-hit first, the larger
//!   first among equals.
//! - At the topmost small nodes many rays visit, the cheapest candidates are
//!   built out and counted exactly ([`LookAhead`]; *Look-ahead*); near the
//!   root, the cheapest are priced again with each child at its own best
//!   split ([`TwoLevelTops`]; *Two-level top*).
//! - Direction kernels are priced on the split axis, as the paper does
//!   ([`KernelAxes`]; *Kernel axes: split*), and where the restructured tree
//!   costs its training rays more than the SAH tree with chosen kernels, the stage
//!   keeps the latter ([`Fallback`]; *Fallback to the SAH tree*).
//!
//! The layers, top down: the entry points here; `top` (the tops to shape,
//! and completing the kept one); `shape` (the greedy build of one top);
//! `two_level` (the two-level estimate); `price` (pricing a node's splits
//! and leaf for its rays, and routing the rays to its children); `config`
//! (the settings). Below them the crate's binning, all-hits record, tree
//! and errors; nothing here reaches into the SAH build's steps but its
//! public subtree build.

mod config;
mod price;
mod shape;
#[cfg(test)]
mod tests;
mod top;
mod two_level;

/// The settings conflict, re-exported where it used to be defined.
pub use crate::error::ConfigConflict;
pub use config::{
    CostModel, Fallback, HitExponents, KernelAxes, KernelSet, LeafRule, LookAhead, SrdhConfig, TopKernels,
    TwoLevelTops, TWO_LEVEL_CANDIDATES,
};
pub use top::{TopChoice, TopVariant};

use crate::allhits::AllHits;
use crate::binning::{prims_of, Prim};
use crate::earlier::EarlierTree;
use crate::error::{BuildError, ConfigError};
use crate::tree::Bvh;
use rayon::prelude::*;
use srdh_core::{PreparedRay, Ray, Triangle};
use top::{build_top, complete, Top};

/// Build an SRDH tree over `triangles` for the representative `rays`, whose
/// every hit `hits` records (stage 2, [`AllHits::trace`]) in `sah_tree`, the
/// stage-1 SAH tree of `triangles` built with `config.sah`.
///
/// A subtree no training ray reaches is an SAH build of its triangles;
/// where one of its nodes holds exactly the triangles of a `sah_tree`
/// subtree, that subtree is copied instead of built again (the same tree up
/// to the order within leaves: the binned SAH build of a set of triangles
/// depends only on the set), which spares the stage most of its SAH work
/// (docs/decisions.md, *Copy the stage-1 subtrees*). Whatever tree is
/// passed the result is valid: a subtree is copied only where its leaves'
/// boxes are exactly those of the triangles they would hold (not from a tree
/// of other triangles) and it fits `config.sah`'s depth and leaf limits (a
/// tree built with other bins then lends its own, different subtrees).
///
/// Deterministic on any number of threads.
///
/// # Errors
/// What [`build_sah`](crate::sah::build_sah) rejects, and a `hits` that is not of `rays` or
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

/// [`build_srdh`], also saying which tree top it kept.
///
/// For each [`TopVariant`] (hit exponent × kernel-axes mode × estimate, as
/// the configuration asks) the rays shape a tree *top*: every node some training
/// ray visits, with the subtrees no ray visits left as placeholders, whose
/// cost for the training rays is known without building them (none visits
/// them). The top whose training rays cost least wins, and only its
/// placeholders get their SAH subtrees. The tops are shaped in parallel,
/// so a second top costs far less than a second build (docs/decisions.md,
/// *Hit price: two tops*).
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
