//! The lowering: a validated [`Scenario`] (serde, degrees, optional fields) becomes a [`RunConfig`] (SI units,
//! radians, every default resolved, every noise explicit). Every command takes a `RunConfig`; only this crate reads
//! the schema, and degrees become radians here and in [`crate::convert`], nowhere else.

use ekfslam_ekf as ekf;
use ekfslam_sim as sim;
use nalgebra::{Matrix3, Vector3};

use crate::builtins;
use crate::config::{
    AssumedSensorNoise, DataFile, FilterSetup, Follow, FreiburgSetup, OutputOptions, RunConfig,
    SimSetup, SourceConfig, UtiasSetup,
};
use crate::convert::{
    diag_cov, plan_limits, pose_rad, robot_config, sensor_config, sim_plan, world_config,
};
use crate::schema::{self as scenario, Scenario};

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

/// Lowers a validated scenario; `origin` is how the user named it (a file, or a built-in's name).
pub fn lower(s: &Scenario, origin: &std::path::Path) -> Result<RunConfig, LowerError> {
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
        scenario: s.clone(),
        origin: origin.to_path_buf(),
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
        ekf::MotionNoise::Ackermann {
            sigma_speed,
            sigma_steering,
        } => sigma_speed == 0.0 && sigma_steering == 0.0,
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
        innovation_gate: None,
    };
    let sigma0 = diag_cov(f.initial_sigma.unwrap_or(s.robot.initial_sigma));
    Ok(FilterSetup {
        kind: f.variant.0,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Base, ScenarioText};
    use nalgebra::Matrix2;
    use std::path::PathBuf;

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
        lower(
            &crate::load(&text, &[]).unwrap(),
            std::path::Path::new("t.toml"),
        )
        .unwrap()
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
        assert!(cfg.scenario_toml().contains("name = \"t\""));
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

    #[test]
    fn an_unknown_robot_noise_names_the_valid_ones() {
        use crate::Override;
        let text = ScenarioText {
            name: "t.toml".into(),
            base: Base::Dir(PathBuf::new()),
            text: TEXT.to_string(),
        };
        let e = crate::load(&text, &[Override::set("robot.noise", "\"odometer\"")])
            .unwrap_err()
            .to_string();
        assert!(e.contains("actuation") && e.contains("odometry"), "{e}");
    }
}
