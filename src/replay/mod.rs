//! `corrmon replay`: a recorded bag through the monitor core into the run's output files.
//!
//! Role: driver (file I/O, threads, channels). Source (an MCAP file or a rosbag2 directory,
//! read and decoded on a thread of its own, a few batches ahead) → [`Monitor`] (on the calling
//! thread) with its analysis jobs run by up to four worker threads → sinks: `run.mcap` (the
//! inputs as received and every published output, written by a recorder thread), then
//! `sections.jsonl`, `alerts.jsonl`, `modes.json`, `report.md` and the summary table from the
//! monitor's final state (see [`outputs`]). Warning and error lines go to stderr as they
//! happen. The buffers of a run come from one [`BufferPool`]: the reader copies raw messages
//! into its byte buffers and the recorder gives them back; the assembler's passage buffers
//! come from it and the workers give them back.

pub mod outputs;
pub mod throttle;

use crate::buffers::BufferPool;
use crate::config::{ConfigError, Libraries, Line};
use crate::ingest::{self, Frame, IngestError, Topics};
use crate::judge::signatures::Signature;
use crate::monitor::{
    Event, Input, Monitor, MonitorOptions, MonitorSetup, RunCounts, SectionRecord,
};
use crate::msg::{
    AccelChunk, CorrugationAlert, DiagnosticArray, GeoJson, SectionSpectrum, SpectrumPlot,
    TrackPosition,
};
use crate::record::Recorder;
use crate::report::foxglove;
use crate::workers::Workers;
use std::path::{Path, PathBuf};
use std::sync::mpsc;

/// Output topic of per-section spectra.
pub const SPECTRA_TOPIC: &str = "/corrmon/section_spectra";
/// Output topic of alerts (contract §2).
pub const ALERTS_TOPIC: &str = "/corrmon/alerts";
/// Diagnostics topic (contract §2).
pub const DIAGNOSTICS_TOPIC: &str = "/diagnostics";
/// The spectra as x/y arrays for plotting tools (`corrmon_msgs/msg/SpectrumPlot`).
pub const SPECTRUM_PLOT_TOPIC: &str = "/corrmon/spectrum_plot";
/// The standing alerts as GeoJSON (`foxglove_msgs/msg/GeoJSON`), when the line has coordinates.
pub const ALERTS_GEOJSON_TOPIC: &str = "/corrmon/alerts_geojson";

/// Errors of a replay, classified for exit codes by `main`.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// Bad arguments or configuration.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// Input unreadable ([`IngestError::is_damage`]), or not a bag at all / missing.
    #[error("{0}")]
    Input(IngestError),
    /// Output cannot be written (the --out argument is unusable).
    #[error("{path}: {message}")]
    Output { path: String, message: String },
}

pub(crate) fn out_err(path: &Path, e: impl std::fmt::Display) -> ReplayError {
    ReplayError::Output {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Options of `corrmon replay`.
#[derive(Debug, Clone)]
pub struct ReplayOptions {
    pub bag: PathBuf,
    pub line: PathBuf,
    pub out: PathBuf,
    /// The vehicle and track-form libraries and analysis settings (loaded once by the caller).
    pub libs: Libraries,
    pub topics: Topics,
    /// Show a progress bar on stderr (hidden anyway when stderr is not a terminal).
    pub progress: bool,
    /// Write run.mcap (benchmarks may switch it off).
    pub record: bool,
    /// Mode tables of the line's sections (FE eigen-solver): computed or loaded from the
    /// cache at start and matched by the judge; None switches mode matching off.
    pub modes: Option<crate::modes::ModesOptions>,
    pub monitor: MonitorOptions,
    /// The maintenance feed's store (`sqlite:PATH`, a path, `postgres://…`): every alert,
    /// withdrawal and section verdict written there before run.mcap (contract §5).
    pub feed: Option<String>,
    /// Ceiling of what one length declared in the bag may bring into memory at once
    /// ([`ingest::DEFAULT_MAX_RECORD_BYTES`] unless the user says otherwise).
    pub max_record_bytes: u64,
}

/// What a replay produced (the monitor's final state and the run's lines).
#[derive(Debug, Default)]
pub struct ReplayOutcome {
    pub sections: Vec<SectionRecord>,
    pub alerts: Vec<CorrugationAlert>,
    /// Alerts withdrawn during the run (level none), in order.
    pub withdrawals: Vec<CorrugationAlert>,
    pub signatures: Vec<Signature>,
    /// Input damage reported while reading (exit 3 when non-empty).
    pub input_errors: Vec<String>,
    pub warnings: Vec<String>,
    pub messages_read: u64,
    /// First and last receive (log) time of the inputs read (ns).
    pub receive_span_ns: Option<(u64, u64)>,
    /// The spectra of the run, reduced for the report's plots.
    pub spectra: crate::report::SpectrumStore,
}

/// Items per batch sent from the reading thread.
const READ_BATCH: usize = 32;
/// Messages per batch sent to the recorder thread (a wake-up per message cost more than
/// copying it).
const REC_BATCH: usize = 64;

/// One item read from the bag (None: the end), with the reader's warnings raised while
/// reading it and the bytes read so far.
struct ReadItem {
    item: Option<ingest::Result<ingest::Received>>,
    warnings: Vec<String>,
    bytes_done: u64,
}

/// The reading thread and its channels.
struct Reading {
    /// What was read, in batches.
    items: mpsc::Receiver<Vec<ReadItem>>,
    /// The bag's size (bytes), once opened, or why it could not be opened.
    opened: mpsc::Receiver<ingest::Result<u64>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Reading {
    /// Opens `bag` and reads it on a new thread, up to eight batches ahead of the consumer.
    /// It starts before the configuration is parsed, so that the bag is opened and the first
    /// batches read meanwhile (a bad configuration still ends the run first).
    fn start(bag: PathBuf, topics: Topics, pool: BufferPool, max_record_bytes: u64) -> Reading {
        let (item_tx, items) = mpsc::sync_channel::<Vec<ReadItem>>(8);
        let (opened_tx, opened) = mpsc::channel();
        let thread = std::thread::spawn(move || {
            let mut reader = match ingest::open_bag(&bag, &topics) {
                Ok(r) => r,
                Err(e) => {
                    let _ = opened_tx.send(Err(e));
                    return;
                }
            };
            reader.set_max_record_bytes(max_record_bytes);
            reader.use_pool(pool);
            if opened_tx.send(Ok(reader.bytes_total())).is_err() {
                return;
            }
            let mut batch = Vec::with_capacity(READ_BATCH);
            loop {
                let item = reader.next_item();
                let end = item.is_none();
                batch.push(ReadItem {
                    item,
                    warnings: reader.take_warnings(),
                    bytes_done: reader.bytes_done(),
                });
                if end || batch.len() == READ_BATCH {
                    let full = std::mem::replace(&mut batch, Vec::with_capacity(READ_BATCH));
                    // The consumer gone (a bad configuration, say): stop.
                    if item_tx.send(full).is_err() || end {
                        break;
                    }
                }
            }
        });
        Reading {
            items,
            opened,
            thread: Some(thread),
        }
    }

    /// Waits for the bag to be opened: its size in bytes, or the error opening it.
    fn opened(&self) -> ingest::Result<u64> {
        // The thread ended without a word: it panicked; `join` tells.
        self.opened.recv().unwrap_or(Ok(0))
    }

    /// Waits for the thread to end (after the last batch); Err with a panic's payload.
    fn join(&mut self) -> std::thread::Result<()> {
        self.thread.take().map(|t| t.join()).unwrap_or(Ok(()))
    }
}

impl Drop for Reading {
    /// A run that ends early (a bad configuration) does not wait for the thread: with the
    /// batches' receiver gone, its next send fails and it returns.
    fn drop(&mut self) {
        drop(std::mem::replace(&mut self.items, mpsc::sync_channel(0).1));
        self.thread.take();
    }
}

/// What goes into run.mcap.
enum ToRecord {
    /// An input message as received.
    Input {
        accel: bool,
        topic: String,
        log_time_ns: u64,
        publish_time_ns: u64,
        raw: Vec<u8>,
    },
    Spectrum(Box<SectionSpectrum>),
    Plot(Box<SpectrumPlot>),
    Alert(Box<CorrugationAlert>),
    /// The standing alerts as GeoJSON, at the time of the alert that changed them.
    AlertsGeoJson(u64, GeoJson),
    Diagnostics(Box<DiagnosticArray>),
}

/// The recorder thread: writes what it is sent, gives the inputs' buffers back to the pool;
/// returns the recorder and the first error.
fn record_thread(
    mut rec: Recorder,
    rx: mpsc::Receiver<Vec<ToRecord>>,
    pool: BufferPool,
) -> (Recorder, Option<String>) {
    let accel_schema = <AccelChunk as crate::msg::RosMessage>::schema_text();
    let position_schema = <TrackPosition as crate::msg::RosMessage>::schema_text();
    let mut first_error: Option<String> = None;
    for batch in rx.iter() {
        for r in batch {
            let res = match r {
                ToRecord::Input {
                    accel,
                    topic,
                    log_time_ns,
                    publish_time_ns,
                    raw,
                } => {
                    let (type_name, schema) = if accel {
                        (
                            <AccelChunk as crate::msg::RosMessage>::TYPE_NAME,
                            &accel_schema,
                        )
                    } else {
                        (
                            <TrackPosition as crate::msg::RosMessage>::TYPE_NAME,
                            &position_schema,
                        )
                    };
                    let res = rec.write_raw(
                        &topic,
                        type_name,
                        schema,
                        log_time_ns,
                        publish_time_ns,
                        &raw,
                    );
                    pool.bytes().give(raw);
                    res
                }
                ToRecord::Spectrum(m) => {
                    let t = m.header.stamp.as_nanos();
                    rec.write(SPECTRA_TOPIC, t, t, &*m)
                }
                ToRecord::Plot(m) => {
                    let t = m.header.stamp.as_nanos();
                    rec.write(SPECTRUM_PLOT_TOPIC, t, t, &*m)
                }
                ToRecord::Alert(m) => {
                    let t = m.header.stamp.as_nanos();
                    rec.write(ALERTS_TOPIC, t, t, &*m)
                }
                ToRecord::AlertsGeoJson(t, m) => rec.write(ALERTS_GEOJSON_TOPIC, t, t, &m),
                ToRecord::Diagnostics(m) => {
                    let t = m.header.stamp.as_nanos();
                    rec.write(DIAGNOSTICS_TOPIC, t, t, &*m)
                }
            };
            if let Err(e) = res {
                first_error.get_or_insert(e.to_string());
            }
        }
    }
    (rec, first_error)
}

/// Runs the replay. Lines of warnings and input errors go to stderr as they happen.
pub fn replay(opts: &ReplayOptions) -> Result<ReplayOutcome, ReplayError> {
    let pool = BufferPool::new();
    let mut reading = Reading::start(
        opts.bag.clone(),
        opts.topics.clone(),
        pool.clone(),
        opts.max_record_bytes,
    );
    let libs = &opts.libs;
    let line = Line::load(&opts.line, libs)?;
    if opts.modes.is_some() {
        crate::modes::check_line(&line, &opts.line.display().to_string())?;
    }
    let bytes_total = match reading.opened() {
        Ok(n) => n,
        Err(e) => {
            // A damaged file (exit 3) still gets its (empty) outputs, as every other exit-3
            // run does: a consumer finds the files and the error line, not a missing directory.
            if e.is_damage() && std::fs::create_dir_all(&opts.out).is_ok() {
                for f in ["sections.jsonl", "alerts.jsonl"] {
                    let _ = std::fs::write(opts.out.join(f), "");
                }
            }
            return Err(ReplayError::Input(e));
        }
    };
    std::fs::create_dir_all(&opts.out)
        .map_err(|e| out_err(&opts.out, format!("cannot create output directory: {e}")))?;
    let line_modes = opts.modes.as_ref().map(|m| {
        let mut m = m.clone();
        m.progress = opts.progress;
        crate::modes::line_modes(&line, &m)
    });
    let mode_tables = line_modes
        .as_ref()
        .map(|lm| lm.judge_tables())
        .unwrap_or_default();
    let mcap_path = opts.out.join("run.mcap");
    let recorder = if opts.record {
        Some(
            Recorder::create(&mcap_path, crate::record::RUN_COMPRESSION)
                .map_err(|e| out_err(&mcap_path, e))?,
        )
    } else {
        None
    };
    let mut feed = match &opts.feed {
        Some(url) => Some(crate::feed::FeedSink::new(
            crate::feed::Store::open(url).map_err(|e| ReplayError::Output {
                path: "--feed".into(),
                message: e.to_string(),
            })?,
        )),
        None => None,
    };
    let mut feed_error: Option<String> = None;
    let bar = outputs::progress_bar(opts.progress, bytes_total);
    let throttle = std::cell::RefCell::new(throttle::Throttle::new(throttle::FIRST_OF_A_KIND));
    let print = |s: &str| {
        if let Some(line) = throttle.borrow_mut().admit(s) {
            bar.suspend(|| eprintln!("{line}"));
        }
    };

    let mut monitor = Monitor::new(MonitorSetup {
        line: line.clone(),
        analysis: libs.analysis.clone(),
        mode_tables,
        pool: pool.clone(),
        options: opts.monitor.clone(),
    });
    let mut outcome = ReplayOutcome::default();
    let mut rec_error: Option<String> = None;
    let mut workers = Workers::start(&libs.analysis.spectra);
    let (rec_tx, rec_rx) = mpsc::sync_channel::<Vec<ToRecord>>(16);
    let mut to_record: Vec<ToRecord> = Vec::with_capacity(REC_BATCH);
    let mut decided: Vec<ToRecord> = Vec::new();
    let recording = recorder.is_some();
    let mut standing = foxglove::StandingAlerts::new(&line);
    let mut recorder_back = None;
    std::thread::scope(|scope| {
        let rec_thread = recorder.map(|rec| {
            let pool = pool.clone();
            scope.spawn(move || record_thread(rec, rec_rx, pool))
        });
        // Hands out the monitor's jobs, takes the results in, sends the events to the sinks.
        let mut turn = |monitor: &mut Monitor,
                        workers: &mut Workers,
                        to_record: &mut Vec<ToRecord>,
                        outcome: &mut ReplayOutcome,
                        wait: bool| {
            workers.turn(monitor, wait);
            while let Some(ev) = monitor.poll_event() {
                // The feed's store first: nothing is published before it holds the event.
                if let Some(f) = feed.as_mut() {
                    let run = monitor.run_start_ns();
                    let r = match &ev {
                        Event::Alert(a) => f.alert(a, run).map(|_| ()),
                        Event::Section { record, revision } => f.section(record, *revision, run),
                        _ => Ok(()),
                    };
                    if let Err(e) = r {
                        if feed_error.is_none() {
                            print(&format!("error: feed: {e}"));
                        }
                        feed_error.get_or_insert(e.to_string());
                    }
                }
                match ev {
                    Event::Warning(w) => {
                        print(&format!("warning: {w}"));
                        outcome.warnings.push(w);
                    }
                    // Written after the inputs, in the order decided: where they would fall
                    // among the inputs depends on when the workers finished, and the file
                    // must not.
                    Event::Spectrum(m) => {
                        outcome.spectra.keep(&m);
                        if recording {
                            decided.push(ToRecord::Plot(Box::new(foxglove::spectrum_plot(&m))));
                            decided.push(ToRecord::Spectrum(m));
                        }
                    }
                    Event::Alert(a) if recording => {
                        if let Some(map) = standing.as_mut() {
                            let g = map.push(&a);
                            decided.push(ToRecord::AlertsGeoJson(a.header.stamp.as_nanos(), g));
                        }
                        decided.push(ToRecord::Alert(a));
                    }
                    _ => {}
                }
            }
            if to_record.len() >= REC_BATCH {
                let _ = rec_tx.send(std::mem::replace(to_record, Vec::with_capacity(REC_BATCH)));
            }
        };
        for batch in reading.items.iter() {
            let mut bytes_done = None;
            for read in batch {
                match read.item {
                    Some(Ok(r)) => {
                        outcome.messages_read += 1;
                        let t = r.log_time_ns;
                        outcome.receive_span_ns = Some(match outcome.receive_span_ns {
                            Some((a, b)) => (a.min(t), b.max(t)),
                            None => (t, t),
                        });
                        let accel = matches!(r.frame, Frame::Accel(_));
                        let input = match r.frame {
                            Frame::Accel(c) => Input::Accel(c),
                            Frame::Position(p) => Input::Position(p),
                        };
                        if recording {
                            to_record.push(ToRecord::Input {
                                accel,
                                topic: r.topic,
                                log_time_ns: r.log_time_ns,
                                publish_time_ns: r.publish_time_ns,
                                raw: r.raw,
                            });
                        } else {
                            pool.bytes().give(r.raw);
                        }
                        monitor.push(r.log_time_ns, input);
                    }
                    Some(Err(e)) => {
                        let line = e.to_string();
                        print(&format!("error: {line}"));
                        outcome.input_errors.push(line);
                    }
                    None => {}
                }
                for w in read.warnings {
                    print(&format!("warning: {w}"));
                    outcome.warnings.push(w);
                }
                bytes_done = Some(read.bytes_done);
            }
            turn(
                &mut monitor,
                &mut workers,
                &mut to_record,
                &mut outcome,
                false,
            );
            // Once per batch (the bar takes a lock and the time per update).
            if let Some(b) = bytes_done {
                bar.set_position(b);
            }
        }
        if let Err(panic) = reading.join() {
            let line = format!(
                "{}: internal error while reading ({}); reading stopped there",
                opts.bag.display(),
                crate::monitor::analysis::panic_text(&*panic)
            );
            print(&format!("error: {line}"));
            outcome.input_errors.push(line);
        }
        monitor.finish();
        while !monitor.is_idle() {
            turn(
                &mut monitor,
                &mut workers,
                &mut to_record,
                &mut outcome,
                true,
            );
        }
        turn(
            &mut monitor,
            &mut workers,
            &mut to_record,
            &mut outcome,
            false,
        );
        if recording {
            let counts = RunCounts {
                messages_read: outcome.messages_read,
                input_errors: outcome.input_errors.len(),
                ..monitor.counts()
            };
            let diag = crate::monitor::judging::diagnostics(
                &line,
                "corrmon: replay",
                &counts,
                monitor.last_receive_ns(),
            );
            to_record.append(&mut decided);
            to_record.push(ToRecord::Diagnostics(Box::new(diag)));
            let _ = rec_tx.send(std::mem::take(&mut to_record));
        }
        drop(rec_tx);
        if let Some(h) = rec_thread {
            match h.join() {
                Ok((rec, err)) => {
                    recorder_back = Some(rec);
                    if let Some(e) = err {
                        rec_error.get_or_insert(e);
                    }
                }
                Err(_) => {
                    rec_error.get_or_insert("the recorder stopped".into());
                }
            }
        }
    });
    bar.finish_and_clear();
    for line in throttle.borrow().summary() {
        eprintln!("{line}");
    }
    outcome.sections = monitor.records();
    outcome.alerts = monitor.alerts();
    outcome.withdrawals = monitor.withdrawals().to_vec();
    outcome.signatures = monitor.signatures();
    if let Some(rec) = recorder_back {
        if let Err(e) = rec.finish() {
            rec_error.get_or_insert(e.to_string());
        }
    }
    if let Some(e) = rec_error {
        return Err(out_err(&mcap_path, e));
    }
    outputs::write_all(opts, &line, line_modes.as_ref(), &outcome)?;
    if let (Some(e), Some(url)) = (feed_error, &opts.feed) {
        return Err(out_err(
            std::path::Path::new(url),
            format!("feed store: {e}"),
        ));
    }
    Ok(outcome)
}
