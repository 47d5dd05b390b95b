//! The [`Assembler`]: takes the position fixes and accelerometer chunks in log-time order
//! and hands out a [`Passage`] per (section passage, sensor) once its samples are in (or a
//! silence of receive time ends the wait); where each sensor is on the track and which
//! section it is in.
//!
//! Role: the sans-io core of `section` (no clock: time comes from the inputs' stamps and log
//! times). The chunk side is in `sensors.rs`, the position stream in `positions.rs`, the
//! silences in `silence.rs`.

use super::passage::{Deferred, Fix, Location, Passage, PlannedSegment, SensorInfo};
use super::pool::SamplePool;
use super::positions::{Positions, TrackSpec};
use super::runs::{cut_pieces, finite_stretches};
use super::sensors::SensorState;
use crate::buffers::BufferPool;
use crate::config::Line;
use crate::msg::TrackPosition;
use std::collections::BTreeMap;

/// A sensor leaves a section only this far outside it (position jitter at a boundary), m.
const BOUNDARY_HYSTERESIS_M: f64 = 0.3;
/// A passage opened after one that a silence closed starts this much after the samples the
/// closed one took, s (far below a sample interval, far above rounding).
const CLAIM_MARGIN_S: f64 = 1e-9;

/// Options of the assembler.
#[derive(Debug, Clone)]
pub struct AssemblerOptions {
    /// A rail sensor's passage starts when the leading wheelset is this far before it and
    /// ends when the last wheelset is this far past it, m.
    pub rail_window_m: f64,
    /// A position interval longer than this and than 2.5 times the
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
    /// A passage left open when data stops is closed after this much receive time (log
    /// time) without a position fix (every open passage) or without a chunk of its sensor
    /// (that sensor's), incomplete, instead of waiting for [`Assembler::finish`], s. A
    /// stream slower than that by design waits two of its own intervals instead. NaN: never.
    pub silence_s: f64,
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
            silence_s: 2.0,
        }
    }
}

#[derive(Debug)]
pub(super) struct Inside {
    pub(super) section_idx: usize,
    /// The train passage (per section) this belongs to.
    pub(super) passage_idx: u32,
    pub(super) t_entry: f64,
    /// False when the sensor was already inside when observation started (or after a gap).
    pub(super) entered_cleanly: bool,
}

#[derive(Debug)]
pub(super) struct Pending {
    pub(super) section_idx: usize,
    pub(super) passage_idx: u32,
    pub(super) t_entry: f64,
    pub(super) t_exit: f64,
    pub(super) clean: bool,
    /// Position time at which we give up waiting for samples.
    pub(super) deadline: f64,
    /// Why it was closed early (a silence), an issue of the passage.
    pub(super) closed_by: Option<String>,
    /// Log time of the decision when it is not that of the latest input (a silence), ns.
    pub(super) decided_ns: Option<u64>,
}

/// Incremental passage assembler.
pub struct Assembler {
    pub(super) line: Line,
    pub(super) opts: AssemblerOptions,
    /// Reference time (ns) of the relative time axis: the first stamp seen.
    t_ref_ns: Option<u64>,
    pub(super) pos: Positions,
    /// Duration of the longest chunk seen so far, s.
    pub(super) longest_chunk_s: f64,
    /// Section the leading wheelset is in, and how often the train entered each section:
    /// every sensor's passage is numbered by the train passage it belongs to.
    lead_inside: Option<usize>,
    section_entries: Vec<u32>,
    pub(super) sensors: BTreeMap<String, SensorState>,
    pub(super) last_log_time_ns: u64,
    /// Receive time of the latest valid position fix, ns.
    pub(super) last_fix_log_ns: Option<u64>,
    /// No fix for longer than the silence: the open passages were closed; the next fix
    /// places every sensor afresh.
    pub(super) positions_quiet: bool,
    pub(super) warnings: Vec<String>,
    dropped_positions: usize,
    pool: BufferPool,
    /// Passages left for their consumer to materialise.
    defer: bool,
}

impl Assembler {
    /// An assembler with a buffer pool of its own ([`Assembler::with_pool`]).
    pub fn new(line: Line, opts: AssemblerOptions) -> Assembler {
        Assembler::with_pool(line, opts, BufferPool::new())
    }

    /// An assembler whose passages' sample and track buffers come from `pool` (the run's,
    /// shared with the other stages); give consumed passages back to it
    /// ([`Passage::recycle`]).
    pub fn with_pool(line: Line, opts: AssemblerOptions, pool: BufferPool) -> Assembler {
        Assembler {
            line,
            opts,
            t_ref_ns: None,
            pos: Positions::new(),
            longest_chunk_s: 0.0,
            lead_inside: None,
            section_entries: Vec::new(),
            sensors: BTreeMap::new(),
            last_log_time_ns: 0,
            last_fix_log_ns: None,
            positions_quiet: false,
            warnings: Vec::new(),
            dropped_positions: 0,
            pool,
            defer: false,
        }
    }

    /// The pool the passages' buffers come from (a clone: it shares the shelves).
    pub fn pool(&self) -> BufferPool {
        self.pool.clone()
    }

    /// The pool as a handle that takes consumed passages back (`give`); the same as
    /// [`Passage::recycle`] into [`Assembler::pool`].
    pub fn sample_pool(&self) -> SamplePool {
        SamplePool(self.pool.clone())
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

    pub(super) fn rel_time(&mut self, stamp_ns: u64) -> f64 {
        let r = *self.t_ref_ns.get_or_insert(stamp_ns);
        (stamp_ns as i128 - r as i128) as f64 * 1e-9
    }

    pub(super) fn log_s(ns: u64) -> f64 {
        ns as f64 * 1e-9
    }

    /// Defer copying samples and densifying tracks to whoever consumes the passages (each
    /// calls [`Passage::materialise`]), so that this work leaves the assembling thread.
    pub fn defer_materialisation(&mut self, on: bool) {
        self.defer = on;
    }

    /// Takes one position fix; returns the passages it completes (and those a silence closed
    /// before it, see [`Assembler::tick`]).
    pub fn push_position(&mut self, log_time_ns: u64, p: &TrackPosition) -> Vec<Passage> {
        let mut out = self.tick(log_time_ns);
        self.last_log_time_ns = self.last_log_time_ns.max(log_time_ns);
        if !(p.chainage_m.is_finite() && p.speed_mps.is_finite() && p.speed_mps >= 0.0) {
            self.dropped_positions += 1;
            self.warnings.push(format!(
                "position at log time {:.3} s: chainage {} / speed {} is not a finite chainage with speed >= 0; fix dropped",
                Self::log_s(log_time_ns),
                p.chainage_m,
                p.speed_mps
            ));
            return out;
        }
        self.last_fix_log_ns = Some(self.last_fix_log_ns.unwrap_or(0).max(log_time_ns));
        self.positions_quiet = false;
        let t = self.rel_time(p.header.stamp.as_nanos());
        let was_known = self.pos.direction_known;
        let Some(point) = self
            .pos
            .accept(log_time_ns, t, p, &self.opts, &mut self.warnings)
        else {
            return out;
        };
        if self.pos.direction_known && !was_known {
            // The sensors whose first chunks came before the direction of travel was known
            // are placed at their first sample now, as a sensor whose first chunk comes later
            // is: the order in which the first chunks and fixes arrive must not matter.
            let firsts: Vec<(String, f64)> = self
                .sensors
                .iter()
                .filter_map(|(k, s)| s.runs.first().map(|r| (k.clone(), r.t0)))
                .collect();
            for (k, t0) in firsts {
                self.place(&k, t0);
            }
        }
        if self.pos.direction_known {
            self.advance_lead(point.x);
            self.advance_sections(point);
        }
        out.extend(self.collect_ready(false));
        out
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
        let pos = &self.pos.fixes;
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

    /// The chainage that decides which section a sensor is in, for a leading-wheelset fix.
    /// Rail sensors: a virtual coordinate that is inside the sensor's section exactly while
    /// the train is within the window around the sensor.
    fn sensor_coordinate(&self, info: &SensorInfo, x_lead: f64) -> f64 {
        match info.location {
            Location::AxleBox => {
                let off = self.line.vehicle.wheelset_offsets_m[info.wheelset as usize - 1];
                x_lead - self.pos.direction * off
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
                let (lo, hi) = if self.pos.direction >= 0.0 {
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

    fn advance_sections(&mut self, p: Fix) {
        let ids: Vec<String> = self.sensors.keys().cloned().collect();
        for id in ids {
            self.advance_one(&id, p);
        }
    }

    pub(super) fn advance_one(&mut self, id: &str, p: Fix) {
        let info = match self.sensors.get(id) {
            Some(s) if !s.unusable && !s.quiet => s.info.clone(),
            _ => return,
        };
        let xs = self.sensor_coordinate(&info, p.x);
        // Samples arrive a chunk at a time: wait at least two chunk lengths for them.
        let wait = self.opts.sample_wait_s.max(2.0 * self.longest_chunk_s);
        let (cur, prev_x, claimed_until) = {
            let s = &self.sensors[id];
            (
                s.inside.as_ref().map(|i| i.section_idx),
                s.last_x,
                s.claimed_until,
            )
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
                    closed_by: None,
                    decided_ns: None,
                });
            }
            new_inside = Some(now.map(|si| {
                let sec = &self.line.sections[si];
                // The boundary the sensor came in by follows from the direction of travel, not
                // from the previous fix: with the boundary hysteresis that fix may already lie
                // inside this section.
                let t_entry = match (info.location, prev_x) {
                    (Location::AxleBox, Some(_)) => {
                        let boundary = if self.pos.direction >= 0.0 {
                            sec.start_m
                        } else {
                            sec.end_m
                        };
                        self.boundary_time(&info, boundary).unwrap_or(p.t)
                    }
                    _ => p.t,
                };
                // After a passage closed by a silence: no sample in two passages; one that
                // starts later than the sensor entered did not enter cleanly.
                let start = claimed_until + CLAIM_MARGIN_S;
                let late = t_entry < start;
                Inside {
                    section_idx: si,
                    passage_idx: self.passage_index(&info, si),
                    t_entry: if late { start } else { t_entry },
                    entered_cleanly: !late
                        && (prev_x.is_some() || self.near_edge(&info, si, xs, true)),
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
    pub(super) fn near_edge(
        &self,
        info: &SensorInfo,
        section_idx: usize,
        xs: f64,
        entry: bool,
    ) -> bool {
        if info.location == Location::Rail {
            return false;
        }
        let s = &self.line.sections[section_idx];
        let boundary = match (entry, self.pos.direction >= 0.0) {
            (true, true) | (false, false) => s.start_m,
            _ => s.end_m,
        };
        (xs - boundary).abs() <= self.opts.edge_slack_m
    }

    /// Closes every passage still open (end of the bag): open sections become incomplete
    /// unless the run ended within the edge slack of the section's end.
    pub fn finish(&mut self) -> Vec<Passage> {
        let t_last = self.pos.fixes.last().map(|p| p.t).unwrap_or(0.0);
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
                    closed_by: None,
                    decided_ns: None,
                });
            }
        }
        self.collect_ready(true)
    }

    pub(super) fn collect_ready(&mut self, flush: bool) -> Vec<Passage> {
        let now = self.pos.last_t().unwrap_or(f64::NEG_INFINITY);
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
        issues.extend(pd.closed_by.clone());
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
        for (a, b, why) in &self.pos.breaks {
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
            decided_log_time_ns: pd.decided_ns.unwrap_or(self.last_log_time_ns),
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
        let pos = &self.pos.fixes;
        if pos.len() < 2 || t_b <= t_a {
            return None;
        }
        let w = self.opts.track_smoothing_s;
        // The passage's fixes plus the smoothing margin either side.
        let lo = pos.partition_point(|p| p.t < t_a - w).saturating_sub(1);
        // Up to the first fix at or after the passage's end, not beyond: that fix has always
        // been received when the passage closes (its exit is found from it), later ones
        // depend on when the closing chunk came, and the track must not.
        let hi = (pos.partition_point(|p| p.t < t_b) + 1).min(pos.len());
        let offset = match info.location {
            Location::AxleBox => self.line.vehicle.wheelset_offsets_m[info.wheelset as usize - 1],
            Location::Rail => 0.0,
        };
        Some(TrackSpec {
            fixes: pos[lo..hi].to_vec(),
            dir: self.pos.direction,
            offset,
            smoothing_s: w,
            step_s: self.opts.track_step_s,
            max_gap_s: self.opts.max_position_gap_s,
        })
    }

    /// Drops positions and samples that no open or pending passage can need any more.
    fn prune(&mut self) {
        let margin = 1.0;
        let latest = self.pos.fixes.last().map(|p| p.t).unwrap_or(0.0);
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
            .pos
            .fixes
            .partition_point(|p| p.t < keep_pos_from)
            .saturating_sub(2);
        if cut > 1024 {
            self.pos.fixes.drain(..cut);
        }
        self.pos.breaks.retain(|(_, b, _)| *b >= keep_pos_from);
    }
}
