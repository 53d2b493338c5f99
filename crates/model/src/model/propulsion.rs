//! Rotary-wing propulsion power P(v) and flight energy (docs/model.md; Zeng, Xu and Zhang 2019).

use crate::scenario::Propulsion;

/// The induced-power factor (√(1 + v⁴/(4v0⁴)) − v²/(2v0²))^½, written so that it stays
/// accurate at high speed, where the two terms nearly cancel.
pub fn induced_factor(p: &Propulsion, speed_mps: f64) -> f64 {
    let x = speed_mps * speed_mps / (2.0 * p.induced_velocity_mps.powi(2));
    // √(1 + x²) − x = 1 / (√(1 + x²) + x)
    (1.0 / ((1.0 + x * x).sqrt() + x)).sqrt()
}

/// Coefficient of v³ in P(v): ½ d0 ρ s A.
pub fn parasite_coefficient(p: &Propulsion) -> f64 {
    0.5 * p.fuselage_drag_ratio * p.air_density * p.rotor_solidity * p.rotor_disc_area_m2
}

/// P(v) in W.
pub fn power_w(p: &Propulsion, speed_mps: f64) -> f64 {
    let v2 = speed_mps * speed_mps;
    p.blade_profile_w * (1.0 + 3.0 * v2 / p.tip_speed_mps.powi(2))
        + p.induced_w * induced_factor(p, speed_mps)
        + parasite_coefficient(p) * v2 * speed_mps
}

/// Speeds of the N slots of a trajectory of N+1 waypoints, `v[n] = ‖q[n] − q[n−1]‖/Δt`, in m/s.
pub fn speeds_mps(trajectory: &[[f64; 3]], slot_s: f64) -> Vec<f64> {
    trajectory
        .windows(2)
        .map(|w| crate::geometry::distance(&w[0], &w[1]) / slot_s)
        .collect()
}

/// Propulsion energy of the flight, `E = Δt Σ_n P(v[n])`, in J.
pub fn flight_energy_j(p: &Propulsion, trajectory: &[[f64; 3]], slot_s: f64) -> f64 {
    speeds_mps(trajectory, slot_s)
        .into_iter()
        .map(|v| slot_s * power_w(p, v))
        .sum()
}
