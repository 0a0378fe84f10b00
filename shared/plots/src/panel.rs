//! Panels: one chart each (lines with gaps at non-plottable points, horizontal
//! reference lines, legend), an x range shared by stacked panels, the framed
//! "no data" panel, and the two-panel signal-plus-difference layout.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::axis::{axis_for, Axis, AxisKind};
use crate::decimate::{decimate_min_max, DECIMATION_BUCKETS};
use crate::render::{Area, DrawResult};
use crate::style::{FONT, PALETTE, RED};

/// One data series of a panel.
#[derive(Debug, Clone)]
pub(crate) struct Line {
    /// Legend entry; `None` for no legend entry.
    pub(crate) label: Option<String>,
    /// Stroke colour.
    pub(crate) color: RGBColor,
    /// Dashed instead of solid stroke.
    pub(crate) dashed: bool,
    /// A dot at every point.
    pub(crate) markers: bool,
    /// Stroke width in pixels.
    pub(crate) width: u32,
    /// May contain non-plottable points; they split the line into segments.
    pub(crate) points: Vec<(f64, f64)>,
}

impl Line {
    /// A thin solid line without markers.
    pub(crate) fn new(label: Option<String>, color: RGBColor, points: Vec<(f64, f64)>) -> Self {
        Line { label, color, dashed: false, markers: false, width: 1, points }
    }

    /// The same line, thicker and with a dot at every point.
    pub(crate) fn with_markers(self) -> Self {
        Line { markers: true, width: 2, ..self }
    }
}

/// A horizontal reference line across the whole panel (e.g. a tolerance).
#[derive(Debug, Clone)]
pub(crate) struct HLine {
    /// Height in data units.
    pub(crate) y: f64,
    /// Legend entry.
    pub(crate) label: String,
    /// Stroke colour.
    pub(crate) color: RGBColor,
}

/// One chart: axes, lines and reference lines, drawn by [`draw_panel`].
#[derive(Debug, Clone)]
pub(crate) struct Panel {
    /// Title above the chart; empty for none.
    pub(crate) caption: String,
    /// x axis description; empty for none (and a smaller label area).
    pub(crate) x_desc: String,
    /// y axis description; empty for none.
    pub(crate) y_desc: String,
    /// x axis mapping.
    pub(crate) x_kind: AxisKind,
    /// y axis mapping.
    pub(crate) y_kind: AxisKind,
    /// Smallest x tick step (see [`Axis::min_step`]).
    pub(crate) x_min_step: f64,
    /// Fixed y range, widened only if the data fall outside it.
    pub(crate) y_fixed: Option<(f64, f64)>,
    /// Data series.
    pub(crate) lines: Vec<Line>,
    /// Horizontal reference lines.
    pub(crate) hlines: Vec<HLine>,
}

impl Panel {
    /// Plottable runs of each line.
    fn segments(&self) -> Vec<Vec<Vec<(f64, f64)>>> {
        self.lines
            .iter()
            .map(|l| {
                let mut segs = Vec::new();
                let mut cur = Vec::new();
                for &(x, y) in &l.points {
                    if self.x_kind.accepts(x) && self.y_kind.accepts(y) {
                        cur.push((x, y));
                    } else if !cur.is_empty() {
                        segs.push(std::mem::take(&mut cur));
                    }
                }
                if !cur.is_empty() {
                    segs.push(cur);
                }
                segs
            })
            .collect()
    }

    /// Data bounds in x. On a percentile axis the 100th percentile (infinitely far
    /// on that scale) does not widen the axis; it is drawn at the right edge.
    fn x_bounds(&self) -> Option<(f64, f64)> {
        let segments = self.segments();
        let xs = || segments.iter().flatten().flatten().map(|p| p.0);
        if self.x_kind == AxisKind::Percentile {
            if let Some(b) = bounds(xs().filter(|&x| x < 100.0)) {
                return Some(b);
            }
        }
        bounds(xs())
    }
}

/// Smallest and largest of `values`; `None` if there are none.
fn bounds(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.fold(None, |acc, v| match acc {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// The x data bounds covering all `panels`, so stacked panels share one x axis.
pub(crate) fn shared_x_range(panels: &[&Panel]) -> Option<(f64, f64)> {
    panels.iter().filter_map(|p| p.x_bounds()).reduce(|a, b| (a.0.min(b.0), a.1.max(b.1)))
}

/// Draws one chart in `area` with its own x data bounds.
pub(crate) fn draw_panel(area: &Area, panel: &Panel) -> DrawResult {
    draw_panel_with_x(area, panel, panel.x_bounds())
}

/// Draws one chart in `area`; `x_data` overrides the x data bounds (shared axes).
pub(crate) fn draw_panel_with_x(area: &Area, panel: &Panel, x_data: Option<(f64, f64)>) -> DrawResult {
    let segments = panel.segments();
    let y_values = segments.iter().flatten().flatten().map(|p| p.1);
    let y_data = bounds(y_values.chain(panel.hlines.iter().map(|h| h.y).filter(|&y| panel.y_kind.accepts(y))));
    let has_data = segments.iter().flatten().next().is_some();
    let (Some((x0, x1)), Some((y0, y1)), true) = (x_data, y_data, has_data) else {
        return draw_no_data(area, &panel.caption);
    };
    let x_axis = axis_for(panel.x_kind, x0, x1, panel.x_min_step);
    let y_axis = match panel.y_fixed {
        Some((lo, hi)) => Axis { kind: panel.y_kind, lo: lo.min(y0), hi: hi.max(y1), min_step: 0.0 },
        None => axis_for(panel.y_kind, y0, y1, 0.0),
    };

    let mut builder = ChartBuilder::on(area);
    builder
        .margin(12)
        .margin_right(30)
        .x_label_area_size(if panel.x_desc.is_empty() { 30 } else { 50 })
        .y_label_area_size(85);
    if !panel.caption.is_empty() {
        builder.caption(&panel.caption, (FONT, 18));
    }
    let mut chart = builder.build_cartesian_2d(x_axis, y_axis)?;
    let mut mesh = chart.configure_mesh();
    mesh.x_labels(10)
        .y_labels(8)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .bold_line_style(RGBColor(205, 205, 205))
        .light_line_style(RGBColor(238, 238, 238));
    if !panel.x_desc.is_empty() {
        mesh.x_desc(panel.x_desc.as_str());
    }
    if !panel.y_desc.is_empty() {
        mesh.y_desc(panel.y_desc.as_str());
    }
    mesh.draw()?;

    let mut any_label = false;
    for h in &panel.hlines {
        if !panel.y_kind.accepts(h.y) {
            continue;
        }
        let style = ShapeStyle { color: h.color.to_rgba(), filled: false, stroke_width: 2 };
        chart
            .draw_series(LineSeries::new([(x_axis.lo, h.y), (x_axis.hi, h.y)], style))?
            .label(h.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
        any_label = true;
    }
    for (line, segs) in panel.lines.iter().zip(&segments) {
        let style = ShapeStyle { color: line.color.to_rgba(), filled: false, stroke_width: line.width };
        for (k, seg) in segs.iter().enumerate() {
            let anno = if line.dashed {
                chart.draw_series(DashedLineSeries::new(seg.iter().copied(), 8, 5, style))?
            } else {
                chart.draw_series(LineSeries::new(seg.iter().copied(), style))?
            };
            if k == 0 {
                if let Some(label) = &line.label {
                    // Legend sample: a solid or dashed stroke (element coordinates
                    // are relative to the anchor).
                    let (gap0, gap1) = if line.dashed { (9, 15) } else { (12, 12) };
                    anno.label(label.as_str()).legend(move |(x, y)| {
                        EmptyElement::at((x, y))
                            + PathElement::new(vec![(0, 0), (gap0, 0)], style)
                            + PathElement::new(vec![(gap1, 0), (24, 0)], style)
                    });
                    any_label = true;
                }
            }
            if line.markers || seg.len() == 1 {
                // Markers on request; an isolated sample would otherwise be invisible.
                chart.draw_series(seg.iter().map(|&p| Circle::new(p, 3, style.filled())))?;
            }
        }
    }
    if any_label {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font((FONT, 14))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(150, 150, 150))
            .draw()?;
    }
    Ok(())
}

/// A framed panel that says "no data" (with the caption, if any).
fn draw_no_data(area: &Area, caption: &str) -> DrawResult {
    let (w, h) = area.dim_in_pixel();
    let (w, h) = (w as i32, h as i32);
    area.draw(&Rectangle::new([(12, 12), (w - 12, h - 12)], RGBColor(200, 200, 200)))?;
    if !caption.is_empty() {
        let style = TextStyle::from((FONT, 18).into_font()).color(&BLACK).pos(Pos::new(HPos::Center, VPos::Top));
        area.draw(&Text::new(caption.to_string(), (w / 2, 20), style))?;
    }
    let style = TextStyle::from((FONT, 24).into_font())
        .color(&RGBColor(120, 120, 120))
        .pos(Pos::new(HPos::Center, VPos::Center));
    area.draw(&Text::new("no data", (w / 2, h / 2), style))?;
    Ok(())
}

/// What a two-signal figure calls its signals, and which difference it draws.
pub(crate) struct PairLabels {
    /// Legend entry of the first signal.
    pub(crate) a: &'static str,
    /// Legend entry of the second signal.
    pub(crate) b: &'static str,
    /// Legend entry and caption of the difference.
    pub(crate) diff: &'static str,
    /// `a - b` if true, `b - a` otherwise.
    pub(crate) a_minus_b: bool,
}

/// Two signals plus their difference, as drawn by the overlay and drive plots.
pub(crate) struct SignalPair<'a> {
    /// Channel name (captions, y description).
    pub(crate) name: &'a str,
    /// Unit of both signals; empty for none.
    pub(crate) unit: &'a str,
    /// Sample interval in seconds; not positive finite means "x is the sample index".
    pub(crate) dt: f64,
    /// First signal.
    pub(crate) a: &'a [f64],
    /// Second signal.
    pub(crate) b: &'a [f64],
    /// Their names and the difference drawn.
    pub(crate) labels: &'a PairLabels,
}

/// Draws `s` as two panels sharing the time axis: both signals (top, 60%) and their
/// difference (bottom), each decimated with [`decimate_min_max`].
pub(crate) fn draw_signal_pair(area: &Area, s: &SignalPair) -> DrawResult {
    let (dt, x_desc) = if s.dt.is_finite() && s.dt > 0.0 { (s.dt, "time (s)") } else { (1.0, "sample") };
    let y_desc = if s.unit.is_empty() { s.name.to_string() } else { format!("{} ({})", s.name, s.unit) };
    let to_points = |samples: &[f64]| -> Vec<(f64, f64)> {
        decimate_min_max(samples, DECIMATION_BUCKETS).into_iter().map(|(i, v)| (i as f64 * dt, v)).collect()
    };
    let l = s.labels;
    let diff: Vec<f64> = s.a.iter().zip(s.b).map(|(a, b)| if l.a_minus_b { a - b } else { b - a }).collect();
    let top = Panel {
        caption: format!("{}: {} and {}", s.name, l.a, l.b),
        x_desc: x_desc.into(),
        y_desc,
        x_kind: AxisKind::Linear,
        y_kind: AxisKind::Linear,
        x_min_step: 0.0,
        y_fixed: None,
        lines: vec![
            Line::new(Some(l.a.to_string()), PALETTE[0], to_points(s.a)),
            Line::new(Some(l.b.to_string()), PALETTE[1], to_points(s.b)),
        ],
        hlines: Vec::new(),
    };
    let bottom = Panel {
        caption: format!("difference {}", l.diff),
        y_desc: if s.unit.is_empty() { "difference".into() } else { format!("difference ({})", s.unit) },
        lines: vec![Line::new(Some(l.diff.to_string()), RED, to_points(&diff))],
        ..top.clone()
    };
    let x_range = shared_x_range(&[&top, &bottom]);
    let h = area.dim_in_pixel().1 as f64;
    let (upper, lower) = area.split_vertically((h * 0.6) as i32);
    draw_panel_with_x(&upper, &top, x_range)?;
    draw_panel_with_x(&lower, &bottom, x_range)
}
