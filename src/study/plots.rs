//! A study's pictures: for each numeric swept key, the EE's mean against that key with the
//! 5th–95th percentile band, one curve per design, over the drops and the other swept keys'
//! values (`ee_vs_<key>.png|svg`).

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::file::DesignKind;
use super::results::Results;
use super::stats::Band;
use crate::error::Result;
use crate::plot::legend::{KeyEntry, Marker, draw_marker, key_strip, tick_label};
use crate::plot::window::padded_bounds;
use crate::plot::{DrawResult, Figure, render};

/// Pixel size of a study's plots.
pub const SIZE: (u32, u32) = (900, 600);

/// One design's curve: (x, band of the EE in kbit/J) by increasing x.
struct Curve {
    design: DesignKind,
    points: Vec<(f64, Band)>,
}

fn color(design: DesignKind) -> RGBColor {
    match design {
        DesignKind::Irs => RGBColor(0, 90, 200),
        DesignKind::NoIrs => RGBColor(200, 40, 30),
        DesignKind::Straight => RGBColor(30, 150, 60),
        DesignKind::RandomPhases => RGBColor(150, 60, 170),
        DesignKind::IrsNearField => RGBColor(230, 140, 20),
        DesignKind::IrsIdealDesign => RGBColor(90, 90, 90),
    }
}

/// The curves of key `k`: at each of its values, the band of every successful EE of the
/// design there (all drops, all values of the other keys).
fn curves(results: &Results, k: usize) -> Vec<Curve> {
    // Each successful EE (kbit/J) by design and by the point's value of key k, gathered in
    // one pass over the rows.
    let mut by_x: Vec<(DesignKind, f64, f64)> = (results.rows.iter())
        .filter(|r| r.error.is_none())
        .filter_map(|r| {
            let x = results.numeric(r.point, k)?;
            Some((r.design, x, r.energy_efficiency_bits_per_j? / 1e3))
        })
        .collect();
    by_x.sort_by(|a, b| a.1.total_cmp(&b.1));
    let curve = |design: DesignKind| {
        let mut points = Vec::new();
        let mine: Vec<(f64, f64)> = (by_x.iter())
            .filter(|(d, _, _)| *d == design)
            .map(|&(_, x, ee)| (x, ee))
            .collect();
        for group in mine.chunk_by(|a, b| a.0 == b.0) {
            let ee: Vec<f64> = group.iter().map(|(_, ee)| *ee).collect();
            if let Some(b) = Band::of(&ee) {
                points.push((group[0].0, b));
            }
        }
        Curve { design, points }
    };
    results.designs.iter().map(|&d| curve(d)).collect()
}

fn bounds(curves: &[Curve]) -> ((f64, f64), (f64, f64)) {
    padded_bounds(
        curves
            .iter()
            .flat_map(|c| c.points.iter().map(|(x, b)| (*x, b.p5, b.p95))),
    )
}

/// The key of `curves`: each design's colour, line and marker.
fn key_of(curves: &[Curve]) -> Vec<KeyEntry> {
    curves
        .iter()
        .enumerate()
        .map(|(i, c)| KeyEntry {
            label: format!("{} (mean, 5–95 %)", c.design.name()),
            color: color(c.design),
            dashed: Some(false),
            marker: Some(Marker::nth(i)),
        })
        .collect()
}

fn band_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    key: &str,
    curves: &[Curve],
) -> DrawResult<DB> {
    let ((x0, x1), (y0, y1)) = bounds(curves);
    let integer_x = curves
        .iter()
        .flat_map(|c| &c.points)
        .all(|(x, _)| *x == x.round());
    let mut chart = ChartBuilder::on(area)
        .margin(14)
        .x_label_area_size(55)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(key)
        .y_desc("energy efficiency (kbit/J)")
        .label_style(("sans-serif", 17))
        .axis_desc_style(("sans-serif", 19))
        .x_label_formatter(&|v| tick_label(*v, integer_x))
        .y_label_formatter(&|v| tick_label(*v, false))
        .draw()?;
    for (i, c) in curves.iter().enumerate() {
        let col = color(c.design);
        let mut outline: Vec<(f64, f64)> = c.points.iter().map(|(x, b)| (*x, b.p95)).collect();
        outline.extend(c.points.iter().rev().map(|(x, b)| (*x, b.p5)));
        chart.draw_series(std::iter::once(Polygon::new(
            outline,
            col.mix(0.18).filled(),
        )))?;
        let mean: Vec<(f64, f64)> = c.points.iter().map(|(x, b)| (*x, b.mean)).collect();
        chart.draw_series(LineSeries::new(mean.iter().copied(), col.stroke_width(2)))?;
        for &p in &mean {
            draw_marker(chart.plotting_area(), p, Marker::nth(i), 9, col)?;
        }
    }
    Ok(())
}

/// The plot of one swept key: its title and key above a [`band_chart`].
struct BandFigure<'a> {
    title: &'a str,
    key: &'a str,
    curves: &'a [Curve],
}

impl Figure for BandFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let titled = root
            .margin(8, 0, 0, 0)
            .titled(self.title, ("sans-serif", 22))?;
        let rest = key_strip(&titled, &key_of(self.curves))?;
        band_chart(&rest, self.key, self.curves)
    }
}

/// The file stem of key `key`'s plot: `ee_vs_<key>`, dots made underscores.
pub fn stem(key: &str) -> String {
    let safe: String = key
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    format!("ee_vs_{safe}")
}

/// Draws `ee_vs_<key>.png|svg` in `out` for every swept key whose values are numbers;
/// returns the paths written.
pub fn write_all(results: &Results, out: &Path) -> Result<Vec<PathBuf>> {
    let mut written = Vec::new();
    for (k, key) in results.keys.iter().enumerate() {
        if results.grid[k].iter().any(|v| v.as_f64().is_none()) {
            continue;
        }
        let curves = curves(results, k);
        let over = match (results.drop_count, results.keys.len()) {
            (0, 1) => "one solve per point".to_string(),
            (0, _) => "over the other swept keys".to_string(),
            (d, 1) => format!("over {d} drops"),
            (d, _) => format!("over {d} drops and the other swept keys"),
        };
        let title = format!("{}: EE against {key} ({over})", results.name);
        let path = out.join(stem(key));
        let figure = BandFigure {
            title: &title,
            key,
            curves: &curves,
        };
        written.extend(render(&path, SIZE, &figure)?);
    }
    Ok(written)
}
