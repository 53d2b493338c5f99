//! `irs-uav convergence`: how many phase iterations each method needs, by array size.
//!
//! For each preset and M (M_z = 10 for decimal sizes, 16 for powers of two) it takes the
//! straight line's slots (every `stride`-th, the device of each slot in turn, from
//! co-phasing), runs plain MM, the adaptive step and the family search on the CPU for
//! `reference_iterations`, and takes the best SINR any reached as the slot's converged value. A method's count is
//! the first iteration within 1e-3 dB of it; the row reports the worst slot. The GPU columns
//! rerun the three methods on the GPU at caps 1, 2, 3, 5, 7, 10, 15, 20, 30, 50, 70, 100, … and
//! report the first cap within 1e-3 dB of the same converged value.

use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;

use crate::backend::cpu::phase::solve_slot_traced;
use crate::backend::{Kernels, PhaseMethod, PhaseSettings, PhaseTask};
use crate::error::{Error, Result};
use crate::model::{Design, Links};
use crate::scenario::Scenario;

/// Within this of the converged SINR counts as converged, in dB.
pub const WITHIN_DB: f64 = 1e-3;

/// The methods of the CPU and GPU columns: plain MM, the adaptive step, the family search.
const METHODS: [PhaseMethod; 3] = [
    PhaseMethod::Plain,
    PhaseMethod::Adaptive,
    PhaseMethod::Family,
];

/// The caps the GPU columns try, in order.
const GPU_CAPS: [u32; 22] = [
    1, 2, 3, 5, 7, 10, 15, 20, 30, 50, 70, 100, 150, 200, 300, 500, 700, 1000, 1500, 2000, 3000,
    5000,
];

/// What to measure.
#[derive(Clone)]
pub struct Options {
    /// Array sizes M.
    pub elements: Vec<usize>,
    /// Presets.
    pub presets: Vec<String>,
    /// Every how many slots of the straight line to take (1: all 40).
    pub stride: usize,
    /// Iterations of each method that define the converged SINR (capped so that
    /// M · iterations stays within `work_limit`).
    pub reference_iterations: u32,
    /// Most element updates (M · iterations) per reference run.
    pub work_limit: u64,
    /// The GPU for the GPU columns, if any.
    pub gpu: Option<std::sync::Arc<dyn Kernels>>,
    /// Largest M the GPU columns run at.
    pub gpu_max_elements: usize,
}

impl Options {
    /// Refuses an array size outside 1 to the scenario's largest M, naming `elements`.
    pub fn validate(&self) -> Result<()> {
        let most = crate::scenario::MAX_ELEMENTS;
        match self.elements.iter().find(|&&m| m == 0 || m > most) {
            Some(m) => Err(Error::invalid("elements", m, format!("1 to {most}"))),
            None => Ok(()),
        }
    }
}

/// One method on one backend: iterations to converge in the worst slot, and the time.
#[derive(Clone, Debug, Serialize)]
pub struct Count {
    /// Iterations to come within [`WITHIN_DB`] of the converged SINR in the worst slot, or
    /// `None` if it did not within the reference run (CPU) or the largest cap (GPU).
    pub iterations: Option<u32>,
    /// How far below the converged SINR the method is after 50 iterations, worst slot, dB.
    pub gap_at_50_db: f64,
    /// Wall time of a run of all the row's slots at that many iterations, s.
    pub seconds: f64,
}

/// One preset and array size.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    /// The preset.
    pub preset: String,
    /// M, and its shape M_x × M_z.
    pub elements: usize,
    /// M_x.
    pub elements_x: u32,
    /// M_z.
    pub elements_z: u32,
    /// Slots measured.
    pub slots: usize,
    /// Iterations of each reference run.
    pub reference_iterations: u32,
    /// Plain MM, the adaptive step and the family search on the CPU.
    pub cpu: [Count; 3],
    /// The same on the GPU, when measured.
    pub gpu: Option<[Count; 3]>,
}

fn shape(m: usize) -> (u32, u32) {
    let z = if m.is_power_of_two() && m >= 16 {
        16
    } else {
        10
    };
    if m.is_multiple_of(z) {
        ((m / z) as u32, z as u32)
    } else {
        (m as u32, 1)
    }
}

fn db(x: f64) -> f64 {
    10.0 * x.log10()
}

fn settings(method: PhaseMethod, cap: u32) -> PhaseSettings {
    PhaseSettings {
        max_iterations: cap,
        tolerance: -1.0,
        method,
    }
}

/// The first iteration whose ratio is within [`WITHIN_DB`] of `target`.
fn first_within(trace: &[f64], target: f64) -> Option<u32> {
    trace
        .iter()
        .position(|&r| db(target) - db(r) <= WITHIN_DB)
        .map(|i| i as u32 + 1)
}

fn cpu_time(links: &Links, tasks: &[PhaseTask], method: PhaseMethod, cap: u32) -> f64 {
    let started = Instant::now();
    let _ = crate::backend::cpu::CpuKernels::new().phase_mm(links, tasks, &settings(method, cap));
    started.elapsed().as_secs_f64()
}

/// The row's GPU counts: the first cap within [`WITHIN_DB`] of `targets` in every slot.
fn gpu_counts(
    gpu: &dyn Kernels,
    links: &Links,
    tasks: &[PhaseTask],
    targets: &[f64],
) -> Result<[Count; 3]> {
    let mut out = Vec::new();
    for method in METHODS {
        let worst_gap = |cap: u32| -> Result<f64> {
            let got = gpu.phase_mm(links, tasks, &settings(method, cap))?;
            Ok(got
                .iter()
                .zip(targets)
                // The GPU's own ratio, which tests/it/gpu_equivalence.rs holds to 1e-3 of the
                // f64 model: enough to place a count on the cap grid.
                .map(|(o, &t)| db(t) - db(o.ratio))
                .fold(f64::NEG_INFINITY, f64::max))
        };
        let gap_at_50_db = worst_gap(50)?;
        let mut iterations = None;
        for cap in GPU_CAPS {
            if worst_gap(cap)? <= WITHIN_DB {
                iterations = Some(cap);
                break;
            }
        }
        let started = Instant::now();
        gpu.phase_mm(links, tasks, &settings(method, iterations.unwrap_or(50)))?;
        out.push(Count {
            iterations,
            gap_at_50_db,
            seconds: started.elapsed().as_secs_f64(),
        });
    }
    Ok(out.try_into().expect("one count per method"))
}

/// Measures one preset at one size.
pub fn row(preset: &str, m: usize, options: &Options) -> Result<Row> {
    let (mx, mz) = shape(m);
    let scenario = Scenario {
        irs_elements_x: mx,
        irs_elements_z: mz,
        ..Scenario::preset(preset)?
    };
    scenario.validate()?;
    let links = Links::new(&scenario);
    let k = scenario.devices();
    let tasks: Vec<PhaseTask> = Design::straight_line(&scenario)[1..]
        .iter()
        .enumerate()
        .step_by(options.stride.max(1))
        .map(|(n, q)| PhaseTask {
            position: *q,
            device: n % k,
            init: Vec::new(),
        })
        .collect();
    // At least 50 reference iterations (or all that were asked for, if fewer), at most
    // `reference_iterations`, within the work limit in between.
    let most = options.reference_iterations.max(1) as u64;
    let reference = (options.work_limit / m as u64).clamp(most.min(50), most) as u32;
    // Per slot: the traces of both methods over the reference run.
    let traces: Vec<[Vec<f64>; 3]> = tasks
        .par_iter()
        .map(|task| {
            METHODS.map(|method| {
                let mut trace = Vec::new();
                solve_slot_traced(&links, task, &settings(method, reference), Some(&mut trace));
                trace
            })
        })
        .collect();
    let targets: Vec<f64> = traces
        .iter()
        .map(|t| {
            t.iter()
                .flatten()
                .copied()
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .collect();
    let cpu = [0, 1, 2].map(|which| {
        let method = METHODS[which];
        let counts: Vec<Option<u32>> = traces
            .iter()
            .zip(&targets)
            .map(|(t, &target)| first_within(&t[which], target))
            .collect();
        let iterations = if counts.iter().all(Option::is_some) {
            counts.iter().flatten().max().copied()
        } else {
            None
        };
        let gap_at_50_db = traces
            .iter()
            .zip(&targets)
            .map(|(t, &target)| {
                let at = t[which].get(49).or(t[which].last()).copied().unwrap_or(0.0);
                db(target) - db(at)
            })
            .fold(f64::NEG_INFINITY, f64::max);
        Count {
            iterations,
            gap_at_50_db,
            seconds: cpu_time(&links, &tasks, method, iterations.unwrap_or(reference)),
        }
    });
    let gpu = match &options.gpu {
        Some(gpu) if m <= options.gpu_max_elements => {
            Some(gpu_counts(gpu.as_ref(), &links, &tasks, &targets)?)
        }
        _ => None,
    };
    Ok(Row {
        preset: preset.to_string(),
        elements: m,
        elements_x: mx,
        elements_z: mz,
        slots: tasks.len(),
        reference_iterations: reference,
        cpu,
        gpu,
    })
}

/// Every row, preset by preset; `progress` is told each finished row.
pub fn run(options: &Options, progress: &mut dyn FnMut(&Row)) -> Result<Vec<Row>> {
    options.validate()?;
    let mut rows = Vec::new();
    for preset in &options.presets {
        for &m in &options.elements {
            let r = row(preset, m, options)?;
            progress(&r);
            rows.push(r);
        }
    }
    Ok(rows)
}

fn cell(c: &Count) -> String {
    let iterations = c
        .iterations
        .map_or_else(|| "not reached".to_string(), |i| i.to_string());
    format!("{iterations} | {:.3} | {:.3}", c.gap_at_50_db, c.seconds)
}

/// The rows as a Markdown table.
pub fn markdown(rows: &[Row]) -> String {
    let mut out = String::from(
        "| preset | M (M_x × M_z) | slots | reference iterations | plain CPU: iterations | gap at 50 (dB) | time (s) | adaptive CPU: iterations | gap at 50 (dB) | time (s) | family CPU: iterations | gap at 50 (dB) | time (s) | plain GPU: iterations | gap at 50 (dB) | time (s) | adaptive GPU: iterations | gap at 50 (dB) | time (s) | family GPU: iterations | gap at 50 (dB) | time (s) |\n\
         |---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let gpu = match &r.gpu {
            Some([p, a, f]) => format!("{} | {} | {}", cell(p), cell(a), cell(f)),
            None => "– | – | – | – | – | – | – | – | –".to_string(),
        };
        out.push_str(&format!(
            "| {} | {} ({} × {}) | {} | {} | {} | {} | {} | {gpu} |\n",
            r.preset,
            r.elements,
            r.elements_x,
            r.elements_z,
            r.slots,
            r.reference_iterations,
            cell(&r.cpu[0]),
            cell(&r.cpu[1]),
            cell(&r.cpu[2]),
        ));
    }
    out
}
