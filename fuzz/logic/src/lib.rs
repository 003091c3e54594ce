//! The bodies of the srdh fuzz targets ("hostile input never crashes").
//!
//! Each target is one function from bytes to nothing that panics when an
//! invariant breaks. The libFuzzer binaries (`fuzz/fuzz_targets/*.rs`, built
//! by `cargo +nightly fuzz`) are one-line shells around them, and the main
//! workspace's replay test (`tests/tests/fuzz_replay.rs`, stable) runs every
//! file of `fuzz/corpus/<target>/` (and `fuzz/artifacts/<target>/`) through
//! the same function, so a crash found once stays a regression test.
//!
//! | target  | input | asserts |
//! |---------|-------|---------|
//! | [`blob`]  | a control byte and blob bytes | validation never panics; an accepted tree traces as brute force does, round-trips through the writer; a misaligned buffer is refused as such |
//! | [`trace`] | ray bit patterns | on fixed valid blobs: `occluded` = brute force = exact arithmetic (where it decides), counted = reference, visits ≤ nodes |
//! | [`refit`] | a control byte, rays | on fixed valid blobs: the run-time refit refuses too little scratch leaving the blob as it was, and otherwise gives a valid blob with the same answers, no costlier than any fixed order, byte for byte the library's refit |
//! | [`bake`]  | a soup on an integer grid, rays, build parameters | SAH, SRDH, `ordered`, `srdh_stage`, `bake` and `bake_with_rays` succeed exactly when the parameters are valid, and every tree answers as brute force; all-hits is exact |
//! | [`scene`] | `scene.toml` text, a NUL, OBJ text | parsing gives an error or a valid scene, never a panic; a valid scene bakes |
//! | [`gltf`]  | `.gltf` or `.glb` bytes | loading gives an error or finite triangles in range, never a panic |

mod bake;
mod blob;
mod check;
pub mod exact;
mod gltf;
mod input;
mod refit;
mod scene;
pub mod seeds;
mod trace;

pub use bake::{bake, BakeCase, RayCase};
pub use blob::blob;
pub use gltf::gltf;
pub use refit::refit;
pub use scene::scene;
pub use trace::{encode_rays, trace};

/// A fuzz target's body.
pub type Body = fn(&[u8]);

/// Every target: the name of its fuzz binary and corpus folder, and its body.
pub const TARGETS: [(&str, Body); 6] = [
    ("blob", blob),
    ("trace", trace),
    ("refit", refit),
    ("bake", bake),
    ("scene", scene),
    ("gltf", gltf),
];
