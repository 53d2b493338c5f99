//! The `irs-uav` command line: it maps arguments ([`cli`]) to library calls and prints what
//! they return. Only this file decides exit codes, the same in every command: 0 success, 2
//! invalid input (a file, flag or field refused, with the message naming it), 1 a failure
//! after valid input (a solve that failed after writing its best feasible solution, failed
//! solves of a sweep or of reproduce, an I/O or GPU error) or a tripped gate (`check
//! --fail-above`). `check` exits 1 for its gate alone: a design it cannot check gives 2,
//! whatever the cause, so that a CI gate never reads a broken file as a found move.

mod cli;

use std::ops::ControlFlow;
use std::path::Path;
use std::process::ExitCode;

use clap::Parser;

use cli::*;
use irs_uav::backend::{self, BackendKind, Kernels, PhaseSettings};
use irs_uav::output::files::{ensure_writable, write_all};
use irs_uav::output::summary::{summary, with_sets};
use irs_uav::solve::{IterationRecord, Status};
use irs_uav::{Scenario, SolveOptions};

/// Writes `text` to stdout. A closed stdout (`| head -1`, `| true`) ends the program quietly
/// with success, as ripgrep does; every command writes its files before it prints.
fn emit(text: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            std::process::exit(0);
        }
        eprintln!("error: writing to stdout: {e}");
        std::process::exit(1);
    }
}

/// `println!` through [`emit`].
macro_rules! say {
    ($($arg:tt)*) => { emit(&format!("{}\n", format_args!($($arg)*))) };
}

/// `value` as pretty JSON with `--json`, else the Markdown `table`.
fn print_json_or_table<T: serde::Serialize>(json: bool, value: &T, table: impl FnOnce() -> String) {
    if json {
        say!(
            "{}",
            serde_json::to_string_pretty(value).expect("the results serialize")
        );
    } else {
        emit(&table());
    }
}

/// Whether progress goes to a terminal (bars and per-iteration lines only there).
fn on_terminal() -> bool {
    std::io::IsTerminal::is_terminal(&std::io::stderr())
}

/// Progress of a solve on a terminal: one line per alternating iteration.
fn print_iteration(r: &IterationRecord) {
    eprintln!(
        "iteration {:>3}: EE {:.4} kbit/J, kept {}",
        r.iteration,
        r.energy_efficiency_bits_per_j / 1e3,
        r.accepted
            .iter()
            .map(|b| b.name())
            .collect::<Vec<_>>()
            .join(", ")
    );
}

fn run_convergence(args: &ConvergenceArgs) -> irs_uav::Result<ExitCode> {
    use irs_uav::bench::convergence;
    let gpu = backend::compared_gpu(args.backend, args.phase_kernel)?
        .map(std::sync::Arc::<dyn Kernels>::from);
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
    Ok(ExitCode::SUCCESS)
}

/// The scenario `--scenario` names (relative to the working directory) with the `--set`
/// overrides applied, not yet validated.
fn load(spec: &str, overrides: &[String]) -> irs_uav::Result<Scenario> {
    Scenario::load(spec, Path::new(""))?.apply_overrides(overrides)
}

fn run_solve(args: &SolveArgs) -> irs_uav::Result<ExitCode> {
    let mut scenario = load(&args.source.scenario, &args.source.set)?;
    if args.no_irs {
        scenario = scenario.without_irs();
    }
    let options = SolveOptions {
        tolerance: args.tolerance,
        max_iterations: args.max_iterations,
        baseline: args.baseline.with_seed(args.seed),
        phase: PhaseSettings {
            method: args.phase_method,
            ..Default::default()
        },
        check_memory: !args.no_memory_check,
        ..SolveOptions::default()
    };
    // `solve` validates both again; here they are refused before the output directory is
    // created or a GPU is opened.
    scenario.validate()?;
    options.validate(&scenario)?;
    ensure_writable(&args.out)?;
    let kernels = backend::create(args.backend)?;
    let progress: irs_uav::solve::Progress = if on_terminal() {
        Box::new(|r| {
            print_iteration(r);
            ControlFlow::Continue(())
        })
    } else {
        Box::new(|_| ControlFlow::Continue(()))
    };
    let solution =
        irs_uav::solve::solve_with_progress(&scenario, kernels.as_ref(), &options, progress)?;
    let written = write_all(&args.out, &solution, !args.no_plots)?;
    let mut name = with_sets(args.source.scenario.clone(), &args.source.set);
    if args.no_irs {
        name.push_str(" --no-irs");
    }
    emit(&summary(&name, &solution, &written));
    Ok(match solution.status {
        Status::Failed { block, source } => {
            eprintln!(
                "error: solver failed in the {block} block: {source} (best feasible design \
                 written)"
            );
            ExitCode::from(1)
        }
        _ => ExitCode::SUCCESS,
    })
}

fn run_evaluate(args: &EvaluateArgs) -> irs_uav::Result<ExitCode> {
    if let Some(radius) = args.jammer_error_m {
        irs_uav::evaluate::validate_jammer_error(radius, args.samples)?;
    }
    irs_uav::evaluate::ensure_apart(&args.design, &args.out)?;
    let file = irs_uav::evaluate::read_design(&args.design)?;
    let scenario = match &args.scenario {
        Some(spec) => load(spec, &args.set)?,
        None => file.scenario.apply_overrides(&args.set)?,
    };
    ensure_writable(&args.out)?;
    let solution = irs_uav::evaluate::evaluate(&scenario, file.design, file.baseline)?;
    let written = write_all(&args.out, &solution, !args.no_plots)?;
    let name = format!(
        "{} under {}",
        args.design.display(),
        args.scenario.as_deref().unwrap_or("its own scenario")
    );
    // Every file is written before the first line is printed.
    let jammer_error = match args.jammer_error_m {
        Some(radius) => {
            let report = irs_uav::evaluate::jammer_error(
                &scenario,
                &solution.design,
                radius,
                args.samples,
                args.seed,
            )?;
            let paths = report.write(&args.out)?;
            Some((report, paths))
        }
        None => None,
    };
    emit(&summary(&with_sets(name, &args.set), &solution, &written));
    if let Some((report, [csv, json])) = jammer_error {
        say!("jammer error       {}", report.summary());
        say!("                   {}", csv.display());
        say!("                   {}", json.display());
    }
    Ok(ExitCode::SUCCESS)
}

fn run_check(args: &CheckArgs) -> irs_uav::Result<ExitCode> {
    use irs_uav::check;
    let settings = check::CheckSettings {
        steps_m: args.steps_m.clone(),
        ..check::CheckSettings::default()
    };
    settings.validate()?;
    if let Some(limit) = args.fail_above {
        check::validate_gate(limit)?;
    }
    let file = irs_uav::evaluate::read_design(&args.design)?;
    let report = check::check(
        &file.scenario,
        &file.design,
        &backend::cpu::CpuKernels::new(),
        &settings,
    )?;
    print_json_or_table(args.json, &report, || check::markdown(&report));
    Ok(match args.fail_above {
        Some(limit) if report.trips(limit) => {
            match report.best_improvement {
                Some(best) => eprintln!(
                    "a move improves the EE by {:.4} %, above --fail-above {limit}",
                    100.0 * best
                ),
                None => eprintln!(
                    "a move raises the design's EE from 0 by {:.4} kbit/J, above any \
                     --fail-above",
                    report.best_ee_change_bits_per_j / 1e3
                ),
            }
            ExitCode::from(1)
        }
        _ => ExitCode::SUCCESS,
    })
}

fn run_devices(args: &DevicesArgs) -> irs_uav::Result<ExitCode> {
    let adapters = backend::adapters();
    print_json_or_table(args.json, &adapters, || {
        backend::adapters::listing(&adapters)
    });
    Ok(ExitCode::SUCCESS)
}

/// `bench --solve`: full solves on the CPU and, unless `--backend cpu`, the GPU.
fn run_bench_solves(args: &BenchArgs) -> irs_uav::Result<ExitCode> {
    use irs_uav::bench::solves;
    let cpu = backend::cpu::CpuKernels::new();
    let gpu = backend::compared_gpu(args.backend, None)?;
    let mut backends: Vec<&dyn Kernels> = vec![&cpu];
    if let Some(g) = &gpu {
        backends.push(g.as_ref());
    }
    let phase = PhaseSettings {
        method: args.phase_method,
        ..Default::default()
    };
    let elements = args.elements.clone().unwrap_or(solves::ELEMENTS.to_vec());
    let slots = args.slots.clone().unwrap_or(solves::SLOTS.to_vec());
    let progress = &mut |cell: &str| eprintln!("bench --solve: {cell}");
    if args.compare_methods {
        let rows = solves::compare(&backends, &elements, &slots, phase, progress)?;
        print_json_or_table(args.json, &rows, || solves::compare_table(&rows));
        return Ok(ExitCode::SUCCESS);
    }
    let rows = solves::run(&backends, &elements, &slots, phase, progress)?;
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
        BackendKind::Cpu => GpuChoice::None,
        BackendKind::Gpu => GpuChoice::Any,
        BackendKind::Auto => GpuChoice::Hardware,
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
    options.phase_kernel = args.phase_kernel;
    let cells = options.cells();

    // A bar on a terminal (the cell running, its position, the time left), lines otherwise.
    let bar = on_terminal().then(|| {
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
    ensure_writable(&args.out)?;
    let kernels = backend::create(args.backend)?;
    eprintln!("backend: {}", kernels.name());
    let started = std::time::Instant::now();
    let options = RunOptions {
        out: args.out.clone(),
        resume: args.resume,
        progress: on_terminal(),
        stop_after: None,
    };
    let (results, failed) = reproduce::reproduce(&figures, kernels.as_ref(), &options)?;
    let points: usize = results.values().map(Vec::len).sum();
    say!(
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
    let study = Study::load_shard(&args.study, args.shard)?;
    ensure_writable(&args.out)?;
    let kernels = backend::create(args.backend)?;
    let units = study.unit_count();
    let share = args.shard.map_or(String::new(), |s| format!(", shard {s}"));
    let drops = match study.drop_count() {
        0 => "the scenario's devices".to_string(),
        n => format!("{n} drops"),
    };
    eprintln!(
        "study {} ({}): {} points x {} designs x {drops} = {units} solves{share}; backend: {}",
        study.name,
        study.hash,
        study.point_count(),
        study.designs.len(),
        kernels.name()
    );
    let started = std::time::Instant::now();
    let options = StudyOptions {
        out: args.out.clone(),
        resume: args.resume,
        progress: on_terminal(),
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
    say!(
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
    ensure_writable(&args.out)?;
    let merged = irs_uav::study::merge(&args.dirs, &args.out)?;
    say!(
        "merged {} results files from {} directories: {} solves, {} failed; wrote {}",
        merged.shards,
        args.dirs.len(),
        merged.results.rows.len(),
        merged.results.failed(),
        args.out.join("sweep.csv").display()
    );
    Ok(ExitCode::SUCCESS)
}

fn main() -> ExitCode {
    // SAFETY: first thing in `main`, before any other thread exists.
    #[cfg(feature = "gpu")]
    unsafe {
        backend::gpu::quiet_vulkan_loader()
    };
    let cli = Cli::parse();
    let gate_only = matches!(cli.command, Command::Check(_));
    let result = match &cli.command {
        Command::Solve(args) => run_solve(args),
        Command::Scenario(args) if args.fields => {
            emit(&irs_uav::scenario::rules::fields_markdown());
            Ok(ExitCode::SUCCESS)
        }
        Command::Scenario(args) => load(&args.scenario, &args.set).and_then(|s| {
            s.validate()?;
            emit(&s.to_toml_string());
            Ok(ExitCode::SUCCESS)
        }),
        Command::Evaluate(args) => run_evaluate(args),
        Command::Check(args) => run_check(args),
        Command::Devices(args) => run_devices(args),
        Command::Bench(args) => run_bench(args),
        Command::Convergence(args) => run_convergence(args),
        Command::Reproduce(args) => run_reproduce(args),
        Command::Sweep(args) => run_sweep(args),
        Command::Merge(args) => run_merge(args),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(if e.is_invalid_input() || gate_only {
                2
            } else {
                1
            })
        }
    }
}
