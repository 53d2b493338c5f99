//! Robust designs against jammer-position error (docs/robust.md): the scenario keys, the
//! weighted phase MM and water-filling against independent oracles, and a small robust solve.

use irs_uav::backend::cpu::CpuKernels;
use irs_uav::model::Links;
use irs_uav::model::channel::Source;
use irs_uav::scenario::RobustObjective;
use irs_uav::solve::robust::{TrainingDraws, power, score, slot};
use irs_uav::{Scenario, SolveOptions, solve};
use rand::{Rng, SeedableRng};

/// Setup (b) with a small IRS (M = 4 × 3) and a 1 m error, S draws: cheap, and with the
/// jammer's null as fragile as in the paper's array.
fn small(objective: &str, samples: u32) -> Scenario {
    Scenario::preset("paper-b")
        .unwrap()
        .with_overrides(&[
            "irs_elements_x=4".to_string(),
            "irs_elements_z=3".to_string(),
            "jammer_position_error_m=1.0".to_string(),
            format!("robust_objective={objective}"),
            format!("robust_samples={samples}"),
        ])
        .unwrap()
}

/// The weighted rate Σ_s μ_s log2(1 + p g_k / (p_j g_j^s + σ²)) recomputed from each draw's
/// `Links::gain` (the exact model's per-link gain), independently of `slot`.
fn oracle_rate(
    draws: &TrainingDraws,
    uav: &[f64; 3],
    k: usize,
    p: f64,
    w: &[f64],
    th: &[f64],
) -> f64 {
    draws
        .links
        .iter()
        .zip(w)
        .map(|(l, w)| {
            let g = l.gain(Source::Device(k), uav, th);
            w * (1.0 + l.sinr(p, g, l.jamming_w(uav, th))).log2()
        })
        .sum()
}

/// A random slot of [`small`]'s area for trial `trial`: the UAV's position, the device, its
/// power and the weights of 12 draws (worst-case-like on the later trials, uniform on the
/// first).
fn random_slot(
    rng: &mut rand_chacha::ChaCha12Rng,
    trial: usize,
    devices: usize,
) -> ([f64; 3], usize, f64, Vec<f64>) {
    let uav = [
        180.0 + 40.0 * rng.gen_range(0.0..1.0),
        80.0 + 40.0 * rng.gen_range(0.0..1.0),
        100.0,
    ];
    let k = trial % devices;
    let p = 0.05 + 0.3 * rng.gen_range(0.0..1.0);
    let raw: Vec<f64> = (0..12)
        .map(|_| rng.gen_range(0.0f64..1.0).powi(trial as i32))
        .collect();
    let total: f64 = raw.iter().sum();
    (uav, k, p, raw.iter().map(|r| r / total).collect())
}

#[test]
fn the_scenario_keys_validate_and_round_trip() {
    let s = small("worst", 8);
    assert_eq!(s.robust_objective, RobustObjective::Worst);
    assert_eq!(s.robust_sample_count(), 8);
    let text = s.to_toml_string();
    assert_eq!(Scenario::from_toml_str(&text).unwrap(), s);
    // The default writes none of the keys: a nominal scenario's TOML is what it was.
    let nominal = Scenario::preset("paper-b").unwrap();
    assert!(!nominal.to_toml_string().contains("robust"));
    for bad in [
        "robust_objective=best",
        "robust_samples=0",
        "jammer_position_error_m=-1",
        "robust_seed=-2",
    ] {
        let err = nominal.with_overrides(&[bad]);
        let key = bad.split('=').next().unwrap();
        assert!(
            err.as_ref().is_err_and(|e| e.to_string().contains(key)),
            "{bad}: {err:?}"
        );
    }
}

#[test]
fn training_draws_are_evaluates_draws() {
    // The same stream as `evaluate --jammer-error-m R --samples S --seed X`.
    let s = small("mean", 16);
    let draws = TrainingDraws::new(&s, false).unwrap();
    let design = solve(
        &s.with_overrides(&["robust_objective=nominal"]).unwrap(),
        &CpuKernels::new(),
        &SolveOptions::default(),
    )
    .unwrap()
    .design;
    let report = irs_uav::evaluate::jammer_error(&s, &design, 1.0, 16, 1).unwrap();
    assert_eq!(report.draws.len(), 16);
    for (d, (p, _)) in draws.positions.iter().zip(&report.draws) {
        assert_eq!(d, p);
    }
    // Scored on its draws, the design's per-draw EE is evaluate's, to rounding (the same
    // f64 evaluation in another order).
    let sc = score(&s, &draws, RobustObjective::Mean, &design);
    let mean = report.draws.iter().map(|d| d.1).sum::<f64>() / 16.0;
    assert!((sc.mean_bits_per_j - mean).abs() <= 1e-12 * mean);
    // The held-out draws are the next 16 of the stream, none of the training ones.
    let held = TrainingDraws::new(&s, true).unwrap();
    let all = irs_uav::model::jammer_draws::draw_positions(&s.jammer_list(), 1.0, 32, 1);
    assert_eq!(held.positions, all[16..]);
    let c = s.jammer_position.unwrap();
    assert!(
        all.iter()
            .all(|p| irs_uav::geometry::distance(&p[0], &c) <= 1.0 + 1e-12)
    );
}

#[test]
fn each_phase_step_raises_the_exact_weighted_rate() {
    let s = small("mean", 12);
    let draws = TrainingDraws::new(&s, false).unwrap();
    let mut rng = rand_chacha::ChaCha12Rng::seed_from_u64(5);
    let m = s.elements();
    for trial in 0..6 {
        let (uav, k, p, w) = random_slot(&mut rng, trial, s.devices());
        let ch = slot::SlotChannels::new(&draws.links, &draws.gram, &uav);
        let start: Vec<f64> = (0..m)
            .map(|_| rng.gen_range(0.0..std::f64::consts::TAU))
            .collect();
        let mut previous = oracle_rate(&draws, &uav, k, p, &w, &start);
        let mut phases = start;
        for step in 0..40 {
            let steps = slot::PhaseSteps {
                max_steps: 1,
                tolerance: 0.0,
            };
            let (next, value) = slot::optimize_phases(&ch, k, p, &w, &phases, steps);
            let exact = oracle_rate(&draws, &uav, k, p, &w, &next);
            // The returned value is the exact rate of the returned phases (one f64 model,
            // summed in another order: 1e-12 relative).
            assert!(
                (value - exact).abs() <= 1e-12 * exact,
                "trial {trial} step {step}: {value} vs {exact}"
            );
            // MM: never below the previous step, to rounding.
            assert!(
                exact >= previous * (1.0 - 1e-12),
                "trial {trial} step {step}: {exact} < {previous}"
            );
            previous = exact;
            phases = next;
        }
        // The converged MM is a local maximum: no single element's phase moved by ±0.05 rad
        // raises the rate by more than rounding.
        let (best, value) = slot::optimize_phases(
            &ch,
            k,
            p,
            &w,
            &phases,
            slot::PhaseSteps {
                max_steps: 5000,
                tolerance: 1e-14,
            },
        );
        for i in 0..m {
            for d in [-0.05, 0.05] {
                let mut moved = best.clone();
                moved[i] += d;
                let other = oracle_rate(&draws, &uav, k, p, &w, &moved);
                assert!(
                    other <= value * (1.0 + 1e-6),
                    "trial {trial}: element {i} {d}: {other} > {value}"
                );
            }
        }
    }
}

#[test]
fn discrete_phase_steps_raise_the_exact_weighted_rate() {
    // b-bit phases and the practical law: the phases range over L levels θ = 2π l / L.
    // Every step returns phases on the levels whose exact rate (the oracle, `Links::gain`
    // under the law) is the returned value and never below the previous step's; on the 2^b
    // grid the converged result is a local maximum over single-element changes (its sweeps
    // scan every level). Planted bugs (ratios without the law's amplitude; no sweeps on the
    // grid): fail.
    let cases: [(&[&str], usize, bool); 4] = [
        (&["irs_phase_bits=2"], 4, true),
        (&["irs_phase_bits=3"], 8, true),
        (
            &["irs_amplitude=\"practical\""],
            irs_uav::model::amplitude::LEVELS,
            false,
        ),
        (
            &["irs_amplitude=\"practical\"", "irs_phase_bits=2"],
            4,
            true,
        ),
    ];
    let mut rng = rand_chacha::ChaCha12Rng::seed_from_u64(11);
    for (overrides, levels, grid) in cases {
        // M = 8 × 6: enough elements that the MM alone stops short of a local maximum.
        let s = small("mean", 12)
            .with_overrides(overrides)
            .unwrap()
            .with_overrides(&["irs_elements_x=8", "irs_elements_z=6"])
            .unwrap();
        let draws = TrainingDraws::new(&s, false).unwrap();
        let m = s.elements();
        let step = std::f64::consts::TAU / levels as f64;
        let on_levels = |th: &[f64]| {
            th.iter().all(|&t| {
                let l = t / step;
                (l - l.round()).abs() < 1e-9 && (0.0..levels as f64).contains(&l.round())
            })
        };
        for trial in 0..4 {
            let (uav, k, p, w) = random_slot(&mut rng, trial, s.devices());
            let ch = slot::SlotChannels::new(&draws.links, &draws.gram, &uav);
            let mut phases: Vec<f64> = (0..m)
                .map(|_| rng.gen_range(0..levels) as f64 * step)
                .collect();
            let mut previous = oracle_rate(&draws, &uav, k, p, &w, &phases);
            let label = format!("{overrides:?} trial {trial}");
            for step_no in 0..30 {
                let one = slot::PhaseSteps {
                    max_steps: 1,
                    tolerance: 0.0,
                };
                let (next, value) = slot::optimize_phases(&ch, k, p, &w, &phases, one);
                assert!(on_levels(&next), "{label} step {step_no}: {next:?}");
                let exact = oracle_rate(&draws, &uav, k, p, &w, &next);
                // One f64 model summed in another order: 1e-12 relative.
                assert!(
                    (value - exact).abs() <= 1e-12 * exact,
                    "{label} step {step_no}: {value} vs {exact}"
                );
                // The per-draw ratios the schedule block uses give the same rate.
                let from_ratios = slot::weighted_rate(&ch.ratios(k, &next), &w, p);
                assert!(
                    (from_ratios - exact).abs() <= 1e-12 * exact,
                    "{label} step {step_no}: ratios {from_ratios} vs {exact}"
                );
                assert!(
                    exact >= previous * (1.0 - 1e-12),
                    "{label} step {step_no}: {exact} < {previous}"
                );
                previous = exact;
                phases = next;
            }
            if !grid {
                continue;
            }
            let converged = slot::PhaseSteps {
                max_steps: 5000,
                tolerance: 1e-14,
            };
            let (best, value) = slot::optimize_phases(&ch, k, p, &w, &phases, converged);
            for i in 0..m {
                for l in 0..levels {
                    let mut moved = best.clone();
                    moved[i] = l as f64 * step;
                    let other = oracle_rate(&draws, &uav, k, p, &w, &moved);
                    assert!(
                        other <= value * (1.0 + 1e-12),
                        "{label}: element {i} to level {l}: {other} > {value}"
                    );
                }
            }
        }
    }
}

#[test]
fn robust_solves_compose_with_b_bit_phases_and_the_practical_law() {
    // A mean-robust solve under 2-bit phases and under the practical law: feasible (the
    // solve checks the phase grid), never worse in sample or held out than the nominal
    // design, and its record is the exact score of the design it returns.
    for overrides in [
        &["irs_phase_bits=2"][..],
        &["irs_amplitude=\"practical\""][..],
    ] {
        let s = small("mean", 8).with_overrides(overrides).unwrap();
        let solution = solve(&s, &CpuKernels::new(), &SolveOptions::default()).unwrap();
        irs_uav::model::feasibility::check(&s, &solution.design).unwrap();
        let r = solution.robust.as_ref().expect("a robust record");
        assert!(r.in_sample_bits_per_j >= r.nominal_design_in_sample_bits_per_j);
        assert!(r.held_out_bits_per_j >= r.nominal_design_held_out_bits_per_j);
        let draws = TrainingDraws::new(&s, false).unwrap();
        let again = score(&s, &draws, s.robust_objective, &solution.design);
        assert!(
            (again.objective_bits_per_j - r.in_sample_bits_per_j).abs()
                <= 1e-12 * r.in_sample_bits_per_j,
            "{overrides:?}"
        );
    }
}

#[test]
fn weighted_water_filling_is_the_nominal_one_for_one_draw_and_optimal_for_many() {
    let mut rng = rand_chacha::ChaCha12Rng::seed_from_u64(9);
    for _ in 0..20 {
        let n = rng.gen_range(1..12);
        let ratios: Vec<f64> = (0..n)
            .map(|_| 10f64.powf(rng.gen_range(-1.0..3.0)))
            .collect();
        let budget = rng.gen_range(0.01..0.4) * n as f64;
        let p_max = 0.4;
        let one: Vec<Vec<f64>> = ratios.iter().map(|&r| vec![r]).collect();
        let robust = power::weighted_water_fill(&one, &[1.0], budget, p_max);
        let nominal = irs_uav::solve::power::water_fill(&ratios, budget, p_max).powers;
        for (a, b) in robust.iter().zip(&nominal) {
            // Bisection to the rounding of the water level: 1e-9 of p_max.
            assert!((a - b).abs() <= 1e-9 * p_max, "{robust:?} vs {nominal:?}");
        }
        // Three draws: within the budget and the cap, and no transfer of power between two
        // slots raises the weighted rate (the KKT conditions of the concave problem).
        let many: Vec<Vec<f64>> = (0..n)
            .map(|_| {
                (0..3)
                    .map(|_| 10f64.powf(rng.gen_range(-1.0..3.0)))
                    .collect()
            })
            .collect();
        let w = [0.5, 0.3, 0.2];
        let p = power::weighted_water_fill(&many, &w, budget, p_max);
        assert!(p.iter().sum::<f64>() <= budget * (1.0 + 1e-12));
        assert!(p.iter().all(|&x| (0.0..=p_max).contains(&x)));
        let value = |p: &[f64]| -> f64 {
            p.iter()
                .zip(&many)
                .map(|(p, r)| slot::weighted_rate(r, &w, *p))
                .sum()
        };
        let v = value(&p);
        let d = 1e-4 * p_max;
        for a in 0..n {
            for b in 0..n {
                let mut q = p.clone();
                q[a] += d;
                q[b] -= d;
                if a != b && q[a] <= p_max && q[b] >= 0.0 {
                    assert!(value(&q) <= v + 1e-9 * v.abs(), "moving power {b} -> {a}");
                }
            }
        }
    }
}

#[test]
fn a_robust_solve_never_does_worse_in_sample_than_the_nominal_design() {
    for objective in ["mean", "worst"] {
        let s = small(objective, 8);
        let options = SolveOptions::default();
        let solution = solve(&s, &CpuKernels::new(), &options).unwrap();
        let r = solution.robust.as_ref().expect("a robust record");
        assert_eq!(r.objective.name(), objective);
        assert_eq!(r.samples, 8);
        // Blocks are kept only when the exact in-sample objective rises.
        assert!(r.in_sample_bits_per_j >= r.nominal_design_in_sample_bits_per_j);
        // ... and never does worse on the held-out draws either.
        assert!(r.held_out_bits_per_j >= r.nominal_design_held_out_bits_per_j);
        let held = TrainingDraws::new(&s, true).unwrap();
        let on_held = score(&s, &held, s.robust_objective, &solution.design);
        assert_eq!(on_held.objective_bits_per_j, r.held_out_bits_per_j);
        assert!(
            r.objective_history_bits_per_j
                .windows(2)
                .all(|w| w[1] >= w[0])
        );
        // The record is the exact score of the returned design on the same draws.
        let draws = TrainingDraws::new(&s, false).unwrap();
        let again = score(&s, &draws, s.robust_objective, &solution.design);
        assert!(
            (again.objective_bits_per_j - r.in_sample_bits_per_j).abs()
                <= 1e-12 * r.in_sample_bits_per_j
        );
        // The metrics are the nominal ones, as for any design.
        let nominal = irs_uav::model::exact_metrics(&s, &Links::new(&s), &solution.design).unwrap();
        assert_eq!(nominal, solution.metrics);
        let json = irs_uav::output::solution_json(&solution);
        assert_eq!(json["robust"]["objective"], objective);
        assert!(json["robust"]["in_sample_bits_per_j"].as_f64().unwrap() > 0.0);
    }
    // The nominal objective writes no robust record.
    let plain = solve(
        &small("nominal", 8),
        &CpuKernels::new(),
        &SolveOptions::default(),
    )
    .unwrap();
    assert!(plain.robust.is_none());
    assert!(
        irs_uav::output::solution_json(&plain)
            .get("robust")
            .is_none()
    );
}

#[test]
fn with_no_error_the_robust_objectives_are_the_nominal_ee() {
    // R = 0: every draw is the nominal jammer, so both objectives equal the nominal EE.
    let s = small("worst", 4)
        .with_overrides(&["jammer_position_error_m=0"])
        .unwrap();
    let draws = TrainingDraws::new(&s, false).unwrap();
    let design = solve(&s, &CpuKernels::new(), &SolveOptions::default()).unwrap();
    let sc = score(&s, &draws, RobustObjective::Worst, &design.design);
    let ee = design.metrics.energy_efficiency_bits_per_j;
    assert!((sc.worst_bits_per_j - ee).abs() <= 1e-12 * ee);
    assert!((sc.mean_bits_per_j - ee).abs() <= 1e-12 * ee);
}

/// The out-of-sample targets of docs/robust.md, setup (b), default S = 64, scored on 400
/// fresh draws (seed 7; the training seed is 1): the mean-robust design's mean at least the
/// nominal design's at every R, ×1.1 at 1 m and above what re-optimizing the phases alone
/// gave (×1.00, ×1.04, ×1.17); the worst-robust design's 5th percentile at least the nominal
/// design's at every R. The figures are deterministic (no thread-count dependence), so the
/// comparisons are exact. About a minute: heavy suite.
#[test]
#[ignore]
fn robust_designs_meet_the_out_of_sample_targets_in_setup_b() {
    let base = Scenario::preset("paper-b").unwrap();
    let options = SolveOptions::default();
    let nominal = solve(&base, &CpuKernels::new(), &options).unwrap().design;
    for (radius, phases_only) in [(0.01, 1.00), (0.1, 1.04), (1.0, 1.17)] {
        let with = |objective: &str| {
            let s = base
                .with_overrides(&[
                    format!("jammer_position_error_m={radius}"),
                    format!("robust_objective={objective}"),
                ])
                .unwrap();
            solve(&s, &CpuKernels::new(), &options).unwrap().design
        };
        let score = |design: &irs_uav::Design| {
            irs_uav::evaluate::jammer_error(&base, design, radius, 400, 7).unwrap()
        };
        let (n, mean, worst) = (score(&nominal), score(&with("mean")), score(&with("worst")));
        let ratio = mean.mean_bits_per_j / n.mean_bits_per_j;
        assert!(ratio >= 1.0, "R = {radius}: mean design ×{ratio}");
        assert!(
            ratio >= phases_only,
            "R = {radius}: ×{ratio} < phases only ×{phases_only}"
        );
        if radius == 1.0 {
            assert!(ratio >= 1.1, "R = 1 m: ×{ratio}");
        }
        assert!(
            worst.p5_bits_per_j >= n.p5_bits_per_j,
            "R = {radius}: worst design's p5 {} < {}",
            worst.p5_bits_per_j,
            n.p5_bits_per_j
        );
    }
}

/// The robust objectives under 3-bit phases and under the practical law, setup (b) at
/// R = 1 m, scored as above (400 draws, seed 7): the mean-robust design's mean at least 1.1 ×
/// the nominal design's (measured ×1.24 and ×1.23), the worst-robust design's 5th percentile
/// at least the nominal design's (measured 2.53 against 2.00 and 3.21 against 2.05 kbit/J).
/// Deterministic, so the comparisons are exact. About 30 s: heavy suite.
#[test]
#[ignore]
fn robust_designs_beat_the_nominal_one_under_b_bit_phases_and_the_practical_law() {
    let options = SolveOptions::default();
    for law in ["irs_phase_bits=3", "irs_amplitude=\"practical\""] {
        let base = Scenario::preset("paper-b")
            .unwrap()
            .with_overrides(&[law])
            .unwrap();
        let with = |objective: &str| {
            let s = base
                .with_overrides(&[
                    "jammer_position_error_m=1.0".to_string(),
                    format!("robust_objective={objective}"),
                ])
                .unwrap();
            solve(&s, &CpuKernels::new(), &options).unwrap().design
        };
        let score = |design: &irs_uav::Design| {
            irs_uav::evaluate::jammer_error(&base, design, 1.0, 400, 7).unwrap()
        };
        let (n, mean, worst) = (
            score(&with("nominal")),
            score(&with("mean")),
            score(&with("worst")),
        );
        let ratio = mean.mean_bits_per_j / n.mean_bits_per_j;
        assert!(ratio >= 1.1, "{law}: mean design ×{ratio}");
        assert!(
            worst.p5_bits_per_j >= n.p5_bits_per_j,
            "{law}: worst design's p5 {} < {}",
            worst.p5_bits_per_j,
            n.p5_bits_per_j
        );
    }
}
