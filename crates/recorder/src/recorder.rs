//! The recorder: plain data in, Rerun entities out (layout in [`crate::paths`]).

use std::collections::HashSet;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};

use rerun::blueprint::BlueprintActivation;
use rerun::components::{MarkerShape, Radius};
use rerun::{
    LineStrips2D, Points2D, RecordingStream, RecordingStreamBuilder, Scalars, SeriesPoints,
    TimeColumn, Transform3D,
};

use crate::blueprint::Contents;
use crate::emit::{Columns, Emitter};
use crate::geometry;
use crate::rrd_file::RrdFile;
use crate::sink::{self, Sink};
use crate::steps::{self, StepLogger, Steps};
use crate::style::{self, Rgba};
use crate::{
    Boundary, CompareMap, CompareSeries, McSeries, Real, RecorderError, StepConsistency, StepFrame,
    WorldView, paths,
};

/// Segments of a drawn obstacle circle.
const OUTLINE_SEGMENTS: usize = 48;
/// Draw order of the grid: below everything else.
const ORDER_GRID: f32 = 5.0;

/// A `Save` recording being written under its temporary name.
struct PendingFile {
    rrd: RrdFile,
    partial: PathBuf,
    path: PathBuf,
}

/// Logs one run (or a Monte-Carlo study) to a Rerun sink.
///
/// A `Save` recording is written to `NAME.PID.partial` beside the target (unique per process) and renamed on [`Recorder::finish`]; a
/// recorder dropped without `finish` (a failed run) deletes it, so a `.rrd` on disk is always complete.
/// For a file, per-step data is buffered and sent in columns (see `emit.rs`); a live viewer gets each step as
/// it is logged.
pub struct Recorder {
    rec: RecordingStream,
    pending: Option<PendingFile>,
    /// Whether steps go straight to a live viewer (the layout is then sent at once).
    live: bool,
    /// Where the steps are logged (inline or on the recorder's thread), with their state.
    steps: Steps,
    /// Entities whose static style has been logged (Monte-Carlo and comparison series; the steps keep their own).
    styled: HashSet<String>,
    /// What has been logged, for the layout (the steps' part is added on `finish`).
    contents: Contents,
}

impl Recorder {
    /// Opens a recording on `sink`, named `recording_id` in the viewer until [`set_recording_name`] says more.
    ///
    /// `Save` writes to a temporary name beside the path and renames it on [`finish`](Self::finish) (a failed
    /// or dropped run leaves no file). `Spawn` checks PATH for a `rerun` executable before anything is started
    /// and returns [`RecorderError::ViewerNotFound`] when there is none.
    ///
    /// [`set_recording_name`]: Self::set_recording_name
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
        let builder = RecordingStreamBuilder::new(application_id(app_id)?)
            .recording_id(recording_id)
            .recording_name(recording_id);
        let (rec, pending) = match sink {
            Sink::Spawn => {
                if sink::find_viewer(path_var).is_none() {
                    return Err(RecorderError::ViewerNotFound);
                }
                (builder.spawn()?, None)
            }
            Sink::Connect(url) => {
                let url = url.as_deref().unwrap_or(sink::DEFAULT_CONNECT_URL);
                sink::probe_viewer(url, std::time::Duration::from_secs(2)).map_err(|reason| {
                    RecorderError::ViewerNotListening {
                        url: url.to_string(),
                        reason,
                    }
                })?;
                (builder.connect_grpc_opts(url)?, None)
            }
            Sink::Save(path) => {
                let partial = sink::partial_path(path)?;
                let (rrd, file_sink) = RrdFile::create(&partial)?;
                let rec = match builder.batcher_config(file_batching()).buffered() {
                    Ok(rec) => rec,
                    Err(err) => {
                        drop(file_sink);
                        rrd.abandon();
                        let _ = std::fs::remove_file(&partial);
                        return Err(err.into());
                    }
                };
                // The header and the stream's first messages (store info, properties) go to the file.
                rec.set_sink(file_sink);
                (
                    rec,
                    Some(PendingFile {
                        rrd,
                        partial,
                        path: path.clone(),
                    }),
                )
            }
        };
        let emit = match pending {
            Some(_) => Emitter::Columns(Box::default()),
            None => Emitter::Stream,
        };
        Self::with_stream(rec, pending, emit)
    }

    /// An in-memory recording, for tests: read the messages back from the storage. Steps are streamed as they
    /// are logged, as for a live viewer.
    pub fn memory(app_id: &str) -> Result<(Self, rerun::sink::MemorySinkStorage), RecorderError> {
        let (rec, storage) = RecordingStreamBuilder::new(application_id(app_id)?).memory()?;
        Ok((Self::with_stream(rec, None, Emitter::Stream)?, storage))
    }

    /// [`memory`](Self::memory), with steps buffered and sent in columns as for a file.
    pub fn memory_buffered(
        app_id: &str,
    ) -> Result<(Self, rerun::sink::MemorySinkStorage), RecorderError> {
        let (rec, storage) = RecordingStreamBuilder::new(application_id(app_id)?).memory()?;
        let emit = Emitter::Columns(Box::<Columns>::default());
        Ok((Self::with_stream(rec, None, emit)?, storage))
    }

    fn with_stream(
        rec: RecordingStream,
        pending: Option<PendingFile>,
        emit: Emitter,
    ) -> Result<Self, RecorderError> {
        // Only our own timelines: wall-clock log times would make two runs with the same seed differ.
        rec.set_log_time_enabled(false);
        rec.set_log_tick_enabled(false);
        let live = emit.is_stream();
        let steps = match Steps::new(StepLogger::new(rec.clone(), emit)) {
            Ok(steps) => steps,
            Err(err) => {
                // No recorder to drop yet: its partial file is removed here.
                if let Some(file) = pending {
                    rec.disconnect();
                    file.rrd.abandon();
                    let _ = std::fs::remove_file(&file.partial);
                }
                return Err(err);
            }
        };
        let recorder = Self {
            steps,
            rec,
            pending,
            live,
            styled: HashSet::new(),
            contents: Contents::default(),
        };
        // The 2D view is y-down; flipping y on the parent of everything spatial makes +y point up. Labels are
        // drawn in screen space, so they stay readable. Logged once the recorder exists, so that a failure
        // here drops it and deletes its partial file.
        recorder
            .rec
            .log_static(paths::WORLD, &Transform3D::from_scale([1.0, -1.0, 1.0]))?;
        Ok(recorder)
    }

    /// The temporary file a `Save` recording is being written to (renamed on [`finish`](Self::finish)), for a
    /// caller that removes it on a signal.
    pub fn partial_path(&self) -> Option<&Path> {
        self.pending.as_ref().map(|f| f.partial.as_path())
    }

    /// Names the recording in the viewer's sources panel (e.g. "square · seed 7 · ekf").
    pub fn set_recording_name(&self, name: &str) -> Result<(), RecorderError> {
        Ok(self.rec.send_recording_name(name)?)
    }

    /// Logs the arena (as walls), obstacles and true landmarks as static data, and sends the single-run layout.
    pub fn log_world(&mut self, world: &WorldView) -> Result<(), RecorderError> {
        self.log_world_with(world, Boundary::Walls)
    }

    /// [`log_world`](Self::log_world), drawing the arena's rectangle as `boundary` says: as walls, or, for
    /// recorded data whose "arena" is only a frame around the landmarks, as faint corner marks.
    pub fn log_world_with(
        &mut self,
        world: &WorldView,
        boundary: Boundary,
    ) -> Result<(), RecorderError> {
        if world.robot_radius.is_finite() && world.robot_radius > 0.0 {
            self.steps.set_robot_radius(world.robot_radius)?;
        }
        let line = Radius::new_ui_points(1.5);
        let (outline, color, radius) = match boundary {
            Boundary::Walls => (
                vec![geometry::rectangle(world.arena_min, world.arena_max)],
                style::WALLS,
                line,
            ),
            Boundary::Extent => (
                geometry::corner_marks(world.arena_min, world.arena_max, 0.08),
                style::EXTENT,
                Radius::new_ui_points(1.0),
            ),
        };
        self.rec.log_static(
            paths::WALLS,
            &LineStrips2D::new(outline.iter().map(|s| to_f32(s)))
                .with_colors([color])
                .with_radii([radius]),
        )?;
        self.log_grid(world)?;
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
        self.contents.world = true;
        self.send_blueprint_live()
    }

    /// A faint metric grid over the arena at a round spacing (1, 2 or 5 × 10ᵏ m, about ten lines across),
    /// with its spacing written below the lower-left corner.
    fn log_grid(&self, world: &WorldView) -> Result<(), RecorderError> {
        let Some(grid) = geometry::Grid::over(world.arena_min, world.arena_max) else {
            return Ok(());
        };
        self.rec.log_static(
            paths::GRID,
            &LineStrips2D::new(grid.lines().iter().map(|s| to_f32(s)))
                .with_colors([style::GRID])
                .with_radii([Radius::new_ui_points(0.5)])
                .with_draw_order(ORDER_GRID),
        )?;
        let below = [world.arena_min[0], world.arena_min[1] - 0.5 * grid.spacing];
        self.rec.log_static(
            paths::GRID_SCALE,
            &Points2D::new([point(below)])
                .with_labels([format!("grid {} m", grid.spacing)])
                .with_colors([style::LABEL])
                .with_radii([Radius::new_ui_points(0.5)])
                .with_show_labels(true),
        )?;
        Ok(())
    }

    /// Logs one time step on the `step` and `sim_time` timelines.
    pub fn log_step(&mut self, frame: &StepFrame) -> Result<(), RecorderError> {
        self.log_step_with(frame, &StepConsistency::default())
    }

    /// [`log_step`](Self::log_step) with the consistency figures a run may add (position and map NEES).
    ///
    /// For a file the step is built on the recorder's own thread (see `steps.rs`): an error of Rerun's
    /// there comes back from a later call or from [`finish`](Self::finish).
    pub fn log_step_with(
        &mut self,
        frame: &StepFrame,
        extra: &StepConsistency,
    ) -> Result<(), RecorderError> {
        self.steps.log(frame, extra)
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
        if let Some(runs) = series.runs {
            check_lengths(series.name, "runs", series.steps, runs)?;
        }
        for (field, label, values, color, width) in parts {
            let path = paths::mc_series(series.name, field);
            self.style_series(&path, label, color, width, true)?;
            self.send_scalar_column(path, series.steps, values)?;
        }
        if let Some(runs) = series.runs {
            self.log_fewer_runs(series.name, series.steps, series.mean, runs)?;
        }
        self.note_mc_name(series.name)
    }

    /// Marks the steps of a shared Monte-Carlo plot that average fewer runs than the most (runs that ended
    /// early) with points on the line `on` (a mean, or a comparison's upper bound), under
    /// `plots/mc/<name>/fewer_runs`: there the bounds widen and the mean is noisier.
    pub fn log_fewer_runs(
        &mut self,
        name: &str,
        steps: &[u64],
        on: &[Option<Real>],
        runs: &[usize],
    ) -> Result<(), RecorderError> {
        check_series_name(name)?;
        check_lengths(name, "line", steps, on)?;
        check_lengths(name, "runs", steps, runs)?;
        let all = runs.iter().copied().max().unwrap_or(0);
        let marked: Vec<Option<Real>> = on
            .iter()
            .zip(runs)
            .map(|(value, &n)| value.filter(|_| n < all))
            .collect();
        if marked.iter().all(Option::is_none) {
            return Ok(());
        }
        let path = paths::mc_series(name, paths::MC_FEWER_RUNS);
        if self.styled.insert(path.clone()) {
            self.rec.log_static(
                path.as_str(),
                &SeriesPoints::new()
                    .with_colors([style::PLOT_FEWER_RUNS])
                    .with_markers([MarkerShape::Circle])
                    .with_marker_sizes([2.0])
                    .with_names([format!("fewer than {all} runs")]),
            )?;
        }
        self.send_scalar_column(path, steps, &marked)
    }

    /// Logs one filter's average of a comparison under `plots/mc/<name>/filters/<filter>`, in the filter's
    /// colour, on the plot every filter of the comparison shares (give its bounds with
    /// [`log_mc_bounds`](Self::log_mc_bounds)).
    pub fn log_compare_series(&mut self, series: &CompareSeries) -> Result<(), RecorderError> {
        check_series_name(series.name)?;
        check_series_name(series.filter)?;
        check_lengths(series.name, "mean", series.steps, series.mean)?;
        let path = paths::mc_filter(series.name, series.filter);
        self.style_series(
            &path,
            series.filter,
            style::compare_colour(series.index),
            style::WIDTH_MEAN,
            true,
        )?;
        self.send_scalar_column(path, series.steps, series.mean)?;
        self.note_mc_name(series.name)
    }

    /// Logs the bounds of a shared Monte-Carlo plot (thin, grey) under `plots/mc/<name>/{lo,hi}`.
    pub fn log_mc_bounds(
        &mut self,
        name: &str,
        steps: &[u64],
        lo: &[Option<Real>],
        hi: &[Option<Real>],
    ) -> Result<(), RecorderError> {
        check_series_name(name)?;
        check_lengths(name, "lo", steps, lo)?;
        check_lengths(name, "hi", steps, hi)?;
        for (field, label, values) in [("lo", "lower bound", lo), ("hi", "upper bound", hi)] {
            let path = paths::mc_series(name, field);
            self.style_series(&path, label, style::PLOT_BOUND, style::WIDTH_BOUND, true)?;
            self.send_scalar_column(path, steps, values)?;
        }
        self.note_mc_name(name)
    }

    /// Logs one filter's estimated trajectory and final map in its comparison colour, static, under
    /// `world/compare/<filter>/{trajectory,landmarks}` (the true trajectory: [`log_compare_truth`](Self::log_compare_truth)).
    pub fn log_compare_map(&mut self, map: &CompareMap) -> Result<(), RecorderError> {
        check_series_name(map.filter)?;
        let color = style::compare_colour(map.index);
        self.rec.log_static(
            paths::compare_world(map.filter, "trajectory"),
            &LineStrips2D::new([to_f32(map.trajectory)])
                .with_colors([color])
                .with_radii([Radius::new_ui_points(1.0)])
                .with_labels([map.filter]),
        )?;
        self.rec.log_static(
            paths::compare_world(map.filter, "landmarks"),
            &Points2D::new(map.landmarks.iter().map(|p| point(*p)))
                .with_colors([color])
                .with_radii([Radius::new_ui_points(3.0)]),
        )?;
        Ok(())
    }

    /// Logs the true trajectory of a comparison's shown run, static, at `world/compare/truth`.
    pub fn log_compare_truth(&mut self, trajectory: &[[Real; 2]]) -> Result<(), RecorderError> {
        self.rec.log_static(
            format!("{}/truth", paths::COMPARE),
            &LineStrips2D::new([to_f32(trajectory)])
                .with_colors([style::TRUE_TRAJECTORY])
                .with_radii([Radius::new_ui_points(1.0)]),
        )?;
        Ok(())
    }

    /// Logs one run's values of a Monte-Carlo series, faint, under `plots/mc/<series_name>/runs/<run_index>`.
    ///
    /// Shown in a tab of their own ("Monte-Carlo runs"), behind the mean and its bounds: in the main tab a single
    /// run's spikes would set the plot's y-range and squash the mean and its bounds into a flat line, and their
    /// legend entries would cover the plot.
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
            true,
        )?;
        self.send_scalar_column(path, steps, values)?;
        if self.contents.mc_runs.insert(series_name.to_owned()) {
            self.send_blueprint_live()?;
        }
        self.note_mc_name(series_name)
    }

    /// Logs a per-step count of a study (e.g. the runs each step averages) under `plots/mc/<name>/count`, shown
    /// in a panel of its own.
    pub fn log_mc_count(
        &mut self,
        name: &str,
        label: &str,
        steps: &[u64],
        values: &[Option<Real>],
    ) -> Result<(), RecorderError> {
        check_series_name(name)?;
        check_lengths(name, "count", steps, values)?;
        let path = paths::mc_series(name, "count");
        self.style_series(&path, label, style::PLOT_MC_MEAN, style::WIDTH_MEAN, true)?;
        self.send_scalar_column(path, steps, values)?;
        self.note_mc_name(name)
    }

    /// Flushes everything; for `Save`, completes the file and renames it to its final path, which it returns.
    ///
    /// The layout is sent again (a file gets it only now) with only the plots that received data: a data set
    /// without ground truth shows no empty error or NEES panels.
    pub fn finish(mut self) -> Result<Option<PathBuf>, RecorderError> {
        let stepped = self.steps.contents()?;
        self.contents.series.extend(stepped.series);
        self.contents.correlation |= stepped.correlation;
        self.contents.events |= stepped.events;
        // Sent while the steps' thread sends its last columns.
        self.send_blueprint()?;
        self.steps.finish()?;
        self.rec.flush_blocking()?;
        let Some(file) = self.pending.take() else {
            return Ok(None);
        };
        // Every message is encoded (the stream was flushed): the footer is written and the file synced, before
        // the rename publishes it.
        if let Err(err) = file.rrd.finish() {
            let _ = std::fs::remove_file(&file.partial);
            return Err(err);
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

    /// Logs a series' static line style the first time the series is used.
    fn style_series(
        &mut self,
        path: &str,
        name: &str,
        color: Rgba,
        width: f32,
        visible: bool,
    ) -> Result<(), RecorderError> {
        if self.styled.insert(path.to_owned()) {
            steps::log_series_style(&self.rec, path, name, color, width, visible)?;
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
        if self.contents.mc_names.iter().any(|n| n == name) {
            return Ok(());
        }
        self.contents.mc_names.push(name.to_owned());
        self.send_blueprint_live()
    }

    /// Sends the layout to a live viewer at once; a file gets it on [`finish`](Self::finish).
    fn send_blueprint_live(&self) -> Result<(), RecorderError> {
        if self.live {
            self.send_layout(&self.contents.with_every_plot())?;
        }
        Ok(())
    }

    fn send_blueprint(&self) -> Result<(), RecorderError> {
        self.send_layout(&self.contents)
    }

    fn send_layout(&self, contents: &Contents) -> Result<(), RecorderError> {
        if let Some(blueprint) = crate::blueprint::layout(contents) {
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
            // The steps' thread first, so that nothing is written after the file is gone.
            let _ = self.steps.stop();
            self.rec.disconnect();
            file.rrd.abandon();
            // Nothing to report to from a destructor; a leftover `.partial` file is harmless and named as such.
            let _ = std::fs::remove_file(&file.partial);
        }
    }
}

/// Rows logged one at a time (static styles, correlation images, events) are sent on by Rerun's batcher every
/// `flush_tick`; its default (200 ms) holds a short run's rows until the file is closed, where encoding them
/// then adds to the wait. A tick of 20 ms lets the encoder work on them while the run goes on, for a few more
/// chunks (a correlation image every few steps makes about one chunk per tick).
fn file_batching() -> rerun::log::ChunkBatcherConfig {
    rerun::log::ChunkBatcherConfig {
        flush_tick: std::time::Duration::from_millis(20),
        ..rerun::log::ChunkBatcherConfig::DEFAULT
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

fn check_lengths<T>(
    series: &str,
    field: &'static str,
    steps: &[u64],
    values: &[T],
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
    fn connecting_to_no_viewer_fails_at_once_with_the_url() {
        // A port nothing listens on: bind one, then free it.
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let url = format!("rerun+http://127.0.0.1:{port}/proxy");
        let started = std::time::Instant::now();
        let err = Recorder::open("t", "t", &Sink::Connect(Some(url.clone())))
            .err()
            .expect("no viewer listens");
        assert!(started.elapsed() < std::time::Duration::from_secs(3));
        assert!(
            matches!(&err, RecorderError::ViewerNotListening { url: u, .. } if *u == url),
            "{err}"
        );
        assert_eq!(
            sink::viewer_address("rerun+http://127.0.0.1:9876/proxy").as_deref(),
            Some("127.0.0.1:9876")
        );
        assert_eq!(
            sink::viewer_address("rerun://viewer.local").as_deref(),
            Some("viewer.local:9876")
        );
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
