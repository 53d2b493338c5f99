//! The exact model against values computed by hand from docs/model.md.

use approx::assert_relative_eq;
use irs_uav::Scenario;
use irs_uav::model::channel::{Links, Source};
use irs_uav::model::propulsion;
use irs_uav::scenario::Propulsion;

#[test]
fn hover_power_is_168_48_w() {
    // P(0) = P0 + P_i = 79.8563 + 88.6279 (docs/model.md: hover power 168.48 W).
    let p = propulsion::power_w(&Propulsion::default(), 0.0);
    assert_relative_eq!(p, 168.4842, epsilon = 1e-9);
    assert_eq!(format!("{p:.2}"), "168.48");
}

#[test]
fn propulsion_follows_zeng_not_the_printed_formula() {
    // At v = v0: induced factor (√(1 + 1/4) − 1/2)^½, by hand 0.786151...
    let prop = Propulsion::default();
    let e = propulsion::induced_factor(&prop, prop.induced_velocity_mps);
    assert_relative_eq!(e, ((1.25f64).sqrt() - 0.5).sqrt(), max_relative = 1e-14);
    // 20 m/s by hand: blade 79.8563·(1 + 3·400/14400), induced 88.6279·e(20),
    // parasite ½·0.6·1.225·0.05·0.503·8000.
    let v: f64 = 20.0;
    let x = v * v / (2.0 * 4.03f64.powi(2));
    let induced = ((1.0 + x * x).sqrt() - x).sqrt();
    let expect = 79.8563 * (1.0 + 1200.0 / 14400.0)
        + 88.6279 * induced
        + 0.5 * 0.6 * 1.225 * 0.05 * 0.503 * 8000.0;
    assert_relative_eq!(propulsion::power_w(&prop, v), expect, max_relative = 1e-12);
    // The slack identity of the trajectory block: 1/e² = e² + v²/v0² at every speed.
    for v in [0.0, 3.0, 10.0, 30.0, 60.0] {
        let e = propulsion::induced_factor(&prop, v);
        assert_relative_eq!(
            1.0 / (e * e),
            e * e + v * v / 4.03f64.powi(2),
            max_relative = 1e-9
        );
    }
}

#[test]
fn energy_sums_slot_powers() {
    let s = Scenario::preset("paper-a").unwrap();
    let hover = vec![[1.0, 2.0, 100.0]; 41];
    let e = propulsion::flight_energy_j(&s.propulsion, &hover, s.slot_s);
    assert_relative_eq!(e, 20.0 * 168.4842, max_relative = 1e-12);
}

/// A one-element IRS placed so that every distance is a whole number of wavelengths: then
/// every phase term is 1 and g = (√ρ/D_ku + e^{jθ} ρ/(D_kr D_ru))².
#[test]
fn single_element_irs_gain_by_hand() {
    let mut s = Scenario::preset("paper-a").unwrap();
    // device at the origin, UAV at (0, 0, 100): D_ku = 100 m = 500 λ.
    // IRS with D_kr = 50 m (250 λ) and D_ru = 60 m (300 λ): z = 44.5, x = √519.75.
    s.device_positions = vec![[0.0, 0.0, 0.0]];
    s.irs_position = [519.75f64.sqrt(), 0.0, 44.5];
    s.irs_elements_x = 1;
    s.irs_elements_z = 1;
    let links = Links::new(&s);
    let uav = [0.0, 0.0, 100.0];
    let rho: f64 = 1e-3;
    let direct = rho.sqrt() / 100.0;
    let cascade = rho / (50.0 * 60.0);
    let g0 = links.gain(Source::Device(0), &uav, &[0.0]);
    assert_relative_eq!(g0, (direct + cascade).powi(2), max_relative = 1e-9);
    let g_pi = links.gain(Source::Device(0), &uav, &[std::f64::consts::PI]);
    assert_relative_eq!(g_pi, (direct - cascade).powi(2), max_relative = 1e-9);
    // and 1.002110e-7, the number written out
    assert_relative_eq!(g0, 1.002_110e-7, max_relative = 1e-6);
}

#[test]
fn sinr_uses_jammer_and_noise() {
    let s = Scenario::preset("paper-a").unwrap();
    let links = Links::new(&s);
    // p g / (p_j g_j + σ²) with p_j = 1 W, σ² = 1e-11 W
    let sinr = links.sinr(0.1, 2e-7, 3e-8);
    assert_relative_eq!(
        sinr,
        0.1 * 2e-7 / (1.0 * 3e-8 + 1e-11),
        max_relative = 1e-12
    );
}

/// `Gains::sinr` is p g_k / (Σ_j p_j g_j + σ²) with two jammers, the terms written out.
#[test]
fn gains_sinr_sums_every_jammer_and_the_noise() {
    let mut links = Links::new(&Scenario::preset("paper-a").unwrap());
    links.jammer_power_w = vec![1.0, 0.1];
    let gains = irs_uav::model::Gains {
        device: vec![vec![0.0, 2e-7], vec![5e-8, 0.0]],
        jammer: vec![vec![1e-9, 3e-8], vec![4e-9, 2e-9]],
    };
    // p_1 = 1 W, p_2 = 0.1 W, σ² = 1e-11 W.
    let by_hand = 0.1 * 2e-7 / (1.0 * 3e-8 + 0.1 * 2e-9 + 1e-11);
    assert_relative_eq!(gains.sinr(&links, 0.1, 0, 1), by_hand, max_relative = 1e-12);
    assert_relative_eq!(
        links.interference_w(3e-8),
        3e-8 + 1e-11,
        max_relative = 1e-15
    );
}

/// The SINR's denominator is written once in Rust (`model/link.rs`, whose `noise_w` field
/// nothing else reads) and once in WGSL (`interference` in `common.wgsl`): no other file
/// reads the noise field, and no shader adds a noise term outside that function.
#[test]
fn the_link_model_lives_in_one_place() {
    fn files(dir: &std::path::Path, ext: &str, out: &mut Vec<std::path::PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                files(&path, ext, out);
            } else if path.extension().is_some_and(|e| e == ext) {
                out.push(path);
            }
        }
    }
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut rust = Vec::new();
    for dir in ["crates", "src", "benches", "python/src"] {
        files(&root.join(dir), "rs", &mut rust);
    }
    let allowed = [
        "crates/model/src/model/link.rs",
        "crates/model/src/model/channel.rs",
    ];
    let readers: Vec<String> = rust
        .iter()
        .filter(|p| !allowed.iter().any(|a| p.ends_with(a)))
        .filter(|p| {
            let text = std::fs::read_to_string(p).unwrap();
            text.match_indices(".noise_w").any(|(i, m)| {
                let next = text[i + m.len()..].chars().next();
                !next.is_some_and(|c| c.is_alphanumeric() || c == '_')
            })
        })
        .map(|p| p.display().to_string())
        .collect();
    assert!(
        readers.is_empty(),
        "files reading Links::noise_w: {readers:?}"
    );
    let mut shaders = Vec::new();
    files(&root.join("crates/kernels/shaders"), "wgsl", &mut shaders);
    assert!(shaders.len() >= 8, "shaders not found: {shaders:?}");
    let mut sums = Vec::new();
    for path in &shaders {
        let text = std::fs::read_to_string(path).unwrap();
        for (i, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap();
            let adds_noise = ["+ noise", "noise +", "+= noise", "= noise"]
                .iter()
                .any(|t| code.contains(t));
            if adds_noise && code.trim() != "return jamming + noise;" {
                sums.push(format!("{}:{}: {}", path.display(), i + 1, line.trim()));
            }
        }
    }
    assert!(
        sums.is_empty(),
        "noise terms outside `interference`: {sums:#?}"
    );
}

#[test]
fn array_response_is_kronecker_of_axes() {
    let s = Scenario::preset("paper-a").unwrap();
    let links = Links::new(&s);
    let p = [120.0, 40.0, 100.0];
    let mut a = vec![num_complex::Complex64::new(0.0, 0.0); links.elements()];
    let d = links.irs.response(&p, &mut a);
    let r = s.irs_position;
    let k = 2.0 * std::f64::consts::PI / s.wavelength_m;
    let (phi_x, phi_z) = ((p[0] - r[0]) / d, (p[2] - r[2]) / d);
    for ix in 0..15 {
        for iz in 0..10 {
            let expect = num_complex::Complex64::from_polar(
                1.0,
                -k * d - k * s.irs_spacing_m * (ix as f64 * phi_x + iz as f64 * phi_z),
            );
            assert!((a[ix * 10 + iz] - expect).norm() < 1e-9);
        }
    }
}
