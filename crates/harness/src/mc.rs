//! Monte-Carlo consistency: the same runner over M seeds in parallel, per-step averages of NEES and NIS across runs
//! against two-sided χ² bounds, a verdict by a stated rule (references.md §3).
//!
//! Per step k and statistic, with m_k runs contributing values that sum to D_k degrees of freedom, the average
//! ε̄_k = Σ ε / m_k is judged against [χ²_{D_k}(α/2)/m_k, χ²_{D_k}(1−α/2)/m_k]: the sum of independent χ² variables
//! is χ² with the summed dof. The map NEES of a run is its *joint* NEES over all its mapped landmarks (2L dof), never
//! an average of per-landmark values (they are correlated), and the NIS of a run at a step is the stacked NIS of its
//! re-observations (2k dof). Steps are correlated in time, so a run is judged by the share of steps inside the
//! bounds, not by a χ² test on a time average.
//!
//! Memory does not grow with the number of runs: runs are carried out in blocks of [`RUN_BLOCK`] (in parallel
//! within a block), each block is reduced into the per-step accumulators ([`steps::StepAccumulator`]) and the
//! study's totals in run-index order, and its rows of `mc_runs.csv` are written before the next block starts. What
//! stays per run is four numbers (its time averages, the sample of the verdict's test). Seeds are derived from the
//! run index when a run starts.
//!
//! Every sum is exact until it is read ([`exact::ExactSum`]), so the accumulation ([`Accumulation`]) of any
//! consecutive slices of the runs merges into that of the whole study bit for bit: [`shard`] (`mc --shard`,
//! `ekfslam merge`) and `ekfslam sweep` rest on it.

use std::path::PathBuf;
use std::time::Instant;

use ekfslam_ekf as ekf;
use ekfslam_recorder as rec;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::app::{self, AppError, VERSION};
use crate::lower::RunConfig;
use crate::metrics::{AssociationTotals, StepRow, mean};
use crate::output::ResultFiles;
use crate::runner::{self, RunOptions};
use crate::scenario::Override;
use crate::source::make_source;

mod exact;
pub mod shard;
mod steps;
use exact::ExactSum;
pub use steps::{EXACT_QUANTILE_BUDGET, QuantileMode, SKETCH_RELATIVE_ACCURACY, StepTable};

/// Runs carried out (in parallel) and reduced together: the memory of a study is that of twice this many runs at
/// most (one block reduced while the next is carried out). A constant, not the thread count, so that the
/// reduction order does not depend on the machine.
pub const RUN_BLOCK: usize = 64;
/// Runs drawn faintly behind the means in the recording.
const FAINT_RUNS: usize = 5;
/// Seeds of bumped runs listed in `mc_summary.json` (all of them are in `mc_runs.csv`).
pub const BUMPED_SEEDS_LISTED: usize = 100;

/// A study that cannot be carried out as asked.
#[derive(Debug, thiserror::Error)]
pub enum McError {
    #[error(
        "a Monte-Carlo study needs a simulated scenario: every replay of a data set is the same run"
    )]
    DataSet,
    #[error("a Monte-Carlo study of a noise-free scenario repeats one run: set noise_free = false")]
    NoiseFree,
    #[error("--runs must be >= 1")]
    NoRuns,
    #[error("--runs {0} is more than the limit of {MAX_RUNS}")]
    TooManyRuns(usize),
    #[error("--threads {0} must be in 1..={MAX_THREADS}")]
    Threads(usize),
    #[error(
        "--confidence {0} must be in (0.5, 1): below 0.5 the bounds leave out most of a consistent filter's values"
    )]
    Confidence(f64),
    #[error("cannot start the worker threads: {0}")]
    ThreadPool(#[from] rayon::ThreadPoolBuildError),
}

/// The most runs of one study (`--runs`): ten times the largest study measured (10⁵ runs of the square), and a
/// bound on what a mistyped count can cost before any output.
pub const MAX_RUNS: usize = 1_000_000;

/// The most worker threads (`--threads`): each is an OS thread with its own stack; far more than cores only costs.
pub const MAX_THREADS: usize = 1024;

/// Whether `--threads` is in range (`None`: one per core).
pub fn check_threads(threads: Option<usize>) -> Result<(), McError> {
    match threads {
        Some(t) if t == 0 || t > MAX_THREADS => Err(McError::Threads(t)),
        _ => Ok(()),
    }
}

/// Whether a study of `cfg` with `runs` runs at `confidence` can give a verdict that means something.
pub fn check_study(cfg: &RunConfig, runs: usize, confidence: f64) -> Result<(), McError> {
    let sim = cfg.sim().ok_or(McError::DataSet)?;
    if sim.config.noise_free {
        return Err(McError::NoiseFree);
    }
    if runs == 0 {
        return Err(McError::NoRuns);
    }
    if runs > MAX_RUNS {
        return Err(McError::TooManyRuns(runs));
    }
    if !(confidence > 0.5 && confidence < 1.0) {
        return Err(McError::Confidence(confidence));
    }
    Ok(())
}

/// The seed of run `index` for a base seed: a SplitMix64 mix, so that nearby bases give unrelated run seeds, kept
/// to 63 bits so that every run seed is a TOML integer (`ekfslam run --seed` repeats the run).
pub fn run_seed(base: u64, index: usize) -> u64 {
    let mut z = base.wrapping_add((index as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    (z ^ (z >> 31)) >> 1
}

/// What `ekfslam mc` is asked to do.
#[derive(Clone)]
pub struct McRequest {
    pub scenario: PathBuf,
    pub runs: usize,
    /// Worker threads (None: rayon's default). Results do not depend on it.
    pub threads: Option<usize>,
    pub seed: Option<u64>,
    pub confidence: f64,
    pub steps: Option<u64>,
    pub sets: Vec<Override>,
    pub out: Option<PathBuf>,
    /// `None`: no recording unless `--out` is given (then `<name>-mc.rrd` there).
    pub sink: Option<rec::Sink>,
    /// Do not record even with `--out`.
    pub no_record: bool,
    pub progress: bool,
}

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
    fn expected(self, r: &StepRow) -> bool {
        match self {
            Self::PoseNees | Self::PositionNees => true,
            Self::MapNees => r.map_dof > 0,
            Self::Nis => r.nis_dof > 0,
        }
    }
    pub const ALL: [Statistic; 4] = [Self::PoseNees, Self::PositionNees, Self::MapNees, Self::Nis];
    fn index(self) -> usize {
        self as usize
    }
    /// Whether the dof differ between runs and steps (the map grows, re-observations vary): shown per dof.
    fn per_dof(self) -> bool {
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
    fn of(self, r: &StepRow) -> Option<(f64, usize)> {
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

use ekfslam_eval::verdict;
pub use ekfslam_eval::verdict::Verdict;

fn verdict_name<S: serde::Serializer>(v: &Verdict, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(v.name())
}

/// The rule, printed with every verdict.
pub fn verdict_rule(confidence: f64) -> String {
    format!(
        "each run's time average of the statistic per dof is 1 for a consistent filter, whatever the correlation \
         between its steps; a two-sided Student-t test of the mean of these M per-run averages against 1 (their \
         spread measured across runs) at level α/k, for the k statistics with data (α = {:.2}, Bonferroni: the \
         overall verdict calls a consistent filter inconsistent with probability at most α): consistent when not \
         rejected, else optimistic (mean above 1) or pessimistic (below); degenerate when some runs lack a value \
         where others have one (pose and position NEES at any step; map NEES and NIS where a factorisation failed); \
         overall: consistent when every statistic with data is, else degenerate or optimistic if any is, else \
         pessimistic. The per-step {:.0} % bounds are shown, not judged.",
        1.0 - confidence,
        100.0 * confidence
    )
}

/// Summary of one statistic over the run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StatSummary {
    pub statistic: Statistic,
    /// Time average of the per-step mean over runs, in the statistic's own unit (a pose NEES has 3 dof, a
    /// position NEES 2; the map NEES and the NIS a dof that varies: see `anees_per_dof`). A number, not a test:
    /// steps are correlated.
    pub anees: Option<f64>,
    /// Time average of the per-step median over runs, in the same unit.
    pub anees_median: Option<f64>,
    /// Time average of the per-step mean divided by its dof per run (1 when consistent).
    pub anees_per_dof: Option<f64>,
    /// Time average of the per-step median divided by its dof per run.
    pub anees_median_per_dof: Option<f64>,
    pub steps_judged: usize,
    pub fraction_in_bounds: Option<f64>,
    pub fraction_above: Option<f64>,
    pub fraction_below: Option<f64>,
    /// First step from which the average stays above the upper bound to the end, if any.
    pub stays_above_from_step: Option<u64>,
    /// Steps at which some live runs had no value (always 0 for a sound run of the pose and position NEES; for the
    /// map NEES and NIS, steps where a factorisation failed).
    pub steps_with_missing_runs: usize,
    /// Runs with a value of the statistic: the sample of the test.
    pub runs_judged: usize,
    /// Mean over runs of each run's time average per dof: what the verdict tests against 1.
    pub run_average_per_dof: Option<f64>,
    /// Median over runs of the same.
    pub run_average_per_dof_median: Option<f64>,
    /// Standard error of `run_average_per_dof`, from the spread across runs.
    pub std_error: Option<f64>,
    /// Two-sided p-value of "the mean is 1".
    pub p_value: Option<f64>,
    /// The level this statistic was tested at (α/k).
    pub level: f64,
    #[serde(serialize_with = "verdict_name")]
    pub verdict: Verdict,
}

/// `mc_summary.json`. Every run's seed and numbers are in `mc_runs.csv`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct McSummary {
    pub scenario: String,
    pub runs: usize,
    pub confidence: f64,
    /// Run `i` has the seed `run_seed(base_seed, i)` (column `seed` of `mc_runs.csv`).
    pub base_seed: u64,
    /// Pose NEES dof and the bounds of its M-run average (references.md §3: M = 50 → [2.36, 3.72]).
    pub dof: usize,
    pub bounds: [f64; 2],
    /// Pose NEES (3 dof), time average of the per-step mean over runs (3 when consistent), and of the median.
    pub anees_pose: Option<f64>,
    pub anees_pose_median: Option<f64>,
    /// Position NEES (2 dof), likewise.
    pub anees_position: Option<f64>,
    pub anees_position_median: Option<f64>,
    /// Joint map NEES per dof, time average of the per-step mean (1 when consistent), and of the median.
    pub anees_map_per_dof: Option<f64>,
    pub anees_map_median_per_dof: Option<f64>,
    /// Stacked NIS per dof, time average of the per-step mean (1 when consistent), and of the median.
    pub mean_nis_per_dof: Option<f64>,
    pub median_nis_per_dof: Option<f64>,
    /// Pose NEES share of steps inside its bounds.
    pub fraction_in_bounds: Option<f64>,
    #[serde(serialize_with = "verdict_name")]
    pub verdict: Verdict,
    pub rule: String,
    pub statistics: Vec<StatSummary>,
    /// How the per-step median and 5–95 % columns of `mc_steps.csv` were computed (`exact`, or `sketch` with
    /// `quantile_relative_accuracy`), decided by the study's size.
    pub quantiles: QuantileMode,
    pub quantile_relative_accuracy: Option<f64>,
    pub position_rmse_m: Option<f64>,
    pub heading_rmse_rad: Option<f64>,
    pub landmark_mae_m: Option<[f64; 2]>,
    pub runs_with_bumps: usize,
    /// The seeds of the first [`BUMPED_SEEDS_LISTED`] runs with a bump (all are in `mc_runs.csv`).
    pub bumped_seeds: Vec<u64>,
    /// Data association over the runs, when the source labels its observations.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub association: Option<McAssociation>,
    pub version: &'static str,
}

/// `mc_timing.json` (kept out of the files compared across thread counts).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct McTiming {
    pub runs: usize,
    pub threads: usize,
    pub seconds: f64,
    pub runs_per_second: f64,
    /// Mean over runs of `filter.update` per scan (association, correction, management), seconds.
    pub update_s_per_scan: Option<f64>,
    pub version: &'static str,
}

/// Everything `ekfslam mc` produced.
pub struct McOutcome {
    pub summary: McSummary,
    pub timing: McTiming,
    pub files: Vec<PathBuf>,
    pub rrd: Option<PathBuf>,
}

/// One row of `mc_runs.csv`: one run, so that a bad one can be found and repeated with `ekfslam run --seed`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunRow {
    pub run: usize,
    pub seed: u64,
    pub steps: u64,
    pub position_rmse_m: Option<f64>,
    pub heading_rmse_rad: Option<f64>,
    pub landmark_rmse_m: Option<f64>,
    pub landmarks_mapped: usize,
    /// The run's time averages per dof (the samples the verdict tests; 1 when consistent).
    pub pose_nees_per_dof: Option<f64>,
    pub position_nees_per_dof: Option<f64>,
    pub map_nees_per_dof: Option<f64>,
    pub nis_per_dof: Option<f64>,
    pub bumps: usize,
    pub waypoints_given_up: usize,
    pub map_nees_failures: usize,
    pub nis_failures: usize,
    /// With `filter.association` other than `known_ids` (empty otherwise): wrong pairings, and landmarks confirmed
    /// from clutter.
    pub pairings_wrong: Option<usize>,
    pub spurious_confirmed: Option<usize>,
}

/// The part of one run the statistics need.
pub(crate) struct RunTrace {
    pub(crate) rows: Vec<StepRow>,
    /// |error| per axis of each mapped landmark with a truth, at the end of the run.
    pub(crate) landmark_abs: Vec<[f64; 2]>,
    pub(crate) row: RunRow,
    association: Option<AssociationTotals>,
    /// `filter.update` per scan, seconds (timing: `mc_timing.json` only).
    update_s_per_scan: Option<f64>,
}

impl RunTrace {
    /// The run's time averages per dof, in [`Statistic::ALL`] order.
    fn averages(&self) -> [Option<f64>; 4] {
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

fn run_one(s: &RunConfig, run: usize, seed: u64) -> Result<RunTrace, AppError> {
    run_traced(s, run, seed).map(|(trace, _)| trace)
}

/// Run `run` of `s` with `seed`: its trace, and the runner's result it was taken from (totals, timing, the final
/// filter) for commands that report more than the statistics (`compare`).
pub(crate) fn run_traced(
    s: &RunConfig,
    run: usize,
    seed: u64,
) -> Result<(RunTrace, runner::RunResult), AppError> {
    let mut source = make_source(s, seed)?;
    let r = runner::run(
        s,
        source.as_mut(),
        RunOptions {
            max_steps: s.steps,
            recorder: None,
            progress: None,
        },
    )?;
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

/// The study's totals over all runs, reduced in run-index order; the sums are exact, so the totals of disjoint
/// slices of the runs merge into those of the whole study.
#[derive(Default, Serialize, Deserialize)]
struct StudyTotals {
    position_sq: (ExactSum, usize),
    heading_sq: (ExactSum, usize),
    landmark_abs: ([ExactSum; 2], usize),
    /// Per run, its time averages (the verdict's samples): four numbers a run.
    averages: Vec<[Option<f64>; 4]>,
    runs_with_bumps: usize,
    bumped_seeds: Vec<u64>,
    association: AssociationStudy,
    update_s_per_scan: (ExactSum, usize),
}

impl StudyTotals {
    fn add(&mut self, t: &RunTrace) {
        self.association.add(t);
        if let Some(u) = t.update_s_per_scan {
            self.update_s_per_scan.0.add(u);
            self.update_s_per_scan.1 += 1;
        }
        for r in t.rows.iter().skip(1) {
            if let Some(e) = r.position_error {
                self.position_sq.0.add(e * e);
                self.position_sq.1 += 1;
            }
            if let Some(e) = r.heading_error {
                self.heading_sq.0.add(e * e);
                self.heading_sq.1 += 1;
            }
        }
        for a in &t.landmark_abs {
            self.landmark_abs.0[0].add(a[0]);
            self.landmark_abs.0[1].add(a[1]);
            self.landmark_abs.1 += 1;
        }
        self.averages.push(t.averages());
        if t.row.bumps > 0 {
            self.runs_with_bumps += 1;
            if self.bumped_seeds.len() < BUMPED_SEEDS_LISTED {
                self.bumped_seeds.push(t.row.seed);
            }
        }
    }

    /// Adds the totals of the runs that follow these (`None` when they were set up differently).
    fn merge(&mut self, other: StudyTotals) -> Option<()> {
        for (a, b) in [
            (&mut self.position_sq, other.position_sq),
            (&mut self.heading_sq, other.heading_sq),
            (&mut self.update_s_per_scan, other.update_s_per_scan),
        ] {
            a.0.merge(&b.0);
            a.1 += b.1;
        }
        for (a, b) in self.landmark_abs.0.iter_mut().zip(&other.landmark_abs.0) {
            a.merge(b);
        }
        self.landmark_abs.1 += other.landmark_abs.1;
        self.averages.extend(other.averages);
        self.runs_with_bumps += other.runs_with_bumps;
        self.bumped_seeds.extend(other.bumped_seeds);
        self.bumped_seeds.truncate(BUMPED_SEEDS_LISTED);
        self.association.merge(other.association)
    }
}

/// What the runs of a study, or of a slice of it, leave for its results: the per-step accumulators and the
/// totals. Accumulations of consecutive slices merge into the accumulation of all their runs, bit for bit.
#[derive(Serialize, Deserialize)]
pub(crate) struct Accumulation {
    steps: steps::StepAccumulator,
    totals: StudyTotals,
}

impl Accumulation {
    /// Empty, for a study of `runs` runs of `steps` steps (the quantile mode is the whole study's, also in a
    /// shard).
    fn new(runs: usize, steps: u64, confidence: f64) -> Self {
        let mode = QuantileMode::for_study(runs, steps);
        let mut totals = StudyTotals::default();
        totals.association.setup = Some((mode, confidence));
        Self {
            steps: steps::StepAccumulator::new(mode, confidence),
            totals,
        }
    }

    fn add(&mut self, t: &RunTrace) {
        self.steps.add_run(&t.rows);
        self.totals.add(t);
    }

    /// Adds the accumulation of the runs that follow these.
    pub(crate) fn merge(&mut self, other: Accumulation) -> Option<()> {
        self.steps.merge(other.steps)?;
        self.totals.merge(other.totals)
    }

    /// Mean `filter.update` time per scan over the runs (timing only).
    fn update_s_per_scan(&self) -> Option<f64> {
        let (sum, n) = &self.totals.update_s_per_scan;
        (*n > 0).then(|| sum.value() / *n as f64)
    }

    /// The step table and the summary of the study.
    pub(crate) fn finish(mut self, s: &RunConfig, req: &McRequest) -> (StepTable, McSummary) {
        let table = self.steps.finish();
        let summary = summarise(s, req, s.seed, &mut self.totals, &table);
        (table, summary)
    }
}

/// Runs the Monte-Carlo study.
pub fn run(req: &McRequest) -> Result<McOutcome, AppError> {
    let (s, pool) = prepare(req)?;
    // Without a sink asked for, a study is recorded only beside its files.
    let (sink, mut files) = app::prepare_outputs(
        &req.scenario,
        &s,
        req.sink.as_ref(),
        req.out.as_deref(),
        req.no_record,
        req.out
            .as_ref()
            .map(|_| PathBuf::from(format!("{}-mc.rrd", s.name))),
    )?;
    let mut runs_file = files
        .as_ref()
        .map(|f| f.csv_stream("mc_runs.csv"))
        .transpose()?;
    let started = Instant::now();
    let mut faint = Vec::new();
    let acc = accumulate(&s, req, &pool, 0..req.runs, runs_file.as_mut(), &mut faint)?;
    let seconds = started.elapsed().as_secs_f64();
    let timing = McTiming {
        runs: req.runs,
        threads: pool.current_num_threads(),
        seconds,
        runs_per_second: req.runs as f64 / seconds.max(1e-9),
        update_s_per_scan: acc.update_s_per_scan(),
        version: VERSION,
    };
    let (table, summary) = acc.finish(&s, req);

    let rrd = match &sink {
        Some(sink) => record(&s, sink, req.runs, &faint, &table)?,
        None => None,
    };
    let files = match (files.as_mut(), runs_file) {
        (Some(f), Some(runs_file)) => {
            f.finished(runs_file.finish()?);
            write_study_files(f, &s.scenario_toml, &table, &summary, &timing)?;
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
) -> Result<(), AppError> {
    f.text("scenario.toml", scenario_toml)?;
    f.csv("mc_steps.csv", &table.csv_rows())?;
    f.json("mc_summary.json", summary)?;
    f.json("mc_timing.json", timing)?;
    Ok(())
}

/// The study's configuration, checked (before any thread starts or file is written), and its worker pool.
fn prepare(req: &McRequest) -> Result<(RunConfig, rayon::ThreadPool), AppError> {
    let s = app::load_config(&req.scenario, req.seed, req.steps, &req.sets)?;
    check_study(&s, req.runs, req.confidence)?;
    check_threads(req.threads)?;
    make_source(&s, run_seed(s.seed, 0)).map_err(|e| app::setup_error(&req.scenario, e))?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(req.threads.unwrap_or(0))
        .build()
        .map_err(McError::from)?;
    Ok((s, pool))
}

/// Carries out the runs `range` of the study in blocks of [`RUN_BLOCK`] and accumulates them in run-index order;
/// their rows go to `runs_file`, the first [`FAINT_RUNS`] traces to `faint`.
fn accumulate(
    s: &RunConfig,
    req: &McRequest,
    pool: &rayon::ThreadPool,
    range: std::ops::Range<usize>,
    mut runs_file: Option<&mut crate::output::CsvStream>,
    faint: &mut Vec<RunTrace>,
) -> Result<Accumulation, AppError> {
    let base = s.seed;
    let bar = progress_bar(range.len() as u64, req.progress);
    let mut acc = Accumulation::new(req.runs, s.steps, req.confidence);
    let run_block = |start: usize| -> Result<Vec<RunTrace>, AppError> {
        let end = (start + RUN_BLOCK).min(range.end);
        // Collecting an indexed parallel iterator keeps run-index order, so the reduction below adds the runs in
        // the same order at any thread count (and the sums are exact: the same bits in any order).
        pool.install(|| {
            (start..end)
                .into_par_iter()
                .map(|i| {
                    let t = run_one(s, i, run_seed(base, i));
                    bar.inc(1);
                    t
                })
                .collect::<Result<Vec<_>, _>>()
        })
    };
    let mut reduce = |block: Vec<RunTrace>| -> Result<(), AppError> {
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

pub(crate) fn progress_bar(len: u64, show: bool) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    // Drawn on stderr when it is a terminal, hidden otherwise (indicatif's own rule).
    let bar = indicatif::ProgressBar::new(len);
    let style =
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} runs  {rate}  ETA {eta}")
            .map(|s| {
                s.with_key(
                    "rate",
                    |state: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                        let _ = write!(w, "{:.1} runs/s", state.per_sec());
                    },
                )
            })
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    bar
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

/// One statistic judged: the verdict from the per-run averages ([`verdict_rule`]), the per-step picture described.
pub fn judge(
    statistic: Statistic,
    judged: &[JudgedStep],
    steps_with_missing_runs: usize,
    run_averages: &[Option<f64>],
    level: f64,
) -> StatSummary {
    let n = judged.len();
    let frac = |c: usize| (n > 0).then(|| c as f64 / n as f64);
    let inside = judged
        .iter()
        .filter(|j| j.mean >= j.lo && j.mean <= j.hi)
        .count();
    let above = judged.iter().filter(|j| j.mean > j.hi).count();
    let below = judged.iter().filter(|j| j.mean < j.lo).count();
    let trailing_above = judged.iter().rev().take_while(|j| j.mean > j.hi).count();
    let stays_above_from_step = (trailing_above > 0).then(|| judged[n - trailing_above].step);
    let test = verdict::judge(run_averages, level, false);
    let verdict = if steps_with_missing_runs > 0 {
        Verdict::Degenerate
    } else {
        test.verdict
    };
    let medians = || {
        judged
            .iter()
            .filter_map(|j| Some((j.median?, j.dof_per_run)))
    };
    StatSummary {
        statistic,
        anees: mean(judged.iter().map(|j| j.mean)),
        anees_median: mean(medians().map(|(m, _)| m)),
        anees_per_dof: mean(judged.iter().map(|j| j.mean / j.dof_per_run)),
        anees_median_per_dof: mean(medians().map(|(m, d)| m / d)),
        steps_judged: n,
        fraction_in_bounds: frac(inside),
        fraction_above: frac(above),
        fraction_below: frac(below),
        stays_above_from_step,
        steps_with_missing_runs,
        runs_judged: test.runs,
        run_average_per_dof: test.mean_per_dof,
        run_average_per_dof_median: test.median_per_dof,
        std_error: test.std_error,
        p_value: test.p_value,
        level,
        verdict,
    }
}

/// The statistics of runs already made (`compare`: one study per filter over the same seeds): their step table and
/// the summary `ekfslam mc` would write for them.
pub(crate) fn study_of(
    s: &RunConfig,
    req: &McRequest,
    base: u64,
    traces: &[RunTrace],
) -> (StepTable, McSummary) {
    let mut acc = Accumulation::new(req.runs, s.steps, req.confidence);
    for t in traces {
        acc.add(t);
    }
    let table = acc.steps.finish();
    let summary = summarise(s, req, base, &mut acc.totals, &table);
    (table, summary)
}

fn summarise(
    s: &RunConfig,
    req: &McRequest,
    base: u64,
    totals: &mut StudyTotals,
    table: &StepTable,
) -> McSummary {
    let averages = Statistic::ALL.map(|st| {
        totals
            .averages
            .iter()
            .map(|a| a[st.index()])
            .collect::<Vec<_>>()
    });
    let with_data = averages
        .iter()
        .filter(|a| a.iter().any(Option::is_some))
        .count();
    let level = verdict::family_level(1.0 - req.confidence, with_data);
    let statistics: Vec<StatSummary> = Statistic::ALL
        .iter()
        .zip(&averages)
        .map(|(st, a)| {
            judge(
                *st,
                &table.judged(*st),
                table.steps_with_missing_runs(*st),
                a,
                level,
            )
        })
        .collect();
    let verdict = verdict::overall(&statistics.iter().map(|s| s.verdict).collect::<Vec<_>>());
    let get = |st: Statistic| &statistics[st.index()];
    let rms = |(sum, n): &(ExactSum, usize)| (*n > 0).then(|| (sum.value() / *n as f64).sqrt());
    let ([ax, ay], n) = &totals.landmark_abs;
    let mae = (*n > 0).then(|| [ax.value() / *n as f64, ay.value() / *n as f64]);
    let (lo, hi) =
        ekf::nees::average_bounds(3.0 * req.runs as f64, req.runs.max(1), req.confidence);
    McSummary {
        scenario: s.name.clone(),
        runs: req.runs,
        confidence: req.confidence,
        base_seed: base,
        dof: 3,
        bounds: [lo, hi],
        anees_pose: get(Statistic::PoseNees).anees,
        anees_pose_median: get(Statistic::PoseNees).anees_median,
        anees_position: get(Statistic::PositionNees).anees,
        anees_position_median: get(Statistic::PositionNees).anees_median,
        anees_map_per_dof: get(Statistic::MapNees).anees_per_dof,
        anees_map_median_per_dof: get(Statistic::MapNees).anees_median_per_dof,
        mean_nis_per_dof: get(Statistic::Nis).anees_per_dof,
        median_nis_per_dof: get(Statistic::Nis).anees_median_per_dof,
        fraction_in_bounds: get(Statistic::PoseNees).fraction_in_bounds,
        verdict,
        rule: verdict_rule(req.confidence),
        quantiles: table.mode,
        quantile_relative_accuracy: (table.mode == QuantileMode::Sketch)
            .then_some(SKETCH_RELATIVE_ACCURACY),
        position_rmse_m: rms(&totals.position_sq),
        heading_rmse_rad: rms(&totals.heading_sq),
        landmark_mae_m: mae,
        runs_with_bumps: totals.runs_with_bumps,
        bumped_seeds: totals.bumped_seeds.clone(),
        association: totals.association.summary(&statistics, level),
        statistics,
        version: VERSION,
    }
}

/// Data association across the runs of a study (`mc_summary.json` → `association`): the per-run counts summed,
/// and the consistency over the runs without a wrong pairing beside all runs (a wrong pairing makes NEES
/// meaningless: this tells which effect one looks at).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct McAssociation {
    pub method: String,
    pub landmark_observations: usize,
    pub pairings_correct: usize,
    pub pairings_wrong: usize,
    /// Wrong pairings per 1000 observations of true landmarks, pooled over the runs.
    pub wrong_per_1000: Option<f64>,
    pub clutter_accepted: usize,
    pub clutter_paired: usize,
    pub clutter_slots_adopted: usize,
    pub missed_reobservations: usize,
    /// Summed over the runs' final maps.
    pub duplicate_landmarks: usize,
    pub spurious_landmarks: usize,
    /// Landmarks confirmed from clutter at any time, summed over runs.
    pub spurious_confirmed: usize,
    pub runs_without_wrong_pairing: usize,
    /// Runs in which no landmark was ever confirmed from clutter, and their share.
    pub runs_without_spurious: usize,
    pub fraction_runs_without_spurious: f64,
    pub runs_with_duplicates: usize,
    /// Means over runs of the final GOSPA and its parts (c, p as in the runs).
    pub mean_gospa: Option<f64>,
    pub mean_gospa_localisation: Option<f64>,
    pub mean_gospa_missed: Option<f64>,
    pub mean_gospa_false: Option<f64>,
    pub gospa_cutoff: Option<f64>,
    pub gospa_order: Option<f64>,
    pub jcbb_nodes_max: u64,
    pub jcbb_budget_exhausted_scans: usize,
    /// ANEES (pose, 3 dof) and map NEES per dof over all runs, and over the runs without a wrong pairing.
    pub anees_pose_all_runs: Option<f64>,
    pub anees_pose_without_wrong_pairings: Option<f64>,
    pub anees_landmarks_all_runs: Option<f64>,
    pub anees_landmarks_without_wrong_pairings: Option<f64>,
}

/// What a study's association summary takes from its first associating run.
#[derive(Serialize, Deserialize)]
struct AssociationSetup {
    method: String,
    gospa_cutoff: f64,
    gospa_order: f64,
}

/// A study's association counts, summed over the runs in run-index order, and the NEES statistics of the runs
/// without a wrong pairing, accumulated beside those of all runs (memory: one step table, four numbers a run).
#[derive(Default, Serialize, Deserialize)]
struct AssociationStudy {
    /// The first run's set-up; `None` while no run associated.
    first: Option<AssociationSetup>,
    runs: usize,
    sums: [usize; 11],
    gospa: [(ExactSum, usize); 4],
    jcbb_nodes_max: u64,
    without_spurious: usize,
    with_duplicates: usize,
    /// The study's quantile mode and confidence, for the clean runs' step table.
    setup: Option<(QuantileMode, f64)>,
    clean: Option<(steps::StepAccumulator, Vec<[Option<f64>; 4]>)>,
}

impl AssociationStudy {
    fn add(&mut self, t: &RunTrace) {
        let Some(a) = &t.association else {
            return;
        };
        if self.first.is_none() {
            self.first = Some(AssociationSetup {
                method: a.method.clone(),
                gospa_cutoff: a.gospa_cutoff,
                gospa_order: a.gospa_order,
            });
        }
        self.runs += 1;
        let counts = [
            a.landmark_observations,
            a.pairings_correct,
            a.pairings_wrong,
            a.clutter_accepted,
            a.clutter_paired,
            a.clutter_slots_adopted,
            a.missed_reobservations,
            a.duplicate_landmarks,
            a.spurious_landmarks,
            a.spurious_confirmed,
            a.jcbb_budget_exhausted_scans,
        ];
        for (sum, c) in self.sums.iter_mut().zip(counts) {
            *sum += c;
        }
        for (acc, g) in self.gospa.iter_mut().zip([
            a.gospa,
            a.gospa_localisation,
            a.gospa_missed,
            a.gospa_false,
        ]) {
            if let Some(g) = g {
                acc.0.add(g);
                acc.1 += 1;
            }
        }
        self.jcbb_nodes_max = self.jcbb_nodes_max.max(a.jcbb_nodes_max);
        self.without_spurious += usize::from(a.spurious_confirmed == 0);
        self.with_duplicates += usize::from(a.duplicate_landmarks > 0);
        if a.pairings_wrong == 0 {
            let (mode, confidence) = self.setup.unwrap_or((QuantileMode::Exact, 0.95));
            let (steps, averages) = self
                .clean
                .get_or_insert_with(|| (steps::StepAccumulator::new(mode, confidence), Vec::new()));
            steps.add_run(&t.rows);
            averages.push(t.averages());
        }
    }

    /// Adds the runs that follow these (`None` when the clean runs' tables were set up differently).
    fn merge(&mut self, other: AssociationStudy) -> Option<()> {
        if self.first.is_none() {
            self.first = other.first;
        }
        self.runs += other.runs;
        for (a, b) in self.sums.iter_mut().zip(other.sums) {
            *a += b;
        }
        for (a, b) in self.gospa.iter_mut().zip(&other.gospa) {
            a.0.merge(&b.0);
            a.1 += b.1;
        }
        self.jcbb_nodes_max = self.jcbb_nodes_max.max(other.jcbb_nodes_max);
        self.without_spurious += other.without_spurious;
        self.with_duplicates += other.with_duplicates;
        match (&mut self.clean, other.clean) {
            (Some((steps, averages)), Some((more_steps, more))) => {
                steps.merge(more_steps)?;
                averages.extend(more);
            }
            (clean @ None, other) => *clean = other,
            (Some(_), None) => {}
        }
        Some(())
    }

    /// The study's association summary (once: the clean runs' step table is finished here).
    fn summary(&mut self, statistics: &[StatSummary], level: f64) -> Option<McAssociation> {
        let first = self.first.as_ref()?;
        let [
            observations,
            correct,
            wrong,
            clutter_accepted,
            clutter_paired,
            adopted,
            missed,
            duplicates,
            spurious,
            spurious_confirmed,
            budget_exhausted,
        ] = self.sums;
        let (runs_clean, pose_clean, map_clean) = match self.clean.take() {
            Some((steps, averages)) => {
                let table = steps.finish();
                let judged = |st: Statistic| {
                    let a: Vec<Option<f64>> = averages.iter().map(|a| a[st.index()]).collect();
                    judge(
                        st,
                        &table.judged(st),
                        table.steps_with_missing_runs(st),
                        &a,
                        level,
                    )
                };
                (
                    averages.len(),
                    judged(Statistic::PoseNees).anees,
                    judged(Statistic::MapNees).anees_per_dof,
                )
            }
            None => (0, None, None),
        };
        let gospa = |i: usize| {
            let (sum, n) = &self.gospa[i];
            (*n > 0).then(|| sum.value() / *n as f64)
        };
        let get = |st: Statistic| statistics.iter().find(|s| s.statistic == st);
        Some(McAssociation {
            method: first.method.clone(),
            landmark_observations: observations,
            pairings_correct: correct,
            pairings_wrong: wrong,
            wrong_per_1000: (observations > 0).then(|| 1000.0 * wrong as f64 / observations as f64),
            clutter_accepted,
            clutter_paired,
            clutter_slots_adopted: adopted,
            missed_reobservations: missed,
            duplicate_landmarks: duplicates,
            spurious_landmarks: spurious,
            spurious_confirmed,
            runs_without_wrong_pairing: runs_clean,
            runs_without_spurious: self.without_spurious,
            fraction_runs_without_spurious: self.without_spurious as f64 / self.runs as f64,
            runs_with_duplicates: self.with_duplicates,
            mean_gospa: gospa(0),
            mean_gospa_localisation: gospa(1),
            mean_gospa_missed: gospa(2),
            mean_gospa_false: gospa(3),
            gospa_cutoff: Some(first.gospa_cutoff),
            gospa_order: Some(first.gospa_order),
            jcbb_nodes_max: self.jcbb_nodes_max,
            jcbb_budget_exhausted_scans: budget_exhausted,
            anees_pose_all_runs: get(Statistic::PoseNees).and_then(|s| s.anees),
            anees_pose_without_wrong_pairings: pose_clean,
            anees_landmarks_all_runs: get(Statistic::MapNees).and_then(|s| s.anees_per_dof),
            anees_landmarks_without_wrong_pairings: map_clean,
        })
    }
}

/// The Rerun view of a study: per-step averages with bounds, a few runs faintly behind, and run 0 in full.
fn record(
    s: &RunConfig,
    sink: &rec::Sink,
    runs: usize,
    faint: &[RunTrace],
    table: &StepTable,
) -> Result<Option<PathBuf>, AppError> {
    let mut r = rec::Recorder::open("ekfslam-mc", &format!("{}-mc-seed{}", s.name, s.seed), sink)?;
    r.set_recording_name(&format!(
        "{} · Monte-Carlo, {} runs · base seed {} · {}",
        s.name, runs, s.seed, s.filter.kind
    ))?;
    for st in Statistic::ALL {
        let per_dof = st.per_dof();
        // Map NEES and NIS change dof as the map grows: they are shown per dof, so one axis fits the whole run.
        let triples: Vec<Option<(f64, f64, f64)>> = table
            .column(st)
            .map(|(_, v)| {
                if per_dof {
                    v.per_dof()
                } else {
                    Some((v.mean?, v.lo?, v.hi?))
                }
            })
            .collect();
        let mean: Vec<Option<f64>> = triples.iter().map(|t| t.map(|t| t.0)).collect();
        let lo: Vec<Option<f64>> = triples.iter().map(|t| t.map(|t| t.1)).collect();
        let hi: Vec<Option<f64>> = triples.iter().map(|t| t.map(|t| t.2)).collect();
        let name = if per_dof {
            format!("{}_per_dof", st.name())
        } else {
            st.name().to_string()
        };
        r.log_mc_series(&rec::McSeries {
            name: &name,
            steps: &table.steps,
            mean: &mean,
            lo: &lo,
            hi: &hi,
            runs: Some(table.runs.as_slice()),
        })?;
        for (i, t) in faint.iter().enumerate() {
            let steps: Vec<u64> = t.rows.iter().skip(1).map(|r| r.step).collect();
            let values: Vec<Option<f64>> = t
                .rows
                .iter()
                .skip(1)
                .map(|r| {
                    st.of(r)
                        .map(|(v, d)| if per_dof { v / d as f64 } else { v })
                })
                .collect();
            r.log_mc_run(&name, i, &steps, &values)?;
        }
    }
    // How many runs each step averages: fewer at the end, where runs ended earlier (the bounds widen there).
    let alive: Vec<Option<f64>> = table.runs.iter().map(|&n| Some(n as f64)).collect();
    r.log_mc_count("runs_per_step", "runs averaged", &table.steps, &alive)?;
    // Run 0 again with the recorder, so its world, trajectory and final map are in the same recording.
    if let Some(t) = faint.first() {
        let mut source = make_source(s, t.row.seed)?;
        runner::run(
            s,
            source.as_mut(),
            RunOptions {
                max_steps: s.steps,
                recorder: Some(&mut r),
                progress: None,
            },
        )?;
    }
    Ok(r.finish()?)
}

/// The human-readable summary of a study.
pub fn format_summary(s: &McSummary, t: &McTiming) -> String {
    let f = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.3}"));
    let level = s.statistics.first().map_or(0.0, |st| st.level);
    let mut out = format!(
        "Monte-Carlo: {} — {} runs, {:.0} % bounds, base seed {}\n\n  {:<15} {:>10} {:>9} {:>9} {:>8} {:>8} {:>8} {:>8}  {}\n",
        s.scenario,
        s.runs,
        100.0 * s.confidence,
        s.base_seed,
        "statistic",
        "ANEES",
        "run avg",
        "± s.e.",
        "p",
        "inside",
        "above",
        "below",
        "verdict"
    );
    let pct = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{:.1} %", 100.0 * v));
    let p = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.3}"));
    for st in &s.statistics {
        out.push_str(&format!(
            "  {:<15} {:>10} {:>9} {:>9} {:>8} {:>8} {:>8} {:>8}  {}{}\n",
            st.statistic.name(),
            f(st.anees),
            f(st.run_average_per_dof),
            f(st.std_error),
            p(st.p_value),
            pct(st.fraction_in_bounds),
            pct(st.fraction_above),
            pct(st.fraction_below),
            st.verdict.name(),
            st.stays_above_from_step.map_or(String::new(), |k| format!(
                " (above the bound from step {k} on)"
            )),
        ));
    }
    out.push_str(&format!(
        "\n  run avg: mean over runs of each run's time average per dof (1 when consistent), tested at level {:.4}\n  pose NEES bounds (3 dof, M = {}): [{:.3}, {:.3}]\n  per-step median and 5–95 % over runs: {}\n  position RMSE {} m, heading RMSE {} rad, landmark MAE {}\n  runs with bumps: {}{}\n  {:.2} runs/s on {} threads\n\n  verdict: {}\n  rule: {}\n",
        level,
        s.runs,
        s.bounds[0],
        s.bounds[1],
        match s.quantile_relative_accuracy {
            Some(a) => format!("sketched (relative accuracy {a})"),
            None => "exact".to_string(),
        },
        f(s.position_rmse_m),
        f(s.heading_rmse_rad),
        s.landmark_mae_m.map_or("—".into(), |[x, y]| format!("({x:.4}, {y:.4}) m")),
        s.runs_with_bumps,
        if s.bumped_seeds.is_empty() { String::new() } else { format!(" (seeds {:?})", s.bumped_seeds) },
        t.runs_per_second,
        t.threads,
        s.verdict.name(),
        s.rule,
    ));
    if let Some(a) = &s.association {
        let g = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.4}"));
        out.push_str(&format!(
            "\n  association ({}): {} correct, {} wrong ({} per 1000 obs.), {} missed re-obs.; runs without a wrong pairing: {}/{}\n  clutter accepted {} ({} paired, {} adopted); spurious landmarks {} (confirmed in the run: {}; runs without: {:.1} %); duplicates {}\n  final GOSPA (mean; c {} m, p {}): {} = loc {} + missed {} + false {} (p-th powers)\n  ANEES pose: {} all runs, {} without wrong pairings; map per dof: {} / {}\n  JCBB: at most {} nodes per scan, budget ran out in {} scan(s)\n",
            a.method,
            a.pairings_correct,
            a.pairings_wrong,
            g(a.wrong_per_1000),
            a.missed_reobservations,
            a.runs_without_wrong_pairing,
            s.runs,
            a.clutter_accepted,
            a.clutter_paired,
            a.clutter_slots_adopted,
            a.spurious_landmarks,
            a.spurious_confirmed,
            100.0 * a.fraction_runs_without_spurious,
            a.duplicate_landmarks,
            a.gospa_cutoff.map_or("—".into(), |c| c.to_string()),
            a.gospa_order.map_or("—".into(), |c| c.to_string()),
            g(a.mean_gospa),
            g(a.mean_gospa_localisation),
            g(a.mean_gospa_missed),
            g(a.mean_gospa_false),
            g(a.anees_pose_all_runs),
            g(a.anees_pose_without_wrong_pairings),
            g(a.anees_landmarks_all_runs),
            g(a.anees_landmarks_without_wrong_pairings),
            a.jcbb_nodes_max,
            a.jcbb_budget_exhausted_scans,
        ));
    }
    if let Some(u) = t.update_s_per_scan {
        out.push_str(&format!(
            "  filter update per scan: {:.3} ms (mean over runs)\n",
            1e3 * u
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` steps with the mean at `value` against bounds [1, 2].
    fn steps(values: &[f64]) -> Vec<JudgedStep> {
        values
            .iter()
            .enumerate()
            .map(|(i, &mean)| JudgedStep {
                step: i as u64 + 1,
                mean,
                lo: 1.0,
                hi: 2.0,
                median: Some(mean),
                dof_per_run: 3.0,
            })
            .collect()
    }

    /// Judged with per-run averages `runs` at level 0.05.
    fn verdict(values: &[f64], missing: usize, runs: &[f64]) -> StatSummary {
        let runs: Vec<Option<f64>> = runs.iter().copied().map(Some).collect();
        judge(Statistic::PoseNees, &steps(values), missing, &runs, 0.05)
    }

    /// Per-run averages with mean `m` and sample standard deviation 0.1 (16 runs).
    fn runs_around(m: f64) -> Vec<f64> {
        (0..16)
            .map(|i| m + if i % 2 == 0 { 0.1 } else { -0.1 } * (15.0f64 / 16.0).sqrt())
            .collect()
    }

    #[test]
    fn the_verdict_comes_from_the_run_averages_not_the_share_of_steps() {
        // Every step outside the bounds, but the runs average 1 per dof: consistent (the steps are a picture).
        let s = verdict(&[3.0; 50], 0, &runs_around(1.0));
        assert_eq!(s.verdict, Verdict::Consistent);
        assert_eq!(s.fraction_above, Some(1.0));
        assert_eq!(s.stays_above_from_step, Some(1));
        // Every step inside, but the runs average 1.1 ± 0.025: optimistic; 0.9: pessimistic.
        let s = verdict(&[1.5; 50], 0, &runs_around(1.1));
        assert_eq!(s.verdict, Verdict::Optimistic);
        assert_eq!(s.fraction_in_bounds, Some(1.0));
        assert!(s.p_value.unwrap() < 0.005);
        assert_eq!(
            verdict(&[1.5; 50], 0, &runs_around(0.9)).verdict,
            Verdict::Pessimistic
        );
        // 1.04 is 1.6 standard errors from 1: not rejected at 5 %.
        assert_eq!(
            verdict(&[1.5; 50], 0, &runs_around(1.04)).verdict,
            Verdict::Consistent
        );
    }

    #[test]
    fn the_level_is_the_one_given() {
        // 1.06 is 2.4 standard errors from 1 (p ≈ 0.03): rejected at 0.05, not at 0.0125 (α/4 of a family of four).
        let runs: Vec<Option<f64>> = runs_around(1.06).into_iter().map(Some).collect();
        let at = |level| judge(Statistic::MapNees, &steps(&[1.5]), 0, &runs, level);
        assert_eq!(at(0.05).verdict, Verdict::Optimistic);
        assert_eq!(at(0.0125).verdict, Verdict::Consistent);
        assert_eq!(at(0.0125).level, 0.0125);
    }

    #[test]
    fn missing_runs_make_it_degenerate_and_no_runs_no_data() {
        assert_eq!(
            verdict(&[1.5; 10], 1, &runs_around(1.0)).verdict,
            Verdict::Degenerate
        );
        assert_eq!(verdict(&[], 0, &[]).verdict, Verdict::NoData);
        // One run: no spread to measure.
        assert_eq!(verdict(&[1.5], 0, &[1.0]).verdict, Verdict::NoData);
        let s = verdict(&[1.5, 1.5], 0, &runs_around(1.0));
        assert_eq!(s.anees, Some(1.5));
        assert_eq!(s.anees_per_dof, Some(0.5));
    }

    #[test]
    fn a_failed_map_nees_or_nis_counts_as_missing() {
        let row = |map_dof, map_nees, nis_dof, nis| StepRow {
            map_dof,
            map_nees,
            nis_dof,
            nis,
            ..StepRow::default()
        };
        assert!(Statistic::MapNees.expected(&row(4, None, 0, None)));
        assert!(!Statistic::MapNees.expected(&row(0, None, 0, None)));
        assert!(Statistic::Nis.expected(&row(0, None, 2, None)));
        assert!(!Statistic::Nis.expected(&row(0, None, 0, None)));
        assert!(Statistic::PoseNees.expected(&row(0, None, 0, None)));
    }

    #[test]
    fn run_seeds_are_distinct_and_toml_integers() {
        let seeds: Vec<u64> = (0..1000).map(|i| run_seed(7, i)).collect();
        let mut sorted = seeds.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), seeds.len());
        assert!(seeds.iter().all(|s| *s <= i64::MAX as u64));
    }
}
