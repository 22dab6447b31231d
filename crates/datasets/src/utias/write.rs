//! Writing a [`Log`] back as MRCLAM files, refusing what would not read back as it was.

use std::path::Path;

use super::{
    BARCODE_FILE, BarcodeRow, LANDMARK_FILE, LandmarkRow, Log, MeasurementRow, OdometryRow,
    PoseRow, groundtruth_file, measurement_file, odometry_file, parse_barcodes, parse_groundtruth,
    parse_landmarks, parse_measurements, parse_odometry,
};
use crate::file::{display_name, refuse_gz_sibling, write_whole};
use crate::freiburg::would_not_read_back;
use crate::number::push_real;
use crate::{DatasetError, Warning, WarningKind};

/// Writes the log's files into `dir` under their usual names, at full precision, each file whole.
/// `groundtruth: None` writes no groundtruth file and removes a stale one, so that [`read`](super::read()) gives
/// back what was written. Refuses, before writing anything, what [`read`](super::read()) would reject or change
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
