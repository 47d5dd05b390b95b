//! Wheel-flat combs: the contrast of the lines at the orders of the wheel circumference in a
//! fine distance PSD, and the marking of the peaks such a comb explains as vehicle signatures.

use super::speed::SpeedProfile;
use super::{DominantPeak, PeakKind};
use crate::config::SpectraSettings;
use crate::dsp::Psd;

/// A wheel flat hits the rail once per revolution: a comb of lines at every order k/C of the
/// wheel circumference C in the distance domain (too dense for the peak finder: its lines are
/// a few bins apart), and, where the train dwelt at a speed u, at k·u/C in time. The comb is
/// detected by its contrast: the mean level (dB) at the orders k/C minus the mean level half-way
/// between them, over the distance band, for C searched within ±8 % of the nominal
/// circumference (worn or unknown wheels). A contrast of at least [`COMB_MIN_CONTRAST_DB`]
/// marks every dominant peak the comb explains as a vehicle signature.
pub const COMB_MIN_CONTRAST_DB: f64 = 3.0;

/// The comb contrast (dB) and the circumference (m) that maximises it.
pub fn wheel_comb_contrast(dist: &Psd, c_nominal: f64, band: (f64, f64)) -> Option<(f64, f64)> {
    let bw = dist.bin_width;
    let n = dist.values.len();
    if n < 16 || bw.is_nan() || bw <= 0.0 {
        return None;
    }
    // Level at x: the highest of the three bins around it (same estimator on and off the comb,
    // so broadband noise gives no bias); tabulated once in dB.
    let max3_db: Vec<f64> = (0..n)
        .map(|k| {
            if k < 1 || k + 1 >= n {
                return f64::NAN;
            }
            let v = dist.values[k - 1]
                .max(dist.values[k])
                .max(dist.values[k + 1]);
            if v > 0.0 {
                10.0 * v.log10()
            } else {
                f64::NAN
            }
        })
        .collect();
    // Level at the bin nearest to `pos` bins (pos ≥ 0).
    let level = |pos: f64| -> Option<f64> {
        let v = *max3_db.get((pos + 0.5) as usize)?;
        v.is_finite().then_some(v)
    };
    let hi = band.1.min((n - 2) as f64 * bw);
    let mut best: Option<(f64, f64)> = None;
    for i in 0..=640 {
        let c = c_nominal * (0.92 + 0.16 * i as f64 / 640.0);
        // Orders resolved by at least 2.5 bins between neighbours.
        if 1.0 / c < 2.5 * bw {
            continue;
        }
        let (mut sum, mut count) = (0.0, 0usize);
        let mut k = (band.0 * c).ceil().max(1.0);
        let bins_per_order = 1.0 / (c * bw);
        // The last order: the largest k with k / c <= hi (the division tested once per
        // candidate, not once per order).
        let mut k_last = (hi * c).floor();
        while (k_last + 1.0) / c <= hi {
            k_last += 1.0;
        }
        while k_last >= 1.0 && k_last / c > hi {
            k_last -= 1.0;
        }
        while k <= k_last {
            let on = level(k * bins_per_order);
            let off = level((k + 0.5) * bins_per_order);
            if let (Some(on), Some(off)) = (on, off) {
                sum += on - off;
                count += 1;
            }
            k += 1.0;
        }
        if count >= 8 {
            let contrast = sum / count as f64;
            if best.is_none_or(|(b, _)| contrast > b) {
                best = Some((contrast, c));
            }
        }
    }
    best
}

/// How far the spectrum at `x` stands above the median of its comb neighbours at
/// `x ± spacing`, `x ± 2·spacing` (dB): a line on top of a comb stands out, a comb line not.
fn above_comb_neighbours(psd: &Psd, x: f64, spacing: f64) -> Option<f64> {
    let at = |x: f64| -> Option<f64> {
        let k = (x / psd.bin_width).round();
        if k < 1.0 || k as usize + 1 >= psd.values.len() {
            return None;
        }
        let k = k as usize;
        let v = psd.values[k - 1].max(psd.values[k]).max(psd.values[k + 1]);
        (v > 0.0).then(|| 10.0 * v.log10())
    };
    let centre = at(x)?;
    let mut n: Vec<f64> = [-2.0, -1.0, 1.0, 2.0]
        .iter()
        .filter_map(|m| at(x + m * spacing))
        .collect();
    if n.len() < 2 {
        return None;
    }
    n.sort_by(f64::total_cmp);
    Some(centre - 0.5 * (n[(n.len() - 1) / 2] + n[n.len() / 2]))
}

/// A component standing this far above its comb neighbours is not part of the comb, dB.
const COMB_LINE_MARGIN_DB: f64 = 6.0;

pub(super) fn mark_wheel_flat_comb(
    peaks: &mut [DominantPeak],
    comb_psd: &Psd,
    time: Option<&Psd>,
    c_nominal: f64,
    speeds: &SpeedProfile,
    s: &SpectraSettings,
) {
    let band = (
        1000.0 / s.band_wavelength_mm[1],
        1000.0 / s.band_wavelength_mm[0],
    );
    let Some((contrast, c)) = wheel_comb_contrast(comb_psd, c_nominal, band) else {
        return;
    };
    if contrast < COMB_MIN_CONTRAST_DB {
        return;
    }
    let tol = s.same_peak_tolerance;
    for p in peaks.iter_mut() {
        let explained = match p.kind {
            PeakKind::FrequencyFixed => {
                // A dwell speed u that puts f on the comb k·u/C; then f must not stand above
                // the comb's neighbouring lines (k±1)·u/C in the time spectrum.
                // The time spectrum must resolve the comb (lines >= 3 bins apart) to tell.
                (1..=400).any(|k| {
                    let n = k as f64 / c;
                    let spacing = p.frequency_hz / k as f64;
                    speeds.explains(p.frequency_hz, n, tol)
                        && time.is_some_and(|t| spacing >= 3.0 * t.bin_width)
                        && time
                            .and_then(|t| above_comb_neighbours(t, p.frequency_hz, spacing))
                            .is_some_and(|d| d < COMB_LINE_MARGIN_DB)
                })
            }
            _ => {
                let l = p.distance_wavelength_mm.unwrap_or(p.wavelength_mm);
                let k = c * 1000.0 / l;
                k.round() >= 1.0
                    && (k - k.round()).abs() <= 0.1
                    && above_comb_neighbours(comb_psd, 1000.0 / l, 1.0 / c)
                        .is_some_and(|d| d < COMB_LINE_MARGIN_DB)
            }
        };
        if explained {
            p.kind = PeakKind::VehicleSignature;
        }
    }
}
