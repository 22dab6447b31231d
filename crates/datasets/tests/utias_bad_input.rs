//! Each bad-input case of the UTIAS reader gives the documented error or warning at the right file:line.

use std::f64::consts::TAU;

use ekfslam_datasets::utias;
use ekfslam_datasets::{DatasetError, WarningKind};

use crate::util::utias_copy;

/// Reads robot 1 from a copy of the fixtures with `name` replaced by `text`.
fn read_with(name: &str, text: &str) -> Result<utias::Log, DatasetError> {
    let dir = utias_copy();
    std::fs::write(dir.path().join(name), text).unwrap();
    utias::read(dir.path(), 1)
}

fn error_with(name: &str, text: &str) -> (usize, String) {
    let err = read_with(name, text).unwrap_err();
    assert!(
        err.file.ends_with(name),
        "error names {} instead of {name}",
        err.file
    );
    (err.line, err.message)
}

#[test]
fn time_going_backwards_is_an_error_in_every_timed_file() {
    for name in [
        "Robot1_Odometry.dat",
        "Robot1_Measurement.dat",
        "Robot1_Groundtruth.dat",
    ] {
        let columns = if name.contains("Odometry") {
            "0 0"
        } else {
            "72 1 0"
        };
        let text = format!("# t\n10.5 {columns}\n10.5 {columns}\n\n10.25 {columns}\n");
        let (line, message) = error_with(name, &text);
        assert_eq!(line, 5, "{name}");
        assert_eq!(
            message, "expected time stamps in order, found 10.25 after 10.5 (line 3)",
            "{name}"
        );
    }
}

#[test]
fn non_finite_numbers_are_errors() {
    assert_eq!(
        error_with("Robot1_Odometry.dat", "1 0 0\n2 NaN 0\n"),
        (
            2,
            "expected a finite number for `v`, found `NaN`".to_owned()
        )
    );
    assert_eq!(
        error_with("Robot1_Measurement.dat", "# c\n1 72 inf 0\n"),
        (
            2,
            "expected a finite number for `range`, found `inf`".to_owned()
        )
    );
    assert_eq!(
        error_with("Robot1_Groundtruth.dat", "1 0 0 -infinity\n").0,
        1
    );
    assert_eq!(
        error_with("Landmark_Groundtruth.dat", "6 1 1e999 0 0\n").0,
        1
    );
    assert_eq!(error_with("Robot1_Odometry.dat", "nan 0 0\n").0, 1);
}

#[test]
fn negative_range_is_kept_with_a_warning() {
    let log = read_with(
        "Robot1_Measurement.dat",
        "# c\n1248272272.9 72 1.5 0\n1248272272.95 72 -0.035 0.2\n",
    )
    .unwrap();
    assert_eq!(log.measurements[1].range, -0.035);
    let warnings: Vec<_> = log.warnings.iter().map(|w| (w.kind, w.line)).collect();
    assert_eq!(warnings, vec![(WarningKind::NegativeRange, 3)]);
    assert!(log.warnings[0].file.ends_with("Robot1_Measurement.dat"));
}

#[test]
fn bearing_outside_half_open_pi_interval_is_wrapped_with_a_warning() {
    let log = read_with(
        "Robot1_Measurement.dat",
        "1248272272.9 72 1.5 3.5\n1248272272.95 72 1.5 -3.141592653589793\n1248272273 72 1 3.141592653589793\n",
    )
    .unwrap();
    assert_eq!(log.measurements[0].bearing, 3.5 - TAU);
    assert_eq!(
        log.measurements[1].bearing,
        std::f64::consts::PI,
        "-pi wraps to pi"
    );
    assert_eq!(
        log.measurements[2].bearing,
        std::f64::consts::PI,
        "pi is inside"
    );
    let warnings: Vec<_> = log.warnings.iter().map(|w| (w.kind, w.line)).collect();
    assert_eq!(
        warnings,
        vec![
            (WarningKind::BearingWrapped, 1),
            (WarningKind::BearingWrapped, 2)
        ]
    );
}

#[test]
fn wrong_field_counts_and_bad_integers_say_what_was_expected() {
    assert_eq!(
        error_with("Robot1_Odometry.dat", "1 0 0\n2 0\n"),
        (2, "expected `time v omega`, found 2 fields".to_owned())
    );
    assert_eq!(
        error_with("Robot1_Measurement.dat", "1 72 1 0 9\n"),
        (
            1,
            "expected `time barcode range bearing`, found 5 fields".to_owned()
        )
    );
    assert_eq!(
        error_with("Robot1_Measurement.dat", "1 7.5 1 0\n").1,
        "expected a non-negative integer (at most 4294967295) for the `barcode`, found `7.5`"
    );
    assert_eq!(
        error_with("Barcodes.dat", "1\n").1,
        "expected `subject barcode`, found 1 field"
    );
    assert_eq!(
        error_with("Landmark_Groundtruth.dat", "6 1 2 3\n").1,
        "expected `subject x y sigma_x sigma_y`, found 4 fields"
    );
}

#[test]
fn repeated_subjects_and_barcodes_and_negative_deviations_are_errors() {
    assert_eq!(
        error_with("Barcodes.dat", "1 5\n2 14\n3 5\n"),
        (
            3,
            "expected each barcode once, found barcode 5 again (first at line 1)".to_owned()
        )
    );
    assert_eq!(error_with("Barcodes.dat", "# x\n1 5\n1 14\n").0, 3);
    assert_eq!(
        error_with("Landmark_Groundtruth.dat", "6 1 1 0 0\n6 2 2 0 0\n"),
        (
            2,
            "expected each subject once, found subject 6 again (first at line 1)".to_owned()
        )
    );
    assert_eq!(
        error_with("Landmark_Groundtruth.dat", "6 1 1 0 -0.1\n"),
        (
            1,
            "expected a non-negative standard deviation for `sigma_y`, found `-0.1`".to_owned()
        )
    );
}

#[test]
fn missing_required_files_are_errors_naming_them() {
    for name in [
        "Robot1_Odometry.dat",
        "Robot1_Measurement.dat",
        "Landmark_Groundtruth.dat",
        "Barcodes.dat",
    ] {
        let dir = utias_copy();
        std::fs::remove_file(dir.path().join(name)).unwrap();
        let err = utias::read(dir.path(), 1).unwrap_err();
        assert!(err.file.ends_with(name), "{name}: {err}");
        assert_eq!(err.line, 0);
    }
}

#[test]
fn writer_refuses_logs_the_reader_would_reject() {
    let mut log = utias::read(&crate::util::utias_fixture_dir(), 1).unwrap();
    log.measurements[3].time = 0.0;
    let dir = tempfile::tempdir().unwrap();
    let err = utias::write(dir.path(), &log).unwrap_err();
    assert!(err.file.ends_with("Robot1_Measurement.dat"), "{err}");
    // Header line, then rows: row 4 is line 5.
    assert_eq!(err.line, 5);
    assert!(err.message.starts_with("not written"), "{}", err.message);
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "nothing written when any file would be bad"
    );
}
