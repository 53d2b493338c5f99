//! One full `solve` at the paper's scale (N = 40, M = 150, K = 5) on the CPU backend.

use criterion::{Criterion, criterion_group, criterion_main};
use irs_uav::backend::cpu::CpuKernels;
use irs_uav::{Scenario, SolveOptions, solve};

fn full_solve(c: &mut Criterion) {
    let mut group = c.benchmark_group("solve");
    group.sample_size(10);
    for preset in ["paper-a", "paper-b"] {
        let s = Scenario::preset(preset).unwrap();
        group.bench_function(preset, |b| {
            b.iter(|| solve(&s, &CpuKernels, &SolveOptions::default()).unwrap())
        });
        let s = s.without_irs();
        group.bench_function(format!("{preset}-no-irs"), |b| {
            b.iter(|| solve(&s, &CpuKernels, &SolveOptions::default()).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, full_solve);
criterion_main!(benches);
