//! EKF-SLAM core of the ekfslam testbench.
//!
//! The state is `[x, y, theta, m1x, m1y, m2x, m2y, ...]`: the robot pose followed by one 2D point per mapped
//! landmark, in the order the landmarks were first seen. The filter knows nothing of the simulator, of files or of
//! ground truth; the exceptions, [`EkfSlam::predict_linearised_at`] / [`EkfSlam::update_linearised_at`] and
//! [`SlamFilter::supply_truth`] (accepted by the [`IdealEkf`] reference only), take the truth through explicitly
//! named entry points meant for consistency studies only.
//!
//! An [`Observation`] carries a [`MeasurementNoise`] model, not a matrix: the filter evaluates a range-dependent
//! noise at its own predicted measurement (at the measured one only when initialising a landmark).
//!
//! - [`models`]: motion and measurement models, each returning its value together with its Jacobians.
//! - [`EkfSlam`]: predict (O(N)), update (O(N^2) per observation, sequential or batch, standard or Joseph),
//!   landmark initialisation with full cross-covariance.
//! - [`SlamFilter`] / [`FilterKind`] / [`build_filter`]: the seam the harness drives by name; the variants
//!   [`EkfSlam`] (standard), [`IdealEkf`] (truth-linearised reference, fed through
//!   [`SlamFilter::supply_truth`]), [`FejEkf`] (first-estimates Jacobians), [`EifSlam`] (information form) and
//!   [`IekfSlam`] (iterated corrections), [`OcEkf`] (observability-constrained),
//!   [`UkfSlam`] (unscented).
//! - [`nees`]: NEES/NIS statistics and their chi-square bounds.

mod anonymous;
pub mod association;
mod commit;
mod config;
mod correction;
mod eif;
mod error;
mod fej;
mod filter;
mod ideal;
mod iekf;
mod known_id;
pub mod landmarks;
pub mod models;
pub mod nees;
mod oc;
#[doc(hidden)]
pub mod oracle;
mod report;
mod symmetric;
mod ukf;
mod variant;

pub use config::{
    AnonymousAssociation, Association, Control, CovarianceUpdate, FilterConfig, LandmarkInit,
    Measurement, MeasurementNoise, MotionNoise, Observation, UpdateMode, ViewLimits,
};
pub use eif::EifSlam;
pub use error::FilterError;
pub use fej::FejEkf;
pub use filter::{CovarianceChange, EkfSlam};
pub use ideal::IdealEkf;
pub use iekf::IekfSlam;
pub use oc::OcEkf;
pub use report::{
    AssociationDecision, AssociationReport, LandmarkStatus, ObservationReport, Outcome,
    RejectReason, UpdateReport,
};
pub use ukf::UkfSlam;
pub use variant::{FilterKind, ParseFilterKindError, SlamFilter, TruthHint, build_filter};

/// The one scalar type of the crate.
pub type Real = f64;
/// nalgebra, re-exported so users name the same version; the aliases below are used as `Vector3<Real>` etc.
pub use nalgebra;
pub use nalgebra::{DMatrix, DVector, Matrix2, Matrix2x3, Matrix3, Vector2, Vector3};

/// Wraps an angle to `(-pi, pi]`, in-range angles unchanged (the one definition, shared with the simulator).
pub use ekfslam_angle::wrap_angle;
