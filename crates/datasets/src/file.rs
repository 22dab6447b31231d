//! Whole-file reading and writing with errors that name the file.

use std::fs;
use std::io::{self, Write};
use std::path::Path;

use crate::DatasetError;

/// The path as the caller gave it, for error messages.
pub(crate) fn display_name(path: &Path) -> String {
    path.display().to_string()
}

/// Reads a UTF-8 text file; invalid UTF-8 is reported at the line where it starts.
pub(crate) fn read_text(path: &Path) -> Result<String, DatasetError> {
    read_optional_text(path)?.ok_or_else(|| {
        DatasetError::new(
            &display_name(path),
            0,
            "cannot read the file: it does not exist",
        )
    })
}

/// Like [`read_text`], but a file that does not exist is `None`.
pub(crate) fn read_optional_text(path: &Path) -> Result<Option<String>, DatasetError> {
    let name = display_name(path);
    let bytes = match fs::read(path) {
        Ok(bytes) => bytes,
        Err(err) if err.kind() == io::ErrorKind::NotFound => return Ok(None),
        Err(err) => {
            return Err(DatasetError::new(
                &name,
                0,
                format!("cannot read the file: {err}"),
            ));
        }
    };
    String::from_utf8(bytes).map(Some).map_err(|err| {
        let valid = &err.as_bytes()[..err.utf8_error().valid_up_to()];
        let line = 1 + valid.iter().filter(|&&byte| byte == b'\n').count();
        DatasetError::new(&name, line, "expected UTF-8 text, found invalid bytes")
    })
}

/// Replaces `path` with `contents` whole: writes a temporary file in the same directory, flushes it
/// to disk, then renames it over `path`, so that no reader ever sees a partial file.
pub(crate) fn write_whole(path: &Path, contents: &str) -> Result<(), DatasetError> {
    let name = display_name(path);
    let file_name = path.file_name().ok_or_else(|| {
        DatasetError::new(&name, 0, "cannot write: the path does not name a file")
    })?;
    let mut temp_name = std::ffi::OsString::from(".");
    temp_name.push(file_name);
    // Unique per process and call, so that two writers of one path never share a temporary file.
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    temp_name.push(format!(".{}.{n}.tmp", std::process::id()));
    let temp = path.with_file_name(temp_name);
    let created = fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&temp);
    let written = created.and_then(|mut file| {
        file.write_all(contents.as_bytes())?;
        file.sync_all()
    });
    let renamed = written.and_then(|()| fs::rename(&temp, path));
    renamed.map_err(|err| {
        // Best effort: the temporary file is ours, and a failure to remove it changes nothing for the caller.
        let _ = fs::remove_file(&temp);
        DatasetError::new(&name, 0, format!("cannot write the file: {err}"))
    })
}
