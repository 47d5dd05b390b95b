//! The simulated sensors (role: source, the measurement): axle-box sensors read the
//! acceleration of their wheel plus gear mesh and the frequency-fixed components, wayside rail
//! sensors the rail acceleration under every wheel on their side, decayed with distance along
//! the rail, while the train passes; both add white Gaussian noise. Each sensor carries its
//! damage (dropouts, NaN samples, sample-rate changes) for the message builder. Acceleration
//! in m/s², chainage in m, times in s from the first sample.

use super::frequency_fixed::FfState;
use super::run::Channel;
use super::signatures::Gear;
use super::{rng_stream, Motion, Scenario, SensorTruth, STREAM_NOISE};
use crate::config::{Line, Side};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

pub(super) enum SensorKind {
    AxleBox {
        channel: usize,
    },
    Rail {
        chainage_m: f64,
        decay_np_per_m: f64,
        t0: f64,
        t1: f64,
        side: Side,
    },
}

pub(super) struct SensorState {
    pub id: String,
    pub kind: SensorKind,
    pub side: Side,
    pub wheelset: u16,
    noise_rms: f64,
    rng: ChaCha8Rng,
    /// [start, end) run times in s.
    pub dropouts: Vec<(f64, f64)>,
    /// [first, end) sample indices.
    pub nans: Vec<(u64, u64)>,
    /// (time_s, decimation factor), sorted by time.
    pub rate_changes: Vec<(f64, usize)>,
}

type SensorDamage = (Vec<(f64, f64)>, Vec<(u64, u64)>, Vec<(f64, usize)>);

/// The damage of sensor `id`: dropouts, NaN sample ranges, rate changes.
fn damage_for(scenario: &Scenario, id: &str) -> SensorDamage {
    let damage = &scenario.damage;
    let fs = scenario.sample_rate_hz;
    let dropouts: Vec<(f64, f64)> = damage
        .dropouts
        .iter()
        .filter(|d| d.sensor == id)
        .map(|d| (d.start_s, d.start_s + d.duration_s))
        .collect();
    let nans: Vec<(u64, u64)> = damage
        .nan_samples
        .iter()
        .filter(|d| d.sensor == id)
        .map(|d| {
            let n0 = (d.time_s * fs).round() as u64;
            (n0, n0 + d.count as u64)
        })
        .collect();
    let mut rate_changes: Vec<(f64, usize)> = damage
        .sample_rate_changes
        .iter()
        .filter(|d| d.sensor == id)
        .map(|d| (d.time_s, (fs / d.sample_rate_hz).round() as usize))
        .collect();
    rate_changes.sort_by(|a, b| a.0.total_cmp(&b.0));
    (dropouts, nans, rate_changes)
}

/// The scenario's sensors, axle box first, then rail, each with its own noise stream, and
/// their truth. `max_offset` is the distance from the leading to the last wheelset, m.
pub(super) fn sensors(
    scenario: &Scenario,
    channels: &[Channel],
    motion: &Motion,
    max_offset: f64,
) -> (Vec<SensorState>, Vec<SensorTruth>) {
    let seed = scenario.seed;
    let mut sensors: Vec<SensorState> = Vec::new();
    let mut truth_sensors = Vec::new();
    for (j, s) in scenario.sensors.axle_box.iter().enumerate() {
        let channel = channels
            .iter()
            .position(|c| c.wheelset == s.wheelset && c.side == s.side.side())
            .unwrap_or(0);
        let (dropouts, nans, rate_changes) = damage_for(scenario, &s.id);
        sensors.push(SensorState {
            id: s.id.clone(),
            kind: SensorKind::AxleBox { channel },
            side: s.side.side(),
            wheelset: s.wheelset,
            noise_rms: s.noise_rms_mps2,
            rng: rng_stream(seed, STREAM_NOISE + j as u64),
            dropouts,
            nans,
            rate_changes,
        });
        truth_sensors.push(SensorTruth {
            id: s.id.clone(),
            location: "axle_box",
            side: s.side,
            wheelset: s.wheelset,
            chainage_m: None,
        });
    }
    for (j, s) in scenario.sensors.rail.iter().enumerate() {
        let (dropouts, nans, rate_changes) = damage_for(scenario, &s.id);
        let t0 = motion.time_at(s.chainage_m - s.window_m).max(0.0);
        let t1 = motion.time_at(s.chainage_m + s.window_m + max_offset);
        sensors.push(SensorState {
            id: s.id.clone(),
            kind: SensorKind::Rail {
                chainage_m: s.chainage_m,
                decay_np_per_m: s.decay_db_per_m * std::f64::consts::LN_10 / 20.0,
                t0,
                t1,
                side: s.side.side(),
            },
            side: s.side.side(),
            wheelset: 0,
            noise_rms: s.noise_rms_mps2,
            rng: rng_stream(
                seed,
                STREAM_NOISE + (scenario.sensors.axle_box.len() + j) as u64,
            ),
            dropouts,
            nans,
            rate_changes,
        });
        truth_sensors.push(SensorTruth {
            id: s.id.clone(),
            location: "rail",
            side: s.side,
            wheelset: 0,
            chainage_m: Some(s.chainage_m),
        });
    }
    (sensors, truth_sensors)
}

/// One block of the run as the sensors see it.
pub(super) struct Block<'a> {
    /// Index of the block's first sample.
    pub n0: u64,
    /// Time of the block's first sample, s.
    pub t0_s: f64,
    pub fs: f64,
    /// Chainage of the leading wheelset at each sample of the block.
    pub x_lead: &'a [f64],
    pub channels: &'a [Channel],
    pub gear: Option<&'a Gear>,
    pub ffs: &'a [FfState],
    /// The frequency-fixed multipliers at the block's end.
    pub ff_next: &'a [(f64, f64)],
    pub line: &'a Line,
}

impl SensorState {
    /// Renders this sensor's signal over the block into `samples[..len]`, noise included;
    /// false (nothing rendered, no noise drawn) for a rail sensor outside its passage window.
    pub fn render(&mut self, b: &Block, samples: &mut [f64]) -> bool {
        let len = b.x_lead.len();
        let x_lead = b.x_lead;
        match self.kind {
            SensorKind::AxleBox { channel } => {
                let c = &b.channels[channel];
                samples[..len].copy_from_slice(&c.wheel_accel[..len]);
                if let Some(g) = b.gear {
                    if g.wheelsets.contains(&c.wheelset) {
                        for i in 0..len {
                            samples[i] += g.amplitude_mps2 * g.ring.at(x_lead[i] - c.offset_m);
                        }
                    }
                }
                for (f, next) in b.ffs.iter().zip(b.ff_next) {
                    if f.side != self.side {
                        continue;
                    }
                    f.add(
                        *next,
                        b.line,
                        c.offset_m,
                        x_lead,
                        b.t0_s,
                        b.fs,
                        &mut samples[..len],
                    );
                }
            }
            SensorKind::Rail {
                chainage_m,
                decay_np_per_m,
                t0,
                t1,
                side,
            } => {
                let t_b1 = (b.n0 + len as u64) as f64 / b.fs;
                if t_b1 < t0 || b.t0_s > t1 {
                    return false;
                }
                samples[..len].iter_mut().for_each(|v| *v = 0.0);
                for c in b.channels.iter().filter(|c| c.side == side) {
                    if let Some(ra) = &c.rail_accel {
                        for i in 0..len {
                            let d = (x_lead[i] - c.offset_m - chainage_m).abs();
                            samples[i] += ra[i] * (-decay_np_per_m * d).exp();
                        }
                    }
                }
            }
        }
        if self.noise_rms > 0.0 {
            for v in samples[..len].iter_mut() {
                let g: f64 = self.rng.sample(StandardNormal);
                *v += self.noise_rms * g;
            }
        }
        true
    }
}
