//! `irs-uav reproduce`: every numerical result of the paper recomputed on the scenario of
//! the model document (`docs/model.md`), as sweeps of full solves.
//!
//! Each sweep point is one solve. Points run in parallel (rayon) on the machinery `sweep`'s
//! studies share ([`crate::study::runner`]), and each result is appended to
//! `OUT/.cache/<sweep>.jsonl` as soon as it is known, so an interrupted run resumes where
//! it stopped (`--resume`). The CSV, PNG and SVG files of a figure are written whole, by
//! rename, only once its sweep has finished: a failed rerun never truncates them.

pub mod plots;
pub mod report;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::backend::Kernels;
use crate::error::{Error, Result};
use crate::model::Links;
use crate::output::write_atomic;
use crate::scenario::{IrsChannel, Scenario};
use crate::solve::{SolveOptions, Status, solve};
use crate::study::runner::{self, CacheRun, Cached};

/// The paper's figures (the convergence plot rides on the Fig. 2 solves).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Figure {
    /// Fig. 2: the optimized trajectories of both setups, with and without the IRS.
    Fig2,
    /// Fig. 3: EE against the jammer power p_j (20 to 40 dBm).
    Fig3,
    /// Fig. 4: EE against the number of IRS elements M (30 to 400).
    Fig4,
    /// Fig. 5: EE against the average device power p̄ (10 to 30 dBm).
    Fig5,
    /// Beyond the paper: EE against M up to 2 400 in the far-field and the exact
    /// (near-field) IRS model.
    NearField,
    /// Beyond the paper: EE against the phase-shifter resolution b = 1 … 8 bits, with the
    /// continuous phases (x = 0) as the reference.
    PhaseBits,
}

impl Figure {
    /// Every figure, in run order.
    pub const ALL: [Figure; 6] = [
        Figure::Fig2,
        Figure::Fig3,
        Figure::Fig4,
        Figure::Fig5,
        Figure::NearField,
        Figure::PhaseBits,
    ];

    /// The figure's name (`fig2` … `fig5`), as `--only` takes it and the cache files use it.
    pub fn name(self) -> &'static str {
        match self {
            Figure::Fig2 => "fig2",
            Figure::Fig3 => "fig3",
            Figure::Fig4 => "fig4",
            Figure::Fig5 => "fig5",
            Figure::NearField => "nearfield",
            Figure::PhaseBits => "phasebits",
        }
    }

    /// The figure called `name` (see [`Figure::name`]); any other name is invalid input.
    pub fn parse(name: &str) -> Result<Figure> {
        Figure::ALL
            .into_iter()
            .find(|f| f.name() == name)
            .ok_or_else(|| Error::InvalidParameter {
                name: "--only".into(),
                value: name.into(),
                allowed: "fig2, fig3, fig4, fig5, nearfield or phasebits".into(),
            })
    }
}

/// One solve of a sweep: which curve (setup, IRS or not, channel model) and where on the x
/// axis. A
/// scenario that failed to build is kept as its error message, and reported as a failed
/// point.
#[derive(Clone, Debug)]
pub struct Point {
    /// The jammer setup: `'a'` (remote, `paper-a`) or `'b'` (local, `paper-b`).
    pub setup: char,
    /// Whether the scenario has its IRS (false: the "w/o IRS" benchmark).
    pub irs: bool,
    /// The IRS channel model the point is solved in.
    pub channel: IrsChannel,
    /// The x-axis value: p_j in dBm (Fig. 3), M (Fig. 4 and the near-field sweep; 0 without
    /// IRS), p̄ in dBm (Fig. 5), 0 for Fig. 2.
    pub x: f64,
    /// The point's scenario, or the message of the error that prevented building it.
    pub scenario: std::result::Result<Scenario, String>,
}

impl Point {
    /// The point's identity in the cache, `<setup>-<curve>-<x>` (e.g. `a-irs-22.5`,
    /// `b-irs-near-field-600`).
    pub fn key(&self) -> String {
        format!(
            "{}-{}-{}",
            self.setup,
            curve_key(self.irs, self.channel),
            self.x
        )
    }
}

/// The curve's name in keys and CSV files: `irs` or `no-irs`.
pub fn curve_name(irs: bool) -> &'static str {
    if irs { "irs" } else { "no-irs" }
}

/// The curve's name with its channel model: `irs`, `no-irs` (the far-field names, as in the
/// paper's figures) or `irs-near-field`.
pub fn curve_key(irs: bool, channel: IrsChannel) -> &'static str {
    match (irs, channel) {
        (true, IrsChannel::NearField) => "irs-near-field",
        (irs, _) => curve_name(irs),
    }
}

/// What one point produced (or why it failed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointResult {
    /// The point's [`Point::key`].
    pub key: String,
    /// The jammer setup, `'a'` or `'b'`.
    pub setup: char,
    /// Whether the scenario had its IRS.
    pub irs: bool,
    /// The IRS channel model the point was solved in.
    pub channel: IrsChannel,
    /// The x-axis value (see [`Point::x`]).
    pub x: f64,
    /// Why the point failed (scenario, solver error or a "failed" status), `None` if it did not.
    pub error: Option<String>,
    /// EE of the solution, in bit/J (NaN if the solve returned an error).
    pub energy_efficiency_bits_per_j: f64,
    /// Throughput of the solution, in bits (NaN on error).
    pub throughput_bits: f64,
    /// Propulsion energy of the solution, in J (NaN on error).
    pub energy_j: f64,
    /// EE of the same design evaluated in the exact (near-field) model, in bit/J: what a
    /// far-field design is really worth (equal to the EE for near-field points and without
    /// an IRS; NaN on error).
    pub exact_ee_bits_per_j: f64,
    /// Length of the optimized trajectory, in m (NaN on error).
    pub flight_length_m: f64,
    /// The N+1 waypoints of the solution, in m (empty on error).
    pub trajectory: Vec<[f64; 3]>,
    /// EE after each iteration, in bit/J, starting with the initial design.
    pub history_ee: Vec<f64>,
}

impl PointResult {
    /// True if the point has no error.
    pub fn ok(&self) -> bool {
        self.error.is_none()
    }

    /// The curve's name with its channel model (see [`curve_key`]).
    pub fn curve(&self) -> &'static str {
        curve_key(self.irs, self.channel)
    }
}

fn preset(setup: char) -> Scenario {
    Scenario::preset(if setup == 'a' { "paper-a" } else { "paper-b" })
        .expect("the paper presets exist")
}

fn variant(setup: char, irs: bool, overrides: &[String]) -> std::result::Result<Scenario, String> {
    let s = preset(setup)
        .with_overrides(overrides)
        .map_err(|e| e.to_string())?;
    Ok(if irs { s } else { s.without_irs() })
}

/// The point of `setup` with an IRS, solved in `channel`.
fn irs_point(setup: char, channel: IrsChannel, x: f64, overrides: &[String]) -> Point {
    let mut overrides = overrides.to_vec();
    overrides.push(format!("irs_channel=\"{}\"", channel.name()));
    Point {
        setup,
        irs: true,
        channel,
        x,
        scenario: variant(setup, true, &overrides),
    }
}

/// The sweep points of a figure (the ranges of `docs/model.md`, "The paper's scenario").
/// Figs. 3–5 solve every IRS point in both channel models; the near-field sweep has no
/// w/o-IRS curve (it does not depend on M, and Fig. 4 has it).
pub fn points(figure: Figure) -> Vec<Point> {
    let mut out = Vec::new();
    let four = |x: f64, overrides: Vec<String>, out: &mut Vec<Point>| {
        for setup in ['a', 'b'] {
            out.push(irs_point(setup, IrsChannel::FarField, x, &overrides));
            out.push(Point {
                setup,
                irs: false,
                channel: IrsChannel::FarField,
                x,
                scenario: variant(setup, false, &overrides),
            });
            out.push(irs_point(setup, IrsChannel::NearField, x, &overrides));
        }
    };
    match figure {
        Figure::Fig2 => {
            four(0.0, Vec::new(), &mut out);
            out.retain(|p| p.channel == IrsChannel::FarField);
        }
        Figure::Fig3 => {
            for i in 0..=8 {
                let pj = 20.0 + 2.5 * i as f64;
                four(pj, vec![format!("jammer_power_dbm={pj}")], &mut out);
            }
        }
        Figure::Fig4 => {
            for mx in [3u32, 5, 10, 15, 20, 30, 40] {
                let size = [format!("irs_elements_x={mx}"), "irs_elements_z=10".into()];
                for setup in ['a', 'b'] {
                    for channel in [IrsChannel::FarField, IrsChannel::NearField] {
                        out.push(irs_point(setup, channel, (mx * 10) as f64, &size));
                    }
                }
            }
            for setup in ['a', 'b'] {
                out.push(Point {
                    setup,
                    irs: false,
                    channel: IrsChannel::FarField,
                    x: 0.0,
                    scenario: variant(setup, false, &[]),
                });
            }
        }
        Figure::NearField => {
            for mx in NEAR_FIELD_SWEEP_MX {
                let size = [format!("irs_elements_x={mx}"), "irs_elements_z=10".into()];
                for setup in ['a', 'b'] {
                    for channel in [IrsChannel::FarField, IrsChannel::NearField] {
                        out.push(irs_point(setup, channel, (mx * 10) as f64, &size));
                    }
                }
            }
        }
        Figure::PhaseBits => {
            for setup in ['a', 'b'] {
                out.push(irs_point(setup, IrsChannel::FarField, 0.0, &[]));
                for bits in 1..=8 {
                    let b = [format!("irs_phase_bits={bits}")];
                    out.push(irs_point(setup, IrsChannel::FarField, f64::from(bits), &b));
                }
            }
        }
        Figure::Fig5 => {
            // 10 to 26 dBm = p_max: a budget above the peak is refused as input, and it would
            // be the same problem as p̄ = p_max (N p̄ ≥ N p_max cannot bind).
            for i in 0..=8 {
                let p = 10.0 + 2.0 * i as f64;
                four(p, vec![format!("avg_power_dbm={p}")], &mut out);
            }
        }
    }
    out
}

/// M_x of the near-field sweep (M_z = 10): M = 150 (the paper's array) to 2 400, where the
/// array is 24 m wide and the UAV at 100 m is well inside its far-field distance.
pub const NEAR_FIELD_SWEEP_MX: [u32; 4] = [15, 60, 120, 240];

/// How a sweep runs.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Output directory for the CSV, PNG, SVG files, `REPORT.md` and `.cache/`.
    pub out: PathBuf,
    /// Reuse the successful points already in `OUT/.cache/` instead of solving them again.
    pub resume: bool,
    /// Options of every point's solve.
    pub solve: SolveOptions,
    /// Show a progress bar on the terminal.
    pub progress: bool,
    /// Stop after this many new points (a stand-in for an interruption, for tests).
    pub stop_after: Option<usize>,
}

fn solve_point(point: &Point, kernels: &dyn Kernels, options: &SolveOptions) -> PointResult {
    let mut result = PointResult {
        key: point.key(),
        setup: point.setup,
        irs: point.irs,
        channel: point.channel,
        x: point.x,
        error: None,
        energy_efficiency_bits_per_j: f64::NAN,
        throughput_bits: f64::NAN,
        energy_j: f64::NAN,
        exact_ee_bits_per_j: f64::NAN,
        flight_length_m: f64::NAN,
        trajectory: Vec::new(),
        history_ee: Vec::new(),
    };
    let solved = point
        .scenario
        .as_ref()
        .map_err(Clone::clone)
        .and_then(|s| solve(s, kernels, options).map_err(|e| e.to_string()));
    match solved {
        Ok(sol) => {
            if let Status::Failed(msg) = &sol.status {
                result.error = Some(format!("solver failed: {msg}"));
            }
            result.energy_efficiency_bits_per_j = sol.metrics.energy_efficiency_bits_per_j;
            result.throughput_bits = sol.metrics.throughput_bits;
            result.energy_j = sol.metrics.energy_j;
            match exact_model_ee(&sol.scenario, &sol.design) {
                Ok(ee) => result.exact_ee_bits_per_j = ee,
                Err(e) => result.error = Some(format!("exact-model evaluation: {e}")),
            }
            result.flight_length_m = sol.design.flight_length_m();
            result.history_ee = sol
                .history
                .iter()
                .map(|h| h.energy_efficiency_bits_per_j)
                .collect();
            result.trajectory = sol.design.trajectory;
        }
        Err(msg) => result.error = Some(msg),
    }
    result
}

/// EE of `design` in the exact (near-field) version of `scenario`, on the f64 model.
fn exact_model_ee(scenario: &Scenario, design: &crate::model::Design) -> Result<f64> {
    let exact = Scenario {
        irs_channel: IrsChannel::NearField,
        ..scenario.clone()
    };
    let links = Links::new(&exact);
    Ok(crate::evaluate::exact_metrics(&exact, &links, design)?.energy_efficiency_bits_per_j)
}

fn cache_path(out: &Path, sweep: &str) -> PathBuf {
    out.join(".cache").join(format!("{sweep}.jsonl"))
}

impl Cached for PointResult {
    fn key(&self) -> &str {
        &self.key
    }

    fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }
}

fn read_cache(path: &Path) -> HashMap<String, PointResult> {
    runner::read_cache(path)
}

/// Runs the points of one sweep on the shared cached runner ([`crate::study::runner`]);
/// returns every point's result in the points' order, and whether the sweep completed
/// (false after `stop_after`).
pub fn run_sweep(
    sweep: &str,
    points: &[Point],
    kernels: &dyn Kernels,
    options: &RunOptions,
) -> Result<(Vec<Option<PointResult>>, bool)> {
    let run = CacheRun {
        label: sweep.to_string(),
        cache: cache_path(&options.out, sweep),
        resume: options.resume,
        progress: options.progress,
        log_lines: false,
        stop_after: options.stop_after,
    };
    runner::run_cached(&run, points, Point::key, |p| {
        solve_point(p, kernels, &options.solve)
    })
}

/// Every figure's results, by figure.
pub type Results = HashMap<Figure, Vec<PointResult>>;

/// Runs the requested figures, writes their CSV/PNG/SVG files, the convergence plot and
/// `REPORT.md`. Returns the results and the number of failed points.
pub fn reproduce(
    figures: &[Figure],
    kernels: &dyn Kernels,
    options: &RunOptions,
) -> Result<(Results, usize)> {
    reproduce_points(figures, &points, kernels, options)
}

/// [`reproduce`] with the sweep points of each figure given by `points` (tests use reduced
/// scenarios).
pub fn reproduce_points(
    figures: &[Figure],
    points: &dyn Fn(Figure) -> Vec<Point>,
    kernels: &dyn Kernels,
    options: &RunOptions,
) -> Result<(Results, usize)> {
    let mut results = Results::new();
    let mut failed = 0;
    for &figure in figures {
        let pts = points(figure);
        let (res, complete) = run_sweep(figure.name(), &pts, kernels, options)?;
        if !complete {
            return Ok((results, failed));
        }
        let res: Vec<PointResult> = res.into_iter().flatten().collect();
        failed += res.iter().filter(|r| !r.ok()).count();
        write_figure(figure, &res, &options.out)?;
        results.insert(figure, res);
    }
    // The report covers every figure whose sweep is complete, run now or before.
    for figure in Figure::ALL {
        if results.contains_key(&figure) {
            continue;
        }
        let cached = read_cache(&cache_path(&options.out, figure.name()));
        let pts = points(figure);
        if pts.iter().all(|p| cached.contains_key(&p.key())) {
            let res = pts.iter().map(|p| cached[&p.key()].clone()).collect();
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
                "jammer power p_j (dBm)",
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
                "average device power p̄ (dBm)",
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
                "EE versus M (M_z = 10) in the far-field and the exact IRS model",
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
    }
    Ok(())
}
