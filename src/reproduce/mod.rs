//! `irs-uav reproduce`: every numerical result of the paper recomputed on the scenario of
//! the model document (`docs/model.md`), as sweeps of full solves.
//!
//! Each figure is a study file the tool ships (`studies/<figure>.toml`, built into the
//! binary: [`study_text`]), resolved and run by the study machinery ([`crate::study`]):
//! `irs-uav sweep studies/fig4.toml` solves the same points. Solves run in parallel
//! (rayon) and each result is appended to `OUT/.cache/<figure>-<study hash>.jsonl` as soon
//! as it is known, so an interrupted run resumes where it stopped (`--resume`). The study's
//! rows become the figure's points ([`PointResult`]: setup, curve, x); the CSV, PNG and SVG
//! files of a figure are written whole, by rename, only once its sweep has finished: a
//! failed rerun never truncates them.

pub mod figure;
pub mod plots;
pub mod report;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::backend::Kernels;
use crate::error::{Error, Result};
use crate::output::write_atomic;
use crate::scenario::{IrsChannel, RobustObjective};
use crate::study::file::{DesignKind, StudyFile};
use crate::study::runner::{self, CacheRun};
use crate::study::{Row, Study};
use figure::ELEMENTS;
pub use figure::{Figure, PointResult, Results, curve_key, curve_name};

/// The text of `figure`'s study file, `studies/<name>.toml`, built into the binary so that
/// `reproduce` runs from any directory; `irs-uav sweep studies/<name>.toml` runs the same
/// solves.
pub fn study_text(figure: Figure) -> &'static str {
    match figure {
        Figure::Fig2 => include_str!("../../studies/fig2.toml"),
        Figure::Fig3 => include_str!("../../studies/fig3.toml"),
        Figure::Fig4 => include_str!("../../studies/fig4.toml"),
        Figure::Fig5 => include_str!("../../studies/fig5.toml"),
        Figure::NearField => include_str!("../../studies/nearfield.toml"),
        Figure::PhaseBits => include_str!("../../studies/phasebits.toml"),
        Figure::Practical => include_str!("../../studies/practical.toml"),
        Figure::Robust => include_str!("../../studies/robust.toml"),
    }
}

/// `figure`'s study file, parsed (tests reduce it before resolving it).
pub fn study_file(figure: Figure) -> Result<StudyFile> {
    crate::study::file::parse(
        study_text(figure),
        &format!("studies/{}.toml", figure.name()),
    )
}

/// `figure`'s study, resolved (its scenarios are presets: no file is read).
pub fn study(figure: Figure) -> Result<Study> {
    Study::resolve(study_file(figure)?, Path::new("."), figure.name())
}

/// The setup a base scenario stands for: `'a'` for `paper-a`, `'b'` for `paper-b`.
fn setup_of(base: &str) -> Option<char> {
    match base {
        "paper-a" => Some('a'),
        "paper-b" => Some('b'),
        _ => None,
    }
}

/// The curve a design draws: with the IRS or not, and its channel model.
fn curve_of(design: DesignKind) -> Option<(bool, IrsChannel)> {
    match design {
        DesignKind::Irs | DesignKind::IrsIdealDesign => Some((true, IrsChannel::FarField)),
        DesignKind::NoIrs => Some((false, IrsChannel::FarField)),
        DesignKind::IrsNearField => Some((true, IrsChannel::NearField)),
        DesignKind::Straight | DesignKind::RandomPhases => None,
    }
}

/// Checks that `study` is one a figure can draw: setups `paper-a`, `paper-b`, the designs
/// `irs`, `no-irs`, `irs-near-field`, `irs-ideal-design`, the figure's x key swept, no drops.
fn check_study(figure: Figure, study: &Study) -> Result<()> {
    let bad = |key: &str, value: &str, allowed: &str| Error::InvalidParameter {
        name: format!("reproduce {}: {key}", figure.name()),
        value: value.into(),
        allowed: allowed.into(),
    };
    if let Some((name, _)) = study.bases.iter().find(|(n, _)| setup_of(n).is_none()) {
        return Err(bad("scenario", name, "paper-a or paper-b"));
    }
    if let Some(d) = study.designs.iter().find(|&&d| curve_of(d).is_none()) {
        return Err(bad(
            "designs",
            d.name(),
            "irs, no-irs, irs-near-field or irs-ideal-design",
        ));
    }
    if study.drop_count() > 0 {
        return Err(bad("drops", &study.drop_count().to_string(), "0"));
    }
    match figure.x_key() {
        Some(key) if key != ELEMENTS && !study.keys.iter().any(|k| k == key) => Err(bad(
            "grid",
            &study.keys.join(", "),
            &format!("a grid over {key}"),
        )),
        _ => Ok(()),
    }
}

/// `row` of `figure`'s `study` as the figure's point (checked by [`check_study`]).
fn point_result(figure: Figure, study: &Study, row: &Row) -> PointResult {
    let setup = setup_of(study.base_name(row.point)).unwrap_or('?');
    let (irs, channel) = curve_of(row.design).unwrap_or((true, IrsChannel::FarField));
    let x = figure.x(study, row);
    let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
    let ideal_design = row.design == DesignKind::IrsIdealDesign;
    let base = if ideal_design {
        row.design.name()
    } else {
        curve_key(irs, channel)
    };
    let objective = study
        .scenario(&row.unit())
        .map_or(RobustObjective::Nominal, |(s, _)| s.robust_objective);
    let curve = match objective {
        RobustObjective::Nominal => base.to_string(),
        o => format!("{base}-{o}"),
    };
    PointResult {
        key: format!("{setup}-{curve}-{x}"),
        setup,
        irs,
        channel,
        ideal_design,
        x,
        error: row.error.clone(),
        energy_efficiency_bits_per_j: nan(row.energy_efficiency_bits_per_j),
        throughput_bits: nan(row.throughput_bits),
        energy_j: nan(row.energy_j),
        exact_ee_bits_per_j: nan(row.exact_ee_bits_per_j),
        flight_length_m: nan(row.flight_length_m),
        trajectory: row.trajectory.clone(),
        history_ee: row.history_ee.clone(),
        objective,
        jammer_error_mean_bits_per_j: row.jammer_error_mean_bits_per_j,
        jammer_error_p5_bits_per_j: row.jammer_error_p5_bits_per_j,
    }
}

/// The figure's points of `rows`, in the study's order. A point the grid repeats (Fig. 4's
/// w/o-IRS design, the same solve at every M) is kept once, after the others: it is the
/// figure's constant reference, not a point of a curve.
fn point_results<'a>(
    figure: Figure,
    study: &Study,
    rows: impl IntoIterator<Item = &'a Row>,
) -> Vec<PointResult> {
    let all: Vec<PointResult> = rows
        .into_iter()
        .map(|row| point_result(figure, study, row))
        .collect();
    let repeated = |p: &PointResult| all.iter().filter(|q| q.key == p.key).count() > 1;
    let (mut out, again): (Vec<PointResult>, Vec<PointResult>) =
        all.iter().cloned().partition(|p| !repeated(p));
    for p in again {
        if !out.iter().any(|q| q.key == p.key) {
            out.push(p);
        }
    }
    out
}

/// How a sweep runs.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Output directory for the CSV, PNG, SVG files, `REPORT.md` and `.cache/`.
    pub out: PathBuf,
    /// Reuse the successful points already in `OUT/.cache/` instead of solving them again.
    pub resume: bool,
    /// Show a progress bar on the terminal.
    pub progress: bool,
    /// Stop after this many new solves (a stand-in for an interruption, for tests).
    pub stop_after: Option<usize>,
}

/// The cache of `figure`'s `study` in `out`: `.cache/<figure>-<study hash>.jsonl` (a
/// changed study has another file, so nothing stale is reused).
pub fn cache_path(out: &Path, figure: Figure, study: &Study) -> PathBuf {
    out.join(".cache")
        .join(format!("{}-{}.jsonl", figure.name(), study.hash))
}

/// With `resume` and no cache of `study` yet, says that a cache of the layout before the
/// figures were studies (`.cache/<figure>.jsonl`) is not read.
fn note_old_cache(out: &Path, figure: Figure, study: &Study, resume: bool) {
    let old = out.join(".cache").join(format!("{}.jsonl", figure.name()));
    if resume && old.exists() && !cache_path(out, figure, study).exists() {
        eprintln!(
            "{}: ignoring {}, a cache of an older irs-uav (its points are solved again)",
            figure.name(),
            old.display()
        );
    }
}

/// Runs `figure`'s `study` on the study machinery (every solve cached as it finishes, in
/// [`cache_path`]); returns the figure's points solved so far, in the study's order, and
/// whether the sweep completed (false after `stop_after`).
pub fn run_figure(
    figure: Figure,
    study: &Study,
    kernels: &dyn Kernels,
    options: &RunOptions,
) -> Result<(Vec<PointResult>, bool)> {
    check_study(figure, study)?;
    note_old_cache(&options.out, figure, study, options.resume);
    let run = CacheRun {
        label: figure.name().to_string(),
        cache: cache_path(&options.out, figure, study),
        resume: options.resume,
        progress: options.progress,
        log_lines: false,
        stop_after: options.stop_after,
    };
    let units = study.units();
    let (rows, complete) = crate::study::solve_units(study, &units, &run, kernels, &options.out)?;
    Ok((
        point_results(figure, study, rows.iter().flatten()),
        complete,
    ))
}

/// The figure's points from an earlier run's cache, if it holds every solve of `study`.
fn cached_figure(figure: Figure, study: &Study, out: &Path) -> Option<Vec<PointResult>> {
    let cached: HashMap<String, Row> = runner::read_cache(&cache_path(out, figure, study));
    let rows: Option<Vec<&Row>> = (study.units().iter())
        .map(|u| cached.get(&u.key()).filter(|r| r.unit() == *u))
        .collect();
    rows.map(|rows| point_results(figure, study, rows))
}

/// Runs the requested figures' shipped studies ([`study`]), writes their CSV/PNG/SVG
/// files, the convergence plot and `REPORT.md`. Returns the results and the number of
/// failed points.
pub fn reproduce(
    figures: &[Figure],
    kernels: &dyn Kernels,
    options: &RunOptions,
) -> Result<(Results, usize)> {
    reproduce_studies(figures, &study, kernels, options)
}

/// [`reproduce`] with each figure's study given by `studies` (tests use reduced ones).
pub fn reproduce_studies(
    figures: &[Figure],
    studies: &dyn Fn(Figure) -> Result<Study>,
    kernels: &dyn Kernels,
    options: &RunOptions,
) -> Result<(Results, usize)> {
    let mut results = Results::new();
    let mut failed = 0;
    for &figure in figures {
        let (res, complete) = run_figure(figure, &studies(figure)?, kernels, options)?;
        if !complete {
            return Ok((results, failed));
        }
        failed += res.iter().filter(|r| !r.ok()).count();
        write_figure(figure, &res, &options.out)?;
        results.insert(figure, res);
    }
    // The report covers every figure whose sweep is complete, run now or before.
    for figure in Figure::ALL {
        if results.contains_key(&figure) {
            continue;
        }
        if let Some(res) = cached_figure(figure, &studies(figure)?, &options.out) {
            results.insert(figure, res);
        }
    }
    let text = report::report(&results, &kernels.name());
    write_atomic(&options.out.join("REPORT.md"), &text)?;
    Ok((results, failed))
}

/// The far-field points of a sweep: what the paper's figures show.
pub fn far_field(res: &[PointResult]) -> Vec<PointResult> {
    res.iter()
        .filter(|r| r.channel == IrsChannel::FarField)
        .cloned()
        .collect()
}

fn write_figure(figure: Figure, res: &[PointResult], out: &Path) -> Result<()> {
    let far = far_field(res);
    match figure {
        Figure::Fig2 => {
            write_atomic(
                &out.join("fig2_trajectories.csv"),
                &report::trajectories_csv(res),
            )?;
            write_atomic(&out.join("convergence.csv"), &report::convergence_csv(res))?;
            plots::trajectories(res, &out.join("fig2_trajectories"))?;
            plots::convergence(res, &out.join("convergence"))?;
        }
        Figure::Fig3 => {
            write_atomic(
                &out.join("fig3_jammer_power.csv"),
                &report::sweep_csv(res, "jammer_power_dbm"),
            )?;
            plots::fig3(&far, &out.join("fig3_jammer_power"))?;
            plots::exact_model(
                res,
                &out.join("fig3_jammer_power_exact"),
                "Fig. 3(c) in the exact (near-field) IRS model",
                "jammer power (dBm)",
            )?;
        }
        Figure::Fig4 => {
            write_atomic(
                &out.join("fig4_elements.csv"),
                &report::sweep_csv(res, "elements"),
            )?;
            plots::fig4(&far, &out.join("fig4_elements"))?;
            plots::exact_model(
                res,
                &out.join("fig4_elements_exact"),
                "Fig. 4 in the exact (near-field) IRS model",
                "IRS elements M",
            )?;
        }
        Figure::Fig5 => {
            write_atomic(
                &out.join("fig5_avg_power.csv"),
                &report::sweep_csv(res, "avg_power_dbm"),
            )?;
            plots::fig5(&far, &out.join("fig5_avg_power"))?;
            plots::exact_model(
                res,
                &out.join("fig5_avg_power_exact"),
                "Fig. 5 in the exact (near-field) IRS model",
                "average power budget per device (dBm)",
            )?;
        }
        Figure::NearField => {
            write_atomic(
                &out.join("nearfield_elements.csv"),
                &report::sweep_csv(res, "elements"),
            )?;
            plots::exact_model(
                res,
                &out.join("nearfield_elements"),
                "EE versus M (10 rows) in the far-field and the exact IRS model",
                "IRS elements M",
            )?;
        }
        Figure::PhaseBits => {
            write_atomic(
                &out.join("phase_bits.csv"),
                &report::sweep_csv(res, "irs_phase_bits"),
            )?;
            plots::phase_bits(res, &out.join("phase_bits"))?;
        }
        Figure::Practical => {
            write_atomic(
                &out.join("practical_amplitude.csv"),
                &report::sweep_csv(res, "irs_amplitude_min"),
            )?;
            plots::practical(res, &out.join("practical_amplitude"))?;
        }
        Figure::Robust => {
            write_atomic(&out.join("robust.csv"), &report::robust_csv(res))?;
            plots::robust(res, &out.join("robust"))?;
        }
    }
    Ok(())
}
