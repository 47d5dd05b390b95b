//! The monitor core fed from memory, one message at a time, against `corrmon replay` of the
//! same bag (file reader, threads, workers): the same records and alerts, whatever the chunk
//! lengths the samples come in; sibling grouping and silence by receive time.

use corrmon::buffers::BufferPool;
use corrmon::config::{Libraries, Line};
use corrmon::ingest::{open_bag, Frame, Topics};
use corrmon::monitor::{Event, Input, Monitor, MonitorSetup, SectionRecord};
use corrmon::msg::{AccelChunk, CorrugationAlert, Time};
use corrmon::replay::{self, ReplayOptions, ReplayOutcome};
use corrmon::spectra::Analyser;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The bag's input messages in log-time order: (receive time, frame).
fn messages(bag: &Path) -> Vec<(u64, Frame)> {
    let mut r = open_bag(bag, &Topics::default()).unwrap();
    let mut out = Vec::new();
    while let Some(item) = r.next_item() {
        let m = item.unwrap();
        out.push((m.log_time_ns, m.frame));
    }
    out
}

fn replay_of(bag: &Path, line: &Path, out: &Path) -> ReplayOutcome {
    replay::replay(&ReplayOptions {
        bag: bag.to_path_buf(),
        line: line.to_path_buf(),
        out: out.to_path_buf(),
        libs: Libraries::builtin().unwrap(),
        topics: Topics::default(),
        progress: false,
        record: false,
        modes: None,
        monitor: Default::default(),
        feed: None,
        max_record_bytes: corrmon::ingest::DEFAULT_MAX_RECORD_BYTES,
    })
    .unwrap()
}

fn monitor(line: &Path) -> Monitor {
    let libs = Libraries::builtin().unwrap();
    Monitor::new(MonitorSetup {
        line: Line::load(line, &libs).unwrap(),
        analysis: libs.analysis.clone(),
        mode_tables: vec![],
        pool: BufferPool::new(),
        options: Default::default(),
    })
}

/// Feeds `inputs` one at a time, running the jobs inline after each; returns the final
/// records, alerts and every event.
fn feed(
    line: &Path,
    inputs: impl IntoIterator<Item = (u64, Input)>,
) -> (Vec<SectionRecord>, Vec<CorrugationAlert>, Vec<Event>) {
    let mut m = monitor(line);
    let mut analyser = Analyser::new();
    let mut events = Vec::new();
    for (t, input) in inputs {
        m.push(t, input);
        m.run_jobs(&mut analyser);
        events.extend(std::iter::from_fn(|| m.poll_event()));
    }
    m.finish();
    m.run_jobs(&mut analyser);
    assert!(m.is_idle());
    events.extend(std::iter::from_fn(|| m.poll_event()));
    (m.records(), m.alerts(), events)
}

fn as_input(f: Frame) -> Input {
    match f {
        Frame::Accel(c) => Input::Accel(c),
        Frame::Position(p) => Input::Position(p),
    }
}

fn json<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_string(v).unwrap()
}

/// The samples of every accelerometer stream cut into chunks of other lengths (cycling
/// through `lengths`), each stamped at its first sample and received when its last sample
/// was taken plus the stream's original latency; positions as they were. Sorted by receive
/// time.
fn rechunked(msgs: &[(u64, Frame)], lengths: &[usize]) -> Vec<(u64, Input)> {
    let mut streams: BTreeMap<(String, u8), Vec<(u64, AccelChunk)>> = BTreeMap::new();
    let mut out: Vec<(u64, Input)> = Vec::new();
    for (t, f) in msgs {
        match f {
            Frame::Accel(c) => streams
                .entry((c.sensor_id.clone(), c.axis))
                .or_default()
                .push((*t, c.clone())),
            Frame::Position(p) => out.push((*t, Input::Position(p.clone()))),
        }
    }
    for chunks in streams.values() {
        let first = &chunks[0].1;
        let fs = first.sample_rate_hz;
        assert!(
            chunks.iter().all(|(_, c)| c.sample_rate_hz == fs),
            "the demo's streams have one sample rate each"
        );
        let t0 = first.header.stamp.as_nanos();
        let latency = chunks[0].0 as i128
            - (t0 as i128 + (first.samples.len() as f64 * 1e9 / fs).round() as i128);
        // Each original chunk continues the one before exactly (no gap in the demo).
        let mut samples: Vec<f32> = Vec::new();
        for (_, c) in chunks {
            let at = t0 as f64 + samples.len() as f64 * 1e9 / fs;
            assert!(
                (c.header.stamp.as_nanos() as f64 - at).abs() < 2.0,
                "stream {} has a gap",
                c.sensor_id
            );
            samples.extend_from_slice(&c.samples);
        }
        let (mut k, mut i) = (0usize, 0usize);
        while k < samples.len() {
            let n = lengths[i % lengths.len()].min(samples.len() - k);
            let stamp = t0 + (k as f64 * 1e9 / fs).round() as u64;
            let end = t0 as i128 + ((k + n) as f64 * 1e9 / fs).round() as i128;
            let mut c = first.clone();
            c.header.stamp = Time::from_nanos(stamp);
            c.samples = samples[k..k + n].to_vec();
            out.push(((end + latency) as u64, Input::Accel(c)));
            k += n;
            i += 1;
        }
    }
    out.sort_by_key(|(t, _)| *t);
    out
}

/// The first field where two JSON objects differ, both values shown.
fn first_difference(a: &str, b: &str) -> String {
    let (a, b): (serde_json::Value, serde_json::Value) = (
        serde_json::from_str(a).unwrap(),
        serde_json::from_str(b).unwrap(),
    );
    let (Some(a), Some(b)) = (a.as_object(), b.as_object()) else {
        return format!("{a} vs {b}");
    };
    a.iter()
        .filter(|(k, v)| b.get(*k) != Some(v))
        .map(|(k, v)| {
            let (x, y) = (v.to_string(), b[k].to_string());
            format!(
                "{k}: {} vs {}",
                &x[..x.len().min(160)],
                &y[..y.len().min(160)]
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Done-when of the monitor core: the demo run's messages fed to the monitor one at a time
/// from memory give the section records and alerts of `corrmon replay` of the bag; and the
/// same samples in chunks of other lengths give the same records, and the same alerts but for
/// their stamps (the decision time is the receive time of the message that closes a passage,
/// which moves with the chunking).
#[test]
fn monitor_fed_from_memory_equals_replay_whatever_the_chunking() {
    let bag = root().join("bags/demo.mcap");
    let line = root().join("bags/demo_line.yaml");
    let dir = tempfile::tempdir().unwrap();
    let want = replay_of(&bag, &line, dir.path());
    assert!(want.sections.len() >= 10 && !want.alerts.is_empty());
    let msgs = messages(&bag);

    let (records, alerts, events) =
        feed(&line, msgs.iter().map(|(t, f)| (*t, as_input(f.clone()))));
    assert_eq!(json(&records), json(&want.sections));
    assert_eq!(json(&alerts), json(&want.alerts));
    // Every final record and alert was published as an event (the last revision of each).
    let mut last: BTreeMap<(String, u32, String), String> = BTreeMap::new();
    for e in &events {
        if let Event::Section { record, .. } = e {
            last.insert(
                (
                    record.section_id.clone(),
                    record.passage,
                    record.sensor_id.clone(),
                ),
                json(record),
            );
        }
    }
    assert_eq!(last.len(), records.len());
    // The withdrawals of the run, as events: the demo's wheel out-of-roundness (ab_w1_right,
    // order 6) raises an alert on S01 before it has recurred; once S02 confirms it, the alert
    // is withdrawn.
    let withdrawn: Vec<&CorrugationAlert> = events
        .iter()
        .filter_map(|e| match e {
            Event::Alert(a) if a.level == 0 => Some(&**a),
            _ => None,
        })
        .collect();
    assert_eq!(
        json(&withdrawn),
        json(&want.withdrawals.iter().collect::<Vec<_>>())
    );
    assert_eq!(withdrawn.len(), 1);
    assert_eq!(
        (withdrawn[0].section_id.as_str(), withdrawn[0].rail.as_str()),
        ("S01", "right")
    );
    assert!(
        withdrawn[0].summary.contains("wheel out-of-round, order 6"),
        "{}",
        withdrawn[0].summary
    );
    assert!(alerts.iter().all(|a| a.alert_id != withdrawn[0].alert_id));
    for r in &records {
        assert_eq!(
            last[&(r.section_id.clone(), r.passage, r.sensor_id.clone())],
            json(r)
        );
    }

    let by_key = |rs: &[SectionRecord]| -> BTreeMap<(String, u32, String), String> {
        rs.iter()
            .map(|r| {
                (
                    (r.section_id.clone(), r.passage, r.sensor_id.clone()),
                    json(r),
                )
            })
            .collect()
    };
    let unstamped = |al: &[CorrugationAlert]| -> Vec<String> {
        let mut v: Vec<String> = al
            .iter()
            .map(|a| {
                let mut a = a.clone();
                a.header.stamp = Time::from_nanos(0);
                json(&a)
            })
            .collect();
        v.sort();
        v
    };
    for lengths in [&[1000usize][..], &[700, 3000, 1500, 64]] {
        let (records, alerts, _) = feed(&line, rechunked(&msgs, lengths));
        let (got, exp) = (by_key(&records), by_key(&want.sections));
        assert_eq!(
            got.keys().collect::<Vec<_>>(),
            exp.keys().collect::<Vec<_>>(),
            "chunks of {lengths:?}"
        );
        for (k, v) in &exp {
            assert!(
                got[k] == *v,
                "chunks of {lengths:?}: {k:?} differs:\n{}",
                first_difference(&got[k], v)
            );
        }
        assert_eq!(
            unstamped(&alerts),
            unstamped(&want.alerts),
            "chunks of {lengths:?}"
        );
    }
}
