//! Regression tests of the inputs the fuzz targets (`fuzz/`) found, each kept in
//! `tests/data/fuzz/<target>/`: every one gives clean one-line errors, no panic, no huge
//! allocation, and what is readable is still delivered.

use std::path::{Path, PathBuf};

use corrmon::ingest::{open_bag, Topics};

fn data(target: &str, name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/fuzz")
        .join(target)
        .join(name)
}

/// Reads a bag as the `mcap_replay` and `db3` targets do (record ceiling 4 MiB): the number
/// of messages delivered and every error and warning line.
fn read(path: &Path) -> (usize, Vec<String>) {
    let mut lines = Vec::new();
    let mut reader = match open_bag(path, &Topics::default()) {
        Ok(r) => r,
        Err(e) => return (0, vec![e.to_string()]),
    };
    reader.set_max_record_bytes(4 << 20);
    let mut messages = 0;
    while let Some(item) = reader.next_item() {
        match item {
            Ok(_) => messages += 1,
            Err(e) => lines.push(e.to_string()),
        }
        lines.extend(reader.take_warnings());
    }
    for l in &lines {
        assert!(
            !l.contains('\n') && !l.contains('\r'),
            "not one line: {l:?}"
        );
    }
    (messages, lines)
}

/// mcap_replay: a Chunk Index in the summary whose compression string claims 2 223 794 265
/// bytes in a record of 88. The mcap crate reserved the declared length before reading it
/// (a 2.2 GB allocation, libFuzzer's out-of-memory); the declared lengths are now checked
/// against the record first, the summary is reported and the file read without it.
#[test]
fn chunk_index_with_a_huge_string_length_is_refused_before_allocation() {
    let path = data("mcap_replay", "chunk_index_huge_compression_len.mcap");
    let (messages, lines) = read(&path);
    let want = "summary section at offset 3212: Chunk Index at offset 5405: compression of \
                2223794265 bytes at byte 68 runs past the record's 88 bytes; read without it";
    assert!(
        lines.iter().any(|l| l.ends_with(want)),
        "expected an error ending {want:?}, got {lines:#?}"
    );
    // The fuzzer also damaged the length of the record after the summary.
    assert_eq!(lines.len(), 2, "{lines:#?}");
    assert!(lines[1].contains("record at offset 5502: file ends after 212 of"));
    assert_eq!(
        messages, 8,
        "every message of the data section is still delivered"
    );
}

/// db3: a SQLite file whose `messages` schema text is damaged; SQLite's error quotes the
/// schema, line breaks included, which made a multi-line error. Errors of ingest are one line
/// (line breaks folded into a space).
#[test]
fn sqlite_error_quoting_a_multi_line_schema_is_one_line() {
    let path = data("db3", "malformed_schema_multiline_error.db3");
    let (messages, lines) = read(&path);
    assert_eq!(messages, 0);
    assert_eq!(lines.len(), 1, "{lines:#?}");
    assert!(
        lines[0].contains("SQLite: malformed database schema (messages)")
            && lines[0].contains("NOT NULL, data BLOB NOT NULL)"),
        "{}",
        lines[0]
    );
}

/// Reads `path` into a monitor on the demo line (as `corrmon replay` does, jobs inline):
/// the messages delivered, the warnings (each one line) and the section records.
fn monitor_over(path: &Path) -> (usize, Vec<String>, Vec<corrmon::monitor::SectionRecord>) {
    use corrmon::buffers::BufferPool;
    use corrmon::config::{Libraries, Line};
    use corrmon::ingest::Frame;
    use corrmon::monitor::{Event, Input, Monitor, MonitorOptions, MonitorSetup};

    let libs = Libraries::builtin().unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let line = Line::load(&root.join("bags/demo_line.yaml"), &libs).unwrap();
    let mut monitor = Monitor::new(MonitorSetup {
        line,
        analysis: libs.analysis.clone(),
        mode_tables: Vec::new(),
        pool: BufferPool::new(),
        options: MonitorOptions::default(),
    });
    let mut reader = open_bag(path, &Topics::default()).unwrap();
    let mut messages = 0;
    while let Some(item) = reader.next_item() {
        // Damage reported as error items is the reader's subject (`read` above); the monitor
        // gets what is readable.
        let Ok(r) = item else { continue };
        messages += 1;
        let input = match r.frame {
            Frame::Accel(c) => Input::Accel(c),
            Frame::Position(p) => Input::Position(p),
        };
        monitor.push(r.log_time_ns, input);
    }
    monitor.finish();
    let mut analyser = corrmon::spectra::Analyser::new();
    monitor.run_jobs(&mut analyser);
    assert!(monitor.is_idle());
    let mut warnings = Vec::new();
    while let Some(ev) = monitor.poll_event() {
        if let Event::Warning(w) = ev {
            assert!(!w.contains('\n'), "{w:?}");
            warnings.push(w);
        }
    }
    (messages, warnings, monitor.records())
}

/// db3 (the monitor's path): a position fix whose header stamp is 115 days after its
/// neighbours. The track of a passage between them was densified over the whole gap at 2 ms
/// steps (5e9 points, a 99 GB allocation); a gap is now densified only around the passage.
#[test]
fn a_fix_far_away_in_time_does_not_densify_the_whole_gap() {
    let (messages, _, _) = monitor_over(&data("db3", "position_fix_115_days_late.db3"));
    assert_eq!(messages, 8);
}

/// Position stamps 41 days ahead, then 30 days back (fuzz db3, found by the CI's 15 s run):
/// the time axis continues after each jump, so the passage's two sensors' 16 samples sat
/// 30 days apart on it, and the track was densified over the hull of the segments (26 GB).
/// Each segment now gets the track near itself only.
#[test]
fn segments_far_apart_in_time_densify_only_near_each() {
    let (messages, warnings, records) =
        monitor_over(&data("db3", "position_stamps_jumping_30_days.db3"));
    assert_eq!(messages, 8);
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("header stamp went back")),
        "{warnings:?}"
    );
    assert!(!records.is_empty());
    assert!(records
        .iter()
        .all(|r| r.error.as_deref().is_some_and(|e| e.contains("samples"))));
}

/// A sensor id holding a line break and a control character (fuzz mcap_replay): the monitor's
/// warning that quotes it ("wheelset 101 is outside 1..=4") is one line, the id escaped.
#[test]
fn a_sensor_id_with_a_line_break_is_quoted_on_one_line() {
    let (messages, warnings, _) =
        monitor_over(&data("mcap_replay", "sensor_id_with_a_line_break.mcap"));
    assert!(messages > 0);
    assert!(
        warnings
            .iter()
            .any(|w| w.contains("is outside 1..=4 of vehicle `metro_b`; sensor ignored")),
        "{warnings:?}"
    );
}
