//! The interpolation kernel of [`resample`](super) (a read-only table): a Kaiser-windowed sinc
//! with a variable bandwidth, tabulated once per (half_width, cutoff) and shared by every
//! thread; its direct evaluation ([`exact_kernel`]) builds the table, and the modified Bessel
//! function I₀ the Kaiser windows of the kernel and of the decimation filter.

use super::{ceil_pos, floor_pos, round_pos};

/// Kaiser window shape parameter of the interpolation kernel.
pub(super) const KAISER_BETA: f64 = 8.0;
/// Kernel table entries per unit of the scaled offset (per input sample at full bandwidth).
pub(super) const KERNEL_PHASES: usize = 1024;
/// 1.5·2⁵²: adding it to |v| < 2³¹ rounds v to an integer held in the low mantissa bits.
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;

/// Kaiser-windowed sinc interpolation kernel with a variable bandwidth, tabulated.
///
/// At bandwidth ratio ρ the weight of an input sample at offset d (input samples) from the
/// output position is g(ρ·d), with g(z) = sinc(π·cutoff·z)·w(|z| / half_width) over
/// |z| ≤ half_width and w the Kaiser window less its pedestal, w(r) = (I₀(β√(1−r²)) − 1)/(I₀(β) − 1): the kernel for a slow train is the full-band kernel
/// stretched by 1/ρ. g is tabulated at [`KERNEL_PHASES`] points per unit of z and interpolated
/// linearly, so each tap is one table lookup, one interpolation and two multiply-adds.
pub(super) struct Kernel {
    pub(super) half_width: usize,
    pub(super) cutoff: f64,
    /// g(i / KERNEL_PHASES) for i = 0..=half_width·KERNEL_PHASES, then one guard entry equal to
    /// the last (so that interpolation at the very edge reads in bounds and stays flat).
    table: Vec<f64>,
}

/// Kernels built so far, by (half_width, cutoff bits), shared by every thread: building one
/// costs about half_width·KERNEL_PHASES Bessel evaluations, more than resampling a short signal.
/// A read-only table: an entry is complete when inserted and never changes or goes away.
type KernelCache = std::sync::Mutex<Vec<(usize, u64, std::sync::Arc<Kernel>)>>;
static KERNELS: KernelCache = std::sync::Mutex::new(Vec::new());

impl Kernel {
    /// The kernel for these options, built on first use and then shared.
    pub(super) fn cached(half_width: usize, cutoff: f64) -> std::sync::Arc<Kernel> {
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

    pub(super) fn new(half_width: usize, cutoff: f64) -> Self {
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
    pub(super) fn at_phase(&self, pos: f64) -> f64 {
        let table = &self.table[..];
        let edge = table.len() - 2;
        let t = (pos - 0.5) + ROUND_MAGIC;
        let i = ((t.to_bits() as u32) as usize).min(edge);
        let f = pos - (t - ROUND_MAGIC);
        let a = table[i];
        a + f * (table[i + 1] - a)
    }

    /// Value at fractional sample index `u` ≥ 0 with the pass band scaled by `ratio` ∈ (0, 1].
    pub(super) fn eval<T: Copy + Into<f64>>(&self, x: &[T], u: f64, ratio: f64) -> f64 {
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

/// The kernel g(z) at scaled offset `z`, computed directly: sinc(π·cutoff·z) times the pedestal-free Kaiser
/// window w(|z| / half_width), zero beyond the window.
pub(super) fn exact_kernel(z: f64, half_width: usize, cutoff: f64) -> f64 {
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

/// Modified Bessel function of the first kind, order 0 (power series; fine for |x| ≤ 20).
pub(super) fn bessel_i0(x: f64) -> f64 {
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
