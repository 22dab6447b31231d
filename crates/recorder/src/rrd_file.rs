//! The `.rrd` file sink of a `Save` recording: Rerun's own encoder on a writer thread, with errors returned.
//!
//! Rerun's `FileSink` reports a failed write or footer only to its log (a file without a footer would be
//! published as if complete) and writes unbuffered, a system call per chunk. This sink keeps the shape of
//! `FileSink` (the stream's forwarding thread hands each message to a writer thread, so that turning chunks
//! into Arrow messages and encoding them overlap) but buffers the file, and [`RrdFile::finish`] writes the
//! footer, flushes and syncs the file and returns what went wrong. Same encoder, same options: the bytes are
//! those `FileSink` writes.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use rerun::external::re_log_encoding::{CrateVersion, EncodeError, Encoder, EncodingOptions};
use rerun::log::LogMsg;
use rerun::sink::{LogSink, SinkFlushError};

use crate::RecorderError;

/// Bytes buffered before a write: a chunk is a few kilobytes, so most chunks cost no system call.
const BUFFER_BYTES: usize = 1 << 20;
/// Messages queued for the writer before `send` blocks (as in `FileSink`): bounds the memory held.
const QUEUE: usize = 1024;

type FileEncoder = Encoder<BufWriter<File>>;

enum Command {
    Send(LogMsg),
    /// Answered once every message sent before is encoded and the buffer written to the file.
    Flush(SyncSender<Result<(), String>>),
    /// The recording is over: complete the file (or, abandoned, only close it).
    End,
}

/// The recorder's handle on the file: finishes (or abandons) it, without waiting for the stream to let go of
/// the sink (swapping a stream's sink costs a millisecond of thread round trips).
pub(crate) struct RrdFile {
    writer: JoinHandle<Result<(), RecorderError>>,
    queue: SyncSender<Command>,
    flags: Arc<Flags>,
}

#[derive(Default)]
struct Flags {
    /// The writer is told to stop without a footer.
    abandoned: AtomicBool,
    /// The writer was told to stop: the sink's later flushes (the stream's, as it is dropped) have nothing
    /// to do.
    ended: AtomicBool,
}

/// What the recording stream sends its messages to.
struct RrdFileSink {
    queue: Mutex<SyncSender<Command>>,
    flags: Arc<Flags>,
}

impl RrdFile {
    /// Creates (truncates) `path`, writes the stream header and starts the writer; the sink goes to the
    /// recording stream.
    pub fn create(path: &Path) -> Result<(Self, Box<dyn LogSink>), RecorderError> {
        let file = File::create(path).map_err(|source| RecorderError::Io {
            action: "create the recording",
            path: path.to_owned(),
            source,
        })?;
        let encoder = Encoder::new_eager(
            CrateVersion::LOCAL,
            // What Rerun's `FileSink` writes.
            EncodingOptions::PROTOBUF_COMPRESSED,
            BufWriter::with_capacity(BUFFER_BYTES, file),
        )
        .map_err(|source| encode_error(path, source))?;
        let (queue, commands) = std::sync::mpsc::sync_channel(QUEUE);
        let flags = Arc::new(Flags::default());
        let writer = {
            let path = path.to_owned();
            let flags = Arc::clone(&flags);
            std::thread::Builder::new()
                .name("ekfslam_rrd_writer".into())
                .spawn(move || write(encoder, &commands, &flags.abandoned, &path))
                .map_err(|e| {
                    RecorderError::Worker(format!("could not start the file writer: {e}"))
                })?
        };
        let sink = RrdFileSink {
            queue: Mutex::new(queue.clone()),
            flags: Arc::clone(&flags),
        };
        let file = Self {
            writer,
            queue,
            flags,
        };
        Ok((file, Box::new(sink)))
    }

    /// Completes the file: the writer writes the footer (the manifest of every chunk), flushes and syncs the
    /// file. Call it once the stream has been flushed: what the stream sends afterwards is dropped.
    pub fn finish(self) -> Result<(), RecorderError> {
        self.end()
            .unwrap_or_else(|_| Err(RecorderError::Worker("the file writer panicked".into())))
    }

    /// Closes the file without a footer (an abandoned recording, whose file is deleted).
    pub fn abandon(self) {
        self.flags.abandoned.store(true, Ordering::SeqCst);
        let _ = self.end();
    }

    fn end(self) -> std::thread::Result<Result<(), RecorderError>> {
        self.flags.ended.store(true, Ordering::SeqCst);
        // Fails only if the writer is gone (it panicked): the join says so.
        let _ = self.queue.send(Command::End);
        self.writer.join()
    }
}

/// The writer thread: encodes what comes until told to end, then completes the file. After an error
/// it keeps draining the queue (so that `send` never blocks on a dead writer) and answers flushes with it.
fn write(
    encoder: FileEncoder,
    commands: &Receiver<Command>,
    abandoned: &AtomicBool,
    path: &Path,
) -> Result<(), RecorderError> {
    let mut encoder = Some(encoder);
    let mut failed: Option<EncodeError> = None;
    for command in commands {
        match command {
            Command::Send(msg) => {
                if let (Some(enc), None) = (encoder.as_mut(), &failed)
                    && let Err(err) = enc.append(&msg)
                {
                    failed = Some(err);
                }
            }
            Command::Flush(done) => {
                let result = match (&failed, encoder.as_mut()) {
                    (Some(err), _) => Err(err.to_string()),
                    (None, Some(enc)) => enc.flush_blocking().map_err(|err| err.to_string()),
                    (None, None) => Ok(()),
                };
                let _ = done.send(result);
            }
            Command::End => break,
        }
    }
    let Some(mut encoder) = encoder.take() else {
        return Ok(());
    };
    if abandoned.load(Ordering::SeqCst) {
        // Taking the writer out keeps the encoder's `Drop` from writing a footer.
        let _ = encoder.into_inner();
        return Ok(());
    }
    if let Some(err) = failed {
        return Err(encode_error(path, err));
    }
    let io = |action, source| RecorderError::Io {
        action,
        path: path.to_owned(),
        source,
    };
    // Every message is written to the file now (usually the stream's flush already did): it goes to the disk
    // while the footer is built, which takes longer, so that the last sync has only the footer left to wait for.
    encoder.flush_blocking().map_err(|e| match e {
        EncodeError::Write(source) => io("write the recording", source),
        other => encode_error(path, other),
    })?;
    let early_sync = std::thread::Builder::new()
        .name("ekfslam_rrd_sync".into())
        .spawn({
            let path = path.to_owned();
            move || {
                (std::fs::OpenOptions::new().write(true).open(&path)).and_then(|f| f.sync_data())
            }
        });
    let completed = complete(encoder, path);
    // A sync thread that could not start leaves it all to the last sync.
    let synced = early_sync.map_or(Ok(()), |sync| {
        sync.join()
            .unwrap_or_else(|_| Err(std::io::Error::other("the sync thread panicked")))
    });
    let file = completed?;
    synced.map_err(|e| io("sync the recording", e))?;
    // Durable before the caller's rename publishes it.
    file.sync_all().map_err(|e| io("sync the recording", e))
}

/// Writes the footer and the buffer's rest; the file, not yet synced. Generic in the writer so that a test can
/// make the footer's write fail alone.
fn complete<W: std::io::Write>(
    mut encoder: Encoder<BufWriter<W>>,
    path: &Path,
) -> Result<W, RecorderError> {
    encoder.finish().map_err(|e| encode_error(path, e))?;
    let buffered = encoder.into_inner().map_err(|e| encode_error(path, e))?;
    buffered.into_inner().map_err(|e| RecorderError::Io {
        action: "write the recording",
        path: path.to_owned(),
        source: e.into_error(),
    })
}

fn encode_error(path: &Path, source: EncodeError) -> RecorderError {
    RecorderError::Encode {
        path: path.to_owned(),
        source: Box::new(source),
    }
}

impl LogSink for RrdFileSink {
    fn send(&self, msg: LogMsg) {
        // Only after `finish` or `abandon` is there no writer; the message has nowhere to go then.
        if let Ok(queue) = self.queue.lock() {
            let _ = queue.send(Command::Send(msg));
        }
    }

    fn flush_blocking(&self, timeout: Duration) -> Result<(), SinkFlushError> {
        let (done, answer) = std::sync::mpsc::sync_channel(1);
        let sent = match self.queue.lock() {
            Ok(queue) => queue.send(Command::Flush(done)).is_ok(),
            Err(_) => false,
        };
        if !sent {
            if self.flags.ended.load(Ordering::SeqCst) {
                return Ok(());
            }
            return Err(SinkFlushError::failed(
                "the recording's file writer has stopped",
            ));
        }
        match answer.recv_timeout(timeout) {
            Ok(result) => result.map_err(SinkFlushError::failed),
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => Err(SinkFlushError::Timeout),
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => Err(SinkFlushError::failed(
                "the recording's file writer has stopped",
            )),
        }
    }

    /// The footer is written by [`RrdFile::finish`], once the run is over.
    fn defers_finalization_to_shutdown(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What Rerun's encoder writes for a stream without messages: the header, and with `footer` the footer.
    fn empty_stream(footer: bool) -> Vec<u8> {
        let options = EncodingOptions::PROTOBUF_COMPRESSED;
        let mut encoder =
            Encoder::new_eager(CrateVersion::LOCAL, options, Vec::new()).expect("encoder");
        if footer {
            encoder.finish().expect("footer");
        }
        encoder.into_inner().expect("bytes")
    }

    #[test]
    fn a_file_that_cannot_be_created_is_an_error_naming_it() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("missing").join("run.rrd");
        match RrdFile::create(&path) {
            Err(RecorderError::Io { path: p, .. }) => assert_eq!(p, path),
            Err(other) => panic!("unexpected error: {other}"),
            Ok(_) => panic!("created a file in a missing folder"),
        }
    }

    #[test]
    fn the_finished_file_is_what_rerun_s_encoder_writes() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("run.rrd");
        let (file, sink) = RrdFile::create(&path).expect("create");
        sink.flush_blocking(Duration::from_secs(5)).expect("flush");
        drop(sink);
        file.finish().expect("finish");
        assert_eq!(std::fs::read(&path).expect("read"), empty_stream(true));
    }

    /// The stream flushes its sink as it is dropped, after `finish`: that must not be an error (Rerun would
    /// log it), and what it sends then goes nowhere.
    #[test]
    fn after_finish_the_sink_flushes_quietly_and_drops_messages() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("run.rrd");
        let (file, sink) = RrdFile::create(&path).expect("create");
        file.finish().expect("finish");
        let finished = std::fs::read(&path).expect("read");
        let (rec, storage) = rerun::RecordingStreamBuilder::new("ekfslam_test")
            .memory()
            .expect("memory stream");
        rec.flush_blocking().expect("flush");
        let late = storage.take();
        assert!(!late.is_empty(), "a message to send late");
        for msg in late {
            sink.send(msg);
        }
        sink.flush_blocking(Duration::from_secs(5))
            .expect("a quiet flush");
        drop(sink);
        assert_eq!(std::fs::read(&path).expect("read"), finished);
        assert_eq!(finished, empty_stream(true));
    }

    #[test]
    fn an_abandoned_file_gets_no_footer() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("run.rrd");
        let (file, sink) = RrdFile::create(&path).expect("create");
        drop(sink);
        file.abandon();
        assert_eq!(std::fs::read(&path).expect("read"), empty_stream(false));
    }

    /// A writer with room for `room` bytes; every write beyond fails as a full disk does.
    struct Cramped {
        room: usize,
    }

    impl std::io::Write for Cramped {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if buf.len() > self.room {
                return Err(std::io::Error::new(
                    std::io::ErrorKind::StorageFull,
                    "no room left",
                ));
            }
            self.room -= buf.len();
            Ok(buf.len())
        }

        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    /// Regression: Rerun's `FileSink` only logs a failed footer write, and the recorder published the file. Room
    /// for the header alone: the body's flush succeeds, and only the footer's write can fail.
    #[test]
    fn a_failed_write_of_the_footer_is_an_error() {
        let room = empty_stream(false).len();
        let mut encoder = Encoder::new_eager(
            CrateVersion::LOCAL,
            EncodingOptions::PROTOBUF_COMPRESSED,
            BufWriter::new(Cramped { room }),
        )
        .expect("encoder");
        encoder.flush_blocking().expect("the header fits");
        let path = Path::new("run.rrd");
        match complete(encoder, path) {
            Err(RecorderError::Io {
                action,
                path: p,
                source,
            }) => {
                assert_eq!(action, "write the recording");
                assert_eq!(p, path);
                assert_eq!(source.kind(), std::io::ErrorKind::StorageFull);
            }
            Err(other) => panic!("expected a write error, got {other:?}"),
            Ok(w) => panic!("the footer was written into {} bytes", w.room),
        }
    }

    /// The same through the whole file sink, on a device that is always full: the header is still buffered when
    /// `finish` runs, so the body's last flush fails.
    #[cfg(target_os = "linux")]
    #[test]
    fn a_failed_write_when_the_file_is_finished_is_an_error() {
        let full = Path::new("/dev/full");
        assert!(full.exists(), "Linux has /dev/full");
        let (file, sink) = RrdFile::create(full).expect("open /dev/full");
        drop(sink);
        match file.finish() {
            Err(RecorderError::Io { action, path, .. }) => {
                assert_eq!(action, "write the recording");
                assert_eq!(path, full);
            }
            other => panic!("expected a write error, got {other:?}"),
        }
    }
}
