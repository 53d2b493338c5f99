//! What a figure is to the render path: drawing code generic over the backend, so that the
//! same calls draw the PNG and the SVG.

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

/// The result of a drawing step on backend `DB`.
pub type Drawn<T, DB> =
    std::result::Result<T, DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// A drawing step on backend `DB` that returns nothing.
pub type DrawResult<DB> = Drawn<(), DB>;

/// A chart with f64 axes, the kind every figure of the crate draws.
pub type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A data window: the x range and the y range.
pub type Window = ((f64, f64), (f64, f64));

/// A figure whose drawing code is generic over the backend (PNG and SVG): it draws on the
/// root area, already filled white, and the render path presents it.
pub trait Figure {
    /// Draws the figure on `root`.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}
