//! The world simulator of the ekfslam testbench: a 2D arena with walls, obstacles and point landmarks
//! (rapier2d colliders), a circular robot moved by the noisy velocity motion model (or an Ackermann car,
//! [`RobotModel::Ackermann`]), a range-bearing (or
//! Cartesian) sensor with occlusion, misses and clutter, and plans with controllers that steer from a pose the
//! caller supplies.
//!
//! The motion noise enters either the truth (actuation noise, the default) or the odometry reading the filter
//! is given ([`NoiseMode`]); [`StepResult::odometry`] is that reading in both modes. Every size a user controls
//! has a documented limit ([`MAX_LANDMARKS`], [`MAX_ARENA_COORDINATE`], [`MIN_ROBOT_RADIUS`],
//! [`plan::MAX_WAYPOINTS`], [`plan::MAX_SEGMENTS`]), and plans generate their legs lazily.
//!
//! The simulator knows nothing of the filter, of Rerun or of files. Every random number comes from one seed,
//! split into independent named ChaCha streams ([`RngStream`]), so that changing the sensor never changes the
//! motion noise and the same seed gives bit-identical results.

mod car;
mod config;
mod error;
mod landmarks;
mod motion;
pub mod plan;
mod rng;
mod sensor;
mod simulator;
mod world;

pub use car::{Car, CarCommand, car_motion};
pub use config::{
    FieldRule, Landmark, LandmarkLayout, MAX_ARENA_COORDINATE, MAX_CLUTTER_RATE, MAX_LANDMARKS,
    MIN_ROBOT_RADIUS, MeasurementKind, NoiseMode, Obstacle, RobotConfig, RobotModel, Rule,
    SensorConfig, SimConfig, WorldConfig,
};
pub use error::{PoseSource, SimError};
pub use landmarks::ring_band;
pub use motion::{Odometry, arc_motion, motion_noise_variances};
pub use rng::RngStream;
pub use sensor::{Detection, DetectionSource, Measurement, Scan};
pub use simulator::{CarStep, Simulator, StepResult};

/// The scalar type of the whole workspace.
pub type Real = f64;

/// A planar pose: position in metres, heading in radians (counter-clockwise from the world x axis).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose2 {
    pub x: Real,
    pub y: Real,
    pub theta: Real,
}

impl Pose2 {
    pub const fn new(x: Real, y: Real, theta: Real) -> Self {
        Self { x, y, theta }
    }

    /// The position `[x, y]`.
    pub const fn position(&self) -> [Real; 2] {
        [self.x, self.y]
    }
}

/// A velocity command of the unicycle model: forward speed `v` (m/s) and turn rate `omega` (rad/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Control {
    pub v: Real,
    pub omega: Real,
}

impl Control {
    pub const fn new(v: Real, omega: Real) -> Self {
        Self { v, omega }
    }
}

/// Wraps an angle to (−π, π], in-range angles unchanged (the one definition, shared with the filter).
pub use ekfslam_angle::wrap_angle;

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn wrap_angle_keeps_the_half_open_interval() {
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert_eq!(wrap_angle(0.0), 0.0);
        assert!((wrap_angle(3.0 * PI + 0.1) - (-PI + 0.1)).abs() < 1e-12);
        assert!((wrap_angle(-PI - 0.1) - (PI - 0.1)).abs() < 1e-12);
        assert!((wrap_angle(7.0) - (7.0 - 2.0 * PI)).abs() < 1e-12);
        for k in -50..50 {
            let a = wrap_angle(0.37 * k as Real);
            assert!(a > -PI && a <= PI, "{a}");
        }
    }
}
