//! The research subcommands end to end: `srdh demo`, `render`, `bench`
//! and `stability` (training sets, `--moves`, `--predict`): their reports,
//! JSON and charts, the same on a second run.

use srdh_build::blob::read_blob;
use srdh_build::scene::Scene;
use std::path::Path;

#[macro_use]
mod support;
use support::{fails, ok, read_json, read_svg, scene_dir_name, Fixture, OBJ, TOML};

#[test]
fn demo_export_writes_a_scene_that_bakes() {
    let f = Fixture::new();
    let dir = f.path("exported/demo");
    let out = ok(args!["demo", "--export", dir]);
    assert!(out.starts_with("wrote "), "{out}");
    let scene = dir.join("scene.toml");
    assert_eq!(
        Scene::load(&scene).unwrap().triangles,
        srdh_eval::demo::demo_scene().triangles
    );
    let blob = f.path("demo.srdh");
    let out = ok(args!["bake", scene, "-o", blob, "--method", "sah"]);
    assert!(
        out.contains(&format!(
            "\n  {} triangles, ",
            srdh_eval::demo::demo_scene().triangles.len()
        )),
        "{out}"
    );
    read_blob(&blob).unwrap();
}

/// `srdh render`'s numbers are `srdh trace`'s on the rays `srdh rays`
/// makes: per blob, the exact box and triangle test totals (the heatmap's
/// pixels summed); the PNG holds every panel.
#[test]
fn render_draws_the_counts_that_trace_counts() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let (sah, srdh_blob) = (f.path("sah.srdh"), f.path("srdh.srdh"));
    ok(args!["bake", scene, "-o", sah, "--method", "sah"]);
    ok(args!["bake", scene, "-o", srdh_blob, "--train-res", "8"]);
    let rays = f.path("r.rays");
    ok(args!["rays", scene, "--res", "20", "--seed", "4", "-o", rays]);
    let png = f.path("out/cmp.png");
    std::fs::create_dir(f.path("out")).unwrap();
    let out = ok(args![
        "render", scene, sah, srdh_blob, "-o", png, "--res", "20", "--seed", "4"
    ]);
    for (label, blob) in [("sah", &sah), ("srdh", &srdh_blob)] {
        let json = ok(args!["trace", blob, rays, "--json", "--passes", "1"]);
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        let n = v["rays"].as_u64().unwrap();
        let nodes = (v["nodes_per_ray"].as_f64().unwrap() * n as f64).round() as u64;
        let tris = (v["tris_per_ray"].as_f64().unwrap() * n as f64).round() as u64;
        let line = out
            .lines()
            .find(|l| l.starts_with(&format!("{label} ")))
            .unwrap_or_else(|| panic!("no {label} line in {out}"));
        assert!(
            line.contains(&format!("({nodes} box + {tris} triangle tests over {n} rays)")),
            "{line} against trace: {json}"
        );
    }
    assert!(
        out.contains(", -") || out.contains(", +"),
        "no change against sah: {out}"
    );
    assert!(out.contains(&format!("wrote {} (", png.display())), "{out}");
    let bytes = std::fs::read(&png).unwrap();
    let reader = png::Decoder::new(bytes.as_slice()).read_info().unwrap();
    let (w, h) = (reader.info().width, reader.info().height);
    // Four panels of 260 pixels (20 scaled by 13) and their gaps.
    assert_eq!((w, h), (16 + 4 * (260 + 16), 34 + 44 + 260 + 74));

    // Labels name the panels; their count must match the blobs'.
    let labelled = f.path("labelled.png");
    ok(args![
        "render", scene, sah, srdh_blob, "-o", labelled, "--res", "8", "--label", "A", "--label", "B"
    ]);
    fails(
        args!["render", scene, sah, srdh_blob, "-o", labelled, "--label", "A"],
        &["1 --label for 2 blobs"],
    );
    // A blob of another scene is named, and nothing is written.
    let city = f.path("city.srdh");
    ok(args![
        "bake",
        "--procedural",
        "city:200",
        "-o",
        city,
        "--method",
        "sah"
    ]);
    let x = f.path("x.png");
    fails(
        args!["render", scene, sah, city, "-o", x, "--res", "8"],
        &["city.srdh", "another scene"],
    );
    fails(args!["render", scene, "-o", x], &["<BLOB>"]);
    fails(
        args!["render", scene, sah, "-o", x, "--res", "5000"],
        &["--res", "5000"],
    );
    assert!(!x.exists());
}

/// `srdh demo` fits one screen, marks the default bake, says where its
/// picture went and what to run next.
#[test]
fn demo_explains_itself_on_one_screen() {
    let f = Fixture::new();
    let dir = f.path("pictures");
    std::fs::create_dir(&dir).unwrap();
    let out = ok(args!["demo", "--test-res", "32", "--passes", "1", "--out", dir]);
    assert!(out.lines().count() <= 24, "{} lines:\n{out}", out.lines().count());
    let picture = dir.join("srdh-demo.png");
    assert!(out.contains(&format!("wrote {}: ", picture.display())), "{out}");
    let bytes = std::fs::read(&picture).unwrap();
    assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"));
    // The table: the lines after its header, up to the blank line.
    let rows: Vec<&str> = out
        .lines()
        .skip_while(|l| !l.trim_start().starts_with("method "))
        .skip(1)
        .take_while(|l| !l.is_empty())
        .collect();
    assert_eq!(rows.len(), 3, "{out}");
    for (row, method) in rows.iter().zip(["sah", "ordered", "srdh"]) {
        assert!(row.starts_with(&format!("  {method} ")), "{out}");
    }
    assert!(rows[2].contains("<- ") && !rows[0].contains("<- "), "{out}");
    assert!(out.contains("tests per ray: box + triangle tests"), "{out}");
    let next = out
        .split_once("\nnext:\n")
        .map(|(_, n)| n)
        .unwrap_or_else(|| panic!("{out}"));
    for command in ["srdh bake ", "srdh bench ", "srdh demo --full"] {
        assert!(next.contains(command), "{out}");
    }
}

#[test]
fn bench_writes_its_json_report_and_chart() {
    let f = Fixture::new();
    let (json, chart) = (f.path("report.json"), f.path("report.svg"));
    let scene = f.path("scene.toml");
    let out = ok(args![
        "bench",
        scene,
        "--train-res",
        "4",
        "--test-res",
        "8",
        "--passes",
        "1",
        "--stage-rounds",
        "3",
        "--json",
        json,
        "--chart",
        chart
    ]);
    assert!(out.contains("srdh-all"), "{out}");
    assert!(
        out.contains("over 3 rounds, median (range): SRDH(all) stage"),
        "{out}"
    );
    let report = read_json(&json);
    assert_eq!(report["methods"].as_array().unwrap().len(), 11);
    assert_eq!(report["stage_ratios"]["rounds"], 3);
    for build in ["srdh_lr", "srdh_all", "srdh_perfect"] {
        assert!(report["sah_tree_kept"][build].is_boolean(), "{build}");
    }
    let svg = read_svg(&chart);
    for method in ["sah-left", "ordered", "srdh-all", "ordered-perfect", "oracle-sah"] {
        assert!(svg.contains(method), "the chart does not name {method}");
    }
    // Only a bench that shaped with both kernel sets says which it kept.
    assert!(
        report["shapings_kept"].is_null() && !out.contains("shaped with"),
        "{out}"
    );
    let out = ok(args![
        "bench",
        scene,
        "--train-res",
        "4",
        "--test-res",
        "8",
        "--passes",
        "0",
        "--stage-rounds",
        "1",
        "--top-kernels",
        "both",
        "--json",
        json
    ]);
    let report = read_json(&json);
    for build in ["srdh_all", "srdh_perfect"] {
        let kept = &report["shapings_kept"][build];
        assert!(kept == "all" || kept == "lr", "{build}: {kept}");
        assert!(
            out.contains(&format!("{} {}", build.replace('_', "-"), kept.as_str().unwrap())),
            "{out}"
        );
    }
}

#[test]
fn stability_reports_each_training_set_as_bench_does_and_their_summary() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let (json, chart) = (f.path("stability.json"), f.path("stability.svg"));
    let out = ok(args![
        "stability",
        scene,
        "--train-res",
        "4,6",
        "--test-res",
        "8",
        "--json",
        json,
        "--chart",
        chart
    ]);
    let svg = read_svg(&chart);
    for method in ["ordered", "srdh-lr", "srdh-all"] {
        assert!(svg.contains(method), "the chart does not name {method}");
    }
    for needle in ["4×4", "6×6", "training rays", "srdh-all", "spread (points)"] {
        assert!(out.contains(needle), "no {needle:?} in {out}");
    }
    let report = read_json(&json);
    let sets = report["training_sets"].as_array().unwrap();
    assert_eq!(sets.len(), 2);
    let names: Vec<&str> = report["methods"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["ordered", "srdh-lr", "srdh-all"]);
    // The 6×6 column is what `srdh bench --train-res 6` reports.
    let bench_json = f.path("bench.json");
    ok(args![
        "bench",
        scene,
        "--train-res",
        "6",
        "--test-res",
        "8",
        "--passes",
        "0",
        "--no-perfect",
        "--json",
        bench_json
    ]);
    let bench = read_json(&bench_json);
    assert_eq!(sets[1]["train_rays"], bench["train_rays"]);
    for m in report["methods"].as_array().unwrap() {
        let from_bench = bench["methods"]
            .as_array()
            .unwrap()
            .iter()
            .find(|b| b["name"] == m["name"])
            .unwrap();
        assert_eq!(m["cost_per_ray"][1], from_bench["cost_per_ray"], "{}", m["name"]);
    }
}

/// `srdh stability --moves`: every case with every method's ratio in the
/// JSON the issue names, the same on a second run (exact counts), and a
/// chart with its 1.0 and 1.02 lines.
#[test]
fn stability_moves_reports_every_case_and_repeats() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let run = |json: &Path, chart: &Path| {
        ok(args![
            "stability",
            scene,
            "--moves",
            "--test-res",
            "16",
            "--json",
            json,
            "--chart",
            chart
        ])
    };
    let (json, chart) = (f.path("moves.json"), f.path("moves.svg"));
    let out = run(&json, &chart);
    for needle in [
        "unchanged",
        "turn 90°",
        "light 2 moved 20%",
        "light 1 removed",
        "light added",
        "train 4×4",
        "worst case",
        "16×16 pre-render and 32×32 choosing render",
        "multi trained on: original, turn 45°",
    ] {
        assert!(out.contains(needle), "no {needle:?} in {out}");
    }
    let report = read_json(&json);
    assert_eq!(report["scene"], scene_dir_name(&scene).as_str());
    let cases = report["cases"].as_array().unwrap();
    // unchanged, 3 walks, 3 turns, raised, 2 lights × 2 moves, removed, added, 3 training sets.
    assert_eq!(cases.len(), 1 + 3 + 3 + 1 + 4 + 1 + 1 + 3);
    for c in cases {
        assert!(c["case"].is_string() && c["test_rays"].is_u64());
        let best = c["best_fixed"]["cost_per_ray"].as_f64().unwrap();
        assert!(c["best_fixed"]["name"].as_str().unwrap().starts_with("sah-"));
        let methods = c["methods"].as_array().unwrap();
        let names: Vec<&str> = methods.iter().map(|m| m["name"].as_str().unwrap()).collect();
        assert_eq!(
            names,
            ["sah-best", "ordered", "srdh", "refit", "select", "multi", "auto"]
        );
        for m in methods {
            let (cost, ratio) = (m["cost_per_ray"].as_f64().unwrap(), m["ratio"].as_f64().unwrap());
            if best > 0.0 {
                assert!((ratio - cost / best).abs() < 1e-12, "{c}");
            }
        }
    }
    let (json2, chart2) = (f.path("moves2.json"), f.path("moves2.svg"));
    run(&json2, &chart2);
    assert_eq!(read_json(&json2), report, "a second run differs");
    let svg = read_svg(&chart);
    for needle in ["1.00", "1.02", "select", "refit", "multi", "auto", "turn 90°"] {
        assert!(svg.contains(needle), "the chart has no {needle:?}");
    }
    // multi's training views are named, none of them a case.
    let views: Vec<&str> = report["multi_views"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(views[0], "original");
    assert!(views.len() > 2, "{views:?}");
    for c in cases {
        let case = c["case"].as_str().unwrap();
        assert!(!views[1..].contains(&case), "multi trains on the case {case}");
    }
    // --moves sets its own training sets.
    fails(
        args!["stability", scene, "--moves", "--train-res", "4"],
        &["--train-res"],
    );
}

/// `srdh stability --predict` over two scenes: per scene, method, training
/// size and setup, the tests per training ray against those per test ray,
/// fitted per scene and over both; the same on a second run (exact counts);
/// a chart with its diagonal and both scenes.
#[test]
fn stability_predict_fits_every_scene_and_repeats() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    std::fs::create_dir(f.path("other")).unwrap();
    // The same mesh seen from the other side.
    let other = f.write(
        "other/scene.toml",
        TOML.replace("eye = [3, 4, 5]", "eye = [-3, 3, -4]"),
    );
    std::fs::write(f.path("other/mesh.obj"), OBJ).unwrap();
    let run = |json: &Path, chart: &Path| {
        ok(args![
            "stability",
            scene,
            other,
            "--predict",
            "--train-res",
            "2,4",
            "--test-res",
            "12",
            "--json",
            json,
            "--chart",
            chart
        ])
    };
    let (json, chart) = (f.path("predict.json"), f.path("predict.svg"));
    let out = run(&json, &chart);
    let name = scene_dir_name(&scene);
    for needle in [
        name.as_str(),
        "other",
        "all scenes",
        "R²",
        "srdh",
        "multi",
        "sah-best",
    ] {
        assert!(out.contains(needle), "no {needle:?} in {out}");
    }
    let report = read_json(&json);
    let scenes = report["scenes"].as_array().unwrap();
    let names: Vec<&str> = scenes.iter().map(|s| s["scene"].as_str().unwrap()).collect();
    assert_eq!(names, [name.as_str(), "other"]);
    let mut total = 0;
    for s in scenes {
        let points = s["points"].as_array().unwrap();
        total += points.len();
        assert!(!points.is_empty());
        for p in points {
            let method = p["method"].as_str().unwrap();
            assert!(["sah-best", "ordered", "srdh", "multi"].contains(&method), "{p}");
            assert!([2, 4].contains(&p["train_res"].as_u64().unwrap()), "{p}");
            assert!(p["train_rays"].as_u64().unwrap() > 0 && p["test_rays"].as_u64().unwrap() > 0);
            assert!(p["setup"].is_string());
            assert!(p["predicted"].as_f64().unwrap() >= 1.0 && p["measured"].as_f64().unwrap() >= 1.0);
        }
        assert_eq!(s["fit"]["points"].as_u64().unwrap() as usize, points.len());
        let methods: Vec<&str> = s["methods"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m["name"].as_str().unwrap())
            .collect();
        assert_eq!(methods, ["sah-best", "ordered", "srdh", "multi"]);
    }
    assert_eq!(report["fit"]["points"].as_u64().unwrap() as usize, total);
    let worst = report["fit"]["worst"]["ratio"].as_f64().unwrap();
    assert!(worst >= report["fit"]["median_ratio"].as_f64().unwrap());
    let (json2, chart2) = (f.path("predict2.json"), f.path("predict2.svg"));
    run(&json2, &chart2);
    assert_eq!(read_json(&json2), report, "a second run differs");
    let svg = read_svg(&chart);
    for needle in ["measured = predicted", "srdh: R²", name.as_str(), "other"] {
        assert!(svg.contains(needle), "the chart has no {needle:?}");
    }
    // More scenes are for --predict, which is neither --moves nor a ray file's test.
    fails(args!["stability", scene, other], &["--predict"]);
    fails(args!["stability", scene, "--predict", "--moves"], &["--moves"]);
}
