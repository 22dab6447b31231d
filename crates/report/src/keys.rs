//! Every file name, JSON key and CSV column the report reads, in one place: a renamed key is one edit here. Keys
//! name their unit where it could be read two ways (`…_per_dof`, `…_per_observation`).

/// Files of a single run folder.
pub const SUMMARY: &str = "summary.json";
pub const STEPS: &str = "steps.csv";
pub const TIMING: &str = "timing.json";
/// Optional: per-landmark truth, estimate and covariance. Columns in [`landmarks`].
pub const LANDMARKS: &str = "landmarks.csv";

/// Files of a Monte-Carlo folder.
pub const MC_SUMMARY: &str = "mc_summary.json";
pub const MC_STEPS: &str = "mc_steps.csv";
pub const MC_TIMING: &str = "mc_timing.json";

/// Files of a comparison folder (`ekfslam compare --out`).
pub const COMPARE: &str = "compare.json";
pub const COMPARE_TIMING: &str = "compare_timing.json";

/// A compared filter's per-step statistics over its runs, in the columns of `mc_steps.csv` ([`mc_steps`]).
pub fn compare_steps(filter: &str) -> String {
    format!("compare_steps_{filter}.csv")
}

/// A compared filter's final map in run 0, in the columns of `landmarks.csv` ([`landmarks`]); empty when the
/// filter mapped no landmark.
pub fn compare_landmarks(filter: &str) -> String {
    format!("compare_landmarks_{filter}.csv")
}

/// In every kind of folder: the resolved scenario.
pub const SCENARIO: &str = "scenario.toml";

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

/// `summary.json` of a single run.
pub mod summary {
    pub const SCENARIO: &str = "scenario";
    pub const SEED: &str = "seed";
    pub const SOURCE: &str = "source";
    pub const LANDMARKS: &str = "landmarks";
    pub const LANDMARK_ID: &str = "id";
    pub const LANDMARK_X: &str = "x";
    pub const LANDMARK_Y: &str = "y";
    pub const LANDMARK_ERROR: &str = "error_m";
    pub const NOTES: &str = "dataset_notes";
    /// Numbers shown in the summary table: key, label, unit.
    pub const SCALARS: &[(&str, &str, &str)] = &[
        ("steps", "steps", ""),
        ("pose_rmse_m", "position RMSE", "m"),
        ("heading_rmse_rad", "heading RMSE", "rad"),
        ("landmark_rmse_m", "landmark RMSE", "m"),
        ("landmarks_mapped", "landmarks mapped", ""),
        ("final_pose_nees", "final pose NEES (3 dof)", ""),
        ("mean_pose_nees", "mean pose NEES (3 dof)", ""),
        ("median_pose_nees", "median pose NEES (3 dof)", ""),
        (
            "mean_nis_per_observation",
            "mean NIS per observation (2 dof)",
            "",
        ),
        (
            "median_nis_per_observation",
            "median NIS per observation (2 dof)",
            "",
        ),
        ("observations_used", "observations used", ""),
        ("observations_rejected", "observations rejected", ""),
        ("bumps", "steps with a bump", ""),
        ("waypoints_given_up", "waypoints given up", ""),
    ];
}

/// `steps.csv` of a single run.
pub mod steps {
    pub const STEP: &str = "step";
    pub const TRUE_X: &str = "true_x";
    pub const TRUE_Y: &str = "true_y";
    pub const EST_X: &str = "est_x";
    pub const EST_Y: &str = "est_y";
    pub const SIGMA_X: &str = "sigma_x";
    pub const SIGMA_Y: &str = "sigma_y";
    pub const SIGMA_THETA: &str = "sigma_theta";
    /// Signed, wrapped to (−π, π].
    pub const HEADING_ERROR: &str = "heading_error";
    pub const POSE_NEES: &str = "pose_nees";
    pub const POSITION_NEES: &str = "position_nees";
    pub const MAP_NEES: &str = "map_nees";
    pub const MAP_DOF: &str = "map_dof";
    pub const NIS: &str = "nis";
    pub const NIS_DOF: &str = "nis_dof";
}

/// `landmarks.csv` (optional; not written by the harness yet).
pub mod landmarks {
    pub const ID: &str = "id";
    pub const TRUE_X: &str = "true_x";
    pub const TRUE_Y: &str = "true_y";
    pub const EST_X: &str = "est_x";
    pub const EST_Y: &str = "est_y";
    pub const COV_XX: &str = "cov_xx";
    pub const COV_XY: &str = "cov_xy";
    pub const COV_YY: &str = "cov_yy";
}

/// `mc_summary.json`.
pub mod mc_summary {
    pub const SCENARIO: &str = "scenario";
    pub const RUNS: &str = "runs";
    pub const CONFIDENCE: &str = "confidence";
    pub const BASE_SEED: &str = "base_seed";
    pub const VERDICT: &str = "verdict";
    pub const RULE: &str = "rule";
    pub const STATISTICS: &str = "statistics";
    pub const STATISTIC: &str = "statistic";
    pub const BUMPED_SEEDS: &str = "bumped_seeds";
    /// Columns of the verdict table, one row per entry of `statistics`: key, label, shown as a percentage.
    pub const STATISTIC_COLUMNS: &[(&str, &str, bool)] = &[
        ("anees", "ANEES", false),
        ("anees_median", "median", false),
        ("anees_per_dof", "per dof", false),
        ("anees_median_per_dof", "median per dof", false),
        ("steps_judged", "steps judged", false),
        ("fraction_in_bounds", "inside", true),
        ("fraction_above", "above", true),
        ("fraction_below", "below", true),
        ("steps_with_missing_runs", "steps missing runs", false),
    ];
    pub const STATISTIC_VERDICT: &str = "verdict";
    /// Numbers shown in the summary table: key, label, unit.
    pub const SCALARS: &[(&str, &str, &str)] = &[
        ("runs", "runs", ""),
        ("confidence", "confidence", ""),
        ("base_seed", "base seed", ""),
        ("anees_pose", "pose ANEES (3 dof), mean over runs", ""),
        (
            "anees_pose_median",
            "pose ANEES (3 dof), median over runs",
            "",
        ),
        ("anees_map_per_dof", "map ANEES per dof, mean over runs", ""),
        (
            "anees_map_median_per_dof",
            "map ANEES per dof, median over runs",
            "",
        ),
        ("mean_nis_per_dof", "NIS per dof, mean over runs", ""),
        ("median_nis_per_dof", "NIS per dof, median over runs", ""),
        ("position_rmse_m", "position RMSE", "m"),
        ("heading_rmse_rad", "heading RMSE", "rad"),
        ("runs_with_bumps", "runs with bumps", ""),
    ];
}

/// `mc_steps.csv`: per step, the mean over the runs of each statistic, its χ² bounds, and the total dof over runs.
pub mod mc_steps {
    pub const STEP: &str = "step";
    pub const RUNS: &str = "runs";
    pub const POSITION_RMSE: &str = "position_rmse_m";
    pub const HEADING_RMSE: &str = "heading_rmse_rad";

    /// The columns of one statistic. `median`, `p05` and `p95` are quantiles over the runs in the unit of `mean`
    /// (exact or sketched: `quantiles` in `mc_summary.json`); they are drawn when present.
    pub struct Statistic {
        pub title: &'static str,
        pub mean: &'static str,
        pub dof: &'static str,
        pub lo: &'static str,
        pub hi: &'static str,
        pub median: &'static str,
        pub p05: &'static str,
        pub p95: &'static str,
        /// Plot per degree of freedom (the dof changes along the run: the map grows, the observations vary).
        pub per_dof: bool,
        /// Only steps with an update have a value (the NIS): drawn joined across the steps without one, which a
        /// single run of a data set has more of than steps with.
        pub sparse: bool,
    }

    pub const STATISTICS: [Statistic; 4] = [
        Statistic {
            title: "pose NEES (3 dof)",
            mean: "pose_mean",
            dof: "pose_dof",
            lo: "pose_lo",
            hi: "pose_hi",
            median: "pose_median",
            p05: "pose_p05",
            p95: "pose_p95",
            per_dof: false,
            sparse: false,
        },
        Statistic {
            title: "position NEES (2 dof)",
            mean: "position_mean",
            dof: "position_dof",
            lo: "position_lo",
            hi: "position_hi",
            median: "position_median",
            p05: "position_p05",
            p95: "position_p95",
            per_dof: false,
            sparse: false,
        },
        Statistic {
            title: "map NEES per dof",
            mean: "map_mean",
            dof: "map_dof",
            lo: "map_lo",
            hi: "map_hi",
            median: "map_median",
            p05: "map_p05",
            p95: "map_p95",
            per_dof: true,
            sparse: false,
        },
        Statistic {
            title: "NIS per dof",
            mean: "nis_mean",
            dof: "nis_dof",
            lo: "nis_lo",
            hi: "nis_hi",
            median: "nis_median",
            p05: "nis_p05",
            p95: "nis_p95",
            per_dof: true,
            sparse: true,
        },
    ];
}

/// `compare.json`.
pub mod compare {
    pub const SCENARIO: &str = "scenario";
    pub const SOURCE: &str = "source";
    pub const CONTROLLER: &str = "controller";
    pub const RUNS: &str = "runs";
    pub const CONFIDENCE: &str = "confidence";
    pub const BASE_SEED: &str = "base_seed";
    pub const SEEDS: &str = "seeds";
    /// One object per filter, in the order compared.
    pub const ROWS: &str = "rows";
    pub const FILTER: &str = "filter";
    pub const POSE_BOUNDS_LO: &str = "pose_bounds_lo";
    pub const POSE_BOUNDS_HI: &str = "pose_bounds_hi";

    /// How a column of the comparison table is shown.
    #[derive(Clone, Copy, PartialEq, Eq)]
    pub enum Show {
        Number,
        /// A share, shown in per cent.
        Percent,
        /// As written (a name, a step number); "—" when absent, as for every column.
        Text,
    }

    /// Columns of the comparison table from each row: key, label, how shown.
    pub const ROW_COLUMNS: &[(&str, &str, Show)] = &[
        ("pose_anees", "pose ANEES", Show::Number),
        ("pose_anees_median_run", "median run", Show::Number),
        ("pose_fraction_in_bounds", "inside bounds", Show::Percent),
        (
            "pose_above_bounds_from_step",
            "above for good from step",
            Show::Text,
        ),
        ("map_nees_per_dof", "map NEES / dof", Show::Number),
        ("nis_per_dof", "NIS / dof", Show::Number),
        ("position_rmse_m", "position RMSE [m]", Show::Number),
        ("heading_rmse_rad", "heading RMSE [rad]", Show::Number),
        ("landmark_rmse_m", "landmark RMSE [m]", Show::Number),
        ("landmark_rmse_aligned_m", "aligned [m]", Show::Number),
        ("map_rotation_deg", "map rotation [°]", Show::Number),
        ("runs_with_bumps", "runs bumped", Show::Number),
        ("verdict", "verdict", Show::Text),
    ];
}

/// `compare_timing.json`: per filter (key `filters`, each with `filter`), the compute time per step.
pub mod compare_timing {
    pub const FILTERS: &str = "filters";
    pub const FILTER: &str = "filter";
    pub const SECONDS_PER_STEP: &str = "seconds_per_step";
}

/// `timing.json` / `mc_timing.json` / `compare_timing.json`: key, label, unit, scale applied before printing.
pub const TIMING_SCALARS: &[(&str, &str, &str, f64)] = &[
    (
        "step_s_without_recording",
        "time per step without recording",
        "µs",
        1e6,
    ),
    (
        "step_s_with_recording",
        "time per step with recording",
        "µs",
        1e6,
    ),
    ("wall_s", "wall time of the run", "s", 1.0),
    ("seconds", "wall time", "s", 1.0),
    ("threads", "threads", "", 1.0),
    ("runs_per_second", "runs per second", "1/s", 1.0),
];
