//! What the report names that no result type defines: the keys it reads from `scenario.toml` (an input, whose
//! schema lives in the scenario crate the report does not depend on), and the labels and units of its tables.
//! Result files are read as the types their writers serialise (`ekfslam_results`): none of their keys is
//! spelled here.

use ekfslam_results::compare::{CompareRow, CompareSummary, CompareTiming};
use ekfslam_results::mc::{McSummary, McTiming, StatSummary, Statistic};
use ekfslam_results::run::{Summary, TimingReport};

use crate::shown::Shown;

/// `scenario.toml`.
pub mod scenario {
    pub const DESCRIPTION: &str = "description";
    pub const WORLD: &str = "world";
    pub const ARENA_MIN: &str = "arena_min";
    pub const ARENA_MAX: &str = "arena_max";
    pub const OBSTACLES: &str = "obstacles";
    pub const KIND: &str = "kind";
    pub const BOX: &str = "box";
    pub const CIRCLE: &str = "circle";
    pub const CENTER: &str = "center";
    pub const HALF_EXTENTS: &str = "half_extents";
    pub const ANGLE_DEG: &str = "angle_deg";
    pub const RADIUS: &str = "radius";
    /// `[world.landmarks]`: only the `list` layout names the true positions; the others are generated.
    pub const LANDMARKS: &str = "landmarks";
    pub const LAYOUT: &str = "layout";
    pub const LIST: &str = "list";
    pub const POINTS: &str = "points";
    pub const IDS: &str = "ids";
}

/// A row of a key–value table: label, unit (empty for none), and the value from the file.
pub struct Scalar<T> {
    pub label: &'static str,
    pub unit: &'static str,
    pub value: fn(&T) -> Shown<'_>,
}

const fn row<T>(label: &'static str, unit: &'static str, value: fn(&T) -> Shown<'_>) -> Scalar<T> {
    Scalar { label, unit, value }
}

/// The summary table of a single run.
pub const RUN_SUMMARY: &[Scalar<Summary>] = &[
    row("source", "", |s| Shown::Text(&s.source)),
    row("seed", "", |s| Shown::Integer(Some(s.seed))),
    row("steps", "", |s| Shown::Integer(Some(s.totals.steps))),
    row("position RMSE", "m", |s| {
        Shown::Number(s.totals.pose_rmse_m)
    }),
    row("heading RMSE", "rad", |s| {
        Shown::Number(s.totals.heading_rmse_rad)
    }),
    row("landmark RMSE", "m", |s| {
        Shown::Number(s.totals.landmark_rmse_m)
    }),
    row("landmarks mapped", "", |s| {
        Shown::count(s.totals.landmarks_mapped)
    }),
    row("final pose NEES (3 dof)", "", |s| {
        Shown::Number(s.totals.final_pose_nees)
    }),
    row("mean pose NEES (3 dof)", "", |s| {
        Shown::Number(s.totals.mean_pose_nees)
    }),
    row("median pose NEES (3 dof)", "", |s| {
        Shown::Number(s.totals.median_pose_nees)
    }),
    row("mean NIS per observation (2 dof)", "", |s| {
        Shown::Number(s.totals.mean_nis_per_observation)
    }),
    row("median NIS per observation (2 dof)", "", |s| {
        Shown::Number(s.totals.median_nis_per_observation)
    }),
    row("observations used", "", |s| {
        Shown::count(s.totals.observations_used)
    }),
    row("observations rejected", "", |s| {
        Shown::count(s.totals.observations_rejected)
    }),
    row("steps with a bump", "", |s| Shown::count(s.totals.bumps)),
    row("waypoints given up", "", |s| {
        Shown::count(s.totals.waypoints_given_up)
    }),
];

/// The summary table of a Monte-Carlo study.
pub const MC_SUMMARY: &[Scalar<McSummary>] = &[
    row("runs", "", |s| Shown::count(s.runs)),
    row("confidence", "", |s| Shown::Number(Some(s.confidence))),
    row("base seed", "", |s| Shown::Integer(Some(s.base_seed))),
    row("pose ANEES (3 dof), mean over runs", "", |s| {
        Shown::Number(s.anees_pose)
    }),
    row("pose ANEES (3 dof), median over runs", "", |s| {
        Shown::Number(s.anees_pose_median)
    }),
    row("map ANEES per dof, mean over runs", "", |s| {
        Shown::Number(s.anees_map_per_dof)
    }),
    row("map ANEES per dof, median over runs", "", |s| {
        Shown::Number(s.anees_map_median_per_dof)
    }),
    row("NIS per dof, mean over runs", "", |s| {
        Shown::Number(s.mean_nis_per_dof)
    }),
    row("NIS per dof, median over runs", "", |s| {
        Shown::Number(s.median_nis_per_dof)
    }),
    row("position RMSE", "m", |s| Shown::Number(s.position_rmse_m)),
    row("heading RMSE", "rad", |s| Shown::Number(s.heading_rmse_rad)),
    row("runs with bumps", "", |s| Shown::count(s.runs_with_bumps)),
];

/// The summary table of a comparison (the compared filters and the controller follow).
pub const COMPARE_SUMMARY: &[Scalar<CompareSummary>] = &[
    row("source", "", |s| Shown::Text(&s.source)),
    row("runs per filter", "", |s| Shown::count(s.runs)),
    row("confidence", "", |s| Shown::Number(Some(s.confidence))),
    row("base seed", "", |s| Shown::Integer(Some(s.base_seed))),
];

/// The timing table of a run; times per step in µs.
pub const RUN_TIMING: &[Scalar<TimingReport>] = &[
    row("time per step without recording", "µs", |t| {
        Shown::Number(Some(t.step_s_without_recording * 1e6))
    }),
    row("time per step with recording", "µs", |t| {
        Shown::Number(Some(t.step_s_with_recording * 1e6))
    }),
    row("wall time of the run", "s", |t| {
        Shown::Number(Some(t.wall_s))
    }),
    row("recording enabled", "", |t| {
        Shown::Text(if t.recording_enabled { "true" } else { "false" })
    }),
];

/// The timing table of a Monte-Carlo study.
pub const MC_TIMING: &[Scalar<McTiming>] = &[
    row("wall time", "s", |t| Shown::Number(Some(t.seconds))),
    row("threads", "", |t| Shown::count(t.threads)),
    row("runs per second", "1/s", |t| {
        Shown::Number(Some(t.runs_per_second))
    }),
];

/// The timing table of a comparison (the time per step of each filter is in the comparison table).
pub const COMPARE_TIMING: &[Scalar<CompareTiming>] = &[
    row("wall time", "s", |t| Shown::Number(Some(t.seconds))),
    row("threads", "", |t| Shown::count(t.threads)),
];

/// A column of a table with a row per statistic or per filter: label, value, whether a share shown in per cent.
pub struct TableColumn<T> {
    pub label: &'static str,
    pub value: fn(&T) -> Shown<'_>,
    pub percent: bool,
}

const fn column<T>(
    label: &'static str,
    percent: bool,
    value: fn(&T) -> Shown<'_>,
) -> TableColumn<T> {
    TableColumn {
        label,
        value,
        percent,
    }
}

/// The verdict table of a Monte-Carlo study, a row per statistic (its name and verdict first and last).
pub const STATISTIC_COLUMNS: &[TableColumn<StatSummary>] = &[
    column("ANEES", false, |s| Shown::Number(s.anees)),
    column("median", false, |s| Shown::Number(s.anees_median)),
    column("per dof", false, |s| Shown::Number(s.anees_per_dof)),
    column("median per dof", false, |s| {
        Shown::Number(s.anees_median_per_dof)
    }),
    column("steps judged", false, |s| Shown::count(s.steps_judged)),
    column("inside", true, |s| Shown::Number(s.fraction_in_bounds)),
    column("above", true, |s| Shown::Number(s.fraction_above)),
    column("below", true, |s| Shown::Number(s.fraction_below)),
    column("steps missing runs", false, |s| {
        Shown::count(s.steps_with_missing_runs)
    }),
];

/// The comparison table, a row per filter (its name first, its time per step last).
pub const COMPARE_COLUMNS: &[TableColumn<CompareRow>] = &[
    column("pose ANEES", false, |r| Shown::Number(r.pose_anees)),
    column("median run", false, |r| {
        Shown::Number(r.pose_anees_median_run)
    }),
    column("inside bounds", true, |r| {
        Shown::Number(r.pose_fraction_in_bounds)
    }),
    column("above for good from step", false, |r| {
        Shown::Integer(r.pose_above_bounds_from_step)
    }),
    column("map NEES / dof", false, |r| {
        Shown::Number(r.map_nees_per_dof)
    }),
    column("NIS / dof", false, |r| Shown::Number(r.nis_per_dof)),
    column("position RMSE [m]", false, |r| {
        Shown::Number(r.position_rmse_m)
    }),
    column("heading RMSE [rad]", false, |r| {
        Shown::Number(r.heading_rmse_rad)
    }),
    column("landmark RMSE [m]", false, |r| {
        Shown::Number(r.landmark_rmse_m)
    }),
    column("aligned [m]", false, |r| {
        Shown::Number(r.landmark_rmse_aligned_m)
    }),
    column("map rotation [°]", false, |r| {
        Shown::Number(r.map_rotation_deg)
    }),
    column("runs bumped", false, |r| Shown::count(r.runs_with_bumps)),
    column("verdict", false, |r| Shown::Text(&r.verdict)),
];

/// The title of a statistic's panel.
pub fn statistic_title(s: Statistic) -> &'static str {
    match s {
        Statistic::PoseNees => "pose NEES (3 dof)",
        Statistic::PositionNees => "position NEES (2 dof)",
        Statistic::MapNees => "map NEES per dof",
        Statistic::Nis => "NIS per dof",
    }
}
