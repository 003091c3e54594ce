//! [`MappedBvh`]: a blob file mapped into memory, validated once, owned.

use crate::refit::{self, RefitError, RefitOptions, RefitSummary};
use crate::{BlobError, BvhView, Ray};
use core::fmt;
use memmap2::{MmapMut, MmapOptions};
use std::fs::File;
use std::io;
use std::path::{Path, PathBuf};

/// Why [`MappedBvh::open`] failed, naming the file.
#[derive(Debug)]
#[non_exhaustive]
pub enum MapError {
    /// The file could not be opened or mapped, or is not a regular file.
    Io {
        /// The blob's path.
        path: PathBuf,
        /// The I/O error.
        source: io::Error,
    },
    /// The file's bytes are not a valid blob.
    Invalid {
        /// The blob's path.
        path: PathBuf,
        /// What is wrong, as [`BvhView::from_bytes`] found it.
        source: BlobError,
    },
}

impl fmt::Display for MapError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MapError::Io { path, source } => write!(f, "cannot map {}: {source}", path.display()),
            MapError::Invalid { path, source } => {
                write!(f, "{} is not a valid srdh blob: {source}", path.display())
            }
        }
    }
}

impl std::error::Error for MapError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            MapError::Io { source, .. } => Some(source),
            MapError::Invalid { source, .. } => Some(source),
        }
    }
}

/// A blob file mapped and validated once: an owned handle that an engine
/// can keep in a struct, share between threads (it is `Send + Sync`), trace
/// through [`MappedBvh::view`] at no further cost, and refit for moved
/// lights ([`MappedBvh::refit_in_place`]).
///
/// ```no_run
/// use srdh_core::{occluded, MappedBvh, Ray};
/// let bvh = MappedBvh::open("scene.srdh")?;
/// let ray = Ray::new([0.0, 1.0, 0.0], [0.0, -2.0, 0.0], 0.0, 1.0);
/// let in_shadow = occluded(&bvh.view(), &ray);
/// # let _ = in_shadow;
/// # Ok::<(), srdh_core::MapError>(())
/// ```
///
/// # The file must not change while it is mapped
///
/// The view reads the file's pages in place, so the validation holds only as
/// long as the file's contents do. Writing into the file or truncating it
/// while a `MappedBvh` of it lives is undefined behaviour (a truncation shows
/// as `SIGBUS` at best), which no mmap-based reader can rule out: the
/// operating system does not lock the file. Replacing the file by renaming a
/// new one over it is safe, since the map keeps the old file's pages; this is
/// how srdh writes every blob (`srdh_build::atomic::write_atomic`).
///
/// The map is private (copy-on-write): a refit changes this process's copy
/// of the pages it writes, never the file (those pages, most of the blob,
/// then count as the process's memory rather than the shared file cache).
pub struct MappedBvh {
    // Borrows `map`'s pages with a lifetime the type cannot name; `view()`
    // hands it out only shortened to a borrow of `self`. Declared before
    // `map`, so it is dropped before the pages are unmapped.
    view: BvhView<'static>,
    map: MmapMut,
}

// SAFETY: an empty tree has no invariant to break (`BvhView::new(&[], &[])`
// accepts it, with depth 0).
const EMPTY: BvhView<'static> = unsafe { BvhView::new_unchecked(&[], &[], 0) };

impl MappedBvh {
    /// Map the blob at `path` (privately) and validate it completely
    /// ([`BvhView::from_bytes`]: header, checksum, archive, both trees).
    ///
    /// The map starts on a page boundary, so it meets the format's
    /// alignment ([`crate::blob::BLOB_ALIGN`]) whatever the file.
    ///
    /// # Errors
    /// [`MapError::Io`] when the path is not a regular file (a FIFO would
    /// block the open, a directory cannot be mapped) or cannot be opened or
    /// mapped; [`MapError::Invalid`] with the first problem validation
    /// finds.
    pub fn open(path: impl AsRef<Path>) -> Result<MappedBvh, MapError> {
        let path = path.as_ref();
        let io_error = |source| MapError::Io {
            path: path.to_path_buf(),
            source,
        };
        regular_file(&std::fs::metadata(path).map_err(io_error)?).map_err(io_error)?;
        let file = File::open(path).map_err(io_error)?;
        // Checked again on the open file: the path may name another since.
        regular_file(&file.metadata().map_err(io_error)?).map_err(io_error)?;
        // SAFETY: a private copy-on-write map. The file's contents must not
        // change while it lives, which the caller is told in the type's docs
        // (the file system offers no way to enforce it).
        let map = unsafe { MmapOptions::new().map_copy(&file) }.map_err(io_error)?;
        // SAFETY: the view is kept beside `map`, as `pages` requires.
        let view = BvhView::from_bytes(unsafe { pages(&map) }).map_err(|source| MapError::Invalid {
            path: path.to_path_buf(),
            source,
        })?;
        Ok(MappedBvh { view, map })
    }

    /// [`refit::refit_in_place`] on the mapped blob: re-choose its kernels
    /// and leaf orders for `rays` (a moved light's or camera's shadow rays),
    /// with `scratch` of [`refit::scratch_len`] words. The file is not
    /// written (the map is private); write [`MappedBvh::as_bytes`] out to
    /// keep the refit.
    ///
    /// The refitted blob is validated again before it is traced, which
    /// costs one more pass of [`BvhView::from_bytes`] over it.
    ///
    /// # Errors
    /// As [`refit::refit_in_place`]; the blob is then unchanged.
    pub fn refit_in_place(
        &mut self,
        rays: &[Ray],
        scratch: &mut [u32],
        options: &RefitOptions,
    ) -> Result<RefitSummary, RefitError> {
        // The view's borrows of the pages end before the pages are written.
        self.view = EMPTY;
        let summary = refit::refit_in_place(&mut self.map, rays, scratch, options);
        // A refit leaves a valid blob, changed or not; were it not, the
        // handle traces nothing rather than unchecked bytes.
        // SAFETY: the view is kept beside `self.map`, as `pages` requires.
        self.view = BvhView::from_bytes(unsafe { pages(&self.map) })?;
        summary
    }

    /// The validated view, to trace: a copy of a few words, no checks.
    #[inline]
    #[must_use]
    pub fn view(&self) -> BvhView<'_> {
        self.view
    }

    /// The whole blob as mapped (and refitted): header and payload.
    #[inline]
    #[must_use]
    pub fn as_bytes(&self) -> &[u8] {
        &self.map
    }
}

/// The mapped bytes, borrowed for a lifetime the type cannot name.
///
/// # Safety
/// The slice and everything borrowed from it must be kept in the
/// `MappedBvh` that owns `map`, dropped or replaced before `map` is dropped
/// or written, and handed out only shortened to a borrow of the handle.
unsafe fn pages(map: &MmapMut) -> &'static [u8] {
    // SAFETY: the slice covers the mapping, which stays at this address
    // until `map` is dropped (moving an `MmapMut` moves only its pointer and
    // length; memmap2 implements `StableDeref` for it on that ground); the
    // caller keeps the borrow no longer than that and out of the way of
    // writes.
    unsafe { core::slice::from_raw_parts(map.as_ptr(), map.len()) }
}

// An engine keeps the handle in shared state: `MmapMut` and the view's shared
// slices of plain data are both `Send + Sync`.
const _: () = {
    const fn send_sync<T: Send + Sync>() {}
    send_sync::<MappedBvh>();
};

/// Refuse what is not a regular file before it is opened or mapped: opening
/// a FIFO blocks until a writer comes, and a directory cannot be mapped.
fn regular_file(meta: &std::fs::Metadata) -> io::Result<()> {
    if meta.is_dir() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "it is a directory, not a file",
        ));
    }
    if !meta.is_file() {
        return Err(io::Error::new(io::ErrorKind::InvalidInput, "not a regular file"));
    }
    Ok(())
}

impl fmt::Debug for MappedBvh {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("MappedBvh")
            .field("bytes", &self.map.len())
            .field("nodes", &self.view.nodes().len())
            .field("wide_nodes", &self.view.wide_nodes().len())
            .field("triangles", &self.view.triangles().len())
            .field("depth", &self.view.depth())
            .finish()
    }
}
