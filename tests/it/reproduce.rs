//! The sweep machinery on the shipped studies, reduced (N = 10 slots, 4 iterations):
//! resume, failures, atomic outputs and the plot files; and each shipped study against the
//! points `reproduce` solved before its figures were studies.

use std::path::{Path, PathBuf};

use irs_uav::backend::cpu::CpuKernels;
use irs_uav::reproduce::{self, Figure, PointResult, RunOptions, plots, report};
use irs_uav::scenario::{IrsChannel, Scenario};
use irs_uav::study::Study;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("irs-uav-repro-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// The figure's shipped study, with 2 s slots (N = 10) and 4 iterations to keep the test
/// quick.
fn reduced(figure: Figure) -> irs_uav::Result<Study> {
    let mut file = reproduce::study_file(figure)?;
    file.set.insert("slot_s".into(), 2.into());
    file.solve.max_iterations = 4;
    Study::resolve(file, Path::new("."), figure.name())
}

fn options(out: &Path, resume: bool, stop_after: Option<usize>) -> RunOptions {
    RunOptions {
        out: out.to_path_buf(),
        resume,
        progress: false,
        stop_after,
    }
}

/// Runs `study` as `figure` into `out`.
fn run(
    figure: Figure,
    study: &Study,
    out: &Path,
    resume: bool,
    stop_after: Option<usize>,
) -> (Vec<PointResult>, bool) {
    reproduce::run_figure(
        figure,
        study,
        &CpuKernels::new(),
        &options(out, resume, stop_after),
    )
    .unwrap()
}

#[test]
fn resumed_sweep_gives_the_same_csv_as_an_uninterrupted_one() {
    let study = reduced(Figure::Fig3).unwrap();
    let whole = temp_dir("whole");
    let (all, complete) = run(Figure::Fig3, &study, &whole, false, None);
    assert!(complete);
    assert_eq!(all.len(), 54);
    let expected = report::sweep_csv(&all, "jammer_power_dbm");

    let parts = temp_dir("parts");
    // an old-format cache is ignored (with a message), not read and not a crash
    let old = parts.join(".cache/fig3.jsonl");
    std::fs::create_dir_all(old.parent().unwrap()).unwrap();
    std::fs::write(&old, "{\"key\": \"a-irs-20\", \"setup\": \"a\"}\n").unwrap();
    let (first, complete) = run(Figure::Fig3, &study, &parts, true, Some(7));
    assert!(!complete);
    assert_eq!(first.len(), 7);
    // the interruption left 7 lines behind; a torn last line must not break the resume
    let cache = reproduce::cache_path(&parts, Figure::Fig3, &study);
    let mut text = std::fs::read_to_string(&cache).unwrap();
    assert_eq!(text.lines().count(), 7);
    text.push_str("{\"key\": \"p0-irs-");
    std::fs::write(&cache, text).unwrap();
    let (second, complete) = run(Figure::Fig3, &study, &parts, true, Some(10));
    assert!(!complete);
    assert_eq!(second.len(), 17);
    let (rest, complete) = run(Figure::Fig3, &study, &parts, true, None);
    assert!(complete);
    assert_eq!(report::sweep_csv(&rest, "jammer_power_dbm"), expected);
}

#[test]
fn a_failing_point_is_reported_and_the_others_finish() {
    // Setup (b)'s base made invalid after the study's checks: its two points fail.
    let mut study = reduced(Figure::Fig2).unwrap();
    study.bases[1].1.slot_s = 0.0;
    let out = temp_dir("failing");
    let (res, complete) = run(Figure::Fig2, &study, &out, false, None);
    assert!(complete);
    let keys: Vec<&str> = res.iter().map(|r| r.key.as_str()).collect();
    assert_eq!(keys, ["a-irs-0", "a-no-irs-0", "b-irs-0", "b-no-irs-0"]);
    for r in &res[2..] {
        assert!(r.error.as_deref().unwrap().contains("slot_s"), "{r:?}");
    }
    assert!(res[..2].iter().all(PointResult::ok));
    let csv = report::sweep_csv(&res, "x");
    assert_eq!(csv.lines().filter(|l| l.contains("failed")).count(), 2);
    let mut results = reproduce::Results::new();
    results.insert(Figure::Fig2, res);
    let text = report::report(&results, "gpu (f32, test adapter)");
    assert!(
        text.contains("## Failed points") && text.contains("slot_s"),
        "{text}"
    );
    assert!(text.contains("Backend: gpu (f32, test adapter)"), "{text}");
}

#[test]
fn an_interrupted_rerun_leaves_finished_files_whole() {
    let out = temp_dir("atomic");
    let (results, failed) = reproduce::reproduce_studies(
        &[Figure::Fig2],
        &reduced,
        &CpuKernels::new(),
        &options(&out, false, None),
    )
    .unwrap();
    assert_eq!(failed, 0);
    assert!(results.contains_key(&Figure::Fig2));
    let csv = std::fs::read(out.join("fig2_trajectories.csv")).unwrap();
    let report_text = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    assert!(report_text.contains("Fig. 2"));
    // a rerun that stops after one point (an interruption) writes no figure files
    reproduce::reproduce_studies(
        &[Figure::Fig2],
        &reduced,
        &CpuKernels::new(),
        &options(&out, false, Some(1)),
    )
    .unwrap();
    assert_eq!(
        std::fs::read(out.join("fig2_trajectories.csv")).unwrap(),
        csv
    );
    let left: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|name| name.contains(".tmp"))
        .collect();
    assert!(left.is_empty(), "temporary files left behind: {left:?}");
}

fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{path:?} is a PNG");
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

fn svg_size(path: &Path) -> (u32, u32) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(
        text.starts_with("<svg") && text.trim_end().ends_with("</svg>"),
        "{path:?} is an SVG"
    );
    let attr = |name: &str| -> u32 {
        let start = text.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
        text[start..].split('"').next().unwrap().parse().unwrap()
    };
    (attr("width"), attr("height"))
}

#[test]
fn every_plot_is_a_valid_png_and_svg_of_the_stated_size() {
    let out = temp_dir("plots");
    let (fig2, _) = run(
        Figure::Fig2,
        &reduced(Figure::Fig2).unwrap(),
        &out,
        false,
        None,
    );
    // a sweep's plots only need its results: reuse the four designs at several x
    let sweep: Vec<_> = (0..3)
        .flat_map(|i| {
            fig2.iter().cloned().map(move |mut r| {
                r.x = 10.0 * i as f64 + if r.irs { 30.0 } else { 0.0 };
                r
            })
        })
        .collect();
    plots::trajectories(&fig2, &out.join("t")).unwrap();
    plots::convergence(&fig2, &out.join("c")).unwrap();
    plots::fig3(&sweep, &out.join("f3")).unwrap();
    plots::fig4(&sweep, &out.join("f4")).unwrap();
    plots::fig5(&sweep, &out.join("f5")).unwrap();
    plots::exact_model(&sweep, &out.join("x"), "exact model", "x").unwrap();
    for (stem, size) in [
        ("x", plots::SIZE),
        ("t", plots::SIZE),
        ("c", plots::SIZE),
        ("f3", plots::WIDE),
        ("f4", plots::SIZE),
        ("f5", plots::SIZE),
    ] {
        assert_eq!(
            png_size(&out.join(format!("{stem}.png"))),
            size,
            "{stem}.png"
        );
        assert_eq!(
            svg_size(&out.join(format!("{stem}.svg"))),
            size,
            "{stem}.svg"
        );
        let svg = std::fs::read_to_string(out.join(format!("{stem}.svg"))).unwrap();
        assert!(
            svg.contains("<text"),
            "{stem}.svg has its title and axis labels"
        );
    }
}

/// Every IRS point of a paper sweep is solved in both channel models, and every result
/// carries its design's EE in the exact model: a near-field point's is its own EE, a point
/// without IRS has the same EE in both models, and a far-field design scores differently.
#[test]
fn sweep_points_carry_their_exact_model_score() {
    let mut file = reproduce::study_file(Figure::Fig3).unwrap();
    file.set.insert("slot_s".into(), 2.into());
    file.solve.max_iterations = 4;
    file.grid.insert(
        "jammer_power_dbm".into(),
        vec![toml::Value::from(20.0)].into(),
    );
    let study = Study::resolve(file, Path::new("."), "fig3").unwrap();
    let out = temp_dir("exact");
    let (res, complete) = run(Figure::Fig3, &study, &out, false, None);
    assert!(complete);
    let keys: Vec<&str> = res.iter().map(|r| r.key.as_str()).collect();
    assert_eq!(
        keys,
        [
            "a-irs-20",
            "a-no-irs-20",
            "a-irs-near-field-20",
            "b-irs-20",
            "b-no-irs-20",
            "b-irs-near-field-20"
        ]
    );
    for r in res {
        assert!(r.ok(), "{}: {:?}", r.key, r.error);
        let (ee, exact) = (r.energy_efficiency_bits_per_j, r.exact_ee_bits_per_j);
        if !r.irs || r.channel == IrsChannel::NearField {
            assert!(
                (ee - exact).abs() <= 1e-12 * ee,
                "{}: {ee} vs {exact}",
                r.key
            );
        } else {
            assert!(
                exact < 0.99 * ee,
                "{}: far-field {ee}, exact {exact}",
                r.key
            );
        }
    }
}

/// One point as `reproduce` built it in code before its figures were study files.
struct OldPoint {
    setup: char,
    irs: bool,
    channel: IrsChannel,
    x: f64,
    scenario: Scenario,
}

impl OldPoint {
    fn key(&self) -> String {
        format!(
            "{}-{}-{}",
            self.setup,
            reproduce::curve_key(self.irs, self.channel),
            self.x
        )
    }
}

fn old_point(setup: char, irs: bool, channel: IrsChannel, x: f64, sets: &[String]) -> OldPoint {
    let mut sets = sets.to_vec();
    if irs {
        sets.push(format!("irs_channel=\"{}\"", channel.name()));
    }
    let preset = if setup == 'a' { "paper-a" } else { "paper-b" };
    let s = Scenario::preset(preset)
        .unwrap()
        .with_overrides(&sets)
        .unwrap();
    let scenario = if irs { s } else { s.without_irs() };
    OldPoint {
        setup,
        irs,
        channel,
        x,
        scenario,
    }
}

/// The oracle: the points `reproduce::points` listed before the figures became studies
/// (commit 36b79ee), in its order.
fn old_points(figure: Figure) -> Vec<OldPoint> {
    use IrsChannel::{FarField as Far, NearField as Near};
    let mut out = Vec::new();
    let four = |x: f64, sets: Vec<String>, out: &mut Vec<OldPoint>| {
        for setup in ['a', 'b'] {
            out.push(old_point(setup, true, Far, x, &sets));
            out.push(old_point(setup, false, Far, x, &sets));
            out.push(old_point(setup, true, Near, x, &sets));
        }
    };
    let elements = |mxs: &[u32], out: &mut Vec<OldPoint>| {
        for &mx in mxs {
            let size = [format!("irs_elements_x={mx}"), "irs_elements_z=10".into()];
            for setup in ['a', 'b'] {
                for channel in [Far, Near] {
                    out.push(old_point(setup, true, channel, (mx * 10) as f64, &size));
                }
            }
        }
    };
    match figure {
        Figure::Fig2 => {
            four(0.0, Vec::new(), &mut out);
            out.retain(|p| p.channel == Far);
        }
        Figure::Fig3 => (0..=8).for_each(|i| {
            let pj = 20.0 + 2.5 * i as f64;
            four(pj, vec![format!("jammer_power_dbm={pj}")], &mut out);
        }),
        Figure::Fig4 => {
            elements(&[3, 5, 10, 15, 20, 30, 40], &mut out);
            for setup in ['a', 'b'] {
                out.push(old_point(setup, false, Far, 0.0, &[]));
            }
        }
        Figure::NearField => elements(&[15, 60, 120, 240], &mut out),
        Figure::PhaseBits => {
            for setup in ['a', 'b'] {
                out.push(old_point(setup, true, Far, 0.0, &[]));
                for bits in 1..=8 {
                    let b = [format!("irs_phase_bits={bits}")];
                    out.push(old_point(setup, true, Far, f64::from(bits), &b));
                }
            }
        }
        Figure::Fig5 => (0..=8).for_each(|i| {
            let p = 10.0 + 2.0 * i as f64;
            four(p, vec![format!("avg_power_dbm={p}")], &mut out);
        }),
        // Born a study: no code-built points to compare with (see the test below).
        Figure::Practical => {}
        Figure::Robust => {} // beyond that code
    }
    out
}

/// The practical figure's study: per setup and β_min, the design optimized under the law
/// (the preset with `irs_amplitude = "practical"` and that β_min) and the ideal design (the
/// preset itself, the law's keys absent), which is then scored under the law.
#[test]
fn the_practical_study_solves_each_law_and_the_ideal_design() {
    use irs_uav::scenario::IrsAmplitude;
    use irs_uav::study::file::DesignKind;
    let study = reproduce::study(Figure::Practical).unwrap();
    let units = study.units();
    assert_eq!(units.len(), 2 * 5 * 2);
    for u in &units {
        let (scenario, _) = study.scenario(u).unwrap();
        let law = study.point_scenario(u).unwrap();
        assert_eq!(law.irs_amplitude, IrsAmplitude::Practical);
        let preset = Scenario::preset(study.base_name(u.point)).unwrap();
        match u.design {
            DesignKind::Irs => assert_eq!(scenario, law),
            DesignKind::IrsIdealDesign => {
                assert!(u.design.rescored());
                assert_eq!(scenario, preset);
            }
            other => panic!("unexpected design {other:?}"),
        }
        assert_eq!(
            Scenario {
                irs_amplitude: IrsAmplitude::Ideal,
                irs_amplitude_min: None,
                ..law
            },
            preset
        );
    }
}

/// The key and scenario of every solve of a figure's study, worked out here from the
/// study's own description (base name, design, swept value), not by `reproduce`.
fn study_points(figure: Figure, study: &Study) -> Vec<(String, Scenario)> {
    study
        .units()
        .iter()
        .map(|u| {
            let (scenario, _) = study.scenario(u).unwrap();
            let setup = study.base_name(u.point).strip_prefix("paper-").unwrap();
            let x = match figure.x_key() {
                None => 0.0,
                Some("elements") => scenario.elements() as f64,
                Some(key) => study
                    .value(u.point, key)
                    .unwrap()
                    .as_float()
                    .unwrap_or_else(|| {
                        study.value(u.point, key).unwrap().as_integer().unwrap_or(0) as f64
                    }),
            };
            (format!("{setup}-{}-{x}", u.design.name()), scenario)
        })
        .collect()
}

/// Each shipped study resolves to exactly the points `reproduce` solved in code: the same
/// keys, each with the same scenario, and (once `reproduce` has put Fig. 4's repeated w/o-IRS
/// point after the others) in the same order. The grid solves that design at every M (the
/// same scenario each time, M = 0), where the code solved it once.
#[test]
fn every_shipped_study_resolves_to_the_points_reproduce_solved() {
    let mut total = 0;
    for figure in Figure::ALL.into_iter().filter(|&f| f != Figure::Practical) {
        if figure == Figure::Robust {
            continue; // no solve of the code before the studies: checked below
        }
        let study = reproduce::study(figure).unwrap();
        let mut new: Vec<(String, Scenario)> = Vec::new();
        let mut repeated: Vec<(String, Scenario)> = Vec::new();
        for (key, scenario) in study_points(figure, &study) {
            let Some((_, first)) = new.iter().chain(&repeated).find(|(k, _)| *k == key) else {
                new.push((key, scenario));
                continue;
            };
            assert_eq!(*first, scenario, "{figure:?} {key} repeated");
            if let Some(i) = new.iter().position(|(k, _)| *k == key) {
                repeated.push(new.remove(i));
            }
        }
        new.extend(repeated);
        let old = old_points(figure);
        total += old.len();
        let extra = if figure == Figure::Fig4 { 12 } else { 0 };
        assert_eq!(study.units().len(), old.len() + extra, "{figure:?}");
        let old_keys: Vec<String> = old.iter().map(OldPoint::key).collect();
        let new_keys: Vec<String> = new.iter().map(|(k, _)| k.clone()).collect();
        assert_eq!(new_keys, old_keys, "{figure:?}");
        for (p, (key, scenario)) in old.iter().zip(&new) {
            assert_eq!(p.scenario, *scenario, "{figure:?} {key}");
        }
    }
    assert_eq!(total, 176);
}

/// The robust figure's study: both setups × three radii × three objectives, every point its
/// own scenario (the nominal design at each R included: it is scored at that R).
#[test]
fn the_robust_study_solves_three_designs_at_three_radii_in_both_setups() {
    let study = reproduce::study(Figure::Robust).unwrap();
    let units = study.units();
    assert_eq!(units.len(), 18);
    let scenarios: Vec<Scenario> = units.iter().map(|u| study.scenario(u).unwrap().0).collect();
    for (i, a) in scenarios.iter().enumerate() {
        assert!(a.jammer_position_error_m.is_some());
        assert!(
            scenarios[i + 1..].iter().all(|b| b != a),
            "point {i} repeated"
        );
    }
    assert!(
        study
            .jammer_error
            .is_some_and(|j| j.seed != scenarios[0].robust_draw_seed())
    );
}
