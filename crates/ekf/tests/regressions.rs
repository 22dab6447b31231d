//! Regression tests named after bugs common in EKF-SLAM implementations, each with what went
//! wrong, plus determinism and "errors leave the state unchanged".

use std::f64::consts::PI;

use ekfslam_ekf::{
    Control, DMatrix, EkfSlam, FilterConfig, FilterError, IdealEkf, Matrix2, Matrix3, Measurement,
    MotionNoise, Observation, Outcome, Real, SlamFilter, TruthHint, UpdateMode, Vector2, Vector3,
    models,
};

use crate::util::{ControlKind, MeasurementKind, RandomRun};

fn rb(id: u64, range: Real, bearing: Real, cov: Matrix2<Real>) -> Observation {
    Observation {
        id: Some(id),
        z: Measurement::RangeBearing { range, bearing },
        noise: cov.into(),
    }
}

fn small_q() -> Matrix2<Real> {
    Matrix2::new(0.01, 0.0, 0.0, 0.001)
}

fn filter(pose_cov: Matrix3<Real>, mode: UpdateMode) -> EkfSlam {
    let mut config = FilterConfig::new(MotionNoise::Additive(Matrix3::from_diagonal(
        &Vector3::new(0.01, 0.01, 0.001),
    )));
    config.update_mode = mode;
    EkfSlam::new(Vector3::zeros(), pose_cov, config).expect("config")
}

/// Bug: the bearing difference z - h is not wrapped, so a landmark behind the robot, measured just across the
/// +-pi seam, produces an innovation of almost 2 pi: it never passes a gate and duplicates pile up, or it
/// wrecks the estimate.
#[test]
fn bearing_not_wrapped_in_innovation() {
    for mode in [UpdateMode::Sequential, UpdateMode::Batch] {
        let mut f = filter(
            Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.001)),
            mode,
        );
        f.update(&[rb(1, 3.0, PI - 0.005, small_q())])
            .expect("initialise");
        let (before, _) = f.landmark(1).expect("mapped");
        let report = f
            .update(&[rb(1, 3.0, -PI + 0.005, small_q())])
            .expect("update");
        let r = &report.observations[0];
        assert_eq!(r.outcome, Outcome::Updated);
        let nu = r.innovation.expect("innovation");
        assert!(
            (nu.y - 0.01).abs() < 1e-9,
            "{mode:?}: bearing innovation {} should be 0.01",
            nu.y
        );
        assert!(r.nis.expect("nis") < 1.0, "{mode:?}: NIS {:?}", r.nis);
        let (after, _) = f.landmark(1).expect("mapped");
        assert!(
            (after - before).norm() < 0.05,
            "{mode:?}: landmark jumped from {before} to {after}"
        );
    }
}

/// Bug: prediction updates Sigma_rr but leaves Sigma_rm (pose-map cross-covariance) as it was, instead of
/// G Sigma_rm; the map then fails to follow pose corrections.
#[test]
fn pose_map_cross_covariance_not_propagated_in_prediction() {
    let mut f = filter(
        Matrix3::from_diagonal(&Vector3::new(0.05, 0.02, 0.01)),
        UpdateMode::Sequential,
    );
    f.update(&[rb(1, 4.0, 0.5, small_q()), rb(2, 2.0, -1.0, small_q())])
        .expect("initialise");
    let old = f.cov().clone();
    let pose = f.pose();
    let u = Control::Velocity {
        v: 1.0,
        omega: 0.5,
        dt: 0.5,
    };
    f.predict(&u).expect("predict");
    let g = models::velocity_motion(&pose, 1.0, 0.5, 0.0, 0.5).dg_dpose;
    let g = DMatrix::from_column_slice(3, 3, g.as_slice());
    let n = old.nrows();
    let expected = &g * old.view((0, 3), (3, n - 3));
    let got = f.cov().view((0, 3), (3, n - 3)).into_owned();
    assert!(
        (&got - &expected).amax() <= 1e-14 * old.amax(),
        "Sigma_rm != G Sigma_rm:\n{got}{expected}"
    );
    assert!(
        (&got - old.view((0, 3), (3, n - 3))).amax() > 1e-3,
        "Sigma_rm did not change"
    );
    assert_eq!(
        f.cov().view((3, 0), (n - 3, 3)).into_owned(),
        got.transpose(),
        "Sigma_mr mirrors Sigma_rm"
    );
}

/// Bug: a new landmark enters with Sigma_mm = I (or some large diagonal) and no cross terms, which forgets
/// that its position error is the robot's error plus the measurement's.
#[test]
fn new_landmarks_initialised_with_identity_and_no_cross_terms() {
    for mode in [UpdateMode::Sequential, UpdateMode::Batch] {
        let p0 = Matrix3::new(0.05, 0.01, 0.002, 0.01, 0.04, -0.003, 0.002, -0.003, 0.01);
        let mut f = filter(p0, mode);
        let q = Matrix2::new(0.02, 0.001, 0.001, 0.003);
        f.update(&[rb(1, 4.0, 0.5, q)]).expect("first landmark");
        let before = f.cov().clone();
        let pose = f.pose();
        f.update(&[rb(2, 3.0, -0.7, q)]).expect("second landmark");
        let inv = models::range_bearing_inverse(&pose, 3.0, -0.7);
        let gr = DMatrix::from_column_slice(2, 3, inv.dm_dpose.as_slice());
        let gz = DMatrix::from_column_slice(2, 2, inv.dm_dz.as_slice());
        let q = DMatrix::from_column_slice(2, 2, q.as_slice());
        let sigma_rx = before.rows(0, 3);
        let expected_mm = &gr * sigma_rx.columns(0, 3) * gr.transpose() + &gz * q * gz.transpose();
        let expected_mx = &gr * sigma_rx;
        let cov = f.cov();
        let got_mm = cov.view((5, 5), (2, 2)).into_owned();
        let got_mx = cov.view((5, 0), (2, 5)).into_owned();
        let scale = cov.amax();
        assert!(
            (&got_mm - &expected_mm).amax() <= 1e-14 * scale,
            "{mode:?}: Sigma_mm {got_mm} vs {expected_mm}"
        );
        assert!(
            (&got_mx - &expected_mx).amax() <= 1e-14 * scale,
            "{mode:?}: Sigma_mx {got_mx} vs {expected_mx}"
        );
        assert!(
            got_mx.amax() > 1e-3,
            "{mode:?}: cross terms must not be zero"
        );
        assert!(
            (got_mm - DMatrix::identity(2, 2)).amax() > 0.5,
            "{mode:?}: not an identity"
        );
        // and the pose is not corrected by a first sighting
        assert_eq!(f.pose(), pose);
    }
}

/// Bug: when S = H Sigma H^T + Q is singular the inversion is "fixed" by substituting the identity, silently
/// producing a wrong gain. It must be an error that names the step and the landmark, with the state unchanged.
#[test]
fn singular_innovation_covariance_replaced_by_identity() {
    for mode in [UpdateMode::Sequential, UpdateMode::Batch] {
        let mut config = FilterConfig::new(MotionNoise::Additive(Matrix3::zeros()));
        config.update_mode = mode;
        let mut f = EkfSlam::new(Vector3::zeros(), Matrix3::zeros(), config).expect("config");
        for _ in 0..3 {
            f.predict(&Control::Odometry {
                rot1: 0.1,
                trans: 0.5,
                rot2: 0.0,
            })
            .expect("predict");
        }
        f.update(&[rb(7, 2.0, 0.3, Matrix2::zeros())])
            .expect("initialise with exact pose and Q = 0");
        let before = f.clone();
        let err = f
            .update(&[rb(7, 2.0, 0.3, Matrix2::zeros())])
            .expect_err("S = 0 is singular");
        assert_eq!(
            err,
            FilterError::NotPositiveDefinite {
                step: 3,
                landmark: Some(7)
            }
        );
        let message = err.to_string();
        assert!(
            message.contains("step 3") && message.contains("landmark 7"),
            "{message}"
        );
        assert_eq!(f.mean(), before.mean());
        assert_eq!(f.cov(), before.cov());
        assert_eq!(f.landmark_ids(), before.landmark_ids());
    }
}

/// A failure in the second observation of a step must not leave the first one applied, nor a new landmark
/// half added.
#[test]
fn a_failing_update_leaves_the_state_unchanged() {
    for mode in [UpdateMode::Sequential, UpdateMode::Batch] {
        let mut config = FilterConfig::new(MotionNoise::Additive(Matrix3::zeros()));
        config.update_mode = mode;
        let mut f = EkfSlam::new(Vector3::zeros(), Matrix3::zeros(), config).expect("config");
        f.update(&[
            rb(1, 2.0, 0.3, small_q()),
            rb(2, 3.0, -0.3, Matrix2::zeros()),
        ])
        .expect("initialise");
        let before = f.clone();
        let good = rb(1, 2.1, 0.31, small_q());
        let singular = rb(2, 3.0, -0.3, Matrix2::zeros());
        let new = rb(3, 1.0, 1.0, small_q());
        let err = f
            .update(&[good, singular, new])
            .expect_err("landmark 2 has S = 0");
        assert!(
            matches!(
                err,
                FilterError::NotPositiveDefinite {
                    landmark: Some(2),
                    ..
                }
            ),
            "{err}"
        );
        let bad_z = rb(1, Real::NAN, 0.0, small_q());
        assert!(matches!(
            f.update(&[new, bad_z]),
            Err(FilterError::NonFinite {
                landmark: Some(1),
                ..
            })
        ));
        let bad_q = rb(1, 2.0, 0.0, Matrix2::new(1.0, 0.0, 0.0, -1.0));
        assert!(matches!(
            f.update(&[bad_q]),
            Err(FilterError::InvalidCovariance {
                landmark: Some(1),
                ..
            })
        ));
        assert_eq!(f.mean(), before.mean());
        assert_eq!(f.cov(), before.cov());
        assert_eq!(f.landmark_ids(), before.landmark_ids());

        // the ideal reference given a truth that lacks an observed landmark
        let mut ideal = IdealEkf::new(Vector3::zeros(), Matrix3::zeros(), config).expect("config");
        let placed =
            |range: Real, bearing: Real| range * Vector2::new(bearing.cos(), bearing.sin());
        ideal
            .supply_truth(TruthHint {
                pose: Vector3::zeros(),
                pose_after: None,
                landmarks: [(1, placed(2.0, 0.3)), (2, placed(3.0, -0.3))].into(),
            })
            .expect("finite truth");
        ideal
            .update(&[
                rb(1, 2.0, 0.3, small_q()),
                rb(2, 3.0, -0.3, Matrix2::zeros()),
            ])
            .expect("initialise");
        let before = ideal.clone();
        ideal
            .supply_truth(TruthHint::default())
            .expect("finite truth");
        let err = ideal.update(&[good]).expect_err("no truth");
        assert_eq!(
            err,
            FilterError::MissingTruth {
                step: 0,
                landmark: 1
            }
        );
        assert_eq!(ideal.mean(), before.mean());
        assert_eq!(ideal.cov(), before.cov());
        assert_eq!(ideal.landmark_ids(), before.landmark_ids());
    }
}

#[test]
fn bad_controls_are_errors() {
    let mut f = filter(Matrix3::zeros(), UpdateMode::Sequential);
    let before = f.clone();
    assert!(matches!(
        f.predict(&Control::Velocity {
            v: 1.0,
            omega: 0.0,
            dt: -0.1
        }),
        Err(FilterError::NegativeTimeStep { step: 1, .. })
    ));
    assert!(matches!(
        f.predict(&Control::Velocity {
            v: Real::NAN,
            omega: 0.0,
            dt: 0.1
        }),
        Err(FilterError::NonFinite { .. })
    ));
    let mut g = EkfSlam::new(
        Vector3::zeros(),
        Matrix3::zeros(),
        FilterConfig::new(MotionNoise::VelocityAlpha([0.1; 6])),
    )
    .expect("config");
    assert!(matches!(
        g.predict(&Control::Odometry {
            rot1: 0.0,
            trans: 1.0,
            rot2: 0.0
        }),
        Err(FilterError::NoiseDoesNotFitControl { .. })
    ));
    assert_eq!(f.step(), before.step());
    assert_eq!(f.mean(), before.mean());
    assert_eq!(g.step(), 0);
}

#[test]
fn clutter_and_duplicates_are_rejected_and_counted() {
    let mut f = filter(
        Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.001)),
        UpdateMode::Sequential,
    );
    let clutter = Observation {
        id: None,
        ..rb(0, 1.0, 0.0, small_q())
    };
    let report = f
        .update(&[
            rb(4, 2.0, 0.1, small_q()),
            clutter,
            rb(4, 2.0, 0.1, small_q()),
        ])
        .expect("update");
    assert_eq!(report.rejected, 2);
    assert_eq!(report.initialised, 1);
    assert_eq!(report.stacked_nis, None);
    assert_eq!(report.stacked_dof, 0);
    let outcomes: Vec<Outcome> = report.observations.iter().map(|o| o.outcome).collect();
    use ekfslam_ekf::RejectReason::*;
    assert_eq!(
        outcomes,
        [
            Outcome::Initialised,
            Outcome::Rejected(NoId),
            Outcome::Rejected(DuplicateInStep)
        ]
    );
    assert_eq!(report.observations[0].slot, Some(0));
    assert_eq!(
        report.observations[0].nis, None,
        "a first sighting has no NIS"
    );
    assert_eq!(f.landmark_ids(), &[4]);
    // a re-observation reports a NIS; the stacked NIS of one observation is its NIS
    let report = f.update(&[rb(4, 2.05, 0.12, small_q())]).expect("update");
    assert_eq!(report.stacked_dof, 2);
    assert_eq!(report.stacked_nis, report.observations[0].nis);
}

#[test]
fn stacked_nis_is_the_sum_in_sequential_mode_and_joint_in_batch_mode() {
    for mode in [UpdateMode::Sequential, UpdateMode::Batch] {
        let mut f = filter(
            Matrix3::from_diagonal(&Vector3::new(0.05, 0.05, 0.01)),
            mode,
        );
        f.update(&[rb(1, 2.0, 0.3, small_q()), rb(2, 3.0, -0.5, small_q())])
            .expect("initialise");
        // move first: re-observed from the pose they were initialised at, the two innovations would be
        // uncorrelated (dh/dpose + dh/dm Gr = 0 cancels the pose error)
        f.predict(&Control::Velocity {
            v: 0.5,
            omega: 0.2,
            dt: 1.0,
        })
        .expect("predict");
        let report = f
            .update(&[rb(1, 1.6, 0.3, small_q()), rb(2, 2.6, -0.7, small_q())])
            .expect("update");
        let sum: Real = report
            .observations
            .iter()
            .map(|o| o.nis.expect("nis"))
            .sum();
        let stacked = report.stacked_nis.expect("stacked");
        assert_eq!(report.stacked_dof, 4);
        match mode {
            UpdateMode::Sequential => assert!((stacked - sum).abs() <= 1e-12 * sum),
            // correlated observations: the joint NIS differs from the sum of marginal ones
            UpdateMode::Batch => assert!((stacked - sum).abs() > 1e-6 * sum, "{stacked} vs {sum}"),
        }
    }
}

/// Same inputs, bit-identical outputs (the filter has no randomness of its own; the tests' runs are seeded).
#[test]
fn same_inputs_give_bit_identical_results() {
    let run = |seed| {
        let mut run = RandomRun::new(seed, 15, MeasurementKind::Mixed, ControlKind::Velocity);
        let mut f = EkfSlam::new(
            Vector3::zeros(),
            Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.001)),
            FilterConfig::new(MotionNoise::VelocityAlpha([
                0.01, 0.002, 0.002, 0.01, 0.001, 0.001,
            ])),
        )
        .expect("config");
        for _ in 0..100 {
            f.predict(&run.control()).expect("predict");
            f.update(&run.observe()).expect("update");
        }
        (
            f.mean().iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            f.cov().iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        )
    };
    assert_eq!(run(5), run(5));
    assert_ne!(run(5), run(6));
}

#[test]
fn landmark_accessor_reads_the_state() {
    let mut f = filter(
        Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.001)),
        UpdateMode::Batch,
    );
    f.update(&[rb(9, 2.0, 0.0, small_q())]).expect("update");
    let (m, cov) = f.landmark(9).expect("mapped");
    assert_eq!(m, Vector2::new(f.mean()[3], f.mean()[4]));
    assert_eq!(cov[(0, 1)], f.cov()[(3, 4)]);
    assert!(f.landmark(10).is_none());
}
