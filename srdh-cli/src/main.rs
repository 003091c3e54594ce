//! `srdh`: bake shadow-ray BVHs, trace ray sets through mapped blobs, inspect
//! and compare them.

mod commands;
#[cfg(feature = "embree")]
mod embree;
mod figure;
mod output;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Bake bounding volume hierarchies specialised for shadow rays, and trace
/// them from a mapped blob.
#[derive(Parser)]
#[command(name = "srdh", version, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Bake a scene into a blob.
    ///
    /// By default (`--method auto`) the bake trains the SAH tree with
    /// chosen kernels (ordered) and SRDH trees with the lr and with all four
    /// kernels on pre-renders from 8×8 up, and keeps, of those and the SAH
    /// tree under its best fixed order, the simplest that validation rays
    /// (a pre-render sharing no pixel with the training ones) find no
    /// richer one beats by 1% of the SAH tree's cost. It prints what each
    /// candidate cost and why it kept one; the blob records the method,
    /// the training rays and the reason, which `srdh info` shows.
    /// `--preset` sets how much bake time to spend; `--help-experimental`
    /// lists the research switches this help leaves out.
    ///
    /// The scene is a `scene.toml`, a bare mesh (`.obj`, `.gltf` or `.glb`;
    /// a glTF's node transforms applied), or, with `--procedural`, generated
    /// in memory: `srdh bake --procedural city:10M -o city.srdh` bakes ten
    /// million triangles without writing an OBJ. Prints the time of each
    /// stage (SAH build, training render, all-hits, SRDH build, write).
    ///
    /// The trained methods (ordered, srdh) learn from shadow rays: those of
    /// `--train-rays` files (a renderer's own; the scene then needs no
    /// camera or lights), or those of a pre-render from the scene's camera
    /// to its lights. `--camera` and `--light` replace the scene's; a bare
    /// mesh has neither, so give `--light`, and the camera defaults to a
    /// view of the whole mesh. A scene that gives no camera needs
    /// `--camera` (or `--train-rays`). For example: `srdh bake mesh.glb
    /// --light 0,10,0 -o mesh.srdh`, `srdh bake mesh.obj --light 0,10,0
    /// --camera 0,2,8,0,1,0 -o mesh.srdh`, or `srdh bake mesh.glb
    /// --train-rays renderer.rays -o mesh.srdh`.
    ///
    /// The blob is written to a hidden temporary file beside the output,
    /// `.NAME.XXXXXX.tmp`, and renamed over the output once complete and
    /// synced, so the output is always the previous blob (or absent) or the
    /// whole new one, even if the bake is killed. A process killed while
    /// writing that temporary cannot remove it; a later bake to the same
    /// output removes such leftovers once they are ten minutes old (a
    /// younger one may belong to a bake still running). An output that is a
    /// character device or FIFO (`-o /dev/null`) is written into, never
    /// replaced; a symbolic link's target is replaced and the link kept; an
    /// output that is the same file as an input is refused.
    ///
    /// Limits: a blob's payload is at most 2 GiB (i32::MAX bytes): 36 bytes
    /// per triangle, 32 per binary node and 128 per wide node. The shared
    /// scenes' blobs take 92–105 bytes per triangle (about one binary node
    /// per triangle, leaves of about two, and a quarter of a wide node), so
    /// about 21 million triangles fit; 9 418 788 fit whatever the tree. A
    /// bake whose smallest possible tree cannot fit is refused before it
    /// starts, and one whose tree turns out too large before writing.
    Bake(commands::bake::Args),
    /// Generate the shadow rays of an N×N render of a scene (a `*.rays` file).
    Rays(commands::rays::Args),
    /// Trace a ray set through a blob: occlusion, cost and throughput.
    Trace(commands::trace::Args),
    /// Draw a scene's shadows and each blob's per-pixel cost in one PNG.
    ///
    /// With the rays `srdh rays --res N` makes, the picture shows, side by
    /// side: the shadow image (the share of the lights each pixel sees), one
    /// heatmap per blob of the box + triangle tests its shadow rays cost (one
    /// colour scale for all), and each later blob minus the first (blue where
    /// it saved tests, red where it paid more). The heatmaps' numbers are
    /// exactly `srdh trace`'s counts on those rays, split by pixel.
    Render(commands::render::Args),
    /// Compare every method on a scene (cost, throughput, bake time).
    Bench(commands::bench::Args),
    /// The trained methods' gain across training sets of several sizes: per
    /// set, mean and spread.
    ///
    /// Each pre-render size samples other pixels, so each is another training
    /// set: nearby sizes (the default) show how far one draw lands from the
    /// next, wide ones (`--train-res 16,32,64,128`) how the methods improve
    /// with more rays. The test rays, the SAH tree and so the baseline stay
    /// the same. Costs are exact counts, so a run repeats.
    Stability(commands::stability::Args),
    /// Embree and one or more blobs side by side: one-thread Mrays/s,
    /// passes interleaved, and Embree's answers checked against srdh's.
    ///
    /// `srdh compare S.sah.srdh S.srdh S.rays --passes 5`. Embree 3 builds
    /// its scene from the first blob's triangles (every blob must hold the
    /// same ones) with RTC_BUILD_QUALITY_HIGH and answers with rtcOccluded1.
    /// Pass k times Embree, then each blob, before pass k + 1; the best and
    /// median pass of each are reported, and each median over Embree's.
    /// Embree accepts hits at tmin < t <= tmax, srdh at tmin <= t <= tmax:
    /// rays that only srdh finds occluded, and no longer with tmin moved to
    /// the next f32 up, are counted as the t = tmin class; any other
    /// disagreement is a bug, reported, and makes the command fail.
    ///
    /// Only in builds with the `embree` feature (`apt-get install
    /// libembree-dev`, then `cargo build --release -p srdh-cli --features
    /// embree`); other builds say so.
    Compare(commands::compare::Args),
    /// Re-choose baked trees' kernels and leaf orders from new rays (a moved
    /// camera or light) and keep the cheapest candidate, in milliseconds.
    ///
    /// `srdh refit S.srdh S.sah.srdh --rays moved.rays -o S.moved.srdh`.
    /// Each input keeps its tree; the candidates are each input refitted
    /// (each leaf's most-hit triangles first and every node's kernel chosen
    /// from the new rays, as `bake --method ordered` chooses them for the
    /// SAH tree) and each input under each of the four fixed orders. The one
    /// cheapest on the validation rays is written. The inputs must hold the
    /// same triangles (in any order). Costs are exact counts, so a run
    /// repeats. `--in-place` runs srdh-core's run-time refit of one blob
    /// instead (what an engine runs with no builder).
    Refit(commands::refit::Args),
    /// Describe a blob: nodes, depth, leaf sizes, kernels, bytes.
    Info(commands::info::Args),
    /// Bake the embedded demo scene each way, show the costs and a picture; needs no files.
    Demo(commands::demo::Args),
}

fn main() -> ExitCode {
    let cli = match parse() {
        Ok(cli) => cli,
        Err(e) => return usage_error(&e),
    };
    let result = match cli.command {
        Command::Bake(args) => commands::bake::run(&args),
        Command::Rays(args) => commands::rays::run(&args),
        Command::Trace(args) => commands::trace::run(&args),
        Command::Render(args) => commands::render::run(&args),
        Command::Bench(args) => commands::bench::run(&args),
        Command::Stability(args) => commands::stability::run(&args),
        Command::Compare(args) => commands::compare::run(&args),
        Command::Refit(args) => commands::refit::run(&args),
        Command::Info(args) => commands::info::run(&args),
        Command::Demo(args) => commands::demo::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        // The reader of a pipe went away: end quietly, as ripgrep does.
        Err(e)
            if e.chain().any(|c| {
                c.downcast_ref::<output::StdoutError>()
                    .is_some_and(output::StdoutError::is_broken_pipe)
            }) =>
        {
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("srdh: error: {}", one_line(&e));
            ExitCode::FAILURE
        }
    }
}

/// The command line, parsed: `srdh bake`'s research switches are hidden
/// from its help unless `--help-experimental` asks for them.
fn parse() -> Result<Cli, clap::Error> {
    use clap::{CommandFactory, FromArgMatches};
    let experimental = std::env::args_os().any(|a| a == "--help-experimental");
    let command = Cli::command().mut_subcommand("bake", |bake| {
        commands::bake_config::experimental(bake, experimental)
    });
    Cli::from_arg_matches(&command.try_get_matches()?)
}

/// The error and its causes on one line, without backtrace, and without the
/// causes that an outer message already quotes (most of this crate's errors
/// include their source's text).
fn one_line(e: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if line.contains(text.trim()) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(text.trim());
    }
    line.replace(['\n', '\r'], " ")
}

/// Help and version as clap prints them; a usage error as one line on
/// stderr (clap's message, its details and the usage), exit status 2.
fn usage_error(e: &clap::Error) -> ExitCode {
    use clap::error::ErrorKind;
    if !e.use_stderr() || e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
        e.exit();
    }
    let mut parts = Vec::new();
    let mut usage = None;
    for line in e.render().to_string().lines().map(str::trim) {
        if line.is_empty() || line.starts_with("For more information") {
            continue;
        }
        if let Some(u) = line.strip_prefix("Usage: ") {
            usage = Some(u.to_owned());
        } else if let Some(tip) = line.strip_prefix("tip: ") {
            parts.push(format!("({tip})"));
        } else {
            parts.push(line.strip_prefix("error: ").unwrap_or(line).to_owned());
        }
    }
    if let Some(usage) = usage {
        parts.push(format!("(usage: {usage})"));
    }
    eprintln!("srdh: error: {}", parts.join(" "));
    ExitCode::from(2)
}
