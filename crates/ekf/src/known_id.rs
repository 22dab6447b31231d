//! Association by known id and the update's report: the bookkeeping that the covariance, information and
//! unscented filters share around their different corrections.

use std::collections::{HashMap, HashSet};

use nalgebra::Cholesky;

use crate::validate::validated_noise;
use crate::{
    DMatrix, DVector, FilterError, Matrix2, MeasurementNoise, Observation, ObservationReport,
    Outcome, Real, RejectReason, UpdateReport, Vector2,
};

/// Innovation, its covariance and NIS of one corrected observation.
pub(crate) type Innovation = (Vector2<Real>, Matrix2<Real>, Real);

/// An observation that takes part in the update.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Used {
    /// Index into the update's observation slice.
    pub index: usize,
    pub id: u64,
    /// The landmark was not in the state when the update began.
    pub is_new: bool,
    pub noise: MeasurementNoise,
}

/// The result of association: every observation's outcome so far (rejects final, the others filled in by
/// [`report`]), and the observations that take part, in the order given.
pub(crate) struct Associated {
    pub outcomes: Vec<Outcome>,
    pub reobserved: Vec<Used>,
    pub new: Vec<Used>,
}

/// Association by known id: rejects anonymous observations and repeats of an id, splits the rest into
/// landmarks in `slots` (re-observed) and new ones, and validates the ones used. No arithmetic on the state.
pub(crate) fn associate(
    obs: &[Observation],
    slots: &HashMap<u64, usize>,
    step: u64,
) -> Result<Associated, FilterError> {
    let mut outcomes = vec![Outcome::Rejected(RejectReason::NoId); obs.len()];
    let mut seen = HashSet::new();
    let (mut reobserved, mut new) = (Vec::new(), Vec::new());
    for (index, o) in obs.iter().enumerate() {
        let Some(id) = o.id else { continue };
        if !seen.insert(id) {
            outcomes[index] = Outcome::Rejected(RejectReason::DuplicateInStep);
            continue;
        }
        let noise = validated_noise(o, id, step)?;
        let is_new = !slots.contains_key(&id);
        let u = Used {
            index,
            id,
            is_new,
            noise,
        };
        if is_new {
            new.push(u)
        } else {
            reobserved.push(u)
        }
    }
    Ok(Associated {
        outcomes,
        reobserved,
        new,
    })
}

/// The report of a successful update: marks `reobserved` updated and `new` initialised, reports the
/// innovations of the updated ones and each observation's slot in `slots` (the state after the update).
pub(crate) fn report(
    obs: &[Observation],
    associated: Associated,
    innovations: &[Option<Innovation>],
    slots: &HashMap<u64, usize>,
    stacked_nis: Option<Real>,
) -> UpdateReport {
    let Associated {
        mut outcomes,
        reobserved,
        new,
    } = associated;
    for u in &reobserved {
        outcomes[u.index] = Outcome::Updated;
    }
    for u in &new {
        outcomes[u.index] = Outcome::Initialised;
    }
    let observations = obs
        .iter()
        .zip(outcomes.iter().zip(innovations))
        .map(|(o, (&outcome, innovation))| {
            let innovation = match outcome {
                Outcome::Updated | Outcome::Rejected(RejectReason::InnovationGate) => *innovation,
                _ => None,
            };
            ObservationReport {
                id: o.id,
                slot: o.id.and_then(|id| slots.get(&id).copied()),
                outcome,
                innovation: innovation.map(|i| i.0),
                innovation_cov: innovation.map(|i| i.1),
                nis: innovation.map(|i| i.2),
            }
        })
        .collect();
    let stacked_dof = 2 * reobserved.len();
    UpdateReport {
        observations,
        stacked_nis: if stacked_dof > 0 { stacked_nis } else { None },
        stacked_dof,
        association: None,
        rejected: outcomes
            .iter()
            .filter(|o| matches!(o, Outcome::Rejected(_)))
            .count(),
        gated: outcomes
            .iter()
            .filter(|o| **o == Outcome::Rejected(RejectReason::InnovationGate))
            .count(),
        initialised: new.len(),
    }
}

/// The stacked NIS of the re-observations in a stacked correction: `nu^T S^-1 nu` over the marginal block of
/// `S` on their rows (`is_new` says, per observation in stacking order, whether it initialised a landmark).
pub(crate) fn reobserved_nis(
    s: &DMatrix<Real>,
    nu: &DVector<Real>,
    is_new: impl IntoIterator<Item = bool>,
) -> Option<Real> {
    let rows: Vec<usize> = is_new
        .into_iter()
        .enumerate()
        .filter(|&(_, is_new)| !is_new)
        .flat_map(|(i, _)| [2 * i, 2 * i + 1])
        .collect();
    if rows.is_empty() {
        return None;
    }
    let s_re = s.select_rows(&rows).select_columns(&rows);
    let nu_re = nu.select_rows(&rows);
    Cholesky::new(s_re).map(|c| nu_re.dot(&c.solve(&nu_re)))
}
