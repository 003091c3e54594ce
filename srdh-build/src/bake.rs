//! The three-stage bake, as one call: what `srdh bake --method` runs and what
//! the benchmark composes stage by stage.

use crate::allhits::AllHits;
use crate::auto::AutoReport;
/// The build's errors, re-exported where they used to be defined.
pub use crate::error::{BuildError, IndexError};
use crate::kernels::{choose_kernels, Costs};
use crate::provenance::{of_bake, Training};
use crate::raygen::shadow_rays;
use crate::sah::build_sah;
use crate::scene::Scene;
use crate::srdh::{
    build_srdh_reported, Fallback, HitExponents, KernelAxes, KernelSet, SrdhConfig, TopChoice, TopKernels,
};
use crate::tree::Bvh;
use crate::wide::{WideOpening, WideOrder};
use rayon::prelude::*;
use srdh_core::{occluded_counted_filtered, Hit, Ray, Triangle};
use std::time::Instant;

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
/// those an occlusion filter accepted ([`bake_with_rays_filtered`]).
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
    /// (`srdh`, and `auto` where it kept an SRDH tree).
    pub top_kept: Option<TopChoice>,
    /// What auto weighed and kept (`auto` only); with it, the times above
    /// sum every training set's and the validation render's.
    pub auto: Option<AutoReport>,
}

/// Bake `scene` with `config`: the SAH tree, and for the ray-driven methods
/// the training render and its all-hits trace ([`Method::Auto`]: see
/// [`crate::auto`]). The tree's provenance records the bake
/// ([`crate::provenance`]).
///
/// # Errors
/// A failed build or a conflicting configuration ([`BakeConfig::check`]).
pub fn bake(scene: &Scene, config: &BakeConfig) -> Result<Bvh, BuildError> {
    bake_timed(scene, config).map(|(bvh, _)| bvh)
}

/// [`bake`], also timing each stage.
///
/// # Errors
/// A failed build or a conflicting configuration.
pub fn bake_timed(scene: &Scene, config: &BakeConfig) -> Result<(Bvh, BakeTimes), BuildError> {
    config.check()?;
    if config.method == Method::Auto {
        let (bvh, mut times, report) = crate::auto::bake_scene(scene, config)?;
        times.auto = Some(report);
        return Ok((bvh, times));
    }
    let (sah, mut times) = sah_stage(&scene.triangles, config)?;
    let (mut bvh, times, training) = if config.method == Method::Sah {
        (sah, times, Training::None)
    } else {
        let start = Instant::now();
        let rays = shadow_rays(scene, &sah.view(), config.train_res, config.train_seed);
        times.train_rays_s = start.elapsed().as_secs_f64();
        let (bvh, times) = trained_stages(&scene.triangles, &sah, &rays, config, &|_| true, times)?;
        let training = Training::PreRender {
            res: config.train_res,
            seed: config.train_seed,
        };
        (bvh, times, training)
    };
    bvh.set_provenance(of_bake(config, &times, None, training));
    Ok((bvh, times))
}

/// Bake `triangles` with `config`, trained on `rays` instead of a
/// pre-render: a renderer's own representative shadow rays (origin, then
/// `direction` scaled so that `t` runs over the segment, as in a `*.rays`
/// file), for a scene `srdh` has no camera or lights of. `config`'s
/// `train_res` and `train_seed` are not read, nor `rays` by [`Method::Sah`];
/// [`Method::Auto`] sets part of them apart to validate on
/// ([`crate::auto::auto_from_rays`]). The same rays give the same tree as
/// [`bake`] trained on them.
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
/// # Ok::<(), srdh_build::Error>(())
/// ```
///
/// # Errors
/// A failed build.
pub fn bake_with_rays(triangles: &[Triangle], rays: &[Ray], config: &BakeConfig) -> Result<Bvh, BuildError> {
    bake_with_rays_timed(triangles, rays, config).map(|(bvh, _)| bvh)
}

/// The triangles of an indexed mesh, in `indices` order: triangle `i` has
/// the corners `positions[indices[i][0]]`, `positions[indices[i][1]]`,
/// `positions[indices[i][2]]`. Positions are `[f32; 3]` or glam's `Vec3`,
/// indices `[u32; 3]` or glam's `UVec3`.
///
/// # Errors
/// An [`IndexError`] naming the first triangle with an index past the last
/// position, and that index.
pub fn indexed_triangles(
    positions: &[impl Copy + Into<[f32; 3]>],
    indices: &[impl Copy + Into<[u32; 3]>],
) -> Result<Vec<Triangle>, IndexError> {
    indices
        .iter()
        .enumerate()
        .map(|(triangle, &corners)| {
            let corners: [u32; 3] = corners.into();
            let corner = |k: usize| {
                positions
                    .get(corners[k] as usize)
                    .map(|&p| p.into())
                    .ok_or(IndexError {
                        triangle,
                        index: corners[k],
                        positions: positions.len(),
                    })
            };
            Ok(Triangle::new(corner(0)?, corner(1)?, corner(2)?))
        })
        .collect()
}

/// [`bake_with_rays`] for an indexed mesh, as a renderer or glTF holds it:
/// `positions` and, per triangle, three indices into them
/// ([`indexed_triangles`]). The blob's triangles are in `indices` order
/// (their input index is the position in `indices`).
///
/// ```
/// use srdh_build::{bake_indexed, BakeConfig};
/// use srdh_core::{occluded, Ray};
/// // A unit square at z = 1, two triangles sharing an edge.
/// let positions = [[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 1.0], [0.0, 1.0, 1.0]];
/// let indices = [[0, 1, 2], [0, 2, 3]];
/// let rays: Vec<Ray> = (0..16)
///     .map(|i| Ray::new([(i % 4) as f32 * 0.3, (i / 4) as f32 * 0.3, 0.0], [0.0, 0.0, 2.0], 0.0, 1.0))
///     .collect();
/// let bvh = bake_indexed(&positions, &indices, &rays, &BakeConfig::default())?;
/// assert!(occluded(&bvh.view(), &rays[5]));
/// // An index past the last position is an error naming the triangle.
/// let err = bake_indexed(&positions, &[[0, 1, 4]], &rays, &BakeConfig::default()).unwrap_err();
/// assert_eq!(err.to_string(), "triangle 0 (0-based) refers to position 4, and there are 4");
/// # Ok::<(), srdh_build::Error>(())
/// ```
///
/// # Errors
/// [`BuildError::Index`], and what [`bake_with_rays`] reports.
pub fn bake_indexed(
    positions: &[impl Copy + Into<[f32; 3]>],
    indices: &[impl Copy + Into<[u32; 3]>],
    rays: &[Ray],
    config: &BakeConfig,
) -> Result<Bvh, BuildError> {
    bake_with_rays(&indexed_triangles(positions, indices)?, rays, config)
}

/// [`bake_with_rays`], also timing each stage.
///
/// # Errors
/// A failed build or a conflicting configuration.
pub fn bake_with_rays_timed(
    triangles: &[Triangle],
    rays: &[Ray],
    config: &BakeConfig,
) -> Result<(Bvh, BakeTimes), BuildError> {
    config.check()?;
    if config.method == Method::Auto {
        let (bvh, mut times, report) = crate::auto::bake_rays(triangles, rays, None, config)?;
        times.auto = Some(report);
        return Ok((bvh, times));
    }
    let (sah, times) = sah_stage(triangles, config)?;
    let (mut bvh, times, training) = if config.method == Method::Sah {
        (sah, times, Training::None)
    } else {
        let (bvh, times) = trained_stages(triangles, &sah, rays, config, &|_| true, times)?;
        (bvh, times, Training::Given)
    };
    bvh.set_provenance(of_bake(config, &times, None, training));
    Ok((bvh, times))
}

/// [`bake_with_rays`] for a scene traced with an occlusion filter
/// ([`srdh_core::occluded_filtered`]; a hit's primitive id is its position
/// in `triangles`): the training rays' hits that `filter` rejects are not
/// recorded (stage 2), so the SRDH build, the kernel choice and the
/// fallback's pricing see those triangles as transparent to those rays,
/// and shape the tree for the traversal the filter makes. For a filter
/// that is a function of its [`Hit`], this prices exactly the filtered
/// traversal of the binary tree. The wide nodes' openings and orders are
/// still chosen from the unfiltered traversal. Answers do not depend on
/// it: any blob answers any filter.
///
/// # Errors
/// A failed build.
pub fn bake_with_rays_filtered(
    triangles: &[Triangle],
    rays: &[Ray],
    config: &BakeConfig,
    filter: &(dyn Fn(Hit) -> bool + Sync),
) -> Result<Bvh, BuildError> {
    let (sah, times) = sah_stage(triangles, config)?;
    let (mut bvh, times, training) = if config.method == Method::Sah {
        (sah, times, Training::None)
    } else {
        let (bvh, times) = trained_stages(triangles, &sah, rays, config, filter, times)?;
        (bvh, times, Training::Given)
    };
    bvh.set_provenance(of_bake(config, &times, None, training));
    Ok(bvh)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Camera, Light};
    use srdh_core::Triangle;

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
            for method in Method::ALL {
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
