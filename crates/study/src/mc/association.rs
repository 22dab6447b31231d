//! Data association across the runs of a study: the per-run counts summed, and the NEES of the runs without a
//! wrong pairing beside all runs.

use serde::{Deserialize, Serialize};

use super::exact::ExactSum;
use super::judge::time_averages;
use super::statistic::Statistic;
use super::steps::{self, QuantileMode};
use super::study::DEFAULT_CONFIDENCE;
use super::summary::{McAssociation, StatSummary};
use super::trace::RunTrace;

/// What a study's association summary takes from its first associating run.
#[derive(Serialize, Deserialize)]
struct AssociationSetup {
    method: String,
    gospa_cutoff: f64,
    gospa_order: f64,
}

/// A study's association counts, summed over the runs in run-index order, and the NEES statistics of the runs
/// without a wrong pairing, accumulated beside those of all runs (memory: one step table, four numbers a run).
#[derive(Default, Serialize, Deserialize)]
pub(crate) struct AssociationStudy {
    /// The first run's set-up; `None` while no run associated.
    first: Option<AssociationSetup>,
    runs: usize,
    sums: [usize; 11],
    gospa: [(ExactSum, usize); 4],
    jcbb_nodes_max: u64,
    without_spurious: usize,
    with_duplicates: usize,
    /// The study's quantile mode and confidence, for the clean runs' step table.
    pub(crate) setup: Option<(QuantileMode, f64)>,
    /// The runs without a wrong pairing: their per-step table and their count.
    clean: Option<(steps::StepAccumulator, usize)>,
}

impl AssociationStudy {
    pub(crate) fn add(&mut self, t: &RunTrace) {
        let Some(a) = &t.association else {
            return;
        };
        if self.first.is_none() {
            self.first = Some(AssociationSetup {
                method: a.method.clone(),
                gospa_cutoff: a.gospa_cutoff,
                gospa_order: a.gospa_order,
            });
        }
        self.runs += 1;
        let counts = [
            a.landmark_observations,
            a.pairings_correct,
            a.pairings_wrong,
            a.clutter_accepted,
            a.clutter_paired,
            a.clutter_slots_adopted,
            a.missed_reobservations,
            a.duplicate_landmarks,
            a.spurious_landmarks,
            a.spurious_confirmed,
            a.jcbb_budget_exhausted_scans,
        ];
        for (sum, c) in self.sums.iter_mut().zip(counts) {
            *sum += c;
        }
        for (acc, g) in self.gospa.iter_mut().zip([
            a.gospa,
            a.gospa_localisation,
            a.gospa_missed,
            a.gospa_false,
        ]) {
            if let Some(g) = g {
                acc.0.add(g);
                acc.1 += 1;
            }
        }
        self.jcbb_nodes_max = self.jcbb_nodes_max.max(a.jcbb_nodes_max);
        self.without_spurious += usize::from(a.spurious_confirmed == 0);
        self.with_duplicates += usize::from(a.duplicate_landmarks > 0);
        if a.pairings_wrong == 0 {
            let (mode, confidence) = self
                .setup
                .unwrap_or((QuantileMode::Exact, DEFAULT_CONFIDENCE));
            let (steps, runs) = self
                .clean
                .get_or_insert_with(|| (steps::StepAccumulator::new(mode, confidence), 0));
            steps.add_run(&t.rows);
            *runs += 1;
        }
    }

    /// Adds the runs that follow these (`None` when the clean runs' tables were set up differently).
    pub(crate) fn merge(&mut self, other: AssociationStudy) -> Option<()> {
        if self.first.is_none() {
            self.first = other.first;
        }
        self.runs += other.runs;
        for (a, b) in self.sums.iter_mut().zip(other.sums) {
            *a += b;
        }
        for (a, b) in self.gospa.iter_mut().zip(&other.gospa) {
            a.0.merge(&b.0);
            a.1 += b.1;
        }
        self.jcbb_nodes_max = self.jcbb_nodes_max.max(other.jcbb_nodes_max);
        self.without_spurious += other.without_spurious;
        self.with_duplicates += other.with_duplicates;
        match (&mut self.clean, other.clean) {
            (Some((steps, runs)), Some((more_steps, more))) => {
                steps.merge(more_steps)?;
                *runs += more;
            }
            (clean @ None, other) => *clean = other,
            (Some(_), None) => {}
        }
        Some(())
    }

    /// The study's association summary (once: the clean runs' step table is finished here).
    pub(crate) fn summary(&mut self, statistics: &[StatSummary]) -> Option<McAssociation> {
        let first = self.first.as_ref()?;
        let [
            observations,
            correct,
            wrong,
            clutter_accepted,
            clutter_paired,
            adopted,
            missed,
            duplicates,
            spurious,
            spurious_confirmed,
            budget_exhausted,
        ] = self.sums;
        let (runs_clean, pose_clean, map_clean) = match self.clean.take() {
            Some((steps, runs)) => {
                let table = steps.finish();
                (
                    runs,
                    time_averages(&table.judged(Statistic::PoseNees)).0,
                    time_averages(&table.judged(Statistic::MapNees)).1,
                )
            }
            None => (0, None, None),
        };
        let gospa = |i: usize| {
            let (sum, n) = &self.gospa[i];
            (*n > 0).then(|| sum.value() / *n as f64)
        };
        let get = |st: Statistic| statistics.iter().find(|s| s.statistic == st);
        Some(McAssociation {
            method: first.method.clone(),
            landmark_observations: observations,
            pairings_correct: correct,
            pairings_wrong: wrong,
            wrong_per_1000: (observations > 0).then(|| 1000.0 * wrong as f64 / observations as f64),
            clutter_accepted,
            clutter_paired,
            clutter_slots_adopted: adopted,
            missed_reobservations: missed,
            duplicate_landmarks: duplicates,
            spurious_landmarks: spurious,
            spurious_confirmed,
            runs_without_wrong_pairing: runs_clean,
            runs_without_spurious: self.without_spurious,
            fraction_runs_without_spurious: self.without_spurious as f64 / self.runs as f64,
            runs_with_duplicates: self.with_duplicates,
            mean_gospa: gospa(0),
            mean_gospa_localisation: gospa(1),
            mean_gospa_missed: gospa(2),
            mean_gospa_false: gospa(3),
            gospa_cutoff: Some(first.gospa_cutoff),
            gospa_order: Some(first.gospa_order),
            jcbb_nodes_max: self.jcbb_nodes_max,
            jcbb_budget_exhausted_scans: budget_exhausted,
            anees_pose_all_runs: get(Statistic::PoseNees).and_then(|s| s.anees),
            anees_pose_without_wrong_pairings: pose_clean,
            anees_landmarks_all_runs: get(Statistic::MapNees).and_then(|s| s.anees_per_dof),
            anees_landmarks_without_wrong_pairings: map_clean,
        })
    }
}
