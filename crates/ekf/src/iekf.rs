//! The iterated EKF (Bell & Cathey 1993; Bar-Shalom et al. 2001, sec. 10.5.2): the prediction is the EKF's; each
//! correction (each observation in sequential mode, the stacked scan in batch mode) is Gauss–Newton iterated on
//! the MAP cost of that correction, relinearising `h` at every iterate ([`Iterated`]). Landmark initialisation
//! is the EKF's. Stop when the largest change of a state component is at most [`IekfSlam::TOLERANCE`] relative
//! (to `max(1, |x|_inf)`), or after [`IekfSlam::MAX_ITERATIONS`].

use crate::correction::{LowRank, h_times};
use crate::corrector::{CorrectionContext, Corrector, Used, record_innovations};
use crate::kind::FilterKind;
use crate::known_id::Innovation;
use crate::linearisation::AtEstimate;
use crate::models;
use crate::slam_filter::{SlamFilter, delegate_state};
use crate::{
    Control, DMatrix, DVector, EkfSlam, FilterConfig, FilterError, Matrix3, Observation, Real,
    UpdateMode, UpdateReport, Vector3, wrap_angle,
};

/// EKF-SLAM with iterated corrections.
#[derive(Clone, Debug)]
pub struct IekfSlam {
    inner: EkfSlam,
}

impl IekfSlam {
    /// Relative size of the last Gauss–Newton step at which the iteration stops.
    pub const TOLERANCE: Real = 1e-10;
    /// The iteration stops after this many steps even if not converged.
    pub const MAX_ITERATIONS: usize = 30;

    pub fn new(
        initial_pose: Vector3<Real>,
        initial_cov: Matrix3<Real>,
        config: FilterConfig,
    ) -> Result<Self, FilterError> {
        Ok(Self {
            inner: EkfSlam::new(initial_pose, initial_cov, config)?,
        })
    }
}

impl SlamFilter for IekfSlam {
    fn name(&self) -> &'static str {
        FilterKind::Iekf.name()
    }
    fn predict(&mut self, u: &Control) -> Result<(), FilterError> {
        self.inner.predict(u)
    }
    fn update(&mut self, obs: &[Observation]) -> Result<UpdateReport, FilterError> {
        let iterated = Iterated(IterationRule {
            tolerance: Self::TOLERANCE,
            max_iterations: Self::MAX_ITERATIONS,
        });
        self.inner.update_with(obs, &AtEstimate, &iterated)
    }
    delegate_state!(inner);
}

/// The stop rule of the iterated update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct IterationRule {
    pub tolerance: Real,
    pub max_iterations: usize,
}

/// The IEKF's correction: each observation in turn (sequential) or the stacked scan (batch) iterated.
pub(crate) struct Iterated(pub IterationRule);

impl Corrector for Iterated {
    fn correct(
        &self,
        ctx: &CorrectionContext<'_>,
        correction: &mut LowRank,
        mean: &mut DVector<Real>,
        used: &[Used],
        innovations: &mut [Option<Innovation>],
    ) -> Result<Option<Real>, FilterError> {
        match ctx.mode {
            UpdateMode::Sequential => {
                let mut total = 0.0;
                for u in used {
                    if u.is_new {
                        ctx.place_new(mean, u)?;
                    }
                    let one = std::slice::from_ref(u);
                    let nis = iterated(ctx, correction, mean, one, innovations, self.0)?;
                    total += nis.unwrap_or(0.0);
                }
                Ok(Some(total))
            }
            UpdateMode::Batch => {
                for u in used.iter().filter(|u| u.is_new) {
                    ctx.place_new(mean, u)?;
                }
                iterated(ctx, correction, mean, used, innovations, self.0)
            }
        }
    }
}

/// The iterated (Gauss–Newton) correction of the observations `used`, stacked, from the state `x0 = mean`
/// with covariance `P` (Bell & Cathey 1993): with `H_i`, `h(x_i)` at the iterate `x_i`,
///
/// ```text
/// x_{i+1} = x0 + K_i (z - h(x_i) - H_i (x0 - x_i)),   K_i = P H_i^T (H_i P H_i^T + Q)^-1
/// ```
///
/// the Gauss–Newton step on `|x - x0|^2_{P^-1} + |z - h(x)|^2_{Q^-1}` (bearings and heading wrapped). `Q`
/// is evaluated once, at the prediction from `x0` (the rule of [`crate::MeasurementNoise`]). Stop rule: when
/// `max |x_{i+1} - x_i| <= rule.tolerance * max(1, max |x_{i+1}|)`, or after `rule.max_iterations`
/// iterations (the last iterate is then used). The covariance is `P - K S K^T` (or Joseph) with `K`, `H` of
/// the last iteration. The innovation, `S` and NIS reported are those at `x0` (the first iteration is the
/// EKF's update), so the NIS keeps its meaning.
fn iterated(
    ctx: &CorrectionContext<'_>,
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
            let (nu_i, block, q) = ctx.linearise(&x, u)?;
            let nu_i = if iteration == 0 {
                qs.push(q);
                nu_i
            } else {
                // after the first iteration a new landmark's innovation is no longer zero by construction
                let pose = x.fixed_rows::<3>(0).into_owned();
                let m = x.fixed_rows::<2>(u.column()).into_owned();
                let z = &ctx.obs[u.index].z;
                models::innovation(z, &models::predict_measurement(z, &pose, &m).z)
            };
            nu.fixed_rows_mut::<2>(2 * i).copy_from(&nu_i);
            blocks.push(block);
        }
        let (b, s, chol) = ctx.stacked_terms(correction, &blocks, &qs, used)?; // at x_i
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
                step: ctx.step,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::tests::{reads_only_the_lower_triangle, ring_config};
    use crate::{CovarianceUpdate, LandmarkInit};

    /// The iterated corrections read only the lower triangle of Sigma too (the check of `filter.rs`).
    #[test]
    fn iterated_updates_read_nothing_above_the_diagonal() {
        let iterated = Iterated(IterationRule {
            tolerance: 1e-9,
            max_iterations: 5,
        });
        for mode in [UpdateMode::Sequential, UpdateMode::Batch] {
            let config = ring_config(
                mode,
                CovarianceUpdate::Joseph,
                LandmarkInit::CrossCovariance,
            );
            reads_only_the_lower_triangle(config, &|f, obs| {
                f.update_with(obs, &AtEstimate, &iterated)
            });
        }
    }
}
