//! Distance-domain resampling (a transform): a signal sampled uniformly in time plus a position
//! track (time in s, chainage in m) becomes the same signal on a uniform chainage grid of step
//! `dx_m` (m), so that a fixed wavelength on the rail is a fixed wavenumber (cycles/m) whatever
//! the speed profile.
//!
//! Method.
//! 1. The position track c(t) is interpolated piecewise-linearly or with a monotone cubic
//!    (Fritsch–Carlson PCHIP, as `scipy.interpolate.PchipInterpolator`) and inverted exactly
//!    (safeguarded Newton per interval) to get the time t_k of every grid point x_k = k·dx.
//! 2. The signal is evaluated at t_k with a windowed sinc kernel (a Kaiser window, β = 8, with
//!    its pedestal removed so the kernel falls continuously to zero at the window's edge;
//!    `half_width` taps each side at full bandwidth, weights renormalised to unit DC gain). Its
//!    cutoff is `cutoff` times the lower of the input Nyquist fs/2 and the local output Nyquist
//!    in time, 1/(2·Δt_k) with Δt_k the local time step between grid points. Where the train
//!    is slower than dx·fs the kernel therefore widens by fs·Δt_k and low-passes the signal
//!    before it is decimated: this is the anti-alias step (the cost per input sample stays
//!    ≈ 2·half_width). The kernel, as a function of the offset scaled by the bandwidth ratio,
//!    is tabulated once (1024 phases per input sample, linear interpolation between phases,
//!    shared by all threads); against direct evaluation of sinc and window the table's error is
//!    below 2e-6 of the signal rms (unit test `tabulated_kernel_matches_exact_kernel`,
//!    measured ≤ 5.9e-7 on white noise). From the table, per bandwidth ratio rounded down to
//!    a grid of 256 per octave (the pass band narrows by at most 0.27 %), a polyphase bank is
//!    built: 1025 rows of single-precision weights, one per phase, each normalised to unit
//!    sum. An interior output is then the interpolation between two rows' dot products with
//!    the same contiguous samples, interpolated lane by lane before one horizontal sum
//!    (`bank::Bank`, built per [`Resampler`]; AVX2/FMA intrinsics where the processor has them), agreeing with the direct kernel within 2e-6 of the rms (unit test
//!    `bank_matches_exact_kernel`, measured ≤ 1.0e-6). Outputs within a row of either end, and
//!    kernels wider than 64 taps (a train nearly at a standstill), use the table per tap.
//!    The sums run in single precision (the bags' samples are f32; other inputs are converted
//!    first): rounding ≈ 1e-7 of the signal level.
//!
//!    The grid times come from a guess by the inverse Hermite cubic of the track interval.
//!    Where an a-priori bound on the guess's error (the Hermite remainder of the inverse
//!    function, from the interval's cubic; unit test `guess_error_bound_holds`) is within the
//!    tolerance (1e-13 of the chainage), as on the 2 ms intervals of a running train, the guess
//!    is the answer; otherwise one Newton step follows, checked against the tolerance and
//!    otherwise refined by a bracketed Newton iteration. All grid points of a track interval
//!    at once (vectorised), the interval redone point by point if any misses the tolerance.
//!
//! 3. Decimation first (anti-alias stage for slow trains). When every grid point is slower than
//!    half the input rate (ρ_max = max 1/(fs·Δt_k) ≤ ½), the signal is first low-passed and
//!    decimated by the largest integer factor M with M·ρ_max ≤ 1 that leaves the FIR a
//!    transition band of at least 0.4 of the decimated Nyquist frequency ([`Decimator`]:
//!    Kaiser-windowed sinc, β = 8, evaluated at every M-th sample only, 32 outputs at a time
//!    from the signal's M polyphase components), and the kernel of step 2
//!    then runs on the decimated signal at M times the bandwidth ratio, so its support shrinks
//!    M-fold (at 25 km/h, 1 mm steps and 20.48 kHz: M = 2, 45 FIR taps per decimated sample,
//!    half the kernel taps). The FIR sums in single precision (the bags' samples are f32;
//!    rounding ≈ 1e-7 of the signal level). The FIR's passband reaches the kernel's cutoff
//!    (its ripple, ≈ 10^(−81/20) < 1e-4 of the amplitude, i.e. < 0.001 dB, adds to the
//!    kernel's passband error) and its stopband (≥ 80 dB) starts where an alias would fall into the kernel's
//!    pass or transition band; content between the two folds onto the kernel's stopband. So the
//!    decimated path passes and rejects the same bands as the direct one (unit test
//!    `decimation_matches_direct_kernel`); near the ends of the signal the FIR is truncated and
//!    renormalised too, which extends the less accurate edge region by half the FIR length.
//!
//! Passband error (unit tests `passband_error_is_small` and `slow_train_does_not_alias`,
//! half_width 16, cutoff 0.9): up to 0.3 of the effective sampling rate (the lower of fs and
//! v/dx) the error is below 2e-4 of the amplitude (measured ≤ 8.3e-5, < 0.001 dB; 6.4e-5 at
//! 0.2 of the rate at 5 m/s, decimated by 3 first; 2.1e-4 at 0.1 of the rate with half_width
//! 6, decimated by 2); a tone above the effective Nyquist frequency is suppressed by more than
//! 60 dB (measured residual 2.0e-7 rms for 0.707 in, −131 dB, at 5 m/s; 1.9e-5, −91 dB,
//! with the direct kernel before decimation was added). Samples within
//! half_width input samples of either end of the signal use a truncated, renormalised kernel
//! and are less accurate.
//!
//! State. The kernel tables are read-only and shared by every thread (built once per
//! (half_width, cutoff), [`prepare_kernel`]). Everything mutable — work buffers, spare output
//! buffers, the banks built so far — belongs to a [`Resampler`] that its user owns (one per
//! analysis worker) and passes to every call; the free functions [`resample_to_distance`] and
//! [`resample_many_to_distance`] use a fresh one. The results never depend on it.
//!
//! Files: `grid` (grid times per track interval, the inverse-Hermite guess; kernel positions
//! and ratios), `track` (the track curve), `kernel` (the kernel table), `bank` (polyphase
//! banks and the interpolation loop), `decimate` (decimation); the AVX2/FMA code is in
//! [`dsp::simd`](crate::dsp).

mod bank;
mod decimate;
mod grid;
mod kernel;
#[cfg(test)]
mod tests;
mod track;

use super::{check_finite, DspError, Result};
pub(in crate::dsp) use bank::BANK_PHASES;
use bank::{interpolate, BankCache};
use decimate::Decimator;
use grid::GridPoints;
use kernel::Kernel;
use track::TrackCurve;

/// One point of a position track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackPoint {
    /// Time on the same clock as the signal's first-sample time (s).
    pub time_s: f64,
    /// Chainage (m); must not decrease along the track.
    pub chainage_m: f64,
}

/// How the position track is interpolated between its points.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TrackInterp {
    /// Piecewise linear chainage (piecewise constant speed).
    Linear,
    /// Monotone piecewise cubic Hermite (PCHIP); follows braking and acceleration smoothly.
    MonotoneCubic,
}

/// Options of [`resample_to_distance`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResampleOptions {
    /// Grid step (m), e.g. 0.001; grid points are integer multiples of it.
    pub dx_m: f64,
    /// Interpolation of the position track.
    pub track_interp: TrackInterp,
    /// Kernel taps on each side at full bandwidth (≥ 2); 16 is a good default.
    pub half_width: usize,
    /// Fraction (0, 1] of the effective Nyquist frequency the kernel passes; 0.9 default.
    pub cutoff: f64,
}

impl Default for ResampleOptions {
    fn default() -> Self {
        ResampleOptions {
            dx_m: 0.001,
            track_interp: TrackInterp::MonotoneCubic,
            half_width: 16,
            cutoff: 0.9,
        }
    }
}

/// A signal on a uniform chainage grid.
#[derive(Debug, Clone, PartialEq)]
pub struct DistanceSignal {
    /// Chainage of `values[0]` (m), an integer multiple of `dx_m`.
    pub x0_m: f64,
    /// Grid step (m).
    pub dx_m: f64,
    /// Samples, in the unit of the input signal; single precision, as the interpolation sums
    /// (see [`Sample`]).
    pub values: Vec<f32>,
}

impl DistanceSignal {
    /// Samples per metre (the `sample_rate` to give to the Welch estimator).
    pub fn samples_per_m(&self) -> f64 {
        1.0 / self.dx_m
    }

    /// Chainage of sample `k` (m).
    pub fn x(&self, k: usize) -> f64 {
        self.x0_m + k as f64 * self.dx_m
    }
}

/// Lower bound of the relative kernel bandwidth, to bound the kernel width near a standstill.
const MIN_BANDWIDTH_RATIO: f64 = 1e-3;

/// Resampling state owned by its user (e.g. one per analysis worker): the work buffers of the
/// last calls, output buffers handed back ([`recycle_values`](Self::recycle_values)) and the
/// polyphase banks built so far. Reusing one only saves allocation, page faults and bank
/// building: every result is the same as with a fresh one (the kernel tables are shared,
/// read-only, by every thread).
#[derive(Default)]
pub struct Resampler {
    scratch: Scratch,
    banks: BankCache,
}

impl std::fmt::Debug for Resampler {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Resampler")
            .field("spare_values", &self.scratch.spare_values.len())
            .finish_non_exhaustive()
    }
}

/// Resamples `samples` (taken at `t0_s + i / sample_rate_hz`) onto the chainage grid
/// `k · dx_m` covering the overlap of the signal and the position `track`.
///
/// Errors: a track with fewer than 2 points, times not strictly increasing or chainage
/// decreasing ([`DspError::NonMonotonic`]), non-finite values, no time overlap, or an overlap
/// spanning fewer than 2 grid points.
pub fn resample_to_distance<T: Sample>(
    samples: &[T],
    t0_s: f64,
    sample_rate_hz: f64,
    track: &[TrackPoint],
    opts: &ResampleOptions,
) -> Result<DistanceSignal> {
    Resampler::new().resample(samples, t0_s, sample_rate_hz, track, opts)
}

impl Resampler {
    /// A resampler with no buffers and no banks yet.
    pub fn new() -> Resampler {
        Resampler::default()
    }

    /// [`resample_to_distance`] with this resampler's buffers and banks.
    pub fn resample<T: Sample>(
        &mut self,
        samples: &[T],
        t0_s: f64,
        sample_rate_hz: f64,
        track: &[TrackPoint],
        opts: &ResampleOptions,
    ) -> Result<DistanceSignal> {
        let mut out = self.resample_many(&[samples], t0_s, sample_rate_hz, track, opts)?;
        Ok(out.pop().expect("one signal in, one out"))
    }

    /// [`resample_many_to_distance`] with this resampler's buffers and banks.
    pub fn resample_many<T: Sample>(
        &mut self,
        signals: &[&[T]],
        t0_s: f64,
        sample_rate_hz: f64,
        track: &[TrackPoint],
        opts: &ResampleOptions,
    ) -> Result<Vec<DistanceSignal>> {
        validate(t0_s, sample_rate_hz, opts)?;
        let len = signals.first().map_or(0, |s| s.len());
        if let Some(s) = signals.iter().find(|s| s.len() != len) {
            return Err(DspError::BadOption {
                name: "signal length",
                value: s.len() as f64,
                expected: "the length of the first signal (signals resampled together)",
            });
        }
        if len < 2 {
            return Err(DspError::TooShort {
                what: "resample signal",
                len,
                needed: 2,
            });
        }
        for s in signals {
            check_finite("resample signal", s)?;
        }
        let curve = TrackCurve::new(track, opts.track_interp)?;
        let converted: Vec<std::borrow::Cow<'_, [f32]>> =
            signals.iter().map(|s| T::as_f32(s)).collect();

        let signal_end_s = t0_s + (len - 1) as f64 / sample_rate_hz;
        let t_lo = t0_s.max(curve.t[0]);
        let t_hi = signal_end_s.min(curve.t[curve.t.len() - 1]);
        // Both ends are finite (validated above).
        if t_hi <= t_lo {
            return Err(DspError::NoOverlap {
                signal_start_s: t0_s,
                signal_end_s,
                track_start_s: curve.t[0],
                track_end_s: curve.t[curve.t.len() - 1],
            });
        }
        let x_lo = curve.eval(t_lo);
        let x_hi = curve.eval(t_hi);
        let dx = opts.dx_m;
        // Tolerance of 1e-9 grid steps so a grid point exactly on an end is kept.
        let k_first = (x_lo / dx - 1e-9).ceil();
        let k_last = (x_hi / dx + 1e-9).floor();
        let n_out = if k_last >= k_first {
            (k_last - k_first) as usize + 1
        } else {
            0
        };
        if n_out < 2 {
            return Err(DspError::TooShort {
                what: "resample grid over the overlap",
                len: n_out,
                needed: 2,
            });
        }

        // Times of the grid points (monotone, so one forward sweep over the track intervals).
        // Work buffers reused across calls (fresh multi-megabyte buffers cost page faults
        // comparable to the arithmetic).
        let Resampler {
            scratch:
                Scratch {
                    times,
                    decimated,
                    phases,
                    spare_values,
                },
            banks,
        } = self;
        empty_with_capacity(times, n_out);
        curve.invert_grid(k_first, dx, n_out, (x_lo, x_hi), (t_lo, t_hi), times);

        // Relative bandwidth of the kernel at every grid point (local output rate / input rate),
        // computed where it is used (a buffer of it cost as much as computing it twice).
        let times = &times[..];
        let mut grid = GridPoints {
            times,
            t0_s,
            rate: sample_rate_hz,
            sample_rate_hz,
            factor: 1.0,
        };
        // The largest ratio is that of the shortest step (the ratio falls with the step; a step
        // ≤ 0 has ratio 1, the largest possible).
        let dt_min = grid.dt_min();
        let ratio_max = grid.ratio_of(dt_min);
        let kernel = Kernel::cached(opts.half_width, opts.cutoff);
        // Per signal the smallest spare output buffer that holds the grid, else a new one.
        let mut values: Vec<Vec<f32>> = (0..signals.len())
            .map(|_| {
                let fit = (0..spare_values.len())
                    .filter(|&i| spare_values[i].capacity() >= n_out)
                    .min_by_key(|&i| spare_values[i].capacity());
                match fit {
                    Some(i) => {
                        let mut v = spare_values.swap_remove(i);
                        v.clear();
                        v
                    }
                    None => Vec::with_capacity(n_out + n_out / 4),
                }
            })
            .collect();
        match Decimator::plan(ratio_max, opts.half_width, opts.cutoff) {
            Some(dec) => {
                if decimated.len() < signals.len() {
                    decimated.resize_with(signals.len(), Vec::new);
                }
                for (x, y) in converted.iter().zip(decimated.iter_mut()) {
                    dec.apply(x, y, phases);
                }
                grid.factor = dec.factor as f64;
                grid.rate = sample_rate_hz / grid.factor;
                let xs: Vec<&[f32]> = decimated[..signals.len()].iter().map(|d| &d[..]).collect();
                interpolate(&kernel, banks, &xs, &grid, &mut values);
            }
            None => {
                let xs: Vec<&[f32]> = converted.iter().map(|c| &c[..]).collect();
                interpolate(&kernel, banks, &xs, &grid, &mut values);
            }
        }
        Ok(values
            .into_iter()
            .map(|values| DistanceSignal {
                x0_m: k_first * dx,
                dx_m: dx,
                values,
            })
            .collect())
    }

    /// Hands back the `values` of a [`DistanceSignal`] that is no longer needed, for the next
    /// resampling by this resampler (a fresh multi-megabyte output costs page faults).
    pub fn recycle_values(&mut self, v: Vec<f32>) {
        let s = &mut self.scratch;
        if s.spare_values.len() < SPARE_VALUES && v.capacity() > 0 {
            s.spare_values.push(v);
        }
    }
}

/// [`resample_to_distance`] of several signals taken at the same instants (the same `t0_s`,
/// rate and length; e.g. the sensors of one wheelset) along the same `track`: each output is
/// bit for bit the one [`resample_to_distance`] gives for its signal, but the grid times, the
/// kernel positions and bandwidths, and the filter-bank rows are worked out once for all of
/// them (the rows, read for the first signal, are still in cache for the others).
///
/// Errors: as [`resample_to_distance`] for any of the signals, and signals of unequal
/// lengths ([`DspError::BadOption`] `signal length`).
pub fn resample_many_to_distance<T: Sample>(
    signals: &[&[T]],
    t0_s: f64,
    sample_rate_hz: f64,
    track: &[TrackPoint],
    opts: &ResampleOptions,
) -> Result<Vec<DistanceSignal>> {
    Resampler::new().resample_many(signals, t0_s, sample_rate_hz, track, opts)
}

/// Builds the kernel table of these options now (it is shared by every thread) instead of at
/// the first [`resample_to_distance`] that needs it; the results are the same either way.
pub fn prepare_kernel(opts: &ResampleOptions) {
    let _ = Kernel::cached(opts.half_width, opts.cutoff);
}

/// Empties `v` and makes room for `n` elements: a buffer too small is replaced, not grown (its
/// contents are not needed, and growing copies them into freshly faulted pages), with a
/// quarter to spare, so that passages of similar lengths do not each fault in a new buffer.
fn empty_with_capacity<T>(v: &mut Vec<T>, n: usize) {
    v.clear();
    if v.capacity() < n {
        *v = Vec::with_capacity(n + n / 4);
    }
}

/// A sample type [`resample_to_distance`] accepts. The interpolation sums in single
/// precision (the bags' samples are f32; the rounding, ≈ 1e-7 of the signal level, is far
/// below the kernel's passband error), so other types are converted first.
pub trait Sample: Copy + Into<f64> {
    /// The samples as f32, borrowed where they already are.
    fn as_f32(x: &[Self]) -> std::borrow::Cow<'_, [f32]>;
}

impl Sample for f32 {
    fn as_f32(x: &[f32]) -> std::borrow::Cow<'_, [f32]> {
        std::borrow::Cow::Borrowed(x)
    }
}

impl Sample for f64 {
    fn as_f32(x: &[f64]) -> std::borrow::Cow<'_, [f32]> {
        std::borrow::Cow::Owned(x.iter().map(|&v| v as f32).collect())
    }
}

/// Work buffers of a [`Resampler`].
#[derive(Default)]
struct Scratch {
    /// Time of every grid point (s).
    times: Vec<f64>,
    /// The decimated signals, when the signals are decimated first.
    decimated: Vec<Vec<f32>>,
    /// The input split into its `factor` polyphase components, for the decimator.
    phases: Vec<f32>,
    /// Output buffers handed back ([`Resampler::recycle_values`]), for the next outputs.
    spare_values: Vec<Vec<f32>>,
}

/// Spare output buffers kept per resampler at most.
const SPARE_VALUES: usize = 8;

fn validate(t0_s: f64, sample_rate_hz: f64, opts: &ResampleOptions) -> Result<()> {
    let bad = |name, value, expected| {
        Err(DspError::BadOption {
            name,
            value,
            expected,
        })
    };
    if !t0_s.is_finite() {
        return bad("t0_s", t0_s, "finite");
    }
    if !(sample_rate_hz.is_finite() && sample_rate_hz > 0.0) {
        return bad("sample_rate_hz", sample_rate_hz, "finite and > 0");
    }
    if !(opts.dx_m.is_finite() && opts.dx_m > 0.0) {
        return bad("dx_m", opts.dx_m, "finite and > 0");
    }
    if opts.half_width < 2 {
        return bad("half_width", opts.half_width as f64, "at least 2");
    }
    if !(opts.cutoff > 0.0 && opts.cutoff <= 1.0) {
        return bad("cutoff", opts.cutoff, "in (0, 1]");
    }
    Ok(())
}

/// ⌈v⌉ for finite v > 0, without a libm call.
fn ceil_pos(v: f64) -> usize {
    let t = v as usize;
    if (t as f64) < v {
        t + 1
    } else {
        t
    }
}

/// ⌊v⌋ for finite v ≥ 0, without a libm call.
pub(in crate::dsp) fn floor_pos(v: f64) -> usize {
    v as usize
}

/// v rounded half away from zero, for finite v ≥ 0.
fn round_pos(v: f64) -> usize {
    (v + 0.5) as usize
}
