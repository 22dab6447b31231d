//! Real data and calibration: `ekfslam calibrate` against a simulator whose noise is known, the label
//! check on an exported run with two barcodes swapped, and UTIAS MRCLAM Dataset 2 replayed with its calibration.

use std::path::Path;

use ekfslam_harness::calibrate;
use ekfslam_harness::scenario::{Override, load_config, locate};

use crate::util::*;

fn set(key: &str, value: &str) -> Override {
    Override::set(key, value)
}

/// |estimate − truth| within `k` standard errors (the tolerance of a fixed-seed statistical check).
fn within(what: &str, estimate: f64, truth: f64, se: Option<f64>, k: f64) {
    let se = se.unwrap_or_else(|| panic!("{what}: no standard error"));
    assert!(
        (estimate - truth).abs() <= k * se,
        "{what}: {estimate} vs the simulator's {truth}, {:.1} standard errors ({se}) off",
        (estimate - truth).abs() / se
    );
}

#[test]
fn calibrate_recovers_the_simulator_s_noise() {
    // The square scenario, 40 laps: every α and the sensor's σ_r0, k_r, σ_b are known. Tolerance: 4 asymptotic
    // standard errors per parameter (a normal estimate is outside with probability 6e-5; fixed seed).
    let cfg = load_config(
        &scenario("square"),
        &locate::overrides(Some(11), Some(100_000), &[set("plan.laps", "40")]),
    )
    .unwrap();
    let c = calibrate::calibrate_config(&cfg).unwrap();
    assert_eq!(c.alphas.method, "per_step");
    let truth = [0.01, 0.001, 0.01, 0.01, 0.0005, 0.0005];
    for (j, &t) in truth.iter().enumerate() {
        within(
            &format!("α{}", j + 1),
            c.alphas.alphas[j],
            t,
            c.alphas.standard_errors[j],
            4.0,
        );
    }
    let s = &c.sensor;
    within("σ_r0", s.sigma_range, 0.01, s.standard_errors[0], 4.0);
    within("k_r", s.sigma_range_per_m, 0.03, s.standard_errors[1], 4.0);
    within(
        "σ_b (deg)",
        s.sigma_bearing_deg,
        2.0,
        s.standard_errors[2],
        4.0,
    );
    // The simulator's commands are exact up to the noise: the scale is 1 to well within 1 %.
    assert!((c.odometry.scale_v - 1.0).abs() < 0.01, "{:?}", c.odometry);
    assert!(
        (c.odometry.scale_omega - 1.0).abs() < 0.01,
        "{:?}",
        c.odometry
    );
    assert!(
        s.range_outlier_share < 0.001 && s.bearing_outlier_share < 0.001,
        "{s:?}"
    );
}

/// Exports a clutter-free square run as a UTIAS data set into `dir` and returns a replay scenario for it.
fn exported_square(dir: &Path) -> std::path::PathBuf {
    let data = dir.join("data");
    ok(&ekfslam(
        dir,
        &[
            "export",
            "square",
            "--format",
            "utias",
            "--set",
            "sensor.clutter_rate=0",
            "--out",
            data.to_str().unwrap(),
        ],
    ));
    let text = format!(
        "name = \"replay\"\nsteps = 100000\n[dataset]\nformat = \"utias\"\ndir = {:?}\n\
         [filter]\nalphas = [0.01, 0.001, 0.01, 0.01, 0.0005, 0.0005]\nsigma_range = 0.01\n\
         sigma_range_per_m = 0.03\nsigma_bearing_deg = 2.0\n",
        data.display().to_string()
    );
    let file = dir.join("replay.toml");
    std::fs::write(&file, text).unwrap();
    file
}

fn suspects(summary: &serde_json::Value) -> Vec<u64> {
    summary["label_check"]["suspects"]
        .as_array()
        .expect("a label check")
        .iter()
        .map(|s| s["id"].as_u64().unwrap())
        .collect()
}

#[test]
fn the_label_check_flags_exactly_two_swapped_barcodes_and_nothing_on_the_clean_export() {
    let dir = tempfile::tempdir().unwrap();
    let file = exported_square(dir.path());
    let clean = run_to(dir.path(), &file, &dir.path().join("clean"));
    assert_eq!(
        suspects(&clean),
        Vec::<u64>::new(),
        "{}",
        clean["label_check"]
    );
    // Swap the barcodes of subjects 7 and 9: what the camera sees of 7 is now labelled 9, and the reverse.
    let barcodes = dir.path().join("data/Barcodes.dat");
    let text = std::fs::read_to_string(&barcodes).unwrap();
    let swapped: String = text
        .lines()
        .map(|l| match l.split_whitespace().collect::<Vec<_>>()[..] {
            ["7", b] => format!("9\t{b}\n"),
            ["9", b] => format!("7\t{b}\n"),
            _ => format!("{l}\n"),
        })
        .collect();
    assert_ne!(swapped, text);
    std::fs::write(&barcodes, swapped).unwrap();
    let out = dir.path().join("swapped");
    let s = run_to(dir.path(), &file, &out);
    assert_eq!(suspects(&s), vec![7, 9], "{}", s["label_check"]);
    let check = &s["label_check"];
    let aside = check["suspects_set_aside"]["absolute_rmse_m"]
        .as_f64()
        .unwrap();
    let labelled = check["as_labelled"]["absolute_rmse_m"].as_f64().unwrap();
    assert!(
        aside < labelled / 5.0,
        "setting the suspects aside removes their error: {check}"
    );
    let stdout = ok(&ekfslam(
        dir.path(),
        &["run", file.to_str().unwrap(), "--no-record"],
    ));
    assert!(
        stdout.contains("landmark 7: estimate lies") && stdout.contains("label suspect"),
        "{stdout}"
    );
}

#[test]
fn dataset2_robot1_calibrates_replays_with_a_per_landmark_report_and_no_suspect_label() {
    let dir = tempfile::tempdir().unwrap();
    let r1 = scenario("mrclam2_r1");
    let cal = dir.path().join("cal");
    let stdout = ok(&ekfslam(
        dir.path(),
        &[
            "calibrate",
            r1.to_str().unwrap(),
            "--out",
            cal.to_str().unwrap(),
        ],
    ));
    assert!(
        stdout.contains("[filter]") && stdout.contains("odometry_scale = ["),
        "{stdout}"
    );
    let c = json(&cal.join("calibration.json"));
    let log = robot1_log();
    // The floor, computed a second way here from the raw files (each sighting projected with the Vicon pose nearest
    // in time, a landmark's median against its survey, RMS over landmarks). Calibrate matches poses through the
    // replay instead; on this log the two agree exactly, and 5 % leaves room for the matchings to differ.
    let floor = c["floor"]["rmse_median_m"].as_f64().unwrap();
    let second = sensor_floor_by_nearest_pose(&log);
    assert!(
        (floor - second).abs() <= 0.05 * second,
        "calibrate's floor {floor} m against {second} m computed here"
    );
    let out = dir.path().join("run");
    let s = run_to(dir.path(), &r1, &out);
    // Every landmark robot 1 ever sights (counted in its measurement file) is mapped.
    let sighted = sighted_landmarks(&log);
    assert_eq!(s["landmarks_mapped"], sighted.len() as u64);
    assert_eq!(suspects(&s), Vec::<u64>::new(), "{}", s["label_check"]);
    // Measured: 0.076 m aligned (the bar: 2× the floor, 0.108 m) and 0.354 m absolute (bar: below a public
    // peer's 0.580 m); a regression above either bar fails here.
    let aligned = s["landmark_rmse_aligned_m"].as_f64().unwrap();
    assert!(aligned <= 0.108, "aligned landmark RMSE {aligned}");
    let absolute = s["landmark_rmse_m"].as_f64().unwrap();
    assert!(absolute < 0.580, "absolute landmark RMSE {absolute}");
    // Golden: calibrate's own fitted lag on this log (8 rows, 0.16 s); a change here is a change of the estimator
    // or of the reader, to be looked at. It is applied: the scenario's odometry lags its rows by it.
    assert_eq!(c["odometry"]["time_offset_steps"], 8);
    assert_eq!(c["odometry"]["delay_applied"], true);
    assert!(
        stdout.contains("odometry_delay_steps = 8"),
        "calibrate prints the lag for the [dataset] section: {stdout}"
    );
    // The note reports what the dropout rule finds in the ground-truth file.
    let dropouts =
        ekfslam_harness::datasets::utias::heading_dropouts(log.groundtruth.as_ref().unwrap()).len();
    assert!(dropouts > 0, "robot 1's Vicon heading has dropouts");
    let notes = s["dataset_notes"].to_string();
    assert!(
        notes.contains(&format!(
            "{dropouts} ground-truth samples left out as motion-capture dropouts"
        )),
        "{dropouts} dropouts by the rule: {notes}"
    );
    let mut csv = csv::Reader::from_path(out.join("landmarks.csv")).unwrap();
    let headers: Vec<String> = csv.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(
        headers[..8],
        [
            "id", "true_x", "true_y", "est_x", "est_y", "cov_xx", "cov_xy", "cov_yy"
        ]
    );
    assert!(
        headers.iter().any(|h| h == "nees")
            && headers.iter().any(|h| h == "mean_nis_per_observation")
    );
    assert_eq!(csv.records().count(), sighted.len());
}

/// Robot 1 of Dataset 2, as shipped in `scenarios/data`.
fn robot1_log() -> ekfslam_harness::datasets::utias::Log {
    ekfslam_harness::datasets::utias::read(&root().join("scenarios/data/utias-mrclam2"), 1).unwrap()
}

/// The landmark subjects a robot's measurements name (barcodes of the robots themselves left out).
fn sighted_landmarks(
    log: &ekfslam_harness::datasets::utias::Log,
) -> std::collections::BTreeSet<u32> {
    let landmark_of = |barcode: u32| {
        let subject = log.barcodes.iter().find(|b| b.barcode == barcode)?.subject;
        log.landmarks
            .iter()
            .any(|l| l.subject == subject)
            .then_some(subject)
    };
    log.measurements
        .iter()
        .filter_map(|m| landmark_of(m.barcode))
        .collect()
}

/// The sensor floor from the raw files: each sighting projected with the ground-truth pose nearest in time, each
/// landmark's per-axis median against its survey, RMS over the landmarks.
fn sensor_floor_by_nearest_pose(log: &ekfslam_harness::datasets::utias::Log) -> f64 {
    let truth = log.groundtruth.as_ref().unwrap();
    let mut points: std::collections::BTreeMap<u32, (Vec<f64>, Vec<f64>)> = Default::default();
    for m in &log.measurements {
        let Some(b) = log.barcodes.iter().find(|b| b.barcode == m.barcode) else {
            continue;
        };
        if !log.landmarks.iter().any(|l| l.subject == b.subject) {
            continue;
        }
        let i = truth
            .partition_point(|p| p.time < m.time)
            .min(truth.len() - 1);
        let p = if i > 0 && (m.time - truth[i - 1].time) < (truth[i].time - m.time) {
            truth[i - 1]
        } else {
            truth[i]
        };
        let a = p.theta + m.bearing;
        let e = points.entry(b.subject).or_default();
        e.0.push(p.x + m.range * a.cos());
        e.1.push(p.y + m.range * a.sin());
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        if n % 2 == 1 {
            v[n / 2]
        } else {
            0.5 * (v[n / 2 - 1] + v[n / 2])
        }
    };
    let errors: Vec<f64> = points
        .iter_mut()
        .map(|(subject, (xs, ys))| {
            let l = log
                .landmarks
                .iter()
                .find(|l| l.subject == *subject)
                .unwrap();
            (median(xs) - l.x).hypot(median(ys) - l.y)
        })
        .collect();
    (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt()
}
