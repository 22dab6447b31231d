//! One statistic judged: the verdict from `ekfslam-eval`, the per-step picture described.

use ekfslam_eval::verdict;
use ekfslam_harness::metrics::mean;

use super::statistic::{JudgedStep, Statistic};
use super::summary::{StatSummary, Verdict};

/// One statistic judged: the verdict from the per-run averages ([`super::verdict_rule`]), the per-step picture described.
pub fn judge(
    statistic: Statistic,
    judged: &[JudgedStep],
    steps_with_missing_runs: usize,
    run_averages: &[Option<f64>],
    level: f64,
) -> StatSummary {
    let n = judged.len();
    let frac = |c: usize| (n > 0).then(|| c as f64 / n as f64);
    let inside = judged
        .iter()
        .filter(|j| j.mean >= j.lo && j.mean <= j.hi)
        .count();
    let above = judged.iter().filter(|j| j.mean > j.hi).count();
    let below = judged.iter().filter(|j| j.mean < j.lo).count();
    let trailing_above = judged.iter().rev().take_while(|j| j.mean > j.hi).count();
    let stays_above_from_step = (trailing_above > 0).then(|| judged[n - trailing_above].step);
    let test = verdict::judge(run_averages, level, false);
    let verdict = if steps_with_missing_runs > 0 {
        Verdict::Degenerate
    } else {
        test.verdict
    };
    let medians = || {
        judged
            .iter()
            .filter_map(|j| Some((j.median?, j.dof_per_run)))
    };
    StatSummary {
        statistic,
        anees: mean(judged.iter().map(|j| j.mean)),
        anees_median: mean(medians().map(|(m, _)| m)),
        anees_per_dof: mean(judged.iter().map(|j| j.mean / j.dof_per_run)),
        anees_median_per_dof: mean(medians().map(|(m, d)| m / d)),
        steps_judged: n,
        fraction_in_bounds: frac(inside),
        fraction_above: frac(above),
        fraction_below: frac(below),
        stays_above_from_step,
        steps_with_missing_runs,
        runs_judged: test.runs,
        run_average_per_dof: test.mean_per_dof,
        run_average_per_dof_median: test.median_per_dof,
        std_error: test.std_error,
        p_value: test.p_value,
        level,
        verdict,
    }
}
