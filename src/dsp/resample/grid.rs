//! The grid of [`resample`](super) (a transform step): the time of every chainage grid point
//! per track interval — the inverse-Hermite guess of the interval's cubic, proven by an a-priori
//! bound or followed by one Newton step, vectorised over the interval's points — and the grid
//! points as the kernel sees them (fractional sample index, bandwidth ratio).

use super::track::TrackCurve;
use super::MIN_BANDWIDTH_RATIO;
use crate::dsp::simd::{self, Isa, Routine};

/// The grid points as the kernel sees them: point i's fractional index into the (possibly
/// decimated) signal, (t_i − t0)·rate, and its bandwidth ratio, the local output rate
/// 1/Δt_i over the input rate fs (clamped to [`MIN_BANDWIDTH_RATIO`], 1], ratio 1 for a step
/// ≤ 0), times the decimation factor and at most 1. Δt_i is the central difference of the
/// grid times (one-sided at the ends).
pub(super) struct GridPoints<'a> {
    pub(super) times: &'a [f64],
    pub(super) t0_s: f64,
    /// Sample rate of the signal the kernel runs on (fs / factor).
    pub(super) rate: f64,
    /// Input sample rate fs.
    pub(super) sample_rate_hz: f64,
    /// Decimation factor applied before the kernel (1 for none).
    pub(super) factor: f64,
}

impl GridPoints<'_> {
    pub(super) fn len(&self) -> usize {
        self.times.len()
    }

    #[inline(always)]
    pub(super) fn dt(&self, i: usize) -> f64 {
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
    pub(super) fn dt_min(&self) -> f64 {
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
    pub(super) fn ratio_of(&self, dt: f64) -> f64 {
        if dt > 0.0 {
            (1.0 / (self.sample_rate_hz * dt)).clamp(MIN_BANDWIDTH_RATIO, 1.0)
        } else {
            1.0
        }
    }

    /// (fractional sample index, bandwidth ratio) of point i.
    #[inline(always)]
    pub(super) fn at(&self, i: usize) -> (f64, f64) {
        (
            (self.times[i] - self.t0_s) * self.rate,
            (self.ratio_of(self.dt(i)) * self.factor).min(1.0),
        )
    }

    /// [`at`](Self::at) for the eight interior points i … i + 7 (1 ≤ i, i + 8 < len), the
    /// same values, in straight-line code the compiler vectorises.
    #[inline(always)]
    pub(super) fn block8(&self, i: usize) -> ([f64; 8], [f64; 8]) {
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

/// Grid points k_first + k steps of `dx`, clamped to [x_lo, x_hi], k = 0, 1, …
pub(super) struct Run {
    pub(super) k_first: f64,
    pub(super) dx: f64,
    pub(super) x_lo: f64,
    pub(super) x_hi: f64,
}

impl Run {
    /// Chainage of point k.
    #[inline(always)]
    pub(super) fn x(&self, k: usize) -> f64 {
        ((self.k_first + k as f64) * self.dx)
            .max(self.x_lo)
            .min(self.x_hi)
    }
}

/// The fast inverse of one track interval's Hermite cubic c(s) − c0 = ((p3·s + p2)·s + p1)·s
/// (end slopes m0, m1 > 0 in chainage per interval, rise dc): a guess from the inverse Hermite
/// cubic (through (0, 0) and (1, 1) in r = rel/dc with the inverse end slopes dc/m), then one
/// Newton step, without branches.
pub(super) struct HermiteInverse {
    pub(super) p: [f64; 3],
    b: [f64; 3],
}

impl HermiteInverse {
    #[inline(always)]
    pub(super) fn new(dc: f64, m0: f64, m1: f64) -> Self {
        let (g0, g1) = (dc / m0, dc / m1);
        HermiteInverse {
            p: [m0, 3.0 * dc - 2.0 * m0 - m1, m0 + m1 - 2.0 * dc],
            b: [g0, 3.0 - 2.0 * g0 - g1, g0 + g1 - 2.0],
        }
    }

    /// The guess alone, s = H(r): the inverse Hermite cubic at r = rel/dc.
    #[inline(always)]
    pub(super) fn guess(&self, r: f64) -> f64 {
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
    pub(super) fn error_bound(&self, dc: f64, inv_dc: f64) -> f64 {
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
    pub(super) fn solve(&self, r: f64, rel: f64, tol: f64) -> (f64, bool) {
        let [p1, p2, p3] = self.p;
        let guess = self.guess(r);
        let f = ((p3 * guess + p2) * guess + p1) * guess - rel;
        let df = (3.0 * p3 * guess + 2.0 * p2) * guess + p1;
        let fast = guess - f / df;
        let res = ((p3 * fast + p2) * fast + p1) * fast - rel;
        (fast, (0.0..=1.0).contains(&fast) && res.abs() <= tol)
    }
}

impl TrackCurve {
    /// Times of the grid points x_i = k_first + i grid steps (clamped to `x_range`),
    /// i = 0 … n_out − 1, appended to `times` clamped to `t_range`: the values of
    /// [`invert`](Self::invert) point by point, within its tolerance. Per track interval, the
    /// fast path (the inverse-Hermite guess, proven by the bound or followed by one Newton
    /// step) runs over all the interval's grid points with the interval's constants hoisted
    /// and no early exit, so the loop vectorises; only if a point misses the tolerance is the
    /// interval redone point by point.
    pub(super) fn invert_grid(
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
        simd::with_avx2_fma(InvertRun {
            curve: self,
            j,
            run,
            t_range,
            out,
        })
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
}

/// The arguments of [`TrackCurve::invert_run`], as the routine compiled per instruction set.
struct InvertRun<'a> {
    curve: &'a TrackCurve,
    j: usize,
    run: &'a Run,
    t_range: (f64, f64),
    out: &'a mut [f64],
}

impl Routine for InvertRun<'_> {
    type Output = bool;

    #[inline(always)]
    fn run<I: Isa>(self, _isa: I) -> bool {
        self.curve
            .invert_run_portable(self.j, self.run, self.t_range, self.out)
    }
}
