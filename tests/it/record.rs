//! Recorder: the file it writes is checked with the `mcap` crate's own reader (an independent
//! parser of the format) against the rosbag2 layout of CONTRACT.md §3.

use std::collections::BTreeMap;

use corrmon::msg::{self, AccelChunk, Header, RosMessage, Time, TrackPosition};
use corrmon::record::{QosProfile, RecordError, Recorder};
use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

fn accel(i: u32) -> AccelChunk {
    AccelChunk {
        header: Header {
            stamp: Time {
                sec: 1_700_000_000,
                nanosec: i * 1000,
            },
            frame_id: "axle1".into(),
        },
        sensor_id: "ab-1L-z".into(),
        location: AccelChunk::LOCATION_AXLE_BOX,
        side: AccelChunk::SIDE_LEFT,
        axis: AccelChunk::AXIS_VERTICAL,
        wheelset: 1,
        chainage_m: f64::NAN,
        sample_rate_hz: 5000.0,
        samples: (0..64).map(|k| (k as f32 * 0.1 + i as f32).sin()).collect(),
    }
}

/// Every top-level record and every record inside chunks (or the chunk records themselves),
/// by the crate's linear reader.
fn all_records(bytes: &[u8], emit_chunks: bool) -> Vec<Record<'static>> {
    let options = LinearReaderOptions::default().with_emit_chunks(emit_chunks);
    let mut reader = LinearReader::new_with_options(options);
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

/// A run.mcap (uncompressed chunks) and a simulated bag (zstd) have rosbag2's layout.
#[test]
fn recording_has_the_rosbag2_layout() {
    check_rosbag2_layout(corrmon::record::RUN_COMPRESSION, "");
    check_rosbag2_layout(corrmon::record::SIM_COMPRESSION, "zstd");
}

fn check_rosbag2_layout(compression: Option<mcap::Compression>, compression_name: &str) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let mut rec = Recorder::create(&path, compression).unwrap();
    let qos = QosProfile {
        depth: 5,
        ..QosProfile::default()
    };
    rec.set_qos("/corrmon/position", qos).unwrap();
    for i in 0..3u32 {
        let m = accel(i);
        rec.write(
            "/corrmon/accel",
            1_700_000_001_000_000_000 + i as u64,
            m.header.stamp.as_nanos(),
            &m,
        )
        .unwrap();
    }
    let pos = TrackPosition {
        line_id: "L1".into(),
        chainage_m: 12.5,
        speed_mps: 10.0,
        ..Default::default()
    };
    rec.write("/corrmon/position", 1_700_000_001_000_000_010, 42, &pos)
        .unwrap();
    rec.finish().unwrap();

    let bytes = std::fs::read(&path).unwrap();
    let records = all_records(&bytes, false);
    let Record::Header(header) = &records[0] else {
        panic!("first record is not a header")
    };
    assert_eq!(header.profile, "ros2");

    let schemas: Vec<_> = records
        .iter()
        .filter_map(|r| match r {
            Record::Schema { header, data } => Some((header.clone(), data.to_vec())),
            _ => None,
        })
        .collect();
    let accel_schema = schemas
        .iter()
        .find(|s| s.0.name == AccelChunk::TYPE_NAME)
        .expect("accel schema");
    assert_eq!(accel_schema.0.encoding, "ros2msg");
    assert_eq!(accel_schema.1, AccelChunk::schema_text().into_bytes());

    let channels: Vec<_> = records
        .iter()
        .filter_map(|r| match r {
            Record::Channel(c) => Some(c.clone()),
            _ => None,
        })
        .collect();
    let accel_ch = channels
        .iter()
        .find(|c| c.topic == "/corrmon/accel")
        .unwrap();
    assert_eq!(accel_ch.message_encoding, "cdr");
    assert_eq!(accel_ch.schema_id, accel_schema.0.id);
    assert_eq!(
        accel_ch.metadata["offered_qos_profiles"],
        QosProfile::default().to_rosbag2_yaml()
    );
    let pos_ch = channels
        .iter()
        .find(|c| c.topic == "/corrmon/position")
        .unwrap();
    assert!(pos_ch.metadata["offered_qos_profiles"].contains("  depth: 5\n"));

    // Messages: log time = given receive time, publish time = header stamp, bytes = CDR.
    let messages: Vec<_> = records
        .iter()
        .filter_map(|r| match r {
            Record::Message { header, data } => Some((*header, data.to_vec())),
            _ => None,
        })
        .collect();
    assert_eq!(messages.len(), 4);
    for (i, (h, data)) in messages.iter().take(3).enumerate() {
        assert_eq!(h.channel_id, accel_ch.id);
        assert_eq!(h.log_time, 1_700_000_001_000_000_000 + i as u64);
        assert_eq!(h.publish_time, 1_700_000_000_000_000_000 + i as u64 * 1000);
        let back: AccelChunk = msg::decode(data).unwrap();
        assert_eq!(back.samples, accel(i as u32).samples);
    }

    // Chunks are compressed as asked, with a CRC; the summary indexes them.
    let summary = mcap::read::Summary::read(&bytes).unwrap().expect("summary");
    assert!(!summary.chunk_indexes.is_empty());
    assert!(summary
        .chunk_indexes
        .iter()
        .all(|c| c.compression == compression_name));
    let chunks: Vec<_> = all_records(&bytes, true)
        .into_iter()
        .filter_map(|r| match r {
            Record::Chunk { header, .. } => Some(header),
            _ => None,
        })
        .collect();
    assert!(
        !chunks.is_empty()
            && chunks
                .iter()
                .all(|h| h.uncompressed_crc != 0 && h.compression == compression_name)
    );

    // rosbag2's metadata record, parsable as a metadata.yaml body.
    let meta = records
        .iter()
        .find_map(|r| match r {
            Record::Metadata(m) if m.name == "rosbag2" => Some(m.metadata.clone()),
            _ => None,
        })
        .expect("rosbag2 metadata record");
    let yaml: corrmon::yaml::Value = corrmon::yaml::from_str(&meta["serialized_metadata"]).unwrap();
    assert_eq!(yaml["version"].as_u64(), Some(9));
    assert_eq!(yaml["storage_identifier"].as_str(), Some("mcap"));
    assert_eq!(yaml["message_count"].as_u64(), Some(4));
    assert_eq!(
        yaml["starting_time"]["nanoseconds_since_epoch"].as_u64(),
        Some(1_700_000_001_000_000_000)
    );
    assert_eq!(yaml["duration"]["nanoseconds"].as_u64(), Some(10));
    assert_eq!(yaml["relative_file_paths"][0].as_str(), Some("run.mcap"));
    let topics = yaml["topics_with_message_count"].as_array().unwrap();
    let counts: BTreeMap<&str, u64> = topics
        .iter()
        .map(|t| {
            (
                t["topic_metadata"]["name"].as_str().unwrap(),
                t["message_count"].as_u64().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        counts,
        BTreeMap::from([("/corrmon/accel", 3), ("/corrmon/position", 1)])
    );
    assert_eq!(
        topics[0]["topic_metadata"]["type"].as_str(),
        Some(AccelChunk::TYPE_NAME)
    );
    assert_eq!(
        topics[0]["topic_metadata"]["serialization_format"].as_str(),
        Some("cdr")
    );
}

#[test]
fn write_raw_copies_bytes_and_types_are_enforced() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("raw.mcap");
    let mut rec = Recorder::create(&path, corrmon::record::SIM_COMPRESSION).unwrap();
    // Arbitrary bytes: write_raw must neither decode nor re-encode them.
    let mut raw = vec![0x00, 0x00, 0x00, 0x00];
    raw.extend_from_slice(&[0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0, 1, 0, 0, 0, 0]);
    rec.write_raw(
        "/x",
        TrackPosition::TYPE_NAME,
        &TrackPosition::schema_text(),
        5,
        6,
        &raw,
    )
    .unwrap();
    let err = rec.write("/x", 7, 7, &accel(0)).unwrap_err();
    assert!(matches!(err, RecordError::TypeMismatch { .. }), "{err}");
    assert!(
        err.to_string().contains("/x") && err.to_string().contains("raw.mcap"),
        "{err}"
    );
    assert!(matches!(
        rec.set_qos("/x", QosProfile::default()),
        Err(RecordError::QosTooLate { .. })
    ));
    rec.finish().unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let stored: Vec<Vec<u8>> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap().data.to_vec())
        .collect();
    assert_eq!(stored, vec![raw]);
}
