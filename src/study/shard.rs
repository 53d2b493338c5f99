//! Spreading a study over machines with the engines that already do it (a Slurm job array,
//! a Kubernetes Indexed Job): `sweep --shard i/n` runs the solves whose index is
//! i − 1 modulo n, the same split on every machine, and `merge` puts the shards' results
//! back together, refusing shards of different studies and reporting missing or duplicate
//! solves.

use std::path::{Path, PathBuf};
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::output::{self, Results};
use crate::error::{Error, Result};

/// Share `index` of `count` (1-based: `1/3`, `2/3`, `3/3`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// Which share, 1 to `count`.
    pub index: usize,
    /// How many shares.
    pub count: usize,
}

impl Shard {
    /// True if the solve of index `unit` belongs to this share (round robin over the
    /// study's order, so every share gets points of every part of the grid).
    pub fn owns(&self, unit: usize) -> bool {
        unit % self.count == self.index - 1
    }
}

impl FromStr for Shard {
    type Err = Error;

    fn from_str(text: &str) -> Result<Shard> {
        let bad = || Error::InvalidParameter {
            name: "--shard".into(),
            value: text.to_string(),
            allowed: "i/n with 1 <= i <= n, e.g. 1/3 (Kubernetes' 0-based \
                      JOB_COMPLETION_INDEX is i - 1)"
                .into(),
        };
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if index == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl Shard {
    /// The suffix of this share's files, `shard-<i>-of-<n>`: shards may share one output
    /// directory (a volume every machine mounts) without overwriting each other.
    pub fn suffix(&self) -> String {
        format!("shard-{}-of-{}", self.index, self.count)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

fn refused(message: String) -> Error {
    Error::Merge(message)
}

/// Keys of `rows` for a message: the first ten, then how many more.
fn listed<'a>(keys: impl Iterator<Item = &'a str>) -> String {
    let keys: Vec<&str> = keys.collect();
    let mut text = keys.iter().take(10).copied().collect::<Vec<_>>().join(", ");
    if keys.len() > 10 {
        text.push_str(&format!(" and {} more", keys.len() - 10));
    }
    text
}

/// The results files of a sweep output directory: its shards' `results-shard-*.json` if it
/// has any, else its whole run's `results.json`.
fn results_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir)
        .map_err(|e| refused(format!("{}: a sweep output directory ({e})", dir.display())))?;
    let mut shards: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("results-shard-") && n.ends_with(".json"))
        })
        .collect();
    shards.sort();
    if shards.is_empty() {
        shards.push(dir.join("results.json"));
    }
    Ok(shards)
}

/// Combines the results in the sweep output directories `dirs` (each with the results of
/// one or more shards of one study, or of a whole run of it) into the whole study's
/// results. Every solve must appear exactly once.
pub fn combine(dirs: &[PathBuf]) -> Result<Results> {
    let mut parts = Vec::new();
    for dir in dirs {
        for file in results_files(dir)? {
            let part = output::read(&file)?;
            parts.push((file, part));
        }
    }
    let Some((first_dir, first)) = parts.first() else {
        return Err(refused("no sweep output directory given".into()));
    };
    // What every shard of the study holds alike: all but its share and its rows.
    let header = |r: &Results| Results {
        shard: None,
        rows: Vec::new(),
        ..r.clone()
    };
    let study = header(first);
    let mut merged = header(first);
    for (dir, part) in &parts {
        if header(part) != study {
            return Err(refused(format!(
                "the shards come from different studies: {} holds study {} ({}), {} holds \
                 study {} ({})",
                first_dir.display(),
                first.study_hash,
                first.name,
                dir.display(),
                part.study_hash,
                part.name
            )));
        }
        merged.rows.extend(part.rows.iter().cloned());
    }
    merged.rows.sort_by_key(|r| r.index);
    let duplicates = merged.rows.windows(2).filter(|w| w[0].index == w[1].index);
    let duplicates = listed(duplicates.map(|w| w[1].key.as_str()));
    if !duplicates.is_empty() {
        return Err(refused(format!(
            "solves held by more than one shard: {duplicates} (the same shard given twice?)"
        )));
    }
    let held: std::collections::HashSet<usize> = merged.rows.iter().map(|r| r.index).collect();
    let missing: Vec<String> = (0..merged.units)
        .filter(|i| !held.contains(i))
        .map(|i| merged.unit_key(i))
        .collect();
    if !missing.is_empty() || merged.rows.len() != merged.units {
        return Err(refused(format!(
            "the shards hold {} of the study's {} solves; missing {} (a shard not given, or \
             not finished?)",
            merged.rows.len(),
            merged.units,
            listed(missing.iter().map(String::as_str))
        )));
    }
    Ok(merged)
}

/// `irs-uav merge DIR... --out OUT`: combines the shards ([`combine`]), writes the whole
/// study's outputs into `out`, as one run would have, and copies the shards' `solutions/`
/// (`out` may be the directory the shards share).
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<(Results, Vec<PathBuf>)> {
    let merged = combine(dirs)?;
    let mut written = output::write(&merged, out)?;
    for dir in dirs {
        written.extend(copy_solutions(
            &dir.join("solutions"),
            &out.join("solutions"),
        )?);
    }
    Ok((merged, written))
}

/// Copies every `<key>/` folder of `from` into `to` (nothing if `from` does not exist).
fn copy_solutions(from: &Path, to: &Path) -> Result<Vec<PathBuf>> {
    let io = |path: &Path| {
        let path = path.display().to_string();
        move |source| Error::Io { path, source }
    };
    let mut written = Vec::new();
    let Ok(entries) = std::fs::read_dir(from) else {
        return Ok(written);
    };
    for entry in entries {
        let entry = entry.map_err(io(from))?;
        let target = to.join(entry.file_name());
        if target == entry.path() {
            continue;
        }
        std::fs::create_dir_all(&target).map_err(io(&target))?;
        for file in std::fs::read_dir(entry.path()).map_err(io(&entry.path()))? {
            let file = file.map_err(io(&entry.path()))?;
            let dest = target.join(file.file_name());
            std::fs::copy(file.path(), &dest).map_err(io(&dest))?;
            written.push(dest);
        }
    }
    Ok(written)
}
