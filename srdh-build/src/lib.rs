//! # srdh-build
//!
//! Everything that happens offline, with `std`: loading scenes, making shadow
//! rays, building SAH and SRDH trees, choosing kernels, evaluating them, and
//! writing blobs that `srdh-core` maps and traces.
#![warn(missing_docs)]

pub mod scene;
pub mod demo;
pub mod atomic;
pub mod rayfile;
pub mod blob;
pub mod closest;
pub mod eval;
pub mod sah;
pub mod tree;
pub mod allhits;
pub mod kernels;
pub mod srdh;
