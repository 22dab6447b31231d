//! The study's result files' contents: `mc_summary.json` (per statistic and overall), `mc_timing.json`, a row of
//! `mc_runs.csv`.

use super::statistic::Statistic;
use super::steps::QuantileMode;
use serde::Serialize;

pub use ekfslam_eval::verdict::Verdict;

/// Seeds of bumped runs listed in `mc_summary.json` (all of them are in `mc_runs.csv`).
pub const BUMPED_SEEDS_LISTED: usize = 100;

fn verdict_name<S: serde::Serializer>(v: &Verdict, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(v.name())
}

/// The rule, printed with every verdict.
pub fn verdict_rule(confidence: f64) -> String {
    format!(
        "each run's time average of the statistic per dof is 1 for a consistent filter, whatever the correlation \
         between its steps; a two-sided Student-t test of the mean of these M per-run averages against 1 (their \
         spread measured across runs) at level α/k, for the k statistics with data (α = {:.2}, Bonferroni: the \
         overall verdict calls a consistent filter inconsistent with probability at most α): consistent when not \
         rejected, else optimistic (mean above 1) or pessimistic (below); degenerate when some runs lack a value \
         where others have one (pose and position NEES at any step; map NEES and NIS where a factorisation failed); \
         overall: consistent when every statistic with data is, else degenerate or optimistic if any is, else \
         pessimistic. The per-step {:.0} % bounds are shown, not judged.",
        1.0 - confidence,
        100.0 * confidence
    )
}

/// Summary of one statistic over the run.
#[derive(Clone, Debug, PartialEq, Serialize)]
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
    /// Standard error of `run_average_per_dof`, from the spread across runs.
    pub std_error: Option<f64>,
    /// Two-sided p-value of "the mean is 1".
    pub p_value: Option<f64>,
    /// The level this statistic was tested at (α/k).
    pub level: f64,
    #[serde(serialize_with = "verdict_name")]
    pub verdict: Verdict,
}

/// `mc_summary.json`. Every run's seed and numbers are in `mc_runs.csv`.
#[derive(Clone, Debug, PartialEq, Serialize)]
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
    #[serde(serialize_with = "verdict_name")]
    pub verdict: Verdict,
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
    #[serde(skip_serializing_if = "Option::is_none")]
    pub association: Option<McAssociation>,
    pub version: &'static str,
}

/// `mc_timing.json` (kept out of the files compared across thread counts).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct McTiming {
    pub runs: usize,
    pub threads: usize,
    pub seconds: f64,
    pub runs_per_second: f64,
    /// Mean over runs of `filter.update` per scan (association, correction, management), seconds.
    pub update_s_per_scan: Option<f64>,
    pub version: &'static str,
}

/// One row of `mc_runs.csv`: one run, so that a bad one can be found and repeated with `ekfslam run --seed`.
#[derive(Clone, Debug, PartialEq, Serialize)]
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
#[derive(Clone, Debug, PartialEq, Serialize)]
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
