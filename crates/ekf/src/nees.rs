//! Consistency statistics: NEES and NIS of estimates against a truth the caller supplies, and chi-square quantiles.
//!
//! NEES `e^T P^-1 e` (Bar-Shalom, Li, Kirubarajan 2001, sec. 5.4) is chi-square with `dim e` dof for a
//! consistent filter; heading errors are wrapped. `P^-1` is applied through a Cholesky factor, so a singular
//! covariance is an error, not a silent pseudo-inverse.

use nalgebra::{Cholesky, Dyn};
use statrs::distribution::{ChiSquared, ContinuousCDF};

use crate::{DMatrix, DVector, FilterError, Matrix2, Matrix3, Real, Vector2, Vector3, wrap_angle};

/// `e^T P^-1 e` through Cholesky.
fn mahalanobis(
    e: DVector<Real>,
    cov: DMatrix<Real>,
    what: &'static str,
) -> Result<Real, FilterError> {
    let chol = Cholesky::<Real, Dyn>::new(cov).ok_or(FilterError::SingularCovariance { what })?;
    let value = e.dot(&chol.solve(&e));
    if value.is_finite() {
        Ok(value)
    } else {
        Err(FilterError::SingularCovariance { what })
    }
}

/// 3-dof NEES of a pose estimate; the heading error is wrapped.
pub fn pose_nees(
    est: &Vector3<Real>,
    cov: &Matrix3<Real>,
    truth: &Vector3<Real>,
) -> Result<Real, FilterError> {
    let mut e = est - truth;
    e.z = wrap_angle(e.z);
    mahalanobis(
        DVector::from_column_slice(e.as_slice()),
        DMatrix::from_column_slice(3, 3, cov.as_slice()),
        "pose NEES",
    )
}

/// 2-dof NEES of the position part of a pose estimate (`cov` its 2x2 position block).
pub fn position_nees(
    est: &Vector2<Real>,
    cov: &Matrix2<Real>,
    truth: &Vector2<Real>,
) -> Result<Real, FilterError> {
    point_nees(est, cov, truth, "position NEES")
}

/// 2-dof NEES of one landmark. Landmark errors are correlated within a run: use [`map_nees`] for the map.
pub fn landmark_nees(
    est: &Vector2<Real>,
    cov: &Matrix2<Real>,
    truth: &Vector2<Real>,
) -> Result<Real, FilterError> {
    point_nees(est, cov, truth, "landmark NEES")
}

fn point_nees(
    est: &Vector2<Real>,
    cov: &Matrix2<Real>,
    truth: &Vector2<Real>,
    what: &'static str,
) -> Result<Real, FilterError> {
    let e = est - truth;
    mahalanobis(
        DVector::from_column_slice(e.as_slice()),
        DMatrix::from_column_slice(2, 2, cov.as_slice()),
        what,
    )
}

/// NEES of the full state (`3 + 2L` dof), `truth` in the same layout; index 2 is the heading and is wrapped.
pub fn state_nees(
    mean: &DVector<Real>,
    cov: &DMatrix<Real>,
    truth: &DVector<Real>,
) -> Result<Real, FilterError> {
    let n = mean.len();
    check_dims("state NEES: covariance", n, cov)?;
    if truth.len() != n {
        return Err(FilterError::DimensionMismatch {
            what: "state NEES: truth",
            expected: n,
            found: truth.len(),
        });
    }
    if n < 3 {
        return Err(FilterError::DimensionMismatch {
            what: "state NEES: state",
            expected: 3,
            found: n,
        });
    }
    let mut e = mean - truth;
    e[2] = wrap_angle(e[2]);
    mahalanobis(e, cov.clone(), "state NEES")
}

/// The joint map NEES over the mapped landmarks (2L dof), from the full covariance's map block (correlated
/// landmarks!). `truth_map` holds the true positions in slot order, one per mapped landmark. With no landmark
/// mapped it is 0 (0 dof). Only the lower triangle of `cov` is read (a Cholesky factorisation), so
/// [`crate::SlamFilter::cov_lower`] will do.
pub fn map_nees(
    mean: &DVector<Real>,
    cov: &DMatrix<Real>,
    truth_map: &[Vector2<Real>],
) -> Result<Real, FilterError> {
    let n = mean.len();
    check_dims("map NEES: covariance", n, cov)?;
    let expected = 3 + 2 * truth_map.len();
    if n != expected {
        return Err(FilterError::DimensionMismatch {
            what: "map NEES: state for the true map",
            expected,
            found: n,
        });
    }
    if truth_map.is_empty() {
        return Ok(0.0);
    }
    let truth = DVector::from_iterator(
        2 * truth_map.len(),
        truth_map.iter().flat_map(|m| [m.x, m.y]),
    );
    let e = mean.rows(3, n - 3) - truth;
    mahalanobis(e, cov.view((3, 3), (n - 3, n - 3)).into_owned(), "map NEES")
}

fn check_dims(what: &'static str, n: usize, cov: &DMatrix<Real>) -> Result<(), FilterError> {
    if cov.nrows() != n || cov.ncols() != n {
        return Err(FilterError::DimensionMismatch {
            what,
            expected: n,
            found: cov.nrows().max(cov.ncols()),
        });
    }
    Ok(())
}

/// The `p`-quantile of the chi-square distribution with `dof` degrees of freedom (statrs). NaN when `dof` is not
/// positive and finite or `p` is outside `[0, 1]`.
pub fn chi2_quantile(dof: Real, p: Real) -> Real {
    if !(0.0..=1.0).contains(&p) {
        return Real::NAN;
    }
    match ChiSquared::new(dof) {
        Ok(chi2) if dof.is_finite() => chi2.inverse_cdf(p),
        _ => Real::NAN,
    }
}
