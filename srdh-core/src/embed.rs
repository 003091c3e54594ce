//! Blobs compiled into the program, for firmware with no file system:
//! [`include_blob!`](crate::include_blob) and [`AlignedBlob`].
//!
//! `include_bytes!` places its bytes at any address (its type,
//! `&[u8; N]`, promises an alignment of 1), so [`BvhView::from_bytes`]
//! refuses them with [`BlobError::Misaligned`](crate::BlobError::Misaligned)
//! whenever they do not happen to start on a [`BLOB_ALIGN`] boundary. A blob
//! needs 64 bytes, not the 16 that the wide nodes' own alignment would ask:
//! with the 64-byte header, it puts each 128-byte wide node on exactly two
//! cache lines.
//!
//! [`BvhView::from_bytes`]: crate::BvhView::from_bytes
//! [`BLOB_ALIGN`]: crate::blob::BLOB_ALIGN

/// Bytes stored at the alignment a blob needs,
/// [`BLOB_ALIGN`](crate::blob::BLOB_ALIGN) (64).
///
/// `AlignedBlob<[u8; N]>` holds the bytes by value, in a `static`; a
/// reference to it coerces to `&AlignedBlob<[u8]>`, whose length is not
/// part of the type. [`include_blob!`](crate::include_blob) makes one from a
/// file.
///
/// ```
/// use srdh_core::blob::BLOB_ALIGN;
/// use srdh_core::AlignedBlob;
/// static BYTES: AlignedBlob<[u8; 4]> = AlignedBlob::new([1, 2, 3, 4]);
/// let unsized_blob: &AlignedBlob<[u8]> = &BYTES;
/// assert_eq!(unsized_blob.as_bytes(), &[1, 2, 3, 4]);
/// assert_eq!(BYTES.as_bytes().as_ptr() as usize % BLOB_ALIGN, 0);
/// ```
#[repr(C, align(64))]
pub struct AlignedBlob<Bytes: ?Sized> {
    bytes: Bytes,
}

const _: () = assert!(core::mem::align_of::<AlignedBlob<[u8; 1]>>() == crate::blob::BLOB_ALIGN);

impl<const N: usize> AlignedBlob<[u8; N]> {
    /// Store `bytes` aligned.
    #[inline]
    #[must_use]
    pub const fn new(bytes: [u8; N]) -> Self {
        AlignedBlob { bytes }
    }

    /// The bytes, starting on a [`BLOB_ALIGN`](crate::blob::BLOB_ALIGN)
    /// boundary.
    #[inline]
    #[must_use]
    pub const fn as_bytes(&self) -> &[u8] {
        &self.bytes
    }
}

impl AlignedBlob<[u8]> {
    /// The bytes, starting on a [`BLOB_ALIGN`](crate::blob::BLOB_ALIGN)
    /// boundary.
    #[inline]
    #[must_use]
    pub const fn as_bytes(&self) -> &[u8] {
        &self.bytes
    }
}

/// Embed a blob file in the program at the alignment the format needs: the
/// expression is a `&'static [u8]` starting on a
/// [`BLOB_ALIGN`](crate::blob::BLOB_ALIGN) boundary, ready for
/// [`BvhView::from_bytes`](crate::BvhView::from_bytes), with no allocation
/// and no copy at run time.
///
/// The path is read at compile time as `include_bytes!` reads it: relative
/// to the file that invokes the macro, or absolute, for example a blob a
/// build script baked: `include_blob!(concat!(env!("OUT_DIR"), "/level.srdh"))`.
/// It may initialise a `static`:
///
/// ```ignore
/// static LEVEL: &[u8] = srdh_core::include_blob!("level.srdh");
///
/// fn in_shadow(ray: &srdh_core::Ray) -> bool {
///     // Validated on every call here for brevity; firmware validates once
///     // at start-up and keeps the view.
///     srdh_core::BvhView::from_bytes(LEVEL).is_ok_and(|bvh| srdh_core::occluded(&bvh, ray))
/// }
/// ```
///
/// The blob is validated when it is viewed, not when it is compiled in: a
/// blob baked with another format version is refused then, so bake it again
/// with the `srdh` whose `srdh-core` traces it.
#[macro_export]
macro_rules! include_blob {
    ($path:expr $(,)?) => {{
        static BLOB: &$crate::AlignedBlob<[u8]> = &$crate::AlignedBlob::new(*::core::include_bytes!($path));
        BLOB.as_bytes()
    }};
}

#[cfg(test)]
mod tests {
    use crate::blob::BLOB_ALIGN;
    use crate::{BlobError, BvhView};

    // Any file will do to test the alignment and the bytes: this one.
    static SOURCE: &[u8] = crate::include_blob!("embed.rs");

    #[test]
    fn embedded_bytes_are_aligned_and_unchanged() {
        let local = crate::include_blob!("embed.rs");
        for bytes in [SOURCE, local] {
            assert_eq!(bytes.as_ptr() as usize % BLOB_ALIGN, 0);
            assert_eq!(bytes, include_bytes!("embed.rs"));
            // Past the alignment check: the bytes are judged on their content.
            assert_eq!(BvhView::from_bytes(bytes).unwrap_err(), BlobError::BadMagic);
        }
    }
}
