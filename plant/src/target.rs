//! The simulated road target: the vehicle (the model, from rest) driven by a known road force;
//! its clean response, plus measurement noise at a signal-to-noise ratio, becomes the target, and
//! the force and clean response are kept as the truths a campaign is judged against.

use crate::noise::{noise_sigma, NoiseStream};
use crate::rig::{SensorNoise, SimulatedRig};
use crate::simulator::Simulator;
use crate::Model;
use rigloop_rig::{Phase, PlayRequest, Rig, RigError};
use rigloop_scenario::rng::Purpose;
use rigloop_scenario::scenario::{NoiseOn, NoiseSpec};

/// A simulated target and the truths behind it.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulatedTarget {
    /// The target as a campaign sees it (noisy when noise is set): outputs interleaved.
    pub values: Vec<f64>,
    /// The noise-free response.
    pub clean: Vec<f64>,
    /// The road force that produced it: inputs interleaved.
    pub force: Vec<f64>,
    /// The noise the rig's sensors add to every measured response (`noise.on = "all"`).
    pub sensor_noise: Option<SensorNoise>,
}

/// Drives `model` at step `dt` with `force` (one cycle, inputs interleaved; `lead_in` settle
/// repetitions first for periodic cycles) and adds `noise` drawn from the seed's target-noise
/// stream. Errors when the vehicle itself diverges under the force.
pub fn simulate_target(
    model: &Model,
    dt: f64,
    lead_in: u32,
    force: Vec<f64>,
    seed: u64,
    noise: Option<&NoiseSpec>,
) -> Result<SimulatedTarget, RigError> {
    let n_out = model.n_outputs();
    let n = force.len() / model.n_inputs();
    let sim = Simulator::try_new(model, dt).map_err(|e| RigError::Failure(Box::new(e)))?;
    let mut vehicle = SimulatedRig::new(sim, None);
    let request = PlayRequest { phase: Phase::Target, cycle: 0, lead_in, measured: 1 };
    let mut clean = vec![0.0; n * n_out];
    vehicle.play(&request, &force, &mut clean)?;
    let (values, sensor_noise) = match noise {
        None => (clean.clone(), None),
        Some(noise) => {
            let sigma = noise_sigma(&clean, n_out, noise.snr_db);
            let mut values = clean.clone();
            NoiseStream::new(seed, Purpose::TargetNoise, 0, &sigma).add_to(&mut values);
            let sensor = (noise.on == NoiseOn::All).then_some(SensorNoise { seed, sigma });
            (values, sensor)
        }
    };
    Ok(SimulatedTarget { values, clean, force, sensor_noise })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rigloop_scenario::scenario::ModelSpec;

    #[test]
    fn noise_sits_at_the_asked_ratio_and_only_noisy_targets_differ() {
        let spec = ModelSpec { preset: Some("quarter-car".into()), ..ModelSpec::default() };
        let model = Model::from_spec(&spec).unwrap();
        let n = 4096;
        let force: Vec<f64> = (0..n).map(|i| 1000.0 * (0.37 * i as f64).sin()).collect();
        let quiet = simulate_target(&model, 0.01, 0, force.clone(), 3, None).unwrap();
        assert_eq!(quiet.values, quiet.clean);
        let noise = NoiseSpec { snr_db: 20.0, on: NoiseOn::All };
        let noisy = simulate_target(&model, 0.01, 0, force, 3, Some(&noise)).unwrap();
        assert_eq!(noisy.clean, quiet.clean);
        let sensor = noisy.sensor_noise.expect("on = all keeps the sensor noise");
        for c in 0..2 {
            let rms = |v: &[f64]| (v.iter().skip(c).step_by(2).map(|x| x * x).sum::<f64>() / n as f64).sqrt();
            let diff: Vec<f64> = noisy.values.iter().zip(&noisy.clean).map(|(a, b)| a - b).collect();
            let snr = 20.0 * (rms(&noisy.clean) / rms(&diff)).log10();
            assert!((snr - 20.0).abs() < 0.5, "channel {c}: measured SNR {snr} dB");
            assert!((sensor.sigma[c] - rms(&noisy.clean) * 0.1).abs() < 1e-12 * sensor.sigma[c].max(1.0));
        }
    }
}
