//! Each block of the alternating optimization against an independent oracle.

// Index loops over slots and devices read like the problem's rows.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use irs_uav::Scenario;
use irs_uav::backend::cpu::CpuKernels;
use irs_uav::backend::cpu::mm_slot::Spectrum;
use irs_uav::backend::cpu::phase::solve_slot;
use irs_uav::backend::{Kernels, PhaseMethod, PhaseSettings, PhaseTask};
use irs_uav::model::channel::{Links, Source};
use irs_uav::solve::{power, schedule};
use num_complex::Complex64;
use rand::{Rng, SeedableRng};

fn rng(seed: u64) -> rand_chacha::ChaCha12Rng {
    rand_chacha::ChaCha12Rng::seed_from_u64(seed)
}

/// max Σ log(1 + r_n p_n), Σ p ≤ budget, 0 ≤ p ≤ p_max, as an exponential-cone program.
fn water_fill_by_clarabel(ratios: &[f64], budget: f64, p_max: f64) -> Vec<f64> {
    let n = ratios.len();
    // variables: p_0..p_{n−1}, t_0..t_{n−1}; minimize −Σ t
    let mut q = vec![0.0; 2 * n];
    q[n..].iter_mut().for_each(|x| *x = -1.0);
    let (mut ai, mut aj, mut av, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut row = 0;
    let mut cones = Vec::new();
    for i in 0..n {
        // (t, 1, 1 + r p) ∈ K_exp: exp(t) ≤ 1 + r p; s = b − A x
        ai.extend([row, row + 2]);
        aj.extend([n + i, i]);
        av.extend([-1.0, -ratios[i]]);
        b.extend([0.0, 1.0, 1.0]);
        row += 3;
        cones.push(SupportedConeT::ExponentialConeT());
    }
    for i in 0..n {
        ai.extend([row, row + 1]);
        aj.extend([i, i]);
        av.extend([-1.0, 1.0]);
        b.extend([0.0, p_max]);
        row += 2;
    }
    for i in 0..n {
        ai.push(row);
        aj.push(i);
        av.push(1.0);
    }
    b.push(budget);
    row += 1;
    cones.push(SupportedConeT::NonnegativeConeT(2 * n + 1));
    let a = CscMatrix::new_from_triplets(row, 2 * n, ai, aj, av);
    let p = CscMatrix::zeros((2 * n, 2 * n));
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-9)
        .tol_gap_rel(1e-9)
        .tol_feas(1e-9)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).unwrap();
    solver.solve();
    let status = solver.solution.status;
    assert!(
        matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved),
        "clarabel: {status:?}"
    );
    solver.solution.x[..n].to_vec()
}

/// Every phase method.
const METHODS: [PhaseMethod; 4] = [
    PhaseMethod::Auto,
    PhaseMethod::Plain,
    PhaseMethod::Adaptive,
    PhaseMethod::Family,
];

#[test]
fn water_filling_matches_clarabel() {
    let mut r = rng(7);
    for case in 0..30 {
        let n = r.gen_range(1..25);
        // SINR per watt spanning 0.1 to 1e3, some slots useless (0)
        let ratios: Vec<f64> = (0..n)
            .map(|_| {
                if r.gen_bool(0.1) {
                    0.0
                } else {
                    10f64.powf(r.gen_range(-1.0..3.0))
                }
            })
            .collect();
        let p_max = 0.398;
        let budget = r.gen_range(0.05..1.2) * n as f64 * p_max;
        let ours = power::water_fill(&ratios, budget, p_max);
        let oracle = water_fill_by_clarabel(&ratios, budget, p_max);
        let objective =
            |p: &[f64]| -> f64 { ratios.iter().zip(p).map(|(r, p)| (1.0 + r * p).ln()).sum() };
        // Feasibility exact; objectives within the interior-point tolerance (1e-6 relative:
        // clarabel stops at 1e-9 gaps but the log objective is flat near the optimum).
        assert!(ours.powers.iter().sum::<f64>() <= budget * (1.0 + 1e-12));
        assert!(ours.powers.iter().all(|&p| (0.0..=p_max).contains(&p)));
        let (a, b) = (objective(&ours.powers), objective(&oracle));
        assert!(
            a >= b - 1e-6 * b.abs().max(1e-9),
            "case {case}: {a} vs clarabel {b}"
        );
        // A slot with r = 0 takes any power in the oracle's optimum: compare the others.
        for ((x, y), _) in ours
            .powers
            .iter()
            .zip(&oracle)
            .zip(&ratios)
            .filter(|(_, r)| **r > 0.0)
        {
            assert!(
                (x - y).abs() < 1e-4 * p_max,
                "case {case}: power {x} vs {y}"
            );
        }
    }
}

#[test]
fn water_filling_spends_budget_or_caps() {
    let wf = power::water_fill(&[1.0, 2.0, 3.0], 10.0, 0.5);
    assert_eq!(wf.powers, vec![0.5, 0.5, 0.5]);
    assert_eq!(wf.level, None);
    let wf = power::water_fill(&[1.0, 2.0, 3.0], 0.6, 0.5);
    assert!((wf.powers.iter().sum::<f64>() - 0.6).abs() < 1e-9);
    assert!(wf.powers[2] >= wf.powers[1] && wf.powers[1] >= wf.powers[0]);
}

/// Water-filling as the solver first wrote it, a plain transcription kept as the reference
/// for the faster paths: sort every breakpoint, walk to the piece that meets the budget and,
/// where that level overspends by rounding, bisect from 0 evaluating every midpoint.
fn water_fill_reference(ratios: &[f64], budget: f64, p_max: f64) -> (Vec<f64>, Option<f64>) {
    let powers = |mu: f64| -> Vec<f64> {
        ratios
            .iter()
            .map(|&r| {
                if r > 0.0 {
                    (mu - 1.0 / r).clamp(0.0, p_max)
                } else {
                    0.0
                }
            })
            .collect()
    };
    let useful = ratios.iter().filter(|&&r| r > 0.0).count();
    if useful as f64 * p_max <= budget {
        return (powers(f64::INFINITY), None);
    }
    let mut breaks: Vec<(f64, f64)> = ratios
        .iter()
        .filter(|&&r| r > 0.0)
        .flat_map(|&r| [(1.0 / r, 1.0), (1.0 / r + p_max, -1.0)])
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
    if powers(level).iter().sum::<f64>() > budget {
        let (mut lo, mut hi) = (0.0_f64, level);
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if powers(mid).iter().sum::<f64>() > budget {
                hi = mid;
            } else {
                lo = mid;
            }
            if hi - lo <= 1e-15 * hi {
                break;
            }
        }
        level = lo;
    }
    (powers(level), Some(level))
}

/// The dual bound's price search as the solver first wrote it (every bisection step sums every
/// slot's power), kept as the reference for the early-stopping sum: prices, value and
/// schedule.
fn dual_bound_reference(
    ratios: &[Vec<f64>],
    budget: f64,
    max_power: f64,
    rounds: usize,
) -> (f64, Vec<f64>, Vec<usize>) {
    let (k, n) = (ratios.len(), ratios[0].len());
    let priced = |r: f64, price: f64| schedule::priced_slot(r, price, max_power);
    let value = |prices: &[f64]| {
        let mut total: f64 = prices.iter().map(|l| l * budget).sum();
        let mut best_of = vec![0; n];
        for i in 0..n {
            let mut best = f64::NEG_INFINITY;
            for d in 0..k {
                let v = priced(ratios[d][i], prices[d]).0;
                if v > best {
                    (best, best_of[i]) = (v, d);
                }
            }
            total += best;
        }
        (total, best_of)
    };
    let mut prices = vec![0.0; k];
    let ceiling =
        std::f64::consts::LOG2_E * ratios.iter().flatten().fold(0.0_f64, |a, &r| a.max(r));
    let mut current = value(&prices).0;
    for _ in 0..rounds {
        let before = current;
        for d in 0..k {
            let others: Vec<f64> = (0..n)
                .map(|i| {
                    (0..k)
                        .filter(|&o| o != d)
                        .map(|o| priced(ratios[o][i], prices[o]).0)
                        .fold(0.0, f64::max)
                })
                .collect();
            let slope = |price: f64| {
                budget
                    - (0..n)
                        .map(|i| {
                            let (v, p) = priced(ratios[d][i], price);
                            if v > others[i] { p } else { 0.0 }
                        })
                        .sum::<f64>()
            };
            let (mut lo, mut hi) = (0.0, ceiling);
            if slope(0.0) >= 0.0 {
                prices[d] = 0.0;
                continue;
            }
            for _ in 0..100 {
                let mid = 0.5 * (lo + hi);
                if slope(mid) < 0.0 {
                    lo = mid
                } else {
                    hi = mid
                }
                if hi - lo <= 1e-15 * hi {
                    break;
                }
            }
            prices[d] = hi;
        }
        current = value(&prices).0;
        if before - current <= 1e-13 * current.abs() {
            break;
        }
    }
    let (total, best_of) = value(&prices);
    (total, prices, best_of)
}

/// [`schedule::dual_bound`] against its reference transcription, to the last bit: the
/// schedule it suggests starts the block's local search, so any drift would change solves.
#[test]
fn dual_bound_is_bit_for_bit_the_reference() {
    let mut r = rng(29);
    for case in 0..200 {
        let k = r.gen_range(1..6);
        let n = r.gen_range(1..120);
        let ratios: Vec<Vec<f64>> = (0..k)
            .map(|_| (0..n).map(|_| 10f64.powf(r.gen_range(-2.0..5.0))).collect())
            .collect();
        let p_max = 0.1;
        let budget = p_max * n as f64 * r.gen_range(0.05..1.1);
        let ours = schedule::dual_bound(&ratios, budget, p_max, 50);
        let (value, prices, best_of) = dual_bound_reference(&ratios, budget, p_max, 50);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            (ours.value.to_bits(), bits(&ours.prices), &ours.schedule),
            (value.to_bits(), bits(&prices), &best_of),
            "case {case}"
        );
    }
}

/// The schedule block's incremental water-filling (one slot out, one in, the breakpoints kept
/// sorted) against water-filling the changed slot list from scratch, which is its definition,
/// and that one against the reference transcription above:
/// the bits and the level must agree to the last bit, not to a tolerance, because the local
/// search compares moves' gains at 1e-12 and must take the same moves. The ratios repeat
/// (ties among the breakpoints), include zeros and ones so small that 1/r + p_max rounds to
/// 1/r (where the walk overspends and the bisection takes over), and budgets both bind and
/// do not.
#[test]
fn incremental_water_filling_is_bit_for_bit_the_full_one() {
    let mut r = rng(23);
    let palette = [0.0, 1e-20, 3e-17, 0.5, 0.5, 1.0, 2.0, 2.0, 7.5, 1e3, 4e8];
    for case in 0..3_000 {
        let n = r.gen_range(1..40);
        let ratios: Vec<f64> = (0..n)
            .map(|_| {
                if r.gen_bool(0.5) {
                    palette[r.gen_range(0..palette.len())]
                } else {
                    10f64.powf(r.gen_range(-3.0..6.0))
                }
            })
            .collect();
        let mut slots: Vec<usize> = (0..n).filter(|_| r.gen_bool(0.6)).collect();
        // Any order: the block appends slots as they move in.
        for i in (1..slots.len()).rev() {
            slots.swap(i, r.gen_range(0..=i));
        }
        let outside: Vec<usize> = (0..n).filter(|i| !slots.contains(i)).collect();
        let remove = match slots.len() {
            0 => usize::MAX,
            len if r.gen_bool(0.7) => slots[r.gen_range(0..len)],
            _ => usize::MAX,
        };
        let add = (!outside.is_empty() && r.gen_bool(0.7))
            .then(|| outside[r.gen_range(0..outside.len())]);
        let p_max = [0.1, 1.0, 1e-9][case % 3];
        let budget = p_max * n as f64 * r.gen_range(0.01..1.2);
        let list: Vec<usize> = slots
            .iter()
            .copied()
            .filter(|&j| j != remove)
            .chain(add)
            .collect();
        let own: Vec<f64> = list.iter().map(|&i| ratios[i]).collect();
        let full = power::water_fill(&own, budget, p_max);
        let (powers, level) = water_fill_reference(&own, budget, p_max);
        let bit = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(
            (bit(&full.powers), full.level.map(f64::to_bits)),
            (bit(&powers), level.map(f64::to_bits)),
            "case {case}: water_fill({own:?}, {budget}, {p_max})"
        );
        let bits: f64 = schedule::device_value(&ratios, &list, budget, p_max).0;
        let kept = power::Breakpoints::of(&ratios, &slots, p_max);
        let (fast_bits, fast_level) =
            kept.water_filled(&ratios, &slots, remove, add, budget, p_max);
        assert_eq!(
            (fast_bits.to_bits(), fast_level.map(f64::to_bits)),
            (bits.to_bits(), full.level.map(f64::to_bits)),
            "case {case}: ratios {ratios:?}, slots {slots:?}, remove {remove}, add {add:?}, \
             budget {budget}, p_max {p_max}"
        );
    }
}

#[test]
fn schedule_lp_optimum_is_integral_and_best_device() {
    let mut r = rng(11);
    for _ in 0..10 {
        let k = r.gen_range(1..6);
        let n = r.gen_range(1..30);
        let rates: Vec<Vec<f64>> = (0..k)
            .map(|_| (0..n).map(|_| r.gen_range(0.0..5.0)).collect())
            .collect();
        let u = schedule::lp_relaxation(&rates).unwrap();
        let best = schedule::best_device(&rates);
        for slot in 0..n {
            for dev in 0..k {
                let expect = if best[slot] == dev { 1.0 } else { 0.0 };
                // interior-point solutions are integral up to its tolerance
                assert!((u[dev][slot] - expect).abs() < 1e-5, "u = {}", u[dev][slot]);
            }
        }
    }
}

#[test]
fn schedule_improvement_never_loses_and_spreads_budget() {
    // Five identical devices: one device in every slot would run out of budget; the
    // improvement spreads the slots until every device can transmit at p_max, the optimum
    // (any schedule with at most N p̄ / p_max = 10 slots per device reaches it).
    let ratios = vec![vec![10.0; 40]; 5];
    let mut sched = vec![0; 40];
    let before: f64 = {
        let wf = power::water_fill(&ratios[0], 40.0 * 0.1, 0.398);
        wf.powers.iter().map(|p| (1.0 + 10.0 * p).log2()).sum()
    };
    let after = schedule::improve(&mut sched, &ratios, 40.0 * 0.1, 0.398);
    assert!(after > before);
    let optimum = 40.0 * (1.0f64 + 10.0 * 0.398).log2();
    assert!(
        (after - optimum).abs() < 1e-9 * optimum,
        "{after} vs {optimum}"
    );
    for d in 0..5 {
        let count = sched.iter().filter(|&&k| k == d).count();
        assert!(count <= 10, "device {d} has {count} slots");
    }
}

fn small_irs(mx: u32, mz: u32, jammer: &str) -> Scenario {
    let mut s = Scenario::preset(jammer).unwrap();
    s.irs_elements_x = mx;
    s.irs_elements_z = mz;
    s
}

fn sinr_of(links: &Links, q: &[f64; 3], k: usize, theta: &[f64]) -> f64 {
    let g = links.gain(Source::Device(k), q, theta);
    links.sinr(1.0, g, links.jamming_w(q, theta))
}

#[test]
fn lambda_max_matches_dense_eigen_solver() {
    let mut r = rng(3);
    for _ in 0..20 {
        let m = r.gen_range(2..12);
        let mut rand_c = || Complex64::new(r.gen_range(-1.0..1.0), r.gen_range(-1.0..1.0));
        let xj: Vec<Complex64> = (0..m).map(|_| rand_c()).collect();
        let xk: Vec<Complex64> = (0..m).map(|_| rand_c()).collect();
        let eta = 0.3 + (xj[0].re + 1.0);
        // Φ = x̄_j x_jᵀ − η x̄_k x_kᵀ, dense
        let phi = nalgebra::DMatrix::<Complex64>::from_fn(m, m, |a, b| {
            xj[a].conj() * xj[b] - eta * xk[a].conj() * xk[b]
        });
        let eig = phi.symmetric_eigenvalues();
        let dense = eig.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        // The one-jammer spectrum, whose λ_max is the closed form.
        let ours = Spectrum::of(&xk, std::slice::from_ref(&xj)).lambda_max(eta);
        assert!(
            (ours - dense).abs() < 1e-9 * dense.abs().max(1.0),
            "{ours} vs {dense}"
        );
    }
}

#[test]
fn phase_iterations_never_lower_the_sinr() {
    for (preset, method) in ["paper-a", "paper-b"]
        .into_iter()
        .flat_map(|p| METHODS.map(|m| (p, m)))
    {
        let s = Scenario::preset(preset).unwrap();
        let links = Links::new(&s);
        for q in [
            [150.0, 60.0, 100.0],
            [205.0, 100.0, 100.0],
            [300.0, 180.0, 100.0],
        ] {
            for k in 0..5 {
                let mut prev = f64::NEG_INFINITY;
                let mut theta = Vec::new();
                for _ in 0..60 {
                    let out = solve_slot(
                        &links,
                        &PhaseTask {
                            position: q,
                            device: k,
                            init: theta.clone(),
                        },
                        &PhaseSettings {
                            max_iterations: 3,
                            tolerance: 0.0,
                            method,
                        },
                    );
                    let exact = sinr_of(&links, &q, k, &out.phases);
                    assert!(
                        (exact - out.ratio).abs() <= 1e-9 * exact,
                        "reported ratio is exact"
                    );
                    assert!(
                        exact >= prev * (1.0 - 1e-12),
                        "{preset} {method:?} {q:?} k={k}: {exact} < {prev}"
                    );
                    prev = exact;
                    theta = out.phases;
                }
            }
        }
    }
}

#[test]
fn no_jammer_gives_the_co_phasing_optimum() {
    let mut s = Scenario::preset("paper-a").unwrap();
    s.jammer_power_dbm = Some(-300.0); // 1e-33 W: no jammer to speak of
    let links = Links::new(&s);
    let q = [180.0, 90.0, 100.0];
    for (k, method) in (0..5).flat_map(|k| METHODS.map(|m| (k, m))) {
        let run = |init: Vec<f64>| {
            solve_slot(
                &links,
                &PhaseTask {
                    position: q,
                    device: k,
                    init,
                },
                &PhaseSettings {
                    method,
                    ..PhaseSettings::default()
                },
            )
        };
        // From co-phasing the MM stays there; from an arbitrary start it climbs to it and
        // stops once an iteration gains less than the 1e-7 tolerance (hence 1e-6 below).
        let (start, arbitrary) = (run(Vec::new()), run(vec![0.3; 150]));
        // |h_ku| + Σ |h_kr[i]| |h_ru[i]|: the triangle inequality, reached by co-phasing.
        let mut h_ru = vec![Complex64::new(0.0, 0.0); 150];
        links.irs_uav(&q, &mut h_ru);
        let amplitude = links.direct(Source::Device(k), &q).norm()
            + links.device_irs[k]
                .iter()
                .zip(&h_ru)
                .map(|(a, b)| a.norm() * b.norm())
                .sum::<f64>();
        let best = amplitude * amplitude / links.noise_floor_w();
        assert!(
            (start.ratio - best).abs() <= 1e-12 * best,
            "{} vs {}",
            start.ratio,
            best
        );
        assert!(
            (arbitrary.ratio - best).abs() <= 1e-6 * best,
            "{} vs {}",
            arbitrary.ratio,
            best
        );
    }
}

/// Best SINR over a grid of phases, refined by cyclic fine 1-D searches.
fn exhaustive(links: &Links, q: &[f64; 3], k: usize, m: usize, steps: usize) -> f64 {
    let tau = std::f64::consts::TAU;
    let mut theta = vec![0.0; m];
    let mut best = (f64::NEG_INFINITY, theta.clone());
    let total = steps.pow(m as u32);
    for code in 0..total {
        let mut c = code;
        for t in theta.iter_mut() {
            *t = (c % steps) as f64 * tau / steps as f64;
            c /= steps;
        }
        let v = sinr_of(links, q, k, &theta);
        if v > best.0 {
            best = (v, theta.clone());
        }
    }
    let (mut value, mut theta) = best;
    let mut width = tau / steps as f64;
    for _ in 0..30 {
        for i in 0..m {
            let centre = theta[i];
            for j in -20..=20 {
                let mut t = theta.clone();
                t[i] = centre + width * j as f64 / 20.0;
                let v = sinr_of(links, q, k, &t);
                if v > value {
                    value = v;
                    theta = t;
                }
            }
        }
        width *= 0.5;
    }
    value
}

#[test]
fn phases_match_exhaustive_search_for_small_irs() {
    let db = |x: f64| 10.0 * x.log10();
    let mut r = rng(5);
    for (mx, mz, steps) in [(1, 1, 360), (1, 2, 90), (3, 1, 48), (2, 2, 24)] {
        for (preset, method) in ["paper-a", "paper-b"]
            .into_iter()
            .flat_map(|p| METHODS.map(|m| (p, m)))
        {
            let s = small_irs(mx, mz, preset);
            let links = Links::new(&s);
            for _ in 0..3 {
                let q = [r.gen_range(100.0..300.0), r.gen_range(20.0..180.0), 100.0];
                let k = r.gen_range(0..5);
                let ours = solve_slot(
                    &links,
                    &PhaseTask {
                        position: q,
                        device: k,
                        init: Vec::new(),
                    },
                    &PhaseSettings {
                        max_iterations: 5000,
                        tolerance: 1e-12,
                        method,
                    },
                );
                let oracle = exhaustive(&links, &q, k, (mx * mz) as usize, steps);
                let gap = db(oracle) - db(ours.ratio);
                assert!(
                    gap.abs() <= 0.05,
                    "M = {}, {preset}, {method:?}, q = {q:?}: MM {:.4} dB vs search {:.4} dB",
                    mx * mz,
                    db(ours.ratio),
                    db(oracle)
                );
            }
        }
    }
}

/// The adaptive step and the family search never end below plain MM from the same start at
/// the same cap, on every slot of both presets' straight lines (M = 150 and 2 400, the
/// scheduled device of each slot in turn). Measured: at M = 2 400 in setup (a) after 50
/// iterations the adaptive step is 0.4 dB above plain MM, the family search 1.4 dB.
#[test]
fn accelerated_phases_never_end_below_plain_mm() {
    use irs_uav::model::Design;
    let db = |x: f64| 10.0 * x.log10();
    for (preset, mx) in [
        ("paper-a", 15),
        ("paper-b", 15),
        ("paper-a", 240),
        ("paper-b", 240),
    ] {
        let mut s = Scenario::preset(preset).unwrap();
        s.irs_elements_x = mx;
        let links = Links::new(&s);
        let line = Design::straight_line(&s);
        for (n, q) in line[1..]
            .iter()
            .enumerate()
            .step_by(if mx > 15 { 4 } else { 1 })
        {
            for cap in [10, 50, 400] {
                let run = |method| {
                    let task = PhaseTask {
                        position: *q,
                        device: n % 5,
                        init: Vec::new(),
                    };
                    // No early stop: the methods are compared at the cap itself (with the
                    // default 1e-7 tolerance, either may stop within 1e-7 of its own limit).
                    let settings = PhaseSettings {
                        max_iterations: cap,
                        tolerance: 0.0,
                        method,
                    };
                    solve_slot(&links, &task, &settings).ratio
                };
                let plain = run(PhaseMethod::Plain);
                for method in [PhaseMethod::Adaptive, PhaseMethod::Family] {
                    let ours = run(method);
                    assert!(
                        db(ours) >= db(plain) - 1e-6,
                        "{preset}, M = {}, slot {n}, cap {cap}: {method:?} {:.6} dB < plain {:.6} dB",
                        mx * 10,
                        db(ours),
                        db(plain)
                    );
                }
            }
        }
    }
}

#[test]
fn water_filling_stays_within_budget_at_extreme_ratios() {
    // Ratios over 80 decades, as the scenario's ranges allow: where 1/r dwarfs p_max the
    // breakpoints 1/r and 1/r + p_max coincide in f64, and the exact walk alone overshot the
    // budget by up to 50 % (found by the fuzz test); the budget must hold to rounding.
    let mut r = rng(17);
    for _ in 0..100_000 {
        let n = r.gen_range(1..6);
        let ratios: Vec<f64> = (0..n)
            .map(|_| {
                if r.gen_bool(0.2) {
                    0.0
                } else {
                    10f64.powf(r.gen_range(-40.0..40.0))
                }
            })
            .collect();
        let p_max = 10f64.powf(r.gen_range(-3.0..1.0));
        let budget = p_max * r.gen_range(0.0..n as f64);
        let wf = power::water_fill(&ratios, budget, p_max);
        let spent: f64 = wf.powers.iter().sum();
        assert!(
            spent <= budget * (1.0 + 1e-12),
            "{ratios:?}, p_max {p_max}, budget {budget}: spent {spent}"
        );
        assert!(wf.powers.iter().all(|&p| (0.0..=p_max).contains(&p)));
    }
}

/// Every `every`-th slot of the straight line at M = M_x · M_z, each slot's device in turn,
/// from co-phasing.
fn line_tasks(preset: &str, mx: u32, every: usize) -> (Links, Vec<PhaseTask>) {
    let s = Scenario {
        irs_elements_x: mx,
        ..Scenario::preset(preset).unwrap()
    };
    let links = Links::new(&s);
    let tasks = irs_uav::model::Design::straight_line(&s)[1..]
        .iter()
        .enumerate()
        .step_by(every)
        .map(|(n, q)| PhaseTask {
            position: *q,
            device: n % s.devices(),
            init: Vec::new(),
        })
        .collect();
    (links, tasks)
}

fn with(method: PhaseMethod, max_iterations: u32) -> PhaseSettings {
    PhaseSettings {
        method,
        max_iterations,
        ..PhaseSettings::default()
    }
}

/// `auto` is plain MM, bit for bit, on every slot whose MM stops within `AUTO_MM_STEPS`; on
/// the others it hands over to the family search from where MM's cap left it, so it ends at
/// or above plain MM capped there. Both presets, M = 150 to 2 400 (where setup (a)'s slots
/// crawl).
#[test]
fn auto_is_plain_mm_until_its_cap_then_never_below_it() {
    use irs_uav::backend::kernels::AUTO_MM_STEPS;
    let mut handed_over = 0;
    for (preset, mx) in [
        ("paper-a", 15),
        ("paper-b", 15),
        ("paper-a", 240),
        ("paper-b", 60),
    ] {
        let (links, tasks) = line_tasks(preset, mx, 3);
        for task in &tasks {
            let plain = solve_slot(&links, task, &with(PhaseMethod::Plain, 400));
            let capped = solve_slot(&links, task, &with(PhaseMethod::Plain, AUTO_MM_STEPS));
            let auto = solve_slot(&links, task, &with(PhaseMethod::Auto, 400));
            if auto == plain {
                continue;
            }
            assert!(
                plain.iterations > AUTO_MM_STEPS,
                "{preset}, M = {}: MM stopped within its cap, yet auto differs",
                mx * 10
            );
            handed_over += 1;
            assert!(auto.iterations > AUTO_MM_STEPS && auto.iterations <= 400);
            assert!(
                auto.ratio >= capped.ratio,
                "{preset}: auto {} below MM at its cap {}",
                auto.ratio,
                capped.ratio
            );
        }
    }
    eprintln!("{handed_over} slots handed over to the family search");
    assert!(handed_over > 0, "no slot reached the family search");
}

/// The slow tail `auto` exists for: on setup (a)'s straight line at M = 2 400 (every eighth
/// slot), from co-phasing, plain MM is still more than 0.1 dB short of the converged SINR
/// after 400 iterations on some slot (0.4 to 0.95 dB when measured), and `auto` at the same
/// budget is within 1e-3 dB of it on every slot. The converged SINR is the better of plain
/// MM at 20 000 iterations (the paper's step run long, an oracle independent of the family
/// search) and the family search at 400.
#[test]
fn auto_has_no_slow_tail() {
    let cap = 400;
    let (links, tasks) = line_tasks("paper-a", 240, 8);
    let mut worst_plain: f64 = 0.0;
    for (n, task) in tasks.iter().enumerate() {
        let long = solve_slot(&links, task, &with(PhaseMethod::Plain, 20_000));
        let family = solve_slot(&links, task, &with(PhaseMethod::Family, 400));
        let best = long.ratio.max(family.ratio);
        let db = |r: f64| 10.0 * (best / r).log10();
        let plain = solve_slot(&links, task, &with(PhaseMethod::Plain, cap));
        let auto = solve_slot(&links, task, &with(PhaseMethod::Auto, cap));
        worst_plain = worst_plain.max(db(plain.ratio));
        eprintln!(
            "slot {n}: plain {:.4} dB short in {} iterations, auto {:.4} dB in {}",
            db(plain.ratio),
            plain.iterations,
            db(auto.ratio),
            auto.iterations
        );
        assert!(
            db(auto.ratio) <= 1e-3,
            "slot {n}: auto {:.4} dB short of the converged SINR",
            db(auto.ratio)
        );
    }
    assert!(
        worst_plain > 0.1,
        "plain MM has no slow tail here ({worst_plain:.4} dB): the case tests nothing"
    );
}

/// The scheduling block's warm starts: `better_starts` keeps a start of higher SINR than
/// co-phasing (the slot's optimized phases) and replaces one of lower SINR (random phases)
/// by co-phasing, judged on the exact SINR.
#[test]
fn better_starts_keep_the_start_of_higher_sinr() {
    let (links, tasks) = line_tasks("paper-b", 15, 5);
    let settings = with(PhaseMethod::Plain, 400);
    let (mut kept, mut replaced) = (0, 0);
    for task in &tasks {
        let optimized = solve_slot(&links, task, &settings).phases;
        let mut draw = rng(task.device as u64);
        let foreign: Vec<f64> = (0..links.elements())
            .map(|_| draw.gen_range(0.0..std::f64::consts::TAU))
            .collect();
        let co_phased = solve_slot(&links, task, &with(PhaseMethod::Plain, 0)).phases;
        let sinr = |p: &[f64]| sinr_of(&links, &task.position, task.device, p);
        let mut starts = vec![
            PhaseTask {
                init: optimized.clone(),
                ..task.clone()
            },
            PhaseTask {
                init: foreign.clone(),
                ..task.clone()
            },
        ];
        irs_uav::solve::phase::better_starts(&links, &mut starts);
        for (start, given) in starts.iter().zip([&optimized, &foreign]) {
            if sinr(given) >= sinr(&co_phased) * (1.0 + 1e-9) {
                assert_eq!(&start.init, given, "a better start was dropped");
                kept += 1;
            } else if sinr(given) < sinr(&co_phased) * (1.0 - 1e-9) {
                assert!(start.init.is_empty(), "a worse start was kept");
                replaced += 1;
            }
        }
    }
    assert!(
        kept > 0 && replaced > 0,
        "kept {kept}, replaced {replaced}: a one-sided case"
    );
}

/// The CPU kernels choose the scheduling block's warm starts inside each slot's solve
/// (`phase_mm_from_better`): the same outcomes, bit for bit, as `better_starts` on the host
/// and then `phase_mm`, over starts of higher SINR than co-phasing (optimized phases), of
/// lower (random phases) and empty ones. Planted: the choice inverted fails.
#[test]
fn better_starts_inside_the_solve_match_the_host_choice() {
    let (links, tasks) = line_tasks("paper-b", 15, 5);
    let settings = PhaseSettings::default();
    let mut starts = Vec::new();
    for (i, task) in tasks.iter().enumerate() {
        let mut draw = rng(100 + i as u64);
        let init = match i % 3 {
            0 => solve_slot(&links, task, &with(PhaseMethod::Plain, 400)).phases,
            1 => (0..links.elements())
                .map(|_| draw.gen_range(0.0..std::f64::consts::TAU))
                .collect(),
            _ => Vec::new(),
        };
        starts.push(PhaseTask {
            init,
            ..task.clone()
        });
    }
    let fused = CpuKernels::new()
        .phase_mm_from_better(&links, &starts, &settings)
        .unwrap();
    let mut chosen = starts.clone();
    irs_uav::solve::phase::better_starts(&links, &mut chosen);
    let host = CpuKernels::new()
        .phase_mm(&links, &chosen, &settings)
        .unwrap();
    assert_eq!(fused.len(), host.len());
    for (a, b) in fused.iter().zip(&host) {
        assert_eq!(a.phases, b.phases);
        assert_eq!(a.ratio.to_bits(), b.ratio.to_bits());
        assert_eq!(a.iterations, b.iterations);
    }
    let (kept, replaced) = starts
        .iter()
        .zip(&chosen)
        .filter(|(s, _)| !s.init.is_empty())
        .fold((0, 0), |(k, r), (s, c)| {
            if s.init == c.init {
                (k + 1, r)
            } else {
                (k, r + 1)
            }
        });
    assert!(kept > 0 && replaced > 0, "kept {kept}, replaced {replaced}");
}

/// The CPU kernels, saying that they are of f32 precision (as the GPU's are): a proposal's
/// phases are then solved from both starts, and
/// [`irs_uav::solve::phase::optimize_proposed`] must keep per slot the better of the solve
/// from the current phases and the solve from co-phasing.
struct BothStarts;

impl Kernels for BothStarts {
    fn name(&self) -> String {
        "cpu, both starts".into()
    }

    fn channel_gains(
        &self,
        links: &Links,
        positions: &[[f64; 3]],
        phases: &[Vec<f64>],
    ) -> irs_uav::Result<irs_uav::model::Gains> {
        CpuKernels::new().channel_gains(links, positions, phases)
    }

    fn channels(
        &self,
        links: &Links,
        positions: &[[f64; 3]],
        phases: &[Vec<f64>],
    ) -> irs_uav::Result<Vec<Vec<Complex64>>> {
        CpuKernels::new().channels(links, positions, phases)
    }

    fn weighted_cascades(
        &self,
        links: &Links,
        positions: &[[f64; 3]],
        weights: &[Vec<Complex64>],
    ) -> irs_uav::Result<Vec<Vec<Complex64>>> {
        CpuKernels::new().weighted_cascades(links, positions, weights)
    }

    /// f32's policy on the f64 kernels.
    fn profile(&self) -> irs_uav::backend::Profile {
        irs_uav::backend::Profile {
            precision: irs_uav::backend::Precision::F32,
            batches_pay: false,
        }
    }

    fn phase_mm(
        &self,
        links: &Links,
        tasks: &[PhaseTask],
        settings: &PhaseSettings,
    ) -> irs_uav::Result<Vec<irs_uav::backend::PhaseOutcome>> {
        CpuKernels::new().phase_mm(links, tasks, settings)
    }

    fn phase_mm_from_better(
        &self,
        links: &Links,
        tasks: &[PhaseTask],
        settings: &PhaseSettings,
    ) -> irs_uav::Result<Vec<irs_uav::backend::PhaseOutcome>> {
        CpuKernels::new().phase_mm_from_better(links, tasks, settings)
    }
}

/// With `auto`, the CPU solves a proposal's phases from co-phasing alone; kernels that ask
/// for both starts get, slot by slot, the better of that and the solve from the current
/// phases (here short MM runs from random phases, some of which end above co-phasing's).
#[test]
fn proposals_from_both_starts_keep_the_better_solve() {
    use irs_uav::solve::phase::{optimize, optimize_proposed};
    let (links, tasks) = line_tasks("paper-b", 15, 2);
    let positions: Vec<[f64; 3]> = tasks.iter().map(|t| t.position).collect();
    let devices: Vec<usize> = tasks.iter().map(|t| t.device).collect();
    let mut draw = rng(7);
    let init: Vec<Vec<f64>> = tasks
        .iter()
        .map(|_| {
            (0..links.elements())
                .map(|_| draw.gen_range(0.0..std::f64::consts::TAU))
                .collect()
        })
        .collect();
    let settings = with(PhaseMethod::Auto, 6);
    let fresh = vec![Vec::new(); tasks.len()];
    let cold = optimize(
        &CpuKernels::new(),
        &links,
        &positions,
        &devices,
        &fresh,
        &settings,
    )
    .unwrap();
    let warm = optimize(
        &CpuKernels::new(),
        &links,
        &positions,
        &devices,
        &init,
        &settings,
    )
    .unwrap();
    let cpu = optimize_proposed(
        &CpuKernels::new(),
        &links,
        &positions,
        &devices,
        &init,
        &settings,
    )
    .unwrap();
    let both =
        optimize_proposed(&BothStarts, &links, &positions, &devices, &init, &settings).unwrap();
    let mut from_warm = 0;
    for n in 0..tasks.len() {
        assert_eq!(
            cpu[n], cold[n],
            "slot {n}: the CPU's proposal is the cold solve"
        );
        let better = if cold[n].ratio > warm[n].ratio {
            &cold[n]
        } else {
            from_warm += 1;
            &warm[n]
        };
        assert_eq!(&both[n], better, "slot {n}");
    }
    assert!(from_warm > 0, "no slot's warm solve was the better one");
}
