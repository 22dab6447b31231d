//! Joint compatibility branch and bound (Neira & Tardos 2001).
//!
//! A hypothesis pairs some observations with distinct landmarks, each pair inside its pairing gate. It is jointly
//! compatible when the stacked innovation of its pairs passes `d^2_H = nu_H^T S_H^-1 nu_H <= chi2_{2p}(1 - alpha)`,
//! `S_H` the stacked covariance with all cross terms. As in the paper, the search grows a hypothesis one observation
//! at a time (in index order) and tests the joint gate at each step, so the hypotheses it accepts are those whose
//! every prefix in observation order is jointly compatible (the brute-force check in the tests uses that same
//! definition). Among them it keeps the one with the most pairings, ties broken by the smaller `d^2_H`.
//!
//! Bounds: a branch is cut when even pairing every remaining observation could not beat the best hypothesis found:
//! fewer pairings, or as many and a lower bound on `d^2` that is not smaller. The bound uses that adding a pair never
//! lowers the joint distance, `d^2_{H+p} = d^2_H + (Schur-complement term >= 0)`, and that `d^2_{H+p}` is at least
//! the pair's own individual `d^2` (a marginal of the same Gaussian). Landmarks are tried nearest first, so good
//! hypotheses are found early, which matters when the node budget runs out.
//!
//! The joint test is incremental, as the paper has it: a hypothesis keeps the Cholesky factor `L` of its joint
//! innovation covariance `S_H = L L^T` and `w = L^-1 nu_H` (so `d^2_H = |w|^2`), and one extended by the pair `n`
//! (innovation `nu_n`, covariance `S_nn`, cross blocks `C = S_Hn` with the pairs already in it) appends two rows:
//!
//! ```text
//! S_{H+n} = [S_H  C; C^T  S_nn] = [L 0; X^T L_n] [L^T X; 0 L_n^T],   X = L^-1 C,
//!                                                                     L_n L_n^T = S_nn - X^T X  (Schur complement)
//! w_{H+n} = (w, L_n^-1 (nu_n - X^T w)),   d^2_{H+n} = d^2_H + |L_n^-1 (nu_n - X^T w)|^2
//! ```
//!
//! O(p^2) per node for p pairings (one forward substitution with two columns, p cross blocks), instead of
//! building the 2p x 2p joint `S` and factoring it, O(p^3). `S_{H+n}` is positive definite exactly when the Schur
//! complement is (given `S_H` is). Depth-first, the factor of a node is the leading rows of its child's, so
//! backtracking only drops rows.

use super::gating::{Gates, IndividualTable};
use super::scan::{AssociationError, Predictions};
use crate::{Matrix2, Real, Vector2};

pub(crate) struct JcbbResult {
    pub pairs: Vec<(usize, usize)>,
    pub joint_d2: Real,
    pub nodes: u64,
    pub budget_exhausted: bool,
}

struct Search<'a, P> {
    predictions: &'a P,
    table: &'a IndividualTable,
    /// The observations with at least one pairable landmark, ascending; the others stay unpaired.
    order: Vec<usize>,
    gates: &'a Gates,
    budget: u64,
    nodes: u64,
    exhausted: bool,
    current: Vec<(usize, usize)>,
    /// The factor of `current`'s joint covariance and its whitened innovation.
    factor: JointFactor,
    best: Vec<(usize, usize)>,
    best_d2: Real,
}

pub(crate) fn jcbb<P: Predictions>(
    predictions: &P,
    table: &IndividualTable,
    gates: &Gates,
    budget: u64,
) -> Result<JcbbResult, AssociationError> {
    let order: Vec<usize> = (0..table.by_obs.len())
        .filter(|&obs| table.pairable(obs).next().is_some())
        .collect();
    let mut search = Search {
        predictions,
        table,
        order,
        gates,
        budget,
        nodes: 0,
        exhausted: false,
        current: Vec::new(),
        factor: JointFactor::default(),
        best: Vec::new(),
        best_d2: 0.0,
    };
    search.visit(0, 0.0)?;
    Ok(JcbbResult {
        pairs: search.best,
        joint_d2: search.best_d2,
        nodes: search.nodes,
        budget_exhausted: search.exhausted,
    })
}

impl<P: Predictions> Search<'_, P> {
    /// Whether a hypothesis that could reach `pairings` pairings with a joint distance of at least `d2_bound`
    /// could still beat the best one.
    fn can_improve(&self, pairings: usize, d2_bound: Real) -> bool {
        pairings > self.best.len() || (pairings == self.best.len() && d2_bound < self.best_d2)
    }

    /// The subtree below `current` (jointly compatible, distance `d2`), deciding `order[level..]`.
    fn visit(&mut self, level: usize, d2: Real) -> Result<(), AssociationError> {
        if self.exhausted {
            return Ok(());
        }
        if self.nodes >= self.budget {
            self.exhausted = true;
            return Ok(());
        }
        self.nodes += 1;
        if level == self.order.len() {
            if self.can_improve(self.current.len(), d2) {
                self.best = self.current.clone();
                self.best_d2 = d2;
            }
            return Ok(());
        }
        let obs = self.order[level];
        let remaining = self.order.len() - level - 1;
        let table = self.table;
        for candidate in table.pairable(obs) {
            let landmark = candidate.landmark;
            if self.current.iter().any(|&(_, l)| l == landmark) {
                continue;
            }
            let pairings = self.current.len() + 1;
            if !self.can_improve(pairings + remaining, d2.max(candidate.d2)) {
                continue;
            }
            let (nu, s_nn) = self.predictions.individual(obs, landmark)?;
            let cross = (self.current.iter())
                .map(|&pair| self.predictions.cross(pair, (obs, landmark)))
                .collect::<Result<Vec<Matrix2<Real>>, _>>()?;
            let Some(added) = self.factor.extend(&cross, &s_nn, &nu) else {
                return Err(AssociationError::JointNotPositiveDefinite {
                    pairs: pairings,
                    first_obs: self.current.first().map_or(obs, |p| p.0),
                });
            };
            let d2_new = d2 + added;
            self.current.push((obs, landmark));
            if d2_new <= self.gates.joint(pairings) {
                self.visit(level + 1, d2_new)?;
            }
            self.current.pop();
            self.factor.pop();
            if self.exhausted {
                return Ok(());
            }
        }
        // Leave `obs` unpaired.
        if self.can_improve(self.current.len() + remaining, d2) {
            self.visit(level + 1, d2)?;
        }
        Ok(())
    }
}

/// `L` (lower triangular, packed by rows: row `r` holds columns `0..=r`) and `w = L^-1 nu` of a hypothesis's
/// joint innovation covariance, two rows per pairing (module documentation).
#[derive(Default)]
struct JointFactor {
    l: Vec<Real>,
    w: Vec<Real>,
}

impl JointFactor {
    fn rows(&self) -> usize {
        self.w.len()
    }

    fn at(&self, r: usize, c: usize) -> Real {
        self.l[r * (r + 1) / 2 + c]
    }

    /// Appends the pair with cross blocks `cross[i] = S_{i,n}` against the pairs already in (in order),
    /// covariance `s_nn` and innovation `nu`; its `d^2` increment, or `None` (nothing appended) when the
    /// extended covariance is not positive definite.
    fn extend(
        &mut self,
        cross: &[Matrix2<Real>],
        s_nn: &Matrix2<Real>,
        nu: &Vector2<Real>,
    ) -> Option<Real> {
        let m = self.rows();
        debug_assert_eq!(cross.len() * 2, m);
        // X = L^-1 C by forward substitution, C's rows 2i, 2i + 1 from cross[i]; two columns.
        let mut x = vec![[0.0; 2]; m];
        for r in 0..m {
            let c = &cross[r / 2];
            for k in 0..2 {
                let mut v = c[(r % 2, k)];
                for (j, xj) in x.iter().enumerate().take(r) {
                    v -= self.at(r, j) * xj[k];
                }
                x[r][k] = v / self.at(r, r);
            }
        }
        // S_nn - X^T X and nu - X^T w
        let mut schur = *s_nn;
        let mut y = *nu;
        for (xr, wr) in x.iter().zip(&self.w) {
            for a in 0..2 {
                y[a] -= xr[a] * wr;
                for b in 0..2 {
                    schur[(a, b)] -= xr[a] * xr[b];
                }
            }
        }
        let l_n = schur.cholesky()?.l();
        let w_n = l_n.solve_lower_triangular(&y)?;
        if !(l_n.iter().chain(w_n.iter()).all(|v| v.is_finite())) {
            return None;
        }
        for k in 0..2 {
            self.l.extend(x.iter().map(|xr| xr[k]));
            self.l.extend((0..=k).map(|j| l_n[(k, j)]));
        }
        self.w.extend(w_n.iter());
        Some(w_n.norm_squared())
    }

    /// Drops the last pairing's two rows.
    fn pop(&mut self) {
        let m = self.rows() - 2;
        self.w.truncate(m);
        self.l.truncate(m * (m + 1) / 2);
    }
}
