//! The scheduling block's host-side work at N = 200 and N = 1 000 (setup (a), M = 150): the
//! dual bound's price search and the joint schedule-and-power local search, on the SINR per
//! watt of every device in every slot of the straight line (phases optimized per device, as
//! the block judges them). At these N the block is a large share of a full solve.

use criterion::{Criterion, criterion_group, criterion_main};
use irs_uav::backend::cpu::CpuKernels;
use irs_uav::backend::kernels::PhaseSettings;
use irs_uav::model::{Design, Links};
use irs_uav::solve::{phase, schedule};

/// `ratios[k][n]` on the straight line of the bench cell with N = `n`.
fn ratios(n: usize) -> (Vec<Vec<f64>>, f64, f64) {
    let s = irs_uav::bench::solves::scenario(150, n).unwrap();
    let links = Links::new(&s);
    let line = Design::straight_line(&s);
    let none = vec![usize::MAX; n];
    let all = phase::optimize_all_devices(
        &CpuKernels::new(),
        &links,
        &line[1..],
        &none,
        &vec![Vec::new(); n],
        &[],
        &PhaseSettings::default(),
    )
    .unwrap();
    let ratios = all
        .iter()
        .map(|d| d.iter().map(|o| o.ratio).collect())
        .collect();
    (ratios, n as f64 * s.avg_power_w(), s.max_power_w())
}

fn schedule_block(c: &mut Criterion) {
    let mut group = c.benchmark_group("schedule");
    group.sample_size(10);
    for n in [200, 1_000] {
        let (ratios, budget, p_max) = ratios(n);
        group.bench_function(format!("dual_bound-N{n}"), |b| {
            b.iter(|| schedule::dual_bound(&ratios, budget, p_max, 50))
        });
        let start = schedule::dual_bound(&ratios, budget, p_max, 50).schedule;
        group.bench_function(format!("improve-N{n}"), |b| {
            b.iter(|| {
                let mut s = start.clone();
                schedule::improve(&mut s, &ratios, budget, p_max)
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = schedule_block
}
criterion_main!(benches);
