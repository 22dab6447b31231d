//! Whole-file reading and writing with errors that name the file.
//!
//! Reading is bounded: only regular files (or links to them) are read, and at most [`MAX_FILE_BYTES`] of text,
//! counted after decompression, so that a device (`/dev/zero`), a FIFO or a gzip bomb cannot make a reader run
//! out of memory or block. A path `X.dat` that does not exist is read from `X.dat.gz` when that exists; a path
//! ending in `.gz` is always decompressed.

use std::fs;
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};

use flate2::read::MultiGzDecoder;

use crate::DatasetError;

/// The most bytes of text read from one file (after decompression): 64 MiB, over twenty times the largest
/// file of the UTIAS MRCLAM data sets (a robot's ground truth, 2.7 MB decompressed).
pub const MAX_FILE_BYTES: u64 = 64 << 20;

/// The suffix of a gzip-compressed file.
const GZ: &str = ".gz";

/// A file's text and the name of the file it was actually read from (`X.dat` or `X.dat.gz`).
pub(crate) struct Text {
    pub name: String,
    pub text: String,
}

/// The path as the caller gave it, for error messages.
pub(crate) fn display_name(path: &Path) -> String {
    path.display().to_string()
}

/// Reads a text file (see the module documentation); invalid UTF-8 is reported at the line where it starts.
pub(crate) fn read_text(path: &Path) -> Result<Text, DatasetError> {
    read_optional_text(path)?.ok_or_else(|| {
        DatasetError::new(
            &display_name(path),
            0,
            "cannot read the file: it does not exist (nor does a `.gz` of it)",
        )
    })
}

/// Like [`read_text`], but a file that does not exist (in either form) is `None`.
pub(crate) fn read_optional_text(path: &Path) -> Result<Option<Text>, DatasetError> {
    let Some(path) = resolve(path)? else {
        return Ok(None);
    };
    let name = display_name(&path);
    let text = utf8(read_bounded(&path, &name, MAX_FILE_BYTES)?, &name)?;
    Ok(Some(Text { name, text }))
}

/// Reads a regular file of at most `max_bytes` (decompressed when the path ends in `.gz`; no `X.gz` lookup) as
/// UTF-8 text: for callers outside this crate that need the same protection for their own files (a scenario
/// file named `/dev/zero`). Errors name the file (and the line of invalid UTF-8).
pub fn read_bounded_text(path: &Path, max_bytes: u64) -> Result<String, DatasetError> {
    let name = display_name(path);
    let bytes = read_bounded(path, &name, max_bytes)?;
    utf8(bytes, &name)
}

fn utf8(bytes: Vec<u8>, name: &str) -> Result<String, DatasetError> {
    String::from_utf8(bytes).map_err(|err| {
        let valid = &err.as_bytes()[..err.utf8_error().valid_up_to()];
        let line = 1 + valid.iter().filter(|&&byte| byte == b'\n').count();
        DatasetError::new(name, line, "expected UTF-8 text, found invalid bytes")
    })
}

/// `X.gz` for `X`.
pub(crate) fn gz_sibling(path: &Path) -> PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(GZ);
    PathBuf::from(name)
}

fn is_gz(path: &Path) -> bool {
    path.extension().is_some_and(|ext| ext == "gz")
}

/// The file to read for `path`: itself, or `path.gz` when only that exists; `None` when neither does.
/// Both existing is an error, since nothing says which one is meant.
fn resolve(path: &Path) -> Result<Option<PathBuf>, DatasetError> {
    let exists = |p: &Path| match fs::metadata(p) {
        Ok(_) => Ok(true),
        Err(err) if err.kind() == io::ErrorKind::NotFound => Ok(false),
        Err(err) => Err(DatasetError::new(
            &display_name(p),
            0,
            format!("cannot read the file: {err}"),
        )),
    };
    if is_gz(path) {
        return Ok(exists(path)?.then(|| path.to_owned()));
    }
    let gz = gz_sibling(path);
    match (exists(path)?, exists(&gz)?) {
        (true, true) => Err(DatasetError::new(
            &display_name(path),
            0,
            format!(
                "cannot tell which file to read: both it and {} exist (remove one)",
                display_name(&gz)
            ),
        )),
        (true, false) => Ok(Some(path.to_owned())),
        (false, true) => Ok(Some(gz)),
        (false, false) => Ok(None),
    }
}

/// Reads at most `limit` bytes (decompressed, for a `.gz` path) from a regular file.
pub(crate) fn read_bounded(path: &Path, name: &str, limit: u64) -> Result<Vec<u8>, DatasetError> {
    let io_error =
        |err: io::Error| DatasetError::new(name, 0, format!("cannot read the file: {err}"));
    // Checked before opening, because opening a FIFO for reading blocks until a writer comes.
    let regular = |metadata: &fs::Metadata| {
        if metadata.is_file() {
            Ok(())
        } else {
            Err(DatasetError::new(
                name,
                0,
                "cannot read the file: it is not a regular file (a device, a FIFO or a directory)",
            ))
        }
    };
    regular(&fs::metadata(path).map_err(io_error)?)?;
    let file = fs::File::open(path).map_err(io_error)?;
    // Again on the open file, in case the path was replaced in between.
    let metadata = file.metadata().map_err(io_error)?;
    regular(&metadata)?;
    let too_large = || {
        DatasetError::new(
            name,
            0,
            format!(
                "cannot read the file: it holds more than {limit} bytes{} (the limit for this file)",
                if is_gz(path) { " of text" } else { "" }
            ),
        )
    };
    if !is_gz(path) && metadata.len() > limit {
        return Err(too_large());
    }
    let mut bytes = Vec::new();
    let mut limited =
        |reader: &mut dyn Read| reader.take(limit.saturating_add(1)).read_to_end(&mut bytes);
    let read = if is_gz(path) {
        limited(&mut MultiGzDecoder::new(io::BufReader::new(file))).map_err(|err| {
            DatasetError::new(
                name,
                0,
                format!("cannot decompress the file (expected gzip data): {err}"),
            )
        })?
    } else {
        limited(&mut io::BufReader::new(file)).map_err(io_error)?
    };
    // `read` ≤ limit + 1, so it fits in u64 on every platform Rust supports.
    if read as u64 > limit {
        return Err(too_large());
    }
    Ok(bytes)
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

/// Refuses to write `path` when `path.gz` exists beside it: reading the folder back would not know which to take.
pub(crate) fn refuse_gz_sibling(path: &Path) -> Result<(), DatasetError> {
    let gz = gz_sibling(path);
    match fs::symlink_metadata(&gz) {
        Err(err) if err.kind() == io::ErrorKind::NotFound => Ok(()),
        _ => Err(DatasetError::new(
            &display_name(path),
            0,
            format!(
                "not written: {} exists beside it, and reading the folder back could not tell which is meant",
                display_name(&gz)
            ),
        )),
    }
}
