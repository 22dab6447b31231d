//! [`Predictions`] over an EKF-SLAM state `[x, y, theta, m1x, m1y, ...]` and its covariance.

use super::scan::{AssociationError, Predictions, check_finite};
use crate::models::{innovation, predict_measurement};
use crate::{DMatrix, DVector, Matrix2, Measurement, Real, Vector2, Vector3};
use nalgebra::{Matrix2x5, Matrix5};

/// Predicted measurements of a scan against the state `mean`, `cov`.
///
/// For the pair (observation a, landmark slot j) let `J_a = [dh/dpose | dh/dm_j]` (2x5, the only non-zero
/// columns of `H`), on the state indices `I_j = (0, 1, 2, 3 + 2j, 4 + 2j)`. Then
///
/// ```text
/// S_aa = J_a Sigma[I_j, I_j] J_a^T + Q_a                       (individual, 2x2)
/// S_ab = J_a Sigma[I_j, I_l] J_b^T             (a != b)        (cross term of the joint S, pose and map)
/// ```
///
/// O(1) per pair, O(p^2) blocks for a joint hypothesis of p pairs. Observations are independent, so `Q` appears
/// on the diagonal blocks only. `noise(a, h)` gives `Q_a` evaluated at the predicted measurement `h`, so a
/// range-dependent noise is not correlated with the measurement error.
pub struct StatePredictions<'a, F> {
    mean: &'a DVector<Real>,
    cov: &'a DMatrix<Real>,
    measurements: &'a [Measurement],
    noise: F,
}

impl<'a, F: Fn(usize, &Vector2<Real>) -> Matrix2<Real>> StatePredictions<'a, F> {
    /// Checks that `mean` is `3 + 2N` long and `cov` square of the same size. Only the lower triangle of `cov`
    /// (diagonal included) is read.
    pub fn new(
        mean: &'a DVector<Real>,
        cov: &'a DMatrix<Real>,
        measurements: &'a [Measurement],
        noise: F,
    ) -> Result<Self, AssociationError> {
        let n = mean.len();
        if n < 3 || !(n - 3).is_multiple_of(2) {
            return Err(AssociationError::DimensionMismatch {
                what: "state mean length (3 + 2 x landmarks)",
                expected: 3 + 2 * (n.saturating_sub(3) / 2),
                found: n,
            });
        }
        if cov.nrows() != n || cov.ncols() != n {
            return Err(AssociationError::DimensionMismatch {
                what: "state covariance size",
                expected: n,
                found: cov.nrows().max(cov.ncols()),
            });
        }
        Ok(Self {
            mean,
            cov,
            measurements,
            noise,
        })
    }

    fn indices(landmark: usize) -> [usize; 5] {
        [0, 1, 2, 3 + 2 * landmark, 4 + 2 * landmark]
    }

    /// Innovation, the 2x5 Jacobian and `Q` of one pair.
    fn linearise(
        &self,
        obs: usize,
        landmark: usize,
    ) -> (Vector2<Real>, Matrix2x5<Real>, Matrix2<Real>) {
        let pose = Vector3::new(self.mean[0], self.mean[1], self.mean[2]);
        let i = 3 + 2 * landmark;
        let m = Vector2::new(self.mean[i], self.mean[i + 1]);
        let z = &self.measurements[obs];
        let predicted = predict_measurement(z, &pose, &m);
        let mut jacobian = Matrix2x5::zeros();
        jacobian
            .fixed_view_mut::<2, 3>(0, 0)
            .copy_from(&predicted.dz_dpose);
        jacobian
            .fixed_view_mut::<2, 2>(0, 3)
            .copy_from(&predicted.dz_dlandmark);
        let nu = innovation(z, &predicted.z);
        (nu, jacobian, (self.noise)(obs, &predicted.z))
    }

    /// `Sigma[I_a, I_b]`, read from the lower triangle only: the filter keeps no other (see `crate::symmetric`).
    fn block(&self, a: usize, b: usize) -> Matrix5<Real> {
        let (ia, ib) = (Self::indices(a), Self::indices(b));
        Matrix5::from_fn(|r, c| {
            let (r, c) = (ia[r], ib[c]);
            self.cov[(r.max(c), r.min(c))]
        })
    }
}

impl<F: Fn(usize, &Vector2<Real>) -> Matrix2<Real>> Predictions for StatePredictions<'_, F> {
    fn observations(&self) -> usize {
        self.measurements.len()
    }

    fn landmarks(&self) -> usize {
        (self.mean.len() - 3) / 2
    }

    fn individual(
        &self,
        obs: usize,
        landmark: usize,
    ) -> Result<(Vector2<Real>, Matrix2<Real>), AssociationError> {
        let (nu, j, q) = self.linearise(obs, landmark);
        let s = j * self.block(landmark, landmark) * j.transpose() + q;
        // Exactly symmetric (the lower triangle is what Cholesky reads).
        let s = (s + s.transpose()) * 0.5;
        check_finite(&nu, &s, obs, landmark)?;
        Ok((nu, s))
    }

    fn joint(
        &self,
        pairs: &[(usize, usize)],
    ) -> Result<(DVector<Real>, DMatrix<Real>), AssociationError> {
        let p = pairs.len();
        let lin: Vec<_> = pairs
            .iter()
            .map(|&(obs, landmark)| self.linearise(obs, landmark))
            .collect();
        let mut nu = DVector::zeros(2 * p);
        let mut s = DMatrix::zeros(2 * p, 2 * p);
        for a in 0..p {
            let (obs_a, landmark_a) = pairs[a];
            let (nu_a, j_a, q_a) = &lin[a];
            nu.fixed_rows_mut::<2>(2 * a).copy_from(nu_a);
            for b in a..p {
                let (_, j_b, _) = &lin[b];
                let mut s_ab = j_a * self.block(landmark_a, pairs[b].1) * j_b.transpose();
                if a == b {
                    s_ab += q_a;
                    s_ab = (s_ab + s_ab.transpose()) * 0.5;
                    check_finite(nu_a, &s_ab, obs_a, landmark_a)?;
                }
                s.fixed_view_mut::<2, 2>(2 * a, 2 * b).copy_from(&s_ab);
                s.fixed_view_mut::<2, 2>(2 * b, 2 * a)
                    .copy_from(&s_ab.transpose());
            }
        }
        if !s.iter().all(|v| v.is_finite()) {
            return Err(AssociationError::NonFinite {
                what: "joint innovation covariance",
                obs: pairs[0].0,
                landmark: pairs[0].1,
            });
        }
        Ok((nu, s))
    }

    fn cross(
        &self,
        a: (usize, usize),
        b: (usize, usize),
    ) -> Result<Matrix2<Real>, AssociationError> {
        let (_, j_a, _) = self.linearise(a.0, a.1);
        let (_, j_b, _) = self.linearise(b.0, b.1);
        let s_ab = j_a * self.block(a.1, b.1) * j_b.transpose();
        if !s_ab.iter().all(|v| v.is_finite()) {
            return Err(AssociationError::NonFinite {
                what: "joint innovation covariance",
                obs: a.0,
                landmark: a.1,
            });
        }
        Ok(s_ab)
    }
}
