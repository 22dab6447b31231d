//! Integration tests of the simulator, in one test binary.

mod alloc;
mod car;
mod config_errors;
mod determinism;
mod landmarks;
mod limits;
mod motion;
mod noise;
mod odometry;
mod pinned;
mod plan;
mod properties;
mod sensor;
mod util;
