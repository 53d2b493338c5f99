//! `slots.{png,svg}`: SINR, data and transmit power of the scheduled device, per slot.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::chart::{build_chart, draw_mesh};
use super::series::{SlotSeries, device_color};
use crate::plot::label::label;
use crate::plot::legend::with_legend;
use crate::plot::window::bounds;
use crate::plot::{Chart, DrawResult, Figure, font};
use crate::solve::Solution;

/// The per-slot picture of one solve.
pub(super) struct SlotsFigure<'a> {
    pub(super) solution: &'a Solution,
    pub(super) series: &'a SlotSeries,
    pub(super) entries: &'a [(RGBColor, String)],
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
            (p_max, format!("peak power {p_max} dBm")),
            (
                p_avg,
                format!("average budget {p_avg} dBm (limit on the mean over all N slots)"),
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
