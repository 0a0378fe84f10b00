//! What the estimator asks of a rig: play one drive cycle, with lead-in repetitions, and return
//! the measured repetitions. Shared because it crosses the estimator/plant process boundary.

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
    /// The phase for a header value.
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
