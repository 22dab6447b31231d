//! The filter's error type. Every message names the step (number of predictions so far) and, where one is
//! involved, the landmark.

/// Why a filter operation failed. A failed operation leaves the filter's state unchanged.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FilterError {
    /// A matrix that must be positive definite is not (an innovation covariance `S`, or a covariance whose
    /// inverse is needed). Never replaced by a substitute such as the identity.
    #[error("step {step}{}: innovation covariance S is not positive definite", on_landmark(.landmark))]
    NotPositiveDefinite { step: u64, landmark: Option<u64> },
    /// A computed or supplied value is NaN or infinite.
    #[error("step {step}{}: {what} is not finite", on_landmark(.landmark))]
    NonFinite {
        step: u64,
        what: &'static str,
        landmark: Option<u64>,
    },
    /// A supplied covariance is not symmetric positive semi-definite.
    #[error("step {step}{}: {what} is not a symmetric positive semi-definite covariance", on_landmark(.landmark))]
    InvalidCovariance {
        step: u64,
        what: &'static str,
        landmark: Option<u64>,
    },
    /// The motion noise model does not fit the kind of control given.
    #[error("step {step}: motion noise {noise} cannot be used with a {control} control")]
    NoiseDoesNotFitControl {
        step: u64,
        control: &'static str,
        noise: &'static str,
    },
    /// A range-bearing noise model given with a measurement of another kind.
    #[error(
        "step {step}, landmark {landmark}: a range-bearing noise model needs a range-bearing measurement"
    )]
    NoiseDoesNotFitMeasurement { step: u64, landmark: u64 },
    /// A car control whose steering leaves the car model: `|steering| >= pi/2`, or so sharp that the encoder
    /// wheel would stand still or run backwards (`1 - tan(steering) H / L <= 0`).
    #[error(
        "step {step}: steering {steering} rad is beyond the car model (|steering| < pi/2 and tan(steering) H / L < 1 needed)"
    )]
    SteeringBeyondModel { step: u64, steering: f64 },
    /// A car control with a wheel base that is not positive, or a dimension that is not finite.
    #[error("step {step}: the car's wheel base must be positive and its dimensions finite")]
    InvalidCar { step: u64 },
    /// The innovation gate's significance is not in (0, 1).
    #[error("innovation gate alpha = {alpha}: must be in (0, 1)")]
    InvalidInnovationGate { alpha: f64 },
    /// A velocity control with a negative time step.
    #[error("step {step}: time step dt = {dt} is negative")]
    NegativeTimeStep { step: u64, dt: f64 },
    /// The ideal (truth-linearised) update was not given the true position of an observed landmark.
    #[error("step {step}, landmark {landmark}: no true position supplied for the linearisation")]
    MissingTruth { step: u64, landmark: u64 },
    /// A linearisation-point variant (FEJ) has no recorded point for a re-observed landmark (a bug, reported).
    #[error("step {step}, landmark {landmark}: no recorded linearisation point")]
    MissingLinearisationPoint { step: u64, landmark: u64 },
    /// A truth-linearised filter (the ideal EKF) was asked to predict or update without the truth supplied
    /// for that operation.
    #[error(
        "step {step}: the {filter} filter needs the truth supplied (supply_truth) before each {operation}"
    )]
    TruthNotSupplied {
        step: u64,
        filter: &'static str,
        operation: &'static str,
    },
    /// The ideal EKF was asked to predict with a truth that lacks the true pose at the end of the motion
    /// ([`crate::TruthHint::pose_after`]), which its motion Jacobian needs.
    #[error(
        "step {step}: the ideal filter needs the true pose at the end of the motion (TruthHint::pose_after) before each predict"
    )]
    MissingTrueEndPose { step: u64 },
    /// The information filter's information matrix is not positive definite (its mean cannot be recovered).
    #[error("step {step}: information matrix is not positive definite")]
    InformationNotPositiveDefinite { step: u64 },
    /// A variant that does not offer a configuration it was given.
    #[error("the {filter} filter does not support {what}")]
    UnsupportedConfig {
        filter: &'static str,
        what: &'static str,
    },
    /// The truth was supplied to a filter that never uses it (every variant but the ideal EKF).
    #[error("the {filter} filter does not take ground truth; only the ideal reference does")]
    TruthNotAccepted { filter: &'static str },
    /// A statistic was asked of inputs whose sizes do not fit together.
    #[error("{what}: expected dimension {expected}, found {found}")]
    DimensionMismatch {
        what: &'static str,
        expected: usize,
        found: usize,
    },
    /// Association without ids failed (a non-positive-definite innovation covariance, a non-finite value).
    #[error("step {step}: data association failed: {source}")]
    Association {
        step: u64,
        source: crate::association::AssociationError,
    },
    /// The landmark-management thresholds are invalid, or its bookkeeping broke (a bug, reported).
    #[error("landmark management: {0}")]
    Management(#[from] crate::landmarks::ManagementError),
    /// A statistic needs the inverse of a covariance that is not positive definite.
    #[error("{what}: covariance is not positive definite")]
    SingularCovariance { what: &'static str },
}

fn on_landmark(landmark: &Option<u64>) -> String {
    match landmark {
        Some(id) => format!(", landmark {id}"),
        None => String::new(),
    }
}
