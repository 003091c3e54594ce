//! Writing and reading `.srdh` blobs (the format is defined in
//! [`srdh_core::blob`]).

use crate::tree::Bvh;
use rkyv::util::AlignedVec;
use srdh_core::blob::{header, PayloadCounts, HEADER_LEN, MAX_PAYLOAD_LEN};
use srdh_core::{BlobError, BvhSource, BvhView};
use std::path::{Path, PathBuf};

/// A whole blob (header and payload) in a buffer aligned as the format
/// requires.
pub type BlobBytes = AlignedVec<{ srdh_core::blob::BLOB_ALIGN }>;

/// Why a blob could not be written.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BlobWriteError {
    /// The tree does not fit the blob format: rkyv's 32-bit relative
    /// pointers limit a payload to [`MAX_PAYLOAD_LEN`] bytes (2 GiB).
    #[error("the tree does not fit the blob format ({nodes} nodes, {triangles} triangles): {message}")]
    TooLarge {
        /// Nodes in the tree.
        nodes: usize,
        /// Triangles in the tree.
        triangles: usize,
        /// What is too large (or rkyv's message).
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

/// Check that a blob of these counts fits the format (its payload at most
/// [`MAX_PAYLOAD_LEN`] bytes).
///
/// # Errors
/// [`BlobWriteError::TooLarge`], naming the limit.
pub fn check_fits(counts: PayloadCounts) -> Result<(), BlobWriteError> {
    let len = counts.payload_len();
    if len > MAX_PAYLOAD_LEN {
        return Err(BlobWriteError::TooLarge {
            nodes: counts.nodes,
            triangles: counts.triangles,
            message: format!(
                "the payload would be {len} bytes, more than the format's limit of {MAX_PAYLOAD_LEN} bytes (2 GiB, rkyv's 32-bit relative pointers)"
            ),
        });
    }
    Ok(())
}

/// Encode `view` as a blob. The same tree always gives the same bytes.
///
/// The archive is written straight after the header in one buffer of the
/// exact size: the header is 64 bytes, a multiple of every alignment in the
/// archive, so the archive's bytes are the same as if it started at 0.
///
/// # Errors
/// [`BlobWriteError::TooLarge`] when the archive exceeds the format's limits
/// (checked before anything is allocated).
pub fn encode_blob(view: BvhView<'_>) -> Result<BlobBytes, BlobWriteError> {
    let counts = PayloadCounts::of(&view);
    check_fits(counts)?;
    let too_large = |e: rkyv::rancor::Error| BlobWriteError::TooLarge {
        nodes: counts.nodes,
        triangles: counts.triangles,
        message: e.to_string(),
    };
    let len = counts.payload_len() as usize;
    let mut blob = BlobBytes::with_capacity(HEADER_LEN + len);
    blob.extend_from_slice(&[0; HEADER_LEN]);
    let mut blob = rkyv::api::high::to_bytes_in::<_, rkyv::rancor::Error>(&BvhSource::from(view), blob)
        .map_err(too_large)?;
    debug_assert_eq!(blob.len(), HEADER_LEN + len, "payload_len disagrees with rkyv");
    let head = header(&blob[HEADER_LEN..]);
    blob[..HEADER_LEN].copy_from_slice(&head);
    Ok(blob)
}

/// Encode `bvh` and write it to `path` atomically: the blob is written to a
/// temporary file beside `path` and renamed over it, so a reader (or a crash)
/// sees the old file or the whole new one, never a part.
///
/// # Errors
/// Encoding or I/O failures, naming the path.
pub fn write_blob(path: impl AsRef<Path>, bvh: &Bvh) -> Result<(), BlobWriteError> {
    let path = path.as_ref();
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
pub fn read_blob(path: impl AsRef<Path>) -> Result<BlobBytes, BlobReadError> {
    let path = path.as_ref();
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sah::{build_sah, SahConfig};
    use srdh_core::Triangle;

    #[test]
    fn payload_len_is_exact() {
        let tri = |i: usize| {
            let x = i as f32;
            Triangle::new([x, 0.0, 0.0], [x + 1.0, 0.0, 0.0], [x, 1.0, (i % 3) as f32])
        };
        for n in [0, 1, 2, 9, 100, 1000] {
            let triangles: Vec<Triangle> = (0..n).map(tri).collect();
            let bvh = build_sah(&triangles, &SahConfig::default()).unwrap();
            let blob = encode_blob(bvh.view()).unwrap();
            assert_eq!(
                (blob.len() - HEADER_LEN) as u64,
                PayloadCounts::of(&bvh.view()).payload_len(),
                "{n} triangles"
            );
            if let Err(e) = BvhView::from_bytes(&blob) {
                panic!("{n} triangles: {e}");
            }
        }
    }

    #[test]
    fn too_large_trees_are_rejected_naming_the_limit() {
        let counts = |wide: usize, nodes: usize, triangles: usize| PayloadCounts {
            wide,
            nodes,
            triangles,
            ids: triangles,
            provenance: 0,
        };
        // The largest single-leaf tree: 128 + 32 + (36 + 4)·t + 48 <= i32::MAX.
        let t = ((MAX_PAYLOAD_LEN - 208) / 40) as usize;
        assert_eq!(t, 53_687_085);
        assert!(check_fits(counts(1, 1, t)).is_ok());
        let err = check_fits(counts(1, 1, t + 1)).unwrap_err();
        assert!(matches!(err, BlobWriteError::TooLarge { nodes: 1, .. }), "{err}");
        let text = err.to_string();
        assert!(
            text.contains("2147483647 bytes") && text.contains("2 GiB"),
            "{text}"
        );
        // Leaves of one triangle, every wide node of arity two (the most
        // wide nodes a tree can have, t - 1): 232 bytes per triangle, so
        // 9 256 395 triangles fit whatever the tree, one more may not.
        let t = 9_256_395;
        assert!(check_fits(counts(t - 1, 2 * t - 1, t)).is_ok());
        assert!(check_fits(counts(t, 2 * t + 1, t + 1)).is_err());
        // The core's index limit is far beyond the payload limit, and the
        // size arithmetic saturates instead of wrapping.
        let most = srdh_core::MAX_TRIANGLES as usize;
        assert!(check_fits(counts(most, 2 * most, most)).is_err());
        assert_eq!(counts(usize::MAX, usize::MAX, usize::MAX).payload_len(), u64::MAX);
    }

    /// A real blob at the limit: about 5 GB of memory and a minute, so only on
    /// request (`cargo test --release -p srdh-build -- --ignored largest`).
    #[test]
    #[ignore = "allocates about 5 GB"]
    fn the_largest_blob_encodes_and_one_more_triangle_is_refused() {
        // One leaf too big for a wide slot: a wide node of chunks.
        let leaf = |count: usize| {
            let t = Triangle::new([0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
            let node = srdh_core::Node::leaf([0.0; 3], [1.0, 1.0, 0.0], 0, count as u32);
            Bvh::new(vec![node], vec![t; count], (0..count as u32).collect()).unwrap()
        };
        let most = ((MAX_PAYLOAD_LEN - 208) / 40) as usize;
        let bvh = leaf(most);
        let blob = encode_blob(bvh.view()).unwrap();
        assert_eq!(
            blob.len() as u64,
            HEADER_LEN as u64 + PayloadCounts::of(&bvh.view()).payload_len()
        );
        assert_eq!(BvhView::from_bytes(&blob).unwrap().triangles().len(), most);
        drop((blob, bvh));
        let err = encode_blob(leaf(most + 1).view()).unwrap_err();
        assert!(matches!(err, BlobWriteError::TooLarge { .. }), "{err}");
    }
}
