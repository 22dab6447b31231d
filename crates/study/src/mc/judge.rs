//! Each statistic judged (the verdict from `ekfslam-eval`, the per-step picture described), and the study's
//! summary.

use ekfslam_ekf as ekf;
use ekfslam_eval::verdict;
use ekfslam_harness::VERSION;
use ekfslam_harness::metrics::mean;
use ekfslam_scenario::RunConfig;

use super::accumulation::StudyTotals;
use super::exact::ExactSum;
use super::steps::{QuantileMode, SKETCH_RELATIVE_ACCURACY, StepTable};
use super::study::Study;
use super::summary::{McSummary, StatSummary, Statistic, Verdict, verdict_rule};

/// One step of a statistic with a value: the average across runs and its bounds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JudgedStep {
    pub step: u64,
    pub mean: f64,
    pub lo: f64,
    pub hi: f64,
    /// Median over the runs, in the unit of `mean`.
    pub median: Option<f64>,
    /// Mean dof per contributing run.
    pub dof_per_run: f64,
}

/// One statistic judged: the verdict from the per-run averages ([`verdict_rule`]), the per-step picture described.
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

pub(crate) fn summarise(
    s: &RunConfig,
    req: &Study,
    base: u64,
    totals: &mut StudyTotals,
    table: &StepTable,
) -> McSummary {
    let averages = Statistic::ALL.map(|st| {
        totals
            .averages
            .iter()
            .map(|a| a[st.index()])
            .collect::<Vec<_>>()
    });
    let with_data = averages
        .iter()
        .filter(|a| a.iter().any(Option::is_some))
        .count();
    let level = verdict::family_level(1.0 - req.confidence, with_data);
    let statistics: Vec<StatSummary> = Statistic::ALL
        .iter()
        .zip(&averages)
        .map(|(st, a)| {
            judge(
                *st,
                &table.judged(*st),
                table.steps_with_missing_runs(*st),
                a,
                level,
            )
        })
        .collect();
    let verdict = verdict::overall(&statistics.iter().map(|s| s.verdict).collect::<Vec<_>>());
    let get = |st: Statistic| &statistics[st.index()];
    let rms = |(sum, n): &(ExactSum, usize)| (*n > 0).then(|| (sum.value() / *n as f64).sqrt());
    let ([ax, ay], n) = &totals.landmark_abs;
    let mae = (*n > 0).then(|| [ax.value() / *n as f64, ay.value() / *n as f64]);
    let (lo, hi) =
        ekf::nees::average_bounds(3.0 * req.runs as f64, req.runs.max(1), req.confidence);
    McSummary {
        scenario: s.name.clone(),
        runs: req.runs,
        confidence: req.confidence,
        base_seed: base,
        dof: 3,
        bounds: [lo, hi],
        anees_pose: get(Statistic::PoseNees).anees,
        anees_pose_median: get(Statistic::PoseNees).anees_median,
        anees_position: get(Statistic::PositionNees).anees,
        anees_position_median: get(Statistic::PositionNees).anees_median,
        anees_map_per_dof: get(Statistic::MapNees).anees_per_dof,
        anees_map_median_per_dof: get(Statistic::MapNees).anees_median_per_dof,
        mean_nis_per_dof: get(Statistic::Nis).anees_per_dof,
        median_nis_per_dof: get(Statistic::Nis).anees_median_per_dof,
        fraction_in_bounds: get(Statistic::PoseNees).fraction_in_bounds,
        verdict,
        rule: verdict_rule(req.confidence),
        quantiles: table.mode,
        quantile_relative_accuracy: (table.mode == QuantileMode::Sketch)
            .then_some(SKETCH_RELATIVE_ACCURACY),
        position_rmse_m: rms(&totals.position_sq),
        heading_rmse_rad: rms(&totals.heading_sq),
        landmark_mae_m: mae,
        runs_with_bumps: totals.runs_with_bumps,
        bumped_seeds: totals.bumped_seeds.clone(),
        association: totals.association.summary(&statistics, level),
        statistics,
        version: VERSION,
    }
}
