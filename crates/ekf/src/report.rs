//! What an update did: with each observation, and to the covariance.

use crate::association::{AssociationStats, Rejection};
use crate::{DMatrix, Matrix2, Real, Vector2};

/// Why an observation was not used.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RejectReason {
    /// Clutter or an anonymous return while association is by known id.
    NoId,
    /// A second observation of the same landmark in one update; the first one is used.
    DuplicateInStep,
    /// Association without ids left it unpaired and too close to a mapped landmark to start a new one.
    Association(Rejection),
    /// Its NIS exceeded the innovation gate ([`crate::InnovationGate`]): a gross outlier. The report keeps the
    /// innovation, `S` and NIS it was gated on.
    InnovationGate,
}

/// What happened to one observation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Outcome {
    /// A mapped landmark was re-observed and corrected the state.
    Updated,
    /// A landmark seen for the first time was added to the state.
    Initialised,
    Rejected(RejectReason),
}

/// The fate of one observation, in the order the observations were given.
#[derive(Clone, Debug, PartialEq)]
pub struct ObservationReport {
    pub id: Option<u64>,
    /// The landmark's slot (index into [`crate::EkfSlam::landmark_ids`]) when it is in the state.
    pub slot: Option<usize>,
    pub outcome: Outcome,
    /// `nu = z - h(x)`, bearing wrapped; for [`Outcome::Updated`], and for an observation rejected by the
    /// innovation gate the innovation it was gated on (`innovation_cov` and `nis` likewise).
    pub innovation: Option<Vector2<Real>>,
    /// `S = H Sigma H^T + Q` (in batch mode the observation's 2x2 block of the stacked `S`).
    pub innovation_cov: Option<Matrix2<Real>>,
    /// `nu^T S^-1 nu`, chi-square with 2 dof for a consistent filter.
    pub nis: Option<Real>,
}

/// The result of one update.
#[derive(Clone, Debug, PartialEq)]
pub struct UpdateReport {
    pub observations: Vec<ObservationReport>,
    /// NIS of all re-observations of the step together (2k dof; in Sequential mode the sum of the sequential NIS
    /// values, which is also chi^2 with 2k dof). None when k = 0.
    pub stacked_nis: Option<Real>,
    /// `2k`, the degrees of freedom of `stacked_nis`.
    pub stacked_dof: usize,
    /// Number of observations rejected (those the innovation gate rejected included).
    pub rejected: usize,
    /// Number of observations the innovation gate rejected ([`RejectReason::InnovationGate`]).
    pub gated: usize,
    /// Number of landmarks added to the state.
    pub initialised: usize,
    /// What association without ids decided (`None` with known ids).
    pub association: Option<AssociationReport>,
}

/// Where a landmark of the map stands after a scan (association without ids).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LandmarkStatus {
    /// Not yet seen often enough to count as a landmark (it is in the state all the same).
    Tentative,
    Confirmed,
    /// Removed from the state at the end of this scan (a tentative that could no longer be confirmed, or a
    /// confirmed landmark missed too often where it should have been seen).
    Removed,
}

/// What association without ids decided for one observation. Landmarks are named by the ids the filter gives
/// them (0, 1, ... in order of creation, never reused), which are what [`crate::SlamFilter::landmark_ids`] lists.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AssociationDecision {
    /// Paired with a mapped landmark (which corrected the state); `d2` is the pair's `nu^T S^-1 nu`.
    Paired {
        landmark: u64,
        d2: Real,
        status: LandmarkStatus,
    },
    /// Started a new landmark (tentative, or confirmed at once when one sighting confirms).
    New {
        landmark: u64,
        status: LandmarkStatus,
    },
    Rejected(Rejection),
}

/// The association of one scan without ids.
#[derive(Clone, Debug, PartialEq)]
pub struct AssociationReport {
    /// One per observation, in the order given.
    pub decisions: Vec<AssociationDecision>,
    /// The work the association did (JCBB's node count and whether its budget ran out).
    pub stats: AssociationStats,
    /// Landmarks confirmed at the end of this scan.
    pub confirmed: Vec<u64>,
    /// Landmarks removed at the end of this scan.
    pub removed: Vec<u64>,
}

/// What the last committed update did to the covariance, for a consumer that keeps something derived from it
/// and wants to follow it in O(N^2 k) instead of recomputing it (the harness keeps a Cholesky factor of the map
/// block for the joint map NEES). Read-only; it carries no truth.
///
/// With `Sigma0` the covariance just before update number [`Self::update`] (`dim_before` rows; in
/// [`crate::LandmarkInit::Prior`] mode extended to `dim` rows by independent blocks `prior_variance * I` for the
/// landmarks that update added), the covariance after it is, on its first `dim` rows and columns,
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
    /// Rows the correction covers (`dim_before` plus the prior blocks of [`crate::LandmarkInit::Prior`] mode).
    pub dim: usize,
    /// The variance of those prior blocks (`None` in cross-covariance mode).
    pub prior_variance: Option<Real>,
    /// `V`, `dim x 2k`.
    pub downdate: &'a DMatrix<Real>,
}

/// The stored form of [`CovarianceChange`].
#[derive(Clone, Debug)]
pub(crate) struct LastChange {
    pub update: u64,
    pub dim_before: usize,
    pub dim: usize,
    pub prior_variance: Option<Real>,
    pub downdate: DMatrix<Real>,
}

impl LastChange {
    pub fn view(&self) -> CovarianceChange<'_> {
        CovarianceChange {
            update: self.update,
            dim_before: self.dim_before,
            dim: self.dim,
            prior_variance: self.prior_variance,
            downdate: &self.downdate,
        }
    }
}
