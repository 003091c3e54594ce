//! [`Method::Auto`]: model no more than a scene needs.
//!
//! The candidates, simplest first: the SAH tree under its best fixed order
//! (no training), `ordered` (the SAH tree, kernels chosen from the training
//! rays), `srdh-lr` and `srdh-all` (the SRDH stage with the lr kernels and
//! with all four, as `srdh bench` makes its rows of those names). Each is
//! priced on validation rays that share no ray with the training rays, and
//! a richer candidate replaces the simpler one only where it saves more
//! than [`MARGIN`]; the training pre-render grows from [`FIRST_RES`],
//! doubling, up to the configuration's `train_res`, only while the kept
//! candidate's validation cost falls by that margin too. The kept tree is
//! the one an explicit bake of its method from the same rays makes.

use crate::allhits::AllHits;
use crate::config::{BakeConfig, Method};
use crate::error::{BuildError, ConfigError};
use crate::provenance::{of_bake, Training};
use crate::raygen::shadow_rays;
use crate::refit::{cost_per_ray, fixed_cost_per_ray, split_validation, with_fixed_order};
use crate::report::BakeTimes;
/// Auto's report and margin, re-exported where they used to be defined.
pub use crate::report::{AutoReport, Candidate, CandidateCost, Level, Validation, MARGIN};
use crate::sah::build_sah;
use crate::scene::Scene;
use crate::srdh::{KernelSet, TopChoice};
use crate::stages::{finish_wide, ordered, srdh_stage, trained_stages};
use crate::tree::Bvh;
use srdh_core::{Kernel, Ray, Triangle};
use std::time::Instant;

/// The first training pre-render auto tries (N×N), or `train_res` if that
/// is smaller: 8×8 is where the trained methods begin to pay on the shared
/// scenes (docs/results.md, "The training set size").
pub const FIRST_RES: u32 = 8;

/// About the size of the validation pre-render (N×N): four times the rays
/// of a 32×32 training render, so the candidates' costs differ by more
/// than the sample does, for a few milliseconds of rendering.
pub const VALIDATION_RES: u32 = 63;

/// Of `costs`, simplest first, the one kept: a richer candidate replaces
/// the kept one only where it costs more than `margin` less. The kept one
/// so costs at most `margin` more than any other (0 for none).
#[must_use]
pub fn simplest_within(costs: &[f64], margin: f64) -> usize {
    let mut kept = 0;
    for (i, &cost) in costs.iter().enumerate().skip(1) {
        if cost < costs[kept] - margin {
            kept = i;
        }
    }
    kept
}

/// The training resolutions auto tries up to `train_res`: [`FIRST_RES`]
/// (or `train_res`, if smaller), doubling, and `train_res` last.
#[must_use]
pub fn ladder(train_res: u32) -> Vec<u32> {
    let mut res = FIRST_RES.min(train_res);
    let mut out = vec![res];
    while res < train_res {
        res = res.saturating_mul(2).min(train_res);
        out.push(res);
    }
    out
}

/// The validation pre-render's size near `about` that shares no pixel
/// with an N×N render for any N of `training`: a pixel centre lies at
/// `(2k + 1) / 2N` of the image on each axis, and two such fractions of
/// N and V are equal only if N and V hold the same power of two, so V
/// takes the fewest factors of two that no N holds (odd, unless an N is).
#[must_use]
pub fn validation_res(about: u32, training: &[u32]) -> u32 {
    let twos = (0..u32::BITS)
        .find(|&t| training.iter().all(|&n| n == 0 || n.trailing_zeros() != t))
        .unwrap_or(0);
    (((about >> twos) | 1) << twos).max(1)
}

/// A candidate's tree, with the SRDH stage's report where it ran.
struct Trained {
    candidate: Candidate,
    bvh: Bvh,
    top: Option<TopChoice>,
}

/// The trained candidates from `rays`, simplest first.
fn train(
    triangles: &[Triangle],
    sah: &Bvh,
    rays: &[Ray],
    config: &BakeConfig,
    times: &mut BakeTimes,
) -> Result<(Vec<Trained>, usize), BuildError> {
    let start = Instant::now();
    let hits = AllHits::trace(sah, rays);
    times.all_hits_s += start.elapsed().as_secs_f64();
    let start = Instant::now();
    let srdh = |candidate: Candidate| {
        srdh_stage(triangles, sah, rays, &hits, &candidate.as_bake(config)).map(|(bvh, top)| Trained {
            candidate,
            bvh,
            top: Some(top),
        })
    };
    let ordered = Trained {
        candidate: Candidate::Ordered,
        bvh: ordered(sah, rays, &hits, config),
        top: None,
    };
    let mut trained = vec![ordered];
    match config.srdh.kernels {
        KernelSet::Lr => trained.push(srdh(Candidate::SrdhLr)?),
        KernelSet::All => {
            let (lr, all) = rayon::join(|| srdh(Candidate::SrdhLr), || srdh(Candidate::SrdhAll));
            trained.push(lr?);
            trained.push(all?);
        }
    }
    times.final_s += start.elapsed().as_secs_f64();
    Ok((trained, hits.occluded_rays()))
}

/// The best fixed order of `sah` on `validation` among `kernels`' (the
/// first of equals; every set starts with left-first), with its cost.
fn best_fixed(sah: &Bvh, kernels: KernelSet, validation: &[Ray]) -> (Kernel, f64) {
    let cost = |kernel| fixed_cost_per_ray(sah, kernel, validation);
    let mut best = (Kernel::LeftFirst, cost(Kernel::LeftFirst));
    for &kernel in kernels.kernels().iter().filter(|&&k| k != Kernel::LeftFirst) {
        let c = cost(kernel);
        if c < best.1 {
            best = (kernel, c);
        }
    }
    best
}

/// The kept tree of a level: the SAH tree under its order, or the trained
/// candidate's tree, with the rays it trained on.
enum KeptTree {
    Sah(Kernel),
    Trained(Box<Trained>, Vec<Ray>),
}

/// One training set: the N of its N×N pre-render (`None`: given rays), and
/// its rays.
type TrainingSet = (Option<u32>, Vec<Ray>);

/// What the ladder tried and kept.
struct Ran {
    levels: Vec<Level>,
    kept_level: usize,
    tree: KeptTree,
    margin_per_ray: f64,
}

/// The ladder: for each training set `training(i)` makes (`None`: no
/// more), the candidates trained and priced on `validation`, until one
/// saves no more than the margin over the last.
fn run(
    triangles: &[Triangle],
    sah: &Bvh,
    training: &mut dyn FnMut(usize, &mut BakeTimes) -> Option<TrainingSet>,
    validation: &[Ray],
    config: &BakeConfig,
    times: &mut BakeTimes,
) -> Result<Ran, BuildError> {
    let start = Instant::now();
    let (fixed_kernel, fixed_cost) = best_fixed(sah, config.srdh.kernels, validation);
    times.final_s += start.elapsed().as_secs_f64();
    let fixed = CandidateCost {
        candidate: Candidate::Sah(fixed_kernel),
        cost_per_ray: fixed_cost,
    };
    let margin_per_ray = MARGIN * fixed_cost;
    let mut levels: Vec<Level> = Vec::new();
    let mut kept: Option<(usize, KeptTree)> = None;
    while let Some((train_res, rays)) = training(levels.len(), times) {
        let (trained, occluded) = train(triangles, sah, &rays, config, times)?;
        let start = Instant::now();
        let mut candidates = vec![fixed];
        candidates.extend(trained.iter().map(|t| CandidateCost {
            candidate: t.candidate,
            cost_per_ray: cost_per_ray(&t.bvh, validation),
        }));
        times.final_s += start.elapsed().as_secs_f64();
        let costs: Vec<f64> = candidates.iter().map(|c| c.cost_per_ray).collect();
        let chosen = simplest_within(&costs, margin_per_ray);
        levels.push(Level {
            train_res,
            train_rays: rays.len(),
            train_rays_occluded: occluded,
            candidates,
            chosen,
        });
        if let Some((previous, _)) = &kept {
            if costs[chosen] >= levels[*previous].kept().cost_per_ray - margin_per_ray {
                break;
            }
        }
        let tree = if chosen == 0 {
            KeptTree::Sah(fixed_kernel)
        } else {
            // The trained candidates follow the SAH tree's order.
            let trained = trained
                .into_iter()
                .nth(chosen - 1)
                .ok_or(BuildError::AutoKeptUntrained { candidate: chosen })?;
            KeptTree::Trained(Box::new(trained), rays)
        };
        kept = Some((levels.len() - 1, tree));
    }
    let (kept_level, tree) = kept.ok_or(ConfigError::NoTrainingSet {
        setting: "auto's training ladder",
    })?;
    Ok(Ran {
        levels,
        kept_level,
        tree,
        margin_per_ray,
    })
}

/// Finish the kept tree as its explicit bake would: the SAH tree under its
/// order, or the trained tree with its wide nodes shaped from its rays.
fn finish(sah: &Bvh, tree: KeptTree, config: &BakeConfig, times: &mut BakeTimes) -> Bvh {
    match tree {
        KeptTree::Sah(kernel) => {
            times.train_rays = 0;
            times.train_rays_occluded = 0;
            with_fixed_order(sah, kernel)
        }
        KeptTree::Trained(trained, rays) => {
            let mut bvh = trained.bvh;
            let start = Instant::now();
            finish_wide(&mut bvh, &rays, config);
            times.final_s += start.elapsed().as_secs_f64();
            times.top_kept = trained.top;
            bvh
        }
    }
}

/// Auto from pre-renders of `scene` (whose SAH tree under
/// `config.srdh.sah` is `sah`): training at each resolution of
/// [`ladder`]`(config.train_res)` with `config.train_seed`, validation on a
/// [`validation_res`] pre-render with the next seed. The times leave out
/// the SAH build's.
///
/// # Errors
/// A failed build or a conflicting configuration.
pub fn auto_from_scene(
    scene: &Scene,
    sah: &Bvh,
    config: &BakeConfig,
) -> Result<(Bvh, BakeTimes, AutoReport), BuildError> {
    config.check()?;
    let mut times = BakeTimes::default();
    let resolutions = ladder(config.train_res);
    let res = validation_res(VALIDATION_RES, &resolutions);
    let seed = config.train_seed.wrapping_add(1);
    let start = Instant::now();
    let validation = shadow_rays(scene, &sah.view(), res, seed);
    times.train_rays_s += start.elapsed().as_secs_f64();
    let mut training = |i: usize, times: &mut BakeTimes| {
        let &res = resolutions.get(i)?;
        let start = Instant::now();
        let rays = shadow_rays(scene, &sah.view(), res, config.train_seed);
        times.train_rays_s += start.elapsed().as_secs_f64();
        Some((Some(res), rays))
    };
    let Ran {
        levels,
        kept_level,
        tree,
        margin_per_ray,
    } = run(
        &scene.triangles,
        sah,
        &mut training,
        &validation,
        config,
        &mut times,
    )?;
    let level = &levels[kept_level];
    times.train_rays = level.train_rays;
    times.train_rays_occluded = level.train_rays_occluded;
    let bvh = finish(sah, tree, config, &mut times);
    let report = AutoReport {
        kept_level,
        validation: Validation::PreRender { res, seed },
        validation_rays: validation.len(),
        margin_per_ray,
        final_train_rays: times.train_rays,
        levels,
    };
    Ok((bvh, times, report))
}

/// Auto trained on given `rays` (no pre-render, so one training set),
/// priced on `validation`, or without it on the rays [`split_validation`]
/// sets apart, the candidates then trained on the rest and the kept
/// method baked again from all of `rays`. The times leave out the SAH
/// build's.
///
/// # Errors
/// A failed build or a conflicting configuration.
pub fn auto_from_rays(
    triangles: &[Triangle],
    sah: &Bvh,
    rays: &[Ray],
    validation: Option<&[Ray]>,
    config: &BakeConfig,
) -> Result<(Bvh, BakeTimes, AutoReport), BuildError> {
    config.check()?;
    let mut times = BakeTimes::default();
    let split;
    let (train_on, validation, source) = match validation {
        Some(given) => (rays, given, Validation::Given),
        None => {
            split = split_validation(rays);
            (&split.0[..], &split.1[..], Validation::Split)
        }
    };
    let mut training = |i: usize, _: &mut BakeTimes| (i == 0).then(|| (None, train_on.to_vec()));
    let Ran {
        levels,
        kept_level,
        tree,
        margin_per_ray,
    } = run(triangles, sah, &mut training, validation, config, &mut times)?;
    let kept = levels[kept_level].kept().candidate;
    let bvh = match tree {
        KeptTree::Trained(..) if source == Validation::Split => {
            // The choice is of a method; its tree learns from every ray.
            let (bvh, again) = trained_stages(
                triangles,
                sah,
                rays,
                &kept.as_bake(config),
                &|_| true,
                BakeTimes::default(),
            )?;
            times.all_hits_s += again.all_hits_s;
            times.final_s += again.final_s;
            times.train_rays = again.train_rays;
            times.train_rays_occluded = again.train_rays_occluded;
            times.top_kept = again.top_kept;
            bvh
        }
        tree => {
            times.train_rays = levels[kept_level].train_rays;
            times.train_rays_occluded = levels[kept_level].train_rays_occluded;
            finish(sah, tree, config, &mut times)
        }
    };
    let report = AutoReport {
        kept_level,
        validation: source,
        validation_rays: validation.len(),
        margin_per_ray,
        final_train_rays: times.train_rays,
        levels,
    };
    Ok((bvh, times, report))
}

/// [`Method::Auto`] on `scene` from its pre-renders, as
/// [`crate::bake::bake`] runs it (the provenance written), with the report.
///
/// # Errors
/// A failed build or a conflicting configuration.
pub fn bake_auto(scene: &Scene, config: &BakeConfig) -> Result<(Bvh, AutoReport), BuildError> {
    bake_scene(scene, config).map(|(bvh, _, report)| (bvh, report))
}

/// [`Method::Auto`] on `triangles` trained on `rays` and priced on
/// `validation` (or on a part split off `rays`), with the report: what
/// [`crate::bake::bake_with_rays`] runs, with validation rays of the
/// caller's choosing (another view's, say).
///
/// # Errors
/// A failed build or a conflicting configuration.
pub fn bake_auto_with_rays(
    triangles: &[Triangle],
    rays: &[Ray],
    validation: Option<&[Ray]>,
    config: &BakeConfig,
) -> Result<(Bvh, AutoReport), BuildError> {
    bake_rays(triangles, rays, validation, config).map(|(bvh, _, report)| (bvh, report))
}

/// [`bake_auto`], timed, the SAH build included.
pub(crate) fn bake_scene(
    scene: &Scene,
    config: &BakeConfig,
) -> Result<(Bvh, BakeTimes, AutoReport), BuildError> {
    let config = auto(config);
    config.check()?;
    let start = Instant::now();
    let sah = build_sah(&scene.triangles, &config.srdh.sah)?;
    let sah_s = start.elapsed().as_secs_f64();
    let (mut bvh, mut times, report) = auto_from_scene(scene, &sah, &config)?;
    times.sah_s = sah_s;
    let level = &report.levels[report.kept_level];
    let source = match level.train_res {
        Some(res) if level.kept().candidate.is_trained() => Training::PreRender {
            res,
            seed: config.train_seed,
        },
        _ => Training::None,
    };
    bvh.set_provenance(of_bake(&config, &times, Some(&report), source));
    Ok((bvh, times, report))
}

/// [`bake_auto_with_rays`], timed, the SAH build included.
pub(crate) fn bake_rays(
    triangles: &[Triangle],
    rays: &[Ray],
    validation: Option<&[Ray]>,
    config: &BakeConfig,
) -> Result<(Bvh, BakeTimes, AutoReport), BuildError> {
    let config = auto(config);
    config.check()?;
    let start = Instant::now();
    let sah = build_sah(triangles, &config.srdh.sah)?;
    let sah_s = start.elapsed().as_secs_f64();
    let (mut bvh, mut times, report) = auto_from_rays(triangles, &sah, rays, validation, &config)?;
    times.sah_s = sah_s;
    let source = if report.kept().candidate.is_trained() {
        Training::Given
    } else {
        Training::None
    };
    bvh.set_provenance(of_bake(&config, &times, Some(&report), source));
    Ok((bvh, times, report))
}

/// `config` with [`Method::Auto`].
fn auto(config: &BakeConfig) -> BakeConfig {
    BakeConfig {
        method: Method::Auto,
        ..*config
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_richer_candidate_is_kept_only_where_it_saves_more_than_the_margin() {
        // The simplest of equals.
        assert_eq!(simplest_within(&[10.0, 10.0, 10.0], 0.0), 0);
        assert_eq!(simplest_within(&[10.0, 9.5, 9.0], 1.0), 0);
        // 9.0 saves 1.0 over 10.0: not more than the margin.
        assert_eq!(simplest_within(&[10.0, 9.0], 1.0), 0);
        assert_eq!(simplest_within(&[10.0, 8.9], 1.0), 1);
        // Each richer one against the one kept so far: 8.0 replaces 10.0,
        // 7.5 does not replace 8.0, 6.5 does.
        assert_eq!(simplest_within(&[10.0, 8.0, 7.5, 6.5], 1.0), 3);
        assert_eq!(simplest_within(&[10.0, 8.0, 7.5, 7.2], 1.0), 1);
        // So the kept one costs at most the margin more than any other.
        let costs = [10.0, 8.0, 7.5, 7.2, 7.1];
        let kept = simplest_within(&costs, 1.0);
        assert!(costs.iter().all(|&c| costs[kept] <= c + 1.0));
        assert_eq!(simplest_within(&[], 1.0), 0);
    }
}
