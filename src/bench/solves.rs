//! `irs-uav bench --solve`: full solves of setup (a) by array size (N = 40) and by slot count
//! (M = 150), on each backend, with their EE, iterations, status and wall time.
//!
//! Sizes: M = M_x · 10 for the array sweep; N = T / 0.5 s with T = N / 2 s for the slot
//! sweep (the flight stays 447 m, so longer missions fly slower). Every cell is one solve with
//! the default options, but for the phase method.

use std::time::Instant;

use serde::Serialize;

use crate::backend::{Kernels, PhaseSettings};
use crate::error::Result;
use crate::scenario::Scenario;
use crate::solve::{SolveOptions, solve};

/// The array sizes of the default run (N = 40).
pub const ELEMENTS: [usize; 5] = [150, 600, 2_400, 9_600, 38_400];
/// The slot counts of the default run (M = 150).
pub const SLOTS: [usize; 5] = [40, 100, 200, 400, 1_000];

/// One full solve.
#[derive(Clone, Debug, Serialize)]
pub struct SolveRow {
    /// The backend's name.
    pub backend: String,
    /// IRS elements M.
    pub elements: usize,
    /// Slots N.
    pub slots: usize,
    /// EE of the solution, bit/J.
    pub energy_efficiency_bits_per_j: f64,
    /// EE of the initial design the solve starts from (the straight line, co-phased IRS,
    /// first schedule and powers), bit/J.
    pub straight_line_bits_per_j: f64,
    /// Alternating iterations run.
    pub iterations: usize,
    /// `converged`, `max-iterations`, …
    pub status: String,
    /// Wall time of the solve, s.
    pub seconds: f64,
}

/// Setup (a) with M elements (M_z = 10) and N slots.
pub fn scenario(m: usize, n: usize) -> Result<Scenario> {
    let base = Scenario::preset("paper-a")?;
    let (mx, mz) = if m.is_multiple_of(10) {
        (m / 10, 10)
    } else {
        (m, 1)
    };
    base.with_overrides(&[
        format!("irs_elements_x={mx}"),
        format!("irs_elements_z={mz}"),
        format!("flight_time_s={}", n as f64 * base.slot_s),
    ])
}

/// A cell whose solve takes less than this is solved again, [`SHORT_REPEATS`] times in all,
/// and timed by the median: a single solve of a few tens of milliseconds on a shared machine
/// (or the first one in the process, which starts the thread pool) is mostly noise.
pub const SHORT_SOLVE_S: f64 = 0.5;

/// How many times a short cell is solved (see [`SHORT_SOLVE_S`]).
pub const SHORT_REPEATS: usize = 5;

/// Solves one cell on `kernels` with the phase settings `phase`; the time is one solve's, or
/// for a short cell the median of [`SHORT_REPEATS`] (the solver is deterministic, so every
/// repeat gives the same design).
pub fn row(kernels: &dyn Kernels, m: usize, n: usize, phase: PhaseSettings) -> Result<SolveRow> {
    let s = scenario(m, n)?;
    let options = SolveOptions {
        phase,
        ..SolveOptions::default()
    };
    let timed = || -> Result<(f64, crate::Solution)> {
        let started = Instant::now();
        let sol = solve(&s, kernels, &options)?;
        Ok((started.elapsed().as_secs_f64(), sol))
    };
    let (first, sol) = timed()?;
    let mut times = vec![first];
    while first < SHORT_SOLVE_S && times.len() < SHORT_REPEATS {
        times.push(timed()?.0);
    }
    times.sort_by(f64::total_cmp);
    let seconds = times[times.len() / 2];
    Ok(SolveRow {
        backend: kernels.name(),
        elements: m,
        slots: n,
        energy_efficiency_bits_per_j: sol.metrics.energy_efficiency_bits_per_j,
        straight_line_bits_per_j: sol.history[0].energy_efficiency_bits_per_j,
        iterations: sol.history.len() - 1,
        status: sol.status.to_string(),
        seconds,
    })
}

/// The cells (M, N): the array sweep at N = 40, then the slot sweep at M = 150.
fn cells(elements: &[usize], slots: &[usize]) -> Vec<(usize, usize)> {
    elements
        .iter()
        .map(|&m| (m, 40))
        .chain(slots.iter().filter(|&&n| n != 40).map(|&n| (150, n)))
        .collect()
}

/// Every cell: the array sweep at N = 40, then the slot sweep at M = 150, with the phase
/// settings `phase`; `progress` is told each cell before it runs. Each cell runs on every
/// backend before the next cell, so that a machine whose speed drifts (a shared VM) drifts
/// alike for the solves a row of the comparison pairs; the rows come back by backend.
pub fn run(
    backends: &[&dyn Kernels],
    elements: &[usize],
    slots: &[usize],
    phase: PhaseSettings,
    progress: &mut dyn FnMut(&str),
) -> Result<Vec<SolveRow>> {
    let cells = cells(elements, slots);
    let mut by_backend: Vec<Vec<SolveRow>> = backends.iter().map(|_| Vec::new()).collect();
    for &(m, n) in &cells {
        for (kernels, rows) in backends.iter().zip(&mut by_backend) {
            progress(&format!("{}: M = {m}, N = {n}", kernels.name()));
            rows.push(row(*kernels, m, n, phase)?);
        }
    }
    Ok(by_backend.concat())
}

/// The rows as a Markdown table.
pub fn table(rows: &[SolveRow]) -> String {
    let mut out = String::from(
        "| backend | M | N | initial design (kbit/J) | solve (kbit/J) | gain | iterations | status | wall time (s) |\n\
         |---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        out.push_str(&format!(
            "| {} | {} | {} | {:.4} | {:.4} | {:+.3} % | {} | {} | {:.2} |\n",
            r.backend,
            r.elements,
            r.slots,
            r.straight_line_bits_per_j / 1e3,
            r.energy_efficiency_bits_per_j / 1e3,
            100.0 * (r.energy_efficiency_bits_per_j / r.straight_line_bits_per_j - 1.0),
            r.iterations,
            r.status,
            r.seconds
        ));
    }
    out
}

/// Relative EE the default method may fall short of the better of plain MM and the family
/// search, cell by cell, in [`compare`].
pub const EE_SHORTFALL: f64 = 1e-4;
/// The most wall time of the default method, as a multiple of the faster of plain MM and the
/// family search, in [`compare`].
pub const TIME_FACTOR: f64 = 1.2;

/// One cell solved with the default method (`auto`), plain MM and the family search.
#[derive(Clone, Debug, Serialize)]
pub struct MethodRow {
    /// The cell with the default method.
    pub auto: SolveRow,
    /// The same cell with plain MM.
    pub plain: SolveRow,
    /// The same cell with the family search.
    pub family: SolveRow,
    /// `auto`'s wall time over the faster of the other two.
    pub time_ratio: f64,
    /// How far `auto`'s EE falls short of the better of the other two, relative (negative:
    /// above both).
    pub ee_shortfall: f64,
    /// Whether `auto` is within [`TIME_FACTOR`] and [`EE_SHORTFALL`].
    pub within_targets: bool,
}

/// Every cell of [`run`] with each of the three methods, one after the other on each backend
/// (so a drifting machine drifts alike for the three solves a row compares).
pub fn compare(
    backends: &[&dyn Kernels],
    elements: &[usize],
    slots: &[usize],
    phase: PhaseSettings,
    progress: &mut dyn FnMut(&str),
) -> Result<Vec<MethodRow>> {
    use crate::backend::PhaseMethod;
    let cells = cells(elements, slots);
    let mut by_backend: Vec<Vec<MethodRow>> = backends.iter().map(|_| Vec::new()).collect();
    for &(m, n) in &cells {
        for (kernels, rows) in backends.iter().zip(&mut by_backend) {
            let mut solve_with = |method: PhaseMethod| {
                progress(&format!("{}: M = {m}, N = {n}, {method}", kernels.name()));
                row(*kernels, m, n, PhaseSettings { method, ..phase })
            };
            let auto = solve_with(PhaseMethod::Auto)?;
            let plain = solve_with(PhaseMethod::Plain)?;
            let family = solve_with(PhaseMethod::Family)?;
            let fastest = plain.seconds.min(family.seconds);
            let best = plain
                .energy_efficiency_bits_per_j
                .max(family.energy_efficiency_bits_per_j);
            let time_ratio = auto.seconds / fastest;
            let ee_shortfall = 1.0 - auto.energy_efficiency_bits_per_j / best;
            rows.push(MethodRow {
                within_targets: time_ratio <= TIME_FACTOR && ee_shortfall <= EE_SHORTFALL,
                auto,
                plain,
                family,
                time_ratio,
                ee_shortfall,
            });
        }
    }
    Ok(by_backend.concat())
}

/// The rows of [`compare`] as a Markdown table: EE (kbit/J) and wall time (s) of each method,
/// and whether the default is within its targets.
pub fn compare_table(rows: &[MethodRow]) -> String {
    let mut out = String::from(
        "| backend | M | N | auto: EE | time | plain: EE | time | family: EE | time | auto's time / fastest | auto's EE shortfall | within targets |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let cell = |s: &SolveRow| {
            format!(
                "{:.4} | {:.2}",
                s.energy_efficiency_bits_per_j / 1e3,
                s.seconds
            )
        };
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {:.2} | {:+.1e} | {} |\n",
            r.auto.backend,
            r.auto.elements,
            r.auto.slots,
            cell(&r.auto),
            cell(&r.plain),
            cell(&r.family),
            r.time_ratio,
            r.ee_shortfall,
            if r.within_targets { "yes" } else { "no" }
        ));
    }
    out
}
