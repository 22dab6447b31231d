//! The Rerun view of a study.

use std::path::PathBuf;

use ekfslam_harness::filter::FilterFactory;
use ekfslam_harness::recorder as rec;
use ekfslam_harness::runner::{self, RunOptions};
use ekfslam_harness::source::make_source;
use ekfslam_scenario::RunConfig;

use super::statistic::Statistic;
use super::steps::StepTable;
use super::study::McError;
use super::trace::RunTrace;

/// The Rerun view of a study: per-step averages with bounds, a few runs faintly behind, and run 0 in full.
pub(crate) fn record(
    s: &RunConfig,
    filter: &dyn FilterFactory,
    sink: &rec::Sink,
    runs: usize,
    faint: &[RunTrace],
    table: &StepTable,
) -> Result<Option<PathBuf>, McError> {
    let mut r = rec::Recorder::open("ekfslam-mc", &format!("{}-mc-seed{}", s.name, s.seed), sink)?;
    r.set_recording_name(&format!(
        "{} · Monte-Carlo, {} runs · base seed {} · {}",
        s.name,
        runs,
        s.seed,
        filter.name()
    ))?;
    for st in Statistic::ALL {
        let per_dof = st.per_dof();
        // Map NEES and NIS change dof as the map grows: they are shown per dof, so one axis fits the whole run.
        let triples: Vec<Option<(f64, f64, f64)>> = table
            .column(st)
            .map(|(_, v)| {
                if per_dof {
                    v.per_dof()
                } else {
                    Some((v.mean?, v.lo?, v.hi?))
                }
            })
            .collect();
        let mean: Vec<Option<f64>> = triples.iter().map(|t| t.map(|t| t.0)).collect();
        let lo: Vec<Option<f64>> = triples.iter().map(|t| t.map(|t| t.1)).collect();
        let hi: Vec<Option<f64>> = triples.iter().map(|t| t.map(|t| t.2)).collect();
        let name = if per_dof {
            format!("{}_per_dof", st.name())
        } else {
            st.name().to_string()
        };
        r.log_mc_series(&rec::McSeries {
            name: &name,
            steps: &table.steps,
            mean: &mean,
            lo: &lo,
            hi: &hi,
            runs: Some(table.runs.as_slice()),
        })?;
        for (i, t) in faint.iter().enumerate() {
            let steps: Vec<u64> = t.rows.iter().skip(1).map(|r| r.step).collect();
            let values: Vec<Option<f64>> = t
                .rows
                .iter()
                .skip(1)
                .map(|r| {
                    st.of(r)
                        .map(|(v, d)| if per_dof { v / d as f64 } else { v })
                })
                .collect();
            r.log_mc_run(&name, i, &steps, &values)?;
        }
    }
    // How many runs each step averages: fewer at the end, where runs ended earlier (the bounds widen there).
    let alive: Vec<Option<f64>> = table.runs.iter().map(|&n| Some(n as f64)).collect();
    r.log_mc_count("runs_per_step", "runs averaged", &table.steps, &alive)?;
    // Run 0 again with the recorder, so its world, trajectory and final map are in the same recording.
    if let Some(t) = faint.first() {
        let (run, seed) = (t.row.run, t.row.seed);
        let failed = |error: runner::RunError| McError::Run { run, seed, error };
        let mut source = make_source(s, seed).map_err(|e| failed(e.into()))?;
        runner::run_filter(
            s,
            source.as_mut(),
            filter,
            (run, seed),
            RunOptions {
                max_steps: s.steps,
                recorder: Some(&mut r),
                progress: None,
            },
        )
        .map_err(failed)?;
    }
    Ok(r.finish()?)
}
