//! What a valid scenario is: one table of per-field ranges ([`RULES`]) that drives the
//! validation, its error messages and the field reference (`irs-uav scenario --fields`,
//! `docs/scenario-fields.md`), followed by the checks that relate several fields.
//!
//! The ranges are physical (a UAV, radio links, a rotor) and wide, but chosen so that every
//! quantity of the f64 model stays finite: distances are at least 1e-6 m (no node at the
//! flight height or on the IRS) and at most 4e6 m, so with ρ ≤ 30 dB, p ≤ 100 dBm,
//! σ² ≥ −250 dBm and M ≤ 2^24 every gain is below 1e45 and every SINR below 1e80; energies
//! stay below 1e22 J and throughputs below 1e27 bits. The sizes (N, M, K and their products)
//! are capped so that a solve's arrays fit in memory instead of aborting an allocation.

use super::Scenario;
use crate::error::{Error, Result};
use crate::geometry::distance;

/// Largest IRS the solver accepts (2^24 elements); beyond it the per-slot vectors no longer
/// fit a GPU binding and the f64 host copies reach gigabytes.
pub const MAX_ELEMENTS: usize = 1 << 24;
/// Largest number of slots the solver accepts.
pub const MAX_SLOTS: usize = 1_000_000;
/// Largest number of devices the solver accepts.
pub const MAX_DEVICES: usize = 1024;
/// Most IRS phases a design may hold (N·M): 2^32 values are 32 GiB per copy in f64. What a
/// machine can hold is checked when a solve starts (the solver's memory estimate), against
/// the memory it has.
pub const MAX_PHASE_VALUES: usize = 1 << 32;
/// Most jammers a scenario may have (the GPU kernels hold one lane per jammer in a vec4).
pub const MAX_JAMMERS: usize = 4;
/// Most training draws of a robust objective: each draw holds its own jammer–IRS responses
/// and is scored in every block.
pub const MAX_ROBUST_SAMPLES: usize = 4096;
/// Most source–IRS response entries ((K + J)·M complex numbers, 16 bytes each: 4 GiB).
pub const MAX_RESPONSE_VALUES: usize = 1 << 28;

/// Where a rule reads its field.
#[derive(Clone, Copy)]
pub enum Field {
    /// One number.
    Number(fn(&Scenario) -> f64),
    /// A point: each coordinate obeys the range (names `key.x`, `key.y`, `key.z`).
    Point(fn(&Scenario) -> [f64; 3]),
    /// A list of points (names `key[i].x`, ...).
    Points(fn(&Scenario) -> Vec<[f64; 3]>),
    /// A count (an integer field).
    Count(fn(&Scenario) -> u32),
    /// An integer field that may be absent (checked only when present).
    OptionalCount(fn(&Scenario) -> Option<u32>),
    /// Numbers that may be absent, one value or a list (names `key[i]` in a list).
    OptionalNumbers(fn(&Scenario) -> Option<Vec<f64>>),
    /// A point that may be absent (checked only when present).
    OptionalPoint(fn(&Scenario) -> Option<[f64; 3]>),
    /// A number that may be absent (checked only when present).
    OptionalNumber(fn(&Scenario) -> Option<f64>),
    /// One point per entry of a list of tables (the key's `[]` becomes `[i]` in names).
    ListPoints(fn(&Scenario) -> Vec<[f64; 3]>),
    /// One number per entry of a list of tables (names as [`Field::ListPoints`]).
    ListNumbers(fn(&Scenario) -> Vec<f64>),
}

/// The range of one scenario field.
#[derive(Clone, Copy)]
pub struct Rule {
    /// The TOML key (dotted for `propulsion.*`), also the `--set` key.
    pub key: &'static str,
    /// The unit, as written in the reference ("" for a pure number).
    pub unit: &'static str,
    /// Smallest allowed value (inclusive).
    pub min: f64,
    /// Largest allowed value (inclusive).
    pub max: f64,
    /// What the field means, for the reference.
    pub doc: &'static str,
    /// How to read the field.
    pub field: Field,
}

/// Coordinates are within 1 000 km of the origin.
const COORDINATE_M: f64 = 1e6;

macro_rules! rule {
    ($key:literal, $unit:literal, $min:expr, $max:expr, $doc:literal, $field:expr) => {
        Rule {
            key: $key,
            unit: $unit,
            min: $min,
            max: $max,
            doc: $doc,
            field: $field,
        }
    };
}

/// Every field's range, in the order of the scenario file.
pub const RULES: &[Rule] = &[
    rule!(
        "start",
        "m",
        -COORDINATE_M,
        COORDINATE_M,
        "UAV start point q_0 (x, y, z); z must equal altitude_m",
        Field::Point(|s| s.start)
    ),
    rule!(
        "end",
        "m",
        -COORDINATE_M,
        COORDINATE_M,
        "UAV end point q_N; z must equal altitude_m",
        Field::Point(|s| s.end)
    ),
    rule!(
        "altitude_m",
        "m",
        0.1,
        1e5,
        "fixed flight height H",
        Field::Number(|s| s.altitude_m)
    ),
    rule!(
        "max_speed_mps",
        "m/s",
        0.01,
        1e3,
        "speed limit V_max",
        Field::Number(|s| s.max_speed_mps)
    ),
    rule!(
        "flight_time_s",
        "s",
        1e-3,
        1e7,
        "mission time T; T / slot_s must be a whole number N",
        Field::Number(|s| s.flight_time_s)
    ),
    rule!(
        "slot_s",
        "s",
        1e-6,
        1e4,
        "slot length Δt",
        Field::Number(|s| s.slot_s)
    ),
    rule!(
        "irs_position",
        "m",
        -COORDINATE_M,
        COORDINATE_M,
        "IRS reference element (x, y, z)",
        Field::Point(|s| s.irs_position)
    ),
    rule!(
        "irs_elements_x",
        "",
        0.0,
        MAX_ELEMENTS as f64,
        "IRS elements along x, M_x (0: no IRS)",
        Field::Count(|s| s.irs_elements_x)
    ),
    rule!(
        "irs_elements_z",
        "",
        0.0,
        MAX_ELEMENTS as f64,
        "IRS elements along z, M_z (0: no IRS)",
        Field::Count(|s| s.irs_elements_z)
    ),
    rule!(
        "irs_phase_bits",
        "",
        1.0,
        8.0,
        "phase-shifter resolution b: phases on the grid 2π l / 2^b (absent: continuous)",
        Field::OptionalCount(|s| s.irs_phase_bits)
    ),
    rule!(
        "irs_amplitude_min",
        "",
        0.0,
        1.0,
        "β_min of the practical model, the smallest amplitude (absent: 0.2; with irs_amplitude = \"practical\")",
        Field::OptionalNumber(|s| s.irs_amplitude_min)
    ),
    rule!(
        "irs_amplitude_phase_rad",
        "rad",
        -10.0,
        10.0,
        "φ of the practical model, where the amplitude dips (absent: 0.43π; with irs_amplitude = \"practical\")",
        Field::OptionalNumber(|s| s.irs_amplitude_phase_rad)
    ),
    rule!(
        "irs_amplitude_steepness",
        "",
        0.0,
        100.0,
        "α of the practical model, the steepness of the dip (absent: 1.6; with irs_amplitude = \"practical\")",
        Field::OptionalNumber(|s| s.irs_amplitude_steepness)
    ),
    rule!(
        "irs_gain_max_db",
        "dB",
        0.0,
        40.0,
        "an active element's largest power gain a_max² (absent: 10; with irs_mode = \"active\")",
        Field::OptionalNumber(|s| s.irs_gain_max_db)
    ),
    rule!(
        "irs_noise_dbm",
        "dBm",
        -300.0,
        30.0,
        "an active element's thermal noise σ_v² (absent: −70; with irs_mode = \"active\")",
        Field::OptionalNumber(|s| s.irs_noise_dbm)
    ),
    rule!(
        "irs_power_budget_dbm",
        "dBm",
        -100.0,
        100.0,
        "the active array's output-power budget P_A in every slot (absent: 10; with irs_mode = \"active\")",
        Field::OptionalNumber(|s| s.irs_power_budget_dbm)
    ),
    rule!(
        "irs_element_power_w",
        "W",
        0.0,
        1.0,
        "an active element's circuit power P_e (absent: 4.16e-4; with irs_mode = \"active\")",
        Field::OptionalNumber(|s| s.irs_element_power_w)
    ),
    rule!(
        "irs_amplifier_efficiency",
        "",
        1e-3,
        1e12,
        "the active array's amplifier efficiency η_A, output over drawn power (absent: 1/1.1; with irs_mode = \"active\")",
        Field::OptionalNumber(|s| s.irs_amplifier_efficiency)
    ),
    rule!(
        "irs_spacing_m",
        "m",
        1e-6,
        100.0,
        "element spacing d (checked with or without an IRS: it is written to every solution)",
        Field::Number(|s| s.irs_spacing_m)
    ),
    rule!(
        "wavelength_m",
        "m",
        1e-5,
        1e4,
        "carrier wavelength λ",
        Field::Number(|s| s.wavelength_m)
    ),
    rule!(
        "bandwidth_hz",
        "Hz",
        1.0,
        1e13,
        "bandwidth B",
        Field::Number(|s| s.bandwidth_hz)
    ),
    rule!(
        "noise_dbm",
        "dBm",
        -250.0,
        100.0,
        "noise power σ²",
        Field::Number(|s| s.noise_dbm)
    ),
    rule!(
        "ref_gain_db",
        "dB",
        -200.0,
        30.0,
        "channel power gain ρ at 1 m (free space: (λ/4π)², −122 dB at λ = 10 µm)",
        Field::Number(|s| s.ref_gain_db)
    ),
    rule!(
        "device_positions",
        "m",
        -COORDINATE_M,
        COORDINATE_M,
        "ground devices (x, y, z), 1 to 1024 of them",
        Field::Points(|s| s.device_positions.clone())
    ),
    rule!(
        "avg_power_dbm",
        "dBm",
        -100.0,
        100.0,
        "average power budget p̄ of each device (at most max_power_dbm)",
        Field::Number(|s| s.avg_power_dbm)
    ),
    rule!(
        "max_power_dbm",
        "dBm",
        -100.0,
        100.0,
        "peak power p_max of a device in a slot",
        Field::Number(|s| s.max_power_dbm)
    ),
    rule!(
        "jammer_position",
        "m",
        -COORDINATE_M,
        COORDINATE_M,
        "the one jammer (x, y, z), with jammer_power_dbm (absent with [[jammers]])",
        Field::OptionalPoint(|s| s.jammer_position)
    ),
    rule!(
        "jammer_power_dbm",
        "dBm",
        -200.0,
        100.0,
        "the one jammer's power p_J (absent with [[jammers]])",
        Field::OptionalNumber(|s| s.jammer_power_dbm)
    ),
    rule!(
        "jammers[].position",
        "m",
        -COORDINATE_M,
        COORDINATE_M,
        "several jammers: `[[jammers]]` tables, each with position (x, y, z) and power_dbm",
        Field::ListPoints(|s| s.jammers.iter().map(|j| j.position).collect())
    ),
    rule!(
        "jammers[].power_dbm",
        "dBm",
        -200.0,
        100.0,
        "power p_J of each of several jammers",
        Field::ListNumbers(|s| s.jammers.iter().map(|j| j.power_dbm).collect())
    ),
    rule!(
        "min_throughput_bits",
        "bit",
        0.0,
        1e27,
        "bits each device must deliver over the flight: one value for all, or one per device (absent: none)",
        Field::OptionalNumbers(|s| match &s.min_throughput_bits {
            None => None,
            Some(super::Demand::Each(d)) => Some(vec![*d]),
            Some(super::Demand::PerDevice(d)) => Some(d.clone()),
        })
    ),
    rule!(
        "jammer_position_error_m",
        "m",
        0.0,
        1e4,
        "radius R of the horizontal disc around each jammer's position where it truly is, uniformly (absent: exact; read by a robust objective)",
        Field::OptionalNumber(|s| s.jammer_position_error_m)
    ),
    rule!(
        "robust_samples",
        "",
        1.0,
        MAX_ROBUST_SAMPLES as f64,
        "training draws S of the jammer positions for a robust objective (absent: 64)",
        Field::OptionalCount(|s| s.robust_samples)
    ),
    rule!(
        "robust_seed",
        "",
        0.0,
        u32::MAX as f64,
        "seed of the robust objective's training draws (absent: 1)",
        Field::OptionalCount(|s| s.robust_seed)
    ),
    rule!(
        "propulsion.blade_profile_w",
        "W",
        1e-3,
        1e7,
        "blade profile power P_0",
        Field::Number(|s| s.propulsion.blade_profile_w)
    ),
    rule!(
        "propulsion.induced_w",
        "W",
        1e-3,
        1e7,
        "induced power in hover P_i",
        Field::Number(|s| s.propulsion.induced_w)
    ),
    rule!(
        "propulsion.tip_speed_mps",
        "m/s",
        1.0,
        1e4,
        "rotor blade tip speed U_tip",
        Field::Number(|s| s.propulsion.tip_speed_mps)
    ),
    rule!(
        "propulsion.induced_velocity_mps",
        "m/s",
        0.5,
        100.0,
        "mean rotor induced velocity in hover v_0",
        Field::Number(|s| s.propulsion.induced_velocity_mps)
    ),
    rule!(
        "propulsion.fuselage_drag_ratio",
        "",
        1e-6,
        100.0,
        "fuselage drag ratio d_0",
        Field::Number(|s| s.propulsion.fuselage_drag_ratio)
    ),
    rule!(
        "propulsion.air_density",
        "kg/m³",
        1e-6,
        100.0,
        "air density ρ_air",
        Field::Number(|s| s.propulsion.air_density)
    ),
    rule!(
        "propulsion.rotor_solidity",
        "",
        1e-6,
        10.0,
        "rotor solidity s",
        Field::Number(|s| s.propulsion.rotor_solidity)
    ),
    rule!(
        "propulsion.rotor_disc_area_m2",
        "m²",
        1e-6,
        1e4,
        "rotor disc area A",
        Field::Number(|s| s.propulsion.rotor_disc_area_m2)
    ),
];

/// `1e-6`, `0.1`, `100`, `1000000`, `1e308`: a number as the reference and the messages
/// write it (plain where that is short, exponent form otherwise).
pub fn compact(v: f64) -> String {
    let whole = v.fract() == 0.0 && v.abs() < 1e9;
    if v == 0.0 || whole || (1e-3..=1e6).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

impl Rule {
    /// The allowed range in words, e.g. `0.1 ≤ x ≤ 1e5 m`.
    pub fn allowed(&self) -> String {
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        let what = match self.field {
            Field::Point(_) | Field::Points(_) | Field::ListPoints(_) => "each coordinate",
            Field::OptionalPoint(_) => "absent, or each coordinate",
            Field::OptionalNumber(_) => "absent, or a number",
            Field::ListNumbers(_) => "each a number",
            Field::Count(_) => "an integer",
            Field::OptionalCount(_) => "absent, or an integer",
            Field::OptionalNumbers(_) => "absent, a number, or one number per device, each",
            Field::Number(_) => "a number",
        };
        format!(
            "{what} in [{}, {}]{unit}",
            compact(self.min),
            compact(self.max)
        )
    }

    fn check_number(&self, name: &str, v: f64) -> Result<()> {
        if v.is_finite() && v >= self.min && v <= self.max {
            Ok(())
        } else {
            Err(Error::invalid(name, compact(v), self.allowed()))
        }
    }

    fn check_point(&self, name: &str, p: &[f64; 3]) -> Result<()> {
        for (axis, v) in ["x", "y", "z"].iter().zip(p) {
            self.check_number(&format!("{name}.{axis}"), *v)?;
        }
        Ok(())
    }

    /// Checks this rule's field of `s`; the error names the field (and coordinate).
    pub fn check(&self, s: &Scenario) -> Result<()> {
        match self.field {
            Field::Number(get) => self.check_number(self.key, get(s)),
            Field::Count(get) => self.check_number(self.key, get(s) as f64),
            Field::OptionalCount(get) => match get(s) {
                Some(v) => self.check_number(self.key, v as f64),
                None => Ok(()),
            },
            Field::OptionalNumbers(get) => get(s)
                .unwrap_or_default()
                .iter()
                .enumerate()
                .try_for_each(|(i, &v)| self.check_number(&format!("{}[{i}]", self.key), v)),
            Field::Point(get) => self.check_point(self.key, &get(s)),
            Field::OptionalPoint(get) => match get(s) {
                Some(p) => self.check_point(self.key, &p),
                None => Ok(()),
            },
            Field::OptionalNumber(get) => match get(s) {
                Some(v) => self.check_number(self.key, v),
                None => Ok(()),
            },
            Field::ListPoints(get) => get(s).iter().enumerate().try_for_each(|(i, p)| {
                self.check_point(&self.key.replace("[]", &format!("[{i}]")), p)
            }),
            Field::ListNumbers(get) => get(s).iter().enumerate().try_for_each(|(i, &v)| {
                self.check_number(&self.key.replace("[]", &format!("[{i}]")), v)
            }),
            Field::Points(get) => get(s)
                .iter()
                .enumerate()
                .try_for_each(|(i, p)| self.check_point(&format!("{}[{i}]", self.key), p)),
        }
    }
}

/// A scenario field that takes one of a few names (checked when the TOML is read).
#[derive(Clone, Copy)]
pub struct Choice {
    /// The TOML key, also the `--set` key.
    pub key: &'static str,
    /// The accepted values, the default first.
    pub values: &'static [&'static str],
    /// What the field means, for the reference.
    pub doc: &'static str,
}

/// Every field that is a choice of names, in the order of the scenario file.
pub const CHOICES: &[Choice] = &[
    Choice {
        key: "irs_channel",
        values: &["far-field", "near-field"],
        doc: "IRS links: the paper's plane wave (far-field, the default) or each element's \
              exact distance to the node (near-field)",
    },
    Choice {
        key: "irs_amplitude",
        values: &["ideal", "practical"],
        doc: "reflection amplitude of an element: 1 at every phase (ideal, the default) or \
              β(θ) = (1 − β_min)((sin(θ − φ) + 1)/2)^α + β_min (practical)",
    },
    Choice {
        key: "irs_mode",
        values: &["passive", "active"],
        doc: "what an element does: reflect (passive, the default) or amplify, with its own \
              noise and the array's output-power budget (active)",
    },
    Choice {
        key: "robust_objective",
        values: &["nominal", "mean", "worst"],
        doc: "what a solve maximizes: the EE at the nominal jammer positions (the default), \
              its mean or its smallest value over robust_samples draws of the jammers within \
              jammer_position_error_m",
    },
];

/// The field reference as a Markdown table (`irs-uav scenario --fields`).
pub fn fields_markdown() -> String {
    let mut out = String::from("| key | unit | allowed | meaning |\n|---|---|---|---|\n");
    for c in CHOICES {
        let values: Vec<String> = c.values.iter().map(|v| format!("`\"{v}\"`")).collect();
        out.push_str(&format!(
            "| `{}` | – | {} | {} |\n",
            c.key,
            values.join(" or "),
            c.doc
        ));
    }
    for r in RULES {
        let allowed = match r.unit {
            "" => r.allowed(),
            unit => r.allowed().replace(&format!(" {unit}"), ""),
        };
        out.push_str(&format!(
            "| `{}` | {} | {} | {} |\n",
            r.key,
            if r.unit.is_empty() { "–" } else { r.unit },
            allowed,
            r.doc
        ));
    }
    out.push_str(&format!(
        "\nAlso: N = flight_time_s / slot_s is a whole number in [1, {MAX_SLOTS}]; \
         M = irs_elements_x · irs_elements_z ≤ 2^24; K = devices in [1, {MAX_DEVICES}]; \
         J = jammers in [1, {MAX_JAMMERS}]; N·M ≤ 2^32 phase values and (K + J)·M ≤ 2^28 response entries; \
         avg_power_dbm ≤ max_power_dbm; start and end within N · max_speed_mps · slot_s \
         of each other; no device, jammer or IRS at the flight height, and no device or \
         jammer on the IRS (every distance of the model stays positive); with \
         `irs_channel = \"far-field\"`, every device and jammer at least one wavelength \
         from irs_position (closer is the array's near zone: use the near-field model); \
         with `irs_channel = \"near-field\"`, no node on the array's rectangle and the \
         array clear of the flight height.\n"
    ));
    out
}

impl Scenario {
    /// Checks every field against its range in [`RULES`], then the sizes and the relations
    /// between fields; the error names the field, its value and what is allowed.
    pub fn validate(&self) -> Result<()> {
        validate(self)
    }
}

/// Every check of a scenario, in order: field ranges, sizes, then relations.
pub fn validate(s: &Scenario) -> Result<()> {
    check_jammers(s)?;
    check_amplitude(s)?;
    check_active(s)?;
    for rule in RULES {
        rule.check(s)?;
    }
    check_sizes(s)?;
    check_demands(s)?;
    check_powers(s)?;
    check_flight(s)?;
    check_distances(s)
}

fn check_sizes(s: &Scenario) -> Result<()> {
    let ratio = s.flight_time_s / s.slot_s;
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
    let m = match (s.irs_elements_x as usize).checked_mul(s.irs_elements_z as usize) {
        Some(m) if m <= MAX_ELEMENTS => m,
        _ => {
            return Err(Error::invalid(
                "irs_elements_x * irs_elements_z",
                format!("{} * {}", s.irs_elements_x, s.irs_elements_z),
                format!("M <= {MAX_ELEMENTS} (2^24)"),
            ));
        }
    };
    let k = s.device_positions.len();
    if !(1..=MAX_DEVICES).contains(&k) {
        return Err(Error::invalid(
            "device_positions",
            format!("{k} devices"),
            format!("1 to {MAX_DEVICES} devices"),
        ));
    }
    let n = slots as usize;
    if n.saturating_mul(m) > MAX_PHASE_VALUES {
        return Err(Error::invalid(
            "N * M (slots times IRS elements)",
            format!("{n} * {m}"),
            format!("<= 2^32 = {MAX_PHASE_VALUES} phase values"),
        ));
    }
    let sources = k + s.jammer_list().len();
    if sources.saturating_mul(m) > MAX_RESPONSE_VALUES {
        return Err(Error::invalid(
            "(K + J) * M (devices and jammers times IRS elements)",
            format!("{sources} * {m}"),
            format!("<= 2^28 = {MAX_RESPONSE_VALUES} response entries"),
        ));
    }
    Ok(())
}

/// One jammer by the shorthand (`jammer_position` with `jammer_power_dbm`) or 1 to
/// [`MAX_JAMMERS`] in `[[jammers]]`, not both.
fn check_jammers(s: &Scenario) -> Result<()> {
    let shorthand = (s.jammer_position, s.jammer_power_dbm);
    let both = "one jammer as jammer_position and jammer_power_dbm, or several as [[jammers]] \
                tables (position, power_dbm), not both";
    match shorthand {
        (Some(_), _) | (_, Some(_)) if !s.jammers.is_empty() => Err(Error::invalid(
            "jammers",
            format!("{} tables", s.jammers.len()),
            both,
        )),
        (Some(_), None) => Err(Error::invalid(
            "jammer_power_dbm",
            "absent",
            "a power in dBm, to go with jammer_position",
        )),
        (None, Some(_)) => Err(Error::invalid(
            "jammer_position",
            "absent",
            "a point (x, y, z) in m, to go with jammer_power_dbm",
        )),
        (None, None) if s.jammers.is_empty() => Err(Error::invalid(
            "jammer_position",
            "absent (and no [[jammers]])",
            "at least one jammer: jammer_position and jammer_power_dbm, or [[jammers]]",
        )),
        _ if s.jammers.len() > MAX_JAMMERS => Err(Error::invalid(
            "jammers",
            format!("{} tables", s.jammers.len()),
            format!("1 to {MAX_JAMMERS} jammers"),
        )),
        _ => Ok(()),
    }
}

/// The practical model's parameters only with `irs_amplitude = "practical"`: under the ideal
/// model they would be silently ignored.
fn check_amplitude(s: &Scenario) -> Result<()> {
    if s.irs_amplitude == super::IrsAmplitude::Practical {
        return Ok(());
    }
    let given = [
        ("irs_amplitude_min", s.irs_amplitude_min),
        ("irs_amplitude_phase_rad", s.irs_amplitude_phase_rad),
        ("irs_amplitude_steepness", s.irs_amplitude_steepness),
    ];
    refuse_given(
        &given,
        "absent with irs_amplitude = \"ideal\" (set irs_amplitude = \"practical\" to use it)",
    )
}

/// The first of `given` (key, value) that is present, refused as `allowed` says: a mode's
/// parameters outside that mode.
fn refuse_given(given: &[(&str, Option<f64>)], allowed: &str) -> Result<()> {
    match given.iter().find_map(|(key, v)| v.map(|v| (*key, v))) {
        Some((key, value)) => Err(Error::invalid(key, value, allowed)),
        None => Ok(()),
    }
}

/// The active keys only with `irs_mode = "active"`, and an active IRS only where its model
/// applies: with elements, ideal amplitudes (the practical law is a passive element's),
/// continuous phases and the nominal objective (neither composes with the active update
/// yet).
fn check_active(s: &Scenario) -> Result<()> {
    let given = [
        ("irs_gain_max_db", s.irs_gain_max_db),
        ("irs_noise_dbm", s.irs_noise_dbm),
        ("irs_power_budget_dbm", s.irs_power_budget_dbm),
        ("irs_element_power_w", s.irs_element_power_w),
        ("irs_amplifier_efficiency", s.irs_amplifier_efficiency),
    ];
    if s.irs_mode.is_passive() {
        return refuse_given(
            &given,
            "absent with irs_mode = \"passive\" (set irs_mode = \"active\" to use it)",
        );
    }
    let refuse = |key: &str, value: String, why: &str| Err(Error::invalid(key, value, why));
    if s.irs_amplitude == super::IrsAmplitude::Practical {
        return refuse(
            "irs_amplitude",
            "\"practical\"".into(),
            "\"ideal\" with irs_mode = \"active\": the practical law ties a passive element's \
             amplitude to its phase, and an active element sets both",
        );
    }
    if let Some(b) = s.irs_phase_bits {
        return refuse(
            "irs_phase_bits",
            b.to_string(),
            "absent with irs_mode = \"active\": b-bit phases with amplifying elements are not \
             modelled yet",
        );
    }
    if !s.robust_objective.is_nominal() {
        return refuse(
            "robust_objective",
            format!("\"{}\"", s.robust_objective),
            "\"nominal\" with irs_mode = \"active\": the robust blocks do not model \
             amplifying elements yet",
        );
    }
    if s.irs_elements_x == 0 || s.irs_elements_z == 0 {
        return refuse(
            "irs_mode",
            "\"active\"".into(),
            "\"passive\" without IRS elements (irs_elements_x or irs_elements_z is 0)",
        );
    }
    Ok(())
}

fn check_demands(s: &Scenario) -> Result<()> {
    if let Some(super::Demand::PerDevice(d)) = &s.min_throughput_bits
        && d.len() != s.devices()
    {
        return Err(Error::invalid(
            "min_throughput_bits",
            format!("{} values", d.len()),
            format!("one value, or one per device ({})", s.devices()),
        ));
    }
    Ok(())
}

fn check_powers(s: &Scenario) -> Result<()> {
    if s.avg_power_dbm > s.max_power_dbm {
        return Err(Error::invalid(
            "avg_power_dbm",
            s.avg_power_dbm,
            format!(
                "<= max_power_dbm ({}): the average cannot exceed the peak",
                s.max_power_dbm
            ),
        ));
    }
    Ok(())
}

fn check_flight(s: &Scenario) -> Result<()> {
    for (name, p) in [("start", &s.start), ("end", &s.end)] {
        if (p[2] - s.altitude_m).abs() > 1e-9 * s.altitude_m.max(1.0) {
            return Err(Error::invalid(
                format!("{name}.z"),
                p[2],
                format!(
                    "= altitude_m ({}), the UAV flies at a fixed height",
                    s.altitude_m
                ),
            ));
        }
    }
    let reach = s.slots() as f64 * s.max_step_m();
    let span = distance(&s.start, &s.end);
    if span > reach * (1.0 + 1e-12) {
        return Err(Error::invalid(
            "end",
            format!("{:?} ({span:.3} m from start)", s.end),
            format!(
                "within N * max_speed_mps * slot_s = {reach:.3} m of start {:?}",
                s.start
            ),
        ));
    }
    Ok(())
}

/// Every distance of the model must stay positive: the UAV can be anywhere at its altitude,
/// so the ground nodes and the IRS must not sit at that height, and the devices and the
/// jammer must not sit on the IRS. In the far-field model they must also be at least one
/// wavelength from its reference element: closer, inside the array's near zone, the
/// plane-wave response describes nothing (the Fraunhofer distance 2L²/λ would be the strict
/// rule, but the paper's own devices and jammer are inside it, where the far-field model is
/// the paper's approximation; `docs/model.md`).
fn check_distances(s: &Scenario) -> Result<()> {
    let off_flight_plane = |name: &str, p: &[f64; 3]| -> Result<()> {
        if (p[2] - s.altitude_m).abs() < 1e-6 {
            Err(Error::invalid(
                format!("{name}.z"),
                p[2],
                format!(
                    "!= altitude_m ({}): the UAV could reach this point, a zero distance",
                    s.altitude_m
                ),
            ))
        } else {
            Ok(())
        }
    };
    let jammers = jammer_names(s);
    for (name, p) in &jammers {
        off_flight_plane(name, p)?;
    }
    for (k, p) in s.device_positions.iter().enumerate() {
        off_flight_plane(&format!("device_positions[{k}]"), p)?;
    }
    if s.elements() == 0 {
        return Ok(());
    }
    off_flight_plane("irs_position", &s.irs_position)?;
    let mut near_irs = jammers;
    near_irs.extend(
        s.device_positions
            .iter()
            .enumerate()
            .map(|(k, p)| (format!("device_positions[{k}]"), *p)),
    );
    let near_field = s.irs_channel == super::IrsChannel::NearField;
    if near_field {
        check_array_clear_of_flight(s)?;
    }
    for (name, p) in near_irs {
        let gap = if near_field {
            crate::geometry::distance_to_array(
                &s.irs_position,
                s.irs_elements_x as usize,
                s.irs_elements_z as usize,
                s.irs_spacing_m,
                &p,
            )
        } else {
            distance(&p, &s.irs_position)
        };
        if near_field && gap < 1e-6 {
            return Err(Error::invalid(
                name,
                format!("{p:?}"),
                "a point off the IRS's rectangle (a zero distance to an element)",
            ));
        }
        if !near_field && gap < s.wavelength_m {
            return Err(Error::invalid(
                name,
                format!("{p:?}"),
                format!(
                    "a point at least one wavelength ({} m) from irs_position {:?} in the \
                     far-field model: it is {gap:e} m away, inside the array's near zone, \
                     where no plane wave describes the link; move it, or set irs_channel = \
                     \"near-field\" (the exact per-element model)",
                    s.wavelength_m, s.irs_position
                ),
            ));
        }
    }
    Ok(())
}

/// Each jammer's position with the name of its field.
fn jammer_names(s: &Scenario) -> Vec<(String, [f64; 3])> {
    match s.jammer_position {
        Some(p) if s.jammers.is_empty() => vec![("jammer_position".to_string(), p)],
        _ => s
            .jammers
            .iter()
            .enumerate()
            .map(|(i, j)| (format!("jammers[{i}].position"), j.position))
            .collect(),
    }
}

/// In the exact model every element is a node of its own: the array, which hangs down from
/// irs_position.z by (M_z − 1)·d, must stay clear of the flight height.
fn check_array_clear_of_flight(s: &Scenario) -> Result<()> {
    let top = s.irs_position[2];
    let bottom = top - (s.irs_elements_z.saturating_sub(1)) as f64 * s.irs_spacing_m;
    if s.altitude_m > bottom - 1e-6 && s.altitude_m < top + 1e-6 {
        return Err(Error::invalid(
            "irs_elements_z",
            s.irs_elements_z,
            format!(
                "an array clear of altitude_m ({}): with irs_channel = \"near-field\" its \
                 elements span z from {bottom} to {top} m, and the UAV could reach one",
                s.altitude_m
            ),
        ));
    }
    Ok(())
}
