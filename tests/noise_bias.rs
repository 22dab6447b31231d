//! The filter's range-dependent noise must not bias the map. The simulator draws σ_r = σ_r0 + k_r·r at
//! the true range; when the filter evaluated its Q at the *measured* range, long readings got less weight and every
//! landmark was pulled towards the robot by about 2·k_r·σ (square, 200 runs: −2.2 mm radially, ≈ 3 standard errors).
//! The filter now evaluates the model at its predicted range, so the pooled signed radial error must be zero within
//! its standard error.

use ekfslam_harness::filter::configured;
use ekfslam_harness::runner::{self, RunOptions};
use ekfslam_harness::scenario::load_config;
use ekfslam_harness::source::make_source;
use ekfslam_study::mc::run_seed;

use crate::util::*;

/// Per run: the mean over its mapped landmarks of the signed radial error (m̂ − m)·u, u the unit vector from the
/// centre of the robot's square path to the true landmark (outwards positive). Runs are independent; the landmarks
/// of one run are not (they share the robot's errors), hence one value per run.
fn radial_errors(runs: usize) -> Vec<f64> {
    let cfg = load_config(&scenario("square"), &[]).unwrap();
    let centre = [0.25, 0.25];
    (0..runs)
        .map(|i| {
            let seed = run_seed(1009, i);
            let mut source = make_source(&cfg, seed).unwrap();
            let r = runner::run_filter(
                &cfg,
                source.as_mut(),
                &configured(&cfg),
                (i, seed),
                RunOptions {
                    max_steps: cfg.steps,
                    recorder: None,
                    progress: None,
                },
            )
            .unwrap();
            let (truth, landmarks) = (&r.metrics.truth, &r.metrics.totals.landmarks);
            let e: Vec<f64> = landmarks
                .iter()
                .filter_map(|l| {
                    let t = truth.get(&l.id)?;
                    let (ux, uy) = (t[0] - centre[0], t[1] - centre[1]);
                    let n = (ux * ux + uy * uy).sqrt();
                    Some(((l.x - t[0]) * ux + (l.y - t[1]) * uy) / n)
                })
                .collect();
            assert!(!e.is_empty(), "run {i} mapped nothing");
            e.iter().sum::<f64>() / e.len() as f64
        })
        .collect()
}

#[test]
fn the_range_dependent_noise_does_not_pull_the_map_towards_the_robot() {
    let runs = if full() { 400 } else { 200 };
    let e = radial_errors(runs);
    let m = e.len() as f64;
    let mean = e.iter().sum::<f64>() / m;
    let sd = (e.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (m - 1.0)).sqrt();
    let se = sd / m.sqrt();
    // The old bias (−2.2 mm) was about three standard errors at 200 runs; two standard errors is a 95 % test at a
    // fixed seed set, and |mean| must also be far below the old bias.
    assert!(
        mean.abs() < 2.0 * se && mean.abs() < 1e-3,
        "pooled radial landmark error {:.3} mm ± {:.3} mm (s.e.) over {runs} runs",
        1e3 * mean,
        1e3 * se
    );
}
