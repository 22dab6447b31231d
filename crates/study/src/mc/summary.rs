//! The study's result files' contents: `mc_summary.json` (per statistic and overall), `mc_timing.json`, a row of
//! `mc_runs.csv`.

pub use ekfslam_results::mc::{McAssociation, McSummary, McTiming, RunRow, StatSummary};

pub use ekfslam_eval::verdict::Verdict;

/// Seeds of bumped runs listed in `mc_summary.json` (all of them are in `mc_runs.csv`).
pub const BUMPED_SEEDS_LISTED: usize = 100;

/// The rule, printed with every verdict.
pub fn verdict_rule(confidence: f64) -> String {
    format!(
        "each run's time average of the statistic per dof is 1 for a consistent filter, whatever the correlation \
         between its steps; a two-sided Student-t test of the mean of these M per-run averages against 1 (their \
         spread measured across runs) at level α/k, for the k statistics with data (α = {:.2}, Bonferroni: the \
         overall verdict calls a consistent filter inconsistent with probability at most α): consistent when not \
         rejected, else optimistic (mean above 1) or pessimistic (below); degenerate when some runs lack a value \
         where others have one (pose and position NEES at any step; map NEES and NIS where a factorisation failed); \
         overall: consistent when every statistic with data is, else degenerate or optimistic if any is, else \
         pessimistic. The per-step {:.0} % bounds are shown, not judged.",
        1.0 - confidence,
        100.0 * confidence
    )
}
