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
