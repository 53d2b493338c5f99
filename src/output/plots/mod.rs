//! The pictures of one solve, each drawn once for PNG and once for SVG through the crate's
//! one render path ([`crate::plot::render()`]):
//!
//! - `trajectory.{png,svg}` (`trajectory.rs`): the top view of the flight, each slot's
//!   segment coloured by the device scheduled in it, with the devices, the IRS, the jammer,
//!   start and end, a zoom on the devices and the UAV's speed per slot;
//! - `slots.{png,svg}` (`slots.rs`): SINR, data and transmit power of the scheduled device,
//!   per slot.
//!
//! Files are drawn under a temporary name and renamed when complete, so a failure never
//! leaves a half-written picture.

mod chart;
mod series;
mod slots;
mod trajectory;

use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::plot::render;
use crate::solve::Solution;
use series::{SlotSeries, legend_entries};
use slots::SlotsFigure;
use trajectory::TrajectoryFigure;

/// Pixel size of `trajectory.{png,svg}`.
pub const TRAJECTORY_SIZE: (u32, u32) = (1000, 800);
/// Pixel size of `slots.{png,svg}`.
pub const SLOTS_SIZE: (u32, u32) = (1000, 800);

/// Draws trajectory.{png,svg} and slots.{png,svg} into `dir`; returns the paths written.
pub fn write_solve_plots(dir: &Path, solution: &Solution) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|source| Error::Io {
        path: dir.display().to_string(),
        source,
    })?;
    let series = SlotSeries::new(solution);
    let entries = legend_entries(solution.scenario.devices(), &series.device);
    let mut written = render(
        &dir.join("trajectory"),
        TRAJECTORY_SIZE,
        &TrajectoryFigure {
            solution,
            series: &series,
            entries: &entries,
        },
    )?;
    written.extend(render(
        &dir.join("slots"),
        SLOTS_SIZE,
        &SlotsFigure {
            solution,
            series: &series,
            entries: &entries,
        },
    )?);
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    fn unique_dir(name: &str) -> PathBuf {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        std::env::temp_dir().join(format!(
            "irs-uav-plots-{name}-{}-{nanos}",
            std::process::id()
        ))
    }

    fn solved(scenario: &Scenario) -> Solution {
        let options = crate::SolveOptions {
            max_iterations: 2,
            ..Default::default()
        };
        crate::solve(scenario, &crate::backend::cpu::CpuKernels::new(), &options).expect("solve")
    }

    /// Writes the plots of `solution` and checks the four files.
    fn check(solution: &Solution, name: &str) {
        let dir = unique_dir(name);
        let written = write_solve_plots(&dir, solution).expect("plots");
        let expected: Vec<PathBuf> = ["trajectory.png", "trajectory.svg", "slots.png", "slots.svg"]
            .iter()
            .map(|f| dir.join(f))
            .collect();
        assert_eq!(written, expected);
        for path in &expected {
            let size = std::fs::metadata(path).expect("written").len();
            if path.extension().is_some_and(|e| e == "png") {
                assert!(size > 10_000, "{} is only {size} bytes", path.display());
            } else {
                let text = std::fs::read_to_string(path).expect("svg");
                assert!(text.contains("<text"), "{} has no labels", path.display());
            }
        }
        let left: Vec<_> = std::fs::read_dir(&dir)
            .expect("dir")
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().contains("tmp"))
            .collect();
        assert!(left.is_empty(), "temporary files left: {left:?}");
        if std::env::var_os("IRS_UAV_KEEP_PLOTS").is_none() {
            let _ = std::fs::remove_dir_all(&dir);
        } else {
            eprintln!("plots kept in {}", dir.display());
        }
    }

    #[test]
    fn writes_all_four_pictures() {
        check(&solved(&Scenario::preset("paper-a").unwrap()), "paper-a");
    }

    #[test]
    fn writes_pictures_without_irs_and_with_silent_slots() {
        let mut solution = solved(&Scenario::preset("paper-b").unwrap().without_irs());
        // A slot at zero power (SINR 0, −inf dB) and one with no valid device must draw.
        let k = solution.design.schedule[3];
        solution.design.power_w[k][3] = 0.0;
        solution.design.schedule[7] = usize::MAX;
        let series = SlotSeries::new(&solution);
        assert!(series.sinr_clamped[3] && series.power_clamped[3]);
        assert_eq!(series.device[7], None);
        assert!(series.sinr_db.iter().all(|v| v.is_finite()));
        check(&solution, "paper-b-no-irs");
    }
}
