//! The figures, each drawn once for PNG and once for SVG through the crate's one render
//! path ([`crate::plot::render()`]), titled, with labelled axes and units. Files are drawn
//! under a temporary name and renamed when complete.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::figure::PointResult;
use super::report::curve;
use crate::error::Result;
use crate::plot::legend::{KeyEntry, Marker, decade_label, draw_marker, key_strip, tick_label};
use crate::plot::window::padded_bounds;
use crate::plot::{DrawResult, Figure, render};
use crate::scenario::Scenario;

/// Pixel size of single-panel figures.
pub const SIZE: (u32, u32) = (900, 600);
/// Pixel size of the three-panel Fig. 3.
pub const WIDE: (u32, u32) = (1500, 520);

fn style(setup: char, irs: bool) -> (RGBColor, &'static str) {
    let color = match (setup, irs) {
        ('a', true) => RGBColor(0, 90, 200),
        ('a', false) => RGBColor(120, 170, 240),
        (_, true) => RGBColor(200, 40, 30),
        (_, false) => RGBColor(240, 150, 120),
    };
    let name = match (setup, irs) {
        ('a', true) => "setup (a), with IRS",
        ('a', false) => "setup (a), w/o IRS",
        (_, true) => "setup (b), with IRS",
        (_, false) => "setup (b), w/o IRS",
    };
    (color, name)
}

struct Series {
    name: String,
    color: RGBColor,
    points: Vec<(f64, f64)>,
    dashed: bool,
}

/// The caption and tick sizes of every chart, in pixels.
const CAPTION_FONT: u32 = 26;
const TICK_FONT: u32 = 17;
const AXIS_FONT: u32 = 19;

/// Series `i`'s marker: every curve has its own shape besides its colour; dashed reference
/// levels (two points) have none.
fn marker_of(i: usize, s: &Series) -> Option<Marker> {
    (!s.dashed || s.points.len() > 2).then(|| Marker::nth(i))
}

/// The key of `series`, in their order, with the markers [`line_chart`] draws.
fn key_of(series: &[Series]) -> Vec<KeyEntry> {
    series
        .iter()
        .enumerate()
        .map(|(i, s)| KeyEntry {
            label: s.name.clone(),
            color: s.color,
            dashed: Some(s.dashed),
            marker: marker_of(i, s),
        })
        .collect()
}

fn bounds(series: &[Series]) -> ((f64, f64), (f64, f64)) {
    padded_bounds(
        series
            .iter()
            .flat_map(|s| s.points.iter().map(|&(x, y)| (x, y, y))),
    )
}

/// One chart of `series`, without a key (the figure draws one above its charts, outside
/// the data). An x axis whose points are all whole numbers gets whole-number ticks only; with
/// `log_x` the x axis is logarithmic (points at x ≤ 0 are left out) with decade ticks.
fn line_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    log_x: bool,
) -> DrawResult<DB> {
    let series: Vec<Series> = series
        .iter()
        .map(|s| Series {
            name: s.name.clone(),
            color: s.color,
            dashed: s.dashed,
            points: if log_x {
                s.points
                    .iter()
                    .filter(|p| p.0 > 0.0)
                    .map(|&(x, y)| (x.log10(), y))
                    .collect()
            } else {
                s.points.clone()
            },
        })
        .collect();
    let integer_x = !log_x
        && series
            .iter()
            .flat_map(|s| &s.points)
            .all(|p| p.0 == p.0.round());
    let ((x0, x1), (y0, y1)) = bounds(&series);
    let mut builder = ChartBuilder::on(area);
    if !title.is_empty() {
        builder.caption(title, ("sans-serif", CAPTION_FONT));
    }
    let mut chart = builder
        .margin(14)
        .x_label_area_size(55)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let x_format = move |v: &f64| {
        if log_x {
            decade_label(*v)
        } else {
            tick_label(*v, integer_x)
        }
    };
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", TICK_FONT))
        .axis_desc_style(("sans-serif", AXIS_FONT))
        .x_label_formatter(&x_format)
        .y_label_formatter(&|v| tick_label(*v, false))
        .draw()?;
    for (i, s) in series.iter().enumerate() {
        let color = s.color;
        if s.dashed {
            chart.draw_series(DashedLineSeries::new(
                s.points.iter().copied(),
                9,
                6,
                color.stroke_width(2),
            ))?;
        } else {
            chart.draw_series(LineSeries::new(
                s.points.iter().copied(),
                color.stroke_width(2),
            ))?;
        }
        if let Some(marker) = marker_of(i, s) {
            for &p in &s.points {
                draw_marker(chart.plotting_area(), p, marker, 9, color)?;
            }
        }
    }
    Ok(())
}

/// A single-panel figure: its key above one [`line_chart`].
struct LineFigure<'a> {
    title: &'a str,
    x_label: &'a str,
    y_label: &'a str,
    series: &'a [Series],
    log_x: bool,
}

impl Figure for LineFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let titled = root
            .margin(8, 0, 0, 0)
            .titled(self.title, ("sans-serif", CAPTION_FONT))?;
        let rest = key_strip(&titled, &key_of(self.series))?;
        line_chart(
            &rest,
            "",
            self.x_label,
            self.y_label,
            self.series,
            self.log_x,
        )
    }
}

/// Draws the single-panel `figure` into `stem`.png and `stem`.svg at [`SIZE`].
fn render_line(stem: &Path, figure: &LineFigure<'_>) -> Result<()> {
    render(stem, SIZE, figure)?;
    Ok(())
}

fn four_curves(res: &[PointResult], value: impl Fn(&PointResult) -> f64) -> Vec<Series> {
    let mut out = Vec::new();
    for setup in ['a', 'b'] {
        for irs in [true, false] {
            let (color, name) = style(setup, irs);
            let mut points: Vec<(f64, f64)> = res
                .iter()
                .filter(|r| r.setup == setup && r.irs == irs && r.ok())
                .map(|r| (r.x, value(r)))
                .collect();
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            out.push(Series {
                name: name.to_string(),
                color,
                points,
                dashed: !irs,
            });
        }
    }
    out
}

/// Fig. 3: throughput (Mbit), energy (J) and EE (kbit/J) against the jammer power, three panels, written
/// to `stem`.png and `stem`.svg.
pub fn fig3(res: &[PointResult], stem: &Path) -> Result<()> {
    let thr = four_curves(res, |r| r.throughput_bits / 1e6);
    let energy = four_curves(res, |r| r.energy_j);
    let ee = four_curves(res, |r| r.energy_efficiency_bits_per_j / 1e3);
    render(stem, WIDE, &Fig3Figure { thr, energy, ee })?;
    Ok(())
}

/// Fig. 3's three panels side by side: throughput, energy and EE, each four curves.
struct Fig3Figure {
    thr: Vec<Series>,
    energy: Vec<Series>,
    ee: Vec<Series>,
}

impl Figure for Fig3Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        // One title and one key for the three panels, whose curves are the same four.
        let titled = root.margin(8, 0, 0, 0).titled(
            "Fig. 3: throughput, energy and EE versus the jammer power",
            ("sans-serif", CAPTION_FONT),
        )?;
        let rest = key_strip(&titled, &key_of(&self.ee))?;
        let panels = rest.split_evenly((1, 3));
        line_chart(
            &panels[0],
            "(a) throughput",
            "jammer power (dBm)",
            "throughput (Mbit)",
            &self.thr,
            false,
        )?;
        line_chart(
            &panels[1],
            "(b) UAV energy",
            "jammer power (dBm)",
            "energy (J)",
            &self.energy,
            false,
        )?;
        line_chart(
            &panels[2],
            "(c) energy efficiency",
            "jammer power (dBm)",
            "EE (kbit/J)",
            &self.ee,
            false,
        )
    }
}

/// Fig. 4: EE (kbit/J) against M for both setups, the "w/o IRS" results as dashed
/// reference levels, written to `stem`.png and `stem`.svg.
pub fn fig4(res: &[PointResult], stem: &Path) -> Result<()> {
    let mut series = Vec::new();
    let (m0, m1) = res
        .iter()
        .filter(|r| r.irs)
        .fold((f64::MAX, f64::MIN), |(a, b), r| (a.min(r.x), b.max(r.x)));
    for setup in ['a', 'b'] {
        let (color, name) = style(setup, true);
        series.push(Series {
            name: name.into(),
            color,
            points: curve(res, setup, true)
                .into_iter()
                .map(|(x, y)| (x, y / 1e3))
                .collect(),
            dashed: false,
        });
        if let Some(level) = curve(res, setup, false).first() {
            let (color, name) = style(setup, false);
            series.push(Series {
                name: format!("{name} (reference)"),
                color,
                points: vec![(m0, level.1 / 1e3), (m1, level.1 / 1e3)],
                dashed: true,
            });
        }
    }
    render_line(
        stem,
        &LineFigure {
            title: "Fig. 4: EE versus the number of IRS elements (10 rows)",
            x_label: "IRS elements M",
            y_label: "EE (kbit/J)",
            series: &series,
            log_x: false,
        },
    )
}

/// Fig. 5: EE (kbit/J) against p̄, written to `stem`.png and `stem`.svg.
pub fn fig5(res: &[PointResult], stem: &Path) -> Result<()> {
    let series = four_curves(res, |r| r.energy_efficiency_bits_per_j / 1e3);
    render_line(
        stem,
        &LineFigure {
            title: "Fig. 5: EE versus average device power",
            x_label: "average power budget per device (dBm)",
            y_label: "EE (kbit/J)",
            series: &series,
            log_x: false,
        },
    )
}

/// A sweep in both IRS channel models, EE (kbit/J) against its x, per setup: the far-field
/// design as the far-field model scores it, the same design in the exact model (dashed), the
/// design optimized on the exact model, and w/o IRS where the sweep has it at several x.
/// Written to `stem`.png and `stem`.svg.
pub fn exact_model(res: &[PointResult], stem: &Path, title: &str, x_label: &str) -> Result<()> {
    use crate::scenario::IrsChannel::{FarField, NearField};
    let pick = |setup: char, irs: bool, channel, value: &dyn Fn(&PointResult) -> f64| {
        let mut points: Vec<(f64, f64)> = res
            .iter()
            .filter(|r| r.setup == setup && r.irs == irs && r.channel == channel && r.ok())
            .map(|r| (r.x, value(r) / 1e3))
            .collect();
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        points
    };
    let mut series = Vec::new();
    for setup in ['a', 'b'] {
        let (far_color, _) = style(setup, true);
        let exact_color = if setup == 'a' {
            RGBColor(0, 150, 70)
        } else {
            RGBColor(225, 130, 0)
        };
        let ee = |r: &PointResult| r.energy_efficiency_bits_per_j;
        let exact_ee = |r: &PointResult| r.exact_ee_bits_per_j;
        series.push(Series {
            name: format!("setup ({setup}), far-field design, far-field model"),
            color: far_color,
            points: pick(setup, true, FarField, &ee),
            dashed: false,
        });
        series.push(Series {
            name: format!("setup ({setup}), far-field design, exact model"),
            color: far_color,
            points: pick(setup, true, FarField, &exact_ee),
            dashed: true,
        });
        series.push(Series {
            name: format!("setup ({setup}), optimized on the exact model"),
            color: exact_color,
            points: pick(setup, true, NearField, &ee),
            dashed: false,
        });
        let without = pick(setup, false, FarField, &ee);
        if without.len() > 1 {
            series.push(Series {
                name: format!("setup ({setup}), w/o IRS"),
                color: style(setup, false).0,
                points: without,
                dashed: false,
            });
        }
    }
    render_line(
        stem,
        &LineFigure {
            title,
            x_label,
            y_label: "EE (kbit/J)",
            series: &series,
            log_x: false,
        },
    )
}

/// EE (kbit/J) against iteration for each successful Fig. 2 solve, written to `stem`.png and
/// `stem`.svg.
pub fn convergence(res: &[PointResult], stem: &Path) -> Result<()> {
    let series: Vec<Series> = res
        .iter()
        .filter(|r| r.ok())
        .map(|r| {
            let (color, name) = style(r.setup, r.irs);
            Series {
                name: name.into(),
                color,
                points: r
                    .history_ee
                    .iter()
                    .enumerate()
                    .map(|(i, ee)| (i as f64, ee / 1e3))
                    .collect(),
                dashed: !r.irs,
            }
        })
        .collect();
    render_line(
        stem,
        &LineFigure {
            title: "Convergence of the alternating optimization",
            x_label: "iteration",
            y_label: "EE (kbit/J)",
            series: &series,
            log_x: false,
        },
    )
}

fn draw_trajectories<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    res: &[PointResult],
) -> DrawResult<DB> {
    let a = Scenario::preset("paper-a").expect("preset");
    let b = Scenario::preset("paper-b").expect("preset");
    let designs: Vec<&PointResult> = res.iter().filter(|r| r.ok()).collect();
    // The map's nodes are in the key with their markers, not labelled on the map, where the
    // IRS and setup (b)'s jammer sit 5 m apart.
    let jammer_xy = |s: &Scenario| {
        let p = s.jammer_list()[0].position;
        (p[0], p[1])
    };
    let grey = RGBColor(90, 90, 90);
    let nodes: Vec<((f64, f64), &str, Marker, RGBColor)> = vec![
        ((a.start[0], a.start[1]), "start", Marker::Ring, BLACK),
        ((a.end[0], a.end[1]), "end", Marker::Box, BLACK),
        (
            (a.irs_position[0], a.irs_position[1]),
            "IRS",
            Marker::Square,
            RGBColor(0, 140, 60),
        ),
        (
            jammer_xy(&a),
            "jammer (a)",
            Marker::Cross,
            RGBColor(0, 90, 200),
        ),
        (
            jammer_xy(&b),
            "jammer (b)",
            Marker::Cross,
            RGBColor(200, 40, 30),
        ),
    ];
    let mut key: Vec<KeyEntry> = designs
        .iter()
        .map(|r| {
            let (color, name) = style(r.setup, r.irs);
            KeyEntry {
                label: name.into(),
                color,
                dashed: Some(!r.irs),
                marker: None,
            }
        })
        .collect();
    key.push(KeyEntry {
        label: "devices".into(),
        color: grey,
        dashed: None,
        marker: Some(Marker::Triangle),
    });
    key.extend(nodes.iter().map(|&(_, label, marker, color)| KeyEntry {
        label: label.into(),
        color,
        dashed: None,
        marker: Some(marker),
    }));
    let titled = area
        .margin(8, 0, 0, 0)
        .titled("Fig. 2: UAV trajectories", ("sans-serif", CAPTION_FONT))?;
    let area = key_strip(&titled, &key)?;
    let mut chart = ChartBuilder::on(&area)
        .margin(14)
        .x_label_area_size(55)
        .y_label_area_size(70)
        .build_cartesian_2d(-20.0..420.0, -20.0..230.0)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style(("sans-serif", TICK_FONT))
        .axis_desc_style(("sans-serif", AXIS_FONT))
        .x_label_formatter(&|v| tick_label(*v, false))
        .y_label_formatter(&|v| tick_label(*v, false))
        .draw()?;
    for r in &designs {
        let (color, _) = style(r.setup, r.irs);
        let pts: Vec<(f64, f64)> = r.trajectory.iter().map(|q| (q[0], q[1])).collect();
        if r.irs {
            chart.draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))?;
        } else {
            chart.draw_series(DashedLineSeries::new(
                pts.iter().copied(),
                9,
                6,
                color.stroke_width(2),
            ))?;
        }
    }
    for q in &a.device_positions {
        draw_marker(
            chart.plotting_area(),
            (q[0], q[1]),
            Marker::Triangle,
            10,
            grey,
        )?;
    }
    for (p, _, marker, color) in nodes {
        draw_marker(chart.plotting_area(), p, marker, 12, color)?;
    }
    Ok(())
}

/// Fig. 2: the optimized trajectories (x–y plane) with the devices, jammers and IRS, written
/// to `stem`.png and `stem`.svg.
pub fn trajectories(res: &[PointResult], stem: &Path) -> Result<()> {
    render(stem, SIZE, &TrajectoriesFigure { res })?;
    Ok(())
}

/// Fig. 2 on the whole picture ([`draw_trajectories`]).
struct TrajectoriesFigure<'a> {
    res: &'a [PointResult],
}

impl Figure for TrajectoriesFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        draw_trajectories(root, self.res)
    }
}

/// EE (kbit/J) against the phase-shifter resolution b for both setups, each with its
/// continuous-phase EE (the sweep's x = 0 point) as a dashed line, written to `stem`.png and
/// `stem`.svg.
pub fn phase_bits(res: &[PointResult], stem: &Path) -> Result<()> {
    let mut series = Vec::new();
    for setup in ['a', 'b'] {
        let (color, name) = style(setup, true);
        let ok = |r: &&PointResult| r.setup == setup && r.irs && r.ok();
        let mut points: Vec<(f64, f64)> = res
            .iter()
            .filter(ok)
            .filter(|r| r.x >= 1.0)
            .map(|r| (r.x, r.energy_efficiency_bits_per_j / 1e3))
            .collect();
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        if let Some(c) = res.iter().filter(ok).find(|r| r.x == 0.0) {
            let level = c.energy_efficiency_bits_per_j / 1e3;
            series.push(Series {
                name: format!("{name}, continuous phases"),
                color,
                points: vec![(1.0, level), (8.0, level)],
                dashed: true,
            });
        }
        series.push(Series {
            name: format!("{name}, b-bit phases"),
            color,
            points,
            dashed: false,
        });
    }
    render_line(
        stem,
        &LineFigure {
            title: "EE versus the IRS phase-shifter resolution",
            x_label: "phase bits b",
            y_label: "EE (kbit/J)",
            series: &series,
            log_x: false,
        },
    )
}

/// The practical phase-shift model: EE against β_min, per setup, for the design optimized
/// under the law (solid) and the ideal design scored under it (dashed).
pub fn practical(res: &[PointResult], stem: &Path) -> Result<()> {
    let mut series = Vec::new();
    for setup in ['a', 'b'] {
        let (color, name) = style(setup, true);
        for (ideal, label) in [(false, "optimized under the law"), (true, "ideal design")] {
            let mut points: Vec<(f64, f64)> = res
                .iter()
                .filter(|r| r.setup == setup && r.ideal_design == ideal && r.ok())
                .map(|r| (r.x, r.energy_efficiency_bits_per_j / 1e3))
                .collect();
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            series.push(Series {
                name: format!("{name}, {label}"),
                color,
                points,
                dashed: ideal,
            });
        }
    }
    render_line(
        stem,
        &LineFigure {
            title: "EE versus the smallest reflection amplitude (practical model)",
            x_label: "smallest amplitude β_min",
            y_label: "EE (kbit/J)",
            series: &series,
            log_x: false,
        },
    )
}

/// The robust figure: each design's out-of-sample mean EE (solid) and 5th percentile
/// (dashed) against the jammer-position error R (log axis), both setups; the colour is the
/// design (nominal, mean-robust, worst-robust), the marker the curve.
pub fn robust(res: &[PointResult], stem: &Path) -> Result<()> {
    use crate::scenario::RobustObjective as O;
    let mut series = Vec::new();
    for setup in ['a', 'b'] {
        for (objective, color, shade) in [
            (O::Nominal, RGBColor(90, 90, 90), RGBColor(160, 160, 160)),
            (O::Mean, RGBColor(0, 90, 200), RGBColor(120, 170, 240)),
            (O::Worst, RGBColor(200, 40, 30), RGBColor(240, 150, 120)),
        ] {
            let ours = |r: &&PointResult| r.setup == setup && r.objective == objective && r.ok();
            let stat = |f: fn(&PointResult) -> Option<f64>| {
                let mut points: Vec<(f64, f64)> = res
                    .iter()
                    .filter(ours)
                    .filter_map(|r| f(r).map(|v| (r.x, v / 1e3)))
                    .collect();
                points.sort_by(|a, b| a.0.total_cmp(&b.0));
                points
            };
            series.push(Series {
                name: format!("({setup}) {objective}: mean"),
                color: if setup == 'a' { shade } else { color },
                points: stat(|r| r.jammer_error_mean_bits_per_j),
                dashed: false,
            });
            series.push(Series {
                name: format!("({setup}) {objective}: 5th pct"),
                color: if setup == 'a' { shade } else { color },
                points: stat(|r| r.jammer_error_p5_bits_per_j),
                dashed: true,
            });
        }
    }
    render_line(
        stem,
        &LineFigure {
            title: "Out-of-sample EE against the jammer-position error",
            x_label: "jammer-position error R (m)",
            y_label: "EE (kbit/J)",
            series: &series,
            log_x: true,
        },
    )
}

/// One curve of [`curves`]: its legend name, the setup whose colour it takes, and whether it
/// is dashed (a reference or a secondary statistic).
#[derive(Clone, Debug)]
pub struct Curve {
    /// Legend text.
    pub name: String,
    /// `'a'` or `'b'`: the colour of that setup's IRS curves.
    pub setup: char,
    /// Drawn dashed, without markers.
    pub dashed: bool,
    /// The (x, y) points, in x order.
    pub points: Vec<(f64, f64)>,
    /// A colour of its own instead of the setup's (`None`: the setup's).
    pub color: Option<RGBColor>,
}

/// A titled single-panel line figure of `curves` (`labels`: title, x axis, y axis), written
/// to `stem`.png and `stem`.svg, its key above the chart: for studies beyond the paper's
/// sweeps (the examples use it). With `log_x` the x axis is logarithmic.
pub fn curves(stem: &Path, labels: [&str; 3], curves: &[Curve], log_x: bool) -> Result<()> {
    let [title, x_label, y_label] = labels;
    let series: Vec<Series> = curves
        .iter()
        .map(|c| Series {
            name: c.name.clone(),
            color: c.color.unwrap_or_else(|| style(c.setup, true).0),
            points: c.points.clone(),
            dashed: c.dashed,
        })
        .collect();
    render_line(
        stem,
        &LineFigure {
            title,
            x_label,
            y_label,
            series: &series,
            log_x,
        },
    )
}
