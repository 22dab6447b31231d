//! The seam the harness drives: one trait over the filter variants, chosen by name.

use std::fmt;
use std::str::FromStr;

use crate::{
    Control, DMatrix, DVector, EkfSlam, FilterConfig, FilterError, Matrix2, Matrix3, Observation,
    Real, UpdateReport, Vector2, Vector3,
};

/// What every SLAM filter variant offers the harness (standard EKF now; FEJ, ideal, UKF later).
pub trait SlamFilter: Send {
    /// The variant's name, as [`FilterKind`] parses it.
    fn name(&self) -> &'static str;
    fn predict(&mut self, u: &Control) -> Result<(), FilterError>;
    fn update(&mut self, obs: &[Observation]) -> Result<UpdateReport, FilterError>;
    /// Number of predictions so far.
    fn step(&self) -> u64;
    fn pose(&self) -> Vector3<Real>;
    fn pose_cov(&self) -> Matrix3<Real>;
    /// Landmark ids in slot order.
    fn landmark_ids(&self) -> &[u64];
    fn landmark(&self, id: u64) -> Option<(Vector2<Real>, Matrix2<Real>)>;
    fn mean(&self) -> &DVector<Real>;
    fn cov(&self) -> &DMatrix<Real>;
}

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
    fn mean(&self) -> &DVector<Real> {
        EkfSlam::mean(self)
    }
    fn cov(&self) -> &DMatrix<Real> {
        EkfSlam::cov(self)
    }
}

/// The filter variants, parsed from their names once, at the edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FilterKind {
    /// The standard EKF-SLAM, Jacobians at the estimate.
    Standard,
}

impl FilterKind {
    /// Every variant, for listing in help texts.
    pub const ALL: [FilterKind; 1] = [FilterKind::Standard];

    pub fn name(self) -> &'static str {
        match self {
            FilterKind::Standard => "standard",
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
            .find(|k| k.name() == s)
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
    match kind {
        FilterKind::Standard => Ok(Box::new(EkfSlam::new(initial_pose, initial_cov, config)?)),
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
        let err = "fej".parse::<FilterKind>().unwrap_err();
        assert!(err.to_string().contains("standard"), "{err}");
    }
}
