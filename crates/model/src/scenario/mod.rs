//! The scenario: every quantity of the model (`docs/model.md`), the paper's two presets,
//! TOML in and out, command-line overrides and validation ([`rules`]).
//!
//! Units are in the field names; powers are given in dBm and gains in dB as in the paper,
//! and converted once by the accessors (`noise_w`, `ref_gain`, ...).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

pub mod rules;

pub use rules::{
    MAX_DEVICES, MAX_ELEMENTS, MAX_JAMMERS, MAX_PHASE_VALUES, MAX_RESPONSE_VALUES, MAX_SLOTS, RULES,
};

/// Rotary-wing propulsion parameters (Zeng, Xu and Zhang 2019).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Propulsion {
    /// Blade profile power P_0 in hover, W.
    pub blade_profile_w: f64,
    /// Induced power P_i in hover, W.
    pub induced_w: f64,
    /// Rotor blade tip speed U_tip, m/s.
    pub tip_speed_mps: f64,
    /// Mean rotor induced velocity in hover v_0, m/s.
    pub induced_velocity_mps: f64,
    /// Fuselage drag ratio d_0 (dimensionless).
    pub fuselage_drag_ratio: f64,
    /// Air density ρ_air, kg/m³.
    pub air_density: f64,
    /// Rotor solidity s (dimensionless).
    pub rotor_solidity: f64,
    /// Rotor disc area A, m².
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
    /// UAV start point q_0 (x, y, z) in m; z equals `altitude_m`.
    pub start: [f64; 3],
    /// UAV end point q_N (x, y, z) in m; z equals `altitude_m`.
    pub end: [f64; 3],
    /// Fixed flight height H, m.
    pub altitude_m: f64,
    /// Speed limit V_max, m/s.
    pub max_speed_mps: f64,
    /// Mission time T, s (a whole number of slots).
    pub flight_time_s: f64,
    /// Slot length Δt, s.
    pub slot_s: f64,
    /// Position of the IRS reference element (x, y, z), m.
    pub irs_position: [f64; 3],
    /// IRS elements along x, M_x (0: no IRS).
    pub irs_elements_x: u32,
    /// IRS elements along z, M_z (0: no IRS).
    pub irs_elements_z: u32,
    /// Element spacing d, m.
    pub irs_spacing_m: f64,
    /// Carrier wavelength λ, m.
    pub wavelength_m: f64,
    /// How the IRS links are modelled: the paper's plane wave or exact per-element distances.
    #[serde(default)]
    pub irs_channel: IrsChannel,
    /// Resolution of the IRS phase shifters, b bits (phases on the grid 2π l / 2^b);
    /// absent: continuous phases.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub irs_phase_bits: Option<u32>,
    /// How an element's reflection amplitude depends on its phase shift: unit amplitude
    /// (`ideal`, the paper's) or the practical model (docs/model.md).
    #[serde(default, skip_serializing_if = "IrsAmplitude::is_ideal")]
    pub irs_amplitude: IrsAmplitude,
    /// β_min of the practical model, in [0, 1] (absent: [`PRACTICAL_DEFAULTS`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub irs_amplitude_min: Option<f64>,
    /// φ of the practical model, rad (absent: [`PRACTICAL_DEFAULTS`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub irs_amplitude_phase_rad: Option<f64>,
    /// α of the practical model, ≥ 0 (absent: [`PRACTICAL_DEFAULTS`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub irs_amplitude_steepness: Option<f64>,
    /// Whether the elements only reflect (`passive`, the paper's) or also amplify, with their
    /// own noise and an output-power budget (`active`, docs/model.md, "Active IRS").
    #[serde(default, skip_serializing_if = "IrsMode::is_passive")]
    pub irs_mode: IrsMode,
    /// An active element's largest power gain a_max², dB (absent: [`ACTIVE_DEFAULTS`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub irs_gain_max_db: Option<f64>,
    /// An active element's thermal noise σ_v², dBm (absent: [`ACTIVE_DEFAULTS`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub irs_noise_dbm: Option<f64>,
    /// The active array's output-power budget P_A in every slot, dBm (absent:
    /// [`ACTIVE_DEFAULTS`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub irs_power_budget_dbm: Option<f64>,
    /// An active element's circuit power P_e, W (absent: [`ACTIVE_DEFAULTS`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub irs_element_power_w: Option<f64>,
    /// The active array's amplifier efficiency η_A, output over drawn power (absent:
    /// [`ACTIVE_DEFAULTS`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub irs_amplifier_efficiency: Option<f64>,
    /// Bandwidth B, Hz.
    pub bandwidth_hz: f64,
    /// Noise power σ² at the UAV, dBm.
    pub noise_dbm: f64,
    /// Channel power gain ρ at the reference distance of 1 m, dB.
    pub ref_gain_db: f64,
    /// Ground devices (x, y, z), m; K = their number.
    pub device_positions: Vec<[f64; 3]>,
    /// Average power budget p̄ of each device over the N slots, dBm.
    pub avg_power_dbm: f64,
    /// Peak power p_max of a device in one slot, dBm.
    pub max_power_dbm: f64,
    /// Position (x, y, z) of the one jammer, m: the shorthand for `jammers` with one entry
    /// (absent when `jammers` lists them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jammer_position: Option<[f64; 3]>,
    /// Transmit power p_J of the one jammer, dBm (with `jammer_position`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jammer_power_dbm: Option<f64>,
    /// Bits each device must deliver over the flight: one value for every device, or one
    /// per device; absent: no demand.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_throughput_bits: Option<Demand>,
    /// Several jammers (`[[jammers]]` tables), each transmitting all the time; empty when
    /// the shorthand `jammer_position` and `jammer_power_dbm` gives the one jammer.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub jammers: Vec<Jammer>,
    /// Radius R of the horizontal disc around each jammer's nominal position within which
    /// its true position is uniformly distributed, m (absent: the position is exact). Only
    /// a robust objective reads it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub jammer_position_error_m: Option<f64>,
    /// What the solver maximizes: the EE at the nominal jammer positions (the default), its
    /// mean or its worst value over `robust_samples` draws of the jammer positions.
    #[serde(default, skip_serializing_if = "RobustObjective::is_nominal")]
    pub robust_objective: RobustObjective,
    /// Number S of jammer-position draws a robust objective trains on (absent: 64).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robust_samples: Option<u32>,
    /// Seed of the robust objective's training draws (absent: 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robust_seed: Option<u32>,
    /// Rotary-wing propulsion constants.
    pub propulsion: Propulsion,
}

/// One jammer: a ground node that transmits at a constant power in every slot.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Jammer {
    /// Position (x, y, z), m.
    pub position: [f64; 3],
    /// Transmit power p_J, dBm.
    pub power_dbm: f64,
}

impl Jammer {
    /// Transmit power p_J in W.
    pub fn power_w(&self) -> f64 {
        dbm_to_w(self.power_dbm)
    }
}

/// A minimum throughput per device (`min_throughput_bits`), in bits over the flight.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Demand {
    /// The same demand for every device.
    Each(f64),
    /// One demand per device, in device order.
    PerDevice(Vec<f64>),
}

crate::named_enum! {
    /// The model of every link between an IRS element and a node (docs/model.md, "Near field").
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
    pub enum IrsChannel as "irs_channel" {
        /// The paper's plane wave: one distance per node, a linear phase across the array.
        #[default]
        FarField = "far-field",
        /// The exact spherical wave: each element's own distance to the node, in amplitude and
        /// phase.
        NearField = "near-field",
    }
}

crate::named_enum! {
    /// The reflection law of the IRS elements (docs/model.md, "The practical phase-shift model").
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
    pub enum IrsAmplitude as "irs_amplitude" {
        /// Unit amplitude at every phase shift (the paper's model).
        #[default]
        Ideal = "ideal",
        /// β(θ) = (1 − β_min)((sin(θ − φ) + 1)/2)^α + β_min (Abeywickrama, Zhang, Wu, Yuen).
        Practical = "practical",
    }
}

impl IrsAmplitude {
    /// Whether this is the ideal model (the default, left out of written scenarios).
    pub fn is_ideal(&self) -> bool {
        *self == IrsAmplitude::Ideal
    }
}

crate::named_enum! {
    /// What an IRS element does besides shifting the phase (docs/model.md, "Active IRS").
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
    pub enum IrsMode as "irs_mode" {
        /// It reflects, with an amplitude of at most 1 and no power drawn (the paper's).
        #[default]
        Passive = "passive",
        /// It amplifies, adds its own noise and draws on the array's output-power budget.
        Active = "active",
    }
}

impl IrsMode {
    /// Whether this is the passive IRS (the default, left out of written scenarios).
    pub fn is_passive(&self) -> bool {
        *self == IrsMode::Passive
    }
}

/// The active IRS's parameters when a scenario leaves them out, in the scenario's units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActiveDefaults {
    /// `irs_gain_max_db`: a_max² = 10 dB.
    pub gain_max_db: f64,
    /// `irs_noise_dbm`: σ_v² = −70 dBm.
    pub noise_dbm: f64,
    /// `irs_power_budget_dbm`: P_A = 10 dBm.
    pub power_budget_dbm: f64,
    /// `irs_element_power_w`: P_e = −10 dBm (phase control) + −5 dBm (amplifier bias).
    pub element_power_w: f64,
    /// `irs_amplifier_efficiency`: η_A = 1/1.1.
    pub amplifier_efficiency: f64,
}

/// The values of the active-RIS literature (docs/model.md, "Active IRS": Long, Liang, Pei and
/// Larsson 2021; Zhang et al. 2023): 10 dB of gain, −70 dBm of element noise, a 10 dBm budget,
/// 0.416 mW of circuit power per element and an amplifier wasting a tenth of its output.
pub const ACTIVE_DEFAULTS: ActiveDefaults = ActiveDefaults {
    gain_max_db: 10.0,
    noise_dbm: -70.0,
    power_budget_dbm: 10.0,
    element_power_w: 1e-4 + 3.162_277_660_168_379_4e-4,
    amplifier_efficiency: 1.0 / 1.1,
};

/// β_min, φ (rad) and α of the practical model when the scenario leaves them out: the
/// typical values of Abeywickrama et al., 0.2, 0.43π and 1.6.
pub const PRACTICAL_DEFAULTS: (f64, f64, f64) = (0.2, 0.43 * std::f64::consts::PI, 1.6);
crate::named_enum! {
    /// What a solve maximizes when the jammers' positions are uncertain
    /// (`jammer_position_error_m`): docs/model.md, "Robust objectives".
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
    pub enum RobustObjective as "robust_objective" {
        /// The EE with every jammer at its nominal position.
        #[default]
        Nominal = "nominal",
        /// The mean EE over the training draws of the jammer positions.
        Mean = "mean",
        /// The smallest EE over the training draws.
        Worst = "worst",
    }
}

impl RobustObjective {
    /// Whether this is the default, [`RobustObjective::Nominal`].
    pub fn is_nominal(&self) -> bool {
        *self == RobustObjective::Nominal
    }
}

/// Training draws of a robust objective when `robust_samples` is absent (and as many
/// held-out draws). With 32, setup (b)'s mean-robust design at R = 1 cm fell below the
/// nominal design out of sample (docs/robust.md).
pub const DEFAULT_ROBUST_SAMPLES: usize = 64;
/// Seed of the training draws when `robust_seed` is absent.
pub const DEFAULT_ROBUST_SEED: u64 = 1;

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

/// Power in W of a level in dBm.
pub fn dbm_to_w(dbm: f64) -> f64 {
    10f64.powf((dbm - 30.0) / 10.0)
}

/// Power ratio of a level in dB.
pub fn db_to_linear(db: f64) -> f64 {
    10f64.powf(db / 10.0)
}

impl Scenario {
    /// The scenario of `docs/model.md` ("The paper's scenario") for one of the paper's setups.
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
            irs_channel: IrsChannel::FarField,
            irs_phase_bits: None,
            irs_amplitude: IrsAmplitude::Ideal,
            irs_amplitude_min: None,
            irs_amplitude_phase_rad: None,
            irs_amplitude_steepness: None,
            bandwidth_hz: 1e6,
            noise_dbm: -80.0,
            ref_gain_db: -30.0,
            device_positions,
            avg_power_dbm: 20.0,
            max_power_dbm: 26.0,
            jammer_position: Some(match setup {
                Setup::RemoteJammer => [250.0, 50.0, 0.0],
                Setup::LocalJammer => [210.0, 100.0, 0.0],
            }),
            jammer_power_dbm: Some(30.0),
            min_throughput_bits: None,
            jammers: Vec::new(),
            jammer_position_error_m: None,
            robust_objective: RobustObjective::Nominal,
            robust_samples: None,
            robust_seed: None,
            irs_mode: IrsMode::Passive,
            irs_gain_max_db: None,
            irs_noise_dbm: None,
            irs_power_budget_dbm: None,
            irs_element_power_w: None,
            irs_amplifier_efficiency: None,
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

    /// The scenario `spec` names, not yet validated (the caller may apply overrides and
    /// flags first, then validate once). One precedence for every front end (the CLI's
    /// `--scenario`, a study file's `scenario`, Python's `scenario=`):
    /// 1. a preset name ([`PRESETS`]) is that preset;
    /// 2. anything else is a scenario TOML file, `spec` taken relative to `base_dir` (an
    ///    absolute `spec` as it is).
    ///
    /// A directory, a missing file, an unreadable one and anything but a regular file (a
    /// device, a pipe) or one over 16 MiB are refused naming `scenario`; a file that does not
    /// parse is refused naming the file.
    pub fn load(spec: &str, base_dir: &Path) -> Result<Scenario> {
        /// The longest scenario file read, in bytes (a scenario is a few kB).
        const MAX_SCENARIO_BYTES: u64 = 1 << 24;
        if PRESETS.contains(&spec) {
            return Scenario::preset(spec);
        }
        let path = base_dir.join(spec);
        let refuse = |why: String| {
            Error::invalid(
                "scenario",
                spec,
                format!("a preset ({}) or {why}", PRESETS.join(", ")),
            )
        };
        if path.is_dir() {
            return Err(refuse("a TOML file, not a directory".into()));
        }
        if !path.exists() {
            return Err(refuse(format!(
                "an existing TOML file; no file {} exists",
                path.display()
            )));
        }
        // Only a regular file within a bound is read: a device or a pipe named as the
        // scenario would otherwise hang the run or fill its memory.
        let text = crate::atomic::read_text(&path, MAX_SCENARIO_BYTES).map_err(|e| {
            refuse(format!(
                "a readable regular TOML file of at most {MAX_SCENARIO_BYTES} bytes ({}: {e})",
                path.display()
            ))
        })?;
        Scenario::parse_toml(&text).map_err(|e| match e {
            Error::Parse(message) => Error::Parse(format!("{}: {message}", path.display())),
            other => other,
        })
    }

    /// Parses and validates a scenario from TOML text.
    pub fn from_toml_str(text: &str) -> Result<Scenario> {
        let scenario = Scenario::parse_toml(text)?;
        scenario.validate()?;
        Ok(scenario)
    }

    /// Parses a scenario from TOML text without validating it (for callers that change it
    /// further, e.g. with flags, and validate the result once).
    pub fn parse_toml(text: &str) -> Result<Scenario> {
        toml::from_str(text)
            .map(Scenario::canonical)
            .map_err(|e| Error::Parse(e.to_string()))
    }

    /// A one-entry `jammers` list as the shorthand (`jammer_position`, `jammer_power_dbm`), so
    /// that one jammer always reads and writes back one way; anything else as it is (mixed
    /// forms are left for validation to refuse).
    fn canonical(mut self) -> Scenario {
        let shorthand = self.jammer_position.is_some() || self.jammer_power_dbm.is_some();
        if self.jammers.len() == 1 && !shorthand {
            let list = std::mem::take(&mut self.jammers);
            self.set_jammers(list);
        }
        self
    }

    /// The scenario as TOML text (what `irs-uav scenario` prints and reads back).
    pub fn to_toml_string(&self) -> String {
        toml::to_string(self).expect("a scenario always serializes to TOML")
    }

    /// Applies `key=value` overrides, where the key is a field name (dotted for
    /// `propulsion.*`) and the value is TOML (`20`, `[250, 50, 0]`). Validates the result.
    pub fn with_overrides<S: AsRef<str>>(&self, overrides: &[S]) -> Result<Scenario> {
        let scenario = self.apply_overrides(overrides)?;
        scenario.validate()?;
        Ok(scenario)
    }

    /// [`Scenario::with_overrides`] without the validation of the result. The value `none`
    /// clears an optional key ([`CLEARABLE_KEYS`]: `irs_phase_bits=none` is continuous
    /// phases again).
    pub fn apply_overrides<S: AsRef<str>>(&self, overrides: &[S]) -> Result<Scenario> {
        let mut table = toml::Table::try_from(self).map_err(|e| Error::Parse(e.to_string()))?;
        for item in overrides {
            let (key, value) = parse_override(item.as_ref())?;
            let mut slot: &mut toml::Table = &mut table;
            let mut parts = key.split('.').peekable();
            while let Some(part) = parts.next() {
                if parts.peek().is_none() {
                    if !slot.contains_key(part) && !OPTIONAL_KEYS.contains(&key) {
                        return Err(Error::Parse(format!("unknown scenario key `{key}`")));
                    }
                    if value.as_str() == Some(NONE) {
                        if !CLEARABLE_KEYS.contains(&key) {
                            return Err(Error::invalid(
                                key,
                                NONE,
                                format!(
                                    "a value (`{NONE}` clears only {})",
                                    CLEARABLE_KEYS.join(", ")
                                ),
                            ));
                        }
                        slot.remove(part);
                    } else {
                        slot.insert(part.to_string(), value.clone());
                    }
                } else {
                    slot = slot
                        .get_mut(part)
                        .and_then(toml::Value::as_table_mut)
                        .ok_or_else(|| Error::Parse(format!("unknown scenario key `{key}`")))?;
                }
            }
        }
        toml::Value::Table(table)
            .try_into()
            .map(Scenario::canonical)
            .map_err(|e: toml::de::Error| Error::Parse(e.to_string()))
    }

    /// Each device's demand in bits (0 where there is none).
    pub fn demands_bits(&self) -> Vec<f64> {
        let k = self.devices();
        match &self.min_throughput_bits {
            None => vec![0.0; k],
            Some(Demand::Each(d)) => vec![*d; k],
            Some(Demand::PerDevice(d)) => d.clone(),
        }
    }

    /// Each device's demand in log2 units (bits per slot-Hz, what the schedule block sums):
    /// bits / (Δt B).
    pub fn demands_log2(&self) -> Vec<f64> {
        let scale = self.slot_s * self.bandwidth_hz;
        self.demands_bits().iter().map(|d| d / scale).collect()
    }

    /// Number of slots N = T / Δt (validated to be an integer).
    pub fn slots(&self) -> usize {
        (self.flight_time_s / self.slot_s).round() as usize
    }

    /// Number of IRS elements M = M_x · M_z (0: no IRS).
    pub fn elements(&self) -> usize {
        self.irs_elements_x as usize * self.irs_elements_z as usize
    }

    /// Number of devices K.
    pub fn devices(&self) -> usize {
        self.device_positions.len()
    }

    /// Noise power σ² in W.
    pub fn noise_w(&self) -> f64 {
        dbm_to_w(self.noise_dbm)
    }

    /// Reference channel gain ρ (linear).
    pub fn ref_gain(&self) -> f64 {
        db_to_linear(self.ref_gain_db)
    }

    /// Average power budget p̄ in W.
    pub fn avg_power_w(&self) -> f64 {
        dbm_to_w(self.avg_power_dbm)
    }

    /// Peak device power p_max in W.
    pub fn max_power_w(&self) -> f64 {
        dbm_to_w(self.max_power_dbm)
    }

    /// The jammers J ≥ 1: the `jammers` list, or the one jammer of the shorthand (empty only
    /// in a scenario that fails validation).
    pub fn jammer_list(&self) -> Vec<Jammer> {
        if !self.jammers.is_empty() {
            return self.jammers.clone();
        }
        match (self.jammer_position, self.jammer_power_dbm) {
            (Some(position), Some(power_dbm)) => vec![Jammer {
                position,
                power_dbm,
            }],
            _ => Vec::new(),
        }
    }

    /// Sets the jammers in the canonical form: one jammer as the shorthand
    /// (`jammer_position`, `jammer_power_dbm`), several as the `jammers` list.
    pub fn set_jammers(&mut self, jammers: Vec<Jammer>) {
        if let [one] = jammers[..] {
            self.jammer_position = Some(one.position);
            self.jammer_power_dbm = Some(one.power_dbm);
            self.jammers = Vec::new();
        } else {
            self.jammer_position = None;
            self.jammer_power_dbm = None;
            self.jammers = jammers;
        }
    }

    /// The scenario with its jammers replaced by `jammers` (in the canonical form).
    pub fn with_jammers(&self, jammers: Vec<Jammer>) -> Scenario {
        let mut s = self.clone();
        s.set_jammers(jammers);
        s
    }

    /// The jammer position error R in m (0 when absent).
    pub fn jammer_error_m(&self) -> f64 {
        self.jammer_position_error_m.unwrap_or(0.0)
    }

    /// The number S of training draws of a robust objective.
    pub fn robust_sample_count(&self) -> usize {
        self.robust_samples
            .map_or(DEFAULT_ROBUST_SAMPLES, |s| s as usize)
    }

    /// The seed of a robust objective's training draws.
    pub fn robust_draw_seed(&self) -> u64 {
        self.robust_seed.map_or(DEFAULT_ROBUST_SEED, u64::from)
    }

    /// Longest distance the UAV may fly in one slot.
    pub fn max_step_m(&self) -> f64 {
        self.max_speed_mps * self.slot_s
    }

    /// The same scenario without an IRS (the paper's "w/o IRS" benchmark): no elements, so
    /// no active IRS either.
    pub fn without_irs(&self) -> Scenario {
        Scenario {
            irs_elements_x: 0,
            irs_elements_z: 0,
            ..self.passive()
        }
    }

    /// The same scenario with a passive IRS: `irs_mode` passive and no active key.
    pub fn passive(&self) -> Scenario {
        Scenario {
            irs_mode: IrsMode::Passive,
            irs_gain_max_db: None,
            irs_noise_dbm: None,
            irs_power_budget_dbm: None,
            irs_element_power_w: None,
            irs_amplifier_efficiency: None,
            ..self.clone()
        }
    }

    /// With an active IRS, the scenario with every active key given, the absent ones at
    /// [`ACTIVE_DEFAULTS`] (what a solution writes, so that it recomputes from its file
    /// alone); a passive scenario as it is.
    pub fn with_active_defaults(&self) -> Scenario {
        if self.irs_mode.is_passive() {
            return self.clone();
        }
        let d = ACTIVE_DEFAULTS;
        Scenario {
            irs_gain_max_db: Some(self.irs_gain_max_db.unwrap_or(d.gain_max_db)),
            irs_noise_dbm: Some(self.irs_noise_dbm.unwrap_or(d.noise_dbm)),
            irs_power_budget_dbm: Some(self.irs_power_budget_dbm.unwrap_or(d.power_budget_dbm)),
            irs_element_power_w: Some(self.irs_element_power_w.unwrap_or(d.element_power_w)),
            irs_amplifier_efficiency: Some(
                self.irs_amplifier_efficiency
                    .unwrap_or(d.amplifier_efficiency),
            ),
            ..self.clone()
        }
    }
}

/// Keys a scenario may leave out (absent from its TOML until set).
const OPTIONAL_KEYS: &[&str] = &[
    "irs_phase_bits",
    "irs_amplitude",
    "irs_amplitude_min",
    "irs_amplitude_phase_rad",
    "irs_amplitude_steepness",
    "irs_mode",
    "irs_gain_max_db",
    "irs_noise_dbm",
    "irs_power_budget_dbm",
    "irs_element_power_w",
    "irs_amplifier_efficiency",
    "min_throughput_bits",
    "jammer_position",
    "jammer_power_dbm",
    "jammers",
    "jammer_position_error_m",
    "robust_objective",
    "robust_samples",
    "robust_seed",
];

/// The override value that clears an optional key (`--set irs_phase_bits=none`, or
/// `"none"` in a study's grid).
pub const NONE: &str = "none";

/// The optional keys `none` clears: their absence means something (continuous phases, no
/// demand, the jammers listed in `jammers`).
pub const CLEARABLE_KEYS: &[&str] = &[
    "irs_phase_bits",
    "irs_amplitude_min",
    "irs_amplitude_phase_rad",
    "irs_amplitude_steepness",
    "irs_gain_max_db",
    "irs_noise_dbm",
    "irs_power_budget_dbm",
    "irs_element_power_w",
    "irs_amplifier_efficiency",
    "min_throughput_bits",
    "jammer_position",
    "jammer_power_dbm",
    "jammer_position_error_m",
    "robust_samples",
    "robust_seed",
];

/// Splits `key=value` and parses the value as one TOML value; anything after it (another
/// line, another key) is an error rather than silently dropped.
fn parse_override(item: &str) -> Result<(&str, toml::Value)> {
    let (key, value) = item
        .split_once('=')
        .ok_or_else(|| Error::Parse(format!("override `{item}` is not of the form key=value")))?;
    let key = key.trim();
    if value.contains(['\n', '\r']) {
        return Err(Error::Parse(format!(
            "value of `{key}` spans several lines; give one TOML value per --set"
        )));
    }
    let value = value.trim();
    // A bare word (`irs_channel=near-field`) is a string: TOML would want it quoted.
    let bare_word = !value.is_empty()
        && value.starts_with(|c: char| c.is_ascii_alphabetic())
        && value
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        && !matches!(value, "true" | "false" | "inf" | "nan");
    let text = if bare_word {
        format!("v = \"{value}\"")
    } else {
        format!("v = {value}")
    };
    let mut parsed = toml::from_str::<toml::Table>(&text)
        .map_err(|e| Error::Parse(format!("value of `{key}`: {e}")))?;
    match (parsed.remove("v"), parsed.is_empty()) {
        (Some(v), true) => Ok((key, v)),
        _ => Err(Error::Parse(format!(
            "value of `{key}` is not one TOML value: `{value}`"
        ))),
    }
}
