//! UKF-SLAM (Julier & Uhlmann 1997; the SLAM form of Bailey et al. 2006 "Consistency of the EKF-SLAM
//! algorithm" and Martinez-Cantin & Castellanos 2005): the unscented transform instead of Jacobians, over
//!
//! - prediction: the state and the motion noise, `[x; w]` with `w ~ N(0, M)` in control space (or `N(0, R)`
//!   added to the pose for the additive model), through `x' = g(x_r, u + w)` (landmarks pass through);
//! - correction: the state, with additive `Q` (each re-observation, or the stacked scan in batch mode);
//! - initialisation: the state and the new measurement's noise, `[x; v]` with `v ~ N(0, Q)`, through
//!   `m = g^-1(x_r, z + v)`; the state's own block is kept as it was, the landmark's mean, its block and its
//!   cross-covariance come from the sigma points.
//!
//! Sigma points: the symmetric set of `2L + 1` points, `x_0 = mean`, `x_{+-i} = mean +- sqrt(L + lambda) s_i`
//! with `s_i` the columns of a square root of the covariance (from its eigen-decomposition, so a singular
//! covariance such as a known start is fine). Weights, scaled UT with `alpha = 1`, `beta = 2`, `kappa = 0`
//! (`lambda = 0`): `W0_mean = 0`, `W0_cov = 2`, `W_i = 1 / (2L)`; all covariance weights are positive, so the
//! covariances stay positive semi-definite at any state size.
//!
//! Angles: the heading and bearings of the sigma points are averaged as wrapped differences from a reference
//! (the heading of `g(mean)`, the bearing of `h(mean)`): `mean = ref + sum W_i wrap(y_i - ref)`, and every
//! deviation entering a covariance is wrapped. `Q` is evaluated at the unscented predicted measurement (the
//! rule of [`crate::MeasurementNoise`]), at the measured `z` for initialisation.
//!
//! Cost: `2L + 1` sigma points, each outer product `O(N^2)`: O(N^3) per prediction, per sequential observation
//! (once per scan in batch mode) and per new landmark; the EKF's update is O(N^2). The Freiburg prior mode is
//! not offered (its zero-innovation correction is an EKF construction).

use std::collections::HashMap;

use nalgebra::Cholesky;

use crate::kind::FilterKind;
use crate::known_id::{self, Innovation, Used};
use crate::linearisation::AtEstimate;
use crate::predict::{ControlNoise, control_noise, robot_motion};
use crate::slam_filter::{SlamFilter, own_state};
use crate::{
    Control, DMatrix, DVector, FilterConfig, FilterError, LandmarkInit, Matrix3, Measurement,
    MotionNoise, Observation, Real, UpdateMode, UpdateReport, Vector3, models, wrap_angle,
};

/// EKF-SLAM's unscented counterpart.
#[derive(Clone, Debug)]
pub struct UkfSlam {
    config: FilterConfig,
    mean: DVector<Real>,
    cov: DMatrix<Real>,
    ids: Vec<u64>,
    slots: HashMap<u64, usize>,
    step: u64,
}

/// The symmetric sigma points of `N(mean, cov)` and their weights `(mean weights, covariance weights)`.
fn sigma_points(
    mean: &DVector<Real>,
    cov: &DMatrix<Real>,
) -> (Vec<DVector<Real>>, Vec<Real>, Vec<Real>) {
    let l = mean.len();
    let eig = cov.clone().symmetric_eigen();
    let scale = (l as Real).sqrt(); // sqrt(L + lambda), lambda = 0
    let mut points = Vec::with_capacity(2 * l + 1);
    points.push(mean.clone());
    for i in 0..l {
        let s = eig.eigenvectors.column(i) * (eig.eigenvalues[i].max(0.0).sqrt() * scale);
        points.push(mean + &s);
        points.push(mean - &s);
    }
    let wi = 1.0 / (2.0 * l as Real);
    let mut wm = vec![wi; 2 * l + 1];
    let mut wc = wm.clone();
    wm[0] = 0.0;
    wc[0] = 2.0; // lambda / (L + lambda) + 1 - alpha^2 + beta
    (points, wm, wc)
}

/// `ref + sum W_i (y_i - ref)`, the components listed in `angles` differenced wrapped (and the result wrapped).
fn weighted_mean(
    ys: &[DVector<Real>],
    wm: &[Real],
    reference: &DVector<Real>,
    angles: &[usize],
) -> DVector<Real> {
    let mut out = reference.clone();
    for (y, &w) in ys.iter().zip(wm) {
        let mut d = y - reference;
        for &a in angles {
            d[a] = wrap_angle(d[a]);
        }
        out += d * w;
    }
    for &a in angles {
        out[a] = wrap_angle(out[a]);
    }
    out
}

/// The deviations `y_i - mean`, angle components wrapped, as the columns of a matrix.
fn deviations(ys: &[DVector<Real>], mean: &DVector<Real>, angles: &[usize]) -> DMatrix<Real> {
    let mut out = DMatrix::zeros(mean.len(), ys.len());
    for (i, y) in ys.iter().enumerate() {
        let mut d = y - mean;
        for &a in angles {
            d[a] = wrap_angle(d[a]);
        }
        out.set_column(i, &d);
    }
    out
}

/// `sum Wc_i a_i b_i^T` for deviation columns `a`, `b`.
fn weighted_cross(a: &DMatrix<Real>, b: &DMatrix<Real>, wc: &[Real]) -> DMatrix<Real> {
    let mut bw = b.clone();
    for (i, &w) in wc.iter().enumerate() {
        bw.column_mut(i).scale_mut(w);
    }
    a * bw.transpose()
}

impl UkfSlam {
    pub fn new(
        initial_pose: Vector3<Real>,
        initial_cov: Matrix3<Real>,
        config: FilterConfig,
    ) -> Result<Self, FilterError> {
        if let LandmarkInit::Prior { .. } = config.landmark_init {
            return Err(FilterError::UnsupportedConfig {
                filter: FilterKind::Ukf.name(),
                what: "the landmark prior (Freiburg course) initialisation",
            });
        }
        if config.innovation_gate.is_some() {
            return Err(FilterError::UnsupportedConfig {
                filter: FilterKind::Ukf.name(),
                what: "the innovation gate",
            });
        }
        let ekf = crate::EkfSlam::new(initial_pose, initial_cov, config)?; // validates alike
        Ok(Self {
            config,
            mean: ekf.mean().clone(),
            cov: ekf.cov().clone(),
            ids: Vec::new(),
            slots: HashMap::new(),
            step: 0,
        })
    }

    fn predict_ukf(&mut self, u: &Control) -> Result<(), FilterError> {
        let step = self.step + 1;
        let n = self.mean.len();
        let pose = self.mean.fixed_rows::<3>(0).into_owned();
        // validates the control and the noise model; its pose is the reference heading
        let (reference, _, _) = robot_motion(&self.config, &pose, u, &AtEstimate, step)?;
        let noise = match control_noise(self.config.motion_noise, u, step)? {
            ControlNoise::Additive(r) | ControlNoise::OfControl(r) => r,
        };
        let additive = matches!(self.config.motion_noise, MotionNoise::Additive(_));
        let move_pose = |x: &Vector3<Real>, w: &Vector3<Real>| -> Vector3<Real> {
            match (*u, additive) {
                (Control::Velocity { v, omega, dt }, false) => {
                    models::velocity_motion(x, v + w.x, omega + w.y, w.z, dt).pose
                }
                (Control::Odometry { rot1, trans, rot2 }, false) => {
                    models::odometry_motion(x, rot1 + w.x, trans + w.y, rot2 + w.z).pose
                }
                (Control::Velocity { v, omega, dt }, true) => {
                    models::velocity_motion(x, v, omega, 0.0, dt).pose + w
                }
                (Control::Odometry { rot1, trans, rot2 }, true) => {
                    models::odometry_motion(x, rot1, trans, rot2).pose + w
                }
                (
                    Control::Ackermann {
                        speed,
                        steering,
                        dt,
                        car,
                    },
                    false,
                ) => models::ackermann_motion(x, speed + w.x, steering + w.y, dt, &car).pose,
                (
                    Control::Ackermann {
                        speed,
                        steering,
                        dt,
                        car,
                    },
                    true,
                ) => models::ackermann_motion(x, speed, steering, dt, &car).pose + w,
            }
        };
        let mut aug_mean = self.mean.clone().resize_vertically(n + 3, 0.0);
        aug_mean.rows_mut(n, 3).fill(0.0);
        let mut aug_cov = self.cov.clone().resize(n + 3, n + 3, 0.0);
        aug_cov.view_mut((n, n), (3, 3)).copy_from(&noise);
        let (points, wm, wc) = sigma_points(&aug_mean, &aug_cov);
        let ys: Vec<DVector<Real>> = points
            .iter()
            .map(|p| {
                let x = p.fixed_rows::<3>(0).into_owned();
                let w = p.fixed_rows::<3>(n).into_owned();
                let mut y = p.rows(0, n).into_owned();
                y.fixed_rows_mut::<3>(0).copy_from(&move_pose(&x, &w));
                y
            })
            .collect();
        let mut reference_state = self.mean.clone();
        reference_state
            .fixed_rows_mut::<3>(0)
            .copy_from(&reference.pose);
        let mean = weighted_mean(&ys, &wm, &reference_state, &[2]);
        let d = deviations(&ys, &mean, &[2]);
        let cov = weighted_cross(&d, &d, &wc).symmetric_part();
        if !(mean.iter().chain(cov.iter()).all(|v| v.is_finite())) {
            return Err(FilterError::NonFinite {
                step,
                what: "predicted pose or covariance",
                landmark: None,
            });
        }
        self.mean = mean;
        self.cov = cov;
        self.step = step;
        Ok(())
    }

    /// One unscented correction with the stacked observations `used`; returns each one's innovation and the
    /// stacked NIS. Works on `(mean, cov)` in place only when it succeeds.
    fn correct(
        &self,
        mean: &mut DVector<Real>,
        cov: &mut DMatrix<Real>,
        obs: &[Observation],
        used: &[Used],
        innovations: &mut [Option<Innovation>],
    ) -> Result<Option<Real>, FilterError> {
        if used.is_empty() {
            return Ok(None);
        }
        let k = used.len();
        let measure = |x: &DVector<Real>| -> DVector<Real> {
            let pose = x.fixed_rows::<3>(0).into_owned();
            let mut z = DVector::zeros(2 * k);
            for (i, u) in used.iter().enumerate() {
                let col = 3 + 2 * self.slots[&u.id];
                let m = x.fixed_rows::<2>(col).into_owned();
                let h = models::predict_measurement(&obs[u.index].z, &pose, &m).z;
                z.fixed_rows_mut::<2>(2 * i).copy_from(&h);
            }
            z
        };
        // bearing components are angles
        let angles: Vec<usize> = used
            .iter()
            .enumerate()
            .filter(|(_, u)| matches!(obs[u.index].z, Measurement::RangeBearing { .. }))
            .map(|(i, _)| 2 * i + 1)
            .collect();
        let (points, wm, wc) = sigma_points(mean, cov);
        let zs: Vec<DVector<Real>> = points.iter().map(measure).collect();
        let z_hat = weighted_mean(&zs, &wm, &measure(mean), &angles);
        let dz = deviations(&zs, &z_hat, &angles);
        let dx = deviations(&points, mean, &[2]);
        let mut s = weighted_cross(&dz, &dz, &wc);
        let mut nu = DVector::zeros(2 * k);
        for (i, u) in used.iter().enumerate() {
            let z_i = z_hat.fixed_rows::<2>(2 * i).into_owned();
            let q = u.noise.cov_at(&z_i);
            let mut block = s.fixed_view_mut::<2, 2>(2 * i, 2 * i);
            block += q;
            nu.fixed_rows_mut::<2>(2 * i)
                .copy_from(&models::innovation(&obs[u.index].z, &z_i));
        }
        let s = s.symmetric_part();
        if !(s.iter().chain(nu.iter()).all(|v| v.is_finite())) {
            return Err(FilterError::NonFinite {
                step: self.step,
                what: "unscented predicted measurement",
                landmark: used.first().map(|u| u.id),
            });
        }
        let chol = Cholesky::new(s.clone()).ok_or(FilterError::NotPositiveDefinite {
            step: self.step,
            landmark: used.first().map(|u| u.id),
        })?;
        let c = weighted_cross(&dx, &dz, &wc); // C = sum W (x - mean)(z - z_hat)^T
        let gain = chol.solve(&c.transpose()).transpose(); // K = C S^-1
        *mean += &gain * &nu;
        mean[2] = wrap_angle(mean[2]);
        *cov = (&*cov - &gain * &s * gain.transpose()).symmetric_part();
        for (i, u) in used.iter().enumerate() {
            let s_i = s.fixed_view::<2, 2>(2 * i, 2 * i).into_owned();
            let nu_i = nu.fixed_rows::<2>(2 * i).into_owned();
            let nis = Cholesky::new(s_i).map_or(Real::NAN, |c| nu_i.dot(&c.solve(&nu_i)));
            innovations[u.index] = Some((nu_i, s_i, nis));
        }
        Ok(Some(nu.dot(&chol.solve(&nu))))
    }

    /// Adds a landmark from the sigma points of `[x; v]`, `v ~ N(0, Q(z))`.
    fn initialise(
        &self,
        mean: &mut DVector<Real>,
        cov: &mut DMatrix<Real>,
        o: &Observation,
        u: &Used,
    ) -> Result<(), FilterError> {
        let n = mean.len();
        let z = o.z.vector();
        let q = u.noise.cov_at(&z);
        let mut aug_mean = mean.clone().resize_vertically(n + 2, 0.0);
        aug_mean.rows_mut(n, 2).fill(0.0);
        let mut aug_cov = cov.clone().resize(n + 2, n + 2, 0.0);
        aug_cov.view_mut((n, n), (2, 2)).copy_from(&q);
        let (points, wm, wc) = sigma_points(&aug_mean, &aug_cov);
        let place = |p: &DVector<Real>| -> DVector<Real> {
            let pose = p.fixed_rows::<3>(0).into_owned();
            let zv = z + p.fixed_rows::<2>(n).into_owned();
            let m = models::landmark_from_measurement(&o.z.with_vector(&zv), &pose).landmark;
            DVector::from_column_slice(m.as_slice())
        };
        let ms: Vec<DVector<Real>> = points.iter().map(place).collect();
        let m_hat = weighted_mean(&ms, &wm, &place(&aug_mean), &[]);
        let dm = deviations(&ms, &m_hat, &[]);
        let dx = deviations(
            &points
                .iter()
                .map(|p| p.rows(0, n).into_owned())
                .collect::<Vec<_>>(),
            mean,
            &[2],
        );
        let s_mx = weighted_cross(&dm, &dx, &wc);
        let s_mm = weighted_cross(&dm, &dm, &wc).symmetric_part();
        if !(m_hat
            .iter()
            .chain(s_mx.iter())
            .chain(s_mm.iter())
            .all(|v| v.is_finite()))
        {
            return Err(FilterError::NonFinite {
                step: self.step,
                what: "new landmark",
                landmark: Some(u.id),
            });
        }
        *mean = std::mem::replace(mean, DVector::zeros(0)).resize_vertically(n + 2, 0.0);
        mean.rows_mut(n, 2).copy_from(&m_hat);
        *cov = std::mem::replace(cov, DMatrix::zeros(0, 0)).resize(n + 2, n + 2, 0.0);
        cov.view_mut((n, 0), (2, n)).copy_from(&s_mx);
        cov.view_mut((0, n), (n, 2)).copy_from(&s_mx.transpose());
        cov.view_mut((n, n), (2, 2)).copy_from(&s_mm);
        Ok(())
    }

    fn update_ukf(&mut self, obs: &[Observation]) -> Result<UpdateReport, FilterError> {
        let associated = known_id::associate(obs, &self.slots, self.step)?;
        let (reobserved, new) = (&associated.reobserved, &associated.new);
        let (mut mean, mut cov) = (self.mean.clone(), self.cov.clone());
        let mut innovations = vec![None; obs.len()];
        let stacked_nis = match self.config.update_mode {
            UpdateMode::Sequential => {
                let mut total = 0.0;
                for u in reobserved {
                    let one = std::slice::from_ref(u);
                    total += self
                        .correct(&mut mean, &mut cov, obs, one, &mut innovations)?
                        .unwrap_or(0.0);
                }
                Some(total)
            }
            UpdateMode::Batch => {
                self.correct(&mut mean, &mut cov, obs, reobserved, &mut innovations)?
            }
        };
        let mut slots = self.slots.clone();
        let mut ids = self.ids.clone();
        for u in new {
            self.initialise(&mut mean, &mut cov, &obs[u.index], u)?;
            slots.insert(u.id, ids.len());
            ids.push(u.id);
        }
        self.mean = mean;
        self.cov = cov;
        self.slots = slots;
        self.ids = ids;
        Ok(known_id::report(
            obs,
            associated,
            &innovations,
            &self.slots,
            stacked_nis,
        ))
    }
}

impl SlamFilter for UkfSlam {
    fn name(&self) -> &'static str {
        FilterKind::Ukf.name()
    }
    fn predict(&mut self, u: &Control) -> Result<(), FilterError> {
        self.predict_ukf(u)
    }
    fn update(&mut self, obs: &[Observation]) -> Result<UpdateReport, FilterError> {
        self.update_ukf(obs)
    }
    own_state!();
}
