//! The O(N^2) machinery of a correction, kept apart from the bookkeeping in `filter.rs`.
//!
//! An update never touches the filter's covariance until it has succeeded. It keeps the corrected covariance
//! as `Sigma = Sigma0 + U C U^T`, with `U` `n x m` and `C` `m x m` small (`m = 2k` for `k` observations, `6k` in
//! Joseph form), so that everything an observation needs is O(N m):
//!
//! ```text
//! B = Sigma H^T = Sigma0 H^T + U C (H U)^T        (Sigma0 H^T from H's 5 non-zero columns)
//! S = H B + Q = L L^T,   K = B S^-1 (Cholesky),   V = K L
//! standard:  Sigma' = Sigma - K S K^T = Sigma - V V^T                 -> U += [V],      C += [-I]
//! Joseph:    Sigma' = (I - K H) Sigma (I - K H)^T + K Q K^T
//!                   = Sigma + V V^T - (K B^T + B K^T)                 -> U += [V K B],  C += [I 0 0; 0 0 -I; 0 -I 0]
//! ```
//!
//! (the Joseph expansion uses `H Sigma = B^T` and `H Sigma H^T + Q = S`; it is exact, with no assumption that K
//! is optimal). The commit then applies all of it in one read+write pass over the covariance: the standard form
//! as `Sigma -= V V^T` in [`crate::commit`] (one fused multiply-add per term and entry), the Joseph form with each
//! entry computed as `p_ij + sum_l (v_il v_jl) - sum_r ((k_ir b_jr) + (b_ir k_jr))`. Either way `(i, j)` and
//! `(j, i)` would get the same floating-point operations (products and sums of two commute exactly), so the
//! commit computes the lower triangle only, the half the filter keeps, and the terms are used as written, not
//! re-factorised.

use crate::commit::{add_joseph, subtract_gram};
use crate::symmetric::SymmetricLower;
use crate::{CovarianceUpdate, DMatrix, Matrix2, Matrix2x3, Real};

/// One observation's two rows of the measurement Jacobian `H`: non-zero only in the three pose columns and the
/// landmark's two columns starting at `col`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct HBlock {
    pub dz_dpose: Matrix2x3<Real>,
    pub dz_dlandmark: Matrix2<Real>,
    pub col: usize,
}

/// The covariance before this update: the filter's `cov`, extended to `dim` with independent blocks
/// `extra_variance * I` for landmarks added with a prior in this update (not materialised until the commit).
pub(crate) struct PriorCov<'a> {
    cov: &'a SymmetricLower,
    dim: usize,
    extra_variance: Real,
    /// The pose columns and the columns of the landmarks this update observes (`gathered.0[k]` is column `k`
    /// of `gathered.1`), read once: above the diagonal a column is a row of the lower triangle, one cache line
    /// and one page per entry, which sequential updates would otherwise read once per observation.
    gathered: (Vec<usize>, DMatrix<Real>),
}

impl<'a> PriorCov<'a> {
    /// The prior `cov` extended to `dim`, with its pose columns and the columns `landmark_columns` (those within
    /// `cov`; each landmark's first column, the second follows it) read at once.
    pub fn new(
        cov: &'a SymmetricLower,
        dim: usize,
        extra_variance: Real,
        landmark_columns: impl IntoIterator<Item = usize>,
    ) -> Self {
        let n = cov.dim();
        let mut ids: Vec<usize> = (0..3)
            .chain(
                landmark_columns
                    .into_iter()
                    .filter(|&c| c + 1 < n)
                    .flat_map(|c| [c, c + 1]),
            )
            .collect();
        ids.sort_unstable();
        ids.dedup();
        let columns = cov.columns(&ids);
        Self {
            cov,
            dim,
            extra_variance,
            gathered: (ids, columns),
        }
    }

    /// `Sigma0 H^T`, `dim x 2k`, from the five non-zero columns of each block.
    fn times_ht(&self, blocks: &[HBlock]) -> DMatrix<Real> {
        let n = self.cov.dim();
        // the block's columns that were not gathered up front (none when the update's blocks are what `new` was
        // told), read now
        let (ids, gathered) = &self.gathered;
        let stored = |c: usize| c < n;
        let missing: Vec<usize> = (blocks.iter())
            .flat_map(|b| [b.col, b.col + 1])
            .filter(|&c| stored(c) && ids.binary_search(&c).is_err())
            .collect();
        let extra = self.cov.columns(&missing);
        // every stored column asked for below is in `ids` or in `missing`
        let column = |c: usize| match ids.binary_search(&c) {
            Ok(k) => gathered.column(k),
            Err(_) => extra.column(missing.iter().position(|&m| m == c).unwrap_or_default()),
        };
        let mut b = DMatrix::zeros(self.dim, 2 * blocks.len());
        for (k, block) in blocks.iter().enumerate() {
            for row in 0..2 {
                let mut out = b.column_mut(2 * k + row);
                for c in 0..3 {
                    let h = block.dz_dpose[(row, c)];
                    out.rows_mut(0, n).axpy(h, &column(c), 1.0);
                }
                for c in 0..2 {
                    let h = block.dz_dlandmark[(row, c)];
                    let col = block.col + c;
                    if stored(col) {
                        out.rows_mut(0, n).axpy(h, &column(col), 1.0);
                    } else {
                        out[col] += self.extra_variance * h;
                    }
                }
            }
        }
        b
    }

    /// The rows `0..rows` of `Sigma0` (`rows` within the old state, so no prior block is involved), all `dim`
    /// columns.
    fn top_rows(&self, rows: usize) -> DMatrix<Real> {
        let n = self.cov.dim();
        DMatrix::from_fn(
            rows,
            self.dim,
            |r, j| {
                if j < n { self.cov.get(r, j) } else { 0.0 }
            },
        )
    }
}

/// `H M` for the stacked blocks: `2k x cols`.
pub(crate) fn h_times(blocks: &[HBlock], m: &DMatrix<Real>) -> DMatrix<Real> {
    let mut out = DMatrix::zeros(2 * blocks.len(), m.ncols());
    for (k, block) in blocks.iter().enumerate() {
        let pose_rows = m.rows(0, 3);
        let landmark_rows = m.rows(block.col, 2);
        let mut rows = out.rows_mut(2 * k, 2);
        rows.gemm(1.0, &block.dz_dpose, &pose_rows, 0.0);
        rows.gemm(1.0, &block.dz_dlandmark, &landmark_rows, 1.0);
    }
    out
}

/// The gain `K = B S^-1` (`n x m`) from the Cholesky factor `l` of `S = L L^T` (`m x m`): `Y L^T = B` solved
/// forward, then `K L = Y` backward, a column at a time, each step an axpy over `n` contiguous rows. (Solving
/// `S K^T = B^T` instead transposes `B` and `K` and runs `n` tiny solves with strided access.)
///
/// `(Y L^T)_j = sum_{p <= j} y_p L_jp` and `(K L)_j = sum_{p >= j} k_p L_pj`, so
/// `y_j = (b_j - sum_{p < j} y_p L_jp) / L_jj` and `k_j = (y_j - sum_{p > j} k_p L_pj) / L_jj`;
/// `K = B L^-T L^-1 = B (L L^T)^-1`.
pub(crate) fn gain(b: &DMatrix<Real>, l: &DMatrix<Real>) -> DMatrix<Real> {
    let (n, m) = b.shape();
    debug_assert!(l.nrows() == m && l.ncols() == m);
    let mut k = b.clone();
    // column `target` -= a * column `source` (two distinct columns of the same storage)
    let axpy = |data: &mut [Real], target: usize, source: usize, a: Real| {
        let (t, s) = if source < target {
            let (head, tail) = data.split_at_mut(target * n);
            (&mut tail[..n], &head[source * n..(source + 1) * n])
        } else {
            let (head, tail) = data.split_at_mut(source * n);
            (&mut head[target * n..(target + 1) * n], &tail[..n])
        };
        for (y, x) in t.iter_mut().zip(s.iter()) {
            *y -= a * x;
        }
    };
    let data = k.as_mut_slice();
    for j in 0..m {
        for p in 0..j {
            axpy(data, j, p, l[(j, p)]);
        }
        data[j * n..(j + 1) * n]
            .iter_mut()
            .for_each(|y| *y /= l[(j, j)]);
    }
    for j in (0..m).rev() {
        for p in j + 1..m {
            axpy(data, j, p, l[(p, j)]);
        }
        data[j * n..(j + 1) * n]
            .iter_mut()
            .for_each(|y| *y /= l[(j, j)]);
    }
    k
}

/// The correction accumulated so far: `Sigma = Sigma0 + U C U^T`, and the same terms kept apart for the commit:
/// `sign * V V^T - (K B^T + B K^T)`.
pub(crate) struct LowRank {
    form: CovarianceUpdate,
    u: DMatrix<Real>,
    c: DMatrix<Real>,
    gram: DMatrix<Real>,
    gains: DMatrix<Real>,
    cross: DMatrix<Real>,
}

/// `a` with the columns of `b` appended (column-major: the storage grows at its end, amortised like a `Vec`).
fn append_columns(a: &mut DMatrix<Real>, b: &DMatrix<Real>) {
    let (n, m, p) = (a.nrows(), a.ncols(), b.ncols());
    debug_assert_eq!(b.nrows(), n);
    let mut data: Vec<Real> = std::mem::replace(a, DMatrix::zeros(n, 0)).data.into();
    data.extend_from_slice(b.as_slice());
    *a = DMatrix::from_vec(n, m + p, data);
}

impl LowRank {
    pub fn new(dim: usize, form: CovarianceUpdate) -> Self {
        let empty = || DMatrix::zeros(dim, 0);
        Self {
            form,
            u: empty(),
            c: DMatrix::zeros(0, 0),
            gram: empty(),
            gains: empty(),
            cross: empty(),
        }
    }

    /// `Sigma H^T` of the current (corrected) covariance.
    pub fn sigma_ht(&self, prior: &PriorCov<'_>, blocks: &[HBlock]) -> DMatrix<Real> {
        let mut b = prior.times_ht(blocks);
        if self.u.ncols() > 0 {
            let hu = h_times(blocks, &self.u);
            let c_hut = &self.c * hu.transpose();
            b.gemm(1.0, &self.u, &c_hut, 1.0);
        }
        b
    }

    /// The rows `0..rows` of the current covariance.
    pub fn top_rows(&self, prior: &PriorCov<'_>, rows: usize) -> DMatrix<Real> {
        let mut out = prior.top_rows(rows);
        if self.u.ncols() > 0 {
            let u_top = self.u.rows(0, rows);
            let c_ut = &self.c * self.u.transpose();
            out.gemm(1.0, &u_top, &c_ut, 1.0);
        }
        out
    }

    /// Records the covariance correction of the gain `k = b s^-1`; `l` is the Cholesky factor of `s`.
    pub fn push(&mut self, k: &DMatrix<Real>, b: &DMatrix<Real>, l: &DMatrix<Real>) {
        let r = k.ncols();
        let v = k * l;
        let (u_block, c_block) = match self.form {
            CovarianceUpdate::Standard => (v.clone(), -DMatrix::identity(r, r)),
            CovarianceUpdate::Joseph => {
                let mut u = DMatrix::zeros(k.nrows(), 3 * r);
                u.columns_mut(0, r).copy_from(&v);
                u.columns_mut(r, r).copy_from(k);
                u.columns_mut(2 * r, r).copy_from(b);
                let mut c = DMatrix::zeros(3 * r, 3 * r);
                for i in 0..r {
                    c[(i, i)] = 1.0;
                    c[(r + i, 2 * r + i)] = -1.0;
                    c[(2 * r + i, r + i)] = -1.0;
                }
                append_columns(&mut self.gains, k);
                append_columns(&mut self.cross, b);
                (u, c)
            }
        };
        append_columns(&mut self.gram, &v);
        let (m, p) = (self.u.ncols(), u_block.ncols());
        append_columns(&mut self.u, &u_block);
        let mut c = std::mem::replace(&mut self.c, DMatrix::zeros(0, 0)).resize(m + p, m + p, 0.0);
        c.view_mut((m, m), (p, p)).copy_from(&c_block);
        self.c = c;
    }

    /// The standard-form factor `V` (`dim x 2k`, the gains times the Cholesky factors of the innovation
    /// covariances): the correction is `-V V^T` (exactly so in the standard form; to rounding in the Joseph
    /// form, whose terms equal it for the optimal gain the filter uses).
    pub fn into_downdate(self) -> DMatrix<Real> {
        self.gram
    }

    pub fn is_finite(&self) -> bool {
        self.u.iter().chain(self.c.iter()).all(|v| v.is_finite())
    }

    /// `cov += U C U^T` in one pass over the lower triangle of `cov` (`dim x dim`, the storage of a
    /// [`SymmetricLower`]): `cov -= V V^T` ([`subtract_gram`]) in the standard form,
    /// `cov += V V^T - (K B^T + B K^T)` ([`add_joseph`]) in the Joseph form.
    pub fn apply(&self, cov: &mut DMatrix<Real>) {
        match self.form {
            CovarianceUpdate::Standard => subtract_gram(cov, &self.gram),
            CovarianceUpdate::Joseph => add_joseph(cov, &self.gram, &self.gains, &self.cross),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Matrix2, Matrix2x3};

    /// `p` after the commit, whole (the commit writes the lower triangle).
    fn committed(acc: &LowRank, p: &DMatrix<Real>) -> DMatrix<Real> {
        let mut lower = p.clone();
        acc.apply(&mut lower);
        SymmetricLower::from_lower(lower).full().clone()
    }

    /// A deterministic dense SPD matrix.
    fn spd(n: usize) -> DMatrix<Real> {
        let a = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 13) % 11) as Real / 11.0 - 0.4);
        &a * a.transpose() + DMatrix::identity(n, n) * 0.1
    }

    fn block(col: usize, t: Real) -> HBlock {
        HBlock {
            dz_dpose: Matrix2x3::new(-0.6, -0.8, 0.0, 0.3 + t, -0.2, -1.0),
            dz_dlandmark: Matrix2::new(0.6, 0.8, -0.3 - t, 0.2),
            col,
        }
    }

    fn dense_h(blocks: &[HBlock], n: usize) -> DMatrix<Real> {
        let mut h = DMatrix::zeros(2 * blocks.len(), n);
        for (k, b) in blocks.iter().enumerate() {
            h.view_mut((2 * k, 0), (2, 3)).copy_from(&b.dz_dpose);
            h.view_mut((2 * k, b.col), (2, 2))
                .copy_from(&b.dz_dlandmark);
        }
        h
    }

    /// The low-rank Joseph terms equal the dense product form for ANY gain, not only the optimal one.
    #[test]
    fn joseph_expansion_equals_the_product_form_for_a_suboptimal_gain() {
        let n = 3 + 2 * 20;
        let p = spd(n);
        let blocks = [block(7, 0.0), block(21, 0.1)];
        let q = DMatrix::from_diagonal(&crate::DVector::from_column_slice(&[
            0.01, 0.002, 0.03, 0.004,
        ]));
        let stored = SymmetricLower::from_lower(p.clone());
        let prior = PriorCov::new(&stored, n, 0.0, []);
        let acc = LowRank::new(n, CovarianceUpdate::Standard);
        let b = acc.sigma_ht(&prior, &blocks);
        let h = dense_h(&blocks, n);
        assert!(
            (&b - &p * h.transpose()).amax() < 1e-12 * p.amax(),
            "B = Sigma H^T from the sparse columns"
        );
        let s = h_times(&blocks, &b) + &q;
        let k_optimal = &b * s.clone().try_inverse().expect("S invertible");
        let k = &k_optimal * 1.1; // a deliberately wrong gain
        let l = s.clone().cholesky().expect("S is SPD").l();
        let mut joseph = LowRank::new(n, CovarianceUpdate::Joseph);
        joseph.push(&k, &b, &l);
        let got = committed(&joseph, &p);
        let i_kh = DMatrix::identity(n, n) - &k * &h;
        let expected = &i_kh * &p * i_kh.transpose() + &k * &q * k.transpose();
        assert!(
            (&got - &expected).amax() < 1e-12 * p.amax(),
            "{:e}",
            (&got - &expected).amax()
        );
        // the standard form with the wrong gain is not the same thing
        let mut standard = LowRank::new(n, CovarianceUpdate::Standard);
        standard.push(&k, &b, &l);
        let other = committed(&standard, &p);
        assert!((&other - &expected).amax() > 1e-4 * p.amax());
    }

    /// `apply` adds exactly the correction to the lower triangle, in both forms, for sizes around the strip height
    /// and across strips.
    #[test]
    fn apply_adds_the_low_rank_term_symmetrically() {
        for form in [CovarianceUpdate::Standard, CovarianceUpdate::Joseph] {
            for n in [3, 31, 255, 256, 257, 600] {
                let p = spd(n);
                let mut acc = LowRank::new(n, form);
                let b = DMatrix::from_fn(n, 2, |i, j| ((i + 3 * j) % 5) as Real * 0.1 - 0.2);
                let s = DMatrix::from_column_slice(2, 2, &[2.0, 0.3, 0.3, 1.0]);
                let l = s.clone().cholesky().expect("SPD").l();
                let k = &b * s.clone().try_inverse().expect("invertible");
                acc.push(&k, &b, &l);
                let got = committed(&acc, &p);
                let expected = &p - &k * &s * k.transpose();
                assert!(
                    (&got - &expected).amax() < 1e-13 * p.amax(),
                    "{form:?} n = {n}"
                );
            }
        }
    }

    /// The commit gives bit for bit what the plain entry-by-entry pass (terms in order) gives on and below the
    /// diagonal, over several pushes and across strips: fused multiply-adds in the standard form, products and
    /// sums in the Joseph form. The plain pass's result is exactly symmetric, so the lower triangle is all of it.
    #[test]
    fn apply_is_bit_identical_to_the_plain_pass() {
        for form in [CovarianceUpdate::Standard, CovarianceUpdate::Joseph] {
            for n in [5, 256, 300, 600] {
                let p = spd(n);
                let mut acc = LowRank::new(n, form);
                for push in 0..3 {
                    let r = 2 * (push + 1);
                    let b = DMatrix::from_fn(n, r, |i, j| {
                        (((i * 5 + j * 3 + push) % 13) as Real * 0.07 - 0.4)
                            * (1.0 + i as Real).sqrt()
                    });
                    let s =
                        DMatrix::from_fn(r, r, |i, j| if i == j { 2.0 + i as Real } else { 0.1 });
                    let l = s.clone().cholesky().expect("SPD").l();
                    let k = &b * s.clone().try_inverse().expect("invertible");
                    acc.push(&k, &b, &l);
                }
                let tiled = committed(&acc, &p);
                let (v, kk, bb) = (&acc.gram, &acc.gains, &acc.cross);
                let mut plain = p.clone();
                for j in 0..n {
                    for i in 0..n {
                        let mut x = plain[(i, j)];
                        for l in (0..v.ncols()).step_by(2) {
                            x = match form {
                                CovarianceUpdate::Standard => {
                                    let x = (-v[(i, l)]).mul_add(v[(j, l)], x);
                                    (-v[(i, l + 1)]).mul_add(v[(j, l + 1)], x)
                                }
                                CovarianceUpdate::Joseph => {
                                    let gram =
                                        v[(i, l)] * v[(j, l)] + v[(i, l + 1)] * v[(j, l + 1)];
                                    let cross = (kk[(i, l)] * bb[(j, l)] + bb[(i, l)] * kk[(j, l)])
                                        + (kk[(i, l + 1)] * bb[(j, l + 1)]
                                            + bb[(i, l + 1)] * kk[(j, l + 1)]);
                                    x + (gram - cross)
                                }
                            };
                        }
                        plain[(i, j)] = x;
                    }
                }
                let same = tiled
                    .iter()
                    .zip(plain.iter())
                    .all(|(a, b)| a.to_bits() == b.to_bits());
                assert!(
                    same,
                    "{form:?} n = {n}: the commit differs from the plain pass"
                );
                assert_eq!(plain, plain.transpose(), "{form:?} n = {n}");
            }
        }
    }

    /// The column sweeps give `B S^-1` to rounding, for one to ten observations.
    #[test]
    fn gain_is_b_times_the_inverse_of_s() {
        for m in [2, 4, 10] {
            let n = 37;
            let b = DMatrix::from_fn(n, m, |i, j| ((i * 5 + j * 3) % 13) as Real * 0.07 - 0.4);
            let s = spd(m) * 3.0 + DMatrix::identity(m, m);
            let chol = s.clone().cholesky().expect("SPD");
            let got = gain(&b, &chol.l());
            let expected = &b * s.clone().try_inverse().expect("invertible");
            assert!(
                (&got - &expected).amax() <= 1e-14 * expected.amax() * m as Real,
                "m = {m}: {:e}",
                (&got - &expected).amax()
            );
            assert!((&got * &s - &b).amax() <= 1e-13 * b.amax());
        }
    }

    /// A prior block `v I` beyond the stored covariance behaves as if it were materialised.
    #[test]
    fn prior_blocks_act_as_materialised() {
        let n = 7;
        let p = spd(n);
        let mut full = DMatrix::zeros(n + 2, n + 2);
        full.view_mut((0, 0), (n, n)).copy_from(&p);
        full[(n, n)] = 50.0;
        full[(n + 1, n + 1)] = 50.0;
        let blocks = [block(n, 0.2), block(3, 0.0)];
        let (p, full) = (
            SymmetricLower::from_lower(p),
            SymmetricLower::from_lower(full),
        );
        let virtual_prior = PriorCov::new(&p, n + 2, 50.0, [3, n]);
        let real_prior = PriorCov::new(&full, n + 2, 0.0, []);
        let acc = LowRank::new(n + 2, CovarianceUpdate::Standard);
        let a = acc.sigma_ht(&virtual_prior, &blocks);
        let b = acc.sigma_ht(&real_prior, &blocks);
        assert!((&a - &b).amax() < 1e-14 * full.full().amax());
        assert_eq!(
            acc.top_rows(&virtual_prior, 3),
            full.full().rows(0, 3).into_owned()
        );
    }
}
