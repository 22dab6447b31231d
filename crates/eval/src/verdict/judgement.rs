//! What judging a statistic gives: its verdict, its reason and every test's parts.

use serde::{Deserialize, Serialize};

use super::Verdict;

/// The outcome of one test.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TestOutcome {
    /// The test's statistic: t for the t tests, the z of the mean with its bounded standard error for the bounded
    /// mean test, mean |a − 1| over its largest consistent expectation for the spread test.
    pub statistic: f64,
    /// The p-value (for the bounded tests an upper bound on it).
    pub p_value: f64,
    /// The level the test was run at (its share of the statistic's level).
    pub level: f64,
    /// `Consistent` when not rejected, else the direction found.
    pub verdict: Verdict,
}

/// The drift test of one window.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WindowJudgement {
    /// 1-based.
    pub window: usize,
    pub first_step: u64,
    pub last_step: u64,
    /// Runs with a value in the window.
    pub runs: usize,
    /// Mean over those runs of their window averages per dof.
    pub mean_per_dof: Option<f64>,
    /// The t test of that mean against 1 (at least two runs).
    pub test: Option<TestOutcome>,
}

/// A run that stayed above its divergence threshold for the required stretch.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DivergedRun {
    /// Index in the samples judged: the run index when the harness passes one sample (or `None`) per run.
    pub run: usize,
    /// First step of its first stretch above the threshold long enough.
    pub from_step: u64,
    /// Its longest stretch above the threshold, in values.
    pub longest_streak: u64,
}

/// The divergence test.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Divergence {
    /// L: consecutive values above the threshold that make a run diverged.
    pub min_streak: u64,
    /// β: the per-value level of the threshold.
    pub step_level: f64,
    /// The test's level: a consistent study has a diverged run with at most this probability.
    pub level: f64,
    pub runs: Vec<DivergedRun>,
}

/// Could the study have seen a 30 % error?
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Power {
    /// The error in NEES per dof (0.3).
    pub effect: f64,
    /// The power required (0.8).
    pub target: f64,
    /// The power of the mean's t test at its level against that error, at the upper 90 % confidence limit of the
    /// measured spread.
    pub power: f64,
    /// The fewest runs that would reach the target at that spread, when the verdict is inconclusive.
    pub runs_needed: Option<usize>,
}

/// The judgement of one statistic: its verdict, a one-line reason, and every test's parts.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Judgement {
    pub verdict: Verdict,
    /// One line for a person, e.g. "optimistic: 2 of 200 runs diverged (runs 17, 141)".
    pub reason: String,
    /// α/k, the statistic's level, shared by its tests.
    pub level: f64,
    /// Runs with a value: the sample.
    pub runs: usize,
    /// Mean over those runs of their time averages per dof (1 when consistent), and the median.
    pub mean_per_dof: Option<f64>,
    pub median_per_dof: Option<f64>,
    /// Standard error of the mean from the measured spread across runs, and the largest a consistent filter can
    /// have, √(Σ B_i)/M.
    pub std_error: Option<f64>,
    pub bounded_std_error: Option<f64>,
    /// Test 1: the mean, measured spread.
    pub mean_test: Option<TestOutcome>,
    /// Test 2: the mean, bounded spread.
    pub bounded_mean_test: Option<TestOutcome>,
    /// Test 3: the excess spread.
    pub spread_test: Option<TestOutcome>,
    /// Test 4.
    pub divergence: Divergence,
    /// Test 5, one per window.
    pub windows: Vec<WindowJudgement>,
    /// The first window of the last stretch of optimistic windows (1-based), when the last window with a test is
    /// optimistic.
    pub first_optimistic_window: Option<usize>,
    pub power: Option<Power>,
}
