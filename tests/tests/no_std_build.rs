//! The no_std build is real: `tools/no_std_consumer`, a `#![no_std]` cdylib
//! with `panic = "abort"` and no allocator, builds and links against
//! `srdh-core` (a `std` or `alloc` anywhere in its dependency graph would
//! fail the link). On Linux the library is then loaded and its exported
//! function must answer exactly as `occluded` does. Where rustup has the
//! bare-metal target `thumbv7em-none-eabihf` (Cortex-M4F, no OS), the
//! consumer is also built for it, as a static library.

use std::ffi::OsString;
use std::path::PathBuf;
use std::process::Command;

fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The cargo running this test, or `None` (with a printed note).
fn cargo() -> Option<OsString> {
    let cargo = std::env::var_os("CARGO").or_else(|| option_env!("CARGO").map(Into::into));
    if cargo.is_none() {
        eprintln!("skipping the no_std build: CARGO is not set (run this test through cargo)");
    }
    cargo
}

/// The bare-metal target the consumer is also built for.
const BARE_METAL: &str = "thumbv7em-none-eabihf";

/// Build the consumer as a static library for [`BARE_METAL`], where rustup
/// has that target's standard library (`rustup target add
/// thumbv7em-none-eabihf`); says so and passes where it has not.
#[test]
fn no_std_consumer_builds_for_a_bare_metal_target() {
    let Some(cargo) = cargo() else {
        return;
    };
    let installed = Command::new("rustup")
        .args(["target", "list", "--installed"])
        .output()
        .map(|out| {
            String::from_utf8_lossy(&out.stdout)
                .lines()
                .any(|l| l.trim() == BARE_METAL)
        })
        .unwrap_or(false);
    if !installed {
        eprintln!(
            "skipping the {BARE_METAL} build: the target is not installed (rustup target add {BARE_METAL})"
        );
        return;
    }
    let root = workspace_root();
    let target = root.join("target").join("no_std_consumer");
    let output = Command::new(&cargo)
        .current_dir(&root)
        .args([
            "rustc",
            "--manifest-path",
            "tools/no_std_consumer/Cargo.toml",
            "--release",
        ])
        .args(["--target", BARE_METAL, "--crate-type", "staticlib"])
        .env("CARGO_TARGET_DIR", &target)
        .output()
        .expect("cargo runs");
    assert!(
        output.status.success(),
        "the no_std consumer failed to build for {BARE_METAL}:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let library = target
        .join(BARE_METAL)
        .join("release")
        .join("libsrdh_no_std_consumer.a");
    let bytes = std::fs::read(&library).unwrap_or_else(|e| panic!("{}: {e}", library.display()));
    assert!(
        bytes.starts_with(b"!<arch>\n"),
        "{} is not an archive",
        library.display()
    );
    let export = b"srdh_occluded";
    assert!(
        bytes.windows(export.len()).any(|w| w == export),
        "{} does not define srdh_occluded",
        library.display()
    );
}

/// Build the consumer as its README says, into its own target directory
/// under the workspace's; returns the library's path, or `None` (with a
/// printed note) when there is no cargo to run.
fn build_consumer() -> Option<PathBuf> {
    let cargo = cargo()?;
    let root = workspace_root();
    let target = root.join("target").join("no_std_consumer");
    let output = Command::new(&cargo)
        .current_dir(&root)
        .args([
            "build",
            "--manifest-path",
            "tools/no_std_consumer/Cargo.toml",
            "--release",
        ])
        .env("CARGO_TARGET_DIR", &target)
        .output()
        .expect("cargo runs");
    assert!(
        output.status.success(),
        "the no_std consumer failed to build:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let name = format!(
        "{}srdh_no_std_consumer{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    let library = target.join("release").join(name);
    assert!(library.is_file(), "{} was not built", library.display());
    Some(library)
}

#[test]
fn no_std_consumer_builds_links_and_answers() {
    let Some(library) = build_consumer() else {
        return;
    };
    let bytes = std::fs::read(&library).unwrap();
    let export = b"srdh_occluded";
    assert!(
        bytes.windows(export.len()).any(|w| w == export),
        "{} does not export srdh_occluded",
        library.display()
    );
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    loaded::check_answers(&library);
}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
mod loaded {
    use srdh_build::blob::{encode_blob, BlobBytes};
    use srdh_build::sah::SahConfig;
    use srdh_core::{occluded, Ray};
    use srdh_tests::{build, random_ray, random_soup, Rng};
    use std::ffi::{c_char, c_int, c_void, CString};
    use std::os::unix::ffi::OsStrExt;
    use std::path::Path;

    extern "C" {
        fn dlopen(filename: *const c_char, flags: c_int) -> *mut c_void;
        fn dlsym(handle: *mut c_void, symbol: *const c_char) -> *mut c_void;
        fn dlerror() -> *const c_char;
    }
    const RTLD_NOW: c_int = 2;
    const RTLD_LOCAL: c_int = 0;

    type Occluded = unsafe extern "C" fn(*const u8, usize, *const f32) -> i32;

    fn last_error() -> String {
        // SAFETY: `dlerror` returns null or a NUL-terminated string.
        let message = unsafe { dlerror() };
        if message.is_null() {
            return "unknown error".into();
        }
        // SAFETY: non-null, NUL-terminated, valid until the next dl call.
        unsafe { std::ffi::CStr::from_ptr(message) }
            .to_string_lossy()
            .into_owned()
    }

    pub fn check_answers(library: &Path) {
        let path = CString::new(library.as_os_str().as_bytes()).unwrap();
        // SAFETY: a NUL-terminated path; `RTLD_NOW` resolves every symbol up
        // front, so an unresolved one fails here rather than later. The
        // library has no initialisers. It is never unloaded.
        let handle = unsafe { dlopen(path.as_ptr(), RTLD_NOW | RTLD_LOCAL) };
        assert!(
            !handle.is_null(),
            "dlopen {}: {}",
            library.display(),
            last_error()
        );
        // SAFETY: a valid handle and a NUL-terminated name.
        let symbol = unsafe { dlsym(handle, c"srdh_occluded".as_ptr()) };
        assert!(!symbol.is_null(), "dlsym: {}", last_error());
        // SAFETY: the consumer exports `srdh_occluded` with exactly this
        // signature.
        let srdh_occluded: Occluded = unsafe { std::mem::transmute::<*mut c_void, Occluded>(symbol) };

        let mut rng = Rng::new(31);
        let triangles = random_soup(&mut rng, 500, 10.0);
        let bvh = build(&triangles, &SahConfig::default());
        let blob = encode_blob(bvh.view()).unwrap();
        let call = |blob: &[u8], ray: &Ray| {
            let ray: [f32; 8] = bytemuck::cast(*ray);
            // SAFETY: both pointers are valid for the lengths given.
            unsafe { srdh_occluded(blob.as_ptr(), blob.len(), ray.as_ptr()) }
        };
        let mut hits = 0;
        for _ in 0..1000 {
            let ray = random_ray(&mut rng, &triangles, 15.0);
            let expected = i32::from(occluded(&bvh.view(), &ray));
            assert_eq!(call(&blob, &ray), expected, "{ray:?}");
            hits += expected;
        }
        assert!(hits > 100 && hits < 900, "{hits}");
        // Invalid blobs and null pointers are reported, not traced.
        let ray = Ray::new([0.0; 3], [1.0, 0.0, 0.0], 0.0, 1.0);
        let mut corrupt = BlobBytes::with_capacity(blob.len());
        corrupt.extend_from_slice(&blob);
        corrupt[40] ^= 1;
        assert_eq!(call(&corrupt, &ray), -2);
        assert_eq!(call(&blob[..blob.len() - 1], &ray), -2);
        // SAFETY: null pointers are documented as allowed.
        assert_eq!(
            unsafe { srdh_occluded(std::ptr::null(), 0, [0.0f32; 8].as_ptr()) },
            -1
        );
        // SAFETY: as above.
        assert_eq!(
            unsafe { srdh_occluded(blob.as_ptr(), blob.len(), std::ptr::null()) },
            -1
        );
    }
}
