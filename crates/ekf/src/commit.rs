//! The commit of a correction to the dense symmetric covariance `P` (`n x n`), the one O(n^2 m) loop of an
//! update: `P -= V V^T` in the standard form ([`subtract_gram`]), `P += V V^T - (K B^T + B K^T)` in the Joseph
//! form ([`add_joseph`]), with thin `V`, `K`, `B` (`n x m`, two columns per observation).
//!
//! Only the lower triangle (diagonal included) is computed: the filter keeps `P` by its lower triangle (see
//! [`crate::symmetric`]), which halves the multiply-adds and the memory traffic. Entries above the diagonal are
//! unspecified on entry and on exit (the tiles that straddle the diagonal compute some of them anyway).
//!
//! Each entry is computed on its own with a fixed sequence of floating-point operations:
//! - standard: `p_ij <- fma(-v_il, v_jl, p_ij)` for `l = 0, 1, …, m - 1`, one correctly rounded fused
//!   multiply-add per term (IEEE 754 `fusedMultiplyAdd`);
//! - Joseph, per pair of columns `l, l + 1`: `p_ij <- p_ij + (gram - cross)` with
//!   `gram = v_il v_jl + v_i,l+1 v_j,l+1` and `cross = (k_il b_jl + b_il k_jl) + (k_i,l+1 b_j,l+1 + b_i,l+1 k_j,l+1)`,
//!   products and sums rounded apart (a fused form would not be symmetric in `i, j`).
//!
//! Hence `(j, i)` would see exactly the operations of `(i, j)` (products and sums of two commute exactly): the
//! lower triangle is all of the result. It is the same bit for bit on every path below and every machine: a SIMD lane does to its entry exactly what
//! the portable loop does, and an FMA is correctly rounded wherever it runs (in software on a CPU without one,
//! which is slow but still exact).
//!
//! For the few terms of a step the loop is compute-bound unless each loaded row of the terms serves several
//! columns: the SIMD paths keep a tile of `P` in registers while all the terms are applied, loading the tile's
//! rows of the terms once per term for all its columns (standard: 16 rows x 8 columns with AVX-512, 8 x 4 with
//! AVX2; Joseph: 8 x 8 and 4 x 4). Chosen at run time; elsewhere a portable loop over 256-row strips of a column,
//! which stay in the L1 cache while the terms are applied.

use crate::{DMatrix, Real};

/// `p -= v v^T` on the lower triangle, in place; `p` must be `n x n`, `v` `n x m`.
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
            return unsafe { x86::avx512::subtract(p, v, n) };
        }
        if x86::has_avx2() {
            // SAFETY: as above.
            return unsafe { x86::avx2::subtract(p, v, n) };
        }
    }
    subtract_portable(p, v, n);
}

/// `p += v v^T - (k b^T + b k^T)` on the lower triangle, in place; `p` must be `n x n`, `v`, `k`, `b` `n x m`
/// with `m` even (two columns per observation).
pub(crate) fn add_joseph(
    p: &mut DMatrix<Real>,
    v: &DMatrix<Real>,
    k: &DMatrix<Real>,
    b: &DMatrix<Real>,
) {
    let n = p.nrows();
    let m = v.ncols();
    assert!(
        p.ncols() == n
            && m.is_multiple_of(2)
            && [v, k, b].iter().all(|t| t.nrows() == n && t.ncols() == m),
        "add_joseph: P is {}x{}, V {}x{}, K {}x{}, B {}x{}",
        p.nrows(),
        p.ncols(),
        v.nrows(),
        m,
        k.nrows(),
        k.ncols(),
        b.nrows(),
        b.ncols()
    );
    if m == 0 {
        return;
    }
    let terms = Joseph {
        v: v.as_slice(),
        k: k.as_slice(),
        b: b.as_slice(),
        n,
    };
    let p = p.as_mut_slice();
    #[cfg(target_arch = "x86_64")]
    {
        if x86::has_avx512() {
            // SAFETY: the CPU has the features the function is compiled for; the slices are `n x n` and `n x m`
            // column-major (checked above).
            return unsafe { x86::avx512::joseph(p, &terms) };
        }
        if x86::has_avx2() {
            // SAFETY: as above.
            return unsafe { x86::avx2::joseph(p, &terms) };
        }
    }
    joseph_portable(p, &terms);
}

/// The Joseph-form terms, column-major, `n` rows each.
struct Joseph<'a> {
    v: &'a [Real],
    k: &'a [Real],
    b: &'a [Real],
    n: usize,
}

impl Joseph<'_> {
    fn pairs(&self) -> impl Iterator<Item = usize> + use<> {
        (0..self.v.len() / self.n / 2).map(|q| 2 * q)
    }

    /// Entry `(i, j)` after all the terms: the reference every path agrees with.
    #[inline(always)]
    fn entry(&self, x: Real, i: usize, j: usize) -> Real {
        let (v, k, b, n) = (self.v, self.k, self.b, self.n);
        let mut x = x;
        for l in self.pairs() {
            let (l0, l1) = (l * n, (l + 1) * n);
            let gram = v[l0 + i] * v[l0 + j] + v[l1 + i] * v[l1 + j];
            let cross = (k[l0 + i] * b[l0 + j] + b[l0 + i] * k[l0 + j])
                + (k[l1 + i] * b[l1 + j] + b[l1 + i] * k[l1 + j]);
            x += gram - cross;
        }
        x
    }
}

/// The portable Joseph path: column by column from the diagonal down, a strip of rows at a time, every pair of
/// terms applied to the strip in order.
fn joseph_portable(p: &mut [Real], t: &Joseph<'_>) {
    let n = t.n;
    let rows = |data: &[Real], l: usize, i0: usize, len: usize| -> std::ops::Range<usize> {
        debug_assert!(data.len() >= (l + 1) * n);
        l * n + i0..l * n + i0 + len
    };
    for (j, column) in p.chunks_exact_mut(n).enumerate() {
        for (s, strip) in column[j..].chunks_mut(STRIP).enumerate() {
            let (i0, len) = (j + s * STRIP, strip.len());
            for l in t.pairs() {
                let at_j = |data: &[Real], l: usize| data[l * n + j];
                let (vj0, vj1, kj0, kj1, bj0, bj1) = (
                    at_j(t.v, l),
                    at_j(t.v, l + 1),
                    at_j(t.k, l),
                    at_j(t.k, l + 1),
                    at_j(t.b, l),
                    at_j(t.b, l + 1),
                );
                // equal lengths up front, so the loop runs without bounds checks
                let (v0, v1, k0, k1, b0, b1) = (
                    &t.v[rows(t.v, l, i0, len)],
                    &t.v[rows(t.v, l + 1, i0, len)],
                    &t.k[rows(t.k, l, i0, len)],
                    &t.k[rows(t.k, l + 1, i0, len)],
                    &t.b[rows(t.b, l, i0, len)],
                    &t.b[rows(t.b, l + 1, i0, len)],
                );
                for (i, pij) in strip.iter_mut().enumerate() {
                    let gram = v0[i] * vj0 + v1[i] * vj1;
                    let cross = (k0[i] * bj0 + b0[i] * kj0) + (k1[i] * bj1 + b1[i] * kj1);
                    *pij += gram - cross;
                }
            }
        }
    }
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

/// The portable path: column by column from the diagonal down, a strip of rows at a time, every term applied to
/// the strip in order.
#[inline(always)]
fn subtract_portable(p: &mut [Real], v: &[Real], n: usize) {
    for (j, column) in p.chunks_exact_mut(n).enumerate() {
        for (s, strip) in column[j..].chunks_mut(STRIP).enumerate() {
            let i0 = j + s * STRIP;
            for v_l in v.chunks_exact(n) {
                let c = v_l[j];
                for (pij, vil) in strip.iter_mut().zip(&v_l[i0..]) {
                    *pij = (-vil).mul_add(c, *pij);
                }
            }
        }
    }
}

/// The entries on or below the diagonal of the rows `rows` in the columns `cols`, each set to `f(p_ij, i, j)`
/// (the edges the SIMD tiles do not cover).
#[inline(always)]
fn correct_entries(
    p: &mut [Real],
    n: usize,
    rows: std::ops::Range<usize>,
    cols: std::ops::Range<usize>,
    f: impl Fn(Real, usize, usize) -> Real,
) {
    for j in cols {
        for i in rows.start.max(j)..rows.end {
            p[j * n + i] = f(p[j * n + i], i, j);
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod x86 {
    pub fn has_avx512() -> bool {
        is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("fma")
    }

    pub fn has_avx2() -> bool {
        is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")
    }

    /// The two kernels for one instruction set: `$vec` holds `$lanes` rows of a column; a standard-form tile is
    /// `$gram_vecs` vectors (`$gram_vecs * $lanes` rows) by `$gram_cols` columns, a Joseph tile (six term rows
    /// live per pair) one vector by `$joseph_cols` columns. Intrinsics: unaligned load/store, broadcast,
    /// `p - a b` fused, and the separately rounded `*`, `+`, `-`.
    macro_rules! kernels {
        ($isa:ident, $features:literal, $vec:ty, $lanes:literal, $gram_vecs:literal, $gram_cols:literal,
         $joseph_cols:literal, $zero:ident, $load:ident, $store:ident, $set1:ident, $fnmadd:ident, $mul:ident,
         $add:ident, $sub:ident) => {
            pub mod $isa {
                use std::arch::x86_64::*;

                use super::super::{Joseph, Real, correct_entries, entry};

                /// `p -= v v^T` on the lower triangle, tile by tile; the edges one entry at a time.
                ///
                /// # Safety
                /// The CPU must have the features this is compiled for; `p` is `n x n` and `v` `n x m`,
                /// column-major.
                #[target_feature(enable = $features)]
                pub unsafe fn subtract(p: &mut [Real], v: &[Real], n: usize) {
                    debug_assert!(p.len() == n * n && v.len().is_multiple_of(n));
                    const ROWS: usize = $gram_vecs * $lanes;
                    let m = v.len() / n;
                    let (row_end, col_end) = (n / ROWS * ROWS, n / $gram_cols * $gram_cols);
                    let (pp, vp) = (p.as_mut_ptr(), v.as_ptr());
                    for j0 in (0..col_end).step_by($gram_cols) {
                        // from the tile that holds the diagonal entry (j0, j0) down
                        for i0 in (j0 / ROWS * ROWS..row_end).step_by(ROWS) {
                            // SAFETY: rows i0..i0+ROWS <= n and columns j0..j0+cols <= n of P, and the same
                            // rows of the m columns of V: all inside the slices.
                            unsafe {
                                let at =
                                    |q: usize, r: usize| pp.add((j0 + q) * n + i0 + $lanes * r);
                                let mut acc = [[$zero(); $gram_vecs]; $gram_cols];
                                for (q, column) in acc.iter_mut().enumerate() {
                                    for (r, x) in column.iter_mut().enumerate() {
                                        *x = $load(at(q, r));
                                    }
                                }
                                for l in 0..m {
                                    let v_l = vp.add(l * n);
                                    let mut a = [$zero(); $gram_vecs];
                                    for (r, x) in a.iter_mut().enumerate() {
                                        *x = $load(v_l.add(i0 + $lanes * r));
                                    }
                                    for (q, column) in acc.iter_mut().enumerate() {
                                        let c = $set1(*v_l.add(j0 + q));
                                        for (x, a) in column.iter_mut().zip(&a) {
                                            *x = $fnmadd(*a, c, *x); // p - v_il v_jl, one rounding
                                        }
                                    }
                                }
                                for (q, column) in acc.iter().enumerate() {
                                    for (r, x) in column.iter().enumerate() {
                                        $store(at(q, r), *x);
                                    }
                                }
                            }
                        }
                    }
                    let f = |x, i, j| entry(x, v, n, i, j);
                    correct_entries(p, n, row_end..n, 0..col_end, f);
                    correct_entries(p, n, 0..n, col_end..n, f);
                }

                /// `p += v v^T - (k b^T + b k^T)` on the lower triangle, tile by tile, each pair of terms in the
                /// reference's order `acc + (gram - cross)`; the edges one entry at a time.
                ///
                /// # Safety
                /// As for [`subtract`], with the terms `n x m`.
                #[target_feature(enable = $features)]
                pub unsafe fn joseph(p: &mut [Real], t: &Joseph<'_>) {
                    let n = t.n;
                    debug_assert!(p.len() == n * n);
                    const COLS: usize = $joseph_cols;
                    let (row_end, col_end) = (n / $lanes * $lanes, n / COLS * COLS);
                    let (pp, vp, kp, bp) =
                        (p.as_mut_ptr(), t.v.as_ptr(), t.k.as_ptr(), t.b.as_ptr());
                    for j0 in (0..col_end).step_by(COLS) {
                        for i0 in (j0 / $lanes * $lanes..row_end).step_by($lanes) {
                            // SAFETY: as in `subtract`, with one vector of rows.
                            unsafe {
                                let at = |q: usize| pp.add((j0 + q) * n + i0);
                                let mut acc = [$zero(); COLS];
                                for (q, x) in acc.iter_mut().enumerate() {
                                    *x = $load(at(q));
                                }
                                for l in t.pairs() {
                                    let (l0, l1) = (l * n, (l + 1) * n);
                                    let rows =
                                        |base: *const Real, l: usize| $load(base.add(l + i0));
                                    let (v0, v1) = (rows(vp, l0), rows(vp, l1));
                                    let (k0, k1) = (rows(kp, l0), rows(kp, l1));
                                    let (b0, b1) = (rows(bp, l0), rows(bp, l1));
                                    for (q, x) in acc.iter_mut().enumerate() {
                                        let at_j = |base: *const Real, l: usize| {
                                            $set1(*base.add(l + j0 + q))
                                        };
                                        let gram =
                                            $add($mul(v0, at_j(vp, l0)), $mul(v1, at_j(vp, l1)));
                                        let cross0 =
                                            $add($mul(k0, at_j(bp, l0)), $mul(b0, at_j(kp, l0)));
                                        let cross1 =
                                            $add($mul(k1, at_j(bp, l1)), $mul(b1, at_j(kp, l1)));
                                        *x = $add(*x, $sub(gram, $add(cross0, cross1)));
                                    }
                                }
                                for (q, x) in acc.iter().enumerate() {
                                    $store(at(q), *x);
                                }
                            }
                        }
                    }
                    let f = |x, i, j| t.entry(x, i, j);
                    correct_entries(p, n, row_end..n, 0..col_end, f);
                    correct_entries(p, n, 0..n, col_end..n, f);
                }
            }
        };
    }

    kernels!(
        avx512,
        "avx512f,fma",
        __m512d,
        8,
        2,
        8,
        8,
        _mm512_setzero_pd,
        _mm512_loadu_pd,
        _mm512_storeu_pd,
        _mm512_set1_pd,
        _mm512_fnmadd_pd,
        _mm512_mul_pd,
        _mm512_add_pd,
        _mm512_sub_pd
    );
    kernels!(
        avx2,
        "avx2,fma",
        __m256d,
        4,
        2,
        4,
        4,
        _mm256_setzero_pd,
        _mm256_loadu_pd,
        _mm256_storeu_pd,
        _mm256_set1_pd,
        _mm256_fnmadd_pd,
        _mm256_mul_pd,
        _mm256_add_pd,
        _mm256_sub_pd
    );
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

    /// The entries on and below the diagonal, column by column: what the commit is defined on.
    fn lower_bits(m: &DMatrix<Real>) -> Vec<u64> {
        let n = m.nrows();
        (0..n)
            .flat_map(|j| (j..n).map(move |i| (i, j)))
            .map(|ij| m[ij].to_bits())
            .collect()
    }

    /// `p` with its strictly upper entries spoiled, so that a path which read them would be caught.
    fn spoiled_above(p: &DMatrix<Real>) -> DMatrix<Real> {
        DMatrix::from_fn(p.nrows(), p.ncols(), |i, j| {
            if i < j { Real::NAN } else { p[(i, j)] }
        })
    }

    const SIZES: [usize; 14] = [1, 2, 3, 4, 7, 8, 9, 15, 16, 17, 31, 33, 257, 300];

    /// Every path the machine can run gives the reference's lower triangle bit for bit, for sizes around the tile
    /// edges and for one to eleven terms, without reading above the diagonal; the reference is exactly symmetric
    /// and equals `P - V V^T` to rounding.
    #[test]
    fn every_path_gives_the_reference_bit_for_bit() {
        type Path = (&'static str, fn(&mut [Real], &[Real], usize));
        let mut paths: Vec<Path> = vec![("portable", subtract_portable)];
        #[cfg(target_arch = "x86_64")]
        {
            if x86::has_avx512() {
                // SAFETY: the features were detected.
                paths.push(("avx512", |p, v, n| unsafe {
                    x86::avx512::subtract(p, v, n)
                }));
            }
            if x86::has_avx2() {
                // SAFETY: the features were detected.
                paths.push(("avx2", |p, v, n| unsafe { x86::avx2::subtract(p, v, n) }));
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
                    let mut got = spoiled_above(&p);
                    path(got.as_mut_slice(), v.as_slice(), n);
                    assert_eq!(
                        lower_bits(&got),
                        lower_bits(&expected),
                        "{name}: n = {n}, m = {m}"
                    );
                }
                let mut dispatched = spoiled_above(&p);
                subtract_gram(&mut dispatched, &v);
                assert_eq!(
                    lower_bits(&dispatched),
                    lower_bits(&expected),
                    "dispatch: n = {n}"
                );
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

    /// The Joseph paths the machine can run give the reference's lower triangle bit for bit, for sizes around the
    /// tile edges and one to five pairs of terms, without reading above the diagonal; the reference is exactly
    /// symmetric and equals `P + V V^T - (K B^T + B K^T)`.
    #[test]
    fn every_joseph_path_gives_the_reference_bit_for_bit() {
        type Path = (&'static str, fn(&mut [Real], &Joseph<'_>));
        let mut paths: Vec<Path> = vec![("portable", joseph_portable)];
        #[cfg(target_arch = "x86_64")]
        {
            if x86::has_avx512() {
                // SAFETY: the features were detected.
                paths.push(("avx512", |p, t| unsafe { x86::avx512::joseph(p, t) }));
            }
            if x86::has_avx2() {
                // SAFETY: the features were detected.
                paths.push(("avx2", |p, t| unsafe { x86::avx2::joseph(p, t) }));
            }
        }
        for n in SIZES {
            for m in [2, 4, 10] {
                let (p, v) = inputs(n, m);
                let k = DMatrix::from_fn(n, m, |i, l| ((i * 3 + l * 7) % 11) as Real * 0.05 - 0.25);
                let b = DMatrix::from_fn(n, m, |i, l| ((i * 11 + l * 5) % 7) as Real * 0.3 - 1.0);
                let terms = Joseph {
                    v: v.as_slice(),
                    k: k.as_slice(),
                    b: b.as_slice(),
                    n,
                };
                let expected = DMatrix::from_fn(n, n, |i, j| terms.entry(p[(i, j)], i, j));
                let dense = &p + &v * v.transpose() - (&k * b.transpose() + &b * k.transpose());
                assert!(
                    (&expected - &dense).amax() <= 1e-13 * dense.amax().max(p.amax()),
                    "n = {n}, m = {m}: the reference is not the Joseph form"
                );
                assert_eq!(bits(&expected), bits(&expected.transpose()), "n = {n}");
                for (name, path) in &paths {
                    let mut got = spoiled_above(&p);
                    path(got.as_mut_slice(), &terms);
                    assert_eq!(
                        lower_bits(&got),
                        lower_bits(&expected),
                        "{name}: n = {n}, m = {m}"
                    );
                }
                let mut dispatched = spoiled_above(&p);
                add_joseph(&mut dispatched, &v, &k, &b);
                assert_eq!(
                    lower_bits(&dispatched),
                    lower_bits(&expected),
                    "dispatch: n = {n}"
                );
            }
        }
    }

    #[test]
    fn no_terms_leave_the_matrix_alone() {
        let (p, _) = inputs(9, 1);
        let mut got = p.clone();
        subtract_gram(&mut got, &DMatrix::zeros(9, 0));
        let none = DMatrix::zeros(9, 0);
        add_joseph(&mut got, &none, &none, &none);
        assert_eq!(got, p);
    }
}
