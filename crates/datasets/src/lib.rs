//! Readers and writers for recorded SLAM logs, as plain `f64` records.
//!
//! Three formats:
//! - [`freiburg`]: the Freiburg "Robot Mapping" EKF-SLAM exercise (`world.dat`, `sensor_data.dat`);
//! - [`utias`]: the UTIAS Multi-Robot Cooperative Localization and Mapping dataset (MRCLAM), with a
//!   [`utias::replay`] that turns its time-stamped streams into predict/update steps;
//! - [`victoria_park`]: the Victoria Park car (Guivant and Nebot), three MATLAB MAT-files read by a focused
//!   level-5 reader (numeric and cell arrays, zlib-compressed elements), with a [`victoria_park::replay`].
//!
//! This crate only reads, writes and sequences records: turning them into controls and observations
//! for a filter is the harness's business. Readers never panic: malformed input is a [`DatasetError`]
//! naming the file, the 1-based line and what was expected versus found; oddities that a user may
//! still want to run with are kept as read and reported as [`Warning`]s, so the caller decides.
//! Readers are bounded: see [`limits`] for the largest file and the largest magnitudes they accept, and a file
//! `X.dat` may be shipped compressed as `X.dat.gz`.
//! Writers write full precision (every finite `f64` round-trips bit-exactly) and replace each file
//! whole (temporary name in the same directory, then rename), so a reader never sees half a file.

mod file;
mod grid;
mod mat;
mod number;
mod text;

pub mod freiburg;
pub mod limits;
pub mod utias;
pub mod victoria_park;

pub use file::read_bounded_text;

use std::fmt;

/// A file that could not be read or written, and where.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}: {message}")]
pub struct DatasetError {
    /// The file's path as the caller gave it (or the name passed to a `parse_*` function).
    pub file: String,
    /// 1-based line number; 0 when the error concerns the whole file (I/O, empty file, in-memory data).
    pub line: usize,
    /// What was expected and what was found.
    pub message: String,
}

impl DatasetError {
    pub(crate) fn new(file: &str, line: usize, message: impl Into<String>) -> Self {
        Self {
            file: file.to_owned(),
            line,
            message: message.into(),
        }
    }
}

/// What kind of non-fatal oddity a [`Warning`] reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum WarningKind {
    /// A range below zero; the value is kept as read.
    NegativeRange,
    /// A bearing outside (−π, π], kept as read (Freiburg: the course-exact mode needs raw values).
    BearingOutOfRange,
    /// A bearing outside (−π, π], wrapped into it (UTIAS).
    BearingWrapped,
    /// Rows with the same time stamp as the row before them, kept as read: the earlier one lasts zero seconds
    /// and is never applied (one warning for the whole file, with the count).
    DuplicateTime,
    /// Time stamps printed with too few digits were put back on the file's sampling grid (one warning for the
    /// whole file; the rule is in the `grid` module's documentation, summarised at [`utias`]).
    StampsOnGrid,
    /// Odometry rows further apart than [`utias::MAX_ODOMETRY_GAP`]: each row's velocities are held over the
    /// whole gap (one warning for all gaps; [`utias::Replay::gaps`] lists them).
    OdometryGap,
    /// Sightings of a landmark id that the ground-truth file does not list: it can be mapped but not scored
    /// (one warning per id, with the count).
    NoTruth,
    /// Measurements of a barcode that `Barcodes.dat` does not list were skipped (one warning per barcode).
    UnknownBarcode,
    /// Measurements stamped before the first odometry row were skipped (one warning for all of them).
    BeforeFirstOdometry,
    /// Ground-truth samples left out of a replay as motion-capture dropouts ([`utias::heading_dropouts`]; one
    /// warning for all of them).
    TruthDropout,
}

/// A non-fatal oddity found while reading: where, what, and what was done about it.
#[derive(Clone, Debug, PartialEq)]
pub struct Warning {
    pub file: String,
    /// 1-based line number; 0 when the warning concerns the whole file.
    pub line: usize,
    pub kind: WarningKind,
    pub message: String,
}

impl Warning {
    pub(crate) fn new(
        file: &str,
        line: usize,
        kind: WarningKind,
        message: impl Into<String>,
    ) -> Self {
        Self {
            file: file.to_owned(),
            line,
            kind,
            message: message.into(),
        }
    }
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: warning: {}", self.file, self.line, self.message)
    }
}
