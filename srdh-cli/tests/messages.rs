//! What the `srdh` binary says: help and version on stdout, and for every
//! kind of bad input one line on stderr naming what and where, never a panic.

use std::process::Command;

#[macro_use]
mod support;
use support::{fails, ok, one_line_error, srdh, Fixture, TOML};

#[test]
fn missing_directory_and_wrong_kind_of_file_are_one_line_errors() {
    let f = Fixture::new();
    let (blob, rays) = f.blob_and_rays();
    let missing = f.path("missing.srdh");
    let dir = f.root().to_owned();
    let d = dir.display().to_string();
    let (b, r) = (blob.display().to_string(), rays.display().to_string());

    fails(args!["info", missing], &["missing.srdh", "No such file"]);
    fails(args!["info", dir], &[&d, "is a directory"]);
    fails(
        args!["trace", blob, f.path("missing.rays")],
        &["missing.rays", "No such file"],
    );
    fails(args!["trace", blob, dir], &[&d, "is a directory"]);
    fails(
        args!["bake", f.path("nope.toml"), "-o", f.path("x.srdh")],
        &["nope.toml", "No such file"],
    );
    fails(
        args!["bake", dir, "-o", f.path("x.srdh")],
        &[&d, "is a directory"],
    );
    fails(
        args!["rays", dir, "-o", f.path("x.rays")],
        &[&d, "is a directory"],
    );
    // A ray file given as a blob and a blob given as rays, both ways round.
    fails(args!["info", rays], &[&r, "not a valid srdh blob", "bad magic"]);
    fails(args!["trace", rays, rays], &[&r, "not a valid srdh blob"]);
    fails(
        args!["trace", blob, blob],
        &[&b, "not a valid ray file", "SRDHRAYS"],
    );
    // Binary files given as the scene description.
    fails(args!["bake", blob, "-o", f.path("x.srdh")], &[&b, "UTF-8"]);
    // No output was left by any of the failed bakes.
    assert!(!f.path("x.srdh").exists() && !f.path("x.rays").exists());
}

#[test]
fn damaged_files_are_one_line_errors() {
    let f = Fixture::new();
    let (blob, rays) = f.blob_and_rays();
    let good = std::fs::read(&blob).unwrap();
    let named = |name: &str| f.path(name).display().to_string();

    let p = f.write("truncated.srdh", &good[..good.len() - 7]);
    fails(args!["info", p], &[&named("truncated.srdh"), "truncated blob"]);
    let p = f.write("header-only.srdh", &good[..20]);
    fails(args!["info", p], &[&named("header-only.srdh"), "truncated blob"]);
    let p = f.write("empty.srdh", b"");
    fails(
        args!["info", p],
        &[&named("empty.srdh"), "truncated blob: 0 bytes"],
    );
    let mut flipped = good.clone();
    let last = flipped.len() - 1;
    flipped[last] ^= 0x40;
    let p = f.write("flipped.srdh", &flipped);
    fails(args!["info", p], &[&named("flipped.srdh"), "checksum mismatch"]);
    let mut long = good.clone();
    long.push(0);
    let p = f.write("long.srdh", &long);
    fails(
        args!["trace", p, rays],
        &[&named("long.srdh"), "the header accounts for"],
    );

    let good_rays = std::fs::read(&rays).unwrap();
    let p = f.write("truncated.rays", &good_rays[..good_rays.len() - 1]);
    fails(args!["trace", blob, p], &[&named("truncated.rays"), "must be"]);
    let p = f.write("short.rays", &good_rays[..9]);
    fails(
        args!["trace", blob, p],
        &[&named("short.rays"), "truncated header"],
    );
}

#[test]
fn bad_scenes_and_meshes_are_one_line_errors_with_a_line_number() {
    let f = Fixture::new();
    let out = f.path("x.srdh");
    let named = |name: &str| f.path(name).display().to_string();

    let p = f.write("garbage.toml", "mesh = \"mesh.obj\"\n[camera\neye = [0, 0, 0]\n");
    fails(
        args!["bake", p, "-o", out],
        &[&format!("{}:2:", named("garbage.toml")), "TOML syntax error"],
    );
    let p = f.write("noise.toml", [0x93u8, 0x00, 0xff, 0x10].repeat(50));
    fails(args!["bake", p, "-o", out], &[&named("noise.toml"), "UTF-8"]);
    let p = f.write(
        "schema.toml",
        TOML.replace("fov_y_deg = 50", "fov_y_deg = 50\nzoom = 2"),
    );
    fails(
        args!["bake", p, "-o", out],
        &[&named("schema.toml"), "unknown field `zoom`"],
    );
    let p = f.write("fov.toml", TOML.replace("fov_y_deg = 50", "fov_y_deg = 0"));
    fails(
        args!["rays", p, "-o", f.path("x.rays")],
        &[&named("fov.toml"), "camera.fov_y_deg"],
    );

    // A face that names vertex 9 of 3 (tobj finds it when the group ends).
    f.write("bad-face.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n");
    let p = f.write("bad-face.toml", TOML.replace("mesh.obj", "bad-face.obj"));
    fails(
        args!["bake", p, "-o", out],
        &[&named("bad-face.obj"), "face vertex index out of bounds"],
    );
    f.write("bad-number.obj", "v 0 0 0\nv 1 zero 0\nv 0 1 0\nf 1 2 3\n");
    let p = f.write("bad-number.toml", TOML.replace("mesh.obj", "bad-number.obj"));
    fails(args!["bake", p, "-o", out], &[&named("bad-number.obj"), "line 2"]);
    let p = f.write("no-mesh.toml", TOML.replace("mesh.obj", "absent.obj"));
    fails(
        args!["bake", p, "-o", out],
        &[&named("absent.obj"), "cannot read mesh"],
    );
    f.write("empty.obj", "# nothing\n");
    let p = f.write("empty-mesh.toml", TOML.replace("mesh.obj", "empty.obj"));
    fails(
        args!["bake", p, "-o", out],
        &[&named("empty.obj"), "no triangles"],
    );
    assert!(!out.exists());
}

#[test]
fn bad_options_and_outputs_are_one_line_errors() {
    let f = Fixture::new();
    let (blob, rays) = f.blob_and_rays();
    let scene = f.path("scene.toml");
    let x = f.path("x.srdh");

    fails(
        args!["rays", scene, "--res", "0", "-o", f.path("x.rays")],
        &["--res", "'0'", "1..=65535"],
    );
    fails(
        args!["rays", scene, "--res", "65536", "-o", f.path("x.rays")],
        &["--res", "65536"],
    );
    fails(
        args!["bake", scene, "-o", x, "--train-res", "0"],
        &["--train-res", "'0'"],
    );
    fails(
        args!["bake", scene, "-o", x, "--method", "fastest"],
        &["--method", "'fastest'", "sah, ordered, srdh"],
    );
    fails(
        args!["bake", scene, "-o", x, "--kernel-axes", "sideways"],
        &["--kernel-axes", "'sideways'", "split, any, both"],
    );
    fails(
        args!["bake", scene, "-o", x, "--two-level-estimate", "65"],
        &["--two-level-estimate", "'65'", "0..=64"],
    );
    fails(
        args!["bake", scene, "-o", x, "--two-level-tops", "some"],
        &["--two-level-tops", "'some'", "below-one, all, both"],
    );
    fails(
        args!["bake", scene, "-o", x, "--top-kernels", "lr"],
        &["--top-kernels", "'lr'", "same, both"],
    );
    fails(
        args!["bake", scene, "-o", x, "--bins", "1"],
        &["bins is 1", "2 to 256"],
    );
    fails(
        args!["bake", scene, "-o", x, "--max-leaf", "0"],
        &["max_leaf_size is 0"],
    );
    fails(
        args!["bake", scene, "-o", x, "--sah-weight", "-1"],
        &["sah_weight is -1"],
    );
    fails(
        args!["bake", scene, "-o", x, "--sah-weight", "nan"],
        &["sah_weight is NaN"],
    );
    for p in ["0", "1.5", "nan"] {
        fails(
            args!["bake", scene, "-o", x, "--hit-exponent", p],
            &["hit exponent", "must be in (0, 1]"],
        );
    }
    fails(
        args!["bake", scene, "-o", x, "--hit-exponent", "0.9,0.8,0.7,0.6,0.5"],
        &["--hit-exponent takes 1 to 4 exponents, not 5"],
    );
    fails(args!["bake", scene], &["--output"]);
    fails(args!["bake", "-o", x], &["<SCENE|--procedural"]);
    fails(
        args!["bake", scene, "--procedural", "city:10", "-o", x],
        &["cannot be used with"],
    );
    fails(
        args!["bake", "--procedural", "city:ten", "-o", x],
        &["city:ten", "not a number"],
    );
    fails(
        args!["bake", "--procedural", "town:10", "-o", x],
        &["unknown procedural scene kind \"town\""],
    );
    fails(
        args!["bake", "--procedural", "city:3000000000", "-o", x],
        &["exceed the limit of 2147483647"],
    );
    fails(
        args!["trace", blob, rays, "--passes", "0"],
        &["--passes", "at least 1"],
    );
    fails(
        args!["bench", scene, "--stage-rounds", "0"],
        &["--stage-rounds", "0 is not in 1..=1000"],
    );
    fails(
        args!["stability", scene, "--train-res", "4,0"],
        &["--train-res", "0 is not in 1..=65535"],
    );
    fails(
        args!["trace", blob, rays, "--threads", "0"],
        &["--threads", "at least 1"],
    );
    fails(
        args!["trace", blob, rays, "--threads", "100000"],
        &["--threads", "at most 1024"],
    );
    fails(
        args!["demo", "--test-res", "40000"],
        &["--test-res 40000", "4294967295"],
    );
    fails(args!["frobnicate"], &["unrecognized subcommand 'frobnicate'"]);
    fails(args!["info"], &["<BLOB>"]);

    // Outputs that cannot be written fail before any work, naming the path.
    let dir = f.root().display().to_string();
    fails(args!["bake", scene, "-o", f.root()], &[&dir, "is a directory"]);
    let nowhere = f.path("no/such/dir/x.srdh");
    fails(
        args!["bake", scene, "-o", nowhere],
        &[&nowhere.display().to_string(), "No such file"],
    );
    let occ = f.path("no/such/dir/x.occ");
    fails(
        args!["trace", blob, rays, "-o", occ],
        &[&occ.display().to_string()],
    );
    fails(args!["rays", scene, "-o", f.root()], &["is a directory"]);
    let under_file = blob.join("x.srdh");
    fails(args!["bake", scene, "-o", under_file], &["is not a directory"]);
    assert!(!x.exists());
}

/// A procedural scene whose triangles cannot be allocated is a one-line
/// error naming the bytes, not an aborted process, and writes nothing:
/// `city:2000M` (for `city:2M`) is 72 GB of triangles, here under an 8 GiB
/// address-space limit so that no machine tries to hold them.
#[cfg(unix)]
#[test]
fn a_procedural_scene_too_big_for_memory_is_a_one_line_error() {
    let dir = tempfile::tempdir().unwrap();
    let blob = dir.path().join("city.srdh");
    let out = Command::new("sh")
        .args(["-c", r#"ulimit -v 8388608 && exec "$0" "$@""#])
        .arg(env!("CARGO_BIN_EXE_srdh"))
        .args(["bake", "--procedural", "city:2000M", "-o"])
        .arg(&blob)
        .env("RUST_BACKTRACE", "1")
        .output()
        .expect("cannot run sh");
    one_line_error(
        &out,
        "srdh bake --procedural city:2000M (8 GiB limit)",
        &["city:2000000000:0", "2000000000 triangles need 72000000000 bytes"],
    );
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "something was written"
    );
}

#[test]
fn an_unreadable_file_is_a_one_line_error() {
    use std::os::unix::fs::PermissionsExt;
    let f = Fixture::new();
    let (blob, _) = f.blob_and_rays();
    let scene = f.path("scene.toml");
    let mesh = f.path("mesh.obj");
    for path in [&blob, &scene, &mesh] {
        std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o000)).unwrap();
    }
    // Root (and CAP_DAC_OVERRIDE) reads anything: find out by trying.
    if std::fs::read(&blob).is_ok() {
        eprintln!(
            "skipping an_unreadable_file_is_a_one_line_error: mode 000 files are readable (running as root)"
        );
        return;
    }
    let b = blob.display().to_string();
    fails(args!["info", blob], &[&b, "Permission denied"]);
    let s = scene.display().to_string();
    fails(
        args!["bake", scene, "-o", f.path("x.srdh")],
        &[&s, "Permission denied"],
    );
    std::fs::set_permissions(&scene, std::fs::Permissions::from_mode(0o644)).unwrap();
    let m = mesh.display().to_string();
    fails(
        args!["bake", scene, "-o", f.path("x.srdh")],
        &[&m, "Permission denied"],
    );
}

#[cfg(unix)]
#[test]
fn a_render_too_big_for_a_memory_limit_is_a_typed_error_not_an_abort() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    // 16384² pixels' origins are 6.4 GB; half a gigabyte of address space.
    let script = format!(
        "ulimit -v 500000 && exec {} rays {} --res 16384 -o {}",
        env!("CARGO_BIN_EXE_srdh"),
        scene.display(),
        f.path("big.rays").display()
    );
    let out = Command::new("sh").args(["-c", &script]).output().unwrap();
    one_line_error(
        &out,
        &script,
        &["--res 16384", "bytes", "more than can be allocated"],
    );
    assert!(!f.path("big.rays").exists());
}

#[test]
fn a_directory_as_mesh_says_so() {
    let f = Fixture::new();
    std::fs::create_dir(f.path("meshdir")).unwrap();
    f.write("dir.toml", TOML.replace("mesh.obj", "meshdir"));
    fails(
        args!["bake", f.path("dir.toml"), "-o", f.path("x.srdh")],
        &["meshdir", "is a directory"],
    );
}

#[test]
fn help_and_version_go_to_stdout() {
    for args in [
        &["--help"][..],
        &["--version"],
        &["bake", "--help"],
        &["help", "trace"],
    ] {
        let out = srdh(args);
        assert!(out.status.success(), "{args:?}");
        assert!(out.stderr.is_empty(), "{args:?}");
        assert!(!out.stdout.is_empty(), "{args:?}");
    }
    let help = ok(["bake", "--help"]);
    assert!(
        help.contains("--procedural") && help.contains("city:10M"),
        "{help}"
    );
}
