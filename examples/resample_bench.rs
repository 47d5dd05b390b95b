//! Resampling throughput (development benchmark): 60 s of 20.48 kHz noise at a given speed onto
//! the replay's 1 mm grid with the replay's kernel (half_width 6), ns per output sample.
//! Usage: cargo run --release --example resample_bench [speed_kmh ...]
use corrmon::dsp::{resample_to_distance, ResampleOptions, TrackPoint};
use rand::{Rng, SeedableRng};

fn main() {
    let speeds: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("speed in km/h"))
        .collect();
    let speeds = if speeds.is_empty() {
        vec![25.0, 68.0, 120.0]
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
    for v_kmh in speeds {
        let v = v_kmh / 3.6;
        let track: Vec<TrackPoint> = (0..=600)
            .map(|i| {
                let t = i as f64 * 0.1;
                // A gentle 5 % speed wave so the bandwidth ratio varies as on a real run.
                TrackPoint {
                    time_s: t,
                    chainage_m: v * t
                        + 0.05 * v * 10.0 / std::f64::consts::TAU
                            * (std::f64::consts::TAU * t / 10.0).sin(),
                }
            })
            .collect();
        let mut best = f64::INFINITY;
        let mut len = 0;
        for _ in 0..5 {
            let t0 = std::time::Instant::now();
            let out = resample_to_distance(&x, 0.0, fs, &track, &opts).unwrap();
            best = best.min(t0.elapsed().as_secs_f64());
            len = out.values.len();
        }

        println!(
            "{v_kmh:6.1} km/h: {len} outputs, {:.1} ns/output, {:.1} ns/input",
            best / len as f64 * 1e9,
            best / n as f64 * 1e9
        );
    }
}
