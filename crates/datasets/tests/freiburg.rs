//! The Freiburg reader on the shipped exercise data and on bad input.

use std::f64::consts::PI;

use ekfslam_datasets::WarningKind;
use ekfslam_datasets::freiburg::{self, Landmark};

use crate::util::freiburg_dir;

#[test]
fn shipped_sensor_data_has_every_step_and_sighting() {
    let log = freiburg::read_sensor_data(&freiburg_dir().join("sensor_data.dat")).unwrap();
    assert_eq!(log.steps.len(), 331);
    assert_eq!(log.sighting_count(), 1212);
    for step in &log.steps {
        assert!(
            (2..=7).contains(&step.sightings.len()),
            "step at line {} has {}",
            step.line,
            step.sightings.len()
        );
    }
    // The exercise's own reader drops the last step; we keep it.
    let text = std::fs::read_to_string(freiburg_dir().join("sensor_data.dat")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let last_odometry = lines
        .iter()
        .rposition(|line| line.starts_with("ODOMETRY"))
        .unwrap()
        + 1;
    let last = log.steps.last().unwrap();
    assert_eq!(last.line, last_odometry);
    assert_eq!(last.sightings.last().unwrap().line, text.lines().count());
    // Line numbers are consistent: each step's sightings follow its ODOMETRY line directly.
    for step in &log.steps {
        for (offset, sighting) in step.sightings.iter().enumerate() {
            assert_eq!(sighting.line, step.line + 1 + offset);
        }
    }
}

#[test]
fn shipped_sensor_data_quirks_are_kept_raw_and_warned_at_their_lines() {
    let log = freiburg::read_sensor_data(&freiburg_dir().join("sensor_data.dat")).unwrap();
    let lines_of = |kind: WarningKind| -> Vec<usize> {
        log.warnings
            .iter()
            .filter(|warning| warning.kind == kind)
            .map(|warning| warning.line)
            .collect()
    };
    assert_eq!(
        lines_of(WarningKind::BearingOutOfRange),
        vec![410, 1078, 1494, 1518, 1542]
    );
    assert_eq!(lines_of(WarningKind::NegativeRange), vec![1541]);
    assert_eq!(log.warnings.len(), 6);
    assert!(
        log.warnings
            .iter()
            .all(|warning| warning.file.ends_with("sensor_data.dat"))
    );

    let sightings: Vec<_> = log.steps.iter().flat_map(|step| &step.sightings).collect();
    let at = |line: usize| {
        sightings
            .iter()
            .find(|sighting| sighting.line == line)
            .unwrap()
    };
    // Values exactly as written in the file.
    assert_eq!(at(410).bearing.to_bits(), 3.2111162053f64.to_bits());
    assert_eq!(at(410).id, 2);
    assert!(at(410).bearing > PI);
    assert_eq!(at(1541).range.to_bits(), (-0.035065641258f64).to_bits());
    assert_eq!(at(1541).id, 7);
    let smallest_positive = sightings
        .iter()
        .map(|s| s.range)
        .filter(|&r| r > 0.0)
        .fold(f64::INFINITY, f64::min);
    assert!(
        smallest_positive < 0.01,
        "the robot passes through landmarks: {smallest_positive}"
    );
    let largest_bearing = sightings
        .iter()
        .map(|s| s.bearing)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(
        (largest_bearing - 3.211).abs() < 1e-3 * 3.211,
        "largest bearing {largest_bearing}"
    );
}

#[test]
fn shipped_world_has_nine_landmarks() {
    let world = freiburg::read_world(&freiburg_dir().join("world.dat")).unwrap();
    assert_eq!(world.len(), 9);
    assert_eq!(
        world.iter().map(|l| l.id).collect::<Vec<_>>(),
        (1..=9).collect::<Vec<_>>()
    );
    assert_eq!(
        world[0],
        Landmark {
            id: 1,
            x: 2.0,
            y: 1.0
        }
    );
}

#[test]
fn writing_the_shipped_files_reproduces_them_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    for (name, write) in [
        (
            "world.dat",
            write_world_copy as fn(&std::path::Path, &std::path::Path),
        ),
        ("sensor_data.dat", write_sensor_copy),
    ] {
        let copy = dir.path().join(name);
        write(&freiburg_dir().join(name), &copy);
        let written = std::fs::read_to_string(&copy).unwrap();
        let shipped = std::fs::read_to_string(freiburg_dir().join(name)).unwrap();
        let first_difference = written
            .lines()
            .zip(shipped.lines())
            .position(|(a, b)| a != b);
        assert_eq!(
            first_difference, None,
            "{name}: first differing line (0-based)"
        );
        assert!(written == shipped, "{name}: same lines but different bytes");
    }
}

fn write_world_copy(from: &std::path::Path, to: &std::path::Path) {
    freiburg::write_world(to, &freiburg::read_world(from).unwrap()).unwrap();
}

fn write_sensor_copy(from: &std::path::Path, to: &std::path::Path) {
    freiburg::write_sensor_data(to, &freiburg::read_sensor_data(from).unwrap().steps).unwrap();
}

/// `(line, message)` of the error from parsing `text` as sensor data.
fn sensor_error(text: &str) -> (usize, String) {
    let err = freiburg::parse_sensor_data(text, "sensor_data.dat").unwrap_err();
    assert_eq!(err.file, "sensor_data.dat");
    (err.line, err.message)
}

#[test]
fn sensor_line_before_any_odometry_is_an_error() {
    let (line, message) = sensor_error("\n# comment\nSENSOR 1 2.0 0.1\nODOMETRY 0 0 0\n");
    assert_eq!(line, 3);
    assert!(
        message.contains("before the first `SENSOR id range bearing` line"),
        "{message}"
    );
}

#[test]
fn wrong_field_count_names_the_expected_shape() {
    let err = freiburg::parse_sensor_data("ODOMETRY 0 0 0\nSENSOR 1 2.0\n", "sensor_data.dat")
        .unwrap_err();
    assert_eq!(
        err.to_string(),
        "sensor_data.dat:2: expected `SENSOR id range bearing`, found 3 fields"
    );
    assert_eq!(
        sensor_error("ODOMETRY 0 0 0 0\n"),
        (1, "expected `ODOMETRY r1 t r2`, found 5 fields".to_owned())
    );
}

#[test]
fn bad_tokens_are_errors_at_their_line() {
    assert_eq!(
        sensor_error("ODOMETRY 0 0 0\nODOMETRY 0.1 x 0\n"),
        (2, "expected a number for `t`, found `x`".to_owned())
    );
    assert_eq!(
        sensor_error("ODOMETRY 0 0 0\nSENSOR 1 NaN 0\n"),
        (
            2,
            "expected a finite number for `range`, found `NaN`".to_owned()
        )
    );
    assert_eq!(sensor_error("ODOMETRY 0 0 inf\n").0, 1);
    assert_eq!(sensor_error("ODOMETRY 0 0 0\nSENSOR -1 1 0\n").0, 2);
    assert_eq!(
        sensor_error("ODOMETRY 0 0 0\nLASER 1 2 3\n"),
        (
            2,
            "expected `ODOMETRY r1 t r2` or `SENSOR id range bearing`, found `LASER`".to_owned()
        )
    );
    assert_eq!(
        sensor_error("# only a comment\n\n"),
        (
            0,
            "expected at least one `ODOMETRY r1 t r2` line, found none".to_owned()
        )
    );
}

#[test]
fn world_errors_name_the_line() {
    let err = freiburg::parse_world("1 2 1\n2 0\n", "world.dat").unwrap_err();
    assert_eq!(
        err.to_string(),
        "world.dat:2: expected `id x y`, found 2 fields"
    );
    let err = freiburg::parse_world("1 2 1\n2 0 4\n1 5 5\n", "world.dat").unwrap_err();
    assert_eq!(
        (err.line, err.message.as_str()),
        (
            3,
            "expected each landmark id once, found id 1 again (first at line 1)"
        )
    );
    let err = freiburg::parse_world("1 2 -inf\n", "world.dat").unwrap_err();
    assert_eq!(err.line, 1);
    assert_eq!(freiburg::parse_world("", "world.dat").unwrap_err().line, 0);
}

#[test]
fn file_errors_name_the_path_as_given() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nothing.dat");
    let err = freiburg::read_world(&missing).unwrap_err();
    assert_eq!(
        (err.file.as_str(), err.line),
        (missing.display().to_string().as_str(), 0)
    );
    assert!(err.message.contains("does not exist"), "{}", err.message);

    let garbled = dir.path().join("garbled.dat");
    std::fs::write(&garbled, b"ODOMETRY 0 0 0\nSENSOR 1 1 0\nSENSOR 2 \xff 0\n").unwrap();
    let err = freiburg::read_sensor_data(&garbled).unwrap_err();
    assert_eq!(
        (err.line, err.message.as_str()),
        (3, "expected UTF-8 text, found invalid bytes")
    );
}

#[test]
fn writers_refuse_what_would_not_read_back_and_leave_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("world.dat");
    let landmarks = [
        Landmark {
            id: 1,
            x: 0.0,
            y: 0.0,
        },
        Landmark {
            id: 2,
            x: f64::NAN,
            y: 1.0,
        },
    ];
    let err = freiburg::write_world(&path, &landmarks).unwrap_err();
    assert_eq!(err.line, 2);
    assert!(
        err.message.contains("not written") && err.message.contains("finite"),
        "{}",
        err.message
    );
    let err = freiburg::write_sensor_data(&dir.path().join("sensor_data.dat"), &[]).unwrap_err();
    assert_eq!(err.line, 0);
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "nothing written, no temporary left"
    );
}
