//! Properties that hold for every run (proptest over seeds and configurations; tolerances relative to |Sigma|).

use ekfslam_ekf::{
    Control, CovarianceUpdate, DMatrix, EkfSlam, FilterConfig, LandmarkInit, Matrix3, MotionNoise,
    Real, UpdateMode, Vector3, models,
};
use proptest::prelude::*;

use crate::util::{ControlKind, MeasurementKind, RandomRun, min_eigenvalue, proptest_cases};

fn config_strategy() -> impl Strategy<Value = (FilterConfig, ControlKind, MeasurementKind)> {
    (
        prop_oneof![Just(UpdateMode::Sequential), Just(UpdateMode::Batch)],
        prop_oneof![
            Just(CovarianceUpdate::Standard),
            Just(CovarianceUpdate::Joseph)
        ],
        prop_oneof![
            Just(LandmarkInit::CrossCovariance),
            Just(LandmarkInit::Prior { variance: 100.0 })
        ],
        prop_oneof![
            Just(ControlKind::Velocity),
            Just(ControlKind::Odometry),
            Just(ControlKind::Car)
        ],
        prop_oneof![
            Just(MeasurementKind::RangeBearing),
            Just(MeasurementKind::Cartesian),
            Just(MeasurementKind::Mixed)
        ],
    )
        .prop_map(
            |(update_mode, covariance_update, landmark_init, control, measurement)| {
                let motion_noise = match control {
                    ControlKind::Velocity => {
                        MotionNoise::VelocityAlpha([0.02, 0.005, 0.005, 0.02, 0.002, 0.002])
                    }
                    ControlKind::Odometry => MotionNoise::OdometryAlpha([0.05, 0.005, 0.05, 0.005]),
                    ControlKind::Car => crate::util::TEST_CAR_NOISE,
                };
                let config = FilterConfig {
                    motion_noise,
                    update_mode,
                    covariance_update,
                    landmark_init,
                    ..FilterConfig::new(motion_noise)
                };
                (config, control, measurement)
            },
        )
}

fn filter_for(config: FilterConfig) -> EkfSlam {
    EkfSlam::new(
        Vector3::zeros(),
        Matrix3::from_diagonal(&Vector3::new(0.02, 0.02, 0.005)),
        config,
    )
    .expect("config")
}

fn landmark_block(cov: &DMatrix<Real>, slot: usize) -> DMatrix<Real> {
    cov.view((3 + 2 * slot, 3 + 2 * slot), (2, 2)).into_owned()
}

/// `G` of the control at the pose, as the filter uses it.
fn motion_jacobian(u: &Control, pose: &Vector3<Real>) -> Matrix3<Real> {
    match *u {
        Control::Velocity { v, omega, dt } => {
            models::velocity_motion(pose, v, omega, 0.0, dt).dg_dpose
        }
        Control::Odometry { rot1, trans, rot2 } => {
            models::odometry_motion(pose, rot1, trans, rot2).dg_dpose
        }
        Control::Ackermann {
            speed,
            steering,
            dt,
            car,
        } => models::ackermann_motion(pose, speed, steering, dt, &car).dg_dpose,
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(proptest_cases(48)))]

    #[test]
    fn covariance_stays_symmetric_psd_and_updates_never_increase_variances(
        seed in 0u64..1_000_000,
        (config, control, measurement) in config_strategy(),
    ) {
        let mut run = RandomRun::new(seed, 12, measurement, control);
        let mut filter = filter_for(config);
        for _ in 0..60 {
            let u = run.control();
            let before = filter.clone();
            filter.predict(&u).expect("predict");

            // prediction: the landmark block is untouched, Sigma_rr' - G Sigma_rr G^T is PSD
            let n = before.mean().len();
            let (old, new) = (before.cov(), filter.cov());
            prop_assert!(old.view((3, 3), (n - 3, n - 3)) == new.view((3, 3), (n - 3, n - 3)));
            let g = motion_jacobian(&u, &before.pose());
            let added = filter.pose_cov() - g * before.pose_cov() * g.transpose();
            let added = DMatrix::from_column_slice(3, 3, added.as_slice());
            prop_assert!(min_eigenvalue(&added) >= -1e-12 * new.amax(), "{added}");

            let predicted = filter.clone();
            filter.update(&run.observe()).expect("update");
            let cov = filter.cov();
            let scale = cov.amax();
            prop_assert!(cov == &cov.transpose(), "not exactly symmetric");
            prop_assert!(min_eigenvalue(cov) >= -1e-10 * scale, "not PSD: {}", min_eigenvalue(cov));
            // every variance of the predicted state: never larger after the update
            for i in 0..n {
                let (a, b) = (predicted.cov()[(i, i)], cov[(i, i)]);
                prop_assert!(b <= a + 1e-12 * scale, "variance {i} grew: {a} -> {b}");
            }
        }
    }

    #[test]
    fn a_landmark_covariance_never_increases_over_a_run(
        seed in 0u64..1_000_000,
        (config, control, measurement) in config_strategy(),
    ) {
        let mut run = RandomRun::new(seed, 10, measurement, control);
        let mut filter = filter_for(config);
        for _ in 0..60 {
            let before = filter.cov().clone();
            let u = run.control();
            filter.predict(&u).expect("predict");
            filter.update(&run.observe()).expect("update");
            let scale = filter.cov().amax();
            for slot in 0..(before.nrows() - 3) / 2 {
                let shrink = landmark_block(&before, slot) - landmark_block(filter.cov(), slot);
                prop_assert!(min_eigenvalue(&shrink) >= -1e-10 * scale, "landmark slot {slot} grew: {shrink}");
            }
        }
    }
}
