//! `srdh bake`

use super::SceneArg;
use crate::output::outln;
use anyhow::Context;
use clap::ValueEnum as _;
use srdh_build::atomic::remove_stale_temporaries;
use srdh_build::bake::{bake_timed, bake_with_rays_timed, BakeConfig, Method};
use srdh_build::blob::{check_fits, write_blob};
use srdh_build::rayfile::read_rays;
use srdh_build::sah::SahConfig;
use srdh_build::srdh::{
    CostModel, Fallback, HitExponents, KernelAxes, KernelSet, LeafRule, LookAhead, SrdhConfig, TopKernels,
    TwoLevelTops,
};
use srdh_build::wide::{WideOpening, WideOrder};
use srdh_core::Kernel;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Temporaries of the output unchanged for this long are left by killed
/// bakes (a live write keeps changing its own), and removed.
const STALE_TEMPORARY_AGE: Duration = Duration::from_secs(600);

/// Which tree and kernels to bake.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum MethodArg {
    /// Binned SAH tree, every node with one kernel (`--sah-kernel`, left-first by default).
    Sah,
    /// SAH tree, each node's kernel chosen from training rays.
    Ordered,
    /// SRDH tree and kernels from training rays (the paper's three stages).
    Srdh,
}

/// One traversal kernel, for every node of an SAH tree.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum KernelArg {
    /// The low child (on the split axis) first.
    LeftFirst,
    /// The high child first.
    RightFirst,
    /// The child nearer the ray's origin first.
    FrontToBack,
    /// The child farther from the ray's origin (nearer the light) first.
    BackToFront,
}

impl From<KernelArg> for Kernel {
    fn from(k: KernelArg) -> Kernel {
        match k {
            KernelArg::LeftFirst => Kernel::LeftFirst,
            KernelArg::RightFirst => Kernel::RightFirst,
            KernelArg::FrontToBack => Kernel::FrontToBack,
            KernelArg::BackToFront => Kernel::BackToFront,
        }
    }
}

/// A kernel set.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum KernelsArg {
    /// Left-first and right-first only.
    Lr,
    /// All four kernels (adds front-to-back and back-to-front).
    All,
}

impl From<KernelsArg> for KernelSet {
    fn from(k: KernelsArg) -> KernelSet {
        match k {
            KernelsArg::Lr => KernelSet::Lr,
            KernelsArg::All => KernelSet::All,
        }
    }
}

/// Build parameters shared by `bake` and `bench`.
#[derive(clap::Args, Clone)]
pub struct BuildArgs {
    /// SAH bins per axis.
    #[arg(long, default_value_t = SahConfig::default().bins)]
    pub bins: usize,
    /// Most triangles per leaf.
    #[arg(long, default_value_t = SahConfig::default().max_leaf_size)]
    pub max_leaf: u32,
    /// Pseudo-rays of SAH prior per node in the SRDH build.
    #[arg(long, default_value_t = SrdhConfig::default().sah_weight, allow_negative_numbers = true)]
    pub sah_weight: f64,
    /// How the SRDH build prices a candidate child.
    #[arg(long, value_enum, default_value_t = CostModelArg::Gated)]
    pub cost_model: CostModelArg,
    /// With the gated model, a ray that hits inside a candidate child of n
    /// triangles pays n^P instead of n (0 < P <= 1; 1 is the paper's price).
    /// Up to four, comma-separated: the build shapes a tree top for each and
    /// keeps the one whose training rays cost least.
    #[arg(
        long,
        value_name = "P[,P...]",
        value_delimiter = ',',
        num_args = 1,
        // `HitExponents::DEFAULT`, spelled as it is typed (the test below
        // holds the two together).
        default_value = "0.9,1",
        allow_negative_numbers = true
    )]
    pub hit_exponent: Vec<f64>,
    /// Which axis the SRDH build's front-to-back and back-to-front kernels
    /// read while it prices a node (the kernel choice afterwards may move
    /// them to any axis either way).
    #[arg(long, value_enum, default_value_t = KernelAxesArg::Split)]
    pub kernel_axes: KernelAxesArg,
    /// The SRDH build's leaf criterion.
    #[arg(long, value_enum, default_value_t = LeafRuleArg::Sah)]
    pub leaf_rule: LeafRuleArg,
    /// At SRDH nodes of at most 64 triangles that a quarter of the training
    /// rays visit, build out this many of the cheapest splits and keep the
    /// one whose training rays cost least (1: the plain greedy choice).
    #[arg(
        long,
        value_name = "K",
        default_value_t = LookAhead::DEFAULT.candidates as u32,
        value_parser = clap::value_parser!(u32).range(1..=64)
    )]
    pub look_ahead: u32,
    /// In the SRDH tree tops `--two-level-tops` names, at the nodes of the
    /// first LEVELS levels, price the eight cheapest candidate splits again
    /// with each child at its own best split's price, and keep the cheapest
    /// (0: the paper's one-level estimate everywhere).
    #[arg(
        long,
        value_name = "LEVELS",
        default_value_t = SrdhConfig::default().two_level_levels as u32,
        value_parser = clap::value_parser!(u32).range(0..=64)
    )]
    pub two_level_estimate: u32,
    /// Which SRDH tree tops the two-level estimate shapes.
    #[arg(long, value_enum, default_value_t = TwoLevelTopsArg::BelowOne)]
    pub two_level_tops: TwoLevelTopsArg,
    /// Which kernel sets shape an SRDH tree with `--kernels all`.
    #[arg(long, value_enum, default_value_t = TopKernelsArg::Same)]
    pub top_kernels: TopKernelsArg,
    /// What the SRDH stage keeps where its restructured tree costs the
    /// training rays more than the SAH tree with kernels chosen from them.
    #[arg(long, value_enum, default_value_t = FallbackArg::Ordered)]
    pub fallback: FallbackArg,
}

/// What the SRDH stage keeps where its restructured tree costs the training
/// rays more.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum FallbackArg {
    /// The SAH tree with kernels chosen from the rays (as `--method
    /// ordered` bakes it), made alongside, where the rays find it cheaper.
    Ordered,
    /// The restructured tree always, as the paper builds.
    None,
}

/// Which kernel sets shape an SRDH tree with `--kernels all`.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum TopKernelsArg {
    /// The four kernels it is built for.
    Same,
    /// A second tree shaped with `lr` (its kernels then re-chosen from all
    /// four); the training rays keep the cheaper. Twice the SRDH stage's work.
    Both,
}

/// Which SRDH tree tops the two-level estimate shapes.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum TwoLevelTopsArg {
    /// The tops of hit exponents below 1 (the paper's exponent-1 top keeps
    /// the paper's estimate, so its build is always a candidate).
    BelowOne,
    /// Every top.
    All,
    /// Every top twice, with and without: twice the tops to shape.
    Both,
}

/// Which axis the SRDH build's direction kernels read.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum KernelAxesArg {
    /// The split axis, as the paper does.
    Split,
    /// Any axis, per candidate split the cheapest for the node's rays.
    Any,
    /// Each top shaped both ways; the training rays keep the cheaper. Twice
    /// the tree tops' work where the rays head several ways.
    Both,
}

/// The SRDH build's leaf criterion.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum LeafRuleArg {
    /// A leaf when its price for the node's rays is no more than the best split's.
    Rays,
    /// A leaf when the SAH says so.
    Sah,
}

/// The SRDH build's child cost estimate.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum CostModelArg {
    /// A visiting ray pays a box test, and |X| only when it crosses the child's box.
    Gated,
    /// The paper's formula verbatim: every visiting ray charges |X|.
    Literal,
}

impl BuildArgs {
    pub fn srdh_config(&self, kernels: KernelSet) -> anyhow::Result<SrdhConfig> {
        let hit_exponents = HitExponents::new(&self.hit_exponent).with_context(|| {
            format!(
                "--hit-exponent takes 1 to {} exponents, not {}",
                HitExponents::MAX,
                self.hit_exponent.len()
            )
        })?;
        Ok(SrdhConfig {
            sah: SahConfig {
                bins: self.bins,
                max_leaf_size: self.max_leaf,
                ..SahConfig::default()
            },
            kernels,
            sah_weight: self.sah_weight,
            hit_exponents,
            kernel_axes: match self.kernel_axes {
                KernelAxesArg::Split => KernelAxes::Split,
                KernelAxesArg::Any => KernelAxes::Any,
                KernelAxesArg::Both => KernelAxes::Both,
            },
            cost_model: match self.cost_model {
                CostModelArg::Gated => CostModel::Gated,
                CostModelArg::Literal => CostModel::Literal,
            },
            leaf_rule: match self.leaf_rule {
                LeafRuleArg::Rays => LeafRule::Rays,
                LeafRuleArg::Sah => LeafRule::Sah,
            },
            look_ahead: LookAhead {
                candidates: self.look_ahead as usize,
                ..LookAhead::DEFAULT
            },
            top_kernels: match self.top_kernels {
                TopKernelsArg::Same => TopKernels::Same,
                TopKernelsArg::Both => TopKernels::Both,
            },
            fallback: match self.fallback {
                FallbackArg::Ordered => Fallback::Ordered,
                FallbackArg::None => Fallback::None,
            },
            two_level_levels: self.two_level_estimate as usize,
            two_level_tops: match self.two_level_tops {
                TwoLevelTopsArg::BelowOne => TwoLevelTops::BelowOne,
                TwoLevelTopsArg::All => TwoLevelTops::All,
                TwoLevelTopsArg::Both => TwoLevelTops::Both,
            },
        })
    }
}

/// Bake a scene into a blob (the long help is on `Command::Bake`).
#[derive(clap::Args)]
pub struct Args {
    #[command(flatten)]
    scene: SceneArg,
    /// Where to write the blob: a file is replaced atomically (a symbolic
    /// link's target is), a character device or FIFO such as `/dev/null` is
    /// written into; never one of the inputs.
    #[arg(short, long)]
    output: PathBuf,
    /// What to bake.
    #[arg(long, value_enum, default_value_t = MethodArg::Srdh)]
    method: MethodArg,
    /// Resolution N of the N×N training pre-render (ordered, srdh).
    #[arg(long, default_value_t = BakeConfig::default().train_res, value_parser = super::resolution())]
    train_res: u32,
    /// Train on these rays instead of a pre-render (ordered, srdh): one or
    /// more `*.rays` files, e.g. a renderer's own representative shadow
    /// rays, or the pre-renders of several views (`srdh rays` of each); the
    /// bake trains on their union, in the order given.
    #[arg(long, value_name = "RAYS", num_args = 1.., conflicts_with = "train_res")]
    train_rays: Vec<PathBuf>,
    /// Kernels to choose from (ordered, srdh).
    #[arg(long, value_enum, default_value_t = KernelsArg::All)]
    kernels: KernelsArg,
    /// The kernel of every node (sah only): the fixed order `srdh bench`
    /// found fastest for a scene (its `sah-*` rows), e.g. back-to-front.
    #[arg(long, value_enum)]
    sah_kernel: Option<KernelArg>,
    /// Where each wide node's child orders come from (ordered, srdh):
    /// `kernels`, the orders the binary tree's kernels give (the wide
    /// traversal then tests the binary one's triangles in its order), or
    /// `rays`, per wide node and direction octant the order of its four
    /// children that costs the training rays least.
    #[arg(long, value_enum, default_value_t = WideOrderArg::Kernels)]
    wide_order: WideOrderArg,
    /// Which binary nodes each wide node merges (ordered, srdh): `rays`,
    /// the children the training rays visit most, so their frequent paths
    /// take the fewest wide steps, or `area`, those of largest surface
    /// area (what a `--method sah` bake does).
    #[arg(long, value_enum, default_value_t = WideOpeningArg::Rays)]
    wide_opening: WideOpeningArg,
    /// Also print what the SRDH build weighed: each tree top it shaped and
    /// kernel set it shaped with, and their training costs.
    #[arg(short, long)]
    verbose: bool,
    #[command(flatten)]
    build: BuildArgs,
}

/// `--wide-opening`.
#[derive(Clone, Copy, clap::ValueEnum)]
enum WideOpeningArg {
    Area,
    Rays,
}

/// `--wide-order`.
#[derive(Clone, Copy, clap::ValueEnum)]
enum WideOrderArg {
    Kernels,
    Rays,
}

/// Which child a kernel visits first, in words.
fn first_child(kernel: Kernel) -> &'static str {
    match kernel {
        Kernel::LeftFirst => "low (left-first)",
        Kernel::RightFirst => "high (right-first)",
        Kernel::FrontToBack => "nearer (front-to-back)",
        Kernel::BackToFront => "farther (back-to-front)",
    }
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let mut inputs = args.scene.files()?;
    for path in &args.train_rays {
        super::check_input(path)?;
        inputs.push(path.clone());
    }
    super::check_output(
        &args.output,
        &inputs.iter().map(PathBuf::as_path).collect::<Vec<_>>(),
    )?;
    if args.sah_kernel.is_some() && !matches!(args.method, MethodArg::Sah) {
        anyhow::bail!(
            "--sah-kernel sets the kernel of a --method sah tree; --method {} chooses each node's kernel from the training rays",
            args.method.to_possible_value().map_or_else(String::new, |v| v.get_name().to_owned())
        );
    }
    if !args.train_rays.is_empty() && matches!(args.method, MethodArg::Sah) {
        anyhow::bail!("--train-rays trains --method ordered or srdh; --method sah reads no rays");
    }
    let start = Instant::now();
    let scene = args.scene.load()?;
    let train_rays = union_of(&args.train_rays)?;
    let load_s = start.elapsed().as_secs_f64();
    if train_rays.is_none() && !matches!(args.method, MethodArg::Sah) {
        super::check_render("--train-res", args.train_res, scene.lights.len())?;
    }
    let mut srdh = args.build.srdh_config(args.kernels.into())?;
    if let Some(kernel) = args.sah_kernel {
        srdh.sah.kernel = kernel.into();
    }
    let config = BakeConfig {
        method: match args.method {
            MethodArg::Sah => Method::Sah,
            MethodArg::Ordered => Method::Ordered,
            MethodArg::Srdh => Method::Srdh,
        },
        train_res: args.train_res,
        kernels: args.kernels.into(),
        srdh,
        wide_opening: match args.wide_opening {
            WideOpeningArg::Area => WideOpening::Area,
            WideOpeningArg::Rays => WideOpening::Rays,
        },
        wide_order: match args.wide_order {
            WideOrderArg::Kernels => WideOrder::Kernels,
            WideOrderArg::Rays => WideOrder::Rays,
        },
        ..BakeConfig::default()
    };
    // Fail now rather than after the build if even the smallest tree with
    // such leaves (⌈n / max_leaf⌉ of them) cannot fit the format.
    let triangles = scene.triangles.len();
    let leaves = triangles.div_ceil(args.build.max_leaf.max(1) as usize);
    let wide = srdh_build::wide::fewest_wide_nodes(leaves);
    check_fits(wide, (2 * leaves).saturating_sub(1), triangles).with_context(|| {
        format!(
            "{}: {triangles} triangles are too many for one blob with leaves of at most {} triangles",
            args.scene.describe(),
            args.build.max_leaf
        )
    })?;
    for stale in remove_stale_temporaries(&args.output, STALE_TEMPORARY_AGE).unwrap_or_default() {
        outln!("removed {}, left by an interrupted write", stale.display());
    }
    let start = Instant::now();
    let (bvh, times) = match &train_rays {
        Some(rays) => bake_with_rays_timed(&scene.triangles, rays, &config),
        None => bake_timed(&scene, &config),
    }
    .context("bake failed")?;
    let bake_s = start.elapsed().as_secs_f64();
    drop(scene);
    let start = Instant::now();
    write_blob(&args.output, &bvh)?;
    let write_s = start.elapsed().as_secs_f64();
    let bytes = std::fs::metadata(&args.output)
        .with_context(|| format!("cannot read {} back", args.output.display()))?
        .len();
    let inner = bvh.nodes().iter().filter(|n| !n.is_leaf()).count();
    let kernel = config.srdh.sah.kernel;
    let what = match config.method {
        Method::Sah => format!(
            "an SAH tree, every node visiting its {} child first",
            first_child(kernel)
        ),
        Method::Ordered => format!(
            "the SAH tree, each node's child order chosen from {} training shadow rays",
            times.train_rays
        ),
        Method::Srdh => format!(
            "an SRDH tree: its shape and child orders fitted to {} training shadow rays",
            times.train_rays
        ),
    };
    outln!(
        "baked {} into {} ({}): {what}",
        args.scene.describe(),
        args.output.display(),
        super::human_bytes(bytes)
    );
    outln!(
        "  {} triangles, {} nodes ({inner} inner, {} leaves), at most {} levels deep",
        bvh.triangles().len(),
        bvh.nodes().len(),
        bvh.nodes().len() - inner,
        bvh.depth()
    );
    if config.method != Method::Sah {
        let source = if args.train_rays.is_empty() {
            format!("training rays from a {0}×{0} pre-render", args.train_res)
        } else {
            format!("training rays from {}", list_paths(&args.train_rays))
        };
        outln!(
            "  {source}: {} rays, {} of them blocked by a triangle",
            times.train_rays,
            times.train_rays_occluded
        );
    }
    let per_ray = 1.0 / times.train_rays.max(1) as f64;
    if let Some((restructured, sah_tree)) = times.top_kept.as_ref().and_then(|c| c.against_sah_tree) {
        let kept = if times.top_kept.as_ref().is_some_and(|c| c.kept_sah_tree) {
            "kept the SAH tree with chosen orders (as --method ordered bakes it): here the cheaper"
        } else {
            "kept the SRDH tree"
        };
        outln!(
            "  box + triangle tests per training ray: {:.2} in the SRDH tree, {:.2} in the SAH tree with chosen orders; {kept}",
            restructured * per_ray,
            sah_tree * per_ray,
        );
    }
    let mut took = format!(
        "took {:.2} s: load {load_s:.2} s, SAH build {:.2} s",
        load_s + bake_s + write_s,
        times.sah_s
    );
    if config.method != Method::Sah {
        if args.train_rays.is_empty() {
            took.push_str(&format!(", training render {:.2} s", times.train_rays_s));
        }
        took.push_str(&format!(
            ", all-hits trace {:.2} s, {} {:.2} s",
            times.all_hits_s,
            if config.method == Method::Ordered {
                "kernel choice"
            } else {
                "SRDH build"
            },
            times.final_s
        ));
    }
    took.push_str(&format!(", write {write_s:.2} s"));
    outln!("{took}");
    if args.verbose {
        if let Some(choice) = &times.top_kept {
            // Each candidate's training cost, so the margin the choice rested on shows.
            outln!(
                "tree tops shaped (hit price exponent and estimate: box + triangle tests per training ray): {}; kept {}",
                per_training_ray(choice.shaped.iter().copied(), per_ray),
                choice.kept
            );
            if !choice.by_kernel_set.is_empty() {
                outln!(
                    "kernel sets shaped with (tests per training ray after the kernel re-choice): {}; kept {}",
                    per_training_ray(
                        choice.by_kernel_set.iter().map(|&(set, c)| (set.name(), c)),
                        per_ray
                    ),
                    choice.shaped_with.name()
                );
            }
        }
    }
    match args.scene.path() {
        Some(scene) => outln!(
            "next: srdh info {0}, or see its cost per pixel: srdh render {1} {0} -o {2}.png",
            args.output.display(),
            scene.display(),
            args.output
                .file_stem()
                .map_or_else(|| "cost".into(), |s| s.to_string_lossy())
        ),
        None => outln!(
            "next: srdh info {0}, or srdh trace {0} RAYS (rays from: srdh rays SCENE -o RAYS)",
            args.output.display()
        ),
    }
    if !args.train_rays.is_empty() && times.train_rays_occluded == 0 {
        eprintln!(
            "srdh: warning: no ray of {} hits a triangle of {}, so none tells the build where the occluders are (rays of another scene?)",
            list_paths(&args.train_rays),
            args.scene.describe()
        );
    }
    Ok(())
}

/// The rays of every file of `paths`, one after another: the union a bake
/// trains on (`None` for no file: the bake renders its own).
fn union_of(paths: &[PathBuf]) -> anyhow::Result<Option<Vec<srdh_core::Ray>>> {
    if paths.is_empty() {
        return Ok(None);
    }
    let mut rays = Vec::new();
    for path in paths {
        rays.extend(read_rays(path)?);
    }
    if u32::try_from(rays.len()).is_err() {
        anyhow::bail!(
            "--train-rays: {} rays in all, more than the {} a ray set holds",
            rays.len(),
            u32::MAX
        );
    }
    Ok(Some(rays))
}

/// `A`, `A and B`, `A, B and C`: the paths for messages.
fn list_paths(paths: &[PathBuf]) -> String {
    let shown: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    match shown.split_last() {
        None => String::new(),
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} and {last}", rest.join(", ")),
    }
}

/// `NAME COST, NAME COST, …`: each candidate's summed training cost, per ray,
/// to two decimals.
fn per_training_ray<N: std::fmt::Display>(costs: impl Iterator<Item = (N, f64)>, per_ray: f64) -> String {
    let listed: Vec<String> = costs
        .map(|(name, cost)| format!("{name} {:.2}", cost * per_ray))
        .collect();
    listed.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct OnlyBuildArgs {
        #[command(flatten)]
        build: BuildArgs,
    }

    #[test]
    fn build_flags_default_to_the_library_defaults() {
        let parsed = OnlyBuildArgs::try_parse_from(["srdh"]).unwrap();
        assert_eq!(
            parsed.build.srdh_config(KernelSet::All).unwrap(),
            SrdhConfig::default()
        );
    }
}
