//! The scenario file: a TOML document (serde, unknown keys rejected) describing the world, the robot, its sensor, the
//! plan it follows, the filter's assumptions and what to record — or, instead of the simulated world, a recorded
//! data set. Angles are given in degrees in files (`*_deg`) and converted at the boundary.
//!
//! Loading is two-phase: serde checks structure and types (its errors carry a byte span), then [`Scenario::validate`]
//! checks every number's range and cross-field rules, and reports each problem against the key path; the key path is
//! located in the original text to give `file:line:column`.

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};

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
    /// Velocity-model noise α1…α6 (references.md §2): variances α1 v² + α2 ω², α3 v² + α4 ω², α5 v² + α6 ω².
    pub alphas: [f64; 6],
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

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Variant {
    Standard,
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
    KnownIds,
}

/// What the filter assumes. Every noise value left out defaults to the simulator's true value, so a scenario is
/// consistent unless it says otherwise.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Filter {
    pub variant: Variant,
    pub motion_noise: MotionNoiseKind,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alphas: Option<[f64; 6]>,
    /// Diagonal of the additive R `[x, y, theta]` (variances, theta in rad²) for `motion_noise = "additive"`.
    pub additive_r: [f64; 3],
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
            variant: Variant::Standard,
            motion_noise: MotionNoiseKind::Alphas,
            alphas: None,
            additive_r: [0.0; 3],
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
        }
    }
}

impl Default for Output {
    fn default() -> Self {
        Self {
            correlation_every: 10,
            loop_closure_gap: 200,
            map_nees_every: 1,
        }
    }
}

/// Where a scenario's text came from, for messages.
#[derive(Clone, Debug)]
pub struct Source {
    /// The name shown in messages (the path as given).
    pub name: String,
    /// The folder relative paths in the scenario are resolved against.
    pub base_dir: PathBuf,
    pub text: String,
}

/// One problem found in a scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    /// Dotted key path, e.g. `sensor.fov_deg` (empty when the whole document is concerned).
    pub key: String,
    /// The offending value as written, when known.
    pub value: Option<String>,
    /// `file:line:column`, or `--set KEY=VALUE`, or the file alone for defaults.
    pub location: String,
    pub message: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.key, &self.value) {
            (k, Some(v)) if !k.is_empty() => {
                write!(f, "{k} = {v} at {}: {}", self.location, self.message)
            }
            (k, None) if !k.is_empty() => write!(f, "{k} at {}: {}", self.location, self.message),
            _ => write!(f, "{}: {}", self.location, self.message),
        }
    }
}

/// All problems of a scenario, one per line.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub struct ScenarioError {
    pub problems: Vec<Problem>,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, p) in self.problems.iter().enumerate() {
            if i > 0 {
                writeln!(f)?;
            }
            write!(f, "{p}")?;
        }
        Ok(())
    }
}

impl ScenarioError {
    fn one(location: String, message: String) -> Self {
        Self {
            problems: vec![Problem {
                key: String::new(),
                value: None,
                location,
                message,
            }],
        }
    }
}

/// A `--set key.path=value` override (or a command-line flag such as `--seed` that sets a top-level key).
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    pub key: String,
    pub value: String,
    /// Given as `--KEY VALUE` rather than `--set`: messages name it that way.
    pub flag: bool,
}

impl std::str::FromStr for Override {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (key, value) = s
            .split_once('=')
            .ok_or_else(|| format!("`{s}`: expected KEY=VALUE, e.g. sensor.fov_deg=90"))?;
        let key = key.trim();
        if key.is_empty() || key.split('.').any(str::is_empty) {
            return Err(format!(
                "`{s}`: the key must be a dotted path such as sensor.fov_deg"
            ));
        }
        Ok(Self::set(key, value.trim()))
    }
}

impl Override {
    /// `--set key=value`.
    pub fn set(key: &str, value: &str) -> Self {
        Self {
            key: key.to_string(),
            value: value.to_string(),
            flag: false,
        }
    }

    /// `--key value`, for the flags that set a top-level key (`--seed`, `--steps`).
    pub fn flag(key: &str, value: &str) -> Self {
        Self {
            flag: true,
            ..Self::set(key, value)
        }
    }

    fn label(&self) -> String {
        if self.flag {
            format!("--{} {}", self.key, self.value)
        } else {
            format!("--set {}={}", self.key, self.value)
        }
    }
}

impl Source {
    /// Reads a scenario file.
    pub fn read(path: &Path) -> Result<Self, ScenarioError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| {
            ScenarioError::one(name.clone(), format!("cannot read the scenario file: {e}"))
        })?;
        let base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Ok(Self {
            name,
            base_dir,
            text,
        })
    }
}

/// Parses, applies the overrides and validates. Every problem names the file, line:column (or the `--set`) and key.
pub fn load(source: &Source, overrides: &[Override]) -> Result<Scenario, ScenarioError> {
    // Phase 1: the file alone, so that its own errors point into its own text.
    let parsed: Scenario =
        toml::from_str(&source.text).map_err(|e| serde_problem(&e, &source.name, &source.text))?;
    let mut scenario = parsed;
    if !overrides.is_empty() {
        let mut table: toml::Table = toml::from_str(&source.text)
            .map_err(|e| serde_problem(&e, &source.name, &source.text))?;
        for o in overrides {
            apply_override(&mut table, o)?;
        }
        // Phase 2: the overridden document; any error here comes from an override.
        scenario = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| {
                ScenarioError::one(
                    overrides
                        .iter()
                        .map(Override::label)
                        .collect::<Vec<_>>()
                        .join(" "),
                    e.message().to_string(),
                )
            })?;
    }
    let problems = scenario.validate();
    if problems.is_empty() {
        scenario.resolve_paths(&source.base_dir);
        return Ok(scenario);
    }
    let spans = KeySpans::new(&source.text);
    let problems = problems
        .into_iter()
        .map(|(key, message)| {
            let value = lookup_value(&scenario, &key);
            let location = match overrides
                .iter()
                .rev()
                .find(|o| key == o.key || key.starts_with(&format!("{}.", o.key)))
            {
                Some(o) => o.label(),
                None => match spans.find(&key) {
                    Some(span) => format!("{}:{}", source.name, line_col(&source.text, span.start)),
                    None => format!("{} (not set in the file)", source.name),
                },
            };
            Problem {
                key,
                value,
                location,
                message,
            }
        })
        .collect();
    Err(ScenarioError { problems })
}

fn serde_problem(e: &toml::de::Error, name: &str, text: &str) -> ScenarioError {
    let location = match e.span() {
        Some(span) => format!("{name}:{}", line_col(text, span.start)),
        None => name.to_string(),
    };
    ScenarioError::one(location, e.message().trim().to_string())
}

/// `line:column`, both 1-based, of a byte offset.
fn line_col(text: &str, offset: usize) -> String {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    format!("{line}:{column}")
}

fn apply_override(table: &mut toml::Table, o: &Override) -> Result<(), ScenarioError> {
    // A value is read as TOML (number, bool, array, quoted string); anything else is taken as a bare string.
    let value = toml::from_str::<toml::Table>(&format!("v = {}", o.value))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(o.value.clone()));
    let parts: Vec<&str> = o.key.split('.').collect();
    let mut cursor = table;
    for (i, part) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        // Tables are created on the way; an array element (`robot.initial_pose.2`) must exist.
        let slot: &mut toml::Value = if last {
            cursor.insert(part.to_string(), value.clone());
            return Ok(());
        } else {
            cursor
                .entry(part.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        };
        match slot {
            toml::Value::Table(t) => cursor = t,
            toml::Value::Array(a) if i + 2 == parts.len() => {
                let index = parts[i + 1];
                let len = a.len();
                let element = index
                    .parse::<usize>()
                    .ok()
                    .and_then(|k| a.get_mut(k))
                    .ok_or_else(|| {
                        ScenarioError::one(
                            o.label(),
                            format!(
                                "`{}` has {len} elements; `{index}` is not one of 0..{len}",
                                parts[..=i].join(".")
                            ),
                        )
                    })?;
                *element = value;
                return Ok(());
            }
            _ => {
                return Err(ScenarioError::one(
                    o.label(),
                    format!(
                        "`{}` is not a table, so it has no key `{}`",
                        parts[..=i].join("."),
                        parts[i + 1]
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The value at a key path of the parsed scenario, rendered as TOML, for messages.
fn lookup_value(scenario: &Scenario, key: &str) -> Option<String> {
    let mut value = toml::Value::try_from(scenario).ok()?;
    for part in key.split('.') {
        value = match value {
            toml::Value::Table(mut t) => t.remove(part)?,
            toml::Value::Array(mut a) => {
                let i: usize = part.parse().ok()?;
                if i < a.len() {
                    a.swap_remove(i)
                } else {
                    return None;
                }
            }
            _ => return None,
        };
    }
    Some(value.to_string())
}

/// Byte spans of the key paths of a TOML text (array elements as numeric parts: `world.obstacles.2.radius`).
struct KeySpans {
    spans: Vec<(String, Range<usize>)>,
}

impl KeySpans {
    fn new(text: &str) -> Self {
        let mut spans = Vec::new();
        if let Ok(root) = toml::de::DeTable::parse(text) {
            Self::walk_table(root.get_ref(), "", &mut spans);
        }
        Self { spans }
    }

    fn walk_table(
        table: &toml::de::DeTable<'_>,
        prefix: &str,
        out: &mut Vec<(String, Range<usize>)>,
    ) {
        for (k, v) in table.iter() {
            let path = if prefix.is_empty() {
                k.get_ref().to_string()
            } else {
                format!("{prefix}.{}", k.get_ref())
            };
            Self::walk_value(v, &path, out);
        }
    }

    fn walk_value(
        value: &toml::Spanned<toml::de::DeValue<'_>>,
        path: &str,
        out: &mut Vec<(String, Range<usize>)>,
    ) {
        out.push((path.to_string(), value.span()));
        match value.get_ref() {
            toml::de::DeValue::Table(t) => Self::walk_table(t, path, out),
            toml::de::DeValue::Array(a) => {
                for (i, item) in a.iter().enumerate() {
                    Self::walk_value(item, &format!("{path}.{i}"), out);
                }
            }
            _ => {}
        }
    }

    /// The span of `key`, or of its nearest written ancestor.
    fn find(&self, key: &str) -> Option<Range<usize>> {
        let mut key = key;
        loop {
            if let Some((_, span)) = self.spans.iter().find(|(k, _)| k == key) {
                return Some(span.clone());
            }
            key = &key[..key.rfind('.')?];
        }
    }
}

/// Range checks: each returns `(key, message)` with a message saying what would be valid.
struct Checks {
    problems: Vec<(String, String)>,
}

impl Checks {
    fn fail(&mut self, key: impl Into<String>, message: impl Into<String>) {
        self.problems.push((key.into(), message.into()));
    }
    fn finite(&mut self, key: &str, v: f64) -> bool {
        if !v.is_finite() {
            self.fail(key, "must be a finite number");
        }
        v.is_finite()
    }
    fn positive(&mut self, key: &str, v: f64) {
        if self.finite(key, v) && v <= 0.0 {
            self.fail(key, "must be > 0");
        }
    }
    fn non_negative(&mut self, key: &str, v: f64) {
        if self.finite(key, v) && v < 0.0 {
            self.fail(key, "must be >= 0");
        }
    }
    fn in_range(&mut self, key: &str, v: f64, lo: f64, hi: f64, lo_open: bool, hi_open: bool) {
        if !self.finite(key, v) {
            return;
        }
        let ok_lo = if lo_open { v > lo } else { v >= lo };
        let ok_hi = if hi_open { v < hi } else { v <= hi };
        if !(ok_lo && ok_hi) {
            let l = if lo_open { '(' } else { '[' };
            let h = if hi_open { ')' } else { ']' };
            self.fail(key, format!("must be in {l}{lo}, {hi}{h}"));
        }
    }
    fn point(&mut self, key: &str, p: [f64; 2]) {
        for (i, v) in p.iter().enumerate() {
            self.finite(&format!("{key}.{i}"), *v);
        }
    }
}

impl Scenario {
    /// Checks every number's range and the cross-field rules; `(key path, what would be valid)` per problem.
    pub fn validate(&self) -> Vec<(String, String)> {
        let mut c = Checks {
            problems: Vec::new(),
        };
        let name_ok = |n: &str| {
            !n.is_empty()
                && !n.starts_with('.')
                && n.chars()
                    .all(|ch| ch.is_ascii_alphanumeric() || "-_.".contains(ch))
        };
        if !name_ok(&self.name) {
            c.fail(
                "name",
                "must be letters, digits, '-', '_' or '.' (not first): it names output files",
            );
        }
        if self.seed > i64::MAX as u64 {
            c.fail(
                "seed",
                format!("must be in [0, {}] (a TOML integer)", i64::MAX),
            );
        }
        c.in_range("dt", self.dt, 0.0, 10.0, true, false);
        if self.steps == 0 {
            c.fail("steps", "must be >= 1");
        }
        self.robot.check(&mut c);
        self.sensor.check(&mut c);
        self.filter.check(&mut c);
        if let Some(w) = &self.world {
            w.check(&mut c);
        }
        if let Some(p) = &self.plan {
            p.check(&mut c);
        }
        c.positive("controller.v_max", self.controller.v_max);
        c.positive("controller.omega_max_deg", self.controller.omega_max_deg);
        c.positive("controller.goal_tolerance", self.controller.goal_tolerance);
        match (&self.dataset, &self.world, &self.plan) {
            (Some(d), _, _) => d.check(&mut c),
            (None, None, _) => c.fail(
                "world",
                "a [world] section is required (or a [dataset] to replay)",
            ),
            (None, Some(_), None) => c.fail(
                "plan",
                "a [plan] section is required (or a [dataset] to replay)",
            ),
            (None, Some(_), Some(_)) => {}
        }
        if self.dataset.is_some() && (self.world.is_some() || self.plan.is_some()) {
            c.fail(
                "dataset",
                "a scenario replays a [dataset] or simulates a [world] with a [plan], not both",
            );
        }
        if !self.sensor.report_ids
            && self.filter.association == Association::KnownIds
            && self.dataset.is_none()
        {
            c.fail(
                "sensor.report_ids",
                "anonymous detections need a data association other than \"known_ids\" (the only one so far): set report_ids = true",
            );
        }
        match (self.dataset.as_ref().map(|d| d.format), self.filter.motion_noise) {
            (Some(DatasetFormat::Freiburg), MotionNoiseKind::Alphas) => c.fail(
                "filter.motion_noise",
                "the freiburg format records odometry increments: use \"additive\" with filter.additive_r",
            ),
            (Some(DatasetFormat::Utias), MotionNoiseKind::Additive) => c.fail(
                "filter.motion_noise",
                "utias logs are replayed in intervals of varying length, where a fixed R per step is meaningless: use \"alphas\"",
            ),
            _ => {}
        }
        if self.output.loop_closure_gap == 0 {
            c.fail("output.loop_closure_gap", "must be >= 1");
        }
        c.problems
    }

    /// Makes dataset paths absolute against the scenario's folder, so the resolved scenario runs from anywhere.
    fn resolve_paths(&mut self, base: &Path) {
        if let Some(d) = &mut self.dataset {
            for p in [&mut d.world, &mut d.sensor_data, &mut d.dir]
                .into_iter()
                .flatten()
            {
                if p.is_relative() {
                    let joined = base.join(&*p);
                    *p = std::path::absolute(&joined).unwrap_or(joined);
                }
            }
        }
    }

    /// The resolved scenario as TOML: `ekfslam run` on it repeats the run exactly.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot serialise the scenario: {e}\n"))
    }
}

impl Robot {
    fn check(&self, c: &mut Checks) {
        c.positive("robot.radius", self.radius);
        for (i, v) in self.initial_pose.iter().enumerate() {
            c.finite(&format!("robot.initial_pose.{i}"), *v);
        }
        for (i, v) in self.initial_sigma.iter().enumerate() {
            c.non_negative(&format!("robot.initial_sigma.{i}"), *v);
        }
        for (i, v) in self.alphas.iter().enumerate() {
            c.non_negative(&format!("robot.alphas.{i}"), *v);
        }
    }
}

impl Sensor {
    fn check(&self, c: &mut Checks) {
        c.non_negative("sensor.min_range", self.min_range);
        c.positive("sensor.max_range", self.max_range);
        if self.max_range.is_finite() && self.min_range >= self.max_range {
            c.fail(
                "sensor.max_range",
                format!("must be > sensor.min_range ({})", self.min_range),
            );
        }
        c.in_range("sensor.fov_deg", self.fov_deg, 0.0, 360.0, true, false);
        c.non_negative("sensor.sigma_range", self.sigma_range);
        c.non_negative("sensor.sigma_range_per_m", self.sigma_range_per_m);
        c.non_negative("sensor.sigma_bearing_deg", self.sigma_bearing_deg);
        c.non_negative("sensor.sigma_xy", self.sigma_xy);
        c.in_range("sensor.p_detect", self.p_detect, 0.0, 1.0, false, false);
        c.in_range(
            "sensor.clutter_rate",
            self.clutter_rate,
            0.0,
            ekfslam_sim::MAX_CLUTTER_RATE,
            false,
            false,
        );
        if self.period == 0 {
            c.fail(
                "sensor.period",
                "must be >= 1 (a scan every `period`-th step)",
            );
        }
    }
}

impl Filter {
    fn check(&self, c: &mut Checks) {
        if let Some(a) = self.alphas {
            for (i, v) in a.iter().enumerate() {
                c.non_negative(&format!("filter.alphas.{i}"), *v);
            }
        }
        for (i, v) in self.additive_r.iter().enumerate() {
            c.non_negative(&format!("filter.additive_r.{i}"), *v);
        }
        let options = [
            ("filter.sigma_range", self.sigma_range),
            ("filter.sigma_range_per_m", self.sigma_range_per_m),
            ("filter.sigma_bearing_deg", self.sigma_bearing_deg),
            ("filter.sigma_xy", self.sigma_xy),
        ];
        for (key, v) in options {
            if let Some(v) = v {
                c.non_negative(key, v);
            }
        }
        if let Some(s) = self.initial_sigma {
            for (i, v) in s.iter().enumerate() {
                c.non_negative(&format!("filter.initial_sigma.{i}"), *v);
            }
        }
        c.positive("filter.prior_variance", self.prior_variance);
    }
}

impl World {
    fn check(&self, c: &mut Checks) {
        let half_side = 0.5
            * (self.arena_max[0] - self.arena_min[0]).min(self.arena_max[1] - self.arena_min[1]);
        c.point("world.arena_min", self.arena_min);
        c.point("world.arena_max", self.arena_max);
        for i in 0..2 {
            if self.arena_max[i] <= self.arena_min[i] {
                c.fail(
                    format!("world.arena_max.{i}"),
                    format!("must be > world.arena_min.{i} ({})", self.arena_min[i]),
                );
            }
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            let key = format!("world.obstacles.{i}");
            match o {
                Obstacle::Box {
                    center,
                    half_extents,
                    angle_deg,
                } => {
                    c.point(&format!("{key}.center"), *center);
                    c.positive(&format!("{key}.half_extents.0"), half_extents[0]);
                    c.positive(&format!("{key}.half_extents.1"), half_extents[1]);
                    c.finite(&format!("{key}.angle_deg"), *angle_deg);
                }
                Obstacle::Circle { center, radius } => {
                    c.point(&format!("{key}.center"), *center);
                    c.positive(&format!("{key}.radius"), *radius);
                }
            }
        }
        let key = "world.landmarks";
        match &self.landmarks {
            Landmarks::List { points, ids } => {
                if points.is_empty() {
                    c.fail(format!("{key}.points"), "must list at least one landmark");
                }
                for (i, p) in points.iter().enumerate() {
                    c.point(&format!("{key}.points.{i}"), *p);
                }
                if let Some(ids) = ids {
                    if ids.len() != points.len() {
                        c.fail(
                            format!("{key}.ids"),
                            format!("must have one id per point ({})", points.len()),
                        );
                    }
                    let mut sorted = ids.clone();
                    sorted.sort_unstable();
                    if sorted.windows(2).any(|w| w[0] == w[1]) {
                        c.fail(format!("{key}.ids"), "ids must be unique");
                    }
                }
            }
            Landmarks::Boundary { count, inset } => {
                if *count == 0 {
                    c.fail(format!("{key}.count"), "must be >= 1");
                }
                c.in_range(&format!("{key}.inset"), *inset, 0.0, half_side, false, true);
            }
            Landmarks::Ring {
                center,
                radius,
                count,
            } => {
                c.point(&format!("{key}.center"), *center);
                c.positive(&format!("{key}.radius"), *radius);
                if *count == 0 {
                    c.fail(format!("{key}.count"), "must be >= 1");
                }
            }
            Landmarks::Grid { min, max, nx, ny } => {
                c.point(&format!("{key}.min"), *min);
                c.point(&format!("{key}.max"), *max);
                for i in 0..2 {
                    if max[i] < min[i] {
                        c.fail(
                            format!("{key}.max.{i}"),
                            format!("must be >= {key}.min.{i} ({})", min[i]),
                        );
                    }
                }
                if *nx == 0 || *ny == 0 {
                    c.fail(format!("{key}.nx"), "nx and ny must be >= 1");
                }
            }
            Landmarks::Random {
                count,
                min_spacing,
                margin,
            } => {
                if *count == 0 {
                    c.fail(format!("{key}.count"), "must be >= 1");
                }
                c.non_negative(&format!("{key}.min_spacing"), *min_spacing);
                c.in_range(
                    &format!("{key}.margin"),
                    *margin,
                    0.0,
                    half_side,
                    false,
                    true,
                );
            }
        }
    }
}

impl Plan {
    fn check(&self, c: &mut Checks) {
        match self {
            Plan::Square {
                side,
                laps,
                corners,
                corner_radius,
                ..
            } => {
                c.positive("plan.side", *side);
                if *laps == 0 {
                    c.fail("plan.laps", "must be >= 1");
                }
                if *corners == Corners::Round {
                    c.in_range(
                        "plan.corner_radius",
                        *corner_radius,
                        0.0,
                        side / 2.0,
                        true,
                        false,
                    );
                }
            }
            Plan::Octagon { side, laps, .. } => {
                c.positive("plan.side", *side);
                if *laps == 0 {
                    c.fail("plan.laps", "must be >= 1");
                }
            }
            Plan::Circle {
                v,
                omega_deg,
                duration,
            } => {
                c.finite("plan.v", *v);
                c.finite("plan.omega_deg", *omega_deg);
                c.positive("plan.duration", *duration);
            }
            Plan::Waypoints { points, laps } => {
                if points.is_empty() {
                    c.fail("plan.points", "must list at least one waypoint");
                }
                for (i, p) in points.iter().enumerate() {
                    c.point(&format!("plan.points.{i}"), *p);
                }
                if *laps == 0 {
                    c.fail("plan.laps", "must be >= 1");
                }
            }
            Plan::Schedule { segments } => {
                if segments.is_empty() {
                    c.fail("plan.segments", "must list at least one segment");
                }
                for (i, s) in segments.iter().enumerate() {
                    c.finite(&format!("plan.segments.{i}.v"), s.v);
                    c.finite(&format!("plan.segments.{i}.omega_deg"), s.omega_deg);
                    c.positive(&format!("plan.segments.{i}.duration"), s.duration);
                }
            }
        }
    }
}

impl Dataset {
    fn check(&self, c: &mut Checks) {
        match self.format {
            DatasetFormat::Freiburg => {
                if self.sensor_data.is_none() {
                    c.fail(
                        "dataset.sensor_data",
                        "the freiburg format needs `sensor_data` (path to sensor_data.dat)",
                    );
                }
                if self.dir.is_some() {
                    c.fail(
                        "dataset.dir",
                        "`dir` is for the utias format; use `world` and `sensor_data`",
                    );
                }
            }
            DatasetFormat::Utias => {
                if self.dir.is_none() {
                    c.fail(
                        "dataset.dir",
                        "the utias format needs `dir` (the folder with RobotN_*.dat)",
                    );
                }
                if !(1..=5).contains(&self.robot) {
                    c.fail("dataset.robot", "must be in 1..=5");
                }
            }
        }
    }
}
