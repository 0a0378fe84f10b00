//! Rendering one figure to an SVG file: white background, optional title, the
//! figure's drawing, and the errors that can come out of that.

use std::error::Error;
use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::style::FONT;

/// Why a plot could not be produced.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// Drawing the SVG failed (a plotters error); names the file being drawn.
    #[error("cannot draw plot {}: {message}", path.display())]
    Draw {
        /// The SVG file that was being drawn.
        path: PathBuf,
        /// The underlying drawing error.
        message: String,
    },
    /// Writing the finished SVG failed; names the file.
    #[error("cannot write plot {}: {source}", path.display())]
    Io {
        /// The SVG file that could not be written.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
}

/// The in-memory SVG drawing surface that figures and panels draw on.
pub(crate) type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
/// Result of a drawing step; any plotters error, turned into [`PlotError::Draw`] by [`render`].
pub(crate) type DrawResult = Result<(), Box<dyn Error>>;

/// Renders into memory, then writes the file, so a drawing error never leaves a
/// half-written SVG behind.
pub(crate) fn render(
    path: &Path,
    size: (u32, u32),
    title: &str,
    draw: impl FnOnce(&Area) -> DrawResult,
) -> Result<(), PlotError> {
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, size).into_drawing_area();
        let result = (|| -> DrawResult {
            root.fill(&WHITE)?;
            let body = if title.is_empty() { root.clone() } else { root.titled(title, (FONT, 26))? };
            draw(&body)?;
            root.present()?;
            Ok(())
        })();
        result.map_err(|e| PlotError::Draw { path: path.to_path_buf(), message: e.to_string() })?;
    }
    std::fs::write(path, buf).map_err(|source| PlotError::Io { path: path.to_path_buf(), source })
}
