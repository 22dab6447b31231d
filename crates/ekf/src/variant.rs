//! The seam the harness drives: one trait over the filter variants, chosen by name.

use std::fmt;
use std::str::FromStr;

use std::collections::HashMap;

use crate::UkfSlam;
use crate::{
    Association, Control, DMatrix, DVector, EifSlam, EkfSlam, FejEkf, FilterConfig, FilterError,
    IdealEkf, IekfSlam, LandmarkStatus, Matrix2, Matrix3, Observation, OcEkf, Real, UpdateReport,
    Vector2, Vector3,
};

/// The true state handed to the ideal EKF (a reference, not a usable filter), through
/// [`SlamFilter::supply_truth`] only.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TruthHint {
    /// Before `predict`: the true pose at the START of the motion (where `G` and `V` are evaluated). Before
    /// `update`: the true pose at the time of the scan.
    pub pose: Vector3<Real>,
    /// Before `update`: the true position of every landmark observed in the scan, by id (unused by `predict`).
    pub landmarks: HashMap<u64, Vector2<Real>>,
}

/// What every SLAM filter variant offers the harness.
pub trait SlamFilter: Send {
    /// The variant's name, as [`FilterKind`] parses it.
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
    /// Sigma, whole (for [`EkfSlam`] and the variants that wrap it, built from its one triangle on the first call
    /// after a change: O(N^2), see [`EkfSlam::cov`]).
    fn cov(&self) -> &DMatrix<Real>;
    /// A matrix whose lower triangle (diagonal included) is Sigma's; above the diagonal it is unspecified. Free
    /// for every variant; what reads only that triangle (a Cholesky factorisation, a diagonal block's lower half)
    /// should take this rather than [`Self::cov`].
    fn cov_lower(&self) -> &DMatrix<Real> {
        self.cov()
    }
    /// What the last update did to the covariance ([`crate::CovarianceChange`]), for variants that correct
    /// through [`EkfSlam`]'s low-rank path; `None` for the others.
    fn last_change(&self) -> Option<crate::CovarianceChange<'_>> {
        None
    }
}

/// The state accessors of [`SlamFilter`] for a variant that wraps an [`EkfSlam`] at the field path `$inner` and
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

/// The state accessors of [`SlamFilter`] for a variant that keeps the state layout of [`EkfSlam`] in its own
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

impl SlamFilter for EkfSlam {
    fn name(&self) -> &'static str {
        FilterKind::Standard.name()
    }
    fn predict(&mut self, u: &Control) -> Result<(), FilterError> {
        EkfSlam::predict(self, u)
    }
    fn update(&mut self, obs: &[Observation]) -> Result<UpdateReport, FilterError> {
        EkfSlam::update(self, obs)
    }
    fn step(&self) -> u64 {
        EkfSlam::step(self)
    }
    fn pose(&self) -> Vector3<Real> {
        EkfSlam::pose(self)
    }
    fn pose_cov(&self) -> Matrix3<Real> {
        EkfSlam::pose_cov(self)
    }
    fn landmark_ids(&self) -> &[u64] {
        EkfSlam::landmark_ids(self)
    }
    fn landmark(&self, id: u64) -> Option<(Vector2<Real>, Matrix2<Real>)> {
        EkfSlam::landmark(self, id)
    }
    fn landmark_status(&self, id: u64) -> Option<LandmarkStatus> {
        EkfSlam::landmark_status(self, id)
    }
    fn mean(&self) -> &DVector<Real> {
        EkfSlam::mean(self)
    }
    fn cov(&self) -> &DMatrix<Real> {
        EkfSlam::cov(self)
    }
    fn cov_lower(&self) -> &DMatrix<Real> {
        EkfSlam::cov_lower(self)
    }
    fn last_change(&self) -> Option<crate::CovarianceChange<'_>> {
        EkfSlam::last_change(self)
    }
}

/// The filter variants, parsed from their names once, at the edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FilterKind {
    /// The standard EKF-SLAM, Jacobians at the estimate (`ekf`, alias `standard`).
    Standard,
    /// The ideal EKF: Jacobians (and range-dependent noise) at the true state, supplied by the harness. A
    /// reference for consistency studies, not a usable filter (`ideal`).
    Ideal,
    /// The first-estimates-Jacobian EKF of Huang et al. (`fej`).
    Fej,
    /// The EKF in information form (`eif`): the same estimate, kept as `(Lambda, eta)`.
    Eif,
    /// The iterated EKF, Gauss–Newton on each correction (`iekf`).
    Iekf,
    /// The observability-constrained EKF of Huang et al., projection form (`oc`).
    Oc,
    /// UKF-SLAM, the unscented transform instead of Jacobians (`ukf`).
    Ukf,
}

impl FilterKind {
    /// Every variant, for listing in help texts.
    pub const ALL: [FilterKind; 7] = [
        FilterKind::Standard,
        FilterKind::Ideal,
        FilterKind::Fej,
        FilterKind::Eif,
        FilterKind::Iekf,
        FilterKind::Oc,
        FilterKind::Ukf,
    ];

    pub fn name(self) -> &'static str {
        match self {
            FilterKind::Standard => "ekf",
            FilterKind::Ideal => "ideal",
            FilterKind::Fej => "fej",
            FilterKind::Eif => "eif",
            FilterKind::Iekf => "iekf",
            FilterKind::Oc => "oc",
            FilterKind::Ukf => "ukf",
        }
    }

    /// Other names a variant is known by.
    fn aliases(self) -> &'static [&'static str] {
        match self {
            FilterKind::Standard => &["standard"],
            _ => &[],
        }
    }
}

impl fmt::Display for FilterKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A filter name that is not one of [`FilterKind::ALL`].
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown filter {given:?}; known filters: {}", known_names())]
pub struct ParseFilterKindError {
    pub given: String,
}

fn known_names() -> String {
    FilterKind::ALL
        .iter()
        .map(|k| k.name())
        .collect::<Vec<_>>()
        .join(", ")
}

impl FromStr for FilterKind {
    type Err = ParseFilterKindError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        FilterKind::ALL
            .into_iter()
            .find(|k| k.name() == s || k.aliases().contains(&s))
            .ok_or_else(|| ParseFilterKindError { given: s.into() })
    }
}

/// A boxed filter of the given kind.
pub fn build_filter(
    kind: FilterKind,
    initial_pose: Vector3<Real>,
    initial_cov: Matrix3<Real>,
    config: FilterConfig,
) -> Result<Box<dyn SlamFilter>, FilterError> {
    if kind != FilterKind::Standard && matches!(config.association, Association::Anonymous(_)) {
        return Err(FilterError::UnsupportedConfig {
            filter: kind.name(),
            what: "association without ids (only the standard \"ekf\" variant associates and manages landmarks)",
        });
    }
    match kind {
        FilterKind::Standard => Ok(Box::new(EkfSlam::new(initial_pose, initial_cov, config)?)),
        FilterKind::Ideal => Ok(Box::new(IdealEkf::new(initial_pose, initial_cov, config)?)),
        FilterKind::Fej => Ok(Box::new(FejEkf::new(initial_pose, initial_cov, config)?)),
        FilterKind::Eif => Ok(Box::new(EifSlam::new(initial_pose, initial_cov, config)?)),
        FilterKind::Iekf => Ok(Box::new(IekfSlam::new(initial_pose, initial_cov, config)?)),
        FilterKind::Oc => Ok(Box::new(OcEkf::new(initial_pose, initial_cov, config)?)),
        FilterKind::Ukf => Ok(Box::new(UkfSlam::new(initial_pose, initial_cov, config)?)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_parse_from_their_names() {
        for kind in FilterKind::ALL {
            assert_eq!(kind.to_string().parse::<FilterKind>(), Ok(kind));
        }
        assert_eq!("standard".parse::<FilterKind>(), Ok(FilterKind::Standard));
        let err = "kalman".parse::<FilterKind>().unwrap_err();
        assert!(
            err.to_string()
                .contains("ekf, ideal, fej, eif, iekf, oc, ukf"),
            "{err}"
        );
    }
}
