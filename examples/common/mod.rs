//! What the examples share: their arguments and their output directory.

use std::path::{Path, PathBuf};

/// `--out DIR` (or DIR alone, as before) and the named values `names`; the default
/// directory is `results`.
pub fn arguments(names: &[&str]) -> (PathBuf, Vec<Option<String>>) {
    let mut out = None;
    let mut values = vec![None; names.len()];
    let mut positional = Vec::new();
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        if arg == "--out" {
            out = args.next();
        } else if let Some(i) = names.iter().position(|n| arg == format!("--{n}")) {
            values[i] = args.next();
        } else {
            positional.push(arg);
        }
    }
    let mut positional = positional.into_iter();
    let out = out
        .or_else(|| positional.next())
        .unwrap_or_else(|| "results".into());
    for value in values.iter_mut() {
        if value.is_none() {
            *value = positional.next();
        }
    }
    (PathBuf::from(out), values)
}

/// Creates `out` (refusing, naming it, one that cannot be created or written), before any
/// solve.
pub fn output_dir(out: &Path) -> irs_uav::Result<()> {
    irs_uav::output::files::ensure_writable(out)
}
