//! A blob compiled into the program with `srdh_core::include_blob!`, as
//! firmware embeds one: `build.rs` bakes a small city into `OUT_DIR` with
//! srdh-build, and this binary carries it in a `static`.

#[path = "../embedded_scene.rs"]
mod embedded_scene;
use embedded_scene::embedded_blob_name;
use srdh_build::blob::{encode_blob, BlobBytes};
use srdh_build::raygen::shadow_rays;
use srdh_core::blob::BLOB_ALIGN;
use srdh_core::{BlobError, BvhView};
use srdh_tests::{assert_agree, random_ray, Rng};

static CITY: &[u8] = srdh_core::include_blob!(concat!(env!("OUT_DIR"), "/", embedded_blob_name!()));

#[test]
fn the_embedded_blob_is_aligned_and_validates() {
    assert_eq!(CITY.as_ptr() as usize % BLOB_ALIGN, 0);
    let view = BvhView::from_bytes(CITY).unwrap();
    assert_eq!(view.triangles().len(), 1500);
    assert!(!view.wide_nodes().is_empty());
    // The same bytes one byte past an aligned start: what `include_bytes!`
    // may give, and why the macro exists.
    let mut shifted = BlobBytes::with_capacity(CITY.len() + 1);
    shifted.push(0);
    shifted.extend_from_slice(CITY);
    assert_eq!(
        BvhView::from_bytes(&shifted[1..]).unwrap_err(),
        BlobError::Misaligned {
            required: BLOB_ALIGN,
            offset: 1
        }
    );
}

#[test]
fn the_embedded_blob_is_its_scene_baked_now() {
    let bvh = embedded_scene::baked(&embedded_scene::scene()).unwrap();
    assert!(encode_blob(bvh.view()).unwrap().as_slice() == CITY);
}

#[test]
fn the_embedded_blob_answers_as_brute_force_over_the_scene() {
    let scene = embedded_scene::scene();
    let view = BvhView::from_bytes(CITY).unwrap();
    let mut rays = shadow_rays(&scene, &view, 24, 1);
    let mut rng = Rng::new(27);
    rays.extend((0..500).map(|_| random_ray(&mut rng, &scene.triangles, 100.0)));
    let occluded_count = rays
        .iter()
        .filter(|ray| assert_agree(&view, &scene.triangles, ray))
        .count();
    // Both answers occur, so agreement says something.
    assert!(
        occluded_count > 0 && occluded_count < rays.len(),
        "{occluded_count} of {}",
        rays.len()
    );
}
