//! EE against a minimum throughput per device (the same demand D for every device), for
//! both presets, from no demand up to the largest D the straight line admits (the solver
//! refuses larger ones, naming the device). Writes OUT/min_throughput.csv (EE in bit/J) and
//! OUT/min_throughput.png|svg (EE relative to the setup's EE without demands).
//!
//! `cargo run --release --example min_throughput -- [--out OUT]` (default: results).

use std::fmt::Write as _;

mod common;

use common::arguments;
use irs_uav::backend::cpu::CpuKernels;
use irs_uav::reproduce::plots::{Curve, curves};
use irs_uav::scenario::Demand;
use irs_uav::{Scenario, SolveOptions, solve};

fn main() -> irs_uav::Result<()> {
    let (out, _) = arguments(&[]);
    common::output_dir(&out)?;
    let mut csv = String::from("setup,demand_bits,ee_bits_per_j,status\n");
    let mut figure = Vec::new();
    for (setup, preset, step_bits) in [('a', "paper-a", 0.25e6), ('b', "paper-b", 1e6)] {
        let mut points = Vec::new();
        let mut free_ee = f64::NAN;
        for i in 0.. {
            let demand = i as f64 * step_bits;
            let scenario = Scenario {
                min_throughput_bits: (i > 0).then_some(Demand::Each(demand)),
                ..Scenario::preset(preset)?
            };
            match solve(&scenario, &CpuKernels::new(), &SolveOptions::default()) {
                Ok(solution) => {
                    let ee = solution.metrics.energy_efficiency_bits_per_j;
                    let _ = writeln!(csv, "{setup},{demand},{ee},ok");
                    println!(
                        "setup ({setup}) D = {:>5.2} Mbit: {:.4} kbit/J",
                        demand / 1e6,
                        ee / 1e3
                    );
                    if i == 0 {
                        free_ee = ee;
                    }
                    points.push((demand / 1e6, 100.0 * ee / free_ee));
                }
                Err(e) if e.is_invalid_input() => {
                    let _ = writeln!(
                        csv,
                        "{setup},{demand},,\"refused: {}\"",
                        e.to_string().replace('"', "'")
                    );
                    println!(
                        "setup ({setup}) D = {:>5.2} Mbit: refused ({e})",
                        demand / 1e6
                    );
                    break;
                }
                Err(e) => return Err(e),
            }
        }
        figure.push(Curve {
            name: format!("setup ({setup}), with IRS"),
            setup,
            dashed: false,
            points,
            color: None,
        });
    }
    std::fs::write(out.join("min_throughput.csv"), csv).map_err(|source| irs_uav::Error::Io {
        path: out.join("min_throughput.csv").display().to_string(),
        source,
    })?;
    curves(
        &out.join("min_throughput"),
        [
            "EE against the minimum throughput of every device",
            "demand per device D (Mbit)",
            "EE relative to no demand (%)",
        ],
        &figure,
        false,
    )?;
    println!("wrote {}", out.join("min_throughput.png").display());
    Ok(())
}
