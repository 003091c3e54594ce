//! What `srdh bake` bakes: a preset, the everyday choices over it (method,
//! kernels, training resolution), and the research switches, which
//! `srdh bake --help` hides and `srdh bake --help-experimental` lists
//! (`srdh bench` and `srdh stability` show them with their own help).

use anyhow::Context;
use clap::builder::TypedValueParser as _;
use clap::Args as _;
use srdh_build::bake::{BakeConfig, Method, Preset};
use srdh_build::sah::SahConfig;
use srdh_build::srdh::{
    CostModel, Fallback, HitExponents, KernelAxes, KernelSet, LeafRule, SrdhConfig, TopKernels, TwoLevelTops,
};
use srdh_build::wide::{WideOpening, WideOrder};
use srdh_core::Kernel;

/// The help heading of the research switches in `--help-experimental`.
const EXPERIMENTAL: &str = "Experimental (research switches: each measured in docs/decisions.md)";

/// The research switches of the SRDH build, shared by `bake` (hidden
/// there), `bench` and `stability`; each unset one keeps the preset's (or,
/// in `bench` and `stability`, the library default's) value.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct BuildArgs {
    /// SAH bins per axis [default: 32].
    #[arg(long)]
    pub bins: Option<usize>,
    /// Most triangles per leaf [default: 8].
    #[arg(long)]
    pub max_leaf: Option<u32>,
    /// Pseudo-rays of SAH prior per node in the SRDH build [default: 4].
    #[arg(long, allow_negative_numbers = true)]
    pub sah_weight: Option<f64>,
    /// How the SRDH build prices a candidate child [default: gated].
    #[arg(long, value_enum)]
    pub cost_model: Option<CostModel>,
    /// With the gated model, a ray that hits inside a candidate child of n
    /// triangles pays n^P instead of n (0 < P <= 1; 1 is the paper's price).
    /// Up to four, comma-separated: the build shapes a tree top for each and
    /// keeps the one whose training rays cost least [default: 0.9,1].
    #[arg(
        long,
        value_name = "P[,P...]",
        value_delimiter = ',',
        num_args = 1,
        allow_negative_numbers = true
    )]
    pub hit_exponent: Vec<f64>,
    /// Which axis the SRDH build's front-to-back and back-to-front kernels
    /// read while it prices a node (the kernel choice afterwards may move
    /// them to any axis either way) [default: split].
    #[arg(long, value_enum)]
    pub kernel_axes: Option<KernelAxes>,
    /// The SRDH build's leaf criterion [default: sah].
    #[arg(long, value_enum)]
    pub leaf_rule: Option<LeafRule>,
    /// At SRDH nodes of at most 64 triangles that a quarter of the training
    /// rays visit, build out this many of the cheapest splits and keep the
    /// one whose training rays cost least (1: the plain greedy choice)
    /// [default: 8].
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u32).range(1..=64))]
    pub look_ahead: Option<u32>,
    /// In the SRDH tree tops `--two-level-tops` names, at the nodes of the
    /// first LEVELS levels, price the eight cheapest candidate splits again
    /// with each child at its own best split's price, and keep the cheapest
    /// (0: the paper's one-level estimate everywhere) [default: 3].
    #[arg(long, value_name = "LEVELS", value_parser = clap::value_parser!(u32).range(0..=64))]
    pub two_level_estimate: Option<u32>,
    /// Which SRDH tree tops the two-level estimate shapes [default: below-one].
    #[arg(long, value_enum)]
    pub two_level_tops: Option<TwoLevelTops>,
    /// Which kernel sets shape an SRDH tree with `--kernels all`
    /// [default: same].
    #[arg(long, value_enum)]
    pub top_kernels: Option<TopKernels>,
    /// What the SRDH stage keeps where its restructured tree costs the
    /// training rays more than the SAH tree with kernels chosen from them
    /// [default: ordered].
    #[arg(long, value_enum)]
    pub fallback: Option<Fallback>,
}

impl BuildArgs {
    /// `srdh` with every switch given set.
    pub fn apply(&self, srdh: SrdhConfig) -> anyhow::Result<SrdhConfig> {
        let mut srdh = srdh;
        let sah: &mut SahConfig = &mut srdh.sah;
        sah.bins = self.bins.unwrap_or(sah.bins);
        sah.max_leaf_size = self.max_leaf.unwrap_or(sah.max_leaf_size);
        srdh.sah_weight = self.sah_weight.unwrap_or(srdh.sah_weight);
        srdh.cost_model = self.cost_model.unwrap_or(srdh.cost_model);
        if !self.hit_exponent.is_empty() {
            srdh.hit_exponents = HitExponents::new(&self.hit_exponent).with_context(|| {
                format!(
                    "--hit-exponent takes 1 to {} exponents, not {}",
                    HitExponents::MAX,
                    self.hit_exponent.len()
                )
            })?;
        }
        srdh.kernel_axes = self.kernel_axes.unwrap_or(srdh.kernel_axes);
        srdh.leaf_rule = self.leaf_rule.unwrap_or(srdh.leaf_rule);
        if let Some(k) = self.look_ahead {
            srdh.look_ahead.candidates = k as usize;
        }
        if let Some(levels) = self.two_level_estimate {
            srdh.two_level_levels = levels as usize;
        }
        srdh.two_level_tops = self.two_level_tops.unwrap_or(srdh.two_level_tops);
        srdh.top_kernels = self.top_kernels.unwrap_or(srdh.top_kernels);
        srdh.fallback = self.fallback.unwrap_or(srdh.fallback);
        Ok(srdh)
    }

    /// The switches given, as typed.
    pub fn given(&self) -> Vec<&'static str> {
        [
            ("--bins", self.bins.is_some()),
            ("--max-leaf", self.max_leaf.is_some()),
            ("--sah-weight", self.sah_weight.is_some()),
            ("--cost-model", self.cost_model.is_some()),
            ("--hit-exponent", !self.hit_exponent.is_empty()),
            ("--kernel-axes", self.kernel_axes.is_some()),
            ("--leaf-rule", self.leaf_rule.is_some()),
            ("--look-ahead", self.look_ahead.is_some()),
            ("--two-level-estimate", self.two_level_estimate.is_some()),
            ("--two-level-tops", self.two_level_tops.is_some()),
            ("--top-kernels", self.top_kernels.is_some()),
            ("--fallback", self.fallback.is_some()),
        ]
        .into_iter()
        .filter_map(|(flag, given)| given.then_some(flag))
        .collect()
    }
}

/// `srdh bake`'s configuration: a preset and what is given over it.
#[derive(clap::Args, Debug)]
pub struct ConfigArgs {
    /// How much bake time to spend; the options below change the preset's
    /// settings.
    #[arg(long, value_enum, default_value_t = Preset::Default)]
    pub preset: Preset,
    /// What to bake [default: the preset's: auto, or srdh for fast and paper].
    #[arg(long, value_enum)]
    pub method: Option<Method>,
    /// Resolution N of the N×N training pre-render of ordered and srdh; for
    /// auto, the largest it may raise its pre-render to, from 8×8, doubling
    /// [default: the preset's: 16; 64 for thorough].
    #[arg(long, value_parser = super::resolution())]
    pub train_res: Option<u32>,
    /// Kernels to choose from (ordered, srdh, auto: with lr, auto's
    /// candidates are those of the lr kernels) [default: all].
    #[arg(long, value_enum)]
    pub kernels: Option<KernelSet>,
    /// The kernel of every node (sah only): the fixed order `srdh bench`
    /// found fastest for a scene (its `sah-*` rows), e.g. back-to-front.
    #[arg(long, value_parser = kernel_parser())]
    pub sah_kernel: Option<Kernel>,
    /// Where each wide node's child orders come from (trained bakes):
    /// `kernels`, the orders the binary tree's kernels give, or `rays`, per
    /// wide node and direction octant the order of its four children that
    /// costs the training rays least [default: kernels].
    #[arg(long, value_enum)]
    pub wide_order: Option<WideOrder>,
    /// Which binary nodes each wide node merges (trained bakes): `rays`, the
    /// children the training rays visit most, or `area`, those of largest
    /// surface area (what a sah bake does) [default: rays].
    #[arg(long, value_enum)]
    pub wide_opening: Option<WideOpening>,
    /// Print the research switches, which this help leaves out (cost model,
    /// hit exponent, two-level estimate, look-ahead, top kernels, leaf rule,
    /// kernel axes, SAH weight, wide nodes, bins, leaf size), and exit.
    #[arg(long, action = clap::ArgAction::Help)]
    pub help_experimental: Option<bool>,
    #[command(flatten)]
    pub build: BuildArgs,
}

impl ConfigArgs {
    /// The bake configuration: the preset's, with every option given set;
    /// `given_rays` when the bake trains on `--train-rays`.
    pub fn config(&self, given_rays: bool) -> anyhow::Result<BakeConfig> {
        let mut config = BakeConfig::preset(self.preset);
        config.method = self.method.unwrap_or(config.method);
        config.train_res = self.train_res.unwrap_or(config.train_res);
        if let Some(kernels) = self.kernels {
            config = config.with_kernels(kernels);
        }
        if let Some(kernel) = self.sah_kernel {
            if config.method != Method::Sah {
                anyhow::bail!(
                    "--sah-kernel sets the kernel of a --method sah tree; --method {} chooses each node's kernel{}",
                    config.method.name(),
                    if config.method == Method::Auto {
                        " (and the SAH tree's best fixed order) from the rays"
                    } else {
                        " from the training rays"
                    }
                );
            }
            config.srdh.sah.kernel = kernel;
        }
        if config.method == Method::Sah {
            let trained_only = [
                ("--train-res", self.train_res.is_some()),
                ("--train-rays", given_rays),
                ("--wide-order", self.wide_order.is_some()),
                ("--wide-opening", self.wide_opening.is_some()),
            ];
            if let Some((flag, _)) = trained_only.iter().find(|(_, given)| *given) {
                anyhow::bail!(
                    "{flag} is for the trained methods (ordered, srdh, auto); --method sah reads no rays"
                );
            }
        }
        config.wide_order = self.wide_order.unwrap_or(config.wide_order);
        config.wide_opening = self.wide_opening.unwrap_or(config.wide_opening);
        config.srdh = self.build.apply(config.srdh)?;
        config.check()?;
        Ok(config)
    }

    /// The preset and the options given over it, for the blob's provenance:
    /// `default`, or `paper, with --hit-exponent --kernels`.
    pub fn preset_line(&self, given_rays: bool) -> String {
        let mut given: Vec<&str> = [
            ("--method", self.method.is_some()),
            ("--train-res", self.train_res.is_some()),
            ("--train-rays", given_rays),
            ("--kernels", self.kernels.is_some()),
            ("--sah-kernel", self.sah_kernel.is_some()),
            ("--wide-order", self.wide_order.is_some()),
            ("--wide-opening", self.wide_opening.is_some()),
        ]
        .into_iter()
        .filter_map(|(flag, given)| given.then_some(flag))
        .collect();
        given.extend(self.build.given());
        if given.is_empty() {
            self.preset.name().to_owned()
        } else {
            format!("{}, with {}", self.preset.name(), given.join(" "))
        }
    }
}

/// The parser of a kernel by its name (`left-first`, …).
fn kernel_parser() -> impl clap::builder::TypedValueParser<Value = Kernel> {
    clap::builder::PossibleValuesParser::new(Kernel::ALL.map(Kernel::name)).try_map(|name| {
        Kernel::ALL
            .into_iter()
            .find(|k| k.name() == name)
            .ok_or_else(|| format!("no kernel is named {name}"))
    })
}

/// `srdh bake`'s command with the research switches hidden, or, for
/// `--help-experimental` (`show`), listed under their own heading.
pub fn experimental(bake: clap::Command, show: bool) -> clap::Command {
    let switches = BuildArgs::augment_args(clap::Command::new("switches"));
    let ids: Vec<String> = switches
        .get_arguments()
        .map(|a| a.get_id().to_string())
        .chain(["wide_order".to_owned(), "wide_opening".to_owned()])
        .collect();
    ids.iter().fold(bake, |bake, id| {
        bake.mut_arg(id, |arg| {
            if show {
                arg.help_heading(EXPERIMENTAL)
            } else {
                arg.hide(true)
            }
        })
    })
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

    #[derive(Parser)]
    struct OnlyConfigArgs {
        #[command(flatten)]
        config: ConfigArgs,
    }

    fn config(args: &[&str]) -> anyhow::Result<BakeConfig> {
        let parsed = OnlyConfigArgs::try_parse_from(std::iter::once("srdh").chain(args.iter().copied()))?;
        parsed.config.config(false)
    }

    #[test]
    fn build_flags_default_to_the_library_defaults() {
        let parsed = OnlyBuildArgs::try_parse_from(["srdh"]).unwrap();
        assert_eq!(
            parsed.build.apply(SrdhConfig::DEFAULT).unwrap(),
            SrdhConfig::DEFAULT
        );
        assert!(parsed.build.given().is_empty());
    }

    /// Each preset, given alone, is the library's; options change it, and
    /// a contradiction is refused rather than one side ignored.
    #[test]
    fn presets_are_the_library_s_and_options_change_them() {
        assert_eq!(config(&[]).unwrap(), BakeConfig::preset(Preset::Default));
        assert_eq!(config(&[]).unwrap().method, Method::Auto);
        for preset in Preset::ALL {
            assert_eq!(
                config(&["--preset", preset.name()]).unwrap(),
                BakeConfig::preset(preset)
            );
        }
        let paper = config(&["--preset", "paper", "--hit-exponent", "0.9", "--train-res", "8"]).unwrap();
        assert_eq!(paper.srdh.hit_exponents.as_slice(), [0.9]);
        assert_eq!(paper.train_res, 8);
        assert_eq!(paper.srdh.two_level_levels, 0);
        // The thorough preset's direction-kernel options go with lr kernels…
        let lr = config(&["--preset", "thorough", "--kernels", "lr"]).unwrap();
        assert_eq!(
            lr.srdh,
            BakeConfig::preset(Preset::Thorough)
                .srdh
                .with_kernels(KernelSet::Lr)
        );
        // …but asked for beside them, they are a conflict.
        let err = config(&["--kernels", "lr", "--top-kernels", "both"]).unwrap_err();
        assert!(err.to_string().contains("only one tree"), "{err}");
        let err = config(&["--method", "srdh", "--sah-kernel", "back-to-front"]).unwrap_err();
        assert!(err.to_string().contains("--sah-kernel"), "{err}");
        let err = config(&["--method", "sah", "--wide-order", "rays"]).unwrap_err();
        assert!(err.to_string().contains("--wide-order"), "{err}");
        let sah = config(&["--method", "sah", "--sah-kernel", "back-to-front"]).unwrap();
        assert_eq!(sah.srdh.sah.kernel, Kernel::BackToFront);
    }

    #[test]
    fn the_preset_line_names_the_options_given_over_the_preset() {
        let parsed = OnlyConfigArgs::try_parse_from(["srdh"]).unwrap();
        assert_eq!(parsed.config.preset_line(false), "default");
        let parsed = OnlyConfigArgs::try_parse_from([
            "srdh",
            "--preset",
            "paper",
            "--kernels",
            "lr",
            "--look-ahead",
            "1",
        ])
        .unwrap();
        assert_eq!(
            parsed.config.preset_line(true),
            "paper, with --train-rays --kernels --look-ahead"
        );
    }
}
