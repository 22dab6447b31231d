use std::path::PathBuf;

/// Everything that can go wrong while recording.
#[derive(Debug, thiserror::Error)]
pub enum RecorderError {
    #[error(
        "no Rerun viewer (`rerun`) found on PATH: install it with `pip install rerun-sdk==0.36.3`, \
         or record to a file with --save FILE.rrd"
    )]
    ViewerNotFound,

    #[error(
        "no Rerun viewer is listening at {url} ({reason}): start one with `rerun`, or record to a file with \
         --save FILE.rrd"
    )]
    ViewerNotListening { url: String, reason: String },

    #[error("{0:?} is not a valid Rerun application id (it must not be empty)")]
    InvalidApplicationId(String),

    #[error("cannot save a recording to {path:?}: the path has no file name")]
    InvalidSavePath { path: PathBuf },

    /// Renaming the finished recording over a FIFO, a device or a folder would replace it.
    #[error(
        "cannot save a recording to {path:?}: it exists and is not a regular file; give a file path"
    )]
    NotARegularFile { path: PathBuf },

    #[error("could not {action} {path:?}: {source}")]
    Io {
        action: &'static str,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    #[error("could not write the recording {path:?}: {source}")]
    Encode {
        path: PathBuf,
        #[source]
        source: Box<rerun::external::re_log_encoding::EncodeError>,
    },

    #[error("rerun: {0}")]
    Rerun(Box<rerun::RecordingStreamError>),

    #[error("rerun serialization: {0}")]
    Serialization(Box<rerun::SerializationError>),

    #[error("flushing the recording: {0}")]
    Flush(#[from] rerun::sink::SinkFlushError),

    #[error("step {0} does not fit Rerun's signed 64-bit sequence timeline")]
    StepOutOfRange(u64),

    #[error("simulation time {0} s is not a finite, non-negative number of seconds")]
    InvalidTime(f64),

    #[error("Monte-Carlo series {series:?}: {steps} steps but {values} values in `{field}`")]
    LengthMismatch {
        series: String,
        field: &'static str,
        steps: usize,
        values: usize,
    },

    #[error("series name {0:?} is not a single path part of ASCII letters, digits, `_` or `-`")]
    InvalidSeriesName(String),

    /// The thread that builds a file recording's steps could not start, or stopped.
    #[error("recording thread: {0}")]
    Worker(String),

    #[error("the state covariance is {rows}×{cols}, not square")]
    NonSquareCovariance { rows: usize, cols: usize },
}

// Rerun's errors are large; boxing them keeps our `Result`s small.
impl From<rerun::RecordingStreamError> for RecorderError {
    fn from(err: rerun::RecordingStreamError) -> Self {
        Self::Rerun(Box::new(err))
    }
}

impl From<rerun::SerializationError> for RecorderError {
    fn from(err: rerun::SerializationError) -> Self {
        Self::Serialization(Box::new(err))
    }
}
