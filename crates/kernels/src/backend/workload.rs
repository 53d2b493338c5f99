//! The benchmark workload, shared by the kernels' own tests, `irs-uav bench` and
//! `benches/kernels.rs`: the paper's setup (a) with an M-element IRS and N slots on the
//! straight line, one phase task per slot.

use crate::backend::PhaseTask;
use crate::model::{Design, Links};
use crate::scenario::Scenario;

/// An M_x × M_z array as square as M allows (150 is the paper's 15 × 10).
pub fn shape(m: usize) -> (u32, u32) {
    let mut m_z = (m as f64).sqrt() as usize;
    while m_z > 1 && !m.is_multiple_of(m_z) {
        m_z -= 1;
    }
    ((m / m_z.max(1)) as u32, m_z.max(1) as u32)
}

/// The paper's scenario (a) with an M-element IRS, and N slot positions on the straight line
/// (also the workload of `benches/kernels.rs`).
pub fn workload(m: usize, n: usize) -> (Links, Vec<[f64; 3]>) {
    let mut scenario = Scenario::preset("paper-a").expect("a built-in preset");
    (scenario.irs_elements_x, scenario.irs_elements_z) = shape(m);
    scenario.slot_s = scenario.flight_time_s / n as f64;
    let positions = Design::straight_line(&scenario)[1..].to_vec();
    (Links::new(&scenario), positions)
}

/// One phase task per slot, the devices taken in turn, each starting from co-phasing.
pub fn phase_tasks(links: &Links, positions: &[[f64; 3]]) -> Vec<PhaseTask> {
    positions
        .iter()
        .enumerate()
        .map(|(i, q)| PhaseTask {
            position: *q,
            device: i % links.devices.len(),
            init: Vec::new(),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_multiply_to_m_and_match_the_paper() {
        assert_eq!(shape(150), (15, 10));
        for m in [150, 1_024, 16_384, 262_144, 1_048_576] {
            let (x, z) = shape(m);
            assert_eq!(x as usize * z as usize, m);
        }
        assert_eq!(shape(1_048_576), (1024, 1024));
        assert_eq!(shape(7), (7, 1));
    }
}
