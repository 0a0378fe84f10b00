//! What a campaign needs, checked: the resolved scenario, the channel counts of the rig, the
//! target (simulated or measured, handed over by whoever ran the simulation or read the file) and
//! the drive limit per input. The rig is a black box here: the estimator never sees the model.

use crate::acceptance::AcceptancePlan;
use crate::signals::{band_lines, Chirp, Cosine, Multisine};
use crate::spectrum::CycleFft;
use crate::MAX_CHANNELS;
use rigloop_scenario::rng::{stream, Purpose};
use rigloop_scenario::scenario::{CycleKind, ForceKind, IdentMode, IdentificationSpec, IterationSpec, Scenario};

/// Why a campaign cannot be set up: one sentence naming the key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key}: {message}")]
pub struct SetupError {
    /// The dotted scenario key (or `target`) at fault.
    pub key: String,
    /// What is wrong.
    pub message: String,
}

fn invalid(key: &str, message: String) -> SetupError {
    SetupError { key: key.to_string(), message }
}

/// The target responses the campaign replicates, as a lab has them.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// Target as given (noisy or not): `n` samples, outputs interleaved.
    pub values: Vec<f64>,
}

/// What a simulation knows about its target and a lab never does: the noise-free target and the
/// true road force. Neither the campaign nor its setup holds them (so no law, and no part of the
/// iteration, can use them); only the final report reads them ([`CampaignResult::judge`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Truths {
    /// Noise-free target: `n` samples, outputs interleaved.
    pub clean: Option<Vec<f64>>,
    /// True road force: `n` samples, inputs interleaved.
    pub force: Option<Vec<f64>>,
}

impl Truths {
    /// Checks the truths' shapes against the campaign `setup`.
    pub fn check(&self, setup: &CampaignSetup) -> Result<(), SetupError> {
        let n = setup.n;
        for (key, v, channels) in [("target", &self.clean, setup.n_out), ("target.force", &self.force, setup.n_in)] {
            if let Some(v) = v {
                if v.len() != n * channels {
                    return Err(invalid(
                        key,
                        format!("holds {} values, expected {n} samples x {channels} channels", v.len()),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// The scenario as a campaign runs by it: its name, seed, cycle convention and its
/// `[identification]` and `[iteration]` sections. The model, the road and how the target was
/// made are not here: they belong to the rig and to the final report ([`Truths`]), so no part
/// of the iteration can read the plant's true values:
///
/// ```compile_fail
/// fn law_peeks(setup: &rigloop_estimator::CampaignSetup) -> usize {
///     setup.spec.model.params.len() // the model is not part of a campaign
/// }
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignSpec {
    /// Scenario name (summaries, run directory names).
    pub name: String,
    /// Seed of every random choice the campaign makes (identification signals).
    pub seed: u64,
    /// Transient or periodic drive cycles.
    pub cycle: CycleKind,
    /// Lead-in periods before identification and (periodic cycles) before every measured cycle.
    pub settle_cycles: u32,
    /// How the FRF is identified.
    pub identification: IdentificationSpec,
    /// The drive iteration.
    pub iteration: IterationSpec,
}

impl CampaignSpec {
    /// The campaign's part of `scenario`.
    pub fn of(scenario: &Scenario) -> CampaignSpec {
        CampaignSpec {
            name: scenario.name.clone(),
            seed: scenario.seed,
            cycle: scenario.cycle,
            settle_cycles: scenario.settle_cycles,
            identification: scenario.identification.clone(),
            iteration: scenario.iteration.clone(),
        }
    }
}

/// Everything a campaign needs, checked.
#[derive(Debug, Clone)]
pub struct CampaignSetup {
    /// The scenario's campaign part (no model, no road).
    pub spec: CampaignSpec,
    /// Names of the rig's drive channels (labels only).
    pub inputs: Vec<String>,
    /// Names of the rig's response channels (labels only).
    pub outputs: Vec<String>,
    /// Drive channels of the rig.
    pub n_in: usize,
    /// Response channels of the rig.
    pub n_out: usize,
    /// Sample interval.
    pub dt: f64,
    /// Samples per cycle.
    pub n: usize,
    /// Samples of one identification period (`identification.samples`, or its default): the
    /// FRF's resolution. Equal to `n` for a short drive; shorter for a long one, which the laws
    /// then correct frame by frame ([`crate::framed`]).
    pub id_n: usize,
    /// The target.
    pub target: Target,
    /// Peak drive per input, if limited.
    pub drive_limit: Option<Vec<f64>>,
    /// The durability acceptance every cycle is held to (`[acceptance]`, or its defaults).
    pub acceptance: AcceptancePlan,
}

impl CampaignSetup {
    /// Checks `scenario` against a rig with the named `inputs` and `outputs` and the `target`
    /// (`samples` samples, every channel finite and not all zero).
    pub fn new(
        scenario: &Scenario,
        inputs: Vec<String>,
        outputs: Vec<String>,
        target: Target,
    ) -> Result<CampaignSetup, SetupError> {
        let (n_in, n_out) = (inputs.len(), outputs.len());
        let dt = scenario.dt();
        let n = scenario.samples();
        for (what, count) in [("input", n_in), ("output", n_out)] {
            if count == 0 || count > MAX_CHANNELS {
                return Err(invalid(
                    "model",
                    format!("has {count} {what}s; between 1 and {MAX_CHANNELS} are supported"),
                ));
            }
        }
        if scenario.iteration.structure.is_some() && (n_in, n_out) != (1, 1) {
            return Err(invalid(
                "iteration.structure",
                format!(
                    "declares a one-input, one-output lumped model, but the rig has {n_in} inputs and {n_out} outputs"
                ),
            ));
        }
        let id = &scenario.identification;
        if let Some(r) = id.realisations {
            if id.mode == IdentMode::Mimo && (r as usize) < n_in {
                return Err(invalid(
                    "identification.realisations",
                    format!("must be at least the number of inputs ({n_in}) for mode = \"mimo\", not {r}"),
                ));
            }
        }
        let id_n = id.period_samples(n, dt);
        if id_n > n {
            return Err(invalid(
                "identification.samples",
                format!("must not exceed the drive cycle's {n} samples, not {id_n}"),
            ));
        }
        if id_n < n {
            let band = id.band.unwrap_or([0.0, 0.5 / dt]);
            if band_lines(id_n, dt, band, true).is_empty() {
                return Err(invalid(
                    "identification.band",
                    format!(
                        "[{}, {}] Hz holds no line of the {id_n}-sample identification period (lines {} Hz apart): widen the band or raise identification.samples",
                        band[0],
                        band[1],
                        1.0 / (id_n as f64 * dt)
                    ),
                ));
            }
        }
        if id_n < n && scenario.iteration.structure.is_some() {
            return Err(invalid(
                "identification.samples",
                format!(
                    "is {id_n}, shorter than the {n}-sample drive, but iteration.structure fits its lumped model on whole-cycle spectra: set identification.samples = {n} or drop iteration.structure"
                ),
            ));
        }
        let drive_limit = match &scenario.iteration.drive_limit {
            None => None,
            Some(l) if l.len() == 1 => Some(vec![l[0]; n_in]),
            Some(l) if l.len() == n_in => Some(l.clone()),
            Some(l) => {
                return Err(invalid(
                    "iteration.drive_limit",
                    format!("has {} entries for {n_in} inputs (give one per input, or one for all)", l.len()),
                ))
            }
        };
        if let Some(t) = scenario.iteration.channel_tolerance_pct.as_ref().filter(|t| t.len() != n_out) {
            return Err(invalid(
                "iteration.channel_tolerance_pct",
                format!("has {} entries for {n_out} outputs (give one tolerance per output)", t.len()),
            ));
        }
        if let Some(w) = scenario.iteration.channel_weights.as_ref().filter(|w| w.len() != n_out) {
            return Err(invalid(
                "iteration.channel_weights",
                format!("has {} entries for {n_out} outputs (give one weight per output)", w.len()),
            ));
        }
        if let Some(limit) = &drive_limit {
            check_identification_limit(scenario, &inputs, limit, id_n, dt)?;
        }
        let shape = |key: &str, v: &[f64], channels: usize| {
            if v.len() != n * channels {
                return Err(invalid(
                    key,
                    format!("holds {} values, expected {n} samples x {channels} channels", v.len()),
                ));
            }
            Ok(())
        };
        shape("target", &target.values, n_out)?;
        for (c, name) in outputs.iter().enumerate() {
            let ss: f64 = target.values.iter().skip(c).step_by(n_out).map(|x| x * x).sum();
            if !ss.is_finite() {
                return Err(invalid("target", format!("channel '{name}' holds a non-finite value")));
            }
            if ss == 0.0 {
                return Err(invalid(
                    "target",
                    format!("channel '{name}' is all zeros: its relative error is undefined"),
                ));
            }
        }
        let acceptance = AcceptancePlan::new(scenario.acceptance.as_ref(), &outputs, n, dt)
            .map_err(|e| invalid(&e.key, e.message))?;
        Ok(CampaignSetup {
            spec: CampaignSpec::of(scenario),
            inputs,
            outputs,
            n_in,
            n_out,
            dt,
            n,
            id_n,
            target,
            drive_limit,
            acceptance,
        })
    }

    /// Lead-in repetitions of every drive cycle.
    pub fn cycle_lead_in(&self) -> u32 {
        match self.spec.cycle {
            CycleKind::Transient => 0,
            CycleKind::Periodic => self.spec.settle_cycles,
        }
    }
}

/// The drive sample that breaks a limit most: where `|x| / limit` is largest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveAbort {
    /// Input (drive channel) index.
    pub input: usize,
    /// Sample of the cycle.
    pub sample: usize,
    /// The drive value there.
    pub peak: f64,
    /// That input's limit.
    pub limit: f64,
    /// The gain of the step that produced the drive (0 for identification).
    pub gain: f64,
}

/// The worst sample of `drive` (`n_in` inputs interleaved) over `limit`, `None` when every
/// sample respects it. Allocates nothing: it runs before every drive cycle.
pub fn limit_excess(drive: &[f64], limit: &[f64], n_in: usize) -> Option<DriveAbort> {
    let mut worst: Option<DriveAbort> = None;
    let mut worst_ratio = 1.0;
    for (i, frame) in drive.chunks_exact(n_in).enumerate() {
        for (j, (x, lim)) in frame.iter().zip(limit).enumerate() {
            // NaN never compares within the limit.
            let within = x.abs() <= *lim;
            let ratio = if x.is_nan() { f64::INFINITY } else { x.abs() / lim };
            if !within && (worst.is_none() || ratio > worst_ratio) {
                worst_ratio = ratio;
                worst = Some(DriveAbort { input: j, sample: i, peak: *x, limit: *lim, gain: 0.0 });
            }
        }
    }
    worst
}

/// Renders every identification play and refuses a scenario whose identification signal
/// would drive an input over its limit: the check happens before anything is played.
fn check_identification_limit(
    scenario: &Scenario,
    inputs: &[String],
    limit: &[f64],
    n: usize,
    dt: f64,
) -> Result<(), SetupError> {
    let id = &scenario.identification;
    let plan = crate::frf::plan_identification(id, n, dt, inputs.len(), scenario.settle_cycles, scenario.seed);
    let mut fft = CycleFft::new(n);
    let mut drive = vec![0.0; n * inputs.len()];
    for index in 0..plan.requests.len() {
        plan.render(index, &mut fft, &mut drive);
        if let Some(a) = limit_excess(&drive, limit, inputs.len()) {
            return Err(invalid(
                "iteration.drive_limit",
                format!(
                    "input '{}' would be driven to {} at sample {} by identification play {} (identification.amplitude = {}), over its drive limit {}; nothing was played: lower identification.amplitude or raise the limit",
                    inputs[a.input],
                    rigloop_rundir::summary::significant(a.peak),
                    a.sample,
                    index + 1,
                    id.amplitude,
                    a.limit
                ),
            ));
        }
    }
    Ok(())
}

/// The road forces of a simulated target, one cycle of `n` samples at `dt`, inputs interleaved
/// (`target.force`: one entry per input, or one for all).
pub fn road_force(scenario: &Scenario, n_in: usize, n: usize, dt: f64) -> Result<Vec<f64>, SetupError> {
    let forces = &scenario.target.force;
    if forces.len() != 1 && forces.len() != n_in {
        return Err(invalid(
            "target.force",
            format!("has {} entries for {n_in} inputs (give one per input, or one for all)", forces.len()),
        ));
    }
    let nyq = 0.5 / dt;
    let mut fft = CycleFft::new(n);
    let mut out = vec![0.0; n * n_in];
    for j in 0..n_in {
        let f = if forces.len() == 1 { &forces[0] } else { &forces[j] };
        let band = f.band.unwrap_or([0.0, nyq]);
        let x = match f.kind {
            ForceKind::Random => {
                let lines = band_lines(n, dt, band, false);
                if lines.is_empty() {
                    return Err(invalid(
                        &format!("target.force[{}].band", if forces.len() == 1 { 0 } else { j }),
                        format!("[{}, {}] Hz holds no line of a {n}-sample cycle", band[0], band[1]),
                    ));
                }
                let mut rng = stream(scenario.seed, Purpose::TargetForce, 0, j as u32);
                Multisine { amplitude: f.amplitude, lines }.render(&mut fft, &mut rng)
            }
            ForceKind::Chirp => Chirp { amplitude: f.amplitude, f0: band[0], f1: band[1] }.render(n, dt),
            ForceKind::Cosine => Cosine { amplitude: f.amplitude, frequency: f.frequency.unwrap_or(1.0) }.render(n, dt),
        };
        for (i, v) in x.iter().enumerate() {
            out[i * n_in + j] = *v;
        }
    }
    Ok(out)
}
