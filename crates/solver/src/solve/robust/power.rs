//! The power block of a robust design: for each device, maximize Σ_n Σ_s μ_s log2(1 + p_n r_ns)
//! over its slots n (r_ns its SINR per watt in slot n and draw s, μ_s the draws' weights)
//! subject to Σ_n p_n ≤ N p̄ and 0 ≤ p_n ≤ p_max. The problem is concave and separable once
//! the budget is priced: at price ν each slot maximizes Σ_s μ_s log2(1 + p r_ns) − ν p, a
//! 1-D concave problem whose derivative falls in p (bisection), and the spent power falls
//! in ν (an outer bisection meets the budget). With one draw this is the nominal
//! water-filling (`solve::power`).

/// Bisection steps of both searches: each halves an interval, so 100 steps reach the
/// rounding of an f64 from any bracket the powers and prices here span.
const BISECTIONS: usize = 100;

/// d/dp of Σ_s μ_s ln(1 + p r_s) (nats per watt).
fn slope(ratios: &[f64], weights: &[f64], p: f64) -> f64 {
    ratios
        .iter()
        .zip(weights)
        .map(|(r, w)| w * r / (1.0 + p * r))
        .sum()
}

/// The power in `[0, p_max]` that maximizes Σ_s μ_s ln(1 + p r_s) − ν p.
fn priced_power(ratios: &[f64], weights: &[f64], price: f64, max_power: f64) -> f64 {
    if slope(ratios, weights, max_power) >= price {
        return max_power;
    }
    if slope(ratios, weights, 0.0) <= price {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0, max_power);
    for _ in 0..BISECTIONS {
        let mid = 0.5 * (lo + hi);
        if slope(ratios, weights, mid) > price {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    lo
}

/// One device's powers in its slots: `ratios[n][s]` its SINR per watt in its n-th slot and
/// draw s, a budget of `budget` W·slots, at most `max_power` W per slot. The powers never
/// spend more than the budget.
pub fn weighted_water_fill(
    ratios: &[Vec<f64>],
    weights: &[f64],
    budget: f64,
    max_power: f64,
) -> Vec<f64> {
    let at = |price: f64| -> Vec<f64> {
        ratios
            .iter()
            .map(|r| priced_power(r, weights, price, max_power))
            .collect()
    };
    let free = at(0.0);
    if free.iter().sum::<f64>() <= budget {
        return free;
    }
    // The spent power falls in the price; hi always spends within the budget.
    let mut lo = 0.0;
    let mut hi = ratios
        .iter()
        .map(|r| slope(r, weights, 0.0))
        .fold(0.0, f64::max);
    for _ in 0..BISECTIONS {
        let mid = 0.5 * (lo + hi);
        if at(mid).iter().sum::<f64>() > budget {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    at(hi)
}

/// Powers of every device for `schedule`: `ratios[n][s]` is the SINR per watt of the device
/// scheduled in slot n in draw s. Returns `power[k][n]` (zero outside k's slots).
pub fn allocate(
    schedule: &[usize],
    ratios: &[Vec<f64>],
    weights: &[f64],
    devices: usize,
    avg_power_w: f64,
    max_power_w: f64,
) -> Vec<Vec<f64>> {
    let n = schedule.len();
    let budget = n as f64 * avg_power_w;
    let mut power = vec![vec![0.0; n]; devices];
    for (k, row) in power.iter_mut().enumerate() {
        let slots: Vec<usize> = (0..n).filter(|&i| schedule[i] == k).collect();
        let own: Vec<Vec<f64>> = slots.iter().map(|&i| ratios[i].clone()).collect();
        for (&i, p) in slots
            .iter()
            .zip(weighted_water_fill(&own, weights, budget, max_power_w))
        {
            row[i] = p;
        }
    }
    power
}
