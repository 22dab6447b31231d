//! `ekfslam compare`: several filter variants on the *same* worlds, noise and controls, side by side
//! (Bailey et al. 2006; Huang, Mourikis, Roumeliotis 2010: which estimator stays consistent, and when it breaks).
//!
//! Sameness: run i of every filter uses the seed `mc::run_seed(base, i)`, so the simulator draws the same start,
//! motion noise and sensor noise for each. The controls are the same too because the controller is driven from
//! the *truth* (`controller.follow = "truth"` is forced for simulated scenarios, and said in the output): a
//! controller following each filter's own estimate would steer every filter along a different path. A data set
//! is replayed once per filter (its log is the same for all).
//!
//! The statistics are `mc`'s own ([`crate::mc`]: `StepTable`, `summarise`, `judge`), computed per filter over its
//! M runs; nothing here re-derives a bound or a verdict.

mod record;
mod summary;
mod text;

pub use summary::{CompareRow, CompareSummary, CompareTiming, FilterStatistics, FilterTiming};
pub use text::format_summary;

use std::path::PathBuf;
use std::time::Instant;

use ekfslam_ekf as ekf;
use ekfslam_harness::destination::Outputs;
use ekfslam_harness::filter::{Builtin, FilterFactory, FilterStart};
use ekfslam_harness::landmarks::LandmarkRow;
use ekfslam_harness::metrics::mean;
use ekfslam_harness::output::OutputError;
use ekfslam_harness::recorder::RecorderError;
use ekfslam_harness::runner;
use ekfslam_harness::source::open_source;
use ekfslam_harness::{VERSION, progress};
use ekfslam_results::files as name;
use ekfslam_scenario::RunConfig;
use rayon::prelude::*;

use crate::mc::{
    self, DEFAULT_CONFIDENCE, McError, McSummary, RunTrace, Statistic, StepTable, Study,
};
use record::record;

/// How many runs `ekfslam compare` carries out per filter (`--runs`, `--threads`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CompareStudy {
    /// Runs per filter (`None`: [`DEFAULT_RUNS`] for a simulated scenario; a data set is replayed once).
    pub runs: Option<usize>,
    /// Worker threads (`None`: one per core). Results do not depend on it.
    pub threads: Option<usize>,
}

/// A comparison that cannot be carried out as asked.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    #[error("--filters: {0}")]
    UnknownFilter(#[from] ekf::ParseFilterKindError),
    #[error("--filters names {0} twice")]
    Duplicate(String),
    #[error("--filters is empty; known filters: {0}")]
    NoFilters(String),
    #[error(
        "--runs {0} for a data set: a recorded log is the same in every replay, so it is compared in one run"
    )]
    DataSetRuns(usize),
    /// One filter failed on one run (or cannot start); the comparison stops (a filter that cannot run has no row
    /// to show).
    #[error("filter {filter} failed: {error}")]
    Filter { filter: String, error: Box<McError> },
    #[error(transparent)]
    Study(Box<McError>),
    #[error(transparent)]
    Output(#[from] OutputError),
    #[error(transparent)]
    Recorder(#[from] RecorderError),
}

impl From<McError> for CompareError {
    fn from(e: McError) -> Self {
        Self::Study(Box::new(e))
    }
}

/// The built-in filters of a `--filters` list, in its order: each a known name (or alias), none twice.
pub fn parse_filters(list: &str) -> Result<Vec<Builtin>, CompareError> {
    let mut kinds: Vec<ekf::FilterKind> = Vec::new();
    for name in list.split(',').map(str::trim).filter(|n| !n.is_empty()) {
        let kind: ekf::FilterKind = name.parse()?;
        if kinds.contains(&kind) {
            return Err(CompareError::Duplicate(kind.name().to_string()));
        }
        kinds.push(kind);
    }
    if kinds.is_empty() {
        let known: Vec<&str> = ekf::FilterKind::ALL.iter().map(|k| k.name()).collect();
        return Err(CompareError::NoFilters(known.join(", ")));
    }
    Ok(kinds.into_iter().map(Builtin).collect())
}

/// Everything `ekfslam compare` produced.
pub struct CompareOutcome {
    pub summary: CompareSummary,
    pub timing: CompareTiming,
    pub files: Vec<PathBuf>,
    pub rrd: Option<PathBuf>,
}

/// One filter's runs.
struct FilterRuns {
    name: String,
    traces: Vec<RunTrace>,
    extras: Vec<RunExtras>,
}

/// What a run gives beyond its trace.
struct RunExtras {
    landmark_rmse_aligned_m: Option<f64>,
    alignment_rotation_deg: Option<f64>,
    seconds_per_step: Option<f64>,
    /// The final map's landmark positions (for the recording).
    map: Vec<[f64; 2]>,
    /// Run 0's final map with truth and covariance (empty for the other runs): `compare_landmarks_<filter>.csv`.
    landmarks: Vec<LandmarkRow>,
}

/// Runs per filter of a simulated scenario when `--runs` is not given.
pub const DEFAULT_RUNS: usize = 50;

/// Runs the comparison of `filters` on `cfg`: a simulated robot is steered by its true pose (so every filter gets
/// the same controls; said in the output), a data set is replayed once per filter.
pub fn run(
    cfg: &RunConfig,
    filters: &[&dyn FilterFactory],
    study: &CompareStudy,
    outputs: &Outputs,
) -> Result<CompareOutcome, CompareError> {
    if filters.is_empty() {
        let known: Vec<&str> = ekf::FilterKind::ALL.iter().map(|k| k.name()).collect();
        return Err(CompareError::NoFilters(known.join(", ")));
    }
    for (i, f) in filters.iter().enumerate() {
        if filters[..i].iter().any(|g| g.name() == f.name()) {
            return Err(CompareError::Duplicate(f.name().to_string()));
        }
    }
    let mut base_cfg = cfg.clone();
    let simulated = base_cfg.follow_truth();
    let runs = match (simulated, study.runs) {
        (true, runs) => {
            let runs = runs.unwrap_or(DEFAULT_RUNS);
            mc::check_study(&base_cfg, runs, DEFAULT_CONFIDENCE).or_else(|e| match e {
                // A noise-free comparison is meaningful (every filter must recover the truth) in one run.
                McError::NoiseFree if runs == 1 => Ok(()),
                e => Err(e),
            })?;
            runs
        }
        (false, None | Some(1)) => 1,
        (false, Some(runs)) => return Err(CompareError::DataSetRuns(runs)),
    };
    mc::check_threads(study.threads)?;
    let base = base_cfg.seed;
    let seeds: Vec<u64> = if simulated {
        (0..runs).map(|i| mc::run_seed(base, i)).collect()
    } else {
        vec![base]
    };
    // Fail early (before any thread starts or file is written) if the scenario cannot be set up.
    let source = open_source(&base_cfg, seeds[0]).map_err(McError::from)?;
    let world = source.world_view();
    // A filter that cannot start (the information form with a singular prior) is named before any run.
    let start = FilterStart::new(&base_cfg, source.initial_pose(), 0, seeds[0]);
    for f in filters {
        runner::start_filter(*f, &start).map_err(|error| CompareError::Filter {
            filter: f.name().to_string(),
            error: Box::new(McError::Run {
                run: 0,
                seed: seeds[0],
                error,
            }),
        })?;
    }

    let (sink, files) = outputs.prepare(
        &base_cfg,
        outputs
            .out
            .as_ref()
            .map(|_| PathBuf::from(format!("{}-compare.rrd", base_cfg.name))),
    )?;

    let pool = Study {
        runs,
        threads: study.threads,
        confidence: DEFAULT_CONFIDENCE,
    }
    .pool()?;
    let as_mc = Study {
        runs,
        threads: study.threads,
        confidence: DEFAULT_CONFIDENCE,
    };
    let design = as_mc.design(&base_cfg)?;
    let jobs: Vec<(usize, usize, u64)> = (0..filters.len())
        .flat_map(|f| seeds.iter().enumerate().map(move |(i, &seed)| (f, i, seed)))
        .collect();
    let bar = progress::runs(jobs.len() as u64, outputs.progress);
    let started = Instant::now();
    // An indexed parallel collect keeps job order (filter-major, then run index): the reduction below is the
    // same for any thread count.
    let results: Vec<_> = pool.install(|| {
        jobs.par_iter()
            .map(|&(f, i, seed)| {
                let r = mc::run_traced(&base_cfg, filters[f], &design, i, seed)
                    .map_err(|error| CompareError::Filter {
                        filter: filters[f].name().to_string(),
                        error: Box::new(error),
                    })
                    .map(|(trace, result)| {
                        let totals = &result.metrics.totals;
                        let t = result.timing;
                        let extras = RunExtras {
                            landmark_rmse_aligned_m: totals.frame.landmark_rmse_aligned_m,
                            alignment_rotation_deg: totals.frame.landmark_alignment_rotation_deg,
                            seconds_per_step: (t.steps > 0)
                                .then(|| t.compute.as_secs_f64() / t.steps as f64),
                            map: totals.landmarks.iter().map(|l| [l.x, l.y]).collect(),
                            landmarks: if i == 0 {
                                totals.landmark_report.clone()
                            } else {
                                Vec::new()
                            },
                        };
                        (trace, extras)
                    });
                bar.inc(1);
                r
            })
            .collect::<Result<Vec<_>, _>>()
    })?;
    let seconds = started.elapsed().as_secs_f64();
    bar.finish_and_clear();

    let mut results = results.into_iter();
    let filters: Vec<FilterRuns> = filters
        .iter()
        .map(|f| {
            let (traces, extras) = results.by_ref().take(seeds.len()).unzip();
            FilterRuns {
                name: f.name().to_string(),
                traces,
                extras,
            }
        })
        .collect();

    let confidence = DEFAULT_CONFIDENCE;
    let judged: Vec<(StepTable, McSummary)> = filters
        .iter()
        .map(|f| mc::study_of(&base_cfg, &as_mc, base, &f.traces))
        .collect::<Result<_, _>>()?;
    let rows: Vec<CompareRow> = filters
        .iter()
        .zip(&judged)
        .map(|(f, (_, s))| row(f, s))
        .collect();
    let summary = CompareSummary {
        scenario: base_cfg.name.clone(),
        source: base_cfg.source_name().to_string(),
        controller: if simulated {
            "the truth (controller.follow = \"truth\"): the same controls for every filter"
                .to_string()
        } else {
            "none (a data set's recorded controls)".to_string()
        },
        runs,
        confidence,
        base_seed: base,
        seeds: seeds.clone(),
        rows,
        statistics: filters
            .iter()
            .zip(&judged)
            .map(|(f, (_, s))| FilterStatistics {
                filter: f.name.clone(),
                statistics: s.statistics.clone(),
            })
            .collect(),
        version: VERSION.to_string(),
    };
    let timing = CompareTiming {
        threads: pool.current_num_threads(),
        seconds,
        filters: filters
            .iter()
            .map(|f| FilterTiming {
                filter: f.name.clone(),
                seconds_per_step: mean(f.extras.iter().filter_map(|e| e.seconds_per_step)),
            })
            .collect(),
        version: VERSION.to_string(),
    };

    let rrd = match &sink {
        Some(sink) => record(&base_cfg, sink, &world, &filters, &judged)?,
        None => None,
    };
    let files = match files {
        Some(mut out) => {
            out.text(name::SCENARIO, &base_cfg.scenario_toml())?;
            out.json(name::COMPARE, &summary)?;
            out.csv(name::COMPARE_CSV, &summary.rows)?;
            out.json(name::COMPARE_TIMING, &timing)?;
            for (f, (table, _)) in filters.iter().zip(&judged) {
                out.csv(&name::compare_steps(&f.name), &table.csv_rows())?;
                let run0 = f.extras.first().map_or(&[][..], |e| &e.landmarks[..]);
                out.csv(&name::compare_landmarks(&f.name), run0)?;
            }
            out.into_paths()
        }
        None => Vec::new(),
    };
    Ok(CompareOutcome {
        summary,
        timing,
        files,
        rrd,
    })
}

fn row(f: &FilterRuns, s: &McSummary) -> CompareRow {
    let pose = s
        .statistics
        .iter()
        .find(|st| st.statistic == Statistic::PoseNees);
    let errors: Vec<f64> = f
        .traces
        .iter()
        .flat_map(|t| t.landmark_abs.iter().map(|a| a[0] * a[0] + a[1] * a[1]))
        .collect();
    CompareRow {
        filter: f.name.clone(),
        runs: s.runs,
        pose_anees: s.anees_pose,
        pose_anees_median_run: pose
            .and_then(|p| p.run_average_per_dof_median)
            .map(|v| 3.0 * v),
        pose_bounds_lo: s.bounds[0],
        pose_bounds_hi: s.bounds[1],
        pose_fraction_in_bounds: s.fraction_in_bounds,
        pose_above_bounds_from_step: pose.and_then(|p| p.stays_above_from_step),
        map_nees_per_dof: s.anees_map_per_dof,
        nis_per_dof: s.mean_nis_per_dof,
        verdict: s.verdict.name().to_string(),
        position_rmse_m: s.position_rmse_m,
        heading_rmse_rad: s.heading_rmse_rad,
        landmark_rmse_m: mean(errors).map(f64::sqrt),
        landmark_rmse_aligned_m: mean(f.extras.iter().filter_map(|e| e.landmark_rmse_aligned_m)),
        map_rotation_deg: mean(
            f.extras
                .iter()
                .filter_map(|e| e.alignment_rotation_deg.map(f64::abs)),
        ),
        runs_with_bumps: s.runs_with_bumps,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_filter_list_is_parsed_in_order_with_aliases() {
        let k = parse_filters("ekf, fej,oc,ideal,ukf").unwrap();
        let names: Vec<&str> = k.iter().map(|k| k.0.name()).collect();
        assert_eq!(names, ["ekf", "fej", "oc", "ideal", "ukf"]);
        assert_eq!(
            parse_filters("standard").unwrap(),
            [Builtin(ekf::FilterKind::Standard)]
        );
    }

    #[test]
    fn a_bad_filter_list_names_the_bad_filter_and_the_valid_ones() {
        let e = parse_filters("ekf,fjе").unwrap_err().to_string();
        assert!(
            e.contains("fjе") && e.contains("fej") && e.contains("ukf"),
            "{e}"
        );
        let e = parse_filters("ekf,standard").unwrap_err().to_string();
        assert!(e.contains("ekf twice"), "{e}");
        let e = parse_filters(" , ").unwrap_err().to_string();
        assert!(e.contains("known filters: ekf"), "{e}");
    }
}
