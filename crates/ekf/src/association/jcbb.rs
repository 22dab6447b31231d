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

use super::gating::{Gates, IndividualTable, joint_d2};
use super::scan::{AssociationError, Predictions};
use crate::Real;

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
            self.current.push((obs, landmark));
            let (nu, s) = self.predictions.joint(&self.current)?;
            let Some(d2_new) = joint_d2(&nu, &s) else {
                return Err(AssociationError::JointNotPositiveDefinite {
                    pairs: pairings,
                    first_obs: self.current[0].0,
                });
            };
            if d2_new <= self.gates.joint(pairings) {
                self.visit(level + 1, d2_new)?;
            }
            self.current.pop();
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
