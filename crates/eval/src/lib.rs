//! Evaluation computations for ekfslam, over plain data (slices of `[f64; 2]` / `[f64; 3]`, small structs).
//! This crate knows nothing of the harness, the simulator, the filter or files: the harness gathers the
//! numbers, calls these functions, and writes the results.
//!
//! What lives where:
//! - [`align`] — least-squares SE(2) alignment of corresponding points (closed form, no scale), and a robust
//!   variant that leaves out pairs far above the median residual and refits to a fixed point.
//! - [`association`] — scoring data association against truth labels: correct and wrong pairings, clutter
//!   accepted, missed re-observations, duplicate and spurious landmarks.
//! - [`ate`] — absolute trajectory error (position and wrapped-heading RMSE), raw and aligned.
//! - [`gospa`] — the GOSPA metric (α = 2) between a true and an estimated point set, split into
//!   localisation, missed and false parts, with the optimal assignment by Kuhn–Munkres.
//! - [`labels`] — the label check: align an estimated map to the survey robustly, flag landmarks whose
//!   estimate lies much nearer another surveyed landmark than its own, and score the map with and without
//!   them.
//! - [`calibrate`] — estimators behind `ekfslam calibrate`: odometry scale and time offset, motion noise
//!   α1…α6 by maximum likelihood (per step, or over windows with the ground truth's jitter fitted beside
//!   them), an additive R, the range-bearing sensor noise (robust), and the sensor floor.
//! - [`chi2`] — the default confidence and the χ² bounds of an average of M NEES or NIS statistics.
//! - [`verdict`] — the Monte-Carlo verdict: each run of a statistic followed step by step into a small sample
//!   (time and window averages, variance bound, divergence), then five tests of the M samples sharing the level
//!   (a skewness-corrected t test of the mean, Chernoff bounds on the mean and the spread that hold whatever the
//!   correlation between steps, divergence, drift over windows), Bonferroni over the statistics judged together,
//!   and inconclusive where the study is too small to see a 30 % error.
//! - [`wrap_angle`] — the angle wrap to (−π, π], bit-identical to the filter's.
//!
//! Every function validates its input and returns an [`EvalError`] naming what is wrong, never panics.

pub mod align;
pub mod association;
pub mod ate;
pub mod calibrate;
pub mod chi2;
mod error;
pub mod gospa;
pub mod labels;
mod stats;
pub mod verdict;

pub use error::EvalError;
pub use stats::wrap_angle;
