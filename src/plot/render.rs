//! The render path: a figure drawn into `<stem>.png` and `<stem>.svg`, each first under a
//! temporary name unique to the writer (process id and a counter: two renders of one stem
//! never share a temporary file) and renamed when complete. On any failure, drawing or
//! renaming, the temporary file is removed, so a failure never leaves a half-written
//! picture or a stray file behind.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use super::figure::{DrawResult, Figure};
use super::font::register_fonts;
use crate::atomic::Pending;
use crate::error::{Error, Result};

/// A drawing error on `path`.
pub fn plot_error(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Plot {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Draws `figure` into `<stem>.png` and `<stem>.svg` of `size` pixels (creating `stem`'s
/// folder), each under a temporary name renamed when complete; returns both paths.
pub fn render<F: Figure>(stem: &Path, size: (u32, u32), figure: &F) -> Result<Vec<PathBuf>> {
    register_fonts();
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    // The drawing area, and with it the backend that writes into the buffer or the file, is
    // gone by the end of each statement: the picture is complete before it is encoded, and
    // the SVG's temporary file before it is committed.
    let mut rgb = vec![0u8; 3 * size.0 as usize * size.1 as usize];
    let drawn = draw_root(
        &BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area(),
        figure,
    );
    drawn.map_err(|e| plot_error(&png, e))?;
    let mut pending = Pending::new(&png)?;
    encode_png(pending.file(), size, &rgb).map_err(|e| plot_error(&png, e))?;
    pending.commit()?;
    let pending = Pending::new(&svg)?;
    let drawn = draw_root(
        &SVGBackend::new(pending.temporary_path(), size).into_drawing_area(),
        figure,
    );
    finish(drawn, pending, &svg)?;
    Ok(vec![png, svg])
}

/// `rgb` (8-bit RGB rows, top first) as a PNG: fast compression, adaptive filtering, as
/// plotters' own file backend writes one (through the `image` crate, which this avoids).
fn encode_png(
    out: &mut std::fs::File,
    (width, height): (u32, u32),
    rgb: &[u8],
) -> std::result::Result<(), png::EncodingError> {
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(out), width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Fast);
    encoder.set_filter(png::FilterType::Sub);
    encoder.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
    encoder.write_header()?.write_image_data(rgb)
}

fn draw_root<DB: DrawingBackend, F: Figure>(
    root: &DrawingArea<DB, Shift>,
    figure: &F,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    figure.draw(root)?;
    root.present()
}

/// Commits a completed drawing; a failed drawing or a failed commit leaves no temporary
/// file behind.
fn finish(
    drawn: std::result::Result<(), impl std::fmt::Display>,
    pending: Pending,
    path: &Path,
) -> Result<()> {
    match drawn {
        Err(e) => Err(plot_error(path, e)),
        Ok(()) => pending.commit(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A figure that draws a line, then fails (or not).
    struct Line {
        fails: bool,
    }

    impl Figure for Line {
        fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
            root.draw(&PathElement::new(vec![(0, 0), (20, 20)], BLACK))?;
            if self.fails {
                return Err(DrawingAreaErrorKind::LayoutError);
            }
            Ok(())
        }
    }

    fn unique_dir(name: &str) -> PathBuf {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let dir = std::env::temp_dir().join(format!(
            "irs-uav-render-{name}-{}-{nanos}",
            std::process::id()
        ));
        std::fs::create_dir_all(&dir).expect("dir");
        dir
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(dir)
            .expect("dir")
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn writes_png_and_svg_and_nothing_else() {
        let dir = unique_dir("ok");
        let written = render(&dir.join("f"), (60, 40), &Line { fails: false }).expect("render");
        assert_eq!(written, vec![dir.join("f.png"), dir.join("f.svg")]);
        assert_eq!(names(&dir), ["f.png", "f.svg"]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_failing_drawing_leaves_no_file_behind() {
        let dir = unique_dir("draw");
        let e = render(&dir.join("f"), (60, 40), &Line { fails: true }).unwrap_err();
        assert!(matches!(e, Error::Plot { .. }), "{e}");
        assert!(names(&dir).is_empty(), "left behind: {:?}", names(&dir));
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_failing_rename_leaves_no_temporary_file_behind() {
        let dir = unique_dir("rename");
        // A non-empty folder where the PNG goes: the drawing succeeds, the rename fails.
        std::fs::create_dir_all(dir.join("f.png").join("x")).expect("dir");
        let e = render(&dir.join("f"), (60, 40), &Line { fails: false }).unwrap_err();
        assert!(matches!(e, Error::Io { .. }), "{e}");
        assert_eq!(names(&dir), ["f.png"]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn temporary_names_differ_per_writer_and_keep_the_extension() {
        let dir = unique_dir("names");
        let a = Pending::new(&dir.join("f.png")).expect("temporary");
        let b = Pending::new(&dir.join("f.png")).expect("temporary");
        assert_ne!(a.temporary_path(), b.temporary_path());
        let name = a
            .temporary_path()
            .file_name()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        assert!(name.starts_with(".f."), "{name}");
        assert_eq!(
            a.temporary_path().extension().and_then(|e| e.to_str()),
            Some("png")
        );
        drop((a, b));
        assert!(names(&dir).is_empty(), "dropped uncommitted, they are gone");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
