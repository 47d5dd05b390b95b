//! Ingest: bags written by our recorder, by the `mcap` crate's writer in rosbag2's default
//! layouts (uncompressed, no chunk CRC, unchunked, no summary, split directories), and db3 files
//! made with rusqlite are read back and compared with what was written. Damaged files are built
//! by cutting or flipping bytes at places located with the `mcap` crate's own summary reader.

use std::collections::BTreeMap;
use std::path::Path;

use corrmon::ingest::{open_bag, Frame, IngestError, Received, Topics};
use corrmon::msg::{self, AccelChunk, DiagnosticArray, Header, RosMessage, Time, TrackPosition};
use corrmon::record::Recorder;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const T0: u64 = 1_700_000_000_000_000_000;
const ACCEL: &str = "/corrmon/accel";
const POSITION: &str = "/corrmon/position";

fn accel(rng: &mut ChaCha8Rng, stamp_ns: u64, n: usize) -> AccelChunk {
    AccelChunk {
        header: Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: String::new(),
        },
        sensor_id: format!("ab-{}", rng.gen_range(1..5)),
        location: AccelChunk::LOCATION_AXLE_BOX,
        side: rng.gen_range(0..2),
        axis: AccelChunk::AXIS_VERTICAL,
        wheelset: 1,
        chainage_m: f64::NAN,
        sample_rate_hz: 5000.0,
        samples: (0..n).map(|_| rng.gen_range(-50.0f32..50.0)).collect(),
    }
}

fn position(stamp_ns: u64, chainage_m: f64) -> TrackPosition {
    TrackPosition {
        header: Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: "map".into(),
        },
        line_id: "demo-line".into(),
        chainage_m,
        speed_mps: 16.5,
    }
}

/// What was written: (log time, topic, CDR bytes). CDR bytes are the oracle for equality
/// (AccelChunk holds NaN, so frames are compared through their encoding).
type Written = Vec<(u64, String, Vec<u8>)>;

fn encoded(frame: &Frame) -> Vec<u8> {
    match frame {
        Frame::Accel(m) => msg::encode(m).unwrap(),
        Frame::Position(m) => msg::encode(m).unwrap(),
    }
}

struct Read {
    items: Vec<Received>,
    errors: Vec<IngestError>,
    warnings: Vec<String>,
    bytes_done: u64,
    bytes_total: u64,
}

fn read_all(path: &Path) -> Read {
    let mut reader = open_bag(path, &Topics::default()).unwrap();
    let mut items = Vec::new();
    let mut errors = Vec::new();
    while let Some(item) = reader.next_item() {
        match item {
            Ok(r) => items.push(r),
            Err(e) => errors.push(e),
        }
    }
    Read {
        items,
        errors,
        warnings: reader.take_warnings(),
        bytes_done: reader.bytes_done(),
        bytes_total: reader.bytes_total(),
    }
}

fn as_written(items: &[Received]) -> Written {
    items
        .iter()
        .map(|r| {
            assert_eq!(
                encoded(&r.frame),
                r.raw,
                "decoded frame re-encodes to the stored bytes"
            );
            (r.log_time_ns, r.topic.clone(), r.raw.clone())
        })
        .collect()
}

fn sorted(mut w: Written) -> Written {
    w.sort_by_key(|e| e.0);
    w
}

/// Writes `n` accel messages (plus a position every 4th) in log-time order with the recorder.
fn record_in_order(path: &Path, n: usize, samples: usize, seed: u64) -> Written {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut rec = Recorder::create(path, corrmon::record::SIM_COMPRESSION).unwrap();
    let mut written = Vec::new();
    for i in 0..n as u64 {
        let t = T0 + i * 1_000_000;
        let m = accel(&mut rng, t - 500, samples);
        rec.write(ACCEL, t, t - 500, &m).unwrap();
        written.push((t, ACCEL.to_string(), msg::encode(&m).unwrap()));
        if i % 4 == 0 {
            let p = position(t + 1, i as f64);
            rec.write(POSITION, t + 1, t + 1, &p).unwrap();
            written.push((t + 1, POSITION.to_string(), msg::encode(&p).unwrap()));
        }
    }
    rec.finish().unwrap();
    written
}

/// Log times of the messages in each chunk, in file order, by the `mcap` crate's reader.
fn chunk_contents(bytes: &[u8]) -> Vec<(mcap::records::ChunkIndex, Vec<u64>)> {
    let summary = mcap::read::Summary::read(bytes).unwrap().unwrap();
    let mut chunks = summary.chunk_indexes.clone();
    chunks.sort_by_key(|c| c.chunk_start_offset);
    chunks
        .into_iter()
        .map(|c| {
            let times = summary
                .stream_chunk(bytes, &c)
                .unwrap()
                .map(|m| m.unwrap().log_time)
                .collect();
            (c, times)
        })
        .collect()
}

fn without_chunk(written: &Written, times: &[u64]) -> Written {
    written
        .iter()
        .filter(|w| !times.contains(&w.0))
        .cloned()
        .collect()
}

fn one_line(e: &IngestError) -> String {
    let s = e.to_string();
    assert!(!s.contains('\n'), "error is one line: {s}");
    s
}

#[test]
fn round_trip_in_log_time_order_when_written_out_of_order_across_chunks() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("shuffled.mcap");
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut times: Vec<u64> = (0..500u64).map(|i| T0 + i * 2_000_000).collect();
    // Shuffle by random swaps between nearby and far positions.
    for i in (1..times.len()).rev() {
        let j = rng.gen_range(0..=i);
        times.swap(i, j);
    }
    let mut rec = Recorder::create(&path, corrmon::record::SIM_COMPRESSION).unwrap();
    let mut written = Vec::new();
    for (k, &t) in times.iter().enumerate() {
        if k % 5 == 0 {
            let p = position(t + 7, k as f64);
            rec.write(POSITION, t + 7, t + 7, &p).unwrap();
            written.push((t + 7, POSITION.to_string(), msg::encode(&p).unwrap()));
        }
        let m = accel(&mut rng, t, 2000);
        rec.write(ACCEL, t, t, &m).unwrap();
        written.push((t, ACCEL.to_string(), msg::encode(&m).unwrap()));
        // A topic that is not an input: ignored and reported once.
        rec.write("/diagnostics", t, t, &DiagnosticArray::default())
            .unwrap();
    }
    rec.finish().unwrap();

    let bytes = std::fs::read(&path).unwrap();
    let chunks = chunk_contents(&bytes);
    assert!(
        chunks.len() >= 4,
        "test needs several chunks, got {}",
        chunks.len()
    );
    let overlapping = chunks
        .windows(2)
        .any(|w| w[1].0.message_start_time < w[0].0.message_end_time);
    assert!(
        overlapping,
        "chunks must overlap in time for this test to mean something"
    );

    let read = read_all(&path);
    assert!(read.errors.is_empty(), "{:?}", read.errors);
    assert_eq!(as_written(&read.items), sorted(written));
    assert_eq!(read.warnings.len(), 1, "{:?}", read.warnings);
    assert!(
        read.warnings[0].contains("/diagnostics") && read.warnings[0].contains("shuffled.mcap")
    );
    assert_eq!(read.bytes_done, read.bytes_total);
    assert_eq!(read.bytes_total, bytes.len() as u64);
    // Publish time = header stamp as written.
    for r in &read.items {
        let stamp = match &r.frame {
            Frame::Accel(m) => m.header.stamp.as_nanos(),
            Frame::Position(m) => m.header.stamp.as_nanos(),
        };
        assert_eq!(r.publish_time_ns, stamp);
    }
}

/// Writes a file with the crate's writer in one of rosbag2's layouts.
fn write_with_mcap_crate(
    path: &Path,
    options: mcap::WriteOptions,
    msgs: &Written,
    types: &[(&str, &str, String)],
) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = options.profile("ros2").create(file).unwrap();
    let mut ids = BTreeMap::new();
    for (topic, type_name, schema) in types {
        let sid = w
            .add_schema(type_name, "ros2msg", schema.as_bytes())
            .unwrap();
        let cid = w.add_channel(sid, topic, "cdr", &BTreeMap::new()).unwrap();
        ids.insert(topic.to_string(), cid);
    }
    for (seq, (t, topic, data)) in msgs.iter().enumerate() {
        let header = mcap::records::MessageHeader {
            channel_id: ids[topic],
            sequence: seq as u32,
            log_time: *t,
            publish_time: *t,
        };
        w.write_to_known_channel(&header, data).unwrap();
    }
    w.finish().unwrap();
}

fn input_types() -> Vec<(&'static str, &'static str, String)> {
    vec![
        (ACCEL, AccelChunk::TYPE_NAME, AccelChunk::schema_text()),
        (
            POSITION,
            TrackPosition::TYPE_NAME,
            TrackPosition::schema_text(),
        ),
    ]
}

fn make_messages(n: u64, seed: u64) -> Written {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    for i in 0..n {
        let t = T0 + i * 1_000_000;
        out.push((
            t,
            ACCEL.to_string(),
            msg::encode(&accel(&mut rng, t, 300)).unwrap(),
        ));
        out.push((
            t + 3,
            POSITION.to_string(),
            msg::encode(&position(t + 3, i as f64)).unwrap(),
        ));
    }
    out
}

#[test]
fn rosbag2_directory_with_two_split_files_in_rosbag2_default_layout() {
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("run_bag");
    std::fs::create_dir(&bag).unwrap();
    let all = make_messages(400, 11);
    let (first, second) = all.split_at(500);
    let mut types = input_types();
    types.push((
        "/tf",
        "tf2_msgs/msg/TFMessage",
        "geometry_msgs/TransformStamped[] transforms\n".into(),
    ));
    let mut first = first.to_vec();
    first.push((T0 + 5, "/tf".into(), vec![0, 1, 0, 0, 0, 0, 0, 0]));
    first.sort_by_key(|m| m.0);
    // rosbag2's plugin defaults: no chunk compression, no chunk CRC.
    let rosbag2_default = || {
        mcap::WriteOptions::new()
            .compression(None)
            .calculate_chunk_crcs(false)
            .chunk_size(Some(64 * 1024))
    };
    write_with_mcap_crate(
        &bag.join("run_bag_0.mcap"),
        rosbag2_default(),
        &first,
        &types,
    );
    // The "fastwrite" preset: no chunks at all.
    let second = second.to_vec();
    write_with_mcap_crate(
        &bag.join("run_bag_1.mcap"),
        rosbag2_default().use_chunks(false),
        &second,
        &types,
    );
    std::fs::write(
        bag.join("metadata.yaml"),
        "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  \
         duration:\n    nanoseconds: 400000000\n  starting_time:\n    nanoseconds_since_epoch: 1700000000000000000\n  \
         message_count: 801\n  topics_with_message_count: []\n  compression_format: \"\"\n  compression_mode: \"\"\n  \
         relative_file_paths:\n    - run_bag_0.mcap\n    - run_bag_1.mcap\n  files: []\n  custom_data: ~\n  ros_distro: jazzy\n",
    )
    .unwrap();
    let read = read_all(&bag);
    assert!(read.errors.is_empty(), "{:?}", read.errors);
    assert_eq!(as_written(&read.items), all.to_vec());
    assert_eq!(read.warnings.len(), 1, "{:?}", read.warnings);
    assert!(read.warnings[0].contains("/tf (tf2_msgs/msg/TFMessage)"));
    assert_eq!(read.bytes_done, read.bytes_total);

    // Without metadata.yaml (recorder killed) the split files are still found, in order.
    std::fs::remove_file(bag.join("metadata.yaml")).unwrap();
    let read = read_all(&bag);
    assert!(read.errors.is_empty(), "{:?}", read.errors);
    assert_eq!(as_written(&read.items), all.to_vec());
    assert!(
        read.warnings.iter().any(|w| w.contains("no metadata.yaml")),
        "{:?}",
        read.warnings
    );
}

/// Writes `msgs` with the crate's writer in chunks of `chunk_size` bytes and no summary
/// section (a recording cut off before its end), and checks that there is none.
fn write_without_summary(path: &Path, chunk_size: u64, msgs: &Written) {
    let options = mcap::WriteOptions::new()
        .chunk_size(Some(chunk_size))
        .emit_statistics(false)
        .emit_summary_offsets(false)
        .emit_chunk_indexes(false)
        .emit_attachment_indexes(false)
        .emit_metadata_indexes(false)
        .repeat_channels(false)
        .repeat_schemas(false);
    write_with_mcap_crate(path, options, msgs, &input_types());
    assert!(mcap::read::Summary::read(&std::fs::read(path).unwrap())
        .unwrap()
        .is_none());
}

#[test]
fn bag_without_summary_section_reads_fully_without_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nosummary.mcap");
    let all = make_messages(300, 12);
    write_without_summary(&path, 32 * 1024, &all);
    let read = read_all(&path);
    assert!(read.errors.is_empty(), "{:?}", read.errors);
    assert!(read.warnings.is_empty(), "{:?}", read.warnings);
    assert_eq!(as_written(&read.items), all);
}

#[test]
fn bag_cut_off_inside_a_chunk_delivers_every_whole_chunk_then_one_error() {
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("full.mcap");
    let written = record_in_order(&full, 400, 2000, 3);
    let bytes = std::fs::read(&full).unwrap();
    let chunks = chunk_contents(&bytes);
    assert!(chunks.len() >= 3);
    let (cut_chunk, _) = &chunks[2];
    let cut_at = (cut_chunk.chunk_start_offset + cut_chunk.chunk_length / 2) as usize;
    let path = dir.path().join("cut.mcap");
    std::fs::write(&path, &bytes[..cut_at]).unwrap();

    let read = read_all(&path);
    let delivered: Vec<u64> = chunks[..2].iter().flat_map(|c| c.1.clone()).collect();
    let expected: Written = written
        .iter()
        .filter(|w| delivered.contains(&w.0))
        .cloned()
        .collect();
    assert_eq!(as_written(&read.items), expected);
    assert_eq!(read.errors.len(), 1, "{:?}", read.errors);
    let e = &read.errors[0];
    assert!(e.is_damage());
    let text = one_line(e);
    assert!(
        text.starts_with(&format!(
            "{}: chunk at offset {}:",
            path.display(),
            cut_chunk.chunk_start_offset
        )),
        "{text}"
    );
    assert!(text.contains("recording cut off"), "{text}");

    // Cut exactly between two chunks: no footer.
    let path = dir.path().join("cut2.mcap");
    std::fs::write(&path, &bytes[..cut_chunk.chunk_start_offset as usize]).unwrap();
    let read = read_all(&path);
    assert_eq!(as_written(&read.items), expected);
    assert_eq!(read.errors.len(), 1, "{:?}", read.errors);
    assert!(
        matches!(read.errors[0], IngestError::NoFooter { offset, .. } if offset == cut_chunk.chunk_start_offset)
    );
    assert!(one_line(&read.errors[0]).contains("without footer"));
}

/// Flips bytes in chunk 1 of a recorder-written file and checks that exactly that chunk is lost.
fn damaged_chunk(
    name: &str,
    mut damage: impl FnMut(&mut Vec<u8>, &mcap::records::ChunkIndex),
) -> (Read, u64, Written) {
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("full.mcap");
    let written = record_in_order(&full, 300, 2000, 5);
    let mut bytes = std::fs::read(&full).unwrap();
    let chunks = chunk_contents(&bytes);
    assert!(chunks.len() >= 3);
    let (index, times) = &chunks[1];
    damage(&mut bytes, index);
    let path = dir.path().join(name);
    std::fs::write(&path, &bytes).unwrap();
    let read = read_all(&path);
    assert_eq!(
        as_written(&read.items),
        without_chunk(&written, times),
        "all other chunks delivered"
    );
    assert_eq!(read.errors.len(), 1, "{:?}", read.errors);
    assert!(read.errors[0].is_damage());
    let text = one_line(&read.errors[0]);
    let start_s = format!("log time {}.", index.message_start_time / 1_000_000_000);
    assert!(
        text.starts_with(&format!(
            "{}: chunk at offset {} ({start_s}",
            path.display(),
            index.chunk_start_offset
        )),
        "{text}"
    );
    (read, index.chunk_start_offset, written)
}

#[test]
fn flipped_crc_is_reported_with_saved_and_computed_values() {
    let mut original = 0u32;
    let (read, _, _) = damaged_chunk("crc.mcap", |bytes, index| {
        // uncompressed_crc sits after opcode, length and three u64 fields.
        let at = index.chunk_start_offset as usize + 9 + 24;
        original = u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
        bytes[at] ^= 0x01;
    });
    match &read.errors[0] {
        IngestError::BadChunkCrc {
            saved, computed, ..
        } => {
            assert_eq!(*computed, original);
            assert_eq!(*saved, original ^ 0x01);
        }
        other => panic!("expected a CRC error, got {other}"),
    }
    assert!(read.errors[0]
        .to_string()
        .contains(&format!("computed {original:#010x}")));
}

#[test]
fn flipped_byte_in_compressed_data_loses_only_that_chunk() {
    let (read, _, _) = damaged_chunk("flip.mcap", |bytes, index| {
        let at = index.compressed_data_offset().unwrap() + index.compressed_size / 2;
        bytes[at as usize] ^= 0x40;
    });
    assert!(matches!(
        read.errors[0],
        IngestError::BadChunkCrc { .. } | IngestError::BadChunk { .. }
    ));
}

/// A chunk header whose sizes disagree with its record (the compressed size larger or smaller
/// than the data, the uncompressed size larger than what the data holds) loses that chunk
/// only: the chunk reader, kept from one clean chunk to the next, must not carry the damaged
/// chunk's state into the following chunks.
#[test]
fn chunk_header_sizes_that_disagree_with_the_record_lose_only_that_chunk() {
    // Chunk header after opcode and length: start, end, uncompressed size (u64 each),
    // uncompressed CRC (u32), compression string (u32 length + "zstd"), compressed size (u64).
    let uncompressed_size_at = 9 + 16;
    let compressed_size_at = 9 + 28 + 4 + 4;
    for (name, field, delta) in [
        ("compressed_more.mcap", compressed_size_at, 9i64),
        ("compressed_less.mcap", compressed_size_at, -9),
        ("uncompressed_more.mcap", uncompressed_size_at, 9),
    ] {
        let (read, _, _) = damaged_chunk(name, |bytes, index| {
            let at = index.chunk_start_offset as usize + field;
            let v = u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap());
            bytes[at..at + 8].copy_from_slice(&(v as i64 + delta).to_le_bytes());
        });
        assert!(
            matches!(
                read.errors[0],
                IngestError::BadChunk { .. } | IngestError::BadChunkCrc { .. }
            ),
            "{name}: {}",
            read.errors[0]
        );
    }
}

/// A hostile uncompressed size (2^40, 2^63 − 1: an allocation the machine cannot make, an
/// overflow) is refused before anything is allocated: that chunk is reported with the declared
/// size and the ceiling, every other chunk is delivered, nothing panics or aborts.
#[test]
fn hostile_uncompressed_size_is_refused_before_allocation() {
    let uncompressed_size_at = 9 + 16;
    for size in [1u64 << 40, (1u64 << 63) - 1, u64::MAX] {
        let (read, _, _) = damaged_chunk("hostile.mcap", |bytes, index| {
            let at = index.chunk_start_offset as usize + uncompressed_size_at;
            bytes[at..at + 8].copy_from_slice(&size.to_le_bytes());
        });
        let text = read.errors[0].to_string();
        assert!(
            text.contains(&format!("declares {size} bytes uncompressed"))
                && text.contains(&format!(
                    "limit of {} bytes",
                    corrmon::ingest::DEFAULT_MAX_RECORD_BYTES
                )),
            "{text}"
        );
    }
}

/// With a ceiling below the chunks' record lengths, each chunk is reported at its own offset
/// with what it declares over the ceiling (so the reader stepped over each record it did not
/// read and found the next one where it starts) and nothing else goes wrong.
#[test]
fn chunks_longer_than_the_ceiling_are_skipped_each_at_its_offset() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("big_chunks.mcap");
    record_in_order(&path, 300, 2000, 5);
    let chunks = chunk_contents(&std::fs::read(&path).unwrap());
    let smallest = chunks.iter().map(|(c, _)| c.chunk_length).min().unwrap();
    let mut reader = open_bag(&path, &Topics::default()).unwrap();
    reader.set_max_record_bytes(smallest - 1);
    let mut errors = Vec::new();
    while let Some(item) = reader.next_item() {
        match item {
            Ok(r) => panic!(
                "a message of a refused chunk delivered at {}",
                r.log_time_ns
            ),
            Err(e) => errors.push(one_line(&e)),
        }
    }
    let limit = smallest - 1;
    // The record (index length less opcode and length prefix) when it is over the ceiling,
    // else the uncompressed size it declares (compressed data are smaller than that).
    let expected: Vec<(String, String)> = chunks
        .iter()
        .map(|(c, _)| {
            let body = c.chunk_length - 9;
            let what = if body > limit {
                format!("declares {body} bytes long, more than the limit of {limit} bytes")
            } else {
                assert!(c.uncompressed_size > limit);
                let n = c.uncompressed_size;
                format!("declares {n} bytes uncompressed, more than the limit of {limit} bytes")
            };
            let place = format!(
                "{}: chunk at offset {} (log time {}.",
                path.display(),
                c.chunk_start_offset,
                c.message_start_time / 1_000_000_000
            );
            (place, what)
        })
        .collect();
    assert_eq!(errors.len(), expected.len(), "{errors:?}");
    assert!(
        errors.iter().any(|e| e.contains("bytes long")),
        "{errors:?}"
    );
    for (e, (place, what)) in errors.iter().zip(&expected) {
        assert!(e.starts_with(place) && e.contains(what), "{e}");
    }
}

/// The summary's chunk index of the last chunk claims it starts before every other message:
/// an exact reorder would hold the whole bag until that chunk is read. The reorder buffer is
/// bounded instead: past the bag's ceiling the earliest messages go out (a warning says so),
/// and every message is still delivered exactly once, in log-time order here (the claim was
/// false).
#[test]
fn reorder_buffer_is_bounded_when_a_late_chunk_claims_an_early_start() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("early_claim.mcap");
    let written = record_in_order(&path, 300, 2000, 5);
    let mut bytes = std::fs::read(&path).unwrap();
    let chunks = chunk_contents(&bytes);
    let (last, _) = chunks.last().unwrap();
    // The last chunk index record: opcode, length, then start, end and the chunk's offset.
    let mut key = Vec::new();
    key.extend_from_slice(&last.message_start_time.to_le_bytes());
    key.extend_from_slice(&last.message_end_time.to_le_bytes());
    key.extend_from_slice(&last.chunk_start_offset.to_le_bytes());
    let at = bytes
        .windows(key.len())
        .rposition(|w| w == key.as_slice())
        .unwrap();
    assert_eq!(bytes[at - 9], 0x08, "a chunk index record");
    bytes[at..at + 8].copy_from_slice(&(T0 - 1).to_le_bytes());
    std::fs::write(&path, &bytes).unwrap();
    // A ceiling that every chunk fits, a small part of the bag.
    let largest = chunks
        .iter()
        .map(|(c, _)| c.uncompressed_size)
        .max()
        .unwrap();
    assert!(largest * 3 < bytes.len() as u64 * 2);
    let mut reader = open_bag(&path, &Topics::default()).unwrap();
    reader.set_max_record_bytes(largest);
    let mut items = Vec::new();
    while let Some(item) = reader.next_item() {
        items.push(item.unwrap());
    }
    let warnings = reader.take_warnings();
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("reorder buffer reached its bound")),
        "{warnings:?}"
    );
    assert_eq!(as_written(&items), sorted(written));
}

#[test]
fn bad_zstd_frame_is_reported_and_skipped() {
    let (read, _, _) = damaged_chunk("zstd.mcap", |bytes, index| {
        let at = index.compressed_data_offset().unwrap() as usize;
        bytes[at..at + 4].copy_from_slice(&[0, 0, 0, 0]);
    });
    assert!(
        matches!(read.errors[0], IngestError::BadChunk { .. }),
        "{}",
        read.errors[0]
    );
    assert!(read.errors[0]
        .to_string()
        .contains("undecodable compressed data"));
}

#[test]
fn unknown_schema_on_a_known_topic_is_an_error_and_other_topics_still_read() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("imu.mcap");
    let all = make_messages(50, 13);
    let types = vec![
        (
            ACCEL,
            "sensor_msgs/msg/Imu",
            "std_msgs/Header header\n".to_string(),
        ),
        (
            POSITION,
            TrackPosition::TYPE_NAME,
            TrackPosition::schema_text(),
        ),
    ];
    write_with_mcap_crate(&path, mcap::WriteOptions::new(), &all, &types);
    let read = read_all(&path);
    let positions: Written = all.iter().filter(|w| w.1 == POSITION).cloned().collect();
    assert_eq!(as_written(&read.items), positions);
    assert_eq!(
        read.errors.len(),
        1,
        "reported once, not per message: {:?}",
        read.errors
    );
    let text = one_line(&read.errors[0]);
    assert_eq!(
        text,
        format!(
            "{}: topic /corrmon/accel: type is \"sensor_msgs/msg/Imu\", expected \"corrmon_msgs/msg/AccelChunk\"",
            path.display()
        )
    );
    assert!(read.errors[0].is_damage());
}

#[test]
fn undecodable_cdr_in_one_message_is_reported_and_the_rest_delivered() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cdr.mcap");
    let mut all = make_messages(40, 14);
    let bad_time = all[20].0;
    assert_eq!(all[20].1, ACCEL);
    all[20].2.truncate(30);
    let mut rec = Recorder::create(&path, corrmon::record::SIM_COMPRESSION).unwrap();
    for (t, topic, data) in &all {
        let (ty, schema) = if topic == ACCEL {
            (AccelChunk::TYPE_NAME, AccelChunk::schema_text())
        } else {
            (TrackPosition::TYPE_NAME, TrackPosition::schema_text())
        };
        rec.write_raw(topic, ty, &schema, *t, *t, data).unwrap();
    }
    rec.finish().unwrap();
    let read = read_all(&path);
    // (Compared as written: the chunks' NaN chainage is not equal to itself.)
    let mut expected = all.clone();
    expected.remove(20);
    assert_eq!(as_written(&read.items), expected);
    assert_eq!(read.errors.len(), 1);
    let text = one_line(&read.errors[0]);
    let when = format!(
        "log time {}.{:09} s",
        bad_time / 1_000_000_000,
        bad_time % 1_000_000_000
    );
    assert!(
        text.contains(&when) && text.contains("topic /corrmon/accel"),
        "{text}"
    );
    assert!(
        text.contains("undecodable corrmon_msgs/msg/AccelChunk"),
        "{text}"
    );
}

#[test]
fn empty_not_mcap_and_missing_files_fail_at_open_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let empty = dir.path().join("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    let e = open_bag(&empty, &Topics::default()).err().unwrap();
    assert!(
        matches!(e, IngestError::Empty { .. }) && e.is_damage(),
        "{e}"
    );

    let text = dir.path().join("notes.mcap");
    std::fs::write(&text, b"hello, this is not a bag\n").unwrap();
    let e = open_bag(&text, &Topics::default()).err().unwrap();
    assert!(
        matches!(e, IngestError::BadMagic { .. }) && e.is_damage(),
        "{e}"
    );
    assert!(
        one_line(&e).contains("starts with 68 65 6C 6C 6F 2C 20 74"),
        "{e}"
    );

    let missing = dir.path().join("nope.mcap");
    let e = open_bag(&missing, &Topics::default()).err().unwrap();
    assert!(
        matches!(e, IngestError::NotFound { .. }) && !e.is_damage(),
        "{e}"
    );
    assert!(one_line(&e).contains("nope.mcap"));

    let plain_dir = dir.path().join("empty_dir");
    std::fs::create_dir(&plain_dir).unwrap();
    let e = open_bag(&plain_dir, &Topics::default()).err().unwrap();
    assert!(
        matches!(e, IngestError::NotABag { .. }) && !e.is_damage(),
        "{e}"
    );
}

/// Creates the tables of rosbag2's sqlite3 storage (Humble layout).
fn make_db3(path: &Path, topics: &[(i64, &str, &str)], rows: &[(i64, i64, &[u8])]) {
    let conn = rusqlite::Connection::open(path).unwrap();
    conn.execute_batch(
        "CREATE TABLE schema(schema_version INTEGER PRIMARY KEY,ros_distro TEXT NOT NULL);
         CREATE TABLE metadata(id INTEGER PRIMARY KEY,metadata_version INTEGER NOT NULL,metadata TEXT NOT NULL);
         CREATE TABLE topics(id INTEGER PRIMARY KEY,name TEXT NOT NULL,type TEXT NOT NULL,
                             serialization_format TEXT NOT NULL,offered_qos_profiles TEXT NOT NULL);
         CREATE TABLE messages(id INTEGER PRIMARY KEY,topic_id INTEGER NOT NULL,timestamp INTEGER NOT NULL,
                               data BLOB NOT NULL);
         CREATE INDEX timestamp_idx ON messages (timestamp ASC);",
    )
    .unwrap();
    for (id, name, ty) in topics {
        conn.execute(
            "INSERT INTO topics VALUES (?1, ?2, ?3, 'cdr', '')",
            rusqlite::params![id, name, ty],
        )
        .unwrap();
    }
    let tx = conn.unchecked_transaction().unwrap();
    for (topic_id, ts, data) in rows {
        tx.execute(
            "INSERT INTO messages (topic_id, timestamp, data) VALUES (?1, ?2, ?3)",
            rusqlite::params![topic_id, ts, data],
        )
        .unwrap();
    }
    tx.commit().unwrap();
}

#[test]
fn db3_bag_reads_in_timestamp_order_across_pages() {
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("old_bag");
    std::fs::create_dir(&bag).unwrap();
    let db = bag.join("old_bag_0.db3");
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    // 5000 rows inserted in shuffled time order, with repeated timestamps (ties keep row order).
    let mut rows: Vec<(i64, i64, Vec<u8>)> = Vec::new();
    for i in 0..5000i64 {
        let ts = T0 as i64 + rng.gen_range(0..3000i64) * 1000;
        if i % 3 == 0 {
            rows.push((1, ts, msg::encode(&accel(&mut rng, ts as u64, 16)).unwrap()));
        } else if i % 3 == 1 {
            rows.push((2, ts, msg::encode(&position(ts as u64, i as f64)).unwrap()));
        } else {
            rows.push((3, ts, b"\x00\x01\x00\x00other".to_vec()));
        }
    }
    let row_refs: Vec<(i64, i64, &[u8])> = rows
        .iter()
        .map(|(a, b, c)| (*a, *b, c.as_slice()))
        .collect();
    make_db3(
        &db,
        &[
            (1, ACCEL, AccelChunk::TYPE_NAME),
            (2, POSITION, TrackPosition::TYPE_NAME),
            (3, "/rosout", "rcl_interfaces/msg/Log"),
        ],
        &row_refs,
    );
    std::fs::write(
        bag.join("metadata.yaml"),
        "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n  relative_file_paths:\n    - old_bag/old_bag_0.db3\n",
    )
    .unwrap();
    // Oracle: sort by (timestamp, insertion index) = (timestamp, rowid).
    let mut expected: Vec<_> = rows.iter().enumerate().filter(|r| r.1 .0 != 3).collect();
    expected.sort_by_key(|(i, r)| (r.1, *i));
    let expected: Written = expected
        .into_iter()
        .map(|(_, (topic, ts, data))| {
            (
                *ts as u64,
                if *topic == 1 { ACCEL } else { POSITION }.to_string(),
                data.clone(),
            )
        })
        .collect();
    for path in [bag.as_path(), db.as_path()] {
        let read = read_all(path);
        assert!(read.errors.is_empty(), "{:?}", read.errors);
        assert_eq!(as_written(&read.items), expected);
        assert_eq!(read.warnings.len(), 1);
        assert!(read.warnings[0].contains("/rosout"));
        assert_eq!(read.bytes_done, read.bytes_total);
    }
}

#[test]
fn db3_with_wrong_type_on_an_input_topic() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("wrong.db3");
    let p = msg::encode(&position(T0, 1.0)).unwrap();
    make_db3(
        &db,
        &[
            (1, ACCEL, "std_msgs/msg/String"),
            (2, POSITION, TrackPosition::TYPE_NAME),
        ],
        &[
            (1, T0 as i64, b"\x00\x01\x00\x00\x02\x00\x00\x00a\x00"),
            (2, T0 as i64 + 1, &p),
        ],
    );
    let read = read_all(&db);
    assert_eq!(read.items.len(), 1);
    assert_eq!(read.items[0].raw, p);
    assert_eq!(read.errors.len(), 1);
    assert!(read.errors[0].is_damage());
    assert_eq!(
        one_line(&read.errors[0]),
        format!(
            "{}: topic /corrmon/accel: type is \"std_msgs/msg/String\", expected \"corrmon_msgs/msg/AccelChunk\"",
            db.display()
        )
    );
}

// ---------------------------------------------------------------- hostile and damaged input
// (issue 22 item 5): each case names the damage, and what is still read.

/// Everything a read reported: its errors (each one line) and its warnings.
fn reported(read: &Read) -> Vec<String> {
    read.errors
        .iter()
        .map(one_line)
        .chain(read.warnings.iter().cloned())
        .collect()
}

/// Opens `path` and reads it to the end, or returns the error of the open.
fn try_read_all(path: &Path) -> Result<Read, IngestError> {
    open_bag(path, &Topics::default())?;
    Ok(read_all(path))
}

/// Without a summary, chunks whose log times go back beyond the reorder bound (the last 100
/// messages' chunk written first) are delivered late, each message exactly once, with one
/// warning naming the file and the two log times.
#[test]
fn log_time_going_back_beyond_the_reorder_bound_without_summary() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("backwards.mcap");
    let all = make_messages(300, 31);
    let (early, late) = all.split_at(400);
    let written: Written = late.iter().chain(early).cloned().collect();
    write_without_summary(&path, 16 * 1024, &written);
    let read = read_all(&path);
    assert!(read.errors.is_empty(), "{:?}", read.errors);
    assert_eq!(sorted(as_written(&read.items)), all);
    assert_eq!(read.warnings.len(), 1, "{:?}", read.warnings);
    let w = &read.warnings[0];
    assert!(
        w.contains("backwards.mcap")
            && w.contains("comes after one at")
            && w.contains("no summary"),
        "{w}"
    );
    assert!(!w.contains('\n'));
}

/// A broken end magic, a summary section of garbage and a chunk cut out of the file: each
/// reported on one line naming the file, every message outside the damage delivered.
#[test]
fn bad_end_magic_bad_summary_and_a_missing_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.mcap");
    let all = sorted(record_in_order(&good, 400, 2000, 32));
    let bytes = std::fs::read(&good).unwrap();
    let footer = mcap::read::footer(&bytes).unwrap();
    let chunks = chunk_contents(&bytes);
    assert!(chunks.len() >= 4, "{} chunks", chunks.len());

    // End magic overwritten: no footer to trust, the file is read from the front.
    let mut b = bytes.clone();
    let n = b.len();
    b[n - 8..].copy_from_slice(b"NOTMAGIC");
    let path = dir.path().join("bad_end_magic.mcap");
    std::fs::write(&path, &b).unwrap();
    let read = try_read_all(&path).unwrap();
    assert_eq!(as_written(&read.items), all, "every message still read");
    let said = reported(&read);
    assert!(
        said.iter()
            .any(|s| s.contains("bad_end_magic.mcap") && s.contains("magic")),
        "{said:?}"
    );

    // The summary section overwritten with bytes that are no records.
    let mut b = bytes.clone();
    let start = footer.summary_start as usize;
    let end = n - 8 - 29;
    for (i, x) in b[start..end].iter_mut().enumerate() {
        *x = 0xA5 ^ (i as u8);
    }
    let path = dir.path().join("bad_summary.mcap");
    std::fs::write(&path, &b).unwrap();
    let read = try_read_all(&path).unwrap();
    assert_eq!(as_written(&read.items), all, "the data section is intact");
    let said = reported(&read);
    assert!(
        said.iter()
            .any(|s| s.contains("bad_summary.mcap") && s.contains("summary")),
        "{said:?}"
    );

    // The second chunk's record cut out (the summary still lists it).
    let (c, lost) = &chunks[1];
    let (s, e) = (
        c.chunk_start_offset as usize,
        (c.chunk_start_offset + c.chunk_length) as usize,
    );
    let b: Vec<u8> = bytes[..s].iter().chain(&bytes[e..]).copied().collect();
    let path = dir.path().join("missing_chunk.mcap");
    std::fs::write(&path, &b).unwrap();
    let read = try_read_all(&path).unwrap();
    assert_eq!(as_written(&read.items), without_chunk(&all, lost));
    let said = reported(&read);
    assert!(
        said.iter().any(|s| s.contains("missing_chunk.mcap")),
        "{said:?}"
    );
}

/// A message whose channel id no Channel record defines: one error with the id and the
/// offset, the messages around it delivered.
#[test]
fn a_message_on_an_unknown_channel_id() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("unknown_channel.mcap");
    let all = make_messages(40, 33);
    write_with_mcap_crate(
        &path,
        mcap::WriteOptions::new()
            .compression(None)
            .use_chunks(false),
        &all,
        &input_types(),
    );
    let mut bytes = std::fs::read(&path).unwrap();
    // Message record: opcode, length (8), channel id (2), sequence (4), log time (8), ...
    let victim = &all[21];
    let key: Vec<u8> = victim
        .0
        .to_le_bytes()
        .iter()
        .chain(&victim.0.to_le_bytes())
        .copied()
        .collect();
    let at = bytes
        .windows(key.len())
        .position(|w| w == key.as_slice())
        .expect("the message's times in the file");
    bytes[at - 6..at - 4].copy_from_slice(&999u16.to_le_bytes());
    std::fs::write(&path, &bytes).unwrap();
    let read = read_all(&path);
    let expected: Written = all.iter().filter(|m| m.0 != victim.0).cloned().collect();
    assert_eq!(as_written(&read.items), expected);
    let said = reported(&read);
    assert_eq!(said.len(), 1, "{said:?}");
    assert!(
        said[0].contains("unknown_channel.mcap") && said[0].contains("999"),
        "{said:?}"
    );
}

/// A rosbag2 directory of two MCAP split files, with the given metadata.yaml text.
fn split_bag(dir: &Path, metadata: &str) -> (std::path::PathBuf, Written) {
    let bag = dir.join("split_bag");
    std::fs::create_dir(&bag).unwrap();
    let all = make_messages(100, 34);
    let (first, second) = all.split_at(100);
    for (i, part) in [first, second].into_iter().enumerate() {
        write_with_mcap_crate(
            &bag.join(format!("split_bag_{i}.mcap")),
            mcap::WriteOptions::new(),
            &part.to_vec(),
            &input_types(),
        );
    }
    std::fs::write(bag.join("metadata.yaml"), metadata).unwrap();
    (bag, all)
}

const METADATA: &str = "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n  \
compression_format: \"\"\n  compression_mode: \"\"\n  relative_file_paths:\n    - split_bag_0.mcap\n    - split_bag_1.mcap\n";

/// metadata.yaml that is not YAML, that names a storage or a compression corrmon does not
/// read, or that lists a split file that is not there.
#[test]
fn bad_metadata_unsupported_storage_or_compression_and_a_missing_split_file() {
    let cases = [
        (
            "not YAML",
            "rosbag2_bagfile_information: [\n  version: 9\n",
            "metadata.yaml",
        ),
        ("not a mapping", "- 1\n- 2\n", "rosbag2_bagfile_information"),
        (
            "unknown storage",
            &METADATA.replace("storage_identifier: mcap", "storage_identifier: parquet"),
            "storage_identifier \"parquet\"",
        ),
        (
            "compressed files",
            &METADATA.replace("compression_mode: \"\"", "compression_mode: FILE"),
            "compression_mode \"FILE\"",
        ),
        (
            "a .nan in it",
            &METADATA.replace("version: 9", "version: .nan"),
            "metadata.yaml",
        ),
    ];
    for (what, text, needle) in cases {
        let dir = tempfile::tempdir().unwrap();
        let (bag, _) = split_bag(dir.path(), text);
        let e = open_bag(&bag, &Topics::default())
            .err()
            .unwrap_or_else(|| panic!("{what}: opened"));
        let line = one_line(&e);
        assert!(
            e.is_damage() || matches!(e, IngestError::Unsupported { .. }),
            "{what}: {line}"
        );
        assert!(line.contains(needle), "{what}: {line}");
        assert!(line.contains("split_bag"), "{what}: {line}");
    }
    // A split file listed but missing: the first file is read, then one error names the other.
    let dir = tempfile::tempdir().unwrap();
    let (bag, all) = split_bag(dir.path(), METADATA);
    std::fs::remove_file(bag.join("split_bag_1.mcap")).unwrap();
    let read = match try_read_all(&bag) {
        Ok(r) => r,
        Err(e) => panic!("{}", one_line(&e)),
    };
    assert_eq!(as_written(&read.items), all[..100].to_vec());
    assert_eq!(read.errors.len(), 1, "{:?}", read.errors);
    assert!(
        one_line(&read.errors[0]).contains("split_bag_1.mcap"),
        "{}",
        read.errors[0]
    );
}

/// A `.db3` with bytes overwritten in its pages, and one cut in half: errors naming the file,
/// no panic, and what sqlite can still read is delivered in order.
#[test]
fn corrupt_db3_files() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(35);
    let mut rows: Vec<(i64, i64, Vec<u8>)> = Vec::new();
    for i in 0..2000i64 {
        let ts = T0 as i64 + i * 1000;
        rows.push((1, ts, msg::encode(&accel(&mut rng, ts as u64, 64)).unwrap()));
    }
    let row_refs: Vec<(i64, i64, &[u8])> = rows
        .iter()
        .map(|(a, b, c)| (*a, *b, c.as_slice()))
        .collect();
    let good = dir.path().join("good.db3");
    make_db3(&good, &[(1, ACCEL, AccelChunk::TYPE_NAME)], &row_refs);
    let bytes = std::fs::read(&good).unwrap();
    let n = bytes.len();
    let mut flipped = bytes.clone();
    for x in &mut flipped[n / 2..n / 2 + 4096] {
        *x ^= 0x5A;
    }
    let cases = [
        ("flipped.db3", flipped),
        ("cut.db3", bytes[..n / 2].to_vec()),
    ];
    for (name, b) in cases {
        let path = dir.path().join(name);
        std::fs::write(&path, &b).unwrap();
        let read = match try_read_all(&path) {
            Ok(r) => r,
            Err(e) => {
                let line = one_line(&e);
                assert!(line.contains(name) && e.is_damage(), "{line}");
                continue;
            }
        };
        assert!(!read.errors.is_empty(), "{name}: damage not reported");
        for e in &read.errors {
            assert!(one_line(e).contains(name), "{e}");
        }
        let got = as_written(&read.items);
        assert!(got.windows(2).all(|w| w[0].0 <= w[1].0), "{name}: in order");
        assert!(got.len() < rows.len(), "{name}");
    }
}
