//! Is a design one the scenario allows? Checked before any design is reported: shapes,
//! endpoints and altitude, speeds, powers and budgets, phases on the grid of b-bit phase
//! shifters, and finite numbers everywhere.
//!
//! Tolerances are relative, because the trajectory comes from an interior-point solver whose
//! constraints hold to about 1e-8 of their scale: [`REL_TOL`] of V_max Δt for a step, of
//! p_max for a power, of N p̄ for a budget, and of the flight's scale (its reach, at least
//! 1 m) for positions.

use super::metrics::{Design, Metrics};
use crate::error::{Error, Result};
use crate::geometry::distance;
use crate::scenario::Scenario;

/// Relative slack of every inequality of the design.
pub const REL_TOL: f64 = 1e-6;

fn infeasible(what: String) -> Error {
    Error::Infeasible { what }
}

/// Checks every constraint of the problem on `design`; the error names the first broken one.
pub fn check(scenario: &Scenario, design: &Design) -> Result<()> {
    check_shapes(scenario, design)?;
    check_finite(design)?;
    check_flight(scenario, design)?;
    check_powers(scenario, design)?;
    check_phase_grid(scenario, design)
}

/// Metrics that can be reported: finite and not negative.
pub fn check_metrics(metrics: &Metrics) -> Result<()> {
    let values = [
        ("energy efficiency", metrics.energy_efficiency_bits_per_j),
        ("throughput", metrics.throughput_bits),
        ("energy", metrics.energy_j),
    ];
    for (name, v) in values {
        if !(v.is_finite() && v >= 0.0) {
            return Err(Error::NotFinite {
                stage: "metrics",
                what: format!("{name} = {v}"),
            });
        }
    }
    Ok(())
}

fn check_shapes(s: &Scenario, d: &Design) -> Result<()> {
    let (n, k, m) = (s.slots(), s.devices(), s.elements());
    let shape_ok = d.trajectory.len() == n + 1
        && d.schedule.len() == n
        && d.power_w.len() == k
        && d.power_w.iter().all(|p| p.len() == n)
        && d.irs_phases_rad.len() == n
        && d.irs_phases_rad.iter().all(|p| p.len() == m);
    if !shape_ok {
        return Err(infeasible(format!(
            "the design's arrays do not match N = {n}, K = {k}, M = {m}"
        )));
    }
    if let Some((slot, &device)) = d.schedule.iter().enumerate().find(|(_, dev)| **dev >= k) {
        return Err(infeasible(format!(
            "slot {slot} serves device {device}, but there are {k} devices"
        )));
    }
    Ok(())
}

fn check_finite(d: &Design) -> Result<()> {
    let finite = |v: &f64| v.is_finite();
    let ok = d.trajectory.iter().flatten().all(finite)
        && d.power_w.iter().flatten().all(finite)
        && d.irs_phases_rad.iter().flatten().all(finite);
    if ok {
        Ok(())
    } else {
        Err(Error::NotFinite {
            stage: "design",
            what: "a waypoint, power or phase is not a finite number".into(),
        })
    }
}

fn check_flight(s: &Scenario, d: &Design) -> Result<()> {
    let scale = (s.slots() as f64 * s.max_step_m()).max(1.0);
    let n = s.slots();
    for (name, want, got) in [
        ("start", s.start, d.trajectory[0]),
        ("end", s.end, d.trajectory[n]),
    ] {
        if distance(&want, &got) > REL_TOL * scale {
            return Err(infeasible(format!(
                "the trajectory's {name} {got:?} is not the scenario's {want:?}"
            )));
        }
    }
    for (i, q) in d.trajectory.iter().enumerate() {
        if (q[2] - s.altitude_m).abs() > REL_TOL * scale {
            return Err(infeasible(format!(
                "waypoint {i} is at z = {} m, not at altitude_m = {} m",
                q[2], s.altitude_m
            )));
        }
    }
    let limit = s.max_step_m() * (1.0 + REL_TOL);
    for (slot, w) in d.trajectory.windows(2).enumerate() {
        let step = distance(&w[0], &w[1]);
        if step > limit {
            return Err(infeasible(format!(
                "slot {slot} flies at {} m/s, above max_speed_mps = {} m/s",
                step / s.slot_s,
                s.max_speed_mps
            )));
        }
    }
    Ok(())
}

fn check_powers(s: &Scenario, d: &Design) -> Result<()> {
    let p_max = s.max_power_w();
    let budget = s.slots() as f64 * s.avg_power_w();
    for (k, powers) in d.power_w.iter().enumerate() {
        for (slot, &p) in powers.iter().enumerate() {
            let scheduled = d.schedule[slot] == k;
            if p < 0.0 || p > p_max * (1.0 + REL_TOL) || (!scheduled && p != 0.0) {
                return Err(infeasible(format!(
                    "device {k} transmits {p} W in slot {slot} (p_max = {p_max} W, {})",
                    if scheduled {
                        "scheduled"
                    } else {
                        "not scheduled there"
                    }
                )));
            }
        }
        let spent: f64 = powers.iter().sum();
        if spent > budget * (1.0 + REL_TOL) {
            return Err(infeasible(format!(
                "device {k} spends {spent} W·slots, above its budget N p̄ = {budget} W·slots"
            )));
        }
    }
    Ok(())
}

/// With b-bit phase shifters, every phase is a level 2π l / 2^b (to 1e-9 of a level's width).
fn check_phase_grid(s: &Scenario, d: &Design) -> Result<()> {
    let Some(bits) = s.irs_phase_bits else {
        return Ok(());
    };
    let step = std::f64::consts::TAU / f64::from(1u32 << bits);
    for (slot, phases) in d.irs_phases_rad.iter().enumerate() {
        if let Some((i, &theta)) = phases
            .iter()
            .enumerate()
            .find(|(_, t)| ((*t / step) - (*t / step).round()).abs() > 1e-9)
        {
            return Err(infeasible(format!(
                "phase {i} of slot {slot} is {theta} rad, not on the {bits}-bit grid \
                 2π l / {} (irs_phase_bits = {bits})",
                1u32 << bits
            )));
        }
    }
    Ok(())
}

/// With `min_throughput_bits`, every device collects at least its demand (to a relative
/// 1e-9): `slot_bits[n]` are the bits of slot n, served by `design.schedule[n]`.
pub fn check_demands(s: &Scenario, d: &Design, slot_bits: &[f64]) -> Result<()> {
    if s.min_throughput_bits.is_none() {
        return Ok(());
    }
    let mut bits = vec![0.0; s.devices()];
    for (n, &k) in d.schedule.iter().enumerate() {
        bits[k] += slot_bits[n];
    }
    for (k, (&got, need)) in bits.iter().zip(s.demands_bits()).enumerate() {
        if got < need * (1.0 - 1e-9) {
            return Err(infeasible(format!(
                "device {k} collects {got} bits, below its min_throughput_bits {need}"
            )));
        }
    }
    Ok(())
}
