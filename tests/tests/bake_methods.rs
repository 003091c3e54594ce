//! The three-stage bake: deterministic for every method, and the benchmark's
//! JSON report keeps its schema.

use srdh_build::bake::{bake, BakeConfig, Method};
use srdh_build::blob::encode_blob;
use srdh_build::srdh::KernelSet;
use srdh_eval::bench::{run_bench, BenchConfig};
use srdh_eval::demo::demo_scene;

#[test]
fn every_method_bakes_byte_identical_blobs_on_any_thread_count() {
    let scene = demo_scene();
    let one_thread = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    for method in Method::ALL {
        for kernels in [KernelSet::Lr, KernelSet::All] {
            let config = BakeConfig {
                method,
                ..BakeConfig::default().with_kernels(kernels)
            };
            let first = encode_blob(bake(&scene, &config).unwrap().view()).unwrap();
            let again = encode_blob(bake(&scene, &config).unwrap().view()).unwrap();
            let serial = one_thread.install(|| encode_blob(bake(&scene, &config).unwrap().view()).unwrap());
            assert!(first[..] == again[..], "{method:?} {kernels:?}: two bakes differ");
            assert!(
                first[..] == serial[..],
                "{method:?} {kernels:?}: thread count changes the blob"
            );
        }
    }
}

#[test]
fn bench_report_has_the_documented_schema() {
    let scene = demo_scene();
    let config = BenchConfig {
        train_res: 8,
        test_res: 24,
        timed_passes: 1,
        stage_rounds: 3,
        ..BenchConfig::default()
    };
    let report = run_bench(&scene, "demo", &config, &mut ()).unwrap();
    let json = serde_json::to_value(&report).unwrap();
    for key in ["scene", "triangles", "test_rays", "occluded_fraction", "methods"] {
        assert!(json.get(key).is_some(), "missing {key}");
    }
    // Three rounds of stage timings, each ratio within its round; the first
    // round's is the one `stages` reports, so it lies in the range.
    let ratios = &json["stage_ratios"];
    assert_eq!(ratios["rounds"], 3);
    let stages = &report.stages;
    let first = [
        ("srdh_stage", stages.srdh_all_s / stages.sah_s),
        (
            "all_preprocessing",
            (stages.sah_s + stages.train_rays_s + stages.all_hits_s + stages.srdh_all_s) / stages.sah_s,
        ),
    ];
    for (key, first) in first {
        let [median, min, max] = ["median", "min", "max"].map(|k| ratios[key][k].as_f64().unwrap());
        assert!(
            0.0 < min && min <= median && median <= max,
            "stage_ratios.{key}: {}",
            ratios[key]
        );
        assert!(
            min <= first && first <= max,
            "stage_ratios.{key} misses the first round's {first}"
        );
    }
    assert_eq!(json["scene"], "demo");
    assert_eq!(json["triangles"], scene.triangles.len());
    let names: Vec<&str> = json["methods"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "sah-left",
            "sah-right",
            "sah-ftb",
            "sah-btf",
            "sah-random",
            "ordered",
            "srdh-lr",
            "srdh-all",
            "srdh-perfect",
            "ordered-perfect",
            "oracle-sah"
        ]
    );
    for m in json["methods"].as_array().unwrap() {
        let name = m["name"].as_str().unwrap();
        for key in ["nodes_per_ray", "tris_per_ray", "build_s"] {
            assert!(m[key].as_f64().is_some_and(|v| v >= 0.0), "{name}.{key}");
        }
        // The bounds are not blobs: no size and no throughput of their own.
        let is_bound = matches!(name, "sah-random" | "oracle-sah");
        assert_eq!(m["bytes"].is_null(), is_bound, "{name}.bytes");
        assert_eq!(m["mrays_per_s"].is_null(), is_bound, "{name}.mrays_per_s");
        if !is_bound {
            assert!(m["bytes"].as_u64().unwrap() > 0);
            assert!(m["mrays_per_s"].as_f64().unwrap() > 0.0);
        }
    }
    // Which hit price each SRDH build kept: one of those it was given.
    let offered = config.srdh.hit_exponents;
    for key in ["srdh_lr", "srdh_all", "srdh_perfect"] {
        let kept = json["hit_exponents_kept"][key].as_f64();
        assert!(
            kept.is_some_and(|e| offered.as_slice().contains(&e)),
            "hit_exponents_kept.{key} is {kept:?}"
        );
    }
    // With the default kernel axes every build keeps a split-axis top.
    for key in ["srdh_all", "srdh_perfect"] {
        assert_eq!(json["kernel_axes_kept"][key], "split", "kernel_axes_kept.{key}");
    }
    // By default two-level tops are shaped too: each build says which it kept.
    for key in ["srdh_lr", "srdh_all", "srdh_perfect"] {
        let kept = &json["estimates_kept"][key];
        assert!(
            kept == "one-level" || kept == "two-level",
            "estimates_kept.{key} is {kept}"
        );
    }
    // Every method answered every test ray alike (run_bench checks), and the
    // oracle bounds every kernel assignment of the SAH tree from below.
    let nodes = |name: &str| report.method(name).unwrap().nodes_per_ray;
    for fixed in [
        "sah-left",
        "sah-right",
        "sah-ftb",
        "sah-btf",
        "ordered",
        "ordered-perfect",
    ] {
        assert!(nodes("oracle-sah") <= nodes(fixed), "oracle above {fixed}");
    }
}
