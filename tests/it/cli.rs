//! The command line as a user runs it: files written, keys present, exit codes.

use std::process::Command;

fn irs_uav() -> Command {
    Command::new(env!("CARGO_BIN_EXE_irs-uav"))
}

/// Runs `cmd` and returns its output, failing the test with its stderr if it did not exit 0.
fn run_ok(cmd: &mut Command) -> std::process::Output {
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("irs-uav-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Solves `preset` (default options, no pictures) into a fresh directory named after
/// `name` and returns its solution.json.
fn solved_design(name: &str, preset: &str) -> std::path::PathBuf {
    let dir = temp_dir(name);
    run_ok(
        irs_uav()
            .args(["solve", "--scenario", preset, "--no-plots", "--out"])
            .arg(&dir),
    );
    dir.join("solution.json")
}

#[test]
fn solve_writes_solution_and_trajectory() {
    let dir = temp_dir("solve");
    let out = run_ok(
        irs_uav()
            .args([
                "solve",
                "--scenario",
                "paper-b",
                "--max-iterations",
                "3",
                "--out",
            ])
            .arg(&dir),
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    for label in [
        "energy efficiency",
        "kbit/J",
        "Mbit",
        "flight length",
        "iterations",
        "wall time",
    ] {
        assert!(stdout.contains(label), "summary lacks {label}: {stdout}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("solution.json")).unwrap()).unwrap();
    let scenario = &json["scenario"];
    for key in [
        "start",
        "end",
        "altitude_m",
        "max_speed_mps",
        "flight_time_s",
        "slot_s",
        "irs_position",
        "irs_elements_x",
        "irs_elements_z",
        "irs_spacing_m",
        "wavelength_m",
        "bandwidth_hz",
        "noise_dbm",
        "ref_gain_db",
        "device_positions",
        "avg_power_dbm",
        "max_power_dbm",
        "jammer_position",
        "jammer_power_dbm",
    ] {
        assert!(!scenario[key].is_null(), "scenario.{key} missing");
    }
    for key in [
        "blade_profile_w",
        "induced_w",
        "tip_speed_mps",
        "induced_velocity_mps",
        "fuselage_drag_ratio",
        "air_density",
        "rotor_solidity",
        "rotor_disc_area_m2",
    ] {
        assert!(
            scenario["propulsion"][key].is_number(),
            "propulsion.{key} missing"
        );
    }
    assert_eq!(json["trajectory"].as_array().unwrap().len(), 41);
    assert_eq!(json["schedule"].as_array().unwrap().len(), 40);
    assert_eq!(json["power_w"].as_array().unwrap().len(), 5);
    assert_eq!(json["power_w"][0].as_array().unwrap().len(), 40);
    assert_eq!(json["irs_phases_rad"].as_array().unwrap().len(), 40);
    assert_eq!(json["irs_phases_rad"][0].as_array().unwrap().len(), 150);
    for key in [
        "energy_efficiency_bits_per_j",
        "throughput_bits",
        "energy_j",
    ] {
        assert!(json["metrics"][key].as_f64().unwrap() > 0.0);
        assert!(json["history"][0][key].is_number());
    }
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "n,x_m,y_m,z_m,speed_mps,device,power_w");
    assert_eq!(lines.len(), 42);
}

#[test]
fn no_irs_solution_has_empty_phase_rows() {
    let dir = temp_dir("noirs");
    run_ok(
        irs_uav()
            .args(["solve", "--no-irs", "--max-iterations", "2", "--out"])
            .arg(&dir),
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("solution.json")).unwrap()).unwrap();
    assert_eq!(json["scenario"]["irs_elements_x"], 0);
    assert!(json["irs_phases_rad"][0].as_array().unwrap().is_empty());
}

#[test]
fn invalid_input_exits_2_with_the_field_named() {
    let dir = temp_dir("invalid");
    for (args, needle) in [
        (vec!["solve", "--set", "slot_s=0"], "slot_s"),
        (
            vec![
                "solve",
                "--set",
                "irs_elements_x=4294967295",
                "--set",
                "irs_elements_z=4294967295",
            ],
            "irs_elements_x",
        ),
        (vec!["solve", "--scenario", "paper-z"], "paper-z"),
        (
            vec!["solve", "--scenario", "/nonexistent/file.toml"],
            "`scenario`",
        ),
        (vec!["solve", "--set", "nope=3"], "nope"),
        (vec!["solve", "--tolerance=-1"], "`tolerance`"),
        (vec!["bench", "--phase-method", "family"], "--solve"),
        (
            vec!["scenario", "paper-a", "--set", "end=[5000, 0, 100]"],
            "end",
        ),
    ] {
        let mut cmd = irs_uav();
        cmd.args(&args);
        if args[0] == "solve" {
            cmd.arg("--out").arg(&dir);
        }
        let out = cmd.output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
    }
}

#[test]
fn scenario_prints_a_preset_that_reads_back() {
    let out = run_ok(irs_uav().args(["scenario", "paper-b", "--set", "jammer_power_dbm=35"]));
    let text = String::from_utf8(out.stdout).unwrap();
    let s = irs_uav::Scenario::from_toml_str(&text).unwrap();
    assert_eq!(s.jammer_power_dbm, Some(35.0));
    assert_eq!(s.jammer_position, Some([210.0, 100.0, 0.0]));
    // and a file written from it solves
    let dir = temp_dir("file");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("b.toml");
    std::fs::write(&path, &text).unwrap();
    run_ok(
        irs_uav()
            .args(["solve", "--max-iterations", "1", "--scenario"])
            .arg(&path)
            .arg("--out")
            .arg(dir.join("out")),
    );
}

#[test]
fn every_command_has_help() {
    for args in [
        vec!["--help"],
        vec!["solve", "--help"],
        vec!["scenario", "--help"],
        vec!["evaluate", "--help"],
        vec!["check", "--help"],
        vec!["convergence", "--help"],
        vec!["reproduce", "--help"],
        vec!["bench", "--help"],
        vec!["devices", "--help"],
    ] {
        let out = irs_uav().args(&args).output().unwrap();
        assert!(out.status.success(), "{args:?}");
        assert!(String::from_utf8_lossy(&out.stdout).contains("Usage"));
    }
}

/// `evaluate` keeps the design, recomputes the metrics exactly, and refuses a design the
/// scenario does not allow.
#[test]
fn evaluate_rescores_a_design_without_changing_it() {
    let design = solved_design("eval-solve", "paper-a");
    let read = |path: &std::path::Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
    };
    let original = read(&design);
    for (set, same_metrics) in [(None, true), (Some("jammer_power_dbm=35"), false)] {
        let dir = temp_dir("eval");
        let mut cmd = irs_uav();
        cmd.args(["evaluate", "--no-plots", "--design"])
            .arg(&design);
        if let Some(set) = set {
            cmd.args(["--set", set]);
        }
        run_ok(cmd.arg("--out").arg(&dir));
        let evaluated = read(&dir.join("solution.json"));
        for key in ["trajectory", "schedule", "power_w", "irs_phases_rad"] {
            assert_eq!(evaluated[key], original[key], "{key} changed");
        }
        assert_eq!(evaluated["status"]["kind"], "evaluated");
        // Same design and scenario, same f64 model: the same metrics to the last bit.
        assert_eq!(
            evaluated["metrics"] == original["metrics"],
            same_metrics,
            "{set:?}"
        );
        // Recomputed from the design with the library's exact model.
        let scenario: irs_uav::Scenario =
            serde_json::from_value(evaluated["scenario"].clone()).unwrap();
        let d: irs_uav::Design = serde_json::from_value(serde_json::json!({
            "trajectory": evaluated["trajectory"],
            "schedule": evaluated["schedule"],
            "power_w": evaluated["power_w"],
            "irs_phases_rad": evaluated["irs_phases_rad"],
        }))
        .unwrap();
        let links = irs_uav::model::Links::new(&scenario);
        let gains = irs_uav::backend::cpu::channel_gain::channel_gains(
            &links,
            &d.trajectory[1..],
            &d.irs_phases_rad,
        );
        let ee = irs_uav::model::metrics::evaluate(&scenario, &links, &d, &gains)
            .metrics
            .energy_efficiency_bits_per_j;
        let reported = evaluated["metrics"]["energy_efficiency_bits_per_j"]
            .as_f64()
            .unwrap();
        assert!((ee - reported).abs() <= 1e-12 * ee, "{ee} vs {reported}");
    }
    // A slower UAV (22.5 m/s still reaches the end) cannot fly this design, which reaches
    // 24 m/s: refused, naming the broken constraint.
    let out = irs_uav()
        .args(["evaluate", "--set", "max_speed_mps=22.5", "--design"])
        .arg(&design)
        .arg("--out")
        .arg(temp_dir("eval-slow"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("max_speed_mps"), "{stderr}");
}

/// Above the inline limit the phases go to irs_phases.npy (float64, N × M, as numpy.load reads
/// it) and solution.json names it; both forms read back to the same design, also through
/// `evaluate`.
#[test]
fn large_phase_arrays_go_to_npy_and_read_back() {
    use irs_uav::output;
    let s = irs_uav::Scenario::preset("paper-a").unwrap();
    let options = irs_uav::SolveOptions {
        max_iterations: 2,
        ..Default::default()
    };
    let solution = irs_uav::solve(&s, &irs_uav::backend::cpu::CpuKernels::new(), &options).unwrap();
    let inline = temp_dir("npy-inline");
    let npy = temp_dir("npy-file");
    // 40 × 150 = 6 000 phase values: inline by default, in the NPY file above a limit of 100.
    let written = output::write_solution(&inline, &solution).unwrap();
    assert_eq!(written.len(), 2);
    let written = output::write_solution_inline_up_to(&npy, &solution, 100).unwrap();
    assert!(
        written.contains(&npy.join(output::PHASES_NPY)),
        "{written:?}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(npy.join("solution.json")).unwrap()).unwrap();
    assert_eq!(json["irs_phases_file"], output::PHASES_NPY);
    assert!(json.get("irs_phases_rad").is_none());
    // The NPY header numpy expects: magic, version, little-endian float64, C order, N × M.
    let bytes = std::fs::read(npy.join(output::PHASES_NPY)).unwrap();
    assert_eq!(&bytes[..6], b"\x93NUMPY");
    let header = String::from_utf8_lossy(&bytes[10..128]);
    assert!(header.contains("'descr': '<f8'"), "{header}");
    assert!(header.contains("'fortran_order': False"), "{header}");
    let compact: String = header.chars().filter(|c| *c != ' ').collect();
    assert!(compact.contains("'shape':(40,150,)"), "{header}");
    let a = irs_uav::evaluate::read_design(&inline.join("solution.json")).unwrap();
    let b = irs_uav::evaluate::read_design(&npy.join("solution.json")).unwrap();
    assert_eq!(a.design, b.design, "the NPY form loses nothing");
    assert_eq!(b.design, solution.design);
    // An inline solve into the same directory removes the stale phases file.
    output::write_solution(&npy, &solution).unwrap();
    assert!(!npy.join(output::PHASES_NPY).exists());
    output::write_solution_inline_up_to(&npy, &solution, 100).unwrap();
    run_ok(
        irs_uav()
            .args(["evaluate", "--no-plots", "--design"])
            .arg(npy.join("solution.json"))
            .arg("--out")
            .arg(temp_dir("npy-eval")),
    );
}

/// `irs-uav convergence` on one small cell: JSON with both methods' counts, and the adaptive
/// step never needs more iterations than plain MM there (paper-b, M = 150: 16 against 49 in
/// the README's table, at 20 000 reference iterations).
#[test]
fn convergence_reports_both_methods() {
    let out = run_ok(irs_uav().args([
        "convergence",
        "--elements",
        "150",
        "--presets",
        "paper-b",
        "--reference-iterations",
        "2000",
        "--json",
    ]));
    let rows: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let row = &rows[0];
    assert_eq!(row["elements"], 150);
    let plain = row["cpu"][0]["iterations"]
        .as_u64()
        .expect("plain converges");
    let adaptive = row["cpu"][1]["iterations"]
        .as_u64()
        .expect("adaptive converges");
    assert!(adaptive <= plain, "adaptive {adaptive} vs plain {plain}");
    assert!(row["gpu"].is_null(), "no GPU columns with --backend cpu");
    // Degenerate counts are clamped, not a panic.
    run_ok(irs_uav().args([
        "convergence",
        "--elements",
        "150",
        "--presets",
        "paper-a",
        "--reference-iterations",
        "0",
        "--stride",
        "0",
        "--max-element-updates",
        "0",
    ]));
}

/// `irs-uav bench --solve` on one cell: a full solve of setup (a) that beats the straight line
/// it starts from, with its time (speed itself is measured, never asserted).
#[test]
fn bench_solve_times_full_solves() {
    let out = run_ok(irs_uav().args([
        "bench",
        "--solve",
        "--backend",
        "cpu",
        "--elements",
        "150",
        "--slots",
        "40",
        "--json",
    ]));
    let rows: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(rows.as_array().unwrap().len(), 1);
    let row = &rows[0];
    assert_eq!(
        (row["elements"].as_u64(), row["slots"].as_u64()),
        (Some(150), Some(40))
    );
    let ee = row["energy_efficiency_bits_per_j"].as_f64().unwrap();
    assert!(ee > row["straight_line_bits_per_j"].as_f64().unwrap());
    assert!(row["seconds"].as_f64().unwrap() > 0.0);
}

/// `check` reads a solution.json, prints the best move of each kind (or JSON with every
/// field), exits 1 under `--fail-above` when a move beats it, and refuses bad steps.
#[test]
fn check_reports_moves_and_honours_fail_above() {
    let design = solved_design("check-solve", "paper-b");
    let out = run_ok(irs_uav().args(["check", "--json", "--design"]).arg(&design));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let kinds: Vec<&str> = json["moves"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["kind"].as_str().unwrap())
        .collect();
    assert_eq!(
        kinds,
        [
            "phases",
            "powers",
            "reassignment",
            "swap",
            "waypoint",
            "slope-step"
        ]
    );
    let best = json["best_improvement"].as_f64().unwrap();
    assert!((0.0..1e-3).contains(&best), "best improvement {best}");
    assert!(json["schedule_gap"].as_f64().unwrap() >= 0.0);
    // A limit below what the check finds fails, one above it passes (paper-b's design has
    // a slope step of about +0.001 %; a negative limit is refused, tests/it/inputs.rs).
    assert!(best > 0.0, "paper-b's check finds a move: {best}");
    for (limit, code) in [(best / 2.0, 1), (1.0, 0)] {
        let out = irs_uav()
            .args(["check", "--fail-above", &limit.to_string(), "--design"])
            .arg(&design)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(code), "limit {limit}");
        let table = String::from_utf8_lossy(&out.stdout);
        assert!(table.contains("swap two slots") && table.contains("schedule-and-power bound"));
    }
    for bad in ["0", "-1", "nan"] {
        let out = irs_uav()
            .args(["check", "--steps-m", bad, "--design"])
            .arg(&design)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "--steps-m {bad}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("`steps_m`"));
    }
    let out = irs_uav()
        .args(["check", "--design", "/nonexistent/solution.json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

/// `evaluate --jammer-error-m` prints the distribution and writes one CSV row per draw and
/// the JSON report; a negative radius is refused with exit 2.
#[test]
fn evaluate_reports_the_jammer_error_distribution() {
    let design = solved_design("jammer-error-solve", "paper-a");
    let dir = temp_dir("jammer-error");
    let out = run_ok(
        irs_uav()
            .args([
                "evaluate",
                "--no-plots",
                "--jammer-error-m",
                "2",
                "--samples",
                "25",
            ])
            .args(["--seed", "4", "--design"])
            .arg(&design)
            .arg("--out")
            .arg(&dir),
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("R = 2 m, 25 draws (seed 4)"), "{stdout}");
    let csv = std::fs::read_to_string(dir.join("jammer_error.csv")).unwrap();
    assert_eq!(csv.lines().count(), 26, "header and one row per draw");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("jammer_error.json")).unwrap())
            .unwrap();
    for key in [
        "mean_bits_per_j",
        "p5_bits_per_j",
        "min_bits_per_j",
        "nominal_bits_per_j",
    ] {
        assert!(json[key].as_f64().unwrap() > 0.0, "{key}");
    }
    let out = irs_uav()
        .args(["evaluate", "--no-plots", "--jammer-error-m=-1", "--design"])
        .arg(&design)
        .arg("--out")
        .arg(temp_dir("jammer-error-bad"))
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A solve whose memory estimate is above what the machine has is refused before it starts:
/// exit 2, the estimate and the way around it named. M = 2^24, N = 256: 2^32 phase values,
/// about 198.5 GiB (not run where that much is available).
#[test]
fn a_solve_too_large_for_the_memory_exits_2() {
    use irs_uav::solve::memory;
    let dir = temp_dir("memory");
    let sets = [
        "irs_elements_x=1048576",
        "irs_elements_z=16",
        "slot_s=0.078125",
    ];
    let scenario = irs_uav::Scenario::preset("paper-a")
        .unwrap()
        .with_overrides(&sets)
        .unwrap();
    let needed = memory::needed_bytes(
        &scenario,
        irs_uav::SolveOptions::default().candidate_phase_budget,
    );
    let available = memory::available_bytes();
    if available.is_none_or(|a| a >= needed) {
        eprintln!("skipped: {available:?} bytes available, {needed} needed");
        return;
    }
    let mut cmd = irs_uav();
    cmd.arg("solve").arg("--out").arg(&dir);
    for s in sets {
        cmd.args(["--set", s]);
    }
    let out = cmd.output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("198.5 GiB") && stderr.contains("--no-memory-check"),
        "{stderr}"
    );
}
