//! One statistic judged: the verdict from `ekfslam-eval` (its tests on the runs' samples), the per-step picture
//! described beside it.

use ekfslam_eval::verdict::Judgement;
use ekfslam_harness::metrics::mean;

use super::statistic::{JudgedStep, Statistic};
use super::summary::{DivergedRunRow, DivergenceReport, StatSummary, Verdict, VerdictTests};

/// One statistic's summary: the `judgement` of its runs' samples, with each diverged run named by its index and
/// seed (`run_of` maps a sample's index to them), and the per-step averages against their bounds described
/// (`judged`; a picture of when a filter leaves its bounds, not the verdict). Steps where some live runs lacked a
/// value the statistic always has make it degenerate.
pub fn judge(
    statistic: Statistic,
    judged: &[JudgedStep],
    steps_with_missing_runs: usize,
    judgement: Judgement,
    run_of: impl Fn(usize) -> (usize, u64),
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
    let (verdict, reason) = if steps_with_missing_runs > 0 {
        (
            Verdict::Degenerate,
            format!(
                "degenerate: at {steps_with_missing_runs} step(s) some runs had no value where the statistic is \
                 always defined"
            ),
        )
    } else {
        (judgement.verdict, judgement.reason)
    };
    let medians = || {
        judged
            .iter()
            .filter_map(|j| Some((j.median?, j.dof_per_run)))
    };
    let d = judgement.divergence;
    let (anees, anees_per_dof) = time_averages(judged);
    StatSummary {
        statistic,
        anees,
        anees_median: mean(medians().map(|(m, _)| m)),
        anees_per_dof,
        anees_median_per_dof: mean(medians().map(|(m, d)| m / d)),
        steps_judged: n,
        fraction_in_bounds: frac(inside),
        fraction_above: frac(above),
        fraction_below: frac(below),
        stays_above_from_step,
        steps_with_missing_runs,
        runs_judged: judgement.runs,
        run_average_per_dof: judgement.mean_per_dof,
        run_average_per_dof_median: judgement.median_per_dof,
        std_error: judgement.std_error,
        bounded_std_error: judgement.bounded_std_error,
        p_value: judgement.mean_test.map(|t| t.p_value),
        level: judgement.level,
        verdict,
        reason,
        tests: VerdictTests {
            mean: judgement.mean_test,
            bounded_mean: judgement.bounded_mean_test,
            spread: judgement.spread_test,
        },
        divergence: DivergenceReport {
            min_streak: d.min_streak,
            step_level: d.step_level,
            level: d.level,
            runs: d
                .runs
                .iter()
                .map(|r| {
                    let (run, seed) = run_of(r.run);
                    DivergedRunRow {
                        run,
                        seed,
                        from_step: r.from_step,
                        longest_streak: r.longest_streak,
                    }
                })
                .collect(),
        },
        windows: judgement.windows,
        first_optimistic_window: judgement.first_optimistic_window,
        power: judgement.power,
    }
}

/// The time averages of a statistic's per-step mean over runs: in its own unit (ANEES), and per dof.
pub(crate) fn time_averages(judged: &[JudgedStep]) -> (Option<f64>, Option<f64>) {
    (
        mean(judged.iter().map(|j| j.mean)),
        mean(judged.iter().map(|j| j.mean / j.dof_per_run)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use ekfslam_eval::verdict::{RunTracker, StudyDesign};

    /// `n` steps with the per-step mean at `value` against bounds [1, 2].
    fn steps(values: &[f64]) -> Vec<JudgedStep> {
        values
            .iter()
            .enumerate()
            .map(|(i, &mean)| JudgedStep {
                step: i as u64 + 1,
                mean,
                lo: 1.0,
                hi: 2.0,
                median: Some(mean),
                dof_per_run: 3.0,
            })
            .collect()
    }

    /// The judgement of `runs` runs of 100 steps of a 3-dof NEES whose run i has the value `value(i)` at every step.
    fn judgement(runs: usize, value: impl Fn(usize) -> f64) -> Judgement {
        let design = StudyDesign::new(runs, 100, 0.95, 1).unwrap();
        let samples: Vec<_> = (0..runs)
            .map(|i| {
                let mut t = RunTracker::new(&design);
                for k in 1..=100 {
                    t.push(k, 3.0 * value(i), 3).unwrap();
                }
                t.finish()
            })
            .collect();
        design.judge(&samples, false).unwrap()
    }

    /// Before: the test divided by the spread it measured, so a study whose runs sat far above their bounds at every
    /// step (a few catastrophic runs) was called consistent. One run in 30 at 100× its NEES is optimistic now, its
    /// run named by index and seed, and the per-step picture is described beside the verdict.
    #[test]
    fn a_study_above_its_bound_at_every_step_because_one_run_diverged_is_optimistic_and_names_the_run()
     {
        let j = judgement(30, |i| if i == 17 { 100.0 } else { 1.0 });
        let s = judge(Statistic::PoseNees, &steps(&[13.0; 100]), 0, j, |i| {
            (i, 1000 + i as u64)
        });
        assert_eq!(s.verdict, Verdict::Optimistic, "{}", s.reason);
        assert_eq!(s.fraction_above, Some(1.0));
        assert_eq!(s.stays_above_from_step, Some(1));
        let diverged: Vec<(usize, u64)> =
            s.divergence.runs.iter().map(|r| (r.run, r.seed)).collect();
        assert_eq!(diverged, [(17, 1017)], "{}", s.reason);
        assert!(s.reason.contains("17"), "{}", s.reason);
    }

    #[test]
    fn missing_values_where_the_statistic_is_always_defined_make_it_degenerate() {
        let s = judge(
            Statistic::PoseNees,
            &steps(&[1.5; 10]),
            1,
            judgement(20, |_| 1.0),
            |i| (i, 0),
        );
        assert_eq!(s.verdict, Verdict::Degenerate);
        assert!(s.reason.starts_with("degenerate"), "{}", s.reason);
        let s = judge(
            Statistic::PoseNees,
            &steps(&[1.5, 1.5]),
            0,
            judgement(20, |_| 1.0),
            |i| (i, 0),
        );
        assert_eq!(s.anees, Some(1.5));
        assert_eq!(s.anees_per_dof, Some(0.5));
        assert!(s.divergence.runs.is_empty());
    }
}
