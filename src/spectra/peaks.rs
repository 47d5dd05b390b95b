//! Merging the time-domain and distance-domain peaks of a passage into classified dominant
//! peaks (wavelength-fixed, frequency-fixed, indeterminate), the smear's explanations applied.

use super::smear::smear_hump;
use super::speed::SpeedProfile;
use super::{DominantPeak, PeakKind};
use crate::config::SpectraSettings;
use crate::dsp::{self, Psd};

/// Merges the two domains' peaks into classified dominant peaks, strongest first.
///
/// A time-domain maximum that a stronger distance-domain component n explains as its speed
/// smear (see [`SpeedProfile::explains`]: at the smear's edges or a dwell speed), or that lies
/// anywhere on the smear at the smear's own level ([`smear_hump`]), is that component, not a
/// frequency-fixed vibration: dropped.
pub fn merge_peaks(
    time: Option<&Psd>,
    dist: Option<&Psd>,
    v: f64,
    speeds: &SpeedProfile,
    s: &SpectraSettings,
) -> Vec<DominantPeak> {
    let t_opts = dsp::PeakOptions {
        band: (s.band_hz[0], s.band_hz[1]),
        baseline_octaves: s.baseline_octaves,
        min_prominence_db: s.min_prominence_db,
        max_peaks: s.max_peaks * 2,
    };
    let d_opts = dsp::PeakOptions {
        band: (
            1000.0 / s.band_wavelength_mm[1],
            1000.0 / s.band_wavelength_mm[0],
        ),
        baseline_octaves: s.baseline_octaves,
        min_prominence_db: s.min_prominence_db,
        max_peaks: s.max_peaks * 2,
    };
    let t_peaks = time
        .map(|p| dsp::find_peaks(p, &t_opts))
        .unwrap_or_default();
    let d_peaks = dist
        .map(|p| dsp::find_peaks(p, &d_opts))
        .unwrap_or_default();
    let mut used_t = vec![false; t_peaks.len()];
    let mut out = Vec::new();
    for dp in &d_peaks {
        let f_eq = v * dp.x;
        let matched = t_peaks
            .iter()
            .enumerate()
            .filter(|(i, tp)| !used_t[*i] && ((tp.x - f_eq) / f_eq).abs() <= s.same_peak_tolerance)
            .max_by(|a, b| a.1.prominence_db.total_cmp(&b.1.prominence_db))
            .map(|(i, tp)| (i, *tp));
        let (t_prom, t_x) = match &matched {
            Some((i, tp)) => {
                used_t[*i] = true;
                (Some(tp.prominence_db), Some(tp.x))
            }
            None => (
                time.and_then(|p| dsp::prominence_at(p, f_eq, &t_opts)),
                None,
            ),
        };
        out.push(classify(
            Some(dp.prominence_db),
            t_prom,
            Some(dp.x),
            t_x,
            f_eq,
            v,
            time,
            dist,
            s,
        ));
    }
    let tol = s.same_peak_tolerance;
    for (i, tp) in t_peaks.iter().enumerate() {
        if used_t[i] {
            continue;
        }
        let smear = d_peaks.iter().any(|dp| {
            (dp.prominence_db >= tp.prominence_db && speeds.explains(tp.x, dp.x, tol))
                || (speeds.within(tp.x, dp.x, tol)
                    && smear_hump(time, dist, speeds, tp.x, dp.x).unwrap_or(false))
        });
        if smear {
            continue;
        }
        let n_eq = tp.x / v;
        let d_prom = dist.and_then(|p| dsp::prominence_at(p, n_eq, &d_opts));
        out.push(classify(
            d_prom,
            Some(tp.prominence_db),
            None,
            Some(tp.x),
            tp.x,
            v,
            time,
            dist,
            s,
        ));
    }
    out.retain(|p| p.prominence_db >= s.min_prominence_db);
    out.sort_by(|a, b| b.prominence_db.total_cmp(&a.prominence_db));
    out.truncate(s.max_peaks);
    out
}

#[allow(clippy::too_many_arguments)]
fn classify(
    d_prom: Option<f64>,
    t_prom: Option<f64>,
    d_x: Option<f64>,
    t_x: Option<f64>,
    f_guess: f64,
    v: f64,
    time: Option<&Psd>,
    dist: Option<&Psd>,
    s: &SpectraSettings,
) -> DominantPeak {
    let dp = d_prom.unwrap_or(0.0).max(0.0);
    let tp = t_prom.unwrap_or(0.0).max(0.0);
    let kind = if dp - tp >= s.classify_margin_db {
        PeakKind::WavelengthFixed
    } else if tp - dp >= s.classify_margin_db {
        PeakKind::FrequencyFixed
    } else {
        PeakKind::Indeterminate
    };
    // Location from the domain where the component was found sharper.
    let use_distance = match (d_x, t_x) {
        (Some(_), None) => true,
        (None, Some(_)) => false,
        (Some(_), Some(_)) => dp >= tp,
        (None, None) => false,
    };
    let frequency_hz = if use_distance {
        v * d_x.unwrap_or(f_guess / v)
    } else {
        t_x.unwrap_or(f_guess)
    };
    let wavelength_mm = 1000.0 * v / frequency_hz;
    let psd_db = time
        .and_then(|p| psd_db_at(p, frequency_hz))
        .or_else(|| {
            (v > 0.0)
                .then_some(dist)
                .flatten()
                .and_then(|p| psd_db_at(p, frequency_hz / v))
                .map(|db| db - 10.0 * v.log10())
        })
        .unwrap_or(f64::NAN);
    DominantPeak {
        frequency_hz,
        wavelength_mm,
        psd_db,
        prominence_db: dp.max(tp),
        kind,
        time_prominence_db: t_prom,
        distance_prominence_db: d_prom,
        distance_wavelength_mm: d_x.map(|n| 1000.0 / n),
    }
}

/// Value of a PSD at x by linear interpolation between bins, dB.
pub(super) fn psd_db_at(psd: &Psd, x: f64) -> Option<f64> {
    let pos = x / psd.bin_width;
    let i = pos.floor();
    if i < 0.0 || (i as usize) + 1 >= psd.values.len() {
        return None;
    }
    let i = i as usize;
    let f = pos - i as f64;
    let v = psd.values[i] * (1.0 - f) + psd.values[i + 1] * f;
    (v > 0.0).then(|| 10.0 * v.log10())
}
