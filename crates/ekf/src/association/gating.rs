//! Individual compatibility and the chi-square gates.

use super::scan::{AssociationError, Decision, Predictions, Rejection, check_finite};
use crate::nees::chi2_quantile;
use crate::{DMatrix, DVector, Matrix2, Real, Vector2};

/// The chi-square gates of one configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct Gates {
    /// Significance of the pairing and joint gates.
    pub alpha: Real,
    /// `chi2_2(1 - alpha)`: a pair with `d^2 <= pair` may be paired.
    pub pair: Real,
    /// `chi2_2(1 - new_landmark_alpha)`: an observation with no landmark within it starts a new landmark.
    pub new_landmark: Real,
    /// `joint[p]` = `chi2_2p(1 - alpha)` for `p < JOINT_CACHED` (statrs' quantile is iterative: computed once).
    joint: Vec<Real>,
}

/// Joint gates computed in advance, for hypotheses of up to this many pairings minus one.
const JOINT_CACHED: usize = 33;

impl Gates {
    /// Validates `0 < new_landmark_alpha <= alpha < 1` and computes the gates (statrs).
    pub fn new(alpha: Real, new_landmark_alpha: Real) -> Result<Self, AssociationError> {
        if !(alpha > 0.0 && alpha < 1.0) {
            return Err(AssociationError::InvalidConfig {
                field: "alpha",
                value: alpha,
                valid: "in (0, 1)",
            });
        }
        if !(new_landmark_alpha > 0.0 && new_landmark_alpha <= alpha) {
            return Err(AssociationError::InvalidConfig {
                field: "new_landmark_alpha",
                value: new_landmark_alpha,
                valid: "in (0, alpha]: the new-landmark gate is at least as wide as the pairing gate",
            });
        }
        Ok(Self {
            alpha,
            pair: chi2_quantile(2.0, 1.0 - alpha),
            new_landmark: chi2_quantile(2.0, 1.0 - new_landmark_alpha),
            joint: (0..JOINT_CACHED).map(|p| joint_gate(alpha, p)).collect(),
        })
    }

    /// JCBB's joint gate for `pairs` pairings: `chi2_{2 pairs}(1 - alpha)` (0 for no pairing).
    pub fn joint(&self, pairs: usize) -> Real {
        match self.joint.get(pairs) {
            Some(&gate) => gate,
            None => joint_gate(self.alpha, pairs),
        }
    }
}

fn joint_gate(alpha: Real, pairs: usize) -> Real {
    if pairs == 0 {
        0.0
    } else {
        chi2_quantile(2.0 * pairs as Real, 1.0 - alpha)
    }
}

/// `nu^T S^-1 nu` by Cholesky; `None` when `S` is not positive definite. Only the lower triangle of `S` is read.
pub fn mahalanobis2(nu: &Vector2<Real>, s: &Matrix2<Real>) -> Option<Real> {
    let chol = s.cholesky()?;
    let w = chol.l().solve_lower_triangular(nu)?;
    Some(w.norm_squared())
}

/// [`mahalanobis2`] for a stacked innovation.
pub fn joint_d2(nu: &DVector<Real>, s: &DMatrix<Real>) -> Option<Real> {
    if nu.len() != s.nrows() {
        return None;
    }
    let chol = s.clone().cholesky()?;
    let w = chol.l().solve_lower_triangular(nu)?;
    Some(w.norm_squared())
}

/// One landmark inside an observation's new-landmark gate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    pub landmark: usize,
    pub d2: Real,
}

/// For every observation, the landmarks inside its new-landmark gate, nearest first.
#[derive(Clone, Debug, PartialEq)]
pub struct IndividualTable {
    /// `by_obs[i]`: sorted by `d2`, ties by landmark slot.
    pub by_obs: Vec<Vec<Candidate>>,
    /// The pairing gate the table was built with.
    pub pair_gate: Real,
    tests: usize,
}

impl IndividualTable {
    /// Tests every observation against its candidate landmarks: O(k N) 2x2 Cholesky factorisations.
    pub fn build(predictions: &impl Predictions, gates: &Gates) -> Result<Self, AssociationError> {
        let mut tests = 0;
        let mut by_obs = Vec::with_capacity(predictions.observations());
        for obs in 0..predictions.observations() {
            let mut row = Vec::new();
            for landmark in predictions.candidates(obs) {
                let (nu, s) = predictions.individual(obs, landmark)?;
                tests += 1;
                check_finite(&nu, &s, obs, landmark)?;
                let d2 = mahalanobis2(&nu, &s)
                    .ok_or(AssociationError::NotPositiveDefinite { obs, landmark })?;
                if d2 <= gates.new_landmark {
                    row.push(Candidate { landmark, d2 });
                }
            }
            row.sort_by(|a, b| a.d2.total_cmp(&b.d2).then(a.landmark.cmp(&b.landmark)));
            by_obs.push(row);
        }
        Ok(Self {
            by_obs,
            pair_gate: gates.pair,
            tests,
        })
    }

    /// Number of individual tests made.
    pub fn tests(&self) -> usize {
        self.tests
    }

    /// The candidates of `obs` inside the pairing gate, nearest first.
    pub fn pairable(&self, obs: usize) -> impl Iterator<Item = &Candidate> {
        self.by_obs[obs]
            .iter()
            .take_while(move |c| c.d2 <= self.pair_gate)
    }

    /// The individual `d^2` of a pair inside the new-landmark gate.
    pub fn d2(&self, obs: usize, landmark: usize) -> Option<Real> {
        self.by_obs[obs]
            .iter()
            .find(|c| c.landmark == landmark)
            .map(|c| c.d2)
    }

    /// One decision per observation, given the chosen `(obs, landmark)` pairs (each pair inside the pairing gate).
    pub fn decide(&self, pairs: &[(usize, usize)]) -> Vec<Decision> {
        let mut decisions: Vec<Decision> = (0..self.by_obs.len())
            .map(|obs| {
                if self.pairable(obs).next().is_some() {
                    Decision::Rejected(Rejection::NotChosen)
                } else if self.by_obs[obs].is_empty() {
                    Decision::NewLandmark
                } else {
                    Decision::Rejected(Rejection::BetweenGates)
                }
            })
            .collect();
        for &(obs, landmark) in pairs {
            let d2 = self.d2(obs, landmark).unwrap_or(Real::NAN);
            decisions[obs] = Decision::Paired { landmark, d2 };
        }
        decisions
    }
}
