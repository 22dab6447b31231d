//! The recorder: plain data in, Rerun entities out (layout in [`crate::paths`]).

use std::collections::{BTreeMap, HashSet};
use std::ffi::OsStr;
use std::path::PathBuf;

use rerun::blueprint::BlueprintActivation;
use rerun::components::{Radius, TextLogLevel};
use rerun::datatypes::{Angle, RotationAxisAngle};
use rerun::{
    Arrows2D, AsComponents, Clear, Ellipses2D, Image, LineStrips2D, Points2D, RecordingStream,
    RecordingStreamBuilder, Scalars, SeriesLines, TextLog, TimeColumn, Transform3D,
};

use crate::geometry::{self, ELLIPSE_SCALE_95, Ellipse};
use crate::sink::{self, Sink};
use crate::style::{self, Rgba};
use crate::trajectory::Trajectory;
use crate::{EventLevel, McSeries, Real, RecorderError, StepFrame, WorldView, paths};

/// Segments of a drawn covariance ellipse or circle.
const OUTLINE_SEGMENTS: usize = 48;
/// Robot radius until a world says otherwise (e.g. recorded data without a world).
const DEFAULT_ROBOT_RADIUS: Real = 0.1;
/// Heading arrow length, in robot radii.
const HEADING_LENGTH: Real = 2.5;
/// Draw orders (higher on top): paths below rays below uncertainty below robots.
const ORDER_TRAJECTORY: f32 = 15.0;
const ORDER_RAYS: f32 = 18.0;
const ORDER_COVARIANCE: f32 = 22.0;
const ORDER_ROBOT: f32 = 40.0;
/// A landmark ellipse is re-logged when it moved or changed by more than this share of its semi-major axis.
const REDRAW_TOLERANCE: Real = 0.01;

/// A `Save` recording being written under its temporary name.
#[derive(Debug)]
struct PendingFile {
    partial: PathBuf,
    path: PathBuf,
}

/// Logs one run (or a Monte-Carlo study) to a Rerun sink.
///
/// A `Save` recording is written to `NAME.partial` beside the target and renamed on [`Recorder::finish`]; a
/// recorder dropped without `finish` (a failed run) deletes it, so a `.rrd` on disk is always complete.
pub struct Recorder {
    rec: RecordingStream,
    pending: Option<PendingFile>,
    robot_radius: Real,
    true_trajectory: Trajectory,
    est_trajectory: Trajectory,
    /// The ellipse last logged per landmark id (to skip unchanged ones and clear those that leave the map).
    landmark_ellipses: BTreeMap<u64, Ellipse>,
    /// Time-series entities whose static line style has been logged.
    styled: HashSet<String>,
    world_logged: bool,
    mc_names: Vec<String>,
    /// Whether the true robot is on screen (cleared when the truth stops).
    true_robot_shown: bool,
}

impl Recorder {
    /// Opens a recording on `sink`.
    ///
    /// `Save` writes to a temporary name beside the path and renames it on [`finish`](Self::finish) (a failed
    /// or dropped run leaves no file). `Spawn` checks PATH for a `rerun` executable before anything is started
    /// and returns [`RecorderError::ViewerNotFound`] when there is none.
    pub fn open(app_id: &str, recording_id: &str, sink: &Sink) -> Result<Self, RecorderError> {
        let path_var = std::env::var_os("PATH").unwrap_or_default();
        Self::open_with_search_path(app_id, recording_id, sink, &path_var)
    }

    /// [`open`](Self::open), looking for the viewer in `path_var` instead of the process's PATH.
    fn open_with_search_path(
        app_id: &str,
        recording_id: &str,
        sink: &Sink,
        path_var: &OsStr,
    ) -> Result<Self, RecorderError> {
        let builder =
            RecordingStreamBuilder::new(application_id(app_id)?).recording_id(recording_id);
        let (rec, pending) = match sink {
            Sink::Spawn => {
                if sink::find_viewer(path_var).is_none() {
                    return Err(RecorderError::ViewerNotFound);
                }
                (builder.spawn()?, None)
            }
            Sink::Connect(None) => (builder.connect_grpc()?, None),
            Sink::Connect(Some(url)) => (builder.connect_grpc_opts(url.as_str())?, None),
            Sink::Save(path) => {
                let partial = sink::partial_path(path)?;
                let rec = builder.save(&partial)?;
                (
                    rec,
                    Some(PendingFile {
                        partial,
                        path: path.clone(),
                    }),
                )
            }
        };
        Self::with_stream(rec, pending)
    }

    /// An in-memory recording, for tests: read the messages back from the storage.
    pub fn memory(app_id: &str) -> Result<(Self, rerun::sink::MemorySinkStorage), RecorderError> {
        let (rec, storage) = RecordingStreamBuilder::new(application_id(app_id)?).memory()?;
        Ok((Self::with_stream(rec, None)?, storage))
    }

    fn with_stream(
        rec: RecordingStream,
        pending: Option<PendingFile>,
    ) -> Result<Self, RecorderError> {
        // Only our own timelines: wall-clock log times would make two runs with the same seed differ.
        rec.set_log_time_enabled(false);
        rec.set_log_tick_enabled(false);
        // The 2D view is y-down; flipping y on the parent of everything spatial makes +y point up. Labels are
        // drawn in screen space, so they stay readable.
        let recorder = Self {
            rec,
            pending,
            robot_radius: DEFAULT_ROBOT_RADIUS,
            true_trajectory: Trajectory::new(paths::TRAJECTORY_TRUE),
            est_trajectory: Trajectory::new(paths::TRAJECTORY_EST),
            landmark_ellipses: BTreeMap::new(),
            styled: HashSet::new(),
            world_logged: false,
            mc_names: Vec::new(),
            true_robot_shown: false,
        };
        // Logged once the recorder exists, so that a failure here drops it and deletes its partial file.
        recorder
            .rec
            .log_static(paths::WORLD, &Transform3D::from_scale([1.0, -1.0, 1.0]))?;
        Ok(recorder)
    }

    /// Logs the arena, obstacles and true landmarks as static data, and sends the single-run layout.
    pub fn log_world(&mut self, world: &WorldView) -> Result<(), RecorderError> {
        if world.robot_radius.is_finite() && world.robot_radius > 0.0 {
            self.robot_radius = world.robot_radius;
        }
        let line = Radius::new_ui_points(1.5);
        self.rec.log_static(
            paths::WALLS,
            &LineStrips2D::new([to_f32(&geometry::rectangle(
                world.arena_min,
                world.arena_max,
            ))])
            .with_colors([style::WALLS])
            .with_radii([line]),
        )?;
        let outlines = world
            .obstacles
            .iter()
            .map(|shape| to_f32(&geometry::shape_outline(shape, OUTLINE_SEGMENTS)));
        self.rec.log_static(
            paths::OBSTACLES,
            &LineStrips2D::new(outlines)
                .with_colors([style::OBSTACLES])
                .with_radii([line]),
        )?;
        self.rec.log_static(
            paths::LANDMARKS_TRUE,
            &Points2D::new(world.true_landmarks.iter().map(|(_, p)| point(*p)))
                .with_labels(world.true_landmarks.iter().map(|(id, _)| id.to_string()))
                .with_colors([style::TRUTH])
                .with_radii([Radius::new_ui_points(4.0)])
                .with_show_labels(true),
        )?;
        self.world_logged = true;
        self.send_blueprint()
    }

    /// Logs one time step on the `step` and `sim_time` timelines.
    pub fn log_step(&mut self, frame: &StepFrame) -> Result<(), RecorderError> {
        let step =
            i64::try_from(frame.step).map_err(|_| RecorderError::StepOutOfRange(frame.step))?;
        if !frame.time.is_finite() {
            return Err(RecorderError::NonFiniteTime(frame.time));
        }
        self.rec.set_time_sequence(paths::STEP, step);
        self.rec.set_duration_secs(paths::SIM_TIME, frame.time);
        // Checked before anything of the step is logged, so that a bad matrix leaves no half-logged step.
        let correlation = frame.covariance.map(style::correlation_image).transpose()?;

        if let Some(pose) = frame.true_pose {
            self.log_robot(paths::ROBOT_TRUE, pose, style::TRUTH)?;
            let (path, points) = self.true_trajectory.push([pose[0], pose[1]]);
            self.rec
                .log(path, &trajectory_strip(points, style::TRUE_TRAJECTORY))?;
            self.true_robot_shown = true;
        } else if self.true_robot_shown {
            // The truth ended (a log's ground truth is shorter than its odometry): no stale true robot.
            self.rec.log(paths::ROBOT_TRUE, &rerun::Clear::flat())?;
            self.true_robot_shown = false;
        }
        self.log_robot(paths::ROBOT_EST, frame.est_pose, style::ESTIMATE)?;
        let (path, points) = self
            .est_trajectory
            .push([frame.est_pose[0], frame.est_pose[1]]);
        self.rec
            .log(path, &trajectory_strip(points, style::ESTIMATE))?;
        self.log_pose_ellipse(frame)?;
        self.log_landmarks(frame)?;
        self.log_rays(frame)?;
        self.log_plots(frame)?;
        if let Some((rgb, size)) = correlation.filter(|(_, size)| size[0] > 0) {
            self.rec
                .log(paths::CORRELATION, &Image::from_rgb24(rgb, size))?;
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
        Ok(())
    }

    /// Logs a Monte-Carlo average (bold) with its bounds (thin, grey) under `plots/mc/<name>/{mean,lo,hi}`.
    pub fn log_mc_series(&mut self, series: &McSeries) -> Result<(), RecorderError> {
        check_series_name(series.name)?;
        let parts = [
            (
                "mean",
                "mean over runs",
                series.mean,
                style::PLOT_MC_MEAN,
                style::WIDTH_MEAN,
            ),
            (
                "lo",
                "lower bound",
                series.lo,
                style::PLOT_BOUND,
                style::WIDTH_BOUND,
            ),
            (
                "hi",
                "upper bound",
                series.hi,
                style::PLOT_BOUND,
                style::WIDTH_BOUND,
            ),
        ];
        for (field, _, values, _, _) in parts {
            check_lengths(series.name, field, series.steps, values)?;
        }
        for (field, label, values, color, width) in parts {
            let path = paths::mc_series(series.name, field);
            self.style_series(&path, label, color, width)?;
            self.send_scalar_column(path, series.steps, values)?;
        }
        self.note_mc_name(series.name)
    }

    /// Logs one run's values of a Monte-Carlo series, faint, under `plots/mc/<series_name>/runs/<run_index>`.
    pub fn log_mc_run(
        &mut self,
        series_name: &str,
        run_index: usize,
        steps: &[u64],
        values: &[Option<Real>],
    ) -> Result<(), RecorderError> {
        check_series_name(series_name)?;
        check_lengths(series_name, "values", steps, values)?;
        let path = paths::mc_run(series_name, run_index);
        self.style_series(
            &path,
            &format!("run {run_index}"),
            style::PLOT_MC_RUN,
            style::WIDTH_RUN,
        )?;
        self.send_scalar_column(path, steps, values)?;
        self.note_mc_name(series_name)
    }

    /// Flushes everything; for `Save`, completes the file and renames it to its final path, which it returns.
    pub fn finish(mut self) -> Result<Option<PathBuf>, RecorderError> {
        self.rec.flush_blocking()?;
        let Some(file) = self.pending.take() else {
            return Ok(None);
        };
        // Drops the file sink, which writes the footer and closes the file.
        self.rec.finalize_deferred_sinks();
        // The sink reports a failed footer write only to its log: an empty file is refused, and the data is
        // made durable before the rename publishes it.
        let synced = std::fs::File::open(&file.partial).and_then(|f| {
            f.sync_all()?;
            match f.metadata()?.len() {
                0 => Err(std::io::Error::other("the recording is empty")),
                _ => Ok(()),
            }
        });
        if let Err(source) = synced {
            let _ = std::fs::remove_file(&file.partial);
            return Err(RecorderError::Io {
                action: "complete the recording",
                path: file.partial,
                source,
            });
        }
        if let Err(source) = std::fs::rename(&file.partial, &file.path) {
            // Best effort: the partial file is useless now; the rename error is what matters.
            let _ = std::fs::remove_file(&file.partial);
            return Err(RecorderError::Io {
                action: "rename the finished recording to",
                path: file.path,
                source,
            });
        }
        Ok(Some(file.path))
    }

    fn log_robot(&self, path: &str, pose: [Real; 3], color: Rgba) -> Result<(), RecorderError> {
        let r = self.robot_radius;
        let outline = Ellipses2D::from_centers_and_half_sizes(
            [point([pose[0], pose[1]])],
            [[r as f32, r as f32]],
        )
        .with_colors([color])
        .with_line_radii([Radius::new_ui_points(1.0)]);
        let arrow = Arrows2D::from_vectors([point(geometry::heading(pose, HEADING_LENGTH * r))])
            .with_origins([point([pose[0], pose[1]])])
            .with_colors([color])
            .with_radii([Radius::new_ui_points(1.5)])
            .with_draw_order(ORDER_ROBOT);
        self.rec
            .log(path, &[&outline as &dyn AsComponents, &arrow])?;
        Ok(())
    }

    fn log_pose_ellipse(&self, frame: &StepFrame) -> Result<(), RecorderError> {
        let [x, y, _] = frame.est_pose;
        let c = frame.est_pose_cov;
        let strips: Vec<Vec<[f32; 2]>> = geometry::covariance_ellipse(
            [x, y],
            [[c[0][0], c[0][1]], [c[1][0], c[1][1]]],
            ELLIPSE_SCALE_95,
        )
        .map(|e| to_f32(&e.outline(OUTLINE_SEGMENTS)))
        .into_iter()
        .collect();
        // An invalid covariance logs an empty batch, so the previous ellipse does not linger.
        self.rec.log(
            paths::ROBOT_EST_COV,
            &LineStrips2D::new(strips)
                .with_colors([style::ESTIMATE_COV])
                .with_radii([Radius::new_ui_points(1.0)])
                .with_draw_order(ORDER_COVARIANCE),
        )?;
        Ok(())
    }

    /// Landmark means as labelled points, every step; their 95 % ellipses as one `Ellipses2D` per landmark,
    /// placed and rotated by a `Transform3D` (about 40 bytes instead of a polyline's 400), with the style logged
    /// once as static data and the shape re-logged only when it moved by more than [`REDRAW_TOLERANCE`] of its
    /// size: converged landmarks then cost nothing, which matters for thousands of steps with a hundred of them.
    fn log_landmarks(&mut self, frame: &StepFrame) -> Result<(), RecorderError> {
        self.rec.log(
            paths::LANDMARKS_EST,
            &Points2D::new(frame.landmarks.iter().map(|l| point(l.mean)))
                .with_labels(frame.landmarks.iter().map(|l| l.id.to_string()))
                .with_colors([style::ESTIMATE])
                .with_radii([Radius::new_ui_points(3.0)])
                .with_show_labels(true),
        )?;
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
            if self.styled.insert(path.clone()) {
                self.rec.log_static(
                    path.as_str(),
                    &Ellipses2D::update_fields()
                        .with_colors([style::ESTIMATE_COV])
                        .with_line_radii([Radius::new_ui_points(1.0)])
                        .with_draw_order(ORDER_COVARIANCE),
                )?;
            }
            let [cx, cy] = point(ellipse.center);
            let rotation =
                RotationAxisAngle::new([0.0, 0.0, 1.0], Angle::from_radians(ellipse.angle as f32));
            self.rec.log(
                path,
                &[
                    &Transform3D::update_fields()
                        .with_translation([cx, cy, 0.0])
                        .with_rotation_axis_angle(rotation)
                        as &dyn AsComponents,
                    &Ellipses2D::update_fields().with_half_sizes([point(ellipse.semi_axes)]),
                ],
            )?;
            drawn.insert(landmark.id, ellipse);
        }
        // What is left was drawn before but is not in this frame (or has no valid covariance now).
        for gone in self.landmark_ellipses.keys() {
            self.rec.log(paths::landmark_cov(*gone), &Clear::flat())?;
        }
        self.landmark_ellipses = drawn;
        Ok(())
    }

    fn log_rays(&self, frame: &StepFrame) -> Result<(), RecorderError> {
        self.rec.log(
            paths::RAYS,
            &LineStrips2D::new(
                frame
                    .rays
                    .iter()
                    .map(|ray| [point(ray.from), point(ray.to)]),
            )
            .with_colors(frame.rays.iter().map(|ray| style::ray_color(ray.kind)))
            .with_radii([Radius::new_ui_points(0.75)])
            .with_draw_order(ORDER_RAYS),
        )?;
        Ok(())
    }

    fn log_plots(&mut self, frame: &StepFrame) -> Result<(), RecorderError> {
        let (nees_lo, nees_hi) = split(frame.pose_nees_bounds);
        let (nis_lo, nis_hi) = split(frame.nis_bounds);
        let series = [
            (
                paths::POSITION_ERROR,
                "position error (m)",
                style::PLOT_POSITION_ERROR,
                style::WIDTH_SERIES,
                frame.position_error,
            ),
            (
                paths::HEADING_ERROR,
                "heading error (rad)",
                style::PLOT_HEADING_ERROR,
                style::WIDTH_SERIES,
                frame.heading_error,
            ),
            (
                paths::POSE_NEES,
                "pose NEES",
                style::PLOT_NEES,
                style::WIDTH_SERIES,
                frame.pose_nees,
            ),
            (
                paths::POSE_NEES_BOUND_LO,
                "lower bound",
                style::PLOT_BOUND,
                style::WIDTH_BOUND,
                nees_lo,
            ),
            (
                paths::POSE_NEES_BOUND_HI,
                "upper bound",
                style::PLOT_BOUND,
                style::WIDTH_BOUND,
                nees_hi,
            ),
            (
                paths::NIS,
                "stacked NIS",
                style::PLOT_NIS,
                style::WIDTH_SERIES,
                frame.nis,
            ),
            (
                paths::NIS_BOUND_LO,
                "lower bound",
                style::PLOT_BOUND,
                style::WIDTH_BOUND,
                nis_lo,
            ),
            (
                paths::NIS_BOUND_HI,
                "upper bound",
                style::PLOT_BOUND,
                style::WIDTH_BOUND,
                nis_hi,
            ),
        ];
        for (path, name, color, width, value) in series {
            if let Some(value) = value.filter(|v| v.is_finite()) {
                self.style_series(path, name, color, width)?;
                self.rec.log(path, &Scalars::single(value))?;
            }
        }
        Ok(())
    }

    /// Logs a series' static line style the first time the series is used.
    fn style_series(
        &mut self,
        path: &str,
        name: &str,
        color: Rgba,
        width: f32,
    ) -> Result<(), RecorderError> {
        if self.styled.insert(path.to_owned()) {
            self.rec.log_static(
                path,
                &SeriesLines::new()
                    .with_colors([color])
                    .with_widths([width])
                    .with_names([name]),
            )?;
        }
        Ok(())
    }

    /// Sends a whole series as one column on the `step` timeline (steps with `None` or non-finite are skipped).
    fn send_scalar_column(
        &self,
        path: String,
        steps: &[u64],
        values: &[Option<Real>],
    ) -> Result<(), RecorderError> {
        let mut times = Vec::with_capacity(steps.len());
        let mut scalars = Vec::with_capacity(steps.len());
        for (&step, value) in steps.iter().zip(values) {
            if let Some(value) = value.filter(|v| v.is_finite()) {
                times.push(i64::try_from(step).map_err(|_| RecorderError::StepOutOfRange(step))?);
                scalars.push(value);
            }
        }
        if times.is_empty() {
            return Ok(());
        }
        self.rec.send_columns(
            path,
            [TimeColumn::new_sequence(paths::STEP, times)],
            Scalars::new(scalars).columns_of_unit_batches()?,
        )?;
        Ok(())
    }

    /// Remembers a Monte-Carlo series name; a new one extends the layout by a view.
    fn note_mc_name(&mut self, name: &str) -> Result<(), RecorderError> {
        if self.mc_names.iter().any(|n| n == name) {
            return Ok(());
        }
        self.mc_names.push(name.to_owned());
        self.send_blueprint()
    }

    fn send_blueprint(&self) -> Result<(), RecorderError> {
        if let Some(blueprint) = crate::blueprint::layout(self.world_logged, &self.mc_names) {
            blueprint.send(
                &self.rec,
                BlueprintActivation {
                    make_active: true,
                    make_default: true,
                },
            )?;
        }
        Ok(())
    }
}

impl Drop for Recorder {
    /// A recording that was not finished is incomplete: close its file and delete it.
    fn drop(&mut self) {
        if let Some(file) = self.pending.take() {
            self.rec.disconnect();
            // Nothing to report to from a destructor; a leftover `.partial` file is harmless and named as such.
            let _ = std::fs::remove_file(&file.partial);
        }
    }
}

fn application_id(app_id: &str) -> Result<rerun::ApplicationId, RecorderError> {
    rerun::ApplicationId::try_new(app_id)
        .map_err(|_| RecorderError::InvalidApplicationId(app_id.to_owned()))
}

fn point(p: [Real; 2]) -> [f32; 2] {
    [p[0] as f32, p[1] as f32]
}

fn to_f32(points: &[[Real; 2]]) -> Vec<[f32; 2]> {
    points.iter().map(|&p| point(p)).collect()
}

fn trajectory_strip(points: &[[f32; 2]], color: Rgba) -> LineStrips2D {
    LineStrips2D::new([points.to_vec()])
        .with_colors([color])
        .with_radii([Radius::new_ui_points(1.0)])
        .with_draw_order(ORDER_TRAJECTORY)
}

fn split(bounds: Option<(Real, Real)>) -> (Option<Real>, Option<Real>) {
    bounds.map_or((None, None), |(lo, hi)| (Some(lo), Some(hi)))
}

fn check_series_name(name: &str) -> Result<(), RecorderError> {
    let valid = !name.is_empty()
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
    if valid {
        Ok(())
    } else {
        Err(RecorderError::InvalidSeriesName(name.to_owned()))
    }
}

fn check_lengths(
    series: &str,
    field: &'static str,
    steps: &[u64],
    values: &[Option<Real>],
) -> Result<(), RecorderError> {
    if steps.len() == values.len() {
        Ok(())
    } else {
        Err(RecorderError::LengthMismatch {
            series: series.to_owned(),
            field,
            steps: steps.len(),
            values: values.len(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spawn_without_a_viewer_on_the_path_says_how_to_get_one() {
        let empty = tempfile::tempdir().expect("tempdir");
        let path_var = std::env::join_paths([empty.path()]).expect("join paths");
        let result =
            Recorder::open_with_search_path("ekfslam_test", "spawn", &Sink::Spawn, &path_var);
        let Err(err) = result else {
            panic!("spawn must fail without a viewer");
        };
        assert!(matches!(err, RecorderError::ViewerNotFound));
        let message = err.to_string();
        assert!(
            message.contains("pip install rerun-sdk==0.36.3"),
            "{message}"
        );
        assert!(message.contains("--save FILE.rrd"), "{message}");
    }

    #[test]
    fn series_names_are_single_path_parts() {
        assert!(check_series_name("map_nees_per_dof").is_ok());
        assert!(check_series_name("nis-per-dof2").is_ok());
        for bad in ["", "a/b", "a b", "..", "é"] {
            assert!(
                matches!(
                    check_series_name(bad),
                    Err(RecorderError::InvalidSeriesName(_))
                ),
                "{bad:?}"
            );
        }
    }
}
