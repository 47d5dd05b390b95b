//! Rotating recording: a sink that writes a long recording (the live node's inputs and outputs)
//! as a rosbag2 bag directory, `DIR/<dirname>_<k>.mcap` (k = 0, 1, …) plus `DIR/metadata.yaml`,
//! the way rosbag2's recorder splits a bag.
//!
//! Each file is a complete [`Recorder`] file: every schema and channel known so far registered
//! again at its start (with the QoS set once for the whole recording), rosbag2's `rosbag2`
//! metadata record (the bag's metadata as of that file's end) and the summary. A file is closed
//! and the next one opened *between* two messages, before the message that finds the current
//! file at `max_bytes` (bytes written, the open chunk's included) or `max_duration_ns` of log
//! time past its first message, so every message is in exactly one file. Times are log
//! (receive) times in ns, taken from the inputs: the recorder reads no clock.
//!
//! Loss on an abrupt kill is bounded by `flush_interval_ns`: once the oldest message not yet
//! handed to the operating system is that much older than the log time of a
//! [`RotatingRecorder::write`] or [`RotatingRecorder::tick`], the open chunk is closed and the
//! buffer written out (no fsync), and `metadata.yaml` rewritten. A killed recording thus keeps
//! every message older than `flush_interval_ns` (plus the gap to the next write or tick) before
//! the kill; its last file has no summary and is read by recovering readers up to its last
//! complete chunk. `metadata.yaml` is replaced atomically (temporary file + rename) when a file
//! is opened, at every flush and at [`RotatingRecorder::finish`], so the directory of a crashed
//! recording still lists its files, with the counts of what was flushed.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::{
    BagMetadata, Duration, FileInformation, QosProfile, RecordError, Recorder, Result,
    StartingTime, TopicInformation, TopicMetadata, RUN_COMPRESSION,
};
use crate::msg::RosMessage;

/// Where and how to split a rotating recording.
#[derive(Debug, Clone)]
pub struct RotateOptions {
    /// The bag directory to create; it must not exist, or be empty.
    pub dir: PathBuf,
    /// Split when the current file has reached this many bytes (0: no limit). Checked before each
    /// message, so a file ends at most one message and the summary past it.
    pub max_bytes: u64,
    /// Split when a message's log time is this far past the current file's first message
    /// (0: no limit): a file spans less than this much log time.
    pub max_duration_ns: u64,
    /// Close the open chunk and write it out once its oldest message is this much log time old
    /// (0: only when a file is closed).
    pub flush_interval_ns: u64,
}

/// A topic as the whole recording knows it, for registering it again in every new file.
struct Topic {
    name: String,
    type_name: String,
    schema_text: String,
    qos: QosProfile,
    /// Messages on the topic over all files.
    count: u64,
}

/// What `metadata.yaml` says about one file.
#[derive(Clone)]
struct FileStats {
    /// File name relative to the bag directory.
    name: String,
    /// Log-time range of its messages.
    time_range: Option<(u64, u64)>,
    message_count: u64,
}

impl FileStats {
    fn add(&mut self, log_time_ns: u64) {
        self.message_count += 1;
        self.time_range = Some(match self.time_range {
            None => (log_time_ns, log_time_ns),
            Some((a, b)) => (a.min(log_time_ns), b.max(log_time_ns)),
        });
    }
}

/// Writes a rosbag2 bag directory of MCAP files, split by size and duration; see the module docs.
pub struct RotatingRecorder {
    opts: RotateOptions,
    /// `<dirname>`, the stem of every file name.
    stem: String,
    recorder: Recorder,
    /// Every file opened so far, the current one last.
    files: Vec<PathBuf>,
    /// Statistics of the files, as of their last flush (the current one's in `current`).
    stats: Vec<FileStats>,
    /// The current file's statistics up to its last message.
    current: FileStats,
    topics: Vec<Topic>,
    topic_idx: HashMap<String, usize>,
    /// QoS of topics set before their first message.
    pending_qos: HashMap<String, QosProfile>,
    /// Log time of the first message written since the last flush.
    oldest_unflushed_ns: Option<u64>,
    /// Log time of the current file's first message (the duration limit counts from it).
    file_start_ns: Option<u64>,
}

impl RotatingRecorder {
    /// Creates the bag directory (which must not exist, or be empty), its first file and a
    /// `metadata.yaml` that lists it.
    pub fn create(opts: RotateOptions) -> Result<RotatingRecorder> {
        let dir = opts.dir.clone();
        let dir_err = |reason: String| RecordError::Directory {
            path: dir.clone(),
            reason,
        };
        match std::fs::read_dir(&dir) {
            Ok(mut entries) => {
                if entries.next().is_some() {
                    return Err(dir_err("exists and is not empty".into()));
                }
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                std::fs::create_dir_all(&dir).map_err(|e| dir_err(e.to_string()))?;
            }
            Err(e) => return Err(dir_err(e.to_string())),
        }
        let stem = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .filter(|n| !n.is_empty() && n != "..")
            .ok_or_else(|| dir_err("has no name to derive the file names from".into()))?;
        let name = format!("{stem}_0.mcap");
        let path = dir.join(&name);
        let mut recorder = Recorder::create_streaming(&path, RUN_COMPRESSION)?;
        // On disk at once, so that a file metadata.yaml lists is never empty.
        recorder.flush()?;
        let rec = RotatingRecorder {
            opts,
            stem,
            recorder,
            files: vec![path],
            stats: Vec::new(),
            current: FileStats {
                name,
                time_range: None,
                message_count: 0,
            },
            topics: Vec::new(),
            topic_idx: HashMap::new(),
            pending_qos: HashMap::new(),
            oldest_unflushed_ns: None,
            file_start_ns: None,
        };
        rec.write_metadata_yaml(std::slice::from_ref(&rec.current))?;
        Ok(rec)
    }

    /// Sets the offered QoS recorded for `topic` in every file (default:
    /// [`QosProfile::default`]). Must come before the first message on the topic.
    pub fn set_qos(&mut self, topic: &str, qos: QosProfile) -> Result<()> {
        if self.topic_idx.contains_key(topic) {
            return Err(RecordError::QosTooLate {
                path: self.recorder.path().to_path_buf(),
                topic: topic.into(),
            });
        }
        self.recorder.set_qos(topic, qos)?;
        self.pending_qos.insert(topic.to_string(), qos);
        Ok(())
    }

    /// Encodes `msg` as CDR and writes it (log time = receive time, publish time = header
    /// stamp, ns since the epoch); splits first and flushes after where due.
    pub fn write<T: RosMessage>(
        &mut self,
        topic: &str,
        log_time_ns: u64,
        publish_time_ns: u64,
        msg: &T,
    ) -> Result<()> {
        if !self.topic_idx.contains_key(topic) {
            self.add_topic(topic, T::TYPE_NAME, &T::schema_text());
        }
        self.check_type(topic, T::TYPE_NAME)?;
        self.before_write(log_time_ns)?;
        self.recorder
            .write(topic, log_time_ns, publish_time_ns, msg)?;
        self.after_write(topic, log_time_ns)
    }

    /// Writes already-serialized CDR bytes unchanged (see [`Recorder::write_raw`]);
    /// `schema_text` is used only when the topic is new to the recording.
    pub fn write_raw(
        &mut self,
        topic: &str,
        type_name: &str,
        schema_text: &str,
        log_time_ns: u64,
        publish_time_ns: u64,
        cdr: &[u8],
    ) -> Result<()> {
        if !self.topic_idx.contains_key(topic) {
            self.add_topic(topic, type_name, schema_text);
        }
        self.check_type(topic, type_name)?;
        self.before_write(log_time_ns)?;
        self.recorder.write_raw(
            topic,
            type_name,
            schema_text,
            log_time_ns,
            publish_time_ns,
            cdr,
        )?;
        self.after_write(topic, log_time_ns)
    }

    /// The clock of the flush policy: closes the open chunk, writes it out and rewrites
    /// `metadata.yaml` when the oldest unflushed message is `flush_interval_ns` older than
    /// `now_log_ns` (a log time, like the messages'). Every write ticks; a live driver also ticks
    /// from a timer so that a quiet topic's last messages reach the disk too.
    pub fn tick(&mut self, now_log_ns: u64) -> Result<()> {
        let interval = self.opts.flush_interval_ns;
        match self.oldest_unflushed_ns {
            Some(oldest) if interval > 0 && now_log_ns.saturating_sub(oldest) >= interval => {
                self.flush()
            }
            _ => Ok(()),
        }
    }

    /// Closes the open chunk, writes everything out and rewrites `metadata.yaml`, whatever the
    /// time.
    pub fn flush(&mut self) -> Result<()> {
        self.recorder.flush()?;
        self.oldest_unflushed_ns = None;
        let mut all = self.stats.clone();
        all.push(self.current.clone());
        self.write_metadata_yaml(&all)
    }

    /// The files opened so far, the current one last.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    /// The bag directory.
    pub fn dir(&self) -> &Path {
        &self.opts.dir
    }

    /// Closes the current file (metadata record, summary) and writes the final `metadata.yaml`;
    /// returns the bag directory.
    pub fn finish(mut self) -> Result<PathBuf> {
        self.stats.push(self.current.clone());
        let serialized = self.serialized_metadata(&self.stats);
        let yaml = self.metadata_yaml(&self.stats);
        let RotatingRecorder { recorder, opts, .. } = self;
        recorder.finish_with_metadata(serialized)?;
        replace_metadata_yaml(&opts.dir, &yaml)?;
        Ok(opts.dir)
    }

    fn add_topic(&mut self, topic: &str, type_name: &str, schema_text: &str) {
        let qos = self.pending_qos.remove(topic).unwrap_or_default();
        self.topic_idx.insert(topic.to_string(), self.topics.len());
        self.topics.push(Topic {
            name: topic.to_string(),
            type_name: type_name.to_string(),
            schema_text: schema_text.to_string(),
            qos,
            count: 0,
        });
    }

    /// A topic keeps its first type in every file.
    fn check_type(&self, topic: &str, type_name: &str) -> Result<()> {
        let registered = &self.topics[self.topic_idx[topic]].type_name;
        if registered != type_name {
            return Err(RecordError::TypeMismatch {
                path: self.recorder.path().to_path_buf(),
                topic: topic.into(),
                registered: registered.clone(),
                requested: type_name.into(),
            });
        }
        Ok(())
    }

    /// Opens the next file when the current one is full or long enough; never leaves a file
    /// without messages behind.
    fn before_write(&mut self, log_time_ns: u64) -> Result<()> {
        if self.current.message_count == 0 {
            return Ok(());
        }
        let o = &self.opts;
        let full = o.max_bytes > 0 && self.recorder.bytes_written() >= o.max_bytes;
        let long = o.max_duration_ns > 0
            && self
                .file_start_ns
                .is_some_and(|start| log_time_ns.saturating_sub(start) >= o.max_duration_ns);
        if full || long {
            self.split()?;
        }
        Ok(())
    }

    fn after_write(&mut self, topic: &str, log_time_ns: u64) -> Result<()> {
        self.topics[self.topic_idx[topic]].count += 1;
        self.current.add(log_time_ns);
        self.file_start_ns.get_or_insert(log_time_ns);
        self.oldest_unflushed_ns.get_or_insert(log_time_ns);
        self.tick(log_time_ns)
    }

    /// Opens the next file, with every topic registered again, then closes the current one.
    fn split(&mut self) -> Result<()> {
        let name = format!("{}_{}.mcap", self.stem, self.files.len());
        let path = self.opts.dir.join(&name);
        let mut next = Recorder::create_streaming(&path, RUN_COMPRESSION)?;
        for (topic, &qos) in &self.pending_qos {
            next.set_qos(topic, qos)?;
        }
        for t in &self.topics {
            next.set_qos(&t.name, t.qos)?;
            next.add_topic(&t.name, &t.type_name, &t.schema_text)?;
        }
        // On disk before metadata.yaml lists it: header, schemas and channels in a first chunk.
        next.flush()?;
        let closed = std::mem::replace(&mut self.recorder, next);
        let next_stats = FileStats {
            name,
            time_range: None,
            message_count: 0,
        };
        let closed_stats = std::mem::replace(&mut self.current, next_stats);
        self.stats.push(closed_stats);
        self.files.push(path);
        self.file_start_ns = None;
        self.oldest_unflushed_ns = None;
        closed.finish_with_metadata(self.serialized_metadata(&self.stats))?;
        let mut all = self.stats.clone();
        all.push(self.current.clone());
        self.write_metadata_yaml(&all)
    }

    /// The `serialized_metadata` of a file's `rosbag2` record: the bag's metadata (without the
    /// `rosbag2_bagfile_information` wrapper) over `files`, as rosbag2 embeds it at a split.
    fn serialized_metadata(&self, files: &[FileStats]) -> String {
        // Serializing plain structs of strings and integers cannot fail.
        crate::yaml::to_string(&self.bag_metadata(files)).unwrap_or_default()
    }

    fn bag_metadata(&self, files: &[FileStats]) -> BagMetadata {
        let start = files.iter().filter_map(|f| f.time_range).map(|r| r.0).min();
        let end = files.iter().filter_map(|f| f.time_range).map(|r| r.1).max();
        let (start, end) = start.zip(end).unwrap_or((0, 0));
        let topics = self
            .topics
            .iter()
            .map(|t| TopicInformation {
                topic_metadata: TopicMetadata {
                    name: t.name.clone(),
                    type_name: t.type_name.clone(),
                    serialization_format: "cdr".into(),
                    offered_qos_profiles: t.qos.to_rosbag2_yaml(),
                    type_description_hash: String::new(),
                },
                message_count: t.count,
            })
            .collect();
        BagMetadata {
            version: 9,
            storage_identifier: "mcap".into(),
            duration: Duration {
                nanoseconds: end - start,
            },
            starting_time: StartingTime {
                nanoseconds_since_epoch: start,
            },
            message_count: files.iter().map(|f| f.message_count).sum(),
            topics_with_message_count: topics,
            compression_format: String::new(),
            compression_mode: String::new(),
            relative_file_paths: files.iter().map(|f| f.name.clone()).collect(),
            files: files
                .iter()
                .map(|f| {
                    let (a, b) = f.time_range.unwrap_or((0, 0));
                    FileInformation {
                        path: f.name.clone(),
                        starting_time: StartingTime {
                            nanoseconds_since_epoch: a,
                        },
                        duration: Duration { nanoseconds: b - a },
                        message_count: f.message_count,
                    }
                })
                .collect(),
            custom_data: Default::default(),
            ros_distro: "jazzy".into(),
        }
    }

    /// `metadata.yaml` over `files`.
    fn metadata_yaml(&self, files: &[FileStats]) -> String {
        #[derive(serde::Serialize)]
        struct MetadataFile {
            rosbag2_bagfile_information: BagMetadata,
        }
        let file = MetadataFile {
            rosbag2_bagfile_information: self.bag_metadata(files),
        };
        crate::yaml::to_string(&file).unwrap_or_default()
    }

    fn write_metadata_yaml(&self, files: &[FileStats]) -> Result<()> {
        replace_metadata_yaml(&self.opts.dir, &self.metadata_yaml(files))
    }
}

/// Replaces `dir/metadata.yaml` atomically: written beside it, then renamed over it.
fn replace_metadata_yaml(dir: &Path, text: &str) -> Result<()> {
    let path = dir.join("metadata.yaml");
    let tmp = dir.join(".metadata.yaml.tmp");
    let err = |source| RecordError::Metadata {
        path: path.clone(),
        source,
    };
    std::fs::write(&tmp, text).map_err(err)?;
    std::fs::rename(&tmp, &path).map_err(err)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::TrackPosition;

    fn opts(dir: &Path, max_duration_ns: u64, flush_interval_ns: u64) -> RotateOptions {
        RotateOptions {
            dir: dir.to_path_buf(),
            max_bytes: 0,
            max_duration_ns,
            flush_interval_ns,
        }
    }

    /// The node hands the recorder to its own thread or task.
    #[test]
    fn rotating_recorder_is_send() {
        fn send<T: Send>() {}
        send::<RotatingRecorder>();
    }

    /// A file spans less than `max_duration_ns`: a message exactly that far past the file's first
    /// one opens the next file, one a nanosecond earlier does not.
    #[test]
    fn duration_limit_is_exclusive() {
        let tmp = tempfile::tempdir().unwrap();
        let mut rec = RotatingRecorder::create(opts(&tmp.path().join("d"), 1000, 0)).unwrap();
        let m = TrackPosition::default();
        rec.write("/p", 5000, 0, &m).unwrap();
        rec.write("/p", 5999, 0, &m).unwrap();
        assert_eq!(rec.files().len(), 1);
        rec.write("/p", 6000, 0, &m).unwrap();
        assert_eq!(rec.files().len(), 2);
        rec.write("/p", 6999, 0, &m).unwrap();
        assert_eq!(rec.files().len(), 2);
        rec.finish().unwrap();
    }

    /// The open chunk is written out when its oldest message is `flush_interval_ns` old, by a
    /// write or a tick, not earlier; a tick with nothing to flush writes nothing.
    #[test]
    fn flush_comes_at_the_interval_after_the_oldest_unflushed_message() {
        let tmp = tempfile::tempdir().unwrap();
        let mut rec = RotatingRecorder::create(opts(&tmp.path().join("f"), 0, 100)).unwrap();
        let path = rec.files()[0].clone();
        let on_disk = || std::fs::metadata(&path).unwrap().len();
        let empty = on_disk();
        let m = TrackPosition::default();
        rec.write("/p", 1000, 0, &m).unwrap();
        rec.write("/p", 1050, 0, &m).unwrap();
        rec.tick(1099).unwrap();
        assert_eq!(on_disk(), empty);
        rec.tick(1100).unwrap();
        let flushed = on_disk();
        assert!(flushed > empty);
        rec.tick(5000).unwrap();
        assert_eq!(on_disk(), flushed);
        rec.write("/p", 5000, 0, &m).unwrap();
        rec.write("/p", 5100, 0, &m).unwrap();
        assert!(
            on_disk() > flushed,
            "the write at the interval flushes itself too"
        );
        rec.finish().unwrap();
    }
}
