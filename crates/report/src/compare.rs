//! A comparison folder (`ekfslam compare --out`): `compare.json`, per filter `compare_steps_<filter>.csv` (its
//! statistics per step over its runs, in `mc_steps.csv`'s columns) and `compare_landmarks_<filter>.csv` (run 0's
//! final map, in `landmarks.csv`'s columns), `scenario.toml`, optionally `compare_timing.json`; its table and figures.

use std::fmt::Write;
use std::path::Path;

use plotters::style::RGBColor;
use serde_json::Value;

use crate::error::{Problem, ReportError};
use crate::html::{escape, format_number, format_value};
use crate::input::{Json, ScenarioFile, Table};
use crate::keys::{self, compare as k, mc_steps as col};
use crate::map::{Landmark, MapPlot};
use crate::mc::{fewer_runs, per_dof_scale};
use crate::plot::{
    Figure, Line, Panel, Panels, bound_lines, joined, quantile, render, segments, x_range,
};
use crate::run::{add_listed_truth, landmarks_from_csv};

/// Colours of the compared filters, by their position in the comparison (cycled beyond eight): Tableau 10
/// without red, which is the bounds' colour in every report, and grey.
pub const FILTER_COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

pub fn filter_color(index: usize) -> RGBColor {
    FILTER_COLORS[index % FILTER_COLORS.len()]
}

/// One compared filter's files.
pub struct FilterData {
    pub name: String,
    /// Its row of `compare.json`'s `rows`.
    pub row: serde_json::Map<String, Value>,
    pub steps: Table,
    /// Run 0's final map (empty when the filter mapped no landmark).
    pub landmarks: Vec<Landmark>,
}

pub struct CompareData {
    pub summary: Json,
    pub filters: Vec<FilterData>,
    pub scenario: ScenarioFile,
    pub timing: Option<Json>,
    /// Runs per filter.
    pub runs: f64,
}

/// A filter name taken from a file becomes part of a file name: only letters, digits, `_` and `-`.
fn is_file_safe(name: &str) -> bool {
    !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

impl CompareData {
    pub fn read(dir: &Path) -> Result<Self, ReportError> {
        let summary = Json::read(&dir.join(keys::COMPARE))?;
        summary.required_str(k::SCENARIO)?;
        let runs = summary.required_f64(k::RUNS)?;
        let rows = summary
            .array(k::ROWS)?
            .ok_or_else(|| summary.error(k::ROWS, Problem::Missing))?;
        if rows.is_empty() {
            return Err(summary.error(
                k::ROWS,
                Problem::WrongType {
                    expected: "one row per compared filter",
                    found: "[]".into(),
                },
            ));
        }
        let scenario = ScenarioFile::read(&dir.join(keys::SCENARIO))?;
        let listed = scenario
            .world
            .as_ref()
            .map(|w| w.landmarks.clone())
            .unwrap_or_default();
        let mut filters = Vec::new();
        for (i, row) in rows.iter().enumerate() {
            let at = |key: &str| format!("{}[{i}]{key}", k::ROWS);
            let row = row.as_object().ok_or_else(|| {
                summary.error(
                    &at(""),
                    Problem::WrongType {
                        expected: "an object",
                        found: row.to_string(),
                    },
                )
            })?;
            let name = match row.get(k::FILTER) {
                Some(Value::String(s)) if is_file_safe(s) => s.clone(),
                other => {
                    return Err(summary.error(
                        &at(&format!(".{}", k::FILTER)),
                        match other {
                            None | Some(Value::Null) => Problem::Missing,
                            Some(v) => Problem::WrongType {
                                expected: "a filter name (letters, digits, `_`, `-`)",
                                found: v.to_string(),
                            },
                        },
                    ));
                }
            };
            if filters.iter().any(|f: &FilterData| f.name == name) {
                return Err(summary.error(
                    &at(&format!(".{}", k::FILTER)),
                    Problem::WrongType {
                        expected: "each filter once",
                        found: format!("{name} again"),
                    },
                ));
            }
            let steps = Table::read(&dir.join(keys::compare_steps(&name)))?;
            for c in [col::STEP, col::RUNS] {
                steps.required(c)?;
            }
            let mut landmarks =
                match Table::read_unless_empty(&dir.join(keys::compare_landmarks(&name)))? {
                    Some(t) => landmarks_from_csv(&t)?,
                    None => Vec::new(),
                };
            add_listed_truth(&mut landmarks, &listed);
            filters.push(FilterData {
                name,
                row: row.clone(),
                steps,
                landmarks,
            });
        }
        let timing = Json::read_optional(&dir.join(keys::COMPARE_TIMING))?;
        Ok(Self {
            summary,
            filters,
            scenario,
            timing,
            runs,
        })
    }

    /// The compute time per step of `filter`, from `compare_timing.json`.
    fn seconds_per_step(&self, filter: &str) -> Result<Option<f64>, ReportError> {
        use keys::compare_timing as t;
        let Some(timing) = &self.timing else {
            return Ok(None);
        };
        let Some(list) = timing.array(t::FILTERS)? else {
            return Ok(None);
        };
        for (i, f) in list.iter().enumerate() {
            if f.get(t::FILTER).and_then(Value::as_str) == Some(filter) {
                return match f.get(t::SECONDS_PER_STEP) {
                    None | Some(Value::Null) => Ok(None),
                    Some(v) => crate::input::number(v).map(Some).map_err(|p| {
                        timing.error(&format!("{}[{i}].{}", t::FILTERS, t::SECONDS_PER_STEP), p)
                    }),
                };
            }
        }
        Ok(None)
    }
}

/// The comparison table (one row per filter, in the order compared) and the bounds it is judged against.
pub fn table(data: &CompareData) -> Result<String, ReportError> {
    let s = &data.summary;
    let mut o = String::new();
    if let Some(first) = data.filters.first() {
        let b = |key: &str| {
            first
                .row
                .get(key)
                .and_then(Value::as_f64)
                .map(format_number)
        };
        if let (Some(a), Some(c)) = (b(k::POSE_BOUNDS_LO), b(k::POSE_BOUNDS_HI)) {
            let of = if data.runs == 1.0 {
                "of a single run's pose NEES".to_string()
            } else {
                format!("of the {}-run average pose NEES", format_number(data.runs))
            };
            let _ = writeln!(
                o,
                "<p>Bounds {of} (3 dof{}): [{a}, {c}]. Every filter ran on the same seeds; controls from \
                 {}.</p>",
                s.f64(k::CONFIDENCE)?
                    .map_or_else(String::new, |c| format!(", {} %", format_number(100.0 * c))),
                escape(s.str(k::CONTROLLER)?.unwrap_or("(not said in the file)"))
            );
        }
    }
    o.push_str("<div class=\"wide\"><table class=\"compare\">\n<tr><th>filter</th>");
    for (_, label, _) in k::ROW_COLUMNS {
        let _ = write!(o, "<th>{}</th>", escape(label));
    }
    o.push_str("<th>µs per step</th></tr>\n");
    for (i, f) in data.filters.iter().enumerate() {
        let RGBColor(r, g, b) = filter_color(i);
        let _ = write!(
            o,
            "<tr><td><span style=\"color:#{r:02X}{g:02X}{b:02X}\">■</span> {}</td>",
            escape(&f.name)
        );
        for &(key, _, show) in k::ROW_COLUMNS {
            let cell = match f.row.get(key) {
                None | Some(Value::Null) => "—".to_string(),
                Some(v) => match show {
                    k::Show::Text => format_value(v),
                    k::Show::Number | k::Show::Percent => {
                        let x = crate::input::number(v)
                            .map_err(|p| s.error(&format!("{}[{i}].{key}", k::ROWS), p))?;
                        if show == k::Show::Percent {
                            format!("{} %", format_number((x * 1000.0).round() / 10.0))
                        } else {
                            format_number(x)
                        }
                    }
                },
            };
            let _ = write!(o, "<td>{}</td>", escape(&cell));
        }
        let time = data
            .seconds_per_step(&f.name)?
            .map_or_else(|| "—".to_string(), |t| format_number(t * 1e6));
        let _ = writeln!(o, "<td>{}</td></tr>", escape(&time));
    }
    o.push_str("</table></div>\n");
    o.push_str(
        "<p class=\"rule\">ANEES: time average of the average over the runs of the pose NEES (3 when \
         consistent); median run: the median of the runs' own time averages; steps inside: the share of steps \
         whose average lies inside the bounds; above for good: the step from which it stays above them to the \
         end; landmark RMSE: the final maps of every run against the truth, as estimated, then (mean over runs) \
         after the least-squares SE(2) alignment onto the truth, and that alignment's rotation; time per step: compute time (runs share \
         the cores, so compare filters measured at one thread count).</p>\n",
    );
    Ok(o)
}

/// One statistic of every filter on one panel, against the bounds (those of the first filter: every filter sees
/// the same sightings, so the dof and the bounds are the same; a difference is noted).
fn statistic_panel(
    data: &CompareData,
    s: &col::Statistic,
    step: &[f64],
    shade: &Option<(String, Vec<(f64, f64)>)>,
    pct: &str,
    notes: &mut Vec<String>,
) -> Result<Option<Panel>, ReportError> {
    let mut series = Vec::new();
    let mut bounds = None;
    for f in &data.filters {
        let t = &f.steps;
        let opt = |c: &str| -> Result<Vec<Option<f64>>, ReportError> {
            Ok(t.column(c)?.unwrap_or_else(|| vec![None; t.len()]))
        };
        let runs = t.required(col::RUNS)?;
        let scale = per_dof_scale(s.per_dof, &opt(s.dof)?, &runs);
        let mean = scale(opt(s.mean)?);
        let (lo, hi) = (scale(opt(s.lo)?), scale(opt(s.hi)?));
        match &bounds {
            None => bounds = Some((lo, hi)),
            Some((lo0, hi0)) => {
                let same = |a: &[Option<f64>], b: &[Option<f64>]| {
                    a.len() == b.len()
                        && a.iter().zip(b).all(|(x, y)| match (x, y) {
                            (Some(x), Some(y)) => (x - y).abs() <= 1e-9 * x.abs().max(y.abs()),
                            (None, None) => true,
                            _ => false,
                        })
                };
                if !same(lo0, &lo) || !same(hi0, &hi) {
                    notes.push(format!(
                        "The {} bounds of {} differ from those of {} (different dof or runs per step); the \
                         figure draws those of {}.",
                        s.title, f.name, data.filters[0].name, data.filters[0].name
                    ));
                }
            }
        }
        series.push(mean);
    }
    if !series.iter().flatten().any(Option::is_some) {
        notes.push(format!(
            "No {} in the filters' steps files: that panel is left out.",
            s.title
        ));
        return Ok(None);
    }
    let (lo, hi) = bounds.unwrap_or_default();
    let values = || series.iter().flatten().flatten().copied();
    let top_bound = hi.iter().flatten().copied().fold(0.0, f64::max);
    let top_value = quantile(values(), 1.0).unwrap_or(0.0);
    // Filters from consistent to far optimistic span decades: then a logarithmic axis shows them all, each
    // against the bounds, instead of clipping the worst or flattening the best.
    let log_y = top_bound > 0.0 && top_value > 8.0 * top_bound;
    let range = if log_y {
        let bottom = lo
            .iter()
            .flatten()
            .copied()
            .chain(quantile(values().filter(|&v| v > 0.0), 0.01))
            .filter(|&v| v > 0.0)
            .fold(f64::INFINITY, f64::min);
        // From a power of ten: the axis's lines start there (plotters places them from the first power of ten in
        // the range), so every value has a labelled line below it.
        (10f64.powf((0.7 * bottom).log10().floor()), 1.3 * top_value)
    } else {
        let top = (1.25 * top_bound)
            .max(quantile(values(), 0.99).unwrap_or(0.0))
            .max(1e-9);
        (0.0, top)
    };
    let draw = if s.sparse { joined } else { segments };
    let mut lines = Vec::from(bound_lines(
        format!("{pct} bounds"),
        draw(step, &lo, range),
        draw(step, &hi, range),
    ));
    for (i, (f, mean)) in data.filters.iter().zip(&series).enumerate() {
        lines.push(Line {
            label: f.name.clone(),
            segments: draw(step, mean, range),
            color: filter_color(i),
            width: 2,
            dashed: false,
        });
    }
    Ok(Some(Panel {
        title: if data.runs == 1.0 {
            format!("{}, one run", s.title)
        } else {
            format!("{}, mean over {} runs", s.title, format_number(data.runs))
        },
        y_label: if s.per_dof {
            "per dof".into()
        } else {
            "NEES".into()
        },
        y_range: range,
        bands: Vec::new(),
        lines,
        shaded: shade.clone(),
        log_y,
    }))
}

/// Figures of a comparison, in report order, and notes on what could not be drawn.
pub fn figures(data: &CompareData) -> Result<(Vec<Figure>, Vec<String>), ReportError> {
    let first = &data.filters[0];
    let step = first.steps.required(col::STEP)?;
    let runs = first.steps.required(col::RUNS)?;
    let confidence = data.summary.f64(k::CONFIDENCE)?;
    let pct = confidence.map_or_else(|| "χ²".to_string(), |c| format!("χ² {:.0} %", c * 100.0));
    let shaded = fewer_runs(&step, &runs, data.runs);
    let shade = (!shaded.is_empty()).then(|| {
        (
            format!("fewer than {} runs", format_number(data.runs)),
            shaded,
        )
    });
    let mut notes = Vec::new();
    let mut figs = Vec::new();
    for f in &data.filters[1..] {
        if f.steps.required(col::STEP)? != step {
            notes.push(format!(
                "{} has other steps than {}; each is drawn at its own steps, on {}'s axis.",
                keys::compare_steps(&f.name),
                keys::compare_steps(&first.name),
                first.name
            ));
        }
    }
    let x = x_range(&step);
    let clip = "Values beyond the axis are clipped to it.";

    let [pose, rest @ ..] = &col::STATISTICS;
    if let Some(panel) = statistic_panel(data, pose, &step, &shade, &pct, &mut notes)? {
        let log = panel.log_y;
        figs.push(render(
            "pose_nees",
            "Pose NEES of every filter",
            format!(
                "Per step, each filter's pose NEES averaged over its runs (its own colour) between the two-sided \
                 {pct} bounds of that average (red){}{} {}",
                if log {
                    "; logarithmic axis, as the filters differ by more than a decade."
                } else {
                    "."
                },
                if shade.is_some() {
                    " Steps averaged over fewer runs are shaded."
                } else {
                    ""
                },
                clip
            ),
            &Panels {
                x_label: "step".into(),
                x_range: x,
                panels: vec![panel],
            },
        )?);
    }
    let mut panels = Vec::new();
    for s in rest {
        if let Some(p) = statistic_panel(data, s, &step, &shade, &pct, &mut notes)? {
            panels.push(p);
        }
    }
    if !panels.is_empty() {
        figs.push(render(
            "consistency",
            "Position NEES, map NEES and NIS of every filter",
            format!(
                "As above, for the position (2 dof), the map per dof and the stacked NIS per dof; a panel whose \
                 filters differ by more than a decade has a logarithmic axis. {clip}"
            ),
            &Panels {
                x_label: "step".into(),
                x_range: x,
                panels,
            },
        )?);
    }

    let one_run = data.runs == 1.0;
    let mut panels = Vec::new();
    for (c, title, unit) in [
        (
            col::POSITION_RMSE,
            if one_run {
                "position error"
            } else {
                "position RMSE across runs"
            },
            "m",
        ),
        (
            col::HEADING_RMSE,
            if one_run {
                "heading error (absolute)"
            } else {
                "heading RMSE across runs"
            },
            "rad",
        ),
    ] {
        let mut series = Vec::new();
        for f in &data.filters {
            series.push(
                f.steps
                    .column(c)?
                    .unwrap_or_else(|| vec![None; f.steps.len()]),
            );
        }
        if !series.iter().flatten().any(Option::is_some) {
            notes.push(format!(
                "No {c} in the filters' steps files (no true trajectory)."
            ));
            continue;
        }
        let top = quantile(series.iter().flatten().flatten().copied(), 0.995)
            .unwrap_or(1.0)
            .max(1e-12)
            * 1.15;
        panels.push(Panel {
            title: title.into(),
            y_label: unit.into(),
            y_range: (0.0, top),
            bands: Vec::new(),
            lines: data
                .filters
                .iter()
                .zip(&series)
                .enumerate()
                .map(|(i, (f, v))| Line {
                    label: f.name.clone(),
                    segments: segments(&step, v, (0.0, top)),
                    color: filter_color(i),
                    width: 2,
                    dashed: false,
                })
                .collect(),
            shaded: shade.clone(),
            log_y: false,
        });
    }
    if !panels.is_empty() {
        figs.push(render(
            "errors",
            "Position and heading error of every filter",
            if one_run {
                format!("Per step, each filter's distance to the true position and absolute heading error. {clip}")
            } else {
                format!(
                    "Per step, the root mean square over the runs of each filter's position and heading error. {clip}"
                )
            },
            &Panels {
                x_label: "step".into(),
                x_range: x,
                panels,
            },
        )?);
    }

    let seed = data
        .summary
        .array(k::SEEDS)?
        .and_then(|s| s.first())
        .map(format_value);
    for f in &data.filters {
        let estimated = f.landmarks.iter().filter(|l| l.estimate.is_some()).count();
        let truths = f.landmarks.iter().filter(|l| l.truth.is_some()).count();
        let map = MapPlot {
            title: format!("map: {}", f.name),
            paths: Vec::new(),
            landmarks: f.landmarks.clone(),
            landmarks_as_context: false,
            world: data.scenario.world.clone(),
        };
        figs.push(render(
            format!("map_{}", f.name),
            format!("Map of {}", f.name),
            format!(
                "{}: {estimated} estimated landmarks (dots, labelled by id) with their 95 % ellipses, {truths} true \
                 positions (crosses), from {}{}.",
                f.name,
                keys::compare_landmarks(&f.name),
                match (&seed, one_run) {
                    (_, true) => String::new(),
                    (Some(seed), false) => format!(": the final map of run 0 (seed {seed})"),
                    (None, false) => ": the final map of run 0".to_string(),
                }
            ),
            &map,
        )?);
    }
    Ok((figs, notes))
}

/// The summary rows of a comparison.
pub fn summary_rows(data: &CompareData) -> Result<Vec<(String, String)>, ReportError> {
    let s = &data.summary;
    let mut rows = Vec::new();
    for (key, label) in [
        (k::SOURCE, "source"),
        (k::RUNS, "runs per filter"),
        (k::CONFIDENCE, "confidence"),
        (k::BASE_SEED, "base seed"),
    ] {
        if let Some(v) = s.get(key) {
            rows.push((label.to_string(), format_value(v)));
        }
    }
    let names: Vec<&str> = data.filters.iter().map(|f| f.name.as_str()).collect();
    rows.push(("filters".into(), names.join(", ")));
    if let Some(c) = s.str(k::CONTROLLER)? {
        rows.push(("controller".into(), c.to_string()));
    }
    Ok(rows)
}

/// The page's list of files read.
pub fn sources(data: &CompareData) -> Vec<String> {
    let mut v = vec![keys::COMPARE.to_string(), keys::SCENARIO.to_string()];
    if data.timing.is_some() {
        v.push(keys::COMPARE_TIMING.to_string());
    }
    for f in &data.filters {
        v.push(keys::compare_steps(&f.name));
        v.push(keys::compare_landmarks(&f.name));
    }
    v
}
