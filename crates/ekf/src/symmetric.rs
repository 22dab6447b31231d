//! The filter's covariance, kept by its lower triangle.

use std::sync::{Mutex, OnceLock};

use crate::{DMatrix, Real};
use nalgebra::SMatrix;

/// A symmetric `n x n` matrix kept by its lower triangle (diagonal included), column-major.
///
/// Why: a correction of rank `m` costs `n^2 m` multiply-adds on the whole matrix, half of that on one triangle.
/// Mirroring the other half after each commit would be a transposed walk over the matrix, measured as dear as
/// the multiply-adds it saves. So the filter reads and writes only the lower triangle, and the whole matrix is
/// built when somebody asks for it ([`Self::full`]), once per change.
///
/// Invariant: the entries on and below the diagonal of [`Self::lower`] are the matrix; those above it are
/// unspecified (stale values, or whatever a tile straddling the diagonal computed there).
#[derive(Debug)]
pub(crate) struct SymmetricLower {
    lower: DMatrix<Real>,
    /// The whole matrix, built from `lower` on the first call of [`Self::full`] after a change.
    full: OnceLock<DMatrix<Real>>,
    /// The previous whole matrix's storage, for the next one: fresh memory costs a page fault per 4 KiB, more
    /// than the copy (a 32 MB matrix: ~30 ms against ~5).
    spare: Mutex<Option<DMatrix<Real>>>,
}

/// A clone starts without the whole matrix (built again if asked for): copying it would double the clone's cost.
impl Clone for SymmetricLower {
    fn clone(&self) -> Self {
        Self {
            lower: self.lower.clone(),
            full: OnceLock::new(),
            spare: Mutex::new(None),
        }
    }
}

impl SymmetricLower {
    /// The matrix whose lower triangle `m`'s is (nothing above the diagonal is read); `m` must be square.
    pub fn from_lower(m: DMatrix<Real>) -> Self {
        debug_assert!(m.is_square());
        Self {
            lower: m,
            full: OnceLock::new(),
            spare: Mutex::new(None),
        }
    }

    pub fn dim(&self) -> usize {
        self.lower.nrows()
    }

    /// The storage: the matrix on and below the diagonal, unspecified above.
    pub fn lower(&self) -> &DMatrix<Real> {
        &self.lower
    }

    /// The storage, to change on and below the diagonal; forgets the whole matrix built before.
    pub fn lower_mut(&mut self) -> &mut DMatrix<Real> {
        if let Some(full) = self.full.take() {
            *self
                .spare
                .get_mut()
                .unwrap_or_else(|poisoned| poisoned.into_inner()) = Some(full);
        }
        &mut self.lower
    }

    /// Entry `(i, j)`.
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> Real {
        self.lower[(i.max(j), i.min(j))]
    }

    /// The `K x K` block on the diagonal from `(k, k)`.
    pub fn diagonal_block<const K: usize>(&self, k: usize) -> SMatrix<Real, K, K> {
        SMatrix::from_fn(|r, c| self.get(k + r, k + c))
    }

    /// The columns `js` (`n x js.len()`). From the diagonal down a column is contiguous in the storage; above
    /// it, it is a row of the lower triangle, gathered in one sweep over the storage's columns for all of `js`
    /// (a row read alone would touch one cache line and one page per entry, for each column asked for).
    pub fn columns(&self, js: &[usize]) -> DMatrix<Real> {
        let n = self.dim();
        let storage = self.lower.as_slice();
        let mut out = DMatrix::zeros(n, js.len());
        for (k, &j) in js.iter().enumerate() {
            out.view_mut((j, k), (n - j, 1))
                .copy_from_slice(&storage[j * n + j..(j + 1) * n]);
        }
        let last = js.iter().copied().max().unwrap_or(0);
        for (i, column) in storage.chunks_exact(n).take(last).enumerate() {
            for (k, &j) in js.iter().enumerate() {
                if i < j {
                    out[(i, k)] = column[j];
                }
            }
        }
        out
    }

    /// The whole symmetric matrix: built on the first call after a change (a copy and a mirror, O(n^2)), then
    /// kept until the next change.
    pub fn full(&self) -> &DMatrix<Real> {
        self.full.get_or_init(|| {
            let spare = self.spare.lock().ok().and_then(|mut spare| spare.take());
            mirrored(&self.lower, spare)
        })
    }
}

/// `(m + m^T) / 2`: a small matrix made exactly symmetric (each pair of entries gets the same two operations).
pub(crate) fn symmetrised<const D: usize>(m: &SMatrix<Real, D, D>) -> SMatrix<Real, D, D> {
    (m + m.transpose()) * 0.5
}

/// Edge of the square tiles [`mirrored`] transposes: a tile's source and target column pieces stay in the L1
/// cache and its pages in the TLB.
const TILE: usize = 32;

/// The symmetric matrix whose lower triangle `lower`'s is, in `spare`'s storage when it has the size: the lower
/// triangle copied, the upper one transposed from it tile by tile (entry by entry, `(i, j) <- (j, i)` would read
/// a row: one cache line and one page per entry).
fn mirrored(lower: &DMatrix<Real>, spare: Option<DMatrix<Real>>) -> DMatrix<Real> {
    let n = lower.nrows();
    let mut out = match spare {
        Some(mut m) if m.shape() == lower.shape() => {
            m.copy_from(lower);
            m
        }
        _ => lower.clone(),
    };
    let (src, dst) = (lower.as_slice(), out.as_mut_slice());
    for j0 in (0..n).step_by(TILE) {
        let j1 = (j0 + TILE).min(n);
        for i0 in (0..j1).step_by(TILE) {
            // rows i of target columns j > i: entry j of source column i, read down the column
            for i in i0..(i0 + TILE).min(j1) {
                let column = &src[i * n..(i + 1) * n];
                for j in j0.max(i + 1)..j1 {
                    dst[j * n + i] = column[j];
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A symmetric matrix, and the same with everything above the diagonal spoiled.
    fn sample(n: usize) -> (DMatrix<Real>, SymmetricLower) {
        let a = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 5) as Real - 1.7);
        let s = &a * a.transpose();
        let spoiled = DMatrix::from_fn(n, n, |i, j| if i < j { Real::NAN } else { s[(i, j)] });
        (s, SymmetricLower::from_lower(spoiled))
    }

    #[test]
    fn every_read_sees_the_symmetric_matrix_and_nothing_above_the_diagonal() {
        let (s, m) = sample(9);
        assert_eq!(m.full(), &s);
        assert_eq!(m.get(2, 7), s[(2, 7)]);
        assert_eq!(m.get(7, 2), s[(7, 2)]);
        assert_eq!(
            m.diagonal_block::<3>(4),
            s.fixed_view::<3, 3>(4, 4).into_owned()
        );
        let js = [8, 0, 4, 5, 4];
        let got = m.columns(&js);
        for (k, &j) in js.iter().enumerate() {
            assert_eq!(got.column(k), s.column(j), "column {j}");
        }
        assert_eq!(m.columns(&[]).ncols(), 0);
    }

    #[test]
    fn the_whole_matrix_is_mirrored_across_tile_edges() {
        for n in [1, 63, 64, 65, 130] {
            let (s, m) = sample(n);
            assert_eq!(m.full(), &s, "n = {n}");
        }
    }

    #[test]
    fn a_change_through_lower_mut_rebuilds_the_whole_matrix() {
        let (s, mut m) = sample(4);
        assert_eq!(m.full(), &s);
        m.lower_mut()[(3, 1)] = 42.0;
        assert_eq!(m.full()[(1, 3)], 42.0);
        assert_eq!(m.full()[(3, 1)], 42.0);
        // after a change of size the storage of the matrix before does not fit: a new one
        m.lower_mut().resize_mut(5, 5, 1.0);
        assert_eq!(m.full().shape(), (5, 5));
        assert_eq!(m.full()[(4, 1)], 1.0);
        assert_eq!(m.full()[(1, 3)], 42.0);
        let copy = m.clone();
        assert_eq!(copy.full(), m.full());
    }
}
