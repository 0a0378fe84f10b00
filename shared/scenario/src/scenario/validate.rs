//! Value ranges of a parsed scenario, one function per section, each refusing its first bad
//! key with one sentence naming it (the model's shape is checked where the model is built).

use super::signal_name;
use super::{ForceKind, IdentMode, LawKind, Scenario, ScenarioError, SignalKind, Structure, TargetSource};

/// Reports a bad key: the sentence every check returns.
type Bad<'a> = dyn Fn(&str, String) -> Result<(), ScenarioError> + 'a;

impl Scenario {
    /// Checks value ranges; the model's shape is checked where it is built.
    pub fn validate(&self, file: &str) -> Result<(), ScenarioError> {
        let bad = |key: &str, message: String| {
            Err(ScenarioError::Invalid { file: file.to_string(), key: key.to_string(), message })
        };
        let sampling = Sampling::of(self);
        run_keys(self, &bad)?;
        identification(self, &sampling, &bad)?;
        target(self, &sampling, &bad)?;
        iteration(self, &bad)?;
        match self.acceptance.as_ref().and_then(|a| a.problem()) {
            Some((key, message)) => bad(&key, message),
            None => Ok(()),
        }
    }
}

/// The cycle's sampling as the frequency keys are checked against it.
struct Sampling {
    /// Nyquist frequency, Hz.
    nyq: f64,
    /// Spacing of the cycle's frequency lines, `1 / (n dt)`.
    df: f64,
    dt: f64,
    /// False for a file target whose `dt` and length are known only once the file is read (the
    /// loader validates again then): until then bands are not checked against a guessed Nyquist
    /// frequency.
    known: bool,
}

impl Sampling {
    fn of(s: &Scenario) -> Sampling {
        Sampling {
            nyq: 0.5 / s.dt(),
            df: 1.0 / (s.samples() as f64 * s.dt()),
            dt: s.dt(),
            known: (s.dt.is_some() && s.samples.is_some()) || s.target.source != TargetSource::File,
        }
    }

    /// A frequency band `[low, high]`: ordered, below Nyquist, holding a line of the cycle.
    fn check_band(&self, key: &str, band: &Option<[f64; 2]>, bad: &Bad<'_>) -> Result<(), ScenarioError> {
        if let Some([a, b]) = band {
            if !(a.is_finite() && b.is_finite() && *a >= 0.0 && a < b) {
                return bad(key, format!("must be [low, high] with 0 <= low < high, not [{a}, {b}]"));
            }
            if !self.known {
                return Ok(());
            }
            if *a >= self.nyq {
                return bad(key, format!("starts at {a} Hz, at or above the Nyquist frequency {} Hz", self.nyq));
            }
            // a sampled signal holds nothing above Nyquist (a relative slack for rounding)
            if *b > self.nyq * (1.0 + 1e-9) {
                return bad(
                    key,
                    format!("ends at {b} Hz, above the Nyquist frequency {} Hz of dt = {} s", self.nyq, self.dt),
                );
            }
            // the band must hold at least one line k / (n dt), k >= 1, of the cycle
            let first = (a / self.df).ceil().max(1.0);
            if first * self.df > b * (1.0 + 1e-9) {
                return bad(
                    key,
                    format!(
                        "holds no frequency line of the cycle: lines are {} Hz apart (1 / (samples * dt))",
                        self.df
                    ),
                );
            }
        }
        Ok(())
    }
}

/// The top-level keys: `name`, `dt`, `samples`, `block`, `[realtime]`, `settle_cycles`.
fn run_keys(s: &Scenario, bad: &Bad<'_>) -> Result<(), ScenarioError> {
    let plain = !s.name.trim().is_empty()
        && s.name != "."
        && s.name != ".."
        && !s.name.chars().any(|c| c == '/' || c == '\\' || c.is_control());
    if !plain {
        return bad(
            "name",
            format!(
                "must be a non-empty plain file name (no '/', '\\', '..' or control characters): it names the run directory, not {:?}",
                s.name
            ),
        );
    }
    if let Some(dt) = s.dt {
        if !(dt.is_finite() && dt > 0.0) {
            return bad("dt", format!("must be a positive number of seconds, not {dt}"));
        }
    }
    if let Some(n) = s.samples {
        if n < 16 {
            return bad("samples", format!("must be at least 16, not {n}"));
        }
        if n > 1 << 26 {
            return bad("samples", format!("must be at most {}, not {n}", 1u64 << 26));
        }
    }
    if s.block == 0 || s.block > 1 << 20 {
        return bad("block", format!("must be between 1 and {}, not {}", 1 << 20, s.block));
    }
    if let Some(m) = s.realtime.problem() {
        return bad("realtime.priority", m);
    }
    if s.settle_cycles > 1000 {
        return bad("settle_cycles", format!("must be at most 1000, not {}", s.settle_cycles));
    }
    Ok(())
}

/// `[identification]`.
fn identification(s: &Scenario, sampling: &Sampling, bad: &Bad<'_>) -> Result<(), ScenarioError> {
    let id = &s.identification;
    sampling.check_band("identification.band", &id.band, bad)?;
    if !(id.amplitude.is_finite() && id.amplitude > 0.0) {
        return bad("identification.amplitude", format!("must be a positive number, not {}", id.amplitude));
    }
    if id.periods == 0 || id.periods > 1000 {
        return bad("identification.periods", format!("must be between 1 and 1000, not {}", id.periods));
    }
    if !(0.0..=1.0).contains(&id.min_coherence) {
        return bad("identification.min_coherence", format!("must be between 0 and 1, not {}", id.min_coherence));
    }
    if let Some(r) = id.realisations {
        if r == 0 || r > 1000 {
            return bad("identification.realisations", format!("must be between 1 and 1000, not {r}"));
        }
    }
    if let Some(o) = id.dc_offset {
        if !o.is_finite() {
            return bad("identification.dc_offset", format!("must be a finite number, not {o}"));
        }
    }
    if let Some(n) = id.samples {
        let min = super::spec::MIN_IDENTIFICATION_SAMPLES;
        if n < min || n > 1 << 26 || !n.is_power_of_two() {
            return bad(
                "identification.samples",
                format!("must be a power of two between {min} and {}, not {n}", 1u64 << 26),
            );
        }
        if s.samples.is_some_and(|drive| n > drive) {
            return bad(
                "identification.samples",
                format!("must not exceed the drive cycle's samples ({}), not {n}", s.samples()),
            );
        }
    }
    if id.mode == IdentMode::Mimo && !matches!(id.signal, SignalKind::Multisine | SignalKind::Random) {
        return bad(
            "identification.signal",
            format!(
                "mode = \"mimo\" needs independent realisations per input: use \"multisine\" or \"random\", not \"{}\"",
                signal_name(id.signal)
            ),
        );
    }
    Ok(())
}

/// `[target]`: the road forces of a simulated target, the file of a measured one, the noise.
fn target(s: &Scenario, sampling: &Sampling, bad: &Bad<'_>) -> Result<(), ScenarioError> {
    for (i, f) in s.target.force.iter().enumerate() {
        let key = format!("target.force[{i}]");
        if !(f.amplitude.is_finite() && f.amplitude > 0.0) {
            return bad(&format!("{key}.amplitude"), format!("must be a positive number, not {}", f.amplitude));
        }
        sampling.check_band(&format!("{key}.band"), &f.band, bad)?;
        match f.kind {
            ForceKind::Cosine => match f.frequency {
                None => return bad(&format!("{key}.frequency"), "is required for kind = \"cosine\"".into()),
                Some(fr) if !(fr.is_finite() && fr >= 0.0 && fr < sampling.nyq) => {
                    return bad(
                        &format!("{key}.frequency"),
                        format!("must be between 0 and the Nyquist frequency {} Hz, not {fr}", sampling.nyq),
                    )
                }
                _ => {}
            },
            _ => {
                if f.frequency.is_some() {
                    return bad(&format!("{key}.frequency"), "applies only to kind = \"cosine\"".into());
                }
            }
        }
    }
    if s.target.source == TargetSource::Simulated && s.target.force.is_empty() {
        return bad("target.force", "needs at least one force for a simulated target".into());
    }
    if s.target.source == TargetSource::File && s.target.file.is_none() {
        return bad("target.file", "is required when target.source = \"file\"".into());
    }
    if let Some(n) = &s.target.noise {
        if !n.snr_db.is_finite() {
            return bad("target.noise.snr_db", format!("must be a finite number of dB, not {}", n.snr_db));
        }
    }
    Ok(())
}

/// `[iteration]`.
fn iteration(s: &Scenario, bad: &Bad<'_>) -> Result<(), ScenarioError> {
    let it = &s.iteration;
    if !(it.gain.is_finite() && it.gain > 0.0 && it.gain <= 2.0) {
        return bad("iteration.gain", format!("must be in (0, 2], not {}", it.gain));
    }
    if let Some(g) = it.first_gain {
        if !(g.is_finite() && g > 0.0 && g <= 2.0) {
            return bad("iteration.first_gain", format!("must be in (0, 2], not {g}"));
        }
    }
    if !(it.tolerance_pct.is_finite() && it.tolerance_pct > 0.0) {
        return bad(
            "iteration.tolerance_pct",
            format!(
                "must be a positive percentage (an error of exactly 0 is never reached in floating point), not {}",
                it.tolerance_pct
            ),
        );
    }
    if it.max_iterations == 0 || it.max_iterations > 100_000 {
        return bad("iteration.max_iterations", format!("must be between 1 and 100000, not {}", it.max_iterations));
    }
    if !(it.regularisation.is_finite() && it.regularisation >= 0.0) {
        return bad("iteration.regularisation", format!("must be a non-negative number, not {}", it.regularisation));
    }
    if let Some(l) = &it.drive_limit {
        if let Some(x) = l.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
            return bad("iteration.drive_limit", format!("entries must be positive numbers, not {x}"));
        }
    }
    if let Some(t) = &it.channel_tolerance_pct {
        if t.is_empty() {
            return bad("iteration.channel_tolerance_pct", "needs one tolerance per output, not an empty list".into());
        }
        if let Some(x) = t.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
            return bad("iteration.channel_tolerance_pct", format!("entries must be positive percentages, not {x}"));
        }
    }
    if let Some(w) = &it.channel_weights {
        if w.is_empty() {
            return bad("iteration.channel_weights", "needs one weight per output, not an empty list".into());
        }
        if let Some(x) = w.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
            return bad("iteration.channel_weights", format!("entries must be positive numbers, not {x}"));
        }
    }
    if it.limit_action.is_some() && it.drive_limit.is_none() {
        return bad("iteration.limit_action", "applies only with iteration.drive_limit".into());
    }
    if let Some(t) = it.taper_s {
        let cycle_s = s.samples() as f64 * s.dt();
        if !(t.is_finite() && t > 0.0) {
            return bad("iteration.taper_s", format!("must be a positive number of seconds, not {t}"));
        }
        if 2.0 * t > cycle_s {
            return bad(
                "iteration.taper_s",
                format!("{t} s at both ends does not fit in the {cycle_s} s cycle (at most half of it)"),
            );
        }
        if s.cycle == super::CycleKind::Periodic {
            return bad(
                "iteration.taper_s",
                "applies to transient cycles only: a periodic cycle is played back to back, it has no ends".into(),
            );
        }
    }
    if let Some(n) = it.stagnation_cycles {
        if !(2..=100_000).contains(&n) {
            return bad("iteration.stagnation_cycles", format!("must be between 2 and 100000 cycles, not {n}"));
        }
    }
    if let Some(m) = it.stagnation_margin_pct {
        if !(m.is_finite() && m >= 0.0) {
            return bad("iteration.stagnation_margin_pct", format!("must be a non-negative percentage, not {m}"));
        }
        if it.stagnation_cycles.is_none() {
            return bad("iteration.stagnation_margin_pct", "applies only with iteration.stagnation_cycles".into());
        }
    }
    match &it.structure {
        Some(spec) => {
            if let Err(m) = Structure::parse(spec) {
                return bad("iteration.structure", m);
            }
        }
        None if it.law == LawKind::RestoringForce => return bad(
            "iteration.structure",
            "is required by law = \"restoring-force\" (for example \"sdof-cubic\" or [\"a\", \"v\", \"y\", \"y^3\"])"
                .into(),
        ),
        None => {}
    }
    Ok(())
}
