//! The simulated rig: a [`Simulator`] plus the sensors' measurement noise, playing whole
//! requests (lead-in and measured repetitions) or block by block for the plant process.

use crate::noise::NoiseStream;
use crate::simulator::{SimError, Simulator};
use rigloop_rig::{Phase, PlayRequest, Rig, RigError};
use rigloop_scenario::rng::Purpose;

/// Noise the rig's sensors add to every measured response (`noise.on = "all"`).
#[derive(Debug, Clone, PartialEq)]
pub struct SensorNoise {
    /// Scenario seed.
    pub seed: u64,
    /// Standard deviation per output channel.
    pub sigma: Vec<f64>,
}

/// A simulated rig: deterministic, from rest at the start of every play.
#[derive(Debug, Clone)]
pub struct SimulatedRig {
    sim: Simulator,
    sensor_noise: Option<SensorNoise>,
    noise: Option<NoiseStream>,
}

impl SimulatedRig {
    /// A rig around `sim`, with optional sensor noise.
    pub fn new(sim: Simulator, sensor_noise: Option<SensorNoise>) -> SimulatedRig {
        SimulatedRig { sim, sensor_noise, noise: None }
    }

    /// The integrator inside.
    pub fn simulator(&self) -> &Simulator {
        &self.sim
    }

    /// Starts a play: back to rest, noise stream of (phase, cycle) ready for its measured part.
    pub fn begin(&mut self, request: &PlayRequest) {
        self.sim.reset();
        self.noise = self.sensor_noise.as_ref().map(|n| {
            let purpose = match request.phase {
                Phase::Identification => Purpose::IdentNoise,
                Phase::Target => Purpose::TargetNoise,
                Phase::Iteration => Purpose::IterationNoise,
            };
            NoiseStream::new(n.seed, purpose, request.cycle, &n.sigma)
        });
    }

    /// Integrates one block of the current play; `measured` blocks get sensor noise.
    pub fn process_block(&mut self, drive: &[f64], response: &mut [f64], measured: bool) -> Result<(), SimError> {
        self.sim.run_block(drive, response)?;
        if measured {
            if let Some(n) = self.noise.as_mut() {
                n.add_to(response);
            }
        }
        Ok(())
    }
}

impl Rig for SimulatedRig {
    /// Plays a whole request: `drive` is one cycle (channels interleaved), `response` receives
    /// the `measured` repetitions back to back.
    fn play(&mut self, request: &PlayRequest, drive: &[f64], response: &mut [f64]) -> Result<(), RigError> {
        let cycle_out = drive.len() / self.sim.n_inputs() * self.sim.n_outputs();
        debug_assert_eq!(response.len(), cycle_out * request.measured as usize);
        self.begin(request);
        let mut scratch = if request.lead_in > 0 { vec![0.0; cycle_out] } else { Vec::new() };
        // A diverged specimen is a campaign outcome; a failed FMU plant is a rig failure.
        let diverged = |e: SimError| match e {
            SimError::Diverged(d) => RigError::Diverged { sample: Some(d.sample) },
            SimError::Fmu(e) => RigError::Failure(Box::new(e)),
        };
        for rep in 0..request.repetitions() {
            if rep < request.lead_in {
                self.process_block(drive, &mut scratch, false).map_err(diverged)?;
            } else {
                let m = (rep - request.lead_in) as usize;
                self.process_block(drive, &mut response[m * cycle_out..(m + 1) * cycle_out], true).map_err(diverged)?;
            }
        }
        Ok(())
    }
}
