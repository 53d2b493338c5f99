//! The summary of a solve or an evaluation as the command line prints it: what was solved,
//! the figures, and every file written.

use std::fmt::Write;
use std::path::PathBuf;

use crate::solve::Solution;

/// `name` followed by its `--set` overrides, as the summary names what was solved.
pub fn with_sets(mut name: String, sets: &[String]) -> String {
    for set in sets {
        name.push_str(&format!(" --set {set}"));
    }
    name
}

/// The summary of `solution` (solved or evaluated as `name`), one figure a line, then every
/// path in `written`.
pub fn summary(name: &str, solution: &Solution, written: &[PathBuf]) -> String {
    let m = &solution.metrics;
    let scenario = &solution.scenario;
    let mut out = String::new();
    let mut line = |label: &str, value: String| {
        let _ = writeln!(out, "{label:<18} {value}");
    };
    line("scenario", name.to_string());
    line("baseline", solution.baseline.to_string());
    line("backend", solution.backend.clone());
    line(
        "size",
        format!(
            "N = {} slots, K = {} devices, M = {} IRS elements",
            scenario.slots(),
            scenario.devices(),
            scenario.elements()
        ),
    );
    line(
        "energy efficiency",
        format!("{:.4} kbit/J", m.energy_efficiency_bits_per_j / 1e3),
    );
    line("throughput", format!("{:.4} Mbit", m.throughput_bits / 1e6));
    line("energy", format!("{:.2} J", m.energy_j));
    if let Some(active) = &solution.active {
        line(
            "active IRS",
            format!(
                "propulsion {:.2} J + IRS {:.4} J; the passive IRS's design: {:.4} kbit/J",
                active.propulsion_energy_j,
                active.irs_energy_j,
                active.passive_bits_per_j / 1e3
            ),
        );
    }
    line(
        "flight length",
        format!("{:.2} m", solution.design.flight_length_m()),
    );
    line("iterations", (solution.history.len() - 1).to_string());
    line("wall time", format!("{:.3} s", solution.wall_time_s));
    line("status", format!("{:?}", solution.status));
    for (i, path) in written.iter().enumerate() {
        line(
            if i == 0 { "wrote" } else { "" },
            path.display().to_string(),
        );
    }
    out
}
