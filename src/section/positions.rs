//! The leading wheelset's position stream: the received fixes on the run's time axis, gaps
//! and clock jumps in them judged against the stream's own rate, the direction of travel, and
//! [`densify_track`], which turns the fixes around a passage into its chainage track.
//!
//! Role: state below the assembler. Times in seconds relative to the run's reference time,
//! chainage in metres, speed in m/s.

use super::passage::Fix;
use super::AssemblerOptions;
use crate::buffers::BufferPool;
use crate::msg::TrackPosition;
use std::collections::VecDeque;

/// A position interval over this many times the stream's typical interval is a gap (when it
/// is also over `max_position_gap_s`).
const POSITION_GAP_FACTOR: f64 = 2.5;
/// Intervals between fixes kept for the typical interval.
const POSITION_DT_HISTORY: usize = 15;

/// Net travel that sets the direction of travel at the start of a run, m.
const DIRECTION_SET_M: f64 = 0.5;
/// Net travel backwards that reverses the direction of travel, m.
const DIRECTION_REVERSE_M: f64 = 3.0;

/// The position fixes kept (those an open or pending passage may need) and what was learnt
/// from all of them.
#[derive(Debug)]
pub(super) struct Positions {
    pub(super) fixes: Vec<Fix>,
    /// The most recent intervals between fixes (s), for the stream's typical interval.
    dts: VecDeque<f64>,
    /// Added to the stamps after a backwards clock jump, s.
    offset: f64,
    /// Times of position gaps and clock jumps: (t_from, t_to, why).
    pub(super) breaks: Vec<(f64, f64, String)>,
    /// +1 when chainage increases in the direction of travel, -1 otherwise.
    pub(super) direction: f64,
    /// The direction is known once the train has moved `DIRECTION_SET_M` from the first fix;
    /// sensors are placed on the track only then.
    pub(super) direction_known: bool,
    /// Chainage of the furthest progress in the current direction (reversal hysteresis).
    direction_anchor: Option<f64>,
}

impl Positions {
    pub(super) fn new() -> Positions {
        Positions {
            fixes: Vec::new(),
            dts: VecDeque::new(),
            offset: 0.0,
            breaks: Vec::new(),
            direction: 1.0,
            direction_known: false,
            direction_anchor: None,
        }
    }

    /// The time of the latest fix, s.
    pub(super) fn last_t(&self) -> Option<f64> {
        self.fixes.last().map(|p| p.t)
    }

    /// Takes fix `p` (finite, speed >= 0) stamped `t` s on the run's axis: continues the axis
    /// after a backwards clock jump, notes gaps, updates the direction; returns the point
    /// kept, None for a duplicate. Warnings (one line per anomaly) go to `warnings`.
    pub(super) fn accept(
        &mut self,
        log_time_ns: u64,
        t: f64,
        p: &TrackPosition,
        opts: &AssemblerOptions,
        warnings: &mut Vec<String>,
    ) -> Option<Fix> {
        let log_s = log_time_ns as f64 * 1e-9;
        let mut t = t + self.offset;
        if let Some(last) = self.fixes.last().copied() {
            if t <= last.t {
                if last.t - t < 1e-6 {
                    return None; // duplicate fix
                }
                // Clock jumped backwards: continue the time axis after the last fix.
                let dt = self.nominal_dt();
                let shift = last.t + dt - t;
                self.offset += shift;
                warnings.push(format!(
                    "position at log time {log_s:.3} s: header stamp went back {:.3} s; time axis continued after the last fix",
                    shift - dt
                ));
                self.breaks
                    .push((last.t, last.t + dt, "clock jump in position stamps".into()));
                t += shift;
            } else if let Some(limit) = (t - last.t > opts.max_position_gap_s
                || opts.max_position_gap_s.is_nan())
            // The limit is never below max_position_gap_s: only a longer interval can exceed
            // it (spares a median of the recent intervals per fix; a NaN option still takes
            // the median, which `f64::max` then keeps).
            .then(|| self.gap_limit(opts))
            .flatten()
            .filter(|&limit| t - last.t > limit)
            {
                warnings.push(format!(
                    "position at log time {log_s:.3} s: no fix for {:.3} s (expected at most {:.3} s); chainage interpolated over the gap",
                    t - last.t,
                    limit
                ));
                self.breaks
                    .push((last.t, t, format!("position gap of {:.2} s", t - last.t)));
            }
        }
        if let Some(last) = self.fixes.last() {
            if self.dts.len() == POSITION_DT_HISTORY {
                self.dts.pop_front();
            }
            self.dts.push_back(t - last.t);
        }
        self.update_direction(log_s, p.chainage_m, warnings);
        let point = Fix {
            t,
            x: p.chainage_m,
            v: p.speed_mps,
        };
        self.fixes.push(point);
        Some(point)
    }

    /// Direction of travel with hysteresis: set once the train has moved `DIRECTION_SET_M`
    /// from the first fix; reversed only after `DIRECTION_REVERSE_M` of net travel backwards
    /// (position jitter at a standstill must not flip it).
    fn update_direction(&mut self, log_s: f64, x: f64, warnings: &mut Vec<String>) {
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
            warnings.push(format!(
                "position at log time {log_s:.3} s: the train reversed (chainage now {})",
                if self.direction > 0.0 {
                    "increasing"
                } else {
                    "decreasing"
                }
            ));
        }
    }

    /// The stream's typical interval between fixes: the median of the recent intervals (s).
    pub(super) fn typical_dt(&self) -> Option<f64> {
        if self.dts.is_empty() {
            return None;
        }
        let mut d: Vec<f64> = self.dts.iter().copied().collect();
        d.sort_by(f64::total_cmp);
        Some(d[d.len() / 2])
    }

    /// The longest interval between fixes that is not a gap: `max_position_gap_s`, or more for
    /// a stream whose fixes are slower than that by design (1–2 Hz GNSS); `None` before the
    /// stream's rate is known (second fix).
    fn gap_limit(&self, opts: &AssemblerOptions) -> Option<f64> {
        self.typical_dt()
            .map(|dt| opts.max_position_gap_s.max(POSITION_GAP_FACTOR * dt))
    }

    fn nominal_dt(&self) -> f64 {
        self.typical_dt()
            .map(|dt| dt.clamp(1e-3, 1.0))
            .unwrap_or(0.01)
    }
}

/// The fixes around a passage and how to densify them ([`densify_track`]).
#[derive(Debug, Clone)]
pub(super) struct TrackSpec {
    /// The passage's fixes plus the smoothing margin either side (at least one).
    pub(super) fixes: Vec<Fix>,
    /// +1 when chainage increases in the direction of travel, -1 otherwise.
    pub(super) dir: f64,
    /// Distance of the sensor behind the leading wheelset, m.
    pub(super) offset: f64,
    pub(super) smoothing_s: f64,
    pub(super) step_s: f64,
    pub(super) max_gap_s: f64,
}

/// The sensor's chainage track over [t_a, t_b], densified to `spec.step_s`, with the
/// chainage made increasing in time; `samples` are the time spans of the passage's segments,
/// which bound a gap's densified points (below).
///
/// Position fixes carry jitter (GNSS, timestamp jitter: centimetres), which would smear
/// short wavelengths in the distance domain, while the reported speed (tachometer) is
/// smooth. So the track is dead reckoning — the integral of the reported speed, exact for
/// piecewise-linear speed — corrected by the fixes: the residual fix − dead reckoning is
/// averaged over ±`spec.smoothing_s` (it holds only slow drift, e.g. a worn-wheel scale
/// error) and added back. Where the two disagree by more than 0.5 m (speeds not
/// trustworthy) the fixes are used directly (cubic Hermite through them).
pub(super) fn densify_track(
    fixes: &[Fix],
    t_a: f64,
    t_b: f64,
    samples: &[(f64, f64)],
    spec: &TrackSpec,
    pool: &BufferPool,
) -> Vec<crate::dsp::TrackPoint> {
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
    let kept = |a: &Fix, b: &Fix| !(b.t - a.t <= 0.0 || b.t < t_a - step || a.t > t_b + step);
    // The points of an interval: n steps, of which those within `margin` of a segment of
    // samples (within [t_a, t_b]). An interval no longer than a gap has every point there, so
    // only a gap (fixes far apart in time, e.g. a clock jump of one fix, which can also put
    // the passage's end far away) is cut to the samples, and its size is theirs, not the
    // gap's. Each segment counts on its own: two segments days apart (a sample clock that
    // jumped) need the track near each, not over the days between.
    let margin = spec.max_gap_s + 2.0 * step;
    let windows = sample_windows(samples, t_a, t_b, margin);
    let ranges = |a: &Fix, b: &Fix| {
        let h = b.t - a.t;
        let n = ((h / step).ceil() as usize).max(1);
        let dt = h / n as f64;
        let mut out: Vec<(usize, usize)> = Vec::new();
        for &(wa, wb) in windows.iter().filter(|w| w.1 >= a.t && w.0 <= b.t) {
            let prev = out.last().map_or(0, |r| r.1);
            let lo = (((wa - a.t) / dt).floor().clamp(0.0, n as f64) as usize).max(prev);
            let hi = ((wb - a.t) / dt).ceil().clamp(0.0, n as f64) as usize;
            if hi > lo {
                out.push((lo, hi));
            }
        }
        (n, out)
    };
    let capacity = fixes
        .windows(2)
        .filter(|w| kept(&w[0], &w[1]))
        .flat_map(|w| ranges(&w[0], &w[1]).1)
        .map(|(lo, hi)| hi - lo)
        .fold(1usize, usize::saturating_add);
    let mut out = pool.tracks().take(capacity);
    for i in 0..fixes.len() - 1 {
        let (a, b) = (fixes[i], fixes[i + 1]);
        let h = b.t - a.t;
        if !kept(&a, &b) {
            continue;
        }
        let (n, ranges) = ranges(&a, &b);
        let (va, vb) = (dir * a.v, dir * b.v);
        let gap = h > spec.max_gap_s;
        for k in ranges.into_iter().flat_map(|(lo, hi)| lo..hi) {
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
            out.push(crate::dsp::TrackPoint {
                time_s: a.t + tau,
                chainage_m: dir * (x - dir * offset),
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
    out.push(crate::dsp::TrackPoint {
        time_s: last.t,
        chainage_m: dir * (last_x - dir * offset),
    });
    // Enforce strictly increasing chainage (a standing train or noise can violate it).
    let mut last_x: Option<f64> = None;
    out.retain(|p| {
        let keep = !last_x.is_some_and(|q| p.chainage_m <= q);
        if keep {
            last_x = Some(p.chainage_m);
        }
        keep
    });
    out
}

/// Where the track is needed: each segment's span `(t0, t_end)` within [t_a, t_b], widened by
/// `margin`, sorted and merged where they overlap. A passage without samples needs the track
/// at its two ends only (its speed and span).
fn sample_windows(samples: &[(f64, f64)], t_a: f64, t_b: f64, margin: f64) -> Vec<(f64, f64)> {
    let spans: Vec<(f64, f64)> = if samples.is_empty() {
        vec![(t_a, t_a), (t_b, t_b)]
    } else {
        samples.to_vec()
    };
    let mut w: Vec<(f64, f64)> = spans
        .iter()
        .map(|&(s0, s1)| (t_a.max(s0) - margin, t_b.min(s1) + margin))
        .filter(|w| w.0 <= w.1)
        .collect();
    w.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut merged: Vec<(f64, f64)> = Vec::with_capacity(w.len());
    for (a, b) in w {
        match merged.last_mut() {
            Some(last) if a <= last.1 => last.1 = last.1.max(b),
            _ => merged.push((a, b)),
        }
    }
    merged
}
