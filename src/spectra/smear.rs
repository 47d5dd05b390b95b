//! The speed smear of a wavelength-fixed line in the time domain: humps on it told from
//! vibrations ([`smear_hump`]), and wayside peaks one passage cannot classify.

use super::speed::SpeedProfile;
use super::{DominantPeak, PeakKind};
use crate::config::SpectraSettings;
use crate::dsp::Psd;

/// A wavelength-fixed line of power P at spatial frequency n, smeared by the speed changes of
/// a passage, has the time-domain density S(f) = P·p_u(f/n)/n, p_u the time-weighted speed
/// density: spread over the smear's band it lies far below the line's concentrated level, and
/// the Welch average of segments, each seeing a short piece of the sweep, leaves humps of a
/// few dB on that plateau. A time-domain maximum on the smear whose density is at most this
/// much (dB) above S(f) is such a hump; a real vibration of comparable power stands higher by
/// the ratio of the smear's band to the Welch bin's noise bandwidth (10 dB for 0.7 against
/// 1.0 in amplitude over a 160 Hz smear with 5 Hz bins, 7.5 Hz noise bandwidth). A vibration
/// weaker than that, in the middle of a strong line's smear, is not told from the smear.
pub const SMEAR_HUMP_MARGIN_DB: f64 = 6.0;

/// Relative half-width of the speed window for the speed density p_u of [`smear_hump`].
const SMEAR_SPEED_WINDOW: f64 = 0.02;

/// Whether the time-domain maximum at `f` (Hz) is a hump of the speed smear of the distance
/// line at `n` (cycles/m): see [`SMEAR_HUMP_MARGIN_DB`]. The line's power is the distance
/// PSD's band power within ±3 bins of n, the time density the highest of the three bins at f.
/// `None` without both spectra or a speed density.
pub fn smear_hump(
    time: Option<&Psd>,
    dist: Option<&Psd>,
    speeds: &SpeedProfile,
    f: f64,
    n: f64,
) -> Option<bool> {
    let (time, dist) = (time?, dist?);
    let power = dist.band_power(n - 3.0 * dist.bin_width, n + 3.0 * dist.bin_width);
    let u = f / n;
    let w = SMEAR_SPEED_WINDOW;
    let p_u = speeds.fraction_near(u, w) / (2.0 * w * u);
    let expected = power * p_u / n;
    let k = (f / time.bin_width).round() as usize;
    let level = (k.saturating_sub(1)..=k + 1)
        .filter_map(|i| time.values.get(i))
        .fold(f64::NEG_INFINITY, |a, &b| a.max(b));
    (expected > 0.0 && level.is_finite())
        .then(|| level <= expected * 10f64.powf(SMEAR_HUMP_MARGIN_DB / 10.0))
}

/// A wayside passage (distance segments capped at the wheelbase, so coarser there than the
/// time domain's bins) cannot be classified by comparing the two domains' prominences, and at
/// a nearly constant speed (spread below `same_peak_tolerance` of the mean) the two
/// hypotheses — f = v/λ or f fixed — predict the same line anyway: a peak seen in both domains
/// is then `Indeterminate`.
pub(super) fn mark_indistinguishable(
    peaks: &mut [DominantPeak],
    speeds: &SpeedProfile,
    v: f64,
    s: &SpectraSettings,
) {
    let Some((lo, hi)) = speeds.range() else {
        return;
    };
    if !(v > 0.0 && (hi - lo) / v < s.same_peak_tolerance) {
        return;
    }
    for p in peaks.iter_mut() {
        if p.time_prominence_db.is_some() && p.distance_prominence_db.is_some() {
            p.kind = PeakKind::Indeterminate;
        }
    }
}
