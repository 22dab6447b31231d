//! The commands behind the binary: `validate`, `list`, `run`. The binary only parses arguments and prints.

use std::path::{Path, PathBuf};

use ekfslam_recorder as rec;
use serde::Serialize;

use crate::builtins;
use crate::lower::{self, LowerError, RunConfig};
use crate::metrics::Totals;
use crate::output::{self, OutputError, ResultFiles};
use crate::runner::{self, RunError, RunOptions, RunResult, Timing};
use crate::scenario::load::Base;
use crate::scenario::{self, Override, Scenario, ScenarioError, ScenarioText};
use crate::source::{SourceError, make_source};

/// The version written into result files.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// Any failure of a command, with a message for the user.
#[derive(Debug, thiserror::Error)]
pub enum AppError {
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    #[error(transparent)]
    Source(#[from] SourceError),
    /// The scenario is valid but names something that does not exist (an embedded data file).
    #[error("{file}: {error}")]
    Lower { file: String, error: LowerError },
    /// The scenario parsed, but its world, plan or data set cannot be set up.
    #[error("{file}: {error}")]
    Setup { file: String, error: SourceError },
    #[error(transparent)]
    Run(#[from] RunError),
    /// `validate`: the scenario loads, but its first steps fail (the filter cannot start).
    #[error("{file}: the run fails in its first {steps} steps: {error}{warnings}")]
    Start {
        file: String,
        steps: u64,
        error: RunError,
        warnings: String,
    },
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error(transparent)]
    Recorder(#[from] rec::RecorderError),
    #[error(transparent)]
    Mc(#[from] crate::mc::McError),
    /// Boxed, as is `Sweep`: their messages carry several paths, and an `AppError` is returned everywhere.
    #[error(transparent)]
    Shard(Box<crate::mc::shard::ShardError>),
    #[error(transparent)]
    Sweep(Box<crate::sweep::SweepError>),
    #[error(transparent)]
    Export(#[from] crate::export::ExportError),
    #[error(transparent)]
    Calibrate(#[from] crate::calibrate::CalibrateError),
}

/// An error and its causes on one line, each cause once: an error whose message already holds its cause's text
/// (`filter failed: step 2 …`, with the filter's error as its source) would otherwise print it twice.
pub fn error_message(e: &(dyn std::error::Error + 'static)) -> String {
    let mut out = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let text = c.to_string();
        if !out.contains(&text) {
            out.push_str(": ");
            out.push_str(&text);
        }
        cause = c.source();
    }
    out
}

/// Reads a scenario: a bare name (no folder, no extension) is a built-in when there is one of that name, even if
/// a file or folder of that name is in the current folder (`./square` reads that file instead); anything else is
/// a file. A bare name that is neither gets the list of built-ins and the nearest name.
pub fn scenario_source(arg: &Path) -> Result<ScenarioText, ScenarioError> {
    let bare = arg
        .to_str()
        .filter(|s| !s.is_empty() && !s.contains(['/', '\\', '.']));
    if let Some(name) = bare {
        if let Some(text) = builtins::scenario(name) {
            return Ok(ScenarioText {
                name: format!("{name} (built-in)"),
                base: Base::Builtin,
                text: text.to_string(),
            });
        }
        if !arg.exists() {
            return Err(unknown_scenario(name));
        }
    }
    ScenarioText::read(arg)
}

/// The error for a bare name that is neither a built-in nor a file: the built-ins, and the nearest one when it is
/// a plausible typo (normalised Damerau–Levenshtein similarity ≥ 0.6).
fn unknown_scenario(name: &str) -> ScenarioError {
    let names: Vec<&str> = builtins::SCENARIOS.iter().map(|(n, _)| *n).collect();
    let nearest = names
        .iter()
        .map(|n| (strsim::normalized_damerau_levenshtein(name, n), *n))
        .filter(|(score, _)| *score >= 0.6)
        .max_by(|a, b| a.0.total_cmp(&b.0));
    let hint = nearest.map_or(String::new(), |(_, n)| format!("did you mean `{n}`? "));
    ScenarioError::one(
        name.to_string(),
        format!(
            "no such built-in scenario or file: {hint}built-ins: {} (`ekfslam list`); a path such as `./{name}` or \
             `{name}.toml` names a file",
            names.join(", ")
        ),
    )
}

/// Loads and validates a scenario with `--seed`, `--steps` and `--set` applied (in that order).
pub fn load_scenario(
    arg: &Path,
    seed: Option<u64>,
    steps: Option<u64>,
    sets: &[Override],
) -> Result<Scenario, ScenarioError> {
    let source = scenario_source(arg)?;
    let mut overrides = Vec::new();
    if let Some(s) = seed {
        overrides.push(Override::flag("seed", &s.to_string()));
    }
    if let Some(n) = steps {
        overrides.push(Override::flag("steps", &n.to_string()));
    }
    overrides.extend_from_slice(sets);
    scenario::load(&source, &overrides)
}

/// Loads, validates and lowers a scenario: what every command runs.
pub fn load_config(
    arg: &Path,
    seed: Option<u64>,
    steps: Option<u64>,
    sets: &[Override],
) -> Result<RunConfig, AppError> {
    let s = load_scenario(arg, seed, steps, sets)?;
    lower::lower(&s).map_err(|error| AppError::Lower {
        file: arg.display().to_string(),
        error,
    })
}

/// A set-up error, named after the scenario it came from.
pub fn setup_error(scenario: &Path, error: SourceError) -> AppError {
    AppError::Setup {
        file: scenario.display().to_string(),
        error,
    }
}

/// How many steps `validate` runs to check that the filter starts: a filter that cannot start (a singular assumed
/// noise, an absurd prior) fails in its first updates, while a run that works is cheap to start.
pub const VALIDATE_STEPS: u64 = 20;

/// Checks scenario files: one result per file. Each is loaded, lowered, set up and run for
/// [`VALIDATE_STEPS`] steps without recording, so that what only a run would find is found here.
pub fn validate(paths: &[PathBuf]) -> Vec<(PathBuf, Result<(), AppError>)> {
    paths.iter().map(|p| (p.clone(), validate_one(p))).collect()
}

fn validate_one(path: &Path) -> Result<(), AppError> {
    let cfg = load_config(path, None, None, &[])?;
    let mut source = make_source(&cfg, cfg.seed).map_err(|e| setup_error(path, e))?;
    let options = RunOptions {
        max_steps: cfg.steps.min(VALIDATE_STEPS),
        recorder: None,
        progress: None,
    };
    match runner::run(&cfg, source.as_mut(), options) {
        Ok(_) => Ok(()),
        Err(error) => Err(AppError::Start {
            file: path.display().to_string(),
            steps: VALIDATE_STEPS,
            error,
            warnings: cfg.warnings.iter().map(|w| format!(" ({w})")).collect(),
        }),
    }
}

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
    fn new(t: &Timing, recording: bool, wall: std::time::Duration) -> Self {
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

/// What `ekfslam run` is asked to do.
pub struct RunRequest {
    pub scenario: PathBuf,
    pub seed: Option<u64>,
    pub steps: Option<u64>,
    pub sets: Vec<Override>,
    pub out: Option<PathBuf>,
    /// `None`: the default, an `.rrd` file beside the outputs (or in the current folder without `--out`).
    pub sink: Option<rec::Sink>,
    /// Do not record at all (`--no-record`).
    pub no_record: bool,
    /// Show a progress bar (total and ETA) on stderr when it is a terminal.
    pub progress: bool,
}

/// What `ekfslam run` produced.
pub struct RunOutcome {
    pub summary: Summary,
    pub timing: TimingReport,
    pub rrd: Option<PathBuf>,
    pub files: Vec<PathBuf>,
    /// The recording failed after the run (a viewer that went away): the results are complete and written, the
    /// caller reports this after the summary.
    pub recording_error: Option<rec::RecorderError>,
    /// Things about the output the user should know (an older recording left beside new results), one line each.
    pub notes: Vec<String>,
}

/// The files a command reads, which it must never overwrite: the scenario file and its data files (a UTIAS
/// folder's files).
pub fn input_files(scenario: &Path, cfg: &RunConfig) -> Vec<PathBuf> {
    let mut files = vec![scenario.to_path_buf()];
    match &cfg.source {
        lower::SourceConfig::Freiburg(f) => {
            for d in std::iter::once(&f.sensor_data).chain(&f.world) {
                if let lower::DataFile::Path(p) = d {
                    files.push(p.clone());
                }
            }
        }
        lower::SourceConfig::Utias(u) => {
            if let Ok(entries) = std::fs::read_dir(&u.dir) {
                files.extend(entries.flatten().map(|e| e.path()));
            }
        }
        lower::SourceConfig::Sim(_) => {}
    }
    files
}

/// Where a command's results go, settled before its work starts (so a refused target costs nothing): the
/// recording's sink ([`resolve_sink`]), refused when it would replace one of the command's inputs or a non-regular
/// file, and the output folder, created and locked, whose files never replace an input either.
pub fn prepare_outputs(
    scenario: &Path,
    cfg: &RunConfig,
    asked: Option<&rec::Sink>,
    out: Option<&Path>,
    no_record: bool,
    default_file: Option<PathBuf>,
) -> Result<(Option<rec::Sink>, Option<ResultFiles>), AppError> {
    let sink = resolve_sink(asked, out, no_record, default_file);
    let inputs = input_files(scenario, cfg);
    if let Some(rec::Sink::Save(path)) = &sink {
        output::check_target(path, &inputs)?;
    }
    let files = match out {
        Some(dir) => Some(ResultFiles::create(dir)?.protecting(inputs)),
        None => None,
    };
    Ok((sink, files))
}

/// Runs one scenario: validation first (nothing is written for a bad scenario), then the run, then the files.
pub fn run(req: &RunRequest) -> Result<RunOutcome, AppError> {
    let cfg = load_config(&req.scenario, req.seed, req.steps, &req.sets)?;
    let mut source = make_source(&cfg, cfg.seed).map_err(|e| setup_error(&req.scenario, e))?;
    let (sink, mut files) = prepare_outputs(
        &req.scenario,
        &cfg,
        req.sink.as_ref(),
        req.out.as_deref(),
        req.no_record,
        Some(PathBuf::from(format!("{}.rrd", cfg.name))),
    )?;
    let mut notes = Vec::new();
    if let (None, Some(dir)) = (&sink, &req.out) {
        let old = dir.join(format!("{}.rrd", cfg.name));
        if old.is_file() {
            notes.push(format!(
                "{} is from an earlier run: this one was not recorded (--no-record)",
                old.display()
            ));
        }
    }
    let started = std::time::Instant::now();
    let mut _partial = None;
    let mut recorder = match &sink {
        Some(sink) => {
            let r =
                rec::Recorder::open("ekfslam", &format!("{}-seed{}", cfg.name, cfg.seed), sink)?;
            _partial = r.partial_path().map(output::register_partial);
            r.set_recording_name(&format!(
                "{} · seed {} · {}",
                cfg.name, cfg.seed, cfg.filter.kind
            ))?;
            Some(r)
        }
        None => None,
    };
    let bar = step_bar(cfg.steps, req.progress);
    let tick = |k: u64| bar.set_position(k);
    let result = runner::run(
        &cfg,
        source.as_mut(),
        RunOptions {
            max_steps: cfg.steps,
            recorder: recorder.as_mut(),
            progress: Some(&tick),
        },
    )?;
    bar.finish_and_clear();
    let summary = Summary {
        scenario: cfg.name.clone(),
        seed: cfg.seed,
        source: cfg.source_name().to_string(),
        totals: result.metrics.totals.clone(),
        dataset_notes: source.notes(),
        warnings: cfg.warnings.clone(),
        version: VERSION,
    };
    // A file recording is completed at `finish` (the recorder's thread sends its last columns, Rerun encodes
    // them and writes the footer, the file is synced): that wait belongs to the recording time. It runs on a
    // thread of its own while the other result files are written (each synced too), and is joined before any
    // error is returned, so the command never ends with the recording half-written.
    let recording = recorder.is_some();
    let mut run_timing = result.timing;
    let (written, finished) = std::thread::scope(|scope| {
        let finishing = recorder.map(|r| {
            std::thread::Builder::new()
                .name("ekfslam_finish".into())
                .spawn_scoped(scope, move || {
                    let t = std::time::Instant::now();
                    (r.finish(), t.elapsed())
                })
        });
        let written = match files.as_mut() {
            Some(f) => write_run_files(f, &cfg, &result, &summary),
            None => Ok(()),
        };
        let finished = finishing.map(|spawned| match spawned {
            Ok(handle) => handle.join().unwrap_or_else(|_| {
                let panicked = rec::RecorderError::Worker("the recording thread panicked".into());
                (Err(panicked), std::time::Duration::ZERO)
            }),
            // The recorder went with the closure: dropped, it removed its partial file.
            Err(e) => (
                Err(rec::RecorderError::Worker(format!(
                    "could not start the thread finishing the recording: {e}"
                ))),
                std::time::Duration::ZERO,
            ),
        });
        (written, finished)
    });
    let (rrd, recording_error) = match finished {
        Some((finished, took)) => {
            run_timing.recording += took;
            match finished {
                Ok(rrd) => (rrd, None),
                Err(e) => (None, Some(e)),
            }
        }
        None => (None, None),
    };
    written?;
    let timing = TimingReport::new(&run_timing, recording, started.elapsed());
    let files = match files {
        Some(mut f) => {
            f.json("timing.json", &timing)?;
            f.into_paths()
        }
        None => Vec::new(),
    };
    Ok(RunOutcome {
        summary,
        timing,
        rrd,
        files,
        recording_error,
        notes,
    })
}

/// A run's result files other than `timing.json` (which waits for the recording to be finished).
fn write_run_files(
    f: &mut ResultFiles,
    cfg: &RunConfig,
    result: &RunResult,
    summary: &Summary,
) -> Result<(), AppError> {
    f.text("scenario.toml", &cfg.scenario_toml)?;
    f.csv("steps.csv", &result.metrics.rows)?;
    f.csv("landmarks.csv", &result.metrics.totals.landmark_report)?;
    f.text("estimate.tum", &crate::tum::estimate(&result.metrics.rows))?;
    if let Some(truth) = crate::tum::truth(&result.metrics.rows) {
        f.text("truth.tum", &truth)?;
    }
    f.json("summary.json", summary)?;
    Ok(())
}

/// A bar of `steps` steps with the rate and ETA, drawn on stderr only when it is a terminal (indicatif's rule).
fn step_bar(steps: u64, show: bool) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(steps);
    let style =
        indicatif::ProgressStyle::with_template("{bar:40} step {pos}/{len}  {rate}  ETA {eta}")
            .map(|s| {
                s.with_key(
                    "rate",
                    |state: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                        let _ = write!(w, "{:.0} steps/s", state.per_sec());
                    },
                )
            })
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    bar
}

/// Where a recording goes: the sink asked for; else `default_file` inside `--out` (or as it is without `--out`,
/// when there is one); nothing with `--no-record`.
pub fn resolve_sink(
    asked: Option<&rec::Sink>,
    out: Option<&Path>,
    no_record: bool,
    default_file: Option<PathBuf>,
) -> Option<rec::Sink> {
    match (asked, out, default_file) {
        _ if no_record => None,
        (Some(sink), _, _) => Some(sink.clone()),
        (None, Some(dir), Some(f)) => Some(rec::Sink::Save(dir.join(f))),
        (None, None, Some(f)) => Some(rec::Sink::Save(f)),
        (None, _, None) => None,
    }
}

/// The human-readable summary table.
pub fn format_summary(s: &Summary, t: &TimingReport) -> String {
    let f = |v: Option<f64>, unit: &str| v.map_or("—".to_string(), |v| format!("{v:.4}{unit}"));
    let t_ = &s.totals;
    let mut out = String::new();
    let mut line = |k: &str, v: String| out.push_str(&format!("  {k:<28} {v}\n"));
    line(
        "scenario",
        format!("{} (seed {}, {})", s.scenario, s.seed, s.source),
    );
    line("steps", t_.steps.to_string());
    line("pose RMSE", f(t_.pose_rmse_m, " m"));
    line("heading RMSE", f(t_.heading_rmse_rad, " rad"));
    line(
        "landmark MAE (x, y)",
        t_.landmark_mae_m
            .map_or("—".into(), |[x, y]| format!("({x:.4}, {y:.4}) m")),
    );
    line("landmark RMSE", f(t_.landmark_rmse_m, " m"));
    let fr = &t_.frame;
    line(
        "landmark RMSE, SE(2)-aligned",
        match (
            fr.landmark_rmse_aligned_m,
            fr.landmark_alignment_rotation_deg,
        ) {
            (Some(r), Some(a)) => format!("{r:.4} m (rotation {a:.2}°)"),
            _ => "—".into(),
        },
    );
    line("ATE", f(fr.ate_m, " m"));
    line("ATE, SE(2)-aligned", f(fr.ate_aligned_m, " m"));
    line("landmarks mapped", t_.landmarks_mapped.to_string());
    line("final pose NEES (3 dof)", f(t_.final_pose_nees, ""));
    line(
        "pose NEES (3 dof)",
        format!(
            "mean {}, median {}",
            f(t_.mean_pose_nees, ""),
            f(t_.median_pose_nees, "")
        ),
    );
    line(
        "NIS per observation (2 dof)",
        format!(
            "mean {}, median {}",
            f(t_.mean_nis_per_observation, ""),
            f(t_.median_nis_per_observation, "")
        ),
    );
    line("observations used", t_.observations_used.to_string());
    line(
        "observations rejected",
        t_.observations_rejected.to_string(),
    );
    line("steps with a bump", t_.bumps.to_string());
    if let Some(a) = &t_.association {
        line(
            "association",
            format!(
                "{}: {} correct, {} wrong ({} per 1000 obs.), {} missed re-obs.",
                a.method,
                a.pairings_correct,
                a.pairings_wrong,
                a.wrong_per_1000.map_or("—".into(), |w| format!("{w:.2}")),
                a.missed_reobservations
            ),
        );
        line(
            "clutter / map faults",
            format!(
                "{} clutter accepted ({} paired), {} adopted, {} spurious ({} confirmed in the run), {} duplicate",
                a.clutter_accepted,
                a.clutter_paired,
                a.clutter_slots_adopted,
                a.spurious_landmarks,
                a.spurious_confirmed,
                a.duplicate_landmarks
            ),
        );
        line(
            "GOSPA (c, p)",
            match (a.gospa, a.gospa_localisation, a.gospa_missed, a.gospa_false) {
                (Some(g), Some(l), Some(m), Some(fa)) => format!(
                    "{g:.4} (c {} m, p {}; loc {l:.4} + missed {m:.4} + false {fa:.4})",
                    a.gospa_cutoff, a.gospa_order
                ),
                _ => "—".into(),
            },
        );
        if a.jcbb_nodes_max > 0 {
            line(
                "JCBB nodes",
                format!(
                    "at most {} per scan; budget ran out in {} scan(s)",
                    a.jcbb_nodes_max, a.jcbb_budget_exhausted_scans
                ),
            );
        }
    }
    if let Some(u) = t.update_s_per_scan {
        line("filter update per scan", format!("{:.3} ms", 1e3 * u));
    }
    if t_.map_nees_failures + t_.nis_failures > 0 {
        line(
            "failed factorisations",
            format!(
                "map NEES at {} steps, NIS at {} steps (left out)",
                t_.map_nees_failures, t_.nis_failures
            ),
        );
    }
    if let Some(c) = &fr.label_check {
        line(
            "label check",
            format!("{} suspect label(s)", c.suspects.len()),
        );
        for s in &c.suspects {
            out.push_str(&format!("    {}\n", s.message));
        }
        let score = |s: &crate::landmarks::MapScoreReport| {
            format!(
                "{} landmarks: {:.4} m absolute, {} aligned",
                s.landmarks,
                s.absolute_rmse_m,
                s.aligned_rmse_m.map_or("—".into(), |a| format!("{a:.4} m"))
            )
        };
        out.push_str(&format!(
            "  {:<28} {}\n",
            "map as labelled",
            score(&c.as_labelled)
        ));
        out.push_str(&format!(
            "  {:<28} {}\n",
            "map, suspects set aside",
            score(&c.suspects_set_aside)
        ));
    }
    let mut line = |k: &str, v: String| out.push_str(&format!("  {k:<28} {v}\n"));
    if !s.dataset_notes.is_empty() {
        line(
            "data-set notes",
            format!("{} (listed in summary.json)", s.dataset_notes.len()),
        );
    }
    for w in &s.warnings {
        line("warning", w.clone());
    }
    let per_step = if t.recording_enabled {
        format!(
            "{:.1} µs ({:.1} µs with recording)",
            t.step_s_without_recording * 1e6,
            t.step_s_with_recording * 1e6
        )
    } else {
        format!("{:.1} µs (not recorded)", t.step_s_without_recording * 1e6)
    };
    line("time per step", per_step);
    out
}

/// The per-landmark table (the rows of `landmarks.csv`), for stdout.
pub fn format_landmarks(s: &Summary) -> String {
    let o = |v: Option<f64>, p: usize| v.map_or("—".to_string(), |v| format!("{v:.p$}"));
    let mut out = format!(
        "  {:>5} {:>17} {:>17} {:>8} {:>8} {:>8} {:>5} {:>7}\n",
        "id", "surveyed", "estimate", "σx,σy", "error", "NEES", "obs", "NIS"
    );
    for r in &s.totals.landmark_report {
        let surveyed = match (r.true_x, r.true_y) {
            (Some(x), Some(y)) => format!("({x:.3}, {y:.3})"),
            _ => "—".into(),
        };
        out.push_str(&format!(
            "  {:>5} {:>17} {:>17} {:>8} {:>8} {:>8} {:>5} {:>7}\n",
            r.id,
            surveyed,
            format!("({:.3}, {:.3})", r.est_x, r.est_y),
            format!(
                "{:.3},{:.3}",
                r.cov_xx.max(0.0).sqrt(),
                r.cov_yy.max(0.0).sqrt()
            ),
            o(r.error_m, 3),
            o(r.nees, 2),
            r.observations,
            o(r.mean_nis_per_observation, 2)
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The recording is finished on a thread of its own while the result files are written: a result file that
    /// cannot be written fails the run only once that thread is joined, so no `.partial` recording is left
    /// behind and the `.rrd` beside the results is complete.
    #[test]
    fn a_result_file_that_cannot_be_written_fails_the_run_after_the_recording_is_finished() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        std::fs::create_dir_all(out.join("steps.csv").join("in_the_way")).unwrap();
        let req = RunRequest {
            scenario: PathBuf::from("square"),
            seed: None,
            steps: Some(300),
            sets: Vec::new(),
            out: Some(out.clone()),
            sink: None,
            no_record: false,
            progress: false,
        };
        let Err(e) = run(&req) else {
            panic!("steps.csv is a folder: the run must fail");
        };
        assert!(matches!(e, AppError::Output(_)), "{e}");
        assert!(error_message(&e).contains("steps.csv"), "{e}");
        let left: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|entry| entry.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert!(
            !left.iter().any(|name| name.ends_with(".partial")),
            "{left:?}"
        );
        let rrd = std::fs::metadata(out.join("square.rrd")).expect("the recording was finished");
        assert!(rrd.len() > 0);
        assert!(!out.join("timing.json").exists(), "{left:?}");
    }

    /// Issue 14: filter failures printed their cause twice ("filter failed: X: X").
    #[test]
    fn an_error_prints_each_cause_once() {
        let filter = ekfslam_ekf::FilterError::NotPositiveDefinite {
            step: 2,
            landmark: Some(2),
        };
        let text = filter.to_string();
        let e = AppError::Run(RunError::Filter(filter));
        let m = error_message(&e);
        assert_eq!(m.matches(&text).count(), 1, "{m}");
        assert!(m.starts_with("filter failed: "), "{m}");
        // A cause the message does not hold is kept.
        let io = OutputError {
            path: "x".into(),
            message: "m".into(),
        };
        assert_eq!(error_message(&io), "cannot write x: m");
    }

    /// Issue 14: scenarios whose filter cannot start (a singular assumed sensor noise with a noisy world, an
    /// absurd prior) validated and were found only by `run`.
    #[test]
    fn validate_runs_the_first_steps_and_reports_a_filter_that_cannot_start() {
        let dir = tempfile::tempdir().unwrap();
        let zero = builtins::scenario("square")
            .unwrap()
            .replace("sigma_range = 0.01", "sigma_range = 0.0")
            .replace("sigma_range_per_m = 0.03", "sigma_range_per_m = 0.0")
            .replace("sigma_bearing_deg = 2.0", "sigma_bearing_deg = 0.0");
        let path = dir.path().join("zero.toml");
        std::fs::write(&path, zero).unwrap();
        let results = validate(std::slice::from_ref(&path));
        let e = results[0].1.as_ref().expect_err("refused").to_string();
        assert!(
            e.contains("zero.toml: the run fails in its first 20 steps"),
            "{e}"
        );
        assert!(e.contains("not positive definite"), "{e}");
        assert!(
            e.contains("noise-free measurement component"),
            "the warning says why: {e}"
        );
        assert!(validate(&[PathBuf::from("square")])[0].1.is_ok());
    }

    #[test]
    fn the_sink_is_the_one_asked_for_else_a_file_beside_the_results_else_none() {
        let f = || Some(PathBuf::from("x.rrd"));
        let out = Path::new("out");
        let spawn = rec::Sink::Spawn;
        assert_eq!(
            resolve_sink(Some(&spawn), Some(out), false, f()),
            Some(rec::Sink::Spawn)
        );
        assert_eq!(
            resolve_sink(None, Some(out), false, f()),
            Some(rec::Sink::Save(PathBuf::from("out/x.rrd")))
        );
        assert_eq!(
            resolve_sink(None, None, false, f()),
            Some(rec::Sink::Save(PathBuf::from("x.rrd")))
        );
        assert_eq!(resolve_sink(None, Some(out), false, None), None);
        assert_eq!(
            resolve_sink(Some(&spawn), Some(out), true, f()),
            None,
            "--no-record wins"
        );
    }

    #[test]
    fn a_bare_builtin_name_wins_over_a_folder_of_that_name_and_a_path_reads_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let folder = dir.path().join("square");
        std::fs::create_dir(&folder).unwrap();
        // A bare name is the built-in whatever the current folder holds; a path is a file (here a folder: an error).
        assert_eq!(
            scenario_source(Path::new("square")).unwrap().base,
            Base::Builtin
        );
        assert!(scenario_source(&folder).is_err());
        let file = dir.path().join("mine.toml");
        std::fs::write(&file, "name = \"x\"").unwrap();
        assert!(matches!(scenario_source(&file).unwrap().base, Base::Dir(_)));
    }

    #[test]
    fn a_typo_gets_the_builtins_and_the_nearest_name() {
        let e = scenario_source(Path::new("sqare")).unwrap_err().to_string();
        assert!(e.contains("did you mean `square`?"), "{e}");
        assert!(e.contains("loop_closure") && e.contains("freiburg"), "{e}");
        let e = scenario_source(Path::new("zzzzzzzz"))
            .unwrap_err()
            .to_string();
        assert!(!e.contains("did you mean"), "{e}");
    }

    #[test]
    fn a_builtin_name_loads_the_embedded_scenario() {
        let s = scenario_source(Path::new("freiburg")).unwrap();
        assert_eq!(s.base, Base::Builtin);
        assert_eq!(s.name, "freiburg (built-in)");
        let cfg = load_config(Path::new("freiburg"), None, Some(3), &[]).unwrap();
        let lower::SourceConfig::Freiburg(f) = &cfg.source else {
            panic!("a freiburg source")
        };
        assert!(
            matches!(&f.sensor_data, lower::DataFile::Embedded { name, .. }
            if name == "builtin:data/freiburg/sensor_data.dat")
        );
        assert!(scenario_source(Path::new("no_such_scenario")).is_err());
    }
}
