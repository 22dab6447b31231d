//! The replay schedule: a [`Log`]'s time-stamped odometry and measurements merged into predict/update steps.

use std::collections::HashMap;

use super::{
    BARCODE_FILE, BarcodeRow, Log, OdometryRow, ROBOT_SUBJECTS, measurement_file, odometry_file,
};
use crate::{DatasetError, Warning, WarningKind};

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
/// subjects. (A log from [`read`](super::read()) has none of the last two; a log built in memory may.)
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
