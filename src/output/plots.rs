//! The pictures of one solve, each drawn once for PNG and once for SVG (plotters):
//!
//! - `trajectory.{png,svg}`: the top view of the flight, each slot's segment coloured by the
//!   device scheduled in it, with the devices, the IRS, the jammer, start and end, a zoom on
//!   the devices and the UAV's speed per slot;
//! - `slots.{png,svg}`: SINR, data and transmit power of the scheduled device, per slot.
//!
//! Files are drawn under a temporary name and renamed when complete, so a failure never
//! leaves a half-written picture.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::backend::cpu::channel_gain;
use crate::error::{Error, Result};
use crate::model::Links;
use crate::scenario::Scenario;
use crate::solve::Solution;

/// Pixel size of `trajectory.{png,svg}`.
pub const TRAJECTORY_SIZE: (u32, u32) = (1000, 800);
/// Pixel size of `slots.{png,svg}`.
pub const SLOTS_SIZE: (u32, u32) = (1000, 800);
/// At most this many slots are drawn; above it every `stride`-th slot is.
const MAX_DRAWN_SLOTS: usize = 4000;
/// Devices are labelled one by one up to this many.
const MAX_LABELLED_DEVICES: usize = 40;

/// Device colours (Tableau 10 with its grey replaced by navy); device k gets `k % 10`.
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(0, 0, 128),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];
/// Colour of a slot with no valid device scheduled.
const UNSCHEDULED: RGBColor = RGBColor(170, 170, 170);

/// The result of a drawing step on backend `DB`.
type Drawn<T, DB> = std::result::Result<T, DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;
type DrawResult<DB> = Drawn<(), DB>;
type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
type Window = ((f64, f64), (f64, f64));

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

// ---------------------------------------------------------------------------------------
// Data

/// The per-slot quantities of the drawn slots (all of them up to [`MAX_DRAWN_SLOTS`]).
struct SlotSeries {
    /// N, the number of slots.
    slots: usize,
    /// Every `stride`-th slot is drawn.
    stride: usize,
    /// The drawn slot indices.
    drawn: Vec<usize>,
    /// The scheduled device of each drawn slot (None: no valid device).
    device: Vec<Option<usize>>,
    speed_mps: Vec<f64>,
    sinr_db: Vec<f64>,
    sinr_clamped: Vec<bool>,
    mbit: Vec<f64>,
    power_dbm: Vec<f64>,
    power_clamped: Vec<bool>,
}

impl SlotSeries {
    fn new(solution: &Solution) -> SlotSeries {
        let d = &solution.design;
        let scenario = &solution.scenario;
        let slots = d.schedule.len().min(d.trajectory.len().saturating_sub(1));
        let stride = slots.div_ceil(MAX_DRAWN_SLOTS).max(1);
        let drawn: Vec<usize> = (0..slots).step_by(stride).collect();
        let device: Vec<Option<usize>> = drawn
            .iter()
            .map(|&n| Some(d.schedule[n]).filter(|&k| k < d.power_w.len()))
            .collect();
        let speed_mps = drawn
            .iter()
            .map(|&n| {
                crate::scenario::distance(&d.trajectory[n], &d.trajectory[n + 1]) / scenario.slot_s
            })
            .collect();
        let power_w: Vec<f64> = drawn
            .iter()
            .zip(&device)
            .map(|(&n, k)| k.map_or(0.0, |k| d.power_w[k][n]))
            .collect();
        let sinr = slot_sinr(solution, &drawn, &device, &power_w);
        let mbit = sinr
            .iter()
            .map(|&s| crate::model::metrics::slot_bits(scenario, s) / 1e6)
            .collect();
        let (sinr_db, sinr_clamped) = clamp_db(sinr.iter().map(|&s| 10.0 * s.log10()).collect());
        let (power_dbm, power_clamped) =
            clamp_db(power_w.iter().map(|&p| 10.0 * (p * 1e3).log10()).collect());
        SlotSeries {
            slots,
            stride,
            drawn,
            device,
            speed_mps,
            sinr_db,
            sinr_clamped,
            mbit,
            power_dbm,
            power_clamped,
        }
    }

    /// The x position (slot axis) of the middle of drawn slot `i`.
    fn mid(&self, i: usize) -> f64 {
        self.drawn[i] as f64 + 0.5 * self.stride as f64
    }
}

/// The exact f64 SINR of the scheduled device in each of `drawn` slots (0 where none is),
/// from the f64 channel-gain kernel the solver reports with.
fn slot_sinr(
    solution: &Solution,
    drawn: &[usize],
    device: &[Option<usize>],
    power_w: &[f64],
) -> Vec<f64> {
    let d = &solution.design;
    let links = Links::new(&solution.scenario);
    let positions: Vec<[f64; 3]> = drawn.iter().map(|&n| d.trajectory[n + 1]).collect();
    let phases: Vec<Vec<f64>> = drawn
        .iter()
        .map(|&n| d.irs_phases_rad.get(n).cloned().unwrap_or_default())
        .collect();
    let gains = channel_gain::channel_gains(&links, &positions, &phases);
    device
        .iter()
        .zip(power_w)
        .enumerate()
        .map(|(i, (k, &p))| match *k {
            Some(k) => links.sinr(p, gains.device[k][i], gains.jamming_w(&links, i)),
            None => 0.0,
        })
        .collect()
}

/// dB values with the non-finite ones (a zero SINR or power) replaced by a floor 10 dB below
/// the lowest finite one; the flags mark the replaced values.
fn clamp_db(values: Vec<f64>) -> (Vec<f64>, Vec<bool>) {
    let lowest = values
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(f64::INFINITY, f64::min);
    let floor = if lowest.is_finite() {
        lowest - 10.0
    } else {
        -100.0
    };
    let clamped: Vec<bool> = values.iter().map(|v| !v.is_finite()).collect();
    let values = values
        .into_iter()
        .map(|v| if v.is_finite() { v } else { floor })
        .collect();
    (values, clamped)
}

fn device_color(device: Option<usize>) -> RGBColor {
    device.map_or(UNSCHEDULED, |k| PALETTE[k % PALETTE.len()])
}

/// One legend entry per device colour: the colour and the devices that wear it.
fn legend_entries(devices: usize, scheduled: &[Option<usize>]) -> Vec<(RGBColor, String)> {
    let mut entries: Vec<(RGBColor, String)> = (0..devices.min(PALETTE.len()))
        .map(|c| {
            let names: Vec<String> = (c..devices)
                .step_by(PALETTE.len())
                .take(3)
                .map(|k| format!("D{k}"))
                .collect();
            let more = if devices > c + 3 * PALETTE.len() {
                ", …"
            } else {
                ""
            };
            let never = if devices <= PALETTE.len() && !scheduled.contains(&Some(c)) {
                " (never scheduled)"
            } else {
                ""
            };
            (PALETTE[c], format!("{}{more}{never}", names.join(", ")))
        })
        .collect();
    if scheduled.iter().any(Option::is_none) {
        entries.push((UNSCHEDULED, "none".into()));
    }
    entries
}

/// The smallest box holding `points`, padded by `pad` of its size (at least `min_pad`).
fn bounds(points: impl IntoIterator<Item = (f64, f64)>, pad: f64, min_pad: f64) -> Window {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in points {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        return ((0.0, 1.0), (0.0, 1.0));
    }
    let grow = |a: f64, b: f64| {
        let d = ((b - a) * pad).max(min_pad);
        (a - d, b + d)
    };
    (grow(x0, x1), grow(y0, y1))
}

/// Widens the narrower side of `window` so that one metre spans as many pixels in x as in y
/// on a plotting area of `pixels`.
fn equal_aspect(window: Window, pixels: (u32, u32)) -> Window {
    let ((x0, x1), (y0, y1)) = window;
    let (w, h) = (pixels.0.max(1) as f64, pixels.1.max(1) as f64);
    let per_px = ((x1 - x0) / w).max((y1 - y0) / h);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (hx, hy) = (0.5 * per_px * w, 0.5 * per_px * h);
    ((cx - hx, cx + hx), (cy - hy, cy + hy))
}

/// The part of the segment a–b inside `window` (Liang–Barsky), if any.
fn clip(a: (f64, f64), b: (f64, f64), window: Window) -> Option<((f64, f64), (f64, f64))> {
    let ((x0, x1), (y0, y1)) = window;
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - x0),
        (dx, x1 - a.0),
        (-dy, a.1 - y0),
        (dy, y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else if p < 0.0 {
            t0 = t0.max(q / p);
        } else {
            t1 = t1.min(q / p);
        }
    }
    (t0 <= t1).then_some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
}

fn inside(p: (f64, f64), window: Window) -> bool {
    let ((x0, x1), (y0, y1)) = window;
    (x0..=x1).contains(&p.0) && (y0..=y1).contains(&p.1)
}

fn xy(q: &[f64; 3]) -> (f64, f64) {
    (q[0], q[1])
}

// ---------------------------------------------------------------------------------------
// Rendering

/// A figure whose drawing code is generic over the backend (PNG and SVG).
trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

/// Registers the embedded DejaVu Sans as plotters' "sans-serif" once per process, so that
/// drawing text needs no system font library (plotters' `ab_glyph` path). Every figure of
/// the crate (these and `reproduce`'s) calls it before drawing.
pub(crate) fn register_fonts() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // A valid TrueType file shipped inside the `dejavu` crate: this cannot fail at run
        // time, and a failure would show as missing text, not a crash.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// A drawing error on `path`.
pub(crate) fn plot_error(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Plot {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

fn draw_root<DB: DrawingBackend, F: Figure>(
    root: &DrawingArea<DB, Shift>,
    figure: &F,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    figure.draw(root)?;
    root.present()
}

/// Draws `figure` into `<stem>.png` and `<stem>.svg`, each under a temporary name renamed
/// when complete; returns both paths.
fn render<F: Figure>(stem: &Path, size: (u32, u32), figure: &F) -> Result<Vec<PathBuf>> {
    register_fonts();
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    let png_tmp = stem.with_extension("tmp.png");
    let svg_tmp = stem.with_extension("tmp.svg");
    let drawn = draw_root(
        &BitMapBackend::new(&png_tmp, size).into_drawing_area(),
        figure,
    );
    finish(drawn, &png_tmp, &png)?;
    let drawn = draw_root(&SVGBackend::new(&svg_tmp, size).into_drawing_area(), figure);
    finish(drawn, &svg_tmp, &svg)?;
    Ok(vec![png, svg])
}

/// Renames a completed drawing into place, or removes what a failed one left.
fn finish(
    drawn: std::result::Result<(), impl std::fmt::Display>,
    tmp: &Path,
    path: &Path,
) -> Result<()> {
    if let Err(e) = drawn {
        let _ = std::fs::remove_file(tmp);
        return Err(plot_error(path, e));
    }
    std::fs::rename(tmp, path).map_err(|source| Error::Io {
        path: path.display().to_string(),
        source,
    })
}

fn font(size: u32) -> TextStyle<'static> {
    ("sans-serif", size).into_font().color(&BLACK)
}

/// A chart with the house margins and label areas.
fn build_chart<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    window: Window,
) -> Drawn<Chart<'a, DB>, DB> {
    let ((x0, x1), (y0, y1)) = window;
    ChartBuilder::on(area)
        .margin(6)
        .margin_right(18)
        .x_label_area_size(42)
        .y_label_area_size(66)
        .build_cartesian_2d(x0..x1, y0..y1)
}

/// A chart whose window is widened to equal metres per pixel in x and y.
fn build_map<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    window: Window,
) -> Drawn<Chart<'a, DB>, DB> {
    // Building a chart draws nothing; the first one only measures the plotting area.
    let pixels = build_chart(area, window)?.plotting_area().dim_in_pixel();
    build_chart(area, equal_aspect(window, pixels))
}

/// A tick label: integers without a decimal point, others with up to three decimals.
fn tick(v: &f64) -> String {
    let v = if v.abs() < 1e-9 { 0.0 } else { *v };
    if (v - v.round()).abs() < 1e-9 * v.abs().max(1.0) {
        format!("{v:.0}")
    } else {
        let text = format!("{v:.3}");
        text.trim_end_matches('0').to_string()
    }
}

fn draw_mesh<DB: DrawingBackend>(chart: &mut Chart<'_, DB>, x: &str, y: &str) -> DrawResult<DB> {
    draw_mesh_with(chart, x, y, 10)
}

fn draw_mesh_with<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    x: &str,
    y: &str,
    x_ticks: usize,
) -> DrawResult<DB> {
    chart
        .configure_mesh()
        .x_labels(x_ticks)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .x_desc(x)
        .y_desc(y)
        .label_style(font(14))
        .axis_desc_style(font(15))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
}

fn legend_style() -> TextStyle<'static> {
    font(15).pos(Pos::new(HPos::Left, VPos::Center))
}

/// Where the legend's entries go (their swatches' left ends, relative to the strip) after
/// the intro text, wrapping at the area's width; and the strip's height.
fn legend_layout<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    intro: &str,
    entries: &[(RGBColor, String)],
) -> Drawn<(Vec<(i32, i32)>, u32), DB> {
    const ROW: i32 = 25;
    let style = legend_style();
    let width = area.dim_in_pixel().0 as i32;
    let (mut x, mut y) = (
        14 + area.estimate_text_size(intro, &style)?.0 as i32 + 16,
        12,
    );
    let mut at = Vec::with_capacity(entries.len());
    for (_, label) in entries {
        let w = area.estimate_text_size(label, &style)?.0 as i32 + 34;
        if x + w > width - 10 {
            (x, y) = (40, y + ROW);
        }
        at.push((x, y));
        x += w + 14;
    }
    Ok((at, (y + ROW) as u32))
}

/// Splits the legend strip off the top of `area`, draws it (one swatch per device colour)
/// and returns the rest.
fn with_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    intro: &str,
    entries: &[(RGBColor, String)],
) -> Drawn<DrawingArea<DB, Shift>, DB> {
    let (at, height) = legend_layout(area, intro, entries)?;
    let (strip, rest) = area.split_vertically(height);
    let style = legend_style();
    strip.draw(&Text::new(intro.to_string(), (14, 12), style.clone()))?;
    for ((color, label), &(x, y)) in entries.iter().zip(&at) {
        strip.draw(&PathElement::new(
            vec![(x, y), (x + 26, y)],
            color.stroke_width(5),
        ))?;
        strip.draw(&Text::new(label.clone(), (x + 32, y), style.clone()))?;
    }
    Ok(rest)
}

/// A label `text` beside `p`, offset `(dx, dy)` pixels, anchored at `pos`.
fn label<DB: DrawingBackend>(
    chart: &Chart<'_, DB>,
    p: (f64, f64),
    text: &str,
    offset: (i32, i32),
    pos: Pos,
) -> DrawResult<DB> {
    chart
        .plotting_area()
        .draw(&(EmptyElement::at(p) + Text::new(text.to_string(), offset, font(14).pos(pos))))
}

/// A label placed outward vertically and inward horizontally of the window's centre, so it
/// stays inside the plot.
fn label_site<DB: DrawingBackend>(
    chart: &Chart<'_, DB>,
    window: Window,
    p: (f64, f64),
    text: &str,
) -> DrawResult<DB> {
    let (cx, cy) = (
        0.5 * (window.0.0 + window.0.1),
        0.5 * (window.1.0 + window.1.1),
    );
    let (h, dx) = if p.0 <= cx {
        (HPos::Left, 5)
    } else {
        (HPos::Right, -5)
    };
    let (v, dy) = if p.1 >= cy {
        (VPos::Bottom, -10)
    } else {
        (VPos::Top, 10)
    };
    label(chart, p, text, (dx, dy), Pos::new(h, v))
}

/// A label `r` pixels from `p`, away from `centre` (below `p` when it is the centre).
fn radial_label<DB: DrawingBackend>(
    chart: &Chart<'_, DB>,
    p: (f64, f64),
    centre: (f64, f64),
    text: &str,
    r: f64,
) -> DrawResult<DB> {
    let (dx, dy) = (p.0 - centre.0, p.1 - centre.1);
    let len = dx.hypot(dy);
    let (ux, uy) = if len > 1e-9 {
        (dx / len, dy / len)
    } else {
        (0.0, -1.0)
    };
    let h = match ux {
        u if u > 0.38 => HPos::Left,
        u if u < -0.38 => HPos::Right,
        _ => HPos::Center,
    };
    let v = match uy {
        u if u > 0.38 => VPos::Bottom,
        u if u < -0.38 => VPos::Top,
        _ => VPos::Center,
    };
    let offset = ((ux * r).round() as i32, (-uy * r).round() as i32);
    label(chart, p, text, offset, Pos::new(h, v))
}

/// A device: a triangle in its colour, outlined in black.
fn draw_device<DB: DrawingBackend>(
    chart: &Chart<'_, DB>,
    p: (f64, f64),
    color: RGBColor,
) -> DrawResult<DB> {
    const SIZE: f64 = 8.0;
    let area = chart.plotting_area();
    area.draw(&TriangleMarker::new(p, SIZE as i32, color.filled()))?;
    // The vertices TriangleMarker fills, closed.
    let outline: Vec<(i32, i32)> = [-90.0f64, -210.0, -330.0, -90.0]
        .iter()
        .map(|deg| {
            let rad = deg.to_radians();
            (
                (rad.cos() * SIZE).ceil() as i32,
                (rad.sin() * SIZE).ceil() as i32,
            )
        })
        .collect();
    area.draw(&(EmptyElement::at(p) + PathElement::new(outline, BLACK.stroke_width(1))))
}

/// The data window a chart actually shows.
fn shown_window<DB: DrawingBackend>(chart: &Chart<'_, DB>) -> Window {
    let (x, y) = (chart.x_range(), chart.y_range());
    ((x.start, x.end), (y.start, y.end))
}

// ---------------------------------------------------------------------------------------
// trajectory.{png,svg}

struct TrajectoryFigure<'a> {
    solution: &'a Solution,
    series: &'a SlotSeries,
    entries: &'a [(RGBColor, String)],
}

impl Figure for TrajectoryFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let body = root.titled(&self.title(), font(21))?;
        let body = with_legend(&body, &self.legend_intro(), self.entries)?;
        let (map, lower) = body.split_vertically(body.dim_in_pixel().1 * 58 / 100);
        let full = self.map_window();
        match self.zoom_window(full) {
            Some(zoom) => {
                let (left, right) = lower.split_horizontally(400);
                let shown = self.draw_zoom(&left, zoom)?;
                self.draw_speed(&right)?;
                self.draw_map(&map, full, Some(shown))
            }
            None => {
                self.draw_speed(&lower)?;
                self.draw_map(&map, full, None)
            }
        }
    }
}

impl TrajectoryFigure<'_> {
    fn scenario(&self) -> &Scenario {
        &self.solution.scenario
    }

    fn title(&self) -> String {
        let m = &self.solution.metrics;
        let irs = match self.scenario().elements() {
            0 => "no IRS".to_string(),
            e => format!("IRS M = {e}"),
        };
        format!(
            "UAV trajectory — EE = {:.2} kbit/J   (throughput {:.2} Mbit, energy {:.2} kJ, {irs})",
            m.energy_efficiency_bits_per_j / 1e3,
            m.throughput_bits / 1e6,
            m.energy_j / 1e3,
        )
    }

    fn legend_intro(&self) -> String {
        match self.series.stride {
            1 => "path colour = device scheduled in the slot:".into(),
            s => format!("path colour = scheduled device (every {s}th slot):"),
        }
    }

    /// Every point the top view must show, padded.
    fn map_window(&self) -> Window {
        let s = self.scenario();
        let traj = self.solution.design.trajectory.iter().map(xy);
        let jammers: Vec<[f64; 3]> = s.jammer_list().iter().map(|j| j.position).collect();
        let sites = s
            .device_positions
            .iter()
            .chain(&jammers)
            .chain([&s.start, &s.end])
            .chain((s.elements() > 0).then_some(&s.irs_position))
            .map(xy);
        bounds(traj.chain(sites), 0.08, 5.0)
    }

    /// The zoom on the devices and the IRS, when they are small at the top view's scale.
    fn zoom_window(&self, full: Window) -> Option<Window> {
        let s = self.scenario();
        let sites = s
            .device_positions
            .iter()
            .chain((s.elements() > 0).then_some(&s.irs_position))
            .map(xy);
        let zoom = bounds(sites, 0.3, 4.0);
        let extent = |w: Window| (w.0.1 - w.0.0).max(w.1.1 - w.1.0);
        (extent(zoom) < 0.35 * extent(full)).then_some(zoom)
    }

    /// The top view of everything; sites inside `zoom` (when the zoom panel shows them) are
    /// drawn unlabelled, and the zoomed box is outlined.
    fn draw_map<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        window: Window,
        zoom: Option<Window>,
    ) -> DrawResult<DB> {
        let mut chart = build_map(area, window)?;
        draw_mesh(&mut chart, "x (m)", "y (m)")?;
        let window = shown_window(&chart);
        self.draw_path(&chart, window)?;
        self.draw_sites(&chart, window, zoom)?;
        if let Some(((x0, x1), (y0, y1))) = zoom {
            let frame = Rectangle::new([(x0, y0), (x1, y1)], RGBColor(90, 90, 90).stroke_width(1));
            chart.plotting_area().draw(&frame)?;
            let pos = Pos::new(HPos::Left, VPos::Top);
            label(&chart, (x1, y0), "zoom below", (4, 4), pos)?;
        }
        Ok(())
    }

    /// The zoom on the devices and the IRS; returns the window it shows.
    fn draw_zoom<DB: DrawingBackend>(
        &self,
        area: &DrawingArea<DB, Shift>,
        window: Window,
    ) -> Drawn<Window, DB> {
        let area = area.titled(&self.zoom_title(window), font(16))?;
        let mut chart = build_map(&area, window)?;
        draw_mesh_with(&mut chart, "x (m)", "y (m)", 6)?;
        let window = shown_window(&chart);
        self.draw_path(&chart, window)?;
        self.draw_sites(&chart, window, None)?;
        Ok(window)
    }

    /// The UAV path, one segment per drawn slot in its device's colour, and the waypoints.
    fn draw_path<DB: DrawingBackend>(
        &self,
        chart: &Chart<'_, DB>,
        window: Window,
    ) -> DrawResult<DB> {
        let q = &self.solution.design.trajectory;
        let s = self.series;
        let area = chart.plotting_area();
        for (i, &n) in s.drawn.iter().enumerate() {
            let (a, b) = (xy(&q[n]), xy(&q[(n + s.stride).min(s.slots)]));
            let color = device_color(s.device[i]);
            if let Some((a, b)) = clip(a, b, window) {
                area.draw(&PathElement::new(vec![a, b], color.stroke_width(3)))?;
            }
            if inside(b, window) {
                area.draw(&Circle::new(b, 3, color.filled()))?;
            }
        }
        Ok(())
    }

    /// Devices, IRS, jammer, start and end, those inside `window`; labelled unless inside
    /// `unlabelled`. Devices and the jammer are labelled away from the devices' centroid.
    fn draw_sites<DB: DrawingBackend>(
        &self,
        chart: &Chart<'_, DB>,
        window: Window,
        unlabelled: Option<Window>,
    ) -> DrawResult<DB> {
        let s = self.scenario();
        let area = chart.plotting_area();
        let labelled = |p| unlabelled.is_none_or(|w| !inside(p, w));
        let ends = [(xy(&s.start), "start"), (xy(&s.end), "end")];
        for (p, text) in ends.into_iter().filter(|(p, _)| inside(*p, window)) {
            area.draw(&Circle::new(p, 6, BLACK.filled()))?;
            label_site(chart, window, p, text)?;
        }
        let centre = self.device_centroid();
        let irs = xy(&s.irs_position);
        if s.elements() > 0 && inside(irs, window) {
            let square = Rectangle::new([(-6, -6), (6, 6)], BLACK.stroke_width(2));
            area.draw(&(EmptyElement::at(irs) + square))?;
            if labelled(irs) {
                label(
                    chart,
                    irs,
                    "IRS",
                    (0, 10),
                    Pos::new(HPos::Center, VPos::Top),
                )?;
            }
        }
        let jammers = s.jammer_list();
        for (j, jammer) in jammers.iter().enumerate() {
            let p = xy(&jammer.position);
            if inside(p, window) {
                area.draw(&Cross::new(p, 8, RGBColor(200, 0, 0).stroke_width(3)))?;
                if labelled(p) {
                    let name = match jammers.len() {
                        1 => "jammer".to_string(),
                        _ => format!("J{j}"),
                    };
                    radial_label(chart, p, centre, &name, 14.0)?;
                }
            }
        }
        let few = s.devices() <= MAX_LABELLED_DEVICES;
        for (k, q) in s.device_positions.iter().enumerate() {
            let p = xy(q);
            if inside(p, window) {
                draw_device(chart, p, device_color(Some(k)))?;
                if few && labelled(p) {
                    radial_label(chart, p, centre, &format!("D{k}"), 14.0)?;
                }
            }
        }
        Ok(())
    }

    fn zoom_title(&self, window: Window) -> String {
        let s = self.scenario();
        let jammer = if s
            .jammer_list()
            .iter()
            .any(|j| inside(xy(&j.position), window))
        {
            ", jammer"
        } else {
            ""
        };
        match s.elements() {
            0 => format!("zoom: devices{jammer} (no IRS)"),
            _ => format!("zoom: devices, IRS{jammer}"),
        }
    }

    fn device_centroid(&self) -> (f64, f64) {
        let devices = &self.scenario().device_positions;
        let k = devices.len().max(1) as f64;
        devices
            .iter()
            .fold((0.0, 0.0), |c, q| (c.0 + q[0] / k, c.1 + q[1] / k))
    }

    /// Speed (m/s) per slot, a step in the scheduled device's colour, and V_max.
    fn draw_speed<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let area = area.titled("UAV speed per slot", font(16))?;
        let s = self.series;
        let v_max = self.scenario().max_speed_mps;
        let top = s.speed_mps.iter().copied().fold(v_max, f64::max) * 1.15;
        let mut chart = build_chart(&area, ((0.0, s.slots.max(1) as f64), (0.0, top)))?;
        draw_mesh(&mut chart, "slot n", "speed (m/s)")?;
        let plot = chart.plotting_area();
        for (i, &n) in s.drawn.iter().enumerate() {
            let (x0, x1) = (n as f64, (n + s.stride) as f64);
            let v = s.speed_mps[i];
            let color = device_color(s.device[i]);
            plot.draw(&PathElement::new(
                vec![(x0, v), (x1, v)],
                color.stroke_width(3),
            ))?;
        }
        let limit = [(0.0, v_max), (s.slots as f64, v_max)];
        chart.draw_series(DashedLineSeries::new(limit, 8, 5, BLACK.stroke_width(1)))?;
        let text = format!("V_max = {v_max} m/s");
        label(
            &chart,
            (0.0, v_max),
            &text,
            (6, -4),
            Pos::new(HPos::Left, VPos::Bottom),
        )
    }
}

// ---------------------------------------------------------------------------------------
// slots.{png,svg}

struct SlotsFigure<'a> {
    solution: &'a Solution,
    series: &'a SlotSeries,
    entries: &'a [(RGBColor, String)],
}

impl Figure for SlotsFigure<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let body = root.titled(&self.title(), font(21))?;
        let intro = match self.series.stride {
            1 => "colour = device scheduled in the slot:".to_string(),
            s => format!("colour = scheduled device (every {s}th slot):"),
        };
        let body = with_legend(&body, &intro, self.entries)?;
        let panels = body.split_evenly((3, 1));
        self.draw_sinr(&panels[0])?;
        self.draw_data(&panels[1])?;
        self.draw_power(&panels[2])
    }
}

impl SlotsFigure<'_> {
    fn title(&self) -> String {
        let m = &self.solution.metrics;
        let s = &self.solution.scenario;
        format!(
            "Per-slot link — EE = {:.2} kbit/J   (N = {} slots of {} s, B = {} MHz)",
            m.energy_efficiency_bits_per_j / 1e3,
            self.series.slots,
            s.slot_s,
            s.bandwidth_hz / 1e6,
        )
    }

    fn x_range(&self) -> (f64, f64) {
        (0.0, self.series.slots.max(1) as f64)
    }

    fn marker_size(&self) -> u32 {
        match self.series.drawn.len() {
            0..=120 => 4,
            121..=500 => 3,
            _ => 2,
        }
    }

    /// Markers per drawn slot joined by a light line; clamped values drawn hollow.
    fn draw_points<DB: DrawingBackend>(
        &self,
        chart: &mut Chart<'_, DB>,
        values: &[f64],
        clamped: &[bool],
    ) -> DrawResult<DB> {
        let s = self.series;
        let points: Vec<(f64, f64)> = (0..s.drawn.len()).map(|i| (s.mid(i), values[i])).collect();
        chart.draw_series(LineSeries::new(
            points.iter().copied(),
            RGBColor(190, 190, 190).stroke_width(1),
        ))?;
        let r = self.marker_size();
        for (i, &p) in points.iter().enumerate() {
            let color = device_color(s.device[i]);
            let style = if clamped[i] {
                color.stroke_width(1)
            } else {
                color.filled()
            };
            chart.plotting_area().draw(&Circle::new(p, r, style))?;
        }
        Ok(())
    }

    fn draw_sinr<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let s = self.series;
        let caption = if s.sinr_clamped.iter().any(|&c| c) {
            "SINR of the scheduled device (hollow: zero, drawn at the floor)"
        } else {
            "SINR of the scheduled device"
        };
        let area = area.titled(caption, font(16))?;
        let y = bounds(s.sinr_db.iter().map(|&v| (0.0, v)), 0.1, 1.0).1;
        let mut chart = build_chart(&area, (self.x_range(), y))?;
        draw_mesh(&mut chart, "slot n", "SINR (dB)")?;
        self.draw_points(&mut chart, &s.sinr_db, &s.sinr_clamped)
    }

    fn draw_data<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let s = self.series;
        let caption = format!(
            "data received in the slot, Δt·B·log2(1 + SINR)  (total {:.2} Mbit)",
            self.solution.metrics.throughput_bits / 1e6
        );
        let area = area.titled(&caption, font(16))?;
        let top = s.mbit.iter().copied().fold(0.0, f64::max).max(1e-9) * 1.1;
        let mut chart = build_chart(&area, (self.x_range(), (0.0, top)))?;
        draw_mesh(&mut chart, "slot n", "data (Mbit per slot)")?;
        let w = s.stride as f64;
        let plot = chart.plotting_area();
        // Gaps between bars only where a bar is wide enough to show one without aliasing.
        let bar_px = plot.dim_in_pixel().0 as f64 / s.drawn.len().max(1) as f64;
        let gap = if bar_px >= 5.0 { 0.12 * w } else { 0.0 };
        for (i, &n) in s.drawn.iter().enumerate() {
            let (x0, x1) = (n as f64 + gap, n as f64 + w - gap);
            let color = device_color(s.device[i]);
            plot.draw(&Rectangle::new(
                [(x0, 0.0), (x1, s.mbit[i])],
                color.filled(),
            ))?;
        }
        Ok(())
    }

    fn draw_power<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        let s = self.series;
        let scenario = &self.solution.scenario;
        let (p_max, p_avg) = (scenario.max_power_dbm, scenario.avg_power_dbm);
        let caption = if s.power_clamped.iter().any(|&c| c) {
            "transmit power of the scheduled device (hollow: zero, drawn at the floor)"
        } else {
            "transmit power of the scheduled device"
        };
        let area = area.titled(caption, font(16))?;
        let levels = s.power_dbm.iter().copied().chain([p_max, p_avg]);
        let y = bounds(levels.map(|v| (0.0, v)), 0.12, 1.0).1;
        let mut chart = build_chart(&area, (self.x_range(), y))?;
        draw_mesh(&mut chart, "slot n", "power (dBm)")?;
        let end = s.slots as f64;
        for (level, text) in [
            (p_max, format!("p_max = {p_max} dBm")),
            (
                p_avg,
                format!("p_avg = {p_avg} dBm (limit on the mean over all N slots)"),
            ),
        ] {
            let line = [(0.0, level), (end, level)];
            chart.draw_series(DashedLineSeries::new(line, 8, 5, BLACK.stroke_width(1)))?;
            let pos = Pos::new(HPos::Right, VPos::Bottom);
            label(&chart, (end, level), &text, (-4, -3), pos)?;
        }
        self.draw_points(&mut chart, &s.power_dbm, &s.power_clamped)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        crate::solve(scenario, &crate::backend::cpu::CpuKernels, &options).expect("solve")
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

    #[test]
    fn clip_keeps_the_inside_part() {
        let w = ((0.0, 1.0), (0.0, 1.0));
        assert_eq!(
            clip((-1.0, 0.5), (2.0, 0.5), w),
            Some(((0.0, 0.5), (1.0, 0.5)))
        );
        assert_eq!(clip((2.0, 2.0), (3.0, 3.0), w), None);
    }

    #[test]
    fn clamp_db_floors_zeros_below_the_lowest() {
        let (v, c) = clamp_db(vec![f64::NEG_INFINITY, -3.0, 5.0]);
        assert_eq!(v, vec![-13.0, -3.0, 5.0]);
        assert_eq!(c, vec![true, false, false]);
    }
}
