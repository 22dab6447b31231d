//! What an association method is given (the filter's [`Predictions`]) and what it decides for a scan
//! ([`ScanAssociation`]), with the errors of both.

use crate::{DMatrix, DVector, Matrix2, Real, Vector2};

/// Why an association could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AssociationError {
    /// The innovation covariance of one pair is not positive definite.
    #[error(
        "innovation covariance S of observation {obs} with landmark slot {landmark} is not positive definite"
    )]
    NotPositiveDefinite { obs: usize, landmark: usize },
    /// The stacked innovation covariance of a joint hypothesis is not positive definite.
    #[error(
        "joint innovation covariance of {pairs} pairings (first: observation {first_obs}) is not positive definite"
    )]
    JointNotPositiveDefinite { pairs: usize, first_obs: usize },
    /// An innovation or its covariance contains NaN or an infinity.
    #[error("{what} of observation {obs} with landmark slot {landmark} is not finite")]
    NonFinite {
        what: &'static str,
        obs: usize,
        landmark: usize,
    },
    /// A configuration value out of range.
    #[error("association.{field} = {value}: must be {valid}")]
    InvalidConfig {
        field: &'static str,
        value: Real,
        valid: &'static str,
    },
    /// Inputs whose sizes do not fit together.
    #[error("{what}: expected {expected}, found {found}")]
    DimensionMismatch {
        what: &'static str,
        expected: usize,
        found: usize,
    },
}

/// What the association needs from the filter, for one scan of `observations()` observations against
/// `landmarks()` mapped landmarks (slots `0..landmarks()`).
pub trait Predictions {
    fn observations(&self) -> usize;
    fn landmarks(&self) -> usize;
    /// The landmark slots worth testing against observation `obs`. The default is all of them; a filter may
    /// return fewer (a window on the predicted range and bearing) when it can be sure the others fall outside
    /// the new-landmark gate.
    fn candidates(&self, obs: usize) -> Vec<usize> {
        let _ = obs;
        (0..self.landmarks()).collect()
    }
    /// The innovation `nu = z - h(x)` (bearing wrapped to `(-pi, pi]`) and `S = H Sigma H^T + Q` of the pair,
    /// `S` symmetric.
    fn individual(
        &self,
        obs: usize,
        landmark: usize,
    ) -> Result<(Vector2<Real>, Matrix2<Real>), AssociationError>;
    /// The stacked innovation (2p) and its covariance (2p x 2p) of the pairs `(obs, landmark)`, in the given order,
    /// with the cross terms `H_a Sigma H_b^T` between pairs. Pair `a`'s diagonal block must equal
    /// [`Predictions::individual`]'s `S`.
    fn joint(
        &self,
        pairs: &[(usize, usize)],
    ) -> Result<(DVector<Real>, DMatrix<Real>), AssociationError>;
    /// The cross block `S_ab = H_a Sigma H_b^T` of the joint covariance of two distinct pairs `a` and `b`, as
    /// [`Predictions::joint`] has it (what JCBB's incremental joint test needs, O(1) per pair). The default
    /// reads it from `joint(&[a, b])`.
    fn cross(
        &self,
        a: (usize, usize),
        b: (usize, usize),
    ) -> Result<Matrix2<Real>, AssociationError> {
        let (_, s) = self.joint(&[a, b])?;
        Ok(s.fixed_view::<2, 2>(0, 2).into_owned())
    }
}

/// Why an observation was neither paired nor made a landmark.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rejection {
    /// Outside every pairing gate, but inside some landmark's new-landmark gate (a missed re-observation, or
    /// clutter near a landmark).
    BetweenGates,
    /// Inside some pairing gate, but the method did not pair it (the landmark went to another observation, or the
    /// pair was not jointly compatible).
    NotChosen,
    /// Known-id association: the observation has no id (clutter).
    NoId,
    /// Known-id association: a second observation of the same id in one scan (the first one is used).
    DuplicateId,
}

/// What happens to one observation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Decision {
    /// Pair with the landmark in this slot; `d2` is the pair's individual `nu^T S^-1 nu` (NaN for known ids,
    /// which does not gate).
    Paired {
        landmark: usize,
        d2: Real,
    },
    /// Initialise a new (tentative) landmark from it.
    NewLandmark,
    Rejected(Rejection),
}

/// The work done for one scan.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct AssociationStats {
    /// Individual compatibility tests made (calls of [`Predictions::individual`]).
    pub individual_tests: usize,
    /// JCBB: nodes of the search tree visited.
    pub jcbb_nodes: u64,
    /// JCBB: the node budget ran out; the best hypothesis found until then is used.
    pub budget_exhausted: bool,
    /// JCBB: the joint `d^2` of the chosen hypothesis (its dof: twice the number of pairings).
    pub joint_d2: Option<Real>,
}

/// The decisions for one scan, one per observation in the order given.
#[derive(Clone, Debug, PartialEq)]
pub struct ScanAssociation {
    pub decisions: Vec<Decision>,
    pub stats: AssociationStats,
}

impl ScanAssociation {
    /// `(observation, landmark slot)` of every pairing, by observation.
    pub fn pairings(&self) -> Vec<(usize, usize)> {
        self.decisions
            .iter()
            .enumerate()
            .filter_map(|(i, d)| match d {
                Decision::Paired { landmark, .. } => Some((i, *landmark)),
                _ => None,
            })
            .collect()
    }

    /// The observations that start new landmarks, in order.
    pub fn new_landmarks(&self) -> Vec<usize> {
        self.indices(|d| matches!(d, Decision::NewLandmark))
    }

    /// The rejected observations, in order.
    pub fn rejected(&self) -> Vec<usize> {
        self.indices(|d| matches!(d, Decision::Rejected(_)))
    }

    fn indices(&self, keep: impl Fn(&Decision) -> bool) -> Vec<usize> {
        (0..self.decisions.len())
            .filter(|&i| keep(&self.decisions[i]))
            .collect()
    }
}

/// An individual innovation and its covariance must be finite (an error naming the pair otherwise).
pub(crate) fn check_finite(
    nu: &Vector2<Real>,
    s: &Matrix2<Real>,
    obs: usize,
    landmark: usize,
) -> Result<(), AssociationError> {
    if !nu.iter().all(|v| v.is_finite()) {
        return Err(AssociationError::NonFinite {
            what: "innovation",
            obs,
            landmark,
        });
    }
    if !s.iter().all(|v| v.is_finite()) {
        return Err(AssociationError::NonFinite {
            what: "innovation covariance",
            obs,
            landmark,
        });
    }
    Ok(())
}
