//! The runs of a study: one run's trace, and the block loop that carries out runs in parallel and reduces them in
//! run-index order.

use ekfslam_harness::filter::FilterFactory;
use ekfslam_harness::metrics::{AssociationTotals, StepRow, mean};
use ekfslam_harness::output::CsvStream;
use ekfslam_harness::progress;
use ekfslam_harness::runner::{self, RunError, RunOptions};
use ekfslam_harness::source::make_source;
use ekfslam_scenario::RunConfig;
use rayon::prelude::*;

use super::accumulation::Accumulation;
use super::study::{McError, Study, run_seed};
use super::summary::{RunRow, Statistic};

/// Runs carried out (in parallel) and reduced together: the memory of a study is that of twice this many runs at
/// most (one block reduced while the next is carried out). A constant, not the thread count, so that the
/// reduction order does not depend on the machine.
pub const RUN_BLOCK: usize = 64;
/// Runs drawn faintly behind the means in the recording.
pub(crate) const FAINT_RUNS: usize = 5;

/// The part of one run the statistics need.
pub(crate) struct RunTrace {
    pub(crate) rows: Vec<StepRow>,
    /// |error| per axis of each mapped landmark with a truth, at the end of the run.
    pub(crate) landmark_abs: Vec<[f64; 2]>,
    pub(crate) row: RunRow,
    pub(crate) association: Option<AssociationTotals>,
    /// `filter.update` per scan, seconds (timing: `mc_timing.json` only).
    pub(crate) update_s_per_scan: Option<f64>,
}

impl RunTrace {
    /// The run's time averages per dof, in [`Statistic::ALL`] order.
    pub(crate) fn averages(&self) -> [Option<f64>; 4] {
        let r = &self.row;
        [
            r.pose_nees_per_dof,
            r.position_nees_per_dof,
            r.map_nees_per_dof,
            r.nis_per_dof,
        ]
    }
}

/// The run's time average of `st` per dof over the steps where it has a value (steps 1…; the prior is not
/// judged): the sample value the verdict tests. `None` when the run never had a value.
fn average_per_dof(rows: &[StepRow], st: Statistic) -> Option<f64> {
    mean(
        rows.iter()
            .skip(1)
            .filter_map(|r| st.of(r).map(|(v, d)| v / d as f64)),
    )
}

/// Run `run` of `s` with `seed` and the filter `filter` makes: its trace, and the runner's result it was taken
/// from (totals, timing, the final filter) for commands that report more than the statistics (`compare`). A
/// failure names the run and its seed.
pub(crate) fn run_traced(
    s: &RunConfig,
    filter: &dyn FilterFactory,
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
    let avg = |st| average_per_dof(&rows, st);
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
        update_s_per_scan: (r.timing.scans > 0)
            .then(|| r.timing.update.as_secs_f64() / r.timing.scans as f64),
        landmark_abs,
        row,
    };
    Ok((trace, r))
}

/// Carries out the runs `range` of the study in blocks of [`RUN_BLOCK`] and accumulates them in run-index order;
/// their rows go to `runs_file`, the first [`FAINT_RUNS`] traces to `faint`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn accumulate(
    s: &RunConfig,
    filter: &dyn FilterFactory,
    study: &Study,
    progress: bool,
    pool: &rayon::ThreadPool,
    range: std::ops::Range<usize>,
    mut runs_file: Option<&mut CsvStream>,
    faint: &mut Vec<RunTrace>,
) -> Result<Accumulation, McError> {
    let base = s.seed;
    let bar = progress::runs(range.len() as u64, progress);
    let mut acc = Accumulation::new(study.runs, s.steps, study.confidence);
    let run_block = |start: usize| -> Result<Vec<RunTrace>, McError> {
        let end = (start + RUN_BLOCK).min(range.end);
        // Collecting an indexed parallel iterator keeps run-index order, so the reduction below adds the runs in
        // the same order at any thread count (and the sums are exact: the same bits in any order).
        pool.install(|| {
            (start..end)
                .into_par_iter()
                .map(|i| {
                    let t = run_traced(s, filter, i, run_seed(base, i)).map(|(trace, _)| trace);
                    bar.inc(1);
                    t
                })
                .collect::<Result<Vec<_>, _>>()
        })
    };
    let mut reduce = |block: Vec<RunTrace>| -> Result<(), McError> {
        for t in block {
            acc.add(&t);
            if let Some(w) = runs_file.as_mut() {
                w.row(&t.row)?;
            }
            if faint.len() < FAINT_RUNS {
                faint.push(t);
            }
        }
        if let Some(w) = runs_file.as_mut() {
            w.flush()?;
        }
        Ok(())
    };
    // Block k is reduced on a thread of its own while the pool carries out block k + 1: the workers never wait
    // for a reduction (it was a tenth of the time between blocks, idle on every worker). The reductions still
    // come one after another in block order, so the results are the same; two blocks are in memory at most.
    let mut pending: Option<Vec<RunTrace>> = None;
    for start in range.clone().step_by(RUN_BLOCK) {
        let block = match pending.take() {
            None => run_block(start)?,
            Some(previous) => {
                let (reduced, block) = std::thread::scope(|scope| {
                    let reducing = scope.spawn(|| reduce(previous));
                    let block = run_block(start);
                    (reducing.join(), block)
                });
                reduced.unwrap_or_else(|panic| std::panic::resume_unwind(panic))?;
                block?
            }
        };
        pending = Some(block);
    }
    if let Some(last) = pending {
        reduce(last)?;
    }
    bar.finish_and_clear();
    Ok(acc)
}
