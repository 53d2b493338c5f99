//! A design scored with the jammer away from where it was designed for
//! (`irs-uav evaluate --jammer-error-m`): the draws, their scores and the statistics.

use irs_uav::backend::cpu::CpuKernels;
use irs_uav::evaluate::{evaluate, jammer_error};
use irs_uav::{Scenario, SolveOptions, solve};

fn solved(preset: &str) -> (Scenario, irs_uav::Design) {
    let scenario = Scenario::preset(preset).unwrap();
    let solution = solve(&scenario, &CpuKernels::new(), &SolveOptions::default()).unwrap();
    (scenario, solution.design)
}

#[test]
fn zero_radius_gives_the_nominal_ee() {
    let (scenario, design) = solved("paper-a");
    let report = jammer_error(&scenario, &design, 0.0, 20, 3).unwrap();
    for v in [
        report.mean_bits_per_j,
        report.p5_bits_per_j,
        report.min_bits_per_j,
        report.max_bits_per_j,
    ] {
        // The same f64 evaluation, summed over identical draws: equal to rounding.
        assert!((v - report.nominal_bits_per_j).abs() <= 1e-12 * v);
    }
}

#[test]
fn each_draw_lies_in_the_disc_and_scores_as_evaluate_does() {
    // Independent recomputation: the scenario with the drawn jammer, through the same
    // validation and exact evaluation a user gets from `evaluate --set jammer_position=…`.
    for preset in irs_uav::scenario::PRESETS {
        let (scenario, design) = solved(preset);
        let radius = 5.0;
        let report = jammer_error(&scenario, &design, radius, 30, 7).unwrap();
        let centre = scenario.jammer_position.unwrap();
        for (p, ee) in &report.draws {
            let p = &p[0];
            assert!(irs_uav::geometry::distance(p, &centre) <= radius * (1.0 + 1e-12));
            assert_eq!(p[2], centre[2], "the draw stays at the jammer's height");
            let moved = Scenario {
                jammer_position: Some(*p),
                ..scenario.clone()
            };
            let again = evaluate(&moved, design.clone(), irs_uav::Baseline::None).unwrap();
            assert_eq!(again.metrics.energy_efficiency_bits_per_j, *ee);
        }
        let mut sorted: Vec<f64> = report.draws.iter().map(|d| d.1).collect();
        sorted.sort_by(f64::total_cmp);
        // Nearest rank: the ⌈0.05 · 30⌉ = 2nd smallest.
        assert_eq!(report.p5_bits_per_j, sorted[1]);
        assert_eq!(report.min_bits_per_j, sorted[0]);
        assert_eq!(report.max_bits_per_j, sorted[29]);
        assert!(report.min_bits_per_j <= report.mean_bits_per_j);
        assert!(report.mean_bits_per_j <= report.max_bits_per_j);
    }
}

#[test]
fn draws_are_uniform_on_the_disc_and_seeded() {
    // Uniform on a disc of radius R: E[r] = 2R/3 and P(r ≤ R/2) = 1/4. With 4 000 draws the
    // standard errors are 0.004 R and 0.007; the test allows about four of them.
    let (scenario, design) = solved("paper-a");
    let radius = 10.0;
    let report = jammer_error(&scenario, &design, radius, 4000, 11).unwrap();
    let r: Vec<f64> = report
        .draws
        .iter()
        .map(|(p, _)| irs_uav::geometry::distance(&p[0], &scenario.jammer_position.unwrap()))
        .collect();
    let mean = r.iter().sum::<f64>() / r.len() as f64;
    assert!(
        (mean - 2.0 * radius / 3.0).abs() < 0.015 * radius,
        "mean r {mean}"
    );
    let inner = r.iter().filter(|&&x| x <= radius / 2.0).count() as f64 / r.len() as f64;
    assert!((inner - 0.25).abs() < 0.03, "share within R/2: {inner}");
    let again = jammer_error(&scenario, &design, radius, 4000, 11).unwrap();
    assert_eq!(report.draws, again.draws);
    let other = jammer_error(&scenario, &design, radius, 4000, 12).unwrap();
    assert_ne!(report.draws, other.draws);
}

#[test]
fn bad_radius_or_no_samples_is_invalid_input() {
    let (scenario, design) = solved("paper-b");
    for (r, n) in [(-1.0, 10), (f64::NAN, 10), (1.0, 0)] {
        let err = jammer_error(&scenario, &design, r, n, 1).unwrap_err();
        assert!(err.is_invalid_input(), "{err}");
    }
}

#[test]
fn draws_that_miss_a_demand_are_counted_not_refused() {
    // Setup (b) with a 2 Mbit demand per device: its design meets every demand at the
    // nominal jammer, and a jammer moved by centimetres breaks the null it relies on, so
    // some draws miss one. The evaluation scores every draw (the design is flown as it is)
    // and counts the draws that meet every demand, recomputed here from `evaluate`'s
    // per-draw report. R = 0: every draw is the nominal jammer, all meet them. Without
    // demands: no count. Planted bug (the count of draws that miss): fails.
    let s = Scenario::preset("paper-b")
        .unwrap()
        .with_overrides(&["min_throughput_bits=2e6"])
        .unwrap();
    let design = solve(&s, &CpuKernels::new(), &SolveOptions::default())
        .unwrap()
        .design;
    let at_zero = jammer_error(&s, &design, 0.0, 8, 1).unwrap();
    assert_eq!(at_zero.demands_met, Some(8));
    let report = jammer_error(&s, &design, 0.01, 64, 1).unwrap();
    let met = report.demands_met.expect("a count with demands");
    let recount = report
        .draws
        .iter()
        .filter(|(p, _)| {
            let jammers = s
                .jammer_list()
                .iter()
                .zip(p)
                .map(|(j, &position)| irs_uav::scenario::Jammer { position, ..*j })
                .collect();
            let moved = s.with_jammers(jammers);
            irs_uav::model::exact_metrics(&moved, &irs_uav::model::Links::new(&moved), &design)
                .is_ok()
        })
        .count();
    assert_eq!(met, recount);
    assert!(0 < met && met < 64, "{met} of 64 draws meet every demand");
    assert!(
        report
            .summary()
            .contains(&format!("every demand met in {met} of 64"))
    );
    let (plain, plain_design) = solved("paper-b");
    let none = jammer_error(&plain, &plain_design, 0.01, 8, 1).unwrap();
    assert_eq!(none.demands_met, None);
}
