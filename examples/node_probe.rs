//! A DDS probe for the node's load benchmark (`benches/node_load.sh`): subscribes to the
//! position, alerts and diagnostics topics and measures the alert latency — from the moment the
//! train has left a section (the first position fix with the leading wheelset past the
//! section's end by the vehicle's length, i.e. the last wheelset out) to the moment the
//! section's first alert arrives — on this machine's wall clock (one clock for both ends); an
//! alert decided from an earlier wheelset's passages may come before that (negative latency).
//!
//! Run inside `tests/netns.sh`. Stops at SIGINT / SIGTERM, or after `--seconds`, and prints one
//! JSON object: latencies (ms) per alert, their p50 / p99, and the last diagnostics values.
//!
//!     node_probe --line LINE.yaml [--seconds S]

use corrmon::config::{Libraries, Line};
use corrmon::msg::{CorrugationAlert, DiagnosticArray, TrackPosition};
use corrmon::node::{dds, now_ns};
use futures::StreamExt;
use std::collections::{BTreeMap, HashMap};

fn arg(name: &str) -> Option<String> {
    let a: Vec<String> = std::env::args().collect();
    a.iter()
        .position(|x| x == name)
        .and_then(|i| a.get(i + 1).cloned())
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() as f64 - 1.0) * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

#[tokio::main(flavor = "multi_thread", worker_threads = 2)]
async fn main() -> anyhow::Result<()> {
    let line_path = arg("--line").ok_or_else(|| anyhow::anyhow!("--line LINE.yaml"))?;
    let seconds: Option<f64> = arg("--seconds").and_then(|s| s.parse().ok());
    let libs = Libraries::builtin()?;
    let line = Line::load(std::path::Path::new(&line_path), &libs)?;
    let length = line
        .vehicle
        .wheelset_offsets_m
        .iter()
        .cloned()
        .fold(0.0, f64::max);
    let ctx = dds::context(None)?;
    let mut node = dds::node(&ctx, "/", "corrmon_probe", &[])?;
    let spin = tokio::spawn(node.spinner()?.spin());
    let pos = dds::subscription::<TrackPosition>(
        &mut node,
        "/corrmon/position",
        &dds::input_qos(true, 1000),
    )?;
    let alerts =
        dds::subscription::<CorrugationAlert>(&mut node, "/corrmon/alerts", &dds::alerts_qos(100))?;
    let diags =
        dds::subscription::<DiagnosticArray>(&mut node, "/diagnostics", &dds::status_qos())?;
    let mut exited: HashMap<String, u64> = HashMap::new();
    // The leading wheelset out of the section (its passages can be judged from then on).
    let mut lead_out: HashMap<String, u64> = HashMap::new();
    // The first alert of each (section, rail): its section and arrival time.
    let mut first: BTreeMap<String, (String, u64)> = BTreeMap::new();
    let mut last_diag: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    let mut ps = std::pin::pin!(pos.async_stream());
    let mut al = std::pin::pin!(alerts.async_stream());
    let mut di = std::pin::pin!(diags.async_stream());
    let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())?;
    let deadline = tokio::time::sleep(std::time::Duration::from_secs_f64(seconds.unwrap_or(1e9)));
    let mut deadline = std::pin::pin!(deadline);
    loop {
        tokio::select! {
            Some(Ok((p, _))) = ps.next() => {
                let now = now_ns();
                for s in &line.sections {
                    let end = s.end_m.max(s.start_m);
                    if p.chainage_m >= end && !lead_out.contains_key(&s.id) {
                        lead_out.insert(s.id.clone(), now);
                    }
                    if p.chainage_m >= end + length && !exited.contains_key(&s.id) {
                        exited.insert(s.id.clone(), now);
                    }
                }
            }
            Some(Ok((a, _))) = al.next() => {
                let now = now_ns();
                let key = format!("{}:{}", a.section_id, a.rail);
                if a.level > 0 {
                    first.entry(key).or_insert((a.section_id.clone(), now));
                }
            }
            Some(Ok((d, _))) = di.next() => {
                for s in d.status {
                    last_diag.insert(s.name.clone(), s.values.into_iter().map(|kv| (kv.key, kv.value)).collect());
                }
            }
            _ = tokio::signal::ctrl_c() => break,
            _ = term.recv() => break,
            _ = &mut deadline => break,
        }
    }
    // Negative: the alert came before the last wheelset was out (from an earlier wheelset).
    let latencies: Vec<(String, f64)> = first
        .iter()
        .filter_map(|(k, (sec, t))| {
            exited
                .get(sec)
                .map(|e| (k.clone(), (*t as f64 - *e as f64) * 1e-6))
        })
        .collect();
    let mut lead_ms: Vec<f64> = first
        .values()
        .filter_map(|(sec, t)| lead_out.get(sec).map(|e| (*t as f64 - *e as f64) * 1e-6))
        .collect();
    lead_ms.sort_by(|a, b| a.total_cmp(b));
    let mut ms: Vec<f64> = latencies.iter().map(|l| l.1).collect();
    ms.sort_by(|a, b| a.total_cmp(b));
    let out = serde_json::json!({
        "alerts_timed": ms.len(),
        "latency_ms": latencies,
        "latency_p50_ms": percentile(&ms, 0.5),
        "latency_p99_ms": percentile(&ms, 0.99),
        "latency_max_ms": ms.last(),
        "after_lead_p50_ms": percentile(&lead_ms, 0.5),
        "after_lead_p99_ms": percentile(&lead_ms, 0.99),
        "diagnostics": last_diag,
    });
    println!("{out}");
    node.stop_spinner();
    let _ = spin.await;
    drop(node);
    drop(ctx);
    Ok(())
}
