//! The Victoria Park MAT-files as shipped (counts and ranges as the data set's README states them), and copies
//! made to hurt: truncated, corrupted inside a compressed element, a wrong dimension, a missing variable, a NaN,
//! time running backwards. Every bad copy gives an error naming the file and the variable, never a panic.

use std::f64::consts::FRAC_PI_2;
use std::io::{Read, Write};

use ekfslam_datasets::DatasetError;
use ekfslam_datasets::victoria_park::{
    self, GPS_FILE, ODOMETRY_FILE, SCANS_FILE, parse_gps, parse_odometry, parse_scans,
};
use flate2::Compression;
use flate2::read::ZlibDecoder;
use flate2::write::ZlibEncoder;

use crate::util::victoria_park_dir;

fn bytes(name: &str) -> Vec<u8> {
    std::fs::read(victoria_park_dir().join(name)).expect("readable data file")
}

/// The first offset of `needle` in `haystack`.
fn find(haystack: &[u8], needle: &[u8]) -> usize {
    haystack
        .windows(needle.len())
        .position(|w| w == needle)
        .expect("the pattern is in the file")
}

#[test]
fn the_three_files_read_with_the_counts_and_ranges_of_the_readme() {
    let log = victoria_park::read(&victoria_park_dir()).unwrap();
    assert!(log.warnings.is_empty(), "{:?}", log.warnings);

    assert_eq!(log.odometry.len(), 61_945);
    let (first, last) = (log.odometry[0], log.odometry[61_944]);
    assert_eq!((first.time, last.time), (21.94, 1570.54));
    // 40 Hz: every step 25 ms (to the rounding of ms / 1000)
    assert!(
        log.odometry
            .windows(2)
            .all(|w| (w[1].time - w[0].time - 0.025).abs() < 1e-9)
    );
    let max_steering = log
        .odometry
        .iter()
        .map(|o| o.steering.abs())
        .fold(0.0, f64::max);
    assert!(max_steering > 0.5 && max_steering < 0.6, "{max_steering}");

    assert_eq!(log.gps.len(), 4_466);
    assert_eq!((log.gps[0].time, log.gps[4_465].time), (20.967, 1570.193));
    let longest_gap = log
        .gps
        .windows(2)
        .map(|w| w[1].time - w[0].time)
        .fold(0.0, f64::max);
    assert!(
        (longest_gap - 58.261).abs() < 1e-9,
        "gaps of up to 58 s: {longest_gap}"
    );

    assert_eq!(log.scans.len(), 7_249);
    assert_eq!(
        (log.scans[0].time, log.scans[7_248].time),
        (21.819, 1570.208)
    );
    let detections: Vec<_> = log.scans.iter().flat_map(|s| &s.detections).collect();
    assert_eq!(detections.len(), 52_974);
    assert_eq!(
        log.scans.iter().filter(|s| s.detections.is_empty()).count(),
        19
    );
    let span = |f: fn(&&victoria_park::Detection) -> f64| {
        let values: Vec<f64> = detections.iter().map(f).collect();
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (min, max)
    };
    let (r_min, r_max) = span(|d| d.range);
    assert_eq!(
        ((r_min * 100.0).round(), (r_max * 10.0).round()),
        (148.0, 753.0)
    );
    let (d_min, d_max) = span(|d| d.diameter);
    assert_eq!(
        ((d_min * 1000.0).round(), (d_max * 100.0).round()),
        (17.0, 148.0)
    );
    // bearings converted to 0 ahead, positive left: inside the laser's half plane, both sides seen
    let (b_min, b_max) = span(|d| d.bearing);
    assert!(b_min >= -FRAC_PI_2 && b_max <= FRAC_PI_2);
    assert!(b_min < -1.4 && b_max > 1.4, "{b_min} {b_max}");
}

#[test]
fn a_missing_file_is_named() {
    let dir = tempfile::tempdir().unwrap();
    for name in [ODOMETRY_FILE, GPS_FILE] {
        std::fs::write(dir.path().join(name), bytes(name)).unwrap();
    }
    let err = victoria_park::read(dir.path()).unwrap_err();
    assert!(err.file.ends_with(SCANS_FILE), "{err}");
    assert!(err.message.contains("cannot read the file"), "{err}");
}

/// Cut at 300 points of each file, every copy shorter than the last element's padding is an error naming the
/// file; none panics (a panic fails the test).
#[test]
fn truncated_copies_are_errors_at_every_cut() {
    type Parse = fn(&[u8], &str) -> Result<(), DatasetError>;
    let parsers: [(&str, Parse); 3] = [
        (ODOMETRY_FILE, |b, f| parse_odometry(b, f).map(|_| ())),
        (GPS_FILE, |b, f| parse_gps(b, f).map(|_| ())),
        (SCANS_FILE, |b, f| parse_scans(b, f).map(|_| ())),
    ];
    for (name, parse) in parsers {
        let full = bytes(name);
        parse(&full, name).unwrap();
        let cuts = 300;
        for i in 0..cuts {
            let cut = i * (full.len() - 8) / cuts;
            let err = parse(&full[..cut], name).expect_err(&format!("{name} cut at {cut}"));
            assert_eq!(err.file, name);
            assert!(!err.message.is_empty());
        }
    }
}

/// The compressed elements of the scans file: (offset of the tag, its inflated element).
fn compressed_elements(file: &[u8]) -> Vec<(usize, Vec<u8>)> {
    let mut out = Vec::new();
    let mut at = 128;
    while at < file.len() {
        let size = u32::from_le_bytes(file[at + 4..at + 8].try_into().unwrap()) as usize;
        let mut inflated = Vec::new();
        ZlibDecoder::new(&file[at + 8..at + 8 + size])
            .read_to_end(&mut inflated)
            .unwrap();
        out.push((at, inflated));
        at += 8 + size;
    }
    out
}

/// The scans file rebuilt from (possibly altered) inflated elements.
fn recompressed(file: &[u8], elements: &[(usize, Vec<u8>)]) -> Vec<u8> {
    let mut out = file[..128].to_vec();
    for (_, inflated) in elements {
        let mut encoder = ZlibEncoder::new(Vec::new(), Compression::default());
        encoder.write_all(inflated).unwrap();
        let packed = encoder.finish().unwrap();
        out.extend(15u32.to_le_bytes());
        out.extend((packed.len() as u32).to_le_bytes());
        out.extend(packed);
    }
    out
}

#[test]
fn flipped_bytes_inside_a_compressed_element_are_an_error_naming_it() {
    let file = bytes(SCANS_FILE);
    let elements = compressed_elements(&file);
    assert_eq!(elements.len(), 4, "time, TLsr, zt, u");
    let (zt_at, _) = elements[2];
    for k in 0..40 {
        let mut bad = file.clone();
        let at = zt_at + 16 + k * 20_000;
        bad[at] ^= 0xff;
        bad[at + 1] ^= 0x55;
        let err = parse_scans(&bad, SCANS_FILE).expect_err(&format!("flip at {at}"));
        assert!(
            err.message
                .contains(&format!("compressed element at byte {zt_at}")),
            "{err}"
        );
    }
}

#[test]
fn a_detection_matrix_of_the_wrong_height_is_named_with_its_scan() {
    let file = bytes(SCANS_FILE);
    let mut elements = compressed_elements(&file);
    // zt{1} is 3 x 8: its dimensions are the first (3, 8) pair after the cell array's own (1, 7249).
    let zt = &mut elements[2].1;
    let dims = find(zt, &[3, 0, 0, 0, 8, 0, 0, 0]);
    zt[dims..dims + 8].copy_from_slice(&[4, 0, 0, 0, 6, 0, 0, 0]);
    let err = parse_scans(&recompressed(&file, &elements), SCANS_FILE).unwrap_err();
    assert_eq!(err.file, SCANS_FILE);
    assert!(err.message.contains("variable `zt`"), "{err}");
    assert!(
        err.message.contains("zt{1} is [4, 6], expected 3 x M"),
        "{err}"
    );
}

#[test]
fn a_dimension_that_disagrees_with_the_data_is_named() {
    let mut file = bytes(ODOMETRY_FILE);
    // `speed` (the second matrix) announces 61 944 rows but holds 61 945 doubles.
    let name = find(&file, b"speed");
    let dims = name - 16;
    assert_eq!(&file[dims..dims + 4], 61_945i32.to_le_bytes());
    file[dims..dims + 4].copy_from_slice(&61_944i32.to_le_bytes());
    let err = parse_odometry(&file, ODOMETRY_FILE).unwrap_err();
    assert!(
        err.message
            .contains("variable `speed`: 61945 values for dimensions [61944, 1]"),
        "{err}"
    );
}

#[test]
fn a_missing_variable_is_named() {
    let mut file = bytes(ODOMETRY_FILE);
    let name = find(&file, b"steering");
    file[name..name + 8].copy_from_slice(b"steerinG");
    let err = parse_odometry(&file, ODOMETRY_FILE).unwrap_err();
    assert_eq!(err.file, ODOMETRY_FILE);
    assert_eq!(err.message, "variable `steering` is missing");

    let mut file = bytes(GPS_FILE);
    let name = find(&file, b"La_m");
    file[name] = b'X';
    let err = parse_gps(&file, GPS_FILE).unwrap_err();
    assert_eq!(err.message, "variable `La_m` is missing");
}

#[test]
fn a_nan_and_a_stamp_that_goes_back_are_named_with_their_index() {
    let file = bytes(ODOMETRY_FILE);
    // `steering` is the first matrix; its doubles start after its name element.
    let data = find(&file, b"steering") + 8 + 8;
    let mut bad = file.clone();
    bad[data + 8 * 9..data + 8 * 10].copy_from_slice(&f64::NAN.to_le_bytes());
    let err = parse_odometry(&bad, ODOMETRY_FILE).unwrap_err();
    assert_eq!(
        err.message,
        "variable `steering` [10] is NaN, expected a finite number"
    );

    // `time` is stored as int32 milliseconds: make stamp 3 earlier than stamp 2.
    let time = find(&file, b"time") + 4 + 8;
    let mut bad = file.clone();
    let second = i32::from_le_bytes(bad[time + 4..time + 8].try_into().unwrap());
    bad[time + 8..time + 12].copy_from_slice(&(second - 1).to_le_bytes());
    let err = parse_odometry(&bad, ODOMETRY_FILE).unwrap_err();
    assert!(
        err.message
            .starts_with("variable `time` [3] = 21.964 s is earlier than the stamp before it"),
        "{err}"
    );
}

#[test]
fn equal_stamps_are_kept_and_counted_in_one_warning() {
    let mut file = bytes(GPS_FILE);
    let time = find(&file, b"timeGps") + 8 + 8;
    // timeGps is int32 ms: stamp 2 := stamp 1
    let first = file[time..time + 4].to_vec();
    file[time + 4..time + 8].copy_from_slice(&first);
    let (fixes, warnings) = parse_gps(&file, GPS_FILE).unwrap();
    assert_eq!(fixes[0].time, fixes[1].time);
    assert_eq!(warnings.len(), 1);
    assert_eq!(
        warnings[0].kind,
        ekfslam_datasets::WarningKind::DuplicateTime
    );
    assert!(
        warnings[0].message.contains("1 stamps equal"),
        "{}",
        warnings[0].message
    );
}

/// The odometry as read, through the filter's car model (`a` = 3.78 m as published code has it), from the first
/// GPS fix with a heading of 35.5 degrees, each sample held until the next: against the 4 465 GPS fixes within
/// 30 ms of an odometry sample, the position's RMSE is the 149 m the data set's README reports. It pins the units
/// (ms to s), the signs of speed and steering, and the model's use of `H`, `a` and `b`.
#[test]
fn the_odometry_dead_reckons_through_the_car_model_as_the_readme_reports() {
    use ekfslam_ekf::{Vector3, models};
    use victoria_park::car;

    let log = victoria_park::read(&victoria_park_dir()).unwrap();
    let geometry = models::CarGeometry {
        wheel_base: car::WHEEL_BASE,
        encoder_offset: car::ENCODER_OFFSET,
        laser_ahead: car::LASER_AHEAD_PUBLISHED,
        laser_sideways: car::LASER_SIDEWAYS,
    };
    let mut pose = Vector3::new(log.gps[0].x, log.gps[0].y, 35.5f64.to_radians());
    let mut poses = Vec::with_capacity(log.odometry.len());
    for (i, o) in log.odometry.iter().enumerate() {
        poses.push(pose);
        if let Some(next) = log.odometry.get(i + 1) {
            pose =
                models::ackermann_motion(&pose, o.speed, o.steering, next.time - o.time, &geometry)
                    .pose;
        }
    }
    let (mut squares, mut fixes) = (0.0, 0);
    for fix in &log.gps {
        let k = log.odometry.partition_point(|o| o.time < fix.time);
        let nearest = [k.wrapping_sub(1), k]
            .into_iter()
            .filter(|&k| k < log.odometry.len())
            .min_by(|&a, &b| {
                let d = |k: usize| (log.odometry[k].time - fix.time).abs();
                d(a).total_cmp(&d(b))
            });
        if let Some(k) = nearest.filter(|&k| (log.odometry[k].time - fix.time).abs() <= 0.030) {
            squares += (poses[k].x - fix.x).powi(2) + (poses[k].y - fix.y).powi(2);
            fixes += 1;
        }
    }
    let rmse = (squares / fixes as f64).sqrt();
    assert_eq!(fixes, 4_465);
    assert_eq!(rmse.round(), 149.0, "RMSE {rmse}");
}

/// The replay of the real data: every odometry stamp and every scan after the first sample is one step, the
/// steps' `dt` add up to the odometry's span, each step predicts with the sample in force over its interval,
/// and the scans before the first sample are skipped and reported.
#[test]
fn the_replay_interleaves_every_scan_with_the_odometry_in_force() {
    let log = victoria_park::read(&victoria_park_dir()).unwrap();
    let replay = victoria_park::replay(&log).unwrap();
    let skipped = replay.skipped_before_first_odometry;
    assert_eq!(skipped, log.scans.iter().filter(|s| s.time < 21.94).count());
    assert!(skipped > 0 && replay.warnings.len() == 1);
    let scans: Vec<usize> = replay.steps.iter().filter_map(|s| s.scan).collect();
    assert_eq!(scans, (skipped..log.scans.len()).collect::<Vec<_>>());
    let at_odometry = log.scans[skipped..]
        .iter()
        .filter(|s| log.odometry.iter().any(|o| o.time == s.time))
        .count();
    assert_eq!(
        replay.steps.len(),
        log.odometry.len() + log.scans.len() - skipped - at_odometry
    );
    let span: f64 = replay.steps.iter().map(|s| s.dt).sum();
    assert!((span - (1570.54 - 21.94)).abs() < 1e-6, "{span}");
    let first = replay.steps[0];
    assert_eq!((first.time, first.dt, first.speed), (21.94, 0.0, 0.0));
    let mut previous = first.time;
    for step in &replay.steps[1..] {
        assert!(step.dt >= 0.0 && (step.time - previous - step.dt).abs() < 1e-12);
        // the sample in force over (previous, time]: the last one stamped at or before `previous`
        let i = log.odometry.partition_point(|o| o.time <= previous) - 1;
        assert_eq!(
            (step.speed, step.steering),
            (log.odometry[i].speed, log.odometry[i].steering)
        );
        previous = step.time;
    }
}

#[test]
fn a_scan_between_two_samples_splits_the_interval() {
    use victoria_park::{Log, OdometrySample, Scan};
    let sample = |time, speed| OdometrySample {
        time,
        speed,
        steering: 0.1 * speed,
    };
    let scan = |time| Scan {
        time,
        detections: Vec::new(),
    };
    let log = Log {
        odometry: vec![sample(1.0, 1.0), sample(1.025, 2.0), sample(1.05, 3.0)],
        gps: Vec::new(),
        scans: vec![scan(0.9), scan(1.01), scan(1.025), scan(1.06)],
        warnings: Vec::new(),
    };
    let replay = victoria_park::replay(&log).unwrap();
    let steps: Vec<(f64, f64, Option<usize>)> = replay
        .steps
        .iter()
        .map(|s| ((s.dt * 1e3).round(), s.speed, s.scan))
        .collect();
    assert_eq!(
        steps,
        vec![
            (0.0, 0.0, None),
            (10.0, 1.0, Some(1)),
            (15.0, 1.0, Some(2)),
            (25.0, 2.0, None),
            (10.0, 3.0, Some(3)),
        ]
    );
    assert_eq!(replay.skipped_before_first_odometry, 1);
    let empty = Log {
        odometry: Vec::new(),
        ..log
    };
    assert!(
        victoria_park::replay(&empty)
            .unwrap_err()
            .message
            .contains("no odometry sample")
    );
}
