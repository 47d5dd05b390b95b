//! Prints what the live node publishes as JSON lines on stdout, one per message:
//! `{"topic": "/diagnostics", "receive_ns": N, "msg": {...}}` for `/diagnostics`
//! (diagnostic_msgs/DiagnosticArray) and `/corrmon/alerts` (CorrugationAlert), until SIGINT or
//! SIGTERM. A test tool of tests/python/test_node_faults.py, over corrmon's DDS helpers.
//!
//!   node_listener [--diagnostics TOPIC] [--alerts TOPIC]

use corrmon::msg::{CorrugationAlert, DiagnosticArray};
use corrmon::node::dds;
use futures::StreamExt;
use std::io::Write;

fn line(topic: &str, msg: &impl serde::Serialize) {
    let v = serde_json::json!({
        "topic": topic,
        "receive_ns": corrmon::node::now_ns(),
        "msg": msg,
    });
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{v}");
    let _ = out.flush();
}

async fn run(diag_topic: String, alerts_topic: String) -> Result<(), String> {
    let ctx = dds::context(None).map_err(|e| e.to_string())?;
    let mut node = dds::node(&ctx, "/", "node_listener", &[]).map_err(|e| e.to_string())?;
    let spin = tokio::spawn(node.spinner().map_err(|e| e.to_string())?.spin());
    let diag = dds::subscription::<DiagnosticArray>(&mut node, &diag_topic, &dds::status_qos())
        .map_err(|e| e.to_string())?;
    let alerts =
        dds::subscription::<CorrugationAlert>(&mut node, &alerts_topic, &dds::alerts_qos(100))
            .map_err(|e| e.to_string())?;
    let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        .map_err(|e| e.to_string())?;
    {
        let mut ds = std::pin::pin!(diag.async_stream());
        let mut al = std::pin::pin!(alerts.async_stream());
        loop {
            tokio::select! {
                d = ds.next() => match d {
                    Some(Ok((m, _))) => line(&diag_topic, &m),
                    Some(Err(e)) => eprintln!("node_listener: {diag_topic}: {e}"),
                    None => break,
                },
                a = al.next() => match a {
                    Some(Ok((m, _))) => line(&alerts_topic, &m),
                    Some(Err(e)) => eprintln!("node_listener: {alerts_topic}: {e}"),
                    None => break,
                },
                _ = tokio::signal::ctrl_c() => break,
                _ = term.recv() => break,
            }
        }
    }
    node.stop_spinner();
    let _ = spin.await;
    drop(diag);
    drop(alerts);
    drop(node);
    drop(ctx);
    Ok(())
}

fn main() {
    env_logger::Builder::from_env(
        env_logger::Env::default().default_filter_or("warn,rustdds::network::udp_sender=error"),
    )
    .init();
    let mut diag = "/diagnostics".to_string();
    let mut alerts = "/corrmon/alerts".to_string();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match (a.as_str(), args.next()) {
            ("--diagnostics", Some(t)) => diag = t,
            ("--alerts", Some(t)) => alerts = t,
            _ => {
                eprintln!("usage: node_listener [--diagnostics TOPIC] [--alerts TOPIC]");
                std::process::exit(2);
            }
        }
    }
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("tokio runtime");
    if let Err(e) = rt.block_on(run(diag, alerts)) {
        eprintln!("node_listener: {e}");
        std::process::exit(1);
    }
}
