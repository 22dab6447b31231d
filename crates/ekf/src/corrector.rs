//! The correction of an update: each observation linearised where the variant says
//! ([`MeasurementLinearisation`]), then folded into the state by a [`Corrector`]: the EKF's one step per
//! observation or per stacked scan ([`OneStep`]), or the IEKF's iterations (`iekf.rs`). The O(N^2) algebra of
//! the terms is in `correction.rs`.

use nalgebra::{Cholesky, Dyn};

use crate::correction::{HBlock, LowRank, PriorCov, gain, h_times};
use crate::known_id::{self, Innovation};
use crate::linearisation::{Correcting, MeasurementLinearisation};
use crate::models;
use crate::symmetric::symmetrised;
use crate::{
    DMatrix, DVector, FilterError, Matrix2, MeasurementNoise, Observation, Real, UpdateMode,
    Vector2, wrap_angle,
};

/// An observation that takes part in this update.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Used {
    /// Index into the update's observation slice.
    pub index: usize,
    pub id: u64,
    /// Landmark slot (new landmarks get the next free slots, in order of appearance).
    pub slot: usize,
    pub is_new: bool,
    pub noise: MeasurementNoise,
}

impl Used {
    pub fn column(&self) -> usize {
        3 + 2 * self.slot
    }
}

/// How an update folds the observations it corrects with into the state.
pub(crate) trait Corrector {
    /// Corrects `mean` and `correction` (the covariance's low-rank change) with `used`, in the order given; the
    /// landmarks new in prior mode among them are placed on their measurement first. Records each observation's
    /// innovation, `S` and NIS in `innovations` and returns the NIS of the re-observations together (summed
    /// when sequential, stacked in batch mode; `None` for a batch of nothing).
    fn correct(
        &self,
        ctx: &CorrectionContext<'_>,
        correction: &mut LowRank,
        mean: &mut DVector<Real>,
        used: &[Used],
        innovations: &mut [Option<Innovation>],
    ) -> Result<Option<Real>, FilterError>;
}

/// The EKF's correction: one step for each observation in turn (sequential) or for all of them stacked (batch),
/// as the configuration says.
pub(crate) struct OneStep;

impl Corrector for OneStep {
    fn correct(
        &self,
        ctx: &CorrectionContext<'_>,
        correction: &mut LowRank,
        mean: &mut DVector<Real>,
        used: &[Used],
        innovations: &mut [Option<Innovation>],
    ) -> Result<Option<Real>, FilterError> {
        match ctx.mode {
            UpdateMode::Sequential => ctx.sequential(correction, mean, used, innovations),
            UpdateMode::Batch => ctx.batch(correction, mean, used, innovations),
        }
    }
}

/// What the correction routines of one update share.
pub(crate) struct CorrectionContext<'a> {
    pub obs: &'a [Observation],
    pub lin: &'a dyn MeasurementLinearisation,
    /// The covariance before the update.
    pub prior: &'a PriorCov<'a>,
    pub step: u64,
    pub mode: UpdateMode,
    /// 1 except in tests, which scale every gain to tell the Joseph form from the standard one (they agree for
    /// the optimal gain).
    pub gain_scale: Real,
}

/// `B = Sigma H^T`, `S` and the Cholesky factor of `S` of a stacked correction.
pub(crate) type StackedTerms = (DMatrix<Real>, DMatrix<Real>, Cholesky<Real, Dyn>);

impl CorrectionContext<'_> {
    /// Innovation at the estimate, and the Jacobian block and `Q` from the variant's linearisation (see
    /// [`Correcting::q`] for where the standard filter evaluates `Q`).
    pub fn linearise(
        &self,
        mean: &DVector<Real>,
        u: &Used,
    ) -> Result<(Vector2<Real>, HBlock, Matrix2<Real>), FilterError> {
        let z = &self.obs[u.index].z;
        let col = u.column();
        let pose = mean.fixed_rows::<3>(0).into_owned();
        let landmark = mean.fixed_rows::<2>(col).into_owned();
        let predicted = models::predict_measurement(z, &pose, &landmark);
        let (at, q) = self.lin.correction(&Correcting {
            z,
            noise: &u.noise,
            id: u.id,
            is_new: u.is_new,
            step: self.step,
            landmark,
            predicted,
        })?;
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
    pub fn place_new(&self, mean: &mut DVector<Real>, u: &Used) -> Result<(), FilterError> {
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
            let b = correction.sigma_ht(self.prior, &[block]); // B = Sigma H^T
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

    /// All observations stacked, linearised at the predicted state. Returns the stacked NIS of the
    /// re-observations.
    fn batch(
        &self,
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
        let (b, s, chol) = self.stacked_terms(correction, &blocks, &qs, used)?;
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
    pub fn stacked_terms(
        &self,
        correction: &LowRank,
        blocks: &[HBlock],
        qs: &[Matrix2<Real>],
        used: &[Used],
    ) -> Result<StackedTerms, FilterError> {
        let b = correction.sigma_ht(self.prior, blocks);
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
}

/// Each observation's innovation, `S` block and NIS from a stacked correction, and the stacked NIS of the
/// re-observations (the marginal block of `S` on their rows).
pub(crate) fn record_innovations(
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

/// The observation whose leading principal block of `S` first fails to be positive definite.
fn first_not_positive_definite(s: &DMatrix<Real>, used: &[Used]) -> Option<u64> {
    used.iter()
        .enumerate()
        .find(|(i, _)| Cholesky::new(s.view((0, 0), (2 * i + 2, 2 * i + 2)).into_owned()).is_none())
        .map(|(_, u)| u.id)
}
