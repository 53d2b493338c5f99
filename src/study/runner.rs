//! The machinery every sweep runs on, the paper's figures and `sweep`'s studies alike: a
//! list of jobs solved in parallel (rayon), each result appended to a JSON-lines cache as
//! soon as it is known, so an interrupted run resumes where it stopped, and a progress bar
//! on the terminal. The files a sweep finally writes are written whole, by rename
//! ([`crate::output::write_atomic`]), once its jobs have finished.

use std::collections::HashMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::error::{Error, Result};
use crate::output::write_atomic;

/// The largest `results.json` (or cache) read, in bytes: 64 GiB.
pub const MAX_RESULTS_BYTES: u64 = 1 << 36;

/// A job's result as the cache holds it: one JSON line, found again by its key.
pub trait Cached: Serialize + DeserializeOwned + Send {
    /// The job's identity in the cache (unique within a sweep).
    fn key(&self) -> &str;
    /// Why the job failed, `None` if it did not (failed jobs are solved again on resume).
    fn error(&self) -> Option<&str>;
}

/// How a cached sweep runs.
#[derive(Clone, Debug)]
pub struct CacheRun {
    /// The sweep's name, shown before the progress bar and in failure messages.
    pub label: String,
    /// The JSON-lines cache file.
    pub cache: PathBuf,
    /// Reuse the successful results already in the cache instead of solving them again.
    pub resume: bool,
    /// Show a progress bar on the terminal.
    pub progress: bool,
    /// Without the bar, print a line to stderr at every tenth of the jobs (for the logs of
    /// batch jobs, which are not terminals).
    pub log_lines: bool,
    /// Stop after this many new jobs (a stand-in for an interruption, for tests).
    pub stop_after: Option<usize>,
}

/// The successful results in a cache file, by key. A line cut short by an interruption
/// does not parse and is simply solved again; a missing file (or one that is not a regular
/// file within [`MAX_RESULTS_BYTES`]) is an empty cache.
pub fn read_cache<R: Cached>(path: &Path) -> HashMap<String, R> {
    let Ok(text) = crate::atomic::read_text(path, MAX_RESULTS_BYTES) else {
        return HashMap::new();
    };
    text.lines()
        .filter_map(|l| serde_json::from_str::<R>(l).ok())
        .filter(|r| r.error().is_none())
        .map(|r| (r.key().to_string(), r))
        .collect()
}

fn cache_line<R: Cached>(r: &R) -> String {
    serde_json::to_string(r).expect("results serialize") + "\n"
}

/// Opens the cache for appending: with `resume`, first rewritten whole with the good lines
/// of `keys` only (a torn or failed line goes); without, emptied.
fn open_cache<R: Cached>(
    path: &Path,
    keys: &[String],
    done: &HashMap<String, R>,
    resume: bool,
) -> Result<std::fs::File> {
    let io = |source| Error::Io {
        path: path.display().to_string(),
        source,
    };
    std::fs::create_dir_all(path.parent().unwrap_or(Path::new("."))).map_err(io)?;
    let text: String = if resume {
        keys.iter()
            .filter_map(|k| done.get(k))
            .map(cache_line)
            .collect()
    } else {
        String::new()
    };
    write_atomic(path, &text)?;
    std::fs::OpenOptions::new()
        .append(true)
        .open(path)
        .map_err(io)
}

fn progress_bar(label: &str, len: usize, shown: bool) -> ProgressBar {
    if !shown {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len as u64);
    bar.set_style(
        ProgressStyle::with_template("{prefix:>5} [{bar:30}] {pos}/{len} eta {eta} {wide_msg}")
            .expect("valid template")
            .progress_chars("=> "),
    );
    bar.set_prefix(label.to_string());
    bar
}

/// With `log_lines` and no bar, one line on stderr each time another tenth of the `total`
/// new jobs is done.
fn log_progress(run: &CacheRun, done: &AtomicUsize, total: usize, key: &str) {
    let n = done.fetch_add(1, Ordering::Relaxed) + 1;
    let step = total.div_ceil(10).max(1);
    if run.log_lines && !run.progress && (n.is_multiple_of(step) || n == total) {
        eprintln!("{}: {n}/{total} solved (last: {key})", run.label);
    }
}

/// The cached results of `jobs` (by their `keys`) that `fits` accepts as a job's result;
/// a line under a job's key that does not fit it (an edited or foreign cache: a point or
/// index out of range) is dropped with a warning on stderr and solved again.
fn fitting<J, R: Cached>(
    run: &CacheRun,
    jobs: &[J],
    keys: &[String],
    fits: impl Fn(&J, &R) -> bool,
) -> HashMap<String, R> {
    let mut cached: HashMap<String, R> = read_cache(&run.cache);
    let misfits: Vec<&str> = (jobs.iter().zip(keys))
        .filter(|(job, k)| cached.get(*k).is_some_and(|r| !fits(job, r)))
        .map(|(_, k)| k.as_str())
        .collect();
    if let Some(first) = misfits.first() {
        eprintln!(
            "{}: warning: {} line(s) of {} do not fit their solve (first: {first}: its \
             index, point, design or drop differ from the solve's); they are solved again",
            run.label,
            misfits.len(),
            run.cache.display()
        );
    }
    for k in misfits {
        cached.remove(k);
    }
    cached
}

/// Runs `solve` on every job not already in the cache (with `resume`: the cached results
/// that `fits` accepts for their job), in parallel, and appends each result to the cache as
/// it comes. Returns every job's result in the jobs' order (`None` for the jobs left after
/// `stop_after`), and whether the sweep completed.
pub fn run_cached<J: Sync, R: Cached>(
    run: &CacheRun,
    jobs: &[J],
    key: impl Fn(&J) -> String + Sync,
    fits: impl Fn(&J, &R) -> bool,
    solve: impl Fn(&J) -> R + Sync,
) -> Result<(Vec<Option<R>>, bool)> {
    let keys: Vec<String> = jobs.iter().map(&key).collect();
    let done: HashMap<String, R> = if run.resume {
        fitting(run, jobs, &keys, fits)
    } else {
        HashMap::new()
    };
    let file = open_cache(&run.cache, &keys, &done, run.resume)?;
    // Only the cache lines of this sweep's jobs count: stale keys from another job set
    // must not make a finished sweep look incomplete, or an unfinished one complete.
    let todo: Vec<usize> = (0..jobs.len())
        .filter(|&i| !done.contains_key(&keys[i]))
        .collect();
    let cached = jobs.len() - todo.len();
    let todo: Vec<usize> = match run.stop_after {
        Some(n) => todo.into_iter().take(n).collect(),
        None => todo,
    };
    let complete = cached + todo.len() == jobs.len();
    let bar = progress_bar(&run.label, todo.len(), run.progress);
    let file = Mutex::new(file);
    let done_count = AtomicUsize::new(0);
    let fresh: Vec<(usize, R)> = todo
        .par_iter()
        .map(|&i| {
            bar.set_message(format!("solving {}", keys[i]));
            let r = solve(&jobs[i]);
            if let Some(e) = r.error() {
                bar.println(format!("{}: point {} failed: {e}", run.label, keys[i]));
            }
            let line = cache_line(&r);
            let mut f = file.lock().expect("no panic while holding the cache");
            // Best effort: a failed append only costs a re-solve on resume.
            let _ = f.write_all(line.as_bytes()).and_then(|_| f.flush());
            bar.inc(1);
            log_progress(run, &done_count, todo.len(), &keys[i]);
            (i, r)
        })
        .collect();
    bar.finish_and_clear();
    let mut out: Vec<Option<R>> = (0..jobs.len()).map(|_| None).collect();
    let mut done = done;
    for (i, k) in keys.iter().enumerate() {
        out[i] = done.remove(k);
    }
    for (i, r) in fresh {
        out[i] = Some(r);
    }
    Ok((out, complete))
}
