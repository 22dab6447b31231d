//! The filter variants behind `SlamFilter`: the ideal EKF takes the truth only through `supply_truth` and
//! refuses to run without it (its numbers are checked against the dense oracle in `oracle_agreement`); the
//! FEJ-EKF against a dense textbook FEJ over random runs and its propagation Jacobian by hand; FEJ and OC gain
//! no information along the unobservable directions, nor does the ideal EKF along the true ones with noisy
//! odometry; every variant recovers the truth from noise-free data.

use std::collections::HashMap;

use ekfslam_ekf::oracle::DenseEkfSlam;
use ekfslam_ekf::{
    Control, CovarianceUpdate, DMatrix, EkfSlam, FejEkf, FilterConfig, FilterError, FilterKind,
    IdealEkf, LandmarkInit, Matrix2, Matrix3, Measurement, MotionNoise, Observation, OcEkf, Real,
    SlamFilter, TruthHint, UpdateMode, Vector2, Vector3, build_filter, models, wrap_angle,
};

use crate::util::{ControlKind, MeasurementKind, RandomRun};

pub(crate) fn p0() -> Matrix3<Real> {
    Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.001))
}

pub(crate) fn alpha_config(control: ControlKind) -> FilterConfig {
    FilterConfig::new(match control {
        ControlKind::Velocity => {
            MotionNoise::VelocityAlpha([0.01, 0.002, 0.002, 0.01, 0.001, 0.001])
        }
        ControlKind::Odometry => MotionNoise::OdometryAlpha([0.02, 0.002, 0.02, 0.002]),
        ControlKind::Car => crate::util::TEST_CAR_NOISE,
    })
}

/// `|a - b|` entry by entry against `sqrt(a_ii a_jj)` (floor 1e-12 of the largest entry), and the means.
fn assert_same_state(
    f: &dyn SlamFilter,
    mean: &ekfslam_ekf::DVector<Real>,
    cov: &ekfslam_ekf::DMatrix<Real>,
    what: &str,
) {
    assert_eq!(f.mean().len(), mean.len(), "{what}: sizes");
    let n = mean.len();
    let scale = cov.amax();
    for i in 0..n {
        for j in 0..n {
            let own = (cov[(i, i)] * cov[(j, j)]).abs().sqrt();
            let err = (f.cov()[(i, j)] - cov[(i, j)]).abs();
            assert!(
                err <= 1e-8 * own + 1e-12 * scale,
                "{what}: cov ({i}, {j}) differs by {err:e} (own scale {own:e})"
            );
        }
    }
    let mut d = f.mean() - mean;
    d[2] = wrap_angle(d[2]);
    assert!(
        d.amax() <= 1e-9 * mean.amax().max(1.0),
        "{what}: mean differs by {:e}",
        d.amax()
    );
}

#[test]
fn the_ideal_filter_refuses_to_run_without_the_truth() {
    let config = alpha_config(ControlKind::Odometry);
    let mut f = IdealEkf::new(Vector3::zeros(), p0(), config).unwrap();
    assert!(f.needs_truth());
    let u = Control::Odometry {
        rot1: 0.1,
        trans: 0.5,
        rot2: 0.0,
    };
    let err = f.predict(&u).unwrap_err();
    assert!(matches!(
        err,
        FilterError::TruthNotSupplied {
            operation: "predict",
            ..
        }
    ));
    assert!(err.to_string().contains("supply_truth"), "{err}");
    assert_eq!(
        f.step(),
        0,
        "a refused prediction leaves the filter unchanged"
    );
    // the prediction needs the true pose at the end of the motion as well as at its start
    f.supply_truth(TruthHint::default()).unwrap();
    let err = f.predict(&u).unwrap_err();
    assert_eq!(err, FilterError::MissingTrueEndPose { step: 0 });
    assert!(err.to_string().contains("pose_after"), "{err}");
    assert_eq!(f.step(), 0);
    // the truth is consumed by one operation: the update after a supplied predict has none
    f.supply_truth(TruthHint {
        pose_after: Some(Vector3::new(0.5, 0.05, 0.1)),
        ..TruthHint::default()
    })
    .unwrap();
    f.predict(&u).unwrap();
    let obs = [Observation {
        id: Some(1),
        z: Measurement::RangeBearing {
            range: 2.0,
            bearing: 0.1,
        },
        noise: Matrix2::identity().scale(0.01).into(),
    }];
    assert!(matches!(
        f.update(&obs),
        Err(FilterError::TruthNotSupplied {
            operation: "update",
            ..
        })
    ));
    // truth without the observed landmark
    f.supply_truth(TruthHint::default()).unwrap();
    assert!(matches!(
        f.update(&obs),
        Err(FilterError::MissingTruth { landmark: 1, .. })
    ));
    assert!(f.landmark_ids().is_empty());
    let bad = TruthHint {
        pose: Vector3::new(Real::NAN, 0.0, 0.0),
        ..TruthHint::default()
    };
    assert!(matches!(
        f.supply_truth(bad),
        Err(FilterError::NonFinite { .. })
    ));
    let bad_end = TruthHint {
        pose_after: Some(Vector3::new(0.0, Real::INFINITY, 0.0)),
        ..TruthHint::default()
    };
    assert!(matches!(
        f.supply_truth(bad_end),
        Err(FilterError::NonFinite { .. })
    ));
}

#[test]
fn real_filters_refuse_the_truth() {
    for kind in FilterKind::ALL {
        let mut f = build_filter(
            kind,
            Vector3::zeros(),
            p0(),
            alpha_config(ControlKind::Velocity),
        )
        .unwrap();
        assert_eq!(f.name(), kind.name());
        if kind == FilterKind::Ideal {
            continue;
        }
        assert!(!f.needs_truth());
        assert!(matches!(
            f.supply_truth(TruthHint::default()),
            Err(FilterError::TruthNotAccepted { .. })
        ));
    }
}

/// The FEJ propagation Jacobian, by hand: after a correction has moved the pose, the next prediction uses
/// `G = [1 0 -dy; 0 1 dx; 0 0 1]` with `(dx, dy)` the new propagated position minus the PREVIOUS PROPAGATED one,
/// not the displacement from the corrected pose (that would be the standard EKF's G).
#[test]
fn fej_propagation_uses_the_previous_propagated_position() {
    let r = Matrix3::from_diagonal(&Vector3::new(0.02, 0.01, 0.004));
    let config = FilterConfig::new(MotionNoise::Additive(r));
    let mut f = FejEkf::new(Vector3::new(0.0, 0.0, 0.2), p0(), config).unwrap();
    let rb = |id, range, bearing| Observation {
        id: Some(id),
        z: Measurement::RangeBearing { range, bearing },
        noise: Matrix2::new(0.01, 0.0, 0.0, 0.001).into(),
    };
    f.update(&[rb(1, 3.0, 0.5), rb(2, 2.0, -0.8)]).unwrap();
    let u = Control::Odometry {
        rot1: 0.1,
        trans: 0.6,
        rot2: -0.05,
    };
    f.predict(&u).unwrap();
    let propagated = f.propagated_pose();
    assert_eq!(propagated, f.pose());
    f.update(&[rb(1, 2.3, 0.45), rb(2, 1.6, -1.1)]).unwrap();
    let corrected = f.pose();
    assert!(
        (corrected - propagated).xy().norm() > 1e-3,
        "the correction must move the pose"
    );
    let before = f.cov().clone();
    f.predict(&u).unwrap();
    let d = f.pose().xy() - propagated.xy();
    let g = Matrix3::new(1.0, 0.0, -d.y, 0.0, 1.0, d.x, 0.0, 0.0, 1.0);
    let sigma_rr = before.fixed_view::<3, 3>(0, 0).into_owned();
    let expected_rr = g * sigma_rr * g.transpose() + r;
    let got_rr = f.pose_cov();
    assert!(
        (got_rr - expected_rr).amax() <= 1e-14 * expected_rr.amax(),
        "{got_rr} vs {expected_rr}"
    );
    let expected_rm = g * before.fixed_view::<3, 4>(0, 3);
    assert!((f.cov().fixed_view::<3, 4>(0, 3) - expected_rm).amax() <= 1e-14 * before.amax());
    // the standard G differs here: the test can tell them apart
    let standard = models::odometry_motion(&corrected, 0.1, 0.6, -0.05).dg_dpose;
    assert!((standard * sigma_rr * standard.transpose() + r - expected_rr).amax() > 1e-6);
}

fn configs() -> Vec<FilterConfig> {
    let mut out = Vec::new();
    for update_mode in [UpdateMode::Sequential, UpdateMode::Batch] {
        for covariance_update in [CovarianceUpdate::Standard, CovarianceUpdate::Joseph] {
            for landmark_init in [
                LandmarkInit::CrossCovariance,
                LandmarkInit::Prior { variance: 1000.0 },
            ] {
                out.push((update_mode, covariance_update, landmark_init));
            }
        }
    }
    out.into_iter()
        .map(|(update_mode, covariance_update, landmark_init)| {
            let mut c = FilterConfig::new(MotionNoise::Additive(Matrix3::zeros()));
            c.update_mode = update_mode;
            c.covariance_update = covariance_update;
            c.landmark_init = landmark_init;
            c
        })
        .collect()
}

/// FEJ-EKF against the dense textbook FEJ (full G and H, explicit inverse) over random runs in every
/// configuration, and visibly different from the standard EKF on the same data.
#[test]
fn fej_agrees_with_the_dense_fej_oracle() {
    let mut seed = 300;
    for base in configs() {
        for control in [
            ControlKind::Velocity,
            ControlKind::Odometry,
            ControlKind::Car,
        ] {
            seed += 1;
            let config = FilterConfig {
                motion_noise: alpha_config(control).motion_noise,
                ..base
            };
            let mut run = RandomRun::new(seed, 12, MeasurementKind::Mixed, control);
            let mut fej = FejEkf::new(Vector3::zeros(), p0(), config).unwrap();
            let mut dense = DenseEkfSlam::new_fej(Vector3::zeros(), p0(), config);
            let mut standard = EkfSlam::new(Vector3::zeros(), p0(), config).unwrap();
            for t in 0..150 {
                let u = run.control();
                fej.predict(&u).unwrap();
                dense.predict(&u, None).unwrap();
                standard.predict(&u).unwrap();
                let obs = run.observe();
                let report = SlamFilter::update(&mut fej, &obs).unwrap();
                let nis = dense.update(&obs, None).unwrap();
                standard.update(&obs).unwrap();
                let what = format!("{config:?} step {t}");
                assert_eq!(SlamFilter::landmark_ids(&fej), &dense.ids[..], "{what}");
                assert_same_state(&fej, &dense.mean, &dense.cov, &what);
                for (r, n) in report.observations.iter().zip(&nis) {
                    if let (Some(a), Some(b)) = (r.nis, n) {
                        assert!((a - b).abs() <= 1e-7 * b.max(1.0), "{what}: NIS {a} vs {b}");
                    }
                }
            }
            let differs = (SlamFilter::cov(&fej) - standard.cov()).amax() / standard.cov().amax();
            assert!(
                differs > 1e-6,
                "{config:?}: FEJ equals the standard EKF ({differs:e})"
            );
        }
    }
}

/// Noise-free motion and measurements from the true start: every variant recovers the true trajectory and map.
/// The Jacobian-based variants have zero innovations throughout and recover it to rounding. The UKF's estimate
/// is a posterior MEAN, which differs from the noise-free point by O(sigma^2) (a landmark placed from a bearing
/// with variance s^2 at range r lies on average r s^2 / 2 closer: 2.4e-4 m here at the nominal noise), so the
/// UKF is run with every assumed variance scaled by 1e-6 and held to 1e-8.
#[test]
fn every_variant_recovers_the_truth_from_noise_free_data() {
    let landmarks: Vec<Vector2<Real>> = (0..10)
        .map(|i| {
            let a = i as Real * 0.628;
            Vector2::new(6.0 * a.cos(), 6.0 * a.sin() + 5.0)
        })
        .collect();
    for kind in FilterKind::ALL {
        let (scale, tolerance) = match kind {
            FilterKind::Ukf => (1e-6, 1e-8),
            _ => (1.0, 1e-9),
        };
        for update_mode in [UpdateMode::Sequential, UpdateMode::Batch] {
            let mut config = FilterConfig::new(MotionNoise::VelocityAlpha(
                [0.01, 0.002, 0.002, 0.01, 0.001, 0.001].map(|a| a * scale),
            ));
            config.update_mode = update_mode;
            let p = Matrix3::from_diagonal(&Vector3::new(1e-4, 1e-4, 1e-5)) * scale;
            let mut f = build_filter(kind, Vector3::zeros(), p, config).unwrap();
            let mut truth = Vector3::zeros();
            for step in 0..300 {
                let (v, omega, dt) = (1.0, 0.2, 0.1);
                let start = truth;
                truth = models::velocity_motion(&truth, v, omega, 0.0, dt).pose;
                if f.needs_truth() {
                    f.supply_truth(TruthHint {
                        pose: start,
                        pose_after: Some(truth),
                        landmarks: HashMap::new(),
                    })
                    .unwrap();
                }
                f.predict(&Control::Velocity { v, omega, dt }).unwrap();
                let obs: Vec<Observation> = landmarks
                    .iter()
                    .enumerate()
                    .filter(|(_, m)| (*m - truth.xy()).norm() < 5.0)
                    .map(|(i, m)| {
                        let z = if (i + step) % 3 == 0 {
                            let z = models::cartesian(&truth, m).z;
                            Measurement::Cartesian { x: z.x, y: z.y }
                        } else {
                            let z = models::range_bearing(&truth, m).z;
                            Measurement::RangeBearing {
                                range: z.x,
                                bearing: z.y,
                            }
                        };
                        Observation {
                            id: Some(i as u64 + 1),
                            z,
                            noise: (Matrix2::new(0.01, 0.0, 0.0, 0.001) * scale).into(),
                        }
                    })
                    .collect();
                if f.needs_truth() {
                    f.supply_truth(TruthHint {
                        pose: truth,
                        pose_after: None,
                        landmarks: (0..landmarks.len())
                            .map(|i| (i as u64 + 1, landmarks[i]))
                            .collect(),
                    })
                    .unwrap();
                }
                f.update(&obs).unwrap();
            }
            assert_eq!(
                f.landmark_ids().len(),
                landmarks.len(),
                "{kind}: all mapped"
            );
            for (i, m) in landmarks.iter().enumerate() {
                let (est, _) = f.landmark(i as u64 + 1).unwrap();
                assert!(
                    (est - m).amax() < tolerance,
                    "{kind} {update_mode:?}: landmark {}: {est} vs {m}",
                    i + 1
                );
            }
            let d = f.pose() - truth;
            assert!(
                d.xy().amax() < tolerance && wrap_angle(d.z).abs() < tolerance,
                "{kind}: {d}"
            );
        }
    }
}

/// The information the filter holds along the unobservable directions `N_k` (global translation and rotation
/// of the whole state, built at the propagated pose and each landmark's recorded point): `N_k^T Sigma_k^-1 N_k`.
pub(crate) fn information_along_n(
    f: &dyn SlamFilter,
    robot: &Vector2<Real>,
    point: impl Fn(u64) -> Vector2<Real>,
) -> Matrix3<Real> {
    let n = f.mean().len();
    let mut nmat = ekfslam_ekf::DMatrix::zeros(n, 3);
    let mut rows = |row: usize, p: &Vector2<Real>| {
        nmat[(row, 0)] = 1.0;
        nmat[(row + 1, 1)] = 1.0;
        nmat[(row, 2)] = -p.y;
        nmat[(row + 1, 2)] = p.x;
    };
    rows(0, robot);
    for (slot, &id) in f.landmark_ids().iter().enumerate() {
        rows(3 + 2 * slot, &point(id));
    }
    nmat[(2, 2)] = 1.0;
    let info = f.cov().clone().try_inverse().expect("Sigma invertible");
    let m = nmat.transpose() * info * &nmat;
    Matrix3::from_fn(|i, j| m[(i, j)])
}

/// The point of FEJ and OC (Huang et al. 2010): the only information about the global frame is the prior's.
/// With `N_k` the unobservable directions at step `k`, a correction with its landmark initialisations adds
/// exactly none along `N_k` (`H N = 0`, new rows `Gr N_r`), a prediction adds none (`G N_k = N_{k+1}`) and its
/// noise can only remove some. So `N^T Sigma^-1 N` is the same before and after every update, never grows in a
/// prediction, and with no motion noise stays `N_0^T Sigma_0^-1 N_0 = Sigma_0^-1` (start at the origin). The
/// standard EKF gains spurious information along `N`.
#[test]
fn fej_and_oc_gain_no_information_along_the_unobservable_directions() {
    for (control, motion_noise, noise_free) in [
        (
            ControlKind::Velocity,
            MotionNoise::Additive(Matrix3::zeros()),
            true,
        ),
        (
            ControlKind::Velocity,
            alpha_config(ControlKind::Velocity).motion_noise,
            false,
        ),
        // the car: its G = [I J dp; 0 1] across the laser's displacement (models::ackermann_motion)
        (
            ControlKind::Car,
            MotionNoise::Additive(Matrix3::zeros()),
            true,
        ),
        (
            ControlKind::Car,
            alpha_config(ControlKind::Car).motion_noise,
            false,
        ),
    ] {
        for update_mode in [UpdateMode::Sequential, UpdateMode::Batch] {
            let mut config = FilterConfig::new(motion_noise);
            config.update_mode = update_mode;
            let prior_info = p0().try_inverse().unwrap();
            let mut run = RandomRun::new(77, 10, MeasurementKind::Mixed, control);
            let mut fej = FejEkf::new(Vector3::zeros(), p0(), config).unwrap();
            let mut oc = OcEkf::new(Vector3::zeros(), p0(), config).unwrap();
            let mut ekf = EkfSlam::new(Vector3::zeros(), p0(), config).unwrap();
            let fej_info = |f: &FejEkf| {
                information_along_n(f, &f.propagated_pose().xy(), |id| {
                    f.first_estimate(id).unwrap()
                })
            };
            let oc_info = |f: &OcEkf| {
                information_along_n(f, &f.propagated_pose().xy(), |id| {
                    f.nullspace_point(id).unwrap()
                })
            };
            let (mut last_fej, mut last_oc) = (prior_info, prior_info);
            let mut ekf_growth: Real = 0.0;
            for t in 0..120 {
                let u = run.control();
                fej.predict(&u).unwrap();
                oc.predict(&u).unwrap();
                ekf.predict(&u).unwrap();
                let (fej_predicted, oc_predicted) = (fej_info(&fej), oc_info(&oc));
                let obs = run.observe();
                SlamFilter::update(&mut fej, &obs).unwrap();
                SlamFilter::update(&mut oc, &obs).unwrap();
                ekf.update(&obs).unwrap();
                let what = format!("{control:?} {motion_noise:?} {update_mode:?} step {t}");
                let scale = prior_info.amax();
                for (name, last, predicted, updated) in [
                    ("fej", last_fej, fej_predicted, fej_info(&fej)),
                    ("oc", last_oc, oc_predicted, oc_info(&oc)),
                ] {
                    let by_update = (updated - predicted).amax() / scale;
                    assert!(
                        by_update < 1e-7,
                        "{what}: {name} update changed it by {by_update:e}"
                    );
                    let by_prediction =
                        (predicted - last).symmetric_eigen().eigenvalues.max() / scale;
                    assert!(
                        by_prediction < 1e-7,
                        "{what}: {name} prediction added {by_prediction:e}"
                    );
                    if noise_free {
                        let from_prior = (updated - prior_info).amax() / scale;
                        assert!(
                            from_prior < 1e-7,
                            "{what}: {name} moved {from_prior:e} from the prior"
                        );
                    }
                }
                (last_fej, last_oc) = (fej_info(&fej), oc_info(&oc));
                // the standard EKF at its current estimates
                let e =
                    information_along_n(&ekf, &ekf.pose().xy(), |id| ekf.landmark(id).unwrap().0);
                let gained = (e - prior_info).symmetric_eigen().eigenvalues.max();
                ekf_growth = ekf_growth.max(gained / prior_info.amax());
            }
            assert!(SlamFilter::landmark_ids(&oc).len() >= 5);
            if noise_free {
                assert!(
                    ekf_growth > 0.1,
                    "{update_mode:?}: the EKF should gain spurious information ({ekf_growth:e})"
                );
            }
        }
    }
}

/// The robot rows `[I2 J p; 0 1]` of the unobservable directions `N` at robot position `p`, `J = [0 -1; 1 0]`.
pub(crate) fn robot_directions(p: &Vector2<Real>) -> Matrix3<Real> {
    Matrix3::new(1.0, 0.0, -p.y, 0.0, 1.0, p.x, 0.0, 0.0, 1.0)
}

/// The robot block `G` of a prediction, read from what it does to the robot-map cross-covariance
/// (`Sigma_rm <- G Sigma_rm`), by least squares; `before`'s cross-covariance must have rank 3, so that it
/// determines `G` (asserted, with the condition the tolerances below allow).
pub(crate) fn motion_jacobian_of(before: &DMatrix<Real>, after: &DMatrix<Real>) -> Matrix3<Real> {
    let n = before.nrows();
    let s0 = before.view((0, 3), (3, n - 3)).into_owned();
    let s1 = after.view((0, 3), (3, n - 3)).into_owned();
    let sv = s0.singular_values();
    assert!(
        sv.min() > 1e-5 * sv.max(),
        "the cross-covariance does not determine G: singular values {sv}"
    );
    // G S0 = S1, i.e. S0^T G^T = S1^T
    let g_t = (s0.transpose().svd(true, true))
        .solve(&s1.transpose(), 0.0)
        .expect("an SVD with its vectors");
    Matrix3::from_fn(|i, j| g_t[(j, i)])
}

/// The ideal EKF of Huang et al. (2010) takes every Jacobian at the true states; for a prediction that means
/// across the TRUE displacement `p_{k+1} - p_k`. With noisy odometry, the displacement of the model evaluated
/// at the true start pose with the odometry READING differs from it by the noise, and so would `G`. Here the
/// true poses and the readings are drawn in the test (a seeded loop around a ring of landmarks, the truth
/// moving by the reading plus noise), and for the ideal filter:
///
/// - `G N_k = N_{k+1}` on the robot rows, with `N` at the true positions, to `1e-10` of `|N|` (`G` read from
///   the cross-covariance, whose conditioning the helper bounds; the landmark rows of `N` do not move);
/// - the information along the true `N`, `N^T Sigma^-1 N`, is unchanged by every update (`H` at the truth:
///   `H N = 0`; new rows `Gr N_r`), never grows in a prediction, and with no motion noise assumed stays the
///   prior's over the whole run: the filter gains no information about the global frame. Rounding: `1e-9` of
///   the prior information (the inverse of Sigma loses digits as the map grows; here they stay below 1e-11).
///
/// With `G` at the true start pose and the reading instead, both fail from the first steps (`G N_k - N_{k+1}`
/// is a few percent of `|N|`; the first prediction adds about 1e-3 of the prior information).
#[test]
fn the_ideal_filter_gains_no_information_along_the_true_unobservable_directions() {
    use rand::{RngExt, SeedableRng};
    use rand_distr::{Distribution, Normal};

    let landmarks: Vec<Vector2<Real>> = (0..8)
        .map(|i| {
            let a = i as Real * std::f64::consts::TAU / 8.0 + 0.3;
            Vector2::new(5.0 * a.cos(), 5.0 * a.sin())
        })
        .collect();
    let q = Matrix2::new(0.05 * 0.05, 0.0, 0.0, 0.02 * 0.02);
    for (motion_noise, noise_free) in [
        (MotionNoise::Additive(Matrix3::zeros()), true),
        (alpha_config(ControlKind::Odometry).motion_noise, false),
    ] {
        for update_mode in [UpdateMode::Sequential, UpdateMode::Batch] {
            let mut config = FilterConfig::new(motion_noise);
            config.update_mode = update_mode;
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2010);
            let unit = Normal::new(0.0, 1.0).unwrap();
            let mut f = IdealEkf::new(Vector3::zeros(), p0(), config).unwrap();
            let prior_info = p0().try_inverse().unwrap();
            let scale = prior_info.amax();
            let info = |f: &IdealEkf, robot: &Vector2<Real>| {
                information_along_n(f, robot, |id| landmarks[id as usize - 1])
            };
            let (mut truth, mut last, mut g_checked) = (Vector3::zeros(), prior_info, 0);
            for k in 0..150 {
                // the odometry reading, and the true motion: the reading plus noise
                let (rot1, trans, rot2) = (
                    rng.random_range(0.0..0.15),
                    rng.random_range(0.2..0.4),
                    rng.random_range(0.0..0.1),
                );
                let start = truth;
                truth = models::odometry_motion(
                    &start,
                    rot1 + 0.03 * unit.sample(&mut rng),
                    trans + 0.05 * unit.sample(&mut rng),
                    rot2 + 0.03 * unit.sample(&mut rng),
                )
                .pose;
                let before = f.cov().clone();
                f.supply_truth(TruthHint {
                    pose: start,
                    pose_after: Some(truth),
                    landmarks: HashMap::new(),
                })
                .unwrap();
                f.predict(&Control::Odometry { rot1, trans, rot2 }).unwrap();
                let what = format!("{motion_noise:?} {update_mode:?} step {k}");
                if f.landmark_ids().len() >= 3 {
                    let g = motion_jacobian_of(&before, f.cov());
                    let (n_k, n_next) =
                        (robot_directions(&start.xy()), robot_directions(&truth.xy()));
                    let err = (g * n_k - n_next).amax() / n_next.amax();
                    assert!(err < 1e-10, "{what}: G N_k - N_k+1 is {err:e} of |N|");
                    g_checked += 1;
                }
                let predicted = info(&f, &truth.xy());
                let obs: Vec<Observation> = (landmarks.iter().enumerate())
                    .filter(|(_, m)| (*m - truth.xy()).norm() < 7.0)
                    .map(|(i, m)| {
                        let z = models::range_bearing(&truth, m).z;
                        Observation {
                            id: Some(i as u64 + 1),
                            z: Measurement::RangeBearing {
                                range: z.x + 0.05 * unit.sample(&mut rng),
                                bearing: z.y + 0.02 * unit.sample(&mut rng),
                            },
                            noise: q.into(),
                        }
                    })
                    .collect();
                f.supply_truth(TruthHint {
                    pose: truth,
                    pose_after: None,
                    landmarks: (obs.iter().filter_map(|o| o.id))
                        .map(|id| (id, landmarks[id as usize - 1]))
                        .collect(),
                })
                .unwrap();
                SlamFilter::update(&mut f, &obs).unwrap();
                let updated = info(&f, &truth.xy());
                let by_update = (updated - predicted).amax() / scale;
                assert!(
                    by_update < 1e-9,
                    "{what}: the update changed it by {by_update:e}"
                );
                let by_prediction = (predicted - last).symmetric_eigen().eigenvalues.max() / scale;
                assert!(
                    by_prediction < 1e-9,
                    "{what}: the prediction added {by_prediction:e}"
                );
                if noise_free {
                    let from_prior = (updated - prior_info).amax() / scale;
                    assert!(
                        from_prior < 1e-9,
                        "{what}: moved {from_prior:e} from the prior"
                    );
                }
                last = updated;
            }
            assert!(g_checked > 100, "G checked at {g_checked} steps only");
            assert_eq!(SlamFilter::landmark_ids(&f).len(), landmarks.len());
        }
    }
}

/// Bad input to any variant is an error value, never a panic, and leaves the filter as it was.
#[test]
fn every_variant_reports_bad_input_as_an_error() {
    let good = Observation {
        id: Some(1),
        z: Measurement::RangeBearing {
            range: 2.0,
            bearing: 0.3,
        },
        noise: Matrix2::new(0.01, 0.0, 0.0, 0.001).into(),
    };
    let nan_z = Observation {
        z: Measurement::RangeBearing {
            range: Real::NAN,
            bearing: 0.1,
        },
        id: Some(2),
        ..good
    };
    let bad_q = Observation {
        id: Some(3),
        noise: Matrix2::new(-0.01, 0.0, 0.0, 0.001).into(),
        ..good
    };
    let bad_controls = [
        Control::Velocity {
            v: Real::NAN,
            omega: 0.0,
            dt: 0.1,
        },
        Control::Velocity {
            v: 1.0,
            omega: 0.0,
            dt: -0.1,
        },
        Control::Odometry {
            rot1: 0.0,
            trans: 1.0,
            rot2: 0.0,
        }, // does not fit the velocity noise
    ];
    for kind in FilterKind::ALL {
        let mut f = build_filter(
            kind,
            Vector3::zeros(),
            p0(),
            alpha_config(ControlKind::Velocity),
        )
        .unwrap();
        let truth = |f: &mut Box<dyn SlamFilter>| {
            if f.needs_truth() {
                f.supply_truth(TruthHint {
                    pose: Vector3::zeros(),
                    pose_after: Some(Vector3::zeros()),
                    landmarks: [(1, Vector2::new(1.9, 0.6))].into_iter().collect(),
                })
                .unwrap();
            }
        };
        truth(&mut f);
        f.update(&[good]).unwrap();
        let (mean, cov) = (f.mean().clone(), f.cov().clone());
        for u in &bad_controls {
            truth(&mut f);
            assert!(f.predict(u).is_err(), "{kind}: {u:?} accepted");
        }
        for o in [nan_z, bad_q] {
            truth(&mut f);
            assert!(f.update(&[good, o]).is_err(), "{kind}: {o:?} accepted");
        }
        assert_eq!(f.mean(), &mean, "{kind}: state changed by refused input");
        assert_eq!(f.cov(), &cov, "{kind}");
        assert_eq!(f.step(), 0, "{kind}");
    }
}
