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

/// Receive times of the first and the last position fix with a chainage in `a..b`.
fn window(msgs: &[(u64, Frame)], a: f64, b: f64) -> (u64, u64) {
    let ts: Vec<u64> = msgs
        .iter()
        .filter_map(|(t, f)| match f {
            Frame::Position(p) if (a..b).contains(&p.chainage_m) => Some(*t),
            _ => None,
        })
        .collect();
    (ts[0], *ts.last().unwrap())
}

fn warnings(events: &[Event]) -> Vec<&str> {
    events
        .iter()
        .filter_map(|e| match e {
            Event::Warning(w) => Some(w.as_str()),
            _ => None,
        })
        .collect()
}

fn of_sections(records: &[SectionRecord], ids: &[&str]) -> Vec<String> {
    records
        .iter()
        .filter(|r| ids.contains(&r.section_id.as_str()))
        .map(json)
        .collect()
}

/// Sample rates that are NaN, zero or negative (one sensor, inside S04) and fixes with a NaN
/// chainage or a negative speed (inside S03): each dropped with a warning that says why;
/// the sections before the damage are judged exactly as without it, the damaged passage is
/// marked incomplete, and the demo's critical curve still raises its alert.
#[test]
fn bad_sample_rates_and_positions_spoil_only_their_own_data() {
    let bag = root().join("bags/demo.mcap");
    let line = root().join("bags/demo_line.yaml");
    let msgs = messages(&bag);
    let (base, base_alerts, _) = feed(&line, msgs.iter().map(|(t, f)| (*t, as_input(f.clone()))));
    let s04 = window(&msgs, 820.0, 980.0);
    let s03 = window(&msgs, 600.0, 700.0);
    let (mut k_rate, mut k_fix) = (0usize, 0usize);
    let damaged: Vec<(u64, Input)> = msgs
        .iter()
        .map(|(t, f)| {
            let mut f = f.clone();
            match &mut f {
                Frame::Accel(c) if c.sensor_id == "ab_w1_left" && (s04.0..=s04.1).contains(t) => {
                    k_rate += 1;
                    if k_rate % 4 == 0 {
                        c.sample_rate_hz = [f64::NAN, 0.0, -20480.0][(k_rate / 4) % 3];
                    }
                }
                Frame::Position(p) if (s03.0..=s03.1).contains(t) => {
                    k_fix += 1;
                    match k_fix % 10 {
                        0 => p.chainage_m = f64::NAN,
                        5 => p.speed_mps = -3.0,
                        _ => {}
                    }
                }
                _ => {}
            }
            (*t, as_input(f))
        })
        .collect();
    let (records, alerts, events) = feed(&line, damaged);
    let w = warnings(&events);
    for needle in [
        "sample rate NaN Hz is not a positive number; chunk dropped",
        "sample rate 0 Hz is not a positive number; chunk dropped",
        "sample rate -20480 Hz is not a positive number; chunk dropped",
        "chainage NaN / speed",
        "speed -3 is not a finite chainage with speed >= 0; fix dropped",
    ] {
        assert!(w.iter().any(|l| l.contains(needle)), "{needle}: {w:?}");
    }
    assert!(w.iter().all(|l| !l.contains('\n')));
    assert_eq!(
        of_sections(&records, &["S01", "S02"]),
        of_sections(&base, &["S01", "S02"])
    );
    let s04_left = |rs: &[SectionRecord]| {
        rs.iter()
            .find(|r| r.section_id == "S04" && r.sensor_id.starts_with("ab_w1_left"))
            .cloned()
            .expect("an S04 record of ab_w1_left")
    };
    let (was, now) = (s04_left(&base), s04_left(&records));
    assert!(was.complete && !now.complete, "{:?}", now.issues);
    assert!(now.samples_used < was.samples_used);
    // S03 (every fifth fix lost) is still judged on every sensor that passed it.
    let s03 = |rs: &[SectionRecord]| {
        rs.iter()
            .filter(|r| r.section_id == "S03" && r.error.is_none())
            .count()
    };
    assert_eq!(s03(&records), s03(&base));
    let critical = |a: &[CorrugationAlert]| {
        a.iter()
            .filter(|a| a.section_id == "S02" && a.level == CorrugationAlert::LEVEL_CRITICAL)
            .count()
    };
    assert!(critical(&base_alerts) > 0);
    assert_eq!(critical(&alerts), critical(&base_alerts));
}

/// The demo run with a 20 s stop inside the clean tangent S05 (fixes at one chainage with
/// speed 0, the axle-box sensors sending quiet noise, everything after it 20 s later): the
/// sections before are judged exactly as without the stop, S05 is still judged and raises
/// no alert. And a section 2 m long: too few samples for a spectrum, reported as such.
#[test]
fn a_stop_inside_a_section_and_a_too_short_section() {
    let bag = root().join("bags/demo.mcap");
    let line = root().join("bags/demo_line.yaml");
    let msgs = messages(&bag);
    let (base, _, _) = feed(&line, msgs.iter().map(|(t, f)| (*t, as_input(f.clone()))));
    let (stop_t, x0) = msgs
        .iter()
        .find_map(|(t, f)| match f {
            Frame::Position(p) if p.chainage_m >= 1120.0 => Some((*t, p.chainage_m)),
            _ => None,
        })
        .unwrap();
    const D: u64 = 20_000_000_000;
    let shift = |t: u64| if t >= stop_t { t + D } else { t };
    let mut out: Vec<(u64, Frame)> = Vec::new();
    // The last axle-box chunk of each sensor before the stop: where its stream resumes.
    let mut last: BTreeMap<String, (u64, AccelChunk)> = BTreeMap::new();
    for (t, f) in &msgs {
        let mut f = f.clone();
        match &mut f {
            Frame::Accel(c) => {
                let stamp = c.header.stamp.as_nanos();
                if *t < stop_t && c.location == AccelChunk::LOCATION_AXLE_BOX {
                    last.insert(c.sensor_id.clone(), (*t, c.clone()));
                }
                c.header.stamp = Time::from_nanos(shift(stamp));
            }
            Frame::Position(p) => {
                p.header.stamp = Time::from_nanos(shift(p.header.stamp.as_nanos()))
            }
        }
        out.push((shift(*t), f));
    }
    for k in 0..(D / 20_000_000) {
        let t = stop_t + k * 20_000_000;
        out.push((
            t,
            Frame::Position(corrmon::msg::TrackPosition {
                header: corrmon::msg::Header {
                    stamp: Time::from_nanos(t),
                    frame_id: "map".into(),
                },
                line_id: "demo-line".into(),
                chainage_m: x0,
                speed_mps: 0.0,
            }),
        ));
    }
    let mut rng: u64 = 7;
    for (log_t, c) in last.values() {
        let n = c.samples.len();
        let dur = (n as f64 / c.sample_rate_hz * 1e9).round() as u64;
        let latency = log_t - c.header.stamp.as_nanos();
        let start = c.header.stamp.as_nanos() + dur;
        for k in 0..(D / dur) {
            let stamp = start + k * dur;
            let mut q = c.clone();
            q.header.stamp = Time::from_nanos(stamp);
            q.samples = (0..n)
                .map(|_| {
                    rng = rng
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    ((rng >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 0.1
                })
                .collect();
            out.push((stamp + latency, Frame::Accel(q)));
        }
    }
    out.sort_by_key(|(t, _)| *t);
    let (records, alerts, events) = feed(&line, out.into_iter().map(|(t, f)| (t, as_input(f))));
    let before = ["S01", "S02", "S03", "S04"];
    assert_eq!(of_sections(&records, &before), of_sections(&base, &before));
    let s05: Vec<&SectionRecord> = records.iter().filter(|r| r.section_id == "S05").collect();
    assert_eq!(
        s05.len(),
        base.iter().filter(|r| r.section_id == "S05").count(),
        "{:?}",
        warnings(&events)
    );
    for r in &s05 {
        assert_eq!(r.level, corrmon::judge::Level::None, "{}", json(r));
        assert!(r.error.is_none(), "{}", json(r));
        assert!(
            r.t_end_s - r.t_start_s > 20.0,
            "the stop is inside the passage: {}",
            json(r)
        );
    }
    assert!(
        alerts.iter().all(|a| a.section_id != "S05" || a.level == 0),
        "{alerts:?}"
    );

    // A 2 m section between S01 and S02: a passage of about 0.1 s, fewer samples than a
    // spectrum needs.
    let text = std::fs::read_to_string(&line)
        .unwrap()
        .replacen("    end_m: 250.0\n", "    end_m: 248.0\n", 1)
        .replacen(
            "  - id: S02\n",
            "  - id: S01b\n    start_m: 248.0\n    end_m: 250.0\n    track_form: dtvi2_short_sleeper\n    \
             traction: coasting\n    speed_limit_kmh: 80\n  - id: S02\n",
            1,
        );
    let dir = tempfile::tempdir().unwrap();
    let short = dir.path().join("short.yaml");
    std::fs::write(&short, text).unwrap();
    let (records, alerts, events) = feed(&short, msgs.into_iter().map(|(t, f)| (t, as_input(f))));
    assert!(alerts.iter().all(|a| a.section_id != "S01b"));
    let said: Vec<String> = records
        .iter()
        .filter(|r| r.section_id == "S01b")
        .filter_map(|r| r.error.clone())
        .chain(
            warnings(&events)
                .into_iter()
                .filter(|w| w.contains("S01b"))
                .map(String::from),
        )
        .collect();
    assert!(said.iter().any(|s| s.contains("samples")), "{said:?}");
}
