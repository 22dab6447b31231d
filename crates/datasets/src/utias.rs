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

use ekfslam_angle::wrap_angle;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::ops::RangeInclusive;
use std::path::Path;

use crate::file::{display_name, read_optional_text, read_text, refuse_gz_sibling, write_whole};
use crate::freiburg::would_not_read_back;
use crate::grid::regrid;
use crate::limits::Quantity;
use crate::number::{bounded, natural, push_real};
use crate::text::{fields_found, records, split};
use crate::{DatasetError, Warning, WarningKind};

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

/// Reads `RobotN_Odometry.dat`, `RobotN_Measurement.dat`, optional `RobotN_Groundtruth.dat`,
/// `Landmark_Groundtruth.dat` and `Barcodes.dat` from `dir`, each possibly as `X.dat.gz`. Errors name
/// the file as `dir`/name (with `.gz` when that is what was read).
pub fn read(dir: &Path, robot: u32) -> Result<Log, DatasetError> {
    let odometry = read_text(&dir.join(odometry_file(robot)))?;
    let (odometry, mut warnings) = parse_odometry(&odometry.text, &odometry.name)?;
    let measurements = read_text(&dir.join(measurement_file(robot)))?;
    let (measurements, measurement_warnings) =
        parse_measurements(&measurements.text, &measurements.name)?;
    warnings.extend(measurement_warnings);
    let groundtruth = match read_optional_text(&dir.join(groundtruth_file(robot)))? {
        Some(file) => {
            let (rows, groundtruth_warnings) = parse_groundtruth(&file.text, &file.name)?;
            warnings.extend(groundtruth_warnings);
            Some(rows)
        }
        None => None,
    };
    let landmarks = read_text(&dir.join(LANDMARK_FILE))?;
    let landmarks = parse_landmarks(&landmarks.text, &landmarks.name)?;
    let barcodes = read_text(&dir.join(BARCODE_FILE))?;
    let barcodes = parse_barcodes(&barcodes.text, &barcodes.name)?;
    Ok(Log {
        robot,
        odometry,
        measurements,
        groundtruth,
        landmarks,
        barcodes,
        warnings,
    })
}

/// Parses an odometry file (`time v omega`); repeated stamps are handled as the module documentation says.
pub fn parse_odometry(
    text: &str,
    file: &str,
) -> Result<(Vec<OdometryRow>, Vec<Warning>), DatasetError> {
    let mut rows = Vec::new();
    let mut lines = Vec::new();
    let mut order = TimeOrder::default();
    for record in records(text) {
        let line = record.line;
        let [time, v, omega] = fields::<3>(record.text, "`time v omega`", file, line)?;
        let time = bounded(time, "`time`", Quantity::Time, file, line)?;
        order.check(time, file, line)?;
        rows.push(OdometryRow {
            time,
            v: bounded(v, "`v`", Quantity::Speed, file, line)?,
            omega: bounded(omega, "`omega`", Quantity::TurnRate, file, line)?,
        });
        lines.push(line);
    }
    let warnings = on_grid(&mut rows, &lines, file, |row| &mut row.time);
    Ok((rows, warnings))
}

/// Puts the rows' repeated stamps back on their grid (see [`regrid`]); the one warning about them, if any.
fn on_grid<T>(
    rows: &mut [T],
    lines: &[usize],
    file: &str,
    time: impl Fn(&mut T) -> &mut f64,
) -> Vec<Warning> {
    let mut times: Vec<f64> = rows.iter_mut().map(|row| *time(row)).collect();
    let warning = regrid(&mut times, lines, file);
    for (row, t) in rows.iter_mut().zip(times) {
        *time(row) = t;
    }
    warning.into_iter().collect()
}

/// Parses a measurement file (`time barcode range bearing`).
pub fn parse_measurements(
    text: &str,
    file: &str,
) -> Result<(Vec<MeasurementRow>, Vec<Warning>), DatasetError> {
    let mut rows = Vec::new();
    let mut warnings = Vec::new();
    let mut order = TimeOrder::default();
    for record in records(text) {
        let line = record.line;
        let [time, barcode, range, bearing] =
            fields::<4>(record.text, "`time barcode range bearing`", file, line)?;
        let time = bounded(time, "`time`", Quantity::Time, file, line)?;
        order.check(time, file, line)?;
        let barcode = natural(barcode, "the `barcode`", file, line)?;
        let range = bounded(range, "`range`", Quantity::Length, file, line)?;
        let mut bearing = bounded(bearing, "`bearing`", Quantity::Angle, file, line)?;
        if range < 0.0 {
            warnings.push(Warning::new(
                file,
                line,
                WarningKind::NegativeRange,
                format!("range {range} of barcode {barcode} is negative; kept as read"),
            ));
        }
        if !(bearing > -PI && bearing <= PI) {
            let wrapped = wrap_angle(bearing);
            warnings.push(Warning::new(
                file,
                line,
                WarningKind::BearingWrapped,
                format!("bearing {bearing} of barcode {barcode} is outside (-pi, pi]; wrapped to {wrapped}"),
            ));
            bearing = wrapped;
        }
        rows.push(MeasurementRow {
            time,
            barcode,
            range,
            bearing,
        });
    }
    Ok((rows, warnings))
}

/// Parses a robot ground-truth file (`time x y theta`); repeated stamps are handled as for odometry.
pub fn parse_groundtruth(
    text: &str,
    file: &str,
) -> Result<(Vec<PoseRow>, Vec<Warning>), DatasetError> {
    let mut rows = Vec::new();
    let mut lines = Vec::new();
    let mut order = TimeOrder::default();
    for record in records(text) {
        let line = record.line;
        let [time, x, y, theta] = fields::<4>(record.text, "`time x y theta`", file, line)?;
        let time = bounded(time, "`time`", Quantity::Time, file, line)?;
        order.check(time, file, line)?;
        rows.push(PoseRow {
            time,
            x: bounded(x, "`x`", Quantity::Length, file, line)?,
            y: bounded(y, "`y`", Quantity::Length, file, line)?,
            theta: bounded(theta, "`theta`", Quantity::Angle, file, line)?,
        });
        lines.push(line);
    }
    let warnings = on_grid(&mut rows, &lines, file, |row| &mut row.time);
    Ok((rows, warnings))
}

/// Parses `Landmark_Groundtruth.dat` (`subject x y sigma_x sigma_y`).
pub fn parse_landmarks(text: &str, file: &str) -> Result<Vec<LandmarkRow>, DatasetError> {
    let mut rows = Vec::new();
    let mut subjects = Once::default();
    for record in records(text) {
        let line = record.line;
        let [subject, x, y, sigma_x, sigma_y] =
            fields::<5>(record.text, "`subject x y sigma_x sigma_y`", file, line)?;
        let subject = natural(subject, "the `subject`", file, line)?;
        subjects.check(subject, "subject", file, line)?;
        rows.push(LandmarkRow {
            subject,
            x: bounded(x, "`x`", Quantity::Length, file, line)?,
            y: bounded(y, "`y`", Quantity::Length, file, line)?,
            sigma_x: deviation(sigma_x, "`sigma_x`", file, line)?,
            sigma_y: deviation(sigma_y, "`sigma_y`", file, line)?,
        });
    }
    Ok(rows)
}

/// Parses `Barcodes.dat` (`subject barcode`).
pub fn parse_barcodes(text: &str, file: &str) -> Result<Vec<BarcodeRow>, DatasetError> {
    let mut rows = Vec::new();
    let mut subjects = Once::default();
    let mut barcodes = Once::default();
    for record in records(text) {
        let line = record.line;
        let [subject, barcode] = fields::<2>(record.text, "`subject barcode`", file, line)?;
        let subject = natural(subject, "the `subject`", file, line)?;
        let barcode = natural(barcode, "the `barcode`", file, line)?;
        subjects.check(subject, "subject", file, line)?;
        barcodes.check(barcode, "barcode", file, line)?;
        rows.push(BarcodeRow { subject, barcode });
    }
    Ok(rows)
}

/// Writes the log's files into `dir` under their usual names, at full precision, each file whole.
/// `groundtruth: None` writes no groundtruth file and removes a stale one, so that [`read`] gives
/// back what was written. Refuses, before writing anything, what [`read`] would reject or change
/// (non-finite values, time going backwards, negative standard deviations, repeated subjects or
/// barcodes, bearings outside (−π, π], values beyond [`crate::limits`], repeated stamps the reader
/// would move onto a grid), and refuses a folder holding an `X.dat.gz` beside an `X.dat` to write.
/// The files are written one by one, each whole.
pub fn write(dir: &Path, log: &Log) -> Result<(), DatasetError> {
    type Check = fn(&str, &str) -> Result<(), DatasetError>;
    let robot = log.robot;
    let mut files: Vec<(String, String, Check)> = vec![
        (
            odometry_file(robot),
            odometry_text(&log.odometry),
            |text, file| not_moved(parse_odometry(text, file)?.1, file),
        ),
        (
            measurement_file(robot),
            measurement_text(&log.measurements),
            |text, file| {
                // The reader wraps a bearing outside (−π, π]: written, it would not read back as it was.
                let (_, warnings) = parse_measurements(text, file)?;
                match warnings
                    .iter()
                    .find(|w| w.kind == WarningKind::BearingWrapped)
                {
                    Some(w) => Err(DatasetError::new(
                        file,
                        w.line,
                        "a bearing outside (-pi, pi] would be wrapped on reading",
                    )),
                    None => Ok(()),
                }
            },
        ),
        (
            LANDMARK_FILE.to_owned(),
            landmark_text(&log.landmarks),
            |text, file| parse_landmarks(text, file).map(drop),
        ),
        (
            BARCODE_FILE.to_owned(),
            barcode_text(&log.barcodes),
            |text, file| parse_barcodes(text, file).map(drop),
        ),
    ];
    if let Some(groundtruth) = &log.groundtruth {
        files.push((
            groundtruth_file(robot),
            groundtruth_text(groundtruth),
            |text, file| not_moved(parse_groundtruth(text, file)?.1, file),
        ));
    }
    for (name, text, check) in &files {
        check(text, &display_name(&dir.join(name))).map_err(would_not_read_back)?;
    }
    for name in files
        .iter()
        .map(|(name, _, _)| name.clone())
        .chain([groundtruth_file(robot)])
    {
        refuse_gz_sibling(&dir.join(name))?;
    }
    for (name, text, _) in &files {
        write_whole(&dir.join(name), text)?;
    }
    if log.groundtruth.is_none() {
        let stale = dir.join(groundtruth_file(robot));
        match std::fs::remove_file(&stale) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                return Err(DatasetError::new(
                    &display_name(&stale),
                    0,
                    format!("cannot remove the stale file: {e}"),
                ));
            }
            _ => {}
        }
    }
    Ok(())
}

/// Refuses text whose stamps the reader would move onto a grid: written, it would not read back as it was.
fn not_moved(warnings: Vec<Warning>, file: &str) -> Result<(), DatasetError> {
    match warnings
        .iter()
        .find(|w| w.kind == WarningKind::StampsOnGrid)
    {
        Some(w) => Err(DatasetError::new(
            file,
            w.line,
            "repeated time stamps would be moved onto a grid on reading",
        )),
        None => Ok(()),
    }
}

/// One replay step: predict with (`v`, `omega`) over `dt` from the previous step's time, then apply
/// `sightings` (those stamped exactly `time`).
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayStep {
    pub time: f64,
    pub v: f64,
    pub omega: f64,
    pub dt: f64,
    pub sightings: Vec<Sighting>,
}

/// A measurement translated from barcode to landmark subject.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sighting {
    pub subject: u32,
    pub range: f64,
    pub bearing: f64,
}

/// A log turned into a time-ordered schedule of predict/update steps, and what was left out.
#[derive(Clone, Debug, PartialEq)]
pub struct Replay {
    pub steps: Vec<ReplayStep>,
    /// Measurements of subjects 1–5 (other robots), not landmarks.
    pub skipped_robot_measurements: usize,
    /// Measurements of barcodes that `Barcodes.dat` does not list.
    pub skipped_unknown_barcodes: usize,
    /// Measurements stamped before the first odometry row.
    pub skipped_before_first_odometry: usize,
    /// Intervals longer than [`MAX_ODOMETRY_GAP`] over which one row's velocities are held, in time order.
    pub gaps: Vec<OdometryGap>,
    /// One per unknown barcode, one for all measurements before the first odometry row, and one for all gaps.
    pub warnings: Vec<Warning>,
}

/// The longest interval (s) over which [`replay`] holds an odometry row's velocities without a note: 10 s,
/// five hundred MRCLAM sampling periods and the longest step of an ekfslam scenario. Over a longer gap the
/// robot's motion is unknown, and holding the last command (say for 1e6 s) would move the estimate by an
/// arbitrary amount in one step: such gaps are listed in [`Replay::gaps`] and reported in one warning.
pub const MAX_ODOMETRY_GAP: f64 = 10.0;

/// Largest heading rate a ground-truth sample may imply, towards it and away from it, before it is taken for a
/// motion-capture dropout (rad/s): 10 rad/s, several times what the MRCLAM robots can turn.
pub const MAX_TRUTH_HEADING_RATE: f64 = 10.0;

/// Indices of ground-truth samples that are motion-capture dropouts: the heading jumps to the sample and back
/// from it faster than [`MAX_TRUTH_HEADING_RATE`] (Dataset 2's Vicon heading leaps by radians for one sample
/// 17–27 times per robot), the positions on either side agreeing. The first and last samples are never flagged.
pub fn heading_dropouts(rows: &[PoseRow]) -> Vec<usize> {
    let wrap = |a: f64| {
        (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
    };
    let too_fast = |a: &PoseRow, b: &PoseRow| {
        let dt = (b.time - a.time).abs();
        wrap(b.theta - a.theta).abs() > MAX_TRUTH_HEADING_RATE * dt
    };
    (1..rows.len().saturating_sub(1))
        .filter(|&i| too_fast(&rows[i - 1], &rows[i]) && too_fast(&rows[i], &rows[i + 1]))
        .collect()
}

/// An interval longer than [`MAX_ODOMETRY_GAP`]: between odometry row `row` (1-based, in
/// [`Log::odometry`]) and the next one, or, after the last row, up to the last sighting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OdometryGap {
    pub row: usize,
    pub from: f64,
    pub to: f64,
}

/// Turns a log into a time-ordered schedule of steps.
///
/// Odometry row `i` holds its (`v`, `omega`) over [t_i, t_{i+1}); the last row holds until the last
/// measurement. A step is made at every odometry stamp and at every measurement stamp that carries a
/// landmark sighting; measurements with equal stamps share one step, and a measurement at an
/// odometry stamp shares that stamp's step. Each step predicts from the previous step's time with
/// the row in force over that interval, so a measurement between two odometry stamps splits the
/// row's interval into two steps whose `dt`s add up to it (exactly when the stamps lie within a factor
/// of two of each other, as epoch stamps do; to rounding otherwise).
///
/// The first step sits at the first odometry stamp with `dt = 0` and zero velocities (nothing is
/// known before it) and carries the sightings stamped exactly there. Measurements before the first
/// odometry stamp cannot be placed on the robot's path: they are skipped, counted, and reported in
/// one warning. Measurements of robots (subjects 1–5) and of unknown barcodes are skipped and counted.
/// An interval longer than [`MAX_ODOMETRY_GAP`] is still one step, but listed in [`Replay::gaps`] and
/// reported in a [`WarningKind::OdometryGap`] warning, so that the caller can refuse or mark it.
///
/// Errors: no odometry rows; non-finite or decreasing time stamps; a barcode listed for two
/// subjects. (A log from [`read`] has none of the last two; a log built in memory may.)
pub fn replay(log: &Log) -> Result<Replay, DatasetError> {
    let odometry_name = odometry_file(log.robot);
    let measurement_name = measurement_file(log.robot);
    let odometry = &log.odometry;
    let Some(first) = odometry.first() else {
        return Err(DatasetError::new(
            &odometry_name,
            0,
            "expected at least one odometry row, found none",
        ));
    };
    check_times(odometry.iter().map(|row| row.time), &odometry_name)?;
    check_times(
        log.measurements.iter().map(|row| row.time),
        &measurement_name,
    )?;
    let start = first.time;

    let subject_of = barcode_table(&log.barcodes)?;
    let mut sightings: Vec<(f64, Sighting)> = Vec::with_capacity(log.measurements.len());
    let mut skipped_robot_measurements = 0;
    let mut skipped_before_first_odometry = 0;
    let mut unknown: Vec<(u32, usize)> = Vec::new();
    for row in &log.measurements {
        if row.time < start {
            skipped_before_first_odometry += 1;
            continue;
        }
        match subject_of.get(&row.barcode) {
            None => match unknown
                .iter_mut()
                .find(|(barcode, _)| *barcode == row.barcode)
            {
                Some((_, count)) => *count += 1,
                None => unknown.push((row.barcode, 1)),
            },
            Some(subject) if ROBOT_SUBJECTS.contains(subject) => skipped_robot_measurements += 1,
            Some(&subject) => {
                sightings.push((
                    row.time,
                    Sighting {
                        subject,
                        range: row.range,
                        bearing: row.bearing,
                    },
                ));
            }
        }
    }

    let mut warnings = Vec::new();
    if skipped_before_first_odometry > 0 {
        warnings.push(Warning::new(
            &measurement_name,
            0,
            WarningKind::BeforeFirstOdometry,
            format!("{skipped_before_first_odometry} measurements before the first odometry time {start} s skipped"),
        ));
    }
    for &(barcode, count) in &unknown {
        warnings.push(Warning::new(
            &measurement_name,
            0,
            WarningKind::UnknownBarcode,
            format!("barcode {barcode} is not in {BARCODE_FILE}: {count} measurements skipped"),
        ));
    }

    let gaps = gaps(odometry, sightings.last().map(|&(time, _)| time));
    if let Some(longest) = gaps
        .iter()
        .max_by(|a, b| (a.to - a.from).total_cmp(&(b.to - b.from)))
    {
        warnings.push(Warning::new(
            &odometry_name,
            0,
            WarningKind::OdometryGap,
            format!(
                "odometry gaps longer than {MAX_ODOMETRY_GAP} s: {}; the longest lasts {} s from {} s (after \
                 row {}); each row's velocities are held over its whole gap, where the robot's motion is unknown",
                gaps.len(),
                longest.to - longest.from,
                longest.from,
                longest.row,
            ),
        ));
    }
    let steps = schedule(odometry, &sightings);
    Ok(Replay {
        gaps,
        steps,
        skipped_robot_measurements,
        skipped_unknown_barcodes: unknown.iter().map(|&(_, count)| count).sum(),
        skipped_before_first_odometry,
        warnings,
    })
}

/// The intervals longer than [`MAX_ODOMETRY_GAP`] after each odometry row, the last one's ending at `last_sighting`.
fn gaps(odometry: &[OdometryRow], last_sighting: Option<f64>) -> Vec<OdometryGap> {
    let ends = odometry
        .iter()
        .skip(1)
        .map(|row| Some(row.time))
        .chain([last_sighting]);
    odometry
        .iter()
        .zip(ends)
        .enumerate()
        .filter_map(|(index, (row, end))| {
            let to = end?;
            (to - row.time > MAX_ODOMETRY_GAP).then_some(OdometryGap {
                row: index + 1,
                from: row.time,
                to,
            })
        })
        .collect()
}

/// Merges the odometry stamps and the (time-ordered, none before the first odometry stamp)
/// sightings into steps. Each round moves past at least one stamp, so it ends.
fn schedule(odometry: &[OdometryRow], sightings: &[(f64, Sighting)]) -> Vec<ReplayStep> {
    let mut steps = Vec::with_capacity(odometry.len() + sightings.len());
    let Some(first) = odometry.first() else {
        return steps;
    };
    let mut time = first.time;
    let mut active = in_force(odometry, 0, time);
    let mut pending = 0;
    let at_start = take_at(sightings, &mut pending, time);
    steps.push(ReplayStep {
        time,
        v: 0.0,
        omega: 0.0,
        dt: 0.0,
        sightings: at_start,
    });
    loop {
        let next_odometry = odometry.get(active + 1).map(|row| row.time);
        let next_sighting = sightings.get(pending).map(|&(stamp, _)| stamp);
        let next = match (next_odometry, next_sighting) {
            (Some(a), Some(b)) => a.min(b),
            (Some(a), None) | (None, Some(a)) => a,
            (None, None) => break,
        };
        let control = odometry[active];
        let at_next = take_at(sightings, &mut pending, next);
        steps.push(ReplayStep {
            time: next,
            v: control.v,
            omega: control.omega,
            dt: next - time,
            sightings: at_next,
        });
        time = next;
        active = in_force(odometry, active, time);
    }
    steps
}

/// The odometry row in force from `time` on: the last one stamped at or before it, searching from `active`.
fn in_force(odometry: &[OdometryRow], mut active: usize, time: f64) -> usize {
    while odometry.get(active + 1).is_some_and(|row| row.time <= time) {
        active += 1;
    }
    active
}

/// The sightings stamped exactly `time`, from `pending` on; moves `pending` past them.
fn take_at(sightings: &[(f64, Sighting)], pending: &mut usize, time: f64) -> Vec<Sighting> {
    let begin = *pending;
    while sightings
        .get(*pending)
        .is_some_and(|&(stamp, _)| stamp == time)
    {
        *pending += 1;
    }
    sightings[begin..*pending]
        .iter()
        .map(|&(_, sighting)| sighting)
        .collect()
}

/// Barcode → subject; a barcode listed for two different subjects is an error.
fn barcode_table(rows: &[BarcodeRow]) -> Result<HashMap<u32, u32>, DatasetError> {
    let mut table = HashMap::with_capacity(rows.len());
    for row in rows {
        if let Some(other) = table.insert(row.barcode, row.subject)
            && other != row.subject
        {
            return Err(DatasetError::new(
                BARCODE_FILE,
                0,
                format!(
                    "expected one subject per barcode, found barcode {} for subjects {other} and {}",
                    row.barcode, row.subject
                ),
            ));
        }
    }
    Ok(table)
}

/// Checks in-memory time stamps: finite and never decreasing (rows are numbered from 1).
fn check_times(times: impl Iterator<Item = f64>, file: &str) -> Result<(), DatasetError> {
    let mut previous = f64::NEG_INFINITY;
    for (index, time) in times.enumerate() {
        if !time.is_finite() {
            return Err(DatasetError::new(
                file,
                0,
                format!("expected finite times, found {time} in row {}", index + 1),
            ));
        }
        if time < previous {
            return Err(DatasetError::new(
                file,
                0,
                format!(
                    "expected times in order, found {time} after {previous} in row {}",
                    index + 1
                ),
            ));
        }
        previous = time;
    }
    Ok(())
}

/// Rejects time stamps that go backwards.
#[derive(Default)]
struct TimeOrder {
    previous: Option<(f64, usize)>,
}

impl TimeOrder {
    fn check(&mut self, time: f64, file: &str, line: usize) -> Result<(), DatasetError> {
        if let Some((previous, previous_line)) = self.previous
            && time < previous
        {
            return Err(DatasetError::new(
                file,
                line,
                format!(
                    "expected time stamps in order, found {time} after {previous} (line {previous_line})"
                ),
            ));
        }
        self.previous = Some((time, line));
        Ok(())
    }
}

/// Rejects a value seen before in the same file.
#[derive(Default)]
struct Once {
    first_line: HashMap<u32, usize>,
}

impl Once {
    fn check(
        &mut self,
        value: u32,
        what: &str,
        file: &str,
        line: usize,
    ) -> Result<(), DatasetError> {
        match self.first_line.insert(value, line) {
            Some(first) => Err(DatasetError::new(
                file,
                line,
                format!(
                    "expected each {what} once, found {what} {value} again (first at line {first})"
                ),
            )),
            None => Ok(()),
        }
    }
}

fn fields<'a, const N: usize>(
    text: &'a str,
    shape: &str,
    file: &str,
    line: usize,
) -> Result<[&'a str; N], DatasetError> {
    split::<N>(text).map_err(|found| {
        DatasetError::new(
            file,
            line,
            format!("expected {shape}, found {}", fields_found(found)),
        )
    })
}

fn deviation(token: &str, what: &str, file: &str, line: usize) -> Result<f64, DatasetError> {
    let value = bounded(token, what, Quantity::Length, file, line)?;
    if value < 0.0 {
        return Err(DatasetError::new(
            file,
            line,
            format!("expected a non-negative standard deviation for {what}, found `{token}`"),
        ));
    }
    Ok(value)
}

/// A header comment line, then one tab-separated row per item.
fn table<T>(header: &str, rows: &[T], mut row: impl FnMut(&mut String, &T)) -> String {
    let mut text = String::with_capacity(header.len() + 1 + 48 * rows.len());
    text.push_str(header);
    text.push('\n');
    for item in rows {
        row(&mut text, item);
        text.push('\n');
    }
    text
}

fn push_columns(text: &mut String, values: &[f64]) {
    for (index, &value) in values.iter().enumerate() {
        if index > 0 {
            text.push('\t');
        }
        push_real(text, value);
    }
}

fn odometry_text(rows: &[OdometryRow]) -> String {
    table(
        "# Time [s]\tforward velocity [m/s]\tangular velocity [rad/s]",
        rows,
        |text, row| {
            push_columns(text, &[row.time, row.v, row.omega]);
        },
    )
}

fn measurement_text(rows: &[MeasurementRow]) -> String {
    table(
        "# Time [s]\tBarcode #\trange [m]\tbearing [rad]",
        rows,
        |text, row| {
            push_columns(text, &[row.time]);
            text.push('\t');
            text.push_str(&row.barcode.to_string());
            text.push('\t');
            push_columns(text, &[row.range, row.bearing]);
        },
    )
}

fn groundtruth_text(rows: &[PoseRow]) -> String {
    table(
        "# Time [s]\tx [m]\ty [m]\torientation [rad]",
        rows,
        |text, row| {
            push_columns(text, &[row.time, row.x, row.y, row.theta]);
        },
    )
}

fn landmark_text(rows: &[LandmarkRow]) -> String {
    table(
        "# Subject #\tx [m]\ty [m]\tx std-dev [m]\ty std-dev [m]",
        rows,
        |text, row| {
            text.push_str(&row.subject.to_string());
            text.push('\t');
            push_columns(text, &[row.x, row.y, row.sigma_x, row.sigma_y]);
        },
    )
}

fn barcode_text(rows: &[BarcodeRow]) -> String {
    table("# Subject #\tBarcode #", rows, |text, row| {
        text.push_str(&format!("{}\t{}", row.subject, row.barcode));
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    #[test]
    fn wrap_angle_lands_in_half_open_interval() {
        assert_eq!(wrap_angle(PI).to_bits(), PI.to_bits());
        assert_eq!(wrap_angle(-PI).to_bits(), PI.to_bits());
        assert_eq!(wrap_angle(3.0 * PI).to_bits(), PI.to_bits());
        let just_over = 3.2111162053;
        let wrapped = wrap_angle(just_over);
        assert!((wrapped - (just_over - TAU)).abs() <= 4.0 * f64::EPSILON * TAU);
        for angle in [-100.0, -7.0, -3.2, 0.0, 1.0, 3.15, 6.3, 1e6] {
            let wrapped = wrap_angle(angle);
            assert!(wrapped > -PI && wrapped <= PI, "{angle} -> {wrapped}");
            let turns = (angle - wrapped) / TAU;
            assert!(
                (turns - turns.round()).abs() < 1e-9,
                "{angle} -> {wrapped} is not a whole number of turns away"
            );
        }
    }
}

#[cfg(test)]
mod dropout_tests {
    use super::*;

    fn pose(i: usize, theta: f64) -> PoseRow {
        PoseRow {
            time: 0.02 * i as f64,
            x: 0.0,
            y: 0.0,
            theta,
        }
    }

    #[test]
    fn a_one_sample_heading_leap_is_a_dropout_and_a_fast_real_turn_is_not() {
        // 0.5 rad/s turning (0.01 rad a sample), a 2.5 rad leap at sample 4 and back, and across ±π at sample 8.
        let mut rows: Vec<PoseRow> = (0..12).map(|i| pose(i, 0.01 * i as f64)).collect();
        rows[4].theta += 2.5;
        rows[8].theta = rows[8].theta + std::f64::consts::PI - 0.05;
        assert_eq!(heading_dropouts(&rows), vec![4, 8]);
        // A turn at 9 rad/s stays: fast, but one way.
        let turn: Vec<PoseRow> = (0..12).map(|i| pose(i, 0.18 * i as f64)).collect();
        assert_eq!(heading_dropouts(&turn), Vec::<usize>::new());
        // A leap that stays (a real step in the data, or a re-zeroed heading) is not a dropout either.
        let mut step: Vec<PoseRow> = (0..12).map(|i| pose(i, 0.0)).collect();
        for r in &mut step[6..] {
            r.theta = 2.0;
        }
        assert_eq!(heading_dropouts(&step), Vec::<usize>::new());
    }
}
