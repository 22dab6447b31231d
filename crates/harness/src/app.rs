//! The commands behind the binary: `validate`, `list`, `run`. The binary only parses arguments and prints.

use std::path::{Path, PathBuf};

use ekfslam_recorder as rec;
use serde::Serialize;

use crate::builtins;
use crate::lower::{self, LowerError, RunConfig};
use crate::metrics::Totals;
use crate::output::{OutputError, ResultFiles};
use crate::runner::{self, RunError, RunOptions, Timing};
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
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error(transparent)]
    Recorder(#[from] rec::RecorderError),
    #[error(transparent)]
    Mc(#[from] crate::mc::McError),
    #[error(transparent)]
    Export(#[from] crate::export::ExportError),
    #[error(transparent)]
    Calibrate(#[from] crate::calibrate::CalibrateError),
}

/// Reads a scenario from a file, or a built-in one by name when no such file exists.
pub fn scenario_source(arg: &Path) -> Result<ScenarioText, ScenarioError> {
    let builtin = arg.to_str().and_then(builtins::scenario);
    if let (false, Some(text)) = (arg.exists(), builtin) {
        return Ok(ScenarioText {
            name: format!("{} (built-in)", arg.display()),
            base: Base::Builtin,
            text: text.to_string(),
        });
    }
    ScenarioText::read(arg)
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

/// Checks scenario files: one result per file.
pub fn validate(paths: &[PathBuf]) -> Vec<(PathBuf, Result<(), AppError>)> {
    paths
        .iter()
        .map(|p| {
            let r = load_config(p, None, None, &[]).and_then(|cfg| {
                make_source(&cfg, cfg.seed)
                    .map(|_| ())
                    .map_err(|e| setup_error(p, e))
            });
            (p.clone(), r)
        })
        .collect()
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
    /// `filter.update` (association, correction, landmark management) per step with observations, seconds.
    pub update_s_per_scan: Option<f64>,
    pub version: &'static str,
}

impl TimingReport {
    fn new(t: &Timing, recording: bool) -> Self {
        let n = t.steps.max(1) as f64;
        Self {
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
}

/// What `ekfslam run` produced.
pub struct RunOutcome {
    pub summary: Summary,
    pub timing: TimingReport,
    pub rrd: Option<PathBuf>,
    pub files: Vec<PathBuf>,
}

/// Runs one scenario: validation first (nothing is written for a bad scenario), then the run, then the files.
pub fn run(req: &RunRequest, progress: Option<&dyn Fn(u64)>) -> Result<RunOutcome, AppError> {
    let cfg = load_config(&req.scenario, req.seed, req.steps, &req.sets)?;
    let mut source = make_source(&cfg, cfg.seed).map_err(|e| setup_error(&req.scenario, e))?;
    let default = Some(PathBuf::from(format!("{}.rrd", cfg.name)));
    let sink = resolve_sink(
        req.sink.as_ref(),
        req.out.as_deref(),
        req.no_record,
        default,
    );
    let files = req.out.as_deref().map(ResultFiles::create).transpose()?;
    let mut recorder = match &sink {
        Some(sink) => {
            let r =
                rec::Recorder::open("ekfslam", &format!("{}-seed{}", cfg.name, cfg.seed), sink)?;
            r.set_recording_name(&format!(
                "{} · seed {} · {}",
                cfg.name, cfg.seed, cfg.filter.kind
            ))?;
            Some(r)
        }
        None => None,
    };
    let result = runner::run(
        &cfg,
        source.as_mut(),
        RunOptions {
            max_steps: cfg.steps,
            recorder: recorder.as_mut(),
            progress,
        },
    )?;
    let summary = Summary {
        scenario: cfg.name.clone(),
        seed: cfg.seed,
        source: cfg.source_name().to_string(),
        totals: result.metrics.totals.clone(),
        dataset_notes: source.notes(),
        warnings: cfg.warnings.clone(),
        version: VERSION,
    };
    // A file recording is written at `finish` (buffered columns): its cost belongs to the recording time.
    let recording = recorder.is_some();
    let mut run_timing = result.timing;
    let rrd = match recorder {
        Some(r) => {
            let t = std::time::Instant::now();
            let rrd = r.finish()?;
            run_timing.recording += t.elapsed();
            rrd
        }
        None => None,
    };
    let timing = TimingReport::new(&run_timing, recording);
    let files = match files {
        Some(mut f) => {
            f.text("scenario.toml", &cfg.scenario_toml)?;
            f.csv("steps.csv", &result.metrics.rows)?;
            f.csv("landmarks.csv", &result.metrics.totals.landmark_report)?;
            f.json("summary.json", &summary)?;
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
    })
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
    line("mean pose NEES", f(t_.mean_pose_nees, ""));
    line("mean NIS (2 dof)", f(t_.mean_nis, ""));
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
            o(r.mean_nis, 2)
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn a_builtin_name_loads_the_embedded_scenario_unless_a_file_of_that_name_exists() {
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
