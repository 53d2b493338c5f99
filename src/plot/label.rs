//! Label placement: text beside a data point, offset in pixels, anchored so that it stays
//! inside the plot or points away from a centre.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::figure::{Chart, DrawResult, Window};
use super::font::font;

/// A label `text` beside `p`, offset `(dx, dy)` pixels, anchored at `pos`.
pub fn label<DB: DrawingBackend>(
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
pub fn label_site<DB: DrawingBackend>(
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
pub fn radial_label<DB: DrawingBackend>(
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
