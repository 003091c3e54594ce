//! The C API from a C program (`tests/c/trace.c`, built with the system
//! `cc` and linked with this crate's `cdylib`): it opens blobs baked here,
//! traces `*.rays` files one ray at a time and in batches, with and without
//! a filter callback, bakes a mesh from arrays, and checks the documented
//! errors. Its answers must be exactly the Rust API's, and brute force's.
//! Skipped, saying so, when there is no `cc`.

use srdh_build::bake::{bake_timed, bake_with_rays, BakeConfig};
use srdh_build::blob::{read_blob, write_blob};
use srdh_build::rayfile::{read_occ, read_rays, write_rays};
use srdh_build::raygen::shadow_rays;
use srdh_build::scene::Scene;
use srdh_core::{occluded_batch, occluded_brute_force, occluded_filtered, BvhView, Ray, Triangle};
use srdh_eval::procedural::city;
use std::path::{Path, PathBuf};
use std::process::Command;

/// `trace.c`'s half mask: a primitive id's hashed bit.
fn kept(primitive: u32) -> bool {
    (primitive.wrapping_mul(0x9E37_79B1) >> 16) & 1 == 0
}

/// The directory holding `libsrdh_capi.so`, built beside this test.
fn library_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test's own path");
    let deps = exe.parent().expect("the test's directory").to_path_buf();
    let name = format!(
        "{}srdh_capi{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    [deps.clone(), deps.join("..")]
        .into_iter()
        .find(|dir| dir.join(&name).is_file())
        .unwrap_or_else(|| panic!("{name} is not beside {}", exe.display()))
}

/// `trace.c`, compiled and linked; `None` (the test says why) without `cc`.
fn compile(dir: &Path) -> Option<PathBuf> {
    if Command::new("cc").arg("--version").output().is_err() {
        eprintln!("skipping the C API tests: there is no `cc` on the PATH");
        return None;
    }
    let manifest = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let lib = library_dir();
    let exe = dir.join("trace");
    let output = Command::new("cc")
        .args(["-std=c99", "-Wall", "-Wextra", "-Werror", "-O1", "-o"])
        .arg(&exe)
        .arg(manifest.join("tests/c/trace.c"))
        .arg("-I")
        .arg(manifest.join("include"))
        .arg("-L")
        .arg(&lib)
        .arg(format!("-Wl,-rpath,{}", lib.display()))
        .arg("-lsrdh_capi")
        .output()
        .expect("cc runs");
    assert!(
        output.status.success(),
        "cc failed:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    Some(exe)
}

/// Run the C program; its output on success, a panic with it otherwise.
fn run(exe: &Path, args: &[&Path]) -> String {
    let output = Command::new(exe).args(args).output().expect("the C program runs");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(
        output.status.success(),
        "{} {args:?} failed: {text}",
        exe.display()
    );
    text
}

/// The Rust API's answers for `rays` through `view`, unfiltered and with
/// the half mask.
fn rust_answers(view: &BvhView<'_>, rays: &[Ray]) -> (Vec<bool>, Vec<bool>) {
    let mut plain = vec![false; rays.len()];
    occluded_batch(view, rays, &mut plain).unwrap();
    let filtered = rays
        .iter()
        .map(|ray| occluded_filtered(view, ray, |hit| kept(hit.primitive)))
        .collect();
    (plain, filtered)
}

/// An indexed mesh file of `trace.c`'s format from a triangle soup (three
/// vertices per triangle, shared where they repeat, so that indices are
/// exercised).
fn write_mesh(path: &Path, triangles: &[Triangle]) {
    let mut vertices: Vec<[f32; 3]> = Vec::new();
    let mut index_of = std::collections::HashMap::new();
    let mut indices = Vec::new();
    for t in triangles {
        for v in t.v {
            let key = v.map(f32::to_bits);
            let i = *index_of.entry(key).or_insert_with(|| {
                vertices.push(v);
                vertices.len() as u32 - 1
            });
            indices.push(i);
        }
    }
    let mut bytes = Vec::new();
    bytes.extend((vertices.len() as u32).to_le_bytes());
    bytes.extend((triangles.len() as u32).to_le_bytes());
    bytes.extend(vertices.iter().flatten().flat_map(|x| x.to_le_bytes()));
    bytes.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn a_c_program_answers_as_the_rust_api_and_brute_force() {
    let dir = tempfile::tempdir().unwrap();
    let Some(exe) = compile(dir.path()) else {
        return;
    };
    let (answers, filtered) = (dir.path().join("answers.occ"), dir.path().join("filtered.occ"));

    // A procedural scene: opened and traced, then baked from C.
    let scene = city(3000, 7);
    let sah = srdh_build::sah::build_sah(&scene.triangles, &Default::default()).unwrap();
    let rays = shadow_rays(&scene, &sah.view(), 48, 3);
    let rays_path = dir.path().join("city.rays");
    write_rays(&rays_path, &rays).unwrap();
    let bvh = bake_with_rays(&scene.triangles, &rays[..500], &BakeConfig::default()).unwrap();
    let blob = dir.path().join("city.srdh");
    write_blob(&blob, &bvh).unwrap();
    let brute: Vec<bool> = rays
        .iter()
        .map(|r| occluded_brute_force(&scene.triangles, r))
        .collect();
    let half: Vec<Triangle> = (0u32..)
        .zip(&scene.triangles)
        .filter(|(id, _)| kept(*id))
        .map(|(_, t)| *t)
        .collect();
    let brute_half: Vec<bool> = rays.iter().map(|r| occluded_brute_force(&half, r)).collect();
    println!(
        "{}",
        run(&exe, &[Path::new("open"), &blob, &rays_path, &answers, &filtered])
    );
    assert_eq!(read_occ(&answers).unwrap(), brute, "city: C vs brute force");
    assert_eq!(
        read_occ(&filtered).unwrap(),
        brute_half,
        "city: C's filter vs brute force over the half"
    );
    assert!(brute_half.iter().any(|&a| a) && brute_half != brute);

    let mesh = dir.path().join("city.mesh");
    write_mesh(&mesh, &scene.triangles);
    let baked = dir.path().join("baked.srdh");
    println!(
        "{}",
        run(
            &exe,
            &[Path::new("bake"), &mesh, &rays_path, &baked, &answers, &filtered]
        )
    );
    assert_eq!(read_occ(&answers).unwrap(), brute, "C's bake vs brute force");
    assert_eq!(read_occ(&filtered).unwrap(), brute_half, "C's bake with a filter");
    // The blob C wrote: primitive ids are input positions, the triangles the input's.
    let bytes = read_blob(&baked).unwrap();
    let view = BvhView::from_bytes(&bytes).unwrap();
    assert!(view.provenance().contains("srdh-capi"), "{}", view.provenance());
    for (t, &id) in view.triangles().iter().zip(view.ids()) {
        assert_eq!(*t, scene.triangles[id as usize]);
    }
    assert_eq!(rust_answers(&view, &rays), (brute.clone(), brute_half.clone()));

    println!("{}", run(&exe, &[Path::new("errors"), &blob]));

    // Shared scenes, when present: baked here, traced by C on eval256.rays.
    let Some(shared) =
        srdh_tests::shared_dir("a_c_program_answers_as_the_rust_api_and_brute_force (shared scenes)")
    else {
        return;
    };
    for name in ["cornell_box", "bunny"] {
        let scene_path = shared.join("scenes").join(name).join("scene.toml");
        let rays_path = shared.join("rays").join(name).join("eval256.rays");
        if !scene_path.is_file() || !rays_path.is_file() {
            eprintln!("skipping {name}: not in {}", shared.display());
            continue;
        }
        let scene = Scene::load(&scene_path).unwrap();
        let (bvh, _) = bake_timed(&scene, &BakeConfig::default()).unwrap();
        let blob = dir.path().join(format!("{name}.srdh"));
        write_blob(&blob, &bvh).unwrap();
        println!(
            "{name}: {}",
            run(&exe, &[Path::new("open"), &blob, &rays_path, &answers, &filtered])
        );
        let rays = read_rays(&rays_path).unwrap();
        let bytes = read_blob(&blob).unwrap();
        let (plain, with_filter) = rust_answers(&BvhView::from_bytes(&bytes).unwrap(), &rays);
        let c_answers = read_occ(&answers).unwrap();
        assert_eq!(c_answers, plain, "{name}: C vs Rust");
        assert_eq!(
            read_occ(&filtered).unwrap(),
            with_filter,
            "{name}: C vs Rust, filtered"
        );
        // As the reference test allows: rounding-bound rays, at most 1 in 10,000.
        let brute = read_occ(shared.join("rays").join(name).join("eval256.brute.occ")).unwrap();
        let differ = c_answers.iter().zip(&brute).filter(|(a, b)| a != b).count();
        println!(
            "{name}: {differ} of {} rays differ from eval256.brute.occ",
            rays.len()
        );
        assert!(
            differ * 10_000 <= rays.len(),
            "{name}: {differ} answers differ from brute force"
        );
    }
}
