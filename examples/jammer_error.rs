//! The presets' designs scored with the jammer away from where they were designed for: EE
//! (mean, 5th percentile, minimum over uniform draws in a horizontal disc of radius R around
//! the assumed position) against R. Writes OUT/jammer_error.csv (R up to 20 m) and
//! OUT/jammer_error.png|svg (mean and 5th percentile against R on a log axis, 1 cm to 20 m).
//!
//! `cargo run --release --example jammer_error -- [--out OUT] [--samples SAMPLES]` (defaults:
//! results, 500).

use std::fmt::Write as _;

mod common;

use common::arguments;
use irs_uav::backend::cpu::CpuKernels;
use irs_uav::evaluate::jammer_error;
use irs_uav::reproduce::plots::{Curve, curves};
use irs_uav::{Scenario, SolveOptions, solve};

const RADII_M: [f64; 12] = [
    0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0,
];
/// The figure shows R up to this, on a log axis (R = 0 is the design's own EE, in the CSV).
const FIGURE_MAX_M: f64 = 20.0;

fn main() -> irs_uav::Result<()> {
    let (out, values) = arguments(&["samples"]);
    let samples: usize = values[0]
        .as_deref()
        .map_or(500, |s| s.parse().expect("SAMPLES is a count"));
    common::output_dir(&out)?;
    let mut csv = String::from(
        "setup,radius_m,samples,nominal_bits_per_j,mean_bits_per_j,p5_bits_per_j,min_bits_per_j,max_bits_per_j\n",
    );
    let mut figure = Vec::new();
    for (setup, preset) in [('a', "paper-a"), ('b', "paper-b")] {
        let scenario = Scenario::preset(preset)?;
        let design = solve(&scenario, &CpuKernels::new(), &SolveOptions::default())?.design;
        let (mut mean, mut p5) = (Vec::new(), Vec::new());
        for r in RADII_M {
            let rep = jammer_error(&scenario, &design, r, samples, 1)?;
            let _ = writeln!(
                csv,
                "{setup},{r},{samples},{},{},{},{},{}",
                rep.nominal_bits_per_j,
                rep.mean_bits_per_j,
                rep.p5_bits_per_j,
                rep.min_bits_per_j,
                rep.max_bits_per_j
            );
            println!(
                "setup ({setup}) R = {r:>5} m: mean {:.3}, 5th percentile {:.3}, min {:.3} kbit/J",
                rep.mean_bits_per_j / 1e3,
                rep.p5_bits_per_j / 1e3,
                rep.min_bits_per_j / 1e3
            );
            if r <= FIGURE_MAX_M {
                mean.push((r, rep.mean_bits_per_j / 1e3));
                p5.push((r, rep.p5_bits_per_j / 1e3));
            }
        }
        let curve = |stat: &str, points: Vec<(f64, f64)>, dashed| Curve {
            name: format!("setup ({setup}) design, {stat}"),
            setup,
            dashed,
            points,
            color: None,
        };
        figure.push(curve("mean", mean, false));
        figure.push(curve("5th percentile", p5, true));
    }
    std::fs::write(out.join("jammer_error.csv"), csv).map_err(|source| irs_uav::Error::Io {
        path: out.join("jammer_error.csv").display().to_string(),
        source,
    })?;
    let title =
        format!("EE when the jammer is up to R from its assumed position ({samples} draws)");
    curves(
        &out.join("jammer_error"),
        [
            &title,
            "jammer position error R (m, log scale)",
            "EE (kbit/J)",
        ],
        &figure,
        true,
    )?;
    println!("wrote {}", out.join("jammer_error.png").display());
    Ok(())
}
