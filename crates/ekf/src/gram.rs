//! `P -= V V^T` for the dense symmetric covariance `P` (`n x n`) and a thin `V` (`n x m`): the commit of a
//! standard-form correction, the one O(n^2 m) loop of an update.
//!
//! Every entry is computed as `p_ij <- fma(-v_il, v_jl, p_ij)` for `l = 0, 1, …, m - 1`, in that order: one
//! correctly rounded fused multiply-add per term (IEEE 754 `fusedMultiplyAdd`). Hence:
//! - the result is exactly symmetric: `(j, i)` sees the same exact products in the same order;
//! - the result is the same bit for bit on every path below and every machine: a SIMD lane does to its entry
//!   exactly what the portable loop does, and an FMA is correctly rounded wherever it runs (in software on a
//!   CPU without one, which is slow but still exact).
//!
//! The work is `n^2 m` multiply-adds against one read and one write of `P`, so for the few terms of a step the
//! loop is compute-bound unless each loaded `v_il` serves several columns: the SIMD paths keep a tile of `P`
//! (16 rows x 8 columns with AVX-512, 8 x 4 with AVX2) in registers while all `m` terms are applied, loading the
//! tile's rows of `V` once per term for all its columns. Chosen at run time; elsewhere a portable loop over
//! 256-row strips of a column, which stay in the L1 cache while the terms are applied.

use crate::{DMatrix, Real};

/// `p -= v v^T`, in place; `p` must be `n x n` and symmetric, `v` `n x m`.
pub(crate) fn subtract_gram(p: &mut DMatrix<Real>, v: &DMatrix<Real>) {
    let n = p.nrows();
    assert!(
        p.ncols() == n && v.nrows() == n,
        "subtract_gram: P is {}x{}, V is {}x{}",
        p.nrows(),
        p.ncols(),
        v.nrows(),
        v.ncols()
    );
    if v.ncols() == 0 {
        return;
    }
    let (p, v) = (p.as_mut_slice(), v.as_slice());
    #[cfg(target_arch = "x86_64")]
    {
        if x86::has_avx512() {
            // SAFETY: the CPU has the features the function is compiled for, and the slices are `n x n` and
            // `n x m` column-major (checked above).
            return unsafe { x86::subtract_avx512(p, v, n) };
        }
        if x86::has_avx2() {
            // SAFETY: as above.
            return unsafe { x86::subtract_avx2(p, v, n) };
        }
    }
    subtract_portable(p, v, n);
}

/// Entry `(i, j)` after all the terms: the reference every path agrees with.
#[inline(always)]
fn entry(x: Real, v: &[Real], n: usize, i: usize, j: usize) -> Real {
    let mut x = x;
    for l in 0..v.len() / n {
        x = (-v[l * n + i]).mul_add(v[l * n + j], x);
    }
    x
}

/// Rows of a strip of the portable path: 2 KiB of a column.
const STRIP: usize = 256;

/// The portable path: column by column, a strip of rows at a time, every term applied to the strip in order.
#[inline(always)]
fn subtract_portable(p: &mut [Real], v: &[Real], n: usize) {
    for (j, column) in p.chunks_exact_mut(n).enumerate() {
        for (s, strip) in column.chunks_mut(STRIP).enumerate() {
            let i0 = s * STRIP;
            for v_l in v.chunks_exact(n) {
                let c = v_l[j];
                for (pij, vil) in strip.iter_mut().zip(&v_l[i0..]) {
                    *pij = (-vil).mul_add(c, *pij);
                }
            }
        }
    }
}

/// Entries of the rows `rows` in the columns `cols`, one by one (the edges the SIMD tiles do not cover).
#[inline(always)]
fn subtract_entries(
    p: &mut [Real],
    v: &[Real],
    n: usize,
    rows: std::ops::Range<usize>,
    cols: std::ops::Range<usize>,
) {
    for j in cols {
        for i in rows.clone() {
            p[j * n + i] = entry(p[j * n + i], v, n, i, j);
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    use super::{Real, subtract_entries};

    pub fn has_avx512() -> bool {
        is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("fma")
    }

    pub fn has_avx2() -> bool {
        is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")
    }

    /// Rows and columns of an AVX-512 tile: 2 vectors of 8 rows, in 8 columns.
    const ROWS_512: usize = 16;
    const COLS_512: usize = 8;

    /// # Safety
    /// The CPU must have AVX-512F and FMA; `p` is `n x n` and `v` `n x m`, column-major.
    #[target_feature(enable = "avx512f,fma")]
    pub unsafe fn subtract_avx512(p: &mut [Real], v: &[Real], n: usize) {
        debug_assert!(p.len() == n * n && v.len().is_multiple_of(n));
        let m = v.len() / n;
        let (row_end, col_end) = (n / ROWS_512 * ROWS_512, n / COLS_512 * COLS_512);
        let (pp, vp) = (p.as_mut_ptr(), v.as_ptr());
        for j0 in (0..col_end).step_by(COLS_512) {
            for i0 in (0..row_end).step_by(ROWS_512) {
                // SAFETY: rows i0..i0+16 <= n and columns j0..j0+8 <= n of P, rows i0..i0+16 and j0..j0+8 of
                // the m columns of V: all inside the slices.
                unsafe {
                    let at = |q: usize, half: usize| pp.add((j0 + q) * n + i0 + 8 * half);
                    let mut lo = [_mm512_setzero_pd(); COLS_512];
                    let mut hi = [_mm512_setzero_pd(); COLS_512];
                    for q in 0..COLS_512 {
                        lo[q] = _mm512_loadu_pd(at(q, 0));
                        hi[q] = _mm512_loadu_pd(at(q, 1));
                    }
                    for l in 0..m {
                        let column = vp.add(l * n);
                        let (a_lo, a_hi) = (
                            _mm512_loadu_pd(column.add(i0)),
                            _mm512_loadu_pd(column.add(i0 + 8)),
                        );
                        for q in 0..COLS_512 {
                            let c = _mm512_set1_pd(*column.add(j0 + q));
                            lo[q] = _mm512_fnmadd_pd(a_lo, c, lo[q]); // p - v_il v_jl, one rounding
                            hi[q] = _mm512_fnmadd_pd(a_hi, c, hi[q]);
                        }
                    }
                    for q in 0..COLS_512 {
                        _mm512_storeu_pd(at(q, 0), lo[q]);
                        _mm512_storeu_pd(at(q, 1), hi[q]);
                    }
                }
            }
        }
        subtract_entries(p, v, n, row_end..n, 0..col_end);
        subtract_entries(p, v, n, 0..n, col_end..n);
    }

    /// Rows and columns of an AVX2 tile: 2 vectors of 4 rows, in 4 columns.
    const ROWS_256: usize = 8;
    const COLS_256: usize = 4;

    /// # Safety
    /// The CPU must have AVX2 and FMA; `p` is `n x n` and `v` `n x m`, column-major.
    #[target_feature(enable = "avx2,fma")]
    pub unsafe fn subtract_avx2(p: &mut [Real], v: &[Real], n: usize) {
        debug_assert!(p.len() == n * n && v.len().is_multiple_of(n));
        let m = v.len() / n;
        let (row_end, col_end) = (n / ROWS_256 * ROWS_256, n / COLS_256 * COLS_256);
        let (pp, vp) = (p.as_mut_ptr(), v.as_ptr());
        for j0 in (0..col_end).step_by(COLS_256) {
            for i0 in (0..row_end).step_by(ROWS_256) {
                // SAFETY: as in `subtract_avx512`, with 8-row, 4-column tiles.
                unsafe {
                    let at = |q: usize, half: usize| pp.add((j0 + q) * n + i0 + 4 * half);
                    let mut lo = [_mm256_setzero_pd(); COLS_256];
                    let mut hi = [_mm256_setzero_pd(); COLS_256];
                    for q in 0..COLS_256 {
                        lo[q] = _mm256_loadu_pd(at(q, 0));
                        hi[q] = _mm256_loadu_pd(at(q, 1));
                    }
                    for l in 0..m {
                        let column = vp.add(l * n);
                        let (a_lo, a_hi) = (
                            _mm256_loadu_pd(column.add(i0)),
                            _mm256_loadu_pd(column.add(i0 + 4)),
                        );
                        for q in 0..COLS_256 {
                            let c = _mm256_set1_pd(*column.add(j0 + q));
                            lo[q] = _mm256_fnmadd_pd(a_lo, c, lo[q]);
                            hi[q] = _mm256_fnmadd_pd(a_hi, c, hi[q]);
                        }
                    }
                    for q in 0..COLS_256 {
                        _mm256_storeu_pd(at(q, 0), lo[q]);
                        _mm256_storeu_pd(at(q, 1), hi[q]);
                    }
                }
            }
        }
        subtract_entries(p, v, n, row_end..n, 0..col_end);
        subtract_entries(p, v, n, 0..n, col_end..n);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic dense symmetric matrix and a thin factor with entries of mixed sign and size.
    fn inputs(n: usize, m: usize) -> (DMatrix<Real>, DMatrix<Real>) {
        let a = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 13) % 11) as Real / 11.0 - 0.4);
        let p = &a * a.transpose() + DMatrix::identity(n, n) * 0.1;
        let v = DMatrix::from_fn(n, m, |i, l| {
            (((i * 5 + l * 3) % 13) as Real * 0.07 - 0.4) * (1.0 + (i % 17) as Real).sqrt()
        });
        (p, v)
    }

    /// Each entry computed alone, terms in order: the definition.
    fn reference(p: &DMatrix<Real>, v: &DMatrix<Real>) -> DMatrix<Real> {
        let n = p.nrows();
        DMatrix::from_fn(n, n, |i, j| entry(p[(i, j)], v.as_slice(), n, i, j))
    }

    fn bits(m: &DMatrix<Real>) -> Vec<u64> {
        m.iter().map(|x| x.to_bits()).collect()
    }

    const SIZES: [usize; 14] = [1, 2, 3, 4, 7, 8, 9, 15, 16, 17, 31, 33, 257, 300];

    /// Every path the machine can run gives the reference bit for bit, for sizes around the tile edges and for
    /// one to eleven terms; the result is exactly symmetric and equals `P - V V^T` to rounding.
    #[test]
    fn every_path_gives_the_reference_bit_for_bit() {
        type Path = (&'static str, fn(&mut [Real], &[Real], usize));
        let mut paths: Vec<Path> = vec![("portable", subtract_portable)];
        #[cfg(target_arch = "x86_64")]
        {
            if x86::has_avx512() {
                // SAFETY: the features were detected.
                paths.push(("avx512", |p, v, n| unsafe { x86::subtract_avx512(p, v, n) }));
            }
            if x86::has_avx2() {
                // SAFETY: the features were detected.
                paths.push(("avx2", |p, v, n| unsafe { x86::subtract_avx2(p, v, n) }));
            }
        }
        for n in SIZES {
            for m in [1, 2, 3, 10, 11] {
                let (p, v) = inputs(n, m);
                let expected = reference(&p, &v);
                let dense = &p - &v * v.transpose();
                assert!(
                    (&expected - &dense).amax() <= 1e-14 * p.amax(),
                    "n = {n}, m = {m}: the reference is not P - V V^T"
                );
                assert_eq!(bits(&expected), bits(&expected.transpose()), "n = {n}");
                for (name, path) in &paths {
                    let mut got = p.clone();
                    path(got.as_mut_slice(), v.as_slice(), n);
                    assert_eq!(bits(&got), bits(&expected), "{name}: n = {n}, m = {m}");
                }
                let mut dispatched = p.clone();
                subtract_gram(&mut dispatched, &v);
                assert_eq!(bits(&dispatched), bits(&expected), "dispatch: n = {n}");
            }
        }
    }

    /// The terms are fused: the result differs from the separately rounded `p - v_il * v_jl` where that
    /// rounding matters, so a path that multiplied and subtracted apart would fail the test above.
    #[test]
    fn the_terms_are_fused() {
        // v = 1 + 2^-30: v^2 = 1 + 2^-29 + 2^-60, whose last term a separate product rounds away
        let x = 1.0 + (2.0 as Real).powi(-30);
        let mut p = DMatrix::from_element(1, 1, 1.0 + (2.0 as Real).powi(-29));
        let v = DMatrix::from_element(1, 1, x);
        subtract_gram(&mut p, &v);
        assert_eq!(p[(0, 0)], -(2.0 as Real).powi(-60));
        assert_eq!((1.0 + (2.0 as Real).powi(-29)) - x * x, 0.0);
    }

    #[test]
    fn no_terms_leave_the_matrix_alone() {
        let (p, _) = inputs(9, 1);
        let mut got = p.clone();
        subtract_gram(&mut got, &DMatrix::zeros(9, 0));
        assert_eq!(got, p);
    }
}
