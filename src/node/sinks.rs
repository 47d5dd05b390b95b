//! The node's output files: `sections.jsonl` and `alerts.jsonl` in the output directory,
//! appended and flushed per record as the monitor decides (a revision or a withdrawal is one
//! more line), and rewritten at shutdown to the final state, as `replay` writes them (one line
//! per record in its final judgement; the alerts standing).
//!
//! Role: sink (file I/O). A crash leaves the appended log, whose last line per `alert_id` (or
//! per section record) is the state at that moment.

use super::{out_err, NodeError};
use crate::monitor::{alert_json, SectionRecord};
use crate::msg::CorrugationAlert;
use serde::Serialize;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

pub(super) struct Sinks {
    sections_path: PathBuf,
    alerts_path: PathBuf,
    sections: File,
    alerts: File,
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
    /// Starts both files empty (a new run).
    pub(super) fn create(dir: &Path) -> Result<Sinks, NodeError> {
        let sections_path = dir.join("sections.jsonl");
        let alerts_path = dir.join("alerts.jsonl");
        let open = |p: &Path| File::create(p).map_err(|e| out_err(p, e));
        Ok(Sinks {
            sections: open(&sections_path)?,
            alerts: open(&alerts_path)?,
            sections_path,
            alerts_path,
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
        rewrite(&self.sections_path, records)?;
        let alerts: Vec<serde_json::Value> = alerts.iter().map(alert_json).collect();
        rewrite(&self.alerts_path, &alerts)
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
