//! The simulator: truth pose, noisy motion with collisions, scans.

use crate::car::{Car, CarCommand, car_motion};
use crate::config::{Landmark, NoiseMode, RobotModel, SimConfig};
use crate::error::{PoseSource, SimError};
use crate::motion::{Odometry, arc_motion, motion_noise_variances};
use crate::rng::RngStream;
use crate::sensor::{Scan, SensorStreams};
use crate::world::World;
use crate::{Control, Pose2, Real, landmarks, sensor, wrap_angle};
use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use rand_chacha::ChaCha12Rng;
use rand_distr::{Distribution, StandardNormal};

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepResult {
    /// The true pose after the step.
    pub pose: Pose2,
    /// The command the robot executed (before any collision cut it short): the perturbed (v̂, ω̂) with
    /// actuation noise, the command itself with odometry noise.
    pub applied: Control,
    /// The final rotation rate the robot executed (rad/s; the heading gained `gamma`·dt on top of ω·dt): γ̂ with
    /// actuation noise, 0 with odometry noise.
    pub gamma: Real,
    /// What the filter should be told about this step's motion: the command (final rotation 0) with actuation
    /// noise, the noisy reading (v̂, ω̂, γ̂) with odometry noise. Like a command, it knows nothing of a bump.
    pub odometry: Odometry,
    /// Whether a wall or obstacle stopped the motion this step.
    pub bumped: bool,
    /// For a car ([`crate::RobotModel::Ackermann`]): its command as executed and as read. `applied` and
    /// `odometry` then hold the unicycle its rear axle centre drove ([`crate::Car::axle_motion`]), `gamma` 0;
    /// the filter's control is the reading, with the car model. `None` for the velocity robot.
    pub car: Option<CarStep>,
}

/// A car's step: what it executed and what it read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CarStep {
    /// The command the car executed (before any collision cut it short), the steering held at its lock: the
    /// perturbed command with actuation noise, the command itself with odometry noise.
    pub executed: CarCommand,
    /// What the filter should be told: the command with actuation noise, the noisy reading of the executed
    /// command (encoder speed and steering) with odometry noise.
    pub reading: CarCommand,
}

/// A simulated world with one robot. Deterministic: the same config and seed give bit-identical results.
pub struct Simulator {
    config: SimConfig,
    landmarks: Vec<Landmark>,
    world: World,
    pose: Pose2,
    step_index: u64,
    motion_rng: ChaCha12Rng,
    sensor_streams: SensorStreams,
}

impl Simulator {
    /// Validates `config` and builds the world. The true start is μ0, or a draw from N(μ0, Σ0) when Σ0 is
    /// non-zero and noise is on; either must leave the robot disc inside the arena and clear of obstacles.
    pub fn new(config: SimConfig, seed: u64) -> Result<Self, SimError> {
        config.validate_fields()?;
        let mu0 = config.robot.initial_pose;
        let world = World::new(&config.world, config.robot.radius, mu0);
        world.check_start(mu0, PoseSource::Configured)?;
        let mut landmarks =
            landmarks::generate(&config.world, &world, &mut RngStream::Landmarks.rng(seed))?;
        landmarks.sort_by_key(|l| l.id);

        let start_sqrt = covariance_sqrt(&config.robot.initial_cov)?;
        let mut pose = Pose2 {
            theta: wrap_angle(mu0.theta),
            ..mu0
        };
        if let Some(l) = start_sqrt.filter(|_| !config.noise_free) {
            let mut rng = RngStream::InitialPose.rng(seed);
            let e = Vector3::from_fn(|_, _| StandardNormal.sample(&mut rng));
            let d = l * e;
            pose = Pose2 {
                x: mu0.x + d[0],
                y: mu0.y + d[1],
                theta: wrap_angle(mu0.theta + d[2]),
            };
            world.check_start(pose, PoseSource::Drawn)?;
        }
        let mut world = world;
        world.set_robot_pose(pose);

        Ok(Self {
            config,
            landmarks,
            world,
            pose,
            step_index: 0,
            motion_rng: RngStream::Motion.rng(seed),
            sensor_streams: SensorStreams {
                sensor: RngStream::Sensor.rng(seed),
                clutter: RngStream::Clutter.rng(seed),
                order: RngStream::DetectionOrder.rng(seed),
            },
        })
    }

    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The true landmarks, sorted by id.
    pub fn landmarks(&self) -> &[Landmark] {
        &self.landmarks
    }

    /// The true pose.
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// The true pose as the robot's rapier body holds it (equal to [`Self::pose`]; exposed for checks).
    pub fn body_pose(&self) -> Option<Pose2> {
        self.world.robot_pose()
    }

    /// Steps taken so far.
    pub fn step_index(&self) -> u64 {
        self.step_index
    }

    /// Simulated time, `step_index · dt` seconds.
    pub fn time(&self) -> Real {
        self.step_index as Real * self.config.dt
    }

    /// Whether the segment between two points is free of walls and obstacles (what the sensor's ray cast
    /// tests; a point on a surface is not hidden by that surface).
    pub fn line_of_sight(&self, from: [Real; 2], to: [Real; 2]) -> bool {
        self.world.line_of_sight(from, to)
    }

    /// One `dt` of motion. The α-noise (table 5.3: v̂ = v + ε(α1 v² + α2 ω²), ω̂ = ω + ε(α3 v² + α4 ω²),
    /// γ̂ = ε(α5 v² + α6 ω²), ε(b) ~ N(0, b)) perturbs either the executed command (actuation noise) or the
    /// reported odometry (odometry noise: the robot executes (v, ω) and γ = 0). The robot disc is swept along
    /// the exact arc of the executed command and stops just short of the first wall or obstacle in its way, and
    /// the heading turns by (ω + γ)·dt of the executed command — in full even after a bump, since a disc turns
    /// freely against a wall. Non-finite command components are taken as 0.
    ///
    /// A car robot ([`RobotModel::Ackermann`]) is driven by the car command whose rear axle centre drives `u`
    /// ([`Car::command_for`]; see [`Self::drive`]).
    pub fn step(&mut self, u: Control) -> StepResult {
        let u = Control {
            v: finite_or_zero(u.v),
            omega: finite_or_zero(u.omega),
        };
        if let RobotModel::Ackermann(car) = self.config.robot.model {
            return self.drive_car(&car, car.command_for(u));
        }
        let dt = self.config.dt;
        let (applied, gamma, odometry) = self.perturb(u);
        let start = self.pose;
        let end = arc_motion(start, applied.v, applied.omega, dt);
        let sweep = self.world.sweep(start, applied.omega * dt, |s| {
            if s >= 1.0 {
                end.position()
            } else {
                arc_motion(start, applied.v, applied.omega, s * dt).position()
            }
        });
        let [x, y] = sweep.position;
        self.pose = Pose2 {
            x,
            y,
            theta: wrap_angle(start.theta + (applied.omega + gamma) * dt),
        };
        self.world.set_robot_pose(self.pose);
        self.step_index += 1;
        StepResult {
            pose: self.pose,
            applied,
            gamma,
            odometry,
            bumped: sweep.bumped,
            car: None,
        }
    }

    /// One `dt` of a car robot's motion under the command `c` (encoder speed, steering; non-finite components
    /// taken as 0, the steering held at the lock). The noise (two normal draws per step from the motion stream,
    /// scaled by `sigma_speed` and `sigma_steering`) perturbs the executed command (actuation noise, the
    /// steering held at the lock again) or the reading (odometry noise); the car moves by [`car_motion`], its
    /// disc swept along the step's chord and stopped short of what it would hit, its heading turned in full.
    /// The velocity robot has no car: `None` (it is driven by [`Self::step`]).
    pub fn drive(&mut self, c: CarCommand) -> Option<StepResult> {
        let RobotModel::Ackermann(car) = self.config.robot.model else {
            return None;
        };
        let c = CarCommand {
            speed: finite_or_zero(c.speed),
            steering: finite_or_zero(c.steering),
        };
        Some(self.drive_car(&car, c))
    }

    fn drive_car(&mut self, car: &Car, command: CarCommand) -> StepResult {
        let dt = self.config.dt;
        let command = car.locked(command);
        let (executed, reading) = if self.config.noise_free {
            (command, command)
        } else {
            let mut eps = |sigma: Real| -> Real {
                let n: Real = StandardNormal.sample(&mut self.motion_rng);
                sigma * n
            };
            let noisy = CarCommand {
                speed: command.speed + eps(car.sigma_speed),
                steering: command.steering + eps(car.sigma_steering),
            };
            match self.config.robot.noise {
                NoiseMode::Actuation => (car.locked(noisy), command),
                NoiseMode::Odometry => (command, noisy),
            }
        };
        let start = self.pose;
        let end = car_motion(start, car, executed, dt);
        let turn = wrap_angle(end.theta - start.theta);
        let (dx, dy) = (end.x - start.x, end.y - start.y);
        let sweep = self
            .world
            .sweep(start, turn, |s| [start.x + s * dx, start.y + s * dy]);
        let [x, y] = sweep.position;
        self.pose = Pose2 {
            x,
            y,
            theta: end.theta,
        };
        self.world.set_robot_pose(self.pose);
        self.step_index += 1;
        let axle = |c: CarCommand| car.axle_motion(c);
        let read = axle(reading);
        StepResult {
            pose: self.pose,
            applied: axle(executed),
            gamma: 0.0,
            odometry: Odometry {
                v: read.v,
                omega: read.omega,
                gamma: 0.0,
            },
            bumped: sweep.bumped,
            car: Some(CarStep { executed, reading }),
        }
    }

    /// A scan from the current true pose, or `None` when this step is not a scan step
    /// (`step_index % period != 0`; step 0, before any motion, is one). Each call draws fresh noise: call it
    /// once per step, after [`Self::step`].
    pub fn scan(&mut self) -> Option<Scan> {
        if !self
            .step_index
            .is_multiple_of(u64::from(self.config.sensor.period))
        {
            return None;
        }
        Some(sensor::scan(
            &self.config.sensor,
            self.config.noise_free,
            self.pose,
            &self.landmarks,
            &self.world,
            &mut self.sensor_streams,
        ))
    }

    /// The executed command and final rotation rate, and the odometry reading. Three normal draws every step
    /// (when noise is on), whatever the command and the noise mode, so the motion stream stays aligned across
    /// scenarios and a seed's ε are the same in both modes.
    fn perturb(&mut self, u: Control) -> (Control, Real, Odometry) {
        let exact = Odometry {
            v: u.v,
            omega: u.omega,
            gamma: 0.0,
        };
        if self.config.noise_free {
            return (u, 0.0, exact);
        }
        let [var_v, var_w, var_g] = motion_noise_variances(&self.config.robot.alphas, u);
        let mut eps = |variance: Real| -> Real {
            let n: Real = StandardNormal.sample(&mut self.motion_rng);
            variance.sqrt() * n
        };
        let noisy = Odometry {
            v: u.v + eps(var_v),
            omega: u.omega + eps(var_w),
            gamma: eps(var_g),
        };
        match self.config.robot.noise {
            NoiseMode::Actuation => (Control::new(noisy.v, noisy.omega), noisy.gamma, exact),
            NoiseMode::Odometry => (u, 0.0, noisy),
        }
    }
}

fn finite_or_zero(value: Real) -> Real {
    if value.is_finite() { value } else { 0.0 }
}

/// A square root L (Σ = L Lᵀ) of the initial covariance, `None` when it is zero.
///
/// Uses the symmetric eigendecomposition, L = V √Λ, rather than a Cholesky factor: a Σ0 that is only
/// semi-definite (a known heading, or a pose known exactly along one axis) is common and has no Cholesky
/// factor. Eigenvalues below −1e-12·max|λ| mean Σ0 is not PSD; smaller negative ones are rounding and clipped.
fn covariance_sqrt(cov: &[[Real; 3]; 3]) -> Result<Option<Matrix3<Real>>, SimError> {
    let m = Matrix3::from_fn(|i, j| cov[i][j]);
    let scale = m.amax();
    if scale == 0.0 {
        return Ok(None);
    }
    if (m - m.transpose()).amax() > 1e-12 * scale {
        return Err(SimError::InitialCovNotPsd {
            reason: format!("it is not symmetric: {cov:?}"),
        });
    }
    let eigen = SymmetricEigen::try_new(m, Real::EPSILON, 1000).ok_or_else(|| {
        SimError::InitialCovNotPsd {
            reason: "its eigendecomposition did not converge".into(),
        }
    })?;
    let tolerance = 1e-12 * eigen.eigenvalues.amax();
    if let Some(lambda) = eigen.eigenvalues.iter().find(|&&l| l < -tolerance) {
        return Err(SimError::InitialCovNotPsd {
            reason: format!("it has the negative eigenvalue {lambda}"),
        });
    }
    let root = eigen.eigenvalues.map(|l| l.max(0.0).sqrt());
    Ok(Some(eigen.eigenvectors * Matrix3::from_diagonal(&root)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn covariance_sqrt_reproduces_a_semidefinite_covariance() {
        let cov = [[0.04, 0.01, 0.0], [0.01, 0.09, 0.0], [0.0, 0.0, 0.0]];
        let l = covariance_sqrt(&cov).unwrap().unwrap();
        let back = l * l.transpose();
        for i in 0..3 {
            for j in 0..3 {
                assert!((back[(i, j)] - cov[i][j]).abs() < 1e-14, "{back}");
            }
        }
        assert_eq!(covariance_sqrt(&[[0.0; 3]; 3]).unwrap(), None);
    }

    #[test]
    fn covariance_sqrt_rejects_indefinite_and_asymmetric_matrices() {
        let indefinite = [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert!(matches!(
            covariance_sqrt(&indefinite),
            Err(SimError::InitialCovNotPsd { .. })
        ));
        let asymmetric = [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        assert!(matches!(
            covariance_sqrt(&asymmetric),
            Err(SimError::InitialCovNotPsd { .. })
        ));
    }
}
