//! # srdh-build
//!
//! Everything that happens offline, with `std`: loading scenes, making shadow
//! rays, building SAH and SRDH trees, choosing kernels, evaluating them, and
//! writing blobs that `srdh-core` maps and traces.
#![warn(missing_docs)]

pub mod allhits;
pub mod atomic;
pub mod bake;
pub mod bench;
pub mod blob;
pub mod closest;
pub mod compare;
pub mod demo;
pub mod eval;
pub mod input;
pub mod kernels;
pub mod moves;
pub mod parallel;
pub mod procedural;
pub mod rayfile;
pub mod raygen;
pub mod refit;
pub mod render;
pub mod sah;
pub mod scene;
pub mod srdh;
pub mod stability;
pub mod tree;
pub mod wide;
