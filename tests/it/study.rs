//! `irs-uav sweep` and `merge` on reduced scenarios (N = 10 slots, a few iterations): the
//! study file's checks, the drops, the statistics against a direct computation, resume,
//! and three shards in three processes merged into exactly the single run's files.

use std::path::{Path, PathBuf};
use std::process::Command;

use irs_uav::Scenario;
use irs_uav::backend::cpu::CpuKernels;
use irs_uav::study::{self, Region, Shard, Study, StudyOptions, stats};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("irs-uav-study-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// 2 points × 2 designs × `drops` drops in a 30 m disc, N = 10 slots, 3 iterations.
fn study_text(drops: usize, seed: u64) -> String {
    format!(
        r#"
scenario = "paper-a"
designs = ["irs", "no-irs"]
drops = {drops}
seed = {seed}
[set]
slot_s = 2
[grid]
jammer_power_dbm = [20, 30]
[region]
shape = "disc"
center = [200.0, 100.0]
radius_m = 30.0
[solve]
max_iterations = 3
"#
    )
}

fn write_study(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn options(out: &Path, resume: bool, stop_after: Option<usize>) -> StudyOptions {
    StudyOptions {
        out: out.to_path_buf(),
        resume,
        progress: false,
        log_lines: false,
        stop_after,
        shard: None,
    }
}

/// The CSV's rows as fields (no field of these tests is quoted).
fn csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text
        .lines()
        .map(|l| l.split(',').map(String::from).collect());
    let head: Vec<String> = lines.next().unwrap();
    (head, lines.collect())
}

/// NumPy's default percentile, written out independently of `stats`: the value at
/// fractional rank q/100 · (n − 1) of the sorted values.
fn numpy_percentile(values: &[f64], q: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let rank = q / 100.0 * (v.len() as f64 - 1.0);
    let below = rank as usize;
    match v.get(below + 1) {
        Some(next) => v[below] * (1.0 - rank.fract()) + next * rank.fract(),
        None => v[below],
    }
}

#[test]
fn percentiles_match_numpy() {
    let v: Vec<f64> = (1..=100).map(f64::from).collect();
    assert!((stats::percentile(&v, 5.0).unwrap() - 5.95).abs() < 1e-12);
    assert!((stats::percentile(&v, 95.0).unwrap() - 95.05).abs() < 1e-12);
    assert_eq!(stats::percentile(&[3.0], 5.0), Some(3.0));
    assert_eq!(stats::percentile(&[], 5.0), None);
    assert_eq!(stats::percentile(&[4.0, 1.0, 3.0, 2.0], 50.0), Some(2.5));
    assert_eq!(stats::mean(&[1.0, 2.0, 6.0]), Some(3.0));
}

#[test]
fn a_grid_with_20_drops_runs_and_its_summary_matches_a_direct_computation() {
    let dir = temp_dir("grid20");
    let path = write_study(&dir, "s.toml", &study_text(20, 7));
    let study = Study::load(&path).unwrap();
    assert_eq!(study.units().len(), 2 * 2 * 20);
    let out = dir.join("out");
    let (results, complete) =
        study::run(&study, &CpuKernels::new(), &options(&out, false, None)).unwrap();
    assert!(complete);
    assert_eq!(results.failed(), 0);

    let (head, rows) = csv(&out.join("sweep.csv"));
    assert_eq!(&head[..4], ["point", "jammer_power_dbm", "design", "drop"]);
    assert_eq!(rows.len(), 80);
    let ee_col = head
        .iter()
        .position(|h| h == "energy_efficiency_bits_per_j")
        .unwrap();
    for (i, r) in rows.iter().enumerate() {
        let (p, d, drop) = (i / 40, (i / 20) % 2, i % 20);
        assert_eq!(r[0], p.to_string());
        assert_eq!(r[1], ["20", "30"][p]);
        assert_eq!(r[2], ["irs", "no-irs"][d]);
        assert_eq!(r[3], drop.to_string());
        assert!(r[ee_col].parse::<f64>().unwrap() > 0.0);
    }

    // The summary's statistics, recomputed from sweep.csv.
    let (shead, summary) = csv(&out.join("summary.csv"));
    assert_eq!(summary.len(), 4);
    let col = |name: &str| shead.iter().position(|h| h == name).unwrap();
    for s in &summary {
        let ee: Vec<f64> = rows
            .iter()
            .filter(|r| r[0] == s[0] && r[2] == s[col("design")])
            .map(|r| r[ee_col].parse().unwrap())
            .collect();
        assert_eq!(ee.len(), 20);
        assert_eq!(s[col("ok")], "20");
        let got = |name: &str| s[col(name)].parse::<f64>().unwrap();
        let mean = ee.iter().sum::<f64>() / 20.0;
        assert!((got("ee_mean") - mean).abs() <= 1e-9 * mean);
        for (name, q) in [("ee_p5", 5.0), ("ee_p95", 95.0)] {
            let want = numpy_percentile(&ee, q);
            assert!((got(name) - want).abs() <= 1e-9 * want, "{name}");
        }
    }
    // With the IRS beats without it at every point, on average over the drops.
    let mean = |p: &str, d: &str| {
        let s = summary
            .iter()
            .find(|s| s[0] == p && s[col("design")] == d)
            .unwrap();
        s[col("ee_mean")].parse::<f64>().unwrap()
    };
    assert!(mean("0", "irs") > mean("0", "no-irs"));
    assert!(mean("1", "irs") > mean("1", "no-irs"));
    assert!(
        mean("0", "irs") > mean("1", "irs"),
        "a stronger jammer costs EE"
    );

    for f in ["ee_vs_jammer_power_dbm.png", "ee_vs_jammer_power_dbm.svg"] {
        assert!(std::fs::metadata(out.join(f)).unwrap().len() > 1000, "{f}");
    }
    let (_, drops) = csv(&out.join("drops.csv"));
    assert_eq!(drops.len(), 20 * 5);
}

#[test]
fn drops_lie_in_their_region_and_are_reproducible_from_the_seed() {
    let base = irs_uav::Scenario::preset("paper-a")
        .unwrap()
        .device_positions;
    let disc = Region::Disc {
        center: [10.0, -5.0],
        radius_m: 3.0,
    };
    let rect = Region::Rectangle {
        min: [0.0, 50.0],
        max: [40.0, 60.0],
    };
    for region in [disc, rect] {
        let a = study::drops::draw(&region, &base, 200, 11);
        assert_eq!(a, study::drops::draw(&region, &base, 200, 11));
        assert_ne!(a, study::drops::draw(&region, &base, 200, 12));
        // Drop d does not depend on the number of drops.
        assert_eq!(a[..50], study::drops::draw(&region, &base, 50, 11)[..]);
        for drop in &a {
            assert_eq!(drop.len(), base.len());
            for (p, b) in drop.iter().zip(&base) {
                assert!(region.contains(p[0], p[1]), "{p:?} outside {region:?}");
                assert_eq!(p[2], b[2]);
            }
        }
        // They fill the region: some draws land in its outer part.
        let all: Vec<[f64; 3]> = a.concat();
        match region {
            Region::Disc { center, radius_m } => assert!(
                all.iter()
                    .any(|p| { (p[0] - center[0]).hypot(p[1] - center[1]) > 0.9 * radius_m })
            ),
            Region::Rectangle { min, .. } => {
                assert!(all.iter().any(|p| p[0] < min[0] + 2.0))
            }
        }
    }
    // The study's drops are those of the seed.
    let dir = temp_dir("seed");
    let s = Study::load(&write_study(&dir, "s.toml", &study_text(4, 9))).unwrap();
    let disc = Region::Disc {
        center: [200.0, 100.0],
        radius_m: 30.0,
    };
    let drawn: Vec<Vec<[f64; 3]>> = (0..4).map(|d| s.drops.as_ref().unwrap().get(d)).collect();
    assert_eq!(drawn, study::drops::draw(&disc, &base, 4, 9));
}

#[test]
fn a_resumed_study_writes_the_same_files_as_an_uninterrupted_one() {
    let dir = temp_dir("resume");
    let study = Study::load(&write_study(&dir, "s.toml", &study_text(3, 5))).unwrap();
    let whole = dir.join("whole");
    study::run(&study, &CpuKernels::new(), &options(&whole, false, None)).unwrap();

    let parts = dir.join("parts");
    let (_, complete) =
        study::run(&study, &CpuKernels::new(), &options(&parts, false, Some(5))).unwrap();
    assert!(!complete);
    assert!(
        !parts.join("sweep.csv").exists(),
        "nothing but the cache yet"
    );
    let cache = parts
        .join(".cache")
        .join(format!("study-{}.jsonl", study.hash));
    let mut text = std::fs::read_to_string(&cache).unwrap();
    assert_eq!(text.lines().count(), 5);
    text.push_str("{\"key\": \"p1-");
    std::fs::write(&cache, text).unwrap();
    let (results, complete) =
        study::run(&study, &CpuKernels::new(), &options(&parts, true, None)).unwrap();
    assert!(complete);
    assert_eq!(results.rows.len(), 12);
    assert_eq!(std::fs::read_to_string(&cache).unwrap().lines().count(), 12);
    for f in ["sweep.csv", "summary.csv", "results.json", "drops.csv"] {
        let read = |dir: &Path| std::fs::read_to_string(dir.join(f)).unwrap();
        assert!(read(&whole) == read(&parts), "{f} differs");
    }
}

#[test]
fn every_solve_belongs_to_exactly_one_shard() {
    for n in 1..=7 {
        for unit in 0..50 {
            let owners = (1..=n)
                .filter(|&i| Shard { index: i, count: n }.owns(unit))
                .count();
            assert_eq!(owners, 1, "unit {unit} of {n} shards");
        }
    }
    assert_eq!(
        "2/3".parse::<Shard>().unwrap(),
        Shard { index: 2, count: 3 }
    );
    for bad in ["0/3", "4/3", "3", "a/b", "1/0", "-1/3", ""] {
        assert!(bad.parse::<Shard>().is_err(), "{bad}");
    }
}

/// The error of loading `text` as a study, as a message.
fn load_error(text: &str) -> String {
    let dir = temp_dir("bad");
    let e = Study::load(&write_study(&dir, "bad.toml", text)).unwrap_err();
    assert!(e.is_invalid_input(), "{e}");
    e.to_string()
}

#[test]
fn bad_study_files_are_refused_with_the_key_named() {
    let ok = study_text(2, 1);
    let cases: Vec<(String, &str)> = vec![
        (format!("{ok}\nfoo = 1"), "unknown field `foo`"),
        (
            ok.replace("jammer_power_dbm = [20, 30]", "jammer_power = [20, 30]"),
            "grid.jammer_power",
        ),
        (
            ok.replace("jammer_power_dbm = [20, 30]", "jammer_power_dbm = []"),
            "a non-empty list",
        ),
        (
            ok.replace("jammer_power_dbm = [20, 30]", "jammer_power_dbm = 20"),
            "a non-empty list",
        ),
        (
            ok.replace(
                "jammer_power_dbm = [20, 30]",
                "jammer_power_dbm = [20, 500]",
            ),
            "grid point jammer_power_dbm=500",
        ),
        (
            ok.replace(
                "jammer_power_dbm = [20, 30]",
                "device_positions = [[[1, 2, 0]]]",
            ),
            "no grid over device_positions with drops",
        ),
        (
            ok.replace("slot_s = 2", "slot_z = 2"),
            "unknown scenario key `slot_z`",
        ),
        (
            ok.replace("radius_m = 30.0", "radius_m = -1"),
            "radius_m > 0",
        ),
        (
            ok.replace("shape = \"disc\"", "shape = \"hexagon\""),
            "hexagon",
        ),
        (ok.replace("drops = 2", "drops = 0"), "drops > 0"),
        (
            ok.replace("drops = 2", "drops = 100000000000"),
            "at most 10000000 solves",
        ),
        (
            ok.replace(
                "jammer_power_dbm = [20, 30]",
                &format!(
                    "jammer_power_dbm = [{}]\nnoise_dbm = [{}]",
                    vec!["20"; 4000].join(", "),
                    vec!["-80"; 4000].join(", ")
                ),
            ),
            "at most 10000000 solves",
        ),
        (
            ok.replace("designs = [\"irs\", \"no-irs\"]", "designs = []"),
            "at least one",
        ),
        (
            ok.replace(
                "designs = [\"irs\", \"no-irs\"]",
                "designs = [\"irs\", \"irs\"]",
            ),
            "each design once",
        ),
        (
            ok.replace("designs = [\"irs\", \"no-irs\"]", "designs = [\"magic\"]"),
            "`designs` = magic: allowed irs, no-irs, straight, random-phases, irs-near-field or irs-ideal-design",
        ),
        (ok.replace("paper-a", "paper-z"), "a preset"),
        (
            ok.replace("[grid]\n", "[grid]\nscenario = [\"paper-b\"]\n"),
            "one of the two",
        ),
        (
            ok.replace("scenario = \"paper-a\"\n", "").replace(
                "[grid]\n",
                "[grid]\nscenario = [\"paper-a\", \"paper-a\"]\n",
            ),
            "each scenario once",
        ),
        (
            ok.replace("scenario = \"paper-a\"\n", "")
                .replace("[grid]\n", "[grid]\nscenario = [\"paper-a\", 2]\n"),
            "a preset",
        ),
        (ok.replace("scenario = \"paper-a\"\n", ""), "missing"),
        (
            ok.replace("jammer_power_dbm = [20, 30]", "slot_s = [\"none\"]"),
            "`none` clears only irs_phase_bits",
        ),
        (
            ok.replace("max_iterations = 3", "max_iter = 3"),
            "unknown field `max_iter`",
        ),
    ];
    for (text, want) in cases {
        let e = load_error(&text);
        assert!(e.contains(want), "expected `{want}` in: {e}");
    }
    let no_region = ok.split("[region]").next().unwrap().to_string() + "[solve]\n";
    assert!(load_error(&no_region).contains("a [region]"));
}

#[test]
fn a_string_key_and_a_scenario_file_relative_to_the_study() {
    let dir = temp_dir("file");
    let scenario = irs_uav::Scenario::preset("paper-b")
        .unwrap()
        .with_overrides(&["slot_s=2"])
        .unwrap();
    std::fs::create_dir_all(dir.join("sub")).unwrap();
    std::fs::write(dir.join("sub/b.toml"), scenario.to_toml_string()).unwrap();
    let text = r#"
scenario = "b.toml"
designs = ["irs", "straight", "random-phases"]
[grid]
irs_channel = ["far-field", "near-field"]
"propulsion.air_density" = [1.0, 1.225]
[solve]
max_iterations = 2
"#;
    let study = Study::load(&write_study(&dir.join("sub"), "s.toml", text)).unwrap();
    assert_eq!(study.keys, ["irs_channel", "propulsion.air_density"]);
    assert_eq!(study.units().len(), 2 * 2 * 3);
    let out = dir.join("out");
    let (results, _) = study::run(&study, &CpuKernels::new(), &options(&out, false, None)).unwrap();
    assert_eq!(results.failed(), 0);
    let (head, rows) = csv(&out.join("sweep.csv"));
    assert_eq!(head[1..3], ["irs_channel", "propulsion.air_density"]);
    assert_eq!(rows[0][1..5], ["far-field", "1.0", "irs", ""]);
    assert_eq!(rows[11][1..4], ["near-field", "1.225", "random-phases"]);
    // Only the numeric key gets a plot.
    assert!(out.join("ee_vs_propulsion_air_density.png").exists());
    assert!(!out.join("ee_vs_irs_channel.png").exists());
}

fn binary() -> &'static str {
    env!("CARGO_BIN_EXE_irs-uav")
}

fn run_ok(args: &[&str]) {
    let out = Command::new(binary()).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn three_shards_in_three_processes_merge_into_the_single_run() {
    let dir = temp_dir("shards");
    let text = study_text(3, 4).replacen("seed = 4", "seed = 4\nsolutions = true", 1);
    let path = write_study(&dir, "s.toml", &text);
    let path = path.to_str().unwrap();
    let single = dir.join("single");
    run_ok(&["sweep", path, "--out", single.to_str().unwrap()]);

    let shard_dir = |i: usize| dir.join(format!("shard{i}"));
    // The three shards run at once, in three processes.
    let handles: Vec<_> = (1..=3)
        .map(|i| {
            Command::new(binary())
                .args(["sweep", path, "--shard", &format!("{i}/3"), "--out"])
                .arg(shard_dir(i))
                .spawn()
                .unwrap()
        })
        .collect();
    for mut h in handles {
        assert!(h.wait().unwrap().success());
    }
    let rows: Vec<usize> = (1..=3)
        .map(|i| {
            csv(&shard_dir(i).join(format!("sweep-shard-{i}-of-3.csv")))
                .1
                .len()
        })
        .collect();
    assert_eq!(rows, [4, 4, 4]);
    // Each shard writes only the drops its solves use (shard i's indices are i - 1 modulo
    // 3, so with 3 drops only drop i - 1), never the whole study's.
    for i in 1..=3 {
        let (_, drops) = csv(&shard_dir(i).join(format!("drops-shard-{i}-of-3.csv")));
        assert_eq!(drops.len(), 5, "shard {i}: five devices of one drop");
        assert!(
            drops.iter().all(|d| d[0] == (i - 1).to_string()),
            "shard {i}"
        );
        assert!(!shard_dir(i).join("drops.csv").exists());
    }

    let merged = dir.join("merged");
    let dirs: Vec<String> = (1..=3)
        .map(|i| shard_dir(i).to_str().unwrap().to_string())
        .collect();
    let mut args = vec!["merge"];
    args.extend(dirs.iter().map(String::as_str));
    args.extend(["--out", merged.to_str().unwrap()]);
    run_ok(&args);
    let read = |dir: &Path, f: &str| std::fs::read_to_string(dir.join(f)).unwrap();
    for f in [
        "sweep.csv",
        "summary.csv",
        "results.json",
        "drops.csv",
        "ee_vs_jammer_power_dbm.svg",
    ] {
        assert!(read(&single, f) == read(&merged, f), "{f} differs");
    }
    // Shards sharing one directory (a volume every machine mounts), merged in place.
    let shared = dir.join("shared");
    for i in [3, 1, 2] {
        let shard = format!("{i}/3");
        run_ok(&[
            "sweep",
            path,
            "--shard",
            &shard,
            "--out",
            shared.to_str().unwrap(),
        ]);
    }
    let shared_str = shared.to_str().unwrap();
    run_ok(&["merge", shared_str, "--out", shared_str]);
    for f in ["sweep.csv", "summary.csv", "results.json"] {
        assert!(read(&single, f) == read(&shared, f), "{f} differs (shared)");
    }
    // Every solve's solution is there, the same but for its wall time.
    let solutions = std::fs::read_dir(merged.join("solutions")).unwrap().count();
    assert_eq!(solutions, 12);
    let design = |dir: &Path| {
        let mut v: serde_json::Value =
            serde_json::from_str(&read(dir, "solutions/p1-no-irs-d2/solution.json")).unwrap();
        v.as_object_mut().unwrap().remove("wall_time_s");
        v
    };
    assert_eq!(design(&single), design(&merged));

    // A missing shard, a shard twice and a shard of another study are refused.
    let refused = |dirs: &[PathBuf], want: &str| {
        let e = study::shard::combine(dirs).unwrap_err().to_string();
        assert!(e.contains(want), "expected `{want}` in: {e}");
    };
    refused(&[shard_dir(1), shard_dir(2)], "missing p0-irs-d2");
    refused(
        &[shard_dir(1), shard_dir(1), shard_dir(2), shard_dir(3)],
        "more than one shard: p0-irs-d0",
    );
    let other = write_study(&dir, "o.toml", &study_text(3, 5));
    let other_dir = dir.join("other");
    run_ok(&[
        "sweep",
        other.to_str().unwrap(),
        "--shard",
        "3/3",
        "--out",
        other_dir.to_str().unwrap(),
    ]);
    refused(
        &[shard_dir(1), shard_dir(2), other_dir],
        "different studies",
    );
}

#[test]
fn the_cli_refuses_a_bad_study_and_a_bad_shard_with_exit_2() {
    let dir = temp_dir("cli");
    let bad = write_study(
        &dir,
        "bad.toml",
        "scenario = \"paper-a\"\n[grid]\nfoo = [1]\n",
    );
    let good = write_study(&dir, "good.toml", &study_text(2, 1));
    for args in [
        vec!["sweep", bad.to_str().unwrap()],
        vec!["sweep", good.to_str().unwrap(), "--shard", "0/3"],
        vec!["sweep", good.to_str().unwrap(), "--shard", "4/3"],
        vec!["merge", dir.to_str().unwrap()],
    ] {
        let out = Command::new(binary()).args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(String::from_utf8_lossy(&out.stderr).contains("error"));
    }
}

/// The study file at `path` (relative to the crate), resolved as `sweep` resolves it, with
/// N = 10 slots and 3 iterations to keep the tests quick.
fn reduced_study(path: &str) -> Study {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    let mut file = study::file::read(&path).unwrap();
    file.set.insert("slot_s".into(), 2.into());
    file.solve.max_iterations = 3;
    Study::resolve(file, path.parent().unwrap(), "reduced").unwrap()
}

/// `reproduce`'s points of `figure` on its shipped study, reduced as [`reduced_study`].
fn reproduce_reduced(
    figure: irs_uav::reproduce::Figure,
    out: &Path,
) -> Vec<irs_uav::reproduce::PointResult> {
    use irs_uav::reproduce::{self, RunOptions};
    let study = reduced_study(&format!("studies/{}.toml", figure.name()));
    let run = RunOptions {
        out: out.to_path_buf(),
        resume: false,
        progress: false,
        stop_after: None,
    };
    let (points, complete) =
        reproduce::run_figure(figure, &study, &CpuKernels::new(), &run).unwrap();
    assert!(complete);
    points
}

/// `sweep studies/fig4.toml` (the file `reproduce` ships for Fig. 4) gives `reproduce`'s
/// points to the last bit: every row is the point of its setup, design and M (M = 0 for
/// the design without IRS, the same solve at every M).
#[test]
fn the_sweep_of_a_shipped_study_is_reproduce_s_figure() {
    use irs_uav::reproduce::Figure;
    use irs_uav::study::file::DesignKind;
    let dir = temp_dir("fig4");
    let study = reduced_study("studies/fig4.toml");
    let (rows, _) = study::run(
        &study,
        &CpuKernels::new(),
        &options(&dir.join("s"), false, None),
    )
    .unwrap();
    assert_eq!(rows.failed(), 0);
    let figure = reproduce_reduced(Figure::Fig4, &dir.join("r"));
    assert_eq!((rows.rows.len(), figure.len()), (42, 30));
    for row in &rows.rows {
        let setup = &study.base_name(row.point)["paper-".len()..];
        let mx = study.value(row.point, "irs_elements_x").unwrap();
        let m = match row.design {
            DesignKind::NoIrs => 0,
            _ => mx.as_integer().unwrap() * 10,
        };
        let key = format!("{setup}-{}-{m}", row.design.name());
        let p = figure.iter().find(|p| p.key == key).expect(&key);
        assert_eq!(
            row.energy_efficiency_bits_per_j,
            Some(p.energy_efficiency_bits_per_j)
        );
        assert_eq!(
            row.exact_ee_bits_per_j,
            Some(p.exact_ee_bits_per_j),
            "{key}"
        );
        assert_eq!(row.trajectory, p.trajectory, "{key}");
        assert_eq!(row.history_ee, p.history_ee, "{key}");
    }
    let (head, csv_rows) = csv(&dir.join("s/sweep.csv"));
    assert_eq!(head[1..4], ["irs_elements_x", "scenario", "design"]);
    assert_eq!(head[head.len() - 2..], ["exact_ee_bits_per_j", "error"]);
    assert_eq!(csv_rows[5][1..4], ["3", "paper-b", "no-irs"]);
}

#[test]
fn a_study_gives_the_same_numbers_as_reproduce_for_the_same_points() {
    use irs_uav::reproduce::Figure;
    let dir = temp_dir("fig3");
    // The example Fig. 3 study (setup (a)) against reproduce's own Fig. 3 study.
    let study = reduced_study("examples/studies/fig3_jammer_power.toml");
    let (rows, _) = study::run(
        &study,
        &CpuKernels::new(),
        &options(&dir.join("s"), false, None),
    )
    .unwrap();
    let figure: Vec<_> = reproduce_reduced(Figure::Fig3, &dir.join("r"))
        .into_iter()
        .filter(|p| p.setup == 'a' && p.channel == irs_uav::scenario::IrsChannel::FarField)
        .collect();
    assert_eq!(figure.len(), 18);
    for r in figure {
        let design = if r.irs { "irs" } else { "no-irs" };
        let row = rows
            .rows
            .iter()
            .find(|row| row.design.name() == design && rows.numeric(row.point, 0) == Some(r.x))
            .unwrap();
        assert_eq!(
            row.energy_efficiency_bits_per_j,
            Some(r.energy_efficiency_bits_per_j),
            "{}",
            r.key
        );
    }
}

/// `[jammer_error]`: every row of a point with `jammer_position_error_m` carries its
/// design's out-of-sample mean and 5th percentile, equal to the bit to what
/// `evaluate --jammer-error-m` gives for the written solution (the same f64 evaluation of the
/// same draws); a point without a radius is not scored, and the rows without the table
/// carry nothing.
#[test]
fn a_study_scores_its_designs_against_jammer_position_error() {
    let dir = temp_dir("jammer-error");
    let text = r#"
scenario = "paper-b"
designs = ["irs"]
solutions = true
[set]
slot_s = 2
robust_samples = 4
[grid]
jammer_position_error_m = ["none", 0.5]
robust_objective = ["nominal", "mean"]
[solve]
max_iterations = 3
[jammer_error]
samples = 20
seed = 7
"#;
    let path = write_study(&dir, "error.toml", text);
    let study = Study::resolve(study::file::read(&path).unwrap(), &dir, "error").unwrap();
    let out = dir.join("out");
    let (results, _) = study::run(&study, &CpuKernels::new(), &options(&out, false, None)).unwrap();
    assert_eq!((results.rows.len(), results.failed()), (4, 0));
    for row in &results.rows {
        let radius = study.value(row.point, "jammer_position_error_m").unwrap();
        let Some(radius) = radius.as_float() else {
            assert_eq!(row.jammer_error_mean_bits_per_j, None);
            continue;
        };
        let file = out.join("solutions").join(&row.key).join("solution.json");
        let design = irs_uav::evaluate::read_design(&file).unwrap();
        let (scenario, _) = study.scenario(&row.unit()).unwrap();
        let report =
            irs_uav::evaluate::jammer_error(&scenario, &design.design, radius, 20, 7).unwrap();
        assert_eq!(
            row.jammer_error_mean_bits_per_j,
            Some(report.mean_bits_per_j)
        );
        assert_eq!(row.jammer_error_p5_bits_per_j, Some(report.p5_bits_per_j));
    }
}

/// A grid over the active IRS's budget: each point's EE is the direct active solve's, and
/// its exact-model column scores the active design with its amplitudes and the elements'
/// noise, in the near-field version of the scenario.
#[test]
fn an_active_grid_solves_and_scores_the_active_model() {
    let dir = temp_dir("active-grid");
    let text = "name = \"active\"\nscenario = \"paper-b\"\ndesigns = [\"irs\"]\n\n[grid]\nirs_mode = [\"active\"]\nirs_power_budget_dbm = [0.0, 10.0]\n";
    let study = Study::load(&write_study(&dir, "s.toml", text)).unwrap();
    let out = dir.join("out");
    let (results, complete) =
        study::run(&study, &CpuKernels::new(), &options(&out, false, None)).unwrap();
    assert!(complete && results.failed() == 0);
    let (head, rows) = csv(&out.join("sweep.csv"));
    let col = |name: &str| head.iter().position(|h| h == name).unwrap();
    for (row, budget) in rows.iter().zip(["0", "10"]) {
        let s = Scenario::preset("paper-b")
            .unwrap()
            .with_overrides(&[
                "irs_mode=\"active\"",
                &format!("irs_power_budget_dbm={budget}"),
            ])
            .unwrap();
        let direct =
            irs_uav::solve(&s, &CpuKernels::new(), &irs_uav::SolveOptions::default()).unwrap();
        let ee: f64 = row[col("energy_efficiency_bits_per_j")].parse().unwrap();
        assert_eq!(ee, direct.metrics.energy_efficiency_bits_per_j);
        let mut near = direct.scenario.clone();
        near.irs_channel = irs_uav::scenario::IrsChannel::NearField;
        let record = direct.active.as_ref().unwrap();
        let u = irs_uav::model::active::coefficients(
            &record.irs_amplitudes,
            &direct.design.irs_phases_rad,
        );
        let irs = irs_uav::model::active::ActiveIrs::of(&near).unwrap();
        let links = irs_uav::model::Links::new(&near);
        let exact = irs.evaluate(&near, &links, &direct.design, &u).metrics;
        let column: f64 = row[col("exact_ee_bits_per_j")].parse().unwrap();
        assert!((column / exact.energy_efficiency_bits_per_j - 1.0).abs() < 1e-12);
    }
}
