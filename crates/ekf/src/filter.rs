//! The standard EKF-SLAM filter, [`EkfSlam`]: its state, the predict and update it offers, and the entry points
//! through which the other variants run the same core with their own linearisation (`linearisation.rs`).

use crate::anonymous::{self, Anonymous};
use crate::corrector::{Corrector, OneStep};
use crate::linearisation::{AtEstimate, MeasurementLinearisation, MotionLinearisation};
use crate::predict;
use crate::report::LastChange;
use crate::slam_filter::SlamFilter;
use crate::state::SlamState;
use crate::update::{self, Update};
use crate::validate::{checked_covariance, validate_config};
use crate::{
    Association, Control, CovarianceChange, DMatrix, DVector, FilterConfig, FilterError,
    FilterKind, LandmarkStatus, Matrix2, Matrix3, Observation, Real, UpdateReport, Vector2,
    Vector3,
};

/// EKF-SLAM, Jacobians at the estimate. State `[x, y, theta, m1x, m1y, ...]`, landmarks in the order first
/// seen; association by known ids, or without ids when configured ([`Association::Anonymous`]).
///
/// ```
/// use ekfslam_ekf::{
///     Control, EkfSlam, FilterConfig, Matrix2, Matrix3, Measurement, MotionNoise, Observation, Outcome,
///     Vector2, Vector3,
/// };
///
/// let config = FilterConfig::new(MotionNoise::VelocityAlpha([0.01, 0.002, 0.002, 0.01, 0.001, 0.001]));
/// let mut filter = EkfSlam::new(Vector3::zeros(), Matrix3::identity() * 1e-4, config)?;
/// let ahead = |range| Observation {
///     id: Some(7),
///     z: Measurement::RangeBearing { range, bearing: 0.0 },
///     noise: Matrix2::new(0.01, 0.0, 0.0, 0.001).into(),
/// };
/// // one second at 1 m/s straight ahead, then landmark 7 seen 2 m ahead: mapped at (3, 0)
/// let drive = Control::Velocity { v: 1.0, omega: 0.0, dt: 1.0 };
/// filter.predict(&drive)?;
/// assert!((filter.pose() - Vector3::new(1.0, 0.0, 0.0)).amax() < 1e-12);
/// filter.update(&[ahead(2.0)])?;
/// let (landmark, _) = filter.landmark(7).expect("mapped");
/// assert!((landmark - Vector2::new(3.0, 0.0)).amax() < 1e-12);
/// // one more second, and seen again 1 m ahead: the re-observation corrects the state
/// filter.predict(&drive)?;
/// let before = filter.pose_cov();
/// let report = filter.update(&[ahead(1.0)])?;
/// assert_eq!(report.observations[0].outcome, Outcome::Updated);
/// assert!(report.observations[0].nis.expect("a re-observation") < 1e-12); // seen where predicted
/// assert!(filter.pose_cov()[(0, 0)] < before[(0, 0)]);
/// # Ok::<(), ekfslam_ekf::FilterError>(())
/// ```
#[derive(Clone, Debug)]
pub struct EkfSlam {
    config: FilterConfig,
    pub(crate) state: SlamState,
    /// Association without ids and landmark management, when configured.
    anonymous: Option<Anonymous>,
    /// Updates committed so far.
    updates: u64,
    /// What the last committed update did to the covariance (see [`CovarianceChange`]).
    last_change: Option<LastChange>,
}

impl EkfSlam {
    /// A filter with no landmarks. `initial_cov` must be symmetric positive semi-definite (zero is fine).
    pub fn new(
        initial_pose: Vector3<Real>,
        initial_cov: Matrix3<Real>,
        config: FilterConfig,
    ) -> Result<Self, FilterError> {
        validate_config(&config)?;
        if !initial_pose.iter().all(|v| v.is_finite()) {
            return Err(FilterError::NonFinite {
                step: 0,
                what: "initial pose",
                landmark: None,
            });
        }
        let initial_cov =
            checked_covariance(&initial_cov).ok_or(FilterError::InvalidCovariance {
                step: 0,
                what: "initial pose covariance",
                landmark: None,
            })?;
        let anonymous = match config.association {
            Association::KnownIds => None,
            Association::Anonymous(a) => Some(Anonymous::new(&a)?),
        };
        Ok(Self {
            config,
            state: SlamState::new(&initial_pose, &initial_cov),
            anonymous,
            updates: 0,
            last_change: None,
        })
    }

    /// What the last committed update did to the covariance; `None` before the first one and after an update
    /// that also removed landmarks or associated without ids (the anonymous mode describes no change).
    pub fn last_change(&self) -> Option<CovarianceChange<'_>> {
        self.last_change.as_ref().map(LastChange::view)
    }

    /// Prediction: `mu_r <- g(mu_r, u)`, `Sigma_rr <- G Sigma_rr G^T + V M V^T` (or `+ R`), `Sigma_rm <- G Sigma_rm`.
    /// O(N): only the robot rows and columns change.
    pub fn predict(&mut self, u: &Control) -> Result<(), FilterError> {
        self.predict_with(u, &AtEstimate)
    }

    /// Correction with the observations of one time step. Re-observed landmarks correct the state (sequentially
    /// or stacked, per the configuration), then landmarks seen for the first time are added.
    ///
    /// With known ids, anonymous observations and repeats of an id within the step are rejected and reported.
    /// With [`Association::Anonymous`] the ids are ignored: the filter associates the scan itself, then
    /// confirms and removes landmarks, and reports each decision in [`UpdateReport::association`]. On error the
    /// state is unchanged.
    pub fn update(&mut self, obs: &[Observation]) -> Result<UpdateReport, FilterError> {
        self.update_associating(obs, &AtEstimate)
    }

    /// Number of predictions so far (named in error messages).
    pub fn step(&self) -> u64 {
        self.state.step
    }

    pub fn config(&self) -> &FilterConfig {
        &self.config
    }

    pub fn pose(&self) -> Vector3<Real> {
        self.state.pose()
    }

    pub fn pose_cov(&self) -> Matrix3<Real> {
        self.state.pose_cov()
    }

    /// Landmark ids in slot order (the order of the state).
    pub fn landmark_ids(&self) -> &[u64] {
        &self.state.ids
    }

    /// Mean and 2x2 covariance of a mapped landmark.
    pub fn landmark(&self, id: u64) -> Option<(Vector2<Real>, Matrix2<Real>)> {
        self.state.landmark(id)
    }

    /// Where a mapped landmark stands: confirmed with known ids, tentative or confirmed without (`None`: not
    /// mapped).
    pub fn landmark_status(&self, id: u64) -> Option<LandmarkStatus> {
        let slot = *self.state.slots.get(&id)?;
        match &self.anonymous {
            None => Some(LandmarkStatus::Confirmed),
            Some(anon) => anon.status(slot),
        }
    }

    pub fn mean(&self) -> &DVector<Real> {
        &self.state.mean
    }

    /// Sigma, whole. The filter keeps only its lower triangle, so the first call after a change builds it: a copy
    /// and a mirror, O(N^2). From the first call on, the filter holds a second matrix of Sigma's size for the
    /// rest of its life (each later build reuses it, so that none pays page faults again). What needs only
    /// blocks of Sigma reads them cheaper through [`Self::pose_cov`], [`Self::landmark`] and [`Self::cov_lower`].
    pub fn cov(&self) -> &DMatrix<Real> {
        self.state.cov.full()
    }

    /// Sigma's storage: the lower triangle (diagonal included) is Sigma's, above it the entries are unspecified.
    /// Free; for what reads only that triangle.
    pub fn cov_lower(&self) -> &DMatrix<Real> {
        self.state.cov.lower()
    }

    /// The prediction with the motion Jacobians where `linearisation` says (the variants' entry point).
    pub(crate) fn predict_with(
        &mut self,
        u: &Control,
        linearisation: &dyn MotionLinearisation,
    ) -> Result<(), FilterError> {
        predict::predict(&mut self.state, &self.config, u, linearisation)
    }

    /// The update as configured, by known ids or associating without them, with the correction's measurement
    /// Jacobians where `lin` says (the entry point of the variants that associate: FEJ, OC). Association itself
    /// tests compatibility with the Jacobians at the estimate.
    pub(crate) fn update_associating(
        &mut self,
        obs: &[Observation],
        lin: &dyn MeasurementLinearisation,
    ) -> Result<UpdateReport, FilterError> {
        if let Some(mut anon) = self.anonymous.take() {
            let report = self.update_anonymous(&mut anon, obs, lin);
            self.anonymous = Some(anon);
            // association and removal change the state beyond one correction
            self.last_change = None;
            return report;
        }
        self.update_with(obs, lin, &OneStep)
    }

    /// The update by known ids with the measurement Jacobians where `lin` says, folded in by `corrector` (the
    /// variants' entry point).
    pub(crate) fn update_with(
        &mut self,
        obs: &[Observation],
        lin: &dyn MeasurementLinearisation,
        corrector: &dyn Corrector,
    ) -> Result<UpdateReport, FilterError> {
        self.update_with_options(
            obs,
            &Update {
                lin,
                corrector,
                gain_scale: 1.0,
            },
        )
    }

    fn update_with_options(
        &mut self,
        obs: &[Observation],
        how: &Update<'_>,
    ) -> Result<UpdateReport, FilterError> {
        let (report, change) =
            update::update(&mut self.state, &self.config, obs, how, self.updates + 1)?;
        self.updates = change.update;
        self.last_change = Some(change);
        Ok(report)
    }

    /// The update of an anonymous filter (module `anonymous`), correcting with the Jacobians `lin` gives;
    /// `anon` is this filter's, taken out for the call.
    fn update_anonymous(
        &mut self,
        anon: &mut Anonymous,
        obs: &[Observation],
        lin: &dyn MeasurementLinearisation,
    ) -> Result<UpdateReport, FilterError> {
        if obs.is_empty() {
            let mut report = self.update_with(obs, lin, &OneStep)?;
            report.association = Some(anonymous::no_scan());
            return Ok(report);
        }
        let s = &self.state;
        let plan = anon.plan(&s.mean, s.cov.lower(), &s.ids, obs, s.step)?;
        let kept = self.state.clone();
        let mut report = self.update_with(&plan.observations, lin, &OneStep)?;
        if !plan.removed_slots.is_empty()
            && let Err(e) = self.state.remove_slots(&plan.removed_slots)
        {
            // Cannot happen (the manager's slots are the state's); undo the correction all the same.
            self.state = kept;
            return Err(e.into());
        }
        anon.commit(plan, &mut report, &self.state.slots);
        Ok(report)
    }
}

impl SlamFilter for EkfSlam {
    fn name(&self) -> &'static str {
        FilterKind::Standard.name()
    }
    fn predict(&mut self, u: &Control) -> Result<(), FilterError> {
        EkfSlam::predict(self, u)
    }
    fn update(&mut self, obs: &[Observation]) -> Result<UpdateReport, FilterError> {
        EkfSlam::update(self, obs)
    }
    fn step(&self) -> u64 {
        EkfSlam::step(self)
    }
    fn pose(&self) -> Vector3<Real> {
        EkfSlam::pose(self)
    }
    fn pose_cov(&self) -> Matrix3<Real> {
        EkfSlam::pose_cov(self)
    }
    fn landmark_ids(&self) -> &[u64] {
        EkfSlam::landmark_ids(self)
    }
    fn landmark(&self, id: u64) -> Option<(Vector2<Real>, Matrix2<Real>)> {
        EkfSlam::landmark(self, id)
    }
    fn landmark_status(&self, id: u64) -> Option<LandmarkStatus> {
        EkfSlam::landmark_status(self, id)
    }
    fn mean(&self) -> &DVector<Real> {
        EkfSlam::mean(self)
    }
    fn cov(&self) -> &DMatrix<Real> {
        EkfSlam::cov(self)
    }
    fn cov_lower(&self) -> &DMatrix<Real> {
        EkfSlam::cov_lower(self)
    }
    fn last_change(&self) -> Option<CovarianceChange<'_>> {
        EkfSlam::last_change(self)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::{
        CovarianceUpdate, LandmarkInit, Measurement, MeasurementNoise, MotionNoise, UpdateMode,
        models,
    };

    #[test]
    fn rejects_non_psd_initial_covariance() {
        let config = FilterConfig::new(MotionNoise::Additive(Matrix3::zeros()));
        let bad = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
        assert!(matches!(
            EkfSlam::new(Vector3::zeros(), bad, config),
            Err(FilterError::InvalidCovariance {
                what: "initial pose covariance",
                ..
            })
        ));
    }

    /// Nothing in the filter reads Sigma above the diagonal of its storage: a filter whose entries above the
    /// diagonal are spoiled (NaN) after every call gives the bits of one left alone, in both update modes and
    /// covariance forms, with landmarks initialised with cross-covariance or a prior, and with association
    /// without ids, where a landmark that vanishes is deleted; through predictions, new landmarks and
    /// re-observations. (The iterated updates of the IEKF run the same check in `iekf.rs`.)
    #[test]
    fn nothing_reads_above_the_diagonal() {
        let anonymous = crate::Association::Anonymous(crate::AnonymousAssociation {
            association: crate::association::AssociationConfig::new(
                crate::association::Method::Jcbb,
            ),
            management: crate::landmarks::ManagementConfig::default(),
            view: crate::ViewLimits {
                min_range: 0.0,
                max_range: 100.0,
                fov: std::f64::consts::TAU,
            },
        });
        let mut cases = Vec::new();
        for mode in [UpdateMode::Sequential, UpdateMode::Batch] {
            for form in [CovarianceUpdate::Standard, CovarianceUpdate::Joseph] {
                for init in [
                    LandmarkInit::CrossCovariance,
                    LandmarkInit::Prior { variance: 50.0 },
                ] {
                    cases.push((mode, form, init, crate::Association::KnownIds));
                }
            }
        }
        cases.push((
            UpdateMode::Sequential,
            CovarianceUpdate::Joseph,
            LandmarkInit::CrossCovariance,
            anonymous,
        ));
        for (mode, form, init, association) in cases {
            let mut config = ring_config(mode, form, init);
            config.association = association;
            reads_only_the_lower_triangle(config, &|f, obs| f.update(obs));
        }
    }

    /// The motion noise of [`reads_only_the_lower_triangle`]'s run, with the given update settings.
    pub(crate) fn ring_config(
        mode: UpdateMode,
        form: CovarianceUpdate,
        init: LandmarkInit,
    ) -> FilterConfig {
        let mut config = FilterConfig::new(MotionNoise::VelocityAlpha([
            0.01, 0.002, 0.002, 0.01, 0.001, 0.001,
        ]));
        (
            config.update_mode,
            config.covariance_update,
            config.landmark_init,
        ) = (mode, form, init);
        config
    }

    /// An update of the filter with a scan.
    pub(crate) type UpdateFn<'a> =
        dyn Fn(&mut EkfSlam, &[Observation]) -> Result<UpdateReport, FilterError> + 'a;

    /// Runs a filter with `config` and one whose entries above the diagonal are spoiled (NaN) after every
    /// call, updating both with `update`, and asserts that they agree bit for bit: eight landmarks on a ring,
    /// seen from a robot turning inside it, a few more each step; without ids, landmark 1 vanishes from the
    /// world (still in view) after step 5, and must be deleted.
    pub(crate) fn reads_only_the_lower_triangle(config: FilterConfig, update: &UpdateFn<'_>) {
        let spoil = |f: &mut EkfSlam| {
            let m = f.state.cov.lower_mut();
            for j in 1..m.ncols() {
                for i in 0..j {
                    m[(i, j)] = Real::NAN;
                }
            }
        };
        let bits = |m: &[Real]| m.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let noise = MeasurementNoise::Fixed(Matrix2::new(0.02, 0.0, 0.0, 0.001));
        let without_ids = config.association != crate::Association::KnownIds;
        let p0 = Matrix3::from_diagonal(&Vector3::new(0.01, 0.02, 0.005));
        let mut clean = EkfSlam::new(Vector3::new(0.1, -0.2, 0.3), p0, config).unwrap();
        let mut spoiled = clean.clone();
        spoil(&mut spoiled);
        let truth = |id: u64| {
            let a = id as Real * 0.8;
            Vector2::new(4.0 * a.cos(), 4.0 * a.sin())
        };
        let mut deleted = false;
        for step in 0..20u64 {
            let u = Control::Velocity {
                v: 0.4,
                omega: 0.3,
                dt: 0.2,
            };
            clean.predict(&u).unwrap();
            spoiled.predict(&u).unwrap();
            spoil(&mut spoiled);
            let pose = clean.pose();
            let seen = |id: u64| !(without_ids && id == 1 && step > 5);
            let obs: Vec<Observation> = (1..=(2 + step / 2).min(8))
                .filter(|&id| seen(id))
                .map(|id| {
                    let z = models::predict_measurement(
                        &Measurement::RangeBearing {
                            range: 0.0,
                            bearing: 0.0,
                        },
                        &pose,
                        &truth(id),
                    )
                    .z;
                    Observation {
                        id: Some(id),
                        z: Measurement::RangeBearing {
                            range: z[0] + 0.01 * (step as Real).sin(),
                            bearing: z[1] - 0.005,
                        },
                        noise,
                    }
                })
                .collect();
            let mapped = clean.landmark_ids().len();
            update(&mut clean, &obs).unwrap();
            update(&mut spoiled, &obs).unwrap();
            deleted |= clean.landmark_ids().len() < mapped;
            let what = format!("{config:?} step {step}");
            assert_eq!(
                bits(spoiled.cov().as_slice()),
                bits(clean.cov().as_slice()),
                "{what}"
            );
            assert!(clean.cov().iter().all(|x| x.is_finite()), "{what}");
            spoil(&mut spoiled);
            assert_eq!(
                bits(spoiled.mean().as_slice()),
                bits(clean.mean().as_slice()),
                "{what}"
            );
            assert_eq!(spoiled.pose_cov(), clean.pose_cov(), "{what}");
            for &id in clean.landmark_ids() {
                assert_eq!(spoiled.landmark(id), clean.landmark(id), "{what}");
            }
        }
        assert!(
            clean.landmark_ids().len() >= 6,
            "the test maps its landmarks"
        );
        assert_eq!(
            deleted, without_ids,
            "a landmark is deleted exactly when associating without ids"
        );
    }

    /// Joseph wiring: with the optimal gain the Joseph and standard forms agree (to rounding), so a filter that
    /// silently ran the standard form under `CovarianceUpdate::Joseph` would pass every other test. With a
    /// deliberately wrong gain `K = 1.3 K*` they differ: the Joseph form must give the dense
    /// `(I - K H) P (I - K H)^T + K Q K^T`, the standard form `P - K S K^T`; both checked, in both update modes,
    /// with two observations (the second one linearised after the first in sequential mode).
    #[test]
    fn joseph_form_is_what_runs_when_configured() {
        let q = Matrix2::new(0.04, 0.0, 0.0, 0.002);
        let o = |id, range, bearing| Observation {
            id: Some(id),
            z: Measurement::RangeBearing { range, bearing },
            noise: MeasurementNoise::Fixed(q),
        };
        let scale = 1.3;
        for mode in [UpdateMode::Sequential, UpdateMode::Batch] {
            let run = |form| {
                let mut config = FilterConfig::new(MotionNoise::Additive(Matrix3::from_diagonal(
                    &Vector3::new(0.02, 0.01, 0.003),
                )));
                config.update_mode = mode;
                config.covariance_update = form;
                let p0 = Matrix3::from_diagonal(&Vector3::new(0.05, 0.03, 0.01));
                let mut f = EkfSlam::new(Vector3::new(0.5, -0.2, 0.3), p0, config).unwrap();
                f.update(&[o(1, 3.0, 0.4), o(2, 2.0, -0.7)]).unwrap();
                f.predict(&Control::Odometry {
                    rot1: 0.1,
                    trans: 0.5,
                    rot2: -0.05,
                })
                .unwrap();
                let before = f.clone();
                let obs = [o(1, 2.7, 0.35), o(2, 1.8, -0.85)];
                let scaled = Update {
                    lin: &AtEstimate,
                    corrector: &OneStep,
                    gain_scale: scale,
                };
                f.update_with_options(&obs, &scaled).unwrap();
                (before, obs, f)
            };
            let (before, obs, joseph) = run(CovarianceUpdate::Joseph);
            let (_, _, standard) = run(CovarianceUpdate::Standard);
            let (expected_joseph, expected_standard) =
                dense_scaled_gain(&before, &obs, scale, mode);
            let size = before.cov().amax();
            let err = |a: &DMatrix<Real>, b: &DMatrix<Real>| (a - b).amax() / size;
            assert!(
                err(joseph.cov(), &expected_joseph) < 1e-12,
                "{mode:?}: Joseph form off by {:e}",
                err(joseph.cov(), &expected_joseph)
            );
            assert!(
                err(standard.cov(), &expected_standard) < 1e-12,
                "{mode:?}: standard form off by {:e}",
                err(standard.cov(), &expected_standard)
            );
            // The test has power only if the two forms differ here by far more than the tolerance.
            assert!(err(&expected_joseph, &expected_standard) > 1e-4, "{mode:?}");
        }
    }

    /// The dense Joseph and standard covariances after `obs` with gains `scale * K*`, each observation in turn
    /// (sequential) or stacked (batch), from the textbook formulas.
    fn dense_scaled_gain(
        before: &EkfSlam,
        obs: &[Observation],
        scale: Real,
        mode: UpdateMode,
    ) -> (DMatrix<Real>, DMatrix<Real>) {
        let n = before.mean().len();
        let jacobian = |mean: &DVector<Real>, o: &Observation| {
            let slot = before.state.slots[&o.id.unwrap()];
            let pose = mean.fixed_rows::<3>(0).into_owned();
            let m = mean.fixed_rows::<2>(3 + 2 * slot).into_owned();
            let p = models::predict_measurement(&o.z, &pose, &m);
            let mut h = DMatrix::zeros(2, n);
            h.view_mut((0, 0), (2, 3)).copy_from(&p.dz_dpose);
            h.view_mut((0, 3 + 2 * slot), (2, 2))
                .copy_from(&p.dz_dlandmark);
            (h, models::innovation(&o.z, &p.z))
        };
        let q_of = |o: &Observation| match o.noise {
            MeasurementNoise::Fixed(q) => DMatrix::from_column_slice(2, 2, q.as_slice()),
            _ => unreachable!("fixed noise in this test"),
        };
        let correct = |p: &DMatrix<Real>, h: &DMatrix<Real>, q: &DMatrix<Real>, joseph: bool| {
            let s = h * p * h.transpose() + q;
            let k = p * h.transpose() * s.clone().try_inverse().unwrap() * scale;
            let i_kh = DMatrix::identity(n, n) - &k * h;
            let cov = if joseph {
                &i_kh * p * i_kh.transpose() + &k * q * k.transpose()
            } else {
                p - &k * &s * k.transpose()
            };
            (cov, k)
        };
        let mut out = Vec::new();
        for joseph in [true, false] {
            let mut mean = before.mean().clone();
            let mut p = before.cov().clone();
            match mode {
                UpdateMode::Sequential => {
                    for o in obs {
                        let (h, nu) = jacobian(&mean, o);
                        let (cov, k) = correct(&p, &h, &q_of(o), joseph);
                        mean += k * DVector::from_column_slice(nu.as_slice());
                        p = cov;
                    }
                }
                UpdateMode::Batch => {
                    let mut h = DMatrix::zeros(2 * obs.len(), n);
                    let mut q = DMatrix::zeros(2 * obs.len(), 2 * obs.len());
                    for (i, o) in obs.iter().enumerate() {
                        h.rows_mut(2 * i, 2).copy_from(&jacobian(&mean, o).0);
                        q.view_mut((2 * i, 2 * i), (2, 2)).copy_from(&q_of(o));
                    }
                    p = correct(&p, &h, &q, joseph).0;
                }
            }
            out.push(p);
        }
        let standard = out.pop().unwrap();
        (out.pop().unwrap(), standard)
    }

    /// `last_change` describes the update: the covariance after it is `Sigma0 - V V^T` on the corrected rows
    /// (relative to the size of Sigma), in every update mode, covariance form and landmark initialisation, with
    /// landmarks re-observed and new ones in the same step; the prediction between leaves the landmark block
    /// bit for bit as it was.
    #[test]
    fn last_change_describes_the_update() {
        let q = Matrix2::new(0.04, 0.0, 0.0, 0.002);
        let o = |id, range, bearing| Observation {
            id: Some(id),
            z: Measurement::RangeBearing { range, bearing },
            noise: MeasurementNoise::Fixed(q),
        };
        for mode in [UpdateMode::Sequential, UpdateMode::Batch] {
            for form in [CovarianceUpdate::Standard, CovarianceUpdate::Joseph] {
                for init in [
                    LandmarkInit::CrossCovariance,
                    LandmarkInit::Prior { variance: 100.0 },
                ] {
                    let mut config = FilterConfig::new(MotionNoise::Additive(
                        Matrix3::from_diagonal(&Vector3::new(0.02, 0.01, 0.003)),
                    ));
                    config.update_mode = mode;
                    config.covariance_update = form;
                    config.landmark_init = init;
                    let p0 = Matrix3::from_diagonal(&Vector3::new(0.05, 0.03, 0.01));
                    let mut f = EkfSlam::new(Vector3::new(0.5, -0.2, 0.3), p0, config).unwrap();
                    assert!(f.last_change().is_none());
                    f.update(&[o(1, 3.0, 0.4), o(2, 2.0, -0.7)]).unwrap();
                    let control = Control::Odometry {
                        rot1: 0.1,
                        trans: 0.5,
                        rot2: -0.05,
                    };
                    let landmark_block = |f: &EkfSlam| {
                        let n = f.mean().len();
                        f.cov().view((3, 3), (n - 3, n - 3)).into_owned()
                    };
                    let before_predict = landmark_block(&f);
                    f.predict(&control).unwrap();
                    assert_eq!(
                        landmark_block(&f),
                        before_predict,
                        "predict touched the map"
                    );
                    let before = f.cov().clone();
                    f.update(&[o(1, 2.7, 0.35), o(3, 1.5, 0.1), o(2, 1.8, -0.85)])
                        .unwrap();
                    let c = f.last_change().expect("a committed update");
                    let what = format!("{mode:?} {form:?} {init:?}");
                    assert_eq!(c.update, 2, "{what}");
                    assert_eq!(c.dim_before, 7, "{what}");
                    let dim = c.dim;
                    let mut expected = DMatrix::zeros(dim, dim);
                    expected.view_mut((0, 0), (7, 7)).copy_from(&before);
                    for i in 7..dim {
                        expected[(i, i)] = c.prior_variance.expect("prior blocks");
                    }
                    expected -= c.downdate * c.downdate.transpose();
                    let got = f.cov().view((0, 0), (dim, dim)).into_owned();
                    let err = (&got - &expected).amax() / before.amax();
                    assert!(err < 1e-12, "{what}: off by {err:e}");
                    assert_eq!(f.mean().len(), 9, "{what}");
                    // the change is a real one: V V^T is far above the tolerance
                    assert!((c.downdate * c.downdate.transpose()).amax() > 1e-4 * before.amax());
                }
            }
        }
    }
}
