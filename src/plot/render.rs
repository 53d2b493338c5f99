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
    if let Some(dir) = stem.parent() {
        std::fs::create_dir_all(dir).map_err(|source| Error::Io {
            path: dir.display().to_string(),
            source,
        })?;
    }
    let png = stem.with_extension("png");
    let svg = stem.with_extension("svg");
    let png_tmp = crate::atomic::temporary(&png);
    // The drawing area, and with it the backend that writes the file when dropped, is gone
    // by the end of each statement: the temporary file is complete before it is renamed,
    // and written (if at all) before it is removed.
    let drawn = draw_root(
        &BitMapBackend::new(&png_tmp, size).into_drawing_area(),
        figure,
    );
    finish(drawn, &png_tmp, &png)?;
    let svg_tmp = crate::atomic::temporary(&svg);
    let drawn = draw_root(&SVGBackend::new(&svg_tmp, size).into_drawing_area(), figure);
    finish(drawn, &svg_tmp, &svg)?;
    Ok(vec![png, svg])
}

fn draw_root<DB: DrawingBackend, F: Figure>(
    root: &DrawingArea<DB, Shift>,
    figure: &F,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    figure.draw(root)?;
    root.present()
}

/// Renames a completed drawing into place; after a failed drawing or a failed rename,
/// removes the temporary file.
fn finish(
    drawn: std::result::Result<(), impl std::fmt::Display>,
    tmp: &Path,
    path: &Path,
) -> Result<()> {
    let done = match drawn {
        Err(e) => Err(plot_error(path, e)),
        Ok(()) => std::fs::rename(tmp, path).map_err(|source| Error::Io {
            path: path.display().to_string(),
            source,
        }),
    };
    if done.is_err() {
        let _ = std::fs::remove_file(tmp);
    }
    done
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
    fn temporary_names_differ_per_writer() {
        let temporary = crate::atomic::temporary;
        let (a, b) = (temporary(Path::new("f.png")), temporary(Path::new("f.png")));
        assert_ne!(a, b);
        let pid = std::process::id();
        assert!(a.to_string_lossy().starts_with(&format!("f.tmp-{pid}-")));
        assert_eq!(a.extension().and_then(|e| e.to_str()), Some("png"));
    }
}
