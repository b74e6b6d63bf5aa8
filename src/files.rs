//! Reading inputs that cannot block or fill memory, and writing outputs that a crash or a
//! kill cannot leave half-written: a temporary file beside the target, flushed and synced,
//! then renamed over it.

use std::fs::File;
use std::io::{Error, ErrorKind, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// The temporary files of outputs not yet committed, so an exit that skips destructors (a
/// second Ctrl-C) can remove them: [`remove_temporaries`].
static TEMPORARIES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn temporaries() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    TEMPORARIES.lock().unwrap_or_else(|e| e.into_inner())
}

/// Removes every output's temporary file (before an exit that skips destructors); the
/// targets are left as they were.
pub fn remove_temporaries() {
    for temp in temporaries().drain(..) {
        let _ = std::fs::remove_file(temp);
    }
}

/// Reads a text file of at most `limit` bytes. A FIFO, a device or a folder is refused before
/// anything is read, so nothing blocks or fills memory.
pub fn read_bounded(path: &Path, limit: u64) -> std::io::Result<String> {
    // Looked at before it is opened: opening a FIFO blocks until someone writes to it.
    if !std::fs::metadata(path)?.is_file() {
        return Err(Error::new(ErrorKind::InvalidInput, "not a regular file"));
    }
    let file = File::open(path)?;
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(Error::new(ErrorKind::InvalidInput, "not a regular file"));
    }
    let too_big = || {
        Error::new(
            ErrorKind::InvalidData,
            format!("larger than the {limit} bytes allowed"),
        )
    };
    if meta.len() > limit {
        return Err(too_big());
    }
    let mut text = String::new();
    file.take(limit + 1).read_to_string(&mut text)?;
    if text.len() as u64 > limit {
        return Err(too_big());
    }
    Ok(text)
}

/// An output file that appears whole or not at all. [`AtomicFile::create`] checks at once
/// that the target can be written, without touching it; the content goes to a temporary file
/// in the same folder, which [`AtomicFile::commit`] syncs and renames over the target. Dropped
/// without a commit, the temporary file is removed and the target is as it was.
///
/// A symbolic link is followed: the file it names is replaced, the link stays. A character
/// device or a FIFO (`/dev/null`, `/dev/stdout`, a named pipe) is never replaced: the content
/// is kept in memory and written to it directly at the commit. A socket or a block device is
/// refused.
pub struct AtomicFile {
    target: PathBuf,
    sink: Sink,
}

enum Sink {
    /// A regular file, or a new one: a temporary file beside it, renamed over it.
    Replace { temp: PathBuf, file: Option<File> },
    /// A device or FIFO: the content, written to it at the commit.
    Direct(Vec<u8>),
}

/// Links followed at most, as the kernel does.
const MAX_LINKS: usize = 40;

impl AtomicFile {
    /// Prepares to write `target`: its folder must exist and be writable, and the target must
    /// not be a folder or a read-only file.
    pub fn create(target: &Path) -> std::io::Result<AtomicFile> {
        // What the path names, links followed (a device or FIFO is then opened through the
        // path itself: `/dev/stdout` names a link the kernel alone can follow).
        let meta = std::fs::metadata(target);
        let target = match &meta {
            Ok(m) if m.is_file() => target.canonicalize()?,
            Ok(_) => target.to_path_buf(),
            // A new file, or a link to one: the file is created where the link points.
            Err(_) => followed(target)?,
        };
        if let Ok(meta) = meta {
            use std::os::unix::fs::FileTypeExt;
            let kind = meta.file_type();
            if meta.is_dir() {
                return Err(Error::new(ErrorKind::IsADirectory, "is a folder"));
            }
            if kind.is_socket() || kind.is_block_device() {
                return Err(Error::new(
                    ErrorKind::InvalidInput,
                    "is a socket or a block device, not a file to write a report to",
                ));
            }
            if meta.permissions().readonly() {
                return Err(Error::new(ErrorKind::PermissionDenied, "is read-only"));
            }
            if kind.is_char_device() || kind.is_fifo() {
                return Ok(AtomicFile {
                    target,
                    sink: Sink::Direct(Vec::new()),
                });
            }
        }
        let temp = temp_path(&target);
        let mut live = temporaries();
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temp)?;
        live.push(temp.clone());
        drop(live);
        Ok(AtomicFile {
            target,
            sink: Sink::Replace {
                temp,
                file: Some(file),
            },
        })
    }

    /// Where the content goes until the commit, for a writer that opens its own file; `None`
    /// for a device or FIFO, written directly.
    #[cfg_attr(not(feature = "record"), allow(dead_code))] // the recorder's
    pub fn temp_path(&self) -> Option<&Path> {
        match &self.sink {
            Sink::Replace { temp, .. } => Some(temp),
            Sink::Direct(_) => None,
        }
    }

    /// Syncs the content and renames it over the target (or writes it to the device).
    pub fn commit(mut self) -> std::io::Result<()> {
        match &mut self.sink {
            Sink::Direct(bytes) => {
                // Opened now, not before: a FIFO's open waits for its reader.
                let mut out = std::fs::OpenOptions::new().write(true).open(&self.target)?;
                out.write_all(bytes)?;
                out.flush()
            }
            Sink::Replace { temp, file } => {
                let file = file.take().expect("committed once");
                file.sync_all()?;
                drop(file);
                let mut live = temporaries();
                let renamed = std::fs::rename(&*temp, &self.target);
                live.retain(|t| t != temp);
                drop(live);
                if let Err(e) = renamed {
                    let _ = std::fs::remove_file(&*temp);
                    return Err(e);
                }
                // The rename itself is durable once the folder is synced (best effort).
                if let Some(dir) = self.target.parent().filter(|d| !d.as_os_str().is_empty()) {
                    let _ = File::open(dir).and_then(|d| d.sync_all());
                }
                Ok(())
            }
        }
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match &mut self.sink {
            Sink::Replace { file, .. } => file.as_mut().expect("not committed").write(buf),
            Sink::Direct(bytes) => {
                bytes.extend_from_slice(buf);
                Ok(buf.len())
            }
        }
    }
    fn flush(&mut self) -> std::io::Result<()> {
        match &mut self.sink {
            Sink::Replace { file, .. } => file.as_mut().expect("not committed").flush(),
            Sink::Direct(_) => Ok(()),
        }
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if let Sink::Replace { temp, file } = &mut self.sink
            && file.take().is_some()
        {
            let mut live = temporaries();
            let _ = std::fs::remove_file(&*temp);
            live.retain(|t| t != temp);
        }
    }
}

/// `path` with its symbolic links followed to the file they name (which need not exist).
fn followed(path: &Path) -> std::io::Result<PathBuf> {
    let mut here = path.to_path_buf();
    for _ in 0..MAX_LINKS {
        match std::fs::symlink_metadata(&here) {
            Ok(meta) if meta.file_type().is_symlink() => {
                let to = std::fs::read_link(&here)?;
                here = match here.parent() {
                    Some(dir) if to.is_relative() => dir.join(to),
                    _ => to,
                };
            }
            _ => return Ok(here),
        }
    }
    Err(Error::new(
        ErrorKind::InvalidInput,
        format!("more than {MAX_LINKS} symbolic links in a row"),
    ))
}

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut file = AtomicFile::create(path)?;
    file.write_all(bytes)?;
    file.commit()
}

/// A temporary name beside `target`, unique in this process.
fn temp_path(target: &Path) -> PathBuf {
    static NEXT: AtomicU64 = AtomicU64::new(0);
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".into());
    let k = NEXT.fetch_add(1, Ordering::Relaxed);
    target.with_file_name(format!(".{name}.{}-{k}.tmp", std::process::id()))
}

/// The path as the file system resolves it (its folder canonicalised when the file does not
/// exist yet), to tell whether two paths name the same file.
pub fn resolved(path: &Path) -> PathBuf {
    if let Ok(p) = path.canonicalize() {
        return p;
    }
    let parent = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    match (parent.canonicalize(), path.file_name()) {
        (Ok(dir), Some(name)) => dir.join(name),
        _ => path.to_path_buf(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_uncommitted_output_leaves_the_old_file_and_no_temporary() {
        let dir = std::env::temp_dir().join(format!("fleetcredit-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let target = dir.join("report.json");
        std::fs::write(&target, "old").unwrap();
        {
            let mut out = AtomicFile::create(&target).unwrap();
            out.write_all(b"half of the new").unwrap();
            assert_eq!(std::fs::read_to_string(&target).unwrap(), "old");
        }
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "old");
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            1,
            "no temporary left"
        );
        write_atomic(&target, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "new");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_device_is_written_not_replaced_and_a_link_is_followed() {
        let mut null = AtomicFile::create(Path::new("/dev/null")).unwrap();
        assert!(null.temp_path().is_none());
        null.write_all(b"a report").unwrap();
        null.commit().unwrap();
        let meta = std::fs::metadata("/dev/null").unwrap();
        use std::os::unix::fs::FileTypeExt;
        assert!(
            meta.file_type().is_char_device(),
            "/dev/null is still a device"
        );
        let mut full = AtomicFile::create(Path::new("/dev/full")).unwrap();
        full.write_all(b"a report").unwrap();
        assert!(
            full.commit().is_err(),
            "a full device is an error, not a success"
        );

        let dir = std::env::temp_dir().join(format!("fleetcredit-link-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (real, link) = (dir.join("real.json"), dir.join("link.json"));
        std::fs::write(&real, "old").unwrap();
        std::os::unix::fs::symlink("real.json", &link).unwrap();
        write_atomic(&link, b"new").unwrap();
        assert!(
            std::fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        assert_eq!(std::fs::read_to_string(&real).unwrap(), "new");
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            2,
            "no temporary left"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_fifo_or_a_folder_is_refused_before_reading() {
        let err = read_bounded(Path::new("/"), 10).unwrap_err();
        assert_eq!(err.kind(), ErrorKind::InvalidInput);
        let err = read_bounded(Path::new("/dev/zero"), 10).unwrap_err();
        assert_eq!(err.kind(), ErrorKind::InvalidInput);
    }
}
