//! What a study is asked to do, and what makes a study impossible: its size, threads and confidence; the run seeds.

use ekfslam_eval::verdict::StudyDesign;
use ekfslam_harness::output::OutputError;
use ekfslam_harness::recorder::RecorderError;
use ekfslam_harness::runner::RunError;
use ekfslam_harness::source::SetupError;
use ekfslam_scenario::RunConfig;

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
    #[error(transparent)]
    Setup(#[from] SetupError),
    /// One run failed; the study stops (its statistics would describe only the runs that did not fail).
    #[error("run {run} (seed {seed}; `ekfslam run … --seed {seed}` repeats it): {error}")]
    Run {
        run: usize,
        seed: u64,
        error: RunError,
    },
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error(transparent)]
    Recorder(#[from] RecorderError),
    #[error("the verdict: {0}")]
    Verdict(ekfslam_eval::EvalError),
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

pub use ekfslam_eval::chi2::DEFAULT_CONFIDENCE;

/// The size and the judgement of a study: `--runs`, `--threads`, `--confidence`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Study {
    /// Independent runs M; run `i` has the seed [`run_seed`]`(base, i)`.
    pub runs: usize,
    /// Worker threads (`None`: one per core). Results do not depend on it.
    pub threads: Option<usize>,
    /// Confidence of the two-sided χ² bounds and of the verdict (α = 1 − confidence), in (0.5, 1).
    pub confidence: f64,
}

impl Study {
    /// Whether this study of `cfg` can be carried out and give a verdict that means something.
    pub fn check(&self, cfg: &RunConfig) -> Result<(), McError> {
        check_study(cfg, self.runs, self.confidence)?;
        check_threads(self.threads)
    }

    /// The verdict's design of this study of `cfg`: its runs, steps and confidence, the four statistics judged
    /// together.
    pub fn design(&self, cfg: &RunConfig) -> Result<StudyDesign, McError> {
        StudyDesign::new(self.runs, cfg.steps, self.confidence, 4).map_err(McError::Verdict)
    }

    /// The study's worker threads.
    pub fn pool(&self) -> Result<rayon::ThreadPool, McError> {
        Ok(rayon::ThreadPoolBuilder::new()
            .num_threads(self.threads.unwrap_or(0))
            .build()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
