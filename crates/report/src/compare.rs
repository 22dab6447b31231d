//! A comparison folder (`ekfslam compare --out`): `compare.json`, per filter `compare_steps_<filter>.csv` (its
//! statistics per step over its runs, in `mc_steps.csv`'s columns) and `compare_landmarks_<filter>.csv` (run 0's
//! final map, in `landmarks.csv`'s columns), `scenario.toml`, optionally `compare_timing.json`; its table and figures.

use std::fmt::Write;
use std::path::Path;

use ekfslam_results::compare::{CompareRow, CompareSummary, CompareTiming};
use ekfslam_results::files;
use ekfslam_results::mc::McStepRow;
use ekfslam_results::run::LandmarkRow;
use plotters::style::RGBColor;

use crate::error::{Problem, ReportError};
use crate::html::{escape, format_number, scalar_rows};
use crate::input::{field_name, read_json, read_json_optional, read_rows, read_rows_unless_empty};
use crate::keys::{COMPARE_COLUMNS, COMPARE_SUMMARY};
use crate::map::{Landmark, MapPlot};
use crate::mc::{
    HEADING_RMSE, POSITION_RMSE, STATISTICS, StatisticColumns, fewer_runs, per_dof_scale, runs_of,
    steps_of,
};
use crate::plot::{
    Figure, Line, Panel, Panels, bound_lines, joined, quantile, render, segments, x_range,
};
use crate::run::{add_listed_truth, landmarks_from_rows};
use crate::scenario::ScenarioFile;

/// The keys of `compare.json` that its errors name.
pub const ROWS: &str = field_name!(CompareSummary, rows);
pub const FILTER: &str = field_name!(CompareRow, filter);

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
    /// Its row of `compare.json`'s `rows`.
    pub row: CompareRow,
    pub steps: Vec<McStepRow>,
    /// Run 0's final map (empty when the filter mapped no landmark).
    pub landmarks: Vec<Landmark>,
}

impl FilterData {
    pub fn name(&self) -> &str {
        &self.row.filter
    }
}

pub struct CompareData {
    pub summary: CompareSummary,
    pub filters: Vec<FilterData>,
    pub scenario: ScenarioFile,
    pub timing: Option<CompareTiming>,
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
        let path = dir.join(files::COMPARE);
        let summary: CompareSummary = read_json(&path)?;
        let error = |key: String, expected: &'static str, found: String| ReportError::Key {
            path: path.clone(),
            key,
            problem: Problem::WrongType { expected, found },
        };
        if summary.rows.is_empty() {
            return Err(error(
                ROWS.into(),
                "one row per compared filter",
                "[]".into(),
            ));
        }
        let scenario = ScenarioFile::read(&dir.join(files::SCENARIO))?;
        let listed = scenario
            .world
            .as_ref()
            .map(|w| w.landmarks.clone())
            .unwrap_or_default();
        let mut filters: Vec<FilterData> = Vec::new();
        for (i, row) in summary.rows.iter().enumerate() {
            let name = &row.filter;
            let at = || format!("{ROWS}[{i}].{FILTER}");
            if !is_file_safe(name) {
                let expected = "a filter name (letters, digits, `_`, `-`)";
                return Err(error(at(), expected, format!("{name:?}")));
            }
            if filters.iter().any(|f| f.name() == name) {
                return Err(error(at(), "each filter once", format!("{name} again")));
            }
            let steps = read_rows(&dir.join(files::compare_steps(name)))?;
            let landmarks: Vec<LandmarkRow> =
                read_rows_unless_empty(&dir.join(files::compare_landmarks(name)))?;
            let mut landmarks = landmarks_from_rows(&landmarks);
            add_listed_truth(&mut landmarks, &listed);
            filters.push(FilterData {
                row: row.clone(),
                steps,
                landmarks,
            });
        }
        let timing = read_json_optional(&dir.join(files::COMPARE_TIMING))?;
        Ok(Self {
            runs: summary.runs as f64,
            summary,
            filters,
            scenario,
            timing,
        })
    }

    /// The compute time per step of `filter`, from `compare_timing.json`.
    fn seconds_per_step(&self, filter: &str) -> Option<f64> {
        let timing = self.timing.as_ref()?;
        timing
            .filters
            .iter()
            .find(|f| f.filter == filter)?
            .seconds_per_step
    }
}

/// The comparison table (one row per filter, in the order compared) and the bounds it is judged against.
pub fn table(data: &CompareData) -> String {
    let s = &data.summary;
    let mut o = String::new();
    if let Some(first) = data.filters.first() {
        let of = if data.runs == 1.0 {
            "of a single run's pose NEES".to_string()
        } else {
            format!("of the {}-run average pose NEES", format_number(data.runs))
        };
        let _ = writeln!(
            o,
            "<p>Bounds {of} (3 dof, {} %): [{}, {}]. Every filter ran on the same seeds; controls from \
             {}.</p>",
            format_number(100.0 * s.confidence),
            format_number(first.row.pose_bounds_lo),
            format_number(first.row.pose_bounds_hi),
            escape(&s.controller)
        );
    }
    o.push_str("<div class=\"wide\"><table class=\"compare\">\n<tr><th>filter</th>");
    for c in COMPARE_COLUMNS {
        let _ = write!(o, "<th>{}</th>", escape(c.label));
    }
    o.push_str("<th>µs per step</th></tr>\n");
    for (i, f) in data.filters.iter().enumerate() {
        let RGBColor(r, g, b) = filter_color(i);
        let _ = write!(
            o,
            "<tr><td><span style=\"color:#{r:02X}{g:02X}{b:02X}\">■</span> {}</td>",
            escape(f.name())
        );
        for c in COMPARE_COLUMNS {
            let cell = (c.value)(&f.row).cell(c.percent);
            let _ = write!(o, "<td>{}</td>", escape(&cell));
        }
        let time = data
            .seconds_per_step(f.name())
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
    o
}

/// One statistic of every filter on one panel, against the bounds (those of the first filter: every filter sees
/// the same sightings, so the dof and the bounds are the same; a difference is noted).
fn statistic_panel(
    data: &CompareData,
    s: &StatisticColumns,
    step: &[f64],
    shade: &Option<(String, Vec<(f64, f64)>)>,
    pct: &str,
    notes: &mut Vec<String>,
) -> Result<Option<Panel>, ReportError> {
    let mut series = Vec::new();
    let mut bounds = None;
    for f in &data.filters {
        let t = &f.steps;
        let scale = per_dof_scale(s.per_dof(), &s.dof.of(t), &runs_of(t));
        let mean = scale(s.mean.of(t));
        let (lo, hi) = (scale(s.lo.of(t)), scale(s.hi.of(t)));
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
                        s.title(),
                        f.name(),
                        data.filters[0].name(),
                        data.filters[0].name()
                    ));
                }
            }
        }
        series.push(mean);
    }
    if !series.iter().flatten().any(Option::is_some) {
        notes.push(format!(
            "No {} in the filters' steps files: that panel is left out.",
            s.title()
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
    let draw = if s.sparse() { joined } else { segments };
    let mut lines = Vec::from(bound_lines(
        format!("{pct} bounds"),
        draw(step, &lo, range),
        draw(step, &hi, range),
    ));
    for (i, (f, mean)) in data.filters.iter().zip(&series).enumerate() {
        lines.push(Line {
            label: f.name().to_string(),
            segments: draw(step, mean, range),
            color: filter_color(i),
            width: 2,
            dashed: false,
        });
    }
    Ok(Some(Panel {
        title: if data.runs == 1.0 {
            format!("{}, one run", s.title())
        } else {
            format!("{}, mean over {} runs", s.title(), format_number(data.runs))
        },
        y_label: if s.per_dof() {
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
    let step = steps_of(&first.steps);
    let runs = runs_of(&first.steps);
    let pct = format!("χ² {:.0} %", data.summary.confidence * 100.0);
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
        if steps_of(&f.steps) != step {
            notes.push(format!(
                "{} has other steps than {}; each is drawn at its own steps, on {}'s axis.",
                files::compare_steps(f.name()),
                files::compare_steps(first.name()),
                first.name()
            ));
        }
    }
    let x = x_range(&step);
    let clip = "Values beyond the axis are clipped to it.";

    let [pose, rest @ ..] = &STATISTICS;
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
            POSITION_RMSE,
            if one_run {
                "position error"
            } else {
                "position RMSE across runs"
            },
            "m",
        ),
        (
            HEADING_RMSE,
            if one_run {
                "heading error (absolute)"
            } else {
                "heading RMSE across runs"
            },
            "rad",
        ),
    ] {
        let series: Vec<Vec<Option<f64>>> = data.filters.iter().map(|f| c.of(&f.steps)).collect();
        if !series.iter().flatten().any(Option::is_some) {
            notes.push(format!(
                "No {} in the filters' steps files (no true trajectory).",
                c.name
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
                    label: f.name().to_string(),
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

    let seed = data.summary.seeds.first();
    for f in &data.filters {
        let estimated = f.landmarks.iter().filter(|l| l.estimate.is_some()).count();
        let truths = f.landmarks.iter().filter(|l| l.truth.is_some()).count();
        let map = MapPlot {
            title: format!("map: {}", f.name()),
            paths: Vec::new(),
            landmarks: f.landmarks.clone(),
            landmarks_as_context: false,
            world: data.scenario.world.clone(),
        };
        figs.push(render(
            format!("map_{}", f.name()),
            format!("Map of {}", f.name()),
            format!(
                "{}: {estimated} estimated landmarks (dots, labelled by id) with their 95 % ellipses, {truths} true \
                 positions (crosses), from {}{}.",
                f.name(),
                files::compare_landmarks(f.name()),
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
pub fn summary_rows(data: &CompareData) -> Vec<(String, String)> {
    let mut rows = scalar_rows(&data.summary, COMPARE_SUMMARY);
    let names: Vec<&str> = data.filters.iter().map(FilterData::name).collect();
    rows.push(("filters".into(), names.join(", ")));
    rows.push(("controller".into(), data.summary.controller.clone()));
    rows
}

/// The page's list of files read.
pub fn sources(data: &CompareData) -> Vec<String> {
    let mut v = vec![files::COMPARE.to_string(), files::SCENARIO.to_string()];
    if data.timing.is_some() {
        v.push(files::COMPARE_TIMING.to_string());
    }
    for f in &data.filters {
        v.push(files::compare_steps(f.name()));
        v.push(files::compare_landmarks(f.name()));
    }
    v
}
