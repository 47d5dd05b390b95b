//! A rosbag2 directory's metadata.yaml: bytes -> `metadata.yaml` beside two small valid MCAP
//! split files (`bag_0.mcap`, `bag_1.mcap`, written once per process) -> `ingest::open_bag`
//! of the directory -> read and replayed as `mcap_replay` does.
#![no_main]

mod common;

use std::path::PathBuf;
use std::sync::OnceLock;

use corrmon::msg::{AccelChunk, Header, Time, TrackPosition};
use corrmon::record::Recorder;

/// The bag directory with its two split files.
fn bag_dir() -> &'static PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = common::scratch().join("rosbag2_dir");
        std::fs::create_dir_all(&dir).expect("bag directory");
        let t0 = 1_700_000_000_000_000_000u64;
        for k in 0..2u64 {
            let path = dir.join(format!("bag_{k}.mcap"));
            let mut rec = Recorder::create(&path, None).expect("recorder");
            for i in 0..4u64 {
                let t = t0 + (k * 4 + i) * 100_000_000;
                let header = Header {
                    stamp: Time::from_nanos(t),
                    frame_id: String::new(),
                };
                let pos = TrackPosition {
                    header: header.clone(),
                    line_id: common::demo_line().line_id.clone(),
                    chainage_m: 10.0 + (k * 4 + i) as f64,
                    speed_mps: 10.0,
                };
                rec.write("/corrmon/position", t, t, &pos).expect("write");
                let chunk = AccelChunk {
                    header,
                    sensor_id: "ab_l1".into(),
                    sample_rate_hz: 2048.0,
                    samples: vec![0.5; 64],
                    ..Default::default()
                };
                rec.write("/corrmon/accel", t, t, &chunk).expect("write");
            }
            rec.finish().expect("finish");
        }
        dir
    })
}

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let dir = bag_dir();
    std::fs::write(dir.join("metadata.yaml"), data).expect("metadata.yaml");
    common::replay_bag(dir);
});
