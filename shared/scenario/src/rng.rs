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

/// The splitmix64 finaliser: a bijection of `u64` that spreads nearby inputs over unrelated
/// outputs (run ids from pid and time, the soak's generator).
pub fn mix64(x: u64) -> u64 {
    let mut z = x;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// splitmix64: a tiny, well-mixed generator for choices that need reproducibility but not
/// statistical quality (fault points of a soak). Campaign randomness uses [`stream`].
#[derive(Debug, Clone)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The next number of the sequence.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        mix64(self.0)
    }

    /// A number in `0..n` (`n > 0`).
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n
    }
}

/// FNV-1a 64: a checksum for files rigloop writes and reads back (checkpoints), cheap enough to
/// compute while streaming. Not a cryptographic hash: digests of drives use SHA-256.
#[derive(Debug, Clone, Copy)]
pub struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
}

impl Fnv1a {
    /// Adds `bytes` to the hash.
    pub fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 ^= *b as u64;
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }

    /// The hash of everything written so far.
    pub fn finish(self) -> u64 {
        self.0
    }

    /// The hash of `bytes`.
    pub fn of(bytes: &[u8]) -> u64 {
        let mut h = Fnv1a::default();
        h.write(bytes);
        h.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_known_values() {
        // published FNV-1a 64 test vectors
        assert_eq!(Fnv1a::of(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(Fnv1a::of(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(Fnv1a::of(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn splitmix64_reference_sequence() {
        // first outputs of splitmix64 seeded with 0 (Vigna's reference implementation)
        let mut r = SplitMix64(0);
        assert_eq!(r.next_u64(), 0xe220_a839_7b1d_cdaf);
        assert_eq!(r.next_u64(), 0x6e78_9e6a_a1b9_65f4);
    }
}
