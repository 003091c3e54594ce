//! Atomic file replacement: every file this crate writes goes through
//! [`write_atomic`], so a reader (or the next run) sees either the old file or
//! the complete new one, never a prefix left by a killed process. An output
//! that is not a regular file is never replaced: a character device or FIFO
//! (`/dev/null`, a pipe) is written into, a symbolic link's target is
//! replaced, anything else is refused.

use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

/// Random characters in a temporary file's name.
const RANDOM_LEN: usize = 6;

/// Write `path` atomically: `write` fills a temporary file in the same
/// directory, which is flushed, synced and then renamed over `path`.
///
/// The temporary file lives beside the target because a rename is only atomic
/// within one file system; it is hidden and named after the target
/// (`.NAME.XXXXXX.tmp`, six random letters and digits), and removed again if
/// `write` or any later step fails. A process killed outright (`SIGKILL`, a
/// power cut) while writing cannot remove it: see
/// [`remove_stale_temporaries`].
/// The contents are synced before the rename so that a crash right after it
/// cannot leave an empty file under the new name.
///
/// # Errors
/// The I/O error when the directory is not writable, `write` fails, or the
/// final sync or rename fails; `path` is then untouched. Callers wrap it with
/// the path in their own error type.
pub fn write_atomic<F>(path: impl AsRef<Path>, write: F) -> io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let path = &resolve_links(path.as_ref())?;
    match Output::of(path) {
        Output::Stream => {
            // Written into, never created or truncated: it cannot be half-written.
            let file = std::fs::OpenOptions::new().write(true).open(path)?;
            let mut writer = BufWriter::new(file);
            write(&mut writer)?;
            return writer.flush();
        }
        Output::Other => {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "not a regular file, character device or FIFO",
            ))
        }
        Output::File => {}
    }
    let (dir, prefix) = temporary_prefix(path);
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp").rand_bytes(RANDOM_LEN);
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

/// What an output path names, its links followed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Output {
    /// A regular file, or nothing yet: replaced atomically.
    File,
    /// A character device or FIFO: written into.
    Stream,
    /// A directory, block device or socket: refused.
    Other,
}

impl Output {
    /// What `path` (its links followed) names; [`Output::File`] when it
    /// cannot be looked at (absent, say), and writing it will tell why.
    #[must_use]
    pub fn of(path: &Path) -> Output {
        match std::fs::metadata(path) {
            Ok(meta) if is_stream(&meta) => Output::Stream,
            Ok(meta) if !meta.is_file() => Output::Other,
            _ => Output::File,
        }
    }
}

#[cfg(unix)]
fn is_stream(meta: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::FileTypeExt;
    meta.file_type().is_char_device() || meta.file_type().is_fifo()
}

#[cfg(not(unix))]
fn is_stream(_: &std::fs::Metadata) -> bool {
    false
}

/// Most symbolic links [`resolve_links`] follows, as Linux's `ELOOP` limit.
const MAX_LINKS: usize = 40;

/// `path` with its symbolic links followed to what they finally name (which
/// need not exist yet), so that replacing it replaces the link's target,
/// not the link.
///
/// # Errors
/// When a link cannot be read, or more than 40 are chained (a loop).
pub fn resolve_links(path: &Path) -> io::Result<PathBuf> {
    let mut path = path.to_owned();
    for _ in 0..MAX_LINKS {
        match std::fs::symlink_metadata(&path) {
            Ok(meta) if meta.file_type().is_symlink() => {
                let target = std::fs::read_link(&path)?;
                path = match path.parent() {
                    Some(dir) if target.is_relative() => dir.join(target),
                    _ => target,
                };
            }
            _ => return Ok(path),
        }
    }
    Err(io::Error::other(format!(
        "more than {MAX_LINKS} symbolic links from {}",
        path.display()
    )))
}

/// The directory of `path`'s temporaries and their name prefix, `.NAME.`.
fn temporary_prefix(path: &Path) -> (&Path, String) {
    let dir = match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => dir,
        _ => Path::new("."),
    };
    let prefix = match path.file_name() {
        Some(name) => format!(".{}.", name.to_string_lossy()),
        None => ".srdh.".to_owned(),
    };
    (dir, prefix)
}

/// Remove the temporary files of `path` that [`write_atomic`] calls killed
/// while writing left behind: regular files beside `path` named exactly
/// `.NAME.XXXXXX.tmp` (six letters and digits) whose last change is at
/// least `older_than` ago. Returns the files removed.
///
/// A live write keeps changing its temporary until it renames it, so with a
/// generous `older_than` (minutes) this never removes the file of a write
/// that is still running, say a second bake to the same output.
///
/// # Errors
/// When the directory cannot be listed; files that cannot be removed are
/// skipped.
pub fn remove_stale_temporaries(path: &Path, older_than: Duration) -> io::Result<Vec<PathBuf>> {
    let (dir, prefix) = temporary_prefix(path);
    let now = SystemTime::now();
    let mut removed = Vec::new();
    for entry in std::fs::read_dir(dir)? {
        let Ok(entry) = entry else { continue };
        let name = entry.file_name();
        let Some(name) = name.to_str() else { continue };
        let random = name
            .strip_prefix(prefix.as_str())
            .and_then(|rest| rest.strip_suffix(".tmp"));
        if !random.is_some_and(|r| r.len() == RANDOM_LEN && r.bytes().all(|b| b.is_ascii_alphanumeric())) {
            continue;
        }
        // `DirEntry::metadata` does not follow symbolic links.
        let Ok(meta) = entry.metadata() else { continue };
        let age = meta.modified().ok().and_then(|m| now.duration_since(m).ok());
        if meta.is_file()
            && age.is_some_and(|age| age >= older_than)
            && std::fs::remove_file(entry.path()).is_ok()
        {
            removed.push(entry.path());
        }
    }
    removed.sort();
    Ok(removed)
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
    fn a_symbolic_link_is_followed_and_a_device_written_into() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("target.bin");
        std::fs::write(&target, b"old").unwrap();
        let link = dir.path().join("link.bin");
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink("target.bin", &link).unwrap();
            write_atomic(&link, |w| w.write_all(b"new")).unwrap();
            assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
            assert_eq!(std::fs::read(&target).unwrap(), b"new");
            write_atomic(Path::new("/dev/null"), |w| w.write_all(b"discarded")).unwrap();
            assert_eq!(Output::of(Path::new("/dev/null")), Output::Stream);
        }
        assert_eq!(Output::of(dir.path()), Output::Other);
        assert!(write_atomic(dir.path(), |w| w.write_all(b"x")).is_err());
    }

    #[test]
    fn a_missing_directory_is_an_error_not_a_panic() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("no/such/dir/out.bin");
        assert!(write_atomic(&path, |w| w.write_all(b"x")).is_err());
    }

    #[test]
    fn only_old_temporaries_of_the_same_target_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.srdh");
        let old = SystemTime::now() - Duration::from_secs(3600);
        let make = |name: &str, stale: bool| {
            let file = std::fs::File::create(dir.path().join(name)).unwrap();
            if stale {
                file.set_modified(old).unwrap();
            }
        };
        make(".out.srdh.aB3xY9.tmp", true); // removed
        make(".out.srdh.Zz0000.tmp", false); // too recent: a write may be running
        make(".out.srdh.backup1.tmp", true); // not six random characters
        make(".out.srdh.ab-cd_.tmp", true); // not letters and digits
        make(".other.srdh.aB3xY9.tmp", true); // another target's
        make("out.srdh", true);
        std::fs::create_dir(dir.path().join(".out.srdh.dir000.tmp")).unwrap();
        let removed = remove_stale_temporaries(&path, Duration::from_secs(600)).unwrap();
        assert_eq!(removed, [dir.path().join(".out.srdh.aB3xY9.tmp")]);
        let mut left = leftovers(dir.path());
        left.sort();
        assert_eq!(
            left,
            [
                ".other.srdh.aB3xY9.tmp",
                ".out.srdh.Zz0000.tmp",
                ".out.srdh.ab-cd_.tmp",
                ".out.srdh.backup1.tmp",
                ".out.srdh.dir000.tmp",
                "out.srdh"
            ]
        );
        // What write_atomic makes is what this removes.
        let killed = tempfile::Builder::new()
            .prefix(".out.srdh.")
            .suffix(".tmp")
            .rand_bytes(RANDOM_LEN)
            .tempfile_in(dir.path())
            .unwrap();
        let (file, temp_path) = killed.keep().unwrap();
        file.set_modified(old).unwrap();
        assert_eq!(
            remove_stale_temporaries(&path, Duration::from_secs(600)).unwrap(),
            [temp_path]
        );
        assert!(remove_stale_temporaries(&dir.path().join("no/such/out.srdh"), Duration::ZERO).is_err());
    }
}
