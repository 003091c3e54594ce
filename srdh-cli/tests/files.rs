//! The `srdh` binary's files: outputs that are devices, FIFOs, links or
//! inputs are never replaced, a full or closed stdout is an error or a
//! quiet end, and a FIFO as an input is refused, not waited on.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

#[macro_use]
mod support;
use support::{fails, ok, one_line_error, text, Fixture, TOML};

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
    let respelled = f.root().join(".").join("scene.toml");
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
