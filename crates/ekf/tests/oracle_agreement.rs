//! The efficient filter against the naive dense textbook oracle over random runs with landmarks appearing over
//! time: mean and covariance agree to 1e-9 relative, in every combination of update mode, covariance form,
//! landmark initialisation, motion model and measurement model; NIS values agree too.

use ekfslam_ekf::oracle::DenseEkfSlam;
use ekfslam_ekf::{
    CovarianceUpdate, FilterConfig, FilterKind, LandmarkInit, Matrix3, MotionNoise, Outcome,
    TruthHint, UpdateMode, Vector3, build_filter, wrap_angle,
};

use crate::util::{ControlKind, MeasurementKind, RandomRun, assert_close};

const STEPS: usize = 200;
const LANDMARKS: usize = 12;

fn motion_noise(control: ControlKind, additive: bool) -> MotionNoise {
    match (control, additive) {
        (_, true) => MotionNoise::Additive(Matrix3::new(
            0.01, 0.002, 0.0, 0.002, 0.02, 0.001, 0.0, 0.001, 0.004,
        )),
        (ControlKind::Velocity, false) => {
            MotionNoise::VelocityAlpha([0.01, 0.002, 0.002, 0.01, 0.001, 0.001])
        }
        (ControlKind::Odometry, false) => MotionNoise::OdometryAlpha([0.02, 0.002, 0.02, 0.002]),
        (ControlKind::Car, false) => crate::util::TEST_CAR_NOISE,
    }
}

/// Runs filter and oracle side by side; `ideal` runs the ideal reference, both given the truth for their
/// Jacobians.
fn agree(config: FilterConfig, run: &mut RandomRun, ideal: bool) {
    agree_for(config, run, ideal, STEPS, LANDMARKS / 2);
}

/// [`agree`] over `steps` steps, expecting at least `expected_landmarks` to be mapped.
fn agree_for(
    config: FilterConfig,
    run: &mut RandomRun,
    ideal: bool,
    steps: usize,
    expected_landmarks: usize,
) {
    let p0 = Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.001));
    let kind = if ideal {
        FilterKind::Ideal
    } else {
        FilterKind::Standard
    };
    let mut filter = build_filter(kind, Vector3::zeros(), p0, config).expect("valid config");
    let mut oracle = DenseEkfSlam::new(Vector3::zeros(), p0, config);
    let mut max_landmarks = 0;
    for t in 0..steps {
        let start = run.true_pose;
        let u = run.control();
        let end = run.true_pose;
        if ideal {
            filter
                .supply_truth(TruthHint {
                    pose: start,
                    pose_after: Some(end),
                    ..TruthHint::default()
                })
                .expect("finite truth");
        }
        filter.predict(&u).expect("predict");
        oracle
            .predict(&u, ideal.then_some((start, end)))
            .expect("oracle predict");
        let obs = run.observe();
        let truth = |id| run.true_landmark(id);
        if ideal {
            let landmarks = (obs.iter().filter_map(|o| o.id))
                .filter_map(|id| Some((id, truth(id)?)))
                .collect();
            filter
                .supply_truth(TruthHint {
                    pose: run.true_pose,
                    pose_after: None,
                    landmarks,
                })
                .expect("finite truth");
        }
        let report = filter.update(&obs).expect("update");
        let oracle_truth = ideal.then_some((run.true_pose, &truth as &dyn Fn(u64) -> _));
        let oracle_nis = oracle.update(&obs, oracle_truth).expect("oracle update");
        let what = format!("{config:?} ideal={ideal} step {t}");
        assert_eq!(filter.landmark_ids(), &oracle.ids[..], "{what}: slots");
        let scale = oracle.cov.amax();
        assert_close(
            filter.cov(),
            &oracle.cov,
            1e-9,
            scale,
            &format!("{what}: covariance"),
        );
        // Entry by entry too, each against √(Σii Σjj), so small variances (the heading's) are held to the same
        // relative standard as large ones; a floor of 1e-12·‖Σ‖ absorbs the rounding of the large terms.
        let n = oracle.cov.nrows();
        for i in 0..n {
            for j in 0..n {
                let own = (oracle.cov[(i, i)] * oracle.cov[(j, j)]).abs().sqrt();
                let err = (filter.cov()[(i, j)] - oracle.cov[(i, j)]).abs();
                assert!(
                    err <= 1e-8 * own + 1e-12 * scale,
                    "{what}: covariance ({i}, {j}) differs by {err:e} (own scale {own:e})"
                );
            }
        }
        let mut dmean = filter.mean() - &oracle.mean;
        dmean[2] = wrap_angle(dmean[2]);
        let mean_scale = oracle.mean.amax().max(1.0);
        assert!(
            dmean.amax() <= 1e-9 * mean_scale,
            "{what}: mean differs by {:e}",
            dmean.amax()
        );
        for (r, nis) in report.observations.iter().zip(&oracle_nis) {
            assert_eq!(
                r.nis.is_some(),
                nis.is_some(),
                "{what}: which observations have a NIS"
            );
            if let (Some(a), Some(b)) = (r.nis, nis) {
                assert!((a - b).abs() <= 1e-7 * b.max(1.0), "{what}: NIS {a} vs {b}");
            }
            if r.outcome == Outcome::Updated {
                assert!(r.innovation.is_some() && r.innovation_cov.is_some());
            }
        }
        let exact_symmetry = filter.cov() == &filter.cov().transpose();
        assert!(exact_symmetry, "{what}: covariance not exactly symmetric");
        max_landmarks = max_landmarks.max(filter.landmark_ids().len());
    }
    assert!(
        max_landmarks >= expected_landmarks,
        "the run should map many landmarks, mapped {max_landmarks}"
    );
}

fn configs() -> Vec<FilterConfig> {
    let mut out = Vec::new();
    for update_mode in [UpdateMode::Sequential, UpdateMode::Batch] {
        for covariance_update in [CovarianceUpdate::Standard, CovarianceUpdate::Joseph] {
            for landmark_init in [
                LandmarkInit::CrossCovariance,
                LandmarkInit::Prior { variance: 1000.0 },
            ] {
                let mut config = FilterConfig::new(MotionNoise::Additive(Matrix3::zeros()));
                config.update_mode = update_mode;
                config.covariance_update = covariance_update;
                config.landmark_init = landmark_init;
                out.push(config);
            }
        }
    }
    out
}

fn check_all(measurement: MeasurementKind, ideal: bool) {
    let mut seed = 100;
    for base in configs() {
        for (control, additive) in [
            (ControlKind::Velocity, false),
            (ControlKind::Odometry, false),
            (ControlKind::Odometry, true),
            (ControlKind::Car, false),
        ] {
            {
                seed += 1;
                let config = FilterConfig {
                    motion_noise: motion_noise(control, additive),
                    ..base
                };
                let mut run = RandomRun::new(seed, LANDMARKS, measurement, control);
                agree(config, &mut run, ideal);
            }
        }
    }
}

#[test]
fn agrees_with_the_dense_oracle_range_bearing() {
    check_all(MeasurementKind::RangeBearing, false);
}

#[test]
fn agrees_with_the_dense_oracle_cartesian() {
    check_all(MeasurementKind::Cartesian, false);
}

#[test]
fn agrees_with_the_dense_oracle_mixed_measurements() {
    check_all(MeasurementKind::Mixed, false);
}

#[test]
fn ideal_linearisation_agrees_with_the_dense_oracle() {
    check_all(MeasurementKind::Mixed, true);
}

/// A larger state (at least 40 of 90 landmarks mapped: n >= 83) with many observations a step, so that a
/// step's correction carries many terms: batch and sequential steps, both covariance forms, agree with the
/// oracle relative to the size of Sigma. (That the strip-wise pass equals the plain one bit for bit across
/// strips is `correction::tests`.)
#[test]
fn batch_and_sequential_steps_with_many_terms_agree_with_the_dense_oracle() {
    let mut seed = 900;
    for mode in [UpdateMode::Sequential, UpdateMode::Batch] {
        for form in [CovarianceUpdate::Standard, CovarianceUpdate::Joseph] {
            seed += 1;
            let mut config = FilterConfig::new(motion_noise(ControlKind::Velocity, false));
            config.update_mode = mode;
            config.covariance_update = form;
            let mut run = RandomRun::new(
                seed,
                90,
                MeasurementKind::RangeBearing,
                ControlKind::Velocity,
            );
            agree_for(config, &mut run, false, 40, 40);
        }
    }
}
