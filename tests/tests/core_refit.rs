//! srdh-core's run-time refit against the library's: a blob refitted in
//! place from new rays (`srdh_core::refit::refit_in_place`) is byte for byte
//! the blob srdh-build's refit writes for the same rays keeping the wide
//! shape (`refit_tree_with(.., RefitWide::Keep)`), and has the binary tree,
//! triangles and ids of its default refit (`refit_tree`, what `srdh refit`
//! runs per input, which also reopens the wide nodes), on procedural scenes
//! baked every way, moved setups, hostile rays, both kernel sets, trees of
//! one leaf and leaves too big for one wide slot; and on a shared scene when
//! `../shared` is present.

use srdh_build::bake::{bake, BakeConfig, Method};
use srdh_build::blob::{encode_blob, BlobBytes};
use srdh_build::raygen::shadow_rays;
use srdh_build::refit::{core_options, cost_per_ray, refit_tree, refit_tree_with, RefitWide};
use srdh_build::sah::SahConfig;
use srdh_build::scene::Scene;
use srdh_build::srdh::KernelSet;
use srdh_build::tree::Bvh;
use srdh_core::refit::{refit_in_place, scratch_len, RefitError, RefitKernels, RefitOptions};
use srdh_core::{occluded, occluded_brute_force, BvhView, Ray};
use srdh_eval::moves::cases;
use srdh_eval::procedural::city;
use srdh_tests::{random_ray, Rng};

/// The library's refit of `blob` on `rays`, keeping the wide shape:
/// loaded, refitted, encoded; and its default refit's tree.
fn library_refit(
    blob: &[u8],
    rays: &[Ray],
    config: &BakeConfig,
) -> (BlobBytes, Option<srdh_core::Kernel>, Bvh) {
    let view = BvhView::from_bytes(blob).unwrap();
    let bvh = Bvh::from_view(&view).unwrap();
    let (refitted, kept) = refit_tree_with(&bvh, rays, config, RefitWide::Keep);
    let (reopened, also_kept) = refit_tree(&bvh, rays, config);
    assert_eq!(kept, also_kept);
    (encode_blob(refitted.view()).unwrap(), kept, reopened)
}

/// The core's refit of a copy of `blob` on `rays`, with exactly the scratch
/// it asks for.
fn core_refit(
    blob: &[u8],
    rays: &[Ray],
    options: &RefitOptions,
) -> (BlobBytes, srdh_core::refit::RefitSummary) {
    let mut bytes = BlobBytes::new();
    bytes.extend_from_slice(blob);
    let needed = scratch_len(&BvhView::from_bytes(&bytes).unwrap(), rays);
    let mut scratch = vec![0u32; needed];
    let summary = refit_in_place(&mut bytes, rays, &mut scratch, options).unwrap();
    (bytes, summary)
}

/// Refit `blob` both ways and check they agree to the byte, that the blob
/// stays valid with the same answers, and that the summary's counts are the
/// library's. Returns the kept fixed order and whether the blob changed.
fn same_bits(
    blob: &[u8],
    rays: &[Ray],
    config: &BakeConfig,
    label: &str,
) -> (Option<srdh_core::Kernel>, bool) {
    let options = core_options(config).expect("unit costs");
    let (library, kept, reopened) = library_refit(blob, rays, config);
    let (core, summary) = core_refit(blob, rays, &options);
    assert_eq!(summary.kept_fixed, kept, "{label}: kept order");
    if core[..] != library[..] {
        let first = core.iter().zip(library.iter()).position(|(a, b)| a != b);
        panic!(
            "{label}: the core's blob differs from the library's ({} and {} bytes, first difference at byte {first:?})",
            core.len(),
            library.len()
        );
    }
    let view = BvhView::from_bytes(&core).expect("the refitted blob validates");
    // The default refit differs in its wide nodes alone.
    let default = reopened.view();
    assert!(view.nodes() == default.nodes(), "{label}: nodes");
    assert!(view.triangles() == default.triangles(), "{label}: triangles");
    assert_eq!(view.ids(), default.ids(), "{label}: ids");
    let tree = Bvh::from_view(&view).unwrap();
    assert_eq!(
        (cost_per_ray(&tree, rays) * rays.len() as f64).round(),
        summary.tests() as f64,
        "{label}"
    );
    let before = BvhView::from_bytes(blob).unwrap();
    for ray in rays.iter().step_by(7) {
        assert_eq!(occluded(&view, ray), occluded(&before, ray), "{label}: {ray:?}");
    }
    (kept, core[..] != *blob)
}

/// A baked city and the rays of a few of its moved setups at 12×12.
fn city_and_moves(
    triangles: usize,
    seed: u64,
    config: &BakeConfig,
) -> (Scene, BlobBytes, Vec<(String, Vec<Ray>)>) {
    let scene = city(triangles, seed);
    let bvh = bake(&scene, config).unwrap();
    let blob = encode_blob(bvh.view()).unwrap();
    let sah = srdh_build::sah::build_sah(&scene.triangles, &SahConfig::default()).unwrap();
    let moved = cases(&scene)
        .into_iter()
        .filter(|c| {
            [
                "unchanged",
                "turn 90°",
                "walk 50%",
                "light 1 moved 20%",
                "light added",
            ]
            .contains(&c.name.as_str())
        })
        .map(|c| {
            let rays = shadow_rays(&c.scene, &sah.view(), 12, 3);
            (c.name, rays)
        })
        // A camera turned to the sky sees no surface to shadow.
        .filter(|(_, rays)| rays.len() > 50)
        .collect();
    (scene, blob, moved)
}

/// A loaded blob keeps its wide shape: written again, it is the same blob.
#[test]
fn a_loaded_blob_is_written_back_byte_for_byte() {
    for method in [Method::Sah, Method::Ordered, Method::Srdh] {
        let config = BakeConfig {
            method,
            train_res: 8,
            ..BakeConfig::default()
        };
        let scene = city(3000, 4);
        let blob = encode_blob(bake(&scene, &config).unwrap().view()).unwrap();
        let view = BvhView::from_bytes(&blob).unwrap();
        let again = encode_blob(Bvh::from_view(&view).unwrap().view()).unwrap();
        assert!(again[..] == blob[..], "{method:?}");
    }
}

#[test]
fn the_core_refit_writes_the_librarys_bits_on_moved_setups() {
    let (mut kept_fixed, mut changed, mut cases_run) = (0, 0, 0);
    for (seed, method) in [(1, Method::Srdh), (2, Method::Ordered), (3, Method::Sah)] {
        let bake_config = BakeConfig {
            method,
            train_res: 8,
            ..BakeConfig::default()
        };
        let (_, blob, moved) = city_and_moves(4000, seed, &bake_config);
        assert!(moved.len() >= 4, "{} setups", moved.len());
        for (name, rays) in &moved {
            let label = format!("{method:?} city {seed}, {name}");
            let (kept, change) = same_bits(&blob, rays, &BakeConfig::default(), &label);
            kept_fixed += usize::from(kept.is_some());
            changed += usize::from(change);
            cases_run += 1;
        }
    }
    // Mostly the re-choice itself wins.
    assert!(
        kept_fixed < cases_run / 2,
        "{kept_fixed} of {cases_run} kept a fixed order"
    );
    assert_eq!(changed, cases_run, "every refit changed its blob");
}

#[test]
fn the_core_refit_writes_the_librarys_bits_with_every_option() {
    let (_, blob, moved) = city_and_moves(
        2500,
        7,
        &BakeConfig {
            train_res: 8,
            ..BakeConfig::default()
        },
    );
    let rays = &moved[1].1;
    for (kernels, passes) in [
        (KernelSet::Lr, 2),
        (KernelSet::All, 0),
        (KernelSet::All, 1),
        (KernelSet::All, 3),
        (KernelSet::Lr, 1),
    ] {
        let config = BakeConfig {
            kernel_passes: passes,
            ..BakeConfig::default().with_kernels(kernels)
        };
        let options = core_options(&config).unwrap();
        assert_eq!(options.passes, passes as u32);
        assert_eq!(
            options.kernels == RefitKernels::LeftRight,
            kernels == KernelSet::Lr
        );
        same_bits(&blob, rays, &config, &format!("{kernels:?}, {passes} passes"));
    }
    // Other costs than one a test are the library's alone.
    let mut priced = BakeConfig::default();
    priced.srdh.sah.traversal_cost = 2.0;
    assert_eq!(core_options(&priced), None);
}

/// Rays that hit nothing, rays that are not rays, and a few random ones:
/// the same bits, and the kernels no ray tells apart go front-to-back.
#[test]
fn the_core_refit_writes_the_librarys_bits_on_hostile_rays() {
    let (scene, blob, _) = city_and_moves(
        2000,
        9,
        &BakeConfig {
            train_res: 8,
            ..BakeConfig::default()
        },
    );
    let mut rng = Rng::new(5);
    let random: Vec<Ray> = (0..300)
        .map(|_| random_ray(&mut rng, &scene.triangles, 200.0))
        .collect();
    let nan = f32::NAN;
    let hostile = [
        Ray::new([nan, 0.0, 0.0], [1.0, 0.0, 0.0], 0.0, 1.0),
        Ray::new([0.0; 3], [0.0; 3], 0.0, 1.0),
        Ray::new([0.0; 3], [1.0, 1.0, 1.0], 2.0, 1.0),
        Ray::new([0.0; 3], [f32::INFINITY, 1.0, 1.0], 0.0, 1.0),
        Ray::new([1e30, 1e30, 1e30], [1.0, 0.0, -0.0], 0.0, f32::INFINITY),
        Ray::new([0.0; 3], [-0.0, -1.0, 1e-40], f32::NEG_INFINITY, f32::INFINITY),
    ];
    let mixed: Vec<Ray> = random.iter().copied().chain(hostile.iter().copied()).collect();
    for (name, rays) in [
        ("no rays", &[][..]),
        ("hostile", &hostile[..]),
        ("random", &random[..]),
        ("mixed", &mixed[..]),
    ] {
        same_bits(&blob, rays, &BakeConfig::default(), name);
    }
    // Every ray's answer stays brute force's.
    let (refitted, _) = core_refit(&blob, &mixed, &RefitOptions::default());
    let view = BvhView::from_bytes(&refitted).unwrap();
    for ray in &mixed {
        assert_eq!(
            occluded(&view, ray),
            occluded_brute_force(&scene.triangles, ray),
            "{ray:?}"
        );
    }
}

/// Leaves too big for one wide slot are chunked with tight boxes: the
/// re-ordered chunks are boxed again as the library's collapse boxes them.
#[test]
fn chunks_of_big_leaves_are_boxed_again() {
    let scene = city(3000, 2);
    let config = BakeConfig {
        method: Method::Ordered,
        train_res: 8,
        srdh: srdh_build::srdh::SrdhConfig {
            sah: SahConfig {
                max_leaf_size: 2000,
                traversal_cost: 400.0,
                ..SahConfig::default()
            },
            ..srdh_build::srdh::SrdhConfig::default()
        },
        ..BakeConfig::default()
    };
    let bvh = bake(&scene, &config).unwrap();
    let largest = bvh.nodes().iter().map(|n| n.triangle_count()).max().unwrap();
    assert!(largest > 4 * 63, "the largest leaf holds {largest} triangles");
    let chunks = bvh
        .wide_nodes()
        .iter()
        .filter(|w| bvh.nodes()[w.binary as usize].is_leaf())
        .count();
    assert!(chunks > 10, "{chunks} nodes of chunks");
    let blob = encode_blob(bvh.view()).unwrap();
    let (_, _, moved) = city_and_moves(
        3000,
        2,
        &BakeConfig {
            method: Method::Sah,
            ..BakeConfig::default()
        },
    );
    for (name, rays) in &moved {
        same_bits(
            &blob,
            rays,
            &BakeConfig::default(),
            &format!("big leaves, {name}"),
        );
    }
}

/// Trees of one leaf (small, or chunked), of one triangle, and empty.
#[test]
fn trees_of_one_leaf_and_empty_trees() {
    let scene = city(120, 5);
    let mut rng = Rng::new(8);
    let rays: Vec<Ray> = (0..200)
        .map(|_| random_ray(&mut rng, &scene.triangles, 60.0))
        .collect();
    let one_leaf = |triangles: &[srdh_core::Triangle]| {
        let config = SahConfig {
            max_leaf_size: 1000,
            traversal_cost: 1e6,
            ..SahConfig::default()
        };
        let bvh = srdh_build::sah::build_sah(triangles, &config).unwrap();
        assert!(bvh.nodes().len() <= 1, "{} nodes", bvh.nodes().len());
        encode_blob(bvh.view()).unwrap()
    };
    for n in [0, 1, 5, 63, 64, 120] {
        let blob = one_leaf(&scene.triangles[..n]);
        same_bits(&blob, &rays, &BakeConfig::default(), &format!("one leaf of {n}"));
    }
}

/// Too little scratch, too many rays or a corrupt blob: a typed error, and
/// the blob as it was.
#[test]
fn errors_leave_the_blob_unchanged() {
    let (_, blob, moved) = city_and_moves(
        1500,
        3,
        &BakeConfig {
            train_res: 8,
            ..BakeConfig::default()
        },
    );
    let rays = &moved[0].1;
    let mut bytes = BlobBytes::new();
    bytes.extend_from_slice(&blob);
    let needed = scratch_len(&BvhView::from_bytes(&bytes).unwrap(), rays);
    for short in [0, 1, needed / 2, needed - 1] {
        let mut scratch = vec![0u32; short];
        let err = refit_in_place(&mut bytes, rays, &mut scratch, &RefitOptions::default()).unwrap_err();
        assert_eq!(err, RefitError::ScratchTooSmall { needed, given: short });
        assert!(err.to_string().contains(&needed.to_string()), "{err}");
        assert!(bytes[..] == blob[..]);
    }
    let mut scratch = vec![0u32; needed];
    refit_in_place(&mut bytes, rays, &mut scratch, &RefitOptions::default()).unwrap();
    assert!(bytes[..] != blob[..], "the refit changed something");
    // A corrupt blob is refused as from_bytes refuses it.
    let mut corrupt = BlobBytes::new();
    corrupt.extend_from_slice(&blob);
    let last = corrupt.len() - 1;
    corrupt[last] ^= 1;
    let copy = corrupt.clone();
    let err = refit_in_place(&mut corrupt, rays, &mut scratch, &RefitOptions::default()).unwrap_err();
    assert!(
        matches!(
            err,
            RefitError::Blob(srdh_core::BlobError::ChecksumMismatch { .. })
        ),
        "{err}"
    );
    assert!(corrupt[..] == copy[..]);
}

/// A shared scene's default bake, refitted for a turned camera and a moved
/// light at 16×16.
#[test]
fn the_core_refit_writes_the_librarys_bits_on_a_shared_scene() {
    let Some(shared) = srdh_tests::shared_dir("the shared-scene core refit") else {
        return;
    };
    let scene = Scene::load(shared.join("scenes/sponza/scene.toml")).unwrap();
    let config = BakeConfig {
        train_res: 8,
        ..BakeConfig::default()
    };
    let bvh = bake(&scene, &config).unwrap();
    let blob = encode_blob(bvh.view()).unwrap();
    for case in cases(&scene)
        .into_iter()
        .filter(|c| ["turn 90°", "light 1 moved 20%"].contains(&c.name.as_str()))
    {
        let rays = shadow_rays(&case.scene, &bvh.view(), 16, 1);
        same_bits(
            &blob,
            &rays,
            &BakeConfig::default(),
            &format!("sponza, {}", case.name),
        );
    }
}
