//! The active IRS's per-slot update (`backend::cpu::active`) against the model written out
//! from `Links` by hand, a dense search over every element's amplitude and phase, the passive
//! phase kernel in the passive limit, and its own guarantees: the ratio never falls, no
//! amplitude exceeds a_max and no iterate exceeds the budget.

use irs_uav::Scenario;
use irs_uav::backend::cpu::CpuKernels;
use irs_uav::backend::cpu::active::ActiveSlot;
use irs_uav::backend::{PhaseSettings, PhaseTask};
use irs_uav::model::Links;
use irs_uav::model::active::{self, ActiveIrs};
use irs_uav::model::channel::Source;
use irs_uav::solve::phase;
use num_complex::Complex64;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// −70 dBm per element, 10 dB of gain at most.
fn irs(budget_w: f64) -> ActiveIrs {
    noisy(budget_w, 1e-10)
}

/// 10 dB of gain at most and `element_noise_w` per element. At −70 dBm the elements' noise
/// reaches the UAV some 60 dB below σ²; at 1e-4 W it is comparable to σ², which exercises
/// its term in the update.
fn noisy(budget_w: f64, element_noise_w: f64) -> ActiveIrs {
    ActiveIrs {
        gain_max: 10f64.powf(10.0 / 20.0),
        element_noise_w,
        budget_w,
        element_power_w: 0.0,
        amplifier_efficiency: 1.0,
    }
}

/// The SINR per watt and P_out written out from the links: direct plus Σ conj(h_xr) u h_ru
/// for every source, σ_v² Σ |h_ru u|², and Σ |u|² (p |h_kr|² + Σ_j P_j |h_jr|² + σ_v²).
fn by_hand(
    links: &Links,
    irs: &ActiveIrs,
    uav: &[f64; 3],
    k: usize,
    p: f64,
    u: &[Complex64],
) -> (f64, f64) {
    let mut h_ru = vec![Complex64::new(0.0, 0.0); links.elements()];
    links.irs_uav(uav, &mut h_ru);
    let total = |s: Source| {
        let mut h = links.direct(s, uav);
        for m in 0..u.len() {
            h += links.source_irs(s)[m].conj() * u[m] * h_ru[m];
        }
        h
    };
    let mut den = 1e-11; // σ² of the presets, −80 dBm
    for j in 0..links.jammer_count() {
        den += links.jammer_power_w[j] * total(Source::Jammer(j)).norm_sqr();
    }
    for m in 0..u.len() {
        den += irs.element_noise_w * (h_ru[m] * u[m]).norm_sqr();
    }
    let mut out = 0.0;
    for m in 0..u.len() {
        let mut w = p * links.device_irs[k][m].norm_sqr() + irs.element_noise_w;
        for j in 0..links.jammer_count() {
            w += links.jammer_power_w[j] * links.jammer_irs[j][m].norm_sqr();
        }
        out += u[m].norm_sqr() * w;
    }
    (total(Source::Device(k)).norm_sqr() / den, out)
}

fn scenario(preset: &str, x: u32, z: u32) -> Scenario {
    let mut s = Scenario::preset(preset).unwrap();
    s.irs_elements_x = x;
    s.irs_elements_z = z;
    s.validate().unwrap();
    s
}

fn random_u(rng: &mut ChaCha8Rng, m: usize, a_max: f64) -> Vec<Complex64> {
    (0..m)
        .map(|_| Complex64::from_polar(rng.gen_range(0.0..a_max), rng.gen_range(0.0..6.3)))
        .collect()
}

/// A random UAV position over the area at the altitude.
fn random_uav(rng: &mut ChaCha8Rng) -> [f64; 3] {
    [rng.gen_range(0.0..400.0), rng.gen_range(0.0..200.0), 100.0]
}

/// The slot's ratio and output power against the equations written out (relative 1e-12:
/// the same sums in another order).
#[test]
fn ratio_and_output_power_follow_the_equations() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for preset in ["paper-a", "paper-b"] {
        let links = Links::new(&scenario(preset, 5, 4));
        let irs = irs(1e-3);
        for _ in 0..20 {
            let (uav, k, p) = (
                random_uav(&mut rng),
                rng.gen_range(0..5),
                rng.gen_range(0.0..0.4),
            );
            let slot = ActiveSlot::new(&links, &irs, &uav, k, p);
            let u = random_u(&mut rng, 20, irs.gain_max);
            let (ratio, out) = by_hand(&links, &irs, &uav, k, p, &u);
            assert!((slot.ratio(&u) / ratio - 1.0).abs() < 1e-12, "{preset}");
            assert!(
                (slot.output_power_w(&u) / out - 1.0).abs() < 1e-12,
                "{preset}"
            );
        }
    }
}

/// From any start the ratio never falls, every modulus stays within a_max and every iterate
/// within the budget (each checked by hand), with budgets that bind and one that does not.
#[test]
fn steps_never_lower_the_ratio_or_leave_the_feasible_set() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for preset in ["paper-a", "paper-b"] {
        let links = Links::new(&scenario(preset, 10, 5));
        for (budget, noise) in [
            (1e-7, 1e-10),
            (1e-5, 1e-10),
            (1e-3, 1e-10),
            (1.0, 1e-10),
            (1e-3, 1e-4),
            (1.0, 1e-4),
        ] {
            let irs = noisy(budget, noise);
            for _ in 0..5 {
                let (uav, k, p) = (random_uav(&mut rng), rng.gen_range(0..5), 0.1);
                let slot = ActiveSlot::new(&links, &irs, &uav, k, p);
                let mut u = slot.feasible(&random_u(&mut rng, 50, 3.0 * irs.gain_max));
                let mut ratio = by_hand(&links, &irs, &uav, k, p, &u).0;
                for _ in 0..40 {
                    u = slot.step(&u);
                    let (r, out) = by_hand(&links, &irs, &uav, k, p, &u);
                    assert!(
                        r >= ratio * (1.0 - 1e-12),
                        "{preset} {budget}: {r} < {ratio}"
                    );
                    assert!(
                        out <= budget * (1.0 + 1e-12),
                        "{preset}: P_out {out} > {budget}"
                    );
                    assert!(u.iter().all(|u| u.norm() <= irs.gain_max * (1.0 + 1e-12)));
                    ratio = r;
                }
                let run = slot.optimize(&u, 200, 1e-12);
                assert!(run.trace.windows(2).all(|w| w[1] >= w[0]));
            }
        }
    }
}

/// The best of a few starts is within the resolution of a dense search over both elements'
/// amplitudes (41 levels in [0, a_max]) and phases (72 levels) of a two-element array: not
/// below it by more than 0.5 % (the grid's own loss: 2.5° of phase, a_max/80 of amplitude),
/// with a budget that binds and one that does not, and with loud elements, in both presets.
#[test]
fn two_elements_reach_a_dense_search() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for preset in ["paper-a", "paper-b"] {
        let s = scenario(preset, 2, 1);
        let links = Links::new(&s);
        for (budget, noise) in [(3e-6, 1e-10), (1.0, 1e-10), (1.0, 1e-4)] {
            let irs = noisy(budget, noise);
            for _ in 0..3 {
                let uav = [
                    rng.gen_range(150.0..260.0),
                    rng.gen_range(60.0..140.0),
                    100.0,
                ];
                let (k, p) = (rng.gen_range(0..5), 0.1);
                let slot = ActiveSlot::new(&links, &irs, &uav, k, p);
                let ours = (0..4)
                    .map(|_| {
                        let start = random_u(&mut rng, 2, irs.gain_max);
                        slot.optimize(&start, 2000, 1e-14).ratio
                    })
                    .fold(0.0, f64::max);
                let levels: Vec<Complex64> = (0..41)
                    .flat_map(|a| {
                        (0..72).map(move |t| {
                            Complex64::from_polar(
                                a as f64 / 40.0 * irs.gain_max,
                                t as f64 * std::f64::consts::TAU / 72.0,
                            )
                        })
                    })
                    .collect();
                let mut best: f64 = 0.0;
                for &u0 in &levels {
                    for &u1 in &levels {
                        let u = [u0, u1];
                        if slot.output_power_w(&u) <= budget {
                            best = best.max(slot.ratio(&u));
                        }
                    }
                }
                assert!(
                    ours >= best * (1.0 - 5e-3),
                    "{preset} {budget}: {ours} vs grid {best}"
                );
                assert!(ours.is_finite() && ours > 0.0);
            }
        }
    }
}

/// In the passive limit (a_max = 1, no IRS noise, a budget that never binds) the update from
/// the passive phase kernel's phases keeps at least their ratio, the passive SINR per watt.
#[test]
fn the_passive_limit_keeps_the_passive_optimum() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let passive_limit = ActiveIrs {
        gain_max: 1.0,
        element_noise_w: 0.0,
        budget_w: 1e12,
        element_power_w: 0.0,
        amplifier_efficiency: 1.0,
    };
    for preset in ["paper-a", "paper-b"] {
        let links = Links::new(&Scenario::preset(preset).unwrap());
        let tasks: Vec<PhaseTask> = (0..6)
            .map(|i| PhaseTask {
                position: random_uav(&mut rng),
                device: i % 5,
                init: Vec::new(),
            })
            .collect();
        let passive = phase::solve_tasks(
            &CpuKernels::new(),
            &links,
            &tasks,
            &PhaseSettings::default(),
        )
        .unwrap();
        for (task, out) in tasks.iter().zip(&passive) {
            let slot = ActiveSlot::new(&links, &passive_limit, &task.position, task.device, 0.1);
            let u: Vec<Complex64> = out
                .phases
                .iter()
                .map(|t| Complex64::from_polar(1.0, *t))
                .collect();
            assert!((slot.ratio(&u) / out.ratio - 1.0).abs() < 1e-9, "{preset}");
            let active = slot.optimize(&u, 100, 1e-12);
            assert!(active.ratio >= out.ratio * (1.0 - 1e-12), "{preset}");
        }
    }
}

/// At M = 50, eight random starts reach the same ratio to 1e-9, relative, whether the budget
/// binds or not: the update finds the slot's optimum, not a start's local one (on these
/// seeded cases).
#[test]
fn random_starts_reach_one_optimum() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for preset in ["paper-a", "paper-b"] {
        let links = Links::new(&scenario(preset, 10, 5));
        for budget in [1e-6, 1e-3, 1.0] {
            let irs = irs(budget);
            let (uav, k) = (random_uav(&mut rng), rng.gen_range(0..5));
            let slot = ActiveSlot::new(&links, &irs, &uav, k, 0.1);
            let ratios: Vec<f64> = (0..8)
                .map(|_| {
                    slot.optimize(&random_u(&mut rng, 50, irs.gain_max), 2000, 0.0)
                        .ratio
                })
                .collect();
            let best = ratios.iter().cloned().fold(0.0, f64::max);
            assert!(
                ratios.iter().all(|r| *r >= best * (1.0 - 1e-9)),
                "{preset} {budget}: {ratios:?}"
            );
        }
    }
}

/// No small feasible move of one element (its phase by ±1e-4 rad, its amplitude by ±1e-4,
/// relative, where a_max and the budget allow) raises a converged point's ratio by more than
/// 1e-7, relative: first-order gains of a point that is not stationary would be about 1e-4.
/// With quiet and loud elements (whose noise term then shapes the optimum) and budgets that
/// bind and do not.
#[test]
fn converged_points_are_local_optima() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    for preset in ["paper-a", "paper-b"] {
        let links = Links::new(&scenario(preset, 5, 4));
        for (budget, noise) in [
            (1e-6, 1e-10),
            (1.0, 1e-10),
            (1e-4, 1e-4),
            (1.0, 1e-4),
            (1.0, 1e-3),
        ] {
            let irs = noisy(budget, noise);
            let (uav, k, p) = (random_uav(&mut rng), rng.gen_range(0..5), 0.1);
            let slot = ActiveSlot::new(&links, &irs, &uav, k, p);
            let run = slot.optimize(&random_u(&mut rng, 20, irs.gain_max), 5000, 0.0);
            let u = &run.reflections;
            for m in 0..u.len() {
                let moves = [
                    u[m] * Complex64::from_polar(1.0, 1e-4),
                    u[m] * Complex64::from_polar(1.0, -1e-4),
                    u[m] * (1.0 + 1e-4),
                    u[m] * (1.0 - 1e-4),
                ];
                for v in moves {
                    let mut w = u.clone();
                    w[m] = v;
                    let feasible = v.norm() <= irs.gain_max && slot.output_power_w(&w) <= budget;
                    if feasible {
                        let r = by_hand(&links, &irs, &uav, k, p, &w).0;
                        assert!(
                            r <= run.ratio * (1.0 + 1e-7),
                            "{preset} {budget} {noise}: element {m} gains {}",
                            r / run.ratio - 1.0
                        );
                    }
                }
            }
        }
    }
}

/// A solved paper design with random reflection coefficients scores as written out: each
/// slot's SINR and P_out by hand, the energy δ Σ_n (M P_e + P_out[n]/η_A) plus the
/// propulsion's (relative 1e-12: the same sums in another order; 1e-10 where the propulsion
/// enters).
#[test]
fn active_designs_recompute_by_hand() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for preset in ["paper-a", "paper-b"] {
        let s = Scenario::preset(preset).unwrap();
        let links = Links::new(&s);
        let options = irs_uav::SolveOptions::default();
        let design = irs_uav::solve(&s, &CpuKernels::new(), &options)
            .unwrap()
            .design;
        let irs = ActiveIrs {
            element_power_w: 4e-4,
            amplifier_efficiency: 0.9,
            ..noisy(1e-3, 1e-4)
        };
        let m = links.elements();
        let reflections: Vec<Vec<Complex64>> = (0..s.slots())
            .map(|_| random_u(&mut rng, m, irs.gain_max))
            .collect();
        let eval = irs.evaluate(&s, &links, &design, &reflections);
        let mut bits = 0.0;
        let mut irs_j = 0.0;
        for (n, &k) in design.schedule.iter().enumerate() {
            let p = design.power_w[k][n];
            let (ratio, out) = by_hand(
                &links,
                &irs,
                &design.trajectory[n + 1],
                k,
                p,
                &reflections[n],
            );
            assert!(
                (eval.sinr[n] / (p * ratio) - 1.0).abs() < 1e-12,
                "{preset} slot {n}"
            );
            assert!(
                (eval.output_w[n] / out - 1.0).abs() < 1e-12,
                "{preset} slot {n}"
            );
            bits += s.slot_s * s.bandwidth_hz * (1.0 + p * ratio).log2();
            irs_j += s.slot_s * (m as f64 * 4e-4 + out / 0.9);
        }
        let propulsion = propulsion_energy(&s, &design.trajectory);
        assert!((eval.irs_j / irs_j - 1.0).abs() < 1e-12);
        // 1e-10: the induced term written out as √(1 + x²) − x loses digits to cancellation
        // at speed, which the library's form does not.
        assert!((eval.propulsion_j / propulsion - 1.0).abs() < 1e-10);
        let ee = bits / (propulsion + irs_j);
        assert!((eval.metrics.energy_efficiency_bits_per_j / ee - 1.0).abs() < 1e-10);
    }
}

/// Zeng, Xu and Zhang's rotary-wing power, written out, summed over the slots.
fn propulsion_energy(s: &Scenario, q: &[[f64; 3]]) -> f64 {
    let p = &s.propulsion;
    q.windows(2)
        .map(|w| {
            let v = irs_uav::geometry::distance(&w[0], &w[1]) / s.slot_s;
            let blade =
                p.blade_profile_w * (1.0 + 3.0 * v * v / (p.tip_speed_mps * p.tip_speed_mps));
            let v0 = p.induced_velocity_mps;
            let induced = p.induced_w
                * ((1.0 + v.powi(4) / (4.0 * v0.powi(4))).sqrt() - v * v / (2.0 * v0 * v0)).sqrt();
            let parasite = 0.5
                * p.fuselage_drag_ratio
                * p.air_density
                * p.rotor_solidity
                * p.rotor_disc_area_m2
                * v.powi(3);
            s.slot_s * (blade + induced + parasite)
        })
        .sum()
}

/// In the passive limit (unit amplitudes at the design's phases, no noise, no circuit power,
/// a lossless amplifier and a budget that never binds) an active evaluation is the exact
/// passive model's: EE, throughput and energy to 1e-12, relative.
#[test]
fn the_passive_limit_scores_as_the_passive_model() {
    for preset in ["paper-a", "paper-b"] {
        let s = Scenario::preset(preset).unwrap();
        let links = Links::new(&s);
        let design = irs_uav::solve(&s, &CpuKernels::new(), &irs_uav::SolveOptions::default())
            .unwrap()
            .design;
        let limit = ActiveIrs {
            gain_max: 1.0,
            element_noise_w: 0.0,
            budget_w: 1e12,
            element_power_w: 0.0,
            amplifier_efficiency: 1e300,
        };
        let reflections: Vec<Vec<Complex64>> = design
            .irs_phases_rad
            .iter()
            .map(|t| t.iter().map(|t| Complex64::from_polar(1.0, *t)).collect())
            .collect();
        let active = limit.evaluate(&s, &links, &design, &reflections).metrics;
        let passive = irs_uav::model::exact_metrics(&s, &links, &design).unwrap();
        for (a, b) in [
            (
                active.energy_efficiency_bits_per_j,
                passive.energy_efficiency_bits_per_j,
            ),
            (active.throughput_bits, passive.throughput_bits),
            (active.energy_j, passive.energy_j),
        ] {
            assert!((a / b - 1.0).abs() < 1e-12, "{preset}: {a} vs {b}");
        }
    }
}

/// The power cap fills the budget exactly where it binds, is 0 where the jammers and the
/// noise alone fill it, and infinite with no amplification of the device.
#[test]
fn the_power_cap_fills_the_budget() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let links = Links::new(&scenario("paper-b", 5, 4));
    let (mut filled, mut binding) = (0, 0);
    for budget in [1e-5, 1e-4, 1e-3, 1e-1] {
        let irs = irs(budget);
        for _ in 0..10 {
            let k = rng.gen_range(0..5);
            let scale = rng.gen_range(0.01..1.0);
            let u = random_u(&mut rng, 20, scale * irs.gain_max);
            let cap = irs.power_cap_w(&links, k, &u);
            let rest = ActiveIrs::output_power_w(&irs.budget_weights(&links, k, 0.0), &u);
            if rest >= budget {
                assert_eq!(cap, 0.0);
                filled += 1;
            } else {
                let out = ActiveIrs::output_power_w(&irs.budget_weights(&links, k, cap), &u);
                assert!(
                    (out / budget - 1.0).abs() < 1e-12,
                    "P_out {out} at the cap, budget {budget}"
                );
                binding += 1;
            }
        }
    }
    assert!(
        filled > 0 && binding > 0,
        "{filled} filled, {binding} binding"
    );
    let zero = vec![Complex64::new(0.0, 0.0); 20];
    assert_eq!(irs(1e-3).power_cap_w(&links, 0, &zero), f64::INFINITY);
}

/// An active solve of `preset` with `overrides` (TOML values).
fn active_solve(preset: &str, overrides: &[&str]) -> irs_uav::Solution {
    let mut all = vec!["irs_mode=\"active\""];
    all.extend_from_slice(overrides);
    let s = Scenario::preset(preset)
        .unwrap()
        .with_overrides(&all)
        .unwrap();
    irs_uav::solve(&s, &CpuKernels::new(), &irs_uav::SolveOptions::default()).unwrap()
}

/// The consistency limit: with no gain above 1, no element noise, a budget that never binds,
/// no circuit power and a lossless amplifier, an active solve is at least the passive EE less
/// 1e-6, relative (it starts from the passive design, and no active step lowers the EE).
#[test]
fn the_passive_limit_of_a_solve_keeps_the_passive_ee() {
    let limit = [
        "irs_gain_max_db=0",
        "irs_noise_dbm=-300",
        "irs_power_budget_dbm=100",
        "irs_element_power_w=0",
        "irs_amplifier_efficiency=1e12",
    ];
    for preset in ["paper-a", "paper-b"] {
        let active = active_solve(preset, &limit);
        let s = Scenario::preset(preset).unwrap();
        let passive = irs_uav::solve(&s, &CpuKernels::new(), &irs_uav::SolveOptions::default())
            .unwrap()
            .metrics
            .energy_efficiency_bits_per_j;
        let ee = active.metrics.energy_efficiency_bits_per_j;
        assert!(
            ee >= passive * (1.0 - 1e-6),
            "{preset}: active {ee} < passive {passive}"
        );
        let record = active.active.unwrap();
        assert_eq!(record.passive_bits_per_j, passive);
    }
}

/// Active designs of both presets, at the defaults and at P_A = 0, 10 and 20 dBm, recompute
/// in the model written out by hand to 1e-6: every slot's SINR with the elements' noise, the
/// budget in every slot, amplitudes within [0, a_max], the EE over both energies; the
/// solution's scenario carries every active key.
#[test]
fn active_solves_recompute_by_hand() {
    for preset in ["paper-a", "paper-b"] {
        for budget in [None, Some("0"), Some("10"), Some("20")] {
            let set = budget.map(|b| format!("irs_power_budget_dbm={b}"));
            let overrides: Vec<&str> = set.iter().map(String::as_str).collect();
            let solution = active_solve(preset, &overrides);
            let s = &solution.scenario;
            assert!(s.irs_gain_max_db.is_some() && s.irs_noise_dbm.is_some());
            assert!(s.irs_power_budget_dbm.is_some() && s.irs_element_power_w.is_some());
            assert!(s.irs_amplifier_efficiency.is_some());
            let irs = ActiveIrs::of(s).unwrap();
            let links = Links::new(s);
            let d = &solution.design;
            let record = solution.active.as_ref().unwrap();
            let coefficients = active::coefficients(&record.irs_amplitudes, &d.irs_phases_rad);
            let (mut bits, mut irs_j) = (0.0, 0.0);
            for (n, &k) in d.schedule.iter().enumerate() {
                let u = &coefficients[n];
                assert!(
                    record.irs_amplitudes[n]
                        .iter()
                        .all(|a| (0.0..=irs.gain_max * (1.0 + 1e-12)).contains(a))
                );
                let p = d.power_w[k][n];
                let (ratio, out) = by_hand(&links, &irs, &d.trajectory[n + 1], k, p, u);
                assert!(
                    out <= irs.budget_w * (1.0 + 1e-9),
                    "{preset} {budget:?}: slot {n}"
                );
                assert!((record.output_power_w[n] / out - 1.0).abs() < 1e-6);
                bits += s.slot_s * s.bandwidth_hz * (1.0 + p * ratio).log2();
                irs_j += s.slot_s
                    * (u.len() as f64 * irs.element_power_w + out / irs.amplifier_efficiency);
            }
            let energy = propulsion_energy(s, &d.trajectory) + irs_j;
            let ee = solution.metrics.energy_efficiency_bits_per_j;
            assert!(
                (ee / (bits / energy) - 1.0).abs() < 1e-6,
                "{preset} {budget:?}"
            );
            assert!((record.irs_energy_j / irs_j - 1.0).abs() < 1e-6);
            assert!(record.history_bits_per_j.windows(2).all(|w| w[1] >= w[0]));
        }
    }
}

/// Demands, the near field and two jammers compose with the active IRS: each device's
/// demand met, and the design recomputing by hand.
#[test]
fn active_solves_compose_with_demands_near_field_and_two_jammers() {
    let cases: [(Scenario, &[&str]); 3] = [
        (
            Scenario::preset("paper-a").unwrap(),
            &["min_throughput_bits=1e6"],
        ),
        (
            Scenario::preset("paper-b").unwrap(),
            &["irs_channel=\"near-field\""],
        ),
        (crate::common::two_jammers(), &[]),
    ];
    for (base, extra) in cases {
        let mut all = vec!["irs_mode=\"active\""];
        all.extend_from_slice(extra);
        let s = base.with_overrides(&all).unwrap();
        let solution =
            irs_uav::solve(&s, &CpuKernels::new(), &irs_uav::SolveOptions::default()).unwrap();
        let (s, d) = (&solution.scenario, &solution.design);
        let irs = ActiveIrs::of(s).unwrap();
        let links = Links::new(s);
        let record = solution.active.as_ref().unwrap();
        let coefficients = active::coefficients(&record.irs_amplitudes, &d.irs_phases_rad);
        let mut device_bits = vec![0.0; s.devices()];
        for (n, &k) in d.schedule.iter().enumerate() {
            let u = &coefficients[n];
            let p = d.power_w[k][n];
            let (ratio, out) = by_hand(&links, &irs, &d.trajectory[n + 1], k, p, u);
            assert!(out <= irs.budget_w * (1.0 + 1e-9));
            device_bits[k] += s.slot_s * s.bandwidth_hz * (1.0 + p * ratio).log2();
        }
        if s.min_throughput_bits.is_some() {
            assert!(
                device_bits.iter().all(|b| *b >= 1e6 * (1.0 - 1e-9)),
                "{device_bits:?}"
            );
        }
        assert!(solution.metrics.energy_efficiency_bits_per_j > 0.0);
    }
}

/// What the active model does not cover yet is refused, naming the key and why.
#[test]
fn active_refuses_what_it_does_not_model() {
    let a = Scenario::preset("paper-a").unwrap();
    for (overrides, key) in [
        (
            vec!["irs_mode=\"active\"", "irs_amplitude=\"practical\""],
            "irs_amplitude",
        ),
        (
            vec!["irs_mode=\"active\"", "irs_phase_bits=2"],
            "irs_phase_bits",
        ),
        (
            vec![
                "irs_mode=\"active\"",
                "jammer_position_error_m=1",
                "robust_objective=\"mean\"",
            ],
            "robust_objective",
        ),
        (vec!["irs_mode=\"active\"", "irs_elements_x=0"], "irs_mode"),
        (vec!["irs_noise_dbm=-60"], "irs_noise_dbm"),
    ] {
        let err = a.with_overrides(&overrides).unwrap_err().to_string();
        assert!(err.contains(key), "{overrides:?}: {err}");
    }
}

/// Above the inline limit an active solution's amplitudes go to `irs_amplitudes.npy` beside
/// the phases' NPY, named by `active.irs_amplitudes_file`, and read back exactly; below it the
/// file of an earlier, larger solve is removed.
#[test]
fn amplitudes_go_to_npy_with_the_phases() {
    let solution = active_solve("paper-a", &[]);
    let dir = std::env::temp_dir().join(format!("irs-uav-active-npy-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    irs_uav::output::write_solution_inline_up_to(&dir, &solution, 0).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("solution.json")).unwrap()).unwrap();
    let record = &json["active"];
    assert_eq!(record["irs_amplitudes_file"], "irs_amplitudes.npy");
    assert!(record.get("irs_amplitudes").is_none());
    let back = irs_uav::output::read_phases_npy(&dir.join("irs_amplitudes.npy")).unwrap();
    assert_eq!(back, solution.active.as_ref().unwrap().irs_amplitudes);
    irs_uav::output::write_solution(&dir, &solution).unwrap();
    assert!(!dir.join("irs_amplitudes.npy").exists());
    assert!(!dir.join("irs_phases.npy").exists());
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("solution.json")).unwrap()).unwrap();
    assert_eq!(
        json["active"]["irs_amplitudes"].as_array().unwrap().len(),
        40
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A demand the active rounds cannot meet at a small budget is refused naming the key and the
/// budget, not reported as a solver defect.
#[test]
fn an_unmet_demand_at_a_small_budget_is_refused() {
    let s = Scenario::preset("paper-b")
        .unwrap()
        .with_overrides(&[
            "irs_mode=\"active\"",
            "irs_power_budget_dbm=0",
            "min_throughput_bits=2e6",
        ])
        .unwrap();
    let err =
        irs_uav::solve(&s, &CpuKernels::new(), &irs_uav::SolveOptions::default()).unwrap_err();
    assert!(
        matches!(err, irs_uav::Error::InvalidParameter { .. }),
        "{err}"
    );
    let text = err.to_string();
    assert!(
        text.contains("min_throughput_bits") && text.contains("P_A = 0 dBm"),
        "{text}"
    );
}

/// `evaluate` (and the jammer-position error) refuse an active scenario rather than score a
/// design with the passive model.
#[test]
fn evaluate_refuses_an_active_scenario() {
    let passive = Scenario::preset("paper-a").unwrap();
    let design = irs_uav::solve(
        &passive,
        &CpuKernels::new(),
        &irs_uav::SolveOptions::default(),
    )
    .unwrap()
    .design;
    let active = passive.with_overrides(&["irs_mode=\"active\""]).unwrap();
    let err = irs_uav::evaluate::evaluate(&active, design.clone(), irs_uav::Baseline::None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("irs_mode"), "{err}");
    let err = irs_uav::evaluate::jammer_error(&active, &design, 1.0, 10, 1)
        .unwrap_err()
        .to_string();
    assert!(err.contains("irs_mode"), "{err}");
}
