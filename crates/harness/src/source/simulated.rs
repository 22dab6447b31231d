//! The simulated world driven by the scenario's plan, as a source.

use std::collections::BTreeMap;

use ekfslam_ekf as ekf;
use ekfslam_scenario::convert::to_sim_pose;
use ekfslam_scenario::{Follow, SimSetup};
use ekfslam_sim as sim;

use super::step::{Sighting, Source, SourceError, StepInput};

/// The simulated world driven by the scenario's plan.
pub struct SimSource {
    sim: sim::Simulator,
    controller: sim::plan::Controller,
    follow: Follow,
    truth: BTreeMap<u64, [f64; 2]>,
    dt: f64,
}

impl SimSource {
    pub fn new(setup: &SimSetup, seed: u64) -> Result<Self, SourceError> {
        let dt = setup.config.dt;
        // The plan is laid out from the nominal start μ0, the frame the filter's map lives in.
        let start = setup.config.robot.initial_pose;
        let sim = sim::Simulator::new(setup.config.clone(), seed)?;
        let controller = sim::plan::Controller::new(&setup.plan, start, setup.limits)?;
        let truth = sim
            .landmarks()
            .iter()
            .map(|l| (u64::from(l.id), l.position))
            .collect();
        Ok(Self {
            sim,
            controller,
            follow: setup.follow,
            truth,
            dt,
        })
    }
}

impl Source for SimSource {
    fn initial_truth(&self) -> Option<[f64; 3]> {
        Some(from_sim_pose(self.sim.pose()))
    }

    fn true_landmarks(&self) -> &BTreeMap<u64, [f64; 2]> {
        &self.truth
    }

    fn next_step(&mut self, estimate: [f64; 3]) -> Option<StepInput> {
        let steer_by = match self.follow {
            Follow::Estimate => to_sim_pose(estimate),
            Follow::Truth => self.sim.pose(),
        };
        let abandoned = self.controller.abandoned_legs();
        let u = self.controller.control(steer_by, self.dt)?;
        let step = self.sim.step(u);
        let sightings = self
            .sim
            .scan()
            .map(|scan| {
                scan.detections
                    .iter()
                    .zip(&scan.sources)
                    .map(|(d, src)| Sighting {
                        id: d.id.map(u64::from),
                        z: to_ekf_measurement(d.z),
                        truth: Some(*src),
                    })
                    .collect()
            })
            .unwrap_or_default();
        Some(StepInput {
            time: self.sim.time(),
            // The reading, not the command: they are the same under actuation noise; under odometry noise the
            // reading carries the noise. Its final rotation γ̂ is dropped (the filter's control has none): the
            // heading then errs by ε_ω·dt only, which the filter's α-model matches when α5 = α6 = 0.
            control: ekf::Control::Velocity {
                v: step.odometry.v,
                omega: step.odometry.omega,
                dt: self.dt,
            },
            sightings,
            true_pose: Some(from_sim_pose(step.pose)),
            bumped: step.bumped,
            gave_up: self.controller.abandoned_legs() > abandoned,
        })
    }

    fn world_view(&self) -> ekfslam_recorder::WorldView {
        let w = &self.sim.config().world;
        ekfslam_recorder::WorldView {
            arena_min: w.arena_min,
            arena_max: w.arena_max,
            obstacles: w
                .obstacles
                .iter()
                .map(|o| match *o {
                    sim::Obstacle::Box {
                        center,
                        half_extents,
                        angle,
                    } => ekfslam_recorder::Shape::Box {
                        center,
                        half_extents,
                        angle,
                    },
                    sim::Obstacle::Circle { center, radius } => {
                        ekfslam_recorder::Shape::Circle { center, radius }
                    }
                })
                .collect(),
            true_landmarks: self.truth.iter().map(|(id, p)| (*id, *p)).collect(),
            robot_radius: self.sim.config().robot.radius,
        }
    }
}

fn from_sim_pose(p: sim::Pose2) -> [f64; 3] {
    [p.x, p.y, p.theta]
}

fn to_ekf_measurement(z: sim::Measurement) -> ekf::Measurement {
    match z {
        sim::Measurement::RangeBearing { range, bearing } => {
            ekf::Measurement::RangeBearing { range, bearing }
        }
        sim::Measurement::Cartesian { x, y } => ekf::Measurement::Cartesian { x, y },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ekfslam_scenario::{Override, RunConfig};

    /// The built-in Huang circle (odometry noise, a circle at 0.25 m/s and 1.432394487827058 °/s), overridden.
    fn lowered(sets: &[Override]) -> RunConfig {
        ekfslam_scenario::load_config(std::path::Path::new("huang_circle"), sets).unwrap()
    }

    /// `robot.noise` reaches the simulator, and the filter is told the odometry reading: under actuation noise the
    /// command (the truth wanders), under odometry noise a noisy reading (the truth drives the command exactly).
    #[test]
    fn robot_noise_selects_where_the_motion_noise_enters() {
        let actuation = lowered(&[Override::set("robot.noise", "\"actuation\"")]);
        let odometry = lowered(&[]);
        assert_eq!(
            actuation.sim().unwrap().config.robot.noise,
            sim::NoiseMode::Actuation
        );
        assert_eq!(
            odometry.sim().unwrap().config.robot.noise,
            sim::NoiseMode::Odometry
        );
        assert!(odometry.scenario_toml().contains("noise = \"odometry\""));
        let first = |cfg: &RunConfig| {
            let mut src = SimSource::new(cfg.sim().unwrap(), cfg.seed).unwrap();
            let start = src.initial_truth().unwrap();
            let step = src.next_step(start).unwrap();
            let ekf::Control::Velocity { v, omega, .. } = step.control else {
                panic!("a simulated source gives velocity controls")
            };
            (start, [v, omega], step.true_pose.unwrap())
        };
        let (a_start, a_u, a_end) = first(&actuation);
        let (o_start, o_u, o_end) = first(&odometry);
        // The plan's command: the filter gets it as is under actuation noise only.
        let command = [0.25, 1.432394487827058f64.to_radians()];
        assert_eq!(a_u, command);
        assert!(o_u[0] != command[0] && o_u[1] != command[1]);
        // Under odometry noise the truth executes the command: the exact arc from the start.
        let exact = sim::arc_motion(
            sim::Pose2 {
                x: o_start[0],
                y: o_start[1],
                theta: o_start[2],
            },
            command[0],
            command[1],
            odometry.dt,
        );
        let tol = 1e-12;
        assert!((o_end[0] - exact.x).abs() < tol && (o_end[1] - exact.y).abs() < tol);
        assert!((o_end[2] - exact.theta).abs() < tol);
        let wandered = sim::arc_motion(
            sim::Pose2 {
                x: a_start[0],
                y: a_start[1],
                theta: a_start[2],
            },
            command[0],
            command[1],
            actuation.dt,
        );
        assert!((a_end[2] - wandered.theta).abs() > tol);
    }
}
