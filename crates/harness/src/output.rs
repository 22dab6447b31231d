//! Result files. Each file is written whole or not at all: to a temporary name in the same folder, then renamed.

use std::io::Write;
use std::path::{Path, PathBuf};

use serde::Serialize;

/// An output file could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {path}: {message}")]
pub struct OutputError {
    pub path: PathBuf,
    pub message: String,
}

impl OutputError {
    fn new(path: &Path, e: impl std::fmt::Display) -> Self {
        Self {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }
}

/// Writes `bytes` to `path` atomically (temporary file in the same folder, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let mut tmp = tempfile::NamedTempFile::new_in(dir).map_err(|e| OutputError::new(path, e))?;
    tmp.write_all(bytes)
        .map_err(|e| OutputError::new(path, e))?;
    tmp.as_file()
        .sync_all()
        .map_err(|e| OutputError::new(path, e))?;
    tmp.persist(path)
        .map_err(|e| OutputError::new(path, e.error))?;
    Ok(())
}

/// Pretty JSON with a final newline.
pub fn write_json(path: &Path, value: &impl Serialize) -> Result<(), OutputError> {
    let mut text = serde_json::to_string_pretty(value).map_err(|e| OutputError::new(path, e))?;
    text.push('\n');
    write_atomic(path, text.as_bytes())
}

/// CSV with a header row from the serde field names; `None` becomes an empty cell.
pub fn write_csv<T: Serialize>(path: &Path, rows: &[T]) -> Result<(), OutputError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).map_err(|e| OutputError::new(path, e))?;
    }
    let bytes = w.into_inner().map_err(|e| OutputError::new(path, e))?;
    write_atomic(path, &bytes)
}

/// Creates the output folder (and its parents).
pub fn create_dir(dir: &Path) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir).map_err(|e| OutputError::new(dir, e))
}

/// The result files of one command, written into its output folder one by one (each whole), in the order given.
pub struct ResultFiles {
    dir: PathBuf,
    written: Vec<PathBuf>,
}

impl ResultFiles {
    /// Creates the output folder (and its parents).
    pub fn create(dir: &Path) -> Result<Self, OutputError> {
        create_dir(dir)?;
        Ok(Self {
            dir: dir.to_path_buf(),
            written: Vec::new(),
        })
    }

    fn write(
        &mut self,
        name: &str,
        f: impl FnOnce(&Path) -> Result<(), OutputError>,
    ) -> Result<(), OutputError> {
        let p = self.dir.join(name);
        f(&p)?;
        self.written.push(p);
        Ok(())
    }

    pub fn text(&mut self, name: &str, text: &str) -> Result<(), OutputError> {
        self.write(name, |p| write_atomic(p, text.as_bytes()))
    }

    pub fn json(&mut self, name: &str, value: &impl Serialize) -> Result<(), OutputError> {
        self.write(name, |p| write_json(p, value))
    }

    pub fn csv<T: Serialize>(&mut self, name: &str, rows: &[T]) -> Result<(), OutputError> {
        self.write(name, |p| write_csv(p, rows))
    }

    /// A CSV file of this folder written row by row ([`CsvStream`]); hand its finished path to
    /// [`finished`](Self::finished).
    pub fn csv_stream(&self, name: &str) -> Result<CsvStream, OutputError> {
        CsvStream::create(&self.dir.join(name))
    }

    /// Counts a file completed elsewhere (a finished [`CsvStream`]) among the files written.
    pub fn finished(&mut self, path: PathBuf) {
        self.written.push(path);
    }

    /// The files written, in order.
    pub fn into_paths(self) -> Vec<PathBuf> {
        self.written
    }
}

/// A CSV file written row by row, for results too many to hold (one row per Monte-Carlo run): into a temporary
/// file in the same folder, renamed to its name by [`finish`](Self::finish). Dropped unfinished (an error, a
/// failed run), the temporary file is removed: the name never holds a partial file.
pub struct CsvStream {
    path: PathBuf,
    writer: csv::Writer<tempfile::NamedTempFile>,
}

impl CsvStream {
    fn create(path: &Path) -> Result<Self, OutputError> {
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let tmp = tempfile::NamedTempFile::new_in(dir).map_err(|e| OutputError::new(path, e))?;
        Ok(Self {
            path: path.to_path_buf(),
            writer: csv::Writer::from_writer(tmp),
        })
    }

    /// Appends a row (the header comes from the first row's field names).
    pub fn row(&mut self, row: &impl Serialize) -> Result<(), OutputError> {
        self.writer
            .serialize(row)
            .map_err(|e| OutputError::new(&self.path, e))
    }

    /// Hands the rows so far to the operating system (the file is still under its temporary name).
    pub fn flush(&mut self) -> Result<(), OutputError> {
        self.writer
            .flush()
            .map_err(|e| OutputError::new(&self.path, e))
    }

    /// Completes the file: flushed, synced and renamed to its name, which is returned.
    pub fn finish(self) -> Result<PathBuf, OutputError> {
        let path = self.path;
        let tmp = self
            .writer
            .into_inner()
            .map_err(|e| OutputError::new(&path, e.error()))?;
        tmp.as_file()
            .sync_all()
            .map_err(|e| OutputError::new(&path, e))?;
        tmp.persist(&path)
            .map_err(|e| OutputError::new(&path, e.error))?;
        Ok(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize)]
    struct Row {
        run: usize,
        value: Option<f64>,
    }

    #[test]
    fn a_streamed_csv_appears_only_when_finished_and_leaves_nothing_when_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let files = ResultFiles::create(dir.path()).unwrap();
        let mut w = files.csv_stream("runs.csv").unwrap();
        w.row(&Row {
            run: 0,
            value: Some(1.5),
        })
        .unwrap();
        w.flush().unwrap();
        assert!(!dir.path().join("runs.csv").exists());
        w.row(&Row {
            run: 1,
            value: None,
        })
        .unwrap();
        let path = w.finish().unwrap();
        assert_eq!(
            std::fs::read_to_string(path).unwrap(),
            "run,value\n0,1.5\n1,\n"
        );
        let mut dropped = files.csv_stream("other.csv").unwrap();
        dropped
            .row(&Row {
                run: 0,
                value: None,
            })
            .unwrap();
        drop(dropped);
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(names.len(), 1, "only runs.csv is left");
    }
}
