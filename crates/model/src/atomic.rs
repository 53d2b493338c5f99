//! Files written whole or not at all: each writer writes under a temporary name of its own
//! (process id and a counter, so that shards sharing a directory never write the same
//! temporary file) and renames it into place. And their counterpart on the way in: an
//! input file is read only if it is a regular file within a bound ([`read_text`]), so that a
//! device or a pipe given as a file can neither hang a run nor fill its memory.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::error::{Error, Result};

/// The temporary name of `path` for one writer: `<name>.tmp-<pid>-<n>.<ext>` (the extension
/// kept last: encoders that pick the format from it still see it).
pub fn temporary(path: &Path) -> PathBuf {
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let ext = path
        .extension()
        .map_or(String::new(), |e| format!(".{}", e.to_string_lossy()));
    path.with_extension(format!("tmp-{}-{n}{ext}", std::process::id()))
}

/// Writes `contents` to `path` through a [`temporary`] file (creating the parent directory),
/// so a reader never sees half a file; the temporary file is removed if the write fails.
pub fn write_atomic(path: &Path, contents: &str) -> Result<()> {
    let io = |source| Error::Io {
        path: path.display().to_string(),
        source,
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io)?;
    }
    let tmp = temporary(path);
    let written = std::fs::write(&tmp, contents).and_then(|()| std::fs::rename(&tmp, path));
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written.map_err(io)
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
