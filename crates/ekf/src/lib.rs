//! EKF-SLAM core of the ekfslam testbench.
//!
//! The state is `[x, y, theta, m1x, m1y, m2x, m2y, ...]`: the robot pose followed by one 2D point per mapped
//! landmark, in the order the landmarks were first seen. The filter knows nothing of the simulator, of files or of
//! ground truth; the one exception, [`SlamFilter::supply_truth`] (accepted by the [`IdealEkf`] reference only and
//! refused by every other variant), takes the truth through an explicitly named entry point meant for
//! consistency studies.
//!
//! An [`Observation`] carries a [`MeasurementNoise`] model, not a matrix: the filter evaluates a range-dependent
//! noise at its own predicted measurement (at the measured one only when initialising a landmark).
//!
//! - [`models`]: motion and measurement models, each returning its value together with its Jacobians.
//! - [`EkfSlam`]: predict (O(N)), update (O(N^2) per observation, sequential or batch, standard or Joseph),
//!   landmark initialisation with full cross-covariance, association without ids ([`association`],
//!   [`landmarks`]).
//! - [`SlamFilter`] / [`FilterKind`] / [`build_filter`]: the seam the harness drives by name; the variants
//!   [`EkfSlam`] (standard), [`IdealEkf`] (truth-linearised reference, fed through
//!   [`SlamFilter::supply_truth`]), [`FejEkf`] (first-estimates Jacobians), [`EifSlam`] (information form),
//!   [`IekfSlam`] (iterated corrections), [`OcEkf`] (observability-constrained) and [`UkfSlam`] (unscented).
//!   The EKF variants share one core, which takes its Jacobians where each variant says and knows none of
//!   them.
//! - [`nees`]: NEES/NIS statistics and their chi-square bounds.

mod anonymous;
pub mod association;
mod commit;
mod config;
mod correction;
mod corrector;
mod eif;
mod error;
mod factory;
mod fej;
mod filter;
mod ideal;
mod iekf;
mod initialise;
mod kind;
mod known_id;
pub mod landmarks;
mod linearisation;
pub mod models;
pub mod nees;
mod oc;
#[doc(hidden)]
pub mod oracle;
mod predict;
mod report;
mod slam_filter;
mod state;
mod symmetric;
mod ukf;
mod update;
mod validate;

pub use config::{
    AnonymousAssociation, Association, Control, CovarianceUpdate, FilterConfig, InnovationGate,
    LandmarkInit, Measurement, MeasurementNoise, MotionNoise, Observation, UpdateMode, ViewLimits,
};
pub use eif::EifSlam;
pub use error::FilterError;
pub use factory::build_filter;
pub use fej::FejEkf;
pub use filter::EkfSlam;
pub use ideal::IdealEkf;
pub use iekf::IekfSlam;
pub use kind::{FilterKind, ParseFilterKindError};
pub use models::CarGeometry;
pub use oc::OcEkf;
pub use report::{
    AssociationDecision, AssociationReport, CovarianceChange, LandmarkStatus, ObservationReport,
    Outcome, RejectReason, UpdateReport,
};
pub use slam_filter::{SlamFilter, TruthHint};
pub use ukf::UkfSlam;

/// The one scalar type of the crate.
pub type Real = f64;
/// nalgebra, re-exported so users name the same version; the aliases below are used as `Vector3<Real>` etc.
pub use nalgebra;
pub use nalgebra::{DMatrix, DVector, Matrix2, Matrix2x3, Matrix3, Vector2, Vector3};

/// Wraps an angle to `(-pi, pi]`, in-range angles unchanged (the one definition, shared with the simulator).
pub use ekfslam_angle::wrap_angle;

/// The examples of the crate's README, run as doctests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
