//! `corrmon play BAG`: publishes a bag's input messages on DDS with their original timing
//! (log time, scaled by `--rate`), like `ros2 bag play`: the test source of the live node and
//! a way to replay a recorded run into any ROS 2 system.
//!
//! Role: driver (a bag reader → DDS publishers). Waits until every published topic has
//! `wait_for_subscribers` matched subscriptions before the first message (samples sent before
//! discovery completes are lost); a message whose time has passed is sent at once (a slow
//! machine plays late, never drops). Reliable, volatile publishers: best-effort and reliable
//! subscribers both match. Damaged input is reported as `replay` reports it; what was readable
//! is played.

use super::{dds, NodeError};
use crate::ingest::{self, Frame, Topics};
use crate::msg::{AccelChunk, TrackPosition};
use std::path::PathBuf;
use std::time::Duration;

/// What `corrmon play` is given.
#[derive(Debug, Clone)]
pub struct PlayOptions {
    pub bag: PathBuf,
    /// Speed factor (2: twice as fast).
    pub rate: f64,
    /// Play again from the start when the end is reached (until a signal).
    pub repeat: bool,
    /// The topics to publish (default: both input topics).
    pub topics: Topics,
    pub publish_accel: bool,
    pub publish_position: bool,
    /// Wait for this many matched subscriptions on each published topic first (0: do not wait).
    pub wait_for_subscribers: usize,
    /// History depth of the publishers.
    pub depth: usize,
    /// IPv4 address of the interface DDS uses (None: every interface).
    pub interface: Option<std::net::Ipv4Addr>,
}

/// What a play did.
#[derive(Debug, Default)]
pub struct PlayOutcome {
    pub published: u64,
    pub input_errors: Vec<String>,
}

/// Plays the bag; returns when it has been played (once, or until a signal with `repeat`).
pub fn play(opts: &PlayOptions) -> Result<PlayOutcome, NodeError> {
    if !(opts.rate.is_finite() && opts.rate > 0.0) {
        return Err(NodeError::Runtime(format!(
            "--rate {}: expected a positive number",
            opts.rate
        )));
    }
    // Opened first: a missing or unreadable bag is an error before DDS starts.
    let reader =
        ingest::open_bag(&opts.bag, &opts.topics).map_err(|e| NodeError::Runtime(e.to_string()))?;
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| NodeError::Runtime(format!("cannot start the tokio runtime: {e}")))?;
    rt.block_on(play_async(opts, reader))
}

async fn play_async(
    opts: &PlayOptions,
    mut reader: ingest::BagReader,
) -> Result<PlayOutcome, NodeError> {
    let ctx = dds::context(opts.interface)?;
    let mut node = dds::node(&ctx, "/", "corrmon_play", &[])?;
    let spin_task = tokio::spawn(
        node.spinner()
            .map_err(|e| NodeError::Runtime(format!("DDS: cannot start the spinner: {e}")))?
            .spin(),
    );
    let qos = dds::play_qos(opts.depth);
    let accel = dds::publisher::<AccelChunk>(&mut node, &opts.topics.accel, &qos)?;
    let position = dds::publisher::<TrackPosition>(&mut node, &opts.topics.position, &qos)?;
    let mut outcome = PlayOutcome::default();
    let stop = async {
        let mut term =
            tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).ok();
        tokio::select! {
            _ = tokio::signal::ctrl_c() => {}
            _ = async { match term.as_mut() { Some(t) => { t.recv().await; } None => std::future::pending().await } } => {}
        }
    };
    let mut stop = std::pin::pin!(stop);
    if opts.wait_for_subscribers > 0 {
        let n = opts.wait_for_subscribers;
        let mut waited = 0u64;
        loop {
            let a = !opts.publish_accel || accel.get_subscription_count(&node) >= n;
            let p = !opts.publish_position || position.get_subscription_count(&node) >= n;
            if a && p {
                break;
            }
            if waited.is_multiple_of(50) {
                log::info!("corrmon play: waiting for {n} subscriber(s) on each published topic");
            }
            waited += 1;
            tokio::select! {
                _ = tokio::time::sleep(Duration::from_millis(100)) => {}
                _ = &mut stop => return finish(node, spin_task, ctx, outcome).await,
            }
        }
        // Matched is not yet fully discovered on the other side (its reader proxies): a moment.
        tokio::time::sleep(Duration::from_millis(500)).await;
    }
    'outer: loop {
        let start = tokio::time::Instant::now();
        let mut first_log: Option<u64> = None;
        while let Some(item) = reader.next_item() {
            for w in reader.take_warnings() {
                eprintln!("warning: {w}");
            }
            let r = match item {
                Ok(r) => r,
                Err(e) => {
                    eprintln!("error: {e}");
                    outcome.input_errors.push(e.to_string());
                    continue;
                }
            };
            let t0 = *first_log.get_or_insert(r.log_time_ns);
            let due = start
                + Duration::from_secs_f64(
                    r.log_time_ns.saturating_sub(t0) as f64 * 1e-9 / opts.rate,
                );
            tokio::select! {
                _ = tokio::time::sleep_until(due) => {}
                _ = &mut stop => break 'outer,
            }
            let res = match r.frame {
                Frame::Accel(c) if opts.publish_accel => {
                    Some(accel.async_publish(c).await.map_err(|e| e.to_string()))
                }
                Frame::Position(p) if opts.publish_position => {
                    Some(position.async_publish(p).await.map_err(|e| e.to_string()))
                }
                _ => None,
            };
            match res {
                Some(Ok(())) => outcome.published += 1,
                Some(Err(e)) => log::warn!("corrmon play: publishing failed: {e}"),
                None => {}
            }
        }
        if !opts.repeat {
            break;
        }
        reader = ingest::open_bag(&opts.bag, &opts.topics)
            .map_err(|e| NodeError::Runtime(e.to_string()))?;
    }
    // Reliable delivery of the last samples (their acknowledgements) before the writers go.
    tokio::time::sleep(Duration::from_secs(1)).await;
    drop(accel);
    drop(position);
    finish(node, spin_task, ctx, outcome).await
}

async fn finish(
    node: ros2_client::Node,
    spin_task: tokio::task::JoinHandle<ros2_client::CreateResult<()>>,
    ctx: ros2_client::Context,
    outcome: PlayOutcome,
) -> Result<PlayOutcome, NodeError> {
    node.stop_spinner();
    let _ = spin_task.await;
    drop(node);
    drop(ctx);
    Ok(outcome)
}
