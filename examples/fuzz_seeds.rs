//! Seed inputs of the fuzz targets (`fuzz/`), written by `scripts/fuzz_seeds.sh`.
//!
//! Role: a fuzzing fixture source (no pipeline logic). `fuzz_seeds BAG OUT` reads the first
//! messages of `BAG` (bags/demo.mcap) with `corrmon::ingest`, cuts each accelerometer chunk
//! to a few samples (a valid chunk still, so the seeds stay small and libFuzzer's `max_len`
//! sensible) and writes, under `OUT/<target>/`:
//! - `mcap_replay`: small MCAP bags (uncompressed, zstd; few and more messages) by
//!   `corrmon::record::Recorder`;
//! - `db3`: the same messages as a rosbag2 SQLite storage file (rosbag2's schema);
//! - `rosbag2_metadata`: the metadata.yaml of a rosbag2 directory recorded by
//!   `RotatingRecorder` (its files renamed `bag_0.mcap`, `bag_1.mcap` as the target has them),
//!   and a minimal one;
//! - `cdr_messages`: a type byte (0 AccelChunk, 1 TrackPosition, 2 CorrugationAlert,
//!   3 SectionSpectrum, 4 DiagnosticArray) and the CDR of one message of that type.
//!
//! The YAML seeds (line descriptions, parameter files) are plain copies made by the script.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use corrmon::ingest::{open_bag, Frame, Received, Topics};
use corrmon::msg::{
    encode, AccelChunk, CorrugationAlert, DiagnosticArray, DiagnosticStatus, Header, KeyValue,
    RosMessage, SectionSpectrum, Time, TrackPosition,
};
use corrmon::record::rotate::{RotateOptions, RotatingRecorder};
use corrmon::record::Recorder;

/// Reads the first `n` messages of `bag`, each accelerometer chunk cut to `samples` samples.
fn first_messages(bag: &Path, n: usize, samples: usize) -> Result<Vec<Received>> {
    let mut reader = open_bag(bag, &Topics::default())?;
    let mut out = Vec::new();
    while out.len() < n {
        let Some(item) = reader.next_item() else {
            break;
        };
        let mut r = item?;
        if let Frame::Accel(c) = &mut r.frame {
            c.samples.truncate(samples);
            r.raw = encode(c)?;
        }
        out.push(r);
    }
    Ok(out)
}

fn write_mcap(
    path: &Path,
    msgs: &[Received],
    compression: Option<mcap::Compression>,
) -> Result<()> {
    let mut rec = Recorder::create(path, compression)?;
    for m in msgs {
        match &m.frame {
            Frame::Accel(c) => rec.write(&m.topic, m.log_time_ns, m.publish_time_ns, c)?,
            Frame::Position(p) => rec.write(&m.topic, m.log_time_ns, m.publish_time_ns, p)?,
        }
    }
    rec.finish()?;
    Ok(())
}

fn write_db3(path: &Path, msgs: &[Received]) -> Result<()> {
    let _ = std::fs::remove_file(path);
    let conn = rusqlite::Connection::open(path)?;
    conn.execute_batch(
        "PRAGMA page_size=512; PRAGMA journal_mode=DELETE;
         CREATE TABLE schema(schema_version INTEGER PRIMARY KEY,ros_distro TEXT NOT NULL);
         CREATE TABLE metadata(id INTEGER PRIMARY KEY,metadata_version INTEGER NOT NULL,metadata TEXT NOT NULL);
         CREATE TABLE topics(id INTEGER PRIMARY KEY,name TEXT NOT NULL,type TEXT NOT NULL,
                             serialization_format TEXT NOT NULL,offered_qos_profiles TEXT NOT NULL);
         CREATE TABLE messages(id INTEGER PRIMARY KEY,topic_id INTEGER NOT NULL,timestamp INTEGER NOT NULL,
                               data BLOB NOT NULL);
         CREATE INDEX timestamp_idx ON messages (timestamp ASC);",
    )?;
    let topics = Topics::default();
    for (id, name, ty) in [
        (1, &topics.accel, AccelChunk::TYPE_NAME),
        (2, &topics.position, TrackPosition::TYPE_NAME),
    ] {
        conn.execute(
            "INSERT INTO topics VALUES (?1, ?2, ?3, 'cdr', '')",
            rusqlite::params![id, name, ty],
        )?;
    }
    for m in msgs {
        let topic_id = if matches!(m.frame, Frame::Accel(_)) {
            1
        } else {
            2
        };
        conn.execute(
            "INSERT INTO messages (topic_id, timestamp, data) VALUES (?1, ?2, ?3)",
            rusqlite::params![topic_id, m.log_time_ns as i64, m.raw],
        )?;
    }
    Ok(())
}

/// A rosbag2 directory of two MCAP files by the node's rotating recorder; its metadata.yaml
/// with the file names the `rosbag2_metadata` target provides.
fn rotated_metadata(tmp: &Path, msgs: &[Received]) -> Result<String> {
    let dir = tmp.join("bag");
    let _ = std::fs::remove_dir_all(&dir);
    let mut rec = RotatingRecorder::create(RotateOptions {
        dir: dir.clone(),
        max_bytes: 0,
        max_duration_ns: 1,
        flush_interval_ns: 0,
    })?;
    for m in msgs.iter().take(2) {
        match &m.frame {
            Frame::Accel(c) => rec.write(&m.topic, m.log_time_ns, m.publish_time_ns, c)?,
            Frame::Position(p) => rec.write(&m.topic, m.log_time_ns, m.publish_time_ns, p)?,
        }
    }
    rec.finish()?;
    let text = std::fs::read_to_string(dir.join("metadata.yaml"))?;
    std::fs::remove_dir_all(&dir)?;
    Ok(text)
}

fn cdr_seeds(msgs: &[Received]) -> Result<Vec<(String, Vec<u8>)>> {
    let mut out = Vec::new();
    let mut with = |name: &str, ty: u8, cdr: Vec<u8>| {
        let mut v = vec![ty];
        v.extend_from_slice(&cdr);
        out.push((name.to_string(), v));
    };
    if let Some(m) = msgs.iter().find(|m| matches!(m.frame, Frame::Accel(_))) {
        with("accel_chunk", 0, m.raw.clone());
    }
    if let Some(m) = msgs.iter().find(|m| matches!(m.frame, Frame::Position(_))) {
        with("track_position", 1, m.raw.clone());
    }
    let header = Header {
        stamp: Time::from_nanos(1_700_000_000_250_000_000),
        frame_id: "map".into(),
    };
    let alert = CorrugationAlert {
        header: header.clone(),
        alert_id: "demo-line:S02:0:inner".into(),
        line_id: "demo-line".into(),
        section_id: "S02".into(),
        chainage_start_m: 250.0,
        chainage_end_m: 500.0,
        rail: "inner".into(),
        level: CorrugationAlert::LEVEL_WARNING,
        risk_score: 0.7,
        dominant_frequency_hz: 291.5,
        wavelength_mm: 38.0,
        summary: "corrugation".into(),
        ..Default::default()
    };
    with("corrugation_alert", 2, encode(&alert)?);
    let spectrum = SectionSpectrum {
        header: header.clone(),
        line_id: "demo-line".into(),
        section_id: "S02".into(),
        rail: "inner".into(),
        sensor_id: "ab_l1".into(),
        complete: true,
        time_psd: vec![1.0, 2.0, 3.0],
        distance_psd: vec![0.5; 4],
        peak_frequency_hz: vec![291.5],
        peak_kind: vec![SectionSpectrum::KIND_WAVELENGTH_FIXED],
        ..Default::default()
    };
    with("section_spectrum", 3, encode(&spectrum)?);
    let diag = DiagnosticArray {
        header,
        status: vec![DiagnosticStatus {
            level: DiagnosticStatus::WARN,
            name: "corrmon: replay".into(),
            message: "ok".into(),
            hardware_id: "demo".into(),
            values: vec![KeyValue {
                key: "messages_read".into(),
                value: "8".into(),
            }],
        }],
    };
    with("diagnostic_array", 4, encode(&diag)?);
    Ok(out)
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let [_, bag, out] = &args[..] else {
        anyhow::bail!("usage: fuzz_seeds BAG OUT_DIR");
    };
    let (bag, out) = (Path::new(bag), PathBuf::from(out));
    let dir = |t: &str| -> Result<PathBuf> {
        let d = out.join(t);
        std::fs::create_dir_all(&d).with_context(|| d.display().to_string())?;
        Ok(d)
    };
    let few = first_messages(bag, 8, 16)?;
    let more = first_messages(bag, 40, 64)?;
    let d = dir("mcap_replay")?;
    write_mcap(&d.join("few_plain.mcap"), &few, None)?;
    write_mcap(
        &d.join("few_zstd.mcap"),
        &few,
        Some(mcap::Compression::Zstd),
    )?;
    write_mcap(
        &d.join("more_zstd.mcap"),
        &more,
        Some(mcap::Compression::Zstd),
    )?;
    let d = dir("db3")?;
    write_db3(&d.join("few.db3"), &few)?;
    let d = dir("rosbag2_metadata")?;
    std::fs::write(d.join("rotated.yaml"), rotated_metadata(&out, &few)?)?;
    std::fs::write(
        d.join("minimal.yaml"),
        "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n  \
         relative_file_paths:\n    - bag/bag_0.mcap\n    - bag_1.mcap\n",
    )?;
    let d = dir("cdr_messages")?;
    for (name, bytes) in cdr_seeds(&more)? {
        std::fs::write(d.join(name), bytes)?;
    }
    Ok(())
}
