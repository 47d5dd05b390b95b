//! Unit tests of the monitor's own logic: sibling grouping by receive time.

use super::*;
use crate::config::Libraries;

fn demo_monitor() -> Monitor {
    let libs = Libraries::builtin().unwrap();
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("bags/demo_line.yaml");
    Monitor::new(MonitorSetup {
        line: Line::load(&path, &libs).unwrap(),
        analysis: libs.analysis.clone(),
        mode_tables: vec![],
        pool: BufferPool::new(),
        options: MonitorOptions::default(),
    })
}

fn finished(section: usize, id: &str, wheelset: u16, rail: bool, decided_ns: u64) -> Passage {
    let mut sensor = crate::section::SensorInfo::left_axle_box(id);
    sensor.wheelset = wheelset;
    if rail {
        sensor.location = Location::Rail;
        sensor.wheelset = 0;
    }
    Passage {
        section_idx: section,
        passage_idx: 0,
        sensor,
        t_start: 10.0 * section as f64,
        t_end: 10.0 * section as f64 + 9.0,
        segments: vec![],
        track: vec![],
        mean_speed_mps: 0.0,
        decided_log_time_ns: decided_ns,
        complete: true,
        issues: vec![],
        deferred: None,
    }
}

fn ids(j: Job) -> Vec<String> {
    j.passages.into_iter().map(|p| p.sensor.sensor_id).collect()
}

/// Axle-box passages of one wheelset through one section wait for each other and become one
/// job once their wait is over (receive time, not wall time); other wheelsets, other sections
/// and wayside sensors go on their own, the wayside ones at once; nothing is kept back at the
/// end; jobs are numbered in the order they are handed out.
#[test]
fn siblings_are_dispatched_together() {
    let mut m = demo_monitor();
    let s = 1_000_000_000;
    m.dispatch(finished(1, "l", 1, false, 5 * s));
    m.dispatch(finished(1, "wayside", 0, true, 5 * s));
    m.dispatch(finished(1, "r", 1, false, 5 * s + 100));
    m.dispatch(finished(1, "l2", 2, false, 5 * s + 200));
    m.release(5 * s + 300);
    let j = m.poll_job().unwrap();
    assert_eq!(j.seq, 0);
    assert_eq!(ids(j), ["wayside"]);
    assert!(
        m.poll_job().is_none(),
        "siblings handed out before their wait is over"
    );
    m.release(5 * s + m.opts.sibling_wait_ns);
    let j = m.poll_job().unwrap();
    assert_eq!(j.seq, 1);
    assert_eq!(ids(j), ["l", "r"]);
    assert!(m.poll_job().is_none());
    m.dispatch(finished(2, "l", 1, false, 20 * s));
    m.release(u64::MAX);
    assert_eq!(ids(m.poll_job().unwrap()), ["l2"]);
    assert_eq!(ids(m.poll_job().unwrap()), ["l"]);
    assert!(m.poll_job().is_none() && m.waiting.is_empty());
}

/// A group with a passage of every axle-box stream seen on its wheelset goes at once (the
/// node's alert latency), a group still missing one waits.
#[test]
fn a_complete_sibling_group_goes_at_once() {
    let mut m = demo_monitor();
    let s = 1_000_000_000;
    for (w, id) in [(1u16, "l"), (1, "r"), (2, "l2"), (2, "r2")] {
        m.axle_box_streams
            .entry(w)
            .or_default()
            .insert((id.to_string(), 0));
    }
    m.dispatch(finished(1, "l", 1, false, 5 * s));
    m.dispatch(finished(1, "l2", 2, false, 5 * s));
    assert!(m.poll_job().is_none(), "half groups wait");
    m.dispatch(finished(1, "r", 1, false, 5 * s + 100));
    assert_eq!(
        ids(m.poll_job().unwrap()),
        ["l", "r"],
        "before its wait is over"
    );
    assert!(m.poll_job().is_none(), "wheelset 2 still waits for r2");
    m.release(5 * s + m.opts.sibling_wait_ns);
    assert_eq!(ids(m.poll_job().unwrap()), ["l2"]);
}

/// Results are taken in the order the jobs were handed out, whichever comes back first: a
/// later job's result waits for the earlier one's.
#[test]
fn results_are_applied_in_job_order() {
    let mut m = demo_monitor();
    let s = 1_000_000_000;
    m.dispatch(finished(1, "wayside", 0, true, 5 * s));
    m.dispatch(finished(2, "wayside", 0, true, 6 * s));
    let (a, b) = (m.poll_job().unwrap(), m.poll_job().unwrap());
    let mut analyser = crate::spectra::Analyser::new();
    let (da, db) = (a.run(&mut analyser), b.run(&mut analyser));
    m.complete(db);
    assert!(m.entries.is_empty(), "job 1 applied before job 0");
    assert!(!m.is_idle());
    m.complete(da);
    assert_eq!(m.entries.len(), 2);
    assert_eq!(m.entries[0].analysed.passage.section_idx, 1);
    assert!(m.is_idle());
    // Both fail (no samples): judged as not analysed, with a warning each.
    let warnings = std::iter::from_fn(|| m.poll_event())
        .filter(|e| matches!(e, Event::Warning(_)))
        .count();
    assert_eq!(warnings, 2);
}
