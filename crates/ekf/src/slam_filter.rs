//! The seam the harness drives: one trait over the filter variants ([`crate::FilterKind`] names them,
//! [`crate::build_filter`] makes them).

use std::collections::HashMap;

use crate::{
    Control, CovarianceChange, DMatrix, DVector, FilterError, LandmarkStatus, Matrix2, Matrix3,
    Observation, Real, UpdateReport, Vector2, Vector3,
};

/// The true state handed to the ideal EKF (a reference, not a usable filter), through
/// [`SlamFilter::supply_truth`] only.
///
/// Before `predict`: `pose` and `pose_after`, the true poses at the start and at the end of the motion (the
/// motion Jacobian spans the true displacement between them, the noise Jacobian is taken at the start; see
/// [`crate::IdealEkf`]); `landmarks` unused. Before `update`: `pose`, the true pose at the time of the scan, and
/// `landmarks`; `pose_after` unused.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TruthHint {
    /// Before `predict`: the true pose at the START of the motion. Before `update`: the true pose at the time
    /// of the scan.
    pub pose: Vector3<Real>,
    /// Before `predict`: the true pose at the END of the motion (the ideal EKF refuses to predict without it,
    /// [`FilterError::MissingTrueEndPose`]). Unused by `update`.
    pub pose_after: Option<Vector3<Real>>,
    /// Before `update`: the true position of every landmark observed in the scan, by id (unused by `predict`).
    pub landmarks: HashMap<u64, Vector2<Real>>,
}

/// What every SLAM filter variant offers the harness.
pub trait SlamFilter: Send {
    /// The variant's name, as [`crate::FilterKind`] parses it.
    fn name(&self) -> &'static str;
    /// Whether this variant must be given the truth through [`Self::supply_truth`] before every `predict` and
    /// every `update` (only the ideal EKF).
    fn needs_truth(&self) -> bool {
        false
    }
    /// FOR CONSISTENCY STUDIES ONLY: hands the ideal EKF the truth for its next `predict` or `update`, which
    /// consumes it. Every other variant refuses it with [`FilterError::TruthNotAccepted`] (a real filter never
    /// sees the truth; feeding it one is a harness bug, not something to ignore).
    fn supply_truth(&mut self, truth: TruthHint) -> Result<(), FilterError> {
        let _ = truth;
        Err(FilterError::TruthNotAccepted {
            filter: self.name(),
        })
    }
    fn predict(&mut self, u: &Control) -> Result<(), FilterError>;
    fn update(&mut self, obs: &[Observation]) -> Result<UpdateReport, FilterError>;
    /// Number of predictions so far.
    fn step(&self) -> u64;
    fn pose(&self) -> Vector3<Real>;
    fn pose_cov(&self) -> Matrix3<Real>;
    /// Landmark ids in slot order.
    fn landmark_ids(&self) -> &[u64];
    fn landmark(&self, id: u64) -> Option<(Vector2<Real>, Matrix2<Real>)>;
    /// Where a mapped landmark stands: always confirmed with known ids; tentative or confirmed when the filter
    /// associates without ids. `None` when `id` is not mapped.
    fn landmark_status(&self, id: u64) -> Option<LandmarkStatus> {
        self.landmark(id).map(|_| LandmarkStatus::Confirmed)
    }
    fn mean(&self) -> &DVector<Real>;
    /// Sigma, whole (for [`crate::EkfSlam`] and the variants that wrap it, built from its one triangle on the first call
    /// after a change: O(N^2), see [`crate::EkfSlam::cov`]).
    fn cov(&self) -> &DMatrix<Real>;
    /// A matrix whose lower triangle (diagonal included) is Sigma's; above the diagonal it is unspecified. Free
    /// for every variant; what reads only that triangle (a Cholesky factorisation, a diagonal block's lower half)
    /// should take this rather than [`Self::cov`].
    fn cov_lower(&self) -> &DMatrix<Real> {
        self.cov()
    }
    /// What the last update did to the covariance ([`crate::CovarianceChange`]), for variants that correct
    /// through [`crate::EkfSlam`]'s low-rank path; `None` for the others.
    fn last_change(&self) -> Option<CovarianceChange<'_>> {
        None
    }
}

/// The state accessors of [`SlamFilter`] for a variant that wraps an [`crate::EkfSlam`] at the field path `$inner` and
/// changes only how it predicts and updates.
macro_rules! delegate_state {
    ($($inner:ident).+) => {
        fn step(&self) -> u64 {
            self.$($inner).+.step()
        }
        fn pose(&self) -> $crate::Vector3<$crate::Real> {
            self.$($inner).+.pose()
        }
        fn pose_cov(&self) -> $crate::Matrix3<$crate::Real> {
            self.$($inner).+.pose_cov()
        }
        fn landmark_ids(&self) -> &[u64] {
            self.$($inner).+.landmark_ids()
        }
        fn landmark(
            &self,
            id: u64,
        ) -> Option<($crate::Vector2<$crate::Real>, $crate::Matrix2<$crate::Real>)> {
            self.$($inner).+.landmark(id)
        }
        fn mean(&self) -> &$crate::DVector<$crate::Real> {
            self.$($inner).+.mean()
        }
        fn cov(&self) -> &$crate::DMatrix<$crate::Real> {
            self.$($inner).+.cov()
        }
        fn cov_lower(&self) -> &$crate::DMatrix<$crate::Real> {
            self.$($inner).+.cov_lower()
        }
        fn last_change(&self) -> Option<$crate::CovarianceChange<'_>> {
            self.$($inner).+.last_change()
        }
    };
}
pub(crate) use delegate_state;

/// The state accessors of [`SlamFilter`] for a variant that keeps the state layout of [`crate::EkfSlam`] in its own
/// fields `mean`, `cov` (`[x, y, theta, m1x, m1y, ...]`), `ids` (slot order), `slots` (id to slot) and `step`.
macro_rules! own_state {
    () => {
        fn step(&self) -> u64 {
            self.step
        }
        fn pose(&self) -> $crate::Vector3<$crate::Real> {
            self.mean.fixed_rows::<3>(0).into_owned()
        }
        fn pose_cov(&self) -> $crate::Matrix3<$crate::Real> {
            self.cov.fixed_view::<3, 3>(0, 0).into_owned()
        }
        fn landmark_ids(&self) -> &[u64] {
            &self.ids
        }
        fn landmark(
            &self,
            id: u64,
        ) -> Option<($crate::Vector2<$crate::Real>, $crate::Matrix2<$crate::Real>)> {
            let col = 3 + 2 * self.slots.get(&id)?;
            Some((
                self.mean.fixed_rows::<2>(col).into_owned(),
                self.cov.fixed_view::<2, 2>(col, col).into_owned(),
            ))
        }
        fn mean(&self) -> &$crate::DVector<$crate::Real> {
            &self.mean
        }
        fn cov(&self) -> &$crate::DMatrix<$crate::Real> {
            &self.cov
        }
    };
}
pub(crate) use own_state;
