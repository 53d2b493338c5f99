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
    ratios.iter().map(move |&r| power_at(level, r, max_power))
}

/// One slot's water-filled power at level μ: clamp(μ − 1/r, 0, p_max), 0 where r ≤ 0.
fn power_at(level: f64, r: f64, max_power: f64) -> f64 {
    if r > 0.0 {
        (level - 1.0 / r).clamp(0.0, max_power)
    } else {
        0.0
    }
}

/// A useful slot's (r > 0) two breakpoints of the spent power in μ, with the change of its
/// slope at each: it starts at μ = 1/r and saturates at 1/r + p_max.
fn breakpoint_pair(r: f64, max_power: f64) -> [(f64, f64); 2] {
    [(1.0 / r, 1.0), (1.0 / r + max_power, -1.0)]
}

/// The breakpoints of the spent power in μ, as [`water_fill`] sorts them: for each useful
/// slot (r > 0) in the order given, its [`breakpoint_pair`], sorted by μ with ties in that
/// order.
fn sorted_breaks(ratios: impl Iterator<Item = f64>, max_power: f64) -> Vec<(f64, f64)> {
    let mut breaks: Vec<(f64, f64)> = ratios
        .filter(|&r| r > 0.0)
        .flat_map(|r| breakpoint_pair(r, max_power))
        .collect();
    breaks.sort_by(|a, b| a.0.total_cmp(&b.0));
    breaks
}

/// The water level where the spent power, piecewise linear between the sorted `breaks`,
/// meets `budget` (the walk of [`water_fill`]); `breaks` must not be empty.
fn walk_level(mut breaks: impl Iterator<Item = (f64, f64)>, budget: f64) -> f64 {
    let first = breaks.next().expect("a useful slot");
    let (mut spent, mut slope, mut at) = (0.0, 0.0, first.0);
    let mut level = at;
    for (b, change) in std::iter::once(first).chain(breaks) {
        let next = spent + slope * (b - at);
        if next >= budget {
            level = at + (budget - spent) / slope;
            break;
        }
        (spent, at) = (next, b);
        slope += change;
        level = at;
    }
    level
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
    let breaks = sorted_breaks(ratios.iter().copied(), max_power);
    let mut level = walk_level(breaks.into_iter(), budget);
    // The walk's level can overspend by rounding (in two of three of the schedule block's
    // evaluations at N = 1 000), and by more where 1/r_n dwarfs p_max (r_n below about
    // 1e-16/p_max, so 1/r_n + p_max rounds to 1/r_n); bisection then finds the level that
    // stays within the budget.
    let spent: f64 = powers_at(level, ratios, max_power).sum();
    if spent > budget {
        level = bisect_level(ratios, budget, max_power, level);
    }
    WaterFilling {
        powers: powers_at(level, ratios, max_power).collect(),
        level: Some(level),
    }
}

/// One device's water-filling kept for many "what if" evaluations: the bits
/// Σ log2(1 + p r) of its slots with one slot taken out and one put in, bit for bit what
/// water-filling the changed slot list from scratch gives ([`Breakpoints::water_filled`]),
/// without sorting the breakpoints again (they are sorted once, per change of the slots).
/// The schedule block's local search evaluates its moves this way.
#[derive(Clone, Debug, Default)]
pub struct Breakpoints {
    /// (μ, slope change, slot) of [`water_fill`]'s walk for the slots given, in its order.
    entries: Vec<(f64, f64, usize)>,
}

impl Breakpoints {
    /// The breakpoints of the device whose SINR per watt in slot i is `ratios[i]`, over
    /// `slots` in that order.
    pub fn of(ratios: &[f64], slots: &[usize], max_power: f64) -> Breakpoints {
        let mut entries: Vec<(f64, f64, usize)> = slots
            .iter()
            .filter(|&&i| ratios[i] > 0.0)
            .flat_map(|&i| breakpoint_pair(ratios[i], max_power).map(|(mu, c)| (mu, c, i)))
            .collect();
        // The same stable sort as `sorted_breaks`, so ties keep the slots' order.
        entries.sort_by(|a, b| a.0.total_cmp(&b.0));
        Breakpoints { entries }
    }

    /// Water-filling `budget` over `slots` (those of [`Breakpoints::of`]) without `remove`
    /// and with `add` last: Σ log2(1 + p r) and the water level (`None` when the budget does
    /// not bind), bit for bit what [`water_fill`] gives for that slot list. Removing a slot's
    /// breakpoints keeps the others' order, and a slot added last sorts after every equal
    /// key, so the walk meets the same sequence without sorting again; where its level
    /// overspends by rounding, the same bisection follows.
    pub fn water_filled(
        &self,
        ratios: &[f64],
        slots: &[usize],
        remove: usize,
        add: Option<usize>,
        budget: f64,
        max_power: f64,
    ) -> (f64, Option<f64>) {
        let own = || {
            slots
                .iter()
                .copied()
                .filter(move |&j| j != remove)
                .chain(add)
                .map(|j| ratios[j])
        };
        let useful = own().filter(|&r| r > 0.0).count();
        let level = (useful as f64 * max_power > budget).then(|| {
            let extra = add.map(|a| ratios[a]).filter(|&r| r > 0.0);
            let added = extra
                .map(|r| breakpoint_pair(r, max_power))
                .into_iter()
                .flatten();
            let kept = self
                .entries
                .iter()
                .filter(|e| e.2 != remove)
                .map(|e| (e.0, e.1));
            let level = walk_level(merge_after_ties(kept, added), budget);
            let spent: f64 = own().map(|r| power_at(level, r, max_power)).sum();
            if spent > budget {
                let own: Vec<f64> = own().collect();
                bisect_level(&own, budget, max_power, level)
            } else {
                level
            }
        });
        // Without a level every useful slot runs at p_max, as at an infinite one.
        let mu = level.unwrap_or(f64::INFINITY);
        let bits = own()
            .map(|r| (1.0 + power_at(mu, r, max_power) * r).log2())
            .sum();
        (bits, level)
    }
}

/// The sorted `base` and sorted `late` merged as a stable sort of `base` followed by `late`
/// would order them: on equal keys, `base` first.
fn merge_after_ties(
    base: impl Iterator<Item = (f64, f64)>,
    late: impl Iterator<Item = (f64, f64)>,
) -> impl Iterator<Item = (f64, f64)> {
    let (mut base, mut late) = (base.peekable(), late.peekable());
    std::iter::from_fn(move || match (base.peek(), late.peek()) {
        (Some(b), Some(l)) if b.0.total_cmp(&l.0).is_gt() => late.next(),
        (Some(_), _) => base.next(),
        (None, _) => late.next(),
    })
}

/// The highest water level in `[0, hi]` found by bisection whose spent power stays within
/// the budget.
///
/// The spent power is non-decreasing in μ in floating point too (each slot's power is, and so
/// is their sum in a fixed order), so one evaluation settles every midpoint on its side. `hi`
/// overspends, usually by rounding alone: a probe two ulps below it that stays within the
/// budget settles all of the fifty-odd halvings to 1e-15, and one 1e-12 below the first forty
/// or so. The search returns the same level as evaluating every midpoint.
fn bisect_level(ratios: &[f64], budget: f64, max_power: f64, hi: f64) -> f64 {
    let spent = |mu: f64| powers_at(mu, ratios, max_power).sum::<f64>();
    // The highest μ known to stay within the budget, and the lowest known to overspend.
    let (mut within, mut over) = (f64::NEG_INFINITY, hi);
    for probe in [hi * (1.0 - 2.0 * f64::EPSILON), hi * (1.0 - 1e-12)] {
        if spent(probe) > budget {
            over = probe;
        } else {
            within = probe;
            break;
        }
    }
    let (mut lo, mut hi) = (0.0_f64, hi);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        let overspends = if mid <= within {
            false
        } else if mid >= over {
            true
        } else {
            let o = spent(mid) > budget;
            if o {
                over = mid;
            } else {
                within = mid;
            }
            o
        };
        if overspends {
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
