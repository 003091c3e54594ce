//! Ray sets (`*.rays`) and occlusion answers (`*.occ`), exactly as
//! `FORMATS.md` in the shared data fixes them.
//!
//! A `*.rays` file is a 16-byte header (`SRDHRAYS`, `u32` version 1, `u32`
//! count `n`, little-endian) followed by `n` 32-byte records, each one
//! [`Ray`] in memory order; the size must be exactly `16 + 32·n`. A `*.occ`
//! file is one byte per ray, `1` occluded and `0` not, without a header.
//!
//! [`parse_rays`] borrows the records straight out of a (mapped) buffer;
//! [`read_rays`] copies them out of a file. Little-endian byte order is what
//! makes the in-place view correct; `srdh-core` refuses to build for
//! big-endian targets.

use crate::atomic::write_atomic;
use bytemuck::Zeroable;
use srdh_core::Ray;
use std::fmt;
use std::io::{self, Read};
use std::path::{Path, PathBuf};

/// The first eight bytes of a ray file.
pub const RAYS_MAGIC: [u8; 8] = *b"SRDHRAYS";
/// The ray file version this crate reads and writes.
pub const RAYS_VERSION: u32 = 1;
/// Bytes before the first record.
pub const RAYS_HEADER_LEN: usize = 16;
/// Bytes per record.
pub const RAY_RECORD_LEN: usize = 32;

const _: () = assert!(std::mem::size_of::<Ray>() == RAY_RECORD_LEN);

/// What is wrong with the bytes of a `*.rays` or `*.occ` file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum FormatError {
    /// Fewer bytes than the 16-byte header.
    #[error("truncated header: {found} bytes, a ray file starts with a 16-byte header")]
    TruncatedHeader {
        /// Bytes present.
        found: usize,
    },
    /// The first eight bytes are not `SRDHRAYS`.
    #[error("not a ray file: magic bytes are {}, expected \"SRDHRAYS\"", Escaped(found))]
    BadMagic {
        /// The bytes found.
        found: [u8; 8],
    },
    /// A version this reader does not know.
    #[error("unsupported ray file version {found} (this reader knows version {RAYS_VERSION})")]
    UnsupportedVersion {
        /// The version in the header.
        found: u32,
    },
    /// The size disagrees with the header's ray count.
    #[error("the header counts {count} rays, so the file must be {expected} bytes (16 + 32·{count}), but it is {found}")]
    SizeMismatch {
        /// The count in the header.
        count: u32,
        /// `16 + 32·count`.
        expected: u64,
        /// The actual size.
        found: u64,
    },
    /// The header's count does not fit this platform's address space.
    #[error("the header counts {count} rays, more than this platform can address")]
    CountOverflow {
        /// The count in the header.
        count: u32,
    },
    /// A zero-copy view needs the records 4-byte aligned ([`read_rays`] has no
    /// such requirement).
    #[error(
        "ray records at address {address:#x} are not 4-byte aligned; read the file with read_rays instead"
    )]
    Misaligned {
        /// Address of the first record.
        address: usize,
    },
    /// More rays than the header's `u32` count can describe.
    #[error("{count} rays do not fit a ray file (at most {} per file)", u32::MAX)]
    TooManyRays {
        /// Rays given.
        count: usize,
    },
    /// An occlusion byte other than 0 or 1.
    #[error("byte {offset} of the occlusion answers is {value}, but each answer must be 0 or 1")]
    BadOccByte {
        /// Offset of the first bad byte.
        offset: usize,
        /// Its value.
        value: u8,
    },
}

/// Shows bytes as an ASCII string with escapes, e.g. `"SRDH\x00..."`.
struct Escaped<'a>(&'a [u8]);

impl fmt::Display for Escaped<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "\"{}\"", self.0.escape_ascii())
    }
}

/// Reading or writing a `*.rays` or `*.occ` file failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RayFileError {
    /// The file could not be opened or read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: io::Error,
    },
    /// The file could not be written (nothing was left at `path`).
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: io::Error,
    },
    /// The bytes are not a valid file of its kind.
    #[error("{}: {source}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        source: FormatError,
    },
}

impl RayFileError {
    /// The format problem, if that is what this is.
    #[must_use]
    pub fn format_error(&self) -> Option<FormatError> {
        match self {
            RayFileError::Format { source, .. } => Some(*source),
            _ => None,
        }
    }
}

/// Check a header and return the ray count it promises for a file of
/// `file_len` bytes.
fn check_header(header: &[u8], file_len: u64) -> Result<usize, FormatError> {
    let Some(header) = header.get(..RAYS_HEADER_LEN) else {
        return Err(FormatError::TruncatedHeader { found: header.len() });
    };
    let field = |at: usize| [header[at], header[at + 1], header[at + 2], header[at + 3]];
    let mut magic = [0u8; 8];
    magic.copy_from_slice(&header[..8]);
    if magic != RAYS_MAGIC {
        return Err(FormatError::BadMagic { found: magic });
    }
    let version = u32::from_le_bytes(field(8));
    if version != RAYS_VERSION {
        return Err(FormatError::UnsupportedVersion { found: version });
    }
    let count = u32::from_le_bytes(field(12));
    // In u64 this cannot overflow: 16 + 32·(2^32 − 1) < 2^38.
    let expected = RAYS_HEADER_LEN as u64 + RAY_RECORD_LEN as u64 * u64::from(count);
    if file_len != expected {
        return Err(FormatError::SizeMismatch {
            count,
            expected,
            found: file_len,
        });
    }
    // Only a 32-bit (or smaller) target can fail this.
    usize::try_from(expected).map_err(|_| FormatError::CountOverflow { count })?;
    Ok(count as usize)
}

/// The rays of a complete `*.rays` file in `bytes`, without copying.
///
/// The records must start 4-byte aligned, which they do in a memory map or
/// any allocation of 4-byte-aligned type; [`read_rays`] works on any file.
///
/// # Errors
/// Every [`FormatError`] a ray file can have, and
/// [`FormatError::Misaligned`].
pub fn parse_rays(bytes: &[u8]) -> Result<&[Ray], FormatError> {
    check_header(bytes, bytes.len() as u64)?;
    let records = &bytes[RAYS_HEADER_LEN..];
    bytemuck::try_cast_slice(records).map_err(|_| FormatError::Misaligned {
        address: records.as_ptr() as usize,
    })
}

/// The rays of a complete `*.rays` file in `bytes`, copied, so `bytes` may
/// have any alignment.
///
/// # Errors
/// Every [`FormatError`] a ray file can have.
pub fn parse_rays_copied(bytes: &[u8]) -> Result<Vec<Ray>, FormatError> {
    let count = check_header(bytes, bytes.len() as u64)?;
    let mut rays = vec![Ray::zeroed(); count];
    bytemuck::cast_slice_mut(&mut rays).copy_from_slice(&bytes[RAYS_HEADER_LEN..]);
    Ok(rays)
}

/// Read a `*.rays` file into memory (one copy, straight into the rays).
///
/// # Errors
/// [`RayFileError::Read`] when the file cannot be read, and
/// [`RayFileError::Format`] with the [`FormatError`] when it is not a valid
/// ray file; both name `path`.
pub fn read_rays(path: impl AsRef<Path>) -> Result<Vec<Ray>, RayFileError> {
    let path = path.as_ref();
    let read_err = |source| RayFileError::Read {
        path: path.to_owned(),
        source,
    };
    let format_err = |source| RayFileError::Format {
        path: path.to_owned(),
        source,
    };
    crate::input::check_regular_file(path).map_err(read_err)?;
    let mut file = std::fs::File::open(path).map_err(read_err)?;
    let len = file.metadata().map_err(read_err)?.len();
    let mut header = Vec::with_capacity(RAYS_HEADER_LEN);
    (&mut file)
        .take(RAYS_HEADER_LEN as u64)
        .read_to_end(&mut header)
        .map_err(read_err)?;
    let count = check_header(&header, len).map_err(format_err)?;
    let mut rays = vec![Ray::zeroed(); count];
    file.read_exact(bytemuck::cast_slice_mut(&mut rays))
        .map_err(|e| {
            if e.kind() == io::ErrorKind::UnexpectedEof {
                // The file shrank after its size was taken: report what is there.
                let found = std::fs::metadata(path).map_or(0, |m| m.len());
                format_err(FormatError::SizeMismatch {
                    count: count as u32,
                    expected: len,
                    found,
                })
            } else {
                read_err(e)
            }
        })?;
    // Growing while being read is just as wrong as shrinking.
    let mut extra = [0u8; 1];
    if file.read(&mut extra).map_err(read_err)? != 0 {
        let found = std::fs::metadata(path).map_or(len + 1, |m| m.len());
        return Err(format_err(FormatError::SizeMismatch {
            count: count as u32,
            expected: len,
            found,
        }));
    }
    Ok(rays)
}

/// The bytes of a `*.rays` file holding `rays`.
///
/// # Errors
/// [`FormatError::TooManyRays`] beyond `u32::MAX` rays.
pub fn encode_rays(rays: &[Ray]) -> Result<Vec<u8>, FormatError> {
    let count = u32::try_from(rays.len()).map_err(|_| FormatError::TooManyRays { count: rays.len() })?;
    let mut bytes = Vec::with_capacity(RAYS_HEADER_LEN + RAY_RECORD_LEN * rays.len());
    bytes.extend_from_slice(&RAYS_MAGIC);
    bytes.extend_from_slice(&RAYS_VERSION.to_le_bytes());
    bytes.extend_from_slice(&count.to_le_bytes());
    bytes.extend_from_slice(bytemuck::cast_slice(rays));
    Ok(bytes)
}

/// Write `rays` as a `*.rays` file, atomically (see
/// [`write_atomic`]).
///
/// # Errors
/// [`RayFileError::Format`] with [`FormatError::TooManyRays`] beyond
/// `u32::MAX` rays, [`RayFileError::Write`] on I/O failure.
pub fn write_rays(path: impl AsRef<Path>, rays: &[Ray]) -> Result<(), RayFileError> {
    let path = path.as_ref();
    let count = u32::try_from(rays.len()).map_err(|_| RayFileError::Format {
        path: path.to_owned(),
        source: FormatError::TooManyRays { count: rays.len() },
    })?;
    write_atomic(path, |w| {
        w.write_all(&RAYS_MAGIC)?;
        w.write_all(&RAYS_VERSION.to_le_bytes())?;
        w.write_all(&count.to_le_bytes())?;
        w.write_all(bytemuck::cast_slice(rays))
    })
    .map_err(|source| RayFileError::Write {
        path: path.to_owned(),
        source,
    })
}

/// The answers of a `*.occ` file: `true` for each `1` byte, `false` for `0`.
///
/// # Errors
/// [`FormatError::BadOccByte`] at the first byte that is neither.
pub fn parse_occ(bytes: &[u8]) -> Result<Vec<bool>, FormatError> {
    if let Some(offset) = bytes.iter().position(|&b| b > 1) {
        return Err(FormatError::BadOccByte {
            offset,
            value: bytes[offset],
        });
    }
    Ok(bytes.iter().map(|&b| b == 1).collect())
}

/// Read a `*.occ` file (see [`parse_occ`]).
///
/// # Errors
/// [`RayFileError::Read`] and [`RayFileError::Format`], naming `path`.
pub fn read_occ(path: impl AsRef<Path>) -> Result<Vec<bool>, RayFileError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| RayFileError::Read {
        path: path.to_owned(),
        source,
    })?;
    parse_occ(&bytes).map_err(|source| RayFileError::Format {
        path: path.to_owned(),
        source,
    })
}

/// Write `answers` as a `*.occ` file, atomically.
///
/// # Errors
/// [`RayFileError::Write`] on I/O failure.
pub fn write_occ(path: impl AsRef<Path>, answers: &[bool]) -> Result<(), RayFileError> {
    let path = path.as_ref();
    write_atomic(path, |w| {
        let bytes: Vec<u8> = answers.iter().map(|&a| u8::from(a)).collect();
        w.write_all(&bytes)
    })
    .map_err(|source| RayFileError::Write {
        path: path.to_owned(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_rays() -> Vec<Ray> {
        (0..5)
            .map(|i| {
                let f = i as f32;
                Ray::new([f, -f, 0.5], [1.0, f * 0.25, -2.0], 0.0, 1.0 - 1e-4)
            })
            .collect()
    }

    /// `encode_rays` into a buffer of `u32`s, so the records are aligned.
    fn aligned(bytes: &[u8]) -> Vec<u32> {
        let mut words = vec![0u32; bytes.len().div_ceil(4)];
        bytemuck::cast_slice_mut::<u32, u8>(&mut words)[..bytes.len()].copy_from_slice(bytes);
        words
    }

    #[test]
    fn header_layout_is_as_documented() {
        let bytes = encode_rays(&sample_rays()).unwrap();
        assert_eq!(&bytes[..8], b"SRDHRAYS");
        assert_eq!(&bytes[8..12], &[1, 0, 0, 0]);
        assert_eq!(&bytes[12..16], &[5, 0, 0, 0]);
        assert_eq!(bytes.len(), 16 + 32 * 5);
        // Record 1: origin.x = 1.0, tmin at +12, dir.x at +16, tmax at +28.
        let record = &bytes[16 + 32..16 + 64];
        assert_eq!(&record[..4], &1.0f32.to_le_bytes());
        assert_eq!(&record[12..16], &0.0f32.to_le_bytes());
        assert_eq!(&record[16..20], &1.0f32.to_le_bytes());
        assert_eq!(&record[28..32], &(1.0f32 - 1e-4).to_le_bytes());
    }

    #[test]
    fn zero_copy_and_copied_parses_agree() {
        let rays = sample_rays();
        let bytes = encode_rays(&rays).unwrap();
        let words = aligned(&bytes);
        let view = parse_rays(&bytemuck::cast_slice(&words)[..bytes.len()]).unwrap();
        assert_eq!(view, &rays[..]);
        assert_eq!(parse_rays_copied(&bytes).unwrap(), rays);
        // An odd start address can only be copied.
        let mut shifted = vec![0u8];
        shifted.extend_from_slice(&bytes);
        let words = aligned(&shifted);
        let misaligned = &bytemuck::cast_slice::<u32, u8>(&words)[1..=bytes.len()];
        assert!(matches!(
            parse_rays(misaligned),
            Err(FormatError::Misaligned { .. })
        ));
        assert_eq!(parse_rays_copied(misaligned).unwrap(), rays);
    }

    #[test]
    fn empty_ray_set_is_valid() {
        let bytes = encode_rays(&[]).unwrap();
        assert_eq!(bytes.len(), 16);
        assert_eq!(parse_rays_copied(&bytes).unwrap(), Vec::<Ray>::new());
    }

    #[test]
    fn malformed_ray_files_are_rejected_with_the_right_error() {
        let good = encode_rays(&sample_rays()).unwrap();
        let parse = |bytes: &[u8]| parse_rays_copied(bytes).unwrap_err();

        assert_eq!(parse(&good[..10]), FormatError::TruncatedHeader { found: 10 });
        assert_eq!(parse(&[]), FormatError::TruncatedHeader { found: 0 });

        let mut bad = good.clone();
        bad[..8].copy_from_slice(b"SRDHBVH\0");
        assert_eq!(parse(&bad), FormatError::BadMagic { found: *b"SRDHBVH\0" });
        assert!(
            parse(&bad).to_string().contains(r#""SRDHBVH\x00""#),
            "{}",
            parse(&bad)
        );

        let mut bad = good.clone();
        bad[8] = 2;
        assert_eq!(parse(&bad), FormatError::UnsupportedVersion { found: 2 });

        // One byte short, one byte long, a whole record missing.
        let expected = 16 + 32 * 5;
        assert_eq!(
            parse(&good[..good.len() - 1]),
            FormatError::SizeMismatch {
                count: 5,
                expected,
                found: expected - 1
            }
        );
        let mut long = good.clone();
        long.push(0);
        assert_eq!(
            parse(&long),
            FormatError::SizeMismatch {
                count: 5,
                expected,
                found: expected + 1
            }
        );
        let mut bad = good.clone();
        bad[12] = 6;
        let err = parse(&bad);
        assert_eq!(
            err,
            FormatError::SizeMismatch {
                count: 6,
                expected: expected + 32,
                found: expected
            }
        );
        assert!(
            err.to_string().contains("208 bytes") && err.to_string().contains("176"),
            "{err}"
        );

        // A count near u32::MAX is a size mismatch, not an allocation.
        let mut bad = good.clone();
        bad[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(
            parse(&bad),
            FormatError::SizeMismatch { count: u32::MAX, .. }
        ));
    }

    #[test]
    fn files_round_trip_and_errors_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("set.rays");
        let rays = sample_rays();
        write_rays(&path, &rays).unwrap();
        assert_eq!(read_rays(&path).unwrap(), rays);
        assert_eq!(std::fs::read(&path).unwrap(), encode_rays(&rays).unwrap());

        std::fs::write(&path, &encode_rays(&rays).unwrap()[..40]).unwrap();
        let err = read_rays(&path).unwrap_err();
        assert!(
            matches!(err.format_error(), Some(FormatError::SizeMismatch { .. })),
            "{err}"
        );
        assert!(err.to_string().starts_with(&path.display().to_string()), "{err}");

        std::fs::write(&path, b"SRDH").unwrap();
        let err = read_rays(&path).unwrap_err();
        assert_eq!(
            err.format_error(),
            Some(FormatError::TruncatedHeader { found: 4 })
        );

        let missing = dir.path().join("missing.rays");
        let err = read_rays(&missing).unwrap_err();
        assert!(matches!(err, RayFileError::Read { .. }), "{err}");
        assert!(err.to_string().contains("missing.rays"), "{err}");

        let err = write_rays(dir.path().join("no/dir/x.rays"), &rays).unwrap_err();
        assert!(matches!(err, RayFileError::Write { .. }), "{err}");
    }

    #[test]
    fn occ_files_round_trip_and_reject_bytes_other_than_0_and_1() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("set.occ");
        let answers = [true, false, false, true, true];
        write_occ(&path, &answers).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), [1, 0, 0, 1, 1]);
        assert_eq!(read_occ(&path).unwrap(), answers);
        assert_eq!(parse_occ(&[]).unwrap(), Vec::<bool>::new());

        assert_eq!(
            parse_occ(&[0, 1, 1, b'1', 7]).unwrap_err(),
            FormatError::BadOccByte {
                offset: 3,
                value: b'1'
            }
        );
        std::fs::write(&path, [0, 0, 2]).unwrap();
        let err = read_occ(&path).unwrap_err();
        assert_eq!(
            err.format_error(),
            Some(FormatError::BadOccByte { offset: 2, value: 2 })
        );
        assert!(err.to_string().contains("byte 2"), "{err}");
    }
}
