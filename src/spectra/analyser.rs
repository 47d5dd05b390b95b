//! The analysis of one passage (a transform, pure): time-domain Welch PSD, the segments
//! resampled on chainage ([`Resampler`]) and their Welch PSD, peaks merged and classified,
//! wheel-flat combs and wayside smear marks, roughness levels.

use super::comb::mark_wheel_flat_comb;
use super::peaks::merge_peaks;
use super::smear::mark_indistinguishable;
use super::speed::SpeedProfile;
use super::{AnalysisError, PassageSpectra, RoughnessBand};
use crate::config::{RoughnessLimitBand, SpectraSettings};
use crate::dsp::TrackPoint;
use crate::dsp::{self, Psd, Resampler, WelchOptions, WelchPlanner};
use crate::section::Passage;

/// Reusable analysis state (FFT plans, resampling banks and buffers); one per worker.
pub struct Analyser {
    planner: WelchPlanner,
    resampler: Resampler,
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
            resampler: Resampler::new(),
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
    /// together ([`Resampler::resample_many`]: grid times, kernel positions and bank rows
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
            let dx = settings.distance_step_m;
            if let Ok(per) = resample_together(&mut self.resampler, &members, dx) {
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
                    self.resampler.recycle_values(r);
                }
                return Err(e);
            }
        };
        let resampled = match pre {
            Some(r) => r,
            None => resample_segments(&mut self.resampler, passage, settings.distance_step_m)?,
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
            self.resampler.recycle_values(r);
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

/// Each segment of `p` resampled on the chainage grid of step `dx` (m); segments too short
/// for it, or without track, are left out.
fn resample_segments(
    resampler: &mut Resampler,
    p: &Passage,
    dx: f64,
) -> Result<Vec<Vec<f32>>, AnalysisError> {
    let ropts = resample_options(dx);
    let mut resampled = Vec::new();
    for g in &p.segments {
        let pts = track_over(&p.track, g.t0, g.t_end());
        if pts.len() < 2 {
            continue;
        }
        match resampler.resample(&g.samples, g.t0, g.sample_rate_hz, pts, &ropts) {
            Ok(r) => resampled.push(r.values),
            Err(dsp::DspError::TooShort { .. }) | Err(dsp::DspError::NoOverlap { .. }) => continue,
            Err(e) => return Err(e.into()),
        }
    }
    Ok(resampled)
}

/// True when `a` and `b` were sampled at the same instants along the same track: segment by
/// segment the same start, rate and number of samples, and equal track points over each.
pub(super) fn co_sampled(a: &Passage, b: &Passage) -> bool {
    let same_points = |t0: f64, t1: f64| {
        let (ta, tb) = (track_over(&a.track, t0, t1), track_over(&b.track, t0, t1));
        ta.len() == tb.len()
            && ta
                .iter()
                .zip(tb)
                .all(|(p, q)| p.time_s == q.time_s && p.chainage_m == q.chainage_m)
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
/// them in one [`Resampler::resample_many`]: per passage what `resample_segments` gives.
fn resample_together(
    resampler: &mut Resampler,
    members: &[&Passage],
    dx: f64,
) -> Result<Vec<Vec<Vec<f32>>>, dsp::DspError> {
    let ropts = resample_options(dx);
    let mut per: Vec<Vec<Vec<f32>>> = members.iter().map(|_| Vec::new()).collect();
    let first = members[0];
    for (k, g) in first.segments.iter().enumerate() {
        let pts = track_over(&first.track, g.t0, g.t_end());
        if pts.len() < 2 {
            continue;
        }
        let signals: Vec<&[f32]> = members.iter().map(|p| &p.segments[k].samples[..]).collect();
        match resampler.resample_many(&signals, g.t0, g.sample_rate_hz, pts, &ropts) {
            Ok(out) => {
                for (v, d) in per.iter_mut().zip(out) {
                    v.push(d.values);
                }
            }
            Err(dsp::DspError::TooShort { .. }) | Err(dsp::DspError::NoOverlap { .. }) => {}
            Err(e) => {
                for r in per.into_iter().flatten() {
                    resampler.recycle_values(r);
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
pub(super) fn track_over(track: &[TrackPoint], t_a: f64, t_b: f64) -> &[TrackPoint] {
    let lo = track.partition_point(|p| p.time_s < t_a).saturating_sub(1);
    let hi = (track.partition_point(|p| p.time_s <= t_b) + 1).min(track.len());
    if lo >= hi {
        &[]
    } else {
        &track[lo..hi]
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
