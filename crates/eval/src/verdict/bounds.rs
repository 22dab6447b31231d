//! The arithmetic of the verdict's tests: Student's t, the two Chernoff bounds, and the power of the t test.
//!
//! The Chernoff bounds compare a sum over runs with the sum of independent Y_i = χ²_{d_i}/d_i, one per run
//! (Gamma with shape and rate d_i/2); see the module documentation of `verdict` for why that bounds every
//! consistent filter. Any λ gives a valid bound; the searches below only make it as tight as they can.

use statrs::distribution::{ContinuousCDF, Normal, StudentsT};
use statrs::function::gamma::{checked_gamma_lr, checked_gamma_ur};

/// Runs grouped by their smallest dof: (dof, number of runs), in increasing dof.
pub(super) type DofCounts = [(u64, usize)];

/// Iterations of the one-dimensional searches: each halves (bisection) or shrinks by 0.618 (golden section) the
/// bracket, far past the accuracy a p-value needs.
const SEARCH_ITERATIONS: usize = 200;

/// Student's t test of `mean = 1`, two-sided: (t, p). `None` below two values. With no spread at all the test is
/// decided by the value itself: p = 1 at exactly 1, else 0.
pub(super) fn student_t(values: &[f64]) -> Option<(f64, f64)> {
    let (mean, se) = mean_and_standard_error(values)?;
    if se.is_infinite() {
        // A spread too large to square: the mean tells nothing.
        return Some((0.0, 1.0));
    }
    if se == 0.0 || se.is_nan() {
        return Some(if mean == 1.0 {
            (0.0, 1.0)
        } else {
            ((mean - 1.0).signum() * f64::INFINITY, 0.0)
        });
    }
    let t = (mean - 1.0) / se;
    // Degrees of freedom m − 1 ≥ 1, scale 1: the constructor cannot fail.
    let p = StudentsT::new(0.0, 1.0, (values.len() - 1) as f64)
        .map(|d| 2.0 * d.sf(t.abs()))
        .unwrap_or(f64::NAN);
    Some((t, p))
}

/// Student's t test of `mean = 1` corrected for skewness, two-sided: (g(t), p) with p from t_{m−1}.
///
/// A time average of χ² values is right-skewed, so the plain t statistic is left-skewed: with strongly correlated
/// steps it calls consistent runs pessimistic several times too often (5 runs: 7× the level of its lower tail).
/// Hall's transformation (Hall 1992, "On the removal of skewness by transformation", JRSS B 54) removes the
/// first-order effect: g(t) = t + γ(1 + 2t²)/(6√m) + γ²t³/(27m) = ((1 + ct)³ − 1)/(3c) + c/2 with c = γ/(3√m),
/// increasing in t. The skewness γ of one run's average is taken as twice its coefficient of variation, s/mean:
/// the skewness of the scaled χ² (Satterthwaite's approximation) with the measured spread, exact when all steps of
/// a run are equal. Without spread the value decides, as in [`student_t`].
pub(super) fn corrected_t(values: &[f64]) -> Option<(f64, f64)> {
    let (mean, se) = mean_and_standard_error(values)?;
    let (t, p) = student_t(values)?;
    let m = values.len() as f64;
    let gamma = 2.0 * se * m.sqrt() / mean;
    if !(se > 0.0 && se.is_finite() && gamma.is_finite() && gamma > 0.0) {
        return Some((t, p));
    }
    let c = gamma / (3.0 * m.sqrt());
    let g = ((1.0 + c * t).powi(3) - 1.0) / (3.0 * c) + c / 2.0;
    let p = StudentsT::new(0.0, 1.0, m - 1.0)
        .map(|d| (2.0 * d.sf(g.abs())).min(1.0))
        .unwrap_or(f64::NAN);
    Some((g, p))
}

/// The mean and its standard error from the sample spread; `None` below two values. The spread of values so
/// large that their squares overflow is infinite, not NaN.
pub(super) fn mean_and_standard_error(values: &[f64]) -> Option<(f64, f64)> {
    let m = values.len();
    if m < 2 {
        return None;
    }
    let mean = values.iter().sum::<f64>() / m as f64;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (m - 1) as f64;
    Some((mean, (var / m as f64).sqrt()))
}

/// ln E e^{λY} for Y = χ²_d/d: −(d/2) ln(1 − 2λ/d), finite for λ < d/2 (any λ < 0).
fn log_mgf(d: f64, lambda: f64) -> f64 {
    -(d / 2.0) * (-2.0 * lambda / d).ln_1p()
}

/// Chernoff bounds on the sum `sum` of the runs' averages against Σ Y_i: (P(Σ Y_i ≥ sum), P(Σ Y_i ≤ sum)) at
/// their best λ, each 1 on the side of the mean M = Σ E Y_i.
pub(super) fn bounded_mean_tails(sum: f64, dofs: &DofCounts) -> (f64, f64) {
    let runs: usize = dofs.iter().map(|(_, c)| c).sum();
    let m = runs as f64;
    if runs == 0 || sum.is_nan() {
        return (1.0, 1.0);
    }
    // G(λ) = −λ·sum + Σ ln E e^{λY_i}; G′(λ) = −sum + Σ 1/(1 − 2λ/d_i), increasing in λ.
    let slope = |lambda: f64| {
        dofs.iter()
            .map(|&(d, c)| c as f64 / (1.0 - 2.0 * lambda / d as f64))
            .sum::<f64>()
            - sum
    };
    let exponent = |lambda: f64| {
        -lambda * sum
            + dofs
                .iter()
                .map(|&(d, c)| c as f64 * log_mgf(d as f64, lambda))
                .sum::<f64>()
    };
    let upper = if sum <= m {
        1.0
    } else if sum.is_infinite() {
        0.0
    } else {
        let pole = dofs[0].0 as f64 / 2.0;
        let lambda = root(slope, 0.0, pole);
        exponent(lambda).exp().min(1.0)
    };
    let lower = if sum >= m {
        1.0
    } else if sum <= 0.0 {
        0.0
    } else {
        // Σ 1/(1 − 2λ/d_i) ≤ M/(1 − 2λ/d_max) ≤ sum once −λ ≥ (d_max/2)(M/sum − 1).
        let far = -(dofs[dofs.len() - 1].0 as f64 / 2.0) * (m / sum);
        let lambda = root(slope, far, 0.0);
        exponent(lambda).exp().min(1.0)
    };
    (upper, lower)
}

/// The zero of the increasing `f` between `lo` and `hi` (f(lo) ≤ 0 ≤ f(hi) or at the ends), by bisection.
fn root(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    for _ in 0..SEARCH_ITERATIONS {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if f(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// ln E e^{λ|Y − 1|} for Y = χ²_d/d ~ Gamma(k = d/2, rate k), 0 ≤ λ < k. Splitting at 1,
/// E[e^{λY}; Y > 1] = (k/(k−λ))^k Q(k, k − λ) and E[e^{−λY}; Y ≤ 1] = (k/(k+λ))^k P(k, k + λ), with P and Q the
/// regularised incomplete gamma functions; `None` where statrs cannot evaluate them.
fn log_mgf_abs_deviation(d: f64, lambda: f64) -> Option<f64> {
    let k = d / 2.0;
    let above = -lambda - k * (-lambda / k).ln_1p() + checked_gamma_ur(k, k - lambda).ok()?.ln();
    let below = lambda - k * (lambda / k).ln_1p() + checked_gamma_lr(k, k + lambda).ok()?.ln();
    let top = above.max(below);
    Some(top + ((above - top).exp() + (below - top).exp()).ln())
}

/// E|Y − 1| for Y = χ²_d/d: twice E(Y − 1)₊ = 2 (Q(k + 1, k) − Q(k, k)), k = d/2 (E[Y; Y > 1] = Q(k + 1, k)
/// because y times the Gamma(k, k) density is the Gamma(k + 1, k) density).
pub(super) fn mean_abs_deviation(d: u64) -> f64 {
    let k = d as f64 / 2.0;
    match (checked_gamma_ur(k + 1.0, k), checked_gamma_ur(k, k)) {
        (Ok(a), Ok(b)) => 2.0 * (a - b),
        _ => f64::NAN,
    }
}

/// Chernoff bound on P(Σ|Y_i − 1| ≥ `total`) at its best λ in [0, d_min/2), by golden-section search on the convex
/// exponent; 1 when `total` is not above Σ E|Y_i − 1|.
pub(super) fn spread_tail(total: f64, dofs: &DofCounts) -> f64 {
    if dofs.is_empty() || total.is_nan() {
        return 1.0;
    }
    if total.is_infinite() {
        return 0.0;
    }
    let exponent = |lambda: f64| -> f64 {
        let mut g = -lambda * total;
        for &(d, c) in dofs {
            match log_mgf_abs_deviation(d as f64, lambda) {
                Some(l) => g += c as f64 * l,
                None => return 0.0,
            }
        }
        g.min(0.0)
    };
    let (mut a, mut b) = (0.0, dofs[0].0 as f64 / 2.0 * (1.0 - 1e-12));
    let ratio = (5f64.sqrt() - 1.0) / 2.0;
    let (mut x1, mut x2) = (b - ratio * (b - a), a + ratio * (b - a));
    let (mut f1, mut f2) = (exponent(x1), exponent(x2));
    for _ in 0..SEARCH_ITERATIONS {
        if f1 <= f2 {
            b = x2;
            (x2, f2) = (x1, f1);
            x1 = b - ratio * (b - a);
            f1 = exponent(x1);
        } else {
            a = x1;
            (x1, f1) = (x2, f2);
            x2 = a + ratio * (b - a);
            f2 = exponent(x2);
        }
        if b - a <= 1e-12 * b {
            break;
        }
    }
    f1.min(f2).exp().min(1.0)
}

/// Power of the two-sided t test at `level` over `runs` runs whose averages spread by `sd` (measured under the
/// filter as it is) against a NEES error of `effect` per dof upwards: mean 1 + effect, spread (1 + effect)·sd.
/// (Downwards, 1 − effect with spread (1 − effect)·sd, is easier to see.) The noncentral t is approximated by the
/// central one shifted by δ = effect·√runs / ((1 + effect)·sd); beyond [`NORMAL_BEYOND`] degrees of freedom the
/// t distribution is replaced by the normal one (their quantiles then differ by under 0.3 %).
pub(super) fn power(runs: usize, sd: f64, level: f64, effect: f64) -> f64 {
    if runs < 2 || !sd.is_finite() {
        return 0.0;
    }
    if sd == 0.0 {
        return 1.0;
    }
    let delta = effect * (runs as f64).sqrt() / ((1.0 + effect) * sd);
    let rejects = |d: &dyn ContinuousCDF<f64, f64>| {
        let critical = d.inverse_cdf(1.0 - level / 2.0);
        d.sf(critical - delta) + d.cdf(-critical - delta)
    };
    if runs - 1 > NORMAL_BEYOND {
        return rejects(&Normal::standard());
    }
    match StudentsT::new(0.0, 1.0, (runs - 1) as f64) {
        Ok(t) => rejects(&t),
        Err(_) => 0.0,
    }
}

/// Degrees of freedom beyond which [`power`] uses the normal distribution for the t statistic.
const NORMAL_BEYOND: usize = 1000;

/// The fewest runs whose t test reaches `target` power ([`power`]) at spread `sd`; `None` when no number below a
/// billion does (an infinite spread). Power grows with the runs: bisection in a bracket around the normal
/// approximation ((z_{1−level/2} + z_target)(1 + effect) sd / effect)², which the t test needs slightly more than.
pub(super) fn runs_needed(sd: f64, level: f64, effect: f64, target: f64) -> Option<usize> {
    const MOST: usize = 1_000_000_000;
    if !sd.is_finite() {
        return None;
    }
    let reaches = |runs: usize| power(runs, sd, level, effect) >= target;
    let z = |p: f64| Normal::standard().inverse_cdf(p);
    let guess = ((z(1.0 - level / 2.0) + z(target)) * (1.0 + effect) * sd / effect).powi(2);
    if guess.is_nan() || guess >= MOST as f64 {
        return None;
    }
    let guess = guess.ceil() as usize;
    // lo never reaches the target (power(1) = 0), hi does.
    let mut lo = if guess > 2 && !reaches(guess - 1) {
        guess - 1
    } else {
        1
    };
    let mut hi = (guess + guess / 10 + 1).max(2);
    while !reaches(hi) {
        lo = hi;
        hi *= 2;
        if hi > MOST {
            return None;
        }
    }
    while hi - lo > 1 {
        let mid = lo + (hi - lo) / 2;
        if reaches(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_p_value_matches_a_hand_computed_t_test() {
        // Values 1, 2, 3: mean 2, sd 1, se 1/√3, t = √3 with 2 dof. The t distribution with 2 dof has
        // F(t) = 1/2 + t / (2√(2 + t²)), so p = 2·(1 − F(t)) = 1 − t/√(2 + t²) = 1 − √(3/5).
        let (t, p) = student_t(&[1.0, 2.0, 3.0]).unwrap();
        assert!((t - 3f64.sqrt()).abs() < 1e-12);
        assert!((p - (1.0 - (3.0f64 / 5.0).sqrt())).abs() < 1e-12, "{p}");
        assert_eq!(student_t(&[1.0]), None);
        assert_eq!(student_t(&[1.0, 1.0]), Some((0.0, 1.0)));
        assert_eq!(student_t(&[1.5, 1.5]).unwrap().1, 0.0);
        assert_eq!(student_t(&[1.0, 1e300]), Some((0.0, 1.0)));
    }

    #[test]
    fn the_bounded_mean_tails_match_the_closed_form_for_one_dof_value() {
        // Every run with d dof: Σ Y_i = χ²_{Md}/d, and the Chernoff bound is
        // P(χ²_D/D ≥ c) ≤ (c e^{1−c})^{D/2} (and ≤ for c < 1 on the lower side), D = M d.
        for (d, runs, c) in [
            (3u64, 50usize, 1.3f64),
            (2, 10, 2.0),
            (6, 200, 0.8),
            (3, 30, 4.3),
        ] {
            let dd = (d as usize * runs) as f64;
            let ln_expected = dd / 2.0 * (c.ln() + 1.0 - c);
            let (up, lo) = bounded_mean_tails(c * runs as f64, &[(d, runs)]);
            let got = if c > 1.0 { up } else { lo };
            let other = if c > 1.0 { lo } else { up };
            assert!(
                (got.ln() - ln_expected).abs() < 1e-9 * ln_expected.abs(),
                "{d} {runs} {c}: ln {} vs {ln_expected}",
                got.ln()
            );
            assert_eq!(other, 1.0);
        }
        assert_eq!(bounded_mean_tails(f64::INFINITY, &[(3, 2)]), (0.0, 1.0));
        assert_eq!(bounded_mean_tails(0.0, &[(3, 2)]), (1.0, 0.0));
    }

    #[test]
    fn the_bounded_mean_tails_are_never_below_the_exact_chi_square_tail() {
        // A Chernoff bound is at least the probability it bounds: all steps of each run equal (the worst case),
        // Σ Y_i · d is χ²_{Md} exactly.
        use statrs::distribution::ChiSquared;
        for (d, runs) in [(2u64, 5usize), (3, 50), (6, 200)] {
            let chi2 = ChiSquared::new((d as usize * runs) as f64).unwrap();
            for c in [0.5, 0.8, 0.95, 1.05, 1.2, 2.0] {
                let (up, lo) = bounded_mean_tails(c * runs as f64, &[(d, runs)]);
                let x = c * (d as usize * runs) as f64;
                assert!(up >= chi2.sf(x) && lo >= chi2.cdf(x), "{d} {runs} {c}");
            }
        }
    }

    #[test]
    fn the_mean_absolute_deviation_of_a_two_dof_statistic() {
        // χ²_2/2 is Exp(1): E|Y − 1| = 2/e.
        assert!((mean_abs_deviation(2) - 2.0 / std::f64::consts::E).abs() < 1e-12);
        // It falls as the dof grow, like 2/√(π d) (the normal limit √(2/d)·√(2/π)).
        let d = 2000;
        let limit = 2.0 / (std::f64::consts::PI * d as f64).sqrt();
        assert!((mean_abs_deviation(d) - limit).abs() < 0.01 * limit);
    }

    #[test]
    fn the_spread_tail_bounds_the_exact_tail_of_exponential_deviations() {
        // Two dof, one run: Y ~ Exp(1), P(|Y − 1| ≥ t) = e^{−(1 + t)} for t ≥ 1. The bound must lie above it and
        // within the Chernoff slack (a factor of a few for one run at these t).
        for t in [1.0f64, 2.0, 5.0, 10.0] {
            let exact = (-(1.0 + t)).exp();
            let bound = spread_tail(t, &[(2, 1)]);
            assert!(
                bound >= exact && bound < 20.0 * t * exact,
                "{t}: {bound} vs {exact}"
            );
        }
        // At or below the mean deviation nothing is rejected.
        assert_eq!(
            spread_tail(0.5 * mean_abs_deviation(3) * 40.0, &[(3, 40)]),
            1.0
        );
        assert_eq!(spread_tail(f64::INFINITY, &[(3, 40)]), 0.0);
    }

    #[test]
    fn power_and_runs_needed_agree() {
        let level = 0.005;
        for sd in [0.05, 0.3, 1.0] {
            let n = runs_needed(sd, level, 0.3, 0.8).unwrap();
            assert!(power(n, sd, level, 0.3) >= 0.8, "{sd}");
            assert!(n == 2 || power(n - 1, sd, level, 0.3) < 0.8, "{sd}: {n}");
        }
        // A hand check against the normal approximation at large n: sd 1, level 0.005 (z = 2.807), 80 %
        // (z = 0.842): n ≈ ((2.807 + 0.842)·1.3/0.3)² ≈ 250.
        let n = runs_needed(1.0, level, 0.3, 0.8).unwrap();
        assert!((245..=262).contains(&n), "{n}");
        assert_eq!(power(1, 1.0, level, 0.3), 0.0);
        assert_eq!(power(5, 0.0, level, 0.3), 1.0);
        assert_eq!(runs_needed(f64::INFINITY, level, 0.3, 0.8), None);
    }
}
