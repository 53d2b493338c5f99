//! The two kernels on each backend, at the paper's size and a large IRS (criterion). The
//! `irs-uav bench` command covers the full grid of sizes in one table.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use irs_uav::backend::cpu::CpuKernels;
use irs_uav::backend::gpu::GpuKernels;
use irs_uav::backend::{Kernels, PhaseMethod, PhaseSettings};
use irs_uav::bench::{phase_tasks, workload};

const SIZES: [(usize, usize); 2] = [(150, 40), (16_384, 40)];

fn backends() -> Vec<Box<dyn Kernels>> {
    let mut all: Vec<Box<dyn Kernels>> = vec![Box::new(CpuKernels::new())];
    match GpuKernels::new() {
        Ok(gpu) => all.push(Box::new(gpu)),
        Err(e) => eprintln!("NOTICE: GPU kernels not benchmarked: {e}"),
    }
    all
}

fn label(kernels: &dyn Kernels) -> &'static str {
    if kernels.name().starts_with("gpu") {
        "gpu"
    } else {
        "cpu"
    }
}

fn channel_gain(c: &mut Criterion) {
    let mut group = c.benchmark_group("channel_gain");
    group.sample_size(10);
    for kernels in backends() {
        for (m, n) in SIZES {
            let (links, positions) = workload(m, n);
            let phases: Vec<Vec<f64>> = (0..n)
                .map(|s| {
                    (0..m)
                        .map(|i| ((i * 7 + s * 13) % 628) as f64 / 100.0)
                        .collect()
                })
                .collect();
            group.throughput(Throughput::Elements((m * n) as u64));
            group.bench_function(
                BenchmarkId::new(label(kernels.as_ref()), format!("M{m}-N{n}")),
                |b| b.iter(|| kernels.channel_gains(&links, &positions, &phases).unwrap()),
            );
        }
    }
    group.finish();
}

fn phase_mm(c: &mut Criterion) {
    let mut group = c.benchmark_group("phase_mm");
    group.sample_size(10);
    // Ten iterations per slot, the gain test off: M · N · 10 element updates per call.
    let settings = PhaseSettings {
        max_iterations: 10,
        tolerance: -1.0,
        method: irs_uav::backend::PhaseMethod::Plain,
    };
    for kernels in backends() {
        for (m, n) in SIZES {
            let (links, positions) = workload(m, n);
            let tasks = phase_tasks(&links, &positions);
            group.throughput(Throughput::Elements((m * n * 10) as u64));
            group.bench_function(
                BenchmarkId::new(label(kernels.as_ref()), format!("M{m}-N{n}")),
                |b| b.iter(|| kernels.phase_mm(&links, &tasks, &settings).unwrap()),
            );
        }
    }
    // The family search on every backend: ten iterations per slot, each an O(J² M) pass.
    let family = PhaseSettings {
        method: PhaseMethod::Family,
        ..settings
    };
    for kernels in backends() {
        for (m, n) in SIZES {
            let (links, positions) = workload(m, n);
            let tasks = phase_tasks(&links, &positions);
            group.throughput(Throughput::Elements((m * n * 10) as u64));
            let name = format!("{}-family", label(kernels.as_ref()));
            group.bench_function(BenchmarkId::new(name, format!("M{m}-N{n}")), |b| {
                b.iter(|| kernels.phase_mm(&links, &tasks, &family).unwrap())
            });
        }
    }
    group.finish();
}

// No plots: criterion's plotters backend panics drawing its PDF charts where no font library
// is linked (this project links none); the figures are in the terminal and target/criterion.
criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = channel_gain, phase_mm
}
criterion_main!(benches);
