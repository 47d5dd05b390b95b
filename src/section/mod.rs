//! Passage assembly: chainage of every sample, assignment to track sections, one [`Passage`]
//! per (section passage, sensor).
//!
//! Role: transform, incremental (the same code serves replay and the live node). Input: the
//! decoded TrackPosition and AccelChunk messages in log-time order; output: passages, each
//! holding the contiguous, finite sample segments recorded while the sensor was in the section
//! and the sensor's chainage track over that time (copied and densified by
//! [`Passage::materialise`], on the assembler's thread or, deferred, on the consumer's). Times are seconds relative to the first
//! stamp seen (f64 keeps sub-microsecond precision for days); chainage in metres.
//!
//! Where a sensor is:
//! - axle-box sensor of wheelset k: chainage of the leading wheelset (TrackPosition) minus the
//!   vehicle's `wheelset_offsets_m[k-1]` in the direction of travel;
//! - rail (wayside) sensor: fixed at its mounting chainage; its passage is the time the train
//!   is near it: from the leading wheelset `rail_window_m` before the sensor until the last
//!   wheelset is `rail_window_m` past it (one passage per train). Its distance-domain signal is
//!   resampled on the leading wheelset's chainage.
//!
//! Damaged data never stops assembly: gaps, non-finite samples, sample-rate changes, clock
//! jumps and position gaps split the samples into segments and mark the passage
//! `complete = false` with the reasons in `issues`; each anomaly is reported once as a
//! warning line naming the sensor (or topic) and the time.

use crate::config::{Line, Side};
use crate::msg::{AccelChunk, TrackPosition};
use std::collections::BTreeMap;

/// Relative difference of sample rates below which two chunks have the same rate.
const RATE_TOLERANCE: f64 = 1e-4;
/// A chunk stamp within this fraction of the chunk's duration of where the previous chunk
/// ended continues the run (stamp jitter); further away it is a gap or a clock jump.
const STAMP_JITTER_FRACTION: f64 = 0.25;
/// A position interval over this many times the stream's typical interval is a gap (when it
/// is also over `max_position_gap_s`).
const POSITION_GAP_FACTOR: f64 = 2.5;
/// Intervals between fixes kept for the typical interval.
const POSITION_DT_HISTORY: usize = 15;

/// Net travel that sets the direction of travel at the start of a run, m.
const DIRECTION_SET_M: f64 = 0.5;
/// Net travel backwards that reverses the direction of travel, m.
const DIRECTION_REVERSE_M: f64 = 3.0;
/// A sensor leaves a section only this far outside it (position jitter at a boundary), m.
const BOUNDARY_HYSTERESIS_M: f64 = 0.3;

/// Where a sensor is mounted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Location {
    AxleBox,
    Rail,
}

/// What is known about a sensor from its chunks.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorInfo {
    pub sensor_id: String,
    pub location: Location,
    pub side: Side,
    pub axis: u8,
    /// 1 = leading wheelset (axle-box sensors); 0 for rail sensors.
    pub wheelset: u16,
    /// Mounting chainage of a rail sensor, m (NaN for axle-box sensors).
    pub mount_chainage_m: f64,
}

#[cfg(test)]
impl SensorInfo {
    /// Test fixture: axis-0 axle-box sensor `id` on the left wheel of the leading wheelset.
    pub(crate) fn left_axle_box(id: &str) -> SensorInfo {
        SensorInfo {
            sensor_id: id.into(),
            location: Location::AxleBox,
            side: Side::Left,
            axis: 0,
            wheelset: 1,
            mount_chainage_m: f64::NAN,
        }
    }
}

/// Contiguous, finite samples at one rate.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Time of the first sample, s (relative to the run's reference time).
    pub t0: f64,
    pub sample_rate_hz: f64,
    pub samples: Vec<f32>,
}

impl Segment {
    pub fn t_end(&self) -> f64 {
        self.t0 + self.samples.len() as f64 / self.sample_rate_hz
    }
}

/// A point of the chainage track: time (s), chainage (m), speed (m/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackPoint {
    pub t: f64,
    pub x: f64,
    pub v: f64,
}

/// One sensor's data over one passage of one section.
#[derive(Debug, Clone)]
pub struct Passage {
    pub section_idx: usize,
    /// 0-based: the how-manyth passage of this sensor through this section in the run.
    pub passage_idx: u32,
    pub sensor: SensorInfo,
    pub t_start: f64,
    pub t_end: f64,
    /// Finite, contiguous sample segments inside [t_start, t_end], in time order.
    pub segments: Vec<Segment>,
    /// Chainage track used for the distance domain (sensor chainage for axle-box sensors,
    /// leading-wheelset chainage for rail sensors), increasing in time, densified.
    pub track: Vec<TrackPoint>,
    /// Mean speed over the passage, m/s (distance / duration).
    pub mean_speed_mps: f64,
    /// Log time at which the passage was closed, ns (the decision time of outputs).
    pub decided_log_time_ns: u64,
    pub complete: bool,
    /// Why the passage is incomplete (empty when complete).
    pub issues: Vec<String>,
    /// Copying the samples and densifying the track, left to whoever consumes the passage
    /// when the assembler defers it ([`Assembler::defer_materialisation`]); until
    /// [`Passage::materialise`] runs, `segments` and `track` are empty and `mean_speed_mps`,
    /// `complete` and `issues` not final. None once materialised.
    pub deferred: Option<Box<Deferred>>,
}

impl Passage {
    pub fn samples_used(&self) -> usize {
        self.segments.iter().map(|s| s.samples.len()).sum()
    }

    /// Completes a deferred passage (a no-op on a complete one): copies the segments out of
    /// the received chunks into buffers from the assembler's pool, densifies the chainage
    /// track, and settles `mean_speed_mps`, `complete` and `issues`. The result is the
    /// passage a non-deferring assembler returns.
    pub fn materialise(&mut self) {
        let Some(d) = self.deferred.take() else {
            return;
        };
        let d = *d;
        self.segments = d
            .segments
            .iter()
            .map(|g| {
                let n = g.pieces.iter().map(|p| p.len).sum();
                let mut samples = d.pool.take(n);
                for p in &g.pieces {
                    samples.extend_from_slice(p.samples());
                }
                Segment {
                    t0: g.t0,
                    sample_rate_hz: g.sample_rate_hz,
                    samples,
                }
            })
            .collect();
        let track = match &d.track {
            Some(t) => densify_track(&t.fixes, self.t_start, self.t_end, t, &d.pool),
            None => Vec::new(),
        };
        if let Some((length, min_span)) = d.span_check {
            // The passage must have covered the section (not a fragment of it).
            let (t_a, t_b) = (self.t_start, self.t_end);
            let inside = |q: &&TrackPoint| q.t >= t_a && q.t <= t_b;
            let span = match (track.iter().find(inside), track.iter().rfind(inside)) {
                (Some(a), Some(b)) => (b.x - a.x).abs(),
                _ => 0.0,
            };
            if span < min_span {
                self.issues
                    .push(format!("covers {span:.1} m of the {length:.1} m section"));
            }
        }
        self.mean_speed_mps = match (track.first(), track.last()) {
            (Some(a), Some(b)) if b.t > a.t => ((b.x - a.x) / (b.t - a.t)).abs(),
            _ => 0.0,
        };
        self.track = track;
        self.issues.dedup();
        self.complete = self.issues.is_empty();
    }
}

/// What [`Passage::materialise`] needs: the segments as pieces of the received chunks, and
/// the position fixes with what densifying them takes.
#[derive(Debug, Clone)]
pub struct Deferred {
    segments: Vec<PlannedSegment>,
    track: Option<TrackSpec>,
    /// Axle-box passages: the section length and the shortest span of the track inside
    /// [t_start, t_end] that covers it, m.
    span_check: Option<(f64, f64)>,
    pool: SamplePool,
}

/// A segment before its samples are copied.
#[derive(Debug, Clone)]
struct PlannedSegment {
    t0: f64,
    sample_rate_hz: f64,
    pieces: Vec<Piece>,
}

/// The fixes around a passage and how to densify them ([`densify_track`]).
#[derive(Debug, Clone)]
struct TrackSpec {
    /// The passage's fixes plus the smoothing margin either side (at least one).
    fixes: Vec<TrackPoint>,
    /// +1 when chainage increases in the direction of travel, -1 otherwise.
    dir: f64,
    /// Distance of the sensor behind the leading wheelset, m.
    offset: f64,
    smoothing_s: f64,
    step_s: f64,
    max_gap_s: f64,
}

/// Sample buffers handed back by whoever consumed the passages, reused for the next ones: a
/// fresh multi-megabyte buffer costs page faults comparable to the analysis of its samples.
/// Cloning shares the pool (it may be handed to other threads).
#[derive(Debug, Clone, Default)]
pub struct SamplePool(
    std::sync::Arc<std::sync::Mutex<Vec<Vec<f32>>>>,
    /// Track buffers, likewise.
    std::sync::Arc<std::sync::Mutex<Vec<Vec<TrackPoint>>>>,
);

impl SamplePool {
    /// Buffers kept at most (more are freed).
    const KEEP: usize = 16;

    /// Takes back the sample and track buffers of a consumed passage (its segments and track
    /// are emptied). A full pool keeps the larger sample buffers (a small one may never fit a
    /// passage again).
    pub fn give(&self, passage: &mut Passage) {
        let track = std::mem::take(&mut passage.track);
        if track.capacity() > 0 {
            if let Ok(mut tracks) = self.1.lock() {
                if tracks.len() < Self::KEEP {
                    tracks.push(track);
                }
            }
        }
        let Ok(mut pool) = self.0.lock() else { return };
        for g in passage.segments.drain(..) {
            if g.samples.capacity() == 0 {
                continue;
            }
            if pool.len() < Self::KEEP {
                pool.push(g.samples);
            } else if let Some(i) = (0..pool.len()).min_by_key(|&i| pool[i].capacity()) {
                if pool[i].capacity() < g.samples.capacity() {
                    pool[i] = g.samples;
                }
            }
        }
    }

    /// An empty track buffer for `n` points: a pooled one (grown if need be) or a new one.
    fn take_track(&self, n: usize) -> Vec<TrackPoint> {
        match self.1.lock().ok().and_then(|mut t| t.pop()) {
            Some(mut v) => {
                v.clear();
                v.reserve(n);
                v
            }
            None => Vec::with_capacity(n + n / 4),
        }
    }

    /// An empty buffer for `n` samples: the smallest pooled one that holds them, else a new
    /// one (the pooled ones stay for smaller passages).
    fn take(&self, n: usize) -> Vec<f32> {
        let fit = self.0.lock().ok().and_then(|mut pool| {
            (0..pool.len())
                .filter(|&i| pool[i].capacity() >= n)
                .min_by_key(|&i| pool[i].capacity())
                .map(|i| pool.swap_remove(i))
        });
        match fit {
            Some(mut v) => {
                v.clear();
                v
            }
            // Room to spare: the next passages, a little longer, fit in it.
            None => Vec::with_capacity(n + n / 4),
        }
    }
}

/// Options of the assembler.
#[derive(Debug, Clone)]
pub struct AssemblerOptions {
    /// A rail sensor's passage starts when the leading wheelset is this far before it and
    /// ends when the last wheelset is this far past it, m.
    pub rail_window_m: f64,
    /// A position interval longer than this and than [`POSITION_GAP_FACTOR`] times the
    /// stream's own typical interval (median of the recent ones) is a gap, s.
    pub max_position_gap_s: f64,
    /// A pending passage whose samples have not arrived this long after it ended (in
    /// position time) is closed incomplete, s.
    pub sample_wait_s: f64,
    /// Step of the densified chainage track, s.
    pub track_step_s: f64,
    /// A run that starts (or ends) within this distance of a section boundary counts as
    /// having observed the section from its start (to its end), m.
    pub edge_slack_m: f64,
    /// Half-width of the window over which position fixes correct the integrated speed, s.
    pub track_smoothing_s: f64,
}

impl Default for AssemblerOptions {
    fn default() -> Self {
        AssemblerOptions {
            rail_window_m: 15.0,
            max_position_gap_s: 0.25,
            sample_wait_s: 5.0,
            track_step_s: 0.002,
            edge_slack_m: 2.0,
            track_smoothing_s: 1.0,
        }
    }
}

/// One chunk's samples as received, shared by the run and the passages that use them (the
/// assembler never copies samples; a passage's segments are copied out of these where the
/// passage is consumed, see [`Passage::materialise`]).
#[derive(Debug)]
struct ChunkSamples {
    samples: Vec<f32>,
    /// No NaN or infinite sample (the common case: segmenting skips the chunk).
    finite: bool,
}

/// Samples `[offset, offset + len)` of one received chunk.
#[derive(Debug, Clone)]
struct Piece {
    chunk: std::sync::Arc<ChunkSamples>,
    offset: usize,
    len: usize,
}

impl Piece {
    fn samples(&self) -> &[f32] {
        &self.chunk.samples[self.offset..self.offset + self.len]
    }
}

/// A run of chunks that follow one another without a gap (may contain non-finite samples).
/// Sample `i` of the run is at time `t0 + i / fs`.
#[derive(Debug)]
struct Run {
    t0: f64,
    fs: f64,
    chunks: std::collections::VecDeque<std::sync::Arc<ChunkSamples>>,
    /// Samples of the first chunk already pruned away.
    skip: usize,
    /// Samples in the run.
    len: usize,
}

impl Run {
    fn new(t0: f64, fs: f64, chunk: std::sync::Arc<ChunkSamples>) -> Run {
        let len = chunk.samples.len();
        Run {
            t0,
            fs,
            chunks: std::collections::VecDeque::from([chunk]),
            skip: 0,
            len,
        }
    }

    fn extend(&mut self, chunk: std::sync::Arc<ChunkSamples>) {
        self.len += chunk.samples.len();
        self.chunks.push_back(chunk);
    }

    fn t_end(&self) -> f64 {
        self.t0 + self.len as f64 / self.fs
    }

    /// Drops the first `n` samples (at most all of them); `t0` stays the time of sample 0.
    fn drop_front(&mut self, n: usize) {
        let n = n.min(self.len);
        self.len -= n;
        self.t0 += n as f64 / self.fs;
        self.skip += n;
        while let Some(c) = self.chunks.front() {
            if self.skip < c.samples.len() {
                break;
            }
            self.skip -= c.samples.len();
            self.chunks.pop_front();
        }
    }

    /// Samples `[i0, i1)` of the run, as pieces of the chunks that hold them.
    fn pieces(&self, i0: usize, i1: usize) -> Vec<Piece> {
        let mut out = Vec::new();
        // Position of chunk `c`'s first sample in run indices.
        let mut start = 0usize;
        let mut skip = self.skip;
        for c in &self.chunks {
            let n = c.samples.len() - skip;
            let (a, b) = (i0.max(start), i1.min(start + n));
            if a < b {
                out.push(Piece {
                    chunk: c.clone(),
                    offset: skip + (a - start),
                    len: b - a,
                });
            }
            start += n;
            skip = 0;
            if start >= i1 {
                break;
            }
        }
        out
    }
}

/// The finite stretches of run samples `[i0, i0 + total)` held by `pieces`, as run index ranges.
fn finite_stretches(pieces: &[Piece], i0: usize) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut open: Option<usize> = None;
    let mut at = i0;
    for p in pieces {
        if p.chunk.finite {
            open.get_or_insert(at);
        } else {
            let x = p.samples();
            let mut k = 0;
            while k < x.len() {
                match open {
                    None => match x[k..].iter().position(|v| v.is_finite()) {
                        Some(j) => {
                            open = Some(at + k + j);
                            k += j + 1;
                        }
                        None => k = x.len(),
                    },
                    Some(s) => match first_non_finite(&x[k..]) {
                        Some(j) => {
                            if at + k + j > s {
                                out.push((s, at + k + j));
                            }
                            open = None;
                            k += j + 1;
                        }
                        None => k = x.len(),
                    },
                }
            }
        }
        at += p.len;
    }
    if let Some(s) = open {
        if at > s {
            out.push((s, at));
        }
    }
    out
}

/// The pieces of `pieces` (starting at run index `i0`) that hold run samples `[a, b)`.
fn cut_pieces(pieces: &[Piece], i0: usize, a: usize, b: usize) -> Vec<Piece> {
    let mut out = Vec::new();
    let mut at = i0;
    for p in pieces {
        let (lo, hi) = (a.max(at), b.min(at + p.len));
        if lo < hi {
            out.push(Piece {
                chunk: p.chunk.clone(),
                offset: p.offset + (lo - at),
                len: hi - lo,
            });
        }
        at += p.len;
        if at >= b {
            break;
        }
    }
    out
}

#[derive(Debug)]
struct Inside {
    section_idx: usize,
    /// The train passage (per section) this belongs to.
    passage_idx: u32,
    t_entry: f64,
    /// False when the sensor was already inside when observation started (or after a gap).
    entered_cleanly: bool,
}

#[derive(Debug)]
struct Pending {
    section_idx: usize,
    passage_idx: u32,
    t_entry: f64,
    t_exit: f64,
    clean: bool,
    /// Position time at which we give up waiting for samples.
    deadline: f64,
}

#[derive(Debug)]
struct SensorState {
    info: SensorInfo,
    /// Offset added to this sensor's stamps after a backwards clock jump, s.
    clock_offset: f64,
    runs: Vec<Run>,
    /// Times of discontinuities in this sensor's samples (gaps, rate changes, jumps): (t, why).
    breaks: Vec<(f64, String)>,
    inside: Option<Inside>,
    /// Sensor chainage at the last processed position (for crossing detection).
    last_x: Option<(f64, f64)>,
    pending: Vec<Pending>,
    /// The sensor cannot be placed (e.g. wheelset beyond the vehicle): ignored.
    unusable: bool,
}

impl SensorState {
    fn new(info: SensorInfo, unusable: bool) -> SensorState {
        SensorState {
            info,
            clock_offset: 0.0,
            runs: Vec::new(),
            breaks: Vec::new(),
            inside: None,
            last_x: None,
            pending: Vec::new(),
            unusable,
        }
    }

    fn data_end(&self) -> f64 {
        self.runs
            .last()
            .map(|r| r.t_end())
            .unwrap_or(f64::NEG_INFINITY)
    }
}

/// Incremental passage assembler.
pub struct Assembler {
    line: Line,
    opts: AssemblerOptions,
    /// Reference time (ns) of the relative time axis: the first stamp seen.
    t_ref_ns: Option<u64>,
    positions: Vec<TrackPoint>,
    /// The most recent intervals between fixes (s), for the stream's typical interval.
    position_dts: std::collections::VecDeque<f64>,
    /// Duration of the longest chunk seen so far, s.
    longest_chunk_s: f64,
    position_offset: f64,
    /// Times of position gaps and clock jumps: (t_from, t_to, why).
    position_breaks: Vec<(f64, f64, String)>,
    /// +1 when chainage increases in the direction of travel, -1 otherwise.
    direction: f64,
    /// The direction is known once the train has moved `DIRECTION_SET_M` from the first fix;
    /// sensors are placed on the track only then.
    direction_known: bool,
    /// Chainage of the furthest progress in the current direction (reversal hysteresis).
    direction_anchor: Option<f64>,
    /// Section the leading wheelset is in, and how often the train entered each section:
    /// every sensor's passage is numbered by the train passage it belongs to.
    lead_inside: Option<usize>,
    section_entries: Vec<u32>,
    sensors: BTreeMap<String, SensorState>,
    last_log_time_ns: u64,
    warnings: Vec<String>,
    dropped_positions: usize,
    pool: SamplePool,
    /// Passages left for their consumer to materialise.
    defer: bool,
}

impl Assembler {
    pub fn new(line: Line, opts: AssemblerOptions) -> Assembler {
        Assembler {
            line,
            opts,
            t_ref_ns: None,
            positions: Vec::new(),
            position_dts: std::collections::VecDeque::new(),
            longest_chunk_s: 0.0,
            position_offset: 0.0,
            position_breaks: Vec::new(),
            direction: 1.0,
            direction_known: false,
            direction_anchor: None,
            lead_inside: None,
            section_entries: Vec::new(),
            sensors: BTreeMap::new(),
            last_log_time_ns: 0,
            warnings: Vec::new(),
            dropped_positions: 0,
            pool: SamplePool::default(),
            defer: false,
        }
    }

    /// The pool the passages' sample buffers come from; give consumed passages back to it.
    pub fn sample_pool(&self) -> SamplePool {
        self.pool.clone()
    }

    pub fn line(&self) -> &Line {
        &self.line
    }

    /// The reference time (ns) that relative times count from, once known.
    pub fn reference_time_ns(&self) -> Option<u64> {
        self.t_ref_ns
    }

    /// Warning lines collected since the last call (one per anomaly).
    pub fn take_warnings(&mut self) -> Vec<String> {
        std::mem::take(&mut self.warnings)
    }

    fn rel_time(&mut self, stamp_ns: u64) -> f64 {
        let r = *self.t_ref_ns.get_or_insert(stamp_ns);
        (stamp_ns as i128 - r as i128) as f64 * 1e-9
    }

    fn log_s(ns: u64) -> f64 {
        ns as f64 * 1e-9
    }

    /// Takes one position fix; returns the passages it completes.
    pub fn push_position(&mut self, log_time_ns: u64, p: &TrackPosition) -> Vec<Passage> {
        self.last_log_time_ns = self.last_log_time_ns.max(log_time_ns);
        if !(p.chainage_m.is_finite() && p.speed_mps.is_finite() && p.speed_mps >= 0.0) {
            self.dropped_positions += 1;
            self.warnings.push(format!(
                "position at log time {:.3} s: chainage {} / speed {} is not a finite chainage with speed >= 0; fix dropped",
                Self::log_s(log_time_ns),
                p.chainage_m,
                p.speed_mps
            ));
            return Vec::new();
        }
        let mut t = self.rel_time(p.header.stamp.as_nanos()) + self.position_offset;
        if let Some(last) = self.positions.last().copied() {
            if t <= last.t {
                if last.t - t < 1e-6 {
                    return Vec::new(); // duplicate fix
                }
                // Clock jumped backwards: continue the time axis after the last fix.
                let dt = self.nominal_position_dt();
                let shift = last.t + dt - t;
                self.position_offset += shift;
                self.warnings.push(format!(
                    "position at log time {:.3} s: header stamp went back {:.3} s; time axis continued after the last fix",
                    Self::log_s(log_time_ns),
                    shift - dt
                ));
                self.position_breaks.push((
                    last.t,
                    last.t + dt,
                    "clock jump in position stamps".into(),
                ));
                t += shift;
            } else if let Some(limit) = (t - last.t > self.opts.max_position_gap_s
                || self.opts.max_position_gap_s.is_nan())
            // The limit is never below max_position_gap_s: only a longer interval can exceed
            // it (spares a median of the recent intervals per fix; a NaN option still takes
            // the median, which `f64::max` then keeps).
            .then(|| self.position_gap_limit())
            .flatten()
            .filter(|&limit| t - last.t > limit)
            {
                self.warnings.push(format!(
                    "position at log time {:.3} s: no fix for {:.3} s (expected at most {:.3} s); chainage interpolated over the gap",
                    Self::log_s(log_time_ns),
                    t - last.t,
                    limit
                ));
                self.position_breaks.push((
                    last.t,
                    t,
                    format!("position gap of {:.2} s", t - last.t),
                ));
            }
        }
        if let Some(last) = self.positions.last() {
            if self.position_dts.len() == POSITION_DT_HISTORY {
                self.position_dts.pop_front();
            }
            self.position_dts.push_back(t - last.t);
        }
        self.update_direction(log_time_ns, p.chainage_m);
        let point = TrackPoint {
            t,
            x: p.chainage_m,
            v: p.speed_mps,
        };
        self.positions.push(point);
        if self.direction_known {
            self.advance_lead(point.x);
            self.advance_sections(point);
        }
        self.collect_ready(false)
    }

    /// Direction of travel with hysteresis: set once the train has moved `DIRECTION_SET_M`
    /// from the first fix; reversed only after `DIRECTION_REVERSE_M` of net travel backwards
    /// (position jitter at a standstill must not flip it).
    fn update_direction(&mut self, log_time_ns: u64, x: f64) {
        let anchor = *self.direction_anchor.get_or_insert(x);
        let d = x - anchor;
        if !self.direction_known {
            if d.abs() >= DIRECTION_SET_M {
                self.direction = d.signum();
                self.direction_known = true;
                self.direction_anchor = Some(x);
            }
        } else if d * self.direction > 0.0 {
            self.direction_anchor = Some(x);
        } else if -d * self.direction >= DIRECTION_REVERSE_M {
            self.direction = -self.direction;
            self.direction_anchor = Some(x);
            self.warnings.push(format!(
                "position at log time {:.3} s: the train reversed (chainage now {})",
                Self::log_s(log_time_ns),
                if self.direction > 0.0 {
                    "increasing"
                } else {
                    "decreasing"
                }
            ));
        }
    }

    /// Section membership of coordinate `xs` with hysteresis: staying in `cur` until `xs` is
    /// `BOUNDARY_HYSTERESIS_M` outside it.
    fn section_with_hysteresis(&self, cur: Option<usize>, xs: f64) -> Option<usize> {
        let now = self.line.section_at(xs);
        match cur {
            Some(i) if now != Some(i) => {
                let s = &self.line.sections[i];
                let outside = (s.start_m - xs).max(xs - s.end_m);
                if outside > BOUNDARY_HYSTERESIS_M {
                    now
                } else {
                    Some(i)
                }
            }
            _ => now,
        }
    }

    /// Tracks which section the leading wheelset is in and counts the train's entries.
    fn advance_lead(&mut self, x: f64) {
        if self.section_entries.len() != self.line.sections.len() {
            self.section_entries = vec![0; self.line.sections.len()];
        }
        let now = self.section_with_hysteresis(self.lead_inside, x);
        if now != self.lead_inside {
            if let Some(j) = now {
                self.section_entries[j] += 1;
            }
            self.lead_inside = now;
        }
    }

    /// The train passage a sensor entering section `j` belongs to.
    fn passage_index(&self, info: &SensorInfo, j: usize) -> u32 {
        let entries = self.section_entries.get(j).copied().unwrap_or(0);
        match info.location {
            Location::AxleBox => entries.saturating_sub(1),
            // A rail sensor's window may open before the leading wheelset enters the section.
            Location::Rail if self.lead_inside == Some(j) => entries.saturating_sub(1),
            Location::Rail => entries,
        }
    }

    /// The latest time the sensor's coordinate crossed `boundary` (m), by scanning the fixes
    /// backwards; None if no crossing is stored.
    fn boundary_time(&self, info: &SensorInfo, boundary: f64) -> Option<f64> {
        let pos = &self.positions;
        let n = pos.len();
        let lo = n.saturating_sub(20_000);
        for k in (lo + 1..n).rev() {
            let (a, b) = (pos[k - 1], pos[k]);
            let (xa, xb) = (
                self.sensor_coordinate(info, a.x),
                self.sensor_coordinate(info, b.x),
            );
            if (xa - boundary) * (xb - boundary) <= 0.0 && xa != xb {
                let f = ((boundary - xa) / (xb - xa)).clamp(0.0, 1.0);
                return Some(a.t + f * (b.t - a.t));
            }
        }
        None
    }

    /// The stream's typical interval between fixes: the median of the recent intervals (s).
    fn typical_position_dt(&self) -> Option<f64> {
        if self.position_dts.is_empty() {
            return None;
        }
        let mut d: Vec<f64> = self.position_dts.iter().copied().collect();
        d.sort_by(f64::total_cmp);
        Some(d[d.len() / 2])
    }

    /// The longest interval between fixes that is not a gap: `max_position_gap_s`, or more for
    /// a stream whose fixes are slower than that by design (1–2 Hz GNSS); `None` before the
    /// stream's rate is known (second fix).
    fn position_gap_limit(&self) -> Option<f64> {
        self.typical_position_dt()
            .map(|dt| self.opts.max_position_gap_s.max(POSITION_GAP_FACTOR * dt))
    }

    fn nominal_position_dt(&self) -> f64 {
        self.typical_position_dt()
            .map(|dt| dt.clamp(1e-3, 1.0))
            .unwrap_or(0.01)
    }

    /// The output name of a new axis stream: the plain `sensor_id` for the vertical axis and
    /// for the first axis seen under an id; `id:lateral` / `id:longitudinal` for a further
    /// non-vertical axis of the same id. A vertical axis arriving after another axis of its
    /// id takes the plain name, and the other is renamed for its later passages.
    fn name_axis_stream(&mut self, state: &mut SensorState) {
        let id = state.info.sensor_id.clone();
        let vertical = state.info.axis == 0;
        let siblings: Vec<String> = self
            .sensors
            .keys()
            .filter(|k| k.starts_with(&sensor_key_prefix(&id)))
            .cloned()
            .collect();
        if siblings.is_empty() {
            return;
        }
        if vertical {
            for k in siblings {
                if let Some(s) = self.sensors.get_mut(&k) {
                    if s.info.sensor_id == id {
                        s.info.sensor_id = format!("{id}:{}", axis_name(s.info.axis));
                    }
                }
            }
        } else {
            state.info.sensor_id = format!("{id}:{}", axis_name(state.info.axis));
        }
    }

    /// Takes one accelerometer chunk; returns the passages it completes.
    pub fn push_accel(&mut self, log_time_ns: u64, c: &AccelChunk) -> Vec<Passage> {
        self.push_chunk(log_time_ns, c, c.samples.clone())
    }

    /// [`Assembler::push_accel`] taking the chunk: its samples are kept as they are, not
    /// copied.
    pub fn push_accel_owned(&mut self, log_time_ns: u64, mut c: AccelChunk) -> Vec<Passage> {
        let samples = std::mem::take(&mut c.samples);
        self.push_chunk(log_time_ns, &c, samples)
    }

    /// Defer copying samples and densifying tracks to whoever consumes the passages (each
    /// calls [`Passage::materialise`]), so that this work leaves the assembling thread.
    pub fn defer_materialisation(&mut self, on: bool) {
        self.defer = on;
    }

    /// The chunk `c` with `samples` in place of its own (which are not looked at).
    fn push_chunk(&mut self, log_time_ns: u64, c: &AccelChunk, samples: Vec<f32>) -> Vec<Passage> {
        self.last_log_time_ns = self.last_log_time_ns.max(log_time_ns);
        let log_s = Self::log_s(log_time_ns);
        if !(c.sample_rate_hz.is_finite() && c.sample_rate_hz > 0.0) {
            self.warnings.push(format!(
                "sensor {} chunk at log time {log_s:.3} s: sample rate {} Hz is not a positive number; chunk dropped",
                c.sensor_id, c.sample_rate_hz
            ));
            return Vec::new();
        }
        if samples.is_empty() {
            return Vec::new();
        }
        let t0_raw = self.rel_time(c.header.stamp.as_nanos());
        // One stream per (sensor_id, axis): a triaxial sensor may send its axes under one id.
        let key = sensor_key(&c.sensor_id, c.axis);
        if !self.sensors.contains_key(&key) {
            let state = match self.new_sensor(c) {
                Ok(s) => s,
                Err(why) => {
                    self.warnings.push(format!(
                        "sensor {} chunk at log time {log_s:.3} s: {why}; sensor ignored",
                        c.sensor_id
                    ));
                    SensorState::new(
                        SensorInfo {
                            sensor_id: c.sensor_id.clone(),
                            location: Location::AxleBox,
                            side: Side::Left,
                            axis: c.axis,
                            wheelset: c.wheelset,
                            mount_chainage_m: f64::NAN,
                        },
                        true,
                    )
                }
            };
            let mut state = state;
            self.name_axis_stream(&mut state);
            self.sensors.insert(key.clone(), state);
            // Place the new sensor where the train was at its first sample, and follow it
            // through the fixes received since (a long first chunk, or a sensor that starts
            // inside a section at speed, must not lose the sections passed meanwhile).
            if self.direction_known {
                let k0 = self
                    .positions
                    .partition_point(|p| p.t <= t0_raw)
                    .saturating_sub(1);
                let fixes: Vec<TrackPoint> = self.positions[k0..].to_vec();
                for p in fixes {
                    self.advance_one(&key, p);
                }
            }
        }
        let chunk_s = samples.len() as f64 / c.sample_rate_hz;
        if chunk_s > self.longest_chunk_s {
            self.longest_chunk_s = chunk_s;
        }
        let mut warns = Vec::new();
        {
            let s = self.sensors.get_mut(&key).expect("inserted above");
            if s.unusable {
                return Vec::new();
            }
            let fs = c.sample_rate_hz;
            let mut t0 = t0_raw + s.clock_offset;
            let non_finite = samples.iter().filter(|v| !v.is_finite()).count();
            let chunk = std::sync::Arc::new(ChunkSamples {
                samples,
                finite: non_finite == 0,
            });
            if non_finite > 0 {
                warns.push(format!(
                    "sensor {} chunk at log time {log_s:.3} s: {non_finite} of {} samples are NaN/Inf; they are left out",
                    c.sensor_id,
                    chunk.samples.len()
                ));
                s.breaks
                    .push((t0, format!("{non_finite} non-finite samples")));
            }
            match s.runs.last_mut() {
                // A per-chunk measured rate (20479.98 Hz) is the same rate; a real change of
                // the sampling rate is far larger than RATE_TOLERANCE.
                Some(run) if (run.fs - fs).abs() > RATE_TOLERANCE * fs => {
                    warns.push(format!(
                        "sensor {} chunk at log time {log_s:.3} s: sample rate changed from {} Hz to {} Hz; a new segment starts",
                        c.sensor_id, run.fs, fs
                    ));
                    s.breaks
                        .push((t0, format!("sample rate changed {} -> {} Hz", run.fs, fs)));
                    s.runs.push(Run::new(t0, fs, chunk));
                }
                Some(run) => {
                    let expected = run.t_end();
                    // Stamps with a little jitter continue the run on its own time axis; a lost
                    // chunk (a whole chunk length) is a gap, a real clock jump a jump.
                    let tol =
                        (0.5 / fs).max(STAMP_JITTER_FRACTION * chunk.samples.len() as f64 / fs);
                    if (t0 - expected).abs() <= tol {
                        run.extend(chunk);
                    } else if t0 < expected {
                        // Backwards clock jump (or overlap): continue this sensor's time axis.
                        let shift = expected - t0;
                        s.clock_offset += shift;
                        t0 += shift;
                        warns.push(format!(
                            "sensor {} chunk at log time {log_s:.3} s: header stamp went back {:.4} s; time axis continued after the previous chunk",
                            c.sensor_id, shift
                        ));
                        s.breaks.push((t0, "clock jump in sample stamps".into()));
                        run.extend(chunk);
                    } else {
                        let gap = t0 - expected;
                        warns.push(format!(
                            "sensor {} chunk at log time {log_s:.3} s: {:.4} s of samples missing before this chunk (gap)",
                            c.sensor_id, gap
                        ));
                        s.breaks
                            .push((expected, format!("sample gap of {gap:.3} s")));
                        s.runs.push(Run::new(t0, fs, chunk));
                    }
                }
                None => s.runs.push(Run::new(t0, fs, chunk)),
            }
        }
        self.warnings.extend(warns);
        self.collect_ready(false)
    }

    fn new_sensor(&self, c: &AccelChunk) -> Result<SensorState, String> {
        let side = Side::from_msg(c.side)
            .ok_or_else(|| format!("side {} is not 0 (left) or 1 (right)", c.side))?;
        let location = match c.location {
            AccelChunk::LOCATION_AXLE_BOX => Location::AxleBox,
            AccelChunk::LOCATION_RAIL => Location::Rail,
            other => return Err(format!("location {other} is not 0 (axle box) or 1 (rail)")),
        };
        match location {
            Location::AxleBox => {
                let n = self.line.vehicle.wheelset_offsets_m.len();
                if c.wheelset == 0 || c.wheelset as usize > n {
                    return Err(format!(
                        "wheelset {} is outside 1..={n} of vehicle `{}`",
                        c.wheelset, self.line.vehicle_key
                    ));
                }
            }
            Location::Rail => {
                if !c.chainage_m.is_finite() {
                    return Err("rail sensor without a finite mounting chainage_m".into());
                }
                if self.line.section_at(c.chainage_m).is_none() {
                    return Err(format!(
                        "rail sensor at chainage {} m lies in no section of the line",
                        c.chainage_m
                    ));
                }
            }
        }
        Ok(SensorState::new(
            SensorInfo {
                sensor_id: c.sensor_id.clone(),
                location,
                side,
                axis: c.axis,
                wheelset: c.wheelset,
                mount_chainage_m: if location == Location::Rail {
                    c.chainage_m
                } else {
                    f64::NAN
                },
            },
            false,
        ))
    }

    /// The chainage that decides which section a sensor is in, for a leading-wheelset fix.
    /// Rail sensors: a virtual coordinate that is inside the sensor's section exactly while
    /// the train is within the window around the sensor.
    fn sensor_coordinate(&self, info: &SensorInfo, x_lead: f64) -> f64 {
        match info.location {
            Location::AxleBox => {
                let off = self.line.vehicle.wheelset_offsets_m[info.wheelset as usize - 1];
                x_lead - self.direction * off
            }
            Location::Rail => x_lead,
        }
    }

    /// Which section (if any) the sensor is in for coordinate `xs`.
    fn section_of(&self, info: &SensorInfo, xs: f64) -> Option<usize> {
        match info.location {
            Location::AxleBox => self.line.section_at(xs),
            Location::Rail => {
                let c = info.mount_chainage_m;
                let length = *self.line.vehicle.wheelset_offsets_m.last().unwrap_or(&0.0);
                let w = self.opts.rail_window_m;
                // Travelling towards increasing chainage: leading from c - w to c + length + w.
                let (lo, hi) = if self.direction >= 0.0 {
                    (c - w, c + length + w)
                } else {
                    (c - length - w, c + w)
                };
                if xs >= lo && xs < hi {
                    self.line.section_at(c)
                } else {
                    None
                }
            }
        }
    }

    fn advance_sections(&mut self, p: TrackPoint) {
        let ids: Vec<String> = self.sensors.keys().cloned().collect();
        for id in ids {
            self.advance_one(&id, p);
        }
    }

    fn advance_one(&mut self, id: &str, p: TrackPoint) {
        let info = match self.sensors.get(id) {
            Some(s) if !s.unusable => s.info.clone(),
            _ => return,
        };
        let xs = self.sensor_coordinate(&info, p.x);
        // Samples arrive a chunk at a time: wait at least two chunk lengths for them.
        let wait = self.opts.sample_wait_s.max(2.0 * self.longest_chunk_s);
        let (cur, prev_x) = {
            let s = &self.sensors[id];
            (s.inside.as_ref().map(|i| i.section_idx), s.last_x)
        };
        let now = match info.location {
            Location::AxleBox => self.section_with_hysteresis(cur, xs),
            Location::Rail => self.section_of(&info, xs),
        };
        let mut new_inside: Option<Option<Inside>> = None;
        let mut pending = None;
        if cur != now {
            if let Some(i) = self.sensors[id].inside.as_ref() {
                let sec = &self.line.sections[i.section_idx];
                let t_exit = match info.location {
                    Location::AxleBox => {
                        let boundary = if xs >= sec.end_m {
                            sec.end_m
                        } else {
                            sec.start_m
                        };
                        self.boundary_time(&info, boundary).unwrap_or(p.t)
                    }
                    Location::Rail => p.t,
                };
                pending = Some(Pending {
                    section_idx: i.section_idx,
                    passage_idx: i.passage_idx,
                    t_entry: i.t_entry,
                    t_exit: t_exit.max(i.t_entry),
                    clean: i.entered_cleanly,
                    deadline: p.t + wait,
                });
            }
            new_inside = Some(now.map(|si| {
                let sec = &self.line.sections[si];
                // The boundary the sensor came in by follows from the direction of travel, not
                // from the previous fix: with the boundary hysteresis that fix may already lie
                // inside this section.
                let t_entry = match (info.location, prev_x) {
                    (Location::AxleBox, Some(_)) => {
                        let boundary = if self.direction >= 0.0 {
                            sec.start_m
                        } else {
                            sec.end_m
                        };
                        self.boundary_time(&info, boundary).unwrap_or(p.t)
                    }
                    _ => p.t,
                };
                Inside {
                    section_idx: si,
                    passage_idx: self.passage_index(&info, si),
                    t_entry,
                    entered_cleanly: prev_x.is_some() || self.near_edge(&info, si, xs, true),
                }
            }));
        }
        let s = self.sensors.get_mut(id).expect("known sensor");
        if let Some(pd) = pending {
            s.pending.push(pd);
        }
        if let Some(ni) = new_inside {
            s.inside = ni;
        }
        s.last_x = Some((p.t, xs));
    }

    /// True when coordinate `xs` is within the edge slack of the section's entry boundary
    /// (`entry`) or exit boundary in the direction of travel. Rail sensors: never.
    fn near_edge(&self, info: &SensorInfo, section_idx: usize, xs: f64, entry: bool) -> bool {
        if info.location == Location::Rail {
            return false;
        }
        let s = &self.line.sections[section_idx];
        let boundary = match (entry, self.direction >= 0.0) {
            (true, true) | (false, false) => s.start_m,
            _ => s.end_m,
        };
        (xs - boundary).abs() <= self.opts.edge_slack_m
    }

    /// Closes every passage still open (end of the bag): open sections become incomplete
    /// unless the run ended within the edge slack of the section's end.
    pub fn finish(&mut self) -> Vec<Passage> {
        let t_last = self.positions.last().map(|p| p.t).unwrap_or(0.0);
        let ids: Vec<String> = self.sensors.keys().cloned().collect();
        for id in ids {
            let (info, inside, last_x) = {
                let s = &self.sensors[&id];
                (
                    s.info.clone(),
                    s.inside
                        .as_ref()
                        .map(|i| (i.section_idx, i.passage_idx, i.t_entry, i.entered_cleanly)),
                    s.last_x,
                )
            };
            if let Some((si, passage_idx, t_entry, entered)) = inside {
                let exit_ok = last_x.is_some_and(|(_, xs)| self.near_edge(&info, si, xs, false));
                let s = self.sensors.get_mut(&id).expect("known sensor");
                s.inside = None;
                s.pending.push(Pending {
                    section_idx: si,
                    passage_idx,
                    t_entry,
                    t_exit: t_last,
                    clean: entered && exit_ok,
                    deadline: f64::NEG_INFINITY,
                });
            }
        }
        self.collect_ready(true)
    }

    fn collect_ready(&mut self, flush: bool) -> Vec<Passage> {
        let now = self
            .positions
            .last()
            .map(|p| p.t)
            .unwrap_or(f64::NEG_INFINITY);
        let mut ready: Vec<(String, Pending)> = Vec::new();
        for (id, s) in self.sensors.iter_mut() {
            let end = s.data_end();
            let mut keep = Vec::new();
            for pd in s.pending.drain(..) {
                if flush || end >= pd.t_exit || now > pd.deadline {
                    ready.push((id.clone(), pd));
                } else {
                    keep.push(pd);
                }
            }
            s.pending = keep;
        }
        if ready.is_empty() {
            return Vec::new();
        }
        let mut out = Vec::with_capacity(ready.len());
        for (id, pd) in ready {
            if let Some(p) = self.build_passage(&id, &pd) {
                out.push(p);
            }
        }
        self.prune();
        out
    }

    fn build_passage(&mut self, id: &str, pd: &Pending) -> Option<Passage> {
        let s = self.sensors.get_mut(id)?;
        let passage_idx = pd.passage_idx;
        let (t_a, t_b) = (pd.t_entry, pd.t_exit);
        let mut issues = Vec::new();
        if !pd.clean {
            issues.push("passage not observed from section start to end".to_string());
        }
        // Samples inside [t_a, t_b], split at non-finite values (as pieces of the received
        // chunks: copied out by `Passage::materialise`).
        let mut segments = Vec::new();
        let mut covered = 0.0;
        let mut rate_counts: BTreeMap<u64, usize> = BTreeMap::new();
        for run in &s.runs {
            let fs = run.fs;
            let i0 = (((t_a - run.t0) * fs).ceil().max(0.0)) as usize;
            let i1 = (((t_b - run.t0) * fs).floor() + 1.0).clamp(0.0, run.len as f64) as usize;
            if i0 >= i1 {
                continue;
            }
            covered += (i1 - i0) as f64 / fs;
            let pieces = run.pieces(i0, i1);
            for (a, b) in finite_stretches(&pieces, i0) {
                segments.push(PlannedSegment {
                    t0: run.t0 + a as f64 / fs,
                    sample_rate_hz: fs,
                    pieces: cut_pieces(&pieces, i0, a, b),
                });
                *rate_counts.entry(fs.to_bits()).or_insert(0) += b - a;
            }
        }
        let duration = (t_b - t_a).max(0.0);
        if covered < duration - 2.0 / segments.first().map(|g| g.sample_rate_hz).unwrap_or(1.0) {
            issues.push(format!(
                "samples cover {covered:.2} s of the {duration:.2} s passage"
            ));
        }
        for (t, why) in &s.breaks {
            if *t >= t_a && *t <= t_b {
                issues.push(format!("{why} at {t:.3} s"));
            }
        }
        if rate_counts.len() > 1 {
            // Keep the segments of the dominant rate; the PSD needs one bin spacing.
            let (&best, _) = rate_counts
                .iter()
                .max_by_key(|(_, n)| **n)
                .expect("non-empty");
            segments.retain(|g| g.sample_rate_hz.to_bits() == best);
        }
        for (a, b, why) in &self.position_breaks {
            if *b >= t_a && *a <= t_b {
                issues.push(format!("{why} at {a:.3} s"));
            }
        }
        let info = s.info.clone();
        let track = self.track_spec(&info, t_a, t_b);
        let span_check = (info.location == Location::AxleBox).then(|| {
            let length = self.line.sections[pd.section_idx].length_m();
            let min_span = length - 2.0 * self.opts.edge_slack_m - 2.0 * BOUNDARY_HYSTERESIS_M;
            (length, min_span)
        });
        let mut passage = Passage {
            section_idx: pd.section_idx,
            passage_idx,
            sensor: info,
            t_start: t_a,
            t_end: t_b,
            segments: Vec::new(),
            track: Vec::new(),
            mean_speed_mps: 0.0,
            decided_log_time_ns: self.last_log_time_ns,
            complete: false,
            issues,
            deferred: Some(Box::new(Deferred {
                segments,
                track,
                span_check,
                pool: self.pool.clone(),
            })),
        };
        if !self.defer {
            passage.materialise();
        }
        Some(passage)
    }

    /// The fixes that densify into the sensor's chainage track over [t_a, t_b] (see
    /// [`densify_track`]); None when there is no track.
    fn track_spec(&self, info: &SensorInfo, t_a: f64, t_b: f64) -> Option<TrackSpec> {
        let pos = &self.positions;
        if pos.len() < 2 || t_b <= t_a {
            return None;
        }
        let w = self.opts.track_smoothing_s;
        // The passage's fixes plus the smoothing margin either side.
        let lo = pos.partition_point(|p| p.t < t_a - w).saturating_sub(1);
        let hi = (pos.partition_point(|p| p.t < t_b) + 1).min(pos.len());
        let offset = match info.location {
            Location::AxleBox => self.line.vehicle.wheelset_offsets_m[info.wheelset as usize - 1],
            Location::Rail => 0.0,
        };
        Some(TrackSpec {
            fixes: pos[lo..hi].to_vec(),
            dir: self.direction,
            offset,
            smoothing_s: w,
            step_s: self.opts.track_step_s,
            max_gap_s: self.opts.max_position_gap_s,
        })
    }

    /// Drops positions and samples that no open or pending passage can need any more.
    fn prune(&mut self) {
        let margin = 1.0;
        let latest = self.positions.last().map(|p| p.t).unwrap_or(0.0);
        let mut keep_pos_from = latest - margin;
        for s in self.sensors.values_mut() {
            let mut keep_from = s.inside.as_ref().map(|i| i.t_entry).unwrap_or(latest);
            for pd in &s.pending {
                keep_from = keep_from.min(pd.t_entry);
            }
            keep_pos_from = keep_pos_from.min(keep_from - margin);
            let keep_from = keep_from - margin;
            s.runs.retain(|r| r.t_end() >= keep_from);
            if let Some(r) = s.runs.first_mut() {
                let drop = ((keep_from - r.t0) * r.fs).floor();
                if drop > 4096.0 {
                    r.drop_front(drop as usize);
                }
            }
            s.breaks.retain(|(t, _)| *t >= keep_from);
        }
        let cut = self
            .positions
            .partition_point(|p| p.t < keep_pos_from)
            .saturating_sub(2);
        if cut > 1024 {
            self.positions.drain(..cut);
        }
        self.position_breaks.retain(|(_, b, _)| *b >= keep_pos_from);
    }
}

/// The sensor's chainage track over [t_a, t_b], densified to `spec.step_s`, with the
/// chainage made increasing in time.
///
/// Position fixes carry jitter (GNSS, timestamp jitter: centimetres), which would smear
/// short wavelengths in the distance domain, while the reported speed (tachometer) is
/// smooth. So the track is dead reckoning — the integral of the reported speed, exact for
/// piecewise-linear speed — corrected by the fixes: the residual fix − dead reckoning is
/// averaged over ±`spec.smoothing_s` (it holds only slow drift, e.g. a worn-wheel scale
/// error) and added back. Where the two disagree by more than 0.5 m (speeds not
/// trustworthy) the fixes are used directly (cubic Hermite through them).
fn densify_track(
    fixes: &[TrackPoint],
    t_a: f64,
    t_b: f64,
    spec: &TrackSpec,
    pool: &SamplePool,
) -> Vec<TrackPoint> {
    let w = spec.smoothing_s;
    let (dir, offset) = (spec.dir, spec.offset);
    // Dead reckoning along the direction of travel and its residual against the fixes.
    let mut dead = Vec::with_capacity(fixes.len());
    let mut acc = fixes[0].x;
    dead.push(acc);
    for w2 in fixes.windows(2) {
        acc += dir * 0.5 * (w2[0].v + w2[1].v) * (w2[1].t - w2[0].t);
        dead.push(acc);
    }
    let resid: Vec<f64> = fixes.iter().zip(&dead).map(|(f, d)| f.x - d).collect();
    let mut smooth = Vec::with_capacity(fixes.len());
    let (mut j0, mut j1, mut sum) = (0usize, 0usize, 0.0);
    for i in 0..fixes.len() {
        while j1 < fixes.len() && fixes[j1].t <= fixes[i].t + w {
            sum += resid[j1];
            j1 += 1;
        }
        while fixes[j0].t < fixes[i].t - w {
            sum -= resid[j0];
            j0 += 1;
        }
        smooth.push(sum / (j1 - j0) as f64);
    }
    let consistent = resid.iter().zip(&smooth).all(|(r, s)| (r - s).abs() <= 0.5);
    let step = spec.step_s;
    // Sized once (growing a multi-megabyte track by doubling cost more than filling it):
    // the points of the fix intervals the loop below keeps, and the last point.
    let kept = |a: &TrackPoint, b: &TrackPoint| {
        !(b.t - a.t <= 0.0 || b.t < t_a - step || a.t > t_b + step)
    };
    let capacity = fixes
        .windows(2)
        .filter(|w| kept(&w[0], &w[1]))
        .map(|w| (((w[1].t - w[0].t) / step).ceil() as usize).max(1))
        .fold(1usize, usize::saturating_add);
    let mut out = pool.take_track(capacity);
    for i in 0..fixes.len() - 1 {
        let (a, b) = (fixes[i], fixes[i + 1]);
        let h = b.t - a.t;
        if !kept(&a, &b) {
            continue;
        }
        let n = ((h / step).ceil() as usize).max(1);
        let (va, vb) = (dir * a.v, dir * b.v);
        let gap = h > spec.max_gap_s;
        for k in 0..n {
            let s = k as f64 / n as f64;
            let tau = s * h;
            let x = if consistent {
                // Speed linear over the step: position quadratic; residual linear.
                dead[i]
                    + va * tau
                    + 0.5 * (vb - va) * tau * s
                    + smooth[i]
                    + s * (smooth[i + 1] - smooth[i])
            } else if gap {
                a.x + s * (b.x - a.x)
            } else {
                let (h00, h10, h01, h11) = (
                    2.0 * s.powi(3) - 3.0 * s * s + 1.0,
                    s.powi(3) - 2.0 * s * s + s,
                    -2.0 * s.powi(3) + 3.0 * s * s,
                    s.powi(3) - s * s,
                );
                h00 * a.x + h10 * h * va + h01 * b.x + h11 * h * vb
            };
            out.push(TrackPoint {
                t: a.t + tau,
                x: dir * (x - dir * offset),
                v: a.v + s * (b.v - a.v),
            });
        }
    }
    let (last, last_x) = {
        let i = fixes.len() - 1;
        let x = if consistent {
            dead[i] + smooth[i]
        } else {
            fixes[i].x
        };
        (fixes[i], x)
    };
    out.push(TrackPoint {
        t: last.t,
        x: dir * (last_x - dir * offset),
        v: last.v,
    });
    // Enforce strictly increasing chainage (a standing train or noise can violate it).
    let mut last_x: Option<f64> = None;
    out.retain(|p| {
        let keep = !last_x.is_some_and(|q| p.x <= q);
        if keep {
            last_x = Some(p.x);
        }
        keep
    });
    out
}

/// Index of the first NaN or infinite value in `x`: blocks of 64 checked without branches
/// (vectorised), the position looked for only in the block that has one.
fn first_non_finite(x: &[f32]) -> Option<usize> {
    const BLOCK: usize = 64;
    const EXPONENT: u32 = 0x7f80_0000;
    for (b, block) in x.chunks(BLOCK).enumerate() {
        // A value is NaN or infinite exactly when its exponent bits are all ones, the
        // largest the mask can give (an integer maximum vectorises; a float sum would not).
        let top = block.iter().map(|v| v.to_bits() & EXPONENT).max();
        if top == Some(EXPONENT) {
            return block
                .iter()
                .position(|v| !v.is_finite())
                .map(|p| b * BLOCK + p);
        }
    }
    None
}

/// Key of one accelerometer stream: (sensor_id, axis).
fn sensor_key(sensor_id: &str, axis: u8) -> String {
    format!("{}{axis}", sensor_key_prefix(sensor_id))
}

/// The common start of the keys of every axis stream of `sensor_id`.
fn sensor_key_prefix(sensor_id: &str) -> String {
    format!("{sensor_id}\u{1f}")
}

/// Name of an AccelChunk axis (contract §1 constants).
fn axis_name(axis: u8) -> String {
    match axis {
        0 => "vertical".into(),
        1 => "lateral".into(),
        2 => "longitudinal".into(),
        a => format!("axis{a}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The blocked scan finds what a plain left-to-right scan finds: NaN, ±∞ or nothing,
    /// at every position within and across blocks, on signals of every length up to 200.
    #[test]
    fn first_non_finite_is_the_plain_scan() {
        let plain = |x: &[f32]| x.iter().position(|v| !v.is_finite());
        for n in 0..200usize {
            let base: Vec<f32> = (0..n)
                .map(|i| ((i * 37 % 101) as f32 - 50.0) * 1e3)
                .collect();
            assert_eq!(first_non_finite(&base), None, "n {n}");
            for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
                for at in (0..n).step_by(7).chain(n.checked_sub(1)) {
                    let mut x = base.clone();
                    x[at] = bad;
                    if at + 70 < n {
                        x[at + 70] = f32::NAN;
                    }
                    assert_eq!(first_non_finite(&x), plain(&x), "n {n} at {at} {bad}");
                    assert_eq!(first_non_finite(&x), Some(at));
                }
            }
        }
        // The largest finite values are finite.
        assert_eq!(
            first_non_finite(&[f32::MAX, f32::MIN, f32::MIN_POSITIVE]),
            None
        );
    }

    /// A small deterministic generator for the tests below.
    fn lcg(state: &mut u64) -> u64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        *state >> 33
    }

    /// A run's pieces and its finite stretches are those of the same samples held flat: random
    /// chunk sizes, non-finite values at random places (some at chunk edges, some chunks all
    /// non-finite), front drops, every range checked against a plain scan of the flat copy.
    #[test]
    fn run_pieces_and_finite_stretches_are_the_flat_ones() {
        let mut seed = 7u64;
        for case in 0..40 {
            let mut flat: Vec<f32> = Vec::new();
            let mut run: Option<Run> = None;
            let mut dropped = 0usize;
            for k in 0..(5 + case % 7) {
                let n = 1 + (lcg(&mut seed) % 40) as usize;
                let mut x: Vec<f32> = (0..n).map(|i| (flat.len() + i) as f32).collect();
                match lcg(&mut seed) % 5 {
                    0 => x.iter_mut().for_each(|v| *v = f32::NAN),
                    1 => {
                        let at = (lcg(&mut seed) as usize) % n;
                        x[at] = f32::INFINITY;
                        x[0] = f32::NAN;
                    }
                    2 => {
                        let at = (lcg(&mut seed) as usize) % n;
                        x[at] = f32::NEG_INFINITY;
                        x[n - 1] = f32::NAN;
                    }
                    _ => {}
                }
                flat.extend_from_slice(&x);
                let finite = x.iter().all(|v| v.is_finite());
                let c = std::sync::Arc::new(ChunkSamples { samples: x, finite });
                match &mut run {
                    None => run = Some(Run::new(0.0, 1.0, c)),
                    Some(r) => r.extend(c),
                }
                if k == 3 {
                    let d = (lcg(&mut seed) % 30) as usize;
                    let r = run.as_mut().unwrap();
                    let d = d.min(r.len);
                    r.drop_front(d);
                    dropped += d;
                }
            }
            let r = run.unwrap();
            let live = &flat[dropped..];
            assert_eq!(r.len, live.len());
            assert_eq!(r.t0, dropped as f64);
            for _ in 0..30 {
                let i0 = (lcg(&mut seed) as usize) % (live.len() + 1);
                let i1 = i0 + (lcg(&mut seed) as usize) % (live.len() - i0 + 1);
                let pieces = r.pieces(i0, i1);
                let joined: Vec<f32> = pieces.iter().flat_map(|p| p.samples().to_vec()).collect();
                let want = &live[i0..i1];
                assert_eq!(joined.len(), want.len(), "case {case} [{i0}, {i1})");
                assert!(joined
                    .iter()
                    .zip(want)
                    .all(|(a, b)| a.to_bits() == b.to_bits()));
                // Plain scan for the maximal finite stretches.
                let mut plain = Vec::new();
                let mut start = None;
                for (k, v) in want.iter().enumerate() {
                    match (v.is_finite(), start) {
                        (true, None) => start = Some(i0 + k),
                        (false, Some(s)) => {
                            plain.push((s, i0 + k));
                            start = None;
                        }
                        _ => {}
                    }
                }
                if let Some(s) = start {
                    plain.push((s, i1));
                }
                let got = finite_stretches(&pieces, i0);
                assert_eq!(got, plain, "case {case} [{i0}, {i1})");
                for &(a, b) in &got {
                    let cut: Vec<f32> = cut_pieces(&pieces, i0, a, b)
                        .iter()
                        .flat_map(|p| p.samples().to_vec())
                        .collect();
                    assert_eq!(cut, live[a..b].to_vec());
                }
            }
        }
    }

    /// Passages whose materialisation is deferred and done on another thread are exactly the
    /// passages of an assembler that materialises them itself: a shuttle over A and B with
    /// non-finite samples (single values, at chunk edges, whole chunks), a lost chunk and a
    /// sample-rate change, chunks taken by value on the deferring side.
    #[test]
    fn deferred_passages_materialised_elsewhere_are_the_assembled_ones() {
        let (fs, chunk_s) = (1000.0, 0.1);
        let mut eager = Assembler::new(line(), AssemblerOptions::default());
        let mut lazy = Assembler::new(line(), AssemblerOptions::default());
        lazy.defer_materialisation(true);
        let (mut want, mut got) = (Vec::new(), Vec::new());
        let lead = shuttle(20.0);
        let mut k_pos = 0usize;
        for ch in 0..450usize {
            let t0 = ch as f64 * chunk_s;
            let t1 = t0 + chunk_s;
            while (k_pos as f64) / 50.0 <= t1 {
                let t = k_pos as f64 / 50.0;
                k_pos += 1;
                let (x, v) = lead(t);
                let (log, p) = fix(t, x, v);
                want.extend(eager.push_position(log, &p));
                got.extend(lazy.push_position(log, &p));
            }
            if ch == 200 {
                continue; // lost chunk (t 20 s, in B on the way back): a gap
            }
            let rate = if ch >= 330 { 2.0 * fs } else { fs };
            let n = (rate * chunk_s) as usize;
            let mut samples: Vec<f32> = (0..n).map(|j| (ch * 1000 + j) as f32).collect();
            match ch % 37 {
                3 => samples[17] = f32::NAN,
                5 => samples[0] = f32::INFINITY,
                6 => samples[n - 1] = f32::NAN,
                9 => samples.iter_mut().for_each(|v| *v = f32::NAN),
                _ => {}
            }
            let c = ab1l(t0, 0, rate, samples);
            let log = (t1 * 1e9) as u64 + 1_000_000_000;
            want.extend(eager.push_accel(log, &c));
            got.extend(lazy.push_accel_owned(log, c));
        }
        want.extend(eager.finish());
        got.extend(lazy.finish());
        assert!(want.len() >= 6, "{}", want.len());
        assert!(want.iter().all(|p| p.deferred.is_none()));
        assert!(got
            .iter()
            .all(|p| p.deferred.is_some() && p.segments.is_empty() && p.track.is_empty()));
        let got = std::thread::spawn(move || {
            got.into_iter()
                .map(|mut p| {
                    p.materialise();
                    p
                })
                .collect::<Vec<_>>()
        })
        .join()
        .unwrap();
        assert_eq!(got.len(), want.len());
        let mut split = 0;
        for (g, w) in got.iter().zip(&want) {
            assert_eq!(
                (g.section_idx, g.passage_idx, g.t_start, g.t_end),
                (w.section_idx, w.passage_idx, w.t_start, w.t_end)
            );
            assert_eq!(g.segments, w.segments);
            assert_eq!(g.track, w.track);
            assert_eq!(g.mean_speed_mps, w.mean_speed_mps);
            assert_eq!((g.complete, &g.issues), (w.complete, &w.issues));
            assert!(g.deferred.is_none());
            split += usize::from(w.segments.len() > 1);
        }
        // The damage reached the passages (the comparison covers the split cases).
        assert!(split >= 3, "{split}");
        assert!(want
            .iter()
            .any(|p| p.issues.iter().any(|i| i.contains("gap"))));
        assert!(want
            .iter()
            .any(|p| p.issues.iter().any(|i| i.contains("sample rate changed"))));
    }
    use crate::config::{Libraries, Rail};
    use crate::msg::{Header, Time};

    const LINE: &str = "line_id: t\nvehicle: metro_b\nfriction_coefficient: 0.4\nsections:\n\
- {id: A, start_m: 100, end_m: 200, track_form: dtvi2_short_sleeper, traction: coasting, speed_limit_kmh: 60}\n\
- {id: B, start_m: 200, end_m: 300, radius_m: 350, curve: right, track_form: dtvi2_short_sleeper, traction: coasting, speed_limit_kmh: 60}\n";

    fn line() -> Line {
        Line::parse("t.yaml", LINE, &Libraries::builtin().unwrap()).unwrap()
    }

    fn stamp(t: f64) -> Header {
        Header {
            stamp: Time::from_nanos((1.0e9 + t * 1e9) as u64),
            frame_id: String::new(),
        }
    }

    /// A position fix at time `t` (s) and its log time (ns): received when stamped.
    fn fix(t: f64, chainage_m: f64, speed_mps: f64) -> (u64, TrackPosition) {
        let p = TrackPosition {
            header: stamp(t),
            line_id: "t".into(),
            chainage_m,
            speed_mps,
        };
        ((t * 1e9) as u64 + 1_000_000_000, p)
    }

    /// Constant speed 10 m/s from chainage 50; sensor on wheelset 2 (offset 2.2 m for
    /// metro_b? the library says so) sampled at 1 kHz in 100-sample chunks.
    fn run(nan_at: Option<usize>, drop_chunk: Option<usize>) -> Vec<Passage> {
        let mut a = Assembler::new(line(), AssemblerOptions::default());
        let fs = 1000.0;
        let v = 10.0;
        let off = a.line().vehicle.wheelset_offsets_m[1];
        let mut out = Vec::new();
        let n_chunks = 400; // 40 s: leading from 50 m to 450 m
        let mut k_pos = 0;
        for ch in 0..n_chunks {
            let t0 = ch as f64 * 0.1;
            // positions at 50 Hz up to the chunk's end
            while (k_pos as f64) * 0.02 <= t0 + 0.1 {
                let t = k_pos as f64 * 0.02;
                let (log, p) = fix(t, 50.0 + v * t, v);
                out.extend(a.push_position(log, &p));
                k_pos += 1;
            }
            if Some(ch) == drop_chunk {
                continue;
            }
            let mut samples: Vec<f32> = (0..100)
                .map(|i| ((t0 + i as f64 / fs) * 3.0).sin() as f32)
                .collect();
            if let Some(j) = nan_at {
                if ch == j {
                    samples[10] = f32::NAN;
                }
            }
            let c = AccelChunk {
                header: stamp(t0),
                sensor_id: "ab2R".into(),
                location: 0,
                side: 1,
                axis: 0,
                wheelset: 2,
                chainage_m: f64::NAN,
                sample_rate_hz: fs,
                samples,
            };
            out.extend(a.push_accel(((t0 + 0.1) * 1e9) as u64 + 1_000_000_000, &c));
        }
        out.extend(a.finish());
        assert!(off > 0.0);
        out
    }

    #[test]
    fn axle_box_passages_are_offset_by_the_wheelset_position() {
        let ps = run(None, None);
        let off = line().vehicle.wheelset_offsets_m[1];
        let v = 10.0;
        assert_eq!(ps.len(), 2, "{ps:?}");
        let a = &ps[0];
        assert_eq!(a.section_idx, 0);
        // Sensor reaches 100 m when the leading wheelset is at 100 + off: t = (50 + off) / v.
        assert!(
            (a.t_start - (50.0 + off) / v).abs() < 1e-6,
            "{} vs {}",
            a.t_start,
            (50.0 + off) / v
        );
        assert!((a.t_end - (150.0 + off) / v).abs() < 1e-6);
        assert!((a.mean_speed_mps - v).abs() < 1e-6);
        assert!(a.complete, "{:?}", a.issues);
        assert_eq!(a.segments.len(), 1);
        assert!((a.samples_used() as f64 - 10.0 * 1000.0).abs() <= 2.0);
        // The track is the sensor's chainage: 100 m at entry.
        let x0 = a.track.iter().find(|p| p.t >= a.t_start).unwrap().x;
        assert!((x0 - 100.0).abs() < 0.1, "{x0}");
        let b = &ps[1];
        assert_eq!(b.section_idx, 1);
        assert_eq!(line().sections[1].rail_for_side(b.sensor.side), Rail::Inner);
        // right curve, right side
    }

    #[test]
    fn nan_samples_split_the_segment_and_mark_incomplete() {
        let ps = run(Some(120), None); // chunk 120: t 12.0 s, inside section A
        let a = &ps[0];
        assert!(!a.complete);
        assert_eq!(a.segments.len(), 2);
        assert!(a
            .segments
            .iter()
            .all(|s| s.samples.iter().all(|v| v.is_finite())));
        assert!(ps[1].complete);
    }

    #[test]
    fn a_dropped_chunk_is_a_gap_and_marks_incomplete() {
        let ps = run(None, Some(220)); // t 22.0 s: section B for the sensor
        assert!(ps[0].complete);
        assert!(!ps[1].complete);
        assert!(
            ps[1].issues.iter().any(|i| i.contains("gap")),
            "{:?}",
            ps[1].issues
        );
        assert_eq!(ps[1].segments.len(), 2);
    }

    /// Drives an assembler: `n_chunks` chunk periods of `chunk_s`; before each, the fixes of the
    /// leading chainage `lead(t)` (m, m/s) at `pos_hz` up to the period's end (those for which
    /// `skip` is true left out); then the chunks `chunks(k, t0)` of period k, received at its
    /// end. Returns the passages and the warnings.
    fn feed(
        lead: impl Fn(f64) -> (f64, f64),
        skip: impl Fn(f64) -> bool,
        pos_hz: f64,
        chunk_s: f64,
        n_chunks: usize,
        chunks: impl FnMut(usize, f64) -> Vec<AccelChunk>,
    ) -> (Vec<Passage>, Vec<String>) {
        let mut a = Assembler::new(line(), AssemblerOptions::default());
        let mut out = Vec::new();
        feed_each(&mut a, lead, skip, pos_hz, chunk_s, n_chunks, chunks, |p| {
            out.push(p)
        });
        (out, a.take_warnings())
    }

    /// [`feed`] into the assembler `a`, each passage to `on_passage` as soon as it is built.
    #[allow(clippy::too_many_arguments)]
    fn feed_each(
        a: &mut Assembler,
        lead: impl Fn(f64) -> (f64, f64),
        skip: impl Fn(f64) -> bool,
        pos_hz: f64,
        chunk_s: f64,
        n_chunks: usize,
        mut chunks: impl FnMut(usize, f64) -> Vec<AccelChunk>,
        mut on_passage: impl FnMut(Passage),
    ) {
        let mut k_pos = 0usize;
        for ch in 0..n_chunks {
            let t0 = ch as f64 * chunk_s;
            let t1 = t0 + chunk_s;
            while (k_pos as f64) / pos_hz <= t1 {
                let t = k_pos as f64 / pos_hz;
                k_pos += 1;
                if skip(t) {
                    continue;
                }
                let (x, v) = lead(t);
                let (log, p) = fix(t, x, v);
                a.push_position(log, &p)
                    .into_iter()
                    .for_each(&mut on_passage);
            }
            for c in chunks(ch, t0) {
                a.push_accel((t1 * 1e9) as u64 + 1_000_000_000, &c)
                    .into_iter()
                    .for_each(&mut on_passage);
            }
        }
        a.finish().into_iter().for_each(&mut on_passage);
    }

    /// A shuttle at `v` m/s over A (100–200 m) and B (200–300 m): forward from 50 m to 350 m,
    /// back, forward again (legs of 300 m).
    fn shuttle(v: f64) -> impl Fn(f64) -> (f64, f64) {
        move |t| {
            let leg = 300.0 / v;
            let k = (t / leg).floor();
            let s = t - k * leg;
            if (k as i64) % 2 == 0 {
                (50.0 + v * s, v)
            } else {
                (350.0 - v * s, v)
            }
        }
    }

    /// A chunk of sensor `ab1L` (axle box, wheelset 1, left) stamped at `t_stamp`.
    fn ab1l(t_stamp: f64, axis: u8, rate_hz: f64, samples: Vec<f32>) -> AccelChunk {
        AccelChunk {
            header: stamp(t_stamp),
            sensor_id: "ab1L".into(),
            location: 0,
            side: 0,
            axis,
            wheelset: 1,
            chainage_m: f64::NAN,
            sample_rate_hz: rate_hz,
            samples,
        }
    }

    /// [`feed`] with one vertical `ab1L` stream at 1 kHz in 100-sample chunks for `total` s.
    fn drive(
        lead: impl Fn(f64) -> (f64, f64),
        total: f64,
        pos_hz: f64,
        skip: impl Fn(f64) -> bool,
    ) -> (Vec<Passage>, Vec<String>) {
        let n = (total * 10.0).round() as usize;
        feed(lead, skip, pos_hz, 0.1, n, |_, t0| {
            vec![ab1l(t0, 0, 1000.0, vec![0.5; 100])]
        })
    }

    /// Constant 10 m/s from chainage 50 m.
    fn steady(t: f64) -> (f64, f64) {
        (50.0 + 10.0 * t, 10.0)
    }

    /// A full pool keeps the largest buffers it was given, and hands out the smallest that fits.
    #[test]
    fn a_full_pool_keeps_the_largest_buffers() {
        let pool = SamplePool::default();
        let passage = |caps: &[usize]| Passage {
            section_idx: 0,
            passage_idx: 0,
            sensor: SensorInfo::left_axle_box("s"),
            t_start: 0.0,
            t_end: 1.0,
            segments: caps
                .iter()
                .map(|&c| Segment {
                    t0: 0.0,
                    sample_rate_hz: 1.0,
                    samples: Vec::with_capacity(c),
                })
                .collect(),
            track: Vec::new(),
            mean_speed_mps: 1.0,
            decided_log_time_ns: 0,
            complete: true,
            issues: Vec::new(),
            deferred: None,
        };
        let small: Vec<usize> = (1..=SamplePool::KEEP).collect();
        pool.give(&mut passage(&small));
        pool.give(&mut passage(&[1000, 0, 500]));
        let mut caps: Vec<usize> = pool
            .0
            .lock()
            .unwrap()
            .iter()
            .map(|v| v.capacity())
            .collect();
        caps.sort();
        assert_eq!(caps.len(), SamplePool::KEEP);
        assert_eq!(&caps[caps.len() - 2..], &[500, 1000]);
        assert!(!caps.contains(&1) && !caps.contains(&2), "{caps:?}");
        assert_eq!(pool.take(400).capacity(), 500);
        assert_eq!(pool.take(400).capacity(), 1000);
        assert!(pool.take(400).capacity() >= 400);
    }

    /// Passages built from buffers handed back to the pool hold exactly their own samples: a
    /// shuttle over A and B (six passages) with every sample numbered by its time index, each
    /// passage checked against the numbering and given back before the next is built.
    #[test]
    fn recycled_sample_buffers_hold_exactly_their_passage() {
        let mut a = Assembler::new(line(), AssemblerOptions::default());
        let pool = a.sample_pool();
        let (fs, chunk) = (1000.0, 100usize);
        let mut seen = 0;
        let mut reused = 0;
        let mut given: Vec<*const f32> = Vec::new();
        let check = |mut p: Passage| {
            assert!(p.complete, "{:?}", p.issues);
            assert_eq!(p.segments.len(), 1);
            let g = &p.segments[0];
            let i0 = (g.t0 * fs).round();
            for (k, &x) in g.samples.iter().enumerate() {
                assert_eq!(x, (i0 + k as f64) as f32, "passage {seen} sample {k}");
            }
            if given.contains(&g.samples.as_ptr()) {
                reused += 1;
            }
            given.push(g.samples.as_ptr());
            seen += 1;
            pool.give(&mut p);
            assert!(p.segments.is_empty());
        };
        // Fixes at 50 Hz, chunks of 0.1 s, 45 s.
        feed_each(
            &mut a,
            shuttle(20.0),
            |_| false,
            50.0,
            0.1,
            450,
            |ch, t0| {
                let samples: Vec<f32> = (0..chunk).map(|j| (ch * chunk + j) as f32).collect();
                vec![ab1l(t0, 0, fs, samples)]
            },
            check,
        );
        assert_eq!(seen, 6);
        assert!(reused >= 4, "only {reused} of 6 passages reused a buffer");
    }

    /// Regression (contract audit finding 1): a shuttle forward, back and forward again over
    /// the adjacent sections A (100–200 m) and B (200–300 m) at 20 m/s with 50 Hz fixes (0.4 m
    /// per fix, more than the boundary hysteresis). Every passage starts and ends at the exact
    /// crossing times of its boundaries (interpolated between fixes), the forward entries from
    /// A into B included, which used to look for a crossing of B's far end (one fix late on the
    /// first pass, the previous reverse pass's crossing on later ones).
    #[test]
    fn shuttle_passages_start_and_end_at_their_boundary_crossings() {
        let v = 20.05;
        let (ps, _) = drive(shuttle(v), 45.0, 50.0, |_| false);
        let got: Vec<(usize, u32, f64, f64)> = ps
            .iter()
            .map(|p| (p.section_idx, p.passage_idx, p.t_start, p.t_end))
            .collect();
        // (section, passage, entry, exit) from the boundary chainages (legs of 300 m).
        let leg = 300.0 / v;
        let fwd = |x: f64, k: f64| k * leg + (x - 50.0) / v;
        let back = |x: f64, k: f64| k * leg + (350.0 - x) / v;
        let want = [
            (0, 0, fwd(100.0, 0.0), fwd(200.0, 0.0)),
            (1, 0, fwd(200.0, 0.0), fwd(300.0, 0.0)),
            (1, 1, back(300.0, 1.0), back(200.0, 1.0)),
            (0, 1, back(200.0, 1.0), back(100.0, 1.0)),
            (0, 2, fwd(100.0, 2.0), fwd(200.0, 2.0)),
            (1, 2, fwd(200.0, 2.0), fwd(300.0, 2.0)),
        ];
        assert_eq!(got.len(), want.len(), "{got:?}");
        for w in want {
            let g = got
                .iter()
                .find(|g| (g.0, g.1) == (w.0, w.1))
                .unwrap_or_else(|| panic!("no passage {w:?} in {got:?}"));
            assert!(
                (g.2 - w.2).abs() <= 1e-6 && (g.3 - w.3).abs() <= 1e-6,
                "passage {w:?}: got {g:?}"
            );
        }
    }

    /// Fixes at 1 Hz (GNSS-like) are the stream's rate, not gaps (contract audit finding 3):
    /// passages complete and no gap warning. A real gap in that stream (6 s without a fix)
    /// still is one (7 s between fixes), and marks the passage it falls in incomplete.
    #[test]
    fn slow_position_fixes_are_not_gaps_but_a_missing_run_of_them_is() {
        let lead = steady;
        let (ps, warnings) = drive(lead, 30.0, 1.0, |_| false);
        assert_eq!(ps.len(), 2, "{ps:?}");
        for p in &ps {
            assert!(p.complete, "{:?}", p.issues);
        }
        assert!(
            warnings.iter().all(|w| !w.contains("no fix")),
            "{warnings:?}"
        );
        assert!((ps[0].t_start - 5.0).abs() < 1e-6 && (ps[0].t_end - 15.0).abs() < 1e-6);
        // The fixes of 8 … 13 s missing: inside section A (5–15 s).
        let (ps, warnings) = drive(lead, 30.0, 1.0, |t| (7.5..13.5).contains(&t));
        assert!(
            warnings.iter().any(|w| w.contains("no fix for 7.000 s")),
            "{warnings:?}"
        );
        let a = ps.iter().find(|p| p.section_idx == 0).expect("section A");
        assert!(!a.complete);
        assert!(ps.iter().find(|p| p.section_idx == 1).expect("B").complete);
    }

    /// Chunks of 7 s (contract audit finding 5): the sensor's first chunk arrives when the
    /// train is already inside section A; the sensor is placed where the train was at its
    /// first sample, so A's passage starts at A's boundary and both passages are complete.
    #[test]
    fn long_chunks_lose_no_section() {
        let (out, _) = feed(
            steady,
            |_| false,
            50.0,
            7.0,
            5,
            |_, t0| vec![ab1l(t0, 0, 1000.0, vec![0.5; 7000])],
        );
        let got: Vec<(usize, f64, f64, bool)> = out
            .iter()
            .map(|p| (p.section_idx, p.t_start, p.t_end, p.complete))
            .collect();
        assert_eq!(got.len(), 2, "{got:?}");
        for (p, (sec, t_a, t_b)) in out.iter().zip([(0, 5.0, 15.0), (1, 15.0, 25.0)]) {
            assert_eq!(p.section_idx, sec);
            assert!(
                (p.t_start - t_a).abs() < 1e-6 && (p.t_end - t_b).abs() < 1e-6,
                "{got:?}"
            );
            assert!(p.complete, "{:?}", p.issues);
        }
    }

    /// A triaxial sensor sending its vertical and lateral axes under one sensor_id (contract
    /// audit finding 4): two streams, each complete, no clock jump; the vertical one keeps the
    /// plain id, the lateral one is `id:lateral`.
    #[test]
    fn axes_under_one_sensor_id_are_separate_streams() {
        // Lateral first on purpose: the vertical axis still gets the plain id.
        let (out, warnings) = feed(
            steady,
            |_| false,
            50.0,
            0.1,
            300,
            |_, t0| {
                [1u8, 0]
                    .into_iter()
                    .map(|axis| ab1l(t0, axis, 1000.0, vec![0.5 + axis as f32; 100]))
                    .collect()
            },
        );
        assert!(
            warnings.iter().all(|w| !w.contains("went back")),
            "{warnings:?}"
        );
        let mut got: Vec<(usize, String, u8, bool)> = out
            .iter()
            .map(|p| {
                (
                    p.section_idx,
                    p.sensor.sensor_id.clone(),
                    p.sensor.axis,
                    p.complete,
                )
            })
            .collect();
        got.sort();
        assert_eq!(
            got,
            vec![
                (0, "ab1L".into(), 0, true),
                (0, "ab1L:lateral".into(), 1, true),
                (1, "ab1L".into(), 0, true),
                (1, "ab1L:lateral".into(), 1, true),
            ]
        );
        for p in &out {
            let want = if p.sensor.axis == 0 { 0.5 } else { 1.5 };
            assert!(p
                .segments
                .iter()
                .all(|g| g.samples.iter().all(|&v| v == want)));
        }
    }

    /// Chunk stamps with ±2 ms jitter and per-chunk measured sample rates (±2e-6 relative)
    /// are one continuous stream (contract audit finding 15): one segment per passage,
    /// complete, no warning; a dropped chunk in the same stream is still a gap.
    #[test]
    fn stamp_jitter_and_measured_rates_are_one_stream() {
        for drop in [None, Some(120usize)] {
            let (out, warnings) = feed(
                steady,
                |_| false,
                50.0,
                0.1,
                300,
                |ch, t0| {
                    if Some(ch) == drop {
                        return vec![];
                    }
                    let jitter = 0.002
                        * ((ch as f64 * 12.9898).sin() * 43758.5453)
                            .fract()
                            .mul_add(2.0, -1.0);
                    let rate = 1000.0 * (1.0 + 2e-6 * ((ch % 3) as f64 - 1.0));
                    vec![ab1l(t0 + jitter, 0, rate, vec![0.5; 100])]
                },
            );
            assert_eq!(out.len(), 2);
            match drop {
                None => {
                    assert!(warnings.is_empty(), "{warnings:?}");
                    for p in &out {
                        assert!(p.complete && p.segments.len() == 1, "{:?}", p.issues);
                    }
                }
                Some(_) => {
                    // Chunk 120 (12.0 s) falls in section A (5–15 s).
                    assert!(warnings.iter().any(|w| w.contains("gap")), "{warnings:?}");
                    assert!(!out[0].complete && out[1].complete);
                }
            }
        }
    }

    /// Regression: position jitter at a standstill near a section boundary must neither flip
    /// the direction of travel nor split a passage (review finding C1). The train stops for
    /// 10 s with the wheelset-3 sensor 0.1 m before the A/B boundary, fixes jittering ±1 cm.
    #[test]
    fn jitter_at_a_standstill_does_not_split_passages() {
        let mut a = Assembler::new(line(), AssemblerOptions::default());
        let off = a.line().vehicle.wheelset_offsets_m[2];
        let stop_x = 200.0 + off - 0.1;
        // Leading chainage: 10 m/s from 50 m to stop_x, 10 s standing, then 10 m/s again.
        let t_stop = (stop_x - 50.0) / 10.0;
        let lead = |t: f64| -> (f64, f64) {
            if t < t_stop {
                (50.0 + 10.0 * t, 10.0)
            } else if t < t_stop + 10.0 {
                (stop_x, 0.0)
            } else {
                (stop_x + 10.0 * (t - t_stop - 10.0), 10.0)
            }
        };
        let mut out = Vec::new();
        let fs = 1000.0;
        let total = t_stop + 10.0 + 40.0;
        let mut k_pos = 0usize;
        for ch in 0..(total * 10.0) as usize {
            let t0 = ch as f64 * 0.1;
            while (k_pos as f64) * 0.02 <= t0 + 0.1 {
                let t = k_pos as f64 * 0.02;
                let (x, v) = lead(t);
                // Deterministic ±1 cm jitter.
                let jitter = 0.01 * ((k_pos as f64 * 12.9898).sin() * 43758.5453).fract();
                let (log, p) = fix(t, x + jitter, v);
                out.extend(a.push_position(log, &p));
                k_pos += 1;
            }
            let c = AccelChunk {
                header: stamp(t0),
                sensor_id: "ab3L".into(),
                location: 0,
                side: 0,
                axis: 0,
                wheelset: 3,
                chainage_m: f64::NAN,
                sample_rate_hz: fs,
                samples: vec![0.5; 100],
            };
            out.extend(a.push_accel(((t0 + 0.1) * 1e9) as u64 + 1_000_000_000, &c));
        }
        out.extend(a.finish());
        let ids: Vec<(usize, u32)> = out.iter().map(|p| (p.section_idx, p.passage_idx)).collect();
        assert_eq!(ids, vec![(0, 0), (1, 0)], "one passage per section");
        assert!(a.take_warnings().iter().all(|w| !w.contains("reversed")));
        // Section A's passage includes the standstill and covers the section.
        let pa = &out[0];
        assert!(pa.complete, "{:?}", pa.issues);
        assert!(pa.t_end - pa.t_start > 10.0 + 9.0);
    }
}
