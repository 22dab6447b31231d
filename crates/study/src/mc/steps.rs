//! Per-step statistics across the runs of a study, accumulated one run at a time (`mc_steps.csv`).
//!
//! Memory does not grow with the number of runs: each step holds sums, counts and a spread estimate, and runs are
//! added in run-index order, so every floating-point sum is formed in the same order at any thread count (the
//! result is bit-identical to summing all runs at once in that order).
//!
//! The spread columns (`<s>_median`, `<s>_p05`, `<s>_p95`) are exact nearest-rank quantiles (the value at rank
//! ⌈q·m⌉ of the m sorted values) while the study keeps at most [`EXACT_QUANTILE_BUDGET`] values
//! (runs × steps × 4 statistics); a larger study uses a DDSketch per step and statistic (Masson, Rim and Lee,
//! VLDB 2019), whose quantiles are within a relative error [`SKETCH_RELATIVE_ACCURACY`] of a value of the sample
//! near the asked rank. The choice depends only on `--runs` and `--steps`, and a sketch counts values in
//! integer bins, so both are deterministic and independent of the thread count.
//!
//! Every sum is an [`ExactSum`] (rounded once, when the table is finished), so accumulators of disjoint slices of
//! the runs merge ([`StepAccumulator::merge`]) into the bits of one accumulator of all of them: `mc --shard` and
//! `ekfslam merge` rest on this. Exact values are concatenated in run order; sketches merge by adding their
//! integer bin counts (the same counts as one sketch of all values, unless the values span so many decades that
//! the sketch collapses its lowest bins — beyond about nine decades at 1 %).

use std::collections::HashMap;

use ekfslam_eval::chi2;
pub use ekfslam_results::mc::{McStepRow, QuantileMode};
use serde::{Deserialize, Serialize};
use sketches_ddsketch::{Config as SketchConfig, DDSketch};

use ekfslam_harness::metrics::StepRow;

use super::exact::ExactSum;
use super::statistic::{JudgedStep, Statistic, StepStat};

/// Values a study may keep for exact quantiles (runs × steps × statistics): 4 Mi values, 32 MiB.
pub const EXACT_QUANTILE_BUDGET: u128 = 1 << 22;
/// Relative accuracy of the quantile sketch used beyond the budget.
pub const SKETCH_RELATIVE_ACCURACY: f64 = 0.01;
/// Bins per sketch (8 bytes each); with 1 % accuracy they span 18 decades before the lowest bins collapse.
const SKETCH_MAX_BINS: u32 = 1024;
/// NEES and NIS values below this count as zero in a sketch.
const SKETCH_MIN_VALUE: f64 = 1e-9;
/// The spread columns: median, 5 % and 95 % quantiles.
const QUANTILES: [f64; 3] = [0.5, 0.05, 0.95];

/// How a study of `runs` runs of `steps` steps computes its quantiles: exactly while it fits
/// [`EXACT_QUANTILE_BUDGET`], else by sketch.
pub fn quantile_mode(runs: usize, steps: u64) -> QuantileMode {
    {
        if runs as u128 * steps as u128 * Statistic::ALL.len() as u128 <= EXACT_QUANTILE_BUDGET {
            QuantileMode::Exact
        } else {
            QuantileMode::Sketch
        }
    }
}

/// The values of one statistic at one step, for its quantiles.
#[derive(Serialize, Deserialize)]
enum Spread {
    Exact(Vec<f64>),
    Sketch(Box<DDSketch>),
}

impl Spread {
    fn new(mode: QuantileMode) -> Self {
        match mode {
            QuantileMode::Exact => Self::Exact(Vec::new()),
            QuantileMode::Sketch => Self::Sketch(Box::new(DDSketch::new(SketchConfig::new(
                SKETCH_RELATIVE_ACCURACY,
                SKETCH_MAX_BINS,
                SKETCH_MIN_VALUE,
            )))),
        }
    }

    fn add(&mut self, v: f64) {
        match self {
            Self::Exact(values) => values.push(v),
            Self::Sketch(s) => s.add(v),
        }
    }

    /// Appends `other`'s values (exact) or adds its bin counts (sketch). `None` when the modes differ.
    fn merge(&mut self, other: Spread) -> Option<()> {
        match (self, other) {
            (Self::Exact(a), Self::Exact(b)) => a.extend(b),
            (Self::Sketch(a), Self::Sketch(b)) => a.merge(&b).ok()?,
            _ => return None,
        }
        Some(())
    }

    /// Median, 5 % and 95 % quantiles (`None` without values).
    fn quantiles(&mut self) -> [Option<f64>; 3] {
        match self {
            Self::Exact(values) => {
                values.sort_by(f64::total_cmp);
                QUANTILES.map(|q| nearest_rank(values, q))
            }
            Self::Sketch(s) => QUANTILES.map(|q| s.quantile(q).ok().flatten()),
        }
    }
}

/// The value at rank ⌈q·n⌉ (1-based, at least 1) of sorted values.
fn nearest_rank(sorted: &[f64], q: f64) -> Option<f64> {
    let n = sorted.len();
    (n > 0).then(|| sorted[((q * n as f64).ceil() as usize).clamp(1, n) - 1])
}

/// One statistic at one step, while runs are added.
#[derive(Serialize, Deserialize)]
struct StatCell {
    sum: ExactSum,
    dof: usize,
    runs: usize,
    missing: usize,
    /// Per-dof values for the map NEES and the NIS (their dof differ between runs), raw values otherwise.
    spread: Spread,
}

/// One step, while runs are added.
#[derive(Serialize, Deserialize)]
struct StepCell {
    alive: usize,
    stats: [StatCell; 4],
    position_sq: (ExactSum, usize),
    heading_sq: (ExactSum, usize),
}

impl StepCell {
    fn new(mode: QuantileMode) -> Self {
        Self {
            alive: 0,
            stats: Statistic::ALL.map(|_| StatCell {
                sum: ExactSum::default(),
                dof: 0,
                runs: 0,
                missing: 0,
                spread: Spread::new(mode),
            }),
            position_sq: (ExactSum::default(), 0),
            heading_sq: (ExactSum::default(), 0),
        }
    }

    fn merge(&mut self, other: StepCell) -> Option<()> {
        self.alive += other.alive;
        for (a, b) in self.stats.iter_mut().zip(other.stats) {
            a.sum.merge(&b.sum);
            a.dof += b.dof;
            a.runs += b.runs;
            a.missing += b.missing;
            a.spread.merge(b.spread)?;
        }
        for (a, b) in [
            (&mut self.position_sq, other.position_sq),
            (&mut self.heading_sq, other.heading_sq),
        ] {
            a.0.merge(&b.0);
            a.1 += b.1;
        }
        Some(())
    }
}

/// Accumulates the per-step statistics of a study, one run at a time in run-index order.
#[derive(Serialize, Deserialize)]
pub struct StepAccumulator {
    mode: QuantileMode,
    confidence: f64,
    /// Cell `k − 1` is step `k` (the prior, step 0, is not judged).
    cells: Vec<StepCell>,
}

impl StepAccumulator {
    pub fn new(mode: QuantileMode, confidence: f64) -> Self {
        Self {
            mode,
            confidence,
            cells: Vec::new(),
        }
    }

    /// Adds one run's rows (the prior first). Call in run-index order.
    pub fn add_run(&mut self, rows: &[StepRow]) {
        for r in rows.iter().filter(|r| r.step > 0) {
            let i = (r.step - 1) as usize;
            while self.cells.len() <= i {
                self.cells.push(StepCell::new(self.mode));
            }
            let cell = &mut self.cells[i];
            cell.alive += 1;
            for (st, c) in Statistic::ALL.iter().zip(&mut cell.stats) {
                match st.of(r) {
                    Some((v, d)) => {
                        c.sum.add(v);
                        c.dof += d;
                        c.runs += 1;
                        c.spread.add(if st.per_dof() { v / d as f64 } else { v });
                    }
                    None if st.expected(r) => c.missing += 1,
                    None => {}
                }
            }
            if let Some(e) = r.position_error {
                cell.position_sq.0.add(e * e);
                cell.position_sq.1 += 1;
            }
            if let Some(e) = r.heading_error {
                cell.heading_sq.0.add(e * e);
                cell.heading_sq.1 += 1;
            }
        }
    }

    /// Adds the runs of `other`, an accumulator of the runs that follow this one's (the exact values stay in run
    /// order). `None` when the two were set up differently (quantile mode or confidence).
    pub fn merge(&mut self, other: StepAccumulator) -> Option<()> {
        if self.mode != other.mode || self.confidence.to_bits() != other.confidence.to_bits() {
            return None;
        }
        let mut cells = other.cells.into_iter();
        for a in &mut self.cells {
            match cells.next() {
                Some(b) => a.merge(b)?,
                None => break,
            }
        }
        self.cells.extend(cells);
        Some(())
    }

    /// The finished table: means, bounds and quantiles per step.
    pub fn finish(self) -> StepTable {
        let rms = |(s, n): (ExactSum, usize)| (n > 0).then(|| (s.value() / n as f64).sqrt());
        let mut table = StepTable {
            mode: self.mode,
            steps: Vec::with_capacity(self.cells.len()),
            runs: Vec::with_capacity(self.cells.len()),
            stats: Vec::with_capacity(self.cells.len()),
            rmse: Vec::with_capacity(self.cells.len()),
        };
        // A χ² quantile is an iterative inversion (tens of µs), and consecutive steps mostly share their dof and
        // run count: computed once per pair, the bounds are the same bits, and the table no longer spends most of
        // a study's serial time on them.
        let mut bounds: HashMap<(usize, usize), (f64, f64)> = HashMap::new();
        let confidence = self.confidence;
        for (i, cell) in self.cells.into_iter().enumerate() {
            let stats = cell.stats.map(|mut c| {
                if c.runs == 0 {
                    return StepStat {
                        missing: c.missing,
                        ..StepStat::default()
                    };
                }
                let (lo, hi) = *bounds
                    .entry((c.dof, c.runs))
                    .or_insert_with(|| chi2::average_bounds(c.dof as f64, c.runs, confidence));
                StepStat {
                    runs: c.runs,
                    missing: c.missing,
                    mean: Some(c.sum.value() / c.runs as f64),
                    dof: c.dof,
                    lo: Some(lo),
                    hi: Some(hi),
                    quantiles: c.spread.quantiles(),
                }
            });
            table.steps.push(i as u64 + 1);
            table.runs.push(cell.alive);
            table.stats.push(stats);
            table
                .rmse
                .push((rms(cell.position_sq), rms(cell.heading_sq)));
        }
        table
    }
}

/// Per-step statistics across runs.
pub struct StepTable {
    pub mode: QuantileMode,
    pub steps: Vec<u64>,
    /// Runs alive at each step (fewer at the end when runs end at different steps).
    pub runs: Vec<usize>,
    pub stats: Vec<[StepStat; 4]>,
    pub rmse: Vec<(Option<f64>, Option<f64>)>,
}

impl StepTable {
    pub fn column(&self, st: Statistic) -> impl Iterator<Item = (u64, &StepStat)> {
        let i = st.index();
        self.steps
            .iter()
            .copied()
            .zip(self.stats.iter().map(move |s| &s[i]))
    }

    /// The steps of `st` with a value, for the verdict's description.
    pub fn judged(&self, st: Statistic) -> Vec<JudgedStep> {
        self.column(st)
            .filter_map(|(step, s)| {
                let dof_per_run = s.dof as f64 / s.runs as f64;
                Some(JudgedStep {
                    step,
                    mean: s.mean?,
                    lo: s.lo?,
                    hi: s.hi?,
                    median: s.median_in_unit_of_mean(st),
                    dof_per_run,
                })
            })
            .collect()
    }

    pub fn steps_with_missing_runs(&self, st: Statistic) -> usize {
        self.column(st)
            .filter(|(_, s)| s.missing > 0 && s.runs > 0)
            .count()
    }

    pub fn csv_rows(&self) -> Vec<McStepRow> {
        (0..self.steps.len())
            .map(|i| {
                let [p, q, m, n] = &self.stats[i];
                let spread = |s: &StepStat, st: Statistic| {
                    let [a, b, c] = s.quantiles_in_unit_of_mean(st);
                    (a, b, c)
                };
                let (pose_median, pose_p05, pose_p95) = spread(p, Statistic::PoseNees);
                let (position_median, position_p05, position_p95) =
                    spread(q, Statistic::PositionNees);
                let (map_median, map_p05, map_p95) = spread(m, Statistic::MapNees);
                let (nis_median, nis_p05, nis_p95) = spread(n, Statistic::Nis);
                McStepRow {
                    step: self.steps[i],
                    runs: self.runs[i],
                    pose_mean: p.mean,
                    pose_dof: p.dof,
                    pose_lo: p.lo,
                    pose_hi: p.hi,
                    pose_median,
                    pose_p05,
                    pose_p95,
                    position_mean: q.mean,
                    position_dof: q.dof,
                    position_lo: q.lo,
                    position_hi: q.hi,
                    position_median,
                    position_p05,
                    position_p95,
                    map_mean: m.mean,
                    map_dof: m.dof,
                    map_lo: m.lo,
                    map_hi: m.hi,
                    map_per_dof: m.per_dof().map(|v| v.0),
                    map_median,
                    map_p05,
                    map_p95,
                    nis_mean: n.mean,
                    nis_dof: n.dof,
                    nis_lo: n.lo,
                    nis_hi: n.hi,
                    nis_per_dof: n.per_dof().map(|v| v.0),
                    nis_median,
                    nis_p05,
                    nis_p95,
                    position_rmse_m: self.rmse[i].0,
                    heading_rmse_rad: self.rmse[i].1,
                }
            })
            .collect()
    }
}

impl StepStat {
    /// Median, 5 % and 95 % quantiles in the unit of `mean`: for the map NEES and the NIS, whose dof differ
    /// between runs, the quantiles of the per-dof values times the mean dof per run (so dividing by
    /// `dof / runs`, as for the mean, gives the per-dof quantiles back).
    fn quantiles_in_unit_of_mean(&self, st: Statistic) -> [Option<f64>; 3] {
        let scale = if st.per_dof() && self.runs > 0 {
            self.dof as f64 / self.runs as f64
        } else {
            1.0
        };
        self.quantiles.map(|q| q.map(|v| v * scale))
    }

    fn median_in_unit_of_mean(&self, st: Statistic) -> Option<f64> {
        self.quantiles_in_unit_of_mean(st)[0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(step: u64, pose_nees: f64, nis: Option<(f64, usize)>) -> StepRow {
        StepRow {
            step,
            pose_nees: Some(pose_nees),
            position_nees: Some(pose_nees / 2.0),
            position_error: Some(pose_nees),
            nis: nis.map(|n| n.0),
            nis_dof: nis.map_or(0, |n| n.1),
            ..StepRow::default()
        }
    }

    /// Runs of `len` steps whose pose NEES at step k is `value(run, k)`.
    fn runs(n: usize, len: u64, value: impl Fn(usize, u64) -> f64) -> Vec<Vec<StepRow>> {
        (0..n)
            .map(|i| {
                (0..=len)
                    .map(|k| row(k, value(i, k), Some((value(i, k), 2 + 2 * (i % 2)))))
                    .collect()
            })
            .collect()
    }

    fn table(mode: QuantileMode, runs: &[Vec<StepRow>]) -> StepTable {
        let mut acc = StepAccumulator::new(mode, 0.95);
        for r in runs {
            acc.add_run(r);
        }
        acc.finish()
    }

    #[test]
    fn exact_quantiles_are_the_nearest_ranks_of_the_runs() {
        // Run i has the value i + 1 at every step: 1 … 40.
        let t = table(QuantileMode::Exact, &runs(40, 3, |i, _| i as f64 + 1.0));
        let s = &t.stats[0][Statistic::PoseNees.index()];
        // ⌈0.5·40⌉ = 20, ⌈0.05·40⌉ = 2, ⌈0.95·40⌉ = 38.
        assert_eq!(s.quantiles, [Some(20.0), Some(2.0), Some(38.0)]);
        assert_eq!(s.mean, Some(20.5));
        assert_eq!(t.runs, vec![40; 3]);
    }

    #[test]
    fn sketch_quantiles_are_within_their_relative_accuracy() {
        let value =
            |i: usize, k: u64| 0.05 + ((i * 7919 + k as usize * 104_729) % 1000) as f64 / 100.0;
        let all = runs(1000, 4, value);
        let exact = table(QuantileMode::Exact, &all);
        let sketch = table(QuantileMode::Sketch, &all);
        for (e, s) in exact.stats.iter().zip(&sketch.stats) {
            for st in Statistic::ALL {
                let (e, s) = (&e[st.index()], &s[st.index()]);
                assert_eq!(e.mean, s.mean, "means are exact in both modes");
                if e.runs == 0 {
                    // The rows carry no map NEES.
                    assert_eq!(s.quantiles, [None; 3]);
                    continue;
                }
                for (qe, qs) in e.quantiles.iter().zip(&s.quantiles) {
                    let (qe, qs) = (qe.unwrap(), qs.unwrap());
                    // The sketch's rank ⌊q(n−1)⌋ may be one below the nearest rank: one value step (0.01)
                    // besides the relative error.
                    assert!(
                        (qs - qe).abs() <= SKETCH_RELATIVE_ACCURACY * qe + 0.01 + 1e-12,
                        "{st:?}: sketch {qs} vs exact {qe}"
                    );
                }
            }
        }
    }

    #[test]
    fn runs_that_end_early_are_counted_where_they_are_alive() {
        let mut all = runs(3, 10, |_, _| 3.0);
        all[1].truncate(6); // steps 0..=5
        let t = table(QuantileMode::Exact, &all);
        assert_eq!(t.runs[4], 3);
        assert_eq!(t.runs[5], 2);
        assert_eq!(t.stats[5][0].runs, 2);
    }

    #[test]
    fn per_dof_quantiles_are_written_in_the_unit_of_the_mean() {
        // NIS dof alternates 2, 4 between runs: per dof, every value is 1 when the NIS equals its dof.
        let all: Vec<Vec<StepRow>> = (0..4)
            .map(|i| {
                let d = 2 + 2 * (i % 2);
                vec![row(0, 1.0, None), row(1, 1.0, Some((d as f64, d)))]
            })
            .collect();
        let t = table(QuantileMode::Exact, &all);
        let rows = t.csv_rows();
        // Mean dof per run 3: the median in the unit of the mean is 3, and 3 / (dof / runs) = 1 per dof.
        assert_eq!(rows[0].nis_median, Some(3.0));
        assert_eq!(rows[0].nis_mean, Some(3.0));
    }

    #[test]
    fn accumulators_of_consecutive_slices_merge_into_the_whole_bit_for_bit() {
        // Values of many magnitudes (a plain sum would depend on the grouping), runs of different lengths.
        let value = |i: usize, k: u64| {
            let x = ((i * 7919 + k as usize * 104_729) % 1000) as f64;
            (x / 37.0).exp() / 1e3
        };
        let mut all = runs(50, 6, value);
        all[7].truncate(3);
        for mode in [QuantileMode::Exact, QuantileMode::Sketch] {
            let whole = table(mode, &all);
            let mut merged = StepAccumulator::new(mode, 0.95);
            for slice in [&all[..13], &all[13..14], &all[14..40], &all[40..]] {
                let mut part = StepAccumulator::new(mode, 0.95);
                for r in slice {
                    part.add_run(r);
                }
                // Through the state file's encoding.
                let mut bytes = Vec::new();
                ciborium::into_writer(&part, &mut bytes).unwrap();
                let part: StepAccumulator = ciborium::from_reader(&bytes[..]).unwrap();
                merged.merge(part).unwrap();
            }
            let merged = merged.finish();
            let bits = |t: &StepTable| format!("{:?}", t.csv_rows());
            assert_eq!(bits(&whole), bits(&merged), "{mode:?}");
            assert_eq!(whole.runs, merged.runs);
        }
        // Accumulators set up differently do not merge.
        let mut a = StepAccumulator::new(QuantileMode::Exact, 0.95);
        assert!(
            a.merge(StepAccumulator::new(QuantileMode::Sketch, 0.95))
                .is_none()
        );
        assert!(
            a.merge(StepAccumulator::new(QuantileMode::Exact, 0.9))
                .is_none()
        );
    }

    #[test]
    fn the_mode_follows_the_budget() {
        assert_eq!(quantile_mode(50, 1200), QuantileMode::Exact);
        assert_eq!(quantile_mode(100_000, 200), QuantileMode::Sketch);
        assert_eq!(quantile_mode(1 << 20, 1), QuantileMode::Exact);
        assert_eq!(quantile_mode(1 << 20, 2), QuantileMode::Sketch);
    }
}
