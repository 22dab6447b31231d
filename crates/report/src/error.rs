use std::path::PathBuf;

use ekfslam_results::files;

/// Why a report could not be made. Every variant names the file (and where it helps, the line and key).
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error(
        "{dir}: not a result folder: it has no {} (a run, from `ekfslam run --out`), {} (a Monte-Carlo study, \
         from `ekfslam mc --out`) or {} (a comparison, from `ekfslam compare --out`)",
        files::SUMMARY,
        files::MC_SUMMARY,
        files::COMPARE
    )]
    NotAResultFolder { dir: PathBuf },
    #[error("{path}: cannot read: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    /// Not JSON at all, or JSON without what the file's type requires: the key where it is known, and
    /// serde_json's line and column.
    #[error(
        "{path}: {}{source}",
        match (source.is_data(), key) {
            (false, _) => "not valid JSON: ".to_string(),
            (true, Some(key)) => format!("key `{key}`: "),
            (true, None) => String::new(),
        }
    )]
    Json {
        path: PathBuf,
        key: Option<String>,
        source: serde_json::Error,
    },
    #[error("{path}: not valid TOML: {message}")]
    Toml { path: PathBuf, message: String },
    #[error("{path}: not a valid CSV file: {source}")]
    Csv { path: PathBuf, source: csv::Error },
    #[error("{path}: has a header but no rows")]
    NoRows { path: PathBuf },
    #[error("{path}: key `{key}`: {problem}")]
    Key {
        path: PathBuf,
        key: String,
        problem: Problem,
    },
    #[error("{path}:{line}: record {record}, column `{column}`: {problem}")]
    Cell {
        path: PathBuf,
        line: u64,
        record: u64,
        column: String,
        problem: Problem,
    },
    /// A record that does not fit the file's row type as a whole (a required column the header lacks).
    #[error("{path}:{line}: record {record}: {message}")]
    Record {
        path: PathBuf,
        line: u64,
        record: u64,
        message: String,
    },
    #[error("figure `{figure}`: {message}")]
    Draw { figure: String, message: String },
    #[error("the embedded font could not be loaded")]
    Font,
    #[error("{path}: cannot write: {message}")]
    Write { path: PathBuf, message: String },
}

/// What is wrong with a value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Problem {
    #[error("is missing")]
    Missing,
    #[error("expected {expected}, found `{found}`")]
    WrongType {
        expected: &'static str,
        found: String,
    },
    #[error("is not finite: `{found}`")]
    NotFinite { found: String },
    #[error("{0}")]
    Invalid(String),
}
