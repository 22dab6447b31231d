//! What the runs of a study, or of a slice of it, leave: the per-step accumulators and the study's totals, with
//! exact sums, so that slices merge into the whole study bit for bit.

use ekfslam_scenario::RunConfig;
use serde::{Deserialize, Serialize};

use super::association::AssociationStudy;
use super::exact::ExactSum;
use super::judge::summarise;
use super::runs::RunTrace;
use super::steps::{self, QuantileMode, StepTable};
use super::study::Study;
use super::summary::{BUMPED_SEEDS_LISTED, McSummary};

/// The study's totals over all runs, reduced in run-index order; the sums are exact, so the totals of disjoint
/// slices of the runs merge into those of the whole study.
#[derive(Default, Serialize, Deserialize)]
pub(crate) struct StudyTotals {
    pub(crate) position_sq: (ExactSum, usize),
    pub(crate) heading_sq: (ExactSum, usize),
    pub(crate) landmark_abs: ([ExactSum; 2], usize),
    /// Per run, its time averages (the verdict's samples): four numbers a run.
    pub(crate) averages: Vec<[Option<f64>; 4]>,
    pub(crate) runs_with_bumps: usize,
    pub(crate) bumped_seeds: Vec<u64>,
    pub(crate) association: AssociationStudy,
    pub(crate) update_s_per_scan: (ExactSum, usize),
}

impl StudyTotals {
    fn add(&mut self, t: &RunTrace) {
        self.association.add(t);
        if let Some(u) = t.update_s_per_scan {
            self.update_s_per_scan.0.add(u);
            self.update_s_per_scan.1 += 1;
        }
        for r in t.rows.iter().skip(1) {
            if let Some(e) = r.position_error {
                self.position_sq.0.add(e * e);
                self.position_sq.1 += 1;
            }
            if let Some(e) = r.heading_error {
                self.heading_sq.0.add(e * e);
                self.heading_sq.1 += 1;
            }
        }
        for a in &t.landmark_abs {
            self.landmark_abs.0[0].add(a[0]);
            self.landmark_abs.0[1].add(a[1]);
            self.landmark_abs.1 += 1;
        }
        self.averages.push(t.averages());
        if t.row.bumps > 0 {
            self.runs_with_bumps += 1;
            if self.bumped_seeds.len() < BUMPED_SEEDS_LISTED {
                self.bumped_seeds.push(t.row.seed);
            }
        }
    }

    /// Adds the totals of the runs that follow these (`None` when they were set up differently).
    fn merge(&mut self, other: StudyTotals) -> Option<()> {
        for (a, b) in [
            (&mut self.position_sq, other.position_sq),
            (&mut self.heading_sq, other.heading_sq),
            (&mut self.update_s_per_scan, other.update_s_per_scan),
        ] {
            a.0.merge(&b.0);
            a.1 += b.1;
        }
        for (a, b) in self.landmark_abs.0.iter_mut().zip(&other.landmark_abs.0) {
            a.merge(b);
        }
        self.landmark_abs.1 += other.landmark_abs.1;
        self.averages.extend(other.averages);
        self.runs_with_bumps += other.runs_with_bumps;
        self.bumped_seeds.extend(other.bumped_seeds);
        self.bumped_seeds.truncate(BUMPED_SEEDS_LISTED);
        self.association.merge(other.association)
    }
}

/// What the runs of a study, or of a slice of it, leave for its results: the per-step accumulators and the
/// totals. Accumulations of consecutive slices merge into the accumulation of all their runs, bit for bit.
#[derive(Serialize, Deserialize)]
pub(crate) struct Accumulation {
    steps: steps::StepAccumulator,
    totals: StudyTotals,
}

impl Accumulation {
    /// Empty, for a study of `runs` runs of `steps` steps (the quantile mode is the whole study's, also in a
    /// shard).
    pub(crate) fn new(runs: usize, steps: u64, confidence: f64) -> Self {
        let mode = QuantileMode::for_study(runs, steps);
        let mut totals = StudyTotals::default();
        totals.association.setup = Some((mode, confidence));
        Self {
            steps: steps::StepAccumulator::new(mode, confidence),
            totals,
        }
    }

    pub(crate) fn add(&mut self, t: &RunTrace) {
        self.steps.add_run(&t.rows);
        self.totals.add(t);
    }

    /// Adds the accumulation of the runs that follow these.
    pub(crate) fn merge(&mut self, other: Accumulation) -> Option<()> {
        self.steps.merge(other.steps)?;
        self.totals.merge(other.totals)
    }

    /// Mean `filter.update` time per scan over the runs (timing only).
    pub(crate) fn update_s_per_scan(&self) -> Option<f64> {
        let (sum, n) = &self.totals.update_s_per_scan;
        (*n > 0).then(|| sum.value() / *n as f64)
    }

    /// The step table and the summary of the study.
    pub(crate) fn finish(mut self, s: &RunConfig, study: &Study) -> (StepTable, McSummary) {
        let table = self.steps.finish();
        let summary = summarise(s, study, s.seed, &mut self.totals, &table);
        (table, summary)
    }
}

/// The statistics of runs already made (`compare`: one study per filter over the same seeds): their step table and
/// the summary `ekfslam mc` would write for them.
pub(crate) fn study_of(
    s: &RunConfig,
    study: &Study,
    base: u64,
    traces: &[RunTrace],
) -> (StepTable, McSummary) {
    let mut acc = Accumulation::new(study.runs, s.steps, study.confidence);
    for t in traces {
        acc.add(t);
    }
    let table = acc.steps.finish();
    let summary = summarise(s, study, base, &mut acc.totals, &table);
    (table, summary)
}
