//! A deliberately naive, dense EKF-SLAM, written straight from the textbook (Probabilistic Robotics Table 10.1
//! with `F_x` selection matrices, full `n x n` Jacobians and `K = Sigma H^T S^-1` by explicit inverse). It is the
//! oracle the efficient [`crate::EkfSlam`] is tested and benchmarked against: O(N^3) per step, for tests only.
//!
//! It shares the models (tested on their own against finite differences) but none of the filter's machinery.

use crate::models;
use crate::{
    Control, CovarianceUpdate, DMatrix, DVector, FilterConfig, FilterError, LandmarkInit, Matrix2,
    Matrix2x3, MotionNoise, Observation, Real, UpdateMode, Vector2, Vector3, wrap_angle,
};

/// The dense textbook filter. Fields are public so tests can compare them directly.
#[derive(Clone, Debug)]
pub struct DenseEkfSlam {
    pub config: FilterConfig,
    pub mean: DVector<Real>,
    pub cov: DMatrix<Real>,
    pub ids: Vec<u64>,
    pub step: u64,
    /// When set, the first-estimates Jacobians of the FEJ-EKF (see `crate::FejEkf`).
    pub fej: Option<FejPoints>,
}

/// The linearisation points of the dense FEJ-EKF: the pose propagated for the current step and each
/// landmark's first estimate.
#[derive(Clone, Debug)]
pub struct FejPoints {
    pub propagated: Vector3<Real>,
    pub first: std::collections::HashMap<u64, Vector2<Real>>,
}

/// A measurement Jacobian (2 x n), the innovation and Q (2 x 2).
type Linearised = (DMatrix<Real>, Vector2<Real>, DMatrix<Real>);

/// The true state the ideal variant linearises at: pose and a lookup of true landmark positions.
pub type Truth<'a> = (Vector3<Real>, &'a dyn Fn(u64) -> Option<Vector2<Real>>);

impl DenseEkfSlam {
    pub fn new(pose: Vector3<Real>, cov: crate::Matrix3<Real>, config: FilterConfig) -> Self {
        Self {
            config,
            mean: DVector::from_column_slice(pose.as_slice()),
            cov: DMatrix::from_column_slice(3, 3, cov.as_slice()),
            ids: Vec::new(),
            step: 0,
            fej: None,
        }
    }

    /// The dense FEJ-EKF.
    pub fn new_fej(pose: Vector3<Real>, cov: crate::Matrix3<Real>, config: FilterConfig) -> Self {
        let mut out = Self::new(pose, cov, config);
        out.fej = Some(FejPoints {
            propagated: pose,
            first: Default::default(),
        });
        out
    }

    fn n(&self) -> usize {
        self.mean.len()
    }

    fn slot(&self, id: u64) -> Option<usize> {
        self.ids.iter().position(|&i| i == id)
    }

    /// `F_x`: the 3 x n matrix selecting the pose.
    fn f_x(&self) -> DMatrix<Real> {
        DMatrix::from_fn(3, self.n(), |r, c| if r == c { 1.0 } else { 0.0 })
    }

    /// `F_xj`: the 5 x n matrix selecting the pose and landmark `slot`.
    fn f_xj(&self, slot: usize) -> DMatrix<Real> {
        let col = 3 + 2 * slot;
        DMatrix::from_fn(5, self.n(), |r, c| {
            if (r < 3 && r == c) || (r >= 3 && c == col + r - 3) {
                1.0
            } else {
                0.0
            }
        })
    }

    /// The prediction; with `truth = Some((start, end))`, the ideal EKF's: `G = [1 0 -dy; 0 1 dx; 0 0 1]` across
    /// the true displacement `end - start`, `V` at the true `start`.
    pub fn predict(
        &mut self,
        u: &Control,
        truth: Option<(Vector3<Real>, Vector3<Real>)>,
    ) -> Result<(), FilterError> {
        self.step += 1;
        let pose = Vector3::new(self.mean[0], self.mean[1], self.mean[2]);
        let model = |at: &Vector3<Real>| match *u {
            Control::Velocity { v, omega, dt } => models::velocity_motion(at, v, omega, 0.0, dt),
            Control::Odometry { rot1, trans, rot2 } => {
                models::odometry_motion(at, rot1, trans, rot2)
            }
            Control::Ackermann {
                speed,
                steering,
                dt,
                car,
            } => models::ackermann_motion(at, speed, steering, dt, &car),
        };
        let predicted = model(&pose);
        let jac = model(&truth.map_or(pose, |(start, _)| start));
        let v = jac.dg_du;
        let r = match (self.config.motion_noise, *u) {
            (MotionNoise::Additive(r), _) => r,
            (
                MotionNoise::VelocityAlpha(a),
                Control::Velocity {
                    v: speed, omega, ..
                },
            ) => v * models::velocity_noise(&a, speed, omega) * v.transpose(),
            (MotionNoise::OdometryAlpha(a), Control::Odometry { rot1, trans, rot2 }) => {
                v * models::odometry_noise(&a, rot1, trans, rot2) * v.transpose()
            }
            (
                MotionNoise::Ackermann {
                    sigma_speed,
                    sigma_steering,
                },
                Control::Ackermann { .. },
            ) => v * models::ackermann_noise(sigma_speed, sigma_steering) * v.transpose(),
            _ => {
                return Err(FilterError::NoiseDoesNotFitControl {
                    step: self.step,
                    control: "?",
                    noise: "?",
                });
            }
        };
        let f_x = self.f_x();
        // G = I + F_x^T (G_r - I) F_x
        let mut g_low = jac.dg_dpose;
        if let Some((start, end)) = truth {
            let d = end.xy() - start.xy();
            g_low = crate::Matrix3::new(1.0, 0.0, -d.y, 0.0, 1.0, d.x, 0.0, 0.0, 1.0);
        }
        if let Some(fej) = &mut self.fej {
            // G = [1 0 -dy; 0 1 dx; 0 0 1], (dx, dy) = p_{k+1|k} - p_{k|k-1}
            let d = predicted.pose.xy() - fej.propagated.xy();
            g_low = crate::Matrix3::new(1.0, 0.0, -d.y, 0.0, 1.0, d.x, 0.0, 0.0, 1.0);
            fej.propagated = predicted.pose;
        }
        let g_r = DMatrix::from_column_slice(3, 3, (g_low - crate::Matrix3::identity()).as_slice());
        let g = DMatrix::identity(self.n(), self.n()) + f_x.transpose() * g_r * &f_x;
        let r = DMatrix::from_column_slice(3, 3, r.as_slice());
        // Sigma = G Sigma G^T + F_x^T R F_x
        self.cov = &g * &self.cov * g.transpose() + f_x.transpose() * r * &f_x;
        self.cov = (&self.cov + self.cov.transpose()) * 0.5;
        self.mean.rows_mut(0, 3).copy_from(&predicted.pose);
        Ok(())
    }

    /// Returns each observation's NIS (None unless it re-observed a mapped landmark).
    pub fn update(
        &mut self,
        obs: &[Observation],
        truth: Option<Truth<'_>>,
    ) -> Result<Vec<Option<Real>>, FilterError> {
        let mut nis = vec![None; obs.len()];
        let mut seen = Vec::new();
        let mut reobserved = Vec::new();
        let mut new = Vec::new();
        for (i, o) in obs.iter().enumerate() {
            let Some(id) = o.id else { continue };
            if seen.contains(&id) {
                continue;
            }
            seen.push(id);
            if self.slot(id).is_some() {
                reobserved.push(i)
            } else {
                new.push(i)
            }
        }
        match self.config.landmark_init {
            LandmarkInit::CrossCovariance => {
                self.correct(obs, &reobserved, &mut nis, truth)?;
                for &i in &new {
                    self.add_with_cross_covariance(&obs[i], truth)?;
                }
            }
            LandmarkInit::Prior { variance } => {
                let mut all: Vec<usize> = reobserved.iter().chain(&new).copied().collect();
                all.sort();
                for &i in &new {
                    self.add_with_prior(&obs[i], variance);
                }
                self.correct(obs, &all, &mut nis, truth)?;
                for &i in &new {
                    nis[i] = None;
                }
            }
        }
        if let Some(fej) = &mut self.fej {
            // first estimate: the mean shifted by the step's correction of the position
            let shift = fej.propagated.xy() - Vector2::new(self.mean[0], self.mean[1]);
            for &i in &new {
                let id = obs[i].id.unwrap_or(u64::MAX);
                let col = 3 + 2 * self.ids.iter().position(|&x| x == id).unwrap_or(0);
                fej.first
                    .insert(id, Vector2::new(self.mean[col], self.mean[col + 1]) + shift);
            }
        }
        Ok(nis)
    }

    /// Appends a landmark with covariance `variance * I`, no cross terms; the mean is placed later (batch) or
    /// when its turn comes (sequential).
    fn add_with_prior(&mut self, o: &Observation, variance: Real) {
        let n = self.n();
        let mut cov = DMatrix::zeros(n + 2, n + 2);
        cov.view_mut((0, 0), (n, n)).copy_from(&self.cov);
        cov[(n, n)] = variance;
        cov[(n + 1, n + 1)] = variance;
        self.cov = cov;
        self.mean = self.mean.clone().resize_vertically(n + 2, Real::NAN);
        self.ids.push(o.id.unwrap_or(u64::MAX));
    }

    fn place(&mut self, o: &Observation, slot: usize) {
        let pose = Vector3::new(self.mean[0], self.mean[1], self.mean[2]);
        let m = models::landmark_from_measurement(&o.z, &pose).landmark;
        self.mean.rows_mut(3 + 2 * slot, 2).copy_from(&m);
    }

    /// Sigma_aug = J Sigma J^T + [0 0; 0 Gz Q Gz^T], J = [I; Gr F_x].
    fn add_with_cross_covariance(
        &mut self,
        o: &Observation,
        truth: Option<Truth<'_>>,
    ) -> Result<(), FilterError> {
        let n = self.n();
        let pose = Vector3::new(self.mean[0], self.mean[1], self.mean[2]);
        let placed = models::landmark_from_measurement(&o.z, &pose);
        // Q at the measured z (no prediction exists), or at the true measurement for the ideal variant.
        let (at, q) = match truth {
            None => (placed, o.noise.cov_at(&o.z.vector())),
            Some((true_pose, lm)) => {
                let id = o.id.unwrap_or(u64::MAX);
                let t = lm(id).ok_or(FilterError::MissingTruth {
                    step: self.step,
                    landmark: id,
                })?;
                let z =
                    o.z.with_vector(&models::predict_measurement(&o.z, &true_pose, &t).z);
                (
                    models::landmark_from_measurement(&z, &true_pose),
                    o.noise.cov_at(&z.vector()),
                )
            }
        };
        let gr = DMatrix::from_column_slice(2, 3, at.dm_dpose.as_slice());
        let mut j = DMatrix::zeros(n + 2, n);
        j.view_mut((0, 0), (n, n))
            .copy_from(&DMatrix::identity(n, n));
        j.view_mut((n, 0), (2, n)).copy_from(&(gr * self.f_x()));
        let mut cov = &j * &self.cov * j.transpose();
        let gz = at.dm_dz;
        let extra = gz * q * gz.transpose();
        let mut block = cov.view_mut((n, n), (2, 2));
        block += extra;
        self.cov = (&cov + cov.transpose()) * 0.5;
        self.mean = self.mean.clone().resize_vertically(n + 2, 0.0);
        self.mean.rows_mut(n, 2).copy_from(&placed.landmark);
        self.ids.push(o.id.unwrap_or(u64::MAX));
        Ok(())
    }

    /// The full 2 x n Jacobian H = H_low F_xj, at the estimate or at the truth, the innovation, and Q: at the
    /// predicted measurement h(mu) for a re-observation, at z for a landmark just placed on it (zero
    /// innovation), at the true measurement when linearising at the truth.
    fn jacobian(
        &self,
        o: &Observation,
        slot: usize,
        zero_innovation: bool,
        truth: Option<Truth<'_>>,
    ) -> Result<Linearised, FilterError> {
        let pose = Vector3::new(self.mean[0], self.mean[1], self.mean[2]);
        let col = 3 + 2 * slot;
        let m = Vector2::new(self.mean[col], self.mean[col + 1]);
        let predicted = models::predict_measurement(&o.z, &pose, &m);
        let at = match (truth, &self.fej) {
            (None, Some(fej)) if !zero_innovation => {
                let first = fej.first.get(&o.id.unwrap_or(u64::MAX)).copied().ok_or(
                    FilterError::MissingLinearisationPoint {
                        step: self.step,
                        landmark: o.id.unwrap_or(u64::MAX),
                    },
                )?;
                models::predict_measurement(&o.z, &fej.propagated, &first)
            }
            (None, _) => predicted,
            (Some((true_pose, lm)), _) => {
                let id = o.id.unwrap_or(u64::MAX);
                let t = lm(id).ok_or(FilterError::MissingTruth {
                    step: self.step,
                    landmark: id,
                })?;
                models::predict_measurement(&o.z, &true_pose, &t)
            }
        };
        let q = match truth {
            Some(_) => o.noise.cov_at(&at.z),
            None if zero_innovation => o.noise.cov_at(&o.z.vector()),
            None => o.noise.cov_at(&predicted.z),
        };
        let q = DMatrix::from_column_slice(2, 2, q.as_slice());
        let low = low_jacobian(&at.dz_dpose, &at.dz_dlandmark);
        let h = low * self.f_xj(slot);
        let nu = if zero_innovation {
            Vector2::zeros()
        } else {
            models::innovation(&o.z, &predicted.z)
        };
        Ok((h, nu, q))
    }

    fn correct(
        &mut self,
        obs: &[Observation],
        order: &[usize],
        nis: &mut [Option<Real>],
        truth: Option<Truth<'_>>,
    ) -> Result<(), FilterError> {
        let n_old_ids = |s: &Self, id| s.slot(id).unwrap_or(usize::MAX);
        match self.config.update_mode {
            UpdateMode::Sequential => {
                for &i in order {
                    let o = &obs[i];
                    let id = o.id.unwrap_or(u64::MAX);
                    let slot = n_old_ids(self, id);
                    let is_new = self.mean[3 + 2 * slot].is_nan();
                    if is_new {
                        self.place(o, slot);
                    }
                    let (h, nu, q) = self.jacobian(o, slot, is_new, truth)?;
                    let s = &h * &self.cov * h.transpose() + &q;
                    let s_inv =
                        s.clone()
                            .try_inverse()
                            .ok_or(FilterError::NotPositiveDefinite {
                                step: self.step,
                                landmark: Some(id),
                            })?;
                    let nu = DVector::from_column_slice(nu.as_slice());
                    nis[i] = Some((nu.transpose() * &s_inv * &nu)[0]);
                    self.apply_gain(&h, &s_inv, &q, &nu);
                }
            }
            UpdateMode::Batch => {
                let mut hs = Vec::new();
                let mut nus = Vec::new();
                let k = order.len();
                if k == 0 {
                    return Ok(());
                }
                for &i in order {
                    let id = obs[i].id.unwrap_or(u64::MAX);
                    let slot = n_old_ids(self, id);
                    if self.mean[3 + 2 * slot].is_nan() {
                        self.place(&obs[i], slot);
                        hs.push(self.jacobian(&obs[i], slot, true, truth)?);
                    } else {
                        hs.push(self.jacobian(&obs[i], slot, false, truth)?);
                    }
                }
                let n = self.n();
                let mut h = DMatrix::zeros(2 * k, n);
                let mut nu = DVector::zeros(2 * k);
                let mut q = DMatrix::zeros(2 * k, 2 * k);
                for (r, (hr, nur, qr)) in hs.drain(..).enumerate() {
                    h.rows_mut(2 * r, 2).copy_from(&hr);
                    nu.rows_mut(2 * r, 2).copy_from(&nur);
                    q.view_mut((2 * r, 2 * r), (2, 2)).copy_from(&qr);
                    nus.push(nur);
                }
                let s = &h * &self.cov * h.transpose() + &q;
                let s_inv = s
                    .clone()
                    .try_inverse()
                    .ok_or(FilterError::NotPositiveDefinite {
                        step: self.step,
                        landmark: None,
                    })?;
                for (r, &i) in order.iter().enumerate() {
                    let s_i: Matrix2<Real> = s.fixed_view::<2, 2>(2 * r, 2 * r).into_owned();
                    let nu_i = nus[r];
                    nis[i] = s_i
                        .try_inverse()
                        .map(|inv| (nu_i.transpose() * inv * nu_i)[0]);
                }
                self.apply_gain(&h, &s_inv, &q, &nu);
            }
        }
        Ok(())
    }

    /// K = Sigma H^T S^-1; mu += K nu; Sigma = (I - K H) Sigma, or Joseph (I - K H) Sigma (I - K H)^T + K Q K^T.
    fn apply_gain(
        &mut self,
        h: &DMatrix<Real>,
        s_inv: &DMatrix<Real>,
        q: &DMatrix<Real>,
        nu: &DVector<Real>,
    ) {
        let k = &self.cov * h.transpose() * s_inv;
        self.mean += &k * nu;
        self.mean[2] = wrap_angle(self.mean[2]);
        let n = self.n();
        let i_kh = DMatrix::identity(n, n) - &k * h;
        self.cov = match self.config.covariance_update {
            CovarianceUpdate::Standard => &i_kh * &self.cov,
            CovarianceUpdate::Joseph => {
                &i_kh * &self.cov * i_kh.transpose() + &k * q * k.transpose()
            }
        };
        self.cov = (&self.cov + self.cov.transpose()) * 0.5;
    }
}

fn low_jacobian(dz_dpose: &Matrix2x3<Real>, dz_dlandmark: &Matrix2<Real>) -> DMatrix<Real> {
    let mut low = DMatrix::zeros(2, 5);
    low.view_mut((0, 0), (2, 3)).copy_from(dz_dpose);
    low.view_mut((0, 3), (2, 2)).copy_from(dz_dlandmark);
    low
}
