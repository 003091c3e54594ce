//! `srdh`: bake shadow-ray BVHs, trace ray sets through mapped blobs, inspect
//! and compare them.

mod commands;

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
    Bake(commands::bake::Args),
    /// Generate the shadow rays of an N×N render of a scene (a `*.rays` file).
    Rays(commands::rays::Args),
    /// Trace a ray set through a blob: occlusion, cost and throughput.
    Trace(commands::trace::Args),
    /// Compare every method on a scene (cost, throughput, bake time).
    Bench(commands::bench::Args),
    /// Describe a blob: nodes, depth, leaf sizes, kernels, bytes.
    Info(commands::info::Args),
    /// Bake, render and trace the embedded demo scene; needs no files.
    Demo(commands::demo::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Bake(args) => commands::bake::run(&args),
        Command::Rays(args) => commands::rays::run(&args),
        Command::Trace(args) => commands::trace::run(&args),
        Command::Bench(args) => commands::bench::run(&args),
        Command::Info(args) => commands::info::run(&args),
        Command::Demo(args) => commands::demo::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: the error and its causes, no backtrace.
            eprintln!("srdh: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
