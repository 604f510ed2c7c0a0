//! The MCAP log writer shared by `furrow sim` and the logger process.
//!
//! Every channel is protobuf with its `FileDescriptorSet` embedded as the schema, so the
//! `mcap` CLI, Foxglove and the MCAP libraries decode it without Furrow's code. Our own messages'
//! schemas come from `foxglove::Encode` derives, renamed into the `furrow` package
//! (`furrow.PoseMsg`); the views use Foxglove's well-known schemas (`foxglove.PoseInFrame`, …).

use anyhow::{Context, Result};
use foxglove::Encode;
use mcap::records::MessageHeader;
use prost::Message as _;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

/// Protobuf package of Furrow's own message schemas.
pub const PACKAGE: &str = "furrow";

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
        let f = File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
        Self::new(BufWriter::with_capacity(1 << 20, f), compress)
            .with_context(|| format!("cannot start the MCAP log {}", path.display()))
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
        let schema = T::get_schema().context("message type has no schema")?;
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
        T::Error: Send + Sync + 'static,
    {
        self.buf.clear();
        msg.encode(&mut self.buf)?;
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

    /// Closes the current chunk so it is on disk (the logger does this at least every second).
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

/// Moves a derive-generated schema (`posemsg.PoseMsg` in file `posemsg.proto`) into the
/// `furrow` package: `furrow.PoseMsg`.
fn rename_package(name: &str, data: &[u8]) -> Result<(String, Vec<u8>)> {
    let mut set = prost_types::FileDescriptorSet::decode(data)
        .context("derived schema is not a FileDescriptorSet")?;
    let short = name.rsplit('.').next().unwrap_or(name).to_string();
    for file in &mut set.file {
        let old = file.package.clone().unwrap_or_default();
        file.package = Some(PACKAGE.to_string());
        file.name = Some(format!(
            "{PACKAGE}/{}.proto",
            file.name
                .as_deref()
                .unwrap_or(&short)
                .trim_end_matches(".proto")
        ));
        for m in &mut file.message_type {
            for f in &mut m.field {
                if let Some(t) = &mut f.type_name {
                    *t = t.replace(&format!(".{old}."), &format!(".{PACKAGE}."));
                }
            }
        }
    }
    Ok((format!("{PACKAGE}.{short}"), set.encode_to_vec()))
}
