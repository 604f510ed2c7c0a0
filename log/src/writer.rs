//! The MCAP log writer shared by `furrow sim` and the logger process.
//!
//! Every channel is protobuf with its `FileDescriptorSet` embedded as the schema, so the
//! `mcap` CLI, Foxglove and the MCAP libraries decode it without Furrow's code. Our own messages'
//! schemas come from `foxglove::Encode` derives, renamed into the `furrow` package
//! ([`crate::schema`]); the views use Foxglove's well-known schemas (`foxglove.PoseInFrame`, …).

use foxglove::Encode;
use mcap::records::MessageHeader;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

use crate::error::Error;
use crate::schema::rename_package;

type Result<T> = std::result::Result<T, Error>;

/// An open channel: its id and its next sequence number.
#[derive(Debug, Clone, Copy)]
pub struct Channel {
    id: u16,
    seq: u32,
}

/// Writes one MCAP file.
pub struct LogWriter<W: Write + Seek> {
    w: mcap::Writer<W>,
    buf: Vec<u8>,
}

impl LogWriter<BufWriter<File>> {
    /// Creates `path` (replacing it), zstd-compressed chunks when `compress`.
    pub fn create(path: &Path, compress: bool) -> Result<Self> {
        let f = File::create(path).map_err(Error::io("create", path))?;
        Self::new(BufWriter::with_capacity(1 << 20, f), compress).map_err(|e| Error::Within {
            context: format!("cannot start the MCAP log {}", path.display()),
            inner: Box::new(e),
        })
    }
}

impl<W: Write + Seek> LogWriter<W> {
    /// Starts an MCAP stream on `w`.
    pub fn new(w: W, compress: bool) -> Result<Self> {
        let opts = mcap::WriteOptions::new()
            .profile("")
            .library(format!("furrow {}", env!("CARGO_PKG_VERSION")))
            .compression(if compress {
                Some(mcap::Compression::Zstd)
            } else {
                None
            });
        Ok(LogWriter {
            w: opts.create(w)?,
            buf: Vec::with_capacity(4096),
        })
    }

    /// Adds a channel on `topic` for messages of type `T`.
    pub fn channel<T: Encode>(&mut self, topic: &str) -> Result<Channel> {
        let schema = T::get_schema().ok_or_else(|| Error::Schema {
            what: topic.to_string(),
            detail: "the message type has no schema".into(),
        })?;
        let (name, data) = if schema.name.starts_with("foxglove.") {
            (schema.name.clone(), schema.data.to_vec())
        } else {
            rename_package(&schema.name, &schema.data)?
        };
        let sid = self.w.add_schema(&name, &schema.encoding, &data)?;
        let id = self
            .w
            .add_channel(sid, topic, &T::get_message_encoding(), &BTreeMap::new())?;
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
        self.buf.clear();
        msg.encode(&mut self.buf).map_err(|e| Error::Encode {
            what: std::any::type_name::<T>(),
            detail: e.to_string(),
        })?;
        let header = MessageHeader {
            channel_id: ch.id,
            sequence: ch.seq,
            log_time: log_ns,
            publish_time: publish_ns,
        };
        ch.seq = ch.seq.wrapping_add(1);
        self.w.write_to_known_channel(&header, &self.buf)?;
        Ok(())
    }

    /// Adds a metadata record.
    pub fn metadata(&mut self, name: &str, entries: BTreeMap<String, String>) -> Result<()> {
        self.w.write_metadata(&mcap::records::Metadata {
            name: name.to_string(),
            metadata: entries,
        })?;
        Ok(())
    }

    /// Closes the current chunk so it is on disk (the logger does this every half second).
    pub fn flush(&mut self) -> Result<()> {
        self.w.flush()?;
        Ok(())
    }

    /// Writes the summary section and the footer.
    pub fn finish(mut self) -> Result<()> {
        self.w.finish()?;
        Ok(())
    }
}
