//! The joint map NEES followed from step to step: a Cholesky factor `L L^T = Sigma_mm` of the map block, carried
//! through each update's change in O(L^2 k) instead of refactored in O(L^3).
//!
//! Prediction never touches the map block. An update changes it as [`ekf::CovarianceChange`] says:
//!
//! ```text
//! Sigma_mm <- [Sigma_mm 0; 0 v I] - V_m V_m^T      (prior blocks in Prior mode; V_m the map rows of V)
//! ```
//!
//! that is a factor grown by the diagonal `sqrt(v) I` and then one rank-one downdate per column of `V_m`
//! (nalgebra's `Cholesky::rank_one_update` with `sigma = -1`); landmarks initialised after the correction
//! append rows `[S_no; S_nn]`, which grow the factor by the block row `[L21 L22]` with `L11 L21^T = S_on` (one
//! triangular solve) and `L22 L22^T = S_nn - L21 L21^T`. The NEES is then `|L^-1 e|^2`.
//!
//! Checked, not assumed: the factor is refactored from Sigma when it has not seen the filter's previous update
//! (the change is not the next one, the ids are not an extension of its own), when a downdate meets a pivot
//! that is not positive and finite, when `diag(L L^T)` strays from `diag(Sigma_mm)` by more than
//! [`DIAGONAL_TOLERANCE`] relative, and every [`REFACTOR_EVERY`] updates in any case, which bounds the rounding
//! the downdates accumulate (and the Joseph form's difference from `-V V^T`, itself rounding).

use ekfslam_ekf as ekf;
use nalgebra::{Cholesky, DMatrix, DVector, Vector2};

/// Updates followed between two refactorisations.
pub(super) const REFACTOR_EVERY: u64 = 50;

/// Largest relative difference between `diag(L L^T)` and `diag(Sigma_mm)` a followed factor may show.
const DIAGONAL_TOLERANCE: f64 = 1e-9;

/// A Cholesky factor of the map block of the covariance after update number `update`.
#[derive(Clone, Debug)]
pub(super) struct MapFactor {
    update: u64,
    ids: Vec<u64>,
    /// Lower triangle; the strict upper triangle holds garbage and is never read.
    l: DMatrix<f64>,
    since_refactor: u64,
    /// Whether the factor was followed through the last update rather than refactored (read by the tests).
    #[cfg_attr(not(test), allow(dead_code))]
    pub followed: bool,
    /// The NEES computed from this factor, once: until the next update neither the map block nor the landmark
    /// means change (a prediction moves only the robot), so the steps between scans reuse it.
    nees: Option<Option<f64>>,
}

impl MapFactor {
    /// The factor of the current map block (of `cov`, of which only the lower triangle is read; landmarks `ids`
    /// in slot order) after the filter's update `change`: `previous` itself when it is of that update, `previous` carried through the change when it is of
    /// the update before, else a new factorisation. `None` when the map block is not positive definite.
    pub fn follow(
        previous: Option<Self>,
        cov: &DMatrix<f64>,
        ids: &[u64],
        change: &ekf::CovarianceChange<'_>,
    ) -> Option<Self> {
        if let Some(f) = previous {
            if f.update == change.update && f.ids == ids {
                return Some(f);
            }
            let next_update = change.update == f.update + 1
                && f.since_refactor + 1 < REFACTOR_EVERY
                && ids.starts_with(&f.ids)
                && change.dim_before == 3 + f.l.nrows();
            if next_update
                && let Some(next) = f.advanced(cov, ids, change)
                && next.agrees_on_the_diagonal(cov)
            {
                return Some(next);
            }
        }
        Self::factorised(cov, ids, change.update)
    }

    /// A new factorisation of the map block.
    fn factorised(cov: &DMatrix<f64>, ids: &[u64], update: u64) -> Option<Self> {
        let d = 2 * ids.len();
        let chol = Cholesky::new(cov.view((3, 3), (d, d)).into_owned())?;
        Some(Self {
            update,
            ids: ids.to_vec(),
            // L's upper triangle is left as it was in `cov` (unspecified there): every reader of `l` reads
            // only its lower triangle
            l: chol.unpack_dirty(),
            since_refactor: 0,
            followed: false,
            nees: None,
        })
    }

    /// This factor carried through `change` and the landmarks initialised after it.
    fn advanced(
        self,
        cov: &DMatrix<f64>,
        ids: &[u64],
        change: &ekf::CovarianceChange<'_>,
    ) -> Option<Self> {
        let d0 = self.l.nrows();
        let corrected = change.dim.checked_sub(3)?;
        let d = 2 * ids.len();
        if corrected < d0 || d < corrected || change.downdate.nrows() != change.dim {
            return None;
        }
        let mut l = self.l;
        if corrected > d0 {
            let v = change.prior_variance?;
            l = l.resize(corrected, corrected, 0.0);
            for i in d0..corrected {
                l[(i, i)] = v.sqrt();
            }
        }
        let mut xs = change.downdate.rows(3, corrected).into_owned();
        downdate(&mut l, &mut xs);
        if !(0..corrected).all(|i| l[(i, i)].is_finite() && l[(i, i)] > 0.0) {
            return None;
        }
        if d > corrected {
            l = appended(l, cov, d)?;
        }
        Some(Self {
            update: change.update,
            ids: ids.to_vec(),
            l,
            since_refactor: self.since_refactor + 1,
            followed: true,
            nees: None,
        })
    }

    /// `diag(L L^T)` (the squared row norms of `L`) against `diag(Sigma_mm)`.
    fn agrees_on_the_diagonal(&self, cov: &DMatrix<f64>) -> bool {
        let d = self.l.nrows();
        let mut rows = vec![0.0; d];
        for j in 0..d {
            for (i, x) in self.l.column(j).iter().enumerate().skip(j) {
                rows[i] += x * x;
            }
        }
        rows.iter().enumerate().all(|(i, r)| {
            let s = cov[(3 + i, 3 + i)];
            (r - s).abs() <= DIAGONAL_TOLERANCE * s.abs()
        })
    }

    /// The NEES already computed from this factor, when it is the factor after update `update` of landmarks `ids`.
    pub fn known_nees(&self, update: u64, ids: &[u64]) -> Option<Option<f64>> {
        self.nees
            .filter(|_| self.update == update && self.ids == ids)
    }

    /// [`Self::nees`], kept for [`Self::known_nees`].
    pub fn nees_once(&mut self, mean: &DVector<f64>, truth: &[Vector2<f64>]) -> Option<f64> {
        let value = self.nees(mean, truth);
        self.nees = Some(value);
        value
    }

    /// The joint map NEES `e^T Sigma_mm^-1 e = |L^-1 e|^2`, `e` the landmark means minus `truth` (slot order).
    pub fn nees(&self, mean: &DVector<f64>, truth: &[Vector2<f64>]) -> Option<f64> {
        let d = self.l.nrows();
        if truth.len() * 2 != d || mean.len() != 3 + d {
            return None;
        }
        let e = DVector::from_fn(d, |i, _| mean[3 + i] - truth[i / 2][i % 2]);
        let y = self.l.solve_lower_triangular(&e)?;
        let value = y.norm_squared();
        value.is_finite().then_some(value)
    }
}

/// `L L^T - X X^T` for the columns of `xs` (overwritten), in place: the arithmetic of nalgebra's
/// `Cholesky::rank_one_update` with `sigma = -1` (Eigen's `llt_rank_update_lower`), one column of `L` at a time
/// for every vector in turn, so one pass over `L` instead of one per vector and the same result as applying the
/// vectors one after the other. A downdate that loses definiteness leaves a pivot that is not positive and
/// finite (checked by the caller).
fn downdate(l: &mut DMatrix<f64>, xs: &mut DMatrix<f64>) {
    let d = l.nrows();
    let mut beta = vec![1.0; xs.ncols()];
    for j in 0..d {
        for (t, beta) in beta.iter_mut().enumerate() {
            let diag = l[(j, j)];
            let diag2 = diag * diag;
            let xj = xs[(j, t)];
            let sigma_xj2 = -(xj * xj);
            let gamma = diag2 * *beta + sigma_xj2;
            let new_diag = (diag2 + sigma_xj2 / *beta).sqrt();
            l[(j, j)] = new_diag;
            *beta += sigma_xj2 / diag2;
            let col = &mut l.as_mut_slice()[j * d + j + 1..(j + 1) * d];
            let x = &mut xs.as_mut_slice()[t * d + j + 1..(t + 1) * d];
            // x <- x - (xj / diag) col
            let a = -xj / diag;
            for (xi, ci) in x.iter_mut().zip(col.iter()) {
                *xi += a * ci;
            }
            // col <- (new_diag / diag) col + (new_diag * sigma / gamma) xj x
            if gamma != 0.0 {
                let (a, b) = ((-new_diag / gamma) * xj, new_diag / diag);
                for (ci, xi) in col.iter_mut().zip(x.iter()) {
                    *ci = a * xi + b * *ci;
                }
            }
        }
    }
}

/// The factor `l` of the leading `d0 x d0` map block grown to the `d x d` map block of `cov`.
fn appended(l: DMatrix<f64>, cov: &DMatrix<f64>, d: usize) -> Option<DMatrix<f64>> {
    let d0 = l.nrows();
    let m = d - d0;
    // L11 X = S_on, so X^T = L21; S_on read as the transpose of S_no, in the lower triangle (and the Schur
    // complement's upper half is never read: Cholesky reads the lower one)
    let x = l.solve_lower_triangular(&cov.view((3 + d0, 3), (m, d0)).transpose())?;
    let schur = cov.view((3 + d0, 3 + d0), (m, m)) - x.transpose() * &x;
    let l22 = Cholesky::new(schur)?.unpack();
    let mut grown = l.resize(d, d, 0.0);
    grown.view_mut((d0, 0), (m, d0)).copy_from(&x.transpose());
    grown.view_mut((d0, d0), (m, m)).copy_from(&l22);
    Some(grown)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ekf::{
        Control, CovarianceUpdate, EkfSlam, FilterConfig, LandmarkInit, Measurement,
        MeasurementNoise, MotionNoise, Observation, UpdateMode, models,
    };
    use nalgebra::{Matrix2, Matrix3, Vector3};

    /// 30 landmarks on a ring, a robot circling inside it four times (so old landmarks are re-observed: loop
    /// closures), deterministic pseudo-noise on controls and measurements.
    struct Run {
        landmarks: Vec<Vector2<f64>>,
        pose: Vector3<f64>,
    }

    impl Run {
        fn new() -> Self {
            let landmarks = (0..30)
                .map(|i| {
                    let a = i as f64 * std::f64::consts::TAU / 30.0;
                    let r = 6.0 + 1.5 * (i as f64 * 2.3).sin();
                    Vector2::new(r * a.cos(), r * a.sin())
                })
                .collect();
            Self {
                landmarks,
                pose: Vector3::new(4.0, 0.0, std::f64::consts::FRAC_PI_2),
            }
        }

        /// The true motion, and the control the filter is told (slightly off).
        fn control(&mut self, k: usize) -> Control {
            let (v, omega, dt) = (0.5, 0.125, 0.5);
            self.pose = models::velocity_motion(&self.pose, v, omega, 0.0, dt).pose;
            let t = k as f64;
            Control::Velocity {
                v: v + 0.01 * (1.7 * t).sin(),
                omega: omega + 0.005 * (2.9 * t).cos(),
                dt,
            }
        }

        fn observe(&self, k: usize) -> Vec<Observation> {
            let probe = Measurement::RangeBearing {
                range: 1.0,
                bearing: 0.0,
            };
            (self.landmarks.iter().enumerate())
                .filter_map(|(i, m)| {
                    let z = models::predict_measurement(&probe, &self.pose, m).z;
                    let t = (k * 31 + i * 7) as f64;
                    (z[0] < 4.5 && z[1].abs() < 1.2).then(|| Observation {
                        id: Some(i as u64),
                        z: Measurement::RangeBearing {
                            range: z[0] + 0.03 * t.sin(),
                            bearing: z[1] + 0.01 * (1.3 * t).cos(),
                        },
                        noise: MeasurementNoise::Fixed(Matrix2::new(1e-3, 0.0, 0.0, 1e-4)),
                    })
                })
                .collect()
        }

        fn truth(&self, ids: &[u64]) -> Vec<Vector2<f64>> {
            ids.iter().map(|&id| self.landmarks[id as usize]).collect()
        }
    }

    /// The fused downdate gives what nalgebra's rank-one downdates give one vector after the other.
    #[test]
    fn the_fused_downdate_equals_successive_rank_one_downdates() {
        let d = 40;
        let a = DMatrix::from_fn(d, d, |i, j| ((i * 7 + j * 13) % 11) as f64 / 11.0 - 0.4);
        let sigma = &a * a.transpose() + DMatrix::identity(d, d) * 2.0;
        let xs = DMatrix::from_fn(d, 4, |i, t| ((i + 3 * t) % 5) as f64 * 0.1 - 0.2);
        let mut chol = Cholesky::new(sigma.clone()).expect("SPD");
        for x in xs.column_iter() {
            chol.rank_one_update(&x, -1.0);
        }
        let expected = chol.l();
        let mut l = Cholesky::new(sigma.clone()).expect("SPD").unpack();
        downdate(&mut l, &mut xs.clone());
        let got = l.lower_triangle();
        assert!(
            (&got - &expected).amax() <= 1e-14 * expected.amax(),
            "{:e}",
            (&got - &expected).amax()
        );
        let rebuilt = &got * got.transpose();
        let target = &sigma - &xs * xs.transpose();
        assert!((rebuilt - target).amax() <= 1e-13 * sigma.amax());
    }

    /// Over 400 steps with landmark initialisations and loop closures, in every update mode, covariance form and
    /// landmark initialisation, the followed NEES equals the direct `ekf::nees::map_nees` to 1e-6 relative at
    /// every step; most steps are followed, the periodic refactorisation happens, and an update the factor did
    /// not see (step 200 skipped) makes it refactor rather than follow.
    #[test]
    fn the_followed_map_nees_equals_the_direct_computation() {
        for mode in [UpdateMode::Sequential, UpdateMode::Batch] {
            for form in [CovarianceUpdate::Standard, CovarianceUpdate::Joseph] {
                for init in [
                    LandmarkInit::CrossCovariance,
                    LandmarkInit::Prior { variance: 100.0 },
                ] {
                    let what = format!("{mode:?} {form:?} {init:?}");
                    let mut config = FilterConfig::new(MotionNoise::VelocityAlpha([
                        0.01, 0.002, 0.002, 0.01, 0.001, 0.001,
                    ]));
                    config.update_mode = mode;
                    config.covariance_update = form;
                    config.landmark_init = init;
                    let mut run = Run::new();
                    let mut f = EkfSlam::new(run.pose, Matrix3::zeros(), config).unwrap();
                    let (mut factor, mut followed, mut refactored, mut worst) =
                        (None, 0, 0, 0.0f64);
                    for k in 0..400 {
                        let u = run.control(k);
                        f.predict(&u).unwrap();
                        f.update(&run.observe(k)).unwrap();
                        if k == 200 {
                            continue; // an update the factor does not see
                        }
                        let ids = f.landmark_ids();
                        if ids.is_empty() {
                            continue;
                        }
                        let change = f.last_change().expect("an update");
                        factor = MapFactor::follow(factor.take(), f.cov_lower(), ids, &change);
                        let fac = factor.as_ref().expect("the map block is positive definite");
                        if k == 201 {
                            assert!(!fac.followed, "{what}: followed across an unseen update");
                        }
                        if fac.followed {
                            followed += 1;
                        } else {
                            refactored += 1;
                        }
                        let truth = run.truth(ids);
                        let got = fac.nees(f.mean(), &truth).expect("finite");
                        let direct = ekf::nees::map_nees(f.mean(), f.cov(), &truth).unwrap();
                        let rel = (got - direct).abs() / direct.abs().max(1.0);
                        worst = worst.max(rel);
                        assert!(rel <= 1e-6, "{what} step {k}: {got} vs {direct}");
                    }
                    assert!(
                        f.landmark_ids().len() == 30,
                        "{what}: the whole ring mapped"
                    );
                    assert!(followed >= 350, "{what}: only {followed} steps followed");
                    // the start, the unseen update, and one every REFACTOR_EVERY updates on both sides of it
                    assert!(
                        refactored >= 2 + 300 / REFACTOR_EVERY as usize,
                        "{what}: {refactored}"
                    );
                    eprintln!("{what}: worst relative difference {worst:e}");
                }
            }
        }
    }
}
