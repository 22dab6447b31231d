//! Data association: which observation of a scan belongs to which mapped landmark, when the sensor does not say.
//!
//! The algorithms see the filter only through [`Predictions`]: the innovation `nu` and its covariance
//! `S = H Sigma H^T + Q` of one (observation, landmark) pair, and the stacked innovation and covariance of a set of
//! pairs (with the landmark-landmark and pose cross terms, so that the joint test is a real joint test).
//! [`StatePredictions`] implements it for the filter's state layout `[x, y, theta, m1x, m1y, ...]`.
//!
//! One scan is decided in three steps:
//! 1. [`IndividualTable::build`]: `d^2 = nu^T S^-1 nu` (bearing wrapped, Cholesky; a non-positive-definite `S` is an
//!    error) for every candidate pair, O(k N) work of 2x2 matrices for k observations and N landmarks. Pairs inside
//!    the *new-landmark* gate `chi2_2(1 - new_landmark_alpha)` are kept, those inside the *pairing* gate
//!    `chi2_2(1 - alpha)` may be paired.
//! 2. The method pairs observations with landmarks, each landmark at most once: [`Method::NearestNeighbour`]
//!    (greedy), [`Method::GlobalNearestNeighbour`] (optimal assignment), [`Method::Jcbb`] (joint compatibility
//!    branch and bound). [`known_ids`] pairs by identity instead.
//! 3. Every observation not paired is a **new landmark** when no landmark lies inside its new-landmark gate, and is
//!    **rejected** otherwise: it is close enough to something mapped that initialising it could duplicate that
//!    landmark, and not compatible enough (or not chosen) to correct the state.
//!
//! Time is measured by the caller; [`AssociationStats`] counts the work.
//!
//! # In the filter's update
//!
//! ```text
//! // once, from FilterConfig: let associator = Associator::new(assoc_config)?;   (and a LandmarkManager)
//! let z: Vec<Measurement> = obs.iter().map(|o| o.z).collect();
//! let scan = match method {
//!     known ids => known_ids(&ids_of(obs), &landmark_ids),
//!     _ => {
//!         let noise = |i: usize, h: &Vector2<Real>| obs[i].noise.cov_at(h);
//!         associator.associate(&StatePredictions::new(&mean, &cov, &z, noise)?)?
//!     }
//! };
//! // 1. correct with scan.pairings() (slot j of the state), as the known-id path does today;
//! // 2. changes = manager.end_scan(&paired_slots, &landmarks::in_view(&mean, r_min, r_max, fov))?;
//! //    (mean, cov) = landmarks::remove_landmarks(&mean, &cov, &changes.removed)?;  drop the same slots' ids;
//! // 3. augment every scan.new_landmarks() observation, then manager.add() for each.
//! ```
//!
//! The closure evaluates each observation's noise model at the predicted measurement `h`, as the correction
//! does. All decisions are deterministic: ties are broken by index, never by hashing or threads.

mod gating;
mod gnn;
mod jcbb;
mod nn;
mod scan;
mod state;

pub use gating::{Candidate, Gates, IndividualTable, joint_d2, mahalanobis2};
pub use scan::{
    AssociationError, AssociationStats, Decision, Predictions, Rejection, ScanAssociation,
};
pub use state::StatePredictions;

use crate::Real;

/// The association algorithm, selected once at the edge (`filter.association`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Greedy: the individually gated pair with the globally smallest `d^2` first, then the next smallest among the
    /// observations and landmarks still free, and so on (ties: lower observation, then lower landmark index).
    NearestNeighbour,
    /// The assignment minimising `sum d^2 + gate * (unpaired observations)` over the gated pairs, by Kuhn-Munkres.
    GlobalNearestNeighbour,
    /// Neira & Tardos (2001): branch and bound over the gated pairs, each hypothesis jointly compatible.
    Jcbb,
}

/// The thresholds of the association.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AssociationConfig {
    pub method: Method,
    /// Significance of the pairing gate `chi2_2(1 - alpha)` and of JCBB's joint gate `chi2_2p(1 - alpha)`: the
    /// probability that a true pairing is gated out. Default 1e-3 (Neira & Tardos use 1e-5 ... 1e-3).
    pub alpha: Real,
    /// Significance of the wider new-landmark gate, `0 < new_landmark_alpha <= alpha`. Default 1e-6 (gate 27.6
    /// against 13.8): an observation starts a landmark only if it is clearly far from everything mapped.
    pub new_landmark_alpha: Real,
    /// JCBB: the most hypotheses (search-tree nodes) one scan may visit before the best found so far is used.
    /// Default 100 000.
    pub jcbb_node_budget: u64,
}

impl AssociationConfig {
    /// The documented defaults with the given method.
    pub fn new(method: Method) -> Self {
        Self {
            method,
            alpha: 1e-3,
            new_landmark_alpha: 1e-6,
            jcbb_node_budget: 100_000,
        }
    }
}

/// An association method with its gates computed once (the chi-square quantiles are iterative).
#[derive(Clone, Debug, PartialEq)]
pub struct Associator {
    config: AssociationConfig,
    gates: Gates,
}

impl Associator {
    /// Validates the configuration (`0 < new_landmark_alpha <= alpha < 1`, a node budget of at least 1) and
    /// computes the gates.
    pub fn new(config: AssociationConfig) -> Result<Self, AssociationError> {
        if config.jcbb_node_budget == 0 {
            return Err(AssociationError::InvalidConfig {
                field: "jcbb_node_budget",
                value: 0.0,
                valid: ">= 1",
            });
        }
        let gates = Gates::new(config.alpha, config.new_landmark_alpha)?;
        Ok(Self { config, gates })
    }

    pub fn config(&self) -> &AssociationConfig {
        &self.config
    }

    pub fn gates(&self) -> &Gates {
        &self.gates
    }

    /// Decides one scan.
    pub fn associate(
        &self,
        predictions: &impl Predictions,
    ) -> Result<ScanAssociation, AssociationError> {
        let table = IndividualTable::build(predictions, &self.gates)?;
        let mut stats = AssociationStats {
            individual_tests: table.tests(),
            ..AssociationStats::default()
        };
        let pairs = match self.config.method {
            Method::NearestNeighbour => nn::nearest_neighbour(&table),
            Method::GlobalNearestNeighbour => gnn::global_nearest_neighbour(&table),
            Method::Jcbb => {
                let result = jcbb::jcbb(
                    predictions,
                    &table,
                    &self.gates,
                    self.config.jcbb_node_budget,
                )?;
                stats.jcbb_nodes = result.nodes;
                stats.budget_exhausted = result.budget_exhausted;
                stats.joint_d2 = Some(result.joint_d2);
                result.pairs
            }
        };
        Ok(ScanAssociation {
            decisions: table.decide(&pairs),
            stats,
        })
    }
}

/// [`Associator::new`] and [`Associator::associate`] in one call (tests, one-off scans).
pub fn associate(
    config: &AssociationConfig,
    predictions: &impl Predictions,
) -> Result<ScanAssociation, AssociationError> {
    Associator::new(*config)?.associate(predictions)
}

/// Pairs by identity: an observation whose id is mapped (`landmark_ids[slot]`) pairs with that slot, one with an
/// unmapped id starts a landmark, one without id is rejected, and a second observation of an id in one scan is
/// rejected (the first one is used). No gating: the id is trusted.
pub fn known_ids(observation_ids: &[Option<u64>], landmark_ids: &[u64]) -> ScanAssociation {
    let slot_of: std::collections::HashMap<u64, usize> = landmark_ids
        .iter()
        .enumerate()
        .map(|(slot, &id)| (id, slot))
        .collect();
    let mut seen = std::collections::HashSet::new();
    let decisions = observation_ids
        .iter()
        .map(|id| match id {
            None => Decision::Rejected(Rejection::NoId),
            Some(id) if !seen.insert(*id) => Decision::Rejected(Rejection::DuplicateId),
            Some(id) => match slot_of.get(id) {
                Some(&landmark) => Decision::Paired {
                    landmark,
                    d2: Real::NAN,
                },
                None => Decision::NewLandmark,
            },
        })
        .collect();
    ScanAssociation {
        decisions,
        stats: AssociationStats::default(),
    }
}
