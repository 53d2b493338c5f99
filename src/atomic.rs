//! Files written whole or not at all: each writer writes under a temporary name of its own
//! (process id and a counter, so that shards sharing a directory never write the same
//! temporary file) and renames it into place.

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
