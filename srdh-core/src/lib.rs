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
//! - [`refit::refit_in_place`] re-chooses a blob's kernels and leaf orders
//!   from new rays (a moved light or camera) in place, in memory the caller
//!   gives, and writes its checksum again: no builder needed.
//! - [`occluded_filtered`] lets a caller's function reject hits (alpha-tested
//!   foliage, fences): each candidate [`Hit`] carries the triangle's
//!   primitive id (its position in the bake's input) and its `t`, `u`, `v`.
//! - glam types convert: [`Ray::from_vec3`], [`Triangle::from_vec3`] (and
//!   `From<[Vec3; 3]>`, both ways), [`Instance::from_affine`]. The crate
//!   re-exports [`glam`], so a user's vectors are of the version it takes.
//! - [`visit::traverse`] is the binary tree's one traversal loop, generic
//!   over what happens at each triangle (stop, go on, or shrink `tmax`: any,
//!   every or closest hit), the child order and a counter; the binary entry
//!   points above are it with one visitor each.
//!
//! ## Quick start
//!
//! View a blob (`srdh bake` writes them; `srdh_build::bake` makes them in
//! code), trace a shadow ray, then trace it with an alpha test:
//!
//! ```
//! use srdh_core::{occluded, occluded_filtered, BvhView, Ray};
//! # use rkyv::{api::low::to_bytes_in_with_alloc, rancor::Failure};
//! # use rkyv::ser::{allocator::SubAllocator, writer::Buffer};
//! # use srdh_core::{blob::{header, HEADER_LEN}, BvhSource, Node, Triangle, WideNode};
//! # // A one-triangle blob (one leaf, one wide node over it), encoded here
//! # // with no allocation.
//! # let triangles = [Triangle::new([0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0])];
//! # let nodes = [Node::leaf([0.0, 0.0, 1.0], [1.0, 1.0, 1.0], 0, 1)];
//! # let mut wide = [WideNode::EMPTY];
//! # wide[0].set_slot_box(0, [0.0, 0.0, 1.0], [1.0, 1.0, 1.0]);
//! # (wide[0].child[0], wide[0].arity) = (WideNode::leaf_word(0, 1), 1);
//! # let tree = BvhSource::from(BvhView::with_wide(&nodes, &triangles, &wide).unwrap());
//! # #[repr(C, align(64))]
//! # struct Aligned([u8; 512]);
//! # let mut aligned = Aligned([0; 512]);
//! # let (head, payload) = aligned.0.split_at_mut(HEADER_LEN);
//! # let len = to_bytes_in_with_alloc::<_, _, Failure>(&tree, Buffer::from(&mut *payload), SubAllocator::empty())
//! #     .unwrap()
//! #     .len();
//! # head.copy_from_slice(&header(&payload[..len]));
//! # let blob: &[u8] = &aligned.0[..HEADER_LEN + len];
//! // `blob`: a blob's bytes at a 64-byte boundary (mapped, embedded with
//! // `include_blob!`, or read into an aligned buffer). Validated once here;
//! // tracing checks nothing more.
//! let bvh = BvhView::from_bytes(blob)?;
//!
//! // A shadow ray from a point towards a light: `t` runs from 0 at the
//! // point to 1 at the light.
//! let ray = Ray::new([0.2, 0.2, 0.0], [0.0, 0.0, 2.0], 0.0, 1.0);
//! assert!(occluded(&bvh, &ray));
//!
//! // An alpha test: triangle 0 (its position in the bake's input) is a
//! // leaf whose texture is transparent where u < 0.5; this hit is at
//! // u = 0.2, so the light gets through.
//! let opaque = |hit: srdh_core::Hit| hit.primitive != 0 || hit.u >= 0.5;
//! assert!(!occluded_filtered(&bvh, &ray, opaque));
//! # Ok::<(), srdh_core::BlobError>(())
//! ```
//!
//! A tree in memory, nodes and triangles made by the caller, is viewed with
//! [`BvhView::new`] and traced alike.
//!
//! ## Loading a blob
//!
//! A blob must start on a [`blob::BLOB_ALIGN`] (64-byte) boundary and is
//! validated once, by [`BvhView::from_bytes`]; the view then borrows it.
//! - From a file: `MappedBvh::open(path)` (feature `mmap`) maps it,
//!   validates it and owns the map; `view()` returns the view with no
//!   further checks, and `refit_in_place` refits the mapped copy for a moved
//!   light. The file must not change while it is mapped (see the type's
//!   docs).
//! - Compiled in, for firmware: [`include_blob!`] places a file's bytes at
//!   that alignment in a `static`, which plain `include_bytes!` does not.
//! - From memory: any buffer aligned to [`blob::BLOB_ALIGN`], for example
//!   rkyv's `AlignedVec<64>` (`srdh_build::blob::read_blob` returns one).
//!
//! ## Cargo features
//!
//! None changes the binary format, which the rkyv features this crate pins
//! fix (`little_endian`, `aligned`, `pointer_width_32`; see [`blob`]). Both
//! are off by default; the crate is `#![no_std]` either way.
//! - `std`: the blob checksum picks the CPU's carry-less multiply at run
//!   time, which about halves validation time. srdh-build and the `srdh`
//!   command turn it on.
//! - `mmap` (implies `std`, adds memmap2): `MappedBvh`, an owned, validated,
//!   memory-mapped blob, so that an engine can map blobs without depending on
//!   srdh-build.
//!
//! The box test uses SSE2 on x86-64 and glam's vectors elsewhere (`--cfg
//! srdh_portable_slab` forces the latter, for testing it).
#![no_std]
#![forbid(unsafe_op_in_unsafe_fn)]
#![warn(missing_docs, clippy::missing_safety_doc, clippy::undocumented_unsafe_blocks)]

#[cfg(feature = "std")]
extern crate std;

pub mod blob;
mod embed;
pub mod filter;
mod geometry;
pub mod instance;
#[cfg(feature = "mmap")]
mod mapped;
mod node;
pub mod refit;
mod traverse;
mod view;
pub mod visit;
pub mod wide;

/// The glam this crate's conversions take (`Ray::from_vec3`,
/// `Triangle::from_vec3`, `Instance::from_affine`): use it to get the
/// matching version.
pub use glam;

pub use blob::{BlobError, BvhSource};
pub use embed::AlignedBlob;
pub use filter::{
    occluded_brute_force_filtered, occluded_counted_filtered, occluded_counted_wide_filtered,
    occluded_filtered, occluded_filtered_batch, Hit,
};
pub use geometry::{PreparedRay, Ray, Triangle, TriangleHit};
pub use instance::{Instance, InstanceError, TopLevelError, TopLevelStats, TopLevelView, MAX_CONDITION};
#[cfg(feature = "mmap")]
pub use mapped::{MapError, MappedBvh};
pub use node::{Axis, Kernel, Node, MAX_LEAF_TRIANGLES};
pub use traverse::{
    occluded, occluded_batch, occluded_binary, occluded_brute_force, occluded_counted, occluded_counted_wide,
    occluded_counted_wide_subtree, occluded_counted_with_order, occluded_reference, BatchLengthMismatch,
    TraversalStats,
};
pub use view::{BvhView, TreeError, MAX_DEPTH, MAX_TRIANGLES};
pub use wide::{WideNode, WideStats, WideTreeError};
