//! A single run's folder: `summary.json`, `steps.csv`, `scenario.toml`, optionally `timing.json` and
//! `landmarks.csv`; its figures.

use std::collections::BTreeMap;
use std::path::Path;

use plotters::style::Color;
use statrs::distribution::{ChiSquared, ContinuousCDF};

use crate::error::{Problem, ReportError};
use crate::input::{Json, ScenarioFile, Table, number};
use crate::keys::{self, steps as col};
use crate::map::{Landmark, MapPlot};
use crate::plot::{
    Band, ESTIMATE, Figure, Line, Panel, Panels, TRUTH, band_segments, bound_lines, quantile,
    render, segments, x_range,
};

/// Confidence of the per-step χ² intervals drawn for a single run (a run's files carry none).
pub const CONFIDENCE: f64 = 0.95;

pub struct RunData {
    pub summary: Json,
    pub steps: Table,
    pub scenario: ScenarioFile,
    pub timing: Option<Json>,
    pub landmarks: Vec<Landmark>,
    /// Which file the landmark table came from.
    pub landmarks_from: &'static str,
}

impl RunData {
    pub fn read(dir: &Path) -> Result<Self, ReportError> {
        let summary = Json::read(&dir.join(keys::SUMMARY))?;
        summary.required_str(keys::summary::SCENARIO)?;
        let steps = Table::read(&dir.join(keys::STEPS))?;
        for c in [col::STEP, col::EST_X, col::EST_Y] {
            steps.required(c)?;
        }
        let scenario = ScenarioFile::read(&dir.join(keys::SCENARIO))?;
        let timing = Json::read_optional(&dir.join(keys::TIMING))?;
        let (landmarks, landmarks_from) = match Table::read_optional(&dir.join(keys::LANDMARKS))? {
            Some(table) => (landmarks_from_csv(&table)?, keys::LANDMARKS),
            None => (landmarks_from_summary(&summary)?, keys::SUMMARY),
        };
        let mut landmarks = landmarks;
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
    pub fn has_trajectory_truth(&self) -> Result<bool, ReportError> {
        Ok(self
            .steps
            .column(col::TRUE_X)?
            .is_some_and(|v| v.iter().any(Option::is_some)))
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

fn landmarks_from_summary(summary: &Json) -> Result<Vec<Landmark>, ReportError> {
    let key = keys::summary::LANDMARKS;
    let Some(items) = summary.array(key)? else {
        return Ok(Vec::new());
    };
    items
        .iter()
        .enumerate()
        .map(|(i, item)| {
            let field = |name: &str| -> Result<Option<f64>, ReportError> {
                let at = || format!("{key}[{i}].{name}");
                match item.get(name).filter(|v| !v.is_null()) {
                    None => Ok(None),
                    Some(v) => number(v).map(Some).map_err(|p| summary.error(&at(), p)),
                }
            };
            let required = |name: &str| {
                field(name)?
                    .ok_or_else(|| summary.error(&format!("{key}[{i}].{name}"), Problem::Missing))
            };
            Ok(Landmark {
                id: as_id(required(keys::summary::LANDMARK_ID)?)
                    .ok_or_else(|| summary.error(&format!("{key}[{i}].id"), not_an_id(item)))?,
                estimate: Some([
                    required(keys::summary::LANDMARK_X)?,
                    required(keys::summary::LANDMARK_Y)?,
                ]),
                truth: None,
                cov: None,
                error_m: field(keys::summary::LANDMARK_ERROR)?,
            })
        })
        .collect()
}

fn not_an_id(item: &serde_json::Value) -> Problem {
    Problem::WrongType {
        expected: "a non-negative integer id",
        found: item
            .get(keys::summary::LANDMARK_ID)
            .map_or_else(String::new, |v| v.to_string()),
    }
}

fn as_id(x: f64) -> Option<u64> {
    (x >= 0.0 && x.fract() == 0.0 && x < 2f64.powi(53)).then_some(x as u64)
}

pub(crate) fn landmarks_from_csv(table: &Table) -> Result<Vec<Landmark>, ReportError> {
    use keys::landmarks as k;
    let ids = table.required(k::ID)?;
    let get = |c: &str| -> Result<Vec<Option<f64>>, ReportError> {
        Ok(table.column(c)?.unwrap_or_else(|| vec![None; table.len()]))
    };
    let (tx, ty, ex, ey) = (
        get(k::TRUE_X)?,
        get(k::TRUE_Y)?,
        get(k::EST_X)?,
        get(k::EST_Y)?,
    );
    let (cxx, cxy, cyy) = (get(k::COV_XX)?, get(k::COV_XY)?, get(k::COV_YY)?);
    ids.iter()
        .enumerate()
        .map(|(i, &id)| {
            let id = as_id(id).ok_or_else(|| ReportError::Cell {
                path: table.path.clone(),
                line: table.line(i),
                column: k::ID.to_string(),
                problem: Problem::WrongType {
                    expected: "a non-negative integer id",
                    found: id.to_string(),
                },
            })?;
            let pair = |a: Option<f64>, b: Option<f64>| Some([a?, b?]);
            let truth = pair(tx[i], ty[i]);
            let estimate = pair(ex[i], ey[i]);
            let error_m = truth
                .zip(estimate)
                .map(|(t, e)| (t[0] - e[0]).hypot(t[1] - e[1]));
            Ok(Landmark {
                id,
                estimate,
                truth,
                cov: (|| Some([cxx[i]?, cxy[i]?, cyy[i]?]))(),
                error_m,
            })
        })
        .collect()
}

/// Two-sided χ² interval of a d-dof NEES at the report's confidence, divided by `scale`.
struct Bounds {
    cache: BTreeMap<u64, (f64, f64)>,
}

impl Bounds {
    fn new() -> Self {
        Self {
            cache: BTreeMap::new(),
        }
    }

    fn get(&mut self, dof: f64) -> Option<(f64, f64)> {
        let d = as_id(dof).filter(|&d| d > 0)?;
        let alpha = 1.0 - CONFIDENCE;
        Some(
            *self
                .cache
                .entry(d)
                .or_insert_with(|| match ChiSquared::new(d as f64) {
                    Ok(chi2) => (
                        chi2.inverse_cdf(alpha / 2.0),
                        chi2.inverse_cdf(1.0 - alpha / 2.0),
                    ),
                    Err(_) => (f64::NAN, f64::NAN),
                }),
        )
        .filter(|(lo, hi)| lo.is_finite() && hi.is_finite())
    }
}

/// A NEES/NIS panel of a single run: the value, and its per-step χ² interval as two red lines.
fn nees_panel(
    title: &str,
    steps: &[f64],
    value: &[Option<f64>],
    dof: &[Option<f64>],
    per_dof: bool,
    bounds: &mut Bounds,
) -> Panel {
    let n = value.len();
    let mut lo = vec![None; n];
    let mut hi = vec![None; n];
    let mut v = vec![None; n];
    for i in 0..n {
        let (Some(x), Some(d)) = (value[i], dof[i]) else {
            continue;
        };
        let Some((a, b)) = bounds.get(d) else {
            continue;
        };
        let scale = if per_dof { d } else { 1.0 };
        (v[i], lo[i], hi[i]) = (Some(x / scale), Some(a / scale), Some(b / scale));
    }
    let top_bound = hi.iter().flatten().copied().fold(0.0, f64::max);
    let top = (1.3 * top_bound)
        .max(quantile(v.iter().flatten().copied(), 0.99).unwrap_or(0.0))
        .max(1e-9);
    let range = (0.0, top);
    let pct = (CONFIDENCE * 100.0).round();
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
    let step = t.required(col::STEP)?;
    let est_x = t.required(col::EST_X)?;
    let est_y = t.required(col::EST_Y)?;
    let opt = |c: &str| -> Result<Vec<Option<f64>>, ReportError> {
        Ok(t.column(c)?.unwrap_or_else(|| vec![None; t.len()]))
    };
    let (true_x, true_y) = (opt(col::TRUE_X)?, opt(col::TRUE_Y)?);
    let has_truth = run.has_trajectory_truth()?;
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
             scenario.toml lists them only for `layout = \"list\"`. {} (columns {}, {}) should carry them.",
            run.landmarks_from,
            keys::LANDMARKS,
            keys::landmarks::TRUE_X,
            keys::landmarks::TRUE_Y
        ));
    }
    if n_cov == 0 {
        notes.push(format!(
            "No 95 % ellipses: no result file carries the landmarks' covariances; {} (columns {}, {}, {}) should.",
            keys::LANDMARKS,
            keys::landmarks::COV_XX,
            keys::landmarks::COV_XY,
            keys::landmarks::COV_YY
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
        notes.push("No true trajectory in steps.csv (a data set without ground truth): no errors, no NEES.".into());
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
        let heading_error = opt(col::HEADING_ERROR)?;
        let diff = |est: &[f64], truth: &[Option<f64>]| -> Vec<Option<f64>> {
            est.iter()
                .zip(truth)
                .map(|(e, t)| t.map(|t| e - t))
                .collect()
        };
        let panels = [
            ("x error", "m", diff(&est_x, &true_x), opt(col::SIGMA_X)?),
            ("y error", "m", diff(&est_y, &true_y), opt(col::SIGMA_Y)?),
            (
                "heading error",
                "rad",
                heading_error,
                opt(col::SIGMA_THETA)?,
            ),
        ]
        .into_iter()
        .map(|(title, unit, err, sigma)| error_panel(title, unit, &step, &err, &sigma))
        .collect();
        figs.push(render(
            "pose_error",
            "Pose error",
            "Estimate minus truth (heading wrapped to (−π, π]) with the filter's ±2σ band (σ from steps.csv). \
             Values beyond the axes are clipped to them.",
            &Panels {
                x_label: "step".into(),
                x_range: x_range(&step),
                panels,
            },
        )?);
    }

    // Consistency.
    let mut bounds = Bounds::new();
    let three = vec![Some(3.0); t.len()];
    let two = vec![Some(2.0); t.len()];
    let candidates = [
        ("pose NEES (3 dof)", opt(col::POSE_NEES)?, three, false),
        (
            "position NEES (2 dof)",
            opt(col::POSITION_NEES)?,
            two,
            false,
        ),
        (
            "map NEES per dof",
            opt(col::MAP_NEES)?,
            opt(col::MAP_DOF)?,
            true,
        ),
        (
            "NIS per dof (all observations of a step stacked)",
            opt(col::NIS)?,
            opt(col::NIS_DOF)?,
            true,
        ),
    ];
    let mut panels = Vec::new();
    for (title, value, dof, per_dof) in candidates {
        if value.iter().any(Option::is_some) {
            panels.push(nees_panel(title, &step, &value, &dof, per_dof, &mut bounds));
        } else if has_truth || per_dof {
            // Without a true trajectory there is no pose NEES; the note above says so once.
            notes.push(format!("No {title} in steps.csv: that panel is left out."));
        }
    }
    if !panels.is_empty() {
        figs.push(render(
            "consistency",
            "NEES and NIS",
            format!(
                "Per step, against the two-sided χ² {} % interval of its dof (red). A single run has no verdict; \
                 about {:.0} % of the steps should fall outside by chance. Values above the top are clipped.",
                (CONFIDENCE * 100.0).round(),
                (1.0 - CONFIDENCE) * 100.0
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
        let mut b = Bounds::new();
        // Tables of the χ² distribution: 3 dof 0.216 / 9.348, 2 dof 0.0506 / 7.378, 10 dof 3.247 / 20.483.
        for (dof, lo, hi) in [
            (3.0, 0.2158, 9.3484),
            (2.0, 0.05064, 7.3778),
            (10.0, 3.2470, 20.4832),
        ] {
            let (a, c) = b.get(dof).unwrap();
            assert!(
                (a - lo).abs() < 1e-3 * lo && (c - hi).abs() < 1e-4 * hi,
                "{dof}: ({a}, {c})"
            );
        }
        assert_eq!(b.get(0.0), None, "no dof, no bound");
        assert_eq!(b.get(2.5), None, "dof is a count");
    }

    #[test]
    fn a_panel_divides_by_the_dof_only_when_asked() {
        let steps = [1.0, 2.0];
        let value = [Some(4.0), Some(8.0)];
        let dof = [Some(2.0), Some(4.0)];
        let p = nees_panel("t", &steps, &value, &dof, true, &mut Bounds::new());
        let run = &p.lines[2].segments[0];
        assert_eq!(run, &vec![(1.0, 2.0), (2.0, 2.0)]);
        let p = nees_panel("t", &steps, &value, &dof, false, &mut Bounds::new());
        assert_eq!(&p.lines[2].segments[0], &vec![(1.0, 4.0), (2.0, 8.0)]);
    }
}
