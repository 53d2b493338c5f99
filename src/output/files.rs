//! The files of one solve or evaluation, written together: `solution.json`, the trajectory CSV
//! (and the NPY of large phases) and, unless left out, the pictures; and the check, before any
//! work starts, that the output directory can be written at all.

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::solve::Solution;

/// Fails, naming `out`, before any work when `dir` cannot be created or written.
pub fn ensure_writable(dir: &Path) -> Result<()> {
    let io = |e: std::io::Error| {
        Error::invalid(
            "out",
            format!("{} ({e})", dir.display()),
            "a directory that can be created and written",
        )
    };
    std::fs::create_dir_all(dir).map_err(io)?;
    let probe = dir.join(".irs-uav-write-test");
    std::fs::write(&probe, b"").map_err(io)?;
    std::fs::remove_file(&probe).map_err(io)
}

/// `solution.json`, `trajectory.csv` (and `irs_phases.npy` when large) and, with `plots`, the
/// pictures; returns every path written.
pub fn write_all(dir: &Path, solution: &Solution, plots: bool) -> Result<Vec<PathBuf>> {
    let mut written = super::write_solution(dir, solution)?;
    if plots {
        written.extend(super::plots::write_solve_plots(dir, solution)?);
    }
    Ok(written)
}
