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
//!    ([`remove_landmarks`]), and the scan's new landmarks enter as tentative.
//!
//! An update without observations is not a scan (the sensor did not fire, or a data set has no measurement in
//! that step): it changes nothing here. Landmark ids are the filter's: 0, 1, ... in order of creation, never reused, so a removed landmark's id is
//! never given to another one. Every fallible step runs before the state changes, so an error leaves the filter
//! as it was.

use std::collections::HashSet;

use crate::association::{AssociationError, Associator, Decision, StatePredictions};
use crate::filter::{Linearisation, validated_noise};
use crate::landmarks::{LandmarkManager, Status, in_view, remove_landmarks};
use crate::{
    AnonymousAssociation, AssociationDecision, AssociationReport, EkfSlam, FilterError,
    LandmarkStatus, Measurement, MeasurementNoise, Observation, Outcome, RejectReason,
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

impl EkfSlam {
    /// The update of an anonymous filter (module documentation); `anon` is this filter's, taken out for the call.
    pub(crate) fn update_anonymous(
        &mut self,
        anon: &mut Anonymous,
        obs: &[Observation],
    ) -> Result<UpdateReport, FilterError> {
        let step = self.step();
        if obs.is_empty() {
            // No scan: a step in which the sensor reported nothing (it did not fire, or a data set has no
            // measurement at that time) neither ages tentative landmarks nor counts as a search.
            let mut report = self.update_with(obs, Linearisation::Estimate)?;
            report.association = Some(AssociationReport {
                decisions: Vec::new(),
                stats: Default::default(),
                confirmed: Vec::new(),
                removed: Vec::new(),
            });
            return Ok(report);
        }
        let noises = obs
            .iter()
            .enumerate()
            .map(|(i, o)| validated_noise(o, i as u64, step))
            .collect::<Result<Vec<MeasurementNoise>, _>>()?;
        let z: Vec<Measurement> = obs.iter().map(|o| o.z).collect();
        let failed = |source| FilterError::Association { step, source };
        let predictions =
            StatePredictions::new(&self.mean, self.cov.lower(), &z, |i, h| noises[i].cov_at(h))
                .map_err(failed)?;
        let scan = anon.associator.associate(&predictions).map_err(failed)?;

        // The filter's ids for the pairings and the new landmarks; `None` for the rejected.
        let mut next_id = anon.next_id;
        let mut ids = Vec::with_capacity(obs.len());
        for d in &scan.decisions {
            ids.push(match *d {
                Decision::Paired { landmark, .. } => Some(*self.ids.get(landmark).ok_or(
                    failed(AssociationError::DimensionMismatch {
                        what: "paired landmark slot",
                        expected: self.ids.len(),
                        found: landmark,
                    }),
                )?),
                Decision::NewLandmark => {
                    next_id += 1;
                    Some(next_id - 1)
                }
                Decision::Rejected(_) => None,
            });
        }

        // Management decided before the correction (it needs only the slots seen and those expected in view),
        // so that nothing can fail once the state has changed.
        let v = anon.view;
        let expected = in_view(&self.mean, v.min_range, v.max_range, v.fov);
        let seen: Vec<usize> = scan.pairings().iter().map(|&(_, slot)| slot).collect();
        let mut manager = anon.manager.clone();
        let changes = manager.end_scan(&seen, &expected)?;
        let (kept_mean, kept_cov) = (self.mean.clone(), self.cov.clone());
        let removed: Vec<u64> = changes.removed.iter().map(|&s| self.ids[s]).collect();
        let confirmed: Vec<u64> = changes.confirmed.iter().map(|&s| self.ids[s]).collect();

        let rewritten: Vec<Observation> = obs
            .iter()
            .zip(&ids)
            .map(|(o, &id)| Observation { id, ..*o })
            .collect();
        let mut report = self.update_with(&rewritten, Linearisation::Estimate)?;

        if !changes.removed.is_empty() {
            // removing rows and columns keeps the lower triangle below the diagonal (slots stay in order)
            match remove_landmarks(&self.mean, self.cov.lower(), &changes.removed) {
                Ok((mean, cov)) => {
                    (self.mean, self.cov) =
                        (mean, crate::symmetric::SymmetricLower::from_lower(cov))
                }
                Err(e) => {
                    // Cannot happen (the manager's slots are the state's); undo the correction all the same.
                    self.restore(kept_mean, kept_cov, report.initialised);
                    return Err(e.into());
                }
            }
            let gone: HashSet<u64> = removed.iter().copied().collect();
            self.ids.retain(|id| !gone.contains(id));
            self.slots = self
                .ids
                .iter()
                .enumerate()
                .map(|(s, &id)| (id, s))
                .collect();
        }
        for _ in 0..report.initialised {
            manager.add();
        }
        anon.manager = manager;
        anon.next_id = next_id;

        let status = |id: u64| {
            self.slots
                .get(&id)
                .and_then(|&slot| anon.status(slot))
                .unwrap_or(LandmarkStatus::Removed)
        };
        let mut decisions = Vec::with_capacity(obs.len());
        for ((r, d), id) in report
            .observations
            .iter_mut()
            .zip(&scan.decisions)
            .zip(&ids)
        {
            r.slot = id.and_then(|id| self.slots.get(&id).copied());
            decisions.push(match (*d, *id) {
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
        Ok(report)
    }

    /// Puts back the state before an update that added `added` landmarks (an internal failure after commit).
    fn restore(
        &mut self,
        mean: crate::DVector<crate::Real>,
        cov: crate::symmetric::SymmetricLower,
        added: usize,
    ) {
        self.mean = mean;
        self.cov = cov;
        let keep = self.ids.len().saturating_sub(added);
        for id in self.ids.drain(keep..) {
            self.slots.remove(&id);
        }
    }
}
