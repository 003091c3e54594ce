//! Bakes the scene of `embedded_scene.rs` with srdh-build into
//! `OUT_DIR/embedded_city.srdh`, for `tests/embed.rs` to embed. Cargo runs
//! this again whenever srdh-build (and so the blob format) changes.

#[path = "embedded_scene.rs"]
mod embedded_scene;

use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=embedded_scene.rs");
    let out_dir = PathBuf::from(std::env::var_os("OUT_DIR").ok_or("cargo sets OUT_DIR for build scripts")?);
    let bvh = embedded_scene::baked(&embedded_scene::scene())?;
    srdh_build::blob::write_blob(out_dir.join(embedded_scene::embedded_blob_name!()), &bvh)?;
    Ok(())
}
