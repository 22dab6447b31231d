//! Monte-Carlo consistency: the same runner over M seeds in parallel, per-step averages of NEES and NIS across runs
//! against two-sided χ² bounds, a verdict by a stated rule (`ekfslam_eval::verdict`).
//!
//! Per step k and statistic, with m_k runs contributing values that sum to D_k degrees of freedom, the average
//! ε̄_k = Σ ε / m_k is judged against [χ²_{D_k}(α/2)/m_k, χ²_{D_k}(1−α/2)/m_k]: the sum of independent χ² variables
//! is χ² with the summed dof. The map NEES of a run is its *joint* NEES over all its mapped landmarks (2L dof), never
//! an average of per-landmark values (they are correlated), and the NIS of a run at a step is the stacked NIS of its
//! re-observations (2k dof). Steps are correlated in time, so a run is judged by the share of steps inside the
//! bounds, not by a χ² test on a time average.
//!
//! Memory does not grow with the number of runs: runs are carried out in blocks of [`RUN_BLOCK`] (in parallel
//! within a block), each block is reduced into the per-step accumulators (`steps::StepAccumulator`) and the
//! study's totals in run-index order, and its rows of `mc_runs.csv` are written before the next block starts. What
//! stays per run is four numbers (its time averages, the sample of the verdict's test). Seeds are derived from the
//! run index when a run starts.
//!
//! Every sum is exact until it is read (`exact::ExactSum`), so the accumulation (`Accumulation`) of any
//! consecutive slices of the runs merges into that of the whole study bit for bit: [`shard`] (`mc --shard`,
//! `ekfslam merge`) and `ekfslam sweep` rest on it.

mod accumulation;
mod association;
mod exact;
mod judge;
mod record;
mod runs;
pub mod shard;
mod statistic;
mod steps;
mod study;
mod summary;
mod text;
mod trace;

pub(crate) use accumulation::study_of;
pub use judge::judge;
pub use runs::RUN_BLOCK;
pub use statistic::{JudgedStep, Statistic, StepStat};
pub use steps::{EXACT_QUANTILE_BUDGET, QuantileMode, SKETCH_RELATIVE_ACCURACY, StepTable};
pub use study::{
    DEFAULT_CONFIDENCE, MAX_RUNS, MAX_THREADS, McError, Study, check_study, check_threads, run_seed,
};
pub use summary::{
    BUMPED_SEEDS_LISTED, McAssociation, McSummary, McTiming, RunRow, StatSummary, Verdict,
};
pub use text::format_summary;
pub(crate) use trace::{RunTrace, run_traced};

use std::path::PathBuf;
use std::time::Instant;

use ekfslam_harness::VERSION;
use ekfslam_harness::destination::Outputs;
use ekfslam_harness::filter::FilterFactory;
use ekfslam_harness::output::ResultFiles;
use ekfslam_harness::source::open_source;
use ekfslam_results::files as name;
use ekfslam_scenario::RunConfig;

use record::record;
use runs::accumulate;

/// Everything `ekfslam mc` produced.
pub struct McOutcome {
    pub summary: McSummary,
    pub timing: McTiming,
    pub files: Vec<PathBuf>,
    pub rrd: Option<PathBuf>,
}

/// Runs the Monte-Carlo study `study` of `cfg` with the filter `filter` makes. Everything that can be checked is
/// checked before any thread starts or file is written: the study's size, and that run 0's source can be set up.
pub fn run(
    cfg: &RunConfig,
    filter: &dyn FilterFactory,
    study: &Study,
    outputs: &Outputs,
) -> Result<McOutcome, McError> {
    study.check(cfg)?;
    open_source(cfg, run_seed(cfg.seed, 0))?;
    let pool = study.pool()?;
    // Without a sink asked for, a study is recorded only beside its files.
    let (sink, mut files) = outputs.prepare(
        cfg,
        outputs
            .out
            .as_ref()
            .map(|_| PathBuf::from(format!("{}-mc.rrd", cfg.name))),
    )?;
    let mut runs_file = files
        .as_ref()
        .map(|f| f.csv_stream(name::MC_RUNS))
        .transpose()?;
    let started = Instant::now();
    let mut faint = Vec::new();
    let acc = accumulate(
        cfg,
        filter,
        study,
        outputs.progress,
        &pool,
        0..study.runs,
        runs_file.as_mut(),
        &mut faint,
    )?;
    let seconds = started.elapsed().as_secs_f64();
    let timing = McTiming {
        runs: study.runs,
        threads: pool.current_num_threads(),
        seconds,
        runs_per_second: study.runs as f64 / seconds.max(1e-9),
        update_s_per_scan: acc.update_s_per_scan(),
        version: VERSION.to_string(),
    };
    let (table, summary) = acc.finish(cfg, study)?;

    let rrd = match &sink {
        Some(sink) => record(cfg, filter, sink, study.runs, &faint, &table)?,
        None => None,
    };
    let files = match (files.as_mut(), runs_file) {
        (Some(f), Some(runs_file)) => {
            f.finished(runs_file.finish()?);
            write_study_files(f, &cfg.scenario_toml(), &table, &summary, &timing)?;
            files.map(ResultFiles::into_paths).unwrap_or_default()
        }
        _ => Vec::new(),
    };
    Ok(McOutcome {
        summary,
        timing,
        files,
        rrd,
    })
}

/// The study's files after `mc_runs.csv`, in the order `mc` writes them (`merge` writes the same).
fn write_study_files(
    f: &mut ResultFiles,
    scenario_toml: &str,
    table: &StepTable,
    summary: &McSummary,
    timing: &McTiming,
) -> Result<(), McError> {
    f.text(name::SCENARIO, scenario_toml)?;
    f.csv(name::MC_STEPS, &table.csv_rows())?;
    f.json(name::MC_SUMMARY, summary)?;
    f.json(name::MC_TIMING, timing)?;
    Ok(())
}
