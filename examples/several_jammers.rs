//! EE against the power of a second jammer: setup (a) (its jammer remote, at 30 dBm) plus a
//! second jammer beside the IRS (setup (b)'s position), from none up to 30 dBm, with and
//! without the IRS. Writes OUT/several_jammers.csv (EE in bit/J) and
//! OUT/several_jammers.png|svg (EE in kbit/J).
//!
//! `cargo run --release --example several_jammers -- [--out OUT]` (default: results).

use std::fmt::Write as _;

mod common;

use common::arguments;
use irs_uav::backend::cpu::CpuKernels;
use irs_uav::reproduce::plots::{Curve, curves};
use irs_uav::scenario::Jammer;
use irs_uav::{Scenario, SolveOptions, solve};

/// The second jammer's powers, dBm; the first point has no second jammer.
const POWERS_DBM: [f64; 6] = [10.0, 15.0, 20.0, 25.0, 27.0, 30.0];

fn main() -> irs_uav::Result<()> {
    let (out, _) = arguments(&[]);
    common::output_dir(&out)?;
    let base = Scenario::preset("paper-a")?;
    let first = base.jammer_list()[0];
    let mut csv = String::from("irs,second_jammer_power_dbm,jammers,ee_bits_per_j\n");
    let mut figure = Vec::new();
    for (irs, setup) in [(true, 'a'), (false, 'b')] {
        let with_irs = if irs {
            base.clone()
        } else {
            base.without_irs()
        };
        let mut points = Vec::new();
        let mut alone = None;
        for power in std::iter::once(None).chain(POWERS_DBM.map(Some)) {
            let mut jammers = vec![first];
            if let Some(power_dbm) = power {
                jammers.push(Jammer {
                    position: [210.0, 100.0, 0.0],
                    power_dbm,
                });
            }
            let scenario = with_irs.with_jammers(jammers);
            let solution = solve(&scenario, &CpuKernels::new(), &SolveOptions::default())?;
            let ee = solution.metrics.energy_efficiency_bits_per_j;
            let _ = writeln!(
                csv,
                "{irs},{},{},{ee}",
                power.map_or("none".to_string(), |p| p.to_string()),
                scenario.jammer_list().len()
            );
            println!(
                "{} IRS, second jammer {:>5}: {:.4} kbit/J",
                if irs { "with" } else { "w/o " },
                power.map_or("none".to_string(), |p| format!("{p} dBm")),
                ee / 1e3
            );
            match power {
                Some(p) => points.push((p, ee / 1e3)),
                None => alone = Some(ee / 1e3),
            }
        }
        let name = if irs { "with IRS" } else { "w/o IRS" };
        figure.push(Curve {
            name: name.to_string(),
            setup,
            dashed: false,
            points,
            color: None,
        });
        // No second jammer: a level across the figure, not a point at a made-up power.
        if let Some(level) = alone {
            let (lo, hi) = (POWERS_DBM[0], POWERS_DBM[POWERS_DBM.len() - 1]);
            figure.push(Curve {
                name: format!("{name}, no second jammer"),
                setup,
                dashed: true,
                points: vec![(lo, level), (hi, level)],
                color: None,
            });
        }
    }
    let csv_path = out.join("several_jammers.csv");
    std::fs::write(&csv_path, csv).map_err(|source| irs_uav::Error::Io {
        path: csv_path.display().to_string(),
        source,
    })?;
    curves(
        &out.join("several_jammers"),
        [
            "Setup (a) plus a second jammer beside the IRS",
            "second jammer's power (dBm)",
            "energy efficiency (kbit/J)",
        ],
        &figure,
        false,
    )?;
    println!("wrote {}", out.join("several_jammers.png").display());
    Ok(())
}
