//! The schema of a scenario file: serde types with `deny_unknown_fields`, their defaults, and [`Scenario::to_toml`].

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// A whole scenario, with every default filled in once parsed (so that writing it back repeats the run exactly).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name, used in output file names and the viewer.
    pub name: String,
    /// One line shown by `ekfslam list`.
    #[serde(default)]
    pub description: String,
    /// The run's seed: every random stream of the simulator is derived from it.
    #[serde(default)]
    pub seed: u64,
    /// Time step, seconds.
    #[serde(default = "defaults::dt")]
    pub dt: f64,
    /// Maximum number of steps; a run also ends when its plan is finished.
    pub steps: u64,
    /// Turns off all simulated noise (motion, sensor, misses, clutter, initial draw): the filter must recover the truth.
    #[serde(default)]
    pub noise_free: bool,
    /// The simulated world. Required unless `[dataset]` is given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub world: Option<World>,
    #[serde(default)]
    pub robot: Robot,
    #[serde(default)]
    pub sensor: Sensor,
    /// What the robot drives. Required unless `[dataset]` is given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plan: Option<Plan>,
    #[serde(default)]
    pub controller: Controller,
    #[serde(default)]
    pub filter: Filter,
    /// A recorded data set replacing the simulator as the source of controls and observations.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dataset: Option<Dataset>,
    #[serde(default)]
    pub output: Output,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct World {
    /// Lower-left corner of the arena, metres.
    pub arena_min: [f64; 2],
    /// Upper-right corner of the arena, metres.
    pub arena_max: [f64; 2],
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
    pub landmarks: Landmarks,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Obstacle {
    /// A box, rotated by `angle_deg` about its centre.
    Box {
        center: [f64; 2],
        half_extents: [f64; 2],
        #[serde(default)]
        angle_deg: f64,
    },
    Circle {
        center: [f64; 2],
        radius: f64,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "layout", rename_all = "snake_case", deny_unknown_fields)]
pub enum Landmarks {
    /// Explicit positions; ids are 0, 1, … unless given.
    List {
        points: Vec<[f64; 2]>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        ids: Option<Vec<u32>>,
    },
    /// `count` landmarks evenly along the arena boundary, `inset` metres inside the walls (the course report's layout).
    Boundary {
        count: usize,
        #[serde(default)]
        inset: f64,
    },
    Ring {
        center: [f64; 2],
        radius: f64,
        count: usize,
    },
    Grid {
        min: [f64; 2],
        max: [f64; 2],
        nx: usize,
        ny: usize,
    },
    /// Uniformly random (seeded) with a minimum spacing, `margin` metres clear of the walls.
    Random {
        count: usize,
        min_spacing: f64,
        #[serde(default)]
        margin: f64,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Robot {
    /// Radius of the robot's circular collider, metres.
    pub radius: f64,
    /// Initial pose μ0 `[x, y, theta_deg]`.
    pub initial_pose: [f64; 3],
    /// Standard deviations of the prior Σ0 `[σx, σy, σθ_deg]`; when not zero, the true start is drawn from N(μ0, Σ0).
    pub initial_sigma: [f64; 3],
    /// Velocity-model noise α1…α6: variances α1 v² + α2 ω², α3 v² + α4 ω², α5 v² + α6 ω².
    pub alphas: [f64; 6],
    /// Where the α-noise enters: `actuation` (the truth executes the perturbed command, Thrun) or `odometry` (the
    /// truth executes the command, the filter is told a noisy reading of it, Huang et al. and the UTIAS data).
    pub noise: RobotNoise,
}

/// Where the robot's motion noise enters (`robot.noise`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RobotNoise {
    #[default]
    Actuation,
    Odometry,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MeasurementKind {
    RangeBearing,
    Cartesian,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Sensor {
    pub kind: MeasurementKind,
    pub min_range: f64,
    pub max_range: f64,
    /// Full field of view, degrees, in (0, 360].
    pub fov_deg: f64,
    /// σ_range = sigma_range + sigma_range_per_m · range.
    pub sigma_range: f64,
    pub sigma_range_per_m: f64,
    pub sigma_bearing_deg: f64,
    /// σ of each robot-frame coordinate for the `cartesian` kind, metres.
    pub sigma_xy: f64,
    /// Probability that a visible landmark is detected.
    pub p_detect: f64,
    /// Mean number of false detections per scan (Poisson).
    pub clutter_rate: f64,
    /// Known association (ids reported) or anonymous detections.
    pub report_ids: bool,
    /// A scan every `period`-th step.
    pub period: u32,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Follow {
    /// The controller acts on the filter's estimate, as a real robot does.
    Estimate,
    /// The controller acts on the true pose (the path is then the same whatever the filter does).
    Truth,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Corners {
    Rotate,
    Round,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Segment {
    pub v: f64,
    pub omega_deg: f64,
    pub duration: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Plan {
    Square {
        side: f64,
        #[serde(default = "defaults::laps")]
        laps: u32,
        #[serde(default = "defaults::corners")]
        corners: Corners,
        #[serde(default)]
        corner_radius: f64,
        #[serde(default = "defaults::yes")]
        counter_clockwise: bool,
    },
    Octagon {
        side: f64,
        #[serde(default = "defaults::laps")]
        laps: u32,
        #[serde(default = "defaults::yes")]
        counter_clockwise: bool,
    },
    Circle {
        v: f64,
        omega_deg: f64,
        duration: f64,
    },
    Waypoints {
        points: Vec<[f64; 2]>,
        #[serde(default = "defaults::laps")]
        laps: u32,
    },
    Schedule {
        segments: Vec<Segment>,
    },
}

/// How the robot follows its plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Controller {
    /// Which pose the controller acts on.
    pub follow: Follow,
    /// Speed limit, m/s.
    pub v_max: f64,
    /// Turn-rate limit, degrees per second.
    pub omega_max_deg: f64,
    /// Distance at which a waypoint counts as reached, metres.
    pub goal_tolerance: f64,
}

impl Default for Controller {
    fn default() -> Self {
        Self {
            follow: Follow::Estimate,
            v_max: 0.5,
            omega_max_deg: 90.0,
            goal_tolerance: 0.02,
        }
    }
}

/// `filter.variant`: a built-in variant by any of its names. The names are [`ekfslam_ekf::FilterKind`]'s, the one
/// list of them; a scenario file is written with [`ekfslam_ekf::FilterKind::config_name`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Variant(pub ekfslam_ekf::FilterKind);

impl Serialize for Variant {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.0.config_name())
    }
}

impl<'de> Deserialize<'de> for Variant {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let name = String::deserialize(d)?;
        name.parse().map(Variant).map_err(serde::de::Error::custom)
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MotionNoiseKind {
    /// The velocity model's α-noise mapped through V (3×3 M with the final rotation).
    Alphas,
    /// A fixed additive R = diag(r) on the robot block.
    Additive,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UpdateMode {
    Sequential,
    Batch,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CovarianceForm {
    Standard,
    Joseph,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LandmarkInit {
    /// From the first sighting, with full cross-covariance (the default).
    CrossCovariance,
    /// Mean from the first sighting, covariance `prior_variance`·I without cross terms (the Freiburg course-exact mode).
    Prior,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Association {
    /// By the id each detection carries (the default).
    KnownIds,
    /// Without ids: greedy nearest neighbour, each landmark used at most once per scan.
    Nn,
    /// Without ids: global nearest neighbour (optimal assignment, Kuhn–Munkres).
    Gnn,
    /// Without ids: joint compatibility branch and bound (Neira & Tardós 2001).
    Jcbb,
}

/// Whether a data set's landmark ids (UTIAS barcodes) reach the filter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DatasetIds {
    /// The filter is given each measurement's landmark id.
    Known,
    /// The ids are withheld from the filter (which must associate, `filter.association` other than
    /// `known_ids`) and used only to score its association.
    Hidden,
}

/// What the filter assumes. In a simulated scenario every noise value left out defaults to the simulator's true
/// value, so a scenario is consistent unless it says otherwise. A data set has no simulator to take them from: its
/// motion and sensor noise must be written here (`ekfslam calibrate` estimates them), and `additive_r` always must.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Filter {
    pub variant: Variant,
    pub motion_noise: MotionNoiseKind,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alphas: Option<[f64; 6]>,
    /// Diagonal of the additive R `[x, y, theta]` (variances, theta in rad²) for `motion_noise = "additive"`; required
    /// there (no source can supply it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub additive_r: Option<[f64; 3]>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_range: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_range_per_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_bearing_deg: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sigma_xy: Option<f64>,
    /// Prior standard deviations `[σx, σy, σθ_deg]`; defaults to the robot's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub initial_sigma: Option<[f64; 3]>,
    pub update: UpdateMode,
    pub covariance: CovarianceForm,
    pub landmark_init: LandmarkInit,
    /// Prior variance of a new landmark for `landmark_init = "prior"`, m².
    pub prior_variance: f64,
    pub association: Association,
    /// Association without ids: significance α of the pairing gate χ²₂(1 − α) and of JCBB's joint gate.
    pub association_alpha: f64,
    /// Significance of the wider new-landmark gate (≤ `association_alpha`): an observation starts a landmark only
    /// when no landmark lies inside χ²₂(1 − this).
    pub new_landmark_alpha: f64,
    /// JCBB: hypotheses one scan may visit before the best found so far is used (and the event reported).
    pub jcbb_node_budget: u64,
    /// A tentative landmark is confirmed after this many sightings (the first included) …
    pub confirm_sightings: u32,
    /// … within this many scans from its first sighting, else dropped.
    pub confirm_window: u32,
    /// Weight λ of the newest search in a confirmed landmark's quality, q ← (1 − λ) q + λ·\[seen\].
    pub quality_gain: f64,
    /// A confirmed landmark whose quality falls below this is removed …
    pub min_quality: f64,
    /// … once it has been searched at least this many times.
    pub min_searches: u32,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Output {
    /// Log the state correlation matrix every this many steps (0: never).
    pub correlation_every: u64,
    /// A landmark re-observed after this many steps unseen counts as a loop closure in the event log.
    pub loop_closure_gap: u64,
    /// Compute the joint map NEES every this many steps (0: never). It costs O(L³) for L landmarks: raise it for
    /// maps of hundreds of landmarks.
    pub map_nees_every: u64,
    /// GOSPA (α = 2) between the confirmed map and the true landmarks seen so far: cut-off distance c, metres (a
    /// landmark farther than c from its match counts as one missed and one false).
    pub gospa_cutoff: f64,
    /// GOSPA order p ≥ 1 (2: an RMS-like localisation part).
    pub gospa_order: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DatasetFormat {
    Freiburg,
    Utias,
}

/// A recorded data set (paths relative to the scenario file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Dataset {
    pub format: DatasetFormat,
    /// Freiburg: `world.dat`; UTIAS: `Landmark_Groundtruth.dat` is read from `dir`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub world: Option<PathBuf>,
    /// Freiburg: `sensor_data.dat`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor_data: Option<PathBuf>,
    /// UTIAS: the folder holding `RobotN_*.dat`, `Landmark_Groundtruth.dat` and `Barcodes.dat`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dir: Option<PathBuf>,
    /// UTIAS: which robot (1–5).
    #[serde(default = "defaults::robot")]
    pub robot: u32,
    /// UTIAS: start the filter at the first ground-truth pose (so that its map lives in the truth's frame) instead
    /// of `robot.initial_pose`. Default: when the log has ground truth.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_pose_from_groundtruth: Option<bool>,
    /// UTIAS: factors `[s_v, s_ω]` applied to the odometry's (v, ω) before the filter sees them, for odometry
    /// that over- or understates (`ekfslam calibrate` fits them). Default: `[1, 1]`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub odometry_scale: Option<[f64; 2]>,
    /// UTIAS: the odometry row a step uses lags the step by this many rows (rows are 0.02 s apart): the robot
    /// executes a command some time after it is logged (`ekfslam calibrate` fits the lag against the ground
    /// truth). Negative values lead instead. The first steps of a lag get zero motion. Default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub odometry_delay_steps: Option<i64>,
    /// UTIAS: `"known"` (the default) gives the filter each measurement's landmark id; `"hidden"` withholds the
    /// barcodes (the filter associates, `filter.association` must not be `known_ids`) and scores against them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ids: Option<DatasetIds>,
}

mod defaults {
    use super::Corners;
    pub fn dt() -> f64 {
        0.1
    }
    pub fn laps() -> u32 {
        1
    }
    pub fn corners() -> Corners {
        Corners::Rotate
    }
    pub fn yes() -> bool {
        true
    }
    pub fn robot() -> u32 {
        1
    }
}

impl Default for Robot {
    fn default() -> Self {
        Self {
            radius: 0.1,
            initial_pose: [0.0; 3],
            initial_sigma: [0.0; 3],
            alphas: [0.0; 6],
            noise: RobotNoise::Actuation,
        }
    }
}

impl Default for Sensor {
    fn default() -> Self {
        Self {
            kind: MeasurementKind::RangeBearing,
            min_range: 0.0,
            max_range: 5.0,
            fov_deg: 360.0,
            sigma_range: 0.01,
            sigma_range_per_m: 0.0,
            sigma_bearing_deg: 1.0,
            sigma_xy: 0.05,
            p_detect: 1.0,
            clutter_rate: 0.0,
            report_ids: true,
            period: 1,
        }
    }
}

impl Default for Filter {
    fn default() -> Self {
        Self {
            variant: Variant(ekfslam_ekf::FilterKind::Standard),
            motion_noise: MotionNoiseKind::Alphas,
            alphas: None,
            additive_r: None,
            sigma_range: None,
            sigma_range_per_m: None,
            sigma_bearing_deg: None,
            sigma_xy: None,
            initial_sigma: None,
            update: UpdateMode::Sequential,
            covariance: CovarianceForm::Standard,
            landmark_init: LandmarkInit::CrossCovariance,
            prior_variance: 1000.0,
            association: Association::KnownIds,
            association_alpha: 1e-3,
            new_landmark_alpha: 1e-6,
            jcbb_node_budget: 100_000,
            confirm_sightings: 3,
            confirm_window: 5,
            quality_gain: 0.2,
            min_quality: 0.2,
            min_searches: 5,
        }
    }
}

impl Default for Output {
    fn default() -> Self {
        Self {
            correlation_every: 10,
            loop_closure_gap: 200,
            map_nees_every: 1,
            gospa_cutoff: 1.0,
            gospa_order: 2.0,
        }
    }
}

impl Scenario {
    /// The resolved scenario as TOML: `ekfslam run` on it repeats the run exactly.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot serialise the scenario: {e}\n"))
    }
}
