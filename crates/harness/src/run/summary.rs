//! The files of one run that describe it as a whole: `summary.json` and `timing.json`.

pub use ekfslam_results::run::{Summary, TimingReport};

use crate::VERSION;
use crate::runner::Timing;

/// A run's `timing.json`, from its timing, whether it was recorded, and its wall time.
pub(crate) fn timing_report(
    t: &Timing,
    recording: bool,
    wall: std::time::Duration,
) -> TimingReport {
    {
        let n = t.steps.max(1) as f64;
        TimingReport {
            wall_s: wall.as_secs_f64(),
            steps: t.steps,
            step_s_without_recording: t.compute.as_secs_f64() / n,
            step_s_with_recording: (t.compute + t.recording).as_secs_f64() / n,
            update_s_per_scan: (t.scans > 0).then(|| t.update.as_secs_f64() / t.scans as f64),
            recording_enabled: recording,
            version: VERSION.to_string(),
        }
    }
}
