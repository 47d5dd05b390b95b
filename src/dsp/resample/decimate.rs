//! Decimation before the kernel (a transform step of [`resample`](super)): for grid points all
//! slower than half the input rate, the signal is low-passed and decimated by an integer
//! factor first, so that the kernel's support shrinks by that factor.

use super::empty_with_capacity;
use super::kernel::{bessel_i0, KAISER_BETA};
use crate::dsp::simd::{self, Isa, Routine};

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
pub(super) struct Decimator {
    pub(super) factor: usize,
    /// Symmetric taps, odd length, centred on the output sample (single precision, see
    /// [`dot`]).
    pub(super) taps: Vec<f32>,
}

impl Decimator {
    /// The largest factor ≥ 2 whose filter keeps a transition band of at least
    /// [`MIN_DECIMATION_TRANSITION`]; `None` when no factor ≥ 2 qualifies.
    pub(super) fn plan(ratio_max: f64, half_width: usize, cutoff: f64) -> Option<Decimator> {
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
    /// [`interpolate`](super::bank::interpolate) is ([`simd::with_avx2_fma`]).
    pub(super) fn apply(&self, x: &[f32], y: &mut Vec<f32>, phases: &mut Vec<f32>) {
        simd::with_avx2_fma(Apply {
            dec: self,
            x,
            y,
            phases,
        });
    }

    #[inline(always)]
    pub(super) fn apply_portable(&self, x: &[f32], y: &mut Vec<f32>, phases: &mut Vec<f32>) {
        let n = x.len();
        let f = self.factor;
        let taps = &self.taps[..];
        let half = taps.len() / 2;
        let n_dec = (n - 1) / f + 1;
        empty_with_capacity(y, n_dec);
        y.resize(n_dec, 0.0);
        // From here on slices: their bounds stay in registers (through the `Vec`s, which
        // reach this loop inside a routine's argument struct, every access reloaded them).
        let y = &mut y[..];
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
        let phases = &mut phases[..];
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

/// The arguments of [`Decimator::apply`], as the routine compiled per instruction set.
struct Apply<'a> {
    dec: &'a Decimator,
    x: &'a [f32],
    y: &'a mut Vec<f32>,
    phases: &'a mut Vec<f32>,
}

impl Routine for Apply<'_> {
    type Output = ();

    #[inline(always)]
    fn run<I: Isa>(self, _isa: I) {
        self.dec.apply_portable(self.x, self.y, self.phases);
    }
}

/// Decimated outputs computed together (four AVX registers of eight).
const DECIMATION_BLOCK: usize = 32;
/// Decimated outputs per block of the polyphase buffer (a multiple of [`DECIMATION_BLOCK`]).
const DECIMATION_SPAN: usize = 2048;

/// Σ a[i]·b[i] over equal-length slices in single precision, with eight independent partial
/// sums (vectorisable: eight lanes per instruction inside [`Decimator::apply`] where it is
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
