//! The study's result files' contents: `mc_summary.json` (per statistic and overall), `mc_timing.json`, a row of
//! `mc_runs.csv`.

pub use ekfslam_results::mc::{
    DivergedRunRow, DivergenceReport, McAssociation, McSummary, McTiming, RunRow, StatSummary,
    VerdictTests,
};

pub use ekfslam_eval::verdict::Verdict;

/// Seeds of bumped runs listed in `mc_summary.json` (all of them are in `mc_runs.csv`).
pub const BUMPED_SEEDS_LISTED: usize = 100;
