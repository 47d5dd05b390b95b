//! The replay pipeline: bag -> passages -> spectra -> vehicle signatures -> verdicts ->
//! `sections.jsonl`, `alerts.jsonl`, `run.mcap` (inputs and outputs), `report.md` and a
//! summary table.
//!
//! Role: driver (the only module besides `main` that does file I/O for outputs). The stages it
//! calls are the same the live node uses; vehicle signatures need the whole run, so replay
//! judges after the last message (the node judges with what it has learned so far).

use crate::config::{ConfigError, Libraries, Line, Rail};
use crate::ingest::{self, Frame, IngestError, Topics};
use crate::judge::signatures::{self, Observation, Signature, SignatureSet};
use crate::judge::{self, JudgeInput, Level, Verdict};
use crate::msg::{
    self, AccelChunk, CorrugationAlert, DiagnosticArray, DiagnosticStatus, Header, KeyValue,
    RosMessage, SectionSpectrum, Time, TrackPosition,
};
use crate::record::Recorder;
use crate::section::{Assembler, AssemblerOptions, Location, Passage};
use crate::spectra::{Analyser, DominantPeak, PassageSpectra, PeakKind};
use serde::Serialize;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Output topic of per-section spectra.
pub const SPECTRA_TOPIC: &str = "/corrmon/section_spectra";
/// Output topic of alerts (contract §2).
pub const ALERTS_TOPIC: &str = "/corrmon/alerts";
/// Diagnostics topic (contract §2).
pub const DIAGNOSTICS_TOPIC: &str = "/diagnostics";

/// Errors of a replay, classified for exit codes.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// Bad arguments or configuration (exit 2).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// Input unreadable (exit 3), or not a bag at all / missing (exit 2).
    #[error("{0}")]
    Input(IngestError),
    /// Output cannot be written (exit 2: the --out argument is unusable).
    #[error("{path}: {message}")]
    Output { path: String, message: String },
}

impl ReplayError {
    pub fn exit_code(&self) -> i32 {
        match self {
            ReplayError::Config(_) | ReplayError::Output { .. } => 2,
            ReplayError::Input(e) if e.is_damage() => 3,
            ReplayError::Input(_) => 2,
        }
    }
}

fn out_err(path: &Path, e: impl std::fmt::Display) -> ReplayError {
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
    pub config_dir: Option<PathBuf>,
    pub topics: Topics,
    /// Show a progress bar on stderr (hidden anyway when stderr is not a terminal).
    pub progress: bool,
    /// Write run.mcap (benchmarks may switch it off).
    pub record: bool,
    /// Mode tables of the line's sections (FE eigen-solver): computed or loaded from the
    /// cache at start and matched by the judge; None switches mode matching off.
    pub modes: Option<crate::modes::ModesOptions>,
}

/// The message of a caught panic.
fn panic_text(panic: &(dyn std::any::Any + Send)) -> String {
    panic
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| panic.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "no message".into())
}

/// Nice increment of the analysis workers (see [`lower_priority`]).
const WORKER_NICE: i32 = 5;

/// Lowers the calling thread's scheduling priority by `inc` nice steps (Linux: nice values
/// are per thread). The analysis workers run below the reading, assembling and recording
/// threads: those feed everything else and keep the input flowing (on a live node, the DDS
/// samples), while analysis can lag and catch up; on a busy machine the workers get what the
/// pipeline's head leaves. Best effort: where the priority cannot be changed, nothing changes.
fn lower_priority(inc: i32) {
    #[cfg(target_os = "linux")]
    // SAFETY: plain system calls on the calling thread (gettid cannot fail; setpriority's
    // failure is ignored).
    unsafe {
        let tid = libc::gettid() as libc::id_t;
        *libc::__errno_location() = 0;
        let now = libc::getpriority(libc::PRIO_PROCESS, tid);
        if *libc::__errno_location() == 0 {
            let _ = libc::setpriority(libc::PRIO_PROCESS, tid, (now + inc).min(19));
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = inc;
}

/// Messages per batch sent to the recorder thread.
const REC_BATCH: usize = 64;

/// Items per batch sent from the reading thread.
const READ_BATCH: usize = 32;

/// How long (log time, ns) a finished axle-box passage waits for the passages of the other
/// sensors of its wheelset through the same section, to be analysed with them
/// ([`Analyser::analyse_many`]: sampled together, they are resampled together). Their chunks
/// arrive interleaved, so the last one ends within a chunk's duration; the results are the
/// same whether they meet or not.
const SIBLING_WAIT_NS: u64 = 1_000_000_000;

/// What makes passages siblings: one passage of one section seen by axle-box sensors of one
/// wheelset, over the same interval.
type SiblingKey = (usize, u32, u16, u64, u64);

fn sibling_key(p: &Passage) -> Option<SiblingKey> {
    (p.sensor.location == Location::AxleBox).then(|| {
        (
            p.section_idx,
            p.passage_idx,
            p.sensor.wheelset,
            p.t_start.to_bits(),
            p.t_end.to_bits(),
        )
    })
}

/// Finished passages on their way to the analysis workers: axle-box passages wait (up to
/// [`SIBLING_WAIT_NS`] of log time) for their siblings and go as one item.
struct Dispatch {
    tx: std::sync::mpsc::Sender<Vec<Passage>>,
    waiting: Vec<(SiblingKey, u64, Vec<Passage>)>,
}

impl Dispatch {
    fn push(&mut self, p: Passage) {
        let Some(key) = sibling_key(&p) else {
            let _ = self.tx.send(vec![p]);
            return;
        };
        match self.waiting.iter_mut().find(|(k, _, _)| *k == key) {
            Some((_, _, group)) => group.push(p),
            None => {
                let due = p.decided_log_time_ns.saturating_add(SIBLING_WAIT_NS);
                self.waiting.push((key, due, vec![p]));
            }
        }
    }

    /// Sends the groups whose wait is over at log time `now_ns` (all with `u64::MAX`).
    fn release(&mut self, now_ns: u64) {
        let mut i = 0;
        while i < self.waiting.len() {
            if self.waiting[i].1 <= now_ns {
                let (_, _, group) = self.waiting.remove(i);
                let _ = self.tx.send(group);
            } else {
                i += 1;
            }
        }
    }
}

/// The reading thread ([`replay`]) and its channels.
struct Reading {
    /// What was read, in batches.
    items: std::sync::mpsc::Receiver<Vec<ReadItem>>,
    /// Consumed messages' raw buffers, back to the reader.
    raw_back: std::sync::mpsc::Sender<Vec<Vec<u8>>>,
    /// The bag's size (bytes), once opened, or why it could not be opened.
    opened: std::sync::mpsc::Receiver<ingest::Result<u64>>,
    /// The reading thread, then the decoding one.
    threads: Vec<std::thread::JoinHandle<()>>,
}

impl Reading {
    /// Opens `bag` and reads it on a new thread, a few batches ahead of the consumer (two
    /// channels of 8); the messages' CDR is decoded on a second thread between the two:
    /// reading is the pipeline's longest stage, and at the start, until the first passage is
    /// complete, the only busy one. A message whose CDR does not decode is then reported in
    /// its log-time place among the messages, not as soon as it is read (which can move its
    /// error line relative to other input errors and warnings).
    fn start(bag: PathBuf, topics: ingest::Topics) -> Reading {
        let (item_tx, undecoded) = std::sync::mpsc::sync_channel::<Vec<ReadItem>>(8);
        let (decoded_tx, items) = std::sync::mpsc::sync_channel::<Vec<ReadItem>>(8);
        let (raw_back, raw_rx) = std::sync::mpsc::channel::<Vec<Vec<u8>>>();
        let (opened_tx, opened) = std::sync::mpsc::channel();
        let thread = std::thread::spawn(move || {
            let mut reader = match ingest::open_bag(&bag, &topics) {
                Ok(r) => r,
                Err(e) => {
                    let _ = opened_tx.send(Err(e));
                    return;
                }
            };
            if opened_tx.send(Ok(reader.bytes_total())).is_err() {
                return;
            }
            reader.defer_decoding(true);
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
                    for raw in raw_rx.try_iter().flatten() {
                        reader.recycle_raw(raw);
                    }
                    let full = std::mem::replace(&mut batch, Vec::with_capacity(READ_BATCH));
                    // The consumer gone (a bad configuration, say): stop.
                    if item_tx.send(full).is_err() || end {
                        break;
                    }
                }
            }
        });
        let decoding = std::thread::spawn(move || {
            for mut batch in undecoded {
                for read in &mut batch {
                    if let Some(Ok(r)) = &mut read.item {
                        if let Err(e) = r.decode_deferred() {
                            read.item = Some(Err(e));
                        }
                    }
                }
                if decoded_tx.send(batch).is_err() {
                    break;
                }
            }
        });
        Reading {
            items,
            raw_back,
            opened,
            threads: vec![thread, decoding],
        }
    }

    /// Waits for the bag to be opened: its size in bytes, or the error opening it.
    fn opened(&self) -> ingest::Result<u64> {
        match self.opened.recv() {
            Ok(r) => r,
            // The thread ended without a word: it panicked; `join` tells.
            Err(_) => Ok(0),
        }
    }

    /// Waits for the threads to end (after the last batch); Err with the payload of the
    /// first panic.
    fn join(&mut self) -> std::thread::Result<()> {
        let mut r = Ok(());
        for t in self.threads.drain(..) {
            let j = t.join();
            if r.is_ok() {
                r = j;
            }
        }
        r
    }
}

impl Drop for Reading {
    /// A run that ends early (a bad configuration) does not wait for the threads: with the
    /// batches' receiver gone, their next send fails and they return (the reading thread
    /// only when it next has a batch: a bag with nothing on the input topics is read to its
    /// end first).
    fn drop(&mut self) {
        drop(std::mem::replace(
            &mut self.items,
            std::sync::mpsc::sync_channel(0).1,
        ));
        self.threads.clear();
    }
}

/// One item read from the bag (None: the end), with the reader's warnings raised while
/// reading it and the bytes read so far.
struct ReadItem {
    item: Option<ingest::Result<ingest::Received>>,
    warnings: Vec<String>,
    bytes_done: u64,
}

/// A received message on its way into run.mcap.
struct ToRecord {
    accel: bool,
    topic: String,
    log_time_ns: u64,
    publish_time_ns: u64,
    raw: Vec<u8>,
}

/// One analysed (passage, sensor).
struct Analysed {
    /// The passage without its samples (given back to the assembler's pool once analysed, so
    /// the passages still to come reuse their memory) and without its chainage track (freed).
    passage: Passage,
    samples_used: usize,
    rail: Rail,
    result: Result<PassageSpectra, String>,
}

/// One line of `sections.jsonl`.
#[derive(Debug, Clone, Serialize)]
pub struct SectionRecord {
    pub line_id: String,
    pub section_id: String,
    pub passage: u32,
    pub rail: Rail,
    pub sensor_id: String,
    pub location: &'static str,
    pub wheelset: u16,
    pub chainage_start_m: f64,
    pub chainage_end_m: f64,
    pub radius_m: Option<f64>,
    pub track_form: String,
    pub traction: crate::config::Traction,
    pub t_start_s: f64,
    pub t_end_s: f64,
    pub speed_mps: f64,
    pub samples_used: usize,
    pub complete: bool,
    pub issues: Vec<String>,
    pub peaks: Vec<PeakRecord>,
    pub vehicle_signatures: Vec<PeakRecord>,
    pub roughness: Vec<crate::spectra::RoughnessBand>,
    pub roughness_excess_db: Option<f64>,
    pub matched_mode: Option<judge::MatchedMode>,
    pub level: Level,
    pub risk_score: f64,
    /// The peak the level rests on (the strongest that is neither a vehicle signature nor
    /// cross-talk from the other rail); null when none.
    pub dominant: Option<PeakRecord>,
    pub summary: String,
    pub error: Option<String>,
}

/// A peak as written to `sections.jsonl`.
#[derive(Debug, Clone, Serialize)]
pub struct PeakRecord {
    pub frequency_hz: f64,
    pub wavelength_mm: f64,
    pub psd_db: f64,
    pub prominence_db: f64,
    pub kind: PeakKind,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub signature: Option<signatures::SignatureKind>,
}

/// What a replay produced.
#[derive(Debug, Default)]
pub struct ReplayOutcome {
    pub sections: Vec<SectionRecord>,
    pub alerts: Vec<CorrugationAlert>,
    pub signatures: Vec<Signature>,
    /// Input damage reported while reading (exit 3 when non-empty).
    pub input_errors: Vec<String>,
    pub warnings: Vec<String>,
    pub messages_read: u64,
}

/// Runs the replay. Lines of warnings and input errors go to stderr as they happen.
pub fn replay(opts: &ReplayOptions) -> Result<ReplayOutcome, ReplayError> {
    // Reading (file, decompression, CRC checks, CDR decoding) runs on a thread of its own,
    // ahead of assembly: it is the longest stage, and the others wait for it. It starts at
    // once, so that the bag is opened and the first batches read while the configuration is
    // parsed (a bad configuration still ends the run first, without waiting for the thread).
    // Items come in batches, each with the reader's warnings raised while producing it (the
    // order of lines is that of a single-threaded read, but for undecodable messages: see
    // `Reading::start`); the consumed messages' raw buffers go back.
    let mut reading = Reading::start(opts.bag.clone(), opts.topics.clone());
    let libs = match &opts.config_dir {
        Some(d) => Libraries::load_dir(d)?,
        None => Libraries::builtin()?,
    };
    let line = Line::load(&opts.line, &libs)?;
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
    let mut outputs = vec!["sections.jsonl", "alerts.jsonl", "report.md"];
    if opts.record {
        outputs.push("run.mcap");
    }
    if opts.modes.is_some() {
        outputs.push("modes.json");
    }
    let _retired = Retired::start(&opts.out, &outputs);
    let line_modes = opts.modes.as_ref().map(|m| {
        let mut m = m.clone();
        m.progress = opts.progress;
        crate::modes::line_modes(&line, &m)
    });
    let mode_tables: Vec<Option<judge::ModeTable>> = line_modes
        .as_ref()
        .map(|lm| lm.judge_tables())
        .unwrap_or_else(|| vec![None; line.sections.len()]);
    let mcap_path = opts.out.join("run.mcap");
    let mut recorder = if opts.record {
        Some(
            Recorder::create(&mcap_path, crate::record::RUN_COMPRESSION)
                .map_err(|e| out_err(&mcap_path, e))?,
        )
    } else {
        None
    };

    let bar = if opts.progress {
        let b = indicatif::ProgressBar::new(bytes_total);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} replay [{bar:40}] {bytes}/{total_bytes} {bytes_per_sec} eta {eta}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let print = |bar: &indicatif::ProgressBar, s: &str| bar.suspend(|| eprintln!("{s}"));

    let mut outcome = ReplayOutcome::default();
    let mut assembler = Assembler::new(line.clone(), AssemblerOptions::default());
    assembler.defer_materialisation(true);
    let analysis = &libs.analysis;
    let accel_schema = AccelChunk::schema_text();
    let position_schema = TrackPosition::schema_text();
    let mut rec_error: Option<String> = None;
    // Three stages run concurrently: this thread reads and assembles; a recorder thread copies
    // the inputs into run.mcap; analysis workers compute the spectra of finished passages.
    let n_workers = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .clamp(1, 4);
    let (pass_tx, pass_rx) = std::sync::mpsc::channel::<Vec<Passage>>();
    let mut dispatch = Dispatch {
        tx: pass_tx,
        waiting: Vec::new(),
    };
    let pass_rx = std::sync::Mutex::new(pass_rx);
    // Messages go to the recorder in batches (a wake-up per message cost more than copying it).
    let (rec_tx, rec_rx) = std::sync::mpsc::sync_channel::<Vec<ToRecord>>(16);
    // The recorded batches come back, so their buffers serve the messages to come (freed on
    // the recorder's thread, the reader would fault in fresh memory for every message).
    let (back_tx, back_rx) = std::sync::mpsc::channel::<Vec<ToRecord>>();
    let mut rec_batch: Vec<ToRecord> = Vec::with_capacity(REC_BATCH);
    let mut analysed: Vec<Analysed> = Vec::new();
    let mut analysis_warnings: Vec<String> = Vec::new();
    std::thread::scope(|scope| {
        let rec_thread = recorder.take().map(|mut rec| {
            let (accel_schema, position_schema) = (&accel_schema, &position_schema);
            scope.spawn(move || {
                let mut first_error: Option<String> = None;
                for batch in rec_rx.iter() {
                    for r in &batch {
                        let (type_name, schema) = if r.accel {
                            (AccelChunk::TYPE_NAME, accel_schema)
                        } else {
                            (TrackPosition::TYPE_NAME, position_schema)
                        };
                        if let Err(e) = rec.write_raw(
                            &r.topic,
                            type_name,
                            schema,
                            r.log_time_ns,
                            r.publish_time_ns,
                            &r.raw,
                        ) {
                            first_error.get_or_insert(e.to_string());
                        }
                    }
                    let _ = back_tx.send(batch);
                }
                (rec, first_error)
            })
        });
        let workers: Vec<_> = (0..n_workers)
            .map(|_| {
                let (pass_rx, line) = (&pass_rx, &line);
                let pool = assembler.sample_pool();
                scope.spawn(move || {
                    lower_priority(WORKER_NICE);
                    let mut analyser = Analyser::new();
                    // While the reader gets to the end of the first section (the workers have
                    // nothing else to do then).
                    analyser.prepare(&analysis.spectra);
                    let mut out = Vec::new();
                    let mut warnings = Vec::new();
                    loop {
                        let next = pass_rx.lock().map(|rx| rx.recv());
                        let Ok(Ok(mut group)) = next else { break };
                        let Some(first) = group.first() else { continue };
                        let section = &line.sections[first.section_idx];
                        // Wheel-flat combs are looked for on axle-box sensors (the wheel above
                        // them).
                        let circumference = (first.sensor.location == Location::AxleBox)
                            .then(|| line.vehicle.wheel_circumference_m());
                        // Wayside sensors: segments no longer than the bogie wheelbase.
                        let cap = (first.sensor.location == Location::Rail)
                            .then(|| crate::spectra::rail_segment_cap_m(&line.vehicle))
                            .flatten();
                        let settings = (&analysis.spectra, &analysis.roughness_limit[..]);
                        // A bug in the analysis of one passage must not take the others
                        // with it: the passage is reported as not analysed.
                        let one = |analyser: &mut Analyser, p: &Passage| {
                            let run = std::panic::AssertUnwindSafe(|| {
                                analyser.analyse(p, settings.0, settings.1, circumference, cap)
                            });
                            match std::panic::catch_unwind(run) {
                                Ok(r) => r.map_err(|e| e.to_string()),
                                Err(panic) => {
                                    *analyser = Analyser::new();
                                    Err(format!(
                                        "internal error in the analysis ({}); passage skipped",
                                        panic_text(&*panic)
                                    ))
                                }
                            }
                        };
                        // The samples are copied and the track densified here, not on the
                        // reading thread; passage by passage, so that a failure loses only its
                        // own.
                        let mut results: Vec<Option<Result<_, String>>> = group
                            .iter_mut()
                            .map(|p| {
                                let run = std::panic::AssertUnwindSafe(|| p.materialise());
                                std::panic::catch_unwind(run).err().map(|panic| {
                                    Err(format!(
                                        "internal error in the analysis ({}); passage skipped",
                                        panic_text(&*panic)
                                    ))
                                })
                            })
                            .collect();
                        let ready: Vec<usize> =
                            (0..group.len()).filter(|&i| results[i].is_none()).collect();
                        if let [i] = ready[..] {
                            results[i] = Some(one(&mut analyser, &group[i]));
                        } else if ready.len() > 1 {
                            let refs: Vec<&Passage> = ready.iter().map(|&i| &group[i]).collect();
                            let run = std::panic::AssertUnwindSafe(|| {
                                analyser.analyse_many(
                                    &refs,
                                    settings.0,
                                    settings.1,
                                    circumference,
                                    cap,
                                )
                            });
                            let rs: Vec<Result<_, String>> = match std::panic::catch_unwind(run) {
                                Ok(rs) => rs
                                    .into_iter()
                                    .map(|r| r.map_err(|e| e.to_string()))
                                    .collect(),
                                // One by one, so that only the passage at fault is lost.
                                Err(_) => {
                                    analyser = Analyser::new();
                                    refs.iter().map(|p| one(&mut analyser, p)).collect()
                                }
                            };
                            for (&i, r) in ready.iter().zip(rs) {
                                results[i] = Some(r);
                            }
                        }
                        let results = results
                            .into_iter()
                            .map(|r| r.unwrap_or_else(|| Err("not analysed".to_string())));
                        for (mut p, result) in group.into_iter().zip(results) {
                            let rail = section.rail_for_side(p.sensor.side);
                            if let Err(e) = &result {
                                warnings.push(format!(
                                    "section {} passage {} sensor {}: not analysed: {e}",
                                    section.id, p.passage_idx, p.sensor.sensor_id
                                ));
                            }
                            // The sample buffers go back to the assembler for the passages to
                            // come.
                            let samples_used = p.samples_used();
                            pool.give(&mut p);
                            out.push(Analysed {
                                passage: p,
                                samples_used,
                                rail,
                                result,
                            });
                        }
                    }
                    (out, warnings)
                })
            })
            .collect();
        let (item_rx, raw_tx) = (&reading.items, &reading.raw_back);
        let mut spare_raw: Vec<Vec<u8>> = Vec::with_capacity(REC_BATCH);
        for batch in item_rx.iter() {
            let mut bytes_done = None;
            for read in batch {
                match read.item {
                    Some(Ok(r)) => {
                        outcome.messages_read += 1;
                        let accel = matches!(r.frame, Frame::Accel(_));
                        let done = match r.frame {
                            Frame::Accel(c) => assembler.push_accel_owned(r.log_time_ns, c),
                            Frame::Position(p) => assembler.push_position(r.log_time_ns, &p),
                        };
                        for p in done {
                            dispatch.push(p);
                        }
                        dispatch.release(r.log_time_ns);
                        if rec_thread.is_some() {
                            rec_batch.push(ToRecord {
                                accel,
                                topic: r.topic,
                                log_time_ns: r.log_time_ns,
                                publish_time_ns: r.publish_time_ns,
                                raw: r.raw,
                            });
                            if rec_batch.len() == REC_BATCH {
                                // An empty batch from those that came back, else a new one.
                                let mut next = Vec::with_capacity(REC_BATCH);
                                for mut done in back_rx.try_iter() {
                                    spare_raw.extend(done.drain(..).map(|r| r.raw));
                                    next = done;
                                }
                                let full = std::mem::replace(&mut rec_batch, next);
                                let _ = rec_tx.send(full);
                            }
                        } else {
                            spare_raw.push(r.raw);
                        }
                        if spare_raw.len() >= REC_BATCH {
                            let _ = raw_tx.send(std::mem::take(&mut spare_raw));
                        }
                    }
                    Some(Err(e)) => {
                        let line = e.to_string();
                        print(&bar, &format!("error: {line}"));
                        outcome.input_errors.push(line);
                    }
                    None => {}
                }
                for w in read.warnings.into_iter().chain(assembler.take_warnings()) {
                    print(&bar, &format!("warning: {w}"));
                    outcome.warnings.push(w);
                }
                bytes_done = Some(read.bytes_done);
            }
            // Once per batch (the bar takes a lock and the time per update).
            if let Some(b) = bytes_done {
                bar.set_position(b);
            }
        }
        if let Err(panic) = reading.join() {
            let line = format!(
                "{}: internal error while reading ({}); reading stopped there",
                opts.bag.display(),
                panic_text(&*panic)
            );
            print(&bar, &format!("error: {line}"));
            outcome.input_errors.push(line);
        }
        for p in assembler.finish() {
            dispatch.push(p);
        }
        dispatch.release(u64::MAX);
        for w in assembler.take_warnings() {
            print(&bar, &format!("warning: {w}"));
            outcome.warnings.push(w);
        }
        drop(dispatch);
        if !rec_batch.is_empty() {
            let _ = rec_tx.send(std::mem::take(&mut rec_batch));
        }
        drop(rec_tx);
        for w in workers {
            match w.join() {
                Ok((out, warnings)) => {
                    analysed.extend(out);
                    analysis_warnings.extend(warnings);
                }
                Err(panic) => analysis_warnings.push(format!(
                    "an analysis worker stopped ({}); the passages it had analysed are missing",
                    panic_text(&*panic)
                )),
            }
        }
        if let Some(h) = rec_thread {
            if let Ok((rec, err)) = h.join() {
                recorder = Some(rec);
                if let Some(e) = err {
                    rec_error.get_or_insert(e);
                }
            }
        }
    });
    bar.finish_and_clear();
    // Workers finish in any order: restore the order of the run.
    analysed.sort_by(|a, b| {
        (
            a.passage.decided_log_time_ns,
            a.passage.section_idx,
            &a.passage.sensor.sensor_id,
            a.passage.passage_idx,
        )
            .cmp(&(
                b.passage.decided_log_time_ns,
                b.passage.section_idx,
                &b.passage.sensor.sensor_id,
                b.passage.passage_idx,
            ))
    });
    analysis_warnings.sort();
    for w in analysis_warnings {
        print(&bar, &format!("warning: {w}"));
        outcome.warnings.push(w);
    }

    // Vehicle signatures over the whole run, then judgement.
    let observations: Vec<Observation> = analysed
        .iter()
        .filter_map(|a| {
            let s = a.result.as_ref().ok()?;
            (a.passage.sensor.location == Location::AxleBox).then(|| Observation {
                sensor_id: a.passage.sensor.sensor_id.clone(),
                section_idx: a.passage.section_idx,
                peaks: s
                    .peaks
                    .iter()
                    .map(|p| (p.distance_wavelength_mm.unwrap_or(p.wavelength_mm), p.kind))
                    .collect(),
            })
        })
        .collect();
    let sigs = signatures::learn(&observations, &line.vehicle, &analysis.signatures);
    for a in &mut analysed {
        if let Ok(s) = &mut a.result {
            let before = s.peaks.clone();
            for p in &mut s.peaks {
                if sigs.explains(&a.passage.sensor.sensor_id, p, &before, &s.speeds) {
                    p.kind = PeakKind::VehicleSignature;
                }
            }
        }
    }
    let run_start_ns = assembler.reference_time_ns().unwrap_or(0);
    let records = judge_all(&line, &analysed, &sigs, &libs, &mode_tables);
    outcome.alerts = build_alerts(&line, &analysed, &records, run_start_ns);
    outcome.sections = records;
    outcome.signatures = sigs.signatures.clone();

    // Outputs.
    if let Some(rec) = recorder.as_mut() {
        for (a, r) in analysed.iter().zip(&outcome.sections) {
            let msg = spectrum_msg(&line, a, r, run_start_ns);
            let t = a.passage.decided_log_time_ns;
            if let Err(e) = rec.write(SPECTRA_TOPIC, t, msg.header.stamp.as_nanos(), &msg) {
                rec_error.get_or_insert(e.to_string());
            }
        }
        for al in &outcome.alerts {
            let t = al.header.stamp.as_nanos();
            if let Err(e) = rec.write(ALERTS_TOPIC, t, t, al) {
                rec_error.get_or_insert(e.to_string());
            }
        }
        let diag = diagnostics(
            &line,
            &outcome,
            analysed
                .last()
                .map(|a| a.passage.decided_log_time_ns)
                .unwrap_or(run_start_ns),
        );
        let t = diag.header.stamp.as_nanos();
        if let Err(e) = rec.write(DIAGNOSTICS_TOPIC, t, t, &diag) {
            rec_error.get_or_insert(e.to_string());
        }
    }
    if let Some(rec) = recorder.take() {
        if let Err(e) = rec.finish() {
            rec_error.get_or_insert(e.to_string());
        }
    }
    if let Some(e) = rec_error {
        return Err(out_err(&mcap_path, e));
    }
    write_jsonl(&opts.out.join("sections.jsonl"), &outcome.sections)?;
    if let Some(lm) = &line_modes {
        let mp = opts.out.join("modes.json");
        let text = serde_json::to_string_pretty(&crate::modes::to_json(lm))
            .map_err(|e| out_err(&mp, e))?;
        std::fs::write(&mp, text).map_err(|e| out_err(&mp, e))?;
    }
    let alerts_json: Vec<serde_json::Value> = outcome.alerts.iter().map(alert_json).collect();
    write_jsonl(&opts.out.join("alerts.jsonl"), &alerts_json)?;
    let report = report_text(&line, opts, &outcome);
    let rp = opts.out.join("report.md");
    std::fs::write(&rp, report).map_err(|e| out_err(&rp, e))?;
    Ok(outcome)
}

fn judge_all(
    line: &Line,
    analysed: &[Analysed],
    sigs: &SignatureSet,
    libs: &Libraries,
    mode_tables: &[Option<judge::ModeTable>],
) -> Vec<SectionRecord> {
    let by_key: BTreeMap<(usize, u32, u16, u8, crate::config::Side), usize> = analysed
        .iter()
        .enumerate()
        .filter(|(_, a)| a.passage.sensor.location == Location::AxleBox)
        .map(|(i, a)| {
            (
                (
                    a.passage.section_idx,
                    a.passage.passage_idx,
                    a.passage.sensor.wheelset,
                    a.passage.sensor.axis,
                    a.passage.sensor.side,
                ),
                i,
            )
        })
        .collect();
    analysed
        .iter()
        .map(|a| {
            let p = &a.passage;
            let section = &line.sections[p.section_idx];
            let other_side = match p.sensor.side {
                crate::config::Side::Left => crate::config::Side::Right,
                crate::config::Side::Right => crate::config::Side::Left,
            };
            let other = (p.sensor.location == Location::AxleBox)
                .then(|| {
                    by_key.get(&(
                        p.section_idx,
                        p.passage_idx,
                        p.sensor.wheelset,
                        p.sensor.axis,
                        other_side,
                    ))
                })
                .flatten()
                .and_then(|&i| analysed[i].result.as_ref().ok());
            let (verdict, spectra, error) = match &a.result {
                Ok(s) => {
                    let input = JudgeInput {
                        rail: a.rail,
                        peaks: &s.peaks,
                        roughness_excess_db: s.roughness_excess_db,
                        other_rail_peaks: other.map(|o| o.peaks.as_slice()),
                        complete: p.complete,
                        speed_mps: s.speed_mps,
                    };
                    (
                        judge::judge(
                            &input,
                            mode_tables.get(p.section_idx).and_then(|t| t.as_ref()),
                            &libs.analysis.judge,
                        ),
                        Some(s),
                        None,
                    )
                }
                Err(e) => (
                    Verdict {
                        level: Level::None,
                        risk_score: 0.0,
                        dominant: None,
                        matched_mode: None,
                        crosstalk: vec![],
                        summary: format!("{} rail: not analysed ({e})", a.rail),
                    },
                    None,
                    Some(e.clone()),
                ),
            };
            let peak_rec = |q: &DominantPeak| PeakRecord {
                frequency_hz: q.frequency_hz,
                wavelength_mm: q.wavelength_mm,
                psd_db: q.psd_db,
                prominence_db: q.prominence_db,
                kind: q.kind,
                signature: (q.kind == PeakKind::VehicleSignature)
                    .then(|| {
                        sigs.matching(&p.sensor.sensor_id, q.wavelength_mm)
                            .map(|s| s.kind)
                    })
                    .flatten(),
            };
            let (peaks, vehicle_signatures) = match spectra {
                Some(s) => (
                    s.peaks
                        .iter()
                        .filter(|q| q.kind != PeakKind::VehicleSignature)
                        .map(peak_rec)
                        .collect(),
                    s.peaks
                        .iter()
                        .filter(|q| q.kind == PeakKind::VehicleSignature)
                        .map(peak_rec)
                        .collect(),
                ),
                None => (vec![], vec![]),
            };
            let (c0, c1) = chainage_span(line, p);
            SectionRecord {
                line_id: line.line_id.clone(),
                section_id: section.id.clone(),
                passage: p.passage_idx,
                rail: a.rail,
                sensor_id: p.sensor.sensor_id.clone(),
                location: match p.sensor.location {
                    Location::AxleBox => "axle_box",
                    Location::Rail => "rail",
                },
                wheelset: p.sensor.wheelset,
                chainage_start_m: c0,
                chainage_end_m: c1,
                radius_m: section.radius_m(),
                track_form: section.track_form_key.clone(),
                traction: section.traction,
                t_start_s: p.t_start,
                t_end_s: p.t_end,
                speed_mps: spectra.map(|s| s.speed_mps).unwrap_or(p.mean_speed_mps),
                samples_used: a.samples_used,
                complete: p.complete,
                issues: p.issues.clone(),
                peaks,
                vehicle_signatures,
                roughness: spectra.map(|s| s.roughness.clone()).unwrap_or_default(),
                roughness_excess_db: spectra.and_then(|s| s.roughness_excess_db),
                matched_mode: verdict.matched_mode.clone(),
                level: verdict.level,
                risk_score: verdict.risk_score,
                dominant: verdict.dominant.as_ref().map(peak_rec),
                summary: verdict.summary,
                error,
            }
        })
        .collect()
}

/// Chainage range covered: the section for axle-box sensors, the sensor's position for rail
/// sensors.
fn chainage_span(line: &Line, p: &Passage) -> (f64, f64) {
    let s = &line.sections[p.section_idx];
    match p.sensor.location {
        Location::AxleBox => (s.start_m, s.end_m),
        Location::Rail => (p.sensor.mount_chainage_m, p.sensor.mount_chainage_m),
    }
}

/// One alert per (section passage, rail): the worst sensor's verdict.
fn build_alerts(
    line: &Line,
    analysed: &[Analysed],
    records: &[SectionRecord],
    run_start_ns: u64,
) -> Vec<CorrugationAlert> {
    let mut worst: BTreeMap<(usize, u32, Rail), usize> = BTreeMap::new();
    for (i, r) in records.iter().enumerate() {
        if r.level == Level::None {
            continue;
        }
        let a = &analysed[i];
        let key = (a.passage.section_idx, a.passage.passage_idx, r.rail);
        match worst.get(&key) {
            Some(&j) if (records[j].level, records[j].risk_score) >= (r.level, r.risk_score) => {}
            _ => {
                worst.insert(key, i);
            }
        }
    }
    let mut alerts: Vec<CorrugationAlert> = worst
        .into_iter()
        .map(|((si, _passage, rail), i)| {
            let r = &records[i];
            let a = &analysed[i];
            let section = &line.sections[si];
            let top = r.dominant.as_ref();
            // Contract §1: same run + section + rail -> same id, whatever the passage (a later
            // passage's alert updates the earlier one; the passage is told by the stamp).
            let alert_id = format!("{}:{}:{}:{}", line.line_id, run_start_ns, section.id, rail);
            CorrugationAlert {
                header: Header {
                    stamp: Time::from_nanos(a.passage.decided_log_time_ns),
                    frame_id: String::new(),
                },
                alert_id,
                line_id: line.line_id.clone(),
                section_id: section.id.clone(),
                chainage_start_m: section.start_m,
                chainage_end_m: section.end_m,
                rail: rail.as_str().to_string(),
                level: r.level.as_msg(),
                risk_score: r.risk_score,
                speed_mps: r.speed_mps,
                dominant_frequency_hz: top.map(|p| p.frequency_hz).unwrap_or(f64::NAN),
                wavelength_mm: top.map(|p| p.wavelength_mm).unwrap_or(f64::NAN),
                peak_psd_db: top.map(|p| p.psd_db).unwrap_or(f64::NAN),
                peak_prominence_db: top.map(|p| p.prominence_db).unwrap_or(f64::NAN),
                matched_mode_frequency_hz: r
                    .matched_mode
                    .as_ref()
                    .map(|m| m.frequency_hz)
                    .unwrap_or(f64::NAN),
                matched_mode_damping_ratio: r
                    .matched_mode
                    .as_ref()
                    .map(|m| m.damping_ratio)
                    .unwrap_or(f64::NAN),
                summary: format!(
                    "Section {} ({:.0}–{:.0} m): {}",
                    section.id, section.start_m, section.end_m, r.summary
                ),
            }
        })
        .collect();
    alerts.sort_by(|a, b| {
        a.header
            .stamp
            .as_nanos()
            .cmp(&b.header.stamp.as_nanos())
            .then(a.alert_id.cmp(&b.alert_id))
    });
    alerts
}

fn spectrum_msg(
    line: &Line,
    a: &Analysed,
    r: &SectionRecord,
    _run_start_ns: u64,
) -> SectionSpectrum {
    let s = a.result.as_ref().ok();
    let to_f32 = |p: Option<&crate::dsp::Psd>| {
        p.map(|p| p.values.iter().map(|&v| v as f32).collect())
            .unwrap_or_default()
    };
    let all_peaks: Vec<&PeakRecord> = r.peaks.iter().chain(&r.vehicle_signatures).collect();
    SectionSpectrum {
        header: Header {
            stamp: Time::from_nanos(a.passage.decided_log_time_ns),
            frame_id: String::new(),
        },
        line_id: line.line_id.clone(),
        section_id: r.section_id.clone(),
        passage: r.passage,
        rail: r.rail.as_str().to_string(),
        sensor_id: r.sensor_id.clone(),
        complete: r.complete,
        samples_used: r.samples_used as u32,
        speed_mps: r.speed_mps,
        time_bin_hz: s
            .and_then(|s| s.time_psd.as_ref())
            .map(|p| p.bin_width)
            .unwrap_or(0.0),
        time_psd: to_f32(s.and_then(|s| s.time_psd.as_ref())),
        distance_bin_per_m: s
            .and_then(|s| s.distance_psd.as_ref())
            .map(|p| p.bin_width)
            .unwrap_or(0.0),
        distance_psd: to_f32(s.and_then(|s| s.distance_psd.as_ref())),
        peak_frequency_hz: all_peaks.iter().map(|p| p.frequency_hz).collect(),
        peak_wavelength_mm: all_peaks.iter().map(|p| p.wavelength_mm).collect(),
        peak_psd_db: all_peaks.iter().map(|p| p.psd_db).collect(),
        peak_prominence_db: all_peaks.iter().map(|p| p.prominence_db).collect(),
        peak_kind: all_peaks.iter().map(|p| p.kind.as_msg()).collect(),
        roughness_band_wavelength_cm: r.roughness.iter().map(|b| b.wavelength_cm).collect(),
        roughness_level_db: r
            .roughness
            .iter()
            .map(|b| b.level_db.unwrap_or(f64::NAN))
            .collect(),
        roughness_limit_db: r.roughness.iter().map(|b| b.limit_db).collect(),
        level: r.level.as_msg(),
    }
}

fn diagnostics(line: &Line, o: &ReplayOutcome, t_ns: u64) -> DiagnosticArray {
    let level = if !o.input_errors.is_empty() {
        DiagnosticStatus::ERROR
    } else if !o.warnings.is_empty() {
        DiagnosticStatus::WARN
    } else {
        DiagnosticStatus::OK
    };
    let kv = |k: &str, v: String| KeyValue {
        key: k.into(),
        value: v,
    };
    DiagnosticArray {
        header: Header {
            stamp: Time::from_nanos(t_ns),
            frame_id: String::new(),
        },
        status: vec![DiagnosticStatus {
            level,
            name: "corrmon: replay".into(),
            message: format!(
                "{} section records, {} alerts, {} input errors",
                o.sections.len(),
                o.alerts.len(),
                o.input_errors.len()
            ),
            hardware_id: line.line_id.clone(),
            values: vec![
                kv("messages_read", o.messages_read.to_string()),
                kv("warnings", o.warnings.len().to_string()),
                kv("vehicle_signatures", o.signatures.len().to_string()),
            ],
        }],
    }
}

/// An alert as a JSON object with the CorrugationAlert field names (NaN -> null).
pub fn alert_json(a: &CorrugationAlert) -> serde_json::Value {
    serde_json::to_value(a).unwrap_or(serde_json::Value::Null)
}

/// The previous run's outputs in the output directory, moved out of the way (a rename) and
/// deleted on a thread of their own, joined on drop. Overwriting them in place cost a re-run
/// ≈ 20 ms on its critical path: ext4 frees a truncated file's pages on the spot and flushes a
/// truncated-and-rewritten file when it is closed. Only plain files with one link are moved: a
/// symbolic or hard link is overwritten in place as before (its target must see the new
/// output), and so is a file that cannot be moved. Leftovers of a run killed between the
/// rename and the delete (`.NAME.old-PID`) are deleted too. A run that fails after this point
/// leaves no previous outputs behind (none of its own either, unless it wrote them).
struct Retired(Option<std::thread::JoinHandle<()>>);

impl Retired {
    fn start(dir: &Path, names: &[&str]) -> Retired {
        use std::os::unix::fs::MetadataExt;
        let mut moved: Vec<PathBuf> = names
            .iter()
            .filter_map(|name| {
                let old = dir.join(name);
                let plain = std::fs::symlink_metadata(&old)
                    .is_ok_and(|m| m.file_type().is_file() && m.nlink() == 1);
                let to = dir.join(format!(".{name}.old-{}", std::process::id()));
                (plain && std::fs::rename(&old, &to).is_ok()).then_some(to)
            })
            .collect();
        if let Ok(entries) = std::fs::read_dir(dir) {
            for e in entries.flatten() {
                let f = e.file_name();
                let f = f.to_string_lossy();
                let stale = names.iter().any(|name| {
                    f.strip_prefix(&format!(".{name}.old-")).is_some_and(|pid| {
                        !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit())
                    })
                });
                if stale
                    && !moved
                        .iter()
                        .any(|m| m.file_name() == Some(e.file_name().as_os_str()))
                {
                    moved.push(e.path());
                }
            }
        }
        if moved.is_empty() {
            return Retired(None);
        }
        let remove = move || {
            for f in &moved {
                let _ = std::fs::remove_file(f);
            }
        };
        match std::thread::Builder::new()
            .name("retire-outputs".into())
            .spawn(remove.clone())
        {
            Ok(h) => Retired(Some(h)),
            Err(_) => {
                remove();
                Retired(None)
            }
        }
    }
}

impl Drop for Retired {
    fn drop(&mut self) {
        if let Some(h) = self.0.take() {
            let _ = h.join();
        }
    }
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

/// The summary table (also the body of `report.md`).
pub fn summary_table(o: &ReplayOutcome) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "{:<8} {:>7} {:<6} {:<10} {:>6} {:<9} {:>8} {:>8} {:>6} {:<16} {}\n",
        "section",
        "passage",
        "rail",
        "sensor",
        "km/h",
        "level",
        "f Hz",
        "λ mm",
        "dB",
        "kind",
        "note"
    ));
    for r in &o.sections {
        let top = r.dominant.as_ref();
        let kind = top.map(|p| format!("{:?}", p.kind)).unwrap_or_default();
        let note = if let Some(e) = &r.error {
            format!("not analysed: {e}")
        } else if !r.complete {
            "incomplete".to_string()
        } else {
            String::new()
        };
        s.push_str(&format!(
            "{:<8} {:>7} {:<6} {:<10} {:>6.1} {:<9} {:>8} {:>8} {:>6} {:<16} {}\n",
            r.section_id,
            r.passage,
            r.rail.as_str(),
            r.sensor_id,
            r.speed_mps * 3.6,
            r.level.as_str(),
            top.map(|p| format!("{:.1}", p.frequency_hz))
                .unwrap_or_else(|| "-".into()),
            top.map(|p| format!("{:.1}", p.wavelength_mm))
                .unwrap_or_else(|| "-".into()),
            top.map(|p| format!("{:.1}", p.prominence_db))
                .unwrap_or_else(|| "-".into()),
            kind,
            note
        ));
    }
    if !o.signatures.is_empty() {
        s.push_str("\nvehicle signatures (not rail defects):\n");
        for g in &o.signatures {
            s.push_str(&format!(
                "  {:<10} {:>8.1} mm  {:?}  seen in {}/{} sections\n",
                g.sensor_id, g.wavelength_mm, g.kind, g.sections_seen, g.sections_analysed
            ));
        }
    }
    s.push_str(&format!("\n{} alert(s)\n", o.alerts.len()));
    for a in &o.alerts {
        s.push_str(&format!("  {}\n", a.summary));
    }
    s
}

fn report_text(line: &Line, opts: &ReplayOptions, o: &ReplayOutcome) -> String {
    format!(
        "# corrmon replay report\n\n- bag: `{}`\n- line: `{}` ({}, {} sections, vehicle `{}`)\n- messages read: {}\n- input errors: {}\n- warnings: {}\n\n```\n{}```\n{}",
        opts.bag.display(),
        opts.line.display(),
        line.line_id,
        line.sections.len(),
        line.vehicle_key,
        o.messages_read,
        o.input_errors.len(),
        o.warnings.len(),
        summary_table(o),
        if o.input_errors.is_empty() {
            String::new()
        } else {
            format!("\n## Input errors\n\n{}\n", o.input_errors.iter().map(|e| format!("- {e}\n")).collect::<String>())
        }
    )
}

/// Re-export for `main`: encode helper used by tools.
pub use msg::encode;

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

#[cfg(test)]
mod tests {
    use super::*;

    fn finished(section: usize, id: &str, wheelset: u16, rail: bool, decided_ns: u64) -> Passage {
        let mut sensor = crate::section::SensorInfo::left_axle_box(id);
        sensor.wheelset = wheelset;
        if rail {
            sensor.location = Location::Rail;
            sensor.wheelset = 0;
        }
        Passage {
            section_idx: section,
            passage_idx: 0,
            sensor,
            t_start: 10.0 * section as f64,
            t_end: 10.0 * section as f64 + 9.0,
            segments: vec![],
            track: vec![],
            mean_speed_mps: 0.0,
            decided_log_time_ns: decided_ns,
            complete: true,
            issues: vec![],
            deferred: None,
        }
    }

    /// Axle-box passages of one wheelset through one section wait for each other and go as
    /// one item once their wait is over (log time, not wall time); other wheelsets, other
    /// sections and wayside sensors go on their own, the wayside ones at once; nothing is
    /// kept back at the end.
    #[test]
    fn siblings_are_dispatched_together() {
        let (tx, rx) = std::sync::mpsc::channel();
        let mut d = Dispatch {
            tx,
            waiting: Vec::new(),
        };
        let s = 1_000_000_000;
        d.push(finished(1, "l", 1, false, 5 * s));
        d.push(finished(1, "wayside", 0, true, 5 * s));
        d.push(finished(1, "r", 1, false, 5 * s + 100));
        d.push(finished(1, "l2", 2, false, 5 * s + 200));
        d.release(5 * s + 300);
        let ids = |g: Vec<Passage>| -> Vec<String> {
            g.into_iter().map(|p| p.sensor.sensor_id).collect()
        };
        assert_eq!(ids(rx.try_recv().unwrap()), ["wayside"]);
        assert!(
            rx.try_recv().is_err(),
            "siblings sent before their wait is over"
        );
        d.release(5 * s + SIBLING_WAIT_NS);
        assert_eq!(ids(rx.try_recv().unwrap()), ["l", "r"]);
        assert!(rx.try_recv().is_err());
        d.push(finished(2, "l", 1, false, 20 * s));
        d.release(u64::MAX);
        assert_eq!(ids(rx.try_recv().unwrap()), ["l2"]);
        assert_eq!(ids(rx.try_recv().unwrap()), ["l"]);
        assert!(rx.try_recv().is_err() && d.waiting.is_empty());
    }

    /// The calling thread's nice value (Linux: per thread).
    #[cfg(target_os = "linux")]
    fn nice_of_this_thread() -> i32 {
        // SAFETY: plain system calls on the calling thread.
        unsafe { libc::getpriority(libc::PRIO_PROCESS, libc::gettid() as libc::id_t) }
    }

    /// Lowering a worker's priority changes that thread's nice value by the increment (up to
    /// the lowest priority, 19), and only that thread's: the spawning thread keeps its own.
    #[cfg(target_os = "linux")]
    #[test]
    fn lower_priority_is_per_thread() {
        let before = nice_of_this_thread();
        let (inside_before, inside_after) = std::thread::spawn(|| {
            let b = nice_of_this_thread();
            lower_priority(3);
            (b, nice_of_this_thread())
        })
        .join()
        .unwrap();
        assert_eq!(inside_before, before);
        assert_eq!(inside_after, (before + 3).min(19));
        assert_eq!(nice_of_this_thread(), before);
    }
}
