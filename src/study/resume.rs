//! What `sweep --resume` may continue: the output directory of the same study, or one that
//! holds no study yet. A directory holding another study's results or cache is refused,
//! naming what differs, instead of being overwritten by a fresh run.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::file::DesignKind;
use super::results::Results;
use crate::error::{Error, Result};

/// The parts of a `results.json` that tell one study from another (the rows are skipped
/// as they are read, not held).
#[derive(Deserialize)]
struct Header {
    #[serde(default)]
    format: u32,
    #[serde(default)]
    study_hash: String,
    #[serde(default)]
    name: String,
    #[serde(default)]
    keys: Vec<String>,
    #[serde(default)]
    grid: Vec<Vec<serde_json::Value>>,
    #[serde(default)]
    designs: Vec<DesignKind>,
    #[serde(default)]
    drop_count: usize,
}

/// The files of `dir` whose names start with `prefix` and end with `suffix`, sorted.
fn named(dir: &Path, prefix: &str, suffix: &str) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut out: Vec<PathBuf> = (entries.filter_map(|e| e.ok().map(|e| e.path())))
        .filter(|p| {
            (p.file_name().and_then(|n| n.to_str()))
                .is_some_and(|n| n.starts_with(prefix) && n.ends_with(suffix))
        })
        .collect();
    out.sort();
    out
}

/// What differs between the study of `theirs` and `ours`, in words.
fn differences(theirs: &Header, ours: &Results) -> String {
    let mut out = Vec::new();
    if theirs.format != ours.format {
        return format!(
            "its results.json is of format {} (another version of irs-uav), this one's of {}",
            theirs.format, ours.format
        );
    }
    if theirs.name != ours.name {
        out.push(format!(
            "the name (`{}`, here `{}`)",
            theirs.name, ours.name
        ));
    }
    if theirs.keys != ours.keys {
        out.push(format!(
            "the grid's keys ({}; here {})",
            theirs.keys.join(", "),
            ours.keys.join(", ")
        ));
    } else if theirs.grid != ours.grid {
        let k = (0..ours.keys.len())
            .find(|&k| theirs.grid.get(k) != ours.grid.get(k))
            .unwrap_or(0);
        out.push(format!(
            "the grid's values of `{}`",
            ours.keys.get(k).map_or("?", String::as_str)
        ));
    }
    if theirs.designs != ours.designs {
        let names = |d: &[DesignKind]| d.iter().map(|d| d.name()).collect::<Vec<_>>().join(", ");
        out.push(format!(
            "the designs ({}; here {})",
            names(&theirs.designs),
            names(&ours.designs)
        ));
    }
    if theirs.drop_count != ours.drop_count {
        out.push(format!(
            "the drops ({}; here {})",
            theirs.drop_count, ours.drop_count
        ));
    }
    if out.is_empty() {
        "the base scenarios, the set overrides, the seed or the solve settings differ".into()
    } else {
        out.join(", ") + " differ"
    }
}

/// Refuses to resume into `out` when it holds the results or the cache of a study other
/// than that of `ours` (its header: any share of the study): its files would be replaced
/// by a fresh run. The message names what differs.
pub fn ensure_same_study(out: &Path, ours: &Results) -> Result<()> {
    let refuse = |why: String| {
        Error::invalid(
            "out",
            out.display(),
            format!(
                "the output directory of this study to resume it, or one without a study \
                 ({why}); give another --out, or leave out --resume to replace it"
            ),
        )
    };
    let mut results = named(out, "results-shard-", ".json");
    results.extend(named(out, "results.json", ".json"));
    for file in results {
        // Only a regular file is read (a FIFO of that name would never end).
        let regular = std::fs::metadata(&file).is_ok_and(|m| m.is_file());
        let Some(text) = regular.then(|| std::fs::File::open(&file).ok()).flatten() else {
            continue;
        };
        let header: Header =
            serde_json::from_reader(std::io::BufReader::new(text)).map_err(|e| {
                refuse(format!(
                    "{} is not a readable results.json: {e}",
                    file.display()
                ))
            })?;
        if header.study_hash != ours.study_hash {
            return Err(refuse(format!(
                "{} holds study `{}` ({}), not this study ({}): {}",
                file.display(),
                header.name,
                header.study_hash,
                ours.study_hash,
                differences(&header, ours)
            )));
        }
    }
    let caches = named(&out.join(".cache"), "study-", ".jsonl");
    let ours_prefix = format!("study-{}", ours.study_hash);
    let mine = |p: &PathBuf| {
        (p.file_name().and_then(|n| n.to_str())).is_some_and(|n| n.starts_with(&ours_prefix))
    };
    if let Some(other) = caches.iter().find(|p| !mine(p))
        && !caches.iter().any(mine)
    {
        return Err(refuse(format!(
            "{} is the cache of another study, not of this one ({})",
            other.display(),
            ours.study_hash
        )));
    }
    Ok(())
}
