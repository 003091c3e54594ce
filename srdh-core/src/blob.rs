//! The `.srdh` blob: a fixed header, then an rkyv archive of the node and
//! triangle arrays, loaded in place with no copy.
//!
//! ```text
//! offset  size  field
//!  0       8    magic, the ASCII bytes "SRDHBVH\0"
//!  8       4    u32 format version, FORMAT_VERSION
//! 12       4    u32 byte-order mark 0x0A0B0C0D (reads 0x0D0C0B0A when swapped)
//! 16       8    u64 payload length in bytes
//! 24       4    u32 CRC-32 (IEEE) of the payload
//! 28      36    reserved, zero
//! 64       n    payload: the rkyv archive, root at its end
//! ```
//!
//! All integers are little-endian. The archive is rkyv 0.8 with little-endian,
//! aligned primitives and 32-bit relative pointers; `WideNode`, `Node` and
//! `Triangle` are archived as themselves, so the mapped arrays are
//! `&[WideNode]`, `&[Node]` and `&[Triangle]`. The payload holds, in this
//! order: the wide nodes (128 bytes each: first, so that with the 64-byte
//! header and a blob on a [`BLOB_ALIGN`] boundary each fills exactly two
//! cache lines), the binary nodes (32 bytes), the triangles (36 bytes), the
//! primitive ids (a `u32` per triangle, or none), the provenance (UTF-8
//! text, see [`BvhView::provenance`]), zero to three bytes of padding and
//! the 48-byte root ([`ArchivedBvh`]).
//!
//! Version 3 added the primitive ids, the provenance and each wide node's
//! binary node; version 2 added the wide tree. An older blob is refused
//! with [`BlobError::UnsupportedVersion`], whose message says to bake it
//! again. A blob must start at a multiple of [`BLOB_ALIGN`] (64) bytes
//! (`mmap` gives page alignment; a `Vec<u8>` does not promise it).

use crate::view::{BvhView, TreeError};
use crate::{Node, Triangle, WideNode};
use core::fmt;
use rkyv::bytecheck::CheckBytes;
use rkyv::rancor::{Failure, Fallible, Source};
use rkyv::ser::{Allocator, Writer};
use rkyv::traits::{CopyOptimization, NoUndef};
use rkyv::vec::{ArchivedVec, VecResolver};
use rkyv::{Archive, Place, Portable, Serialize};

#[cfg(target_endian = "big")]
compile_error!("srdh blobs are little-endian and mapped in place: big-endian targets are not supported");

/// The first eight bytes of every blob.
pub const MAGIC: [u8; 8] = *b"SRDHBVH\0";
/// The blob format this crate reads and writes.
pub const FORMAT_VERSION: u32 = 3;
/// Bytes before the payload.
pub const HEADER_LEN: usize = 64;
/// Required alignment of a blob's first byte.
pub const BLOB_ALIGN: usize = 64;
const BYTE_ORDER_MARK: u32 = 0x0A0B_0C0D;

/// Why a byte buffer is not a usable blob.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum BlobError {
    /// Fewer bytes than the header, or than the header says.
    Truncated {
        /// Bytes needed.
        needed: u64,
        /// Bytes present.
        found: usize,
    },
    /// More bytes than the header says.
    TrailingBytes {
        /// Bytes the header accounts for.
        expected: u64,
        /// Bytes present.
        found: usize,
    },
    /// The buffer does not start at a multiple of [`BLOB_ALIGN`].
    Misaligned {
        /// [`BLOB_ALIGN`].
        required: usize,
        /// The buffer's address modulo `required`.
        offset: usize,
    },
    /// The first eight bytes are not [`MAGIC`].
    BadMagic,
    /// The blob was written with the other byte order.
    WrongEndianness,
    /// A format version this build does not read.
    UnsupportedVersion {
        /// Version in the header.
        found: u32,
        /// [`FORMAT_VERSION`].
        supported: u32,
    },
    /// The header's byte-order mark is neither `0x0A0B0C0D` nor its
    /// swap: the header is corrupt.
    BadByteOrderMark {
        /// The word at bytes 12..16, read little-endian.
        found: u32,
    },
    /// The header's reserved bytes (28..64) are not zero.
    ReservedNotZero,
    /// The payload's CRC-32 differs from the header's.
    ChecksumMismatch {
        /// CRC in the header.
        stored: u32,
        /// CRC of the payload.
        computed: u32,
    },
    /// rkyv's validation rejected the archive (a pointer or length out of
    /// bounds, or misaligned data).
    InvalidArchive,
    /// The archive is well-formed but the tree is not valid.
    Tree(TreeError),
    /// The depth stored in the archive is not the tree's depth.
    DepthMismatch {
        /// Depth in the archive.
        stored: u32,
        /// Depth of the tree.
        actual: u32,
    },
    /// The wide depth stored in the archive is not the wide tree's depth.
    WideDepthMismatch {
        /// Depth in the archive.
        stored: u32,
        /// Depth of the wide tree.
        actual: u32,
    },
    /// The provenance is not UTF-8 text.
    ProvenanceNotText {
        /// Bytes of valid UTF-8 before the first bad one.
        valid_up_to: usize,
    },
}

impl fmt::Display for BlobError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            BlobError::Truncated { needed, found } => {
                write!(f, "truncated blob: {found} bytes, at least {needed} needed")
            }
            BlobError::TrailingBytes { expected, found } => {
                write!(f, "{found} bytes but the header accounts for {expected}")
            }
            BlobError::Misaligned { required, offset } => write!(
                f,
                "blob buffer starts {offset} bytes past a {required}-byte boundary; map the file or copy it to an aligned buffer"
            ),
            BlobError::BadMagic => write!(f, "not an srdh blob (bad magic bytes)"),
            BlobError::WrongEndianness => write!(f, "blob has the wrong byte order"),
            BlobError::UnsupportedVersion { found, supported } if found < supported => write!(
                f,
                "blob format version {found} is older than this build's version {supported}: bake the scene again"
            ),
            BlobError::UnsupportedVersion { found, supported } => write!(
                f,
                "blob format version {found}, this build reads version {supported}: use a newer srdh, or bake the scene again with this one"
            ),
            BlobError::BadByteOrderMark { found } => write!(
                f,
                "blob header's byte-order mark is {found:#010x}, not {BYTE_ORDER_MARK:#010x} (a corrupt header)"
            ),
            BlobError::ReservedNotZero => write!(f, "blob header's reserved bytes are not zero"),
            BlobError::ChecksumMismatch { stored, computed } => write!(
                f,
                "payload checksum mismatch: header says {stored:#010x}, payload has {computed:#010x}"
            ),
            BlobError::InvalidArchive => write!(f, "payload is not a valid archive"),
            BlobError::Tree(e) => write!(f, "invalid tree: {e}"),
            BlobError::DepthMismatch { stored, actual } => {
                write!(f, "archive says depth {stored}, the tree has depth {actual}")
            }
            BlobError::WideDepthMismatch { stored, actual } => {
                write!(f, "archive says wide depth {stored}, the wide tree has depth {actual}")
            }
            BlobError::ProvenanceNotText { valid_up_to } => write!(
                f,
                "the blob's provenance is not UTF-8 text (a bad byte after {valid_up_to} good ones)"
            ),
        }
    }
}

impl core::error::Error for BlobError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            BlobError::Tree(e) => Some(e),
            _ => None,
        }
    }
}

impl From<TreeError> for BlobError {
    fn from(e: TreeError) -> Self {
        BlobError::Tree(e)
    }
}

/// Archive `Node` and `Triangle` as themselves: they are `Pod` (every bit
/// pattern valid, no padding) and the format is little-endian only (see the
/// `compile_error!` above), so their in-memory layout *is* the archived one.
macro_rules! archive_as_self {
    ($($ty:ty),*) => {$(
        // SAFETY: `#[repr(C)]` of `f32`/`u32` fields only; identical on every
        // supported (little-endian) target; no interior mutability.
        unsafe impl Portable for $ty {}
        // SAFETY: `Pod` guarantees no padding and no uninitialised bytes.
        unsafe impl NoUndef for $ty {}
        // SAFETY: `Pod`: every bit pattern is a valid value.
        unsafe impl<C: Fallible + ?Sized> CheckBytes<C> for $ty {
            unsafe fn check_bytes(_: *const Self, _: &mut C) -> Result<(), C::Error> {
                Ok(())
            }
        }
        impl Archive for $ty {
            // SAFETY: `Archived = Self` and the value is written bytewise.
            const COPY_OPTIMIZATION: CopyOptimization<Self> = unsafe { CopyOptimization::enable() };
            type Archived = Self;
            type Resolver = ();
            #[inline]
            fn resolve(&self, _: (), out: Place<Self>) {
                out.write(*self);
            }
        }
        impl<S: Fallible + ?Sized> Serialize<S> for $ty {
            #[inline]
            fn serialize(&self, _: &mut S) -> Result<(), S::Error> {
                Ok(())
            }
        }
    )*};
}
archive_as_self!(WideNode, Node, Triangle);

/// The archive root: what the payload holds.
#[derive(Portable, CheckBytes)]
#[rkyv(crate = rkyv)]
#[bytecheck(crate = rkyv::bytecheck)]
#[repr(C)]
pub struct ArchivedBvh {
    /// Wide nodes in preorder, root first, over the same triangles. (The
    /// fields are in the order of the arrays in the payload, the order in
    /// which rkyv's validator claims them.)
    pub wide: ArchivedVec<WideNode>,
    /// Nodes in pair preorder, root first.
    pub nodes: ArchivedVec<Node>,
    /// Triangles in leaf order.
    pub triangles: ArchivedVec<Triangle>,
    /// The primitive id of each triangle, or none.
    pub ids: ArchivedVec<rkyv::Archived<u32>>,
    /// How the blob was baked: UTF-8 `key: value` lines.
    pub provenance: ArchivedVec<u8>,
    /// Levels of the tree, checked against the tree on load.
    pub depth: rkyv::Archived<u32>,
    /// Levels of the wide tree, checked against it on load.
    pub wide_depth: rkyv::Archived<u32>,
}

/// The serialisable form of a validated tree, archived as an [`ArchivedBvh`].
/// Serialise it with any rkyv serializer (no allocation is needed:
/// `rkyv::api::low::to_bytes_in_with_alloc` works), then prefix [`header`].
#[derive(Clone, Copy, Debug)]
pub struct BvhSource<'a> {
    view: BvhView<'a>,
}

impl<'a> From<BvhView<'a>> for BvhSource<'a> {
    fn from(view: BvhView<'a>) -> Self {
        BvhSource { view }
    }
}

/// Largest payload the format can hold: rkyv's 32-bit relative pointers
/// reach 2 GiB.
pub const MAX_PAYLOAD_LEN: u64 = i32::MAX as u64;

/// Bytes of the archive root: five `ArchivedVec`s (offset and length each)
/// and the two depths.
const ROOT_LEN: u64 = 48;

/// What sets a payload's length: how many of each element it holds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PayloadCounts {
    /// Wide nodes.
    pub wide: usize,
    /// Binary nodes.
    pub nodes: usize,
    /// Triangles.
    pub triangles: usize,
    /// Primitive ids (the triangles' count, or 0).
    pub ids: usize,
    /// Bytes of provenance text.
    pub provenance: usize,
}

impl PayloadCounts {
    /// The counts of `view`'s blob.
    #[must_use]
    pub const fn of(view: &BvhView<'_>) -> PayloadCounts {
        PayloadCounts {
            wide: view.wide_nodes().len(),
            nodes: view.nodes().len(),
            triangles: view.triangles().len(),
            ids: view.ids().len(),
            provenance: view.provenance().len(),
        }
    }

    /// Payload bytes: the wide array (128 bytes each) at the start, whose
    /// alignment of 16 it keeps, the node array (32 bytes each), the
    /// triangle array (36 bytes each) and the ids (4 bytes each), each
    /// 4-byte aligned after the last; then the provenance's bytes, padding
    /// to 4 and the 48-byte root. Saturates rather than wrapping.
    #[must_use]
    pub const fn payload_len(&self) -> u64 {
        size(self.wide, core::mem::size_of::<WideNode>())
            .saturating_add(size(self.nodes, core::mem::size_of::<Node>()))
            .saturating_add(size(self.triangles, core::mem::size_of::<Triangle>()))
            .saturating_add(size(self.ids, 4))
            .saturating_add((self.provenance as u64).saturating_add(3) / 4 * 4)
            .saturating_add(ROOT_LEN)
    }
}

/// `count` elements of `bytes` each, saturating.
const fn size(count: usize, bytes: usize) -> u64 {
    (count as u64).saturating_mul(bytes as u64)
}

/// [`BvhSource`] was asked to serialise a tree whose payload exceeds
/// [`MAX_PAYLOAD_LEN`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PayloadTooLarge {
    /// The payload's length in bytes.
    pub len: u64,
}

impl fmt::Display for PayloadTooLarge {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "the payload would be {} bytes, more than the format's limit of {MAX_PAYLOAD_LEN} bytes",
            self.len
        )
    }
}

impl core::error::Error for PayloadTooLarge {}

/// Resolver of [`BvhSource`].
pub struct BvhResolver {
    wide: VecResolver,
    nodes: VecResolver,
    triangles: VecResolver,
    ids: VecResolver,
    provenance: VecResolver,
}

impl Archive for BvhSource<'_> {
    type Archived = ArchivedBvh;
    type Resolver = BvhResolver;

    fn resolve(&self, resolver: BvhResolver, out: Place<ArchivedBvh>) {
        rkyv::munge::munge!(let ArchivedBvh { wide, nodes, triangles, ids, provenance, depth, wide_depth } = out);
        ArchivedVec::resolve_from_slice(self.view.nodes(), resolver.nodes, nodes);
        ArchivedVec::resolve_from_slice(self.view.triangles(), resolver.triangles, triangles);
        ArchivedVec::resolve_from_slice(self.view.wide_nodes(), resolver.wide, wide);
        ArchivedVec::resolve_from_slice(self.view.ids(), resolver.ids, ids);
        ArchivedVec::resolve_from_slice(self.view.provenance().as_bytes(), resolver.provenance, provenance);
        self.view.depth().resolve((), depth);
        self.view.wide_depth().resolve((), wide_depth);
    }
}

impl<S: Fallible + Allocator + Writer + ?Sized> Serialize<S> for BvhSource<'_>
where
    S::Error: Source,
{
    /// # Errors
    /// [`PayloadTooLarge`] (before writing anything) for a tree past the
    /// format's size, and the serializer's own errors.
    fn serialize(&self, serializer: &mut S) -> Result<BvhResolver, S::Error> {
        let v = &self.view;
        let len = PayloadCounts::of(v).payload_len();
        if len > MAX_PAYLOAD_LEN {
            return Err(S::Error::new(PayloadTooLarge { len }));
        }
        // The wide array first: see the module docs' layout.
        Ok(BvhResolver {
            wide: ArchivedVec::serialize_from_slice(v.wide_nodes(), serializer)?,
            nodes: ArchivedVec::serialize_from_slice(v.nodes(), serializer)?,
            triangles: ArchivedVec::serialize_from_slice(v.triangles(), serializer)?,
            ids: ArchivedVec::serialize_from_slice(v.ids(), serializer)?,
            provenance: ArchivedVec::serialize_from_slice(v.provenance().as_bytes(), serializer)?,
        })
    }
}

/// The header to write before `payload`.
#[must_use]
pub fn header(payload: &[u8]) -> [u8; HEADER_LEN] {
    let mut h = [0u8; HEADER_LEN];
    h[0..8].copy_from_slice(&MAGIC);
    h[8..12].copy_from_slice(&FORMAT_VERSION.to_le_bytes());
    h[12..16].copy_from_slice(&BYTE_ORDER_MARK.to_le_bytes());
    h[16..24].copy_from_slice(&(payload.len() as u64).to_le_bytes());
    h[24..28].copy_from_slice(&crc32fast::hash(payload).to_le_bytes());
    h
}

fn le_u32(bytes: &[u8], at: usize) -> u32 {
    let mut word = [0u8; 4];
    word.copy_from_slice(&bytes[at..at + 4]);
    u32::from_le_bytes(word)
}

/// Check the header, the buffer's length and alignment, and the checksum;
/// return the payload.
fn payload(bytes: &[u8]) -> Result<&[u8], BlobError> {
    if bytes.len() < HEADER_LEN {
        return Err(BlobError::Truncated {
            needed: HEADER_LEN as u64,
            found: bytes.len(),
        });
    }
    // After the length check: a short (say empty) slice has no meaningful
    // address, and "truncated" is the useful answer for it.
    let offset = bytes.as_ptr() as usize % BLOB_ALIGN;
    if offset != 0 {
        return Err(BlobError::Misaligned {
            required: BLOB_ALIGN,
            offset,
        });
    }
    if bytes[0..8] != MAGIC {
        return Err(BlobError::BadMagic);
    }
    if le_u32(bytes, 12) == BYTE_ORDER_MARK.swap_bytes() {
        return Err(BlobError::WrongEndianness);
    }
    let version = le_u32(bytes, 8);
    if version != FORMAT_VERSION {
        return Err(BlobError::UnsupportedVersion {
            found: version,
            supported: FORMAT_VERSION,
        });
    }
    let mark = le_u32(bytes, 12);
    if mark != BYTE_ORDER_MARK {
        return Err(BlobError::BadByteOrderMark { found: mark });
    }
    if bytes[28..HEADER_LEN].iter().any(|&b| b != 0) {
        return Err(BlobError::ReservedNotZero);
    }
    let mut len = [0u8; 8];
    len.copy_from_slice(&bytes[16..24]);
    let payload_len = u64::from_le_bytes(len);
    let available = (bytes.len() - HEADER_LEN) as u64;
    if payload_len > available {
        return Err(BlobError::Truncated {
            needed: payload_len.saturating_add(HEADER_LEN as u64),
            found: bytes.len(),
        });
    }
    if payload_len < available {
        return Err(BlobError::TrailingBytes {
            expected: payload_len + HEADER_LEN as u64,
            found: bytes.len(),
        });
    }
    let payload = &bytes[HEADER_LEN..];
    let stored = le_u32(bytes, 24);
    let computed = crc32fast::hash(payload);
    if stored != computed {
        return Err(BlobError::ChecksumMismatch { stored, computed });
    }
    Ok(payload)
}

impl<'a> BvhView<'a> {
    /// View a blob in place, validating everything first: the header, the
    /// checksum, the archive (rkyv's checked access, no allocator) and the
    /// tree's invariants (see [`BvhView::new`]).
    ///
    /// # Errors
    /// The first problem found, as a [`BlobError`].
    pub fn from_bytes(bytes: &'a [u8]) -> Result<BvhView<'a>, BlobError> {
        let payload = payload(bytes)?;
        let archived =
            rkyv::api::low::access::<ArchivedBvh, Failure>(payload).map_err(|_| BlobError::InvalidArchive)?;
        let provenance = core::str::from_utf8(archived.provenance.as_slice()).map_err(|e| {
            BlobError::ProvenanceNotText {
                valid_up_to: e.valid_up_to(),
            }
        })?;
        let mut view = BvhView::with_wide(
            archived.nodes.as_slice(),
            archived.triangles.as_slice(),
            archived.wide.as_slice(),
        )?
        .with_provenance(provenance);
        if !archived.ids.is_empty() {
            view = view.with_ids(ids_of(archived))?;
        }
        if view.depth() != archived.depth.to_native() {
            return Err(BlobError::DepthMismatch {
                stored: archived.depth.to_native(),
                actual: view.depth(),
            });
        }
        if view.wide_depth() != archived.wide_depth.to_native() {
            return Err(BlobError::WideDepthMismatch {
                stored: archived.wide_depth.to_native(),
                actual: view.wide_depth(),
            });
        }
        Ok(view)
    }

    /// View a trusted blob in place, checking only that the buffer is at
    /// least a header long (not the header's fields, the checksum, the
    /// archive or the tree invariants).
    ///
    /// # Safety
    /// `bytes` must be a blob that [`BvhView::from_bytes`] accepts, for example
    /// one this crate's writer produced and that has not changed since, and it
    /// must start at a multiple of [`BLOB_ALIGN`]. Anything else is undefined
    /// behaviour: traversal indexes without bounds checks.
    ///
    /// # Errors
    /// [`BlobError::Truncated`] when the buffer is shorter than its header.
    pub unsafe fn from_bytes_unchecked(bytes: &'a [u8]) -> Result<BvhView<'a>, BlobError> {
        if bytes.len() < HEADER_LEN {
            return Err(BlobError::Truncated {
                needed: HEADER_LEN as u64,
                found: bytes.len(),
            });
        }
        let payload = &bytes[HEADER_LEN..];
        // SAFETY: the caller promises a valid, aligned archive.
        let archived = unsafe { rkyv::api::access_unchecked::<ArchivedBvh>(payload) };
        let (nodes, triangles) = (archived.nodes.as_slice(), archived.triangles.as_slice());
        let (depth, wide_depth) = (archived.depth.to_native(), archived.wide_depth.to_native());
        // SAFETY: the caller promises a blob `from_bytes` accepts, whose
        // provenance is UTF-8.
        let provenance = unsafe { core::str::from_utf8_unchecked(archived.provenance.as_slice()) };
        // SAFETY: the caller promises the tree invariants hold, the stored
        // depths among them, and one id per triangle or none.
        Ok(unsafe {
            BvhView::with_wide_unchecked(nodes, triangles, depth, archived.wide.as_slice(), wide_depth)
                .with_ids_unchecked(ids_of(archived))
                .with_provenance(provenance)
        })
    }
}

const _: () = assert!(core::mem::size_of::<rkyv::Archived<u32>>() == 4);
const _: () = assert!(core::mem::align_of::<rkyv::Archived<u32>>() == 4);

/// The archive's ids as native `u32`s.
fn ids_of(archived: &ArchivedBvh) -> &[u32] {
    let ids = archived.ids.as_slice();
    // SAFETY: `Archived<u32>` is rend's `u32_le`, a `#[repr(C, align(4))]`
    // wrapper of one little-endian `u32` (size and alignment asserted
    // above); on the little-endian targets this crate builds for, its bytes
    // are the native `u32`'s, and every bit pattern is a valid `u32`.
    unsafe { core::slice::from_raw_parts(ids.as_ptr().cast::<u32>(), ids.len()) }
}
