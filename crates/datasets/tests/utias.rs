//! The UTIAS reader and replay on the hand-written fixtures (see the comments inside them).

use ekfslam_datasets::WarningKind;
use ekfslam_datasets::utias::{self, OdometryRow, Sighting};

use crate::util::utias_fixture_dir;

const T0: f64 = 1248272272.841;
const T1: f64 = 1248272272.941;
const T2: f64 = 1248272273.041;
const T3: f64 = 1248272273.141;
const T_SCAN: f64 = 1248272272.99;
const T_LATE: f64 = 1248272273.2;

#[test]
fn reads_all_files_skipping_comments_and_blank_lines() {
    let log = utias::read(&utias_fixture_dir(), 1).unwrap();
    assert_eq!(log.robot, 1);
    assert_eq!(
        log.odometry,
        vec![
            OdometryRow {
                time: T0,
                v: 0.0,
                omega: 0.0
            },
            OdometryRow {
                time: T1,
                v: 0.1,
                omega: -0.05
            },
            OdometryRow {
                time: T2,
                v: 0.2,
                omega: 0.03
            },
            OdometryRow {
                time: T3,
                v: 0.15,
                omega: 0.0
            },
        ]
    );
    assert_eq!(log.measurements.len(), 8);
    assert_eq!(log.measurements[2].barcode, 72);
    assert_eq!(log.measurements[2].range, 3.0196);
    assert_eq!(log.groundtruth.as_ref().map(Vec::len), Some(3));
    assert_eq!(
        log.landmarks.iter().map(|l| l.subject).collect::<Vec<_>>(),
        vec![6, 7, 8]
    );
    assert_eq!(log.landmarks[0].sigma_x, 0.000193);
    assert_eq!(log.barcodes.len(), 8);
    assert!(log.warnings.is_empty(), "{:?}", log.warnings);
}

#[test]
fn missing_groundtruth_is_none() {
    let log = utias::read(&utias_fixture_dir(), 2).unwrap();
    assert_eq!(log.groundtruth, None);
    assert_eq!(log.odometry.len(), 2);
    assert_eq!(log.measurements.len(), 1);
}

#[test]
fn replay_schedules_every_stamp_in_time_order() {
    let log = utias::read(&utias_fixture_dir(), 1).unwrap();
    let replay = utias::replay(&log).unwrap();
    let subject = |subject, range, bearing| Sighting {
        subject,
        range,
        bearing,
    };
    let summary: Vec<(f64, f64, f64, Vec<Sighting>)> = replay
        .steps
        .iter()
        .map(|s| (s.time, s.v, s.omega, s.sightings.clone()))
        .collect();
    assert_eq!(
        summary,
        vec![
            // The start: nothing to predict, the sighting stamped exactly at the first odometry row.
            (T0, 0.0, 0.0, vec![subject(7, 2.0, -0.3)]),
            (T1, 0.0, 0.0, vec![]),
            // The scan between T1 and T2: row 1 up to the scan; robot subject 1 left out.
            (
                T_SCAN,
                0.1,
                -0.05,
                vec![subject(6, 3.0196, 0.1017), subject(8, 2.5, -1.2)]
            ),
            // The rest of row 1's interval, and the sighting stamped at T2 (barcode 99 left out).
            (T2, 0.1, -0.05, vec![subject(7, 2.1, 0.5)]),
            (T3, 0.2, 0.03, vec![]),
            // After the last odometry row its velocities hold.
            (T_LATE, 0.15, 0.0, vec![subject(6, 2.9, 0.1)]),
        ]
    );
    assert_eq!(replay.steps[0].dt, 0.0);
    for pair in replay.steps.windows(2) {
        assert_eq!(
            pair[1].dt.to_bits(),
            (pair[1].time - pair[0].time).to_bits()
        );
    }
    assert_eq!(replay.skipped_robot_measurements, 1);
    assert_eq!(replay.skipped_unknown_barcodes, 1);
    assert_eq!(replay.skipped_before_first_odometry, 1);
    let kinds: Vec<_> = replay
        .warnings
        .iter()
        .map(|w| (w.kind, w.file.as_str()))
        .collect();
    assert_eq!(
        kinds,
        vec![
            (WarningKind::BeforeFirstOdometry, "Robot1_Measurement.dat"),
            (WarningKind::UnknownBarcode, "Robot1_Measurement.dat")
        ]
    );
    assert!(
        replay.warnings[1].message.contains("barcode 99"),
        "{}",
        replay.warnings[1].message
    );
}

#[test]
fn a_measurement_between_odometry_stamps_splits_the_interval_exactly() {
    let log = utias::read(&utias_fixture_dir(), 1).unwrap();
    let replay = utias::replay(&log).unwrap();
    let (before, after) = (&replay.steps[2], &replay.steps[3]);
    assert_eq!(before.dt.to_bits(), (T_SCAN - T1).to_bits());
    assert_eq!(after.dt.to_bits(), (T2 - T_SCAN).to_bits());
    // Differences of nearby stamps are exact in f64, so the two parts add up to the whole interval bit for bit.
    assert_eq!((before.dt + after.dt).to_bits(), (T2 - T1).to_bits());
    assert!(
        (before.dt - 0.049).abs() < 1e-6 && (after.dt - 0.051).abs() < 1e-6,
        "{} {}",
        before.dt,
        after.dt
    );
    assert_eq!((before.v, before.omega), (after.v, after.omega));
}

#[test]
fn equal_stamps_share_one_step_and_each_usable_measurement_is_used_once() {
    let log = utias::read(&utias_fixture_dir(), 1).unwrap();
    let replay = utias::replay(&log).unwrap();
    let used: usize = replay.steps.iter().map(|s| s.sightings.len()).sum();
    assert_eq!(
        used + replay.skipped_robot_measurements
            + replay.skipped_unknown_barcodes
            + replay.skipped_before_first_odometry,
        log.measurements.len()
    );
    let times: Vec<f64> = replay.steps.iter().map(|s| s.time).collect();
    assert!(times.windows(2).all(|pair| pair[0] < pair[1]), "{times:?}");
}

#[test]
fn duplicate_odometry_stamps_warn_and_the_later_row_holds() {
    let dir = crate::util::utias_copy();
    std::fs::write(
        dir.path().join("Robot1_Odometry.dat"),
        format!("# dup\n{T0} 1 1\n{T0} 0.5 0.25\n{T1} 2 2\n"),
    )
    .unwrap();
    let log = utias::read(dir.path(), 1).unwrap();
    let warning = log
        .warnings
        .iter()
        .find(|w| w.kind == WarningKind::DuplicateTime)
        .unwrap();
    assert_eq!(warning.line, 3);
    assert!(warning.file.ends_with("Robot1_Odometry.dat"));
    let replay = utias::replay(&log).unwrap();
    assert_eq!(replay.steps[1].time, T1);
    assert_eq!((replay.steps[1].v, replay.steps[1].omega), (0.5, 0.25));
}

#[test]
fn replay_needs_odometry_and_ordered_in_memory_times() {
    let mut log = utias::read(&utias_fixture_dir(), 1).unwrap();
    let mut unordered = log.clone();
    unordered.odometry.swap(1, 2);
    let err = utias::replay(&unordered).unwrap_err();
    assert_eq!((err.file.as_str(), err.line), ("Robot1_Odometry.dat", 0));
    assert!(err.message.contains("row 3"), "{}", err.message);

    let mut not_finite = log.clone();
    not_finite.measurements[4].time = f64::NAN;
    let err = utias::replay(&not_finite).unwrap_err();
    assert_eq!(err.file, "Robot1_Measurement.dat");

    let mut conflicting = log.clone();
    conflicting.barcodes.push(utias::BarcodeRow {
        subject: 9,
        barcode: 72,
    });
    assert_eq!(
        utias::replay(&conflicting).unwrap_err().file,
        "Barcodes.dat"
    );

    log.odometry.clear();
    let err = utias::replay(&log).unwrap_err();
    assert_eq!(
        err.to_string(),
        "Robot1_Odometry.dat:0: expected at least one odometry row, found none"
    );
}
