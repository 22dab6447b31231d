//! NEES statistics, and chi-square quantiles against tabulated values (the bounds of averages are `ekfslam-eval`'s).

use std::f64::consts::PI;

use ekfslam_ekf::nees::{
    chi2_quantile, landmark_nees, map_nees, pose_nees, position_nees, state_nees,
};
use ekfslam_ekf::{DMatrix, DVector, FilterError, Matrix2, Matrix3, Vector2, Vector3};

#[test]
fn chi2_quantiles_and_bad_arguments() {
    assert!((chi2_quantile(2.0, 0.95) - 5.991464547107979).abs() < 1e-9);
    assert!((chi2_quantile(1.0, 0.5) - 0.454936423119572).abs() < 1e-9);
    assert!(chi2_quantile(0.0, 0.5).is_nan());
    assert!(chi2_quantile(2.0, 1.5).is_nan());
    assert!(chi2_quantile(f64::NAN, 0.5).is_nan());
}

#[test]
fn pose_nees_wraps_the_heading_error() {
    let cov = Matrix3::from_diagonal(&Vector3::new(0.04, 0.01, 0.0001));
    let est = Vector3::new(1.2, -0.9, PI - 0.01);
    let truth = Vector3::new(1.0, -1.0, -PI + 0.01);
    let nees = pose_nees(&est, &cov, &truth).expect("nees");
    let expected = 0.2f64.powi(2) / 0.04 + 0.1f64.powi(2) / 0.01 + 0.02f64.powi(2) / 0.0001;
    assert!(
        (nees - expected).abs() < 1e-9 * expected,
        "{nees} vs {expected}"
    );
    assert!(matches!(
        pose_nees(&est, &Matrix3::zeros(), &truth),
        Err(FilterError::SingularCovariance { .. })
    ));
}

#[test]
fn point_nees_uses_the_full_2x2_covariance() {
    let cov = Matrix2::new(2.0, 1.0, 1.0, 2.0);
    let e = Vector2::new(1.0, -1.0);
    // cov^-1 = [2 -1; -1 2] / 3, e^T cov^-1 e = (2 + 2 + 2) / 3 = 2
    for f in [landmark_nees, position_nees] {
        let nees = f(&e, &cov, &Vector2::zeros()).expect("nees");
        assert!((nees - 2.0).abs() < 1e-12, "{nees}");
    }
}

#[test]
fn state_and_map_nees_use_the_correlations() {
    // two landmarks, strongly correlated with each other
    let mut cov = DMatrix::identity(7, 7) * 0.1;
    cov[(3, 5)] = 0.09;
    cov[(5, 3)] = 0.09;
    let truth = DVector::from_column_slice(&[0.0, 0.0, PI - 0.01, 1.0, 2.0, 3.0, 4.0]);
    let mut mean = truth.clone();
    mean[2] = -PI + 0.01; // heading error 0.02 across the seam
    mean[3] += 0.3;
    mean[5] += 0.3; // a common shift: cheap under the correlation
    let map = [Vector2::new(1.0, 2.0), Vector2::new(3.0, 4.0)];
    let joint = map_nees(&mean, &cov, &map).expect("map nees");
    // the correlated pair: e = (0.3, 0.3) over [[0.1, 0.09], [0.09, 0.1]]: e^T P^-1 e = 2 * 0.09 / 0.19
    let expected = 2.0 * 0.09 / 0.19;
    assert!((joint - expected).abs() < 1e-9, "{joint} vs {expected}");
    let independent = 2.0 * 0.09 / 0.1;
    assert!(
        joint < 0.6 * independent,
        "ignoring correlations would give {independent}"
    );
    let state = state_nees(&mean, &cov, &truth).expect("state nees");
    assert!((state - (expected + 0.0004 / 0.1)).abs() < 1e-9, "{state}");
    assert_eq!(
        map_nees(&mean.rows(0, 3).into_owned(), &DMatrix::identity(3, 3), &[]),
        Ok(0.0)
    );
    assert!(matches!(
        map_nees(&mean, &cov, &map[..1]),
        Err(FilterError::DimensionMismatch { .. })
    ));
    assert!(matches!(
        state_nees(&mean, &cov.rows(0, 5).into_owned(), &truth),
        Err(FilterError::DimensionMismatch { .. })
    ));
}
