//! Named random streams. One seed keys ChaCha12; each stream is a distinct ChaCha nonce, so the streams are
//! independent and one consumer drawing more or fewer numbers never shifts another's.

use rand::SeedableRng;
use rand_chacha::ChaCha12Rng;

/// The independent random streams of one simulation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RngStream {
    /// Motion noise: the velocity model's (v̂, ω̂, γ̂), three draws per step; a car's (speed, steering), two.
    Motion,
    /// Detection draws and measurement noise, a fixed number per landmark per scan.
    Sensor,
    /// The number and places of false detections.
    Clutter,
    /// Random landmark layouts.
    Landmarks,
    /// The true start drawn from N(μ0, Σ0).
    InitialPose,
    /// The order of anonymous detections.
    DetectionOrder,
}

impl RngStream {
    /// The ChaCha stream (nonce) number. Fixed forever: changing one changes every recorded result.
    pub const fn number(self) -> u64 {
        match self {
            RngStream::Motion => 1,
            RngStream::Sensor => 2,
            RngStream::Clutter => 3,
            RngStream::Landmarks => 4,
            RngStream::InitialPose => 5,
            RngStream::DetectionOrder => 6,
        }
    }

    /// A generator for this stream of `seed`.
    pub fn rng(self, seed: u64) -> ChaCha12Rng {
        let mut rng = ChaCha12Rng::seed_from_u64(seed);
        rng.set_stream(self.number());
        rng
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn streams_of_one_seed_differ_and_repeat() {
        let draw = |s: RngStream, seed| -> Vec<u64> {
            let mut r = s.rng(seed);
            (0..4).map(|_| r.random()).collect()
        };
        assert_eq!(draw(RngStream::Motion, 7), draw(RngStream::Motion, 7));
        assert_ne!(draw(RngStream::Motion, 7), draw(RngStream::Sensor, 7));
        assert_ne!(draw(RngStream::Motion, 7), draw(RngStream::Motion, 8));
    }
}
