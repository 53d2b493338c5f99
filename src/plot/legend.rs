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
