//! From a scenario to everything a campaign needs: the checked model, the target (simulated from
//! a road force, or measured), the rig's sensor noise and the iteration settings.

use crate::signals::{band_lines, Chirp, Cosine, Multisine};
use crate::spectrum::CycleFft;
use rigloop_plant::noise::{noise_sigma, NoiseStream};
use rigloop_plant::stability::{check_step, StepError};
use rigloop_plant::{Model, ModelError, SensorNoise, SimulatedRig, Simulator};
use rigloop_shared::play::{Phase, PlayRequest};
use rigloop_shared::rng::{stream, Purpose};
use rigloop_shared::scenario::{CycleKind, ForceKind, NoiseOn, Scenario, TargetSource};

/// Why a scenario cannot be set up: one sentence naming the key.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// The model section is invalid.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The step is unstable for the model.
    #[error(transparent)]
    Step(#[from] StepError),
    /// Some other key is inconsistent with the model or the target.
    #[error("{key}: {message}")]
    Invalid {
        /// The dotted key.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// The simulated target itself diverged (the road force is too large for the model).
    #[error("target.force: the simulated vehicle diverged under this road force ({0})")]
    TargetDiverged(rigloop_plant::Diverged),
}

fn invalid(key: &str, message: String) -> SetupError {
    SetupError::Invalid { key: key.to_string(), message }
}

/// The target responses, and for simulated targets the truths behind them.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// Target as given (noisy or not): `n` samples, outputs interleaved.
    pub values: Vec<f64>,
    /// Noise-free target (simulated targets only).
    pub clean: Option<Vec<f64>>,
    /// True road force (simulated targets only): `n` samples, inputs interleaved.
    pub force: Option<Vec<f64>>,
}

/// Everything a campaign needs, checked.
#[derive(Debug, Clone)]
pub struct CampaignSetup {
    /// The scenario (as resolved).
    pub scenario: Scenario,
    /// The checked model.
    pub model: Model,
    /// Sample interval.
    pub dt: f64,
    /// Samples per cycle.
    pub n: usize,
    /// The target.
    pub target: Target,
    /// Noise the rig's sensors add (`noise.on = "all"`).
    pub sensor_noise: Option<SensorNoise>,
    /// Peak drive per input, if limited.
    pub drive_limit: Option<Vec<f64>>,
}

impl CampaignSetup {
    /// Checks `scenario` and builds its target. `measured` is a file target's values (`n`
    /// samples, one channel per model output, interleaved) when `target.source = "file"`.
    pub fn new(scenario: &Scenario, measured: Option<Vec<f64>>) -> Result<CampaignSetup, SetupError> {
        let model = Model::from_spec(&scenario.model)?;
        let dt = scenario.dt();
        let n = scenario.samples();
        check_step(&model, dt)?;
        let (n_in, n_out) = (model.n_inputs(), model.n_outputs());
        let id = &scenario.identification;
        if let Some(r) = id.realisations {
            if id.mode == rigloop_shared::scenario::IdentMode::Mimo && (r as usize) < n_in {
                return Err(invalid(
                    "identification.realisations",
                    format!("must be at least the number of inputs ({n_in}) for mode = \"mimo\", not {r}"),
                ));
            }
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
        let (target, sensor_noise) = match scenario.target.source {
            TargetSource::File => {
                let values = measured.ok_or_else(|| invalid("target.file", "was not loaded".into()))?;
                if values.len() != n * n_out {
                    return Err(invalid(
                        "target.file",
                        format!("holds {} values, expected {n} samples x {n_out} channels", values.len()),
                    ));
                }
                (Target { values, clean: None, force: None }, None)
            }
            TargetSource::Simulated => simulate_target(scenario, &model, n, dt)?,
        };
        for (c, o) in model.outputs.iter().enumerate() {
            let ss: f64 = target.values.iter().skip(c).step_by(n_out).map(|x| x * x).sum();
            if !ss.is_finite() {
                return Err(invalid("target", format!("channel '{}' holds a non-finite value", o.name)));
            }
            if ss == 0.0 {
                return Err(invalid(
                    "target",
                    format!("channel '{}' is all zeros: its relative error is undefined", o.name),
                ));
            }
        }
        Ok(CampaignSetup { scenario: scenario.clone(), model, dt, n, target, sensor_noise, drive_limit })
    }

    /// A fresh simulated rig for this setup (with its sensor noise).
    pub fn rig(&self) -> SimulatedRig {
        SimulatedRig::new(Simulator::new(&self.model, self.dt), self.sensor_noise.clone())
    }

    /// Lead-in repetitions of every drive cycle.
    pub fn cycle_lead_in(&self) -> u32 {
        match self.scenario.cycle {
            CycleKind::Transient => 0,
            CycleKind::Periodic => self.scenario.settle_cycles,
        }
    }
}

/// The road forces of a simulated target, one cycle, inputs interleaved.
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

fn simulate_target(
    scenario: &Scenario,
    model: &Model,
    n: usize,
    dt: f64,
) -> Result<(Target, Option<SensorNoise>), SetupError> {
    let (n_in, n_out) = (model.n_inputs(), model.n_outputs());
    let force = road_force(scenario, n_in, n, dt)?;
    let mut vehicle = SimulatedRig::new(Simulator::new(model, dt), None);
    let lead_in = match scenario.cycle {
        CycleKind::Transient => 0,
        CycleKind::Periodic => scenario.settle_cycles,
    };
    let request = PlayRequest { phase: Phase::Target, cycle: 0, lead_in, measured: 1 };
    let mut clean = vec![0.0; n * n_out];
    vehicle.play(&request, &force, &mut clean).map_err(SetupError::TargetDiverged)?;
    let (values, sensor) = match &scenario.target.noise {
        None => (clean.clone(), None),
        Some(noise) => {
            let sigma = noise_sigma(&clean, n_out, noise.snr_db);
            let mut values = clean.clone();
            NoiseStream::new(scenario.seed, Purpose::TargetNoise, 0, &sigma).add_to(&mut values);
            let sensor = (noise.on == NoiseOn::All).then_some(SensorNoise { seed: scenario.seed, sigma });
            (values, sensor)
        }
    };
    Ok((Target { values, clean: Some(clean), force: Some(force) }, sensor))
}
