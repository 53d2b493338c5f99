//! The sweep machinery on a reduced scenario (N = 10 slots): resume, failures, atomic
//! outputs and the plot files.

use std::path::{Path, PathBuf};

use irs_uav::SolveOptions;
use irs_uav::backend::cpu::CpuKernels;
use irs_uav::reproduce::{self, Figure, Point, RunOptions, plots, report};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("irs-uav-repro-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// The figure's own points, with 2 s slots (N = 10) to keep the test quick.
fn reduced(figure: Figure) -> Vec<Point> {
    reproduce::points(figure)
        .into_iter()
        .map(|mut p| {
            p.scenario = p
                .scenario
                .and_then(|s| s.with_overrides(&["slot_s=2"]).map_err(|e| e.to_string()));
            p
        })
        .collect()
}

fn options(out: &Path, resume: bool, stop_after: Option<usize>) -> RunOptions {
    RunOptions {
        out: out.to_path_buf(),
        resume,
        solve: SolveOptions {
            max_iterations: 4,
            ..Default::default()
        },
        progress: false,
        stop_after,
    }
}

#[test]
fn resumed_sweep_gives_the_same_csv_as_an_uninterrupted_one() {
    let pts = reduced(Figure::Fig3);
    let whole = temp_dir("whole");
    let (all, complete) =
        reproduce::run_sweep("fig3", &pts, &CpuKernels, &options(&whole, false, None)).unwrap();
    assert!(complete);
    let all: Vec<_> = all.into_iter().map(Option::unwrap).collect();
    let expected = report::sweep_csv(&all, "jammer_power_dbm");

    let parts = temp_dir("parts");
    let (first, complete) =
        reproduce::run_sweep("fig3", &pts, &CpuKernels, &options(&parts, false, Some(7))).unwrap();
    assert!(!complete);
    assert_eq!(first.iter().flatten().count(), 7);
    // the interruption left 7 lines behind; a torn last line must not break the resume
    let cache = parts.join(".cache/fig3.jsonl");
    let mut text = std::fs::read_to_string(&cache).unwrap();
    assert_eq!(text.lines().count(), 7);
    text.push_str("{\"key\": \"a-irs-");
    std::fs::write(&cache, text).unwrap();
    let (second, complete) =
        reproduce::run_sweep("fig3", &pts, &CpuKernels, &options(&parts, true, Some(10))).unwrap();
    assert!(!complete);
    assert_eq!(second.iter().flatten().count(), 17);
    let (rest, complete) =
        reproduce::run_sweep("fig3", &pts, &CpuKernels, &options(&parts, true, None)).unwrap();
    assert!(complete);
    let rest: Vec<_> = rest.into_iter().map(Option::unwrap).collect();
    assert_eq!(report::sweep_csv(&rest, "jammer_power_dbm"), expected);
}

#[test]
fn a_failing_point_is_reported_and_the_others_finish() {
    let mut pts = reduced(Figure::Fig2);
    pts[1].scenario = irs_uav::Scenario::preset("paper-a")
        .unwrap()
        .with_overrides(&["slot_s=0"])
        .map_err(|e| e.to_string());
    let out = temp_dir("failing");
    let (res, complete) =
        reproduce::run_sweep("fig2", &pts, &CpuKernels, &options(&out, false, None)).unwrap();
    assert!(complete);
    let res: Vec<_> = res.into_iter().map(Option::unwrap).collect();
    assert!(res[1].error.as_deref().unwrap().contains("slot_s"));
    assert!(res.iter().enumerate().all(|(i, r)| i == 1 || r.ok()));
    let csv = report::sweep_csv(&res, "x");
    assert_eq!(csv.lines().filter(|l| l.contains("failed")).count(), 1);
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
    let (results, failed) = reproduce::reproduce_points(
        &[Figure::Fig2],
        &reduced,
        &CpuKernels,
        &options(&out, false, None),
    )
    .unwrap();
    assert_eq!(failed, 0);
    assert!(results.contains_key(&Figure::Fig2));
    let csv = std::fs::read(out.join("fig2_trajectories.csv")).unwrap();
    let report_text = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    assert!(report_text.contains("Fig. 2"));
    // a rerun that stops after one point (an interruption) writes no figure files
    reproduce::reproduce_points(
        &[Figure::Fig2],
        &reduced,
        &CpuKernels,
        &options(&out, false, Some(1)),
    )
    .unwrap();
    assert_eq!(
        std::fs::read(out.join("fig2_trajectories.csv")).unwrap(),
        csv
    );
    assert!(!out.join("fig2_trajectories.tmp").exists());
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
    let opts = options(&out, false, None);
    let (fig2, _) =
        reproduce::run_sweep("fig2", &reduced(Figure::Fig2), &CpuKernels, &opts).unwrap();
    let fig2: Vec<_> = fig2.into_iter().map(Option::unwrap).collect();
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
    use irs_uav::scenario::IrsChannel;
    let pts: Vec<Point> = reduced(Figure::Fig3).into_iter().take(6).collect();
    let keys: Vec<String> = pts.iter().map(Point::key).collect();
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
    let out = temp_dir("exact");
    let (res, complete) =
        reproduce::run_sweep("fig3", &pts, &CpuKernels, &options(&out, false, None)).unwrap();
    assert!(complete);
    for r in res.into_iter().map(Option::unwrap) {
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
