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
use crate::metrics::{StepRow, mean, rms};
use crate::output;
use crate::runner::{self, RunOptions};
use crate::scenario::{Override, Scenario};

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
    /// Whether every live run must have a value at every step (a pose covariance is positive definite throughout a
    /// sound run; a map or a re-observation may simply not exist yet).
    fn always_defined(self) -> bool {
        matches!(self, Self::PoseNees | Self::PositionNees)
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

/// Verdict of one statistic or of the whole.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Consistent,
    Optimistic,
    Pessimistic,
    /// No step had a value (e.g. the pose NEES of a filter whose heading variance is exactly zero).
    NoData,
    /// Some runs had a value where others had none (a covariance that stopped being positive definite): the
    /// averages would describe only the healthy runs.
    Degenerate,
}

/// The rule, printed with every verdict.
pub fn verdict_rule(confidence: f64) -> String {
    format!(
        "consistent when at least {:.0} % of the steps lie inside the two-sided {:.0} % bounds (1 − 2α) and the \
         average does not end with more than α·n steps in a row above the upper bound; otherwise optimistic when \
         more steps lie above the upper bound than below the lower, else pessimistic; degenerate when some runs lack \
         a pose or position NEES where others have one; overall: consistent when every statistic with data is, else \
         degenerate or optimistic if any is, else pessimistic",
        100.0 * inside_threshold(confidence),
        100.0 * confidence
    )
}

/// Share of steps inside the bounds needed for `consistent`: 1 − 2α (90 % at 95 % confidence).
pub fn inside_threshold(confidence: f64) -> f64 {
    1.0 - 2.0 * (1.0 - confidence)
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
    /// Steps at which some live runs had no value (always 0 for a sound run of the pose and position NEES).
    pub steps_with_missing_runs: usize,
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
struct RunTrace {
    seed: u64,
    rows: Vec<StepRow>,
    bumped: bool,
    landmark_abs: Vec<[f64; 2]>,
}

fn run_one(s: &Scenario, seed: u64) -> Result<RunTrace, AppError> {
    let mut source = app::make_source(s, seed)?;
    let r = runner::run(
        s,
        source.as_mut(),
        RunOptions {
            max_steps: s.steps,
            recorder: None,
            progress: None,
        },
    )?;
    let truth = r.metrics.truth();
    let totals = r.metrics.totals().expect("the runner finishes its metrics");
    let landmark_abs = totals
        .landmarks
        .iter()
        .filter_map(|l| {
            truth
                .get(&l.id)
                .map(|t| [(l.x - t[0]).abs(), (l.y - t[1]).abs()])
        })
        .collect();
    Ok(RunTrace {
        seed,
        bumped: totals.bumps > 0,
        rows: r.metrics.rows,
        landmark_abs,
    })
}

/// Runs the Monte-Carlo study.
pub fn run(req: &McRequest) -> Result<McOutcome, AppError> {
    let s = app::load_scenario(&req.scenario, req.seed, req.steps, &req.sets)?;
    if s.dataset.is_some() {
        return Err(AppError::Invalid(
            "a Monte-Carlo study needs a simulated scenario: every replay of a data set is the same run".into(),
        ));
    }
    if s.noise_free {
        return Err(AppError::Invalid(
            "a Monte-Carlo study of a noise-free scenario repeats one run: set noise_free = false"
                .into(),
        ));
    }
    if req.runs == 0 {
        return Err(AppError::Invalid("--runs must be >= 1".into()));
    }
    if !(req.confidence > 0.5 && req.confidence < 1.0) {
        return Err(AppError::Invalid(format!(
            "--confidence {} must be in (0.5, 1): below 0.5 the bounds leave out most of a consistent filter's values",
            req.confidence
        )));
    }
    let base = s.seed;
    let seeds: Vec<u64> = (0..req.runs).map(|i| run_seed(base, i)).collect();
    // Fail early (before any thread starts or file is written) if the scenario cannot be set up.
    app::make_source(&s, seeds.first().copied().unwrap_or(base))
        .map_err(|e| app::setup_error(&req.scenario, e))?;

    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(req.threads.unwrap_or(0))
        .build()
        .map_err(|e| {
            AppError::Output(output::OutputError {
                path: PathBuf::new(),
                message: e.to_string(),
            })
        })?;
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

    let mut files = Vec::new();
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
    if let Some(dir) = &req.out {
        output::create_dir(dir)?;
    }
    let rrd = match &sink {
        Some(sink) => record(&s, sink, &seeds, &traces, &table)?,
        None => None,
    };
    if let Some(dir) = &req.out {
        let p = dir.join("scenario.toml");
        output::write_atomic(&p, s.to_toml().as_bytes())?;
        files.push(p);
        let p = dir.join("mc_steps.csv");
        output::write_csv(&p, &table.csv_rows())?;
        files.push(p);
        let p = dir.join("mc_summary.json");
        output::write_json(&p, &summary)?;
        files.push(p);
        let p = dir.join("mc_timing.json");
        output::write_json(&p, &timing)?;
        files.push(p);
    }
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

/// Per-step statistics across runs.
struct StepTable {
    steps: Vec<u64>,
    runs: Vec<usize>,
    stats: Vec<[StepStat; 4]>,
    rmse: Vec<(Option<f64>, Option<f64>)>,
}

impl StepTable {
    fn new(traces: &[RunTrace], confidence: f64) -> Self {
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
                let missing = if st.always_defined() {
                    rows.len() - m
                } else {
                    0
                };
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

    fn column(&self, st: Statistic) -> impl Iterator<Item = (u64, &StepStat)> {
        let i = Statistic::ALL.iter().position(|s| *s == st).unwrap_or(0);
        self.steps
            .iter()
            .copied()
            .zip(self.stats.iter().map(move |s| &s[i]))
    }

    fn judge(&self, st: Statistic, confidence: f64) -> StatSummary {
        let judged: Vec<(u64, f64, f64, f64, f64)> = self
            .column(st)
            .filter_map(|(k, s)| Some((k, s.mean?, s.lo?, s.hi?, s.dof as f64 / s.runs as f64)))
            .collect();
        let n = judged.len();
        let frac = |c: usize| (n > 0).then(|| c as f64 / n as f64);
        let inside = judged
            .iter()
            .filter(|(_, m, lo, hi, _)| m >= lo && m <= hi)
            .count();
        let above = judged.iter().filter(|(_, m, _, hi, _)| m > hi).count();
        let below = judged.iter().filter(|(_, m, lo, _, _)| m < lo).count();
        let mut stays_above_from_step = None;
        for (k, m, _, hi, _) in judged.iter().rev() {
            if m > hi {
                stays_above_from_step = Some(*k);
            } else {
                break;
            }
        }
        let trailing_above = judged
            .iter()
            .rev()
            .take_while(|(_, m, _, hi, _)| m > hi)
            .count();
        let diverges_at_end = trailing_above as f64 > (1.0 - confidence) * n as f64;
        let steps_with_missing_runs = self
            .column(st)
            .filter(|(_, s)| s.missing > 0 && s.runs > 0)
            .count();
        let verdict = match frac(inside) {
            _ if steps_with_missing_runs > 0 => Verdict::Degenerate,
            None => Verdict::NoData,
            Some(f) if f >= inside_threshold(confidence) && !diverges_at_end => Verdict::Consistent,
            Some(_) if above > below => Verdict::Optimistic,
            Some(_) => Verdict::Pessimistic,
        };
        StatSummary {
            statistic: st,
            anees: mean(judged.iter().map(|j| j.1)),
            anees_per_dof: mean(judged.iter().map(|j| j.1 / j.4)),
            steps_judged: n,
            fraction_in_bounds: frac(inside),
            fraction_above: frac(above),
            fraction_below: frac(below),
            stays_above_from_step,
            steps_with_missing_runs,
            verdict,
        }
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

fn summarise(
    s: &Scenario,
    req: &McRequest,
    base: u64,
    seeds: &[u64],
    traces: &[RunTrace],
    table: &StepTable,
) -> McSummary {
    let statistics: Vec<StatSummary> = Statistic::ALL
        .iter()
        .map(|st| table.judge(*st, req.confidence))
        .collect();
    let judged: Vec<Verdict> = statistics
        .iter()
        .map(|s| s.verdict)
        .filter(|v| *v != Verdict::NoData)
        .collect();
    let verdict = if judged.is_empty() {
        Verdict::NoData
    } else if judged.iter().all(|v| *v == Verdict::Consistent) {
        Verdict::Consistent
    } else if judged.contains(&Verdict::Degenerate) {
        Verdict::Degenerate
    } else if judged.contains(&Verdict::Optimistic) {
        Verdict::Optimistic
    } else {
        Verdict::Pessimistic
    };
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
    s: &Scenario,
    sink: &rec::Sink,
    seeds: &[u64],
    traces: &[RunTrace],
    table: &StepTable,
) -> Result<Option<PathBuf>, AppError> {
    let mut r = rec::Recorder::open("ekfslam-mc", &format!("{}-mc-seed{}", s.name, s.seed), sink)?;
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
        let mut source = app::make_source(s, seed)?;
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
    let mut out = format!(
        "Monte-Carlo: {} — {} runs, {:.0} % bounds, base seed {}\n\n  {:<15} {:>10} {:>9} {:>8} {:>8} {:>8}  {}\n",
        s.scenario,
        s.runs,
        100.0 * s.confidence,
        s.base_seed,
        "statistic",
        "ANEES",
        "per dof",
        "inside",
        "above",
        "below",
        "verdict"
    );
    let pct = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{:.1} %", 100.0 * v));
    for st in &s.statistics {
        out.push_str(&format!(
            "  {:<15} {:>10} {:>9} {:>8} {:>8} {:>8}  {:?}{}\n",
            st.statistic.name(),
            f(st.anees),
            f(st.anees_per_dof),
            pct(st.fraction_in_bounds),
            pct(st.fraction_above),
            pct(st.fraction_below),
            st.verdict,
            st.stays_above_from_step.map_or(String::new(), |k| format!(
                " (above the bound from step {k} on)"
            )),
        ));
    }
    out.push_str(&format!(
        "\n  pose NEES bounds (3 dof, M = {}): [{:.3}, {:.3}]\n  position RMSE {} m, heading RMSE {} rad, landmark MAE {}\n  runs with bumps: {}{}\n  {:.2} runs/s on {} threads\n\n  verdict: {:?}\n  rule: {}\n",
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
        s.verdict,
        s.rule,
    ));
    out
}
