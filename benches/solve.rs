//! Full solves on the CPU backend: at the paper's scale (N = 40, M = 150, K = 5), and of
//! setup (a) with larger arrays and more slots.

use criterion::{Criterion, criterion_group, criterion_main};
use irs_uav::backend::cpu::CpuKernels;
use irs_uav::{Scenario, SolveOptions, solve};

fn full_solve(c: &mut Criterion) {
    let mut group = c.benchmark_group("solve");
    group.sample_size(10);
    for preset in ["paper-a", "paper-b"] {
        let s = Scenario::preset(preset).unwrap();
        group.bench_function(preset, |b| {
            b.iter(|| solve(&s, &CpuKernels::new(), &SolveOptions::default()).unwrap())
        });
        let s = s.without_irs();
        group.bench_function(format!("{preset}-no-irs"), |b| {
            b.iter(|| solve(&s, &CpuKernels::new(), &SolveOptions::default()).unwrap())
        });
    }
    group.finish();
}

/// Full solves of setup (a) at larger arrays and more slots (`irs-uav bench --solve` times
/// the whole matrix once, on both backends).
fn large_solves(c: &mut Criterion) {
    let mut group = c.benchmark_group("solve_large");
    group.sample_size(10);
    for (m, n) in [(600, 40), (9_600, 40), (38_400, 40), (150, 200)] {
        let s = irs_uav::bench::solves::scenario(m, n).unwrap();
        group.bench_function(format!("paper-a-M{m}-N{n}"), |b| {
            b.iter(|| solve(&s, &CpuKernels::new(), &SolveOptions::default()).unwrap())
        });
    }
    group.finish();
}

// No plots: criterion's plotters backend panics drawing its PDF charts where no font library
// is linked (this project links none); the figures are in the terminal and target/criterion.
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = full_solve, large_solves
}
criterion_main!(benches);
