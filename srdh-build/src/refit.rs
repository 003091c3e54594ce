//! Refit: keep a finished tree, re-choose its kernels and leaf orders from
//! new rays (a moved camera or light), and keep whichever candidate costs
//! validation rays least. No tree is rebuilt, so a refit takes milliseconds.

use crate::allhits::AllHits;
use crate::config::BakeConfig;
use crate::provenance::{Provenance, REFIT};
use crate::raygen::splitmix64;
use crate::srdh::KernelSet;
use crate::stages::ordered;
use crate::tree::Bvh;
use crate::wide::WideOpening;
use rayon::prelude::*;
use serde::Serialize;
use srdh_core::refit::{RefitKernels, RefitOptions};
use srdh_core::{occluded_counted, occluded_counted_with_order, Axis, Kernel, Ray, TraversalStats, Triangle};
use std::time::Instant;

/// How a candidate's child orders were made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Order {
    /// Kernels and leaf orders re-chosen from the new rays ([`refit_tree`]).
    Refitted,
    /// Every inner node under one kernel, on its stored kernel axis (the
    /// split axis in an SAH blob; in a trained blob, the axis its kernel
    /// choice took), leaves as the input has them.
    Fixed(Kernel),
}

impl Order {
    /// `refitted`, or the kernel's name (`front-to-back`, …).
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Order::Refitted => "refitted",
            Order::Fixed(kernel) => kernel.name(),
        }
    }
}

impl Serialize for Order {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// One candidate of [`refit`] and its cost on the validation rays.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CandidateCost {
    /// Which input tree (its position in the inputs).
    pub input: usize,
    /// How its child orders were made.
    pub order: Order,
    /// Box plus triangle tests per validation ray.
    pub cost_per_ray: f64,
}

/// What [`refit`] weighed and kept.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RefitReport {
    /// Rays the kernels were re-chosen from.
    pub train_rays: usize,
    /// Rays the candidates were priced on.
    pub validate_rays: usize,
    /// Whether the validation rays were split off the new rays
    /// ([`split_validation`]) rather than given.
    pub validate_split: bool,
    /// Per input, in order: refitted, then the four fixed orders.
    pub candidates: Vec<CandidateCost>,
    /// The kept candidate's position in `candidates`.
    pub chosen: usize,
    /// Per input, whether its refit kept a fixed order because the
    /// re-choice cost the new rays more ([`refit_tree`]).
    pub refit_kept_fixed: Vec<Option<&'static str>>,
    /// Milliseconds of the refits (all-hits traces, leaf orders, kernel
    /// choices).
    pub refit_ms: f64,
    /// Milliseconds of pricing the candidates on the validation rays.
    pub select_ms: f64,
}

/// A refit's tree and report.
#[derive(Clone, Debug)]
pub struct Refitted {
    /// The kept candidate.
    pub bvh: Bvh,
    /// What was weighed.
    pub report: RefitReport,
}

/// Why [`refit`] cannot run.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum RefitError {
    /// No input tree.
    #[error("no tree to refit")]
    NoInput,
    /// An input has another number of triangles than the first.
    #[error(
        "input {index} holds {count} triangles and input 0 holds {first}: refit compares trees of one scene, and these are of different ones"
    )]
    TriangleCount {
        /// The input's position.
        index: usize,
        /// Its triangles.
        count: usize,
        /// The first input's triangles.
        first: usize,
    },
    /// An input holds other triangles than the first (as sets: each tree
    /// orders them its own way).
    #[error(
        "input {index} holds other triangles than input 0 (the same number, different vertices): refit compares trees of one scene, and these are of different ones"
    )]
    TrianglesDiffer {
        /// The input's position.
        index: usize,
    },
    /// No rays to re-choose from, or none left to validate on.
    #[error("{0}")]
    NoRays(String),
}

/// Split `rays` into rays to refit from and rays to validate on: ray `i`
/// validates when bit 0 of `splitmix64(i)` is set. About half each, and
/// unlike every other ray, independent of how many lights each pixel's
/// consecutive rays go to (with two lights, every other ray is one light).
#[must_use]
pub fn split_validation(rays: &[Ray]) -> (Vec<Ray>, Vec<Ray>) {
    let (mut train, mut validate) = (Vec::new(), Vec::new());
    for (i, ray) in rays.iter().enumerate() {
        if splitmix64(i as u64) & 1 == 1 {
            validate.push(*ray);
        } else {
            train.push(*ray);
        }
    }
    (train, validate)
}

/// `bvh` with every kernel in `kernel` (each node's kernel axis kept).
#[must_use]
pub fn with_fixed_order(bvh: &Bvh, kernel: Kernel) -> Bvh {
    let mut fixed = bvh.clone();
    fixed.set_kernels(|_, _| kernel);
    fixed
}

/// Box plus triangle tests per ray of `rays` through `bvh`'s binary tree
/// under its own kernels (the cost the SRDH evaluation compares, as
/// srdh-eval's `eval::count` gives it, without tracing the wide tree).
#[must_use]
pub fn cost_per_ray(bvh: &Bvh, rays: &[Ray]) -> f64 {
    priced(rays, |ray| occluded_counted(&bvh.view(), ray).1)
}

/// [`cost_per_ray`] of `bvh` with every kernel in `kernel` (each node's
/// kernel axis kept, as [`with_fixed_order`]), without copying the tree.
#[must_use]
pub fn fixed_cost_per_ray(bvh: &Bvh, kernel: Kernel, rays: &[Ray]) -> f64 {
    priced(rays, |ray| {
        let negative = ray.dir.map(f32::is_sign_negative);
        occluded_counted_with_order(&bvh.view(), ray, |_, node| {
            kernel.right_first(negative[node.axis().map_or(0, Axis::index)])
        })
        .1
    })
}

/// Tests per ray of `rays`, each ray's tests from `trace` (0 for no rays).
fn priced(rays: &[Ray], trace: impl Fn(&Ray) -> TraversalStats + Sync) -> f64 {
    let tests: u64 = rays
        .par_iter()
        .map(|r| {
            let s = trace(r);
            s.nodes + s.triangles
        })
        .sum();
    if rays.is_empty() {
        0.0
    } else {
        tests as f64 / rays.len() as f64
    }
}

/// `bvh`'s tree with each leaf's triangles in hit order and every kernel
/// re-chosen from `rays` (what the `ordered` bake does to the SAH tree,
/// [`ordered`]), with `config`'s kernels and passes.
///
/// The re-choice is bottom-up and greedy (each pass weighs a node's rays by
/// the previous pass's visits; most-hit-first is not the best leaf order for
/// every ray set), so where `bvh` under a fixed order costs `rays` less,
/// that order is kept instead, and named: a refit never costs its own rays
/// more than its input under any fixed order.
///
/// The wide nodes then open by the new rays' visits where `config`'s do
/// ([`WideOpening::Rays`], the default), as a trained bake's: see
/// [`RefitWide`].
#[must_use]
pub fn refit_tree(bvh: &Bvh, rays: &[Ray], config: &BakeConfig) -> (Bvh, Option<Kernel>) {
    refit_tree_with(bvh, rays, config, RefitWide::Reopen)
}

/// What a refit does with the wide nodes. Either way the binary tree, its
/// costs and the answers are the same.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RefitWide {
    /// Open them again by the new rays' visits where the configuration's
    /// wide nodes open by rays ([`WideOpening::Rays`]), as a trained bake
    /// does, since a wide node opened by the rays that now walk it saves
    /// wide steps once the setup moves (docs/decisions.md, *In-place refit
    /// keeps the wide shape*). [`refit_tree`] and `srdh refit` do.
    Reopen,
    /// Keep the input's wide shape (a loaded blob's, [`Bvh::from_view`]),
    /// only their child orders following the new kernels: what
    /// [`srdh_core::refit::refit_in_place`] does to a blob in place, which
    /// cannot change the number of wide nodes. With
    /// [`core_options`]`(config)` the two write the same bytes (a workspace
    /// test checks it).
    Keep,
}

/// [`refit_tree`], with the wide nodes as `wide` says.
#[must_use]
pub fn refit_tree_with(
    bvh: &Bvh,
    rays: &[Ray],
    config: &BakeConfig,
    wide: RefitWide,
) -> (Bvh, Option<Kernel>) {
    let hits = AllHits::trace(bvh, rays);
    let refitted = ordered(bvh, rays, &hits, config);
    let mut best = (cost_per_ray(&refitted, rays), None);
    for kernel in Kernel::ALL {
        let cost = fixed_cost_per_ray(bvh, kernel, rays);
        if cost < best.0 {
            best = (cost, Some(kernel));
        }
    }
    let (mut tree, kernel) = match best.1 {
        None => (refitted, None),
        Some(kernel) => (with_fixed_order(bvh, kernel), Some(kernel)),
    };
    // The wide nodes follow the new rays' paths as a trained bake's do; the
    // binary tree, its costs and the answers stay.
    if wide == RefitWide::Reopen && config.wide_opening == WideOpening::Rays {
        tree.collapse_by_visits(rays);
    }
    (tree, kernel)
}

/// The options of [`srdh_core::refit::refit_in_place`] that refit as
/// [`refit_tree_with`] does with `config` and [`RefitWide::Keep`]: its
/// kernels and passes. `None` when
/// `config` prices box or triangle tests at other than one each, which the
/// run-time refit does not.
#[must_use]
pub fn core_options(config: &BakeConfig) -> Option<RefitOptions> {
    let costs = config.costs();
    if costs.box_test != 1.0 || costs.triangle_test != 1.0 {
        return None;
    }
    Some(RefitOptions {
        kernels: match config.srdh.kernels {
            KernelSet::Lr => RefitKernels::LeftRight,
            KernelSet::All => RefitKernels::All,
        },
        passes: u32::try_from(config.kernel_passes).unwrap_or(u32::MAX),
    })
}

/// Of `candidates`, the one cheapest on `rays` (the first of equals), with
/// every candidate's cost per ray.
#[must_use]
pub fn cheapest(candidates: &[&Bvh], rays: &[Ray]) -> (usize, Vec<f64>) {
    let costs: Vec<f64> = candidates.iter().map(|b| cost_per_ray(b, rays)).collect();
    let mut best = 0;
    for (i, c) in costs.iter().enumerate() {
        if *c < costs[best] {
            best = i;
        }
    }
    (best, costs)
}

/// The triangles of `bvh` as bits, sorted: equal for two trees of one
/// triangle set, whatever their leaf orders.
fn triangle_set(triangles: &[Triangle]) -> Vec<[u32; 9]> {
    let mut set: Vec<[u32; 9]> = triangles
        .iter()
        .map(|t| {
            let mut bits = [0u32; 9];
            for (i, v) in t.v.iter().flatten().enumerate() {
                bits[i] = v.to_bits();
            }
            bits
        })
        .collect();
    set.sort_unstable();
    set
}

/// Check that every input holds the first input's triangles (as a set).
///
/// # Errors
/// [`RefitError::NoInput`], [`RefitError::TriangleCount`] or
/// [`RefitError::TrianglesDiffer`] for the first that does not.
pub fn check_same_triangles(inputs: &[&Bvh]) -> Result<(), RefitError> {
    let first = inputs.first().ok_or(RefitError::NoInput)?;
    let mut first_set = None;
    for (index, bvh) in inputs.iter().enumerate().skip(1) {
        let (count, first_count) = (bvh.triangles().len(), first.triangles().len());
        if count != first_count {
            return Err(RefitError::TriangleCount {
                index,
                count,
                first: first_count,
            });
        }
        let reference = first_set.get_or_insert_with(|| triangle_set(first.triangles()));
        if triangle_set(bvh.triangles()) != *reference {
            return Err(RefitError::TrianglesDiffer { index });
        }
    }
    Ok(())
}

/// Refit each of `inputs` (trees of one scene) on `new` rays and keep the
/// candidate cheapest on `validate`: each input refitted ([`refit_tree`])
/// and each input under each of the four fixed orders. Without `validate`,
/// `new` is split ([`split_validation`]): the refits see one part, the
/// choice the other.
///
/// # Errors
/// No input, inputs of different triangles, or no rays to refit from or to
/// validate on.
pub fn refit(
    inputs: &[&Bvh],
    new: &[Ray],
    validate: Option<&[Ray]>,
    config: &BakeConfig,
) -> Result<Refitted, RefitError> {
    check_same_triangles(inputs)?;
    let split;
    let (train, validate, validate_split) = match validate {
        Some(rays) => (new, rays, false),
        None => {
            split = split_validation(new);
            (&split.0[..], &split.1[..], true)
        }
    };
    if train.is_empty() || validate.is_empty() {
        return Err(RefitError::NoRays(format!(
            "{} rays to refit from and {} to validate on: need at least one of each{}",
            train.len(),
            validate.len(),
            if validate_split {
                " (without validation rays, half of the new rays validate)"
            } else {
                ""
            }
        )));
    }
    let start = Instant::now();
    let refits: Vec<(Bvh, Option<Kernel>)> = inputs.iter().map(|b| refit_tree(b, train, config)).collect();
    let refit_ms = start.elapsed().as_secs_f64() * 1e3;
    let start = Instant::now();
    let mut candidates = Vec::with_capacity(inputs.len() * 5);
    let mut best: Option<(usize, f64)> = None;
    let mut consider = |input: usize, order: Order, cost_per_ray: f64| {
        // The first of equals: a refit before the fixed orders.
        if best.is_none_or(|(_, c)| cost_per_ray < c) {
            best = Some((candidates.len(), cost_per_ray));
        }
        candidates.push(CandidateCost {
            input,
            order,
            cost_per_ray,
        });
    };
    for (input, (bvh, (refitted, _))) in inputs.iter().zip(&refits).enumerate() {
        consider(input, Order::Refitted, cost_per_ray(refitted, validate));
        for kernel in Kernel::ALL {
            consider(
                input,
                Order::Fixed(kernel),
                fixed_cost_per_ray(bvh, kernel, validate),
            );
        }
    }
    let chosen = best.map_or(0, |(i, _)| i);
    let select_ms = start.elapsed().as_secs_f64() * 1e3;
    let kept = candidates[chosen];
    let refit_kept_fixed = refits.iter().map(|(_, k)| k.map(Kernel::name)).collect();
    let mut bvh = match kept.order {
        Order::Refitted => refits
            .into_iter()
            .nth(kept.input)
            .map(|(bvh, _)| bvh)
            .ok_or(RefitError::NoInput)?,
        Order::Fixed(kernel) => with_fixed_order(inputs[kept.input], kernel),
    };
    // The kept input's record, and this refit after it.
    let mut provenance = Provenance::parse(bvh.provenance());
    let how = match kept.order {
        Order::Refitted => format!(
            "input {} refitted, its kernels and leaf orders re-chosen from {} new rays",
            kept.input,
            train.len()
        ),
        Order::Fixed(kernel) => format!("input {} with every inner node {}", kept.input, kernel.name()),
    };
    provenance.push(
        REFIT,
        format!(
            "{how}: the cheapest of {} candidates on {} validation rays ({}), {:.2} tests per ray",
            candidates.len(),
            validate.len(),
            if validate_split {
                "split off the new rays"
            } else {
                "given"
            },
            kept.cost_per_ray
        ),
    );
    bvh.set_provenance(provenance.to_text());
    Ok(Refitted {
        bvh,
        report: RefitReport {
            train_rays: train.len(),
            validate_rays: validate.len(),
            validate_split,
            candidates,
            chosen,
            refit_kept_fixed,
            refit_ms,
            select_ms,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Most-hit-first is not the best leaf order for every ray set: where
    /// the input's order under a fixed kernel costs the rays less, the refit
    /// keeps it, and says so.
    #[test]
    fn where_the_re_choice_costs_more_the_cheapest_fixed_order_is_kept() {
        // One leaf: x and y (stacked, over the same square) and z (beside
        // them), in the input order x, z, y. Three rays cross x and y, two
        // cross z: most-hit-first puts x, y, z (3 + 2·3 triangle tests)
        // where x, z, y takes 3 + 2·2.
        let square =
            |x0: f32, depth: f32| Triangle::new([x0, 0.0, depth], [x0 + 1.0, 0.0, depth], [x0, 1.0, depth]);
        let triangles = vec![square(0.0, 0.0), square(5.0, 2.0), square(0.0, 1.0)];
        let leaf = srdh_core::Node::leaf([0.0; 3], [6.0, 1.0, 2.0], 0, 3);
        let bvh = Bvh::new(vec![leaf], triangles, vec![0, 1, 2]).unwrap();
        let down = |x: f32, y: f32| Ray::new([x, y, 5.0], [0.0, 0.0, -10.0], 0.0, 1.0);
        let rays = vec![
            down(0.1, 0.1),
            down(0.2, 0.1),
            down(0.1, 0.2),
            down(5.1, 0.1),
            down(5.2, 0.1),
        ];
        let (refitted, kept) = refit_tree(&bvh, &rays, &BakeConfig::default());
        assert_eq!(kept, Some(Kernel::LeftFirst));
        assert_eq!(refitted.source_index(), [0, 1, 2], "the input's leaf order");
        assert_eq!(cost_per_ray(&refitted, &rays), (5.0 + 3.0 + 2.0 * 2.0) / 5.0);
        let mut by_hits = bvh.clone();
        by_hits.order_leaves_by_hits(&AllHits::trace(&bvh, &rays));
        assert_eq!(cost_per_ray(&by_hits, &rays), (5.0 + 3.0 + 2.0 * 3.0) / 5.0);
    }
}
