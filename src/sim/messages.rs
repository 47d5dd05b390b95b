//! Message timing and building (role: source, the wire side): the run's sample grid
//! t_n = n/f_s in ns, header stamps shifted by the scenario's clock jumps, log (receive) times
//! with the latency added, and the [`TrackPosition`] and [`AccelChunk`] messages themselves —
//! the latter with the sensor's damage applied (dropouts, NaN samples, decimation after a
//! sample-rate change). Times in ns since the epoch unless `*_s` (s from the first sample).

use super::sensors::{SensorKind, SensorState};
use super::{ClockJump, Motion, Scenario, SimMessage, Timed};
use crate::config::{Line, Side};
use crate::msg::{AccelChunk, Header, Time, TrackPosition};

/// The clock of a run.
pub(super) struct Clock<'a> {
    /// Wall-clock time of the first sample, ns.
    pub t0_ns: u64,
    /// Receive latency, ns.
    pub lat_ns: u64,
    fs: f64,
    jumps: &'a [ClockJump],
}

impl<'a> Clock<'a> {
    pub fn new(scenario: &'a Scenario) -> Clock<'a> {
        Clock {
            t0_ns: scenario.start_time_ns,
            lat_ns: (scenario.latency_ms * 1e6).round() as u64,
            fs: scenario.sample_rate_hz,
            jumps: &scenario.damage.clock_jumps,
        }
    }

    /// Time of sample `n` from the first sample, ns.
    pub fn t_ns(&self, n: u64) -> u64 {
        (n as f64 * 1e9 / self.fs).round() as u64
    }

    /// The sum of the clock jumps of `stream` in effect at run time `t` s, ns.
    fn jump_ns(&self, stream: &str, t: f64) -> u64 {
        self.jumps
            .iter()
            .filter(|j| t >= j.time_s && j.sensor.as_deref().is_none_or(|s| s == stream))
            .map(|j| (j.jump_s * 1e9).round() as u64)
            .sum()
    }

    /// Header stamp of a message of `stream` at `t_rel_ns` (= run time `t` s).
    pub fn stamp(&self, stream: &str, t_rel_ns: u64, t: f64) -> Time {
        Time::from_nanos((self.t0_ns + t_rel_ns).saturating_sub(self.jump_ns(stream, t)))
    }
}

/// TrackPosition number `j` (at j/`position_rate_hz`), None in a position gap.
pub(super) fn position(
    clock: &Clock,
    line: &Line,
    scenario: &Scenario,
    motion: &Motion,
    j: u64,
) -> Option<Timed> {
    let t = j as f64 / scenario.position_rate_hz;
    if scenario
        .damage
        .position_gaps
        .iter()
        .any(|g| t >= g.start_s && t < g.start_s + g.duration_s)
    {
        return None;
    }
    let (x, v) = motion.at(t);
    let rel = (t * 1e9).round() as u64;
    Some(Timed {
        log_time_ns: clock.t0_ns + rel + clock.lat_ns,
        msg: SimMessage::Position(TrackPosition {
            header: Header {
                stamp: clock.stamp("position", rel, t),
                frame_id: String::new(),
            },
            line_id: line.line_id.clone(),
            chainage_m: x,
            speed_mps: v,
        }),
    })
}

/// The AccelChunk of sensor `s` from the block of samples starting at sample `n0` (run time
/// `t_block0` s), None in a dropout; `fs` is the undamaged sample rate.
pub(super) fn accel(
    clock: &Clock,
    s: &SensorState,
    samples: &[f64],
    n0: u64,
    t_block0: f64,
    fs: f64,
) -> Option<Timed> {
    let len = samples.len();
    if s.dropouts
        .iter()
        .any(|&(a, e)| t_block0 >= a && t_block0 < e)
    {
        return None;
    }
    let factor = s
        .rate_changes
        .iter()
        .rev()
        .find(|r| t_block0 >= r.0)
        .map_or(1, |r| r.1);
    let mut data: Vec<f32> = Vec::with_capacity(len / factor + 1);
    let mut last = 0usize;
    for i in (0..len).step_by(factor) {
        let n = n0 + i as u64;
        let v = if s.nans.iter().any(|&(a, e)| n >= a && n < e) {
            f32::NAN
        } else {
            samples[i] as f32
        };
        data.push(v);
        last = i;
    }
    let (location, chainage) = match s.kind {
        SensorKind::AxleBox { .. } => (AccelChunk::LOCATION_AXLE_BOX, f64::NAN),
        SensorKind::Rail { chainage_m, .. } => (AccelChunk::LOCATION_RAIL, chainage_m),
    };
    Some(Timed {
        log_time_ns: clock.t0_ns + clock.t_ns(n0 + last as u64) + clock.lat_ns,
        msg: SimMessage::Accel(AccelChunk {
            header: Header {
                stamp: clock.stamp(&s.id, clock.t_ns(n0), t_block0),
                frame_id: String::new(),
            },
            sensor_id: s.id.clone(),
            location,
            side: match s.side {
                Side::Left => AccelChunk::SIDE_LEFT,
                Side::Right => AccelChunk::SIDE_RIGHT,
            },
            axis: AccelChunk::AXIS_VERTICAL,
            wheelset: s.wheelset,
            chainage_m: chainage,
            sample_rate_hz: fs / factor as f64,
            samples: data,
        }),
    })
}
