//! Where a variant evaluates its Jacobians: the two seams the EKF core calls without knowing who implements
//! them. The core always predicts the mean, the measurements and the innovations from the estimate; a seam says
//! only at which point the Jacobians (and the measurement noise `Q`) are taken.
//!
//! - [`MotionLinearisation`]: `G = dg/dx` and `V = dg/du` of a prediction;
//! - [`MeasurementLinearisation`]: `H` and `Q` of each observation a correction uses, and `Gr`, `Gz`, `Q` of each
//!   landmark initialised from its first sighting.
//!
//! [`AtEstimate`] is the standard EKF's choice (every default method: the Jacobians at the current estimate).
//! The other choices live with their variants: the truth in `ideal.rs`, the first estimates in `fej.rs`, the
//! projected Jacobians in `oc.rs`.

use crate::models::{LandmarkFromMeasurement, MeasurementPrediction, MotionPrediction};
use crate::{Control, FilterError, Matrix2, Matrix3, Measurement, MeasurementNoise, Real, Vector2};

/// A prediction about to propagate the covariance: the control and the motion model evaluated at the estimate.
pub(crate) struct Moving<'a> {
    pub u: &'a Control,
    /// `g(estimate, u)` with its Jacobians at the estimate.
    pub predicted: &'a MotionPrediction,
    /// The number the prediction will have (for error messages).
    pub step: u64,
}

/// Where a prediction's Jacobians are evaluated.
pub(crate) trait MotionLinearisation {
    /// `(G, V)`, the motion Jacobians with respect to the pose and to the control. The default: at the estimate.
    fn motion_jacobians(
        &self,
        m: &Moving<'_>,
    ) -> Result<(Matrix3<Real>, Matrix3<Real>), FilterError> {
        Ok((m.predicted.dg_dpose, m.predicted.dg_du))
    }
}

/// One observation a correction is about to use, as the estimate sees it.
pub(crate) struct Correcting<'a> {
    pub z: &'a Measurement,
    pub noise: &'a MeasurementNoise,
    pub id: u64,
    /// The landmark entered the state in this update (prior mode): its mean was just placed on `z`.
    pub is_new: bool,
    pub step: u64,
    /// The landmark of the estimate the correction has reached.
    pub landmark: Vector2<Real>,
    /// `h(pose, landmark)` at that estimate, with its Jacobians.
    pub predicted: MeasurementPrediction,
}

impl Correcting<'_> {
    /// `Q` where the standard filter evaluates it: at the predicted measurement `h(mean)` for a re-observation,
    /// at the measured `z` for a landmark new in prior mode (its mean was just placed on `z`, so it has zero
    /// innovation by definition).
    pub fn q(&self) -> Matrix2<Real> {
        if self.is_new {
            self.noise.cov_at(&self.z.vector())
        } else {
            self.noise.cov_at(&self.predicted.z)
        }
    }

    /// The standard EKF's choice: the prediction at the estimate and [`Self::q`].
    pub fn at_estimate(&self) -> (MeasurementPrediction, Matrix2<Real>) {
        (self.predicted, self.q())
    }
}

/// A landmark about to be initialised from its first sighting (cross-covariance mode), as the corrected
/// estimate sees it.
pub(crate) struct Initialising<'a> {
    pub z: &'a Measurement,
    pub noise: &'a MeasurementNoise,
    pub id: u64,
    pub step: u64,
    /// `m = g(pose, z)` from the corrected pose, with its Jacobians there.
    pub placed: &'a LandmarkFromMeasurement,
}

impl Initialising<'_> {
    /// The standard EKF's choice: `Gr`, `Gz` at the corrected pose and the measured `z`, `Q` at the measured
    /// `z` (no prediction of a landmark not yet in the state exists).
    pub fn at_estimate(&self) -> (LandmarkFromMeasurement, Matrix2<Real>) {
        (*self.placed, self.noise.cov_at(&self.z.vector()))
    }
}

/// Where a correction's Jacobians and measurement noise are evaluated.
pub(crate) trait MeasurementLinearisation {
    /// The Jacobians `dz_dpose`, `dz_dlandmark` to correct with (read from the returned prediction; its `z` is
    /// not used) and `Q`. The default: at the estimate.
    fn correction(
        &self,
        o: &Correcting<'_>,
    ) -> Result<(MeasurementPrediction, Matrix2<Real>), FilterError> {
        Ok(o.at_estimate())
    }

    /// `Gr = dm_dpose`, `Gz = dm_dz` to initialise with (read from the returned inverse model; its landmark is
    /// not used: the mean is always placed from the estimate) and `Q`. The default: at the estimate.
    fn initialisation(
        &self,
        o: &Initialising<'_>,
    ) -> Result<(LandmarkFromMeasurement, Matrix2<Real>), FilterError> {
        Ok(o.at_estimate())
    }
}

/// The standard EKF's linearisation: every Jacobian at the current estimate.
pub(crate) struct AtEstimate;

impl MotionLinearisation for AtEstimate {}
impl MeasurementLinearisation for AtEstimate {}

/// The motion Jacobian `G = [1 0 -dy; 0 1 dx; 0 0 1]` of a planar motion that displaces the robot position by
/// `d = (dx, dy)`, whatever the model: `g(x, u) = (p + d(theta, u), theta + dtheta(u))` with `d` a rotation by
/// `theta` of a robot-frame displacement, so `dd/dtheta = J d` with `J = [0 -1; 1 0]`, and `dg/dp = I`.
pub(crate) fn across_displacement(d: &Vector2<Real>) -> Matrix3<Real> {
    Matrix3::new(1.0, 0.0, -d.y, 0.0, 1.0, d.x, 0.0, 0.0, 1.0)
}
