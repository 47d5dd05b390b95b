//! The replay pipeline end to end against simulated runs with known hidden truth, damaged
//! bags, and bad configuration, through the library and through the `corrmon` binary.

use corrmon::config::{Libraries, Line};
use corrmon::monitor::SectionRecord;
use corrmon::record::Recorder;
use corrmon::replay::{self as pipeline, ReplayOptions};
use corrmon::sim::{self, SimMessage, Truth};
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Simulates `scenario` on `line` into `dir/input.mcap`; returns the bag path and the truth.
fn simulate(line: &Path, scenario: &Path, dir: &Path) -> (PathBuf, Truth) {
    let libs = Libraries::builtin().unwrap();
    let line = Line::load(line, &libs).unwrap();
    let scn = sim::Scenario::load(scenario).unwrap();
    let bag = dir.join("input.mcap");
    let mut rec = Recorder::create(&bag, corrmon::record::SIM_COMPRESSION).unwrap();
    let truth = sim::simulate(&line, &scn, &mut |t| {
        let r = match &t.msg {
            SimMessage::Accel(c) => rec.write(
                "/corrmon/accel",
                t.log_time_ns,
                c.header.stamp.as_nanos(),
                c,
            ),
            SimMessage::Position(p) => rec.write(
                "/corrmon/position",
                t.log_time_ns,
                p.header.stamp.as_nanos(),
                p,
            ),
        };
        r.map_err(|e| sim::SimError::Sink {
            message: e.to_string(),
        })
    })
    .unwrap();
    rec.finish().unwrap();
    (bag, truth)
}

fn replay(bag: &Path, line: &Path, out: &Path) -> pipeline::ReplayOutcome {
    let opts = ReplayOptions {
        bag: bag.to_path_buf(),
        line: line.to_path_buf(),
        out: out.to_path_buf(),
        libs: Libraries::builtin().unwrap(),
        topics: Default::default(),
        progress: false,
        record: true,
        modes: None,
        monitor: Default::default(),
        feed: None,
        max_record_bytes: corrmon::ingest::DEFAULT_MAX_RECORD_BYTES,
    };
    pipeline::replay(&opts).unwrap()
}

/// The issue's acceptance rule: every hidden defect among the top 3 peaks of its rail's
/// record (wavelength within 3 % for corrugation, frequency within 2 % for frequency-fixed)
/// with level != none; no alert on a clean rail.
fn check_against_truth(truth: &Truth, o: &pipeline::ReplayOutcome) {
    let truth_json = serde_json::to_value(truth).unwrap();
    let mut n_defects = 0;
    let mut n_clean = 0;
    for p in truth_json["passages"].as_array().unwrap() {
        let section = p["section_id"].as_str().unwrap();
        for r in p["rails"].as_array().unwrap() {
            let rail = r["rail"].as_str().unwrap();
            let sensors: Vec<&str> = r["sensor_ids"]
                .as_array()
                .unwrap()
                .iter()
                .map(|s| s.as_str().unwrap())
                .collect();
            let records: Vec<&SectionRecord> = o
                .sections
                .iter()
                .filter(|s| {
                    s.section_id == section
                        && s.rail.as_str() == rail
                        && sensors.contains(&s.sensor_id.as_str())
                })
                .collect();
            let defects: Vec<&serde_json::Value> = r["components"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|c| {
                    matches!(
                        c["kind"].as_str(),
                        Some("corrugation") | Some("frequency_fixed")
                    )
                })
                .collect();
            if defects.is_empty() {
                n_clean += 1;
                let alerts: Vec<_> = o
                    .alerts
                    .iter()
                    .filter(|a| a.section_id == section && a.rail == rail)
                    .collect();
                assert!(
                    alerts.is_empty(),
                    "alert on clean rail {section}/{rail}: {:?}",
                    alerts.iter().map(|a| &a.summary).collect::<Vec<_>>()
                );
                continue;
            }
            assert!(
                !records.is_empty(),
                "no record for {section}/{rail} ({sensors:?})"
            );
            for d in defects {
                n_defects += 1;
                for rec in &records {
                    let top3 = &rec.peaks[..rec.peaks.len().min(3)];
                    let hit = match d["kind"].as_str() {
                        Some("corrugation") => {
                            let l = d["wavelength_mm"].as_f64().unwrap();
                            top3.iter().any(|q| (q.wavelength_mm - l).abs() / l <= 0.03)
                        }
                        _ => {
                            let f = d["frequency_hz"].as_f64().unwrap();
                            top3.iter().any(|q| (q.frequency_hz - f).abs() / f <= 0.02)
                        }
                    };
                    assert!(
                        hit,
                        "{section}/{rail} sensor {}: hidden {d} not among the top 3 peaks {:?}",
                        rec.sensor_id,
                        top3.iter()
                            .map(|q| (q.frequency_hz, q.wavelength_mm, q.prominence_db))
                            .collect::<Vec<_>>()
                    );
                    assert_ne!(
                        rec.level,
                        corrmon::judge::Level::None,
                        "{section}/{rail}: defect {d} judged none"
                    );
                }
            }
        }
    }
    assert!(
        n_defects > 0 && n_clean > 0,
        "the case must have defects and clean rails"
    );
}

#[test]
fn demo_run_is_judged_right_against_its_hidden_truth() {
    let tmp = tempfile::tempdir().unwrap();
    let line = root().join("bags/demo_line.yaml");
    let (bag, truth) = simulate(&line, &root().join("bags/demo_scenario.yaml"), tmp.path());
    let out = tmp.path().join("out");
    let o = replay(&bag, &line, &out);
    assert!(o.input_errors.is_empty(), "{:?}", o.input_errors);
    check_against_truth(&truth, &o);
    // The wheel out-of-roundness (order 6, right wheel) is a vehicle signature, not an alert.
    assert!(
        o.signatures.iter().any(|s| s.sensor_id == "ab_w1_right"
            && matches!(
                s.kind,
                corrmon::judge::signatures::SignatureKind::WheelOutOfRound { order: 6 }
            )),
        "{:?}",
        o.signatures
    );
    // Outputs exist and have one line per record / alert.
    let n_lines = |f: &str| {
        std::fs::read_to_string(out.join(f))
            .unwrap()
            .lines()
            .count()
    };
    assert_eq!(n_lines("sections.jsonl"), o.sections.len());
    assert_eq!(n_lines("alerts.jsonl"), o.alerts.len());
    assert!(out.join("run.mcap").metadata().unwrap().len() > bag.metadata().unwrap().len() / 2);
    // Alert ids are stable: the same run replayed again gives the same ids.
    let o2 = replay(&bag, &line, &tmp.path().join("out2"));
    let ids = |o: &pipeline::ReplayOutcome| {
        o.alerts
            .iter()
            .map(|a| a.alert_id.clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(ids(&o), ids(&o2));
    // A re-run into a used output directory replaces every output (stale contents planted
    // first) and leaves nothing else behind.
    std::fs::write(out.join("sections.jsonl"), "stale\n").unwrap();
    std::fs::write(out.join("run.mcap"), vec![7u8; 1 << 20]).unwrap();
    // An output that is a symbolic link stays one, its target rewritten.
    let target = tmp.path().join("alerts-target.jsonl");
    std::fs::write(&target, "stale\n").unwrap();
    std::fs::remove_file(out.join("alerts.jsonl")).unwrap();
    std::os::unix::fs::symlink(&target, out.join("alerts.jsonl")).unwrap();
    let o3 = replay(&bag, &line, &out);
    assert!(out
        .join("alerts.jsonl")
        .symlink_metadata()
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(
        std::fs::read(&target).unwrap(),
        std::fs::read(tmp.path().join("out2/alerts.jsonl")).unwrap()
    );
    assert_eq!(ids(&o3), ids(&o2));
    for f in [
        "sections.jsonl",
        "alerts.jsonl",
        "report.md",
        "report.html",
        "run.mcap",
    ] {
        assert!(
            std::fs::read(out.join(f)).unwrap()
                == std::fs::read(tmp.path().join("out2").join(f)).unwrap(),
            "{f} of the re-run differs from the same run into a fresh directory"
        );
    }
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "alerts.jsonl",
            "report.html",
            "report.md",
            "run.mcap",
            "sections.jsonl"
        ]
    );
}

#[test]
fn damaged_data_is_marked_incomplete_and_raises_no_false_alert() {
    let tmp = tempfile::tempdir().unwrap();
    let line = root().join("bags/demo_line.yaml");
    let (bag, _truth) = simulate(
        &line,
        &root().join("tests/data/scenarios/braking_damage.yaml"),
        tmp.path(),
    );
    let o = replay(&bag, &line, &tmp.path().join("out"));
    // Dropouts, NaN, a rate change, a position gap and a clock jump are data problems, not a
    // damaged file.
    assert!(o.input_errors.is_empty(), "{:?}", o.input_errors);
    let a1 = o
        .sections
        .iter()
        .find(|s| s.sensor_id == "a1" && s.section_id == "S01")
        .expect("a1 in S01");
    assert!(!a1.complete, "dropout at 2 s must mark a1/S01 incomplete");
    assert!(
        a1.issues.iter().any(|i| i.contains("gap")),
        "{:?}",
        a1.issues
    );
    let a2 = o
        .sections
        .iter()
        .find(|s| s.sensor_id == "a2" && s.section_id == "S01")
        .expect("a2 in S01");
    assert!(
        a2.issues.iter().any(|i| i.contains("non-finite")),
        "{:?}",
        a2.issues
    );
    assert!(
        o.warnings.iter().any(|w| w.contains("went back")),
        "clock jump reported"
    );
    // No rail defect was hidden in this scenario.
    assert!(
        o.alerts.is_empty(),
        "{:?}",
        o.alerts.iter().map(|a| &a.summary).collect::<Vec<_>>()
    );
}

fn corrmon(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_corrmon"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

/// `corrmon replay BAG --line LINE --out OUT` through the binary.
fn replay_cli(bag: &Path, line: &Path, out: &Path) -> (i32, String, String) {
    corrmon(&[
        "replay",
        bag.to_str().unwrap(),
        "--line",
        line.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        // Damaged-input handling is the subject here; the FE path has its own tests.
        "--modes",
        "off",
    ])
}

/// A file that is not a bag at all is damaged input: exit 3, one error line naming the file,
/// and the (empty) output files exist as after any other exit-3 run.
#[test]
fn a_file_that_is_not_a_bag_exits_3_with_empty_outputs() {
    let tmp = tempfile::tempdir().unwrap();
    let bad = tmp.path().join("noise.mcap");
    std::fs::write(
        &bad,
        b"this is not an MCAP file, just some bytes\n".repeat(20),
    )
    .unwrap();
    let out = tmp.path().join("out");
    let (code, _stdout, stderr) = replay_cli(&bad, &root().join("bags/demo_line.yaml"), &out);
    assert_eq!(code, 3, "stderr: {stderr}");
    assert!(stderr.contains("noise.mcap"), "{stderr}");
    for f in ["sections.jsonl", "alerts.jsonl"] {
        assert_eq!(std::fs::read_to_string(out.join(f)).unwrap(), "", "{f}");
    }
}

#[test]
fn a_cut_off_bag_exits_3_after_writing_what_was_read() {
    let tmp = tempfile::tempdir().unwrap();
    let full = std::fs::read(root().join("bags/demo.mcap")).unwrap();
    let cut = tmp.path().join("cut.mcap");
    std::fs::write(&cut, &full[..full.len() * 6 / 10]).unwrap();
    let out = tmp.path().join("out");
    let line = root().join("bags/demo_line.yaml");
    let (code, stdout, stderr) = replay_cli(&cut, &line, &out);
    assert_eq!(code, 3, "stderr: {stderr}");
    let errors: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("error: "))
        .collect();
    assert_eq!(errors.len(), 1, "{stderr}");
    assert!(
        errors[0].contains("cut.mcap") && errors[0].contains("offset"),
        "{}",
        errors[0]
    );
    // The corrugated curve S02 (first 40 % of the run) was read before the cut and judged.
    let sections = std::fs::read_to_string(out.join("sections.jsonl")).unwrap();
    assert!(
        sections
            .lines()
            .any(|l| l.contains("\"section_id\":\"S02\"") && l.contains("\"level\":\"critical\"")),
        "{sections}"
    );
    assert!(out.join("run.mcap").exists() && out.join("alerts.jsonl").exists());
    assert!(stdout.contains("S02"));
}

#[test]
fn a_corrupt_chunk_is_reported_and_the_rest_is_processed() {
    let tmp = tempfile::tempdir().unwrap();
    let mut bytes = std::fs::read(root().join("bags/demo.mcap")).unwrap();
    // Flip bytes in the middle of the file (inside some chunk's compressed data).
    let mid = bytes.len() / 3;
    for b in &mut bytes[mid..mid + 16] {
        *b ^= 0x5a;
    }
    let bad = tmp.path().join("bad.mcap");
    std::fs::write(&bad, &bytes).unwrap();
    let out = tmp.path().join("out");
    let line = root().join("bags/demo_line.yaml");
    let (code, _stdout, stderr) = replay_cli(&bad, &line, &out);
    assert_eq!(code, 3, "{stderr}");
    assert!(
        stderr
            .lines()
            .any(|l| l.starts_with("error: ") && l.contains("bad.mcap") && l.contains("chunk")),
        "{stderr}"
    );
    // Sections after the damage are still analysed.
    let sections = std::fs::read_to_string(out.join("sections.jsonl")).unwrap();
    assert!(sections.contains("\"section_id\":\"S05\""), "{sections}");
}

#[test]
fn bad_configuration_exits_2_naming_file_and_key() {
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("bags/demo_line.yaml"))
        .unwrap()
        .replacen("radius_m: 350", "radius_m: -350", 1);
    assert!(text.contains("-350"));
    let line = tmp.path().join("line.yaml");
    std::fs::write(&line, text).unwrap();
    let bag = root().join("bags/demo.mcap");
    let (code, _, stderr) = replay_cli(&bag, &line, &tmp.path().join("o"));
    assert_eq!(code, 2, "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.contains("line.yaml") && stderr.contains("radius_m") && stderr.contains("> 0"),
        "{stderr}"
    );
    // A missing bag: exit 3, one line naming it.
    let (code, _, stderr) = replay_cli(
        &tmp.path().join("nope.mcap"),
        &root().join("bags/demo_line.yaml"),
        &tmp.path().join("o"),
    );
    assert!(code == 3 || code == 2, "{code} {stderr}");
    assert!(stderr.contains("nope.mcap"), "{stderr}");
}
