//! The figures, each drawn once for PNG and once for SVG through the crate's one render
//! path ([`crate::plot::render()`]), titled, with labelled axes and units. Files are drawn
//! under a temporary name and renamed when complete.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::figure::PointResult;
use super::report::curve;
use crate::error::Result;
use crate::plot::legend::series_legend;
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

fn bounds(series: &[Series]) -> ((f64, f64), (f64, f64)) {
    padded_bounds(
        series
            .iter()
            .flat_map(|s| s.points.iter().map(|&(x, y)| (x, y, y))),
    )
}

fn line_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    legend: SeriesLabelPosition,
) -> DrawResult<DB> {
    let ((x0, x1), (y0, y1)) = bounds(series);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 15))
        .draw()?;
    for s in series {
        let color = s.color;
        let anno = if s.dashed {
            chart.draw_series(DashedLineSeries::new(
                s.points.iter().copied(),
                8,
                5,
                color.stroke_width(2),
            ))?
        } else {
            chart.draw_series(LineSeries::new(
                s.points.iter().copied(),
                color.stroke_width(2),
            ))?
        };
        // A dashed curve gets a dashed swatch: two strokes with a gap, instead of one.
        let (stop, restart) = if s.dashed { (8, 12) } else { (10, 10) };
        anno.label(s.name.clone()).legend(move |(x, y)| {
            EmptyElement::at((x, y))
                + PathElement::new(vec![(0, 0), (stop, 0)], color.stroke_width(2))
                + PathElement::new(vec![(restart, 0), (20, 0)], color.stroke_width(2))
        });
        if !s.dashed {
            chart.draw_series(s.points.iter().map(|&p| Circle::new(p, 3, color.filled())))?;
        }
    }
    series_legend(&mut chart, legend)
}

/// A single-panel figure: one [`line_chart`] on the whole picture.
struct LineFigure<'a> {
    title: &'a str,
    x_label: &'a str,
    y_label: &'a str,
    series: &'a [Series],
    legend: SeriesLabelPosition,
}

impl Figure for LineFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        line_chart(
            root,
            self.title,
            self.x_label,
            self.y_label,
            self.series,
            self.legend.clone(),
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
                dashed: false,
            });
        }
    }
    out
}

/// Fig. 3: throughput (Mbit), energy (J) and EE (kbit/J) against p_j, three panels, written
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
        let panels = root.split_evenly((1, 3));
        line_chart(
            &panels[0],
            "Fig. 3(a): throughput",
            "jammer power p_j (dBm)",
            "throughput (Mbit)",
            &self.thr,
            SeriesLabelPosition::UpperRight,
        )?;
        line_chart(
            &panels[1],
            "Fig. 3(b): UAV energy",
            "jammer power p_j (dBm)",
            "energy (J)",
            &self.energy,
            SeriesLabelPosition::MiddleRight,
        )?;
        line_chart(
            &panels[2],
            "Fig. 3(c): energy efficiency",
            "jammer power p_j (dBm)",
            "EE (kbit/J)",
            &self.ee,
            SeriesLabelPosition::UpperRight,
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
            title: "Fig. 4: EE versus the number of IRS elements (M_z = 10)",
            x_label: "IRS elements M",
            y_label: "EE (kbit/J)",
            series: &series,
            legend: SeriesLabelPosition::UpperLeft,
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
            x_label: "average device power p̄ (dBm)",
            y_label: "EE (kbit/J)",
            series: &series,
            legend: SeriesLabelPosition::UpperLeft,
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
    // The legend goes where the curves are low: right of falling ones, left of rising ones.
    let falling = series[0]
        .points
        .first()
        .zip(series[0].points.last())
        .is_some_and(|(a, b)| b.1 < a.1);
    let legend = if falling {
        SeriesLabelPosition::UpperRight
    } else {
        SeriesLabelPosition::UpperLeft
    };
    render_line(
        stem,
        &LineFigure {
            title,
            x_label,
            y_label: "EE (kbit/J)",
            series: &series,
            legend,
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
                dashed: false,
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
            legend: SeriesLabelPosition::MiddleRight,
        },
    )
}

fn draw_trajectories<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    res: &[PointResult],
) -> DrawResult<DB> {
    let a = Scenario::preset("paper-a").expect("preset");
    let b = Scenario::preset("paper-b").expect("preset");
    let mut chart = ChartBuilder::on(area)
        .caption("Fig. 2: UAV trajectories", ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d(-20.0..420.0, -20.0..230.0)?;
    chart
        .configure_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style(("sans-serif", 15))
        .draw()?;
    for r in res.iter().filter(|r| r.ok()) {
        let (color, name) = style(r.setup, r.irs);
        let pts: Vec<(f64, f64)> = r.trajectory.iter().map(|q| (q[0], q[1])).collect();
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))?
            .label(name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            });
        chart.draw_series(pts.iter().map(|&p| Circle::new(p, 2, color.filled())))?;
    }
    // The presets' one jammer each.
    let jammer_xy = |s: &Scenario| {
        let p = s.jammer_list()[0].position;
        (p[0], p[1])
    };
    let marks: Vec<((f64, f64), &str, RGBColor)> = vec![
        ((a.start[0], a.start[1]), "start", BLACK),
        ((a.end[0], a.end[1]), "end", BLACK),
        (
            (a.irs_position[0], a.irs_position[1]),
            "IRS",
            RGBColor(0, 140, 60),
        ),
        (jammer_xy(&a), "jammer (a)", RGBColor(0, 90, 200)),
        (jammer_xy(&b), "jammer (b)", RGBColor(200, 40, 30)),
    ];
    for (p, text, color) in marks {
        chart.draw_series(std::iter::once(Cross::new(p, 7, color.stroke_width(3))))?;
        chart.draw_series(std::iter::once(Text::new(
            text.to_string(),
            (p.0 + 4.0, p.1 + 6.0),
            ("sans-serif", 14).into_font().color(&color),
        )))?;
    }
    chart
        .draw_series(
            a.device_positions
                .iter()
                .map(|q| TriangleMarker::new((q[0], q[1]), 5, RGBColor(90, 90, 90).filled())),
        )?
        .label("devices")
        .legend(|(x, y)| TriangleMarker::new((x + 10, y), 5, RGBColor(90, 90, 90).filled()));
    series_legend(&mut chart, SeriesLabelPosition::UpperLeft)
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
            legend: SeriesLabelPosition::MiddleRight,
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
}

/// Where [`curves`] puts its legend: a corner the curves leave free.
#[derive(Clone, Copy, Debug)]
pub enum Legend {
    /// Upper right.
    UpperRight,
    /// Lower left.
    LowerLeft,
}

/// A titled single-panel line figure of `curves` (`labels`: title, x axis, y axis), written
/// to `stem`.png and `stem`.svg: for studies beyond the paper's sweeps (the examples use it).
pub fn curves(stem: &Path, labels: [&str; 3], curves: &[Curve], legend: Legend) -> Result<()> {
    let [title, x_label, y_label] = labels;
    let legend = match legend {
        Legend::UpperRight => SeriesLabelPosition::UpperRight,
        Legend::LowerLeft => SeriesLabelPosition::LowerLeft,
    };
    let series: Vec<Series> = curves
        .iter()
        .map(|c| Series {
            name: c.name.clone(),
            color: style(c.setup, true).0,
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
            legend,
        },
    )
}
