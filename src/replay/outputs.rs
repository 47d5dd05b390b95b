//! The replay's output files and text: `sections.jsonl`, `alerts.jsonl`, `modes.json`,
//! `report.md`, `report.html` (rendered by [`crate::report`]), the summary table on stdout, the progress bar.
//!
//! Role: sink (file I/O). Writing into a used output directory replaces the files; a file that
//! is a symbolic or hard link is overwritten in place, so its target gets the new output.

use super::{out_err, ReplayError, ReplayOptions, ReplayOutcome};
use crate::config::Line;
use crate::monitor::alert_json;
use serde::Serialize;
use std::io::Write;
use std::path::Path;

/// The progress bar on stderr (hidden when `show` is false or stderr is not a terminal).
pub fn progress_bar(show: bool, bytes_total: u64) -> indicatif::ProgressBar {
    if !show {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::new(bytes_total);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} replay [{bar:40}] {bytes}/{total_bytes} {bytes_per_sec} eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    b
}

/// Writes every output file of a finished replay.
pub fn write_all(
    opts: &ReplayOptions,
    line: &Line,
    line_modes: Option<&crate::modes::LineModes>,
    outcome: &ReplayOutcome,
) -> Result<(), ReplayError> {
    write_jsonl(&opts.out.join("sections.jsonl"), &outcome.sections)?;
    if let Some(lm) = line_modes {
        let mp = opts.out.join("modes.json");
        let text = serde_json::to_string_pretty(&crate::modes::to_json(lm))
            .map_err(|e| out_err(&mp, e))?;
        std::fs::write(&mp, text).map_err(|e| out_err(&mp, e))?;
    }
    let alerts: Vec<serde_json::Value> = outcome.alerts.iter().map(alert_json).collect();
    write_jsonl(&opts.out.join("alerts.jsonl"), &alerts)?;
    let rp = opts.out.join("report.md");
    std::fs::write(&rp, report_text(line, opts, outcome)).map_err(|e| out_err(&rp, e))?;
    let hp = opts.out.join("report.html");
    let tables = line_modes.map(|lm| lm.judge_tables()).unwrap_or_default();
    let run = crate::report::RunInfo {
        front_end: "corrmon replay".into(),
        source: opts.bag.display().to_string(),
        line_file: opts.line.display().to_string(),
        messages_read: outcome.messages_read,
        receive_span_ns: outcome.receive_span_ns,
        input_errors: outcome.input_errors.clone(),
        warnings: outcome.warnings.clone(),
        modes_on: line_modes.is_some(),
    };
    let page = crate::report::render_html(&crate::report::ReportInput {
        line,
        records: &outcome.sections,
        alerts: &outcome.alerts,
        withdrawals: &outcome.withdrawals,
        signatures: &outcome.signatures,
        mode_tables: &tables,
        spectra: &outcome.spectra,
        run: &run,
    });
    std::fs::write(&hp, page).map_err(|e| out_err(&hp, e))
}

fn write_jsonl<T: Serialize>(path: &Path, rows: &[T]) -> Result<(), ReplayError> {
    let f = std::fs::File::create(path).map_err(|e| out_err(path, e))?;
    let mut w = std::io::BufWriter::new(f);
    for r in rows {
        serde_json::to_writer(&mut w, r).map_err(|e| out_err(path, e))?;
        w.write_all(b"\n").map_err(|e| out_err(path, e))?;
    }
    w.flush().map_err(|e| out_err(path, e))
}

/// The contract's spelling of a unit enum (its serde name: `wavelength_fixed`).
fn contract_name<T: Serialize>(v: &T) -> String {
    match serde_json::to_value(v) {
        Ok(serde_json::Value::String(s)) => s,
        _ => String::new(),
    }
}

/// Left-aligned columns as wide as their widest cell (the last one unpadded).
fn table(rows: &[Vec<String>], right: &[usize]) -> String {
    let n = rows.iter().map(|r| r.len()).max().unwrap_or(0);
    let width: Vec<usize> = (0..n)
        .map(|c| {
            rows.iter()
                .filter_map(|r| r.get(c))
                .map(|s| s.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = String::new();
    for r in rows {
        let mut line = String::new();
        for (c, cell) in r.iter().enumerate() {
            if c > 0 {
                line.push(' ');
            }
            let pad = width[c].saturating_sub(cell.chars().count());
            if c + 1 == r.len() && !right.contains(&c) {
                line.push_str(cell);
            } else if right.contains(&c) {
                line.push_str(&" ".repeat(pad));
                line.push_str(cell);
            } else {
                line.push_str(cell);
                line.push_str(&" ".repeat(pad));
            }
        }
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

/// The summary table (also the body of `report.md`): one row per section record, then the
/// vehicle signatures, the alerts and the withdrawals. Kinds in the contract's spellings.
pub fn summary_table(o: &ReplayOutcome) -> String {
    let mut rows = vec![[
        "section", "passage", "rail", "sensor", "km/h", "level", "f Hz", "λ mm", "dB", "kind",
        "note",
    ]
    .map(String::from)
    .to_vec()];
    let num = |v: Option<f64>| v.map(|v| format!("{v:.1}")).unwrap_or_else(|| "-".into());
    for r in &o.sections {
        let top = r.dominant.as_ref();
        let note = if let Some(e) = &r.error {
            format!("not analysed: {e}")
        } else if !r.complete {
            "incomplete".to_string()
        } else {
            String::new()
        };
        rows.push(vec![
            r.section_id.clone(),
            r.passage.to_string(),
            r.rail.as_str().to_string(),
            r.sensor_id.clone(),
            format!("{:.1}", r.speed_mps * 3.6),
            r.level.as_str().to_string(),
            num(top.map(|p| p.frequency_hz)),
            num(top.map(|p| p.wavelength_mm)),
            num(top.map(|p| p.prominence_db)),
            top.map(|p| contract_name(&p.kind)).unwrap_or_default(),
            note,
        ]);
    }
    let mut s = table(&rows, &[1, 4, 6, 7, 8]);
    if !o.signatures.is_empty() {
        s.push_str("\nvehicle signatures (not rail defects):\n");
        let rows: Vec<Vec<String>> = o
            .signatures
            .iter()
            .map(|g| {
                vec![
                    format!("  {}", g.sensor_id),
                    format!("{:.1} mm", g.wavelength_mm),
                    g.kind.to_string(),
                    format!(
                        "seen in {}/{} sections",
                        g.sections_seen, g.sections_analysed
                    ),
                ]
            })
            .collect();
        s.push_str(&table(&rows, &[1]));
    }
    s.push_str(&format!("\n{} alert(s)\n", o.alerts.len()));
    for a in &o.alerts {
        s.push_str(&format!("  {}\n", a.summary));
    }
    if !o.withdrawals.is_empty() {
        s.push_str(&format!("\n{} alert(s) withdrawn\n", o.withdrawals.len()));
        for a in &o.withdrawals {
            s.push_str(&format!("  {}\n", a.summary));
        }
    }
    s
}

fn report_text(line: &Line, opts: &ReplayOptions, o: &ReplayOutcome) -> String {
    let errors = if o.input_errors.is_empty() {
        String::new()
    } else {
        let list: String = o.input_errors.iter().map(|e| format!("- {e}\n")).collect();
        format!("\n## Input errors\n\n{list}")
    };
    format!(
        "# corrmon replay report\n\n- bag: `{}`\n- line: `{}` ({}, {} sections, vehicle `{}`)\n- messages read: {}\n- input errors: {}\n- warnings: {}\n- alerts withdrawn during the run: {}\n\n```\n{}```\n{errors}",
        opts.bag.display(),
        opts.line.display(),
        line.line_id,
        line.sections.len(),
        line.vehicle_key,
        o.messages_read,
        o.input_errors.len(),
        o.warnings.len(),
        o.withdrawals.len(),
        summary_table(o),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Columns line up whatever the width of their cells (a long sensor id widens its
    /// column for every row), numbers right-aligned.
    #[test]
    fn table_columns_line_up() {
        let rows = vec![
            vec!["a".to_string(), "1.0".into(), "X".into()],
            vec![
                "a-very-long-sensor-id".to_string(),
                "123.5".into(),
                "Y".into(),
            ],
        ];
        let t = table(&rows, &[1]);
        let lines: Vec<&str> = t.lines().collect();
        let col = |l: &str, s: &str| l.find(s).unwrap();
        assert_eq!(col(lines[0], "X"), col(lines[1], "Y"));
        // Right-aligned: the numbers end in the same column.
        assert_eq!(col(lines[0], "1.0") + 3, col(lines[1], "123.5") + 5);
    }
}
