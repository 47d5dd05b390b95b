//! The accelerometer streams: one [`SensorState`] per (sensor_id, axis), what is known of its
//! sensor, the runs its chunks make (gaps, rate changes, clock jumps and non-finite samples
//! noted as breaks), where it stands on the track, its open and pending passages; and
//! [`Assembler::push_accel`], which takes the chunks.
//!
//! Role: the chunk side of the assembler. Times in seconds relative to the run's reference
//! time.

use super::assembler::{Assembler, Inside, Pending};
use super::passage::{Fix, Location, Passage, SensorInfo};
use super::runs::{ChunkSamples, Run};
use crate::config::Side;
use crate::msg::AccelChunk;
use std::sync::Arc;

/// Relative difference of sample rates below which two chunks have the same rate.
const RATE_TOLERANCE: f64 = 1e-4;
/// A chunk stamp within this fraction of the chunk's duration of where the previous chunk
/// ended continues the run (stamp jitter); further away it is a gap or a clock jump.
const STAMP_JITTER_FRACTION: f64 = 0.25;

#[derive(Debug)]
pub(super) struct SensorState {
    pub(super) info: SensorInfo,
    /// Offset added to this sensor's stamps after a backwards clock jump, s.
    pub(super) clock_offset: f64,
    pub(super) runs: Vec<Run>,
    /// Times of discontinuities in this sensor's samples (gaps, rate changes, jumps): (t, why).
    pub(super) breaks: Vec<(f64, String)>,
    pub(super) inside: Option<Inside>,
    /// Sensor chainage at the last processed position (for crossing detection).
    pub(super) last_x: Option<(f64, f64)>,
    pub(super) pending: Vec<Pending>,
    /// The sensor cannot be placed (e.g. wheelset beyond the vehicle): ignored.
    pub(super) unusable: bool,
    /// Receive time of the latest chunk, ns.
    pub(super) last_chunk_log_ns: u64,
    /// Duration of the latest chunk, s.
    pub(super) chunk_s: f64,
    /// No chunk for longer than the silence (`AssemblerOptions::silence_s`): the sensor opens
    /// no passage until its chunks resume.
    pub(super) quiet: bool,
    /// Samples up to this time (s) went into a passage closed by a silence: a passage opened
    /// later starts after it.
    pub(super) claimed_until: f64,
}

impl SensorState {
    fn new(info: SensorInfo, unusable: bool, log_time_ns: u64) -> SensorState {
        SensorState {
            info,
            clock_offset: 0.0,
            runs: Vec::new(),
            breaks: Vec::new(),
            inside: None,
            last_x: None,
            pending: Vec::new(),
            unusable,
            last_chunk_log_ns: log_time_ns,
            chunk_s: 0.0,
            quiet: false,
            claimed_until: f64::NEG_INFINITY,
        }
    }

    pub(super) fn data_end(&self) -> f64 {
        self.runs
            .last()
            .map(|r| r.t_end())
            .unwrap_or(f64::NEG_INFINITY)
    }
}

impl Assembler {
    /// Takes one accelerometer chunk; returns the passages it completes (and those a silence
    /// closed before it, see [`Assembler::tick`]).
    pub fn push_accel(&mut self, log_time_ns: u64, c: &AccelChunk) -> Vec<Passage> {
        self.push_chunk(log_time_ns, c, c.samples.clone())
    }

    /// [`Assembler::push_accel`] taking the chunk: its samples are kept as they are, not
    /// copied.
    pub fn push_accel_owned(&mut self, log_time_ns: u64, mut c: AccelChunk) -> Vec<Passage> {
        let samples = std::mem::take(&mut c.samples);
        self.push_chunk(log_time_ns, &c, samples)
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

    /// The chunk `c` with `samples` in place of its own (which are not looked at).
    fn push_chunk(&mut self, log_time_ns: u64, c: &AccelChunk, samples: Vec<f32>) -> Vec<Passage> {
        let mut out = self.tick(log_time_ns);
        self.last_log_time_ns = self.last_log_time_ns.max(log_time_ns);
        let log_s = Self::log_s(log_time_ns);
        if !(c.sample_rate_hz.is_finite() && c.sample_rate_hz > 0.0) {
            self.warnings.push(format!(
                "sensor {} chunk at log time {log_s:.3} s: sample rate {} Hz is not a positive number; chunk dropped",
                c.sensor_id, c.sample_rate_hz
            ));
            return out;
        }
        if samples.is_empty() {
            return out;
        }
        let t0_raw = self.rel_time(c.header.stamp.as_nanos());
        // One stream per (sensor_id, axis): a triaxial sensor may send its axes under one id.
        let key = sensor_key(&c.sensor_id, c.axis);
        if !self.sensors.contains_key(&key) {
            let state = match self.new_sensor(c, log_time_ns) {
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
                        log_time_ns,
                    )
                }
            };
            let mut state = state;
            self.name_axis_stream(&mut state);
            self.sensors.insert(key.clone(), state);
            self.place(&key, t0_raw);
        } else if self.sensors[&key].quiet {
            // The chunks resume after a silence: placed afresh (a passage it is inside of now
            // did not start cleanly for it), from where the train was at its first sample.
            let s = self.sensors.get_mut(&key).expect("known sensor");
            s.quiet = false;
            s.last_x = None;
            let t0 = t0_raw + s.clock_offset;
            self.place(&key, t0);
        }
        let chunk_s = samples.len() as f64 / c.sample_rate_hz;
        if chunk_s > self.longest_chunk_s {
            self.longest_chunk_s = chunk_s;
        }
        let mut warns = Vec::new();
        {
            let s = self.sensors.get_mut(&key).expect("inserted above");
            s.last_chunk_log_ns = s.last_chunk_log_ns.max(log_time_ns);
            s.chunk_s = chunk_s;
            if s.unusable {
                return out;
            }
            let fs = c.sample_rate_hz;
            let mut t0 = t0_raw + s.clock_offset;
            let non_finite = samples.iter().filter(|v| !v.is_finite()).count();
            let chunk = Arc::new(ChunkSamples {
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
            // A chunk overtaken by the next one: the run before the last ends where it starts
            // and it ends where the last run starts (its absence made that gap).
            let late = match s.runs.as_slice() {
                [.., before, last] => {
                    let tol =
                        (0.5 / fs).max(STAMP_JITTER_FRACTION * chunk.samples.len() as f64 / fs);
                    let dur = chunk.samples.len() as f64 / fs;
                    (t0 - before.t_end()).abs() <= tol && t0 + dur <= last.t0 + tol
                }
                _ => false,
            };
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
                    } else if t0 < expected && (late || run.holds(t0, &chunk.samples)) {
                        // A duplicate, or a chunk overtaken by the next one: not a clock jump
                        // (the time axis stays); a late chunk's gap stays a gap.
                        let what = if late {
                            "arrived after the next one (out of order); dropped, its gap stays"
                        } else {
                            "repeats samples already received (duplicate); dropped"
                        };
                        warns.push(format!(
                            "sensor {} chunk at log time {log_s:.3} s: {what}",
                            c.sensor_id
                        ));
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
        out.extend(self.collect_ready(false));
        out
    }

    /// Places sensor `key` where the train was at time `t0` (its first sample), and follows
    /// it through the fixes received since (a long first chunk, or a sensor that starts
    /// inside a section at speed, must not lose the sections passed meanwhile). Not while the
    /// position fixes are silent: the sensor is placed by the next fix.
    pub(super) fn place(&mut self, key: &str, t0: f64) {
        if self.pos.direction_known && !self.positions_quiet {
            let fixes = &self.pos.fixes;
            let k0 = fixes.partition_point(|p| p.t <= t0).saturating_sub(1);
            let fixes: Vec<Fix> = fixes[k0..].to_vec();
            for p in fixes {
                self.advance_one(key, p);
            }
        }
    }

    fn new_sensor(&self, c: &AccelChunk, log_time_ns: u64) -> Result<SensorState, String> {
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
            log_time_ns,
        ))
    }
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
