//! Oracles shared by the integration tests: exhaustive enumeration and the water-filled
//! throughput of a schedule, written out plainly (independently of the block searches they
//! check), and the two-jammer scenario. Each test binary uses only some of them.
#![allow(dead_code)]

use irs_uav::Scenario;
use irs_uav::scenario::Jammer;
use irs_uav::solve::power;

/// The paper's setup (a) with its remote jammer plus a second beside the IRS (setup (b)'s
/// position, at 27 dBm): `examples/scenarios/two-jammers.toml`.
pub fn two_jammers() -> Scenario {
    Scenario::preset("paper-a").unwrap().with_jammers(vec![
        Jammer {
            position: [250.0, 50.0, 0.0],
            power_dbm: 30.0,
        },
        Jammer {
            position: [210.0, 100.0, 0.0],
            power_dbm: 27.0,
        },
    ])
}

/// Calls `visit` with every vector of `len` digits in `0..base` (base^len of them, in
/// counting order with digit 0 fastest).
pub fn every_assignment(base: usize, len: usize, mut visit: impl FnMut(&[usize])) {
    let mut digits = vec![0; len];
    loop {
        visit(&digits);
        let mut i = 0;
        while i < len {
            digits[i] += 1;
            if digits[i] < base {
                break;
            }
            digits[i] = 0;
            i += 1;
        }
        if i == len {
            return;
        }
    }
}

/// Each device's water-filled bits (log2 units) under a schedule: its budget over its own
/// slots, at the ratios `ratios[k][n]` (SINR per watt).
pub fn device_bits(sched: &[usize], ratios: &[Vec<f64>], budget: f64, p_max: f64) -> Vec<f64> {
    (0..ratios.len())
        .map(|k| {
            let own: Vec<f64> = (0..sched.len())
                .filter(|&n| sched[n] == k)
                .map(|n| ratios[k][n])
                .collect();
            let wf = power::water_fill(&own, budget, p_max);
            own.iter()
                .zip(&wf.powers)
                .map(|(r, p)| (1.0 + p * r).log2())
                .sum::<f64>()
        })
        .collect()
}

/// The water-filled throughput of a schedule (log2 units): [`device_bits`] summed.
pub fn throughput(sched: &[usize], ratios: &[Vec<f64>], budget: f64, p_max: f64) -> f64 {
    device_bits(sched, ratios, budget, p_max).iter().sum()
}
