//! Legends: the strip of colour swatches above a figure's panels, and the boxed legend of
//! a chart's labelled series.

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::figure::{DrawResult, Drawn};
use super::font::font;

/// The legend strip's text: 15 px, anchored at its left end and vertical centre.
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

/// Splits the legend strip off the top of `area`, draws it (the intro text, then one
/// coloured swatch and its text per entry) and returns the rest.
pub fn with_legend<DB: DrawingBackend>(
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

/// Draws the boxed legend of `chart`'s labelled series at `position`: white at 85 %, a
/// black border, 14 px text.
pub fn series_legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> DrawResult<DB> {
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .position(position)
        .draw()
}

/// The marker shapes that tell curves apart beside their colour and line style.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Marker {
    /// A filled circle.
    Circle,
    /// A filled triangle.
    Triangle,
    /// A filled square.
    Square,
    /// A diagonal cross.
    Cross,
    /// A hollow circle.
    Ring,
    /// A hollow square.
    Box,
}

impl Marker {
    /// The `i`-th shape of a sequence that cycles through all of them.
    pub fn nth(i: usize) -> Self {
        const ALL: [Marker; 6] = [
            Marker::Circle,
            Marker::Triangle,
            Marker::Square,
            Marker::Cross,
            Marker::Ring,
            Marker::Box,
        ];
        ALL[i % ALL.len()]
    }
}

/// Draws `marker`, `size` pixels across, at coordinate `at` of `area` (a chart's plotting
/// area or a plain pixel area).
pub fn draw_marker<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, CT>,
    at: CT::From,
    marker: Marker,
    size: i32,
    color: RGBColor,
) -> DrawResult<DB>
where
    CT::From: Clone,
{
    let r = size / 2;
    let e = EmptyElement::at(at);
    match marker {
        Marker::Circle => area.draw(&(e + Circle::new((0, 0), r, color.filled()))),
        Marker::Triangle => area.draw(&(e + TriangleMarker::new((0, 0), r + 1, color.filled()))),
        Marker::Square => area.draw(&(e + Rectangle::new([(-r, -r), (r, r)], color.filled()))),
        Marker::Cross => area.draw(&(e + Cross::new((0, 0), r, color.stroke_width(2)))),
        Marker::Ring => area.draw(&(e + Circle::new((0, 0), r, color.stroke_width(2)))),
        Marker::Box => area.draw(&(e + Rectangle::new([(-r, -r), (r, r)], color.stroke_width(2)))),
    }
}

/// One entry of a [`key_strip`]: its text and how its swatch is drawn.
#[derive(Clone, Debug)]
pub struct KeyEntry {
    /// The entry's text.
    pub label: String,
    /// The curve's colour.
    pub color: RGBColor,
    /// A line in the swatch: `Some(true)` dashed, `Some(false)` solid, `None` a marker alone.
    pub dashed: Option<bool>,
    /// The marker at the swatch's middle, if any.
    pub marker: Option<Marker>,
}

/// The key's text size, in pixels.
pub const KEY_FONT: u32 = 17;

/// Where a key's entries go in an area `width` pixels wide (their swatches' left ends, in
/// rows that wrap), and the strip's height.
fn key_layout<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[KeyEntry],
) -> Drawn<(Vec<(i32, i32)>, u32), DB> {
    const ROW: i32 = 26;
    let style = font(KEY_FONT);
    let width = area.dim_in_pixel().0 as i32;
    let (mut x, mut y) = (70, 14);
    let mut at = Vec::with_capacity(entries.len());
    for entry in entries {
        let w = 44 + area.estimate_text_size(&entry.label, &style)?.0 as i32;
        if x + w > width - 10 && x > 70 {
            (x, y) = (70, y + ROW);
        }
        at.push((x, y));
        x += w + 22;
    }
    Ok((at, (y + ROW / 2 + 6) as u32))
}

/// Splits a key off the top of `area`, outside every chart's data: one swatch (line style,
/// colour and marker) and its text per entry, in rows; returns the rest of the area.
pub fn key_strip<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[KeyEntry],
) -> Drawn<DrawingArea<DB, Shift>, DB> {
    let (at, height) = key_layout(area, entries)?;
    let (strip, rest) = area.split_vertically(height);
    let style = font(KEY_FONT).pos(Pos::new(HPos::Left, VPos::Center));
    for (entry, &(x, y)) in entries.iter().zip(&at) {
        let stroke = entry.color.stroke_width(3);
        match entry.dashed {
            Some(false) => strip.draw(&PathElement::new(vec![(x, y), (x + 34, y)], stroke))?,
            Some(true) => {
                for (a, b) in [(0, 9), (13, 21), (25, 34)] {
                    strip.draw(&PathElement::new(vec![(x + a, y), (x + b, y)], stroke))?;
                }
            }
            None => {}
        }
        if let Some(marker) = entry.marker {
            draw_marker(&strip, (x + 17, y), marker, 10, entry.color)?;
        }
        strip.draw(&Text::new(entry.label.clone(), (x + 42, y), style.clone()))?;
    }
    Ok(rest)
}

/// A tick label without a trailing ".0": integers as integers, other values to at most three
/// decimals. With `integer` set, ticks between integers get no label, so that an axis of
/// counts shows only whole numbers.
pub fn tick_label(value: f64, integer: bool) -> String {
    let whole = (value - value.round()).abs() <= 1e-9 * value.abs().max(1.0);
    if whole {
        format!("{:.0}", value.round())
    } else if integer {
        String::new()
    } else {
        let s = format!("{value:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// A decade tick label of an axis drawn in log10 units: 10^value where value is whole
/// (0.01, 0.1, 1, 10), nothing between decades.
pub fn decade_label(value: f64) -> String {
    let whole = (value - value.round()).abs() <= 1e-9;
    if !whole {
        return String::new();
    }
    let x = 10f64.powi(value.round() as i32);
    let s = format!("{x:.6}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_drop_the_trailing_zero() {
        assert_eq!(tick_label(50.0, false), "50");
        assert_eq!(tick_label(1.0, true), "1");
        assert_eq!(tick_label(2.5, true), "");
        assert_eq!(tick_label(2.5, false), "2.5");
        assert_eq!(tick_label(-0.125, false), "-0.125");
        assert_eq!(decade_label(-2.0), "0.01");
        assert_eq!(decade_label(1.0), "10");
        assert_eq!(decade_label(0.5), "");
    }
}
