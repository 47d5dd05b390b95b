//! Streaming reader of one MCAP file (part of the ingest source).
//!
//! The top-level record framing (opcode, 64-bit length, body) is walked here, so every place is
//! known by its byte offset and a damaged record whose length is intact can be skipped. Each
//! chunk record is handed whole to the crate's sans-io [`LinearReader`] (one reader kept from
//! one clean chunk to the next, a fresh one after a damaged chunk) with
//! `prevalidate_chunk_crcs` on (chunk CRC validation is off by default in the crate): it
//! decompresses the chunk, checks the CRC before yielding any record of it, and yields the
//! records inside. Memory: one chunk (compressed and decompressed) plus the reorder buffer.
//!
//! Order: see [`REORDER_NOTE`].

use std::cmp::{Ordering, Reverse};
use std::collections::{BinaryHeap, HashMap, HashSet, VecDeque};
use std::fs::File;
use std::io::{BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use mcap::records::{op, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::McapError;

use super::{
    check_channel, one_line, AfterTime, Ctx, IngestError, Kind, Place, Received, Result, Secs,
};

/// How messages are put in log-time order, and the bound of that reordering.
pub const REORDER_NOTE: &str = "Messages are delivered in log-time order. With a summary \
section (a finished recording) the chunk index gives every chunk's earliest log time, so a \
message is held only until no later chunk in the file can hold an earlier one: the order is \
exact however chunks overlap, and the buffer holds the messages of the chunks that overlap in \
time. Without a summary (a cut-off or summary-less recording) a message is held until a chunk \
(or unchunked message) starting later arrives: exact when chunk start times do not decrease in \
file order, as rosbag2 and corrmon write them; a message found behind that bound is delivered \
late and reported once as a warning. Split files are read one after another.";

const MAGIC: &[u8] = mcap::MAGIC;
/// Opcode (1) + record length (8).
const PREFIX: u64 = 9;
/// Footer record (prefix + 20) + end magic (8).
const TAIL: u64 = PREFIX + 20 + 8;
/// channel id (2) + sequence (4) + log time (8) + publish time (8).
const MESSAGE_HEADER: usize = 22;

#[derive(Debug)]
enum ChannelState {
    Input { kind: Kind, topic: String },
    Ignored,
    Bad,
}

/// A decoded message waiting in the reorder buffer, ordered by (log time, arrival).
struct Held {
    log_time: u64,
    seq: u64,
    item: Received,
}

impl PartialEq for Held {
    fn eq(&self, other: &Self) -> bool {
        (self.log_time, self.seq) == (other.log_time, other.seq)
    }
}
impl Eq for Held {}
impl PartialOrd for Held {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Held {
    fn cmp(&self, other: &Self) -> Ordering {
        (self.log_time, self.seq).cmp(&(other.log_time, other.seq))
    }
}

/// Chunk offsets and earliest log times from the summary section, sorted by offset.
struct ChunkTable {
    offsets: Vec<u64>,
    starts: Vec<u64>,
    /// `suffix_min[i]` = min of `starts[i..]`.
    suffix_min: Vec<u64>,
    /// Next entry not yet matched by a chunk found in the data section.
    cursor: usize,
}

impl ChunkTable {
    fn new(mut entries: Vec<(u64, u64)>) -> ChunkTable {
        entries.sort_unstable();
        entries.dedup_by_key(|e| e.0);
        let offsets: Vec<u64> = entries.iter().map(|e| e.0).collect();
        let starts: Vec<u64> = entries.iter().map(|e| e.1).collect();
        let mut suffix_min = starts.clone();
        for i in (0..suffix_min.len().saturating_sub(1)).rev() {
            suffix_min[i] = suffix_min[i].min(suffix_min[i + 1]);
        }
        ChunkTable {
            offsets,
            starts,
            suffix_min,
            cursor: 0,
        }
    }

    /// Earliest log time of any indexed chunk at or after `offset`.
    fn min_from(&self, offset: u64) -> u64 {
        let i = self.offsets.partition_point(|&o| o < offset);
        self.suffix_min.get(i).copied().unwrap_or(u64::MAX)
    }
}

pub(crate) struct McapFile {
    path: PathBuf,
    file: BufReader<File>,
    len: u64,
    pos: u64,
    in_summary: bool,
    finished: bool,
    footer_seen: bool,
    index: Option<ChunkTable>,
    schemas: HashMap<u16, (String, String)>,
    channels: HashMap<u16, ChannelState>,
    unknown_channels: HashSet<u16>,
    heap: BinaryHeap<Reverse<Held>>,
    seq: u64,
    /// Held messages with log time <= this may be delivered.
    release: Option<u64>,
    errors: VecDeque<IngestError>,
    /// Error that ended the reading; delivered after every held message.
    fatal: Option<IngestError>,
    last_log_time: Option<u64>,
    last_delivered: Option<u64>,
    warned_order: bool,
    /// Bytes of the messages in the reorder buffer (their CDR; the decoded frame is about as
    /// large), bounded by the bag's ceiling: beyond it the earliest is delivered anyway.
    held_bytes: u64,
    warned_full: bool,
    scratch: Vec<u8>,
    /// The chunk reader of the last chunk that ended cleanly, reused for the next (its
    /// buffers then need no fresh, zero-filled memory per chunk).
    chunk_reader: Option<LinearReader>,
}

fn hex(bytes: &[u8]) -> String {
    bytes
        .iter()
        .map(|b| format!("{b:02X}"))
        .collect::<Vec<_>>()
        .join(" ")
}

impl McapFile {
    pub(crate) fn open(path: &Path) -> Result<McapFile> {
        let open_err = |source| IngestError::Open {
            path: path.to_path_buf(),
            source,
        };
        let file = File::open(path).map_err(open_err)?;
        let len = file.metadata().map_err(open_err)?.len();
        if len == 0 {
            return Err(IngestError::Empty {
                path: path.to_path_buf(),
            });
        }
        let mut file = BufReader::with_capacity(256 * 1024, file);
        let mut head = [0u8; 8];
        let n = read_full(&mut file, &mut head).map_err(|source| IngestError::Read {
            path: path.to_path_buf(),
            offset: 0,
            source,
        })?;
        if n < MAGIC.len() || head != MAGIC {
            return Err(IngestError::BadMagic {
                path: path.to_path_buf(),
                found: hex(&head[..n]),
            });
        }
        let mut reader = McapFile {
            path: path.to_path_buf(),
            file,
            len,
            pos: MAGIC.len() as u64,
            in_summary: false,
            finished: false,
            footer_seen: false,
            index: None,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            unknown_channels: HashSet::new(),
            heap: BinaryHeap::new(),
            seq: 0,
            release: None,
            errors: VecDeque::new(),
            fatal: None,
            last_log_time: None,
            last_delivered: None,
            warned_order: false,
            held_bytes: 0,
            warned_full: false,
            scratch: Vec::new(),
            chunk_reader: None,
        };
        match read_chunk_index(path, len) {
            Ok(Some(entries)) if !entries.is_empty() => {
                reader.index = Some(ChunkTable::new(entries))
            }
            Ok(_) => {}
            Err(e) => reader.errors.push_back(e),
        }
        Ok(reader)
    }

    pub(crate) fn bytes_done(&self) -> u64 {
        self.pos
    }

    pub(crate) fn next_item(&mut self, ctx: &mut Ctx) -> Option<Result<Received>> {
        loop {
            if let (Some(release), Some(Reverse(top))) = (self.release, self.heap.peek()) {
                if top.log_time <= release {
                    return self.deliver(ctx);
                }
            }
            if self.held_bytes > ctx.max_record_bytes {
                if !self.warned_full {
                    self.warned_full = true;
                    ctx.warn(format!(
                        "{}: the reorder buffer reached its bound ({} bytes, --max-record-mb) \
                         at offset {}: messages are delivered before the chunk index says no \
                         earlier one can follow (a chunk that claims an early start time is far \
                         behind in the file)",
                        self.path.display(),
                        ctx.max_record_bytes,
                        self.pos
                    ));
                }
                return self.deliver(ctx);
            }
            if let Some(e) = self.errors.pop_front() {
                return Some(Err(e));
            }
            if self.finished {
                if !self.heap.is_empty() {
                    return self.deliver(ctx);
                }
                return self.fatal.take().map(Err);
            }
            self.step(ctx);
        }
    }

    fn deliver(&mut self, ctx: &mut Ctx) -> Option<Result<Received>> {
        let Reverse(held) = self.heap.pop()?;
        self.held_bytes -= held.item.raw.len() as u64;
        if let Some(last) = self.last_delivered {
            if held.log_time < last && !self.warned_order {
                self.warned_order = true;
                ctx.warn(format!(
                    "{}: message at log time {} comes after one at {} (chunks out of order \
                     beyond the reorder bound: the file has no summary section)",
                    self.path.display(),
                    Secs(held.log_time),
                    Secs(last)
                ));
            }
        }
        self.last_delivered = Some(
            self.last_delivered
                .map_or(held.log_time, |l| l.max(held.log_time)),
        );
        Some(Ok(held.item))
    }

    fn raise_release(&mut self, to: u64) {
        self.release = Some(self.release.map_or(to, |r| r.max(to)));
    }

    fn index_min_from(&self, offset: u64) -> u64 {
        self.index.as_ref().map_or(u64::MAX, |t| t.min_from(offset))
    }

    fn stop(&mut self, error: IngestError) {
        self.finished = true;
        self.fatal = Some(error);
    }

    fn read_error(&mut self, offset: u64, source: std::io::Error) {
        if source.kind() == std::io::ErrorKind::UnexpectedEof {
            // The file shrank while we read it.
            let after = AfterTime(self.last_log_time);
            self.stop(IngestError::NoFooter {
                path: self.path.clone(),
                offset,
                after,
            });
        } else {
            self.stop(IngestError::Read {
                path: self.path.clone(),
                offset,
                source,
            });
        }
    }

    /// Reads one top-level record.
    fn step(&mut self, ctx: &mut Ctx) {
        let offset = self.pos;
        if offset >= self.len {
            self.finished = true;
            if !self.footer_seen {
                let after = AfterTime(self.last_log_time);
                self.fatal = Some(IngestError::NoFooter {
                    path: self.path.clone(),
                    offset,
                    after,
                });
            }
            return;
        }
        let available = self.len - offset;
        if available < PREFIX {
            let after = AfterTime(self.last_log_time);
            let place = Place::Record { offset };
            self.stop(IngestError::Truncated {
                path: self.path.clone(),
                place,
                needed: PREFIX,
                available,
                after,
            });
            return;
        }
        let mut prefix = [0u8; PREFIX as usize];
        if let Err(e) = self.file.read_exact(&mut prefix) {
            return self.read_error(offset, e);
        }
        let opcode = prefix[0];
        let body_len = u64::from_le_bytes(prefix[1..].try_into().expect("8 bytes"));
        if body_len > available - PREFIX {
            let place = if opcode == op::CHUNK {
                Place::Chunk { offset }
            } else {
                Place::Record { offset }
            };
            let after = AfterTime(self.last_log_time);
            self.pos = self.len;
            self.stop(IngestError::Truncated {
                path: self.path.clone(),
                place,
                needed: PREFIX.saturating_add(body_len),
                available,
                after,
            });
            return;
        }
        self.pos = offset + PREFIX + body_len;
        match opcode {
            op::CHUNK if !self.in_summary => self.read_chunk(ctx, offset, &prefix, body_len),
            op::MESSAGE | op::SCHEMA | op::CHANNEL if !self.in_summary => {
                let mut body = std::mem::take(&mut self.scratch);
                body.resize(body_len as usize, 0);
                if let Err(e) = self.file.read_exact(&mut body) {
                    return self.read_error(offset, e);
                }
                self.handle_record(ctx, opcode, &body, Place::Record { offset });
                self.scratch = body;
            }
            op::FOOTER => self.read_footer(offset, body_len),
            _ => {
                if opcode == op::DATA_END {
                    self.in_summary = true;
                }
                if let Err(e) = self.file.seek_relative(body_len as i64) {
                    self.read_error(offset, e);
                }
            }
        }
    }

    fn read_footer(&mut self, offset: u64, body_len: u64) {
        let mut rest = vec![0u8; body_len as usize];
        if let Err(e) = self.file.read_exact(&mut rest) {
            return self.read_error(offset, e);
        }
        self.footer_seen = true;
        self.finished = true;
        let mut magic = [0u8; 8];
        let n = read_full(&mut self.file, &mut magic).unwrap_or(0);
        if n < MAGIC.len() || magic != MAGIC {
            self.errors.push_back(IngestError::BadRecord {
                path: self.path.clone(),
                place: Place::Record { offset: self.pos },
                detail: format!(
                    "found {} after the footer, expected the MCAP end magic",
                    hex(&magic[..n])
                ),
            });
        }
        self.pos = self.len;
        // Chunks the summary lists that the data section did not hold.
        if let Some(table) = self.index.as_mut() {
            for i in table.cursor..table.offsets.len() {
                self.errors.push_back(IngestError::MissingChunk {
                    path: self.path.clone(),
                    offset: table.offsets[i],
                    start: Secs(table.starts[i]),
                });
            }
            table.cursor = table.offsets.len();
        }
    }

    /// A chunk that declares more bytes than the ceiling is reported and skipped (its record
    /// length is intact, so reading resumes at the next record).
    fn skip_oversized(&mut self, offset: u64, start: u64, what: &str, n: u64, max: u64) {
        self.note_chunk_found(offset);
        self.errors.push_back(IngestError::BadChunk {
            path: self.path.clone(),
            offset,
            start: Secs(start),
            detail: format!(
                "declares {n} bytes {what}, more than the limit of {max} bytes read into memory \
                 at once (--max-record-mb); chunk skipped"
            ),
        });
    }

    fn note_chunk_found(&mut self, offset: u64) {
        let Some(table) = self.index.as_mut() else {
            return;
        };
        while table.cursor < table.offsets.len() && table.offsets[table.cursor] < offset {
            self.errors.push_back(IngestError::MissingChunk {
                path: self.path.clone(),
                offset: table.offsets[table.cursor],
                start: Secs(table.starts[table.cursor]),
            });
            table.cursor += 1;
        }
        if table.cursor < table.offsets.len() && table.offsets[table.cursor] == offset {
            table.cursor += 1;
        }
    }

    fn read_chunk(&mut self, ctx: &mut Ctx, offset: u64, prefix: &[u8; 9], body_len: u64) {
        let limit = ctx.max_record_bytes;
        if body_len > limit {
            // Not read into memory: its start time (the first field), then past it.
            let mut head = [0u8; 8];
            let start = match self.file.read_exact(&mut head) {
                Ok(()) => u64::from_le_bytes(head),
                Err(e) => return self.read_error(offset, e),
            };
            if let Err(e) = self.file.seek_relative(body_len as i64 - 8) {
                return self.read_error(offset, e);
            }
            return self.skip_oversized(offset, start, "long", body_len, limit);
        }
        let total = (PREFIX + body_len) as usize;
        let mut reader = self.chunk_reader.take().unwrap_or_else(|| {
            LinearReader::new_with_options(
                LinearReaderOptions::default()
                    .with_skip_start_magic(true)
                    .with_skip_end_magic(true)
                    .with_prevalidate_chunk_crcs(true)
                    .with_record_length_limit(limit as usize),
            )
        });
        let buf = reader.insert(total);
        buf[..PREFIX as usize].copy_from_slice(prefix);
        if let Err(e) = self.file.read_exact(&mut buf[PREFIX as usize..total]) {
            return self.read_error(offset, e);
        }
        let field = |at: usize| {
            (body_len as usize >= at + 8)
                .then(|| u64::from_le_bytes(buf[9 + at..17 + at].try_into().expect("8 bytes")))
        };
        // Message start time: the first field of the chunk header; the uncompressed size the
        // third, which the reader allocates before decompressing: bounded first.
        let start = field(0).unwrap_or(0);
        if let Some(size) = field(16).filter(|&n| n > limit) {
            self.chunk_reader = None;
            return self.skip_oversized(offset, start, "uncompressed", size, limit);
        }
        reader.notify_read(total);
        self.note_chunk_found(offset);
        self.raise_release(start.min(self.index_min_from(offset)));

        let mut yielded = false;
        let mut eof_sent = false;
        loop {
            match reader.next_event() {
                None => break,
                Some(Ok(LinearReadEvent::ReadRequest(n))) => {
                    if yielded && n == PREFIX as usize && !eof_sent {
                        // The chunk's records were yielded (so its header and data agreed with
                        // its length) and the reader asks for the next top-level record's
                        // opcode and length: it is at a record boundary and is kept for the
                        // next chunk.
                        self.chunk_reader = Some(reader);
                        break;
                    }
                    if eof_sent {
                        break;
                    }
                    // A chunk that claims more than its record holds: the end of input makes
                    // the reader say what is wrong (and it is not kept).
                    reader.notify_read(0);
                    eof_sent = true;
                }
                Some(Ok(LinearReadEvent::Record { opcode, data })) => {
                    yielded = true;
                    self.handle_record(ctx, opcode, data, Place::Chunk { offset });
                }
                Some(Err(e)) => {
                    let start = Secs(start);
                    let path = self.path.clone();
                    self.errors.push_back(match e {
                        McapError::BadChunkCrc { saved, calculated } => IngestError::BadChunkCrc {
                            path,
                            offset,
                            start,
                            saved,
                            computed: calculated,
                        },
                        McapError::DecompressionError(detail) => IngestError::BadChunk {
                            path,
                            offset,
                            start,
                            detail: format!(
                                "undecodable compressed data ({detail}); chunk skipped"
                            ),
                        },
                        McapError::UnexpectedEof | McapError::UnexpectedEoc => {
                            IngestError::BadChunk {
                                path,
                                offset,
                                start,
                                detail:
                                    "records run past the end of the chunk; rest of chunk skipped"
                                        .into(),
                            }
                        }
                        other => IngestError::BadChunk {
                            path,
                            offset,
                            start,
                            detail: one_line(&format!("{other}; rest of chunk skipped")),
                        },
                    });
                    break;
                }
            }
        }
        if self.index.is_some() {
            self.raise_release(self.index_min_from(offset + total as u64));
        }
    }

    fn bad_record(&mut self, place: Place, detail: String) {
        self.errors.push_back(IngestError::BadRecord {
            path: self.path.clone(),
            place,
            detail: one_line(&detail),
        });
    }

    fn handle_record(&mut self, ctx: &mut Ctx, opcode: u8, data: &[u8], place: Place) {
        if let Err(e) = declared_lengths_fit(opcode, data) {
            let what = if opcode == op::SCHEMA {
                "Schema"
            } else {
                "Channel"
            };
            return self.bad_record(place, format!("{what} record: {e}"));
        }
        match opcode {
            op::MESSAGE => self.handle_message(ctx, data, place),
            op::SCHEMA => match mcap::parse_record(opcode, data) {
                Ok(Record::Schema { header, .. }) => {
                    self.schemas
                        .entry(header.id)
                        .or_insert((header.name, header.encoding));
                }
                Ok(_) => {}
                Err(e) => self.bad_record(place, format!("Schema record: {e}")),
            },
            op::CHANNEL => match mcap::parse_record(opcode, data) {
                Ok(Record::Channel(ch)) => {
                    if self.channels.contains_key(&ch.id) {
                        return;
                    }
                    let schema = self.schemas.get(&ch.schema_id);
                    let state = match ctx.kind_of(&ch.topic) {
                        None => {
                            let type_name = schema.map_or("no schema", |s| s.0.as_str());
                            ctx.unknown_topic(&self.path, &ch.topic, type_name);
                            ChannelState::Ignored
                        }
                        Some(kind) => match check_channel(
                            &self.path,
                            &ch.topic,
                            kind,
                            schema.map(|s| s.0.as_str()),
                            schema.map(|s| s.1.as_str()),
                            &ch.message_encoding,
                        ) {
                            None => ChannelState::Input {
                                kind,
                                topic: ch.topic.clone(),
                            },
                            Some(err) => {
                                self.errors.push_back(err);
                                ChannelState::Bad
                            }
                        },
                    };
                    self.channels.insert(ch.id, state);
                }
                Ok(_) => {}
                Err(e) => self.bad_record(place, format!("Channel record: {e}")),
            },
            _ => {}
        }
    }

    fn handle_message(&mut self, ctx: &mut Ctx, data: &[u8], place: Place) {
        if data.len() < MESSAGE_HEADER {
            return self.bad_record(place, format!("Message record of {} bytes", data.len()));
        }
        let channel = u16::from_le_bytes([data[0], data[1]]);
        let log_time = u64::from_le_bytes(data[6..14].try_into().expect("8 bytes"));
        let publish_time = u64::from_le_bytes(data[14..22].try_into().expect("8 bytes"));
        if let Place::Record { offset } = place {
            // An unchunked message: later records cannot be earlier than it (no index to say
            // otherwise), so everything up to its time may go.
            self.raise_release(log_time.min(self.index_min_from(offset)));
        }
        self.last_log_time = Some(self.last_log_time.map_or(log_time, |t| t.max(log_time)));
        let (kind, topic) = match self.channels.get(&channel) {
            Some(ChannelState::Input { kind, topic }) => (*kind, topic),
            Some(_) => return,
            None => {
                if self.unknown_channels.insert(channel) {
                    self.errors.push_back(IngestError::UnknownChannel {
                        path: self.path.clone(),
                        place,
                        channel,
                    });
                }
                return;
            }
        };
        let cdr = &data[MESSAGE_HEADER..];
        let frame = match kind.decode(cdr) {
            Ok(frame) => frame,
            Err(source) => {
                let topic = topic.clone();
                self.errors.push_back(IngestError::Cdr {
                    path: self.path.clone(),
                    place,
                    topic,
                    log_time: Secs(log_time),
                    type_name: kind.type_name(),
                    source,
                });
                return;
            }
        };
        let item = Received {
            log_time_ns: log_time,
            publish_time_ns: publish_time,
            topic: topic.clone(),
            frame,
            raw: ctx.raw_copy(cdr),
        };
        self.seq += 1;
        self.held_bytes += item.raw.len() as u64;
        self.heap.push(Reverse(Held {
            log_time,
            seq: self.seq,
            item,
        }));
    }
}

/// Reads into `buf` until it is full or the file ends; returns the bytes read.
fn read_full(r: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

/// (chunk offset, earliest log time) of every Chunk Index in the summary section; `Ok(None)`
/// when the file has no intact footer or no summary (then the linear pass tells what is wrong).
fn read_chunk_index(path: &Path, len: u64) -> Result<Option<Vec<(u64, u64)>>> {
    if len < MAGIC.len() as u64 + TAIL {
        return Ok(None);
    }
    let read_err = |offset, source| IngestError::Read {
        path: path.to_path_buf(),
        offset,
        source,
    };
    let mut file = File::open(path).map_err(|source| IngestError::Open {
        path: path.to_path_buf(),
        source,
    })?;
    let footer_offset = len - TAIL;
    let mut tail = [0u8; TAIL as usize];
    file.seek(SeekFrom::Start(footer_offset))
        .map_err(|e| read_err(footer_offset, e))?;
    file.read_exact(&mut tail)
        .map_err(|e| read_err(footer_offset, e))?;
    let footer_len = u64::from_le_bytes(tail[1..9].try_into().expect("8 bytes"));
    if tail[0] != op::FOOTER || footer_len != 20 || &tail[29..] != MAGIC {
        return Ok(None);
    }
    let summary_start = u64::from_le_bytes(tail[9..17].try_into().expect("8 bytes"));
    if summary_start == 0 {
        return Ok(None);
    }
    let bad = |detail: String| IngestError::BadSummary {
        path: path.to_path_buf(),
        offset: summary_start,
        detail: one_line(&detail),
    };
    if summary_start < MAGIC.len() as u64 || summary_start > footer_offset {
        return Err(bad(format!(
            "footer points outside the file (summary start {summary_start})"
        )));
    }
    let mut summary = vec![0u8; (footer_offset - summary_start) as usize];
    file.seek(SeekFrom::Start(summary_start))
        .map_err(|e| read_err(summary_start, e))?;
    file.read_exact(&mut summary)
        .map_err(|e| read_err(summary_start, e))?;
    let mut entries = Vec::new();
    let mut at = 0usize;
    while at < summary.len() {
        if summary.len() - at < PREFIX as usize {
            return Err(bad(format!(
                "record at offset {} is cut short",
                summary_start + at as u64
            )));
        }
        let opcode = summary[at];
        let body_len = u64::from_le_bytes(summary[at + 1..at + 9].try_into().expect("8 bytes"));
        let body_start = at + PREFIX as usize;
        if body_len > (summary.len() - body_start) as u64 {
            return Err(bad(format!(
                "record at offset {} runs past the footer",
                summary_start + at as u64
            )));
        }
        let body = &summary[body_start..body_start + body_len as usize];
        if opcode == op::CHUNK_INDEX {
            if let Err(e) = declared_lengths_fit(opcode, body) {
                return Err(bad(format!(
                    "Chunk Index at offset {}: {e}",
                    summary_start + at as u64
                )));
            }
            match mcap::parse_record(opcode, body) {
                Ok(Record::ChunkIndex(ci)) => {
                    entries.push((ci.chunk_start_offset, ci.message_start_time))
                }
                Ok(_) => {}
                Err(e) => {
                    return Err(bad(format!(
                        "Chunk Index at offset {}: {e}",
                        summary_start + at as u64
                    )))
                }
            }
        }
        at = body_start + body_len as usize;
    }
    Ok(Some(entries))
}

/// Checks that every length-prefixed field of a Schema, Channel or Chunk Index record (MCAP
/// spec: strings and byte arrays with a `u32` length, maps with a `u32` byte length) fits in
/// the record's `body`, before `mcap::parse_record` reserves memory for each declared length:
/// a 4 GiB string length in a record of a few bytes is refused here, not allocated.
fn declared_lengths_fit(opcode: u8, body: &[u8]) -> std::result::Result<(), String> {
    struct Walk<'a> {
        body: &'a [u8],
        at: usize,
    }
    impl Walk<'_> {
        fn skip(&mut self, n: u64, what: &str) -> std::result::Result<(), String> {
            let left = (self.body.len() - self.at) as u64;
            if n > left {
                return Err(format!(
                    "{what} of {n} bytes at byte {} runs past the record's {} bytes",
                    self.at,
                    self.body.len()
                ));
            }
            self.at += n as usize;
            Ok(())
        }
        fn len_u32(&mut self, what: &str) -> std::result::Result<u64, String> {
            let at = self.at;
            self.skip(4, what)?;
            Ok(u32::from_le_bytes(self.body[at..at + 4].try_into().expect("4 bytes")) as u64)
        }
        /// A string or byte array: its `u32` length, then the bytes.
        fn sized(&mut self, what: &str) -> std::result::Result<(), String> {
            let n = self.len_u32(what)?;
            self.skip(n, what)
        }
        /// A map of strings: its `u32` byte length, then key and value strings inside it.
        fn string_map(&mut self, what: &str) -> std::result::Result<(), String> {
            let n = self.len_u32(what)?;
            let start = self.at;
            self.skip(n, what)?;
            let mut inner = Walk {
                body: &self.body[start..self.at],
                at: 0,
            };
            while inner.at < inner.body.len() {
                inner.sized("map key")?;
                inner.sized("map value")?;
            }
            Ok(())
        }
    }
    let mut w = Walk { body, at: 0 };
    match opcode {
        op::SCHEMA => {
            w.skip(2, "schema id")?;
            w.sized("schema name")?;
            w.sized("schema encoding")?;
            w.sized("schema data")
        }
        op::CHANNEL => {
            w.skip(4, "channel and schema ids")?;
            w.sized("topic")?;
            w.sized("message encoding")?;
            w.string_map("metadata")
        }
        op::CHUNK_INDEX => {
            w.skip(32, "times, offset and length")?;
            w.sized("message index offsets")?;
            w.skip(8, "message index length")?;
            w.sized("compression")?;
            w.skip(16, "sizes")
        }
        _ => Ok(()),
    }
}
