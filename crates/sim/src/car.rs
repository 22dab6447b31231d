//! The Ackermann car of the Victoria Park data set (Guivant and Nebot 2001) as a simulated robot: its
//! dimensions and noise ([`Car`]), its commands ([`CarCommand`]) and its motion ([`car_motion`]), the same model
//! the filter predicts with (`ekfslam_ekf::models::ackermann_motion`).

use crate::{Control, Pose2, Real, wrap_angle};

/// A car-like robot: rear-axle drive, front-wheel steering, the speed measured by an encoder on the rear left
/// wheel, the pose taken at its laser. Lengths in metres, angles in radians.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Car {
    /// `L`, rear axle to front axle (> 0).
    pub wheel_base: Real,
    /// `H`, the rear axle's centre to the encoder wheel, sideways (left positive).
    pub encoder_offset: Real,
    /// `a`, the laser ahead of the rear axle.
    pub laser_ahead: Real,
    /// `b`, the laser's sideways offset from the centre line (left positive).
    pub laser_sideways: Real,
    /// The steering lock: commands beyond `±max_steering` are held at it. In (0, pi/2), and below the angle at
    /// which the encoder wheel would stand still (`tan(max_steering) |H| < L`).
    pub max_steering: Real,
    /// Standard deviation of the encoder speed's error over one step, m/s.
    pub sigma_speed: Real,
    /// Standard deviation of the steering angle's error over one step, rad.
    pub sigma_steering: Real,
}

/// What a car is told, or what it reads: the encoder wheel's speed (m/s) and the steering angle (rad, positive
/// left), held over one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CarCommand {
    pub speed: Real,
    pub steering: Real,
}

impl Car {
    /// `1 - tan(steering) H / L`: the encoder wheel's speed over the rear axle centre's.
    pub fn encoder_ratio(&self, steering: Real) -> Real {
        1.0 - steering.tan() * self.encoder_offset / self.wheel_base
    }

    /// The rear axle centre's speed `v_c = v_e / (1 - tan(alpha) H / L)` and the turn rate `w = v_c tan(alpha) /
    /// L` of a command: the unicycle the axle centre drives.
    pub fn axle_motion(&self, c: CarCommand) -> Control {
        let v_c = c.speed / self.encoder_ratio(c.steering);
        Control::new(v_c, v_c * c.steering.tan() / self.wheel_base)
    }

    /// The command whose rear axle centre drives the unicycle command `u` (speed `v`, turn rate `omega`):
    /// `alpha = atan(omega L / v)` held at the steering lock, `v_e = v (1 - tan(alpha) H / L)`. At `v = 0` the
    /// steering is 0: a car does not turn on the spot. How a plan made for the velocity robot drives a car.
    pub fn command_for(&self, u: Control) -> CarCommand {
        let steering = if u.v == 0.0 {
            0.0
        } else {
            (u.omega * self.wheel_base / u.v)
                .atan()
                .clamp(-self.max_steering, self.max_steering)
        };
        CarCommand {
            speed: u.v * self.encoder_ratio(steering),
            steering,
        }
    }

    /// `c` with its steering held at the lock.
    pub fn locked(&self, c: CarCommand) -> CarCommand {
        CarCommand {
            steering: c.steering.clamp(-self.max_steering, self.max_steering),
            ..c
        }
    }
}

/// The pose (at the laser) after `dt` of the command `c`, heading wrapped: Guivant and Nebot's model as they
/// published it (Euler over the step),
///
/// ```text
/// x' = x + dt (v_c cos phi - w (a sin phi + b cos phi))
/// y' = y + dt (v_c sin phi + w (a cos phi - b sin phi))
/// phi' = phi + dt w
/// ```
///
/// with `v_c`, `w` of [`Car::axle_motion`]: the laser at `(a, b)` in the car frame moves by `dt (v_c - w b, w a)`
/// in that frame. Under a constant command the positions lie on a circle, the vertices of a regular polygon of
/// side `|d|` turning by `w dt` at each vertex.
pub fn car_motion(pose: Pose2, car: &Car, c: CarCommand, dt: Real) -> Pose2 {
    let Control { v: v_c, omega: w } = car.axle_motion(c);
    let (forward, left) = (
        dt * (v_c - w * car.laser_sideways),
        dt * w * car.laser_ahead,
    );
    let (sin, cos) = pose.theta.sin_cos();
    Pose2 {
        x: pose.x + cos * forward - sin * left,
        y: pose.y + sin * forward + cos * left,
        theta: wrap_angle(pose.theta + dt * w),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CAR: Car = Car {
        wheel_base: 2.83,
        encoder_offset: 0.76,
        laser_ahead: 3.78,
        laser_sideways: 0.5,
        max_steering: 0.6,
        sigma_speed: 0.1,
        sigma_steering: 0.01,
    };

    #[test]
    fn a_unicycle_command_maps_to_the_car_command_whose_axle_drives_it() {
        let u = Control::new(3.0, 0.4);
        let c = CAR.command_for(u);
        let back = CAR.axle_motion(c);
        assert!(
            (back.v - 3.0).abs() < 1e-12 && (back.omega - 0.4).abs() < 1e-12,
            "{back:?}"
        );
        // beyond the lock: held at it; standing: no steering
        assert_eq!(CAR.command_for(Control::new(1.0, 5.0)).steering, 0.6);
        assert_eq!(
            CAR.command_for(Control::new(0.0, 1.0)),
            CarCommand {
                speed: 0.0,
                steering: 0.0
            }
        );
    }
}
