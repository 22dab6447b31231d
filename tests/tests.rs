//! End-to-end tests of the `ekfslam` binary and the harness: one test binary, modules by topic.

mod util;

mod cli;
mod compare;
mod datasets;
mod installed;
mod mc;
mod noise_bias;
mod realdata;
mod recording;
