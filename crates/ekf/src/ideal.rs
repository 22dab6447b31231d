//! The ideal EKF: the reference of consistency studies (Bailey et al. 2006; Huang, Mourikis and Roumeliotis
//! 2010, IJRR), not a usable filter. Every Jacobian, and the range-dependent measurement noise, is evaluated at
//! the TRUE states, which the harness hands over through [`SlamFilter::supply_truth`] before each `predict`
//! and each `update`:
//!
//! - `predict`: `G` across the true displacement, between the true poses at the start and at the end of the
//!   motion ([`TruthHint::pose_after`]); `V` at the true start pose with the control as read;
//! - `update`: `H` at the true pose and true landmarks, `Gr`, `Gz` of new landmarks at the true pose and the
//!   true measurement, `Q` at the true measurement.
//!
//! Means, predicted measurements and innovations still come from the estimate. Each supplied truth is consumed
//! by the one operation that follows; an operation without it is [`FilterError::TruthNotSupplied`], so a
//! harness that forgets to feed the truth gets an error instead of a silently standard EKF.

use std::collections::HashMap;

use crate::corrector::OneStep;
use crate::kind::FilterKind;
use crate::linearisation::{
    Correcting, Initialising, MeasurementLinearisation, MotionLinearisation, Moving,
    across_displacement,
};
use crate::models::{self, LandmarkFromMeasurement, MeasurementPrediction};
use crate::predict::motion_model;
use crate::slam_filter::{SlamFilter, TruthHint, delegate_state};
use crate::{
    Control, EkfSlam, FilterConfig, FilterError, Matrix2, Matrix3, Observation, Real, UpdateReport,
    Vector2, Vector3,
};

/// The truth-linearised EKF-SLAM reference.
#[derive(Clone, Debug)]
pub struct IdealEkf {
    inner: EkfSlam,
    truth: Option<TruthHint>,
}

impl IdealEkf {
    pub fn new(
        initial_pose: Vector3<Real>,
        initial_cov: Matrix3<Real>,
        config: FilterConfig,
    ) -> Result<Self, FilterError> {
        Ok(Self {
            inner: EkfSlam::new(initial_pose, initial_cov, config)?,
            truth: None,
        })
    }

    fn take_truth(&mut self, operation: &'static str) -> Result<TruthHint, FilterError> {
        self.truth.take().ok_or(FilterError::TruthNotSupplied {
            step: self.inner.step(),
            filter: FilterKind::Ideal.name(),
            operation,
        })
    }
}

impl SlamFilter for IdealEkf {
    fn name(&self) -> &'static str {
        FilterKind::Ideal.name()
    }
    fn needs_truth(&self) -> bool {
        true
    }
    fn supply_truth(&mut self, truth: TruthHint) -> Result<(), FilterError> {
        let finite = truth
            .pose
            .iter()
            .chain(truth.pose_after.iter().flat_map(|p| p.iter()))
            .chain(truth.landmarks.values().flat_map(|m| m.iter()))
            .all(|v| v.is_finite());
        if !finite {
            return Err(FilterError::NonFinite {
                step: self.inner.step(),
                what: "supplied truth",
                landmark: None,
            });
        }
        self.truth = Some(truth);
        Ok(())
    }
    fn predict(&mut self, u: &Control) -> Result<(), FilterError> {
        let truth = self.take_truth("predict")?;
        let end = truth.pose_after.ok_or(FilterError::MissingTrueEndPose {
            step: self.inner.step(),
        })?;
        let along = AlongTrueMotion {
            start: truth.pose,
            end,
        };
        self.inner.predict_with(u, &along)
    }
    fn update(&mut self, obs: &[Observation]) -> Result<UpdateReport, FilterError> {
        let truth = self.take_truth("update")?;
        let at = AtTruth {
            pose: truth.pose,
            landmarks: &truth.landmarks,
        };
        self.inner.update_with(obs, &at, &OneStep)
    }
    delegate_state!(inner);
}

/// The motion Jacobians at the true states at both ends of the motion, as the ideal EKF of Huang, Mourikis and
/// Roumeliotis (2010) takes them. Their planar motion `p_{k+1} = p_k + C(phi_k) d_k`, `phi_{k+1} = phi_k +
/// dphi_k` (`C` the rotation, `d_k`, `dphi_k` the motion in the robot frame) has the robot block
///
/// ```text
/// Phi_R(x_{k+1}, x_k) = [I2  J (p_{k+1} - p_k); 0  1],   J = [0 -1; 1 0]
/// ```
///
/// (`dp_{k+1}/dphi_k = J C(phi_k) d_k = J (p_{k+1} - p_k)`), evaluated at the TRUE `p_k` and `p_{k+1}`: `G`
/// spans the true displacement, not the model's `R(theta_k) d(u)` of the odometry READING from the true start
/// (which differs from it by the odometry noise). So `G N_k = N_{k+1}` for the true unobservable directions
/// `N = [I2 J p_R; 0 1; I2 J m_1; ...]`, and a prediction gains no information along them. `V = dg/du` is the
/// model's at the true start pose with the control as read. The mean is still predicted from the estimate.
struct AlongTrueMotion {
    start: Vector3<Real>,
    end: Vector3<Real>,
}

impl MotionLinearisation for AlongTrueMotion {
    fn motion_jacobians(
        &self,
        m: &Moving<'_>,
    ) -> Result<(Matrix3<Real>, Matrix3<Real>), FilterError> {
        let at_start = motion_model(m.u, &self.start, m.step)?;
        let displacement = self.end.xy() - self.start.xy();
        Ok((across_displacement(&displacement), at_start.dg_du))
    }
}

/// The measurement Jacobians at the true pose and the true landmarks, `Q` at the true measurement.
struct AtTruth<'a> {
    pose: Vector3<Real>,
    landmarks: &'a HashMap<u64, Vector2<Real>>,
}

impl AtTruth<'_> {
    fn landmark(&self, id: u64, step: u64) -> Result<Vector2<Real>, FilterError> {
        (self.landmarks.get(&id).copied()).ok_or(FilterError::MissingTruth { step, landmark: id })
    }
}

impl MeasurementLinearisation for AtTruth<'_> {
    fn correction(
        &self,
        o: &Correcting<'_>,
    ) -> Result<(MeasurementPrediction, Matrix2<Real>), FilterError> {
        let truth = self.landmark(o.id, o.step)?;
        let at = models::predict_measurement(o.z, &self.pose, &truth);
        Ok((at, o.noise.cov_at(&at.z)))
    }

    /// `Gr`, `Gz` of the inverse model at the true pose and the true measurement `h(true pose, true landmark)`,
    /// `Q` at the true measurement.
    fn initialisation(
        &self,
        o: &Initialising<'_>,
    ) -> Result<(LandmarkFromMeasurement, Matrix2<Real>), FilterError> {
        let truth = self.landmark(o.id, o.step)?;
        let true_z = (o.z).with_vector(&models::predict_measurement(o.z, &self.pose, &truth).z);
        Ok((
            models::landmark_from_measurement(&true_z, &self.pose),
            o.noise.cov_at(&true_z.vector()),
        ))
    }
}
