//! The filter seam: the runner drives any [`ekf::SlamFilter`], made once per run by the [`FilterFactory`] a command is
//! handed. The built-in variants are one factory among others ([`Builtin`]); a filter that lives outside the
//! workspace's variant list — a test double, another process, a Python object — implements the same trait and needs
//! no change here. What a factory is told ([`FilterStart`]) is what the scenario lets every filter assume, never the
//! truth.

use ekfslam_ekf as ekf;
use ekfslam_scenario::RunConfig;
use nalgebra::Vector3;

/// What a filter starts a run with.
#[derive(Clone, Copy, Debug)]
pub struct FilterStart<'a> {
    /// The run's configuration: the filter's assumed noise (`cfg.filter`, `cfg.sensor_noise`), time step, sensor.
    pub cfg: &'a RunConfig,
    /// The prior mean `[x, y, θ]` (radians): the scenario's, or the one the source knows (a log's first true pose).
    pub initial_pose: [f64; 3],
    /// The run's index in its study (0 for a single run) and its seed, so that a failure can name them.
    pub run: usize,
    pub seed: u64,
}

impl<'a> FilterStart<'a> {
    /// The start of run `run` with `seed`, from the prior the source gives (`source_pose`, when it knows one) or the
    /// scenario's.
    pub fn new(cfg: &'a RunConfig, source_pose: Option<[f64; 3]>, run: usize, seed: u64) -> Self {
        Self {
            cfg,
            initial_pose: source_pose.unwrap_or(cfg.filter.initial_pose),
            run,
            seed,
        }
    }
}

/// Makes the filter of each run. `Sync`: a study starts its runs from several threads at once.
pub trait FilterFactory: Sync {
    /// The filter's name in results, tables and messages (`ekf`, `fej`, or a name of the user's).
    fn name(&self) -> &str;
    /// A filter ready for step 1 of the run `start` describes.
    fn start(&self, start: &FilterStart<'_>) -> Result<Box<dyn ekf::SlamFilter>, ekf::FilterError>;
}

/// A built-in variant, with the configuration's filter settings and prior.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Builtin(pub ekf::FilterKind);

impl FilterFactory for Builtin {
    fn name(&self) -> &str {
        self.0.name()
    }
    fn start(&self, start: &FilterStart<'_>) -> Result<Box<dyn ekf::SlamFilter>, ekf::FilterError> {
        let f = &start.cfg.filter;
        ekf::build_filter(
            self.0,
            Vector3::from(start.initial_pose),
            f.initial_cov,
            f.config,
        )
    }
}

/// The factory a configuration names (`[filter] variant`).
pub fn configured(cfg: &RunConfig) -> Builtin {
    Builtin(cfg.filter.kind)
}
