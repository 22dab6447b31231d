//! End-to-end tests of the `ekfslam` binary and the harness: one test binary, modules by topic.

mod util;

mod association;
mod cli;
mod compare;
mod datasets;
mod filter_seam;
mod hostile;
mod installed;
mod mc;
mod noise_bias;
mod realdata;
mod recording;
mod shard;
mod slurm;
mod soak;
mod sweep;
mod verdict_power;
