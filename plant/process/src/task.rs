//! The plant task: integrate each drive block straight into the response block. A play starts
//! at its first block (repetition 0, block 0), whose header names the play; the integrator keeps
//! its state across blocks and the sensor noise streams are per (phase, cycle, channel), so the
//! results equal a whole-cycle play of the simulated rig bit for bit.

use rigloop_plant::{SimError, SimulatedRig};
use rigloop_protocol::BlockHeader;
use rigloop_runtime::runtime::{BlockOutcome, BlockTask};

/// The rig behind the plant process.
pub struct PlantTask {
    rig: SimulatedRig,
    diverged: bool,
}

impl PlantTask {
    /// A task around `rig`.
    pub fn new(rig: SimulatedRig) -> PlantTask {
        PlantTask { rig, diverged: false }
    }
}

/// The plant task fails only on an FMU plant's failed call: a diverged specimen is an outcome,
/// not an error.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct PlantFault(#[from] pub rigloop_fmu::FmuError);

impl BlockTask for PlantTask {
    type Error = PlantFault;

    fn on_block(
        &mut self,
        header: &BlockHeader,
        input: &[f64],
        output: &mut [f64],
    ) -> Result<BlockOutcome, PlantFault> {
        if header.starts_play() {
            // The runtime has checked the header: it names a consistent play.
            if let Ok(request) = header.play_request() {
                self.rig.begin(&request);
            }
            self.diverged = false;
        }
        if !self.diverged {
            match self.rig.process_block(input, output, header.is_measured()) {
                Ok(()) => {}
                Err(SimError::Diverged(_)) => self.diverged = true,
                Err(SimError::Fmu(e)) => return Err(PlantFault(e)),
            }
        }
        Ok(if self.diverged { BlockOutcome::Diverged } else { BlockOutcome::Done })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rigloop_plant::{Model, Simulator};
    use rigloop_rig::{Phase, PlayRequest, Rig};
    use rigloop_scenario::scenario::ModelSpec;

    fn rig() -> SimulatedRig {
        let model =
            Model::from_spec(&ModelSpec { preset: Some("quarter-car".into()), ..ModelSpec::default() }).unwrap();
        SimulatedRig::new(
            Simulator::new(&model, 0.01),
            Some(rigloop_plant::SensorNoise { seed: 5, sigma: vec![1e-5, 1e-5] }),
        )
    }

    #[test]
    fn block_by_block_equals_a_whole_play_bit_for_bit() {
        let req = PlayRequest { phase: Phase::Iteration, cycle: 4, lead_in: 1, measured: 2 };
        let (n, block) = (1000, 96);
        let drive: Vec<f64> = (0..n).map(|i| 500.0 * (0.05 * i as f64).sin()).collect();
        let mut whole = vec![0.0; 2 * n * 2];
        rig().play(&req, &drive, &mut whole).unwrap();
        let mut task = PlantTask::new(rig());
        let bpc = n.div_ceil(block);
        let mut measured = Vec::new();
        for rep in 0..3 {
            for b in 0..bpc {
                let valid = block.min(n - b * block);
                let h = BlockHeader::signal(&req, rep, b as u32, bpc as u32, valid as u32);
                let mut out = vec![0.0; valid * 2];
                let o = task.on_block(&h, &drive[b * block..b * block + valid], &mut out).unwrap();
                assert_eq!(o, BlockOutcome::Done);
                if rep >= 1 {
                    measured.extend_from_slice(&out);
                }
            }
        }
        assert!(measured.iter().zip(&whole).all(|(a, b)| a.to_bits() == b.to_bits()));
    }

    #[test]
    fn a_diverged_play_stays_diverged_until_the_next_play() {
        let req = PlayRequest { phase: Phase::Iteration, cycle: 1, lead_in: 0, measured: 1 };
        let mut task = PlantTask::new(rig());
        let mut out = vec![0.0; 8];
        let huge = [1e300; 4];
        assert_eq!(
            task.on_block(&BlockHeader::signal(&req, 0, 0, 3, 4), &huge, &mut out).unwrap(),
            BlockOutcome::Diverged
        );
        assert_eq!(
            task.on_block(&BlockHeader::signal(&req, 0, 1, 3, 4), &[0.0; 4], &mut out).unwrap(),
            BlockOutcome::Diverged
        );
        let next = PlayRequest { cycle: 2, ..req };
        assert_eq!(
            task.on_block(&BlockHeader::signal(&next, 0, 0, 3, 4), &[1.0; 4], &mut out).unwrap(),
            BlockOutcome::Done
        );
    }
}
