//! The Victoria Park data set (Guivant and Nebot, ACFR): a utility car driven through a park, with wheel-encoder
//! odometry, GPS fixes and the tree trunks its laser saw, in three MATLAB MAT-files read by [`read`].
//!
//! | file | variables read | |
//! |---|---|---|
//! | [`ODOMETRY_FILE`] | `time` (ms), `speed` (m/s), `steering` (rad) | the dead-reckoning inputs at 40 Hz |
//! | [`GPS_FILE`] | `timeGps` (ms), `Lo_m`, `La_m` (m) | GPS fixes in a local metric frame (x east, y north) |
//! | [`SCANS_FILE`] | `TLsr` (s), `zt` (cell of 3 x M matrices), `time` (s), `u` (2 x N) | one matrix of tree detections (range, bearing, diameter) per laser scan; the odometry again |
//!
//! Units are converted to seconds, metres and radians. The detections' bearings are converted from the laser's
//! convention (0 ... pi across its 180° field, pi/2 straight ahead) to the usual one: `bearing - pi/2`, 0 straight
//! ahead, positive to the left. A range is to the trunk's centre.
//!
//! What the reader checks, each failure a [`DatasetError`](crate::DatasetError) naming the file and the variable:
//! - each variable present, numeric and real, a vector (or `u` 2 x N, each `zt{k}` 3 x M or empty), the
//!   vectors of one stream of one length;
//! - every value finite; times within [`crate::limits::MAX_TIME`]; ranges in (0, [`crate::limits::MAX_LENGTH`]],
//!   bearings within the laser's [0, pi], diameters >= 0;
//! - times non-decreasing. Equal consecutive stamps are kept as read, with one [`WarningKind::DuplicateTime`](crate::WarningKind::DuplicateTime)
//!   warning per file counting them (the files as shipped have none): a consumer holding each odometry sample
//!   until the next then gives the earlier one zero seconds;
//! - the copy of the odometry in [`SCANS_FILE`] (`time`, `u`) equals [`ODOMETRY_FILE`]'s (times to 1 µs, speed and
//!   steering bit for bit), so that the scan times share its clock.

mod read;
mod replay;

pub use read::{ScansFile, parse_gps, parse_odometry, parse_scans, read};
pub use replay::{Replay, ReplayStep, replay};

use crate::Warning;

/// The dead-reckoning file.
pub const ODOMETRY_FILE: &str = "aa3_dr.mat";
/// The GPS file.
pub const GPS_FILE: &str = "aa3_gpsx.mat";
/// The tree detections per laser scan (and the odometry again).
pub const SCANS_FILE: &str = "VictoriaParkSinSincronizar.mat";

/// The car's dimensions as the data set's notes give them (m). The model they enter: `ekfslam_ekf::models`.
pub mod car {
    /// `L`: rear axle to front axle.
    pub const WHEEL_BASE: f64 = 2.83;
    /// `H`: rear axle centre to the encoder wheel (rear left), sideways.
    pub const ENCODER_OFFSET: f64 = 0.76;
    /// `b`: the laser's sideways offset from the car's centre line.
    pub const LASER_SIDEWAYS: f64 = 0.5;
    /// `a`: the laser ahead of the rear axle as the notes give it. Most published code uses
    /// [`LASER_AHEAD_PUBLISHED`]; which one fits is for the data (the GPS) to say.
    pub const LASER_AHEAD_NOTES: f64 = 0.95;
    /// `a` as most published code has it.
    pub const LASER_AHEAD_PUBLISHED: f64 = 3.78;
}

/// One odometry sample: the encoder's speed and the steering angle from `time` on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OdometrySample {
    /// Seconds.
    pub time: f64,
    /// Speed of the rear left wheel's encoder, m/s.
    pub speed: f64,
    /// Steering angle of the front wheels, rad, positive to the left.
    pub steering: f64,
}

/// One GPS fix in the data set's local metric frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GpsFix {
    /// Seconds.
    pub time: f64,
    /// `Lo_m`, metres.
    pub x: f64,
    /// `La_m`, metres.
    pub y: f64,
}

/// One tree trunk found in a laser scan.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detection {
    /// To the trunk's centre, metres.
    pub range: f64,
    /// Radians, 0 straight ahead, positive to the left (the file's bearing minus pi/2).
    pub bearing: f64,
    /// The trunk's diameter, metres.
    pub diameter: f64,
}

/// The detections of one laser scan (none for some scans).
#[derive(Clone, Debug, PartialEq)]
pub struct Scan {
    /// Seconds.
    pub time: f64,
    pub detections: Vec<Detection>,
}

/// The whole data set, in file order.
#[derive(Clone, Debug, PartialEq)]
pub struct Log {
    pub odometry: Vec<OdometrySample>,
    pub gps: Vec<GpsFix>,
    pub scans: Vec<Scan>,
    pub warnings: Vec<Warning>,
}
