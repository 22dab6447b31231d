//! Sources of controls and observations for the runner: the simulator, or a recorded data set. The runner and the
//! filter cannot tell them apart; only the truth they carry differs (a data set may have no trajectory truth).

mod dataset;
mod simulated;
mod step;

pub use dataset::{FreiburgSource, UtiasSource};
pub use simulated::SimSource;
pub use step::{Sighting, Source, SourceError, StepInput};

use ekfslam_scenario::{RunConfig, SourceConfig};

/// The source a run configuration names, for a given seed (a Monte-Carlo run's, or the configuration's own).
pub fn make_source(cfg: &RunConfig, seed: u64) -> Result<Box<dyn Source>, SourceError> {
    match &cfg.source {
        SourceConfig::Sim(setup) => Ok(Box::new(SimSource::new(setup, seed)?)),
        SourceConfig::Freiburg(f) => Ok(Box::new(FreiburgSource::open(f, cfg.dt)?)),
        SourceConfig::Utias(u) => Ok(Box::new(UtiasSource::open(u)?)),
    }
}

/// A source that cannot be set up, named after the scenario it came from.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {error}")]
pub struct SetupError {
    /// The scenario as the user named it.
    pub file: String,
    pub error: SourceError,
}

/// [`make_source`], its error named after the scenario.
pub fn open_source(cfg: &RunConfig, seed: u64) -> Result<Box<dyn Source>, SetupError> {
    make_source(cfg, seed).map_err(|error| SetupError {
        file: cfg.origin.display().to_string(),
        error,
    })
}
