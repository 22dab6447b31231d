//! Association without ids in the standard EKF ([`crate::Association::Anonymous`]).
//!
//! One scan is handled in three steps, each done by code that exists for it alone:
//! 1. **associate** the scan against the predicted state: [`Associator`] over [`StatePredictions`] (each
//!    observation's noise evaluated at its predicted measurement, as the correction does);
//! 2. **correct**: the filter's own landmark ids are written into the paired and new observations, and the
//!    known-id update runs on them, so that the correction, its NIS and the initialisation of new landmarks are
//!    exactly those of a known-id run with the same pairings (a test checks a noise-free anonymous run against
//!    the known-id one bit for bit);
//! 3. **manage** the map: the [`LandmarkManager`] ends the scan with the paired slots as seen and the landmarks
//!    the PREDICTED state puts inside [`ViewLimits`] as expected (before the correction: what the filter could
//!    know when it looked); the slots it removes leave the state by exact marginalisation
//!    ([`crate::landmarks::remove_landmarks`]), and the scan's new landmarks enter as tentative.
//!
//! [`Anonymous::plan`] decides steps 1 and 3 on the predicted state, so that every fallible step runs before
//! the state changes and an error leaves the filter as it was; the filter then corrects and removes the slots,
//! and [`Anonymous::commit`] ends the scan. An update without observations is not a scan (the sensor did not
//! fire, or a data set has no measurement in that step): it changes nothing here ([`no_scan`]). Landmark ids
//! are the filter's: 0, 1, ... in order of creation, never reused, so a removed landmark's id is never given to
//! another one.

use std::collections::HashMap;

use crate::association::{
    AssociationError, Associator, Decision, ScanAssociation, StatePredictions,
};
use crate::landmarks::{LandmarkManager, Status, in_view};
use crate::validate::validated_noise;
use crate::{
    AnonymousAssociation, AssociationDecision, AssociationReport, DMatrix, DVector, FilterError,
    LandmarkStatus, Measurement, MeasurementNoise, Observation, Outcome, Real, RejectReason,
    UpdateReport, ViewLimits,
};

/// The association and management state of an anonymous filter.
#[derive(Clone, Debug)]
pub(crate) struct Anonymous {
    associator: Associator,
    manager: LandmarkManager,
    view: ViewLimits,
    next_id: u64,
}

impl Anonymous {
    /// Validates the thresholds (gates, node budget, management, view limits).
    pub(crate) fn new(a: &AnonymousAssociation) -> Result<Self, FilterError> {
        let invalid = |field, value, valid| FilterError::Association {
            step: 0,
            source: AssociationError::InvalidConfig {
                field,
                value,
                valid,
            },
        };
        let v = a.view;
        if !(v.min_range.is_finite() && v.min_range >= 0.0) {
            return Err(invalid("view.min_range", v.min_range, "finite and >= 0"));
        }
        if !(v.max_range.is_finite() && v.max_range > v.min_range) {
            return Err(invalid(
                "view.max_range",
                v.max_range,
                "finite and > min_range",
            ));
        }
        if !(v.fov > 0.0 && v.fov <= std::f64::consts::TAU) {
            return Err(invalid("view.fov", v.fov, "in (0, 2 pi]"));
        }
        Ok(Self {
            associator: Associator::new(a.association)
                .map_err(|source| FilterError::Association { step: 0, source })?,
            manager: LandmarkManager::new(a.management)?,
            view: v,
            next_id: 0,
        })
    }

    /// Where the landmark in `slot` stands.
    pub(crate) fn status(&self, slot: usize) -> Option<LandmarkStatus> {
        self.manager.slots().get(slot).map(|s| match s {
            Status::Tentative { .. } => LandmarkStatus::Tentative,
            Status::Confirmed { .. } => LandmarkStatus::Confirmed,
        })
    }
}

/// What association and management decided for one scan, before the state changes.
pub(crate) struct ScanPlan {
    /// The scan with the filter's ids written in: the landmark paired with, or a new id; `None` for the
    /// rejected. What the known-id update corrects with.
    pub observations: Vec<Observation>,
    /// The slots that leave the state at the end of the scan, ascending.
    pub removed_slots: Vec<usize>,
    scan: ScanAssociation,
    /// The manager after the scan (without the scan's new landmarks, added on commit).
    manager: LandmarkManager,
    next_id: u64,
    removed: Vec<u64>,
    confirmed: Vec<u64>,
}

impl Anonymous {
    /// Steps 1 and 3 of the module documentation, decided on the predicted state (`mean`, `cov_lower` whose
    /// lower triangle is Sigma's, `ids` in slot order) before anything changes.
    pub(crate) fn plan(
        &self,
        mean: &DVector<Real>,
        cov_lower: &DMatrix<Real>,
        ids: &[u64],
        obs: &[Observation],
        step: u64,
    ) -> Result<ScanPlan, FilterError> {
        let noises = obs
            .iter()
            .enumerate()
            .map(|(i, o)| validated_noise(o, i as u64, step))
            .collect::<Result<Vec<MeasurementNoise>, _>>()?;
        let z: Vec<Measurement> = obs.iter().map(|o| o.z).collect();
        let failed = |source| FilterError::Association { step, source };
        let predictions = StatePredictions::new(mean, cov_lower, &z, |i, h| noises[i].cov_at(h))
            .map_err(failed)?;
        let scan = self.associator.associate(&predictions).map_err(failed)?;

        // The filter's ids for the pairings and the new landmarks; `None` for the rejected.
        let mut next_id = self.next_id;
        let mut filter_ids = Vec::with_capacity(obs.len());
        for d in &scan.decisions {
            filter_ids.push(match *d {
                Decision::Paired { landmark, .. } => Some(*ids.get(landmark).ok_or(failed(
                    AssociationError::DimensionMismatch {
                        what: "paired landmark slot",
                        expected: ids.len(),
                        found: landmark,
                    },
                ))?),
                Decision::NewLandmark => {
                    next_id += 1;
                    Some(next_id - 1)
                }
                Decision::Rejected(_) => None,
            });
        }

        // Management decided before the correction (it needs only the slots seen and those expected in view),
        // so that nothing can fail once the state has changed.
        let v = self.view;
        let expected = in_view(mean, v.min_range, v.max_range, v.fov);
        let seen: Vec<usize> = scan.pairings().iter().map(|&(_, slot)| slot).collect();
        let mut manager = self.manager.clone();
        let changes = manager.end_scan(&seen, &expected)?;
        let removed: Vec<u64> = changes.removed.iter().map(|&s| ids[s]).collect();
        let confirmed: Vec<u64> = changes.confirmed.iter().map(|&s| ids[s]).collect();

        let observations = obs
            .iter()
            .zip(&filter_ids)
            .map(|(o, &id)| Observation { id, ..*o })
            .collect();
        Ok(ScanPlan {
            observations,
            removed_slots: changes.removed,
            scan,
            manager,
            next_id,
            removed,
            confirmed,
        })
    }

    /// Ends the scan once the state has been corrected (and `plan.removed_slots` removed): the scan's
    /// `report.initialised` new landmarks enter the manager as tentative, and `report` gets each observation's
    /// slot in the state now (`slots`), the rejections of the association, and the [`AssociationReport`].
    pub(crate) fn commit(
        &mut self,
        plan: ScanPlan,
        report: &mut UpdateReport,
        slots: &HashMap<u64, usize>,
    ) {
        let ScanPlan {
            observations,
            scan,
            mut manager,
            next_id,
            removed,
            confirmed,
            ..
        } = plan;
        for _ in 0..report.initialised {
            manager.add();
        }
        self.manager = manager;
        self.next_id = next_id;

        let status = |id: u64| {
            slots
                .get(&id)
                .and_then(|&slot| self.status(slot))
                .unwrap_or(LandmarkStatus::Removed)
        };
        let mut decisions = Vec::with_capacity(observations.len());
        for ((r, d), o) in report
            .observations
            .iter_mut()
            .zip(&scan.decisions)
            .zip(&observations)
        {
            let id = o.id;
            r.slot = id.and_then(|id| slots.get(&id).copied());
            decisions.push(match (*d, id) {
                (Decision::Paired { d2, .. }, Some(id)) => AssociationDecision::Paired {
                    landmark: id,
                    d2,
                    status: status(id),
                },
                (Decision::NewLandmark, Some(id)) => AssociationDecision::New {
                    landmark: id,
                    status: status(id),
                },
                (Decision::Rejected(why), _) => {
                    r.outcome = Outcome::Rejected(RejectReason::Association(why));
                    AssociationDecision::Rejected(why)
                }
                // Paired and new observations always got an id above.
                (_, None) => AssociationDecision::Rejected(crate::association::Rejection::NoId),
            });
        }
        report.association = Some(AssociationReport {
            decisions,
            stats: scan.stats,
            confirmed,
            removed,
        });
    }
}

/// The association report of an update without observations: not a scan (the sensor did not fire, or a data
/// set has no measurement in that step), so it neither ages tentative landmarks nor counts as a search.
pub(crate) fn no_scan() -> AssociationReport {
    AssociationReport {
        decisions: Vec::new(),
        stats: Default::default(),
        confirmed: Vec::new(),
        removed: Vec::new(),
    }
}
