//! One run of a study: its trace (what the statistics need), carried out with the study's filter.

use ekfslam_eval::verdict::{RunSample, RunTracker, StudyDesign};
use ekfslam_harness::filter::FilterFactory;
use ekfslam_harness::metrics::{AssociationTotals, StepRow};
use ekfslam_harness::runner::{self, RunError, RunOptions};
use ekfslam_harness::source::make_source;
use ekfslam_scenario::RunConfig;

use super::statistic::Statistic;
use super::study::McError;
use super::summary::RunRow;

/// Runs drawn faintly behind the means in the recording.
pub(crate) const FAINT_RUNS: usize = 5;

/// The part of one run the statistics need.
pub(crate) struct RunTrace {
    pub(crate) rows: Vec<StepRow>,
    /// |error| per axis of each mapped landmark with a truth, at the end of the run.
    pub(crate) landmark_abs: Vec<[f64; 2]>,
    pub(crate) row: RunRow,
    pub(crate) association: Option<AssociationTotals>,
    /// What the verdict needs of the run, per statistic in [`Statistic::ALL`] order (`None`: the run never had
    /// a value of it).
    pub(crate) samples: [Option<RunSample>; 4],
    /// `filter.update` per scan, seconds (timing: `mc_timing.json` only).
    pub(crate) update_s_per_scan: Option<f64>,
}

/// The verdict's samples of a run: each statistic's values from step 1 on (the prior is not judged) through a
/// tracker of the study's design.
fn samples(rows: &[StepRow], design: &StudyDesign) -> Result<[Option<RunSample>; 4], McError> {
    let mut trackers = Statistic::ALL.map(|_| RunTracker::new(design));
    for r in rows.iter().skip(1) {
        for (st, t) in Statistic::ALL.iter().zip(&mut trackers) {
            if let Some((v, d)) = st.of(r) {
                t.push(r.step, v, d).map_err(McError::Verdict)?;
            }
        }
    }
    Ok(trackers.map(RunTracker::finish))
}

/// Run `run` of `s` with `seed` and the filter `filter` makes: its trace, and the runner's result it was taken
/// from (totals, timing, the final filter) for commands that report more than the statistics (`compare`). A
/// failure names the run and its seed.
pub(crate) fn run_traced(
    s: &RunConfig,
    filter: &dyn FilterFactory,
    design: &StudyDesign,
    run: usize,
    seed: u64,
) -> Result<(RunTrace, runner::RunResult), McError> {
    let failed = |error: RunError| McError::Run { run, seed, error };
    let mut source = make_source(s, seed).map_err(|e| failed(e.into()))?;
    let r = runner::run_filter(
        s,
        source.as_mut(),
        filter,
        (run, seed),
        RunOptions {
            max_steps: s.steps,
            recorder: None,
            progress: None,
        },
    )
    .map_err(failed)?;
    let totals = &r.metrics.totals;
    // From the landmark report, whose truth is each landmark's own (through its origin when the filter
    // associates without ids).
    let landmark_abs = totals
        .landmark_report
        .iter()
        .filter_map(|l| Some([(l.est_x - l.true_x?).abs(), (l.est_y - l.true_y?).abs()]))
        .collect();
    let rows = r.metrics.rows.clone();
    let samples = samples(&rows, design)?;
    let avg = |st: Statistic| samples[st.index()].as_ref().map(|s| s.mean);
    let row = RunRow {
        run,
        seed,
        steps: totals.steps,
        position_rmse_m: totals.pose_rmse_m,
        heading_rmse_rad: totals.heading_rmse_rad,
        landmark_rmse_m: totals.landmark_rmse_m,
        landmarks_mapped: totals.landmarks_mapped,
        pose_nees_per_dof: avg(Statistic::PoseNees),
        position_nees_per_dof: avg(Statistic::PositionNees),
        map_nees_per_dof: avg(Statistic::MapNees),
        nis_per_dof: avg(Statistic::Nis),
        bumps: totals.bumps,
        waypoints_given_up: totals.waypoints_given_up,
        map_nees_failures: totals.map_nees_failures,
        nis_failures: totals.nis_failures,
        pairings_wrong: totals.association.as_ref().map(|a| a.pairings_wrong),
        spurious_confirmed: totals.association.as_ref().map(|a| a.spurious_confirmed),
    };
    let trace = RunTrace {
        rows,
        association: totals.association.clone(),
        samples,
        update_s_per_scan: (r.timing.scans > 0)
            .then(|| r.timing.update.as_secs_f64() / r.timing.scans as f64),
        landmark_abs,
        row,
    };
    Ok((trace, r))
}
