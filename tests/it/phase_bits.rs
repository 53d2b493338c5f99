//! b-bit phase shifters (`irs_phase_bits`): the quantized phase block against exhaustive
//! search over the grid, its monotonicity, and full solves whose designs stay on the grid and
//! recompute exactly.

use irs_uav::Scenario;
use irs_uav::backend::cpu::CpuKernels;
use irs_uav::backend::{PhaseSettings, PhaseTask};
use irs_uav::model::channel::{Links, Source};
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

/// A small IRS (M = M_x · M_z ≤ 8) with b bits, random geometry around the paper's, and one
/// random slot.
fn small_case(rng: &mut ChaCha12Rng, bits: u32) -> (Links, PhaseTask) {
    let mut s = Scenario::preset(if rng.gen_bool(0.5) {
        "paper-a"
    } else {
        "paper-b"
    })
    .unwrap();
    s.irs_elements_x = rng.gen_range(1..=4);
    s.irs_elements_z = rng.gen_range(1..=2);
    s.irs_phase_bits = Some(bits);
    s.jammer_power_dbm = Some(rng.gen_range(10.0..40.0));
    // Strong cascades, so that the phases matter: devices and jammer near the IRS.
    s.ref_gain_db = rng.gen_range(-30.0..0.0);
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

/// The best SINR over all 2^(b M) phase vectors on the grid.
fn exhaustive(links: &Links, task: &PhaseTask, bits: u32) -> f64 {
    let levels = 1usize << bits;
    let step = std::f64::consts::TAU / levels as f64;
    let mut best = 0.0_f64;
    every_assignment(levels, links.elements(), |digits| {
        let phases: Vec<f64> = digits.iter().map(|&l| l as f64 * step).collect();
        best = best.max(sinr(links, task, &phases));
    });
    best
}

#[test]
fn quantized_phases_match_exhaustive_search_for_small_arrays() {
    // MM, rounding and element-wise refinement against every grid vector, M ≤ 8, b = 1, 2.
    // The refinement ends at a local optimum of single-element changes, so the test counts
    // how often it reaches the global one and bounds the loss where it does not.
    for bits in [1, 2] {
        let mut rng = ChaCha12Rng::seed_from_u64(u64::from(bits));
        let cases = 200;
        let (mut exact, mut worst_db) = (0, 0.0_f64);
        for _ in 0..cases {
            let (links, task) = small_case(&mut rng, bits);
            let out = phase::solve_tasks(
                &CpuKernels::new(),
                &links,
                std::slice::from_ref(&task),
                &PhaseSettings::default(),
            )
            .unwrap();
            let ours = &out[0];
            let step = std::f64::consts::TAU / f64::from(1u32 << bits);
            for &theta in &ours.phases {
                assert!(((theta / step) - (theta / step).round()).abs() < 1e-12);
            }
            // The reported ratio is the SINR of the returned phases (f64, to rounding).
            let again = sinr(&links, &task, &ours.phases);
            assert!(
                (ours.ratio - again).abs() <= 1e-12 * again,
                "{} vs {again}",
                ours.ratio
            );
            let best = exhaustive(&links, &task, bits);
            assert!(ours.ratio <= best * (1.0 + 1e-12), "above the optimum");
            let loss_db = 10.0 * (best / ours.ratio).log10();
            if loss_db <= 1e-9 {
                exact += 1;
            } else {
                let cont = phase::solve_tasks(
                    &CpuKernels::new(),
                    &{
                        let mut continuous = links.clone();
                        continuous.phase_bits = None;
                        continuous
                    },
                    std::slice::from_ref(&task),
                    &PhaseSettings::default(),
                )
                .unwrap();
                println!(
                    "M {} loss {loss_db:.3} dB: ours {:.4e} best {:.4e} continuous {:.4e} rounded-none",
                    links.elements(),
                    ours.ratio,
                    best,
                    cont[0].ratio
                );
            }
            worst_db = worst_db.max(loss_db);
        }
        println!("b = {bits}: optimum in {exact}/{cases}, worst loss {worst_db:.3} dB");
        assert!(
            exact * 100 >= cases * 90,
            "b = {bits}: optimum in {exact}/{cases}"
        );
        assert!(worst_db < 1.0, "b = {bits}: worst loss {worst_db} dB");
    }
}

#[test]
fn refinement_never_lowers_the_rounded_sinr() {
    // From random continuous phases, the quantized result is at least the SINR of the phases
    // merely rounded to the grid, at every b, on the paper's array.
    let mut rng = ChaCha12Rng::seed_from_u64(9);
    for bits in 1..=8 {
        let mut s = Scenario::preset("paper-b").unwrap();
        s.irs_phase_bits = Some(bits);
        let links = Links::new(&s);
        let step = std::f64::consts::TAU / f64::from(1u32 << bits);
        for _ in 0..5 {
            let task = PhaseTask {
                position: [rng.gen_range(0.0..400.0), rng.gen_range(0.0..200.0), 100.0],
                device: rng.gen_range(0..s.devices()),
                init: Vec::new(),
            };
            let continuous: Vec<f64> = (0..links.elements())
                .map(|_| rng.gen_range(0.0..std::f64::consts::TAU))
                .collect();
            let rounded: Vec<f64> = continuous
                .iter()
                .map(|t| (t / step).round() * step)
                .collect();
            let out = phase::quantize(&links, &task, &continuous, bits);
            assert!(out.ratio >= sinr(&links, &task, &rounded) * (1.0 - 1e-12));
        }
    }
}

#[test]
fn solves_with_phase_bits_stay_on_the_grid_and_recompute() {
    // Full solves at b = 1, 2, 3 in both setups: every phase on the grid, the design
    // feasible (the feasibility check includes the grid), its metrics recomputed exactly
    // from the design with the model's formulas, and more bits never worse by more than the
    // solver's tolerance at b = 8 against continuous phases.
    for preset in ["paper-a", "paper-b"] {
        let mut continuous_ee = 0.0;
        for bits in [None, Some(1), Some(2), Some(3), Some(8)] {
            let mut s = Scenario::preset(preset).unwrap();
            s.irs_phase_bits = bits;
            let solution = solve(&s, &CpuKernels::new(), &SolveOptions::default()).unwrap();
            irs_uav::model::feasibility::check(&s, &solution.design).unwrap();
            let again = irs_uav::evaluate::evaluate(&s, solution.design.clone(), solution.baseline)
                .unwrap();
            assert_eq!(again.metrics, solution.metrics);
            let ee = solution.metrics.energy_efficiency_bits_per_j;
            match bits {
                None => continuous_ee = ee,
                Some(b) => {
                    assert!(
                        ee <= continuous_ee * 1.001,
                        "{preset} b = {b}: {ee} above continuous"
                    );
                    if b == 8 {
                        assert!(ee >= continuous_ee * 0.99, "{preset} b = 8: {ee}");
                    }
                }
            }
        }
    }
    // A design with a phase off the grid is refused by name.
    let mut s = Scenario::preset("paper-a").unwrap();
    let solution = solve(&s, &CpuKernels::new(), &SolveOptions::default()).unwrap();
    s.irs_phase_bits = Some(2);
    let err = irs_uav::model::feasibility::check(&s, &solution.design).unwrap_err();
    assert!(err.to_string().contains("not on the 2-bit grid"), "{err}");
}
