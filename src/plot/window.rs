//! Data windows of charts: the box around some points, padded; equal scales in x and y;
//! clipping a segment to a window; the window a chart shows.

use plotters::prelude::*;

use super::figure::{Chart, Window};

/// The smallest box holding `points`, padded by `pad` of its size (at least `min_pad`).
pub fn bounds(points: impl IntoIterator<Item = (f64, f64)>, pad: f64, min_pad: f64) -> Window {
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
pub fn equal_aspect(window: Window, pixels: (u32, u32)) -> Window {
    let ((x0, x1), (y0, y1)) = window;
    let (w, h) = (pixels.0.max(1) as f64, pixels.1.max(1) as f64);
    let per_px = ((x1 - x0) / w).max((y1 - y0) / h);
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (hx, hy) = (0.5 * per_px * w, 0.5 * per_px * h);
    ((cx - hx, cx + hx), (cy - hy, cy + hy))
}

/// The part of the segment a–b inside `window` (Liang–Barsky), if any.
pub fn clip(a: (f64, f64), b: (f64, f64), window: Window) -> Option<((f64, f64), (f64, f64))> {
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

/// True if `p` lies in `window` (its edges included).
pub fn inside(p: (f64, f64), window: Window) -> bool {
    let ((x0, x1), (y0, y1)) = window;
    (x0..=x1).contains(&p.0) && (y0..=y1).contains(&p.1)
}

/// The x and y ranges of points given as (x, lowest y, highest y), each widened by 6 % on
/// both sides; the unit square when there are none (the paper's figures and the studies'
/// plots).
pub fn padded_bounds(points: impl Iterator<Item = (f64, f64, f64)>) -> Window {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, low, high) in points {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(low);
        y1 = y1.max(high);
    }
    if x0 > x1 {
        return ((0.0, 1.0), (0.0, 1.0));
    }
    let pad = |a: f64, b: f64| {
        let d = (b - a).abs().max(1e-9 * a.abs().max(1.0)) * 0.06;
        (a - d, b + d)
    };
    (pad(x0, x1), pad(y0, y1))
}

/// The data window a chart actually shows.
pub fn shown_window<DB: DrawingBackend>(chart: &Chart<'_, DB>) -> Window {
    let (x, y) = (chart.x_range(), chart.y_range());
    ((x.start, x.end), (y.start, y.end))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_keeps_the_inside_part() {
        let w = ((0.0, 1.0), (0.0, 1.0));
        assert_eq!(
            clip((-1.0, 0.5), (2.0, 0.5), w),
            Some(((0.0, 0.5), (1.0, 0.5)))
        );
        assert_eq!(clip((2.0, 2.0), (3.0, 3.0), w), None);
    }
}
