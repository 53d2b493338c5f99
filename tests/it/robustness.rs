//! No panic and no silent wrong answer, on any input: each reproducer of a past defect gives
//! a clear error or a correct result, and a fuzz test drives random scenario files and
//! `--set` values through the parser and a short solve.
//!
//! The fuzz test's oracle is independent of the solver's own feasibility check: it
//! recomputes speeds, powers, budgets and endpoints from the design and the scenario.

use std::process::Command;

use irs_uav::backend::cpu::CpuKernels;
use irs_uav::scenario::RULES;
use irs_uav::{Error, Scenario, SolveOptions};
use proptest::prelude::*;

fn irs_uav() -> Command {
    Command::new(env!("CARGO_BIN_EXE_irs-uav"))
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("irs-uav-robust-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Runs the binary; returns (exit code, stderr).
fn run(args: &[&str]) -> (Option<i32>, String) {
    let out = irs_uav().args(args).output().expect("the binary runs");
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(!stderr.contains("panicked"), "{args:?} panicked:\n{stderr}");
    (out.status.code(), stderr)
}

/// Arguments, the exit code they must give and a text the error must contain.
type BadInput<'a> = (Vec<&'a str>, i32, &'a str);

/// Every reproducer of the robustness report (`file` is an existing non-scenario file).
fn bad_inputs(file: &str) -> Vec<BadInput<'_>> {
    vec![
        // Non-finite models (were: index out of bounds in the metrics).
        (vec!["solve", "--set", "noise_dbm=1e308"], 2, "noise_dbm"),
        (vec!["solve", "--set", "noise_dbm=3112"], 2, "noise_dbm"),
        (vec!["solve", "--set", "ref_gain_db=800"], 2, "ref_gain_db"),
        (
            vec!["solve", "--set", "wavelength_m=1e-310"],
            2,
            "wavelength_m",
        ),
        (
            vec!["solve", "--set", "irs_spacing_m=1e308"],
            2,
            "irs_spacing_m",
        ),
        (
            vec!["solve", "--set", "start=[1e308, 0, 100]"],
            2,
            "start.x",
        ),
        (
            vec!["solve", "--set", "jammer_position=[0, -1e308, 0]"],
            2,
            "jammer_position.y",
        ),
        // The IRS channel model: a name from the list, and in the exact model no element
        // the UAV or a device could touch.
        (
            vec!["solve", "--set", "irs_channel=sideways"],
            2,
            "`irs_channel` = sideways: allowed far-field or near-field",
        ),
        (
            vec![
                "solve",
                "--set",
                "irs_channel=near-field",
                "--set",
                "irs_position=[205, 100, 150]",
                "--set",
                "irs_elements_z=1000",
            ],
            2,
            "irs_elements_z",
        ),
        (
            vec![
                "solve",
                "--set",
                "irs_channel=near-field",
                "--set",
                "device_positions=[[204, 100, 2.5]]",
            ],
            2,
            "off the IRS's rectangle",
        ),
        // Odd results (were: exit 0 with EE = 0, null in solution.json, a too-fast hover).
        (
            vec!["solve", "--set", "max_power_dbm=639"],
            2,
            "max_power_dbm",
        ),
        (
            vec!["solve", "--set", "bandwidth_hz=1e308"],
            2,
            "bandwidth_hz",
        ),
        (
            vec!["solve", "--set", "propulsion.blade_profile_w=1e308"],
            2,
            "blade_profile_w",
        ),
        (
            vec![
                "solve",
                "--set",
                "max_speed_mps=1e-300",
                "--set",
                "end=[0, 0, 100]",
            ],
            2,
            "max_speed_mps",
        ),
        (
            vec!["solve", "--set", "avg_power_dbm=30"],
            2,
            "avg_power_dbm",
        ),
        (
            vec!["solve", "--set", "slot_s=0.5\nflight_time_s=1"],
            2,
            "slot_s",
        ),
        (
            vec!["solve", "--set", "slot_s=0.5 flight_time_s=1"],
            2,
            "slot_s",
        ),
        // Contradictory flags, or a flag the scenario contradicts; validation after them.
        (
            vec![
                "solve",
                "--set",
                "irs_elements_x=0",
                "--baseline",
                "random-phases",
            ],
            2,
            "`baseline`",
        ),
        (
            vec!["solve", "--no-irs", "--baseline", "random-phases"],
            2,
            "`baseline`",
        ),
        // Sizes (were: capacity overflow, a 103 GB allocation).
        (
            vec!["bench", "--elements", "9223372036854775808", "--slots", "2"],
            2,
            "--elements",
        ),
        (
            vec!["bench", "--elements", "4294967296", "--slots", "4294967296"],
            2,
            "--elements",
        ),
        (
            vec!["bench", "--elements", "16", "--slots", "0"],
            2,
            "--slots",
        ),
        // Unclear messages.
        (
            vec!["solve", "--max-iterations", "-1"],
            2,
            "invalid value '-1'",
        ),
        (vec!["solve", "--scenario", "/tmp"], 2, "not a directory"),
        (
            vec!["solve", "--scenario", "no-such-scenario"],
            2,
            "no file no-such-scenario exists",
        ),
        (vec!["solve", "--scenario", file], 2, "cannot read scenario"),
        // An unwritable output directory is refused before the solve.
        (
            vec!["solve", "--out", "/proc/irs-uav-cannot-write"],
            2,
            "`out`",
        ),
    ]
}

#[test]
fn every_reported_bad_input_gets_a_clear_error() {
    let out = temp_dir("bad");
    let out = out.to_str().unwrap();
    let file = temp_dir("file");
    std::fs::write(&file, "not a scenario").unwrap();
    for (args, code, needle) in bad_inputs(file.to_str().unwrap()) {
        let mut full = args.clone();
        if args[0] == "solve" && !args.contains(&"--out") {
            full.extend(["--out", out]);
        }
        let (got, stderr) = run(&full);
        assert_eq!(got, Some(code), "{args:?}: {stderr}");
        assert!(
            stderr.contains(needle),
            "{args:?} should name {needle}: {stderr}"
        );
    }
}

#[test]
fn an_existing_file_as_output_directory_fails_before_solving() {
    let file = temp_dir("out-file");
    std::fs::write(&file, "").unwrap();
    let (code, stderr) = run(&["solve", "--out", file.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("`out`"), "{stderr}");
    // Nothing was solved: no iteration line, no solver output.
    assert!(!stderr.contains("iteration"), "{stderr}");
}

#[test]
fn bogus_wgpu_backend_names_the_variable() {
    let out = irs_uav()
        .args(["solve", "--backend", "gpu", "--out"])
        .arg(temp_dir("bogus"))
        .env("WGPU_BACKEND", "bogus")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("WGPU_BACKEND=bogus names no wgpu backend"),
        "{stderr}"
    );
    assert!(!stderr.contains("install a Vulkan driver"), "{stderr}");
}

/// `--no-irs` applies before validation: a jammer on the IRS is fine without one.
#[test]
fn no_irs_is_applied_before_validation() {
    let dir = temp_dir("no-irs");
    let (code, stderr) = run(&[
        "solve",
        "--set",
        "jammer_position=[205, 100, 3]",
        "--no-irs",
        "--max-iterations",
        "2",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(0), "{stderr}");
    let (code, _) = run(&["scenario", "--set", "jammer_position=[205, 100, 3]"]);
    assert_eq!(code, Some(2), "with the IRS the same scenario is refused");
}

/// A hover at the smallest allowed speed: exit 0 and every step within the limit.
#[test]
fn a_slow_hover_stays_within_its_speed() {
    let s = Scenario::preset("paper-a")
        .unwrap()
        .with_overrides(&["max_speed_mps=0.01", "end=[0, 0, 100]"])
        .unwrap();
    let options = SolveOptions {
        max_iterations: 3,
        ..SolveOptions::default()
    };
    let solution = irs_uav::solve(&s, &CpuKernels::new(), &options).unwrap();
    assert_feasible(&s, &solution);
}

// ---- the independent oracle ----------------------------------------------------------------

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Feasible and finite, recomputed from scratch. Tolerances: 1e-6 relative, the slack of
/// the interior-point solver's constraints (about 1e-8) with a wide margin.
fn assert_feasible(s: &Scenario, solution: &irs_uav::Solution) {
    let d = &solution.design;
    let n = (s.flight_time_s / s.slot_s).round() as usize;
    let k = s.device_positions.len();
    assert_eq!(d.trajectory.len(), n + 1);
    assert_eq!(d.schedule.len(), n);
    let reach = (n as f64 * s.max_speed_mps * s.slot_s).max(1.0);
    assert!(dist(&d.trajectory[0], &s.start) <= 1e-6 * reach, "start");
    assert!(dist(&d.trajectory[n], &s.end) <= 1e-6 * reach, "end");
    for w in d.trajectory.windows(2) {
        let v = dist(&w[0], &w[1]) / s.slot_s;
        assert!(
            v <= s.max_speed_mps * (1.0 + 1e-6),
            "speed {v} > {}",
            s.max_speed_mps
        );
        assert!((w[1][2] - s.altitude_m).abs() <= 1e-6 * reach, "altitude");
    }
    let p_max = 10f64.powf((s.max_power_dbm - 30.0) / 10.0);
    let p_avg = 10f64.powf((s.avg_power_dbm - 30.0) / 10.0);
    for (dev, row) in d.power_w.iter().enumerate() {
        assert!(dev < k);
        for (slot, &p) in row.iter().enumerate() {
            assert!(
                p.is_finite() && p >= 0.0 && p <= p_max * (1.0 + 1e-6),
                "power {p}"
            );
            if d.schedule[slot] != dev {
                assert_eq!(p, 0.0, "power of an unscheduled device");
            }
        }
        let spent: f64 = row.iter().sum();
        assert!(spent <= n as f64 * p_avg * (1.0 + 1e-6), "budget");
    }
    assert!(d.schedule.iter().all(|&dev| dev < k));
    assert!(d.irs_phases_rad.iter().flatten().all(|t| t.is_finite()));
    let m = &solution.metrics;
    for v in [
        m.energy_efficiency_bits_per_j,
        m.throughput_bits,
        m.energy_j,
    ] {
        assert!(v.is_finite() && v >= 0.0, "metric {v}");
    }
    let json = irs_uav::output::solution_json(solution);
    if let Some(path) = irs_uav::output::first_null(&json) {
        panic!("solution.json holds null at {path}: {json}");
    }
}

// ---- the fuzz test ---------------------------------------------------------------------------

/// A value for a number field: mostly inside its range, often at or just past its edges,
/// sometimes wild (huge, tiny, negative, non-finite).
fn number(min: f64, max: f64) -> impl Strategy<Value = f64> {
    let inside = if min > 0.0 {
        (min.ln()..=max.ln()).prop_map(f64::exp).boxed()
    } else {
        (min..=max).boxed()
    };
    prop_oneof![
        6 => inside,
        1 => Just(min),
        1 => Just(max),
        1 => Just(min - 1e-3 * min.abs().max(1.0)),
        1 => Just(max * (1.0 + 1e-3) + 1e-3),
        1 => prop_oneof![
            Just(0.0),
            Just(-0.0),
            Just(-1.0),
            Just(1e308),
            Just(-1e308),
            Just(1e-310),
            Just(f64::INFINITY),
            Just(f64::NAN),
        ],
    ]
}

/// TOML text for a float, as a user might write it (`nan` and `inf` are TOML).
fn toml_number(v: f64) -> String {
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        format!("{v:?}")
    }
}

/// One `--set key=value`: a rule's key with a fuzzed value, or something malformed.
fn override_item() -> impl Strategy<Value = String> {
    let rules: Vec<usize> = (0..RULES.len()).collect();
    prop_oneof![
        8 => (proptest::sample::select(rules), any::<u64>()).prop_flat_map(|(i, _)| {
            let r = &RULES[i];
            number(r.min, r.max).prop_map(move |v| {
                use irs_uav::scenario::rules::Field;
                let text = match r.field {
                    Field::Number(_) | Field::OptionalNumber(_) | Field::OptionalNumbers(_) => {
                        toml_number(v)
                    }
                    Field::Count(_) | Field::OptionalCount(_) => {
                        format!("{}", v.round() as i64)
                    }
                    Field::Point(_) | Field::OptionalPoint(_) => {
                        format!("[{}, 0.0, {}]", toml_number(v), toml_number(v.abs()))
                    }
                    Field::Points(_) => format!("[[{}, 1.0, 0.0]]", toml_number(v)),
                    // Two jammers, the fuzzed value in the first; with the shorthand of the
                    // base scenario present this is refused ("not both"), never a panic.
                    Field::ListPoints(_) => format!(
                        "[{{ position = [{}, 1.0, 0.0], power_dbm = 20.0 }}, \
                         {{ position = [5.0, 5.0, 0.0], power_dbm = 20.0 }}]",
                        toml_number(v)
                    ),
                    Field::ListNumbers(_) => format!(
                        "[{{ position = [3.0, 1.0, 0.0], power_dbm = {} }}, \
                         {{ position = [5.0, 5.0, 0.0], power_dbm = 20.0 }}]",
                        toml_number(v)
                    ),
                };
                match r.field {
                    Field::ListPoints(_) | Field::ListNumbers(_) => format!("jammers={text}"),
                    _ => format!("{}={text}", r.key),
                }
            })
        }),
        // The active IRS, so that the fuzzed active keys of other items reach its solve.
        1 => Just("irs_mode=\"active\"".to_string()),
        1 => prop_oneof![
            Just("slot_s".to_string()),
            Just("=3".to_string()),
            Just("nope=1".to_string()),
            Just("propulsion=1".to_string()),
            Just("slot_s=[1, 2]".to_string()),
            Just("irs_elements_x=-1".to_string()),
            Just("irs_elements_x=1.5".to_string()),
            Just("device_positions=[]".to_string()),
            Just("slot_s=0.5\nnoise_dbm=1".to_string()),
            Just("start=\"here\"".to_string()),
        ],
    ]
}

/// A scenario small enough to solve quickly: N ≤ 40, M ≤ 64, K ≤ 4, then fuzzed overrides.
fn small_scenario() -> impl Strategy<Value = (Scenario, Vec<String>)> {
    (
        1usize..=40,
        0u32..=8,
        0u32..=8,
        1usize..=4,
        prop::collection::vec(override_item(), 0..4),
        any::<bool>(),
    )
        .prop_map(|(n, mx, mz, k, overrides, setup_b)| {
            let mut s = Scenario::preset(if setup_b { "paper-b" } else { "paper-a" }).unwrap();
            s.slot_s = s.flight_time_s / n as f64;
            s.irs_elements_x = mx;
            s.irs_elements_z = mz;
            s.device_positions.truncate(k);
            (s, overrides)
        })
}

/// The solver failures (exit 1) seen, by the start of their message.
static FAILURES: std::sync::Mutex<std::collections::BTreeMap<String, usize>> =
    std::sync::Mutex::new(std::collections::BTreeMap::new());

fn note_failure(message: &str) {
    let kind: String = message.chars().take(70).collect();
    *FAILURES.lock().unwrap().entry(kind).or_default() += 1;
}

/// Scenarios solved (not only validated) by [`exit_status`].
static SOLVED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// What the CLI would answer: 0 (solved), 1 (solver failure) or 2 (input refused); a
/// panic fails the test. Sizes too big for a quick test are validated but not solved.
fn exit_status(base: &Scenario, overrides: &[String]) -> i32 {
    let scenario = match base.with_overrides(overrides) {
        Ok(s) => s,
        Err(e) => return if e.is_invalid_input() { 2 } else { 1 },
    };
    let n = scenario.slots();
    let work = n * (scenario.elements() + 1) * scenario.devices();
    if n > 40 || work > 40 * 65 * 4 {
        return 0;
    }
    let options = SolveOptions {
        max_iterations: 2,
        ..SolveOptions::default()
    };
    match irs_uav::solve(&scenario, &CpuKernels::new(), &options) {
        Ok(solution) => {
            assert_feasible(&scenario, &solution);
            if let irs_uav::solve::Status::Failed { source, .. } = &solution.status {
                note_failure(&source.to_string());
                1
            } else {
                SOLVED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                0
            }
        }
        Err(e @ Error::Infeasible { .. }) => panic!("an infeasible design was produced: {e}"),
        Err(e) => {
            if e.is_invalid_input() {
                2
            } else {
                note_failure(&e.to_string());
                1
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 150, ..ProptestConfig::default() })]

    /// Random scenarios and overrides through the parser and a two-iteration solve: the
    /// answer is always 0, 1 or 2, and every solved design is feasible and finite.
    #[test]
    fn fuzzed_scenarios_never_panic_and_solve_feasibly((base, overrides) in small_scenario()) {
        let code = exit_status(&base, &overrides);
        prop_assert!((0..=2).contains(&code));
    }

    /// Random TOML files: whatever the text, parsing and validating give a value or an
    /// error, never a panic.
    #[test]
    fn fuzzed_files_never_panic(text in file_text()) {
        let _ = Scenario::from_toml_str(&text);
    }
}

/// The preset's TOML with some values replaced by fuzzed text, lines dropped or repeated.
fn file_text() -> impl Strategy<Value = String> {
    let lines: Vec<String> = Scenario::preset("paper-a")
        .unwrap()
        .to_toml_string()
        .lines()
        .map(str::to_string)
        .collect();
    let count = lines.len();
    (
        prop::collection::vec((0..count, number(-1e3, 1e3)), 0..6),
        prop::collection::vec(0..count, 0..2),
    )
        .prop_map(move |(changes, dropped)| {
            let mut out = lines.clone();
            for (i, v) in changes {
                if let Some((key, _)) = out[i].split_once(" = ") {
                    out[i] = format!("{key} = {}", toml_number(v));
                }
            }
            for i in dropped {
                out[i].clear();
            }
            out.join("\n")
        })
}

/// The long variant: `cargo test --release --test robustness -- --ignored` runs 10 000
/// generated scenarios (about 2 minutes on 2 cores); IRS_UAV_FUZZ_CASES and
/// IRS_UAV_FUZZ_SEED (default 1) change how many and which.
#[test]
#[ignore = "long: 10 000 generated scenarios"]
fn ten_thousand_fuzzed_scenarios() {
    use proptest::test_runner::{Config, TestRunner};
    let cases = std::env::var("IRS_UAV_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10_000);
    let seed: u64 = std::env::var("IRS_UAV_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1);
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    let config = Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    };
    let rng = proptest::test_runner::TestRng::from_seed(
        proptest::test_runner::RngAlgorithm::ChaCha,
        &key,
    );
    let mut runner = TestRunner::new_with_rng(config, rng);
    let counts: [std::sync::atomic::AtomicUsize; 3] = Default::default();
    runner
        .run(&small_scenario(), |(base, overrides)| {
            let code = exit_status(&base, &overrides);
            counts[code as usize].fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            Ok(())
        })
        .unwrap();
    let counts = counts.map(|c| c.into_inner());
    eprintln!(
        "{cases} scenarios: {} exit 0 ({} of them solved, the rest valid but too large to \
         solve here), {} exit 1, {} exit 2 (refused)",
        counts[0],
        SOLVED.load(std::sync::atomic::Ordering::Relaxed),
        counts[1],
        counts[2]
    );
    for (kind, count) in FAILURES.lock().unwrap().iter() {
        eprintln!("  exit 1, {count}×: {kind}");
    }
}

/// CPU kernels that start returning NaN ratios after `healthy` phase calls: a stand-in for
/// any block meeting a number f64 cannot hold.
struct Faulty {
    healthy: usize,
    calls: std::sync::atomic::AtomicUsize,
}

impl irs_uav::Kernels for Faulty {
    fn name(&self) -> String {
        "faulty".into()
    }

    fn channel_gains(
        &self,
        links: &irs_uav::model::Links,
        positions: &[[f64; 3]],
        phases: &[Vec<f64>],
    ) -> irs_uav::Result<irs_uav::model::Gains> {
        CpuKernels::new().channel_gains(links, positions, phases)
    }

    fn phase_mm(
        &self,
        links: &irs_uav::model::Links,
        tasks: &[irs_uav::backend::PhaseTask],
        settings: &irs_uav::backend::PhaseSettings,
    ) -> irs_uav::Result<Vec<irs_uav::backend::PhaseOutcome>> {
        let mut out = CpuKernels::new().phase_mm(links, tasks, settings)?;
        let call = self
            .calls
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        if call >= self.healthy {
            out.iter_mut().for_each(|o| o.ratio = f64::NAN);
        }
        Ok(out)
    }

    fn phase_mm_from_better(
        &self,
        links: &irs_uav::model::Links,
        tasks: &[irs_uav::backend::PhaseTask],
        settings: &irs_uav::backend::PhaseSettings,
    ) -> irs_uav::Result<Vec<irs_uav::backend::PhaseOutcome>> {
        irs_uav::backend::cpu::phase::phase_mm_from_host_better(self, links, tasks, settings)
    }

    fn channels(
        &self,
        links: &irs_uav::model::Links,
        positions: &[[f64; 3]],
        phases: &[Vec<f64>],
    ) -> irs_uav::Result<Vec<Vec<num_complex::Complex64>>> {
        CpuKernels::new().channels(links, positions, phases)
    }

    fn weighted_cascades(
        &self,
        links: &irs_uav::model::Links,
        positions: &[[f64; 3]],
        weights: &[Vec<num_complex::Complex64>],
    ) -> irs_uav::Result<Vec<Vec<num_complex::Complex64>>> {
        CpuKernels::new().weighted_cascades(links, positions, weights)
    }

    fn profile(&self) -> irs_uav::backend::Profile {
        CpuKernels::new().profile()
    }
}

/// A non-finite number in the first schedule is an input error (nothing to report); later,
/// it ends the solve as failed with the best feasible design found so far, never a panic.
#[test]
fn non_finite_candidates_give_an_error_or_the_best_design() {
    let s = Scenario::preset("paper-a").unwrap();
    let options = SolveOptions::default();
    let first = Faulty {
        healthy: 0,
        calls: Default::default(),
    };
    match irs_uav::solve(&s, &first, &options) {
        Err(e @ Error::NotFinite { .. }) => assert!(e.is_invalid_input(), "{e}"),
        other => panic!("expected NotFinite, got {other:?}"),
    }
    let later = Faulty {
        healthy: 3,
        calls: Default::default(),
    };
    let solution = irs_uav::solve(&s, &later, &options).unwrap();
    match &solution.status {
        irs_uav::solve::Status::Failed { block, source } => {
            assert!(
                matches!(**source, irs_uav::Error::NotFinite { .. }),
                "{block}: {source}"
            );
            assert!(source.to_string().contains("not finite"), "{source}");
        }
        other => panic!("expected a failed status, got {other:?}"),
    }
    assert!(
        solution.history.len() >= 2,
        "the first iterations were kept"
    );
    assert_feasible(&s, &solution);
}
