//! The presets' designs scored with the jammer away from where they were designed for: EE
//! (mean, 5th percentile, minimum over uniform draws in a horizontal disc of radius R around
//! the assumed position) against R. Writes OUT/jammer_error.csv (R up to 20 m) and
//! OUT/jammer_error.png|svg (mean and 5th percentile, R up to 1 m = 5 wavelengths).
//!
//! `cargo run --release --example jammer_error -- [OUT] [SAMPLES]` (defaults: results, 500).

use std::fmt::Write as _;
use std::path::PathBuf;

use irs_uav::backend::cpu::CpuKernels;
use irs_uav::evaluate::jammer_error;
use irs_uav::reproduce::plots::{Curve, Legend, curves};
use irs_uav::{Scenario, SolveOptions, solve};

const RADII_M: [f64; 12] = [
    0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0,
];
/// The figure shows R up to this (5 wavelengths), where the EE changes; the CSV has all.
const FIGURE_MAX_M: f64 = 1.0;

fn main() -> irs_uav::Result<()> {
    let mut args = std::env::args().skip(1);
    let out = PathBuf::from(args.next().unwrap_or_else(|| "results".into()));
    let samples: usize = args
        .next()
        .map_or(500, |s| s.parse().expect("SAMPLES is a count"));
    std::fs::create_dir_all(&out).map_err(|source| irs_uav::Error::Io {
        path: out.display().to_string(),
        source,
    })?;
    let mut csv = String::from(
        "setup,radius_m,samples,nominal_bits_per_j,mean_bits_per_j,p5_bits_per_j,min_bits_per_j,max_bits_per_j\n",
    );
    let mut figure = Vec::new();
    for (setup, preset) in [('a', "paper-a"), ('b', "paper-b")] {
        let scenario = Scenario::preset(preset)?;
        let design = solve(&scenario, &CpuKernels, &SolveOptions::default())?.design;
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
        [&title, "jammer position error R (m)", "EE (kbit/J)"],
        &figure,
        Legend::UpperRight,
    )?;
    println!("wrote {}", out.join("jammer_error.png").display());
    Ok(())
}
