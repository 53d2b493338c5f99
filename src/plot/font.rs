//! The figures' font: DejaVu Sans, embedded, registered as plotters' "sans-serif".

use plotters::prelude::*;

/// Registers the embedded DejaVu Sans as plotters' "sans-serif" once per process, so that
/// drawing text needs no system font library (plotters' `ab_glyph` path). The render path
/// calls it before every figure.
pub fn register_fonts() {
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

/// Black sans-serif text of `size` pixels.
pub fn font(size: u32) -> TextStyle<'static> {
    ("sans-serif", size).into_font().color(&BLACK)
}
