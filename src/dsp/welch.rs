//! Welch power spectral density (a transform): mean-detrended, periodic-Hann-windowed segments,
//! one-sided density scaling, mean over segments — numerically the same as
//! `scipy.signal.welch(x, fs, window='hann', nperseg=N, noverlap=O, detrend='constant',
//! scaling='density', return_onesided=True, average='mean')`.
//!
//! Units: for a signal in unit U sampled at `sample_rate` samples per X (X = s or m), the
//! spectrum is in U²/(cycle/X) and bin k lies at `k * bin_width` cycles/X, k = 0..=N/2.
//!
//! The FFT of each segment length is planned once per [`WelchPlanner`] and kept with its window
//! and scratch buffers, so the hot path allocates nothing (and nothing at all with
//! [`WelchPlanner::psd_into`] and a reused output). Two real segments are transformed in one
//! complex FFT (one in the real part, one in the imaginary part); because the periodogram only
//! needs |X_k|² + |Y_k|² = (|Z_k|² + |Z_{N−k}|²)/2, no cross terms need to be separated.
//!
//! The FFTs run in double precision; [`WelchPlanner::psd_single`] runs them in single precision
//! for spectra that are only searched internally (windowing and averaging stay in double).
//!
//! Short input: unlike scipy, which shrinks `nperseg` to the input length with a warning, an
//! input shorter than `segment_len` is an error ([`DspError::TooShort`]), so that a spectrum's
//! resolution never changes silently.

use std::collections::HashMap;
use std::sync::Arc;

use rustfft::num_complex::Complex;
use rustfft::num_traits::{FromPrimitive, ToPrimitive};
use rustfft::{Fft, FftNum, FftPlanner};

use super::simd::{self, Isa, Routine};
use super::{check_finite, ordered, positive_finite, DspError, Result};

/// Segmenting of a Welch estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct WelchOptions {
    /// Samples per segment (scipy `nperseg`), at least 2; any length, not only powers of two.
    pub segment_len: usize,
    /// Samples shared by consecutive segments (scipy `noverlap`), less than `segment_len`.
    pub overlap: usize,
}

impl WelchOptions {
    /// Samples between the starts of consecutive segments.
    pub fn step(&self) -> usize {
        self.segment_len - self.overlap
    }

    /// Number of whole segments in `len` samples (a partial last segment is dropped, as scipy).
    pub fn n_segments(&self, len: usize) -> usize {
        if len < self.segment_len || self.overlap >= self.segment_len {
            0
        } else {
            (len - self.overlap) / self.step()
        }
    }

    fn validate(&self) -> Result<()> {
        if self.segment_len < 2 {
            return Err(DspError::BadOption {
                name: "segment_len",
                value: self.segment_len as f64,
                expected: "at least 2",
            });
        }
        if self.overlap >= self.segment_len {
            return Err(DspError::BadOption {
                name: "overlap",
                value: self.overlap as f64,
                expected: "less than segment_len",
            });
        }
        Ok(())
    }
}

/// A one-sided power spectral density on a uniform grid starting at 0.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Psd {
    /// Spacing of the bins: Hz for time signals, cycles/m for distance signals.
    pub bin_width: f64,
    /// Density in unit² per (bin_width unit); bin k is at `k * bin_width`.
    pub values: Vec<f64>,
}

impl Psd {
    /// Number of bins.
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// True when there are no bins.
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// Location of bin `k` (Hz or cycles/m).
    pub fn x(&self, k: usize) -> f64 {
        k as f64 * self.bin_width
    }

    /// Integral over all bins (rectangle rule): the mean-square of the detrended signal.
    pub fn total_power(&self) -> f64 {
        self.values.iter().sum::<f64>() * self.bin_width
    }

    /// Integral (rectangle rule) over the bins whose centres lie in `[lo, hi]`.
    pub fn band_power(&self, lo: f64, hi: f64) -> f64 {
        if !positive_finite(self.bin_width) || self.values.is_empty() || !ordered(lo, hi) {
            return 0.0;
        }
        let k_lo = (lo / self.bin_width).ceil().max(0.0) as usize;
        let k_hi = ((hi / self.bin_width).floor().max(-1.0) + 1.0) as usize;
        let k_hi = k_hi.min(self.values.len());
        if k_lo >= k_hi {
            return 0.0;
        }
        self.values[k_lo..k_hi].iter().sum::<f64>() * self.bin_width
    }
}

/// One planned segment length: FFT and window (shared, see [`shared_plan`]) and this
/// planner's buffers.
struct Plan<F: FftFloat> {
    fft: Arc<dyn Fft<F>>,
    window: Arc<[f64]>,
    window_sq_sum: f64,
    buf: Vec<Complex<F>>,
    scratch: Vec<Complex<F>>,
}

impl<F: FftFloat> Plan<F> {
    fn new(n: usize) -> Self {
        let (fft, window, window_sq_sum) = shared_plan::<F>(n);
        let zero = Complex::new(F::zero(), F::zero());
        let scratch = vec![zero; fft.get_inplace_scratch_len()];
        Plan {
            fft,
            window,
            window_sq_sum,
            buf: vec![zero; n],
            scratch,
        }
    }
}

/// The FFT plan, window and window power of one segment length.
type SharedPlan<F> = (Arc<dyn Fft<F>>, Arc<[f64]>, f64);

/// The process-wide plans of one FFT precision.
type PlanCache<F> = std::sync::Mutex<(FftPlanner<F>, HashMap<usize, SharedPlan<F>>)>;

/// The precision an FFT runs in: f64 for the reported estimates (equal to scipy), f32 for
/// internal detection spectra ([`WelchPlanner::psd_single`]). Windowing and accumulation run
/// in f64 either way.
trait FftFloat: FftNum + FromPrimitive + ToPrimitive {
    /// This precision's process-wide plans.
    fn plans() -> &'static PlanCache<Self>;
}

impl FftFloat for f64 {
    fn plans() -> &'static PlanCache<f64> {
        static CACHE: std::sync::OnceLock<PlanCache<f64>> = std::sync::OnceLock::new();
        CACHE.get_or_init(|| std::sync::Mutex::new((FftPlanner::new(), HashMap::new())))
    }
}

impl FftFloat for f32 {
    fn plans() -> &'static PlanCache<f32> {
        static CACHE: std::sync::OnceLock<PlanCache<f32>> = std::sync::OnceLock::new();
        CACHE.get_or_init(|| std::sync::Mutex::new((FftPlanner::new(), HashMap::new())))
    }
}

/// FFT plans and windows by segment length, made once per process and shared by every
/// [`WelchPlanner`] (each worker has its own): planning and the twiddle tables are paid once.
/// A read-only table: an entry is complete when inserted, never changed or removed (the FFT
/// plans are immutable); the planners' mutable buffers are their own.
fn shared_plan<F: FftFloat>(n: usize) -> SharedPlan<F> {
    let cache = F::plans();
    // A poisoned lock still holds complete entries (an entry is inserted whole).
    let mut guard = cache.lock().unwrap_or_else(|e| e.into_inner());
    let (planner, plans) = &mut *guard;
    plans
        .entry(n)
        .or_insert_with(|| {
            let fft = planner.plan_fft_forward(n);
            // scipy.signal.get_window('hann', n) with fftbins=True: the periodic Hann window.
            let window: Arc<[f64]> = (0..n)
                .map(|j| 0.5 - 0.5 * (std::f64::consts::TAU * j as f64 / n as f64).cos())
                .collect();
            let window_sq_sum = window.iter().map(|w| w * w).sum();
            (fft, window, window_sq_sum)
        })
        .clone()
}

/// Welch estimator that caches one FFT plan, window and scratch buffers per segment length.
///
/// Not `Sync`-shared: give each worker its own planner (its buffers; the FFT plans and windows
/// are shared process-wide).
pub struct WelchPlanner {
    plans: HashMap<usize, Plan<f64>>,
    /// Single-precision plans ([`psd_single`](Self::psd_single)).
    plans_single: HashMap<usize, Plan<f32>>,
}

impl Default for WelchPlanner {
    fn default() -> Self {
        Self::new()
    }
}

impl std::fmt::Debug for WelchPlanner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        fn sorted<V>(m: &HashMap<usize, V>) -> Vec<usize> {
            let mut l: Vec<usize> = m.keys().copied().collect();
            l.sort();
            l
        }
        f.debug_struct("WelchPlanner")
            .field("planned_lengths", &sorted(&self.plans))
            .field("planned_single_lengths", &sorted(&self.plans_single))
            .finish()
    }
}

impl WelchPlanner {
    /// An empty planner; plans are made on first use of each segment length.
    pub fn new() -> Self {
        WelchPlanner {
            plans: HashMap::new(),
            plans_single: HashMap::new(),
        }
    }

    /// Makes the plan of segment length `n` now (FFT plan, window and this planner's buffers)
    /// instead of at its first use; the estimates are the same either way.
    pub fn prepare(&mut self, n: usize) {
        if n > 0 {
            self.plans.entry(n).or_insert_with(|| Plan::new(n));
        }
    }

    /// As [`prepare`](Self::prepare) for [`psd_single`](Self::psd_single).
    pub fn prepare_single(&mut self, n: usize) {
        if n > 0 {
            self.plans_single.entry(n).or_insert_with(|| Plan::new(n));
        }
    }

    /// Welch PSD of `x` sampled at `sample_rate` (samples/s or samples/m).
    pub fn psd<T: Copy + Into<f64>>(
        &mut self,
        x: &[T],
        sample_rate: f64,
        opts: &WelchOptions,
    ) -> Result<Psd> {
        let mut out = Psd::default();
        self.psd_into(x, sample_rate, opts, &mut out)?;
        Ok(out)
    }

    /// As [`psd`](Self::psd), writing into `out` (its buffer is reused: no allocation once
    /// `out` has held a spectrum of this length).
    ///
    /// On x86-64 processors with AVX2 (detected at run time) the windowing and accumulation
    /// loops are compiled for it (the FFT picks its own instructions); the arithmetic is the
    /// same, so are the results.
    pub fn psd_into<T: Copy + Into<f64>>(
        &mut self,
        x: &[T],
        sample_rate: f64,
        opts: &WelchOptions,
        out: &mut Psd,
    ) -> Result<()> {
        welch_into(&mut self.plans, x, sample_rate, opts, out)
    }

    /// As [`psd`](Self::psd) with the FFTs in single precision (windowing and averaging still
    /// in double): about twice as fast for long segments, with bins within ≈ 1e-6 of the
    /// largest bin of the double-precision estimate. For spectra that are only searched
    /// internally (e.g. for a wheel flat's comb of lines), not for reported estimates, which
    /// must equal scipy's.
    pub fn psd_single<T: Copy + Into<f64>>(
        &mut self,
        x: &[T],
        sample_rate: f64,
        opts: &WelchOptions,
    ) -> Result<Psd> {
        let mut out = Psd::default();
        welch_into(&mut self.plans_single, x, sample_rate, opts, &mut out)?;
        Ok(out)
    }
}

/// The estimate with the plans of one FFT precision. On x86-64 processors with AVX2 (detected
/// at run time) the windowing and accumulation loops are compiled for it (the FFT picks its own
/// instructions); the arithmetic is the same, so are the results.
fn welch_into<T: Copy + Into<f64>, F: FftFloat>(
    plans: &mut HashMap<usize, Plan<F>>,
    x: &[T],
    sample_rate: f64,
    opts: &WelchOptions,
    out: &mut Psd,
) -> Result<()> {
    simd::with_avx2(Welch {
        plans,
        x,
        sample_rate,
        opts,
        out,
    })
}

/// The arguments of [`welch_into`], as the routine compiled per instruction set.
struct Welch<'a, T, F: FftFloat> {
    plans: &'a mut HashMap<usize, Plan<F>>,
    x: &'a [T],
    sample_rate: f64,
    opts: &'a WelchOptions,
    out: &'a mut Psd,
}

impl<T: Copy + Into<f64>, F: FftFloat> Routine for Welch<'_, T, F> {
    type Output = Result<()>;

    /// The estimate (windowing, FFTs, accumulation, scaling).
    #[inline(always)]
    fn run<I: Isa>(self, _isa: I) -> Result<()> {
        let Welch {
            plans,
            x,
            sample_rate,
            opts,
            out,
        } = self;
        opts.validate()?;
        if !(sample_rate.is_finite() && sample_rate > 0.0) {
            return Err(DspError::BadOption {
                name: "sample_rate",
                value: sample_rate,
                expected: "finite and > 0",
            });
        }
        let n = opts.segment_len;
        if x.len() < n {
            return Err(DspError::TooShort {
                what: "welch input",
                len: x.len(),
                needed: n,
            });
        }
        check_finite("welch input", x)?;

        let plan = plans.entry(n).or_insert_with(|| Plan::new(n));

        let n_bins = n / 2 + 1;
        out.bin_width = sample_rate / n as f64;
        out.values.clear();
        out.values.resize(n_bins, 0.0);
        let acc = &mut out.values[..];

        let step = opts.step();
        let n_seg = opts.n_segments(x.len());
        let mut seg = 0;
        // Pairs of segments share one complex FFT.
        while seg + 1 < n_seg {
            let a = &x[seg * step..seg * step + n];
            let b = &x[(seg + 1) * step..(seg + 1) * step + n];
            let mean_a = mean(a);
            let mean_b = mean(b);
            for (((z, &xa), &xb), &w) in plan.buf.iter_mut().zip(a).zip(b).zip(plan.window.iter()) {
                *z = Complex::new(
                    narrow((xa.into() - mean_a) * w),
                    narrow((xb.into() - mean_b) * w),
                );
            }
            plan.fft
                .process_with_scratch(&mut plan.buf, &mut plan.scratch);
            let z = &plan.buf;
            acc[0] += widen(z[0].norm_sqr());
            // Bin k pairs z[k] with z[n − k], k = 1 … n_bins − 1 (written with a reversed
            // iterator so that the loop vectorises).
            let mirrored = z[n + 1 - n_bins..].iter().rev();
            for ((p, zk), zm) in acc[1..].iter_mut().zip(&z[1..n_bins]).zip(mirrored) {
                *p += 0.5 * (widen(zk.norm_sqr()) + widen(zm.norm_sqr()));
            }
            seg += 2;
        }
        if seg < n_seg {
            let a = &x[seg * step..seg * step + n];
            let mean_a = mean(a);
            for ((z, &xa), &w) in plan.buf.iter_mut().zip(a).zip(plan.window.iter()) {
                *z = Complex::new(narrow((xa.into() - mean_a) * w), F::zero());
            }
            plan.fft
                .process_with_scratch(&mut plan.buf, &mut plan.scratch);
            for (p, z) in acc.iter_mut().zip(&plan.buf) {
                *p += widen(z.norm_sqr());
            }
        }

        // Density scaling, mean over segments, one-sided doubling (not DC, not an even-length
        // Nyquist bin).
        let scale = 1.0 / (sample_rate * plan.window_sq_sum * n_seg as f64);
        let doubled_end = if n % 2 == 0 { n_bins - 1 } else { n_bins };
        for (k, p) in acc.iter_mut().enumerate() {
            let s = if k >= 1 && k < doubled_end {
                2.0 * scale
            } else {
                scale
            };
            *p *= s;
        }
        Ok(())
    }
}

/// `v` in the FFT's precision (exact for f64).
#[inline(always)]
fn narrow<F: FftFloat>(v: f64) -> F {
    F::from_f64(v).unwrap_or_else(F::zero)
}

/// `v` in double precision (exact).
#[inline(always)]
fn widen<F: FftFloat>(v: F) -> f64 {
    v.to_f64().unwrap_or(f64::NAN)
}

/// Mean with eight independent partial sums (vectorisable; a single running sum is one long
/// chain of dependent additions). The rounding differs from a sequential sum by a few units
/// in the last place.
#[inline(always)]
fn mean<T: Copy + Into<f64>>(x: &[T]) -> f64 {
    let mut s = [0.0f64; 8];
    let chunks = x.chunks_exact(8);
    let tail: f64 = chunks.remainder().iter().map(|&v| v.into()).sum();
    for c in chunks {
        for j in 0..8 {
            s[j] += c[j].into();
        }
    }
    (s.iter().sum::<f64>() + tail) / x.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The single-precision estimate against the double-precision one (itself checked against
    /// scipy's golden vectors): a tone 60 dB over white noise, 32768-sample segments. Every
    /// bin within 1e-5 of the largest, and within 1e-3 relative where the spectrum is within
    /// 40 dB of its peak; the peak bin the same.
    #[test]
    fn single_precision_estimate_is_the_double_one_within_its_rounding() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let fs = 1000.0;
        let x: Vec<f32> = (0..200_000)
            .map(|i| {
                let t = i as f64 / fs;
                (1000.0 * (std::f64::consts::TAU * 61.3 * t).sin() + rng.gen_range(-1.0..1.0))
                    as f32
            })
            .collect();
        let opts = WelchOptions {
            segment_len: 32768,
            overlap: 16384,
        };
        let mut p = WelchPlanner::new();
        let d = p.psd(&x, fs, &opts).unwrap();
        let s = p.psd_single(&x, fs, &opts).unwrap();
        assert_eq!(d.values.len(), s.values.len());
        assert_eq!(d.bin_width, s.bin_width);
        let max = d.values.iter().cloned().fold(0.0, f64::max);
        let argmax = |v: &[f64]| (0..v.len()).max_by(|&a, &b| v[a].total_cmp(&v[b])).unwrap();
        assert_eq!(argmax(&d.values), argmax(&s.values));
        for (k, (a, b)) in d.values.iter().zip(&s.values).enumerate() {
            assert!((a - b).abs() <= 1e-5 * max, "bin {k}: {a} vs {b}");
            if *a >= 1e-4 * max {
                assert!((a - b).abs() <= 1e-3 * a, "bin {k}: {a} vs {b}");
            }
        }
    }

    /// Direct O(N²) periodogram of one segment, as an independent oracle.
    fn direct_psd(x: &[f64], fs: f64) -> Vec<f64> {
        let n = x.len();
        let m = x.iter().sum::<f64>() / n as f64;
        let w: Vec<f64> = (0..n)
            .map(|j| 0.5 - 0.5 * (std::f64::consts::TAU * j as f64 / n as f64).cos())
            .collect();
        let s2: f64 = w.iter().map(|v| v * v).sum();
        (0..=n / 2)
            .map(|k| {
                let (mut re, mut im) = (0.0, 0.0);
                for j in 0..n {
                    let ph = -std::f64::consts::TAU * (k * j) as f64 / n as f64;
                    re += (x[j] - m) * w[j] * ph.cos();
                    im += (x[j] - m) * w[j] * ph.sin();
                }
                let one_sided = if k == 0 || (n.is_multiple_of(2) && k == n / 2) {
                    1.0
                } else {
                    2.0
                };
                one_sided * (re * re + im * im) / (fs * s2)
            })
            .collect()
    }

    #[test]
    fn single_odd_segment_matches_direct_dft() {
        let x: Vec<f64> = (0..15)
            .map(|i| ((i * i) as f64 * 0.37).sin() + 0.1 * i as f64)
            .collect();
        let psd = WelchPlanner::new()
            .psd(
                &x,
                3.0,
                &WelchOptions {
                    segment_len: 15,
                    overlap: 0,
                },
            )
            .unwrap();
        let want = direct_psd(&x, 3.0);
        assert_eq!(psd.values.len(), want.len());
        for (a, b) in psd.values.iter().zip(&want) {
            assert!((a - b).abs() <= 1e-12 * b.abs().max(1e-12), "{a} vs {b}");
        }
        assert!((psd.bin_width - 0.2).abs() < 1e-15);
    }

    #[test]
    fn paired_segments_equal_mean_of_direct_periodograms() {
        let x: Vec<f64> = (0..40)
            .map(|i| ((i as f64) * 0.91).cos() * (1.0 + 0.05 * i as f64))
            .collect();
        let opts = WelchOptions {
            segment_len: 16,
            overlap: 8,
        };
        let psd = WelchPlanner::new().psd(&x, 1.0, &opts).unwrap();
        // Segments start at 0, 8, 16 (24 would need 40 samples: 24..40 fits, so 4 segments).
        assert_eq!(opts.n_segments(x.len()), 4);
        let mut want = vec![0.0; 9];
        for s in 0..4 {
            for (w, v) in want.iter_mut().zip(direct_psd(&x[s * 8..s * 8 + 16], 1.0)) {
                *w += v / 4.0;
            }
        }
        for (a, b) in psd.values.iter().zip(&want) {
            assert!((a - b).abs() <= 1e-12 * b.abs().max(1e-12), "{a} vs {b}");
        }
    }

    #[test]
    fn f32_input_equals_widened_f64_input() {
        let x32: Vec<f32> = (0..300).map(|i| (i as f32 * 0.1).sin()).collect();
        let x64: Vec<f64> = x32.iter().map(|&v| v as f64).collect();
        let opts = WelchOptions {
            segment_len: 100,
            overlap: 50,
        };
        let mut planner = WelchPlanner::new();
        let a = planner.psd(&x32, 10.0, &opts).unwrap();
        let b = planner.psd(&x64, 10.0, &opts).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn bad_input_is_an_error_value() {
        let mut p = WelchPlanner::new();
        let opts = WelchOptions {
            segment_len: 8,
            overlap: 4,
        };
        assert_eq!(
            p.psd(&[0.0f64; 5], 1.0, &opts),
            Err(DspError::TooShort {
                what: "welch input",
                len: 5,
                needed: 8
            })
        );
        let mut x = vec![0.0f64; 10];
        x[7] = f64::NAN;
        assert_eq!(
            p.psd(&x, 1.0, &opts),
            Err(DspError::NonFinite {
                what: "welch input",
                index: 7
            })
        );
        // Infinities, in the vectorised part and in the tail, f64 and f32; the first is named.
        for (bad, first) in [(vec![3usize, 17], 3usize), (vec![17], 17), (vec![12, 5], 5)] {
            let mut x = vec![1.0f64; 18];
            let mut y = vec![1.0f32; 18];
            for (k, &i) in bad.iter().enumerate() {
                x[i] = if k % 2 == 0 {
                    f64::NEG_INFINITY
                } else {
                    f64::INFINITY
                };
                y[i] = f32::NAN;
            }
            let want = Err(DspError::NonFinite {
                what: "welch input",
                index: first,
            });
            assert_eq!(p.psd(&x, 1.0, &opts), want);
            assert_eq!(p.psd(&y, 1.0, &opts), want);
        }
        let bad = WelchOptions {
            segment_len: 8,
            overlap: 8,
        };
        assert!(matches!(
            p.psd(&[0.0f64; 10], 1.0, &bad),
            Err(DspError::BadOption {
                name: "overlap",
                ..
            })
        ));
        assert!(matches!(
            p.psd(&[0.0f64; 10], 0.0, &opts),
            Err(DspError::BadOption {
                name: "sample_rate",
                ..
            })
        ));
    }
}
