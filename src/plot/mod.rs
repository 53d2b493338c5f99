//! The one render path of every figure the crate draws: the solve pictures (`output`), the
//! paper's figures (`reproduce`) and the studies' plots. A figure ([`Figure`]) is drawing
//! code generic over the plotters backend; [`render()`] draws it once into a PNG and once
//! into an SVG, each under a temporary name of its own that is renamed when complete and
//! removed on any failure, with the embedded DejaVu Sans registered first ([`mod@font`]). The
//! pieces the figures share live here too: the legends ([`legend`]), label placement
//! ([`label`]) and the data windows of charts ([`window`]).
//!
//! A leaf: nothing here imports the crate but its error type.

pub mod figure;
pub mod font;
pub mod label;
pub mod legend;
pub mod render;
pub mod window;

pub use figure::{Chart, DrawResult, Drawn, Figure, Window};
pub use font::{font, register_fonts};
pub use render::{plot_error, render};
