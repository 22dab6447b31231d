//! The verdict before [`StudyDesign::judge`](super::StudyDesign::judge): Student's t test of the runs' time
//! averages alone, kept only until its callers move to the new rule. It is blind to diverging runs: they inflate
//! the spread it divides by, so k catastrophic runs give t ≈ √k whatever their size.

use super::Verdict;
use super::bounds::{mean_and_standard_error, student_t};
use crate::stats::median;

/// The outcome of the t test of one statistic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TTestJudgement {
    /// Runs whose time average entered the test.
    pub runs: usize,
    /// Mean over runs of the per-run time average per dof (1 when consistent).
    pub mean_per_dof: Option<f64>,
    /// Median over runs of the same.
    pub median_per_dof: Option<f64>,
    /// Standard error of `mean_per_dof`, from the measured spread across runs.
    pub std_error: Option<f64>,
    /// Two-sided p-value of `mean = 1`.
    pub p_value: Option<f64>,
    /// The level the statistic was tested at (`alpha / k` in a family of `k`).
    pub level: f64,
    pub verdict: Verdict,
}

/// Tests `mean(per_run) = 1` at `level` (two-sided). `per_run[i]` is run i's time average of NEES/dof; `None` when
/// the run had no value at all. Runs lacking a value where others have one make the statistic
/// [`Verdict::Degenerate`] when `missing_is_degenerate`. [`Verdict::NoData`] below two runs.
#[deprecated(
    note = "blind to diverging runs (they inflate the spread it divides by): use StudyDesign, RunTracker and \
            StudyDesign::judge"
)]
pub fn judge(per_run: &[Option<f64>], level: f64, missing_is_degenerate: bool) -> TTestJudgement {
    let values: Vec<f64> = per_run.iter().flatten().copied().collect();
    let m = values.len();
    let none = TTestJudgement {
        runs: m,
        mean_per_dof: None,
        median_per_dof: None,
        std_error: None,
        p_value: None,
        level,
        verdict: Verdict::NoData,
    };
    if missing_is_degenerate && m > 0 && m < per_run.len() {
        return TTestJudgement {
            verdict: Verdict::Degenerate,
            ..none
        };
    }
    let (Some((mean, se)), Some((_, p))) = (mean_and_standard_error(&values), student_t(&values))
    else {
        return TTestJudgement {
            mean_per_dof: values.first().copied(),
            median_per_dof: values.first().copied(),
            ..none
        };
    };
    let verdict = if p >= level {
        Verdict::Consistent
    } else if mean > 1.0 {
        Verdict::Optimistic
    } else {
        Verdict::Pessimistic
    };
    TTestJudgement {
        runs: m,
        mean_per_dof: Some(mean),
        median_per_dof: Some(median(&values)),
        std_error: Some(se),
        p_value: Some(p),
        level,
        verdict,
    }
}

#[cfg(test)]
#[allow(deprecated)]
mod tests {
    use super::*;

    fn some(v: &[f64]) -> Vec<Option<f64>> {
        v.iter().copied().map(Some).collect()
    }

    #[test]
    fn the_old_rule_is_a_t_test_of_the_run_averages() {
        let j = judge(&some(&[1.0, 2.0, 3.0]), 0.05, true);
        assert!((j.p_value.unwrap() - (1.0 - (3.0f64 / 5.0).sqrt())).abs() < 1e-12);
        assert_eq!((j.runs, j.verdict), (3, Verdict::Consistent));
        assert_eq!(j.median_per_dof, Some(2.0));
        let v = vec![Some(1.0), None, Some(1.2)];
        assert_eq!(judge(&v, 0.05, true).verdict, Verdict::Degenerate);
        assert_eq!(judge(&[Some(3.0)], 0.05, true).verdict, Verdict::NoData);
        assert_eq!(
            judge(&some(&[1.5, 1.5]), 0.05, true).verdict,
            Verdict::Optimistic
        );
    }
}
