//! `ekfslam run`: one scenario, simulated or replayed, through one filter; its result files and recording.

mod summary;
mod text;

pub use summary::{Summary, TimingReport};
pub use text::{format_landmarks, format_summary};

use std::path::PathBuf;

use ekfslam_ekf as ekf;
use ekfslam_recorder as rec;
use ekfslam_results::files as name;
use ekfslam_scenario::RunConfig;

use crate::VERSION;
use crate::destination::Outputs;
use crate::filter::{FilterFactory, FilterStart};
use crate::output::{self, OutputError, ResultFiles};
use crate::progress;
use crate::runner::{self, RunError, RunOptions, RunResult};
use crate::source::{SetupError, open_source};

/// Why `ekfslam run` failed.
#[derive(Debug, thiserror::Error)]
pub enum RunCommandError {
    #[error(transparent)]
    Setup(#[from] SetupError),
    #[error(transparent)]
    Run(#[from] RunError),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error(transparent)]
    Recorder(#[from] rec::RecorderError),
}

impl From<ekf::FilterError> for RunCommandError {
    fn from(e: ekf::FilterError) -> Self {
        Self::Run(RunError::Filter(e))
    }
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

/// Runs one scenario with the filter `filter` makes: the source and the filter are set up first (nothing is
/// written for a scenario that cannot start), then the run, then the files.
pub fn run(
    cfg: &RunConfig,
    filter: &dyn FilterFactory,
    req: &Outputs,
) -> Result<RunOutcome, RunCommandError> {
    let mut source = open_source(cfg, cfg.seed)?;
    let start = FilterStart::new(cfg, source.initial_pose(), 0, cfg.seed);
    let estimator = runner::start_filter(filter, &start)?;
    let (sink, mut files) = req.prepare(cfg, Some(PathBuf::from(format!("{}.rrd", cfg.name))))?;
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
    // Registered before the recorder creates it, so that a signal arriving in between still removes it.
    let _partial = match &sink {
        Some(rec::Sink::Save(path)) => rec::partial_path(path)
            .ok()
            .map(|p| output::register_partial(&p)),
        _ => None,
    };
    let mut recorder = match &sink {
        Some(sink) => {
            let r =
                rec::Recorder::open("ekfslam", &format!("{}-seed{}", cfg.name, cfg.seed), sink)?;
            r.set_recording_name(&format!(
                "{} · seed {} · {}",
                cfg.name,
                cfg.seed,
                filter.name()
            ))?;
            Some(r)
        }
        None => None,
    };
    let bar = progress::steps(cfg.steps, req.progress);
    let tick = |k: u64| bar.set_position(k);
    let result = runner::run(
        cfg,
        source.as_mut(),
        estimator,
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
        version: VERSION.to_string(),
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
            Some(f) => write_run_files(f, cfg, &result, &summary),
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
    let timing = summary::timing_report(&run_timing, recording, started.elapsed());
    let files = match files {
        Some(mut f) => {
            f.json(name::TIMING, &timing)?;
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
) -> Result<(), OutputError> {
    f.text(name::SCENARIO, &cfg.scenario_toml())?;
    f.csv(name::STEPS, &result.metrics.rows)?;
    f.csv(name::LANDMARKS, &result.metrics.totals.landmark_report)?;
    f.text(
        name::ESTIMATE_TUM,
        &crate::tum::estimate(&result.metrics.rows),
    )?;
    if let Some(truth) = crate::tum::truth(&result.metrics.rows) {
        f.text(name::TRUTH_TUM, &truth)?;
    }
    f.json(name::SUMMARY, summary)?;
    Ok(())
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
        let cfg = ekfslam_scenario::load_config(
            std::path::Path::new("square"),
            &ekfslam_scenario::locate::overrides(None, Some(300), &[]),
        )
        .unwrap();
        let req = Outputs {
            out: Some(out.clone()),
            ..Outputs::default()
        };
        let Err(e) = run(&cfg, &crate::filter::configured(&cfg), &req) else {
            panic!("steps.csv is a folder: the run must fail");
        };
        assert!(matches!(e, RunCommandError::Output(_)), "{e}");
        assert!(crate::error_message(&e).contains("steps.csv"), "{e}");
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
}
