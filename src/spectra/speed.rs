//! The speed profile of a passage, for telling a speed-smeared wavelength-fixed component from
//! a frequency-fixed line.

use crate::dsp::TrackPoint;

/// Speed profile of a passage, for telling a speed-smeared wavelength-fixed component from a
/// frequency-fixed line.
#[derive(Debug, Clone, Default)]
pub struct SpeedProfile {
    /// Speeds between consecutive track points, sorted, m/s (equal time steps).
    sorted: Vec<f64>,
}

impl SpeedProfile {
    pub fn from_track(track: &[TrackPoint]) -> SpeedProfile {
        let mut v: Vec<f64> = track
            .windows(2)
            .filter(|w| w[1].time_s > w[0].time_s)
            .map(|w| (w[1].chainage_m - w[0].chainage_m) / (w[1].time_s - w[0].time_s))
            .collect();
        v.sort_by(f64::total_cmp);
        SpeedProfile { sorted: v }
    }

    /// The 2nd and 98th percentile (robust against a stray fix), m/s.
    pub fn range(&self) -> Option<(f64, f64)> {
        let v = &self.sorted;
        if v.is_empty() {
            return None;
        }
        let q = |f: f64| v[((v.len() - 1) as f64 * f).round() as usize];
        Some((q(0.02), q(0.98)))
    }

    /// Fraction of the time spent within ±`w` (relative) of speed `u`.
    pub(super) fn fraction_near(&self, u: f64, w: f64) -> f64 {
        let v = &self.sorted;
        if v.is_empty() {
            return 0.0;
        }
        let lo = v.partition_point(|&x| x < u * (1.0 - w));
        let hi = v.partition_point(|&x| x <= u * (1.0 + w));
        (hi - lo) as f64 / v.len() as f64
    }

    /// True when `f/n` lies inside the passage's (non-degenerate) speed range, widened by the
    /// relative tolerance `tol`: a time-domain maximum at `f` is then somewhere on the speed
    /// smear of a wavelength-fixed component of spatial frequency `n`.
    pub fn within(&self, f: f64, n: f64, tol: f64) -> bool {
        let Some((lo, hi)) = self.range() else {
            return false;
        };
        if hi - lo < 1e-9 * hi.max(1.0) {
            return false;
        }
        let u = f / n;
        u >= lo * (1.0 - tol) && u <= hi * (1.0 + tol)
    }

    /// True when a time-domain maximum at `f` can be the speed smear of a wavelength-fixed
    /// component of spatial frequency `n`: `f/n` is inside the passage's speed range and either
    /// near one of its ends (a smear's edge) or at a speed the train dwelt at (a stationary
    /// stretch piles the smear up into a line-like bump).
    pub fn explains(&self, f: f64, n: f64, tol: f64) -> bool {
        if !self.within(f, n, tol) {
            return false;
        }
        let Some((lo, hi)) = self.range() else {
            return false;
        };
        let u = f / n;
        // The smear's edges: within a quarter of the speed span (at least 1.5 %) of either end.
        let edge = (0.25 * (hi - lo)).max(0.015 * u);
        let near_edge = (u - lo).abs() <= edge || (u - hi).abs() <= edge;
        let w = 0.05;
        let uniform = (2.0 * w * u / (hi - lo)).min(1.0);
        near_edge || self.fraction_near(u, w) >= 1.3 * uniform
    }
}
