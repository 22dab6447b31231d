//! A single run's folder: `summary.json`, `steps.csv`, `scenario.toml`, optionally `timing.json` and
//! `landmarks.csv`; its figures.

use std::path::Path;

use ekfslam_eval::chi2::{BoundsMemo, DEFAULT_CONFIDENCE};
use ekfslam_results::files;
use ekfslam_results::run::{FrameScores, LandmarkRow, StepRow, Summary, TimingReport, Totals};
use plotters::style::Color;

use crate::error::ReportError;
use crate::input::{
    field_name, part, read_json_optional, read_json_with_parts, read_rows, read_rows_unless_empty,
};
use crate::map::{Landmark, MapPlot};
use crate::plot::{
    Band, ESTIMATE, Figure, Line, Panel, Panels, TRUTH, band_segments, bound_lines, quantile,
    render, segments, x_range,
};
use crate::scenario::ScenarioFile;

/// The columns of `landmarks.csv` that carry the true positions and the covariances (named in the notes when
/// the folder lacks them).
pub const LANDMARK_TRUTH_COLUMNS: [&str; 2] = [
    field_name!(LandmarkRow, true_x),
    field_name!(LandmarkRow, true_y),
];
pub const LANDMARK_COVARIANCE_COLUMNS: [&str; 3] = [
    field_name!(LandmarkRow, cov_xx),
    field_name!(LandmarkRow, cov_xy),
    field_name!(LandmarkRow, cov_yy),
];

pub struct RunData {
    pub summary: Summary,
    pub steps: Vec<StepRow>,
    pub scenario: ScenarioFile,
    pub timing: Option<TimingReport>,
    pub landmarks: Vec<Landmark>,
    /// Which file the landmark table came from.
    pub landmarks_from: &'static str,
}

impl RunData {
    pub fn read(dir: &Path) -> Result<Self, ReportError> {
        let summary: Summary = read_json_with_parts(
            &dir.join(files::SUMMARY),
            &[part::<Totals>, part::<FrameScores>],
        )?;
        let steps = read_rows(&dir.join(files::STEPS))?;
        let scenario = ScenarioFile::read(&dir.join(files::SCENARIO))?;
        let timing = read_json_optional(&dir.join(files::TIMING))?;
        let landmarks_csv = dir.join(files::LANDMARKS);
        let (mut landmarks, landmarks_from) = if landmarks_csv.exists() {
            let rows: Vec<LandmarkRow> = read_rows_unless_empty(&landmarks_csv)?;
            (landmarks_from_rows(&rows), files::LANDMARKS)
        } else {
            (landmarks_from_summary(&summary), files::SUMMARY)
        };
        if let Some(world) = &scenario.world {
            add_listed_truth(&mut landmarks, &world.landmarks);
        }
        Ok(Self {
            summary,
            steps,
            scenario,
            timing,
            landmarks,
            landmarks_from,
        })
    }

    /// True when `steps.csv` has a true pose on some step (not so for data sets without ground truth).
    pub fn has_trajectory_truth(&self) -> bool {
        self.steps.iter().any(|r| r.true_x.is_some())
    }
}

/// Fills in the true positions that the scenario lists, where the landmark file has none; a listed landmark that
/// was never mapped is shown as truth only.
pub(crate) fn add_listed_truth(landmarks: &mut Vec<Landmark>, listed: &[(u64, [f64; 2])]) {
    for &(id, p) in listed {
        match landmarks.iter_mut().find(|l| l.id == id) {
            Some(l) => {
                l.truth.get_or_insert(p);
            }
            None => landmarks.push(Landmark {
                id,
                estimate: None,
                truth: Some(p),
                cov: None,
                error_m: None,
            }),
        }
    }
}

/// The final map as `summary.json` has it: estimates and their distance to the truth, without truth or
/// covariance.
fn landmarks_from_summary(summary: &Summary) -> Vec<Landmark> {
    summary
        .totals
        .landmarks
        .iter()
        .map(|l| Landmark {
            id: l.id,
            estimate: Some([l.x, l.y]),
            truth: None,
            cov: None,
            error_m: l.error_m,
        })
        .collect()
}

/// The final map as `landmarks.csv` has it: estimates, truth where known, covariances.
pub(crate) fn landmarks_from_rows(rows: &[LandmarkRow]) -> Vec<Landmark> {
    rows.iter()
        .map(|r| {
            let truth = r.true_x.zip(r.true_y).map(|(x, y)| [x, y]);
            let estimate = [r.est_x, r.est_y];
            Landmark {
                id: r.id,
                estimate: Some(estimate),
                truth,
                cov: Some([r.cov_xx, r.cov_xy, r.cov_yy]),
                error_m: truth.map(|t| (t[0] - estimate[0]).hypot(t[1] - estimate[1])),
            }
        })
        .collect()
}

/// The two-sided χ² interval of a `dof`-dof statistic of a single run at the default confidence; none without
/// dof.
fn bounds(memo: &mut BoundsMemo, dof: usize) -> Option<(f64, f64)> {
    (dof > 0)
        .then(|| memo.get(dof, 1))
        .filter(|(lo, hi)| lo.is_finite() && hi.is_finite())
}

/// A NEES/NIS panel of a single run: the value, and its per-step χ² interval as two red lines.
fn nees_panel(
    title: &str,
    steps: &[f64],
    value: &[Option<f64>],
    dof: &[usize],
    per_dof: bool,
    memo: &mut BoundsMemo,
) -> Panel {
    let n = value.len();
    let mut lo = vec![None; n];
    let mut hi = vec![None; n];
    let mut v = vec![None; n];
    for i in 0..n {
        let Some(x) = value[i] else {
            continue;
        };
        let Some((a, b)) = bounds(memo, dof[i]) else {
            continue;
        };
        let scale = if per_dof { dof[i] as f64 } else { 1.0 };
        (v[i], lo[i], hi[i]) = (Some(x / scale), Some(a / scale), Some(b / scale));
    }
    let top_bound = hi.iter().flatten().copied().fold(0.0, f64::max);
    let top = (1.3 * top_bound)
        .max(quantile(v.iter().flatten().copied(), 0.99).unwrap_or(0.0))
        .max(1e-9);
    let range = (0.0, top);
    let pct = (DEFAULT_CONFIDENCE * 100.0).round();
    let [lower, upper] = bound_lines(
        format!("χ² {pct} % interval"),
        segments(steps, &lo, range),
        segments(steps, &hi, range),
    );
    Panel {
        title: title.to_string(),
        y_label: if per_dof {
            "per dof".into()
        } else {
            "NEES".into()
        },
        y_range: range,
        bands: Vec::new(),
        lines: vec![
            lower,
            upper,
            Line {
                label: "this run".into(),
                segments: segments(steps, &v, range),
                color: ESTIMATE,
                width: 2,
                dashed: false,
            },
        ],
        shaded: None,
        log_y: false,
    }
}

/// Figures of a run, in report order, and notes on what could not be drawn.
pub fn figures(run: &RunData) -> Result<(Vec<Figure>, Vec<String>), ReportError> {
    let t = &run.steps;
    let column =
        |get: fn(&StepRow) -> Option<f64>| -> Vec<Option<f64>> { t.iter().map(get).collect() };
    let step: Vec<f64> = t.iter().map(|r| r.step as f64).collect();
    let est_x: Vec<f64> = t.iter().map(|r| r.est_x).collect();
    let est_y: Vec<f64> = t.iter().map(|r| r.est_y).collect();
    let (true_x, true_y) = (column(|r| r.true_x), column(|r| r.true_y));
    let has_truth = run.has_trajectory_truth();
    let mut figs = Vec::new();
    let mut notes = Vec::new();

    let unbounded = (f64::NEG_INFINITY, f64::INFINITY);
    let est_path = Line {
        label: "estimate".into(),
        segments: segments(
            &est_x,
            &est_y.iter().copied().map(Some).collect::<Vec<_>>(),
            unbounded,
        ),
        color: ESTIMATE,
        width: 2,
        dashed: false,
    };
    let true_path = || {
        let xy: Vec<(f64, f64)> = true_x
            .iter()
            .zip(&true_y)
            .filter_map(|(x, y)| Some(((*x)?, (*y)?)))
            .collect();
        let (xs, ys): (Vec<f64>, Vec<Option<f64>>) =
            xy.into_iter().map(|(x, y)| (x, Some(y))).unzip();
        Line {
            label: "truth".into(),
            segments: segments(&xs, &ys, unbounded),
            color: TRUTH,
            width: 2,
            dashed: false,
        }
    };

    // Map.
    let n_truth = run.landmarks.iter().filter(|l| l.truth.is_some()).count();
    let n_cov = run.landmarks.iter().filter(|l| l.cov.is_some()).count();
    if n_truth == 0 {
        notes.push(format!(
            "The map has no true landmark positions: {} gives only each estimate's distance to the truth, and \
             {} lists them only for `{} = \"{}\"`. {} (columns {}) should carry them.",
            run.landmarks_from,
            files::SCENARIO,
            crate::keys::scenario::LAYOUT,
            crate::keys::scenario::LIST,
            files::LANDMARKS,
            LANDMARK_TRUTH_COLUMNS.join(", ")
        ));
    }
    if n_cov == 0 {
        notes.push(format!(
            "No 95 % ellipses: no result file carries the landmarks' covariances; {} (columns {}) should.",
            files::LANDMARKS,
            LANDMARK_COVARIANCE_COLUMNS.join(", ")
        ));
    }
    let map = MapPlot {
        title: "map: landmarks".into(),
        paths: Vec::new(),
        landmarks: run.landmarks.clone(),
        landmarks_as_context: false,
        world: run.scenario.world.clone(),
    };
    figs.push(render(
        "map",
        "Map",
        format!(
            "{} estimated landmarks (dots, labelled by id) from {}{}{}.",
            run.landmarks
                .iter()
                .filter(|l| l.estimate.is_some())
                .count(),
            run.landmarks_from,
            if n_truth > 0 {
                format!(", {n_truth} true positions (crosses)")
            } else {
                String::new()
            },
            if n_cov > 0 {
                format!(
                    ", 95 % ellipses (k = √χ²₂(0.95) ≈ {:.4})",
                    crate::map::ellipse_scale_95()
                )
            } else {
                String::new()
            },
        ),
        &map,
    )?);

    // Trajectories.
    let mut paths = Vec::new();
    if has_truth {
        paths.push(true_path());
    } else {
        notes.push(format!(
            "No true trajectory in {} (a data set without ground truth): no errors, no NEES.",
            files::STEPS
        ));
    }
    paths.push(est_path);
    let traj = MapPlot {
        title: "trajectories".into(),
        paths,
        landmarks: run.landmarks.clone(),
        landmarks_as_context: true,
        world: run.scenario.world.clone(),
    };
    figs.push(render(
        "trajectories",
        "Trajectories",
        if has_truth {
            "True (black) and estimated (blue) robot positions, estimated landmarks in grey."
        } else {
            "Estimated robot positions (blue), estimated landmarks in grey; the data set has no true trajectory."
        },
        &traj,
    )?);

    // Errors with ±2σ.
    if has_truth {
        let heading_error = column(|r| r.heading_error);
        let sigma = |get: fn(&StepRow) -> f64| -> Vec<Option<f64>> {
            t.iter().map(|r| Some(get(r))).collect()
        };
        let diff = |est: &[f64], truth: &[Option<f64>]| -> Vec<Option<f64>> {
            est.iter()
                .zip(truth)
                .map(|(e, t)| t.map(|t| e - t))
                .collect()
        };
        let panels = [
            ("x error", "m", diff(&est_x, &true_x), sigma(|r| r.sigma_x)),
            ("y error", "m", diff(&est_y, &true_y), sigma(|r| r.sigma_y)),
            (
                "heading error",
                "rad",
                heading_error,
                sigma(|r| r.sigma_theta),
            ),
        ]
        .into_iter()
        .map(|(title, unit, err, sigma)| error_panel(title, unit, &step, &err, &sigma))
        .collect();
        figs.push(render(
            "pose_error",
            "Pose error",
            format!(
                "Estimate minus truth (heading wrapped to (−π, π]) with the filter's ±2σ band (σ from {}). \
                 Values beyond the axes are clipped to them.",
                files::STEPS
            ),
            &Panels {
                x_label: "step".into(),
                x_range: x_range(&step),
                panels,
            },
        )?);
    }

    // Consistency.
    let mut memo = BoundsMemo::new(DEFAULT_CONFIDENCE);
    let dof = |get: fn(&StepRow) -> usize| -> Vec<usize> { t.iter().map(get).collect() };
    let candidates = [
        (
            "pose NEES (3 dof)",
            column(|r| r.pose_nees),
            vec![3; t.len()],
            false,
        ),
        (
            "position NEES (2 dof)",
            column(|r| r.position_nees),
            vec![2; t.len()],
            false,
        ),
        (
            "map NEES per dof",
            column(|r| r.map_nees),
            dof(|r| r.map_dof),
            true,
        ),
        (
            "NIS per dof (all observations of a step stacked)",
            column(|r| r.nis),
            dof(|r| r.nis_dof),
            true,
        ),
    ];
    let mut panels = Vec::new();
    for (title, value, dof, per_dof) in candidates {
        if value.iter().any(Option::is_some) {
            panels.push(nees_panel(title, &step, &value, &dof, per_dof, &mut memo));
        } else if has_truth || per_dof {
            // Without a true trajectory there is no pose NEES; the note above says so once.
            notes.push(format!(
                "No {title} in {}: that panel is left out.",
                files::STEPS
            ));
        }
    }
    if !panels.is_empty() {
        figs.push(render(
            "consistency",
            "NEES and NIS",
            format!(
                "Per step, against the two-sided χ² {} % interval of its dof (red). A single run has no verdict; \
                 about {:.0} % of the steps should fall outside by chance. Values above the top are clipped.",
                (DEFAULT_CONFIDENCE * 100.0).round(),
                (1.0 - DEFAULT_CONFIDENCE) * 100.0
            ),
            &Panels {
                x_label: "step".into(),
                x_range: x_range(&step),
                panels,
            },
        )?);
    }
    Ok((figs, notes))
}

fn error_panel(
    title: &str,
    unit: &str,
    step: &[f64],
    err: &[Option<f64>],
    sigma: &[Option<f64>],
) -> Panel {
    let two_sigma: Vec<Option<f64>> = sigma.iter().map(|s| s.map(|s| 2.0 * s)).collect();
    let minus: Vec<Option<f64>> = two_sigma.iter().map(|s| s.map(|s| -s)).collect();
    let top = quantile(two_sigma.iter().flatten().copied(), 1.0)
        .unwrap_or(0.0)
        .max(quantile(err.iter().flatten().map(|e| e.abs()), 0.995).unwrap_or(0.0))
        * 1.15;
    let top = if top > 0.0 { top } else { 1.0 };
    let range = (-top, top);
    Panel {
        title: title.to_string(),
        y_label: unit.to_string(),
        y_range: range,
        bands: vec![Band {
            label: "±2σ".into(),
            segments: band_segments(step, &minus, &two_sigma, range),
            color: ESTIMATE.mix(0.18),
        }],
        lines: vec![Line {
            label: "error".into(),
            segments: segments(step, err, range),
            color: ESTIMATE,
            width: 2,
            dashed: false,
        }],
        shaded: None,
        log_y: false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_run_bounds_are_the_two_sided_95_percent_chi2_quantiles() {
        let mut memo = BoundsMemo::new(DEFAULT_CONFIDENCE);
        // Tables of the χ² distribution: 3 dof 0.216 / 9.348, 2 dof 0.0506 / 7.378, 10 dof 3.247 / 20.483.
        for (dof, lo, hi) in [
            (3, 0.2158, 9.3484),
            (2, 0.05064, 7.3778),
            (10, 3.2470, 20.4832),
        ] {
            let (a, c) = bounds(&mut memo, dof).unwrap();
            assert!(
                (a - lo).abs() < 1e-3 * lo && (c - hi).abs() < 1e-4 * hi,
                "{dof}: ({a}, {c})"
            );
        }
        assert_eq!(bounds(&mut memo, 0), None, "no dof, no bound");
    }

    #[test]
    fn a_panel_divides_by_the_dof_only_when_asked() {
        let steps = [1.0, 2.0];
        let value = [Some(4.0), Some(8.0)];
        let dof = [2, 4];
        let memo = || BoundsMemo::new(DEFAULT_CONFIDENCE);
        let p = nees_panel("t", &steps, &value, &dof, true, &mut memo());
        let run = &p.lines[2].segments[0];
        assert_eq!(run, &vec![(1.0, 2.0), (2.0, 2.0)]);
        let p = nees_panel("t", &steps, &value, &dof, false, &mut memo());
        assert_eq!(&p.lines[2].segments[0], &vec![(1.0, 4.0), (2.0, 8.0)]);
    }
}
