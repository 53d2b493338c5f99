//! Spreading a study over machines with the engines that already do it (a Slurm job array,
//! a Kubernetes Indexed Job): `sweep --shard i/n` runs the solves whose index is
//! i − 1 modulo n, the same split on every machine, and `merge` puts the shards' results
//! back together, refusing shards of different studies and reporting missing or duplicate
//! solves.

use super::output;
use super::results::Results;
pub use super::share::Shard;
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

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
    // What every shard of the study holds alike: all but its share, its rows and the
    // placements of its own drops.
    let header = |r: &Results| Results {
        shard: None,
        rows: Vec::new(),
        drops: Vec::new(),
        ..r.clone()
    };
    let mut drops = std::collections::BTreeMap::new();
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
        for p in &part.drops {
            match drops.insert(p.drop, p.clone()) {
                Some(other) if other != *p => {
                    return Err(refused(format!(
                        "the shards place drop {} differently ({} and {}): results of \
                         different versions of the study",
                        p.drop,
                        first_dir.display(),
                        dir.display()
                    )));
                }
                _ => {}
            }
        }
    }
    merged.drops = drops.into_values().collect();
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
    merged
        .validate()
        .map_err(|why| refused(format!("the merged results do not fit: {why}")))?;
    Ok(merged)
}

/// What [`merge`] did: the whole study's results, the files written, and how many shard
/// results files (or whole runs' `results.json`) it combined.
pub struct Merged {
    /// The whole study's results.
    pub results: Results,
    /// Every file written.
    pub written: Vec<PathBuf>,
    /// The results files combined, over every directory given.
    pub shards: usize,
}

/// `irs-uav merge DIR... --out OUT`: combines the shards ([`combine`]), writes the whole
/// study's outputs into `out`, as one run would have, and copies the shards' `solutions/`
/// (`out` may be the directory the shards share).
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Merged> {
    let shards = dirs
        .iter()
        .map(|d| results_files(d).map(|f| f.len()))
        .sum::<Result<usize>>()?;
    let merged = combine(dirs)?;
    let mut written = output::write(&merged, out)?;
    for dir in dirs {
        written.extend(copy_solutions(
            &dir.join("solutions"),
            &out.join("solutions"),
        )?);
    }
    Ok(Merged {
        results: merged,
        written,
        shards,
    })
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
