//! Sources of controls and observations for the runner: the simulator, or a recorded data set. The runner and the
//! filter cannot tell them apart; only the truth they carry differs (a data set may have no trajectory truth).

use std::collections::BTreeMap;

use ekfslam_ekf as ekf;
use ekfslam_sim as sim;

use crate::lower::{Follow, RunConfig, SimSetup, SourceConfig, to_sim_pose};

/// One thing the sensor reported, as the filter will see it (`id`, `z`) plus its truth label, which only the
/// harness keeps (for scoring and colouring; `None` where the source does not know it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sighting {
    pub id: Option<u64>,
    pub z: ekf::Measurement,
    pub truth: Option<sim::DetectionSource>,
}

/// What happened in one step.
#[derive(Clone, Debug, PartialEq)]
pub struct StepInput {
    /// Time at the end of the step, seconds.
    pub time: f64,
    /// The control the filter predicts with (what the robot was told, or what odometry measured).
    pub control: ekf::Control,
    /// The step's sensor report (empty when the sensor did not fire).
    pub sightings: Vec<Sighting>,
    /// True pose after the step, when known.
    pub true_pose: Option<[f64; 3]>,
    /// The robot hit a wall or an obstacle in this step: the motion model did not hold.
    pub bumped: bool,
    /// The controller gave up a waypoint it could not reach in its time budget, in this step.
    pub gave_up: bool,
}

/// A source of steps.
pub trait Source {
    /// The true initial pose, when known.
    fn initial_truth(&self) -> Option<[f64; 3]>;
    /// True landmark positions by id (the evaluation truth; never given to the filter).
    fn true_landmarks(&self) -> &BTreeMap<u64, [f64; 2]>;
    /// The next step; `estimate` is the filter's current pose, for a controller acting on the estimate.
    /// `None` when the source is exhausted (plan finished, log ended).
    fn next_step(&mut self, estimate: [f64; 3]) -> Option<StepInput>;
    /// Static geometry for the viewer.
    fn world_view(&self) -> ekfslam_recorder::WorldView;
    /// Where the filter starts, when the source rather than the scenario knows it (a log's first true pose).
    fn initial_pose(&self) -> Option<[f64; 3]> {
        None
    }
    /// Oddities met while reading recorded data, one line each (the simulator has none).
    fn notes(&self) -> Vec<String> {
        Vec::new()
    }
}

/// Errors while setting up a source.
#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    #[error("the scenario's world is invalid: {0}")]
    Sim(#[from] sim::SimError),
    #[error("the scenario's plan is invalid: {0}")]
    Plan(#[from] sim::plan::PlanError),
    #[error(transparent)]
    Dataset(#[from] ekfslam_datasets::DatasetError),
    #[error(
        "dataset.initial_pose_from_groundtruth is set, but the log has no ground truth at its start"
    )]
    NoInitialTruth,
}

/// The source a run configuration names, for a given seed (a Monte-Carlo run's, or the configuration's own).
pub fn make_source(cfg: &RunConfig, seed: u64) -> Result<Box<dyn Source>, SourceError> {
    match &cfg.source {
        SourceConfig::Sim(setup) => Ok(Box::new(SimSource::new(setup, seed)?)),
        SourceConfig::Freiburg(f) => Ok(Box::new(crate::dataset::FreiburgSource::open(f, cfg.dt)?)),
        SourceConfig::Utias(u) => Ok(Box::new(crate::dataset::UtiasSource::open(u)?)),
    }
}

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
