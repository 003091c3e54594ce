//! Refit at run time: re-choose a blob's kernels and leaf orders from an
//! engine's own rays, in place, with memory the caller provides.
//!
//! A blob is trained on one camera and one set of lights. When a light or
//! the camera moves, [`refit_in_place`] keeps the tree (every box, every
//! leaf, the wide nodes' shape) and re-chooses, from the new shadow rays,
//! what a refit may change: each leaf's triangle order (the most-hit
//! first, then the larger) and each inner node's kernel and kernel axis
//! (bottom-up, exact for the rays), then each wide node's eight child
//! orders from the new kernels, and writes the header's checksum again.
//! Where the input tree under one fixed kernel costs the rays less than the
//! re-choice, it keeps that instead. No `std`, no allocation, no panic.
//!
//! It is srdh-build's `refit::refit_tree` (what `srdh refit` runs for each
//! input) done in place, but for the wide nodes' shape, which in place
//! cannot change (their number would): for the same blob and rays, the
//! bytes it leaves are those of `refit_tree_with(.., RefitWide::Keep)`, and
//! the binary tree, triangles and ids those of `refit_tree` (a workspace
//! test checks both). It prices box and triangle tests at one each, the
//! default costs.
//!
//! ```
//! use srdh_core::refit::{refit_in_place, scratch_len, RefitError, RefitOptions};
//! use srdh_core::{BvhView, Ray};
//!
//! /// Follow a moved light: `rays` are this frame's shadow rays (a 16×16
//! /// pre-render, say), `scratch` any buffer of the engine's.
//! fn follow(blob: &mut [u8], rays: &[Ray], scratch: &mut [u32]) -> Result<(), RefitError> {
//!     let summary = refit_in_place(blob, rays, scratch, &RefitOptions::default())?;
//!     // Never more tests for these rays than the tree under any fixed order.
//!     assert!(summary.fixed_tests.iter().all(|&fixed| summary.tests() <= fixed));
//!     Ok(())
//! }
//!
//! /// How much scratch those rays need (exact: it traces their hits once).
//! fn needed(blob: &[u8], rays: &[Ray]) -> Option<usize> {
//!     BvhView::from_bytes(blob).ok().map(|view| scratch_len(&view, rays))
//! }
//! # let mut no_blob = [0u8; 0];
//! # assert!(follow(&mut no_blob, &[], &mut []).is_err());
//! # assert_eq!(needed(&no_blob, &[]), None);
//! ```
//!
//! The scratch is `u32` words, [`scratch_len`] of them: about `rays ×
//! (size_of::<PreparedRay>() / 4 + 1 + 2·depth)` for the rays, one a hit,
//! one a triangle and one for every four nodes and every four wide nodes
//! (768 rays of a 16×16 pre-render of the 331k-triangle conference room:
//! 493k words, 2 MB). Too few give [`RefitError::ScratchTooSmall`] with the
//! exact need, and the blob as it was.

use crate::blob::{BlobError, HEADER_LEN};
use crate::geometry::PreparedRay;
use crate::node::{Kernel, Node};
use crate::view::BvhView;
use crate::wide::WideNode;
use crate::{Ray, Triangle};
use core::fmt;
use core::ops::Range;

mod hits;
mod kernels;
mod wide_orders;

use hits::{all_hits, fixed_tests, move_triangles, order_leaves, prepare, record_hits};
use kernels::Solver;
use wide_orders::{check_wide, derive_wide};
pub use wide_orders::{opened_nodes, OpenedNodes};

/// Most rays one refit takes: a ray's index shares a word with five flags
/// in the bottom-up choice.
pub const MAX_RAYS: usize = 1 << 27;

/// The kernels a refit chooses from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum RefitKernels {
    /// Left-first and right-first (they keep each node's kernel axis).
    LeftRight,
    /// All four, the direction-dependent two on any axis (the default, as
    /// a bake's).
    #[default]
    All,
}

/// What a refit may choose, and how long it looks.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct RefitOptions {
    /// The kernels to choose from.
    pub kernels: RefitKernels,
    /// Bottom-up sweeps of the kernel choice (each weighs a node's rays by
    /// the visits the previous sweep's kernels give); 0 keeps the kernels
    /// and re-orders only the leaves.
    pub passes: u32,
}

impl Default for RefitOptions {
    /// All kernels, two passes: a bake's defaults.
    fn default() -> Self {
        RefitOptions {
            kernels: RefitKernels::All,
            passes: 2,
        }
    }
}

/// What a refit found and kept. Tests are box plus triangle tests of the
/// binary traversal (the SRDH paper's cost), summed over the rays.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RefitSummary {
    /// Rays given.
    pub rays: usize,
    /// Ray/triangle hits recorded (every hit, not just the first).
    pub hits: usize,
    /// Tests of the rays through the input tree with leaves and kernels
    /// re-chosen.
    pub refitted_tests: u64,
    /// Tests of the rays through the input tree with every kernel fixed, in
    /// [`Kernel::ALL`]'s order.
    pub fixed_tests: [u64; 4],
    /// The fixed kernel kept where it cost the rays less than the re-choice
    /// (the first of equals; the re-choice among equals).
    pub kept_fixed: Option<Kernel>,
}

impl RefitSummary {
    /// Tests of the rays through the tree kept.
    #[must_use]
    pub fn tests(&self) -> u64 {
        match self.kept_fixed {
            Some(kernel) => self.fixed_tests[kernel as usize],
            None => self.refitted_tests,
        }
    }
}

/// A wide node that does not stand for its binary node: its slots are not
/// the frontier of the binary nodes it says it merged (see
/// [`WideNode::binary`]), so its child orders cannot be derived again.
/// Bakes never write one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WideMismatch {
    /// The wide node.
    pub node: u32,
}

impl fmt::Display for WideMismatch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "wide node {} does not stand for its binary node (its slots are not what collapsing that node gives): bake the blob again",
            self.node
        )
    }
}

impl core::error::Error for WideMismatch {}

/// Why a refit did not run. The blob is left as it was.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum RefitError {
    /// The bytes are not a valid blob.
    Blob(BlobError),
    /// More rays than [`MAX_RAYS`].
    TooManyRays {
        /// Rays given.
        rays: usize,
        /// [`MAX_RAYS`].
        limit: usize,
    },
    /// The rays hit triangles more often than a `u32` counts.
    TooManyHits,
    /// The scratch is shorter than the refit needs.
    ScratchTooSmall {
        /// Words needed for these rays (exact).
        needed: usize,
        /// Words given.
        given: usize,
    },
    /// A wide node does not stand for its binary node.
    Wide(WideMismatch),
}

impl fmt::Display for RefitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            RefitError::Blob(e) => write!(f, "cannot refit: {e}"),
            RefitError::TooManyRays { rays, limit } => {
                write!(f, "{rays} rays to refit from, more than the limit of {limit}")
            }
            RefitError::TooManyHits => write!(f, "the rays hit triangles more than 2^32 times"),
            RefitError::ScratchTooSmall { needed, given } => write!(
                f,
                "the refit needs {needed} words of scratch for these rays, {given} were given"
            ),
            RefitError::Wide(e) => write!(f, "cannot refit: {e}"),
        }
    }
}

impl core::error::Error for RefitError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            RefitError::Blob(e) => Some(e),
            RefitError::Wide(e) => Some(e),
            _ => None,
        }
    }
}

impl From<BlobError> for RefitError {
    fn from(e: BlobError) -> Self {
        RefitError::Blob(e)
    }
}

impl From<WideMismatch> for RefitError {
    fn from(e: WideMismatch) -> Self {
        RefitError::Wide(e)
    }
}

/// Words of one prepared ray, and the slack that aligning them may cost.
const PREPARED_WORDS: usize = core::mem::size_of::<PreparedRay>().div_ceil(4);
const PREPARED_SLACK: usize = core::mem::align_of::<PreparedRay>().div_ceil(4);

/// The scratch's parts, in words, in the order they are laid out; the
/// hits come last, as many as the rays make.
#[derive(Clone, Copy, Debug)]
struct Layout {
    prepared: usize,
    /// One byte per node: its kernel nibble and whether the rays told its
    /// kernels apart.
    node_bytes: usize,
    /// One byte per wide node: its shape.
    shapes: usize,
    /// Where each ray's hits start, and the end.
    offsets: usize,
    /// Per triangle: its hit count, then where the leaf order moves it.
    positions: usize,
    /// The bottom-up choice's ray lists, or (before it) one leaf's sort keys.
    arena: usize,
}

impl Layout {
    fn of(view: &BvhView<'_>, rays: usize) -> Layout {
        let largest_leaf = view
            .nodes()
            .iter()
            .filter(|n| n.triangle_count() > 1)
            .map(|n| n.triangle_count() as usize)
            .max()
            .unwrap_or(0);
        // Each level of the path being solved holds at most one list of
        // every ray: two words an entry.
        let lists = rays
            .saturating_mul(2)
            .saturating_mul(view.depth().max(1) as usize);
        Layout {
            prepared: rays.saturating_mul(PREPARED_WORDS).saturating_add(PREPARED_SLACK),
            node_bytes: view.nodes().len().div_ceil(4),
            shapes: view.wide_nodes().len().div_ceil(4),
            offsets: rays.saturating_add(1),
            positions: view.triangles().len(),
            arena: lists.max(largest_leaf.saturating_mul(3)),
        }
    }

    /// Words before the hits.
    fn fixed(&self) -> usize {
        self.prepared
            .saturating_add(self.node_bytes)
            .saturating_add(self.shapes)
            .saturating_add(self.offsets)
            .saturating_add(self.positions)
            .saturating_add(self.arena)
    }
}

/// Words of scratch [`refit_in_place`] needs to refit `view`'s blob from
/// `rays`: exact, since it traces every hit of the rays once, a small part
/// of a refit's time (docs/results.md, "Refit at run time").
#[must_use]
pub fn scratch_len(view: &BvhView<'_>, rays: &[Ray]) -> usize {
    let mut hits = 0usize;
    for ray in rays {
        all_hits(view, &PreparedRay::new(ray), |_| hits += 1);
    }
    Layout::of(view, rays.len()).fixed().saturating_add(hits)
}

/// Re-choose, in place, the leaf orders and kernels of the blob `blob` from
/// `rays`, and everything that follows from them: each wide node's child
/// orders (the wide nodes keep their shape), the boxes of chunks of leaves
/// too large for one wide slot, and the header's checksum. `scratch` must
/// hold [`scratch_len`] words.
///
/// The blob is validated first, as [`BvhView::from_bytes`] does. Then, as
/// srdh-build's `refit_tree`: every leaf's triangles (and their primitive
/// ids) are put in the order the rays hit them most, the larger first among
/// equals; every inner node's kernel is chosen bottom-up, exactly for these
/// rays (`options.passes` sweeps; where the rays do not tell the kernels
/// apart, front-to-back, or with left/right only the parent's kernel). If
/// the input tree under one fixed kernel (each node's kernel axis kept)
/// costs the rays fewer tests, that is kept instead, with the input's leaf
/// orders. The tree's boxes, leaves and wide shape never change, nor does
/// any answer.
///
/// # Errors
/// An invalid blob, more than [`MAX_RAYS`] rays, too little scratch (with
/// the exact need), or a wide node that does not stand for its binary node.
/// On error the blob is unchanged.
pub fn refit_in_place(
    blob: &mut [u8],
    rays: &[Ray],
    scratch: &mut [u32],
    options: &RefitOptions,
) -> Result<RefitSummary, RefitError> {
    let view = BvhView::from_bytes(blob)?;
    if rays.len() > MAX_RAYS {
        return Err(RefitError::TooManyRays {
            rays: rays.len(),
            limit: MAX_RAYS,
        });
    }
    let mut summary = RefitSummary {
        rays: rays.len(),
        ..RefitSummary::default()
    };
    if view.is_empty() {
        return Ok(summary);
    }
    let parts = Parts::of(blob, &view);
    let given = scratch.len();
    let layout = Layout::of(&view, rays.len());
    let fixed = layout.fixed();
    if given < fixed {
        return Err(RefitError::ScratchTooSmall {
            needed: scratch_len(&view, rays),
            given,
        });
    }
    let (prepared, rest) = scratch.split_at_mut(layout.prepared);
    let (node_bytes, rest) = rest.split_at_mut(layout.node_bytes);
    let (shapes, rest) = rest.split_at_mut(layout.shapes);
    let shapes: &mut [u8] = bytemuck::cast_slice_mut(shapes);
    for (w, shape) in shapes.iter_mut().enumerate().take(view.wide_nodes().len()) {
        *shape = check_wide(&view, w)?.0;
    }
    for (kernel, tests) in Kernel::ALL.into_iter().zip(&mut summary.fixed_tests) {
        *tests = rays.iter().map(|ray| fixed_tests(&view, ray, kernel)).sum();
    }
    let (offsets, rest) = rest.split_at_mut(layout.offsets);
    let (positions, rest) = rest.split_at_mut(layout.positions);
    let (arena, hits) = rest.split_at_mut(layout.arena);
    let prepared = prepare(prepared, rays);
    let total = record_hits(&view, prepared, offsets, hits);
    if total > hits.len() {
        return Err(if total > u32::MAX as usize {
            RefitError::TooManyHits
        } else {
            RefitError::ScratchTooSmall {
                needed: fixed + total,
                given,
            }
        });
    }
    summary.hits = total;
    let hits = &mut hits[..total];
    order_leaves(&view, offsets, hits, positions, arena);
    let node_bytes: &mut [u8] = bytemuck::cast_slice_mut(node_bytes);
    for (byte, node) in node_bytes.iter_mut().zip(view.nodes()) {
        *byte = if node.is_leaf() {
            0
        } else {
            (node.meta & KERNEL_BITS) as u8
        };
    }
    let pairs = arena.len() / 2 * 2;
    let mut solver = Solver {
        nodes: view.nodes(),
        triangles: view.triangles().len() as u32,
        prepared,
        offsets,
        hits,
        bytes: &mut *node_bytes,
        arena: bytemuck::cast_slice_mut(&mut arena[..pairs]),
        all: options.kernels == RefitKernels::All,
    };
    for _ in 0..options.passes {
        if solver.pass().is_err() {
            // Unreachable: a path of the tree holds at most `depth` lists of
            // at most every ray, as `Layout` sizes the arena. Were it
            // reached, an error and the blob untouched, not a panic.
            return Err(RefitError::ScratchTooSmall {
                needed: fixed.saturating_mul(2) + total,
                given,
            });
        }
    }
    summary.refitted_tests = (0..prepared.len()).map(|r| solver.tests(&view, r as u32)).sum();
    let mut best = summary.refitted_tests;
    for (kernel, &tests) in Kernel::ALL.iter().zip(&summary.fixed_tests) {
        if tests < best {
            best = tests;
            summary.kept_fixed = Some(*kernel);
        }
    }
    let Some((wide, nodes, triangles, ids)) = parts.split(blob) else {
        return Err(RefitError::Blob(BlobError::InvalidArchive));
    };
    match summary.kept_fixed {
        None => {
            move_triangles(positions, triangles, ids);
            for (node, &byte) in nodes.iter_mut().zip(&*node_bytes) {
                if !node.is_leaf() {
                    node.meta = (node.meta & !KERNEL_BITS) | u32::from(byte) & KERNEL_BITS;
                }
            }
        }
        Some(kernel) => {
            for node in nodes.iter_mut() {
                *node = node.with_kernel(kernel);
            }
        }
    }
    derive_wide(nodes, triangles, wide, shapes);
    let crc = crc32fast::hash(&blob[HEADER_LEN..]);
    blob[24..28].copy_from_slice(&crc.to_le_bytes());
    Ok(summary)
}

/// The kernel and kernel axis bits of an inner node's `meta`.
const KERNEL_BITS: u32 = 0b1111;
/// In a node byte: the rays told this node's kernels apart this pass.
const INFORMED: u8 = 0b1_0000;

/// Where the mutable arrays lie in the blob, as byte ranges, in payload
/// order; `ids` is empty when the blob has none.
struct Parts {
    wide: Range<usize>,
    nodes: Range<usize>,
    triangles: Range<usize>,
    ids: Range<usize>,
}

impl Parts {
    fn of(blob: &[u8], view: &BvhView<'_>) -> Parts {
        let base = blob.as_ptr() as usize;
        let range = |ptr: *const u8, bytes: usize| {
            if bytes == 0 {
                return 0..0;
            }
            let start = (ptr as usize).wrapping_sub(base);
            start..start.wrapping_add(bytes)
        };
        Parts {
            wide: range(
                view.wide_nodes().as_ptr().cast(),
                core::mem::size_of_val(view.wide_nodes()),
            ),
            nodes: range(view.nodes().as_ptr().cast(), core::mem::size_of_val(view.nodes())),
            triangles: range(
                view.triangles().as_ptr().cast(),
                core::mem::size_of_val(view.triangles()),
            ),
            ids: range(view.ids().as_ptr().cast(), core::mem::size_of_val(view.ids())),
        }
    }

    /// The arrays, mutable (`None` if they are not apart and in order,
    /// which a validated blob rules out).
    #[allow(clippy::type_complexity)]
    fn split<'b>(
        &self,
        blob: &'b mut [u8],
    ) -> Option<(
        &'b mut [WideNode],
        &'b mut [Node],
        &'b mut [Triangle],
        &'b mut [u32],
    )> {
        let (_, rest) = blob.split_at_mut_checked(self.wide.start)?;
        let (wide, rest) = rest.split_at_mut_checked(self.wide.len())?;
        let (_, rest) = rest.split_at_mut_checked(self.nodes.start.checked_sub(self.wide.end)?)?;
        let (nodes, rest) = rest.split_at_mut_checked(self.nodes.len())?;
        let (_, rest) = rest.split_at_mut_checked(self.triangles.start.checked_sub(self.nodes.end)?)?;
        let (triangles, rest) = rest.split_at_mut_checked(self.triangles.len())?;
        let ids = if self.ids.is_empty() {
            &mut [][..]
        } else {
            let (_, rest) = rest.split_at_mut_checked(self.ids.start.checked_sub(self.triangles.end)?)?;
            rest.split_at_mut_checked(self.ids.len())?.0
        };
        Some((
            bytemuck::try_cast_slice_mut(wide).ok()?,
            bytemuck::try_cast_slice_mut(nodes).ok()?,
            bytemuck::try_cast_slice_mut(triangles).ok()?,
            bytemuck::try_cast_slice_mut(ids).ok()?,
        ))
    }
}
