//! rigloop's figures: pure functions from in-memory data to SVG files.
//!
//! Every `plot_*` function takes plain slices (channel names, samples, frequencies,
//! percentiles), renders one SVG with the [plotters] SVG backend and writes it to
//! `path`; nothing is read from disk and no state is kept between calls, so
//! `rigloop report` and tests can draw whatever data they hold.
//!
//! None of them panics on awkward data: empty input, NaN/infinite samples and zero or
//! negative values on logarithmic axes are skipped (a gap in the line), and a panel
//! with nothing plottable still renders, saying "no data". Failures are a
//! [`PlotError`] naming the file.
//!
//! Text is written as SVG `<text>` elements, so no system fonts are needed to draw
//! and the viewer picks the glyphs.
//!
//! Reading plot inputs from run artefacts (CSV tables) is not done here.

mod axis;
mod decimate;
mod figures;
mod panel;
mod render;
mod style;

pub use decimate::{decimate_min_max, DECIMATION_BUCKETS};
pub use figures::{
    plot_convergence, plot_drive_vs_force, plot_frf, plot_latency, plot_lateness_sweep, plot_law_comparison,
    plot_overlay, plot_soak, ConvergenceHistory, NamedSeries, SweepLine, DEFAULT_SIZE, FRF_SIZE, TALL_SIZE,
};
pub use render::PlotError;
