//! `srdh refit`: it keeps the cheapest candidate, refuses blobs of other
//! scenes, and `--in-place` writes the library's refit.

use srdh_build::blob::{encode_blob, read_blob};
use srdh_build::rayfile::read_rays;
use srdh_build::sah::{build_sah, SahConfig};
use srdh_core::BvhView;
use srdh_eval::procedural::city;

#[macro_use]
mod support;
use support::{fails, ok, provenance_of, Fixture};

/// `srdh refit` writes the candidate it names as kept, whose cost on the
/// validation rays is the least it printed and what `srdh trace` counts;
/// it refuses blobs of other triangles, saying so.
#[test]
fn refit_keeps_the_cheapest_candidate_and_refuses_blobs_of_other_scenes() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let (srdh_blob, sah_blob) = (f.path("s.srdh"), f.path("s.sah.srdh"));
    ok(args!["bake", scene, "-o", srdh_blob, "--train-res", "8"]);
    ok(args!["bake", scene, "-o", sah_blob, "--method", "sah"]);
    let (new, val) = (f.path("new.rays"), f.path("val.rays"));
    ok(args!["rays", scene, "--res", "12", "--seed", "3", "-o", new]);
    ok(args!["rays", scene, "--res", "9", "--seed", "4", "-o", val]);
    let out_blob = f.path("out.srdh");
    let out = ok(args![
        "refit",
        srdh_blob,
        sah_blob,
        "--rays",
        new,
        "--validate",
        val,
        "-o",
        out_blob
    ]);
    let costs: Vec<f64> = out
        .lines()
        .filter(|l| l.starts_with("  "))
        .map(|l| l.split_whitespace().nth(2).unwrap().parse().unwrap())
        .collect();
    assert_eq!(costs.len(), 10, "{out}");
    let kept = out.lines().find(|l| l.ends_with("<- kept")).unwrap();
    let kept_cost: f64 = kept.split_whitespace().nth(2).unwrap().parse().unwrap();
    assert!(costs.iter().all(|&c| kept_cost <= c), "{out}");
    assert!(out.contains("took") && out.contains(" ms"), "{out}");
    // The written blob costs the validation rays what was printed.
    let blob = read_blob(&out_blob).unwrap();
    let view = BvhView::from_bytes(&blob).unwrap();
    let counts = srdh_eval::eval::count(&view, &read_rays(&val).unwrap()).0;
    assert_eq!(format!("{:.3}", counts.cost_per_ray()), format!("{kept_cost:.3}"));
    // Without --validate, half of NEW validates; a run repeats.
    let split = ok(args!["refit", srdh_blob, "--rays", new, "-o", out_blob]);
    assert!(split.contains("split by splitmix64"), "{split}");
    let again = ok(args!["refit", srdh_blob, "--rays", new, "-o", out_blob]);
    let without_ms = |s: &str| {
        s.lines()
            .filter(|l| !l.starts_with("took"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(without_ms(&split), without_ms(&again));
    // A blob of other triangles is refused, and the output kept.
    let before = std::fs::read(&out_blob).unwrap();
    let other = f.path("other.srdh");
    let city = city(300, 1);
    let bvh = build_sah(&city.triangles, &SahConfig::default()).unwrap();
    std::fs::write(&other, encode_blob(bvh.view()).unwrap()).unwrap();
    fails(
        args!["refit", srdh_blob, other, "--rays", new, "-o", out_blob],
        &["other.srdh", "triangles", "different"],
    );
    assert_eq!(std::fs::read(&out_blob).unwrap(), before);
    // The output may not be an input.
    fails(
        args!["refit", srdh_blob, "--rays", new, "-o", srdh_blob],
        &["refusing to overwrite an input"],
    );
    // The refit blob keeps its input's record and adds its own line.
    let (input, refitted) = (provenance_of(&srdh_blob), provenance_of(&out_blob));
    let refit_line = refitted
        .strip_prefix(&input)
        .unwrap_or_else(|| panic!("{input}\n---\n{refitted}"));
    assert!(
        refit_line.starts_with("refit: input 0 ")
            && refit_line.contains(" validation rays (split off the new rays)"),
        "{refit_line}"
    );
    assert_eq!(refit_line.lines().count(), 1, "{refit_line}");
}

/// `srdh refit --in-place` (srdh-core's run-time refit) writes the bytes the
/// library's refit of the blob on NEW writes when it keeps the wide shape,
/// and says what it kept; it refits one blob, with no validation rays.
#[test]
fn refit_in_place_writes_the_librarys_refit() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let blob = f.path("s.srdh");
    ok(args!["bake", scene, "-o", blob, "--train-res", "8"]);
    let new = f.path("new.rays");
    ok(args!["rays", scene, "--res", "12", "--seed", "3", "-o", new]);
    let out_blob = f.path("out.srdh");
    let out = ok(args!["refit", blob, "--rays", new, "--in-place", "-o", out_blob]);
    for needle in ["refitted", "front-to-back", "kept", " ms"] {
        assert!(out.contains(needle), "{needle}: {out}");
    }
    let input = read_blob(&blob).unwrap();
    let bvh = srdh_build::tree::Bvh::from_view(&BvhView::from_bytes(&input).unwrap()).unwrap();
    let rays = read_rays(&new).unwrap();
    let config = srdh_build::bake::BakeConfig::default();
    let keep = srdh_build::refit::RefitWide::Keep;
    let (refitted, _) = srdh_build::refit::refit_tree_with(&bvh, &rays, &config, keep);
    let written = std::fs::read(&out_blob).unwrap();
    assert!(
        written == encode_blob(refitted.view()).unwrap()[..],
        "not the library's bytes"
    );
    fails(
        args!["refit", blob, blob, "--rays", new, "--in-place", "-o", out_blob],
        &["--in-place refits one blob, 2 were given"],
    );
    fails(
        args![
            "refit",
            blob,
            "--rays",
            new,
            "--validate",
            new,
            "--in-place",
            "-o",
            out_blob
        ],
        &["--in-place"],
    );
}
