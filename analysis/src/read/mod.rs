//! MCAP log → one polars `DataFrame` per channel.
//!
//! The file is streamed: [`LinearReader`] is fed 256 KiB at a time and yields whole chunk
//! records, each decompressed and decoded by a second `LinearReader`; only one chunk is in
//! memory besides the growing columns. Messages of a chunk are kept only once the whole chunk
//! has been read and its CRC checked, so a log cut mid-chunk (crash, power loss) is read up to
//! its last complete chunk and reported as [`Truncation`]. Anything else that is wrong (not an
//! MCAP file, CRC mismatch, a message that does not match its schema) is an [`Error::Read`] naming
//! the file. No input panics, and no length read from the file allocates more than the file
//! allows: records are bounded by the file's size, decompressed chunks by 1024 times their
//! compressed size (at least 16 MiB), and the strings inside records by the record
//! ([`lengths`]). `analysis/tests/fuzz_mcap.rs` holds the reader to that.
//!
//! Decoding is driven by each channel's schema: protobuf channels whose schema is a
//! `FileDescriptorSet` (see [`schema`]) are decoded by [`wire`]; channels of other encodings
//! are listed in [`Log::skipped`].
//!
//! A long log need not be held whole: with [`ReadOptions::sink`] each channel's rows are handed
//! on, every field, in batches of about [`BATCH_ROWS`] (cut at chunk boundaries, so a batch never
//! holds a damaged chunk's rows), and with [`ReadOptions::keep`] only the fields asked for stay in the
//! [`Log`]. Memory is then a chunk, a batch per channel and the kept columns.

pub mod columns;
pub mod lengths;
pub mod schema;
pub mod wire;

use columns::{Table, LOG_TIME};
use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use polars::prelude::{DataFrame, IdxCa, IdxSize, PlSmallStr, PolarsResult};
use schema::Layout;
use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

use crate::error::Error;

/// How much of a log that ends early was recovered.
#[derive(Debug, Clone, PartialEq)]
pub struct Truncation {
    /// Why the log is incomplete.
    pub reason: String,
    /// Messages kept (those of complete chunks).
    pub messages: u64,
    /// Complete chunks kept.
    pub chunks: u64,
    /// Log time of the first and last message kept (ns).
    pub first_ns: u64,
    pub last_ns: u64,
    /// Bytes of the file.
    pub file_bytes: u64,
}

impl Truncation {
    /// Recovered time span (s).
    pub fn span_s(&self) -> f64 {
        self.last_ns.saturating_sub(self.first_ns) as f64 * 1e-9
    }

    /// The warning printed for it.
    pub fn warning(&self, path: &Path) -> String {
        format!(
            "{}: {}; recovered {} messages in {} complete chunks, {:.3} s of log time",
            path.display(),
            self.reason,
            self.messages,
            self.chunks,
            self.span_s()
        )
    }
}

/// One decoded channel.
#[derive(Debug, Clone)]
pub struct ChannelTable {
    pub topic: String,
    /// Fully qualified message name (`furrow.PoseMsg`).
    pub schema: String,
    /// `log_time` (u64 ns) then one column per scalar field, named as in the schema.
    pub frame: DataFrame,
    /// Schema fields not decoded (nested, bytes, repeated).
    pub skipped_fields: Vec<String>,
    /// Messages decoded (also when `frame` holds none of its fields).
    pub messages: usize,
    /// Scalar fields of the schema (the columns besides `log_time` the channel has in the file
    /// and in its Parquet table; `frame` holds those [`ReadOptions::keep`] kept).
    pub fields: usize,
}

/// A decoded log.
#[derive(Debug, Clone)]
pub struct Log {
    pub path: PathBuf,
    /// Decoded channels by topic (sorted, so every output lists them in the same order).
    pub channels: BTreeMap<String, ChannelTable>,
    /// Metadata records by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Messages decoded.
    pub messages: u64,
    /// Channels not decoded, as `topic: reason`.
    pub skipped: Vec<String>,
    /// Set when the log ends early (no footer); what was recovered.
    pub truncation: Option<Truncation>,
}

impl Log {
    /// The table of `topic`, if the log has it.
    pub fn channel(&self, topic: &str) -> Option<&DataFrame> {
        self.channels.get(topic).map(|c| &c.frame)
    }
}

/// Options of [`read_log`].
#[derive(Default)]
pub struct ReadOptions<'a> {
    /// Only these topics are decoded (all when `None`).
    pub topics: Option<Vec<String>>,
    /// Called with the number of bytes read so far, for progress bars.
    pub progress: Option<&'a dyn Fn(u64)>,
    /// `(topic, column)` → whether the [`Log`] keeps that column (`log_time` included); every
    /// column when `None`.
    pub keep: Option<&'a Keep>,
    /// Gets every decoded channel's rows, all fields, in batches.
    pub sink: Option<&'a dyn RowSink>,
}

/// [`ReadOptions::keep`]: `(topic, column)` → kept.
pub type Keep = dyn Fn(&str, &str) -> bool;

/// Where [`ReadOptions::sink`] hands the rows: each decoded channel's, in file order, in
/// batches cut at the first chunk boundary past [`BATCH_ROWS`] rows; at the end one last batch
/// per channel, possibly empty, so every channel is seen.
pub trait RowSink {
    /// `rows` of channel `topic`: `log_time`, then every field.
    fn rows(&self, topic: &str, rows: DataFrame) -> Result<(), Error>;
}

/// Rows of a channel gathered before they go to the sink: a Parquet row group's worth.
pub const BATCH_ROWS: usize = 1 << 15;

/// Bytes fed to the reader per read.
const READ_SIZE: usize = 256 * 1024;
/// Largest record or decompressed chunk accepted: guards allocation against corrupt lengths.
/// A record is further bounded by the file's size, and a decompressed chunk by
/// [`MAX_CHUNK_RATIO`] times its compressed size.
const RECORD_LIMIT: usize = 1 << 30;
/// Decompressed-to-compressed ratio beyond which a chunk's stated size is taken as corrupt:
/// logged messages (floats, counters) compress 2–10 times; 1024 leaves room for runs of zeros.
const MAX_CHUNK_RATIO: usize = 1024;
/// Chunks up to this decompressed size are accepted whatever their ratio.
const MIN_CHUNK_LIMIT: usize = 16 << 20;

struct ChannelState {
    topic: String,
    layout: Option<(Layout, wire::Lookup)>,
    /// The rows decoded (since the last batch, when streaming).
    table: Option<Table>,
    /// When streaming: the kept columns' names (`log_time` first, when kept) and their batches
    /// so far, which share their buffers with the batches the sink got.
    kept: Option<(Vec<String>, Vec<DataFrame>)>,
    /// Rows handed on so far.
    messages: usize,
}

impl ChannelState {
    /// Hands the rows decoded since the last batch to the sink, and keeps the kept columns.
    fn flush(&mut self, sink: Option<&dyn RowSink>, path: &Path) -> Result<(), Error> {
        let (Some((layout, _)), Some(table), Some((names, kept))) =
            (&self.layout, &mut self.table, &mut self.kept)
        else {
            return Ok(());
        };
        self.messages += table.len();
        let rows = std::mem::replace(table, Table::new(layout));
        let err = |e: polars::error::PolarsError| Error::Read {
            path: path.to_path_buf(),
            message: format!("channel {}: cannot build its table: {e}", self.topic),
        };
        let frame = rows.into_frame(layout).map_err(err)?;
        if !names.is_empty() {
            kept.push(
                frame
                    .select(names.iter().map(String::as_str))
                    .map_err(err)?,
            );
        }
        match sink {
            None => Ok(()),
            Some(sink) => sink.rows(&self.topic, frame),
        }
    }

    /// The kept batches as one frame (chunked, not copied), sorted by log time.
    fn kept_frame(kept: Vec<DataFrame>, messages: usize) -> PolarsResult<DataFrame> {
        let mut batches = kept.into_iter();
        let Some(mut frame) = batches.next() else {
            return DataFrame::new(messages, Vec::new());
        };
        for b in batches {
            frame.vstack_mut_owned(b)?;
        }
        if let Ok(t) = frame.column(LOG_TIME).and_then(|c| c.u64().cloned()) {
            let t: Vec<u64> = t.into_no_null_iter().collect();
            if !t.windows(2).all(|w| w[0] <= w[1]) {
                let mut order: Vec<IdxSize> = (0..t.len() as IdxSize).collect();
                order.sort_by_key(|&i| t[i as usize]);
                frame = frame.take(&IdxCa::from_vec(PlSmallStr::EMPTY, order))?;
            }
        }
        Ok(frame)
    }
}

struct State<'o> {
    path: PathBuf,
    opts: &'o ReadOptions<'o>,
    schemas: BTreeMap<u16, (String, String, Vec<u8>)>,
    channels: BTreeMap<u16, ChannelState>,
    metadata: BTreeMap<String, BTreeMap<String, String>>,
    skipped: BTreeMap<String, String>,
    messages: u64,
    chunks: u64,
    first_ns: Option<u64>,
    last_ns: u64,
    footer: bool,
    data_end: bool,
}

impl State<'_> {
    /// Rows go on in batches (to the sink, or to be thinned to the kept fields).
    fn streaming(&self) -> bool {
        self.opts.sink.is_some() || self.opts.keep.is_some()
    }

    /// Hands on the channels that have a batch's worth of rows, or all of them at the end.
    fn flush(&mut self, all: bool) -> Result<(), Error> {
        if !self.streaming() {
            return Ok(());
        }
        for c in self.channels.values_mut() {
            if c.table
                .as_ref()
                .is_some_and(|t| all || t.len() >= BATCH_ROWS)
            {
                c.flush(self.opts.sink, &self.path)?;
            }
        }
        Ok(())
    }

    fn err(&self, message: impl Into<String>) -> Error {
        Error::Read {
            path: self.path.clone(),
            message: message.into(),
        }
    }

    fn wanted(&self, topic: &str) -> bool {
        self.opts
            .topics
            .as_ref()
            .is_none_or(|t| t.iter().any(|x| x == topic))
    }

    /// Handles one record outside or inside a chunk.
    fn record(&mut self, rec: Record<'_>, offset: u64) -> Result<(), Error> {
        match rec {
            Record::Schema { header, data } => {
                self.schemas
                    .insert(header.id, (header.name, header.encoding, data.into_owned()));
            }
            Record::Channel(c) => {
                if self.channels.contains_key(&c.id) {
                    return Ok(());
                }
                let mut st = ChannelState {
                    topic: c.topic.clone(),
                    layout: None,
                    table: None,
                    kept: None,
                    messages: 0,
                };
                let taken = self
                    .channels
                    .values()
                    .any(|o| o.topic == c.topic && o.table.is_some());
                if taken {
                    // The first channel of a topic is the topic's table (and Parquet file).
                    self.skipped.insert(
                        c.topic.clone(),
                        "a second channel on the same topic is ignored".into(),
                    );
                } else if self.wanted(&c.topic) {
                    match self.schemas.get(&c.schema_id) {
                        None => {
                            self.skipped.insert(
                                c.topic.clone(),
                                format!("schema id {} not defined before the channel", c.schema_id),
                            );
                        }
                        Some((name, enc, data)) => {
                            if enc != "protobuf" || c.message_encoding != "protobuf" {
                                self.skipped.insert(
                                    c.topic.clone(),
                                    format!(
                                        "{} messages with a {} schema are not decoded (protobuf only)",
                                        c.message_encoding,
                                        if enc.is_empty() { "missing" } else { enc }
                                    ),
                                );
                            } else {
                                let layout = schema::layout(data, name).map_err(|e| {
                                    self.err(format!("channel {} (schema {name}): {e}", c.topic))
                                })?;
                                let lookup = wire::Lookup::new(&layout);
                                st.table = Some(Table::new(&layout));
                                if self.streaming() {
                                    let keep =
                                        |f: &str| self.opts.keep.is_none_or(|k| k(&c.topic, f));
                                    let fields: Vec<String> = layout
                                        .fields
                                        .iter()
                                        .filter(|f| keep(&f.name))
                                        .map(columns::column_name)
                                        .collect();
                                    // The time stays with any field: it is what aligns them.
                                    let mut names = Vec::new();
                                    if keep(LOG_TIME) || !fields.is_empty() {
                                        names.push(LOG_TIME.to_string());
                                    }
                                    names.extend(fields);
                                    st.kept = Some((names, Vec::new()));
                                }
                                st.layout = Some((layout, lookup));
                            }
                        }
                    }
                }
                self.channels.insert(c.id, st);
            }
            Record::Message { header, data } => {
                let st = self
                    .channels
                    .get_mut(&header.channel_id)
                    .ok_or_else(|| Error::Read {
                        path: self.path.clone(),
                        message: format!(
                        "corrupt MCAP near byte {offset}: a message refers to channel {} which \
                         was never defined",
                        header.channel_id
                    ),
                    })?;
                if let (Some((layout, lookup)), Some(table)) = (&st.layout, &mut st.table) {
                    let row = table.len();
                    wire::decode_row(layout, lookup, table, header.log_time, &data).map_err(
                        |e| Error::Read {
                            path: self.path.clone(),
                            message: format!(
                                "channel {} ({}), message {row} (log time {} ns): {e}; the log \
                                 was not written with this schema or is corrupt",
                                st.topic, layout.message, header.log_time
                            ),
                        },
                    )?;
                    self.messages += 1;
                    self.first_ns = Some(
                        self.first_ns
                            .map_or(header.log_time, |f| f.min(header.log_time)),
                    );
                    self.last_ns = self.last_ns.max(header.log_time);
                }
            }
            Record::Metadata(m) => {
                self.metadata.insert(m.name, m.metadata);
            }
            Record::Footer(_) => self.footer = true,
            Record::DataEnd(_) => self.data_end = true,
            _ => {}
        }
        Ok(())
    }

    /// Decodes a whole chunk record; on error nothing of it is kept.
    fn chunk(&mut self, opcode: u8, data: &[u8], offset: u64) -> Result<(), Error> {
        let rows: Vec<(u16, usize)> = self
            .channels
            .iter()
            .filter_map(|(id, c)| c.table.as_ref().map(|t| (*id, t.len())))
            .collect();
        let before = (self.messages, self.first_ns, self.last_ns);
        let result = self.chunk_records(opcode, data, offset);
        if result.is_err() {
            for (id, n) in rows {
                if let Some(t) = self.channels.get_mut(&id).and_then(|c| c.table.as_mut()) {
                    t.truncate(n);
                }
            }
            (self.messages, self.first_ns, self.last_ns) = before;
        } else {
            self.chunks += 1;
        }
        result
    }

    fn chunk_records(&mut self, opcode: u8, data: &[u8], offset: u64) -> Result<(), Error> {
        let mut inner = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_skip_start_magic(true)
                .with_skip_end_magic(true)
                // Check the CRC before decoding, so a damaged chunk is reported as damage,
                // not as a message that does not match its schema.
                .with_prevalidate_chunk_crcs(true)
                .with_record_length_limit(
                    RECORD_LIMIT.min(
                        data.len()
                            .saturating_mul(MAX_CHUNK_RATIO)
                            .max(MIN_CHUNK_LIMIT),
                    ),
                ),
        );
        let mut framed = Vec::with_capacity(9 + data.len());
        framed.push(opcode);
        framed.extend_from_slice(&(data.len() as u64).to_le_bytes());
        framed.extend_from_slice(data);
        let mut fed = 0usize;
        while let Some(ev) = inner.next_event() {
            match ev {
                Err(e) => {
                    return Err(self.err(format!(
                        "corrupt chunk at byte {offset}: {e}; the file is damaged (re-copy it, or \
                         cut it before this byte to keep what precedes)"
                    )))
                }
                Ok(LinearReadEvent::ReadRequest(n)) => {
                    let n = n.min(framed.len() - fed);
                    inner.insert(n).copy_from_slice(&framed[fed..fed + n]);
                    fed += n;
                    inner.notify_read(n);
                }
                Ok(LinearReadEvent::Record { data, opcode }) => {
                    let rec = lengths::parse_record(opcode, data).map_err(|e| {
                        self.err(format!("corrupt record in the chunk at byte {offset}: {e}"))
                    })?;
                    self.record(rec, offset)?;
                }
            }
        }
        Ok(())
    }
}

/// Reads the MCAP log at `path`.
///
/// ```no_run
/// let log = furrow_analysis::read::read_log("out/run.mcap".as_ref(), &Default::default()).unwrap();
/// let pose = log.channel("/pose/truth").unwrap();
/// assert!(pose.column("theta").is_ok());
/// ```
pub fn read_log(path: &Path, opts: &ReadOptions<'_>) -> Result<Log, Error> {
    let mut file = std::fs::File::open(path).map_err(|e| Error::Read {
        path: path.to_path_buf(),
        message: format!("cannot open the log: {e} (check the path)"),
    })?;
    let file_bytes = file.metadata().map(|m| m.len()).unwrap_or(0);
    read_from(&mut file, file_bytes, path, opts)
}

/// As [`read_log`], from `file` of `file_bytes` bytes (the bound of every record length);
/// `path` names it in errors and in the [`Log`].
///
/// ```
/// use furrow_analysis::read::read_from;
/// let e = read_from(&mut &b"not a log"[..], 9, "x.mcap".as_ref(), &Default::default());
/// assert!(e.unwrap_err().to_string().contains("not an MCAP file"));
/// ```
pub fn read_from(
    file: &mut impl Read,
    file_bytes: u64,
    path: &Path,
    opts: &ReadOptions<'_>,
) -> Result<Log, Error> {
    let err = |message: String| Error::Read {
        path: path.to_path_buf(),
        message,
    };
    let mut st = State {
        path: path.to_path_buf(),
        opts,
        schemas: BTreeMap::new(),
        channels: BTreeMap::new(),
        metadata: BTreeMap::new(),
        skipped: BTreeMap::new(),
        messages: 0,
        chunks: 0,
        first_ns: None,
        last_ns: 0,
        footer: false,
        data_end: false,
    };
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_emit_chunks(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            // No record is longer than the file: a corrupt length is refused before anything is
            // allocated for it.
            .with_record_length_limit(match usize::try_from(file_bytes) {
                Ok(n) if n > 0 => RECORD_LIMIT.min(n),
                _ => RECORD_LIMIT,
            }),
    );
    let mut offset = 0u64;
    let mut truncated: Option<String> = None;
    while let Some(ev) = reader.next_event() {
        match ev {
            Ok(LinearReadEvent::ReadRequest(n)) => {
                let n = n.clamp(1, READ_SIZE);
                let got = file
                    .read(reader.insert(n))
                    .map_err(|e| err(format!("read error at byte {offset}: {e}")))?;
                offset += got as u64;
                reader.notify_read(got);
                if let Some(p) = opts.progress {
                    p(offset);
                }
            }
            Ok(LinearReadEvent::Record { data, opcode }) => {
                if opcode == mcap::records::op::CHUNK {
                    // The chunk is copied so the outer reader's buffer can be reused.
                    let data = data.to_vec();
                    st.chunk(opcode, &data, offset)?;
                } else {
                    let rec = lengths::parse_record(opcode, data)
                        .map_err(|e| err(format!("corrupt record near byte {offset}: {e}")))?;
                    st.record(rec, offset)?;
                }
                st.flush(false)?;
            }
            Err(mcap::McapError::UnexpectedEof) => {
                truncated = Some(if st.data_end {
                    "the log ends inside its summary section (all data is there)".to_string()
                } else if offset == file_bytes && file_bytes > 0 {
                    format!(
                        "the log ends at byte {file_bytes} without its summary and footer \
                         (the recording was cut: crash or power loss?)"
                    )
                } else {
                    "the log ends early".to_string()
                });
                break;
            }
            Err(
                mcap::McapError::RecordTooLarge { len, .. } | mcap::McapError::ChunkTooLarge(len),
            ) => {
                // A length beyond the file: the rest cannot be framed, what precedes is kept.
                truncated = Some(format!(
                    "a record near byte {offset} claims {len} bytes, more than the file's \
                     {file_bytes}: the log is damaged or cut there"
                ));
                break;
            }
            Err(mcap::McapError::BadMagic) if offset <= 8 => {
                return Err(err(
                    "not an MCAP file (it does not start with the MCAP magic bytes); give a log \
                     written by `furrow sim`, the logger or another MCAP writer"
                        .to_string(),
                ))
            }
            Err(e) => {
                return Err(err(format!(
                    "corrupt MCAP near byte {offset} of {file_bytes}: {e}; the file is damaged"
                )))
            }
        }
    }
    if offset == 0 {
        return Err(err("the file is empty; not an MCAP log".to_string()));
    }
    st.flush(true)?;
    let truncation = match truncated {
        None => None,
        Some(reason) => {
            if st.messages == 0 {
                return Err(err(format!(
                    "{reason}, and not one complete chunk or message could be recovered"
                )));
            }
            Some(Truncation {
                reason,
                messages: st.messages,
                chunks: st.chunks,
                first_ns: st.first_ns.unwrap_or(0),
                last_ns: st.last_ns,
                file_bytes,
            })
        }
    };
    let mut channels = BTreeMap::new();
    let skipped: Vec<String> = st
        .skipped
        .iter()
        .map(|(t, r)| format!("{t}: {r}"))
        .collect();
    for c in st.channels.into_values() {
        if let (Some((layout, _)), Some(table)) = (c.layout, c.table) {
            let (frame, messages) = match c.kept {
                Some((_, kept)) => (ChannelState::kept_frame(kept, c.messages), c.messages),
                None => {
                    let (n, mut table) = (table.len(), table);
                    table.sort_by_time();
                    (table.into_frame(&layout), n)
                }
            };
            let frame = frame
                .map_err(|e| err(format!("channel {}: cannot build its table: {e}", c.topic)))?;
            channels.insert(
                c.topic.clone(),
                ChannelTable {
                    topic: c.topic,
                    schema: layout.message,
                    frame,
                    skipped_fields: layout.skipped,
                    messages,
                    fields: layout.fields.len(),
                },
            );
        }
    }
    Ok(Log {
        path: path.to_path_buf(),
        channels,
        metadata: st.metadata,
        messages: st.messages,
        skipped,
        truncation,
    })
}
