//! What a study is before its first run: M runs of K steps, a confidence, k statistics judged together; and
//! what follows from it: the level of each statistic, the window cut, the divergence threshold.

use std::sync::{Arc, OnceLock};

use super::{SHARE_DIVERGENCE, STREAK_DIVISOR, WINDOWS};
use crate::chi2::upper_quantile;
use crate::error::EvalError;

/// Dofs whose divergence threshold is kept once per study (a χ² quantile is an iterative inversion); larger
/// dofs are rare and computed where they occur.
const THRESHOLD_TABLE: usize = 1024;

/// A study's design: what the verdict needs to know before the runs are made. Cheap to clone (the table of
/// divergence thresholds is shared between the clones, and between threads).
#[derive(Clone, Debug)]
pub struct StudyDesign {
    runs: usize,
    steps: u64,
    confidence: f64,
    statistics: usize,
    min_streak: u64,
    step_level: f64,
    /// Entry d − 1: the divergence threshold of a d-dof value, once computed.
    thresholds: Arc<[OnceLock<Option<f64>>]>,
}

impl StudyDesign {
    /// A study of `runs` runs of at most `steps` steps (the prior, step 0, is not judged), judged at `confidence`
    /// with `statistics` statistics sharing the family-wise level (the harness judges 4: pose, position and map
    /// NEES, NIS). Errors: no runs, no steps, no statistics, a confidence outside (0, 1).
    pub fn new(
        runs: usize,
        steps: u64,
        confidence: f64,
        statistics: usize,
    ) -> Result<Self, EvalError> {
        let none = |what| EvalError::TooFew {
            what,
            needed: 1,
            got: 0,
        };
        if runs == 0 {
            return Err(none("study design: runs"));
        }
        if steps == 0 {
            return Err(none("study design: steps"));
        }
        if statistics == 0 {
            return Err(none("study design: statistics judged together"));
        }
        if !(confidence > 0.0 && confidence < 1.0) {
            return Err(EvalError::InvalidParameter {
                name: "confidence",
                value: confidence,
                valid: "strictly between 0 and 1",
            });
        }
        let min_streak = steps.div_ceil(STREAK_DIVISOR);
        let grid = (steps / min_streak) as f64;
        let alpha = (1.0 - confidence) / statistics as f64;
        Ok(Self {
            runs,
            steps,
            confidence,
            statistics,
            min_streak,
            step_level: SHARE_DIVERGENCE * alpha / (runs as f64 * grid),
            thresholds: (0..THRESHOLD_TABLE).map(|_| OnceLock::new()).collect(),
        })
    }

    /// M, the most runs the study may judge.
    pub fn runs(&self) -> usize {
        self.runs
    }

    /// K, the study's steps: the window cut.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    pub fn confidence(&self) -> f64 {
        self.confidence
    }

    /// k, the statistics that share the family-wise level.
    pub fn statistics(&self) -> usize {
        self.statistics
    }

    /// α/k: the level of one statistic, shared by its tests.
    pub fn statistic_level(&self) -> f64 {
        (1.0 - self.confidence) / self.statistics as f64
    }

    /// L = ⌈K/100⌉: consecutive values above the threshold that make a run diverged.
    pub fn min_streak(&self) -> u64 {
        self.min_streak
    }

    /// β: the per-value level of the divergence threshold.
    pub fn step_level(&self) -> f64 {
        self.step_level
    }

    /// The window (0-based) of `step` (1 ≤ step ≤ K): window w holds the steps s with ⌊(s − 1)·W/K⌋ = w.
    pub(super) fn window_of(&self, step: u64) -> usize {
        match (step - 1).checked_mul(WINDOWS as u64) {
            Some(scaled) => (scaled / self.steps) as usize,
            None => ((u128::from(step - 1) * WINDOWS as u128) / u128::from(self.steps)) as usize,
        }
    }

    /// The first and last step of window `w` (0-based): ⌈wK/W⌉ + 1 and ⌈(w + 1)K/W⌉. Empty (first > last)
    /// when the study has fewer steps than windows.
    pub(super) fn window_steps(&self, w: usize) -> (u64, u64) {
        let edge = |w: usize| (u128::from(self.steps) * w as u128).div_ceil(WINDOWS as u128) as u64;
        (edge(w) + 1, edge(w + 1))
    }

    /// The divergence threshold of a `dof`-dof value: χ²_dof(1 − β). `None` for 0 dof.
    pub(super) fn threshold(&self, dof: usize) -> Option<f64> {
        let compute = || upper_quantile(dof, self.step_level);
        match self.thresholds.get(dof.wrapping_sub(1)) {
            Some(cell) => *cell.get_or_init(compute),
            None => compute(),
        }
    }

    /// Whether a sample was tracked under this design's divergence rule (the same L and β, bit for bit).
    pub(super) fn tracked(&self, min_streak: u64, step_level: f64) -> bool {
        min_streak == self.min_streak && step_level.to_bits() == self.step_level.to_bits()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_cut_the_study_into_four_equal_parts() {
        let d = StudyDesign::new(10, 10, 0.95, 1).unwrap();
        let windows: Vec<usize> = (1..=10).map(|s| d.window_of(s)).collect();
        assert_eq!(windows, [0, 0, 0, 1, 1, 2, 2, 2, 3, 3]);
        let steps: Vec<(u64, u64)> = (0..4).map(|w| d.window_steps(w)).collect();
        assert_eq!(steps, [(1, 3), (4, 5), (6, 8), (9, 10)]);
        let d = StudyDesign::new(1, 2500, 0.95, 4).unwrap();
        assert_eq!(d.window_steps(2), (1251, 1875));
        assert_eq!(d.window_of(1875), 2);
        assert_eq!(d.window_of(1876), 3);
        // Fewer steps than windows: some windows are empty.
        let d = StudyDesign::new(1, 2, 0.95, 1).unwrap();
        assert_eq!(d.window_of(1), 0);
        assert_eq!(d.window_of(2), 2);
        assert!(d.window_steps(1).0 > d.window_steps(1).1);
    }

    #[test]
    fn the_divergence_level_is_the_share_spread_over_runs_and_streak_starts() {
        // M = 200, K = 2500: L = 25, ⌊K/L⌋ = 100 places where a streak must show; α/k = 0.05/4.
        let d = StudyDesign::new(200, 2500, 0.95, 4).unwrap();
        assert_eq!(d.min_streak(), 25);
        let expected = SHARE_DIVERGENCE * 0.05 / 4.0 / (200.0 * 100.0);
        assert!((d.step_level() - expected).abs() < 1e-12 * expected);
        // K = 150: L = 2, 75 places. K = 50: L = 1, every step.
        assert_eq!(StudyDesign::new(1, 150, 0.95, 1).unwrap().min_streak(), 2);
        assert_eq!(StudyDesign::new(1, 50, 0.95, 1).unwrap().min_streak(), 1);
        // The threshold is the χ² quantile at that level, the same from the table and beyond it.
        let x = d.threshold(3).unwrap();
        let q = statrs::function::gamma::gamma_ur(1.5, x / 2.0);
        assert!((q - d.step_level()).abs() < 1e-9 * d.step_level(), "{q}");
        assert_eq!(d.threshold(3), Some(x));
        let big = THRESHOLD_TABLE + 6;
        assert_eq!(d.threshold(big), upper_quantile(big, d.step_level()));
        assert_eq!(d.threshold(0), None);
    }

    #[test]
    fn a_bad_design_is_an_error() {
        assert!(matches!(
            StudyDesign::new(0, 10, 0.95, 1),
            Err(EvalError::TooFew { .. })
        ));
        assert!(matches!(
            StudyDesign::new(10, 0, 0.95, 1),
            Err(EvalError::TooFew { .. })
        ));
        assert!(matches!(
            StudyDesign::new(10, 10, 0.95, 0),
            Err(EvalError::TooFew { .. })
        ));
        for c in [0.0, 1.0, -0.5, f64::NAN] {
            assert!(matches!(
                StudyDesign::new(10, 10, c, 1),
                Err(EvalError::InvalidParameter { .. })
            ));
        }
    }
}
