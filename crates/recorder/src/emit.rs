//! Where per-step data goes: straight into the stream (a live viewer), or into columns sent in chunks (a file).
//!
//! A `log` call costs several microseconds whatever it carries (serialising a dozen tiny Arrow arrays, a row
//! for the batcher), and a step logs about fifteen entities: for a fast filter that is most of the step. A file
//! gains nothing from receiving a step as it happens, so for a file each entity's rows are appended to plain
//! vectors and sent as one chunk per entity every [`FLUSH_STEPS`] steps or [`FLUSH_BYTES`] with `send_columns`
//! (one serialisation per column). A live viewer keeps getting each step at once.
//!
//! Both paths build their archetypes with the same functions below (one row, or all buffered rows), so the two
//! recordings hold the same components with the same values on the same timelines; `tests/recording.rs`
//! decodes both and compares them row by row.

use std::collections::BTreeMap;
use std::time::Duration;

use rerun::components::Radius;
use rerun::datatypes::{Angle, RotationAxisAngle};
use rerun::{
    Arrows2D, AsComponents, Ellipses2D, LineStrips2D, Points2D, RecordingStream, Scalars,
    SerializedComponentColumn, TimeColumn, Transform3D,
};

use crate::style::Rgba;
use crate::{RecorderError, paths};

/// Steps buffered before the columns are sent, at most.
///
/// Every send makes one chunk per entity, and a chunk costs 64–73 µs to build, encode and index in the
/// file's footer whatever it holds (a run of 1000 steps has about 100 entities): so columns are sent rarely,
/// when this many steps or [`FLUSH_BYTES`] of values were buffered, and at the end.
pub const FLUSH_STEPS: usize = 4096;
/// Bytes of buffered values (about what the columns will hold) that make the columns be sent: bounds the
/// memory of a long run.
pub const FLUSH_BYTES: usize = 4 << 20;

/// A step's place on both timelines.
#[derive(Clone, Copy, Debug)]
pub struct StepTime {
    pub step: i64,
    pub sim_time: Duration,
}

impl StepTime {
    /// Sets the stream's time, for data logged row by row.
    pub fn set_on(self, rec: &RecordingStream) {
        rec.set_time_sequence(paths::STEP, self.step);
        rec.set_time(paths::SIM_TIME, self.sim_time);
    }
}

/// The style of an entity that has one in every row instead of a static chunk of its own: an entity among
/// many alike (trajectory segments, covariance ellipses), where a static chunk would cost more than the rows'
/// few bytes of style (a chunk costs 64–73 µs, and a static one is written when the file is closed).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RowStyle {
    pub color: Rgba,
    /// Line radius, in UI points.
    pub line_radius: f32,
    pub draw_order: f32,
}

impl RowStyle {
    /// `n` rows of this style for line strips.
    fn strips(&self, n: usize) -> LineStrips2D {
        LineStrips2D::update_fields()
            .with_colors(std::iter::repeat_n(self.color, n))
            .with_radii(std::iter::repeat_n(
                Radius::new_ui_points(self.line_radius),
                n,
            ))
            .with_many_draw_order(std::iter::repeat_n(self.draw_order, n))
    }

    /// `n` rows of this style for ellipses.
    fn ellipses(&self, n: usize) -> Ellipses2D {
        Ellipses2D::update_fields()
            .with_colors(std::iter::repeat_n(self.color, n))
            .with_line_radii(std::iter::repeat_n(
                Radius::new_ui_points(self.line_radius),
                n,
            ))
            .with_many_draw_order(std::iter::repeat_n(self.draw_order, n))
    }
}

/// A robot drawn as a circle (radius static) and a heading arrow from its centre.
fn robot(centers: &[[f32; 2]], vectors: &[[f32; 2]]) -> (Ellipses2D, Arrows2D) {
    (
        Ellipses2D::update_fields().with_centers(centers.iter().copied()),
        Arrows2D::update_fields()
            .with_vectors(vectors.iter().copied())
            .with_origins(centers.iter().copied()),
    )
}

fn strips(strips: &[Vec<[f32; 2]>], colors: Option<&[Rgba]>) -> LineStrips2D {
    let arch = LineStrips2D::update_fields().with_strips(strips.iter().cloned());
    match colors {
        Some(colors) => arch.with_colors(colors.iter().copied()),
        None => arch,
    }
}

fn positions(points: &[[f32; 2]]) -> Points2D {
    Points2D::update_fields().with_positions(points.iter().copied())
}

fn labels(labels: &[String]) -> Points2D {
    Points2D::update_fields().with_labels(labels.iter().map(String::as_str))
}

/// An axis-aligned ellipse placed and rotated by the entity's own transform.
fn placed_ellipse(placements: &[Placement]) -> (Transform3D, Ellipses2D) {
    (
        Transform3D::update_fields()
            .with_many_translation(placements.iter().map(|p| p.translation))
            .with_many_rotation_axis_angle(
                placements
                    .iter()
                    .map(|p| RotationAxisAngle::new([0.0, 0.0, 1.0], Angle::from_radians(p.angle))),
            ),
        Ellipses2D::update_fields().with_half_sizes(placements.iter().map(|p| p.half_size)),
    )
}

/// Where an ellipse is, how it is turned and how large it is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    pub translation: [f32; 3],
    pub angle: f32,
    pub half_size: [f32; 2],
}

/// The size of a buffered value, for [`FLUSH_BYTES`].
trait Weight {
    fn bytes(&self) -> usize {
        std::mem::size_of_val(self)
    }
}

impl Weight for RobotRow {}
impl Weight for Rgba {}
impl Weight for [f32; 2] {}
impl Weight for Placement {}
impl Weight for f64 {}
impl Weight for Vec<[f32; 2]> {
    fn bytes(&self) -> usize {
        std::mem::size_of_val(self.as_slice()) + 4
    }
}
impl Weight for String {
    fn bytes(&self) -> usize {
        self.len() + 4
    }
}

/// Bytes of a row's two times.
const TIMES_BYTES: usize = 16;

/// The rows of one entity so far, on both timelines.
#[derive(Debug)]
struct Rows<T> {
    steps: Vec<i64>,
    nanos: Vec<i64>,
    /// Instances per row (`None`: one per row).
    lengths: Option<Vec<usize>>,
    values: Vec<T>,
}

impl<T> Default for Rows<T> {
    fn default() -> Self {
        Self {
            steps: Vec::new(),
            nanos: Vec::new(),
            lengths: None,
            values: Vec::new(),
        }
    }
}

impl<T: Weight> Rows<T> {
    /// Appends a row's times; returns their size.
    fn time(&mut self, t: StepTime) -> usize {
        self.steps.push(t.step);
        // `Duration` holds at most u64 nanoseconds; Rerun's timeline is i64 (292 years).
        self.nanos
            .push(i64::try_from(t.sim_time.as_nanos()).unwrap_or(i64::MAX));
        TIMES_BYTES
    }

    /// Appends a row of one value; returns the bytes buffered.
    fn push_one(&mut self, t: StepTime, value: T) -> usize {
        let bytes = self.time(t) + value.bytes();
        self.values.push(value);
        bytes
    }

    /// Appends a row of any number of values; returns the bytes buffered.
    fn push_many(&mut self, t: StepTime, values: impl IntoIterator<Item = T>) -> usize {
        let mut bytes = self.time(t) + 8;
        let before = self.values.len();
        for value in values {
            bytes += value.bytes();
            self.values.push(value);
        }
        self.lengths
            .get_or_insert_with(Vec::new)
            .push(self.values.len() - before);
        bytes
    }
}

impl<T> Rows<T> {
    fn times(&self) -> [TimeColumn; 2] {
        [
            TimeColumn::new_sequence(paths::STEP, self.steps.iter().copied()),
            TimeColumn::new_duration_nanos(paths::SIM_TIME, self.nanos.iter().copied()),
        ]
    }

    /// The archetype's columns: one value per row, or `lengths` values per row.
    fn columns(
        &self,
        arch: &impl ColumnsOf,
    ) -> Result<Vec<SerializedComponentColumn>, RecorderError> {
        arch.columns_of(self.lengths.as_deref())
    }
}

/// `columns` / `columns_of_unit_batches` of the archetypes used here, behind one trait.
trait ColumnsOf {
    fn columns_of(
        &self,
        lengths: Option<&[usize]>,
    ) -> Result<Vec<SerializedComponentColumn>, RecorderError>;
}

macro_rules! columns_of {
    ($($t:ty),*) => {$(
        impl ColumnsOf for $t {
            fn columns_of(
                &self,
                lengths: Option<&[usize]>,
            ) -> Result<Vec<SerializedComponentColumn>, RecorderError> {
                Ok(match lengths {
                    Some(lengths) => self.clone().columns(lengths.iter().copied())?.collect(),
                    None => self.clone().columns_of_unit_batches()?.collect(),
                })
            }
        }
    )*};
}
columns_of!(
    Ellipses2D,
    Arrows2D,
    LineStrips2D,
    Points2D,
    Transform3D,
    Scalars
);

/// A robot's rows: centre and heading vector.
type RobotRow = ([f32; 2], [f32; 2]);

/// Buffered rows per entity, sent in chunks.
#[derive(Debug, Default)]
pub struct Columns {
    steps: usize,
    /// About the bytes the buffered rows will take in the columns.
    bytes: usize,
    robots: BTreeMap<String, Rows<RobotRow>>,
    strips: BTreeMap<String, Rows<Vec<[f32; 2]>>>,
    /// Colours of the strips of entities that have them (rays), one per strip.
    strip_colors: BTreeMap<String, Rows<Rgba>>,
    positions: BTreeMap<String, Rows<[f32; 2]>>,
    labels: BTreeMap<String, Rows<String>>,
    ellipses: BTreeMap<String, Rows<Placement>>,
    scalars: BTreeMap<String, Rows<f64>>,
    /// The style of entities that repeat it in every row.
    row_styles: BTreeMap<String, RowStyle>,
}

/// Per-step data: logged at once (`Stream`) or buffered (`Columns`).
#[derive(Debug)]
pub enum Emitter {
    Stream,
    Columns(Box<Columns>),
}

impl Emitter {
    pub fn robot(
        &mut self,
        rec: &RecordingStream,
        path: &str,
        t: StepTime,
        center: [f32; 2],
        vector: [f32; 2],
    ) -> Result<(), RecorderError> {
        match self {
            Self::Stream => {
                let (circle, arrow) = robot(&[center], &[vector]);
                Ok(rec.log(path, &[&circle as &dyn AsComponents, &arrow])?)
            }
            Self::Columns(c) => {
                c.bytes += with_rows(&mut c.robots, path, |r| r.push_one(t, (center, vector)));
                Ok(())
            }
        }
    }

    /// One row of line strips; `colors` `None` (style static) or one per strip.
    pub fn strips(
        &mut self,
        rec: &RecordingStream,
        path: &str,
        t: StepTime,
        row: Vec<Vec<[f32; 2]>>,
        colors: Option<&[Rgba]>,
    ) -> Result<(), RecorderError> {
        match self {
            Self::Stream => Ok(rec.log(path, &strips(&row, colors))?),
            Self::Columns(c) => {
                c.bytes += with_rows(&mut c.strips, path, |r| r.push_many(t, row));
                if let Some(colors) = colors {
                    c.bytes += with_rows(&mut c.strip_colors, path, |r| {
                        r.push_many(t, colors.iter().copied())
                    });
                }
                Ok(())
            }
        }
    }

    /// One row of line strips with their style in the row.
    pub fn styled_strips(
        &mut self,
        rec: &RecordingStream,
        path: &str,
        t: StepTime,
        row: Vec<Vec<[f32; 2]>>,
        style: RowStyle,
    ) -> Result<(), RecorderError> {
        match self {
            Self::Stream => {
                let row_style = style.strips(1);
                Ok(rec.log(
                    path,
                    &[&strips(&row, None) as &dyn AsComponents, &row_style],
                )?)
            }
            Self::Columns(c) => {
                c.note_style(path, style);
                c.bytes += with_rows(&mut c.strips, path, |r| r.push_many(t, row)) + 12;
                Ok(())
            }
        }
    }

    pub fn positions(
        &mut self,
        rec: &RecordingStream,
        path: &str,
        t: StepTime,
        row: &[[f32; 2]],
    ) -> Result<(), RecorderError> {
        match self {
            Self::Stream => Ok(rec.log(path, &positions(row))?),
            Self::Columns(c) => {
                c.bytes += with_rows(&mut c.positions, path, |r| {
                    r.push_many(t, row.iter().copied())
                });
                Ok(())
            }
        }
    }

    pub fn labels(
        &mut self,
        rec: &RecordingStream,
        path: &str,
        t: StepTime,
        row: &[String],
    ) -> Result<(), RecorderError> {
        match self {
            Self::Stream => Ok(rec.log(path, &labels(row))?),
            Self::Columns(c) => {
                c.bytes += with_rows(&mut c.labels, path, |r| r.push_many(t, row.iter().cloned()));
                Ok(())
            }
        }
    }

    /// One row of placed ellipses (one, or none to hide the last one) with their style in the row.
    pub fn ellipses(
        &mut self,
        rec: &RecordingStream,
        path: &str,
        t: StepTime,
        placements: &[Placement],
        style: RowStyle,
    ) -> Result<(), RecorderError> {
        match self {
            Self::Stream => {
                let (transform, ellipse) = placed_ellipse(placements);
                let row_style = style.ellipses(1);
                Ok(rec.log(
                    path,
                    &[&transform as &dyn AsComponents, &ellipse, &row_style],
                )?)
            }
            Self::Columns(c) => {
                c.note_style(path, style);
                c.bytes += with_rows(&mut c.ellipses, path, |r| {
                    r.push_many(t, placements.iter().copied())
                }) + 12;
                Ok(())
            }
        }
    }

    pub fn scalar(
        &mut self,
        rec: &RecordingStream,
        path: &str,
        t: StepTime,
        value: f64,
    ) -> Result<(), RecorderError> {
        match self {
            Self::Stream => Ok(rec.log(path, &Scalars::new([value]))?),
            Self::Columns(c) => {
                c.bytes += with_rows(&mut c.scalars, path, |r| r.push_one(t, value));
                Ok(())
            }
        }
    }

    /// Marks the end of a step; sends the columns every [`FLUSH_STEPS`] steps or [`FLUSH_BYTES`].
    pub fn end_step(&mut self, rec: &RecordingStream) -> Result<(), RecorderError> {
        if let Self::Columns(c) = self {
            c.steps += 1;
            if c.steps >= FLUSH_STEPS || c.bytes >= FLUSH_BYTES {
                c.flush(rec)?;
            }
        }
        Ok(())
    }

    pub fn is_stream(&self) -> bool {
        matches!(self, Self::Stream)
    }

    /// Sends what is buffered of an entity of line strips that will get no more rows (a closed trajectory
    /// segment): its chunk is then built while the run goes on rather than at the end.
    pub fn send_strips(&mut self, rec: &RecordingStream, path: &str) -> Result<(), RecorderError> {
        match self {
            Self::Stream => Ok(()),
            Self::Columns(c) => c.send_strips(rec, path),
        }
    }

    /// Sends whatever is buffered.
    pub fn flush(&mut self, rec: &RecordingStream) -> Result<(), RecorderError> {
        match self {
            Self::Stream => Ok(()),
            Self::Columns(c) => c.flush(rec),
        }
    }
}

impl Columns {
    fn note_style(&mut self, path: &str, style: RowStyle) {
        if !self.row_styles.contains_key(path) {
            self.row_styles.insert(path.to_owned(), style);
        }
    }

    /// The style columns of `path`'s `n` rows, if it has its style in its rows.
    fn style_columns<A: ColumnsOf>(
        &self,
        path: &str,
        n: usize,
        arch: impl FnOnce(&RowStyle, usize) -> A,
    ) -> Result<Vec<SerializedComponentColumn>, RecorderError> {
        match self.row_styles.get(path) {
            Some(style) => arch(style, n).columns_of(None),
            None => Ok(Vec::new()),
        }
    }

    /// Sends the buffered rows of one entity of line strips (with their colours or style), if any.
    fn send_strips(&mut self, rec: &RecordingStream, path: &str) -> Result<(), RecorderError> {
        let Some(rows) = self.strips.remove(path) else {
            return Ok(());
        };
        let colors = self.strip_colors.remove(path);
        let arch = strips(&rows.values, colors.as_ref().map(|c| c.values.as_slice()));
        let mut columns = rows.columns(&arch)?;
        columns.extend(self.style_columns(path, rows.steps.len(), RowStyle::strips)?);
        rec.send_columns(path, rows.times(), columns)?;
        Ok(())
    }

    fn flush(&mut self, rec: &RecordingStream) -> Result<(), RecorderError> {
        for (path, rows) in std::mem::take(&mut self.robots) {
            let (centers, vectors): (Vec<_>, Vec<_>) = rows.values.iter().copied().unzip();
            let (circle, arrow) = robot(&centers, &vectors);
            let mut columns = rows.columns(&circle)?;
            columns.extend(rows.columns(&arrow)?);
            rec.send_columns(path, rows.times(), columns)?;
        }
        let paths: Vec<String> = self.strips.keys().cloned().collect();
        for path in paths {
            self.send_strips(rec, &path)?;
        }
        for (path, rows) in std::mem::take(&mut self.positions) {
            rec.send_columns(path, rows.times(), rows.columns(&positions(&rows.values))?)?;
        }
        for (path, rows) in std::mem::take(&mut self.labels) {
            rec.send_columns(path, rows.times(), rows.columns(&labels(&rows.values))?)?;
        }
        for (path, rows) in std::mem::take(&mut self.ellipses) {
            let (transform, ellipse) = placed_ellipse(&rows.values);
            let mut columns = rows.columns(&transform)?;
            columns.extend(rows.columns(&ellipse)?);
            columns.extend(self.style_columns(&path, rows.steps.len(), RowStyle::ellipses)?);
            rec.send_columns(path, rows.times(), columns)?;
        }
        for (path, rows) in std::mem::take(&mut self.scalars) {
            let arch = Scalars::new(rows.values.iter().copied());
            rec.send_columns(path, rows.times(), rows.columns(&arch)?)?;
        }
        self.steps = 0;
        self.bytes = 0;
        Ok(())
    }
}

/// Appends to the rows of `path`, allocating its key only the first time (this runs about fifteen times a step).
fn with_rows<T>(
    map: &mut BTreeMap<String, Rows<T>>,
    path: &str,
    push: impl FnOnce(&mut Rows<T>) -> usize,
) -> usize {
    match map.get_mut(path) {
        Some(rows) => push(rows),
        None => push(map.entry(path.to_owned()).or_default()),
    }
}
