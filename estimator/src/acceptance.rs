//! Durability acceptance of every drive cycle (`docs/durability.md`): each response channel's
//! RMS error, pseudo-damage ratios, PSD error and peak ratio against its target, held to the
//! scenario's `[acceptance]` criteria (or to the default damage band without one), so that a
//! campaign can stop as soon as every channel would be signed off, and the run directory shows
//! how each figure came in cycle by cycle.

use rigloop_durability::{
    channel_figures, default_segment, evaluate_key, AcceptanceCriteria, ChannelFigures, ChannelVerdict, Criterion,
    DurabilityError, FigureSettings, KeyFigures, SlopeBand, TargetFigures, WelchPlan,
};
use rigloop_scenario::acceptance::AcceptanceSpec;

/// Why an `[acceptance]` table does not fit the rig or the cycle: one sentence naming the key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct AcceptanceError {
    /// The dotted scenario key at fault.
    pub key: String,
    /// What is wrong.
    pub message: String,
}

/// The resolved acceptance of a campaign: figure settings, each output's criteria, and whether
/// the iteration stops once every channel passes.
#[derive(Debug, Clone, PartialEq)]
pub struct AcceptancePlan {
    /// How the figures are computed (sample interval, slopes, Welch segment, PSD range).
    pub settings: FigureSettings,
    /// Criteria per output channel, in output order.
    pub criteria: Vec<AcceptanceCriteria>,
    /// Stop the iteration at the first cycle where every channel passes.
    pub stop: bool,
    /// True when the scenario has an `[acceptance]` table (else the defaults are used).
    pub configured: bool,
}

impl AcceptancePlan {
    /// The plan of `spec` (the defaults when `None`) for a cycle of `n` samples every `dt` s
    /// and the rig's `outputs`: per-channel tables must name outputs, the Welch segment must
    /// fit in the cycle and the PSD range must hold lines.
    pub fn new(spec: Option<&AcceptanceSpec>, outputs: &[String], n: usize, dt: f64) -> Result<Self, AcceptanceError> {
        let configured = spec.is_some();
        let default = AcceptanceSpec::default();
        let spec = spec.unwrap_or(&default);
        let bad = |key: &str, message: String| AcceptanceError { key: key.to_string(), message };
        for (i, c) in spec.channel.iter().enumerate() {
            if !outputs.contains(&c.name) {
                return Err(bad(
                    &format!("acceptance.channel[{i}].name"),
                    format!("'{}' is not a response channel of the rig (outputs: {})", c.name, outputs.join(", ")),
                ));
            }
        }
        let segment = spec.segment.unwrap_or_else(|| default_segment(n));
        if segment > n {
            return Err(bad("acceptance.segment", format!("{segment} samples is longer than the {n}-sample cycle")));
        }
        let nyquist = 0.5 / dt;
        let line = 1.0 / (segment as f64 * dt);
        if let Some([lo, hi]) = spec.psd_range {
            if lo > nyquist || hi < line {
                return Err(bad(
                    "acceptance.psd_range",
                    format!(
                        "[{lo}, {hi}] Hz holds no line of the PSD (lines every {line} Hz up to {nyquist} Hz: acceptance.segment = {segment})"
                    ),
                ));
            }
        }
        let mut settings = FigureSettings::new(dt);
        settings.slopes = spec.slopes.clone();
        settings.segment_len = segment;
        settings.psd_range = spec.psd_range.map(|[lo, hi]| [lo.max(line), hi.min(nyquist)]);
        let criteria = outputs
            .iter()
            .map(|name| {
                let l = spec.limits_of(name);
                let (shared, slope_bands) = match &l.damage_ratio {
                    None => (None, Vec::new()),
                    Some(d) => (
                        None,
                        spec.slopes
                            .iter()
                            .enumerate()
                            .filter_map(|(i, &slope)| d.band(i).map(|band| SlopeBand { slope, band }))
                            .collect(),
                    ),
                };
                AcceptanceCriteria {
                    damage_ratio: shared,
                    slope_bands,
                    max_rms_error_percent: l.max_rms_error_pct,
                    max_psd_error_db: l.max_psd_error_db,
                    peak_ratio: l.peak_ratio,
                }
            })
            .collect();
        Ok(AcceptancePlan { settings, criteria, stop: spec.stop && configured, configured })
    }

    /// Every figure of each output channel of `response` against `target` (`n_out` channels
    /// interleaved), with `scratch` holding the two de-interleaved channels.
    pub fn figures(
        &self,
        target: &[f64],
        response: &[f64],
        n_out: usize,
        scratch: &mut (Vec<f64>, Vec<f64>),
    ) -> Result<Vec<ChannelFigures>, DurabilityError> {
        let (t, r) = scratch;
        (0..n_out)
            .map(|c| {
                t.clear();
                r.clear();
                t.extend(target.iter().skip(c).step_by(n_out));
                r.extend(response.iter().skip(c).step_by(n_out));
                channel_figures(t, r, &self.settings)
            })
            .collect()
    }

    /// One cycle's acceptance of `response` (see [`AcceptancePlan::figures`]).
    pub fn assess(
        &self,
        target: &[f64],
        response: &[f64],
        n_out: usize,
        scratch: &mut (Vec<f64>, Vec<f64>),
    ) -> Result<CycleAcceptance, DurabilityError> {
        let figures = self.figures(target, response, n_out, scratch)?;
        Ok(self.of_key_figures(figures.iter().map(ChannelFigures::key).collect()))
    }

    /// The cycle acceptance of channels' key figures (the verdicts evaluated here).
    pub fn of_key_figures(&self, key: Vec<KeyFigures>) -> CycleAcceptance {
        let channels: Vec<ChannelAcceptance> = key
            .into_iter()
            .zip(&self.criteria)
            .map(|(figures, criteria)| ChannelAcceptance { verdict: evaluate_key(criteria, &figures), figures })
            .collect();
        CycleAcceptance { pass: channels.iter().all(|c| c.verdict.pass), channels }
    }
}

/// A campaign's per-cycle judge: the target side of every channel's figures computed once, so a
/// cycle costs only its responses' rainflow counts, PSDs and sums; the channels are shared out
/// over up to two threads (the figures of one channel do not depend on another's, so the result
/// is the same bit for bit on any number of threads).
pub struct CycleJudge {
    /// Per output: the target channel and its precomputed figures.
    targets: Vec<(Vec<f64>, TargetFigures)>,
    /// Per worker thread: its Welch plan and one de-interleaved response channel.
    workers: Vec<(WelchPlan, Vec<f64>)>,
}

/// Most threads a cycle's figures are shared out over.
const MAX_WORKERS: usize = 2;

impl CycleJudge {
    /// The judge of responses to `target` (`n_out` outputs interleaved) under `plan`.
    pub fn new(plan: &AcceptancePlan, target: &[f64], n_out: usize) -> Result<CycleJudge, DurabilityError> {
        let mut welch = WelchPlan::new(plan.settings.segment_len, plan.settings.dt)?;
        let targets = (0..n_out)
            .map(|c| {
                let t: Vec<f64> = target.iter().skip(c).step_by(n_out).copied().collect();
                let f = TargetFigures::new(&t, &plan.settings, &mut welch)?;
                Ok((t, f))
            })
            .collect::<Result<Vec<_>, DurabilityError>>()?;
        let n = target.len() / n_out.max(1);
        let threads = std::thread::available_parallelism().map_or(1, |p| p.get()).clamp(1, MAX_WORKERS).min(n_out);
        let mut workers = vec![(welch, Vec::with_capacity(n))];
        for _ in 1..threads {
            workers.push((WelchPlan::new(plan.settings.segment_len, plan.settings.dt)?, Vec::with_capacity(n)));
        }
        Ok(CycleJudge { targets, workers })
    }

    /// The target's pseudo-damage per output and slope.
    pub fn target_damage(&self) -> Vec<Vec<f64>> {
        self.targets.iter().map(|(_, f)| f.damage().to_vec()).collect()
    }

    /// One cycle's acceptance of `response` (outputs interleaved) under `plan`: the same
    /// figures, bit for bit, as [`AcceptancePlan::assess`].
    pub fn assess(&mut self, plan: &AcceptancePlan, response: &[f64]) -> Result<CycleAcceptance, DurabilityError> {
        let n_out = self.targets.len();
        let targets = &self.targets;
        // Worker w takes channels w, w + workers, ...
        let stride = self.workers.len();
        let judge = |w: usize, (welch, y): &mut (WelchPlan, Vec<f64>)| {
            (w..n_out)
                .step_by(stride)
                .map(|c| {
                    let (t, f) = &targets[c];
                    y.clear();
                    y.extend(response.iter().skip(c).step_by(n_out));
                    f.key_figures(t, y, welch).map(|k| (c, k))
                })
                .collect::<Result<Vec<_>, DurabilityError>>()
        };
        let parts: Vec<Result<Vec<(usize, KeyFigures)>, DurabilityError>> = match self.workers.as_mut_slice() {
            [only] => vec![judge(0, only)],
            [first, rest @ ..] => std::thread::scope(|s| {
                let handles: Vec<_> =
                    rest.iter_mut().enumerate().map(|(i, w)| s.spawn(move || judge(i + 1, w))).collect();
                let mut parts = vec![judge(0, first)];
                parts.extend(handles.into_iter().map(|h| h.join().expect("a figures worker panicked")));
                parts
            }),
            [] => Vec::new(),
        };
        let mut key: Vec<Option<KeyFigures>> = vec![None; n_out];
        for part in parts {
            for (c, k) in part? {
                key[c] = Some(k);
            }
        }
        Ok(plan.of_key_figures(key.into_iter().map(|k| k.expect("every channel judged")).collect()))
    }
}

/// One channel's figures and verdict in one cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelAcceptance {
    /// The figures the criteria hold.
    pub figures: KeyFigures,
    /// Each criterion's value, limit and outcome.
    pub verdict: ChannelVerdict,
}

/// Every output channel's acceptance in one cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct CycleAcceptance {
    /// Per output, in output order.
    pub channels: Vec<ChannelAcceptance>,
    /// Every channel passed.
    pub pass: bool,
}

/// The criterion that came within its limit last, when acceptance stopped a campaign.
#[derive(Debug, Clone, PartialEq)]
pub struct HeldLast {
    /// Output channel index.
    pub channel: usize,
    /// The criterion.
    pub criterion: Criterion,
    /// The first cycle of the run of cycles, up to the last, in which it held.
    pub since: u32,
}

/// Of the criteria of the last cycle of `history` (cycle number, acceptance), the one whose
/// unbroken run of passing cycles started latest (the first such in channel and criterion
/// order); `None` when the last cycle did not pass or holds no criterion.
pub fn held_last(history: &[(u32, Option<&CycleAcceptance>)]) -> Option<HeldLast> {
    let (_, Some(last)) = history.last()? else { return None };
    if !last.pass {
        return None;
    }
    let mut best: Option<HeldLast> = None;
    for (c, ch) in last.channels.iter().enumerate() {
        for (j, crit) in ch.verdict.criteria.iter().enumerate() {
            let mut since = history.last().expect("not empty").0;
            for (cycle, a) in history.iter().rev().skip(1) {
                let held =
                    a.and_then(|a| a.channels.get(c)).and_then(|ch| ch.verdict.criteria.get(j)).is_some_and(|r| r.pass);
                if !held {
                    break;
                }
                since = *cycle;
            }
            if best.as_ref().is_none_or(|b| since > b.since) {
                best = Some(HeldLast { channel: c, criterion: crit.criterion, since });
            }
        }
    }
    best
}

/// A criterion in words: `damage ratio m=5`, `RMS error`, `PSD error 0.5-20 Hz`, `peak ratio`.
pub fn criterion_name(c: &Criterion) -> String {
    match *c {
        Criterion::DamageRatio { slope } => format!("damage ratio m={slope}"),
        Criterion::RmsErrorPercent => "RMS error".into(),
        Criterion::PsdErrorDb { lo, hi } => format!("PSD error {}-{} Hz", short(lo), short(hi)),
        Criterion::PeakRatio => "peak ratio".into(),
    }
}

fn short(x: f64) -> String {
    let s = format!("{x:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}
