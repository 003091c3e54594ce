//! What the `srdh` binary's test files share: running it, and checking that
//! it succeeds, or fails with one line that says what and where.
#![allow(dead_code, unused_macros)]

use srdh_build::blob::read_blob;
use srdh_build::rayfile::read_rays;
use srdh_build::scene::Scene;
use srdh_core::{occluded_brute_force, BvhView};
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Run `srdh` with backtraces enabled, so a panic could not hide one.
pub fn srdh<I, S>(args: I) -> Output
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

pub fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// `srdh args` succeeds; its stdout.
pub fn ok<I, S>(args: I) -> String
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
pub fn fails(args: &[&OsStr], needles: &[&str]) {
    one_line_error(&srdh(args), &format!("srdh {args:?}"), needles);
}

/// `out`, of the command `command`, is what [`fails`] asks for.
pub fn one_line_error(out: &Output, command: &str, needles: &[&str]) {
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
    ($($a:expr),* $(,)?) => { &[$(::std::ffi::OsStr::new(&$a)),*][..] };
}

/// A temporary folder a test writes its inputs into, removed when dropped.
pub struct TempFiles {
    dir: tempfile::TempDir,
}

impl TempFiles {
    /// An empty folder.
    pub fn new() -> TempFiles {
        TempFiles {
            dir: tempfile::tempdir().unwrap(),
        }
    }

    /// The folder.
    pub fn root(&self) -> &Path {
        self.dir.path()
    }

    /// The path of `name` in the folder.
    pub fn path(&self, name: &str) -> PathBuf {
        self.root().join(name)
    }

    /// Write `bytes` to `name` in the folder; its path.
    pub fn write(&self, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
        let path = self.path(name);
        std::fs::write(&path, bytes).unwrap();
        path
    }
}

/// The tree of a blob, every part but its provenance, as bytes: two bakes
/// of one tree compare equal though they record different commands.
pub fn tree_of_bytes(blob: &[u8]) -> [Vec<u8>; 4] {
    let mut aligned = srdh_build::blob::BlobBytes::with_capacity(blob.len());
    aligned.extend_from_slice(blob);
    let view = srdh_core::BvhView::from_bytes(&aligned).unwrap();
    [
        bytemuck::cast_slice(view.nodes()).to_vec(),
        bytemuck::cast_slice(view.triangles()).to_vec(),
        bytemuck::cast_slice(view.ids()).to_vec(),
        bytemuck::cast_slice(view.wide_nodes()).to_vec(),
    ]
}

/// [`tree_of_bytes`] of the blob file at `path`.
pub fn tree_of(path: &Path) -> [Vec<u8>; 4] {
    let bytes = srdh_build::blob::read_blob(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    tree_of_bytes(&bytes)
}

/// The JSON document in the file at `path`.
pub fn read_json(path: &Path) -> serde_json::Value {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_slice(&bytes).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The SVG document in the file at `path`, asserted to be one whole.
pub fn read_svg(path: &Path) -> String {
    let svg = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
        "{} is not an SVG document",
        path.display()
    );
    svg
}

/// The provenance lines of the blob at `path` (see `srdh_build::provenance`).
pub fn provenance_of(path: &Path) -> String {
    let bytes = read_blob(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    BvhView::from_bytes(&bytes).unwrap().provenance().to_owned()
}

/// A small scene: a floor, a floating box that shadows it, a tilted quad.
pub const OBJ: &str = "\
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

pub const TOML: &str = r#"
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

/// The small scene's files, and whatever a test writes beside them.
pub struct Fixture {
    files: TempFiles,
}

impl std::ops::Deref for Fixture {
    type Target = TempFiles;
    fn deref(&self) -> &TempFiles {
        &self.files
    }
}

impl Fixture {
    pub fn new() -> Fixture {
        let files = TempFiles::new();
        files.write("mesh.obj", OBJ);
        files.write("scene.toml", TOML);
        Fixture { files }
    }

    /// A blob of the scene and a ray set for it.
    pub fn blob_and_rays(&self) -> (PathBuf, PathBuf) {
        let (scene, blob, rays) = (self.path("scene.toml"), self.path("a.srdh"), self.path("a.rays"));
        if !blob.exists() {
            ok(args!["bake", scene, "-o", blob, "--method", "sah"]);
            ok(args!["rays", scene, "--res", "8", "-o", rays]);
        }
        (blob, rays)
    }
}

/// The brute-force answer of every ray of `rays` against the scene's
/// triangles, as `*.occ` bytes.
pub fn brute_force(scene: &Path, rays: &Path) -> Vec<u8> {
    let scene = Scene::load(scene).unwrap();
    read_rays(rays)
        .unwrap()
        .iter()
        .map(|r| u8::from(occluded_brute_force(&scene.triangles, r)))
        .collect()
}

/// `srdh bake`'s `NAME COST, NAME COST, …` list (a name may hold spaces).
pub fn named_costs(list: &str) -> Vec<(&str, f64)> {
    list.split(", ")
        .map(|item| {
            let (name, cost) = item.rsplit_once(' ').unwrap_or_else(|| panic!("{item}"));
            (name, cost.parse().unwrap_or_else(|_| panic!("{item}")))
        })
        .collect()
}

/// The scene name `srdh` gives `DIR/scene.toml`: its directory's.
pub fn scene_dir_name(scene: &Path) -> String {
    scene
        .parent()
        .unwrap()
        .file_name()
        .unwrap()
        .to_string_lossy()
        .into_owned()
}
