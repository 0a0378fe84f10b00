//! Axes: linear, log10 and percentile kinds, "nice" tick choice and compact tick
//! labels, as a plotters [`Ranged`] coordinate so plotters draws our ticks, not its own.

use std::ops::Range;

use plotters::coord::ranged1d::{KeyPointHint, KeyPointWeight, NoDefaultFormatting, Ranged, ValueFormatter};

/// How values map onto an axis, which also decides which values are plottable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum AxisKind {
    /// Plain linear axis.
    Linear,
    /// log10 axis; only positive values are plottable.
    Log10,
    /// Percentile (0..100) mapped by log10(1/(1-p/100)), HdrHistogram style.
    Percentile,
}

impl AxisKind {
    /// Whether `v` can be drawn on this kind of axis (finite, and positive on a log
    /// axis, within 0..=100 on a percentile axis).
    pub(crate) fn accepts(self, v: f64) -> bool {
        match self {
            AxisKind::Linear => v.is_finite(),
            AxisKind::Log10 => v.is_finite() && v > 0.0,
            AxisKind::Percentile => v.is_finite() && (0.0..=100.0).contains(&v),
        }
    }
}

/// Largest number of nines shown on a percentile axis (99.9999999%).
const MAX_NINES: f64 = 9.0;

/// -log10(1 - p/100): 0 for 0%, 1 for 90%, 2 for 99%, ...
fn nines(p: f64) -> f64 {
    let q = (1.0 - p / 100.0).clamp(10f64.powf(-MAX_NINES), 1.0);
    -q.log10()
}

/// A one-dimensional coordinate with our own mapping, tick choice and labels.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Axis {
    /// Value mapping and tick style.
    pub(crate) kind: AxisKind,
    /// Lower end of the axis (data units).
    pub(crate) lo: f64,
    /// Upper end of the axis (data units).
    pub(crate) hi: f64,
    /// Smallest tick step on a linear axis (e.g. 1 for iterations); 0 for none.
    pub(crate) min_step: f64,
}

impl Axis {
    fn transform(&self, v: f64) -> f64 {
        match self.kind {
            AxisKind::Linear => v,
            AxisKind::Log10 => v.max(f64::MIN_POSITIVE).log10(),
            AxisKind::Percentile => nines(v),
        }
    }

    fn label(&self, v: f64) -> String {
        match self.kind {
            AxisKind::Percentile => format!("{}%", trim_number(&format!("{v:.7}"))),
            _ => fmt_tick(v),
        }
    }

    fn linear_ticks(&self, max_points: usize, light: bool) -> Vec<f64> {
        let span = self.hi - self.lo;
        if !(span.is_finite() && span > 0.0) {
            return vec![self.lo];
        }
        let mut step = nice_step(span / max_points.max(2) as f64).max(self.min_step);
        if self.min_step > 0.0 {
            step = (step / self.min_step).ceil() * self.min_step;
        }
        if light {
            step /= 5.0;
            if self.min_step > 0.0 && step < self.min_step {
                step = self.min_step;
            }
        }
        let first = (self.lo / step).ceil() as i64;
        let last = (self.hi / step).floor() as i64;
        (first..=last)
            .take(1000)
            .map(|i| {
                let v = i as f64 * step;
                if v.abs() < step * 1e-9 {
                    0.0
                } else {
                    v
                }
            })
            .collect()
    }

    fn log_ticks(&self, max_points: usize, light: bool) -> Vec<f64> {
        let d0 = self.lo.log10().floor() as i32;
        let d1 = self.hi.log10().ceil() as i32;
        let n = (d1 - d0 + 1).max(1) as usize;
        let stride = n.div_ceil(max_points.max(1)).max(1);
        let in_range = |v: f64| v >= self.lo * (1.0 - 1e-9) && v <= self.hi * (1.0 + 1e-9);
        let mut out = Vec::new();
        for d in (d0..=d1).step_by(stride) {
            let base = 10f64.powi(d);
            if in_range(base) {
                out.push(base);
            }
            // Label 2x and 5x too when the axis spans a single decade.
            let multiples: &[u32] = if light && stride == 1 {
                &[2, 3, 4, 5, 6, 7, 8, 9]
            } else if d1 - d0 <= 1 {
                &[2, 5]
            } else {
                &[]
            };
            for &m in multiples {
                let v = base * f64::from(m);
                if in_range(v) {
                    out.push(v);
                }
            }
        }
        out
    }

    fn percentile_ticks(&self) -> Vec<f64> {
        let mut out = vec![0.0, 50.0];
        let mut k = 1;
        while f64::from(k) <= MAX_NINES {
            out.push(100.0 - 100.0 * 10f64.powi(-k));
            k += 1;
        }
        let top = nines(self.hi) + 1e-9;
        out.into_iter().filter(|p| nines(*p) <= top).collect()
    }
}

impl Ranged for Axis {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        let (a, b) = (self.transform(self.lo), self.transform(self.hi));
        let mut f = (self.transform(*value) - a) / (b - a);
        if !f.is_finite() {
            f = 0.0;
        }
        let f = f.clamp(0.0, 1.0);
        (f64::from(limit.0) + f * f64::from(limit.1 - limit.0)).round() as i32
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        let light = matches!(hint.weight(), KeyPointWeight::Any) && hint.max_num_points() > hint.bold_points();
        let bold_max = hint.bold_points();
        match self.kind {
            AxisKind::Linear => self.linear_ticks(bold_max, light),
            AxisKind::Log10 => self.log_ticks(bold_max, light),
            AxisKind::Percentile => self.percentile_ticks(),
        }
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

impl ValueFormatter<f64> for Axis {
    fn format_ext(&self, value: &f64) -> String {
        self.label(*value)
    }
}

/// 1-2-5 step not smaller than `raw`.
fn nice_step(raw: f64) -> f64 {
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let mag = 10f64.powf(raw.log10().floor());
    let m = raw / mag;
    let nice = if m <= 1.0 {
        1.0
    } else if m <= 2.0 {
        2.0
    } else if m <= 5.0 {
        5.0
    } else {
        10.0
    };
    nice * mag
}

/// Compact tick label: plain decimals for ordinary magnitudes, `1e-5` style otherwise.
pub(crate) fn fmt_tick(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e6).contains(&a) {
        let s = format!("{v:.1e}");
        return s.replace(".0e", "e");
    }
    let decimals = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
    trim_number(&format!("{v:.decimals$}"))
}

fn trim_number(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s.to_string()
    }
}

/// Axis range covering `lo..hi` for the given kind (data bounds, already filtered).
pub(crate) fn axis_for(kind: AxisKind, lo: f64, hi: f64, min_step: f64) -> Axis {
    let (lo, hi) = match kind {
        AxisKind::Linear => {
            if hi > lo {
                let pad = (hi - lo) * 0.04;
                (lo - pad, hi + pad)
            } else {
                let pad = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
                (lo - pad, hi + pad)
            }
        }
        AxisKind::Log10 => {
            let d0 = lo.log10().floor();
            let mut d1 = hi.log10().ceil();
            if d1 <= d0 {
                d1 = d0 + 1.0;
            }
            (10f64.powf(d0), 10f64.powf(d1))
        }
        AxisKind::Percentile => {
            let level = (nines(hi) - 1e-6).ceil().clamp(1.0, MAX_NINES);
            (0.0, 100.0 - 100.0 * 10f64.powf(-level))
        }
    };
    Axis { kind, lo, hi, min_step }
}
