//! Estimators behind `ekfslam calibrate`, which fits a scenario's noise parameters (odometry and sensor) to a
//! recorded log with ground truth, over plain data the harness gathers from that source.
//!
//! - [`motion`] — odometry: per-step inversion of the true increment into (v̂, ω̂, γ̂), the systematic
//!   scale of v and ω, a time offset in whole steps, the α1…α6 of the velocity model by maximum
//!   likelihood per step, an additive R.
//! - [`window`] — the α1…α6 by maximum likelihood over windows of consecutive steps (first-order
//!   propagation of the per-step noise through the window), with the ground truth's jitter fitted beside
//!   them: for real data, whose ground truth jitters by more than a short step moves.
//! - [`velocity`] — the velocity motion model both odometry fits use: a step's end pose and its
//!   Jacobians.
//! - [`sensor`] — range-bearing sensor: σ_r0, k_r (σ_r = σ_r0 + k_r·r) and σ_b from per-measurement
//!   residuals, robustly; the sensor floor (each landmark mapped from its measurements at the true poses).
//! - `ml` (private) — the maximum-likelihood fit both use: a zero-mean normal residual whose variance or
//!   standard deviation is linear in two non-negative parameters.

mod ml;
pub mod motion;
pub mod sensor;
pub mod velocity;
pub mod window;
