//! `irs-uav bench`: the two data-parallel kernels, channel gains and the phase update, on the
//! CPU (one thread, and every thread) and on the GPU, side by side, in element-slot updates
//! per second.
//!
//! An element-slot update is one IRS element of one slot: a channel-gain call over N slots of
//! an M-element IRS is M·N of them (each covering all K + J sources), and a phase update is
//! M per slot and MM iteration actually run. The phase benchmark starts every slot from
//! co-phasing and disables the gain test (tolerance −1), so every slot runs `iterations`
//! iterations unless one would lower its ratio. For the GPU the table also gives the rate of
//! the `iterate` dispatches alone (no upload, start, finish or readback). Timing belongs here,
//! never in a test.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use serde::Serialize;

use crate::backend::adapters::{AdapterSummary, PhaseKernel};
use crate::backend::cpu::CpuKernels;
#[cfg(feature = "gpu")]
use crate::backend::gpu::GpuKernels;
use crate::backend::{Kernels, PhaseSettings};
use crate::error::{Error, Result};
use crate::model::Links;

pub use crate::backend::workload::{phase_tasks, workload};

/// The IRS sizes of the default run: up to 2^14, since larger arrays make a first run on a
/// CPU adapter compile the resident phase kernel's large tiers, which takes minutes
/// (`docs/gpu-bench.md`, "Tier choice").
pub const DEFAULT_ELEMENTS: [usize; 3] = [150, 1_024, 16_384];
/// The IRS sizes of the full run (`--full`): the paper's 150 up to 2^20.
pub const ELEMENTS: [usize; 5] = [150, 1_024, 16_384, 262_144, 1_048_576];
/// The slot counts the benchmark runs by default (the paper's 40, and 1 000).
pub const SLOTS: [usize; 2] = [40, 1_000];

/// Which GPU the benchmark uses, as `--backend` elsewhere.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GpuChoice {
    /// CPU columns only.
    None,
    /// The best adapter, software ones included; none is an error.
    Any,
    /// A real GPU if there is one, else CPU columns only (as `--backend auto`).
    Hardware,
}

/// What `irs-uav bench` measures, and for how long.
#[derive(Clone, Debug)]
pub struct BenchOptions {
    /// IRS sizes M to run (each shaped as square as M allows; default
    /// [`DEFAULT_ELEMENTS`], [`ELEMENTS`] with `--full`).
    pub elements: Vec<usize>,
    /// Slot counts N to run (default [`SLOTS`]).
    pub slots: Vec<usize>,
    /// MM iterations per slot of the phase benchmark.
    pub iterations: u32,
    /// Cells with M·N above this are not run at all.
    pub max_element_slots: u64,
    /// CPU columns of cells with M·N above this are not run (a real GPU can go further).
    pub cpu_max_element_slots: u64,
    /// Each measurement repeats until it has taken this long (at least once).
    pub min_time_s: f64,
    /// Which GPU, if any, gets a column.
    pub gpu: GpuChoice,
    /// The GPU phase kernel; `None`: the adapter's own.
    pub phase_kernel: Option<PhaseKernel>,
}

/// The default run, well under a minute on 2 cores: M up to 2^14 ([`DEFAULT_ELEMENTS`]),
/// N = 40 and 1 000, ten iterations, each measurement at least 0.2 s.
impl Default for BenchOptions {
    fn default() -> Self {
        BenchOptions {
            elements: DEFAULT_ELEMENTS.to_vec(),
            slots: SLOTS.to_vec(),
            iterations: 10,
            max_element_slots: 1 << 24,
            cpu_max_element_slots: 1 << 24,
            min_time_s: 0.2,
            gpu: GpuChoice::Any,
            phase_kernel: None,
        }
    }
}

impl BenchOptions {
    /// The whole matrix (`--full`): M up to 2^20 with N up to 1 000 (M·N ≤ 2^30), each
    /// measurement at least 0.5 s; many minutes and several GB on a CPU adapter.
    pub fn full() -> Self {
        BenchOptions {
            elements: ELEMENTS.to_vec(),
            max_element_slots: 1 << 30,
            cpu_max_element_slots: 1 << 30,
            min_time_s: 0.5,
            ..BenchOptions::default()
        }
    }

    /// A run of a few seconds: M·N ≤ 2^22, three iterations, single measurements.
    pub fn quick() -> Self {
        BenchOptions {
            iterations: 3,
            max_element_slots: 1 << 22,
            cpu_max_element_slots: 1 << 22,
            min_time_s: 0.0,
            ..BenchOptions::default()
        }
    }

    /// The cells [`run`] measures (each size within `max_element_slots`, both kernels), for
    /// a progress bar.
    pub fn cells(&self) -> u64 {
        let sizes = self
            .slots
            .iter()
            .flat_map(|&n| {
                self.elements
                    .iter()
                    .map(move |&m| (m as u64).saturating_mul(n as u64))
            })
            .filter(|&work| work <= self.max_element_slots)
            .count() as u64;
        2 * sizes
    }
}

/// One timed run of one kernel on one backend.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Measurement {
    /// Mean wall time of one call.
    pub seconds: f64,
    /// Element-slot updates of one call.
    pub updates: f64,
    /// Element-slot updates per second, `updates / seconds`.
    pub updates_per_s: f64,
}

/// One kernel at one size (M, N), with a measurement per backend column.
#[derive(Clone, Debug, Serialize)]
pub struct BenchRow {
    /// `channel_gain` or `phase_mm`.
    pub kernel: &'static str,
    /// IRS elements M.
    pub elements: usize,
    /// Slots N.
    pub slots: usize,
    /// CPU kernels on a one-thread rayon pool (`None`: not run, see `note`).
    pub cpu_one_thread: Option<Measurement>,
    /// CPU kernels on the global rayon pool, all threads (`None`: not run).
    pub cpu_all_threads: Option<Measurement>,
    /// GPU kernels, upload and readback included (`None`: no GPU or not run).
    pub gpu: Option<Measurement>,
    /// Phase update only: the `iterate` dispatches alone, updates per second.
    pub gpu_iterate_updates_per_s: Option<f64>,
    /// Phase update only: the GPU kernel that ran (`streaming`, or `resident` with its
    /// workgroup size × elements per invocation).
    pub gpu_phase_kernel: Option<String>,
    /// Why a column is empty.
    pub note: Option<String>,
}

impl BenchRow {
    /// A row with no measurement yet.
    fn empty(kernel: &'static str, elements: usize, slots: usize, note: Option<String>) -> Self {
        BenchRow {
            kernel,
            elements,
            slots,
            cpu_one_thread: None,
            cpu_all_threads: None,
            gpu: None,
            gpu_iterate_updates_per_s: None,
            gpu_phase_kernel: None,
            note,
        }
    }
}

/// The host the benchmark ran on.
#[derive(Clone, Debug, Serialize)]
pub struct Machine {
    /// CPU model name from `/proc/cpuinfo` (the architecture where that is unavailable).
    pub cpu: String,
    /// Hardware threads available to the process.
    pub threads: usize,
    /// Total memory from `/proc/meminfo`, in GiB (0 where unavailable).
    pub memory_gib: f64,
}

/// Everything one benchmark run measured, as printed by [`table`] or saved as JSON.
#[derive(Clone, Debug, Serialize)]
pub struct BenchReport {
    /// The host.
    pub machine: Machine,
    /// Description of the CPU columns (thread counts).
    pub cpu_backend: String,
    /// Name of the GPU kernels that ran, if any.
    pub gpu_backend: Option<String>,
    /// The GPU adapter's identity and limits, if a GPU ran.
    pub adapter: Option<AdapterSummary>,
    /// Why there is no GPU column, if there is none.
    pub gpu_unavailable: Option<String>,
    /// MM iterations per slot of the phase benchmark.
    pub iterations: u32,
    /// One row per kernel and size, in run order.
    pub rows: Vec<BenchRow>,
}

fn machine() -> Machine {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let cpu = cpuinfo
        .lines()
        .find_map(|l| l.strip_prefix("model name"))
        .and_then(|l| l.split_once(':'))
        .map(|(_, name)| name.trim().to_string())
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let meminfo = std::fs::read_to_string("/proc/meminfo").unwrap_or_default();
    let memory_kib: f64 = meminfo
        .lines()
        .find_map(|l| l.strip_prefix("MemTotal:"))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or(0.0);
    Machine {
        cpu,
        threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
        memory_gib: memory_kib / (1024.0 * 1024.0),
    }
}

/// Mean time of `f` over repetitions lasting at least `min_time_s` (at least one), and its
/// last result.
fn time<T>(min_time_s: f64, mut f: impl FnMut() -> Result<T>) -> Result<(f64, T)> {
    let started = Instant::now();
    let mut runs = 0;
    loop {
        let out = f()?;
        runs += 1;
        let elapsed = started.elapsed().as_secs_f64();
        if elapsed >= min_time_s {
            return Ok((elapsed / runs as f64, out));
        }
    }
}

fn measurement(seconds: f64, updates: f64) -> Measurement {
    Measurement {
        seconds,
        updates,
        updates_per_s: updates / seconds,
    }
}

/// Refuses sizes outside what a solve accepts, before anything is allocated.
fn check_sizes(options: &BenchOptions) -> Result<()> {
    use crate::scenario::{MAX_ELEMENTS, MAX_SLOTS};
    if let Some(&m) = options
        .elements
        .iter()
        .find(|&&m| !(1..=MAX_ELEMENTS).contains(&m))
    {
        return Err(Error::invalid(
            "--elements",
            m,
            format!("IRS sizes M in [1, {MAX_ELEMENTS}] (2^24)"),
        ));
    }
    if let Some(&n) = options
        .slots
        .iter()
        .find(|&&n| !(1..=MAX_SLOTS).contains(&n))
    {
        return Err(Error::invalid(
            "--slots",
            n,
            format!("slot counts N in [1, {MAX_SLOTS}]"),
        ));
    }
    Ok(())
}

/// Runs the benchmark; `progress` is told about each cell before it runs.
pub fn run(options: &BenchOptions, mut progress: impl FnMut(&str)) -> Result<BenchReport> {
    check_sizes(options)?;
    let one_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .map_err(|e| Error::BackendUnavailable {
            backend: "cpu (1 thread)".into(),
            reason: e.to_string(),
        })?;
    #[cfg(feature = "gpu")]
    let (gpu, gpu_unavailable) = gpu_kernels(options)?;
    #[cfg(not(feature = "gpu"))]
    let gpu_unavailable = no_gpu_kernels(options)?;
    let bench = Bench {
        options,
        one_thread: &one_thread,
        #[cfg(feature = "gpu")]
        gpu: gpu.as_ref(),
        settings: PhaseSettings {
            max_iterations: options.iterations,
            tolerance: -1.0,
            method: crate::backend::PhaseMethod::Plain,
        },
    };
    let mut rows = Vec::new();
    let mut rng = rand_chacha::ChaCha12Rng::seed_from_u64(1);
    for &n in &options.slots {
        for &m in &options.elements {
            // Both factors are checked above, so this product is at most 2^24 · 10^6.
            let work = (m as u64) * (n as u64);
            if work > options.max_element_slots {
                let note = format!(
                    "not run: M·N = {work} > --max-element-slots {}",
                    options.max_element_slots
                );
                rows.push(BenchRow::empty("channel_gain", m, n, Some(note.clone())));
                rows.push(BenchRow::empty("phase_mm", m, n, Some(note)));
                continue;
            }
            let (links, positions) = workload(m, n);
            progress(&format!("channel_gain M = {m}, N = {n}"));
            rows.push(bench.channel_gain_row(m, &links, &positions, &mut rng)?);
            progress(&format!("phase_mm M = {m}, N = {n}"));
            rows.push(bench.phase_mm_row(m, &links, &positions)?);
        }
    }
    #[cfg(feature = "gpu")]
    let (gpu_backend, adapter) = (
        gpu.as_ref().map(|g| g.name()),
        gpu.as_ref().map(|g| g.adapter()),
    );
    #[cfg(not(feature = "gpu"))]
    let (gpu_backend, adapter) = (None, None);
    Ok(BenchReport {
        machine: machine(),
        cpu_backend: format!(
            "cpu (f64; 1 thread and {} threads)",
            rayon::current_num_threads()
        ),
        gpu_backend,
        adapter,
        gpu_unavailable,
        iterations: options.iterations,
        rows,
    })
}

/// Why the GPU columns are empty with `--backend cpu`.
const NOT_REQUESTED: &str = "not requested (--backend cpu)";

/// A build without the `gpu` feature: `--backend gpu` is refused, `auto` runs the CPU
/// columns and says why.
#[cfg(not(feature = "gpu"))]
fn no_gpu_kernels(options: &BenchOptions) -> Result<Option<String>> {
    use crate::backend::adapters::NO_GPU;
    match options.gpu {
        GpuChoice::None => Ok(Some(NOT_REQUESTED.to_string())),
        GpuChoice::Any => Err(Error::BackendUnavailable {
            backend: "gpu".into(),
            reason: NO_GPU.into(),
        }),
        GpuChoice::Hardware => Ok(Some(NO_GPU.to_string())),
    }
}

/// The GPU kernels the options ask for (with their phase kernel), or why there are none.
#[cfg(feature = "gpu")]
fn gpu_kernels(options: &BenchOptions) -> Result<(Option<GpuKernels>, Option<String>)> {
    let (gpu, unavailable) = match options.gpu {
        GpuChoice::None => (None, Some(NOT_REQUESTED.to_string())),
        // As `--backend gpu` elsewhere: no adapter is an error.
        GpuChoice::Any => (Some(GpuKernels::new()?), None),
        GpuChoice::Hardware => match GpuKernels::hardware() {
            Ok(k) => (Some(k), None),
            Err(e) => (None, Some(e.to_string())),
        },
    };
    let gpu = match (gpu, options.phase_kernel) {
        (Some(g), Some(kernel)) => Some(g.with_phase_kernel(kernel)),
        (gpu, _) => gpu,
    };
    Ok((gpu, unavailable))
}

/// What every row of one benchmark shares.
struct Bench<'a> {
    options: &'a BenchOptions,
    one_thread: &'a rayon::ThreadPool,
    #[cfg(feature = "gpu")]
    gpu: Option<&'a GpuKernels>,
    settings: PhaseSettings,
}

impl Bench<'_> {
    /// Why the CPU backend is not run on M·N = `work`, if it is not.
    fn cpu_note(&self, work: u64) -> Option<String> {
        (work > self.options.cpu_max_element_slots).then(|| {
            format!(
                "CPU not run: M·N = {work} > --max-cpu-element-slots {}",
                self.options.cpu_max_element_slots
            )
        })
    }

    /// The channel gains of every slot over `m` elements with random phases (drawn from `rng`), timed on each
    /// backend.
    fn channel_gain_row(
        &self,
        m: usize,
        links: &Links,
        positions: &[[f64; 3]],
        rng: &mut impl Rng,
    ) -> Result<BenchRow> {
        let n = positions.len();
        let work = (m as u64) * (n as u64);
        let phases: Vec<Vec<f64>> = (0..n)
            .map(|_| {
                (0..m)
                    .map(|_| rng.gen_range(-std::f64::consts::PI..std::f64::consts::PI))
                    .collect()
            })
            .collect();
        let gains = |k: &dyn Kernels| {
            time(self.options.min_time_s, || {
                k.channel_gains(links, positions, &phases)
            })
            .map(|(s, _)| measurement(s, work as f64))
        };
        let cpu_note = self.cpu_note(work);
        let run_cpu = cpu_note.is_none();
        let mut row = BenchRow::empty("channel_gain", m, n, cpu_note);
        if run_cpu {
            row.cpu_one_thread = Some(self.one_thread.install(|| gains(&CpuKernels::new()))?);
            row.cpu_all_threads = Some(gains(&CpuKernels::new())?);
        }
        #[cfg(feature = "gpu")]
        if let Some(g) = self.gpu {
            // Warm-up on one slot: uploads the scenario's responses.
            g.channel_gains(links, &positions[..1], &phases[..1])?;
            row.gpu = Some(gains(g)?);
        }
        Ok(row)
    }

    /// The phase update of every slot, timed on each backend, with the GPU's iterate
    /// dispatches timed apart and the phase kernel it ran.
    fn phase_mm_row(&self, m: usize, links: &Links, positions: &[[f64; 3]]) -> Result<BenchRow> {
        let n = positions.len();
        let work = (m as u64) * (n as u64);
        let settings = &self.settings;
        let tasks = phase_tasks(links, positions);
        let updates = |outcomes: &[crate::backend::PhaseOutcome]| {
            outcomes.iter().map(|o| o.iterations as f64).sum::<f64>() * m as f64
        };
        let phase = |k: &dyn Kernels| {
            time(self.options.min_time_s, || {
                k.phase_mm(links, &tasks, settings)
            })
            .map(|(s, out)| measurement(s, updates(&out)))
        };
        let cpu_note = self.cpu_note(work);
        let run_cpu = cpu_note.is_none();
        let mut row = BenchRow::empty("phase_mm", m, n, cpu_note);
        if run_cpu {
            row.cpu_one_thread = Some(self.one_thread.install(|| phase(&CpuKernels::new()))?);
            row.cpu_all_threads = Some(phase(&CpuKernels::new())?);
        }
        #[cfg(feature = "gpu")]
        if let Some(g) = self.gpu {
            g.phase_mm(links, &tasks[..1], settings)?;
            row.gpu = Some(phase(g)?);
            let (out, profile) = g.phase_mm_profiled(links, &tasks, settings)?;
            row.gpu_iterate_updates_per_s = Some(updates(&out) / profile.iterate_s);
            row.gpu_phase_kernel = Some(match g.resident_tier(m) {
                Some(t) => format!("resident {}×{}", t.workgroup_size, t.resident),
                None => "streaming".to_string(),
            });
        }
        Ok(row)
    }
}

fn rate(m: &Option<Measurement>) -> String {
    m.map_or_else(|| "–".to_string(), |m| format!("{:.3e}", m.updates_per_s))
}

/// The report as a Markdown table.
pub fn table(report: &BenchReport) -> String {
    let mut out = String::new();
    let machine = &report.machine;
    out.push_str(&format!(
        "machine: {} ({} threads, {:.0} GiB)\n",
        machine.cpu, machine.threads, machine.memory_gib
    ));
    out.push_str(&format!("cpu: {}\n", report.cpu_backend));
    match (&report.gpu_backend, &report.gpu_unavailable) {
        (Some(name), _) => out.push_str(&format!("gpu: {name}\n")),
        (None, Some(why)) => out.push_str(&format!("gpu: unavailable: {why}\n")),
        (None, None) => {}
    }
    out.push_str(&format!(
        "phase update: {} MM iterations per slot from co-phasing\n\n",
        report.iterations
    ));
    out.push_str(
        "| kernel | M | N | CPU 1 thread | CPU all threads | GPU | GPU iterate only | \
         GPU / CPU 1 thread | GPU phase kernel |\n|---|---:|---:|---:|---:|---:|---:|---:|---|\n",
    );
    let mut notes = Vec::new();
    for row in &report.rows {
        let speedup = match (&row.gpu, &row.cpu_one_thread) {
            (Some(g), Some(c)) => format!("{:.1}×", g.updates_per_s / c.updates_per_s),
            _ => "–".to_string(),
        };
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            row.kernel,
            row.elements,
            row.slots,
            rate(&row.cpu_one_thread),
            rate(&row.cpu_all_threads),
            rate(&row.gpu),
            row.gpu_iterate_updates_per_s
                .map_or_else(|| "–".to_string(), |r| format!("{r:.3e}")),
            speedup,
            row.gpu_phase_kernel.as_deref().unwrap_or("–"),
        ));
        if let Some(note) = &row.note {
            notes.push(format!(
                "{} M = {}, N = {}: {note}",
                row.kernel, row.elements, row.slots
            ));
        }
    }
    for note in notes {
        out.push_str(&format!("\n- {note}"));
    }
    out.push_str("\nfigures: element-slot updates per second\n");
    out
}
