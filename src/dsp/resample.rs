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
//!    ([`Bank`]; AVX2/FMA intrinsics where the processor has them), agreeing with the direct kernel within 2e-6 of the rms (unit test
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

use super::{check_finite, DspError, Result};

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

/// Kaiser window shape parameter of the interpolation kernel.
const KAISER_BETA: f64 = 8.0;
/// Lower bound of the relative kernel bandwidth, to bound the kernel width near a standstill.
const MIN_BANDWIDTH_RATIO: f64 = 1e-3;
/// Kernel table entries per unit of the scaled offset (per input sample at full bandwidth).
const KERNEL_PHASES: usize = 1024;
/// 1.5·2⁵²: adding it to |v| < 2³¹ rounds v to an integer held in the low mantissa bits.
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;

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
    let mut out = resample_many_to_distance(&[samples], t0_s, sample_rate_hz, track, opts)?;
    Ok(out.pop().expect("one signal in, one out"))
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
    // Work buffers reused across calls on this thread (fresh multi-megabyte buffers cost
    // page faults comparable to the arithmetic).
    let mut scratch = SCRATCH.with(|c| std::mem::take(&mut *c.borrow_mut()));
    let Scratch {
        times,
        decimated,
        phases,
        spare_values,
    } = &mut scratch;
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
            interpolate(&kernel, &xs, &grid, &mut values);
        }
        None => {
            let xs: Vec<&[f32]> = converted.iter().map(|c| &c[..]).collect();
            interpolate(&kernel, &xs, &grid, &mut values);
        }
    }
    SCRATCH.with(|c| *c.borrow_mut() = scratch);
    Ok(values
        .into_iter()
        .map(|values| DistanceSignal {
            x0_m: k_first * dx,
            dx_m: dx,
            values,
        })
        .collect())
}

/// The grid points as the kernel sees them: point i's fractional index into the (possibly
/// decimated) signal, (t_i − t0)·rate, and its bandwidth ratio, the local output rate
/// 1/Δt_i over the input rate fs (clamped to [`MIN_BANDWIDTH_RATIO`], 1], ratio 1 for a step
/// ≤ 0), times the decimation factor and at most 1. Δt_i is the central difference of the
/// grid times (one-sided at the ends).
struct GridPoints<'a> {
    times: &'a [f64],
    t0_s: f64,
    /// Sample rate of the signal the kernel runs on (fs / factor).
    rate: f64,
    /// Input sample rate fs.
    sample_rate_hz: f64,
    /// Decimation factor applied before the kernel (1 for none).
    factor: f64,
}

impl GridPoints<'_> {
    fn len(&self) -> usize {
        self.times.len()
    }

    #[inline(always)]
    fn dt(&self, i: usize) -> f64 {
        let t = self.times;
        if i == 0 {
            t[1] - t[0]
        } else if i + 1 == t.len() {
            t[i] - t[i - 1]
        } else {
            0.5 * (t[i + 1] - t[i - 1])
        }
    }

    /// The least [`dt`](Self::dt) (the same value as folding `f64::min` over them; four
    /// independent minima so the loop vectorises).
    fn dt_min(&self) -> f64 {
        let t = self.times;
        let n = t.len();
        let mut lanes = [f64::INFINITY; 4];
        let (ahead, behind) = (&t[2..], &t[..n - 2]);
        let mut a4 = ahead.chunks_exact(4);
        let mut b4 = behind.chunks_exact(4);
        for (a, b) in (&mut a4).zip(&mut b4) {
            for k in 0..4 {
                let d = 0.5 * (a[k] - b[k]);
                lanes[k] = if d < lanes[k] { d } else { lanes[k] };
            }
        }
        let rest = a4
            .remainder()
            .iter()
            .zip(b4.remainder())
            .map(|(a, b)| 0.5 * (a - b));
        [self.dt(0), self.dt(n - 1)]
            .into_iter()
            .chain(lanes)
            .chain(rest)
            .fold(f64::INFINITY, f64::min)
    }

    #[inline(always)]
    fn ratio_of(&self, dt: f64) -> f64 {
        if dt > 0.0 {
            (1.0 / (self.sample_rate_hz * dt)).clamp(MIN_BANDWIDTH_RATIO, 1.0)
        } else {
            1.0
        }
    }

    /// (fractional sample index, bandwidth ratio) of point i.
    #[inline(always)]
    fn at(&self, i: usize) -> (f64, f64) {
        (
            (self.times[i] - self.t0_s) * self.rate,
            (self.ratio_of(self.dt(i)) * self.factor).min(1.0),
        )
    }

    /// [`at`](Self::at) for the eight interior points i … i + 7 (1 ≤ i, i + 8 < len), the
    /// same values, in straight-line code the compiler vectorises.
    #[inline(always)]
    fn block8(&self, i: usize) -> ([f64; 8], [f64; 8]) {
        let t: &[f64; 10] = self.times[i - 1..i + 9].try_into().expect("10 grid times");
        let mut us = [0.0; 8];
        let mut rs = [0.0; 8];
        for k in 0..8 {
            us[k] = (t[k + 1] - self.t0_s) * self.rate;
            rs[k] = (self.ratio_of(0.5 * (t[k + 2] - t[k])) * self.factor).min(1.0);
        }
        (us, rs)
    }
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

/// Per-thread work buffers of [`resample_to_distance`].
#[derive(Default)]
struct Scratch {
    /// Time of every grid point (s).
    times: Vec<f64>,
    /// The decimated signals, when the signals are decimated first.
    decimated: Vec<Vec<f32>>,
    /// The input split into its `factor` polyphase components, for the decimator.
    phases: Vec<f32>,
    /// Output buffers handed back ([`recycle_values`]), for the next outputs.
    spare_values: Vec<Vec<f32>>,
}

/// Spare output buffers kept per thread at most.
const SPARE_VALUES: usize = 8;

/// Hands back the `values` of a [`DistanceSignal`] that is no longer needed, for the next
/// [`resample_to_distance`] on this thread (a fresh multi-megabyte output costs page faults).
pub fn recycle_values(v: Vec<f32>) {
    SCRATCH.with(|c| {
        let mut s = c.borrow_mut();
        if s.spare_values.len() < SPARE_VALUES && v.capacity() > 0 {
            s.spare_values.push(v);
        }
    });
}

thread_local! {
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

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

/// Grid points k_first + k steps of `dx`, clamped to [x_lo, x_hi], k = 0, 1, …
struct Run {
    k_first: f64,
    dx: f64,
    x_lo: f64,
    x_hi: f64,
}

impl Run {
    /// Chainage of point k.
    #[inline(always)]
    fn x(&self, k: usize) -> f64 {
        ((self.k_first + k as f64) * self.dx)
            .max(self.x_lo)
            .min(self.x_hi)
    }
}

/// The fast inverse of one track interval's Hermite cubic c(s) − c0 = ((p3·s + p2)·s + p1)·s
/// (end slopes m0, m1 > 0 in chainage per interval, rise dc): a guess from the inverse Hermite
/// cubic (through (0, 0) and (1, 1) in r = rel/dc with the inverse end slopes dc/m), then one
/// Newton step, without branches.
struct HermiteInverse {
    p: [f64; 3],
    b: [f64; 3],
}

impl HermiteInverse {
    #[inline(always)]
    fn new(dc: f64, m0: f64, m1: f64) -> Self {
        let (g0, g1) = (dc / m0, dc / m1);
        HermiteInverse {
            p: [m0, 3.0 * dc - 2.0 * m0 - m1, m0 + m1 - 2.0 * dc],
            b: [g0, 3.0 - 2.0 * g0 - g1, g0 + g1 - 2.0],
        }
    }

    /// The guess alone, s = H(r): the inverse Hermite cubic at r = rel/dc.
    #[inline(always)]
    fn guess(&self, r: f64) -> f64 {
        let [b1, b2, b3] = self.b;
        ((b3 * r + b2) * r + b1) * r
    }

    /// A bound on the error of the guess, in chainage: for every chainage of the interval,
    /// |c(H(r)) − c0 − rel| ≤ the bound (up to rounding), H being [`guess`](Self::guess) for
    /// the interval's cubic (rise `dc`, `inv_dc` = 1/dc). Infinite where the cubic's slope may
    /// vanish in the interval.
    ///
    /// In normalised form C(s) = (c(s) − c0)/dc = q1·s + q2·s² + q3·s³ (q = p/dc, C(1) = 1),
    /// the inverse S = C⁻¹ is interpolated by the cubic Hermite H through S and S′ at r = 0
    /// and 1, so |S(r) − H(r)| ≤ max|S⁗|·r²(1 − r)²/4! ≤ max|S⁗|/384 (the Hermite remainder).
    /// With C⁗ = 0, S⁗ = (10·C″·C′·C‴ − 15·C″³)/C′⁷ evaluated at s = S(r); bounded by
    /// (10·A·V·|C‴| + 15·A³)/V_min⁷ with A = max|C″| (C″ is linear: its larger end), V and
    /// V_min bounds of C′ on [0, 1] (a quadratic: its Bernstein coefficients). An error δs in
    /// s is one of dc·C′·δs ≤ dc·V·δs in chainage.
    #[inline(always)]
    fn error_bound(&self, dc: f64, inv_dc: f64) -> f64 {
        let [q1, q2, q3] = self.p.map(|p| p * inv_dc);
        // C′(s) = q1 + 2·q2·s + 3·q3·s² lies between the least and the largest of its
        // Bernstein coefficients q1, q1 + q2, C′(1) on [0, 1] (convex hull).
        let (b1, q1e) = (q1 + q2, q1 + 2.0 * q2 + 3.0 * q3);
        let (v_min, v_max) = (q1.min(q1e).min(b1), q1.max(q1e).max(b1));
        // (Also a NaN slope.)
        if v_min.is_nan() || v_min <= 0.0 {
            return f64::INFINITY;
        }
        let a = (2.0 * q2).abs().max((2.0 * q2 + 6.0 * q3).abs());
        let s4 = (10.0 * a * v_max * (6.0 * q3).abs() + 15.0 * a * a * a) / v_min.powi(7);
        dc * v_max * s4 / 384.0
    }

    /// (s, hit) for the chainage `rel` above c0 (r = rel/dc): hit when s lies in [0, 1] and
    /// the cubic's residual at s is within `tol` (NaN is a miss).
    #[inline(always)]
    fn solve(&self, r: f64, rel: f64, tol: f64) -> (f64, bool) {
        let [p1, p2, p3] = self.p;
        let guess = self.guess(r);
        let f = ((p3 * guess + p2) * guess + p1) * guess - rel;
        let df = (3.0 * p3 * guess + 2.0 * p2) * guess + p1;
        let fast = guess - f / df;
        let res = ((p3 * fast + p2) * fast + p1) * fast - rel;
        (fast, (0.0..=1.0).contains(&fast) && res.abs() <= tol)
    }
}

/// The interpolated position track c(t), with its inverse.
struct TrackCurve {
    t: Vec<f64>,
    c: Vec<f64>,
    /// dc/dt at the points (PCHIP); `None` for linear interpolation.
    d: Option<Vec<f64>>,
}

impl TrackCurve {
    fn new(track: &[TrackPoint], interp: TrackInterp) -> Result<Self> {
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
    fn eval(&self, t: f64) -> f64 {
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
    fn eval_in(&self, j: usize, s: f64) -> f64 {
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

    /// Times of the grid points x_i = k_first + i grid steps (clamped to `x_range`),
    /// i = 0 … n_out − 1, appended to `times` clamped to `t_range`: the values of
    /// [`invert`](Self::invert) point by point, within its tolerance. Per track interval, the
    /// fast path (the inverse-Hermite guess, proven by the bound or followed by one Newton
    /// step) runs over all the interval's grid points with the interval's constants hoisted
    /// and no early exit, so the loop vectorises; only if a point misses the tolerance is the
    /// interval redone point by point.
    fn invert_grid(
        &self,
        k_first: f64,
        dx: f64,
        n_out: usize,
        (x_lo, x_hi): (f64, f64),
        (t_lo, t_hi): (f64, f64),
        times: &mut Vec<f64>,
    ) {
        let grid = Run {
            k_first,
            dx,
            x_lo,
            x_hi,
        };
        let grid_x = |i: usize| grid.x(i);
        let last = self.t.len() - 2;
        let inv_dx = 1.0 / dx;
        let start = times.len();
        times.resize(start + n_out, 0.0);
        let out = &mut times[start..];
        let mut seg = 0;
        let mut i = 0;
        while i < n_out {
            let x = grid_x(i);
            while seg < last && self.c[seg + 1] <= x {
                seg += 1;
            }
            let j = seg;
            let c1 = self.c[j + 1];
            // The grid points of this interval: i .. end, those with x < c1 (all on the last).
            let end = if j == last {
                n_out
            } else {
                // A first guess (the loops below make it exact).
                let mut e =
                    ((c1 * inv_dx - k_first).ceil().max(i as f64 + 1.0) as usize).min(n_out);
                while e > i + 1 && grid_x(e - 1) >= c1 {
                    e -= 1;
                }
                while e < n_out && grid_x(e) < c1 {
                    e += 1;
                }
                e
            };
            let run = Run {
                k_first: k_first + i as f64,
                dx,
                x_lo,
                x_hi,
            };
            let part = &mut out[i..end];
            if !self.invert_run(j, &run, (t_lo, t_hi), part) {
                for (k, t) in (i..end).zip(part) {
                    *t = self.invert(grid_x(k), &mut seg).clamp(t_lo, t_hi);
                }
            }
            i = end;
        }
    }

    /// The fast path of [`invert`](Self::invert) for the grid points of `run`, all in
    /// interval `j`, into `out` (one per point); false if it does not apply or a point misses
    /// the tolerance (then `out` holds garbage). Compiled for AVX2 and FMA where the processor
    /// has them (4 points per instruction).
    fn invert_run(&self, j: usize, run: &Run, t_range: (f64, f64), out: &mut [f64]) -> bool {
        #[cfg(target_arch = "x86_64")]
        if super::avx2_fma() {
            // SAFETY: the processor supports the features the function is compiled for
            // (checked just above).
            return unsafe { self.invert_run_avx2(j, run, t_range, out) };
        }
        self.invert_run_portable(j, run, t_range, out)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn invert_run_avx2(&self, j: usize, run: &Run, t_range: (f64, f64), out: &mut [f64]) -> bool {
        self.invert_run_portable(j, run, t_range, out)
    }

    /// As [`invert_run`](Self::invert_run), the times clamped to `t_range`.
    #[inline(always)]
    fn invert_run_portable(
        &self,
        j: usize,
        run: &Run,
        (t_lo, t_hi): (f64, f64),
        out: &mut [f64],
    ) -> bool {
        let Some(d) = &self.d else { return false };
        let (c0, c1) = (self.c[j], self.c[j + 1]);
        let (t0, t1) = (self.t[j], self.t[j + 1]);
        let (m0, m1) = ((t1 - t0) * d[j], (t1 - t0) * d[j + 1]);
        if !(c1 > c0 && m0 > 0.0 && m1 > 0.0) {
            return false;
        }
        let dc = c1 - c0;
        let tol = 1e-13 * dc.max(c0.abs());
        let inverse = HermiteInverse::new(dc, m0, m1);
        let h = t1 - t0;
        // Where the guess is proven within the tolerance (a running train: the bound is some
        // 1e-14 of the interval's rise), it is the answer: no Newton step, no residual. The
        // margin of 2 covers rounding in the guess and the bound (a few ulps of s).
        let inv_dc = 1.0 / dc;
        if 2.0 * inverse.error_bound(dc, inv_dc) <= tol {
            for (k, t) in out.iter_mut().enumerate() {
                let rel = run.x(k).max(c0).min(c1) - c0;
                let s = inverse.guess(rel * inv_dc).clamp(0.0, 1.0);
                *t = (t0 + s * h).clamp(t_lo, t_hi);
            }
            return true;
        }
        let mut bad = 0u32;
        for (k, t) in out.iter_mut().enumerate() {
            let rel = run.x(k).max(c0).min(c1) - c0;
            let (fast, hit) = inverse.solve(rel / dc, rel, tol);
            bad += u32::from(!hit);
            *t = (t0 + fast * h).clamp(t_lo, t_hi);
        }
        bad == 0
    }

    /// Time at which the chainage reaches `x`; `seg` is the interval to start searching from
    /// and is advanced (queries must come in non-decreasing `x`).
    fn invert(&self, x: f64, seg: &mut usize) -> f64 {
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
fn pchip_slopes(t: &[f64], c: &[f64]) -> Vec<f64> {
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

/// Kaiser-windowed sinc interpolation kernel with a variable bandwidth, tabulated.
///
/// At bandwidth ratio ρ the weight of an input sample at offset d (input samples) from the
/// output position is g(ρ·d), with g(z) = sinc(π·cutoff·z)·w(|z| / half_width) over
/// |z| ≤ half_width and w the Kaiser window less its pedestal, w(r) = (I₀(β√(1−r²)) − 1)/(I₀(β) − 1): the kernel for a slow train is the full-band kernel
/// stretched by 1/ρ. g is tabulated at [`KERNEL_PHASES`] points per unit of z and interpolated
/// linearly, so each tap is one table lookup, one interpolation and two multiply-adds.
struct Kernel {
    half_width: usize,
    cutoff: f64,
    /// g(i / KERNEL_PHASES) for i = 0..=half_width·KERNEL_PHASES, then one guard entry equal to
    /// the last (so that interpolation at the very edge reads in bounds and stays flat).
    table: Vec<f64>,
}

/// Kernels built so far, by (half_width, cutoff bits), shared by every thread: building one
/// costs about half_width·KERNEL_PHASES Bessel evaluations, more than resampling a short signal.
type KernelCache = std::sync::Mutex<Vec<(usize, u64, std::sync::Arc<Kernel>)>>;
static KERNELS: KernelCache = std::sync::Mutex::new(Vec::new());

impl Kernel {
    /// The kernel for these options, built on first use and then shared.
    fn cached(half_width: usize, cutoff: f64) -> std::sync::Arc<Kernel> {
        // A poisoned lock only means another thread panicked while holding it; the cache
        // holds finished kernels only.
        let mut cache = KERNELS.lock().unwrap_or_else(|e| e.into_inner());
        let key = cutoff.to_bits();
        if let Some((_, _, k)) = cache.iter().find(|(h, c, _)| *h == half_width && *c == key) {
            return k.clone();
        }
        let k = std::sync::Arc::new(Kernel::new(half_width, cutoff));
        cache.push((half_width, key, k.clone()));
        k
    }

    fn new(half_width: usize, cutoff: f64) -> Self {
        let n = half_width * KERNEL_PHASES;
        let mut table: Vec<f64> = (0..=n)
            .map(|i| exact_kernel(i as f64 / KERNEL_PHASES as f64, half_width, cutoff))
            .collect();
        table.push(table[n]);
        Kernel {
            half_width,
            cutoff,
            table,
        }
    }

    /// g(pos / KERNEL_PHASES) for pos ≥ 0, by linear interpolation in the table (0 beyond the
    /// window). The table index is ⌊pos⌋ by the round-to-integer bit trick (pos − ½ rounded to
    /// nearest; at an exact integer it may give ⌊pos⌋ − 1 with fraction 1, the same value),
    /// cheaper than a saturating float-to-integer conversion.
    #[inline(always)]
    fn at_phase(&self, pos: f64) -> f64 {
        let table = &self.table[..];
        let edge = table.len() - 2;
        let t = (pos - 0.5) + ROUND_MAGIC;
        let i = ((t.to_bits() as u32) as usize).min(edge);
        let f = pos - (t - ROUND_MAGIC);
        let a = table[i];
        a + f * (table[i + 1] - a)
    }

    /// Value at fractional sample index `u` ≥ 0 with the pass band scaled by `ratio` ∈ (0, 1].
    fn eval<T: Copy + Into<f64>>(&self, x: &[T], u: f64, ratio: f64) -> f64 {
        let support = self.half_width as f64 / ratio;
        let last = x.len() - 1;
        // Taps j with |j − u| ≤ support, within the signal (ceil/floor without libm calls:
        // u ≥ 0, so only the lower end can be negative).
        let lo = u - support;
        let j_lo = if lo <= 0.0 { 0 } else { ceil_pos(lo) };
        let j_hi = floor_pos(u + support).min(last);
        if j_lo > j_hi {
            return x[round_pos(u).min(last)].into();
        }
        let step = ratio * KERNEL_PHASES as f64;
        let d0 = (u - j_lo as f64) * step;
        let weight = |pos: f64| self.at_phase(pos);
        let taps = &x[j_lo..=j_hi];
        // Two interleaved accumulators per sum, to shorten the dependency chain.
        let (mut num0, mut den0, mut num1, mut den1) = (0.0, 0.0, 0.0, 0.0);
        let mut pairs = taps.chunks_exact(2);
        let mut d = d0;
        for pair in &mut pairs {
            let w0 = weight(d.abs());
            let w1 = weight((d - step).abs());
            d -= 2.0 * step;
            num0 += w0 * pair[0].into();
            den0 += w0;
            num1 += w1 * pair[1].into();
            den1 += w1;
        }
        if let [xl] = pairs.remainder() {
            let w = weight(d.abs());
            num0 += w * (*xl).into();
            den0 += w;
        }
        let (num, den) = (num0 + num1, den0 + den1);
        if den.abs() > 1e-12 {
            num / den
        } else {
            x[round_pos(u).min(last)].into()
        }
    }
}

/// Bandwidth ratios per octave for which polyphase banks are built: a grid point's ratio is
/// rounded down to the grid (the pass band narrows by at most 0.27 %, never widens).
const BANK_RATIOS_PER_OCTAVE: f64 = 256.0;
/// Phases per input sample of a bank (rows, plus one for the next sample's phase 0).
const BANK_PHASES: usize = 1024;
/// Longest bank row; wider kernels (trains nearly at a standstill) use [`Kernel::eval`].
const BANK_MAX_TAPS: usize = 64;
/// Banks kept per thread (about 100 kB each at the replay's settings).
const BANK_CACHE: usize = 48;

/// The kernel at one fixed bandwidth ratio as a polyphase filter bank: row p holds the weights,
/// normalised to unit sum and rounded to single precision, of the taps around an output at
/// fractional position p / [`BANK_PHASES`] past an input sample. An output between two phases
/// is the linear interpolation of the two rows' dot products with the same samples, so it
/// costs two contiguous, vectorisable dot products instead of a table lookup per tap.
struct Bank {
    /// Taps before ⌊u⌋ in a row.
    left: usize,
    /// Taps per row, a multiple of 8 (zero-padded).
    len: usize,
    /// (BANK_PHASES + 1) rows of `len` weights.
    rows: Vec<f32>,
}

/// (half_width, cutoff bits, ratio grid index, the bank or `None` if the kernel is too wide).
type BankEntry = (usize, u64, i64, Option<std::rc::Rc<Bank>>);

thread_local! {
    /// Banks built so far on this thread, by (half_width, cutoff bits, ratio grid index), oldest
    /// first; `None` where the kernel is too wide for a bank.
    static BANKS: std::cell::RefCell<Vec<BankEntry>> =
        const { std::cell::RefCell::new(Vec::new()) };
}

impl Bank {
    /// The bank of `kernel` at ratio 2^(q / BANK_RATIOS_PER_OCTAVE), built on first use.
    fn cached(kernel: &Kernel, q: i64) -> Option<std::rc::Rc<Bank>> {
        BANKS.with(|cache| {
            let mut cache = cache.borrow_mut();
            let key = kernel.cutoff.to_bits();
            let hw = kernel.half_width;
            if let Some((_, _, _, b)) = cache
                .iter()
                .find(|(h, c, k, _)| *h == hw && *c == key && *k == q)
            {
                return b.clone();
            }
            let b =
                Bank::new(kernel, (q as f64 / BANK_RATIOS_PER_OCTAVE).exp2()).map(std::rc::Rc::new);
            if cache.len() >= BANK_CACHE {
                cache.remove(0);
            }
            cache.push((hw, key, q, b.clone()));
            b
        })
    }

    fn new(kernel: &Kernel, ratio: f64) -> Option<Bank> {
        let support = kernel.half_width as f64 / ratio;
        let left = support.floor() as usize;
        let len = (2 * left + 2).next_multiple_of(8);
        if len > BANK_MAX_TAPS {
            return None;
        }
        let mut rows = vec![0.0f32; (BANK_PHASES + 1) * len];
        let mut w = vec![0.0f64; len];
        for (p, row) in rows.chunks_exact_mut(len).enumerate() {
            let phase = p as f64 / BANK_PHASES as f64;
            for (k, wk) in w.iter_mut().enumerate() {
                let d = (k as f64 - left as f64 - phase).abs();
                *wk = if d <= support {
                    kernel.at_phase(d * ratio * KERNEL_PHASES as f64)
                } else {
                    0.0
                };
            }
            let sum: f64 = w.iter().sum();
            for (r, &wk) in row.iter_mut().zip(&w) {
                *r = (wk / sum) as f32;
            }
        }
        Some(Bank { left, len, rows })
    }

    /// The output at fractional sample index `u` ≥ 0, or `None` where the row would overhang
    /// an end of `x` (the caller then uses the truncated, renormalised kernel).
    ///
    /// # Safety
    /// As [`LerpDot::lerp_dot`] for `D`.
    #[inline(always)]
    unsafe fn eval<D: LerpDot>(&self, x: &[f32], u: f64) -> Option<f32> {
        let (r0, r1, taps, f) = self.lerp_args(x, u)?;
        // SAFETY: the caller's guarantee is the one `lerp_dot` needs.
        Some(unsafe { D::lerp_dot(r0, r1, taps, f) })
    }

    /// The two rows, the samples and the fraction of the output at `u`; `None` where the row
    /// would overhang an end of `x`.
    #[inline(always)]
    fn lerp_args<'a>(&'a self, x: &'a [f32], u: f64) -> Option<Lerp<'a>> {
        let j0 = floor_pos(u);
        let start = j0.checked_sub(self.left)?;
        let taps = x.get(start..start + self.len)?;
        let phase = (u - j0 as f64) * BANK_PHASES as f64;
        let p = floor_pos(phase).min(BANK_PHASES - 1);
        let f = (phase - p as f64) as f32;
        let r0 = &self.rows[p * self.len..(p + 1) * self.len];
        let r1 = &self.rows[(p + 1) * self.len..(p + 2) * self.len];
        Some((r0, r1, taps, f))
    }

    /// [`eval`](Self::eval) at eight positions at once (the same values, bit for bit); `None`
    /// if any of them is not interior. The interpolation runs its two steps (`args8` once for
    /// all signals, then `lerp_dot8` per signal); this is their composition, as tested.
    ///
    /// # Safety
    /// As [`LerpDot::lerp_dot`] for `D`.
    #[cfg(test)]
    #[inline(always)]
    unsafe fn eval8<D: LerpDot>(&self, x: &[f32], us: &[f64; 8]) -> Option<[f32; 8]> {
        // SAFETY: the caller's guarantee is the one `args8` needs.
        let args = unsafe { D::args8(self, x.len(), us) }?;
        // SAFETY: the caller's guarantee is the one `lerp_dot8` needs; `args` was checked
        // against this bank and `x` by `args8`.
        Some(unsafe { D::lerp_dot8(self, x, &args) })
    }

    /// [`lerp_args`](Self::lerp_args) of eight positions as offsets: the same rows, samples
    /// and fractions, `None` if any row would overhang an end of a signal of `x_len` samples.
    #[inline(always)]
    fn args8_portable(&self, x_len: usize, us: &[f64; 8]) -> Option<Args8> {
        let mut a = Args8 {
            rows: [0; 8],
            starts: [0; 8],
            f: [0.0; 8],
        };
        for (k, &u) in us.iter().enumerate() {
            let j0 = floor_pos(u);
            let start = j0.checked_sub(self.left)?;
            if start.checked_add(self.len)? > x_len {
                return None;
            }
            let phase = (u - j0 as f64) * BANK_PHASES as f64;
            let p = floor_pos(phase).min(BANK_PHASES - 1);
            a.rows[k] = p * self.len;
            a.starts[k] = start;
            a.f[k] = (phase - p as f64) as f32;
        }
        Some(a)
    }
}

/// Eight outputs' first row offsets in [`Bank::rows`] (the second row follows it), first
/// sample indices and fractions; every row and sample range checked to lie inside.
struct Args8 {
    rows: [usize; 8],
    starts: [usize; 8],
    f: [f32; 8],
}

/// The arguments of one [`LerpDot::lerp_dot`]: rows a and b, the samples, the fraction.
type Lerp<'a> = (&'a [f32], &'a [f32], &'a [f32], f32);

/// The bank's inner product (see [`lerp_dot`]), portable or with AVX2/FMA intrinsics.
trait LerpDot {
    /// # Safety
    /// The processor has the features the implementation needs ([`Avx2Dot`]: AVX2 and FMA).
    unsafe fn lerp_dot(a: &[f32], b: &[f32], x: &[f32], f: f32) -> f32;

    /// [`Bank::args8_portable`].
    ///
    /// # Safety
    /// As [`lerp_dot`](Self::lerp_dot).
    #[inline(always)]
    unsafe fn args8(bank: &Bank, x_len: usize, us: &[f64; 8]) -> Option<Args8> {
        bank.args8_portable(x_len, us)
    }

    /// Eight [`lerp_dot`](Self::lerp_dot)s of `bank` over `x`, each rounded exactly as one
    /// alone.
    ///
    /// # Safety
    /// As [`lerp_dot`](Self::lerp_dot), and `args` from [`args8`](Self::args8) of this bank
    /// and a signal of `x.len()` samples.
    #[inline(always)]
    unsafe fn lerp_dot8(bank: &Bank, x: &[f32], args: &Args8) -> [f32; 8] {
        let n = bank.len;
        // SAFETY: the caller's guarantee is the one `lerp_dot` needs.
        std::array::from_fn(|k| unsafe {
            let (r, s) = (args.rows[k], args.starts[k]);
            Self::lerp_dot(
                &bank.rows[r..r + n],
                &bank.rows[r + n..r + 2 * n],
                &x[s..s + n],
                args.f[k],
            )
        })
    }
}

struct PortableDot;

impl LerpDot for PortableDot {
    #[inline(always)]
    unsafe fn lerp_dot(a: &[f32], b: &[f32], x: &[f32], f: f32) -> f32 {
        lerp_dot(a, b, x, f)
    }
}

/// Needs AVX2 and FMA; inlined into [`interpolate_avx2`] (compiled for them).
#[cfg(target_arch = "x86_64")]
struct Avx2Dot;

#[cfg(target_arch = "x86_64")]
impl LerpDot for Avx2Dot {
    #[inline(always)]
    unsafe fn lerp_dot(a: &[f32], b: &[f32], x: &[f32], f: f32) -> f32 {
        use std::arch::x86_64::*;
        let n = a.len();
        assert!(n % 8 == 0 && b.len() == n && x.len() == n);
        // SAFETY: the caller guarantees AVX2 and FMA (the trait's contract); every load reads
        // 8 floats at i < n with n a multiple of 8 and all three slices of length n (asserted
        // above).
        unsafe {
            let (mut sa, mut sb) = (_mm256_setzero_ps(), _mm256_setzero_ps());
            let mut i = 0;
            while i < n {
                let xv = _mm256_loadu_ps(x.as_ptr().add(i));
                sa = _mm256_fmadd_ps(_mm256_loadu_ps(a.as_ptr().add(i)), xv, sa);
                sb = _mm256_fmadd_ps(_mm256_loadu_ps(b.as_ptr().add(i)), xv, sb);
                i += 8;
            }
            let v = _mm256_fmadd_ps(_mm256_set1_ps(f), _mm256_sub_ps(sb, sa), sa);
            let q = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps::<1>(v));
            let d = _mm_add_ps(q, _mm_movehl_ps(q, q));
            _mm_cvtss_f32(_mm_add_ss(d, _mm_shuffle_ps::<1>(d, d)))
        }
    }

    /// [`Bank::args8_portable`] four positions per instruction: the same truncations,
    /// differences and products (no fused operations), so the same values; positions outside
    /// [0, 2³¹) go the portable way.
    #[inline(always)]
    unsafe fn args8(bank: &Bank, x_len: usize, us: &[f64; 8]) -> Option<Args8> {
        use std::arch::x86_64::*;
        // SAFETY: the caller guarantees AVX2 and FMA; the loads and stores are of 4 f64, 4
        // i32 and 4 f32 within arrays of 8.
        unsafe {
            let lo = _mm256_loadu_pd(us.as_ptr());
            let hi = _mm256_loadu_pd(us.as_ptr().add(4));
            let limit = _mm256_set1_pd(2147483647.0);
            let zero = _mm256_setzero_pd();
            // All in [0, 2³¹ − 1] (false for NaN): truncation to i32 is then `as usize`.
            let inside = _mm256_and_pd(
                _mm256_and_pd(
                    _mm256_cmp_pd::<_CMP_GE_OQ>(lo, zero),
                    _mm256_cmp_pd::<_CMP_LE_OQ>(lo, limit),
                ),
                _mm256_and_pd(
                    _mm256_cmp_pd::<_CMP_GE_OQ>(hi, zero),
                    _mm256_cmp_pd::<_CMP_LE_OQ>(hi, limit),
                ),
            );
            if _mm256_movemask_pd(inside) != 0xF {
                return bank.args8_portable(x_len, us);
            }
            let phases = _mm256_set1_pd(BANK_PHASES as f64);
            let last = _mm_set1_epi32((BANK_PHASES - 1) as i32);
            let mut j0 = [0i32; 8];
            let mut p = [0i32; 8];
            let mut f = [0.0f32; 8];
            for (h, u) in [lo, hi].into_iter().enumerate() {
                let j = _mm256_cvttpd_epi32(u);
                let phase = _mm256_mul_pd(_mm256_sub_pd(u, _mm256_cvtepi32_pd(j)), phases);
                let pk = _mm_min_epi32(_mm256_cvttpd_epi32(phase), last);
                let fk = _mm256_cvtpd_ps(_mm256_sub_pd(phase, _mm256_cvtepi32_pd(pk)));
                _mm_storeu_si128(j0.as_mut_ptr().add(4 * h).cast(), j);
                _mm_storeu_si128(p.as_mut_ptr().add(4 * h).cast(), pk);
                _mm_storeu_ps(f.as_mut_ptr().add(4 * h), fk);
            }
            let mut a = Args8 {
                rows: [0; 8],
                starts: [0; 8],
                f,
            };
            for k in 0..8 {
                // Non-negative (checked above).
                let start = (j0[k] as usize).checked_sub(bank.left)?;
                if start + bank.len > x_len {
                    return None;
                }
                a.starts[k] = start;
                a.rows[k] = p[k] as usize * bank.len;
            }
            Some(a)
        }
    }

    /// The eight lane vectors as in `lerp_dot`, then one transposed reduction that adds, for
    /// every output, the same pairs in the same order as `lerp_dot`'s horizontal sum
    /// ((l₀+l₄ + l₂+l₆) + (l₁+l₅ + l₃+l₇)), so each value is bit-identical to `lerp_dot`'s;
    /// the eight independent chains and the shared reduction are what make it faster.
    #[inline(always)]
    unsafe fn lerp_dot8(bank: &Bank, x: &[f32], args: &Args8) -> [f32; 8] {
        use std::arch::x86_64::*;
        let n = bank.len;
        debug_assert!(n % 8 == 0);
        // SAFETY: as in `lerp_dot` (features guaranteed by the caller); every row offset r
        // and start s come from `args8` of this bank and this signal, so r + 2n ≤ rows.len()
        // (r ≤ (BANK_PHASES − 1)·n) and s + n ≤ x.len(); every load reads 8 floats at i < n,
        // n a multiple of 8.
        unsafe {
            let mut v = [_mm256_setzero_ps(); 8];
            for (k, vk) in v.iter_mut().enumerate() {
                let a = bank.rows.as_ptr().add(args.rows[k]);
                let b = a.add(n);
                let xs = x.as_ptr().add(args.starts[k]);
                let (mut sa, mut sb) = (_mm256_setzero_ps(), _mm256_setzero_ps());
                let mut i = 0;
                while i < n {
                    let xv = _mm256_loadu_ps(xs.add(i));
                    sa = _mm256_fmadd_ps(_mm256_loadu_ps(a.add(i)), xv, sa);
                    sb = _mm256_fmadd_ps(_mm256_loadu_ps(b.add(i)), xv, sb);
                    i += 8;
                }
                *vk = _mm256_fmadd_ps(_mm256_set1_ps(args.f[k]), _mm256_sub_ps(sb, sa), sa);
            }
            // q_k = low half + high half of v_k, outputs k and k + 4 side by side.
            let half = |lo: __m256, hi: __m256| {
                _mm256_add_ps(
                    _mm256_permute2f128_ps::<0x20>(lo, hi),
                    _mm256_permute2f128_ps::<0x31>(lo, hi),
                )
            };
            let (q04, q15, q26, q37) = (
                half(v[0], v[4]),
                half(v[1], v[5]),
                half(v[2], v[6]),
                half(v[3], v[7]),
            );
            // Per 128-bit lane: [q₀+q₂ of k, of k+1, q₁+q₃ of k, of k+1].
            let xy = _mm256_add_ps(_mm256_unpacklo_ps(q04, q15), _mm256_unpackhi_ps(q04, q15));
            let zw = _mm256_add_ps(_mm256_unpacklo_ps(q26, q37), _mm256_unpackhi_ps(q26, q37));
            let s = _mm256_add_ps(
                _mm256_shuffle_ps::<0x44>(xy, zw),
                _mm256_shuffle_ps::<0xEE>(xy, zw),
            );
            let mut out = [0.0f32; 8];
            _mm256_storeu_ps(out.as_mut_ptr(), s);
            out
        }
    }
}

/// Σ a[i]·x[i] + f·(Σ b[i]·x[i] − Σ a[i]·x[i]) in single precision over slices whose length
/// is a multiple of 8: eight partial sums of each product, interpolated lane by lane before
/// the one horizontal sum (vectorisable; the same value up to rounding).
#[inline(always)]
fn lerp_dot(a: &[f32], b: &[f32], x: &[f32], f: f32) -> f32 {
    let (mut sa, mut sb) = ([0.0f32; 8], [0.0f32; 8]);
    for ((ca, cb), cx) in a
        .chunks_exact(8)
        .zip(b.chunks_exact(8))
        .zip(x.chunks_exact(8))
    {
        for j in 0..8 {
            sa[j] += ca[j] * cx[j];
            sb[j] += cb[j] * cx[j];
        }
    }
    let mut lane = [0.0f32; 8];
    for j in 0..8 {
        lane[j] = sa[j] + f * (sb[j] - sa[j]);
    }
    let (lo, hi) = lane.split_at(4);
    let quad = [lo[0] + hi[0], lo[1] + hi[1], lo[2] + hi[2], lo[3] + hi[3]];
    (quad[0] + quad[2]) + (quad[1] + quad[3])
}

/// Evaluates the kernel at every (fractional sample index, bandwidth ratio) of `points` over
/// each signal of `xs` (all of one length) into its `outs` entry: through the bank of the ratio
/// rounded down to the bank grid in the interior, through [`Kernel::eval`] at the exact ratio
/// near the ends and where the kernel is too wide. Positions, ratios, bank choice and bank
/// rows are found once per point for all the signals; each signal's values are those it gets
/// alone.
///
/// On x86-64 processors with AVX2 and FMA (detected at run time) the same code is compiled for
/// those instructions: the bank's dot products then take 8 taps per instruction.
fn interpolate(kernel: &Kernel, xs: &[&[f32]], points: &GridPoints<'_>, outs: &mut [Vec<f32>]) {
    assert!(
        outs.len() == xs.len() && xs.iter().all(|x| x.len() == xs[0].len()),
        "one output per signal, signals of one length"
    );
    #[cfg(target_arch = "x86_64")]
    if super::avx2_fma() {
        // SAFETY: the processor supports the features the function is compiled for (checked
        // just above).
        unsafe { interpolate_avx2(kernel, xs, points, outs) };
        return;
    }
    interpolate_portable(kernel, xs, points, outs);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn interpolate_avx2(
    kernel: &Kernel,
    xs: &[&[f32]],
    points: &GridPoints<'_>,
    outs: &mut [Vec<f32>],
) {
    // SAFETY: this function runs only where the processor has AVX2 and FMA (it is compiled
    // for them and called after the check in `interpolate`).
    unsafe { interpolate_with::<Avx2Dot>(kernel, xs, points, outs) };
}

fn interpolate_portable(
    kernel: &Kernel,
    xs: &[&[f32]],
    points: &GridPoints<'_>,
    outs: &mut [Vec<f32>],
) {
    // SAFETY: `PortableDot` needs no processor feature.
    unsafe { interpolate_with::<PortableDot>(kernel, xs, points, outs) };
}

/// # Safety
/// As [`LerpDot::lerp_dot`] for `D`; every signal of `xs` has the length of the first.
#[inline(always)]
unsafe fn interpolate_with<D: LerpDot>(
    kernel: &Kernel,
    xs: &[&[f32]],
    points: &GridPoints<'_>,
    outs: &mut [Vec<f32>],
) {
    let Some(x_len) = xs.first().map(|x| x.len()) else {
        return;
    };
    let mut cur = BankCursor {
        lo: f64::INFINITY,
        hi: f64::NEG_INFINITY,
        bank: None,
    };
    let n = points.len();
    let mut i = 0;
    while i < n {
        if i == 0 || i + 8 >= n {
            let (u, r) = points.at(i);
            // SAFETY: the caller's guarantee is the one `one` needs.
            unsafe { cur.one::<D>(kernel, xs, u, r, outs) };
            i += 1;
            continue;
        }
        let (us, rs) = points.block8(i);
        i += 8;
        // Eight interior points of the current bank at once (the usual case), else one by one.
        if rs.iter().all(|&r| r >= cur.lo && r < cur.hi) {
            if let Some(bank) = cur.bank.as_ref() {
                // SAFETY: the caller's guarantee is the one `args8` needs.
                if let Some(args) = unsafe { D::args8(bank, x_len, &us) } {
                    for (x, out) in xs.iter().zip(outs.iter_mut()) {
                        // SAFETY: the caller's guarantee is the one `lerp_dot8` needs; `args`
                        // is from `args8` of this bank and a signal of `x_len` samples, the
                        // length of every signal of `xs`.
                        out.extend_from_slice(&unsafe { D::lerp_dot8(bank, x, &args) });
                    }
                    continue;
                }
            }
        }
        for (&u, &r) in us.iter().zip(&rs) {
            // SAFETY: as above.
            unsafe { cur.one::<D>(kernel, xs, u, r, outs) };
        }
    }
}

/// The bank in use and its cell [lo, hi) of the ratio grid, so the logarithm is taken only
/// when the ratio leaves the cell.
struct BankCursor {
    lo: f64,
    hi: f64,
    bank: Option<std::rc::Rc<Bank>>,
}

impl BankCursor {
    /// One output per signal: through the bank of `ratio`'s cell in the interior, else
    /// through [`Kernel::eval`] at the exact ratio.
    ///
    /// # Safety
    /// As [`LerpDot::lerp_dot`] for `D`.
    #[inline(always)]
    unsafe fn one<D: LerpDot>(
        &mut self,
        kernel: &Kernel,
        xs: &[&[f32]],
        u: f64,
        ratio: f64,
        outs: &mut [Vec<f32>],
    ) {
        if !(ratio >= self.lo && ratio < self.hi) {
            let q = (ratio.log2() * BANK_RATIOS_PER_OCTAVE).floor() as i64;
            self.lo = (q as f64 / BANK_RATIOS_PER_OCTAVE).exp2();
            self.hi = ((q + 1) as f64 / BANK_RATIOS_PER_OCTAVE).exp2();
            self.bank = Bank::cached(kernel, q);
        }
        for (x, out) in xs.iter().zip(outs.iter_mut()) {
            // SAFETY: the caller's guarantee is the one `eval` needs.
            let v = self
                .bank
                .as_ref()
                .and_then(|b| unsafe { b.eval::<D>(x, u) });
            out.push(v.unwrap_or_else(|| kernel.eval(x, u, ratio) as f32));
        }
    }
}

/// Stopband attenuation (dB) of a Kaiser window of shape [`KAISER_BETA`] (Kaiser's formula
/// β = 0.1102·(A − 8.7), inverted).
const KAISER_ATTENUATION_DB: f64 = KAISER_BETA / 0.1102 + 8.7;
/// Kaiser's length rule: a windowed sinc of N taps has a transition band (in units of the
/// Nyquist frequency) of (A − 8)/(2.285·π·(N − 1)); this is the numerator over π.
const KAISER_TRANSITION: f64 = (KAISER_ATTENUATION_DB - 8.0) / (2.285 * std::f64::consts::PI);
/// Narrowest transition band (in units of the decimated Nyquist frequency) the decimation
/// filter is given; a narrower one would cost more taps than the decimation saves.
const MIN_DECIMATION_TRANSITION: f64 = 0.4;
/// Largest decimation factor tried.
const MAX_DECIMATION: usize = 64;

/// Integer decimation of the time signal before the variable-bandwidth kernel, for grid points
/// that are all slower than the input rate: a Kaiser-windowed sinc low-pass FIR (β =
/// [`KAISER_BETA`], unit DC gain) evaluated at every `factor`-th input sample only.
///
/// With r = `factor`·ρ_max ≤ 1 the kernel's largest relative bandwidth on the decimated signal,
/// the kernel passes up to `cutoff`·r and rejects above (`cutoff` + ½·Δ)·r of the decimated
/// Nyquist frequency N₁, Δ its Kaiser transition width. The FIR passes (ripple ≈ 10^(−A/20),
/// A ≈ 81 dB: < 1e-4 of the amplitude) up to `cutoff`·r·N₁ and rejects (≥ 80 dB) from
/// 2·N₁ − (`cutoff` + ½·Δ)·r·N₁, the lowest frequency whose alias lands inside the kernel's
/// pass or transition band; what aliases in between lands in the kernel's stopband.
struct Decimator {
    factor: usize,
    /// Symmetric taps, odd length, centred on the output sample (single precision, see
    /// [`dot`]).
    taps: Vec<f32>,
}

impl Decimator {
    /// The largest factor ≥ 2 whose filter keeps a transition band of at least
    /// [`MIN_DECIMATION_TRANSITION`]; `None` when no factor ≥ 2 qualifies.
    fn plan(ratio_max: f64, half_width: usize, cutoff: f64) -> Option<Decimator> {
        if !(ratio_max > 0.0 && ratio_max <= 0.5) {
            return None;
        }
        let kernel_half_transition = 0.5 * KAISER_TRANSITION / (2 * half_width - 1) as f64;
        let mut best = None;
        for factor in 2..=MAX_DECIMATION {
            let r = ratio_max * factor as f64;
            if r > 1.0 {
                break;
            }
            let pass = cutoff * r;
            let kernel_stop = ((cutoff + kernel_half_transition) * r).min(1.0);
            let stop = 2.0 - kernel_stop;
            let transition = stop - pass;
            if transition >= MIN_DECIMATION_TRANSITION {
                best = Some((factor, pass, stop, transition));
            }
        }
        let (factor, pass, stop, transition) = best?;
        // In units of the input Nyquist frequency.
        let m = factor as f64;
        let fc = 0.5 * (pass + stop) / m;
        let half = (KAISER_TRANSITION * m / transition / 2.0).ceil() as usize;
        let denom = bessel_i0(KAISER_BETA);
        let mut taps: Vec<f64> = (0..=2 * half)
            .map(|k| {
                let z = k as f64 - half as f64;
                let r = z / half as f64;
                let arg = std::f64::consts::PI * fc * z;
                let sinc = if z == 0.0 { 1.0 } else { arg.sin() / arg };
                sinc * bessel_i0(KAISER_BETA * (1.0 - r * r).max(0.0).sqrt()) / denom
            })
            .collect();
        let sum: f64 = taps.iter().sum();
        taps.iter_mut().for_each(|t| *t /= sum);
        let taps: Vec<f32> = taps.into_iter().map(|t| t as f32).collect();
        Some(Decimator { factor, taps })
    }

    /// y[m] = Σ_k taps[k]·x[m·factor + k − half], m = 0 … ⌊(len − 1)/factor⌋, into `y`
    /// (cleared first); where the taps overhang an end of `x` they are truncated and
    /// renormalised to unit sum. `phases` is scratch space.
    ///
    /// Interior outputs are computed [`DECIMATION_BLOCK`] at a time from the polyphase
    /// components of `x` (x[i·factor + p] for each p, contiguous): tap by tap, the block's
    /// outputs take the tap times a contiguous run of one component, so the sums run across
    /// outputs in vector registers (no horizontal sums, no strided loads). On x86-64
    /// processors with AVX2 and FMA (detected at run time) the loop is compiled for them, as
    /// [`interpolate`] is.
    fn apply(&self, x: &[f32], y: &mut Vec<f32>, phases: &mut Vec<f32>) {
        #[cfg(target_arch = "x86_64")]
        if super::avx2_fma() {
            // SAFETY: the processor supports the features the function is compiled for
            // (checked just above).
            unsafe { self.apply_avx2(x, y, phases) };
            return;
        }
        self.apply_portable(x, y, phases);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn apply_avx2(&self, x: &[f32], y: &mut Vec<f32>, phases: &mut Vec<f32>) {
        self.apply_portable(x, y, phases);
    }

    #[inline(always)]
    fn apply_portable(&self, x: &[f32], y: &mut Vec<f32>, phases: &mut Vec<f32>) {
        let n = x.len();
        let f = self.factor;
        let taps = &self.taps[..];
        let half = taps.len() / 2;
        let n_dec = (n - 1) / f + 1;
        empty_with_capacity(y, n_dec);
        y.resize(n_dec, 0.0);
        // Tap k reads x[m·f + k − half] = component p (x[i·f + p]) at index m + q, with
        // k − half = q·f + p, q in [q_lo, q_hi].
        let q_lo = -(half.div_ceil(f) as isize);
        let q_hi = (half / f) as isize;
        let reach = (q_hi - q_lo) as usize;
        // Interior: every tap inside x, i.e. m·f ≥ half and m·f + half ≤ n − 1.
        let m_lo = half.div_ceil(f);
        let m_end = if n > half { (n - 1 - half) / f + 1 } else { 0 };
        // The interior in blocks of outputs; per block the components it reads, one after the
        // other (component p at p·len), in a small buffer that stays in cache (a polyphase copy
        // of the whole input cost a multi-megabyte buffer, written to memory and read back).
        let len = DECIMATION_SPAN + reach;
        empty_with_capacity(phases, f * len);
        phases.resize(f * len, 0.0);
        let offsets: Vec<(usize, usize)> = (0..taps.len())
            .map(|k| {
                let d = k as isize - half as isize;
                let (q, p) = (d.div_euclid(f as isize), d.rem_euclid(f as isize) as usize);
                (p * len, (q - q_lo) as usize)
            })
            .collect();
        let mut m = m_lo;
        while m + DECIMATION_BLOCK <= m_end {
            let span = (m_end - m).min(DECIMATION_SPAN) / DECIMATION_BLOCK * DECIMATION_BLOCK;
            // Local index j of component p is x[(m + q_lo + j)·f + p]; entries outside x are
            // never read (they belong to no tap of an interior output).
            let first = (m as isize + q_lo) * f as isize;
            let count = span + reach;
            if f == 2 && first >= 0 && first as usize + 2 * count <= n {
                // The usual factor: one pass over sample pairs.
                let pairs = &x[first as usize..first as usize + 2 * count];
                let (even, odd) = phases.split_at_mut(len);
                for ((e, o), pair) in even
                    .iter_mut()
                    .zip(odd.iter_mut())
                    .zip(pairs.chunks_exact(2))
                {
                    *e = pair[0];
                    *o = pair[1];
                }
            } else {
                for (p, component) in phases.chunks_exact_mut(len).enumerate() {
                    for (j, c) in component[..count].iter_mut().enumerate() {
                        let i = first + (j * f + p) as isize;
                        *c = if i >= 0 && (i as usize) < n {
                            x[i as usize]
                        } else {
                            0.0
                        };
                    }
                }
            }
            for b in (0..span).step_by(DECIMATION_BLOCK) {
                let mut acc = [0.0f32; DECIMATION_BLOCK];
                for (&t, &(base, q)) in taps.iter().zip(&offsets) {
                    let start = base + b + q;
                    let xs = &phases[start..start + DECIMATION_BLOCK];
                    for (a, &v) in acc.iter_mut().zip(xs) {
                        *a += t * v;
                    }
                }
                y[m + b..m + b + DECIMATION_BLOCK].copy_from_slice(&acc);
            }
            m += span;
        }
        // The rest one by one: the interior tail directly, the ends truncated (a signal
        // shorter than the filter has no interior: every output is a head output).
        let (head, tail) = (0..m_lo.min(m).min(n_dec), m.max(m_lo)..n_dec);
        for mm in head.chain(tail) {
            let out = &mut y[mm];
            let c = mm * f;
            let lo = c.saturating_sub(half);
            let hi = (c + half).min(n - 1);
            let tw = &taps[lo + half - c..=hi + half - c];
            if tw.len() == taps.len() {
                *out = dot(tw, &x[lo..=hi]);
            } else {
                let w: f32 = tw.iter().sum();
                *out = dot(tw, &x[lo..=hi]) / w;
            }
        }
    }
}

/// Decimated outputs computed together (four AVX registers of eight).
const DECIMATION_BLOCK: usize = 32;
/// Decimated outputs per block of the polyphase buffer (a multiple of [`DECIMATION_BLOCK`]).
const DECIMATION_SPAN: usize = 2048;

/// Σ a[i]·b[i] over equal-length slices in single precision, with eight independent partial
/// sums (vectorisable: eight lanes per instruction inside [`interpolate`] where it is
/// compiled for AVX2, four per SSE instruction elsewhere): the samples are f32 in the bags, and the
/// rounding of a 45-tap sum (≈ 1e-7 of the signal level) stays far below both the samples'
/// own quantisation in the pass band and the FIR's ripple.
#[inline(always)]
fn dot(a: &[f32], b: &[f32]) -> f32 {
    let mut s = [0.0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for j in 0..8 {
            s[j] += x[j] * y[j];
        }
    }
    let mut tail = 0.0;
    for (x, y) in ra.iter().zip(rb) {
        tail += x * y;
    }
    s.iter().sum::<f32>() + tail
}

/// The kernel g(z) at scaled offset `z`, computed directly: sinc(π·cutoff·z) times the pedestal-free Kaiser
/// window w(|z| / half_width), zero beyond the window.
fn exact_kernel(z: f64, half_width: usize, cutoff: f64) -> f64 {
    let r = z.abs() / half_width as f64;
    if r > 1.0 {
        return 0.0;
    }
    let arg = std::f64::consts::PI * cutoff * z;
    let sinc = if arg.abs() < 1e-12 {
        1.0
    } else {
        arg.sin() / arg
    };
    let window = (bessel_i0(KAISER_BETA * (1.0 - r * r).max(0.0).sqrt()) - 1.0)
        / (bessel_i0(KAISER_BETA) - 1.0);
    sinc * window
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
fn floor_pos(v: f64) -> usize {
    v as usize
}

/// v rounded half away from zero, for finite v ≥ 0.
fn round_pos(v: f64) -> usize {
    (v + 0.5) as usize
}

/// Modified Bessel function of the first kind, order 0 (power series; fine for |x| ≤ 20).
fn bessel_i0(x: f64) -> f64 {
    let q = 0.25 * x * x;
    let (mut term, mut sum) = (1.0, 1.0);
    for k in 1..60 {
        term *= q / (k * k) as f64;
        sum += term;
        if term < 1e-17 * sum {
            break;
        }
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;

    fn constant_speed_track(v: f64, t_end: f64, dt: f64) -> Vec<TrackPoint> {
        let n = (t_end / dt).round() as usize;
        (0..=n)
            .map(|i| {
                let t = i as f64 * dt;
                TrackPoint {
                    time_s: t,
                    chainage_m: 100.0 + v * t,
                }
            })
            .collect()
    }

    #[test]
    fn pchip_matches_scipy_values() {
        // scipy.interpolate.PchipInterpolator([0, 1, 2, 4], [0, 1, 1.5, 4]).derivative()(t)
        // at the knots = [1.25, 0.6666666666666666, 0.6818181818181819, 1.7499999999999998].
        let d = pchip_slopes(&[0.0, 1.0, 2.0, 4.0], &[0.0, 1.0, 1.5, 4.0]);
        let want = [
            1.25,
            0.6666666666666666,
            0.6818181818181819,
            1.7499999999999998,
        ];
        for (a, b) in d.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{d:?}");
        }
    }

    #[test]
    fn inverse_of_cubic_track_is_exact() {
        let track: Vec<TrackPoint> = (0..30)
            .map(|i| {
                let t = i as f64 * 0.1;
                TrackPoint {
                    time_s: t,
                    chainage_m: 20.0 * t - 2.0 * t * t,
                }
            })
            .collect();
        let curve = TrackCurve::new(&track, TrackInterp::MonotoneCubic).unwrap();
        let mut seg = 0;
        for i in 0..500 {
            let x = i as f64 * 0.05;
            let t = curve.invert(x, &mut seg);
            assert!((curve.eval(t) - x).abs() < 1e-9, "x {x} t {t}");
        }
    }

    /// The a-priori bound of the inverse-Hermite guess holds (the guess is used without a
    /// check where the bound is within the tolerance): on intervals from nearly uniform to a
    /// slope ratio of 4, the largest residual of the guess over 2001 chainages of the interval
    /// is at most the bound (plus rounding of a few ulps of the rise); on the 2 ms intervals of
    /// a running train (slopes as PCHIP's, near the true speeds) the bound is within the
    /// tolerance at chainage 1 km.
    #[test]
    fn guess_error_bound_holds() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut uniform = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut tight = 0;
        for case in 0..400 {
            let (dc, m0, m1) = if case % 4 == 0 {
                // A 2 ms interval of a running train (3–40 m/s, ±2 m/s²) whose slopes are
                // off the true speeds by up to 1e-6 (PCHIP's are off by O(h²)).
                let (v, a, h) = (3.0 + 37.0 * uniform(), 4.0 * uniform() - 2.0, 0.002);
                let e = |u: f64| 1.0 + 2e-6 * (u - 0.5);
                let dc = v * h + 0.5 * a * h * h;
                (dc, v * h * e(uniform()), (v + a * h) * h * e(uniform()))
            } else {
                // Slopes (chainage per interval) from 1/2 to 2 times the mean slope dc.
                let dc = 0.001 + 0.1 * uniform();
                let m = |u: f64| dc * (2.0 * (u - 0.5)).exp2();
                (dc, m(uniform()), m(uniform()))
            };
            let inv = HermiteInverse::new(dc, m0, m1);
            let bound = inv.error_bound(dc, 1.0 / dc);
            if !bound.is_finite() {
                continue;
            }
            let [p1, p2, p3] = inv.p;
            let mut worst = 0.0f64;
            for i in 0..=2000 {
                let rel = dc * i as f64 / 2000.0;
                let s = inv.guess(rel / dc);
                worst = worst.max((((p3 * s + p2) * s + p1) * s - rel).abs());
            }
            let rounding = 16.0 * f64::EPSILON * dc;
            assert!(
                worst <= bound + rounding,
                "dc {dc} m0 {m0} m1 {m1}: residual {worst:e} above the bound {bound:e}"
            );
            if worst > 1e3 * rounding {
                tight += 1;
            }
            if case % 4 == 0 {
                // A running train at chainage 1 km: the guess is used unchecked.
                let tol = 1e-13 * 1000.0;
                assert!(2.0 * bound <= tol, "dc {dc} m0 {m0} m1 {m1}: {bound:e}");
            }
        }
        assert!(
            tight > 100,
            "only {tight} intervals with a residual above rounding"
        );
    }

    /// The batched grid inversion gives the point-by-point inverse, on a track that brakes
    /// (speed varying within intervals), stands still for three fixes and sets off again,
    /// cubic and linear, with grid points exactly on track points and the grid clamped at
    /// both ends.
    #[test]
    fn grid_inversion_matches_point_by_point() {
        let mut track = Vec::new();
        for i in 0..40 {
            let t = i as f64 * 0.1;
            let x = if t < 2.0 {
                10.0 * t - 2.0 * t * t
            } else if t < 2.3 {
                12.0
            } else {
                12.0 + 3.0 * (t - 2.3) * (t - 2.3) + 0.5 * (t - 2.3)
            };
            track.push(TrackPoint {
                time_s: t,
                chainage_m: x,
            });
        }
        for interp in [TrackInterp::MonotoneCubic, TrackInterp::Linear] {
            let curve = TrackCurve::new(&track, interp).unwrap();
            let (t_lo, t_hi) = (0.05, 3.85);
            let (x_lo, x_hi) = (curve.eval(t_lo), curve.eval(t_hi));
            for dx in [0.001, 0.1] {
                let k_first = (x_lo / dx - 1e-9).ceil() - 2.0; // two points clamped to x_lo
                let n_out = ((x_hi / dx).floor() - k_first) as usize + 3; // two past x_hi
                let mut batch = Vec::new();
                curve.invert_grid(k_first, dx, n_out, (x_lo, x_hi), (t_lo, t_hi), &mut batch);
                assert_eq!(batch.len(), n_out);
                let mut seg = 0;
                for (i, &tb) in batch.iter().enumerate() {
                    let x = ((k_first + i as f64) * dx).clamp(x_lo, x_hi);
                    let tp = curve.invert(x, &mut seg).clamp(t_lo, t_hi);
                    assert!(
                        (tb - tp).abs() <= 1e-12,
                        "{interp:?} dx {dx} i {i} x {x}: batch {tb} point {tp}"
                    );
                }
            }
        }
    }

    /// A time sine at constant speed becomes a distance sine of wavenumber f/v: the amplitude
    /// and phase error of the kernel is the passband error stated in the module docs.
    #[test]
    fn passband_error_is_small() {
        let fs = 20480.0;
        let v = 20.48 * 1.3; // output rate in time 26.6 kHz > fs: no decimation
        let n = 20480;
        let track = constant_speed_track(v, 1.0, 0.01);
        for &f in &[100.0, 1000.0, 3000.0, 6000.0] {
            let x: Vec<f64> = (0..n)
                .map(|i| (std::f64::consts::TAU * f * i as f64 / fs).sin())
                .collect();
            let out =
                resample_to_distance(&x, 0.0, fs, &track, &ResampleOptions::default()).unwrap();
            let mut worst: f64 = 0.0;
            // Skip the kernel's edge region.
            for k in 200..out.values.len() - 200 {
                let t = (out.x(k) - 100.0) / v;
                let want = (std::f64::consts::TAU * f * t).sin();
                worst = worst.max((out.values[k] as f64 - want).abs());
            }
            assert!(worst < 2e-4, "f {f}: max error {worst}");
            eprintln!("passband f {f} Hz: max abs error {worst:.2e} (amplitude 1)");
        }
    }

    /// Where the train is slow the kernel low-passes: a tone above the output Nyquist in time
    /// must not alias into the distance signal.
    #[test]
    fn slow_train_does_not_alias() {
        let fs = 20480.0;
        let v = 5.0; // output rate in time v/dx = 5 kHz, Nyquist 2.5 kHz
        let f = 4000.0; // would alias to 1 kHz without the anti-alias step
        let n = 20480;
        let track = constant_speed_track(v, 1.0, 0.01);
        let x: Vec<f64> = (0..n)
            .map(|i| (std::f64::consts::TAU * f * i as f64 / fs).sin())
            .collect();
        let out = resample_to_distance(&x, 0.0, fs, &track, &ResampleOptions::default()).unwrap();
        let inner = &out.values[100..out.values.len() - 100];
        let rms = (inner.iter().map(|&v| (v as f64) * (v as f64)).sum::<f64>()
            / inner.len() as f64)
            .sqrt();
        assert!(
            rms < 1e-3 * std::f64::consts::FRAC_1_SQRT_2,
            "alias rms {rms}"
        );
        eprintln!("alias residual rms {rms:.2e} (input rms 0.707)");
        // A tone at 0.2 of the output rate in time still passes undistorted.
        let f_pass = 1000.0;
        let x: Vec<f64> = (0..n)
            .map(|i| (std::f64::consts::TAU * f_pass * i as f64 / fs).sin())
            .collect();
        let out = resample_to_distance(&x, 0.0, fs, &track, &ResampleOptions::default()).unwrap();
        let mut worst: f64 = 0.0;
        for k in 200..out.values.len() - 200 {
            let t = (out.x(k) - 100.0) / v;
            worst = worst
                .max((out.values[k] as f64 - (std::f64::consts::TAU * f_pass * t).sin()).abs());
        }
        assert!(worst < 2e-4, "decimating passband error {worst}");
        eprintln!("decimating passband f {f_pass} Hz: max abs error {worst:.2e}");
    }

    /// The decimating path (stage 3 of the module docs) against the direct variable-bandwidth
    /// kernel (validated by the tests above) and against the exact tone, at the replay's
    /// settings (half_width 6) and 25 km/h, where the decimation factor is 2: a tone in the
    /// pass band comes out the same within 2e-4 of the amplitude, and a tone above the output
    /// Nyquist frequency in time (3.47 kHz) is rejected as well as by the direct kernel.
    #[test]
    fn decimation_matches_direct_kernel() {
        let fs = 20480.0;
        let v = 25.0 / 3.6;
        let n = 2 * 20480;
        let track = constant_speed_track(v, 2.0, 0.01);
        let o = ResampleOptions {
            half_width: 6,
            ..Default::default()
        };
        let ratio = v / o.dx_m / fs;
        let dec = Decimator::plan(ratio, o.half_width, o.cutoff).expect("slow enough");
        assert_eq!(dec.factor, 2);
        let kernel = Kernel::new(o.half_width, o.cutoff);
        for &(f, passes) in &[
            (150.0, true),
            (700.0, true),
            (1200.0, true),
            (6000.0, false),
        ] {
            let x: Vec<f64> = (0..n)
                .map(|i| (std::f64::consts::TAU * f * i as f64 / fs).sin())
                .collect();
            let out = resample_to_distance(&x, 0.0, fs, &track, &o).unwrap();
            let (mut worst_direct, mut worst_exact, mut sq_direct, mut sq) =
                (0.0f64, 0.0f64, 0.0, 0.0);
            let inner = 400..out.values.len() - 400;
            for k in inner.clone() {
                let t = (out.x(k) - 100.0) / v;
                let direct = kernel.eval(&x, t * fs, ratio);
                let exact = (std::f64::consts::TAU * f * t).sin();
                worst_direct = worst_direct.max((out.values[k] as f64 - direct).abs());
                worst_exact = worst_exact.max((out.values[k] as f64 - exact).abs());
                sq_direct += direct * direct;
                sq += (out.values[k] as f64).powi(2);
            }
            let len = inner.len() as f64;
            let (rms_direct, rms) = ((sq_direct / len).sqrt(), (sq / len).sqrt());
            eprintln!(
                "f {f} Hz: |decimated − direct| ≤ {worst_direct:.2e}, |decimated − exact| ≤ \
                 {worst_exact:.2e}, rms decimated {rms:.2e} direct {rms_direct:.2e}"
            );
            if passes {
                assert!(worst_direct < 2e-4, "f {f}: {worst_direct}");
            } else {
                assert!(rms < 1e-3 && rms_direct < 1e-3, "f {f}: {rms} {rms_direct}");
            }
        }
    }

    /// The decimator's blocked polyphase sums equal the FIR's definition, summed directly in
    /// double precision (ends truncated and renormalised), for factors 2–4 and lengths that
    /// leave a partial block and odd remainders.
    #[test]
    fn decimator_matches_its_definition() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        // Lengths of one and of several polyphase blocks (DECIMATION_SPAN outputs each).
        for (ratio, n) in [
            (0.34, 1000usize),
            (0.2, 777),
            (0.12, 2049),
            (0.34, 61),
            (0.34, 20001),
            (0.12, 30000),
        ] {
            let dec = Decimator::plan(ratio, 6, 0.9).expect("slow enough");
            let x: Vec<f32> = (0..n).map(|_| rng.gen_range(-1.0f32..1.0)).collect();
            let (mut y, mut phases) = (Vec::new(), Vec::new());
            dec.apply(&x, &mut y, &mut phases);
            // The portable body (what `apply` runs without AVX2) gives the same values.
            let mut y_portable = Vec::new();
            dec.apply_portable(&x, &mut y_portable, &mut phases);
            assert_eq!(y, y_portable, "factor {} n {n}", dec.factor);
            let half = dec.taps.len() / 2;
            let f = dec.factor;
            assert_eq!(y.len(), (n - 1) / f + 1, "factor {f} n {n}");
            let mut worst = 0.0f64;
            for (m, &got) in y.iter().enumerate() {
                let (mut sum, mut w) = (0.0f64, 0.0f64);
                for (k, &t) in dec.taps.iter().enumerate() {
                    let i = (m * f + k) as isize - half as isize;
                    if i >= 0 && (i as usize) < n {
                        sum += t as f64 * x[i as usize] as f64;
                        w += t as f64;
                    }
                }
                worst = worst.max((got as f64 - sum / w).abs());
            }
            assert!(worst < 1e-6, "factor {f} n {n}: {worst}");
        }
    }

    /// Regression: a signal shorter than the decimation filter (a sliver between dropouts at
    /// walking pace) is resampled, not a panic; every output is the truncated, renormalised
    /// filter (checked against the definition).
    #[test]
    fn signals_shorter_than_the_decimation_filter_are_resampled() {
        for n in 2..80usize {
            for v in [2.0, 5.0] {
                let fs = 20480.0;
                let x: Vec<f32> = (0..n).map(|i| (i as f32 * 0.37).sin()).collect();
                let t_end = (n - 1) as f64 / fs;
                let track = [
                    TrackPoint {
                        time_s: -0.01,
                        chainage_m: 10.0 - 0.01 * v,
                    },
                    TrackPoint {
                        time_s: t_end + 0.01,
                        chainage_m: 10.0 + (t_end + 0.01) * v,
                    },
                ];
                let opts = ResampleOptions {
                    half_width: 6,
                    ..Default::default()
                };
                match resample_to_distance(&x, 0.0, fs, &track, &opts) {
                    Ok(d) => assert!(d.values.iter().all(|v| v.is_finite()), "n {n} v {v}"),
                    Err(DspError::TooShort { .. }) => {}
                    Err(e) => panic!("n {n} v {v}: {e}"),
                }
            }
        }
        let dec = Decimator::plan(0.34, 6, 0.9).expect("slow enough");
        let half = dec.taps.len() / 2;
        for n in [2usize, 5, half, half + 3, 2 * half] {
            let x: Vec<f32> = (0..n).map(|i| i as f32 + 1.0).collect();
            let (mut y, mut phases) = (Vec::new(), Vec::new());
            dec.apply(&x, &mut y, &mut phases);
            assert_eq!(y.len(), (n - 1) / dec.factor + 1);
            for (m, &got) in y.iter().enumerate() {
                let (mut sum, mut w) = (0.0f64, 0.0f64);
                for (k, &t) in dec.taps.iter().enumerate() {
                    let i = (m * dec.factor + k) as isize - half as isize;
                    if i >= 0 && (i as usize) < n {
                        sum += t as f64 * x[i as usize] as f64;
                        w += t as f64;
                    }
                }
                assert!(
                    (got as f64 - sum / w).abs() < 1e-5 * (sum / w).abs().max(1.0),
                    "n {n} m {m}"
                );
            }
        }
    }

    /// Direct evaluation of the same kernel (sin and Bessel function at every tap, no table),
    /// as the oracle of the tabulated one.
    fn exact_eval(x: &[f64], u: f64, ratio: f64, half_width: usize, cutoff: f64) -> f64 {
        let support = half_width as f64 / ratio;
        let j_lo = (u - support).ceil().max(0.0) as usize;
        let j_hi = ((u + support).floor() as usize).min(x.len() - 1);
        let (mut num, mut den) = (0.0, 0.0);
        for (j, &xj) in x.iter().enumerate().take(j_hi + 1).skip(j_lo) {
            let w = exact_kernel(ratio * (j as f64 - u), half_width, cutoff);
            num += w * xj;
            den += w;
        }
        num / den
    }

    /// The tabulated kernel (linear interpolation between KERNEL_PHASES phases) agrees with the
    /// direct evaluation within 2e-6 of the signal rms on white noise (measured ≤ 1.1e-6), at
    /// full and at reduced bandwidth, in the interior and at the truncated ends.
    #[test]
    fn tabulated_kernel_matches_exact_kernel() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
        let x: Vec<f64> = (0..4000).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
        for &(half_width, cutoff) in &[(6, 0.9), (16, 0.9), (4, 0.5)] {
            let kernel = Kernel::new(half_width, cutoff);
            let mut worst: f64 = 0.0;
            for _ in 0..3000 {
                let u = rng.gen_range(0.0..(x.len() - 1) as f64);
                let ratio = if rng.gen_bool(0.3) {
                    1.0
                } else {
                    rng.gen_range(0.05..1.0)
                };
                let fast = kernel.eval(&x, u, ratio);
                let exact = exact_eval(&x, u, ratio, half_width, cutoff);
                worst = worst.max((fast - exact).abs());
            }
            // Integer positions and the very ends.
            for u in [0.0, 0.25, 1.0, 3999.0, 3998.5, 2000.0] {
                for ratio in [1.0, 0.3] {
                    let fast = kernel.eval(&x, u, ratio);
                    let exact = exact_eval(&x, u, ratio, half_width, cutoff);
                    worst = worst.max((fast - exact).abs());
                }
            }
            eprintln!("half_width {half_width} cutoff {cutoff}: max |table − exact| {worst:.2e} (rms {rms:.3})");
            assert!(worst <= 2e-6 * rms, "half_width {half_width}: {worst}");
        }
    }

    /// The polyphase bank (two single-precision rows, interpolated between phases) agrees with
    /// the direct evaluation of the kernel at the bank's ratio within 2e-6 of the signal rms on
    /// white noise, at the replay's and the default half width, over the bandwidth ratios the
    /// replay meets (0.25–1, on the bank grid), in the interior of the signal.
    #[test]
    fn bank_matches_exact_kernel() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(23);
        let x32: Vec<f32> = (0..4000).map(|_| rng.gen_range(-1.0f32..1.0)).collect();
        let x: Vec<f64> = x32.iter().map(|&v| v as f64).collect();
        let rms = (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
        for half_width in [6, 16] {
            let kernel = Kernel::new(half_width, 0.9);
            let (mut worst, mut evaluated) = (0.0f64, 0);
            for _ in 0..40 {
                let q: i64 = rng.gen_range(-512..=0);
                let ratio = (q as f64 / BANK_RATIOS_PER_OCTAVE).exp2();
                let Some(bank) = Bank::new(&kernel, ratio) else {
                    continue;
                };
                for _ in 0..200 {
                    let u = rng.gen_range(100.0..3900.0);
                    // SAFETY: PortableDot needs no processor feature.
                    let fast = unsafe { bank.eval::<PortableDot>(&x32, u) }.expect("interior");
                    let exact = exact_eval(&x, u, ratio, half_width, 0.9);
                    worst = worst.max((fast as f64 - exact).abs());
                    #[cfg(target_arch = "x86_64")]
                    if crate::dsp::avx2_fma() {
                        // SAFETY: the processor has AVX2 and FMA (checked just above).
                        let avx = unsafe { bank.eval::<Avx2Dot>(&x32, u) }.expect("interior");
                        worst = worst.max((avx as f64 - exact).abs());
                    }
                    evaluated += 1;
                }
            }
            eprintln!("half_width {half_width}: max |bank − exact| {worst:.2e} over {evaluated} outputs (rms {rms:.3})");
            assert!(evaluated >= 2000, "too few banks fit: {evaluated}");
            assert!(worst <= 2e-6 * rms, "half_width {half_width}: {worst}");
        }
    }

    /// Eight outputs at once are the eight single outputs bit for bit, on both code paths, and
    /// `None` as soon as one position is not interior.
    #[test]
    fn bank_eval8_is_eval_bit_for_bit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(29);
        let x: Vec<f32> = (0..3000).map(|_| rng.gen_range(-1.0f32..1.0)).collect();
        let mut banks = 0;
        for half_width in [6, 16] {
            let kernel = Kernel::new(half_width, 0.9);
            for q in [-400, -200, -100, -1] {
                let ratio = (q as f64 / BANK_RATIOS_PER_OCTAVE).exp2();
                // (Too wide a kernel for a bank at the lowest ratio with the wider kernel.)
                let Some(bank) = Bank::new(&kernel, ratio) else {
                    continue;
                };
                banks += 1;
                for _ in 0..50 {
                    let us: [f64; 8] = std::array::from_fn(|_| rng.gen_range(100.0..2900.0));
                    // SAFETY: PortableDot needs no processor feature.
                    let one: Vec<f32> = us
                        .iter()
                        .map(|&u| unsafe { bank.eval::<PortableDot>(&x, u) }.unwrap())
                        .collect();
                    // SAFETY: as above.
                    let eight = unsafe { bank.eval8::<PortableDot>(&x, &us) }.unwrap();
                    assert_eq!(
                        one.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                        eight.map(f32::to_bits)
                    );
                    #[cfg(target_arch = "x86_64")]
                    if crate::dsp::avx2_fma() {
                        // SAFETY: the processor has AVX2 and FMA (checked just above).
                        let one: Vec<u32> = us
                            .iter()
                            .map(|&u| unsafe { bank.eval::<Avx2Dot>(&x, u) }.unwrap().to_bits())
                            .collect();
                        // SAFETY: as above.
                        let eight = unsafe { bank.eval8::<Avx2Dot>(&x, &us) }.unwrap();
                        assert_eq!(one, eight.map(f32::to_bits));
                    }
                }
                let mut us = [1000.0; 8];
                us[5] = 0.5; // too close to the start for the row
                             // SAFETY: PortableDot needs no processor feature.
                assert!(unsafe { bank.eval8::<PortableDot>(&x, &us) }.is_none());
            }
        }
        assert!(banks >= 7, "only {banks} banks tested");
    }

    #[test]
    fn bad_tracks_are_error_values() {
        let x = vec![0.0f64; 1000];
        let o = ResampleOptions::default();
        let p = |t, c| TrackPoint {
            time_s: t,
            chainage_m: c,
        };
        assert_eq!(
            resample_to_distance(&x, 0.0, 1000.0, &[p(0.0, 0.0)], &o),
            Err(DspError::TooShort {
                what: "position track",
                len: 1,
                needed: 2
            })
        );
        assert_eq!(
            resample_to_distance(
                &x,
                0.0,
                1000.0,
                &[p(0.0, 0.0), p(0.5, 1.0), p(0.4, 2.0)],
                &o
            ),
            Err(DspError::NonMonotonic {
                what: "position track time",
                index: 2
            })
        );
        assert_eq!(
            resample_to_distance(
                &x,
                0.0,
                1000.0,
                &[p(0.0, 0.0), p(0.5, 1.0), p(0.6, 0.9)],
                &o
            ),
            Err(DspError::NonMonotonic {
                what: "position track chainage",
                index: 2
            })
        );
        assert!(matches!(
            resample_to_distance(&x, 0.0, 1000.0, &[p(5.0, 0.0), p(6.0, 1.0)], &o),
            Err(DspError::NoOverlap { .. })
        ));
        assert_eq!(
            resample_to_distance(&x, 0.0, 1000.0, &[p(0.0, 0.0), p(0.5, 0.0005)], &o),
            Err(DspError::TooShort {
                what: "resample grid over the overlap",
                len: 1,
                needed: 2
            })
        );
    }

    #[test]
    fn standstill_in_the_track_is_accepted() {
        let p = |t, c| TrackPoint {
            time_s: t,
            chainage_m: c,
        };
        let track = [p(0.0, 0.0), p(0.2, 1.0), p(0.4, 1.0), p(0.6, 2.0)];
        let x: Vec<f64> = (0..1000).map(|i| i as f64).collect();
        for interp in [TrackInterp::Linear, TrackInterp::MonotoneCubic] {
            let o = ResampleOptions {
                track_interp: interp,
                ..Default::default()
            };
            let out = resample_to_distance(&x, 0.0, 1000.0, &track, &o).unwrap();
            assert_eq!(out.values.len(), 2001);
            assert!(out.values.iter().all(|v| v.is_finite()));
        }
    }

    /// Signals sampled together and resampled together come out bit for bit as each does
    /// alone — braking (the bandwidth ratio and so the bank changing along the grid, the ends
    /// on the truncated kernel), with and without decimation — and signals of unequal length
    /// or a non-finite sample in any of them are errors.
    #[test]
    fn signals_resampled_together_are_each_resampled_alone() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let fs = 20480.0;
        let n = 3 * 20480 + 77;
        // Braking from v0 to v1 over the signal: positions of a constant deceleration.
        for (v0, v1) in [(6.0, 1.5), (40.0, 30.0)] {
            let t_end = n as f64 / fs;
            let a = (v1 - v0) / t_end;
            let track: Vec<TrackPoint> = (0..=60)
                .map(|i| {
                    let t = i as f64 * t_end / 60.0;
                    TrackPoint {
                        time_s: t,
                        chainage_m: 50.0 + v0 * t + 0.5 * a * t * t,
                    }
                })
                .collect();
            let noise: Vec<f32> = (0..n).map(|_| rng.gen_range(-1.0..1.0)).collect();
            let tone: Vec<f32> = (0..n)
                .map(|i| (std::f64::consts::TAU * 310.0 * i as f64 / fs).sin() as f32)
                .collect();
            let chirp: Vec<f32> = (0..n)
                .map(|i| {
                    let t = i as f64 / fs;
                    (std::f64::consts::TAU * (100.0 + 800.0 * t) * t).cos() as f32
                })
                .collect();
            let o = ResampleOptions {
                half_width: 6,
                ..Default::default()
            };
            let ratio_max = v0.max(v1) / o.dx_m / fs;
            assert_eq!(
                Decimator::plan(ratio_max, o.half_width, o.cutoff).is_some(),
                v0 < 10.0,
                "both paths are exercised"
            );
            let signals = [&noise[..], &tone[..], &chirp[..]];
            let together = resample_many_to_distance(&signals, 0.0, fs, &track, &o).unwrap();
            assert_eq!(together.len(), 3);
            for (x, t) in signals.iter().zip(&together) {
                let alone = resample_to_distance(x, 0.0, fs, &track, &o).unwrap();
                assert_eq!(alone.x0_m, t.x0_m);
                assert_eq!(alone.values.len(), t.values.len());
                let differ = alone
                    .values
                    .iter()
                    .zip(&t.values)
                    .filter(|(a, b)| a.to_bits() != b.to_bits())
                    .count();
                assert_eq!(differ, 0, "v {v0}->{v1}: {differ} values differ");
            }
        }
        let track = constant_speed_track(7.0, 1.0, 0.01);
        let o = ResampleOptions::default();
        let (a, b) = (vec![0.0f32; 1000], vec![0.0f32; 999]);
        assert!(matches!(
            resample_many_to_distance(&[&a[..], &b[..]], 0.0, 1000.0, &track, &o),
            Err(DspError::BadOption {
                name: "signal length",
                ..
            })
        ));
        let mut c = a.clone();
        c[500] = f32::NAN;
        assert!(matches!(
            resample_many_to_distance(&[&a[..], &c[..]], 0.0, 1000.0, &track, &o),
            Err(DspError::NonFinite { index: 500, .. })
        ));
    }
}
