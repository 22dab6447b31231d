//! The files of one run that describe it as a whole: `summary.json` and `timing.json`.

use serde::Serialize;

use crate::VERSION;
use crate::metrics::Totals;
use crate::runner::Timing;

/// `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    pub scenario: String,
    pub seed: u64,
    pub source: String,
    #[serde(flatten)]
    pub totals: Totals,
    /// What the data-set reader noticed (negative ranges, bearings beyond ±π, skipped measurements), one line each.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub dataset_notes: Vec<String>,
    /// Settings that are allowed but probably not meant (a filter assuming no noise), one line each.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
    pub version: &'static str,
}

/// `timing.json`: wall-clock figures, kept apart from the files that must repeat exactly.
#[derive(Clone, Debug, PartialEq, Serialize)]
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
    pub version: &'static str,
}

impl TimingReport {
    pub(crate) fn new(t: &Timing, recording: bool, wall: std::time::Duration) -> Self {
        let n = t.steps.max(1) as f64;
        Self {
            wall_s: wall.as_secs_f64(),
            steps: t.steps,
            step_s_without_recording: t.compute.as_secs_f64() / n,
            step_s_with_recording: (t.compute + t.recording).as_secs_f64() / n,
            update_s_per_scan: (t.scans > 0).then(|| t.update.as_secs_f64() / t.scans as f64),
            recording_enabled: recording,
            version: VERSION,
        }
    }
}
