//! The O(N^2) machinery of a correction, kept apart from the bookkeeping in `filter.rs`.
//!
//! An update never touches the filter's covariance until it has succeeded. It keeps the corrected covariance
//! as `Sigma = Sigma0 + U C U^T`, with `U` `n x m` and `C` `m x m` small (`m = 2k` for `k` observations, `4k` in
//! Joseph form), so that everything an observation needs is O(N m):
//!
//! ```text
//! B = Sigma H^T = Sigma0 H^T + U C (H U)^T        (Sigma0 H^T from H's 5 non-zero columns)
//! S = H B + Q,   K = B S^-1 (Cholesky)
//! standard:  Sigma' = Sigma - K S K^T                                  -> U += [K],    C += [-S]
//! Joseph:    Sigma' = (I - K H) Sigma (I - K H)^T + K Q K^T
//!                   = Sigma - K B^T - B K^T + K S K^T                  -> U += [K B],  C += [S -I; -I 0]
//! ```
//!
//! (the Joseph expansion uses `H Sigma = B^T` and `H Sigma H^T + Q = S`; it is exact, with no assumption that K
//! is optimal). The commit then applies `U C U^T` in one pass over the lower triangle, mirrored, so the
//! covariance is exactly symmetric: one rank-m update instead of k rank-2 ones.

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
    pub cov: &'a DMatrix<Real>,
    pub dim: usize,
    pub extra_variance: Real,
}

impl PriorCov<'_> {
    /// `Sigma0 H^T`, `dim x 2k`, from the five non-zero columns of each block.
    fn times_ht(&self, blocks: &[HBlock]) -> DMatrix<Real> {
        let n = self.cov.nrows();
        let mut b = DMatrix::zeros(self.dim, 2 * blocks.len());
        for (k, block) in blocks.iter().enumerate() {
            for row in 0..2 {
                let mut out = b.column_mut(2 * k + row);
                for c in 0..3 {
                    let h = block.dz_dpose[(row, c)];
                    out.rows_mut(0, n).axpy(h, &self.cov.column(c), 1.0);
                }
                for c in 0..2 {
                    let h = block.dz_dlandmark[(row, c)];
                    let col = block.col + c;
                    if col < n {
                        out.rows_mut(0, n).axpy(h, &self.cov.column(col), 1.0);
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
        let n = self.cov.nrows();
        let mut out = DMatrix::zeros(rows, self.dim);
        out.view_mut((0, 0), (rows, n))
            .copy_from(&self.cov.rows(0, rows));
        out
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

/// The correction accumulated so far: `Sigma = Sigma0 + U C U^T`.
pub(crate) struct LowRank {
    u: DMatrix<Real>,
    c: DMatrix<Real>,
}

impl LowRank {
    pub fn new(dim: usize) -> Self {
        Self {
            u: DMatrix::zeros(dim, 0),
            c: DMatrix::zeros(0, 0),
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

    /// Records the covariance correction of a gain `k = b s^-1`.
    pub fn push(
        &mut self,
        form: CovarianceUpdate,
        k: &DMatrix<Real>,
        b: &DMatrix<Real>,
        s: &DMatrix<Real>,
    ) {
        let r = k.ncols();
        let (u_block, c_block) = match form {
            CovarianceUpdate::Standard => (k.clone(), -s),
            CovarianceUpdate::Joseph => {
                let mut u = DMatrix::zeros(k.nrows(), 2 * r);
                u.columns_mut(0, r).copy_from(k);
                u.columns_mut(r, r).copy_from(b);
                let mut c = DMatrix::zeros(2 * r, 2 * r);
                c.view_mut((0, 0), (r, r)).copy_from(s);
                for i in 0..r {
                    c[(i, r + i)] = -1.0;
                    c[(r + i, i)] = -1.0;
                }
                (u, c)
            }
        };
        let (m, p) = (self.u.ncols(), u_block.ncols());
        let mut u =
            std::mem::replace(&mut self.u, DMatrix::zeros(0, 0)).resize_horizontally(m + p, 0.0);
        u.columns_mut(m, p).copy_from(&u_block);
        self.u = u;
        let mut c = std::mem::replace(&mut self.c, DMatrix::zeros(0, 0)).resize(m + p, m + p, 0.0);
        c.view_mut((m, m), (p, p)).copy_from(&c_block);
        self.c = c;
    }

    pub fn is_finite(&self) -> bool {
        self.u.iter().chain(self.c.iter()).all(|v| v.is_finite())
    }

    /// `cov += U C U^T`, computed on the lower triangle and mirrored, in column strips so that the mirroring
    /// stays in cache. `cov` must be `dim x dim` and symmetric; it stays exactly symmetric.
    pub fn apply(&self, cov: &mut DMatrix<Real>) {
        const STRIP: usize = 32;
        let m = self.u.ncols();
        if m == 0 {
            return;
        }
        let n = cov.nrows();
        let w = &self.u * &self.c;
        let (u, w) = (self.u.as_slice(), w.as_slice());
        let p = cov.as_mut_slice();
        for start in (0..n).step_by(STRIP) {
            let end = (start + STRIP).min(n);
            for j in start..end {
                let column = &mut p[j * n + j..(j + 1) * n];
                for l in 0..m {
                    let coeff = u[l * n + j];
                    for (pij, wil) in column.iter_mut().zip(&w[l * n + j..(l + 1) * n]) {
                        *pij += coeff * wil;
                    }
                }
            }
            for i in start + 1..n {
                for j in start..end.min(i) {
                    p[i * n + j] = p[j * n + i];
                }
            }
        }
    }
}
