//! The scene that `build.rs` bakes into `OUT_DIR` and `tests/embed.rs`
//! compiles in with `srdh_core::include_blob!` (both include this file with
//! `#[path]`): a small procedural city with the default SRDH bake, so the
//! embedded blob is always of the current format and none is committed.

use srdh_build::bake::{bake, BakeConfig};
use srdh_build::error::BuildError;
use srdh_build::scene::Scene;
use srdh_build::tree::Bvh;
use srdh_eval::procedural::city;

/// The blob's file name in `OUT_DIR`; a macro, so that `concat!` can use it.
#[allow(unused_macros)]
macro_rules! embedded_blob_name {
    () => {
        "embedded_city.srdh"
    };
}
#[allow(unused_imports)]
pub(crate) use embedded_blob_name;

/// The city: a few buildings, its camera and three lights.
pub fn scene() -> Scene {
    city(1500, 27)
}

/// The scene's default bake, the tree the blob holds.
pub fn baked(scene: &Scene) -> Result<Bvh, BuildError> {
    bake(scene, &BakeConfig::default())
}
