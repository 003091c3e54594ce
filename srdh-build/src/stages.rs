//! The trained stages every bake and auto share: the kernel choice
//! (`ordered`), the SRDH stage, and the wide nodes shaped from the
//! training rays.

use crate::allhits::AllHits;
use crate::config::{BakeConfig, Method};
use crate::error::BuildError;
use crate::kernels::{choose_kernels, Costs};
use crate::report::BakeTimes;
use crate::srdh::{build_srdh_reported, Fallback, KernelSet, TopChoice, TopKernels};
use crate::tree::Bvh;
use crate::wide::{WideOpening, WideOrder};
use rayon::prelude::*;
use srdh_core::{occluded_counted_filtered, Hit, Ray, Triangle};
use std::time::Instant;

impl BakeConfig {
    /// Re-choose `bvh`'s kernels from `rays` (whose hits are `hits`) with
    /// this configuration's kernels, costs and passes (none: unchanged).
    fn choose_kernels(&self, bvh: &mut Bvh, rays: &[Ray], hits: &AllHits) {
        if self.kernel_passes > 0 {
            choose_kernels(
                bvh,
                rays,
                hits,
                self.srdh.kernels,
                self.costs(),
                self.kernel_passes,
            );
        }
    }

    /// The cost constants of the kernel choice, from the build's.
    #[must_use]
    pub fn costs(&self) -> Costs {
        Costs {
            box_test: f64::from(self.srdh.sah.traversal_cost),
            triangle_test: f64::from(self.srdh.sah.triangle_cost),
        }
    }
}

/// The `ordered` method: `sah` with every kernel chosen from `rays`, and
/// each leaf's most-hit triangles first. The tree stays the SAH's.
#[must_use]
pub fn ordered(sah: &Bvh, rays: &[Ray], hits: &AllHits, config: &BakeConfig) -> Bvh {
    let mut bvh = sah.clone();
    bvh.order_leaves_by_hits(hits);
    config.choose_kernels(&mut bvh, rays, hits);
    bvh
}

/// Stage 3: the SRDH build from `rays` and their hits in the stage-1 tree,
/// then the bottom-up kernel re-choice on the finished tree (the hits name
/// input triangles, so the stage-1 record serves the new tree as well).
/// With [`TopKernels::Both`] and the `all` kernels, a second tree is shaped
/// with `lr` (in parallel) and the one whose training rays cost less after
/// the re-choice is kept. With [`Fallback::Ordered`] (the default), where
/// the restructured tree does not pay for itself the stage keeps the SAH
/// tree with kernels chosen from the same rays ([`ordered`], made
/// alongside): the one the training rays find cheaper, the restructured
/// tree of equals. Also says which tree top the build kept, and whether it
/// kept the SAH tree.
///
/// # Errors
/// What [`build_srdh`](crate::srdh::build_srdh) rejects.
pub fn srdh_stage(
    triangles: &[Triangle],
    sah: &Bvh,
    rays: &[Ray],
    hits: &AllHits,
    config: &BakeConfig,
) -> Result<(Bvh, TopChoice), BuildError> {
    config.check()?;
    let fallback = config.srdh.fallback == Fallback::Ordered;
    // From the start: the tops' shaping leaves a core idle at times. Made
    // alongside the re-choice instead, it cost the demo more time. Only its
    // cost is kept: the tree, a copy of the SAH tree, is made again in the
    // rare case it wins rather than held while the restructured tree is
    // (at 10M triangles the stage peaked at 3.29 GB holding it, 3.00–3.23 GB
    // so; 2.62 GB without the fallback).
    let (restructured, sah_cost) = rayon::join(
        || restructured(triangles, sah, rays, hits, config),
        || fallback.then(|| training_cost(&ordered(sah, rays, hits, config), rays, hits, config)),
    );
    let (bvh, cost, mut choice) = restructured?;
    let Some(sah_cost) = sah_cost else {
        return Ok((bvh, choice));
    };
    choice.against_sah_tree = Some((cost, sah_cost));
    if sah_cost < cost {
        choice.kept_sah_tree = true;
        drop(bvh);
        return Ok((ordered(sah, rays, hits, config), choice));
    }
    Ok((bvh, choice))
}

/// The SRDH tree of [`srdh_stage`], with its training cost, before it is
/// weighed against the SAH tree.
fn restructured(
    triangles: &[Triangle],
    sah: &Bvh,
    rays: &[Ray],
    hits: &AllHits,
    config: &BakeConfig,
) -> Result<(Bvh, f64, TopChoice), BuildError> {
    // A tree shaped with `lr` keeps the configuration's kernel re-choice.
    let shaped_with = |kernels: KernelSet| {
        let srdh = config.srdh.with_kernels(kernels);
        let (mut bvh, choice) = build_srdh_reported(triangles, sah, rays, hits, &srdh)?;
        config.choose_kernels(&mut bvh, rays, hits);
        Ok::<_, BuildError>((training_cost(&bvh, rays, hits, config), bvh, choice, kernels))
    };
    if config.srdh.top_kernels == TopKernels::Same {
        let (cost, bvh, choice, _) = shaped_with(config.srdh.kernels)?;
        return Ok((bvh, cost, choice));
    }
    let (all, lr) = rayon::join(|| shaped_with(KernelSet::All), || shaped_with(KernelSet::Lr));
    let (all, lr) = (all?, lr?);
    let by_kernel_set = vec![(KernelSet::All, all.0), (KernelSet::Lr, lr.0)];
    // The first of equals: the tree shaped with `all`.
    let (cost, bvh, mut choice, set) = if lr.0 < all.0 { lr } else { all };
    choice.shaped_with = set;
    choice.by_kernel_set = by_kernel_set;
    Ok((bvh, cost, choice))
}

/// The box and triangle tests of `rays` through `bvh`, priced at the
/// build's costs: the SRDH paper's `C(root, r)` summed over the rays, which
/// the traversal's counts equal (the kernels' tests check it), so the rays
/// are traced rather than the model solved, for a fraction of the time.
/// A ray's hits end it only where `hits` records them: all of them, or
/// those an occlusion filter accepted ([`bake_with_rays_filtered`](crate::bake::bake_with_rays_filtered)).
fn training_cost(bvh: &Bvh, rays: &[Ray], hits: &AllHits, config: &BakeConfig) -> f64 {
    // The binary traversal's counts alone: the wide tree is not priced.
    let view = bvh.view();
    let (nodes, triangles) = rays
        .par_iter()
        .enumerate()
        .map(|(r, ray)| {
            let stats = occluded_counted_filtered(&view, ray, |hit| hits.hits_triangle(r, hit.primitive)).1;
            (stats.nodes, stats.triangles)
        })
        .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    let costs = config.costs();
    costs.box_test * nodes as f64 + costs.triangle_test * triangles as f64
}

/// Shape a trained tree's wide nodes from its training `rays` as `config`
/// says ([`WideOpening`], [`WideOrder`]): the last step of every trained
/// bake. The binary tree and the answers stay as they are.
pub fn finish_wide(bvh: &mut Bvh, rays: &[Ray], config: &BakeConfig) {
    if config.wide_opening == WideOpening::Rays {
        bvh.collapse_by_visits(rays);
    }
    if config.wide_order == WideOrder::Rays {
        bvh.choose_wide_orders(rays);
    }
}

/// Stages 2 and 3 on the training `rays`, whose hits `filter` rejects are
/// not recorded, timed into `times` (for `Ordered` and `Srdh`).
pub(crate) fn trained_stages(
    triangles: &[Triangle],
    sah: &Bvh,
    rays: &[Ray],
    config: &BakeConfig,
    filter: &(dyn Fn(Hit) -> bool + Sync),
    mut times: BakeTimes,
) -> Result<(Bvh, BakeTimes), BuildError> {
    times.train_rays = rays.len();
    let start = Instant::now();
    let hits = AllHits::trace_filtered(sah, rays, filter);
    times.all_hits_s = start.elapsed().as_secs_f64();
    times.train_rays_occluded = hits.occluded_rays();
    let start = Instant::now();
    let mut bvh = match config.method {
        Method::Ordered => ordered(sah, rays, &hits, config),
        _ => {
            let (bvh, choice) = srdh_stage(triangles, sah, rays, &hits, config)?;
            times.top_kept = Some(choice);
            bvh
        }
    };
    finish_wide(&mut bvh, rays, config);
    times.final_s = start.elapsed().as_secs_f64();
    Ok((bvh, times))
}
