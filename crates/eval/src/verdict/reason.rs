//! The verdict of a statistic in words: the one-line reason of a judgement, and the rule in one paragraph.

use super::design::StudyDesign;
use super::judgement::{Judgement, Power, TestOutcome};
use super::{
    POWER_EFFECT, POWER_TARGET, SHARE_BOUNDED_MEAN, SHARE_DIVERGENCE, SHARE_MEAN, SHARE_SPREAD,
    SHARE_WINDOWS, Verdict, WINDOWS,
};

impl StudyDesign {
    /// The rule, in one paragraph with this study's numbers, to print with every verdict.
    pub fn rule(&self) -> String {
        let pc = |share: f64| format!("{:.0} %", 100.0 * share);
        format!(
            "each run's time average of the statistic per dof (1 for a consistent filter) and its averages over \
             {WINDOWS} windows of the study's {} steps; each statistic is judged at α/k = {:.4} (α = {:.2}, k = {} \
             statistics, Bonferroni: the overall verdict calls a consistent filter inconsistent with probability \
             at most α), shared by five tests: the t test, corrected for skewness, of the mean of the runs' \
             averages against 1 ({}); a Chernoff bound on that mean that holds whatever the correlation between \
             steps ({}); the same for their spread around 1 ({}); divergence, a run staying above its χ² \
             threshold at level {:.1e} for {} consecutive values ({}); the t test in each window ({} in all). \
             Optimistic when any test finds the NEES too high (a diverged run, a mean, spread or window above 1), \
             else pessimistic when any finds it too low, else consistent when the t test had {} power against a \
             {} NEES error, else inconclusive; degenerate when some runs lack a value others have. Overall: \
             consistent when every statistic with data is, else the first of degenerate, optimistic, \
             pessimistic, inconclusive that any statistic is.",
            self.steps(),
            self.statistic_level(),
            1.0 - self.confidence(),
            self.statistics(),
            pc(SHARE_MEAN),
            pc(SHARE_BOUNDED_MEAN),
            pc(SHARE_SPREAD),
            self.step_level(),
            self.min_streak(),
            pc(SHARE_DIVERGENCE),
            pc(SHARE_WINDOWS),
            pc(POWER_TARGET),
            pc(POWER_EFFECT),
        )
    }
}

/// The verdict and its reason when a test rejects: the first finding that explains it.
pub(super) fn finding(j: &Judgement, steps: u64) -> Option<(Verdict, String)> {
    let mean = j.mean_per_dof.unwrap_or(f64::NAN);
    let m = j.runs;
    let in_windows = |v: Verdict| -> Vec<usize> {
        j.windows
            .iter()
            .filter(|w| w.test.is_some_and(|t| t.verdict == v))
            .map(|w| w.window)
            .collect()
    };
    let (optimistic_windows, pessimistic_windows) = (
        in_windows(Verdict::Optimistic),
        in_windows(Verdict::Pessimistic),
    );
    let rejected = |t: &Option<TestOutcome>, v: Verdict| t.is_some_and(|t| t.verdict == v);
    for direction in [Verdict::Optimistic, Verdict::Pessimistic] {
        let name = direction.name();
        if direction == Verdict::Optimistic && !j.divergence.runs.is_empty() {
            let runs: Vec<usize> = j.divergence.runs.iter().map(|r| r.run).collect();
            return Some((
                direction,
                format!(
                    "optimistic: {} of {m} runs diverged (run{} {})",
                    runs.len(),
                    if runs.len() == 1 { "" } else { "s" },
                    list(&runs)
                ),
            ));
        }
        if rejected(&j.mean_test, direction) {
            let p = j.mean_test.map_or(f64::NAN, |t| t.p_value);
            return Some((
                direction,
                format!(
                    "{name}: mean {mean:.3} per dof over {m} runs, t test p = {}",
                    p_text(p)
                ),
            ));
        }
        if rejected(&j.bounded_mean_test, direction) {
            let p = j.bounded_mean_test.map_or(f64::NAN, |t| t.p_value);
            return Some((
                direction,
                format!(
                    "{name}: mean {mean:.3} per dof over {m} runs, beyond what any correlation between steps \
                     allows (p ≤ {})",
                    p_text(p)
                ),
            ));
        }
        if rejected(&j.spread_test, direction) {
            let t = j.spread_test.map_or(f64::NAN, |t| t.statistic);
            let p = j.spread_test.map_or(f64::NAN, |t| t.p_value);
            return Some((
                direction,
                format!(
                    "{name}: the runs' averages lie {t:.2} times farther from 1 than a consistent filter's can on \
                     average (p ≤ {})",
                    p_text(p)
                ),
            ));
        }
        let (these, others) = match direction {
            Verdict::Optimistic => (&optimistic_windows, &pessimistic_windows),
            _ => (&pessimistic_windows, &optimistic_windows),
        };
        if !these.is_empty() {
            let mut reason = match (direction, j.first_optimistic_window) {
                (Verdict::Optimistic, Some(w)) => {
                    let from = j.windows[w - 1].first_step;
                    format!("optimistic from window {w} of {WINDOWS} on (steps {from}–{steps})")
                }
                _ => format!(
                    "{name} in window{} {} of {WINDOWS}",
                    plural(these),
                    list(these)
                ),
            };
            if !others.is_empty() {
                let other = if direction == Verdict::Optimistic {
                    "pessimistic"
                } else {
                    "optimistic"
                };
                reason += &format!("; {other} in window{} {}", plural(others), list(others));
            }
            return Some((direction, reason));
        }
    }
    None
}

/// The verdict and its reason when no test rejects: consistent if the study had the power to see the error.
pub(super) fn without_finding(power: Power, m: usize, mean: f64) -> (Verdict, String) {
    let percent = |p: f64| format!("{:.0} %", 100.0 * p);
    let error = format!("a {:.0} % NEES error", 100.0 * power.effect);
    if power.power >= power.target {
        return (
            Verdict::Consistent,
            format!(
                "consistent: mean {mean:.3} per dof over {m} runs, no test rejects; {} power against {error}",
                percent(power.power)
            ),
        );
    }
    let settle = match power.runs_needed {
        Some(n) => format!("about {n} would settle it"),
        None => "no number of runs would at this spread".into(),
    };
    let given = if m == 1 {
        "1 run measures no spread".to_string()
    } else {
        format!(
            "{m} runs give {} power against {error}",
            percent(power.power)
        )
    };
    (
        Verdict::Inconclusive,
        format!("inconclusive: {given}; {settle}"),
    )
}

/// "17, 141", the first eight and "…" after.
fn list(items: &[usize]) -> String {
    let mut text: Vec<String> = items.iter().take(8).map(|i| i.to_string()).collect();
    if items.len() > 8 {
        text.push("…".into());
    }
    text.join(", ")
}

fn plural(items: &[usize]) -> &'static str {
    if items.len() == 1 { "" } else { "s" }
}

fn p_text(p: f64) -> String {
    if p < 1e-3 {
        format!("{p:.1e}")
    } else {
        format!("{p:.3}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rule_states_this_studys_numbers() {
        let d = StudyDesign::new(200, 2500, 0.95, 4).unwrap();
        let rule = d.rule();
        for part in [
            "2500 steps",
            "α/k = 0.0125 (α = 0.05, k = 4",
            "level 6.3e-8 for 25 consecutive values",
            "80 % power against a 30 % NEES error",
        ] {
            assert!(rule.contains(part), "{part}: {rule}");
        }
    }

    #[test]
    fn lists_are_cut_after_eight() {
        assert_eq!(list(&[17, 141]), "17, 141");
        assert_eq!(
            list(&(0..10).collect::<Vec<_>>()),
            "0, 1, 2, 3, 4, 5, 6, 7, …"
        );
        assert_eq!(p_text(0.0123), "0.012");
        assert_eq!(p_text(2.5e-9), "2.5e-9");
    }
}
