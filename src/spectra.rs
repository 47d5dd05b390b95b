//! Spectra of one passage: time-domain and distance-domain Welch PSDs, dominant peaks of both
//! merged and classified (wavelength-fixed, frequency-fixed, indeterminate), and the indicative
//! rail roughness level.
//!
//! Role: transform, pure (uses [`crate::dsp`]; no I/O). Units: time PSD in (m/s²)²/Hz,
//! distance PSD in (m/s²)²/(cycle/m), frequency Hz, wavelength mm, levels dB.
//!
//! Why two domains: rail corrugation is fixed in wavelength, so resampled on chainage its line
//! stays sharp whatever the speed does, while in time it smears over the speed range; a
//! self-excited vibration is fixed in frequency and behaves the other way round. A component is
//! classified by the domain in which it is sharper by at least `classify_margin_db`; at constant
//! speed the two cannot be told apart and the peak is `indeterminate`.

use crate::config::{RoughnessLimitBand, SpectraSettings};
use crate::dsp::{self, Psd, WelchOptions, WelchPlanner};
use crate::section::{Passage, TrackPoint};
use serde::Serialize;

/// How a dominant component behaves between the two domains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PeakKind {
    WavelengthFixed,
    FrequencyFixed,
    Indeterminate,
    /// Recurs at one wavelength on one wheel over the run: gear mesh, wheel out-of-roundness or
    /// a wheel flat; not a rail defect.
    VehicleSignature,
}

impl PeakKind {
    pub fn as_msg(&self) -> u8 {
        match self {
            PeakKind::WavelengthFixed => 0,
            PeakKind::FrequencyFixed => 1,
            PeakKind::Indeterminate => 2,
            PeakKind::VehicleSignature => 3,
        }
    }
}

/// A dominant spectral peak of a passage.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DominantPeak {
    pub frequency_hz: f64,
    pub wavelength_mm: f64,
    /// Time-domain PSD at the peak, dB re 1 (m/s²)²/Hz; where the passage has no time spectrum
    /// at that frequency, the distance-domain PSD there converted at the passage speed
    /// (S_t(f) = S_x(f/v)/v), so that the contract's number is always a number.
    pub psd_db: f64,
    /// Prominence over the local baseline in the sharper domain, dB.
    pub prominence_db: f64,
    pub kind: PeakKind,
    /// Prominence in the time domain at this component, dB (None: not resolved there).
    pub time_prominence_db: Option<f64>,
    /// Prominence in the distance domain at this component, dB.
    pub distance_prominence_db: Option<f64>,
    /// Wavelength of the distance-domain peak of this component, mm (None: time-only peak).
    pub distance_wavelength_mm: Option<f64>,
}

/// One-third-octave roughness band.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RoughnessBand {
    pub wavelength_cm: f64,
    /// Indicative L_r, dB re 1 µm (None: band not resolved).
    pub level_db: Option<f64>,
    pub limit_db: f64,
}

/// Everything computed from one passage.
#[derive(Debug, Clone)]
pub struct PassageSpectra {
    pub time_psd: Option<Psd>,
    pub distance_psd: Option<Psd>,
    /// Strongest (most prominent) first.
    pub peaks: Vec<DominantPeak>,
    pub roughness: Vec<RoughnessBand>,
    /// max over bands of (L_r − limit), dB.
    pub roughness_excess_db: Option<f64>,
    pub samples_used: usize,
    pub speed_mps: f64,
    /// 2nd and 98th percentile of the speed over the passage, m/s.
    pub speed_range_mps: Option<(f64, f64)>,
    /// The passage's speed profile (for telling speed smears from lines).
    pub speeds: SpeedProfile,
}

/// Why a passage could not be analysed.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    #[error("{samples} finite samples in the passage, need at least {needed}")]
    TooFewSamples { samples: usize, needed: usize },
    #[error("train not moving through the passage (mean speed {speed_mps:.3} m/s)")]
    NotMoving { speed_mps: f64 },
    #[error("dsp: {0}")]
    Dsp(#[from] dsp::DspError),
}

/// Reusable analysis state (FFT plans and buffers).
pub struct Analyser {
    planner: WelchPlanner,
}

impl Default for Analyser {
    fn default() -> Self {
        Self::new()
    }
}

/// The distance-domain resampling of the analysis: 6 kernel taps a side (passband error well
/// under 1 dB up to the 1.2 kHz band top at 20 kHz sampling, a third of the default's cost;
/// resampling dominates the replay).
fn resample_options(dx_m: f64) -> dsp::ResampleOptions {
    dsp::ResampleOptions {
        dx_m,
        half_width: 6,
        ..Default::default()
    }
}

impl Analyser {
    pub fn new() -> Analyser {
        Analyser {
            planner: WelchPlanner::new(),
        }
    }

    /// Makes ready what the first passage would otherwise build (the Welch plans of the
    /// configured segment lengths, the fine comb segment included, and the resampling kernel),
    /// e.g. while a worker waits for its first passage; the results are the same either way.
    pub fn prepare(&mut self, settings: &SpectraSettings) {
        self.planner.prepare(settings.time_segment_len);
        self.planner.prepare(settings.distance_segment_len);
        self.planner
            .prepare_single(4 * settings.distance_segment_len);
        dsp::prepare_kernel(&resample_options(settings.distance_step_m));
    }

    /// Analyses one passage. `wheel_circumference_m`: where wheel-flat combs are looked for
    /// (axle-box sensors). `segment_cap_m`: the longest distance-domain segment, m — for a
    /// wayside rail sensor the vehicle's smallest wheelset spacing ([`rail_segment_cap_m`]).
    pub fn analyse(
        &mut self,
        passage: &Passage,
        settings: &SpectraSettings,
        limits: &[RoughnessLimitBand],
        wheel_circumference_m: Option<f64>,
        segment_cap_m: Option<f64>,
    ) -> Result<PassageSpectra, AnalysisError> {
        self.analyse_resampled(
            passage,
            settings,
            limits,
            wheel_circumference_m,
            segment_cap_m,
            None,
        )
    }

    /// [`analyse`](Self::analyse) of each passage, the same results, for passages of one kind
    /// (the same `wheel_circumference_m` and `segment_cap_m`) that may have been sampled at the
    /// same instants along the same track — the axle-box sensors of one wheelset in one
    /// passage: where their segments start at the same time, at the same rate, with the same
    /// number of samples, and their tracks over them are equal, those segments are resampled
    /// together ([`dsp::resample_many_to_distance`]: grid times, kernel positions and bank rows
    /// worked out once); the others alone.
    pub fn analyse_many(
        &mut self,
        passages: &[&Passage],
        settings: &SpectraSettings,
        limits: &[RoughnessLimitBand],
        wheel_circumference_m: Option<f64>,
        segment_cap_m: Option<f64>,
    ) -> Vec<Result<PassageSpectra, AnalysisError>> {
        let mut pre: Vec<Option<Vec<Vec<f32>>>> = passages.iter().map(|_| None).collect();
        // Groups of passages resampled together: each passage joins the first group whose
        // first member it matches.
        let usable: Vec<usize> = (0..passages.len())
            .filter(|&i| check(passages[i], settings).is_ok())
            .collect();
        let mut groups: Vec<Vec<usize>> = Vec::new();
        for &i in &usable {
            match groups
                .iter_mut()
                .find(|g| co_sampled(passages[g[0]], passages[i]))
            {
                Some(g) => g.push(i),
                None => groups.push(vec![i]),
            }
        }
        for g in groups.iter().filter(|g| g.len() > 1) {
            let members: Vec<&Passage> = g.iter().map(|&i| passages[i]).collect();
            // Any error: each resamples alone, so that each reports what it would alone.
            if let Ok(per) = resample_together(&members, settings.distance_step_m) {
                for (&i, r) in g.iter().zip(per) {
                    pre[i] = Some(r);
                }
            }
        }
        passages
            .iter()
            .zip(pre)
            .map(|(p, pre)| {
                self.analyse_resampled(
                    p,
                    settings,
                    limits,
                    wheel_circumference_m,
                    segment_cap_m,
                    pre,
                )
            })
            .collect()
    }

    /// [`analyse`](Self::analyse) with the passage's segments already resampled (`pre`, one
    /// entry per segment that resampling kept) or not (None).
    fn analyse_resampled(
        &mut self,
        passage: &Passage,
        settings: &SpectraSettings,
        limits: &[RoughnessLimitBand],
        wheel_circumference_m: Option<f64>,
        segment_cap_m: Option<f64>,
        pre: Option<Vec<Vec<f32>>>,
    ) -> Result<PassageSpectra, AnalysisError> {
        check(passage, settings)?;
        let samples_used = passage.samples_used();
        let v = passage.mean_speed_mps;
        let time_psd = match self.time_psd(passage, settings) {
            Ok(t) => t,
            Err(e) => {
                for r in pre.into_iter().flatten() {
                    dsp::recycle_values(r);
                }
                return Err(e);
            }
        };
        let resampled = match pre {
            Some(r) => r,
            None => resample_segments(passage, settings.distance_step_m)?,
        };
        let (distance_psd, comb_psd) = self.distance_psd(resampled, settings, segment_cap_m)?;
        let speeds = SpeedProfile::from_track(&passage.track);
        let peaks = merge_peaks(
            time_psd.as_ref(),
            distance_psd.as_ref(),
            v,
            &speeds,
            settings,
        );
        let mut peaks = peaks;
        if segment_cap_m.is_some() {
            mark_indistinguishable(&mut peaks, &speeds, v, settings);
        }
        if let (Some(c), Some(d)) = (wheel_circumference_m, comb_psd.as_ref()) {
            mark_wheel_flat_comb(&mut peaks, d, time_psd.as_ref(), c, &speeds, settings);
        }
        let centres: Vec<f64> = limits.iter().map(|b| b.wavelength_cm).collect();
        let levels = match &distance_psd {
            Some(d) => dsp::roughness_levels(d, v, &centres),
            None => vec![None; centres.len()],
        };
        let roughness: Vec<RoughnessBand> = limits
            .iter()
            .zip(levels)
            .map(|(b, l)| RoughnessBand {
                wavelength_cm: b.wavelength_cm,
                level_db: l,
                limit_db: b.limit_db,
            })
            .collect();
        let roughness_excess_db = roughness
            .iter()
            .filter_map(|b| b.level_db.map(|l| l - b.limit_db))
            .fold(None, |m: Option<f64>, e| Some(m.map_or(e, |m| m.max(e))));
        Ok(PassageSpectra {
            time_psd,
            distance_psd,
            peaks,
            roughness,
            roughness_excess_db,
            samples_used,
            speed_mps: v,
            speed_range_mps: speeds.range(),
            speeds,
        })
    }

    /// Welch over every segment long enough, averaged weighted by the number of Welch
    /// segments each contributes.
    fn time_psd(&mut self, p: &Passage, s: &SpectraSettings) -> Result<Option<Psd>, AnalysisError> {
        let longest = p
            .segments
            .iter()
            .map(|g| g.samples.len())
            .max()
            .unwrap_or(0);
        let Some(opts) = fitted_options(s.time_segment_len, s.time_overlap, longest) else {
            return Ok(None);
        };
        let mut acc = Averager::default();
        for g in &p.segments {
            if g.samples.len() < opts.segment_len {
                continue;
            }
            let psd = self.planner.psd(&g.samples, g.sample_rate_hz, &opts)?;
            acc.add(psd, welch_count(g.samples.len(), &opts));
        }
        Ok(acc.finish())
    }

    /// Welch, as for time, of the passage's segments resampled on the uniform chainage grid
    /// ([`resample_segments`]); hands their buffers back when done.
    fn distance_psd(
        &mut self,
        resampled: Vec<Vec<f32>>,
        s: &SpectraSettings,
        segment_cap_m: Option<f64>,
    ) -> Result<(Option<Psd>, Option<Psd>), AnalysisError> {
        let dx = s.distance_step_m;
        let longest = resampled.iter().map(|r| r.len()).max().unwrap_or(0);
        let (mut seg, mut overlap) = (s.distance_segment_len, s.distance_overlap);
        if let Some(cap) = segment_cap_m.map(|c| c / dx).filter(|c| *c >= 64.0) {
            // The largest power of two within the cap, the overlap in the configured ratio.
            let capped = 1usize << (cap.log2().floor() as u32);
            if capped < seg {
                overlap = overlap * capped / seg;
                seg = capped;
            }
        }
        let Some(opts) = fitted_options(seg, overlap, longest) else {
            return Ok((None, None));
        };
        let main = self.welch_avg(&resampled, dx, &opts, Precision::Double)?;
        // A finer-resolution spectrum (4x the segment) for wheel-flat combs, whose lines are
        // only 1/C apart; only where the passage is long enough for a few averages. Searched
        // internally, never reported: its FFTs run in single precision (twice as fast at this
        // length; the comb contrast is a difference of dB levels, unaffected at 1e-6).
        let fine_len = 4 * opts.segment_len;
        let comb = if longest >= 2 * fine_len {
            let fine = WelchOptions {
                segment_len: fine_len,
                overlap: fine_len / 2,
            };
            self.welch_avg(&resampled, dx, &fine, Precision::Single)?
        } else {
            None
        };
        for r in resampled {
            dsp::recycle_values(r);
        }
        Ok((main, comb))
    }

    fn welch_avg(
        &mut self,
        signals: &[Vec<f32>],
        dx: f64,
        opts: &WelchOptions,
        precision: Precision,
    ) -> Result<Option<Psd>, AnalysisError> {
        let mut acc = Averager::default();
        for r in signals {
            if r.len() < opts.segment_len {
                continue;
            }
            let psd = match precision {
                Precision::Double => self.planner.psd(r, 1.0 / dx, opts)?,
                Precision::Single => self.planner.psd_single(r, 1.0 / dx, opts)?,
            };
            acc.add(psd, welch_count(r.len(), opts));
        }
        Ok(acc.finish())
    }
}

/// FFT precision of a distance-domain estimate: double for reported spectra (equal to scipy),
/// single for the internal comb search.
#[derive(Clone, Copy)]
enum Precision {
    Double,
    Single,
}

/// Why `p` cannot be analysed at all, if it cannot: too few samples, or not moving.
fn check(p: &Passage, s: &SpectraSettings) -> Result<(), AnalysisError> {
    let samples = p.samples_used();
    if samples < s.min_samples {
        return Err(AnalysisError::TooFewSamples {
            samples,
            needed: s.min_samples,
        });
    }
    let v = p.mean_speed_mps;
    if v.is_nan() || v <= 0.5 {
        return Err(AnalysisError::NotMoving { speed_mps: v });
    }
    Ok(())
}

/// The passage's track over [t_a, t_b] as the resampler takes it.
fn resample_track(track: &[TrackPoint], t_a: f64, t_b: f64) -> Vec<dsp::TrackPoint> {
    track_over(track, t_a, t_b)
        .iter()
        .map(|q| dsp::TrackPoint {
            time_s: q.t,
            chainage_m: q.x,
        })
        .collect()
}

/// Each segment of `p` resampled on the chainage grid of step `dx` (m); segments too short
/// for it, or without track, are left out.
fn resample_segments(p: &Passage, dx: f64) -> Result<Vec<Vec<f32>>, AnalysisError> {
    let ropts = resample_options(dx);
    let mut resampled = Vec::new();
    for g in &p.segments {
        let pts = resample_track(&p.track, g.t0, g.t_end());
        if pts.len() < 2 {
            continue;
        }
        match dsp::resample_to_distance(&g.samples, g.t0, g.sample_rate_hz, &pts, &ropts) {
            Ok(r) => resampled.push(r.values),
            Err(dsp::DspError::TooShort { .. }) | Err(dsp::DspError::NoOverlap { .. }) => continue,
            Err(e) => return Err(e.into()),
        }
    }
    Ok(resampled)
}

/// True when `a` and `b` were sampled at the same instants along the same track: segment by
/// segment the same start, rate and number of samples, and equal track points over each.
fn co_sampled(a: &Passage, b: &Passage) -> bool {
    let same_points = |t0: f64, t1: f64| {
        let (ta, tb) = (track_over(&a.track, t0, t1), track_over(&b.track, t0, t1));
        ta.len() == tb.len() && ta.iter().zip(tb).all(|(p, q)| p.t == q.t && p.x == q.x)
    };
    a.segments.len() == b.segments.len()
        && a.segments.iter().zip(&b.segments).all(|(g, h)| {
            g.t0 == h.t0
                && g.sample_rate_hz == h.sample_rate_hz
                && g.samples.len() == h.samples.len()
                && same_points(g.t0, g.t_end())
        })
}

/// [`resample_segments`] of co-sampled passages ([`co_sampled`]), segment by segment all of
/// them in one [`dsp::resample_many_to_distance`]: per passage what `resample_segments` gives.
fn resample_together(members: &[&Passage], dx: f64) -> Result<Vec<Vec<Vec<f32>>>, dsp::DspError> {
    let ropts = resample_options(dx);
    let mut per: Vec<Vec<Vec<f32>>> = members.iter().map(|_| Vec::new()).collect();
    let first = members[0];
    for (k, g) in first.segments.iter().enumerate() {
        let pts = resample_track(&first.track, g.t0, g.t_end());
        if pts.len() < 2 {
            continue;
        }
        let signals: Vec<&[f32]> = members.iter().map(|p| &p.segments[k].samples[..]).collect();
        match dsp::resample_many_to_distance(&signals, g.t0, g.sample_rate_hz, &pts, &ropts) {
            Ok(out) => {
                for (v, d) in per.iter_mut().zip(out) {
                    v.push(d.values);
                }
            }
            Err(dsp::DspError::TooShort { .. }) | Err(dsp::DspError::NoOverlap { .. }) => {}
            Err(e) => {
                for r in per.into_iter().flatten() {
                    dsp::recycle_values(r);
                }
                return Err(e);
            }
        }
    }
    Ok(per)
}

/// The configured segment length, or the largest power of two that fits a short passage
/// (at least 1024 samples), with the overlap scaled in proportion.
fn fitted_options(segment_len: usize, overlap: usize, available: usize) -> Option<WelchOptions> {
    if available >= segment_len {
        return Some(WelchOptions {
            segment_len,
            overlap,
        });
    }
    let mut n = 1usize << (usize::BITS - 1 - available.max(1).leading_zeros());
    if n > available {
        n /= 2;
    }
    if n < 1024 {
        return None;
    }
    Some(WelchOptions {
        segment_len: n,
        overlap: overlap * n / segment_len,
    })
}

fn welch_count(len: usize, o: &WelchOptions) -> usize {
    1 + (len - o.segment_len) / (o.segment_len - o.overlap)
}

#[derive(Default)]
struct Averager {
    sum: Option<Psd>,
    weight: usize,
}

impl Averager {
    fn add(&mut self, psd: Psd, w: usize) {
        match &mut self.sum {
            None => {
                let mut p = psd;
                p.values.iter_mut().for_each(|v| *v *= w as f64);
                self.sum = Some(p);
            }
            Some(s) => {
                for (a, b) in s.values.iter_mut().zip(&psd.values) {
                    *a += b * w as f64;
                }
            }
        }
        self.weight += w;
    }

    fn finish(self) -> Option<Psd> {
        let w = self.weight as f64;
        self.sum.map(|mut p| {
            p.values.iter_mut().for_each(|v| *v /= w);
            p
        })
    }
}

/// The track points spanning [t_a, t_b] (one point of margin either side).
fn track_over(track: &[TrackPoint], t_a: f64, t_b: f64) -> &[TrackPoint] {
    let lo = track.partition_point(|p| p.t < t_a).saturating_sub(1);
    let hi = (track.partition_point(|p| p.t <= t_b) + 1).min(track.len());
    if lo >= hi {
        &[]
    } else {
        &track[lo..hi]
    }
}

/// Value of a PSD at x by linear interpolation between bins, dB.
fn psd_db_at(psd: &Psd, x: f64) -> Option<f64> {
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
            .filter(|w| w[1].t > w[0].t)
            .map(|w| (w[1].x - w[0].x) / (w[1].t - w[0].t))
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
    fn fraction_near(&self, u: f64, w: f64) -> f64 {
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

fn mark_wheel_flat_comb(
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
fn mark_indistinguishable(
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

/// The distance-domain segment cap for a wayside rail sensor: the vehicle's smallest wheelset
/// spacing (the bogie wheelbase). A rail sensor hears each wheel only while it is within a
/// few metres (the rail's decay length), so its corrugation line is a sum of short bursts, one
/// per wheel, whose phases follow the wheelset offsets: on the leading wheelset's chainage its
/// spectrum is the burst envelope (centred on 1/λ, about ±0.4 cycles/m wide) times the array
/// factor |Σ_k exp(−2πi·n·offset_k)|², which for a 2.2 m wheelbase has zeros every 0.45
/// cycles/m. Segments of 8 m resolve that ripple and the largest maximum can sit a lobe beside
/// 1/λ (the harder blind set, seed 949: 181 mm reported for 174.5 mm); segments no longer than
/// the wheelbase average it out, as the time domain's 5 Hz bins do.
pub fn rail_segment_cap_m(vehicle: &crate::config::Vehicle) -> Option<f64> {
    vehicle.min_wheelset_spacing_m()
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Libraries, Side};
    use crate::section::{Location, Segment, SensorInfo};
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// A braking passage (20 -> 12 m/s): a spatial sinusoid (corrugation, λ = 50 mm) and a
    /// temporal sinusoid (self-excited, 300 Hz) on broadband noise with a broad P2-like hump.
    fn passage(decel: f64) -> (Passage, f64) {
        let dur = if decel > 0.0 { 8.0 / decel } else { 10.0 };
        passage_with(20.0, -decel, dur, &[(0.050, 1.0)], &[(300.0, 0.7)])
    }

    /// A passage at speed v0 + accel·t for `dur` s: spatial sinusoids (wavelength m,
    /// amplitude) and temporal ones (Hz, amplitude) on the broadband noise and hump of
    /// [`passage`]; returns it with its mean speed.
    fn passage_with(
        v0: f64,
        accel: f64,
        dur: f64,
        spatial: &[(f64, f64)],
        temporal: &[(f64, f64)],
    ) -> (Passage, f64) {
        let fs = 20480.0;
        let n = (dur * fs) as usize;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let noise = Normal::new(0.0, 1.0).unwrap();
        let (w0, z) = (2.0 * std::f64::consts::PI * 70.0, 0.4);
        // Broad hump: white noise through a 2nd-order resonator (Q ≈ 1.25), plus white floor.
        let (mut y1, mut y2) = (0.0, 0.0);
        let dt = 1.0 / fs;
        let a1 = 2.0 * (-z * w0 * dt).exp() * ((w0 * dt) * (1.0 - z * z).sqrt()).cos();
        let a2 = -(-2.0 * z * w0 * dt).exp();
        let mut samples = Vec::with_capacity(n);
        let tau = 2.0 * std::f64::consts::PI;
        for i in 0..n {
            let t = i as f64 / fs;
            let x = v0 * t + 0.5 * accel * t * t;
            let y = a1 * y1 + a2 * y2 + noise.sample(&mut rng);
            y2 = y1;
            y1 = y;
            let mut s = 0.002 * y + 0.2 * noise.sample(&mut rng);
            for &(lambda, a) in spatial {
                s += a * (tau * x / lambda).sin();
            }
            for &(f, a) in temporal {
                s += a * (tau * f * t).sin();
            }
            samples.push(s as f32);
        }
        let track: Vec<TrackPoint> = (0..=(dur * 100.0) as usize)
            .map(|k| {
                let t = k as f64 / 100.0;
                TrackPoint {
                    t,
                    x: v0 * t + 0.5 * accel * t * t,
                    v: v0 + accel * t,
                }
            })
            .collect();
        let x_end = v0 * dur + 0.5 * accel * dur * dur;
        let sensor = SensorInfo::left_axle_box("s");
        let p = one_segment_passage(sensor, samples, fs, track, dur, x_end / dur);
        (p, x_end / dur)
    }

    /// A complete passage of one contiguous segment from t = 0 to `dur`.
    fn one_segment_passage(
        sensor: SensorInfo,
        samples: Vec<f32>,
        fs: f64,
        track: Vec<TrackPoint>,
        dur: f64,
        mean_speed_mps: f64,
    ) -> Passage {
        Passage {
            section_idx: 0,
            passage_idx: 0,
            sensor,
            t_start: 0.0,
            t_end: dur,
            segments: vec![Segment {
                t0: 0.0,
                sample_rate_hz: fs,
                samples,
            }],
            track,
            mean_speed_mps,
            decided_log_time_ns: 0,
            complete: true,
            issues: vec![],
            deferred: None,
        }
    }

    /// The smear-hump test on the braking passage of
    /// `braking_separates_wavelength_fixed_from_frequency_fixed` (a 50 mm line smeared over
    /// 240–400 Hz): the 300 Hz vibration in the middle of the smear stands clear of the smear's
    /// own level and is no hump, while the smear's level at 260 and 350 Hz is one; off the
    /// smear there is no speed density and no verdict. (The blind "harder" case with
    /// seed 402, whose accelerating T2 section showed humps of the gear-mesh smear as
    /// frequency-fixed peaks, is the regression test `test_blind_regressions.py`.)
    #[test]
    fn smear_humps_are_told_from_vibrations_on_the_smear() {
        let (p, _) = passage(1.0);
        let s = analyse(&p);
        let speeds = SpeedProfile::from_track(&p.track);
        let (t, d) = (s.time_psd.as_ref(), s.distance_psd.as_ref());
        let hump = |f: f64| smear_hump(t, d, &speeds, f, 20.0).expect("both spectra");
        assert!(!hump(300.0), "the 300 Hz vibration taken for a hump");
        assert!(hump(350.0), "the smear's level at 350 Hz not recognised");
        assert!(hump(260.0), "the smear's level at 260 Hz not recognised");
        // Off the smear (no speed there) nothing is a hump of it.
        assert_eq!(smear_hump(t, d, &speeds, 500.0, 20.0), None);
    }

    /// Passages analysed together are analysed as each is alone: two sensors sampled at the
    /// same instants along the same braking track (resampled together), one sampled at other
    /// instants (shifted by half a sample; alone), one too short (the same error) — every
    /// spectrum, peak and band equal.
    #[test]
    fn passages_analysed_together_are_each_analysed_alone() {
        let libs = Libraries::builtin().unwrap();
        let (a, _) = passage_with(20.0, -1.0, 8.0, &[(0.050, 1.0)], &[(300.0, 0.7)]);
        let (mut b, _) = passage_with(20.0, -1.0, 8.0, &[(0.071, 0.5)], &[(420.0, 0.3)]);
        b.sensor.sensor_id = "b".into();
        b.sensor.side = Side::Right;
        let mut c = b.clone();
        c.segments[0].t0 += 0.5 / 20480.0;
        let mut short = a.clone();
        short.segments[0].samples.truncate(1000);
        assert!(co_sampled(&a, &b) && !co_sampled(&a, &c));
        assert_ne!(a.segments[0].samples, b.segments[0].samples);
        let all = [&a, &b, &c, &short];
        let (s, l) = (&libs.analysis.spectra, &libs.analysis.roughness_limit);
        let together = Analyser::new().analyse_many(&all, s, l, Some(2.6), None);
        assert_eq!(together.len(), all.len());
        for (p, t) in all.iter().zip(&together) {
            let alone = Analyser::new().analyse(p, s, l, Some(2.6), None);
            match (alone, t) {
                (Ok(x), Ok(y)) => {
                    assert!(x.distance_psd.is_some() && x.time_psd.is_some());
                    assert_eq!(x.time_psd, y.time_psd);
                    assert_eq!(x.distance_psd, y.distance_psd);
                    assert_eq!(x.peaks, y.peaks);
                    assert_eq!(x.roughness, y.roughness);
                    assert_eq!(x.roughness_excess_db, y.roughness_excess_db);
                }
                (Err(x), Err(y)) => assert_eq!(x.to_string(), y.to_string()),
                (x, y) => panic!("alone {:?}, together {:?}", x.is_ok(), y.is_ok()),
            }
        }
        assert!(together[3].is_err());
    }

    /// The passage analysed with the built-in settings.
    fn analyse(p: &Passage) -> PassageSpectra {
        let libs = Libraries::builtin().unwrap();
        Analyser::new()
            .analyse(
                p,
                &libs.analysis.spectra,
                &libs.analysis.roughness_limit,
                None,
                None,
            )
            .unwrap()
    }

    /// A wayside passage: a sensor at 300 m hears the wheels at `offsets` pass at `v` m/s, each
    /// through the rail's Winkler shape e^(−β|d|)(cos βd + sin β|d|) (β 1.2 /m) over a
    /// corrugation of wavelength `lambda` (m), plus white noise; the track is the leading
    /// wheelset's chainage, from 15 m before the sensor until the last wheelset is 15 m past.
    fn wayside_passage(lambda: f64, v: f64, offsets: &[f64]) -> Passage {
        let (fs, x_s, beta) = (20480.0, 300.0, 1.2);
        let (x0, x1) = (x_s - 15.0, x_s + offsets.last().unwrap() + 15.0);
        let dur = (x1 - x0) / v;
        let n = (dur * fs) as usize;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let noise = Normal::new(0.0, 0.05).unwrap();
        let tau = 2.0 * std::f64::consts::PI;
        let samples: Vec<f32> = (0..n)
            .map(|i| {
                let x = x0 + v * i as f64 / fs;
                let s: f64 = offsets
                    .iter()
                    .map(|off| {
                        let d = (x - off - x_s).abs();
                        let shape = (-beta * d).exp() * ((beta * d).cos() + (beta * d).sin());
                        shape * (tau * (x - off) / lambda).sin()
                    })
                    .sum();
                (s + noise.sample(&mut rng)) as f32
            })
            .collect();
        let track = (0..=(dur * 100.0) as usize)
            .map(|k| {
                let t = k as f64 / 100.0;
                TrackPoint {
                    t,
                    x: x0 + v * t,
                    v,
                }
            })
            .collect();
        let sensor = SensorInfo {
            sensor_id: "rail".into(),
            location: Location::Rail,
            side: Side::Left,
            axis: 0,
            wheelset: 0,
            mount_chainage_m: x_s,
        };
        one_segment_passage(sensor, samples, fs, track, dur, v)
    }

    /// The wheelbase's array factor: with the demo vehicle's offsets (0, 2.2, 12.6, 14.8 m)
    /// and λ on one of its zeros (1/λ = 12.5/2.2 cycles/m, λ = 176 mm) the wayside line
    /// splits in two lobes beside 1/λ; with the distance segments capped at the wheelbase the
    /// strongest peak gives λ within 2 % (uncapped, 8 m segments: 170.3 mm, 3.2 % off), and so
    /// it does off the zero (λ 150 mm, 60 mm).
    #[test]
    fn wayside_corrugation_wavelength_is_not_pulled_by_the_wheelbase_ripple() {
        let libs = Libraries::builtin().unwrap();
        let vehicle = &libs.vehicles.vehicles["metro_b"];
        let offsets = vehicle.wheelset_offsets_m.clone();
        let cap = rail_segment_cap_m(vehicle);
        assert_eq!(cap, Some(offsets[1] - offsets[0]));
        for lambda in [2.2 / 12.5, 0.150, 0.060] {
            let p = wayside_passage(lambda, 15.5, &offsets);
            let run = |cap: Option<f64>| {
                Analyser::new()
                    .analyse(
                        &p,
                        &libs.analysis.spectra,
                        &libs.analysis.roughness_limit,
                        None,
                        cap,
                    )
                    .unwrap()
            };
            let spectra = run(cap);
            let top = &spectra.peaks[0];
            let err = top.wavelength_mm / (1000.0 * lambda) - 1.0;
            eprintln!(
                "λ {:.1} mm: capped {:.1} mm ({:+.1} %), uncapped {:.1} mm",
                1000.0 * lambda,
                top.wavelength_mm,
                100.0 * err,
                run(None).peaks[0].wavelength_mm
            );
            assert!(err.abs() < 0.02, "λ {lambda}: strongest peak {top:?}");
            // Constant speed: one wayside passage cannot tell f = v/λ from a fixed f.
            assert_eq!(top.kind, PeakKind::Indeterminate, "{top:?}");
        }
    }

    #[test]
    fn braking_separates_wavelength_fixed_from_frequency_fixed() {
        let (p, v) = passage(1.0);
        let s = analyse(&p);
        let wf = s
            .peaks
            .iter()
            .find(|q| q.kind == PeakKind::WavelengthFixed)
            .expect("a wavelength-fixed peak");
        assert!(
            (wf.wavelength_mm - 50.0).abs() / 50.0 < 0.01,
            "{:?}",
            s.peaks
        );
        assert!((wf.frequency_hz - v / 0.05).abs() / (v / 0.05) < 0.01);
        let ff = s
            .peaks
            .iter()
            .find(|q| q.kind == PeakKind::FrequencyFixed)
            .expect("a frequency-fixed peak");
        assert!(
            (ff.frequency_hz - 300.0).abs() / 300.0 < 0.005,
            "{:?}",
            s.peaks
        );
        // The broad hump at 70 Hz is well above the floor, yet not a peak; nothing else stands out.
        let tp = s.time_psd.as_ref().unwrap();
        let hump = 10.0
            * (tp.values[(70.0 / tp.bin_width) as usize]
                / tp.values[(1000.0 / tp.bin_width) as usize])
                .log10();
        assert!(hump > 10.0, "hump only {hump:.1} dB above the floor");
        assert!(
            s.peaks.iter().all(|q| (q.frequency_hz - 70.0).abs() > 25.0),
            "{:?}",
            s.peaks
        );
        assert_eq!(s.peaks.len(), 2, "{:?}", s.peaks);
    }

    #[test]
    fn constant_speed_is_indeterminate_but_located() {
        let (p, v) = passage(0.0);
        let s = analyse(&p);
        assert!((v - 20.0).abs() < 1e-9);
        let at = |f: f64| {
            s.peaks
                .iter()
                .find(|q| (q.frequency_hz - f).abs() / f < 0.01)
        };
        let c = at(400.0).expect("corrugation at 400 Hz");
        assert!((c.wavelength_mm - 50.0).abs() < 0.5);
        assert!(at(300.0).is_some(), "{:?}", s.peaks);
        assert!(s.peaks.iter().all(|q| q.kind != PeakKind::VehicleSignature));
    }

    /// Without a time spectrum a peak's psd_db is the distance-domain PSD converted at the
    /// passage speed, S_t(f) = S_x(f/v)/v (never null); the conversion itself checked on the
    /// broadband floor of a constant-speed passage, where both spectra exist (within 1 dB).
    #[test]
    fn psd_db_falls_back_to_the_converted_distance_spectrum() {
        let (p, v) = passage(0.0);
        let s = analyse(&p);
        let (tp, dp) = (
            s.time_psd.as_ref().unwrap(),
            s.distance_psd.as_ref().unwrap(),
        );
        for f in [700.0, 900.0, 1100.0] {
            let t = psd_db_at(tp, f).unwrap();
            let d = psd_db_at(dp, f / v).unwrap() - 10.0 * v.log10();
            assert!(
                (t - d).abs() < 1.0,
                "{f} Hz: time {t:.2} dB, distance {d:.2} dB"
            );
        }
        let libs = Libraries::builtin().unwrap();
        let speeds = SpeedProfile::from_track(&p.track);
        let peaks = merge_peaks(None, Some(dp), v, &speeds, &libs.analysis.spectra);
        assert!(!peaks.is_empty());
        for q in &peaks {
            let want = psd_db_at(dp, q.frequency_hz / v).unwrap() - 10.0 * v.log10();
            assert!(
                q.psd_db.is_finite() && (q.psd_db - want).abs() < 1e-9,
                "{q:?}"
            );
        }
    }
}
