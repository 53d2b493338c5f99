//! Presets, TOML round trips, overrides and every validation error.

use irs_uav::{Error, Scenario};

fn invalid(s: &Scenario) -> (String, String) {
    match s.validate() {
        Err(Error::InvalidParameter { name, value, .. }) => (name, value),
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
}

#[test]
fn presets_match_model_md() {
    let a = Scenario::preset("paper-a").unwrap();
    let b = Scenario::preset("paper-b").unwrap();
    assert_eq!(a.slots(), 40);
    assert_eq!(a.elements(), 150);
    assert_eq!(a.devices(), 5);
    assert_eq!(a.jammer_position, [250.0, 50.0, 0.0]);
    assert_eq!(b.jammer_position, [210.0, 100.0, 0.0]);
    // device 0 at φ = π/5
    let phi = std::f64::consts::PI / 5.0;
    assert!((a.device_positions[0][0] - (200.0 + 10.0 * phi.cos())).abs() < 1e-12);
    assert!((a.noise_w() - 1e-11).abs() < 1e-24);
    assert!((a.max_power_w() - 0.398_107_170_553_497_25).abs() < 1e-12);
    a.validate().unwrap();
    b.validate().unwrap();
    assert!(matches!(
        Scenario::preset("paper-c"),
        Err(Error::UnknownPreset { .. })
    ));
}

#[test]
fn toml_round_trip() {
    let a = Scenario::preset("paper-a").unwrap();
    let text = a.to_toml_string();
    assert!(text.contains("irs_elements_x = 15"));
    assert_eq!(Scenario::from_toml_str(&text).unwrap(), a);
}

#[test]
fn unknown_and_missing_fields_are_rejected() {
    let a = Scenario::preset("paper-a").unwrap();
    let text = a.to_toml_string() + "\nfoo = 1\n";
    assert!(matches!(
        Scenario::from_toml_str(&text),
        Err(Error::Parse(_))
    ));
    let text = a.to_toml_string().replace("slot_s = 0.5\n", "");
    assert!(matches!(
        Scenario::from_toml_str(&text),
        Err(Error::Parse(_))
    ));
}

#[test]
fn overrides_set_fields_and_validate() {
    let a = Scenario::preset("paper-a").unwrap();
    let b = a
        .with_overrides(&[
            "jammer_power_dbm=35",
            "jammer_position=[1, 2, 0]",
            "propulsion.air_density = 1.2",
        ])
        .unwrap();
    assert_eq!(b.jammer_power_dbm, 35.0);
    assert_eq!(b.jammer_position, [1.0, 2.0, 0.0]);
    assert_eq!(b.propulsion.air_density, 1.2);
    assert!(matches!(
        a.with_overrides(&["nope=1"]),
        Err(Error::Parse(_))
    ));
    assert!(matches!(
        a.with_overrides(&["propulsion.nope=1"]),
        Err(Error::Parse(_))
    ));
    assert!(matches!(
        a.with_overrides(&["slot_s"]),
        Err(Error::Parse(_))
    ));
    assert!(matches!(
        a.with_overrides(&["slot_s=abc"]),
        Err(Error::Parse(_))
    ));
    assert!(matches!(
        a.with_overrides(&["slot_s=-1"]),
        Err(Error::InvalidParameter { .. })
    ));
}

/// A change that makes a valid scenario invalid.
type Mutation = fn(&mut Scenario);

#[test]
fn every_validation_error_names_its_field() {
    let base = Scenario::preset("paper-a").unwrap();
    let cases: Vec<(&str, Mutation)> = vec![
        ("slot_s", |s| s.slot_s = 0.0),
        ("slot_s", |s| s.slot_s = -0.5),
        ("slot_s", |s| s.slot_s = f64::NAN),
        ("flight_time_s", |s| s.flight_time_s = 0.0),
        ("flight_time_s / slot_s", |s| s.slot_s = 0.3),
        ("flight_time_s / slot_s", |s| s.slot_s = 30.0), // N = 0
        ("flight_time_s / slot_s", |s| s.slot_s = 1e-6), // N too large
        ("irs_elements_x * irs_elements_z", |s| {
            s.irs_elements_x = u32::MAX;
            s.irs_elements_z = u32::MAX;
        }),
        ("irs_elements_x * irs_elements_z", |s| {
            s.irs_elements_x = 1 << 13;
            s.irs_elements_z = 1 << 12;
        }),
        ("end", |s| s.end = [2000.0, 0.0, 100.0]),
        ("end.z", |s| s.end[2] = 90.0),
        ("start.x", |s| s.start[0] = f64::NAN),
        ("altitude_m", |s| s.altitude_m = -1.0),
        ("max_speed_mps", |s| s.max_speed_mps = 0.0),
        ("wavelength_m", |s| s.wavelength_m = 0.0),
        ("irs_spacing_m", |s| s.irs_spacing_m = 0.0),
        ("bandwidth_hz", |s| s.bandwidth_hz = f64::INFINITY),
        ("noise_dbm", |s| s.noise_dbm = f64::NAN),
        ("jammer_power_dbm", |s| s.jammer_power_dbm = f64::NAN),
        ("device_positions", |s| s.device_positions.clear()),
        ("device_positions[1].y", |s| {
            s.device_positions[1][1] = f64::NAN
        }),
        ("device_positions[2].z", |s| {
            s.device_positions[2][2] = 100.0
        }),
        ("jammer_position.z", |s| s.jammer_position[2] = 100.0),
        ("irs_position.z", |s| s.irs_position[2] = 100.0),
        ("device_positions[0]", |s| {
            s.device_positions[0] = s.irs_position
        }),
        ("jammer_position", |s| s.jammer_position = s.irs_position),
        ("propulsion.air_density", |s| s.propulsion.air_density = 0.0),
        ("propulsion.tip_speed_mps", |s| {
            s.propulsion.tip_speed_mps = -3.0
        }),
    ];
    for (field, mutate) in cases {
        let mut s = base.clone();
        mutate(&mut s);
        let (name, _) = invalid(&s);
        assert_eq!(name, field, "for a change of {field}");
        let message = s.validate().unwrap_err().to_string();
        assert!(message.contains("allowed"), "{message}");
    }
    // No IRS: spacing and IRS placement no longer matter.
    let mut s = base.without_irs();
    s.irs_spacing_m = 0.0;
    s.irs_position[2] = 100.0;
    s.validate().unwrap();
}
