//! The exact (near-field) IRS model against hand values and against the far-field model it
//! must reduce to: one element, a 2 × 2 array written out element by element, and the decay
//! of the difference with distance (docs/model.md, "Near field").

use approx::assert_relative_eq;
use irs_uav::Scenario;
use irs_uav::model::array::IrsArray;
use irs_uav::model::channel::{Links, Source};
use irs_uav::scenario::IrsChannel;
use num_complex::Complex64;

fn in_model(mut s: Scenario, channel: IrsChannel) -> Scenario {
    s.irs_channel = channel;
    s
}

/// With one element, element (0, 0) is the reference point: both models are the same
/// spherical wave, so every gain agrees to rounding (1e-12 relative).
#[test]
fn a_one_element_irs_is_the_same_in_both_models() {
    let mut s = Scenario::preset("paper-b").unwrap();
    s.irs_elements_x = 1;
    s.irs_elements_z = 1;
    let far = Links::new(&in_model(s.clone(), IrsChannel::FarField));
    let near = Links::new(&in_model(s, IrsChannel::NearField));
    for (n, uav) in [
        [0.0, 0.0, 100.0],
        [205.0, 101.0, 100.0],
        [390.0, -20.0, 100.0],
    ]
    .iter()
    .enumerate()
    {
        let theta = [0.7 * n as f64 - 1.0];
        for source in [Source::Device(0), Source::Device(2), Source::Jammer(0)] {
            assert_relative_eq!(
                far.gain(source, uav, &theta),
                near.gain(source, uav, &theta),
                max_relative = 1e-12
            );
        }
    }
}

/// A 2 × 2 array written out by hand: elements at q_r, q_r − (0, 0, d), q_r − (d, 0, 0) and
/// q_r − (d, 0, d); every link √ρ/d_i · e^{−j2πd_i/λ}; the cascade Σ conj(h_kr) e^{jθ} h_ru
/// (docs/model.md). The distances below are computed by hand from the coordinates.
#[test]
fn a_two_by_two_array_matches_values_computed_by_hand() {
    let mut s = Scenario::preset("paper-a").unwrap();
    s.irs_channel = IrsChannel::NearField;
    s.irs_elements_x = 2;
    s.irs_elements_z = 2;
    s.irs_spacing_m = 0.1;
    s.wavelength_m = 0.2;
    s.ref_gain_db = -30.0;
    s.irs_position = [0.1, 0.0, 0.1];
    s.device_positions = vec![[0.1, 3.0, 0.1]];
    let uav = [0.1, -4.0, 0.1];
    let links = Links::new(&s);
    // Device at (0.1, 3, 0.1): distances 3, √(9.01), √(9.01), √(9.02) to elements
    // (0,0) = (0.1, 0, 0.1), (0,1) = (0.1, 0, 0), (1,0) = (0, 0, 0.1), (1,1) = (0, 0, 0).
    let to_device = [3.0, 9.01f64.sqrt(), 9.01f64.sqrt(), 9.02f64.sqrt()];
    // UAV at (0.1, −4, 0.1): 4, √(16.01), √(16.01), √(16.02).
    let to_uav = [4.0, 16.01f64.sqrt(), 16.01f64.sqrt(), 16.02f64.sqrt()];
    let rho = 1e-3f64;
    let k = 2.0 * std::f64::consts::PI / 0.2;
    let link = |d: f64| Complex64::from_polar(rho.sqrt() / d, -k * d);
    for (i, (&dk, &du)) in to_device.iter().zip(&to_uav).enumerate() {
        assert!(
            (links.device_irs[0][i] - link(dk)).norm() < 1e-15,
            "h_kr[{i}]"
        );
        let mut h_ru = vec![Complex64::new(0.0, 0.0); 4];
        links.irs_uav(&uav, &mut h_ru);
        assert!((h_ru[i] - link(du)).norm() < 1e-15, "h_ru[{i}]");
    }
    let theta = [0.3, -1.2, 2.5, 0.0];
    // Direct link device → UAV: 7 m.
    let mut channel = link(7.0);
    for i in 0..4 {
        channel +=
            link(to_device[i]).conj() * Complex64::from_polar(1.0, theta[i]) * link(to_uav[i]);
    }
    assert_relative_eq!(
        links.gain(Source::Device(0), &uav, &theta),
        channel.norm_sqr(),
        max_relative = 1e-12
    );
}

/// Largest |a_near[i] − a_far[i]| over the paper's 15 × 10 array for a node at `range` m from
/// the reference element, in the direction `dir`.
fn model_gap(dir: [f64; 3], range: f64) -> f64 {
    let s = Scenario::preset("paper-a").unwrap();
    let q_r = s.irs_position;
    let p = std::array::from_fn(|a| q_r[a] + range * dir[a]);
    let responses = [IrsChannel::FarField, IrsChannel::NearField].map(|channel| {
        let irs = IrsArray::of(&in_model(s.clone(), channel));
        let mut out = vec![Complex64::new(0.0, 0.0); irs.elements()];
        irs.response(&p, &mut out);
        out
    });
    responses[0]
        .iter()
        .zip(&responses[1])
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max)
}

/// The near field tends to the far field as the node moves away, as 1/D: the gap is the
/// second-order (Fresnel) phase term π‖Δ_i × u‖²/(λD) of the worst element, to first order.
/// Measured on the paper's array (1.4 m × 0.9 m, λ = 0.2 m), direction (−0.3, 0.5, 0.8): a
/// gap of 2.0 at 10 m, 0.52 at 80 m, 0.13 at 320 m and 0.016 at 2 560 m; from 160 m on,
/// within 3 % of the Fresnel term, and halving with each doubling of D.
#[test]
fn near_field_tends_to_far_field_as_one_over_distance() {
    let norm = |v: [f64; 3]| {
        let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        v.map(|x| x / l)
    };
    let s = Scenario::preset("paper-a").unwrap();
    let d = s.irs_spacing_m;
    for u in [
        norm([-0.3, 0.5, 0.8]),
        norm([1.0, -1.0, 0.2]),
        [0.0, 1.0, 0.0],
    ] {
        // max_i ‖Δ_i × u‖², Δ_i = (i_x d, 0, i_z d).
        let perp = (0..15)
            .flat_map(|ix| (0..10).map(move |iz| (ix as f64 * d, iz as f64 * d)))
            .map(|(dx, dz)| {
                (dz * u[1]).powi(2) + (dz * u[0] - dx * u[2]).powi(2) + (dx * u[1]).powi(2)
            })
            .fold(0.0, f64::max);
        let ranges: Vec<f64> = (0..9).map(|e| 10.0 * 2f64.powi(e)).collect();
        let gaps: Vec<f64> = ranges.iter().map(|&r| model_gap(u, r)).collect();
        eprintln!(
            "direction {u:.2?}: gaps {:?}",
            gaps.iter().map(|g| format!("{g:.2e}")).collect::<Vec<_>>()
        );
        assert!(gaps.windows(2).all(|w| w[1] < w[0]), "not decreasing");
        for (&gap, &range) in gaps.iter().zip(&ranges).skip(4) {
            let fresnel = std::f64::consts::PI * perp / (s.wavelength_m * range);
            assert_relative_eq!(gap, fresnel, max_relative = 0.03);
        }
    }
}

/// Where the paper's scenario sits: the devices and setup (b)'s jammer are inside the
/// array's far-field distance 2D²/λ (about 32 m), so the models differ visibly there, while
/// the UAV at 100 m sees a much smaller difference.
#[test]
fn the_paper_scenario_is_in_the_near_field_of_its_devices() {
    let s = Scenario::preset("paper-b").unwrap();
    let far = Links::new(&s);
    let near = Links::new(&in_model(s.clone(), IrsChannel::NearField));
    let rms_gap = |a: &[Complex64], b: &[Complex64]| {
        let num: f64 = a.iter().zip(b).map(|(x, y)| (x - y).norm_sqr()).sum();
        let den: f64 = a.iter().map(|x| x.norm_sqr()).sum();
        (num / den).sqrt()
    };
    let jammer = rms_gap(&far.jammer_irs[0], &near.jammer_irs[0]);
    assert!(
        jammer > 0.3,
        "jammer–IRS responses differ by only {jammer:.3}"
    );
    let mut h_far = vec![Complex64::new(0.0, 0.0); far.elements()];
    let mut h_near = h_far.clone();
    far.irs_uav(&[205.0, 100.0, 100.0], &mut h_far);
    near.irs_uav(&[205.0, 100.0, 100.0], &mut h_near);
    let uav = rms_gap(&h_far, &h_near);
    assert!(uav < 0.2 && uav < jammer / 2.0, "IRS–UAV gap {uav:.3}");
}
