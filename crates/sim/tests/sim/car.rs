//! The Ackermann car robot (`RobotModel::Ackermann`): noise-free, it drives exactly what its model predicts
//! (under a constant command the vertices of a regular polygon on the circle the model gives, and a straight
//! line at zero steering); its noise has the configured spread, in the truth or in the reading; its
//! configuration is checked; the velocity robot's motion stream is not touched by the car's existence.

use ekfslam_sim::{
    Car, CarCommand, Control, NoiseMode, Pose2, Real, RobotModel, SimConfig, SimError, Simulator,
    car_motion, wrap_angle,
};

use crate::util::base_config;

/// A small car (the Victoria Park car's proportions, scaled to the 10 m test arena), its laser ahead and to
/// the left of the rear axle.
const CAR: Car = Car {
    wheel_base: 0.7,
    encoder_offset: 0.19,
    laser_ahead: 0.9,
    laser_sideways: 0.12,
    max_steering: 0.6,
    sigma_speed: 0.05,
    sigma_steering: 0.02,
};

fn car_config(noise_free: bool, noise: NoiseMode) -> SimConfig {
    let mut config = base_config();
    config.robot.model = RobotModel::Ackermann(CAR);
    config.robot.noise = noise;
    config.noise_free = noise_free;
    config.dt = 0.05;
    config
}

/// Constant speed and steering: each step the laser moves by the same car-frame vector `d` and turns by the
/// same `delta = w dt`, so its positions are the vertices of a regular polygon on the circle of radius
/// `|d| / (2 sin(delta / 2))`, centred `R` to the left of the first chord's midpoint; the headings advance by
/// `delta`, and every pose is the model's, bit for bit.
#[test]
fn a_noise_free_car_drives_the_arc_its_model_predicts() {
    let mut sim = Simulator::new(car_config(true, NoiseMode::Actuation), 1).unwrap();
    let c = CarCommand {
        speed: 0.8,
        steering: 0.35,
    };
    let dt = 0.05;
    let axle = CAR.axle_motion(c);
    let delta = axle.omega * dt;
    let d = (
        dt * (axle.v - axle.omega * CAR.laser_sideways),
        dt * axle.omega * CAR.laser_ahead,
    );
    let chord = d.0.hypot(d.1);
    let radius = chord / (2.0 * (delta / 2.0).sin());
    let start = sim.pose();
    // the circle: the first chord's midpoint, then R cos(delta/2) to the left of the chord
    let first = car_motion(start, &CAR, c, dt);
    let (mx, my) = ((start.x + first.x) / 2.0, (start.y + first.y) / 2.0);
    let along = (first.y - start.y).atan2(first.x - start.x);
    let offset = radius * (delta / 2.0).cos();
    let centre = (mx - offset * along.sin(), my + offset * along.cos());
    let mut model = start;
    for k in 1..=120 {
        let step = sim.drive(c).expect("a car");
        model = car_motion(model, &CAR, c, dt);
        assert_eq!(step.pose, model, "step {k}: the model's pose");
        assert!(!step.bumped);
        let r = (step.pose.x - centre.0).hypot(step.pose.y - centre.1);
        assert!(
            (r - radius).abs() < 1e-9 * radius,
            "step {k}: {r} off the circle {radius}"
        );
        let heading = wrap_angle(start.theta + k as Real * delta);
        assert!(
            wrap_angle(step.pose.theta - heading).abs() < 1e-12,
            "step {k}"
        );
        let car = step.car.expect("a car step");
        assert_eq!((car.executed, car.reading), (c, c));
        assert_eq!((step.applied, step.odometry.v), (axle, axle.v));
    }
    // about a third of the way round
    assert!(120.0 * delta > 2.0, "{}", 120.0 * delta);
}

#[test]
fn at_zero_steering_the_car_drives_a_straight_line() {
    let mut config = car_config(true, NoiseMode::Actuation);
    config.robot.initial_pose = Pose2::new(-3.0, 1.0, -0.4);
    let mut sim = Simulator::new(config, 1).unwrap();
    let c = CarCommand {
        speed: 1.2,
        steering: 0.0,
    };
    for k in 1..=60 {
        let p = sim.drive(c).unwrap().pose;
        let s = 1.2 * 0.05 * k as Real;
        assert_eq!(p.theta, -0.4);
        assert!(
            (p.x - (-3.0 + s * (-0.4f64).cos())).abs() < 1e-12,
            "step {k}"
        );
        assert!(
            (p.y - (1.0 + s * (-0.4f64).sin())).abs() < 1e-12,
            "step {k}"
        );
    }
}

/// The reading's error (odometry noise) and the executed command's (actuation noise) have the configured
/// standard deviations: 4000 steps each, fixed seed, each sample standard deviation within 5 % (its own
/// standard error is 1.1 %) and the mean within 4 standard errors of zero.
#[test]
fn the_car_noise_has_the_configured_spread_in_the_reading_or_the_truth() {
    for noise in [NoiseMode::Odometry, NoiseMode::Actuation] {
        let mut sim = Simulator::new(car_config(false, noise), 7).unwrap();
        // a circle of about 2.3 m around (0, 2.2): the car stays in the arena (a bump would not matter)
        let c = CarCommand {
            speed: 0.2,
            steering: 0.3,
        };
        let n = 4000;
        let (mut speed, mut steering) = (Vec::new(), Vec::new());
        for _ in 0..n {
            let car = sim.drive(c).unwrap().car.unwrap();
            let (noisy, exact) = match noise {
                NoiseMode::Odometry => (car.reading, car.executed),
                NoiseMode::Actuation => (car.executed, car.reading),
            };
            assert_eq!(exact, c, "{noise:?}");
            speed.push(noisy.speed - c.speed);
            steering.push(noisy.steering - c.steering);
        }
        for (errors, sigma, what) in [
            (speed, CAR.sigma_speed, "speed"),
            (steering, CAR.sigma_steering, "steering"),
        ] {
            let mean = errors.iter().sum::<Real>() / n as Real;
            let sd =
                (errors.iter().map(|e| (e - mean).powi(2)).sum::<Real>() / (n - 1) as Real).sqrt();
            assert!(
                (sd / sigma - 1.0).abs() < 0.05,
                "{noise:?} {what}: sd {sd} vs {sigma}"
            );
            assert!(
                mean.abs() < 4.0 * sigma / (n as Real).sqrt(),
                "{noise:?} {what}: mean {mean}"
            );
        }
    }
}

#[test]
fn a_car_is_refused_with_the_field_at_fault() {
    let bad = |car: Car| {
        let mut config = car_config(true, NoiseMode::Actuation);
        config.robot.model = RobotModel::Ackermann(car);
        match Simulator::new(config, 1) {
            Err(SimError::InvalidValue { field, .. }) => field,
            other => panic!("{:?}", other.map(|_| ())),
        }
    };
    assert_eq!(
        bad(Car {
            wheel_base: 0.0,
            ..CAR
        }),
        "robot.car.wheel_base"
    );
    assert_eq!(
        bad(Car {
            max_steering: 1.6,
            ..CAR
        }),
        "robot.car.max_steering"
    );
    assert_eq!(
        bad(Car {
            sigma_speed: -0.1,
            ..CAR
        }),
        "robot.car.sigma_speed"
    );
    // a lock at which the encoder wheel (0.6 m off the axle centre of a 0.7 m car) would stand still
    assert_eq!(
        bad(Car {
            encoder_offset: 0.6,
            max_steering: 0.9,
            ..CAR
        }),
        "robot.car.max_steering"
    );
}

/// A plan's unicycle commands drive a car through `Car::command_for`; the velocity robot has no car to drive.
#[test]
fn a_unicycle_command_drives_a_car_and_a_velocity_robot_has_no_car() {
    let mut car = Simulator::new(car_config(true, NoiseMode::Actuation), 1).unwrap();
    let step = car.step(Control::new(0.5, 0.3));
    let executed = step.car.expect("a car").executed;
    assert_eq!(executed, CAR.command_for(Control::new(0.5, 0.3)));
    assert!((step.applied.v - 0.5).abs() < 1e-12 && (step.applied.omega - 0.3).abs() < 1e-12);
    let mut velocity = Simulator::new(base_config(), 1).unwrap();
    assert!(
        velocity
            .drive(CarCommand {
                speed: 1.0,
                steering: 0.0
            })
            .is_none()
    );
    assert_eq!(velocity.step(Control::new(0.5, 0.3)).car, None);
}

/// The simulator's car moves by the filter's car model (`ekfslam_ekf::models::ackermann_motion`), to rounding,
/// over speeds, steerings, headings and dimensions.
#[test]
fn the_simulated_car_is_the_filters_car_model() {
    use ekfslam_ekf::{Vector3, models};
    for i in 0..500 {
        let f = |k: u32| ((i * 7919 + k * 104_729) % 1000) as Real / 1000.0;
        let car = Car {
            wheel_base: 0.5 + 3.0 * f(1),
            encoder_offset: f(2) - 0.5,
            laser_ahead: 4.0 * f(3) - 0.5,
            laser_sideways: f(4) - 0.5,
            max_steering: 0.7,
            ..CAR
        };
        let pose = Pose2::new(
            20.0 * f(5) - 10.0,
            20.0 * f(6) - 10.0,
            std::f64::consts::TAU * f(7) - std::f64::consts::PI,
        );
        let c = CarCommand {
            speed: 8.0 * f(8) - 1.0,
            steering: 1.2 * f(9) - 0.6,
        };
        let geometry = models::CarGeometry {
            wheel_base: car.wheel_base,
            encoder_offset: car.encoder_offset,
            laser_ahead: car.laser_ahead,
            laser_sideways: car.laser_sideways,
        };
        let dt = 0.025 + 0.3 * f(10);
        let sim = car_motion(pose, &car, c, dt);
        let ekf = models::ackermann_motion(
            &Vector3::new(pose.x, pose.y, pose.theta),
            c.speed,
            c.steering,
            dt,
            &geometry,
        )
        .pose;
        let err = (sim.x - ekf.x)
            .abs()
            .max((sim.y - ekf.y).abs())
            .max(wrap_angle(sim.theta - ekf.z).abs());
        assert!(
            err < 1e-12 * (1.0 + pose.x.abs() + pose.y.abs()),
            "case {i}: {sim:?} vs {ekf}"
        );
    }
}
