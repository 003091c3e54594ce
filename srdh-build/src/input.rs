//! Input: what every reader checks before it opens a file, and the
//! triangles of an indexed mesh.

use crate::error::IndexError;
use srdh_core::Triangle;
use std::io;
use std::path::Path;

/// Check that `path` is a regular file before it is opened: opening a FIFO
/// would block until a writer comes, and reading a directory fails with a
/// message that names no cause.
///
/// # Errors
/// The metadata's own error, or one that says "it is a directory, not a
/// file" or "not a regular file".
pub fn check_regular_file(path: impl AsRef<Path>) -> io::Result<()> {
    let path = path.as_ref();
    let meta = std::fs::metadata(path)?;
    if meta.is_dir() {
        return Err(io::Error::other("it is a directory, not a file"));
    }
    if !meta.is_file() {
        return Err(io::Error::other("not a regular file"));
    }
    Ok(())
}

/// The triangles of an indexed mesh, in `indices` order: triangle `i` has
/// the corners `positions[indices[i][0]]`, `positions[indices[i][1]]`,
/// `positions[indices[i][2]]`. Positions are `[f32; 3]` or glam's `Vec3`,
/// indices `[u32; 3]` or glam's `UVec3`.
///
/// # Errors
/// An [`IndexError`] naming the first triangle with an index past the last
/// position, and that index.
pub fn indexed_triangles(
    positions: &[impl Copy + Into<[f32; 3]>],
    indices: &[impl Copy + Into<[u32; 3]>],
) -> Result<Vec<Triangle>, IndexError> {
    indices
        .iter()
        .enumerate()
        .map(|(triangle, &corners)| {
            let corners: [u32; 3] = corners.into();
            let corner = |k: usize| {
                positions
                    .get(corners[k] as usize)
                    .map(|&p| p.into())
                    .ok_or(IndexError {
                        triangle,
                        index: corners[k],
                        positions: positions.len(),
                    })
            };
            Ok(Triangle::new(corner(0)?, corner(1)?, corner(2)?))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn directories_and_missing_files_are_errors_that_say_so() {
        let dir = tempfile::tempdir().unwrap();
        let err = check_regular_file(dir.path()).unwrap_err();
        assert!(err.to_string().contains("is a directory"), "{err}");
        let missing = dir.path().join("missing");
        assert_eq!(
            check_regular_file(&missing).unwrap_err().kind(),
            io::ErrorKind::NotFound
        );
        let file = dir.path().join("f");
        std::fs::write(&file, b"x").unwrap();
        assert!(check_regular_file(&file).is_ok());
        #[cfg(unix)]
        {
            let fifo = dir.path().join("fifo");
            let made = std::process::Command::new("mkfifo").arg(&fifo).status();
            if made.is_ok_and(|s| s.success()) {
                let err = check_regular_file(&fifo).unwrap_err();
                assert!(err.to_string().contains("not a regular file"), "{err}");
            }
        }
    }
}
