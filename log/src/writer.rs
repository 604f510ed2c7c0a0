//! The MCAP log writer shared by `furrow sim` and the logger process.
//!
//! Every channel is protobuf with its `FileDescriptorSet` embedded as the schema, so the
//! `mcap` CLI, Foxglove and the MCAP libraries decode it without Furrow's code. Our own messages'
//! schemas come from `foxglove::Encode` derives, renamed into the `furrow` package
//! ([`crate::schema`]); the views use Foxglove's well-known schemas (`foxglove.PoseInFrame`, …).
//!
//! A log written to a file ([`LogWriter::create`]) is written on a thread of its own: the
//! caller encodes each message straight into a batch buffer, and the thread copies the batches
//! into MCAP chunks and compresses them, so a simulation step pays for its protobuf encoding
//! only. At most [`BATCHES_IN_FLIGHT`] batches of [`BATCH_BYTES`] wait for the thread (the
//! caller waits when they do: memory stays bounded), and [`LogWriter::flush`] and
//! [`LogWriter::finish`] wait until what was written before them is in the file. zstd runs on
//! that one thread: its own worker threads cost a lock per write, more than the compression
//! (`furrow bench sim`, [performance.md](../../docs/performance.md)).

use foxglove::Encode;
use mcap::records::MessageHeader;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;

use crate::error::Error;
use crate::schema::schema_of;

type Result<T> = std::result::Result<T, Error>;

/// An open channel: its id and its next sequence number.
#[derive(Debug, Clone, Copy)]
pub struct Channel {
    id: u16,
    seq: u32,
}

/// A batch is handed to the writing thread once it holds this many bytes.
pub const BATCH_BYTES: usize = 256 << 10;
/// Batches that may wait for the writing thread.
pub const BATCHES_IN_FLIGHT: usize = 4;
/// zstd's fastest level: the one-hour field log is 2.3 % larger than at the default level 3,
/// and written 35 % faster (`furrow bench sim`, full log).
const ZSTD_LEVEL: u32 = 1;
/// A message's header in a batch: channel (2), sequence (4), log time (8), publish time (8),
/// payload length (4), little-endian.
const HEADER_BYTES: usize = 26;

/// Writes one MCAP file.
pub struct LogWriter<W: Write + Seek> {
    sink: Sink<W>,
    buf: Vec<u8>,
}

/// Where the records go: an MCAP writer of this thread, or the writing thread.
enum Sink<W: Write + Seek> {
    Here(Box<mcap::Writer<W>>),
    Thread(Worker),
}

/// The writing thread and the ways to it.
struct Worker {
    ops: SyncSender<Op>,
    /// Batches the thread has written, for reuse.
    spent: Receiver<Vec<u8>>,
    thread: Option<JoinHandle<Result<()>>>,
    /// The file, for errors.
    path: std::path::PathBuf,
    /// Why the thread stopped, once it did: every later call says it again.
    failed: Option<String>,
}

/// What the writing thread is asked to do, in order.
enum Op {
    Batch(Vec<u8>),
    Channel {
        schema: (String, String, Vec<u8>),
        topic: String,
        encoding: String,
        done: SyncSender<u16>,
    },
    Metadata(mcap::records::Metadata),
    Flush(SyncSender<()>),
    Finish,
}

fn options(compress: bool) -> mcap::WriteOptions {
    mcap::WriteOptions::new()
        .profile("")
        .library(format!("furrow {}", env!("CARGO_PKG_VERSION")))
        .compression(if compress {
            Some(mcap::Compression::Zstd)
        } else {
            None
        })
        .compression_threads(0)
        .compression_level(ZSTD_LEVEL)
}

impl LogWriter<BufWriter<File>> {
    /// Creates `path` (replacing it), zstd-compressed chunks when `compress`, written on a
    /// thread of its own (module doc).
    pub fn create(path: &Path, compress: bool) -> Result<Self> {
        let within = |e: Error| Error::Within {
            context: format!("cannot start the MCAP log {}", path.display()),
            inner: Box::new(e),
        };
        let f = File::create(path).map_err(Error::io("create", path))?;
        let w = options(compress)
            .create(BufWriter::with_capacity(1 << 20, f))
            .map_err(|e| within(e.into()))?;
        let (ops, rx) = sync_channel(BATCHES_IN_FLIGHT);
        let (spent_tx, spent) = sync_channel(BATCHES_IN_FLIGHT + 1);
        let file = path.to_path_buf();
        let thread = std::thread::Builder::new()
            .name("mcap-writer".into())
            .spawn(move || write_ops(w, rx, spent_tx, &file))
            .map_err(|e| within(Error::io("start the writing thread of", path)(e)))?;
        Ok(LogWriter {
            sink: Sink::Thread(Worker {
                ops,
                spent,
                thread: Some(thread),
                path: path.to_path_buf(),
                failed: None,
            }),
            buf: Vec::with_capacity(BATCH_BYTES + 4096),
        })
    }
}

/// The writing thread: every op in order, until `Finish` (or the writer is dropped).
fn write_ops<W: Write + Seek>(
    mut w: mcap::Writer<W>,
    ops: Receiver<Op>,
    spent: SyncSender<Vec<u8>>,
    path: &Path,
) -> Result<()> {
    // mcap's `finish` leaves the footer in the buffer; flushed here, its error is seen.
    let close = |mut w: mcap::Writer<W>| -> Result<()> {
        w.finish()?;
        w.into_inner().flush().map_err(Error::io("write", path))
    };
    for op in ops {
        match op {
            Op::Batch(mut b) => {
                let mut at = 0;
                while at + HEADER_BYTES <= b.len() {
                    let h = &b[at..at + HEADER_BYTES];
                    let le = |r: std::ops::Range<usize>| {
                        let mut x = [0u8; 8];
                        x[..r.len()].copy_from_slice(&h[r]);
                        u64::from_le_bytes(x)
                    };
                    let header = MessageHeader {
                        channel_id: le(0..2) as u16,
                        sequence: le(2..6) as u32,
                        log_time: le(6..14),
                        publish_time: le(14..22),
                    };
                    let len = le(22..26) as usize;
                    let data = &b[at + HEADER_BYTES..at + HEADER_BYTES + len];
                    w.write_to_known_channel(&header, data)?;
                    at += HEADER_BYTES + len;
                }
                b.clear();
                // The caller may have stopped taking them back: then the batch is dropped.
                let _ = spent.try_send(b);
            }
            Op::Channel {
                schema: (name, encoding, data),
                topic,
                encoding: message_encoding,
                done,
            } => {
                let sid = w.add_schema(&name, &encoding, &data)?;
                let id = w.add_channel(sid, &topic, &message_encoding, &BTreeMap::new())?;
                let _ = done.send(id);
            }
            Op::Metadata(m) => w.write_metadata(&m)?,
            Op::Flush(done) => {
                w.flush()?;
                let _ = done.send(());
            }
            Op::Finish => return close(w),
        }
    }
    // Dropped without `finish`: close it properly anyway.
    close(w)
}

/// What a panic of the writing thread said.
fn panicked(panic: &Box<dyn std::any::Any + Send>) -> String {
    let what = panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_default();
    format!("its writing thread panicked: {what}")
}

/// An error with its causes (the mcap crate's I/O error says only that there was one).
fn chain(e: &Error) -> String {
    let mut text = e.to_string();
    let mut cause = std::error::Error::source(e);
    while let Some(c) = cause {
        let more = c.to_string();
        if !text.contains(&more) {
            text = format!("{text}: {more}");
        }
        cause = c.source();
    }
    text
}

impl Worker {
    /// Hands `op` to the thread; when the thread has stopped (it failed), its error.
    fn send(&mut self, op: Op) -> Result<()> {
        if self.failed.is_none() && self.ops.send(op).is_ok() {
            return Ok(());
        }
        Err(self.failure())
    }

    /// The error the thread stopped with, the same for every caller.
    fn failure(&mut self) -> Error {
        if self.failed.is_none() {
            self.failed = Some(match self.thread.take().map(JoinHandle::join) {
                Some(Ok(Err(e))) => chain(&e),
                Some(Ok(Ok(()))) => "the log was already finished".into(),
                Some(Err(panic)) => panicked(&panic),
                None => "its writing thread stopped".into(),
            });
        }
        Error::Writer {
            path: self.path.clone(),
            detail: self.failed.clone().unwrap_or_default(),
        }
    }

    /// Waits until the thread is done with everything sent before; its error if it failed.
    fn sync(&mut self) -> Result<()> {
        let (done, wait) = sync_channel(1);
        self.send(Op::Flush(done))?;
        wait.recv().map_err(|_| self.failure())
    }
}

impl<W: Write + Seek> LogWriter<W> {
    /// Starts an MCAP stream on `w`, written by the calling thread.
    pub fn new(w: W, compress: bool) -> Result<Self> {
        Ok(LogWriter {
            sink: Sink::Here(Box::new(options(compress).create(w)?)),
            buf: Vec::with_capacity(4096),
        })
    }

    /// Hands the batch to the writing thread, taking back a spent one to fill next.
    fn send_batch(&mut self) -> Result<()> {
        let Sink::Thread(worker) = &mut self.sink else {
            return Ok(());
        };
        if self.buf.is_empty() {
            return Ok(());
        }
        let next = worker
            .spent
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(BATCH_BYTES + 4096));
        let full = std::mem::replace(&mut self.buf, next);
        worker.send(Op::Batch(full))
    }

    /// Adds a channel on `topic` for messages of type `T`.
    pub fn channel<T: Encode>(&mut self, topic: &str) -> Result<Channel> {
        let (name, encoding, data) = schema_of::<T>(topic)?;
        let id = match &mut self.sink {
            Sink::Here(w) => {
                let sid = w.add_schema(&name, &encoding, &data)?;
                w.add_channel(sid, topic, &T::get_message_encoding(), &BTreeMap::new())?
            }
            Sink::Thread(worker) => {
                let (done, id) = sync_channel(1);
                worker.send(Op::Channel {
                    schema: (name, encoding, data),
                    topic: topic.to_string(),
                    encoding: T::get_message_encoding(),
                    done,
                })?;
                id.recv().map_err(|_| worker.failure())?
            }
        };
        Ok(Channel { id, seq: 0 })
    }

    /// Writes `msg` on `ch` with log time and publish time in ns since the Unix epoch.
    pub fn write<T: Encode>(
        &mut self,
        ch: &mut Channel,
        log_ns: u64,
        publish_ns: u64,
        msg: &T,
    ) -> Result<()>
    where
        T::Error: std::fmt::Display,
    {
        let encode_error = |e: T::Error| Error::Encode {
            what: std::any::type_name::<T>(),
            detail: e.to_string(),
        };
        let header = MessageHeader {
            channel_id: ch.id,
            sequence: ch.seq,
            log_time: log_ns,
            publish_time: publish_ns,
        };
        ch.seq = ch.seq.wrapping_add(1);
        match &mut self.sink {
            Sink::Here(w) => {
                self.buf.clear();
                msg.encode(&mut self.buf).map_err(encode_error)?;
                w.write_to_known_channel(&header, &self.buf)?;
            }
            Sink::Thread(_) => {
                // Header with the length patched in once the payload is encoded behind it.
                let at = self.buf.len();
                self.buf.extend_from_slice(&header.channel_id.to_le_bytes());
                self.buf.extend_from_slice(&header.sequence.to_le_bytes());
                self.buf.extend_from_slice(&log_ns.to_le_bytes());
                self.buf.extend_from_slice(&publish_ns.to_le_bytes());
                self.buf.extend_from_slice(&[0; 4]);
                if let Err(e) = msg.encode(&mut self.buf) {
                    self.buf.truncate(at);
                    return Err(encode_error(e));
                }
                let len = (self.buf.len() - at - HEADER_BYTES) as u32;
                self.buf[at + 22..at + HEADER_BYTES].copy_from_slice(&len.to_le_bytes());
                if self.buf.len() >= BATCH_BYTES {
                    self.send_batch()?;
                }
            }
        }
        Ok(())
    }

    /// Adds a metadata record.
    pub fn metadata(&mut self, name: &str, entries: BTreeMap<String, String>) -> Result<()> {
        let m = mcap::records::Metadata {
            name: name.to_string(),
            metadata: entries,
        };
        self.send_batch()?;
        match &mut self.sink {
            Sink::Here(w) => w.write_metadata(&m)?,
            Sink::Thread(worker) => worker.send(Op::Metadata(m))?,
        }
        Ok(())
    }

    /// Closes the current chunk so it is on disk (the logger does this every half second);
    /// returns once it is.
    pub fn flush(&mut self) -> Result<()> {
        self.send_batch()?;
        match &mut self.sink {
            Sink::Here(w) => w.flush()?,
            Sink::Thread(worker) => worker.sync()?,
        }
        Ok(())
    }

    /// Writes the summary section and the footer; a log made by [`LogWriter::create`] returns
    /// once they are in the file.
    pub fn finish(mut self) -> Result<()> {
        self.send_batch()?;
        match &mut self.sink {
            Sink::Here(w) => {
                w.finish()?;
            }
            Sink::Thread(worker) => {
                worker.send(Op::Finish)?;
                match worker.thread.take().map(JoinHandle::join) {
                    Some(Ok(Ok(()))) => {}
                    Some(Ok(Err(e))) => {
                        worker.failed = Some(chain(&e));
                        return Err(worker.failure());
                    }
                    Some(Err(panic)) => {
                        worker.failed = Some(panicked(&panic));
                        return Err(worker.failure());
                    }
                    None => return Err(worker.failure()),
                }
            }
        }
        Ok(())
    }
}

impl<W: Write + Seek> Drop for LogWriter<W> {
    /// Dropped without [`LogWriter::finish`] (an error on the way): what was written is
    /// still written and the file closed properly, as the MCAP writer does when dropped.
    fn drop(&mut self) {
        if matches!(&self.sink, Sink::Thread(w) if w.thread.is_some()) {
            let _ = self.send_batch();
            if let Sink::Thread(worker) = &mut self.sink {
                let _ = worker.ops.send(Op::Finish);
                if let Some(t) = worker.thread.take() {
                    let _ = t.join();
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use furrow_control::msg::{CommandMsg, PoseMsg};
    use std::io::Cursor;

    /// Writes the same records on `w`: metadata, two channels, messages across many batches
    /// (20 000 poses of ~80 bytes: 6 batches of 256 KiB), a flush in the middle.
    fn write_all<W: Write + Seek>(w: &mut LogWriter<W>) {
        w.metadata("m", BTreeMap::from([("k".into(), "v".into())]))
            .unwrap();
        let mut pose = w.channel::<PoseMsg>("/pose").unwrap();
        let mut cmd = w.channel::<CommandMsg>("/command").unwrap();
        for k in 0..20_000u64 {
            let p = PoseMsg {
                seq: k,
                x: (k as f64 * 0.01).sin(),
                y: k as f64,
                ..Default::default()
            };
            w.write(&mut pose, 1000 + k, 2000 + k, &p).unwrap();
            if k % 3 == 0 {
                let c = CommandMsg {
                    seq: k,
                    v: 0.5,
                    ..Default::default()
                };
                w.write(&mut cmd, 1000 + k, 3000 + k, &c).unwrap();
            }
            if k == 7_000 {
                w.flush().unwrap();
            }
        }
    }

    /// The writing thread writes what the calling thread would, byte for byte: the batches
    /// carry every record, in order, with its channel, sequence and times.
    #[test]
    fn the_writing_thread_writes_the_same_bytes() {
        let dir = std::env::temp_dir().join(format!("furrow-writer-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for compress in [false, true] {
            let path = dir.join(format!("threaded-{compress}.mcap"));
            let mut threaded = LogWriter::create(&path, compress).unwrap();
            write_all(&mut threaded);
            threaded.finish().unwrap();
            let mut here = LogWriter::new(Cursor::new(Vec::new()), compress).unwrap();
            write_all(&mut here);
            let Sink::Here(w) = &mut here.sink else {
                unreachable!()
            };
            w.finish().unwrap();
            let bytes = std::fs::read(&path).unwrap();
            let Sink::Here(w) = std::mem::replace(&mut here.sink, Sink::Thread(dead_worker()))
            else {
                unreachable!()
            };
            let want = (*w).into_inner().into_inner();
            if !compress {
                // Several batches, the last one partial.
                assert!(bytes.len() > 6 * BATCH_BYTES, "{} bytes", bytes.len());
            }
            assert!(bytes == want, "compress {compress}: the files differ");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A worker with no thread, to take a sink's place.
    fn dead_worker() -> Worker {
        let (ops, _) = sync_channel(1);
        let (_, spent) = sync_channel(1);
        Worker {
            ops,
            spent,
            thread: None,
            path: "none".into(),
            failed: None,
        }
    }

    /// A device that takes no byte: the error names the file and the cause, at the first call
    /// that waits for the thread (the first channel: the mcap writer seeks, which writes out
    /// its buffer), and the same at every call after.
    #[test]
    fn a_write_that_fails_is_an_error_of_every_call_after() {
        let mut w = LogWriter::create(Path::new("/dev/full"), true).unwrap();
        let e = w
            .channel::<PoseMsg>("/pose")
            .expect_err("/dev/full takes nothing");
        let e = e.to_string();
        assert!(
            e.starts_with("cannot write the MCAP log /dev/full:") && e.contains("No space left"),
            "{e}"
        );
        let again = w
            .channel::<CommandMsg>("/command")
            .err()
            .map(|e| e.to_string());
        assert_eq!(again.as_deref(), Some(e.as_str()));
        assert_eq!(w.flush().unwrap_err().to_string(), e);
        assert_eq!(w.finish().unwrap_err().to_string(), e);
    }
}
