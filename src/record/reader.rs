//! Reading a recorded run back: typed messages per topic, a summary (`--info`), and damaged files.
//!
//! The reader walks the file record by record from the start (it does not need the summary
//! section), so a file whose recorder was killed, or that was truncated or damaged, reads up to
//! the damage; [`RecordedRun::damage`] says where it stopped and why. A file recorded with another
//! wire schema version is refused by [`RecordedRun::open`].

use super::{KEY_RUN_ID, KEY_SCHEMA_VERSION, META_RUN};
use crate::msgs::{Message, Topic, SCHEMA_VERSION};
use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

const MAGIC: &[u8] = b"\x89MCAP0\r\n";
const OP_CHUNK: u8 = 0x06;

/// Why a recording could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be read.
    #[error("could not read {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file does not start with the MCAP magic.
    #[error("{path} is not an MCAP file (bad magic bytes at the start)")]
    NotMcap {
        /// The file.
        path: PathBuf,
    },
    /// The file has no hemocosim run metadata.
    #[error(
        "{path} is not a hemocosim recording (no '{META_RUN}' metadata with a schema version)"
    )]
    NotHemocosim {
        /// The file.
        path: PathBuf,
    },
    /// The file was recorded with another wire schema version.
    #[error(
        "{path} was recorded with wire schema version {file}, this build reads version {ours}; \
         use the hemocosim version that recorded it"
    )]
    SchemaVersion {
        /// The file.
        path: PathBuf,
        /// The file's version.
        file: u32,
        /// Ours.
        ours: u32,
    },
    /// A message could not be decoded as its type.
    #[error("message {sequence} on {channel} is not a valid {type_name}: {detail}")]
    Decode {
        /// The channel's topic.
        channel: String,
        /// The message's sequence number.
        sequence: u32,
        /// The expected type.
        type_name: &'static str,
        /// The decoder's message.
        detail: String,
    },
}

/// Where and why reading stopped early.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Damage {
    /// Byte offset of the first record that could not be read.
    pub offset: u64,
    /// What was wrong there.
    pub reason: String,
    /// Messages read before the damage.
    pub messages_before: usize,
}

impl fmt::Display for Damage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "stopped at byte {} after {} messages: {}",
            self.offset, self.messages_before, self.reason
        )
    }
}

/// One channel of a recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelRecord {
    /// Channel id in the file.
    pub id: u16,
    /// Topic name, `hemocosim/<run id>/<topic>`.
    pub topic: String,
    /// Message encoding (`json`).
    pub encoding: String,
    /// Schema name (the message type name), empty without a schema.
    pub schema_name: String,
    /// Schema encoding (`jsonschema`).
    pub schema_encoding: String,
}

/// One recorded message, still encoded.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordedMessage {
    /// Channel id.
    pub channel: u16,
    /// Sequence number within the channel.
    pub sequence: u32,
    /// When it was recorded [ns since the Unix epoch].
    pub log_time_ns: u64,
    /// When it was published [ns since the Unix epoch].
    pub publish_time_ns: u64,
    /// The encoded message (JSON).
    pub data: Vec<u8>,
}

/// A decoded message with its times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recorded<M> {
    /// Sequence number within the channel.
    pub sequence: u32,
    /// When it was recorded [ns since the Unix epoch].
    pub log_time_ns: u64,
    /// When it was published [ns since the Unix epoch].
    pub publish_time_ns: u64,
    /// The message.
    pub message: M,
}

/// Everything read from one recording.
#[derive(Debug, Clone, Default)]
pub struct RecordedRun {
    /// The file.
    pub path: PathBuf,
    /// Metadata records: name → key → value.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Channels by id.
    pub channels: BTreeMap<u16, ChannelRecord>,
    /// Messages in file order.
    pub messages: Vec<RecordedMessage>,
    /// Where reading stopped early, if it did.
    pub damage: Option<Damage>,
    schemas: BTreeMap<u16, (String, String)>,
}

/// Per-channel line of the summary.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelInfo {
    /// Topic name.
    pub topic: String,
    /// Schema name.
    pub schema: String,
    /// Message encoding.
    pub encoding: String,
    /// Number of messages read.
    pub count: u64,
    /// Earliest and latest log time [ns since the Unix epoch], if any message.
    pub time_range_ns: Option<(u64, u64)>,
}

/// The `--info` summary of a recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunInfo {
    /// The file.
    pub path: PathBuf,
    /// Wire schema version from the metadata.
    pub schema_version: Option<u32>,
    /// Run id from the metadata.
    pub run_id: Option<String>,
    /// Channels with their counts.
    pub channels: Vec<ChannelInfo>,
    /// Total messages.
    pub messages: u64,
    /// Earliest and latest log time [ns since the Unix epoch].
    pub time_range_ns: Option<(u64, u64)>,
    /// Metadata record names.
    pub metadata: Vec<String>,
    /// Where reading stopped early.
    pub damage: Option<Damage>,
}

impl fmt::Display for RunInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "file:           {}", self.path.display())?;
        let opt = |v: &Option<String>| v.clone().unwrap_or_else(|| "-".into());
        writeln!(f, "run id:         {}", opt(&self.run_id))?;
        writeln!(
            f,
            "schema version: {}",
            opt(&self.schema_version.map(|v| v.to_string()))
        )?;
        writeln!(f, "messages:       {}", self.messages)?;
        if let Some((a, b)) = self.time_range_ns {
            writeln!(
                f,
                "time range:     {a} – {b} ns ({:.6} s)",
                (b - a) as f64 * 1e-9
            )?;
        }
        writeln!(f, "metadata:       {}", self.metadata.join(", "))?;
        writeln!(f, "channels:")?;
        for c in &self.channels {
            writeln!(
                f,
                "  {:<40} {:>8} msgs  {} [{}]",
                c.topic, c.count, c.schema, c.encoding
            )?;
        }
        match &self.damage {
            Some(d) => writeln!(f, "damaged:        {d}"),
            None => writeln!(f, "complete:       yes"),
        }
    }
}

impl RecordedRun {
    /// Reads `path`, refusing files of another wire schema version. A damaged file reads up to
    /// the damage (see [`RecordedRun::damage`]).
    pub fn open(path: impl AsRef<Path>) -> Result<Self, ReadError> {
        let run = Self::open_any_version(path)?;
        match run.schema_version() {
            None => Err(ReadError::NotHemocosim {
                path: run.path.clone(),
            }),
            Some(v) if v != SCHEMA_VERSION => Err(ReadError::SchemaVersion {
                path: run.path.clone(),
                file: v,
                ours: SCHEMA_VERSION,
            }),
            Some(_) => Ok(run),
        }
    }

    /// Reads `path` whatever its schema version (for `--info` of foreign files).
    pub fn open_any_version(path: impl AsRef<Path>) -> Result<Self, ReadError> {
        let path = path.as_ref().to_path_buf();
        let bytes = std::fs::read(&path).map_err(|source| ReadError::Io {
            path: path.clone(),
            source,
        })?;
        Self::from_bytes(&bytes, path)
    }

    /// Reads a recording held in memory; `path` only labels messages.
    pub fn from_bytes(bytes: &[u8], path: PathBuf) -> Result<Self, ReadError> {
        if !bytes.starts_with(MAGIC) {
            return Err(ReadError::NotMcap { path });
        }
        let mut run = RecordedRun {
            path,
            ..Default::default()
        };
        let mut pos = MAGIC.len();
        loop {
            let rest = &bytes[pos..];
            if rest.is_empty() {
                run.stop(
                    pos,
                    "the file ends without a footer (the recorder did not finish)",
                );
                break;
            }
            if rest.len() < 9 {
                run.stop(pos, "the file ends inside a record header");
                break;
            }
            let op = rest[0];
            let mut len8 = [0u8; 8];
            len8.copy_from_slice(&rest[1..9]);
            let len = u64::from_le_bytes(len8);
            let available = (rest.len() - 9) as u64;
            if len > available {
                run.stop(
                    pos,
                    format!(
                        "the file ends inside a {} record ({len} bytes declared, {available} present)",
                        op_name(op)
                    ),
                );
                break;
            }
            let body = &rest[9..9 + len as usize];
            let record = match mcap::read::parse_record(op, body) {
                Ok(r) => r,
                Err(e) => {
                    run.stop(pos, format!("unreadable {} record: {e}", op_name(op)));
                    break;
                }
            };
            match record {
                mcap::records::Record::Chunk { header, data } => {
                    let inner = match mcap::read::ChunkReader::new(header, &data) {
                        Ok(r) => r,
                        Err(e) => {
                            run.stop(pos, format!("damaged chunk: {e}"));
                            break;
                        }
                    };
                    let mut damaged = None;
                    for rec in inner {
                        match rec {
                            Ok(rec) => {
                                run.take(rec);
                            }
                            Err(e) => {
                                damaged = Some(format!("damaged chunk: {e}"));
                                break;
                            }
                        }
                    }
                    if let Some(reason) = damaged {
                        run.stop(pos, reason);
                        break;
                    }
                }
                rec => {
                    if run.take(rec) {
                        break;
                    }
                }
            }
            pos += 9 + len as usize;
        }
        Ok(run)
    }

    fn stop(&mut self, offset: usize, reason: impl Into<String>) {
        self.damage = Some(Damage {
            offset: offset as u64,
            reason: reason.into(),
            messages_before: self.messages.len(),
        });
    }

    /// Takes one record; true at the end of the data section.
    fn take(&mut self, record: mcap::records::Record<'_>) -> bool {
        use mcap::records::Record;
        match record {
            Record::Schema { header, .. } => {
                self.schemas
                    .insert(header.id, (header.name.clone(), header.encoding.clone()));
            }
            Record::Channel(c) => {
                let (schema_name, schema_encoding) =
                    self.schemas.get(&c.schema_id).cloned().unwrap_or_default();
                self.channels.insert(
                    c.id,
                    ChannelRecord {
                        id: c.id,
                        topic: c.topic,
                        encoding: c.message_encoding,
                        schema_name,
                        schema_encoding,
                    },
                );
            }
            Record::Message { header, data } => self.messages.push(RecordedMessage {
                channel: header.channel_id,
                sequence: header.sequence,
                log_time_ns: header.log_time,
                publish_time_ns: header.publish_time,
                data: data.into_owned(),
            }),
            Record::Metadata(m) => {
                self.metadata.insert(m.name, m.metadata);
            }
            Record::DataEnd(_) | Record::Footer(_) => return true,
            _ => {}
        }
        false
    }

    /// Where reading stopped early: `None` for a complete file.
    pub fn damage(&self) -> Option<&Damage> {
        self.damage.as_ref()
    }

    /// The wire schema version recorded in the metadata.
    pub fn schema_version(&self) -> Option<u32> {
        self.metadata
            .get(META_RUN)?
            .get(KEY_SCHEMA_VERSION)?
            .parse()
            .ok()
    }

    /// The run id recorded in the metadata.
    pub fn run_id(&self) -> Option<&str> {
        self.metadata.get(META_RUN)?.get(KEY_RUN_ID).map(|s| &**s)
    }

    /// The channel of `topic`, if the file has one.
    pub fn channel_of(&self, topic: Topic) -> Option<&ChannelRecord> {
        let suffix = format!("/{}", topic.name());
        self.channels.values().find(|c| c.topic.ends_with(&suffix))
    }

    /// The messages of type `M` (on the channel whose schema is `M::TYPE_NAME`), decoded, in
    /// file order.
    pub fn messages<M: Message>(
        &self,
    ) -> impl Iterator<Item = Result<Recorded<M>, ReadError>> + '_ {
        let channel = self
            .channels
            .values()
            .find(|c| c.schema_name == M::TYPE_NAME);
        let id = channel.map(|c| c.id);
        let topic = channel.map(|c| c.topic.clone()).unwrap_or_default();
        self.messages
            .iter()
            .filter(move |m| Some(m.channel) == id)
            .map(move |m| {
                serde_json::from_slice::<M>(&m.data)
                    .map(|message| Recorded {
                        sequence: m.sequence,
                        log_time_ns: m.log_time_ns,
                        publish_time_ns: m.publish_time_ns,
                        message,
                    })
                    .map_err(|e| ReadError::Decode {
                        channel: topic.clone(),
                        sequence: m.sequence,
                        type_name: M::TYPE_NAME,
                        detail: e.to_string(),
                    })
            })
    }

    /// The summary: channels, schemas, counts, time range, damage.
    pub fn info(&self) -> RunInfo {
        let mut channels = Vec::new();
        let mut all: Option<(u64, u64)> = None;
        let widen = |r: &mut Option<(u64, u64)>, t: u64| {
            *r = Some(match *r {
                None => (t, t),
                Some((a, b)) => (a.min(t), b.max(t)),
            })
        };
        for c in self.channels.values() {
            let mut range = None;
            let mut count = 0;
            for m in self.messages.iter().filter(|m| m.channel == c.id) {
                count += 1;
                widen(&mut range, m.log_time_ns);
                widen(&mut all, m.log_time_ns);
            }
            channels.push(ChannelInfo {
                topic: c.topic.clone(),
                schema: c.schema_name.clone(),
                encoding: c.encoding.clone(),
                count,
                time_range_ns: range,
            });
        }
        RunInfo {
            path: self.path.clone(),
            schema_version: self.schema_version(),
            run_id: self.run_id().map(str::to_string),
            channels,
            messages: self.messages.len() as u64,
            time_range_ns: all,
            metadata: self.metadata.keys().cloned().collect(),
            damage: self.damage.clone(),
        }
    }
}

fn op_name(op: u8) -> &'static str {
    match op {
        0x01 => "header",
        0x02 => "footer",
        0x03 => "schema",
        0x04 => "channel",
        0x05 => "message",
        OP_CHUNK => "chunk",
        0x07 => "message index",
        0x08 => "chunk index",
        0x09 => "attachment",
        0x0A => "attachment index",
        0x0B => "statistics",
        0x0C => "metadata",
        0x0D => "metadata index",
        0x0E => "summary offset",
        0x0F => "data end",
        _ => "unknown",
    }
}
