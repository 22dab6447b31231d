//! The files of a sweep: `sweep.json` and `sweep.csv`.

use serde::{Deserialize, Serialize};

/// A row of `sweep.csv` / an entry of `sweep.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepRow {
    pub point: usize,
    pub dir: String,
    /// The point's values (TOML values as JSON).
    pub params: serde_json::Map<String, serde_json::Value>,
    pub verdict: String,
    pub anees_pose: Option<f64>,
    pub anees_pose_median: Option<f64>,
    pub position_rmse_m: Option<f64>,
    pub heading_rmse_rad: Option<f64>,
    pub anees_map_per_dof: Option<f64>,
    pub mean_nis_per_dof: Option<f64>,
}

/// `sweep.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepSummary {
    pub scenario: String,
    pub runs: usize,
    pub confidence: f64,
    pub base_seed: u64,
    pub params: Vec<String>,
    pub points: Vec<SweepRow>,
    pub version: String,
}
