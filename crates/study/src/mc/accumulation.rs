//! What the runs of a study, or of a slice of it, leave: the per-step accumulators and the study's totals, with
//! exact sums, so that slices merge into the whole study bit for bit.

use ekfslam_eval::chi2;
use ekfslam_eval::verdict::{self, RunSample, StudyDesign};
use ekfslam_harness::VERSION;
use ekfslam_scenario::RunConfig;
use serde::{Deserialize, Serialize};

use super::association::AssociationStudy;
use super::exact::ExactSum;
use super::judge::judge;
use super::statistic::Statistic;
use super::steps::{self, QuantileMode, SKETCH_RELATIVE_ACCURACY, StepTable};
use super::study::{McError, Study, run_seed};
use super::summary::{BUMPED_SEEDS_LISTED, McSummary, StatSummary};
use super::trace::RunTrace;

/// The study's totals over all runs, reduced in run-index order; the sums are exact, so the totals of disjoint
/// slices of the runs merge into those of the whole study.
#[derive(Default, Serialize, Deserialize)]
pub(crate) struct StudyTotals {
    pub(crate) position_sq: (ExactSum, usize),
    pub(crate) heading_sq: (ExactSum, usize),
    pub(crate) landmark_abs: ([ExactSum; 2], usize),
    /// Per run in run order, what the verdict needs of it: a sample per statistic (a few numbers each).
    pub(crate) samples: Vec<[Option<RunSample>; 4]>,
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
        self.samples.push(t.samples.clone());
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
        self.samples.extend(other.samples);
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
        let mode = steps::quantile_mode(runs, steps);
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
    pub(crate) fn finish(
        mut self,
        s: &RunConfig,
        study: &Study,
    ) -> Result<(StepTable, McSummary), McError> {
        let table = self.steps.finish();
        let summary = summarise(s, study, s.seed, &mut self.totals, &table)?;
        Ok((table, summary))
    }
}

/// The statistics of runs already made (`compare`: one study per filter over the same seeds): their step table and
/// the summary `ekfslam mc` would write for them.
pub(crate) fn study_of(
    s: &RunConfig,
    study: &Study,
    base: u64,
    traces: &[RunTrace],
) -> Result<(StepTable, McSummary), McError> {
    let mut acc = Accumulation::new(study.runs, s.steps, study.confidence);
    for t in traces {
        acc.add(t);
    }
    let table = acc.steps.finish();
    let summary = summarise(s, study, base, &mut acc.totals, &table)?;
    Ok((table, summary))
}

/// Judges each statistic of `samples` (run `index_of(i)`'s, in run order) under `design`, beside its per-step
/// picture in `table`.
pub(crate) fn judge_statistics(
    design: &StudyDesign,
    table: &StepTable,
    samples: &[[Option<RunSample>; 4]],
    run_of: impl Fn(usize) -> (usize, u64),
) -> Result<Vec<StatSummary>, McError> {
    Statistic::ALL
        .iter()
        .map(|st| {
            let of_statistic: Vec<Option<RunSample>> =
                samples.iter().map(|s| s[st.index()].clone()).collect();
            let judgement = design
                .judge(&of_statistic, false)
                .map_err(McError::Verdict)?;
            Ok(judge(
                *st,
                &table.judged(*st),
                table.steps_with_missing_runs(*st),
                judgement,
                &run_of,
            ))
        })
        .collect()
}

fn summarise(
    s: &RunConfig,
    req: &Study,
    base: u64,
    totals: &mut StudyTotals,
    table: &StepTable,
) -> Result<McSummary, McError> {
    let design = req.design(s)?;
    let statistics = judge_statistics(&design, table, &totals.samples, |i| (i, run_seed(base, i)))?;
    let verdict = verdict::overall(&statistics.iter().map(|s| s.verdict).collect::<Vec<_>>());
    // The reasons of the statistics that decide the overall verdict (for a consistent study, that each is).
    let reason = if verdict == verdict::Verdict::Consistent {
        "every statistic with data is consistent, each with the power to see a 30 % NEES error"
            .to_string()
    } else {
        statistics
            .iter()
            .filter(|st| st.verdict == verdict)
            .map(|st| format!("{}: {}", st.statistic.name(), st.reason))
            .collect::<Vec<_>>()
            .join("; ")
    };
    let get = |st: Statistic| &statistics[st.index()];
    let rms = |(sum, n): &(ExactSum, usize)| (*n > 0).then(|| (sum.value() / *n as f64).sqrt());
    let ([ax, ay], n) = &totals.landmark_abs;
    let mae = (*n > 0).then(|| [ax.value() / *n as f64, ay.value() / *n as f64]);
    let (lo, hi) = chi2::average_bounds(3.0 * req.runs as f64, req.runs.max(1), req.confidence);
    Ok(McSummary {
        scenario: s.name.clone(),
        runs: req.runs,
        confidence: req.confidence,
        base_seed: base,
        dof: 3,
        bounds: [lo, hi],
        anees_pose: get(Statistic::PoseNees).anees,
        anees_pose_median: get(Statistic::PoseNees).anees_median,
        anees_position: get(Statistic::PositionNees).anees,
        anees_position_median: get(Statistic::PositionNees).anees_median,
        anees_map_per_dof: get(Statistic::MapNees).anees_per_dof,
        anees_map_median_per_dof: get(Statistic::MapNees).anees_median_per_dof,
        mean_nis_per_dof: get(Statistic::Nis).anees_per_dof,
        median_nis_per_dof: get(Statistic::Nis).anees_median_per_dof,
        fraction_in_bounds: get(Statistic::PoseNees).fraction_in_bounds,
        verdict,
        reason,
        rule: design.rule(),
        quantiles: table.mode,
        quantile_relative_accuracy: (table.mode == QuantileMode::Sketch)
            .then_some(SKETCH_RELATIVE_ACCURACY),
        position_rmse_m: rms(&totals.position_sq),
        heading_rmse_rad: rms(&totals.heading_sq),
        landmark_mae_m: mae,
        runs_with_bumps: totals.runs_with_bumps,
        bumped_seeds: totals.bumped_seeds.clone(),
        association: totals.association.summary(&statistics),
        statistics,
        version: VERSION.to_string(),
    })
}
