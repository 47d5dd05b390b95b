//! The node's output files: `sections.jsonl` and `alerts.jsonl` in the output directory,
//! appended and flushed per record as the monitor decides (a revision or a withdrawal is one
//! more line), and rewritten at shutdown to the final state, as `replay` writes them (one line
//! per record in its final judgement; the alerts standing).
//!
//! Role: sink (file I/O). A crash leaves the appended log, whose last line per `alert_id` (or
//! per section record) is the state at that moment.
//!
//! At shutdown `report.html` is written from the same final state ([`ReportState`], the
//! page rendered by [`crate::report`], as `replay` writes it).
//!
//! A node restarted during a run (see [`RunState`]) resumes the run: the files are appended
//! to, and the final rewrite keeps the earlier process's lines — its section records as they
//! are, its alerts (last line per `alert_id`) unless withdrawn or decided again now.

use super::{out_err, NodeError};
use crate::monitor::{alert_json, SectionRecord};
use crate::msg::CorrugationAlert;
use serde::Serialize;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

/// What the node's `report.html` needs besides the monitor's final state, gathered as the
/// run goes (the spectra reduced on arrival).
pub(super) struct ReportState {
    pub line: crate::config::Line,
    pub mode_tables: Vec<Option<crate::judge::ModeTable>>,
    pub spectra: crate::report::SpectrumStore,
    pub run: crate::report::RunInfo,
}

/// Lines of input errors and warnings kept for the report (the log has them all).
const REPORT_LINES: usize = 1000;

impl ReportState {
    /// An input taken at receive time `t` (ns).
    pub fn on_input(&mut self, t: u64) {
        self.run.messages_read += 1;
        self.run.receive_span_ns = Some(match self.run.receive_span_ns {
            Some((a, b)) => (a.min(t), b.max(t)),
            None => (t, t),
        });
    }

    pub fn on_input_error(&mut self, line: String) {
        if self.run.input_errors.len() < REPORT_LINES {
            self.run.input_errors.push(line);
        }
    }

    pub fn on_warning(&mut self, line: &str) {
        if self.run.warnings.len() < REPORT_LINES {
            self.run.warnings.push(line.to_string());
        }
    }

    /// Writes `dir/report.html` from the final state.
    pub fn write(
        &self,
        dir: &Path,
        monitor: &crate::monitor::Monitor,
        records: &[SectionRecord],
        alerts: &[CorrugationAlert],
    ) -> Result<(), NodeError> {
        let path = dir.join("report.html");
        let page = crate::report::render_html(&crate::report::ReportInput {
            line: &self.line,
            records,
            alerts,
            withdrawals: monitor.withdrawals(),
            signatures: &monitor.signatures(),
            mode_tables: &self.mode_tables,
            spectra: &self.spectra,
            run: &self.run,
        });
        std::fs::write(&path, page).map_err(|e| out_err(&path, e))
    }
}

pub(super) struct Sinks {
    sections_path: PathBuf,
    alerts_path: PathBuf,
    sections: File,
    alerts: File,
    /// The lines of the run's earlier process (a resumed run).
    prior_sections: Vec<serde_json::Value>,
    prior_alerts: Vec<serde_json::Value>,
}

/// What a restarted node needs to resume a run: `OUT/run_state.json`, written every
/// diagnostics period.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunState {
    pub line_id: String,
    /// The run's reference time (names it in every `alert_id`).
    pub run_reference_ns: u64,
    /// The receive time of the last input taken.
    pub last_receive_ns: u64,
}

impl RunState {
    pub const FILE: &'static str = "run_state.json";

    /// The state left in `dir`, if any is readable.
    pub fn load(dir: &Path) -> Option<RunState> {
        let text = std::fs::read_to_string(dir.join(Self::FILE)).ok()?;
        serde_json::from_str(&text).ok()
    }

    /// Writes the state into `dir` (a temporary file, then a rename).
    pub fn save(&self, dir: &Path) -> Result<(), NodeError> {
        let path = dir.join(Self::FILE);
        let tmp = dir.join(".run_state.json.tmp");
        let text = serde_json::to_vec(self).map_err(|e| out_err(&path, e))?;
        std::fs::write(&tmp, text).map_err(|e| out_err(&tmp, e))?;
        std::fs::rename(&tmp, &path).map_err(|e| out_err(&path, e))
    }
}

/// The JSON lines of `path` (none if it is missing; unreadable lines skipped: a crash may cut
/// the last one).
fn read_lines(path: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(path)
        .unwrap_or_default()
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect()
}

fn line<T: Serialize>(f: &mut File, path: &Path, v: &T) -> Result<(), NodeError> {
    let mut text = serde_json::to_vec(v).map_err(|e| out_err(path, e))?;
    text.push(b'\n');
    // One write per line: a reader never sees half a record unless the disk fills.
    f.write_all(&text).map_err(|e| out_err(path, e))?;
    f.flush().map_err(|e| out_err(path, e))
}

/// Writes `rows` as JSON lines into `path` through a temporary file and a rename.
fn rewrite<T: Serialize>(path: &Path, rows: &[T]) -> Result<(), NodeError> {
    let tmp = path.with_extension("jsonl.tmp");
    let mut w = std::io::BufWriter::new(File::create(&tmp).map_err(|e| out_err(&tmp, e))?);
    for r in rows {
        serde_json::to_writer(&mut w, r).map_err(|e| out_err(&tmp, e))?;
        w.write_all(b"\n").map_err(|e| out_err(&tmp, e))?;
    }
    w.flush().map_err(|e| out_err(&tmp, e))?;
    drop(w);
    std::fs::rename(&tmp, path).map_err(|e| out_err(path, e))
}

impl Sinks {
    /// Starts both files empty (a new run), or, resuming a run, appends to them.
    pub(super) fn create(dir: &Path, resume: bool) -> Result<Sinks, NodeError> {
        let sections_path = dir.join("sections.jsonl");
        let alerts_path = dir.join("alerts.jsonl");
        let (prior_sections, prior_alerts) = if resume {
            (read_lines(&sections_path), read_lines(&alerts_path))
        } else {
            (Vec::new(), Vec::new())
        };
        let open = |p: &Path| {
            std::fs::OpenOptions::new()
                .create(true)
                .write(true)
                .append(resume)
                .truncate(!resume)
                .open(p)
                .map_err(|e| out_err(p, e))
        };
        Ok(Sinks {
            sections: open(&sections_path)?,
            alerts: open(&alerts_path)?,
            sections_path,
            alerts_path,
            prior_sections,
            prior_alerts,
        })
    }

    pub(super) fn section(&mut self, r: &SectionRecord) -> Result<(), NodeError> {
        line(&mut self.sections, &self.sections_path, r)
    }

    pub(super) fn alert(&mut self, a: &CorrugationAlert) -> Result<(), NodeError> {
        line(&mut self.alerts, &self.alerts_path, &alert_json(a))
    }

    /// Rewrites both files to the final state.
    pub(super) fn finish(
        self,
        records: &[SectionRecord],
        alerts: &[CorrugationAlert],
    ) -> Result<(), NodeError> {
        let mut sections = self.prior_sections;
        for r in records {
            sections.push(serde_json::to_value(r).map_err(|e| out_err(&self.sections_path, e))?);
        }
        rewrite(&self.sections_path, &sections)?;
        let now: Vec<serde_json::Value> = alerts.iter().map(alert_json).collect();
        let id = |v: &serde_json::Value| {
            v.get("alert_id")
                .and_then(|x| x.as_str())
                .map(str::to_string)
        };
        // The earlier process's alerts: the last line per id, unless withdrawn or decided now.
        let mut last: Vec<(String, serde_json::Value)> = Vec::new();
        for v in self.prior_alerts {
            if let Some(k) = id(&v) {
                last.retain(|(x, _)| *x != k);
                last.push((k, v));
            }
        }
        let mut merged: Vec<serde_json::Value> = last
            .into_iter()
            .filter(|(k, v)| {
                v.get("level").and_then(|l| l.as_u64()) != Some(0)
                    && !now.iter().any(|n| id(n).as_deref() == Some(k))
            })
            .map(|(_, v)| v)
            .collect();
        merged.extend(now);
        rewrite(&self.alerts_path, &merged)
    }
}

/// `2026_12_22-03_15_00` (UTC), rosbag2's spelling of a recording's start.
pub(super) fn utc_stamp(t: std::time::SystemTime) -> String {
    let secs = t
        .duration_since(std::time::SystemTime::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}_{m:02}_{d:02}-{:02}_{:02}_{:02}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn alert(id: &str, level: u8) -> CorrugationAlert {
        CorrugationAlert {
            alert_id: id.into(),
            level,
            ..Default::default()
        }
    }

    #[test]
    fn a_resumed_run_keeps_the_earlier_alerts_unless_withdrawn_or_decided_again() {
        let dir = tempfile::tempdir().unwrap();
        let mut first = Sinks::create(dir.path(), false).unwrap();
        for (id, level) in [("a", 2), ("b", 1), ("c", 3), ("b", 0)] {
            first.alert(&alert(id, level)).unwrap();
        }
        drop(first); // a crash: no final rewrite
        let second = Sinks::create(dir.path(), true).unwrap();
        second.finish(&[], &[alert("c", 1), alert("d", 2)]).unwrap();
        let ids: Vec<(String, u64)> = read_lines(&dir.path().join("alerts.jsonl"))
            .iter()
            .map(|v| {
                (
                    v["alert_id"].as_str().unwrap().to_string(),
                    v["level"].as_u64().unwrap(),
                )
            })
            .collect();
        assert_eq!(
            ids,
            [("a".into(), 2), ("c".into(), 1), ("d".into(), 2)],
            "a kept, b withdrawn, c decided again now"
        );
        // A new run starts empty.
        let third = Sinks::create(dir.path(), false).unwrap();
        third.finish(&[], &[]).unwrap();
        assert!(read_lines(&dir.path().join("alerts.jsonl")).is_empty());
    }

    #[test]
    fn utc_stamps_of_known_instants() {
        let at = |s: u64| utc_stamp(std::time::UNIX_EPOCH + std::time::Duration::from_secs(s));
        assert_eq!(at(0), "1970_01_01-00_00_00");
        // `date -u -d @1797908103`: Tue Dec 22 02:55:03 UTC 2026
        assert_eq!(at(1_797_908_103), "2026_12_22-02_55_03");
        // 2000-02-29 12:00:00 UTC, a leap day
        assert_eq!(at(951_825_600), "2000_02_29-12_00_00");
    }
}
