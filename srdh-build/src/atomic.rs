//! Atomic file replacement: every file this crate writes goes through
//! [`write_atomic`], so a reader (or the next run) sees either the old file or
//! the complete new one, never a prefix left by a killed process.

use std::io::{self, BufWriter, Write};
use std::path::Path;

/// Write `path` atomically: `write` fills a temporary file in the same
/// directory, which is flushed, synced and then renamed over `path`.
///
/// The temporary file lives beside the target because a rename is only atomic
/// within one file system; it is hidden and named after the target
/// (`.NAME.XXXXXX.tmp`), and removed again if `write` or any later step fails.
/// The contents are synced before the rename so that a crash right after it
/// cannot leave an empty file under the new name.
///
/// # Errors
/// The I/O error when the directory is not writable, `write` fails, or the
/// final sync or rename fails; `path` is then untouched. Callers wrap it with
/// the path in their own error type.
pub fn write_atomic<F>(path: &Path, write: F) -> io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let dir = match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    };
    let prefix = match path.file_name() {
        Some(name) => format!(".{}.", name.to_string_lossy()),
        None => ".srdh.".to_owned(),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp");
    // `tempfile` creates files readable by the owner only, which suits secrets,
    // not data files; ask for the usual mode (the umask still applies).
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o666));
    }
    let mut temp = builder.tempfile_in(dir)?;
    {
        let mut writer = BufWriter::new(temp.as_file_mut());
        write(&mut writer)?;
        writer.flush()?;
    }
    temp.as_file().sync_all()?;
    temp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn leftovers(dir: &Path) -> Vec<String> {
        std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect()
    }

    #[test]
    fn writes_and_replaces_the_whole_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.bin");
        write_atomic(&path, |w| w.write_all(b"first version")).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"first version");
        write_atomic(&path, |w| w.write_all(b"second")).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        assert_eq!(leftovers(dir.path()), ["out.bin"]);
    }

    #[test]
    fn a_failing_writer_leaves_the_old_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.bin");
        std::fs::write(&path, b"old").unwrap();
        let err = write_atomic(&path, |w| {
            w.write_all(b"partial new contents")?;
            Err(io::Error::other("killed half way"))
        })
        .unwrap_err();
        assert_eq!(err.to_string(), "killed half way");
        assert_eq!(std::fs::read(&path).unwrap(), b"old");
        assert_eq!(leftovers(dir.path()), ["out.bin"]);
    }

    #[test]
    fn a_missing_directory_is_an_error_not_a_panic() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("no/such/dir/out.bin");
        assert!(write_atomic(&path, |w| w.write_all(b"x")).is_err());
    }
}
