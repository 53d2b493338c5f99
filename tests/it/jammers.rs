//! Several jammers (`[[jammers]]`): the rank-(1 + J) λ_max against a dense eigensolver, the
//! phase update's ascent and local optimality, the physics of co-located jammers, and a
//! solved design recomputed from solution.json with the model's formulas written out here.

use irs_uav::Scenario;
use irs_uav::backend::cpu::CpuKernels;
use irs_uav::backend::cpu::mm_slot::Spectrum;
use irs_uav::backend::cpu::phase::solve_slot;
use irs_uav::backend::{Kernels, PhaseMethod, PhaseSettings, PhaseTask};
use irs_uav::model::Links;
use irs_uav::model::channel::Source;
use irs_uav::scenario::{Jammer, MAX_JAMMERS};
use num_complex::Complex64;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha12Rng;

use crate::common;
use common::two_jammers;

fn random_c(rng: &mut ChaCha12Rng) -> Complex64 {
    Complex64::new(rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0))
}

/// λ_max(Σ_j x̄_j x_jᵀ − η x̄_k x_kᵀ) from the spectrum equals nalgebra's dense Hermitian
/// eigensolver, for J = 1 … 4 and M from 1 to 12 (ranks up to 1 + J, including M < 1 + J),
/// and is never below it: 1e-9 relative of the largest eigenvalue's scale (both are f64; the
/// bisection stops at adjacent floats). Planted bug (the rest term left out of the secular
/// equation): fails, 1.4e-4 below the true λ_max.
#[test]
fn lambda_max_of_several_jammers_matches_a_dense_eigensolver() {
    let mut rng = ChaCha12Rng::seed_from_u64(21);
    for trial in 0..400 {
        let jammers = 1 + trial % MAX_JAMMERS;
        let m = rng.gen_range(1..=12);
        let x_k: Vec<Complex64> = (0..m).map(|_| random_c(&mut rng)).collect();
        let x_j: Vec<Vec<Complex64>> = (0..jammers)
            .map(|_| (0..m).map(|_| random_c(&mut rng)).collect())
            .collect();
        let eta = 10f64.powf(rng.gen_range(-2.0..2.0));
        let phi = nalgebra::DMatrix::<Complex64>::from_fn(m, m, |a, b| {
            let jam: Complex64 = x_j.iter().map(|x| x[a].conj() * x[b]).sum();
            jam - eta * x_k[a].conj() * x_k[b]
        });
        let dense = phi
            .symmetric_eigenvalues()
            .iter()
            .cloned()
            .fold(f64::NEG_INFINITY, f64::max);
        let ours = Spectrum::of(&x_k, &x_j).lambda_max(eta);
        let scale = phi.norm().max(1.0);
        assert!(
            ours >= dense - 1e-9 * scale,
            "J = {jammers}, M = {m}: {ours} below the true λ_max {dense}"
        );
        // With M ≤ J the null space may be empty and λ_max negative; the spectrum then
        // answers max(λ_max, 0), still a valid majorizer.
        assert!(
            (ours - dense.max(0.0)).abs() <= 1e-9 * scale || (m <= jammers && ours <= 1e-9 * scale),
            "J = {jammers}, M = {m}: {ours} vs {dense}"
        );
    }
}

/// The SINR per watt of `phases`, from every source's gain on the f64 model.
fn sinr(links: &Links, task: &PhaseTask, phases: &[f64]) -> f64 {
    let g = links.gain(Source::Device(task.device), &task.position, phases);
    links.sinr(1.0, g, links.jamming_w(&task.position, phases))
}

/// MM with several jammers never lowers the SINR, reports the SINR its phases give, and
/// stops where no single element can gain: every element's phase scanned over 720 angles
/// with the others held gains at most 1e-6 (the stop tolerance is 1e-7 per iteration, and
/// MM's tail converges linearly). Planted bug (the update subtracting only the first
/// jammer's term): the scan finds an element that gains 6.9e-5.
#[test]
fn phases_with_several_jammers_ascend_to_a_stationary_point() {
    for method in [PhaseMethod::Plain, PhaseMethod::Family] {
        ascend_to_a_stationary_point(method);
    }
}

/// The ascent and stationarity checks of
/// [`phases_with_several_jammers_ascend_to_a_stationary_point`] for one phase method.
fn ascend_to_a_stationary_point(method: PhaseMethod) {
    let mut rng = ChaCha12Rng::seed_from_u64(5);
    for jammers in 2..=MAX_JAMMERS {
        let mut s = Scenario::preset("paper-b").unwrap();
        s.irs_elements_x = 4;
        s.irs_elements_z = 3;
        s.set_jammers(
            (0..jammers)
                .map(|_| Jammer {
                    position: [rng.gen_range(150.0..260.0), rng.gen_range(50.0..150.0), 0.0],
                    power_dbm: rng.gen_range(15.0..35.0),
                })
                .collect(),
        );
        s.validate().unwrap();
        let links = Links::new(&s);
        for _ in 0..10 {
            let task = PhaseTask {
                position: [
                    rng.gen_range(150.0..260.0),
                    rng.gen_range(50.0..150.0),
                    100.0,
                ],
                device: rng.gen_range(0..5),
                init: Vec::new(),
            };
            let mut previous = f64::NEG_INFINITY;
            let mut phases = Vec::new();
            for _ in 0..200 {
                let step = solve_slot(
                    &links,
                    &PhaseTask {
                        init: phases.clone(),
                        ..task.clone()
                    },
                    &PhaseSettings {
                        max_iterations: 5,
                        tolerance: 0.0,
                        method,
                    },
                );
                let exact = sinr(&links, &task, &step.phases);
                assert!(
                    (step.ratio - exact).abs() <= 1e-9 * exact,
                    "{method:?}, J = {jammers}: reported {} vs {exact}",
                    step.ratio
                );
                assert!(
                    exact >= previous * (1.0 - 1e-12),
                    "{method:?}, J = {jammers}: {exact} < {previous}"
                );
                previous = exact;
                phases = step.phases;
            }
            for i in 0..phases.len() {
                let mut probe = phases.clone();
                let best = (0..720)
                    .map(|a| {
                        probe[i] = a as f64 * std::f64::consts::TAU / 720.0;
                        sinr(&links, &task, &probe)
                    })
                    .fold(f64::NEG_INFINITY, f64::max);
                assert!(
                    best <= previous * (1.0 + 1e-6),
                    "{method:?}, J = {jammers}: element {i} gains {:.2e}",
                    best / previous - 1.0
                );
            }
        }
    }
}

/// Two jammers at one spot with powers p_1 and p_2 jam exactly as one of power p_1 + p_2,
/// which runs the degenerate spectrum (a rank-one jammer Gram matrix, α_2 = 0): the jamming
/// power agrees to rounding (1e-12) in every slot; every phase update of the straight line
/// reaches the same SINR to 1e-6 (both stop at a 1e-7 gain per iteration; the λ_max of the
/// bisection and of the closed form differ in the last bits); and the full solves to 1e-3,
/// the design-path tolerance of tests/it/gpu_equivalence.rs (near-equal candidates may be
/// accepted in one and rejected in the other; measured 3.9e-5).
#[test]
fn co_located_jammers_add_their_powers() {
    let one = Scenario::preset("paper-b").unwrap();
    let site = one.jammer_list()[0].position;
    let split = one.with_jammers(vec![
        Jammer {
            position: site,
            power_dbm: 30.0 + 10.0 * 0.25f64.log10(),
        },
        Jammer {
            position: site,
            power_dbm: 30.0 + 10.0 * 0.75f64.log10(),
        },
    ]);
    let options = irs_uav::SolveOptions::default();
    let a = irs_uav::solve(&one, &CpuKernels::new(), &options).unwrap();
    let b = irs_uav::solve(&split, &CpuKernels::new(), &options).unwrap();
    let (ea, eb) = (
        a.metrics.energy_efficiency_bits_per_j,
        b.metrics.energy_efficiency_bits_per_j,
    );
    assert!((ea - eb).abs() <= 1e-3 * ea, "{ea} vs {eb}");
    let tasks: Vec<PhaseTask> = irs_uav::model::Design::straight_line(&one)[1..]
        .iter()
        .flat_map(|q| {
            (0..one.devices()).map(|k| PhaseTask {
                position: *q,
                device: k,
                init: Vec::new(),
            })
        })
        .collect();
    let settings = PhaseSettings::default();
    let pa = CpuKernels::new()
        .phase_mm(&Links::new(&one), &tasks, &settings)
        .unwrap();
    let pb = CpuKernels::new()
        .phase_mm(&Links::new(&split), &tasks, &settings)
        .unwrap();
    for (x, y) in pa.iter().zip(&pb) {
        assert!(
            (x.ratio - y.ratio).abs() <= 1e-6 * x.ratio,
            "{} vs {}",
            x.ratio,
            y.ratio
        );
    }
    let positions = &a.design.trajectory[1..];
    let ga = CpuKernels::new()
        .channel_gains(&Links::new(&one), positions, &a.design.irs_phases_rad)
        .unwrap();
    let links_b = Links::new(&split);
    let gb = CpuKernels::new()
        .channel_gains(&links_b, positions, &a.design.irs_phases_rad)
        .unwrap();
    for n in 0..positions.len() {
        let want = Links::new(&one).jammer_power_w[0] * ga.jammer[0][n];
        let got = gb.jamming_w(&links_b, n);
        assert!(
            (want - got).abs() <= 1e-12 * want,
            "slot {n}: {want} vs {got}"
        );
    }
}

/// The far-field model of docs/model.md written out directly from positions: LoS links
/// √ρ/D e^{−j2πD/λ}, the array response a(p)[i] = e^{−j2π(D + d(i_x φ_x + i_z φ_z))/λ}, the
/// cascade Σ_i conj(h_xr[i]) e^{jθ_i} h_ru[i], SINR = p g_k / (Σ_j p_j g_j + σ²).
fn gain_by_hand(s: &Scenario, source: [f64; 3], uav: [f64; 3], phases: &[f64]) -> f64 {
    let k = std::f64::consts::TAU / s.wavelength_m;
    let rho = 10f64.powf(s.ref_gain_db / 10.0);
    let dist = |a: [f64; 3], b: [f64; 3]| {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
    };
    let link = |d: f64| Complex64::from_polar(rho.sqrt() / d, -k * d);
    let r = s.irs_position;
    let response = |p: [f64; 3], i: usize| {
        let d = dist(p, r);
        let (ix, iz) = (i / s.irs_elements_z as usize, i % s.irs_elements_z as usize);
        let (phi_x, phi_z) = ((p[0] - r[0]) / d, (p[2] - r[2]) / d);
        let path = d + s.irs_spacing_m * (ix as f64 * phi_x + iz as f64 * phi_z);
        Complex64::from_polar(rho.sqrt() / d, -k * path)
    };
    let mut h = link(dist(source, uav));
    for (i, theta) in phases.iter().enumerate() {
        h += response(source, i).conj() * Complex64::from_polar(1.0, *theta) * response(uav, i);
    }
    h.norm_sqr()
}

/// Solves `file` on the CPU through the CLI with `sets`, into `dir`; returns solution.json.
fn solve_cli(file: &std::path::Path, dir: &std::path::Path, sets: &[&str]) -> serde_json::Value {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_irs-uav"));
    cmd.args(["solve", "--backend", "cpu", "--no-plots", "--scenario"])
        .arg(file)
        .arg("--out")
        .arg(dir);
    for set in sets {
        cmd.args(["--set", set]);
    }
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(dir.join("solution.json")).unwrap()).unwrap()
}

/// An exit-0 solve with two jammers writes both to solution.json's scenario, and its EE
/// recomputes from solution.json alone with the formulas above (1e-9 relative: the same
/// f64 arithmetic in another order), the flight energy from the crate's propulsion model
/// (tested on its own in tests/it/model.rs). The same with 2-bit phases and a 2 Mbit demand
/// per device on top: the phases lie on the grid and every device's bits, recomputed the
/// same way, meet the demand.
#[test]
fn two_jammer_solutions_recompute_from_their_json() {
    let root = std::env::temp_dir()
        .join("irs-uav-tests")
        .join("two-jammers");
    std::fs::create_dir_all(&root).unwrap();
    let file = root.join("scenario.toml");
    std::fs::write(&file, two_jammers().to_toml_string()).unwrap();
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(
        text.contains("[[jammers]]") && !text.contains("jammer_position"),
        "{text}"
    );
    let mut plain_ee = f64::NAN;
    for (name, sets) in [
        ("plain", &[][..]),
        (
            "bits-demand",
            &["irs_phase_bits=2", "min_throughput_bits=2e6"][..],
        ),
    ] {
        let dir = root.join(name);
        let json = solve_cli(&file, &dir, sets);
        let s: Scenario = serde_json::from_value(json["scenario"].clone()).unwrap();
        assert_eq!(s.jammer_list(), two_jammers().jammer_list());
        let design: irs_uav::model::Design = serde_json::from_value(json.clone()).unwrap();
        let noise = 10f64.powf((s.noise_dbm - 30.0) / 10.0);
        let mut device_bits = vec![0.0; s.devices()];
        for (n, &k) in design.schedule.iter().enumerate() {
            let uav = design.trajectory[n + 1];
            let theta = &design.irs_phases_rad[n];
            let g = gain_by_hand(&s, s.device_positions[k], uav, theta);
            let jamming: f64 = s
                .jammer_list()
                .iter()
                .map(|j| j.power_w() * gain_by_hand(&s, j.position, uav, theta))
                .sum();
            let sinr = design.power_w[k][n] * g / (jamming + noise);
            device_bits[k] += s.slot_s * s.bandwidth_hz * (1.0 + sinr).log2();
        }
        let bits: f64 = device_bits.iter().sum();
        let energy = irs_uav::model::propulsion::flight_energy_j(
            &s.propulsion,
            &design.trajectory,
            s.slot_s,
        );
        let reported = json["metrics"]["energy_efficiency_bits_per_j"]
            .as_f64()
            .unwrap();
        assert!(
            (bits / energy - reported).abs() <= 1e-9 * reported,
            "{name}: {} vs {reported}",
            bits / energy
        );
        if let Some(b) = s.irs_phase_bits {
            let step = std::f64::consts::TAU / (1u32 << b) as f64;
            for theta in design.irs_phases_rad.iter().flatten() {
                let level = theta / step;
                assert!(
                    (level - level.round()).abs() < 1e-9,
                    "{name}: θ = {theta} off the grid"
                );
            }
            for (k, got) in device_bits.iter().enumerate() {
                assert!(
                    *got >= 2e6 * (1.0 - 1e-9),
                    "{name}: device {k} has {got} bits"
                );
            }
            assert!(reported < plain_ee, "{name}: {reported} vs {plain_ee}");
        } else {
            plain_ee = reported;
        }
    }
    // The second jammer costs EE: the same setup with the first alone does better.
    let alone = irs_uav::solve(
        &Scenario::preset("paper-a").unwrap(),
        &CpuKernels::new(),
        &irs_uav::SolveOptions::default(),
    )
    .unwrap();
    assert!(alone.metrics.energy_efficiency_bits_per_j > plain_ee);
}

/// TOML in both forms: the shorthand and a one-entry `[[jammers]]` list describe the same
/// scenario; mixing them, or leaving a jammer out, is refused with the field named.
#[test]
fn jammer_tables_read_and_refuse_as_documented() {
    let shorthand = Scenario::preset("paper-a").unwrap();
    let text = shorthand.to_toml_string();
    let listed = text
        .replace("jammer_position = [250.0, 50.0, 0.0]\n", "")
        .replace("jammer_power_dbm = 30.0\n", "")
        .replace(
            "[propulsion]",
            "[[jammers]]\nposition = [250.0, 50.0, 0.0]\npower_dbm = 30.0\n\n[propulsion]",
        );
    // One listed jammer reads as the shorthand, so it writes back as the shorthand too.
    let one = Scenario::from_toml_str(&listed).unwrap();
    assert_eq!(one, shorthand);
    let set = shorthand
        .with_overrides(&["jammer_position=[1, 2, 0]", "jammer_power_dbm=20"])
        .unwrap();
    let listed_set = Scenario::from_toml_str(&listed)
        .unwrap()
        .with_jammers(Vec::new())
        .with_overrides(&["jammers=[{ position = [1, 2, 0], power_dbm = 20 }]"])
        .unwrap();
    assert_eq!(listed_set, set);
    let both = text.replace(
        "[propulsion]",
        "[[jammers]]\nposition = [1.0, 2.0, 0.0]\npower_dbm = 20.0\n\n[propulsion]",
    );
    let err = Scenario::from_toml_str(&both).unwrap_err().to_string();
    assert!(err.contains("jammers") && err.contains("not both"), "{err}");
    let none = text.replace("jammer_power_dbm = 30.0\n", "");
    let err = Scenario::from_toml_str(&none).unwrap_err().to_string();
    assert!(err.contains("jammer_power_dbm"), "{err}");
    // Round trip of several: TOML out, TOML in.
    let two = two_jammers();
    assert_eq!(Scenario::from_toml_str(&two.to_toml_string()).unwrap(), two);
}

/// The README's example scenario reads, validates and has its two jammers.
#[test]
fn the_example_scenario_has_two_jammers() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/examples/scenarios/two-jammers.toml"
    );
    let s = Scenario::from_toml_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    assert_eq!(s.jammer_list(), two_jammers().jammer_list());
    assert_eq!(s, two_jammers());
}

/// The family search with two jammers at M = 2 400, where its Gauss–Newton track leads (a
/// 2 × 2 + 1-parameter family): after 50 iterations, on every fourth slot of the straight line,
/// it is within 1e-3 dB of (or above) plain MM after 2 000, the convergence tool's criterion.
#[test]
fn family_search_with_two_jammers_converges_within_fifty_iterations() {
    use irs_uav::model::Design;
    let db = |x: f64| 10.0 * x.log10();
    let mut s = two_jammers();
    s.irs_elements_x = 240;
    s.validate().unwrap();
    let links = Links::new(&s);
    for (n, q) in Design::straight_line(&s)[1..].iter().enumerate().step_by(4) {
        let task = PhaseTask {
            position: *q,
            device: n % 5,
            init: Vec::new(),
        };
        let run = |method, cap| {
            let settings = PhaseSettings {
                max_iterations: cap,
                tolerance: 0.0,
                method,
            };
            solve_slot(&links, &task, &settings)
        };
        let family = run(PhaseMethod::Family, 50);
        let exact = sinr(&links, &task, &family.phases);
        assert!((family.ratio - exact).abs() <= 1e-9 * exact);
        let plain = run(PhaseMethod::Plain, 2000).ratio;
        assert!(
            db(family.ratio) >= db(plain) - 1e-3,
            "slot {n}: family at 50 {:.4} dB, plain at 2 000 {:.4} dB",
            db(family.ratio),
            db(plain)
        );
    }
}
