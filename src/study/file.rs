//! The study file (`irs-uav sweep STUDY.toml`): what it may hold, and its resolution into a
//! `Study`: the base scenario with its overrides, the grid, the designs, the drops, each
//! checked with an error that names the key.

use crate::solve::SolveOptions;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::drops::Region;
use crate::error::{Error, Result};
use crate::scenario::{IrsAmplitude, IrsChannel, Scenario};
use crate::solve::Baseline;

/// The study file as written (TOML). Unknown keys are refused.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    /// A label for the plots' titles (default: the file's stem).
    #[serde(default)]
    pub name: Option<String>,
    /// The base scenario: a preset (`paper-a`, `paper-b`) or a scenario TOML file, relative
    /// to the study file. Leave it out to give several in the grid instead
    /// (`[grid] scenario = ["paper-a", "paper-b"]`); one of the two is required.
    #[serde(default)]
    pub scenario: Option<String>,
    /// Overrides of the base scenario, as `--set` takes them (`jammer_power_dbm = 25`,
    /// `"propulsion.air_density" = 1.2` or a `[set.propulsion]` table); with several base
    /// scenarios, of each.
    #[serde(default)]
    pub set: toml::Table,
    /// The grid: each key a scenario key, each value the list of its values; the points are
    /// every combination, the first key (in the file's order) varying slowest. The key
    /// `scenario` lists base scenarios (presets or files, as the top-level `scenario`), an
    /// axis like any other; the value `"none"` clears an optional key (`irs_phase_bits =
    /// ["none", 1, 2]`: continuous phases, then 1 and 2 bits).
    #[serde(default)]
    pub grid: toml::Table,
    /// The designs solved at every point (default: with and without the IRS).
    #[serde(default = "default_designs")]
    pub designs: Vec<DesignKind>,
    /// Monte Carlo drops: each point is solved with this many random device placements
    /// (0: the scenario's own devices, once).
    #[serde(default)]
    pub drops: usize,
    /// Seed of the drops (and of the random-phases baseline).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Where the drops put the devices.
    #[serde(default)]
    pub region: Option<Region>,
    /// Also write each point's `solution.json` under `OUT/solutions/<key>/`.
    #[serde(default)]
    pub solutions: bool,
    /// Settings of every solve (the `[solve]` table, any key of [`SolveOptions`] but the
    /// baseline, which `designs` chooses).
    #[serde(default)]
    pub solve: SolveOptions,
    /// Also score every design out of sample as `evaluate --jammer-error-m R` does, R each
    /// point's `jammer_position_error_m` (points without one are not scored).
    #[serde(default)]
    pub jammer_error: Option<JammerErrorSettings>,
}

/// The out-of-sample scoring of a study's designs against jammer-position error
/// (`[jammer_error]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JammerErrorSettings {
    /// Draws of the jammer positions per design (`evaluate --samples`).
    pub samples: usize,
    /// Seed of the draws (`evaluate --seed`); keep it apart from the points' `robust_seed`,
    /// so that robust designs are scored on draws they were not trained on.
    pub seed: u64,
}

fn default_designs() -> Vec<DesignKind> {
    vec![DesignKind::Irs, DesignKind::NoIrs]
}

fn default_seed() -> u64 {
    crate::solve::Baseline::DEFAULT_SEED
}

irs_uav_model::named_enum! {
    /// A design a study compares.
    #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
    pub enum DesignKind as "designs" {
        /// The full method with the scenario's IRS.
        Irs = "irs",
        /// The full method without the IRS (M = 0).
        NoIrs = "no-irs",
        /// Straight flight at constant speed, the rest optimized.
        Straight = "straight",
        /// Fixed random IRS phases (seeded by the study's seed), the rest optimized.
        RandomPhases = "random-phases",
        /// The full method with the IRS, solved in the exact (near-field) channel model
        /// (`irs_channel = "near-field"`).
        IrsNearField = "irs-near-field",
        /// The full method with the IRS solved under the ideal reflection law (unit amplitude),
        /// then scored under the scenario's own law: what phases designed for ideal elements
        /// are worth on practical ones (`irs_amplitude = "practical"`).
        IrsIdealDesign = "irs-ideal-design",
    }
}

impl DesignKind {
    /// Whether the design is solved on another scenario than it is scored on
    /// ([`DesignKind::IrsIdealDesign`]: solved under the ideal law, scored under the
    /// scenario's).
    pub fn rescored(self) -> bool {
        self == DesignKind::IrsIdealDesign
    }

    /// The scenario this design is solved on, and the baseline it is solved as.
    pub fn apply(self, scenario: &Scenario, seed: u64) -> (Scenario, Baseline) {
        match self {
            DesignKind::Irs => (scenario.clone(), Baseline::None),
            DesignKind::NoIrs => (scenario.without_irs(), Baseline::None),
            DesignKind::Straight => (scenario.clone(), Baseline::StraightLine),
            DesignKind::RandomPhases => (scenario.clone(), Baseline::RandomPhases { seed }),
            DesignKind::IrsNearField => (
                Scenario {
                    irs_channel: IrsChannel::NearField,
                    ..scenario.clone()
                },
                Baseline::None,
            ),
            DesignKind::IrsIdealDesign => (
                Scenario {
                    irs_amplitude: IrsAmplitude::Ideal,
                    irs_amplitude_min: None,
                    irs_amplitude_phase_rad: None,
                    irs_amplitude_steepness: None,
                    ..scenario.clone()
                },
                Baseline::None,
            ),
        }
    }
}

pub(crate) use super::invalid::invalid;

/// `table` as `key=value` overrides, nested tables as dotted keys (`propulsion.air_density`).
pub(crate) fn flatten(table: &toml::Table, prefix: &str, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(t) => flatten(t, &key, out),
            v => out.push((key, v.clone())),
        }
    }
}

/// The override `key=value` as [`Scenario::apply_overrides`] reads it.
pub(crate) fn override_text(key: &str, value: &toml::Value) -> String {
    format!("{key}={value}")
}

/// Reads and parses a study file (not yet resolved).
pub fn read(path: &Path) -> Result<StudyFile> {
    let text = crate::atomic::read_text(path, 1 << 24).map_err(|e| Error::InvalidParameter {
        name: "STUDY".into(),
        value: path.display().to_string(),
        allowed: format!("a readable study TOML file ({e})"),
    })?;
    parse(&text, &path.display().to_string())
}

/// Parses the text of a study file (not yet resolved); `origin` names it in errors.
pub fn parse(text: &str, origin: &str) -> Result<StudyFile> {
    toml::from_str(text).map_err(|e| Error::Study(format!("{origin}: {e}")))
}
