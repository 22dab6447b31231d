//! `ekfslam sweep`: a Monte-Carlo study per point of a parameter grid, and the table of their verdicts — where
//! the filter stays consistent and where it stops.
//!
//! `--param KEY=v1,v2,…` (keys as `--set` takes them, values as TOML) spans one axis; the grid is the cartesian
//! product of the axes, the first `--param` varying slowest. Point K's study is exactly
//! `ekfslam mc SCENARIO --set KEY1=… --set KEY2=… --runs M --out DIR/point_K` (zero-padded to three digits), so a
//! point is a unit of work on its own: `--point K` carries out only that study (a job-array task per point), an
//! `mc --shard` / `merge` pair can produce a point's folder, and `--collect` writes `sweep.csv` and `sweep.json`
//! from the point folders already there (each checked against its point's scenario, runs and confidence).

use std::path::PathBuf;

pub use ekfslam_results::sweep::{SweepRow, SweepSummary};

use ekfslam_harness::destination::Outputs;
use ekfslam_harness::filter::configured;
use ekfslam_harness::output::{OutputError, ResultFiles};
use ekfslam_harness::{VERSION, error_message};
use ekfslam_results::files as name;
use ekfslam_scenario::{Override, load_config};

use crate::mc::{self, McError, Study};

/// The most grid points of one sweep: a bound on what a mistyped list can cost before any output.
pub const MAX_POINTS: usize = 10_000;

/// One axis of the grid: `--param KEY=v1,v2,…`.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    pub key: String,
    /// TOML values, as written.
    pub values: Vec<String>,
}

impl std::str::FromStr for Param {
    type Err = SweepError;
    fn from_str(s: &str) -> Result<Self, SweepError> {
        let syntax = |why: &str| SweepError::Param {
            param: s.to_string(),
            message: why.to_string(),
        };
        let (key, list) = s.split_once('=').ok_or_else(|| {
            syntax("expected KEY=v1,v2,… (values as TOML), e.g. sensor.sigma_bearing_deg=0.5,1,2")
        })?;
        let values = split_values(list).ok_or_else(|| syntax("unbalanced brackets or quotes"))?;
        if values.iter().any(String::is_empty) {
            return Err(syntax(
                "an empty value (two commas in a row, or a trailing comma)",
            ));
        }
        // The key as `--set` checks it.
        let first = checked_set(key, &values[0]).map_err(|m| SweepError::Param {
            param: s.to_string(),
            message: m,
        })?;
        Ok(Self {
            key: first.key,
            values,
        })
    }
}

/// Splits `a,b,[c,d],"e,f"` at the commas outside brackets, braces and quotes; `None` when they do not balance.
fn split_values(list: &str) -> Option<Vec<String>> {
    let (mut out, mut cur, mut depth, mut quote) = (Vec::new(), String::new(), 0i32, None);
    for c in list.chars() {
        match (quote, c) {
            (Some(q), _) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(c),
            (None, '[' | '{') => depth += 1,
            (None, ']' | '}') => depth -= 1,
            (None, ',') if depth == 0 => {
                out.push(cur.trim().to_string());
                cur.clear();
                continue;
            }
            _ => {}
        }
        if depth < 0 {
            return None;
        }
        cur.push(c);
    }
    if depth != 0 || quote.is_some() {
        return None;
    }
    out.push(cur.trim().to_string());
    Some(out)
}

/// `--set key=value` with the checks of its parser.
fn checked_set(key: &str, value: &str) -> Result<Override, String> {
    format!("{key}={value}").parse()
}

/// A sweep that cannot be carried out as asked.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error("--param {param:?}: {message}")]
    Param { param: String, message: String },
    #[error("--param {0} is given twice: give all its values in one --param")]
    DuplicateKey(String),
    #[error("sweep needs at least one --param KEY=v1,v2,…")]
    NoParams,
    #[error("the grid has {0} points, more than the limit of {MAX_POINTS}")]
    TooManyPoints(u128),
    #[error("--point {point}: the grid has {points} points (0..={})", points - 1)]
    NoSuchPoint { point: usize, points: usize },
    #[error("point {point} ({values}): {message}")]
    Point {
        point: usize,
        values: String,
        message: String,
    },
    #[error(
        "{dir}: {message}; carry out the point (`ekfslam sweep … --point {point}`) before --collect"
    )]
    NotCarriedOut {
        dir: PathBuf,
        point: usize,
        message: String,
    },
}

/// Why `ekfslam sweep` failed: the sweep itself, or a point's study.
#[derive(Debug, thiserror::Error)]
pub enum SweepFailed {
    /// Boxed, as are the others: their messages carry several paths.
    #[error(transparent)]
    Sweep(Box<SweepError>),
    #[error(transparent)]
    Study(Box<McError>),
    #[error(transparent)]
    Output(#[from] OutputError),
}

impl From<SweepError> for SweepFailed {
    fn from(e: SweepError) -> Self {
        Self::Sweep(Box::new(e))
    }
}

impl From<McError> for SweepFailed {
    fn from(e: McError) -> Self {
        Self::Study(Box::new(e))
    }
}

/// What `ekfslam sweep` is asked to do.
pub struct SweepRequest {
    /// The scenario every point starts from, and the overrides shared by every point (`--seed`, `--steps`, the
    /// `--set`s; a `--param` key wins over a `--set` of the same key).
    pub scenario: PathBuf,
    pub overrides: Vec<Override>,
    /// The study every point carries out (each point's study goes into its own folder of `out`, unrecorded).
    pub study: Study,
    pub params: Vec<Param>,
    pub out: PathBuf,
    /// Only this point's study (no table).
    pub point: Option<usize>,
    /// No study: the table from the point folders.
    pub collect: bool,
    /// Draw each study's progress bar on stderr when it is a terminal.
    pub progress: bool,
}

/// One point of the grid: its values, in `--param` order.
#[derive(Clone, Debug)]
pub struct Point {
    pub index: usize,
    pub values: Vec<(String, String)>,
}

impl Point {
    pub fn dir_name(&self) -> String {
        format!("point_{:03}", self.index)
    }
    fn label(&self) -> String {
        self.values
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The grid, first axis slowest.
pub fn grid(params: &[Param]) -> Result<Vec<Point>, SweepError> {
    if params.is_empty() {
        return Err(SweepError::NoParams);
    }
    for (i, p) in params.iter().enumerate() {
        if params[..i].iter().any(|q| q.key == p.key) {
            return Err(SweepError::DuplicateKey(p.key.clone()));
        }
    }
    let n: u128 = params.iter().map(|p| p.values.len() as u128).product();
    if n > MAX_POINTS as u128 {
        return Err(SweepError::TooManyPoints(n));
    }
    let mut points = Vec::with_capacity(n as usize);
    for index in 0..n as usize {
        let mut rest = index;
        let mut values = vec![(String::new(), String::new()); params.len()];
        for (slot, p) in values.iter_mut().zip(params).rev() {
            let k = p.values.len();
            *slot = (p.key.clone(), p.values[rest % k].clone());
            rest /= k;
        }
        points.push(Point { index, values });
    }
    Ok(points)
}

/// What `ekfslam sweep` produced.
pub struct SweepOutcome {
    /// `None` for `--point K` (one study, no table).
    pub summary: Option<SweepSummary>,
    pub files: Vec<PathBuf>,
}

fn toml_to_json(text: &str) -> serde_json::Value {
    toml::from_str::<toml::Table>(&format!("v = {text}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .and_then(|v| serde_json::to_value(v).ok())
        .unwrap_or_else(|| serde_json::Value::String(text.to_string()))
}

impl SweepRequest {
    /// Point `p`'s overrides: the shared ones, then the point's values.
    fn overrides(&self, p: &Point) -> Vec<Override> {
        let mut sets = self.overrides.clone();
        sets.extend(p.values.iter().map(|(k, v)| Override::set(k, v)));
        sets
    }

    /// Point `p`'s outputs: its own folder of `out`, unrecorded.
    fn outputs(&self, p: &Point) -> Outputs {
        Outputs {
            out: Some(self.out.join(p.dir_name())),
            sink: None,
            no_record: true,
            progress: self.progress,
        }
    }
}

/// Runs the sweep: every point is loaded and checked first (nothing is written for a bad one), then its study
/// is carried out in turn (each uses every worker thread), then the table is written.
pub fn run(req: &SweepRequest) -> Result<SweepOutcome, SweepFailed> {
    let points = grid(&req.params)?;
    if let Some(k) = req.point
        && k >= points.len()
    {
        return Err(SweepError::NoSuchPoint {
            point: k,
            points: points.len(),
        }
        .into());
    }
    mc::check_threads(req.study.threads)?;
    // Every point's scenario is loaded and checked once, before any study starts.
    let mut configs = Vec::with_capacity(points.len());
    for p in &points {
        let point_error = |e: &(dyn std::error::Error + 'static)| SweepError::Point {
            point: p.index,
            values: p.label(),
            message: error_message(e),
        };
        let cfg = load_config(&req.scenario, &req.overrides(p)).map_err(|e| point_error(&e))?;
        mc::check_study(&cfg, req.study.runs, req.study.confidence).map_err(|e| point_error(&e))?;
        configs.push(cfg);
    }
    let selected: Vec<&Point> = match req.point {
        Some(k) => vec![&points[k]],
        None => points.iter().collect(),
    };
    if !req.collect {
        for p in &selected {
            let cfg = &configs[p.index];
            mc::run(cfg, &configured(cfg), &req.study, &req.outputs(p))?;
        }
    }
    if req.point.is_some() {
        return Ok(SweepOutcome {
            summary: None,
            files: vec![req.out.join(selected[0].dir_name())],
        });
    }
    let mut rows = Vec::with_capacity(points.len());
    for (p, cfg) in points.iter().zip(&configs) {
        rows.push(row_of(req, p, &cfg.scenario_toml())?);
    }
    let first = &configs[0];
    let summary = SweepSummary {
        scenario: first.name.clone(),
        runs: req.study.runs,
        confidence: req.study.confidence,
        base_seed: first.seed,
        params: req.params.iter().map(|p| p.key.clone()).collect(),
        points: rows,
        version: VERSION.to_string(),
    };
    let mut files = ResultFiles::create(&req.out)?;
    files.text(name::SWEEP_CSV, &csv_text(&summary, &req.params))?;
    files.json(name::SWEEP, &summary)?;
    Ok(SweepOutcome {
        summary: Some(summary),
        files: files.into_paths(),
    })
}

/// Point `p`'s row, from its folder's `mc_summary.json`, checked to be the study of this point.
fn row_of(req: &SweepRequest, p: &Point, scenario_toml: &str) -> Result<SweepRow, SweepError> {
    let dir = req.out.join(p.dir_name());
    let missing = |message: String| SweepError::NotCarriedOut {
        dir: dir.clone(),
        point: p.index,
        message,
    };
    let read = |name: &str| {
        std::fs::read_to_string(dir.join(name)).map_err(|e| missing(format!("{name}: {e}")))
    };
    if read(name::SCENARIO)? != scenario_toml {
        return Err(missing(
            "its scenario.toml is not this point's scenario".into(),
        ));
    }
    let s: serde_json::Value = serde_json::from_str(&read(name::MC_SUMMARY)?)
        .map_err(|e| missing(format!("mc_summary.json: {e}")))?;
    let (runs, confidence) = (req.study.runs, req.study.confidence);
    if s["runs"] != runs || s["confidence"].as_f64() != Some(confidence) {
        return Err(missing(format!(
            "its study has {} runs at confidence {}, not {} at {}",
            s["runs"], s["confidence"], runs, confidence
        )));
    }
    let f = |k: &str| s[k].as_f64();
    Ok(SweepRow {
        point: p.index,
        dir: p.dir_name(),
        params: p
            .values
            .iter()
            .map(|(k, v)| (k.clone(), toml_to_json(v)))
            .collect(),
        verdict: s["verdict"].as_str().unwrap_or("").to_string(),
        anees_pose: f("anees_pose"),
        anees_pose_median: f("anees_pose_median"),
        position_rmse_m: f("position_rmse_m"),
        heading_rmse_rad: f("heading_rmse_rad"),
        anees_map_per_dof: f("anees_map_per_dof"),
        mean_nis_per_dof: f("mean_nis_per_dof"),
    })
}

/// `sweep.csv`: one column per parameter (its TOML value), then the point's results.
fn csv_text(s: &SweepSummary, params: &[Param]) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header = vec!["point".to_string(), "dir".to_string()];
    header.extend(params.iter().map(|p| p.key.clone()));
    header.extend(
        [
            "verdict",
            "anees_pose",
            "anees_pose_median",
            "position_rmse_m",
            "heading_rmse_rad",
            "anees_map_per_dof",
            "mean_nis_per_dof",
        ]
        .map(String::from),
    );
    let num = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    // Writing into a Vec cannot fail.
    let _ = w.write_record(&header);
    for r in &s.points {
        let mut rec = vec![r.point.to_string(), r.dir.clone()];
        rec.extend(params.iter().map(|p| {
            r.params
                .get(&p.key)
                .map(|v| match v {
                    serde_json::Value::String(s) => s.clone(),
                    v => v.to_string(),
                })
                .unwrap_or_default()
        }));
        rec.push(r.verdict.clone());
        rec.extend(
            [
                r.anees_pose,
                r.anees_pose_median,
                r.position_rmse_m,
                r.heading_rmse_rad,
                r.anees_map_per_dof,
                r.mean_nis_per_dof,
            ]
            .map(num),
        );
        let _ = w.write_record(&rec);
    }
    String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
}

/// The human-readable table.
pub fn format_table(s: &SweepSummary) -> String {
    let f = |v: Option<f64>| v.map_or("—".to_string(), |v| format!("{v:.3}"));
    let mut out = format!(
        "sweep of {} — {} points, {} runs each, {:.0} % confidence, base seed {}\n\n  {:<6} {:<48} {:>10} {:>10} {:>10}  {}\n",
        s.scenario,
        s.points.len(),
        s.runs,
        100.0 * s.confidence,
        s.base_seed,
        "point",
        "parameters",
        "ANEES",
        "median",
        "pos. RMSE",
        "verdict"
    );
    for r in &s.points {
        let params = s
            .params
            .iter()
            .map(|k| {
                format!(
                    "{k}={}",
                    r.params.get(k).unwrap_or(&serde_json::Value::Null)
                )
            })
            .collect::<Vec<_>>()
            .join(" ");
        out.push_str(&format!(
            "  {:<6} {:<48} {:>10} {:>10} {:>10}  {}\n",
            r.point,
            params,
            f(r.anees_pose),
            f(r.anees_pose_median),
            f(r.position_rmse_m),
            r.verdict
        ));
    }
    out
}
