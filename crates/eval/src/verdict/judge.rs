//! Judging one statistic from its runs' samples: the five tests and the power rule (the rule is in the module
//! documentation of `verdict`; the wording of the verdict's reason is in `reason`).

use std::collections::BTreeMap;

use statrs::distribution::{ChiSquared, ContinuousCDF};

use super::bounds::{
    bounded_mean_tails, corrected_t, mean_abs_deviation, mean_and_standard_error, power,
    runs_needed, spread_tail,
};
use super::design::StudyDesign;
use super::judgement::{DivergedRun, Divergence, Judgement, Power, TestOutcome, WindowJudgement};
use super::reason::{finding, without_finding};
use super::tracker::RunSample;
use super::{
    POWER_EFFECT, POWER_SPREAD_CONFIDENCE, POWER_TARGET, SHARE_BOUNDED_MEAN, SHARE_DIVERGENCE,
    SHARE_MEAN, SHARE_SPREAD, SHARE_WINDOWS, Verdict, WINDOWS,
};
use crate::error::EvalError;
use crate::stats::median;

impl StudyDesign {
    /// Judges one statistic from the runs' samples, in run order: `samples[i]` is run i's, `None` when the run had
    /// no value. Runs lacking a value where others have one make the statistic [`Verdict::Degenerate`] when
    /// `missing_is_degenerate` (the pose and position NEES are defined at every step of a sound run; a map NEES or
    /// NIS may be absent from a run that never mapped or never observed). Deterministic: the same samples in the
    /// same order give the same bits.
    ///
    /// Errors: more samples than the design's runs; a sample with non-finite or impossible numbers, or tracked
    /// under another design (its divergence rule would not be this study's).
    pub fn judge(
        &self,
        samples: &[Option<RunSample>],
        missing_is_degenerate: bool,
    ) -> Result<Judgement, EvalError> {
        if samples.len() > self.runs() {
            return Err(EvalError::InvalidParameter {
                name: "samples judged",
                value: samples.len() as f64,
                valid: "at most the study design's runs",
            });
        }
        let present: Vec<(usize, &RunSample)> = samples
            .iter()
            .enumerate()
            .filter_map(|(i, s)| Some((i, s.as_ref()?)))
            .collect();
        for &(i, s) in &present {
            self.check(i, s)?;
        }
        let level = self.statistic_level();
        let m = present.len();
        let mut j = Judgement {
            verdict: Verdict::NoData,
            reason: "no data: no run has a value".into(),
            level,
            runs: m,
            mean_per_dof: None,
            median_per_dof: None,
            std_error: None,
            bounded_std_error: None,
            mean_test: None,
            bounded_mean_test: None,
            spread_test: None,
            divergence: Divergence {
                min_streak: self.min_streak(),
                step_level: self.step_level(),
                level: SHARE_DIVERGENCE * level,
                runs: Vec::new(),
            },
            windows: Vec::new(),
            first_optimistic_window: None,
            power: None,
        };
        if m == 0 {
            return Ok(j);
        }
        if missing_is_degenerate && m < samples.len() {
            j.verdict = Verdict::Degenerate;
            j.reason = format!(
                "degenerate: {} of {} runs have no value where the others have one",
                samples.len() - m,
                samples.len()
            );
            return Ok(j);
        }
        let a: Vec<f64> = present.iter().map(|(_, s)| s.mean).collect();
        let mean = a.iter().sum::<f64>() / m as f64;
        let bounded_se = present
            .iter()
            .map(|(_, s)| s.bound_sd.powi(2))
            .sum::<f64>()
            .sqrt()
            / m as f64;
        let measured = mean_and_standard_error(&a);
        j.mean_per_dof = Some(mean);
        j.median_per_dof = Some(median(&a));
        j.std_error = measured.map(|(_, se)| se);
        j.bounded_std_error = Some(bounded_se);

        let t_level = SHARE_MEAN * level;
        j.mean_test = corrected_t(&a).map(|(t, p)| outcome(t, p, t_level, mean));
        let dofs = dof_counts(&present);
        let (upper, lower) = bounded_mean_tails(a.iter().sum(), &dofs);
        j.bounded_mean_test = Some(outcome(
            (mean - 1.0) / bounded_se,
            (2.0 * upper.min(lower)).min(1.0),
            SHARE_BOUNDED_MEAN * level,
            mean,
        ));
        let deviation = a.iter().map(|v| (v - 1.0).abs()).sum::<f64>();
        let expected = present
            .iter()
            .map(|(_, s)| mean_abs_deviation(s.min_dof))
            .sum::<f64>();
        j.spread_test = Some(outcome(
            deviation / expected,
            spread_tail(deviation, &dofs),
            SHARE_SPREAD * level,
            mean,
        ));
        j.divergence.runs = present
            .iter()
            .filter_map(|&(run, s)| {
                Some(DivergedRun {
                    run,
                    from_step: s.diverged_from_step?,
                    longest_streak: s.longest_streak,
                })
            })
            .collect();
        j.windows = (0..WINDOWS)
            .map(|w| self.window(w, &present, level))
            .collect();
        j.first_optimistic_window = first_optimistic_window(&j.windows);

        let sd = match measured {
            Some((_, se)) => spread_upper_limit(se * (m as f64).sqrt(), m),
            None => present[0].1.bound_sd,
        };
        let mut power = Power {
            effect: POWER_EFFECT,
            target: POWER_TARGET,
            power: power(m, sd, t_level, POWER_EFFECT),
            runs_needed: None,
        };
        (j.verdict, j.reason) = match finding(&j, self.steps()) {
            Some(found) => found,
            None => {
                if power.power < power.target {
                    power.runs_needed = runs_needed(sd, t_level, POWER_EFFECT, POWER_TARGET);
                }
                without_finding(power, m, mean)
            }
        };
        j.power = Some(power);
        Ok(j)
    }

    /// Test 5 on window `w`.
    fn window(&self, w: usize, present: &[(usize, &RunSample)], level: f64) -> WindowJudgement {
        let values: Vec<f64> = present.iter().filter_map(|(_, s)| s.windows[w]).collect();
        let mean = (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64);
        let (first_step, last_step) = self.window_steps(w);
        WindowJudgement {
            window: w + 1,
            first_step,
            last_step,
            runs: values.len(),
            mean_per_dof: mean,
            test: mean.and_then(|mean| {
                let (t, p) = corrected_t(&values)?;
                Some(outcome(t, p, SHARE_WINDOWS / WINDOWS as f64 * level, mean))
            }),
        }
    }

    /// A sample is judged only if its numbers are possible and it was tracked under this design.
    fn check(&self, run: usize, s: &RunSample) -> Result<(), EvalError> {
        let numbers = || {
            [s.mean, s.bound_sd]
                .into_iter()
                .chain(s.windows.iter().flatten().copied())
        };
        if numbers().any(|v| !v.is_finite()) {
            return Err(EvalError::NonFinite {
                what: "run sample (mean, bound or window average)",
                index: run,
            });
        }
        let impossible = numbers().any(|v| v < 0.0)
            || s.bound_sd == 0.0
            || s.values == 0
            || s.values > self.steps()
            || s.min_dof == 0
            || s.diverged_from_step.is_some_and(|k| k > self.steps());
        if impossible {
            return Err(EvalError::Degenerate {
                what: "run sample",
                reason: format!(
                    "run {run}: {} values of {} steps, mean {}, bound {}, smallest dof {}, diverged from step {:?}",
                    s.values,
                    self.steps(),
                    s.mean,
                    s.bound_sd,
                    s.min_dof,
                    s.diverged_from_step,
                ),
            });
        }
        if !self.tracked(s.min_streak, s.step_level) {
            return Err(EvalError::Degenerate {
                what: "run sample",
                reason: format!(
                    "run {run} was tracked under another study design (L = {}, β = {:e}; this study's: L = {}, \
                     β = {:e})",
                    s.min_streak,
                    s.step_level,
                    self.min_streak(),
                    self.step_level()
                ),
            });
        }
        Ok(())
    }
}

/// A test's outcome: rejected below `level`, in the direction of `mean` against 1.
fn outcome(statistic: f64, p_value: f64, level: f64, mean: f64) -> TestOutcome {
    let verdict = if p_value.is_nan() || p_value >= level {
        Verdict::Consistent
    } else if mean >= 1.0 {
        Verdict::Optimistic
    } else {
        Verdict::Pessimistic
    };
    TestOutcome {
        statistic,
        p_value,
        level,
        verdict,
    }
}

/// The upper [`POWER_SPREAD_CONFIDENCE`] confidence limit of the spread of m runs whose sample standard deviation
/// is `sd`: sd·√((m − 1)/χ²_{m−1}(1 − confidence)) (normal theory). The power is computed at it, so that a spread
/// that comes out small by chance does not make a study look able to see an error it cannot.
fn spread_upper_limit(sd: f64, m: usize) -> f64 {
    let dof = (m - 1) as f64;
    match ChiSquared::new(dof) {
        Ok(chi2) => sd * (dof / chi2.inverse_cdf(1.0 - POWER_SPREAD_CONFIDENCE)).sqrt(),
        Err(_) => f64::INFINITY,
    }
}

/// The runs grouped by smallest dof, in increasing dof.
fn dof_counts(present: &[(usize, &RunSample)]) -> Vec<(u64, usize)> {
    let mut counts = BTreeMap::new();
    for (_, s) in present {
        *counts.entry(s.min_dof).or_insert(0) += 1;
    }
    counts.into_iter().collect::<Vec<_>>()
}

fn first_optimistic_window(windows: &[WindowJudgement]) -> Option<usize> {
    let tested = windows
        .iter()
        .filter_map(|w| Some((w.window, w.test?.verdict)));
    let mut first = None;
    for (window, verdict) in tested.rev() {
        if verdict != Verdict::Optimistic {
            break;
        }
        first = Some(window);
    }
    first
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A design of `runs` runs of 400 steps, one statistic, at `confidence`.
    fn design(runs: usize, confidence: f64) -> StudyDesign {
        StudyDesign::new(runs, 400, confidence, 1).unwrap()
    }

    /// A run of 3-dof values whose time average (and every window's) is `mean`.
    fn sample(d: &StudyDesign, mean: f64) -> RunSample {
        RunSample {
            values: 400,
            mean,
            bound_sd: (2.0f64 / 3.0).sqrt(),
            min_dof: 3,
            windows: [Some(mean); WINDOWS],
            diverged_from_step: None,
            longest_streak: 0,
            min_streak: d.min_streak(),
            step_level: d.step_level(),
        }
    }

    fn samples(d: &StudyDesign, means: &[f64]) -> Vec<Option<RunSample>> {
        means.iter().map(|&m| Some(sample(d, m))).collect()
    }

    #[test]
    fn a_sample_centred_on_one_is_consistent() {
        let d = design(7, 0.95);
        let j = d
            .judge(&samples(&d, &[0.9, 1.1, 0.95, 1.05, 1.0, 0.98, 1.02]), true)
            .unwrap();
        assert_eq!(j.verdict, Verdict::Consistent, "{}", j.reason);
        assert!((j.mean_per_dof.unwrap() - 1.0).abs() < 1e-12);
        assert!(j.mean_test.unwrap().p_value > 0.99);
        assert!(j.power.unwrap().power >= POWER_TARGET);
        assert!(
            j.reason
                .starts_with("consistent: mean 1.000 per dof over 7 runs"),
            "{}",
            j.reason
        );
    }

    #[test]
    fn a_shift_of_four_standard_errors_is_caught_at_five_percent_but_not_at_a_tenth_of_a_percent() {
        // Mean 1.1, sample sd 0.1 over 16 runs: se 0.025, t = 4; skewness 2·0.1/1.1 corrects it to
        // t + γ(1 + 2t²)/(6√16) + γ²t³/(27·16) ≈ 4.25, p ≈ 0.0007 with 15 dof. The t test runs at 0.4 α: 0.02 at
        // α = 5 %, 0.0004 at α = 0.1 %.
        let v: Vec<f64> = (0..16)
            .map(|i| 1.1 + if i % 2 == 0 { 0.1 } else { -0.1 } * (16.0f64 / 15.0).sqrt().recip())
            .collect();
        let d = design(16, 0.95);
        let j = d.judge(&samples(&d, &v), true).unwrap();
        assert_eq!(j.verdict, Verdict::Optimistic);
        let p = j.mean_test.unwrap().p_value;
        assert!(p > 0.0005 && p < 0.005, "p = {p}");
        let (t, gamma) = (4.0f64, 0.2 / 1.1);
        let hall =
            t + gamma * (1.0 + 2.0 * t * t) / 24.0 + gamma * gamma * t.powi(3) / (27.0 * 16.0);
        assert!((j.mean_test.unwrap().statistic - hall).abs() < 1e-9 * hall);
        let strict = design(16, 0.999);
        assert_eq!(
            strict.judge(&samples(&strict, &v), true).unwrap().verdict,
            Verdict::Consistent
        );
        let low: Vec<f64> = v.iter().map(|x| 2.0 - x).collect();
        assert_eq!(
            d.judge(&samples(&d, &low), true).unwrap().verdict,
            Verdict::Pessimistic
        );
    }

    #[test]
    fn the_p_value_matches_a_hand_computed_t_test() {
        // Values 1, 2, 3: mean 2, sd 1, t = √3 with 2 dof; skewness 2·1/2 = 1 corrects it to
        // g = t + (1 + 2t²)/(6√3) + t³/81. The t distribution with 2 dof has F(t) = 1/2 + t / (2√(2 + t²)), so
        // p = 2·(1 − F(g)) = 1 − g/√(2 + g²).
        let d = design(3, 0.95);
        let j = d.judge(&samples(&d, &[1.0, 2.0, 3.0]), true).unwrap();
        let t = 3f64.sqrt();
        let g = t + (1.0 + 2.0 * t * t) / (6.0 * t) + t.powi(3) / 81.0;
        assert!((j.mean_test.unwrap().statistic - g).abs() < 1e-12, "{j:?}");
        let expected = 1.0 - g / (2.0 + g * g).sqrt();
        assert!(
            (j.mean_test.unwrap().p_value - expected).abs() < 1e-12,
            "{j:?}"
        );
        assert_eq!(j.mean_test.unwrap().verdict, Verdict::Consistent);
        // z with the bounded standard error √(3·2/3)/3: (2 − 1)/(√2/3).
        let z = j.bounded_mean_test.unwrap().statistic;
        assert!((z - 3.0 / 2f64.sqrt()).abs() < 1e-12, "{z}");
    }

    #[test]
    fn missing_runs_no_runs_and_too_few_runs() {
        let d = design(3, 0.95);
        let v = vec![Some(sample(&d, 1.0)), None, Some(sample(&d, 1.2))];
        assert_eq!(d.judge(&v, true).unwrap().verdict, Verdict::Degenerate);
        // Two runs cannot show a 30 % error: inconclusive, never consistent.
        let j = d.judge(&v, false).unwrap();
        assert_eq!(j.verdict, Verdict::Inconclusive, "{}", j.reason);
        assert!(j.power.unwrap().power < 0.1);
        assert!(j.power.unwrap().runs_needed.unwrap() > 2);
        assert_eq!(
            d.judge(&[None, None], true).unwrap().verdict,
            Verdict::NoData
        );
        assert_eq!(d.judge(&[], true).unwrap().verdict, Verdict::NoData);
        // One run: no spread to measure.
        let j = d.judge(&[Some(sample(&d, 1.0))], true).unwrap();
        assert_eq!(j.verdict, Verdict::Inconclusive);
        assert!(
            j.reason.contains("1 run measures no spread"),
            "{}",
            j.reason
        );
    }

    #[test]
    fn identical_runs_are_judged_by_their_value() {
        let d = design(2, 0.95);
        let verdict = |v: f64| d.judge(&samples(&d, &[v, v]), true).unwrap().verdict;
        assert_eq!(verdict(1.0), Verdict::Consistent);
        assert_eq!(verdict(1.5), Verdict::Optimistic);
        assert_eq!(verdict(0.5), Verdict::Pessimistic);
    }

    #[test]
    fn one_run_in_thirty_at_a_hundred_times_is_optimistic_whatever_the_t_test_says() {
        // The t test's blind spot: mean 4.3, t ≈ 1.0 (1.85 once corrected for skewness), p ≈ 0.07; the bounded
        // mean is far beyond any consistent filter's (and so is the spread).
        let d = design(30, 0.95);
        let mut v = vec![1.0; 29];
        v.push(100.0);
        let j = d.judge(&samples(&d, &v), false).unwrap();
        assert_eq!(j.mean_test.unwrap().verdict, Verdict::Consistent);
        assert!(j.mean_test.unwrap().p_value > 0.05, "{j:?}");
        assert_eq!(j.bounded_mean_test.unwrap().verdict, Verdict::Optimistic);
        assert!(j.bounded_mean_test.unwrap().p_value < 1e-30);
        assert_eq!(j.spread_test.unwrap().verdict, Verdict::Optimistic);
        assert_eq!(j.verdict, Verdict::Optimistic);
        assert!(
            j.reason.starts_with(
                "optimistic: mean 4.300 per dof over 30 runs, beyond what any correlation"
            ),
            "{}",
            j.reason
        );
    }

    #[test]
    fn diverged_runs_are_named() {
        let d = design(200, 0.95);
        let mut v = samples(&d, &vec![1.0; 200]);
        for (run, from) in [(17, 120), (141, 305)] {
            let s = v[run].as_mut().unwrap();
            s.diverged_from_step = Some(from);
            s.longest_streak = 400 - from + 1;
        }
        let j = d.judge(&v, false).unwrap();
        assert_eq!(j.verdict, Verdict::Optimistic);
        assert_eq!(
            j.reason,
            "optimistic: 2 of 200 runs diverged (runs 17, 141)"
        );
        assert_eq!(
            j.divergence.runs[1],
            DivergedRun {
                run: 141,
                from_step: 305,
                longest_streak: 96
            }
        );
    }

    #[test]
    fn late_optimism_is_named_by_its_first_window() {
        // Windows at 0.6, 0.6, 1.2, 1.6 in every run (mean 1.0), runs differing by ±0.05.
        let d = design(50, 0.95);
        let v: Vec<Option<RunSample>> = (0..50)
            .map(|i| {
                let e = if i % 2 == 0 { 0.05 } else { -0.05 };
                let mut s = sample(&d, 1.0 + e);
                s.windows = [0.6, 0.6, 1.2, 1.6].map(|w| Some(w + e));
                Some(s)
            })
            .collect();
        let j = d.judge(&v, false).unwrap();
        assert_eq!(j.mean_test.unwrap().verdict, Verdict::Consistent);
        assert_eq!(j.verdict, Verdict::Optimistic);
        assert_eq!(j.first_optimistic_window, Some(3));
        assert_eq!(
            j.reason,
            "optimistic from window 3 of 4 on (steps 201–400); pessimistic in windows 1, 2"
        );
        assert_eq!(
            (j.windows[2].first_step, j.windows[2].last_step),
            (201, 300)
        );
    }

    #[test]
    fn an_underpowered_study_says_how_many_runs_would_settle_it() {
        // 10 runs spread by sd 0.5: the t test at 0.02 has little power against 1.3.
        let d = design(10, 0.95);
        let v: Vec<f64> = (0..10)
            .map(|i| if i % 2 == 0 { 1.5 } else { 0.5 })
            .collect();
        let j = d.judge(&samples(&d, &v), false).unwrap();
        assert_eq!(j.verdict, Verdict::Inconclusive, "{}", j.reason);
        let p = j.power.unwrap();
        let n = p.runs_needed.unwrap();
        assert!(p.power < 0.8 && n > 10, "{p:?}");
        assert_eq!(
            j.reason,
            format!(
                "inconclusive: 10 runs give {:.0} % power against a 30 % NEES error; about {n} would settle it",
                100.0 * p.power
            )
        );
    }

    #[test]
    fn bad_samples_are_errors() {
        let d = design(3, 0.95);
        let ok = samples(&d, &[1.0, 1.0, 1.0]);
        assert!(d.judge(&samples(&d, &[1.0; 4]), false).is_err());
        for broken in [
            |s: &mut RunSample| s.mean = f64::NAN,
            |s: &mut RunSample| s.mean = -1.0,
            |s: &mut RunSample| s.bound_sd = 0.0,
            |s: &mut RunSample| s.windows[2] = Some(f64::INFINITY),
            |s: &mut RunSample| s.min_dof = 0,
            |s: &mut RunSample| s.values = 0,
            |s: &mut RunSample| s.values = 401,
            |s: &mut RunSample| s.diverged_from_step = Some(401),
            |s: &mut RunSample| s.min_streak += 1,
            |s: &mut RunSample| s.step_level *= 2.0,
        ] {
            let mut v = ok.clone();
            broken(v[1].as_mut().unwrap());
            assert!(d.judge(&v, false).is_err(), "{:?}", v[1]);
        }
    }

    #[test]
    fn the_judgement_is_serialisable() {
        let d = design(3, 0.95);
        let j = d.judge(&samples(&d, &[1.0, 1.01, 0.99]), false).unwrap();
        let json = serde_json::to_value(&j).unwrap();
        assert_eq!(json["verdict"], "consistent");
        assert_eq!(json["windows"].as_array().unwrap().len(), WINDOWS);
        assert_eq!(json["mean_test"]["verdict"], "consistent");
    }
}
