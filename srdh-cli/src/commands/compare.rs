//! `srdh compare`: Embree and srdh blobs side by side in one process.
//!
//! Needs the `embree` feature; without it the command parses and says how to
//! get a build that has it.

use std::path::PathBuf;

/// How to get a build of `srdh` that has `compare`.
#[cfg(not(feature = "embree"))]
const HOW_TO_GET_EMBREE: &str = "this build of srdh has no Embree; install Embree 3 (`apt-get install libembree-dev`) and build with `cargo build --release -p srdh-cli --features embree`";

/// Time Embree and each blob on one thread, passes interleaved, and check
/// Embree's answers against srdh's.
#[derive(clap::Args)]
#[cfg_attr(not(feature = "embree"), allow(dead_code))]
pub struct Args {
    /// One or more blobs of the same triangles, then the rays (`*.rays`).
    #[arg(required = true, num_args = 2.., value_name = "BLOB.srdh… RAYS.rays")]
    files: Vec<PathBuf>,
    /// Timed passes per tracer; best and median are reported.
    #[arg(long, default_value_t = 5, value_parser = super::at_least_one)]
    passes: usize,
    /// Also write the report as JSON here.
    #[arg(long, value_name = "OUT")]
    json: Option<PathBuf>,
}

#[cfg(not(feature = "embree"))]
pub fn run(_args: &Args) -> anyhow::Result<()> {
    anyhow::bail!("srdh compare: {HOW_TO_GET_EMBREE}")
}

#[cfg(feature = "embree")]
pub use with_embree::run;

#[cfg(feature = "embree")]
mod with_embree {
    use super::Args;
    use crate::embree::EmbreeScene;
    use crate::output::outln;
    use anyhow::Context;
    use serde::Serialize;
    use srdh_build::rayfile::parse_rays;
    use srdh_core::{occluded, BvhView, MappedBvh, Ray, Triangle};
    use srdh_eval::eval::{time_interleaved, time_pass, PassTimes};
    use std::path::Path;
    use std::time::Instant;

    /// Why blobs cannot be compared.
    #[derive(Debug, thiserror::Error)]
    enum CompareError {
        #[error("{blob} holds {found} triangles, {first} holds {expected}: compare blobs of one scene")]
        TriangleCount {
            blob: String,
            found: usize,
            first: String,
            expected: usize,
        },
        #[error("{blob} holds other triangles than {first} (same count): compare blobs of one scene")]
        TriangleSet { blob: String, first: String },
        #[error("{rays} of {total} rays answer differently from Embree beyond the t = tmin class ({blobs})")]
        OtherMismatches { rays: u64, total: usize, blobs: String },
    }

    /// One tracer's line of the report.
    #[derive(Serialize)]
    struct TracerReport {
        name: String,
        best_mrays_per_s: f64,
        median_mrays_per_s: f64,
        /// This tracer's median over Embree's (1 for Embree).
        median_vs_embree: f64,
        occluded: u64,
        /// Rays that srdh finds occluded only by a hit at exactly `tmin`
        /// (Embree's interval is open there); `None` for Embree itself.
        mismatches_tmin: Option<u64>,
        /// Any other disagreement with Embree: a bug (`None` for Embree).
        mismatches_other: Option<u64>,
    }

    #[derive(Serialize)]
    struct Report {
        cpu: String,
        embree: String,
        rays: usize,
        triangles: usize,
        passes: usize,
        threads: usize,
        embree_build_s: f64,
        tracers: Vec<TracerReport>,
    }

    pub fn run(args: &Args) -> anyhow::Result<()> {
        if let Some(path) = &args.json {
            crate::commands::check_output(
                path,
                &args
                    .files
                    .iter()
                    .map(std::path::PathBuf::as_path)
                    .collect::<Vec<_>>(),
            )?;
        }
        // clap asks for at least two files: one or more blobs, then the rays.
        let Some((rays_path, blob_paths)) = args.files.split_last() else {
            anyhow::bail!("give one or more blobs, then a ray file");
        };
        let maps = blob_paths
            .iter()
            .map(MappedBvh::open)
            .collect::<Result<Vec<_>, _>>()?;
        let views: Vec<_> = maps.iter().map(MappedBvh::view).collect();
        same_triangles(&views, blob_paths)?;
        let rays_map = crate::commands::map_file(rays_path)?;
        let rays = parse_rays(&rays_map)
            .with_context(|| format!("{} is not a valid ray file", rays_path.display()))?;

        let start = Instant::now();
        let embree = EmbreeScene::new(views[0].triangles())?;
        let embree_build_s = start.elapsed().as_secs_f64();
        let embree_answers: Vec<bool> = rays.iter().map(|r| embree.occluded(r)).collect();

        // Pass k: Embree, blob 1, blob 2, …; then pass k + 1.
        let times = time_interleaved(1 + views.len(), rays.len(), args.passes, |i| match i {
            0 => time_pass(rays, |r| embree.occluded(r)),
            i => time_pass(rays, |r| occluded(&views[i - 1], r)),
        });
        let embree_median = times[0].median_mrays_per_s();
        let line =
            |name: String, t: &PassTimes, occluded: u64, mismatches: Option<Mismatches>| TracerReport {
                name,
                best_mrays_per_s: t.best_mrays_per_s(),
                median_mrays_per_s: t.median_mrays_per_s(),
                median_vs_embree: if embree_median > 0.0 {
                    t.median_mrays_per_s() / embree_median
                } else {
                    0.0
                },
                occluded,
                mismatches_tmin: mismatches.map(|m| m.tmin),
                mismatches_other: mismatches.map(|m| m.other),
            };
        let mut tracers = vec![line(
            format!("Embree {}", embree.version()),
            &times[0],
            embree_answers.iter().map(|&a| u64::from(a)).sum(),
            None,
        )];
        for ((view, path), t) in views.iter().zip(blob_paths).zip(&times[1..]) {
            let (occluded_rays, m) = mismatches(view, rays, &embree_answers);
            tracers.push(line(display_name(path), t, occluded_rays, Some(m)));
        }
        let report = Report {
            cpu: cpu_model(),
            embree: embree.version(),
            rays: rays.len(),
            triangles: views[0].triangles().len(),
            passes: args.passes,
            threads: 1,
            embree_build_s,
            tracers,
        };
        print_report(&report)?;
        if let Some(path) = &args.json {
            crate::commands::write_json(path, &report)?;
        }
        let other: Vec<&TracerReport> = report
            .tracers
            .iter()
            .filter(|t| t.mismatches_other.unwrap_or(0) > 0)
            .collect();
        if let Some(most) = other.iter().filter_map(|t| t.mismatches_other).max() {
            let blobs = other
                .iter()
                .map(|t| t.name.as_str())
                .collect::<Vec<_>>()
                .join(", ");
            return Err(CompareError::OtherMismatches {
                rays: most,
                total: rays.len(),
                blobs,
            }
            .into());
        }
        Ok(())
    }

    /// A blob's name for the table: its file name.
    fn display_name(path: &Path) -> String {
        path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        )
    }

    /// Every blob holds the first one's triangles, as a multiset (leaf
    /// order differs between trees), bit for bit.
    fn same_triangles(views: &[BvhView<'_>], paths: &[std::path::PathBuf]) -> Result<(), CompareError> {
        let sorted = |tris: &[Triangle]| {
            let mut keys: Vec<[u32; 9]> = tris
                .iter()
                .map(|t| {
                    let [a, b, c] = t.v;
                    [a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2]].map(f32::to_bits)
                })
                .collect();
            keys.sort_unstable();
            keys
        };
        let first = sorted(views[0].triangles());
        for (view, path) in views.iter().zip(paths).skip(1) {
            let name = || path.display().to_string();
            let first_name = || paths[0].display().to_string();
            if view.triangles().len() != first.len() {
                return Err(CompareError::TriangleCount {
                    blob: name(),
                    found: view.triangles().len(),
                    first: first_name(),
                    expected: first.len(),
                });
            }
            if sorted(view.triangles()) != first {
                return Err(CompareError::TriangleSet {
                    blob: name(),
                    first: first_name(),
                });
            }
        }
        Ok(())
    }

    /// Disagreements of a blob with Embree.
    #[derive(Clone, Copy)]
    struct Mismatches {
        tmin: u64,
        other: u64,
    }

    /// The blob's occluded count and its disagreements with Embree. A ray
    /// is of the t = tmin class when srdh says occluded, Embree not, and srdh
    /// no longer does with tmin moved to the next f32 up: its only hit is at
    /// exactly tmin, which srdh's closed interval counts and Embree's open
    /// one does not.
    fn mismatches(view: &BvhView<'_>, rays: &[Ray], embree: &[bool]) -> (u64, Mismatches) {
        let mut m = Mismatches { tmin: 0, other: 0 };
        let mut occluded_rays = 0;
        for (ray, &theirs) in rays.iter().zip(embree) {
            let ours = occluded(view, ray);
            occluded_rays += u64::from(ours);
            if ours == theirs {
                continue;
            }
            let nudged = Ray {
                tmin: next_up(ray.tmin),
                ..*ray
            };
            if ours && !occluded(view, &nudged) {
                m.tmin += 1;
            } else {
                m.other += 1;
            }
        }
        (occluded_rays, m)
    }

    /// The least f32 greater than `x` (`x` itself for NaN and +∞);
    /// `f32::next_up` is newer than this crate's minimum Rust.
    fn next_up(x: f32) -> f32 {
        if x.is_nan() || x == f32::INFINITY {
            x
        } else if x == 0.0 {
            f32::from_bits(1)
        } else if x > 0.0 {
            f32::from_bits(x.to_bits() + 1)
        } else {
            f32::from_bits(x.to_bits() - 1)
        }
    }

    /// The CPU's model name from /proc/cpuinfo (Linux), else "unknown".
    fn cpu_model() -> String {
        std::fs::read_to_string("/proc/cpuinfo")
            .ok()
            .and_then(|text| {
                text.lines()
                    .find(|l| l.starts_with("model name"))
                    .and_then(|l| l.split_once(':'))
                    .map(|(_, name)| name.trim().to_owned())
            })
            .unwrap_or_else(|| "unknown".to_owned())
    }

    fn print_report(r: &Report) -> anyhow::Result<()> {
        outln!("cpu             {}", r.cpu);
        outln!(
            "embree          {} (RTC_BUILD_QUALITY_HIGH, rtcOccluded1, built in {:.2} s)",
            r.embree,
            r.embree_build_s
        );
        outln!("triangles       {}", r.triangles);
        outln!("rays            {}", r.rays);
        outln!(
            "timing          {} thread, {} passes per tracer, interleaved; Mrays/s",
            r.threads,
            r.passes
        );
        let width = r
            .tracers
            .iter()
            .map(|t| t.name.chars().count())
            .max()
            .unwrap_or(0)
            .max(6);
        outln!(
            "{:<width$}  {:>8}  {:>8}  {:>9}  {:>8}  {:>9}  {:>6}",
            "tracer",
            "best",
            "median",
            "÷ Embree",
            "occluded",
            "t = tmin",
            "other"
        );
        for t in &r.tracers {
            let count = |c: Option<u64>| c.map_or_else(|| "-".to_owned(), |c| c.to_string());
            outln!(
                "{:<width$}  {:>8.2}  {:>8.2}  {:>9.2}  {:>8}  {:>9}  {:>6}",
                t.name,
                t.best_mrays_per_s,
                t.median_mrays_per_s,
                t.median_vs_embree,
                t.occluded,
                count(t.mismatches_tmin),
                count(t.mismatches_other)
            );
        }
        Ok(())
    }
}
