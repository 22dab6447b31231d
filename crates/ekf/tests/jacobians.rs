//! Every model Jacobian against central finite differences, at random points and at the edges: heading near
//! +-pi, turn rate near zero (and around the series switch), landmarks behind the robot, tiny range.

use std::f64::consts::PI;

use ekfslam_ekf::models::{self, LandmarkFromMeasurement, MeasurementPrediction, MotionPrediction};
use ekfslam_ekf::{Matrix2, Real, Vector2, Vector3, wrap_angle};
use nalgebra::{SMatrix, SVector};
use rand::RngExt;

use crate::util::{check_jacobian, random_pose, rng};

fn assert_ok(result: Result<(), String>, what: &str) {
    if let Err(e) = result {
        panic!("{what}: {e}");
    }
}

fn join(pose: &Vector3<Real>, other: &Vector2<Real>) -> SVector<Real, 5> {
    SVector::<Real, 5>::new(pose.x, pose.y, pose.z, other.x, other.y)
}

/// Checks both Jacobians of a motion model: w.r.t. the pose and w.r.t. the three control components.
fn check_motion(
    model: impl Fn(&Vector3<Real>, &Vector3<Real>) -> MotionPrediction,
    pose: Vector3<Real>,
    u: Vector3<Real>,
) {
    let at = model(&pose, &u);
    assert_ok(
        check_jacobian(|p| model(p, &u).pose, &pose, &at.dg_dpose, 1.0, &[2]),
        "dg/dpose",
    );
    assert_ok(
        check_jacobian(|u| model(&pose, u).pose, &u, &at.dg_du, 1.0, &[2]),
        "dg/du",
    );
}

fn check_measurement(
    model: impl Fn(&Vector3<Real>, &Vector2<Real>) -> MeasurementPrediction,
    pose: Vector3<Real>,
    landmark: Vector2<Real>,
    scale: Real,
    angles: &[usize],
) {
    let at = model(&pose, &landmark);
    let x = join(&pose, &landmark);
    let f =
        |x: &SVector<Real, 5>| model(&Vector3::new(x[0], x[1], x[2]), &Vector2::new(x[3], x[4])).z;
    let mut analytic = SMatrix::<Real, 2, 5>::zeros();
    analytic.fixed_columns_mut::<3>(0).copy_from(&at.dz_dpose);
    analytic
        .fixed_columns_mut::<2>(3)
        .copy_from(&at.dz_dlandmark);
    assert_ok(
        check_jacobian(f, &x, &analytic, scale, angles),
        "dh/d(pose, m)",
    );
}

fn check_inverse(
    model: impl Fn(&Vector3<Real>, &Vector2<Real>) -> LandmarkFromMeasurement,
    pose: Vector3<Real>,
    z: Vector2<Real>,
    scale: Real,
) {
    let at = model(&pose, &z);
    let x = join(&pose, &z);
    let f = |x: &SVector<Real, 5>| {
        model(&Vector3::new(x[0], x[1], x[2]), &Vector2::new(x[3], x[4])).landmark
    };
    let mut analytic = SMatrix::<Real, 2, 5>::zeros();
    analytic.fixed_columns_mut::<3>(0).copy_from(&at.dm_dpose);
    analytic.fixed_columns_mut::<2>(3).copy_from(&at.dm_dz);
    assert_ok(
        check_jacobian(f, &x, &analytic, scale, &[]),
        "dm/d(pose, z)",
    );
}

fn velocity(dt: Real) -> impl Fn(&Vector3<Real>, &Vector3<Real>) -> MotionPrediction {
    move |p, u| models::velocity_motion(p, u.x, u.y, u.z, dt)
}

fn odometry(p: &Vector3<Real>, u: &Vector3<Real>) -> MotionPrediction {
    models::odometry_motion(p, u.x, u.y, u.z)
}

fn range_bearing_inverse(p: &Vector3<Real>, z: &Vector2<Real>) -> LandmarkFromMeasurement {
    models::range_bearing_inverse(p, z.x, z.y)
}

#[test]
fn the_checker_catches_a_wrong_jacobian() {
    let pose = Vector3::new(1.0, -2.0, 0.3);
    let m = Vector2::new(4.0, 1.0);
    let at = models::range_bearing(&pose, &m);
    let f = |x: &Vector2<Real>| models::range_bearing(&pose, x).z;
    assert!(check_jacobian(f, &m, &at.dz_dlandmark, 1.0, &[1]).is_ok());
    let mut wrong = at.dz_dlandmark;
    wrong[(1, 0)] *= 1.0 + 1e-4;
    assert!(check_jacobian(f, &m, &wrong, 1.0, &[1]).is_err());
    let transposed: Matrix2<Real> = at.dz_dlandmark.transpose();
    assert!(check_jacobian(f, &m, &transposed, 1.0, &[1]).is_err());
}

#[test]
fn velocity_motion_jacobians_at_random_points() {
    let mut rng = rng(1);
    for _ in 0..300 {
        let pose = random_pose(&mut rng);
        let u = Vector3::new(
            rng.random_range(-2.0..2.0),
            rng.random_range(-2.0..2.0),
            rng.random_range(-0.2..0.2),
        );
        check_motion(velocity(rng.random_range(0.01..1.0)), pose, u);
    }
}

#[test]
fn velocity_motion_jacobians_near_zero_turn_rate_and_at_the_series_switch() {
    let dt = 0.5;
    // half_phi = omega dt / 2 crosses the series threshold 0.05 at omega = 0.2
    for omega in [
        0.0, 1e-12, -1e-9, 1e-6, 1e-3, 0.1999999, 0.2, 0.2000001, -0.2, 0.3,
    ] {
        for theta in [0.0, 1.0, PI - 1e-9, -PI + 1e-9] {
            check_motion(
                velocity(dt),
                Vector3::new(0.5, -1.0, theta),
                Vector3::new(1.3, omega, 0.0),
            );
        }
    }
}

#[test]
fn velocity_motion_straight_limit_is_the_line() {
    let pose = Vector3::new(1.0, 2.0, 0.4);
    for omega in [0.0, 1e-10] {
        let p = models::velocity_motion(&pose, 2.0, omega, 0.0, 0.5).pose;
        let line = Vector3::new(1.0 + 0.4_f64.cos(), 2.0 + 0.4_f64.sin(), 0.4);
        assert!((p - line).amax() < 1e-9, "{p} vs {line}");
    }
    // and on both sides of the series switch it matches the exact arc
    for omega in [0.19, 0.21, 1.0] {
        let p = models::velocity_motion(&pose, 2.0, omega, 0.0, 0.5).pose;
        let r = 2.0 / omega;
        let arc = Vector3::new(
            1.0 - r * 0.4_f64.sin() + r * (0.4 + omega * 0.5).sin(),
            2.0 + r * 0.4_f64.cos() - r * (0.4 + omega * 0.5).cos(),
            0.4 + omega * 0.5,
        );
        assert!((p - arc).amax() < 1e-12 * r, "omega {omega}: {p} vs {arc}");
    }
}

#[test]
fn odometry_motion_jacobians() {
    let mut rng = rng(2);
    for _ in 0..300 {
        let pose = random_pose(&mut rng);
        let u = Vector3::new(
            rng.random_range(-PI..PI),
            rng.random_range(-3.0..3.0),
            rng.random_range(-PI..PI),
        );
        check_motion(odometry, pose, u);
    }
    for theta in [PI - 1e-9, -PI + 1e-9] {
        check_motion(
            odometry,
            Vector3::new(0.0, 0.0, theta),
            Vector3::new(0.1, 1.0, -0.1),
        );
        check_motion(
            odometry,
            Vector3::new(0.0, 0.0, theta),
            Vector3::new(0.0, 0.0, 0.0),
        );
    }
}

#[test]
fn range_bearing_jacobians() {
    let mut rng = rng(3);
    for _ in 0..300 {
        let pose = random_pose(&mut rng);
        let m = Vector2::new(rng.random_range(-10.0..10.0), rng.random_range(-10.0..10.0));
        let scale = (m - pose.xy()).norm().min(1.0);
        check_measurement(models::range_bearing, pose, m, scale, &[1]);
    }
}

#[test]
fn range_bearing_jacobians_at_the_edges() {
    for theta in [PI - 1e-9, -PI + 1e-9, PI, 0.0] {
        let pose = Vector3::new(1.0, 1.0, theta);
        // landmark straight behind the robot: bearing near +-pi
        let behind =
            pose.xy() - 3.0 * Vector2::new(theta.cos(), theta.sin()) + Vector2::new(0.0, 1e-9);
        check_measurement(models::range_bearing, pose, behind, 1.0, &[1]);
        // tiny ranges, the step scaled with them
        for r in [1e-2, 1e-4, 1e-6] {
            let m = pose.xy() + r * Vector2::new(0.6, -0.8);
            check_measurement(models::range_bearing, pose, m, r, &[1]);
        }
    }
}

#[test]
fn range_bearing_inverse_jacobians() {
    let mut rng = rng(4);
    for _ in 0..300 {
        let pose = random_pose(&mut rng);
        let z = Vector2::new(rng.random_range(0.0..10.0), rng.random_range(-PI..PI));
        check_inverse(range_bearing_inverse, pose, z, 1.0);
    }
    for theta in [PI - 1e-9, -PI + 1e-9] {
        for z in [
            Vector2::new(1e-6, 0.3),
            Vector2::new(2.0, PI - 1e-9),
            Vector2::new(2.0, -PI),
            Vector2::new(-0.035, 1.0),
        ] {
            check_inverse(
                range_bearing_inverse,
                Vector3::new(2.0, -1.0, theta),
                z,
                1.0,
            );
        }
    }
}

#[test]
fn inverse_range_bearing_inverts_range_bearing() {
    let mut rng = rng(5);
    for _ in 0..200 {
        let pose = random_pose(&mut rng);
        let z = Vector2::new(rng.random_range(0.1..10.0), rng.random_range(-PI..PI));
        let m = models::range_bearing_inverse(&pose, z.x, z.y).landmark;
        let back = models::range_bearing(&pose, &m).z;
        assert!((back.x - z.x).abs() < 1e-12 * z.x.max(1.0));
        assert!(wrap_angle(back.y - z.y).abs() < 1e-11, "{back} vs {z}");
    }
}

#[test]
fn cartesian_jacobians() {
    let mut rng = rng(6);
    for _ in 0..300 {
        let pose = random_pose(&mut rng);
        let m = Vector2::new(rng.random_range(-10.0..10.0), rng.random_range(-10.0..10.0));
        check_measurement(models::cartesian, pose, m, 1.0, &[]);
        let z = Vector2::new(rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0));
        check_inverse(models::cartesian_inverse, pose, z, 1.0);
        let back = models::cartesian(&pose, &models::cartesian_inverse(&pose, &z).landmark).z;
        assert!((back - z).amax() < 1e-12 * 20.0);
    }
    for theta in [PI - 1e-9, -PI + 1e-9] {
        let pose = Vector3::new(0.0, 0.0, theta);
        check_measurement(models::cartesian, pose, Vector2::new(1e-6, 0.0), 1e-6, &[]);
        check_inverse(
            models::cartesian_inverse,
            pose,
            Vector2::new(-3.0, 1e-6),
            1.0,
        );
    }
}

#[test]
fn bearing_is_wrapped() {
    let pose = Vector3::new(0.0, 0.0, 3.0);
    let z = models::range_bearing(&pose, &Vector2::new(-1.0, -1.0)).z;
    assert!(z.y > -PI && z.y <= PI);
    assert!((z.y - wrap_angle(-3.0 * PI / 4.0 - 3.0)).abs() < 1e-15);
}

#[test]
fn wrap_angle_maps_into_the_half_open_interval() {
    assert_eq!(wrap_angle(PI), PI);
    assert_eq!(wrap_angle(-PI), PI);
    assert_eq!(wrap_angle(0.0), 0.0);
    assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
    let mut rng = rng(7);
    for _ in 0..1000 {
        let a: Real = rng.random_range(-100.0..100.0);
        let w = wrap_angle(a);
        assert!(w > -PI && w <= PI, "{a} -> {w}");
        let turns = (a - w) / (2.0 * PI);
        assert!((turns - turns.round()).abs() < 1e-12, "{a} -> {w}");
    }
    assert!(wrap_angle(Real::NAN).is_nan());
}

/// The Victoria Park car (the data set's notes, `a` as published code has it).
const VICTORIA_CAR: models::CarGeometry = models::CarGeometry {
    wheel_base: 2.83,
    encoder_offset: 0.76,
    laser_ahead: 3.78,
    laser_sideways: 0.5,
};

fn car(
    dt: Real,
    geometry: models::CarGeometry,
) -> impl Fn(&Vector3<Real>, &Vector3<Real>) -> MotionPrediction {
    move |p, u| models::ackermann_motion(p, u.x, u.y, dt, &geometry)
}

/// The steering at which `1 - tan(steering) H / L` equals `ratio`.
fn steering_for_ratio(geometry: &models::CarGeometry, ratio: Real) -> Real {
    ((1.0 - ratio) * geometry.wheel_base / geometry.encoder_offset).atan()
}

#[test]
fn ackermann_motion_jacobians_at_random_points() {
    let mut rng = rng(11);
    for _ in 0..300 {
        let geometry = models::CarGeometry {
            wheel_base: rng.random_range(0.5..4.0),
            encoder_offset: rng.random_range(-1.0..1.0),
            laser_ahead: rng.random_range(-1.0..4.0),
            laser_sideways: rng.random_range(-1.0..1.0),
        };
        let pose = random_pose(&mut rng);
        // steerings that keep 1 - tan(alpha) H / L above 0.2
        let limit = steering_for_ratio(&geometry, 0.2).abs().min(1.2);
        let u = Vector3::new(
            rng.random_range(-1.0..7.0),
            rng.random_range(-limit..limit),
            0.0,
        );
        check_motion(car(rng.random_range(0.01..0.5), geometry), pose, u);
    }
}

#[test]
fn ackermann_motion_jacobians_at_zero_steering_and_at_the_heading_wrap() {
    for steering in [0.0, 1e-12, -1e-9, 1e-6, -1e-3, 0.5] {
        for theta in [0.0, 1.0, PI - 1e-9, -PI + 1e-9, PI] {
            check_motion(
                car(0.025, VICTORIA_CAR),
                Vector3::new(-40.0, 12.0, theta),
                Vector3::new(4.0, steering, 0.0),
            );
        }
    }
}

/// Near the singular `D = 1 - tan(alpha) H / L -> 0` (alpha = atan(L / H), 75 degrees for the Victoria Park
/// car) the Jacobians grow like `1 / D^2`; the finite differences then take steps of `D / 10^4` (the helper's
/// step is `1e-5 * scale`), and still agree to their relative tolerance.
#[test]
fn ackermann_motion_jacobians_near_the_singular_encoder_ratio() {
    for ratio in [1e-1, 1e-2, 1e-3] {
        let steering = steering_for_ratio(&VICTORIA_CAR, ratio);
        assert!((VICTORIA_CAR.encoder_ratio(steering) - ratio).abs() < 1e-9);
        let pose = Vector3::new(3.0, -2.0, 2.0);
        let u = Vector3::new(2.0, steering, 0.0);
        let model = car(0.025, VICTORIA_CAR);
        let at = model(&pose, &u);
        assert_ok(
            check_jacobian(|p| model(p, &u).pose, &pose, &at.dg_dpose, 1.0, &[2]),
            "dg/dpose",
        );
        assert_ok(
            check_jacobian(|u| model(&pose, u).pose, &u, &at.dg_du, ratio * 10.0, &[2]),
            "dg/du",
        );
        assert!(
            at.dg_du.amax() > 0.01 / (ratio * ratio),
            "it does grow like 1 / D^2"
        );
    }
}

/// The car model is the published one term by term (the data set's README), and at zero steering the laser
/// goes straight ahead by `v_e dt` whatever its offsets.
#[test]
fn ackermann_motion_is_the_published_model_and_straight_at_zero_steering() {
    let (l, h, a, b) = (2.83, 0.76, 3.78, 0.5);
    let mut rng = rng(12);
    for _ in 0..50 {
        let pose = random_pose(&mut rng);
        let (v_e, alpha, dt): (Real, Real, Real) = (
            rng.random_range(0.0..6.0),
            rng.random_range(-0.6..0.6),
            0.025,
        );
        let v_c = v_e / (1.0 - alpha.tan() * h / l);
        let phi = pose.z;
        let x = pose.x
            + dt * (v_c * phi.cos() - v_c / l * alpha.tan() * (a * phi.sin() + b * phi.cos()));
        let y = pose.y
            + dt * (v_c * phi.sin() + v_c / l * alpha.tan() * (a * phi.cos() - b * phi.sin()));
        let th = wrap_angle(phi + dt * v_c / l * alpha.tan());
        let got = models::ackermann_motion(&pose, v_e, alpha, dt, &VICTORIA_CAR).pose;
        assert!(
            (got - Vector3::new(x, y, th)).amax() < 1e-12,
            "{got} vs ({x}, {y}, {th})"
        );
        let straight = models::ackermann_motion(&pose, v_e, 0.0, dt, &VICTORIA_CAR);
        let ahead = pose + Vector3::new(v_e * dt * phi.cos(), v_e * dt * phi.sin(), 0.0);
        assert_eq!(straight.pose.z, pose.z);
        assert!((straight.pose - ahead).amax() < 1e-12);
    }
}

/// `G` has the displacement form `[I J dp; 0 1]` with `dp` the laser's displacement, so `G N_k = N_{k+1}` for
/// the robot rows `N = [I J p; 0 1]` of the unobservable directions built at the laser's positions before and
/// after (what the FEJ and OC propagation Jacobians assume of any motion model).
#[test]
fn ackermann_motion_jacobian_maps_the_unobservable_directions_along() {
    let n =
        |p: &Vector2<Real>| nalgebra::Matrix3::new(1.0, 0.0, -p.y, 0.0, 1.0, p.x, 0.0, 0.0, 1.0);
    let mut rng = rng(13);
    for _ in 0..50 {
        let pose = random_pose(&mut rng);
        let at = models::ackermann_motion(
            &pose,
            rng.random_range(0.0..6.0),
            rng.random_range(-0.6..0.6),
            0.1,
            &VICTORIA_CAR,
        );
        let err = (at.dg_dpose * n(&pose.xy()) - n(&at.pose.xy())).amax();
        assert!(
            err < 1e-12 * (1.0 + pose.xy().amax()),
            "G N_k - N_k+1 = {err:e}"
        );
    }
}
