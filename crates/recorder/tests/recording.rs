//! Recordings written through the public API, decoded back and checked: what was logged, where, and when.

use std::collections::BTreeSet;
use std::path::Path;

use ekfslam_recorder::{
    CompareMap, CompareSeries, Event, EventLevel, FLUSH_BYTES, FLUSH_STEPS, LandmarkEstimate,
    McSeries, Ray, RayKind, Recorder, RecorderError, Shape, Sink, StepConsistency, StepFrame,
    WorldView, paths,
};
use nalgebra::DMatrix;
use re_log_encoding::DecoderApp;
use rerun::components::{Position2D, Scalar, TextLogLevel};
use rerun::log::{Chunk, LogMsg};
use rerun::{Arrows2D, Clear, Ellipses2D, Points2D, Scalars, TextLog, TimelineName};

const STEPS: u64 = 6;

fn world() -> WorldView {
    WorldView {
        arena_min: [-2.0, -2.0],
        arena_max: [2.0, 2.0],
        obstacles: vec![
            Shape::Box {
                center: [0.5, 0.5],
                half_extents: [0.2, 0.1],
                angle: 0.3,
            },
            Shape::Circle {
                center: [-1.0, 0.5],
                radius: 0.25,
            },
        ],
        true_landmarks: vec![(0, [1.5, 0.0]), (1, [0.0, 1.5]), (2, [-1.5, 0.0])],
        robot_radius: 0.1,
    }
}

/// A frame with nothing in it but its time: no truth, the estimate at the origin with a zero covariance, no
/// landmarks, rays, statistics, covariance or events. Tests set what they need with `..bare_frame(…)`.
fn bare_frame<'a>(step: u64, time: f64) -> StepFrame<'a> {
    StepFrame {
        step,
        time,
        true_pose: None,
        est_pose: [0.0; 3],
        est_pose_cov: [[0.0; 3]; 3],
        landmarks: &[],
        rays: &[],
        position_error: None,
        heading_error: None,
        pose_nees: None,
        pose_nees_bounds: None,
        nis: None,
        nis_bounds: None,
        covariance: None,
        events: &[],
    }
}

/// A small, valid pose covariance (σ = 0.1 m, 0.03 rad).
const SMALL_POSE_COV: [[f64; 3]; 3] = [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.001]];

fn est_pose(step: u64) -> [f64; 3] {
    [0.1 * step as f64, -0.05 * step as f64, 0.2 * step as f64]
}

fn pose_nees(step: u64) -> f64 {
    1.0 + 0.37 * step as f64
}

/// Logs `STEPS` steps; the map grows by one landmark per step up to three.
fn log_run(recorder: &mut Recorder) {
    recorder.log_world(&world()).expect("log world");
    let events = [
        Event {
            level: EventLevel::Info,
            text: "new landmark".into(),
        },
        Event {
            level: EventLevel::Warning,
            text: "rejected an outlier".into(),
        },
    ];
    for step in 0..STEPS {
        let landmarks: Vec<LandmarkEstimate> = (0..(step + 1).min(3))
            .map(|id| LandmarkEstimate {
                id,
                mean: [id as f64, 1.0],
                cov: [[0.04, 0.01], [0.01, 0.02]],
            })
            .collect();
        let rays = [
            Ray {
                from: [0.0, 0.0],
                to: [1.0, 0.0],
                kind: RayKind::Updated,
            },
            Ray {
                from: [0.0, 0.0],
                to: [0.0, 1.0],
                kind: RayKind::Clutter,
            },
        ];
        let n = 3 + 2 * landmarks.len();
        let cov = DMatrix::from_fn(n, n, |i, j| if i == j { 1.0 } else { 0.1 });
        let frame = StepFrame {
            step,
            time: 0.1 * step as f64,
            true_pose: Some([0.0, 0.0, 0.0]),
            est_pose: est_pose(step),
            est_pose_cov: [[0.01, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, 0.0, 0.001]],
            landmarks: &landmarks,
            rays: &rays,
            position_error: Some(0.01 * step as f64),
            heading_error: Some(0.001),
            pose_nees: Some(pose_nees(step)),
            pose_nees_bounds: Some((0.216, 9.348)),
            nis: (step > 0).then_some(2.0),
            nis_bounds: (step > 0).then_some((0.1, 7.4)),
            covariance: Some(&cov),
            events: if step == 2 { &events } else { &[] },
        };
        recorder.log_step(&frame).expect("log step");
    }
}

fn decode_file(path: &Path) -> Vec<LogMsg> {
    let file = std::fs::File::open(path).expect("open recording");
    DecoderApp::decode_eager(std::io::BufReader::new(file))
        .expect("an rrd file")
        .collect::<Result<Vec<_>, _>>()
        .expect("well-formed messages")
}

/// The chunks of the recording store (not the blueprint).
fn recording_chunks(msgs: &[LogMsg]) -> Vec<Chunk> {
    msgs.iter()
        .filter_map(|msg| match msg {
            LogMsg::ArrowMsg(store, arrow) if store.is_recording() => {
                Some(Chunk::from_arrow_msg(arrow).expect("a chunk"))
            }
            _ => None,
        })
        .collect()
}

fn at<'a>(chunks: &'a [Chunk], path: &str) -> Vec<&'a Chunk> {
    chunks
        .iter()
        .filter(|c| c.entity_path().to_string() == format!("/{path}"))
        .collect()
}

/// `(step, value)` of every row of `path` that has component `C`, sorted by step.
fn rows<C: rerun::Component + Clone>(
    chunks: &[Chunk],
    path: &str,
    component: rerun::ComponentIdentifier,
) -> Vec<(i64, Vec<C>)> {
    let step = TimelineName::from(paths::STEP);
    let mut out = Vec::new();
    for chunk in at(chunks, path) {
        if chunk.components().get_array(component).is_none() {
            continue;
        }
        let times = chunk
            .timelines()
            .get(&step)
            .expect("on the step timeline")
            .times_raw()
            .to_vec();
        let values: Vec<Vec<C>> = chunk
            .iter_component::<C>(component)
            .map(|v| v.to_vec())
            .collect();
        assert_eq!(times.len(), values.len(), "{path}: one value batch per row");
        out.extend(times.into_iter().zip(values));
    }
    out.sort_by_key(|(t, _)| *t);
    out
}

fn scalars(chunks: &[Chunk], path: &str) -> Vec<(i64, f64)> {
    rows::<Scalar>(chunks, path, Scalars::descriptor_scalars().component)
        .into_iter()
        .map(|(t, v)| {
            assert_eq!(v.len(), 1);
            (t, v[0].0.0)
        })
        .collect()
}

#[test]
fn saved_recording_has_the_layout_and_values() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("run.rrd");
    let mut recorder =
        Recorder::open("ekfslam_test", "run-1", &Sink::Save(path.clone())).expect("open");
    log_run(&mut recorder);
    assert!(!path.exists(), "the final name appears only when finished");
    let finished = recorder.finish().expect("finish");
    assert_eq!(finished.as_deref(), Some(path.as_path()));
    let left: Vec<_> = std::fs::read_dir(dir.path()).expect("read dir").collect();
    assert_eq!(left.len(), 1, "only the finished file: {left:?}");

    let msgs = decode_file(&path);
    assert!(
        msgs.iter()
            .any(|m| matches!(m, LogMsg::ArrowMsg(store, _) if store.is_blueprint())),
        "a blueprint is included"
    );
    let chunks = recording_chunks(&msgs);
    let entities: BTreeSet<String> = chunks.iter().map(|c| c.entity_path().to_string()).collect();
    let expected = [
        paths::WORLD.to_owned(),
        paths::WALLS.to_owned(),
        paths::OBSTACLES.to_owned(),
        paths::LANDMARKS_TRUE.to_owned(),
        paths::ROBOT_TRUE.to_owned(),
        paths::ROBOT_EST.to_owned(),
        paths::ROBOT_EST_COV.to_owned(),
        format!("{}/0", paths::TRAJECTORY_TRUE),
        format!("{}/0", paths::TRAJECTORY_EST),
        paths::LANDMARKS_EST.to_owned(),
        paths::landmark_cov(0),
        paths::landmark_cov(2),
        paths::RAYS.to_owned(),
        paths::POSITION_ERROR.to_owned(),
        paths::HEADING_ERROR.to_owned(),
        paths::POSE_NEES.to_owned(),
        paths::POSE_NEES_BOUND_LO.to_owned(),
        paths::POSE_NEES_BOUND_HI.to_owned(),
        paths::NIS.to_owned(),
        paths::NIS_BOUND_LO.to_owned(),
        paths::NIS_BOUND_HI.to_owned(),
        paths::CORRELATION.to_owned(),
        paths::EVENTS.to_owned(),
    ];
    for path in expected {
        assert!(
            entities.contains(&format!("/{path}")),
            "missing {path} in {entities:?}"
        );
    }

    // The world is static; the robot is not.
    for path in [
        paths::WORLD,
        paths::WALLS,
        paths::OBSTACLES,
        paths::LANDMARKS_TRUE,
    ] {
        let found = at(&chunks, path);
        assert!(
            !found.is_empty() && found.iter().all(|c| c.is_static()),
            "{path} must be static"
        );
    }
    // The robot's position is temporal; only its style (size, colour) is static.
    let origins = Arrows2D::descriptor_origins().component;
    let with_origins: Vec<&Chunk> = at(&chunks, paths::ROBOT_EST)
        .into_iter()
        .filter(|c| c.components().get_array(origins).is_some())
        .collect();
    assert!(!with_origins.is_empty() && with_origins.iter().all(|c| !c.is_static()));

    // One estimated pose per step, at the estimated position, also on the sim_time timeline.
    let origins = rows::<Position2D>(
        &chunks,
        paths::ROBOT_EST,
        Arrows2D::descriptor_origins().component,
    );
    assert_eq!(origins.len(), STEPS as usize);
    for (i, (t, origin)) in origins.iter().enumerate() {
        assert_eq!(*t, i as i64);
        let p = est_pose(i as u64);
        assert_eq!(
            origin.as_slice(),
            &[Position2D::new(p[0] as f32, p[1] as f32)]
        );
    }
    let sim_time = TimelineName::from(paths::SIM_TIME);
    assert!(
        with_origins
            .iter()
            .all(|c| c.timelines().contains_key(&sim_time))
    );

    // The map in the last frame holds three landmarks.
    let landmarks = rows::<Position2D>(
        &chunks,
        paths::LANDMARKS_EST,
        Points2D::descriptor_positions().component,
    );
    assert_eq!(landmarks.len(), STEPS as usize);
    assert_eq!(landmarks.last().map(|(_, p)| p.len()), Some(3));
    assert_eq!(landmarks.first().map(|(_, p)| p.len()), Some(1));

    // Scalars round-trip exactly; NIS only where it was given.
    let nees = scalars(&chunks, paths::POSE_NEES);
    let expected: Vec<(i64, f64)> = (0..STEPS).map(|s| (s as i64, pose_nees(s))).collect();
    assert_eq!(nees, expected);
    assert_eq!(
        scalars(&chunks, paths::POSE_NEES_BOUND_HI).len(),
        STEPS as usize
    );
    let nis = scalars(&chunks, paths::NIS);
    assert_eq!(nis.first(), Some(&(1, 2.0)));
    assert_eq!(nis.len(), STEPS as usize - 1);

    // The warning event keeps its level.
    let levels = rows::<TextLogLevel>(
        &chunks,
        paths::EVENTS,
        TextLog::descriptor_level().component,
    );
    let levels: Vec<String> = levels
        .iter()
        .flat_map(|(_, l)| l.iter().map(|l| l.as_str().to_owned()))
        .collect();
    assert_eq!(levels, [TextLogLevel::INFO, TextLogLevel::WARN]);
}

#[test]
fn a_dropped_recorder_leaves_no_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("failed.rrd");
    {
        let mut recorder =
            Recorder::open("ekfslam_test", "failed", &Sink::Save(path.clone())).expect("open");
        log_run(&mut recorder);
        let partial = recorder.partial_path().expect("a file sink").to_path_buf();
        assert!(
            partial.exists() && partial.to_string_lossy().ends_with(".partial"),
            "written under the temporary name {partial:?}"
        );
    }
    let left: Vec<_> = std::fs::read_dir(dir.path()).expect("read dir").collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn saving_into_a_missing_directory_is_an_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("no/such/dir/run.rrd");
    let result = Recorder::open("ekfslam_test", "x", &Sink::Save(path.clone()));
    match result {
        Err(RecorderError::Io {
            action, path: p, ..
        }) => {
            assert_eq!(action, "create the recording");
            assert_eq!(
                p.parent(),
                path.parent(),
                "names the file it could not create: {p:?}"
            );
        }
        Err(other) => panic!("expected an I/O error naming the file, got {other}"),
        Ok(_) => panic!("opened a recording in a missing directory"),
    }
}

fn memory_chunks(recorder: Recorder, storage: &rerun::sink::MemorySinkStorage) -> Vec<Chunk> {
    assert_eq!(recorder.finish().expect("finish"), None);
    recording_chunks(&storage.take())
}

#[test]
fn landmark_ellipses_are_relogged_when_changed_and_cleared_when_gone() {
    let (mut recorder, storage) = Recorder::memory("ekfslam_test").expect("memory");
    let landmark = |id, var| LandmarkEstimate {
        id,
        mean: [0.0, 0.0],
        cov: [[var, 0.0], [0.0, var]],
    };
    let frames = [
        (0, vec![landmark(1, 1.0), landmark(2, 1.0)]),
        // Unchanged landmark 1: nothing to re-log; landmark 2 left the map.
        (1, vec![landmark(1, 1.0)]),
        // Landmark 1 shrinks by 10 % in variance (5 % in size): visible, re-logged.
        (2, vec![landmark(1, 0.9)]),
    ];
    for (step, landmarks) in frames {
        let frame = StepFrame {
            landmarks: &landmarks,
            ..bare_frame(step, step as f64)
        };
        recorder.log_step(&frame).expect("log step");
    }
    let chunks = memory_chunks(recorder, &storage);
    let steps_with = |id, component| {
        rows::<rerun::components::HalfSize2D>(&chunks, &paths::landmark_cov(id), component)
            .into_iter()
            .map(|(t, _)| t)
            .collect::<Vec<_>>()
    };
    let half_sizes = Ellipses2D::descriptor_half_sizes().component;
    assert_eq!(steps_with(1, half_sizes), [0, 2]);
    assert_eq!(steps_with(2, half_sizes), [0]);
    let cleared = |id| {
        rows::<rerun::components::ClearIsRecursive>(
            &chunks,
            &paths::landmark_cov(id),
            Clear::descriptor_is_recursive().component,
        )
        .into_iter()
        .map(|(t, _)| t)
        .collect::<Vec<_>>()
    };
    assert_eq!(cleared(2), [1]);
    assert!(cleared(1).is_empty());
    // The ellipse style is in each of its rows, not in a static chunk per landmark (a chunk costs more than
    // the rows' few bytes of style).
    assert!(
        at(&chunks, &paths::landmark_cov(1))
            .iter()
            .all(|c| !c.is_static())
    );
    let colored = rows::<rerun::components::Color>(
        &chunks,
        &paths::landmark_cov(1),
        Ellipses2D::descriptor_colors().component,
    );
    let expected = rerun::components::Color::from(ekfslam_recorder::style::ESTIMATE_COV);
    assert_eq!(
        colored,
        [(0, vec![expected]), (2, vec![expected])],
        "the style with every drawn row"
    );
    // Without truth, nothing is logged for it.
    assert!(at(&chunks, paths::ROBOT_TRUE).is_empty());
}

#[test]
fn monte_carlo_series_round_trip() {
    let (mut recorder, storage) = Recorder::memory("ekfslam_test").expect("memory");
    let steps = [0, 10, 20, 30];
    let mean = [None, Some(3.1), Some(2.9), Some(f64::NAN)];
    let lo = [Some(2.5); 4];
    let hi = [Some(3.5); 4];
    let series = McSeries {
        name: "pose_nees",
        steps: &steps,
        mean: &mean,
        lo: &lo,
        hi: &hi,
        runs: Some(&[5, 5, 4, 2]),
    };
    recorder.log_mc_series(&series).expect("log series");
    recorder
        .log_mc_run(
            "pose_nees",
            3,
            &steps,
            &[Some(1.0), Some(2.0), None, Some(4.0)],
        )
        .expect("log run");

    let bad_length = McSeries {
        hi: &hi[..3],
        ..series
    };
    assert!(matches!(
        recorder.log_mc_series(&bad_length),
        Err(RecorderError::LengthMismatch {
            field: "hi",
            steps: 4,
            values: 3,
            ..
        })
    ));
    let bad_runs = McSeries {
        runs: Some(&[5, 5]),
        ..series
    };
    assert!(matches!(
        recorder.log_mc_series(&bad_runs),
        Err(RecorderError::LengthMismatch { field: "runs", .. })
    ));
    assert!(matches!(
        recorder.log_mc_run("pose/nees", 0, &steps, &mean),
        Err(RecorderError::InvalidSeriesName(_))
    ));

    let chunks = memory_chunks(recorder, &storage);
    // `None` and non-finite values are skipped, the rest keep their step.
    assert_eq!(
        scalars(&chunks, &paths::mc_series("pose_nees", "mean")),
        [(10, 3.1), (20, 2.9)]
    );
    assert_eq!(
        scalars(&chunks, &paths::mc_series("pose_nees", "lo")).len(),
        4
    );
    assert_eq!(
        scalars(&chunks, &paths::mc_run("pose_nees", 3)),
        [(0, 1.0), (10, 2.0), (30, 4.0)]
    );
    // Steps 20 and 30 average fewer than the 5 runs of the others: marked on the mean where it has a value.
    assert_eq!(
        scalars(
            &chunks,
            &paths::mc_series("pose_nees", paths::MC_FEWER_RUNS)
        ),
        [(20, 2.9)]
    );
}

/// A comparison: each filter's line on the plot all filters share, the bounds once, each filter's map in the world.
#[test]
fn comparison_series_share_one_plot_per_statistic() {
    let (mut recorder, storage) = Recorder::memory("ekfslam_test").expect("memory");
    let steps = [1, 2, 3];
    let hi = [Some(4.0), Some(4.5), Some(6.0)];
    recorder
        .log_mc_bounds("pose_nees", &steps, &[Some(2.0); 3], &hi)
        .expect("bounds");
    // The last step averages 3 of 5 runs: marked once, on the upper bound.
    recorder
        .log_fewer_runs("pose_nees", &steps, &hi, &[5, 5, 3])
        .expect("fewer runs");
    assert!(matches!(
        recorder.log_fewer_runs("pose_nees", &steps, &hi, &[5, 5]),
        Err(RecorderError::LengthMismatch { field: "runs", .. })
    ));
    for (index, filter) in ["ekf", "fej"].into_iter().enumerate() {
        let v = index as f64;
        recorder
            .log_compare_series(&CompareSeries {
                name: "pose_nees",
                filter,
                index,
                steps: &steps,
                mean: &[Some(3.0 + v), Some(5.0 + v), None],
            })
            .expect("series");
        recorder
            .log_compare_map(&CompareMap {
                filter,
                index,
                trajectory: &[[0.0, 0.0], [1.0, v]],
                landmarks: &[[2.0, v]],
            })
            .expect("map");
    }
    assert!(matches!(
        recorder.log_compare_series(&CompareSeries {
            name: "pose_nees",
            filter: "e/kf",
            index: 0,
            steps: &steps,
            mean: &[None; 3],
        }),
        Err(RecorderError::InvalidSeriesName(_))
    ));
    let chunks = memory_chunks(recorder, &storage);
    assert_eq!(
        scalars(&chunks, &paths::mc_filter("pose_nees", "fej")),
        [(1, 4.0), (2, 6.0)]
    );
    assert_eq!(
        scalars(&chunks, &paths::mc_filter("pose_nees", "ekf")),
        [(1, 3.0), (2, 5.0)]
    );
    assert_eq!(
        scalars(&chunks, &paths::mc_series("pose_nees", "hi")).len(),
        3
    );
    assert_eq!(
        scalars(
            &chunks,
            &paths::mc_series("pose_nees", paths::MC_FEWER_RUNS)
        ),
        [(3, 6.0)]
    );
    for filter in ["ekf", "fej"] {
        for part in ["trajectory", "landmarks"] {
            let path = paths::compare_world(filter, part);
            assert!(!at(&chunks, &path).is_empty(), "nothing at {path}");
        }
    }
}

#[test]
fn invalid_time_and_step_are_errors() {
    let (mut recorder, _storage) = Recorder::memory("ekfslam_test").expect("memory");
    let frame = bare_frame(0, f64::NAN);
    assert!(matches!(
        recorder.log_step(&frame),
        Err(RecorderError::InvalidTime(_))
    ));
    let frame = StepFrame {
        step: u64::MAX,
        time: 0.0,
        ..frame
    };
    assert!(matches!(
        recorder.log_step(&frame),
        Err(RecorderError::StepOutOfRange(u64::MAX))
    ));
    let wide = DMatrix::zeros(2, 3);
    let frame = StepFrame {
        step: 1,
        covariance: Some(&wide),
        ..frame
    };
    assert!(matches!(
        recorder.log_step(&frame),
        Err(RecorderError::NonSquareCovariance { .. })
    ));
}

/// The pose ellipse is the 95 % contour: every point d from the estimate has dᵀ Σ⁻¹ d = χ²₂(0.95) = 5.991
/// (k ≈ 2.4477 standard deviations, not 1.96). It is an axis-aligned `Ellipses2D` placed and turned by the
/// entity's `Transform3D`, so the outline is rebuilt from the logged centre, angle and half sizes.
#[test]
fn the_pose_ellipse_is_the_95_percent_contour() {
    let (mut recorder, storage) = Recorder::memory("ekfslam_test").expect("memory");
    log_run(&mut recorder);
    let chunks = memory_chunks(recorder, &storage);
    let translations = rows::<rerun::components::Translation3D>(
        &chunks,
        paths::ROBOT_EST_COV,
        rerun::Transform3D::descriptor_translation().component,
    );
    let rotations = rows::<rerun::components::RotationAxisAngle>(
        &chunks,
        paths::ROBOT_EST_COV,
        rerun::Transform3D::descriptor_rotation_axis_angle().component,
    );
    let half_sizes = rows::<rerun::components::HalfSize2D>(
        &chunks,
        paths::ROBOT_EST_COV,
        Ellipses2D::descriptor_half_sizes().component,
    );
    assert_eq!(half_sizes.len(), STEPS as usize, "one ellipse per step");
    let chi2 = -2.0 * (0.05f64).ln();
    for ((step, center), ((_, rotation), (_, half_size))) in
        translations.iter().zip(rotations.iter().zip(&half_sizes))
    {
        let [x, y, _] = est_pose(*step as u64);
        let (cx, cy) = (f64::from(center[0].0.x()), f64::from(center[0].0.y()));
        assert!(
            (cx - x).abs() < 1e-6 && (cy - y).abs() < 1e-6,
            "centred on the estimate"
        );
        assert_eq!(rotation[0].0.axis, [0.0, 0.0, 1.0].into(), "turned about z");
        let angle = f64::from(rotation[0].0.angle.radians());
        let (a, b) = (f64::from(half_size[0].0.x()), f64::from(half_size[0].0.y()));
        for i in 0..32 {
            let t = std::f64::consts::TAU * f64::from(i) / 32.0;
            let (u, v) = (a * t.cos(), b * t.sin());
            let dx = angle.cos() * u - angle.sin() * v;
            let dy = angle.sin() * u + angle.cos() * v;
            let m = dx * dx / 0.01 + dy * dy / 0.02;
            assert!(
                (m - chi2).abs() <= 1e-5 * chi2,
                "step {step}: dᵀΣ⁻¹d = {m}, not {chi2}"
            );
        }
    }
}

/// Every row of every chunk, one line per (entity, static or step and sim_time, component) with the row's
/// values: two recordings with the same lines hold the same data, however it was cut into chunks.
fn canonical_rows(chunks: &[Chunk]) -> Vec<String> {
    use rerun::external::arrow::array::Array as _;
    let step = TimelineName::from(paths::STEP);
    let sim_time = TimelineName::from(paths::SIM_TIME);
    let mut out = Vec::new();
    // `__properties` holds the recording's start time and name, which differ by design.
    for chunk in chunks
        .iter()
        .filter(|c| !c.entity_path().to_string().starts_with("/__"))
    {
        let time = |name: &TimelineName, row: usize| {
            chunk
                .timelines()
                .get(name)
                .map(|c| c.times_raw()[row].to_string())
        };
        for column in chunk.components().values() {
            let list = &column.list_array;
            for row in 0..chunk.num_rows() {
                if !list.is_valid(row) {
                    continue;
                }
                let when = if chunk.is_static() {
                    "static".to_owned()
                } else {
                    format!(
                        "step {:?} sim_time {:?}",
                        time(&step, row),
                        time(&sim_time, row)
                    )
                };
                out.push(format!(
                    "{} @ {when} {}: {:?}",
                    chunk.entity_path(),
                    column.descriptor,
                    list.value(row)
                ));
            }
        }
    }
    out.sort();
    out
}

/// A run long enough to send columns more than once (`FLUSH_STEPS`) and to close trajectory segments, with
/// the truth ending early, landmarks leaving the map, a step without rays and an invalid pose covariance.
fn log_long_run(recorder: &mut Recorder, steps: u64) {
    recorder.log_world(&world()).expect("log world");
    let events = [Event {
        level: EventLevel::Info,
        text: "loop closure".into(),
    }];
    for step in 0..steps {
        let s = step as f64;
        let landmarks: Vec<LandmarkEstimate> = (0..(step / 50 + 1).min(6))
            .filter(|id| !(step > 300 && *id == 2))
            .map(|id| LandmarkEstimate {
                id,
                mean: [id as f64, 1.0 + 0.001 * s],
                cov: [[0.04 / (1.0 + 0.01 * s), 0.01], [0.01, 0.02]],
            })
            .collect();
        let rays: Vec<Ray> = (0..step % 4)
            .map(|i| Ray {
                from: [0.0, 0.0],
                to: [i as f64, 1.0],
                kind: if i == 1 {
                    RayKind::Rejected
                } else {
                    RayKind::Updated
                },
            })
            .collect();
        let pose_var = if step == 77 { -1.0 } else { 0.01 };
        let n = 3 + 2 * landmarks.len();
        let cov = DMatrix::from_fn(n, n, |i, j| if i == j { 1.0 } else { 0.2 });
        let frame = StepFrame {
            step,
            time: 0.1 * s,
            true_pose: (step < 500).then_some([0.01 * s, 0.0, 0.0]),
            est_pose: [0.01 * s, 0.001 * s, 0.01 * s],
            est_pose_cov: [[pose_var, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, 0.0, 0.001]],
            landmarks: &landmarks,
            rays: &rays,
            position_error: (step < 500).then_some(0.001 * s),
            heading_error: (step < 500).then_some(0.0001 * s),
            pose_nees: (step < 500).then_some(1.0 + (s * 0.1).sin()),
            pose_nees_bounds: (step < 500).then_some((0.216, 9.348)),
            nis: (step % 3 != 0).then_some(2.0 + (s * 0.3).cos()),
            nis_bounds: (step % 3 != 0).then_some((0.1, 7.4)),
            covariance: (step % 100 == 0).then_some(&cov),
            events: if step % 250 == 0 { &events } else { &[] },
        };
        let extra = StepConsistency {
            position_nees: (step < 500).then_some(0.5 + 0.001 * s),
            position_nees_bounds: (step < 500).then_some((0.05, 7.38)),
            map_nees: (step > 0).then_some(1.1),
            map_nees_bounds: (step > 0).then_some((0.3, 2.0)),
        };
        recorder.log_step_with(&frame, &extra).expect("log step");
    }
}

#[test]
fn a_file_recording_sent_in_columns_holds_what_a_live_one_streams() {
    let steps = FLUSH_STEPS as u64 + 88;
    let (mut live, live_storage) = Recorder::memory("ekfslam_test").expect("memory");
    log_long_run(&mut live, steps);
    let live_rows = canonical_rows(&memory_chunks(live, &live_storage));

    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("run.rrd");
    let mut file = Recorder::open("ekfslam_test", "run", &Sink::Save(path.clone())).expect("open");
    log_long_run(&mut file, steps);
    file.finish().expect("finish");
    let file_chunks = recording_chunks(&decode_file(&path));
    let file_rows = canonical_rows(&file_chunks);

    // Same data, row for row (both recordings' first differing row is shown on failure).
    let first_difference = live_rows.iter().zip(&file_rows).find(|(a, b)| a != b);
    assert_eq!(first_difference, None);
    assert_eq!(live_rows.len(), file_rows.len());
    // Not vacuous: every step's estimated pose is there, the trajectory has several segments, and the file
    // came in far fewer chunks than a row per entity and step.
    let origins = rows::<Position2D>(
        &file_chunks,
        paths::ROBOT_EST,
        Arrows2D::descriptor_origins().component,
    );
    assert_eq!(origins.len(), steps as usize);
    assert!(
        file_rows
            .iter()
            .any(|r| r.starts_with(&format!("/{}/4 ", paths::TRAJECTORY_EST)))
    );
    let temporal = file_chunks.iter().filter(|c| !c.is_static()).count();
    assert!(temporal < 400, "{temporal} temporal chunks");
}

/// Logs `steps` steps of `rays` rays each (and nothing else that varies): 24 bytes a ray (two points, a colour).
fn log_rays_run(recorder: &mut Recorder, steps: u64, rays: usize) {
    for step in 0..steps {
        let rays: Vec<Ray> = (0..rays)
            .map(|i| Ray {
                from: [0.0, 0.0],
                to: [i as f64, step as f64],
                kind: RayKind::Updated,
            })
            .collect();
        let frame = StepFrame {
            est_pose_cov: SMALL_POSE_COV,
            rays: &rays,
            ..bare_frame(step, 0.1 * step as f64)
        };
        recorder.log_step(&frame).expect("log step");
    }
}

/// Columns are also sent when [`FLUSH_BYTES`] of values are buffered, long before [`FLUSH_STEPS`] steps: a run
/// with large steps keeps a bounded buffer, and its file still holds what a live recording streams.
#[test]
fn columns_are_sent_when_their_bytes_reach_the_bound() {
    const RAYS: usize = 2000;
    // 24 bytes a ray: the bound is reached after ~FLUSH_BYTES / (24 RAYS) steps (87), far below FLUSH_STEPS;
    // two and a half times that sends the rays' columns three times.
    let steps = (5 * FLUSH_BYTES / (2 * 24 * RAYS)) as u64;
    assert!(steps < FLUSH_STEPS as u64 / 4);
    let (mut live, live_storage) = Recorder::memory("ekfslam_test").expect("memory");
    log_rays_run(&mut live, steps, RAYS);
    let live_rows = canonical_rows(&memory_chunks(live, &live_storage));

    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("rays.rrd");
    let mut file = Recorder::open("ekfslam_test", "rays", &Sink::Save(path.clone())).expect("open");
    log_rays_run(&mut file, steps, RAYS);
    file.finish().expect("finish");
    let file_chunks = recording_chunks(&decode_file(&path));
    let rays: Vec<&Chunk> = at(&file_chunks, paths::RAYS)
        .into_iter()
        .filter(|c| !c.is_static())
        .collect();
    assert!(rays.len() >= 2, "sent {} times", rays.len());
    assert!(rays.len() <= 4, "sent {} times", rays.len());
    let file_rows = canonical_rows(&file_chunks);
    let first_difference = live_rows.iter().zip(&file_rows).find(|(a, b)| a != b);
    assert_eq!(first_difference, None);
    assert_eq!(live_rows.len(), file_rows.len());
}

/// Frames whose covariance alone is over 4 MiB (a 730-state map) are handed to the recorder's thread one
/// at a time, waiting for it (their memory is not queued many times over); every one is in the file.
#[test]
fn frames_with_a_large_covariance_are_all_recorded() {
    let n = 730;
    let cov = DMatrix::from_fn(n, n, |i, j| if i == j { 1.0 } else { 0.01 });
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("large.rrd");
    let mut file =
        Recorder::open("ekfslam_test", "large", &Sink::Save(path.clone())).expect("open");
    for step in 0..5 {
        let frame = StepFrame {
            est_pose_cov: SMALL_POSE_COV,
            covariance: Some(&cov),
            ..bare_frame(step, step as f64)
        };
        file.log_step(&frame).expect("log step");
    }
    file.finish().expect("finish");
    let chunks = recording_chunks(&decode_file(&path));
    let step = TimelineName::from(paths::STEP);
    let mut images: Vec<i64> = at(&chunks, paths::CORRELATION)
        .iter()
        .flat_map(|c| {
            c.timelines()
                .get(&step)
                .expect("on step")
                .times_raw()
                .to_vec()
        })
        .collect();
    images.sort_unstable();
    assert_eq!(images, [0, 1, 2, 3, 4]);
}

#[test]
fn labels_are_logged_when_the_set_of_landmarks_changes() {
    let (mut recorder, storage) = Recorder::memory_buffered("ekfslam_test").expect("memory");
    log_long_run(&mut recorder, 320);
    let chunks = memory_chunks(recorder, &storage);
    let labels = rows::<rerun::components::Text>(
        &chunks,
        paths::LANDMARKS_EST,
        Points2D::descriptor_labels().component,
    );
    let steps: Vec<i64> = labels.iter().map(|(t, _)| *t).collect();
    // One more landmark every 50 steps, landmark 2 gone after step 300.
    assert_eq!(steps, [0, 50, 100, 150, 200, 250, 301]);
    let last: Vec<String> = labels[6].1.iter().map(|t| t.to_string()).collect();
    assert_eq!(last, ["0", "1", "3", "4", "5"]);
}
