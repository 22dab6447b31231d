//! A Monte-Carlo folder: `mc_summary.json`, `mc_steps.csv`, `scenario.toml`, optionally `mc_timing.json`; its figures.

use std::path::Path;

use ekfslam_results::files;
use ekfslam_results::mc::{McStepRow, McSummary, McTiming, Statistic};
use plotters::style::Color;

use crate::error::ReportError;
use crate::html::format_number;
use crate::input::{Column, column, read_json, read_json_optional, read_rows};
use crate::keys::statistic_title;
use crate::plot::{
    Band, ESTIMATE, Figure, Line, MEDIAN, Panel, Panels, band_segments, bound_lines, quantile,
    render, segments, x_range,
};
use crate::scenario::ScenarioFile;

pub struct McData {
    pub summary: McSummary,
    pub steps: Vec<McStepRow>,
    pub scenario: ScenarioFile,
    pub timing: Option<McTiming>,
}

impl McData {
    pub fn read(dir: &Path) -> Result<Self, ReportError> {
        Ok(Self {
            summary: read_json(&dir.join(files::MC_SUMMARY))?,
            steps: read_rows(&dir.join(files::MC_STEPS))?,
            scenario: ScenarioFile::read(&dir.join(files::SCENARIO))?,
            timing: read_json_optional(&dir.join(files::MC_TIMING))?,
        })
    }
}

/// The columns of a steps file of a study (`mc_steps.csv`, a comparison's `compare_steps_<filter>.csv`) that the
/// figures draw besides the statistics.
pub const STEP: Column<McStepRow, u64> = column!(McStepRow, step);
pub const RUNS: Column<McStepRow, usize> = column!(McStepRow, runs);
pub const POSITION_RMSE: Column<McStepRow, Option<f64>> = column!(McStepRow, position_rmse_m);
pub const HEADING_RMSE: Column<McStepRow, Option<f64>> = column!(McStepRow, heading_rmse_rad);

/// The columns of one statistic in a steps file of a study: per step, the mean over the runs, the total dof over
/// the runs, the bounds of the mean, and quantiles over the runs in the unit of the mean (exact or sketched:
/// `quantiles` in `mc_summary.json`), which older files lack.
pub struct StatisticColumns {
    pub statistic: Statistic,
    pub mean: Column<McStepRow, Option<f64>>,
    pub dof: Column<McStepRow, usize>,
    pub lo: Column<McStepRow, Option<f64>>,
    pub hi: Column<McStepRow, Option<f64>>,
    pub median: Column<McStepRow, Option<f64>>,
    pub p05: Column<McStepRow, Option<f64>>,
    pub p95: Column<McStepRow, Option<f64>>,
}

impl StatisticColumns {
    pub fn title(&self) -> &'static str {
        statistic_title(self.statistic)
    }

    /// Plot per degree of freedom (the dof changes along the run: the map grows, the observations vary).
    pub fn per_dof(&self) -> bool {
        self.statistic.per_dof()
    }

    /// Only steps with an update have a value (the NIS): drawn joined across the steps without one, which a single
    /// run of a data set has more of than steps with.
    pub fn sparse(&self) -> bool {
        self.statistic == Statistic::Nis
    }
}

macro_rules! statistic_columns {
    ($statistic:ident: $mean:ident, $dof:ident, $lo:ident, $hi:ident, $median:ident, $p05:ident, $p95:ident) => {
        StatisticColumns {
            statistic: Statistic::$statistic,
            mean: column!(McStepRow, $mean),
            dof: column!(McStepRow, $dof),
            lo: column!(McStepRow, $lo),
            hi: column!(McStepRow, $hi),
            median: column!(McStepRow, $median),
            p05: column!(McStepRow, $p05),
            p95: column!(McStepRow, $p95),
        }
    };
}

/// Every statistic, in the order of the panels.
pub const STATISTICS: [StatisticColumns; 4] = [
    statistic_columns!(PoseNees: pose_mean, pose_dof, pose_lo, pose_hi, pose_median, pose_p05, pose_p95),
    statistic_columns!(PositionNees: position_mean, position_dof, position_lo, position_hi, position_median,
        position_p05, position_p95),
    statistic_columns!(MapNees: map_mean, map_dof, map_lo, map_hi, map_median, map_p05, map_p95),
    statistic_columns!(Nis: nis_mean, nis_dof, nis_lo, nis_hi, nis_median, nis_p05, nis_p95),
];

/// Turns a column of `mc_steps.csv` (or a comparison's steps file) into per-dof values when `per_dof`, else leaves
/// it as it is. The files hold the mean over runs of each run's statistic and the total dof over the runs, so
/// dof / runs is the mean dof of one run, which turns a mean and its bounds into per-dof values.
pub(crate) fn per_dof_scale(
    per_dof: bool,
    dof: &[usize],
    runs: &[f64],
) -> impl Fn(Vec<Option<f64>>) -> Vec<Option<f64>> + use<> {
    let per_run_dof: Vec<Option<f64>> = dof
        .iter()
        .zip(runs)
        .map(|(&d, &r)| (d > 0 && r > 0.0).then(|| d as f64 / r))
        .collect();
    move |v| {
        if !per_dof {
            return v;
        }
        v.iter()
            .zip(&per_run_dof)
            .map(|(x, d)| Some((*x)? / (*d)?))
            .collect()
    }
}

/// The x intervals (half a step either side) of the steps averaged over fewer runs than the study's.
pub(crate) fn fewer_runs(step: &[f64], runs: &[f64], total: f64) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    for (&s, &r) in step.iter().zip(runs) {
        if r < total {
            match out.last_mut() {
                Some(last) if (s - 0.5 - last.1).abs() < 1e-9 => last.1 = s + 0.5,
                _ => out.push((s - 0.5, s + 0.5)),
            }
        }
    }
    out
}

/// The sentence under the summary saying which steps average over fewer runs than the study's `total`.
pub fn fewer_runs_sentence(step: &[f64], runs: &[f64], total: f64) -> String {
    let total_text = format_number(total);
    let fewer: Vec<(f64, f64)> = step
        .iter()
        .zip(runs)
        .filter(|&(_, &r)| r < total)
        .map(|(&s, &r)| (s, r))
        .collect();
    let (Some(first), Some(last)) = (fewer.first(), fewer.last()) else {
        return if total == 1.0 {
            "One run: every step shows that run's value, not an average.".to_string()
        } else {
            format!("Every step averages all {total_text} runs.")
        };
    };
    let least = fewer.iter().map(|f| f.1).fold(f64::INFINITY, f64::min);
    let which = if fewer.len() == 1 {
        format!("Step {}", format_number(first.0))
    } else if last.0 - first.0 + 1.0 == fewer.len() as f64 {
        format!(
            "Steps {}–{} ({} of {})",
            format_number(first.0),
            format_number(last.0),
            fewer.len(),
            step.len()
        )
    } else {
        format!(
            "{} of the {} steps, from step {} to {},",
            fewer.len(),
            step.len(),
            format_number(first.0),
            format_number(last.0)
        )
    };
    let verb = if fewer.len() == 1 {
        "averages"
    } else {
        "average"
    };
    format!(
        "{which} {verb} over fewer than the study's {total_text} runs (as few as {}; column `{}` of the steps \
         file), because runs end at different steps. They are shaded grey in the figures; their bounds are those \
         of the runs present, hence wider.",
        format_number(least),
        RUNS.name
    )
}

/// [`fewer_runs_sentence`] for a study.
pub fn runs_note(mc: &McData) -> String {
    fewer_runs_sentence(
        &steps_of(&mc.steps),
        &runs_of(&mc.steps),
        mc.summary.runs as f64,
    )
}

/// The steps of a steps file, for the x axis.
pub(crate) fn steps_of(rows: &[McStepRow]) -> Vec<f64> {
    STEP.of(rows).into_iter().map(|s| s as f64).collect()
}

/// The runs averaged at each step.
pub(crate) fn runs_of(rows: &[McStepRow]) -> Vec<f64> {
    RUNS.of(rows).into_iter().map(|r| r as f64).collect()
}

/// Figures of a study, in report order, and notes on what could not be drawn.
pub fn figures(mc: &McData) -> Result<(Vec<Figure>, Vec<String>), ReportError> {
    let t = &mc.steps;
    let step = steps_of(t);
    let runs = runs_of(t);
    let total = mc.summary.runs as f64;
    let pct = format!("χ² {:.0} %", mc.summary.confidence * 100.0);
    let shaded = fewer_runs(&step, &runs, total);
    let shade = (!shaded.is_empty()).then(|| (format!("fewer than {total} runs"), shaded.clone()));
    let mut notes = Vec::new();
    let mut figs = Vec::new();

    let mut missing_spread = Vec::new();
    let mut panels = Vec::new();
    // A column an older file lacks reads as empty at every step.
    let present = |c: &Column<McStepRow, Option<f64>>| t.iter().any(|r| (c.get)(r).is_some());
    for s in &STATISTICS {
        let mean = s.mean.of(t);
        if !mean.iter().any(Option::is_some) {
            notes.push(format!(
                "No {} in {}: that panel is left out.",
                s.title(),
                files::MC_STEPS
            ));
            continue;
        }
        let scale = per_dof_scale(s.per_dof(), &s.dof.of(t), &runs);
        let (mean, lo, hi) = (scale(mean), scale(s.lo.of(t)), scale(s.hi.of(t)));
        let median = present(&s.median).then(|| scale(s.median.of(t)));
        let spread =
            (present(&s.p05) && present(&s.p95)).then(|| (scale(s.p05.of(t)), scale(s.p95.of(t))));
        if median.is_none() || spread.is_none() {
            missing_spread.push(s);
        }
        let top_bound = hi.iter().flatten().copied().fold(0.0, f64::max);
        let top = (1.25 * top_bound)
            .max(quantile(mean.iter().flatten().copied(), 0.99).unwrap_or(0.0))
            .max(quantile(median.iter().flatten().flatten().copied(), 0.99).unwrap_or(0.0))
            .max(1e-9);
        let range = (0.0, top);
        let mut lines = Vec::from(bound_lines(
            format!("{pct} bounds"),
            segments(&step, &lo, range),
            segments(&step, &hi, range),
        ));
        if let Some(median) = &median {
            lines.push(Line {
                label: "median of the runs".into(),
                segments: segments(&step, median, range),
                color: MEDIAN,
                width: 1,
                dashed: true,
            });
        }
        lines.push(Line {
            label: "mean of the runs".into(),
            segments: segments(&step, &mean, range),
            color: ESTIMATE,
            width: 3,
            dashed: false,
        });
        panels.push(Panel {
            title: s.title().to_string(),
            y_label: if s.per_dof() {
                "per dof".into()
            } else {
                "NEES".into()
            },
            y_range: range,
            bands: spread
                .map(|(p05, p95)| Band {
                    label: "inner 90 % of runs".into(),
                    segments: band_segments(&step, &p05, &p95, range),
                    color: ESTIMATE.mix(0.2),
                })
                .into_iter()
                .collect(),
            lines,
            shaded: shade.clone(),
            log_y: false,
        });
    }
    if !missing_spread.is_empty() {
        let cols: Vec<String> = missing_spread
            .iter()
            .map(|s| format!("{}, {}, {}", s.median.name, s.p05.name, s.p95.name))
            .collect();
        notes.push(format!(
            "No median (dashed) and no band of the inner 90 % of runs: {} carries only the mean over runs. \
             It would need the columns {} (per step, over the runs, in the unit of the mean).",
            files::MC_STEPS,
            cols.join("; ")
        ));
    }
    if !panels.is_empty() {
        figs.push(render(
            "consistency",
            "NEES and NIS across runs",
            format!(
                "Per step, the mean over the runs (bold) between its two-sided {pct} bounds (red){}. Steps \
                 averaged over fewer runs than the study's are shaded: runs end at different steps, so the \
                 bounds widen there. Values above the top are clipped.",
                if missing_spread.is_empty() { ", the median dashed, the inner 90 % of runs as a band" } else { "" }
            ),
            &Panels {
                x_label: "step".into(),
                x_range: x_range(&step),
                panels,
            },
        )?);
    }

    let mut panels = Vec::new();
    for (c, title, unit) in [
        (POSITION_RMSE, "position RMSE across runs", "m"),
        (HEADING_RMSE, "heading RMSE across runs", "rad"),
    ] {
        let v = c.of(t);
        if !v.iter().any(Option::is_some) {
            notes.push(format!("No {} in {}.", c.name, files::MC_STEPS));
            continue;
        }
        let top = quantile(v.iter().flatten().copied(), 1.0)
            .unwrap_or(1.0)
            .max(1e-12)
            * 1.1;
        panels.push(Panel {
            title: title.into(),
            y_label: unit.into(),
            y_range: (0.0, top),
            bands: Vec::new(),
            lines: vec![Line {
                label: "RMSE".into(),
                segments: segments(&step, &v, (0.0, top)),
                color: ESTIMATE,
                width: 2,
                dashed: false,
            }],
            shaded: shade.clone(),
            log_y: false,
        });
    }
    let runs_opt: Vec<Option<f64>> = runs.iter().copied().map(Some).collect();
    panels.push(Panel {
        title: "runs averaged at each step".into(),
        y_label: "runs".into(),
        y_range: (0.0, total * 1.1),
        bands: Vec::new(),
        lines: vec![Line {
            label: "runs".into(),
            segments: segments(&step, &runs_opt, (0.0, total * 1.1)),
            color: ESTIMATE,
            width: 2,
            dashed: false,
        }],
        shaded: shade.clone(),
        log_y: false,
    });
    figs.push(render(
        "errors",
        "Errors across runs",
        "Root mean square over the runs of the position and heading errors, and how many runs each step averages.",
        &Panels {
            x_label: "step".into(),
            x_range: x_range(&step),
            panels,
        },
    )?);
    Ok((figs, notes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_with_fewer_runs_are_merged_into_intervals() {
        let step = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let runs = [20.0, 19.0, 18.0, 20.0, 3.0, 2.0];
        assert_eq!(fewer_runs(&step, &runs, 20.0), vec![(1.5, 3.5), (4.5, 6.5)]);
        assert!(fewer_runs(&step, &[20.0; 6], 20.0).is_empty());
    }

    #[test]
    fn the_sentence_names_the_steps_with_fewer_runs_and_the_fewest() {
        let step = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let s = fewer_runs_sentence(&step, &[20.0, 20.0, 20.0, 20.0, 3.0, 2.0], 20.0);
        assert!(
            s.starts_with(
                "Steps 5–6 (2 of 6) average over fewer than the study's 20 runs (as few as 2;"
            ),
            "{s}"
        );
        let s = fewer_runs_sentence(&step, &[20.0, 19.0, 20.0, 20.0, 20.0, 2.0], 20.0);
        assert!(
            s.starts_with("2 of the 6 steps, from step 2 to 6, average"),
            "{s}"
        );
        let s = fewer_runs_sentence(&step, &[20.0, 20.0, 20.0, 20.0, 20.0, 7.0], 20.0);
        assert!(s.starts_with("Step 6 averages over fewer"), "{s}");
        assert_eq!(
            fewer_runs_sentence(&step, &[20.0; 6], 20.0),
            "Every step averages all 20 runs."
        );
    }
}
