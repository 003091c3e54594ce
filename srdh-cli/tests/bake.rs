//! `srdh bake` end to end: every method, kernel, top and shaping bakes
//! blobs whose answers match a brute force, given training rays bake as
//! their pre-render does, and auto, presets and research switches behave
//! as documented.

use srdh_build::blob::{encode_blob, read_blob};
use srdh_build::rayfile::{encode_rays, read_rays};
use srdh_build::raygen::shadow_rays;
use srdh_build::sah::{build_sah, SahConfig};
use srdh_build::scene::Scene;
use srdh_core::{occluded_brute_force, BvhView, Kernel};
use srdh_eval::procedural::city;
use std::ffi::OsStr;
use std::path::Path;

#[macro_use]
mod support;
use support::{brute_force, fails, named_costs, ok, provenance_of, read_json, srdh, text, tree_of, Fixture};

/// `--sah-kernel` gives every node of a `--method sah` tree one kernel, with
/// the brute-force answers; the methods that choose kernels refuse it.
#[test]
fn an_sah_tree_takes_any_one_kernel() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let rays = f.path("eval.rays");
    ok(args!["rays", scene, "--res", "16", "-o", rays]);
    let expected = brute_force(&scene, &rays);
    for (kernel, counts) in [
        ("left-first", [1, 0, 0, 0]),
        ("right-first", [0, 1, 0, 0]),
        ("front-to-back", [0, 0, 1, 0]),
        ("back-to-front", [0, 0, 0, 1]),
    ] {
        let blob = f.path(&format!("{kernel}.srdh"));
        ok(args![
            "bake",
            scene,
            "-o",
            blob,
            "--method",
            "sah",
            "--sah-kernel",
            kernel
        ]);
        let bytes = read_blob(&blob).unwrap();
        let view = BvhView::from_bytes(&bytes).unwrap();
        let inner: Vec<_> = view.nodes().iter().filter(|n| !n.is_leaf()).collect();
        assert!(!inner.is_empty());
        for (k, &expect) in Kernel::ALL.iter().zip(&counts) {
            let n = inner.iter().filter(|n| n.kernel() == *k).count();
            assert_eq!(n, expect * inner.len(), "{kernel}: {k:?}");
        }
        let occ = f.path(&format!("{kernel}.occ"));
        ok(args!["trace", blob, rays, "-o", occ]);
        assert_eq!(std::fs::read(&occ).unwrap(), expected, "{kernel}");
    }
    let x = f.path("x.srdh");
    for method in ["ordered", "srdh"] {
        fails(
            args![
                "bake",
                scene,
                "-o",
                x,
                "--method",
                method,
                "--sah-kernel",
                "back-to-front"
            ],
            &[
                "--sah-kernel",
                "--method sah",
                &format!("--method {method} chooses"),
            ],
        );
    }
    assert!(!x.exists());
}

#[test]
fn every_method_bakes_and_traces_the_brute_force_answers() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let rays = f.path("eval.rays");
    let out = ok(args!["rays", scene, "--res", "24", "-o", rays]);
    assert!(out.contains("shadow rays (24×24 render)"), "{out}");
    let expected = brute_force(&scene, &rays);
    let occluded = expected.iter().filter(|&&b| b == 1).count();
    assert!(
        occluded > 0 && occluded < expected.len(),
        "{occluded} of {}",
        expected.len()
    );

    for method in ["sah", "ordered", "srdh", "auto"] {
        let blob = f.path(&format!("{method}.srdh"));
        // The SAH tree reads no rays, so takes no training resolution.
        let train_res: &[&OsStr] = if method == "sah" {
            args![]
        } else {
            args!["--train-res", "8"]
        };
        let out = ok(args!["bake", scene, "-o", blob, "--method", method]
            .iter()
            .chain(train_res));
        assert_eq!(
            out.contains("\n  auto: box + triangle tests per validation ray ("),
            method == "auto",
            "{out}"
        );
        assert!(
            out.starts_with(&format!("baked {} into {} (", scene.display(), blob.display())),
            "{out}"
        );
        assert!(out.contains("\n  15 triangles, "), "{out}");
        assert!(out.contains("\ntook ") && out.contains(", SAH build "), "{out}");
        assert_eq!(out.contains("SRDH build"), method == "srdh", "{out}");
        assert!(
            out.contains(&format!("next: srdh info {}", blob.display())),
            "{out}"
        );
        // Words, not the enum's Debug names.
        for debug in ["Sah", "Ordered", "Srdh", "Auto"] {
            assert!(!out.contains(&format!(", {debug})")), "{out}");
        }
        let bytes = read_blob(&blob).unwrap();
        assert_eq!(BvhView::from_bytes(&bytes).unwrap().triangles().len(), 15);

        let info = ok(args!["info", blob]);
        assert!(info.contains("\nscene    15 triangles, within x "), "{info}");
        assert!(
            info.contains(&format!("format version {}, ", srdh_core::blob::FORMAT_VERSION))
                && info.contains(&format!("({} bytes, ", bytes.len())),
            "{info}"
        );
        // The blob records how it was baked, and info shows it.
        let method_line = if method == "auto" {
            "\nmethod   ".to_owned()
        } else {
            format!("\nmethod   {method}: ")
        };
        assert!(info.contains(&method_line), "{info}");
        for key in ["training", "reason  ", "preset  "] {
            assert!(info.contains(&format!("\n{key} ")), "{info}");
        }
        let given = if method == "sah" {
            "--method"
        } else {
            "--method --train-res"
        };
        assert!(
            info.contains(&format!("\npreset   default, with {given}\n")),
            "{info}"
        );
        assert_eq!(info.contains("\nvalidate "), method == "auto", "{info}");
        assert_eq!(info.contains("\ncosts    8×8 ("), method == "auto", "{info}");

        let occ = f.path(&format!("{method}.occ"));
        ok(args!["trace", blob, rays, "-o", occ, "--passes", "2"]);
        assert_eq!(std::fs::read(&occ).unwrap(), expected, "{method}");

        let json = ok(args![
            "trace",
            blob,
            rays,
            "--json",
            "--passes",
            "1",
            "--threads",
            "2"
        ]);
        assert_eq!(json.lines().count(), 1, "{json}");
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        let object = v.as_object().unwrap();
        let mut keys: Vec<&str> = object.keys().map(String::as_str).collect();
        keys.sort_unstable();
        assert_eq!(
            keys,
            [
                "mrays_per_s",
                "nodes_per_ray",
                "occluded",
                "occluded_fraction",
                "rays",
                "seconds",
                "tris_per_ray",
                "wide_boxes_per_ray",
                "wide_nodes_per_ray",
                "wide_tris_per_ray"
            ]
        );
        assert_eq!(v["rays"].as_u64(), Some(expected.len() as u64));
        assert_eq!(v["occluded"].as_u64(), Some(occluded as u64));
        let fraction = v["occluded_fraction"].as_f64().unwrap();
        assert!((fraction - occluded as f64 / expected.len() as f64).abs() < 1e-12);
        for key in ["nodes_per_ray", "tris_per_ray", "mrays_per_s", "seconds"] {
            let x = v[key].as_f64().unwrap_or(-1.0);
            assert!(x.is_finite() && x >= 0.0, "{key} = {}", v[key]);
        }
        assert!(v["nodes_per_ray"].as_f64().unwrap() >= 1.0);
    }
}

#[test]
fn second_sets_of_tops_bake_the_brute_force_answers_and_say_what_was_shaped() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let rays = f.path("eval.rays");
    ok(args!["rays", scene, "--res", "24", "-o", rays]);
    let expected = brute_force(&scene, &rays);
    // The lights sit above the scene, so its shadow rays head several ways:
    // `--kernel-axes both` shapes a top for each axis mode.
    for (flag, shaped) in [
        (
            "--kernel-axes",
            ["0.9 two-level", "0.9 any-axis two-level", "1", "1 any-axis"],
        ),
        ("--two-level-tops", ["0.9", "0.9 two-level", "1", "1 two-level"]),
    ] {
        let blob = f.path("both.srdh");
        let out = ok(args![
            "bake",
            scene,
            "-o",
            blob,
            "--method",
            "srdh",
            flag,
            "both",
            "--train-res",
            "8",
            "--verbose"
        ]);
        // `…per training ray): V1 C1, V2 C2, …; kept V`: each top shaped, in
        // order, with its cost, and the kept one the cheapest.
        let (costs, kept) = out
            .split_once(
                "tree tops shaped (hit price exponent and estimate: box + triangle tests per training ray): ",
            )
            .and_then(|(_, rest)| rest.split_once('\n'))
            .and_then(|(line, _)| line.rsplit_once("; kept "))
            .unwrap_or_else(|| panic!("{flag}: {out}"));
        let costs = named_costs(costs);
        let names: Vec<&str> = costs.iter().map(|&(name, _)| name).collect();
        assert_eq!(names, shaped, "{flag}");
        let cheapest = costs.iter().map(|&(_, c)| c).fold(f64::INFINITY, f64::min);
        assert!(
            costs.iter().any(|&(name, c)| name == kept && c == cheapest),
            "{flag}: {out}"
        );
        let occ = f.path("both.occ");
        ok(args!["trace", blob, rays, "-o", occ]);
        assert_eq!(std::fs::read(&occ).unwrap(), expected, "{flag}");
    }
}

#[test]
fn both_shapings_bake_the_brute_force_answers_and_keep_the_cheaper() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let rays = f.path("eval.rays");
    ok(args!["rays", scene, "--res", "24", "-o", rays]);
    let expected = brute_force(&scene, &rays);
    let blob = f.path("both.srdh");
    let out = ok(args![
        "bake",
        scene,
        "-o",
        blob,
        "--method",
        "srdh",
        "--top-kernels",
        "both",
        "--train-res",
        "8",
        "--verbose"
    ]);
    // `kernel sets shaped with (…after the kernel re-choice): all A, lr B; kept K`
    let (costs, kept) = out
        .split_once("kernel sets shaped with (tests per training ray after the kernel re-choice): ")
        .and_then(|(_, rest)| rest.split_once('\n'))
        .and_then(|(line, _)| line.rsplit_once("; kept "))
        .unwrap_or_else(|| panic!("{out}"));
    let costs = named_costs(costs);
    assert_eq!(
        costs.iter().map(|&(n, _)| n).collect::<Vec<_>>(),
        ["all", "lr"],
        "{out}"
    );
    // Printed to two decimals: the kept tree is never the dearer by more.
    let cost_of = |name: &str| costs.iter().find(|&&(n, _)| n == name).unwrap().1;
    let other = if kept == "all" { "lr" } else { "all" };
    assert!(cost_of(kept) <= cost_of(other) + 0.005, "{out}");
    let occ = f.path("both.occ");
    ok(args!["trace", blob, rays, "-o", occ]);
    assert_eq!(std::fs::read(&occ).unwrap(), expected);
    // With the `lr` kernels there is one shaping, and nothing to say of it.
    let out = ok(args![
        "bake",
        scene,
        "-o",
        blob,
        "--method",
        "srdh",
        "--kernels",
        "lr",
        "--train-res",
        "8",
        "--verbose"
    ]);
    assert!(
        out.contains("tree tops shaped") && !out.contains("shaped with"),
        "{out}"
    );
    // Asked for a second shaping with lr beside the lr kernels' one, the
    // bake refuses rather than shape one without a word.
    fails(
        args![
            "bake",
            scene,
            "-o",
            f.path("x.srdh"),
            "--top-kernels",
            "both",
            "--kernels",
            "lr"
        ],
        &["conflicting build settings", "top kernels `both`", "kernels lr"],
    );
    assert!(!f.path("x.srdh").exists());
}

#[test]
fn rays_are_the_librarys_rays_and_empty_sets_trace() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let rays = f.path("r.rays");
    ok(args!["rays", scene, "--res", "8", "-o", rays, "--seed", "3"]);
    let loaded = Scene::load(&scene).unwrap();
    let bvh = build_sah(&loaded.triangles, &SahConfig::default()).unwrap();
    let expected = shadow_rays(&loaded, &bvh.view(), 8, 3);
    assert!(!expected.is_empty() && expected.len() <= 8 * 8 * 2);
    assert_eq!(std::fs::read(&rays).unwrap(), encode_rays(&expected).unwrap());

    // An empty ray set is valid: zero rays, zero occluded.
    let (blob, _) = f.blob_and_rays();
    let empty = f.write("empty.rays", encode_rays(&[]).unwrap());
    let json = ok(args!["trace", blob, empty, "--json", "--passes", "1"]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!((v["rays"].as_u64(), v["occluded"].as_u64()), (Some(0), Some(0)));
    let occ = f.path("empty.occ");
    ok(args!["trace", blob, empty, "-o", occ, "--passes", "1"]);
    assert!(std::fs::read(&occ).unwrap().is_empty());
}

/// `--train-rays` trains on a ray file: the pre-render `bake` and `bench`
/// would make, written by `srdh rays`, gives byte for byte the blob and
/// exactly the costs the pre-render gives; a file of rays that hit nothing
/// bakes with a warning; misuse is a one-line error.
#[test]
fn given_training_rays_bake_and_bench_as_their_pre_render_does() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let rays = f.path("train.rays");
    // The pre-render a bake trains on: seed 1 (`BakeConfig`'s), here 8×8.
    ok(args!["rays", scene, "--res", "8", "--seed", "1", "-o", rays]);
    let count = read_rays(&rays).unwrap().len();
    for method in ["ordered", "srdh"] {
        let (rendered, given) = (f.path("rendered.srdh"), f.path("given.srdh"));
        ok(args![
            "bake",
            scene,
            "-o",
            rendered,
            "--method",
            method,
            "--train-res",
            "8"
        ]);
        let out = ok(args![
            "bake",
            scene,
            "-o",
            given,
            "--method",
            method,
            "--train-rays",
            rays
        ]);
        assert!(
            out.contains(&format!("training rays from {}: {count} rays, ", rays.display())),
            "{out}"
        );
        assert_eq!(tree_of(&given), tree_of(&rendered), "{method}");
        // The blobs differ only in what they record of the rays.
        let (given, rendered) = (provenance_of(&given), provenance_of(&rendered));
        assert!(
            given.contains(&format!("\ntraining: {count} rays given, "))
                && given.contains(" (in train.rays)\n"),
            "{given}"
        );
        assert!(
            rendered.contains(&format!(
                "\ntraining: {count} rays of the 8×8 pre-render (seed 1), "
            )),
            "{rendered}"
        );
    }
    let bench = |training: [&OsStr; 2], json: &Path| {
        let out = ok([
            OsStr::new("bench"),
            scene.as_os_str(),
            training[0],
            training[1],
            OsStr::new("--test-res"),
            OsStr::new("8"),
            OsStr::new("--passes"),
            OsStr::new("0"),
            OsStr::new("--json"),
            json.as_os_str(),
        ]);
        (out, read_json(json))
    };
    let (_, rendered) = bench(
        [OsStr::new("--train-res"), OsStr::new("8")],
        &f.path("rendered.json"),
    );
    let (out, given) = bench(
        [OsStr::new("--train-rays"), rays.as_os_str()],
        &f.path("given.json"),
    );
    assert!(
        out.contains(&format!("trained on {count} rays (from {})", rays.display())),
        "{out}"
    );
    assert!(out.contains("training rays given, all-hits"), "{out}");
    assert_eq!(given["train_rays"].as_u64(), Some(count as u64));
    let costs = |report: &serde_json::Value| -> Vec<(String, f64)> {
        report["methods"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| {
                (
                    m["name"].as_str().unwrap().to_owned(),
                    m["cost_per_ray"].as_f64().unwrap(),
                )
            })
            .collect()
    };
    assert_eq!(costs(&given), costs(&rendered));

    // Rays that miss the scene: a valid blob, and a warning on stderr.
    let far: Vec<srdh_core::Ray> = (0..20)
        .map(|i| srdh_core::Ray::new([1e5 + i as f32, 1e5, 1e5], [0.0, 1.0, 0.0], 0.0, 1.0))
        .collect();
    let far_rays = f.write("far.rays", encode_rays(&far).unwrap());
    let blob = f.path("far.srdh");
    let out = srdh(args!["bake", scene, "-o", blob, "--train-rays", far_rays]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stderr = text(&out.stderr);
    assert!(
        stderr.starts_with("srdh: warning: no ray of ") && stderr.contains("hits a triangle"),
        "{stderr}"
    );
    read_blob(&blob).unwrap();

    let x = f.path("x.srdh");
    fails(
        args!["bake", scene, "-o", x, "--method", "sah", "--train-rays", rays],
        &["--train-rays", "--method sah"],
    );
    fails(
        args!["bake", scene, "-o", x, "--train-rays", rays, "--train-res", "8"],
        &["--train-rays", "--train-res"],
    );
    fails(
        args!["bake", scene, "-o", x, "--train-rays", scene],
        &["scene.toml", "not a ray file"],
    );
    fails(
        args!["bench", scene, "--train-rays", f.path("missing.rays")],
        &["missing.rays"],
    );
    assert!(!x.exists());
}

/// Where the restructured tree costs its training rays more (this city, 8×8),
/// the default bake is byte for byte `--method ordered`'s, and says so;
/// `--fallback none` keeps the restructured tree.
#[test]
fn a_restructured_tree_that_does_not_pay_falls_back_to_the_ordered_sah_tree() {
    let f = Fixture::new();
    let bake = |out: &Path, extra: &[&str]| {
        let mut args: Vec<&OsStr> = ["bake", "--procedural", "city:3000:17", "--train-res", "8", "-o"]
            .iter()
            .map(OsStr::new)
            .collect();
        args.push(out.as_os_str());
        args.extend(extra.iter().map(OsStr::new));
        ok(args)
    };
    let (fallen_back, ordered, restructured) = (f.path("a.srdh"), f.path("b.srdh"), f.path("c.srdh"));
    let out = bake(&fallen_back, &["--method", "srdh"]);
    assert!(
        out.contains("box + triangle tests per training ray: ") && out.contains(" in the SRDH tree, "),
        "{out}"
    );
    assert!(out.contains("kept the SAH tree"), "{out}");
    bake(&ordered, &["--method", "ordered"]);
    let out = bake(&restructured, &["--method", "srdh", "--fallback", "none"]);
    assert!(!out.contains("in the SAH tree with chosen orders"), "{out}");
    assert_eq!(tree_of(&fallen_back), tree_of(&ordered));
    assert_ne!(tree_of(&restructured), tree_of(&ordered));
    // The record says which tree the stage kept, and why.
    let record = provenance_of(&fallen_back);
    assert!(
        record.contains("so the stage kept the SAH tree (as ordered bakes it)"),
        "{record}"
    );
}

#[test]
fn procedural_bakes_are_the_librarys_trees() {
    let f = Fixture::new();
    let blob = f.path("city.srdh");
    let out = ok(args![
        "bake",
        "--procedural",
        "city:20k:5",
        "-o",
        blob,
        "--method",
        "sah"
    ]);
    assert!(out.contains("\n  20000 triangles, "), "{out}");
    let scene = city(20_000, 5);
    let bvh = build_sah(&scene.triangles, &SahConfig::default()).unwrap();
    let library = f.write("library.srdh", encode_blob(bvh.view()).unwrap());
    assert_eq!(tree_of(&blob), tree_of(&library));

    // The same scene's rays, traced through an SRDH bake of it, give the
    // brute-force answers.
    let rays = f.path("city.rays");
    ok(args![
        "rays",
        "--procedural",
        "city:20k:5",
        "--res",
        "16",
        "-o",
        rays
    ]);
    let srdh = f.path("city-srdh.srdh");
    ok(args![
        "bake",
        "--procedural",
        "city:20k:5",
        "-o",
        srdh,
        "--train-res",
        "8"
    ]);
    let occ = f.path("city.occ");
    ok(args!["trace", srdh, rays, "-o", occ, "--passes", "1"]);
    let expected: Vec<u8> = read_rays(&rays)
        .unwrap()
        .iter()
        .map(|r| u8::from(occluded_brute_force(&scene.triangles, r)))
        .collect();
    assert!(!expected.is_empty());
    assert_eq!(std::fs::read(&occ).unwrap(), expected);
}

/// `--train-rays` with several files trains on their union: the same blob
/// as one file holding all their rays, in the order given.
#[test]
fn several_training_ray_files_bake_as_their_union() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let (a, b) = (f.path("a.rays"), f.path("b.rays"));
    ok(args!["rays", scene, "--res", "6", "--seed", "1", "-o", a]);
    ok(args!["rays", scene, "--res", "9", "--seed", "2", "-o", b]);
    let mut union = read_rays(&a).unwrap();
    union.extend(read_rays(&b).unwrap());
    let both = f.write("both.rays", encode_rays(&union).unwrap());
    for method in ["ordered", "srdh"] {
        let (from_two, from_one) = (f.path("two.srdh"), f.path("one.srdh"));
        let out = ok(args![
            "bake",
            scene,
            "-o",
            from_two,
            "--method",
            method,
            "--train-rays",
            a,
            b
        ]);
        assert!(
            out.contains(&format!(
                "training rays from {} and {}: {} rays, ",
                a.display(),
                b.display(),
                union.len()
            )),
            "{out}"
        );
        ok(args![
            "bake",
            scene,
            "-o",
            from_one,
            "--method",
            method,
            "--train-rays",
            both
        ]);
        assert_eq!(tree_of(&from_two), tree_of(&from_one), "{method}");
        assert!(
            provenance_of(&from_two).contains(" (in a.rays and b.rays)\n"),
            "{method}"
        );
    }
    // Each file is checked: a missing one is named.
    let missing = f.path("missing.rays");
    fails(
        args!["bake", scene, "-o", f.path("x.srdh"), "--train-rays", a, missing],
        &["missing.rays"],
    );
}

/// The default bake is auto: it prints each candidate's cost on the
/// validation rays and which it kept, its blob records the same and holds
/// the tree an explicit bake of the kept method makes, and `srdh info`
/// prints the record line by line.
#[test]
fn auto_is_the_default_and_its_choice_is_recorded() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let rays = f.path("eval.rays");
    ok(args!["rays", scene, "--res", "24", "-o", rays]);
    let blob = f.path("auto.srdh");
    let out = ok(args!["bake", scene, "-o", blob, "--train-res", "16"]);
    // `    8×8   64   15.35 …  srdh-lr  <- kept`: the training set and the
    // candidate kept.
    let kept = out
        .lines()
        .find(|l| l.ends_with("  <- kept"))
        .unwrap_or_else(|| panic!("{out}"));
    let words: Vec<&str> = kept.split_whitespace().collect();
    let (res, name) = (words[0], words[words.len() - 3]);
    let res = res
        .split_once('×')
        .map(|(n, _)| n)
        .unwrap_or_else(|| panic!("{kept}"));
    assert!(out.contains(&format!("auto chose {name}, ")), "{out}");
    assert!(out.contains("\n  why: ") && out.contains("the margin"), "{out}");
    let explicit: Vec<&str> = match name {
        "sah-left" => vec!["--method", "sah", "--sah-kernel", "left-first"],
        "sah-right" => vec!["--method", "sah", "--sah-kernel", "right-first"],
        "sah-ftb" => vec!["--method", "sah", "--sah-kernel", "front-to-back"],
        "sah-btf" => vec!["--method", "sah", "--sah-kernel", "back-to-front"],
        "ordered" => vec!["--method", "ordered", "--train-res", res],
        "srdh-lr" => vec!["--method", "srdh", "--kernels", "lr", "--train-res", res],
        "srdh-all" => vec!["--method", "srdh", "--train-res", res],
        other => panic!("auto kept {other}: {out}"),
    };
    let by_hand = f.path("explicit.srdh");
    ok(args!["bake", scene, "-o", by_hand]
        .iter()
        .copied()
        .chain(explicit.iter().map(OsStr::new)));
    assert_eq!(tree_of(&blob), tree_of(&by_hand), "{name}");
    let occ = f.path("auto.occ");
    ok(args!["trace", blob, rays, "-o", occ]);
    assert_eq!(std::fs::read(&occ).unwrap(), brute_force(&scene, &rays));
    // The record, and info printing each line with its key padded.
    let record = provenance_of(&blob);
    assert!(
        record.starts_with(&format!("method: {name}, chosen by auto; ")),
        "{record}"
    );
    for key in ["training", "validate", "costs", "reason", "preset"] {
        assert!(record.contains(&format!("\n{key}: ")), "{record}");
    }
    assert!(
        record.ends_with("\npreset: default, with --train-res\n"),
        "{record}"
    );
    let info = ok(args!["info", blob]);
    for line in record.lines() {
        let (key, value) = line.split_once(": ").unwrap();
        assert!(info.contains(&format!("\n{key:<8} {value}\n")), "{line}: {info}");
    }
}

/// Each preset bakes the brute-force answers; `paper` is the build
/// docs/results.md measures as the paper's, flag for flag.
#[test]
fn every_preset_bakes_and_paper_is_the_papers_build() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let rays = f.path("eval.rays");
    ok(args!["rays", scene, "--res", "16", "-o", rays]);
    let expected = brute_force(&scene, &rays);
    for preset in ["fast", "default", "paper", "thorough"] {
        let blob = f.path(&format!("{preset}.srdh"));
        ok(args!["bake", scene, "-o", blob, "--preset", preset]);
        let occ = f.path(&format!("{preset}.occ"));
        ok(args!["trace", blob, rays, "-o", occ]);
        assert_eq!(std::fs::read(&occ).unwrap(), expected, "{preset}");
        assert!(
            provenance_of(&blob).ends_with(&format!("\npreset: {preset}\n")),
            "{preset}"
        );
    }
    let by_flags = f.path("flags.srdh");
    ok(args![
        "bake",
        scene,
        "-o",
        by_flags,
        "--method",
        "srdh",
        "--hit-exponent",
        "1",
        "--two-level-estimate",
        "0",
        "--fallback",
        "none"
    ]);
    assert_eq!(tree_of(&f.path("paper.srdh")), tree_of(&by_flags));
}

/// `srdh bake --help` keeps the everyday choices; the research switches
/// are listed by `--help-experimental` (and by `srdh bench --help`), and
/// still work.
#[test]
fn the_research_switches_are_out_of_bake_help_and_still_work() {
    let help = ok(["bake", "--help"]);
    let experimental = ok(["bake", "--help-experimental"]);
    let bench = ok(["bench", "--help"]);
    for flag in [
        "--method",
        "--preset",
        "--kernels",
        "--train-res",
        "--train-rays",
        "--help-experimental",
    ] {
        assert!(help.contains(flag), "{flag}: {help}");
    }
    for flag in [
        "--cost-model",
        "--hit-exponent",
        "--two-level-estimate",
        "--two-level-tops",
        "--look-ahead",
        "--top-kernels",
        "--leaf-rule",
        "--kernel-axes",
        "--sah-weight",
        "--fallback",
        "--bins",
        "--max-leaf",
        "--wide-opening",
        "--wide-order",
    ] {
        assert!(!help.contains(flag), "{flag} in bake --help");
        assert!(experimental.contains(flag), "{flag}: {experimental}");
        if !flag.starts_with("--wide") {
            assert!(bench.contains(flag), "{flag} not in bench --help");
        }
    }
    assert!(
        experimental.contains("Experimental (research switches"),
        "{experimental}"
    );
    let f = Fixture::new();
    let blob = f.path("x.srdh");
    let out = ok(args![
        "bake",
        f.path("scene.toml"),
        "-o",
        blob,
        "--method",
        "srdh",
        "--hit-exponent",
        "1",
        "--look-ahead",
        "1",
        "--verbose"
    ]);
    assert!(
        out.contains("tree tops shaped") && out.contains("kept 1\n"),
        "{out}"
    );
    assert!(provenance_of(&blob).ends_with("\npreset: default, with --method --hit-exponent --look-ahead\n"));
}
