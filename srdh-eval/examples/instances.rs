//! A baked level with props that move: the level (a procedural city) and
//! three prop prototypes are baked once; the props are then scattered over
//! the streets and the top level rebuilt, as it would be each frame they
//! move, and the level's shadow rays traced through it.
//!
//! Prints, for several prop counts, the top level's rebuild time, the time
//! to check kept arrays instead, and the kernel choice's; the box and
//! triangle tests per ray with front-to-back and with chosen top kernels;
//! and single-thread throughput against the level alone, every tracer
//! timed round-robin in one run.
//!
//! `cargo run --release -p srdh-eval --example instances [LEVEL_TRIANGLES] [MAX_PROPS]`
//! (defaults 100000 and 1000).

use srdh_build::bake::{bake, BakeConfig};
use srdh_build::instances::TopLevel;
use srdh_build::raygen::{shadow_rays, splitmix64};
use srdh_core::{instance, occluded, occluded_counted, Instance, InstanceError, TopLevelView};
use srdh_eval::eval::{time_interleaved, time_pass};
use srdh_eval::procedural::city;
use std::time::{Duration, Instant};

/// Passes per timed tracer, and repetitions of each timed build.
const PASSES: usize = 7;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let level_triangles: usize = args.next().map_or(Ok(100_000), |a| a.parse())?;
    let max_props: usize = args.next().map_or(Ok(1000), |a| a.parse())?;

    let level_scene = city(level_triangles, 1);
    let level = bake(&level_scene, &BakeConfig::default())?;
    let prop_trees = (0..3)
        .map(|k| bake(&city(1500, 10 + k), &BakeConfig::default()))
        .collect::<Result<Vec<_>, _>>()?;
    let mut prototypes = vec![level.view()];
    prototypes.extend(prop_trees.iter().map(|t| t.view()));
    let rays = shadow_rays(&level_scene, &level.view(), 256, 0);
    let training = shadow_rays(&level_scene, &level.view(), 32, 1);
    let extent = level_scene
        .triangles
        .iter()
        .flat_map(|t| t.v)
        .fold(0.0f32, |m, p| m.max(p[0]).max(p[2]));
    println!(
        "level: {level_triangles} triangles, {extent:.0} m across; props: 3 prototypes of 1500 triangles; \
         {} eval rays, {} training rays",
        rays.len(),
        training.len()
    );

    let mut props = vec![1, 10, 100, 1000, 10_000];
    props.retain(|&n| n <= max_props);
    println!(
        "\n{:>6} {:>10} {:>10} {:>10} {:>14} {:>14} {:>9}",
        "props", "build ms", "check ms", "train ms", "tests (f-to-b)", "tests (chosen)", "occluded"
    );
    let mut rows = Vec::new();
    for &n in &props {
        let instances = scatter(n, extent)?;
        let build = median_time(|| TopLevel::build(&prototypes, &instances).map(|_| ()))?;
        let mut top = TopLevel::build(&prototypes, &instances)?;
        // What a program that keeps the arrays pays instead of a rebuild.
        let check =
            median_time(|| TopLevelView::new(top.nodes(), top.instances(), top.prototypes()).map(|_| ()))?;
        let front_to_back = top.clone();
        let start = Instant::now();
        top.choose_kernels(&training);
        let train = start.elapsed();
        let tests = |top: &TopLevel<'_>| -> f64 {
            let view = top.view();
            let sum: u64 = rays
                .iter()
                .map(|r| instance::occluded_counted(&view, r).1.tests())
                .sum();
            sum as f64 / rays.len() as f64
        };
        let occluded_share =
            rays.iter().filter(|r| instance::occluded(&top.view(), r)).count() as f64 / rays.len() as f64;
        let (ftb_tests, chosen_tests) = (tests(&front_to_back), tests(&top));
        rows.push((n, front_to_back, top));
        println!(
            "{n:>6} {:>10.3} {:>10.3} {:>10.1} {ftb_tests:>14.1} {chosen_tests:>14.1} {:>8.1}%",
            ms(build),
            ms(check),
            ms(train),
            100.0 * occluded_share,
        );
    }

    // Throughput, one thread, every tracer timed round-robin.
    let level_view = level.view();
    let level_tests: f64 = rays
        .iter()
        .map(|r| {
            let s = occluded_counted(&level_view, r).1;
            (s.nodes + s.triangles) as f64
        })
        .sum::<f64>()
        / rays.len() as f64;
    let mut names = vec!["level alone (BvhView)".to_owned()];
    let mut views = Vec::new();
    for (n, front_to_back, chosen) in &rows {
        names.push(format!("{n} props, front-to-back top"));
        views.push(front_to_back.view());
        names.push(format!("{n} props, chosen top kernels"));
        views.push(chosen.view());
    }
    let times = time_interleaved(views.len() + 1, rays.len(), PASSES, |i| {
        if i == 0 {
            time_pass(&rays, |r| occluded(&level_view, r))
        } else {
            time_pass(&rays, |r| instance::occluded(&views[i - 1], r))
        }
    });
    let base = times[0].median_mrays_per_s();
    println!("\nlevel alone: {level_tests:.1} tests per ray");
    println!(
        "{:<36} {:>10} {:>12}",
        "tracer (one thread)", "Mrays/s", "vs level"
    );
    for (name, t) in names.iter().zip(&times) {
        let rate = t.median_mrays_per_s();
        println!("{name:<36} {rate:>10.2} {:>11.2}×", rate / base);
    }
    Ok(())
}

/// `n` props on the city's streets: each a random prototype, turned about
/// the vertical, scaled to 4–12% (a 40 m block becomes a 2–5 m prop), a
/// third of them mirrored; and the level itself, unmoved, as instance 0.
fn scatter(n: usize, extent: f32) -> Result<Vec<Instance>, InstanceError> {
    let mut state = 0x5EED_u64;
    let mut uniform = move || {
        state = splitmix64(state);
        (state >> 40) as f32 / (1u64 << 24) as f32
    };
    let identity = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]];
    let mut instances = vec![Instance::new(identity, 0)?];
    let streets = (extent / 40.0).floor().max(1.0);
    for _ in 0..n {
        let (sin, cos) = (uniform() * std::f32::consts::TAU).sin_cos();
        let scale = 0.04 + 0.08 * uniform();
        let mirror = if uniform() < 1.0 / 3.0 { -1.0 } else { 1.0 };
        // Along a street running in z (x near a multiple of 40 m).
        let x = 40.0 * (uniform() * streets).floor() + 8.0 * (uniform() - 0.5);
        let z = extent * uniform();
        let m = [
            [mirror * scale * cos, 0.0, scale * sin, x],
            [0.0, scale, 0.0, 0.0],
            [-mirror * scale * sin, 0.0, scale * cos, z],
        ];
        let prototype = 1 + (uniform() * 3.0) as u32 % 3;
        instances.push(Instance::new(m, prototype)?);
    }
    Ok(instances)
}

/// The median of `PASSES` runs of `f`.
fn median_time<E>(mut f: impl FnMut() -> Result<(), E>) -> Result<Duration, E> {
    let mut times = Vec::with_capacity(PASSES);
    for _ in 0..PASSES {
        let start = Instant::now();
        f()?;
        times.push(start.elapsed());
    }
    times.sort();
    Ok(times[PASSES / 2])
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}
