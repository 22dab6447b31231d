//! Configuration of a simulated world, robot and sensor, with the field-by-field checks that need no geometry.
//! (Checks that do need it — the robot's start against the obstacles, landmarks inside obstacles — live in
//! [`crate::world`].)

use crate::car::Car;
use crate::error::SimError;
use crate::{Pose2, Real};
use std::f64::consts::TAU;

/// A point landmark with the id a sensor reports when association is known.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Landmark {
    pub id: u32,
    pub position: [Real; 2],
}

/// A static obstacle. Angles are in radians; a box's `half_extents` are along its own (rotated) axes.
#[derive(Clone, Debug, PartialEq)]
pub enum Obstacle {
    Box {
        center: [Real; 2],
        half_extents: [Real; 2],
        angle: Real,
    },
    Circle {
        center: [Real; 2],
        radius: Real,
    },
}

/// Where the landmarks are. Generated layouts number their landmarks `0..count` in generation order.
#[derive(Clone, Debug, PartialEq)]
pub enum LandmarkLayout {
    /// Explicit landmarks; ids must be unique.
    List(Vec<Landmark>),
    /// `count` landmarks evenly spaced along the rectangle `inset` metres inside the arena walls, the first at
    /// the `arena_min` corner, going counter-clockwise (first along +x).
    Boundary { count: usize, inset: Real },
    /// `count` landmarks evenly on a circle, the first at angle 0 (east of the centre), counter-clockwise.
    Ring {
        center: [Real; 2],
        radius: Real,
        count: usize,
    },
    /// An `nx` × `ny` lattice spanning `[min, max]` inclusive (a single row or column sits in the middle);
    /// ids run along x first.
    Grid {
        min: [Real; 2],
        max: [Real; 2],
        nx: usize,
        ny: usize,
    },
    /// Uniform in the arena shrunk by `margin`, at least `min_spacing` apart and outside every obstacle, drawn
    /// from the landmark stream by rejection sampling; an error when they cannot all be placed.
    Random {
        count: usize,
        min_spacing: Real,
        margin: Real,
    },
}

/// The static world: the arena `[arena_min, arena_max]` is closed by walls just outside it.
#[derive(Clone, Debug, PartialEq)]
pub struct WorldConfig {
    pub arena_min: [Real; 2],
    pub arena_max: [Real; 2],
    pub obstacles: Vec<Obstacle>,
    pub landmarks: LandmarkLayout,
}

/// How the robot moves.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum RobotModel {
    /// The velocity motion model of Probabilistic Robotics, noise from [`RobotConfig::alphas`].
    #[default]
    Velocity,
    /// An Ackermann car ([`Car`]), its pose at the laser, noise on its encoder speed and steering (the alphas
    /// are not used).
    Ackermann(Car),
}

/// The robot: a disc of `radius` moved by its model (the velocity model with noise `alphas`, or a car).
#[derive(Clone, Debug, PartialEq)]
pub struct RobotConfig {
    /// The disc that collides with walls and obstacles, centred on the pose (for a car: at its laser).
    pub radius: Real,
    /// μ0, the pose the filter is told the robot starts at.
    pub initial_pose: Pose2,
    /// Σ0 over (x, y, θ). When non-zero the true start is drawn from N(μ0, Σ0) with the initial-pose stream,
    /// so a Monte-Carlo run's prior is honest. Must be symmetric positive semi-definite.
    pub initial_cov: [[Real; 3]; 3],
    /// α1…α6 of Probabilistic Robotics table 5.3; each pair weighs v² and ω² into a *variance*:
    /// var(v̂) = α1 v² + α2 ω², var(ω̂) = α3 v² + α4 ω², var(γ̂) = α5 v² + α6 ω².
    pub alphas: [Real; 6],
    /// Where the motion noise enters: the motion (the truth) or the odometry reading (what the filter is told).
    pub noise: NoiseMode,
    pub model: RobotModel,
}

/// Where the motion noise enters. Both modes draw the same three normals per step from the motion stream and
/// scale them by the same α-variances of the command (v, ω), so a seed gives the same ε in either mode: what
/// one mode adds to the truth, the other adds to the reading.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum NoiseMode {
    /// Thrun's actuation noise (table 5.3): the robot executes the perturbed command (v̂, ω̂) and the final
    /// rotation γ̂; the filter is told the command itself.
    #[default]
    Actuation,
    /// Odometry noise (Huang et al.; the UTIAS data): the robot executes the command exactly, and the filter is
    /// told a noisy reading (v̂, ω̂, γ̂) of it; see [`crate::Odometry`].
    Odometry,
}

/// What a detection measures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeasurementKind {
    /// Range (m) and bearing (rad, robot frame, wrapped to (−π, π]).
    RangeBearing,
    /// The landmark's position in the robot frame, z = R(θ)ᵀ (m − p).
    Cartesian,
}

/// The sensor. A landmark is a candidate when `min_range <= r <= max_range`, `|bearing| <= fov / 2` and the
/// line of sight from the robot centre is clear.
#[derive(Clone, Debug, PartialEq)]
pub struct SensorConfig {
    pub kind: MeasurementKind,
    pub min_range: Real,
    pub max_range: Real,
    /// Full field of view in radians, in (0, 2π].
    pub fov: Real,
    /// σ_range = sigma_range0 + k_range · (true range), in metres.
    pub sigma_range0: Real,
    pub k_range: Real,
    /// Standard deviation of the bearing, radians.
    pub sigma_bearing: Real,
    /// Cartesian kind: standard deviation of each robot-frame coordinate, metres.
    pub sigma_xy: Real,
    /// Probability that a candidate landmark is detected.
    pub p_detect: Real,
    /// Mean of the Poisson number of false detections per scan, uniform in bearing over the FOV and in range
    /// over `[min_range, max_range]`.
    pub clutter_rate: Real,
    /// Whether detections carry the landmark id (known association). Clutter never has an id.
    pub report_ids: bool,
    /// A scan every `period`-th step (>= 1).
    pub period: u32,
}

/// Everything the simulator needs besides the seed.
#[derive(Clone, Debug, PartialEq)]
pub struct SimConfig {
    pub world: WorldConfig,
    pub robot: RobotConfig,
    pub sensor: SensorConfig,
    /// Time step, seconds.
    pub dt: Real,
    /// Turns off motion and sensor noise, misses (p_detect treated as 1), clutter and the Σ0 draw.
    pub noise_free: bool,
}

/// The largest clutter rate accepted: far beyond any useful scenario, and it keeps one scan's cost bounded.
pub const MAX_CLUTTER_RATE: Real = 10_000.0;

impl SimConfig {
    /// Checks every field on its own (ranges, signs, finiteness). Geometric checks come later, with the world.
    pub fn validate_fields(&self) -> Result<(), SimError> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(invalid(
                "dt",
                self.dt,
                "must be a positive number of seconds",
            ));
        }
        self.world.validate_fields()?;
        self.robot.validate_fields()?;
        self.sensor.validate_fields()?;
        self.validate_size_limits()
    }
}

/// The most landmarks a world may have, listed or generated. Far beyond what a dense EKF carries (its covariance
/// of 10⁴ landmarks is 3.2 GB), and it keeps generating a layout (O(count) memory, O(count²) spacing checks for
/// the random one) cheap.
pub const MAX_LANDMARKS: usize = 10_000;

/// The largest |coordinate| of the arena's corners, metres. The simulator's tolerances are absolute (a 1 µm
/// contact skin, 1 nm of allowed overlap) and its walls are as thick as the arena is large. At this scale f64
/// rounding (ulps of 1e-10 to 2e-10 m, the walls reaching 2e6 m) stays thousands of times below the skin: a
/// bump stops 1 µm off the wall to 1e-11 m. At 1e12 m it stops 0.1 mm off, and with `arena_max = [1e16, 1e16]`
/// a wall face moves by a metre and every step bumps.
pub const MAX_ARENA_COORDINATE: Real = 1e6;

/// The smallest robot radius, metres: 100 times the contact skin the robot keeps to what it bumps into. Together
/// with [`MAX_ARENA_COORDINATE`] it bounds the arena's extent relative to the robot (at most 2·10¹⁰ radii).
pub const MIN_ROBOT_RADIUS: Real = 1e-4;

impl SimConfig {
    /// Sizes a user controls that would exhaust memory or f64 precision, each refused with the field and the
    /// limit. Run after the field checks (the values are finite and signed correctly).
    fn validate_size_limits(&self) -> Result<(), SimError> {
        let world = &self.world;
        for (field, corner) in [
            ("world.arena_min", world.arena_min),
            ("world.arena_max", world.arena_max),
        ] {
            if corner.iter().any(|c| c.abs() > MAX_ARENA_COORDINATE) {
                return Err(SimError::InvalidValue {
                    field: field.into(),
                    reason: format!(
                        "{corner:?} is beyond the limit of ±{MAX_ARENA_COORDINATE:e} m per coordinate \
                         (f64 rounding at larger scales reaches the simulator's 1 µm contact tolerance)"
                    ),
                });
            }
        }
        if self.robot.radius < MIN_ROBOT_RADIUS {
            return Err(invalid(
                "robot.radius",
                self.robot.radius,
                &format!(
                    "is below the limit of {MIN_ROBOT_RADIUS} m (100 times the 1 µm contact skin)"
                ),
            ));
        }
        let (field, count) = match &world.landmarks {
            LandmarkLayout::List(list) => ("world.landmarks", list.len()),
            LandmarkLayout::Boundary { count, .. }
            | LandmarkLayout::Ring { count, .. }
            | LandmarkLayout::Random { count, .. } => ("world.landmarks.count", *count),
            LandmarkLayout::Grid { nx, ny, .. } => {
                ("world.landmarks.nx × ny", nx.saturating_mul(*ny))
            }
        };
        if count > MAX_LANDMARKS {
            return Err(SimError::InvalidValue {
                field: field.into(),
                reason: format!("{count} landmarks exceed the limit of {MAX_LANDMARKS}"),
            });
        }
        Ok(())
    }
}

impl WorldConfig {
    /// The world's field rules (the one home of the arena, obstacle and landmark rules: the harness applies them to
    /// scenario files too). The first rule broken is the error.
    pub fn validate_fields(&self) -> Result<(), SimError> {
        let [x0, y0] = self.arena_min;
        let [x1, y1] = self.arena_max;
        if ![x0, y0, x1, y1].iter().all(|v| v.is_finite()) {
            return Err(SimError::InvalidValue {
                field: "world.arena_min/arena_max".into(),
                reason: "must be finite".into(),
            });
        }
        if !(x1 > x0 && y1 > y0) {
            return Err(SimError::InvalidValue {
                field: "world.arena_max".into(),
                reason: format!(
                    "({x1}, {y1}) must exceed world.arena_min ({x0}, {y0}) in both x and y"
                ),
            });
        }
        for (i, obstacle) in self.obstacles.iter().enumerate() {
            obstacle.validate_fields(i)?;
        }
        self.landmarks
            .validate_fields(self.arena_min, self.arena_max)
    }
}

impl Obstacle {
    fn validate_fields(&self, index: usize) -> Result<(), SimError> {
        let field = |name: &str| format!("world.obstacles[{index}].{name}");
        match self {
            Obstacle::Box {
                center,
                half_extents,
                angle,
            } => {
                check_point(&field("center"), *center)?;
                if !half_extents.iter().all(|h| h.is_finite() && *h > 0.0) {
                    return Err(SimError::InvalidValue {
                        field: field("half_extents"),
                        reason: format!("{half_extents:?} must both be positive"),
                    });
                }
                if !angle.is_finite() {
                    return Err(invalid(&field("angle"), *angle, "must be finite"));
                }
            }
            Obstacle::Circle { center, radius } => {
                check_point(&field("center"), *center)?;
                if !(radius.is_finite() && *radius > 0.0) {
                    return Err(invalid(&field("radius"), *radius, "must be positive"));
                }
            }
        }
        Ok(())
    }
}

impl LandmarkLayout {
    fn validate_fields(&self, arena_min: [Real; 2], arena_max: [Real; 2]) -> Result<(), SimError> {
        let field = "world.landmarks";
        match self {
            LandmarkLayout::List(list) => {
                if list.is_empty() {
                    return Err(SimError::NoLandmarks);
                }
                for (i, landmark) in list.iter().enumerate() {
                    check_point(&format!("{field}[{i}].position"), landmark.position)?;
                }
                let mut ids: Vec<u32> = list.iter().map(|l| l.id).collect();
                ids.sort_unstable();
                if let Some(pair) = ids.windows(2).find(|w| w[0] == w[1]) {
                    return Err(SimError::DuplicateLandmarkId { id: pair[0] });
                }
            }
            LandmarkLayout::Boundary { count, inset } => {
                check_count(*count)?;
                let smaller_side = (arena_max[0] - arena_min[0]).min(arena_max[1] - arena_min[1]);
                if !(inset.is_finite() && *inset >= 0.0 && 2.0 * inset < smaller_side) {
                    return Err(invalid(
                        "world.landmarks.inset",
                        *inset,
                        &format!(
                            "must be >= 0 and less than half the arena's smaller side ({smaller_side})"
                        ),
                    ));
                }
            }
            LandmarkLayout::Ring {
                center,
                radius,
                count,
            } => {
                check_count(*count)?;
                check_point("world.landmarks.center", *center)?;
                if !(radius.is_finite() && *radius > 0.0) {
                    return Err(invalid(
                        "world.landmarks.radius",
                        *radius,
                        "must be positive",
                    ));
                }
            }
            LandmarkLayout::Grid { min, max, nx, ny } => {
                check_count(nx.saturating_mul(*ny))?;
                check_point("world.landmarks.min", *min)?;
                check_point("world.landmarks.max", *max)?;
                if !(max[0] >= min[0] && max[1] >= min[1]) {
                    return Err(SimError::InvalidValue {
                        field: "world.landmarks.max".into(),
                        reason: format!(
                            "{max:?} must be >= world.landmarks.min {min:?} in both x and y"
                        ),
                    });
                }
            }
            LandmarkLayout::Random {
                count,
                min_spacing,
                margin,
            } => {
                check_count(*count)?;
                if !(min_spacing.is_finite() && *min_spacing >= 0.0) {
                    return Err(invalid(
                        "world.landmarks.min_spacing",
                        *min_spacing,
                        "must be >= 0",
                    ));
                }
                let smaller_side = (arena_max[0] - arena_min[0]).min(arena_max[1] - arena_min[1]);
                if !(margin.is_finite() && *margin >= 0.0 && 2.0 * margin < smaller_side) {
                    return Err(invalid(
                        "world.landmarks.margin",
                        *margin,
                        &format!(
                            "must be >= 0 and less than half the arena's smaller side ({smaller_side})"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// What one number of the configuration must satisfy, stated once as data: the simulator checks its SI values with
/// it, and a front end that spells a field in other units (degrees for radians) reports the same rule in its own
/// units ([`Rule::describe`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rule {
    /// Finite.
    Finite,
    /// Finite and ≥ 0.
    NonNegative,
    /// Finite and > 0.
    Positive,
    /// In (0, max].
    PositiveUpTo(Real),
    /// In (0, max).
    PositiveBelow(Real),
    /// In [0, max].
    Within(Real),
    /// At least min (an integer count such as a period).
    AtLeast(Real),
    /// |value| ≤ max.
    MagnitudeAtMost(Real),
}

impl Rule {
    /// Whether an SI `value` obeys the rule.
    pub fn holds(self, value: Real) -> bool {
        value.is_finite()
            && match self {
                Rule::Finite => true,
                Rule::NonNegative => value >= 0.0,
                Rule::Positive => value > 0.0,
                Rule::PositiveUpTo(max) => value > 0.0 && value <= max,
                Rule::PositiveBelow(max) => value > 0.0 && value < max,
                Rule::Within(max) => (0.0..=max).contains(&value),
                Rule::AtLeast(min) => value >= min,
                // A bound computed in another unit may carry a last-bit error: 1e-12 relative slack.
                Rule::MagnitudeAtMost(max) => value.abs() <= max * (1.0 + 1e-12),
            }
    }

    /// What would be valid, for a field spelled in units of `1/scale` SI units (`scale` = 180/π for degrees, 1 for
    /// SI): e.g. "must be in (0, 360]".
    pub fn describe(self, scale: Real) -> String {
        match self {
            Rule::Finite => "must be a finite number".into(),
            Rule::NonNegative => "must be >= 0".into(),
            Rule::Positive => "must be > 0".into(),
            Rule::PositiveUpTo(max) => format!("must be in (0, {}]", round_bound(max * scale)),
            Rule::PositiveBelow(max) => format!("must be in (0, {})", round_bound(max * scale)),
            Rule::Within(max) => format!("must be in [0, {}]", round_bound(max * scale)),
            Rule::AtLeast(min) => format!("must be >= {}", round_bound(min * scale)),
            Rule::MagnitudeAtMost(max) => {
                format!("must be within ±{}", round_bound(max * scale))
            }
        }
    }
}

/// A bound converted to other units, without the last-bit noise of the conversion (2π · 180/π prints as 360).
fn round_bound(v: Real) -> Real {
    let rounded = (v * 1e9).round() / 1e9;
    if (rounded - v).abs() <= 1e-12 * v.abs().max(1.0) {
        rounded
    } else {
        v
    }
}

/// One field's rule: its name (as the simulator spells it), the rule, and the field's value(s) read from a
/// configuration (an array field gives one value per element).
pub struct FieldRule<C> {
    pub field: &'static str,
    pub rule: Rule,
    pub values: fn(&C) -> Vec<Real>,
}

impl<C> FieldRule<C> {
    /// Each element that breaks the rule: (element index, or `None` for a scalar field; the value).
    pub fn violations(&self, config: &C) -> Vec<(Option<usize>, Real)> {
        let values = (self.values)(config);
        let array = values.len() > 1;
        values
            .into_iter()
            .enumerate()
            .filter(|(_, v)| !self.rule.holds(*v))
            .map(|(i, v)| (array.then_some(i), v))
            .collect()
    }
}

impl RobotConfig {
    /// The robot's single-field rules (Σ0's positive semi-definiteness is checked with the world).
    pub const RULES: &'static [FieldRule<RobotConfig>] = &[
        FieldRule {
            field: "radius",
            rule: Rule::Positive,
            values: |r| vec![r.radius],
        },
        FieldRule {
            field: "initial_pose",
            rule: Rule::Finite,
            values: |r| vec![r.initial_pose.x, r.initial_pose.y, r.initial_pose.theta],
        },
        FieldRule {
            field: "alphas",
            rule: Rule::NonNegative,
            values: |r| r.alphas.to_vec(),
        },
    ];

    fn validate_fields(&self) -> Result<(), SimError> {
        first_violation("robot", Self::RULES, self)?;
        if let RobotModel::Ackermann(car) = &self.model {
            first_violation("robot.car", Car::RULES, car)?;
            if car.max_steering.tan() * car.encoder_offset.abs() >= car.wheel_base {
                return Err(invalid(
                    "robot.car.max_steering",
                    car.max_steering,
                    "must keep tan(max_steering) |encoder_offset| < wheel_base (beyond it the encoder wheel stands still)",
                ));
            }
        }
        if !self.initial_cov.iter().flatten().all(|v| v.is_finite()) {
            return Err(SimError::InitialCovNotPsd {
                reason: "it has a non-finite entry".into(),
            });
        }
        Ok(())
    }
}

impl Car {
    /// The car's single-field rules (the steering lock against the encoder wheel is checked with the robot).
    pub const RULES: &'static [FieldRule<Car>] = &[
        FieldRule {
            field: "wheel_base",
            rule: Rule::Positive,
            values: |c| vec![c.wheel_base],
        },
        FieldRule {
            field: "encoder_offset",
            rule: Rule::Finite,
            values: |c| vec![c.encoder_offset],
        },
        FieldRule {
            field: "laser_ahead",
            rule: Rule::Finite,
            values: |c| vec![c.laser_ahead],
        },
        FieldRule {
            field: "laser_sideways",
            rule: Rule::Finite,
            values: |c| vec![c.laser_sideways],
        },
        FieldRule {
            field: "max_steering",
            rule: Rule::PositiveBelow(std::f64::consts::FRAC_PI_2),
            values: |c| vec![c.max_steering],
        },
        FieldRule {
            field: "sigma_speed",
            rule: Rule::NonNegative,
            values: |c| vec![c.sigma_speed],
        },
        FieldRule {
            field: "sigma_steering",
            rule: Rule::NonNegative,
            values: |c| vec![c.sigma_steering],
        },
    ];
}

impl SensorConfig {
    /// The sensor's single-field rules; [`SensorConfig::range_order`] is the one rule across fields.
    pub const RULES: &'static [FieldRule<SensorConfig>] = &[
        FieldRule {
            field: "min_range",
            rule: Rule::NonNegative,
            values: |s| vec![s.min_range],
        },
        FieldRule {
            field: "max_range",
            rule: Rule::Positive,
            values: |s| vec![s.max_range],
        },
        FieldRule {
            field: "fov",
            rule: Rule::PositiveUpTo(TAU),
            values: |s| vec![s.fov],
        },
        FieldRule {
            field: "sigma_range0",
            rule: Rule::NonNegative,
            values: |s| vec![s.sigma_range0],
        },
        FieldRule {
            field: "k_range",
            rule: Rule::NonNegative,
            values: |s| vec![s.k_range],
        },
        FieldRule {
            field: "sigma_bearing",
            rule: Rule::NonNegative,
            values: |s| vec![s.sigma_bearing],
        },
        FieldRule {
            field: "sigma_xy",
            rule: Rule::NonNegative,
            values: |s| vec![s.sigma_xy],
        },
        FieldRule {
            field: "p_detect",
            rule: Rule::Within(1.0),
            values: |s| vec![s.p_detect],
        },
        FieldRule {
            field: "clutter_rate",
            rule: Rule::Within(MAX_CLUTTER_RATE),
            values: |s| vec![s.clutter_rate],
        },
        FieldRule {
            field: "period",
            rule: Rule::AtLeast(1.0),
            values: |s| vec![s.period as Real],
        },
    ];

    /// The rule across fields: `max_range` must exceed `min_range` (when both are finite). `Err` says what would be
    /// valid, for the field `max_range`.
    pub fn range_order(min_range: Real, max_range: Real) -> Result<(), String> {
        if !(min_range.is_finite() && max_range.is_finite()) || max_range > min_range {
            Ok(())
        } else {
            Err(format!("must exceed sensor.min_range ({min_range})"))
        }
    }

    fn validate_fields(&self) -> Result<(), SimError> {
        first_violation("sensor", Self::RULES, self)?;
        Self::range_order(self.min_range, self.max_range).map_err(|rule| SimError::InvalidValue {
            field: "sensor.max_range".into(),
            reason: format!("{} {rule}", self.max_range),
        })
    }
}

/// The first broken rule of `rules` on `config`, as the simulator reports it (`section.field[i]: value rule`).
fn first_violation<C>(section: &str, rules: &[FieldRule<C>], config: &C) -> Result<(), SimError> {
    for r in rules {
        if let Some((index, value)) = r.violations(config).into_iter().next() {
            let field = match index {
                Some(i) => format!("{section}.{}[{i}]", r.field),
                None => format!("{section}.{}", r.field),
            };
            return Err(invalid(&field, value, &r.rule.describe(1.0)));
        }
    }
    Ok(())
}

fn invalid(field: &str, value: Real, rule: &str) -> SimError {
    SimError::InvalidValue {
        field: field.into(),
        reason: format!("{value} {rule}"),
    }
}

fn check_point(field: &str, point: [Real; 2]) -> Result<(), SimError> {
    if point.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(SimError::InvalidValue {
            field: field.into(),
            reason: format!("{point:?} must be finite"),
        })
    }
}

fn check_count(count: usize) -> Result<(), SimError> {
    if count == 0 {
        Err(SimError::NoLandmarks)
    } else {
        Ok(())
    }
}
