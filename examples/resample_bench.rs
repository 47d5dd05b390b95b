//! Resampling throughput (development benchmark): 60 s of 20.48 kHz noise at a given speed onto
//! the replay's 1 mm grid with the replay's kernel (half_width 6) and a track at the replay's
//! density (2 ms), ns per output sample.
//! Usage: cargo run --release --example resample_bench [speed_kmh[c] ...] — a trailing `c` runs
//! at constant speed (as the replay benchmark's bag; the signal is then decimated first).
//! One [`Resampler`] serves all the runs (its work buffers and banks reused, as in an analysis
//! worker; the outputs are dropped, not handed back).
use corrmon::dsp::{ResampleOptions, Resampler, TrackPoint};
use rand::{Rng, SeedableRng};

fn main() {
    let speeds: Vec<(f64, bool)> = std::env::args()
        .skip(1)
        .map(|a| {
            let constant = a.ends_with('c');
            let v = a.trim_end_matches('c').parse().expect("speed in km/h");
            (v, constant)
        })
        .collect();
    let speeds = if speeds.is_empty() {
        vec![(25.0, true), (25.0, false), (68.0, false), (120.0, false)]
    } else {
        speeds
    };
    let fs = 20480.0;
    let n = 60 * 20480;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let x: Vec<f32> = (0..n).map(|_| rng.gen_range(-1.0f32..1.0)).collect();
    let opts = ResampleOptions {
        half_width: 6,
        ..Default::default()
    };
    let mut resampler = Resampler::new();
    for (v_kmh, constant) in speeds {
        let wave = if constant { 0.0 } else { 0.05 };
        let v = v_kmh / 3.6;
        // The track at the assembler's density (a point every 2 ms, `track_step_s`), as the
        // replay hands it to the resampler.
        let track: Vec<TrackPoint> = (0..=30_000)
            .map(|i| {
                let t = i as f64 * 0.002;
                // A gentle 5 % speed wave (unless constant) so the bandwidth ratio varies as on a real run.
                TrackPoint {
                    time_s: t,
                    chainage_m: v * t
                        + wave * v * 10.0 / std::f64::consts::TAU
                            * (std::f64::consts::TAU * t / 10.0).sin(),
                }
            })
            .collect();
        let mut best = f64::INFINITY;
        let mut len = 0;
        for _ in 0..15 {
            let t0 = std::time::Instant::now();
            let out = resampler.resample(&x, 0.0, fs, &track, &opts).unwrap();
            best = best.min(t0.elapsed().as_secs_f64());
            len = out.values.len();
        }

        println!(
            "{v_kmh:6.1} km/h{}: {len} outputs, {:.1} ns/output, {:.1} ns/input",
            if constant { " constant" } else { "" },
            best / len as f64 * 1e9,
            best / n as f64 * 1e9
        );
    }
}
