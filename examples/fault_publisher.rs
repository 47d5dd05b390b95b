//! A bag onto DDS with injected faults: the fault tests of the live node
//! (tests/python/test_node_faults.py). Like `corrmon play`, over corrmon's own DDS helpers
//! (`corrmon::node::dds`), with faults chosen by flags; times are bag seconds since the bag's
//! first message (log time), played at `--rate`.
//!
//!   fault_publisher BAG [--rate R] [--wait-for-subscribers N]
//!       [--drop-sensor ID --drop-from S [--drop-until S]]   a sensor stops (and resumes)
//!       [--stall-from S --stall-until S]                  no position fixes in [from, until)
//!       [--start-at S] [--stop-at S]                      play only [start, stop): a restart
//!                                                         is one run with --stop-at (it exits
//!                                                         at once, no goodbye) and one with
//!                                                         --start-at
//!       [--dup-from S --dup-until S]                      in [from, until): every accel chunk
//!                                                         is sent twice, and each pair of
//!                                                         consecutive chunks of a sensor is
//!                                                         swapped (out of order)
//!       [--jump-at S --jump-s D]                          header stamps of every message from
//!                                                         S on are D seconds later
//!       [--garbage-at S --garbage-count N]                N messages of another layout (one
//!                                                         short string) on the accel topic,
//!                                                         same DDS type name, at S
//!
//! Prints one line at the end on stderr: `fault_publisher: N messages published`.

use corrmon::ingest::{self, Frame, Topics};
use corrmon::msg::{AccelChunk, RosMessage, Time, TrackPosition};
use corrmon::node::dds;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::Duration;

/// Not an AccelChunk: published under AccelChunk's type name so the node cannot decode it.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct Garbage {
    text: String,
}

impl RosMessage for Garbage {
    const TYPE_NAME: &'static str = AccelChunk::TYPE_NAME;
    fn schema_text() -> String {
        "string text\n".into()
    }
}

impl ros2_client::Message for Garbage {}

#[derive(Debug, Default)]
struct Opts {
    bag: PathBuf,
    rate: f64,
    wait: usize,
    drop_sensor: Option<String>,
    drop_from: f64,
    drop_until: f64,
    stall: Option<(f64, f64)>,
    start_at: f64,
    stop_at: f64,
    dup: Option<(f64, f64)>,
    jump: Option<(f64, f64)>,
    garbage: Option<(f64, usize)>,
}

fn parse() -> Result<Opts, String> {
    let mut o = Opts {
        rate: 1.0,
        wait: 1,
        drop_until: f64::INFINITY,
        stop_at: f64::INFINITY,
        ..Opts::default()
    };
    let mut args = std::env::args().skip(1);
    let mut jump_at = None;
    let mut jump_s = 100.0;
    let mut garbage_at = None;
    let mut garbage_n = 5;
    let mut stall = (None, None);
    let mut dup = (None, None);
    let num = |v: Option<String>, f: &str| -> Result<f64, String> {
        v.ok_or(format!("{f}: value missing"))?
            .parse::<f64>()
            .map_err(|e| format!("{f}: {e}"))
    };
    while let Some(a) = args.next() {
        match a.as_str() {
            "--rate" => o.rate = num(args.next(), &a)?,
            "--wait-for-subscribers" => o.wait = num(args.next(), &a)? as usize,
            "--drop-sensor" => o.drop_sensor = args.next(),
            "--drop-from" => o.drop_from = num(args.next(), &a)?,
            "--drop-until" => o.drop_until = num(args.next(), &a)?,
            "--stall-from" => stall.0 = Some(num(args.next(), &a)?),
            "--stall-until" => stall.1 = Some(num(args.next(), &a)?),
            "--start-at" => o.start_at = num(args.next(), &a)?,
            "--stop-at" => o.stop_at = num(args.next(), &a)?,
            "--dup-from" => dup.0 = Some(num(args.next(), &a)?),
            "--dup-until" => dup.1 = Some(num(args.next(), &a)?),
            "--jump-at" => jump_at = Some(num(args.next(), &a)?),
            "--jump-s" => jump_s = num(args.next(), &a)?,
            "--garbage-at" => garbage_at = Some(num(args.next(), &a)?),
            "--garbage-count" => garbage_n = num(args.next(), &a)? as usize,
            s if s.starts_with("--") => return Err(format!("unknown flag {s}")),
            s => o.bag = PathBuf::from(s),
        }
    }
    if o.bag.as_os_str().is_empty() {
        return Err("usage: fault_publisher BAG [flags]".into());
    }
    if let (Some(a), Some(b)) = stall {
        o.stall = Some((a, b));
    }
    if let (Some(a), Some(b)) = dup {
        o.dup = Some((a, b));
    }
    o.jump = jump_at.map(|t| (t, jump_s));
    o.garbage = garbage_at.map(|t| (t, garbage_n));
    Ok(o)
}

/// One message to send, at bag time `t` (s since the first message).
enum Msg {
    Accel(AccelChunk),
    Position(TrackPosition),
    Garbage(Garbage),
}

/// The bag's messages with the faults applied, in sending order with their bag times.
fn schedule(o: &Opts) -> Result<Vec<(f64, Msg)>, String> {
    let mut reader = ingest::open_bag(&o.bag, &Topics::default()).map_err(|e| e.to_string())?;
    let mut out: Vec<(f64, Msg)> = Vec::new();
    let mut t0 = None;
    // Chunks held back to be sent after their successor (per sensor and axis).
    let mut held: BTreeMap<(String, u8), (f64, AccelChunk)> = BTreeMap::new();
    let mut garbage_done = false;
    while let Some(item) = reader.next_item() {
        let r = item.map_err(|e| e.to_string())?;
        let t0 = *t0.get_or_insert(r.log_time_ns);
        let t = r.log_time_ns.saturating_sub(t0) as f64 * 1e-9;
        if let Some((at, n)) = o.garbage {
            if !garbage_done && t >= at {
                garbage_done = true;
                for i in 0..n {
                    let text = format!("g{i}");
                    out.push((t, Msg::Garbage(Garbage { text })));
                }
            }
        }
        if t < o.start_at || t >= o.stop_at {
            continue;
        }
        let jump = |stamp: &mut Time| {
            if let Some((at, d)) = o.jump {
                if t >= at {
                    *stamp = Time::from_nanos(stamp.as_nanos() + (d * 1e9) as u64);
                }
            }
        };
        match r.frame {
            Frame::Accel(mut c) => {
                if o.drop_sensor.as_deref() == Some(c.sensor_id.as_str())
                    && t >= o.drop_from
                    && t < o.drop_until
                {
                    continue;
                }
                jump(&mut c.header.stamp);
                let in_dup = o.dup.is_some_and(|(a, b)| t >= a && t < b);
                let key = (c.sensor_id.clone(), c.axis);
                if in_dup {
                    if let Some((th, h)) = held.remove(&key) {
                        // the later chunk first, then the held one twice
                        out.push((t, Msg::Accel(c)));
                        out.push((t, Msg::Accel(h.clone())));
                        out.push((th.max(t), Msg::Accel(h)));
                    } else {
                        held.insert(key, (t, c));
                    }
                } else {
                    if let Some((th, h)) = held.remove(&key) {
                        out.push((th, Msg::Accel(h)));
                    }
                    out.push((t, Msg::Accel(c)));
                }
            }
            Frame::Position(mut p) => {
                if o.stall.is_some_and(|(a, b)| t >= a && t < b) {
                    continue;
                }
                jump(&mut p.header.stamp);
                out.push((t, Msg::Position(p)));
            }
        }
    }
    for (_, (th, h)) in held {
        out.push((th, Msg::Accel(h)));
    }
    Ok(out)
}

async fn run(o: Opts, plan: Vec<(f64, Msg)>) -> Result<u64, String> {
    let ctx = dds::context(None).map_err(|e| e.to_string())?;
    let mut node = dds::node(&ctx, "/", "fault_publisher", &[]).map_err(|e| e.to_string())?;
    let spin = tokio::spawn(node.spinner().map_err(|e| e.to_string())?.spin());
    let qos = dds::play_qos(1000);
    let topics = Topics::default();
    let accel =
        dds::publisher::<AccelChunk>(&mut node, &topics.accel, &qos).map_err(|e| e.to_string())?;
    let position = dds::publisher::<TrackPosition>(&mut node, &topics.position, &qos)
        .map_err(|e| e.to_string())?;
    let garbage = match o.garbage {
        Some(_) => Some(
            dds::publisher::<Garbage>(&mut node, &topics.accel, &qos).map_err(|e| e.to_string())?,
        ),
        None => None,
    };
    if o.wait > 0 {
        loop {
            let g = garbage
                .as_ref()
                .is_none_or(|g| g.get_subscription_count(&node) >= o.wait);
            if accel.get_subscription_count(&node) >= o.wait
                && position.get_subscription_count(&node) >= o.wait
                && g
            {
                break;
            }
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
        tokio::time::sleep(Duration::from_millis(500)).await;
    }
    let start = tokio::time::Instant::now();
    let first = plan.first().map(|(t, _)| *t).unwrap_or(0.0);
    let mut published = 0u64;
    for (t, m) in plan {
        let due = start + Duration::from_secs_f64((t - first).max(0.0) / o.rate);
        tokio::time::sleep_until(due).await;
        let r = match m {
            Msg::Accel(c) => accel.async_publish(c).await.map_err(|e| e.to_string()),
            Msg::Position(p) => position.async_publish(p).await.map_err(|e| e.to_string()),
            Msg::Garbage(g) => match &garbage {
                Some(w) => w.async_publish(g).await.map_err(|e| e.to_string()),
                None => Ok(()),
            },
        };
        match r {
            Ok(()) => published += 1,
            Err(e) => eprintln!("fault_publisher: publishing failed: {e}"),
        }
    }
    if o.stop_at.is_finite() {
        // A crash: gone at once, no acknowledgements awaited, nothing dropped in order.
        eprintln!("fault_publisher: {published} messages published (exiting at once)");
        std::process::exit(0);
    }
    tokio::time::sleep(Duration::from_secs(1)).await;
    drop(accel);
    drop(position);
    drop(garbage);
    node.stop_spinner();
    let _ = spin.await;
    drop(node);
    drop(ctx);
    Ok(published)
}

fn main() {
    env_logger::Builder::from_env(
        env_logger::Env::default().default_filter_or("warn,rustdds::network::udp_sender=error"),
    )
    .init();
    let o = match parse() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("fault_publisher: {e}");
            std::process::exit(2);
        }
    };
    let plan = match schedule(&o) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("fault_publisher: {e}");
            std::process::exit(1);
        }
    };
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("tokio runtime");
    match rt.block_on(run(o, plan)) {
        Ok(n) => eprintln!("fault_publisher: {n} messages published"),
        Err(e) => {
            eprintln!("fault_publisher: {e}");
            std::process::exit(1);
        }
    }
}
