//! The files of a comparison: `compare.json`, `compare.csv` and `compare_timing.json`.

use serde::{Deserialize, Serialize};

use crate::mc::StatSummary;

/// One filter's line of the comparison (`compare.json`, `compare.csv`). NEES figures are on the pose's 3-dof
/// scale (3 when consistent), as the literature reports them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CompareRow {
    pub filter: String,
    pub runs: usize,
    /// Time average of the M-run average pose NEES (ANEES).
    pub pose_anees: Option<f64>,
    /// The median run's time-average pose NEES (robust to the single runs that diverge).
    pub pose_anees_median_run: Option<f64>,
    /// Two-sided bounds of the M-run average pose NEES.
    pub pose_bounds_lo: f64,
    pub pose_bounds_hi: f64,
    /// Share of steps whose M-run average pose NEES lies inside the bounds.
    pub pose_fraction_in_bounds: Option<f64>,
    /// First step from which the average pose NEES stays above the upper bound to the end (none: it does not).
    pub pose_above_bounds_from_step: Option<u64>,
    /// Map NEES and stacked NIS per dof, time averaged (1 when consistent).
    pub map_nees_per_dof: Option<f64>,
    pub nis_per_dof: Option<f64>,
    pub verdict: String,
    /// Over every step of every run.
    pub position_rmse_m: Option<f64>,
    pub heading_rmse_rad: Option<f64>,
    /// Final maps against the truth, over every mapped landmark of every run.
    pub landmark_rmse_m: Option<f64>,
    /// Mean over runs of the final map's RMSE after the least-squares SE(2) alignment onto the truth, and of the
    /// absolute rotation that alignment needed (the map's rotation against the survey).
    pub landmark_rmse_aligned_m: Option<f64>,
    pub map_rotation_deg: Option<f64>,
    pub runs_with_bumps: usize,
}

/// `compare.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CompareSummary {
    pub scenario: String,
    pub source: String,
    /// Which pose the controller steered by (the same controls for every filter).
    pub controller: String,
    pub runs: usize,
    pub confidence: f64,
    pub base_seed: u64,
    pub seeds: Vec<u64>,
    pub rows: Vec<CompareRow>,
    /// Each filter's full statistics, as `mc` reports them.
    pub statistics: Vec<FilterStatistics>,
    pub version: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FilterStatistics {
    pub filter: String,
    pub statistics: Vec<StatSummary>,
}

/// `compare_timing.json` (kept out of the files that must repeat byte for byte).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CompareTiming {
    pub threads: usize,
    pub seconds: f64,
    pub filters: Vec<FilterTiming>,
    pub version: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FilterTiming {
    pub filter: String,
    /// Mean over runs of the run's compute time (source, filter, metrics) per step. Runs share the cores, so
    /// compare filters at one thread count.
    pub seconds_per_step: Option<f64>,
}
