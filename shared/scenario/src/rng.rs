//! Seed-derived randomness: every random choice is drawn from a stream named by the scenario
//! seed and the (purpose, cycle, channel) it serves, never from timing or thread order, so one
//! process or three give bit-identical drives.

use rand::SeedableRng;
use rand_chacha::ChaCha12Rng;

/// What a random stream is used for (part of its identity).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Purpose {
    /// Phases of a simulated road force.
    TargetForce = 0,
    /// Measurement noise added to the target.
    TargetNoise = 1,
    /// Phases or samples of an identification signal.
    IdentSignal = 2,
    /// Measurement noise on identification responses.
    IdentNoise = 3,
    /// Measurement noise on iteration responses.
    IterationNoise = 4,
}

/// The random stream for `(seed, purpose, cycle, channel)`.
pub fn stream(seed: u64, purpose: Purpose, cycle: u32, channel: u32) -> ChaCha12Rng {
    let mut rng = ChaCha12Rng::seed_from_u64(seed);
    rng.set_stream(((purpose as u64) << 56) | ((cycle as u64) << 24) | (channel as u64 & 0xff_ffff));
    rng
}

/// The generator type behind every stream.
pub type Stream = ChaCha12Rng;
