//! The lowering: a validated [`Scenario`] (serde, degrees, optional fields) becomes a [`RunConfig`] (SI units,
//! radians, every default resolved, every noise explicit). Commands (run, mc, export — and compare, calibrate,
//! sweeps after them) take a `RunConfig`; only this module and [`crate::scenario`] read the schema, and degrees
//! become radians here and nowhere else.

use std::path::PathBuf;

use ekfslam_ekf as ekf;
use ekfslam_sim as sim;
use nalgebra::{Matrix2, Matrix3, Vector3};

use crate::builtins;
use crate::scenario::{self, Scenario};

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
    /// The resolved scenario as TOML (written as `scenario.toml`; `ekfslam run` on it repeats the run exactly).
    pub scenario_toml: String,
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

/// A scenario that cannot be lowered (after validation, only an embedded data file that does not exist).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LowerError {
    #[error("the scenario has no [{0}] section")]
    Missing(&'static str),
    /// A noise the filter needs that the file does not set and the source cannot supply.
    #[error(
        "{key} is not set, and {why}: write it in the scenario (`ekfslam calibrate SCENARIO` estimates it from \
         ground truth), or write 0 explicitly to assume no such noise"
    )]
    NoiseNotSet {
        key: &'static str,
        why: &'static str,
    },
    #[error("{key} = \"{path}\": no such built-in data file (built-in: {known})")]
    UnknownEmbedded {
        key: &'static str,
        path: String,
        known: String,
    },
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
}

/// Lowers a validated scenario.
pub fn lower(s: &Scenario) -> Result<RunConfig, LowerError> {
    let source = match &s.dataset {
        Some(d) => dataset(d)?,
        None => SourceConfig::Sim(Box::new(sim_setup(s)?)),
    };
    let filter = filter_setup(s)?;
    let sensor_noise = assumed_noise(s)?;
    let warnings = zero_noise_warnings(s, &filter.config, &sensor_noise);
    Ok(RunConfig {
        name: s.name.clone(),
        seed: s.seed,
        steps: s.steps,
        dt: s.dt,
        source,
        filter,
        sensor_noise,
        output: OutputOptions {
            correlation_every: s.output.correlation_every,
            loop_closure_gap: s.output.loop_closure_gap,
            map_nees_every: s.output.map_nees_every,
            gospa: ekfslam_eval::gospa::GospaParams {
                cutoff: s.output.gospa_cutoff,
                order: s.output.gospa_order,
            },
        },
        scenario_toml: s.to_toml(),
        warnings,
    })
}

/// Why a data set cannot supply a noise value.
const NO_SIMULATOR: &str = "a data set has no simulator to take the filter's noise from";

/// `value`, or the simulator's true `fallback`; for a data set (no simulator), an error naming `key`.
fn noise_or_truth<T>(
    s: &Scenario,
    key: &'static str,
    value: Option<T>,
    fallback: T,
) -> Result<T, LowerError> {
    match (value, &s.dataset) {
        (Some(v), _) => Ok(v),
        (None, None) => Ok(fallback),
        (None, Some(_)) => Err(LowerError::NoiseNotSet {
            key,
            why: NO_SIMULATOR,
        }),
    }
}

/// A filter told to assume no motion or no sensor noise while the world is noisy: allowed when written, and said.
fn zero_noise_warnings(s: &Scenario, f: &ekf::FilterConfig, q: &AssumedSensorNoise) -> Vec<String> {
    if s.noise_free {
        return Vec::new();
    }
    let mut out = Vec::new();
    let motion_zero = match f.motion_noise {
        ekf::MotionNoise::VelocityAlpha(a) => a.iter().all(|v| *v == 0.0),
        ekf::MotionNoise::OdometryAlpha(a) => a.iter().all(|v| *v == 0.0),
        ekf::MotionNoise::Additive(r) => r.iter().all(|v| *v == 0.0),
    };
    if motion_zero {
        out.push(
            "the filter assumes no motion noise (perfect odometry): its pose covariance only grows through the prior"
                .to_string(),
        );
    }
    let kind = match &s.dataset {
        Some(_) => scenario::MeasurementKind::RangeBearing,
        None => s.sensor.kind,
    };
    let sensor_zero = match kind {
        scenario::MeasurementKind::RangeBearing => {
            (q.sigma_range == 0.0 && q.sigma_range_per_m == 0.0) || q.sigma_bearing == 0.0
        }
        scenario::MeasurementKind::Cartesian => q.sigma_xy == 0.0,
    };
    if sensor_zero {
        out.push(
            "the filter assumes a noise-free measurement component: its innovation covariance may become singular"
                .to_string(),
        );
    }
    out
}

/// `[x, y, θ_deg]` → `[x, y, θ]`.
fn pose_rad(p: [f64; 3]) -> [f64; 3] {
    [p[0], p[1], p[2].to_radians()]
}

/// Standard deviations `[σx, σy, σθ_deg]` → diagonal covariance.
fn diag_cov(sigma: [f64; 3]) -> [[f64; 3]; 3] {
    let s = [sigma[0], sigma[1], sigma[2].to_radians()];
    let mut c = [[0.0; 3]; 3];
    for i in 0..3 {
        c[i][i] = s[i] * s[i];
    }
    c
}

/// The filter's assumed sensor noise: `[filter]` values where given, else the simulator's true ones. A data set
/// must give σ_range and σ_bearing; its σ_range_per_m defaults to 0 (a constant range noise).
fn assumed_noise(s: &Scenario) -> Result<AssumedSensorNoise, LowerError> {
    let f = &s.filter;
    let per_m_default = if s.dataset.is_some() {
        0.0
    } else {
        s.sensor.sigma_range_per_m
    };
    let (sigma_range, sigma_bearing_deg, sigma_xy) = match &s.dataset {
        // Both data-set formats measure range and bearing; σ_xy is never used.
        Some(_) => (
            noise_or_truth(s, "filter.sigma_range", f.sigma_range, 0.0)?,
            noise_or_truth(s, "filter.sigma_bearing_deg", f.sigma_bearing_deg, 0.0)?,
            f.sigma_xy.unwrap_or(0.0),
        ),
        None => (
            f.sigma_range.unwrap_or(s.sensor.sigma_range),
            f.sigma_bearing_deg.unwrap_or(s.sensor.sigma_bearing_deg),
            f.sigma_xy.unwrap_or(s.sensor.sigma_xy),
        ),
    };
    Ok(AssumedSensorNoise {
        sigma_range,
        sigma_range_per_m: f.sigma_range_per_m.unwrap_or(per_m_default),
        sigma_bearing: sigma_bearing_deg.to_radians(),
        sigma_xy,
    })
}

fn filter_setup(s: &Scenario) -> Result<FilterSetup, LowerError> {
    let f = &s.filter;
    let config = ekf::FilterConfig {
        motion_noise: match f.motion_noise {
            scenario::MotionNoiseKind::Alphas => ekf::MotionNoise::VelocityAlpha(noise_or_truth(
                s,
                "filter.alphas",
                f.alphas,
                s.robot.alphas,
            )?),
            scenario::MotionNoiseKind::Additive => {
                let r = f.additive_r.ok_or(LowerError::NoiseNotSet {
                    key: "filter.additive_r",
                    why: "no source supplies an additive motion noise (the simulator's is the α model)",
                })?;
                ekf::MotionNoise::Additive(Matrix3::from_diagonal(&Vector3::from(r)))
            }
        },
        update_mode: match f.update {
            scenario::UpdateMode::Sequential => ekf::UpdateMode::Sequential,
            scenario::UpdateMode::Batch => ekf::UpdateMode::Batch,
        },
        covariance_update: match f.covariance {
            scenario::CovarianceForm::Standard => ekf::CovarianceUpdate::Standard,
            scenario::CovarianceForm::Joseph => ekf::CovarianceUpdate::Joseph,
        },
        landmark_init: match f.landmark_init {
            scenario::LandmarkInit::CrossCovariance => ekf::LandmarkInit::CrossCovariance,
            scenario::LandmarkInit::Prior => ekf::LandmarkInit::Prior {
                variance: f.prior_variance,
            },
        },
        association: association(s),
    };
    let sigma0 = diag_cov(f.initial_sigma.unwrap_or(s.robot.initial_sigma));
    Ok(FilterSetup {
        kind: match f.variant {
            scenario::Variant::Standard => ekf::FilterKind::Standard,
            scenario::Variant::Ideal => ekf::FilterKind::Ideal,
            scenario::Variant::Fej => ekf::FilterKind::Fej,
            scenario::Variant::Oc => ekf::FilterKind::Oc,
            scenario::Variant::Iekf => ekf::FilterKind::Iekf,
            scenario::Variant::Ukf => ekf::FilterKind::Ukf,
            scenario::Variant::Eif => ekf::FilterKind::Eif,
        },
        config,
        association_name: match f.association {
            scenario::Association::KnownIds => "known_ids",
            scenario::Association::Nn => "nn",
            scenario::Association::Gnn => "gnn",
            scenario::Association::Jcbb => "jcbb",
        }
        .to_string(),
        initial_pose: pose_rad(s.robot.initial_pose),
        initial_cov: Matrix3::from_fn(|i, j| sigma0[i][j]),
    })
}

/// The filter's association. Without ids, the landmarks it expects to see (for their quality score) are those it
/// predicts inside the sensor's view shrunk by 10 % (range limits and field of view; for a data set, as
/// `[sensor]` gives them), so that one at the edge is not called missed when the estimate is slightly off.
fn association(s: &Scenario) -> ekf::Association {
    let f = &s.filter;
    let method = match f.association {
        scenario::Association::KnownIds => return ekf::Association::KnownIds,
        scenario::Association::Nn => ekf::association::Method::NearestNeighbour,
        scenario::Association::Gnn => ekf::association::Method::GlobalNearestNeighbour,
        scenario::Association::Jcbb => ekf::association::Method::Jcbb,
    };
    const MARGIN: f64 = 0.1;
    ekf::Association::Anonymous(ekf::AnonymousAssociation {
        association: ekf::association::AssociationConfig {
            method,
            alpha: f.association_alpha,
            new_landmark_alpha: f.new_landmark_alpha,
            jcbb_node_budget: f.jcbb_node_budget,
        },
        management: f.management(),
        view: ekf::ViewLimits {
            min_range: s.sensor.min_range * (1.0 + MARGIN),
            max_range: s.sensor.max_range * (1.0 - MARGIN),
            fov: (s.sensor.fov_deg * (1.0 - MARGIN)).to_radians(),
        },
    })
}

fn dataset(d: &scenario::Dataset) -> Result<SourceConfig, LowerError> {
    Ok(match d.format {
        scenario::DatasetFormat::Freiburg => SourceConfig::Freiburg(FreiburgSetup {
            sensor_data: data_file(
                "dataset.sensor_data",
                d.sensor_data
                    .as_ref()
                    .ok_or(LowerError::Missing("dataset.sensor_data"))?,
            )?,
            world: d
                .world
                .as_ref()
                .map(|w| data_file("dataset.world", w))
                .transpose()?,
        }),
        scenario::DatasetFormat::Utias => SourceConfig::Utias(UtiasSetup {
            dir: d.dir.clone().ok_or(LowerError::Missing("dataset.dir"))?,
            robot: d.robot,
            initial_pose_from_groundtruth: d.initial_pose_from_groundtruth,
            odometry_scale: d.odometry_scale.unwrap_or([1.0, 1.0]),
            odometry_delay_steps: d.odometry_delay_steps.unwrap_or(0),
        }),
    })
}

fn data_file(key: &'static str, p: &std::path::Path) -> Result<DataFile, LowerError> {
    if !builtins::is_embedded(p) {
        return Ok(DataFile::Path(p.to_path_buf()));
    }
    let name = p.display().to_string();
    match builtins::embedded_data(p) {
        Some(text) => Ok(DataFile::Embedded { name, text }),
        None => Err(LowerError::UnknownEmbedded {
            key,
            path: name,
            known: builtins::DATA
                .iter()
                .map(|(n, _)| format!("{}{n}", builtins::PREFIX))
                .collect::<Vec<_>>()
                .join(", "),
        }),
    }
}

/// The simulator's robot, in SI units and radians.
pub fn robot_config(r: &scenario::Robot) -> sim::RobotConfig {
    sim::RobotConfig {
        radius: r.radius,
        initial_pose: to_sim_pose(pose_rad(r.initial_pose)),
        initial_cov: diag_cov(r.initial_sigma),
        alphas: r.alphas,
        noise: match r.noise {
            scenario::RobotNoise::Actuation => sim::NoiseMode::Actuation,
            scenario::RobotNoise::Odometry => sim::NoiseMode::Odometry,
        },
    }
}

/// The simulator's sensor, in SI units and radians.
pub fn sensor_config(sensor: &scenario::Sensor) -> sim::SensorConfig {
    sim::SensorConfig {
        kind: match sensor.kind {
            scenario::MeasurementKind::RangeBearing => sim::MeasurementKind::RangeBearing,
            scenario::MeasurementKind::Cartesian => sim::MeasurementKind::Cartesian,
        },
        min_range: sensor.min_range,
        max_range: sensor.max_range,
        fov: sensor.fov_deg.to_radians(),
        sigma_range0: sensor.sigma_range,
        k_range: sensor.sigma_range_per_m,
        sigma_bearing: sensor.sigma_bearing_deg.to_radians(),
        sigma_xy: sensor.sigma_xy,
        p_detect: sensor.p_detect,
        clutter_rate: sensor.clutter_rate,
        report_ids: sensor.report_ids,
        period: sensor.period,
    }
}

/// Where the scenario spells a simulator field (`sensor.fov`, `plan.segments[2].omega`, `limits.v_max`), and the
/// scale from SI to the scenario's unit: the one place, with the lowering functions, that knows both spellings.
pub fn schema_key(sim_field: &str) -> (String, f64) {
    let degrees = 180.0 / std::f64::consts::PI;
    let renamed = |key: &str| (key.to_string(), 1.0);
    match sim_field {
        "sensor.fov" => ("sensor.fov_deg".into(), degrees),
        "sensor.sigma_range0" => renamed("sensor.sigma_range"),
        "sensor.k_range" => renamed("sensor.sigma_range_per_m"),
        "sensor.sigma_bearing" => ("sensor.sigma_bearing_deg".into(), degrees),
        "limits.v_max" => renamed("controller.v_max"),
        "limits.omega_max" => ("controller.omega_max_deg".into(), degrees),
        "limits.goal_tolerance" => renamed("controller.goal_tolerance"),
        "plan.corners.radius" => renamed("plan.corner_radius"),
        f if f.starts_with("plan.") && f.ends_with("omega") => (format!("{f}_deg"), degrees),
        f => renamed(f),
    }
}

/// What the controller may command, in SI units and radians.
pub fn plan_limits(c: &scenario::Controller) -> sim::plan::Limits {
    sim::plan::Limits {
        v_max: c.v_max,
        omega_max: c.omega_max_deg.to_radians(),
        goal_tolerance: c.goal_tolerance,
    }
}

fn sim_setup(s: &Scenario) -> Result<SimSetup, LowerError> {
    let w = s.world.as_ref().ok_or(LowerError::Missing("world"))?;
    let plan = s.plan.as_ref().ok_or(LowerError::Missing("plan"))?;
    let sensor = &s.sensor;
    let config = sim::SimConfig {
        world: world_config(w),
        robot: robot_config(&s.robot),
        sensor: sensor_config(sensor),
        dt: s.dt,
        noise_free: s.noise_free,
    };
    Ok(SimSetup {
        config,
        plan: sim_plan(plan),
        limits: plan_limits(&s.controller),
        follow: match s.controller.follow {
            scenario::Follow::Estimate => Follow::Estimate,
            scenario::Follow::Truth => Follow::Truth,
        },
    })
}

pub(crate) fn to_sim_pose(p: [f64; 3]) -> sim::Pose2 {
    sim::Pose2 {
        x: p[0],
        y: p[1],
        theta: p[2],
    }
}

/// The simulator's world from the schema's (obstacle angles to radians). Infallible: the world's rules are the
/// simulator's own ([`sim::WorldConfig::validate_fields`]).
pub fn world_config(w: &scenario::World) -> sim::WorldConfig {
    let landmarks = match &w.landmarks {
        scenario::Landmarks::List { points, ids } => sim::LandmarkLayout::List(
            points
                .iter()
                .enumerate()
                .map(|(i, p)| sim::Landmark {
                    id: ids
                        .as_ref()
                        .and_then(|ids| ids.get(i).copied())
                        .unwrap_or(i as u32),
                    position: *p,
                })
                .collect(),
        ),
        scenario::Landmarks::Boundary { count, inset } => sim::LandmarkLayout::Boundary {
            count: *count,
            inset: *inset,
        },
        scenario::Landmarks::Ring {
            center,
            radius,
            count,
        } => sim::LandmarkLayout::Ring {
            center: *center,
            radius: *radius,
            count: *count,
        },
        scenario::Landmarks::Grid { min, max, nx, ny } => sim::LandmarkLayout::Grid {
            min: *min,
            max: *max,
            nx: *nx,
            ny: *ny,
        },
        scenario::Landmarks::Random {
            count,
            min_spacing,
            margin,
        } => sim::LandmarkLayout::Random {
            count: *count,
            min_spacing: *min_spacing,
            margin: *margin,
        },
    };
    let obstacles = w
        .obstacles
        .iter()
        .map(|o| match o {
            scenario::Obstacle::Box {
                center,
                half_extents,
                angle_deg,
            } => sim::Obstacle::Box {
                center: *center,
                half_extents: *half_extents,
                angle: angle_deg.to_radians(),
            },
            scenario::Obstacle::Circle { center, radius } => sim::Obstacle::Circle {
                center: *center,
                radius: *radius,
            },
        })
        .collect();
    sim::WorldConfig {
        arena_min: w.arena_min,
        arena_max: w.arena_max,
        obstacles,
        landmarks,
    }
}

/// The simulator's plan, in SI units and radians.
pub fn sim_plan(plan: &scenario::Plan) -> sim::plan::Plan {
    use sim::plan::{CornerStyle, Plan, Segment};
    match plan {
        scenario::Plan::Square {
            side,
            laps,
            corners,
            corner_radius,
            counter_clockwise,
        } => Plan::Square {
            side: *side,
            laps: *laps,
            corners: match corners {
                scenario::Corners::Rotate => CornerStyle::RotateInPlace,
                scenario::Corners::Round => CornerStyle::Round {
                    radius: *corner_radius,
                },
            },
            counter_clockwise: *counter_clockwise,
        },
        scenario::Plan::Octagon {
            side,
            laps,
            counter_clockwise,
        } => Plan::Octagon {
            side: *side,
            laps: *laps,
            counter_clockwise: *counter_clockwise,
        },
        scenario::Plan::Circle {
            v,
            omega_deg,
            duration,
        } => Plan::Circle {
            v: *v,
            omega: omega_deg.to_radians(),
            duration: *duration,
        },
        scenario::Plan::Waypoints { points, laps } => Plan::Waypoints {
            points: points.clone(),
            laps: *laps,
        },
        scenario::Plan::Schedule { segments } => Plan::Schedule {
            segments: segments
                .iter()
                .map(|g| Segment {
                    v: g.v,
                    omega: g.omega_deg.to_radians(),
                    duration: g.duration,
                })
                .collect(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{ScenarioText, load::Base};

    const TEXT: &str = r#"
name = "t"
seed = 4
steps = 10
[world]
arena_min = [-2.0, -2.0]
arena_max = [2.0, 2.0]
obstacles = [{ kind = "box", center = [1.0, 1.0], half_extents = [0.1, 0.2], angle_deg = 90.0 }]
[world.landmarks]
layout = "ring"
center = [0.0, 0.0]
radius = 1.5
count = 4
[robot]
initial_pose = [0.1, 0.2, 180.0]
initial_sigma = [0.1, 0.2, 2.0]
alphas = [0.1, 0.0, 0.0, 0.1, 0.0, 0.0]
[sensor]
fov_deg = 90.0
sigma_bearing_deg = 3.0
sigma_range = 0.05
[controller]
omega_max_deg = 45.0
[plan]
kind = "circle"
v = 0.2
omega_deg = 10.0
duration = 5.0
"#;

    fn lowered(extra: &str) -> RunConfig {
        let text = ScenarioText {
            name: "t.toml".into(),
            base: Base::Dir(PathBuf::new()),
            text: format!("{TEXT}{extra}"),
        };
        lower(&crate::scenario::load(&text, &[]).unwrap()).unwrap()
    }

    #[test]
    fn every_angle_becomes_radians_and_every_default_is_resolved() {
        let cfg = lowered("");
        let sim = cfg.sim().unwrap();
        let deg = f64::to_radians;
        assert_eq!(sim.config.sensor.fov, deg(90.0));
        assert_eq!(sim.config.sensor.sigma_bearing, deg(3.0));
        assert_eq!(sim.limits.omega_max, deg(45.0));
        assert_eq!(sim.config.robot.initial_pose.theta, deg(180.0));
        assert_eq!(sim.config.robot.initial_cov[2][2], deg(2.0) * deg(2.0));
        assert!(matches!(sim.plan, sim::plan::Plan::Circle { omega, .. } if omega == deg(10.0)));
        assert!(
            matches!(sim.config.world.obstacles[0], sim::Obstacle::Box { angle, .. } if angle == deg(90.0))
        );
        assert_eq!(cfg.filter.initial_pose, [0.1, 0.2, deg(180.0)]);
        assert_eq!(cfg.filter.initial_cov[(1, 1)], 0.2 * 0.2);
        assert_eq!(cfg.filter.initial_cov[(0, 1)], 0.0);
        // Defaults: dt, the controller's speed, the filter's motion noise = the robot's true α.
        assert_eq!((cfg.dt, cfg.seed, cfg.steps), (0.1, 4, 10));
        assert_eq!(sim.limits.v_max, 0.5);
        assert_eq!(
            cfg.filter.config.motion_noise,
            ekf::MotionNoise::VelocityAlpha([0.1, 0.0, 0.0, 0.1, 0.0, 0.0])
        );
        assert_eq!(cfg.source_name(), "simulator");
        assert!(cfg.scenario_toml.contains("name = \"t\""));
    }

    #[test]
    fn the_assumed_noise_is_the_filter_s_where_given_else_the_sensor_s() {
        let n = lowered("").sensor_noise;
        assert_eq!(n.sigma_range, 0.05);
        assert_eq!(n.sigma_bearing, 3f64.to_radians());
        let n = lowered("[filter]\nsigma_range = 0.2\nsigma_bearing_deg = 6.0\ninitial_sigma = [0.0, 0.0, 0.0]\n").sensor_noise;
        assert_eq!(n.sigma_range, 0.2);
        assert_eq!(n.sigma_bearing, 6f64.to_radians());
        // A range-bearing sighting carries the model (the filter evaluates it at its predicted range); a Cartesian
        // one a fixed σ_xy² I.
        let q = AssumedSensorNoise {
            sigma_range: 0.1,
            sigma_range_per_m: 0.01,
            sigma_bearing: 0.02,
            sigma_xy: 0.3,
        };
        let z = ekf::Measurement::RangeBearing {
            range: 10.0,
            bearing: 0.0,
        };
        assert_eq!(
            q.model(&z),
            ekf::MeasurementNoise::RangeBearing {
                sigma_range: 0.1,
                sigma_range_per_m: 0.01,
                sigma_bearing: 0.02
            }
        );
        let z = ekf::Measurement::Cartesian { x: 1.0, y: 2.0 };
        assert_eq!(
            q.model(&z),
            ekf::MeasurementNoise::Fixed(Matrix2::identity() * (0.3 * 0.3))
        );
    }

    fn lowered_with(sets: &[crate::scenario::Override]) -> RunConfig {
        let text = ScenarioText {
            name: "t.toml".into(),
            base: Base::Dir(PathBuf::new()),
            text: TEXT.to_string(),
        };
        lower(&crate::scenario::load(&text, sets).unwrap()).unwrap()
    }

    /// `robot.noise` reaches the simulator, and the filter is told the odometry reading: under actuation noise the
    /// command (the truth wanders), under odometry noise a noisy reading (the truth drives the command exactly).
    #[test]
    fn robot_noise_selects_where_the_motion_noise_enters() {
        use crate::scenario::Override;
        use crate::source::{SimSource, Source};
        let actuation = lowered_with(&[]);
        let odometry = lowered_with(&[Override::set("robot.noise", "\"odometry\"")]);
        assert_eq!(
            actuation.sim().unwrap().config.robot.noise,
            sim::NoiseMode::Actuation
        );
        assert_eq!(
            odometry.sim().unwrap().config.robot.noise,
            sim::NoiseMode::Odometry
        );
        assert!(odometry.scenario_toml.contains("noise = \"odometry\""));
        let first = |cfg: &RunConfig| {
            let mut src = SimSource::new(cfg.sim().unwrap(), cfg.seed).unwrap();
            let start = src.initial_truth().unwrap();
            let step = src.next_step(start).unwrap();
            let ekf::Control::Velocity { v, omega, .. } = step.control else {
                panic!("a simulated source gives velocity controls")
            };
            (start, [v, omega], step.true_pose.unwrap())
        };
        let (a_start, a_u, a_end) = first(&actuation);
        let (o_start, o_u, o_end) = first(&odometry);
        // The plan's command (0.2 m/s, 10°/s): the filter gets it as is under actuation noise only.
        let command = [0.2, 10f64.to_radians()];
        assert_eq!(a_u, command);
        assert!(o_u[0] != command[0] && o_u[1] != command[1]);
        // Under odometry noise the truth executes the command: the exact arc from the start.
        let exact = sim::arc_motion(
            sim::Pose2 {
                x: o_start[0],
                y: o_start[1],
                theta: o_start[2],
            },
            command[0],
            command[1],
            odometry.dt,
        );
        let tol = 1e-12;
        assert!((o_end[0] - exact.x).abs() < tol && (o_end[1] - exact.y).abs() < tol);
        assert!((o_end[2] - exact.theta).abs() < tol);
        let wandered = sim::arc_motion(
            sim::Pose2 {
                x: a_start[0],
                y: a_start[1],
                theta: a_start[2],
            },
            command[0],
            command[1],
            actuation.dt,
        );
        assert!((a_end[2] - wandered.theta).abs() > tol);
    }

    #[test]
    fn an_unknown_robot_noise_names_the_valid_ones() {
        use crate::scenario::Override;
        let text = ScenarioText {
            name: "t.toml".into(),
            base: Base::Dir(PathBuf::new()),
            text: TEXT.to_string(),
        };
        let e = crate::scenario::load(&text, &[Override::set("robot.noise", "\"odometer\"")])
            .unwrap_err()
            .to_string();
        assert!(e.contains("actuation") && e.contains("odometry"), "{e}");
    }
}
