//! The run-time refit beside the library's, timed in one process:
//! `cargo run --release -p srdh-build --example refit_time -- BLOB RAYS [ROUNDS]`.
//!
//! Each round refits BLOB from RAYS, on one thread, three ways:
//! - srdh-build's `refit_tree`, what `srdh refit` reports as its refit (it
//!   also reopens the wide nodes by the rays' visits);
//! - srdh-build's blob to blob with the wide shape kept (`Bvh::from_view`,
//!   `refit_tree_with(.., RefitWide::Keep)`, `encode_blob`);
//! - srdh-core's `refit_in_place` on a copy of BLOB (validation and
//!   checksum included), which must write the bytes of the second.
//!
//! Prints each one's median wall-clock milliseconds and, where Linux's
//! scheduler reports it (`/proc/self/task/*/sched`), its mean CPU
//! milliseconds, which a loaded machine's wall clock inflates.

use srdh_build::bake::BakeConfig;
use srdh_build::blob::{encode_blob, BlobBytes};
use srdh_build::rayfile::read_rays;
use srdh_build::refit::{core_options, refit_tree, refit_tree_with, RefitWide};
use srdh_build::tree::Bvh;
use srdh_core::refit::{refit_in_place, scratch_len};
use srdh_core::BvhView;
use std::path::PathBuf;
use std::time::Instant;

/// CPU milliseconds this process's threads have run, if the scheduler says.
fn cpu_ms() -> Option<f64> {
    let mut total = 0.0;
    for task in std::fs::read_dir("/proc/self/task").ok()? {
        let sched = std::fs::read_to_string(task.ok()?.path().join("sched")).ok()?;
        let line = sched.lines().find(|l| l.starts_with("se.sum_exec_runtime"))?;
        total += line.split(':').nth(1)?.trim().parse::<f64>().ok()?;
    }
    Some(total)
}

/// One way's wall-clock milliseconds per round, and CPU milliseconds summed.
#[derive(Default)]
struct Times {
    wall: Vec<f64>,
    cpu: Option<f64>,
    cpu_unknown: bool,
}

impl Times {
    fn time<R>(&mut self, f: impl FnOnce() -> R) -> R {
        let (start, cpu_start) = (Instant::now(), cpu_ms());
        let result = f();
        self.wall.push(start.elapsed().as_secs_f64() * 1e3);
        match (cpu_start, cpu_ms()) {
            (Some(a), Some(b)) => self.cpu = Some(self.cpu.unwrap_or(0.0) + b - a),
            _ => self.cpu_unknown = true,
        }
        result
    }

    fn median(&self) -> f64 {
        let mut wall = self.wall.clone();
        wall.sort_by(f64::total_cmp);
        wall[wall.len() / 2]
    }

    fn mean_cpu(&self) -> Option<f64> {
        self.cpu
            .filter(|_| !self.cpu_unknown)
            .map(|ms| ms / self.wall.len() as f64)
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let (Some(blob), Some(rays)) = (args.next().map(PathBuf::from), args.next().map(PathBuf::from)) else {
        return Err("usage: refit_time BLOB RAYS [ROUNDS]".into());
    };
    let rounds: usize = args.next().map(|r| r.parse()).transpose()?.unwrap_or(9).max(1);
    // The library's one thread is rayon's, the core's this one: CPU time is
    // summed over the process's threads.
    rayon::ThreadPoolBuilder::new().num_threads(1).build_global()?;
    let mut input = BlobBytes::new();
    input.extend_from_slice(&std::fs::read(&blob)?);
    let rays = read_rays(&rays)?;
    let config = BakeConfig::default();
    let options = core_options(&config).ok_or("the default costs are one a test")?;
    let view = BvhView::from_bytes(&input)?;
    println!(
        "{}: {} triangles, {} nodes, {} wide nodes, {} bytes; {} rays",
        blob.display(),
        view.triangles().len(),
        view.nodes().len(),
        view.wide_nodes().len(),
        input.len(),
        rays.len()
    );
    let start = Instant::now();
    let words = scratch_len(&view, &rays);
    println!(
        "scratch: {words} words ({:.2} MB), sized in {:.2} ms",
        words as f64 * 4e-6,
        start.elapsed().as_secs_f64() * 1e3
    );
    let mut scratch = vec![0u32; words];
    let loaded = Bvh::from_view(&view)?;
    let (mut reopen, mut keep, mut core) = (Times::default(), Times::default(), Times::default());
    for _ in 0..rounds {
        reopen.time(|| refit_tree(&loaded, &rays, &config));
        let written = keep.time(|| {
            let loaded = Bvh::from_view(&BvhView::from_bytes(&input)?)?;
            let (refitted, _) = refit_tree_with(&loaded, &rays, &config, RefitWide::Keep);
            Ok::<_, Box<dyn std::error::Error>>(encode_blob(refitted.view())?)
        })?;
        let mut bytes = input.clone();
        core.time(|| refit_in_place(&mut bytes, &rays, &mut scratch, &options))?;
        if bytes[..] != written[..] {
            return Err("the core and the library wrote different blobs".into());
        }
    }
    println!("{rounds} rounds, one thread: median wall ms, mean CPU ms, the core's CPU ms over this one's");
    let core_cpu = core.mean_cpu();
    for (name, times) in [
        ("library refit_tree (srdh refit's)", &reopen),
        ("library blob to blob, shape kept", &keep),
        ("core refit_in_place", &core),
    ] {
        let cpu = times.mean_cpu();
        let show = |ms: Option<f64>| ms.map_or("-".to_owned(), |ms| format!("{ms:.2}"));
        let ratio = core_cpu.zip(cpu).map(|(c, t)| c / t);
        println!(
            "  {name:<34} {:8.2} {:>8} {:>6}",
            times.median(),
            show(cpu),
            show(ratio)
        );
    }
    Ok(())
}
