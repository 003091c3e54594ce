//! Replays the fuzz corpus on stable: every file of `fuzz/corpus/<target>/`
//! and, when present, `fuzz/artifacts/<target>/` (crashes libFuzzer found
//! locally) goes through the same body the fuzz binary runs
//! (`srdh_fuzz_logic`), so a fixed crash stays fixed.
//!
//! `cargo test -p srdh-tests --test fuzz_replay -- --ignored` rewrites the
//! committed seeds (`seed-*`) from `srdh_fuzz_logic::seeds`.

use srdh_fuzz_logic::{seeds, Body, TARGETS};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz")
}

fn body(target: &str) -> Body {
    TARGETS
        .iter()
        .find(|(name, _)| *name == target)
        .map(|&(_, body)| body)
        .unwrap_or_else(|| panic!("no fuzz target {target}"))
}

/// Files of `dir`, sorted; none when it does not exist.
fn files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| {
                    p.is_file()
                        && !p
                            .file_name()
                            .is_some_and(|n| n.to_string_lossy().starts_with('.'))
                })
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    files
}

/// Run `target` over its corpus and artifacts; fail naming every input that
/// panics.
fn replay(target: &str) {
    let run = body(target);
    let corpus = files(&fuzz_dir().join("corpus").join(target));
    assert!(!corpus.is_empty(), "fuzz/corpus/{target} has no inputs");
    let artifacts = files(&fuzz_dir().join("artifacts").join(target));
    let mut failed = Vec::new();
    for path in corpus.iter().chain(&artifacts) {
        let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        if catch_unwind(AssertUnwindSafe(|| run(&bytes))).is_err() {
            failed.push(path.display().to_string());
        }
    }
    assert!(
        failed.is_empty(),
        "{target}: {} inputs panic:\n{}",
        failed.len(),
        failed.join("\n")
    );
}

#[test]
fn blob_corpus() {
    replay("blob");
}

#[test]
fn trace_corpus() {
    replay("trace");
}

#[test]
fn refit_corpus() {
    replay("refit");
}

#[test]
fn bake_corpus() {
    replay("bake");
}

#[test]
fn scene_corpus() {
    replay("scene");
}

#[test]
fn gltf_corpus() {
    replay("gltf");
}

#[test]
fn every_target_is_replayed() {
    let names: Vec<&str> = TARGETS.iter().map(|(name, _)| *name).collect();
    assert_eq!(
        names,
        ["blob", "trace", "refit", "bake", "scene", "gltf"],
        "add a replay test for the new target"
    );
}

/// The seeds, straight from their generators (so a seed the corpus lacks,
/// or one whose generator changed, is still exercised), and small.
#[test]
fn seeds_pass_and_are_small() {
    for seed in seeds::all() {
        assert!(
            seed.bytes.len() <= 4096,
            "{}/{} is {} bytes",
            seed.target,
            seed.name,
            seed.bytes.len()
        );
        body(seed.target)(&seed.bytes);
    }
}

/// The committed seeds are their generators' bytes today: a seed left from
/// an older blob format would start the fuzzer on inputs the validator
/// refuses at the version check.
#[test]
fn committed_seeds_are_current() {
    let bless = "cargo test -p srdh-tests --test fuzz_replay -- --ignored write_seed_corpus";
    let generated = seeds::all();
    for seed in &generated {
        let path = fuzz_dir().join("corpus").join(seed.target).join(&seed.name);
        let committed = std::fs::read(&path).unwrap_or_default();
        assert!(
            committed == seed.bytes,
            "fuzz/corpus/{}/{} is stale or missing: {bless}",
            seed.target,
            seed.name
        );
    }
    for (target, _) in TARGETS {
        for path in files(&fuzz_dir().join("corpus").join(target)) {
            let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default();
            assert!(
                !name.starts_with("seed-") || generated.iter().any(|s| s.target == target && s.name == name),
                "fuzz/corpus/{target}/{name} has no generator in srdh_fuzz_logic::seeds: delete it"
            );
        }
    }
}

#[test]
fn bake_inputs_round_trip() {
    for seed in seeds::all().iter().filter(|s| s.target == "bake") {
        let case = srdh_fuzz_logic::BakeCase::decode(&seed.bytes);
        assert_eq!(case.encode(), seed.bytes, "{}", seed.name);
    }
}

#[test]
#[ignore = "writes fuzz/corpus/*/seed-*; run on purpose"]
fn write_seed_corpus() {
    for seed in seeds::all() {
        let dir = fuzz_dir().join("corpus").join(seed.target);
        std::fs::create_dir_all(&dir).expect("create the corpus folder");
        std::fs::write(dir.join(&seed.name), &seed.bytes).expect("write a seed");
    }
}
