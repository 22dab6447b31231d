//! The UTIAS Multi-Robot Cooperative Localization and Mapping dataset (MRCLAM) format.
//!
//! One directory holds, for robot `N`, `RobotN_Odometry.dat` (`time v omega`: commanded forward and
//! angular velocity), `RobotN_Measurement.dat` (`time barcode range bearing`), optionally
//! `RobotN_Groundtruth.dat` (`time x y theta`), and, shared by all robots, `Landmark_Groundtruth.dat`
//! (`subject x y sigma_x sigma_y`) and `Barcodes.dat` (`subject barcode`). Columns are separated by
//! whitespace; blank lines and `#` comment lines are skipped; times are seconds, lengths metres,
//! angles radians. Subjects 1–5 are the robots, the others landmarks.
//!
//! Each file may also be shipped gzip-compressed as `X.dat.gz` (read when `X.dat` does not exist; both
//! existing is an error). Errors and warnings name the file actually read.
//!
//! What the reader does with bad input:
//! - wrong field count, a token that is not a number, NaN or ±inf: error at its line;
//! - a value beyond the limits of [`crate::limits`] (a range of 1e300 m, a time of 1e12 s): error at its line;
//! - a file that is not a regular file, or larger than [`crate::limits::MAX_FILE_BYTES`]: error;
//! - a time stamp earlier than the previous row's (in any time-stamped file): error at its line;
//!   equal stamps are fine (measurements sharing a stamp are one scan);
//! - odometry or ground-truth rows whose stamps repeat because they were printed with too few digits
//!   (MRCLAM from 1000 s on: five rows per printed stamp) are put back on the file's sampling grid, with
//!   one [`WarningKind::StampsOnGrid`] warning. The rule: the rows before the first repeat must lie on a
//!   uniform decimal grid, the stamps from there on must be printed with fewer decimals, and each must be
//!   the rounding of its grid time; rows before the first repeat keep their stamps bit for bit, none moves
//!   past another. Where that signature is absent (true duplicates, a missing row, a file that starts
//!   rounded), the stamps are kept as read with one [`WarningKind::DuplicateTime`] warning counting them
//!   (each earlier row of a repeated stamp then lasts zero seconds). Measurement stamps are sparse, so
//!   they show no grid and stay as printed (from 1000 s on, up to 0.05 s off in MRCLAM);
//! - a negative range: kept as read, with a [`WarningKind::NegativeRange`] warning (like the
//!   Freiburg reader; what to do with it is the harness's decision);
//! - a bearing outside (−π, π]: wrapped into it, with a [`WarningKind::BearingWrapped`] warning;
//! - a negative landmark standard deviation, a subject or barcode listed twice: error at its line;
//! - a missing groundtruth file: `groundtruth` is `None`; any other missing file: error.
//!
//! Unknown barcodes and measurements of robots are not reading errors: [`replay`] skips and counts them.
//! Odometry rows further apart than [`MAX_ODOMETRY_GAP`] are not a reading error either: [`replay`]
//! lists them in [`Replay::gaps`] and reports them in one warning.
//!
//! [`WarningKind::StampsOnGrid`]: crate::WarningKind::StampsOnGrid
//! [`WarningKind::DuplicateTime`]: crate::WarningKind::DuplicateTime
//! [`WarningKind::NegativeRange`]: crate::WarningKind::NegativeRange
//! [`WarningKind::BearingWrapped`]: crate::WarningKind::BearingWrapped

mod dropouts;
mod read;
mod schedule;
mod write;

pub use dropouts::{MAX_TRUTH_HEADING_RATE, heading_dropouts};
pub use read::{
    parse_barcodes, parse_groundtruth, parse_landmarks, parse_measurements, parse_odometry, read,
};
pub use schedule::{MAX_ODOMETRY_GAP, OdometryGap, Replay, ReplayStep, Sighting, replay};
pub use write::write;

use std::ops::RangeInclusive;

use crate::Warning;

/// Subjects that are robots rather than landmarks.
pub const ROBOT_SUBJECTS: RangeInclusive<u32> = 1..=5;
/// The landmark ground-truth file, shared by all robots.
pub const LANDMARK_FILE: &str = "Landmark_Groundtruth.dat";
/// The subject-to-barcode table, shared by all robots.
pub const BARCODE_FILE: &str = "Barcodes.dat";

/// `RobotN_Odometry.dat`.
pub fn odometry_file(robot: u32) -> String {
    format!("Robot{robot}_Odometry.dat")
}
/// `RobotN_Measurement.dat`.
pub fn measurement_file(robot: u32) -> String {
    format!("Robot{robot}_Measurement.dat")
}
/// `RobotN_Groundtruth.dat`.
pub fn groundtruth_file(robot: u32) -> String {
    format!("Robot{robot}_Groundtruth.dat")
}

/// Commanded forward velocity `v` (m/s) and angular velocity `omega` (rad/s) from `time` on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OdometryRow {
    pub time: f64,
    pub v: f64,
    pub omega: f64,
}

/// A range-bearing measurement of whatever carries `barcode`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasurementRow {
    pub time: f64,
    pub barcode: u32,
    pub range: f64,
    pub bearing: f64,
}

/// A ground-truth robot pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseRow {
    pub time: f64,
    pub x: f64,
    pub y: f64,
    pub theta: f64,
}

/// A landmark's surveyed position and the standard deviations of that survey.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LandmarkRow {
    pub subject: u32,
    pub x: f64,
    pub y: f64,
    pub sigma_x: f64,
    pub sigma_y: f64,
}

/// Which barcode a subject carries.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BarcodeRow {
    pub subject: u32,
    pub barcode: u32,
}

/// Everything recorded for one robot, in file order, and the oddities found while reading.
#[derive(Clone, Debug, PartialEq)]
pub struct Log {
    pub robot: u32,
    pub odometry: Vec<OdometryRow>,
    pub measurements: Vec<MeasurementRow>,
    pub groundtruth: Option<Vec<PoseRow>>,
    pub landmarks: Vec<LandmarkRow>,
    pub barcodes: Vec<BarcodeRow>,
    pub warnings: Vec<Warning>,
}
