//! The statistics a study judges, and one of them at one step across runs.

use ekfslam_harness::metrics::StepRow;
use serde::Serialize;

/// The statistics judged.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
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
    pub(crate) fn expected(self, r: &StepRow) -> bool {
        match self {
            Self::PoseNees | Self::PositionNees => true,
            Self::MapNees => r.map_dof > 0,
            Self::Nis => r.nis_dof > 0,
        }
    }
    pub const ALL: [Statistic; 4] = [Self::PoseNees, Self::PositionNees, Self::MapNees, Self::Nis];
    pub(crate) fn index(self) -> usize {
        self as usize
    }
    /// Whether the dof differ between runs and steps (the map grows, re-observations vary): shown per dof.
    pub(crate) fn per_dof(self) -> bool {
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
    pub(crate) fn of(self, r: &StepRow) -> Option<(f64, usize)> {
        match self {
            Self::PoseNees => r.pose_nees.map(|v| (v, 3)),
            Self::PositionNees => r.position_nees.map(|v| (v, 2)),
            Self::MapNees => r.map_nees.map(|v| (v, r.map_dof)),
            Self::Nis => r.nis.map(|v| (v, r.nis_dof)).filter(|(_, d)| *d > 0),
        }
    }
}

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
