//! rigloop's rig interface, what a campaign asks of a rig: play one drive cycle, with lead-in repetitions, and return the
//! measured repetitions. The simulated rig (plant crate) and the plant process behind shared
//! memory (estimator process) both implement [`Rig`], so the campaign never knows which it drives.

/// Campaign phase a played cycle belongs to (part of the block header and of noise identity).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum Phase {
    /// Simulating the road target.
    Target = 0,
    /// Identification of the FRF.
    Identification = 1,
    /// Drive iteration.
    Iteration = 2,
}

impl Phase {
    /// The phase for its numeric value (the wire form).
    pub fn from_u32(v: u32) -> Option<Phase> {
        match v {
            0 => Some(Phase::Target),
            1 => Some(Phase::Identification),
            2 => Some(Phase::Iteration),
            _ => None,
        }
    }
}

/// One request to a rig: play `drive` `lead_in + measured` times from rest, back to back, and
/// return the response of the last `measured` repetitions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlayRequest {
    /// Which phase this play serves.
    pub phase: Phase,
    /// Index within the phase: input or realisation for identification, iteration number for
    /// drive cycles. Together with `phase` it names the play's noise stream.
    pub cycle: u32,
    /// Unmeasured repetitions played first (settling towards periodic steady state).
    pub lead_in: u32,
    /// Measured repetitions.
    pub measured: u32,
}

impl PlayRequest {
    /// Total repetitions of the drive.
    pub fn repetitions(&self) -> u32 {
        self.lead_in + self.measured
    }
}

/// Why a play did not return a measured response.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    /// The specimen's state blew up during the play: a campaign outcome (status `diverged`), not
    /// a fault of the rig. `sample` is where it was detected when the rig knows it.
    #[error("the plant state became non-finite or unbounded{}", match .sample { Some(s) => format!(" at sample {s} of the play"), None => String::new() })]
    Diverged {
        /// Sample index since the start of the play, when known.
        sample: Option<u64>,
    },
    /// The rig could not be reached or failed (a runtime failure).
    #[error("rig failure: {0}")]
    Failure(#[source] Box<dyn std::error::Error + Send + Sync>),
}

/// Something that plays drive cycles: the simulated rig, or the plant process over IPC.
pub trait Rig {
    /// Plays `drive` (one cycle, inputs interleaved) as `request` says and writes the measured
    /// repetitions (outputs interleaved, back to back) into `response`.
    fn play(&mut self, request: &PlayRequest, drive: &[f64], response: &mut [f64]) -> Result<(), RigError>;
}
