//! Power block: each device's water-filling over the slots where it is scheduled.
//!
//! For device k with SINR-per-watt r_n in its slots, maximize Σ_n log2(1 + p_n r_n) subject
//! to Σ_n p_n ≤ N p̄ (its average budget over all N slots) and 0 ≤ p_n ≤ p_max. The KKT
//! conditions give p_n = clamp(μ − 1/r_n, 0, p_max) for a water level μ set by the budget;
//! the spent power is piecewise linear and non-decreasing in μ, so μ follows exactly from
//! its sorted breakpoints.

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
    // The spent power is piecewise linear in μ: slot n starts at μ = 1/r_n and saturates at
    // 1/r_n + p_max. Walk the sorted breakpoints to the piece where it meets the budget.
    let mut breaks: Vec<(f64, f64)> = ratios
        .iter()
        .filter(|&&r| r > 0.0)
        .flat_map(|&r| [(1.0 / r, 1.0), (1.0 / r + max_power, -1.0)])
        .collect();
    breaks.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (mut spent, mut slope, mut at) = (0.0, 0.0, breaks[0].0);
    let mut level = at;
    for &(b, change) in &breaks {
        let next = spent + slope * (b - at);
        if next >= budget {
            level = at + (budget - spent) / slope;
            break;
        }
        (spent, at) = (next, b);
        slope += change;
        level = at;
    }
    // Where 1/r_n dwarfs p_max (r_n below about 1e-16/p_max), 1/r_n + p_max rounds to 1/r_n and
    // the walk can overshoot; bisection then finds the level that stays within the budget.
    let spent: f64 = powers_at(level, ratios, max_power).sum();
    if spent > budget {
        level = bisect_level(ratios, budget, max_power, level);
    }
    WaterFilling {
        powers: powers_at(level, ratios, max_power).collect(),
        level: Some(level),
    }
}

/// The highest water level in `[0, hi]` found by bisection whose spent power stays within
/// the budget.
fn bisect_level(ratios: &[f64], budget: f64, max_power: f64, hi: f64) -> f64 {
    let (mut lo, mut hi) = (0.0_f64, hi);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if powers_at(mid, ratios, max_power).sum::<f64>() > budget {
            hi = mid;
        } else {
            lo = mid;
        }
        if hi - lo <= 1e-15 * hi {
            break;
        }
    }
    lo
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
