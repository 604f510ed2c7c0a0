//! A rosbag2 bag: a directory with one MCAP file (profile `ros2`, `ros2msg` schemas, `cdr`
//! messages, each channel's `offered_qos_profiles`, zstd chunks, a summary with statistics)
//! and the `metadata.yaml` that `ros2 bag` and rosbag2 readers open it by.
//!
//! The bag is written into a directory beside its destination and renamed into place once
//! complete, so a failed export leaves nothing that looks like a bag.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use furrow_log::ros2::definitions::RosType;

use crate::error::Error;

/// The QoS a topic was offered with, as rosbag2 records it (Humble's numeric form).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    /// Late subscribers get nothing sent before they came (every topic but `/tf_static`).
    Volatile,
    /// Late subscribers get the last message (`/tf_static`).
    TransientLocal,
}

/// `offered_qos_profiles` of a reliable topic with `durability`, history and depth as
/// recorded by rosbag2 (unknown history, depth 0; "infinite" durations).
fn qos_yaml(durability: Durability) -> String {
    let durability = match durability {
        Durability::TransientLocal => 1,
        Durability::Volatile => 2,
    };
    let infinite = "\n    sec: 9223372036\n    nsec: 854775807";
    format!(
        "- history: 3\n  depth: 0\n  reliability: 1\n  durability: {durability}\n  \
         deadline:{infinite}\n  lifespan:{infinite}\n  liveliness: 1\n  \
         liveliness_lease_duration:{infinite}\n  avoid_ros_namespace_conventions: false"
    )
}

struct Topic {
    name: String,
    ty: &'static RosType,
    qos: String,
    channel: u16,
    messages: u64,
}

/// A bag being written.
pub struct BagWriter {
    dir: PathBuf,
    staging: PathBuf,
    file_name: String,
    mcap: mcap::Writer<BufWriter<File>>,
    schemas: BTreeMap<&'static str, u16>,
    topics: Vec<Topic>,
    first_ns: Option<u64>,
    last_ns: u64,
    seq: u32,
}

fn output(what: &str, path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Output(format!("{}: cannot {what}: {e}", path.display()))
}

impl BagWriter {
    /// A bag that will be `dir`, which must not exist yet (nothing is overwritten).
    pub fn create(dir: &Path) -> Result<Self, Error> {
        if dir.exists() {
            return Err(Error::Usage(format!(
                "{} already exists; remove it or choose another --out",
                dir.display()
            )));
        }
        let name = dir
            .file_name()
            .and_then(|n| n.to_str())
            .filter(|n| !n.is_empty() && *n != "." && *n != "..")
            .ok_or_else(|| {
                Error::Usage(format!(
                    "{}: a bag needs a directory name of UTF-8 characters (--out)",
                    dir.display()
                ))
            })?
            .to_string();
        let parent = dir.parent().filter(|p| !p.as_os_str().is_empty());
        let parent = parent.unwrap_or(Path::new("."));
        std::fs::create_dir_all(parent).map_err(|e| output("create the directory", parent, e))?;
        let staging = parent.join(format!(".{name}.partial-{}", std::process::id()));
        // A staging directory of this process's id is its own, left by a crash of an earlier
        // process with the same id.
        let _ = std::fs::remove_dir_all(&staging);
        std::fs::create_dir(&staging).map_err(|e| output("create the directory", &staging, e))?;
        let file_name = format!("{name}_0.mcap");
        let path = staging.join(&file_name);
        let file = File::create(&path).map_err(|e| output("create", &path, e))?;
        let mcap = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("furrow ", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            .create(BufWriter::new(file))
            .map_err(|e| output("start", &path, e))?;
        Ok(BagWriter {
            dir: dir.to_path_buf(),
            staging,
            file_name,
            mcap,
            schemas: BTreeMap::new(),
            topics: Vec::new(),
            first_ns: None,
            last_ns: 0,
            seq: 0,
        })
    }

    fn path(&self) -> PathBuf {
        self.staging.join(&self.file_name)
    }

    /// Adds topic `name` of type `ty`; its index for [`BagWriter::write`].
    pub fn topic(
        &mut self,
        name: &str,
        ty: &'static RosType,
        durability: Durability,
    ) -> Result<usize, Error> {
        let path = self.path();
        let schema = match self.schemas.get(ty.name) {
            Some(&id) => id,
            None => {
                let id = self
                    .mcap
                    .add_schema(ty.name, "ros2msg", ty.schema().as_bytes())
                    .map_err(|e| output("write a schema to", &path, e))?;
                self.schemas.insert(ty.name, id);
                id
            }
        };
        let qos = qos_yaml(durability);
        let metadata = BTreeMap::from([("offered_qos_profiles".to_string(), qos.clone())]);
        let channel = self
            .mcap
            .add_channel(schema, name, "cdr", &metadata)
            .map_err(|e| output("write a channel to", &path, e))?;
        self.topics.push(Topic {
            name: name.into(),
            ty,
            qos,
            channel,
            messages: 0,
        });
        Ok(self.topics.len() - 1)
    }

    /// Writes one CDR `payload` on topic `topic` (an index from [`BagWriter::topic`]),
    /// received at `log_ns`.
    pub fn write(&mut self, topic: usize, log_ns: u64, payload: &[u8]) -> Result<(), Error> {
        let t = &mut self.topics[topic];
        t.messages += 1;
        let header = mcap::records::MessageHeader {
            channel_id: t.channel,
            sequence: self.seq,
            log_time: log_ns,
            publish_time: log_ns,
        };
        self.seq = self.seq.wrapping_add(1);
        self.first_ns = Some(self.first_ns.map_or(log_ns, |f| f.min(log_ns)));
        self.last_ns = self.last_ns.max(log_ns);
        let path = self.path();
        self.mcap
            .write_to_known_channel(&header, payload)
            .map_err(|e| output("write a message to", &path, e))
    }

    /// Messages written on each topic, in the order the topics were added.
    pub fn counts(&self) -> Vec<(String, &'static str, u64)> {
        self.topics
            .iter()
            .map(|t| (t.name.clone(), t.ty.name, t.messages))
            .collect()
    }

    /// Ends the MCAP file, writes `metadata.yaml` and moves the bag into place.
    pub fn finish(mut self) -> Result<PathBuf, Error> {
        let path = self.path();
        self.mcap.finish().map_err(|e| output("finish", &path, e))?;
        let yaml = self.metadata_yaml();
        let meta = self.staging.join("metadata.yaml");
        std::fs::write(&meta, yaml).map_err(|e| output("write", &meta, e))?;
        std::fs::rename(&self.staging, &self.dir)
            .map_err(|e| output("move the bag into place at", &self.dir, e))?;
        Ok(self.dir.clone())
    }

    /// rosbag2's metadata, version 5 (the one with per-file entries, as Humble writes it).
    fn metadata_yaml(&self) -> String {
        let start = self.first_ns.unwrap_or(0);
        let duration = self.last_ns.saturating_sub(start);
        let total: u64 = self.topics.iter().map(|t| t.messages).sum();
        let mut y = String::from("rosbag2_bagfile_information:\n  version: 5\n");
        y += "  storage_identifier: mcap\n";
        y += &format!("  duration:\n    nanoseconds: {duration}\n");
        y += &format!("  starting_time:\n    nanoseconds_since_epoch: {start}\n");
        y += &format!("  message_count: {total}\n  topics_with_message_count:\n");
        for t in &self.topics {
            y += &format!(
                "    - topic_metadata:\n        name: {}\n        type: {}\n        \
                 serialization_format: cdr\n        offered_qos_profiles: {}\n      \
                 message_count: {}\n",
                t.name,
                t.ty.name,
                yaml_quoted(&t.qos),
                t.messages
            );
        }
        y += "  compression_format: \"\"\n  compression_mode: \"\"\n";
        y += &format!("  relative_file_paths:\n    - {}\n", self.file_name);
        y += &format!(
            "  files:\n    - path: {}\n      starting_time:\n        nanoseconds_since_epoch: \
             {start}\n      duration:\n        nanoseconds: {duration}\n      message_count: \
             {total}\n",
            self.file_name
        );
        y
    }
}

impl Drop for BagWriter {
    /// A bag not finished (an error on the way) leaves no staging directory behind; after
    /// [`BagWriter::finish`] it is gone already.
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.staging);
    }
}

/// `s` as a YAML double-quoted scalar.
fn yaml_quoted(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 8);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}
