//! The comparison's result files' contents: `compare.json`, a line of `compare.csv`, `compare_timing.json`.

pub use ekfslam_results::compare::{
    CompareRow, CompareSummary, CompareTiming, FilterStatistics, FilterTiming,
};
