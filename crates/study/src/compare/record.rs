//! The Rerun view of a comparison.

use std::path::PathBuf;

use ekfslam_harness::recorder as rec;
use ekfslam_scenario::RunConfig;

use super::{CompareError, FilterRuns};
use crate::mc::{McSummary, Statistic, StepTable};

/// The recording: per statistic one plot shared by every filter (its M-run average in the filter's colour, under
/// `plots/mc/<statistic>/filters/<filter>`, with the bounds), and the world with each filter's trajectory and final
/// map of run 0 beside the truth (`world/compare/<filter>`).
pub(crate) fn record(
    cfg: &RunConfig,
    sink: &rec::Sink,
    world: &rec::WorldView,
    filters: &[FilterRuns],
    judged: &[(StepTable, McSummary)],
) -> Result<Option<PathBuf>, CompareError> {
    let mut r = rec::Recorder::open(
        "ekfslam-compare",
        &format!("{}-compare-seed{}", cfg.name, cfg.seed),
        sink,
    )?;
    let names: Vec<&str> = filters.iter().map(|f| f.name.as_str()).collect();
    r.set_recording_name(&format!(
        "{} · compare {} · {} runs · base seed {}",
        cfg.name,
        names.join(", "),
        filters.first().map_or(0, |f| f.traces.len()),
        cfg.seed
    ))?;
    let boundary = if cfg.sim().is_some() {
        rec::Boundary::Walls
    } else {
        rec::Boundary::Extent
    };
    r.log_world_with(world, boundary)?;
    for st in Statistic::ALL {
        // Map NEES and NIS change dof as the map grows: shown per dof, as `mc` shows them.
        let per_dof = matches!(st, Statistic::MapNees | Statistic::Nis);
        let name = if per_dof {
            format!("{}_per_dof", st.name())
        } else {
            st.name().to_string()
        };
        for (index, (f, (table, _))) in filters.iter().zip(judged).enumerate() {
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
            let part = |k: usize| -> Vec<Option<f64>> {
                triples
                    .iter()
                    .map(|t| t.map(|t| [t.0, t.1, t.2][k]))
                    .collect()
            };
            // Every filter sees the same sightings, so the dof (and the bounds) are the same: drawn once.
            if index == 0 {
                r.log_mc_bounds(&name, &table.steps, &part(1), &part(2))?;
                // The steps some runs did not reach are marked once, on the upper bound (it widens there).
                r.log_fewer_runs(&name, &table.steps, &part(2), &table.runs)?;
            }
            r.log_compare_series(&rec::CompareSeries {
                name: &name,
                filter: &f.name,
                index,
                steps: &table.steps,
                mean: &part(0),
            })?;
        }
    }
    if let Some(first) = filters.first().and_then(|f| f.traces.first()) {
        let truth: Vec<[f64; 2]> = first
            .rows
            .iter()
            .filter_map(|row| row.true_pose().map(|p| [p[0], p[1]]))
            .collect();
        r.log_compare_truth(&truth)?;
    }
    for (index, f) in filters.iter().enumerate() {
        let (Some(trace), Some(extras)) = (f.traces.first(), f.extras.first()) else {
            continue;
        };
        let trajectory: Vec<[f64; 2]> = trace
            .rows
            .iter()
            .map(|row| {
                let p = row.est_pose();
                [p[0], p[1]]
            })
            .collect();
        r.log_compare_map(&rec::CompareMap {
            filter: &f.name,
            index,
            trajectory: &trajectory,
            landmarks: &extras.map,
        })?;
    }
    Ok(r.finish()?)
}
