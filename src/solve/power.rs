//! Power block: each device's water-filling over the slots where it is scheduled.
//!
//! For device k with SINR-per-watt r_n in its slots, maximize Σ_n log2(1 + p_n r_n) subject
//! to Σ_n p_n ≤ N p̄ (its average budget over all N slots) and 0 ≤ p_n ≤ p_max. The KKT
//! conditions give p_n = clamp(μ − 1/r_n, 0, p_max) for a water level μ set by the budget;
//! μ is found by bisection (the spent power is continuous and non-decreasing in μ).

/// The optimal powers of one device and its water level (`None` when the budget does not
/// bind, i.e. every slot runs at p_max).
#[derive(Clone, Debug, PartialEq)]
pub struct WaterFilling {
    /// p_n in W, one per entry of the input ratios (0 where the ratio is 0).
    pub powers: Vec<f64>,
    /// The water level μ in W, or `None` when every useful slot runs at p_max.
    pub level: Option<f64>,
}

fn powers_at(level: f64, ratios: &[f64], max_power: f64) -> impl Iterator<Item = f64> + '_ {
    ratios.iter().map(move |&r| {
        if r > 0.0 {
            (level - 1.0 / r).clamp(0.0, max_power)
        } else {
            0.0
        }
    })
}

/// Water-filling with a total budget (W·slots) and a per-slot cap.
pub fn water_fill(ratios: &[f64], budget: f64, max_power: f64) -> WaterFilling {
    let useful = ratios.iter().filter(|&&r| r > 0.0).count();
    if useful as f64 * max_power <= budget {
        return WaterFilling {
            powers: powers_at(f64::INFINITY, ratios, max_power).collect(),
            level: None,
        };
    }
    // Bracket: at lo nothing is spent, at hi every useful slot is at p_max.
    let (mut lo, mut hi) = (0.0_f64, 0.0_f64);
    for &r in ratios.iter().filter(|&&r| r > 0.0) {
        hi = hi.max(max_power + 1.0 / r);
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        let spent: f64 = powers_at(mid, ratios, max_power).sum();
        if spent > budget {
            hi = mid;
        } else {
            lo = mid;
        }
        if hi - lo <= 1e-15 * hi {
            break;
        }
    }
    WaterFilling {
        powers: powers_at(lo, ratios, max_power).collect(),
        level: Some(lo),
    }
}

/// Powers of all devices for a schedule: `ratios[n]` is the SINR per watt of the device
/// scheduled in slot n. Returns `power[k][n]` (zero outside k's slots) and each device's
/// water level.
pub fn allocate(
    schedule: &[usize],
    ratios: &[f64],
    devices: usize,
    avg_power_w: f64,
    max_power_w: f64,
) -> (Vec<Vec<f64>>, Vec<Option<f64>>) {
    let n = schedule.len();
    let budget = n as f64 * avg_power_w;
    let mut power = vec![vec![0.0; n]; devices];
    let mut levels = vec![None; devices];
    for k in 0..devices {
        let slots: Vec<usize> = (0..n).filter(|&i| schedule[i] == k).collect();
        let own: Vec<f64> = slots.iter().map(|&i| ratios[i]).collect();
        let wf = water_fill(&own, budget, max_power_w);
        for (&i, p) in slots.iter().zip(wf.powers) {
            power[k][i] = p;
        }
        levels[k] = wf.level;
    }
    (power, levels)
}

/// The power device k would use in a slot it is not scheduled in, were it given that slot:
/// μ − 1/r at its water level μ when its budget binds, otherwise what its budget has left,
/// both clamped to `[0, p_max]` (W).
pub fn candidate_power(
    ratio: f64,
    level: Option<f64>,
    spent_w: f64,
    budget_w: f64,
    max_power_w: f64,
) -> f64 {
    match level {
        Some(mu) if ratio > 0.0 => (mu - 1.0 / ratio).clamp(0.0, max_power_w),
        Some(_) => 0.0,
        None => (budget_w - spent_w).clamp(0.0, max_power_w),
    }
}
