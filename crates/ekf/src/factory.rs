//! The variants by kind, boxed behind [`SlamFilter`]: [`build_filter`].

use crate::{
    Association, EifSlam, EkfSlam, FejEkf, FilterConfig, FilterError, FilterKind, IdealEkf,
    IekfSlam, Matrix3, OcEkf, Real, SlamFilter, UkfSlam, Vector3,
};

/// A boxed filter of the given kind. Association without ids ([`crate::Association::Anonymous`]) is refused
/// for a kind that does not offer it ([`FilterKind::associates_without_ids`]).
pub fn build_filter(
    kind: FilterKind,
    initial_pose: Vector3<Real>,
    initial_cov: Matrix3<Real>,
    config: FilterConfig,
) -> Result<Box<dyn SlamFilter>, FilterError> {
    if !kind.associates_without_ids() && matches!(config.association, Association::Anonymous(_)) {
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
