//! The block loop of a study: runs carried out in parallel, reduced in run-index order.

use ekfslam_harness::filter::FilterFactory;
use ekfslam_harness::output::CsvStream;
use ekfslam_harness::progress;
use ekfslam_scenario::RunConfig;
use rayon::prelude::*;

use super::accumulation::Accumulation;
use super::study::{McError, Study, run_seed};
use super::trace::{FAINT_RUNS, RunTrace, run_traced};

/// Runs carried out (in parallel) and reduced together: the memory of a study is that of twice this many runs at
/// most (one block reduced while the next is carried out). A constant, not the thread count, so that the
/// reduction order does not depend on the machine.
pub const RUN_BLOCK: usize = 64;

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
    let design = study.design(s)?;
    let run_block = |start: usize| -> Result<Vec<RunTrace>, McError> {
        let end = (start + RUN_BLOCK).min(range.end);
        // Collecting an indexed parallel iterator keeps run-index order, so the reduction below adds the runs in
        // the same order at any thread count (and the sums are exact: the same bits in any order).
        pool.install(|| {
            (start..end)
                .into_par_iter()
                .map(|i| {
                    let t = run_traced(s, filter, &design, i, run_seed(base, i))
                        .map(|(trace, _)| trace);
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
