//! The EKF-SLAM filter: state, prediction, update and landmark initialisation.

use std::collections::HashMap;

use nalgebra::{Cholesky, Dyn, Matrix2xX, SMatrix};

use crate::correction::{HBlock, LowRank, PriorCov, gain, h_times};
use crate::known_id::{self, Innovation};
use crate::models::{self, MotionPrediction};
use crate::symmetric::SymmetricLower;
use crate::{
    Control, DMatrix, DVector, FilterConfig, FilterError, LandmarkInit, Matrix2, Matrix3,
    Measurement, MeasurementNoise, MotionNoise, Observation, Real, UpdateMode, UpdateReport,
    Vector2, Vector3, wrap_angle,
};

/// EKF-SLAM with known data association. State `[x, y, theta, m1x, m1y, ...]`, landmarks in the order first seen.
#[derive(Clone, Debug)]
pub struct EkfSlam {
    config: FilterConfig,
    pub(crate) mean: DVector<Real>,
    /// Sigma, kept by its lower triangle: the update and the prediction never touch the other half.
    pub(crate) cov: SymmetricLower,
    pub(crate) ids: Vec<u64>,
    pub(crate) slots: HashMap<u64, usize>,
    step: u64,
    /// Association without ids and landmark management, when configured.
    pub(crate) anonymous: Option<crate::anonymous::Anonymous>,
    /// Updates committed so far.
    updates: u64,
    /// What the last committed update did to the covariance (see [`CovarianceChange`]).
    last_change: Option<LastChange>,
}

/// The stored form of [`CovarianceChange`].
#[derive(Clone, Debug)]
struct LastChange {
    update: u64,
    dim_before: usize,
    dim: usize,
    prior_variance: Option<Real>,
    downdate: DMatrix<Real>,
}

/// What the last committed update did to the covariance, for a consumer that keeps something derived from it
/// and wants to follow it in O(N^2 k) instead of recomputing it (the harness keeps a Cholesky factor of the map
/// block for the joint map NEES). Read-only; it carries no truth.
///
/// With `Sigma0` the covariance just before update number [`Self::update`] (`dim_before` rows; in
/// [`LandmarkInit::Prior`] mode extended to `dim` rows by independent blocks `prior_variance * I` for the landmarks
/// that update added), the covariance after it is, on its first `dim` rows and columns,
///
/// ```text
/// Sigma = Sigma0 - V V^T,   V = downdate (dim x 2k): column pairs K_i L_i, with K_i the gain and L_i the
///                            Cholesky factor of S_i of each (sequential) or all (batch, one 2k x 2k L) observations
/// ```
///
/// since `K S K^T = (K L)(K L)^T`. That is the standard form's correction exactly; the Joseph form applies
/// `V V^T - (K B^T + B K^T)` instead, which equals `-V V^T` for the optimal gain `K = B S^-1` the filter uses
/// (`K B^T = B S^-1 B^T = K S K^T`), so there it holds to rounding. Rows and columns beyond `dim` are landmarks
/// initialised after the correction: read them from the covariance. Prediction changes only the robot rows and
/// columns, never the landmark block, so the landmark block changes only through what this describes.
#[derive(Clone, Copy, Debug)]
pub struct CovarianceChange<'a> {
    /// The number of the update (1 for the first committed update; failed updates change nothing).
    pub update: u64,
    /// Rows of the covariance before the update.
    pub dim_before: usize,
    /// Rows the correction covers (`dim_before` plus the prior blocks of [`LandmarkInit::Prior`] mode).
    pub dim: usize,
    /// The variance of those prior blocks (`None` in cross-covariance mode).
    pub prior_variance: Option<Real>,
    /// `V`, `dim x 2k`.
    pub downdate: &'a DMatrix<Real>,
}

/// Where the measurement Jacobians of an update are evaluated. Predicted measurements, innovations and means
/// always come from the estimate.
#[derive(Clone, Copy)]
pub(crate) enum Linearisation<'a> {
    /// At the estimate (the standard EKF).
    Estimate,
    /// At a supplied true state (the "ideal EKF" of consistency studies): `H`, and `Gr`, `Gz` of new landmarks,
    /// at the true pose and landmarks, and `Q` at the true measurement.
    Truth {
        pose: Vector3<Real>,
        landmark: &'a dyn Fn(u64) -> Option<Vector2<Real>>,
    },
    /// At the given pose and at each re-observed landmark's recorded estimate (the FEJ-EKF: the propagated pose
    /// and the first estimates). New landmarks, `Gr`, `Gz` and `Q` stay at the estimate.
    Points {
        pose: Vector3<Real>,
        landmark: &'a dyn Fn(u64) -> Option<Vector2<Real>>,
    },
    /// The OC-EKF: `H` at the estimate, projected so that `H N = 0` for the unobservable directions `N` built
    /// at the given pose and each landmark's recorded point (`crate::oc`). New landmarks use their estimate as
    /// the point; `Gr`, `Gz` and `Q` stay at the estimate.
    Projected {
        pose: Vector3<Real>,
        landmark: &'a dyn Fn(u64) -> Option<Vector2<Real>>,
    },
}

/// A pose and one landmark position.
type PointPair = (Vector3<Real>, Vector2<Real>);

impl Linearisation<'_> {
    /// Where the truth says to evaluate the Jacobians of landmark `id`: `None` unless linearising at the truth
    /// (an error when the truth of that landmark was not supplied).
    fn truth(&self, id: u64, step: u64) -> Result<Option<PointPair>, FilterError> {
        match *self {
            Self::Estimate | Self::Points { .. } | Self::Projected { .. } => Ok(None),
            Self::Truth { pose, landmark } => {
                let m = landmark(id).ok_or(FilterError::MissingTruth { step, landmark: id })?;
                Ok(Some((pose, m)))
            }
        }
    }

    /// The recorded linearisation point of a re-observed landmark, when linearising at given points.
    fn points(&self, id: u64, step: u64) -> Result<Option<PointPair>, FilterError> {
        match *self {
            Self::Estimate | Self::Truth { .. } | Self::Projected { .. } => Ok(None),
            Self::Points { pose, landmark } => {
                let m = landmark(id)
                    .ok_or(FilterError::MissingLinearisationPoint { step, landmark: id })?;
                Ok(Some((pose, m)))
            }
        }
    }
}

/// Where the motion Jacobians of a prediction are evaluated.
#[derive(Clone, Copy, Debug)]
pub(crate) enum MotionLinearisation {
    /// `G` and `V` at the estimate.
    Estimate,
    /// `G` and `V` at the given (true) pose.
    At(Vector3<Real>),
    /// FEJ: `G = [1 0 -dy; 0 1 dx; 0 0 1]` with `(dx, dy) = p_{k+1|k} - p_{k|k-1}`, the new propagated position
    /// minus the given previous PROPAGATED position (not the corrected one); `V` at the estimate.
    DisplacementFrom(Vector2<Real>),
}

/// An observation that takes part in this update.
#[derive(Clone, Copy, Debug)]
struct Used {
    /// Index into the update's observation slice.
    index: usize,
    id: u64,
    /// Landmark slot (new landmarks get the next free slots, in order of appearance).
    slot: usize,
    is_new: bool,
    noise: MeasurementNoise,
}

impl Used {
    fn column(&self) -> usize {
        3 + 2 * self.slot
    }
}

/// A landmark initialised with cross-covariance: its mean and its rows of the grown covariance, up to and
/// including its own 2x2 block.
type NewLandmark = (Vector2<Real>, Matrix2xX<Real>);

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
        let mean = DVector::from_column_slice(&[
            initial_pose.x,
            initial_pose.y,
            wrap_angle(initial_pose.z),
        ]);
        let cov =
            SymmetricLower::from_lower(DMatrix::from_column_slice(3, 3, initial_cov.as_slice()));
        let anonymous = match config.association {
            crate::Association::KnownIds => None,
            crate::Association::Anonymous(a) => Some(crate::anonymous::Anonymous::new(&a)?),
        };
        Ok(Self {
            config,
            mean,
            cov,
            ids: Vec::new(),
            slots: HashMap::new(),
            step: 0,
            anonymous,
            updates: 0,
            last_change: None,
        })
    }

    /// What the last committed update did to the covariance; `None` before the first one and after an update
    /// that also removed landmarks or associated without ids (the anonymous mode describes no change).
    pub fn last_change(&self) -> Option<CovarianceChange<'_>> {
        let c = self.last_change.as_ref()?;
        Some(CovarianceChange {
            update: c.update,
            dim_before: c.dim_before,
            dim: c.dim,
            prior_variance: c.prior_variance,
            downdate: &c.downdate,
        })
    }

    /// Prediction: `mu_r <- g(mu_r, u)`, `Sigma_rr <- G Sigma_rr G^T + V M V^T` (or `+ R`), `Sigma_rm <- G Sigma_rm`.
    /// O(N): only the robot rows and columns change.
    pub fn predict(&mut self, u: &Control) -> Result<(), FilterError> {
        self.predict_with(u, MotionLinearisation::Estimate)
    }

    /// FOR CONSISTENCY STUDIES ONLY (the "ideal EKF" reference): like [`Self::predict`], but `G` and `V` are
    /// evaluated at the supplied true pose instead of the estimate. A filter in use never calls this.
    pub fn predict_linearised_at(
        &mut self,
        u: &Control,
        true_pose: &Vector3<Real>,
    ) -> Result<(), FilterError> {
        self.predict_with(u, MotionLinearisation::At(*true_pose))
    }

    /// Correction with the observations of one time step. Re-observed landmarks correct the state (sequentially
    /// or stacked, per the configuration), then landmarks seen for the first time are added.
    ///
    /// With known ids, anonymous observations and repeats of an id within the step are rejected and reported.
    /// With [`crate::Association::Anonymous`] the ids are ignored: the filter associates the scan itself, then
    /// confirms and removes landmarks (module `anonymous`), and reports each decision in
    /// [`UpdateReport::association`]. On error the state is unchanged.
    pub fn update(&mut self, obs: &[Observation]) -> Result<UpdateReport, FilterError> {
        if let Some(mut anon) = self.anonymous.take() {
            let report = self.update_anonymous(&mut anon, obs);
            self.anonymous = Some(anon);
            // association and removal change the state beyond one correction
            self.last_change = None;
            return report;
        }
        self.update_with(obs, Linearisation::Estimate)
    }

    /// FOR CONSISTENCY STUDIES ONLY (the "ideal EKF" reference): like [`Self::update`], but the Jacobians `H`
    /// (and `Gr`, `Gz` of new landmarks) are evaluated at the true pose and the true landmark positions that
    /// `true_landmark(id)` returns; innovations still compare with the estimate. A filter in use never calls
    /// this.
    pub fn update_linearised_at(
        &mut self,
        obs: &[Observation],
        true_pose: &Vector3<Real>,
        true_landmark: impl Fn(u64) -> Option<Vector2<Real>>,
    ) -> Result<UpdateReport, FilterError> {
        self.update_with(
            obs,
            Linearisation::Truth {
                pose: *true_pose,
                landmark: &true_landmark,
            },
        )
    }

    /// Number of predictions so far (named in error messages).
    pub fn step(&self) -> u64 {
        self.step
    }

    pub fn config(&self) -> &FilterConfig {
        &self.config
    }

    pub fn pose(&self) -> Vector3<Real> {
        Vector3::new(self.mean[0], self.mean[1], self.mean[2])
    }

    pub fn pose_cov(&self) -> Matrix3<Real> {
        self.cov.diagonal_block::<3>(0)
    }

    /// Landmark ids in slot order (the order of the state).
    pub fn landmark_ids(&self) -> &[u64] {
        &self.ids
    }

    /// Mean and 2x2 covariance of a mapped landmark.
    pub fn landmark(&self, id: u64) -> Option<(Vector2<Real>, Matrix2<Real>)> {
        let col = 3 + 2 * self.slots.get(&id)?;
        Some((
            self.mean.fixed_rows::<2>(col).into_owned(),
            self.cov.diagonal_block::<2>(col),
        ))
    }

    /// Where a mapped landmark stands: confirmed with known ids, tentative or confirmed without (`None`: not
    /// mapped).
    pub fn landmark_status(&self, id: u64) -> Option<crate::LandmarkStatus> {
        let slot = *self.slots.get(&id)?;
        match &self.anonymous {
            None => Some(crate::LandmarkStatus::Confirmed),
            Some(anon) => anon.status(slot),
        }
    }

    pub fn mean(&self) -> &DVector<Real> {
        &self.mean
    }

    /// Sigma, whole. The filter keeps only its lower triangle, so the first call after a change builds it: a copy
    /// and a mirror, O(N^2). From the first call on, the filter holds a second matrix of Sigma's size for the
    /// rest of its life (each later build reuses it, so that none pays page faults again). What needs only
    /// blocks of Sigma reads them cheaper through [`Self::pose_cov`], [`Self::landmark`] and [`Self::cov_lower`].
    pub fn cov(&self) -> &DMatrix<Real> {
        self.cov.full()
    }

    /// Sigma's storage: the lower triangle (diagonal included) is Sigma's, above it the entries are unspecified.
    /// Free; for what reads only that triangle.
    pub fn cov_lower(&self) -> &DMatrix<Real> {
        self.cov.lower()
    }

    pub(crate) fn predict_with(
        &mut self,
        u: &Control,
        linearise_at: MotionLinearisation,
    ) -> Result<(), FilterError> {
        let step = self.step + 1;
        let (predicted, g, added) =
            robot_motion(&self.config, &self.pose(), u, linearise_at, step)?;
        let sigma_rr = self.pose_cov();
        let sigma_rr = symmetrised(&(g * sigma_rr * g.transpose() + added));
        if !(predicted
            .pose
            .iter()
            .chain(g.iter())
            .chain(sigma_rr.iter())
            .all(|x| x.is_finite()))
        {
            return Err(FilterError::NonFinite {
                step,
                what: "predicted pose or covariance",
                landmark: None,
            });
        }

        let n = self.mean.len();
        self.mean.fixed_rows_mut::<3>(0).copy_from(&predicted.pose);
        let cov = self.cov.lower_mut();
        cov.fixed_view_mut::<3, 3>(0, 0).copy_from(&sigma_rr);
        // Sigma_mr <- Sigma_mr G^T, in the three robot columns below the robot block: the lower triangle's part of
        // the robot rows and columns, contiguous.
        let robot = &mut cov.as_mut_slice()[..3 * n];
        for j in 3..n {
            let column = g * Vector3::new(robot[j], robot[n + j], robot[2 * n + j]);
            for (c, value) in column.iter().enumerate() {
                robot[c * n + j] = *value;
            }
        }
        self.step = step;
        Ok(())
    }

    pub(crate) fn update_with(
        &mut self,
        obs: &[Observation],
        lin: Linearisation<'_>,
    ) -> Result<UpdateReport, FilterError> {
        self.update_with_options(obs, lin, 1.0, None)
    }

    /// The iterated update of the IEKF (`crate::IekfSlam`): each correction is Gauss–Newton iterated.
    pub(crate) fn update_iterated(
        &mut self,
        obs: &[Observation],
        rule: IterationRule,
    ) -> Result<UpdateReport, FilterError> {
        self.update_with_options(obs, Linearisation::Estimate, 1.0, Some(rule))
    }

    #[cfg(test)]
    fn update_with_gain_scale(
        &mut self,
        obs: &[Observation],
        lin: Linearisation<'_>,
        gain_scale: Real,
    ) -> Result<UpdateReport, FilterError> {
        self.update_with_options(obs, lin, gain_scale, None)
    }

    /// The update with every gain multiplied by `gain_scale` (1 for the filter; other values only in tests, to
    /// tell the Joseph form from the standard one, which agree for the optimal gain), iterated when `iterated`
    /// says so.
    fn update_with_options(
        &mut self,
        obs: &[Observation],
        lin: Linearisation<'_>,
        gain_scale: Real,
        iterated: Option<IterationRule>,
    ) -> Result<UpdateReport, FilterError> {
        let step = self.step;
        let n = self.mean.len();
        let Associated {
            known_id: associated,
            reobserved,
            new,
        } = self.associate(obs)?;

        // Re-observations correct first; in Prior mode new landmarks join that correction.
        let (corrected, prior_variance) = match self.config.landmark_init {
            LandmarkInit::CrossCovariance => (reobserved.clone(), None),
            LandmarkInit::Prior { variance } => {
                let mut all: Vec<Used> = reobserved.iter().chain(&new).copied().collect();
                all.sort_by_key(|u| u.index);
                (all, Some(variance))
            }
        };
        let dim = n + if prior_variance.is_some() {
            2 * new.len()
        } else {
            0
        };
        let prior = PriorCov::new(
            &self.cov,
            dim,
            prior_variance.unwrap_or(0.0),
            corrected.iter().map(Used::column),
        );
        let mut mean = self.mean.clone().resize_vertically(dim, 0.0);
        let mut correction = LowRank::new(dim, self.config.covariance_update);
        let mut innovations: Vec<Option<Innovation>> = vec![None; obs.len()];
        let ctx = CorrectionContext {
            obs,
            lin,
            step,
            gain_scale,
        };
        let stacked_nis = match (self.config.update_mode, iterated) {
            (UpdateMode::Sequential, Some(rule)) => {
                let mut total = 0.0;
                for u in &corrected {
                    if u.is_new {
                        ctx.place_new(&mut mean, u)?;
                    }
                    let one = std::slice::from_ref(u);
                    let nis = ctx.iterated(
                        &prior,
                        &mut correction,
                        &mut mean,
                        one,
                        &mut innovations,
                        rule,
                    )?;
                    total += nis.unwrap_or(0.0);
                }
                Some(total)
            }
            (UpdateMode::Batch, Some(rule)) => {
                for u in corrected.iter().filter(|u| u.is_new) {
                    ctx.place_new(&mut mean, u)?;
                }
                ctx.iterated(
                    &prior,
                    &mut correction,
                    &mut mean,
                    &corrected,
                    &mut innovations,
                    rule,
                )?
            }
            (UpdateMode::Sequential, None) => ctx.sequential(
                &prior,
                &mut correction,
                &mut mean,
                &corrected,
                &mut innovations,
            )?,
            (UpdateMode::Batch, None) => ctx.batch(
                &prior,
                &mut correction,
                &mut mean,
                &corrected,
                &mut innovations,
            )?,
        };
        if !(correction.is_finite() && mean.iter().all(|v| v.is_finite())) {
            return Err(FilterError::NonFinite {
                step,
                what: "corrected state",
                landmark: None,
            });
        }
        let initialised = match prior_variance {
            None if !new.is_empty() => ctx.initialise(&prior, &correction, &mean, &new)?,
            _ => Vec::new(),
        };

        // Commit: nothing below can fail.
        let cov = self.cov.lower_mut();
        if let Some(variance) = prior_variance {
            cov.resize_mut(dim, dim, 0.0);
            for i in n..dim {
                cov[(i, i)] = variance;
            }
        }
        correction.apply(cov);
        self.updates += 1;
        self.last_change = Some(LastChange {
            update: self.updates,
            dim_before: n,
            dim,
            prior_variance,
            downdate: correction.into_downdate(),
        });
        self.mean = mean;
        self.append_initialised(&initialised);
        for u in &new {
            self.slots.insert(u.id, self.ids.len());
            self.ids.push(u.id);
        }

        Ok(known_id::report(
            obs,
            associated,
            &innovations,
            &self.slots,
            stacked_nis,
        ))
    }

    /// Association by known id ([`known_id::associate`]); new landmarks get the next free slots in order of
    /// appearance.
    fn associate(&self, obs: &[Observation]) -> Result<Associated, FilterError> {
        let associated = known_id::associate(obs, &self.slots, self.step)?;
        let used = |u: &known_id::Used, slot| Used {
            index: u.index,
            id: u.id,
            slot,
            is_new: u.is_new,
            noise: u.noise,
        };
        Ok(Associated {
            reobserved: (associated.reobserved.iter())
                .map(|u| used(u, self.slots[&u.id]))
                .collect(),
            new: (associated.new.iter().enumerate())
                .map(|(i, u)| used(u, self.ids.len() + i))
                .collect(),
            known_id: associated,
        })
    }

    /// Grows the state by landmarks initialised with cross-covariance (their rows, all of their part of the lower
    /// triangle).
    fn append_initialised(&mut self, initialised: &[NewLandmark]) {
        if initialised.is_empty() {
            return;
        }
        let n = self.mean.len();
        let grown = n + 2 * initialised.len();
        let cov = self.cov.lower_mut();
        cov.resize_mut(grown, grown, 0.0);
        self.mean =
            std::mem::replace(&mut self.mean, DVector::zeros(0)).resize_vertically(grown, 0.0);
        for (a, (landmark, rows)) in initialised.iter().enumerate() {
            let col = n + 2 * a;
            self.mean.fixed_rows_mut::<2>(col).copy_from(landmark);
            // the landmark's rows, in the lower triangle up to its own 2x2 block
            cov.view_mut((col, 0), (2, rows.ncols())).copy_from(rows);
        }
    }
}

/// The result of association, with this filter's slots and columns.
struct Associated {
    /// The outcomes and the observations that take part, for the report.
    known_id: known_id::Associated,
    reobserved: Vec<Used>,
    new: Vec<Used>,
}

/// What the correction routines share.
struct CorrectionContext<'a> {
    obs: &'a [Observation],
    lin: Linearisation<'a>,
    step: u64,
    /// 1 except in tests (see `update_with_gain_scale`).
    gain_scale: Real,
}

impl CorrectionContext<'_> {
    /// Predicted measurement at the estimate, innovation, the Jacobian block at the linearisation point, and
    /// `Q` evaluated where [`MeasurementNoise`] says: at the predicted measurement `h(mean)` for a re-observation,
    /// at the measured `z` for a landmark new in Prior mode (its mean was just placed on `z`, so it has zero
    /// innovation by definition), at the true measurement when linearising at the truth.
    fn linearise(
        &self,
        mean: &DVector<Real>,
        u: &Used,
    ) -> Result<(Vector2<Real>, HBlock, Matrix2<Real>), FilterError> {
        let z = &self.obs[u.index].z;
        let col = u.column();
        let pose = mean.fixed_rows::<3>(0).into_owned();
        let landmark = mean.fixed_rows::<2>(col).into_owned();
        let predicted = models::predict_measurement(z, &pose, &landmark);
        let own_q = || {
            if u.is_new {
                u.noise.cov_at(&z.vector())
            } else {
                u.noise.cov_at(&predicted.z)
            }
        };
        let (at, q) = match self.lin.truth(u.id, self.step)? {
            Some((true_pose, truth)) => {
                let at = models::predict_measurement(z, &true_pose, &truth);
                (at, u.noise.cov_at(&at.z))
            }
            None if u.is_new => (predicted, own_q()),
            None => match self.lin.points(u.id, self.step)? {
                Some((at_pose, at_landmark)) => (
                    models::predict_measurement(z, &at_pose, &at_landmark),
                    own_q(),
                ),
                None => (predicted, own_q()),
            },
        };
        let at = match self.lin {
            Linearisation::Projected {
                pose: n_pose,
                landmark: n_landmark,
            } => {
                let n_m = if u.is_new {
                    landmark
                } else {
                    n_landmark(u.id).ok_or(FilterError::MissingLinearisationPoint {
                        step: self.step,
                        landmark: u.id,
                    })?
                };
                let (dz_dpose, dz_dlandmark) =
                    crate::oc::projected(&at.dz_dpose, &at.dz_dlandmark, &n_pose.xy(), &n_m);
                models::MeasurementPrediction {
                    dz_dpose,
                    dz_dlandmark,
                    ..at
                }
            }
            _ => at,
        };
        let innovation = if u.is_new {
            Vector2::zeros()
        } else {
            models::innovation(z, &predicted.z)
        };
        let finite = predicted
            .z
            .iter()
            .chain(at.dz_dpose.iter())
            .chain(at.dz_dlandmark.iter())
            .chain(q.iter())
            .all(|v| v.is_finite());
        if !finite {
            return Err(FilterError::NonFinite {
                step: self.step,
                what: "measurement Jacobian",
                landmark: Some(u.id),
            });
        }
        Ok((
            innovation,
            HBlock {
                dz_dpose: at.dz_dpose,
                dz_dlandmark: at.dz_dlandmark,
                col,
            },
            q,
        ))
    }

    /// Places a landmark that is new in Prior mode on its measurement, seen from the current estimate.
    fn place_new(&self, mean: &mut DVector<Real>, u: &Used) -> Result<(), FilterError> {
        let pose = mean.fixed_rows::<3>(0).into_owned();
        let landmark = models::landmark_from_measurement(&self.obs[u.index].z, &pose).landmark;
        if !landmark.iter().all(|v| v.is_finite()) {
            return Err(FilterError::NonFinite {
                step: self.step,
                what: "new landmark",
                landmark: Some(u.id),
            });
        }
        mean.fixed_rows_mut::<2>(u.column()).copy_from(&landmark);
        Ok(())
    }

    /// One observation after the other, each linearised at the state the previous ones left. Returns the sum of
    /// the re-observations' NIS.
    fn sequential(
        &self,
        prior: &PriorCov<'_>,
        correction: &mut LowRank,
        mean: &mut DVector<Real>,
        used: &[Used],
        innovations: &mut [Option<Innovation>],
    ) -> Result<Option<Real>, FilterError> {
        let mut total = 0.0;
        for u in used {
            if u.is_new {
                self.place_new(mean, u)?;
            }
            let (nu, block, q) = self.linearise(mean, u)?;
            let b = correction.sigma_ht(prior, &[block]); // B = Sigma H^T
            let s = symmetrised(&(h_times(&[block], &b).fixed_view::<2, 2>(0, 0) + q)); // S = H B + Q
            let chol = Cholesky::new(s).ok_or(FilterError::NotPositiveDefinite {
                step: self.step,
                landmark: Some(u.id),
            })?;
            let k = chol.solve(&b.transpose()).transpose() * self.gain_scale; // K = B S^-1
            *mean += &k * nu;
            mean[2] = wrap_angle(mean[2]);
            let nis = nu.dot(&chol.solve(&nu)); // nu^T S^-1 nu
            let dyn2 = |m: Matrix2<Real>| DMatrix::from_column_slice(2, 2, m.as_slice());
            correction.push(&k, &b, &dyn2(chol.l()));
            if !u.is_new {
                total += nis;
            }
            innovations[u.index] = Some((nu, s, nis));
        }
        Ok(Some(total))
    }

    /// The iterated (Gauss–Newton) correction of the observations `used`, stacked, from the state `x0 = mean`
    /// with covariance `P` (Bell & Cathey 1993): with `H_i`, `h(x_i)` at the iterate `x_i`,
    ///
    /// ```text
    /// x_{i+1} = x0 + K_i (z - h(x_i) - H_i (x0 - x_i)),   K_i = P H_i^T (H_i P H_i^T + Q)^-1
    /// ```
    ///
    /// the Gauss–Newton step on `|x - x0|^2_{P^-1} + |z - h(x)|^2_{Q^-1}` (bearings and heading wrapped). `Q`
    /// is evaluated once, at the prediction from `x0` (the rule of [`MeasurementNoise`]). Stop rule: when
    /// `max |x_{i+1} - x_i| <= rule.tolerance * max(1, max |x_{i+1}|)`, or after `rule.max_iterations`
    /// iterations (the last iterate is then used). The covariance is `P - K S K^T` (or Joseph) with `K`, `H` of
    /// the last iteration. The innovation, `S` and NIS reported are those at `x0` (the first iteration is the
    /// EKF's update), so the NIS keeps its meaning.
    fn iterated(
        &self,
        prior: &PriorCov<'_>,
        correction: &mut LowRank,
        mean: &mut DVector<Real>,
        used: &[Used],
        innovations: &mut [Option<Innovation>],
        rule: IterationRule,
    ) -> Result<Option<Real>, FilterError> {
        if used.is_empty() {
            return Ok(None);
        }
        let x0 = mean.clone();
        let mut x = x0.clone();
        let mut qs = Vec::with_capacity(used.len());
        let mut stacked_nis = None;
        for iteration in 0.. {
            let mut blocks = Vec::with_capacity(used.len());
            let mut nu = DVector::zeros(2 * used.len());
            for (i, u) in used.iter().enumerate() {
                let (nu_i, block, q) = self.linearise(&x, u)?;
                let nu_i = if iteration == 0 {
                    qs.push(q);
                    nu_i
                } else {
                    // after the first iteration a new landmark's innovation is no longer zero by construction
                    let pose = x.fixed_rows::<3>(0).into_owned();
                    let m = x.fixed_rows::<2>(u.column()).into_owned();
                    let z = &self.obs[u.index].z;
                    models::innovation(z, &models::predict_measurement(z, &pose, &m).z)
                };
                nu.fixed_rows_mut::<2>(2 * i).copy_from(&nu_i);
                blocks.push(block);
            }
            let (b, s, chol) = self.stacked_terms(prior, correction, &blocks, &qs, used)?; // at x_i
            if iteration == 0 {
                stacked_nis = record_innovations(&s, &nu, used, innovations);
            }
            let mut dx = &x0 - &x; // x0 - x_i
            dx[2] = wrap_angle(dx[2]);
            let dx = DMatrix::from_column_slice(dx.len(), 1, dx.as_slice());
            let residual = &nu - h_times(&blocks, &dx).column(0); // z - h(x_i) - H_i (x0 - x_i)
            let k = chol.solve(&b.transpose()).transpose(); // K_i = B S^-1
            let mut next = &x0 + &k * residual;
            next[2] = wrap_angle(next[2]);
            let mut change = &next - &x;
            change[2] = wrap_angle(change[2]);
            if !(next.iter().all(|v| v.is_finite())) {
                return Err(FilterError::NonFinite {
                    step: self.step,
                    what: "iterated update",
                    landmark: used.first().map(|u| u.id),
                });
            }
            x = next;
            let converged = change.amax() <= rule.tolerance * x.amax().max(1.0);
            if converged || iteration + 1 >= rule.max_iterations {
                correction.push(&k, &b, &chol.l());
                break;
            }
        }
        *mean = x;
        Ok(stacked_nis)
    }

    /// All observations stacked, linearised at the predicted state. Returns the stacked NIS of the
    /// re-observations.
    fn batch(
        &self,
        prior: &PriorCov<'_>,
        correction: &mut LowRank,
        mean: &mut DVector<Real>,
        used: &[Used],
        innovations: &mut [Option<Innovation>],
    ) -> Result<Option<Real>, FilterError> {
        if used.is_empty() {
            return Ok(None);
        }
        for u in used.iter().filter(|u| u.is_new) {
            self.place_new(mean, u)?;
        }
        let r = 2 * used.len();
        let mut blocks = Vec::with_capacity(used.len());
        let mut qs = Vec::with_capacity(used.len());
        let mut nu = DVector::zeros(r);
        for (i, u) in used.iter().enumerate() {
            let (nu_i, block, q) = self.linearise(mean, u)?;
            nu.fixed_rows_mut::<2>(2 * i).copy_from(&nu_i);
            blocks.push(block);
            qs.push(q);
        }
        let (b, s, chol) = self.stacked_terms(prior, correction, &blocks, &qs, used)?;
        let mut k = gain(&b, &chol.l()); // K = B S^-1
        k *= self.gain_scale;
        *mean += &k * &nu;
        mean[2] = wrap_angle(mean[2]);
        correction.push(&k, &b, &chol.l());

        Ok(record_innovations(&s, &nu, used, innovations))
    }

    /// `B = Sigma H^T`, `S = H B + Q` (symmetrised) and the Cholesky factor of `S` for the stacked observations
    /// `used` (`H` from `blocks`, `Q` from `qs`); `S` not positive definite is an error naming the first
    /// observation at fault.
    fn stacked_terms(
        &self,
        prior: &PriorCov<'_>,
        correction: &LowRank,
        blocks: &[HBlock],
        qs: &[Matrix2<Real>],
        used: &[Used],
    ) -> Result<StackedTerms, FilterError> {
        let b = correction.sigma_ht(prior, blocks);
        let mut s = h_times(blocks, &b);
        for (i, q) in qs.iter().enumerate() {
            let mut block = s.fixed_view_mut::<2, 2>(2 * i, 2 * i);
            block += q;
        }
        let s = s.symmetric_part();
        let Some(chol) = Cholesky::new(s.clone()) else {
            return Err(FilterError::NotPositiveDefinite {
                step: self.step,
                landmark: first_not_positive_definite(&s, used),
            });
        };
        Ok((b, s, chol))
    }

    /// Landmarks seen for the first time, from the corrected state: `m = g(pose, z)`,
    /// `Sigma_mm = Gr Sigma_rr Gr^T + Gz Q Gz^T`, `Sigma_mx = Gr Sigma_rx` (including the landmarks added before
    /// it in this step). `Q` is evaluated at the measured `z` (at the true measurement when linearising at the
    /// truth). Returns each landmark's mean and its rows of the grown covariance, up to and including
    /// its own block.
    fn initialise(
        &self,
        prior: &PriorCov<'_>,
        correction: &LowRank,
        mean: &DVector<Real>,
        new: &[Used],
    ) -> Result<Vec<NewLandmark>, FilterError> {
        let pose = mean.fixed_rows::<3>(0).into_owned();
        let mut robot_rows = correction.top_rows(prior, 3); // Sigma_r,x of the corrected state
        let sigma_rr = symmetrised(&robot_rows.fixed_view::<3, 3>(0, 0).into_owned());
        let mut out = Vec::with_capacity(new.len());
        for u in new {
            let z = &self.obs[u.index].z;
            let placed = models::landmark_from_measurement(z, &pose);
            let (at, q) = match self.lin.truth(u.id, self.step)? {
                None => (placed, u.noise.cov_at(&z.vector())),
                Some((true_pose, truth)) => {
                    let true_z =
                        z.with_vector(&models::predict_measurement(z, &true_pose, &truth).z);
                    (
                        models::landmark_from_measurement(&true_z, &true_pose),
                        u.noise.cov_at(&true_z.vector()),
                    )
                }
            };
            let (gr, gz) = (at.dm_dpose, at.dm_dz);
            let width = robot_rows.ncols();
            robot_rows = robot_rows.resize_horizontally(width + 2, 0.0);
            robot_rows
                .fixed_view_mut::<3, 2>(0, width)
                .copy_from(&(sigma_rr * gr.transpose()));
            let mut rows = gr * &robot_rows; // Sigma_m,x = Gr Sigma_r,x
            let own = symmetrised(&(rows.fixed_view::<2, 2>(0, width) + gz * q * gz.transpose()));
            rows.fixed_view_mut::<2, 2>(0, width).copy_from(&own);
            if !(placed
                .landmark
                .iter()
                .chain(rows.iter())
                .all(|v| v.is_finite()))
            {
                return Err(FilterError::NonFinite {
                    step: self.step,
                    what: "new landmark",
                    landmark: Some(u.id),
                });
            }
            out.push((placed.landmark, rows));
        }
        Ok(out)
    }
}

/// The robot part of a prediction, shared by the filter variants: the predicted pose `g(pose, u)`, the motion
/// Jacobian `G` at the requested point and the added noise `V M V^T` (or `R`). Validates the control.
pub(crate) fn robot_motion(
    config: &FilterConfig,
    pose: &Vector3<Real>,
    u: &Control,
    linearise_at: MotionLinearisation,
    step: u64,
) -> Result<(MotionPrediction, Matrix3<Real>, Matrix3<Real>), FilterError> {
    let motion = |at: &Vector3<Real>| -> Result<MotionPrediction, FilterError> {
        match *u {
            Control::Velocity { v, omega, dt } => {
                if !(v.is_finite() && omega.is_finite() && dt.is_finite()) {
                    return Err(FilterError::NonFinite {
                        step,
                        what: "velocity control",
                        landmark: None,
                    });
                }
                if dt < 0.0 {
                    return Err(FilterError::NegativeTimeStep { step, dt });
                }
                Ok(models::velocity_motion(at, v, omega, 0.0, dt))
            }
            Control::Odometry { rot1, trans, rot2 } => {
                if !(rot1.is_finite() && trans.is_finite() && rot2.is_finite()) {
                    return Err(FilterError::NonFinite {
                        step,
                        what: "odometry control",
                        landmark: None,
                    });
                }
                Ok(models::odometry_motion(at, rot1, trans, rot2))
            }
        }
    };
    let predicted = motion(pose)?;
    let (g, v) = match linearise_at {
        MotionLinearisation::Estimate => (predicted.dg_dpose, predicted.dg_du),
        MotionLinearisation::At(true_pose) => {
            let at = motion(&true_pose)?;
            (at.dg_dpose, at.dg_du)
        }
        MotionLinearisation::DisplacementFrom(previous) => {
            let d = predicted.pose.xy() - previous;
            let g = Matrix3::new(1.0, 0.0, -d.y, 0.0, 1.0, d.x, 0.0, 0.0, 1.0);
            (g, predicted.dg_du)
        }
    };
    let added = match (config.motion_noise, *u) {
        (MotionNoise::Additive(r), _) => r,
        (
            MotionNoise::VelocityAlpha(alpha),
            Control::Velocity {
                v: speed, omega, ..
            },
        ) => v * models::velocity_noise(&alpha, speed, omega) * v.transpose(),
        (MotionNoise::OdometryAlpha(alpha), Control::Odometry { rot1, trans, rot2 }) => {
            v * models::odometry_noise(&alpha, rot1, trans, rot2) * v.transpose()
        }
        (MotionNoise::VelocityAlpha(_), Control::Odometry { .. }) => {
            return Err(FilterError::NoiseDoesNotFitControl {
                step,
                control: "odometry",
                noise: "VelocityAlpha",
            });
        }
        (MotionNoise::OdometryAlpha(_), Control::Velocity { .. }) => {
            return Err(FilterError::NoiseDoesNotFitControl {
                step,
                control: "velocity",
                noise: "OdometryAlpha",
            });
        }
    };
    Ok((predicted, g, added))
}

/// Each observation's innovation, `S` block and NIS from a stacked correction, and the stacked NIS of the
/// re-observations (the marginal block of `S` on their rows).
fn record_innovations(
    s: &DMatrix<Real>,
    nu: &DVector<Real>,
    used: &[Used],
    innovations: &mut [Option<Innovation>],
) -> Option<Real> {
    for (i, u) in used.iter().enumerate() {
        let s_i = s.fixed_view::<2, 2>(2 * i, 2 * i).into_owned();
        let nu_i = nu.fixed_rows::<2>(2 * i).into_owned();
        let nis = Cholesky::new(s_i).map_or(Real::NAN, |c| nu_i.dot(&c.solve(&nu_i)));
        innovations[u.index] = Some((nu_i, s_i, nis));
    }
    known_id::reobserved_nis(s, nu, used.iter().map(|u| u.is_new))
}

/// `B = Sigma H^T`, `S` and the Cholesky factor of `S` of a stacked correction.
type StackedTerms = (DMatrix<Real>, DMatrix<Real>, Cholesky<Real, Dyn>);

/// The stop rule of the iterated update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct IterationRule {
    pub tolerance: Real,
    pub max_iterations: usize,
}

/// The observation whose leading principal block of `S` first fails to be positive definite.
fn first_not_positive_definite(s: &DMatrix<Real>, used: &[Used]) -> Option<u64> {
    used.iter()
        .enumerate()
        .find(|(i, _)| Cholesky::new(s.view((0, 0), (2 * i + 2, 2 * i + 2)).into_owned()).is_none())
        .map(|(_, u)| u.id)
}

pub(crate) fn symmetrised<const D: usize>(m: &SMatrix<Real, D, D>) -> SMatrix<Real, D, D> {
    (m + m.transpose()) * 0.5
}

/// `m` symmetrised when it is finite, symmetric (to rounding) and positive semi-definite.
pub(crate) fn checked_covariance<const D: usize>(
    m: &SMatrix<Real, D, D>,
) -> Option<SMatrix<Real, D, D>> {
    if !m.iter().all(|v| v.is_finite()) {
        return None;
    }
    let scale = m.amax();
    if (m - m.transpose()).amax() > 1e-9 * scale {
        return None;
    }
    let sym = symmetrised(m);
    let eigenvalues = DMatrix::from_column_slice(D, D, sym.as_slice()).symmetric_eigenvalues();
    (eigenvalues.min() >= -1e-12 * scale).then_some(sym)
}

/// The observation's noise model, when its measurement is finite and the model valid and fitting the kind of
/// measurement.
pub(crate) fn validated_noise(
    o: &Observation,
    id: u64,
    step: u64,
) -> Result<MeasurementNoise, FilterError> {
    if !o.z.vector().iter().all(|v| v.is_finite()) {
        return Err(FilterError::NonFinite {
            step,
            what: "measurement",
            landmark: Some(id),
        });
    }
    let invalid = |what| FilterError::InvalidCovariance {
        step,
        what,
        landmark: Some(id),
    };
    match o.noise {
        MeasurementNoise::Fixed(q) => checked_covariance(&q)
            .map(MeasurementNoise::Fixed)
            .ok_or(invalid("observation noise Q")),
        MeasurementNoise::RangeBearing {
            sigma_range,
            sigma_range_per_m,
            sigma_bearing,
        } => {
            if !matches!(o.z, Measurement::RangeBearing { .. }) {
                return Err(FilterError::NoiseDoesNotFitMeasurement { step, landmark: id });
            }
            let ok = [sigma_range, sigma_range_per_m, sigma_bearing]
                .iter()
                .all(|v| v.is_finite() && *v >= 0.0);
            if ok {
                Ok(o.noise)
            } else {
                Err(invalid("range-bearing noise sigmas"))
            }
        }
    }
}

fn validate_config(config: &FilterConfig) -> Result<(), FilterError> {
    let bad_alpha = |a: &[Real]| a.iter().any(|v| !(v.is_finite() && *v >= 0.0));
    let what = match config.motion_noise {
        MotionNoise::VelocityAlpha(a) if bad_alpha(&a) => Some("velocity noise alphas"),
        MotionNoise::OdometryAlpha(a) if bad_alpha(&a) => Some("odometry noise alphas"),
        MotionNoise::Additive(r) if checked_covariance(&r).is_none() => {
            Some("additive motion noise R")
        }
        _ => None,
    };
    if let LandmarkInit::Prior { variance } = config.landmark_init
        && !(variance.is_finite() && variance > 0.0)
    {
        return Err(FilterError::InvalidCovariance {
            step: 0,
            what: "landmark prior variance",
            landmark: None,
        });
    }
    match what {
        Some(what) => Err(FilterError::InvalidCovariance {
            step: 0,
            what,
            landmark: None,
        }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{CovarianceUpdate, LandmarkInit};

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
    /// covariance forms, with landmarks initialised with cross-covariance or a prior, with iterated (IEKF)
    /// updates, and with association without ids, where a landmark that vanishes is deleted; through
    /// predictions, new landmarks and re-observations.
    #[test]
    fn nothing_reads_above_the_diagonal() {
        let spoil = |f: &mut EkfSlam| {
            let m = f.cov.lower_mut();
            for j in 1..m.ncols() {
                for i in 0..j {
                    m[(i, j)] = Real::NAN;
                }
            }
        };
        let bits = |m: &[Real]| m.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let noise = MeasurementNoise::Fixed(Matrix2::new(0.02, 0.0, 0.0, 0.001));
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
        // (mode, form, initialisation, association, iterated)
        let mut cases = Vec::new();
        for mode in [UpdateMode::Sequential, UpdateMode::Batch] {
            for form in [CovarianceUpdate::Standard, CovarianceUpdate::Joseph] {
                for init in [
                    LandmarkInit::CrossCovariance,
                    LandmarkInit::Prior { variance: 50.0 },
                ] {
                    cases.push((mode, form, init, crate::Association::KnownIds, false));
                }
            }
        }
        cases.push((
            UpdateMode::Sequential,
            CovarianceUpdate::Joseph,
            LandmarkInit::CrossCovariance,
            anonymous,
            false,
        ));
        for mode in [UpdateMode::Sequential, UpdateMode::Batch] {
            let (form, init) = (CovarianceUpdate::Joseph, LandmarkInit::CrossCovariance);
            cases.push((mode, form, init, crate::Association::KnownIds, true));
        }
        let rule = IterationRule {
            tolerance: 1e-9,
            max_iterations: 5,
        };
        for (mode, form, init, association, iterated) in cases {
            let without_ids = association != crate::Association::KnownIds;
            let mut config = FilterConfig::new(MotionNoise::VelocityAlpha([
                0.01, 0.002, 0.002, 0.01, 0.001, 0.001,
            ]));
            (
                config.update_mode,
                config.covariance_update,
                config.landmark_init,
            ) = (mode, form, init);
            config.association = association;
            let p0 = Matrix3::from_diagonal(&Vector3::new(0.01, 0.02, 0.005));
            let mut clean = EkfSlam::new(Vector3::new(0.1, -0.2, 0.3), p0, config).unwrap();
            let mut spoiled = clean.clone();
            spoil(&mut spoiled);
            // eight landmarks on a ring, seen from a robot turning inside it, a few more each step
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
                // without ids, landmark 1 vanishes from the world (still in view) after step 5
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
                if iterated {
                    clean.update_iterated(&obs, rule).unwrap();
                    spoiled.update_iterated(&obs, rule).unwrap();
                } else {
                    clean.update(&obs).unwrap();
                    spoiled.update(&obs).unwrap();
                }
                deleted |= clean.landmark_ids().len() < mapped;
                let what = format!("{mode:?} {form:?} {init:?} iterated {iterated} step {step}");
                assert_eq!(
                    bits(spoiled.cov().as_slice()),
                    bits(clean.cov().as_slice()),
                    "{what}"
                );
                assert!(clean.cov().iter().all(|x| x.is_finite()), "{what}");
                spoil(&mut spoiled);
                assert_eq!(
                    bits(spoiled.mean.as_slice()),
                    bits(clean.mean.as_slice()),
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
                f.update_with_gain_scale(&obs, Linearisation::Estimate, scale)
                    .unwrap();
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
            let slot = before.slots[&o.id.unwrap()];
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

    #[test]
    fn measurement_kinds_round_trip_through_vectors() {
        let z = Measurement::RangeBearing {
            range: 2.0,
            bearing: 0.5,
        };
        assert_eq!(z.with_vector(&z.vector()), z);
        let z = Measurement::Cartesian { x: -1.0, y: 3.0 };
        assert_eq!(z.with_vector(&z.vector()), z);
    }
}
