//! The SRDH evaluation: bake every method from one scene, train on the
//! shadow rays of a small pre-render, test on a larger render, and compare
//! cost, throughput and bake time side by side.

use crate::eval::{count, time_interleaved, time_pass, Counts};
use rayon::prelude::*;
use serde::Serialize;
use srdh_build::allhits::AllHits;
use srdh_build::bake::{bake_timed, bake_with_rays_timed, finish_wide, srdh_stage, BakeConfig};
use srdh_build::blob::encode_blob;
use srdh_build::error::BuildError;
use srdh_build::kernels::oracle_stats;
use srdh_build::raygen::shadow_rays;
use srdh_build::sah::build_sah;
use srdh_build::scene::Scene;
use srdh_build::srdh::{KernelSet, SrdhConfig, TopChoice, TopKernels};
use srdh_build::tree::Bvh;
use srdh_core::{occluded, occluded_counted_with_order, Kernel, Ray, TraversalStats};
use std::borrow::Cow;
use std::time::Instant;

/// What to run.
#[derive(Clone, Debug)]
pub struct BenchConfig {
    /// Resolution of the training pre-render (N×N).
    pub train_res: u32,
    /// Seed of the training render's area-light samples.
    pub train_seed: u64,
    /// Resolution of the test render, when `test_rays` is not given.
    pub test_res: u32,
    /// Seed of the test render.
    pub test_seed: u64,
    /// Test on these rays instead of rendering them.
    pub test_rays: Option<Vec<Ray>>,
    /// Train on these rays instead of the `train_res` pre-render (a
    /// renderer's own; see [`srdh_build::bake::bake_with_rays`]).
    pub train_rays: Option<Vec<Ray>>,
    /// The SRDH build's parameters (its kernel set is overridden per method).
    pub srdh: SrdhConfig,
    /// Rounds of bottom-up kernel re-choice after a build.
    pub kernel_passes: usize,
    /// Timed passes per method (median reported); 0 skips timing.
    pub timed_passes: usize,
    /// Also build `srdh-perfect` and `ordered-perfect` (trained on the test
    /// rays) and `oracle-sah`.
    pub perfect: bool,
    /// Rounds of the SAH build, training render, all-hits trace and SRDH
    /// (`all`) stage timed one after another, the first being the report's
    /// own (see [`StageRatios`]); at least 1.
    pub stage_rounds: usize,
}

impl Default for BenchConfig {
    fn default() -> Self {
        BenchConfig {
            train_res: 16,
            train_seed: 1,
            test_res: 256,
            test_seed: 0,
            test_rays: None,
            train_rays: None,
            srdh: SrdhConfig::default(),
            kernel_passes: 2,
            timed_passes: 5,
            perfect: true,
            stage_rounds: 1,
        }
    }
}

/// Seconds spent in each bake stage.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Stages {
    /// Stage 1, the SAH build.
    pub sah_s: f64,
    /// Rendering the training rays (primary rays through the SAH tree).
    pub train_rays_s: f64,
    /// Stage 2, the all-hits trace of the training rays.
    pub all_hits_s: f64,
    /// Kernel choice on the SAH tree (`ordered`).
    pub ordered_s: f64,
    /// Stage 3 with the `lr` kernel set, including its kernel re-choice.
    pub srdh_lr_s: f64,
    /// Stage 3 with the `all` kernel set, including its kernel re-choice.
    pub srdh_all_s: f64,
}

/// The SRDH stage's and all preprocessing's time over the SAH build's, each
/// ratio taken within one round (its SAH build, training render, all-hits
/// trace and SRDH stage timed one after another), over
/// [`BenchConfig::stage_rounds`] rounds: single rounds scatter widely on a
/// shared machine (docs/results.md, "How the table was measured"), and a ratio of two stages run side by side cancels the
/// drift a round sees.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct StageRatios {
    /// Rounds timed.
    pub rounds: usize,
    /// The SRDH (`all`) stage over the SAH build.
    pub srdh_stage: Spread,
    /// SAH build, training render, all-hits trace and SRDH stage together
    /// over the SAH build.
    pub all_preprocessing: Spread,
}

/// The median and range of a set of measurements.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Spread {
    /// The middle value (the mean of the middle two of an even count).
    pub median: f64,
    /// The smallest.
    pub min: f64,
    /// The largest.
    pub max: f64,
}

impl Spread {
    /// The spread of `values`; all zero for none.
    #[must_use]
    pub fn of(values: &[f64]) -> Spread {
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        let n = sorted.len();
        match (sorted.first(), sorted.last()) {
            (Some(&min), Some(&max)) => Spread {
                median: if n % 2 == 1 {
                    sorted[n / 2]
                } else {
                    0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
                },
                min,
                max,
            },
            _ => Spread::default(),
        }
    }
}

/// What one SRDH build of the comparison kept: its provenance, one record
/// per method (see [`srdh_build::srdh::build_srdh_reported`] and
/// [`srdh_build::bake::srdh_stage`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SrdhKept {
    /// The hit price exponent of the kept top.
    pub hit_exponent: f64,
    /// The axis the kept top's direction kernels were priced on, `"split"`
    /// or `"any"` (see [`srdh_build::srdh::KernelAxes`]); `None` for
    /// `srdh-lr`, which has no direction kernels.
    pub kernel_axes: Option<&'static str>,
    /// The estimate the kept top chose its first levels by, `"one-level"`
    /// or `"two-level"` (see [`SrdhConfig::two_level_levels`]); `None` where
    /// only one-level tops were shaped.
    pub estimate: Option<&'static str>,
    /// The kernel set the kept tree was shaped with, `"all"` or `"lr"`,
    /// when both were tried ([`TopKernels::Both`]); `None` otherwise, and
    /// for `srdh-lr`.
    pub shaped_with: Option<&'static str>,
    /// Whether the build kept the SAH tree with kernels chosen from its
    /// rays, which found it cheaper than the restructured tree.
    pub sah_tree: bool,
}

impl SrdhKept {
    /// The record of the build that made `choice` with `config`'s settings.
    fn of(choice: &TopChoice, set: KernelSet, config: &SrdhConfig) -> SrdhKept {
        let direction_kernels = set == KernelSet::All;
        SrdhKept {
            hit_exponent: choice.kept.hit_exponent,
            kernel_axes: direction_kernels.then(|| choice.kernel_axes_name()),
            estimate: (config.two_level_levels > 0).then(|| choice.estimate_name()),
            shaped_with: (direction_kernels && config.top_kernels == TopKernels::Both)
                .then(|| choice.shaped_with.name()),
            sah_tree: choice.kept_sah_tree,
        }
    }
}

/// The provenance of each SRDH build of the comparison. In JSON it is the
/// report's `hit_exponents_kept`, `kernel_axes_kept`, `estimates_kept`
/// (`null` where only one-level tops were shaped), `shapings_kept` (`null`
/// unless both kernel sets shaped a tree) and `sah_tree_kept`, each keyed by
/// method (`srdh_perfect` `null` when it was not built).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Kept {
    /// `srdh-lr`.
    pub srdh_lr: SrdhKept,
    /// `srdh-all`.
    pub srdh_all: SrdhKept,
    /// `srdh-perfect`, when it was built.
    pub srdh_perfect: Option<SrdhKept>,
}

impl Serialize for Kept {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        /// One field of the records, keyed by method; `srdh_lr` left out
        /// where that build has no such field.
        #[derive(Serialize)]
        struct ByMethod<T> {
            #[serde(skip_serializing_if = "Option::is_none")]
            srdh_lr: Option<T>,
            srdh_all: T,
            srdh_perfect: Option<T>,
        }
        let (lr, all, perfect) = (&self.srdh_lr, &self.srdh_all, self.srdh_perfect.as_ref());
        let field = |get: &dyn Fn(&SrdhKept) -> Option<&'static str>| {
            get(all).map(|a| ByMethod {
                srdh_lr: get(lr),
                srdh_all: a,
                srdh_perfect: perfect.and_then(get),
            })
        };
        let mut map = serializer.serialize_map(Some(5))?;
        map.serialize_entry(
            "hit_exponents_kept",
            &ByMethod {
                srdh_lr: Some(lr.hit_exponent),
                srdh_all: all.hit_exponent,
                srdh_perfect: perfect.map(|p| p.hit_exponent),
            },
        )?;
        map.serialize_entry("kernel_axes_kept", &field(&|k| k.kernel_axes))?;
        map.serialize_entry("estimates_kept", &field(&|k| k.estimate))?;
        map.serialize_entry("shapings_kept", &field(&|k| k.shaped_with))?;
        map.serialize_entry(
            "sah_tree_kept",
            &ByMethod {
                srdh_lr: Some(lr.sah_tree),
                srdh_all: all.sah_tree,
                srdh_perfect: perfect.map(|p| p.sah_tree),
            },
        )?;
        map.end()
    }
}

/// One method's results on the test rays.
#[derive(Clone, Debug, Serialize)]
pub struct MethodResult {
    /// `sah-left`, …, `oracle-sah`.
    pub name: String,
    /// Nodes visited (box tests) per test ray.
    pub nodes_per_ray: f64,
    /// Triangle tests per test ray.
    pub tris_per_ray: f64,
    /// Nodes plus triangle tests per test ray.
    pub cost_per_ray: f64,
    /// Wide nodes visited per test ray by the traced (wide) traversal;
    /// `None` for the bounds, which no blob stores.
    pub wide_nodes_per_ray: Option<f64>,
    /// Child boxes tested per test ray in those wide nodes.
    pub wide_boxes_per_ray: Option<f64>,
    /// One-thread throughput of the blob's traversal, measured side by side
    /// with the other methods; `None` for the bounds that no blob can store
    /// (`sah-random`, `oracle-sah`).
    pub mrays_per_s: Option<f64>,
    /// Preprocessing from the loaded scene to this tree, seconds.
    pub build_s: f64,
    /// Size of the method's blob (`None` for the bounds).
    pub bytes: Option<usize>,
    /// Occluded test rays (every method must agree).
    pub occluded: u64,
}

/// The whole comparison.
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    /// Scene name.
    pub scene: String,
    /// Triangles in the scene.
    pub triangles: usize,
    /// Training rays (from the `train_res` pre-render, or given).
    pub train_rays: usize,
    /// Test rays.
    pub test_rays: usize,
    /// Occluded fraction of the test rays.
    pub occluded_fraction: f64,
    /// Per-method results, in a fixed order.
    pub methods: Vec<MethodResult>,
    /// Seconds per stage (the first round's).
    pub stages: Stages,
    /// The stage ratios over every round.
    pub stage_ratios: StageRatios,
    /// What each SRDH build kept.
    #[serde(flatten)]
    pub kept: Kept,
}

impl BenchReport {
    /// A method's result by name.
    #[must_use]
    pub fn method(&self, name: &str) -> Option<&MethodResult> {
        self.methods.iter().find(|m| m.name == name)
    }

    /// The cheapest fixed-order SAH baseline (left, right, ftb, btf, random).
    #[must_use]
    pub fn best_fixed_sah(&self) -> Option<&MethodResult> {
        self.methods
            .iter()
            .filter(|m| m.name.starts_with("sah-"))
            .min_by(|a, b| a.cost_per_ray.total_cmp(&b.cost_per_ray))
    }
}

/// Why a benchmark could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BenchError {
    /// A build failed.
    #[error(transparent)]
    Build(#[from] BuildError),
    /// A blob could not be encoded.
    #[error(transparent)]
    Blob(#[from] srdh_build::blob::BlobWriteError),
    /// Two methods disagree on a ray's answer: a bug, never a trade-off.
    #[error("{method} answers test ray {ray} differently from the SAH tree")]
    AnswersDiffer {
        /// The method.
        method: String,
        /// The first ray that differs.
        ray: usize,
    },
}

/// Report progress of the long stages.
pub trait Progress {
    /// A stage begins.
    fn stage(&mut self, name: &str);
}

impl Progress for () {
    fn stage(&mut self, _: &str) {}
}

fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let start = Instant::now();
    let value = f();
    (value, start.elapsed().as_secs_f64())
}

/// 64-bit mix of a (ray, node) pair: the coin of the 50/50 baseline.
fn coin(ray: u64, node: u64) -> bool {
    let mut z = ray.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ node.wrapping_add(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    (z ^ (z >> 31)) & 1 == 1
}

/// The counted any-hit traversal with a fair coin, per ray and per node, for
/// the child order: the paper's "50/50" baseline, which no stored kernel can
/// express.
fn random_order_stats(bvh: &Bvh, ray: &Ray, ray_index: u64) -> (bool, TraversalStats) {
    occluded_counted_with_order(&bvh.view(), ray, |node, _| coin(ray_index, u64::from(node)))
}

struct Candidate {
    name: &'static str,
    bvh: Bvh,
    build_s: f64,
}

fn sum_stats(per_ray: &[(bool, TraversalStats)]) -> Counts {
    let mut counts = Counts {
        rays: per_ray.len() as u64,
        ..Counts::default()
    };
    for &(hit, stats) in per_ray {
        counts.occluded += u64::from(hit);
        counts.stats += stats;
    }
    counts
}

/// Run the comparison on `scene`.
///
/// # Errors
/// A failed build, a blob that cannot be encoded, or methods that disagree.
pub fn run_bench(
    scene: &Scene,
    scene_name: &str,
    config: &BenchConfig,
    progress: &mut dyn Progress,
) -> Result<BenchReport, BenchError> {
    let mut stages = Stages::default();
    progress.stage("SAH build");
    // The first build in a process also pays for starting the thread pool
    // and faulting in fresh memory; the stages after it do not, so the SAH
    // time is that of a second, warm build.
    build_sah(&scene.triangles, &config.srdh.sah)?;
    let (sah, sah_s) = timed(|| build_sah(&scene.triangles, &config.srdh.sah));
    let sah = sah?;
    stages.sah_s = sah_s;
    // Given rays are read in place, not copied.
    let (train, train_rays_s): (Cow<'_, [Ray]>, f64) = match &config.train_rays {
        Some(rays) => (Cow::Borrowed(rays), 0.0),
        None => {
            progress.stage("rendering the training rays");
            let (rays, s) = timed(|| shadow_rays(scene, &sah.view(), config.train_res, config.train_seed));
            (Cow::Owned(rays), s)
        }
    };
    stages.train_rays_s = train_rays_s;
    let test_rays: Cow<'_, [Ray]> = match &config.test_rays {
        Some(rays) => Cow::Borrowed(rays),
        None => {
            progress.stage("rendering the test rays");
            Cow::Owned(shadow_rays(scene, &sah.view(), config.test_res, config.test_seed))
        }
    };
    progress.stage("all-hits trace of the training rays");
    let (hits, all_hits_s) = timed(|| AllHits::trace(&sah, &train));
    stages.all_hits_s = all_hits_s;

    let mut candidates = Vec::new();
    for (name, kernel) in [
        ("sah-left", Kernel::LeftFirst),
        ("sah-right", Kernel::RightFirst),
        ("sah-ftb", Kernel::FrontToBack),
        ("sah-btf", Kernel::BackToFront),
    ] {
        let mut bvh = sah.clone();
        bvh.set_kernels(|_, _| kernel);
        candidates.push(Candidate {
            name,
            bvh,
            build_s: sah_s,
        });
    }
    let bake = |kernels: KernelSet| BakeConfig {
        srdh: config.srdh.with_kernels(kernels),
        kernel_passes: config.kernel_passes,
        ..BakeConfig::default()
    };
    progress.stage("ordered: kernels for the SAH tree");
    // Each trained tree's wide nodes shaped as a bake shapes them.
    let finished = |mut bvh: Bvh, rays: &[Ray], set: KernelSet| {
        finish_wide(&mut bvh, rays, &bake(set));
        bvh
    };
    let (ordered, ordered_s) = timed(|| {
        finished(
            srdh_build::bake::ordered(&sah, &train, &hits, &bake(KernelSet::All)),
            &train,
            KernelSet::All,
        )
    });
    stages.ordered_s = ordered_s;
    let preprocessing = sah_s + train_rays_s + all_hits_s;
    candidates.push(Candidate {
        name: "ordered",
        bvh: ordered,
        build_s: preprocessing + ordered_s,
    });
    let mut kept = Kept::default();
    let srdh = |rays: &[Ray], hits: &AllHits, set: KernelSet| {
        srdh_stage(&scene.triangles, &sah, rays, hits, &bake(set))
            .map(|(bvh, choice)| (finished(bvh, rays, set), choice))
    };
    // One SRDH build on the training rays: its tree, seconds and record.
    let mut trained = |set: KernelSet, stage: &str| {
        progress.stage(stage);
        let (built, seconds) = timed(|| srdh(&train, &hits, set));
        built.map(|(bvh, choice)| (bvh, seconds, SrdhKept::of(&choice, set, &config.srdh)))
    };
    let (lr, srdh_lr_s, lr_kept) = trained(KernelSet::Lr, "SRDH build (lr kernels)")?;
    (stages.srdh_lr_s, kept.srdh_lr) = (srdh_lr_s, lr_kept);
    candidates.push(Candidate {
        name: "srdh-lr",
        bvh: lr,
        build_s: preprocessing + srdh_lr_s,
    });
    let (all, srdh_all_s, all_kept) = trained(KernelSet::All, "SRDH build (all kernels)")?;
    (stages.srdh_all_s, kept.srdh_all) = (srdh_all_s, all_kept);
    candidates.push(Candidate {
        name: "srdh-all",
        bvh: all,
        build_s: preprocessing + srdh_all_s,
    });
    // The report's own stages are the first round; each further one is a
    // whole SRDH bake, timed stage by stage.
    let mut srdh_over_sah = vec![srdh_all_s / sah_s];
    let mut all_over_sah = vec![(preprocessing + srdh_all_s) / sah_s];
    let round_config = BakeConfig {
        train_res: config.train_res,
        train_seed: config.train_seed,
        ..bake(KernelSet::All)
    };
    for round in 2..=config.stage_rounds {
        progress.stage(&format!(
            "timing the stages again (round {round} of {})",
            config.stage_rounds
        ));
        let (_, t) = match &config.train_rays {
            Some(rays) => bake_with_rays_timed(&scene.triangles, rays, &round_config)?,
            None => bake_timed(scene, &round_config)?,
        };
        srdh_over_sah.push(t.final_s / t.sah_s);
        all_over_sah.push((t.sah_s + t.train_rays_s + t.all_hits_s + t.final_s) / t.sah_s);
    }
    let stage_ratios = StageRatios {
        rounds: srdh_over_sah.len(),
        srdh_stage: Spread::of(&srdh_over_sah),
        all_preprocessing: Spread::of(&all_over_sah),
    };
    if config.perfect {
        progress.stage("SRDH build on the test rays (perfect information)");
        let (test_hits, test_hits_s) = timed(|| AllHits::trace(&sah, &test_rays));
        let (perfect, perfect_s) = timed(|| srdh(&test_rays, &test_hits, KernelSet::All));
        let (perfect, choice) = perfect?;
        kept.srdh_perfect = Some(SrdhKept::of(&choice, KernelSet::All, &config.srdh));
        candidates.push(Candidate {
            name: "srdh-perfect",
            bvh: perfect,
            build_s: sah_s + test_hits_s + perfect_s,
        });
        progress.stage("kernel choice on the test rays (perfect information)");
        let (ordered_perfect, ordered_perfect_s) = timed(|| {
            finished(
                srdh_build::bake::ordered(&sah, &test_rays, &test_hits, &bake(KernelSet::All)),
                &test_rays,
                KernelSet::All,
            )
        });
        candidates.push(Candidate {
            name: "ordered-perfect",
            bvh: ordered_perfect,
            build_s: sah_s + test_hits_s + ordered_perfect_s,
        });
    }

    let mrays_per_s = if config.timed_passes > 0 {
        progress.stage("timing (one thread, methods interleaved)");
        time_side_by_side(&candidates, &test_rays, config.timed_passes)
    } else {
        vec![None; candidates.len()]
    };

    progress.stage("counting the test rays");
    let (reference_counts, reference) = count(&sah.view(), &test_rays);
    let mut methods = Vec::new();
    for (c, mrays_per_s) in candidates.iter().zip(mrays_per_s) {
        let (counts, answers) = count(&c.bvh.view(), &test_rays);
        if let Some(ray) = answers.iter().zip(&reference).position(|(a, b)| a != b) {
            return Err(BenchError::AnswersDiffer {
                method: c.name.to_owned(),
                ray,
            });
        }
        let bytes = encode_blob(c.bvh.view())?.len();
        methods.push(MethodResult {
            mrays_per_s,
            ..result(c.name, &counts, c.build_s, Some(bytes))
        });
    }
    let random: Vec<(bool, TraversalStats)> = test_rays
        .par_iter()
        .enumerate()
        .map(|(i, r)| random_order_stats(&sah, r, i as u64))
        .collect();
    // The coin follows the four fixed orders.
    methods.insert(4, result("sah-random", &sum_stats(&random), sah_s, None));
    if config.perfect {
        progress.stage("oracle lower bound");
        let oracle: Vec<(bool, TraversalStats)> = test_rays
            .par_iter()
            .map(|r| (false, oracle_stats(&sah, r)))
            .collect();
        let mut counts = sum_stats(&oracle);
        counts.occluded = reference_counts.occluded;
        methods.push(result("oracle-sah", &counts, sah_s, None));
    }
    Ok(BenchReport {
        scene: scene_name.to_owned(),
        triangles: scene.triangles.len(),
        train_rays: train.len(),
        test_rays: test_rays.len(),
        occluded_fraction: reference_counts.occluded_fraction(),
        methods,
        stages,
        stage_ratios,
        kept,
    })
}

/// Median one-thread Mrays/s of each candidate, passes taken round-robin
/// ([`time_interleaved`]).
fn time_side_by_side(candidates: &[Candidate], rays: &[Ray], passes: usize) -> Vec<Option<f64>> {
    let times = time_interleaved(candidates.len(), rays.len(), passes, |i| {
        let view = candidates[i].bvh.view();
        time_pass(rays, |r| occluded(&view, r))
    });
    times.iter().map(|t| Some(t.median_mrays_per_s())).collect()
}

fn result(name: &str, counts: &Counts, build_s: f64, bytes: Option<usize>) -> MethodResult {
    MethodResult {
        name: name.to_owned(),
        nodes_per_ray: counts.nodes_per_ray(),
        tris_per_ray: counts.triangles_per_ray(),
        cost_per_ray: counts.cost_per_ray(),
        wide_nodes_per_ray: bytes.map(|_| counts.wide_nodes_per_ray()),
        wide_boxes_per_ray: bytes.map(|_| counts.wide_boxes_per_ray()),
        mrays_per_s: None,
        build_s,
        bytes,
        occluded: counts.occluded,
    }
}

#[cfg(test)]
mod tests {
    use super::Spread;

    #[test]
    fn a_spread_is_the_middle_and_the_extremes_in_any_order() {
        let spread = |values: &[f64]| {
            let s = Spread::of(values);
            (s.median, s.min, s.max)
        };
        assert_eq!(spread(&[3.0, 1.0, 2.0]), (2.0, 1.0, 3.0));
        // An even count's median is the mean of its middle two.
        assert_eq!(spread(&[4.0, 1.0, 3.0, 2.0]), (2.5, 1.0, 4.0));
        assert_eq!(spread(&[1.5]), (1.5, 1.5, 1.5));
        assert_eq!(spread(&[]), (0.0, 0.0, 0.0));
    }
}
