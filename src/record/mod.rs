//! MCAP recorder: the only module that writes MCAP (a sink).
//!
//! Role: writes ROS 2 messages into an MCAP file laid out the way rosbag2's MCAP storage plugin
//! (Jazzy) writes it, so that `ros2 bag`, `rosbags` and the Python `mcap-ros2-support` reader take
//! it as a real rosbag2 bag: header profile `ros2`; one Schema per type (name = type name,
//! encoding `ros2msg`, data = the full definition with its dependencies); one Channel per topic
//! (message encoding `cdr`, metadata `offered_qos_profiles` as the YAML text rosbag2 writes);
//! messages with log time = receive time and publish time = header stamp, both in ns since the
//! epoch; chunks with CRCs, uncompressed in a replay's run.mcap and zstd in simulated bags
//! ([`RUN_COMPRESSION`], [`SIM_COMPRESSION`]); and, at [`Recorder::finish`], rosbag2's `rosbag2`
//! Metadata record whose `serialized_metadata` is the bag's `metadata.yaml` content (version 9).
//! [`rotate`] splits a long recording into such files inside a rosbag2 bag directory.

pub mod rotate;

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use serde::Serialize;

use crate::msg::{self, MsgError, RosMessage};

/// Errors of recording; every message names the file and, where there is one, the topic.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{path}: cannot create the recording: {source}")]
    Create {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: topic {topic}: MCAP write failed: {source}")]
    Mcap {
        path: PathBuf,
        topic: String,
        source: mcap::McapError,
    },
    #[error("{path}: topic {topic}: cannot encode the message: {source}")]
    Encode {
        path: PathBuf,
        topic: String,
        source: MsgError,
    },
    #[error("{path}: topic {topic} was registered with type {registered}, not {requested}")]
    TypeMismatch {
        path: PathBuf,
        topic: String,
        registered: String,
        requested: String,
    },
    #[error("{path}: topic {topic}: QoS must be set before the first message on the topic")]
    QosTooLate { path: PathBuf, topic: String },
    #[error("{path}: cannot create the bag directory: {reason}")]
    Directory { path: PathBuf, reason: String },
    #[error("{path}: cannot write the bag metadata: {source}")]
    Metadata {
        path: PathBuf,
        source: std::io::Error,
    },
}

pub type Result<T> = std::result::Result<T, RecordError>;

/// `rmw` history policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum History {
    KeepLast,
    KeepAll,
}

/// `rmw` reliability policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reliability {
    Reliable,
    BestEffort,
}

/// `rmw` durability policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    Volatile,
    TransientLocal,
}

/// The offered QoS profile of a recorded topic (what rosbag2 stores per channel). Deadline,
/// lifespan and liveliness lease are always "infinite" and liveliness `automatic`, which is what
/// rclcpp publishers offer unless told otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QosProfile {
    pub history: History,
    /// Queue depth for `KeepLast`.
    pub depth: u32,
    pub reliability: Reliability,
    pub durability: Durability,
}

impl Default for QosProfile {
    /// rclcpp's default publisher profile: keep last 10, reliable, volatile.
    fn default() -> Self {
        QosProfile {
            history: History::KeepLast,
            depth: 10,
            reliability: Reliability::Reliable,
            durability: Durability::Volatile,
        }
    }
}

/// `RMW_DURATION_INFINITE` as rosbag2 prints it (seconds and nanoseconds of `i64::MAX` ns).
const INFINITE_SEC: u64 = 9_223_372_036;
const INFINITE_NSEC: u64 = 854_775_807;

impl QosProfile {
    /// The `offered_qos_profiles` text rosbag2 (metadata version 9, Jazzy) writes for a topic
    /// with one publisher offering this profile: a YAML list with one map, as yaml-cpp dumps it.
    pub fn to_rosbag2_yaml(&self) -> String {
        let history = match self.history {
            History::KeepLast => "keep_last",
            History::KeepAll => "keep_all",
        };
        let reliability = match self.reliability {
            Reliability::Reliable => "reliable",
            Reliability::BestEffort => "best_effort",
        };
        let durability = match self.durability {
            Durability::Volatile => "volatile",
            Durability::TransientLocal => "transient_local",
        };
        let inf = format!("    sec: {INFINITE_SEC}\n    nsec: {INFINITE_NSEC}");
        format!(
            "- history: {history}\n  depth: {}\n  reliability: {reliability}\n  \
             durability: {durability}\n  deadline:\n{inf}\n  lifespan:\n{inf}\n  \
             liveliness: automatic\n  liveliness_lease_duration:\n{inf}\n  \
             avoid_ros_namespace_conventions: false",
            self.depth
        )
    }
}

/// rosbag2's default MCAP chunk size (`mcap::McapWriterOptions::chunkSize`, 768 KiB).
const CHUNK_SIZE: u64 = 768 * 1024;

/// Chunk compression of `corrmon replay`'s run.mcap: none. The payload is mostly accelerometer
/// samples, noise-like floats: on the 3-minute benchmark bag zstd level 1 saved 9 % of the file
/// size (28.2 vs 31.0 MB) and lz4 2 %, for 7–12 % of the replay's wall time on two cores
/// (benches/replay_bench.sh); on a train the CPU is worth more than the disk. Chunks still
/// carry CRCs.
pub const RUN_COMPRESSION: Option<mcap::Compression> = None;

/// Chunk compression of simulated bags: zstd, as rosbag2's MCAP storage plugin records by
/// default, so that a simulated bag is read as a recorded one is.
pub const SIM_COMPRESSION: Option<mcap::Compression> = Some(mcap::Compression::Zstd);

/// zstd level where zstd is used: 1 (zstd's fastest standard level), not the default 3; the
/// noisy samples compress about equally at both.
const ZSTD_LEVEL: u32 = 1;

struct ChannelInfo {
    id: u16,
    type_name: String,
    qos: QosProfile,
    sequence: u32,
    count: u64,
}

/// The recording's file behind its write buffer, counting the bytes the MCAP writer has produced
/// (the file's length once the buffer is flushed), so that a caller can split by size without a
/// system call per message.
struct CountingFile {
    inner: BufWriter<File>,
    pos: u64,
    /// The furthest position written, shared with the [`Recorder`] (the MCAP writer owns this).
    len: Arc<AtomicU64>,
}

impl Write for CountingFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.pos += n as u64;
        self.len.fetch_max(self.pos, Ordering::Relaxed);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

impl Seek for CountingFile {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.pos = self.inner.seek(pos)?;
        Ok(self.pos)
    }

    /// The position without a seek: `BufWriter`'s seek writes its buffer out, and the MCAP
    /// writer asks for the position at every chunk it opens.
    fn stream_position(&mut self) -> std::io::Result<u64> {
        Ok(self.pos)
    }
}

/// Writes one MCAP file; see the module docs for the layout.
pub struct Recorder {
    path: PathBuf,
    writer: mcap::Writer<CountingFile>,
    /// Bytes handed to the file's buffer (shared with the [`CountingFile`]).
    bytes_written: Arc<AtomicU64>,
    /// Chunks assembled in memory and written whole ([`Recorder::create_streaming`]).
    buffered_chunks: bool,
    /// Size of the records in the open chunk when it is assembled in memory (uncompressed).
    open_chunk_bytes: u64,
    schemas: HashMap<String, u16>,
    channels: HashMap<String, ChannelInfo>,
    /// Topics in registration order, for the metadata record.
    topic_order: Vec<String>,
    pending_qos: HashMap<String, QosProfile>,
    time_range: Option<(u64, u64)>,
    message_count: u64,
}

impl Recorder {
    /// Creates (truncates) `path` and writes the MCAP header; chunks compressed with
    /// `compression` ([`RUN_COMPRESSION`], [`SIM_COMPRESSION`]).
    pub fn create(path: &Path, compression: Option<mcap::Compression>) -> Result<Recorder> {
        Recorder::create_with(path, compression, false)
    }

    /// [`Recorder::create`] for a recording that may be killed: each chunk is assembled in memory
    /// and written whole when it closes (the `mcap` writer's non-seeking mode), so what reaches
    /// the disk ends at a record boundary after the last closed chunk. With seeking, an open
    /// chunk's placeholder header (length 2^64 − 1) reaches the disk, and Python `mcap`'s
    /// reader raises on it after the file's last complete chunk.
    fn create_streaming(path: &Path, compression: Option<mcap::Compression>) -> Result<Recorder> {
        Recorder::create_with(path, compression, true)
    }

    fn create_with(
        path: &Path,
        compression: Option<mcap::Compression>,
        buffered_chunks: bool,
    ) -> Result<Recorder> {
        let file = File::create(path).map_err(|source| RecordError::Create {
            path: path.to_path_buf(),
            source,
        })?;
        let options = mcap::WriteOptions::new()
            .profile("ros2")
            .library(format!(
                "corrmon/{} ({})",
                env!("CARGO_PKG_VERSION"),
                mcap::LIBRARY_IDENTIFIER
            ))
            .compression(compression)
            .compression_level(ZSTD_LEVEL)
            // Compress on the writer's own thread: zstd's worker pool only added buffer copies.
            .compression_threads(0)
            .chunk_size(Some(CHUNK_SIZE))
            .disable_seeking(buffered_chunks);
        let bytes_written = Arc::new(AtomicU64::new(0));
        let counting = CountingFile {
            inner: BufWriter::with_capacity(1 << 20, file),
            pos: 0,
            len: bytes_written.clone(),
        };
        let writer = options
            .create(counting)
            .map_err(|source| RecordError::Mcap {
                path: path.to_path_buf(),
                topic: String::new(),
                source,
            })?;
        Ok(Recorder {
            path: path.to_path_buf(),
            writer,
            bytes_written,
            buffered_chunks,
            open_chunk_bytes: 0,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            topic_order: Vec::new(),
            pending_qos: HashMap::new(),
            time_range: None,
            message_count: 0,
        })
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Bytes of MCAP written so far, the open chunk's included (for compressed chunks, what the
    /// compressor has emitted, or the uncompressed size when the chunk is assembled in memory):
    /// the file's size once [`Recorder::flush`] has run, before the summary that
    /// [`Recorder::finish`] appends.
    pub fn bytes_written(&self) -> u64 {
        self.bytes_written.load(Ordering::Relaxed) + self.open_chunk_bytes
    }

    /// Messages written so far.
    pub fn message_count(&self) -> u64 {
        self.message_count
    }

    /// Closes the open chunk (with its message indexes) and hands everything written to the
    /// operating system (no fsync): a process killed afterwards leaves a file that a recovering
    /// reader reads up to here. The next message opens a new chunk.
    pub fn flush(&mut self) -> Result<()> {
        self.writer.flush().map_err(|source| RecordError::Mcap {
            path: self.path.clone(),
            topic: String::new(),
            source,
        })?;
        self.open_chunk_bytes = 0;
        Ok(())
    }

    /// Sets the offered QoS recorded for `topic` (default: [`QosProfile::default`]). Must come
    /// before the first message on the topic, because the channel record carries it.
    pub fn set_qos(&mut self, topic: &str, qos: QosProfile) -> Result<()> {
        if self.channels.contains_key(topic) {
            return Err(RecordError::QosTooLate {
                path: self.path.clone(),
                topic: topic.into(),
            });
        }
        self.pending_qos.insert(topic.to_string(), qos);
        Ok(())
    }

    /// Encodes `msg` as CDR and writes it. `log_time_ns` is the receive time, `publish_time_ns`
    /// the header stamp (ns since the epoch).
    pub fn write<T: RosMessage>(
        &mut self,
        topic: &str,
        log_time_ns: u64,
        publish_time_ns: u64,
        msg: &T,
    ) -> Result<()> {
        let cdr = msg::encode(msg).map_err(|source| RecordError::Encode {
            path: self.path.clone(),
            topic: topic.into(),
            source,
        })?;
        let channel_id = match self.channels.get(topic) {
            Some(info) => self.check_type(topic, info, T::TYPE_NAME)?,
            None => self.register(topic, T::TYPE_NAME, &T::schema_text())?,
        };
        self.write_known(topic, channel_id, log_time_ns, publish_time_ns, &cdr)
    }

    /// Writes already-serialized CDR bytes (with their encapsulation header) unchanged, e.g.
    /// bytes received from a bag or from DDS. `schema_text` is used only when the topic is new.
    pub fn write_raw(
        &mut self,
        topic: &str,
        type_name: &str,
        schema_text: &str,
        log_time_ns: u64,
        publish_time_ns: u64,
        cdr: &[u8],
    ) -> Result<()> {
        let channel_id = match self.channels.get(topic) {
            Some(info) => self.check_type(topic, info, type_name)?,
            None => self.register(topic, type_name, schema_text)?,
        };
        self.write_known(topic, channel_id, log_time_ns, publish_time_ns, cdr)
    }

    /// Writes the `rosbag2` metadata record, the summary section and the footer; flushes.
    pub fn finish(self) -> Result<()> {
        let serialized = self.serialized_metadata();
        self.finish_with_metadata(serialized)
    }

    /// [`Recorder::finish`] with the given `serialized_metadata` (a split bag's: every file).
    fn finish_with_metadata(mut self, serialized: String) -> Result<()> {
        let metadata = mcap::records::Metadata {
            name: "rosbag2".into(),
            metadata: BTreeMap::from([("serialized_metadata".to_string(), serialized)]),
        };
        let path = self.path.clone();
        let err = |source| RecordError::Mcap {
            path: path.clone(),
            topic: String::new(),
            source,
        };
        self.writer.write_metadata(&metadata).map_err(err)?;
        self.writer.finish().map_err(err)?;
        let mut inner = self.writer.into_inner();
        std::io::Write::flush(&mut inner).map_err(|e| err(mcap::McapError::Io(e)))?;
        Ok(())
    }

    fn check_type(&self, topic: &str, info: &ChannelInfo, type_name: &str) -> Result<u16> {
        if info.type_name != type_name {
            return Err(RecordError::TypeMismatch {
                path: self.path.clone(),
                topic: topic.into(),
                registered: info.type_name.clone(),
                requested: type_name.into(),
            });
        }
        Ok(info.id)
    }

    /// Registers `topic` before its first message here (a split bag's next file lists every topic
    /// known so far, as rosbag2's does).
    fn add_topic(&mut self, topic: &str, type_name: &str, schema_text: &str) -> Result<()> {
        match self.channels.get(topic) {
            Some(info) => self.check_type(topic, info, type_name).map(|_| ()),
            None => self.register(topic, type_name, schema_text).map(|_| ()),
        }
    }

    fn register(&mut self, topic: &str, type_name: &str, schema_text: &str) -> Result<u16> {
        let mcap_err = |source| RecordError::Mcap {
            path: self.path.clone(),
            topic: topic.into(),
            source,
        };
        let schema_id = match self.schemas.get(type_name) {
            Some(&id) => id,
            None => {
                let id = self
                    .writer
                    .add_schema(type_name, "ros2msg", schema_text.as_bytes())
                    .map_err(mcap_err)?;
                self.schemas.insert(type_name.to_string(), id);
                id
            }
        };
        let qos = self.pending_qos.remove(topic).unwrap_or_default();
        let metadata =
            BTreeMap::from([("offered_qos_profiles".to_string(), qos.to_rosbag2_yaml())]);
        let id = self
            .writer
            .add_channel(schema_id, topic, "cdr", &metadata)
            .map_err(mcap_err)?;
        if self.buffered_chunks {
            // The Schema and Channel records in the open chunk (a shared schema counted again).
            let schema = 23 + type_name.len() + "ros2msg".len() + schema_text.len();
            let meta: usize = metadata.iter().map(|(k, v)| 8 + k.len() + v.len()).sum();
            let channel = 25 + topic.len() + "cdr".len() + meta;
            self.open_chunk_bytes += (schema + channel) as u64;
        }
        self.channels.insert(
            topic.to_string(),
            ChannelInfo {
                id,
                type_name: type_name.to_string(),
                qos,
                sequence: 0,
                count: 0,
            },
        );
        self.topic_order.push(topic.to_string());
        Ok(id)
    }

    fn write_known(
        &mut self,
        topic: &str,
        channel_id: u16,
        log_time_ns: u64,
        publish_time_ns: u64,
        cdr: &[u8],
    ) -> Result<()> {
        let info = self
            .channels
            .get_mut(topic)
            .expect("channel registered just before");
        info.sequence = info.sequence.wrapping_add(1);
        info.count += 1;
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: info.sequence,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        let before = self.bytes_written.load(Ordering::Relaxed);
        self.writer
            .write_to_known_channel(&header, cdr)
            .map_err(|source| RecordError::Mcap {
                path: self.path.clone(),
                topic: topic.into(),
                source,
            })?;
        if self.buffered_chunks {
            // A chunk closed by its size reaches the file with this message in it.
            self.open_chunk_bytes = if self.bytes_written.load(Ordering::Relaxed) == before {
                // Opcode, length, channel, sequence, log and publish time, data.
                self.open_chunk_bytes + 31 + cdr.len() as u64
            } else {
                0
            };
        }
        self.message_count += 1;
        self.time_range = Some(match self.time_range {
            None => (log_time_ns, log_time_ns),
            Some((a, b)) => (a.min(log_time_ns), b.max(log_time_ns)),
        });
        Ok(())
    }

    /// The bag's `metadata.yaml` content (without the `rosbag2_bagfile_information` wrapper), as
    /// rosbag2's MCAP plugin embeds it.
    fn serialized_metadata(&self) -> String {
        let (start, end) = self.time_range.unwrap_or((0, 0));
        let file_name = self
            .path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let topics = self
            .topic_order
            .iter()
            .map(|topic| {
                let info = &self.channels[topic];
                TopicInformation {
                    topic_metadata: TopicMetadata {
                        name: topic.clone(),
                        type_name: info.type_name.clone(),
                        serialization_format: "cdr".into(),
                        offered_qos_profiles: info.qos.to_rosbag2_yaml(),
                        type_description_hash: String::new(),
                    },
                    message_count: info.count,
                }
            })
            .collect();
        let meta = BagMetadata {
            version: 9,
            storage_identifier: "mcap".into(),
            duration: Duration {
                nanoseconds: end - start,
            },
            starting_time: StartingTime {
                nanoseconds_since_epoch: start,
            },
            message_count: self.message_count,
            topics_with_message_count: topics,
            compression_format: String::new(),
            compression_mode: String::new(),
            relative_file_paths: vec![file_name.clone()],
            files: vec![FileInformation {
                path: file_name,
                starting_time: StartingTime {
                    nanoseconds_since_epoch: start,
                },
                duration: Duration {
                    nanoseconds: end - start,
                },
                message_count: self.message_count,
            }],
            custom_data: BTreeMap::new(),
            ros_distro: "jazzy".into(),
        };
        // Serializing plain structs of strings and integers cannot fail.
        crate::yaml::to_string(&meta).unwrap_or_default()
    }
}

#[derive(Serialize)]
struct Duration {
    nanoseconds: u64,
}

#[derive(Serialize)]
struct StartingTime {
    nanoseconds_since_epoch: u64,
}

#[derive(Serialize)]
struct TopicMetadata {
    name: String,
    #[serde(rename = "type")]
    type_name: String,
    serialization_format: String,
    offered_qos_profiles: String,
    type_description_hash: String,
}

#[derive(Serialize)]
struct TopicInformation {
    topic_metadata: TopicMetadata,
    message_count: u64,
}

#[derive(Serialize)]
struct FileInformation {
    path: String,
    starting_time: StartingTime,
    duration: Duration,
    message_count: u64,
}

#[derive(Serialize)]
struct BagMetadata {
    version: u32,
    storage_identifier: String,
    duration: Duration,
    starting_time: StartingTime,
    message_count: u64,
    topics_with_message_count: Vec<TopicInformation>,
    compression_format: String,
    compression_mode: String,
    relative_file_paths: Vec<String>,
    files: Vec<FileInformation>,
    custom_data: BTreeMap<String, String>,
    ros_distro: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The QoS text must be the layout rosbag2 Jazzy's `qos.cpp` produces through yaml-cpp for
    /// rclcpp's default publisher profile (metadata version 9: policy names, infinite = i64::MAX ns).
    #[test]
    fn default_qos_text_is_rosbag2_jazzy_text() {
        let expected = "- history: keep_last\n  depth: 10\n  reliability: reliable\n  \
durability: volatile\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n    \
sec: 9223372036\n    nsec: 854775807\n  liveliness: automatic\n  liveliness_lease_duration:\n    \
sec: 9223372036\n    nsec: 854775807\n  avoid_ros_namespace_conventions: false";
        assert_eq!(QosProfile::default().to_rosbag2_yaml(), expected);
        let parsed: crate::yaml::Value = crate::yaml::from_str(expected).unwrap();
        assert_eq!(parsed[0]["deadline"]["nsec"].as_u64(), Some(854_775_807));
    }
}
