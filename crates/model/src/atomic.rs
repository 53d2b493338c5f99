//! Files written whole or not at all: each writer writes a temporary file of its own
//! (`tempfile`, a random name in the destination's folder, so that shards sharing a
//! directory never write the same one), flushes it to disk and renames it into place; a
//! write that fails, or is dropped before it is committed, leaves no temporary file behind.
//! And their counterpart on the way in: an input file is read only if it is a regular file
//! within a bound ([`read_text`]), so that a device or a pipe given as a file can neither
//! hang a run nor fill its memory.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// A file on its way to `path`: written under a temporary name beside it, removed when
/// dropped uncommitted, and put in place whole by [`Pending::commit`].
#[derive(Debug)]
pub struct Pending {
    file: tempfile::NamedTempFile,
    path: PathBuf,
}

impl Pending {
    /// A new, empty temporary file for `path`, in `path`'s folder (created if need be),
    /// named `.<name>.<random>.<ext>`: hidden, and with `path`'s extension last, so that
    /// encoders that pick the format from it still see it.
    pub fn new(path: &Path) -> Result<Pending> {
        let dir = path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        std::fs::create_dir_all(dir).map_err(io_error(path))?;
        let name = path
            .file_stem()
            .map_or(String::new(), |s| s.to_string_lossy().into_owned());
        let suffix = path
            .extension()
            .map_or(String::new(), |e| format!(".{}", e.to_string_lossy()));
        let prefix = format!(".{name}.");
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(&suffix);
        // A temporary file is private (0600) by default; an output is created as any other
        // file is, 0666 less the umask (0644 under the usual 022).
        #[cfg(unix)]
        builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
        let file = builder.tempfile_in(dir).map_err(io_error(path))?;
        Ok(Pending {
            file,
            path: path.to_path_buf(),
        })
    }

    /// The temporary file's path, for writers that open their output by name.
    pub fn temporary_path(&self) -> &Path {
        self.file.path()
    }

    /// The temporary file, to write into.
    pub fn file(&mut self) -> &mut std::fs::File {
        self.file.as_file_mut()
    }

    /// Flushes the file to disk and renames it to its path (then flushes the folder, where
    /// the platform allows, so that the rename survives a crash too). On an error the
    /// temporary file is removed.
    pub fn commit(self) -> Result<()> {
        let io = io_error(&self.path);
        self.file.as_file().sync_all().map_err(&io)?;
        self.file.persist(&self.path).map_err(|e| io(e.error))?;
        #[cfg(unix)]
        if let Some(dir) = self.path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::File::open(dir)
                .and_then(|d| d.sync_all())
                .map_err(&io)?;
        }
        Ok(())
    }
}

/// The [`Error::Io`] of a failed write of `path`.
fn io_error(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |source| Error::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Writes `contents` to `path` through a [`Pending`] file, so a reader never sees half a
/// file and a failed write leaves none.
pub fn write_atomic(path: &Path, contents: &str) -> Result<()> {
    let mut pending = Pending::new(path)?;
    pending
        .file()
        .write_all(contents.as_bytes())
        .map_err(io_error(path))?;
    pending.commit()
}

/// The text of the regular file `path`, refused (with the reason, to go into the caller's
/// message) if it is anything else (a directory, a device such as `/dev/zero`, a FIFO) or
/// longer than `max_bytes`; only what the file's length announced is read.
pub fn read_text(path: &Path, max_bytes: u64) -> std::result::Result<String, String> {
    use std::io::Read;
    let meta = std::fs::metadata(path).map_err(|e| e.to_string())?;
    if !meta.is_file() {
        return Err("not a regular file (a directory, device or pipe)".into());
    }
    if meta.len() > max_bytes {
        return Err(format!(
            "{} bytes, more than the {max_bytes} read at most",
            meta.len()
        ));
    }
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut text = String::new();
    file.take(max_bytes)
        .read_to_string(&mut text)
        .map_err(|e| e.to_string())?;
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("irs-uav-atomic-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    /// A written file is whole, alone in its folder (no temporary left), and readable as any
    /// file the process creates is: the mode a plain `File::create` gets beside it.
    #[test]
    fn a_written_file_is_whole_alone_and_not_private() {
        let dir = dir("write");
        let path = dir.join("out.json");
        write_atomic(&path, "{}").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "{}");
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["out.json"]);
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let plain = dir.join("plain");
            std::fs::File::create(&plain).unwrap();
            let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode(&path), mode(&plain));
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A pending file dropped uncommitted leaves nothing behind.
    #[test]
    fn a_dropped_write_leaves_nothing() {
        let dir = dir("drop");
        let mut pending = Pending::new(&dir.join("out.csv")).unwrap();
        pending.file().write_all(b"half").unwrap();
        drop(pending);
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
