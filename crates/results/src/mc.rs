//! The files of a Monte-Carlo study: `mc_summary.json` (per statistic and overall), `mc_steps.csv`, `mc_runs.csv`
//! and `mc_timing.json`.

use ekfslam_eval::verdict::{Power, TestOutcome, Verdict, WindowJudgement};
use serde::{Deserialize, Serialize};

use crate::run::StepRow;

/// The statistics judged.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Statistic {
    PoseNees,
    PositionNees,
    MapNees,
    Nis,
}

impl Statistic {
    /// Whether a sound run must have a value in this row: the pose and position NEES at every step (a pose
    /// covariance is positive definite throughout a sound run); the map NEES and the NIS where the row counts dof
    /// for them (a map that exists and was due, a re-observation) — a missing value there is a failed factorisation.
    pub fn expected(self, r: &StepRow) -> bool {
        match self {
            Self::PoseNees | Self::PositionNees => true,
            Self::MapNees => r.map_dof > 0,
            Self::Nis => r.nis_dof > 0,
        }
    }
    pub const ALL: [Statistic; 4] = [Self::PoseNees, Self::PositionNees, Self::MapNees, Self::Nis];
    pub fn index(self) -> usize {
        self as usize
    }
    /// Whether the dof differ between runs and steps (the map grows, re-observations vary): shown per dof.
    pub fn per_dof(self) -> bool {
        matches!(self, Self::MapNees | Self::Nis)
    }
    pub fn name(self) -> &'static str {
        match self {
            Self::PoseNees => "pose_nees",
            Self::PositionNees => "position_nees",
            Self::MapNees => "map_nees",
            Self::Nis => "nis",
        }
    }
    /// The value and its dof in one run's step row.
    pub fn of(self, r: &StepRow) -> Option<(f64, usize)> {
        match self {
            Self::PoseNees => r.pose_nees.map(|v| (v, 3)),
            Self::PositionNees => r.position_nees.map(|v| (v, 2)),
            Self::MapNees => r.map_nees.map(|v| (v, r.map_dof)),
            Self::Nis => r.nis.map(|v| (v, r.nis_dof)).filter(|(_, d)| *d > 0),
        }
    }
}

/// How the spread across runs is computed, decided from the size of the study before it starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum QuantileMode {
    /// Every value is kept; nearest-rank quantiles.
    Exact,
    /// A DDSketch per step and statistic, relative accuracy [`SKETCH_RELATIVE_ACCURACY`].
    Sketch,
}

/// One row of `mc_steps.csv`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct McStepRow {
    pub step: u64,
    /// Runs alive at this step: fewer than the study's at the end, where runs ended earlier.
    pub runs: usize,
    pub pose_mean: Option<f64>,
    pub pose_dof: usize,
    pub pose_lo: Option<f64>,
    pub pose_hi: Option<f64>,
    pub pose_median: Option<f64>,
    pub pose_p05: Option<f64>,
    pub pose_p95: Option<f64>,
    pub position_mean: Option<f64>,
    pub position_dof: usize,
    pub position_lo: Option<f64>,
    pub position_hi: Option<f64>,
    pub position_median: Option<f64>,
    pub position_p05: Option<f64>,
    pub position_p95: Option<f64>,
    pub map_mean: Option<f64>,
    pub map_dof: usize,
    pub map_lo: Option<f64>,
    pub map_hi: Option<f64>,
    pub map_per_dof: Option<f64>,
    pub map_median: Option<f64>,
    pub map_p05: Option<f64>,
    pub map_p95: Option<f64>,
    pub nis_mean: Option<f64>,
    pub nis_dof: usize,
    pub nis_lo: Option<f64>,
    pub nis_hi: Option<f64>,
    pub nis_per_dof: Option<f64>,
    pub nis_median: Option<f64>,
    pub nis_p05: Option<f64>,
    pub nis_p95: Option<f64>,
    pub position_rmse_m: Option<f64>,
    pub heading_rmse_rad: Option<f64>,
}

/// Summary of one statistic over the run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StatSummary {
    pub statistic: Statistic,
    /// Time average of the per-step mean over runs, in the statistic's own unit (a pose NEES has 3 dof, a
    /// position NEES 2; the map NEES and the NIS a dof that varies: see `anees_per_dof`). A number, not a test:
    /// steps are correlated.
    pub anees: Option<f64>,
    /// Time average of the per-step median over runs, in the same unit.
    pub anees_median: Option<f64>,
    /// Time average of the per-step mean divided by its dof per run (1 when consistent).
    pub anees_per_dof: Option<f64>,
    /// Time average of the per-step median divided by its dof per run.
    pub anees_median_per_dof: Option<f64>,
    pub steps_judged: usize,
    pub fraction_in_bounds: Option<f64>,
    pub fraction_above: Option<f64>,
    pub fraction_below: Option<f64>,
    /// First step from which the average stays above the upper bound to the end, if any.
    pub stays_above_from_step: Option<u64>,
    /// Steps at which some live runs had no value (always 0 for a sound run of the pose and position NEES; for the
    /// map NEES and NIS, steps where a factorisation failed).
    pub steps_with_missing_runs: usize,
    /// Runs with a value of the statistic: the sample of the test.
    pub runs_judged: usize,
    /// Mean over runs of each run's time average per dof: what the verdict tests against 1.
    pub run_average_per_dof: Option<f64>,
    /// Median over runs of the same.
    pub run_average_per_dof_median: Option<f64>,
    /// Standard error of `run_average_per_dof`, from the spread across runs, and the largest a consistent filter
    /// can have, √(Σ B_i)/M (B_i the bound on run i's variance).
    pub std_error: Option<f64>,
    pub bounded_std_error: Option<f64>,
    /// Two-sided p-value of "the mean is 1", from the measured spread (the `mean` test).
    pub p_value: Option<f64>,
    /// The level this statistic was tested at (α/k), shared by its tests.
    pub level: f64,
    pub verdict: Verdict,
    /// The verdict in one line, with its cause ("optimistic: 2 of 200 runs diverged (runs 17, 141)").
    pub reason: String,
    /// Each test's statistic, p-value, level and finding.
    pub tests: VerdictTests,
    /// The runs that diverged, with their seeds.
    pub divergence: DivergenceReport,
    /// The drift test, one per window of the study's steps.
    pub windows: Vec<WindowJudgement>,
    /// The first window (1-based) of the last stretch of optimistic windows, when the last window is optimistic.
    pub first_optimistic_window: Option<usize>,
    /// Whether the study could have seen a 30 % error (absent without a spread to measure).
    pub power: Option<Power>,
}

/// The verdict's tests of one statistic (absent when too few runs have a value).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct VerdictTests {
    /// The mean with its measured spread (a skewness-corrected t test).
    pub mean: Option<TestOutcome>,
    /// The mean with the largest spread a consistent filter can have (a Chernoff bound).
    pub bounded_mean: Option<TestOutcome>,
    /// The runs' spread around 1 against what a consistent filter can have.
    pub spread: Option<TestOutcome>,
}

/// The divergence test: a run diverged when its statistic stayed above the single-step threshold (at level
/// `step_level`) for `min_streak` consecutive values.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DivergenceReport {
    pub min_streak: u64,
    pub step_level: f64,
    /// A consistent study has a diverged run with at most this probability.
    pub level: f64,
    pub runs: Vec<DivergedRunRow>,
}

/// One diverged run: `ekfslam run SCENARIO --seed SEED` repeats it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DivergedRunRow {
    pub run: usize,
    pub seed: u64,
    /// First step of its first stretch above the threshold long enough, and its longest stretch.
    pub from_step: u64,
    pub longest_streak: u64,
}

/// `mc_summary.json`. Every run's seed and numbers are in `mc_runs.csv`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct McSummary {
    pub scenario: String,
    pub runs: usize,
    pub confidence: f64,
    /// Run `i` has the seed `run_seed(base_seed, i)` (column `seed` of `mc_runs.csv`).
    pub base_seed: u64,
    /// Pose NEES dof and the bounds of its M-run average (M = 50 → [2.36, 3.72]).
    pub dof: usize,
    pub bounds: [f64; 2],
    /// Pose NEES (3 dof), time average of the per-step mean over runs (3 when consistent), and of the median.
    pub anees_pose: Option<f64>,
    pub anees_pose_median: Option<f64>,
    /// Position NEES (2 dof), likewise.
    pub anees_position: Option<f64>,
    pub anees_position_median: Option<f64>,
    /// Joint map NEES per dof, time average of the per-step mean (1 when consistent), and of the median.
    pub anees_map_per_dof: Option<f64>,
    pub anees_map_median_per_dof: Option<f64>,
    /// Stacked NIS per dof, time average of the per-step mean (1 when consistent), and of the median.
    pub mean_nis_per_dof: Option<f64>,
    pub median_nis_per_dof: Option<f64>,
    /// Pose NEES share of steps inside its bounds.
    pub fraction_in_bounds: Option<f64>,
    pub verdict: Verdict,
    /// The overall verdict in one line: the reasons of the statistics that decide it.
    pub reason: String,
    pub rule: String,
    pub statistics: Vec<StatSummary>,
    /// How the per-step median and 5–95 % columns of `mc_steps.csv` were computed (`exact`, or `sketch` with
    /// `quantile_relative_accuracy`), decided by the study's size.
    pub quantiles: QuantileMode,
    pub quantile_relative_accuracy: Option<f64>,
    pub position_rmse_m: Option<f64>,
    pub heading_rmse_rad: Option<f64>,
    pub landmark_mae_m: Option<[f64; 2]>,
    pub runs_with_bumps: usize,
    /// The seeds of the first [`BUMPED_SEEDS_LISTED`] runs with a bump (all are in `mc_runs.csv`).
    pub bumped_seeds: Vec<u64>,
    /// Data association over the runs, when the source labels its observations.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub association: Option<McAssociation>,
    pub version: String,
}

/// `mc_timing.json` (kept out of the files compared across thread counts).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct McTiming {
    pub runs: usize,
    pub threads: usize,
    pub seconds: f64,
    pub runs_per_second: f64,
    /// Mean over runs of `filter.update` per scan (association, correction, management), seconds.
    pub update_s_per_scan: Option<f64>,
    pub version: String,
}

/// One row of `mc_runs.csv`: one run, so that a bad one can be found and repeated with `ekfslam run --seed`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRow {
    pub run: usize,
    pub seed: u64,
    pub steps: u64,
    pub position_rmse_m: Option<f64>,
    pub heading_rmse_rad: Option<f64>,
    pub landmark_rmse_m: Option<f64>,
    pub landmarks_mapped: usize,
    /// The run's time averages per dof (the samples the verdict tests; 1 when consistent).
    pub pose_nees_per_dof: Option<f64>,
    pub position_nees_per_dof: Option<f64>,
    pub map_nees_per_dof: Option<f64>,
    pub nis_per_dof: Option<f64>,
    pub bumps: usize,
    pub waypoints_given_up: usize,
    pub map_nees_failures: usize,
    pub nis_failures: usize,
    /// With `filter.association` other than `known_ids` (empty otherwise): wrong pairings, and landmarks confirmed
    /// from clutter.
    pub pairings_wrong: Option<usize>,
    pub spurious_confirmed: Option<usize>,
}

/// Data association across the runs of a study (`mc_summary.json` → `association`): the per-run counts summed,
/// and the consistency over the runs without a wrong pairing beside all runs (a wrong pairing makes NEES
/// meaningless: this tells which effect one looks at).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct McAssociation {
    pub method: String,
    pub landmark_observations: usize,
    pub pairings_correct: usize,
    pub pairings_wrong: usize,
    /// Wrong pairings per 1000 observations of true landmarks, pooled over the runs.
    pub wrong_per_1000: Option<f64>,
    pub clutter_accepted: usize,
    pub clutter_paired: usize,
    pub clutter_slots_adopted: usize,
    pub missed_reobservations: usize,
    /// Summed over the runs' final maps.
    pub duplicate_landmarks: usize,
    pub spurious_landmarks: usize,
    /// Landmarks confirmed from clutter at any time, summed over runs.
    pub spurious_confirmed: usize,
    pub runs_without_wrong_pairing: usize,
    /// Runs in which no landmark was ever confirmed from clutter, and their share.
    pub runs_without_spurious: usize,
    pub fraction_runs_without_spurious: f64,
    pub runs_with_duplicates: usize,
    /// Means over runs of the final GOSPA and its parts (c, p as in the runs).
    pub mean_gospa: Option<f64>,
    pub mean_gospa_localisation: Option<f64>,
    pub mean_gospa_missed: Option<f64>,
    pub mean_gospa_false: Option<f64>,
    pub gospa_cutoff: Option<f64>,
    pub gospa_order: Option<f64>,
    pub jcbb_nodes_max: u64,
    pub jcbb_budget_exhausted_scans: usize,
    /// ANEES (pose, 3 dof) and map NEES per dof over all runs, and over the runs without a wrong pairing.
    pub anees_pose_all_runs: Option<f64>,
    pub anees_pose_without_wrong_pairings: Option<f64>,
    pub anees_landmarks_all_runs: Option<f64>,
    pub anees_landmarks_without_wrong_pairings: Option<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_map_nees_or_nis_counts_as_missing() {
        let row = |map_dof, map_nees, nis_dof, nis| StepRow {
            map_dof,
            map_nees,
            nis_dof,
            nis,
            ..StepRow::default()
        };
        assert!(Statistic::MapNees.expected(&row(4, None, 0, None)));
        assert!(!Statistic::MapNees.expected(&row(0, None, 0, None)));
        assert!(Statistic::Nis.expected(&row(0, None, 2, None)));
        assert!(!Statistic::Nis.expected(&row(0, None, 0, None)));
        assert!(Statistic::PoseNees.expected(&row(0, None, 0, None)));
    }
}
