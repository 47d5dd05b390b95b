//! The position track of [`resample`](super): chainage c(t) interpolated piecewise-linearly or
//! with a monotone cubic (Fritsch–Carlson PCHIP, as scipy's `PchipInterpolator`), its
//! evaluation, and its exact inverse point by point (safeguarded Newton per interval); the
//! grid's vectorised inversion per interval is in [`grid`](super::grid).

use super::grid::HermiteInverse;
use super::{TrackInterp, TrackPoint};
use crate::dsp::{DspError, Result};

/// The interpolated position track c(t), with its inverse.
pub(super) struct TrackCurve {
    pub(super) t: Vec<f64>,
    pub(super) c: Vec<f64>,
    /// dc/dt at the points (PCHIP); `None` for linear interpolation.
    pub(super) d: Option<Vec<f64>>,
}

impl TrackCurve {
    pub(super) fn new(track: &[TrackPoint], interp: TrackInterp) -> Result<Self> {
        if track.len() < 2 {
            return Err(DspError::TooShort {
                what: "position track",
                len: track.len(),
                needed: 2,
            });
        }
        for (index, p) in track.iter().enumerate() {
            if !(p.time_s.is_finite() && p.chainage_m.is_finite()) {
                return Err(DspError::NonFinite {
                    what: "position track",
                    index,
                });
            }
            if index > 0 {
                let q = &track[index - 1];
                if p.time_s <= q.time_s {
                    return Err(DspError::NonMonotonic {
                        what: "position track time",
                        index,
                    });
                }
                if p.chainage_m < q.chainage_m {
                    return Err(DspError::NonMonotonic {
                        what: "position track chainage",
                        index,
                    });
                }
            }
        }
        let t: Vec<f64> = track.iter().map(|p| p.time_s).collect();
        let c: Vec<f64> = track.iter().map(|p| p.chainage_m).collect();
        let d = match interp {
            TrackInterp::Linear => None,
            TrackInterp::MonotoneCubic => Some(pchip_slopes(&t, &c)),
        };
        Ok(TrackCurve { t, c, d })
    }

    /// Chainage at time `t` (clamped to the track's time span).
    pub(super) fn eval(&self, t: f64) -> f64 {
        let n = self.t.len();
        let j = match self.t.partition_point(|&tj| tj <= t) {
            0 => 0,
            p if p >= n => n - 2,
            p => p - 1,
        };
        let h = self.t[j + 1] - self.t[j];
        let s = ((t - self.t[j]) / h).clamp(0.0, 1.0);
        self.eval_in(j, s)
    }

    /// Chainage at normalised position `s` ∈ [0, 1] of interval `j`.
    pub(super) fn eval_in(&self, j: usize, s: f64) -> f64 {
        let (c0, c1) = (self.c[j], self.c[j + 1]);
        match &self.d {
            None => c0 + s * (c1 - c0),
            Some(d) => {
                let h = self.t[j + 1] - self.t[j];
                let s2 = s * s;
                let s3 = s2 * s;
                (2.0 * s3 - 3.0 * s2 + 1.0) * c0
                    + (s3 - 2.0 * s2 + s) * h * d[j]
                    + (-2.0 * s3 + 3.0 * s2) * c1
                    + (s3 - s2) * h * d[j + 1]
            }
        }
    }

    /// Time at which the chainage reaches `x`; `seg` is the interval to start searching from
    /// and is advanced (queries must come in non-decreasing `x`).
    pub(super) fn invert(&self, x: f64, seg: &mut usize) -> f64 {
        let last = self.t.len() - 2;
        while *seg < last && self.c[*seg + 1] <= x {
            *seg += 1;
        }
        let j = *seg;
        let (c0, c1) = (self.c[j], self.c[j + 1]);
        let (t0, t1) = (self.t[j], self.t[j + 1]);
        if c1 <= c0 {
            return t0;
        }
        let target = x.clamp(c0, c1);
        // Linear guess, then Newton kept inside a shrinking bracket (the curve is monotone in
        // the interval, so the bracket always holds the root).
        let mut s = (target - c0) / (c1 - c0);
        if let Some(d) = &self.d {
            // The Hermite cubic of the interval in power form, relative to c0:
            // c(s) − c0 = ((p3·s + p2)·s + p1)·s.
            let (m0, m1) = ((t1 - t0) * d[j], (t1 - t0) * d[j + 1]);
            let dc = c1 - c0;
            let (p1, p2, p3) = (m0, 3.0 * dc - 2.0 * m0 - m1, m0 + m1 - 2.0 * dc);
            let rel = target - c0;
            let tol = 1e-13 * dc.max(c0.abs());
            // Fast path: a guess from the inverse Hermite cubic of the interval (the cubic
            // through (0, 0) and (1, 1) in r = rel/dc with the inverse end slopes dc/m), then
            // one Newton step, without branches, so that consecutive grid points (independent
            // of each other) overlap in the pipeline. The guess is off by O(h⁴) of the speed's
            // variation over the interval, so one step lands far below the tolerance on a
            // running train; if it did not (near a standstill, flat ends), or left the
            // interval, the bracketed Newton iteration below starts again from the linear
            // guess.
            if m0 > 0.0 && m1 > 0.0 {
                let (fast, hit) = HermiteInverse::new(dc, m0, m1).solve(s, rel, tol);
                if hit {
                    return t0 + fast * (t1 - t0);
                }
            }
            let (mut lo, mut hi) = (0.0f64, 1.0f64);
            for _ in 0..60 {
                let f = ((p3 * s + p2) * s + p1) * s - rel;
                if f.abs() <= tol {
                    break;
                }
                if f > 0.0 {
                    hi = s;
                } else {
                    lo = s;
                }
                let df = (3.0 * p3 * s + 2.0 * p2) * s + p1;
                let mut next = if df > 0.0 { s - f / df } else { f64::NAN };
                if !(next > lo && next < hi) {
                    next = 0.5 * (lo + hi);
                }
                if (next - s).abs() < 1e-15 {
                    s = next;
                    break;
                }
                s = next;
            }
        }
        t0 + s * (t1 - t0)
    }
}

/// Fritsch–Carlson monotone slopes, identical to scipy's `PchipInterpolator`.
pub(super) fn pchip_slopes(t: &[f64], c: &[f64]) -> Vec<f64> {
    let n = t.len();
    let h: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    let delta: Vec<f64> = (0..n - 1).map(|j| (c[j + 1] - c[j]) / h[j]).collect();
    if n == 2 {
        return vec![delta[0], delta[0]];
    }
    let mut d = vec![0.0; n];
    for j in 1..n - 1 {
        let (a, b) = (delta[j - 1], delta[j]);
        if a == 0.0 || b == 0.0 || (a > 0.0) != (b > 0.0) {
            d[j] = 0.0;
        } else {
            let w1 = 2.0 * h[j] + h[j - 1];
            let w2 = h[j] + 2.0 * h[j - 1];
            d[j] = (w1 + w2) / (w1 / a + w2 / b);
        }
    }
    d[0] = pchip_end_slope(h[0], h[1], delta[0], delta[1]);
    d[n - 1] = pchip_end_slope(h[n - 2], h[n - 3], delta[n - 2], delta[n - 3]);
    d
}

/// One-sided three-point end slope with the shape-preserving limits.
fn pchip_end_slope(h0: f64, h1: f64, m0: f64, m1: f64) -> f64 {
    let d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1);
    if d.signum() != m0.signum() || m0 == 0.0 {
        0.0
    } else if m0.signum() != m1.signum() && d.abs() > 3.0 * m0.abs() {
        3.0 * m0
    } else {
        d
    }
}
