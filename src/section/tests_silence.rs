//! Tests of the silences of receive time (`silence.rs`): a sensor that goes quiet, position
//! fixes that stop, data that resumes, silences too short to count, extra ticks.

use super::tests::{ab1l, ab2r, fix, line, steady};
use super::*;
use crate::msg::{AccelChunk, TrackPosition};

/// One input with its receive (log) time, ns.
enum Input {
    Fix(u64, TrackPosition),
    Chunk(u64, AccelChunk),
}

/// The inputs of `n` chunk periods of 0.1 s: before each, the fixes of `lead` at 50 Hz up to
/// the period's end (those for which `skip_fix` is true left out), then the chunks
/// `chunks(k, t0)` of period k, received at its end (as `tests::feed` sends them).
fn inputs(
    lead: impl Fn(f64) -> (f64, f64),
    skip_fix: impl Fn(f64) -> bool,
    n: usize,
    mut chunks: impl FnMut(usize, f64) -> Vec<AccelChunk>,
) -> Vec<Input> {
    let mut out = Vec::new();
    let mut k_pos = 0usize;
    for ch in 0..n {
        let t0 = ch as f64 * 0.1;
        let t1 = t0 + 0.1;
        while (k_pos as f64) / 50.0 <= t1 {
            let t = k_pos as f64 / 50.0;
            k_pos += 1;
            if !skip_fix(t) {
                let (x, v) = lead(t);
                let (log, p) = fix(t, x, v);
                out.push(Input::Fix(log, p));
            }
        }
        for c in chunks(ch, t0) {
            out.push(Input::Chunk((t1 * 1e9) as u64 + 1_000_000_000, c));
        }
    }
    out
}

/// Plays `inputs` into an assembler with `opts`, ticking every `tick_ns` of log time between
/// the inputs if given, then finishes. Returns each passage with the log time of the call
/// that returned it (`u64::MAX`: finish) and the warnings.
fn play(
    opts: AssemblerOptions,
    inputs: &[Input],
    tick_ns: Option<u64>,
) -> (Vec<(u64, Passage)>, Vec<String>) {
    let mut a = Assembler::new(line(), opts);
    let mut out = Vec::new();
    let mut next_tick = 0u64;
    for input in inputs {
        let log = match input {
            Input::Fix(log, _) | Input::Chunk(log, _) => *log,
        };
        if let Some(dt) = tick_ns {
            while next_tick < log {
                out.extend(a.tick(next_tick).into_iter().map(|p| (next_tick, p)));
                next_tick += dt;
            }
        }
        let ps = match input {
            Input::Fix(log, p) => a.push_position(*log, p),
            Input::Chunk(log, c) => a.push_accel(*log, c),
        };
        out.extend(ps.into_iter().map(|p| (log, p)));
    }
    out.extend(a.finish().into_iter().map(|p| (u64::MAX, p)));
    (out, a.take_warnings())
}

/// Chunk k's 100 samples at 1 kHz, each the index of its sample time (sample i is at i ms).
fn numbered(k: usize) -> Vec<f32> {
    (0..100).map(|j| (k * 100 + j) as f32).collect()
}

/// Every field of a passage, for comparing whole passages.
#[allow(clippy::type_complexity)]
fn fields(
    p: &Passage,
) -> (
    usize,
    u32,
    String,
    [u64; 3],
    &[Segment],
    &[crate::dsp::TrackPoint],
    u64,
    bool,
    &[String],
) {
    (
        p.section_idx,
        p.passage_idx,
        // Debug: the mounting chainage of an axle-box sensor is NaN.
        format!("{:?}", p.sensor),
        [
            p.t_start.to_bits(),
            p.t_end.to_bits(),
            p.mean_speed_mps.to_bits(),
        ],
        &p.segments,
        &p.track,
        p.decided_log_time_ns,
        p.complete,
        &p.issues,
    )
}

/// The sample numbers a passage holds.
fn sample_numbers(p: &Passage) -> Vec<u32> {
    p.segments
        .iter()
        .flat_map(|g| g.samples.iter().map(|&v| v as u32))
        .collect()
}

/// A sensor that stops sending inside section A (5–15 s, last chunk received at log 10 s):
/// its passage comes out at the first input after 2 s of silence, incomplete, with the
/// samples it received; it opens no passage while quiet; the other sensor is unaffected, and
/// finish closes only what is still open (the other sensor's B).
#[test]
fn a_sensor_that_stops_mid_section_is_closed_after_the_silence() {
    let ins = inputs(
        steady,
        |_| false,
        200,
        |k, t0| {
            let mut v = vec![ab2r(t0, numbered(k))];
            if k < 90 {
                v.push(ab1l(t0, 0, 1000.0, numbered(k)));
            }
            v
        },
    );
    let (out, warnings) = play(AssemblerOptions::default(), &ins, None);
    let quiet: Vec<&(u64, Passage)> = out
        .iter()
        .filter(|(_, p)| p.sensor.sensor_id == "ab1L")
        .collect();
    assert_eq!(quiet.len(), 1, "one passage of the quiet sensor");
    let (at, p) = quiet[0];
    assert_eq!(p.section_idx, 0);
    assert_eq!(p.decided_log_time_ns, 12_000_000_000);
    // Returned by the first input after the silence: the fix received at 12.02 s.
    assert!(*at > 12_000_000_000 && *at <= 12_020_000_001, "{at}");
    assert!(!p.complete);
    assert!(
        p.issues
            .iter()
            .any(|i| i == "sensor went quiet at log time 10.000 s"),
        "{:?}",
        p.issues
    );
    let n = sample_numbers(p);
    assert!((n.len() as f64 - 4000.0).abs() <= 2.0, "{}", n.len());
    assert_eq!(n.last(), Some(&8999), "every sample received is kept");
    assert!(warnings
        .iter()
        .any(|w| w.starts_with("sensor ab1L went quiet at log time 10.000 s")));
    // The other sensor: A complete before the end, B (open at 20 s) closed by finish.
    let other: Vec<(u64, usize, bool)> = out
        .iter()
        .filter(|(_, p)| p.sensor.sensor_id == "ab2R")
        .map(|(at, p)| (*at, p.section_idx, p.complete))
        .collect();
    assert_eq!(other.len(), 2, "{other:?}");
    assert!(other[0].0 < u64::MAX && other[0].1 == 0 && other[0].2);
    assert_eq!((other[1].0, other[1].1), (u64::MAX, 1));
    assert_eq!(out.iter().filter(|(at, _)| *at == u64::MAX).count(), 1);
}

/// Position fixes that stop at 7.98 s (last received at log 8.98 s) while the chunks go on:
/// both sensors' open passages in A come out after 2 s of silence, ending at the last fix,
/// incomplete; the fixes resume at 20 s with the sensors inside B: new passages, not
/// observed from the start; no sample in two passages.
#[test]
fn positions_that_stop_close_every_open_passage() {
    let ins = inputs(
        steady,
        |t| (8.0..20.0).contains(&t),
        300,
        |k, t0| vec![ab1l(t0, 0, 1000.0, numbered(k)), ab2r(t0, numbered(k))],
    );
    let (out, warnings) = play(AssemblerOptions::default(), &ins, None);
    let last_fix_log = (7.98f64 * 1e9) as u64 + 1_000_000_000;
    let closed: Vec<&(u64, Passage)> = out
        .iter()
        .filter(|(_, p)| {
            p.issues
                .iter()
                .any(|i| i.contains("position fixes stopped"))
        })
        .collect();
    assert_eq!(closed.len(), 2, "both sensors' A");
    for (at, p) in &closed {
        assert_eq!(p.section_idx, 0);
        assert!(!p.complete);
        assert!(
            p.issues
                .contains(&"position fixes stopped at log time 8.980 s".to_string()),
            "{:?}",
            p.issues
        );
        assert_eq!(p.decided_log_time_ns, last_fix_log + 2_000_000_000);
        assert!(*at > p.decided_log_time_ns && *at <= p.decided_log_time_ns + 100_000_001);
        assert!((p.t_end - 7.98).abs() < 1e-6, "{}", p.t_end);
    }
    assert!(warnings
        .iter()
        .any(|w| w.starts_with("position fixes stopped at log time 8.980 s")));
    for id in ["ab1L", "ab2R"] {
        let ps: Vec<&Passage> = out
            .iter()
            .map(|(_, p)| p)
            .filter(|p| p.sensor.sensor_id == id)
            .collect();
        let b = ps
            .iter()
            .find(|p| p.section_idx == 1)
            .expect("a passage in B after the fixes resumed");
        assert!((b.t_start - 20.0).abs() < 0.03, "{}", b.t_start);
        assert!(!b.complete);
        assert!(
            b.issues.iter().any(|i| i.contains("not observed")),
            "{:?}",
            b.issues
        );
        let mut all: Vec<u32> = ps.iter().flat_map(|p| sample_numbers(p)).collect();
        let n = all.len();
        all.sort();
        all.dedup();
        assert_eq!(all.len(), n, "{id}: a sample in two passages");
    }
}

/// A sensor quiet from 9 s to 12 s (receive time 10 s to 13.1 s) inside A: A's passage up
/// to its last sample, then a new passage of A from its first new sample, not observed from
/// the start; B is complete. No sample in two passages, none received lost; ticking every
/// 7 ms of receive time between the inputs gives the same passages.
#[test]
fn a_sensor_that_resumes_starts_a_new_incomplete_passage() {
    let ins = inputs(
        steady,
        |_| false,
        300,
        |k, t0| {
            if (90..120).contains(&k) {
                vec![]
            } else {
                vec![ab1l(t0, 0, 1000.0, numbered(k))]
            }
        },
    );
    let (out, warnings) = play(AssemblerOptions::default(), &ins, None);
    let ps: Vec<&Passage> = out.iter().map(|(_, p)| p).collect();
    let got: Vec<(usize, bool)> = ps.iter().map(|p| (p.section_idx, p.complete)).collect();
    assert_eq!(got, [(0, false), (0, false), (1, true)], "{warnings:?}");
    let (a1, a2) = (ps[0], ps[1]);
    assert!(a1.issues.iter().any(|i| i.contains("went quiet")));
    assert!(
        a2.issues.iter().any(|i| i.contains("not observed")),
        "{:?}",
        a2.issues
    );
    assert!((a2.t_start - 12.0).abs() < 0.03, "{}", a2.t_start);
    let (n1, n2) = (sample_numbers(a1), sample_numbers(a2));
    assert_eq!(n1.last(), Some(&8999));
    assert_eq!(n2.first(), Some(&12000));
    // Every sample received between A's entry and its exit is in exactly one of the two.
    let mut both: Vec<u32> = n1.iter().chain(&n2).copied().collect();
    both.sort();
    let received: Vec<u32> = (n1[0]..=*n2.last().unwrap())
        .filter(|&i| !(9000..12000).contains(&i))
        .collect();
    assert_eq!(both, received);
    // Extra ticks change nothing.
    let (ticked, ticked_warnings) = play(AssemblerOptions::default(), &ins, Some(7_000_000));
    assert_eq!(ticked.len(), out.len());
    for ((_, p), (_, q)) in ticked.iter().zip(&out) {
        assert_eq!(fields(p), fields(q));
    }
    assert_eq!(ticked_warnings, warnings);
}

/// Silences shorter than the threshold (1.6 s without a chunk, 1.5 s without a fix, both in
/// A) change nothing: with ticks every 5 ms the passages are bit for bit those of an
/// assembler without silences and without ticks, and so are the warnings.
#[test]
fn a_silence_below_the_threshold_changes_nothing() {
    let ins = inputs(
        steady,
        |t| (8.0..9.5).contains(&t),
        300,
        |k, t0| {
            let mut v = vec![ab2r(t0, numbered(k))];
            if !(90..105).contains(&k) {
                v.push(ab1l(t0, 0, 1000.0, numbered(k)));
            }
            v
        },
    );
    let (with, with_warnings) = play(AssemblerOptions::default(), &ins, Some(5_000_000));
    let never = AssemblerOptions {
        silence_s: f64::INFINITY,
        ..AssemblerOptions::default()
    };
    let (without, without_warnings) = play(never, &ins, None);
    assert_eq!(with.len(), 4);
    assert_eq!(with.len(), without.len());
    for ((_, p), (_, q)) in with.iter().zip(&without) {
        assert_eq!(fields(p), fields(q));
    }
    assert_eq!(with_warnings, without_warnings);
    assert!(with_warnings
        .iter()
        .all(|w| !w.contains("quiet") && !w.contains("stopped")));
}
