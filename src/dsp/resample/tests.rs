//! Unit tests of [`resample`](super): the track curve against scipy, the grid inversion and its
//! error bound, the kernel table, banks and decimation against their direct definitions,
//! passband and alias rejection, error values, and signals resampled together.

use super::bank::{Bank, BANK_RATIOS_PER_OCTAVE};
use super::grid::HermiteInverse;
use super::kernel::exact_kernel;
use super::track::pchip_slopes;
use super::*;
#[cfg(target_arch = "x86_64")]
use crate::dsp::simd::Avx2Fma;
use crate::dsp::simd::Portable;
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
        let out = resample_to_distance(&x, 0.0, fs, &track, &ResampleOptions::default()).unwrap();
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
    let rms =
        (inner.iter().map(|&v| (v as f64) * (v as f64)).sum::<f64>() / inner.len() as f64).sqrt();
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
        worst =
            worst.max((out.values[k] as f64 - (std::f64::consts::TAU * f_pass * t).sin()).abs());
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
        let (mut worst_direct, mut worst_exact, mut sq_direct, mut sq) = (0.0f64, 0.0f64, 0.0, 0.0);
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
                let fast = bank.eval(Portable, &x32, u).expect("interior");
                let exact = exact_eval(&x, u, ratio, half_width, 0.9);
                worst = worst.max((fast as f64 - exact).abs());
                #[cfg(target_arch = "x86_64")]
                if let Some(avx2) = Avx2Fma::detect() {
                    let avx = bank.eval(avx2, &x32, u).expect("interior");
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
                let one: Vec<f32> = us
                    .iter()
                    .map(|&u| bank.eval(Portable, &x, u).unwrap())
                    .collect();
                let eight = bank.eval8(Portable, &x, &us).unwrap();
                assert_eq!(
                    one.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    eight.map(f32::to_bits)
                );
                #[cfg(target_arch = "x86_64")]
                if let Some(avx2) = Avx2Fma::detect() {
                    let one: Vec<u32> = us
                        .iter()
                        .map(|&u| bank.eval(avx2, &x, u).unwrap().to_bits())
                        .collect();
                    let eight = bank.eval8(avx2, &x, &us).unwrap();
                    assert_eq!(one, eight.map(f32::to_bits));
                }
            }
            let mut us = [1000.0; 8];
            us[5] = 0.5; // too close to the start for the row
            assert!(bank.eval8(Portable, &x, &us).is_none());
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

/// One resampler reused (its work buffers, handed-back outputs and banks carried from call to
/// call, more banks than it keeps, so some are evicted and rebuilt) gives bit for bit what a
/// fresh one gives, call after call, on the direct and the decimated path.
#[test]
fn a_reused_resampler_gives_what_a_fresh_one_gives() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(31);
    let fs = 20480.0;
    let n = 20480 + 13;
    let x: Vec<f32> = (0..n).map(|_| rng.gen_range(-1.0..1.0)).collect();
    let mut reused = Resampler::new();
    for (k, (v0, v1)) in [(30.0, 10.0), (3.0, 2.0), (12.0, 25.0), (30.0, 10.0)]
        .into_iter()
        .enumerate()
    {
        let t_end = n as f64 / fs;
        let a = (v1 - v0) / t_end;
        let track: Vec<TrackPoint> = (0..=40)
            .map(|i| {
                let t = i as f64 * t_end / 40.0;
                TrackPoint {
                    time_s: t,
                    chainage_m: v0 * t + 0.5 * a * t * t,
                }
            })
            .collect();
        let o = ResampleOptions {
            half_width: 6 + 2 * (k % 2),
            ..Default::default()
        };
        let fresh = resample_to_distance(&x, 0.0, fs, &track, &o).unwrap();
        let again = reused.resample(&x, 0.0, fs, &track, &o).unwrap();
        assert_eq!(fresh.x0_m, again.x0_m);
        assert!(
            fresh.values.len() == again.values.len()
                && fresh
                    .values
                    .iter()
                    .zip(&again.values)
                    .all(|(a, b)| a.to_bits() == b.to_bits()),
            "call {k}: the reused resampler differs"
        );
        reused.recycle_values(again.values);
    }
}
