//! Bag ingest: decodes recorded bags into one internal [`Frame`] type (a source).
//!
//! Role: `BAG` is an `.mcap` file, a `.db3` file, or a rosbag2 directory (its `metadata.yaml`
//! lists the split files, storage `mcap` or `sqlite3`; split files are read in the listed
//! order). Messages on the two input topics ([`Topics`]) come out as [`Received`] items in
//! log-time order (see [`mcap_file`] for the reorder bound), each decoded from CDR exactly once
//! and carrying its CDR bytes as stored. Times are ns since the epoch; sizes are bytes.
//!
//! Damage (a cut-off recording, a bad chunk CRC, undecodable zstd or CDR, a wrong type on an
//! input topic) is reported as an error item of one line naming the file, the place and what was
//! expected; reading resumes after the damage wherever the framing allows it, so everything
//! readable is delivered. [`IngestError::is_damage`] tells damaged input (exit 3) from a bad
//! argument or an unsupported bag (exit 2). Unknown topics are skipped and reported once each
//! through [`BagReader::take_warnings`].

mod db3;
mod mcap_file;

use std::collections::{HashSet, VecDeque};
use std::fmt;
use std::path::{Path, PathBuf};

use crate::buffers::BufferPool;
use crate::msg::{AccelChunk, MsgError, RosMessage, TrackPosition};

pub use mcap_file::REORDER_NOTE;

/// Input topic names (CONTRACT.md §2 defaults; remappable).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Topics {
    /// Topic of `corrmon_msgs/msg/AccelChunk`.
    pub accel: String,
    /// Topic of `corrmon_msgs/msg/TrackPosition`.
    pub position: String,
}

impl Default for Topics {
    fn default() -> Self {
        Topics {
            accel: "/corrmon/accel".into(),
            position: "/corrmon/position".into(),
        }
    }
}

/// One decoded input message.
#[derive(Debug, Clone, PartialEq)]
pub enum Frame {
    Accel(AccelChunk),
    Position(TrackPosition),
}

impl Frame {
    /// ROS type name of the frame's message.
    pub fn type_name(&self) -> &'static str {
        match self {
            Frame::Accel(_) => AccelChunk::TYPE_NAME,
            Frame::Position(_) => TrackPosition::TYPE_NAME,
        }
    }
}

/// One message as read from a bag.
#[derive(Debug, Clone, PartialEq)]
pub struct Received {
    /// Receive time (MCAP log time, db3 `timestamp`), ns since the epoch.
    pub log_time_ns: u64,
    /// MCAP publish time; for db3 (which has none) the header stamp. ns since the epoch.
    pub publish_time_ns: u64,
    pub topic: String,
    pub frame: Frame,
    /// The CDR bytes as stored (encapsulation header included), for copying into a recording;
    /// from the reader's [`BufferPool`] (give it back there once consumed).
    pub raw: Vec<u8>,
}

/// A time in ns since the epoch, shown as seconds with nanosecond digits: `1700000000.500000000 s`.
pub struct Secs(pub u64);

impl fmt::Display for Secs {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{}.{:09} s",
            self.0 / 1_000_000_000,
            self.0 % 1_000_000_000
        )
    }
}

/// Where in a file something was found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Place {
    /// A top-level record at this byte offset.
    Record { offset: u64 },
    /// Inside the chunk record at this byte offset.
    Chunk { offset: u64 },
    /// db3 `messages.id`.
    Row { id: i64 },
}

impl fmt::Display for Place {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Place::Record { offset } => write!(f, "record at offset {offset}"),
            Place::Chunk { offset } => write!(f, "chunk at offset {offset}"),
            Place::Row { id } => write!(f, "messages row id {id}"),
        }
    }
}

/// Errors of ingest. Each displays as one line: file, place, what was found and expected.
#[derive(Debug, thiserror::Error)]
pub enum IngestError {
    #[error("{path}: no such file or directory (expected an .mcap file, a .db3 file or a rosbag2 directory)")]
    NotFound { path: PathBuf },
    #[error("{path}: cannot open: {source}")]
    Open {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: not a bag: {detail}")]
    NotABag { path: PathBuf, detail: String },
    #[error("{path}: unsupported bag: {detail}")]
    Unsupported { path: PathBuf, detail: String },
    #[error("{path}: metadata.yaml: {detail}")]
    Metadata { path: PathBuf, detail: String },
    #[error("{path}: split file listed in metadata.yaml is missing")]
    MissingSplit { path: PathBuf },
    #[error("{path}: empty file (expected an MCAP or SQLite bag)")]
    Empty { path: PathBuf },
    #[error("{path}: not an MCAP file: starts with {found}, expected the MCAP magic 89 4D 43 41 50 30 0D 0A")]
    BadMagic { path: PathBuf, found: String },
    #[error("{path}: read error at offset {offset}: {source}")]
    Read {
        path: PathBuf,
        offset: u64,
        source: std::io::Error,
    },
    #[error(
        "{path}: {place}: file ends after {available} of {needed} bytes{after}: recording cut off"
    )]
    Truncated {
        path: PathBuf,
        place: Place,
        needed: u64,
        available: u64,
        after: AfterTime,
    },
    #[error("{path}: file ends at offset {offset} without footer{after}: recording cut off")]
    NoFooter {
        path: PathBuf,
        offset: u64,
        after: AfterTime,
    },
    #[error("{path}: chunk at offset {offset} (log time {start}): bad CRC (saved {saved:#010x}, computed {computed:#010x})")]
    BadChunkCrc {
        path: PathBuf,
        offset: u64,
        start: Secs,
        saved: u32,
        computed: u32,
    },
    #[error("{path}: chunk at offset {offset} (log time {start}): {detail}")]
    BadChunk {
        path: PathBuf,
        offset: u64,
        start: Secs,
        detail: String,
    },
    #[error("{path}: {place}: malformed record: {detail}")]
    BadRecord {
        path: PathBuf,
        place: Place,
        detail: String,
    },
    #[error("{path}: summary section at offset {offset}: {detail}; read without it")]
    BadSummary {
        path: PathBuf,
        offset: u64,
        detail: String,
    },
    #[error("{path}: chunk at offset {offset} (log time {start}) is listed in the summary but was not found in the data section")]
    MissingChunk {
        path: PathBuf,
        offset: u64,
        start: Secs,
    },
    #[error("{path}: topic {topic}: {what} is {found:?}, expected {expected:?}")]
    WrongType {
        path: PathBuf,
        topic: String,
        what: &'static str,
        found: String,
        expected: String,
    },
    #[error("{path}: {place}: message on channel {channel} which no Channel record defines")]
    UnknownChannel {
        path: PathBuf,
        place: Place,
        channel: u16,
    },
    #[error(
        "{path}: {place}, topic {topic}, log time {log_time}: undecodable {type_name}: {source}"
    )]
    Cdr {
        path: PathBuf,
        place: Place,
        topic: String,
        log_time: Secs,
        type_name: &'static str,
        source: MsgError,
    },
    #[error("{path}: SQLite: {detail}")]
    Sqlite { path: PathBuf, detail: String },
}

impl fmt::Debug for Secs {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}

/// " after log time T" when some message was read before the damage.
#[derive(Debug)]
pub struct AfterTime(pub Option<u64>);

impl fmt::Display for AfterTime {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Some(ns) => write!(f, " (last message read: log time {})", Secs(ns)),
            None => Ok(()),
        }
    }
}

impl IngestError {
    /// True when the input exists but its content is damaged or not what the contract says
    /// (exit 3); false for a bad argument or an unsupported kind of bag (exit 2).
    pub fn is_damage(&self) -> bool {
        !matches!(
            self,
            IngestError::NotFound { .. }
                | IngestError::Open { .. }
                | IngestError::NotABag { .. }
                | IngestError::Unsupported { .. }
        )
    }
}

pub type Result<T> = std::result::Result<T, IngestError>;

/// Which input a channel carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    Accel,
    Position,
}

impl Kind {
    pub(crate) fn type_name(self) -> &'static str {
        match self {
            Kind::Accel => AccelChunk::TYPE_NAME,
            Kind::Position => TrackPosition::TYPE_NAME,
        }
    }

    /// Decodes CDR bytes into the frame of this kind.
    pub(crate) fn decode(self, cdr: &[u8]) -> std::result::Result<Frame, MsgError> {
        Ok(match self {
            // CDR through the kept crate (cdr-encoding, as RustDDS uses); no hand-written decoder.
            Kind::Accel => Frame::Accel(crate::msg::decode(cdr)?),
            Kind::Position => Frame::Position(crate::msg::decode(cdr)?),
        })
    }
}

/// State shared by the files of one bag: topic names and the warnings said so far.
pub(crate) struct Ctx {
    pub topics: Topics,
    warned_topics: HashSet<String>,
    warnings: Vec<String>,
    /// Where the messages' `raw` buffers come from.
    pool: BufferPool,
    /// Ceiling of any length a file declares for what is read into memory at once (a chunk
    /// compressed or decompressed, a record): checked before the allocation.
    pub max_record_bytes: u64,
}

/// Default of [`BagReader::set_max_record_bytes`]: 256 MiB, far above any chunk a recorder
/// writes (rosbag2's MCAP plugin closes chunks at 768 KiB, corrmon's at 4 MiB) and below what
/// a train computer can spare.
pub const DEFAULT_MAX_RECORD_BYTES: u64 = 256 << 20;

impl Ctx {
    pub(crate) fn kind_of(&self, topic: &str) -> Option<Kind> {
        if topic == self.topics.accel {
            Some(Kind::Accel)
        } else if topic == self.topics.position {
            Some(Kind::Position)
        } else {
            None
        }
    }

    /// Reports an unknown topic once per bag.
    pub(crate) fn unknown_topic(&mut self, path: &Path, topic: &str, type_name: &str) {
        if self.warned_topics.insert(topic.to_string()) {
            self.warnings.push(one_line(&format!(
                "{}: topic {topic} ({type_name}) is not an input topic; ignored",
                path.display()
            )));
        }
    }

    pub(crate) fn warn(&mut self, line: String) {
        self.warnings.push(line);
    }

    /// A copy of `bytes` in a buffer from the pool.
    pub(crate) fn raw_copy(&mut self, bytes: &[u8]) -> Vec<u8> {
        let mut v = self.pool.bytes().take(bytes.len());
        v.extend_from_slice(bytes);
        v
    }
}

/// Whether ROS type name `found` names `expected` (`pkg/msg/Type`): rosbag2 writes the full
/// form, ROS 1 style writers (and `mcap_ros2`'s examples) the short `pkg/Type`; both are the
/// same interface.
fn same_type(found: &str, expected: &str) -> bool {
    if found == expected {
        return true;
    }
    match (expected.split_once("/msg/"), found.split_once('/')) {
        (Some((pkg, name)), Some((fpkg, fname))) => fpkg == pkg && fname == name,
        _ => false,
    }
}

/// Checks a known topic's type and encodings; `None` when all is as expected.
pub(crate) fn check_channel(
    path: &Path,
    topic: &str,
    kind: Kind,
    type_name: Option<&str>,
    schema_encoding: Option<&str>,
    message_encoding: &str,
) -> Option<IngestError> {
    let wrong = |what, found: &str, expected: &str| IngestError::WrongType {
        path: path.to_path_buf(),
        topic: topic.to_string(),
        what,
        found: found.to_string(),
        expected: expected.to_string(),
    };
    let expected = kind.type_name();
    match type_name {
        None => return Some(wrong("schema", "none", expected)),
        Some(t) if !same_type(t, expected) => return Some(wrong("type", t, expected)),
        Some(_) => {}
    }
    if let Some(enc) = schema_encoding {
        if enc != "ros2msg" && enc != "ros2idl" {
            return Some(wrong("schema encoding", enc, "ros2msg"));
        }
    }
    if message_encoding != "cdr" {
        return Some(wrong("message encoding", message_encoding, "cdr"));
    }
    None
}

/// One storage file of a bag, opened lazily.
enum Source {
    Mcap(Box<mcap_file::McapFile>),
    Db3(Box<db3::Db3File>),
}

impl Source {
    fn next_item(&mut self, ctx: &mut Ctx) -> Option<Result<Received>> {
        match self {
            Source::Mcap(m) => m.next_item(ctx),
            Source::Db3(d) => d.next_item(ctx),
        }
    }
    fn bytes_done(&self) -> u64 {
        match self {
            Source::Mcap(m) => m.bytes_done(),
            Source::Db3(d) => d.bytes_done(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Storage {
    Mcap,
    Sqlite3,
    /// Decide by the file's first bytes.
    Sniff,
}

struct Pending {
    path: PathBuf,
    storage: Storage,
    size: u64,
}

/// Reads the messages of a bag in log-time order; see the module docs.
pub struct BagReader {
    ctx: Ctx,
    pending: VecDeque<Pending>,
    current: Option<(Source, u64)>,
    bytes_total: u64,
    bytes_before_current: u64,
}

/// Opens `path` (an `.mcap`/`.db3` file or a rosbag2 directory) for reading the input topics.
pub fn open_bag(path: &Path, topics: &Topics) -> Result<BagReader> {
    let meta = std::fs::metadata(path).map_err(|source| match source.kind() {
        std::io::ErrorKind::NotFound => IngestError::NotFound {
            path: path.to_path_buf(),
        },
        _ => IngestError::Open {
            path: path.to_path_buf(),
            source,
        },
    })?;
    let ctx = Ctx {
        topics: topics.clone(),
        warned_topics: HashSet::new(),
        warnings: Vec::new(),
        pool: BufferPool::default(),
        max_record_bytes: DEFAULT_MAX_RECORD_BYTES,
    };
    let mut reader = BagReader {
        ctx,
        pending: VecDeque::new(),
        current: None,
        bytes_total: 0,
        bytes_before_current: 0,
    };
    if meta.is_dir() {
        for (file, storage) in bag_directory_files(path, &mut reader.ctx)? {
            let size = std::fs::metadata(&file).map(|m| m.len()).unwrap_or(0);
            reader.bytes_total += size;
            reader.pending.push_back(Pending {
                path: file,
                storage,
                size,
            });
        }
    } else {
        reader.bytes_total = meta.len();
        reader.pending.push_back(Pending {
            path: path.to_path_buf(),
            storage: Storage::Sniff,
            size: meta.len(),
        });
    }
    // A single file is opened now so that "not a bag" is an error of open_bag itself.
    if !meta.is_dir() {
        reader.open_next()?;
    }
    Ok(reader)
}

impl BagReader {
    /// Sets the ceiling of what one declared length may bring into memory at once (default
    /// [`DEFAULT_MAX_RECORD_BYTES`]); a chunk or record above it is reported and skipped.
    pub fn set_max_record_bytes(&mut self, bytes: u64) {
        self.ctx.max_record_bytes = bytes;
    }

    /// The next message or error; `None` at the end of the bag.
    pub fn next_item(&mut self) -> Option<Result<Received>> {
        loop {
            if let Some((source, _)) = self.current.as_mut() {
                match source.next_item(&mut self.ctx) {
                    Some(item) => return Some(item),
                    None => {
                        let (_, size) = self.current.take().expect("current source is set");
                        self.bytes_before_current += size;
                    }
                }
            }
            if self.pending.is_empty() {
                return None;
            }
            if let Err(e) = self.open_next() {
                return Some(Err(e));
            }
        }
    }

    /// Total size of the bag's storage files, bytes.
    pub fn bytes_total(&self) -> u64 {
        self.bytes_total
    }

    /// Bytes read so far (for a progress bar).
    pub fn bytes_done(&self) -> u64 {
        let current = self
            .current
            .as_ref()
            .map(|(s, size)| s.bytes_done().min(*size));
        self.bytes_before_current + current.unwrap_or(0)
    }

    /// Takes the messages' `raw` buffers from `pool` (the driver's, which its consumers give
    /// them back to) instead of a pool of the reader's own.
    pub fn use_pool(&mut self, pool: BufferPool) {
        self.ctx.pool = pool;
    }

    /// Warnings since the last call, one line each, for the caller to log.
    pub fn take_warnings(&mut self) -> Vec<String> {
        std::mem::take(&mut self.ctx.warnings)
    }

    fn open_next(&mut self) -> Result<()> {
        let Some(p) = self.pending.pop_front() else {
            return Ok(());
        };
        let opened = if p.storage != Storage::Sniff && !p.path.exists() {
            Err(missing_split(&p.path))
        } else {
            open_storage_file(&p.path, p.storage, &mut self.ctx)
        };
        match opened {
            Ok(source) => {
                self.current = Some((source, p.size));
                Ok(())
            }
            Err(e) => {
                self.bytes_before_current += p.size;
                Err(e)
            }
        }
    }
}

impl Iterator for BagReader {
    type Item = Result<Received>;
    fn next(&mut self) -> Option<Self::Item> {
        self.next_item()
    }
}

const SQLITE_MAGIC: &[u8] = b"SQLite format 3\0";

fn open_storage_file(path: &Path, storage: Storage, ctx: &mut Ctx) -> Result<Source> {
    let storage = match storage {
        Storage::Sniff => {
            let mut head = [0u8; 16];
            let n = read_head(path, &mut head)?;
            if n >= SQLITE_MAGIC.len() && head == SQLITE_MAGIC {
                Storage::Sqlite3
            } else {
                Storage::Mcap
            }
        }
        s => s,
    };
    match storage {
        Storage::Sqlite3 => Ok(Source::Db3(Box::new(db3::Db3File::open(path, ctx)?))),
        _ => Ok(Source::Mcap(Box::new(mcap_file::McapFile::open(path)?))),
    }
}

fn read_head(path: &Path, buf: &mut [u8]) -> Result<usize> {
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|source| IngestError::Open {
        path: path.to_path_buf(),
        source,
    })?;
    let mut n = 0;
    while n < buf.len() {
        match f.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(source) => {
                return Err(IngestError::Read {
                    path: path.to_path_buf(),
                    offset: 0,
                    source,
                })
            }
        }
    }
    Ok(n)
}

/// The storage files of a rosbag2 directory, in reading order.
fn bag_directory_files(dir: &Path, ctx: &mut Ctx) -> Result<Vec<(PathBuf, Storage)>> {
    let yaml_path = dir.join("metadata.yaml");
    if !yaml_path.exists() {
        return files_without_metadata(dir, ctx);
    }
    let meta_err = |detail: String| IngestError::Metadata {
        path: yaml_path.clone(),
        detail: one_line(&detail),
    };
    let size = std::fs::metadata(&yaml_path)
        .map_err(|e| meta_err(e.to_string()))?
        .len();
    if size > crate::yaml::MAX_DOCUMENT_BYTES as u64 {
        return Err(meta_err(format!(
            "{size} bytes, larger than the {} MiB a metadata.yaml may have",
            crate::yaml::MAX_DOCUMENT_BYTES >> 20
        )));
    }
    let text = std::fs::read_to_string(&yaml_path).map_err(|e| meta_err(e.to_string()))?;
    let doc: crate::yaml::Value = crate::yaml::from_str(&text)
        .map_err(|e| meta_err(format!("not YAML: {}", crate::yaml::one_line(&e))))?;
    let info = doc
        .get("rosbag2_bagfile_information")
        .ok_or_else(|| meta_err("no key rosbag2_bagfile_information".into()))?;
    let storage_id = info
        .get("storage_identifier")
        .and_then(|v| v.as_str())
        .ok_or_else(|| meta_err("no string key storage_identifier".into()))?;
    let storage = match storage_id {
        "mcap" => Storage::Mcap,
        "sqlite3" => Storage::Sqlite3,
        other => {
            return Err(IngestError::Unsupported {
                path: yaml_path.clone(),
                detail: format!("storage_identifier {other:?}, expected \"mcap\" or \"sqlite3\""),
            })
        }
    };
    let mode = info
        .get("compression_mode")
        .and_then(|v| v.as_str())
        .unwrap_or("");
    if !mode.is_empty() && !mode.eq_ignore_ascii_case("none") {
        let format = info
            .get("compression_format")
            .and_then(|v| v.as_str())
            .unwrap_or("");
        return Err(IngestError::Unsupported {
            path: yaml_path.clone(),
            detail: one_line(&format!(
                "compression_mode {mode:?} ({format}); decompress it first with `ros2 bag convert`"
            )),
        });
    }
    let paths = info
        .get("relative_file_paths")
        .and_then(|v| v.as_array())
        .ok_or_else(|| meta_err("no list relative_file_paths".into()))?;
    let mut out = Vec::new();
    for p in paths {
        let rel = p
            .as_str()
            .ok_or_else(|| meta_err("relative_file_paths holds a non-string".into()))?;
        // Old rosbag2 versions wrote "bagname/file_0.db3"; the file always sits in the directory.
        let name = Path::new(rel)
            .file_name()
            .ok_or_else(|| meta_err(format!("bad path {rel:?}")))?;
        out.push((dir.join(name), storage));
    }
    if out.is_empty() {
        return Err(meta_err("relative_file_paths is empty".into()));
    }
    Ok(out)
}

/// A rosbag2 directory whose recorder died before writing metadata.yaml: its `*.mcap` or
/// `*.db3` files in the order of their split index (`name_0`, `name_1`, ...).
fn files_without_metadata(dir: &Path, ctx: &mut Ctx) -> Result<Vec<(PathBuf, Storage)>> {
    let entries = std::fs::read_dir(dir).map_err(|source| IngestError::Open {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut files: Vec<(u64, String, PathBuf, Storage)> = Vec::new();
    for entry in entries.flatten() {
        let path = entry.path();
        let storage = match path.extension().and_then(|e| e.to_str()) {
            Some("mcap") => Storage::Mcap,
            Some("db3") => Storage::Sqlite3,
            _ => continue,
        };
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("")
            .to_string();
        let index = stem
            .rsplit('_')
            .next()
            .and_then(|s| s.parse().ok())
            .unwrap_or(0);
        files.push((index, stem, path, storage));
    }
    if files.is_empty() {
        return Err(IngestError::NotABag {
            path: dir.to_path_buf(),
            detail: "directory has no metadata.yaml and no .mcap or .db3 file".into(),
        });
    }
    files.sort_by(|a, b| (a.0, &a.1).cmp(&(b.0, &b.1)));
    ctx.warn(format!(
        "{}: no metadata.yaml (recording cut off?); reading its {} storage file(s) in split order",
        dir.display(),
        files.len()
    ));
    Ok(files.into_iter().map(|(_, _, p, s)| (p, s)).collect())
}

/// `text` (which may quote a file's bytes or a library's message) as one line: a run of white
/// space holding a line break or tab becomes one space, any other control character its
/// escape (`\u{1b}`), so that every error and warning of ingest stays one line.
pub(crate) fn one_line(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        if matches!(c, '\n' | '\r' | '\t') {
            while chars.peek().is_some_and(|c| c.is_whitespace()) {
                chars.next();
            }
            if !out.ends_with(' ') {
                out.push(' ');
            }
        } else if c.is_control() {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    out
}

/// Missing split files are reported when reached, so the files before them are still read.
pub(crate) fn missing_split(path: &Path) -> IngestError {
    IngestError::MissingSplit {
        path: path.to_path_buf(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reading with every message's raw buffer handed back to the reader's pool at once gives
    /// the same messages, raw bytes included, as reading without (the demo bag:
    /// accelerometer chunks and positions of different sizes share the recycled buffers).
    #[test]
    fn recycled_raw_buffers_hold_exactly_their_message() {
        let bag = Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/demo.mcap");
        let topics = Topics::default();
        let read = |recycle: bool| {
            let mut r = open_bag(&bag, &topics).unwrap();
            let pool = BufferPool::new();
            r.use_pool(pool.clone());
            let mut out = Vec::new();
            while let Some(item) = r.next_item() {
                let mut m = item.unwrap();
                if recycle {
                    let raw = std::mem::take(&mut m.raw);
                    out.push((m, raw.clone()));
                    pool.bytes().give(raw);
                } else {
                    let raw = m.raw.clone();
                    out.push((m, raw));
                }
            }
            out
        };
        let (plain, recycled) = (read(false), read(true));
        assert!(plain.len() > 1000, "{}", plain.len());
        assert_eq!(plain.len(), recycled.len());
        for ((a, raw_a), (b, raw_b)) in plain.iter().zip(&recycled) {
            assert_eq!(raw_a, raw_b);
            assert_eq!((a.log_time_ns, &a.topic), (b.log_time_ns, &b.topic));
            // Debug text: a rail-less chunk's NaN chainage is not equal to itself.
            assert!(format!("{:?}", a.frame) == format!("{:?}", b.frame));
        }
    }

    /// `corrmon_msgs/AccelChunk` (ROS 1 style, as `mcap_ros2` examples write) is the same
    /// interface as rosbag2's `corrmon_msgs/msg/AccelChunk`; another package or type is not.
    #[test]
    fn short_type_names_are_accepted_others_rejected() {
        let p = Path::new("x.mcap");
        let chk = |t: &str| {
            check_channel(
                p,
                "/corrmon/accel",
                Kind::Accel,
                Some(t),
                Some("ros2msg"),
                "cdr",
            )
        };
        assert!(chk("corrmon_msgs/msg/AccelChunk").is_none());
        assert!(chk("corrmon_msgs/AccelChunk").is_none());
        assert!(chk("other_msgs/AccelChunk").is_some());
        assert!(chk("corrmon_msgs/msg/TrackPosition").is_some());
        assert!(chk("corrmon_msgs/TrackPosition").is_some());
        assert!(chk("AccelChunk").is_some());
    }

    #[test]
    fn one_line_folds_line_breaks_and_escapes_control_characters() {
        assert_eq!(one_line("plain text"), "plain text");
        assert_eq!(
            one_line("a,\n                 b\r\nc\td \x1b[0m"),
            "a, b c d \\u{1b}[0m"
        );
        assert_eq!(one_line("end\n"), "end ");
    }

    #[test]
    fn secs_format_keeps_nanoseconds() {
        assert_eq!(
            Secs(1_700_000_000_500_000_000).to_string(),
            "1700000000.500000000 s"
        );
        assert_eq!(Secs(7).to_string(), "0.000000007 s");
    }

    #[test]
    fn classification() {
        let p = PathBuf::from("x.mcap");
        assert!(!IngestError::NotFound { path: p.clone() }.is_damage());
        assert!(IngestError::Empty { path: p.clone() }.is_damage());
        assert!(IngestError::BadMagic {
            path: p,
            found: String::new()
        }
        .is_damage());
    }
}
