//! χ² bounds of NEES and NIS, in one place: the default confidence, the two-sided bounds of an average of M
//! statistics, a memo of those bounds, and upper-tail quantiles at levels far below what `inverse_cdf` resolves.
//!
//! Under consistency the sum of M independent χ² statistics with D degrees of freedom in all is χ²_D, so their
//! average lies in `[χ²_D(α/2)/M, χ²_D(1−α/2)/M]` with probability 1 − α (Bar-Shalom, Li and Kirubarajan 2001,
//! sec. 5.4). For a single run of a d-dof statistic that is `average_bounds(d, 1, confidence)`.

use std::collections::HashMap;

use statrs::distribution::{ChiSquared, ContinuousCDF};
use statrs::function::gamma::checked_gamma_ur;

/// The confidence of every χ² bound and of the Monte-Carlo verdict unless the user asks for another:
/// two-sided 95 %.
pub const DEFAULT_CONFIDENCE: f64 = 0.95;

/// Two-sided bounds of the average of `runs` χ² statistics whose degrees of freedom sum to `total_dof`:
/// `[χ²_D(α/2)/M, χ²_D(1−α/2)/M]`, α = 1 − `confidence`. For M runs of a 3-dof pose NEES, `total_dof = 3 M`
/// (M = 50 at 95 %: [2.36, 3.72]).
///
/// NaN bounds (the documented "no bounds") for `runs = 0`, a confidence outside (0, 1), or a `total_dof` that is
/// not positive and finite. The same statrs calls, in the same order, as the filter crate's
/// `nees::average_bounds`: the same bits.
pub fn average_bounds(total_dof: f64, runs: usize, confidence: f64) -> (f64, f64) {
    if runs == 0 || !(confidence > 0.0 && confidence < 1.0) {
        return (f64::NAN, f64::NAN);
    }
    let alpha = 1.0 - confidence;
    let m = runs as f64;
    (
        quantile(total_dof, alpha / 2.0) / m,
        quantile(total_dof, 1.0 - alpha / 2.0) / m,
    )
}

/// The `p`-quantile of χ² with `dof` degrees of freedom (statrs); NaN when `dof` is not positive and finite or
/// `p` is outside [0, 1].
fn quantile(dof: f64, p: f64) -> f64 {
    if !(0.0..=1.0).contains(&p) {
        return f64::NAN;
    }
    match ChiSquared::new(dof) {
        Ok(chi2) if dof.is_finite() => chi2.inverse_cdf(p),
        _ => f64::NAN,
    }
}

/// [`average_bounds`] remembered by (total dof, runs) at one confidence: a χ² quantile is an iterative inversion
/// (tens of µs), and consecutive steps of a study mostly share their dof and run count.
#[derive(Clone, Debug)]
pub struct BoundsMemo {
    confidence: f64,
    bounds: HashMap<(usize, usize), (f64, f64)>,
}

impl BoundsMemo {
    pub fn new(confidence: f64) -> Self {
        Self {
            confidence,
            bounds: HashMap::new(),
        }
    }

    pub fn confidence(&self) -> f64 {
        self.confidence
    }

    /// `average_bounds(total_dof as f64, runs, confidence)`, the same bits, computed once per pair.
    pub fn get(&mut self, total_dof: usize, runs: usize) -> (f64, f64) {
        let confidence = self.confidence;
        *self
            .bounds
            .entry((total_dof, runs))
            .or_insert_with(|| average_bounds(total_dof as f64, runs, confidence))
    }
}

/// The x with P(χ²_dof > x) = `tail`, for the tiny tails of a Bonferroni threshold (1e-9 and below), where
/// `inverse_cdf(1 − tail)` cannot work (1 − 1e-17 is 1 in f64). Found by bisection on the upper regularised
/// incomplete gamma function Q(dof/2, x/2), which is computed directly, not as 1 − P, above the mean. `None` when
/// `dof` is 0 or `tail` is outside (0, 1).
pub(crate) fn upper_quantile(dof: usize, tail: f64) -> Option<f64> {
    if dof == 0 || !(tail > 0.0 && tail < 1.0) {
        return None;
    }
    let k = dof as f64 / 2.0;
    let survival = |x: f64| checked_gamma_ur(k, x / 2.0).unwrap_or(f64::NAN);
    let (mut lo, mut hi) = (0.0, dof as f64 + 1.0);
    while survival(hi) > tail {
        lo = hi;
        hi *= 2.0;
        if !hi.is_finite() {
            return None;
        }
    }
    // Q is decreasing in x: keep Q(lo) > tail ≥ Q(hi) until the bracket is at rounding level.
    while hi - lo > 1e-13 * hi {
        let mid = 0.5 * (lo + hi);
        if survival(mid) > tail {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Golden values: `ekfslam_ekf::nees::average_bounds(total_dof, runs, confidence)` as the filter crate
    /// computed them before the bounds moved here, as bit patterns (this crate does not depend on the filter).
    const GOLDEN: [(f64, usize, f64, u64, u64); 27] = [
        (1.0, 1, 0.95, 0x3f501718af674a43, 0x401418759ee55fd3),
        (1.0, 1, 0.99, 0x3f0496c96edf7f63, 0x401f848b8bd5bc7e),
        (1.0, 1, 0.999999, 0x3e1000fffffffe00, 0x40394389c149511c),
        (2.0, 1, 0.95, 0x3fa9ece955321b6c, 0x401d82d33b29a1d2),
        (2.0, 1, 0.99, 0x3f848807f33b3513, 0x4025317a1b949c49),
        (3.0, 1, 0.95, 0x3fcb9f2e08c0179a, 0x4022b261f50e3d26),
        (3.0, 1, 0.99, 0x3fb25c5bb44293c8, 0x4029ad22d829f1b1),
        (3.0, 1, 0.999999, 0x3f23f74a6fdf4e56, 0x40400c0972af8b54),
        (6.0, 1, 0.95, 0x3ff3cc297ad91279, 0x402ce6148622c16f),
        (6.0, 2, 0.95, 0x3fe3cc297ad91279, 0x401ce6148622c16f),
        (6.0, 2, 0.999999, 0x3f8da4f1a544c68a, 0x4033e5a2743cfa30),
        (3.0, 25, 0.95, 0x3f81ad8e1a1489fc, 0x3fd7ee91dd82dda1),
        (150.0, 50, 0.95, 0x4002e0a54fee615b, 0x400dba62e52a27f1),
        (150.0, 50, 0.99, 0x400176776b66c715, 0x400fbcd5837eb888),
        (150.0, 50, 0.999999, 0x3ff9968f8bda205f, 0x401409ee4c882449),
        (100.0, 50, 0.95, 0x3ff7c042a2f04861, 0x4004bad39e7700ed),
        (300.0, 100, 0.95, 0x4004501fd6825614, 0x400bfd6ddaea73ae),
        (600.0, 200, 0.95, 0x40055c5996c45705, 0x400aca6fa57990b1),
        (600.0, 200, 0.99, 0x400494c69c046a71, 0x400bb821c32e32b8),
        (30.0, 10, 0.95, 0x3ffadd8014f84e86, 0x4012caaca5daf8ea),
        (30.0, 10, 0.999999, 0x3fe2befe2246e3f8, 0x4020d1f671cc5246),
        (412.0, 7, 0.95, 0x40498bfefabe9b6d, 0x4050ca57c891e62b),
        (412.0, 7, 0.99, 0x40486a62e5d8ff02, 0x40517d2d72a856e2),
        (0.5, 1, 0.95, 0x3ea1b1a55232f333, 0x400b774411a66f2e),
        (0.5, 1, 0.999999, 0x3e10000000000000, 0x4036adfed16f1f98),
        (7000.0, 1000, 0.95, 0x401b14794f8f7402, 0x401cef67d4a5c754),
        (7000.0, 1000, 0.99, 0x401acbc1b5b66af3, 0x401d3befc4e95e8a),
    ];

    #[test]
    fn average_bounds_are_the_filter_crates_bits() {
        for (dof, runs, confidence, lo, hi) in GOLDEN {
            let (l, h) = average_bounds(dof, runs, confidence);
            assert_eq!(
                (l.to_bits(), h.to_bits()),
                (lo, hi),
                "{dof} dof, {runs} runs, {confidence}"
            );
        }
    }

    #[test]
    fn the_textbook_bounds_of_the_pose_nees_average() {
        // M = 1, 25, 50, 100 runs of a 3-dof NEES at 95 %, to the 3 digits usually quoted.
        for (runs, lo, hi) in [
            (1, 0.216, 9.348),
            (25, 2.12, 4.03),
            (50, 2.36, 3.72),
            (100, 2.54, 3.50),
        ] {
            let (l, h) = average_bounds(3.0 * runs as f64, runs, DEFAULT_CONFIDENCE);
            assert!(
                (l - lo).abs() < 0.006 && (h - hi).abs() < 0.006,
                "{runs}: [{l}, {h}]"
            );
        }
    }

    #[test]
    fn invalid_input_gives_nan_bounds() {
        for (dof, runs, confidence) in [
            (3.0, 0, 0.95),
            (3.0, 1, 0.0),
            (3.0, 1, 1.0),
            (3.0, 1, f64::NAN),
            (0.0, 1, 0.95),
            (-2.0, 1, 0.95),
            (f64::INFINITY, 1, 0.95),
            (f64::NAN, 1, 0.95),
        ] {
            let (l, h) = average_bounds(dof, runs, confidence);
            assert!(l.is_nan() && h.is_nan(), "{dof} {runs} {confidence}");
        }
    }

    #[test]
    fn the_memo_returns_the_same_bits_as_the_function() {
        let mut memo = BoundsMemo::new(0.99);
        for _ in 0..2 {
            for (dof, runs) in [(3, 1), (150, 50), (2, 1), (150, 50)] {
                let (l, h) = memo.get(dof, runs);
                let (el, eh) = average_bounds(dof as f64, runs, 0.99);
                assert_eq!((l.to_bits(), h.to_bits()), (el.to_bits(), eh.to_bits()));
            }
        }
        assert_eq!(memo.confidence(), 0.99);
    }

    #[test]
    fn upper_quantiles_at_tiny_tails() {
        // χ²_2 has Q(x) = e^{−x/2} exactly, so its quantile is −2 ln(tail).
        for tail in [0.5, 1e-3, 1e-9, 1e-15, 1e-30] {
            let x = upper_quantile(2, tail).unwrap();
            let exact = -2.0 * f64::ln(tail);
            assert!((x - exact).abs() < 1e-9 * exact, "{tail}: {x} vs {exact}");
        }
        // At a moderate tail it agrees with statrs's inverse CDF.
        for dof in [1, 3, 6, 40, 400] {
            let x = upper_quantile(dof, 0.025).unwrap();
            let expected = quantile(dof as f64, 0.975);
            assert!(
                (x - expected).abs() < 1e-9 * expected,
                "{dof}: {x} vs {expected}"
            );
        }
        assert_eq!(upper_quantile(0, 0.1), None);
        assert_eq!(upper_quantile(3, 0.0), None);
        assert_eq!(upper_quantile(3, 1.0), None);
        assert_eq!(upper_quantile(3, f64::NAN), None);
    }
}
