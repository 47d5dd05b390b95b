//! Tests of the assembler: placing sensors and passages on the track, damaged data,
//! deferred materialisation, recycled buffers. The helpers here (a two-section line, fixes,
//! chunks, drivers) serve `tests_silence.rs` too.

use super::*;
use crate::buffers::BufferPool;
use crate::config::{Libraries, Line, Rail};
use crate::msg::{AccelChunk, Header, Time, TrackPosition};

const LINE: &str = "line_id: t\nvehicle: metro_b\nfriction_coefficient: 0.4\nsections:\n\
- {id: A, start_m: 100, end_m: 200, track_form: dtvi2_short_sleeper, traction: coasting, speed_limit_kmh: 60}\n\
- {id: B, start_m: 200, end_m: 300, radius_m: 350, curve: right, track_form: dtvi2_short_sleeper, traction: coasting, speed_limit_kmh: 60}\n";

pub(super) fn line() -> Line {
    Line::parse("t.yaml", LINE, &Libraries::builtin().unwrap()).unwrap()
}

pub(super) fn stamp(t: f64) -> Header {
    Header {
        stamp: Time::from_nanos((1.0e9 + t * 1e9) as u64),
        frame_id: String::new(),
    }
}

/// A position fix at time `t` (s) and its log time (ns): received when stamped.
pub(super) fn fix(t: f64, chainage_m: f64, speed_mps: f64) -> (u64, TrackPosition) {
    let p = TrackPosition {
        header: stamp(t),
        line_id: "t".into(),
        chainage_m,
        speed_mps,
    };
    ((t * 1e9) as u64 + 1_000_000_000, p)
}

/// Constant speed 10 m/s from chainage 50; sensor on wheelset 2 (offset 2.2 m for
/// metro_b? the library says so) sampled at 1 kHz in 100-sample chunks.
pub(super) fn run(nan_at: Option<usize>, drop_chunk: Option<usize>) -> Vec<Passage> {
    let mut a = Assembler::new(line(), AssemblerOptions::default());
    let fs = 1000.0;
    let v = 10.0;
    let off = a.line().vehicle.wheelset_offsets_m[1];
    let mut out = Vec::new();
    let n_chunks = 400; // 40 s: leading from 50 m to 450 m
    let mut k_pos = 0;
    for ch in 0..n_chunks {
        let t0 = ch as f64 * 0.1;
        // positions at 50 Hz up to the chunk's end
        while (k_pos as f64) * 0.02 <= t0 + 0.1 {
            let t = k_pos as f64 * 0.02;
            let (log, p) = fix(t, 50.0 + v * t, v);
            out.extend(a.push_position(log, &p));
            k_pos += 1;
        }
        if Some(ch) == drop_chunk {
            continue;
        }
        let mut samples: Vec<f32> = (0..100)
            .map(|i| ((t0 + i as f64 / fs) * 3.0).sin() as f32)
            .collect();
        if let Some(j) = nan_at {
            if ch == j {
                samples[10] = f32::NAN;
            }
        }
        let c = ab2r(t0, samples);
        out.extend(a.push_accel(((t0 + 0.1) * 1e9) as u64 + 1_000_000_000, &c));
    }
    out.extend(a.finish());
    assert!(off > 0.0);
    out
}

#[test]
fn axle_box_passages_are_offset_by_the_wheelset_position() {
    let ps = run(None, None);
    let off = line().vehicle.wheelset_offsets_m[1];
    let v = 10.0;
    assert_eq!(ps.len(), 2, "{ps:?}");
    let a = &ps[0];
    assert_eq!(a.section_idx, 0);
    // Sensor reaches 100 m when the leading wheelset is at 100 + off: t = (50 + off) / v.
    assert!(
        (a.t_start - (50.0 + off) / v).abs() < 1e-6,
        "{} vs {}",
        a.t_start,
        (50.0 + off) / v
    );
    assert!((a.t_end - (150.0 + off) / v).abs() < 1e-6);
    assert!((a.mean_speed_mps - v).abs() < 1e-6);
    assert!(a.complete, "{:?}", a.issues);
    assert_eq!(a.segments.len(), 1);
    assert!((a.samples_used() as f64 - 10.0 * 1000.0).abs() <= 2.0);
    // The track is the sensor's chainage: 100 m at entry.
    let x0 = a
        .track
        .iter()
        .find(|p| p.time_s >= a.t_start)
        .unwrap()
        .chainage_m;
    assert!((x0 - 100.0).abs() < 0.1, "{x0}");
    let b = &ps[1];
    assert_eq!(b.section_idx, 1);
    assert_eq!(line().sections[1].rail_for_side(b.sensor.side), Rail::Inner);
    // right curve, right side
}

#[test]
fn nan_samples_split_the_segment_and_mark_incomplete() {
    let ps = run(Some(120), None); // chunk 120: t 12.0 s, inside section A
    let a = &ps[0];
    assert!(!a.complete);
    assert_eq!(a.segments.len(), 2);
    assert!(a
        .segments
        .iter()
        .all(|s| s.samples.iter().all(|v| v.is_finite())));
    assert!(ps[1].complete);
}

#[test]
fn a_dropped_chunk_is_a_gap_and_marks_incomplete() {
    let ps = run(None, Some(220)); // t 22.0 s: section B for the sensor
    assert!(ps[0].complete);
    assert!(!ps[1].complete);
    assert!(
        ps[1].issues.iter().any(|i| i.contains("gap")),
        "{:?}",
        ps[1].issues
    );
    assert_eq!(ps[1].segments.len(), 2);
}

/// Drives an assembler: `n_chunks` chunk periods of `chunk_s`; before each, the fixes of the
/// leading chainage `lead(t)` (m, m/s) at `pos_hz` up to the period's end (those for which
/// `skip` is true left out); then the chunks `chunks(k, t0)` of period k, received at its
/// end. Returns the passages and the warnings.
pub(super) fn feed(
    lead: impl Fn(f64) -> (f64, f64),
    skip: impl Fn(f64) -> bool,
    pos_hz: f64,
    chunk_s: f64,
    n_chunks: usize,
    chunks: impl FnMut(usize, f64) -> Vec<AccelChunk>,
) -> (Vec<Passage>, Vec<String>) {
    let mut a = Assembler::new(line(), AssemblerOptions::default());
    let mut out = Vec::new();
    feed_each(&mut a, lead, skip, pos_hz, chunk_s, n_chunks, chunks, |p| {
        out.push(p)
    });
    (out, a.take_warnings())
}

/// [`feed`] into the assembler `a`, each passage to `on_passage` as soon as it is built.
#[allow(clippy::too_many_arguments)]
pub(super) fn feed_each(
    a: &mut Assembler,
    lead: impl Fn(f64) -> (f64, f64),
    skip: impl Fn(f64) -> bool,
    pos_hz: f64,
    chunk_s: f64,
    n_chunks: usize,
    mut chunks: impl FnMut(usize, f64) -> Vec<AccelChunk>,
    mut on_passage: impl FnMut(Passage),
) {
    let mut k_pos = 0usize;
    for ch in 0..n_chunks {
        let t0 = ch as f64 * chunk_s;
        let t1 = t0 + chunk_s;
        while (k_pos as f64) / pos_hz <= t1 {
            let t = k_pos as f64 / pos_hz;
            k_pos += 1;
            if skip(t) {
                continue;
            }
            let (x, v) = lead(t);
            let (log, p) = fix(t, x, v);
            a.push_position(log, &p)
                .into_iter()
                .for_each(&mut on_passage);
        }
        for c in chunks(ch, t0) {
            a.push_accel((t1 * 1e9) as u64 + 1_000_000_000, &c)
                .into_iter()
                .for_each(&mut on_passage);
        }
    }
    a.finish().into_iter().for_each(&mut on_passage);
}

/// A shuttle at `v` m/s over A (100–200 m) and B (200–300 m): forward from 50 m to 350 m,
/// back, forward again (legs of 300 m).
pub(super) fn shuttle(v: f64) -> impl Fn(f64) -> (f64, f64) {
    move |t| {
        let leg = 300.0 / v;
        let k = (t / leg).floor();
        let s = t - k * leg;
        if (k as i64) % 2 == 0 {
            (50.0 + v * s, v)
        } else {
            (350.0 - v * s, v)
        }
    }
}

/// A chunk of sensor `ab1L` (axle box, wheelset 1, left) stamped at `t_stamp`.
pub(super) fn ab1l(t_stamp: f64, axis: u8, rate_hz: f64, samples: Vec<f32>) -> AccelChunk {
    AccelChunk {
        header: stamp(t_stamp),
        sensor_id: "ab1L".into(),
        location: 0,
        side: 0,
        axis,
        wheelset: 1,
        chainage_m: f64::NAN,
        sample_rate_hz: rate_hz,
        samples,
    }
}

/// A chunk of sensor `ab2R` (axle box, wheelset 2, right) stamped at `t0`, 1 kHz.
pub(super) fn ab2r(t0: f64, samples: Vec<f32>) -> AccelChunk {
    AccelChunk {
        header: stamp(t0),
        sensor_id: "ab2R".into(),
        location: 0,
        side: 1,
        axis: 0,
        wheelset: 2,
        chainage_m: f64::NAN,
        sample_rate_hz: 1000.0,
        samples,
    }
}

/// [`feed`] with one vertical `ab1L` stream at 1 kHz in 100-sample chunks for `total` s.
pub(super) fn drive(
    lead: impl Fn(f64) -> (f64, f64),
    total: f64,
    pos_hz: f64,
    skip: impl Fn(f64) -> bool,
) -> (Vec<Passage>, Vec<String>) {
    let n = (total * 10.0).round() as usize;
    feed(lead, skip, pos_hz, 0.1, n, |_, t0| {
        vec![ab1l(t0, 0, 1000.0, vec![0.5; 100])]
    })
}

/// Constant 10 m/s from chainage 50 m.
pub(super) fn steady(t: f64) -> (f64, f64) {
    (50.0 + 10.0 * t, 10.0)
}

/// [`feed`] of [`steady`] travel, fixes at 50 Hz, 300 chunk periods of 0.1 s (30 s: sections
/// A and B).
fn feed_steady(chunks: impl FnMut(usize, f64) -> Vec<AccelChunk>) -> (Vec<Passage>, Vec<String>) {
    feed(steady, |_| false, 50.0, 0.1, 300, chunks)
}

/// Passages whose materialisation is deferred and done on another thread are exactly the
/// passages of an assembler that materialises them itself: a shuttle over A and B with
/// non-finite samples (single values, at chunk edges, whole chunks), a lost chunk and a
/// sample-rate change, chunks taken by value on the deferring side.
#[test]
fn deferred_passages_materialised_elsewhere_are_the_assembled_ones() {
    let (fs, chunk_s) = (1000.0, 0.1);
    let mut eager = Assembler::new(line(), AssemblerOptions::default());
    let mut lazy = Assembler::new(line(), AssemblerOptions::default());
    lazy.defer_materialisation(true);
    let (mut want, mut got) = (Vec::new(), Vec::new());
    let lead = shuttle(20.0);
    let mut k_pos = 0usize;
    for ch in 0..450usize {
        let t0 = ch as f64 * chunk_s;
        let t1 = t0 + chunk_s;
        while (k_pos as f64) / 50.0 <= t1 {
            let t = k_pos as f64 / 50.0;
            k_pos += 1;
            let (x, v) = lead(t);
            let (log, p) = fix(t, x, v);
            want.extend(eager.push_position(log, &p));
            got.extend(lazy.push_position(log, &p));
        }
        if ch == 200 {
            continue; // lost chunk (t 20 s, in B on the way back): a gap
        }
        let rate = if ch >= 330 { 2.0 * fs } else { fs };
        let n = (rate * chunk_s) as usize;
        let mut samples: Vec<f32> = (0..n).map(|j| (ch * 1000 + j) as f32).collect();
        match ch % 37 {
            3 => samples[17] = f32::NAN,
            5 => samples[0] = f32::INFINITY,
            6 => samples[n - 1] = f32::NAN,
            9 => samples.iter_mut().for_each(|v| *v = f32::NAN),
            _ => {}
        }
        let c = ab1l(t0, 0, rate, samples);
        let log = (t1 * 1e9) as u64 + 1_000_000_000;
        want.extend(eager.push_accel(log, &c));
        got.extend(lazy.push_accel_owned(log, c));
    }
    want.extend(eager.finish());
    got.extend(lazy.finish());
    assert!(want.len() >= 6, "{}", want.len());
    assert!(want.iter().all(|p| p.deferred.is_none()));
    assert!(got
        .iter()
        .all(|p| p.deferred.is_some() && p.segments.is_empty() && p.track.is_empty()));
    let got = std::thread::spawn(move || {
        got.into_iter()
            .map(|mut p| {
                p.materialise();
                p
            })
            .collect::<Vec<_>>()
    })
    .join()
    .unwrap();
    assert_eq!(got.len(), want.len());
    let mut split = 0;
    for (g, w) in got.iter().zip(&want) {
        assert_eq!(
            (g.section_idx, g.passage_idx, g.t_start, g.t_end),
            (w.section_idx, w.passage_idx, w.t_start, w.t_end)
        );
        assert_eq!(g.segments, w.segments);
        assert_eq!(g.track, w.track);
        assert_eq!(g.mean_speed_mps, w.mean_speed_mps);
        assert_eq!((g.complete, &g.issues), (w.complete, &w.issues));
        assert!(g.deferred.is_none());
        split += usize::from(w.segments.len() > 1);
    }
    // The damage reached the passages (the comparison covers the split cases).
    assert!(split >= 3, "{split}");
    assert!(want
        .iter()
        .any(|p| p.issues.iter().any(|i| i.contains("gap"))));
    assert!(want
        .iter()
        .any(|p| p.issues.iter().any(|i| i.contains("sample rate changed"))));
}

/// A consumed passage given back puts its segment buffers on the pool's samples shelf and its
/// track on the tracks shelf (whose policy `buffers` tests); a take then hands out the
/// smallest that fits.
#[test]
fn a_given_passage_fills_the_pool() {
    let pool = SamplePool::default();
    let mut passage = Passage {
        section_idx: 0,
        passage_idx: 0,
        sensor: SensorInfo::left_axle_box("s"),
        t_start: 0.0,
        t_end: 1.0,
        segments: [1000, 0, 500]
            .iter()
            .map(|&c| Segment {
                t0: 0.0,
                sample_rate_hz: 1.0,
                samples: Vec::with_capacity(c),
            })
            .collect(),
        track: Vec::with_capacity(300),
        mean_speed_mps: 1.0,
        decided_log_time_ns: 0,
        complete: true,
        issues: Vec::new(),
        deferred: None,
    };
    pool.give(&mut passage);
    assert!(passage.segments.is_empty() && passage.track.capacity() == 0);
    let shared: BufferPool = pool.0.clone();
    assert_eq!(shared.samples().len(), 2, "the empty buffer is not kept");
    assert_eq!(shared.tracks().len(), 1);
    assert_eq!(shared.samples().take(400).capacity(), 500);
    assert_eq!(shared.samples().take(400).capacity(), 1000);
    assert!(shared.samples().take(400).capacity() >= 400);
    assert_eq!(shared.tracks().take(10).capacity(), 300);
}

/// Passages built from buffers handed back to the pool hold exactly their own samples: a
/// shuttle over A and B (six passages) with every sample numbered by its time index, each
/// passage checked against the numbering and given back before the next is built.
#[test]
fn recycled_sample_buffers_hold_exactly_their_passage() {
    let mut a = Assembler::new(line(), AssemblerOptions::default());
    let pool = a.sample_pool();
    let (fs, chunk) = (1000.0, 100usize);
    let mut seen = 0;
    let mut reused = 0;
    let mut given: Vec<*const f32> = Vec::new();
    let check = |mut p: Passage| {
        assert!(p.complete, "{:?}", p.issues);
        assert_eq!(p.segments.len(), 1);
        let g = &p.segments[0];
        let i0 = (g.t0 * fs).round();
        for (k, &x) in g.samples.iter().enumerate() {
            assert_eq!(x, (i0 + k as f64) as f32, "passage {seen} sample {k}");
        }
        if given.contains(&g.samples.as_ptr()) {
            reused += 1;
        }
        given.push(g.samples.as_ptr());
        seen += 1;
        pool.give(&mut p);
        assert!(p.segments.is_empty());
    };
    // Fixes at 50 Hz, chunks of 0.1 s, 45 s.
    feed_each(
        &mut a,
        shuttle(20.0),
        |_| false,
        50.0,
        0.1,
        450,
        |ch, t0| {
            let samples: Vec<f32> = (0..chunk).map(|j| (ch * chunk + j) as f32).collect();
            vec![ab1l(t0, 0, fs, samples)]
        },
        check,
    );
    assert_eq!(seen, 6);
    assert!(reused >= 4, "only {reused} of 6 passages reused a buffer");
}

/// Regression (contract audit finding 1): a shuttle forward, back and forward again over
/// the adjacent sections A (100–200 m) and B (200–300 m) at 20 m/s with 50 Hz fixes (0.4 m
/// per fix, more than the boundary hysteresis). Every passage starts and ends at the exact
/// crossing times of its boundaries (interpolated between fixes), the forward entries from
/// A into B included, which used to look for a crossing of B's far end (one fix late on the
/// first pass, the previous reverse pass's crossing on later ones).
#[test]
fn shuttle_passages_start_and_end_at_their_boundary_crossings() {
    let v = 20.05;
    let (ps, _) = drive(shuttle(v), 45.0, 50.0, |_| false);
    let got: Vec<(usize, u32, f64, f64)> = ps
        .iter()
        .map(|p| (p.section_idx, p.passage_idx, p.t_start, p.t_end))
        .collect();
    // (section, passage, entry, exit) from the boundary chainages (legs of 300 m).
    let leg = 300.0 / v;
    let fwd = |x: f64, k: f64| k * leg + (x - 50.0) / v;
    let back = |x: f64, k: f64| k * leg + (350.0 - x) / v;
    let want = [
        (0, 0, fwd(100.0, 0.0), fwd(200.0, 0.0)),
        (1, 0, fwd(200.0, 0.0), fwd(300.0, 0.0)),
        (1, 1, back(300.0, 1.0), back(200.0, 1.0)),
        (0, 1, back(200.0, 1.0), back(100.0, 1.0)),
        (0, 2, fwd(100.0, 2.0), fwd(200.0, 2.0)),
        (1, 2, fwd(200.0, 2.0), fwd(300.0, 2.0)),
    ];
    assert_eq!(got.len(), want.len(), "{got:?}");
    for w in want {
        let g = got
            .iter()
            .find(|g| (g.0, g.1) == (w.0, w.1))
            .unwrap_or_else(|| panic!("no passage {w:?} in {got:?}"));
        assert!(
            (g.2 - w.2).abs() <= 1e-6 && (g.3 - w.3).abs() <= 1e-6,
            "passage {w:?}: got {g:?}"
        );
    }
}

/// Fixes at 1 Hz (GNSS-like) are the stream's rate, not gaps (contract audit finding 3):
/// passages complete and no gap warning. A real gap in that stream (6 s without a fix)
/// still is one (7 s between fixes), and marks the passage it falls in incomplete.
#[test]
fn slow_position_fixes_are_not_gaps_but_a_missing_run_of_them_is() {
    let lead = steady;
    let (ps, warnings) = drive(lead, 30.0, 1.0, |_| false);
    assert_eq!(ps.len(), 2, "{ps:?}");
    for p in &ps {
        assert!(p.complete, "{:?}", p.issues);
    }
    assert!(
        warnings.iter().all(|w| !w.contains("no fix")),
        "{warnings:?}"
    );
    assert!((ps[0].t_start - 5.0).abs() < 1e-6 && (ps[0].t_end - 15.0).abs() < 1e-6);
    // The fixes of 8 … 13 s missing: inside section A (5–15 s).
    let (ps, warnings) = drive(lead, 30.0, 1.0, |t| (7.5..13.5).contains(&t));
    assert!(
        warnings.iter().any(|w| w.contains("no fix for 7.000 s")),
        "{warnings:?}"
    );
    let a = ps.iter().find(|p| p.section_idx == 0).expect("section A");
    assert!(!a.complete);
    assert!(ps.iter().find(|p| p.section_idx == 1).expect("B").complete);
}

/// Chunks of 7 s (contract audit finding 5): the sensor's first chunk arrives when the
/// train is already inside section A; the sensor is placed where the train was at its
/// first sample, so A's passage starts at A's boundary and both passages are complete.
#[test]
fn long_chunks_lose_no_section() {
    let (out, _) = feed(
        steady,
        |_| false,
        50.0,
        7.0,
        5,
        |_, t0| vec![ab1l(t0, 0, 1000.0, vec![0.5; 7000])],
    );
    let got: Vec<(usize, f64, f64, bool)> = out
        .iter()
        .map(|p| (p.section_idx, p.t_start, p.t_end, p.complete))
        .collect();
    assert_eq!(got.len(), 2, "{got:?}");
    for (p, (sec, t_a, t_b)) in out.iter().zip([(0, 5.0, 15.0), (1, 15.0, 25.0)]) {
        assert_eq!(p.section_idx, sec);
        assert!(
            (p.t_start - t_a).abs() < 1e-6 && (p.t_end - t_b).abs() < 1e-6,
            "{got:?}"
        );
        assert!(p.complete, "{:?}", p.issues);
    }
}

/// A triaxial sensor sending its vertical and lateral axes under one sensor_id (contract
/// audit finding 4): two streams, each complete, no clock jump; the vertical one keeps the
/// plain id, the lateral one is `id:lateral`.
#[test]
fn axes_under_one_sensor_id_are_separate_streams() {
    // Lateral first on purpose: the vertical axis still gets the plain id.
    let (out, warnings) = feed_steady(|_, t0| {
        [1u8, 0]
            .into_iter()
            .map(|axis| ab1l(t0, axis, 1000.0, vec![0.5 + axis as f32; 100]))
            .collect()
    });
    assert!(
        warnings.iter().all(|w| !w.contains("went back")),
        "{warnings:?}"
    );
    let mut got: Vec<(usize, String, u8, bool)> = out
        .iter()
        .map(|p| {
            (
                p.section_idx,
                p.sensor.sensor_id.clone(),
                p.sensor.axis,
                p.complete,
            )
        })
        .collect();
    got.sort();
    assert_eq!(
        got,
        vec![
            (0, "ab1L".into(), 0, true),
            (0, "ab1L:lateral".into(), 1, true),
            (1, "ab1L".into(), 0, true),
            (1, "ab1L:lateral".into(), 1, true),
        ]
    );
    for p in &out {
        let want = if p.sensor.axis == 0 { 0.5 } else { 1.5 };
        assert!(p
            .segments
            .iter()
            .all(|g| g.samples.iter().all(|&v| v == want)));
    }
}

/// Chunk stamps with ±2 ms jitter and per-chunk measured sample rates (±2e-6 relative)
/// are one continuous stream (contract audit finding 15): one segment per passage,
/// complete, no warning; a dropped chunk in the same stream is still a gap.
#[test]
fn stamp_jitter_and_measured_rates_are_one_stream() {
    for drop in [None, Some(120usize)] {
        let (out, warnings) = feed_steady(|ch, t0| {
            if Some(ch) == drop {
                return vec![];
            }
            let jitter = 0.002
                * ((ch as f64 * 12.9898).sin() * 43758.5453)
                    .fract()
                    .mul_add(2.0, -1.0);
            let rate = 1000.0 * (1.0 + 2e-6 * ((ch % 3) as f64 - 1.0));
            vec![ab1l(t0 + jitter, 0, rate, vec![0.5; 100])]
        });
        assert_eq!(out.len(), 2);
        match drop {
            None => {
                assert!(warnings.is_empty(), "{warnings:?}");
                for p in &out {
                    assert!(p.complete && p.segments.len() == 1, "{:?}", p.issues);
                }
            }
            Some(_) => {
                // Chunk 120 (12.0 s) falls in section A (5–15 s).
                assert!(warnings.iter().any(|w| w.contains("gap")), "{warnings:?}");
                assert!(!out[0].complete && out[1].complete);
            }
        }
    }
}

/// Regression: position jitter at a standstill near a section boundary must neither flip
/// the direction of travel nor split a passage (review finding C1). The train stops for
/// 10 s with the wheelset-3 sensor 0.1 m before the A/B boundary, fixes jittering ±1 cm.
#[test]
fn jitter_at_a_standstill_does_not_split_passages() {
    let mut a = Assembler::new(line(), AssemblerOptions::default());
    let off = a.line().vehicle.wheelset_offsets_m[2];
    let stop_x = 200.0 + off - 0.1;
    // Leading chainage: 10 m/s from 50 m to stop_x, 10 s standing, then 10 m/s again.
    let t_stop = (stop_x - 50.0) / 10.0;
    let lead = |t: f64| -> (f64, f64) {
        if t < t_stop {
            (50.0 + 10.0 * t, 10.0)
        } else if t < t_stop + 10.0 {
            (stop_x, 0.0)
        } else {
            (stop_x + 10.0 * (t - t_stop - 10.0), 10.0)
        }
    };
    let mut out = Vec::new();
    let fs = 1000.0;
    let total = t_stop + 10.0 + 40.0;
    let mut k_pos = 0usize;
    for ch in 0..(total * 10.0) as usize {
        let t0 = ch as f64 * 0.1;
        while (k_pos as f64) * 0.02 <= t0 + 0.1 {
            let t = k_pos as f64 * 0.02;
            let (x, v) = lead(t);
            // Deterministic ±1 cm jitter.
            let jitter = 0.01 * ((k_pos as f64 * 12.9898).sin() * 43758.5453).fract();
            let (log, p) = fix(t, x + jitter, v);
            out.extend(a.push_position(log, &p));
            k_pos += 1;
        }
        let c = AccelChunk {
            header: stamp(t0),
            sensor_id: "ab3L".into(),
            location: 0,
            side: 0,
            axis: 0,
            wheelset: 3,
            chainage_m: f64::NAN,
            sample_rate_hz: fs,
            samples: vec![0.5; 100],
        };
        out.extend(a.push_accel(((t0 + 0.1) * 1e9) as u64 + 1_000_000_000, &c));
    }
    out.extend(a.finish());
    let ids: Vec<(usize, u32)> = out.iter().map(|p| (p.section_idx, p.passage_idx)).collect();
    assert_eq!(ids, vec![(0, 0), (1, 0)], "one passage per section");
    assert!(a.take_warnings().iter().all(|w| !w.contains("reversed")));
    // Section A's passage includes the standstill and covers the section.
    let pa = &out[0];
    assert!(pa.complete, "{:?}", pa.issues);
    assert!(pa.t_end - pa.t_start > 10.0 + 9.0);
}
