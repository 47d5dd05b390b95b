//! `corrmon run`: the live ROS 2 node. Subscribes to the accelerometer and position topics,
//! feeds the [`Monitor`] by receive time, publishes alerts (and withdrawals), spectra and
//! `/diagnostics`, writes `sections.jsonl` / `alerts.jsonl` as it goes and records everything
//! into a rosbag2 directory. `corrmon play` ([`play`]) is its counterpart: a bag onto DDS.
//!
//! Role: driver. Three parts, one job each:
//! - the DDS side (tokio, [`dds`]): one task per input subscription stamps each message with
//!   its receive time (wall clock, ns since the epoch) and sends it on; the main task
//!   publishes what the monitor decided and stops everything on SIGINT / SIGTERM;
//! - the monitor thread: owns the [`Monitor`], its [`Workers`], the output files
//!   ([`sinks`]), the recording and the [`Health`] bookkeeping; it pushes a clock tick every
//!   [`TICK`] so that a passage left open when the data stops is judged after the silence
//!   timeout, and builds `/diagnostics` every period;
//! - the analysis workers ([`Workers`]), as in `replay`.
//!
//! Alerts, withdrawals and warnings also go to `/rosout` (ros2-client's rosout writer), besides
//! the `log` output on stderr.
//!
//! The monitor gets what `replay` gives it from a bag (receive time, decoded message): a bag
//! played onto DDS, even faster than real time, yields the same section records and alerts;
//! only the decision stamps (receive time) differ.
//!
//! Shutdown (SIGINT, SIGTERM, or the inputs' end in tests): the monitor finishes (pending
//! passages judged, their alerts published), the output files are rewritten to the final
//! state (as `replay` writes them), the recording is closed, the spinner stopped and awaited,
//! and the node dropped before the context. Exit 0.

pub mod dds;
pub mod health;
pub mod params;
pub mod play;
mod sinks;

use crate::buffers::BufferPool;
use crate::config::{ConfigError, Libraries, Line};
use crate::monitor::{Event, Input, Monitor, MonitorOptions, MonitorSetup};
use crate::msg::{
    AccelChunk, CorrugationAlert, DiagnosticArray, GeoJson, RosMessage, SectionSpectrum,
    SpectrumPlot, TrackPosition,
};
use crate::record::rotate::{RotateOptions, RotatingRecorder};
use crate::report::foxglove;
use crate::workers::Workers;
use health::Health;
use params::{InputQos, NodeParams};
use std::path::PathBuf;
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::{Duration, SystemTime};

/// Period of the monitor's clock ticks (receive time of silence is measured by them).
pub const TICK: Duration = Duration::from_millis(100);

/// Errors of the node, classified for exit codes by `main` (2: configuration; 1: the rest).
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error(transparent)]
    Params(#[from] params::ParamsError),
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Dds(#[from] dds::DdsError),
    #[error("{path}: {message}")]
    Output { path: String, message: String },
    #[error("{0}")]
    Runtime(String),
}

impl NodeError {
    /// A bad parameters file, line or library (exit 2), as opposed to a failure while running.
    pub fn is_config(&self) -> bool {
        matches!(self, NodeError::Params(_) | NodeError::Config(_))
    }
}

fn out_err(path: &std::path::Path, e: impl std::fmt::Display) -> NodeError {
    NodeError::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// What `corrmon run` is given.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub params: NodeParams,
    pub libs: Libraries,
    /// FE mode tables (None: `modes: off`).
    pub modes: Option<crate::modes::ModesOptions>,
    /// Stop after this long without any input once some arrived (tests; None: run until a
    /// signal).
    pub exit_after_idle: Option<Duration>,
}

/// What a run did.
#[derive(Debug, Default)]
pub struct RunSummary {
    pub messages: u64,
    pub section_records: usize,
    pub alerts: usize,
    pub withdrawals: usize,
    pub recording: Option<PathBuf>,
}

/// Nanoseconds since the epoch, now.
pub fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

/// From the DDS side to the monitor thread.
enum In {
    Accel(u64, AccelChunk),
    Position(u64, TrackPosition),
    /// A message that could not be decoded, on a topic.
    Garbage(String, String),
    /// Matched publishers per input topic (for diagnostics).
    Matched(Vec<(String, usize)>),
    Stop,
}

/// From the monitor thread to the DDS side.
enum Out {
    Alert(Box<CorrugationAlert>),
    Spectrum(Box<SectionSpectrum>),
    Plot(Box<SpectrumPlot>),
    AlertsGeoJson(GeoJson),
    Diagnostics(Box<DiagnosticArray>),
    /// A line for `/rosout` (it also went to the `log` output).
    Rosout(ros2_client::ros2::LogLevel, String),
}

/// Runs the node until SIGINT or SIGTERM (or, with `exit_after_idle`, the inputs' end).
pub fn run(opts: RunOptions) -> Result<RunSummary, NodeError> {
    let p = &opts.params;
    let line_path = p.line_path();
    if p.line.is_empty() {
        return Err(NodeError::Params(params::ParamsError {
            file: "parameters".into(),
            message: "`line` is not set (give it in the parameters file or with --line)".into(),
        }));
    }
    let line = Line::load(&line_path, &opts.libs)?;
    if opts.modes.is_some() {
        crate::modes::check_line(&line, &line_path.display().to_string())?;
    }
    let out_dir = PathBuf::from(&p.output_dir);
    std::fs::create_dir_all(&out_dir)
        .map_err(|e| out_err(&out_dir, format!("cannot create output directory: {e}")))?;
    // Mode tables before DDS: a cold cache takes minutes, and nothing can be judged without them.
    let line_modes = opts
        .modes
        .as_ref()
        .map(|m| crate::modes::line_modes(&line, m));
    let mode_tables = line_modes
        .as_ref()
        .map(|lm| lm.judge_tables())
        .unwrap_or_default();
    if let Some(lm) = &line_modes {
        let mp = out_dir.join("modes.json");
        let text = serde_json::to_string_pretty(&crate::modes::to_json(lm))
            .map_err(|e| out_err(&mp, e))?;
        std::fs::write(&mp, text).map_err(|e| out_err(&mp, e))?;
    }
    // A restart during a run resumes it (same alert ids), see `sinks::RunState`.
    let resumed = sinks::RunState::load(&out_dir).filter(|s| {
        s.line_id == line.line_id
            && now_ns().saturating_sub(s.last_receive_ns) < (p.run_resume_s * 1e9) as u64
    });
    if let Some(s) = &resumed {
        log::info!(
            "corrmon: resuming the run of reference time {} (last input {:.1} s ago)",
            s.run_reference_ns,
            now_ns().saturating_sub(s.last_receive_ns) as f64 * 1e-9
        );
    }
    let sinks = sinks::Sinks::create(&out_dir, resumed.is_some())?;
    // The maintenance feed's store: every alert is written there before it is published.
    let feed_err = |message: String| {
        NodeError::Params(params::ParamsError {
            file: "feed".into(),
            message,
        })
    };
    let feed = if p.feed.db.is_empty() {
        None
    } else {
        Some(crate::feed::FeedSink::new(
            crate::feed::Store::open(&p.feed.db).map_err(|e| feed_err(e.to_string()))?,
        ))
    };
    let feed_opts = match &feed {
        Some(_) => Some(
            crate::feed::service::node_options(&p.feed, &line)
                .map_err(|e| feed_err(e.to_string()))?,
        ),
        None => None,
    };
    let recorder = if p.record.dir.is_empty() {
        None
    } else {
        let dir = PathBuf::from(&p.record.dir)
            .join(format!("corrmon_{}", sinks::utc_stamp(SystemTime::now())));
        let mut r = RotatingRecorder::create(RotateOptions {
            dir: dir.clone(),
            max_bytes: (p.record.max_size_mb * 1e6) as u64,
            max_duration_ns: (p.record.max_duration_s * 1e9) as u64,
            flush_interval_ns: (p.record.flush_interval_s * 1e9) as u64,
        })
        .map_err(|e| out_err(&dir, e))?;
        use crate::record::{Durability, QosProfile, Reliability};
        let input = QosProfile {
            depth: p.qos.depth as u32,
            reliability: match p.qos.inputs {
                InputQos::Reliable => Reliability::Reliable,
                InputQos::SensorData => Reliability::BestEffort,
            },
            ..QosProfile::default()
        };
        for t in [&p.topics.accel, &p.topics.position] {
            r.set_qos(t, input).map_err(|e| out_err(&dir, e))?;
        }
        let alerts = QosProfile {
            depth: p.qos.alerts_depth as u32,
            durability: Durability::TransientLocal,
            ..QosProfile::default()
        };
        r.set_qos(&p.topics.alerts, alerts)
            .map_err(|e| out_err(&dir, e))?;
        let latest = QosProfile { depth: 1, ..alerts };
        r.set_qos(&p.topics.alerts_geojson, latest)
            .map_err(|e| out_err(&dir, e))?;
        Some(r)
    };
    let n_tables = mode_tables.iter().filter(|t| t.is_some()).count();
    let report = sinks::ReportState {
        line: line.clone(),
        mode_tables: mode_tables.clone(),
        spectra: Default::default(),
        run: crate::report::RunInfo {
            front_end: "corrmon run".into(),
            source: format!("DDS topics {} and {}", p.topics.accel, p.topics.position),
            line_file: line_path.display().to_string(),
            modes_on: line_modes.is_some(),
            ..Default::default()
        },
    };
    let monitor = Monitor::new(MonitorSetup {
        line: line.clone(),
        analysis: opts.libs.analysis.clone(),
        mode_tables,
        pool: BufferPool::new(),
        options: MonitorOptions {
            assembler: crate::section::AssemblerOptions {
                silence_s: p.silence_timeout_s,
                ..MonitorOptions::default().assembler
            },
            run_reference_ns: resumed.as_ref().map(|s| s.run_reference_ns),
            ..MonitorOptions::default()
        },
    });
    let health = Health::new(&line, n_tables, now_ns());
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(|e| NodeError::Runtime(format!("cannot start the tokio runtime: {e}")))?;
    let feed_service = match &feed_opts {
        Some(o) => Some(
            crate::feed::service::InProcess::start(&rt, o).map_err(|e| feed_err(e.to_string()))?,
        ),
        None => None,
    };
    let (in_tx, in_rx) = mpsc::channel::<In>();
    let (out_tx, out_rx) = tokio::sync::mpsc::unbounded_channel::<Out>();
    let thread_params = opts.params.clone();
    let analysis = opts.libs.analysis.spectra.clone();
    let monitor_thread = std::thread::Builder::new()
        .name("monitor".into())
        .spawn(move || {
            MonitorLoop {
                monitor,
                workers: Workers::start(&analysis),
                sinks,
                feed,
                recorder,
                health,
                params: thread_params,
                out: out_tx,
                out_dir,
                line_id: line.line_id.clone(),
                last_receive_ns: resumed.map(|s| s.last_receive_ns).unwrap_or(0),
                standing: foxglove::StandingAlerts::new(&line),
                report,
            }
            .run(in_rx)
        })
        .map_err(|e| NodeError::Runtime(format!("cannot start the monitor thread: {e}")))?;
    let dds_result = rt.block_on(dds_main(&opts, in_tx, out_rx));
    let summary = monitor_thread
        .join()
        .map_err(|_| NodeError::Runtime("the monitor thread panicked".into()));
    if let Some(f) = feed_service {
        f.stop(&rt);
    }
    let summary = summary??;
    dds_result?;
    Ok(summary)
}

/// What an input subscription does with each sample (or its decoding error): stamps it with
/// its receive time, notes the time of the last input, sends it to the monitor thread; false
/// once that thread is gone.
fn forwarder<M>(
    topic: &str,
    tx: &mpsc::Sender<In>,
    last_input: &Arc<Mutex<Option<tokio::time::Instant>>>,
    wrap: fn(u64, M) -> In,
) -> impl FnMut(Result<M, String>) -> bool {
    let (topic, tx, last_input) = (topic.to_string(), tx.clone(), last_input.clone());
    move |r| {
        let msg = match r {
            Ok(m) => wrap(now_ns(), m),
            Err(e) => In::Garbage(topic.clone(), e),
        };
        if let Ok(mut l) = last_input.lock() {
            *l = Some(tokio::time::Instant::now());
        }
        tx.send(msg).is_ok()
    }
}

/// The DDS side: subscriptions, publishers, the spinner; returns at shutdown once the
/// monitor's last outputs are published.
async fn dds_main(
    opts: &RunOptions,
    in_tx: mpsc::Sender<In>,
    mut out_rx: tokio::sync::mpsc::UnboundedReceiver<Out>,
) -> Result<(), NodeError> {
    let p = &opts.params;
    let ctx = dds::context(p.interface())?;
    let mut node = dds::node(
        &ctx,
        &p.namespace,
        params::NODE_NAME,
        &dds::param_values(&p.flattened()),
    )?;
    let spinner = node
        .spinner()
        .map_err(|e| NodeError::Runtime(format!("DDS: cannot start the spinner: {e}")))?;
    let spin_task = tokio::spawn(spinner.spin());
    let in_qos = dds::input_qos(p.qos.inputs == InputQos::Reliable, p.qos.depth);
    let accel_sub = dds::subscription::<AccelChunk>(&mut node, &p.topics.accel, &in_qos)?;
    let pos_sub = dds::subscription::<TrackPosition>(&mut node, &p.topics.position, &in_qos)?;
    let alerts_pub = dds::publisher::<CorrugationAlert>(
        &mut node,
        &p.topics.alerts,
        &dds::alerts_qos(p.qos.alerts_depth),
    )?;
    let spectra_pub =
        dds::publisher::<SectionSpectrum>(&mut node, &p.topics.spectra, &dds::status_qos())?;
    let diag_pub =
        dds::publisher::<DiagnosticArray>(&mut node, &p.topics.diagnostics, &dds::status_qos())?;
    let plot_pub =
        dds::publisher::<SpectrumPlot>(&mut node, &p.topics.spectrum_plot, &dds::status_qos())?;
    let geojson_pub =
        dds::publisher::<GeoJson>(&mut node, &p.topics.alerts_geojson, &dds::alerts_qos(1))?;
    let last_input = Arc::new(Mutex::new(None::<tokio::time::Instant>));
    let accel_sub = Arc::new(accel_sub);
    let pos_sub = Arc::new(pos_sub);
    let accel_task = tokio::spawn(dds::for_each_sample(
        accel_sub.clone(),
        forwarder(&p.topics.accel, &in_tx, &last_input, In::Accel),
    ));
    let pos_task = tokio::spawn(dds::for_each_sample(
        pos_sub.clone(),
        forwarder(&p.topics.position, &in_tx, &last_input, In::Position),
    ));
    log::info!(
        "corrmon: node {} up on DDS domain {}: {} + {} -> {}, {}, {}",
        node.fully_qualified_name(),
        dds::domain_id().unwrap_or(0),
        p.topics.accel,
        p.topics.position,
        p.topics.alerts,
        p.topics.spectra,
        p.topics.diagnostics
    );
    let mut sigterm = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        .map_err(|e| NodeError::Runtime(format!("cannot watch SIGTERM: {e}")))?;
    let mut every_second = tokio::time::interval(Duration::from_millis(500));
    let mut stopping = false;
    loop {
        tokio::select! {
            out = out_rx.recv() => {
                let Some(out) = out else { break };
                let r = match out {
                    Out::Alert(a) => alerts_pub.async_publish(*a).await.map_err(|e| e.to_string()),
                    Out::Spectrum(s) => spectra_pub.async_publish(*s).await.map_err(|e| e.to_string()),
                    Out::Diagnostics(d) => diag_pub.async_publish(*d).await.map_err(|e| e.to_string()),
                    Out::Plot(m) => plot_pub.async_publish(*m).await.map_err(|e| e.to_string()),
                    Out::AlertsGeoJson(m) => geojson_pub.async_publish(m).await.map_err(|e| e.to_string()),
                    Out::Rosout(level, text) => {
                        ros2_client::rosout!(node, level, "{}", text);
                        Ok(())
                    }
                };
                if let Err(e) = r {
                    log::warn!("corrmon: publishing failed: {e}");
                }
            }
            _ = tokio::signal::ctrl_c(), if !stopping => {
                log::info!("corrmon: SIGINT: judging pending passages, closing files");
                stopping = true;
                let _ = in_tx.send(In::Stop);
            }
            _ = sigterm.recv(), if !stopping => {
                log::info!("corrmon: SIGTERM: judging pending passages, closing files");
                stopping = true;
                let _ = in_tx.send(In::Stop);
            }
            _ = every_second.tick() => {
                let matched = vec![
                    (p.topics.accel.clone(), accel_sub.get_publisher_count(&node)),
                    (p.topics.position.clone(), pos_sub.get_publisher_count(&node)),
                ];
                let _ = in_tx.send(In::Matched(matched));
                if let (Some(idle), false) = (opts.exit_after_idle, stopping) {
                    let last = last_input.lock().ok().and_then(|l| *l);
                    if last.is_some_and(|t| t.elapsed() > idle) {
                        log::info!("corrmon: no input for {idle:?}: stopping");
                        stopping = true;
                        let _ = in_tx.send(In::Stop);
                    }
                }
            }
        }
    }
    accel_task.abort();
    pos_task.abort();
    let _ = accel_task.await;
    let _ = pos_task.await;
    // Give reliable subscribers a moment to acknowledge the last alerts before the writers go.
    tokio::time::sleep(Duration::from_millis(300)).await;
    node.stop_spinner();
    let _ = spin_task.await;
    drop(alerts_pub);
    drop(spectra_pub);
    drop(diag_pub);
    drop(plot_pub);
    drop(geojson_pub);
    drop(accel_sub);
    drop(pos_sub);
    drop(node);
    drop(ctx);
    Ok(())
}

/// The monitor thread's state.
struct MonitorLoop {
    monitor: Monitor,
    workers: Workers,
    sinks: sinks::Sinks,
    /// The maintenance feed's store (`feed.db`), written before anything is published.
    feed: Option<crate::feed::FeedSink>,
    recorder: Option<RotatingRecorder>,
    health: Health,
    params: NodeParams,
    out: tokio::sync::mpsc::UnboundedSender<Out>,
    out_dir: PathBuf,
    line_id: String,
    last_receive_ns: u64,
    /// The alerts standing, for the GeoJSON topic (None: the line has no coordinates).
    standing: Option<foxglove::StandingAlerts>,
    report: sinks::ReportState,
}

impl MonitorLoop {
    fn run(mut self, rx: mpsc::Receiver<In>) -> Result<RunSummary, NodeError> {
        let mut messages = 0u64;
        let mut matched: Vec<(String, usize)> = Vec::new();
        let mut last_tick = now_ns();
        let period_ns = (self.params.diagnostics_period_s * 1e9) as u64;
        let mut next_diag = last_tick + period_ns;
        let mut first_error: Option<NodeError> = None;
        loop {
            let msg = rx.recv_timeout(TICK);
            let now = now_ns();
            match msg {
                Ok(In::Accel(t, c)) => {
                    messages += 1;
                    self.report.on_input(t);
                    self.last_receive_ns = t;
                    self.health.on_accel(t, &c);
                    self.record_input(
                        &self.params.topics.accel.clone(),
                        t,
                        c.header.stamp.as_nanos(),
                        &c,
                    );
                    self.monitor.push(t, Input::Accel(c));
                    self.health.on_processed(t, now);
                }
                Ok(In::Position(t, f)) => {
                    messages += 1;
                    self.report.on_input(t);
                    self.last_receive_ns = t;
                    self.health.on_position(t, &f);
                    self.record_input(
                        &self.params.topics.position.clone(),
                        t,
                        f.header.stamp.as_nanos(),
                        &f,
                    );
                    self.monitor.push(t, Input::Position(f));
                    self.health.on_processed(t, now);
                }
                Ok(In::Garbage(topic, e)) => {
                    log::warn!("corrmon: undecodable message on {topic}: {e}");
                    self.report
                        .on_input_error(format!("undecodable message on {topic}: {e}"));
                    self.health.on_garbage(&topic, &e);
                }
                Ok(In::Matched(m)) => matched = m,
                Ok(In::Stop) | Err(mpsc::RecvTimeoutError::Disconnected) => break,
                Err(mpsc::RecvTimeoutError::Timeout) => {}
            }
            if now >= last_tick + TICK.as_nanos() as u64 {
                last_tick = now;
                self.monitor.push(now, Input::Tick);
                if let Some(r) = &mut self.recorder {
                    if let Err(e) = r.tick(now) {
                        log::error!("corrmon: recording: {e}");
                    }
                }
            }
            self.workers.turn(&mut self.monitor, false);
            if let Err(e) = self.drain(now) {
                log::error!("corrmon: {e}");
                first_error.get_or_insert(e);
            }
            if now >= next_diag {
                next_diag = now + period_ns;
                self.publish_diagnostics(now, &matched);
            }
        }
        // Pending passages judged, their outputs published and written.
        self.monitor.finish();
        while !self.monitor.is_idle() {
            self.workers.turn(&mut self.monitor, true);
            if let Err(e) = self.drain(now_ns()) {
                first_error.get_or_insert(e);
            }
        }
        self.workers.turn(&mut self.monitor, false);
        if let Err(e) = self.drain(now_ns()) {
            first_error.get_or_insert(e);
        }
        self.publish_diagnostics(now_ns(), &matched);
        self.save_state();
        let records = self.monitor.records();
        let alerts = self.monitor.alerts();
        self.sinks.finish(&records, &alerts)?;
        self.report
            .write(&self.out_dir, &self.monitor, &records, &alerts)?;
        let recording = match self.recorder.take() {
            Some(r) => Some(
                r.finish()
                    .map_err(|e| NodeError::Runtime(format!("recording: {e}")))?,
            ),
            None => None,
        };
        if let Some(e) = first_error {
            return Err(e);
        }
        Ok(RunSummary {
            messages,
            section_records: records.len(),
            alerts: alerts.len(),
            withdrawals: self.monitor.withdrawals().len(),
            recording,
        })
    }

    fn record_input<T: RosMessage>(&mut self, topic: &str, receive_ns: u64, stamp_ns: u64, m: &T) {
        if let Some(r) = &mut self.recorder {
            if let Err(e) = r.write(topic, receive_ns, stamp_ns, m) {
                log::error!("corrmon: recording: {e}");
            }
        }
    }

    fn record_output<T: RosMessage>(&mut self, topic: &str, now: u64, m: &T, stamp_ns: u64) {
        if let Some(r) = &mut self.recorder {
            if let Err(e) = r.write(topic, now, stamp_ns, m) {
                log::error!("corrmon: recording: {e}");
            }
        }
    }

    /// The monitor's events to the files, the recording and the publishers.
    fn drain(&mut self, now: u64) -> Result<(), NodeError> {
        while let Some(ev) = self.monitor.poll_event() {
            if let Some(f) = self.feed.as_mut() {
                let run = self.monitor.run_start_ns();
                let r = match &ev {
                    Event::Alert(a) => f.alert(a, run).map(|_| ()),
                    Event::Section { record, revision } => f.section(record, *revision, run),
                    _ => Ok(()),
                };
                if let Err(e) = r {
                    // Logged, and the event still goes out: the live alert matters more.
                    log::error!("corrmon: feed: {e}");
                }
            }
            match ev {
                Event::Section { record, .. } => self.sinks.section(&record)?,
                Event::Alert(a) => {
                    self.sinks.alert(&a)?;
                    let topic = self.params.topics.alerts.clone();
                    self.record_output(&topic, now, &*a, a.header.stamp.as_nanos());
                    if a.level == CorrugationAlert::LEVEL_NONE {
                        log::info!("corrmon: alert {} withdrawn: {}", a.alert_id, a.summary);
                    } else {
                        log::info!(
                            "corrmon: alert {} level {}: {}",
                            a.alert_id,
                            a.level,
                            a.summary
                        );
                    }
                    if let Some(map) = self.standing.as_mut() {
                        let g = map.push(&a);
                        let topic = self.params.topics.alerts_geojson.clone();
                        self.record_output(&topic, now, &g, a.header.stamp.as_nanos());
                        let _ = self.out.send(Out::AlertsGeoJson(g));
                    }
                    let _ = self.out.send(Out::Alert(a));
                }
                Event::Spectrum(s) => {
                    self.report.spectra.keep(&s);
                    let topic = self.params.topics.spectra.clone();
                    self.record_output(&topic, now, &*s, s.header.stamp.as_nanos());
                    let plot = foxglove::spectrum_plot(&s);
                    let topic = self.params.topics.spectrum_plot.clone();
                    self.record_output(&topic, now, &plot, plot.header.stamp.as_nanos());
                    let _ = self.out.send(Out::Plot(Box::new(plot)));
                    let _ = self.out.send(Out::Spectrum(s));
                }
                Event::Warning(w) => {
                    log::warn!("corrmon: {w}");
                    self.report.on_warning(&w);
                    self.health.on_warning(&w);
                    let _ = self
                        .out
                        .send(Out::Rosout(ros2_client::ros2::LogLevel::Warn, w));
                }
                Event::Signatures {
                    sensor_id,
                    signatures,
                } => {
                    log::info!(
                        "corrmon: sensor {sensor_id}: {} vehicle signature(s) confirmed",
                        signatures.len()
                    );
                }
            }
        }
        Ok(())
    }

    /// `run_state.json`, once the run's reference time is known.
    fn save_state(&self) {
        let reference = self.monitor.run_start_ns();
        if reference == 0 {
            return;
        }
        let state = sinks::RunState {
            line_id: self.line_id.clone(),
            run_reference_ns: reference,
            last_receive_ns: self.last_receive_ns,
        };
        if let Err(e) = state.save(&self.out_dir) {
            log::error!("corrmon: {e}");
        }
    }

    fn publish_diagnostics(&mut self, now: u64, matched: &[(String, usize)]) {
        self.save_state();
        let c = self.monitor.counts();
        self.health.on_outputs(
            c.section_records as u64,
            c.alerts as u64,
            c.withdrawals as u64,
        );
        let d = self.health.report(now, matched);
        let topic = self.params.topics.diagnostics.clone();
        self.record_output(&topic, now, &d, now);
        let _ = self.out.send(Out::Diagnostics(Box::new(d)));
    }
}
