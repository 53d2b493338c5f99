//! A minimum throughput per device (`min_throughput_bits`): the schedule-and-power block
//! against exhaustive search under demands, and full solves whose designs meet every demand
//! when recomputed from the design alone.

// Index loops over slots and devices read like the problem's rows.

use irs_uav::backend::cpu::CpuKernels;
use irs_uav::solve::schedule;
use irs_uav::{Error, Scenario, SolveOptions, solve};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha12Rng;

use crate::common;
use common::{device_bits, every_assignment};

/// The best total over all K^N schedules that meet every demand, if any does.
fn exhaustive(ratios: &[Vec<f64>], budget: f64, p_max: f64, demands: &[f64]) -> Option<f64> {
    let mut best: Option<f64> = None;
    every_assignment(ratios.len(), ratios[0].len(), |sched| {
        let bits = device_bits(sched, ratios, budget, p_max);
        if bits.iter().zip(demands).all(|(b, d)| *b >= *d) {
            let total: f64 = bits.iter().sum();
            best = Some(best.map_or(total, |b: f64| b.max(total)));
        }
    });
    best
}

#[test]
fn demands_in_the_block_match_exhaustive_search() {
    // K ≤ 3, N ≤ 8, demands drawn up to what each device would get alone. Counts how often
    // the block meets feasible demands and reaches the constrained optimum; whatever it
    // returns meets every demand and never exceeds the optimum.
    let mut rng = ChaCha12Rng::seed_from_u64(21);
    let (mut feasible, mut found, mut optimal) = (0, 0, 0);
    let mut worst: f64 = 0.0;
    for _ in 0..300 {
        let k = rng.gen_range(2..=3);
        let n = rng.gen_range(2..=8);
        let ratios: Vec<Vec<f64>> = (0..k)
            .map(|_| {
                (0..n)
                    .map(|_| 10f64.powf(rng.gen_range(0.0..3.0)))
                    .collect()
            })
            .collect();
        let (budget, p_max) = (n as f64 * 0.1, 0.398);
        let demands: Vec<f64> = (0..k)
            .map(|d| {
                let alone = schedule::alone_bits(&ratios, d, budget, p_max);
                alone * rng.gen_range(0.0..0.6) / k as f64
            })
            .collect();
        let rates: Vec<Vec<f64>> = ratios
            .iter()
            .map(|r| r.iter().map(|x| (1.0 + p_max * x).log2()).collect())
            .collect();
        let mut sched = schedule::best_device(&rates);
        let ours = schedule::improve_with_demands(&mut sched, &ratios, budget, p_max, &demands);
        let best = exhaustive(&ratios, budget, p_max, &demands);
        if let Ok(total) = ours {
            let bits = device_bits(&sched, &ratios, budget, p_max);
            for (b, d) in bits.iter().zip(&demands) {
                assert!(*b >= d * (1.0 - 1e-12), "a demand is not met: {b} < {d}");
            }
            let best = best.expect("a schedule meeting every demand exists");
            assert!(total <= best * (1.0 + 1e-12));
            worst = worst.max(1.0 - total / best);
            if total >= best * (1.0 - 1e-12) {
                optimal += 1;
            }
            found += 1;
        }
        if best.is_some() {
            feasible += 1;
        }
    }
    println!("feasible {feasible}, met {found}, optimal {optimal}, worst loss {worst:.2e}");
    // Measured: demands met in 283 of the 285 feasible cases, the constrained optimum in 273
    // of those 283, the worst a local optimum 17 % below it (moves that would break a demand
    // are not taken, so the search can stop short of a schedule two moves away).
    assert!(
        found * 100 >= feasible * 95,
        "demands met in {found} of {feasible}"
    );
    assert!(
        optimal * 100 >= found * 90,
        "optimal in {optimal} of {found}"
    );
    assert!(worst < 0.25, "worst loss {worst}");
}

#[test]
fn solved_designs_meet_every_demand_from_the_design_alone() {
    // Full solves with demands: each device's bits, recomputed from the returned design with
    // the model's formulas (evaluate: gains from the phases, Shannon rate per slot), meet its
    // demand; the EE is below the unconstrained one.
    for (preset, demand) in [
        ("paper-a", vec![3e6; 5]),
        ("paper-a", vec![1e6, 1e6, 3e6, 0.0, 2e6]),
        ("paper-b", vec![8e6; 5]),
    ] {
        let free = solve(
            &Scenario::preset(preset).unwrap(),
            &CpuKernels::new(),
            &SolveOptions::default(),
        )
        .unwrap();
        let scenario = Scenario {
            min_throughput_bits: Some(irs_uav::scenario::Demand::PerDevice(demand.clone())),
            ..Scenario::preset(preset).unwrap()
        };
        let solution = solve(&scenario, &CpuKernels::new(), &SolveOptions::default()).unwrap();
        let links = irs_uav::model::Links::new(&scenario);
        let d = &solution.design;
        let mut bits = vec![0.0; scenario.devices()];
        for (n, &k) in d.schedule.iter().enumerate() {
            let q = &d.trajectory[n + 1];
            let theta = &d.irs_phases_rad[n];
            let g = links.gain(irs_uav::model::channel::Source::Device(k), q, theta);
            let sinr = links.sinr(d.power_w[k][n], g, links.jamming_w(q, theta));
            bits[k] += scenario.slot_s * scenario.bandwidth_hz * (1.0 + sinr).log2();
        }
        for (k, (b, need)) in bits.iter().zip(&demand).enumerate() {
            assert!(
                *b >= need * (1.0 - 1e-9),
                "{preset}: device {k} has {b} < {need}"
            );
        }
        let total: f64 = bits.iter().sum();
        assert!((total - solution.metrics.throughput_bits).abs() <= 1e-9 * total);
        assert!(
            solution.metrics.energy_efficiency_bits_per_j
                <= free.metrics.energy_efficiency_bits_per_j * (1.0 + 1e-3)
        );
    }
}

#[test]
fn an_unmeetable_demand_names_the_device() {
    let scenario = Scenario {
        min_throughput_bits: Some(irs_uav::scenario::Demand::Each(6e6)),
        ..Scenario::preset("paper-a").unwrap()
    };
    let err = solve(&scenario, &CpuKernels::new(), &SolveOptions::default()).unwrap_err();
    assert!(err.is_invalid_input(), "{err}");
    let text = err.to_string();
    assert!(text.contains("min_throughput_bits (device "), "{text}");
    assert!(matches!(err, Error::InvalidParameter { .. }));
    // A list of the wrong length is refused before any solving.
    let wrong = Scenario {
        min_throughput_bits: Some(irs_uav::scenario::Demand::PerDevice(vec![1e6; 3])),
        ..Scenario::preset("paper-a").unwrap()
    };
    assert!(
        wrong
            .validate()
            .unwrap_err()
            .to_string()
            .contains("one per device")
    );
}
