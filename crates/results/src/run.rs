//! The files of one run: a row of `steps.csv` per step, `landmarks.csv`, `summary.json` and `timing.json`.

use serde::{Deserialize, Serialize};

/// Writes a time rounded to nanoseconds, so that `k · dt` prints as `62.3`, not `62.300000000000004`.
pub fn serialize_time<S: serde::Serializer>(t: &f64, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_f64(round_time(*t))
}

/// A time rounded to nanoseconds (what `steps.csv` and the TUM files show).
pub fn round_time(t: f64) -> f64 {
    if t.is_finite() && t.abs() < 1e9 {
        (t * 1e9).round() / 1e9
    } else {
        // Beyond 1e9 s (absolute data-set times) a double has no nanoseconds left to round.
        t
    }
}

/// One row of `steps.csv`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepRow {
    pub step: u64,
    /// Seconds since the start (data sets: their own clock), rounded to nanoseconds when written.
    #[serde(serialize_with = "serialize_time")]
    pub time: f64,
    pub true_x: Option<f64>,
    pub true_y: Option<f64>,
    pub true_theta: Option<f64>,
    pub est_x: f64,
    pub est_y: f64,
    pub est_theta: f64,
    pub sigma_x: f64,
    pub sigma_y: f64,
    pub sigma_theta: f64,
    pub position_error: Option<f64>,
    pub heading_error: Option<f64>,
    /// Pose NEES (3 dof).
    pub pose_nees: Option<f64>,
    /// Position-only NEES (2 dof).
    pub position_nees: Option<f64>,
    /// Joint NEES of all mapped landmarks (2L dof, from the full map block: landmark errors are correlated).
    pub map_nees: Option<f64>,
    pub map_dof: usize,
    /// Stacked NIS of this step's re-observations (2k dof).
    pub nis: Option<f64>,
    pub nis_dof: usize,
    pub landmarks_mapped: usize,
    pub updated: usize,
    pub initialised: usize,
    pub rejected: usize,
    pub bumped: bool,
    /// The controller gave up an unreachable waypoint in this step.
    pub gave_up: bool,
    /// Association scored against the truth labels (`ekfslam_eval::association`): observations of true
    /// landmarks, correct and wrong pairings, clutter paired or made a landmark, re-observations of a mapped
    /// landmark that were rejected.
    pub landmark_observations: usize,
    pub pairings_correct: usize,
    pub pairings_wrong: usize,
    pub clutter_accepted: usize,
    pub clutter_paired: usize,
    pub missed_reobservations: usize,
    /// Clutter-born landmarks adopted by a true landmark's pairing (`ekfslam_eval::association`).
    pub clutter_slots_adopted: usize,
    /// Confirmed landmarks beyond the first with the same true origin, and confirmed from clutter, after the step.
    pub duplicate_landmarks: usize,
    pub spurious_landmarks: usize,
    /// Tentative landmarks in the state after the step (association without ids).
    pub tentative_landmarks: usize,
    /// GOSPA (α = 2, `output.gospa_cutoff`, `output.gospa_order`) between the confirmed map and the true
    /// landmarks seen so far, and its parts in p-th power units (localisation + missed + false = gospa^p).
    pub gospa: Option<f64>,
    pub gospa_localisation: Option<f64>,
    pub gospa_missed: Option<f64>,
    pub gospa_false: Option<f64>,
    /// JCBB's search-tree nodes in this scan, and whether its node budget ran out.
    pub jcbb_nodes: u64,
    pub jcbb_budget_exhausted: bool,
}

impl StepRow {
    /// The true pose `[x, y, θ]`, when known.
    pub fn true_pose(&self) -> Option<[f64; 3]> {
        Some([self.true_x?, self.true_y?, self.true_theta?])
    }

    /// The estimated pose `[x, y, θ]`.
    pub fn est_pose(&self) -> [f64; 3] {
        [self.est_x, self.est_y, self.est_theta]
    }
}

/// Final numbers of a run (`summary.json`, without the identification fields the caller adds).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Totals {
    pub steps: u64,
    pub pose_rmse_m: Option<f64>,
    pub heading_rmse_rad: Option<f64>,
    /// Mean absolute error per axis of the mapped landmarks against the truth (the course report's metric).
    pub landmark_mae_m: Option<[f64; 2]>,
    /// Root mean square Euclidean error of the mapped landmarks.
    pub landmark_rmse_m: Option<f64>,
    pub landmarks_mapped: usize,
    pub final_pose: [f64; 3],
    pub final_pose_nees: Option<f64>,
    /// Mean and median over steps of the pose NEES (3 dof: 3 expected when consistent).
    pub mean_pose_nees: Option<f64>,
    pub median_pose_nees: Option<f64>,
    /// Mean and median NIS of single re-observations, per observation (2 dof each: 2 expected when consistent).
    pub mean_nis_per_observation: Option<f64>,
    pub median_nis_per_observation: Option<f64>,
    pub observations_used: usize,
    pub landmarks_initialised: usize,
    pub observations_rejected: usize,
    pub bumps: usize,
    /// Waypoints the controller gave up because the robot could not reach them in time.
    pub waypoints_given_up: usize,
    /// Steps whose joint map NEES was due but could not be computed (the map block not positive definite): such a
    /// value is left out, never made up, and counted here (Monte-Carlo calls the statistic degenerate).
    pub map_nees_failures: usize,
    /// Steps with re-observations whose stacked NIS could not be computed, counted likewise.
    pub nis_failures: usize,
    /// Final estimate of every mapped landmark: id, x, y, and its error when the truth is known.
    pub landmarks: Vec<LandmarkResult>,
    /// Scores in any frame (aligned map RMSE, ATE) and the label check.
    #[serde(flatten)]
    pub frame: FrameScores,
    /// The per-landmark report (also `landmarks.csv`).
    pub landmark_report: Vec<LandmarkRow>,
    /// Data association scored against the truth labels (present when the source has labels).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub association: Option<AssociationTotals>,
}

/// A run's association score (`summary.json` → `association`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AssociationTotals {
    /// `known_ids`, `nn`, `gnn` or `jcbb`.
    pub method: String,
    pub landmark_observations: usize,
    pub pairings_correct: usize,
    pub pairings_wrong: usize,
    /// Wrong pairings per 1000 observations of true landmarks.
    pub wrong_per_1000: Option<f64>,
    /// Clutter paired with a landmark or made into one; of them, paired.
    pub clutter_accepted: usize,
    pub clutter_paired: usize,
    pub missed_reobservations: usize,
    /// Clutter-born landmarks adopted by a true landmark (the pairing counts as correct; see
    /// `ekfslam_eval::association`).
    pub clutter_slots_adopted: usize,
    /// In the final map.
    pub duplicate_landmarks: usize,
    /// In the final map.
    pub spurious_landmarks: usize,
    /// Landmarks confirmed from clutter at any time of the run (removed later or not).
    pub spurious_confirmed: usize,
    /// Final GOSPA and its parts (p-th power units), with c and p.
    pub gospa: Option<f64>,
    pub gospa_localisation: Option<f64>,
    pub gospa_missed: Option<f64>,
    pub gospa_false: Option<f64>,
    pub gospa_cutoff: f64,
    pub gospa_order: f64,
    /// JCBB: the most nodes one scan visited, and the scans whose node budget ran out.
    pub jcbb_nodes_max: u64,
    pub jcbb_budget_exhausted_scans: usize,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LandmarkResult {
    pub id: u64,
    pub x: f64,
    pub y: f64,
    pub error_m: Option<f64>,
}

/// One mapped landmark (a row of `landmarks.csv`; the first eight column names are the report crate's).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LandmarkRow {
    pub id: u64,
    pub true_x: Option<f64>,
    pub true_y: Option<f64>,
    pub est_x: f64,
    pub est_y: f64,
    pub cov_xx: f64,
    pub cov_xy: f64,
    pub cov_yy: f64,
    /// Distance from the estimate to the surveyed position, as estimated (no alignment).
    pub error_m: Option<f64>,
    /// (m − m_true)ᵀ Σ⁻¹ (m − m_true), 2 dof; absent where Σ is not positive definite or there is no truth.
    pub nees: Option<f64>,
    /// Re-observations used to correct the state (the first sighting only initialises).
    pub observations: usize,
    /// Mean and median NIS of those re-observations, per observation (2 dof: 2 expected when consistent).
    pub mean_nis_per_observation: Option<f64>,
    pub median_nis_per_observation: Option<f64>,
}

/// The map and trajectory scored in any frame, and the label check.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameScores {
    /// Landmark RMSE after the least-squares SE(2) alignment of the map onto the survey (no scale), and the
    /// rotation (degrees) and translation it needed.
    pub landmark_rmse_aligned_m: Option<f64>,
    pub landmark_alignment_rotation_deg: Option<f64>,
    pub landmark_alignment_translation_m: Option<[f64; 2]>,
    /// Absolute trajectory error (position RMSE), as estimated and after aligning the trajectory onto the truth.
    pub ate_m: Option<f64>,
    pub ate_aligned_m: Option<f64>,
    pub ate_alignment_rotation_deg: Option<f64>,
    pub label_check: Option<LabelReport>,
}

/// The label check's findings. `as_labelled` scores every landmark with a surveyed id; `suspects_set_aside` the
/// same without the suspects.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LabelReport {
    pub suspects: Vec<SuspectLabel>,
    pub as_labelled: MapScoreReport,
    pub suspects_set_aside: MapScoreReport,
    /// Landmarks the robust alignment left out of its fit (not necessarily suspects).
    pub fit_outliers: Vec<u64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SuspectLabel {
    pub id: u64,
    pub nearest_surveyed: u64,
    pub d_nearest_m: f64,
    pub d_labelled_m: f64,
    pub message: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapScoreReport {
    pub landmarks: usize,
    pub absolute_rmse_m: f64,
    pub aligned_rmse_m: Option<f64>,
}

/// `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub scenario: String,
    pub seed: u64,
    pub source: String,
    #[serde(flatten)]
    pub totals: Totals,
    /// What the data-set reader noticed (negative ranges, bearings beyond ±π, skipped measurements), one line each.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub dataset_notes: Vec<String>,
    /// Settings that are allowed but probably not meant (a filter assuming no noise), one line each.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
    pub version: String,
}

/// `timing.json`: wall-clock figures, kept apart from the files that must repeat exactly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimingReport {
    pub steps: u64,
    /// Source + filter + metrics per step, seconds.
    pub step_s_without_recording: f64,
    /// The same plus the Rerun recording, seconds.
    pub step_s_with_recording: f64,
    pub recording_enabled: bool,
    /// The whole run, seconds: opening the recording, every step, and finishing the recording (a file's last
    /// columns, footer and sync), as a user waits for it; not reading the scenario or writing the result files.
    /// With and without `--no-record`, the recording's share of a run.
    pub wall_s: f64,
    /// `filter.update` (association, correction, landmark management) per step with observations, seconds.
    pub update_s_per_scan: Option<f64>,
    pub version: String,
}
