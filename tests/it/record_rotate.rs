//! Rotating recorder: a bag directory split by size and by log-time duration is read back file
//! by file with the `mcap` crate's own reader (an independent parser) and its `metadata.yaml`
//! with corrmon::yaml (serde-saphyr); copies of the directory taken while the recorder is still open (what a
//! `kill -9` leaves on disk) are read with `corrmon::ingest`, the repository's recovering reader.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use corrmon::ingest::{open_bag, IngestError, Topics};
use corrmon::msg::{self, AccelChunk, CorrugationAlert, Header, RosMessage, Time, TrackPosition};
use corrmon::record::rotate::{RotateOptions, RotatingRecorder};
use corrmon::record::{QosProfile, RecordError, Reliability};
use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

const T0: u64 = 1_700_000_000_000_000_000;
const MS: u64 = 1_000_000;
const ACCEL: &str = "/corrmon/accel";
const POSITION: &str = "/corrmon/position";
const ALERTS: &str = "/corrmon/alerts";

/// One message as written: topic, log time, publish time, CDR bytes.
type Msg = (String, u64, u64, Vec<u8>);

fn accel(stamp_ns: u64, n: usize) -> AccelChunk {
    AccelChunk {
        header: Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: String::new(),
        },
        sensor_id: "ab-1L-z".into(),
        location: AccelChunk::LOCATION_AXLE_BOX,
        side: AccelChunk::SIDE_LEFT,
        axis: AccelChunk::AXIS_VERTICAL,
        wheelset: 1,
        chainage_m: f64::NAN,
        sample_rate_hz: 5000.0,
        samples: (0..n)
            .map(|k| ((k as u64 + stamp_ns / MS) as f32 * 0.01).sin())
            .collect(),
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

fn alert(stamp_ns: u64, i: u64) -> CorrugationAlert {
    CorrugationAlert {
        header: Header {
            stamp: Time::from_nanos(stamp_ns),
            frame_id: String::new(),
        },
        alert_id: format!("run-S03-inner-{i}"),
        section_id: "S03".into(),
        rail: "inner".into(),
        level: CorrugationAlert::LEVEL_WARNING,
        risk_score: 0.7,
        summary: "test alert".into(),
        ..Default::default()
    }
}

/// Writes one message, through `write` (typed) or `write_raw` (CDR bytes, as the node records
/// what it received), and returns it as written.
fn put<T: RosMessage>(
    rec: &mut RotatingRecorder,
    topic: &str,
    log_ns: u64,
    m: &T,
    raw: bool,
    stamp_ns: u64,
) -> Msg {
    let cdr = msg::encode(m).unwrap();
    if raw {
        rec.write_raw(
            topic,
            T::TYPE_NAME,
            &T::schema_text(),
            log_ns,
            stamp_ns,
            &cdr,
        )
        .unwrap();
    } else {
        rec.write(topic, log_ns, stamp_ns, m).unwrap();
    }
    (topic.to_string(), log_ns, stamp_ns, cdr)
}

/// The sequence of the tests: accelerometer chunks of 512 samples (about 2 KiB) every 10 ms,
/// a position every 50 ms, an alert every second for `loud_ms`; then only positions, every
/// 100 ms, until `end_ms`. `step` is called after every message.
fn write_sequence(
    rec: &mut RotatingRecorder,
    loud_ms: u64,
    end_ms: u64,
    mut step: impl FnMut(&mut RotatingRecorder, &[Msg]),
) -> Vec<Msg> {
    let mut written = Vec::new();
    let mut t_ms = 0;
    while t_ms < end_ms {
        let t = T0 + t_ms * MS;
        if t_ms < loud_ms {
            written.push(put(
                rec,
                ACCEL,
                t,
                &accel(t - MS, 512),
                t_ms % 20 == 0,
                t - MS,
            ));
            step(rec, &written);
            if t_ms % 50 == 0 {
                let p = position(t, t_ms as f64 * 0.0165);
                written.push(put(rec, POSITION, t + 1, &p, false, t));
                step(rec, &written);
            }
            if t_ms % 1000 == 500 {
                written.push(put(rec, ALERTS, t + 2, &alert(t, t_ms / 1000), false, t));
                step(rec, &written);
            }
            t_ms += 10;
        } else {
            let p = position(t, t_ms as f64 * 0.0165);
            written.push(put(rec, POSITION, t + 1, &p, t_ms % 200 == 0, t));
            step(rec, &written);
            t_ms += 100;
        }
    }
    written
}

/// Every record of an MCAP file by the crate's linear reader; panics on anything invalid.
fn all_records(bytes: &[u8]) -> Vec<Record<'static>> {
    let mut reader = LinearReader::new_with_options(LinearReaderOptions::default());
    let mut fed = 0;
    let mut out = Vec::new();
    while let Some(event) = reader.next_event() {
        match event.expect("valid MCAP") {
            LinearReadEvent::ReadRequest(n) => {
                let n = n.min(bytes.len() - fed);
                reader.insert(n).copy_from_slice(&bytes[fed..fed + n]);
                reader.notify_read(n);
                fed += n;
            }
            LinearReadEvent::Record { opcode, data } => out.push(
                mcap::parse_record(opcode, data)
                    .expect("parsable record")
                    .into_owned(),
            ),
        }
    }
    out
}

/// What one finished file holds, read with the mcap crate.
struct FileRead {
    messages: Vec<Msg>,
    /// Topic -> offered_qos_profiles of its channel.
    channels: BTreeMap<String, String>,
    /// The `rosbag2` metadata record's `serialized_metadata`, parsed.
    embedded: corrmon::yaml::Value,
    /// Bytes before the summary section (the data section's end).
    data_bytes: u64,
}

fn read_file(path: &Path) -> FileRead {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::read::Summary::read(&bytes)
        .unwrap()
        .unwrap_or_else(|| panic!("{}: no summary", path.display()));
    let footer = mcap::read::footer(&bytes).unwrap();
    assert!(footer.summary_start > 0);
    let records = all_records(&bytes);
    let Record::Header(header) = &records[0] else {
        panic!("first record is not a header")
    };
    assert_eq!(header.profile, "ros2");
    let mut topic_of = BTreeMap::new();
    let mut channels = BTreeMap::new();
    let mut messages = Vec::new();
    let mut embedded = None;
    for r in &records {
        match r {
            Record::Channel(c) => {
                topic_of.insert(c.id, c.topic.clone());
                channels.insert(c.topic.clone(), c.metadata["offered_qos_profiles"].clone());
            }
            Record::Message { header, data } => messages.push((
                topic_of[&header.channel_id].clone(),
                header.log_time,
                header.publish_time,
                data.to_vec(),
            )),
            Record::Metadata(m) if m.name == "rosbag2" => {
                embedded =
                    Some(corrmon::yaml::from_str(&m.metadata["serialized_metadata"]).unwrap());
            }
            _ => {}
        }
    }
    let stats = summary.stats.as_ref().expect("statistics");
    assert_eq!(stats.message_count, messages.len() as u64);
    FileRead {
        messages,
        channels,
        embedded: embedded.expect("rosbag2 metadata record"),
        data_bytes: footer.summary_start,
    }
}

fn options(dir: &Path, max_bytes: u64, max_duration_ms: u64, flush_ms: u64) -> RotateOptions {
    RotateOptions {
        dir: dir.to_path_buf(),
        max_bytes,
        max_duration_ns: max_duration_ms * MS,
        flush_interval_ns: flush_ms * MS,
    }
}

fn file_names(files: &[PathBuf]) -> Vec<String> {
    files
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect()
}

fn ns(v: &corrmon::yaml::Value) -> u64 {
    v.as_u64().unwrap()
}

/// Split by size (64 KiB) while the accelerometer streams, by duration (2 s) once only positions
/// come: every message in exactly one file, in order; every file complete and self-contained;
/// metadata.yaml as rosbag2 writes it and in agreement with the files.
#[test]
fn rotating_recording_splits_by_size_and_duration_losing_and_duplicating_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("rec");
    let max_bytes = 64 * 1024;
    let max_duration_ns = 2000 * MS;
    let mut rec = RotatingRecorder::create(options(&dir, max_bytes, 2000, 250)).unwrap();
    let best_effort = QosProfile {
        reliability: Reliability::BestEffort,
        depth: 100,
        ..QosProfile::default()
    };
    rec.set_qos(ACCEL, best_effort).unwrap();
    let written = write_sequence(&mut rec, 3000, 9000, |_, _| {});
    let files = rec.files().to_vec();
    assert_eq!(rec.finish().unwrap(), dir);

    let names = file_names(&files);
    for (k, name) in names.iter().enumerate() {
        assert_eq!(name, &format!("rec_{k}.mcap"));
    }
    let reads: Vec<FileRead> = files.iter().map(|f| read_file(f)).collect();
    let by_size = reads.iter().filter(|r| r.data_bytes >= max_bytes).count();
    let loud_end = T0 + 3000 * MS;
    let quiet_files = reads.iter().filter(|r| r.messages[0].1 >= loud_end).count();
    assert!(by_size >= 4, "{by_size} files split by size");
    assert!(quiet_files >= 2, "{quiet_files} files of positions only");
    // 9 directory entries or so: the mcap files and metadata.yaml, no leftover temporary file.
    let mut entries: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    entries.sort();
    let mut expected_entries = names.clone();
    expected_entries.push("metadata.yaml".into());
    expected_entries.sort();
    assert_eq!(entries, expected_entries);

    // The union of the files, in file order, is what was written, each message once, in order.
    let union: Vec<Msg> = reads.iter().flat_map(|r| r.messages.clone()).collect();
    assert_eq!(union.len(), written.len());
    assert!(union == written, "messages differ from what was written");

    let largest = written.iter().map(|m| m.3.len() as u64).max().unwrap();
    for (k, r) in reads.iter().enumerate() {
        assert!(!r.messages.is_empty(), "file {k} is empty");
        // Each file spans less than the duration limit and ends at the size limit plus one message
        // and the chunk around it.
        let first = r.messages[0].1;
        assert!(r.messages.iter().all(|m| m.1 - first < max_duration_ns));
        assert!(
            r.data_bytes < max_bytes + largest + 4096,
            "file {k}: {}",
            r.data_bytes
        );
        if let Some(next) = reads.get(k + 1) {
            let next_first = next.messages[0].1;
            assert!(
                r.data_bytes >= max_bytes || next_first - first >= max_duration_ns,
                "file {k} was split before either limit"
            );
        }
        // Every topic seen so far is registered again, with the QoS set once.
        let seen: std::collections::BTreeSet<&String> = union
            .iter()
            .take_while(|m| m.1 <= r.messages.last().unwrap().1)
            .map(|m| &m.0)
            .collect();
        assert_eq!(
            r.channels.keys().collect::<std::collections::BTreeSet<_>>(),
            seen
        );
        assert_eq!(r.channels[ACCEL], best_effort.to_rosbag2_yaml());
        if let Some(q) = r.channels.get(POSITION) {
            assert_eq!(q, &QosProfile::default().to_rosbag2_yaml());
        }
        // The embedded rosbag2 metadata lists the files up to this one.
        let listed: Vec<String> = r.embedded["relative_file_paths"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap().to_string())
            .collect();
        assert_eq!(listed, names[..=k]);
        assert_eq!(
            ns(&r.embedded["files"][k]["message_count"]),
            r.messages.len() as u64
        );
    }

    // metadata.yaml: rosbag2's layout, counts and times from the files themselves.
    let text = std::fs::read_to_string(dir.join("metadata.yaml")).unwrap();
    let doc: corrmon::yaml::Value = corrmon::yaml::from_str(&text).unwrap();
    let info = &doc["rosbag2_bagfile_information"];
    assert_eq!(info["version"].as_u64(), Some(9));
    assert_eq!(info["storage_identifier"].as_str(), Some("mcap"));
    assert_eq!(ns(&info["message_count"]), written.len() as u64);
    let first_log = written.iter().map(|m| m.1).min().unwrap();
    let last_log = written.iter().map(|m| m.1).max().unwrap();
    assert_eq!(
        ns(&info["starting_time"]["nanoseconds_since_epoch"]),
        first_log
    );
    assert_eq!(ns(&info["duration"]["nanoseconds"]), last_log - first_log);
    let listed: Vec<&str> = info["relative_file_paths"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(listed, names);
    let meta_files = info["files"].as_array().unwrap();
    assert_eq!(meta_files.len(), reads.len());
    for (f, r) in meta_files.iter().zip(&reads) {
        let start = r.messages.iter().map(|m| m.1).min().unwrap();
        let end = r.messages.iter().map(|m| m.1).max().unwrap();
        assert_eq!(ns(&f["message_count"]), r.messages.len() as u64);
        assert_eq!(ns(&f["starting_time"]["nanoseconds_since_epoch"]), start);
        assert_eq!(ns(&f["duration"]["nanoseconds"]), end - start);
    }
    let topics = info["topics_with_message_count"].as_array().unwrap();
    assert_eq!(topics.len(), 3);
    for t in topics {
        let meta = &t["topic_metadata"];
        let name = meta["name"].as_str().unwrap();
        let count = written.iter().filter(|m| m.0 == name).count() as u64;
        assert_eq!(ns(&t["message_count"]), count, "{name}");
        assert_eq!(meta["serialization_format"].as_str(), Some("cdr"));
        // rosbags pairs the metadata's QoS text with the channels' metadata: they must be equal.
        for r in &reads {
            if let Some(q) = r.channels.get(name) {
                assert_eq!(
                    meta["offered_qos_profiles"].as_str(),
                    Some(q.as_str()),
                    "{name}"
                );
            }
        }
        let expected_type = match name {
            ACCEL => AccelChunk::TYPE_NAME,
            POSITION => TrackPosition::TYPE_NAME,
            _ => CorrugationAlert::TYPE_NAME,
        };
        assert_eq!(meta["type"].as_str(), Some(expected_type));
    }
}

/// Copies the bag directory as a `kill -9` would leave it: the files as the operating system has
/// them (what the recorder's buffer holds is lost).
fn snapshot(dir: &Path, to: &Path) {
    let _ = std::fs::remove_dir_all(to);
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(dir).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
}

/// A kill at any moment loses at most the last `flush_interval` of log time: after every message
/// (and after a timer tick in a quiet spell) the directory as it is on disk is read with
/// `corrmon::ingest`; it yields a prefix of what was written that holds every input message
/// older than the flush interval, and reports the cut-off last file as damage, nothing else.
#[test]
fn killed_recording_loses_at_most_the_flush_interval() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("killed");
    let snap = tmp.path().join("snap");
    let flush_ns = 200 * MS;
    let mut rec = RotatingRecorder::create(options(&dir, 96 * 1024, 0, 200)).unwrap();
    let inputs = |ms: &[Msg]| -> Vec<Msg> {
        ms.iter()
            .filter(|m| m.0 == ACCEL || m.0 == POSITION)
            .cloned()
            .collect()
    };
    let mut checked = 0;
    let mut min_recovered_age = u64::MAX;
    let mut max_lost_age = 0;
    // Returns how many input messages the copy lost.
    let mut check = |rec: &mut RotatingRecorder, written: &[Msg], now: u64, always: bool| {
        checked += 1;
        // Check after every 7th message only: each check reads the whole directory.
        if checked % 7 != 0 && !always {
            return 0;
        }
        snapshot(rec.dir(), &snap);
        let mut reader = open_bag(&snap, &Topics::default()).unwrap();
        let mut got = Vec::new();
        let mut errors = Vec::new();
        while let Some(item) = reader.next_item() {
            match item {
                Ok(r) => got.push((r.topic, r.log_time_ns, r.publish_time_ns, r.raw)),
                Err(e) => errors.push(e),
            }
        }
        let expected = inputs(written);
        assert!(got.len() <= expected.len());
        assert!(
            got[..] == expected[..got.len()],
            "not a prefix of what was written"
        );
        let lost = &expected[got.len()..];
        if let Some(oldest_lost) = lost.first() {
            let age = now - oldest_lost.1;
            assert!(age < flush_ns, "a message {age} ns old was lost");
            max_lost_age = max_lost_age.max(age);
        }
        if let Some(newest) = got.last() {
            min_recovered_age = min_recovered_age.min(now - newest.1);
        }
        // The reader reads the files metadata.yaml lists: a file missing there would show as loss.
        // The last file, cut off, is the only damage: at a chunk's end or inside one.
        assert!(errors.len() <= 1, "{errors:?}");
        assert!(
            errors.iter().all(|e| matches!(
                e,
                IngestError::NoFooter { .. } | IngestError::Truncated { .. }
            )),
            "{errors:?}"
        );
        lost.len()
    };
    let written = write_sequence(&mut rec, 3000, 4000, |rec, w| {
        let now = w.last().unwrap().1;
        check(rec, w, now, false);
    });
    // A quiet spell after one more message: the timer's ticks flush it once it is
    // flush_interval old, not before.
    rec.flush().unwrap();
    let mut written = written;
    let t = written.last().unwrap().1 + 100 * MS;
    written.push(put(&mut rec, POSITION, t, &position(t, 99.0), false, t));
    assert_eq!(check(&mut rec, &written, t, true), 1);
    rec.tick(t + flush_ns - 1).unwrap();
    assert_eq!(check(&mut rec, &written, t + flush_ns - 1, true), 1);
    rec.tick(t + flush_ns).unwrap();
    assert_eq!(check(&mut rec, &written, t + flush_ns, true), 0);
    assert!(rec.files().len() >= 3, "{} files", rec.files().len());
    let files = rec.files().to_vec();
    rec.finish().unwrap();
    assert!(
        max_lost_age > 0,
        "no snapshot ever lost a message: the check is blind"
    );
    assert!(min_recovered_age < flush_ns);
    // Finished, every file is complete and all messages are there.
    let union: Vec<Msg> = files.iter().flat_map(|f| read_file(f).messages).collect();
    assert!(union == written);
}

/// The directory must be new or empty; errors are one line naming it; QoS before the first
/// message; a topic keeps its type.
#[test]
fn rotating_recorder_refuses_a_non_empty_directory_late_qos_and_a_changed_type() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("full");
    std::fs::create_dir(&dir).unwrap();
    std::fs::write(dir.join("other.txt"), "x").unwrap();
    let err = RotatingRecorder::create(options(&dir, 0, 0, 0))
        .err()
        .unwrap();
    let text = err.to_string();
    assert!(text.starts_with(&dir.display().to_string()), "{text}");
    assert!(!text.contains('\n'), "{text}");

    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let mut rec = RotatingRecorder::create(options(&empty, 0, 0, 0)).unwrap();
    put(&mut rec, POSITION, T0, &position(T0, 1.0), false, T0);
    assert!(matches!(
        rec.set_qos(POSITION, QosProfile::default()),
        Err(RecordError::QosTooLate { .. })
    ));
    let wrong = msg::encode(&accel(T0, 4)).unwrap();
    let err = rec
        .write_raw(POSITION, AccelChunk::TYPE_NAME, "", T0 + 1, T0, &wrong)
        .unwrap_err();
    assert!(matches!(err, RecordError::TypeMismatch { .. }), "{err}");
    rec.finish().unwrap();
    assert!(empty.join("empty_0.mcap").exists());
}
