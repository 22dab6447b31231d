//! Result files. Each file is written whole or not at all: to a temporary name in the same folder
//! (`.NAME.XXXXXX.partial`, unique per process), then renamed. Only regular files are replaced, never the command's
//! own inputs; an output folder is locked while a command writes into it; temporary files are registered so that a
//! signal handler can remove them ([`remove_partial_files`]).

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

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

/// The lock file of an output folder: held (an advisory `flock`, released by the system when the process ends, so
/// it never goes stale) by the command writing into the folder.
pub const LOCK_FILE: &str = ".ekfslam.lock";

/// Temporary files being written now, removed by [`remove_partial_files`] on a signal.
static PARTIAL_FILES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// Registers a temporary file for removal on a signal, until the returned guard is dropped.
pub fn register_partial(path: &Path) -> PartialGuard {
    if let Ok(mut files) = PARTIAL_FILES.lock() {
        files.push(path.to_path_buf());
    }
    PartialGuard(path.to_path_buf())
}

/// Unregisters its temporary file when dropped (it was renamed into place, or removed).
#[must_use]
pub struct PartialGuard(PathBuf);

impl Drop for PartialGuard {
    fn drop(&mut self) {
        if let Ok(mut files) = PARTIAL_FILES.lock()
            && let Some(i) = files.iter().rposition(|p| *p == self.0)
        {
            files.swap_remove(i);
        }
    }
}

/// Removes every registered temporary file and returns those removed. For a signal handler that then exits: the
/// registry stays locked, so no new temporary file is registered (its writer blocks) until the process ends.
pub fn remove_partial_files() -> Vec<PathBuf> {
    let files = match PARTIAL_FILES.lock() {
        Ok(files) => files,
        Err(poisoned) => poisoned.into_inner(),
    };
    let removed = files
        .iter()
        .filter(|p| std::fs::remove_file(p).is_ok())
        .cloned()
        .collect();
    std::mem::forget(files);
    removed
}

/// Refuses to write `path` when it exists and is not a regular file (a FIFO, a device, a folder: renaming over it
/// would replace it), or when it is one of `inputs` (`run x.toml --save x.toml`).
pub fn check_target(path: &Path, inputs: &[PathBuf]) -> Result<(), OutputError> {
    let Ok(meta) = std::fs::metadata(path) else {
        return Ok(()); // nothing there yet
    };
    if !meta.is_file() {
        return Err(OutputError::new(
            path,
            "it exists and is not a regular file (a FIFO, device or folder would be replaced); give a file path",
        ));
    }
    let target = std::fs::canonicalize(path).ok();
    if let Some(input) = inputs
        .iter()
        .find(|i| target.is_some() && std::fs::canonicalize(i).ok() == target)
    {
        return Err(OutputError::new(
            path,
            format!(
                "it is this command's input {}; choose another output",
                input.display()
            ),
        ));
    }
    Ok(())
}

/// Writes `bytes` to `path` atomically (temporary file in the same folder, then rename), with the usual mode of a
/// new file (0666 less the umask, like the `.rrd`).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    write_atomic_with(path, |f| f.write_all(bytes))
}

/// [`write_atomic`] with the bytes produced by `write` (a test injects a failing writer here).
fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), OutputError> {
    check_target(path, &[])?;
    let (mut tmp, _registered) = partial_file(path)?;
    write(tmp.as_file_mut())
        .and_then(|()| tmp.as_file().sync_all())
        .map_err(|e| OutputError::new(path, e))?;
    tmp.persist(path)
        .map_err(|e| OutputError::new(path, e.error))?;
    Ok(())
}

/// The temporary file that becomes `path`: `.NAME.XXXXXX.partial` in the same folder, unique per process, with the
/// usual mode of a new file (0666 less the umask), registered for removal on a signal while the guard lives.
fn partial_file(path: &Path) -> Result<(tempfile::NamedTempFile, PartialGuard), OutputError> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path.file_name().unwrap_or_default().to_string_lossy();
    let prefix = format!(".{name}.");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".partial");
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    let tmp = builder
        .tempfile_in(dir)
        .map_err(|e| OutputError::new(path, e))?;
    let registered = register_partial(tmp.path());
    Ok((tmp, registered))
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

/// Locks an output folder for this process: a second command writing into the same folder fails here, clearly,
/// instead of interleaving its files with the first one's.
pub fn lock_dir(dir: &Path) -> Result<File, OutputError> {
    let path = dir.join(LOCK_FILE);
    let file = File::options()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| OutputError::new(&path, e))?;
    match file.try_lock() {
        Ok(()) => Ok(file),
        Err(std::fs::TryLockError::WouldBlock) => Err(OutputError::new(
            dir,
            format!(
                "another ekfslam command is writing into this folder (it holds {LOCK_FILE}); wait for it or \
                 choose another --out"
            ),
        )),
        Err(std::fs::TryLockError::Error(e)) => Err(OutputError::new(&path, e)),
    }
}

/// The result files of one command, written into its output folder one by one (each whole), in the order given;
/// when one cannot be written, those this value already wrote are removed (all or nothing). The folder stays locked ([`lock_dir`]) while this value lives.
pub struct ResultFiles {
    dir: PathBuf,
    written: Vec<PathBuf>,
    inputs: Vec<PathBuf>,
    _lock: File,
}

impl ResultFiles {
    /// Creates the output folder (and its parents) and locks it.
    pub fn create(dir: &Path) -> Result<Self, OutputError> {
        create_dir(dir)?;
        Ok(Self {
            dir: dir.to_path_buf(),
            written: Vec::new(),
            inputs: Vec::new(),
            _lock: lock_dir(dir)?,
        })
    }

    /// Files that must never be overwritten (the command's scenario and data files).
    pub fn protecting(mut self, inputs: Vec<PathBuf>) -> Self {
        self.inputs = inputs;
        self
    }

    /// The output folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn write(
        &mut self,
        name: &str,
        f: impl FnOnce(&Path) -> Result<(), OutputError>,
    ) -> Result<(), OutputError> {
        let p = self.dir.join(name);
        match check_target(&p, &self.inputs).and_then(|()| f(&p)) {
            Ok(()) => {
                self.written.push(p);
                Ok(())
            }
            Err(e) => {
                // All or nothing: a folder with half of a command's results (a full disk after
                // `scenario.toml`) would pass for a complete one.
                for w in self.written.drain(..) {
                    let _ = std::fs::remove_file(w);
                }
                Err(e)
            }
        }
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
    _registered: PartialGuard,
}

impl CsvStream {
    fn create(path: &Path) -> Result<Self, OutputError> {
        check_target(path, &[])?;
        let (tmp, registered) = partial_file(path)?;
        Ok(Self {
            path: path.to_path_buf(),
            writer: csv::Writer::from_writer(tmp),
            _registered: registered,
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
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .filter(|n| n != LOCK_FILE)
            .collect();
        assert_eq!(
            names,
            ["runs.csv"],
            "only runs.csv is left (besides the folder's lock)"
        );
    }

    /// Regression: a full disk. The writer is injected (no unprivileged small filesystem here): this covers the
    /// message and that nothing is left behind, not the kernel's behaviour on a real full disk.
    #[test]
    fn a_full_disk_names_the_file_and_its_cause_and_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("summary.json");
        let full = |_: &mut dyn Write| Err(std::io::Error::from_raw_os_error(28)); // ENOSPC
        let e = write_atomic_with(&path, full).unwrap_err().to_string();
        assert!(e.contains("summary.json"), "{e}");
        assert!(e.contains("No space left on device"), "{e}");
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert!(left.is_empty(), "nothing half-written: {left:?}");
    }

    /// Regression: result files were created 0600 while the `.rrd` was 0644.
    #[cfg(unix)]
    #[test]
    fn result_files_get_the_usual_mode_of_a_new_file() {
        use std::os::unix::fs::PermissionsExt as _;
        let dir = tempfile::tempdir().unwrap();
        let usual = dir.path().join("usual");
        std::fs::write(&usual, "x").unwrap();
        let ours = dir.path().join("steps.csv");
        write_atomic(&ours, b"x").unwrap();
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&ours), mode(&usual));
    }

    /// Regression: `--save` onto a FIFO or device replaced it with a regular file; `run x.toml --save x.toml`
    /// overwrote the scenario.
    #[cfg(unix)]
    #[test]
    fn a_device_a_folder_or_an_input_is_never_replaced() {
        let e = write_atomic(Path::new("/dev/null"), b"x")
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a regular file"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let e = write_atomic(dir.path(), b"x").unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{e}");
        let input = dir.path().join("x.toml");
        std::fs::write(&input, "name = 'x'").unwrap();
        let spelled_otherwise = dir.path().join(".").join("x.toml");
        let e = check_target(&spelled_otherwise, std::slice::from_ref(&input))
            .unwrap_err()
            .to_string();
        assert!(e.contains("is this command's input"), "{e}");
        assert_eq!(std::fs::read_to_string(&input).unwrap(), "name = 'x'");
        let mut files = ResultFiles::create(dir.path())
            .unwrap()
            .protecting(vec![input.clone()]);
        assert!(files.text("x.toml", "overwritten").is_err());
        assert_eq!(std::fs::read_to_string(&input).unwrap(), "name = 'x'");
    }

    /// Regression: two runs into one folder shared a temporary name and left a corrupt recording.
    #[test]
    fn a_second_writer_into_a_locked_folder_fails_clearly_until_the_first_is_done() {
        let dir = tempfile::tempdir().unwrap();
        let first = ResultFiles::create(dir.path()).unwrap();
        // A second open file description, as a second process would have: `flock` refuses it.
        let e = ResultFiles::create(dir.path()).err().unwrap().to_string();
        assert!(
            e.contains("another ekfslam command is writing into this folder"),
            "{e}"
        );
        drop(first);
        assert!(ResultFiles::create(dir.path()).is_ok());
    }

    /// Regression: on a full disk `run --no-record` failed but left `scenario.toml` behind, a folder that looked like
    /// results. (The failure here is a missing subfolder, which fails the same write path.)
    #[test]
    fn a_failed_result_file_takes_the_command_s_earlier_files_with_it() {
        let dir = tempfile::tempdir().unwrap();
        let mut files = ResultFiles::create(dir.path()).unwrap();
        files.text("scenario.toml", "x").unwrap();
        assert!(dir.path().join("scenario.toml").exists());
        let e = files.text("missing/steps.csv", "y").unwrap_err();
        assert!(e.to_string().contains("steps.csv"), "{e}");
        assert!(!dir.path().join("scenario.toml").exists());
        assert!(files.into_paths().is_empty());
    }

    #[test]
    fn registered_partial_files_are_unregistered_when_done() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.partial");
        {
            let _g = register_partial(&p);
            assert!(PARTIAL_FILES.lock().unwrap().contains(&p));
        }
        assert!(!PARTIAL_FILES.lock().unwrap().contains(&p));
    }
}
