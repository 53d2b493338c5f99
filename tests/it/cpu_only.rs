//! The tool built without the `gpu` feature (`cargo test --release --no-default-features
//! --test it cpu_only`, which CI runs): it solves the paper's setup (a) to the same design as
//! the default build's CPU backend (the EE the README's table gives, 5.738 kbit/J), and every
//! request for a GPU is refused with a message that says why.

use std::process::Command;

use irs_uav::backend::{self, BackendKind};
use irs_uav::{Scenario, SolveOptions};

fn irs_uav() -> Command {
    Command::new(env!("CARGO_BIN_EXE_irs-uav"))
}

#[test]
fn a_cpu_only_build_solves_paper_a() {
    let scenario = Scenario::preset("paper-a").unwrap();
    let kernels = backend::create(BackendKind::Cpu).unwrap();
    let solution = irs_uav::solve(&scenario, kernels.as_ref(), &SolveOptions::default()).unwrap();
    let ee_kbit_per_j = solution.metrics.energy_efficiency_bits_per_j / 1e3;
    // The README's table, to its digits: the same solve as the default build's.
    assert!((ee_kbit_per_j - 5.738).abs() < 5e-4, "{ee_kbit_per_j}");
    // `auto` has no GPU to find, and says why in the backend's name.
    let auto = backend::create(BackendKind::Auto).unwrap();
    assert!(
        auto.name().contains("without the `gpu` feature"),
        "{}",
        auto.name()
    );
}

#[test]
fn a_cpu_only_build_refuses_the_gpu_and_says_why() {
    let e = backend::create(BackendKind::Gpu)
        .err()
        .expect("no GPU backend");
    assert!(e.to_string().contains("without the `gpu` feature"), "{e}");
    let out = irs_uav()
        .args([
            "solve",
            "--scenario",
            "paper-a",
            "--backend",
            "gpu",
            "--no-plots",
        ])
        .args([
            "--out",
            &std::env::temp_dir()
                .join("irs-uav-cpu-only")
                .display()
                .to_string(),
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("without the `gpu` feature"));
    let out = irs_uav().arg("devices").output().unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).contains("without the `gpu` feature"));
}
