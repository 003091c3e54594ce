//! Stability when the setup moves: a blob is trained on one camera and one
//! set of lights, and then the camera walks or turns and lights move. Each
//! case of [`cases`] changes the scene's own setup; each method's cost on a
//! render of the changed setup is compared with the best fixed SAH order on
//! the same rays.

use crate::bench::Progress;
use glam::DVec3;
use serde::Serialize;
use srdh_build::allhits::AllHits;
use srdh_build::auto::auto_from_scene;
use srdh_build::bake::{ordered, srdh_stage, BakeConfig};
use srdh_build::error::BuildError;
use srdh_build::raygen::shadow_rays;
use srdh_build::refit::{cheapest, cost_per_ray, fixed_cost_per_ray, refit_tree};
use srdh_build::sah::build_sah;
use srdh_build::scene::{Camera, Light, Scene};
use srdh_build::tree::Bvh;
use srdh_core::{Kernel, Ray};
use std::time::Instant;

/// The methods of a moves report, in order.
pub const METHODS: [&str; 7] = ["sah-best", "ordered", "srdh", "refit", "select", "multi", "auto"];

/// What to run.
#[derive(Clone, Debug)]
pub struct MovesConfig {
    /// Resolution of the test render of each changed setup.
    pub test_res: u32,
    /// Seed of the test render.
    pub test_seed: u64,
    /// Resolution of the pre-render `refit` and `select` re-choose kernels
    /// from; `select` chooses on a render of twice this resolution.
    pub refit_res: u32,
    /// The bakes of the original setup (`train_res`, seeds, kernels, build).
    pub bake: BakeConfig,
}

impl Default for MovesConfig {
    fn default() -> Self {
        MovesConfig {
            test_res: 64,
            test_seed: 0,
            refit_res: 16,
            bake: BakeConfig::default(),
        }
    }
}

/// One changed setup.
#[derive(Clone, Debug)]
pub struct Case {
    /// What changed, e.g. `turn 90°`.
    pub name: String,
    /// The scene with its camera or lights changed.
    pub scene: Scene,
    /// For the training-set cases, the resolution the original setup's bakes
    /// train at instead of the configured one (the setup is unchanged).
    pub train_res: Option<u32>,
}

/// The best fixed SAH order of a case.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BestFixed {
    /// `sah-left`, `sah-right`, `sah-ftb` or `sah-btf`.
    pub name: String,
    /// Its box plus triangle tests per test ray.
    pub cost_per_ray: f64,
}

/// One candidate of `select` and its cost per ray on the rays it chooses on.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Candidate {
    /// `srdh refit`, `sah refit` or a fixed order (`sah-left`, …).
    pub name: String,
    /// Box plus triangle tests per choosing ray.
    pub cost_per_ray: f64,
}

/// One method on one case.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MethodCost {
    /// One of [`METHODS`].
    pub name: String,
    /// Box plus triangle tests per test ray.
    pub cost_per_ray: f64,
    /// `cost_per_ray` over the best fixed SAH order's (1: as good; 1 too
    /// for a setup that makes no test rays, where every cost is 0).
    pub ratio: f64,
}

/// One case's results.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CaseReport {
    /// The case's name.
    pub case: String,
    /// Test rays of the changed setup.
    pub test_rays: usize,
    /// The cheapest of the SAH tree under the four fixed orders.
    pub best_fixed: BestFixed,
    /// [`METHODS`], in that order.
    pub methods: Vec<MethodCost>,
    /// What `select` kept: `srdh refit`, `sah refit` or a fixed order.
    pub selected: String,
    /// The rays `select` chose on.
    pub select_rays: usize,
    /// Every candidate `select` weighed, with its cost on those rays, in
    /// the order that breaks ties (the first of equals is kept).
    pub select_candidates: Vec<Candidate>,
    /// Milliseconds `select` took on one run, its two pre-renders included
    /// (not repeatable, unlike the costs).
    #[serde(skip)]
    pub select_ms: f64,
}

/// The whole suite.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MovesReport {
    /// Scene name.
    pub scene: String,
    /// Triangles in the scene.
    pub triangles: usize,
    /// The views `multi` trains on ([`multi_views`]), by name.
    pub multi_views: Vec<String>,
    /// Every case, in [`cases`]' order.
    pub cases: Vec<CaseReport>,
}

/// The fixed orders of the SAH baseline, with their report names.
pub(crate) const FIXED: [(&str, Kernel); 4] = [
    ("sah-left", Kernel::LeftFirst),
    ("sah-right", Kernel::RightFirst),
    ("sah-ftb", Kernel::FrontToBack),
    ("sah-btf", Kernel::BackToFront),
];

/// The centre of the scene's bounding box (the origin for no triangles).
fn bounds_center(scene: &Scene) -> DVec3 {
    let mut min = DVec3::splat(f64::INFINITY);
    let mut max = DVec3::splat(f64::NEG_INFINITY);
    for v in scene.triangles.iter().flat_map(|t| t.v.iter()) {
        let p = DVec3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]));
        min = min.min(p);
        max = max.max(p);
    }
    if scene.triangles.is_empty() {
        DVec3::ZERO
    } else {
        (min + max) * 0.5
    }
}

/// A light's centre: its position, or a quad's middle.
fn light_center(light: &Light) -> DVec3 {
    match *light {
        Light::Point { position } => DVec3::from_array(position),
        Light::Quad {
            corner,
            edge_u,
            edge_v,
        } => DVec3::from_array(corner) + (DVec3::from_array(edge_u) + DVec3::from_array(edge_v)) * 0.5,
    }
}

/// `light` moved by `by`.
fn moved_light(light: &Light, by: DVec3) -> Light {
    match *light {
        Light::Point { position } => Light::Point {
            position: (DVec3::from_array(position) + by).to_array(),
        },
        Light::Quad {
            corner,
            edge_u,
            edge_v,
        } => Light::Quad {
            corner: (DVec3::from_array(corner) + by).to_array(),
            edge_u,
            edge_v,
        },
    }
}

/// `camera` walked `percent`% of the way to its target.
fn walked(camera: Camera, percent: u32) -> Camera {
    let eye = DVec3::from_array(camera.eye);
    let view = DVec3::from_array(camera.target) - eye;
    Camera {
        eye: (eye + view * (f64::from(percent) / 100.0)).to_array(),
        ..camera
    }
}

/// `camera` turned `degrees` about its up axis at the eye (counter-clockwise
/// seen from above), as far from its target as before.
fn turned(camera: Camera, degrees: i32) -> Camera {
    let eye = DVec3::from_array(camera.eye);
    let view = DVec3::from_array(camera.target) - eye;
    let up = DVec3::from_array(camera.up).normalize_or_zero();
    let (sin, cos) = f64::from(degrees).to_radians().sin_cos();
    // Rodrigues' rotation of the view direction about the up axis.
    let turned = view * cos + up.cross(view) * sin + up * up.dot(view) * (1.0 - cos);
    Camera {
        target: (eye + turned).to_array(),
        ..camera
    }
}

/// The turns of the extra views `multi` trains on, in degrees about the
/// camera's up axis. None is a test case's: the suite turns 30°, 90° and
/// 180°, each between two of these views or the original (0°/45°,
/// 45°/135°, 135°/−135°), so no test view is trained on.
pub const MULTI_TURNS: [i32; 4] = [45, -45, 135, -135];

/// The walk of the extra view `multi` trains on, in percent of the way to
/// the camera's target: between the suite's 20% and 50%, neither of them.
pub const MULTI_WALK_PERCENT: u32 = 35;

/// The cameras `multi` trains on, each with its name: the original, then
/// the original turned by each of [`MULTI_TURNS`] and walked
/// [`MULTI_WALK_PERCENT`]. The lights stay as they are.
#[must_use]
pub fn multi_views(camera: Camera) -> Vec<(String, Camera)> {
    let mut views = vec![("original".to_owned(), camera)];
    for degrees in MULTI_TURNS {
        views.push((format!("turn {degrees}°"), turned(camera, degrees)));
    }
    views.push((
        format!("walk {MULTI_WALK_PERCENT}%"),
        walked(camera, MULTI_WALK_PERCENT),
    ));
    views
}

/// The changed setups, derived from `scene` itself:
/// - `unchanged`;
/// - the camera walked 5%, 20% and 50% of the way to its target;
/// - turned 30°, 90° and 180° about its up axis (at the eye);
/// - raised along its up axis by a quarter of its distance to the target,
///   still looking at it;
/// - each light moved by 5% and 20% of the scene's diagonal towards the
///   centre of the scene's bounds (so a light inside a building stays in);
/// - the first light removed (when there are several);
/// - a point light added half-way between the eye and the first light's
///   centre (both in free space in an interior), which training never saw;
/// - the original setup with training sets of 1×1, 2×2 and 4×4.
#[must_use]
pub fn cases(scene: &Scene) -> Vec<Case> {
    let case = |name: String, scene: Scene| Case {
        name,
        scene,
        train_res: None,
    };
    let mut out = vec![case("unchanged".to_owned(), scene.clone())];
    let camera = scene.camera;
    let with_camera = |camera: Camera| Scene {
        camera,
        ..scene.clone()
    };
    for percent in [5, 20, 50] {
        out.push(case(
            format!("walk {percent}%"),
            with_camera(walked(camera, percent)),
        ));
    }
    for degrees in [30, 90, 180] {
        out.push(case(
            format!("turn {degrees}°"),
            with_camera(turned(camera, degrees)),
        ));
    }
    let eye = DVec3::from_array(camera.eye);
    let view = DVec3::from_array(camera.target) - eye;
    let up = DVec3::from_array(camera.up).normalize_or_zero();
    let mut raised = scene.clone();
    raised.camera.eye = (eye + up * (0.25 * view.length())).to_array();
    out.push(case("raised".to_owned(), raised));
    let diagonal = scene.bounds_diagonal();
    let center = bounds_center(scene);
    for (i, light) in scene.lights.iter().enumerate() {
        let towards = (center - light_center(light)).try_normalize().unwrap_or(DVec3::X);
        for percent in [5, 20] {
            let mut s = scene.clone();
            s.lights[i] = moved_light(light, towards * (diagonal * f64::from(percent) / 100.0));
            out.push(case(format!("light {} moved {percent}%", i + 1), s));
        }
    }
    if scene.lights.len() > 1 {
        let mut s = scene.clone();
        s.lights.remove(0);
        out.push(case("light 1 removed".to_owned(), s));
    }
    if let Some(first) = scene.lights.first() {
        let mut s = scene.clone();
        s.lights.push(Light::Point {
            position: ((eye + light_center(first)) * 0.5).to_array(),
        });
        out.push(case("light added".to_owned(), s));
    }
    for res in [1, 2, 4] {
        out.push(Case {
            name: format!("train {res}×{res}"),
            scene: scene.clone(),
            train_res: Some(res),
        });
    }
    out
}

/// The original setup's trained trees, with the rays each was trained on.
pub(crate) struct Trained {
    /// The original view's pre-render.
    pub(crate) rays: Vec<Ray>,
    /// The SAH tree with kernels and leaf orders chosen from `rays`.
    pub(crate) ordered: Bvh,
    /// The SRDH bake on `rays`.
    pub(crate) srdh: Bvh,
    /// The union of the pre-renders of [`multi_views`], the same size each.
    pub(crate) multi_rays: Vec<Ray>,
    /// The SRDH bake on `multi_rays`.
    pub(crate) multi: Bvh,
}

impl Trained {
    /// Bake `scene` at `config.train_res` on `sah`, its SAH tree.
    pub(crate) fn new(scene: &Scene, sah: &Bvh, config: &BakeConfig) -> Result<Trained, BuildError> {
        let render = |s: &Scene| shadow_rays(s, &sah.view(), config.train_res, config.train_seed);
        let rays = render(scene);
        let hits = AllHits::trace(sah, &rays);
        let ordered = ordered(sah, &rays, &hits, config);
        let (srdh, _) = srdh_stage(&scene.triangles, sah, &rays, &hits, config)?;
        // The first view is the original, whose render is `rays`.
        let mut multi_rays = rays.clone();
        let mut view = scene.clone();
        for (_, camera) in multi_views(scene.camera).into_iter().skip(1) {
            view.camera = camera;
            multi_rays.extend(render(&view));
        }
        let multi_hits = AllHits::trace(sah, &multi_rays);
        let (multi, _) = srdh_stage(&scene.triangles, sah, &multi_rays, &multi_hits, config)?;
        Ok(Trained {
            rays,
            ordered,
            srdh,
            multi_rays,
            multi,
        })
    }
}

/// The rays `select` chooses on: a `2·res`×`2·res` render, which shares no
/// pixel centre with the `res`×`res` pre-render the refits see (centres at
/// odd multiples of 1/(4·res) against even ones), nor with a test render
/// at `4·res` (odd multiples of 1/(8·res) against even ones), so the
/// choice is made on rays neither the refits nor the test have. Four times
/// the pre-render's rays: on fewer (its odd rows and columns alone), the
/// choice follows noise where the candidates' costs are close
/// (docs/decisions.md, *Select on the whole render*).
fn choosing_rays(scene: &Scene, sah: &Bvh, res: u32, seed: u64) -> Vec<Ray> {
    shadow_rays(scene, &sah.view(), res.saturating_mul(2), seed)
}

/// Run every case of [`cases`] on `scene`.
///
/// # Errors
/// A failed build.
pub fn run_moves(
    scene: &Scene,
    scene_name: &str,
    config: &MovesConfig,
    progress: &mut dyn Progress,
) -> Result<MovesReport, BuildError> {
    let bake = &config.bake;
    progress.stage("SAH build");
    let sah = build_sah(&scene.triangles, &bake.srdh.sah)?;
    progress.stage(&format!("bakes of the original setup ({0}×{0})", bake.train_res));
    let original = Trained::new(scene, &sah, bake)?;
    // What `srdh bake --method auto` keeps, its ladder topped at `train_res`.
    let (original_auto, _, _) = auto_from_scene(scene, &sah, bake)?;
    let mut reports = Vec::new();
    for case in cases(scene) {
        progress.stage(&case.name);
        let retrained;
        let (trained, auto) = match case.train_res {
            Some(train_res) => {
                let smaller = BakeConfig { train_res, ..*bake };
                retrained = (
                    Trained::new(scene, &sah, &smaller)?,
                    auto_from_scene(scene, &sah, &smaller)?.0,
                );
                (&retrained.0, &retrained.1)
            }
            None => (&original, &original_auto),
        };
        reports.push(run_case(&case, &sah, trained, auto, config));
    }
    Ok(MovesReport {
        scene: scene_name.to_owned(),
        triangles: scene.triangles.len(),
        multi_views: multi_views(scene.camera)
            .into_iter()
            .map(|(name, _)| name)
            .collect(),
        cases: reports,
    })
}

/// `cost / best`, and 1 where both are 0 (no test rays: nothing to win or lose).
fn ratio(cost: f64, best: f64) -> f64 {
    if best == 0.0 && cost == 0.0 {
        1.0
    } else {
        cost / best
    }
}

/// One case: the test render, the fixed orders, and each method.
fn run_case(case: &Case, sah: &Bvh, trained: &Trained, auto: &Bvh, config: &MovesConfig) -> CaseReport {
    let changed = &case.scene;
    let test = shadow_rays(changed, &sah.view(), config.test_res, config.test_seed);
    let fixed: Vec<f64> = FIXED
        .iter()
        .map(|&(_, kernel)| fixed_cost_per_ray(sah, kernel, &test))
        .collect();
    let best = (0..FIXED.len())
        .min_by(|&a, &b| fixed[a].total_cmp(&fixed[b]))
        .unwrap_or(0);
    let best_fixed = BestFixed {
        name: FIXED[best].0.to_owned(),
        cost_per_ray: fixed[best],
    };
    // What an engine would run when the setup changes: both pre-renders,
    // the refits and the choice.
    let start = Instant::now();
    let seed = config.bake.train_seed;
    let pre = shadow_rays(changed, &sah.view(), config.refit_res, seed);
    let choose_on = choosing_rays(changed, sah, config.refit_res, seed);
    let (srdh_refit, _) = refit_tree(&trained.srdh, &pre, &config.bake);
    let (sah_refit, _) = refit_tree(sah, &pre, &config.bake);
    // The fixed orders are priced in place, not copied: the first of equals
    // is kept, refits before fixed orders.
    let (_, refit_costs) = cheapest(&[&srdh_refit, &sah_refit], &choose_on);
    let mut candidates: Vec<Candidate> = ["srdh refit", "sah refit"]
        .iter()
        .zip(refit_costs)
        .map(|(name, cost_per_ray)| Candidate {
            name: (*name).to_owned(),
            cost_per_ray,
        })
        .collect();
    for &(name, kernel) in &FIXED {
        candidates.push(Candidate {
            name: name.to_owned(),
            cost_per_ray: fixed_cost_per_ray(sah, kernel, &choose_on),
        });
    }
    let mut chosen = 0;
    for (i, c) in candidates.iter().enumerate() {
        if c.cost_per_ray < candidates[chosen].cost_per_ray {
            chosen = i;
        }
    }
    let select_ms = start.elapsed().as_secs_f64() * 1e3;
    let select = match chosen {
        0 => cost_per_ray(&srdh_refit, &test),
        1 => cost_per_ray(&sah_refit, &test),
        i => fixed[i - 2],
    };
    let costs = [
        best_fixed.cost_per_ray,
        cost_per_ray(&trained.ordered, &test),
        cost_per_ray(&trained.srdh, &test),
        cost_per_ray(&srdh_refit, &test),
        select,
        cost_per_ray(&trained.multi, &test),
        cost_per_ray(auto, &test),
    ];
    let methods = METHODS
        .iter()
        .zip(costs)
        .map(|(name, cost_per_ray)| MethodCost {
            name: (*name).to_owned(),
            cost_per_ray,
            ratio: ratio(cost_per_ray, best_fixed.cost_per_ray),
        })
        .collect();
    CaseReport {
        case: case.name.clone(),
        test_rays: test.len(),
        best_fixed,
        methods,
        selected: candidates[chosen].name.clone(),
        select_rays: choose_on.len(),
        select_candidates: candidates,
        select_ms,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::procedural::city;

    /// Every case the suite names, each a change of the setup alone.
    #[test]
    fn the_cases_change_only_the_camera_or_the_lights() {
        let scene = city(2000, 1);
        let all = cases(&scene);
        let names: Vec<&str> = all.iter().map(|c| c.name.as_str()).collect();
        let lights = scene.lights.len();
        assert!(lights > 1, "the city has {lights} lights");
        assert_eq!(all.len(), 1 + 3 + 3 + 1 + 2 * lights + 1 + 1 + 3, "{names:?}");
        for name in [
            "unchanged",
            "walk 50%",
            "turn 180°",
            "raised",
            "light 1 moved 20%",
            "light 1 removed",
            "light added",
            "train 1×1",
        ] {
            assert!(names.contains(&name), "no {name} in {names:?}");
        }
        for c in &all {
            assert_eq!(c.scene.triangles, scene.triangles, "{}", c.name);
        }
        let turned = &all[names.iter().position(|n| *n == "turn 180°").unwrap()]
            .scene
            .camera;
        // Turned half round about y (the city's up): the target is mirrored
        // through the eye across x and z, at its height.
        assert_eq!(scene.camera.up, [0.0, 1.0, 0.0]);
        assert_eq!(turned.target[1], scene.camera.target[1]);
        for a in [0, 2] {
            let back = 2.0 * scene.camera.eye[a] - scene.camera.target[a];
            assert!(
                (turned.target[a] - back).abs() < 1e-9 * (1.0 + back.abs()),
                "{turned:?}"
            );
        }
        let added = &all[names.iter().position(|n| *n == "light added").unwrap()].scene;
        assert_eq!(added.lights.len(), lights + 1);
        // `multi` trains on the original view and on views no case tests.
        let views = multi_views(scene.camera);
        assert_eq!(views.len(), 1 + MULTI_TURNS.len() + 1);
        assert_eq!(views[0].1, scene.camera);
        for (name, camera) in &views[1..] {
            for c in &all {
                assert_ne!(*camera, c.scene.camera, "{name} is the camera of {}", c.name);
            }
        }
    }

    /// The costs are exact counts: a second run repeats the first exactly;
    /// sah-best is the best fixed order, and select never costs its own
    /// choosing rays more than the SAH tree's best fixed order on them.
    #[test]
    fn a_run_repeats_and_its_ratios_are_its_costs() {
        let scene = city(3000, 2);
        let config = MovesConfig {
            test_res: 24,
            refit_res: 8,
            bake: BakeConfig {
                train_res: 8,
                ..BakeConfig::default()
            },
            ..MovesConfig::default()
        };
        // Only the times may differ.
        let run = || {
            let mut report = run_moves(&scene, "city", &config, &mut ()).unwrap();
            for c in &mut report.cases {
                assert!(c.select_ms > 0.0);
                c.select_ms = 0.0;
            }
            report
        };
        let first = run();
        assert_eq!(first, run());
        assert_eq!(first.cases.len(), cases(&scene).len());
        for c in &first.cases {
            let names: Vec<&str> = c.methods.iter().map(|m| m.name.as_str()).collect();
            assert_eq!(names, METHODS);
            assert_eq!(c.methods[0].ratio, 1.0, "{}", c.case);
            for m in &c.methods {
                assert_eq!(m.ratio, ratio(m.cost_per_ray, c.best_fixed.cost_per_ray));
            }
            // select keeps the first of the cheapest on its choosing rays,
            // so never a candidate dearer there than any fixed order.
            let costs: Vec<f64> = c.select_candidates.iter().map(|k| k.cost_per_ray).collect();
            assert_eq!(costs.len(), 2 + FIXED.len());
            let kept = c
                .select_candidates
                .iter()
                .position(|k| k.name == c.selected)
                .unwrap();
            assert!(
                costs[..kept].iter().all(|&k| k > costs[kept]),
                "{}: {costs:?}",
                c.case
            );
            assert!(costs.iter().all(|&k| k >= costs[kept]), "{}: {costs:?}", c.case);
        }
        assert_eq!(first.cases[0].case, "unchanged");
        assert!(first.cases[0].test_rays > 0);
        // auto is the tree `srdh bake --method auto` writes for the setup.
        let sah = build_sah(&scene.triangles, &config.bake.srdh.sah).unwrap();
        let test = shadow_rays(&scene, &sah.view(), config.test_res, config.test_seed);
        let (baked, _) = srdh_build::auto::bake_auto(&scene, &config.bake).unwrap();
        let auto = first.cases[0].methods.iter().find(|m| m.name == "auto").unwrap();
        assert_eq!(auto.cost_per_ray, cost_per_ray(&baked, &test));
    }

    /// The choosing render shares no pixel with the refits' pre-render nor
    /// with the default test render, and has four times the pixels.
    #[test]
    fn the_choosing_render_is_disjoint_from_the_refit_and_test_renders() {
        let scene = city(2000, 4);
        let sah = build_sah(&scene.triangles, &srdh_build::sah::SahConfig::default()).unwrap();
        let config = MovesConfig::default();
        let res = config.refit_res;
        let first = shadow_rays(&scene, &sah.view(), res, 1);
        let test = shadow_rays(&scene, &sah.view(), config.test_res, config.test_seed);
        let choose = choosing_rays(&scene, &sah, res, 1);
        assert!(
            choose.len() > 3 * first.len(),
            "{} against {}",
            choose.len(),
            first.len()
        );
        for r in &choose {
            assert!(
                !first.iter().any(|f| f.origin == r.origin),
                "shared with the pre-render"
            );
            assert!(
                !test.iter().any(|t| t.origin == r.origin),
                "shared with the test render"
            );
        }
    }
}
