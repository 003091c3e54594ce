//! # srdh-core
//!
//! Any-hit ("is anything in the way?") traversal of a bounding volume
//! hierarchy baked for shadow rays, over a blob that is mapped, validated once
//! and then traced in place.
//!
//! - `#![no_std]`, no `alloc`: nothing here allocates, and no input — bytes,
//!   trees or rays — makes it panic.
//! - [`BvhView::from_bytes`] checks a blob completely (header, checksum, rkyv
//!   archive, and the tree's own invariants) before anything is traced.
//! - Each inner [`Node`] carries a traversal [`Kernel`] chosen at bake time
//!   (the SRDH paper's per-node policy); [`occluded`] obeys it with a
//!   fixed-size stack whose bound the validator proves.
//!
//! ```
//! use srdh_core::{occluded, BvhView, Node, Ray, Triangle};
//! let triangles = [Triangle::new([0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0])];
//! let nodes = [Node::leaf([0.0, 0.0, 1.0], [1.0, 1.0, 1.0], 0, 1)];
//! let bvh = BvhView::new(&nodes, &triangles).unwrap();
//! let ray = Ray::new([0.2, 0.2, 0.0], [0.0, 0.0, 2.0], 0.0, 1.0);
//! assert!(occluded(&bvh, &ray));
//! ```
//!
//! ## Cargo features
//! - `std` (off by default): the blob checksum picks the CPU's carry-less
//!   multiply at run time, which about halves validation time; the crate is
//!   `no_std` either way. srdh-build and the `srdh` command turn it on.
//!
//! The binary format is fixed by the rkyv features this crate pins
//! (`little_endian`, `aligned`, `pointer_width_32`); see [`blob`]. The box
//! test uses SSE2 on x86-64 and glam's vectors elsewhere (`--cfg
//! srdh_portable_slab` forces the latter, for testing it).
#![no_std]
#![forbid(unsafe_op_in_unsafe_fn)]
#![warn(missing_docs, clippy::missing_safety_doc, clippy::undocumented_unsafe_blocks)]

pub mod blob;
mod geometry;
mod node;
mod traverse;
mod view;
pub mod wide;

pub use blob::{BlobError, BvhSource};
pub use geometry::{PreparedRay, Ray, Triangle};
pub use node::{Axis, Kernel, Node, MAX_LEAF_TRIANGLES};
pub use traverse::{
    occluded, occluded_batch, occluded_binary, occluded_brute_force, occluded_counted, occluded_counted_wide,
    occluded_counted_wide_subtree, occluded_counted_with_order, occluded_reference, BatchLengthMismatch,
    TraversalStats,
};
pub use view::{BvhView, TreeError, MAX_DEPTH, MAX_TRIANGLES};
pub use wide::{WideNode, WideStats, WideTreeError};
