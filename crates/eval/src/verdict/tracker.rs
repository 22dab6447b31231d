//! One run of one statistic, followed step by step in constant memory and finished into the few numbers the
//! verdict needs ([`RunSample`]).

use serde::{Deserialize, Serialize};

use super::WINDOWS;
use super::design::StudyDesign;
use crate::error::EvalError;

/// What the verdict keeps of one run of one statistic. Serialisable, so that the samples of a study made in
/// shards can be stored and merged; every field is computed from the run alone, in step order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSample {
    /// Steps with a value.
    pub values: u64,
    /// The time average a = mean over those steps of NEES/dof (1 when consistent).
    pub mean: f64,
    /// mean over the steps of √(2/dof): the standard deviation of `mean` under consistency is at most this,
    /// whatever the correlation between the steps.
    pub bound_sd: f64,
    /// The smallest dof of the run.
    pub min_dof: u64,
    /// The time average over each of the study's windows, `None` for a window without a value.
    pub windows: [Option<f64>; WINDOWS],
    /// First step of the first stretch of [`StudyDesign::min_streak`] consecutive values above their divergence
    /// threshold: the run diverged from there on. `None` when it never did.
    pub diverged_from_step: Option<u64>,
    /// The longest stretch of consecutive values above their divergence threshold.
    pub longest_streak: u64,
    /// The divergence rule the run was followed under (L and β of its design), checked when judging.
    pub min_streak: u64,
    pub step_level: f64,
}

/// Follows one run of one statistic: fed each step's value and dof, in step order.
#[derive(Clone, Debug)]
pub struct RunTracker {
    design: StudyDesign,
    last_step: u64,
    values: u64,
    sum: f64,
    sum_sd: f64,
    min_dof: usize,
    window_sums: [(u64, f64); WINDOWS],
    streak: u64,
    streak_start: u64,
    longest_streak: u64,
    diverged_from_step: Option<u64>,
    /// The last dof pushed, with its √(2/dof) and divergence threshold: consecutive steps mostly share them.
    last_dof: Option<(usize, f64, f64)>,
}

impl RunTracker {
    /// A tracker for one run of `design`'s study.
    pub fn new(design: &StudyDesign) -> Self {
        Self {
            design: design.clone(),
            last_step: 0,
            values: 0,
            sum: 0.0,
            sum_sd: 0.0,
            min_dof: usize::MAX,
            window_sums: [(0, 0.0); WINDOWS],
            streak: 0,
            streak_start: 0,
            longest_streak: 0,
            diverged_from_step: None,
            last_dof: None,
        }
    }

    /// Adds the statistic's `value` (a NEES or NIS, ≥ 0) with `dof` degrees of freedom at `step`. Steps are
    /// 1…K (the prior, step 0, is not judged), increasing; steps without a value are not pushed. Errors: a step
    /// out of range or not after the previous one, a value that is negative or not finite, 0 dof. A rejected
    /// value leaves the tracker as it was.
    pub fn push(&mut self, step: u64, value: f64, dof: usize) -> Result<(), EvalError> {
        if step == 0 || step > self.design.steps() || step <= self.last_step {
            return Err(EvalError::InvalidParameter {
                name: "step",
                value: step as f64,
                valid: "1 to the study's steps, each after the one before",
            });
        }
        if !value.is_finite() {
            return Err(EvalError::NonFinite {
                what: "NEES or NIS value at step",
                index: step as usize,
            });
        }
        if value < 0.0 {
            return Err(EvalError::InvalidParameter {
                name: "NEES or NIS value",
                value,
                valid: "at least 0",
            });
        }
        let (sd, threshold) = match self.last_dof {
            Some((d, sd, threshold)) if d == dof => (sd, threshold),
            _ => {
                let Some(threshold) = self.design.threshold(dof) else {
                    return Err(EvalError::InvalidParameter {
                        name: "dof",
                        value: dof as f64,
                        valid: "at least 1",
                    });
                };
                let sd = (2.0 / dof as f64).sqrt();
                self.last_dof = Some((dof, sd, threshold));
                (sd, threshold)
            }
        };
        // The same division as the harness's per-run averages, so that the time average is their bits.
        let per_dof = value / dof as f64;
        self.last_step = step;
        self.values += 1;
        self.sum += per_dof;
        self.sum_sd += sd;
        self.min_dof = self.min_dof.min(dof);
        let window = &mut self.window_sums[self.design.window_of(step)];
        window.0 += 1;
        window.1 += per_dof;
        if value > threshold {
            if self.streak == 0 {
                self.streak_start = step;
            }
            self.streak += 1;
            self.longest_streak = self.longest_streak.max(self.streak);
            if self.streak == self.design.min_streak() && self.diverged_from_step.is_none() {
                self.diverged_from_step = Some(self.streak_start);
            }
        } else {
            self.streak = 0;
        }
        Ok(())
    }

    /// The run's sample; `None` when no value was pushed.
    pub fn finish(self) -> Option<RunSample> {
        (self.values > 0).then(|| {
            let n = self.values as f64;
            RunSample {
                values: self.values,
                mean: self.sum / n,
                bound_sd: self.sum_sd / n,
                min_dof: self.min_dof as u64,
                windows: self
                    .window_sums
                    .map(|(count, sum)| (count > 0).then(|| sum / count as f64)),
                diverged_from_step: self.diverged_from_step,
                longest_streak: self.longest_streak,
                min_streak: self.design.min_streak(),
                step_level: self.design.step_level(),
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn design(steps: u64) -> StudyDesign {
        StudyDesign::new(10, steps, 0.95, 1).unwrap()
    }

    #[test]
    fn a_run_is_summarised_by_hand_computable_numbers() {
        let d = design(8);
        let mut t = RunTracker::new(&d);
        // Steps 1–8 with dof 2, except 4 with dof 8; no value at step 6.
        for (step, value, dof) in [
            (1, 2.0, 2),
            (2, 4.0, 2),
            (3, 0.0, 2),
            (4, 8.0, 8),
            (5, 1.0, 2),
            (7, 3.0, 2),
            (8, 1.0, 2),
        ] {
            t.push(step, value, dof).unwrap();
        }
        let s = t.finish().unwrap();
        // Per dof: 1, 2, 0, 1, 0.5, 1.5, 0.5 → sum 6.5 over 7.
        assert_eq!(s.values, 7);
        assert!((s.mean - 6.5 / 7.0).abs() < 1e-15);
        assert!((s.bound_sd - (6.0 + 0.5) / 7.0).abs() < 1e-15);
        assert_eq!(s.min_dof, 2);
        // Windows of 2 steps: (1, 2), (0, 1), (0.5), (1.5, 0.5).
        assert_eq!(s.windows, [Some(1.5), Some(0.5), Some(0.5), Some(1.0)]);
        assert_eq!(s.diverged_from_step, None);
        assert_eq!(s.longest_streak, 0);
        assert_eq!((s.min_streak, s.step_level), (1, d.step_level()));
    }

    #[test]
    fn a_stretch_above_the_threshold_marks_divergence_from_its_first_step() {
        // K = 400: L = 4 consecutive values above χ²₃(1 − β).
        let d = design(400);
        let high = 1.5 * d.threshold(3).unwrap();
        let mut t = RunTracker::new(&d);
        for step in 1..=400 {
            let above = (10..13).contains(&step) || (100..=106).contains(&step) || step >= 300;
            t.push(step, if above { high } else { 3.0 }, 3).unwrap();
        }
        let s = t.finish().unwrap();
        // 10–12 is too short; 100–106 is the first stretch of 4; 300–400 the longest.
        assert_eq!(s.diverged_from_step, Some(100));
        assert_eq!(s.longest_streak, 101);
    }

    #[test]
    fn bad_input_is_an_error_and_leaves_the_tracker_unchanged() {
        let d = design(10);
        let mut t = RunTracker::new(&d);
        t.push(2, 3.0, 3).unwrap();
        assert!(t.push(0, 3.0, 3).is_err());
        assert!(t.push(2, 3.0, 3).is_err());
        assert!(t.push(11, 3.0, 3).is_err());
        assert!(t.push(3, f64::NAN, 3).is_err());
        assert!(t.push(3, f64::INFINITY, 3).is_err());
        assert!(t.push(3, -1.0, 3).is_err());
        assert!(t.push(3, 3.0, 0).is_err());
        let s = t.finish().unwrap();
        assert_eq!((s.values, s.mean), (1, 1.0));
        assert_eq!(RunTracker::new(&d).finish(), None);
    }
}
