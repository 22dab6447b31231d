//! Arbitrary text and arbitrary in-memory logs never make the readers or the replay panic, and what
//! they return is consistent with the input.

use ekfslam_datasets::utias::{self, BarcodeRow, Log, MeasurementRow, OdometryRow};
use ekfslam_datasets::{DatasetError, freiburg};
use proptest::prelude::*;

use crate::util::proptest_config;

/// Text that is mostly almost right: keywords, numbers, comments and separators in random order.
fn token_soup() -> impl Strategy<Value = String> {
    let token = prop_oneof![
        Just("ODOMETRY ".to_owned()),
        Just("SENSOR ".to_owned()),
        Just("# ".to_owned()),
        Just("\n".to_owned()),
        Just("\r\n".to_owned()),
        Just(" ".to_owned()),
        Just("\t".to_owned()),
        Just("NaN ".to_owned()),
        Just("-inf ".to_owned()),
        Just("\u{feff}".to_owned()),
        "-?[0-9]{0,3}(\\.[0-9]{0,3})?(e-?[0-9]{1,3})? ",
        "[0-9]{1,11} ",
        any::<String>(),
    ];
    prop::collection::vec(token, 0..80).prop_map(|tokens| tokens.concat())
}

fn text() -> impl Strategy<Value = String> {
    prop_oneof![token_soup(), any::<String>()]
}

/// An error points into the text: a real line (or 0 for the whole text) and says something.
fn check_error(err: &DatasetError, text: &str, file: &str) -> Result<(), TestCaseError> {
    prop_assert_eq!(&err.file, file);
    prop_assert!(
        err.line <= text.lines().count(),
        "line {} of {} lines",
        err.line,
        text.lines().count()
    );
    prop_assert!(!err.message.is_empty());
    Ok(())
}

proptest! {
    #![proptest_config(proptest_config(256))]

    #[test]
    fn freiburg_parsers_never_panic(text in text()) {
        match freiburg::parse_sensor_data(&text, "s.dat") {
            Ok(log) => {
                prop_assert!(!log.steps.is_empty());
                let lines: Vec<&str> = text.trim_start_matches('\u{feff}').lines().collect();
                for step in &log.steps {
                    prop_assert!(lines[step.line - 1].trim_start().starts_with("ODOMETRY"));
                    for sighting in &step.sightings {
                        prop_assert!(sighting.line > step.line);
                        prop_assert!(lines[sighting.line - 1].trim_start().starts_with("SENSOR"));
                    }
                }
            }
            Err(err) => check_error(&err, &text, "s.dat")?,
        }
        match freiburg::parse_world(&text, "w.dat") {
            Ok(world) => prop_assert!(world.iter().all(|l| l.x.is_finite() && l.y.is_finite())),
            Err(err) => check_error(&err, &text, "w.dat")?,
        }
    }

    #[test]
    fn utias_parsers_never_panic(text in text()) {
        if let Err(err) = utias::parse_odometry(&text, "o.dat") { check_error(&err, &text, "o.dat")?; }
        match utias::parse_measurements(&text, "m.dat") {
            Ok((rows, _)) => prop_assert!(rows.iter().all(|r| r.bearing > -std::f64::consts::PI && r.bearing <= std::f64::consts::PI)),
            Err(err) => check_error(&err, &text, "m.dat")?,
        }
        if let Err(err) = utias::parse_groundtruth(&text, "g.dat") { check_error(&err, &text, "g.dat")?; }
        if let Err(err) = utias::parse_landmarks(&text, "l.dat") { check_error(&err, &text, "l.dat")?; }
        if let Err(err) = utias::parse_barcodes(&text, "b.dat") { check_error(&err, &text, "b.dat")?; }
    }
}

/// Times drawn from a handful of values (so that equal stamps happen), sometimes not finite,
/// sometimes out of order.
fn time() -> impl Strategy<Value = f64> {
    prop_oneof![
        20 => (0..12u8).prop_map(|k| 100.0 + f64::from(k) * 0.25),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
    ]
}

fn log(sorted: bool) -> impl Strategy<Value = Log> {
    let odometry = prop::collection::vec((time(), -1.0..1.0f64, -1.0..1.0f64), 0..10);
    let measurements = prop::collection::vec((time(), 0..12u32, 0.0..5.0f64, -3.0..3.0f64), 0..16);
    let barcodes = prop::collection::vec((1..10u32, 0..12u32), 0..10);
    (odometry, measurements, barcodes).prop_map(
        move |(mut odometry, mut measurements, barcodes)| {
            if sorted {
                odometry.retain(|row| row.0.is_finite());
                measurements.retain(|row| row.0.is_finite());
                odometry.sort_by(|a, b| a.0.total_cmp(&b.0));
                measurements.sort_by(|a, b| a.0.total_cmp(&b.0));
            }
            Log {
                robot: 1,
                odometry: odometry
                    .into_iter()
                    .map(|(time, v, omega)| OdometryRow { time, v, omega })
                    .collect(),
                measurements: measurements
                    .into_iter()
                    .map(|(time, barcode, range, bearing)| MeasurementRow {
                        time,
                        barcode,
                        range,
                        bearing,
                    })
                    .collect(),
                groundtruth: None,
                landmarks: Vec::new(),
                barcodes: barcodes
                    .into_iter()
                    .map(|(subject, barcode)| BarcodeRow { subject, barcode })
                    .collect(),
                warnings: Vec::new(),
            }
        },
    )
}

proptest! {
    #![proptest_config(proptest_config(256))]

    #[test]
    fn replay_never_panics(log in log(false)) {
        if let Ok(replay) = utias::replay(&log) {
            prop_assert!(replay.steps.windows(2).all(|pair| pair[0].time < pair[1].time));
        }
    }

    #[test]
    fn replay_of_ordered_logs_keeps_its_invariants(log in log(true)) {
        let replay = match utias::replay(&log) {
            Ok(replay) => replay,
            Err(err) => {
                // Only an empty odometry or a barcode listed for two subjects may fail.
                prop_assert!(log.odometry.is_empty() || err.file == "Barcodes.dat", "{}", err);
                return Ok(());
            }
        };
        let first = log.odometry[0].time;
        prop_assert_eq!(replay.steps[0].time, first);
        prop_assert_eq!(replay.steps[0].dt, 0.0);
        for pair in replay.steps.windows(2) {
            prop_assert!(pair[0].time < pair[1].time);
            prop_assert_eq!(pair[1].dt.to_bits(), (pair[1].time - pair[0].time).to_bits());
            // The control is the last odometry row stamped at or before the interval's start.
            let row = log.odometry.iter().rev().find(|row| row.time <= pair[0].time).unwrap();
            prop_assert_eq!((pair[1].v, pair[1].omega), (row.v, row.omega));
        }
        // Every odometry stamp is a step.
        for row in &log.odometry {
            prop_assert!(replay.steps.iter().any(|step| step.time == row.time));
        }
        // Every measurement is used once or counted as skipped.
        let used: usize = replay.steps.iter().map(|step| step.sightings.len()).sum();
        prop_assert_eq!(
            used + replay.skipped_robot_measurements + replay.skipped_unknown_barcodes + replay.skipped_before_first_odometry,
            log.measurements.len()
        );
        prop_assert!(replay.steps.iter().flat_map(|s| &s.sightings).all(|s| !utias::ROBOT_SUBJECTS.contains(&s.subject)));
        // Steps after the start exist only at odometry stamps or at stamps with sightings.
        for step in &replay.steps[1..] {
            prop_assert!(!step.sightings.is_empty() || log.odometry.iter().any(|row| row.time == step.time));
        }
    }
}
