//! A floating-point sum that is exact until it is read: its value does not depend on the order or the grouping
//! in which the addends came, so a study summed in shards and merged gives the bits of the study summed at once.
//!
//! The state is a non-overlapping expansion (Shewchuk, "Adaptive precision floating-point arithmetic and fast
//! robust geometric predicates", DCG 1997): finite f64 partials whose exact sum is the exact sum of the addends,
//! kept by error-free two-sums; reading it rounds that exact sum once, to nearest (the final step of Python's
//! `math.fsum`, which corrects the half-way case). An expansion holds a handful of partials for NEES-like values,
//! so it costs a few additions per addend. No crate offers an exact sum that can be both merged and serialised
//! (`xsum` cannot be merged or serialised, `accurate`'s `OnlineExactSum` is 32 KiB per sum and not serialisable).

use serde::{Deserialize, Serialize};

/// An exact sum of f64 values, rounded once when read.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ExactSum {
    /// Non-overlapping, increasing in magnitude, none zero.
    partials: Vec<f64>,
    /// The plain sum of non-finite addends and of overflowed partial sums (0 while there is none): a sum with an
    /// infinity or a NaN is that infinity or NaN, in any order.
    special: f64,
}

impl ExactSum {
    pub fn add(&mut self, x: f64) {
        if !x.is_finite() {
            self.special += x;
            return;
        }
        let mut x = x;
        let mut i = 0;
        for j in 0..self.partials.len() {
            let mut y = self.partials[j];
            if x.abs() < y.abs() {
                std::mem::swap(&mut x, &mut y);
            }
            let hi = x + y;
            if !hi.is_finite() {
                // Beyond f64's range: the sum is ±∞ whatever else is added (finite addends cannot bring it back
                // exactly here), as a plain sum would be.
                self.special += hi;
                self.partials.clear();
                return;
            }
            let lo = y - (hi - x);
            if lo != 0.0 {
                self.partials[i] = lo;
                i += 1;
            }
            x = hi;
        }
        self.partials.truncate(i);
        self.partials.push(x);
    }

    /// Adds every addend of `other` (exactly: its partials sum to them).
    pub fn merge(&mut self, other: &ExactSum) {
        for &p in &other.partials {
            self.add(p);
        }
        self.special += other.special;
    }

    /// The exact sum rounded to nearest (ties to even).
    pub fn value(&self) -> f64 {
        if self.special != 0.0 || self.special.is_nan() {
            return self.special;
        }
        let p = &self.partials;
        let mut n = p.len();
        if n == 0 {
            return 0.0;
        }
        n -= 1;
        let mut hi = p[n];
        let mut lo = 0.0;
        while n > 0 {
            let x = hi;
            n -= 1;
            let y = p[n];
            hi = x + y;
            let yr = hi - x;
            lo = y - yr;
            if lo != 0.0 {
                break;
            }
        }
        // Half-way: when the rest below `lo` has the sign of `lo`, the exact sum is past the midpoint, so round
        // away from `hi` (math.fsum's correction).
        if n > 0 && ((lo < 0.0 && p[n - 1] < 0.0) || (lo > 0.0 && p[n - 1] > 0.0)) {
            let y = lo * 2.0;
            let x = hi + y;
            if y == x - hi {
                hi = x;
            }
        }
        hi
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sum(values: &[f64]) -> f64 {
        let mut s = ExactSum::default();
        values.iter().for_each(|&v| s.add(v));
        s.value()
    }

    #[test]
    fn cancellation_that_a_plain_sum_loses_is_kept() {
        assert_eq!(sum(&[1e100, 1.0, -1e100]), 1.0);
        assert_eq!(sum(&[0.1; 10]), 1.0);
        assert_ne!([0.1; 10].iter().sum::<f64>(), 1.0);
        assert_eq!(sum(&[]), 0.0);
        // Half-way between two floats: 1 + 2⁻⁵³ + 2⁻¹⁰⁶ rounds up (past the midpoint), 1 + 2⁻⁵³ to even (1).
        let (h, t) = (2f64.powi(-53), 2f64.powi(-106));
        assert_eq!(sum(&[1.0, h, t]), 1.0 + 2.0 * h);
        assert_eq!(sum(&[1.0, h]), 1.0);
    }

    #[test]
    fn the_value_is_the_correctly_rounded_sum_in_any_order_and_grouping() {
        // Multiples of 2⁻⁴⁰ below 2¹²: their exact sum is an integer count of 2⁻⁴⁰ (i128), rounded once.
        let mut state = 0x2545_F491_4F6C_DD1Du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let ticks: Vec<i128> = (0..5000)
            .map(|_| (next() >> 11) as i128 - (1i128 << 52))
            .collect();
        let scale = 2f64.powi(-40);
        let values: Vec<f64> = ticks.iter().map(|&t| t as f64 * scale).collect();
        assert!(
            ticks
                .iter()
                .zip(&values)
                .all(|(&t, &v)| (v / scale) as i128 == t)
        );
        let exact = ticks.iter().sum::<i128>() as f64 * scale;
        assert_eq!(sum(&values).to_bits(), exact.to_bits());
        let mut reversed = values.clone();
        reversed.reverse();
        assert_eq!(sum(&reversed).to_bits(), exact.to_bits());
        // In four shards, merged.
        let mut merged = ExactSum::default();
        for chunk in values.chunks(1237) {
            let mut part = ExactSum::default();
            chunk.iter().for_each(|&v| part.add(v));
            merged.merge(&part);
        }
        assert_eq!(merged.value().to_bits(), exact.to_bits());
    }

    #[test]
    fn non_finite_addends_give_what_a_plain_sum_gives() {
        assert_eq!(sum(&[1.0, f64::INFINITY, 2.0]), f64::INFINITY);
        assert!(sum(&[f64::INFINITY, f64::NEG_INFINITY]).is_nan());
        assert!(sum(&[1.0, f64::NAN]).is_nan());
        assert_eq!(sum(&[f64::MAX, f64::MAX]), f64::INFINITY);
    }
}
