//! Monte-Carlo consistency: the same runner over M seeds in parallel, per-step averages of NEES and NIS across runs
//! against two-sided χ² bounds, a verdict by a stated rule (references.md §3).
//!
//! Per step k and statistic, with m_k runs contributing values that sum to D_k degrees of freedom, the average
//! ε̄_k = Σ ε / m_k is judged against [χ²_{D_k}(α/2)/m_k, χ²_{D_k}(1−α/2)/m_k]: the sum of independent χ² variables
//! is χ² with the summed dof. The map NEES of a run is its *joint* NEES over all its mapped landmarks (2L dof), never
//! an average of per-landmark values (they are correlated), and the NIS of a run at a step is the stacked NIS of its
//! re-observations (2k dof). Steps are correlated in time, so a run is judged by the share of steps inside the
//! bounds, not by a χ² test on a time average.

use std::path::PathBuf;
use std::time::Instant;

use ekfslam_ekf as ekf;
use ekfslam_recorder as rec;
use rayon::prelude::*;
use serde::Serialize;

use crate::app::{self, AppError, VERSION};
use crate::lower::RunConfig;
use crate::metrics::{StepRow, mean, rms};
use crate::output::ResultFiles;
use crate::runner::{self, RunOptions};
use crate::scenario::Override;
use crate::source::make_source;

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
    #[error(
        "--confidence {0} must be in (0.5, 1): below 0.5 the bounds leave out most of a consistent filter's values"
    )]
    Confidence(f64),
    #[error("cannot start the worker threads: {0}")]
    ThreadPool(#[from] rayon::ThreadPoolBuildError),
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
    /// Time average of the per-step average (a number, not a test: steps are correlated).
    pub anees: Option<f64>,
    /// Time average of the per-step average divided by its dof per run (1 when consistent).
    pub anees_per_dof: Option<f64>,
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

/// `mc_summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct McSummary {
    pub scenario: String,
    pub runs: usize,
    pub confidence: f64,
    pub base_seed: u64,
    pub seeds: Vec<u64>,
    /// Pose NEES dof and the bounds of its M-run average (references.md §3: M = 50 → [2.36, 3.72]).
    pub dof: usize,
    pub bounds: [f64; 2],
    pub anees_pose: Option<f64>,
    pub anees_position: Option<f64>,
    /// Map NEES per dof, time-averaged (1 when consistent).
    pub anees_landmarks: Option<f64>,
    /// Stacked NIS per dof, time-averaged (1 when consistent).
    pub mean_nis: Option<f64>,
    /// Pose NEES share of steps inside its bounds.
    pub fraction_in_bounds: Option<f64>,
    #[serde(serialize_with = "verdict_name")]
    pub verdict: Verdict,
    pub rule: String,
    pub statistics: Vec<StatSummary>,
    pub position_rmse_m: Option<f64>,
    pub heading_rmse_rad: Option<f64>,
    pub landmark_mae_m: Option<[f64; 2]>,
    pub runs_with_bumps: usize,
    pub bumped_seeds: Vec<u64>,
    pub version: &'static str,
}

/// One row of `mc_steps.csv`.
#[derive(Clone, Debug, PartialEq, Serialize)]
struct CsvRow {
    step: u64,
    runs: usize,
    pose_mean: Option<f64>,
    pose_dof: usize,
    pose_lo: Option<f64>,
    pose_hi: Option<f64>,
    position_mean: Option<f64>,
    position_dof: usize,
    position_lo: Option<f64>,
    position_hi: Option<f64>,
    map_mean: Option<f64>,
    map_dof: usize,
    map_lo: Option<f64>,
    map_hi: Option<f64>,
    map_per_dof: Option<f64>,
    nis_mean: Option<f64>,
    nis_dof: usize,
    nis_lo: Option<f64>,
    nis_hi: Option<f64>,
    nis_per_dof: Option<f64>,
    position_rmse_m: Option<f64>,
    heading_rmse_rad: Option<f64>,
}

/// `mc_timing.json` (kept out of the files compared across thread counts).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct McTiming {
    pub runs: usize,
    pub threads: usize,
    pub seconds: f64,
    pub runs_per_second: f64,
    pub version: &'static str,
}

/// Everything `ekfslam mc` produced.
pub struct McOutcome {
    pub summary: McSummary,
    pub timing: McTiming,
    pub files: Vec<PathBuf>,
    pub rrd: Option<PathBuf>,
}

/// The part of one run the statistics need.
pub(crate) struct RunTrace {
    pub(crate) seed: u64,
    pub(crate) rows: Vec<StepRow>,
    pub(crate) bumped: bool,
    /// |error| per axis of each mapped landmark with a truth, at the end of the run.
    pub(crate) landmark_abs: Vec<[f64; 2]>,
}

impl RunTrace {
    /// The run's time average of `st` per dof over the steps where it has a value (steps 1…; the prior is not
    /// judged): the sample value the verdict tests. `None` when the run never had a value.
    fn average_per_dof(&self, st: Statistic) -> Option<f64> {
        mean(
            self.rows
                .iter()
                .skip(1)
                .filter_map(|r| st.of(r).map(|(v, d)| v / d as f64)),
        )
    }
}

fn run_one(s: &RunConfig, seed: u64) -> Result<RunTrace, AppError> {
    run_traced(s, seed).map(|(trace, _)| trace)
}

/// One run of `s` with `seed`: its trace, and the runner's result it was taken from (totals, timing, the final
/// filter) for commands that report more than the statistics (`compare`).
pub(crate) fn run_traced(
    s: &RunConfig,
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
    let truth = &r.metrics.truth;
    let totals = &r.metrics.totals;
    let landmark_abs = totals
        .landmarks
        .iter()
        .filter_map(|l| {
            truth
                .get(&l.id)
                .map(|t| [(l.x - t[0]).abs(), (l.y - t[1]).abs()])
        })
        .collect();
    let trace = RunTrace {
        seed,
        bumped: totals.bumps > 0,
        rows: r.metrics.rows.clone(),
        landmark_abs,
    };
    Ok((trace, r))
}

/// Runs the Monte-Carlo study.
pub fn run(req: &McRequest) -> Result<McOutcome, AppError> {
    let s = app::load_config(&req.scenario, req.seed, req.steps, &req.sets)?;
    check_study(&s, req.runs, req.confidence)?;
    let base = s.seed;
    let seeds: Vec<u64> = (0..req.runs).map(|i| run_seed(base, i)).collect();
    // Fail early (before any thread starts or file is written) if the scenario cannot be set up.
    make_source(&s, seeds.first().copied().unwrap_or(base))
        .map_err(|e| app::setup_error(&req.scenario, e))?;

    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(req.threads.unwrap_or(0))
        .build()
        .map_err(McError::from)?;
    let bar = progress_bar(req.runs as u64, req.progress);
    let started = Instant::now();
    // Collecting an indexed parallel iterator keeps run-index order: the reduction below is the same for any
    // thread count, so the results are bit-identical.
    let traces: Vec<RunTrace> = pool.install(|| {
        seeds
            .par_iter()
            .map(|&seed| {
                let t = run_one(&s, seed);
                bar.inc(1);
                t
            })
            .collect::<Result<Vec<_>, _>>()
    })?;
    let seconds = started.elapsed().as_secs_f64();
    bar.finish_and_clear();

    let table = StepTable::new(&traces, req.confidence);
    let summary = summarise(&s, req, base, &seeds, &traces, &table);
    let timing = McTiming {
        runs: req.runs,
        threads: pool.current_num_threads(),
        seconds,
        runs_per_second: req.runs as f64 / seconds.max(1e-9),
        version: VERSION,
    };

    // Without a sink asked for, a study is recorded only beside its files.
    let default = req
        .out
        .as_ref()
        .map(|_| PathBuf::from(format!("{}-mc.rrd", s.name)));
    let sink = app::resolve_sink(
        req.sink.as_ref(),
        req.out.as_deref(),
        req.no_record,
        default,
    );
    let files = req.out.as_deref().map(ResultFiles::create).transpose()?;
    let rrd = match &sink {
        Some(sink) => record(&s, sink, &seeds, &traces, &table)?,
        None => None,
    };
    let files = match files {
        Some(mut f) => {
            f.text("scenario.toml", &s.scenario_toml)?;
            f.csv("mc_steps.csv", &table.csv_rows())?;
            f.json("mc_summary.json", &summary)?;
            f.json("mc_timing.json", &timing)?;
            f.into_paths()
        }
        None => Vec::new(),
    };
    Ok(McOutcome {
        summary,
        timing,
        files,
        rrd,
    })
}

fn progress_bar(len: u64, show: bool) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    let style =
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} runs  {per_sec}  ETA {eta}")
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
    StatSummary {
        statistic,
        anees: mean(judged.iter().map(|j| j.mean)),
        anees_per_dof: mean(judged.iter().map(|j| j.mean / j.dof_per_run)),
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

/// Per-step statistics across runs.
pub(crate) struct StepTable {
    pub(crate) steps: Vec<u64>,
    runs: Vec<usize>,
    stats: Vec<[StepStat; 4]>,
    rmse: Vec<(Option<f64>, Option<f64>)>,
}

impl StepTable {
    pub(crate) fn new(traces: &[RunTrace], confidence: f64) -> Self {
        let last = traces
            .iter()
            .filter_map(|t| t.rows.last().map(|r| r.step))
            .max()
            .unwrap_or(0);
        let mut table = Self {
            steps: Vec::new(),
            runs: Vec::new(),
            stats: Vec::new(),
            rmse: Vec::new(),
        };
        for k in 1..=last {
            let rows: Vec<&StepRow> = traces
                .iter()
                .filter_map(|t| t.rows.get(k as usize).filter(|r| r.step == k))
                .collect();
            let stats = Statistic::ALL.map(|st| {
                let (mut sum, mut dof, mut m) = (0.0, 0, 0);
                for r in &rows {
                    if let Some((v, d)) = st.of(r) {
                        sum += v;
                        dof += d;
                        m += 1;
                    }
                }
                let missing = rows.iter().filter(|r| st.expected(r)).count() - m;
                if m == 0 {
                    return StepStat {
                        missing,
                        ..StepStat::default()
                    };
                }
                let (lo, hi) = ekf::nees::average_bounds(dof as f64, m, confidence);
                StepStat {
                    runs: m,
                    missing,
                    mean: Some(sum / m as f64),
                    dof,
                    lo: Some(lo),
                    hi: Some(hi),
                }
            });
            table.steps.push(k);
            table.runs.push(rows.len());
            table.stats.push(stats);
            table.rmse.push((
                rms(rows.iter().filter_map(|r| r.position_error)),
                rms(rows.iter().filter_map(|r| r.heading_error)),
            ));
        }
        table
    }

    pub(crate) fn column(&self, st: Statistic) -> impl Iterator<Item = (u64, &StepStat)> {
        let i = Statistic::ALL.iter().position(|s| *s == st).unwrap_or(0);
        self.steps
            .iter()
            .copied()
            .zip(self.stats.iter().map(move |s| &s[i]))
    }

    fn judge(&self, st: Statistic, run_averages: &[Option<f64>], level: f64) -> StatSummary {
        let judged: Vec<JudgedStep> = self
            .column(st)
            .filter_map(|(step, s)| {
                Some(JudgedStep {
                    step,
                    mean: s.mean?,
                    lo: s.lo?,
                    hi: s.hi?,
                    dof_per_run: s.dof as f64 / s.runs as f64,
                })
            })
            .collect();
        let steps_with_missing_runs = self
            .column(st)
            .filter(|(_, s)| s.missing > 0 && s.runs > 0)
            .count();
        judge(st, &judged, steps_with_missing_runs, run_averages, level)
    }

    fn csv_rows(&self) -> Vec<CsvRow> {
        (0..self.steps.len())
            .map(|i| {
                let [p, q, m, n] = self.stats[i];
                CsvRow {
                    step: self.steps[i],
                    runs: self.runs[i],
                    pose_mean: p.mean,
                    pose_dof: p.dof,
                    pose_lo: p.lo,
                    pose_hi: p.hi,
                    position_mean: q.mean,
                    position_dof: q.dof,
                    position_lo: q.lo,
                    position_hi: q.hi,
                    map_mean: m.mean,
                    map_dof: m.dof,
                    map_lo: m.lo,
                    map_hi: m.hi,
                    map_per_dof: m.per_dof().map(|v| v.0),
                    nis_mean: n.mean,
                    nis_dof: n.dof,
                    nis_lo: n.lo,
                    nis_hi: n.hi,
                    nis_per_dof: n.per_dof().map(|v| v.0),
                    position_rmse_m: self.rmse[i].0,
                    heading_rmse_rad: self.rmse[i].1,
                }
            })
            .collect()
    }
}

pub(crate) fn summarise(
    s: &RunConfig,
    req: &McRequest,
    base: u64,
    seeds: &[u64],
    traces: &[RunTrace],
    table: &StepTable,
) -> McSummary {
    let averages = Statistic::ALL.map(|st| {
        traces
            .iter()
            .map(|t| t.average_per_dof(st))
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
        .map(|(st, a)| table.judge(*st, a, level))
        .collect();
    let verdict = verdict::overall(&statistics.iter().map(|s| s.verdict).collect::<Vec<_>>());
    let get =
        |st: Statistic| &statistics[Statistic::ALL.iter().position(|s| *s == st).unwrap_or(0)];
    let all_rows = || traces.iter().flat_map(|t| t.rows.iter().skip(1));
    let abs: Vec<[f64; 2]> = traces
        .iter()
        .flat_map(|t| t.landmark_abs.iter().copied())
        .collect();
    let mae = (!abs.is_empty()).then(|| {
        let n = abs.len() as f64;
        [
            abs.iter().map(|a| a[0]).sum::<f64>() / n,
            abs.iter().map(|a| a[1]).sum::<f64>() / n,
        ]
    });
    let bumped_seeds: Vec<u64> = traces.iter().filter(|t| t.bumped).map(|t| t.seed).collect();
    let (lo, hi) =
        ekf::nees::average_bounds(3.0 * req.runs as f64, req.runs.max(1), req.confidence);
    McSummary {
        scenario: s.name.clone(),
        runs: req.runs,
        confidence: req.confidence,
        base_seed: base,
        seeds: seeds.to_vec(),
        dof: 3,
        bounds: [lo, hi],
        anees_pose: get(Statistic::PoseNees).anees,
        anees_position: get(Statistic::PositionNees).anees,
        anees_landmarks: get(Statistic::MapNees).anees_per_dof,
        mean_nis: get(Statistic::Nis).anees_per_dof,
        fraction_in_bounds: get(Statistic::PoseNees).fraction_in_bounds,
        verdict,
        rule: verdict_rule(req.confidence),
        position_rmse_m: rms(all_rows().filter_map(|r| r.position_error)),
        heading_rmse_rad: rms(all_rows().filter_map(|r| r.heading_error)),
        landmark_mae_m: mae,
        runs_with_bumps: bumped_seeds.len(),
        bumped_seeds,
        statistics,
        version: VERSION,
    }
}

/// The Rerun view of a study: per-step averages with bounds, a few runs faintly behind, and run 0 in full.
fn record(
    s: &RunConfig,
    sink: &rec::Sink,
    seeds: &[u64],
    traces: &[RunTrace],
    table: &StepTable,
) -> Result<Option<PathBuf>, AppError> {
    let mut r = rec::Recorder::open("ekfslam-mc", &format!("{}-mc-seed{}", s.name, s.seed), sink)?;
    r.set_recording_name(&format!(
        "{} · Monte-Carlo, {} runs · base seed {} · {}",
        s.name,
        seeds.len(),
        s.seed,
        s.filter.kind
    ))?;
    for st in Statistic::ALL {
        let per_dof = matches!(st, Statistic::MapNees | Statistic::Nis);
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
        })?;
        for (i, t) in traces.iter().take(5).enumerate() {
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
    // Run 0 again with the recorder, so its world, trajectory and final map are in the same recording.
    if let Some(&seed) = seeds.first() {
        let mut source = make_source(s, seed)?;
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
        "\n  run avg: mean over runs of each run's time average per dof (1 when consistent), tested at level {:.4}\n  pose NEES bounds (3 dof, M = {}): [{:.3}, {:.3}]\n  position RMSE {} m, heading RMSE {} rad, landmark MAE {}\n  runs with bumps: {}{}\n  {:.2} runs/s on {} threads\n\n  verdict: {}\n  rule: {}\n",
        level,
        s.runs,
        s.bounds[0],
        s.bounds[1],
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
