//! Writing and reading `.srdh` blobs (the format is defined in
//! [`srdh_core::blob`]).

use crate::tree::Bvh;
use rkyv::util::AlignedVec;
use srdh_core::blob::{header, HEADER_LEN};
use srdh_core::{BlobError, BvhSource, BvhView};
use std::path::{Path, PathBuf};

/// A whole blob (header and payload) in a buffer aligned as the format
/// requires.
pub type BlobBytes = AlignedVec<{ srdh_core::blob::BLOB_ALIGN }>;

/// Why a blob could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BlobWriteError {
    /// rkyv could not archive the tree (its 32-bit relative pointers limit a
    /// payload to 2 GiB).
    #[error("the tree does not fit the blob format ({nodes} nodes, {triangles} triangles; a payload is limited to 2 GiB): {message}")]
    TooLarge {
        /// Nodes in the tree.
        nodes: usize,
        /// Triangles in the tree.
        triangles: usize,
        /// rkyv's message.
        message: String,
    },
    /// Writing the file failed.
    #[error("cannot write {}: {source}", path.display())]
    Io {
        /// The blob's path.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// Why a blob file could not be loaded.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BlobReadError {
    /// Reading the file failed.
    #[error("cannot read {}: {source}", path.display())]
    Io {
        /// The blob's path.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The bytes are not a valid blob.
    #[error("{} is not a valid srdh blob: {source}", path.display())]
    Invalid {
        /// The blob's path.
        path: PathBuf,
        /// What is wrong.
        source: BlobError,
    },
}

/// Encode `view` as a blob. The same tree always gives the same bytes.
///
/// # Errors
/// [`BlobWriteError::TooLarge`] when the archive exceeds the format's limits.
pub fn encode_blob(view: BvhView<'_>) -> Result<BlobBytes, BlobWriteError> {
    let too_large = |e: rkyv::rancor::Error| BlobWriteError::TooLarge {
        nodes: view.nodes().len(),
        triangles: view.triangles().len(),
        message: e.to_string(),
    };
    let payload = rkyv::to_bytes::<rkyv::rancor::Error>(&BvhSource::from(view)).map_err(too_large)?;
    let mut blob = BlobBytes::with_capacity(HEADER_LEN + payload.len());
    blob.extend_from_slice(&header(&payload));
    blob.extend_from_slice(&payload);
    Ok(blob)
}

/// Encode `bvh` and write it to `path` atomically: the blob is written to a
/// temporary file beside `path` and renamed over it, so a reader (or a crash)
/// sees the old file or the whole new one, never a part.
///
/// # Errors
/// Encoding or I/O failures, naming the path.
pub fn write_blob(path: &Path, bvh: &Bvh) -> Result<(), BlobWriteError> {
    let blob = encode_blob(bvh.view())?;
    crate::atomic::write_atomic(path, |w| w.write_all(&blob)).map_err(|source| BlobWriteError::Io {
        path: path.to_owned(),
        source,
    })
}

/// Read a blob file into an aligned buffer and validate it.
///
/// (The `srdh` command maps blobs instead; this is for tools and tests.)
///
/// # Errors
/// I/O failures and every [`BlobError`], naming the path.
pub fn read_blob(path: &Path) -> Result<BlobBytes, BlobReadError> {
    let bytes = std::fs::read(path).map_err(|source| BlobReadError::Io {
        path: path.to_owned(),
        source,
    })?;
    let mut blob = BlobBytes::with_capacity(bytes.len());
    blob.extend_from_slice(&bytes);
    BvhView::from_bytes(&blob).map_err(|source| BlobReadError::Invalid {
        path: path.to_owned(),
        source,
    })?;
    Ok(blob)
}
