//! What a run's metrics produce: a row of `steps.csv` per step, and the run's totals (`summary.json`), with the
//! statistics helpers they are computed with.

use std::collections::BTreeMap;

pub use ekfslam_results::run::{
    AssociationTotals, LandmarkResult, StepRow, Totals, round_time, serialize_time,
};

/// Root mean square; `None` for no values.
pub fn rms(values: impl IntoIterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values
        .into_iter()
        .fold((0.0, 0usize), |(s, n), v| (s + v * v, n + 1));
    (n > 0).then(|| (sum / n as f64).sqrt())
}

/// Arithmetic mean; `None` for no values.
pub fn mean(values: impl IntoIterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values
        .into_iter()
        .fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    (n > 0).then(|| sum / n as f64)
}

/// Median (the mean of the two middle values for an even count); `None` for no values.
pub fn median(values: impl IntoIterator<Item = f64>) -> Option<f64> {
    let mut v: Vec<f64> = values.into_iter().collect();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    (n > 0).then(|| {
        if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        }
    })
}

/// What happened to the robot in a step, besides its motion.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Flags {
    pub bumped: bool,
    pub gave_up: bool,
}

/// A finished run's metrics.
#[derive(Clone, Debug, PartialEq)]
pub struct RunMetrics {
    /// One row per step, the prior (step 0) first.
    pub rows: Vec<StepRow>,
    pub totals: Totals,
    /// The truth the metrics were computed against.
    pub truth: BTreeMap<u64, [f64; 2]>,
}
