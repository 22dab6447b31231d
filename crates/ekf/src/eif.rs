//! EKF-SLAM in information form (Thrun, Burgard, Fox, *Probabilistic Robotics*, Table 3.6 and sec. 12.4): the
//! filter keeps the information matrix `Lambda = Sigma^-1` and vector `eta = Lambda mu`. It is the same filter
//! as [`crate::EkfSlam`], linearised at the same points, so it gives the same estimate to rounding; it exists to
//! show that, and as the form the information-filter family starts from. O(N^3) per step (the mean is recovered
//! from `Lambda mu = eta` by Cholesky after every operation); a reference, not a fast filter.
//!
//! - Prediction, with `G = I + F^T (G_r - I) F` and the added robot noise `R = L L^T` (`L` from the eigenvalues,
//!   so a singular `R` is fine): `Phi = G^-T Lambda G^-1`, then by Woodbury
//!   `Lambda' = (Phi^-1 + F L L^T F^T)^-1 = Phi - Phi F L (I + L^T F^T Phi F L)^-1 L^T F^T Phi`,
//!   `eta' = Lambda' mu'` with `mu'` the predicted mean. `G_r^-1 = [1 0 dy; 0 1 -dx; 0 0 1]`.
//! - Correction (linearised at `mu`, stacked in batch mode, one at a time in sequential mode):
//!   `Lambda' = Lambda + H^T Q^-1 H`, `eta' = eta + H^T Q^-1 (nu + H mu)`, `nu = z - h(mu)` bearing wrapped.
//!   Then `mu' = mu + Lambda'^-1 H^T Q^-1 nu = mu + K nu`: the EKF's update. `Q` is evaluated as for the EKF
//!   ([`crate::MeasurementNoise`]). The covariance form (standard/Joseph) has no meaning here and is ignored.
//! - A new landmark (cross-covariance mode), `m = m0 + Gr (x_r - x_r0) + Gz w`: with `Qm = Gz Q Gz^T` and
//!   `c = m0 - Gr x_r0`, the joint information of `p(x) p(m | x)` is
//!   `Lambda' = [Lambda + F^T Gr^T Qm^-1 Gr F, -F^T Gr^T Qm^-1; -Qm^-1 Gr F, Qm^-1]`,
//!   `eta' = [eta - F^T Gr^T Qm^-1 c; Qm^-1 c]`, whose covariance is the EKF's `Gr Sigma_rx`, `Gr Sigma_rr Gr^T + Qm`.
//! - Prior mode (Freiburg): `Lambda' = diag(Lambda, I / variance)`, `eta' = (eta, m0 / variance)`, then the
//!   zero-innovation correction.
//!
//! The information form needs what the covariance form does not: a positive definite initial covariance, and
//! positive definite `Q` and `Gz Q Gz^T`. Where they are not, the filter returns an error.

use std::collections::HashMap;

use nalgebra::Cholesky;

use crate::kind::FilterKind;
use crate::known_id::{self, Innovation, Used};
use crate::linearisation::AtEstimate;
use crate::predict::robot_motion;
use crate::slam_filter::{SlamFilter, own_state};
use crate::{
    Control, DMatrix, DVector, FilterConfig, FilterError, LandmarkInit, Matrix2, Matrix3,
    Observation, Real, UpdateMode, UpdateReport, Vector2, Vector3, models, wrap_angle,
};

/// EKF-SLAM in information form. The cached `mean` and `cov` are recovered from `(info, eta)` after every
/// operation.
#[derive(Clone, Debug)]
pub struct EifSlam {
    config: FilterConfig,
    info: DMatrix<Real>,
    eta: DVector<Real>,
    mean: DVector<Real>,
    cov: DMatrix<Real>,
    ids: Vec<u64>,
    slots: HashMap<u64, usize>,
    step: u64,
}

impl EifSlam {
    /// `initial_cov` must be positive definite (its inverse is the initial information).
    pub fn new(
        initial_pose: Vector3<Real>,
        initial_cov: Matrix3<Real>,
        config: FilterConfig,
    ) -> Result<Self, FilterError> {
        if config.innovation_gate.is_some() {
            return Err(FilterError::UnsupportedConfig {
                filter: crate::FilterKind::Eif.name(),
                what: "the innovation gate",
            });
        }
        // the covariance-form filter validates the configuration, pose and covariance the same way
        let ekf = crate::EkfSlam::new(initial_pose, initial_cov, config)?;
        let cov = ekf.cov().clone();
        let info = Cholesky::new(cov.clone())
            .ok_or(FilterError::InvalidCovariance {
                step: 0,
                what: "initial pose covariance (the information filter needs it positive definite)",
                landmark: None,
            })?
            .inverse();
        let info = (&info + info.transpose()) * 0.5;
        let mean = ekf.mean().clone();
        Ok(Self {
            config,
            eta: &info * &mean,
            info,
            mean,
            cov,
            ids: Vec::new(),
            slots: HashMap::new(),
            step: 0,
        })
    }

    pub fn information(&self) -> &DMatrix<Real> {
        &self.info
    }

    pub fn information_vector(&self) -> &DVector<Real> {
        &self.eta
    }

    fn predict_eif(&mut self, u: &Control) -> Result<(), FilterError> {
        let step = self.step + 1;
        let pose = self.mean.fixed_rows::<3>(0).into_owned();
        let (predicted, g, added) = robot_motion(&self.config, &pose, u, &AtEstimate, step)?;
        // G_r^-1: G_r = [1 0 -dy; 0 1 dx; 0 0 1] for both motion models
        let (dx, dy) = (g[(1, 2)], -g[(0, 2)]);
        let g_inv = Matrix3::new(1.0, 0.0, dy, 0.0, 1.0, -dx, 0.0, 0.0, 1.0);
        // Phi = G^-T Lambda G^-1: only the robot rows and columns change
        let mut phi = self.info.clone();
        let right = self.info.columns(0, 3) * g_inv; // Lambda G^-1, robot columns
        phi.columns_mut(0, 3).copy_from(&right);
        let left = g_inv.transpose() * phi.rows(0, 3); // G^-T (Lambda G^-1), robot rows
        phi.rows_mut(0, 3).copy_from(&left);
        // R = L L^T from the eigen-decomposition (R may be singular)
        let eig = added.symmetric_eigen();
        let l =
            eig.eigenvectors * Matrix3::from_diagonal(&eig.eigenvalues.map(|e| e.max(0.0).sqrt()));
        let m = phi.columns(0, 3) * l; // Phi F L, n x 3
        let inner = Matrix3::identity() + l.transpose() * phi.fixed_view::<3, 3>(0, 0) * l;
        let inner = Cholesky::new(inner).ok_or(FilterError::NonFinite {
            step,
            what: "information prediction",
            landmark: None,
        })?;
        let info = &phi - &m * inner.inverse() * m.transpose();
        let info = (&info + info.transpose()) * 0.5;
        let mut mean = self.mean.clone();
        mean.fixed_rows_mut::<3>(0).copy_from(&predicted.pose);
        let eta = &info * &mean;
        self.commit(info, eta, step)
    }

    /// Recovers mean and covariance from the information form and, when all is finite and positive definite,
    /// replaces the state. Nothing changes on error.
    fn commit(
        &mut self,
        info: DMatrix<Real>,
        mut eta: DVector<Real>,
        step: u64,
    ) -> Result<(), FilterError> {
        let (mean, cov) = recover(&info, &mut eta, step)?;
        self.info = info;
        self.eta = eta;
        self.mean = mean;
        self.cov = cov;
        self.step = step;
        Ok(())
    }

    fn update_eif(&mut self, obs: &[Observation]) -> Result<UpdateReport, FilterError> {
        let step = self.step;
        let associated = known_id::associate(obs, &self.slots, step)?;
        let (reobserved, new) = (&associated.reobserved, &associated.new);
        let mut work = Work {
            info: self.info.clone(),
            eta: self.eta.clone(),
            mean: self.mean.clone(),
            cov: self.cov.clone(),
            slots: self.slots.clone(),
            ids: self.ids.clone(),
            innovations: vec![None; obs.len()],
            step,
        };
        let (corrected, prior) = match self.config.landmark_init {
            LandmarkInit::CrossCovariance => (reobserved.clone(), None),
            LandmarkInit::Prior { variance } => {
                let mut all: Vec<Used> = reobserved.iter().chain(new).copied().collect();
                all.sort_by_key(|u| u.index);
                (all, Some(variance))
            }
        };
        let stacked_nis = match self.config.update_mode {
            UpdateMode::Sequential => {
                let mut total = 0.0;
                for u in &corrected {
                    if let (true, Some(variance)) = (u.is_new, prior) {
                        work.add_with_prior(obs, u, variance)?;
                    }
                    if let Some(nis) = work.correct(obs, std::slice::from_ref(u))? {
                        total += nis;
                    }
                }
                Some(total)
            }
            UpdateMode::Batch => {
                if let Some(variance) = prior {
                    for u in corrected.iter().filter(|u| u.is_new) {
                        work.add_with_prior(obs, u, variance)?;
                    }
                }
                work.correct(obs, &corrected)?
            }
        };
        if prior.is_none() {
            for u in new {
                work.add_with_cross_covariance(obs, u)?;
            }
        }

        self.info = work.info;
        self.eta = work.eta;
        self.mean = work.mean;
        self.cov = work.cov;
        self.slots = work.slots;
        self.ids = work.ids;
        Ok(known_id::report(
            obs,
            associated,
            &work.innovations,
            &self.slots,
            stacked_nis,
        ))
    }
}

/// The state while an update is in progress (committed only when all of it succeeded).
struct Work {
    info: DMatrix<Real>,
    eta: DVector<Real>,
    mean: DVector<Real>,
    cov: DMatrix<Real>,
    slots: HashMap<u64, usize>,
    ids: Vec<u64>,
    innovations: Vec<Option<Innovation>>,
    step: u64,
}

impl Work {
    fn pose(&self) -> Vector3<Real> {
        self.mean.fixed_rows::<3>(0).into_owned()
    }

    fn grow(&mut self) -> usize {
        let n = self.mean.len();
        self.info =
            std::mem::replace(&mut self.info, DMatrix::zeros(0, 0)).resize(n + 2, n + 2, 0.0);
        self.eta =
            std::mem::replace(&mut self.eta, DVector::zeros(0)).resize_vertically(n + 2, 0.0);
        n
    }

    fn add_slot(&mut self, id: u64) {
        self.slots.insert(id, self.ids.len());
        self.ids.push(id);
    }

    /// Prior mode: the landmark placed on its measurement from the current pose, information `I / variance`.
    fn add_with_prior(
        &mut self,
        obs: &[Observation],
        u: &Used,
        variance: Real,
    ) -> Result<(), FilterError> {
        let m = models::landmark_from_measurement(&obs[u.index].z, &self.pose()).landmark;
        let n = self.grow();
        for i in 0..2 {
            self.info[(n + i, n + i)] = 1.0 / variance;
            self.eta[n + i] = m[i] / variance;
        }
        self.add_slot(u.id);
        self.refresh()
    }

    /// Cross-covariance mode: the joint information of `p(x) p(m | x)` (module docs).
    fn add_with_cross_covariance(
        &mut self,
        obs: &[Observation],
        u: &Used,
    ) -> Result<(), FilterError> {
        let z = &obs[u.index].z;
        let pose = self.pose();
        let placed = models::landmark_from_measurement(z, &pose);
        let q = u.noise.cov_at(&z.vector());
        let qm = placed.dm_dz * q * placed.dm_dz.transpose();
        let qm_inv = Cholesky::new(qm)
            .ok_or(FilterError::InvalidCovariance {
                step: self.step,
                what: "landmark noise Gz Q Gz^T (the information filter needs it positive definite)",
                landmark: Some(u.id),
            })?
            .inverse();
        let gr = placed.dm_dpose;
        let c = placed.landmark - gr * pose;
        let n = self.grow();
        let rr = gr.transpose() * qm_inv * gr;
        let rm = -(gr.transpose() * qm_inv);
        let mut block = self.info.fixed_view_mut::<3, 3>(0, 0);
        block += rr;
        self.info.fixed_view_mut::<3, 2>(0, n).copy_from(&rm);
        self.info
            .fixed_view_mut::<2, 3>(n, 0)
            .copy_from(&rm.transpose());
        self.info.fixed_view_mut::<2, 2>(n, n).copy_from(&qm_inv);
        let mut top = self.eta.fixed_rows_mut::<3>(0);
        top -= gr.transpose() * qm_inv * c;
        self.eta.fixed_rows_mut::<2>(n).copy_from(&(qm_inv * c));
        self.add_slot(u.id);
        self.refresh()
    }

    /// One stacked correction of `used` at the current mean. Returns the stacked NIS of its re-observations.
    fn correct(&mut self, obs: &[Observation], used: &[Used]) -> Result<Option<Real>, FilterError> {
        if used.is_empty() {
            return Ok(None);
        }
        let n = self.mean.len();
        let k = used.len();
        let pose = self.pose();
        let mut h = DMatrix::zeros(2 * k, n);
        let mut nu = DVector::zeros(2 * k);
        let mut q_inv = DMatrix::zeros(2 * k, 2 * k);
        let mut q_all = DMatrix::zeros(2 * k, 2 * k);
        for (i, u) in used.iter().enumerate() {
            let z = &obs[u.index].z;
            let col = 3 + 2 * self.slots[&u.id];
            let m = self.mean.fixed_rows::<2>(col).into_owned();
            let p = models::predict_measurement(z, &pose, &m);
            let (nu_i, q) = if u.is_new {
                (Vector2::zeros(), u.noise.cov_at(&z.vector()))
            } else {
                (models::innovation(z, &p.z), u.noise.cov_at(&p.z))
            };
            let qi = Cholesky::new(q)
                .ok_or(FilterError::InvalidCovariance {
                    step: self.step,
                    what: "observation noise Q (the information filter needs it positive definite)",
                    landmark: Some(u.id),
                })?
                .inverse();
            h.view_mut((2 * i, 0), (2, 3)).copy_from(&p.dz_dpose);
            h.view_mut((2 * i, col), (2, 2)).copy_from(&p.dz_dlandmark);
            nu.fixed_rows_mut::<2>(2 * i).copy_from(&nu_i);
            q_inv.view_mut((2 * i, 2 * i), (2, 2)).copy_from(&qi);
            q_all.view_mut((2 * i, 2 * i), (2, 2)).copy_from(&q);
        }
        if !(h.iter().chain(nu.iter()).all(|v| v.is_finite())) {
            return Err(FilterError::NonFinite {
                step: self.step,
                what: "measurement Jacobian",
                landmark: used.first().map(|u| u.id),
            });
        }
        // S = H Sigma H^T + Q, for the reports only
        let s = &h * &self.cov * h.transpose() + &q_all;
        let s = (&s + s.transpose()) * 0.5;
        for (i, u) in used.iter().enumerate() {
            let s_i: Matrix2<Real> = s.fixed_view::<2, 2>(2 * i, 2 * i).into_owned();
            let nu_i: Vector2<Real> = nu.fixed_rows::<2>(2 * i).into_owned();
            let chol = Cholesky::new(s_i).ok_or(FilterError::NotPositiveDefinite {
                step: self.step,
                landmark: Some(u.id),
            })?;
            self.innovations[u.index] = Some((nu_i, s_i, nu_i.dot(&chol.solve(&nu_i))));
        }
        let ht_qinv = h.transpose() * &q_inv;
        let info = &self.info + &ht_qinv * &h; // Lambda + H^T Q^-1 H
        let info = (&info + info.transpose()) * 0.5;
        self.eta += &ht_qinv * (&nu + &h * &self.mean); // eta + H^T Q^-1 (nu + H mu)
        self.info = info;
        self.refresh()?;
        Ok(known_id::reobserved_nis(
            &s,
            &nu,
            used.iter().map(|u| u.is_new),
        ))
    }

    fn refresh(&mut self) -> Result<(), FilterError> {
        let (mean, cov) = recover(&self.info, &mut self.eta, self.step)?;
        self.mean = mean;
        self.cov = cov;
        Ok(())
    }
}

/// `mu = Lambda^-1 eta` and `Sigma = Lambda^-1`; the heading wrapped to `(-pi, pi]` (and `eta` re-expressed
/// for the wrapped mean, the same Gaussian).
fn recover(
    info: &DMatrix<Real>,
    eta: &mut DVector<Real>,
    step: u64,
) -> Result<(DVector<Real>, DMatrix<Real>), FilterError> {
    let chol =
        Cholesky::new(info.clone()).ok_or(FilterError::InformationNotPositiveDefinite { step })?;
    let mut mean = chol.solve(eta);
    let cov = chol.inverse();
    let cov = (&cov + cov.transpose()) * 0.5;
    let wrapped = wrap_angle(mean[2]);
    if wrapped != mean[2] {
        mean[2] = wrapped;
        *eta = info * &mean;
    }
    if !(mean.iter().chain(cov.iter()).all(|v| v.is_finite())) {
        return Err(FilterError::NonFinite {
            step,
            what: "recovered mean or covariance",
            landmark: None,
        });
    }
    Ok((mean, cov))
}

impl SlamFilter for EifSlam {
    fn name(&self) -> &'static str {
        FilterKind::Eif.name()
    }
    fn predict(&mut self, u: &Control) -> Result<(), FilterError> {
        self.predict_eif(u)
    }
    fn update(&mut self, obs: &[Observation]) -> Result<UpdateReport, FilterError> {
        self.update_eif(obs)
    }
    own_state!();
}
