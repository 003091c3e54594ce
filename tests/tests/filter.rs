//! Occlusion filters, differentially: a filter that rejects every hit
//! answers as a miss, one that accepts a hashed half of the primitive ids
//! answers as brute force over that half of the input triangles (and as a
//! tree built over that half alone), the ids a filter receives name the
//! input triangles, and the `t`, `u`, `v` it receives agree with an
//! independent computation. On procedural scenes, and on every shared
//! scene's `eval256.rays` when `../shared` is present.

use rayon::prelude::*;
use srdh_build::allhits::AllHits;
use srdh_build::bake::{bake_timed, bake_with_rays, bake_with_rays_filtered, BakeConfig, Method};
use srdh_build::blob::encode_blob;
use srdh_build::rayfile::read_rays;
use srdh_build::raygen::{shadow_rays, splitmix64};
use srdh_build::sah::SahConfig;
use srdh_build::scene::Scene;
use srdh_core::{
    occluded, occluded_brute_force, occluded_brute_force_filtered, occluded_counted,
    occluded_counted_filtered, occluded_counted_wide, occluded_counted_wide_filtered, occluded_filtered,
    occluded_filtered_batch, BvhView, Hit, PreparedRay, Ray, Triangle,
};
use srdh_eval::procedural::city;
use srdh_tests::f64v::{cross, dot, sub};
use srdh_tests::{build, random_ray, random_soup, Rng};

/// The synthetic alpha mask of these tests: a hashed half of the ids.
fn kept(primitive: u32) -> bool {
    splitmix64(u64::from(primitive) ^ 0x5eed) & 1 == 0
}

/// The input triangles whose ids [`kept`] accepts.
fn kept_half(triangles: &[Triangle]) -> Vec<Triangle> {
    (0u32..)
        .zip(triangles)
        .filter(|(id, _)| kept(*id))
        .map(|(_, t)| *t)
        .collect()
}

/// The view's binary tree alone, with its ids: the traversal a view
/// without a wide tree takes.
fn binary_only<'a>(view: &BvhView<'a>) -> BvhView<'a> {
    BvhView::new(view.nodes(), view.triangles())
        .and_then(|binary| binary.with_ids(view.ids()))
        .unwrap()
}

/// `(t, u, v)` of `ray` on `tri` by Möller–Trumbore in f64, with no
/// range test: the independent computation hits are checked against.
/// `None` where the coordinates are ill-conditioned, so that the f32 test's
/// may rightly differ by much: a sliver (area below 1% of its longest
/// edge's square) or a grazing ray (within about 0.6° of the plane).
fn moller_trumbore(tri: &Triangle, ray: &Ray) -> Option<(f64, f64, f64)> {
    let v = |p: [f32; 3]| p.map(f64::from);
    let [a, b, c] = tri.v.map(v);
    let (o, d) = (v(ray.origin), v(ray.dir));
    let (e1, e2) = (sub(b, a), sub(c, a));
    let normal = cross(e1, e2);
    let norm = |x: [f64; 3]| dot(x, x).sqrt();
    let longest = norm(e1).max(norm(e2)).max(norm(sub(c, b)));
    let sliver = norm(normal) < 0.01 * longest * longest;
    let grazing = dot(normal, d).abs() < 0.01 * norm(normal) * norm(d);
    if sliver || grazing {
        return None;
    }
    let p = cross(d, e2);
    let det = dot(e1, p);
    let s = sub(o, a);
    let u = dot(s, p) / det;
    let q = cross(s, e1);
    let w = dot(d, q) / det;
    let t = dot(e2, q) / det;
    Some((t, u, w))
}

/// What the checks of one view over one ray set found.
#[derive(Debug, Default)]
struct Tally {
    rays: usize,
    /// Rays the half-mask filter found occluded.
    kept_occluded: usize,
    /// Rays occluded without a filter.
    occluded: usize,
    /// Hits offered to filters.
    hits: usize,
    /// Of those, the hits whose `t`, `u`, `v` were checked against
    /// Möller–Trumbore (the well-conditioned ones).
    hits_checked: usize,
    /// The largest barycentric difference seen, relative to nothing (both
    /// are in `[0, 1]`), and the largest relative `t` difference.
    worst_uv: f64,
    worst_t: f64,
}

/// Check `view` (baked from `input`) on `rays` against `reference`, the
/// answers of the kept half of `input` traced by other means; `brute`
/// rays also against brute force over `input` with the same filter.
fn check_view(
    view: &BvhView<'_>,
    input: &[Triangle],
    rays: &[Ray],
    reference: &[bool],
    brute: usize,
) -> Tally {
    let binary = binary_only(view);
    assert!(!view.wide_nodes().is_empty(), "the bake made no wide tree");
    assert_eq!(view.ids().len(), input.len());
    // Each stored triangle is its id's input triangle, vertex for vertex.
    for (i, (tri, &id)) in view.triangles().iter().zip(view.ids()).enumerate() {
        assert_eq!(*tri, input[id as usize], "triangle {i} (id {id})");
    }
    let per_ray: Vec<Tally> = rays
        .par_iter()
        .enumerate()
        .map(|(r, ray)| {
            let mut tally = Tally {
                rays: 1,
                ..Tally::default()
            };
            let reject = |_: Hit| false;
            assert!(
                !occluded_filtered(view, ray, reject),
                "ray {r}: a rejected hit occluded"
            );
            assert!(!occluded_filtered(&binary, ray, reject), "ray {r}: binary tree");
            let mask = |hit: Hit| kept(hit.primitive);
            let answer = occluded_filtered(view, ray, mask);
            assert_eq!(
                answer, reference[r],
                "ray {r}: the half-mask filter vs the half alone"
            );
            assert_eq!(
                occluded_filtered(&binary, ray, mask),
                answer,
                "ray {r}: binary tree"
            );
            assert_eq!(occluded_counted_filtered(view, ray, mask).0, answer, "ray {r}");
            assert_eq!(
                occluded_counted_wide_filtered(view, ray, mask).0,
                answer,
                "ray {r}"
            );
            if r < brute {
                let brute_answer = occluded_brute_force_filtered(input, ray, mask);
                assert_eq!(answer, brute_answer, "ray {r}: vs brute force");
            }
            // Accepting everything is the unfiltered traversal, counts and all.
            let plain = occluded(view, ray);
            assert_eq!(occluded_filtered(view, ray, |_| true), plain, "ray {r}");
            assert_eq!(
                occluded_counted_filtered(view, ray, |_| true),
                occluded_counted(view, ray),
                "ray {r}"
            );
            assert_eq!(
                occluded_counted_wide_filtered(view, ray, |_| true),
                occluded_counted_wide(view, ray),
                "ray {r}"
            );
            // Every hit the traversal offers, recorded by a filter that
            // rejects them all: each names an input triangle the ray hits
            // there, with those coordinates, in range.
            let prepared = PreparedRay::new(ray);
            let mut offered = Vec::new();
            let _ = occluded_filtered(view, ray, |hit| {
                offered.push(hit);
                false
            });
            assert_eq!(plain, !offered.is_empty(), "ray {r}: hits offered");
            let mut primitives: Vec<u32> = offered.iter().map(|h| h.primitive).collect();
            primitives.sort_unstable();
            let mut brute_hits: Vec<u32> = if r < brute {
                (0u32..)
                    .zip(input)
                    .filter(|(_, t)| t.intersect(&prepared).is_some())
                    .map(|(id, _)| id)
                    .collect()
            } else {
                primitives.clone()
            };
            brute_hits.sort_unstable();
            assert_eq!(primitives, brute_hits, "ray {r}: each hit triangle offered once");
            for hit in &offered {
                tally.hits += 1;
                let tri = &input[hit.primitive as usize];
                let exact = tri.intersect_hit(&prepared).expect("an offered triangle is hit");
                assert_eq!(Hit::new(hit.primitive, exact), *hit, "ray {r}");
                assert!(hit.t >= ray.tmin && hit.t <= ray.tmax, "ray {r}: {hit:?}");
                assert!(
                    (0.0..=1.0).contains(&hit.u) && (0.0..=1.0).contains(&hit.v),
                    "{hit:?}"
                );
                assert!(hit.u + hit.v <= 1.0 + 1e-6, "ray {r}: {hit:?}");
                let Some((t, u, v)) = moller_trumbore(tri, ray) else {
                    continue;
                };
                let dt = (f64::from(hit.t) - t).abs() / t.abs().max(1e-3);
                let duv = (f64::from(hit.u) - u).abs().max((f64::from(hit.v) - v).abs());
                tally.worst_t = tally.worst_t.max(dt);
                tally.worst_uv = tally.worst_uv.max(duv);
                tally.hits_checked += 1;
            }
            tally.kept_occluded = usize::from(answer);
            tally.occluded = usize::from(plain);
            tally
        })
        .collect();
    let mut total = Tally::default();
    for t in per_ray {
        total.rays += t.rays;
        total.kept_occluded += t.kept_occluded;
        total.occluded += t.occluded;
        total.hits += t.hits;
        total.hits_checked += t.hits_checked;
        total.worst_t = total.worst_t.max(t.worst_t);
        total.worst_uv = total.worst_uv.max(t.worst_uv);
    }
    // The batch call answers ray by ray.
    let mut batch = vec![false; rays.len()];
    occluded_filtered_batch(view, rays, &mut batch, |hit| kept(hit.primitive)).unwrap();
    assert_eq!(batch, reference, "the batch call");
    assert!(occluded_filtered_batch(view, rays, &mut [], |_| true).is_err() || rays.is_empty());
    total
}

/// The half-mask's answers from a tree over the kept triangles alone,
/// traced without a filter.
fn half_reference(input: &[Triangle], rays: &[Ray]) -> Vec<bool> {
    let half = build(&kept_half(input), &SahConfig::default());
    let view = half.view();
    rays.par_iter().map(|ray| occluded(&view, ray)).collect()
}

fn assert_accurate(name: &str, tally: &Tally) {
    println!(
        "{name}: {} rays, {} occluded, {} with the half mask; {} hits, {} well-conditioned: max |Δu|,|Δv| {:.1e}, max relative |Δt| {:.1e}",
        tally.rays, tally.occluded, tally.kept_occluded, tally.hits, tally.hits_checked, tally.worst_uv, tally.worst_t
    );
    assert!(tally.hits_checked * 2 > tally.hits, "{name}: most hits unchecked");
    assert!(
        tally.worst_uv < 2e-3,
        "{name}: barycentrics off by {:e}",
        tally.worst_uv
    );
    assert!(tally.worst_t < 1e-4, "{name}: t off by {:e}", tally.worst_t);
}

#[test]
fn filters_answer_as_brute_force_on_procedural_scenes() {
    let mut rng = Rng::new(27);
    for seed in 0..3 {
        let soup = random_soup(&mut rng, 2000, 20.0);
        let scene = city(3000, seed);
        for (name, input) in [("soup", &soup), ("city", &scene.triangles)] {
            let rays: Vec<Ray> = (0..3000).map(|_| random_ray(&mut rng, input, 30.0)).collect();
            let bvh = bake_with_rays(input, &rays[..500], &BakeConfig::default()).unwrap();
            let blob = encode_blob(bvh.view()).unwrap();
            let view = BvhView::from_bytes(&blob).unwrap();
            let half = kept_half(input);
            let reference: Vec<bool> = rays.iter().map(|r| occluded_brute_force(&half, r)).collect();
            assert_eq!(reference, half_reference(input, &rays), "{name} {seed}");
            let tally = check_view(&view, input, &rays, &reference, rays.len());
            assert!(tally.kept_occluded > 100 && tally.kept_occluded < tally.occluded);
            assert_accurate(&format!("{name} {seed}"), &tally);
        }
    }
}

/// Every shared scene, SAH-baked (ids permuted by the build, a wide tree
/// by area): the reject-all filter misses every `eval256` ray, the half
/// mask answers as a tree over the kept half (and as brute force on the
/// first rays), ids name the input triangles, and coordinates agree.
#[test]
fn filters_answer_as_references_on_shared_scenes() {
    let Some(shared) = srdh_tests::shared_dir("filters_answer_as_references_on_shared_scenes") else {
        return;
    };
    let scenes = srdh_tests::reference_scenes(&shared);
    assert!(
        !scenes.is_empty(),
        "no reference ray sets in {}",
        shared.display()
    );
    for name in scenes {
        let scene = Scene::load(shared.join("scenes").join(&name).join("scene.toml")).unwrap();
        let rays = read_rays(shared.join("rays").join(&name).join("eval256.rays")).unwrap();
        let config = BakeConfig {
            method: Method::Sah,
            ..BakeConfig::default()
        };
        let (bvh, _) = bake_timed(&scene, &config).unwrap();
        let blob = encode_blob(bvh.view()).unwrap();
        let view = BvhView::from_bytes(&blob).unwrap();
        let reference = half_reference(&scene.triangles, &rays);
        let tally = check_view(&view, &scene.triangles, &rays, &reference, 64);
        assert_accurate(&name, &tally);
    }
}

/// Stage 2 with a filter records exactly the hits the filter accepts, and
/// a filter-aware bake answers every filter as any other tree does.
#[test]
fn a_filter_aware_bake_records_only_accepted_hits() {
    let scene = city(3000, 4);
    let sah = build(&scene.triangles, &SahConfig::default());
    let rays = shadow_rays(&scene, &sah.view(), 12, 1);
    let mask = |hit: Hit| kept(hit.primitive);
    let all = AllHits::trace(&sah, &rays);
    let accepted = AllHits::trace_filtered(&sah, &rays, &mask);
    assert!(accepted.total_hits() > 0 && accepted.total_hits() < all.total_hits());
    for (r, ray) in rays.iter().enumerate() {
        let prepared = PreparedRay::new(ray);
        let expected: Vec<u32> = (0u32..)
            .zip(&scene.triangles)
            .filter(|(id, t)| kept(*id) && t.intersect(&prepared).is_some())
            .map(|(id, _)| id)
            .collect();
        assert_eq!(accepted.hits(r), &expected[..], "ray {r}");
        assert!(accepted.hits(r).iter().all(|&id| all.hits_triangle(r, id)));
    }
    let aware = bake_with_rays_filtered(&scene.triangles, &rays, &BakeConfig::default(), &mask).unwrap();
    let plain = bake_with_rays(&scene.triangles, &rays, &BakeConfig::default()).unwrap();
    // Accepting everything bakes the plain tree.
    let accept_all =
        bake_with_rays_filtered(&scene.triangles, &rays, &BakeConfig::default(), &|_| true).unwrap();
    assert!(accept_all.nodes() == plain.nodes() && accept_all.source_index() == plain.source_index());
    let half = kept_half(&scene.triangles);
    let mut rng = Rng::new(5);
    for _ in 0..2000 {
        let ray = random_ray(&mut rng, &scene.triangles, 60.0);
        let expected = occluded_brute_force(&half, &ray);
        assert_eq!(occluded_filtered(&aware.view(), &ray, mask), expected, "{ray:?}");
        assert_eq!(occluded_filtered(&plain.view(), &ray, mask), expected, "{ray:?}");
        assert_eq!(
            occluded(&aware.view(), &ray),
            occluded(&plain.view(), &ray),
            "{ray:?}"
        );
    }
}

/// The measurement of docs/results.md, "Occlusion filters": on shared
/// scenes with the half mask as a synthetic alpha mask, the cost of the
/// filtered traversal of `eval256.rays` through a plain bake and through a
/// filter-aware bake, both trained on the same pre-render's rays.
/// `cargo test --release -p srdh-tests --test filter -- --ignored --nocapture`
#[test]
#[ignore = "a measurement: run it by name"]
fn measure_filter_aware_bakes() {
    let Some(shared) = srdh_tests::shared_dir("measure_filter_aware_bakes") else {
        return;
    };
    let mask = |hit: Hit| kept(hit.primitive);
    for name in ["sponza", "sibenik", "conference"] {
        let scene = Scene::load(shared.join("scenes").join(name).join("scene.toml")).unwrap();
        let eval = read_rays(shared.join("rays").join(name).join("eval256.rays")).unwrap();
        let sah = build(&scene.triangles, &SahConfig::default());
        for train_res in [16, 64] {
            let train = shadow_rays(&scene, &sah.view(), train_res, 1);
            let plain = bake_with_rays(&scene.triangles, &train, &BakeConfig::default()).unwrap();
            let aware =
                bake_with_rays_filtered(&scene.triangles, &train, &BakeConfig::default(), &mask).unwrap();
            let cost = |bvh: &srdh_build::tree::Bvh| {
                let view = bvh.view();
                let (mut binary, mut wide, mut hits) = ((0u64, 0u64), (0u64, 0u64, 0u64), 0u64);
                for ray in &eval {
                    let (hit, b) = occluded_counted_filtered(&view, ray, mask);
                    let (_, w) = occluded_counted_wide_filtered(&view, ray, mask);
                    binary = (binary.0 + b.nodes, binary.1 + b.triangles);
                    wide = (wide.0 + w.nodes, wide.1 + w.boxes, wide.2 + w.triangles);
                    hits += u64::from(hit);
                }
                let n = eval.len() as f64;
                (
                    hits,
                    binary.0 as f64 / n,
                    binary.1 as f64 / n,
                    wide.0 as f64 / n,
                    wide.2 as f64 / n,
                )
            };
            let (p, a) = (cost(&plain), cost(&aware));
            assert_eq!(p.0, a.0, "{name}: the answers differ");
            println!(
                "{name:<11} train {train_res:>3}² ({:>5} rays): plain bake {:>6.2} nodes + {:>5.2} tris (wide {:>5.2} + {:>5.2}); \
                 filter-aware {:>6.2} + {:>5.2} (wide {:>5.2} + {:>5.2}); binary nodes+tris {:+.1}%, wide {:+.1}%",
                train.len(),
                p.1,
                p.2,
                p.3,
                p.4,
                a.1,
                a.2,
                a.3,
                a.4,
                100.0 * ((a.1 + a.2) / (p.1 + p.2) - 1.0),
                100.0 * ((a.3 + a.4) / (p.3 + p.4) - 1.0),
            );
        }
    }
}
