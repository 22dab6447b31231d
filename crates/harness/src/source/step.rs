//! What a source hands the runner each step, and the trait every source implements.

use std::collections::BTreeMap;

use ekfslam_ekf as ekf;
use ekfslam_sim as sim;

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
