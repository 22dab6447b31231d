//! Studies beyond one machine: `ekfslam mc … --shard I/N --out DIR_I` carries out the I-th of N consecutive
//! slices of the runs and leaves its accumulation in `DIR_I/mc_state.cbor`; `ekfslam merge DIR_0 … --out DIR`
//! merges the slices in run order into the files of the unsharded study, byte for byte (except `mc_timing.json`,
//! and the recording's Rerun ids and clock).
//!
//! Why the bytes are the same: every sum of the study is exact until it is read (`ExactSum`),
//! every count is an integer, the exact quantiles keep every value (in run order), the sketches add integer bin
//! counts, and what is kept per run (the verdict's samples, `mc_runs.csv`, the bumped seeds) is concatenated in
//! run order. So the merged accumulation is the one a single process would have made, and it is finished by the
//! same code. Shard I of N of M runs has the runs ⌊I·M/N⌋ … ⌊(I+1)·M/N⌋ − 1 with their usual seeds
//! (`run_seed(base, i)`), and the quantile mode of the whole study.
//!
//! The state file is CBOR (exact f64, infinities included), versioned, and carries the study's identity — the
//! resolved `scenario.toml`, base seed, runs, steps, confidence, ekfslam version — so that shards of different
//! studies, duplicates and gaps are refused, naming the folder. It is written last: a folder without it is not a
//! finished shard.

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use ekfslam_harness::VERSION;
use ekfslam_harness::destination::{Outputs, prepare_outputs};
use ekfslam_harness::filter::{FilterFactory, configured};
use ekfslam_harness::output;
use ekfslam_harness::recorder as rec;
use ekfslam_harness::source::open_source;
use ekfslam_results::files as name;
use ekfslam_scenario::{ConfigError, RunConfig, load_config};

use super::accumulation::Accumulation;
use super::record::record;
use super::runs::accumulate;
use super::study::{McError, Study, run_seed};
use super::summary::{McSummary, McTiming};
use super::trace::{FAINT_RUNS, run_traced};
use super::{McOutcome, StepTable, write_study_files};

/// The accumulator state a shard leaves in its folder.
pub const STATE_FILE: &str = "mc_state.cbor";
/// Its format: bumped whenever what it holds changes meaning.
pub const STATE_FORMAT_VERSION: u32 = 2;
const STATE_FORMAT: &str = "ekfslam-mc-shard";
const RUNS_FILE: &str = name::MC_RUNS;

/// `--shard I/N`: the I-th (from 0) of N slices of a study's runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    /// Its runs among `runs`: consecutive, disjoint, covering all of them over the N shards.
    pub fn runs(&self, runs: usize) -> std::ops::Range<usize> {
        let at = |i: usize| (runs as u128 * i as u128 / self.count as u128) as usize;
        at(self.index)..at(self.index + 1)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = ShardError;
    fn from_str(s: &str) -> Result<Self, ShardError> {
        let bad = || ShardError::Syntax(s.to_string());
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Self { index, count })
    }
}

/// A shard that cannot be made, or shards that cannot be merged.
#[derive(Debug, thiserror::Error)]
pub enum ShardError {
    #[error(
        "--shard {0:?}: expected I/N with 0 <= I < N (the I-th of N slices of the runs, from 0), e.g. --shard 0/4"
    )]
    Syntax(String),
    #[error("--shard {shard}: {count} shards of {runs} runs would leave some empty: use at most {runs} shards", count = shard.count)]
    TooManyShards { shard: Shard, runs: usize },
    #[error("--shard needs --out DIR: the shard's state is written there for `ekfslam merge`")]
    NoOut,
    #[error(
        "{dir}: no {STATE_FILE}: not a finished shard (written last by `ekfslam mc … --shard I/N --out DIR`)"
    )]
    NotAShard { dir: PathBuf },
    #[error("{path}: {message}")]
    Read { path: PathBuf, message: String },
    #[error(
        "{dir}: written by ekfslam {found_version} (state format {found_format}); this is ekfslam {VERSION} (format \
         {STATE_FORMAT_VERSION}): run the shards and the merge with the same version"
    )]
    Version {
        dir: PathBuf,
        found_version: String,
        found_format: u32,
    },
    #[error(
        "{dir} is a shard of another study than {first}: its {what} differs ({found} vs {expected})"
    )]
    Mismatch {
        dir: PathBuf,
        first: PathBuf,
        what: &'static str,
        found: String,
        expected: String,
    },
    #[error("{a} and {b} are both shard {shard}")]
    Duplicate {
        a: PathBuf,
        b: PathBuf,
        shard: Shard,
    },
    #[error(
        "missing shard(s) {missing}: merge needs all {count} shards of the study (given: {given})"
    )]
    Missing {
        missing: String,
        count: usize,
        given: String,
    },
    #[error("{path}: {message}")]
    RunsFile { path: PathBuf, message: String },
    #[error("merge --out {0} is one of the shard folders: choose another folder")]
    OutIsShard(PathBuf),
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The study itself failed (a run, a file, the recording); boxed, as it is large.
    #[error(transparent)]
    Study(Box<McError>),
}

impl From<McError> for ShardError {
    fn from(e: McError) -> Self {
        Self::Study(Box::new(e))
    }
}

impl From<output::OutputError> for ShardError {
    fn from(e: output::OutputError) -> Self {
        McError::from(e).into()
    }
}

impl From<rec::RecorderError> for ShardError {
    fn from(e: rec::RecorderError) -> Self {
        McError::from(e).into()
    }
}

/// What makes two shards parts of one study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct StudyKey {
    /// The resolved scenario (`scenario.toml`), overrides applied.
    scenario_toml: String,
    scenario: String,
    base_seed: u64,
    runs: usize,
    steps: u64,
    confidence: f64,
    shards: usize,
}

impl StudyKey {
    /// The first field in which `self` differs from `other`: (name, found, expected).
    fn difference(&self, other: &StudyKey) -> Option<(&'static str, String, String)> {
        let f = |what, a: &dyn std::fmt::Display, b: &dyn std::fmt::Display| {
            Some((what, a.to_string(), b.to_string()))
        };
        if self.scenario != other.scenario {
            return f("scenario name", &self.scenario, &other.scenario);
        }
        if self.base_seed != other.base_seed {
            return f("base seed", &self.base_seed, &other.base_seed);
        }
        if self.runs != other.runs {
            return f("--runs", &self.runs, &other.runs);
        }
        if self.shards != other.shards {
            return f("shard count N", &self.shards, &other.shards);
        }
        if self.steps != other.steps {
            return f("steps", &self.steps, &other.steps);
        }
        if self.confidence.to_bits() != other.confidence.to_bits() {
            return f("--confidence", &self.confidence, &other.confidence);
        }
        if self.scenario_toml != other.scenario_toml {
            let line = self
                .scenario_toml
                .lines()
                .zip(other.scenario_toml.lines())
                .position(|(a, b)| a != b)
                .unwrap_or(0);
            let at = |t: &str| t.lines().nth(line).unwrap_or("").to_string();
            return Some((
                "resolved scenario.toml",
                format!("line {}: {:?}", line + 1, at(&self.scenario_toml)),
                format!("{:?}", at(&other.scenario_toml)),
            ));
        }
        None
    }
}

/// `mc_state.cbor`. `merge` checks every shard with its accumulation skipped (`A = IgnoredAny`), then reads the
/// shards' accumulations one at a time.
#[derive(Serialize, Deserialize)]
struct ShardState<A = Accumulation> {
    format: String,
    format_version: u32,
    ekfslam_version: String,
    study: StudyKey,
    shard: Shard,
    first_run: usize,
    end_run: usize,
    /// Timing (merged into `mc_timing.json`, which is not compared).
    seconds: f64,
    threads: usize,
    accumulation: A,
}

/// A shard's state without its accumulation.
type ShardHeader = ShardState<serde::de::IgnoredAny>;

/// What one shard wrote.
pub struct ShardOutcome {
    pub shard: Shard,
    pub runs: std::ops::Range<usize>,
    pub timing: McTiming,
    pub files: Vec<PathBuf>,
}

/// `ekfslam mc … --shard I/N --out DIR`: the shard's runs, their `mc_runs.csv` rows, `scenario.toml`,
/// `mc_timing.json` and, last, [`STATE_FILE`]. Never recorded (the merge records the study).
pub fn run_shard(
    s: &RunConfig,
    filter: &dyn FilterFactory,
    req: &Study,
    shard: Shard,
    outputs: &Outputs,
) -> Result<ShardOutcome, ShardError> {
    let out = outputs.out.as_deref().ok_or(ShardError::NoOut)?;
    req.check(s)?;
    open_source(s, run_seed(s.seed, 0)).map_err(McError::from)?;
    let pool = req.pool()?;
    if shard.count > req.runs {
        return Err(ShardError::TooManyShards {
            shard,
            runs: req.runs,
        });
    }
    let range = shard.runs(req.runs);
    let (_, files) = prepare_outputs(s, None, Some(out), true, None)?;
    let mut files = files.ok_or(ShardError::NoOut)?;
    let mut runs_file = files.csv_stream(RUNS_FILE)?;
    let started = Instant::now();
    let acc = accumulate(
        s,
        filter,
        req,
        outputs.progress,
        &pool,
        range.clone(),
        Some(&mut runs_file),
        &mut Vec::new(),
    )?;
    let seconds = started.elapsed().as_secs_f64();
    let timing = McTiming {
        runs: range.len(),
        threads: pool.current_num_threads(),
        seconds,
        runs_per_second: range.len() as f64 / seconds.max(1e-9),
        update_s_per_scan: acc.update_s_per_scan(),
        version: VERSION.to_string(),
    };
    let state = ShardState {
        format: STATE_FORMAT.to_string(),
        format_version: STATE_FORMAT_VERSION,
        ekfslam_version: VERSION.to_string(),
        study: StudyKey {
            scenario_toml: s.scenario_toml(),
            scenario: s.name.clone(),
            base_seed: s.seed,
            runs: req.runs,
            steps: s.steps,
            confidence: req.confidence,
            shards: shard.count,
        },
        shard,
        first_run: range.start,
        end_run: range.end,
        seconds,
        threads: timing.threads,
        accumulation: acc,
    };
    let mut bytes = Vec::new();
    ciborium::into_writer(&state, &mut bytes).map_err(|e| output::OutputError {
        path: out.join(STATE_FILE),
        message: e.to_string(),
    })?;
    files.finished(runs_file.finish()?);
    files.text(name::SCENARIO, &s.scenario_toml())?;
    files.json(name::MC_TIMING, &timing)?;
    // Last, so that its presence means the shard is complete; on failure the shard's other files go too.
    let state_path = out.join(STATE_FILE);
    if let Err(e) = output::check_target(&state_path, &[])
        .and_then(|()| output::write_atomic(&state_path, &bytes))
    {
        for p in files.into_paths() {
            let _ = std::fs::remove_file(p);
        }
        return Err(e.into());
    }
    files.finished(state_path);
    Ok(ShardOutcome {
        shard,
        runs: range,
        timing,
        files: files.into_paths(),
    })
}

/// What `ekfslam merge` is asked to do.
pub struct MergeRequest {
    /// The shard folders, in any order.
    pub dirs: Vec<PathBuf>,
    pub out: PathBuf,
    /// `None`: `<name>-mc.rrd` in `out` unless `no_record`.
    pub sink: Option<rec::Sink>,
    pub no_record: bool,
}

fn read_state<A: serde::de::DeserializeOwned>(dir: &Path) -> Result<ShardState<A>, ShardError> {
    let path = dir.join(STATE_FILE);
    let file = match std::fs::File::open(&path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(ShardError::NotAShard {
                dir: dir.to_path_buf(),
            });
        }
        Err(e) => {
            return Err(ShardError::Read {
                path,
                message: e.to_string(),
            });
        }
    };
    // The header first, so that another version's state is refused by its version, not by a decoding error.
    #[derive(Deserialize)]
    struct Header {
        format: String,
        format_version: u32,
        ekfslam_version: String,
    }
    let read = |e: &dyn std::fmt::Display| ShardError::Read {
        path: path.clone(),
        message: format!("not a shard state ({e})"),
    };
    let header: Header =
        ciborium::from_reader(std::io::BufReader::new(&file)).map_err(|e| read(&e))?;
    if header.format != STATE_FORMAT {
        return Err(read(&format!("format {:?}", header.format)));
    }
    if header.format_version != STATE_FORMAT_VERSION || header.ekfslam_version != VERSION {
        return Err(ShardError::Version {
            dir: dir.to_path_buf(),
            found_version: header.ekfslam_version,
            found_format: header.format_version,
        });
    }
    let file = std::fs::File::open(&path).map_err(|e| read(&e))?;
    ciborium::from_reader(std::io::BufReader::new(file)).map_err(|e| read(&e))
}

/// The shards of one study, checked (same study, each shard once, none missing), in shard order.
fn gather(dirs: &[PathBuf]) -> Result<Vec<(PathBuf, ShardHeader)>, ShardError> {
    let mut shards: Vec<(PathBuf, ShardHeader)> = Vec::with_capacity(dirs.len());
    for dir in dirs {
        let state: ShardHeader = read_state(dir)?;
        if let Some((first, f)) = shards.first()
            && let Some((what, found, expected)) = state.study.difference(&f.study)
        {
            return Err(ShardError::Mismatch {
                dir: dir.clone(),
                first: first.clone(),
                what,
                found,
                expected,
            });
        }
        if let Some((other, _)) = shards.iter().find(|(_, s)| s.shard == state.shard) {
            return Err(ShardError::Duplicate {
                a: other.clone(),
                b: dir.clone(),
                shard: state.shard,
            });
        }
        let expected = state.shard.runs(state.study.runs);
        if (state.first_run, state.end_run) != (expected.start, expected.end) {
            return Err(ShardError::Read {
                path: dir.join(STATE_FILE),
                message: format!(
                    "shard {} holds runs {}..{}, not {}..{}",
                    state.shard, state.first_run, state.end_run, expected.start, expected.end
                ),
            });
        }
        shards.push((dir.clone(), state));
    }
    shards.sort_by_key(|(_, s)| s.shard.index);
    let count = shards.first().map_or(0, |(_, s)| s.shard.count);
    let missing: Vec<String> = (0..count)
        .filter(|i| !shards.iter().any(|(_, s)| s.shard.index == *i))
        .map(|i| format!("{i}/{count}"))
        .collect();
    if !missing.is_empty() {
        return Err(ShardError::Missing {
            missing: missing.join(", "),
            count,
            given: shards
                .iter()
                .map(|(d, s)| format!("{} = {}", d.display(), s.shard))
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    Ok(shards)
}

/// The shards' `mc_runs.csv`, one header, rows in run order (each shard's rows checked against its runs).
fn merged_runs_file(shards: &[(PathBuf, ShardHeader)]) -> Result<String, ShardError> {
    let mut out = String::new();
    let mut header: Option<String> = None;
    for (dir, state) in shards {
        let path = dir.join(RUNS_FILE);
        let bad = |message: String| ShardError::RunsFile {
            path: path.clone(),
            message,
        };
        let text = std::fs::read_to_string(&path).map_err(|e| bad(e.to_string()))?;
        let (head, body) = text
            .split_once('\n')
            .ok_or_else(|| bad("no header line".into()))?;
        match &header {
            None => {
                out.push_str(head);
                out.push('\n');
                header = Some(head.to_string());
            }
            Some(h) if h != head => return Err(bad(format!("header {head:?} differs from {h:?}"))),
            Some(_) => {}
        }
        let rows = body.lines().count();
        let first_cells: Vec<&str> = body
            .lines()
            .map(|l| l.split(',').next().unwrap_or(""))
            .collect();
        let expected: Vec<String> = (state.first_run..state.end_run)
            .map(|i| i.to_string())
            .collect();
        if rows != expected.len() || first_cells.iter().zip(&expected).any(|(a, b)| a != b) {
            return Err(bad(format!(
                "expected one row for each of the runs {}..{} in order, found {rows} rows",
                state.first_run, state.end_run
            )));
        }
        out.push_str(body);
    }
    Ok(out)
}

/// `ekfslam merge`: the shards' accumulations merged in run order, finished into the unsharded study's files.
pub fn merge(req: &MergeRequest) -> Result<McOutcome, ShardError> {
    let out_canon = std::fs::canonicalize(&req.out).ok();
    for d in &req.dirs {
        if out_canon.is_some() && std::fs::canonicalize(d).ok() == out_canon {
            return Err(ShardError::OutIsShard(req.out.clone()));
        }
    }
    let shards = gather(&req.dirs)?;
    let runs_text = merged_runs_file(&shards)?;
    let (first_dir, first) = &shards[0];
    let study = first.study.clone();
    let scenario = first_dir.join(name::SCENARIO);
    let s = load_config(&scenario, &[])?;
    if (s.name.as_str(), s.seed, s.steps) != (study.scenario.as_str(), study.base_seed, study.steps)
    {
        return Err(ShardError::Read {
            path: scenario,
            message: format!(
                "does not load back to the study of its state (scenario {:?}, seed {}, {} steps)",
                study.scenario, study.base_seed, study.steps
            ),
        });
    }
    let mc_req = Study {
        runs: study.runs,
        threads: None,
        confidence: study.confidence,
    };
    let (sink, files) = prepare_outputs(
        &s,
        req.sink.as_ref(),
        Some(&req.out),
        req.no_record,
        Some(PathBuf::from(format!("{}-mc.rrd", study.scenario))),
    )?;
    let mut files = files.ok_or(ShardError::NoOut)?;

    let (mut seconds, mut threads) = (0.0, 0);
    let mut acc: Option<Accumulation> = None;
    for (dir, header) in shards {
        // Read again, in full: one shard's accumulation in memory at a time.
        let state: ShardState = read_state(&dir)?;
        if state.shard != header.shard || state.study != header.study {
            return Err(ShardError::Read {
                path: dir.join(STATE_FILE),
                message: "changed while the merge read it".into(),
            });
        }
        seconds += state.seconds;
        threads = threads.max(state.threads);
        match acc.as_mut() {
            None => acc = Some(state.accumulation),
            Some(a) => a
                .merge(state.accumulation)
                .ok_or_else(|| ShardError::Read {
                    path: dir.join(STATE_FILE),
                    message: "its accumulators were set up differently from the first shard's"
                        .into(),
                })?,
        }
    }
    let acc = acc.ok_or(ShardError::Missing {
        missing: "all".into(),
        count: 0,
        given: String::new(),
    })?;
    let timing = McTiming {
        runs: study.runs,
        threads,
        seconds,
        runs_per_second: study.runs as f64 / seconds.max(1e-9),
        update_s_per_scan: acc.update_s_per_scan(),
        version: VERSION.to_string(),
    };
    let (table, summary): (StepTable, McSummary) = acc.finish(&s, &mc_req)?;
    let rrd = match &sink {
        Some(sink) => {
            // The recording shows the first runs faintly and run 0 in full: carried out again here (the same
            // seeds give the same runs).
            let filter = configured(&s);
            let design = mc_req.design(&s)?;
            let faint = (0..FAINT_RUNS.min(study.runs))
                .map(|i| {
                    run_traced(&s, &filter, &design, i, run_seed(s.seed, i)).map(|(trace, _)| trace)
                })
                .collect::<Result<Vec<_>, _>>()?;
            record(&s, &filter, sink, study.runs, &faint, &table)?
        }
        None => None,
    };
    files.text(RUNS_FILE, &runs_text)?;
    write_study_files(&mut files, &study.scenario_toml, &table, &summary, &timing)?;
    Ok(McOutcome {
        summary,
        timing,
        files: files.into_paths(),
        rrd,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shards_slice_the_runs_consecutively_and_completely() {
        for runs in [1, 7, 64, 70, 1001] {
            for count in 1..=runs.min(13) {
                let mut next = 0;
                for index in 0..count {
                    let r = Shard { index, count }.runs(runs);
                    assert_eq!(r.start, next, "{index}/{count} of {runs}");
                    assert!(!r.is_empty(), "{index}/{count} of {runs} is empty");
                    next = r.end;
                }
                assert_eq!(next, runs);
            }
        }
    }

    #[test]
    fn shard_arguments_parse_or_say_what_is_expected() {
        assert_eq!(
            "2/4".parse::<Shard>().unwrap(),
            Shard { index: 2, count: 4 }
        );
        for bad in ["4/4", "0/0", "1", "a/4", "-1/4", "1/2/3"] {
            let e = bad.parse::<Shard>().unwrap_err().to_string();
            assert!(e.contains("I/N"), "{bad}: {e}");
        }
    }

    #[test]
    fn a_state_of_another_format_version_is_refused_by_its_version() {
        #[derive(Serialize)]
        struct Old {
            format: &'static str,
            format_version: u32,
            ekfslam_version: &'static str,
        }
        let dir = tempfile::tempdir().unwrap();
        let mut bytes = Vec::new();
        let old = Old {
            format: STATE_FORMAT,
            format_version: STATE_FORMAT_VERSION + 1,
            ekfslam_version: VERSION,
        };
        ciborium::into_writer(&old, &mut bytes).unwrap();
        std::fs::write(dir.path().join(STATE_FILE), &bytes).unwrap();
        let e = read_state::<serde::de::IgnoredAny>(dir.path())
            .err()
            .unwrap();
        assert!(matches!(e, ShardError::Version { .. }), "{e}");
        assert!(e.to_string().contains("same version"), "{e}");
    }
}
