//! `srdh_core::MappedBvh` (feature `mmap`): a blob file mapped, validated
//! once and owned; its view is the file's tree, traced as brute force
//! answers, from several threads; refitted in place as the core refit
//! refits a copy, without writing the file; every kind of bad file is a
//! typed error naming the path.

use srdh_build::blob::{read_blob, write_blob};
use srdh_build::sah::SahConfig;
use srdh_core::blob::{BLOB_ALIGN, HEADER_LEN};
use srdh_core::refit::{refit_in_place, scratch_len, RefitError, RefitOptions};
use srdh_core::{BlobError, BvhView, MapError, MappedBvh, Ray};
use srdh_tests::{assert_agree, build, random_ray, random_soup, Rng};
use std::io::ErrorKind;
use std::path::Path;

/// A blob of `count` random triangles written by srdh-build into `dir`, and
/// its triangles.
fn write_soup(dir: &Path, count: usize) -> (std::path::PathBuf, Vec<srdh_core::Triangle>) {
    let mut rng = Rng::new(count as u64);
    let triangles = random_soup(&mut rng, count, 8.0);
    let path = dir.join("soup.srdh");
    write_blob(&path, &build(&triangles, &SahConfig::default())).unwrap();
    (path, triangles)
}

#[test]
fn a_mapped_blob_is_the_file_and_answers_as_brute_force() {
    let dir = tempfile::tempdir().unwrap();
    let (path, triangles) = write_soup(dir.path(), 600);
    let mapped = MappedBvh::open(&path).unwrap();
    let read = read_blob(&path).unwrap();
    assert_eq!(mapped.as_bytes(), read.as_slice());
    assert_eq!(mapped.as_bytes().as_ptr() as usize % BLOB_ALIGN, 0);
    let (view, copy) = (mapped.view(), BvhView::from_bytes(&read).unwrap());
    assert_eq!(view.nodes(), copy.nodes());
    assert_eq!(view.triangles(), copy.triangles());
    assert_eq!(view.wide_nodes(), copy.wide_nodes());
    assert_eq!(
        (view.depth(), view.wide_depth()),
        (copy.depth(), copy.wide_depth())
    );
    // The view points into the map, not at a copy of it.
    assert_eq!(
        view.wide_nodes().as_ptr() as usize,
        mapped.as_bytes().as_ptr() as usize + HEADER_LEN
    );
    let mut rng = Rng::new(3);
    let occluded = (0..400)
        .filter(|_| assert_agree(&mapped.view(), &triangles, &random_ray(&mut rng, &triangles, 8.0)))
        .count();
    assert!(occluded > 0 && occluded < 400, "{occluded} of 400 occluded");
}

#[test]
fn a_mapped_blob_moves_and_is_shared_between_threads() {
    let dir = tempfile::tempdir().unwrap();
    let (path, triangles) = write_soup(dir.path(), 300);
    // Moved into a box and out of this function's frame: the view's slices
    // follow the map, not the handle.
    let mapped = Box::new(MappedBvh::open(&path).unwrap());
    let engine = std::sync::Arc::new(*mapped);
    std::thread::scope(|s| {
        for seed in 0..2 {
            let (engine, triangles) = (&engine, &triangles);
            s.spawn(move || {
                let mut rng = Rng::new(seed);
                for _ in 0..200 {
                    assert_agree(&engine.view(), triangles, &random_ray(&mut rng, triangles, 8.0));
                }
            });
        }
    });
    // Replacing the file, as srdh's writers do (a rename), leaves the map
    // with the old file's bytes: still the same valid tree.
    let before = engine.as_bytes().to_vec();
    write_soup(dir.path(), 50);
    assert_eq!(engine.as_bytes(), before.as_slice());
    assert_eq!(MappedBvh::open(&path).unwrap().view().triangles().len(), 50);
}

/// `MappedBvh::refit_in_place` leaves the bytes `refit_in_place` leaves in
/// a copy, traces them, and writes nothing to the file; a failed refit
/// leaves the handle as it was.
#[test]
fn a_mapped_blob_refits_privately_as_the_core_refit_does() {
    let dir = tempfile::tempdir().unwrap();
    let (path, triangles) = write_soup(dir.path(), 500);
    let file = std::fs::read(&path).unwrap();
    let mut mapped = MappedBvh::open(&path).unwrap();
    let mut rng = Rng::new(9);
    let rays: Vec<Ray> = (0..300).map(|_| random_ray(&mut rng, &triangles, 8.0)).collect();
    let options = RefitOptions::default();
    let need = scratch_len(&mapped.view(), &rays);

    let mut short = vec![0u32; need - 1];
    assert_eq!(
        mapped.refit_in_place(&rays, &mut short, &options).unwrap_err(),
        RefitError::ScratchTooSmall {
            needed: need,
            given: need - 1
        }
    );
    assert!(mapped.as_bytes() == file.as_slice());

    let mut scratch = vec![0u32; need];
    let summary = mapped.refit_in_place(&rays, &mut scratch, &options).unwrap();
    let mut copy = read_blob(&path).unwrap();
    assert_eq!(
        refit_in_place(&mut copy, &rays, &mut scratch, &options).unwrap(),
        summary
    );
    assert!(mapped.as_bytes() == copy.as_slice());
    assert!(
        mapped.as_bytes() != file.as_slice(),
        "the refit changed nothing to test"
    );
    assert!(std::fs::read(&path).unwrap() == file);
    // The view is of the refitted pages, validated.
    assert_eq!(mapped.view().nodes(), BvhView::from_bytes(&copy).unwrap().nodes());
    assert_eq!(
        mapped.view().wide_nodes().as_ptr() as usize,
        mapped.as_bytes().as_ptr() as usize + HEADER_LEN
    );
    for ray in &rays {
        assert_agree(&mapped.view(), &triangles, ray);
    }
}

fn io_kind(err: &MapError, path: &Path) -> ErrorKind {
    let text = err.to_string();
    assert!(text.contains(&path.display().to_string()), "{text}");
    match err {
        MapError::Io { path: p, source } => {
            assert_eq!(p, path);
            source.kind()
        }
        other => panic!("expected an I/O error, got {other}"),
    }
}

fn invalid(err: &MapError, path: &Path) -> BlobError {
    let text = err.to_string();
    assert!(
        text.contains(&path.display().to_string()) && text.contains("not a valid srdh blob"),
        "{text}"
    );
    match err {
        MapError::Invalid { path: p, source } => {
            assert_eq!(p, path);
            assert_eq!(
                std::error::Error::source(err).unwrap().to_string(),
                source.to_string()
            );
            *source
        }
        other => panic!("expected an invalid blob, got {other}"),
    }
}

#[test]
fn bad_files_are_typed_errors_naming_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.srdh");
    assert_eq!(
        io_kind(&MappedBvh::open(&missing).unwrap_err(), &missing),
        ErrorKind::NotFound
    );
    let err = MappedBvh::open(dir.path()).unwrap_err();
    assert_eq!(io_kind(&err, dir.path()), ErrorKind::InvalidInput);
    assert!(err.to_string().contains("is a directory"), "{err}");
    #[cfg(unix)]
    {
        // A character device: refused before it is opened, as a FIFO is.
        let null = Path::new("/dev/null");
        let err = MappedBvh::open(null).unwrap_err();
        assert_eq!(io_kind(&err, null), ErrorKind::InvalidInput);
        assert!(err.to_string().contains("not a regular file"), "{err}");
    }

    let empty = dir.path().join("empty.srdh");
    std::fs::write(&empty, b"").unwrap();
    assert_eq!(
        invalid(&MappedBvh::open(&empty).unwrap_err(), &empty),
        BlobError::Truncated {
            needed: HEADER_LEN as u64,
            found: 0
        }
    );
    let (path, _) = write_soup(dir.path(), 40);
    let good = std::fs::read(&path).unwrap();
    let damaged = dir.path().join("damaged.srdh");
    let mut bytes = good.clone();
    let last = bytes.len() - 1;
    bytes[last] ^= 1;
    std::fs::write(&damaged, &bytes).unwrap();
    assert!(matches!(
        invalid(&MappedBvh::open(&damaged).unwrap_err(), &damaged),
        BlobError::ChecksumMismatch { .. }
    ));
    std::fs::write(&damaged, &good[..good.len() - 4]).unwrap();
    assert!(matches!(
        invalid(&MappedBvh::open(&damaged).unwrap_err(), &damaged),
        BlobError::Truncated { .. }
    ));
    // The handle's Debug is a summary, not the arrays.
    let debug = format!("{:?}", MappedBvh::open(&path).unwrap());
    assert!(
        debug.starts_with("MappedBvh") && debug.contains("triangles: 40"),
        "{debug}"
    );
}
