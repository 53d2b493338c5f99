//! Full solves: feasibility of every returned design, monotone EE, the paper's orderings,
//! and the trajectory block's bound against the frozen-phase model it was derived from.

use std::sync::OnceLock;

use irs_uav::backend::cpu::CpuKernels;
use irs_uav::geometry::distance;
use irs_uav::model::channel::{Links, Source};
use irs_uav::model::metrics::slot_bits;
use irs_uav::model::propulsion;
use irs_uav::solve::trajectory::{self, DinkelbachSettings};
use irs_uav::{Baseline, Scenario, Solution, SolveOptions, solve};

use crate::common;

#[derive(Clone, Copy)]
enum Case {
    Irs,
    NoIrs,
    Straight,
    RandomPhases,
}

fn run(preset: &str, case: Case) -> Solution {
    let mut s = Scenario::preset(preset).unwrap();
    let mut options = SolveOptions::default();
    match case {
        Case::Irs => {}
        Case::NoIrs => s = s.without_irs(),
        Case::Straight => options.baseline = Baseline::StraightLine,
        Case::RandomPhases => options.baseline = Baseline::RandomPhases { seed: 9 },
    }
    solve(&s, &CpuKernels::new(), &options).unwrap()
}

fn solutions() -> &'static [(String, Solution)] {
    static ALL: OnceLock<Vec<(String, Solution)>> = OnceLock::new();
    ALL.get_or_init(|| {
        let mut out = Vec::new();
        for preset in ["paper-a", "paper-b"] {
            for (name, case) in [
                ("irs", Case::Irs),
                ("no-irs", Case::NoIrs),
                ("straight", Case::Straight),
                ("random-phases", Case::RandomPhases),
            ] {
                out.push((format!("{preset}/{name}"), run(preset, case)));
            }
        }
        out
    })
}

fn ee(name: &str) -> f64 {
    solutions()
        .iter()
        .find(|(n, _)| n == name)
        .map(|(_, s)| s.metrics.energy_efficiency_bits_per_j)
        .unwrap()
}

#[test]
fn every_solution_is_feasible_and_its_metrics_recompute() {
    for (name, sol) in solutions() {
        let s = &sol.scenario;
        let d = &sol.design;
        let n = s.slots();
        let k = s.devices();
        assert_eq!(d.trajectory.len(), n + 1, "{name}");
        assert_eq!(d.trajectory[0], s.start, "{name}");
        assert_eq!(d.trajectory[n], s.end, "{name}");
        for q in &d.trajectory {
            assert_eq!(q[2], s.altitude_m, "{name}: altitude");
        }
        // Speeds: the interior-point solution meets ‖Δq‖ ≤ V_max Δt to its 1e-7 tolerance.
        for v in propulsion::speeds_mps(&d.trajectory, s.slot_s) {
            assert!(v <= s.max_speed_mps * (1.0 + 1e-6), "{name}: speed {v}");
        }
        assert_eq!(d.schedule.len(), n);
        assert_eq!(d.power_w.len(), k);
        assert_eq!(d.irs_phases_rad.len(), n);
        for (slot, &dev) in d.schedule.iter().enumerate() {
            assert!(dev < k, "{name}: device index");
            for other in 0..k {
                let p = d.power_w[other][slot];
                if other == dev {
                    assert!((0.0..=s.max_power_w()).contains(&p), "{name}: power cap");
                } else {
                    assert_eq!(p, 0.0, "{name}: one device per slot");
                }
            }
            assert_eq!(d.irs_phases_rad[slot].len(), s.elements());
        }
        for dev in 0..k {
            let avg = d.power_w[dev].iter().sum::<f64>() / n as f64;
            // bisection on the water level stops within 1e-15 relative
            assert!(
                avg <= s.avg_power_w() * (1.0 + 1e-9),
                "{name}: average power {avg}"
            );
        }
        // Independent recomputation from the model, slot by slot.
        let links = Links::new(s);
        let bits: f64 = (0..n)
            .map(|slot| {
                let q = &d.trajectory[slot + 1];
                let theta = &d.irs_phases_rad[slot];
                let dev = d.schedule[slot];
                let g = links.gain(Source::Device(dev), q, theta);
                slot_bits(
                    s,
                    links.sinr(d.power_w[dev][slot], g, links.jamming_w(q, theta)),
                )
            })
            .sum();
        let energy = propulsion::flight_energy_j(&s.propulsion, &d.trajectory, s.slot_s);
        let m = &sol.metrics;
        assert!((m.throughput_bits - bits).abs() <= 1e-9 * bits, "{name}");
        assert!((m.energy_j - energy).abs() <= 1e-9 * energy, "{name}");
        assert!((m.energy_efficiency_bits_per_j - bits / energy).abs() <= 1e-9 * bits / energy);
    }
}

#[test]
fn energy_efficiency_never_decreases_across_iterations() {
    for (name, sol) in solutions() {
        assert!(sol.history.len() >= 2, "{name}: at least one iteration");
        for w in sol.history.windows(2) {
            assert!(
                w[1].energy_efficiency_bits_per_j >= w[0].energy_efficiency_bits_per_j,
                "{name}: EE fell at iteration {}",
                w[1].iteration
            );
        }
        let last = sol.history.last().unwrap();
        assert_eq!(
            last.energy_efficiency_bits_per_j,
            sol.metrics.energy_efficiency_bits_per_j
        );
    }
}

#[test]
fn the_papers_orderings_hold() {
    for preset in ["paper-a", "paper-b"] {
        let with = ee(&format!("{preset}/irs"));
        let without = ee(&format!("{preset}/no-irs"));
        let straight = ee(&format!("{preset}/straight"));
        let random = ee(&format!("{preset}/random-phases"));
        assert!(
            with > without,
            "{preset}: with IRS {with} vs w/o IRS {without}"
        );
        assert!(
            with > random,
            "{preset}: optimized phases {with} vs random {random}"
        );
        assert!(
            with >= straight,
            "{preset}: optimized {with} vs straight {straight}"
        );
    }
    // With the IRS the local jammer (b) is the easier one: the IRS cancels it.
    assert!(ee("paper-b/irs") > ee("paper-a/irs"));
    // Without the IRS the remote jammer (a) hurts less.
    assert!(ee("paper-a/no-irs") > ee("paper-b/no-irs"));
    // In setup (a) the optimized trajectory strictly beats the straight line; in setup (b)
    // with the IRS the straight line is already stationary (the paper's Fig. 2 shows a
    // straight flight there), so the optimized design may only tie it.
    assert!(ee("paper-a/irs") > ee("paper-a/straight") * 1.01);
}

/// EE of a trajectory under the frozen-phase model of the trajectory block, built here
/// from the definitions: g = |c1/d_direct + c2/d_irs|² with c frozen at q0.
fn frozen_model_ee(s: &Scenario, design: &irs_uav::Design, q_new: &[[f64; 3]]) -> f64 {
    let links = Links::new(s);
    let mut bits = 0.0;
    for slot in 0..s.slots() {
        let q0 = &design.trajectory[slot + 1];
        let q = &q_new[slot + 1];
        let theta = &design.irs_phases_rad[slot];
        let dev = design.schedule[slot];
        let frozen = |src: Source| {
            let mut h_ru = vec![num_complex::Complex64::new(0.0, 0.0); links.elements()];
            links.irs_uav(q0, &mut h_ru);
            let direct = links.direct(src, q0);
            let cascaded = links.total_channel(src, q0, &h_ru, theta) - direct;
            let c1 = direct * distance(links.position(src), q0);
            let c2 = cascaded * distance(&links.irs.position, q0);
            (c1 / distance(links.position(src), q) + c2 / distance(&links.irs.position, q))
                .norm_sqr()
        };
        let sinr = links.sinr(
            design.power_w[dev][slot],
            frozen(Source::Device(dev)),
            links
                .jammer_sources()
                .zip(&links.jammer_power_w)
                .map(|(j, p)| p * frozen(j))
                .sum(),
        );
        bits += slot_bits(s, sinr);
    }
    bits / propulsion::flight_energy_j(&s.propulsion, q_new, s.slot_s)
}

/// `s` solved with no iterations: the straight line with its first schedule, powers and
/// phases, where every solve starts.
fn start_of(s: &Scenario) -> Solution {
    let options = SolveOptions {
        max_iterations: 0,
        ..Default::default()
    };
    solve(s, &CpuKernels::new(), &options).unwrap()
}

#[test]
fn trajectory_surrogate_is_tight_and_a_lower_bound() {
    // The presets, and setup (a) with a second jammer beside the IRS (the bound then sums
    // each jammer's).
    let two = common::two_jammers();
    let cases = [
        ("paper-a", Scenario::preset("paper-a").unwrap()),
        ("paper-b", Scenario::preset("paper-b").unwrap()),
        ("two jammers", two),
    ];
    for (preset, s) in cases {
        let start = start_of(&s);
        let d = &start.design;
        let ee0 = start.metrics.energy_efficiency_bits_per_j;
        for radius in [2.0, 10.0, 30.0] {
            let p = trajectory::propose(
                &s,
                &Links::new(&s),
                d,
                radius,
                &DinkelbachSettings::default(),
                false,
            )
            .unwrap()
            .expect("the start moves bits");
            // Dinkelbach from the tight expansion point cannot end below it (solver tolerance).
            assert!(
                p.surrogate_ee >= ee0 * (1.0 - 1e-6),
                "{preset} r={radius}: {} < {ee0}",
                p.surrogate_ee
            );
            let frozen = frozen_model_ee(&s, d, &p.trajectory);
            assert!(
                frozen >= p.surrogate_ee * (1.0 - 1e-6),
                "{preset} r={radius}: bound {} > model {frozen}",
                p.surrogate_ee
            );
            for (a, b) in p.trajectory.iter().zip(&d.trajectory) {
                assert!(distance(a, b) <= radius * (1.0 + 1e-6), "trust region");
            }
            for v in propulsion::speeds_mps(&p.trajectory, s.slot_s) {
                assert!(v <= s.max_speed_mps * (1.0 + 1e-6));
            }
        }
    }
}

/// The gain the surrogate predicts for a step of `radius` m from `d`, and the gain the exact
/// model gives for that step with the phases held (relative to `ee0`, the exact EE at `d`).
fn predicted_and_held(
    s: &Scenario,
    d: &irs_uav::Design,
    radius: f64,
    exact_slope: bool,
) -> (f64, f64) {
    let links = Links::new(s);
    let ee0 = irs_uav::model::exact_metrics(s, &links, d)
        .unwrap()
        .energy_efficiency_bits_per_j;
    let p = trajectory::propose(
        s,
        &links,
        d,
        radius,
        &DinkelbachSettings::default(),
        exact_slope,
    )
    .unwrap()
    .expect("the start moves bits");
    let moved = irs_uav::Design {
        trajectory: p.trajectory,
        ..d.clone()
    };
    let held = irs_uav::model::exact_metrics(s, &links, &moved)
        .unwrap()
        .energy_efficiency_bits_per_j;
    (p.surrogate_ee / ee0 - 1.0, held / ee0 - 1.0)
}

#[test]
fn exact_slope_surrogate_predicts_the_first_order_gain() {
    // Oracle: the exact EE (f64 model) at the proposed step with the phases held, whose slope
    // is the re-optimized EE's (envelope theorem). A step of 0.1 mm turns the paths' phases by
    // 2π·1e-4/λ = 3e-3 rad, so the left-out curvature is about 3e-3 of the gain; the conic
    // solver's gap (1e-7 of the objective) is about 1e-2 of it. Hence 10 %. The bound model
    // misses the turning term, which is first order: on these designs its prediction and
    // the held gain differ in sign or by far more.
    let cases = [
        ("paper-a", Scenario::preset("paper-a").unwrap()),
        ("paper-b", Scenario::preset("paper-b").unwrap()),
        ("two jammers", common::two_jammers()),
    ];
    for (preset, s) in cases {
        let d = start_of(&s).design;
        let (predicted, held) = predicted_and_held(&s, &d, 1e-4, true);
        assert!(predicted > 0.0, "{preset}: predicted {predicted:e}");
        let ratio = held / predicted;
        assert!(
            (0.9..=1.1).contains(&ratio),
            "{preset}: held {held:e} / predicted {predicted:e} = {ratio}"
        );
        let (bound_predicted, bound_held) = predicted_and_held(&s, &d, 1e-4, false);
        eprintln!(
            "{preset}: exact slope {predicted:e} -> {held:e}; bound model {bound_predicted:e} -> {bound_held:e}"
        );
    }
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let s = Scenario::preset("paper-a").unwrap();
    let options = SolveOptions {
        max_iterations: 3,
        ..Default::default()
    };
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let a = one.install(|| solve(&s, &CpuKernels::new(), &options).unwrap());
    let b = solve(&s, &CpuKernels::new(), &options).unwrap();
    assert_eq!(a.design, b.design);
    assert_eq!(a.metrics, b.metrics);
}

/// Above `candidate_phase_budget` the scheduling block keeps only the candidates' ratios and
/// recomputes the chosen devices' phases: with plain MM the same tasks, so exactly the same
/// design. With the default `auto` the kept path warm-starts the candidates from the last
/// block's phases, which the recomputing path does not keep: its EE must agree within 1e-3
/// (the GPU equivalence tests' tolerance on full solves); measured: 4e-11 (paper-a) and
/// 2e-9 (paper-b).
#[test]
fn recomputing_the_chosen_phases_gives_the_same_design() {
    use irs_uav::backend::{PhaseMethod, PhaseSettings};
    let plain = SolveOptions {
        phase: PhaseSettings {
            method: PhaseMethod::Plain,
            ..PhaseSettings::default()
        },
        ..Default::default()
    };
    let recomputing = |options: &SolveOptions| SolveOptions {
        candidate_phase_budget: 0,
        ..options.clone()
    };
    for preset in ["paper-a", "paper-b"] {
        let s = Scenario::preset(preset).unwrap();
        let kept = solve(&s, &CpuKernels::new(), &plain).unwrap();
        let recomputed = solve(&s, &CpuKernels::new(), &recomputing(&plain)).unwrap();
        assert_eq!(kept.metrics, recomputed.metrics, "{preset}");
        assert_eq!(kept.design.schedule, recomputed.design.schedule, "{preset}");
        assert!(kept.design == recomputed.design, "{preset}: designs differ");
        assert_eq!(kept.history.len(), recomputed.history.len(), "{preset}");
        let default = SolveOptions::default();
        let a = solve(&s, &CpuKernels::new(), &default).unwrap().metrics;
        let b = solve(&s, &CpuKernels::new(), &recomputing(&default))
            .unwrap()
            .metrics;
        let e = (a.energy_efficiency_bits_per_j / b.energy_efficiency_bits_per_j - 1.0).abs();
        eprintln!("{preset}: auto, kept against recomputed: EE relative {e:.1e}");
        assert!(
            e <= 1e-3,
            "{preset}: auto's recomputing path's EE differs by {e:.2e}"
        );
    }
}

/// The memory estimate: linear in N·M at `BYTES_PER_PHASE_VALUE`, the scheduling block's
/// candidates counted only where it keeps them; a solve above the memory given is refused
/// with both figures, one at it runs.
#[test]
fn a_solve_larger_than_the_memory_is_refused_before_it_starts() {
    use irs_uav::Error;
    use irs_uav::solve::memory::{self, BYTES_PER_PHASE_VALUE, BYTES_PER_RESPONSE_VALUE};
    let budget = SolveOptions::default().candidate_phase_budget;
    let gib = 1u64 << 30;
    // paper-a: K = 5, J = 1, N = 40, M = 150; its 5 · 6 000 candidate phases are kept.
    let small = Scenario::preset("paper-a").unwrap();
    assert_eq!(
        memory::needed_bytes(&small, budget),
        memory::FIXED_BYTES
            + BYTES_PER_PHASE_VALUE * 6_000
            + BYTES_PER_RESPONSE_VALUE * 900
            + 8 * 30_000
    );
    // M = 2^20, N = 1 024: 2^30 phase values, and K·N·M above the budget (none kept).
    let mut large = small.clone();
    large.irs_elements_x = 1 << 16;
    large.irs_elements_z = 16;
    large.slot_s = 20.0 / 1024.0;
    let needed = memory::needed_bytes(&large, budget);
    assert_eq!(
        needed,
        memory::FIXED_BYTES + BYTES_PER_PHASE_VALUE * gib + BYTES_PER_RESPONSE_VALUE * (6 << 20)
    );
    assert!(memory::check(&large, budget, needed).is_ok());
    let refused = memory::check(&large, budget, needed - 1).unwrap_err();
    assert!(matches!(refused, Error::OutOfMemory { .. }), "{refused}");
    let message = refused.to_string();
    assert!(
        message.contains("48.9 GiB") && message.contains("1024 · 1048576"),
        "{message}"
    );
    // solve() itself refuses it at once wherever the machine has less (CI: 24 GiB).
    match memory::available_bytes() {
        Some(available) if available < needed => {
            let e = solve(&large, &CpuKernels::new(), &SolveOptions::default()).unwrap_err();
            assert!(matches!(e, Error::OutOfMemory { .. }), "{e}");
        }
        other => eprintln!("solve() not tried: {other:?} bytes available, {needed} needed"),
    }
}

#[test]
fn chain_solver_agrees_with_the_conic_form() {
    // Oracle: clarabel on the conic form of the same sub-problem (the exact slope's and the
    // bound model's, with and without an IRS). A Dinkelbach
    // step maximizes R̃ − λẼ (λ the EE at the design, where the surrogate is tight) over one
    // convex set; clarabel stops within 1e-7 of that objective normalized by R̃ at the
    // design, the chain solver within 1e-9. So the chain's objective is at least the conic
    // one's less 1e-8 of R̃ (rounding and its own gap), and the ratios R̃/Ẽ of the two
    // near-optima agree to 1e-6 (1e-7 of the objective moves the ratio by about that over
    // the energy's share, measured below 5e-7).
    let two = common::two_jammers();
    let no_irs = |preset| {
        Scenario::preset(preset)
            .unwrap()
            .with_overrides(&["irs_elements_x=0".to_string()])
            .unwrap()
    };
    let cases = [
        ("paper-a", Scenario::preset("paper-a").unwrap()),
        ("paper-b", Scenario::preset("paper-b").unwrap()),
        ("two jammers", two),
        ("paper-a w/o IRS", no_irs("paper-a")),
        ("paper-b w/o IRS", no_irs("paper-b")),
    ];
    let mut worst: f64 = 0.0;
    for (preset, s) in cases {
        let links = Links::new(&s);
        let start = start_of(&s);
        let solved = solve(&s, &CpuKernels::new(), &SolveOptions::default()).unwrap();
        for (which, d) in [("start", &start.design), ("solved", &solved.design)] {
            let exact = irs_uav::model::exact_metrics(&s, &links, d).unwrap();
            let (ee0, bits0) = (exact.energy_efficiency_bits_per_j, exact.throughput_bits);
            for (radius, exact_slope) in [0.05, 2.0, 10.0, 30.0, 120.0]
                .into_iter()
                .flat_map(|r| [(r, true), (r, false)])
            {
                for dinkelbach in [1, 4] {
                    let settings = |chain| DinkelbachSettings {
                        max_iterations: dinkelbach,
                        chain,
                        ..DinkelbachSettings::default()
                    };
                    let propose = |chain| {
                        trajectory::propose(&s, &links, d, radius, &settings(chain), exact_slope)
                            .unwrap()
                            .expect("the design moves bits")
                    };
                    let (by_chain, by_conic) = (propose(true), propose(false));
                    let case = format!(
                        "{preset} {which} r={radius} exact slope {exact_slope} \
                         dinkelbach={dinkelbach}"
                    );
                    assert!(by_chain.by_chain, "{case}: the chain solver did not apply");
                    assert!(!by_conic.by_chain, "{case}");
                    let (a, b) = (by_chain.surrogate_ee, by_conic.surrogate_ee);
                    let gap = a / b - 1.0;
                    worst = worst.max(gap.abs());
                    assert!(gap.abs() <= 1e-6, "{case}: chain {a} against conic {b}");
                    if dinkelbach == 1 {
                        let objective = |p: &trajectory::Proposal| {
                            p.surrogate_bits - ee0 * p.surrogate_energy_j
                        };
                        let (a, b) = (objective(&by_chain), objective(&by_conic));
                        assert!(a >= b - 1e-8 * bits0, "{case}: objective {a} below {b}");
                    }
                    for (p, q) in by_chain.trajectory.iter().zip(&d.trajectory) {
                        assert!(
                            distance(p, q) <= radius * (1.0 + 1e-9),
                            "{case}: trust region"
                        );
                    }
                    for v in propulsion::speeds_mps(&by_chain.trajectory, s.slot_s) {
                        assert!(v <= s.max_speed_mps * (1.0 + 1e-9), "{case}: speed {v}");
                    }
                }
            }
        }
    }
    eprintln!("largest relative difference of the surrogate EEs: {worst:.2e}");
}
