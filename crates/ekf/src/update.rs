//! One update with known ids: association by id, the correction (the re-observations, and in prior mode the new
//! landmarks with them), the initialisation of the new landmarks, then the commit. Every step that can fail
//! runs before the commit, so an error leaves the state as it was.

use crate::correction::{LowRank, PriorCov, h_times};
use crate::corrector::{CorrectionContext, Corrector, Used};
use crate::initialise::initialise;
use crate::known_id::{self, Innovation};
use crate::linearisation::MeasurementLinearisation;
use crate::nees::chi2_quantile;
use crate::report::LastChange;
use crate::state::SlamState;
use crate::symmetric::symmetrised;
use crate::{
    FilterConfig, FilterError, InnovationGate, LandmarkInit, Observation, Outcome, Real,
    RejectReason, UpdateReport,
};

/// How a variant updates: where it linearises and how it folds the observations into the state.
pub(crate) struct Update<'a> {
    pub lin: &'a dyn MeasurementLinearisation,
    pub corrector: &'a dyn Corrector,
    /// 1 except in tests (see [`CorrectionContext::gain_scale`]).
    pub gain_scale: Real,
}

/// The update `how` of `state` with `obs`; on success its report and what it did to the covariance, as update
/// number `number`.
pub(crate) fn update(
    state: &mut SlamState,
    config: &FilterConfig,
    obs: &[Observation],
    how: &Update<'_>,
    number: u64,
) -> Result<(UpdateReport, LastChange), FilterError> {
    let step = state.step;
    let n = state.mean.len();
    let Associated {
        known_id: mut associated,
        mut reobserved,
        new,
    } = associate(state, obs)?;
    let mut innovations: Vec<Option<Innovation>> = vec![None; obs.len()];
    if let Some(gate) = config.innovation_gate {
        let gated = gate_innovations(state, config, obs, how, &reobserved, gate, &mut innovations)?;
        reobserved.retain(|u| !gated.contains(&u.index));
        associated.reobserved.retain(|u| !gated.contains(&u.index));
        for &index in &gated {
            associated.outcomes[index] = Outcome::Rejected(RejectReason::InnovationGate);
        }
    }

    // Re-observations correct first; in Prior mode new landmarks join that correction.
    let (corrected, prior_variance) = match config.landmark_init {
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
        &state.cov,
        dim,
        prior_variance.unwrap_or(0.0),
        corrected.iter().map(Used::column),
    );
    let mut mean = state.mean.clone().resize_vertically(dim, 0.0);
    let mut correction = LowRank::new(dim, config.covariance_update);
    let ctx = CorrectionContext {
        obs,
        lin: how.lin,
        prior: &prior,
        step,
        mode: config.update_mode,
        gain_scale: how.gain_scale,
    };
    let stacked_nis = how.corrector.correct(
        &ctx,
        &mut correction,
        &mut mean,
        &corrected,
        &mut innovations,
    )?;
    if !(correction.is_finite() && mean.iter().all(|v| v.is_finite())) {
        return Err(FilterError::NonFinite {
            step,
            what: "corrected state",
            landmark: None,
        });
    }
    let initialised = match prior_variance {
        None if !new.is_empty() => initialise(&ctx, &correction, &mean, &new)?,
        _ => Vec::new(),
    };

    // Commit: nothing below can fail.
    let cov = state.cov.lower_mut();
    if let Some(variance) = prior_variance {
        cov.resize_mut(dim, dim, 0.0);
        for i in n..dim {
            cov[(i, i)] = variance;
        }
    }
    correction.apply(cov);
    let change = LastChange {
        update: number,
        dim_before: n,
        dim,
        prior_variance,
        downdate: correction.into_downdate(),
    };
    state.mean = mean;
    state.append_initialised(&initialised);
    state.add_slots(new.iter().map(|u| u.id));

    let report = known_id::report(obs, associated, &innovations, &state.slots, stacked_nis);
    Ok((report, change))
}

/// The result of association, with the state's slots and columns.
struct Associated {
    /// The outcomes and the observations that take part, for the report.
    known_id: known_id::Associated,
    reobserved: Vec<Used>,
    new: Vec<Used>,
}

/// Association by known id ([`known_id::associate`]); new landmarks get the next free slots in order of
/// appearance.
fn associate(state: &SlamState, obs: &[Observation]) -> Result<Associated, FilterError> {
    let associated = known_id::associate(obs, &state.slots, state.step)?;
    let used = |u: &known_id::Used, slot| Used {
        index: u.index,
        id: u.id,
        slot,
        is_new: u.is_new,
        noise: u.noise,
    };
    Ok(Associated {
        reobserved: (associated.reobserved.iter())
            .map(|u| used(u, state.slots[&u.id]))
            .collect(),
        new: (associated.new.iter().enumerate())
            .map(|(i, u)| used(u, state.ids.len() + i))
            .collect(),
        known_id: associated,
    })
}

/// The re-observations whose NIS against the state before the update, with the variant's `H` and `Q`, exceeds
/// `chi2_2(1 - alpha)` (their indices); records the innovation, `S` and NIS of each one gated out.
fn gate_innovations(
    state: &SlamState,
    config: &FilterConfig,
    obs: &[Observation],
    how: &Update<'_>,
    reobserved: &[Used],
    gate: InnovationGate,
    innovations: &mut [Option<Innovation>],
) -> Result<Vec<usize>, FilterError> {
    let threshold = chi2_quantile(2.0, 1.0 - gate.alpha);
    let n = state.mean.len();
    let prior = PriorCov::new(&state.cov, n, 0.0, reobserved.iter().map(Used::column));
    let ctx = CorrectionContext {
        obs,
        lin: how.lin,
        prior: &prior,
        step: state.step,
        mode: config.update_mode,
        gain_scale: how.gain_scale,
    };
    let unchanged = LowRank::new(n, config.covariance_update);
    let mut gated = Vec::new();
    for u in reobserved {
        let (nu, block, q) = ctx.linearise(&state.mean, u)?;
        let b = unchanged.sigma_ht(&prior, &[block]); // B = Sigma H^T
        let s = symmetrised(&(h_times(&[block], &b).fixed_view::<2, 2>(0, 0) + q)); // S = H B + Q
        let chol = s.cholesky().ok_or(FilterError::NotPositiveDefinite {
            step: state.step,
            landmark: Some(u.id),
        })?;
        let nis = nu.dot(&chol.solve(&nu));
        if nis > threshold {
            gated.push(u.index);
            innovations[u.index] = Some((nu, s, nis));
        }
    }
    Ok(gated)
}
