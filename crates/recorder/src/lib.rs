//! Rerun recorder for ekfslam.
//!
//! Turns plain data — a world description, one [`StepFrame`] per time step, Monte-Carlo series — into a Rerun
//! recording with a fixed entity layout ([`paths`]) and a blueprint (a 2D world view beside the consistency plots).
//! It knows nothing of the simulator or the filter: the harness fills the structs.
//!
//! World coordinates are metres with +y up; the recorder flips the 2D view (which is y-down) once, on `world`.

mod blueprint;
mod emit;
mod error;
pub mod geometry;
pub mod paths;
mod recorder;
mod rrd_file;
mod sink;
mod steps;
pub mod style;
mod trajectory;

pub use emit::{FLUSH_BYTES, FLUSH_STEPS};
pub use error::RecorderError;
pub use geometry::ELLIPSE_SCALE_95;
pub use recorder::Recorder;
pub use sink::{Sink, find_viewer, partial_path};
pub use style::{correlation_color, correlation_image};

/// The scalar type of all plain data handed to the recorder.
pub type Real = f64;

/// An obstacle outline in world coordinates.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// A rectangle rotated by `angle` (radians, counter-clockwise) about its centre.
    Box {
        center: [Real; 2],
        half_extents: [Real; 2],
        angle: Real,
    },
    /// A disc.
    Circle { center: [Real; 2], radius: Real },
}

/// What never changes during a run: logged once, as static data.
#[derive(Clone, Debug, PartialEq)]
pub struct WorldView {
    /// Lower-left corner of the walled arena.
    pub arena_min: [Real; 2],
    /// Upper-right corner of the walled arena.
    pub arena_max: [Real; 2],
    pub obstacles: Vec<Shape>,
    /// True landmark positions with their ids (the ids become labels).
    pub true_landmarks: Vec<(u64, [Real; 2])>,
    /// Drawn as the robot's outline; also sets the heading arrow's length.
    pub robot_radius: Real,
}

/// What became of one sensor ray in the filter; decides its colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RayKind {
    /// Associated with a mapped landmark and used as a correction (correctly, where the truth is known).
    Updated,
    /// Associated with a landmark that is not the one it came from, by the truth labels (or clutter that was
    /// paired): a wrong pairing.
    Wrong,
    /// Associated with a tentative landmark (not yet confirmed).
    Tentative,
    /// Started a new landmark.
    Initialised,
    /// Rejected by a gate.
    Rejected,
    /// A clutter detection (known to be spurious from the truth).
    Clutter,
}

/// One sensor ray, from the sensor to the detected point, in world coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub from: [Real; 2],
    pub to: [Real; 2],
    pub kind: RayKind,
}

/// The current estimate of one mapped landmark.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LandmarkEstimate {
    pub id: u64,
    pub mean: [Real; 2],
    pub cov: [[Real; 2]; 2],
}

/// How the arena's rectangle is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Boundary {
    /// Walls the robot stays inside (a simulated arena).
    #[default]
    Walls,
    /// Only the extent of the data (recorded data: a frame around the landmarks, not an obstacle): faint
    /// corner marks, so that a trajectory leaving it does not look like a robot going through a wall.
    Extent,
}

/// Consistency figures beside a [`StepFrame`] that not every caller has; `None` is not plotted.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepConsistency {
    /// Position NEES (2 dof: x, y) and its single-run χ²₂ bounds.
    pub position_nees: Option<Real>,
    pub position_nees_bounds: Option<(Real, Real)>,
    /// Map NEES (per dof, so that one axis fits a growing map) and its bounds, per dof too.
    pub map_nees: Option<Real>,
    pub map_nees_bounds: Option<(Real, Real)>,
}

/// Severity of an [`Event`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventLevel {
    Info,
    Warning,
}

/// A line for the event log (new landmark, loop closure, rejected outliers, …).
#[derive(Clone, Debug, PartialEq)]
pub struct Event {
    pub level: EventLevel,
    pub text: String,
}

/// Everything logged for one time step. Optional parts are skipped when `None`; non-finite scalars are not plotted.
#[derive(Clone, Copy, Debug)]
pub struct StepFrame<'a> {
    /// Value on the `step` (sequence) timeline.
    pub step: u64,
    /// Value on the `sim_time` (duration, seconds) timeline; must be finite.
    pub time: Real,
    /// True pose `[x, y, θ]`; `None` for recorded data without trajectory truth.
    pub true_pose: Option<[Real; 3]>,
    /// Estimated pose `[x, y, θ]` and its covariance (only the x-y block is drawn).
    pub est_pose: [Real; 3],
    pub est_pose_cov: [[Real; 3]; 3],
    /// All mapped landmarks with their current estimate; landmarks missing from a later frame are cleared.
    pub landmarks: &'a [LandmarkEstimate],
    /// This step's sensor rays (empty when there was no scan).
    pub rays: &'a [Ray],
    pub position_error: Option<Real>,
    pub heading_error: Option<Real>,
    /// Pose NEES (3 dof) and its single-run χ²₃ bounds.
    pub pose_nees: Option<Real>,
    pub pose_nees_bounds: Option<(Real, Real)>,
    /// Stacked NIS of the step's corrections and its χ² bounds.
    pub nis: Option<Real>,
    pub nis_bounds: Option<(Real, Real)>,
    /// State covariance, of which only the lower triangle (diagonal included) is read; when `Some`, its
    /// correlation matrix is logged as an image. An n×n image per step
    /// is large (n = 203 for 100 landmarks: 124 kB), so pass it every few steps on long runs.
    pub covariance: Option<&'a nalgebra::DMatrix<Real>>,
    pub events: &'a [Event],
}

/// One filter's Monte-Carlo average in a comparison plot shared by every filter, one value per step.
#[derive(Clone, Copy, Debug)]
pub struct CompareSeries<'a> {
    /// The shared plot: a Monte-Carlo series name (see [`McSeries::name`]).
    pub name: &'a str,
    /// The filter, one entity path part like `name`.
    pub filter: &'a str,
    /// The filter's position in the comparison: its colour ([`style::compare_colour`]).
    pub index: usize,
    pub steps: &'a [u64],
    pub mean: &'a [Option<Real>],
}

/// One filter's final picture in a comparison: its estimated trajectory and map (of one run).
#[derive(Clone, Copy, Debug)]
pub struct CompareMap<'a> {
    pub filter: &'a str,
    pub index: usize,
    pub trajectory: &'a [[Real; 2]],
    pub landmarks: &'a [[Real; 2]],
}

/// A Monte-Carlo average over runs with its confidence bounds, one value per step (`None` where undefined).
#[derive(Clone, Copy, Debug)]
pub struct McSeries<'a> {
    /// Series name, one entity path part: ASCII letters, digits, `_` or `-` (e.g. `pose_nees`, `nis_per_dof`).
    pub name: &'a str,
    pub steps: &'a [u64],
    pub mean: &'a [Option<Real>],
    pub lo: &'a [Option<Real>],
    pub hi: &'a [Option<Real>],
    /// Runs averaged at each step, when known: the steps with fewer than the most (runs that ended early) are
    /// marked on the plot, since their bounds widen and their mean is noisier.
    pub runs: Option<&'a [usize]>,
}
