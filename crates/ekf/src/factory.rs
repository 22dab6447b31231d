//! The variants by kind, boxed behind [`SlamFilter`]: [`build_filter`].

use crate::{
    Association, EifSlam, EkfSlam, FejEkf, FilterConfig, FilterError, FilterKind, IdealEkf,
    IekfSlam, Matrix3, OcEkf, Real, SlamFilter, UkfSlam, Vector3,
};

/// A boxed filter of the given kind. Association without ids ([`crate::Association::Anonymous`]) is refused
/// for a kind that does not offer it ([`FilterKind::associates_without_ids`]).
///
/// ```
/// use ekfslam_ekf::{Control, FilterConfig, FilterKind, Matrix3, MotionNoise, Vector3, build_filter};
///
/// let kind: FilterKind = "fej".parse()?;
/// let config = FilterConfig::new(MotionNoise::Additive(Matrix3::identity() * 1e-4));
/// let mut filter = build_filter(kind, Vector3::zeros(), Matrix3::identity() * 1e-4, config)?;
/// assert_eq!(filter.name(), "fej");
/// filter.predict(&Control::Odometry { rot1: 0.0, trans: 1.0, rot2: 0.0 })?;
/// assert!((filter.pose() - Vector3::new(1.0, 0.0, 0.0)).amax() < 1e-12);
/// // one step of additive noise on the prior
/// assert!((filter.pose_cov()[(0, 0)] - 2e-4).abs() < 1e-15);
/// // a real filter never takes the truth; FEJ associates without ids like the standard EKF
/// assert!(!filter.needs_truth() && kind.associates_without_ids());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn build_filter(
    kind: FilterKind,
    initial_pose: Vector3<Real>,
    initial_cov: Matrix3<Real>,
    config: FilterConfig,
) -> Result<Box<dyn SlamFilter>, FilterError> {
    if !kind.associates_without_ids() && matches!(config.association, Association::Anonymous(_)) {
        return Err(FilterError::UnsupportedConfig {
            filter: kind.name(),
            what: "association without ids (only the \"ekf\", \"fej\" and \"oc\" variants associate and manage landmarks)",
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
