//! `srdh compare`: without the `embree` feature it says how to get it;
//! with it, Embree's answers agree with the blobs'.

#[macro_use]
mod support;
use support::fails;
#[cfg(feature = "embree")]
use support::{brute_force, ok, read_json, Fixture};

/// Without the `embree` feature, `compare` parses and says how to get a
/// build that has it, before looking at any file.
#[cfg(not(feature = "embree"))]
#[test]
fn compare_without_embree_says_how_to_get_it() {
    fails(
        args!["compare", "a.srdh", "b.srdh", "a.rays", "--passes", "2"],
        &[
            "has no Embree",
            "apt-get install libembree-dev",
            "--features embree",
        ],
    );
    // Still a usage error to give too few files.
    fails(args!["compare", "a.rays"], &["(usage: "]);
}

/// With the `embree` feature: `compare` times Embree and two blobs of one
/// scene, agrees with them beyond the t = tmin class, and refuses blobs of
/// other triangles.
#[cfg(feature = "embree")]
#[test]
fn compare_times_embree_beside_the_blobs_and_agrees_with_them() {
    let f = Fixture::new();
    let (sah, rays) = f.blob_and_rays();
    let scene = f.path("scene.toml");
    let srdh_blob = f.path("b.srdh");
    ok(args!["bake", scene, "-o", srdh_blob, "--train-res", "8"]);
    let json = f.path("compare.json");
    let out = ok(args![
        "compare", sah, srdh_blob, rays, "--passes", "2", "--json", json
    ]);
    assert!(out.contains("cpu ") && out.contains("Embree 3."), "{out}");
    let v = read_json(&json);
    let expected = brute_force(&scene, &rays);
    assert_eq!(v["rays"].as_u64(), Some(expected.len() as u64));
    assert_eq!(v["triangles"].as_u64(), Some(15));
    assert_eq!(v["passes"].as_u64(), Some(2));
    assert!(!v["cpu"].as_str().unwrap().is_empty());
    let tracers = v["tracers"].as_array().unwrap();
    let names: Vec<&str> = tracers.iter().map(|t| t["name"].as_str().unwrap()).collect();
    assert!(names[0].starts_with("Embree 3."), "{names:?}");
    assert_eq!(names[1..], ["a.srdh", "b.srdh"]);
    let occluded = expected.iter().filter(|&&b| b == 1).count() as u64;
    for t in &tracers[1..] {
        assert_eq!(t["occluded"].as_u64(), Some(occluded), "{t}");
        assert_eq!(t["mismatches_other"].as_u64(), Some(0), "{t}");
        let tmin = t["mismatches_tmin"].as_u64().unwrap();
        assert_eq!(tracers[0]["occluded"].as_u64(), Some(occluded - tmin), "{t}");
    }
    for t in tracers {
        for key in ["best_mrays_per_s", "median_mrays_per_s", "median_vs_embree"] {
            let x = t[key].as_f64().unwrap_or(-1.0);
            assert!(x.is_finite() && x > 0.0, "{key} = {}", t[key]);
        }
        assert!(
            t["best_mrays_per_s"].as_f64() >= t["median_mrays_per_s"].as_f64(),
            "{t}"
        );
    }
    assert_eq!(tracers[0]["median_vs_embree"].as_f64(), Some(1.0));

    // A blob of another scene is refused.
    let city = f.path("city.srdh");
    ok(args![
        "bake",
        "--procedural",
        "city:200",
        "--method",
        "sah",
        "-o",
        city
    ]);
    fails(
        args!["compare", sah, city, rays],
        &["city.srdh", "triangles", "one scene"],
    );
}
