//! [`RunConfig`]: everything one run needs, resolved from a scenario by [`crate::lower`] (SI units, radians, every
//! default resolved, every noise explicit). Commands take a `RunConfig`, never the serde [`crate::Scenario`].

use std::path::PathBuf;

use ekfslam_ekf as ekf;
use ekfslam_sim as sim;
use nalgebra::{Matrix2, Matrix3};

use crate::schema::{self, Scenario};

/// Everything one run needs, resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct RunConfig {
    /// Names output files and the recording.
    pub name: String,
    /// The seed of the run (the base seed of a Monte-Carlo study).
    pub seed: u64,
    /// Maximum number of steps; a run also ends when its source does.
    pub steps: u64,
    /// Time step, seconds.
    pub dt: f64,
    pub source: SourceConfig,
    pub filter: FilterSetup,
    /// The filter's assumed sensor noise, giving each observation its Q.
    pub sensor_noise: AssumedSensorNoise,
    pub output: OutputOptions,
    /// The resolved scenario (every default filled in, data paths absolute), written as `scenario.toml` by
    /// [`Self::scenario_toml`]: `ekfslam run` on that file repeats the run exactly.
    pub scenario: Scenario,
    /// The scenario as the user named it (a file, or a built-in's name): messages name it, and commands never
    /// write over it.
    pub origin: PathBuf,
    /// What the scenario asks for that is allowed but probably not meant (a filter told to assume no noise), one
    /// line each, repeated in the summary.
    pub warnings: Vec<String>,
}

/// Where the controls and observations come from.
#[derive(Clone, Debug, PartialEq)]
pub enum SourceConfig {
    /// Boxed: the simulator's set-up is several times larger than a data set's.
    Sim(Box<SimSetup>),
    Freiburg(FreiburgSetup),
    Utias(UtiasSetup),
}

/// The simulated world, its plan and how the robot follows it.
#[derive(Clone, Debug, PartialEq)]
pub struct SimSetup {
    /// World, robot (true noise), sensor (true noise), dt, noise switch.
    pub config: sim::SimConfig,
    pub plan: sim::plan::Plan,
    pub limits: sim::plan::Limits,
    pub follow: Follow,
}

/// Which pose the controller acts on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Follow {
    /// The filter's estimate, as a real robot does.
    Estimate,
    /// The true pose (the path is then the same whatever the filter does).
    Truth,
}

/// A data file: on disk, or embedded in the binary (the data of a built-in scenario).
#[derive(Clone, Debug, PartialEq)]
pub enum DataFile {
    Path(PathBuf),
    Embedded {
        /// The name in messages and in the resolved scenario (`builtin:data/freiburg/world.dat`).
        name: String,
        text: &'static str,
    },
}

impl DataFile {
    /// The file's name in messages: its path, or the embedded name.
    pub fn name(&self) -> String {
        match self {
            DataFile::Path(p) => p.display().to_string(),
            DataFile::Embedded { name, .. } => name.clone(),
        }
    }
}

/// A Freiburg course log.
#[derive(Clone, Debug, PartialEq)]
pub struct FreiburgSetup {
    pub sensor_data: DataFile,
    /// Evaluation truth (`world.dat`), when given.
    pub world: Option<DataFile>,
}

/// One robot of a UTIAS MRCLAM log.
#[derive(Clone, Debug, PartialEq)]
pub struct UtiasSetup {
    pub dir: PathBuf,
    pub robot: u32,
    /// `None`: start from the first ground-truth pose when the log has ground truth.
    pub initial_pose_from_groundtruth: Option<bool>,
    /// `[s_v, s_ω]` multiplying the odometry's (v, ω); `[1, 1]` by default.
    pub odometry_scale: [f64; 2],
    /// Rows the odometry lags the steps by (`dataset.odometry_delay_steps`); 0 by default.
    pub odometry_delay_steps: i64,
}

/// The filter and its prior.
#[derive(Clone, Debug, PartialEq)]
pub struct FilterSetup {
    pub kind: ekf::FilterKind,
    pub config: ekf::FilterConfig,
    /// `filter.association` as written (`known_ids`, `nn`, `gnn`, `jcbb`), for the reports.
    pub association_name: String,
    /// μ0 `[x, y, θ]` (radians); a source that knows the start (a log's first true pose) may replace it.
    pub initial_pose: [f64; 3],
    /// Σ0 of the robot (θ in rad²).
    pub initial_cov: Matrix3<f64>,
}

/// What the filter assumes about the sensor, to give each observation its covariance Q.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AssumedSensorNoise {
    pub sigma_range: f64,
    pub sigma_range_per_m: f64,
    /// Radians.
    pub sigma_bearing: f64,
    pub sigma_xy: f64,
}

impl AssumedSensorNoise {
    /// The noise model of one measurement, which the filter evaluates: a range-dependent σ_r = σ_r0 + k_r·r at its
    /// own predicted range for a re-observation, at the measured range only when it initialises a landmark (see
    /// `ekf::MeasurementNoise`). Evaluating it here, at the measured range, would make Q depend on the noise itself
    /// and pull the map towards the robot by about 2·k_r·σ.
    pub fn model(&self, z: &ekf::Measurement) -> ekf::MeasurementNoise {
        match *z {
            ekf::Measurement::RangeBearing { .. } => ekf::MeasurementNoise::RangeBearing {
                sigma_range: self.sigma_range,
                sigma_range_per_m: self.sigma_range_per_m,
                sigma_bearing: self.sigma_bearing,
            },
            ekf::Measurement::Cartesian { .. } => {
                ekf::MeasurementNoise::Fixed(Matrix2::identity() * (self.sigma_xy * self.sigma_xy))
            }
        }
    }
}

/// What is recorded besides the results.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputOptions {
    /// Log the state correlation matrix every this many steps (0: never).
    pub correlation_every: u64,
    /// A landmark re-observed after this many steps unseen counts as a loop closure.
    pub loop_closure_gap: u64,
    /// Compute the joint map NEES every this many steps (0: never).
    pub map_nees_every: u64,
    /// GOSPA's cut-off c (metres) and order p (α = 2).
    pub gospa: ekfslam_eval::gospa::GospaParams,
}

impl RunConfig {
    /// The source's name in `summary.json`.
    pub fn source_name(&self) -> &'static str {
        match self.source {
            SourceConfig::Sim(_) => "simulator",
            SourceConfig::Freiburg(_) => "freiburg",
            SourceConfig::Utias(_) => "utias",
        }
    }

    /// The simulated set-up, when the source is the simulator.
    pub fn sim(&self) -> Option<&SimSetup> {
        match &self.source {
            SourceConfig::Sim(s) => Some(s.as_ref()),
            _ => None,
        }
    }

    /// The resolved scenario as TOML (`scenario.toml`).
    pub fn scenario_toml(&self) -> String {
        self.scenario.to_toml()
    }

    /// Steers a simulated robot by its true pose instead of the filter's estimate (`controller.follow = "truth"`),
    /// in the lowered set-up and in the resolved scenario alike; a data set has no controller and is unchanged.
    /// Returns whether the source is simulated.
    pub fn follow_truth(&mut self) -> bool {
        match &mut self.source {
            SourceConfig::Sim(s) => {
                s.follow = Follow::Truth;
                self.scenario.controller.follow = schema::Follow::Truth;
                true
            }
            _ => false,
        }
    }
}
