//! The GPU backend (f32, WGSL) against the f64 CPU reference, on the presets and on random
//! scenarios, the way the solver calls them.
//!
//! Tolerances, per quantity:
//! - per-slot SINR from `channel_gains`, same phases: 1e-3 relative. f32 carries 6e-8; the
//!   steering phase is reduced on the host (error ≤ 6e-7 rad per element), so the error of a
//!   gain is ~1e-6 · Σ|terms| / |Σ terms|; 1e-3 leaves room for partial cancellation between
//!   the direct link and the IRS under random phases.
//! - phases from `phase_mm`: the SINR they give, evaluated on the exact f64 model, within
//!   0.01 dB (2.3e-3) of the SINR of the CPU's phases. Both stop at a 1e-7 relative gain; f32
//!   rounding may stop the GPU a few iterations earlier on a flat tail.
//! - the ratio `phase_mm` reports for its own phases: 1e-3 relative of the f64 value.
//! - the energy efficiency of a full `irs_uav::solve`: 0.1 % (the design path may differ in
//!   accept/reject decisions taken on near-equal candidates).
//!
//! The large arrays (M ≥ 2^16: the big resident tiers, the family search at 2^16 and 2^18,
//! M = 2^20), and the longer runs of comparisons the fast suite makes on fewer cases (random
//! seeds 0 and 7 to 23, the worst-case robust solves, the other pairs of law and objective, preset
//! and b, the family search at M = 2 400 in seven of its eight cases and its solve there,
//! the resident tier of 2^14 elements), are the heavy suite: ignored by
//! `cargo test --release`, run by `cargo test --release -- --ignored` (CI and
//! `scripts/gpu-check` run both).
//!
//! Without an adapter each test prints a notice and passes, unless IRS_UAV_REQUIRE_GPU=1 (as
//! in CI), when they fail. On a machine without a GPU, Mesa's lavapipe
//! (`mesa-vulkan-drivers`) is one.

use std::io::Write;
use std::sync::OnceLock;

use irs_uav::backend::cpu::CpuKernels;
use irs_uav::backend::gpu::{GpuKernels, PhaseKernel};
use irs_uav::backend::{Kernels, PhaseSettings, PhaseTask};
use irs_uav::model::channel::Source;
use irs_uav::model::{Design, Links};
use irs_uav::scenario::{IrsChannel, Jammer};
use irs_uav::{Scenario, SolveOptions};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha12Rng;

use crate::common;

const SINR_RELATIVE: f64 = 1e-3;
const PHASE_SINR_DB: f64 = 0.01;
/// The same for `auto`, the default: its hand-over to the family search is a count (MM not
/// stopped within 24 steps), and f32 MM stops a step or two apart from f64 MM on slots near
/// its tolerance. Such a slot then ends at the family search's stopping point from another
/// start: on the presets 0.03 dB apart at worst when measured (setup (b), M = 2 400, near
/// field), in either direction; the full solves' EE agree within [`EE_RELATIVE`]. (On random
/// scenarios such a slot can end at another local optimum; see `random_cases_agree`.)
const AUTO_PHASE_SINR_DB: f64 = 0.1;
const RATIO_RELATIVE: f64 = 1e-3;
const EE_RELATIVE: f64 = 1e-3;

/// Both IRS channel models: every comparison below runs in each.
const CHANNELS: [IrsChannel; 2] = [IrsChannel::FarField, IrsChannel::NearField];

/// `preset` in the channel model `channel`.
fn preset_in(preset: &str, channel: IrsChannel) -> Scenario {
    Scenario {
        irs_channel: channel,
        ..Scenario::preset(preset).unwrap()
    }
}

/// The adapter, or why there is none. With IRS_UAV_REQUIRE_GPU=1 a missing adapter fails
/// the run instead of marking the tests ignored.
fn gpu() -> Result<GpuKernels, String> {
    match GpuKernels::new() {
        Ok(kernels) => {
            eprintln!("GPU backend: {}", kernels.name());
            Ok(kernels)
        }
        Err(e) => {
            if std::env::var("IRS_UAV_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("IRS_UAV_REQUIRE_GPU=1 but the GPU backend is unavailable: {e}");
            }
            let _ = writeln!(
                std::io::stderr(),
                "NOTICE: no GPU adapter ({e}); the GPU equivalence tests are ignored"
            );
            Err(e.to_string())
        }
    }
}

/// Both phase kernels, whatever this adapter would pick for itself: the streaming one that
/// real GPUs run and the resident one that CPU adapters run.
fn phase_kernels(gpu: &GpuKernels) -> [(&'static str, GpuKernels); 2] {
    [
        ("streaming", gpu.with_phase_kernel(PhaseKernel::Streaming)),
        ("resident", gpu.with_phase_kernel(PhaseKernel::Resident)),
    ]
}

/// The energy efficiency of a full solve of `scenario` with `options` on the CPU and on the GPU.
fn ee_on_both(scenario: &Scenario, gpu: &GpuKernels, options: &SolveOptions) -> (f64, f64) {
    let ee = |kernels: &dyn Kernels| {
        irs_uav::solve(scenario, kernels, options)
            .unwrap()
            .metrics
            .energy_efficiency_bits_per_j
    };
    (ee(&CpuKernels::new()), ee(gpu))
}

/// Relative difference, symmetric.
fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(f64::MIN_POSITIVE)
}

fn db(a: f64, b: f64) -> f64 {
    (10.0 * (a / b).log10()).abs()
}

/// Worst relative SINR error of every device in every slot, or the first slot beyond the
/// tolerance.
fn compare_gains(
    links: &Links,
    positions: &[[f64; 3]],
    phases: &[Vec<f64>],
    cpu: &dyn Kernels,
    gpu: &dyn Kernels,
) -> Result<f64, String> {
    let want = cpu.channel_gains(links, positions, phases).unwrap();
    let got = gpu.channel_gains(links, positions, phases).unwrap();
    let mut worst = 0.0f64;
    for n in 0..positions.len() {
        for k in 0..links.devices.len() {
            let a = links.sinr(1.0, want.device[k][n], want.jamming_w(links, n));
            let b = links.sinr(1.0, got.device[k][n], got.jamming_w(links, n));
            let e = relative(a, b);
            worst = worst.max(e);
            if e.is_nan() || e > SINR_RELATIVE {
                return Err(format!(
                    "slot {n} device {k}: SINR {a:e} (cpu) vs {b:e} (gpu), relative {e:.2e}"
                ));
            }
        }
    }
    Ok(worst)
}

/// SINR per watt of `phases` on the exact f64 model.
fn exact_ratio(links: &Links, task: &PhaseTask, phases: &[f64]) -> f64 {
    let g_k = links.gain(Source::Device(task.device), &task.position, phases);
    links.sinr(1.0, g_k, links.jamming_w(&task.position, phases))
}

/// Worst (dB gap of the phases' SINR, relative error of the reported ratio).
fn compare_phases(
    links: &Links,
    tasks: &[PhaseTask],
    settings: &PhaseSettings,
    cpu: &dyn Kernels,
    gpu: &dyn Kernels,
) -> Result<(f64, f64), String> {
    let want = cpu.phase_mm(links, tasks, settings).unwrap();
    let got = gpu.phase_mm(links, tasks, settings).unwrap();
    let (mut worst_db, mut worst_ratio) = (0.0f64, 0.0f64);
    let tolerance = if settings.method == irs_uav::backend::PhaseMethod::Auto {
        AUTO_PHASE_SINR_DB
    } else {
        PHASE_SINR_DB
    };
    for (n, ((task, w), g)) in tasks.iter().zip(&want).zip(&got).enumerate() {
        if g.phases.len() != w.phases.len() {
            return Err(format!(
                "task {n}: {} phases, expected {}",
                g.phases.len(),
                w.phases.len()
            ));
        }
        let cpu_sinr = exact_ratio(links, task, &w.phases);
        let gpu_sinr = exact_ratio(links, task, &g.phases);
        let gap = db(gpu_sinr, cpu_sinr);
        let reported = relative(g.ratio, gpu_sinr);
        worst_db = worst_db.max(gap);
        worst_ratio = worst_ratio.max(reported);
        if gap.is_nan() || gap > tolerance {
            return Err(format!(
                "task {n}: SINR of the GPU phases {gpu_sinr:e} vs CPU {cpu_sinr:e} ({gap:.4} dB; \
                 {} vs {} iterations)",
                g.iterations, w.iterations
            ));
        }
        if reported.is_nan() || reported > RATIO_RELATIVE {
            return Err(format!(
                "task {n}: reported ratio {:e} vs {gpu_sinr:e} from its phases ({reported:.2e})",
                g.ratio
            ));
        }
    }
    Ok((worst_db, worst_ratio))
}

/// Slot positions along the straight line, and the phase tasks the solver's scheduling
/// block issues: every device in every slot, the scheduled one warm-started.
fn preset_case(
    scenario: &Scenario,
    rng: &mut ChaCha12Rng,
) -> (Links, Vec<[f64; 3]>, Vec<PhaseTask>) {
    let links = Links::new(scenario);
    let positions: Vec<[f64; 3]> = Design::straight_line(scenario)[1..].to_vec();
    let m = links.elements();
    let k = links.devices.len();
    let mut tasks = Vec::new();
    for dev in 0..k {
        for (n, q) in positions.iter().enumerate() {
            tasks.push(PhaseTask {
                position: *q,
                device: dev,
                init: if n % k == dev {
                    (0..m).map(|_| rng.gen_range(-3.2..3.2)).collect()
                } else {
                    Vec::new()
                },
            });
        }
    }
    (links, positions, tasks)
}

/// Every `every`-th slot of the straight line, the device of each slot in turn (slot n, device
/// n mod K), from co-phasing.
fn line_tasks(scenario: &Scenario, every: usize) -> Vec<PhaseTask> {
    let devices = scenario.devices();
    Design::straight_line(scenario)[1..]
        .iter()
        .enumerate()
        .step_by(every)
        .map(|(n, q)| PhaseTask {
            position: *q,
            device: n % devices,
            init: Vec::new(),
        })
        .collect()
}

fn random_phases(rng: &mut ChaCha12Rng, n: usize, m: usize) -> Vec<Vec<f64>> {
    (0..n)
        .map(|_| {
            (0..m)
                .map(|_| rng.gen_range(0.0..std::f64::consts::TAU))
                .collect()
        })
        .collect()
}

/// Half the slots with random phases, half with the CPU's optimized phases (as a solve
/// evaluates them).
fn mixed_phases(
    links: &Links,
    tasks: &[PhaseTask],
    positions: &[[f64; 3]],
    rng: &mut ChaCha12Rng,
) -> Vec<Vec<f64>> {
    let optimized = CpuKernels::new()
        .phase_mm(links, &tasks[..positions.len()], &PhaseSettings::default())
        .unwrap();
    let random = random_phases(rng, positions.len(), links.elements());
    optimized
        .into_iter()
        .zip(random)
        .enumerate()
        .map(|(n, (o, r))| if n % 2 == 0 { o.phases } else { r })
        .collect()
}

fn presets_agree_slot_by_slot(gpu: &GpuKernels) {
    let mut rng = ChaCha12Rng::seed_from_u64(3);
    for (preset, channel) in irs_uav::scenario::PRESETS
        .iter()
        .flat_map(|p| CHANNELS.map(|c| (p, c)))
    {
        let scenario = preset_in(preset, channel);
        let preset = format!("{preset} ({})", channel.name());
        let (links, positions, tasks) = preset_case(&scenario, &mut rng);
        let phases = mixed_phases(&links, &tasks, &positions, &mut rng);
        let sinr = compare_gains(&links, &positions, &phases, &CpuKernels::new(), gpu).unwrap();
        eprintln!("{preset}: worst SINR error {sinr:.2e}");
        for (kernel, kernels) in &phase_kernels(gpu) {
            let settings = PhaseSettings::default();
            let (gap_db, ratio) =
                compare_phases(&links, &tasks, &settings, &CpuKernels::new(), kernels)
                    .unwrap_or_else(|e| panic!("{preset}, {kernel} kernel: {e}"));
            eprintln!(
                "{preset}, {kernel} kernel: worst phase SINR gap {gap_db:.2e} dB, worst \
                 reported-ratio error {ratio:.2e}"
            );
        }
    }
}

/// The edges of the scenario ranges that stress f32: noise and ρ at both ends, the jammer
/// at its strongest and weakest, powers at both ends. Same tolerances as on the presets;
/// where f32 cannot resolve a slot (deep jammer nulls, `f32_range`), the backend computes it
/// in f64 and the comparison holds all the same. Then full solves at the two hardest edges.
fn range_edges_agree(gpu: &GpuKernels) {
    let mut rng = ChaCha12Rng::seed_from_u64(11);
    let edges = [
        "noise_dbm=-250",
        "noise_dbm=100",
        "ref_gain_db=30",
        "ref_gain_db=-200",
        "jammer_power_dbm=100",
        "jammer_power_dbm=-200",
        "max_power_dbm=100",
        "avg_power_dbm=-100",
    ];
    for preset in irs_uav::scenario::PRESETS {
        for edge in edges {
            let scenario = Scenario::preset(preset)
                .unwrap()
                .with_overrides(&[edge])
                .unwrap();
            let (links, positions, tasks) = preset_case(&scenario, &mut rng);
            let phases = mixed_phases(&links, &tasks, &positions, &mut rng);
            let sinr = compare_gains(&links, &positions, &phases, &CpuKernels::new(), gpu)
                .unwrap_or_else(|e| panic!("{preset}, {edge}: {e}"));
            let (gap_db, ratio) = compare_phases(
                &links,
                &tasks,
                &PhaseSettings::default(),
                &CpuKernels::new(),
                gpu,
            )
            .unwrap_or_else(|e| panic!("{preset}, {edge}: {e}"));
            eprintln!(
                "{preset}, {edge}: SINR error {sinr:.2e}, phase gap {gap_db:.2e} dB, ratio \
                 error {ratio:.2e}"
            );
        }
    }
    // The f64 fallback is taken exactly where f32 cannot resolve the slots: never on the
    // paper's presets, always with 250 dB of noise margin below a 30 dBm jammer.
    let fallbacks = |overrides: &[&str]| {
        let scenario = Scenario::preset("paper-b")
            .unwrap()
            .with_overrides(overrides)
            .unwrap();
        let before = gpu.f64_fallbacks();
        let links = Links::new(&scenario);
        let positions = Design::straight_line(&scenario)[1..].to_vec();
        let phases = vec![Vec::new(); positions.len()];
        gpu.channel_gains(&links, &positions, &phases).unwrap();
        gpu.f64_fallbacks() - before
    };
    assert_eq!(fallbacks(&[]), 0, "the preset runs in f32");
    assert_eq!(fallbacks(&["noise_dbm=-250"]), 40, "every slot falls back");
    for (preset, edge) in [("paper-b", "ref_gain_db=30"), ("paper-a", "noise_dbm=-250")] {
        let scenario = Scenario::preset(preset)
            .unwrap()
            .with_overrides(&[edge])
            .unwrap();
        let (a, b) = ee_on_both(&scenario, gpu, &SolveOptions::default());
        let e = relative(a, b);
        eprintln!("{preset}, {edge}: full-solve EE relative difference {e:.2e}");
        assert!(e <= EE_RELATIVE, "{preset}, {edge}: EE differs by {e:.2e}");
    }
}

/// Robust objectives (docs/robust.md): the GPU solves the nominal start; the robust phase
/// steps run on the device on a real GPU and on the host on a software adapter, every other
/// part of the robust blocks on the host in f64. On each backend the robust blocks gain on
/// the nominal design (default S = 64). The mean objective's in-sample values agree within
/// [`MEAN_RELATIVE`]: its ascent follows the start closely, but not to the nominal solve's
/// 1e-3 (8.5e-5 and 2.6e-4 on llvmpipe on earlier releases; 2.7e-3 and 3.0e-3 once the
/// trajectory step moved to the chain solver, whose nominal designs differ from clarabel's
/// by about 1e-7: the CPU then ends higher, 5.0019 against 4.9868–4.9884 kbit/J, a
/// neighbouring local optimum of the robust blocks, not a kernel's error). The worst case
/// does not follow the start that closely: its ascent is on a minimum over draws, whose
/// soft-min weights jump with the
/// draw at the bottom, and from starts that differ by f32 rounding the two backends keep
/// different steps (10 % apart on llvmpipe, CPU 3.39, GPU 3.78 kbit/J; 6 % from the
/// nominal designs before the trajectory step took the exact slope): within
/// [`WORST_RELATIVE`], which says how far a backend may move the robust result.
fn robust_solves_agree_on_setup_b(gpu: &GpuKernels) {
    robust_setup_b_agrees(gpu, &["mean"]);
}

/// [`robust_solves_agree_on_setup_b`] for the worst case (the heavy suite's: a full robust
/// solve on each backend).
fn robust_worst_case_solves_agree_on_setup_b(gpu: &GpuKernels) {
    robust_setup_b_agrees(gpu, &["worst"]);
}

/// [`robust_solves_agree_on_setup_b`]'s mean objective with the robust phase steps on the
/// device whatever the adapter: about a minute on lavapipe (measured 3.3e-9 apart); the
/// worst case takes over seven minutes there. On a real GPU the steps run on the device by
/// default, so `robust_solves_agree_on_setup_b` covers both objectives.
fn robust_solves_agree_on_setup_b_on_the_device(gpu: &GpuKernels) {
    robust_setup_b_agrees(&gpu.with_robust_phases_on_device(true), &["mean"]);
}

fn robust_setup_b_agrees(gpu: &GpuKernels, objectives: &[&str]) {
    for &objective in objectives {
        let scenario = Scenario::preset("paper-b")
            .unwrap()
            .with_overrides(&[
                "jammer_position_error_m=1".to_string(),
                format!("robust_objective={objective}"),
            ])
            .unwrap();
        let [(a, nominal_a), (b, nominal_b)] = [&CpuKernels::new() as &dyn Kernels, gpu]
            .map(|kernels| robust_in_sample(&scenario, kernels));
        // The robust blocks did move the design (so that the comparison covers them): at
        // R = 1 m they gain tens of per cent over the nominal design in sample.
        assert!(a >= 1.05 * nominal_a && b >= 1.05 * nominal_b);
        assert_robust_backends_agree(objective, objective, a, b);
    }
}

/// A robust solve of `scenario` on `kernels`: its in-sample objective and the nominal
/// design's, in bit/J.
fn robust_in_sample(scenario: &Scenario, kernels: &dyn Kernels) -> (f64, f64) {
    let solution = irs_uav::solve(scenario, kernels, &SolveOptions::default()).unwrap();
    let r = solution.robust.expect("a robust record");
    (
        r.in_sample_bits_per_j,
        r.nominal_design_in_sample_bits_per_j,
    )
}

/// The CPU's in-sample objective `cpu` and the GPU's `gpu` agree within [`MEAN_RELATIVE`] for
/// the mean objective; for the worst case the GPU ends at most [`WORST_RELATIVE`] below the
/// CPU (above it by any amount: see [`WORST_RELATIVE`]).
fn assert_robust_backends_agree(label: &str, objective: &str, cpu: f64, gpu: f64) {
    let e = relative(cpu, gpu);
    eprintln!("{label}: in-sample {cpu:.6e} (cpu) vs {gpu:.6e} (gpu): relative {e:.2e}");
    if objective == "mean" {
        assert!(
            e <= MEAN_RELATIVE,
            "{label}: in-sample objective differs by {e:.2e}"
        );
    } else {
        assert!(
            gpu >= (1.0 - WORST_RELATIVE) * cpu,
            "{label}: the GPU's in-sample objective is {e:.2e} below the CPU's"
        );
    }
}

/// The robust phase step's two kernels (`channels`, `weighted_cascades`) against their f64
/// twins, on setup (b) with 16 training draws of a 1 m error stacked as 16 jammers, in both
/// IRS channel models and under the practical law, along a trajectory with random phases and
/// random complex weights. Each value within 1e-5 of the magnitude it is a sum of (the
/// largest possible channel |h_xu| + Σ_i |h_xr[i] h_ru[i]|, and Σ_x |w_x| |h_xr[i] h_ru[i]|):
/// f32 rounding over sums of 150 terms is about 1e-6 of that. Planted bugs (the weights'
/// complex conjugate in the shader; the law dropped from the channels): fail.
fn robust_kernels_agree(gpu: &GpuKernels) {
    let mut rng = ChaCha12Rng::seed_from_u64(17);
    for (channel, law) in [
        (IrsChannel::FarField, "ideal"),
        (IrsChannel::NearField, "ideal"),
        (IrsChannel::FarField, "practical"),
    ] {
        let base = preset_in("paper-b", channel)
            .with_overrides(&[format!("irs_amplitude=\"{law}\"")])
            .unwrap();
        let draws = irs_uav::model::jammer_draws::draw_positions(&base.jammer_list(), 1.0, 16, 3);
        let jammers: Vec<Jammer> = draws
            .iter()
            .map(|p| Jammer {
                position: p[0],
                ..base.jammer_list()[0]
            })
            .collect();
        let links = Links::new(&base.with_jammers(jammers));
        let m = links.elements();
        let sources = links.devices.len() + links.jammer_count();
        let positions: Vec<[f64; 3]> = (0..12)
            .map(|n| {
                [
                    20.0 + 30.0 * n as f64,
                    60.0 + 5.0 * n as f64,
                    base.altitude_m,
                ]
            })
            .collect();
        let phases: Vec<Vec<f64>> = positions
            .iter()
            .map(|_| {
                (0..m)
                    .map(|_| rng.gen_range(0.0..std::f64::consts::TAU))
                    .collect()
            })
            .collect();
        let weights: Vec<Vec<num_complex::Complex64>> = positions
            .iter()
            .map(|_| {
                (0..sources)
                    .map(|_| {
                        num_complex::Complex64::from_polar(
                            10f64.powf(rng.gen_range(-3.0..3.0)),
                            rng.gen_range(0.0..std::f64::consts::TAU),
                        )
                    })
                    .collect()
            })
            .collect();
        let label = format!("{channel:?}, {law}");
        // The per-element magnitudes |h_xr[i] h_ru[i]| of every slot and source.
        let magnitudes: Vec<Vec<Vec<f64>>> = positions
            .iter()
            .map(|q| {
                let mut ru = vec![num_complex::Complex64::new(0.0, 0.0); m];
                links.irs_uav(q, &mut ru);
                (0..links.devices.len())
                    .map(Source::Device)
                    .chain(links.jammer_sources())
                    .map(|x| {
                        links
                            .source_irs(x)
                            .iter()
                            .zip(&ru)
                            .map(|(a, b)| (a * b).norm())
                            .collect()
                    })
                    .collect()
            })
            .collect();
        let cpu = CpuKernels::new()
            .channels(&links, &positions, &phases)
            .unwrap();
        let dev = gpu.channels(&links, &positions, &phases).unwrap();
        let mut worst = 0.0f64;
        for (n, q) in positions.iter().enumerate() {
            for x in 0..sources {
                let source = if x < links.devices.len() {
                    Source::Device(x)
                } else {
                    Source::Jammer(x - links.devices.len())
                };
                let scale = links.direct(source, q).norm() + magnitudes[n][x].iter().sum::<f64>();
                worst = worst.max((cpu[n][x] - dev[n][x]).norm() / scale);
            }
        }
        eprintln!("{label}: channels within {worst:.1e} of their scale");
        assert!(worst <= 1e-5, "{label}: channels differ by {worst:.1e}");
        let cpu = CpuKernels::new()
            .weighted_cascades(&links, &positions, &weights)
            .unwrap();
        let dev = gpu.weighted_cascades(&links, &positions, &weights).unwrap();
        let mut worst = 0.0f64;
        for n in 0..positions.len() {
            for i in 0..m {
                let scale: f64 = (0..sources)
                    .map(|x| weights[n][x].norm() * magnitudes[n][x][i])
                    .sum();
                worst = worst.max((cpu[n][i] - dev[n][i]).norm() / scale);
            }
        }
        eprintln!("{label}: weighted cascades within {worst:.1e} of their scale");
        assert!(
            worst <= 1e-5,
            "{label}: weighted cascades differ by {worst:.1e}"
        );
    }
}

/// The robust phase step on the kernels (`batch`, forced on lavapipe, where by default it
/// runs on the host): setup (b) with M = 4 × 3 and S = 8 draws of a 1 m error, under the
/// ideal and the practical law. The design's exact in-sample objective gains on the nominal
/// design's and agrees with the host step's within [`MEAN_RELATIVE`] for the mean objective
/// and [`WORST_RELATIVE`] for the worst case (see [`robust_solves_agree_on_setup_b`]).
fn robust_phase_steps_run_on_the_device(gpu: &GpuKernels) {
    robust_phase_steps_agree(gpu, &[("ideal", "mean"), ("practical", "worst")]);
}

/// [`robust_phase_steps_run_on_the_device`] for the pairs of law and objective that the fast
/// suite leaves out.
fn robust_phase_steps_run_on_the_device_under_every_pair(gpu: &GpuKernels) {
    robust_phase_steps_agree(gpu, &[("ideal", "worst"), ("practical", "mean")]);
}

fn robust_phase_steps_agree(gpu: &GpuKernels, pairs: &[(&str, &str)]) {
    let device = gpu.with_robust_phases_on_device(true);
    assert!(device.profile().batches_pay);
    for &(law, objective) in pairs {
        {
            let scenario = Scenario::preset("paper-b")
                .unwrap()
                .with_overrides(&[
                    "irs_elements_x=4".to_string(),
                    "irs_elements_z=3".to_string(),
                    "jammer_position_error_m=1".to_string(),
                    "robust_samples=8".to_string(),
                    format!("irs_amplitude=\"{law}\""),
                    format!("robust_objective={objective}"),
                ])
                .unwrap();
            let [(a, nominal_a), (b, nominal_b)] = [&CpuKernels::new() as &dyn Kernels, &device]
                .map(|kernels| robust_in_sample(&scenario, kernels));
            assert!(a > nominal_a && b > nominal_b);
            assert_robust_backends_agree(&format!("{law}, {objective}"), objective, a, b);
        }
    }
}

/// How far the GPU's worst-robust design's in-sample objective may end below the CPU's
/// ([`robust_solves_agree_on_setup_b`]). One-sided since the release that solves proposed
/// trajectories' phases from co-phasing alone: the nominal design moved by 2e-7 and the CPU's
/// worst-case ascent then stopped after two rounds at 2.727 kbit/J (was 3.015), the GPU's
/// at 3.329, 18 % above. The ascent's end is that sensitive to its start (the soft-min
/// weights jump with the draw at the bottom); a GPU ending higher is not a fault of the
/// GPU's kernels, one ending lower would be.
const WORST_RELATIVE: f64 = 0.15;

/// How far apart the CPU's and the GPU's mean-robust designs' in-sample objectives may be
/// ([`robust_solves_agree_on_setup_b`]): twice the largest measured (3.0e-3).
const MEAN_RELATIVE: f64 = 6e-3;

/// A random scenario: geometry, array shape (M from 1 to 4096), devices, powers, slots.
/// Links, UAV positions, phase tasks and phases of one random scenario.
type Case = (Links, Vec<[f64; 3]>, Vec<PhaseTask>, Vec<Vec<f64>>);

/// With `jammers` jammers: the first drawn with the devices, the others after every other
/// draw of the scenario (so the one-jammer cases are those this test always drew).
fn random_case_with_jammers(seed: u64, channel: IrsChannel, jammers: usize) -> Case {
    let mut rng = ChaCha12Rng::seed_from_u64(seed);
    let mut scenario = preset_in("paper-a", channel);
    // 1..4096, log-uniform, and both ends exactly.
    let m_target = match seed {
        0 => 4096,
        1 => 1,
        _ => (2f64.powf(rng.gen_range(0.0..12.0))).round() as u32,
    };
    // M_z: the largest divisor of M not above a random bound, so that M_x · M_z = M.
    let bound = rng.gen_range(1..=m_target.min(64));
    let m_z = (1..=bound).rev().find(|d| m_target % d == 0).unwrap_or(1);
    scenario.irs_elements_z = m_z;
    scenario.irs_elements_x = m_target / m_z;
    scenario.wavelength_m = rng.gen_range(0.05..0.5);
    scenario.irs_spacing_m = scenario.wavelength_m * rng.gen_range(0.25..0.75);
    scenario.irs_position = [
        rng.gen_range(0.0..400.0),
        rng.gen_range(0.0..200.0),
        rng.gen_range(1.0..30.0),
    ];
    let ground = |rng: &mut ChaCha12Rng| {
        [
            rng.gen_range(0.0..400.0),
            rng.gen_range(0.0..200.0),
            rng.gen_range(0.0..3.0),
        ]
    };
    scenario.device_positions = (0..rng.gen_range(1..=10))
        .map(|_| ground(&mut rng))
        .collect();
    scenario.jammer_position = Some(ground(&mut rng));
    scenario.jammer_power_dbm = Some(rng.gen_range(10.0..40.0));
    scenario.noise_dbm = rng.gen_range(-100.0..-70.0);
    let mut listed = scenario.jammer_list();
    for _ in 1..jammers {
        listed.push(Jammer {
            position: ground(&mut rng),
            power_dbm: rng.gen_range(10.0..40.0),
        });
    }
    scenario.set_jammers(listed);
    let links = Links::new(&scenario);
    let n = rng.gen_range(1..=200);
    let altitude = rng.gen_range(30.0..200.0);
    let positions: Vec<[f64; 3]> = (0..n)
        .map(|_| {
            [
                rng.gen_range(-100.0..500.0),
                rng.gen_range(-100.0..300.0),
                altitude,
            ]
        })
        .collect();
    let k = links.devices.len();
    let m = links.elements();
    let tasks: Vec<PhaseTask> = positions
        .iter()
        .map(|q| PhaseTask {
            position: *q,
            device: rng.gen_range(0..k),
            init: if rng.gen_bool(0.5) {
                (0..m).map(|_| rng.gen_range(-10.0..10.0)).collect()
            } else {
                Vec::new()
            },
        })
        .collect();
    let phases = random_phases(&mut rng, n, m);
    (links, positions, tasks, phases)
}

fn random_scenarios_agree(gpu: &GpuKernels) {
    random_cases_agree(gpu, RANDOM_SEEDS_FAST, 1);
}

/// The fast suite's random scenarios (each in both channel models, with every kernel): six of
/// the 24 seeds, arrays of 1 to 84 elements. The heavy suite runs the other 18, seed 0's
/// M = 4 096 among them, whose CPU reference and resident-kernel compile are most of the
/// 24 seeds' time.
const RANDOM_SEEDS_FAST: std::ops::Range<u64> = 1..7;

/// [`random_scenarios_agree`] on the seeds the fast suite leaves out.
fn random_scenarios_agree_at_every_seed(gpu: &GpuKernels) {
    random_cases_agree(gpu, (0..1).chain(RANDOM_SEEDS_FAST.end..24), 1);
}

/// Two jammers: the rank-(1 + J) phase update (the secular λ_max) and the gains of every
/// jammer, on both kernels and both channel models, to the tolerances of one jammer, and a
/// full solve. Three and four jammers (each count its own compiled kernels) are the heavy
/// suite's: [`more_jammers_agree`].
fn several_jammers_agree(gpu: &GpuKernels) {
    random_cases_agree(gpu, 100..108, 2);
    // A full solve: setup (a)'s remote jammer plus setup (b)'s beside the IRS at 27 dBm.
    let (a, b) = ee_on_both(&common::two_jammers(), gpu, &SolveOptions::default());
    let e = relative(a, b);
    eprintln!("two jammers, full solve: EE {a:.6e} (cpu) vs {b:.6e} (gpu): relative {e:.2e}");
    assert!(e <= EE_RELATIVE, "two jammers: EE differs by {e:.2e}");
}

fn random_cases_agree(gpu: &GpuKernels, seeds: impl Iterator<Item = u64> + Clone, jammers: usize) {
    let (mut worst_sinr, mut worst_db, mut worst_ratio) = (0.0f64, 0.0f64, 0.0f64);
    for (seed, channel) in seeds.clone().flat_map(|s| CHANNELS.map(|c| (s, c))) {
        let (links, positions, tasks, random) = random_case_with_jammers(seed, channel, jammers);
        let context = format!(
            "seed {seed}, {}: M = {} ({} × {}), N = {}, K = {}, J = {jammers}",
            channel.name(),
            links.elements(),
            links.irs.elements_x,
            links.irs.elements_z,
            positions.len(),
            links.devices.len()
        );
        let sinr = compare_gains(&links, &positions, &random, &CpuKernels::new(), gpu)
            .unwrap_or_else(|e| panic!("{context}, random phases: {e}"));
        // Plain MM, whose kernels these random cases compare: `auto` hands slots over to the
        // family search on a count, and on random scenarios a slot handed over on one
        // backend and not on the other can end at another local optimum (1.2 dB apart on
        // one slot of seed 0, near field). `auto` is compared on the presets, slot by slot
        // and in full solves.
        let plain = PhaseSettings {
            method: irs_uav::backend::PhaseMethod::Plain,
            ..PhaseSettings::default()
        };
        let optimized: Vec<Vec<f64>> = CpuKernels::new()
            .phase_mm(&links, &tasks, &plain)
            .unwrap()
            .into_iter()
            .map(|o| o.phases)
            .collect();
        let sinr_opt = compare_gains(&links, &positions, &optimized, &CpuKernels::new(), gpu)
            .unwrap_or_else(|e| panic!("{context}, optimized phases: {e}"));
        eprintln!("{context}: SINR error {sinr:.1e} (random), {sinr_opt:.1e} (optimized)");
        worst_sinr = worst_sinr.max(sinr).max(sinr_opt);
        for (kernel, kernels) in &phase_kernels(gpu) {
            let (gap, ratio) = compare_phases(&links, &tasks, &plain, &CpuKernels::new(), kernels)
                .unwrap_or_else(|e| panic!("{context}, {kernel} kernel: {e}"));
            eprintln!("  {kernel} kernel: phase gap {gap:.1e} dB; ratio {ratio:.1e}");
            worst_db = worst_db.max(gap);
            worst_ratio = worst_ratio.max(ratio);
        }
    }
    eprintln!(
        "{} random scenarios with {jammers} jammer(s), each in both channel models: worst SINR \
         error {worst_sinr:.2e}, worst phase SINR gap {worst_db:.2e} dB, worst reported-ratio \
         error {worst_ratio:.2e}",
        seeds.count()
    );
}

fn full_solves_agree_on_the_presets(gpu: &GpuKernels) {
    for (preset, channel) in irs_uav::scenario::PRESETS
        .iter()
        .flat_map(|p| CHANNELS.map(|c| (p, c)))
    {
        let scenario = preset_in(preset, channel);
        let preset = format!("{preset} ({})", channel.name());
        let options = SolveOptions::default();
        let cpu = irs_uav::solve(&scenario, &CpuKernels::new(), &options).unwrap();
        let on_gpu = irs_uav::solve(&scenario, gpu, &options).unwrap();
        let a = cpu.metrics.energy_efficiency_bits_per_j;
        let b = on_gpu.metrics.energy_efficiency_bits_per_j;
        let e = relative(a, b);
        eprintln!(
            "{preset}: EE {a:.6e} (cpu, {} iterations) vs {b:.6e} (gpu, {} iterations): \
             relative {e:.2e}",
            cpu.history.len() - 1,
            on_gpu.history.len() - 1
        );
        assert!(e <= EE_RELATIVE, "{preset}: EE differs by {e:.2e}");
        assert!(on_gpu.backend.starts_with("gpu"), "{}", on_gpu.backend);
        // The GPU kernels are deterministic per task, so recomputing the chosen devices'
        // phases (what large K·N·M does) reproduces the kept ones exactly where the
        // candidates start alike: with plain MM, from co-phasing on both paths. (With `auto`
        // the kept path starts them from the last block's phases, which the recomputing
        // path does not keep: its design may differ, within the EE tolerance.)
        let plain = SolveOptions {
            phase: PhaseSettings {
                method: irs_uav::backend::PhaseMethod::Plain,
                ..PhaseSettings::default()
            },
            ..SolveOptions::default()
        };
        let recompute = |options: &SolveOptions| {
            let options = SolveOptions {
                candidate_phase_budget: 0,
                ..options.clone()
            };
            irs_uav::solve(&scenario, gpu, &options).unwrap()
        };
        let kept = irs_uav::solve(&scenario, gpu, &plain).unwrap();
        assert!(
            recompute(&plain).design == kept.design,
            "{preset}: recomputing the chosen phases changed the design"
        );
        let c = recompute(&options).metrics.energy_efficiency_bits_per_j;
        let e = relative(b, c);
        assert!(
            e <= EE_RELATIVE,
            "{preset}: recomputing path's EE differs by {e:.2e}"
        );
    }
}

/// The comparisons above can fail: the same GPU kernels fed a slightly wrong input (the UAV
/// an eighth of a wavelength off in x, the jammer–IRS response scaled by 1 %) are caught.
fn a_perturbed_kernel_input_fails_the_comparisons(gpu: &GpuKernels) {
    let scenario = Scenario::preset("paper-b").unwrap();
    let mut rng = ChaCha12Rng::seed_from_u64(5);
    let (links, positions, tasks) = preset_case(&scenario, &mut rng);
    let phases = mixed_phases(&links, &tasks, &positions, &mut rng);

    struct Perturbed<'a> {
        inner: &'a GpuKernels,
        shift_m: f64,
        jammer_scale: f64,
    }
    impl Perturbed<'_> {
        fn links(&self, links: &Links) -> Links {
            let mut l = links.clone();
            l.jammer_irs
                .iter_mut()
                .flatten()
                .for_each(|z| *z *= self.jammer_scale);
            l
        }
        fn shifted(&self, q: &[f64; 3]) -> [f64; 3] {
            [q[0] + self.shift_m, q[1], q[2]]
        }
    }
    impl Kernels for Perturbed<'_> {
        fn name(&self) -> String {
            format!("perturbed {}", self.inner.name())
        }
        fn profile(&self) -> irs_uav::backend::Profile {
            self.inner.profile()
        }
        fn channel_gains(
            &self,
            links: &Links,
            positions: &[[f64; 3]],
            phases: &[Vec<f64>],
        ) -> irs_uav::Result<irs_uav::model::Gains> {
            let moved: Vec<[f64; 3]> = positions.iter().map(|q| self.shifted(q)).collect();
            self.inner.channel_gains(&self.links(links), &moved, phases)
        }
        fn channels(
            &self,
            links: &Links,
            positions: &[[f64; 3]],
            phases: &[Vec<f64>],
        ) -> irs_uav::Result<Vec<Vec<num_complex::Complex64>>> {
            let moved: Vec<[f64; 3]> = positions.iter().map(|q| self.shifted(q)).collect();
            self.inner.channels(&self.links(links), &moved, phases)
        }
        fn weighted_cascades(
            &self,
            links: &Links,
            positions: &[[f64; 3]],
            weights: &[Vec<num_complex::Complex64>],
        ) -> irs_uav::Result<Vec<Vec<num_complex::Complex64>>> {
            let moved: Vec<[f64; 3]> = positions.iter().map(|q| self.shifted(q)).collect();
            self.inner
                .weighted_cascades(&self.links(links), &moved, weights)
        }
        fn phase_mm(
            &self,
            links: &Links,
            tasks: &[PhaseTask],
            settings: &PhaseSettings,
        ) -> irs_uav::Result<Vec<irs_uav::backend::PhaseOutcome>> {
            let moved: Vec<PhaseTask> = tasks
                .iter()
                .map(|t| PhaseTask {
                    position: self.shifted(&t.position),
                    ..t.clone()
                })
                .collect();
            self.inner.phase_mm(&self.links(links), &moved, settings)
        }
        fn phase_mm_from_better(
            &self,
            links: &Links,
            tasks: &[PhaseTask],
            settings: &PhaseSettings,
        ) -> irs_uav::Result<Vec<irs_uav::backend::PhaseOutcome>> {
            irs_uav::backend::cpu::phase::phase_mm_from_host_better(self, links, tasks, settings)
        }
    }

    let shifted = Perturbed {
        inner: gpu,
        shift_m: scenario.wavelength_m / 8.0,
        jammer_scale: 1.0,
    };
    let err = compare_gains(&links, &positions, &phases, &CpuKernels::new(), &shifted)
        .expect_err("a λ/8 shift of the UAV must change some slot's SINR beyond 1e-3");
    eprintln!("λ/8 shift caught by the SINR comparison: {err}");

    let scaled = Perturbed {
        inner: gpu,
        shift_m: 0.0,
        jammer_scale: 1.01,
    };
    let err = compare_phases(
        &links,
        &tasks,
        &PhaseSettings::default(),
        &CpuKernels::new(),
        &scaled,
    )
    .expect_err("a 1 % error in the jammer–IRS response must show in the ratio");
    eprintln!("1 % jammer response error caught by the phase comparison: {err}");

    // And the unperturbed kernels pass the same comparisons.
    compare_gains(&links, &positions, &phases, &CpuKernels::new(), gpu).unwrap();
    compare_phases(
        &links,
        &tasks,
        &PhaseSettings::default(),
        &CpuKernels::new(),
        gpu,
    )
    .unwrap();
}

/// M = 2^20 elements: more than one slot per binding on lavapipe (128 MiB), so the phase
/// update is chunked over slots; a few iterations only, to keep the test short.
fn a_million_elements_run_chunked_and_agree(gpu: &GpuKernels) {
    // Setup (a): in setup (b) at this M every slot is too deep for f32 and runs on the host.
    let mut scenario = Scenario::preset("paper-a").unwrap();
    scenario.irs_elements_x = 1024;
    scenario.irs_elements_z = 1024;
    scenario.flight_time_s = 20.0;
    scenario.slot_s = 1.0; // N = 20
    let links = Links::new(&scenario);
    let positions: Vec<[f64; 3]> = Design::straight_line(&scenario)[1..].to_vec();
    let fallbacks = gpu.f64_fallbacks();
    let tasks: Vec<PhaseTask> = positions
        .iter()
        .enumerate()
        .map(|(n, q)| PhaseTask {
            position: *q,
            device: n % links.devices.len(),
            init: Vec::new(),
        })
        .collect();
    let settings = PhaseSettings {
        max_iterations: 3,
        tolerance: 1e-7,
        method: irs_uav::backend::PhaseMethod::Plain,
    };
    let (gap, ratio) = compare_phases(&links, &tasks, &settings, &CpuKernels::new(), gpu).unwrap();
    let mut rng = ChaCha12Rng::seed_from_u64(11);
    let phases = random_phases(&mut rng, positions.len(), links.elements());
    let sinr = compare_gains(&links, &positions, &phases, &CpuKernels::new(), gpu).unwrap();
    assert_eq!(
        gpu.f64_fallbacks(),
        fallbacks,
        "some slots ran on the host's f64 kernels, not on the device"
    );
    eprintln!(
        "M = 2^20, N = {}: SINR error {sinr:.2e}, phase gap {gap:.2e} dB, ratio {ratio:.2e}",
        positions.len()
    );
}

/// Every chunked path on any adapter: with bindings capped at 512 KiB, M = 8192 and K = 10
/// split the channel gains into two element chunks and four slot chunks, and the phase
/// update into per-device dispatches (the 11 responses no longer share one binding) of a
/// few slots each.
fn small_bindings_force_every_chunked_path(gpu: &GpuKernels) {
    small_bindings_with_jammers(gpu, 1);
}

/// The heavy suite's cases of several jammers: [`random_cases_agree`] with three and four
/// jammers, the family search with them on both kernels, and the chunked paths with three.
fn more_jammers_agree(gpu: &GpuKernels) {
    for jammers in 3..=irs_uav::scenario::MAX_JAMMERS {
        random_cases_agree(gpu, 100..108, jammers);
    }
    for (kernel, kernels) in &phase_kernels(gpu) {
        eprintln!("{kernel} kernels (the family kernel follows them):");
        family_jammers_agree(kernels, 3..=irs_uav::scenario::MAX_JAMMERS);
    }
    small_bindings_with_jammers(gpu, 3);
}

/// K = 10 devices and `jammers` jammers of 8 192 elements (64 KiB each): 512 KiB bindings
/// hold 8 sources, so the phase update binds one device and the jammers per dispatch.
fn small_bindings_with_jammers(gpu: &GpuKernels, jammers: usize) {
    let small = gpu.with_binding_limit(512 * 1024);
    let mut scenario = Scenario::preset("paper-a").unwrap();
    scenario.irs_elements_x = 128;
    scenario.irs_elements_z = 64;
    scenario.device_positions = (0..10)
        .map(|k| [180.0 + 5.0 * k as f64, 90.0 + 3.0 * k as f64, 0.0])
        .collect();
    scenario.set_jammers(
        (0..jammers)
            .map(|j| Jammer {
                position: [250.0 - 40.0 * j as f64, 50.0 + 30.0 * j as f64, 0.0],
                power_dbm: 30.0 - 2.0 * j as f64,
            })
            .collect(),
    );
    let links = Links::new(&scenario);
    let mut rng = ChaCha12Rng::seed_from_u64(17);
    let positions: Vec<[f64; 3]> = (0..100)
        .map(|_| [rng.gen_range(0.0..400.0), rng.gen_range(0.0..200.0), 100.0])
        .collect();
    let tasks: Vec<PhaseTask> = positions
        .iter()
        .enumerate()
        .map(|(n, q)| PhaseTask {
            position: *q,
            device: n % 10,
            init: if n % 3 == 0 {
                (0..links.elements())
                    .map(|_| rng.gen_range(-3.0..3.0))
                    .collect()
            } else {
                Vec::new()
            },
        })
        .collect();
    let settings = PhaseSettings {
        max_iterations: 50,
        tolerance: 1e-7,
        method: irs_uav::backend::PhaseMethod::Plain,
    };
    let phases = random_phases(&mut rng, positions.len(), links.elements());
    for (what, kernels) in [("default bindings", gpu), ("512 KiB bindings", &small)] {
        let sinr = compare_gains(&links, &positions, &phases, &CpuKernels::new(), kernels)
            .unwrap_or_else(|e| panic!("{what}: {e}"));
        eprintln!(
            "J = {jammers}, {what} ({} bytes): SINR error {sinr:.2e}",
            kernels.binding_limit()
        );
        for (kernel, kernels) in &phase_kernels(kernels) {
            let (gap, ratio) =
                compare_phases(&links, &tasks, &settings, &CpuKernels::new(), kernels)
                    .unwrap_or_else(|e| panic!("{what}, {kernel} kernel: {e}"));
            eprintln!("  {kernel} kernel: phase gap {gap:.2e} dB, ratio {ratio:.2e}");
        }
    }
}

/// Slots that run across many dispatches: with about 3·M updates per workgroup and
/// dispatch, each runs three iterations per dispatch, so the streaming kernel resumes from
/// its stored state and the resident one parks and reloads its iterate (from either buffer)
/// up to 16 times; some slots stop mid-way and must sit out the remaining dispatches.
fn slots_resume_across_dispatches(gpu: &GpuKernels) {
    let mut scenario = Scenario::preset("paper-a").unwrap();
    scenario.irs_elements_x = 40;
    scenario.irs_elements_z = 25;
    let links = Links::new(&scenario);
    let m = links.elements() as u32;
    let mut rng = ChaCha12Rng::seed_from_u64(23);
    let positions: Vec<[f64; 3]> = (0..30)
        .map(|_| [rng.gen_range(0.0..400.0), rng.gen_range(0.0..200.0), 100.0])
        .collect();
    let tasks: Vec<PhaseTask> = positions
        .iter()
        .enumerate()
        .map(|(n, q)| PhaseTask {
            position: *q,
            device: n % links.devices.len(),
            init: if n % 2 == 0 {
                (0..m).map(|_| rng.gen_range(-3.0..3.0)).collect()
            } else {
                Vec::new()
            },
        })
        .collect();
    let settings = PhaseSettings {
        max_iterations: 48,
        tolerance: 1e-6,
        method: irs_uav::backend::PhaseMethod::Plain,
    };
    let many = gpu.with_updates_per_dispatch(3 * m);
    let mut iterations = Vec::new();
    for (kernel, kernels) in &phase_kernels(&many) {
        let (gap, ratio) = compare_phases(&links, &tasks, &settings, &CpuKernels::new(), kernels)
            .unwrap_or_else(|e| panic!("{kernel} kernel: {e}"));
        let outcomes = kernels.phase_mm(&links, &tasks, &settings).unwrap();
        let counts: Vec<u32> = outcomes.iter().map(|o| o.iterations).collect();
        eprintln!(
            "{kernel} kernel: phase gap {gap:.2e} dB, ratio {ratio:.2e}, iterations {counts:?}"
        );
        iterations.push(counts);
    }
    let all: Vec<u32> = iterations.concat();
    assert!(
        all.iter().any(|&i| i > 3 && i % 3 != 0) && all.iter().any(|&i| i > 6),
        "the case must stop slots mid-dispatch after several dispatches: {all:?}"
    );
}

/// The adaptive step on both backends, at the paper's M and at M = 2 400 on both presets'
/// straight lines (every fourth slot, the scheduled device of each): the GPU's phases are
/// never more than 0.01 dB below plain MM's on the CPU at the same cap (50). Against the
/// CPU's adaptive phases the gap is only reported: the bolder steps make the f32 and f64
/// paths part on slow tails, where either may stop higher.
/// With b-bit phase shifters the GPU's continuous phases are put on the grid on the host
/// (f64), as the CPU's are: full solves at b = 1 and 2 give designs on the grid (the
/// feasibility check includes it) whose EE is within 0.1 % of the CPU's (a borderline
/// element may round the other way from f32 phases). Measured on lavapipe: all four cells
/// equal to five digits.
fn phase_bits_solves_agree_on_the_presets(gpu: &GpuKernels) {
    phase_bits_solves_agree(gpu, &[("paper-a", 1), ("paper-b", 2)]);
}

/// [`phase_bits_solves_agree_on_the_presets`] for the pairs of preset and b that the fast
/// suite leaves out.
fn phase_bits_solves_agree_at_every_b(gpu: &GpuKernels) {
    phase_bits_solves_agree(gpu, &[("paper-a", 2), ("paper-b", 1)]);
}

fn phase_bits_solves_agree(gpu: &GpuKernels, cases: &[(&str, u32)]) {
    for &(preset, bits) in cases {
        {
            let scenario = Scenario {
                irs_phase_bits: Some(bits),
                ..Scenario::preset(preset).unwrap()
            };
            let options = irs_uav::SolveOptions::default();
            let cpu = irs_uav::solve(&scenario, &CpuKernels::new(), &options).unwrap();
            let on_gpu = irs_uav::solve(&scenario, gpu, &options).unwrap();
            irs_uav::model::feasibility::check(&scenario, &on_gpu.design).unwrap();
            let (a, b) = (
                cpu.metrics.energy_efficiency_bits_per_j,
                on_gpu.metrics.energy_efficiency_bits_per_j,
            );
            assert!(
                (a - b).abs() <= 1e-3 * a,
                "{preset} b = {bits}: CPU {a}, GPU {b}"
            );
        }
    }
}

/// The practical phase-shift model (`irs_amplitude = "practical"`) on both backends: gains of
/// mixed phases, the element-wise MM's phases (both kernels; `auto` is that MM under the law)
/// and full solves, on the presets in both channel models, under the typical law and a
/// steeper one. Same tolerances as under the ideal law: the levels the two backends choose
/// differ only where f32 rounding breaks a near-tie between two levels. (Under the law the
/// host runs the streaming kernels whichever kernel is asked for: the resident modules do
/// not carry the law's update.)
fn practical_law_agrees(gpu: &GpuKernels) {
    use irs_uav::backend::PhaseMethod;
    let mut rng = ChaCha12Rng::seed_from_u64(28);
    for (preset, channel) in irs_uav::scenario::PRESETS
        .iter()
        .flat_map(|p| CHANNELS.map(|c| (p, c)))
    {
        for (min, phase, steepness) in [(0.2, 0.43 * std::f64::consts::PI, 1.6), (0.05, -1.0, 3.0)]
        {
            let scenario = Scenario {
                irs_amplitude: irs_uav::scenario::IrsAmplitude::Practical,
                irs_amplitude_min: Some(min),
                irs_amplitude_phase_rad: Some(phase),
                irs_amplitude_steepness: Some(steepness),
                ..preset_in(preset, channel)
            };
            let name = format!("{preset} ({}, β_min {min})", channel.name());
            let (links, positions, tasks) = preset_case(&scenario, &mut rng);
            let phases = mixed_phases(&links, &tasks, &positions, &mut rng);
            let sinr = compare_gains(&links, &positions, &phases, &CpuKernels::new(), gpu).unwrap();
            eprintln!("{name}: worst SINR error {sinr:.2e}");
            for (kernel, kernels) in &phase_kernels(gpu) {
                let settings = PhaseSettings {
                    method: PhaseMethod::Plain,
                    ..PhaseSettings::default()
                };
                let (gap_db, ratio) =
                    compare_phases(&links, &tasks, &settings, &CpuKernels::new(), kernels)
                        .unwrap_or_else(|e| panic!("{name}, {kernel} kernel: {e}"));
                eprintln!(
                    "{name}, {kernel} kernel: worst phase SINR gap {gap_db:.2e} dB, worst \
                     reported-ratio error {ratio:.2e}"
                );
            }
        }
        if channel == IrsChannel::FarField {
            let scenario = Scenario {
                irs_amplitude: irs_uav::scenario::IrsAmplitude::Practical,
                ..Scenario::preset(preset).unwrap()
            };
            let (a, b) = ee_on_both(&scenario, gpu, &SolveOptions::default());
            eprintln!("{preset} practical solve: CPU {a}, GPU {b}");
            assert!(relative(a, b) <= EE_RELATIVE, "{preset}: CPU {a}, GPU {b}");
        }
    }
}

fn adaptive_phases_hold_on_the_gpu(gpu: &GpuKernels) {
    use irs_uav::backend::PhaseMethod;
    // dB of a over b, signed.
    let above = |a: f64, b: f64| 10.0 * (a / b).log10();
    for (preset, mx) in [
        ("paper-a", 15),
        ("paper-b", 15),
        ("paper-a", 240),
        ("paper-b", 240),
    ] {
        let scenario = Scenario {
            irs_elements_x: mx,
            ..Scenario::preset(preset).unwrap()
        };
        let links = Links::new(&scenario);
        let tasks: Vec<PhaseTask> = line_tasks(&scenario, 4);
        let settings = |method| PhaseSettings {
            max_iterations: 50,
            method,
            ..PhaseSettings::default()
        };
        let adaptive = settings(PhaseMethod::Adaptive);
        let on_gpu = gpu.phase_mm(&links, &tasks, &adaptive).unwrap();
        let on_cpu = CpuKernels::new()
            .phase_mm(&links, &tasks, &adaptive)
            .unwrap();
        let plain = CpuKernels::new()
            .phase_mm(&links, &tasks, &settings(PhaseMethod::Plain))
            .unwrap();
        let (mut vs_plain, mut vs_cpu) = (f64::INFINITY, f64::INFINITY);
        for (n, task) in tasks.iter().enumerate() {
            let gpu_sinr = exact_ratio(&links, task, &on_gpu[n].phases);
            let plain_sinr = exact_ratio(&links, task, &plain[n].phases);
            let cpu_sinr = exact_ratio(&links, task, &on_cpu[n].phases);
            vs_plain = vs_plain.min(above(gpu_sinr, plain_sinr));
            vs_cpu = vs_cpu.min(above(gpu_sinr, cpu_sinr));
            assert!(
                above(gpu_sinr, plain_sinr) >= -PHASE_SINR_DB,
                "{preset}, M = {}, task {n}: the GPU's adaptive phases are {:.4} dB below plain MM",
                mx * 10,
                -above(gpu_sinr, plain_sinr)
            );
        }
        eprintln!(
            "{preset}, M = {}: GPU adaptive phases at worst {vs_plain:+.2e} dB over plain MM, \
             {vs_cpu:+.2e} dB over the CPU's adaptive phases",
            mx * 10
        );
    }
}

/// The family search on the GPU (`iterate_family`, f32) against its f64 CPU twin, to the
/// tolerances of plain MM (0.01 dB on the phases' exact SINR, 1e-3 on the reported ratio):
/// - every slot and device of both presets' straight lines at M = 150, in both channel
///   models, the scheduled device warm-started from random phases;
/// - every fourth slot at M = 2 400 from co-phasing, where the family's Gauss–Newton track
///   leads (plain MM is 1.4 dB short there after 50 iterations): the GPU's family phases at
///   cap 50 must also be at most 0.01 dB below plain MM's on the CPU at the same cap;
/// - two to four jammers on random scenarios (the (2J + 2)-column Jacobian and the
///   Cholesky of size 2J + 2);
/// - slots that stop mid-dispatch and resume across dispatches (the track's state in
///   `families`);
/// - all of the above with both kinds of phase kernels: `iterate_family` beside the streaming
///   kernels, `iterate_family_resident` beside the resident ones (as on CPU adapters);
/// - full solves of setup (a) at M = 150 and 2 400: EE within 0.1 %.
fn family_search_agrees(gpu: &GpuKernels) {
    for (i, (kernel, kernels)) in phase_kernels(gpu).iter().enumerate() {
        eprintln!("{kernel} kernels (the family kernel follows them):");
        family_phases_agree(kernels, |case| Some(case) == FAST_CASE_AT_2400[i]);
    }
    family_solves_agree(gpu, 15);
}

/// The preset and channel model (in the order of `PRESETS` × `CHANNELS`) whose M = 2 400
/// comparisons the fast suite runs, per phase kernel: none on the streaming kernel (real
/// GPUs' default; `scripts/gpu-check` runs the heavy suite there), setup (b) near field on
/// the resident one (CPU adapters'). The heavy suite runs the other seven.
const FAST_CASE_AT_2400: [Option<usize>; 2] = [None, Some(3)];

/// [`family_search_agrees`]'s M = 2 400 comparisons in the cases the fast suite leaves out.
fn family_search_agrees_at_m_2400_in_every_case(gpu: &GpuKernels) {
    for (i, (kernel, kernels)) in phase_kernels(gpu).iter().enumerate() {
        eprintln!("{kernel} kernels (the family kernel follows them):");
        family_phases_agree(kernels, |case| Some(case) != FAST_CASE_AT_2400[i]);
    }
}

/// [`family_search_agrees`]'s full solve at M = 2 400 (the heavy suite's).
fn family_search_solves_agree_at_m_2400(gpu: &GpuKernels) {
    family_solves_agree(gpu, 240);
}

/// Full solves of setup (a) with the family search and an IRS of `mx` × 10 elements agree
/// within [`EE_RELATIVE`].
fn family_solves_agree(gpu: &GpuKernels, mx: u32) {
    {
        let scenario = Scenario {
            irs_elements_x: mx,
            ..Scenario::preset("paper-a").unwrap()
        };
        let options = SolveOptions {
            phase: PhaseSettings {
                method: irs_uav::backend::PhaseMethod::Family,
                ..PhaseSettings::default()
            },
            ..SolveOptions::default()
        };
        let (a, b) = ee_on_both(&scenario, gpu, &options);
        let e = relative(a, b);
        eprintln!(
            "paper-a, M = {}, family: EE {a:.6e} (cpu) vs {b:.6e} (gpu)",
            mx * 10
        );
        assert!(e <= EE_RELATIVE, "M = {}: EE differs by {e:.2e}", mx * 10);
    }
}

/// [`family_search_agrees`] on one kind of phase kernels.
fn family_phases_agree(gpu: &GpuKernels, at_2400: impl Fn(usize) -> bool) {
    use irs_uav::backend::PhaseMethod;
    let family = |max_iterations| PhaseSettings {
        max_iterations,
        method: PhaseMethod::Family,
        ..PhaseSettings::default()
    };
    let mut rng = ChaCha12Rng::seed_from_u64(31);
    for (case, (preset, channel)) in irs_uav::scenario::PRESETS
        .iter()
        .flat_map(|p| CHANNELS.map(|c| (p, c)))
        .enumerate()
    {
        let scenario = preset_in(preset, channel);
        let (links, _, tasks) = preset_case(&scenario, &mut rng);
        let (gap, ratio) = compare_phases(&links, &tasks, &family(400), &CpuKernels::new(), gpu)
            .unwrap_or_else(|e| panic!("{preset} ({}), M = 150: {e}", channel.name()));
        eprintln!(
            "{preset} ({}), M = 150: family phase gap {gap:.2e} dB, ratio {ratio:.2e}",
            channel.name()
        );
        if !at_2400(case) {
            continue;
        }
        let scenario = Scenario {
            irs_elements_x: 240,
            ..scenario
        };
        let links = Links::new(&scenario);
        let tasks: Vec<PhaseTask> = line_tasks(&scenario, 4);
        let context = format!("{preset} ({}), M = 2 400", channel.name());
        let (gap, ratio) = compare_phases(&links, &tasks, &family(400), &CpuKernels::new(), gpu)
            .unwrap_or_else(|e| panic!("{context}: {e}"));
        // `auto` (the default) hands most of these slots over to the family search after
        // its MM steps: the CPU in one pass per slot, the GPU in two passes.
        let auto = PhaseSettings::default();
        assert_eq!(auto.method, PhaseMethod::Auto);
        let (auto_gap, auto_ratio) = compare_phases(&links, &tasks, &auto, &CpuKernels::new(), gpu)
            .unwrap_or_else(|e| panic!("{context}, auto: {e}"));
        let handed_over = CpuKernels::new()
            .phase_mm(&links, &tasks, &auto)
            .unwrap()
            .iter()
            .filter(|o| o.iterations > irs_uav::backend::kernels::AUTO_MM_STEPS)
            .count();
        eprintln!(
            "{context}: auto phase gap {auto_gap:.2e} dB, ratio {auto_ratio:.2e}, {handed_over} \
             of {} slots handed to the family search",
            tasks.len()
        );
        let at_50 = gpu.phase_mm(&links, &tasks, &family(50)).unwrap();
        let plain = PhaseSettings {
            max_iterations: 50,
            method: PhaseMethod::Plain,
            ..PhaseSettings::default()
        };
        let plain = CpuKernels::new().phase_mm(&links, &tasks, &plain).unwrap();
        let mut over_plain = f64::INFINITY;
        for (n, task) in tasks.iter().enumerate() {
            let below = 10.0
                * (exact_ratio(&links, task, &plain[n].phases)
                    / exact_ratio(&links, task, &at_50[n].phases))
                .log10();
            over_plain = over_plain.min(-below);
            assert!(
                below <= PHASE_SINR_DB,
                "{context}, task {n}: the GPU's family phases at 50 are {below:.4} dB below \
                 plain MM's"
            );
        }
        eprintln!(
            "{context}: family phase gap {gap:.2e} dB, ratio {ratio:.2e}; at cap 50 at worst \
             {over_plain:+.3} dB over plain MM"
        );
    }
    family_jammers_agree(gpu, 2..=2);
    let mut scenario = Scenario::preset("paper-b").unwrap();
    scenario.irs_elements_x = 40;
    scenario.irs_elements_z = 25;
    let links = Links::new(&scenario);
    let m = links.elements() as u32;
    let tasks: Vec<PhaseTask> = line_tasks(&scenario, 1);
    let resumed = gpu.with_updates_per_dispatch(3 * m);
    compare_phases(&links, &tasks, &family(400), &CpuKernels::new(), &resumed)
        .unwrap_or_else(|e| panic!("three iterations per dispatch: {e}"));
    let counts: Vec<u32> = resumed
        .phase_mm(&links, &tasks, &family(400))
        .unwrap()
        .iter()
        .map(|o| o.iterations)
        .collect();
    assert!(
        counts.iter().any(|&i| i > 6 && i % 3 != 0),
        "the case must stop slots mid-dispatch after several dispatches: {counts:?}"
    );
}

/// The family search at M = 2^16 and 2^18 (M_z = 16) against the CPU's, on both presets'
/// straight lines and both kinds of phase kernels, with plain MM's tolerances. Beside the
/// resident kernel the first runs `iterate_family_resident`'s 256 × 256 tier at its capacity,
/// the second the streaming `iterate_family` (above `FAMILY_RESIDENT_MAX_ELEMENTS`). The
/// resident family kernel's 1 024 × 256 tier at M = 2^18 ended 93 dB below the CPU's SINR in
/// setup (b) (it agreed at 2^17); the streaming kernel in workgroups of 8, which CPU adapters
/// ran before, stopped after 2 iterations at M = 2^18, 29 dB below.
fn family_search_agrees_at_large_arrays(gpu: &GpuKernels) {
    use irs_uav::backend::PhaseMethod;
    let family = PhaseSettings {
        max_iterations: 400,
        method: PhaseMethod::Family,
        ..PhaseSettings::default()
    };
    for (kernel, kernels) in &phase_kernels(gpu) {
        for preset in irs_uav::scenario::PRESETS {
            for mx in [1 << 12, 1 << 14] {
                let scenario = Scenario {
                    irs_elements_x: mx,
                    irs_elements_z: 16,
                    ..Scenario::preset(preset).unwrap()
                };
                let links = Links::new(&scenario);
                let tasks = line_tasks(&scenario, 10);
                let context = format!("{preset}, M = {}, {kernel} kernels", mx * 16);
                let (gap, ratio) =
                    compare_phases(&links, &tasks, &family, &CpuKernels::new(), kernels)
                        .unwrap_or_else(|e| panic!("{context}: {e}"));
                eprintln!("{context}: family phase gap {gap:.2e} dB, ratio {ratio:.2e}");
            }
        }
    }
}

/// Every resident tier below 2^16 elements (the larger ones are in the heavy suite:
/// `large_resident_tiers_agree`, and `a_million_elements_run_chunked_and_agree` runs the largest), each filled to its capacity, with one jammer and with two: every private array
/// of the tier is full. The first iterations of plain MM, as in the other phase comparisons;
/// with one jammer, the family search too, to convergence as in `family_search_agrees` (at a
/// cap of 20 the f32 and f64 searches can stand at different points of their tracks), on
/// the tiers it runs resident (`FAMILY_RESIDENT_MAX_ELEMENTS`).
fn small_resident_tiers_agree(gpu: &GpuKernels) {
    resident_tiers_agree(gpu, |m| m < LARGE_TIER_ELEMENTS);
}

/// Resident tiers of this many elements and more are the heavy suite's: their compiles and
/// their CPU references are most of the tiers' time on a CPU adapter.
const LARGE_TIER_ELEMENTS: usize = 1 << 14;

/// [`small_resident_tiers_agree`] on the large tiers (2^14 elements and above, the largest
/// excepted): heavy, each tier a long compile on a CPU adapter.
fn large_resident_tiers_agree(gpu: &GpuKernels) {
    resident_tiers_agree(gpu, |m| m >= LARGE_TIER_ELEMENTS);
}

/// The comparisons of [`small_resident_tiers_agree`] on the tiers whose capacity `chosen`
/// keeps.
fn resident_tiers_agree(gpu: &GpuKernels, chosen: fn(usize) -> bool) {
    use irs_uav::backend::gpu::{FAMILY_RESIDENT_MAX_ELEMENTS, RESIDENT_TIERS};
    let resident = gpu.with_phase_kernel(PhaseKernel::Resident);
    let settings = PhaseSettings {
        max_iterations: 20,
        tolerance: 1e-7,
        ..PhaseSettings::default()
    };
    let family = PhaseSettings {
        max_iterations: 400,
        method: irs_uav::backend::PhaseMethod::Family,
        ..settings
    };
    for tier in &RESIDENT_TIERS[..RESIDENT_TIERS.len() - 1] {
        let m = tier.capacity();
        if !chosen(m) {
            continue;
        }
        if resident.resident_tier(m) != Some(*tier) {
            eprintln!("{tier:?}: not run by this adapter (its limits), skipped");
            continue;
        }
        for jammers in [1, 2] {
            let mut scenario = Scenario::preset("paper-a").unwrap();
            scenario.irs_elements_z = 16;
            scenario.irs_elements_x = (m / 16) as u32;
            let mut listed = scenario.jammer_list();
            if jammers == 2 {
                listed.push(Jammer {
                    position: [150.0, 20.0, 0.0],
                    power_dbm: 25.0,
                });
            }
            scenario.set_jammers(listed);
            let links = Links::new(&scenario);
            let tasks = line_tasks(&scenario, 10);
            let context = format!(
                "tier {}x{}, M = {m}, {jammers} jammers",
                tier.workgroup_size, tier.resident
            );
            let (gap, ratio) =
                compare_phases(&links, &tasks, &settings, &CpuKernels::new(), &resident)
                    .unwrap_or_else(|e| panic!("{context}: {e}"));
            eprintln!("{context}: phase gap {gap:.2e} dB, ratio {ratio:.2e}");
            if jammers == 1 && m <= FAMILY_RESIDENT_MAX_ELEMENTS {
                let (gap, ratio) =
                    compare_phases(&links, &tasks, &family, &CpuKernels::new(), &resident)
                        .unwrap_or_else(|e| panic!("{context}, family: {e}"));
                eprintln!("{context}: family phase gap {gap:.2e} dB, ratio {ratio:.2e}");
            }
        }
    }
}

/// The family search against the CPU's on random scenarios with `counts` jammers, both
/// channel models.
fn family_jammers_agree(gpu: &GpuKernels, counts: std::ops::RangeInclusive<usize>) {
    use irs_uav::backend::PhaseMethod;
    let family = |max_iterations| PhaseSettings {
        max_iterations,
        method: PhaseMethod::Family,
        ..PhaseSettings::default()
    };
    for jammers in counts {
        for seed in 100..104 {
            for channel in CHANNELS {
                let (links, _, tasks, _) = random_case_with_jammers(seed, channel, jammers);
                let (gap, ratio) =
                    compare_phases(&links, &tasks, &family(400), &CpuKernels::new(), gpu)
                        .unwrap_or_else(|e| {
                            panic!("seed {seed}, {}, J = {jammers}: {e}", channel.name())
                        });
                eprintln!(
                    "seed {seed}, {}, J = {jammers}: family phase gap {gap:.1e} dB, ratio \
                     {ratio:.1e}",
                    channel.name()
                );
            }
        }
    }
}

/// Runs `test` against the adapter, found once for every test of this module. With no
/// adapter the test prints why and passes, unless IRS_UAV_REQUIRE_GPU=1 (as in CI), when
/// [`gpu`] fails it.
fn on_the_adapter(test: fn(&GpuKernels)) {
    static ADAPTER: OnceLock<Result<GpuKernels, String>> = OnceLock::new();
    if let Ok(kernels) = ADAPTER.get_or_init(gpu) {
        test(kernels);
    }
}

/// One `#[test]` per comparison, each run on the shared adapter; `heavy` ones are the heavy
/// suite's (`#[ignore]`).
macro_rules! adapter_tests {
    ($($suite:ident $name:ident;)*) => {
        mod run {
            $(adapter_tests!(@one $suite $name);)*
        }
    };
    (@one fast $name:ident) => {
        #[test]
        fn $name() {
            super::on_the_adapter(super::$name);
        }
    };
    (@one heavy $name:ident) => {
        #[test]
        #[ignore = "heavy suite: cargo test --release -- --ignored"]
        fn $name() {
            super::on_the_adapter(super::$name);
        }
    };
}

adapter_tests! {
    fast presets_agree_slot_by_slot;
    fast range_edges_agree;
    fast random_scenarios_agree;
    heavy random_scenarios_agree_at_every_seed;
    fast several_jammers_agree;
    heavy more_jammers_agree;
    fast full_solves_agree_on_the_presets;
    fast a_perturbed_kernel_input_fails_the_comparisons;
    heavy a_million_elements_run_chunked_and_agree;
    fast small_bindings_force_every_chunked_path;
    fast slots_resume_across_dispatches;
    fast adaptive_phases_hold_on_the_gpu;
    fast phase_bits_solves_agree_on_the_presets;
    heavy phase_bits_solves_agree_at_every_b;
    fast family_search_agrees;
    heavy family_search_agrees_at_m_2400_in_every_case;
    heavy family_search_solves_agree_at_m_2400;
    fast practical_law_agrees;
    fast robust_solves_agree_on_setup_b;
    heavy robust_worst_case_solves_agree_on_setup_b;
    heavy robust_solves_agree_on_setup_b_on_the_device;
    fast robust_kernels_agree;
    fast robust_phase_steps_run_on_the_device;
    heavy robust_phase_steps_run_on_the_device_under_every_pair;
    fast small_resident_tiers_agree;
    heavy large_resident_tiers_agree;
    heavy family_search_agrees_at_large_arrays;
}
