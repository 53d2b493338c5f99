//! The command line's arguments (clap): what each command takes, with its help. A module of
//! the binary only; parsing goes through the library's own `FromStr`, so a name the CLI
//! accepts is the name Python and the study files accept.
//!
//! Flag names follow one scheme on every command: a cap is `--max-<what>`, with the backend
//! it applies to before the noun (`--max-iterations`, `--max-element-slots`,
//! `--max-cpu-element-slots`, `--max-gpu-elements`, `--max-element-updates`); a count of
//! iterations names what iterates (`--phase-iterations`, `--reference-iterations`); every
//! output directory is `--out DIR`, and inputs are named (`--design`, `--scenario`) or
//! positional (a study file, the directories to merge). Earlier names stay as hidden aliases.

use std::path::PathBuf;
use std::str::FromStr;

use clap::builder::{PossibleValuesParser, TypedValueParser};
use clap::{Args, Parser, Subcommand};

use irs_uav::backend::adapters::PhaseKernel;
use irs_uav::backend::{BackendKind, PhaseMethod, PhaseSettings};
use irs_uav::solve::{Baseline, SolveOptions};

/// A parser of one of the library's enums: clap lists `names` in the help and in its
/// errors, and the library's `FromStr` makes the value.
fn choice<T>(names: &'static [&'static str]) -> impl TypedValueParser<Value = T>
where
    T: FromStr<Err = irs_uav::Error> + Clone + Send + Sync + 'static,
{
    PossibleValuesParser::new(names).try_map(|name| name.parse::<T>())
}

#[derive(Parser)]
#[command(
    name = "irs-uav",
    version,
    about = "Energy-efficient IRS-aided UAV data collection under jamming"
)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) command: Command,
}

#[derive(Subcommand)]
pub(crate) enum Command {
    /// Optimize trajectory, IRS phases, powers and schedule; print a summary and write
    /// DIR/solution.json, DIR/trajectory.csv and the pictures (trajectory, slots).
    Solve(SolveArgs),
    /// Recompute the metrics of a given design (a solution.json) exactly, under its own
    /// scenario or another one, without optimizing; write DIR/solution.json and pictures.
    Evaluate(EvaluateArgs),
    /// Check a design (a solution.json) for local optimality: try every single-slot
    /// reassignment, two-slot swap and small waypoint move, and steps of every waypoint along
    /// the EE's exact slope, re-optimizing phases and powers, and report the best improvement
    /// found and a bound on the schedule-and-power block.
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
pub(crate) struct SweepArgs {
    /// The study file (TOML): scenario, set, grid, designs, drops, seed, region, solve.
    #[arg(value_name = "STUDY.toml")]
    pub(crate) study: PathBuf,
    /// Directory for the CSV files, results.json, the plots and .cache/.
    #[arg(long, value_name = "DIR", default_value = "study")]
    pub(crate) out: PathBuf,
    /// Run only share i of n of the solves (1 <= i <= n), the same split on every machine;
    /// writes sweep-shard-<i>-of-<n>.csv and results-shard-<i>-of-<n>.json (shards may share
    /// DIR); `irs-uav merge` combines the shards.
    #[arg(long, value_name = "i/n")]
    pub(crate) shard: Option<irs_uav::study::Shard>,
    /// Keep the solves an earlier, interrupted run of the same study already did.
    #[arg(long)]
    pub(crate) resume: bool,
    /// Compute backend for the data-parallel kernels: cpu (f64 reference kernels, rayon),
    /// gpu (f32 WGSL kernels on the best wgpu adapter, software ones such as lavapipe
    /// included) or auto (a real GPU if there is one, the CPU otherwise).
    #[arg(long, default_value_t = BackendKind::default(),
          value_parser = choice::<BackendKind>(&BackendKind::NAMES))]
    pub(crate) backend: BackendKind,
}

#[derive(Args)]
pub(crate) struct MergeArgs {
    /// The shards' output directories (each with the results-shard-*.json of one or more
    /// shards, or a whole run's results.json).
    #[arg(value_name = "DIR", required = true)]
    pub(crate) dirs: Vec<PathBuf>,
    /// Directory for the merged outputs.
    #[arg(long, value_name = "DIR", default_value = "study")]
    pub(crate) out: PathBuf,
}

#[derive(Args)]
pub(crate) struct ReproduceArgs {
    /// Directory for the figures, their CSV files and REPORT.md.
    #[arg(long, value_name = "DIR", default_value = "results")]
    pub(crate) out: PathBuf,
    /// Run one figure only: fig2 (trajectories and convergence), fig3, fig4, fig5,
    /// nearfield (M up to 2 400 in both IRS models), phasebits (EE against the phase-shifter
    /// resolution), practical (the practical phase-shift model) or robust (robust designs
    /// against jammer-position error).
    #[arg(long, value_name = "FIGURE")]
    pub(crate) only: Option<String>,
    /// Keep the points an earlier, interrupted run already solved.
    #[arg(long)]
    pub(crate) resume: bool,
    /// Compute backend for the data-parallel kernels: cpu (f64 reference kernels, rayon),
    /// gpu (f32 WGSL kernels on the best wgpu adapter, software ones such as lavapipe
    /// included) or auto (a real GPU if there is one, the CPU otherwise).
    #[arg(long, default_value_t = BackendKind::default(),
          value_parser = choice::<BackendKind>(&BackendKind::NAMES))]
    pub(crate) backend: BackendKind,
}

#[derive(Args)]
pub(crate) struct ScenarioSource {
    /// A preset (paper-a: remote jammer, paper-b: local jammer) or a TOML file.
    #[arg(
        long = "scenario",
        value_name = "PRESET|FILE.toml",
        default_value = "paper-a"
    )]
    pub(crate) scenario: String,
    /// Override one scenario field, e.g. --set jammer_power_dbm=35 or
    /// --set propulsion.air_density=1.2 (values are TOML).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub(crate) set: Vec<String>,
}

#[derive(Args)]
pub(crate) struct EvaluateArgs {
    /// The design to evaluate: a solution.json written by `irs-uav solve`.
    #[arg(long, value_name = "FILE")]
    pub(crate) design: PathBuf,
    /// The scenario to evaluate it under (a preset or a TOML file); default: the one stored
    /// in the design file.
    #[arg(long = "scenario", value_name = "PRESET|FILE.toml")]
    pub(crate) scenario: Option<String>,
    /// Override one field of that scenario (as for solve).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub(crate) set: Vec<String>,
    /// Directory for solution.json (design unchanged, metrics, scenario and status
    /// recomputed), trajectory.csv and the pictures.
    #[arg(long, value_name = "DIR", default_value = "evaluated")]
    pub(crate) out: PathBuf,
    /// Do not draw trajectory.png/svg and slots.png/svg.
    #[arg(long)]
    pub(crate) no_plots: bool,
    /// Also score the design with the true jammer drawn uniformly within this many metres of
    /// its assumed position (horizontally): prints the EE's mean, 5th percentile and minimum
    /// and writes DIR/jammer_error.csv (one row per draw) and DIR/jammer_error.json.
    #[arg(long, value_name = "R", allow_negative_numbers = true)]
    pub(crate) jammer_error_m: Option<f64>,
    /// Draws of the jammer position for --jammer-error-m (1 to 1 000 000).
    #[arg(long, default_value_t = 1000)]
    pub(crate) samples: usize,
    /// Seed of the draws.
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
}

#[derive(Args)]
pub(crate) struct CheckArgs {
    /// The design to check: a solution.json written by `irs-uav solve`.
    #[arg(long, value_name = "FILE")]
    pub(crate) design: PathBuf,
    /// Lengths of the waypoint moves, in m (each in eight horizontal directions), from
    /// 1e-6 to 1e4 m.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "0.5,2",
        allow_negative_numbers = true
    )]
    pub(crate) steps_m: Vec<f64>,
    /// Exit with status 1 if a move improves the EE by more than this fraction
    /// (e.g. 0.001 for 0.1 %).
    #[arg(long, value_name = "FRACTION", allow_negative_numbers = true)]
    pub(crate) fail_above: Option<f64>,
    /// Print JSON instead of a table. Its numbers are always finite: for a design of EE 0
    /// the relative ones (improvement, best_improvement, schedule_gap) are left out and
    /// the EE changes in bit/J (ee_change_bits_per_j, best_ee_change_bits_per_j) remain.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args)]
pub(crate) struct ScenarioArgs {
    /// A preset name or a TOML file.
    #[arg(value_name = "PRESET|FILE.toml", default_value = "paper-a")]
    pub(crate) scenario: String,
    /// Override one scenario field (as for solve).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub(crate) set: Vec<String>,
    /// Print every field's unit, allowed range and meaning (Markdown) instead.
    #[arg(long)]
    pub(crate) fields: bool,
}

#[derive(Args)]
pub(crate) struct DevicesArgs {
    /// Print JSON instead of a table.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args)]
pub(crate) struct BenchArgs {
    /// Print JSON instead of a table.
    #[arg(long)]
    pub(crate) json: bool,
    /// Full solves instead of kernels: setup (a) at M = 150 … 38 400 (N = 40) and N = 40 …
    /// 1 000 (M = 150), on the CPU and the GPU (--elements and --slots replace the sizes).
    #[arg(long, conflicts_with_all = ["quick", "full"])]
    pub(crate) solve: bool,
    /// With --solve: each cell with the default phase method (auto), plain MM and the family
    /// search, and whether auto is within 1.2 × the faster one's time and 1e-4 of the better
    /// one's EE.
    #[arg(long, requires = "solve", conflicts_with = "phase_method")]
    pub(crate) compare_methods: bool,
    /// A few seconds: M·N ≤ 2^22, 3 iterations, single measurements.
    #[arg(long, conflicts_with = "full")]
    pub(crate) quick: bool,
    /// The whole matrix, M up to 2^20 with N up to 1 000 (M·N ≤ 2^30): many minutes and
    /// several GB on a CPU adapter. The default stops at M = 16 384 (under a minute).
    #[arg(long)]
    pub(crate) full: bool,
    /// Which GPU to compare with: gpu (the best adapter, software ones included), auto (a
    /// real GPU or none) or cpu (CPU columns only).
    #[arg(long, default_value = "gpu", value_parser = choice::<BackendKind>(&BackendKind::NAMES))]
    pub(crate) backend: BackendKind,
    /// IRS sizes M (default 150,1024,16384; with --full up to 1048576).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub(crate) elements: Option<Vec<usize>>,
    /// Slot counts N (default 40,1000).
    #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
    pub(crate) slots: Option<Vec<usize>>,
    /// MM iterations per slot in the phase benchmark.
    #[arg(
        long = "phase-iterations",
        alias = "iterations",
        allow_negative_numbers = true
    )]
    pub(crate) iterations: Option<u32>,
    /// Skip cells with M·N above this.
    #[arg(long, allow_negative_numbers = true)]
    pub(crate) max_element_slots: Option<u64>,
    /// The phase step of the --solve cells.
    #[arg(long, default_value_t = PhaseSettings::default().method, requires = "solve",
          value_parser = choice::<PhaseMethod>(&PhaseMethod::NAMES))]
    pub(crate) phase_method: PhaseMethod,
    /// Skip the CPU columns of cells with M·N above this.
    #[arg(
        long = "max-cpu-element-slots",
        alias = "cpu-max-element-slots",
        allow_negative_numbers = true
    )]
    pub(crate) cpu_max_element_slots: Option<u64>,
    /// The GPU phase kernel: streaming (storage buffers every iteration, what real GPUs run)
    /// or resident (elements held in private arrays per dispatch, what CPU adapters run);
    /// default: the adapter's own, resident on CPU adapters such as lavapipe.
    #[arg(long, value_parser = choice::<PhaseKernel>(&PhaseKernel::NAMES))]
    pub(crate) phase_kernel: Option<PhaseKernel>,
}

#[derive(Args)]
pub(crate) struct ConvergenceArgs {
    /// IRS sizes M (M_z = 10, or 16 for powers of two).
    #[arg(long, value_delimiter = ',', default_value = "150,600,2400,9600,38400")]
    pub(crate) elements: Vec<usize>,
    /// Presets.
    #[arg(long, value_delimiter = ',', default_value = "paper-a,paper-b")]
    pub(crate) presets: Vec<String>,
    /// Every how many slots of the straight line (1: all 40).
    #[arg(long, default_value_t = 4)]
    pub(crate) stride: usize,
    /// Iterations of each method's reference run.
    #[arg(long, default_value_t = 20000)]
    pub(crate) reference_iterations: u32,
    /// Most element updates (M · iterations) per reference run: larger arrays get fewer
    /// reference iterations.
    #[arg(
        long = "max-element-updates",
        alias = "work-limit",
        default_value_t = 400_000_000
    )]
    pub(crate) work_limit: u64,
    /// gpu: also measure the GPU backend (auto: only a real GPU); cpu: CPU columns only.
    #[arg(long, default_value_t = BackendKind::default(),
          value_parser = choice::<BackendKind>(&BackendKind::NAMES))]
    pub(crate) backend: BackendKind,
    /// Largest M of the GPU columns.
    #[arg(
        long = "max-gpu-elements",
        alias = "gpu-max-elements",
        default_value_t = 9600
    )]
    pub(crate) gpu_max_elements: usize,
    /// The GPU phase kernel (default: the adapter's own; streaming lets lavapipe run large M
    /// without compiling the resident kernel's largest tier, a long compile on a cold cache:
    /// docs/gpu-bench.md, "Tier choice"). The family
    /// search follows it: `iterate_family_resident` beside the resident kernel, the streaming
    /// `iterate_family` otherwise.
    #[arg(long, value_parser = choice::<PhaseKernel>(&PhaseKernel::NAMES))]
    pub(crate) phase_kernel: Option<PhaseKernel>,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub(crate) json: bool,
}

#[derive(Args)]
pub(crate) struct SolveArgs {
    #[command(flatten)]
    pub(crate) source: ScenarioSource,
    /// Solve without the IRS (M = 0), the paper's "w/o IRS" benchmark.
    #[arg(long)]
    pub(crate) no_irs: bool,
    /// Solve a baseline design instead of the full method: none (the full alternating
    /// optimization), straight (straight flight at constant speed) or random-phases (fixed
    /// random IRS phases, drawn from --seed).
    #[arg(long, default_value = "none", value_parser = choice::<Baseline>(&Baseline::NAMES))]
    pub(crate) baseline: Baseline,
    /// Seed of the random phases of --baseline random-phases.
    #[arg(long, default_value_t = Baseline::DEFAULT_SEED, allow_negative_numbers = true)]
    pub(crate) seed: u64,
    /// Compute backend for the data-parallel kernels: cpu (f64 reference kernels, rayon),
    /// gpu (f32 WGSL kernels on the best wgpu adapter, software ones such as lavapipe
    /// included) or auto (a real GPU if there is one, the CPU otherwise).
    #[arg(long, default_value_t = BackendKind::default(),
          value_parser = choice::<BackendKind>(&BackendKind::NAMES))]
    pub(crate) backend: BackendKind,
    /// Directory for solution.json, trajectory.csv and the pictures (trajectory.png/svg,
    /// slots.png/svg).
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub(crate) out: PathBuf,
    /// Do not draw trajectory.png/svg and slots.png/svg.
    #[arg(long)]
    pub(crate) no_plots: bool,
    /// Relative EE change below which the alternation stops.
    #[arg(long, default_value_t = SolveOptions::default().tolerance, allow_negative_numbers = true)]
    pub(crate) tolerance: f64,
    /// Cap on alternating iterations.
    #[arg(long, default_value_t = SolveOptions::default().max_iterations,
          allow_negative_numbers = true)]
    pub(crate) max_iterations: usize,
    /// The phase step: auto (plain MM steps while a slot converges, the family search once
    /// it does not within 24 steps: never the slow one), plain (the paper's MM step),
    /// adaptive (the same closed-form step with an adaptive curvature) or family
    /// (Gauss–Newton over the stationary family: at most tens of iterations at any M).
    #[arg(long, default_value_t = PhaseSettings::default().method,
          value_parser = choice::<PhaseMethod>(&PhaseMethod::NAMES))]
    pub(crate) phase_method: PhaseMethod,
    /// Run even when the solve's memory estimate (about 48 bytes per phase value N·M) is
    /// above the memory available: by default such a solve is refused before it starts.
    #[arg(long)]
    pub(crate) no_memory_check: bool,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Command {
        Cli::try_parse_from(std::iter::once("irs-uav").chain(args.iter().copied()))
            .unwrap_or_else(|e| panic!("{args:?}: {e}"))
            .command
    }

    /// The names flags had before the one naming scheme still parse, to the same fields.
    #[test]
    fn earlier_flag_names_still_parse() {
        for (old, new) in [
            (
                ["bench", "--iterations", "3", "--cpu-max-element-slots", "7"],
                [
                    "bench",
                    "--phase-iterations",
                    "3",
                    "--max-cpu-element-slots",
                    "7",
                ],
            ),
            (
                [
                    "convergence",
                    "--gpu-max-elements",
                    "600",
                    "--work-limit",
                    "9",
                ],
                [
                    "convergence",
                    "--max-gpu-elements",
                    "600",
                    "--max-element-updates",
                    "9",
                ],
            ),
        ] {
            match (parse(&old), parse(&new)) {
                (Command::Bench(a), Command::Bench(b)) => {
                    assert_eq!((a.iterations, a.cpu_max_element_slots), (Some(3), Some(7)));
                    assert_eq!(
                        (a.iterations, a.cpu_max_element_slots),
                        (b.iterations, b.cpu_max_element_slots)
                    );
                }
                (Command::Convergence(a), Command::Convergence(b)) => {
                    assert_eq!((a.gpu_max_elements, a.work_limit), (600, 9));
                    assert_eq!(
                        (a.gpu_max_elements, a.work_limit),
                        (b.gpu_max_elements, b.work_limit)
                    );
                }
                _ => panic!("{old:?} and {new:?} parse to different commands"),
            }
        }
    }

    /// The earlier names are hidden: `--help` shows only the scheme's names.
    #[test]
    fn earlier_flag_names_are_hidden_from_help() {
        use clap::CommandFactory;
        let mut cli = Cli::command();
        for (command, old) in [
            ("bench", "--iterations"),
            ("bench", "--cpu-max-element-slots"),
            ("convergence", "--gpu-max-elements"),
            ("convergence", "--work-limit"),
        ] {
            let help = cli
                .find_subcommand_mut(command)
                .expect("a subcommand")
                .render_long_help()
                .to_string();
            assert!(
                !help.contains(&format!("{old} ")),
                "{command} --help shows {old}"
            );
        }
    }
}
