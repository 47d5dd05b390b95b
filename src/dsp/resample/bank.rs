//! Polyphase filter banks (a transform step of [`resample`](super)): the kernel at one fixed
//! bandwidth ratio tabulated per phase, and the evaluation of the kernel at every grid point
//! through them ([`interpolate`]), eight outputs at a time in the interior.
//!
//! Banks are immutable once built; the banks a resampler has built are its own
//! ([`BankCache`], held by [`Resampler`](super::Resampler)): a bounded cache, not shared.

use std::sync::Arc;

use super::floor_pos;
use super::grid::GridPoints;
use super::kernel::{Kernel, KERNEL_PHASES};
use crate::dsp::simd::{self, BankRows, Isa, Routine};

/// Bandwidth ratios per octave for which polyphase banks are built: a grid point's ratio is
/// rounded down to the grid (the pass band narrows by at most 0.27 %, never widens).
pub(super) const BANK_RATIOS_PER_OCTAVE: f64 = 256.0;
/// Phases per input sample of a bank (rows, plus one for the next sample's phase 0).
pub(in crate::dsp) const BANK_PHASES: usize = 1024;
/// Longest bank row; wider kernels (trains nearly at a standstill) use [`Kernel::eval`].
const BANK_MAX_TAPS: usize = 64;
/// Banks kept per resampler (about 100 kB each at the replay's settings).
const BANK_CACHE: usize = 48;

/// The kernel at one fixed bandwidth ratio as a polyphase filter bank: row p holds the weights,
/// normalised to unit sum and rounded to single precision, of the taps around an output at
/// fractional position p / [`BANK_PHASES`] past an input sample. An output between two phases
/// is the linear interpolation of the two rows' dot products with the same samples, so it
/// costs two contiguous, vectorisable dot products instead of a table lookup per tap.
pub(super) struct Bank {
    /// (BANK_PHASES + 1) rows of weights, a multiple of 8 taps each (zero-padded).
    w: BankRows,
}

/// (half_width, cutoff bits, ratio grid index, the bank or `None` if the kernel is too wide).
type BankEntry = (usize, u64, i64, Option<Arc<Bank>>);

/// The banks one resampler has built, by (half_width, cutoff bits, ratio grid index), oldest
/// first, at most [`BANK_CACHE`]; `None` where the kernel is too wide for a bank.
#[derive(Default)]
pub(super) struct BankCache {
    entries: Vec<BankEntry>,
}

impl BankCache {
    /// The bank of `kernel` at ratio 2^(q / BANK_RATIOS_PER_OCTAVE), built on first use.
    fn get(&mut self, kernel: &Kernel, q: i64) -> Option<Arc<Bank>> {
        let cache = &mut self.entries;
        let key = kernel.cutoff.to_bits();
        let hw = kernel.half_width;
        if let Some((_, _, _, b)) = cache
            .iter()
            .find(|(h, c, k, _)| *h == hw && *c == key && *k == q)
        {
            return b.clone();
        }
        let b = Bank::new(kernel, (q as f64 / BANK_RATIOS_PER_OCTAVE).exp2()).map(Arc::new);
        if cache.len() >= BANK_CACHE {
            cache.remove(0);
        }
        cache.push((hw, key, q, b.clone()));
        b
    }
}

impl Bank {
    pub(super) fn new(kernel: &Kernel, ratio: f64) -> Option<Bank> {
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
        Some(Bank {
            w: BankRows::new(left, len, rows),
        })
    }

    /// The output at fractional sample index `u` ≥ 0, or `None` where the row would overhang
    /// an end of `x` (the caller then uses the truncated, renormalised kernel).
    #[inline(always)]
    pub(super) fn eval<I: Isa>(&self, isa: I, x: &[f32], u: f64) -> Option<f32> {
        let (r0, r1, taps, f) = self.lerp_args(x, u)?;
        Some(isa.lerp_dot(r0, r1, taps, f))
    }

    /// The two rows, the samples and the fraction of the output at `u`; `None` where the row
    /// would overhang an end of `x`.
    #[inline(always)]
    fn lerp_args<'a>(&'a self, x: &'a [f32], u: f64) -> Option<Lerp<'a>> {
        let j0 = floor_pos(u);
        let (len, rows) = (self.w.taps(), self.w.rows());
        let start = j0.checked_sub(self.w.left())?;
        let taps = x.get(start..start + len)?;
        let phase = (u - j0 as f64) * BANK_PHASES as f64;
        let p = floor_pos(phase).min(BANK_PHASES - 1);
        let f = (phase - p as f64) as f32;
        let r0 = &rows[p * len..(p + 1) * len];
        let r1 = &rows[(p + 1) * len..(p + 2) * len];
        Some((r0, r1, taps, f))
    }

    /// [`eval`](Self::eval) at eight positions at once (the same values, bit for bit); `None`
    /// if any of them is not interior. The interpolation runs its two steps (`args8` once for
    /// all signals, then `lerp_dot8` per signal); this is their composition, as tested.
    #[cfg(test)]
    #[inline(always)]
    pub(super) fn eval8<I: Isa>(&self, isa: I, x: &[f32], us: &[f64; 8]) -> Option<[f32; 8]> {
        let args = isa.args8(&self.w, x.len(), us)?;
        Some(isa.lerp_dot8(x, &args))
    }
}

/// The arguments of one [`Isa::lerp_dot`]: rows a and b, the samples, the fraction.
type Lerp<'a> = (&'a [f32], &'a [f32], &'a [f32], f32);

/// Evaluates the kernel at every (fractional sample index, bandwidth ratio) of `points` over
/// each signal of `xs` (all of one length) into its `outs` entry: through the bank of the ratio
/// rounded down to the bank grid in the interior (from `banks`, built there on first use),
/// through [`Kernel::eval`] at the exact ratio near the ends and where the kernel is too wide.
/// Positions, ratios, bank choice and bank rows are found once per point for all the signals;
/// each signal's values are those it gets alone.
///
/// On x86-64 processors with AVX2 and FMA (detected at run time) the same code is compiled for
/// those instructions ([`simd::with_avx2_fma`]): the bank's dot products then take 8 taps per
/// instruction.
pub(super) fn interpolate(
    kernel: &Kernel,
    banks: &mut BankCache,
    xs: &[&[f32]],
    points: &GridPoints<'_>,
    outs: &mut [Vec<f32>],
) {
    assert!(
        outs.len() == xs.len() && xs.iter().all(|x| x.len() == xs[0].len()),
        "one output per signal, signals of one length"
    );
    simd::with_avx2_fma(Interpolate {
        kernel,
        banks,
        xs,
        points,
        outs,
    });
}

/// The arguments of [`interpolate`], as the routine compiled per instruction set.
struct Interpolate<'a, 'p> {
    kernel: &'a Kernel,
    banks: &'a mut BankCache,
    xs: &'a [&'a [f32]],
    points: &'a GridPoints<'p>,
    outs: &'a mut [Vec<f32>],
}

impl Routine for Interpolate<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn run<I: Isa>(self, isa: I) {
        let Interpolate {
            kernel,
            banks,
            xs,
            points,
            outs,
        } = self;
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
                cur.one(isa, kernel, banks, xs, u, r, outs);
                i += 1;
                continue;
            }
            let (us, rs) = points.block8(i);
            i += 8;
            // Eight interior points of the current bank at once (the usual case), else one by
            // one.
            if rs.iter().all(|&r| r >= cur.lo && r < cur.hi) {
                if let Some(bank) = cur.bank.as_ref() {
                    if let Some(args) = isa.args8(&bank.w, x_len, &us) {
                        // Every signal of `xs` has `x_len` samples (asserted by `interpolate`).
                        for (x, out) in xs.iter().zip(outs.iter_mut()) {
                            out.extend_from_slice(&isa.lerp_dot8(x, &args));
                        }
                        continue;
                    }
                }
            }
            for (&u, &r) in us.iter().zip(&rs) {
                cur.one(isa, kernel, banks, xs, u, r, outs);
            }
        }
    }
}

/// The bank in use and its cell [lo, hi) of the ratio grid, so the logarithm is taken only
/// when the ratio leaves the cell.
struct BankCursor {
    lo: f64,
    hi: f64,
    bank: Option<Arc<Bank>>,
}

impl BankCursor {
    /// One output per signal: through the bank of `ratio`'s cell in the interior, else
    /// through [`Kernel::eval`] at the exact ratio.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn one<I: Isa>(
        &mut self,
        isa: I,
        kernel: &Kernel,
        banks: &mut BankCache,
        xs: &[&[f32]],
        u: f64,
        ratio: f64,
        outs: &mut [Vec<f32>],
    ) {
        if !(ratio >= self.lo && ratio < self.hi) {
            let q = (ratio.log2() * BANK_RATIOS_PER_OCTAVE).floor() as i64;
            self.lo = (q as f64 / BANK_RATIOS_PER_OCTAVE).exp2();
            self.hi = ((q + 1) as f64 / BANK_RATIOS_PER_OCTAVE).exp2();
            self.bank = banks.get(kernel, q);
        }
        for (x, out) in xs.iter().zip(outs.iter_mut()) {
            let v = self.bank.as_ref().and_then(|b| b.eval(isa, x, u));
            out.push(v.unwrap_or_else(|| kernel.eval(x, u, ratio) as f32));
        }
    }
}
