//! # srdh-build
//!
//! Everything that happens offline, with `std`: loading scenes (OBJ and
//! glTF meshes, `scene.toml`), making shadow rays, building SAH and SRDH
//! trees, choosing kernels, and writing blobs that `srdh-core` maps and
//! traces. The research harness (benchmarks, stability studies, procedural
//! cities, the demo scene) is the `srdh-eval` crate, which a bake does not
//! compile.
//!
//! ## Quick start
//!
//! Bake triangles for the shadow rays a renderer traces, encode the tree as
//! a blob, validate it once as a [`srdh_core::BvhView`], and trace:
//!
//! ```
//! use srdh_build::{bake_with_rays, encode_blob, BakeConfig, Ray, Triangle};
//! use srdh_core::{occluded, occluded_brute_force, BvhView};
//!
//! // A floor, and a panel above its middle.
//! let triangles = [
//!     Triangle::new([-4.0, 0.0, -4.0], [4.0, 0.0, -4.0], [4.0, 0.0, 4.0]),
//!     Triangle::new([-4.0, 0.0, -4.0], [4.0, 0.0, 4.0], [-4.0, 0.0, 4.0]),
//!     Triangle::new([-1.0, 2.0, -1.0], [1.0, 2.0, -1.0], [0.0, 2.0, 1.0]),
//! ];
//! // Shadow rays from points of the floor to a light overhead: `t` runs
//! // from 0 at the point to 1 at the light.
//! let light = [0.0f32, 5.0, 0.0];
//! let rays: Vec<Ray> = (0..64)
//!     .map(|i| {
//!         let from = [(i % 8) as f32 - 3.5, 1e-3, (i / 8) as f32 - 3.5];
//!         let to_light = [light[0] - from[0], light[1] - from[1], light[2] - from[2]];
//!         Ray::new(from, to_light, 0.0, 1.0 - 1e-4)
//!     })
//!     .collect();
//! let bvh = bake_with_rays(&triangles, &rays, &BakeConfig::default())?;
//! // The bytes `write_blob` would write; a renderer maps them and checks
//! // them once.
//! let blob = encode_blob(bvh.view())?;
//! let view = BvhView::from_bytes(&blob)?;
//! for ray in &rays {
//!     assert_eq!(occluded(&view, ray), occluded_brute_force(&triangles, ray));
//! }
//! assert!(rays.iter().any(|r| occluded(&view, r)) && !rays.iter().all(|r| occluded(&view, r)));
//! # Ok::<(), srdh_build::Error>(())
//! ```
//!
//! From files: a mesh (`.obj`, `.gltf`, `.glb`) or a `scene.toml`, the rays
//! from a `*.rays` file, and the blob written atomically. Every error
//! converts into [`Error`], so `?` works throughout:
//!
//! ```no_run
//! use srdh_build::{bake_with_rays, read_rays, write_blob, BakeConfig, SceneFile};
//!
//! let scene = SceneFile::load("level.glb")?;
//! let rays = read_rays("level.rays")?;
//! let bvh = bake_with_rays(&scene.triangles, &rays, &BakeConfig::default())?;
//! write_blob("level.srdh", &bvh)?;
//! # Ok::<(), srdh_build::Error>(())
//! ```
//!
//! An indexed mesh bakes with [`bake_indexed`]; a scene with a camera and
//! lights can render its own training rays ([`bake()`]).
//!
//! Whole programs, each run by `cargo test`: `cargo run -p srdh-build
//! --example bake_and_trace` (bake, write, map, trace a batch on every
//! core), `--example engine` (an owned handle, an alpha-test filter, a
//! refit when the light moves), and the workspace's `examples/firmware`
//! crate (a blob baked by a build script, embedded, traced without
//! allocating).
//!
//! ## The layers
//!
//! A bake calls down through these, and no module imports one above it:
//!
//! - [`mod@bake`]: the entry points ([`bake()`], [`bake_with_rays`],
//!   [`bake_indexed`]), which dispatch by [`Method`] to
//! - [`auto`], which prices the candidate models on validation rays and
//!   keeps the smallest worth it, using [`refit`] (an existing tree's
//!   kernels re-chosen for new rays);
//! - the three stages (a private module): the [`sah`] tree, the
//!   [`allhits`] record of every hit, and the [`srdh`] build (`top` →
//!   `shape` → `two_level` → `price` → `config`), then [`kernels`], the
//!   bottom-up kernel choice;
//! - their parts: the binned-SAH steps both builds partition with
//!   (`binning`), the stage-1 subtrees the SRDH build copies (`earlier`),
//!   the typed [`error`]s, the [`tree`] and its 4-wide collapse ([`wide`]).
//!
//! Beside them: [`BakeConfig`] and the blob's [`provenance`]; input
//! ([`scene`] with its OBJ and glTF loaders, [`input`], [`raygen`] and
//! [`closest`] for pre-rendered shadow rays, [`rayfile`]); output
//! ([`blob`], [`atomic`]); and [`instances`], a top level over baked blobs.
#![warn(missing_docs)]

mod aabb;
pub mod allhits;
pub mod atomic;
pub mod auto;
pub mod bake;
mod binning;
pub mod blob;
pub mod closest;
mod config;
mod earlier;
pub mod error;
pub mod input;
pub mod instances;
pub mod kernels;
pub mod provenance;
pub mod rayfile;
pub mod raygen;
pub mod refit;
mod report;
pub mod sah;
pub mod scene;
pub mod srdh;
mod stages;
pub mod tree;
pub mod wide;

pub use bake::{bake, bake_indexed, bake_with_rays, indexed_triangles, BakeConfig, Method};
pub use blob::{encode_blob, read_blob, write_blob, BlobBytes, BlobReadError, BlobWriteError};
pub use error::{BuildError, ConfigConflict, ConfigError, IndexError};
pub use rayfile::{read_occ, read_rays, write_occ, write_rays, FormatError, RayFileError};
/// The glTF loader, a scene format beside OBJ, at its old path.
pub use scene::gltf;
pub use scene::gltf::{load_gltf, GltfError};
pub use scene::{load_mesh, load_obj, Camera, Light, Scene, SceneError, SceneFile};
pub use srdh_core::{Ray, Triangle};
pub use tree::{Bvh, BvhError};

/// Any error of this crate: each module's error converts into it, so `?`
/// works in code that loads, bakes and writes.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A scene or mesh could not be loaded.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A tree could not be built.
    #[error(transparent)]
    Build(#[from] BuildError),
    /// An indexed mesh refers to a position it does not have.
    #[error(transparent)]
    Index(#[from] IndexError),
    /// A tree broke an invariant.
    #[error(transparent)]
    Tree(#[from] BvhError),
    /// A blob could not be written.
    #[error(transparent)]
    BlobWrite(#[from] BlobWriteError),
    /// A blob file could not be read.
    #[error(transparent)]
    BlobRead(#[from] BlobReadError),
    /// Bytes are not a valid blob ([`srdh_core::BvhView::from_bytes`]).
    #[error(transparent)]
    Blob(#[from] srdh_core::BlobError),
    /// A ray or answer file could not be read or written.
    #[error(transparent)]
    RayFile(#[from] RayFileError),
    /// Bytes are not a valid ray or answer file.
    #[error(transparent)]
    RayFormat(#[from] FormatError),
    /// A refit failed.
    #[error(transparent)]
    Refit(#[from] refit::RefitError),
}
