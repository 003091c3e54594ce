//! The SRDH build's unit tests: tops, exponents, estimates, kernel axes,
//! the look-ahead, leaf order and the refusals.

use super::*;
use crate::kernels::tests::scene;
use crate::sah::SahConfig;
use srdh_core::occluded_counted;

/// [`scene`], its SAH tree and the rays' hits in it.
fn traced_scene(seed: u64, n: usize, rays: usize) -> (Vec<Triangle>, Vec<Ray>, Bvh, AllHits) {
    let (triangles, rays) = scene(seed, n, rays);
    let sah = crate::sah::build_sah(&triangles, &SahConfig::default()).unwrap();
    let hits = AllHits::trace(&sah, &rays);
    (triangles, rays, sah, hits)
}

/// Box and triangle tests the traversal makes for `rays`.
fn traced_cost(bvh: &Bvh, rays: &[Ray]) -> f64 {
    rays.iter()
        .map(|r| {
            let (_, s) = occluded_counted(&bvh.view(), r);
            (s.nodes + s.triangles) as f64
        })
        .sum()
}

#[test]
fn each_top_is_priced_by_what_its_rays_pay_and_the_cheapest_is_kept() {
    let (triangles, rays, sah_tree, hits) = traced_scene(3, 3000, 700);
    let build = |exponents: &[f64]| {
        let config = SrdhConfig {
            hit_exponents: HitExponents::new(exponents).unwrap(),
            ..SrdhConfig::default()
        };
        build_srdh_reported(&triangles, &sah_tree, &rays, &hits, &config).unwrap()
    };
    let exponents = [0.5, 0.9, 1.0];
    let singles: Vec<(Bvh, TopChoice)> = exponents.iter().map(|&e| build(&[e])).collect();
    // The accounting is exact: a top's training cost is what the rays
    // pay in the finished tree (under the build's kernels).
    for (bvh, choice) in &singles {
        assert_eq!(choice.shaped, [(choice.kept, traced_cost(bvh, &rays))]);
    }
    let costs: Vec<f64> = singles.iter().map(|(_, c)| c.shaped[0].1).collect();
    assert!(
        costs.iter().any(|&c| c != costs[0]),
        "the exponents must build different trees for this test to mean anything"
    );
    let (bvh, choice) = build(&exponents);
    let shaped: Vec<(f64, f64)> = choice.shaped.iter().map(|(v, c)| (v.hit_exponent, *c)).collect();
    assert_eq!(
        shaped,
        exponents
            .iter()
            .copied()
            .zip(costs.iter().copied())
            .collect::<Vec<_>>()
    );
    let best = (0..costs.len()).fold(0, |b, i| if costs[i] < costs[b] { i } else { b });
    assert_eq!(choice.kept.hit_exponent, exponents[best]);
    assert!(
        bvh.nodes() == singles[best].0.nodes(),
        "the kept tree is that exponent's own"
    );
    assert_eq!(bvh.source_index(), singles[best].0.source_index());
}

#[test]
fn both_kernel_axes_keep_the_cheaper_of_two_tops_that_differ() {
    let (triangles, rays, sah_tree, hits) = traced_scene(5, 2000, 600);
    let build = |kernel_axes: KernelAxes| {
        let config = SrdhConfig {
            hit_exponents: HitExponents::new(&[0.9]).unwrap(),
            kernel_axes,
            ..SrdhConfig::default()
        };
        build_srdh_reported(&triangles, &sah_tree, &rays, &hits, &config).unwrap()
    };
    let (split, split_choice) = build(KernelAxes::Split);
    let (any, any_choice) = build(KernelAxes::Any);
    let (both, both_choice) = build(KernelAxes::Both);
    let split_cost = traced_cost(&split, &rays);
    let any_cost = traced_cost(&any, &rays);
    let costs = |choice: &TopChoice| -> Vec<(bool, f64)> {
        choice.shaped.iter().map(|(v, c)| (v.any_axis, *c)).collect()
    };
    assert_eq!(costs(&split_choice), [(false, split_cost)]);
    assert_eq!(costs(&any_choice), [(true, any_cost)]);
    assert_eq!(costs(&both_choice), [(false, split_cost), (true, any_cost)]);
    assert!(!split_choice.chose_between_axes() && both_choice.chose_between_axes());
    assert_ne!(
        split_cost, any_cost,
        "the two must differ for this test to mean anything"
    );
    let (kept, kept_any) = if any_cost < split_cost {
        (&any, true)
    } else {
        (&split, false)
    };
    assert_eq!(both_choice.kept.any_axis, kept_any);
    assert!(both.nodes() == kept.nodes() && both.source_index() == kept.source_index());
    for bvh in [&split, &any, &both] {
        for r in &rays {
            assert_eq!(
                srdh_core::occluded(&bvh.view(), r),
                srdh_core::occluded(&sah_tree.view(), r),
                "every tree answers alike"
            );
        }
    }
}

/// The training rays' cost on the kept top, the least of those shaped.
fn kept_cost(choice: &TopChoice) -> f64 {
    let kept = choice.cost_of(choice.kept).expect("the kept top was shaped");
    assert_eq!(
        kept,
        choice
            .shaped
            .iter()
            .map(|&(_, c)| c)
            .fold(f64::INFINITY, f64::min)
    );
    kept
}

#[test]
fn both_estimates_shape_second_tops_and_keep_the_cheapest() {
    let (triangles, rays, sah_tree, hits) = traced_scene(8, 3000, 600);
    // Without two-level levels no top is shaped by it, and asking for
    // both estimates then is a conflict.
    let build = |two_level_levels: usize| {
        let config = SrdhConfig {
            two_level_levels,
            two_level_tops: TwoLevelTops::Both,
            ..SrdhConfig::default()
        };
        if two_level_levels == 0 {
            let err = build_srdh_reported(&triangles, &sah_tree, &rays, &hits, &config).unwrap_err();
            assert!(
                matches!(
                    err,
                    BuildError::Conflict(ConfigConflict::TwoLevelTopsWithoutLevels(_))
                ),
                "{err}"
            );
            let config = SrdhConfig {
                two_level_tops: TwoLevelTops::BelowOne,
                ..config
            };
            return build_srdh_reported(&triangles, &sah_tree, &rays, &hits, &config).unwrap();
        }
        build_srdh_reported(&triangles, &sah_tree, &rays, &hits, &config).unwrap()
    };
    let (one, one_choice) = build(0);
    let (two, choice) = build(3);
    assert!(!one_choice.chose_between_estimates() && choice.chose_between_estimates());
    // The one-level tops are shaped as without the two-level estimate.
    let one_level: Vec<_> = choice
        .shaped
        .iter()
        .filter(|(v, _)| !v.two_level)
        .copied()
        .collect();
    assert_eq!(one_level, one_choice.shaped);
    assert_eq!(
        kept_cost(&choice),
        traced_cost(&two, &rays),
        "the kept top's cost is what its rays pay"
    );
    let two_level = choice.shaped.iter().filter(|(v, _)| v.two_level);
    assert!(
        two_level.zip(&one_level).all(|((_, two), (_, one))| two != one),
        "the two-level estimate must choose differently here"
    );
    assert_eq!(one.nodes() == two.nodes(), !choice.kept.two_level);
    for r in &rays {
        assert_eq!(
            srdh_core::occluded(&two.view(), r),
            srdh_core::occluded(&sah_tree.view(), r)
        );
    }
}

/// By default the paper's top (exponent 1, one-level estimate) and a
/// two-level top per exponent below 1 are shaped, each as it would be
/// alone, and the cheapest kept.
#[test]
fn the_paper_top_and_two_level_tops_below_exponent_one_compete() {
    let (triangles, rays, sah_tree, hits) = traced_scene(8, 3000, 600);
    let build = |exponents: &[f64], two_level_tops: TwoLevelTops| {
        let config = SrdhConfig {
            hit_exponents: HitExponents::new(exponents).unwrap(),
            two_level_tops,
            ..SrdhConfig::default()
        };
        build_srdh_reported(&triangles, &sah_tree, &rays, &hits, &config).unwrap()
    };
    let (bvh, choice) = build(&[0.5, 0.9, 1.0], TwoLevelTops::BelowOne);
    let shaped: Vec<(f64, bool)> = choice
        .shaped
        .iter()
        .map(|(v, _)| (v.hit_exponent, v.two_level))
        .collect();
    assert_eq!(shaped, [(0.5, true), (0.9, true), (1.0, false)]);
    assert_eq!(kept_cost(&choice), traced_cost(&bvh, &rays));
    let (_, paper) = build(&[1.0], TwoLevelTops::BelowOne);
    let (_, forced) = build(&[0.9], TwoLevelTops::All);
    assert_eq!(choice.cost_of(paper.kept), Some(paper.shaped[0].1));
    assert_eq!(choice.cost_of(forced.kept), Some(forced.shaped[0].1));
}

#[test]
fn rays_into_one_octant_shape_one_top_whatever_the_kernel_axes() {
    let (triangles, mut rays) = scene(6, 800, 300);
    for r in &mut rays {
        r.dir = r.dir.map(f32::abs);
    }
    let sah_tree = crate::sah::build_sah(&triangles, &SahConfig::default()).unwrap();
    let hits = AllHits::trace(&sah_tree, &rays);
    let build = |kernel_axes: KernelAxes| {
        let config = SrdhConfig {
            kernel_axes,
            ..SrdhConfig::default()
        };
        build_srdh_reported(&triangles, &sah_tree, &rays, &hits, &config).unwrap()
    };
    let (split, _) = build(KernelAxes::Split);
    for axes in [KernelAxes::Any, KernelAxes::Both] {
        let (bvh, choice) = build(axes);
        assert!(!choice.kept.any_axis && !choice.chose_between_axes(), "{axes:?}");
        assert!(bvh.nodes() == split.nodes(), "{axes:?}: the same tree");
    }
}

/// Building out the cheapest candidates and keeping the subtree its rays
/// find cheapest can only lower the training cost: the plain greedy
/// subtree is among them, and above such nodes the splits are the
/// greedy build's. It must also lower it somewhere, or nothing was
/// tested.
#[test]
fn looking_ahead_never_costs_the_training_rays_more() {
    let mut lowered = 0;
    for seed in 0..12 {
        let (triangles, rays, sah_tree, hits) = traced_scene(seed, 24 + 4 * seed as usize, 300);
        let cost = |candidates: usize| {
            // The two-level estimate steps aside where the look-ahead
            // applies, but not where it does not (one candidate).
            let config = SrdhConfig {
                look_ahead: LookAhead {
                    candidates,
                    ..LookAhead::DEFAULT
                },
                two_level_levels: 0,
                ..SrdhConfig::default()
            };
            let (bvh, choice) = build_srdh_reported(&triangles, &sah_tree, &rays, &hits, &config).unwrap();
            let best = kept_cost(&choice);
            assert_eq!(best, traced_cost(&bvh, &rays), "seed {seed}: the kept top's cost");
            best
        };
        let greedy = cost(1);
        for candidates in [2, 8] {
            let looked = cost(candidates);
            assert!(
                looked <= greedy,
                "seed {seed}, {candidates} candidates: {looked} > greedy {greedy}"
            );
            lowered += usize::from(looked < greedy);
        }
    }
    assert!(
        lowered >= 4,
        "look-ahead lowered the training cost {lowered} times"
    );
}

/// Hits traced through another scene's tree are refused, not read.
#[test]
fn hits_of_another_scene_are_refused() {
    let (triangles, rays, sah_tree, _) = traced_scene(1, 40, 30);
    let (others, _) = scene(2, 50, 0);
    let other_tree = crate::sah::build_sah(&others, &SahConfig::default()).unwrap();
    let hits = AllHits::trace(&other_tree, &rays);
    match build_srdh(&triangles, &sah_tree, &rays, &hits, &SrdhConfig::default()) {
        Err(BuildError::HitsOfOtherScene {
            traced: 50,
            triangles: 40,
        }) => {}
        other => panic!("hits of 50 triangles for a scene of 40 were taken: {other:?}"),
    }
}

#[test]
fn look_ahead_settings_out_of_range_are_refused() {
    let (triangles, rays, sah_tree, hits) = traced_scene(1, 20, 40);
    let refusal = |look_ahead: LookAhead| {
        let config = SrdhConfig {
            look_ahead,
            ..SrdhConfig::default()
        };
        match build_srdh(&triangles, &sah_tree, &rays, &hits, &config) {
            Err(BuildError::InvalidConfig(why)) => why,
            other => panic!("{look_ahead:?} was not refused: {other:?}"),
        }
    };
    let with = |candidates, min_ray_share| LookAhead {
        candidates,
        min_ray_share,
        ..LookAhead::DEFAULT
    };
    assert_eq!(refusal(with(0, 0.25)), ConfigError::LookAheadCandidates(0));
    for share in [-0.1, 1.5, f64::NAN] {
        assert!(matches!(
            refusal(with(8, share)),
            ConfigError::LookAheadMinRayShare(s) if s.to_bits() == share.to_bits()
        ));
    }
    for share in [0.0, 1.0] {
        assert!(build_srdh(
            &triangles,
            &sah_tree,
            &rays,
            &hits,
            &SrdhConfig {
                look_ahead: with(8, share),
                ..SrdhConfig::default()
            }
        )
        .is_ok());
    }
}

/// A leaf the rays shape puts its hit triangle first, then the ones no
/// ray hits largest first (as `Bvh::order_leaves_by_hits` does).
#[test]
fn shaped_leaves_order_triangles_by_hits_then_area() {
    let (triangles, rays) = crate::tree::tests::stacked_triangles();
    let sah = SahConfig {
        max_leaf_size: 4,
        traversal_cost: 100.0,
        ..SahConfig::default()
    };
    let sah_tree = crate::sah::build_sah(&triangles, &sah).unwrap();
    let hits = AllHits::trace(&sah_tree, &rays);
    let config = SrdhConfig {
        sah,
        ..SrdhConfig::default()
    };
    let bvh = build_srdh(&triangles, &sah_tree, &rays, &hits, &config).unwrap();
    assert_eq!(bvh.nodes().len(), 1, "one leaf");
    assert_eq!(bvh.source_index(), [3, 1, 2, 0]);
}

#[test]
fn hit_exponents_take_one_to_four_values() {
    assert!(HitExponents::new(&[]).is_none());
    assert!(HitExponents::new(&[0.5; 5]).is_none());
    let four = HitExponents::new(&[0.6, 0.7, 0.8, 1.0]).unwrap();
    assert_eq!(four.as_slice(), &[0.6, 0.7, 0.8, 1.0]);
    assert_eq!(four.to_string(), "0.6,0.7,0.8,1");
    assert_eq!(HitExponents::DEFAULT.as_slice(), &[0.9, 1.0]);
}
