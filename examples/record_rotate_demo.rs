//! A rotating recording of a known sequence, for the Python readers in
//! `tests/python/test_recording_dir.py`.
//!
//! Role: a test fixture source (no pipeline logic). `record_rotate_demo DIR [--stall-at-ms N]`
//! records, with `corrmon::record::rotate::RotatingRecorder` (64 KiB files, 2 s of log time at
//! most, flushed every 200 ms), what a live node records: accelerometer chunks every 10 ms and
//! positions every 50 ms for 3 s (the inputs; some written as received CDR bytes, some encoded
//! by the recorder), an alert every second and diagnostics every 500 ms (the outputs); then only
//! positions, every 100 ms, up to 9 s. It prints one JSON line per message written,
//! `{"topic", "type", "log_time", "publish_time", "hex"}` (hex = the CDR bytes), then
//! `{"files": [..]}` once finished. With `--stall-at-ms N` it stops writing before log time N,
//! prints `{"stalled": LOG_TIME_OF_THE_LAST_MESSAGE, "flush_interval_ns"}` and sleeps until
//! killed, its recorder still open (what a `kill -9` of the node leaves).

use std::io::Write;
use std::path::PathBuf;

use corrmon::msg::{
    encode, AccelChunk, CorrugationAlert, DiagnosticArray, DiagnosticStatus, Header, KeyValue,
    RosMessage, Time, TrackPosition,
};
use corrmon::record::rotate::{RotateOptions, RotatingRecorder};
use serde_json::json;

const T0: u64 = 1_700_000_000_000_000_000;
const MS: u64 = 1_000_000;
const FLUSH_INTERVAL_NS: u64 = 200 * MS;

fn header(stamp_ns: u64, frame_id: &str) -> Header {
    Header {
        stamp: Time::from_nanos(stamp_ns),
        frame_id: frame_id.into(),
    }
}

/// Writes `msg` (as CDR bytes when `raw`) and prints it.
fn put<T: RosMessage>(
    rec: &mut RotatingRecorder,
    topic: &str,
    log_ns: u64,
    stamp_ns: u64,
    msg: &T,
    raw: bool,
) -> anyhow::Result<()> {
    let cdr = encode(msg)?;
    if raw {
        rec.write_raw(
            topic,
            T::TYPE_NAME,
            &T::schema_text(),
            log_ns,
            stamp_ns,
            &cdr,
        )?;
    } else {
        rec.write(topic, log_ns, stamp_ns, msg)?;
    }
    let hex: String = cdr.iter().map(|b| format!("{b:02x}")).collect();
    let line = json!({"topic": topic, "type": T::TYPE_NAME, "log_time": log_ns,
        "publish_time": stamp_ns, "hex": hex});
    let mut out = std::io::stdout().lock();
    writeln!(out, "{line}")?;
    out.flush()?;
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (dir, stall_ms) = match args.as_slice() {
        [dir] => (PathBuf::from(dir), None),
        [dir, flag, n] if flag == "--stall-at-ms" => (PathBuf::from(dir), Some(n.parse::<u64>()?)),
        _ => anyhow::bail!("usage: record_rotate_demo DIR [--stall-at-ms N]"),
    };
    let mut rec = RotatingRecorder::create(RotateOptions {
        dir,
        max_bytes: 64 * 1024,
        max_duration_ns: 2000 * MS,
        flush_interval_ns: FLUSH_INTERVAL_NS,
    })?;
    let mut last_log = 0;
    let mut t_ms = 0;
    while t_ms < 9000 {
        if stall_ms.is_some_and(|s| t_ms >= s) {
            println!(
                "{}",
                json!({"stalled": last_log, "flush_interval_ns": FLUSH_INTERVAL_NS})
            );
            std::io::stdout().flush()?;
            loop {
                std::thread::sleep(std::time::Duration::from_secs(1));
            }
        }
        let t = T0 + t_ms * MS;
        if t_ms < 3000 {
            let accel = AccelChunk {
                header: header(t - MS, "axle1"),
                sensor_id: "ab-1L-z".into(),
                location: AccelChunk::LOCATION_AXLE_BOX,
                side: AccelChunk::SIDE_LEFT,
                axis: AccelChunk::AXIS_VERTICAL,
                wheelset: 1,
                chainage_m: f64::NAN,
                sample_rate_hz: 5000.0,
                samples: (0..512).map(|k| ((k + t_ms) as f32 * 0.01).sin()).collect(),
            };
            put(
                &mut rec,
                "/corrmon/accel",
                t,
                t - MS,
                &accel,
                t_ms % 20 == 0,
            )?;
            last_log = t;
            if t_ms % 50 == 0 {
                let pos = TrackPosition {
                    header: header(t, "map"),
                    line_id: "demo-line".into(),
                    chainage_m: t_ms as f64 * 0.0165,
                    speed_mps: 16.5,
                };
                put(&mut rec, "/corrmon/position", t + 1, t, &pos, true)?;
                last_log = t + 1;
            }
            if t_ms % 1000 == 500 {
                let alert = CorrugationAlert {
                    header: header(t, ""),
                    alert_id: format!("demo-S03-inner-{}", t_ms / 1000),
                    line_id: "demo-line".into(),
                    section_id: "S03".into(),
                    chainage_start_m: 1200.0,
                    chainage_end_m: 1589.0,
                    rail: "inner".into(),
                    level: CorrugationAlert::LEVEL_WARNING,
                    risk_score: 0.7,
                    speed_mps: 16.5,
                    dominant_frequency_hz: 275.0,
                    wavelength_mm: 60.0,
                    peak_psd_db: -3.0,
                    peak_prominence_db: 14.0,
                    matched_mode_frequency_hz: f64::NAN,
                    matched_mode_damping_ratio: f64::NAN,
                    summary: "demo alert".into(),
                };
                put(&mut rec, "/corrmon/alerts", t + 2, t, &alert, false)?;
                last_log = t + 2;
            }
            if t_ms % 500 == 250 {
                let diag = DiagnosticArray {
                    header: header(t, ""),
                    status: vec![DiagnosticStatus {
                        level: DiagnosticStatus::OK,
                        name: "corrmon: pipeline".into(),
                        message: "running".into(),
                        hardware_id: "demo".into(),
                        values: vec![KeyValue {
                            key: "passages".into(),
                            value: (t_ms / 250).to_string(),
                        }],
                    }],
                };
                put(&mut rec, "/diagnostics", t + 3, t, &diag, false)?;
                last_log = t + 3;
            }
            t_ms += 10;
        } else {
            let pos = TrackPosition {
                header: header(t, "map"),
                line_id: "demo-line".into(),
                chainage_m: t_ms as f64 * 0.0165,
                speed_mps: 16.5,
            };
            put(&mut rec, "/corrmon/position", t + 1, t, &pos, false)?;
            last_log = t + 1;
            t_ms += 100;
        }
    }
    let files: Vec<String> = rec
        .files()
        .iter()
        .map(|f| f.display().to_string())
        .collect();
    rec.finish()?;
    println!("{}", json!({ "files": files }));
    Ok(())
}
