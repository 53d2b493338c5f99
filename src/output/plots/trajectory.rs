//! `trajectory.{png,svg}`: the top view of the flight, each slot's segment coloured by the
//! device scheduled in it, with the devices, the IRS, the jammer, start and end, a zoom on
//! the devices and the UAV's speed per slot.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::chart::{build_chart, build_map, draw_mesh, draw_mesh_with};
use super::series::{SlotSeries, device_color};
use crate::plot::label::{label, label_site, radial_label};
use crate::plot::legend::with_legend;
use crate::plot::window::{bounds, clip, inside, shown_window};
use crate::plot::{Chart, DrawResult, Drawn, Figure, Window, font};
use crate::scenario::Scenario;
use crate::solve::Solution;

/// Devices are labelled one by one up to this many.
const MAX_LABELLED_DEVICES: usize = 40;

/// The trajectory picture of one solve.
pub(super) struct TrajectoryFigure<'a> {
    pub(super) solution: &'a Solution,
    pub(super) series: &'a SlotSeries,
    pub(super) entries: &'a [(RGBColor, String)],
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
        let text = format!("speed limit {v_max} m/s");
        label(
            &chart,
            (0.0, v_max),
            &text,
            (6, -4),
            Pos::new(HPos::Left, VPos::Bottom),
        )
    }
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

fn xy(q: &[f64; 3]) -> (f64, f64) {
    (q[0], q[1])
}
