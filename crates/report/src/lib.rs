//! Static reports of ekfslam result folders: one self-contained `report.html` (figures inline as SVG; no script,
//! no network, opens from disk) and each figure as an `.svg` and a `.png` file under `figures/`.
//!
//! The report reads only the result files of a folder — a run's (`summary.json`, `steps.csv`, `scenario.toml`,
//! `timing.json`), a Monte-Carlo study's (`mc_summary.json`, `mc_steps.csv`, `scenario.toml`, `mc_timing.json`) or a
//! comparison's (`compare.json`, per filter `compare_steps_<filter>.csv` and `compare_landmarks_<filter>.csv`,
//! `scenario.toml`, `compare_timing.json`) — so it can be made again from any folder, long after the run. What the
//! files do not carry is listed in the report, with the file and columns that would carry it. The result files are
//! read as the types their writers serialise (`ekfslam_results`), so a writer and the report cannot drift apart.
//!
//! ```no_run
//! let files = ekfslam_report::write_report(std::path::Path::new("results/square"))?;
//! println!("wrote {}", files.html.display());
//! # Ok::<(), ekfslam_report::ReportError>(())
//! ```

mod compare;
mod error;
mod html;
mod input;
mod keys;
mod map;
mod mc;
mod plot;
mod run;
mod scenario;
mod shown;

use std::io::Write;
use std::path::{Path, PathBuf};

use ekfslam_eval::chi2::DEFAULT_CONFIDENCE;
use ekfslam_results::files;
use ekfslam_results::mc::McSummary;

pub use error::{Problem, ReportError};
pub use map::{ellipse, ellipse_scale_95};

use html::{Landmarks, Page, Shown, scalar_rows};
use plot::Figure;

/// Name of the report page, in the result folder.
pub const REPORT_HTML: &str = "report.html";
/// Folder of the figure files, in the result folder.
pub const FIGURE_DIR: &str = "figures";

/// The files a report wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReportFiles {
    pub html: PathBuf,
    /// Every `.svg` and `.png`, in report order.
    pub figures: Vec<PathBuf>,
}

/// What kind of result folder `dir` is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FolderKind {
    Run,
    MonteCarlo,
    Comparison,
}

impl FolderKind {
    pub fn of(dir: &Path) -> Result<Self, ReportError> {
        if dir.join(files::COMPARE).exists() {
            Ok(Self::Comparison)
        } else if dir.join(files::MC_SUMMARY).exists() {
            Ok(Self::MonteCarlo)
        } else if dir.join(files::SUMMARY).exists() {
            Ok(Self::Run)
        } else {
            Err(ReportError::NotAResultFolder {
                dir: dir.to_path_buf(),
            })
        }
    }
}

/// Reads the result files in `dir` and writes `dir/report.html` and `dir/figures/*.{svg,png}`. Everything is
/// read and drawn before the first file is written; each file is written whole (temporary name, then rename), the
/// page last.
pub fn write_report(dir: &Path) -> Result<ReportFiles, ReportError> {
    let (html, figures) = match FolderKind::of(dir)? {
        FolderKind::Run => run_page(dir)?,
        FolderKind::MonteCarlo => mc_page(dir)?,
        FolderKind::Comparison => compare_page(dir)?,
    };
    let figure_dir = dir.join(FIGURE_DIR);
    std::fs::create_dir_all(&figure_dir).map_err(|e| ReportError::Write {
        path: figure_dir.clone(),
        message: e.to_string(),
    })?;
    let mut written = Vec::new();
    for f in &figures {
        for (ext, bytes) in [("svg", f.svg.as_bytes()), ("png", f.png.as_slice())] {
            let path = figure_dir.join(format!("{}.{ext}", f.stem));
            write_atomic(&path, bytes)?;
            written.push(path);
        }
    }
    let html_path = dir.join(REPORT_HTML);
    write_atomic(&html_path, html.as_bytes())?;
    Ok(ReportFiles {
        html: html_path,
        figures: written,
    })
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    let error = |e: &dyn std::fmt::Display| ReportError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let mut builder = tempfile::Builder::new();
    // The usual mode of a new file (0666 less the umask), not the temporary file's 0600: a report is for reading.
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    let mut tmp = builder.tempfile_in(dir).map_err(|e| error(&e))?;
    tmp.write_all(bytes).map_err(|e| error(&e))?;
    tmp.as_file().sync_all().map_err(|e| error(&e))?;
    tmp.persist(path).map_err(|e| error(&e.error))?;
    Ok(())
}

fn run_page(dir: &Path) -> Result<(String, Vec<Figure>), ReportError> {
    let data = run::RunData::read(dir)?;
    let (figures, notes) = run::figures(&data)?;
    let s = &data.summary;
    let verdict = format!(
        "<p>A single run has no verdict ({} carries none): the consistency of a filter is judged over many runs, \
         by <code>ekfslam mc</code>. The NEES and NIS figures show this run against the χ² {:.0} % interval \
         of each step.</p>\n",
        files::SUMMARY,
        DEFAULT_CONFIDENCE * 100.0
    );
    let mut sources = vec![files::SUMMARY, files::STEPS, files::SCENARIO];
    if data.timing.is_some() {
        sources.push(files::TIMING);
    }
    if data.landmarks_from == files::LANDMARKS {
        sources.push(files::LANDMARKS);
    }
    let page = Page {
        title: format!("ekfslam report: {}", s.scenario),
        description: data.scenario.description.clone(),
        kind: "a single run",
        verdict_title: "Verdict",
        verdict,
        summary: scalar_rows(s, keys::RUN_SUMMARY),
        summary_note: None,
        figures: &figures,
        figure_dir: FIGURE_DIR,
        landmarks: Landmarks::Table(&data.landmarks, data.landmarks_from),
        timing: timing_rows(data.timing.as_ref(), keys::RUN_TIMING),
        notes: with_timing_note(notes, data.timing.is_none(), files::TIMING),
        dataset_notes: s.dataset_notes.clone(),
        scenario_text: &data.scenario.text,
        sources: sources.into_iter().map(str::to_string).collect(),
    };
    Ok((page.render(), figures))
}

fn timing_rows<T>(timing: Option<&T>, rows: &[keys::Scalar<T>]) -> Vec<(String, String)> {
    timing.map_or_else(Vec::new, |t| scalar_rows(t, rows))
}

fn with_timing_note(mut notes: Vec<String>, missing: bool, file: &str) -> Vec<String> {
    if missing {
        notes.push(format!("No {file} in the folder: no timing."));
    }
    notes
}

fn mc_page(dir: &Path) -> Result<(String, Vec<Figure>), ReportError> {
    let data = mc::McData::read(dir)?;
    let (figures, notes) = mc::figures(&data)?;
    let s = &data.summary;
    let page = Page {
        title: format!("ekfslam report: {}", s.scenario),
        description: data.scenario.description.clone(),
        kind: "a Monte-Carlo study",
        verdict_title: "Verdict",
        verdict: mc_verdict(s),
        summary: scalar_rows(s, keys::MC_SUMMARY),
        summary_note: Some(mc::runs_note(&data)),
        figures: &figures,
        figure_dir: FIGURE_DIR,
        landmarks: Landmarks::Note(format!(
            "{} carries no per-landmark data.",
            files::MC_SUMMARY
        )),
        timing: timing_rows(data.timing.as_ref(), keys::MC_TIMING),
        notes: with_timing_note(notes, data.timing.is_none(), files::MC_TIMING),
        dataset_notes: Vec::new(),
        scenario_text: &data.scenario.text,
        sources: [files::MC_SUMMARY, files::MC_STEPS, files::SCENARIO]
            .into_iter()
            .chain(data.timing.is_some().then_some(files::MC_TIMING))
            .map(str::to_string)
            .collect(),
    };
    Ok((page.render(), figures))
}

fn compare_page(dir: &Path) -> Result<(String, Vec<Figure>), ReportError> {
    let data = compare::CompareData::read(dir)?;
    let (figures, notes) = compare::figures(&data)?;
    let first = &data.filters[0].steps;
    let page = Page {
        title: format!("ekfslam report: {}", data.summary.scenario),
        description: data.scenario.description.clone(),
        kind: "a comparison of filter variants on the same runs",
        verdict_title: "Comparison",
        verdict: compare::table(&data),
        summary: compare::summary_rows(&data),
        summary_note: Some(mc::fewer_runs_sentence(
            &mc::steps_of(first),
            &mc::runs_of(first),
            data.runs,
        )),
        figures: &figures,
        figure_dir: FIGURE_DIR,
        landmarks: Landmarks::Note(format!(
            "Each filter's map (run 0) is drawn above; the values, with truth and covariance, are in {}.",
            files::compare_landmarks("<filter>")
        )),
        timing: timing_rows(data.timing.as_ref(), keys::COMPARE_TIMING),
        notes: with_timing_note(notes, data.timing.is_none(), files::COMPARE_TIMING),
        dataset_notes: Vec::new(),
        scenario_text: &data.scenario.text,
        sources: compare::sources(&data),
    };
    Ok((page.render(), figures))
}

/// The overall verdict, its rule, and one row per statistic.
fn mc_verdict(s: &McSummary) -> String {
    let mut o = format!(
        "<p class=\"verdict\">{}</p>\n<p class=\"rule\">Rule: {}</p>\n",
        html::escape(s.verdict.name()),
        html::escape(&s.rule)
    );
    o.push_str("<table>\n<tr><th>statistic</th>");
    for c in keys::STATISTIC_COLUMNS {
        o.push_str(&format!("<th>{}</th>", html::escape(c.label)));
    }
    o.push_str("<th>verdict</th></tr>\n");
    for stat in &s.statistics {
        o.push_str(&format!(
            "<tr><td>{}</td>",
            html::escape(stat.statistic.name())
        ));
        for c in keys::STATISTIC_COLUMNS {
            let value = (c.value)(stat).cell(c.percent);
            o.push_str(&format!("<td>{}</td>", html::escape(&value)));
        }
        o.push_str(&format!(
            "<td>{}</td></tr>\n",
            html::escape(stat.verdict.name())
        ));
    }
    o.push_str("</table>\n");
    if !s.bumped_seeds.is_empty() {
        let seeds: Vec<String> = s
            .bumped_seeds
            .iter()
            .map(|&seed| Shown::Integer(Some(seed)).cell(false))
            .collect();
        o.push_str(&format!(
            "<p>Runs with a bump (seeds): {}</p>\n",
            html::escape(&seeds.join(", "))
        ));
    }
    o
}
