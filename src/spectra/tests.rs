//! Unit tests of [`spectra`](super): smear humps, passages analysed together, wayside and
//! braking passages classified, the distance spectrum's conversion.

use super::analyser::co_sampled;
use super::peaks::psd_db_at;
use super::*;
use crate::config::{Libraries, Side};
use crate::dsp::TrackPoint;
use crate::section::Passage;
use crate::section::{Location, Segment, SensorInfo};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

/// A braking passage (20 -> 12 m/s): a spatial sinusoid (corrugation, λ = 50 mm) and a
/// temporal sinusoid (self-excited, 300 Hz) on broadband noise with a broad P2-like hump.
fn passage(decel: f64) -> (Passage, f64) {
    let dur = if decel > 0.0 { 8.0 / decel } else { 10.0 };
    passage_with(20.0, -decel, dur, &[(0.050, 1.0)], &[(300.0, 0.7)])
}

/// A passage at speed v0 + accel·t for `dur` s: spatial sinusoids (wavelength m,
/// amplitude) and temporal ones (Hz, amplitude) on the broadband noise and hump of
/// [`passage`]; returns it with its mean speed.
fn passage_with(
    v0: f64,
    accel: f64,
    dur: f64,
    spatial: &[(f64, f64)],
    temporal: &[(f64, f64)],
) -> (Passage, f64) {
    let fs = 20480.0;
    let n = (dur * fs) as usize;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let noise = Normal::new(0.0, 1.0).unwrap();
    let (w0, z) = (2.0 * std::f64::consts::PI * 70.0, 0.4);
    // Broad hump: white noise through a 2nd-order resonator (Q ≈ 1.25), plus white floor.
    let (mut y1, mut y2) = (0.0, 0.0);
    let dt = 1.0 / fs;
    let a1 = 2.0 * (-z * w0 * dt).exp() * ((w0 * dt) * (1.0 - z * z).sqrt()).cos();
    let a2 = -(-2.0 * z * w0 * dt).exp();
    let mut samples = Vec::with_capacity(n);
    let tau = 2.0 * std::f64::consts::PI;
    for i in 0..n {
        let t = i as f64 / fs;
        let x = v0 * t + 0.5 * accel * t * t;
        let y = a1 * y1 + a2 * y2 + noise.sample(&mut rng);
        y2 = y1;
        y1 = y;
        let mut s = 0.002 * y + 0.2 * noise.sample(&mut rng);
        for &(lambda, a) in spatial {
            s += a * (tau * x / lambda).sin();
        }
        for &(f, a) in temporal {
            s += a * (tau * f * t).sin();
        }
        samples.push(s as f32);
    }
    let track: Vec<TrackPoint> = (0..=(dur * 100.0) as usize)
        .map(|k| {
            let t = k as f64 / 100.0;
            TrackPoint {
                time_s: t,
                chainage_m: v0 * t + 0.5 * accel * t * t,
            }
        })
        .collect();
    let x_end = v0 * dur + 0.5 * accel * dur * dur;
    let sensor = SensorInfo::left_axle_box("s");
    let p = one_segment_passage(sensor, samples, fs, track, dur, x_end / dur);
    (p, x_end / dur)
}

/// A complete passage of one contiguous segment from t = 0 to `dur`.
fn one_segment_passage(
    sensor: SensorInfo,
    samples: Vec<f32>,
    fs: f64,
    track: Vec<TrackPoint>,
    dur: f64,
    mean_speed_mps: f64,
) -> Passage {
    Passage {
        section_idx: 0,
        passage_idx: 0,
        sensor,
        t_start: 0.0,
        t_end: dur,
        segments: vec![Segment {
            t0: 0.0,
            sample_rate_hz: fs,
            samples,
        }],
        track,
        mean_speed_mps,
        decided_log_time_ns: 0,
        complete: true,
        issues: vec![],
        deferred: None,
    }
}

/// The smear-hump test on the braking passage of
/// `braking_separates_wavelength_fixed_from_frequency_fixed` (a 50 mm line smeared over
/// 240–400 Hz): the 300 Hz vibration in the middle of the smear stands clear of the smear's
/// own level and is no hump, while the smear's level at 260 and 350 Hz is one; off the
/// smear there is no speed density and no verdict. (The blind "harder" case with
/// seed 402, whose accelerating T2 section showed humps of the gear-mesh smear as
/// frequency-fixed peaks, is the regression test `test_blind_regressions.py`.)
#[test]
fn smear_humps_are_told_from_vibrations_on_the_smear() {
    let (p, _) = passage(1.0);
    let s = analyse(&p);
    let speeds = SpeedProfile::from_track(&p.track);
    let (t, d) = (s.time_psd.as_ref(), s.distance_psd.as_ref());
    let hump = |f: f64| smear_hump(t, d, &speeds, f, 20.0).expect("both spectra");
    assert!(!hump(300.0), "the 300 Hz vibration taken for a hump");
    assert!(hump(350.0), "the smear's level at 350 Hz not recognised");
    assert!(hump(260.0), "the smear's level at 260 Hz not recognised");
    // Off the smear (no speed there) nothing is a hump of it.
    assert_eq!(smear_hump(t, d, &speeds, 500.0, 20.0), None);
}

/// Passages analysed together are analysed as each is alone: two sensors sampled at the
/// same instants along the same braking track (resampled together), one sampled at other
/// instants (shifted by half a sample; alone), one too short (the same error) — every
/// spectrum, peak and band equal.
#[test]
fn passages_analysed_together_are_each_analysed_alone() {
    let libs = Libraries::builtin().unwrap();
    let (a, _) = passage_with(20.0, -1.0, 8.0, &[(0.050, 1.0)], &[(300.0, 0.7)]);
    let (mut b, _) = passage_with(20.0, -1.0, 8.0, &[(0.071, 0.5)], &[(420.0, 0.3)]);
    b.sensor.sensor_id = "b".into();
    b.sensor.side = Side::Right;
    let mut c = b.clone();
    c.segments[0].t0 += 0.5 / 20480.0;
    let mut short = a.clone();
    short.segments[0].samples.truncate(1000);
    assert!(co_sampled(&a, &b) && !co_sampled(&a, &c));
    assert_ne!(a.segments[0].samples, b.segments[0].samples);
    let all = [&a, &b, &c, &short];
    let (s, l) = (&libs.analysis.spectra, &libs.analysis.roughness_limit);
    let together = Analyser::new().analyse_many(&all, s, l, Some(2.6), None);
    assert_eq!(together.len(), all.len());
    for (p, t) in all.iter().zip(&together) {
        let alone = Analyser::new().analyse(p, s, l, Some(2.6), None);
        match (alone, t) {
            (Ok(x), Ok(y)) => {
                assert!(x.distance_psd.is_some() && x.time_psd.is_some());
                assert_eq!(x.time_psd, y.time_psd);
                assert_eq!(x.distance_psd, y.distance_psd);
                assert_eq!(x.peaks, y.peaks);
                assert_eq!(x.roughness, y.roughness);
                assert_eq!(x.roughness_excess_db, y.roughness_excess_db);
            }
            (Err(x), Err(y)) => assert_eq!(x.to_string(), y.to_string()),
            (x, y) => panic!("alone {:?}, together {:?}", x.is_ok(), y.is_ok()),
        }
    }
    assert!(together[3].is_err());
}

/// The passage analysed with the built-in settings.
fn analyse(p: &Passage) -> PassageSpectra {
    let libs = Libraries::builtin().unwrap();
    Analyser::new()
        .analyse(
            p,
            &libs.analysis.spectra,
            &libs.analysis.roughness_limit,
            None,
            None,
        )
        .unwrap()
}

/// A wayside passage: a sensor at 300 m hears the wheels at `offsets` pass at `v` m/s, each
/// through the rail's Winkler shape e^(−β|d|)(cos βd + sin β|d|) (β 1.2 /m) over a
/// corrugation of wavelength `lambda` (m), plus white noise; the track is the leading
/// wheelset's chainage, from 15 m before the sensor until the last wheelset is 15 m past.
fn wayside_passage(lambda: f64, v: f64, offsets: &[f64]) -> Passage {
    let (fs, x_s, beta) = (20480.0, 300.0, 1.2);
    let (x0, x1) = (x_s - 15.0, x_s + offsets.last().unwrap() + 15.0);
    let dur = (x1 - x0) / v;
    let n = (dur * fs) as usize;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let noise = Normal::new(0.0, 0.05).unwrap();
    let tau = 2.0 * std::f64::consts::PI;
    let samples: Vec<f32> = (0..n)
        .map(|i| {
            let x = x0 + v * i as f64 / fs;
            let s: f64 = offsets
                .iter()
                .map(|off| {
                    let d = (x - off - x_s).abs();
                    let shape = (-beta * d).exp() * ((beta * d).cos() + (beta * d).sin());
                    shape * (tau * (x - off) / lambda).sin()
                })
                .sum();
            (s + noise.sample(&mut rng)) as f32
        })
        .collect();
    let track = (0..=(dur * 100.0) as usize)
        .map(|k| {
            let t = k as f64 / 100.0;
            TrackPoint {
                time_s: t,
                chainage_m: x0 + v * t,
            }
        })
        .collect();
    let sensor = SensorInfo {
        sensor_id: "rail".into(),
        location: Location::Rail,
        side: Side::Left,
        axis: 0,
        wheelset: 0,
        mount_chainage_m: x_s,
    };
    one_segment_passage(sensor, samples, fs, track, dur, v)
}

/// The wheelbase's array factor: with the demo vehicle's offsets (0, 2.2, 12.6, 14.8 m)
/// and λ on one of its zeros (1/λ = 12.5/2.2 cycles/m, λ = 176 mm) the wayside line
/// splits in two lobes beside 1/λ; with the distance segments capped at the wheelbase the
/// strongest peak gives λ within 2 % (uncapped, 8 m segments: 170.3 mm, 3.2 % off), and so
/// it does off the zero (λ 150 mm, 60 mm).
#[test]
fn wayside_corrugation_wavelength_is_not_pulled_by_the_wheelbase_ripple() {
    let libs = Libraries::builtin().unwrap();
    let vehicle = &libs.vehicles.vehicles["metro_b"];
    let offsets = vehicle.wheelset_offsets_m.clone();
    let cap = rail_segment_cap_m(vehicle);
    assert_eq!(cap, Some(offsets[1] - offsets[0]));
    for lambda in [2.2 / 12.5, 0.150, 0.060] {
        let p = wayside_passage(lambda, 15.5, &offsets);
        let run = |cap: Option<f64>| {
            Analyser::new()
                .analyse(
                    &p,
                    &libs.analysis.spectra,
                    &libs.analysis.roughness_limit,
                    None,
                    cap,
                )
                .unwrap()
        };
        let spectra = run(cap);
        let top = &spectra.peaks[0];
        let err = top.wavelength_mm / (1000.0 * lambda) - 1.0;
        eprintln!(
            "λ {:.1} mm: capped {:.1} mm ({:+.1} %), uncapped {:.1} mm",
            1000.0 * lambda,
            top.wavelength_mm,
            100.0 * err,
            run(None).peaks[0].wavelength_mm
        );
        assert!(err.abs() < 0.02, "λ {lambda}: strongest peak {top:?}");
        // Constant speed: one wayside passage cannot tell f = v/λ from a fixed f.
        assert_eq!(top.kind, PeakKind::Indeterminate, "{top:?}");
    }
}

#[test]
fn braking_separates_wavelength_fixed_from_frequency_fixed() {
    let (p, v) = passage(1.0);
    let s = analyse(&p);
    let first = |kind: PeakKind| s.peaks.iter().find(|q| q.kind == kind);
    let wf = first(PeakKind::WavelengthFixed).expect("a wavelength-fixed peak");
    assert!(
        (wf.wavelength_mm - 50.0).abs() / 50.0 < 0.01,
        "{:?}",
        s.peaks
    );
    assert!((wf.frequency_hz - v / 0.05).abs() / (v / 0.05) < 0.01);
    let ff = first(PeakKind::FrequencyFixed).expect("a frequency-fixed peak");
    assert!(
        (ff.frequency_hz - 300.0).abs() / 300.0 < 0.005,
        "{:?}",
        s.peaks
    );
    // The broad hump at 70 Hz is well above the floor, yet not a peak; nothing else stands out.
    let tp = s.time_psd.as_ref().unwrap();
    let hump = 10.0
        * (tp.values[(70.0 / tp.bin_width) as usize] / tp.values[(1000.0 / tp.bin_width) as usize])
            .log10();
    assert!(hump > 10.0, "hump only {hump:.1} dB above the floor");
    assert!(
        s.peaks.iter().all(|q| (q.frequency_hz - 70.0).abs() > 25.0),
        "{:?}",
        s.peaks
    );
    assert_eq!(s.peaks.len(), 2, "{:?}", s.peaks);
}

#[test]
fn constant_speed_is_indeterminate_but_located() {
    let (p, v) = passage(0.0);
    let s = analyse(&p);
    assert!((v - 20.0).abs() < 1e-9);
    let at = |f: f64| {
        s.peaks
            .iter()
            .find(|q| (q.frequency_hz - f).abs() / f < 0.01)
    };
    let c = at(400.0).expect("corrugation at 400 Hz");
    assert!((c.wavelength_mm - 50.0).abs() < 0.5);
    assert!(at(300.0).is_some(), "{:?}", s.peaks);
    assert!(s.peaks.iter().all(|q| q.kind != PeakKind::VehicleSignature));
}

/// Without a time spectrum a peak's psd_db is the distance-domain PSD converted at the
/// passage speed, S_t(f) = S_x(f/v)/v (never null); the conversion itself checked on the
/// broadband floor of a constant-speed passage, where both spectra exist (within 1 dB).
#[test]
fn psd_db_falls_back_to_the_converted_distance_spectrum() {
    let (p, v) = passage(0.0);
    let s = analyse(&p);
    let (tp, dp) = (
        s.time_psd.as_ref().unwrap(),
        s.distance_psd.as_ref().unwrap(),
    );
    for f in [700.0, 900.0, 1100.0] {
        let t = psd_db_at(tp, f).unwrap();
        let d = psd_db_at(dp, f / v).unwrap() - 10.0 * v.log10();
        assert!(
            (t - d).abs() < 1.0,
            "{f} Hz: time {t:.2} dB, distance {d:.2} dB"
        );
    }
    let libs = Libraries::builtin().unwrap();
    let speeds = SpeedProfile::from_track(&p.track);
    let peaks = merge_peaks(None, Some(dp), v, &speeds, &libs.analysis.spectra);
    assert!(!peaks.is_empty());
    for q in &peaks {
        let want = psd_db_at(dp, q.frequency_hz / v).unwrap() - 10.0 * v.log10();
        assert!(
            q.psd_db.is_finite() && (q.psd_db - want).abs() < 1e-9,
            "{q:?}"
        );
    }
}
