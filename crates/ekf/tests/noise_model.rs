//! The assumed measurement noise per observation: a range-dependent sigma is evaluated at the filter's own
//! predicted range for re-observations (never at the measured one, which would make Q depend on the noise and
//! pull the map towards the robot), at the measured range when a landmark is initialised, and at the true range
//! in the ideal reference; a fixed Q is used as given.

use ekfslam_ekf::{
    Control, EkfSlam, FilterConfig, FilterError, IdealEkf, Matrix2, Matrix3, Measurement,
    MeasurementNoise, MotionNoise, Observation, Real, SlamFilter, TruthHint, UpdateMode, Vector2,
    Vector3, models,
};

const MODEL: MeasurementNoise = MeasurementNoise::RangeBearing {
    sigma_range: 0.1,
    sigma_range_per_m: 0.05,
    sigma_bearing: 0.02,
};

fn q_at(range: Real) -> Matrix2<Real> {
    let sr = 0.1 + 0.05 * range;
    Matrix2::new(sr * sr, 0.0, 0.0, 0.02 * 0.02)
}

fn rb(id: u64, range: Real, bearing: Real, noise: MeasurementNoise) -> Observation {
    Observation {
        id: Some(id),
        z: Measurement::RangeBearing { range, bearing },
        noise,
    }
}

/// A filter that has mapped landmarks 1 (range 4) and 2 (range 2.5) and then moved.
fn mapped(mode: UpdateMode) -> EkfSlam {
    let mut config = FilterConfig::new(MotionNoise::Additive(Matrix3::from_diagonal(
        &Vector3::new(0.02, 0.02, 0.004),
    )));
    config.update_mode = mode;
    let p0 = Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.002));
    let mut f = EkfSlam::new(Vector3::zeros(), p0, config).expect("config");
    f.update(&[rb(1, 4.0, 0.3, MODEL), rb(2, 2.5, -0.9, MODEL)])
        .expect("initialise");
    f.predict(&Control::Odometry {
        rot1: 0.05,
        trans: 0.4,
        rot2: 0.0,
    })
    .expect("predict");
    f
}

fn predicted_range(f: &EkfSlam, id: u64) -> Real {
    let (m, _) = f.landmark(id).expect("mapped");
    models::range_bearing(&f.pose(), &m).z.x
}

#[test]
fn the_models_evaluate_as_documented() {
    let q = Matrix2::new(0.3, 0.1, 0.1, 0.2);
    let fixed = MeasurementNoise::Fixed(q);
    for at in [Vector2::new(0.0, 0.0), Vector2::new(7.0, -3.0)] {
        assert_eq!(fixed.cov_at(&at), q);
    }
    assert_eq!(MODEL.cov_at(&Vector2::new(3.0, 1.0)), q_at(3.0));
    assert_eq!(MODEL.cov_at(&Vector2::new(-3.0, 1.0)), q_at(3.0));
}

/// A landmark's first sighting uses Q at the measured range: the same covariance as a fixed Q(measured).
#[test]
fn initialisation_uses_the_measured_range() {
    let p0 = Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.002));
    let config = FilterConfig::new(MotionNoise::Additive(Matrix3::zeros()));
    let mut a = EkfSlam::new(Vector3::zeros(), p0, config).unwrap();
    let mut b = a.clone();
    a.update(&[rb(1, 4.0, 0.3, MODEL)]).unwrap();
    b.update(&[rb(1, 4.0, 0.3, q_at(4.0).into())]).unwrap();
    assert_eq!(a.cov(), b.cov());
    let mut c = EkfSlam::new(Vector3::zeros(), p0, config).unwrap();
    c.update(&[rb(1, 4.0, 0.3, q_at(3.0).into())]).unwrap();
    assert_ne!(
        a.cov(),
        c.cov(),
        "the test must be able to tell Q(4) from Q(3)"
    );
}

/// A re-observation measured at 4.6 m of a landmark predicted at about 3.65 m: S and the posterior are those
/// of a fixed Q at the PREDICTED range, and S differs from the one of Q(measured) by exactly
/// sigma_r(predicted)^2 - sigma_r(measured)^2. Sequential mode evaluates the second observation at the state the
/// first one corrected, batch mode at the predicted state.
#[test]
fn reobservations_use_the_predicted_range() {
    let obs =
        |n1: MeasurementNoise, n2: MeasurementNoise| [rb(1, 4.6, 0.25, n1), rb(2, 2.3, -1.0, n2)];
    for mode in [UpdateMode::Sequential, UpdateMode::Batch] {
        let f = mapped(mode);
        let r1 = predicted_range(&f, 1);
        // where the second observation is linearised: after the first (sequential) or before (batch)
        let r2 = match mode {
            UpdateMode::Sequential => {
                let mut g = f.clone();
                g.update(&[rb(1, 4.6, 0.25, q_at(r1).into())]).unwrap();
                predicted_range(&g, 2)
            }
            UpdateMode::Batch => predicted_range(&f, 2),
        };
        assert!((r1 - 4.6).abs() > 0.5, "{mode:?}: predicted {r1}");
        let mut with_model = f.clone();
        let got = with_model.update(&obs(MODEL, MODEL)).unwrap();
        let mut with_fixed = f.clone();
        let want = with_fixed
            .update(&obs(q_at(r1).into(), q_at(r2).into()))
            .unwrap();
        let scale = f.cov().amax();
        assert!(
            (with_model.cov() - with_fixed.cov()).amax() <= 1e-14 * scale,
            "{mode:?}"
        );
        assert!((with_model.mean() - with_fixed.mean()).amax() <= 1e-14 * f.mean().amax());
        for (g, w) in got.observations.iter().zip(&want.observations) {
            let (sg, sw) = (g.innovation_cov.unwrap(), w.innovation_cov.unwrap());
            assert!(
                (sg - sw).amax() <= 1e-14 * sw.amax(),
                "{mode:?}: {sg} vs {sw}"
            );
        }
        let mut at_measured = f.clone();
        let measured = at_measured
            .update(&obs(q_at(4.6).into(), q_at(2.3).into()))
            .unwrap();
        let s_model = got.observations[0].innovation_cov.unwrap();
        let s_measured = measured.observations[0].innovation_cov.unwrap();
        let expected = q_at(r1)[(0, 0)] - q_at(4.6)[(0, 0)];
        let diff = s_model[(0, 0)] - s_measured[(0, 0)];
        assert!(
            (diff - expected).abs() <= 1e-12 * s_model[(0, 0)],
            "{mode:?}: S differs by {diff}, expected {expected}"
        );
    }
}

/// The ideal reference evaluates Q at the true range, as the simulator draws it.
#[test]
fn the_ideal_filter_evaluates_q_at_the_true_range() {
    for mode in [UpdateMode::Sequential, UpdateMode::Batch] {
        let f = mapped_ideal(mode);
        let true_pose = f.pose() + Vector3::new(0.1, -0.05, 0.01);
        let (m1, _) = f.landmark(1).unwrap();
        let true_m1 = m1 + Vector2::new(0.2, 0.3);
        let true_range = models::range_bearing(&true_pose, &true_m1).z.x;
        let predicted = models::range_bearing(&f.pose(), &m1).z.x;
        assert!((true_range - predicted).abs() > 0.1);
        let truth = TruthHint {
            pose: true_pose,
            pose_after: None,
            landmarks: [(1, true_m1)].into(),
        };
        let mut a = f.clone();
        a.supply_truth(truth.clone()).unwrap();
        let ra = a.update(&[rb(1, 4.6, 0.25, MODEL)]).unwrap();
        let mut b = f.clone();
        b.supply_truth(truth).unwrap();
        let rb_ = b
            .update(&[rb(1, 4.6, 0.25, q_at(true_range).into())])
            .unwrap();
        assert_eq!(
            ra.observations[0].innovation_cov,
            rb_.observations[0].innovation_cov
        );
        assert_eq!(a.cov(), b.cov());
    }
}

/// [`mapped`] for the ideal reference, its truth where the estimate puts it.
fn mapped_ideal(mode: UpdateMode) -> IdealEkf {
    let mut config = FilterConfig::new(MotionNoise::Additive(Matrix3::from_diagonal(
        &Vector3::new(0.02, 0.02, 0.004),
    )));
    config.update_mode = mode;
    let p0 = Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.002));
    let mut f = IdealEkf::new(Vector3::zeros(), p0, config).expect("config");
    let placed = |range: Real, bearing: Real| range * Vector2::new(bearing.cos(), bearing.sin());
    f.supply_truth(TruthHint {
        pose: Vector3::zeros(),
        pose_after: None,
        landmarks: [(1, placed(4.0, 0.3)), (2, placed(2.5, -0.9))].into(),
    })
    .expect("finite truth");
    f.update(&[rb(1, 4.0, 0.3, MODEL), rb(2, 2.5, -0.9, MODEL)])
        .expect("initialise");
    let (rot1, trans, rot2) = (0.05, 0.4, 0.0);
    f.supply_truth(TruthHint {
        pose: Vector3::zeros(),
        pose_after: Some(models::odometry_motion(&Vector3::zeros(), rot1, trans, rot2).pose),
        landmarks: Default::default(),
    })
    .expect("finite truth");
    f.predict(&Control::Odometry { rot1, trans, rot2 })
        .expect("predict");
    f
}

#[test]
fn invalid_noise_models_are_errors() {
    let mut f = mapped(UpdateMode::Sequential);
    let before = f.cov().clone();
    let negative = MeasurementNoise::RangeBearing {
        sigma_range: 0.1,
        sigma_range_per_m: -0.01,
        sigma_bearing: 0.02,
    };
    assert!(matches!(
        f.update(&[rb(1, 4.0, 0.3, negative)]),
        Err(FilterError::InvalidCovariance {
            landmark: Some(1),
            ..
        })
    ));
    let cartesian = Observation {
        id: Some(1),
        z: Measurement::Cartesian { x: 1.0, y: 2.0 },
        noise: MODEL,
    };
    let err = f.update(&[cartesian]).unwrap_err();
    assert!(matches!(
        err,
        FilterError::NoiseDoesNotFitMeasurement { landmark: 1, .. }
    ));
    assert!(err.to_string().contains("range-bearing"), "{err}");
    assert_eq!(
        f.cov(),
        &before,
        "a failed update leaves the state unchanged"
    );
}

/// The car model's noise is the encoder speed's and the steering's mapped through the model:
/// `Sigma_rr <- G Sigma_rr G^T + V M V^T` with `V = dg/d(speed, steering)` (3 x 2) and `M = diag(sigma_v^2,
/// sigma_alpha^2)`; a steering the model cannot take, and a noise model of another control, are errors that
/// leave the filter as it was.
#[test]
fn the_car_noise_is_mapped_through_the_model_and_bad_car_controls_are_errors() {
    use crate::util::TEST_CAR;
    use ekfslam_ekf::{
        Control, EkfSlam, FilterConfig, FilterError, Matrix3, MotionNoise, Vector3, models,
    };

    let (sigma_speed, sigma_steering) = (0.3, 0.05);
    let noise = MotionNoise::Ackermann {
        sigma_speed,
        sigma_steering,
    };
    let p0 = Matrix3::from_diagonal(&Vector3::new(0.01, 0.02, 0.003));
    let pose = Vector3::new(1.0, 2.0, 0.4);
    let mut f = EkfSlam::new(pose, p0, FilterConfig::new(noise)).unwrap();
    let (speed, steering, dt) = (2.0, 0.3, 0.1);
    let u = Control::Ackermann {
        speed,
        steering,
        dt,
        car: TEST_CAR,
    };
    f.predict(&u).unwrap();
    let at = models::ackermann_motion(&pose, speed, steering, dt, &TEST_CAR);
    let v = at.dg_du.fixed_columns::<2>(0).into_owned();
    let m = nalgebra::Matrix2::new(
        sigma_speed * sigma_speed,
        0.0,
        0.0,
        sigma_steering * sigma_steering,
    );
    let expected = at.dg_dpose * p0 * at.dg_dpose.transpose() + v * m * v.transpose();
    assert!((f.pose_cov() - expected).amax() < 1e-15 * expected.amax() * 10.0);
    assert!((f.pose() - at.pose).amax() < 1e-15 * 10.0);
    assert_eq!(at.dg_du.column(2).amax(), 0.0, "no third control component");

    let before = f.clone();
    let singular = (TEST_CAR.wheel_base / TEST_CAR.encoder_offset).atan();
    for steering in [singular, singular + 0.1, std::f64::consts::FRAC_PI_2, -2.0] {
        let bad = Control::Ackermann {
            speed,
            steering,
            dt,
            car: TEST_CAR,
        };
        let err = f.predict(&bad).unwrap_err();
        assert!(
            matches!(err, FilterError::SteeringBeyondModel { .. }),
            "{steering}: {err}"
        );
    }
    let no_wheel_base = Control::Ackermann {
        speed,
        steering: 0.1,
        dt,
        car: models::CarGeometry {
            wheel_base: 0.0,
            ..TEST_CAR
        },
    };
    assert!(matches!(
        f.predict(&no_wheel_base),
        Err(FilterError::InvalidCar { .. })
    ));
    let velocity = Control::Velocity {
        v: 1.0,
        omega: 0.0,
        dt,
    };
    let err = f.predict(&velocity).unwrap_err();
    assert_eq!(
        err.to_string(),
        "step 2: motion noise Ackermann cannot be used with a velocity control"
    );
    assert_eq!(f.mean(), before.mean());
    assert_eq!(f.cov(), before.cov());
}
