//! Helpers shared by the workspace-level integration tests.

use std::path::PathBuf;

/// The shared test data beside the project (`../shared`), or `None` with a
/// printed note saying the test is skipped. A user's machine has no such
/// folder; CI and developers do.
#[must_use]
pub fn shared_dir(test: &str) -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared");
    if dir.join("FORMATS.md").is_file() {
        Some(dir)
    } else {
        eprintln!("skipping {test}: ../shared (the real scenes and reference answers) is not present");
        None
    }
}

/// The scenes that have reference ray sets, sorted by name.
#[must_use]
pub fn reference_scenes(shared: &std::path::Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(shared.join("rays"))
        .map(|dir| {
            dir.filter_map(Result::ok)
                .filter(|e| e.path().join("eval256.rays").is_file())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    names.sort();
    names
}
