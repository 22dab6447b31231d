//! Recorded data through the runner: the Freiburg exercise end to end, the course-exact mode against a hand
//! derivation, and simulated runs exported to both formats and read or replayed back.

use ekfslam_harness::datasets::{freiburg, utias};
use ekfslam_harness::ekf::models::arc_to_odometry;
use ekfslam_harness::ekf::{self, wrap_angle};
use ekfslam_harness::export;
use ekfslam_harness::filter::configured;
use ekfslam_harness::runner;
use ekfslam_harness::scenario::{Override, load_config, locate};
use ekfslam_harness::source::make_source;
use nalgebra::{DMatrix, DVector};

use crate::util::*;

fn set(key: &str, value: &str) -> Override {
    Override::set(key, value)
}

#[test]
fn freiburg_runs_end_to_end_with_a_recording_and_maps_well() {
    let dir = tmp();
    let out = dir.path().join("out");
    let stdout = ok(&ekfslam(
        dir.path(),
        &[
            "run",
            scenario("freiburg").to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
    ));
    let s = json(&out.join("summary.json"));
    assert_eq!(s["steps"], 331, "all 331 steps are processed");
    assert_eq!(s["landmarks_mapped"], 9);
    let rmse = s["landmark_rmse_m"].as_f64().unwrap();
    assert!(rmse < 0.5, "landmark RMSE {rmse} m");
    assert!(
        s["final_pose_nees"].is_null(),
        "no trajectory truth, no pose NEES"
    );
    assert!(out.join("freiburg.rrd").exists(), "{stdout}");
}

/// A dense textbook EKF step of the course-exact mode, written from the equations: odometry prediction with additive R,
/// new landmarks set from their first observation with 1000·I prior and no cross terms, then one stacked correction
/// of all the step's observations (new ones with zero innovation), θ and bearing innovations wrapped.
fn course_exact_step(
    mu: &mut DVector<f64>,
    sigma: &mut DMatrix<f64>,
    slots: &mut Vec<u32>,
    step: &freiburg::Step,
) {
    let n = mu.len();
    let (r1, t, r2) = (step.odometry.rot1, step.odometry.trans, step.odometry.rot2);
    let th = mu[2];
    mu[0] += t * (th + r1).cos();
    mu[1] += t * (th + r1).sin();
    mu[2] = wrap_angle(th + r1 + r2);
    let mut g = DMatrix::<f64>::identity(n, n);
    g[(0, 2)] = -t * (th + r1).sin();
    g[(1, 2)] = t * (th + r1).cos();
    let mut r = DMatrix::<f64>::zeros(n, n);
    r[(0, 0)] = 0.1;
    r[(1, 1)] = 0.1;
    r[(2, 2)] = 0.01;
    *sigma = &g * &*sigma * g.transpose() + r;
    for s in &step.sightings {
        if !slots.contains(&s.id) {
            slots.push(s.id);
            let k = mu.len();
            let (x, y, th) = (mu[0], mu[1], mu[2]);
            let mut m = mu.clone().resize_vertically(k + 2, 0.0);
            m[k] = x + s.range * (th + s.bearing).cos();
            m[k + 1] = y + s.range * (th + s.bearing).sin();
            *mu = m;
            let mut c = sigma.clone().resize(k + 2, k + 2, 0.0);
            c[(k, k)] = 1000.0;
            c[(k + 1, k + 1)] = 1000.0;
            *sigma = c;
        }
    }
    let n = mu.len();
    let m = step.sightings.len();
    let mut h = DMatrix::<f64>::zeros(2 * m, n);
    let mut nu = DVector::<f64>::zeros(2 * m);
    let mut q = DMatrix::<f64>::zeros(2 * m, 2 * m);
    for (i, s) in step.sightings.iter().enumerate() {
        let j = 3 + 2 * slots.iter().position(|id| *id == s.id).unwrap();
        let (dx, dy) = (mu[j] - mu[0], mu[j + 1] - mu[1]);
        let qq = dx * dx + dy * dy;
        let sq = qq.sqrt();
        nu[2 * i] = s.range - sq;
        nu[2 * i + 1] = wrap_angle(s.bearing - wrap_angle(dy.atan2(dx) - mu[2]));
        let rows = [
            [-dx / sq, -dy / sq, 0.0, dx / sq, dy / sq],
            [dy / qq, -dx / qq, -1.0, -dy / qq, dx / qq],
        ];
        for (a, row) in rows.iter().enumerate() {
            for (b, col) in [0, 1, 2, j, j + 1].into_iter().enumerate() {
                h[(2 * i + a, col)] = row[b];
            }
        }
        q[(2 * i, 2 * i)] = 0.01;
        q[(2 * i + 1, 2 * i + 1)] = 0.01;
    }
    let s = &h * &*sigma * h.transpose() + q;
    let k = &*sigma * h.transpose() * s.try_inverse().unwrap();
    *mu += &k * nu;
    mu[2] = wrap_angle(mu[2]);
    *sigma = (DMatrix::<f64>::identity(n, n) - &k * &h) * &*sigma;
}

#[test]
fn course_exact_mode_matches_the_equations_for_the_first_steps() {
    let sets = [
        set("filter.landmark_init", "\"prior\""),
        set("filter.update", "\"batch\""),
        set("filter.covariance", "\"standard\""),
    ];
    let log = freiburg::read_sensor_data(&root().join("scenarios/data/freiburg/sensor_data.dat"))
        .unwrap();
    for steps in [1u64, 2, 4] {
        let s = load_config(
            &scenario("freiburg"),
            &locate::overrides(None, Some(steps), &sets),
        )
        .unwrap();
        let mut source = make_source(&s, 0).unwrap();
        let r = runner::run_filter(
            &s,
            source.as_mut(),
            &configured(&s),
            (0, 0),
            runner::RunOptions {
                max_steps: steps,
                recorder: None,
                progress: None,
            },
        )
        .unwrap();
        let (mut mu, mut sigma, mut slots) = (DVector::zeros(3), DMatrix::zeros(3, 3), Vec::new());
        for step in &log.steps[..steps as usize] {
            course_exact_step(&mut mu, &mut sigma, &mut slots, step);
        }
        assert_eq!(
            r.filter.landmark_ids(),
            slots
                .iter()
                .map(|&i| u64::from(i))
                .collect::<Vec<_>>()
                .as_slice()
        );
        let (fm, fc) = (r.filter.mean(), r.filter.cov());
        let rel_m = (fm - &mu).norm() / mu.norm();
        let rel_c = (fc - &sigma).norm() / sigma.norm();
        assert!(
            rel_m < 1e-9,
            "after {steps} steps: mean differs by {rel_m:e} (relative)"
        );
        assert!(
            rel_c < 1e-9,
            "after {steps} steps: covariance differs by {rel_c:e} (relative)"
        );
    }
}

/// A clutter-free, known-id square run, short.
fn square_sets() -> Vec<Override> {
    vec![set("sensor.clutter_rate", "0"), set("sensor.period", "2")]
}

#[test]
fn utias_export_reads_back_bit_exact_and_replays_to_the_live_estimate() {
    let dir = tmp();
    let s = load_config(
        &scenario("square"),
        &locate::overrides(None, Some(150), &square_sets()),
    )
    .unwrap();
    let live = export::capture(&s).unwrap();
    export::write_utias(&live.steps, live.initial_truth, &live.landmarks, dir.path()).unwrap();
    let log = utias::read(dir.path(), export::UTIAS_ROBOT).unwrap();
    // Controls: row k holds step k's control; measurements carry the step's time and raw values.
    assert_eq!(log.odometry.len(), live.steps.len() + 1);
    for (row, st) in log.odometry.iter().zip(&live.steps) {
        let ekf::Control::Velocity { v, omega, .. } = st.control else {
            panic!("velocity control")
        };
        assert_eq!(
            (row.v.to_bits(), row.omega.to_bits()),
            (v.to_bits(), omega.to_bits())
        );
    }
    let live_z: Vec<(u64, u64, u64)> = live
        .steps
        .iter()
        .flat_map(|st| st.sightings.iter().map(move |x| (st.time, x)))
        .map(|(t, x)| match x.z {
            ekf::Measurement::RangeBearing { range, bearing } => {
                (t.to_bits(), range.to_bits(), bearing.to_bits())
            }
            _ => panic!("range-bearing"),
        })
        .collect();
    let read_z: Vec<(u64, u64, u64)> = log
        .measurements
        .iter()
        .map(|m| (m.time.to_bits(), m.range.to_bits(), m.bearing.to_bits()))
        .collect();
    assert_eq!(live_z, read_z);
    // Replaying the export with the same filter settings reproduces the live estimate.
    let text = format!(
        "name = \"replay\"\nsteps = 100000\n[dataset]\nformat = \"utias\"\ndir = {:?}\nrobot = 1\n[robot]\ninitial_pose = [0.0, 0.0, 0.0]\n[filter]\nalphas = {:?}\nsigma_range = {:?}\nsigma_range_per_m = {:?}\nsigma_bearing_deg = {:?}\ncovariance = \"joseph\"\n",
        dir.path().display().to_string(),
        s.scenario.robot.alphas,
        s.scenario.sensor.sigma_range,
        s.scenario.sensor.sigma_range_per_m,
        s.scenario.sensor.sigma_bearing_deg,
    );
    let file = write(dir.path(), "replay.toml", &text);
    let replay_s = load_config(&file, &[]).unwrap();
    let mut source = make_source(&replay_s, 0).unwrap();
    let replay = runner::run_filter(
        &replay_s,
        source.as_mut(),
        &configured(&replay_s),
        (0, 0),
        runner::RunOptions {
            max_steps: 100000,
            recorder: None,
            progress: None,
        },
    )
    .unwrap();
    let (a, b) = (live.result.filter, replay.filter);
    assert_eq!(a.landmark_ids().len(), b.landmark_ids().len());
    let rel_m = (a.mean() - b.mean()).norm() / a.mean().norm();
    let rel_c = (a.cov() - b.cov()).norm() / a.cov().norm();
    assert!(
        rel_m < 1e-9 && rel_c < 1e-9,
        "replay differs from the live run: mean {rel_m:e}, cov {rel_c:e}"
    );
    // The replay knows the truth: its final pose error is that of the live run.
    let error = |rows: &[ekfslam_harness::metrics::StepRow]| {
        rows.last().and_then(|r| r.position_error).unwrap()
    };
    let (le, re) = (
        error(&live.result.metrics.rows),
        error(&replay.metrics.rows),
    );
    assert!(
        (le - re).abs() <= 1e-9 * le,
        "final position error {le} vs {re}"
    );
}

#[test]
fn freiburg_export_reads_back_bit_exact() {
    let dir = tmp();
    let s = load_config(
        &scenario("square"),
        &locate::overrides(None, Some(120), &square_sets()),
    )
    .unwrap();
    let live = export::capture(&s).unwrap();
    export::write_freiburg(&live.steps, &live.landmarks, dir.path()).unwrap();
    let log = freiburg::read_sensor_data(&dir.path().join("sensor_data.dat")).unwrap();
    assert_eq!(log.steps.len(), live.steps.len());
    for (read, st) in log.steps.iter().zip(&live.steps) {
        let ekf::Control::Velocity { v, omega, dt } = st.control else {
            panic!("velocity control")
        };
        let o = arc_to_odometry(v, omega, dt);
        let r = &read.odometry;
        let bits = |a: f64, b: f64, c: f64| (a.to_bits(), b.to_bits(), c.to_bits());
        assert_eq!(bits(r.rot1, r.trans, r.rot2), bits(o.rot1, o.trans, o.rot2));
        let z: Vec<(u32, u64, u64)> = read
            .sightings
            .iter()
            .map(|x| (x.id, x.range.to_bits(), x.bearing.to_bits()))
            .collect();
        let want: Vec<(u32, u64, u64)> = st
            .sightings
            .iter()
            .map(|x| match x.z {
                ekf::Measurement::RangeBearing { range, bearing } => {
                    (x.id.unwrap() as u32, range.to_bits(), bearing.to_bits())
                }
                _ => panic!("range-bearing"),
            })
            .collect();
        assert_eq!(z, want);
    }
    let world = freiburg::read_world(&dir.path().join("world.dat")).unwrap();
    assert_eq!(world.len(), live.landmarks.len());
}

#[test]
fn utias_log_replays_through_the_binary_starting_from_its_first_true_pose() {
    let dir = tmp();
    let data = root().join("crates/datasets/tests/data/utias");
    let text = format!(
        "name = \"mrclam\"\nsteps = 1000\n[dataset]\nformat = \"utias\"\ndir = {:?}\nrobot = 1\ninitial_pose_from_groundtruth = true\n[filter]\nalphas = [0.01, 0.001, 0.01, 0.01, 0.0001, 0.0001]\nsigma_range = 0.1\nsigma_bearing_deg = 3.0\n",
        data.display().to_string()
    );
    let file = write(dir.path(), "mrclam.toml", &text);
    let out = dir.path().join("out");
    let s = run_to(dir.path(), &file, &out);
    assert_eq!(s["source"], "utias");
    // Started at the first true pose: no error at step 0, and the truth gives a pose error and NEES later on.
    let mut rows = csv::Reader::from_path(out.join("steps.csv")).unwrap();
    let headers = rows.headers().unwrap().clone();
    let first = rows.records().next().unwrap().unwrap();
    let get = |name: &str| -> f64 {
        first[headers.iter().position(|h| h == name).unwrap()]
            .parse()
            .unwrap()
    };
    // Robot1_Groundtruth.dat's first row is (3.5, -3.1, 2.3) at the first odometry stamp.
    assert_eq!(
        (get("est_x"), get("est_y"), get("est_theta")),
        (3.5, -3.1, 2.3)
    );
    assert_eq!((get("true_x"), get("true_y")), (3.5, -3.1));
    assert!(s["pose_rmse_m"].as_f64().unwrap().is_finite());
    let notes: Vec<&str> = s["dataset_notes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert!(
        notes.iter().any(|n| n.contains("other robots")),
        "robot-subject measurements are counted: {notes:?}"
    );
}

#[test]
fn export_command_writes_a_data_set_that_runs() {
    let dir = tmp();
    let exported = dir.path().join("exported");
    let stdout = ok(&ekfslam(
        dir.path(),
        &[
            "export",
            "square",
            "--format",
            "utias",
            "--steps",
            "80",
            "--set",
            "sensor.clutter_rate=1",
            "--out",
            exported.to_str().unwrap(),
        ],
    ));
    assert!(
        stdout.contains("left out"),
        "clutter cannot be exported and is counted: {stdout}"
    );
    for f in [
        "Robot1_Odometry.dat",
        "Robot1_Measurement.dat",
        "Robot1_Groundtruth.dat",
        "Landmark_Groundtruth.dat",
        "Barcodes.dat",
    ] {
        assert!(exported.join(f).exists(), "{f} missing");
    }
    let text = format!(
        "name = \"replay\"\nsteps = 1000\n[dataset]\nformat = \"utias\"\ndir = {:?}\n",
        exported.display().to_string()
    );
    // A data set supplies no noise: without the filter's, the replay is refused, naming the key and the remedy.
    let file = write(dir.path(), "replay.toml", &text);
    let o = ekfslam(dir.path(), &["run", file.to_str().unwrap(), "--no-record"]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(
        err.contains("filter.alphas is not set") && err.contains("ekfslam calibrate"),
        "{err}"
    );
    let text = format!(
        "{text}[filter]\nalphas = [0.01, 0.001, 0.01, 0.01, 0.0005, 0.0005]\nsigma_range = 0.01\nsigma_range_per_m = 0.03\nsigma_bearing_deg = 2.0\n"
    );
    let file = write(dir.path(), "replay.toml", &text);
    let summary = run_to(dir.path(), &file, &dir.path().join("out"));
    assert!(summary["landmarks_mapped"].as_u64().unwrap() > 0);
    let fb = dir.path().join("fb");
    ok(&ekfslam(
        dir.path(),
        &[
            "export",
            "square",
            "--format",
            "freiburg",
            "--steps",
            "80",
            "--out",
            fb.to_str().unwrap(),
        ],
    ));
    assert!(fb.join("world.dat").exists() && fb.join("sensor_data.dat").exists());
}
