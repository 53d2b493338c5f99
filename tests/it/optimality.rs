//! The joint schedule-and-power block against exhaustive search, its dual bound, and the
//! local-optimality check of whole designs (`irs-uav check`).

// Index loops over slots and devices read like the problem's rows.

use irs_uav::Scenario;
use irs_uav::backend::cpu::CpuKernels;
use irs_uav::check::{self, CheckSettings, MoveKind};
use irs_uav::solve::schedule;
use irs_uav::{SolveOptions, solve};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha12Rng;

use crate::common;
use common::{every_assignment, throughput};

/// The best of all K^N schedules, each with its powers water-filled.
fn exhaustive(ratios: &[Vec<f64>], budget: f64, p_max: f64) -> f64 {
    let mut best = f64::NEG_INFINITY;
    every_assignment(ratios.len(), ratios[0].len(), |sched| {
        best = best.max(throughput(sched, ratios, budget, p_max));
    });
    best
}

/// Random small blocks: K ≤ 3 devices, N ≤ 8 slots, ratios over four decades, budgets from
/// "one slot at p_max" to "every slot at p_max".
fn small_block(rng: &mut ChaCha12Rng) -> (Vec<Vec<f64>>, f64, f64) {
    let k = rng.gen_range(1..=3);
    let n = rng.gen_range(1..=8);
    let ratios = (0..k)
        .map(|_| {
            (0..n)
                .map(|_| 10f64.powf(rng.gen_range(-1.0..3.0)))
                .collect()
        })
        .collect();
    let p_max = 0.398;
    let budget = p_max * rng.gen_range(0.3..n as f64);
    (ratios, budget, p_max)
}

#[test]
fn improved_schedules_match_exhaustive_search() {
    // The local search (reassignments and swaps) from the LP's closed form against all K^N
    // schedules. Its moves are not a proof of global optimality, so the test also counts
    // how often it reaches the optimum exactly and bounds the loss where it does not.
    let mut rng = ChaCha12Rng::seed_from_u64(5);
    let cases = 300;
    let mut exact = 0;
    let mut worst: f64 = 0.0;
    for _ in 0..cases {
        let (ratios, budget, p_max) = small_block(&mut rng);
        let rates: Vec<Vec<f64>> = ratios
            .iter()
            .map(|r| r.iter().map(|x| (1.0 + p_max * x).log2()).collect())
            .collect();
        let mut sched = schedule::best_device(&rates);
        let ours = schedule::improve(&mut sched, &ratios, budget, p_max);
        let best = exhaustive(&ratios, budget, p_max);
        // What improve returns is the water-filled throughput of what it returns.
        let again = throughput(&sched, &ratios, budget, p_max);
        assert!(
            (ours - again).abs() <= 1e-12 * again.max(1.0),
            "{ours} vs {again}"
        );
        assert!(
            ours <= best * (1.0 + 1e-12),
            "above the optimum: {ours} > {best}"
        );
        let loss = 1.0 - ours / best;
        if loss <= 1e-12 {
            exact += 1;
        }
        worst = worst.max(loss);
        // The dual bound is an upper bound on every schedule.
        let bound = schedule::dual_bound(&ratios, budget, p_max, 200);
        assert!(
            bound.value >= best * (1.0 - 1e-12),
            "bound {} < optimum {best}",
            bound.value
        );
    }
    println!("optimum reached in {exact}/{cases} cases, worst loss {worst:.2e}");
    assert!(exact * 100 >= cases * 95, "optimum in only {exact}/{cases}");
    assert!(worst < 0.02, "worst loss {worst}");
}

#[test]
fn no_single_move_or_swap_improves_an_improved_schedule() {
    // Exhaustive scan of every reassignment and swap, each re-water-filled, independent of
    // the bounds improve and best_moves use to skip moves.
    let mut rng = ChaCha12Rng::seed_from_u64(8);
    for _ in 0..30 {
        let k = rng.gen_range(2..=5);
        let n = rng.gen_range(5..=40);
        let ratios: Vec<Vec<f64>> = (0..k)
            .map(|_| {
                (0..n)
                    .map(|_| 10f64.powf(rng.gen_range(0.0..3.0)))
                    .collect()
            })
            .collect();
        let (budget, p_max) = (n as f64 * 0.1, 0.398);
        let mut sched: Vec<usize> = (0..n).map(|_| rng.gen_range(0..k)).collect();
        let ours = schedule::improve(&mut sched, &ratios, budget, p_max);
        let tol = 1e-12 * ours;
        for i in 0..n {
            for to in 0..k {
                let mut s = sched.clone();
                s[i] = to;
                assert!(throughput(&s, &ratios, budget, p_max) <= ours + tol);
            }
            for j in i + 1..n {
                let mut s = sched.clone();
                s.swap(i, j);
                assert!(throughput(&s, &ratios, budget, p_max) <= ours + tol);
            }
        }
        let moves = schedule::best_moves(&sched, &ratios, budget, p_max, &[]);
        assert_eq!(moves, schedule::BestMoves::default());
    }
}

#[test]
fn best_moves_finds_the_planted_improvement() {
    // Two devices, one slot where device 1 is far better but device 0 holds it: moving it
    // is the best reassignment; swapping it with a slot device 1 is worse in is the best swap.
    let ratios = vec![vec![10.0, 10.0, 1.0], vec![1.0, 1.0, 1000.0]];
    let sched = vec![0, 1, 0];
    let moves = schedule::best_moves(&sched, &ratios, 3.0 * 0.398, 0.398, &[]);
    let (gain, slot, to) = moves.reassignment.expect("an improving reassignment");
    assert_eq!((slot, to), (2, 1));
    let direct = throughput(&[0, 1, 1], &ratios, 3.0 * 0.398, 0.398)
        - throughput(&sched, &ratios, 3.0 * 0.398, 0.398);
    assert!((gain - direct).abs() < 1e-12);
    let (_, i, j) = moves.swap.expect("an improving swap");
    assert_eq!((i, j), (1, 2));
}

/// Random scenarios around the paper's: 2–6 devices, the jammer, the IRS and the devices
/// placed at random, flight times from 15 to 30 s, arrays of 30 to 150 elements.
fn random_scenario(seed: u64) -> Scenario {
    let mut rng = ChaCha12Rng::seed_from_u64(seed);
    let mut s = Scenario::preset(if seed.is_multiple_of(2) {
        "paper-a"
    } else {
        "paper-b"
    })
    .unwrap();
    let centre = [rng.gen_range(120.0..280.0), rng.gen_range(60.0..140.0)];
    s.device_positions = (0..rng.gen_range(2..=6))
        .map(|_| {
            let r = rng.gen_range(3.0..30.0);
            let a = rng.gen_range(0.0..std::f64::consts::TAU);
            [centre[0] + r * a.cos(), centre[1] + r * a.sin(), 0.0]
        })
        .collect();
    s.jammer_position = Some([
        centre[0] + rng.gen_range(-60.0..60.0),
        centre[1] + rng.gen_range(-60.0..60.0),
        0.0,
    ]);
    s.jammer_power_dbm = Some(rng.gen_range(20.0..35.0));
    s.irs_position = [
        centre[0] + rng.gen_range(-20.0..20.0),
        centre[1] + 10.0,
        3.0,
    ];
    s.irs_elements_x = rng.gen_range(3..=15);
    s.flight_time_s = 0.5 * rng.gen_range(30..=60) as f64;
    s
}

fn check_solved(name: &str, scenario: &Scenario) -> check::CheckReport {
    let solution = solve(scenario, &CpuKernels::new(), &SolveOptions::default()).unwrap();
    let report = check::check(
        scenario,
        &solution.design,
        &CpuKernels::new(),
        &CheckSettings::default(),
    )
    .unwrap();
    let best = report
        .moves
        .iter()
        .max_by(|a, b| a.ee_change_bits_per_j.total_cmp(&b.ee_change_bits_per_j))
        .unwrap();
    println!(
        "{name}: EE {:.4} kbit/J, best move {:+.4} % ({:?}: {}), schedule gap {:.4} %",
        report.energy_efficiency_bits_per_j / 1e3,
        100.0 * report.best_improvement.unwrap(),
        best.kind,
        best.what,
        100.0 * report.schedule_gap.unwrap()
    );
    report
}

#[test]
fn solved_designs_are_locally_optimal() {
    // The project's criterion: no local move the check tries improves a solved design by 0.1 %
    // or more, on the presets (with and without IRS) and on 10 random scenarios.
    let mut cases: Vec<(String, Scenario)> = irs_uav::scenario::PRESETS
        .iter()
        .map(|p| (p.to_string(), Scenario::preset(p).unwrap()))
        .collect();
    let mut no_irs = Scenario::preset("paper-a").unwrap();
    no_irs.irs_elements_x = 0;
    cases.push(("paper-a w/o IRS".into(), no_irs));
    cases.extend((0..10).map(|seed| (format!("random {seed}"), random_scenario(seed))));
    for (name, scenario) in &cases {
        let report = check_solved(name, scenario);
        assert!(
            report.best_improvement.unwrap() < 1e-3,
            "{name}: a move improves by {:.4} %",
            100.0 * report.best_improvement.unwrap()
        );
        assert!(
            report.schedule_gap.unwrap() >= -1e-9,
            "{name}: bound below the design"
        );
    }
}

#[test]
fn the_check_finds_a_planted_schedule_loss() {
    // A solved design with one slot handed to another device that transmits nothing there:
    // the check must find a move that recovers at least that loss.
    let scenario = Scenario::preset("paper-a").unwrap();
    let solution = solve(&scenario, &CpuKernels::new(), &SolveOptions::default()).unwrap();
    let mut design = solution.design.clone();
    let slot = 20;
    let served = design.schedule[slot];
    let other = (served + 2) % scenario.devices();
    design.schedule[slot] = other;
    design.power_w[served][slot] = 0.0;
    let report = check::check(
        &scenario,
        &design,
        &CpuKernels::new(),
        &CheckSettings::default(),
    )
    .unwrap();
    let planted =
        1.0 - report.energy_efficiency_bits_per_j / solution.metrics.energy_efficiency_bits_per_j;
    assert!(planted > 1e-3, "the planted loss is {planted}");
    let schedule = report
        .moves
        .iter()
        .filter(|m| matches!(m.kind, MoveKind::Reassignment | MoveKind::Swap))
        .filter_map(|m| m.improvement)
        .fold(0.0, f64::max);
    assert!(
        schedule >= planted * 0.99,
        "found {schedule}, planted {planted}"
    );
}
