//! `corrmon simulate`: a scenario of the simulator ([`crate::sim`]) recorded as an input bag.
//!
//! Role: driver (file I/O): loads the line and the scenario, runs the simulation and writes the
//! messages with the recorder (ROS 2 MCAP, zstd chunks as rosbag2 records) plus
//! `BAG.truth.json`, the hidden truth the tests check the replay against.

use crate::config::{Libraries, Line};
use crate::ingest::Topics;
use crate::record::Recorder;
use std::path::{Path, PathBuf};

/// `corrmon simulate`: runs a scenario and records it as an input bag (ROS 2 MCAP) plus
/// `BAG.truth.json`. Errors: (exit code, one line).
pub fn simulate_to_bag(
    line_path: &Path,
    scenario_path: &Path,
    out: &Path,
    config_dir: Option<&Path>,
) -> Result<String, (u8, String)> {
    use crate::sim::{self, SimError, SimMessage};
    let libs = match config_dir {
        Some(d) => Libraries::load_dir(d),
        None => Libraries::builtin(),
    }
    .map_err(|e| (2, e.to_string()))?;
    let line = Line::load(line_path, &libs).map_err(|e| (2, e.to_string()))?;
    let file = scenario_path.display().to_string();
    let text = std::fs::read_to_string(scenario_path)
        .map_err(|e| (2, format!("{file}: cannot read: {e}")))?;
    let scenario = sim::Scenario::parse(&file, &text).map_err(|e| (2, e.to_string()))?;
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| {
            (
                2,
                format!("{}: cannot create directory: {e}", dir.display()),
            )
        })?;
    }
    let mut rec = Recorder::create(out, crate::record::SIM_COMPRESSION)
        .map_err(|e| (2, format!("{}: {e}", out.display())))?;
    let topics = Topics::default();
    let mut n = 0u64;
    let truth = sim::simulate(&line, &scenario, &mut |t| {
        n += 1;
        let r = match &t.msg {
            SimMessage::Accel(c) => {
                rec.write(&topics.accel, t.log_time_ns, c.header.stamp.as_nanos(), c)
            }
            SimMessage::Position(p) => rec.write(
                &topics.position,
                t.log_time_ns,
                p.header.stamp.as_nanos(),
                p,
            ),
        };
        r.map_err(|e| SimError::Sink {
            message: e.to_string(),
        })
    })
    .map_err(|e| match e {
        SimError::Scenario { .. } => (2, e.to_string()),
        SimError::Sink { .. } => (2, format!("{}: {e}", out.display())),
    })?;
    rec.finish()
        .map_err(|e| (2, format!("{}: {e}", out.display())))?;
    let truth_path = PathBuf::from(format!("{}.truth.json", out.display()));
    let json = serde_json::to_string_pretty(&truth).map_err(|e| (2, e.to_string()))?;
    std::fs::write(&truth_path, json).map_err(|e| (2, format!("{}: {e}", truth_path.display())))?;
    let size = std::fs::metadata(out).map(|m| m.len()).unwrap_or(0);
    Ok(format!(
        "wrote {} ({n} messages, {:.1} MB) and {}",
        out.display(),
        size as f64 / 1e6,
        truth_path.display()
    ))
}
