//! Reading the MRCLAM files: one parser per file, each checking what the module documentation lists.

use ekfslam_angle::wrap_angle;
use std::collections::HashMap;
use std::f64::consts::PI;
use std::path::Path;

use super::{
    BARCODE_FILE, BarcodeRow, LANDMARK_FILE, LandmarkRow, Log, MeasurementRow, OdometryRow,
    PoseRow, groundtruth_file, measurement_file, odometry_file,
};
use crate::file::{read_optional_text, read_text};
use crate::grid::regrid;
use crate::limits::Quantity;
use crate::number::{bounded, natural};
use crate::text::{fields_found, records, split};
use crate::{DatasetError, Warning, WarningKind};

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
