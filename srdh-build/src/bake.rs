//! The three-stage bake, as one call: what `srdh bake --method` runs and what
//! the benchmark composes stage by stage.

use crate::allhits::AllHits;
use crate::kernels::{choose_kernels, Costs};
use crate::raygen::shadow_rays;
use crate::sah::{build_sah, BuildError};
use crate::scene::Scene;
use crate::srdh::{build_srdh_reported, Fallback, KernelSet, SrdhConfig, TopChoice, TopKernels};
use crate::tree::Bvh;
use crate::wide::{WideOpening, WideOrder};
use rayon::prelude::*;
use srdh_core::{occluded_counted, Ray, Triangle};
use std::time::Instant;

/// How a blob's tree and kernels are made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Stage 1 only: the SAH tree, every node left-first.
    Sah,
    /// The SAH tree with each node's kernel chosen from the training rays
    /// (one tree can serve radiance and shadow rays).
    Ordered,
    /// All three stages: the SRDH tree and kernels.
    Srdh,
}

/// Parameters of a bake.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BakeConfig {
    /// What to bake.
    pub method: Method,
    /// Resolution of the training pre-render (N×N), for `Ordered` and `Srdh`.
    pub train_res: u32,
    /// Seed of the training render's area-light samples.
    pub train_seed: u64,
    /// Kernels to choose from.
    pub kernels: KernelSet,
    /// Build parameters (SAH ones included).
    pub srdh: SrdhConfig,
    /// Rounds of bottom-up kernel re-choice on the finished tree.
    pub kernel_passes: usize,
    /// Which binary nodes the wide nodes merge (trained bakes).
    pub wide_opening: WideOpening,
    /// Where the wide tree's child orders come from (trained bakes).
    pub wide_order: WideOrder,
}

impl Default for BakeConfig {
    fn default() -> Self {
        BakeConfig {
            method: Method::Srdh,
            train_res: 16,
            train_seed: 1,
            kernels: KernelSet::All,
            srdh: SrdhConfig::default(),
            kernel_passes: 2,
            wide_opening: WideOpening::default(),
            wide_order: WideOrder::default(),
        }
    }
}

impl BakeConfig {
    /// Re-choose `bvh`'s kernels from `rays` (whose hits are `hits`) with
    /// this configuration's kernels, costs and passes (none: unchanged).
    fn choose_kernels(&self, bvh: &mut Bvh, rays: &[Ray], hits: &AllHits) {
        if self.kernel_passes > 0 {
            choose_kernels(bvh, rays, hits, self.kernels, self.costs(), self.kernel_passes);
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
    let fallback = config.srdh.fallback == Fallback::Ordered;
    // From the start: the tops' shaping leaves a core idle at times. Made
    // alongside the re-choice instead, it cost the demo more time. Only its
    // cost is kept: the tree, a copy of the SAH tree, is made again in the
    // rare case it wins rather than held while the restructured tree is
    // (at 10M triangles the stage peaked at 3.29 GB holding it, 3.00–3.23 GB
    // so; 2.62 GB without the fallback).
    let (restructured, sah_cost) = rayon::join(
        || restructured(triangles, sah, rays, hits, config),
        || fallback.then(|| training_cost(&ordered(sah, rays, hits, config), rays, config)),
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
    let shaped_with = |kernels: KernelSet| {
        let srdh = SrdhConfig {
            kernels,
            ..config.srdh
        };
        let (mut bvh, choice) = build_srdh_reported(triangles, sah, rays, hits, &srdh)?;
        config.choose_kernels(&mut bvh, rays, hits);
        Ok::<_, BuildError>((training_cost(&bvh, rays, config), bvh, choice, kernels))
    };
    if config.kernels == KernelSet::Lr || config.srdh.top_kernels == TopKernels::Same {
        let (cost, bvh, choice, _) = shaped_with(config.kernels)?;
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
fn training_cost(bvh: &Bvh, rays: &[Ray], config: &BakeConfig) -> f64 {
    // The binary traversal's counts alone: the wide tree is not priced.
    let view = bvh.view();
    let (nodes, triangles) = rays
        .par_iter()
        .map(|ray| {
            let stats = occluded_counted(&view, ray).1;
            (stats.nodes, stats.triangles)
        })
        .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    let costs = config.costs();
    costs.box_test * nodes as f64 + costs.triangle_test * triangles as f64
}

/// Wall-clock seconds of each stage of a bake; zero for stages the method
/// skips.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BakeTimes {
    /// Stage 1, the SAH build.
    pub sah_s: f64,
    /// The training pre-render (primary rays through the SAH tree); zero
    /// when the training rays are given ([`bake_with_rays_timed`]).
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
    /// (`srdh` only).
    pub top_kept: Option<TopChoice>,
}

/// Bake `scene` with `config`: the SAH tree, and for the ray-driven methods
/// the training render and its all-hits trace.
///
/// # Errors
/// A failed build.
pub fn bake(scene: &Scene, config: &BakeConfig) -> Result<Bvh, BuildError> {
    bake_timed(scene, config).map(|(bvh, _)| bvh)
}

/// [`bake`], also timing each stage.
///
/// # Errors
/// A failed build.
pub fn bake_timed(scene: &Scene, config: &BakeConfig) -> Result<(Bvh, BakeTimes), BuildError> {
    let (sah, mut times) = sah_stage(&scene.triangles, config)?;
    if config.method == Method::Sah {
        return Ok((sah, times));
    }
    let start = Instant::now();
    let rays = shadow_rays(scene, &sah.view(), config.train_res, config.train_seed);
    times.train_rays_s = start.elapsed().as_secs_f64();
    trained_stages(&scene.triangles, &sah, &rays, config, times)
}

/// Bake `triangles` with `config`, trained on `rays` instead of a
/// pre-render: a renderer's own representative shadow rays (origin, then
/// `direction` scaled so that `t` runs over the segment, as in a `*.rays`
/// file), for a scene `srdh` has no camera or lights of. `config`'s
/// `train_res` and `train_seed` are not read, nor `rays` by [`Method::Sah`].
/// The same rays give the same tree as [`bake`] trained on them.
///
/// ```
/// use srdh_build::bake::{bake_with_rays, BakeConfig};
/// use srdh_core::{occluded, Ray, Triangle};
/// // A floor, and above it a panel that shadows its middle from the light.
/// let triangles = [
///     Triangle::new([-4.0, 0.0, -4.0], [4.0, 0.0, -4.0], [4.0, 0.0, 4.0]),
///     Triangle::new([-4.0, 0.0, -4.0], [4.0, 0.0, 4.0], [-4.0, 0.0, 4.0]),
///     Triangle::new([-1.0, 2.0, -1.0], [1.0, 2.0, -1.0], [0.0, 2.0, 1.0]),
/// ];
/// let light = [0.0f32, 5.0, 0.0];
/// // The renderer's shadow rays: from floor points to the light.
/// let rays: Vec<Ray> = (0..64)
///     .map(|i| {
///         let origin = [(i % 8) as f32 - 3.5, 1e-3, (i / 8) as f32 - 3.5];
///         let to_light = [light[0] - origin[0], light[1] - origin[1], light[2] - origin[2]];
///         Ray::new(origin, to_light, 0.0, 1.0 - 1e-4)
///     })
///     .collect();
/// let bvh = bake_with_rays(&triangles, &rays, &BakeConfig::default())?;
/// // Under the panel's middle the light is blocked; at a corner it is not.
/// let up = |x: f32, z: f32| Ray::new([x, 1e-3, z], [-x, 5.0, -z], 0.0, 1.0 - 1e-4);
/// assert!(occluded(&bvh.view(), &up(0.1, 0.1)));
/// assert!(!occluded(&bvh.view(), &up(3.5, 3.5)));
/// # Ok::<(), srdh_build::sah::BuildError>(())
/// ```
///
/// # Errors
/// A failed build.
pub fn bake_with_rays(triangles: &[Triangle], rays: &[Ray], config: &BakeConfig) -> Result<Bvh, BuildError> {
    bake_with_rays_timed(triangles, rays, config).map(|(bvh, _)| bvh)
}

/// [`bake_with_rays`], also timing each stage.
///
/// # Errors
/// A failed build.
pub fn bake_with_rays_timed(
    triangles: &[Triangle],
    rays: &[Ray],
    config: &BakeConfig,
) -> Result<(Bvh, BakeTimes), BuildError> {
    let (sah, times) = sah_stage(triangles, config)?;
    if config.method == Method::Sah {
        return Ok((sah, times));
    }
    trained_stages(triangles, &sah, rays, config, times)
}

/// Stage 1, timed.
fn sah_stage(triangles: &[Triangle], config: &BakeConfig) -> Result<(Bvh, BakeTimes), BuildError> {
    let start = Instant::now();
    let sah = build_sah(triangles, &config.srdh.sah)?;
    let times = BakeTimes {
        sah_s: start.elapsed().as_secs_f64(),
        ..BakeTimes::default()
    };
    Ok((sah, times))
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

/// Stages 2 and 3 on the training `rays`, timed into `times`.
fn trained_stages(
    triangles: &[Triangle],
    sah: &Bvh,
    rays: &[Ray],
    config: &BakeConfig,
    mut times: BakeTimes,
) -> Result<(Bvh, BakeTimes), BuildError> {
    times.train_rays = rays.len();
    let start = Instant::now();
    let hits = AllHits::trace(sah, rays);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kernels::model_costs;
    use crate::scene::{Camera, Light};
    use srdh_core::Triangle;

    /// A 3,000-triangle city, its SAH tree under `config`, the rays of its
    /// `config.train_res` pre-render and their hits.
    fn trained_city(seed: u64, config: &BakeConfig) -> (Scene, Bvh, Vec<Ray>, AllHits) {
        let scene = crate::procedural::city(3000, seed);
        let sah = build_sah(&scene.triangles, &config.srdh.sah).unwrap();
        let rays = shadow_rays(&scene, &sah.view(), config.train_res, config.train_seed);
        let hits = AllHits::trace(&sah, &rays);
        (scene, sah, rays, hits)
    }

    /// With both shapings the stage keeps, of the tree shaped with `all` and
    /// the one shaped with `lr` (both with kernels re-chosen from all four),
    /// the one whose training rays cost less, and reports both costs.
    #[test]
    fn both_shapings_keep_the_tree_the_training_rays_find_cheaper() {
        let mut kept_lr = 0;
        for seed in 0..6 {
            // The restructured trees only: the fallback has its own test.
            let config = BakeConfig {
                train_res: 8,
                srdh: SrdhConfig {
                    fallback: Fallback::None,
                    ..SrdhConfig::default()
                },
                ..BakeConfig::default()
            };
            let (scene, sah, rays, hits) = trained_city(seed, &config);
            let training_cost =
                |bvh: &Bvh| model_costs(bvh, &rays, &hits, config.costs()).iter().sum::<f64>();
            let shaped = |kernels: KernelSet| {
                let srdh = SrdhConfig {
                    kernels,
                    ..config.srdh
                };
                let mut bvh = crate::srdh::build_srdh(&scene.triangles, &sah, &rays, &hits, &srdh).unwrap();
                // The re-choice the stage runs: from all four kernels.
                config.choose_kernels(&mut bvh, &rays, &hits);
                bvh
            };
            let (by_all, by_lr) = (shaped(KernelSet::All), shaped(KernelSet::Lr));
            let both = BakeConfig {
                srdh: SrdhConfig {
                    top_kernels: TopKernels::Both,
                    ..config.srdh
                },
                ..config
            };
            let (bvh, choice) = srdh_stage(&scene.triangles, &sah, &rays, &hits, &both).unwrap();
            let costs = [training_cost(&by_all), training_cost(&by_lr)];
            assert_eq!(
                choice.by_kernel_set,
                vec![(KernelSet::All, costs[0]), (KernelSet::Lr, costs[1])],
                "seed {seed}"
            );
            let expected = if costs[1] < costs[0] {
                (&by_lr, KernelSet::Lr)
            } else {
                (&by_all, KernelSet::All)
            };
            assert_eq!(choice.shaped_with, expected.1, "seed {seed}");
            assert!(
                bvh.nodes() == expected.0.nodes(),
                "seed {seed}: not the cheaper tree"
            );
            assert_eq!(bvh.source_index(), expected.0.source_index(), "seed {seed}");
            kept_lr += usize::from(expected.1 == KernelSet::Lr);
            // The default and the `lr` kernels shape one tree.
            let (same, choice) = srdh_stage(&scene.triangles, &sah, &rays, &hits, &config).unwrap();
            assert!(same.nodes() == by_all.nodes() && choice.by_kernel_set.is_empty());
            let lr_only = BakeConfig {
                kernels: KernelSet::Lr,
                ..both
            };
            let (_, choice) = srdh_stage(&scene.triangles, &sah, &rays, &hits, &lr_only).unwrap();
            assert!(choice.by_kernel_set.is_empty() && choice.shaped_with == KernelSet::Lr);
        }
        // The seeds are chosen so that each shaping wins somewhere.
        assert!(
            (1..6).contains(&kept_lr),
            "the lr-shaped tree was kept {kept_lr} times of 6"
        );
    }

    /// The stage keeps the SAH tree with kernels chosen from the rays (the
    /// `ordered` tree) exactly where it costs the training rays less than
    /// the restructured tree, and reports both costs; `Fallback::None`
    /// keeps the restructured tree.
    #[test]
    fn the_sah_tree_is_kept_where_the_training_rays_find_it_cheaper() {
        let mut kept = 0;
        for seed in 15..=18 {
            let config = BakeConfig {
                train_res: 8,
                ..BakeConfig::default()
            };
            let (scene, sah, rays, hits) = trained_city(seed, &config);
            let without = BakeConfig {
                srdh: SrdhConfig {
                    fallback: Fallback::None,
                    ..config.srdh
                },
                ..config
            };
            let (restructured, choice) = srdh_stage(&scene.triangles, &sah, &rays, &hits, &without).unwrap();
            assert!(choice.against_sah_tree.is_none() && !choice.kept_sah_tree);
            let sah_ordered = ordered(&sah, &rays, &hits, &config);
            // The costs as the paper's model gives them, not as the stage counts them.
            let cost = |bvh: &Bvh| model_costs(bvh, &rays, &hits, config.costs()).iter().sum::<f64>();
            let costs = (cost(&restructured), cost(&sah_ordered));
            let (bvh, choice) = srdh_stage(&scene.triangles, &sah, &rays, &hits, &config).unwrap();
            assert_eq!(choice.against_sah_tree, Some(costs), "seed {seed}");
            assert_eq!(choice.kept_sah_tree, costs.1 < costs.0, "seed {seed}");
            let expected = if choice.kept_sah_tree {
                &sah_ordered
            } else {
                &restructured
            };
            assert!(bvh.nodes() == expected.nodes(), "seed {seed}");
            assert_eq!(bvh.source_index(), expected.source_index(), "seed {seed}");
            kept += usize::from(choice.kept_sah_tree);
        }
        // The seeds are chosen so that the fallback happens, and not always.
        assert!((1..4).contains(&kept), "the SAH tree was kept {kept} times of 4");
    }

    /// A pre-render's rays, given, bake exactly the tree the pre-render does,
    /// for every method; the times say where the rays came from.
    #[test]
    fn given_training_rays_bake_the_tree_their_render_bakes() {
        let pre_render = BakeConfig {
            train_res: 8,
            ..BakeConfig::default()
        };
        let (scene, _, rays, hits) = trained_city(2, &pre_render);
        for method in [Method::Sah, Method::Ordered, Method::Srdh] {
            let config = BakeConfig { method, ..pre_render };
            let (rendered, rendered_times) = bake_timed(&scene, &config).unwrap();
            let (given, given_times) = bake_with_rays_timed(&scene.triangles, &rays, &config).unwrap();
            assert!(given.nodes() == rendered.nodes(), "{method:?}");
            assert_eq!(given.source_index(), rendered.source_index(), "{method:?}");
            assert_eq!(given_times.train_rays_s, 0.0);
            let counts = |t: &BakeTimes| (t.train_rays, t.train_rays_occluded);
            assert_eq!(counts(&given_times), counts(&rendered_times), "{method:?}");
            if method == Method::Sah {
                assert_eq!(counts(&given_times), (0, 0));
            } else {
                assert_eq!(counts(&given_times), (rays.len(), hits.occluded_rays()));
                assert!((1..rays.len()).contains(&hits.occluded_rays()), "{method:?}");
            }
        }
        // Rays of nothing in the scene still bake a valid tree of it.
        let elsewhere: Vec<Ray> = (0..50)
            .map(|i| Ray::new([1e6 + i as f32, 1e6, 1e6], [0.0, 1.0, 0.0], 0.0, 1.0))
            .collect();
        let (bvh, times) =
            bake_with_rays_timed(&scene.triangles, &elsewhere, &BakeConfig::default()).unwrap();
        assert_eq!((times.train_rays, times.train_rays_occluded), (50, 0));
        assert_eq!(bvh.triangles().len(), scene.triangles.len());
    }

    #[test]
    fn every_method_bakes_empty_and_degenerate_scenes() {
        let camera = Camera {
            eye: [0.0, 0.0, 5.0],
            target: [0.0; 3],
            up: [0.0, 1.0, 0.0],
            fov_y_deg: 60.0,
        };
        let lights = vec![Light::Point {
            position: [0.0, 3.0, 0.0],
        }];
        let sliver = Triangle::new([0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]);
        for triangles in [vec![], vec![sliver; 3]] {
            let scene = Scene {
                triangles,
                camera,
                lights: lights.clone(),
            };
            for method in [Method::Sah, Method::Ordered, Method::Srdh] {
                let bvh = bake(
                    &scene,
                    &BakeConfig {
                        method,
                        ..BakeConfig::default()
                    },
                )
                .unwrap();
                assert_eq!(bvh.triangles().len(), scene.triangles.len(), "{method:?}");
            }
        }
    }
}
