//! Crash safety of `srdh bake`: a bake killed with SIGKILL at any moment
//! leaves the output path holding the previous blob byte for byte (or
//! nothing, if there was none) or, if it got that far, the complete new blob;
//! never a part. What a kill during the final write leaves behind is a hidden
//! `.NAME.XXXXXX.tmp`, which is never at the output path and which the next
//! bake to that output removes once it is stale.

use srdh_build::blob::read_blob;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::thread::sleep;
use std::time::{Duration, Instant, SystemTime};

/// Big enough that a bake takes a couple of seconds in the test profile.
const BIG: &str = "city:1M";

fn bake(scene: &str, method: &str, output: &Path) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_srdh"));
    command
        .args(["bake", "--procedural", scene, "--method", method, "-o"])
        .arg(output)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    command
}

fn run_ok(mut command: Command) -> String {
    let out = command.output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The hidden temporaries of `out.srdh` in `dir`.
fn temporaries(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut found: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let name = p.file_name().unwrap().to_string_lossy();
            name.starts_with(".out.srdh.") && name.ends_with(".tmp")
        })
        .collect();
    found.sort();
    found
}

/// Everything in `dir` is one of `allowed` or a temporary of `out.srdh`.
fn assert_nothing_else(dir: &Path, allowed: &[&str]) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        let temporary = name.starts_with(".out.srdh.") && name.ends_with(".tmp");
        assert!(
            temporary || allowed.contains(&name.as_str()),
            "unexpected file {name}"
        );
    }
}

/// What one kill found.
#[derive(Debug, PartialEq, Eq, PartialOrd, Ord, Clone, Copy)]
enum Outcome {
    /// Killed while running; the output is the previous blob (or absent).
    KilledOldKept,
    /// Killed while running, with a temporary left behind.
    KilledTemporaryLeft,
    /// Killed after the rename, before the process exited (it prints its
    /// report and frees the tree): the output is the complete new blob.
    KilledAfterRename,
    /// The bake finished before the kill: the output is the new blob.
    Finished,
}

/// When to kill a bake.
#[derive(Clone, Copy, Debug)]
enum Trigger {
    /// This long after starting it.
    After(Duration),
    /// This long after its temporary file appears (during the final write).
    TemporaryPlus(Duration),
}

/// Start the big bake into `out`, SIGKILL it at `trigger` if it is still
/// running, and check what is at `out`: `previous` (`None`: nothing), or the
/// complete new blob `full`.
fn kill_at(trigger: Trigger, out: &Path, previous: Option<&[u8]>, full: &[u8]) -> Outcome {
    let dir = out.parent().unwrap();
    let before = temporaries(dir);
    let mut child: Child = bake(BIG, "srdh", out).spawn().unwrap();
    match trigger {
        Trigger::After(delay) => sleep(delay),
        Trigger::TemporaryPlus(delay) => {
            while child.try_wait().unwrap().is_none() && temporaries(dir).len() == before.len() {
                sleep(Duration::from_micros(500));
            }
            sleep(delay);
        }
    }
    let running = child.try_wait().unwrap().is_none();
    if running {
        // `Child::kill` is SIGKILL on Unix: no destructor, no cleanup runs.
        child.kill().unwrap();
    }
    let status = child.wait().unwrap();
    let finished = status.success();
    assert!(finished || running, "the bake failed on its own: {status:?}");
    let now = std::fs::read(out).ok();
    if finished {
        assert_eq!(
            now.as_deref(),
            Some(full),
            "a finished bake must leave the new blob"
        );
    } else if now.as_deref() != Some(full) {
        assert_eq!(
            now.as_deref(),
            previous,
            "killed at {trigger:?}: the output must be the previous blob (or absent) or the complete new one"
        );
    }
    let renamed = !finished && now.as_deref() == Some(full) && previous != Some(full);
    if let Some(bytes) = &now {
        assert!(srdh_core::BvhView::from_bytes(&aligned(bytes)).is_ok());
    }
    // No partial file is mistaken for a blob: every leftover is hidden,
    // named as a temporary, and not a valid blob unless it is the complete
    // new one (killed between the sync and the rename).
    let left: Vec<_> = temporaries(dir)
        .into_iter()
        .filter(|t| !before.contains(t))
        .collect();
    for temporary in &left {
        let bytes = std::fs::read(temporary).unwrap();
        assert!(
            read_blob(temporary).is_err() || bytes == full,
            "{} is a different valid blob",
            temporary.display()
        );
    }
    assert_nothing_else(dir, &["out.srdh", "full.srdh"]);
    match (finished, renamed, left.is_empty()) {
        (true, _, _) => Outcome::Finished,
        (false, true, _) => Outcome::KilledAfterRename,
        (false, false, true) => Outcome::KilledOldKept,
        (false, false, false) => Outcome::KilledTemporaryLeft,
    }
}

fn aligned(bytes: &[u8]) -> srdh_build::blob::BlobBytes {
    let mut blob = srdh_build::blob::BlobBytes::with_capacity(bytes.len());
    blob.extend_from_slice(bytes);
    blob
}

/// The seconds a bake's stdout reports for the write.
fn write_seconds(stdout: &str) -> f64 {
    // "load 0.016 s, bake 1.887 s, write 0.116 s"
    stdout
        .split(", write ")
        .nth(1)
        .and_then(|rest| rest.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no write time in {stdout:?}"))
}

#[test]
fn a_killed_bake_leaves_the_previous_blob_or_the_complete_new_one() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.srdh");
    let full_path = dir.path().join("full.srdh");

    // The previous blob, and the complete result of the big bake (bakes are
    // deterministic, so a finished bake writes exactly these bytes).
    run_ok(bake("city:1000", "sah", &out));
    let previous = std::fs::read(&out).unwrap();
    let start = Instant::now();
    let stdout = run_ok(bake(BIG, "srdh", &full_path));
    let total = start.elapsed();
    let full = std::fs::read(&full_path).unwrap();
    assert_ne!(previous, full);
    let write = Duration::from_secs_f64(write_seconds(&stdout));

    // Kills spread over the bake, then some during the final write, while
    // the temporary exists (for some 50 ms of a 2 s bake).
    let mut triggers: Vec<Trigger> = [0.0, 0.05, 0.25, 0.5, 0.75, 0.95]
        .iter()
        .map(|f| Trigger::After(total.mul_f64(*f)))
        .collect();
    for ms in [0, 5, 15] {
        triggers.push(Trigger::TemporaryPlus(Duration::from_millis(ms)));
    }
    let mut outcomes = Vec::new();
    for trigger in &triggers {
        std::fs::write(&out, &previous).unwrap();
        outcomes.push(kill_at(*trigger, &out, Some(&previous), &full));
    }
    // With no previous blob, a killed bake leaves no output at all, whether
    // killed while building or while writing.
    for trigger in [
        Trigger::After(total.mul_f64(0.5)),
        Trigger::TemporaryPlus(Duration::ZERO),
    ] {
        if out.exists() {
            std::fs::remove_file(&out).unwrap();
        }
        triggers.push(trigger);
        outcomes.push(kill_at(trigger, &out, None, &full));
    }
    std::fs::write(&out, &previous).unwrap();
    let left = temporaries(dir.path());
    eprintln!(
        "bake {:.2} s (write {:.2} s); {} temporaries left after SIGKILL; outcomes:",
        total.as_secs_f64(),
        write.as_secs_f64(),
        left.len()
    );
    for (trigger, outcome) in triggers.iter().zip(&outcomes) {
        eprintln!("  {trigger:?}: {outcome:?}");
    }
    // Only kills before the rename test that the old blob survives.
    let killed = outcomes
        .iter()
        .filter(|o| matches!(o, Outcome::KilledOldKept | Outcome::KilledTemporaryLeft))
        .count();
    assert!(killed >= 5, "too few kills hit a running bake: {outcomes:?}");
    if !outcomes.contains(&Outcome::KilledTemporaryLeft) {
        eprintln!("note: no kill landed inside the final write this time");
    }

    // The next bake removes stale temporaries of its output (made stale here
    // by backdating them), and keeps a fresh one, which may belong to a bake
    // that is still running.
    let stale = dir.path().join(".out.srdh.Stale1.tmp");
    std::fs::write(&stale, &full[..full.len() / 2]).unwrap();
    let fresh = dir.path().join(".out.srdh.Fresh1.tmp");
    std::fs::write(&fresh, b"a bake in progress").unwrap();
    let hour_ago = SystemTime::now() - Duration::from_secs(3600);
    for temporary in temporaries(dir.path()) {
        if temporary != fresh {
            let file = std::fs::File::options().write(true).open(&temporary).unwrap();
            file.set_modified(hour_ago).unwrap();
        }
    }
    let stdout = run_ok(bake("city:1000", "sah", &out));
    for temporary in left.iter().chain([&stale]) {
        assert!(!temporary.exists(), "{} survived", temporary.display());
        assert!(
            stdout.contains(&format!("removed {}", temporary.display())),
            "{stdout}"
        );
    }
    assert_eq!(temporaries(dir.path()), [fresh]);
    assert_eq!(std::fs::read(&out).unwrap(), previous);
}
