//! The monitor core: accelerometer chunks and position fixes in, section records, alerts,
//! withdrawals, spectra, warnings and learned signatures out — the one pipeline that `replay`
//! and the live node both drive.
//!
//! Role: a sans-io state machine (the pattern of the `mcap` crate's `LinearReader` and of
//! quinn-proto): [`Monitor::push`] takes an input with its receive time (ns since the epoch),
//! [`Monitor::finish`] ends the run, [`Monitor::poll_event`] hands out what was decided. It
//! opens no file, starts no thread and reads no clock: time is what the inputs say, so a bag
//! played faster than real time gives the same events. The analysis of finished passages —
//! the only heavy work — is handed out as [`Job`]s ([`Monitor::poll_job`]); the driver runs
//! them where it likes ([`Job::run`], inline or on its worker threads) and gives the results
//! back ([`Monitor::complete`]). Results are taken in the order the jobs were handed out, so
//! the events do not depend on which worker finished first.
//!
//! Stages: [`section::Assembler`](crate::section::Assembler) (passages; a passage left open
//! when data stops is closed after [`MonitorOptions`]' silence of receive time) → sibling
//! grouping (the axle-box passages of one wheelset through one section, analysed together) →
//! jobs → [`learning`] (vehicle signatures, online) → [`judging`] (records, alerts). A
//! passage is judged when its analysis is in, and judged again when what its judgement rests
//! on changes: its sensor's vehicle signatures, or the other rail's passage of the same
//! wheelset (cross-talk). A changed record is published again (its `revision` counts up); an
//! alert that no longer stands is withdrawn by an alert with the same `alert_id` and level
//! none. After the last result, the records and alerts are those a judgement of the whole run
//! at once would give.

pub mod analysis;
pub mod judging;
pub mod learning;

pub use analysis::{Done, Job, JobContext};
pub use judging::{alert_json, PeakRecord, RunCounts, SectionRecord};

use crate::buffers::BufferPool;
use crate::config::{Analysis, Line, Rail};
use crate::judge::signatures::{Observation, Signature, SignatureSet};
use crate::judge::{Level, ModeTable};
use crate::msg::{AccelChunk, CorrugationAlert, SectionSpectrum, TrackPosition};
use crate::section::{Assembler, AssemblerOptions, Location, Passage};
use crate::spectra::{DominantPeak, PassageSpectra};
use judging::RailKey;
use std::collections::{BTreeMap, BTreeSet, HashMap, VecDeque};
use std::sync::Arc;

/// One input of the monitor.
#[derive(Debug, Clone, PartialEq)]
pub enum Input {
    Accel(AccelChunk),
    Position(TrackPosition),
    /// Nothing received: only time passes (so that silence is noticed).
    Tick,
}

/// What the monitor decided.
#[derive(Debug, Clone)]
pub enum Event {
    /// A (section passage, rail, sensor) judged; `revision` 0 the first time, counting up
    /// each time the record is published again with a changed judgement.
    Section {
        record: Box<SectionRecord>,
        revision: u32,
    },
    /// The spectra of a passage, once, when it is first judged.
    Spectrum(Box<SectionSpectrum>),
    /// An alert, new or changed; level none: the alert with this `alert_id` is withdrawn.
    Alert(Box<CorrugationAlert>),
    /// A warning line (data anomalies, passages not analysed), with its place.
    Warning(String),
    /// The vehicle signatures of one sensor changed.
    Signatures {
        sensor_id: String,
        signatures: Vec<Signature>,
    },
}

/// Tunables of the monitor.
#[derive(Debug, Clone)]
pub struct MonitorOptions {
    pub assembler: AssemblerOptions,
    /// How long at most (receive time, ns) a finished axle-box passage waits for the passages
    /// of the other sensors of its wheelset through the same section (a group with a passage
    /// of every axle-box stream seen on the wheelset goes at once), to be analysed with them
    /// ([`Analyser::analyse_many`](crate::spectra::Analyser::analyse_many): sampled
    /// together, they are resampled together). Their chunks arrive interleaved, so the last
    /// one ends within a chunk's duration; the results are the same whether they meet or not.
    pub sibling_wait_ns: u64,
    /// The run's reference time when it is known beforehand (a node restarted during a run
    /// resumes it): names the run in every `alert_id` instead of the first stamp received.
    pub run_reference_ns: Option<u64>,
}

impl Default for MonitorOptions {
    fn default() -> Self {
        MonitorOptions {
            assembler: AssemblerOptions::default(),
            sibling_wait_ns: 1_000_000_000,
            run_reference_ns: None,
        }
    }
}

/// What a monitor is made from.
#[derive(Debug, Clone)]
pub struct MonitorSetup {
    /// The validated line description.
    pub line: Line,
    /// Analysis settings (`config/analysis.yaml`).
    pub analysis: Analysis,
    /// The mode table of each section (None: no FE matching for it).
    pub mode_tables: Vec<Option<ModeTable>>,
    /// The buffers shared with the driver.
    pub pool: BufferPool,
    pub options: MonitorOptions,
}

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

/// Order of the records of a run: decision time, section, sensor, passage.
type RecordKey = (u64, usize, String, u32);

/// (section, passage, rail): one alert.
type AlertKey = (usize, u32, Rail);

/// One analysed passage and its current judgement.
#[derive(Debug)]
struct Entry {
    analysed: Analysed,
    /// Its peaks with the vehicle signatures of its sensor marked (empty: not analysed).
    marked: Vec<DominantPeak>,
    record: Option<SectionRecord>,
    /// The record as published (JSON), to tell a changed judgement.
    published: String,
    revision: u32,
}

/// One analysed (passage, sensor).
#[derive(Debug)]
pub struct Analysed {
    /// The passage without its samples and track (given back to the pool once analysed).
    pub passage: Passage,
    pub samples_used: usize,
    pub rail: Rail,
    pub result: Result<PassageSpectra, String>,
}

/// The monitor core (see the module documentation).
pub struct Monitor {
    ctx: Arc<JobContext>,
    mode_tables: Vec<Option<ModeTable>>,
    opts: MonitorOptions,
    assembler: Assembler,
    /// Axle-box passages waiting for their siblings: (key, due receive time, passages).
    waiting: Vec<(SiblingKey, u64, Vec<Passage>)>,
    /// The axle-box streams (sensor, axis) seen per wheelset: a sibling group with a passage
    /// of each is complete and goes at once instead of waiting `sibling_wait_ns`.
    axle_box_streams: BTreeMap<u16, BTreeSet<(String, u8)>>,
    jobs: VecDeque<Job>,
    next_seq: u64,
    /// Results that came before an earlier job's.
    done: BTreeMap<u64, Done>,
    next_apply: u64,
    entries: Vec<Entry>,
    by_rail: HashMap<RailKey, usize>,
    by_sensor: BTreeMap<String, Vec<usize>>,
    by_alert: BTreeMap<AlertKey, Vec<usize>>,
    /// The alert of each key as last published (None: none, or withdrawn).
    published_alerts: BTreeMap<AlertKey, CorrugationAlert>,
    withdrawals: Vec<CorrugationAlert>,
    learner: learning::Learner,
    events: VecDeque<Event>,
    warnings: usize,
    last_receive_ns: u64,
    finished: bool,
}

impl Monitor {
    pub fn new(setup: MonitorSetup) -> Monitor {
        let MonitorSetup {
            line,
            analysis,
            mode_tables,
            pool,
            options,
        } = setup;
        let mut assembler =
            Assembler::with_pool(line.clone(), options.assembler.clone(), pool.clone());
        // The samples are copied out and the tracks densified by whoever runs the jobs.
        assembler.defer_materialisation(true);
        let n = line.sections.len();
        Monitor {
            ctx: Arc::new(JobContext {
                line,
                analysis,
                pool,
            }),
            mode_tables: (0..n)
                .map(|i| mode_tables.get(i).cloned().flatten())
                .collect(),
            opts: options,
            assembler,
            waiting: Vec::new(),
            axle_box_streams: BTreeMap::new(),
            jobs: VecDeque::new(),
            next_seq: 0,
            done: BTreeMap::new(),
            next_apply: 0,
            entries: Vec::new(),
            by_rail: HashMap::new(),
            by_sensor: BTreeMap::new(),
            by_alert: BTreeMap::new(),
            published_alerts: BTreeMap::new(),
            withdrawals: Vec::new(),
            learner: learning::Learner::default(),
            events: VecDeque::new(),
            warnings: 0,
            last_receive_ns: 0,
            finished: false,
        }
    }

    pub fn line(&self) -> &Line {
        &self.ctx.line
    }

    /// Takes one input received at `receive_ns` (ns since the epoch).
    pub fn push(&mut self, receive_ns: u64, input: Input) {
        self.last_receive_ns = self.last_receive_ns.max(receive_ns);
        let done = match input {
            Input::Accel(c) => {
                if c.location == AccelChunk::LOCATION_AXLE_BOX {
                    let streams = self.axle_box_streams.entry(c.wheelset).or_default();
                    if !streams
                        .iter()
                        .any(|(id, ax)| *ax == c.axis && *id == c.sensor_id)
                    {
                        streams.insert((c.sensor_id.clone(), c.axis));
                    }
                }
                self.assembler.push_accel_owned(receive_ns, c)
            }
            Input::Position(p) => self.assembler.push_position(receive_ns, &p),
            Input::Tick => self.assembler.tick(receive_ns),
        };
        for p in done {
            self.dispatch(p);
        }
        self.release(receive_ns);
        self.take_assembler_warnings();
    }

    /// Ends the run: every passage still open is closed and handed out. The driver then runs
    /// the remaining jobs and completes them; [`Monitor::is_idle`] tells when all are in.
    pub fn finish(&mut self) {
        for p in self.assembler.finish() {
            self.dispatch(p);
        }
        self.release(u64::MAX);
        self.take_assembler_warnings();
        self.finished = true;
    }

    /// The next job to run, if any.
    pub fn poll_job(&mut self) -> Option<Job> {
        self.jobs.pop_front()
    }

    /// True when no job is waiting to be handed out or to be completed.
    pub fn is_idle(&self) -> bool {
        self.jobs.is_empty() && self.waiting.is_empty() && self.next_apply == self.next_seq
    }

    /// Takes the results of a job.
    pub fn complete(&mut self, done: Done) {
        self.done.insert(done.seq, done);
        while let Some(d) = self.done.remove(&self.next_apply) {
            self.next_apply += 1;
            self.apply(d);
        }
    }

    /// Runs every job handed out so far here, on this thread.
    pub fn run_jobs(&mut self, analyser: &mut crate::spectra::Analyser) {
        while let Some(job) = self.poll_job() {
            let done = job.run(analyser);
            self.complete(done);
        }
    }

    /// The next event, if any.
    pub fn poll_event(&mut self) -> Option<Event> {
        self.events.pop_front()
    }

    /// The reference time (ns) of the run: the first stamp received (or the one given in
    /// [`MonitorOptions::run_reference_ns`]); it names the run in every `alert_id`.
    pub fn run_start_ns(&self) -> u64 {
        self.opts
            .run_reference_ns
            .or(self.assembler.reference_time_ns())
            .unwrap_or(0)
    }

    /// The latest receive time seen, ns.
    pub fn last_receive_ns(&self) -> u64 {
        self.last_receive_ns
    }

    /// Every section record as judged now, in the order of the run (decision time, section,
    /// sensor, passage).
    pub fn records(&self) -> Vec<SectionRecord> {
        let mut order: Vec<(RecordKey, usize)> = self
            .entries
            .iter()
            .enumerate()
            .map(|(i, e)| (record_key(&e.analysed.passage), i))
            .collect();
        order.sort();
        order
            .into_iter()
            .filter_map(|(_, i)| self.entries[i].record.clone())
            .collect()
    }

    /// The alerts standing now, by decision time and id.
    pub fn alerts(&self) -> Vec<CorrugationAlert> {
        let mut alerts: Vec<CorrugationAlert> = self.published_alerts.values().cloned().collect();
        alerts.sort_by(|a, b| {
            a.header
                .stamp
                .as_nanos()
                .cmp(&b.header.stamp.as_nanos())
                .then(a.alert_id.cmp(&b.alert_id))
        });
        alerts
    }

    /// The withdrawals published so far, in order.
    pub fn withdrawals(&self) -> &[CorrugationAlert] {
        &self.withdrawals
    }

    /// Every vehicle signature known now, by sensor.
    pub fn signatures(&self) -> Vec<Signature> {
        self.learner.all()
    }

    /// Counts for a diagnostics message (the driver adds what it knows: messages read,
    /// input errors).
    pub fn counts(&self) -> RunCounts {
        RunCounts {
            section_records: self.entries.iter().filter(|e| e.record.is_some()).count(),
            alerts: self.published_alerts.len(),
            withdrawals: self.withdrawals.len(),
            warnings: self.warnings,
            vehicle_signatures: self.learner.all().len(),
            ..RunCounts::default()
        }
    }

    fn take_assembler_warnings(&mut self) {
        for w in self.assembler.take_warnings() {
            self.warn(w);
        }
    }

    /// Publishes a warning as one line (it may quote the input's strings, e.g. a sensor id
    /// with a line break: fuzz mcap_replay).
    fn warn(&mut self, w: String) {
        self.warnings += 1;
        self.events
            .push_back(Event::Warning(crate::ingest::one_line(&w)));
    }

    fn dispatch(&mut self, p: Passage) {
        let Some(key) = sibling_key(&p) else {
            self.new_job(vec![p]);
            return;
        };
        // (No stream known, as when passages come without their chunks: wait.)
        let expected = self
            .axle_box_streams
            .get(&p.sensor.wheelset)
            .map_or(usize::MAX, |s| s.len());
        let i = match self.waiting.iter().position(|(k, _, _)| *k == key) {
            Some(i) => {
                self.waiting[i].2.push(p);
                i
            }
            None => {
                let due = p
                    .decided_log_time_ns
                    .saturating_add(self.opts.sibling_wait_ns);
                self.waiting.push((key, due, vec![p]));
                self.waiting.len() - 1
            }
        };
        // Every stream of the wheelset has its passage: no need to wait (the alert latency).
        if self.waiting[i].2.len() >= expected {
            let (_, _, group) = self.waiting.remove(i);
            self.new_job(group);
        }
    }

    /// Hands out the sibling groups whose wait is over at `now_ns` (all with `u64::MAX`).
    fn release(&mut self, now_ns: u64) {
        let mut i = 0;
        while i < self.waiting.len() {
            if self.waiting[i].1 <= now_ns {
                let (_, _, group) = self.waiting.remove(i);
                self.new_job(group);
            } else {
                i += 1;
            }
        }
    }

    fn new_job(&mut self, passages: Vec<Passage>) {
        self.jobs.push_back(Job {
            seq: self.next_seq,
            passages,
            ctx: self.ctx.clone(),
        });
        self.next_seq += 1;
    }

    /// Takes one job's results: learns, marks, judges (and judges again what they change).
    fn apply(&mut self, d: Done) {
        for w in d.warnings {
            self.warn(w);
        }
        let line = &self.ctx.line;
        // The decision time of what this job changes: its latest passage's (not the receive
        // time when its result came in, which depends on the workers).
        let decided_ns = d
            .analysed
            .iter()
            .map(|a| a.passage.decided_log_time_ns)
            .max()
            .unwrap_or(0);
        let mut fresh: Vec<usize> = Vec::new();
        let mut dirty: BTreeSet<String> = BTreeSet::new();
        for a in d.analysed {
            let i = self.entries.len();
            let p = &a.passage;
            if let Some((own, _)) = judging::rail_keys(p) {
                self.by_rail.insert(own, i);
            }
            self.by_sensor
                .entry(p.sensor.sensor_id.clone())
                .or_default()
                .push(i);
            self.by_alert
                .entry((p.section_idx, p.passage_idx, a.rail))
                .or_default()
                .push(i);
            if let (Ok(s), Location::AxleBox) = (&a.result, p.sensor.location) {
                let o = Observation {
                    sensor_id: p.sensor.sensor_id.clone(),
                    section_idx: p.section_idx,
                    peaks: s
                        .peaks
                        .iter()
                        .map(|q| (q.distance_wavelength_mm.unwrap_or(q.wavelength_mm), q.kind))
                        .collect(),
                };
                if self
                    .learner
                    .observe(o, &line.vehicle, &self.ctx.analysis.signatures)
                {
                    dirty.insert(p.sensor.sensor_id.clone());
                }
            }
            self.entries.push(Entry {
                analysed: a,
                marked: Vec::new(),
                record: None,
                published: String::new(),
                revision: 0,
            });
            fresh.push(i);
        }
        // Marked again: the new passages, and every passage of a sensor whose signatures
        // changed.
        let mut remark: BTreeSet<usize> = fresh.iter().copied().collect();
        for s in &dirty {
            remark.extend(self.by_sensor.get(s).into_iter().flatten().copied());
        }
        let empty = SignatureSet::default();
        for &i in &remark {
            let e = &self.entries[i];
            let id = &e.analysed.passage.sensor.sensor_id;
            let sigs = self.learner.set(id).unwrap_or(&empty);
            let marked = match &e.analysed.result {
                Ok(s) => judging::mark_signatures(s, id, sigs),
                Err(_) => Vec::new(),
            };
            self.entries[i].marked = marked;
        }
        // Judged again: those, and the other rail's passage of each (cross-talk).
        let mut rejudge = remark.clone();
        for &i in &remark {
            if let Some((_, other)) = judging::rail_keys(&self.entries[i].analysed.passage) {
                if let Some(&j) = self.by_rail.get(&other) {
                    rejudge.insert(j);
                }
            }
        }
        let mut alert_keys: BTreeSet<AlertKey> = BTreeSet::new();
        for i in rejudge {
            if self.judge_entry(i) {
                let p = &self.entries[i].analysed.passage;
                alert_keys.insert((p.section_idx, p.passage_idx, self.entries[i].analysed.rail));
            }
        }
        for s in dirty {
            let signatures = self
                .learner
                .set(&s)
                .map(|x| x.signatures.clone())
                .unwrap_or_default();
            self.events.push_back(Event::Signatures {
                sensor_id: s,
                signatures,
            });
        }
        for k in alert_keys {
            self.update_alert(k, decided_ns);
        }
    }

    /// Judges entry `i`; publishes its record when it is new or changed (true then).
    fn judge_entry(&mut self, i: usize) -> bool {
        let line = &self.ctx.line;
        let e = &self.entries[i];
        let p = &e.analysed.passage;
        let other = judging::rail_keys(p)
            .and_then(|(_, other)| self.by_rail.get(&other))
            .map(|&j| &self.entries[j])
            .filter(|o| o.analysed.result.is_ok())
            .map(|o| o.marked.as_slice());
        let empty = SignatureSet::default();
        let sigs = self.learner.set(&p.sensor.sensor_id).unwrap_or(&empty);
        let record = judging::judge_record(
            line,
            &e.analysed,
            &e.marked,
            other,
            sigs,
            &self.ctx.analysis,
            self.mode_tables[p.section_idx].as_ref(),
        );
        let json = serde_json::to_string(&record).unwrap_or_default();
        if json == e.published {
            return false;
        }
        let first = e.record.is_none();
        let revision = if first { 0 } else { e.revision + 1 };
        if first {
            let msg = judging::spectrum_msg(line, &e.analysed, &record);
            self.events.push_back(Event::Spectrum(Box::new(msg)));
        }
        self.events.push_back(Event::Section {
            record: Box::new(record.clone()),
            revision,
        });
        let e = &mut self.entries[i];
        if first {
            // The spectra are published; judging needs only the peaks.
            if let Ok(s) = &mut e.analysed.result {
                s.time_psd = None;
                s.distance_psd = None;
            }
        }
        e.record = Some(record);
        e.published = json;
        e.revision = revision;
        true
    }

    /// The alert of (section, passage, rail): the worst sensor's verdict (the first of the
    /// run's order among equals); published when new or changed, withdrawn (decided at
    /// `decided_ns`) when gone.
    fn update_alert(&mut self, key: AlertKey, decided_ns: u64) {
        let line = &self.ctx.line;
        let mut members: Vec<(RecordKey, usize)> = self
            .by_alert
            .get(&key)
            .into_iter()
            .flatten()
            .map(|&i| (record_key(&self.entries[i].analysed.passage), i))
            .collect();
        members.sort();
        let mut worst: Option<usize> = None;
        for (_, i) in members {
            let Some(r) = &self.entries[i].record else {
                continue;
            };
            if r.level == Level::None {
                continue;
            }
            match worst.and_then(|w| self.entries[w].record.as_ref()) {
                Some(w) if (w.level, w.risk_score) >= (r.level, r.risk_score) => {}
                _ => worst = Some(i),
            }
        }
        let now = worst.map(|i| {
            let e = &self.entries[i];
            judging::alert(
                line,
                key.0,
                e.record.as_ref().expect("judged"),
                e.analysed.passage.decided_log_time_ns,
                self.run_start_ns(),
            )
        });
        match (now, self.published_alerts.get(&key)) {
            (Some(a), Some(old)) if alert_json(&a) == alert_json(old) => {}
            (Some(a), _) => {
                self.published_alerts.insert(key, a.clone());
                self.events.push_back(Event::Alert(Box::new(a)));
            }
            (None, Some(_)) => {
                let old = self.published_alerts.remove(&key).expect("present");
                let why = self.withdrawal_reason(key, &old);
                let w =
                    judging::withdrawal(&old, decided_ns.max(old.header.stamp.as_nanos()), &why);
                self.withdrawals.push(w.clone());
                self.events.push_back(Event::Alert(Box::new(w)));
            }
            (None, None) => {}
        }
    }

    /// Why the alert `old` of `key` no longer stands, in words.
    fn withdrawal_reason(&self, key: AlertKey, old: &CorrugationAlert) -> String {
        let explained = self
            .by_alert
            .get(&key)
            .into_iter()
            .flatten()
            .find_map(|&i| {
                let id = &self.entries[i].analysed.passage.sensor.sensor_id;
                let sigs = self.learner.set(id)?;
                let s = sigs.matching(id, old.wavelength_mm)?;
                Some(format!(
                    "its dominant peak ({:.1} mm) is a vehicle signature of sensor {id} ({}, seen on {} of {} sections)",
                    old.wavelength_mm,
                    s.kind,
                    s.sections_seen,
                    s.sections_analysed
                ))
            });
        explained.unwrap_or_else(|| {
            "judged again with what is known now (vehicle signatures, the other rail's passage), no risk remains".to_string()
        })
    }
}

fn record_key(p: &Passage) -> RecordKey {
    (
        p.decided_log_time_ns,
        p.section_idx,
        p.sensor.sensor_id.clone(),
        p.passage_idx,
    )
}

#[cfg(test)]
mod tests;
