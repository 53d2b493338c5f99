//! The `irs-uav` command line. Only this file decides exit codes: 0 success, 2 invalid
//! input, 1 solver failure (after writing the best feasible solution).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand, ValueEnum};

use irs_uav::output;
use irs_uav::solve::{IterationRecord, Status};
use irs_uav::{BackendKind, Baseline, Error, Scenario, SolveOptions, backend};

#[derive(Parser)]
#[command(
    name = "irs-uav",
    version,
    about = "Energy-efficient IRS-aided UAV data collection under jamming"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Optimize trajectory, IRS phases, powers and schedule; print a summary and write
    /// DIR/solution.json, DIR/trajectory.csv and the pictures (trajectory, slots).
    Solve(SolveArgs),
    /// Recompute the metrics of a given design (a solution.json) exactly, under its own
    /// scenario or another one, without optimizing; write DIR/solution.json and pictures.
    Evaluate(EvaluateArgs),
    /// Check a design (a solution.json) for local optimality: try every single-slot
    /// reassignment, two-slot swap and small waypoint move, re-optimizing phases and powers,
    /// and report the best improvement found and a bound on the schedule-and-power block.
    Check(CheckArgs),
    /// Print a scenario (a preset or a file, with overrides) as TOML, or with --fields the
    /// reference of every field.
    Scenario(ScenarioArgs),
    /// List the adapters wgpu sees (WGPU_BACKEND restricts them), with backend and type.
    Devices(DevicesArgs),
    /// Time the channel gains and the phase update on the CPU and the GPU, side by side.
    Bench(BenchArgs),
    /// Phase iterations to convergence of plain MM, the adaptive step and the family search,
    /// by array size.
    Convergence(ConvergenceArgs),
    /// Recompute every figure of the paper (CSV, PNG, SVG) and write DIR/REPORT.md.
    Reproduce(ReproduceArgs),
    /// Run a study file: a grid over scenario keys, several designs and Monte Carlo drops;
    /// write DIR/sweep.csv (one row per point × design × drop), summary.csv, drops.csv,
    /// results.json and EE plots with 5th–95th percentile bands.
    Sweep(SweepArgs),
    /// Combine the output directories of `sweep --shard` runs into the whole study's
    /// outputs, as one run would have written them.
    Merge(MergeArgs),
}

#[derive(Args)]
struct SweepArgs {
    /// The study file (TOML): scenario, set, grid, designs, drops, seed, region, solve.
    #[arg(value_name = "STUDY.toml")]
    study: PathBuf,
    /// Directory for the CSV files, results.json, the plots and .cache/.
    #[arg(long, value_name = "DIR", default_value = "study")]
    out: PathBuf,
    /// Run only share i of n of the solves (1 <= i <= n), the same split on every machine;
    /// writes sweep-shard-<i>-of-<n>.csv and results-shard-<i>-of-<n>.json (shards may share
    /// DIR); `irs-uav merge` combines the shards.
    #[arg(long, value_name = "i/n")]
    shard: Option<irs_uav::study::Shard>,
    /// Keep the solves an earlier, interrupted run of the same study already did.
    #[arg(long)]
    resume: bool,
    /// Compute backend for the data-parallel kernels.
    #[arg(long, value_enum, default_value = "cpu")]
    backend: BackendArg,
}

#[derive(Args)]
struct MergeArgs {
    /// The shards' output directories (each with the results-shard-*.json of one or more
    /// shards, or a whole run's results.json).
    #[arg(value_name = "DIR", required = true)]
    dirs: Vec<PathBuf>,
    /// Directory for the merged outputs.
    #[arg(long, value_name = "DIR", default_value = "study")]
    out: PathBuf,
}

#[derive(Args)]
struct ReproduceArgs {
    /// Directory for the figures, their CSV files and REPORT.md.
    #[arg(long, value_name = "DIR", default_value = "results")]
    out: PathBuf,
    /// Run one figure only: fig2 (trajectories and convergence), fig3, fig4, fig5 or
    /// nearfield (M up to 2 400 in both IRS models).
    #[arg(long, value_name = "FIGURE")]
    only: Option<String>,
    /// Keep the points an earlier, interrupted run already solved.
    #[arg(long)]
    resume: bool,
    /// Compute backend for the data-parallel kernels.
    #[arg(long, value_enum, default_value = "cpu")]
    backend: BackendArg,
}

#[derive(Args)]
struct ScenarioSource {
    /// A preset (paper-a: remote jammer, paper-b: local jammer) or a TOML file.
    #[arg(
        long = "scenario",
        value_name = "PRESET|FILE.toml",
        default_value = "paper-a"
    )]
    scenario: String,
    /// Override one scenario field, e.g. --set jammer_power_dbm=35 or
    /// --set propulsion.air_density=1.2 (values are TOML).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

#[derive(Args)]
struct EvaluateArgs {
    /// The design to evaluate: a solution.json written by `irs-uav solve`.
    #[arg(long, value_name = "FILE")]
    design: PathBuf,
    /// The scenario to evaluate it under (a preset or a TOML file); default: the one stored
    /// in the design file.
    #[arg(long = "scenario", value_name = "PRESET|FILE.toml")]
    scenario: Option<String>,
    /// Override one field of that scenario (as for solve).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Directory for solution.json (design unchanged, metrics, scenario and status
    /// recomputed), trajectory.csv and the pictures.
    #[arg(long, value_name = "DIR", default_value = "evaluated")]
    out: PathBuf,
    /// Do not draw trajectory.png/svg and slots.png/svg.
    #[arg(long)]
    no_plots: bool,
    /// Also score the design with the true jammer drawn uniformly within this many metres of
    /// its assumed position (horizontally): prints the EE's mean, 5th percentile and minimum
    /// and writes DIR/jammer_error.csv (one row per draw) and DIR/jammer_error.json.
    #[arg(long, value_name = "R")]
    jammer_error_m: Option<f64>,
    /// Draws of the jammer position for --jammer-error-m.
    #[arg(long, default_value_t = 1000)]
    samples: usize,
    /// Seed of the draws.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

#[derive(Args)]
struct CheckArgs {
    /// The design to check: a solution.json written by `irs-uav solve`.
    #[arg(long, value_name = "FILE")]
    design: PathBuf,
    /// Lengths of the waypoint moves, in m (each in eight horizontal directions).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0.5,2",
        allow_negative_numbers = true
    )]
    steps_m: Vec<f64>,
    /// Exit with status 1 if a move improves the EE by more than this fraction
    /// (e.g. 0.001 for 0.1 %).
    #[arg(long, value_name = "FRACTION", allow_negative_numbers = true)]
    fail_above: Option<f64>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct ScenarioArgs {
    /// A preset name or a TOML file.
    #[arg(value_name = "PRESET|FILE.toml", default_value = "paper-a")]
    scenario: String,
    /// Override one scenario field (as for solve).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Print every field's unit, allowed range and meaning (Markdown) instead.
    #[arg(long)]
    fields: bool,
}

#[derive(Clone, Copy, ValueEnum)]
enum BaselineArg {
    /// The full alternating optimization.
    None,
    /// Straight flight at constant speed.
    Straight,
    /// Fixed random IRS phases.
    RandomPhases,
}

#[derive(Clone, Copy, ValueEnum)]
enum BackendArg {
    /// f64 reference kernels on the CPU (rayon).
    Cpu,
    /// f32 WGSL kernels on the best wgpu adapter, software (lavapipe) included.
    Gpu,
    /// A real GPU if there is one, the CPU otherwise.
    Auto,
}

#[derive(Clone, Copy, ValueEnum)]
enum PhaseKernelArg {
    /// Storage buffers every iteration (what real GPUs run).
    Streaming,
    /// Elements held in private arrays per dispatch (what CPU adapters run).
    Resident,
}

impl PhaseKernelArg {
    fn kernel(self) -> irs_uav::backend::gpu::PhaseKernel {
        match self {
            PhaseKernelArg::Streaming => irs_uav::backend::gpu::PhaseKernel::Streaming,
            PhaseKernelArg::Resident => irs_uav::backend::gpu::PhaseKernel::Resident,
        }
    }
}

impl BackendArg {
    fn kind(self) -> BackendKind {
        match self {
            BackendArg::Cpu => BackendKind::Cpu,
            BackendArg::Gpu => BackendKind::Gpu,
            BackendArg::Auto => BackendKind::Auto,
        }
    }
}

#[derive(Args)]
struct DevicesArgs {
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct BenchArgs {
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Full solves instead of kernels: setup (a) at M = 150 … 38 400 (N = 40) and N = 40 …
    /// 1 000 (M = 150), on the CPU and the GPU (--elements and --slots replace the sizes).
    #[arg(long, conflicts_with_all = ["quick", "full"])]
    solve: bool,
    /// A few seconds: M·N ≤ 2^22, 3 iterations, single measurements.
    #[arg(long, conflicts_with = "full")]
    quick: bool,
    /// The whole matrix, M up to 2^20 with N up to 1 000 (M·N ≤ 2^30): many minutes and
    /// several GB on a CPU adapter. The default stops at M = 16 384 (under a minute).
    #[arg(long)]
    full: bool,
    /// Which GPU to compare with (cpu: CPU columns only).
    #[arg(long, value_enum, default_value = "gpu")]
    backend: BackendArg,
    /// IRS sizes M (default 150,1024,16384; with --full up to 1048576).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    elements: Option<Vec<usize>>,
    /// Slot counts N (default 40,1000).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    slots: Option<Vec<usize>>,
    /// MM iterations per slot in the phase benchmark.
    #[arg(long, allow_negative_numbers = true)]
    iterations: Option<u32>,
    /// Skip cells with M·N above this.
    #[arg(long, allow_negative_numbers = true)]
    max_element_slots: Option<u64>,
    /// The phase step of the --solve cells.
    #[arg(long, value_enum, default_value = "plain", requires = "solve")]
    phase_method: PhaseMethodArg,
    /// Skip the CPU columns of cells with M·N above this.
    #[arg(long, allow_negative_numbers = true)]
    cpu_max_element_slots: Option<u64>,
    /// The GPU phase kernel (default: the adapter's own, resident on CPU adapters such as
    /// lavapipe and streaming on real GPUs).
    #[arg(long, value_enum)]
    phase_kernel: Option<PhaseKernelArg>,
}

#[derive(Args)]
struct ConvergenceArgs {
    /// IRS sizes M (M_z = 10, or 16 for powers of two).
    #[arg(long, value_delimiter = ',', default_value = "150,600,2400,9600,38400")]
    elements: Vec<usize>,
    /// Presets.
    #[arg(long, value_delimiter = ',', default_value = "paper-a,paper-b")]
    presets: Vec<String>,
    /// Every how many slots of the straight line (1: all 40).
    #[arg(long, default_value_t = 4)]
    stride: usize,
    /// Iterations of each method's reference run.
    #[arg(long, default_value_t = 20000)]
    reference_iterations: u32,
    /// Most element updates (M · iterations) per reference run: larger arrays get fewer
    /// reference iterations.
    #[arg(long, default_value_t = 400_000_000)]
    work_limit: u64,
    /// gpu: also measure the GPU backend; cpu: CPU columns only.
    #[arg(long, value_enum, default_value = "cpu")]
    backend: BackendArg,
    /// Largest M of the GPU columns.
    #[arg(long, default_value_t = 9600)]
    gpu_max_elements: usize,
    /// The GPU phase kernel (default: the adapter's own; streaming lets lavapipe run large M
    /// without compiling the resident kernel's largest tier, over two minutes cold). The family
    /// search follows it: `iterate_family_resident` beside the resident kernel, the streaming
    /// `iterate_family` otherwise.
    #[arg(long, value_enum)]
    phase_kernel: Option<PhaseKernelArg>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

/// The GPU a measurement compares with the CPU, as `bench`'s `--backend` reads: none (cpu),
/// the best adapter, software ones included, or an error (gpu), a real GPU or none (auto).
fn compared_gpu(backend: BackendArg) -> irs_uav::Result<Option<irs_uav::backend::gpu::GpuKernels>> {
    use irs_uav::backend::gpu::GpuKernels;
    Ok(match backend {
        BackendArg::Cpu => None,
        BackendArg::Gpu => Some(GpuKernels::new()?),
        BackendArg::Auto => GpuKernels::hardware().ok(),
    })
}

/// `value` as pretty JSON with `--json`, else the Markdown `table`.
fn print_json_or_table<T: serde::Serialize>(json: bool, value: &T, table: impl FnOnce() -> String) {
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(value).expect("the results serialize")
        );
    } else {
        print!("{}", table());
    }
}

fn run_convergence(args: &ConvergenceArgs) -> irs_uav::Result<()> {
    use irs_uav::bench::convergence;
    for &m in &args.elements {
        if m == 0 || m > irs_uav::scenario::MAX_ELEMENTS {
            return Err(Error::InvalidParameter {
                name: "--elements".into(),
                value: m.to_string(),
                allowed: format!("1 to {}", irs_uav::scenario::MAX_ELEMENTS),
            });
        }
    }
    let gpu = compared_gpu(args.backend)?.map(|g| {
        let g = match args.phase_kernel {
            Some(kernel) => g.with_phase_kernel(kernel.kernel()),
            None => g,
        };
        std::sync::Arc::new(g) as std::sync::Arc<dyn irs_uav::backend::Kernels>
    });
    let options = convergence::Options {
        elements: args.elements.clone(),
        presets: args.presets.clone(),
        stride: args.stride,
        reference_iterations: args.reference_iterations,
        work_limit: args.work_limit,
        gpu,
        gpu_max_elements: args.gpu_max_elements,
    };
    let rows = convergence::run(&options, &mut |r| {
        eprintln!("{} M = {}: done", r.preset, r.elements)
    })?;
    print_json_or_table(args.json, &rows, || convergence::markdown(&rows));
    Ok(())
}

#[derive(Args)]
struct SolveArgs {
    #[command(flatten)]
    source: ScenarioSource,
    /// Solve without the IRS (M = 0), the paper's "w/o IRS" benchmark.
    #[arg(long)]
    no_irs: bool,
    /// Solve a baseline design instead of the full method.
    #[arg(long, value_enum, default_value = "none")]
    baseline: BaselineArg,
    /// Seed of the random phases of --baseline random-phases.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    seed: u64,
    /// Compute backend for the data-parallel kernels.
    #[arg(long, value_enum, default_value = "cpu")]
    backend: BackendArg,
    /// Directory for solution.json, trajectory.csv and the pictures (trajectory.png/svg,
    /// slots.png/svg).
    #[arg(long, value_name = "DIR", default_value = "out")]
    out: PathBuf,
    /// Do not draw trajectory.png/svg and slots.png/svg.
    #[arg(long)]
    no_plots: bool,
    /// Relative EE change below which the alternation stops.
    #[arg(long, default_value_t = 1e-4, allow_negative_numbers = true)]
    tolerance: f64,
    /// Cap on alternating iterations.
    #[arg(long, default_value_t = 60, allow_negative_numbers = true)]
    max_iterations: usize,
    /// The phase step: plain (the paper's MM step), adaptive (the same closed-form step
    /// with an adaptive curvature: fewer iterations on large arrays) or family (Gauss–Newton
    /// over the stationary family: at most tens of iterations at any M).
    #[arg(long, value_enum, default_value = "plain")]
    phase_method: PhaseMethodArg,
    /// Run even when the solve's memory estimate (about 48 bytes per phase value N·M) is
    /// above the memory available: by default such a solve is refused before it starts.
    #[arg(long)]
    no_memory_check: bool,
}

#[derive(Clone, Copy, ValueEnum)]
enum PhaseMethodArg {
    Adaptive,
    Family,
    Plain,
}

impl PhaseMethodArg {
    fn method(self) -> irs_uav::backend::PhaseMethod {
        match self {
            PhaseMethodArg::Adaptive => irs_uav::backend::PhaseMethod::Adaptive,
            PhaseMethodArg::Family => irs_uav::backend::PhaseMethod::Family,
            PhaseMethodArg::Plain => irs_uav::backend::PhaseMethod::Plain,
        }
    }
}

/// The scenario named by `--scenario` with the `--set` overrides applied, not yet validated
/// (the caller applies its own flags first and validates the result once).
fn load_unchecked(spec: &str, overrides: &[String]) -> irs_uav::Result<Scenario> {
    let path = std::path::Path::new(spec);
    let base = if path.is_dir() {
        return Err(Error::InvalidParameter {
            name: "--scenario".into(),
            value: spec.to_string(),
            allowed: "a preset (paper-a, paper-b) or a TOML file, not a directory".into(),
        });
    } else if path.is_file() {
        let text = std::fs::read_to_string(path).map_err(|e| Error::InvalidParameter {
            name: "--scenario".into(),
            value: format!("{spec} ({e})"),
            allowed: "a preset (paper-a, paper-b) or a readable TOML file".into(),
        })?;
        Scenario::parse_toml(&text).map_err(|e| match e {
            Error::Parse(message) => Error::Parse(format!("{spec}: {message}")),
            other => other,
        })?
    } else if irs_uav::scenario::PRESETS.contains(&spec) {
        Scenario::preset(spec)?
    } else {
        return Err(Error::InvalidParameter {
            name: "--scenario".into(),
            value: spec.to_string(),
            allowed: format!(
                "a preset ({}) or an existing TOML file; no file of that name exists",
                irs_uav::scenario::PRESETS.join(", ")
            ),
        });
    };
    base.apply_overrides(overrides)
}

fn load(spec: &str, overrides: &[String]) -> irs_uav::Result<Scenario> {
    let scenario = load_unchecked(spec, overrides)?;
    scenario.validate()?;
    Ok(scenario)
}

/// Fails before any work when `dir` cannot be created or written.
fn check_writable(dir: &std::path::Path) -> irs_uav::Result<()> {
    let io = |e: std::io::Error| Error::InvalidParameter {
        name: "--out".into(),
        value: format!("{} ({e})", dir.display()),
        allowed: "a directory that can be created and written".into(),
    };
    std::fs::create_dir_all(dir).map_err(io)?;
    let probe = dir.join(".irs-uav-write-test");
    std::fs::write(&probe, b"").map_err(io)?;
    std::fs::remove_file(&probe).map_err(io)
}

/// Progress of a solve on a terminal: one line per alternating iteration.
fn print_iteration(r: &IterationRecord) {
    eprintln!(
        "iteration {:>3}: EE {:.4} kbit/J, kept {}",
        r.iteration,
        r.energy_efficiency_bits_per_j / 1e3,
        r.accepted.join(", ")
    );
}

/// solution.json, trajectory.csv (and irs_phases.npy when large) and, unless `no_plots`, the
/// pictures; returns every path written.
fn write_outputs(
    dir: &std::path::Path,
    solution: &irs_uav::Solution,
    no_plots: bool,
) -> irs_uav::Result<Vec<PathBuf>> {
    let mut written = output::write_solution(dir, solution)?;
    if !no_plots {
        written.extend(output::plots::write_solve_plots(dir, solution)?);
    }
    Ok(written)
}

/// `name` followed by its `--set` overrides, as the summary names what was solved.
fn with_sets(mut name: String, sets: &[String]) -> String {
    for set in sets {
        name.push_str(&format!(" --set {set}"));
    }
    name
}

/// The summary of a solve on stdout: what was solved, the figures, and every file written.
fn print_summary(
    name: &str,
    scenario: &Scenario,
    solution: &irs_uav::Solution,
    written: &[PathBuf],
) {
    let m = &solution.metrics;
    let baseline = serde_json::to_value(solution.baseline)
        .map(|v| match v {
            serde_json::Value::String(s) => s,
            other => other.to_string(),
        })
        .unwrap_or_default();
    println!("scenario           {name}");
    println!("baseline           {baseline}");
    println!("backend            {}", solution.backend);
    println!(
        "size               N = {} slots, K = {} devices, M = {} IRS elements",
        scenario.slots(),
        scenario.devices(),
        scenario.elements()
    );
    println!(
        "energy efficiency  {:.4} kbit/J",
        m.energy_efficiency_bits_per_j / 1e3
    );
    println!("throughput         {:.4} Mbit", m.throughput_bits / 1e6);
    println!("energy             {:.2} J", m.energy_j);
    println!(
        "flight length      {:.2} m",
        solution.design.flight_length_m()
    );
    println!("iterations         {}", solution.history.len() - 1);
    println!("wall time          {:.3} s", solution.wall_time_s);
    println!("status             {:?}", solution.status);
    for (i, path) in written.iter().enumerate() {
        let label = if i == 0 { "wrote" } else { "" };
        println!("{label:<18} {}", path.display());
    }
}

fn run_solve(args: &SolveArgs) -> irs_uav::Result<ExitCode> {
    let mut scenario = load_unchecked(&args.source.scenario, &args.source.set)?;
    if args.no_irs {
        scenario = scenario.without_irs();
    }
    if matches!(args.baseline, BaselineArg::RandomPhases) && scenario.elements() == 0 {
        return Err(Error::InvalidParameter {
            name: "--baseline".into(),
            value: "random-phases without an IRS (--no-irs or M = 0)".into(),
            allowed: "a baseline that applies without an IRS (none, straight): there are \
                      no phases to randomize"
                .into(),
        });
    }
    scenario.validate()?;
    if !(args.tolerance.is_finite() && args.tolerance >= 0.0) {
        return Err(Error::InvalidParameter {
            name: "--tolerance".into(),
            value: args.tolerance.to_string(),
            allowed: ">= 0".into(),
        });
    }
    check_writable(&args.out)?;
    let kernels = backend::create(args.backend.kind())?;
    let options = SolveOptions {
        tolerance: args.tolerance,
        max_iterations: args.max_iterations,
        baseline: match args.baseline {
            BaselineArg::None => Baseline::None,
            BaselineArg::Straight => Baseline::StraightLine,
            BaselineArg::RandomPhases => Baseline::RandomPhases { seed: args.seed },
        },
        on_iteration: std::io::IsTerminal::is_terminal(&std::io::stderr())
            .then_some(print_iteration as fn(&IterationRecord)),
        phase: irs_uav::backend::PhaseSettings {
            method: args.phase_method.method(),
            ..Default::default()
        },
        check_memory: !args.no_memory_check,
        ..SolveOptions::default()
    };
    let solution = irs_uav::solve(&scenario, kernels.as_ref(), &options)?;
    let written = write_outputs(&args.out, &solution, args.no_plots)?;
    let mut name = with_sets(args.source.scenario.clone(), &args.source.set);
    if args.no_irs {
        name.push_str(" --no-irs");
    }
    print_summary(&name, &scenario, &solution, &written);
    Ok(match solution.status {
        Status::Failed(msg) => {
            eprintln!("error: solver failed: {msg} (best feasible design written)");
            ExitCode::from(1)
        }
        _ => ExitCode::SUCCESS,
    })
}

fn run_evaluate(args: &EvaluateArgs) -> irs_uav::Result<ExitCode> {
    let file = irs_uav::evaluate::read_design(&args.design)?;
    let scenario = match &args.scenario {
        Some(spec) => load_unchecked(spec, &args.set)?,
        None => file.scenario.apply_overrides(&args.set)?,
    };
    check_writable(&args.out)?;
    let solution = irs_uav::evaluate::evaluate(&scenario, file.design, file.baseline)?;
    let written = write_outputs(&args.out, &solution, args.no_plots)?;
    let name = format!(
        "{} under {}",
        args.design.display(),
        args.scenario.as_deref().unwrap_or("its own scenario")
    );
    print_summary(&with_sets(name, &args.set), &scenario, &solution, &written);
    if let Some(radius) = args.jammer_error_m {
        let report = irs_uav::evaluate::jammer_error(
            &scenario,
            &solution.design,
            radius,
            args.samples,
            args.seed,
        )?;
        let csv = report.csv();
        let csv_path = args.out.join("jammer_error.csv");
        let json_path = args.out.join("jammer_error.json");
        irs_uav::output::write_atomic(&csv_path, &csv)?;
        let json = serde_json::to_string_pretty(&report).expect("the report serializes");
        irs_uav::output::write_atomic(&json_path, &json)?;
        let kbit = |v: f64| v / 1e3;
        println!(
            "jammer error       R = {radius} m, {} draws (seed {}): EE mean {:.4}, 5th percentile {:.4}, min {:.4}, max {:.4} kbit/J (nominal {:.4})",
            report.samples,
            report.seed,
            kbit(report.mean_bits_per_j),
            kbit(report.p5_bits_per_j),
            kbit(report.min_bits_per_j),
            kbit(report.max_bits_per_j),
            kbit(report.nominal_bits_per_j)
        );
        println!("                   {}", csv_path.display());
        println!("                   {}", json_path.display());
    }
    Ok(ExitCode::SUCCESS)
}

fn run_check(args: &CheckArgs) -> irs_uav::Result<ExitCode> {
    use irs_uav::check;
    if let Some(&bad) = args.steps_m.iter().find(|s| !(s.is_finite() && **s > 0.0)) {
        return Err(Error::InvalidParameter {
            name: "--steps-m".into(),
            value: bad.to_string(),
            allowed: "positive lengths in m".into(),
        });
    }
    let file = irs_uav::evaluate::read_design(&args.design)?;
    let settings = check::CheckSettings {
        steps_m: args.steps_m.clone(),
        ..check::CheckSettings::default()
    };
    let report = check::check(
        &file.scenario,
        &file.design,
        &irs_uav::backend::cpu::CpuKernels,
        &settings,
    )?;
    print_json_or_table(args.json, &report, || check::markdown(&report));
    Ok(match args.fail_above {
        Some(limit) if report.best_improvement > limit => {
            eprintln!(
                "a move improves the EE by {:.4} %, above --fail-above {limit}",
                100.0 * report.best_improvement
            );
            ExitCode::from(1)
        }
        _ => ExitCode::SUCCESS,
    })
}

fn run_devices(args: &DevicesArgs) -> irs_uav::Result<ExitCode> {
    let adapters = backend::gpu::adapters();
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&adapters).expect("adapters serialize")
        );
        return Ok(ExitCode::SUCCESS);
    }
    if adapters.is_empty() {
        println!(
            "no adapters (WGPU_BACKEND={})",
            std::env::var("WGPU_BACKEND").unwrap_or_default()
        );
        println!("install a Vulkan driver, e.g. `apt-get install mesa-vulkan-drivers` (lavapipe)");
    }
    for (i, a) in adapters.iter().enumerate() {
        println!(
            "{i}: {} | backend {} | type {}{} | driver {} {}",
            a.name,
            a.backend,
            a.device_type,
            if a.software { " (software)" } else { "" },
            a.driver,
            a.driver_info
        );
    }
    let best = adapters.first();
    println!(
        "--backend gpu uses: {}",
        best.map_or("none (error)".to_string(), |a| a.name.clone())
    );
    println!(
        "--backend auto uses: {}",
        match best {
            Some(a) if !a.software => a.name.clone(),
            _ => "the CPU (no hardware adapter)".to_string(),
        }
    );
    Ok(ExitCode::SUCCESS)
}

/// `bench --solve`: full solves on the CPU and, unless `--backend cpu`, the GPU.
fn run_bench_solves(args: &BenchArgs) -> irs_uav::Result<ExitCode> {
    use irs_uav::bench::solves;
    let cpu = irs_uav::backend::cpu::CpuKernels;
    let gpu = compared_gpu(args.backend)?;
    let mut backends: Vec<&dyn irs_uav::backend::Kernels> = vec![&cpu];
    if let Some(g) = &gpu {
        backends.push(g);
    }
    let phase = irs_uav::backend::PhaseSettings {
        method: args.phase_method.method(),
        ..Default::default()
    };
    let elements = args.elements.clone().unwrap_or(solves::ELEMENTS.to_vec());
    let slots = args.slots.clone().unwrap_or(solves::SLOTS.to_vec());
    let rows = solves::run(&backends, &elements, &slots, phase, &mut |cell| {
        eprintln!("bench --solve: {cell}")
    })?;
    print_json_or_table(args.json, &rows, || solves::table(&rows));
    Ok(ExitCode::SUCCESS)
}

fn run_bench(args: &BenchArgs) -> irs_uav::Result<ExitCode> {
    use irs_uav::bench::{self, BenchOptions, GpuChoice};
    if args.solve {
        return run_bench_solves(args);
    }
    let mut options = if args.quick {
        BenchOptions::quick()
    } else if args.full {
        BenchOptions::full()
    } else {
        BenchOptions::default()
    };
    options.gpu = match args.backend {
        BackendArg::Cpu => GpuChoice::None,
        BackendArg::Gpu => GpuChoice::Any,
        BackendArg::Auto => GpuChoice::Hardware,
    };
    if let Some(e) = &args.elements {
        options.elements = e.clone();
    }
    if let Some(n) = &args.slots {
        options.slots = n.clone();
    }
    if let Some(i) = args.iterations {
        options.iterations = i;
    }
    if let Some(cap) = args.max_element_slots {
        options.max_element_slots = cap;
    }
    if let Some(cap) = args.cpu_max_element_slots {
        options.cpu_max_element_slots = cap;
    }
    options.phase_kernel = args.phase_kernel.map(PhaseKernelArg::kernel);
    let cells = options
        .slots
        .iter()
        .flat_map(|&n| {
            options
                .elements
                .iter()
                .map(move |&m| (m as u64).saturating_mul(n as u64))
        })
        .filter(|&work| work <= options.max_element_slots)
        .count() as u64
        * 2;
    // A bar on a terminal (the cell running, its position, the time left), lines otherwise.
    let bar = std::io::IsTerminal::is_terminal(&std::io::stderr()).then(|| {
        let bar = indicatif::ProgressBar::new(cells);
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "bench [{bar:30}] {pos}/{len} eta {eta} {wide_msg}",
            )
            .expect("a valid template")
            .progress_chars("=> "),
        );
        bar
    });
    let mut started = 0;
    let report = bench::run(&options, |cell| match &bar {
        Some(bar) => {
            bar.set_position(started);
            bar.set_message(cell.to_string());
            started += 1;
        }
        None => eprintln!("bench: {cell}"),
    });
    if let Some(bar) = &bar {
        bar.finish_and_clear();
    }
    let report = report?;
    print_json_or_table(args.json, &report, || bench::table(&report));
    Ok(ExitCode::SUCCESS)
}

fn run_reproduce(args: &ReproduceArgs) -> irs_uav::Result<ExitCode> {
    use irs_uav::reproduce::{self, Figure, RunOptions};
    let figures = match &args.only {
        Some(name) => vec![Figure::parse(name)?],
        None => Figure::ALL.to_vec(),
    };
    check_writable(&args.out)?;
    let kernels = backend::create(args.backend.kind())?;
    eprintln!("backend: {}", kernels.name());
    let started = std::time::Instant::now();
    let options = RunOptions {
        out: args.out.clone(),
        resume: args.resume,
        progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
        stop_after: None,
    };
    let (results, failed) = reproduce::reproduce(&figures, kernels.as_ref(), &options)?;
    let points: usize = results.values().map(Vec::len).sum();
    println!(
        "{points} points in {:.1} s, {failed} failed; report: {}",
        started.elapsed().as_secs_f64(),
        args.out.join("REPORT.md").display()
    );
    Ok(if failed > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

fn run_sweep(args: &SweepArgs) -> irs_uav::Result<ExitCode> {
    use irs_uav::study::{self, Study, StudyOptions};
    let study = Study::load(&args.study)?;
    check_writable(&args.out)?;
    let kernels = backend::create(args.backend.kind())?;
    let units = study.units().len();
    let share = args.shard.map_or(String::new(), |s| format!(", shard {s}"));
    let drops = match study.drops.len() {
        0 => "the scenario's devices".to_string(),
        n => format!("{n} drops"),
    };
    eprintln!(
        "study {} ({}): {} points x {} designs x {drops} = {units} solves{share}; backend: {}",
        study.name,
        study.hash,
        study.points.len(),
        study.designs.len(),
        kernels.name()
    );
    let started = std::time::Instant::now();
    let options = StudyOptions {
        out: args.out.clone(),
        resume: args.resume,
        progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
        log_lines: true,
        stop_after: None,
        shard: args.shard,
    };
    let (results, _) = study::run(&study, kernels.as_ref(), &options)?;
    let failed = results.failed();
    let csv = match args.shard {
        Some(s) => format!("sweep-{}.csv", s.suffix()),
        None => "sweep.csv".into(),
    };
    println!(
        "{} solves in {:.1} s, {failed} failed; wrote {}",
        results.rows.len(),
        started.elapsed().as_secs_f64(),
        args.out.join(csv).display()
    );
    Ok(if failed > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

fn run_merge(args: &MergeArgs) -> irs_uav::Result<ExitCode> {
    check_writable(&args.out)?;
    let (merged, _) = irs_uav::study::merge(&args.dirs, &args.out)?;
    println!(
        "merged {} shards: {} solves, {} failed; wrote {}",
        args.dirs.len(),
        merged.rows.len(),
        merged.failed(),
        args.out.join("sweep.csv").display()
    );
    Ok(ExitCode::SUCCESS)
}

fn main() -> ExitCode {
    // SAFETY: first thing in `main`, before any other thread exists.
    unsafe { backend::gpu::quiet_vulkan_loader() };
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Solve(args) => run_solve(args),
        Command::Scenario(args) if args.fields => {
            print!("{}", irs_uav::scenario::rules::fields_markdown());
            Ok(ExitCode::SUCCESS)
        }
        Command::Scenario(args) => load(&args.scenario, &args.set).map(|s| {
            print!("{}", s.to_toml_string());
            ExitCode::SUCCESS
        }),
        Command::Evaluate(args) => run_evaluate(args),
        Command::Check(args) => run_check(args),
        Command::Devices(args) => run_devices(args),
        Command::Bench(args) => run_bench(args),
        Command::Convergence(args) => run_convergence(args).map(|()| ExitCode::SUCCESS),
        Command::Reproduce(args) => run_reproduce(args),
        Command::Sweep(args) => run_sweep(args),
        Command::Merge(args) => run_merge(args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(if e.is_invalid_input() { 2 } else { 1 })
        }
    }
}
