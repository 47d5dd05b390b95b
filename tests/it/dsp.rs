//! `corrmon::dsp` against independent oracles: scipy golden vectors (tests/data/welch, made by
//! scripts/gen_welch_golden.py), Parseval's identity, closed-form sinusoid powers and roughness
//! levels, and synthetic signals whose spectral lines are known by construction.

use std::f64::consts::{PI, TAU};

use corrmon::dsp::{
    find_peaks, prominence_at, resample_to_distance, roughness_excess_db, roughness_levels,
    DspError, Peak, PeakOptions, Psd, ResampleOptions, TrackInterp, TrackPoint, WelchOptions,
    WelchPlanner, ONE_THIRD_OCTAVE_CENTRES_CM,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

// ---------------------------------------------------------------- helpers

fn noise(seed: u64, sigma: f64, n: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let normal = Normal::new(0.0, sigma).expect("valid sigma");
    (0..n).map(|_| normal.sample(&mut rng)).collect()
}

fn sine(amplitude: f64, freq: f64, fs: f64, phase: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| amplitude * (TAU * freq * i as f64 / fs + phase).sin())
        .collect()
}

fn add(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x + y).collect()
}

fn welch<T: Copy + Into<f64>>(x: &[T], fs: f64, segment_len: usize) -> Psd {
    WelchPlanner::new()
        .psd(
            x,
            fs,
            &WelchOptions {
                segment_len,
                overlap: segment_len / 2,
            },
        )
        .expect("welch of a long enough finite signal")
}

/// Fraction of the spectrum's power (bins ≥ 1) within ±`half` bins of its maximum in `band`.
fn concentration(psd: &Psd, band: (f64, f64), half: usize) -> f64 {
    let lo = (band.0 / psd.bin_width).ceil() as usize;
    let hi = (band.1 / psd.bin_width).floor() as usize;
    let k = (lo..=hi)
        .max_by(|&a, &b| psd.values[a].total_cmp(&psd.values[b]))
        .expect("non-empty band");
    let near: f64 = psd.values[k - half..=k + half].iter().sum();
    let total: f64 = psd.values[1..].iter().sum();
    near / total
}

fn opts(band: (f64, f64)) -> PeakOptions {
    PeakOptions {
        band,
        baseline_octaves: 0.5,
        min_prominence_db: 6.0,
        max_peaks: 8,
    }
}

// ---------------------------------------------------------------- Welch vs scipy

#[derive(serde::Deserialize)]
struct Golden {
    name: String,
    sample_rate: f64,
    segment_len: usize,
    overlap: usize,
    n_segments: usize,
    input_scale: f64,
    input_codes: Vec<i64>,
    bin_width: f64,
    psd: Vec<f64>,
}

#[test]
fn welch_matches_scipy_golden_vectors() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/welch");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("tests/data/welch exists")
        .map(|e| e.expect("dir entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .collect();
    files.sort();
    assert!(
        files.len() >= 5,
        "expected at least 5 golden cases in {dir:?}"
    );
    let mut planner = WelchPlanner::new();
    for path in files {
        let text = std::fs::read_to_string(&path).expect("readable golden file");
        let g: Golden = serde_json::from_str(&text).expect("valid golden JSON");
        let x: Vec<f64> = g
            .input_codes
            .iter()
            .map(|&c| c as f64 * g.input_scale)
            .collect();
        let o = WelchOptions {
            segment_len: g.segment_len,
            overlap: g.overlap,
        };
        assert_eq!(o.n_segments(x.len()), g.n_segments, "{}", g.name);
        let psd = planner
            .psd(&x, g.sample_rate, &o)
            .expect("golden input is valid");
        assert_eq!(psd.values.len(), g.psd.len(), "{}: bin count", g.name);
        assert!(
            (psd.bin_width - g.bin_width).abs() <= 1e-12 * g.bin_width,
            "{}",
            g.name
        );
        let mut worst: f64 = 0.0;
        for (k, (a, b)) in psd.values.iter().zip(&g.psd).enumerate() {
            let rel = (a - b).abs() / b.abs();
            assert!(
                rel <= 1e-6,
                "{}: bin {k}: {a} vs scipy {b} (rel {rel:e})",
                g.name
            );
            worst = worst.max(rel);
        }
        // The f32 path agrees too where the codes are exactly representable in f32.
        let x32: Vec<f32> = x.iter().map(|&v| v as f32).collect();
        let psd32 = planner.psd(&x32, g.sample_rate, &o).expect("valid");
        for (a, b) in psd32.values.iter().zip(&g.psd) {
            assert!((a - b).abs() <= 1e-6 * b.abs(), "{}: f32 path", g.name);
        }
        eprintln!("{}: worst relative deviation from scipy {worst:e}", g.name);
    }
}

/// Parseval: the integral of the one-sided density equals, exactly, the mean over segments of
/// Σ w²(x − mean)² / Σ w²; for white noise of variance σ² that is σ² within sampling error.
#[test]
fn parseval_white_noise() {
    let (fs, n, seg, overlap) = (1000.0, 50_000, 1024, 512);
    let sigma = 1.7;
    let x: Vec<f64> = noise(11, sigma, n).iter().map(|v| v + 3.0).collect();
    let psd = WelchPlanner::new()
        .psd(
            &x,
            fs,
            &WelchOptions {
                segment_len: seg,
                overlap,
            },
        )
        .expect("valid");
    let w: Vec<f64> = (0..seg)
        .map(|j| (PI * j as f64 / seg as f64).sin().powi(2))
        .collect();
    let w2: f64 = w.iter().map(|v| v * v).sum();
    let n_seg = (n - overlap) / (seg - overlap);
    let mut identity = 0.0;
    for s in 0..n_seg {
        let part = &x[s * (seg - overlap)..s * (seg - overlap) + seg];
        let m = part.iter().sum::<f64>() / seg as f64;
        identity += part
            .iter()
            .zip(&w)
            .map(|(v, w)| (w * (v - m)).powi(2))
            .sum::<f64>()
            / w2;
    }
    identity /= n_seg as f64;
    let total = psd.total_power();
    assert!(
        (total - identity).abs() <= 1e-10 * identity,
        "{total} vs {identity}"
    );
    // Sampling error of a variance over ~50k samples (Hann-weighted): ~1 %; allow 4 sigma.
    assert!(
        (total / (sigma * sigma) - 1.0).abs() < 0.04,
        "{total} vs {}",
        sigma * sigma
    );
}

/// A sine of amplitude A carries A²/2 in the few bins around its peak, on or between bins.
#[test]
fn sine_amplitude_gives_power_a2_over_2() {
    let (fs, seg) = (20480.0, 4096);
    let bin = fs / seg as f64;
    for (a, k_frac) in [(2.5, 300.0), (0.7, 511.5), (1.3, 1200.27)] {
        let f = k_frac * bin;
        let x = add(&sine(a, f, fs, 0.3, 20 * seg), &noise(5, 1e-3, 20 * seg));
        let psd = welch(&x, fs, seg);
        let p = psd.band_power(f - 6.0 * bin, f + 6.0 * bin);
        let want = a * a / 2.0;
        assert!(
            (p / want - 1.0).abs() < 0.005,
            "A {a}, f {f}: {p} vs {want}"
        );
    }
}

// ---------------------------------------------------------------- distance resampling

/// Braking from 20 to 10 m/s over 5 s: x(t) = 10 + 20 t − t².
fn braking_chainage(t: f64) -> f64 {
    10.0 + 20.0 * t - t * t
}

fn braking_track(interp_rate_hz: f64) -> Vec<TrackPoint> {
    let n = (5.4 * interp_rate_hz).round() as usize;
    (0..=n)
        .map(|i| {
            let t = -0.2 + i as f64 / interp_rate_hz;
            TrackPoint {
                time_s: t,
                chainage_m: braking_chainage(t),
            }
        })
        .collect()
}

const FS: f64 = 20480.0;
const N_BRAKING: usize = 5 * 20480;

#[test]
fn spatial_sinusoid_is_sharp_in_distance_and_smeared_in_time() {
    let wavelength = 0.05;
    let roughness_like: Vec<f64> = (0..N_BRAKING)
        .map(|i| (TAU * braking_chainage(i as f64 / FS) / wavelength).sin())
        .collect();
    let x = add(&roughness_like, &noise(21, 0.01, N_BRAKING));
    for interp in [TrackInterp::MonotoneCubic, TrackInterp::Linear] {
        let o = ResampleOptions {
            dx_m: 0.001,
            track_interp: interp,
            ..Default::default()
        };
        let d = resample_to_distance(&x, 0.0, FS, &braking_track(50.0), &o).expect("valid");
        // Chainage 10 .. 85 m.
        assert!(
            (d.x0_m - 10.0).abs() < 1e-9 && d.values.len() == 75_000,
            "{interp:?}"
        );
        let psd_x = welch(&d.values, d.samples_per_m(), 8192);
        let peaks = find_peaks(&psd_x, &opts((5.0, 100.0)));
        let top = peaks.first().expect("a peak in the distance domain");
        assert!(
            (top.x * wavelength - 1.0).abs() < 0.005,
            "{interp:?}: peak at {} /m",
            top.x
        );
        assert!(top.prominence_db > 30.0, "{interp:?}: {top:?}");
        eprintln!(
            "{interp:?}: distance peak at {:.4} /m (rel err {:.2e}), prominence {:.1} dB",
            top.x,
            top.x * wavelength - 1.0,
            top.prominence_db
        );
        assert!(concentration(&psd_x, (5.0, 100.0), 3) > 0.95);
    }
    // Time domain: the line is spread over 200..400 Hz.
    let psd_t = welch(&x, FS, 8192);
    assert!(concentration(&psd_t, (100.0, 600.0), 3) < 0.1);
    let any_maximum = PeakOptions {
        min_prominence_db: f64::NEG_INFINITY,
        ..opts((100.0, 600.0))
    };
    let best_time = find_peaks(&psd_t, &any_maximum)[0].prominence_db;
    assert!(best_time < 6.0, "time-domain prominence {best_time} dB");
    eprintln!("time-domain best prominence {best_time:.2} dB");
}

#[test]
fn fixed_frequency_sinusoid_is_smeared_in_distance() {
    let x = add(
        &sine(1.0, 300.0, FS, 0.0, N_BRAKING),
        &noise(22, 0.01, N_BRAKING),
    );
    let psd_t = welch(&x, FS, 8192);
    let pt = prominence_at(&psd_t, 300.0, &opts((0.0, 1e4))).expect("in range");
    assert!(pt > 30.0, "time-domain prominence {pt}");
    assert!(concentration(&psd_t, (100.0, 600.0), 3) > 0.95);

    let d = resample_to_distance(
        &x,
        0.0,
        FS,
        &braking_track(50.0),
        &ResampleOptions::default(),
    )
    .expect("valid");
    let psd_x = welch(&d.values, d.samples_per_m(), 8192);
    // 300 Hz maps to 15 /m at 20 m/s .. 30 /m at 10 m/s.
    // The line spends the most distance near 15 /m (at high speed the wavenumber changes
    // slowest per metre), so some power stays near there; still far from the > 95 % above.
    assert!(concentration(&psd_x, (10.0, 40.0), 3) < 0.25);
    let best = find_peaks(&psd_x, &opts((10.0, 40.0)))
        .first()
        .map_or(f64::NEG_INFINITY, |p| p.prominence_db);
    assert!(best < pt - 20.0, "distance prominence {best} vs time {pt}");
}

#[test]
fn resample_rejects_bad_tracks() {
    let x = vec![0.0f64; 2048];
    let p = |t, c| TrackPoint {
        time_s: t,
        chainage_m: c,
    };
    let o = ResampleOptions::default();
    assert_eq!(
        resample_to_distance(&x, 0.0, FS, &[p(0.0, 0.0), p(0.1, 1.0), p(0.2, 0.5)], &o),
        Err(DspError::NonMonotonic {
            what: "position track chainage",
            index: 2
        })
    );
    assert!(matches!(
        resample_to_distance(&x, 0.0, FS, &[p(0.0, 0.0)], &o),
        Err(DspError::TooShort { needed: 2, .. })
    ));
    let mut bad = x.clone();
    bad[100] = f64::INFINITY;
    assert_eq!(
        resample_to_distance(&bad, 0.0, FS, &[p(0.0, 0.0), p(0.1, 1.0)], &o),
        Err(DspError::NonFinite {
            what: "resample signal",
            index: 100
        })
    );
}

// ---------------------------------------------------------------- peaks

#[test]
fn sinusoid_frequency_recovered_within_a_tenth_of_a_bin() {
    let seg = 4096;
    let bin = FS / seg as f64;
    for (i, offset) in [0.0, 0.25, 0.5, 0.8].into_iter().enumerate() {
        let f = (246.0 + offset) * bin;
        let x = add(
            &sine(0.5, f, FS, 1.0, 30 * seg),
            &noise(30 + i as u64, 0.2, 30 * seg),
        );
        let psd = welch(&x, FS, seg);
        let peaks = find_peaks(&psd, &opts((100.0, 5000.0)));
        assert_eq!(peaks.len(), 1, "offset {offset}: {peaks:?}");
        let err_bins = (peaks[0].x - f).abs() / bin;
        assert!(err_bins < 0.1, "offset {offset}: error {err_bins} bins");
        eprintln!("tone at +{offset} bin: location error {err_bins:.4} bins");
    }
}

/// Coloured broadband noise (one-pole low-pass) plus a P2-like resonance: white noise through a
/// 2nd-order low-pass (RBJ biquad) with the given f0 and Q.
fn p2_signal(seed: u64, f0: f64, q: f64, n: usize) -> Vec<f64> {
    let w = noise(seed, 1.0, n);
    let w0 = TAU * f0 / FS;
    let alpha = w0.sin() / (2.0 * q);
    let (b0, b1, b2) = (
        (1.0 - w0.cos()) / 2.0,
        1.0 - w0.cos(),
        (1.0 - w0.cos()) / 2.0,
    );
    let (a0, a1, a2) = (1.0 + alpha, -2.0 * w0.cos(), 1.0 - alpha);
    let (mut x1, mut x2, mut y1, mut y2) = (0.0, 0.0, 0.0, 0.0);
    let mut res = Vec::with_capacity(n);
    for &x0 in &w {
        let y0 = (b0 * x0 + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2) / a0;
        (x2, x1, y2, y1) = (x1, x0, y1, y0);
        res.push(y0);
    }
    let broadband = noise(seed + 1000, 0.05, n);
    let mut lp = 0.0;
    res.iter()
        .zip(&broadband)
        .map(|(r, b)| {
            lp = 0.97 * lp + b;
            r + lp
        })
        .collect()
}

#[test]
fn broad_p2_resonance_is_not_a_peak_but_a_line_is() {
    let seg = 8192;
    let n = 40 * seg;
    for (seed, f0, q) in [(40, 75.0, 1.5), (41, 60.0, 2.0), (42, 90.0, 1.0)] {
        let x = p2_signal(seed, f0, q, n);
        let psd = welch(&x, FS, seg);
        // The hump really is there: at f0 it stands > 10 dB above the level at 8·f0.
        let level = |f: f64| 10.0 * psd.values[(f / psd.bin_width).round() as usize].log10();
        assert!(
            level(f0) - level(8.0 * f0) > 10.0,
            "hump missing for f0 {f0}"
        );
        let peaks = find_peaks(&psd, &opts((20.0, 400.0)));
        assert!(peaks.is_empty(), "f0 {f0} Q {q}: spurious {peaks:?}");
        let hump = prominence_at(&psd, f0, &opts((0.0, 1e4))).expect("in range");
        eprintln!("P2 hump f0 {f0} Hz Q {q}: prominence at f0 {hump:.2} dB");

        let with_line = add(&x, &sine(0.02, 700.0, FS, 0.0, n));
        let psd = welch(&with_line, FS, seg);
        let peaks = find_peaks(&psd, &opts((20.0, 2000.0)));
        assert_eq!(peaks.len(), 1, "f0 {f0}: {peaks:?}");
        assert!(
            (peaks[0].x - 700.0).abs() < 0.1 * psd.bin_width,
            "{peaks:?}"
        );
    }
}

#[test]
fn slightly_smeared_line_is_a_peak() {
    let seg = 4096;
    let n = 30 * seg;
    // Frequency wobbling ±6 Hz (±1.2 bins) around 1500 Hz at 0.7 Hz.
    let (fc, dev, fm) = (1500.0, 6.0, 0.7);
    let x: Vec<f64> = (0..n)
        .map(|i| {
            let t = i as f64 / FS;
            0.3 * (TAU * fc * t + dev / fm * (TAU * fm * t).sin()).sin()
        })
        .collect();
    let x = add(&x, &noise(50, 0.2, n));
    let psd = welch(&x, FS, seg);
    let peaks = find_peaks(&psd, &opts((500.0, 5000.0)));
    assert_eq!(peaks.len(), 1, "{peaks:?}");
    assert!((peaks[0].x - fc).abs() < 2.0 * psd.bin_width, "{peaks:?}");
    assert!(peaks[0].prominence_db > 10.0, "{peaks:?}");
}

#[test]
fn two_close_lines_are_both_found_strongest_first() {
    let seg = 4096;
    let n = 30 * seg;
    let bin = FS / seg as f64;
    // 8 bins apart, 6 dB different.
    let (f1, f2) = (1000.3, 1040.6);
    let x = add(&sine(1.0, f1, FS, 0.0, n), &sine(0.5, f2, FS, 0.4, n));
    let x = add(&x, &noise(60, 0.1, n));
    let peaks = find_peaks(&welch(&x, FS, seg), &opts((500.0, 2000.0)));
    assert_eq!(peaks.len(), 2, "{peaks:?}");
    assert!((peaks[0].x - f1).abs() < 0.1 * bin, "{peaks:?}");
    assert!((peaks[1].x - f2).abs() < 0.1 * bin, "{peaks:?}");
    assert!(peaks[0].prominence_db > peaks[1].prominence_db);
}

#[test]
fn peaks_are_sorted_by_prominence_and_capped() {
    let seg = 4096;
    let n = 30 * seg;
    let lines = [(0.1, 3500.0), (1.0, 800.0), (0.3, 2000.0)];
    let mut x = noise(70, 0.2, n);
    for (a, f) in lines {
        x = add(&x, &sine(a, f, FS, 0.0, n));
    }
    let psd = welch(&x, FS, seg);
    let peaks: Vec<Peak> = find_peaks(&psd, &opts((100.0, 8000.0)));
    let freqs: Vec<f64> = peaks.iter().map(|p| (p.x / 10.0).round() * 10.0).collect();
    assert_eq!(freqs, vec![800.0, 2000.0, 3500.0], "{peaks:?}");
    assert!(peaks
        .windows(2)
        .all(|w| w[0].prominence_db >= w[1].prominence_db));
    let capped = find_peaks(
        &psd,
        &PeakOptions {
            max_peaks: 2,
            ..opts((100.0, 8000.0))
        },
    );
    assert_eq!(capped, peaks[..2].to_vec());
    // A band that excludes the strongest line.
    let banded = find_peaks(&psd, &opts((1500.0, 8000.0)));
    assert_eq!(banded.len(), 2);
    assert!((banded[0].x - 2000.0).abs() < 5.0);
}

#[test]
fn smooth_coloured_noise_gives_no_peak_at_6_db() {
    let seg = 4096;
    let n = 24 * seg;
    let mut worst = f64::NEG_INFINITY;
    for seed in 80..90 {
        // AR(2) coloured noise: a gentle broad bump and a low-frequency tilt.
        let w = noise(seed, 1.0, n);
        let (mut y1, mut y2) = (0.0, 0.0);
        let x: Vec<f64> = w
            .iter()
            .map(|&e| {
                let y = 1.2 * y1 - 0.4 * y2 + e;
                (y2, y1) = (y1, y);
                y
            })
            .collect();
        let psd = welch(&x, FS, seg);
        let peaks = find_peaks(&psd, &opts((50.0, 9000.0)));
        assert!(peaks.is_empty(), "seed {seed}: false alarms {peaks:?}");
        let any = find_peaks(
            &psd,
            &PeakOptions {
                min_prominence_db: f64::NEG_INFINITY,
                max_peaks: 1,
                ..opts((50.0, 9000.0))
            },
        );
        worst = worst.max(any[0].prominence_db);
    }
    eprintln!("largest noise prominence over 10 seeds: {worst:.2} dB");
    assert!(
        worst > 0.5,
        "the detector must see noise maxima at all ({worst})"
    );
}

// ---------------------------------------------------------------- roughness

/// Sinusoidal roughness a0·sin(2πx/λ) at speed v gives a = v²·r'' = −v²a0(2π/λ)²·sin(2πx/λ);
/// the band containing λ must read 20·lg(a0/√2 / 1 µm).
#[test]
fn roughness_level_of_a_sinusoid_matches_closed_form() {
    let dx = 0.001;
    let n = 60_000;
    let v = 16.7;
    for (a0, wavelength, centre_cm) in
        [(10e-6, 0.05, 5.0), (3e-6, 0.043, 4.0), (1e-6, 0.0125, 1.25)]
    {
        let k = TAU / wavelength;
        let accel: Vec<f64> = (0..n)
            .map(|i| -v * v * a0 * k * k * (k * i as f64 * dx).sin())
            .collect();
        let accel = add(&accel, &noise(90, 1e-4, n));
        let psd = welch(&accel, 1.0 / dx, 8192);
        let levels = roughness_levels(&psd, v, &ONE_THIRD_OCTAVE_CENTRES_CM);
        let band = ONE_THIRD_OCTAVE_CENTRES_CM
            .iter()
            .position(|&c| c == centre_cm)
            .expect("band exists");
        let got = levels[band].expect("band resolved");
        let want = 20.0 * (a0 / 2f64.sqrt() / 1e-6).log10();
        assert!(
            (got - want).abs() < 0.5,
            "λ {wavelength}: {got} dB vs {want} dB"
        );
        eprintln!("roughness λ {wavelength}: {got:.3} dB vs closed form {want:.3} dB");
        // Neighbouring bands carry far less (leakage only).
        let others = [band - 1, band + 1];
        for o in others {
            assert!(
                levels[o].expect("resolved") < want - 20.0,
                "band {o}: {levels:?}"
            );
        }
        let limits = vec![want - 3.0; levels.len()];
        let excess = roughness_excess_db(&levels, &limits).expect("comparable");
        assert!((excess - (got - want + 3.0)).abs() < 1e-9);
    }
}
