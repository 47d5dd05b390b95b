//! The only unsafe code of [`dsp`](super): the x86-64 AVX2/FMA paths, chosen at run time.
//!
//! Two things live here. (1) The dispatch to code compiled for AVX2 (and FMA): a [`Routine`]
//! (a loop of `dsp` written once, generic over the instruction set [`Isa`]) is run by
//! [`with_avx2_fma`] or [`with_avx2`] inside a function compiled for those features where the
//! processor has them (detected at run time, cached by std), else as portable code; the
//! routine's `run` is `#[inline(always)]`, so its whole body is compiled for the features.
//! (2) The polyphase bank's inner products ([`Isa::lerp_dot`], [`Isa::args8`],
//! [`Isa::lerp_dot8`]) portable ([`Portable`]) and with AVX2/FMA intrinsics ([`Avx2Fma`]),
//! the same values bit for bit.
//!
//! Everything outside is safe to call: an [`Avx2Fma`] value exists only where the processor has
//! the features (its only maker is [`Avx2Fma::detect`]), a [`BankRows`] only of the shape it
//! claims (checked when made), and an [`Args8`] only as made by [`Isa::args8`] for a bank,
//! whose offsets [`Isa::lerp_dot8`] relies on (the signal's length checked). Pure arithmetic:
//! no I/O, no state.

use super::resample::{floor_pos, BANK_PHASES};

/// True where the processor has AVX2 and FMA (run-time detection, cached by std): the
/// condition under which `dsp` calls its functions compiled for them.
#[cfg(target_arch = "x86_64")]
#[inline]
fn avx2_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

/// A loop of `dsp` with one body for every instruction set: [`run`](Self::run) must be
/// `#[inline(always)]` so that it is compiled into the feature-enabled caller.
pub(super) trait Routine {
    type Output;
    /// The body, with the instruction set it is compiled for (a proof of the processor's
    /// features, for the [`Isa`] operations).
    fn run<I: Isa>(self, isa: I) -> Self::Output;
}

/// Runs `r` compiled for AVX2 and FMA where the processor has them (with [`Avx2Fma`]), else
/// portable (with [`Portable`]).
#[inline(always)]
pub(super) fn with_avx2_fma<R: Routine>(r: R) -> R::Output {
    #[cfg(target_arch = "x86_64")]
    if let Some(isa) = Avx2Fma::detect() {
        // SAFETY: the processor supports the features the function is compiled for (the
        // token exists only then).
        return unsafe { run_avx2_fma(r, isa) };
    }
    r.run(Portable)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_avx2_fma<R: Routine>(r: R, isa: Avx2Fma) -> R::Output {
    r.run(isa)
}

/// Runs `r` compiled for AVX2 where the processor has it, else portable; with [`Portable`]
/// either way (no FMA intrinsics: the arithmetic is the same on both paths).
#[inline(always)]
pub(super) fn with_avx2<R: Routine>(r: R) -> R::Output {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the processor supports the feature the function is compiled for (checked
        // just above).
        return unsafe { run_avx2(r) };
    }
    r.run(Portable)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn run_avx2<R: Routine>(r: R) -> R::Output {
    r.run(Portable)
}

/// A polyphase bank's weights: (`BANK_PHASES` + 1) rows of `len` taps (a multiple of 8), row
/// p for an output at fraction p / `BANK_PHASES` past an input sample, `left` taps before it;
/// the shape is checked when made, so the inner products rely on it unchecked.
pub(in crate::dsp) struct BankRows {
    left: usize,
    len: usize,
    rows: Vec<f32>,
}

impl BankRows {
    /// The bank of these rows. Panics unless `len` is a multiple of 8 and `rows` holds
    /// `BANK_PHASES` + 1 rows of `len` taps.
    pub(in crate::dsp) fn new(left: usize, len: usize, rows: Vec<f32>) -> BankRows {
        assert!(
            len.is_multiple_of(8) && rows.len() == (BANK_PHASES + 1) * len,
            "bank rows: {} weights in rows of {len}",
            rows.len()
        );
        BankRows { left, len, rows }
    }

    /// Taps before ⌊u⌋ in a row.
    #[inline(always)]
    pub(in crate::dsp) fn left(&self) -> usize {
        self.left
    }

    /// Taps per row, a multiple of 8.
    #[inline(always)]
    pub(in crate::dsp) fn taps(&self) -> usize {
        self.len
    }

    /// All rows, one after the other.
    #[inline(always)]
    pub(in crate::dsp) fn rows(&self) -> &[f32] {
        &self.rows
    }
}

/// Eight outputs' first row offsets into a bank's rows (the second row follows it), first
/// sample indices and fractions, for that bank and a signal of `x_len` samples; every row and
/// sample range checked to lie inside when made ([`Isa::args8`], the only maker).
pub(super) struct Args8<'b> {
    rows: [usize; 8],
    starts: [usize; 8],
    f: [f32; 8],
    bank: &'b BankRows,
    x_len: usize,
}

/// An instruction set, and the polyphase bank's inner products in it ([`BankRows`]).
pub(super) trait Isa: Copy {
    /// Σ a[i]·x[i] + f·(Σ b[i]·x[i] − Σ a[i]·x[i]) in single precision over slices of one
    /// length, a multiple of 8 (see [`lerp_dot_portable`]; the same value on every path).
    fn lerp_dot(self, a: &[f32], b: &[f32], x: &[f32], f: f32) -> f32;

    /// For eight fractional sample indices `us`, the rows (⌊phase⌋ of the fraction, at most
    /// `BANK_PHASES` − 1), first samples (`left` taps before ⌊u⌋) and fractions of the
    /// outputs of `bank` over a signal of `x_len` samples; `None` if any row would overhang an
    /// end of the signal.
    #[inline(always)]
    fn args8<'b>(self, bank: &'b BankRows, x_len: usize, us: &[f64; 8]) -> Option<Args8<'b>> {
        args8_portable(bank, x_len, us)
    }

    /// Eight [`lerp_dot`](Self::lerp_dot)s of the bank of `args` over `x` (a signal of the
    /// length `args` was made for), each rounded exactly as one alone.
    #[inline(always)]
    fn lerp_dot8(self, x: &[f32], args: &Args8<'_>) -> [f32; 8] {
        let (rows, n) = (&args.bank.rows[..], args.bank.len);
        std::array::from_fn(|k| {
            let (r, s) = (args.rows[k], args.starts[k]);
            self.lerp_dot(
                &rows[r..r + n],
                &rows[r + n..r + 2 * n],
                &x[s..s + n],
                args.f[k],
            )
        })
    }
}

/// Portable code (what the compiler makes of it for the features it compiles for).
#[derive(Debug, Clone, Copy)]
pub(super) struct Portable;

impl Isa for Portable {
    #[inline(always)]
    fn lerp_dot(self, a: &[f32], b: &[f32], x: &[f32], f: f32) -> f32 {
        lerp_dot_portable(a, b, x, f)
    }
}

/// AVX2 and FMA intrinsics; a value exists only where the processor has them
/// ([`detect`](Self::detect)). Inlined into [`run_avx2_fma`] (compiled for them).
#[cfg(target_arch = "x86_64")]
#[derive(Debug, Clone, Copy)]
pub(super) struct Avx2Fma {
    _proof: (),
}

#[cfg(target_arch = "x86_64")]
impl Avx2Fma {
    /// The token, where the processor has AVX2 and FMA.
    #[inline]
    pub(super) fn detect() -> Option<Avx2Fma> {
        avx2_fma().then_some(Avx2Fma { _proof: () })
    }
}

#[cfg(target_arch = "x86_64")]
impl Isa for Avx2Fma {
    #[inline(always)]
    fn lerp_dot(self, a: &[f32], b: &[f32], x: &[f32], f: f32) -> f32 {
        use std::arch::x86_64::*;
        let n = a.len();
        assert!(n.is_multiple_of(8) && b.len() == n && x.len() == n);
        // SAFETY: the processor has AVX2 and FMA (`self` exists only then); every load reads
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

    /// [`args8_portable`] four positions per instruction: the same truncations,
    /// differences and products (no fused operations), so the same values; positions outside
    /// [0, 2³¹) go the portable way.
    #[inline(always)]
    fn args8<'b>(self, bank: &'b BankRows, x_len: usize, us: &[f64; 8]) -> Option<Args8<'b>> {
        let (left, len) = (bank.left, bank.len);
        use std::arch::x86_64::*;
        // SAFETY: the processor has AVX2 and FMA (`self` exists only then); the loads and stores are of 4 f64, 4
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
                return args8_portable(bank, x_len, us);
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
                bank,
                x_len,
            };
            for k in 0..8 {
                // Non-negative (checked above).
                let start = (j0[k] as usize).checked_sub(left)?;
                if start + len > x_len {
                    return None;
                }
                a.starts[k] = start;
                a.rows[k] = p[k] as usize * len;
            }
            Some(a)
        }
    }

    /// The eight lane vectors as in `lerp_dot`, then one transposed reduction that adds, for
    /// every output, the same pairs in the same order as `lerp_dot`'s horizontal sum
    /// ((l₀+l₄ + l₂+l₆) + (l₁+l₅ + l₃+l₇)), so each value is bit-identical to `lerp_dot`'s;
    /// the eight independent chains and the shared reduction are what make it faster.
    #[inline(always)]
    fn lerp_dot8(self, x: &[f32], args: &Args8<'_>) -> [f32; 8] {
        use std::arch::x86_64::*;
        let (rows, n) = (&args.bank.rows[..], args.bank.len);
        assert!(
            x.len() >= args.x_len,
            "a signal of the length `args` was made for"
        );
        // SAFETY: the processor has AVX2 and FMA (`self` exists only then); every row offset
        // r and start s come from `args8` (the only maker of `Args8`) for this bank (rows of
        // n taps, n a multiple of 8, (BANK_PHASES + 1)·n weights: checked by `BankRows::new`)
        // and a signal of x_len samples, so r + 2n ≤ (BANK_PHASES + 1)·n = rows.len()
        // (r = p·n, p ≤ BANK_PHASES − 1) and s + n ≤ x_len ≤ x.len() (asserted above);
        // every load reads 8 floats at i < n.
        unsafe {
            let mut v = [_mm256_setzero_ps(); 8];
            for (k, vk) in v.iter_mut().enumerate() {
                let a = rows.as_ptr().add(args.rows[k]);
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

/// [`Isa::args8`] portable: per position ⌊u⌋, its row start and its phase row and fraction.
#[inline(always)]
fn args8_portable<'b>(bank: &'b BankRows, x_len: usize, us: &[f64; 8]) -> Option<Args8<'b>> {
    let (left, len) = (bank.left, bank.len);
    let mut a = Args8 {
        rows: [0; 8],
        starts: [0; 8],
        f: [0.0; 8],
        bank,
        x_len,
    };
    for (k, &u) in us.iter().enumerate() {
        let j0 = floor_pos(u);
        let start = j0.checked_sub(left)?;
        if start.checked_add(len)? > x_len {
            return None;
        }
        let phase = (u - j0 as f64) * BANK_PHASES as f64;
        let p = floor_pos(phase).min(BANK_PHASES - 1);
        a.rows[k] = p * len;
        a.starts[k] = start;
        a.f[k] = (phase - p as f64) as f32;
    }
    Some(a)
}

/// Σ a[i]·x[i] + f·(Σ b[i]·x[i] − Σ a[i]·x[i]) in single precision over slices whose length
/// is a multiple of 8: eight partial sums of each product, interpolated lane by lane before
/// the one horizontal sum (vectorisable; the same value up to rounding).
#[inline(always)]
fn lerp_dot_portable(a: &[f32], b: &[f32], x: &[f32], f: f32) -> f32 {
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
