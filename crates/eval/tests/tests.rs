//! Integration tests of ekfslam-eval through its public API, as the harness calls it.

mod synthetic;
mod verdict_level;
mod verdict_power;
mod verdict_samples;
