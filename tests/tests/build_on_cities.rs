//! srdh-build's bake, auto and refit on procedural cities: srdh-eval's
//! generator, which srdh-build's own unit tests cannot use (srdh-eval
//! depends on srdh-build).

/// The three-stage bake (`srdh_build::bake`).
mod bake {
    use srdh_build::allhits::AllHits;
    use srdh_build::bake::{
        bake, bake_timed, bake_with_rays, bake_with_rays_timed, ordered, srdh_stage, BakeConfig, BakeTimes,
        Method, Preset,
    };
    use srdh_build::error::{BuildError, ConfigConflict};
    use srdh_build::kernels::{choose_kernels, model_costs};
    use srdh_build::raygen::shadow_rays;
    use srdh_build::sah::build_sah;
    use srdh_build::scene::Scene;
    use srdh_build::srdh::{Fallback, KernelSet, SrdhConfig, TopKernels};
    use srdh_build::tree::Bvh;
    use srdh_core::Ray;
    use srdh_eval::procedural::city;

    /// A 3,000-triangle city, its SAH tree under `config`, the rays of its
    /// `config.train_res` pre-render and their hits.
    fn trained_city(seed: u64, config: &BakeConfig) -> (Scene, Bvh, Vec<Ray>, AllHits) {
        let scene = city(3000, seed);
        let sah = build_sah(&scene.triangles, &config.srdh.sah).unwrap();
        let rays = shadow_rays(&scene, &sah.view(), config.train_res, config.train_seed);
        let hits = AllHits::trace(&sah, &rays);
        (scene, sah, rays, hits)
    }

    /// With both shapings the stage keeps, of the tree shaped with `all` and
    /// the one shaped with `lr` (both with kernels re-chosen from all four),
    /// the one whose training rays cost less, and reports both costs.
    #[test]
    fn both_shapings_keep_the_tree_the_training_rays_find_cheaper() {
        let mut kept_lr = 0;
        for seed in 0..6 {
            // The restructured trees only: the fallback has its own test.
            let config = BakeConfig {
                train_res: 8,
                srdh: SrdhConfig {
                    fallback: Fallback::None,
                    ..SrdhConfig::default()
                },
                ..BakeConfig::default()
            };
            let (scene, sah, rays, hits) = trained_city(seed, &config);
            let training_cost =
                |bvh: &Bvh| model_costs(bvh, &rays, &hits, config.costs()).iter().sum::<f64>();
            let shaped = |kernels: KernelSet| {
                let srdh = SrdhConfig {
                    kernels,
                    ..config.srdh
                };
                let mut bvh =
                    srdh_build::srdh::build_srdh(&scene.triangles, &sah, &rays, &hits, &srdh).unwrap();
                // The re-choice the stage runs: from all four kernels.
                let (set, passes) = (config.srdh.kernels, config.kernel_passes);
                choose_kernels(&mut bvh, &rays, &hits, set, config.costs(), passes);
                bvh
            };
            let (by_all, by_lr) = (shaped(KernelSet::All), shaped(KernelSet::Lr));
            let both = BakeConfig {
                srdh: SrdhConfig {
                    top_kernels: TopKernels::Both,
                    ..config.srdh
                },
                ..config
            };
            let (bvh, choice) = srdh_stage(&scene.triangles, &sah, &rays, &hits, &both).unwrap();
            let costs = [training_cost(&by_all), training_cost(&by_lr)];
            assert_eq!(
                choice.by_kernel_set,
                vec![(KernelSet::All, costs[0]), (KernelSet::Lr, costs[1])],
                "seed {seed}"
            );
            let expected = if costs[1] < costs[0] {
                (&by_lr, KernelSet::Lr)
            } else {
                (&by_all, KernelSet::All)
            };
            assert_eq!(choice.shaped_with, expected.1, "seed {seed}");
            assert!(
                bvh.nodes() == expected.0.nodes(),
                "seed {seed}: not the cheaper tree"
            );
            assert_eq!(bvh.source_index(), expected.0.source_index(), "seed {seed}");
            kept_lr += usize::from(expected.1 == KernelSet::Lr);
            // The default and the `lr` kernels shape one tree.
            let (same, choice) = srdh_stage(&scene.triangles, &sah, &rays, &hits, &config).unwrap();
            assert!(same.nodes() == by_all.nodes() && choice.by_kernel_set.is_empty());
            let lr_only = both.with_kernels(KernelSet::Lr);
            let (_, choice) = srdh_stage(&scene.triangles, &sah, &rays, &hits, &lr_only).unwrap();
            assert!(choice.by_kernel_set.is_empty() && choice.shaped_with == KernelSet::Lr);
            // Asked to shape a second tree with lr beside an lr tree, the
            // stage refuses rather than shape one without a word.
            let conflicting = BakeConfig {
                srdh: SrdhConfig {
                    kernels: KernelSet::Lr,
                    ..both.srdh
                },
                ..both
            };
            let err = srdh_stage(&scene.triangles, &sah, &rays, &hits, &conflicting).unwrap_err();
            assert!(
                matches!(err, BuildError::Conflict(ConfigConflict::TopKernelsWithLr)),
                "{err}"
            );
        }
        // The seeds are chosen so that each shaping wins somewhere.
        assert!(
            (1..6).contains(&kept_lr),
            "the lr-shaped tree was kept {kept_lr} times of 6"
        );
    }

    /// The stage keeps the SAH tree with kernels chosen from the rays (the
    /// `ordered` tree) exactly where it costs the training rays less than
    /// the restructured tree, and reports both costs; `Fallback::None`
    /// keeps the restructured tree.
    #[test]
    fn the_sah_tree_is_kept_where_the_training_rays_find_it_cheaper() {
        let mut kept = 0;
        for seed in 15..=18 {
            let config = BakeConfig {
                train_res: 8,
                ..BakeConfig::default()
            };
            let (scene, sah, rays, hits) = trained_city(seed, &config);
            let without = BakeConfig {
                srdh: SrdhConfig {
                    fallback: Fallback::None,
                    ..config.srdh
                },
                ..config
            };
            let (restructured, choice) = srdh_stage(&scene.triangles, &sah, &rays, &hits, &without).unwrap();
            assert!(choice.against_sah_tree.is_none() && !choice.kept_sah_tree);
            let sah_ordered = ordered(&sah, &rays, &hits, &config);
            // The costs as the paper's model gives them, not as the stage counts them.
            let cost = |bvh: &Bvh| model_costs(bvh, &rays, &hits, config.costs()).iter().sum::<f64>();
            let costs = (cost(&restructured), cost(&sah_ordered));
            let (bvh, choice) = srdh_stage(&scene.triangles, &sah, &rays, &hits, &config).unwrap();
            assert_eq!(choice.against_sah_tree, Some(costs), "seed {seed}");
            assert_eq!(choice.kept_sah_tree, costs.1 < costs.0, "seed {seed}");
            let expected = if choice.kept_sah_tree {
                &sah_ordered
            } else {
                &restructured
            };
            assert!(bvh.nodes() == expected.nodes(), "seed {seed}");
            assert_eq!(bvh.source_index(), expected.source_index(), "seed {seed}");
            kept += usize::from(choice.kept_sah_tree);
        }
        // The seeds are chosen so that the fallback happens, and not always.
        assert!((1..4).contains(&kept), "the SAH tree was kept {kept} times of 4");
    }

    /// A pre-render's rays, given, bake exactly the tree the pre-render does,
    /// for every method; the times say where the rays came from.
    #[test]
    fn given_training_rays_bake_the_tree_their_render_bakes() {
        let pre_render = BakeConfig {
            train_res: 8,
            ..BakeConfig::default()
        };
        let (scene, _, rays, hits) = trained_city(2, &pre_render);
        for method in [Method::Sah, Method::Ordered, Method::Srdh] {
            let config = BakeConfig { method, ..pre_render };
            let (rendered, rendered_times) = bake_timed(&scene, &config).unwrap();
            let (given, given_times) = bake_with_rays_timed(&scene.triangles, &rays, &config).unwrap();
            assert!(given.nodes() == rendered.nodes(), "{method:?}");
            assert_eq!(given.source_index(), rendered.source_index(), "{method:?}");
            assert_eq!(given_times.train_rays_s, 0.0);
            let counts = |t: &BakeTimes| (t.train_rays, t.train_rays_occluded);
            assert_eq!(counts(&given_times), counts(&rendered_times), "{method:?}");
            if method == Method::Sah {
                assert_eq!(counts(&given_times), (0, 0));
            } else {
                assert_eq!(counts(&given_times), (rays.len(), hits.occluded_rays()));
                assert!((1..rays.len()).contains(&hits.occluded_rays()), "{method:?}");
            }
        }
        // Rays of nothing in the scene still bake a valid tree of it.
        let elsewhere: Vec<Ray> = (0..50)
            .map(|i| Ray::new([1e6 + i as f32, 1e6, 1e6], [0.0, 1.0, 0.0], 0.0, 1.0))
            .collect();
        let (bvh, times) =
            bake_with_rays_timed(&scene.triangles, &elsewhere, &BakeConfig::default()).unwrap();
        assert_eq!((times.train_rays, times.train_rays_occluded), (50, 0));
        assert_eq!(bvh.triangles().len(), scene.triangles.len());
    }

    /// Every preset bakes a valid tree, whose every answer is the brute
    /// force's, and records how in its blob.
    #[test]
    fn every_preset_bakes_the_brute_force_answers() {
        let scene = city(1500, 3);
        let sah = build_sah(&scene.triangles, &SrdhConfig::DEFAULT.sah).unwrap();
        let rays = shadow_rays(&scene, &sah.view(), 24, 9);
        let expected: Vec<bool> = rays
            .iter()
            .map(|r| srdh_core::occluded_brute_force(&scene.triangles, r))
            .collect();
        assert!(expected.iter().any(|&b| b) && !expected.iter().all(|&b| b));
        for preset in Preset::ALL {
            let config = BakeConfig::preset(preset);
            assert_eq!(config.check().map_err(|e| e.to_string()), Ok(()), "{preset:?}");
            let bvh = bake(&scene, &config).unwrap();
            let blob = srdh_build::blob::encode_blob(bvh.view()).unwrap();
            let view = srdh_core::BvhView::from_bytes(&blob).unwrap();
            let answers: Vec<bool> = rays.iter().map(|r| srdh_core::occluded(&view, r)).collect();
            assert!(answers == expected, "{preset:?}");
            assert_eq!(view.provenance(), bvh.provenance(), "{preset:?}");
            let record = srdh_build::provenance::Provenance::parse(view.provenance());
            let method = record.get(srdh_build::provenance::METHOD).unwrap();
            let auto = config.method == Method::Auto;
            assert_eq!(
                method.contains(", chosen by auto; "),
                auto,
                "{preset:?}: {method}"
            );
        }
        // The presets differ where they say.
        let paper = BakeConfig::preset(Preset::Paper);
        assert_eq!(paper.srdh.hit_exponents.as_slice(), [1.0]);
        assert_eq!(
            (paper.srdh.two_level_levels, paper.srdh.fallback),
            (0, Fallback::None)
        );
        assert_eq!(
            BakeConfig::preset(Preset::Fast).srdh.hit_exponents.as_slice(),
            [0.9]
        );
    }

    /// Each explicit method records itself, where its rays came from, and
    /// that it was asked for.
    #[test]
    fn every_bake_records_its_method_and_its_training_rays() {
        use srdh_build::provenance::{Provenance, METHOD, REASON, TRAINING};
        let config = BakeConfig {
            train_res: 8,
            ..BakeConfig::default()
        };
        let (scene, _, rays, _) = trained_city(4, &config);
        for method in [Method::Sah, Method::Ordered, Method::Srdh] {
            let config = BakeConfig { method, ..config };
            let rendered = Provenance::parse(bake(&scene, &config).unwrap().provenance());
            let given = bake_with_rays(&scene.triangles, &rays, &config).unwrap();
            let given = Provenance::parse(given.provenance());
            for record in [&rendered, &given] {
                assert!(record
                    .get(METHOD)
                    .unwrap()
                    .starts_with(&format!("{}: ", method.name())));
                assert!(record
                    .get(REASON)
                    .unwrap()
                    .starts_with(&format!("asked for (method {})", method.name())));
            }
            let (rendered, given) = (rendered.get(TRAINING).unwrap(), given.get(TRAINING).unwrap());
            if method == Method::Sah {
                assert!(rendered.starts_with("none") && given.starts_with("none"));
            } else {
                assert!(
                    rendered.starts_with(&format!("{} rays of the 8×8 pre-render (seed 1), ", rays.len())),
                    "{rendered}"
                );
                assert!(
                    given.starts_with(&format!("{} rays given, ", rays.len())),
                    "{given}"
                );
            }
        }
    }
}

/// `Method::Auto` (`srdh_build::auto`).
mod auto {
    use srdh_build::auto::*;
    use srdh_build::bake::{bake, bake_timed, bake_with_rays, BakeConfig, Method};
    use srdh_build::provenance::{Provenance, COSTS, METHOD, REASON, TRAINING, VALIDATION};
    use srdh_build::raygen::{shadow_rays, shadow_rays_with_pixels};
    use srdh_build::refit::{cost_per_ray, split_validation};
    use srdh_build::sah::build_sah;
    use srdh_build::srdh::KernelSet;
    use srdh_core::{Kernel, Ray};
    use srdh_eval::procedural::city;

    #[test]
    fn the_ladder_doubles_from_eight_and_the_validation_grid_shares_no_pixel() {
        assert_eq!(ladder(32), [8, 16, 32]);
        assert_eq!(ladder(16), [8, 16]);
        assert_eq!(ladder(24), [8, 16, 24]);
        assert_eq!(ladder(5), [5]);
        assert_eq!(validation_res(63, &[8, 16, 32]), 63);
        // An odd training resolution: the validation grid takes one factor 2.
        assert_eq!(validation_res(63, &[15]), 62);
        assert_eq!(validation_res(63, &[15, 30]), 60);
        // Pixel centres (2k + 1) / 2N on one axis, exactly, as fractions.
        let centres = |n: u32| (0..n).map(move |k| (u64::from(2 * k + 1), u64::from(2 * n)));
        for training in [vec![8, 16, 32], vec![15], vec![15, 30], vec![5, 10, 20], vec![12]] {
            let v = validation_res(63, &training);
            for &n in &training {
                for (a, b) in centres(n) {
                    assert!(
                        centres(v).all(|(c, d)| a * d != b * c),
                        "{n}×{n} and {v}×{v} share a pixel centre"
                    );
                }
            }
        }
        // And the renders share no ray.
        let scene = city(2000, 1);
        let sah = build_sah(&scene.triangles, &BakeConfig::DEFAULT.srdh.sah).unwrap();
        let validation = shadow_rays_with_pixels(&scene, &sah.view(), 63, 2).rays;
        for n in [8, 16, 32] {
            let training = shadow_rays_with_pixels(&scene, &sah.view(), n, 1).rays;
            assert!(!training.is_empty() && !validation.is_empty());
            assert!(training
                .iter()
                .all(|t| !validation.iter().any(|v| v.origin == t.origin)));
        }
    }

    /// Rays that meet nothing cost every candidate the same (a root box
    /// test): the SAH tree, the simplest, is kept, exactly as a sah bake
    /// makes it, and the record says so.
    #[test]
    fn where_no_ray_tells_the_candidates_apart_the_sah_tree_is_kept() {
        let scene = city(2000, 5);
        let elsewhere: Vec<Ray> = (0..64)
            .map(|i| Ray::new([1e6 + i as f32, 1e6, 1e6], [0.0, 1.0, 0.0], 0.0, 1.0))
            .collect();
        let config = BakeConfig::DEFAULT;
        let (bvh, report) = bake_auto_with_rays(&scene.triangles, &elsewhere, None, &config).unwrap();
        assert_eq!(report.validation, Validation::Split);
        assert_eq!(report.levels.len(), 1);
        let level = &report.levels[0];
        assert_eq!(level.chosen, 0);
        assert_eq!(report.kept().candidate, Candidate::Sah(Kernel::LeftFirst));
        assert!(
            level.candidates.iter().all(|c| c.cost_per_ray == 1.0),
            "{level:?}"
        );
        assert_eq!(level.candidates.len(), 4);
        assert_eq!(report.final_train_rays, 0);
        let sah = bake(
            &scene,
            &BakeConfig {
                method: Method::Sah,
                ..config
            },
        )
        .unwrap();
        assert!(bvh.nodes() == sah.nodes() && bvh.wide_nodes() == sah.wide_nodes());
        let record = Provenance::parse(bvh.provenance());
        assert!(record
            .get(METHOD)
            .unwrap()
            .starts_with("sah-left, chosen by auto"));
        assert!(record.get(TRAINING).unwrap().starts_with("none"));
        assert!(record.get(VALIDATION).unwrap().contains("split"), "{record:?}");
        // With the lr kernels, only the orders they can make are candidates.
        let (_, lr) = bake_auto_with_rays(
            &scene.triangles,
            &elsewhere,
            None,
            &config.with_kernels(KernelSet::Lr),
        )
        .unwrap();
        let names: Vec<&str> = lr.levels[0]
            .candidates
            .iter()
            .map(|c| c.candidate.name())
            .collect();
        assert_eq!(names, ["sah-left", "ordered", "srdh-lr"]);
    }

    /// On a city lit from several sides the trained trees win: auto keeps
    /// the simplest candidate within the margin of the cheapest, grows its
    /// pre-render only while that saves more than the margin, and its tree
    /// is the explicit bake of the kept method at the kept resolution.
    #[test]
    fn where_the_rays_pay_auto_keeps_a_trained_tree_by_the_margin_rule() {
        let scene = city(3000, 2);
        let config = BakeConfig {
            train_res: 32,
            ..BakeConfig::DEFAULT
        };
        let (bvh, report) = bake_auto(&scene, &config).unwrap();
        assert_eq!(
            report.levels.len(),
            report.kept_level + 1 + usize::from(report.kept_level + 1 < 3)
        );
        let kept = report.kept();
        assert!(kept.candidate.is_trained(), "{report:?}");
        let margin = report.margin_per_ray;
        assert!(margin > 0.0);
        for level in &report.levels {
            let names: Vec<&str> = level.candidates.iter().map(|c| c.candidate.name()).collect();
            assert_eq!(names[1..], ["ordered", "srdh-lr", "srdh-all"]);
            let costs: Vec<f64> = level.candidates.iter().map(|c| c.cost_per_ray).collect();
            assert_eq!(level.chosen, simplest_within(&costs, margin));
            // The SAH tree's best order, the same at every resolution.
            assert_eq!(level.candidates[0], report.levels[0].candidates[0]);
        }
        for pair in report.levels[..=report.kept_level].windows(2) {
            assert!(pair[1].kept().cost_per_ray < pair[0].kept().cost_per_ray - margin);
        }
        if let Some(next) = report.levels.get(report.kept_level + 1) {
            assert!(next.kept().cost_per_ray >= kept.cost_per_ray - margin);
        }
        // The tree is the explicit bake's, its cost the reported one.
        let res = report.levels[report.kept_level].train_res.unwrap();
        let explicit = bake(
            &scene,
            &BakeConfig {
                train_res: res,
                ..kept.candidate.as_bake(&config)
            },
        )
        .unwrap();
        assert!(bvh.nodes() == explicit.nodes() && bvh.wide_nodes() == explicit.wide_nodes());
        let Validation::PreRender { res: v, seed } = report.validation else {
            panic!("{:?}", report.validation)
        };
        let validation = shadow_rays(&scene, &explicit.view(), v, seed);
        assert_eq!(validation.len(), report.validation_rays);
        assert_eq!(cost_per_ray(&bvh, &validation), kept.cost_per_ray);
        // bake and bake_timed run the same auto, and the record lists it.
        let (again, times) = bake_timed(
            &scene,
            &BakeConfig {
                method: Method::Auto,
                ..config
            },
        )
        .unwrap();
        assert!(again.nodes() == bvh.nodes());
        assert_eq!(times.auto.as_ref(), Some(&report));
        assert_eq!(again.provenance(), bvh.provenance());
        let record = Provenance::parse(bvh.provenance());
        assert_eq!(record.all(COSTS).count(), report.levels.len());
        assert_eq!(record.all(REASON).count(), 2);
        assert!(record
            .get(TRAINING)
            .unwrap()
            .contains(&format!("{res}×{res} pre-render (seed 1)")));
    }

    /// Given rays without validation: the choice is made on a split, and
    /// the kept method then trains on every ray, as bake_with_rays does.
    #[test]
    fn on_given_rays_the_kept_method_trains_on_all_of_them() {
        let scene = city(3000, 2);
        let sah = build_sah(&scene.triangles, &BakeConfig::DEFAULT.srdh.sah).unwrap();
        let rays = shadow_rays(&scene, &sah.view(), 24, 1);
        let config = BakeConfig::DEFAULT;
        let (bvh, report) = bake_auto_with_rays(&scene.triangles, &rays, None, &config).unwrap();
        let kept = report.kept().candidate;
        assert!(kept.is_trained(), "{report:?}");
        let (train, validate) = split_validation(&rays);
        assert_eq!(report.levels[0].train_rays, train.len());
        assert_eq!(report.validation_rays, validate.len());
        assert_eq!(report.final_train_rays, rays.len());
        let explicit = bake_with_rays(&scene.triangles, &rays, &kept.as_bake(&config)).unwrap();
        assert!(bvh.nodes() == explicit.nodes() && bvh.wide_nodes() == explicit.wide_nodes());
        // Given validation rays are used as given, and all rays train.
        let (_, given) = bake_auto_with_rays(&scene.triangles, &train, Some(&validate), &config).unwrap();
        assert_eq!(given.validation, Validation::Given);
        assert_eq!(given.levels[0].train_rays, train.len());
        assert_eq!(given.levels[0].candidates, report.levels[0].candidates);
    }
}

/// Refit (`srdh_build::refit`).
mod refit {
    use srdh_build::bake::{bake, BakeConfig};
    use srdh_build::raygen::shadow_rays;
    use srdh_build::refit::*;
    use srdh_build::sah::build_sah;
    use srdh_build::scene::Scene;
    use srdh_build::tree::Bvh;
    use srdh_core::{Kernel, Ray};
    use srdh_eval::eval::count;
    use srdh_eval::procedural::city;

    /// A city, its SAH and SRDH trees, and the 12×12 rays of a camera turned
    /// away from the one the SRDH tree was trained on.
    fn moved_city() -> (Scene, Bvh, Bvh, Vec<Ray>) {
        let scene = city(4000, 3);
        let config = BakeConfig {
            train_res: 8,
            ..BakeConfig::default()
        };
        let sah = build_sah(&scene.triangles, &config.srdh.sah).unwrap();
        let srdh = bake(&scene, &config).unwrap();
        let mut moved = scene.clone();
        let c = &mut moved.camera;
        // Half-way to the target, looking past it.
        for a in 0..3 {
            c.eye[a] += 0.5 * (c.target[a] - c.eye[a]);
        }
        c.target[0] += 0.3 * (c.target[0] - c.eye[0]).abs().max(1.0);
        let rays = shadow_rays(&moved, &sah.view(), 12, 5);
        (scene, sah, srdh, rays)
    }

    /// On the rays it was refitted from, a refitted tree never costs more
    /// than the same tree under any fixed order: exact counts, so `<=`.
    #[test]
    fn a_refit_never_costs_its_own_rays_more_than_a_fixed_order() {
        let (_, sah, srdh, rays) = moved_city();
        assert!(rays.len() > 100);
        let config = BakeConfig::default();
        for tree in [&sah, &srdh] {
            let (refitted, kept_fixed) = refit_tree(tree, &rays, &config);
            // Here the re-choice itself wins, not the fallback below.
            assert_eq!(kept_fixed, None);
            let cost = cost_per_ray(&refitted, &rays);
            assert_eq!(cost, count(&refitted.view(), &rays).0.cost_per_ray());
            for kernel in Kernel::ALL {
                let fixed = count(&with_fixed_order(tree, kernel).view(), &rays)
                    .0
                    .cost_per_ray();
                assert_eq!(fixed_cost_per_ray(tree, kernel, &rays), fixed, "{kernel}");
                assert!(cost <= fixed, "{cost} > {fixed} under {kernel}");
            }
            // The tree is the input's: same boxes, same leaves.
            let shape =
                |b: &Bvh| -> Vec<_> { b.nodes().iter().map(|n| (n.min, n.max, n.is_leaf())).collect() };
            assert_eq!(shape(&refitted), shape(tree));
            // And every answer the same.
            assert_eq!(count(&refitted.view(), &rays).1, count(&tree.view(), &rays).1);
        }
    }

    /// The kept candidate is the cheapest on the validation rays, its tree
    /// the candidate's; the default validation is the hashed half of NEW.
    #[test]
    fn refit_keeps_the_candidate_cheapest_on_the_validation_rays() {
        let (_, sah, srdh, rays) = moved_city();
        let config = BakeConfig::default();
        let out = refit(&[&srdh, &sah], &rays, None, &config).unwrap();
        let r = &out.report;
        assert!(r.validate_split);
        let (train, validate) = split_validation(&rays);
        assert_eq!((r.train_rays, r.validate_rays), (train.len(), validate.len()));
        assert_eq!(train.len() + validate.len(), rays.len());
        assert_eq!(r.candidates.len(), 10);
        let least = r
            .candidates
            .iter()
            .map(|c| c.cost_per_ray)
            .fold(f64::MAX, f64::min);
        assert_eq!(r.candidates[r.chosen].cost_per_ray, least);
        assert_eq!(cost_per_ray(&out.bvh, &validate), least);
        // Given validation rays are used as given, and the refit sees all of NEW.
        let given = refit(&[&sah], &rays, Some(&rays), &config).unwrap();
        assert!(!given.report.validate_split);
        assert_eq!(given.report.train_rays, rays.len());
        // Refitting again repeats exactly.
        let again = refit(&[&srdh, &sah], &rays, None, &config).unwrap();
        assert_eq!(again.report.candidates, r.candidates);
        assert!(again.bvh.nodes() == out.bvh.nodes());
    }

    #[test]
    fn inputs_of_other_triangles_or_no_rays_are_refused() {
        let (scene, sah, srdh, rays) = moved_city();
        let config = BakeConfig::default();
        let fewer = build_sah(&scene.triangles[1..], &config.srdh.sah).unwrap();
        let err = refit(&[&srdh, &fewer], &rays, None, &config).unwrap_err();
        assert!(matches!(err, RefitError::TriangleCount { index: 1, .. }), "{err}");
        let mut moved = scene.triangles.clone();
        moved[7].v[0][1] += 1.0;
        let other = build_sah(&moved, &config.srdh.sah).unwrap();
        let err = refit(&[&sah, &other], &rays, None, &config).unwrap_err();
        assert_eq!(err, RefitError::TrianglesDiffer { index: 1 });
        assert!(err.to_string().contains("other triangles"), "{err}");
        assert_eq!(refit(&[], &rays, None, &config).unwrap_err(), RefitError::NoInput);
        assert!(matches!(
            refit(&[&sah], &rays[..1], None, &config).unwrap_err(),
            RefitError::NoRays(_)
        ));
        // The same triangles in another tree's order are one scene.
        assert!(check_same_triangles(&[&sah, &srdh]).is_ok());
    }
}
