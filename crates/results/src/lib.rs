//! ekfslam's result files as types: the one definition of every file name, JSON key and CSV column. The commands
//! write these types (serde field names are the keys and columns); `ekfslam report` reads them back with the same
//! types, so a writer and its reader cannot drift apart. Plain data with serde only; no computation beyond
//! reading a row's own fields.
//!
//! - [`run`]: `steps.csv`, `landmarks.csv`, `summary.json`, `timing.json`.
//! - [`mc`]: `mc_summary.json`, `mc_steps.csv`, `mc_runs.csv`, `mc_timing.json`.
//! - [`compare`]: `compare.json`, `compare.csv`, `compare_timing.json`, and each filter's `compare_steps_*.csv`
//!   (`mc_steps.csv`'s columns) and `compare_landmarks_*.csv` (`landmarks.csv`'s).
//! - [`sweep`]: `sweep.json`, `sweep.csv`.
//! - [`files`]: the file names.

pub mod compare;
pub mod mc;
pub mod run;
pub mod sweep;

/// The file names of the result folders.
pub mod files {
    /// In every kind of folder: the resolved scenario (`ekfslam run` on it repeats the run).
    pub const SCENARIO: &str = "scenario.toml";
    /// A run's folder.
    pub const SUMMARY: &str = "summary.json";
    pub const STEPS: &str = "steps.csv";
    pub const LANDMARKS: &str = "landmarks.csv";
    pub const TIMING: &str = "timing.json";
    pub const ESTIMATE_TUM: &str = "estimate.tum";
    pub const TRUTH_TUM: &str = "truth.tum";
    /// A Monte-Carlo study's folder.
    pub const MC_SUMMARY: &str = "mc_summary.json";
    pub const MC_STEPS: &str = "mc_steps.csv";
    pub const MC_RUNS: &str = "mc_runs.csv";
    pub const MC_TIMING: &str = "mc_timing.json";
    /// A comparison's folder.
    pub const COMPARE: &str = "compare.json";
    pub const COMPARE_CSV: &str = "compare.csv";
    pub const COMPARE_TIMING: &str = "compare_timing.json";
    /// A sweep's folder.
    pub const SWEEP: &str = "sweep.json";
    pub const SWEEP_CSV: &str = "sweep.csv";

    /// A compared filter's per-step statistics over its runs, in `mc_steps.csv`'s columns.
    pub fn compare_steps(filter: &str) -> String {
        format!("compare_steps_{filter}.csv")
    }

    /// A compared filter's final map in run 0, in `landmarks.csv`'s columns (empty when it mapped none).
    pub fn compare_landmarks(filter: &str) -> String {
        format!("compare_landmarks_{filter}.csv")
    }
}
