//! Per-step logging: the state a run's steps need (trajectories, which ellipses were drawn, which styles were
//! sent), and where that work runs.
//!
//! A live viewer gets each step at once, logged on the caller's thread. For a file (steps buffered and sent in
//! columns, see `emit.rs`), the whole step — geometry, buffering and the periodic `send_columns` — runs on a
//! thread of its own, fed through a bounded channel with an owned copy of each frame: the run's thread then
//! only copies its frame (a few hundred bytes; the covariance matrix only on the steps that draw it), and the
//! recording is built while the run goes on instead of after it. Frames are handled in the order they were
//! sent by one thread, so the recording is the same as if they were logged inline (`tests/recording.rs`
//! compares a file with a live recording row by row).
//!
//! What can be refused about a frame (its step, its time, a non-square covariance) is checked on the caller's
//! thread before the frame is handed over, so those errors come back from the call that caused them. An error
//! of Rerun's on the worker stops it; it is returned by the next `log_step` or by `finish`.

use std::collections::{BTreeMap, HashSet};
use std::sync::mpsc::{Receiver, SyncSender};
use std::thread::JoinHandle;

use rerun::components::{Radius, TextLogLevel};
use rerun::{
    Arrows2D, AsComponents, Clear, Ellipses2D, Image, LineStrips2D, Points2D, RecordingStream,
    SerializedComponentBatch, SeriesLines, TextLog,
};

use crate::blueprint::Contents;
use crate::emit::{Emitter, Placement, RowStyle, StepTime};
use crate::geometry::{self, ELLIPSE_SCALE_95, Ellipse};
use crate::style::{self, Rgba};
use crate::trajectory::Trajectory;
use crate::{
    Event, EventLevel, LandmarkEstimate, Ray, Real, RecorderError, StepConsistency, StepFrame,
    paths,
};

/// Robot radius until a world says otherwise (e.g. recorded data without a world).
pub const DEFAULT_ROBOT_RADIUS: Real = 0.1;
/// Heading arrow length, in robot radii.
const HEADING_LENGTH: Real = 2.5;
/// Draw orders (higher on top): paths below rays below uncertainty below robots.
const ORDER_TRAJECTORY: f32 = 15.0;
const ORDER_RAYS: f32 = 18.0;
const ORDER_COVARIANCE: f32 = 22.0;
const ORDER_ROBOT: f32 = 40.0;
/// The style of every covariance ellipse, in each of its rows (see [`RowStyle`]).
const COVARIANCE_STYLE: RowStyle = RowStyle {
    color: style::ESTIMATE_COV,
    line_radius: 1.0,
    draw_order: ORDER_COVARIANCE,
};
/// A landmark ellipse is re-logged when it moved or changed by more than this share of its semi-major axis.
const REDRAW_TOLERANCE: Real = 0.01;
/// Frames handed to the worker at once: waking a thread costs several microseconds, about what a step's
/// logging costs, so frames go in batches; small ones, since the last batch is only logged in `finish`.
const BATCH_FRAMES: usize = 16;
/// Bytes of frames (mostly covariance matrices, on the steps that draw the correlation image) that make a batch
/// be handed over before it has [`BATCH_FRAMES`] frames, and wait until the worker has logged it: a large map's
/// covariance (8 MB at 500 landmarks) is then never queued many times over.
const BATCH_BYTES: usize = 4 << 20;
/// Batches queued for the worker before `log_step` waits for it: with [`BATCH_BYTES`], bounds the memory frames
/// waiting for a slow worker take (16 × 4 MiB at most).
const QUEUED_BATCHES: usize = 16;

/// The state of a run's steps in the recording.
pub struct StepLogger {
    rec: RecordingStream,
    emit: Emitter,
    robot_radius: Real,
    true_trajectory: Trajectory,
    est_trajectory: Trajectory,
    /// The ellipse last logged per landmark id (to skip unchanged ones and clear those that leave the map).
    landmark_ellipses: BTreeMap<u64, Ellipse>,
    /// The landmark ids whose labels were logged last.
    labelled_ids: Vec<u64>,
    /// The state size the correlation image's labels were logged for.
    correlation_labels: usize,
    /// Entities whose static style has been logged.
    styled: HashSet<String>,
    /// What the steps logged, for the layout: `series`, `correlation`, `events`.
    contents: Contents,
    /// Whether the true robot is on screen (cleared when the truth stops).
    true_robot_shown: bool,
}

impl StepLogger {
    pub fn new(rec: RecordingStream, emit: Emitter) -> Self {
        Self {
            rec,
            emit,
            robot_radius: DEFAULT_ROBOT_RADIUS,
            true_trajectory: Trajectory::new(paths::TRAJECTORY_TRUE),
            est_trajectory: Trajectory::new(paths::TRAJECTORY_EST),
            landmark_ellipses: BTreeMap::new(),
            labelled_ids: Vec::new(),
            correlation_labels: 0,
            styled: HashSet::new(),
            contents: Contents::default(),
            true_robot_shown: false,
        }
    }

    pub fn is_stream(&self) -> bool {
        self.emit.is_stream()
    }

    /// Logs one step whose step, time and covariance shape were checked (`t` holds the first two).
    fn log(
        &mut self,
        t: StepTime,
        frame: &StepFrame,
        extra: &StepConsistency,
    ) -> Result<(), RecorderError> {
        if self.emit.is_stream() {
            t.set_on(&self.rec);
        }
        if let Some(pose) = frame.true_pose {
            self.log_robot(paths::ROBOT_TRUE, t, pose, style::TRUTH)?;
            self.log_trajectory(Path::True, t, [pose[0], pose[1]])?;
            self.true_robot_shown = true;
        } else if self.true_robot_shown {
            // The truth ended (a log's ground truth is shorter than its odometry): no stale true robot.
            t.set_on(&self.rec);
            self.rec.log(paths::ROBOT_TRUE, &Clear::flat())?;
            self.true_robot_shown = false;
        }
        self.log_robot(paths::ROBOT_EST, t, frame.est_pose, style::ESTIMATE)?;
        let [x, y, _] = frame.est_pose;
        self.log_trajectory(Path::Estimated, t, [x, y])?;
        self.log_pose_ellipse(t, frame)?;
        self.log_landmarks(t, frame)?;
        self.log_rays(t, frame)?;
        self.log_plots(t, frame, extra)?;
        // The shape was checked by the caller: a non-square matrix cannot get here.
        let correlation = frame.covariance.map(style::correlation_image).transpose()?;
        if let Some((rgb, size)) = correlation.filter(|(_, size)| size[0] > 0) {
            t.set_on(&self.rec);
            self.rec
                .log(paths::CORRELATION, &Image::from_rgb24(rgb, size))?;
            self.log_correlation_labels(size[0] as usize, frame)?;
            self.contents.correlation = true;
        }
        if !frame.events.is_empty() {
            t.set_on(&self.rec);
            self.contents.events = true;
        }
        for event in frame.events {
            let level = match event.level {
                EventLevel::Info => TextLogLevel::INFO,
                EventLevel::Warning => TextLogLevel::WARN,
            };
            self.rec.log(
                paths::EVENTS,
                &TextLog::new(event.text.as_str()).with_level(level),
            )?;
        }
        self.emit.end_step(&self.rec)
    }

    /// Sends whatever is buffered.
    fn flush(&mut self) -> Result<(), RecorderError> {
        self.emit.flush(&self.rec)
    }

    /// Logs the style `make` builds as static data of `path` the first time `path` is used.
    fn style_once(
        &mut self,
        path: &str,
        make: impl FnOnce() -> Vec<SerializedComponentBatch>,
    ) -> Result<(), RecorderError> {
        style_once(&self.rec, &mut self.styled, path, make)
    }

    /// A robot as a circle of its radius with a heading arrow; size and colours are static.
    fn log_robot(
        &mut self,
        path: &str,
        t: StepTime,
        pose: [Real; 3],
        color: Rgba,
    ) -> Result<(), RecorderError> {
        let r = self.robot_radius;
        self.style_once(path, || {
            batches(&[
                &Ellipses2D::update_fields()
                    .with_half_sizes([[r as f32, r as f32]])
                    .with_colors([color])
                    .with_line_radii([Radius::new_ui_points(1.0)]),
                &Arrows2D::update_fields()
                    .with_colors([color])
                    .with_radii([Radius::new_ui_points(1.5)])
                    .with_draw_order(ORDER_ROBOT),
            ])
        })?;
        let center = point([pose[0], pose[1]]);
        let heading = point(geometry::heading(pose, HEADING_LENGTH * r));
        self.emit.robot(&self.rec, path, t, center, heading)
    }

    /// Appends a point to a trajectory and logs its open segment; a segment it closed is sent at once.
    fn log_trajectory(
        &mut self,
        which: Path,
        t: StepTime,
        point: [Real; 2],
    ) -> Result<(), RecorderError> {
        let (trajectory, color) = match which {
            Path::True => (&mut self.true_trajectory, style::TRUE_TRAJECTORY),
            Path::Estimated => (&mut self.est_trajectory, style::ESTIMATE),
        };
        let closed = trajectory.push(point);
        if let Some(closed) = closed {
            self.emit.send_strips(&self.rec, &closed)?;
        }
        let style = RowStyle {
            color,
            line_radius: 1.0,
            draw_order: ORDER_TRAJECTORY,
        };
        let points = trajectory.points().to_vec();
        self.emit
            .styled_strips(&self.rec, trajectory.path(), t, vec![points], style)
    }

    /// The 95 % ellipse of the estimated position, drawn like the landmarks' (an `Ellipses2D` placed and
    /// turned by its `Transform3D`: 28 bytes a step instead of a 49-point polyline's 392).
    fn log_pose_ellipse(&mut self, t: StepTime, frame: &StepFrame) -> Result<(), RecorderError> {
        let [x, y, _] = frame.est_pose;
        let c = frame.est_pose_cov;
        let placement = geometry::covariance_ellipse(
            [x, y],
            [[c[0][0], c[0][1]], [c[1][0], c[1][1]]],
            ELLIPSE_SCALE_95,
        )
        .map(placement);
        // An invalid covariance logs an empty batch, so the previous ellipse does not linger.
        self.emit.ellipses(
            &self.rec,
            paths::ROBOT_EST_COV,
            t,
            placement.as_slice(),
            COVARIANCE_STYLE,
        )
    }

    /// Landmark means as labelled points, every step (the labels only when the set of ids changed); their 95 %
    /// ellipses as one `Ellipses2D` per landmark, placed and rotated by a `Transform3D` (about 40 bytes instead
    /// of a polyline's 400), with its style in each row and the shape re-logged only when it
    /// moved by more than [`REDRAW_TOLERANCE`] of its size: converged landmarks then cost nothing, which
    /// matters for thousands of steps with a hundred of them.
    fn log_landmarks(&mut self, t: StepTime, frame: &StepFrame) -> Result<(), RecorderError> {
        self.style_once(paths::LANDMARKS_EST, || {
            Points2D::update_fields()
                .with_colors([style::ESTIMATE])
                .with_radii([Radius::new_ui_points(3.0)])
                .with_show_labels(true)
                .as_serialized_batches()
        })?;
        let means: Vec<[f32; 2]> = frame.landmarks.iter().map(|l| point(l.mean)).collect();
        self.emit
            .positions(&self.rec, paths::LANDMARKS_EST, t, &means)?;
        if !frame
            .landmarks
            .iter()
            .map(|l| l.id)
            .eq(self.labelled_ids.iter().copied())
        {
            self.labelled_ids = frame.landmarks.iter().map(|l| l.id).collect();
            let labels: Vec<String> = self.labelled_ids.iter().map(u64::to_string).collect();
            self.emit
                .labels(&self.rec, paths::LANDMARKS_EST, t, &labels)?;
        }
        let mut drawn = BTreeMap::new();
        for landmark in frame.landmarks {
            let Some(ellipse) =
                geometry::covariance_ellipse(landmark.mean, landmark.cov, ELLIPSE_SCALE_95)
            else {
                continue;
            };
            if let Some(last) = self.landmark_ellipses.remove(&landmark.id)
                && !ellipse.differs_visibly(&last, REDRAW_TOLERANCE)
            {
                drawn.insert(landmark.id, last);
                continue;
            }
            let path = paths::landmark_cov(landmark.id);
            self.emit
                .ellipses(&self.rec, &path, t, &[placement(ellipse)], COVARIANCE_STYLE)?;
            drawn.insert(landmark.id, ellipse);
        }
        // What is left was drawn before but is not in this frame (or has no valid covariance now).
        if !self.landmark_ellipses.is_empty() {
            t.set_on(&self.rec);
        }
        for gone in self.landmark_ellipses.keys() {
            self.rec.log(paths::landmark_cov(*gone), &Clear::flat())?;
        }
        self.landmark_ellipses = drawn;
        Ok(())
    }

    fn log_rays(&mut self, t: StepTime, frame: &StepFrame) -> Result<(), RecorderError> {
        self.style_once(paths::RAYS, || {
            LineStrips2D::update_fields()
                .with_radii([Radius::new_ui_points(0.75)])
                .with_draw_order(ORDER_RAYS)
                .as_serialized_batches()
        })?;
        let strips: Vec<Vec<[f32; 2]>> = frame
            .rays
            .iter()
            .map(|ray| vec![point(ray.from), point(ray.to)])
            .collect();
        let colors: Vec<Rgba> = frame
            .rays
            .iter()
            .map(|ray| style::ray_color(ray.kind))
            .collect();
        self.emit
            .strips(&self.rec, paths::RAYS, t, strips, Some(&colors))
    }

    /// Row labels of the correlation image, left of it: the pose rows, then each landmark's first row (thinned to
    /// about 24 labels), logged again only when the state grows.
    fn log_correlation_labels(&mut self, n: usize, frame: &StepFrame) -> Result<(), RecorderError> {
        if self.correlation_labels == n {
            return Ok(());
        }
        self.correlation_labels = n;
        let (positions, labels) = style::correlation_labels(n, frame.landmarks);
        self.rec.log(
            paths::CORRELATION_LABELS,
            &Points2D::new(positions)
                .with_labels(labels)
                .with_radii([Radius::new_ui_points(0.5)])
                .with_colors([style::LABEL])
                .with_show_labels(true),
        )?;
        Ok(())
    }

    fn log_plots(
        &mut self,
        t: StepTime,
        frame: &StepFrame,
        extra: &StepConsistency,
    ) -> Result<(), RecorderError> {
        let (nees_lo, nees_hi) = split(frame.pose_nees_bounds);
        let (pos_lo, pos_hi) = split(extra.position_nees_bounds);
        let (map_lo, map_hi) = split(extra.map_nees_bounds);
        let (nis_lo, nis_hi) = split(frame.nis_bounds);
        let series = [
            (paths::POSITION_ERROR, frame.position_error),
            (paths::HEADING_ERROR, frame.heading_error),
            (paths::POSE_NEES, frame.pose_nees),
            (paths::POSE_NEES_BOUND_LO, nees_lo),
            (paths::POSE_NEES_BOUND_HI, nees_hi),
            (paths::POSITION_NEES, extra.position_nees),
            (paths::POSITION_NEES_BOUND_LO, pos_lo),
            (paths::POSITION_NEES_BOUND_HI, pos_hi),
            (paths::MAP_NEES, extra.map_nees),
            (paths::MAP_NEES_BOUND_LO, map_lo),
            (paths::MAP_NEES_BOUND_HI, map_hi),
            (paths::NIS, frame.nis),
            (paths::NIS_BOUND_LO, nis_lo),
            (paths::NIS_BOUND_HI, nis_hi),
        ];
        for (path, value) in series {
            if let Some(value) = value.filter(|v| v.is_finite()) {
                if !self.styled.contains(path) {
                    self.styled.insert(path.to_owned());
                    let (name, color, width) = style::series_style(path);
                    log_series_style(&self.rec, path, name, color, width, true)?;
                    self.contents.series.insert(path);
                }
                self.emit.scalar(&self.rec, path, t, value)?;
            }
        }
        Ok(())
    }
}

/// Which trajectory.
#[derive(Clone, Copy)]
enum Path {
    True,
    Estimated,
}

/// Logs the style `make` builds as static data of `path` the first time `path` is used (built only then:
/// serialising a style costs about a microsecond, and this is asked for every entity at every step).
fn style_once(
    rec: &RecordingStream,
    styled: &mut HashSet<String>,
    path: &str,
    make: impl FnOnce() -> Vec<SerializedComponentBatch>,
) -> Result<(), RecorderError> {
    if !styled.contains(path) {
        rec.log_static(path, &make())?;
        styled.insert(path.to_owned());
    }
    Ok(())
}

/// A series' static line style.
pub fn log_series_style(
    rec: &RecordingStream,
    path: &str,
    name: &str,
    color: Rgba,
    width: f32,
    visible: bool,
) -> Result<(), RecorderError> {
    rec.log_static(
        path,
        &SeriesLines::new()
            .with_colors([color])
            .with_widths([width])
            .with_names([name])
            .with_visible_series([visible]),
    )?;
    Ok(())
}

/// A frame checked by [`checked_time`], with everything it borrows copied, for the worker.
pub struct OwnedStep {
    t: StepTime,
    step: u64,
    time: Real,
    true_pose: Option<[Real; 3]>,
    est_pose: [Real; 3],
    est_pose_cov: [[Real; 3]; 3],
    landmarks: Vec<LandmarkEstimate>,
    rays: Vec<Ray>,
    position_error: Option<Real>,
    heading_error: Option<Real>,
    pose_nees: Option<Real>,
    pose_nees_bounds: Option<(Real, Real)>,
    nis: Option<Real>,
    nis_bounds: Option<(Real, Real)>,
    covariance: Option<nalgebra::DMatrix<Real>>,
    events: Vec<Event>,
    extra: StepConsistency,
}

impl OwnedStep {
    fn new(t: StepTime, frame: &StepFrame, extra: &StepConsistency) -> Self {
        Self {
            t,
            step: frame.step,
            time: frame.time,
            true_pose: frame.true_pose,
            est_pose: frame.est_pose,
            est_pose_cov: frame.est_pose_cov,
            landmarks: frame.landmarks.to_vec(),
            rays: frame.rays.to_vec(),
            position_error: frame.position_error,
            heading_error: frame.heading_error,
            pose_nees: frame.pose_nees,
            pose_nees_bounds: frame.pose_nees_bounds,
            nis: frame.nis,
            nis_bounds: frame.nis_bounds,
            covariance: frame.covariance.cloned(),
            events: frame.events.to_vec(),
            extra: *extra,
        }
    }

    /// About the bytes this frame holds.
    fn bytes(&self) -> usize {
        std::mem::size_of::<Self>()
            + std::mem::size_of_val(self.landmarks.as_slice())
            + std::mem::size_of_val(self.rays.as_slice())
            + self
                .covariance
                .as_ref()
                .map_or(0, |c| std::mem::size_of_val(c.as_slice()))
            + self.events.iter().map(|e| e.text.len()).sum::<usize>()
    }

    fn frame(&self) -> StepFrame<'_> {
        StepFrame {
            step: self.step,
            time: self.time,
            true_pose: self.true_pose,
            est_pose: self.est_pose,
            est_pose_cov: self.est_pose_cov,
            landmarks: &self.landmarks,
            rays: &self.rays,
            position_error: self.position_error,
            heading_error: self.heading_error,
            pose_nees: self.pose_nees,
            pose_nees_bounds: self.pose_nees_bounds,
            nis: self.nis,
            nis_bounds: self.nis_bounds,
            covariance: self.covariance.as_ref(),
            events: &self.events,
        }
    }
}

/// What the worker is sent.
pub enum Job {
    Steps(Vec<OwnedStep>),
    RobotRadius(Real),
    /// Send back what the steps logged (all frames sent before are logged by then).
    Contents(SyncSender<Contents>),
}

/// Where a run's steps are logged: on the caller's thread (a live viewer) or on a worker (a file).
pub enum Steps {
    Inline(Box<StepLogger>),
    Worker {
        /// Frames not yet handed over.
        batch: Vec<OwnedStep>,
        /// About the bytes `batch` holds.
        batch_bytes: usize,
        /// `None` once the worker was stopped.
        jobs: Option<SyncSender<Job>>,
        handle: Option<JoinHandle<Result<(), RecorderError>>>,
    },
}

impl Steps {
    /// Inline for a live stream; a worker thread for buffered columns.
    pub fn new(logger: StepLogger) -> Result<Self, RecorderError> {
        if logger.is_stream() {
            return Ok(Self::Inline(Box::new(logger)));
        }
        let (jobs, queue) = std::sync::mpsc::sync_channel(QUEUED_BATCHES);
        let handle = std::thread::Builder::new()
            .name("ekfslam_recorder".into())
            .spawn(move || work(logger, queue))
            .map_err(|source| RecorderError::Worker(source.to_string()))?;
        Ok(Self::Worker {
            batch: Vec::with_capacity(BATCH_FRAMES),
            batch_bytes: 0,
            jobs: Some(jobs),
            handle: Some(handle),
        })
    }

    pub fn set_robot_radius(&mut self, radius: Real) -> Result<(), RecorderError> {
        match self {
            Self::Inline(logger) => {
                logger.robot_radius = radius;
                Ok(())
            }
            Self::Worker { .. } => {
                self.hand_over()?;
                self.send(Job::RobotRadius(radius))
            }
        }
    }

    pub fn log(&mut self, frame: &StepFrame, extra: &StepConsistency) -> Result<(), RecorderError> {
        let t = checked_time(frame)?;
        match self {
            Self::Inline(logger) => logger.log(t, frame, extra),
            Self::Worker {
                batch, batch_bytes, ..
            } => {
                let step = OwnedStep::new(t, frame, extra);
                *batch_bytes += step.bytes();
                batch.push(step);
                if *batch_bytes >= BATCH_BYTES {
                    self.hand_over()?;
                    return self.wait_for_worker();
                }
                if batch.len() < BATCH_FRAMES {
                    return Ok(());
                }
                self.hand_over()
            }
        }
    }

    /// Sends the frames not yet handed over.
    fn hand_over(&mut self) -> Result<(), RecorderError> {
        let Self::Worker {
            batch, batch_bytes, ..
        } = self
        else {
            return Ok(());
        };
        if batch.is_empty() {
            return Ok(());
        }
        *batch_bytes = 0;
        let frames = std::mem::replace(batch, Vec::with_capacity(BATCH_FRAMES));
        self.send(Job::Steps(frames))
    }

    /// Waits until the worker has logged every frame handed over.
    fn wait_for_worker(&mut self) -> Result<(), RecorderError> {
        let (reply, answer) = std::sync::mpsc::sync_channel(1);
        self.send(Job::Contents(reply))?;
        match answer.recv() {
            Ok(_) => Ok(()),
            // The worker stopped on an error before it got there: that error is the answer.
            Err(_) => self.stop(),
        }
    }

    fn send(&mut self, job: Job) -> Result<(), RecorderError> {
        let Self::Worker { jobs, .. } = self else {
            return Ok(());
        };
        let sent = match jobs {
            Some(jobs) => jobs.send(job).is_ok(),
            None => false,
        };
        if sent {
            return Ok(());
        }
        // The worker stopped on an error: that error is the answer (and later calls get a plain one).
        match self.stop() {
            Err(err) => Err(err),
            Ok(()) => Err(RecorderError::Worker(
                "the recording stopped after an earlier error".into(),
            )),
        }
    }

    /// What the steps logged, for the layout, once every frame given so far is logged. The worker then
    /// still sends its last columns: the caller can send the layout meanwhile, then [`finish`](Self::finish).
    pub fn contents(&mut self) -> Result<Contents, RecorderError> {
        match self {
            Self::Inline(logger) => Ok(logger.contents.clone()),
            Self::Worker { .. } => {
                self.hand_over()?;
                let (reply, answer) = std::sync::mpsc::sync_channel(1);
                self.send(Job::Contents(reply))?;
                match answer.recv() {
                    Ok(contents) => Ok(contents),
                    // The worker stopped on an error before it got there: that error is the answer.
                    Err(_) => self.stop().map(|()| Contents::default()),
                }
            }
        }
    }

    /// Sends what is buffered; stops the worker.
    pub fn finish(&mut self) -> Result<(), RecorderError> {
        match self {
            Self::Inline(logger) => logger.flush(),
            Self::Worker { .. } => {
                self.hand_over()?;
                self.stop()
            }
        }
    }

    /// Closes the worker's queue and waits for it to send what it holds.
    pub fn stop(&mut self) -> Result<(), RecorderError> {
        let Self::Worker { jobs, handle, .. } = self else {
            return Ok(());
        };
        drop(jobs.take());
        match handle.take() {
            Some(handle) => handle
                .join()
                .map_err(|_| RecorderError::Worker("the recording thread panicked".into()))?,
            None => Ok(()),
        }
    }
}

impl Drop for Steps {
    fn drop(&mut self) {
        // A recorder dropped without `finish` (a failed run): the worker must be done before its file goes.
        let _ = self.stop();
    }
}

fn work(mut logger: StepLogger, queue: Receiver<Job>) -> Result<(), RecorderError> {
    for job in queue {
        match job {
            Job::Steps(steps) => {
                for step in steps {
                    logger.log(step.t, &step.frame(), &step.extra)?;
                }
            }
            Job::RobotRadius(radius) => logger.robot_radius = radius,
            Job::Contents(reply) => {
                // Nobody waiting is no error: the layout is then simply not sent.
                let _ = reply.send(logger.contents.clone());
            }
        }
    }
    logger.flush()
}

/// The frame's place on both timelines, and its covariance's shape, checked: the errors a caller can cause.
fn checked_time(frame: &StepFrame) -> Result<StepTime, RecorderError> {
    let step = i64::try_from(frame.step).map_err(|_| RecorderError::StepOutOfRange(frame.step))?;
    let sim_time = std::time::Duration::try_from_secs_f64(frame.time)
        .map_err(|_| RecorderError::InvalidTime(frame.time))?;
    if let Some(cov) = frame.covariance
        && !cov.is_square()
    {
        return Err(RecorderError::NonSquareCovariance {
            rows: cov.nrows(),
            cols: cov.ncols(),
        });
    }
    Ok(StepTime { step, sim_time })
}

fn batches(parts: &[&dyn AsComponents]) -> Vec<SerializedComponentBatch> {
    parts
        .iter()
        .flat_map(|part| part.as_serialized_batches())
        .collect()
}

/// Where an ellipse's `Transform3D` puts and turns it, and its half sizes.
fn placement(ellipse: Ellipse) -> Placement {
    let [cx, cy] = point(ellipse.center);
    Placement {
        translation: [cx, cy, 0.0],
        angle: ellipse.angle as f32,
        half_size: point(ellipse.semi_axes),
    }
}

fn point(p: [Real; 2]) -> [f32; 2] {
    [p[0] as f32, p[1] as f32]
}

fn split(bounds: Option<(Real, Real)>) -> (Option<Real>, Option<Real>) {
    bounds.map_or((None, None), |(lo, hi)| (Some(lo), Some(hi)))
}
