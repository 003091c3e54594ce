//! Accuracy on real scenes against two tracers nobody here wrote: for every
//! scene in `../shared/rays`, the blob of every bake method, traced on
//! `eval256.rays`, must reproduce the f64 brute force (`eval256.brute.occ`,
//! exactly our semantics) and Embree 3 (`eval256.embree.occ`), but for rays
//! whose answer hinges on rounding: a hit grazing a triangle edge, or at
//! `t = tmin` / `t = tmax` (Embree excludes `tmin`). Each mismatch is
//! classified from f64 margins, and at most 1 in 10,000 rays may differ.

use srdh_build::bake::{bake_timed, BakeConfig, Method};
use srdh_build::blob::encode_blob;
use srdh_build::rayfile::{read_occ, read_rays};
use srdh_build::scene::Scene;
use srdh_build::srdh::KernelSet;
use srdh_core::{occluded_batch, BvhView, Ray, Triangle};
use srdh_tests::f64v::{cross, dot, sub};
use std::path::Path;

/// How far inside (+) or outside (−) triangle `tri` the ray's line passes,
/// as the smallest barycentric coordinate, and the hit parameter; f64.
fn margins(tri: &Triangle, ray: &Ray) -> Option<(f64, f64)> {
    let v = |p: [f32; 3]| p.map(f64::from);
    let [a, b, c] = tri.v.map(v);
    let (o, d) = (v(ray.origin), v(ray.dir));
    let (e1, e2) = (sub(b, a), sub(c, a));
    let p = cross(d, e2);
    let det = dot(e1, p);
    if det == 0.0 {
        return None;
    }
    let s = sub(o, a);
    let u = dot(s, p) / det;
    let q = cross(s, e1);
    let w = dot(d, q) / det;
    let t = dot(e2, q) / det;
    Some((u.min(w).min(1.0 - u - w), t))
}

#[derive(Debug, PartialEq, Eq)]
enum Reason {
    EdgeGraze,
    AtTmin,
    AtTmax,
    Unexplained,
}

/// Why `ray`'s answer can flip with rounding: some triangle it (nearly) hits
/// within the range has a barycentric margin or a `t` margin within `EPS`.
fn explain(triangles: &[Triangle], ray: &Ray) -> Reason {
    const EPS: f64 = 1e-5;
    let (tmin, tmax) = (f64::from(ray.tmin), f64::from(ray.tmax));
    let mut reason = Reason::Unexplained;
    for tri in triangles {
        let Some((bary, t)) = margins(tri, ray) else {
            continue;
        };
        let inside = bary >= -EPS;
        let in_range = t >= tmin - EPS * tmax.abs().max(1.0) && t <= tmax + EPS * tmax.abs().max(1.0);
        if !(inside && in_range) {
            continue;
        }
        if (t - tmax).abs() <= EPS * tmax.abs().max(1.0) {
            return Reason::AtTmax;
        }
        if (t - tmin).abs() <= EPS * tmax.abs().max(1.0) {
            return Reason::AtTmin;
        }
        if bary.abs() <= EPS {
            reason = Reason::EdgeGraze;
        }
    }
    reason
}

struct Tally {
    mismatches: usize,
    unexplained: Vec<usize>,
    reasons: [usize; 3],
}

fn compare(triangles: &[Triangle], rays: &[Ray], ours: &[bool], reference: &[bool]) -> Tally {
    let mut tally = Tally {
        mismatches: 0,
        unexplained: Vec::new(),
        reasons: [0; 3],
    };
    for (i, (a, b)) in ours.iter().zip(reference).enumerate() {
        if a == b {
            continue;
        }
        tally.mismatches += 1;
        match explain(triangles, &rays[i]) {
            Reason::EdgeGraze => tally.reasons[0] += 1,
            Reason::AtTmin => tally.reasons[1] += 1,
            Reason::AtTmax => tally.reasons[2] += 1,
            Reason::Unexplained => tally.unexplained.push(i),
        }
    }
    tally
}

fn check_scene(shared: &Path, name: &str) -> Vec<String> {
    let scene = Scene::load(shared.join("scenes").join(name).join("scene.toml")).unwrap();
    let dir = shared.join("rays").join(name);
    let rays = read_rays(dir.join("eval256.rays")).unwrap();
    let brute = read_occ(dir.join("eval256.brute.occ")).unwrap();
    let embree = read_occ(dir.join("eval256.embree.occ")).unwrap();
    assert_eq!(brute.len(), rays.len(), "{name}: brute answers");
    assert_eq!(embree.len(), rays.len(), "{name}: Embree answers");
    let mut lines = Vec::new();
    let mut answers_by_method = Vec::new();
    for (method, kernels) in [
        (Method::Sah, KernelSet::All),
        (Method::Ordered, KernelSet::All),
        (Method::Srdh, KernelSet::Lr),
        (Method::Srdh, KernelSet::All),
    ] {
        let config = BakeConfig {
            method,
            ..BakeConfig::default().with_kernels(kernels)
        };
        let (bvh, times) = bake_timed(&scene, &config).unwrap();
        // The SRDH bakes must test restructured trees, not the SAH tree the
        // stage may fall back to (it never does on these scenes).
        assert!(
            !times.top_kept.is_some_and(|choice| choice.kept_sah_tree),
            "{name} {method:?} {kernels:?}: the stage kept the SAH tree"
        );
        let method = match method {
            Method::Srdh => format!("srdh-{kernels:?}").to_lowercase(),
            other => format!("{other:?}").to_lowercase(),
        };
        // Through the blob, exactly as a user loads it.
        let blob = encode_blob(bvh.view()).unwrap();
        let view = BvhView::from_bytes(&blob).unwrap();
        let mut ours = vec![false; rays.len()];
        occluded_batch(&view, &rays, &mut ours).unwrap();
        for (reference, answers) in [("brute", &brute), ("embree", &embree)] {
            let tally = compare(&scene.triangles, &rays, &ours, answers);
            assert!(
                tally.unexplained.is_empty(),
                "{name} {method} vs {reference}: unexplained mismatches at rays {:?}",
                &tally.unexplained[..tally.unexplained.len().min(10)]
            );
            // Embree accepts `tmin < t`, we (and the brute force) `tmin <= t`:
            // FORMATS.md documents those rays; only the rest count.
            let exempt = if reference == "embree" {
                tally.reasons[1]
            } else {
                0
            };
            assert!(
                (tally.mismatches - exempt) * 10_000 <= rays.len(),
                "{name} {method} vs {reference}: {} mismatches in {} rays",
                tally.mismatches,
                rays.len()
            );
            lines.push(format!(
                "{name:<14} {method:<12} vs {reference:<6}: {:>3} of {:>6} rays differ (edge graze {}, t = tmin {}, t = tmax {})",
                tally.mismatches,
                rays.len(),
                tally.reasons[0],
                tally.reasons[1],
                tally.reasons[2]
            ));
        }
        answers_by_method.push(ours);
    }
    // The methods differ in cost, never in answers.
    assert!(
        answers_by_method.windows(2).all(|w| w[0] == w[1]),
        "{name}: methods disagree"
    );
    lines
}

#[test]
fn every_method_reproduces_brute_force_and_embree_on_real_scenes() {
    let Some(shared) =
        srdh_tests::shared_dir("every_method_reproduces_brute_force_and_embree_on_real_scenes")
    else {
        return;
    };
    let scenes = srdh_tests::reference_scenes(&shared);
    assert!(
        !scenes.is_empty(),
        "no reference ray sets in {}",
        shared.display()
    );
    for name in scenes {
        for line in check_scene(&shared, &name) {
            println!("{line}");
        }
    }
}
