//! The moves suite and the prediction on a real scene (the shared
//! cornell_box, the smallest), skipped without `../shared`: every case has
//! every method, `select` keeps srdh's gain on the unchanged setup, and the
//! predictions are exact counts that a second run repeats.

use srdh_build::bake::BakeConfig;
use srdh_build::scene::Scene;
use srdh_eval::moves::{run_moves, MovesConfig, METHODS};
use srdh_eval::predict::{run_prediction, PredictConfig, PREDICT_METHODS};

fn cornell_box(test: &str) -> Option<Scene> {
    let shared = srdh_tests::shared_dir(test)?;
    Some(Scene::load(shared.join("scenes/cornell_box/scene.toml")).expect("cornell_box loads"))
}

#[test]
fn the_moves_suite_runs_on_a_shared_scene() {
    let Some(scene) = cornell_box("the_moves_suite_runs_on_a_shared_scene") else {
        return;
    };
    let report = run_moves(&scene, "cornell_box", &MovesConfig::default(), &mut ()).unwrap();
    for c in &report.cases {
        let names: Vec<&str> = c.methods.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, METHODS, "{}", c.case);
    }
    let unchanged = &report.cases[0];
    assert_eq!(unchanged.case, "unchanged");
    let ratio = |name: &str| unchanged.methods.iter().find(|m| m.name == name).unwrap().ratio;
    // Exact counts: srdh gains here, and select keeps at least 95% of it.
    assert!(ratio("srdh") < 0.9, "srdh {}", ratio("srdh"));
    let kept = (1.0 - ratio("select")) / (1.0 - ratio("srdh"));
    assert!(kept >= 0.95, "select keeps {kept} of srdh's gain");
}

#[test]
fn the_prediction_repeats_on_a_shared_scene() {
    let Some(scene) = cornell_box("the_prediction_repeats_on_a_shared_scene") else {
        return;
    };
    let config = PredictConfig {
        train_resolutions: vec![4, 8],
        test_res: 32,
        bake: BakeConfig::default(),
        ..PredictConfig::default()
    };
    let report = run_prediction(&scene, "cornell_box", &config, &mut ()).unwrap();
    assert_eq!(
        report,
        run_prediction(&scene, "cornell_box", &config, &mut ()).unwrap()
    );
    for method in PREDICT_METHODS {
        assert!(
            report
                .points
                .iter()
                .any(|p| p.method == method && p.setup == "unchanged"),
            "no {method}"
        );
    }
    assert!(report.fit.r_squared.is_some() && report.fit.worst.is_some());
}
