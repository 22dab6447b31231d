//! `ekfslam validate`: a scenario is checked by loading it and running its first steps, so that what only a run
//! would find (a filter that cannot start) is found here.

use std::path::{Path, PathBuf};

use ekfslam_scenario::{ConfigError, load_config};

use crate::filter::configured;
use crate::runner::{self, RunError, RunOptions};
use crate::source::{SetupError, open_source};

/// How many steps `validate` runs to check that the filter starts: a filter that cannot start (a singular assumed
/// noise, an absurd prior) fails in its first updates, while a run that works is cheap to start.
pub const VALIDATE_STEPS: u64 = 20;

/// Why a scenario does not validate.
#[derive(Debug, thiserror::Error)]
pub enum ValidateError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// The scenario loads, but its first steps fail (the filter cannot start).
    #[error("{file}: the run fails in its first {steps} steps: {error}{warnings}")]
    Start {
        file: String,
        steps: u64,
        error: RunError,
        warnings: String,
    },
}

/// Checks scenario files: one result per file. Each is loaded, lowered, set up and run for [`VALIDATE_STEPS`]
/// steps without recording.
pub fn validate(paths: &[PathBuf]) -> Vec<(PathBuf, Result<(), ValidateError>)> {
    paths.iter().map(|p| (p.clone(), validate_one(p))).collect()
}

fn validate_one(path: &Path) -> Result<(), ValidateError> {
    let cfg = load_config(path, &[])?;
    let mut source = open_source(&cfg, cfg.seed)?;
    let options = RunOptions {
        max_steps: cfg.steps.min(VALIDATE_STEPS),
        recorder: None,
        progress: None,
    };
    let ran = runner::run_filter(
        &cfg,
        source.as_mut(),
        &configured(&cfg),
        (0, cfg.seed),
        options,
    );
    match ran {
        Ok(_) => Ok(()),
        Err(error) => Err(ValidateError::Start {
            file: path.display().to_string(),
            steps: VALIDATE_STEPS,
            error,
            warnings: cfg.warnings.iter().map(|w| format!(" ({w})")).collect(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: scenarios whose filter cannot start (a singular assumed sensor noise with a noisy world, an
    /// absurd prior) validated and were found only by `run`.
    #[test]
    fn validate_runs_the_first_steps_and_reports_a_filter_that_cannot_start() {
        let dir = tempfile::tempdir().unwrap();
        let zero = ekfslam_scenario::builtins::scenario("square")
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
}
