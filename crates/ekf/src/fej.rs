//! The first-estimates-Jacobian EKF (Huang, Mourikis, Roumeliotis 2009, "A First-Estimates Jacobian EKF for
//! Improving SLAM Consistency"; 2010, IJRR, sec. 5.1).
//!
//! The standard EKF evaluates its Jacobians at estimates that change from step to step; the linearised system
//! then has only one unobservable direction (global translation) instead of three, so it gains spurious
//! information about the heading and becomes optimistic. FEJ fixes the points so that the linearised system
//! keeps the 3-dimensional unobservable subspace of the nonlinear one. Exactly which estimate each Jacobian uses:
//!
//! - propagation, robot block: `G_k = [1 0 -dy; 0 1 dx; 0 0 1]` with `(dx, dy) = p_{k+1|k} - p_{k|k-1}`: the new
//!   propagated position minus the PREVIOUS PROPAGATED position (not the corrected `p_{k|k}`; at the first step
//!   the prior mean). The new propagated pose itself is the standard `g(x_{k|k}, u)`. This is the robot block
//!   of every motion model here, the car's included: each moves the pose's point by a rotation of a
//!   robot-frame displacement, `p' = p + R(theta) d(u)`, so `dp'/dtheta = J (p' - p)` (for the car, the
//!   laser's displacement; see [`crate::models::ackermann_motion`]).
//! - propagation, noise Jacobian `V = dg/du`: at the current estimate `x_{k|k}`, as the standard EKF (it does
//!   not enter the observability of the linearised system).
//! - measurement `H` of a re-observed landmark: at the robot pose PROPAGATED for this step, `x_{k+1|k}` (the
//!   same for all observations of the step, also in sequential mode), and at the landmark's FIRST estimate.
//! - a landmark's first sighting (`Gr`, `Gz`), predicted measurements, innovations and the noise `Q`: at the
//!   current estimate, as the standard EKF.
//!
//! The first estimate of a landmark is its mean `m` when it entered the state, shifted by the step's
//! correction of the robot position: `m + p_{k|k-1} - p_{k|k}` (equal to `m` when the corrections of that step
//! did not move the pose). That is the point at which the unobservable directions of the new state rows,
//! `Gr N_r = [I2, J (p_{k|k-1} + r (cos b, sin b))]` (`Gr` at the corrected heading, `N_r` at the propagated
//! position), match the translation-rotation directions `[I2, J m]`, so that the H of later steps keeps them
//! unobservable exactly (`tests/variants.rs` checks that the information along them never grows).

use std::collections::HashMap;

use crate::kind::FilterKind;
use crate::linearisation::{
    Correcting, MeasurementLinearisation, MotionLinearisation, Moving, across_displacement,
};
use crate::models::{self, MeasurementPrediction};
use crate::slam_filter::{SlamFilter, delegate_state};
use crate::{
    Control, EkfSlam, FilterConfig, FilterError, Matrix2, Matrix3, Observation, Outcome, Real,
    UpdateReport, Vector2, Vector3,
};

/// EKF-SLAM with first-estimates Jacobians.
#[derive(Clone, Debug)]
pub struct FejEkf {
    /// The recorded points are the first estimates.
    core: Anchored,
}

impl FejEkf {
    pub fn new(
        initial_pose: Vector3<Real>,
        initial_cov: Matrix3<Real>,
        config: FilterConfig,
    ) -> Result<Self, FilterError> {
        Ok(Self {
            core: Anchored::new(initial_pose, initial_cov, config)?,
        })
    }

    /// The first estimate of a mapped landmark (where its measurement Jacobians are evaluated).
    pub fn first_estimate(&self, id: u64) -> Option<Vector2<Real>> {
        self.core.point(id)
    }

    /// The robot pose propagated for the current step (where the measurement Jacobians are evaluated).
    pub fn propagated_pose(&self) -> Vector3<Real> {
        self.core.propagated
    }
}

impl SlamFilter for FejEkf {
    fn name(&self) -> &'static str {
        FilterKind::Fej.name()
    }
    fn predict(&mut self, u: &Control) -> Result<(), FilterError> {
        self.core.predict(u)
    }
    fn update(&mut self, obs: &[Observation]) -> Result<UpdateReport, FilterError> {
        self.core.update(obs, first_estimates)
    }
    delegate_state!(core.inner);
}

/// `H` of a re-observation at the propagated pose and the landmark's first estimate; a landmark new in prior
/// mode, and `Q`, at the estimate.
fn first_estimates(
    anchors: &Anchors<'_>,
    o: &Correcting<'_>,
) -> Result<(MeasurementPrediction, Matrix2<Real>), FilterError> {
    if o.is_new {
        return Ok(o.at_estimate());
    }
    let first = anchors.point(o.id, o.step)?;
    Ok((
        models::predict_measurement(o.z, &anchors.pose, &first),
        o.q(),
    ))
}

/// What the FEJ- and the OC-EKF share: an [`EkfSlam`] whose motion Jacobian spans the step between the
/// propagated positions, and whose measurement Jacobians use the propagated pose and a point recorded for
/// each landmark when it entered the state (how they use them is the variant's [`AnchoredCorrection`]).
#[derive(Clone, Debug)]
pub(crate) struct Anchored {
    pub(crate) inner: EkfSlam,
    /// The pose propagated for the current step, `x_{k|k-1}` (the prior mean before the first prediction).
    pub(crate) propagated: Vector3<Real>,
    /// Each landmark's recorded point `m + p_{k|k-1} - p_{k|k}`.
    points: HashMap<u64, Vector2<Real>>,
}

impl Anchored {
    pub(crate) fn new(
        initial_pose: Vector3<Real>,
        initial_cov: Matrix3<Real>,
        config: FilterConfig,
    ) -> Result<Self, FilterError> {
        let inner = EkfSlam::new(initial_pose, initial_cov, config)?;
        Ok(Self {
            propagated: inner.pose(),
            inner,
            points: HashMap::new(),
        })
    }

    /// The recorded point of a mapped landmark.
    pub(crate) fn point(&self, id: u64) -> Option<Vector2<Real>> {
        self.points.get(&id).copied()
    }

    /// `G` across `p_{k+1|k} - p_{k|k-1}`; records the new propagated pose.
    pub(crate) fn predict(&mut self, u: &Control) -> Result<(), FilterError> {
        let previous = self.propagated.xy();
        self.inner.predict_with(u, &FromPropagated(previous))?;
        self.propagated = self.inner.pose();
        Ok(())
    }

    /// The update (by known ids or associating without them, as configured) with the measurement Jacobians
    /// `correction` gives from the anchors; records the point of each landmark it initialised and drops the
    /// points of those management removed.
    pub(crate) fn update(
        &mut self,
        obs: &[Observation],
        correction: AnchoredCorrection,
    ) -> Result<UpdateReport, FilterError> {
        let lin = AnchoredLinearisation {
            anchors: Anchors {
                pose: self.propagated,
                points: &self.points,
            },
            correction,
        };
        let report = self.inner.update_associating(obs, &lin)?;
        record_points(&mut self.points, &self.inner, &report, &self.propagated);
        // a landmark that management removed leaves with its point (its id is never given again)
        if let Some(association) = &report.association {
            for id in &association.removed {
                self.points.remove(id);
            }
        }
        Ok(report)
    }
}

/// Records the linearisation point `m + p_{k|k-1} - p_{k|k}` of each landmark the update initialised.
fn record_points(
    points: &mut HashMap<u64, Vector2<Real>>,
    filter: &EkfSlam,
    report: &UpdateReport,
    propagated: &Vector3<Real>,
) {
    let shift = propagated.xy() - filter.pose().xy();
    for r in &report.observations {
        if let (Outcome::Initialised, Some(id)) = (r.outcome, r.id)
            && let Some((m, _)) = filter.landmark(id)
        {
            points.insert(id, m + shift);
        }
    }
}

/// Where FEJ and OC anchor their measurement Jacobians: the propagated pose and the landmarks' recorded points.
pub(crate) struct Anchors<'a> {
    pub pose: Vector3<Real>,
    points: &'a HashMap<u64, Vector2<Real>>,
}

impl Anchors<'_> {
    /// The recorded point of a mapped landmark (an error when it has none: a bug, reported).
    pub fn point(&self, id: u64, step: u64) -> Result<Vector2<Real>, FilterError> {
        (self.points.get(&id).copied())
            .ok_or(FilterError::MissingLinearisationPoint { step, landmark: id })
    }
}

/// A variant's measurement Jacobians and `Q` from its [`Anchors`] (FEJ: [`first_estimates`]; OC: the
/// projection of `oc.rs`).
pub(crate) type AnchoredCorrection =
    fn(
        &Anchors<'_>,
        &Correcting<'_>,
    ) -> Result<(MeasurementPrediction, Matrix2<Real>), FilterError>;

/// An [`AnchoredCorrection`] with its anchors: the linearisation of one update. Initialisation at the
/// estimate.
struct AnchoredLinearisation<'a> {
    anchors: Anchors<'a>,
    correction: AnchoredCorrection,
}

impl MeasurementLinearisation for AnchoredLinearisation<'_> {
    fn correction(
        &self,
        o: &Correcting<'_>,
    ) -> Result<(MeasurementPrediction, Matrix2<Real>), FilterError> {
        (self.correction)(&self.anchors, o)
    }
}

/// FEJ's motion Jacobian: `G = [1 0 -dy; 0 1 dx; 0 0 1]` across `(dx, dy) = p_{k+1|k} - p_{k|k-1}`, the new
/// propagated position minus the previous propagated one (not the corrected one); `V` at the estimate.
struct FromPropagated(Vector2<Real>);

impl MotionLinearisation for FromPropagated {
    fn motion_jacobians(
        &self,
        m: &Moving<'_>,
    ) -> Result<(Matrix3<Real>, Matrix3<Real>), FilterError> {
        let d = m.predicted.pose.xy() - self.0;
        Ok((across_displacement(&d), m.predicted.dg_du))
    }
}
