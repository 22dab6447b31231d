//! Inputs of the filter: controls, observations and the configuration.

use crate::{Matrix2, Matrix3, Real, Vector2};

/// One motion command, in the form the motion model consumes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Control {
    /// Translational speed `v` (m/s) and turn rate `omega` (rad/s) held for `dt` seconds (Probabilistic Robotics
    /// velocity model, exact circular arc).
    Velocity { v: Real, omega: Real, dt: Real },
    /// Rotate by `rot1`, translate by `trans`, rotate by `rot2` (Probabilistic Robotics odometry model).
    Odometry { rot1: Real, trans: Real, rot2: Real },
    /// An Ackermann car's encoder speed `speed` (m/s) and steering angle `steering` (rad, positive left) held
    /// for `dt` seconds, with the car's dimensions: [`crate::models::ackermann_motion`] (Guivant and Nebot),
    /// the state at the laser.
    Ackermann {
        speed: Real,
        steering: Real,
        dt: Real,
        car: crate::models::CarGeometry,
    },
}

/// The motion noise the filter assumes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MotionNoise {
    /// For [`Control::Velocity`]: `M = diag(a1 v^2 + a2 w^2, a3 v^2 + a4 w^2, a5 v^2 + a6 w^2)` over
    /// `(v, w, gamma)`, mapped into the pose as `V M V^T` (`gamma` is the final rotation rate).
    VelocityAlpha([Real; 6]),
    /// For [`Control::Odometry`]: `M = diag(a1 rot1^2 + a2 trans^2, a3 trans^2 + a4 (rot1^2 + rot2^2),
    /// a1 rot2^2 + a2 trans^2)` over `(rot1, trans, rot2)`, mapped as `V M V^T`.
    OdometryAlpha([Real; 4]),
    /// For [`Control::Ackermann`]: `M = diag(sigma_speed^2, sigma_steering^2)` over the encoder speed (m/s) and
    /// the steering angle (rad), the standard deviations of their errors over one step, mapped as `V M V^T`
    /// with `V = dg/d(speed, steering)`. The speed's term does not vanish at rest: a standing car's pose
    /// uncertainty grows by about `(sigma_speed dt)^2` per step.
    Ackermann {
        sigma_speed: Real,
        sigma_steering: Real,
    },
    /// A fixed `R` added to the robot block each prediction, for any control (the Freiburg exercise uses
    /// `diag(0.1, 0.1, 0.01)`).
    Additive(Matrix3<Real>),
}

/// A measurement of one landmark, in the robot frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Measurement {
    /// Range (m) and bearing (rad, from the robot's heading; any value, it is wrapped where differences form).
    RangeBearing { range: Real, bearing: Real },
    /// The landmark's position relative to the robot, in the robot frame: `z = R(theta)^T (m - p)`.
    Cartesian { x: Real, y: Real },
}

impl Measurement {
    /// The measurement as a plain 2-vector: `(range, bearing)` or `(x, y)`.
    pub fn vector(&self) -> Vector2<Real> {
        match *self {
            Measurement::RangeBearing { range, bearing } => Vector2::new(range, bearing),
            Measurement::Cartesian { x, y } => Vector2::new(x, y),
        }
    }

    /// A measurement of the same kind with the components of `v`.
    pub fn with_vector(&self, v: &Vector2<Real>) -> Measurement {
        match self {
            Measurement::RangeBearing { .. } => Measurement::RangeBearing {
                range: v.x,
                bearing: v.y,
            },
            Measurement::Cartesian { .. } => Measurement::Cartesian { x: v.x, y: v.y },
        }
    }
}

/// How the noise of one observation is computed: the filter's ASSUMED measurement noise `Q`.
///
/// A range-dependent noise must not be evaluated at the measured range: `Q` would then depend on the noise
/// itself (long readings get less weight) and the map is pulled towards the robot by about `2 k_r sigma`. So the
/// filter evaluates the model where the measurement is expected:
///
/// - a re-observation: at the filter's own predicted measurement `h(x)` (sequential mode: the state as corrected
///   by the observations fused before it in the step; batch mode: the predicted state);
/// - a landmark seen for the first time: at the measured `z` (no prediction exists);
/// - the ideal reference ([`crate::IdealEkf`]): at the true measurement `h(x_true)`, as the simulator draws it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MeasurementNoise {
    /// A constant `Q` (Freiburg, Cartesian sensors). Must be symmetric positive semi-definite.
    Fixed(Matrix2<Real>),
    /// For range-bearing measurements: `Q = diag(sigma_r^2, sigma_bearing^2)` with
    /// `sigma_r = sigma_range + sigma_range_per_m * r`, `r` the range at the evaluation point (above). All three
    /// must be finite and non-negative.
    RangeBearing {
        sigma_range: Real,
        sigma_range_per_m: Real,
        sigma_bearing: Real,
    },
}

impl MeasurementNoise {
    /// `Q` evaluated at the measurement vector `at` (`(range, bearing)` or `(x, y)`); only the range-bearing
    /// model looks at it, through `|at.x|`.
    pub fn cov_at(&self, at: &Vector2<Real>) -> Matrix2<Real> {
        match *self {
            MeasurementNoise::Fixed(q) => q,
            MeasurementNoise::RangeBearing {
                sigma_range,
                sigma_range_per_m,
                sigma_bearing,
            } => {
                let sr = sigma_range + sigma_range_per_m * at.x.abs();
                Matrix2::new(sr * sr, 0.0, 0.0, sigma_bearing * sigma_bearing)
            }
        }
    }
}

impl From<Matrix2<Real>> for MeasurementNoise {
    fn from(q: Matrix2<Real>) -> Self {
        MeasurementNoise::Fixed(q)
    }
}

/// One observation as the filter gets it: the measurement and the model of its assumed noise, which the filter
/// evaluates (see [`MeasurementNoise`] for where).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    /// The landmark's identity when known; `None` for anonymous returns (clutter).
    pub id: Option<u64>,
    pub z: Measurement,
    pub noise: MeasurementNoise,
}

/// How the observations of one update are fused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UpdateMode {
    /// One observation after the other, each linearised at the state the previous ones produced.
    Sequential,
    /// All observations stacked into one correction, linearised at the predicted state.
    Batch,
}

/// How the covariance is corrected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CovarianceUpdate {
    /// `Sigma' = Sigma - K S K^T`.
    Standard,
    /// `Sigma' = (I - K H) Sigma (I - K H)^T + K Q K^T`, first-order insensitive to errors in the gain.
    Joseph,
}

/// How a landmark seen for the first time enters the state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LandmarkInit {
    /// `m = g(pose, z)`, `Sigma_mm = Gr Sigma_rr Gr^T + Gz Q Gz^T`, `Sigma_mx = Gr Sigma_rx`. The observation only
    /// initialises (after the step's re-observations corrected the state); it is not fused again and has no NIS.
    CrossCovariance,
    /// Freiburg course-exact mode: mean from the first observation, covariance `variance * I`, no cross terms; the
    /// observation is still part of that step's correction, with zero innovation.
    Prior { variance: Real },
}

/// How observations are matched to landmarks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Association {
    /// By the id each observation carries; an observation without id is rejected. No landmark management.
    KnownIds,
    /// Without ids (any id given is ignored): each scan is associated by [`crate::association`] (NN, GNN or JCBB)
    /// and the map is managed by [`crate::landmarks`] (tentative, confirmed, removed). The standard
    /// [`crate::EkfSlam`], [`crate::FejEkf`] and [`crate::OcEkf`] offer it
    /// ([`crate::FilterKind::associates_without_ids`]); [`crate::build_filter`] refuses it for the others.
    Anonymous(AnonymousAssociation),
}

/// The settings of association without ids.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AnonymousAssociation {
    pub association: crate::association::AssociationConfig,
    pub management: crate::landmarks::ManagementConfig,
    /// Where the filter expects to see the landmarks it maps, for their quality score.
    pub view: ViewLimits,
}

/// The part of the sensor's view in which a mapped landmark is expected to be seen: predicted range in
/// `[min_range, max_range]` and bearing within `fov / 2` of the heading (radians). Give limits shrunk by a margin
/// (the harness uses 10 %), so that a landmark at the edge is not called missed when the estimate is slightly off.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewLimits {
    pub min_range: Real,
    pub max_range: Real,
    pub fov: Real,
}

/// A gate on every re-observation's own innovation, against gross outliers whatever the association (with
/// known ids nothing else would stop one): an observation whose NIS `nu^T S^-1 nu` exceeds `chi2_2(1 - alpha)`
/// is rejected ([`crate::RejectReason::InnovationGate`]), counted ([`crate::UpdateReport::gated`]) and reported
/// with the innovation it was gated on, and takes no part in the correction.
///
/// The NIS is the observation's alone against the state before the update (the predicted state), with the
/// variant's own `H` and `Q`: in sequential mode the NIS its correction reports may differ, since that one is
/// taken after the observations before it. First sightings have no innovation and are not gated. Without ids,
/// association has paired the observation first (its decision stays [`crate::AssociationDecision::Paired`],
/// the landmark counts as seen); the gate then acts only where it is tighter than the pairing gate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InnovationGate {
    /// The probability that a consistent observation is rejected, in (0, 1): 1e-4 gates at NIS 18.4.
    pub alpha: Real,
}

/// Everything that selects the filter's behaviour.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterConfig {
    pub motion_noise: MotionNoise,
    pub update_mode: UpdateMode,
    pub covariance_update: CovarianceUpdate,
    pub landmark_init: LandmarkInit,
    pub association: Association,
    /// Off (`None`) unless set: see [`InnovationGate`]. The covariance-form variants (`ekf`, `ideal`, `fej`,
    /// `oc`, `iekf`) offer it; the information filter and the UKF refuse it.
    pub innovation_gate: Option<InnovationGate>,
}

impl FilterConfig {
    /// The textbook defaults for a motion noise: sequential, standard covariance update, full cross-covariance
    /// initialisation, known ids, no innovation gate.
    pub fn new(motion_noise: MotionNoise) -> Self {
        Self {
            motion_noise,
            update_mode: UpdateMode::Sequential,
            covariance_update: CovarianceUpdate::Standard,
            landmark_init: LandmarkInit::CrossCovariance,
            association: Association::KnownIds,
            innovation_gate: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measurement_kinds_round_trip_through_vectors() {
        let z = Measurement::RangeBearing {
            range: 2.0,
            bearing: 0.5,
        };
        assert_eq!(z.with_vector(&z.vector()), z);
        let z = Measurement::Cartesian { x: -1.0, y: 3.0 };
        assert_eq!(z.with_vector(&z.vector()), z);
    }
}
