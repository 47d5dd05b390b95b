//! What the assembler hands out: a [`Passage`] (one sensor's samples and chainage track over
//! one passage of one section), its [`Segment`]s and track points, the [`SensorInfo`] of
//! its sensor, and [`Passage::materialise`], which copies the samples out of the received
//! chunks and densifies the track (on the assembler's thread or, deferred, on the consumer's).
//!
//! Role: the output types of `section` and the last step of assembly. Times in seconds
//! relative to the run's reference time, chainage in metres.

use super::positions::{densify_track, TrackSpec};
use super::runs::Piece;
use crate::buffers::BufferPool;
use crate::config::Side;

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

/// A position fix as the assembler keeps it: time (s, relative), chainage (m), speed (m/s).
/// A passage's densified track is the resampler's [`crate::dsp::TrackPoint`] (time and
/// chainage).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fix {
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
    pub track: Vec<crate::dsp::TrackPoint>,
    /// Mean speed over the passage, m/s (distance / duration).
    pub mean_speed_mps: f64,
    /// Log time at which the passage was closed, ns (the decision time of outputs).
    pub decided_log_time_ns: u64,
    pub complete: bool,
    /// Why the passage is incomplete (empty when complete).
    pub issues: Vec<String>,
    /// Copying the samples and densifying the track, left to whoever consumes the passage
    /// when the assembler defers it ([`super::Assembler::defer_materialisation`]); until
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
                let mut samples = d.pool.samples().take(n);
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
            Some(t) => {
                let spans: Vec<(f64, f64)> =
                    self.segments.iter().map(|g| (g.t0, g.t_end())).collect();
                densify_track(&t.fixes, self.t_start, self.t_end, &spans, t, &d.pool)
            }
            None => Vec::new(),
        };
        if let Some((length, min_span)) = d.span_check {
            // The passage must have covered the section (not a fragment of it).
            let (t_a, t_b) = (self.t_start, self.t_end);
            let inside = |q: &&crate::dsp::TrackPoint| q.time_s >= t_a && q.time_s <= t_b;
            let span = match (track.iter().find(inside), track.iter().rfind(inside)) {
                (Some(a), Some(b)) => (b.chainage_m - a.chainage_m).abs(),
                _ => 0.0,
            };
            if span < min_span {
                self.issues
                    .push(format!("covers {span:.1} m of the {length:.1} m section"));
            }
        }
        self.mean_speed_mps = match (track.first(), track.last()) {
            (Some(a), Some(b)) if b.time_s > a.time_s => {
                ((b.chainage_m - a.chainage_m) / (b.time_s - a.time_s)).abs()
            }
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
    pub(super) segments: Vec<PlannedSegment>,
    pub(super) track: Option<TrackSpec>,
    /// Axle-box passages: the section length and the shortest span of the track inside
    /// [t_start, t_end] that covers it, m.
    pub(super) span_check: Option<(f64, f64)>,
    pub(super) pool: BufferPool,
}

/// A segment before its samples are copied.
#[derive(Debug, Clone)]
pub(super) struct PlannedSegment {
    pub(super) t0: f64,
    pub(super) sample_rate_hz: f64,
    pub(super) pieces: Vec<Piece>,
}
