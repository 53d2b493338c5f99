//! The solve pictures' charts: the house margins, label areas, mesh and tick labels.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::plot::window::equal_aspect;
use crate::plot::{Chart, DrawResult, Drawn, Window, font};

/// A chart with the house margins and label areas.
pub(super) fn build_chart<'a, DB: DrawingBackend>(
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
pub(super) fn build_map<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    window: Window,
) -> Drawn<Chart<'a, DB>, DB> {
    // Building a chart draws nothing; the first one only measures the plotting area.
    let pixels = build_chart(area, window)?.plotting_area().dim_in_pixel();
    build_chart(area, equal_aspect(window, pixels))
}

/// A tick label: integers without a decimal point, others with up to three decimals.
pub(super) fn tick(v: &f64) -> String {
    let v = if v.abs() < 1e-9 { 0.0 } else { *v };
    if (v - v.round()).abs() < 1e-9 * v.abs().max(1.0) {
        format!("{v:.0}")
    } else {
        let text = format!("{v:.3}");
        text.trim_end_matches('0').to_string()
    }
}

pub(super) fn draw_mesh<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    x: &str,
    y: &str,
) -> DrawResult<DB> {
    draw_mesh_with(chart, x, y, 10)
}

pub(super) fn draw_mesh_with<DB: DrawingBackend>(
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
