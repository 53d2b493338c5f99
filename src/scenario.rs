//! The scenario: every quantity of `shared/MODEL.md`, the paper's two presets, TOML in and
//! out, command-line overrides and validation.
//!
//! Units are in the field names; powers are given in dBm and gains in dB as in the paper,
//! and converted once by the accessors (`noise_w`, `ref_gain`, ...).

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Rotary-wing propulsion parameters (Zeng, Xu and Zhang 2019).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Propulsion {
    pub blade_profile_w: f64,
    pub induced_w: f64,
    pub tip_speed_mps: f64,
    pub induced_velocity_mps: f64,
    pub fuselage_drag_ratio: f64,
    pub air_density: f64,
    pub rotor_solidity: f64,
    pub rotor_disc_area_m2: f64,
}

impl Default for Propulsion {
    fn default() -> Self {
        Propulsion {
            blade_profile_w: 79.8563,
            induced_w: 88.6279,
            tip_speed_mps: 120.0,
            induced_velocity_mps: 4.03,
            fuselage_drag_ratio: 0.6,
            air_density: 1.225,
            rotor_solidity: 0.05,
            rotor_disc_area_m2: 0.503,
        }
    }
}

/// One problem instance. Field names are the keys of the TOML file and of
/// `solution.json`'s `scenario` object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    pub start: [f64; 3],
    pub end: [f64; 3],
    pub altitude_m: f64,
    pub max_speed_mps: f64,
    pub flight_time_s: f64,
    pub slot_s: f64,
    pub irs_position: [f64; 3],
    pub irs_elements_x: u32,
    pub irs_elements_z: u32,
    pub irs_spacing_m: f64,
    pub wavelength_m: f64,
    pub bandwidth_hz: f64,
    pub noise_dbm: f64,
    pub ref_gain_db: f64,
    pub device_positions: Vec<[f64; 3]>,
    pub avg_power_dbm: f64,
    pub max_power_dbm: f64,
    pub jammer_position: [f64; 3],
    pub jammer_power_dbm: f64,
    pub propulsion: Propulsion,
}

/// The paper's two jammer placements.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Setup {
    /// Setup (a): the jammer is remote from the devices.
    RemoteJammer,
    /// Setup (b): the jammer is among the devices, next to the IRS.
    LocalJammer,
}

/// Names accepted by [`Scenario::preset`].
pub const PRESETS: [&str; 2] = ["paper-a", "paper-b"];

/// Largest IRS the solver accepts (2^24 elements); beyond it the per-slot vectors no longer
/// fit a GPU binding and the f64 host copies reach gigabytes.
pub const MAX_ELEMENTS: usize = 1 << 24;
/// Largest number of slots the solver accepts.
pub const MAX_SLOTS: usize = 1_000_000;

pub fn dbm_to_w(dbm: f64) -> f64 {
    10f64.powf((dbm - 30.0) / 10.0)
}

pub fn db_to_linear(db: f64) -> f64 {
    10f64.powf(db / 10.0)
}

impl Scenario {
    /// The scenario of MODEL.md for one of the paper's setups.
    pub fn paper(setup: Setup) -> Scenario {
        let device_positions = (0..5)
            .map(|k| {
                let phi = 2.0 * std::f64::consts::PI * (k as f64 + 0.5) / 5.0;
                [200.0 + 10.0 * phi.cos(), 100.0 + 10.0 * phi.sin(), 0.0]
            })
            .collect();
        Scenario {
            start: [0.0, 0.0, 100.0],
            end: [400.0, 200.0, 100.0],
            altitude_m: 100.0,
            max_speed_mps: 60.0,
            flight_time_s: 20.0,
            slot_s: 0.5,
            irs_position: [205.0, 100.0, 3.0],
            irs_elements_x: 15,
            irs_elements_z: 10,
            irs_spacing_m: 0.1,
            wavelength_m: 0.2,
            bandwidth_hz: 1e6,
            noise_dbm: -80.0,
            ref_gain_db: -30.0,
            device_positions,
            avg_power_dbm: 20.0,
            max_power_dbm: 26.0,
            jammer_position: match setup {
                Setup::RemoteJammer => [250.0, 50.0, 0.0],
                Setup::LocalJammer => [210.0, 100.0, 0.0],
            },
            jammer_power_dbm: 30.0,
            propulsion: Propulsion::default(),
        }
    }

    /// A built-in preset by name (`paper-a`, `paper-b`).
    pub fn preset(name: &str) -> Result<Scenario> {
        match name {
            "paper-a" => Ok(Scenario::paper(Setup::RemoteJammer)),
            "paper-b" => Ok(Scenario::paper(Setup::LocalJammer)),
            _ => Err(Error::UnknownPreset {
                name: name.to_string(),
                known: PRESETS.join(", "),
            }),
        }
    }

    /// Parses and validates a scenario from TOML text.
    pub fn from_toml_str(text: &str) -> Result<Scenario> {
        let scenario: Scenario = toml::from_str(text).map_err(|e| Error::Parse(e.to_string()))?;
        scenario.validate()?;
        Ok(scenario)
    }

    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a scenario always serializes to TOML")
    }

    /// Applies `key=value` overrides, where the key is a field name (dotted for
    /// `propulsion.*`) and the value is TOML (`20`, `[250, 50, 0]`). Validates the result.
    pub fn with_overrides<S: AsRef<str>>(&self, overrides: &[S]) -> Result<Scenario> {
        let mut table = toml::Table::try_from(self).map_err(|e| Error::Parse(e.to_string()))?;
        for item in overrides {
            let item = item.as_ref();
            let (key, value) = item.split_once('=').ok_or_else(|| {
                Error::Parse(format!("override `{item}` is not of the form key=value"))
            })?;
            let key = key.trim();
            let value: toml::Value =
                toml::from_str::<toml::Table>(&format!("v = {}", value.trim()))
                    .map_err(|e| Error::Parse(format!("value of `{key}`: {e}")))?
                    .remove("v")
                    .expect("the parsed table holds v");
            let mut slot: &mut toml::Table = &mut table;
            let mut parts = key.split('.').peekable();
            while let Some(part) = parts.next() {
                if parts.peek().is_none() {
                    if !slot.contains_key(part) {
                        return Err(Error::Parse(format!("unknown scenario key `{key}`")));
                    }
                    slot.insert(part.to_string(), value.clone());
                } else {
                    slot = slot
                        .get_mut(part)
                        .and_then(toml::Value::as_table_mut)
                        .ok_or_else(|| Error::Parse(format!("unknown scenario key `{key}`")))?;
                }
            }
        }
        let scenario: Scenario = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| Error::Parse(e.to_string()))?;
        scenario.validate()?;
        Ok(scenario)
    }

    /// Number of slots N = T / Δt (validated to be an integer).
    pub fn slots(&self) -> usize {
        (self.flight_time_s / self.slot_s).round() as usize
    }

    /// Number of IRS elements M = M_x · M_z (0: no IRS).
    pub fn elements(&self) -> usize {
        self.irs_elements_x as usize * self.irs_elements_z as usize
    }

    pub fn devices(&self) -> usize {
        self.device_positions.len()
    }

    pub fn noise_w(&self) -> f64 {
        dbm_to_w(self.noise_dbm)
    }

    pub fn ref_gain(&self) -> f64 {
        db_to_linear(self.ref_gain_db)
    }

    pub fn avg_power_w(&self) -> f64 {
        dbm_to_w(self.avg_power_dbm)
    }

    pub fn max_power_w(&self) -> f64 {
        dbm_to_w(self.max_power_dbm)
    }

    pub fn jammer_power_w(&self) -> f64 {
        dbm_to_w(self.jammer_power_dbm)
    }

    /// Longest distance the UAV may fly in one slot.
    pub fn max_step_m(&self) -> f64 {
        self.max_speed_mps * self.slot_s
    }

    /// The same scenario without an IRS (the paper's "w/o IRS" benchmark).
    pub fn without_irs(&self) -> Scenario {
        Scenario {
            irs_elements_x: 0,
            irs_elements_z: 0,
            ..self.clone()
        }
    }

    /// Checks every field; the error names the field, its value and the allowed range.
    pub fn validate(&self) -> Result<()> {
        let finite = |name: &str, v: f64| -> Result<()> {
            if v.is_finite() {
                Ok(())
            } else {
                Err(Error::invalid(name, v, "a finite number"))
            }
        };
        let positive = |name: &str, v: f64| -> Result<()> {
            finite(name, v)?;
            if v > 0.0 {
                Ok(())
            } else {
                Err(Error::invalid(name, v, "> 0"))
            }
        };
        let point = |name: &str, p: &[f64; 3]| -> Result<()> {
            for (axis, v) in ["x", "y", "z"].iter().zip(p) {
                finite(&format!("{name}.{axis}"), *v)?;
            }
            Ok(())
        };
        point("start", &self.start)?;
        point("end", &self.end)?;
        point("irs_position", &self.irs_position)?;
        point("jammer_position", &self.jammer_position)?;
        for (k, p) in self.device_positions.iter().enumerate() {
            point(&format!("device_positions[{k}]"), p)?;
        }
        positive("altitude_m", self.altitude_m)?;
        positive("max_speed_mps", self.max_speed_mps)?;
        positive("flight_time_s", self.flight_time_s)?;
        positive("slot_s", self.slot_s)?;
        positive("wavelength_m", self.wavelength_m)?;
        positive("bandwidth_hz", self.bandwidth_hz)?;
        finite("noise_dbm", self.noise_dbm)?;
        finite("ref_gain_db", self.ref_gain_db)?;
        finite("avg_power_dbm", self.avg_power_dbm)?;
        finite("max_power_dbm", self.max_power_dbm)?;
        finite("jammer_power_dbm", self.jammer_power_dbm)?;
        let p = &self.propulsion;
        positive("propulsion.blade_profile_w", p.blade_profile_w)?;
        positive("propulsion.induced_w", p.induced_w)?;
        positive("propulsion.tip_speed_mps", p.tip_speed_mps)?;
        positive("propulsion.induced_velocity_mps", p.induced_velocity_mps)?;
        positive("propulsion.fuselage_drag_ratio", p.fuselage_drag_ratio)?;
        positive("propulsion.air_density", p.air_density)?;
        positive("propulsion.rotor_solidity", p.rotor_solidity)?;
        positive("propulsion.rotor_disc_area_m2", p.rotor_disc_area_m2)?;

        let ratio = self.flight_time_s / self.slot_s;
        let slots = ratio.round();
        if (ratio - slots).abs() > 1e-9 * ratio.max(1.0) || slots < 1.0 {
            return Err(Error::invalid(
                "flight_time_s / slot_s",
                ratio,
                "a whole number of slots N >= 1",
            ));
        }
        if slots > MAX_SLOTS as f64 {
            return Err(Error::invalid(
                "flight_time_s / slot_s",
                slots,
                format!("N <= {MAX_SLOTS}"),
            ));
        }
        match (self.irs_elements_x as usize).checked_mul(self.irs_elements_z as usize) {
            Some(m) if m <= MAX_ELEMENTS => {}
            _ => {
                return Err(Error::invalid(
                    "irs_elements_x * irs_elements_z",
                    format!("{} * {}", self.irs_elements_x, self.irs_elements_z),
                    format!("M <= {MAX_ELEMENTS} (2^24)"),
                ));
            }
        }
        if self.elements() > 0 {
            positive("irs_spacing_m", self.irs_spacing_m)?;
        }
        if self.device_positions.is_empty() {
            return Err(Error::invalid(
                "device_positions",
                "[]",
                "at least one device",
            ));
        }
        for (name, p) in [("start", &self.start), ("end", &self.end)] {
            if (p[2] - self.altitude_m).abs() > 1e-9 * self.altitude_m.max(1.0) {
                return Err(Error::invalid(
                    format!("{name}.z"),
                    p[2],
                    format!(
                        "= altitude_m ({}), the UAV flies at a fixed height",
                        self.altitude_m
                    ),
                ));
            }
        }
        let reach = slots * self.max_step_m();
        let span = distance(&self.start, &self.end);
        if span > reach * (1.0 + 1e-12) {
            return Err(Error::invalid(
                "end",
                format!("{:?} ({span:.3} m from start)", self.end),
                format!(
                    "within N * max_speed_mps * slot_s = {reach:.3} m of start {:?}",
                    self.start
                ),
            ));
        }
        // Every distance of the model must stay positive: the UAV can be anywhere at its
        // altitude, so the ground nodes and the IRS must not sit at that height, and the
        // devices and the jammer must not sit on the IRS.
        let off_flight_plane = |name: &str, p: &[f64; 3]| -> Result<()> {
            if (p[2] - self.altitude_m).abs() < 1e-6 {
                Err(Error::invalid(
                    format!("{name}.z"),
                    p[2],
                    format!(
                        "!= altitude_m ({}): the UAV could reach this point, a zero distance",
                        self.altitude_m
                    ),
                ))
            } else {
                Ok(())
            }
        };
        off_flight_plane("jammer_position", &self.jammer_position)?;
        for (k, p) in self.device_positions.iter().enumerate() {
            off_flight_plane(&format!("device_positions[{k}]"), p)?;
        }
        if self.elements() > 0 {
            off_flight_plane("irs_position", &self.irs_position)?;
            let mut near_irs = vec![("jammer_position".to_string(), self.jammer_position)];
            near_irs.extend(
                self.device_positions
                    .iter()
                    .enumerate()
                    .map(|(k, p)| (format!("device_positions[{k}]"), *p)),
            );
            for (name, p) in near_irs {
                if distance(&p, &self.irs_position) < 1e-6 {
                    return Err(Error::invalid(
                        name,
                        format!("{p:?}"),
                        format!(
                            "a point away from irs_position {:?} (a zero distance)",
                            self.irs_position
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

pub fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}
