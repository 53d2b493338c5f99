//! Presets, TOML round trips, overrides and every validation error.

use irs_uav::scenario::Jammer;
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
    assert_eq!(a.jammer_position, Some([250.0, 50.0, 0.0]));
    assert_eq!(b.jammer_position, Some([210.0, 100.0, 0.0]));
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
    assert_eq!(b.jammer_power_dbm, Some(35.0));
    assert_eq!(b.jammer_position, Some([1.0, 2.0, 0.0]));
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

/// `none` clears an optional key (continuous phases again), and only an optional one.
#[test]
fn the_value_none_clears_an_optional_key() {
    let a = Scenario::preset("paper-a").unwrap();
    let bits = a.with_overrides(&["irs_phase_bits=2"]).unwrap();
    assert_eq!(bits.irs_phase_bits, Some(2));
    let cleared = bits.with_overrides(&["irs_phase_bits=none"]).unwrap();
    assert_eq!(cleared, a);
    assert_eq!(a.with_overrides(&["irs_phase_bits=\"none\""]).unwrap(), a);
    match a.with_overrides(&["slot_s=none"]) {
        Err(Error::InvalidParameter { name, allowed, .. }) => {
            assert_eq!(name, "slot_s");
            assert!(allowed.contains("irs_phase_bits"), "{allowed}");
        }
        other => panic!("{other:?}"),
    }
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
        ("irs_elements_x", |s| {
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
        ("jammer_power_dbm", |s| s.jammer_power_dbm = Some(f64::NAN)),
        ("device_positions", |s| s.device_positions.clear()),
        ("device_positions[1].y", |s| {
            s.device_positions[1][1] = f64::NAN
        }),
        ("device_positions[2].z", |s| {
            s.device_positions[2][2] = 100.0
        }),
        ("jammer_position.z", |s| {
            s.jammer_position.as_mut().unwrap()[2] = 100.0
        }),
        ("irs_position.z", |s| s.irs_position[2] = 100.0),
        ("device_positions[0]", |s| {
            s.device_positions[0] = s.irs_position
        }),
        ("jammer_position", |s| {
            s.jammer_position = Some(s.irs_position)
        }),
        ("propulsion.air_density", |s| s.propulsion.air_density = 0.0),
        // Ranges that keep the f64 model finite, and relations between fields.
        ("noise_dbm", |s| s.noise_dbm = 1e308),
        ("noise_dbm", |s| s.noise_dbm = -251.0),
        ("ref_gain_db", |s| s.ref_gain_db = 800.0),
        ("wavelength_m", |s| s.wavelength_m = 1e-310),
        ("irs_spacing_m", |s| s.irs_spacing_m = 1e308),
        ("max_power_dbm", |s| s.max_power_dbm = 639.0),
        ("bandwidth_hz", |s| s.bandwidth_hz = 1e308),
        ("max_speed_mps", |s| s.max_speed_mps = 1e-300),
        ("start.x", |s| s.start[0] = 1e308),
        ("device_positions[3].x", |s| s.device_positions[3][0] = -2e6),
        ("propulsion.blade_profile_w", |s| {
            s.propulsion.blade_profile_w = 1e308
        }),
        ("avg_power_dbm", |s| s.avg_power_dbm = s.max_power_dbm + 0.1),
        ("device_positions", |s| {
            s.device_positions = vec![[200.0, 100.0, 0.0]; 1025]
        }),
        ("N * M (slots times IRS elements)", |s| {
            // N = 400, M = 2^24: 6.7e9 phase values
            s.slot_s = 0.05;
            s.irs_elements_x = 1 << 12;
            s.irs_elements_z = 1 << 12;
        }),
        (
            "(K + J) * M (devices and jammers times IRS elements)",
            |s| {
                s.slot_s = 20.0;
                s.irs_elements_x = 1 << 12;
                s.irs_elements_z = 1 << 12;
                s.device_positions = vec![[200.0, 100.0, 0.0]; 16];
            },
        ),
        // Jammers: one by the shorthand or several listed, never both, never none.
        ("jammers", |s| {
            s.jammers = vec![Jammer {
                position: [1.0, 2.0, 0.0],
                power_dbm: 20.0,
            }]
        }),
        ("jammer_power_dbm", |s| s.jammer_power_dbm = None),
        ("jammer_position", |s| s.jammer_position = None),
        ("jammer_position", |s| {
            s.jammer_position = None;
            s.jammer_power_dbm = None;
        }),
        ("jammers", |s| {
            let one = s.jammer_list()[0];
            s.set_jammers(vec![one; 5]);
        }),
        ("jammers[1].position.z", |s| {
            let mut two = vec![s.jammer_list()[0]; 2];
            two[1].position[2] = 100.0;
            s.set_jammers(two);
        }),
        ("jammers[0].position", |s| {
            let mut two = vec![s.jammer_list()[0]; 2];
            two[0].position = s.irs_position;
            s.set_jammers(two);
        }),
        ("jammers[1].power_dbm", |s| {
            let mut two = vec![s.jammer_list()[0]; 2];
            two[1].power_dbm = f64::NAN;
            s.set_jammers(two);
        }),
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
    // No IRS: its placement no longer matters ...
    let mut s = base.without_irs();
    s.irs_position[2] = 100.0;
    s.validate().unwrap();
    // ... but its fields are written to solution.json, so they keep their ranges (the fuzz
    // test found NaN accepted here, and a negative spacing was written out).
    for spacing in [0.0, -5.0, f64::NAN] {
        s.irs_spacing_m = spacing;
        assert_eq!(invalid(&s).0, "irs_spacing_m", "spacing {spacing}");
    }
}

/// `docs/scenario-fields.md` is the table that validation reads, word for word.
#[test]
fn field_reference_is_the_validation_table() {
    let generated = irs_uav::scenario::rules::fields_markdown();
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/scenario-fields.md");
    let doc = std::fs::read_to_string(path).unwrap();
    assert!(
        doc.contains(&generated),
        "docs/scenario-fields.md is stale: regenerate its table with \
         `irs-uav scenario --fields`"
    );
    // Every field of the scenario has a rule.
    let text = Scenario::preset("paper-a").unwrap().to_toml_string();
    let table: toml::Table = toml::from_str(&text).unwrap();
    for (key, value) in &table {
        let keys: Vec<String> = match value.as_table() {
            Some(sub) => sub.keys().map(|k| format!("{key}.{k}")).collect(),
            None => vec![key.clone()],
        };
        for k in keys {
            assert!(
                irs_uav::scenario::RULES.iter().any(|r| r.key == k)
                    || irs_uav::scenario::rules::CHOICES.iter().any(|c| c.key == k),
                "no rule for {k}"
            );
        }
    }
}

/// Each rule's bounds are accepted and a step past them is refused with the field named.
#[test]
fn every_rule_admits_its_bounds_and_refuses_beyond() {
    use irs_uav::scenario::rules::Field;
    let preset = Scenario::preset("paper-a").unwrap();
    // The list rules (`jammers[].…`) need a scenario that lists its jammers.
    let listed = preset.with_jammers(vec![
        Jammer {
            position: [250.0, 50.0, 0.0],
            power_dbm: 30.0,
        },
        Jammer {
            position: [150.0, 20.0, 0.0],
            power_dbm: 25.0,
        },
    ]);
    for rule in irs_uav::scenario::RULES {
        let listed_rule = matches!(rule.field, Field::ListPoints(_) | Field::ListNumbers(_));
        let base = if listed_rule { &listed } else { &preset };
        // The override that puts v into the rule's field (the first entry of a list); for
        // a point only x moves, so the altitude and distance relations still hold.
        let value = |v: f64| match rule.field {
            Field::Number(_) | Field::OptionalNumber(_) | Field::OptionalNumbers(_) => {
                format!("{}={v:e}", rule.key)
            }
            Field::Count(_) | Field::OptionalCount(_) => format!("{}={}", rule.key, v as i64),
            Field::Point(get) => {
                let p = get(base);
                format!("{}=[{v:e}, {:e}, {:e}]", rule.key, p[1], p[2])
            }
            Field::OptionalPoint(get) => {
                let p = get(base).unwrap();
                format!("{}=[{v:e}, {:e}, {:e}]", rule.key, p[1], p[2])
            }
            Field::Points(get) => {
                let p = get(base)[0];
                format!("{}=[[{v:e}, {:e}, {:e}]]", rule.key, p[1], p[2])
            }
            Field::ListPoints(_) | Field::ListNumbers(_) => {
                let mut jammers = base.jammers.clone();
                match rule.field {
                    Field::ListPoints(_) => jammers[0].position[0] = v,
                    _ => jammers[0].power_dbm = v,
                }
                let tables: Vec<String> = jammers
                    .iter()
                    .map(|j| {
                        let p = j.position;
                        format!(
                            "{{ position = [{:e}, {:e}, {:e}], power_dbm = {:e} }}",
                            p[0], p[1], p[2], j.power_dbm
                        )
                    })
                    .collect();
                format!("jammers=[{}]", tables.join(", "))
            }
        };
        let name = rule.key.replace("[]", "[0]");
        let integer = matches!(rule.field, Field::Count(_) | Field::OptionalCount(_));
        let beyond = if integer {
            [rule.min - 1.0, rule.max + 1.0]
        } else {
            [
                rule.min - 1e-3 * rule.min.abs().max(1.0),
                rule.max + 1e-3 * rule.max.abs().max(1.0),
            ]
        };
        for v in beyond {
            if integer && v < 0.0 {
                continue; // a negative count is a type error (tested elsewhere)
            }
            let err = base.with_overrides(&[value(v)]).unwrap_err();
            assert!(err.to_string().contains(&name), "{}={v}: {err}", rule.key);
        }
        for v in [rule.min, rule.max] {
            // At a bound the field itself is fine; another check may still refuse the
            // scenario (e.g. N too large), but never by naming this field's range.
            if let Err(e) = base.with_overrides(&[value(v)]) {
                assert!(
                    !e.to_string().contains(&rule.allowed()),
                    "{} at its bound {v}: {e}",
                    rule.key
                );
            }
        }
    }
}
