//! The `srdh` binary end to end: every kind of bad input fails with one line
//! on stderr that says what and where, never a panic; the success paths
//! (bake for each method, info, rays, trace, demo --export, --procedural)
//! produce files that the library accepts and answers that match a brute
//! force.

use srdh_build::blob::{encode_blob, read_blob};
use srdh_build::procedural::city;
use srdh_build::rayfile::{encode_rays, read_rays};
use srdh_build::raygen::shadow_rays;
use srdh_build::sah::{build_sah, SahConfig};
use srdh_build::scene::Scene;
use srdh_core::{occluded_brute_force, BvhView, Kernel};
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Run `srdh` with backtraces enabled, so a panic could not hide one.
fn srdh<I, S>(args: I) -> Output
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    Command::new(env!("CARGO_BIN_EXE_srdh"))
        .args(args)
        .env("RUST_BACKTRACE", "1")
        .output()
        .expect("cannot run srdh")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// The JSON document in the file at `path`.
fn read_json(path: &Path) -> serde_json::Value {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_slice(&bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// `srdh args` succeeds; its stdout.
fn ok<I, S>(args: I) -> String
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let args: Vec<_> = args.into_iter().map(|a| a.as_ref().to_owned()).collect();
    let out = srdh(&args);
    assert!(
        out.status.success(),
        "srdh {args:?} failed: {}{}",
        text(&out.stdout),
        text(&out.stderr)
    );
    text(&out.stdout)
}

/// `srdh args` fails with exactly one line on stderr, `srdh: error: …`,
/// containing every needle, nothing on stdout, and no panic.
fn fails(args: &[&OsStr], needles: &[&str]) {
    one_line_error(&srdh(args), &format!("srdh {args:?}"), needles);
}

/// `out`, of the command `command`, is what [`fails`] asks for.
fn one_line_error(out: &Output, command: &str, needles: &[&str]) {
    let stderr = text(&out.stderr);
    let what = format!("{command}: status {:?}, stderr {stderr:?}", out.status.code());
    assert!(!out.status.success(), "{what}");
    // Exit statuses 1 (failed) and 2 (usage); a panic would be 101, an abort
    // a signal (no code).
    assert!(matches!(out.status.code(), Some(1 | 2)), "{what}");
    assert_eq!(stderr.lines().count(), 1, "{what}");
    assert!(
        stderr.starts_with("srdh: error: ") && stderr.ends_with('\n'),
        "{what}"
    );
    for needle in needles {
        assert!(stderr.contains(needle), "{what}: no {needle:?}");
    }
    for banned in ["panicked", "backtrace", "RUST_BACKTRACE", "at src/", ".rs:"] {
        assert!(!stderr.contains(banned), "{what}: {banned:?}");
    }
    assert!(out.stdout.is_empty(), "{what}: stdout {:?}", text(&out.stdout));
}

/// Paths and strings as `srdh` arguments.
macro_rules! args {
    ($($a:expr),* $(,)?) => { &[$(OsStr::new(&$a)),*][..] };
}

/// A small scene: a floor, a floating box that shadows it, a tilted quad.
const OBJ: &str = "\
# floor
v -2 0 -2
v 2 0 -2
v 2 0 2
v -2 0 2
f 1 2 3 4
# box [-0.5, 0.5] x [0.5, 1.5] x [-0.5, 0.5]
v -0.5 0.5 -0.5
v 0.5 0.5 -0.5
v 0.5 1.5 -0.5
v -0.5 1.5 -0.5
v -0.5 0.5 0.5
v 0.5 0.5 0.5
v 0.5 1.5 0.5
v -0.5 1.5 0.5
f 5 6 7 8
f 10 9 12 11
f 9 5 8 12
f 6 10 11 7
f 8 7 11 12
f 9 10 6 5
# a tilted panel
v 1 0 1
v 1.8 0 1
v 1.8 1 1.6
f 13 14 15
";

const TOML: &str = r#"
mesh = "mesh.obj"
[camera]
eye = [3, 4, 5]
target = [0, 0.5, 0]
up = [0, 1, 0]
fov_y_deg = 50
[[lights]]
kind = "point"
position = [0.2, 4, 0.1]
[[lights]]
kind = "quad"
corner = [-1, 3.5, -1]
edge_u = [0.8, 0, 0]
edge_v = [0, 0, 0.8]
"#;

struct Fixture {
    dir: tempfile::TempDir,
}

impl Fixture {
    fn new() -> Fixture {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("mesh.obj"), OBJ).unwrap();
        std::fs::write(dir.path().join("scene.toml"), TOML).unwrap();
        Fixture { dir }
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    fn write(&self, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
        let path = self.path(name);
        std::fs::write(&path, bytes).unwrap();
        path
    }

    /// A blob of the scene and a ray set for it.
    fn blob_and_rays(&self) -> (PathBuf, PathBuf) {
        let (scene, blob, rays) = (self.path("scene.toml"), self.path("a.srdh"), self.path("a.rays"));
        if !blob.exists() {
            ok(args!["bake", scene, "-o", blob, "--method", "sah"]);
            ok(args!["rays", scene, "--res", "8", "-o", rays]);
        }
        (blob, rays)
    }
}

#[test]
fn missing_directory_and_wrong_kind_of_file_are_one_line_errors() {
    let f = Fixture::new();
    let (blob, rays) = f.blob_and_rays();
    let missing = f.path("missing.srdh");
    let dir = f.dir.path().to_owned();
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
    let dir = f.dir.path().display().to_string();
    fails(
        args!["bake", scene, "-o", f.dir.path()],
        &[&dir, "is a directory"],
    );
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
    fails(args!["rays", scene, "-o", f.dir.path()], &["is a directory"]);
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

/// The brute-force answer of every ray of `rays` against the scene's
/// triangles, as `*.occ` bytes.
fn brute_force(scene: &Path, rays: &Path) -> Vec<u8> {
    let scene = Scene::load(scene).unwrap();
    read_rays(rays)
        .unwrap()
        .iter()
        .map(|r| u8::from(occluded_brute_force(&scene.triangles, r)))
        .collect()
}

/// `--sah-kernel` gives every node of a `--method sah` tree one kernel, with
/// the brute-force answers; the methods that choose kernels refuse it.
#[test]
fn an_sah_tree_takes_any_one_kernel() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let rays = f.path("eval.rays");
    ok(args!["rays", scene, "--res", "16", "-o", rays]);
    let expected = brute_force(&scene, &rays);
    for (kernel, counts) in [
        ("left-first", [1, 0, 0, 0]),
        ("right-first", [0, 1, 0, 0]),
        ("front-to-back", [0, 0, 1, 0]),
        ("back-to-front", [0, 0, 0, 1]),
    ] {
        let blob = f.path(&format!("{kernel}.srdh"));
        ok(args![
            "bake",
            scene,
            "-o",
            blob,
            "--method",
            "sah",
            "--sah-kernel",
            kernel
        ]);
        let bytes = read_blob(&blob).unwrap();
        let view = BvhView::from_bytes(&bytes).unwrap();
        let inner: Vec<_> = view.nodes().iter().filter(|n| !n.is_leaf()).collect();
        assert!(!inner.is_empty());
        for (k, &expect) in Kernel::ALL.iter().zip(&counts) {
            let n = inner.iter().filter(|n| n.kernel() == *k).count();
            assert_eq!(n, expect * inner.len(), "{kernel}: {k:?}");
        }
        let occ = f.path(&format!("{kernel}.occ"));
        ok(args!["trace", blob, rays, "-o", occ]);
        assert_eq!(std::fs::read(&occ).unwrap(), expected, "{kernel}");
    }
    let x = f.path("x.srdh");
    for method in ["ordered", "srdh"] {
        fails(
            args![
                "bake",
                scene,
                "-o",
                x,
                "--method",
                method,
                "--sah-kernel",
                "back-to-front"
            ],
            &[
                "--sah-kernel",
                "--method sah",
                &format!("--method {method} chooses"),
            ],
        );
    }
    assert!(!x.exists());
}

#[test]
fn every_method_bakes_and_traces_the_brute_force_answers() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let rays = f.path("eval.rays");
    let out = ok(args!["rays", scene, "--res", "24", "-o", rays]);
    assert!(out.contains("shadow rays (24×24 render)"), "{out}");
    let expected = brute_force(&scene, &rays);
    let occluded = expected.iter().filter(|&&b| b == 1).count();
    assert!(
        occluded > 0 && occluded < expected.len(),
        "{occluded} of {}",
        expected.len()
    );

    for method in ["sah", "ordered", "srdh"] {
        let blob = f.path(&format!("{method}.srdh"));
        let out = ok(args![
            "bake",
            scene,
            "-o",
            blob,
            "--method",
            method,
            "--train-res",
            "8"
        ]);
        assert!(
            out.starts_with(&format!("baked {} into {} (", scene.display(), blob.display())),
            "{out}"
        );
        assert!(out.contains("\n  15 triangles, "), "{out}");
        assert!(out.contains("\ntook ") && out.contains(", SAH build "), "{out}");
        assert_eq!(out.contains("SRDH build"), method == "srdh", "{out}");
        assert!(
            out.contains(&format!("next: srdh info {}", blob.display())),
            "{out}"
        );
        // Words, not the enum's Debug names.
        for debug in ["Sah", "Ordered", "Srdh"] {
            assert!(!out.contains(&format!(", {debug})")), "{out}");
        }
        let bytes = read_blob(&blob).unwrap();
        assert_eq!(BvhView::from_bytes(&bytes).unwrap().triangles().len(), 15);

        let info = ok(args!["info", blob]);
        assert!(info.contains("\nscene    15 triangles, within x "), "{info}");
        assert!(
            info.contains(&format!("format version {}, ", srdh_core::blob::FORMAT_VERSION))
                && info.contains(&format!("({} bytes, ", bytes.len())),
            "{info}"
        );
        let guess = if method == "sah" {
            "one order at every node, as --method sah bakes"
        } else {
            "orders chosen per node"
        };
        assert!(info.contains(guess), "{info}");

        let occ = f.path(&format!("{method}.occ"));
        ok(args!["trace", blob, rays, "-o", occ, "--passes", "2"]);
        assert_eq!(std::fs::read(&occ).unwrap(), expected, "{method}");

        let json = ok(args![
            "trace",
            blob,
            rays,
            "--json",
            "--passes",
            "1",
            "--threads",
            "2"
        ]);
        assert_eq!(json.lines().count(), 1, "{json}");
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        let object = v.as_object().unwrap();
        let mut keys: Vec<&str> = object.keys().map(String::as_str).collect();
        keys.sort_unstable();
        assert_eq!(
            keys,
            [
                "mrays_per_s",
                "nodes_per_ray",
                "occluded",
                "occluded_fraction",
                "rays",
                "seconds",
                "tris_per_ray",
                "wide_boxes_per_ray",
                "wide_nodes_per_ray",
                "wide_tris_per_ray"
            ]
        );
        assert_eq!(v["rays"].as_u64(), Some(expected.len() as u64));
        assert_eq!(v["occluded"].as_u64(), Some(occluded as u64));
        let fraction = v["occluded_fraction"].as_f64().unwrap();
        assert!((fraction - occluded as f64 / expected.len() as f64).abs() < 1e-12);
        for key in ["nodes_per_ray", "tris_per_ray", "mrays_per_s", "seconds"] {
            let x = v[key].as_f64().unwrap_or(-1.0);
            assert!(x.is_finite() && x >= 0.0, "{key} = {}", v[key]);
        }
        assert!(v["nodes_per_ray"].as_f64().unwrap() >= 1.0);
    }
}

/// `srdh bake`'s `NAME COST, NAME COST, …` list (a name may hold spaces).
fn named_costs(list: &str) -> Vec<(&str, f64)> {
    list.split(", ")
        .map(|item| {
            let (name, cost) = item.rsplit_once(' ').unwrap_or_else(|| panic!("{item}"));
            (name, cost.parse().unwrap_or_else(|_| panic!("{item}")))
        })
        .collect()
}

#[test]
fn second_sets_of_tops_bake_the_brute_force_answers_and_say_what_was_shaped() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let rays = f.path("eval.rays");
    ok(args!["rays", scene, "--res", "24", "-o", rays]);
    let expected = brute_force(&scene, &rays);
    // The lights sit above the scene, so its shadow rays head several ways:
    // `--kernel-axes both` shapes a top for each axis mode.
    for (flag, shaped) in [
        (
            "--kernel-axes",
            ["0.9 two-level", "0.9 any-axis two-level", "1", "1 any-axis"],
        ),
        ("--two-level-tops", ["0.9", "0.9 two-level", "1", "1 two-level"]),
    ] {
        let blob = f.path("both.srdh");
        let out = ok(args![
            "bake",
            scene,
            "-o",
            blob,
            flag,
            "both",
            "--train-res",
            "8",
            "--verbose"
        ]);
        // `…per training ray): V1 C1, V2 C2, …; kept V`: each top shaped, in
        // order, with its cost, and the kept one the cheapest.
        let (costs, kept) = out
            .split_once(
                "tree tops shaped (hit price exponent and estimate: box + triangle tests per training ray): ",
            )
            .and_then(|(_, rest)| rest.split_once('\n'))
            .and_then(|(line, _)| line.rsplit_once("; kept "))
            .unwrap_or_else(|| panic!("{flag}: {out}"));
        let costs = named_costs(costs);
        let names: Vec<&str> = costs.iter().map(|&(name, _)| name).collect();
        assert_eq!(names, shaped, "{flag}");
        let cheapest = costs.iter().map(|&(_, c)| c).fold(f64::INFINITY, f64::min);
        assert!(
            costs.iter().any(|&(name, c)| name == kept && c == cheapest),
            "{flag}: {out}"
        );
        let occ = f.path("both.occ");
        ok(args!["trace", blob, rays, "-o", occ]);
        assert_eq!(std::fs::read(&occ).unwrap(), expected, "{flag}");
    }
}

#[test]
fn both_shapings_bake_the_brute_force_answers_and_keep_the_cheaper() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let rays = f.path("eval.rays");
    ok(args!["rays", scene, "--res", "24", "-o", rays]);
    let expected = brute_force(&scene, &rays);
    let blob = f.path("both.srdh");
    let out = ok(args![
        "bake",
        scene,
        "-o",
        blob,
        "--top-kernels",
        "both",
        "--train-res",
        "8",
        "--verbose"
    ]);
    // `kernel sets shaped with (…after the kernel re-choice): all A, lr B; kept K`
    let (costs, kept) = out
        .split_once("kernel sets shaped with (tests per training ray after the kernel re-choice): ")
        .and_then(|(_, rest)| rest.split_once('\n'))
        .and_then(|(line, _)| line.rsplit_once("; kept "))
        .unwrap_or_else(|| panic!("{out}"));
    let costs = named_costs(costs);
    assert_eq!(
        costs.iter().map(|&(n, _)| n).collect::<Vec<_>>(),
        ["all", "lr"],
        "{out}"
    );
    // Printed to two decimals: the kept tree is never the dearer by more.
    let cost_of = |name: &str| costs.iter().find(|&&(n, _)| n == name).unwrap().1;
    let other = if kept == "all" { "lr" } else { "all" };
    assert!(cost_of(kept) <= cost_of(other) + 0.005, "{out}");
    let occ = f.path("both.occ");
    ok(args!["trace", blob, rays, "-o", occ]);
    assert_eq!(std::fs::read(&occ).unwrap(), expected);
    // With the `lr` kernels there is one shaping, and nothing to say of it.
    let out = ok(args![
        "bake",
        scene,
        "-o",
        blob,
        "--top-kernels",
        "both",
        "--kernels",
        "lr",
        "--train-res",
        "8",
        "--verbose"
    ]);
    assert!(
        out.contains("tree tops shaped") && !out.contains("shaped with"),
        "{out}"
    );
}

#[test]
fn rays_are_the_librarys_rays_and_empty_sets_trace() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let rays = f.path("r.rays");
    ok(args!["rays", scene, "--res", "8", "-o", rays, "--seed", "3"]);
    let loaded = Scene::load(&scene).unwrap();
    let bvh = build_sah(&loaded.triangles, &SahConfig::default()).unwrap();
    let expected = shadow_rays(&loaded, &bvh.view(), 8, 3);
    assert!(!expected.is_empty() && expected.len() <= 8 * 8 * 2);
    assert_eq!(std::fs::read(&rays).unwrap(), encode_rays(&expected).unwrap());

    // An empty ray set is valid: zero rays, zero occluded.
    let (blob, _) = f.blob_and_rays();
    let empty = f.write("empty.rays", encode_rays(&[]).unwrap());
    let json = ok(args!["trace", blob, empty, "--json", "--passes", "1"]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!((v["rays"].as_u64(), v["occluded"].as_u64()), (Some(0), Some(0)));
    let occ = f.path("empty.occ");
    ok(args!["trace", blob, empty, "-o", occ, "--passes", "1"]);
    assert!(std::fs::read(&occ).unwrap().is_empty());
}

/// `--train-rays` trains on a ray file: the pre-render `bake` and `bench`
/// would make, written by `srdh rays`, gives byte for byte the blob and
/// exactly the costs the pre-render gives; a file of rays that hit nothing
/// bakes with a warning; misuse is a one-line error.
#[test]
fn given_training_rays_bake_and_bench_as_their_pre_render_does() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let rays = f.path("train.rays");
    // The pre-render a bake trains on: seed 1 (`BakeConfig`'s), here 8×8.
    ok(args!["rays", scene, "--res", "8", "--seed", "1", "-o", rays]);
    let count = read_rays(&rays).unwrap().len();
    for method in ["ordered", "srdh"] {
        let (rendered, given) = (f.path("rendered.srdh"), f.path("given.srdh"));
        ok(args![
            "bake",
            scene,
            "-o",
            rendered,
            "--method",
            method,
            "--train-res",
            "8"
        ]);
        let out = ok(args![
            "bake",
            scene,
            "-o",
            given,
            "--method",
            method,
            "--train-rays",
            rays
        ]);
        assert!(
            out.contains(&format!("training rays from {}: {count} rays, ", rays.display())),
            "{out}"
        );
        assert_eq!(
            std::fs::read(&given).unwrap(),
            std::fs::read(&rendered).unwrap(),
            "{method}"
        );
    }
    let bench = |training: [&OsStr; 2], json: &Path| {
        let out = ok([
            OsStr::new("bench"),
            scene.as_os_str(),
            training[0],
            training[1],
            OsStr::new("--test-res"),
            OsStr::new("8"),
            OsStr::new("--passes"),
            OsStr::new("0"),
            OsStr::new("--json"),
            json.as_os_str(),
        ]);
        (out, read_json(json))
    };
    let (_, rendered) = bench(
        [OsStr::new("--train-res"), OsStr::new("8")],
        &f.path("rendered.json"),
    );
    let (out, given) = bench(
        [OsStr::new("--train-rays"), rays.as_os_str()],
        &f.path("given.json"),
    );
    assert!(
        out.contains(&format!("trained on {count} rays (from {})", rays.display())),
        "{out}"
    );
    assert!(out.contains("training rays given, all-hits"), "{out}");
    assert_eq!(given["train_rays"].as_u64(), Some(count as u64));
    let costs = |report: &serde_json::Value| -> Vec<(String, f64)> {
        report["methods"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| {
                (
                    m["name"].as_str().unwrap().to_owned(),
                    m["cost_per_ray"].as_f64().unwrap(),
                )
            })
            .collect()
    };
    assert_eq!(costs(&given), costs(&rendered));

    // Rays that miss the scene: a valid blob, and a warning on stderr.
    let far: Vec<srdh_core::Ray> = (0..20)
        .map(|i| srdh_core::Ray::new([1e5 + i as f32, 1e5, 1e5], [0.0, 1.0, 0.0], 0.0, 1.0))
        .collect();
    let far_rays = f.write("far.rays", encode_rays(&far).unwrap());
    let blob = f.path("far.srdh");
    let out = srdh(args!["bake", scene, "-o", blob, "--train-rays", far_rays]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stderr = text(&out.stderr);
    assert!(
        stderr.starts_with("srdh: warning: no ray of ") && stderr.contains("hits a triangle"),
        "{stderr}"
    );
    read_blob(&blob).unwrap();

    let x = f.path("x.srdh");
    fails(
        args!["bake", scene, "-o", x, "--method", "sah", "--train-rays", rays],
        &["--train-rays", "--method sah"],
    );
    fails(
        args!["bake", scene, "-o", x, "--train-rays", rays, "--train-res", "8"],
        &["--train-rays", "--train-res"],
    );
    fails(
        args!["bake", scene, "-o", x, "--train-rays", scene],
        &["scene.toml", "not a ray file"],
    );
    fails(
        args!["bench", scene, "--train-rays", f.path("missing.rays")],
        &["missing.rays"],
    );
    assert!(!x.exists());
}

/// Where the restructured tree costs its training rays more (this city, 8×8),
/// the default bake is byte for byte `--method ordered`'s, and says so;
/// `--fallback none` keeps the restructured tree.
#[test]
fn a_restructured_tree_that_does_not_pay_falls_back_to_the_ordered_sah_tree() {
    let f = Fixture::new();
    let bake = |out: &Path, extra: &[&str]| {
        let mut args: Vec<&OsStr> = ["bake", "--procedural", "city:3000:17", "--train-res", "8", "-o"]
            .iter()
            .map(OsStr::new)
            .collect();
        args.push(out.as_os_str());
        args.extend(extra.iter().map(OsStr::new));
        ok(args)
    };
    let (fallen_back, ordered, restructured) = (f.path("a.srdh"), f.path("b.srdh"), f.path("c.srdh"));
    let out = bake(&fallen_back, &[]);
    assert!(
        out.contains("box + triangle tests per training ray: ") && out.contains(" in the SRDH tree, "),
        "{out}"
    );
    assert!(out.contains("kept the SAH tree"), "{out}");
    bake(&ordered, &["--method", "ordered"]);
    let out = bake(&restructured, &["--fallback", "none"]);
    assert!(!out.contains("in the SAH tree with chosen orders"), "{out}");
    let read = |p: &Path| std::fs::read(p).unwrap();
    assert_eq!(read(&fallen_back), read(&ordered));
    assert_ne!(read(&restructured), read(&ordered));
    read_blob(&restructured).unwrap();
}

#[test]
fn demo_export_writes_a_scene_that_bakes() {
    let f = Fixture::new();
    let dir = f.path("exported/demo");
    let out = ok(args!["demo", "--export", dir]);
    assert!(out.starts_with("wrote "), "{out}");
    let scene = dir.join("scene.toml");
    assert_eq!(
        Scene::load(&scene).unwrap().triangles,
        srdh_build::demo::demo_scene().triangles
    );
    let blob = f.path("demo.srdh");
    let out = ok(args!["bake", scene, "-o", blob, "--method", "sah"]);
    assert!(
        out.contains(&format!(
            "\n  {} triangles, ",
            srdh_build::demo::demo_scene().triangles.len()
        )),
        "{out}"
    );
    read_blob(&blob).unwrap();
}

/// `srdh render`'s numbers are `srdh trace`'s on the rays `srdh rays`
/// makes: per blob, the exact box and triangle test totals (the heatmap's
/// pixels summed); the PNG holds every panel.
#[test]
fn render_draws_the_counts_that_trace_counts() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let (sah, srdh_blob) = (f.path("sah.srdh"), f.path("srdh.srdh"));
    ok(args!["bake", scene, "-o", sah, "--method", "sah"]);
    ok(args!["bake", scene, "-o", srdh_blob, "--train-res", "8"]);
    let rays = f.path("r.rays");
    ok(args!["rays", scene, "--res", "20", "--seed", "4", "-o", rays]);
    let png = f.path("out/cmp.png");
    std::fs::create_dir(f.path("out")).unwrap();
    let out = ok(args![
        "render", scene, sah, srdh_blob, "-o", png, "--res", "20", "--seed", "4"
    ]);
    for (label, blob) in [("sah", &sah), ("srdh", &srdh_blob)] {
        let json = ok(args!["trace", blob, rays, "--json", "--passes", "1"]);
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        let n = v["rays"].as_u64().unwrap();
        let nodes = (v["nodes_per_ray"].as_f64().unwrap() * n as f64).round() as u64;
        let tris = (v["tris_per_ray"].as_f64().unwrap() * n as f64).round() as u64;
        let line = out
            .lines()
            .find(|l| l.starts_with(&format!("{label} ")))
            .unwrap_or_else(|| panic!("no {label} line in {out}"));
        assert!(
            line.contains(&format!("({nodes} box + {tris} triangle tests over {n} rays)")),
            "{line} against trace: {json}"
        );
    }
    assert!(
        out.contains(", -") || out.contains(", +"),
        "no change against sah: {out}"
    );
    assert!(out.contains(&format!("wrote {} (", png.display())), "{out}");
    let bytes = std::fs::read(&png).unwrap();
    let reader = png::Decoder::new(bytes.as_slice()).read_info().unwrap();
    let (w, h) = (reader.info().width, reader.info().height);
    // Four panels of 260 pixels (20 scaled by 13) and their gaps.
    assert_eq!((w, h), (16 + 4 * (260 + 16), 34 + 44 + 260 + 74));

    // Labels name the panels; their count must match the blobs'.
    let labelled = f.path("labelled.png");
    ok(args![
        "render", scene, sah, srdh_blob, "-o", labelled, "--res", "8", "--label", "A", "--label", "B"
    ]);
    fails(
        args!["render", scene, sah, srdh_blob, "-o", labelled, "--label", "A"],
        &["1 --label for 2 blobs"],
    );
    // A blob of another scene is named, and nothing is written.
    let city = f.path("city.srdh");
    ok(args![
        "bake",
        "--procedural",
        "city:200",
        "-o",
        city,
        "--method",
        "sah"
    ]);
    let x = f.path("x.png");
    fails(
        args!["render", scene, sah, city, "-o", x, "--res", "8"],
        &["city.srdh", "another scene"],
    );
    fails(args!["render", scene, "-o", x], &["<BLOB>"]);
    fails(
        args!["render", scene, sah, "-o", x, "--res", "5000"],
        &["--res", "5000"],
    );
    assert!(!x.exists());
}

/// `srdh demo` fits one screen, marks the default bake, says where its
/// picture went and what to run next.
#[test]
fn demo_explains_itself_on_one_screen() {
    let f = Fixture::new();
    let dir = f.path("pictures");
    std::fs::create_dir(&dir).unwrap();
    let out = ok(args!["demo", "--test-res", "32", "--passes", "1", "--out", dir]);
    assert!(out.lines().count() <= 24, "{} lines:\n{out}", out.lines().count());
    let picture = dir.join("srdh-demo.png");
    assert!(out.contains(&format!("wrote {}: ", picture.display())), "{out}");
    let bytes = std::fs::read(&picture).unwrap();
    assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"));
    // The table: the lines after its header, up to the blank line.
    let rows: Vec<&str> = out
        .lines()
        .skip_while(|l| !l.trim_start().starts_with("method "))
        .skip(1)
        .take_while(|l| !l.is_empty())
        .collect();
    assert_eq!(rows.len(), 3, "{out}");
    for (row, method) in rows.iter().zip(["sah", "ordered", "srdh"]) {
        assert!(row.starts_with(&format!("  {method} ")), "{out}");
    }
    assert!(rows[2].contains("<- ") && !rows[0].contains("<- "), "{out}");
    assert!(out.contains("tests per ray: box + triangle tests"), "{out}");
    let next = out
        .split_once("\nnext:\n")
        .map(|(_, n)| n)
        .unwrap_or_else(|| panic!("{out}"));
    for command in ["srdh bake ", "srdh bench ", "srdh demo --full"] {
        assert!(next.contains(command), "{out}");
    }
}

#[test]
fn procedural_bakes_are_the_librarys_trees() {
    let f = Fixture::new();
    let blob = f.path("city.srdh");
    let out = ok(args![
        "bake",
        "--procedural",
        "city:20k:5",
        "-o",
        blob,
        "--method",
        "sah"
    ]);
    assert!(out.contains("\n  20000 triangles, "), "{out}");
    let scene = city(20_000, 5);
    let bvh = build_sah(&scene.triangles, &SahConfig::default()).unwrap();
    assert_eq!(
        std::fs::read(&blob).unwrap(),
        encode_blob(bvh.view()).unwrap().as_slice()
    );

    // The same scene's rays, traced through an SRDH bake of it, give the
    // brute-force answers.
    let rays = f.path("city.rays");
    ok(args![
        "rays",
        "--procedural",
        "city:20k:5",
        "--res",
        "16",
        "-o",
        rays
    ]);
    let srdh = f.path("city-srdh.srdh");
    ok(args![
        "bake",
        "--procedural",
        "city:20k:5",
        "-o",
        srdh,
        "--train-res",
        "8"
    ]);
    let occ = f.path("city.occ");
    ok(args!["trace", srdh, rays, "-o", occ, "--passes", "1"]);
    let expected: Vec<u8> = read_rays(&rays)
        .unwrap()
        .iter()
        .map(|r| u8::from(occluded_brute_force(&scene.triangles, r)))
        .collect();
    assert!(!expected.is_empty());
    assert_eq!(std::fs::read(&occ).unwrap(), expected);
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

#[test]
fn bench_writes_its_json_report_and_chart() {
    let f = Fixture::new();
    let (json, chart) = (f.path("report.json"), f.path("report.svg"));
    let scene = f.path("scene.toml");
    let out = ok(args![
        "bench",
        scene,
        "--train-res",
        "4",
        "--test-res",
        "8",
        "--passes",
        "1",
        "--stage-rounds",
        "3",
        "--json",
        json,
        "--chart",
        chart
    ]);
    assert!(out.contains("srdh-all"), "{out}");
    assert!(
        out.contains("over 3 rounds, median (range): SRDH(all) stage"),
        "{out}"
    );
    let report = read_json(&json);
    assert_eq!(report["methods"].as_array().unwrap().len(), 11);
    assert_eq!(report["stage_ratios"]["rounds"], 3);
    for build in ["srdh_lr", "srdh_all", "srdh_perfect"] {
        assert!(report["sah_tree_kept"][build].is_boolean(), "{build}");
    }
    let svg = std::fs::read_to_string(&chart).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
        "not an SVG document"
    );
    for method in ["sah-left", "ordered", "srdh-all", "ordered-perfect", "oracle-sah"] {
        assert!(svg.contains(method), "the chart does not name {method}");
    }
    // Only a bench that shaped with both kernel sets says which it kept.
    assert!(
        report["shapings_kept"].is_null() && !out.contains("shaped with"),
        "{out}"
    );
    let out = ok(args![
        "bench",
        scene,
        "--train-res",
        "4",
        "--test-res",
        "8",
        "--passes",
        "0",
        "--stage-rounds",
        "1",
        "--top-kernels",
        "both",
        "--json",
        json
    ]);
    let report = read_json(&json);
    for build in ["srdh_all", "srdh_perfect"] {
        let kept = &report["shapings_kept"][build];
        assert!(kept == "all" || kept == "lr", "{build}: {kept}");
        assert!(
            out.contains(&format!("{} {}", build.replace('_', "-"), kept.as_str().unwrap())),
            "{out}"
        );
    }
}

#[test]
fn stability_reports_each_training_set_as_bench_does_and_their_summary() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let (json, chart) = (f.path("stability.json"), f.path("stability.svg"));
    let out = ok(args![
        "stability",
        scene,
        "--train-res",
        "4,6",
        "--test-res",
        "8",
        "--json",
        json,
        "--chart",
        chart
    ]);
    let svg = std::fs::read_to_string(&chart).unwrap();
    assert!(
        svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
        "not an SVG document"
    );
    for method in ["ordered", "srdh-lr", "srdh-all"] {
        assert!(svg.contains(method), "the chart does not name {method}");
    }
    for needle in ["4×4", "6×6", "training rays", "srdh-all", "spread (points)"] {
        assert!(out.contains(needle), "no {needle:?} in {out}");
    }
    let report = read_json(&json);
    let sets = report["training_sets"].as_array().unwrap();
    assert_eq!(sets.len(), 2);
    let names: Vec<&str> = report["methods"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["ordered", "srdh-lr", "srdh-all"]);
    // The 6×6 column is what `srdh bench --train-res 6` reports.
    let bench_json = f.path("bench.json");
    ok(args![
        "bench",
        scene,
        "--train-res",
        "6",
        "--test-res",
        "8",
        "--passes",
        "0",
        "--no-perfect",
        "--json",
        bench_json
    ]);
    let bench = read_json(&bench_json);
    assert_eq!(sets[1]["train_rays"], bench["train_rays"]);
    for m in report["methods"].as_array().unwrap() {
        let from_bench = bench["methods"]
            .as_array()
            .unwrap()
            .iter()
            .find(|b| b["name"] == m["name"])
            .unwrap();
        assert_eq!(m["cost_per_ray"][1], from_bench["cost_per_ray"], "{}", m["name"]);
    }
}

/// Without the `embree` feature, `compare` parses and says how to get a
/// build that has it, before looking at any file.
#[cfg(not(feature = "embree"))]
#[test]
fn compare_without_embree_says_how_to_get_it() {
    fails(
        args!["compare", "a.srdh", "b.srdh", "a.rays", "--passes", "2"],
        &[
            "has no Embree",
            "apt-get install libembree-dev",
            "--features embree",
        ],
    );
    // Still a usage error to give too few files.
    fails(args!["compare", "a.rays"], &["(usage: "]);
}

/// With the `embree` feature: `compare` times Embree and two blobs of one
/// scene, agrees with them beyond the t = tmin class, and refuses blobs of
/// other triangles.
#[cfg(feature = "embree")]
#[test]
fn compare_times_embree_beside_the_blobs_and_agrees_with_them() {
    let f = Fixture::new();
    let (sah, rays) = f.blob_and_rays();
    let scene = f.path("scene.toml");
    let srdh_blob = f.path("b.srdh");
    ok(args!["bake", scene, "-o", srdh_blob, "--train-res", "8"]);
    let json = f.path("compare.json");
    let out = ok(args![
        "compare", sah, srdh_blob, rays, "--passes", "2", "--json", json
    ]);
    assert!(out.contains("cpu ") && out.contains("Embree 3."), "{out}");
    let v = read_json(&json);
    let expected = brute_force(&scene, &rays);
    assert_eq!(v["rays"].as_u64(), Some(expected.len() as u64));
    assert_eq!(v["triangles"].as_u64(), Some(15));
    assert_eq!(v["passes"].as_u64(), Some(2));
    assert!(!v["cpu"].as_str().unwrap().is_empty());
    let tracers = v["tracers"].as_array().unwrap();
    let names: Vec<&str> = tracers.iter().map(|t| t["name"].as_str().unwrap()).collect();
    assert!(names[0].starts_with("Embree 3."), "{names:?}");
    assert_eq!(names[1..], ["a.srdh", "b.srdh"]);
    let occluded = expected.iter().filter(|&&b| b == 1).count() as u64;
    for t in &tracers[1..] {
        assert_eq!(t["occluded"].as_u64(), Some(occluded), "{t}");
        assert_eq!(t["mismatches_other"].as_u64(), Some(0), "{t}");
        let tmin = t["mismatches_tmin"].as_u64().unwrap();
        assert_eq!(tracers[0]["occluded"].as_u64(), Some(occluded - tmin), "{t}");
    }
    for t in tracers {
        for key in ["best_mrays_per_s", "median_mrays_per_s", "median_vs_embree"] {
            let x = t[key].as_f64().unwrap_or(-1.0);
            assert!(x.is_finite() && x > 0.0, "{key} = {}", t[key]);
        }
        assert!(
            t["best_mrays_per_s"].as_f64() >= t["median_mrays_per_s"].as_f64(),
            "{t}"
        );
    }
    assert_eq!(tracers[0]["median_vs_embree"].as_f64(), Some(1.0));

    // A blob of another scene is refused.
    let city = f.path("city.srdh");
    ok(args![
        "bake",
        "--procedural",
        "city:200",
        "--method",
        "sah",
        "-o",
        city
    ]);
    fails(
        args!["compare", sah, city, rays],
        &["city.srdh", "triangles", "one scene"],
    );
}

/// `srdh args`, killed (and the test failed) if it runs longer than a
/// minute: what a blocked open of a FIFO would do.
fn srdh_within_a_minute(args: &[&OsStr], stdout: std::process::Stdio) -> Output {
    use std::time::{Duration, Instant};
    let mut child = Command::new(env!("CARGO_BIN_EXE_srdh"))
        .args(args)
        .env("RUST_BACKTRACE", "1")
        .stdout(stdout)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("cannot run srdh");
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(60) {
            child.kill().unwrap();
            panic!("srdh {args:?} still runs after a minute");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// Make a FIFO at `path` with the `mkfifo` command.
fn mkfifo(path: &Path) {
    let status = Command::new("mkfifo")
        .arg(path)
        .status()
        .expect("cannot run mkfifo");
    assert!(status.success(), "mkfifo {}", path.display());
}

#[cfg(unix)]
fn file_type(path: &Path) -> std::fs::FileType {
    std::fs::symlink_metadata(path).unwrap().file_type()
}

#[cfg(unix)]
#[test]
fn an_output_that_is_a_device_fifo_or_link_is_written_through_never_replaced() {
    use std::os::unix::fs::FileTypeExt;
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let (blob, rays) = f.blob_and_rays();
    let rays_bytes = std::fs::read(&rays).unwrap();

    // A character device: a copy of /dev/null made with mknod (root only;
    // the real one is never risked), else /dev/null itself.
    let null = f.path("null");
    let made = Command::new("mknod")
        .args([
            null.as_os_str(),
            OsStr::new("c"),
            OsStr::new("1"),
            OsStr::new("3"),
        ])
        .status()
        .is_ok_and(|s| s.success());
    let device = if made { null } else { PathBuf::from("/dev/null") };
    ok(args!["bake", scene, "-o", device, "--method", "sah"]);
    ok(args!["rays", scene, "--res", "8", "-o", device]);
    ok(args!["trace", blob, rays, "-o", device, "--passes", "1"]);
    assert!(
        file_type(&device).is_char_device(),
        "{} was replaced",
        device.display()
    );

    // A FIFO: what srdh writes arrives at its reader, and it stays a FIFO.
    let fifo = f.path("answers.fifo");
    mkfifo(&fifo);
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(fifo).unwrap())
    };
    let out = srdh_within_a_minute(
        args!["rays", scene, "--res", "8", "-o", fifo],
        std::process::Stdio::null(),
    );
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(file_type(&fifo).is_fifo(), "the FIFO was replaced");
    assert_eq!(reader.join().unwrap(), rays_bytes);

    // A symbolic link: its target is replaced, the link stays; a dangling
    // link's target is created.
    let target = f.write("target.srdh", b"old");
    let link = f.path("link.srdh");
    std::os::unix::fs::symlink("target.srdh", &link).unwrap();
    ok(args!["bake", scene, "-o", link, "--method", "sah"]);
    assert!(file_type(&link).is_symlink());
    assert_eq!(std::fs::read(&target).unwrap(), std::fs::read(&blob).unwrap());
    let dangling = f.path("dangling.rays");
    std::os::unix::fs::symlink("created.rays", &dangling).unwrap();
    ok(args!["rays", scene, "--res", "8", "-o", dangling]);
    assert!(file_type(&dangling).is_symlink());
    assert_eq!(std::fs::read(f.path("created.rays")).unwrap(), rays_bytes);
    // And each command's help says so.
    for command in ["bake", "rays", "trace"] {
        let help = ok(args![command, "--help"]);
        assert!(
            help.contains("FIFO") && help.contains("symbolic link"),
            "srdh {command} --help: {help}"
        );
    }
}

#[cfg(unix)]
#[test]
fn an_output_that_is_an_input_is_refused_and_the_input_kept() {
    let f = Fixture::new();
    let (scene, mesh) = (f.path("scene.toml"), f.path("mesh.obj"));
    let (blob, rays) = f.blob_and_rays();
    let hard_link = f.path("mesh-link.obj");
    std::fs::hard_link(&mesh, &hard_link).unwrap();
    let respelled = f.dir.path().join(".").join("scene.toml");
    let symlink = f.path("rays-link.rays");
    std::os::unix::fs::symlink("a.rays", &symlink).unwrap();
    let before: Vec<Vec<u8>> = [&scene, &mesh, &blob, &rays]
        .map(|p| std::fs::read(p).unwrap())
        .into();
    let is_input = "is the input";
    fails(
        args!["bake", scene, "-o", scene, "--method", "sah"],
        &[is_input, "scene.toml"],
    );
    fails(
        args!["bake", scene, "-o", mesh, "--method", "sah"],
        &[is_input, "mesh.obj"],
    );
    fails(
        args!["bake", scene, "-o", hard_link, "--method", "sah"],
        &[is_input, "mesh.obj"],
    );
    fails(
        args!["bake", scene, "-o", respelled, "--method", "sah"],
        &[is_input],
    );
    fails(
        args!["bake", scene, "-o", rays, "--train-rays", rays],
        &[is_input, "a.rays"],
    );
    fails(args!["trace", blob, rays, "-o", blob], &[is_input, "a.srdh"]);
    fails(args!["trace", blob, rays, "-o", rays], &[is_input, "a.rays"]);
    fails(args!["trace", blob, rays, "-o", symlink], &[is_input, "a.rays"]);
    fails(args!["rays", scene, "-o", scene], &[is_input, "scene.toml"]);
    fails(args!["rays", scene, "-o", mesh], &[is_input, "mesh.obj"]);
    let after: Vec<Vec<u8>> = [&scene, &mesh, &blob, &rays]
        .map(|p| std::fs::read(p).unwrap())
        .into();
    assert!(before == after, "an input changed");
}

#[test]
fn a_full_or_closed_stdout_is_an_error_or_a_quiet_end_never_a_panic() {
    use std::process::Stdio;
    let f = Fixture::new();
    let (blob, rays) = f.blob_and_rays();
    let full = || Stdio::from(std::fs::File::create("/dev/full").unwrap());
    for command in [
        args!["info", blob],
        args!["trace", blob, rays, "--json", "--passes", "1"],
    ] {
        let out = srdh_within_a_minute(command, full());
        one_line_error(
            &out,
            &format!("srdh {command:?} > /dev/full"),
            &["standard output", "No space"],
        );
    }
    // `srdh … | head -1` where head is gone before srdh writes: quiet, status 0.
    for command in [
        args!["info", blob],
        args!["trace", blob, rays, "--passes", "1"],
        args![
            "bake",
            f.path("scene.toml"),
            "-o",
            f.path("b.srdh"),
            "--method",
            "sah"
        ],
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_srdh"))
            .args(command)
            .env("RUST_BACKTRACE", "1")
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        assert!(
            out.status.success() && out.stderr.is_empty(),
            "srdh {command:?} | (closed): status {:?}, stderr {}",
            out.status.code(),
            text(&out.stderr)
        );
    }
}

#[cfg(unix)]
#[test]
fn a_fifo_as_mesh_or_training_rays_is_refused_not_waited_on() {
    let f = Fixture::new();
    let fifo = f.path("fifo");
    mkfifo(&fifo);
    f.write("fifo.toml", TOML.replace("mesh.obj", "fifo"));
    let scene = f.path("scene.toml");
    let out = srdh_within_a_minute(
        args!["bake", f.path("fifo.toml"), "-o", f.path("x.srdh")],
        std::process::Stdio::piped(),
    );
    one_line_error(&out, "bake with a FIFO mesh", &["fifo", "not a regular file"]);
    let out = srdh_within_a_minute(
        args!["bake", scene, "-o", f.path("x.srdh"), "--train-rays", fifo],
        std::process::Stdio::piped(),
    );
    one_line_error(&out, "bake --train-rays FIFO", &["fifo", "not a regular file"]);
    let out = srdh_within_a_minute(
        args!["rays", f.path("fifo.toml"), "-o", f.path("x.rays")],
        std::process::Stdio::piped(),
    );
    one_line_error(&out, "rays with a FIFO mesh", &["fifo", "not a regular file"]);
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

/// `srdh refit` writes the candidate it names as kept, whose cost on the
/// validation rays is the least it printed and what `srdh trace` counts;
/// it refuses blobs of other triangles, saying so.
#[test]
fn refit_keeps_the_cheapest_candidate_and_refuses_blobs_of_other_scenes() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let (srdh_blob, sah_blob) = (f.path("s.srdh"), f.path("s.sah.srdh"));
    ok(args!["bake", scene, "-o", srdh_blob, "--train-res", "8"]);
    ok(args!["bake", scene, "-o", sah_blob, "--method", "sah"]);
    let (new, val) = (f.path("new.rays"), f.path("val.rays"));
    ok(args!["rays", scene, "--res", "12", "--seed", "3", "-o", new]);
    ok(args!["rays", scene, "--res", "9", "--seed", "4", "-o", val]);
    let out_blob = f.path("out.srdh");
    let out = ok(args![
        "refit",
        srdh_blob,
        sah_blob,
        "--rays",
        new,
        "--validate",
        val,
        "-o",
        out_blob
    ]);
    let costs: Vec<f64> = out
        .lines()
        .filter(|l| l.starts_with("  "))
        .map(|l| l.split_whitespace().nth(2).unwrap().parse().unwrap())
        .collect();
    assert_eq!(costs.len(), 10, "{out}");
    let kept = out.lines().find(|l| l.ends_with("<- kept")).unwrap();
    let kept_cost: f64 = kept.split_whitespace().nth(2).unwrap().parse().unwrap();
    assert!(costs.iter().all(|&c| kept_cost <= c), "{out}");
    assert!(out.contains("took") && out.contains(" ms"), "{out}");
    // The written blob costs the validation rays what was printed.
    let blob = read_blob(&out_blob).unwrap();
    let view = BvhView::from_bytes(&blob).unwrap();
    let counts = srdh_build::eval::count(&view, &read_rays(&val).unwrap()).0;
    assert_eq!(format!("{:.3}", counts.cost_per_ray()), format!("{kept_cost:.3}"));
    // Without --validate, half of NEW validates; a run repeats.
    let split = ok(args!["refit", srdh_blob, "--rays", new, "-o", out_blob]);
    assert!(split.contains("split by splitmix64"), "{split}");
    let again = ok(args!["refit", srdh_blob, "--rays", new, "-o", out_blob]);
    let without_ms = |s: &str| {
        s.lines()
            .filter(|l| !l.starts_with("took"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(without_ms(&split), without_ms(&again));
    // A blob of other triangles is refused, and the output kept.
    let before = std::fs::read(&out_blob).unwrap();
    let other = f.path("other.srdh");
    let city = city(300, 1);
    let bvh = build_sah(&city.triangles, &SahConfig::default()).unwrap();
    std::fs::write(&other, encode_blob(bvh.view()).unwrap()).unwrap();
    fails(
        args!["refit", srdh_blob, other, "--rays", new, "-o", out_blob],
        &["other.srdh", "triangles", "different"],
    );
    assert_eq!(std::fs::read(&out_blob).unwrap(), before);
    // The output may not be an input.
    fails(
        args!["refit", srdh_blob, "--rays", new, "-o", srdh_blob],
        &["refusing to overwrite an input"],
    );
}

/// `srdh stability --moves`: every case with every method's ratio in the
/// JSON the issue names, the same on a second run (exact counts), and a
/// chart with its 1.0 and 1.02 lines.
#[test]
fn stability_moves_reports_every_case_and_repeats() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let run = |json: &Path, chart: &Path| {
        ok(args![
            "stability",
            scene,
            "--moves",
            "--test-res",
            "16",
            "--json",
            json,
            "--chart",
            chart
        ])
    };
    let (json, chart) = (f.path("moves.json"), f.path("moves.svg"));
    let out = run(&json, &chart);
    for needle in [
        "unchanged",
        "turn 90°",
        "light 2 moved 20%",
        "light 1 removed",
        "light added",
        "train 4×4",
        "worst case",
    ] {
        assert!(out.contains(needle), "no {needle:?} in {out}");
    }
    let report = read_json(&json);
    assert_eq!(report["scene"], scene_dir_name(&scene).as_str());
    let cases = report["cases"].as_array().unwrap();
    // unchanged, 3 walks, 3 turns, raised, 2 lights × 2 moves, removed, added, 3 training sets.
    assert_eq!(cases.len(), 1 + 3 + 3 + 1 + 4 + 1 + 1 + 3);
    for c in cases {
        assert!(c["case"].is_string() && c["test_rays"].is_u64());
        let best = c["best_fixed"]["cost_per_ray"].as_f64().unwrap();
        assert!(c["best_fixed"]["name"].as_str().unwrap().starts_with("sah-"));
        let methods = c["methods"].as_array().unwrap();
        let names: Vec<&str> = methods.iter().map(|m| m["name"].as_str().unwrap()).collect();
        assert_eq!(names, ["sah-best", "ordered", "srdh", "refit", "select"]);
        for m in methods {
            let (cost, ratio) = (m["cost_per_ray"].as_f64().unwrap(), m["ratio"].as_f64().unwrap());
            if best > 0.0 {
                assert!((ratio - cost / best).abs() < 1e-12, "{c}");
            }
        }
    }
    let (json2, chart2) = (f.path("moves2.json"), f.path("moves2.svg"));
    run(&json2, &chart2);
    assert_eq!(read_json(&json2), report, "a second run differs");
    let svg = std::fs::read_to_string(&chart).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    for needle in ["1.00", "1.02", "select", "refit", "turn 90°"] {
        assert!(svg.contains(needle), "the chart has no {needle:?}");
    }
    // --moves sets its own training sets.
    fails(
        args!["stability", scene, "--moves", "--train-res", "4"],
        &["--train-res"],
    );
}

/// The scene name `srdh` gives `DIR/scene.toml`: its directory's.
fn scene_dir_name(scene: &Path) -> String {
    scene
        .parent()
        .unwrap()
        .file_name()
        .unwrap()
        .to_string_lossy()
        .into_owned()
}

/// `--train-rays` with several files trains on their union: the same blob
/// as one file holding all their rays, in the order given.
#[test]
fn several_training_ray_files_bake_as_their_union() {
    let f = Fixture::new();
    let scene = f.path("scene.toml");
    let (a, b) = (f.path("a.rays"), f.path("b.rays"));
    ok(args!["rays", scene, "--res", "6", "--seed", "1", "-o", a]);
    ok(args!["rays", scene, "--res", "9", "--seed", "2", "-o", b]);
    let mut union = read_rays(&a).unwrap();
    union.extend(read_rays(&b).unwrap());
    let both = f.write("both.rays", encode_rays(&union).unwrap());
    for method in ["ordered", "srdh"] {
        let (from_two, from_one) = (f.path("two.srdh"), f.path("one.srdh"));
        let out = ok(args![
            "bake",
            scene,
            "-o",
            from_two,
            "--method",
            method,
            "--train-rays",
            a,
            b
        ]);
        assert!(
            out.contains(&format!(
                "training rays from {} and {}: {} rays, ",
                a.display(),
                b.display(),
                union.len()
            )),
            "{out}"
        );
        ok(args![
            "bake",
            scene,
            "-o",
            from_one,
            "--method",
            method,
            "--train-rays",
            both
        ]);
        assert_eq!(
            std::fs::read(&from_two).unwrap(),
            std::fs::read(&from_one).unwrap(),
            "{method}"
        );
    }
    // Each file is checked: a missing one is named.
    let missing = f.path("missing.rays");
    fails(
        args!["bake", scene, "-o", f.path("x.srdh"), "--train-rays", a, missing],
        &["missing.rays"],
    );
}
