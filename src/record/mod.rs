//! Recording a coupled run to MCAP, and reading it back.
//!
//! One file per run. Its layout:
//! - one channel per [`Topic`], named like the bus topic, `hemocosim/<run id>/<topic>`, with
//!   message encoding `json` and channel metadata `type_name`;
//! - one `jsonschema` schema per message type, named [`Message::TYPE_NAME`]
//!   (e.g. `hemocosim::InterfaceState`), holding [`json_schema`](crate::msgs::json_schema);
//! - metadata record [`META_RUN`] (`hemocosim`) with the keys `schema_version`, `run_id`,
//!   `hemocosim_version`, `created_unix_ns`, written first so that a truncated file still
//!   carries it; metadata record [`META_CONFIG`] (`run_config`) with the run configuration;
//! - messages with `log_time` (when recorded) and `publish_time` (when sent), in ns since the
//!   Unix epoch, in zstd-compressed chunks.
//!
//! The [`Recorder`] closes the open chunk at least every [`RecorderOptions::flush_interval`]
//! (1 s by default), so a killed recorder loses at most that much, and finalises the file (summary,
//! footer) on [`Recorder::finish`] or on drop. The [`reader`] reads files, whole or damaged; [`replay`]
//! republishes them on the bus with the recorded timing, or exports them as CSV.

use crate::msgs::{Message, RunId, Topic, Topics, SCHEMA_VERSION};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

pub mod reader;
mod recording_link;
pub mod replay;

pub use reader::{
    ChannelInfo, ChannelRecord, Damage, ReadError, Recorded, RecordedMessage, RecordedRun, RunInfo,
};
pub use recording_link::{finish_shared, RecordingLink, SharedRecorder};

/// Name of the metadata record that describes the run and the wire contract.
pub const META_RUN: &str = "hemocosim";
/// Name of the metadata record that holds the run configuration.
pub const META_CONFIG: &str = "run_config";
/// Key of the wire schema version in [`META_RUN`].
pub const KEY_SCHEMA_VERSION: &str = "schema_version";
/// Key of the run id in [`META_RUN`].
pub const KEY_RUN_ID: &str = "run_id";
/// MCAP profile written into the header.
pub const PROFILE: &str = "hemocosim";

/// Why recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file could not be created or written.
    #[error("could not {op} the recording {path}: {source}")]
    Io {
        /// What we were doing.
        op: &'static str,
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The MCAP writer refused.
    #[error("MCAP writer error while {op} in {path}: {source}")]
    Mcap {
        /// What we were doing.
        op: &'static str,
        /// The file.
        path: PathBuf,
        /// The writer's error.
        source: mcap::McapError,
    },
    /// A message could not be encoded as JSON.
    #[error("could not encode a {type_name} message as JSON: {source}")]
    Encode {
        /// The message type.
        type_name: &'static str,
        /// The encoder's error.
        source: serde_json::Error,
    },
    /// The recorder was used after it was finished.
    #[error("the recording {0} is already finished")]
    Finished(PathBuf),
    /// An option is out of range.
    #[error("recorder option {field}: {why}")]
    Invalid {
        /// The option.
        field: &'static str,
        /// The broken constraint.
        why: String,
    },
}

/// Recorder settings.
#[derive(Debug, Clone, PartialEq)]
pub struct RecorderOptions {
    /// Longest time a recorded message stays in an open chunk [s]: a killed recorder loses at
    /// most about this much. Range 0.01–60 s; default 1 s.
    pub flush_interval: Duration,
    /// zstd compression level, 1 (fast) to 19 (small); default 3.
    pub compression_level: u32,
    /// Chunk size that closes a chunk early [bytes], at least 4096; default 1 MiB.
    pub chunk_size: u64,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        Self {
            flush_interval: Duration::from_secs(1),
            compression_level: 3,
            chunk_size: 1 << 20,
        }
    }
}

impl RecorderOptions {
    /// Checks every field; the error names the field and the broken constraint.
    pub fn validate(&self) -> Result<(), RecordError> {
        let secs = self.flush_interval.as_secs_f64();
        if !(0.01..=60.0).contains(&secs) {
            return Err(RecordError::Invalid {
                field: "flush_interval",
                why: format!("must be 0.01 to 60 s, got {secs} s"),
            });
        }
        if !(1..=19).contains(&self.compression_level) {
            return Err(RecordError::Invalid {
                field: "compression_level",
                why: format!("must be 1 to 19, got {}", self.compression_level),
            });
        }
        if self.chunk_size < 4096 {
            return Err(RecordError::Invalid {
                field: "chunk_size",
                why: format!("must be at least 4096 bytes, got {}", self.chunk_size),
            });
        }
        Ok(())
    }
}

/// What a finished recording holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordSummary {
    /// The file.
    pub path: PathBuf,
    /// Messages per topic, in [`Topic::ALL`] order.
    pub counts: [u64; Topic::ALL.len()],
}

/// Writes one run to one MCAP file.
pub struct Recorder {
    path: PathBuf,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    channels: [u16; Topic::ALL.len()],
    counts: [u64; Topic::ALL.len()],
    flush_interval: Duration,
    last_flush: Instant,
    buf: Vec<u8>,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("path", &self.path)
            .field("open", &self.writer.is_some())
            .field("counts", &self.counts)
            .finish()
    }
}

impl Recorder {
    /// Creates `path` (replacing it) for run `run_id`, with the run metadata, the run
    /// configuration `config` (key → value, e.g. `scenario` → the TOML text), every schema and
    /// one channel per topic.
    pub fn create(
        path: impl AsRef<Path>,
        run_id: &RunId,
        config: &BTreeMap<String, String>,
        options: &RecorderOptions,
    ) -> Result<Self, RecordError> {
        options.validate()?;
        let path = path.as_ref().to_path_buf();
        let file = File::create(&path).map_err(|source| RecordError::Io {
            op: "create",
            path: path.clone(),
            source,
        })?;
        let mcap_err = |op, path: &Path| {
            let path = path.to_path_buf();
            move |source| RecordError::Mcap { op, path, source }
        };
        let mut writer = mcap::WriteOptions::new()
            .profile(PROFILE)
            .library(concat!("hemocosim ", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(options.compression_level)
            .compression_threads(0)
            .chunk_size(Some(options.chunk_size))
            .create(BufWriter::new(file))
            .map_err(mcap_err("writing the header", &path))?;

        let run_meta = BTreeMap::from([
            (KEY_SCHEMA_VERSION.to_string(), SCHEMA_VERSION.to_string()),
            (KEY_RUN_ID.to_string(), run_id.to_string()),
            (
                "hemocosim_version".to_string(),
                env!("CARGO_PKG_VERSION").to_string(),
            ),
            (
                "created_unix_ns".to_string(),
                crate::transport::unix_now_ns().to_string(),
            ),
        ]);
        writer
            .write_metadata(&mcap::records::Metadata {
                name: META_RUN.into(),
                metadata: run_meta,
            })
            .map_err(mcap_err("writing the run metadata", &path))?;
        writer
            .write_metadata(&mcap::records::Metadata {
                name: META_CONFIG.into(),
                metadata: config.clone(),
            })
            .map_err(mcap_err("writing the run configuration", &path))?;

        let topics = Topics::new(run_id);
        let mut channels = [0u16; Topic::ALL.len()];
        for (type_name, topic, schema) in crate::msgs::all_schemas() {
            let data = serde_json::to_vec(&schema)
                .map_err(|source| RecordError::Encode { type_name, source })?;
            let schema_id = writer
                .add_schema(type_name, "jsonschema", &data)
                .map_err(mcap_err("adding a schema", &path))?;
            let meta = BTreeMap::from([("type_name".to_string(), type_name.to_string())]);
            channels[crate::transport::topic_index(topic)] = writer
                .add_channel(schema_id, &topics.name(topic), "json", &meta)
                .map_err(mcap_err("adding a channel", &path))?;
        }
        writer
            .flush()
            .map_err(mcap_err("flushing the file start", &path))?;
        Ok(Self {
            path,
            writer: Some(writer),
            channels,
            counts: [0; Topic::ALL.len()],
            flush_interval: options.flush_interval,
            last_flush: Instant::now(),
            buf: Vec::with_capacity(512),
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Records `msg`, received or sent now, published at `publish_time_ns` (ns since the Unix
    /// epoch; pass the send time for a received message, now for a sent one).
    pub fn record<M: Message>(&mut self, msg: &M, publish_time_ns: u64) -> Result<(), RecordError> {
        self.record_at(msg, crate::transport::unix_now_ns(), publish_time_ns)
    }

    /// Records `msg` with explicit log and publish times [ns since the Unix epoch].
    pub fn record_at<M: Message>(
        &mut self,
        msg: &M,
        log_time_ns: u64,
        publish_time_ns: u64,
    ) -> Result<(), RecordError> {
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, msg).map_err(|source| RecordError::Encode {
            type_name: M::TYPE_NAME,
            source,
        })?;
        let i = crate::transport::topic_index(M::TOPIC);
        let writer = self
            .writer
            .as_mut()
            .ok_or_else(|| RecordError::Finished(self.path.clone()))?;
        let header = mcap::records::MessageHeader {
            channel_id: self.channels[i],
            sequence: self.counts[i] as u32,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        writer
            .write_to_known_channel(&header, &self.buf)
            .map_err(|source| RecordError::Mcap {
                op: "writing a message",
                path: self.path.clone(),
                source,
            })?;
        self.counts[i] += 1;
        self.tick()
    }

    /// Closes the open chunk if it is older than the flush interval. Call it now and then when
    /// no messages flow, so that the last ones reach the disk.
    pub fn tick(&mut self) -> Result<(), RecordError> {
        if self.last_flush.elapsed() >= self.flush_interval {
            self.flush()?;
        }
        Ok(())
    }

    /// Closes the open chunk and hands the bytes to the operating system now.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        let writer = self
            .writer
            .as_mut()
            .ok_or_else(|| RecordError::Finished(self.path.clone()))?;
        writer.flush().map_err(|source| RecordError::Mcap {
            op: "flushing",
            path: self.path.clone(),
            source,
        })?;
        self.last_flush = Instant::now();
        Ok(())
    }

    /// Messages recorded so far per topic, in [`Topic::ALL`] order.
    pub fn counts(&self) -> [u64; Topic::ALL.len()] {
        self.counts
    }

    /// Messages recorded so far on `topic`.
    pub fn count(&self, topic: Topic) -> u64 {
        self.counts[crate::transport::topic_index(topic)]
    }

    /// Writes the summary and footer and closes the file.
    pub fn finish(mut self) -> Result<RecordSummary, RecordError> {
        self.finish_in_place()
    }

    fn finish_in_place(&mut self) -> Result<RecordSummary, RecordError> {
        let mut writer = self
            .writer
            .take()
            .ok_or_else(|| RecordError::Finished(self.path.clone()))?;
        let result = writer.finish().map(|_| ());
        let inner = writer.into_inner();
        result.map_err(|source| RecordError::Mcap {
            op: "finishing",
            path: self.path.clone(),
            source,
        })?;
        inner
            .into_inner()
            .map_err(|e| RecordError::Io {
                op: "flush",
                path: self.path.clone(),
                source: e.into_error(),
            })?
            .sync_all()
            .map_err(|source| RecordError::Io {
                op: "sync",
                path: self.path.clone(),
                source,
            })?;
        Ok(RecordSummary {
            path: self.path.clone(),
            counts: self.counts,
        })
    }
}

impl Drop for Recorder {
    /// Finalises the file on every path out, including errors and unwinding panics.
    fn drop(&mut self) {
        if self.writer.is_some() {
            if let Err(e) = self.finish_in_place() {
                tracing::error!("{e}");
            }
        }
    }
}
