//! Reading the result files into the types their writers serialise (`ekfslam_results`), so that every file name,
//! key and column is defined once, there. Extra keys and columns are ignored; a missing file, malformed text or a
//! value that does not fit its type is an error naming the file and where: serde_json's key, line and column for
//! JSON, the line, record and column for CSV.

use std::path::Path;

use serde::de::DeserializeOwned;

use crate::error::{Problem, ReportError};

pub(crate) fn read_text(path: &Path) -> Result<String, ReportError> {
    std::fs::read_to_string(path).map_err(|source| ReportError::Read {
        path: path.to_path_buf(),
        source,
    })
}

/// A JSON result file as its type.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T, ReportError> {
    read_json_with_parts::<T>(path, &[])
}

/// A part of a JSON type flattened into it (`#[serde(flatten)]`), read on its own: serde reads such a part after
/// its object, so an error inside it has neither key nor place; read alone, it has both.
pub type Part = fn(&str) -> Option<(String, serde_json::Error)>;

/// The [`Part`] of type `P`: the key and error of reading the text as `P`, when the error has a key.
pub fn part<P: DeserializeOwned>(text: &str) -> Option<(String, serde_json::Error)> {
    match deserialize::<P>(text) {
        Err((Some(key), source)) => Some((key, source)),
        _ => None,
    }
}

/// [`read_json`] of a type with flattened parts (`summary.json`).
pub fn read_json_with_parts<T: DeserializeOwned>(
    path: &Path,
    parts: &[Part],
) -> Result<T, ReportError> {
    let text = read_text(path)?;
    deserialize(&text).map_err(|(key, source)| {
        let (key, source) = match key {
            None if source.is_data() => parts
                .iter()
                .find_map(|part| part(&text))
                .map_or((None, source), |(key, source)| (Some(key), source)),
            key => (key, source),
        };
        ReportError::Json {
            path: path.to_path_buf(),
            key,
            source,
        }
    })
}

/// The value, or the error with the key it is at (none for the whole file).
fn deserialize<T: DeserializeOwned>(text: &str) -> Result<T, (Option<String>, serde_json::Error)> {
    let mut json = serde_json::Deserializer::from_str(text);
    let value = serde_path_to_error::deserialize(&mut json).map_err(|e| {
        let key = e.path().to_string();
        ((key != ".").then_some(key), e.into_inner())
    })?;
    json.end().map_err(|e| (None, e))?;
    Ok(value)
}

/// [`read_json`] of a file the folder may lack (the timing files).
pub fn read_json_optional<T: DeserializeOwned>(path: &Path) -> Result<Option<T>, ReportError> {
    if path.exists() {
        read_json(path).map(Some)
    } else {
        Ok(None)
    }
}

/// The rows of a CSV result file, at least one.
pub fn read_rows<T: DeserializeOwned>(path: &Path) -> Result<Vec<T>, ReportError> {
    rows_of(path, &read_text(path)?)
}

/// The rows of a CSV file that may be empty: a writer given no rows writes no header either (a map without
/// landmarks). A header without rows is still an error.
pub fn read_rows_unless_empty<T: DeserializeOwned>(path: &Path) -> Result<Vec<T>, ReportError> {
    let text = read_text(path)?;
    if text.trim().is_empty() {
        return Ok(Vec::new());
    }
    rows_of(path, &text)
}

fn rows_of<T: DeserializeOwned>(path: &Path, text: &str) -> Result<Vec<T>, ReportError> {
    let csv_error = |source| ReportError::Csv {
        path: path.to_path_buf(),
        source,
    };
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let header = reader.headers().map_err(csv_error)?.clone();
    let mut rows = Vec::new();
    for (i, record) in reader.records().enumerate() {
        let record = record.map_err(csv_error)?;
        let at = Where {
            path,
            header: &header,
            record: &record,
            number: i as u64 + 1,
        };
        at.check_finite()?;
        rows.push(
            record
                .deserialize(Some(&header))
                .map_err(|e| at.error(&e))?,
        );
    }
    if rows.is_empty() {
        return Err(ReportError::NoRows {
            path: path.to_path_buf(),
        });
    }
    Ok(rows)
}

/// A record of a CSV file, for its errors.
struct Where<'a> {
    path: &'a Path,
    header: &'a csv::StringRecord,
    record: &'a csv::StringRecord,
    /// Counting the rows after the header from 1.
    number: u64,
}

impl Where<'_> {
    fn line(&self) -> u64 {
        self.record.position().map_or(0, |p| p.line())
    }

    fn cell_error(&self, field: usize, problem: Problem) -> ReportError {
        ReportError::Cell {
            path: self.path.to_path_buf(),
            line: self.line(),
            record: self.number,
            column: self.header.get(field).unwrap_or("?").to_string(),
            problem,
        }
    }

    /// Writers leave a value out rather than write NaN or ∞, which no figure can place: such a cell is an error,
    /// as a number that does not parse is.
    fn check_finite(&self) -> Result<(), ReportError> {
        for (field, cell) in self.record.iter().enumerate() {
            if cell.parse::<f64>().is_ok_and(|x| !x.is_finite()) {
                return Err(self.cell_error(
                    field,
                    Problem::NotFinite {
                        found: cell.to_string(),
                    },
                ));
            }
        }
        Ok(())
    }

    fn error(&self, e: &csv::Error) -> ReportError {
        let csv::ErrorKind::Deserialize { err, .. } = e.kind() else {
            return ReportError::Record {
                path: self.path.to_path_buf(),
                line: self.line(),
                record: self.number,
                message: e.to_string(),
            };
        };
        let Some(field) = err.field().and_then(|f| usize::try_from(f).ok()) else {
            return ReportError::Record {
                path: self.path.to_path_buf(),
                line: self.line(),
                record: self.number,
                message: err.kind().to_string(),
            };
        };
        let found = self.record.get(field).unwrap_or("").to_string();
        let expected = match err.kind() {
            csv::DeserializeErrorKind::ParseFloat(_) => "a number",
            // Every integer of the result files is a count, a step, an id or a seed.
            csv::DeserializeErrorKind::ParseInt(_) => "a non-negative integer",
            csv::DeserializeErrorKind::ParseBool(_) => "true or false",
            other => return self.cell_error(field, Problem::Invalid(other.to_string())),
        };
        self.cell_error(field, Problem::WrongType { expected, found })
    }
}

/// The name a result file gives the field `$field` of `$type`: the field's own, which serde writes unchanged (the
/// result types rename none; a unit test checks those named), so that a note naming a column or key cannot drift
/// from the files. Does not compile if the type has no such field.
macro_rules! field_name {
    ($type:ty, $field:ident) => {{
        let _ = |r: &$type| {
            let _ = &r.$field;
        };
        stringify!($field)
    }};
}
pub(crate) use field_name;

/// A column of a CSV result file: its name and how to read it from a row.
pub struct Column<R, V> {
    pub name: &'static str,
    pub get: fn(&R) -> V,
}

impl<R, V> Column<R, V> {
    /// The column's values, one per row.
    pub fn of(&self, rows: &[R]) -> Vec<V> {
        rows.iter().map(self.get).collect()
    }
}

/// The [`Column`] of field `$field` of row type `$row`.
macro_rules! column {
    ($row:ty, $field:ident) => {
        $crate::input::Column {
            name: $crate::input::field_name!($row, $field),
            get: |r: &$row| r.$field,
        }
    };
}
pub(crate) use column;

#[cfg(test)]
mod tests {
    use super::*;
    use ekfslam_results::{compare, mc, run};

    fn fixture(path: &str) -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data")
            .join(path)
    }

    /// The keys and columns a serialised value has, read back from serde.
    fn json_keys<T: serde::Serialize>(value: &T) -> Vec<String> {
        match serde_json::to_value(value) {
            Ok(serde_json::Value::Object(map)) => map.keys().cloned().collect(),
            other => panic!("not an object: {other:?}"),
        }
    }

    #[test]
    fn the_names_the_report_spells_from_fields_are_the_names_serde_writes() {
        let steps: Vec<mc::McStepRow> =
            read_rows(&fixture("mc_square_spread/mc_steps.csv")).unwrap();
        let keys = json_keys(&steps[0]);
        for name in crate::mc::STATISTICS
            .iter()
            .flat_map(|s| {
                [
                    s.mean.name,
                    s.dof.name,
                    s.lo.name,
                    s.hi.name,
                    s.median.name,
                    s.p05.name,
                    s.p95.name,
                ]
            })
            .chain([
                crate::mc::STEP.name,
                crate::mc::RUNS.name,
                crate::mc::POSITION_RMSE.name,
                crate::mc::HEADING_RMSE.name,
            ])
        {
            assert!(
                keys.iter().any(|k| k == name),
                "mc_steps.csv has no column {name}"
            );
        }
        let landmarks: Vec<run::LandmarkRow> =
            read_rows(&fixture("run_square_landmarks/landmarks.csv")).unwrap();
        let keys = json_keys(&landmarks[0]);
        for name in crate::run::LANDMARK_TRUTH_COLUMNS
            .into_iter()
            .chain(crate::run::LANDMARK_COVARIANCE_COLUMNS)
        {
            assert!(
                keys.iter().any(|k| k == name),
                "landmarks.csv has no column {name}"
            );
        }
        let summary: compare::CompareSummary =
            read_json(&fixture("compare_square/compare.json")).unwrap();
        assert!(
            json_keys(&summary)
                .iter()
                .any(|k| k == crate::compare::ROWS)
        );
        assert!(
            json_keys(&summary.rows[0])
                .iter()
                .any(|k| k == crate::compare::FILTER)
        );
    }

    #[test]
    fn a_cell_that_does_not_parse_names_its_line_record_and_column() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("landmarks.csv");
        std::fs::write(&path, "id,est_x\n0,1.5\n1,east\n").unwrap();
        #[derive(serde::Deserialize, Debug)]
        #[allow(dead_code)]
        struct Row {
            id: u64,
            est_x: f64,
        }
        let e = read_rows::<Row>(&path).unwrap_err().to_string();
        assert!(
            e.ends_with(
                "landmarks.csv:3: record 2, column `est_x`: expected a number, found `east`"
            ),
            "{e}"
        );
        std::fs::write(&path, "id,est_x\n0,inf\n").unwrap();
        let e = read_rows::<Row>(&path).unwrap_err().to_string();
        assert!(
            e.ends_with("landmarks.csv:2: record 1, column `est_x`: is not finite: `inf`"),
            "{e}"
        );
        std::fs::write(&path, "id\n0\n").unwrap();
        let e = read_rows::<Row>(&path).unwrap_err().to_string();
        assert!(
            e.ends_with("landmarks.csv:2: record 1: missing field `est_x`"),
            "{e}"
        );
        std::fs::write(&path, "").unwrap();
        assert!(read_rows_unless_empty::<Row>(&path).unwrap().is_empty());
        assert!(matches!(
            read_rows::<Row>(&path),
            Err(ReportError::NoRows { .. })
        ));
    }
}
