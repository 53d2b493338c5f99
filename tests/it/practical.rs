//! The practical phase-shift model (`irs_amplitude = "practical"`): the phase block against
//! exhaustive search at small M, its monotonicity, β_min = 1 as the ideal model bit for bit,
//! and full solves that recompute exactly and beat ideal-designed phases re-scored under the
//! same law.

use irs_uav::Scenario;
use irs_uav::backend::cpu::CpuKernels;
use irs_uav::backend::{PhaseMethod, PhaseSettings, PhaseTask};
use irs_uav::model::amplitude::LEVELS;
use irs_uav::model::channel::{Links, Source};
use irs_uav::scenario::IrsAmplitude;
use irs_uav::solve::phase;
use irs_uav::{SolveOptions, solve};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha12Rng;

use crate::common;
use common::every_assignment;

fn sinr(links: &Links, task: &PhaseTask, phases: &[f64]) -> f64 {
    let g = links.gain(Source::Device(task.device), &task.position, phases);
    links.sinr(1.0, g, links.jamming_w(&task.position, phases))
}

fn practical(preset: &str) -> Scenario {
    let mut s = Scenario::preset(preset).unwrap();
    s.irs_amplitude = IrsAmplitude::Practical;
    s
}

/// A small IRS (M ≤ `max_m`) under the practical model with random β_min, φ and α, random
/// geometry around the paper's and one random slot.
fn small_case(rng: &mut ChaCha12Rng, max_m: u32, bits: Option<u32>) -> (Links, PhaseTask) {
    let mut s = practical(if rng.gen_bool(0.5) {
        "paper-a"
    } else {
        "paper-b"
    });
    s.irs_elements_x = rng.gen_range(1..=max_m);
    s.irs_elements_z = 1;
    s.irs_phase_bits = bits;
    s.irs_amplitude_min = Some(rng.gen_range(0.0..0.8));
    s.irs_amplitude_phase_rad = Some(rng.gen_range(-3.0..3.0));
    s.irs_amplitude_steepness = Some(rng.gen_range(0.5..3.0));
    s.jammer_power_dbm = Some(rng.gen_range(10.0..40.0));
    // Strong cascades, so that the phases matter: devices and jammer near the IRS.
    s.ref_gain_db = rng.gen_range(-30.0..0.0);
    s.validate().unwrap();
    let links = Links::new(&s);
    let task = PhaseTask {
        position: [
            rng.gen_range(150.0..250.0),
            rng.gen_range(50.0..150.0),
            100.0,
        ],
        device: rng.gen_range(0..s.devices()),
        init: Vec::new(),
    };
    (links, task)
}

/// The best SINR over every phase vector on the grid of `levels` levels.
fn exhaustive(links: &Links, task: &PhaseTask, levels: usize) -> f64 {
    let step = std::f64::consts::TAU / levels as f64;
    let mut best = 0.0_f64;
    every_assignment(levels, links.elements(), |digits| {
        let phases: Vec<f64> = digits.iter().map(|&l| l as f64 * step).collect();
        best = best.max(sinr(links, task, &phases));
    });
    best
}

fn solve_one(links: &Links, task: &PhaseTask, settings: &PhaseSettings) -> (Vec<f64>, f64) {
    let out = phase::solve_tasks(
        &CpuKernels::new(),
        links,
        std::slice::from_ref(task),
        settings,
    )
    .unwrap()
    .remove(0);
    // The reported ratio is the SINR of the returned phases under the law (f64 rounding).
    let again = sinr(links, task, &out.phases);
    assert!(
        (out.ratio - again).abs() <= 1e-9 * again,
        "{} vs {again}",
        out.ratio
    );
    (out.phases, out.ratio)
}

#[test]
fn continuous_phases_match_exhaustive_search_at_small_m() {
    // M = 1 and 2 against every vector of the solver's LEVELS levels (512^M): the global
    // optimum of the problem the element-wise MM works on, to within one level. MM stops at a stationary point of
    // the coupled law, so the test counts how often it reaches the optimum (to 1e-6, the
    // stopping tolerance) and bounds the loss where it does not.
    let mut rng = ChaCha12Rng::seed_from_u64(28);
    let settings = PhaseSettings::default();
    let cases = 60;
    let (mut exact, mut worst_db) = (0, 0.0_f64);
    for _ in 0..cases {
        let (links, task) = small_case(&mut rng, 2, None);
        let (_, ours) = solve_one(&links, &task, &settings);
        let best = exhaustive(&links, &task, LEVELS);
        // Elements that keep an off-grid start can end a little above the grid's optimum:
        // by at most what one grid step of π / 256 rad costs (well under 1e-3 relative).
        assert!(ours <= best * (1.0 + 1e-3), "far above the grid optimum");
        let loss_db = 10.0 * (best / ours).log10();
        if loss_db <= 1e-5 {
            exact += 1;
        }
        worst_db = worst_db.max(loss_db);
    }
    println!("continuous: optimum in {exact}/{cases}, worst loss {worst_db:.4} dB");
    assert!(exact * 100 >= cases * 90, "optimum in {exact}/{cases}");
    assert!(worst_db < 0.5, "worst loss {worst_db} dB");
}

#[test]
fn phase_bits_match_exhaustive_search_at_small_m() {
    // b = 1, 2, 3 with M ≤ 3 (at most 512 vectors) under the practical law: the quantized
    // phases (MM, rounding, element-wise and pair refinement, every level tried per element)
    // against every grid vector.
    for bits in [1, 2, 3] {
        let mut rng = ChaCha12Rng::seed_from_u64(100 + u64::from(bits));
        let cases = 80;
        let (mut exact, mut worst_db) = (0, 0.0_f64);
        for _ in 0..cases {
            let (links, task) = small_case(&mut rng, 3, Some(bits));
            let (phases, ours) = solve_one(&links, &task, &PhaseSettings::default());
            let step = std::f64::consts::TAU / f64::from(1u32 << bits);
            for &theta in &phases {
                assert!(((theta / step) - (theta / step).round()).abs() < 1e-12);
            }
            let best = exhaustive(&links, &task, 1 << bits);
            assert!(ours <= best * (1.0 + 1e-12), "above the optimum");
            let loss_db = 10.0 * (best / ours).log10();
            if loss_db <= 1e-9 {
                exact += 1;
            }
            worst_db = worst_db.max(loss_db);
        }
        println!("b = {bits}: optimum in {exact}/{cases}, worst loss {worst_db:.3} dB");
        assert!(exact * 100 >= cases * 95, "b = {bits}: {exact}/{cases}");
    }
}

#[test]
fn every_mm_step_keeps_or_raises_the_sinr() {
    // The element-wise update maximizes the MM surrogate over the levels and keeps the
    // current element on a tie, so the ratio traced after each iteration never falls, on the
    // paper's arrays (M = 150) at random UAV positions, from co-phasing and from random
    // phases. Relative slack 1e-12: f64 rounding of the sums.
    let mut rng = ChaCha12Rng::seed_from_u64(5);
    for preset in ["paper-a", "paper-b"] {
        let links = Links::new(&practical(preset));
        for trial in 0..10 {
            let task = PhaseTask {
                position: [rng.gen_range(0.0..400.0), rng.gen_range(0.0..200.0), 100.0],
                device: rng.gen_range(0..5),
                init: if trial % 2 == 0 {
                    Vec::new()
                } else {
                    (0..links.elements())
                        .map(|_| rng.gen_range(0.0..std::f64::consts::TAU))
                        .collect()
                },
            };
            let mut trace = Vec::new();
            let settings = PhaseSettings {
                method: PhaseMethod::Plain,
                ..PhaseSettings::default()
            };
            irs_uav::backend::cpu::phase::solve_slot_traced(
                &links,
                &task,
                &settings,
                Some(&mut trace),
            );
            assert!(trace.len() > 1, "{preset}: no iteration ran");
            for w in trace.windows(2) {
                assert!(
                    w[1] >= w[0] * (1.0 - 1e-12),
                    "{preset}: {} -> {}",
                    w[0],
                    w[1]
                );
            }
        }
    }
}

#[test]
fn beta_min_one_is_the_ideal_model_bit_for_bit() {
    // β_min = 1 makes β ≡ 1: the scenario's law is the ideal one, so a solve returns the
    // ideal solve's design and metrics exactly, and the ideal design re-scores to the same
    // figures. The same holds for α = 0.
    for preset in ["paper-a", "paper-b"] {
        let ideal = Scenario::preset(preset).unwrap();
        let options = SolveOptions {
            max_iterations: 4,
            ..SolveOptions::default()
        };
        let reference = solve(&ideal, &CpuKernels::new(), &options).unwrap();
        for (min, steepness) in [(1.0, 1.6), (0.2, 0.0)] {
            let mut s = practical(preset);
            s.irs_amplitude_min = Some(min);
            s.irs_amplitude_steepness = Some(steepness);
            let flat = solve(&s, &CpuKernels::new(), &options).unwrap();
            assert_eq!(flat.design, reference.design, "{preset}");
            assert_eq!(flat.metrics, reference.metrics, "{preset}");
            let again =
                irs_uav::evaluate::evaluate(&s, reference.design.clone(), reference.baseline)
                    .unwrap();
            assert_eq!(again.metrics, reference.metrics, "{preset}");
        }
    }
}

#[test]
fn a_practical_solve_recomputes_and_beats_ideal_phases_rescored() {
    // Setup (a) and (b) under the typical law (β_min = 0.2, φ = 0.43π, α = 1.6): the solve's
    // metrics are those of its design re-scored exactly, and its EE is above that of the
    // ideal solve's design re-scored under the same law (the ideal phases spend reflection
    // where the law dims it). Planted bug (the phase update ignoring β): fails.
    for preset in ["paper-a", "paper-b"] {
        let s = practical(preset);
        let solution = solve(&s, &CpuKernels::new(), &SolveOptions::default()).unwrap();
        let again =
            irs_uav::evaluate::evaluate(&s, solution.design.clone(), solution.baseline).unwrap();
        assert_eq!(again.metrics, solution.metrics, "{preset}");
        let ideal = solve(
            &Scenario::preset(preset).unwrap(),
            &CpuKernels::new(),
            &SolveOptions::default(),
        )
        .unwrap();
        let rescored = irs_uav::evaluate::evaluate(&s, ideal.design, ideal.baseline).unwrap();
        let (ours, theirs) = (
            solution.metrics.energy_efficiency_bits_per_j,
            rescored.metrics.energy_efficiency_bits_per_j,
        );
        println!("{preset}: practical {ours:.1} vs ideal re-scored {theirs:.1} bit/J");
        assert!(ours > theirs * 1.01, "{preset}: {ours} vs {theirs}");
    }
}

#[test]
fn practical_parameters_need_the_practical_model() {
    // β_min without irs_amplitude = "practical" would be ignored: refused by name.
    let mut s = Scenario::preset("paper-a").unwrap();
    s.irs_amplitude_min = Some(0.3);
    let err = s.validate().unwrap_err().to_string();
    assert!(err.contains("irs_amplitude_min"), "{err}");
    let s = Scenario::preset("paper-a")
        .unwrap()
        .with_overrides(&["irs_amplitude=practical", "irs_amplitude_min=0.3"])
        .unwrap();
    assert_eq!(s.irs_amplitude_min, Some(0.3));
    let err = Scenario::preset("paper-a")
        .unwrap()
        .with_overrides(&["irs_amplitude=practical", "irs_amplitude_min=1.5"])
        .unwrap_err()
        .to_string();
    assert!(err.contains("irs_amplitude_min"), "{err}");
    // Written and read back.
    let text = s.to_toml_string();
    assert!(text.contains("irs_amplitude = \"practical\""), "{text}");
    assert_eq!(Scenario::from_toml_str(&text).unwrap(), s);
    // The ideal model writes none of the keys (old scenario files and caches unchanged).
    let ideal = Scenario::preset("paper-a").unwrap().to_toml_string();
    assert!(!ideal.contains("irs_amplitude"), "{ideal}");
}

#[test]
fn the_law_composes_with_jammers_near_field_bits_and_demands() {
    // Two jammers, the near-field channel, 3-bit phases and a demand per device, under the
    // typical law: the solve is feasible (phases on the grid, demands met), recomputes
    // exactly from its design, and `check` scores it under the same law (its EE is the
    // design's) and finds no move worth more than 1 % (the check's moves re-optimize phases
    // under the law; a larger gain would mean the solve ignored it).
    let mut s = common::two_jammers();
    s.irs_amplitude = IrsAmplitude::Practical;
    s.irs_channel = irs_uav::scenario::IrsChannel::NearField;
    s.irs_phase_bits = Some(3);
    s.min_throughput_bits = Some(irs_uav::scenario::Demand::Each(1e6));
    s.validate().unwrap();
    let options = SolveOptions {
        max_iterations: 6,
        ..SolveOptions::default()
    };
    let solution = solve(&s, &CpuKernels::new(), &options).unwrap();
    irs_uav::model::feasibility::check(&s, &solution.design).unwrap();
    let again =
        irs_uav::evaluate::evaluate(&s, solution.design.clone(), solution.baseline).unwrap();
    assert_eq!(again.metrics, solution.metrics);
    let report = irs_uav::check::check(
        &s,
        &solution.design,
        &CpuKernels::new(),
        &irs_uav::check::CheckSettings::default(),
    )
    .unwrap();
    assert_eq!(
        report.energy_efficiency_bits_per_j,
        solution.metrics.energy_efficiency_bits_per_j
    );
    let best = report.best_improvement.unwrap();
    println!(
        "composed: EE {:.1} bit/J, best check move {best:.2e}",
        report.energy_efficiency_bits_per_j
    );
    assert!(best < 0.01, "check finds {best}");
}

#[test]
fn element_sweeps_reach_the_coupled_mm_and_start_where_told() {
    // The default phase step under the law (element sweeps on the exact SINR) against the
    // backends' coupled MM run to 2 000 iterations, on the paper's arrays at random slots:
    // at least MM's SINR less 1e-3 (both end at local optima of a non-convex problem; the
    // bound says the sweeps do not stop short). From given phases the sweeps start there:
    // never below their SINR.
    let mut rng = ChaCha12Rng::seed_from_u64(17);
    let mm = PhaseSettings {
        method: PhaseMethod::Plain,
        max_iterations: 2000,
        tolerance: 1e-10,
    };
    let mut worst = f64::INFINITY;
    for preset in ["paper-a", "paper-b"] {
        let links = Links::new(&practical(preset));
        for _ in 0..20 {
            let task = PhaseTask {
                position: [rng.gen_range(0.0..400.0), rng.gen_range(0.0..200.0), 100.0],
                device: rng.gen_range(0..5),
                init: Vec::new(),
            };
            let (_, swept) = solve_one(&links, &task, &PhaseSettings::default());
            let (_, reference) = solve_one(&links, &task, &mm);
            worst = worst.min(swept / reference);
            let given: Vec<f64> = (0..links.elements())
                .map(|_| rng.gen_range(0.0..std::f64::consts::TAU))
                .collect();
            let from = PhaseTask {
                init: given.clone(),
                ..task.clone()
            };
            let out = phase::sweep_practical(&links, &from, 1e-7);
            assert!(out.ratio >= sinr(&links, &from, &given) * (1.0 - 1e-3));
        }
    }
    println!("sweeps / MM: worst {worst:.6}");
    assert!(worst >= 1.0 - 1e-3, "sweeps at {worst} of MM");
}
