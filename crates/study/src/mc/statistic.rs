//! The statistics a study judges, and one of them at one step across runs.

pub use ekfslam_results::mc::Statistic;
use serde::Serialize;

/// One statistic at one step, across runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct StepStat {
    /// Runs contributing.
    pub runs: usize,
    /// Runs alive at this step without a value although the statistic is always defined in a sound run.
    pub missing: usize,
    /// Average over the contributing runs.
    pub mean: Option<f64>,
    /// Total dof D over the contributing runs.
    pub dof: usize,
    pub lo: Option<f64>,
    pub hi: Option<f64>,
    /// Median, 5 % and 95 % quantiles over the contributing runs (per dof for the map NEES and the NIS).
    pub quantiles: [Option<f64>; 3],
}

impl StepStat {
    /// Mean and bounds divided by the mean dof per run, so statistics with changing dof share one scale.
    pub fn per_dof(&self) -> Option<(f64, f64, f64)> {
        let d = self.dof as f64 / self.runs as f64;
        Some((self.mean? / d, self.lo? / d, self.hi? / d))
    }
}

/// One step of a statistic with a value: the average across runs and its bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JudgedStep {
    pub step: u64,
    pub mean: f64,
    pub lo: f64,
    pub hi: f64,
    /// Median over the runs, in the unit of `mean`.
    pub median: Option<f64>,
    /// Mean dof per contributing run.
    pub dof_per_run: f64,
}
