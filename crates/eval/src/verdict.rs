//! The Monte-Carlo verdict: is a filter's NEES (or NIS) consistent with its χ² distribution?
//!
//! # What is judged
//! A study makes M independent runs of at most K steps. For one statistic (pose, position or map NEES, NIS), run i
//! has values e_ik with d_ik degrees of freedom at the steps k where the statistic is defined (the prior, step 0,
//! is not judged). Under consistency each e_ik/d_ik is distributed as χ²_d/d: mean 1, variance 2/d. A
//! [`RunTracker`] is fed each step's (k, e_ik, d_ik) and finished into a [`RunSample`]:
//! - the time average a_i = mean_k e_ik/d_ik;
//! - the bound √B_i = mean_k √(2/d_ik) on its standard deviation (the standard deviation of a sum is at most the
//!   sum of the standard deviations), so Var a_i ≤ B_i whatever the correlation between the steps;
//! - the run's smallest dof d_i;
//! - its averages a_iw over W = 4 windows, one cut of the study's K steps for all runs (window w holds the steps
//!   ((w − 1)K/W, wK/W]);
//! - where it first stayed above its divergence threshold for L consecutive values (test 4).
//!
//! # The fact behind the bounds
//! Under consistency a_i is less spread, in the convex order, than Y_i = χ²_{d_i}/d_i: E φ(a_i) ≤ E φ(Y_i) for
//! every convex φ, whatever the correlation between the steps. (By Jensen, E φ(mean_k X_k) ≤ mean_k E φ(X_k), and
//! each X_k = e_ik/d_ik, an average of d_ik ≥ d_i independent χ²_1 in distribution, is dominated by an average
//! of d_i of them.) The worst case is a run whose steps all have its smallest dof and all the same value (for a
//! statistic whose dof vary within a run, a map NEES or a NIS, this is conservative). Runs
//! are independent, so e^{λφ} (convex for a convex φ and λ ≥ 0) bounds the moment generating function of a sum
//! over runs by a product of known ones, and Chernoff's inequality P(X ≥ t) ≤ e^{−λt} E e^{λX} turns that into a
//! p-value that holds exactly, without a normal approximation.
//!
//! # The tests
//! With α = 1 − confidence and k statistics judged together (fixed in the [`StudyDesign`] before the study, since
//! test 4 is applied while runs are made), each statistic is tested at α_s = α/k (Bonferroni, so the overall
//! verdict calls a consistent filter inconsistent with probability at most α; a statistic without data leaves
//! its share unused). α_s is split between five tests, Bonferroni again:
//! 1. **Mean, measured spread** (0.40 α_s, two-sided): Student's t test of mean(a) = 1 with the standard error
//!    s/√M from the spread s of the a_i across runs, corrected for skewness (below). Powerful when runs behave
//!    alike; blind when a few runs diverge, because they inflate the spread it divides by (29 runs at 1 and one
//!    at 100 give t ≈ 1).
//! 2. **Mean, bounded spread** (0.10 α_s, two-sided): S = Σ a_i against Σ Y_i, with
//!    E e^{λY} = (1 − 2λ/d)^{−d/2}: p = 2 min(inf_{λ>0} e^{−λS} Π E e^{λY_i}, inf_{λ>0} e^{λS} Π E e^{−λY_i}).
//!    Exact; a few runs cannot hide the mean they drag up. Shown with z = (mean(a) − 1)/(√(Σ B_i)/M).
//! 3. **Excess spread** (0.10 α_s, one-sided): T = Σ |a_i − 1| against Σ |Y_i − 1|, Chernoff with
//!    E e^{λ|Y−1|} (closed form in incomplete gamma functions). Exact; catches runs lying farther from 1 than a
//!    consistent filter can put them, even around a mean of 1. Its direction is the side of 1 the mean lies on.
//!    Shown as mean |a_i − 1| over mean E|Y_i − 1|.
//! 4. **Divergence** (0.10 α_s): run i *diverged* when L = ⌈K/100⌉ consecutive values each exceed their
//!    single-step threshold, e_ik > χ²_{d_ik}(1 − β) with β = 0.10 α_s / (M ⌊K/L⌋). Any L consecutive values
//!    include exactly one whose index in the run (counted from 1) is a multiple of L, so a run is flagged only if
//!    one of its ⌊K/L⌋ values at those indices exceeds its threshold: a consistent study flags some run with
//!    probability at most M ⌊K/L⌋ β = 0.10 α_s, whatever the correlation. (Testing every one of M = 200 runs ×
//!    2500 steps at 1e-6 without this would flag a consistent study 40 % of the time.) A diverged run makes the
//!    statistic optimistic; the judgement lists the runs and the step each diverged from.
//! 5. **Drift** (0.30 α_s, 0.075 α_s per window, two-sided): test 1 on each window's averages a_iw, so that late
//!    optimism is not cancelled by early pessimism. The judgement names the first window of the last stretch of
//!    optimistic windows ("optimistic from window 3 of 4 on").
//!
//! Tests 2 to 4 hold their shares exactly by the inequalities above (conservatively: they assume the worst-case
//! correlation). Tests 1 and 5 are t tests of means of independent runs, whose level rests on the central limit
//! theorem. A time average of χ² values is right-skewed, most so when the steps are strongly correlated, and a
//! plain t test then calls consistent runs pessimistic too often (on the synthetic NEES below with ρ ≥ 0.99 and
//! K = 200, the 1 % lower tail of a 2 % test fired 2.5–3× too often at M = 50, 7–9× at M = 5). Both therefore
//! use Hall's transformation of t (Hall 1992, "On the removal of skewness by transformation", JRSS B 54):
//! g(t) = t + γ(1 + 2t²)/(6√M) + γ²t³/(27M), referred to t_{M−1}, with the skewness γ of one average taken as
//! 2 s / mean(a), that of a scaled χ² with the measured spread (Satterthwaite's approximation of a sum of
//! correlated χ² values; exact when all steps of a run are equal).
//!
//! Measured on consistent synthetic NEES (e_k = Σ_j x_jk² over d Gaussian AR(1) components with coefficient ρ,
//! so e_k is χ²_d at every step; one statistic at α = 5 %; 400 studies in each of 48 settings: M = 10, 50, 200
//! runs of K = 2500 steps, d = 2, 3, 6 and a map's 2 growing to 10, ρ = 0, 0.9, 0.99, 1): the verdict was
//! optimistic or pessimistic in 2.7 % of the studies on average, at most 6.5 % in any one setting (3.7 % over 2000
//! further studies of that setting); the plain t test at the whole level in 5.2 % on average and up to 11.8 %
//! (M = 10, ρ = 1). `EKFSLAM_FULL_TESTS=1 cargo test -p ekfslam-eval -- --ignored --nocapture` prints the table.
//!
//! # The verdict of a statistic
//! - `optimistic` when any test finds the NEES too high (a diverged run, a mean or spread above 1, an optimistic
//!   window), else `pessimistic` when any finds it too low;
//! - otherwise `consistent` if the study could have seen a 30 % error: test 1, at its level, has at least 80 %
//!   power against a mean of 1.3 whose runs spread 1.3 σ (the harder of 1.3 and 0.7), σ being the upper 90 %
//!   confidence limit of the runs' spread, s·√((M − 1)/χ²_{M−1}(0.1)), so that a spread that comes out small by
//!   chance does not make a small study look able to see an error (the noncentral t is approximated by the
//!   central one shifted by 0.3 √M / (1.3 σ), without the skewness correction, which makes optimism easier to
//!   reject: the power is if anything understated);
//! - else `inconclusive`, with the number of runs that would reach that power at that spread (with one run there
//!   is no measured spread: its bound √B stands in);
//! - `degenerate` when some runs lack a value others have (where the statistic is always defined), `no_data`
//!   when no run has one.
//!
//! Overall: `consistent` when every statistic with data is; else `degenerate`, `optimistic`, `pessimistic`,
//! `inconclusive`, the first that any statistic is.
//!
//! Why not the share of steps inside the per-step χ² bounds (the first rule): successive steps share the same runs
//! and slowly changing errors, so that share varies far more than independent steps would make it; on the exact
//! linear-Gaussian case it called a consistent filter inconsistent in 17–19 % of studies instead of 5 %. The
//! per-step bounds stay in the plots, as a picture of *when* a filter leaves them.

mod bounds;
mod design;
mod judge;
mod judgement;
mod legacy;
mod reason;
mod tracker;

pub use design::StudyDesign;
pub use judgement::{DivergedRun, Divergence, Judgement, Power, TestOutcome, WindowJudgement};
#[allow(deprecated)]
pub use legacy::{TTestJudgement, judge};
pub use tracker::{RunSample, RunTracker};

use serde::{Deserialize, Serialize};

/// W: the windows each run is cut into for the drift test.
pub const WINDOWS: usize = 4;
/// Shares of a statistic's level: mean with measured spread, mean with bounded spread, excess spread,
/// divergence, drift (all windows together). They sum to 1.
pub const SHARE_MEAN: f64 = 0.40;
pub const SHARE_BOUNDED_MEAN: f64 = 0.10;
pub const SHARE_SPREAD: f64 = 0.10;
pub const SHARE_DIVERGENCE: f64 = 0.10;
pub const SHARE_WINDOWS: f64 = 0.30;
/// L = ⌈K / STREAK_DIVISOR⌉: a run diverged when it stays above its threshold for 1 % of the study's steps.
pub const STREAK_DIVISOR: u64 = 100;
/// The error in NEES per dof a study must be able to see (30 %) and the power it needs (80 %) to be called
/// consistent rather than inconclusive.
pub const POWER_EFFECT: f64 = 0.3;
pub const POWER_TARGET: f64 = 0.8;
/// The power is computed at this upper confidence limit of the runs' measured spread.
pub const POWER_SPREAD_CONFIDENCE: f64 = 0.9;

/// Verdict of one statistic or of a whole study. Serialised as its [`Verdict::name`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    Consistent,
    Optimistic,
    Pessimistic,
    /// No test finds an error, but the study is too small to see a 30 % one with 80 % power.
    Inconclusive,
    /// No run had a value (e.g. the pose NEES of a filter whose heading variance is exactly zero).
    NoData,
    /// Some runs had a value where others had none (a covariance that stopped being positive definite): the
    /// averages would describe only the healthy runs.
    Degenerate,
}

impl Verdict {
    /// The verdict's name, as printed and written to JSON.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Consistent => "consistent",
            Verdict::Optimistic => "optimistic",
            Verdict::Pessimistic => "pessimistic",
            Verdict::Inconclusive => "inconclusive",
            Verdict::NoData => "no_data",
            Verdict::Degenerate => "degenerate",
        }
    }
}

/// The overall verdict of a family: consistent when every statistic with data is; otherwise the first of
/// degenerate, optimistic, pessimistic, inconclusive that any statistic is; no data when none has data.
pub fn overall(verdicts: &[Verdict]) -> Verdict {
    let with_data: Vec<Verdict> = verdicts
        .iter()
        .copied()
        .filter(|v| *v != Verdict::NoData)
        .collect();
    if with_data.is_empty() {
        return Verdict::NoData;
    }
    [
        Verdict::Degenerate,
        Verdict::Optimistic,
        Verdict::Pessimistic,
        Verdict::Inconclusive,
    ]
    .into_iter()
    .find(|v| with_data.contains(v))
    .unwrap_or(Verdict::Consistent)
}

/// The per-statistic level in a family of `k` statistics at family-wise level `alpha` (Bonferroni).
pub fn family_level(alpha: f64, k: usize) -> f64 {
    alpha / k.max(1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overall_and_family_level() {
        use Verdict::*;
        assert_eq!(overall(&[Consistent, NoData, Consistent]), Consistent);
        assert_eq!(overall(&[Consistent, Pessimistic, Optimistic]), Optimistic);
        assert_eq!(overall(&[Pessimistic, Degenerate, Optimistic]), Degenerate);
        assert_eq!(overall(&[Pessimistic, Consistent]), Pessimistic);
        assert_eq!(overall(&[Inconclusive, Pessimistic]), Pessimistic);
        assert_eq!(overall(&[Consistent, Inconclusive]), Inconclusive);
        assert_eq!(overall(&[NoData]), NoData);
        assert_eq!(overall(&[]), NoData);
        assert!((family_level(0.05, 4) - 0.0125).abs() < 1e-15);
        assert_eq!(family_level(0.05, 0), 0.05);
    }

    #[test]
    fn the_shares_sum_to_one() {
        let sum = SHARE_MEAN + SHARE_BOUNDED_MEAN + SHARE_SPREAD + SHARE_DIVERGENCE + SHARE_WINDOWS;
        assert!((sum - 1.0).abs() < 1e-15);
    }

    #[test]
    fn verdicts_serialise_as_their_names() {
        for v in [
            Verdict::Consistent,
            Verdict::Optimistic,
            Verdict::Pessimistic,
            Verdict::Inconclusive,
            Verdict::NoData,
            Verdict::Degenerate,
        ] {
            let json = serde_json::to_string(&v).unwrap();
            assert_eq!(json, format!("\"{}\"", v.name()));
        }
    }
}
