//! Inputs beside the scenario: NPY phase files, design files and the command line's numeric
//! flags. Each is refused with exit 2 and a message naming the field, or read right; none
//! panics, aborts, hangs or loses a file.

use std::path::{Path, PathBuf};
use std::process::Command;

use irs_uav::backend::cpu::CpuKernels;
use irs_uav::{Scenario, SolveOptions};

fn irs_uav() -> Command {
    Command::new(env!("CARGO_BIN_EXE_irs-uav"))
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("irs-uav-inputs-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// An NPY file: version 1.0, `descr`, `fortran_order` and `shape` as given, then `data`.
fn npy(descr: &str, fortran: bool, shape: &str, data: &[u8]) -> Vec<u8> {
    let mut dict = format!(
        "{{'descr': '{descr}', 'fortran_order': {}, 'shape': {shape}, }}",
        if fortran { "True" } else { "False" }
    );
    while (10 + dict.len() + 1) % 64 != 0 {
        dict.push(' ');
    }
    dict.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((dict.len() as u16).to_le_bytes());
    out.extend(dict.as_bytes());
    out.extend(data);
    out
}

fn f64_bytes(values: impl IntoIterator<Item = f64>) -> Vec<u8> {
    values.into_iter().flat_map(f64::to_le_bytes).collect()
}

/// A solved design of setup (a) with N = 10 (slot_s = 2 s), in `dir/solution.json` with its
/// phases inline; returns its phases.
fn solved(dir: &Path) -> Vec<Vec<f64>> {
    let scenario = Scenario::preset("paper-a")
        .unwrap()
        .with_overrides(&["slot_s=2"])
        .unwrap();
    let options = SolveOptions {
        max_iterations: 2,
        ..SolveOptions::default()
    };
    let solution = irs_uav::solve(&scenario, &CpuKernels::new(), &options).unwrap();
    irs_uav::output::write_solution(dir, &solution).unwrap();
    solution.design.irs_phases_rad
}

/// `dir/solution.json` rewritten to name `phases.npy` instead of holding its phases.
fn name_npy(dir: &Path, name: &str) -> PathBuf {
    let path = dir.join("solution.json");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let object = json.as_object_mut().unwrap();
    object.remove("irs_phases_rad");
    object.insert("irs_phases_file".into(), name.into());
    let named = dir.join("named.json");
    std::fs::write(&named, json.to_string()).unwrap();
    named
}

/// The message of a refused design, or panics if it was read.
fn refusal(design: &Path) -> String {
    match irs_uav::evaluate::read_design(design) {
        Ok(_) => panic!("{} was read", design.display()),
        Err(e) => {
            assert!(e.is_invalid_input(), "{e}");
            e.to_string()
        }
    }
}

#[test]
fn npy_phases_in_c_and_fortran_order_read_the_same() {
    let dir = temp_dir("order");
    let phases = solved(&dir);
    let (n, m) = (phases.len(), phases[0].len());
    let named = name_npy(&dir, "phases.npy");
    let shape = format!("({n}, {m})");
    let c = f64_bytes(phases.iter().flatten().copied());
    let fortran = f64_bytes((0..m).flat_map(|j| phases.iter().map(move |row| row[j])));
    for (order, data) in [(false, c), (true, fortran)] {
        std::fs::write(dir.join("phases.npy"), npy("<f8", order, &shape, &data)).unwrap();
        let read = irs_uav::evaluate::read_design(&named).unwrap();
        assert_eq!(read.design.irs_phases_rad, phases, "fortran_order {order}");
    }
}

#[test]
fn bad_npy_headers_are_refused_before_any_data_is_read() {
    let dir = temp_dir("headers");
    let phases = solved(&dir);
    let (n, m) = (phases.len(), phases[0].len());
    let named = name_npy(&dir, "phases.npy");
    let values = f64_bytes(phases.iter().flatten().copied());
    let cases: Vec<(Vec<u8>, &str)> = vec![
        // n·m wraps around in u64; numpy refuses it too.
        (
            npy("<f8", false, "(9223372036854775848, 150)", &values),
            "phase values",
        ),
        // No data, and a shape whose rows alone would be 240 TB.
        (npy("<f8", false, "(10000000000000, 0)", &[]), "slots"),
        (
            npy(
                "<f8",
                false,
                &format!("({n}, {m})"),
                &values[..values.len() / 2],
            ),
            "truncated",
        ),
        (
            npy("<i8", false, &format!("({n}, {m})"), &values),
            "float64",
        ),
        (
            npy("<f8", false, &format!("({},)", n * m), &values),
            "N × M",
        ),
        (b"not an npy file".to_vec(), "header"),
    ];
    for (bytes, needle) in cases {
        std::fs::write(dir.join("phases.npy"), bytes).unwrap();
        let message = refusal(&named);
        assert!(message.contains(needle), "{needle}: {message}");
        assert!(message.contains("irs_phases_file"), "{message}");
    }
}

#[test]
fn only_a_regular_file_inside_the_design_directory_is_read() {
    let dir = temp_dir("paths");
    solved(&dir);
    // A device that never ends would otherwise be read until memory runs out.
    let message = refusal(&name_npy(&dir, "zero.npy"));
    assert!(message.contains("readable"), "{message}");
    std::os::unix::fs::symlink("/dev/zero", dir.join("zero.npy")).unwrap();
    let message = refusal(&name_npy(&dir, "zero.npy"));
    assert!(message.contains("regular"), "{message}");
    for name in ["/etc/passwd", "../phases.npy", "sub/../../phases.npy"] {
        let message = refusal(&name_npy(&dir, name));
        assert!(message.contains("no `..`"), "{name}: {message}");
    }
}

#[test]
fn evaluate_refuses_to_write_over_the_design_it_reads() {
    let dir = temp_dir("apart");
    solved(&dir);
    let before = std::fs::read(dir.join("solution.json")).unwrap();
    let out = irs_uav()
        .args(["evaluate", "--no-plots", "--design"])
        .arg(dir.join("solution.json"))
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("`out`"));
    assert_eq!(std::fs::read(dir.join("solution.json")).unwrap(), before);
}

#[test]
fn numeric_flags_are_refused_before_the_first_write() {
    let dir = temp_dir("flags");
    solved(&dir);
    let design = dir.join("solution.json");
    let out_dir = dir.join("evaluated");
    for (flags, needle) in [
        (vec!["--jammer-error-m", "-5"], "`jammer_error_m`"),
        (vec!["--jammer-error-m", "nan"], "`jammer_error_m`"),
        (
            vec!["--jammer-error-m", "1", "--samples", "1000000000000"],
            "`samples`",
        ),
        (vec!["--jammer-error-m", "1", "--samples", "0"], "`samples`"),
    ] {
        let out = irs_uav()
            .args(["evaluate", "--no-plots", "--design"])
            .arg(&design)
            .arg("--out")
            .arg(&out_dir)
            .args(&flags)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{flags:?}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(needle),
            "{flags:?}"
        );
        assert!(
            !out_dir.join("solution.json").exists(),
            "{flags:?} wrote its output"
        );
    }
    for limit in ["nan", "inf", "-1"] {
        let out = irs_uav()
            .args(["check", "--fail-above", limit, "--design"])
            .arg(&design)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "--fail-above {limit}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("`fail_above`"));
    }
}

#[test]
fn a_closed_stdout_ends_quietly_after_the_files_are_written() {
    let dir = temp_dir("pipe");
    let mut child = irs_uav()
        .args([
            "solve",
            "--no-plots",
            "--max-iterations",
            "1",
            "--set",
            "slot_s=2",
        ])
        .arg("--out")
        .arg(&dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader goes away before the first line
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(dir.join("solution.json").exists());
    assert!(String::from_utf8_lossy(&out.stderr).is_empty());
}

/// A change that breaks a `results.json`.
type Spoil = fn(&mut serde_json::Value);

/// A `results.json` whose parts do not fit (were: a remainder by zero, an index out of
/// bounds, memory growing until it aborted) is refused by `merge` with exit 2, naming it.
#[test]
fn merge_refuses_results_whose_parts_do_not_fit() {
    let dir = temp_dir("merge");
    let study = dir.join("s.toml");
    std::fs::write(
        &study,
        "scenario = \"paper-a\"\ndesigns = [\"irs\", \"no-irs\"]\n[set]\nslot_s = 2\n\
         [grid]\njammer_power_dbm = [20, 30]\n[solve]\nmax_iterations = 1\n",
    )
    .unwrap();
    let run = dir.join("run");
    let out = irs_uav()
        .arg("sweep")
        .arg(&study)
        .arg("--out")
        .arg(&run)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let good: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("results.json")).unwrap()).unwrap();
    let cases: [(&str, Spoil); 5] = [
        ("no designs", |r| r["designs"] = serde_json::json!([])),
        ("a key with no values", |r| {
            r["grid"] = serde_json::json!([[]])
        }),
        ("a row's point out of range", |r| {
            r["rows"][0]["point"] = 99.into()
        }),
        ("a row's index out of range", |r| {
            r["rows"][1]["index"] = 99.into()
        }),
        ("units that do not match", |r| {
            r["units"] = 1_000_000_000_000u64.into()
        }),
    ];
    for (what, spoil) in cases {
        let mut bad = good.clone();
        spoil(&mut bad);
        let shard = dir.join("bad");
        std::fs::create_dir_all(&shard).unwrap();
        std::fs::write(shard.join("results.json"), bad.to_string()).unwrap();
        let out = irs_uav()
            .arg("merge")
            .arg(&shard)
            .arg("--out")
            .arg(dir.join("merged"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{what}: {stderr}");
        assert!(stderr.contains("parts fit"), "{what}: {stderr}");
    }
}

/// Without an IRS (M = 0) the IRS fields are still checked: they are written to every
/// solution.json.
#[test]
fn irs_fields_are_checked_without_an_irs() {
    for set in ["irs_phase_bits=4000000000", "irs_spacing_m=-5"] {
        let scenario = Scenario::preset("paper-a").unwrap();
        let e = scenario
            .with_overrides(&["irs_elements_x=0", set])
            .unwrap_err();
        let field = set.split('=').next().unwrap();
        assert!(e.to_string().contains(field), "{set}: {e}");
    }
}

/// Every number in `value`, or the path of the first null.
fn numbers(value: &serde_json::Value, path: &str, out: &mut Vec<f64>) {
    match value {
        serde_json::Value::Null => panic!("null at {path}"),
        serde_json::Value::Number(n) => out.push(n.as_f64().unwrap()),
        serde_json::Value::Array(a) => {
            (a.iter().enumerate()).for_each(|(i, v)| numbers(v, &format!("{path}[{i}]"), out))
        }
        serde_json::Value::Object(o) => o
            .iter()
            .for_each(|(k, v)| numbers(v, &format!("{path}.{k}"), out)),
        _ => {}
    }
}

/// A feasible design of EE 0 (every power zero): `check` writes no null, NaN or inf, in its
/// JSON or its table, and its gate trips on a move that raises the EE from 0.
#[test]
fn check_of_a_zero_ee_design_writes_only_finite_numbers() {
    let dir = temp_dir("zero-ee");
    solved(&dir);
    let path = dir.join("solution.json");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    for row in json["power_w"].as_array_mut().unwrap() {
        for p in row.as_array_mut().unwrap() {
            *p = 0.0.into();
        }
    }
    let zero = dir.join("zero.json");
    std::fs::write(&zero, json.to_string()).unwrap();
    let out = irs_uav()
        .args(["check", "--json", "--design"])
        .arg(&zero)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["energy_efficiency_bits_per_j"], 0.0);
    let mut all = Vec::new();
    numbers(&report, "", &mut all);
    assert!(all.iter().all(|x| x.is_finite()), "{report}");
    assert!(report.get("best_improvement").is_none(), "{report}");
    assert!(report["best_ee_change_bits_per_j"].as_f64().unwrap() > 0.0);
    let table = irs_uav()
        .args(["check", "--design"])
        .arg(&zero)
        .output()
        .unwrap();
    let table = String::from_utf8_lossy(&table.stdout);
    for bad in ["inf", "NaN", "nan"] {
        assert!(!table.contains(bad), "{bad} in\n{table}");
    }
    assert!(table.contains("kbit/J"), "{table}");
    let gate = irs_uav()
        .args(["check", "--fail-above", "1000", "--design"])
        .arg(&zero)
        .output()
        .unwrap();
    assert_eq!(gate.status.code(), Some(1));
}

/// `--steps-m` outside 1 µm..10 km is refused with exit 2, naming the flag and the range (a
/// step of 1e300 or 1e-300 m scored no move, yet the table said none raises the EE); the
/// ends of the range score their moves.
#[test]
fn check_steps_are_refused_outside_their_range() {
    let dir = temp_dir("steps");
    solved(&dir);
    let design = dir.join("solution.json");
    for steps in ["1e300", "1e-300", "nan", "inf", "0", "-1", "0.5,1e5"] {
        let out = irs_uav()
            .args(["check", "--steps-m", steps, "--design"])
            .arg(&design)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{steps}: {stderr}");
        assert!(stderr.contains("`steps_m`"), "{steps}: {stderr}");
        assert!(stderr.contains("1e-6 m to 1e4 m"), "{steps}: {stderr}");
    }
    for steps in ["1e-6", "1e4"] {
        let out = irs_uav()
            .args(["check", "--json", "--steps-m", steps, "--design"])
            .arg(&design)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{steps}");
        let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let waypoint = &report["moves"][4];
        assert!(
            waypoint["tried"].as_u64().unwrap() > 0,
            "{steps}: {waypoint}"
        );
    }
}

/// `irs-uav check --design DESIGN`, or `evaluate` of it into `dir/evaluated`.
fn design_command(command: &str, design: &Path, dir: &Path) -> Command {
    let mut c = irs_uav();
    c.args([command, "--design"]).arg(design);
    if command == "evaluate" {
        c.arg("--no-plots").arg("--out").arg(dir.join("evaluated"));
    }
    c
}

/// A broken design file is bad input, exit 2, in `check` as in `evaluate` (`check` exited 1,
/// its gate's code), and the message names the part: a trajectory row of four numbers was
/// "trailing characters at line 1 column 126849".
#[test]
fn a_broken_design_file_exits_2_in_check_and_evaluate_naming_the_part() {
    let dir = temp_dir("broken");
    solved(&dir);
    let text = std::fs::read_to_string(dir.join("solution.json")).unwrap();
    let good: serde_json::Value = serde_json::from_str(&text).unwrap();
    let spoilt = |spoil: Spoil| {
        let mut v = good.clone();
        spoil(&mut v);
        v.to_string()
    };
    let cases: Vec<(String, &str)> = vec![
        (text[..text.len() / 2].to_string(), "EOF"),
        ("[1, 2]".into(), "a JSON object"),
        (
            spoilt(|v| v["trajectory"][7] = serde_json::json!([1.0, 2.0, 3.0, 4.0])),
            "trajectory: row 7 has 4 numbers, expected 3",
        ),
        (
            spoilt(|v| v["trajectory"][2] = serde_json::json!([1.0, 2.0])),
            "trajectory: row 2 has 2 numbers, expected 3",
        ),
        (
            spoilt(|v| v["scenario"]["device_positions"][1] = serde_json::json!([1, 2, 3, 4])),
            "scenario.device_positions: row 1 has 4 numbers",
        ),
        (
            spoilt(|v| v["scenario"]["irs_position"] = serde_json::json!("here")),
            "scenario.irs_position is \"here\"",
        ),
        (
            spoilt(|v| v["power_w"][0] = serde_json::json!("high")),
            "power_w: row 0",
        ),
        (
            spoilt(|v| v["schedule"][3] = serde_json::json!(-1)),
            "schedule: row 3",
        ),
        (
            spoilt(|v| v["scenario"]["slot_s"] = serde_json::json!("long")),
            "scenario: ",
        ),
        (
            spoilt(|v| {
                v.as_object_mut().unwrap().remove("trajectory");
            }),
            "trajectory",
        ),
    ];
    let design = dir.join("broken.json");
    for (contents, needle) in &cases {
        std::fs::write(&design, contents).unwrap();
        for command in ["check", "evaluate"] {
            let out = design_command(command, &design, &dir).output().unwrap();
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{command} {needle}: {stderr}");
            assert!(stderr.contains(needle), "{command} {needle}: {stderr}");
            assert!(stderr.contains("--design"), "{command}: {stderr}");
        }
    }
    // Not a regular file, or no file at all.
    for path in [
        dir.clone(),
        PathBuf::from("/dev/zero"),
        dir.join("missing.json"),
    ] {
        for command in ["check", "evaluate"] {
            let out = design_command(command, &path, &dir).output().unwrap();
            assert_eq!(out.status.code(), Some(2), "{command} {}", path.display());
        }
    }
}

/// A study of 2 points × 2 designs (N = 10, one iteration) over `values` of the jammer's
/// power, in `dir/name`.
fn small_study(dir: &Path, name: &str, values: &str, designs: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(
        &path,
        format!(
            "scenario = \"paper-a\"\ndesigns = {designs}\n[set]\nslot_s = 2\n\
             [grid]\njammer_power_dbm = {values}\n[solve]\nmax_iterations = 1\n"
        ),
    )
    .unwrap();
    path
}

fn sweep(study: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    irs_uav()
        .arg("sweep")
        .arg(study)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

/// Cache lines whose index, point or drop do not fit their solve (were: an index out of
/// bounds, exit 101) are dropped with a warning and solved again.
#[test]
fn resume_solves_again_the_cache_lines_that_do_not_fit() {
    let dir = temp_dir("cache");
    let study = small_study(&dir, "s.toml", "[20, 30]", "[\"irs\", \"no-irs\"]");
    let out = dir.join("run");
    assert!(sweep(&study, &out, &[]).status.success());
    let whole = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let cache = std::fs::read_dir(out.join(".cache"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let spoilt: Vec<String> = std::fs::read_to_string(&cache)
        .unwrap()
        .lines()
        .enumerate()
        .map(|(i, line)| {
            let mut row: serde_json::Value = serde_json::from_str(line).unwrap();
            match i {
                0 => row["point"] = 99.into(),
                1 => row["index"] = 99.into(),
                2 => row["drop"] = 7.into(),
                _ => {}
            }
            row.to_string()
        })
        .collect();
    std::fs::write(&cache, spoilt.join("\n") + "\n").unwrap();
    let resumed = sweep(&study, &out, &["--resume"]);
    let stderr = String::from_utf8_lossy(&resumed.stderr);
    assert_eq!(resumed.status.code(), Some(0), "{stderr}");
    assert!(
        stderr.contains("3 line(s)") && stderr.contains("do not fit"),
        "{stderr}"
    );
    assert!(
        stderr.contains("1/3 solved") || stderr.contains("3/3 solved"),
        "{stderr}"
    );
    // The same rows as the first run (its EE columns solved again, deterministically).
    assert_eq!(
        std::fs::read_to_string(out.join("sweep.csv")).unwrap(),
        whole
    );
}

/// `--resume` into the directory of another study is refused with exit 2, naming what
/// differs, and that study's files are left as they were (were: silently overwritten).
#[test]
fn resume_refuses_the_directory_of_another_study() {
    let dir = temp_dir("resume-other");
    let first = small_study(&dir, "a.toml", "[20, 30]", "[\"irs\", \"no-irs\"]");
    let out = dir.join("run");
    assert!(sweep(&first, &out, &[]).status.success());
    let before = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let cases = [
        (
            ("a.toml", "[20, 25]", "[\"irs\", \"no-irs\"]"),
            "the grid's values of `jammer_power_dbm` differ",
        ),
        (
            ("a.toml", "[20, 30]", "[\"irs\", \"straight\"]"),
            "the designs (irs, no-irs; here irs, straight) differ",
        ),
        (
            ("a.toml", "[20, 30]", "[\"irs\", \"no-irs\"]"),
            "the base scenarios, the set overrides, the seed or the solve settings differ",
        ),
    ];
    for ((name, values, designs), needle) in cases {
        let other = small_study(&dir, name, values, designs);
        if needle.contains("solve settings") {
            let text = std::fs::read_to_string(&other).unwrap();
            std::fs::write(
                &other,
                text.replace("max_iterations = 1", "max_iterations = 2"),
            )
            .unwrap();
        }
        let refused = sweep(&other, &out, &["--resume"]);
        let stderr = String::from_utf8_lossy(&refused.stderr);
        assert_eq!(refused.status.code(), Some(2), "{needle}: {stderr}");
        assert!(stderr.contains(needle), "{needle}: {stderr}");
        assert!(stderr.contains("`out`"), "{stderr}");
        assert_eq!(
            std::fs::read_to_string(out.join("sweep.csv")).unwrap(),
            before
        );
    }
    // Only another study's cache (an interrupted run): refused too, naming it.
    std::fs::remove_file(out.join("results.json")).unwrap();
    let other = small_study(&dir, "a.toml", "[20, 25]", "[\"irs\", \"no-irs\"]");
    let refused = sweep(&other, &out, &["--resume"]);
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("the cache of another study"), "{stderr}");
    // The same study resumes, and a fresh directory is no other study's.
    let first = small_study(&dir, "a.toml", "[20, 30]", "[\"irs\", \"no-irs\"]");
    assert!(sweep(&first, &out, &["--resume"]).status.success());
    assert!(
        sweep(&first, &dir.join("fresh"), &["--resume"])
            .status
            .success()
    );
}

/// In the far-field model a jammer or a device within one wavelength of the IRS (its near
/// zone) is refused, naming the field and the way out; the near-field model takes it (were:
/// a jammer 1 µm from the IRS accepted, with the no-jammer EE). No preset moves a node that
/// close.
#[test]
fn far_field_refuses_a_node_in_the_arrays_near_zone() {
    for preset in ["paper-a", "paper-b"] {
        let base = Scenario::preset(preset).unwrap();
        base.validate().unwrap();
        let [x, y, z] = base.irs_position;
        let near = format!("[{x}, {}, {z}]", y - 1e-5);
        for set in [
            format!("jammer_position={near}"),
            format!("device_positions=[{near}]"),
        ] {
            let e = base
                .with_overrides(&[set.as_str()])
                .unwrap_err()
                .to_string();
            let field = set.split('=').next().unwrap();
            assert!(e.contains(field), "{set}: {e}");
            assert!(
                e.contains("one wavelength") && e.contains("near-field"),
                "{e}"
            );
            let exact = base
                .with_overrides(&[set.as_str(), "irs_channel=\"near-field\""])
                .unwrap();
            exact.validate().unwrap();
        }
        // One wavelength away is the edge of what the far-field model takes.
        let lambda = base.wavelength_m;
        let edge = format!("jammer_position=[{x}, {}, {z}]", y - 1.001 * lambda);
        base.with_overrides(&[edge.as_str()]).unwrap();
    }
}

/// `--scenario` reads only a regular file of bounded size: `/dev/zero` (which never ends),
/// a FIFO (which would block) and a file over 16 MiB are refused with exit 2, naming
/// `scenario`, before anything is written.
#[test]
fn only_a_regular_bounded_scenario_file_is_read() {
    let dir = temp_dir("scenario-file");
    let fifo = dir.join("pipe.toml");
    let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
    assert!(made.success());
    let big = dir.join("big.toml");
    std::fs::write(&big, vec![b'#'; (1 << 24) + 1]).unwrap();
    for (path, needle) in [
        (PathBuf::from("/dev/zero"), "regular"),
        (fifo, "regular"),
        (big, "bytes"),
    ] {
        let out_dir = dir.join("out");
        let out = irs_uav()
            .args(["solve", "--no-plots", "--scenario"])
            .arg(&path)
            .arg("--out")
            .arg(&out_dir)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{}: {stderr}", path.display());
        assert!(
            stderr.contains("`scenario`"),
            "{}: {stderr}",
            path.display()
        );
        assert!(stderr.contains(needle), "{}: {stderr}", path.display());
        assert!(!out_dir.exists(), "{}", path.display());
    }
}
