//! Synthetic inspection runs with known truth (role: source). [`simulate`] drives a train once
//! along a [`Line`] under a [`Scenario`] and hands every message — axle-box and wayside
//! [`AccelChunk`]s and [`TrackPosition`]s — to a callback in nondecreasing log-time order; it
//! returns the [`Truth`]: what was hidden where and at which frequency it must show up. This
//! module writes no files; the caller wires the callback to the MCAP recorder.
//!
//! Units: SI (m, s, m/s, m/s², N, kg) unless the name says otherwise (`speed_kmh`,
//! `wavelength_mm`, `amplitude_um`, `grid_mm`, `latency_ms`, `*_ns`).
//!
//! # Physics
//!
//! Each simulated wheel (one side of one wheelset) is a two-degree-of-freedom linear model,
//! displacements up-positive, about the static equilibrium:
//!
//! ```text
//! m_w z̈_w = −k_p z_w − c_p ż_w + k_H (z_r + u − z_w)        wheel (unsprung mass)
//! m_r z̈_r = −k_t z_r − c_t ż_r − k_H (z_r + u − z_w)        rail/track under the wheel
//! u(t)    = r_rail,side(x_k(t)) + r_wheel,k,side(x_k(t) mod 2πR)
//! ```
//!
//! * m_w = wheelset mass / 2; k_p, c_p: the vehicle's primary suspension per wheel (the car
//!   body is treated as an inertial reference — its modes lie below 10 Hz).
//! * Linearised Hertz contact: k_H = 1.5·N₀^(1/3)/G, G = 4.57·R^(−0.149)·10⁻⁸ m/N^(2/3),
//!   N₀ = axle load / 2, R the wheel radius (metro_b: k_H ≈ 1.18 GN/m).
//! * The track under the wheel: effective mass m_r (`track.rail_mass_kg`), stiffness k_t and
//!   damping c_t. k_t is chosen so that the lower root of
//!   m_w m_r ω⁴ − (m_w K₂₂ + m_r K₁₁) ω² + K₁₁K₂₂ − k_H² = 0 (K₁₁ = k_p + k_H,
//!   K₂₂ = k_t + k_H) is ω = 2π·`track.p2_frequency_hz`; that equation is linear in k_t:
//!   k_t = k_H²/(K₁₁ − m_w ω²) − k_H + m_r ω². This is the P2 resonance (wheel and rail
//!   bouncing together on the track, ≈ √((k_t + k_p)/(m_w + m_r))/2π because k_H ≫ k_t); the
//!   upper root is P1 (wheel against rail on the contact spring, ≈ 570 Hz for metro_b with the defaults).
//!   c_t gives the P2 mode the modal damping ratio ζ = `track.p2_damping_ratio` computed
//!   with the undamped mode shape φ = (k_H/(K₁₁ − m_w ω²), 1): c_t = (2ζω φᵀMφ − c_p φ_w²)/φ_r².
//! * Closed-form steady state at angular frequency ω per metre of roughness: solve
//!   [K₁₁ − m_wω² + iωc_p, −k_H; −k_H, K₂₂ − m_rω² + iωc_t]·[Z_w; Z_r] = [k_H; −k_H],
//!   axle-box acceleration −ω²Z_w ([`ContactModel::transfer`]).
//!
//! Integration: the state-space system ẋ = Ax + Bu, x = (z_w, ż_w, z_r, ż_r), is discretised
//! exactly for an input that is linear between substeps (first-order hold, via the matrix
//! exponential of the augmented system), so the scheme is unconditionally stable and the only
//! error is the piecewise-linear approximation of u between substeps h = 1/(f_s·oversample):
//! a relative amplitude error ≈ (π f h)²/3, i.e. 0.07 dB at 2 kHz and 0.02 dB at 1 kHz with
//! f_s = 20480 Hz, oversample 2. Outputs are point samples of the continuous response (no
//! anti-alias filter; the scenario check keeps v_max/λ_min below 0.45·f_s). The state starts at
//! the static deflection for u(0).
//!
//! Roughness: each rail is a grid (spacing `roughness.grid_mm`) over the chainage covered by
//! every wheelset, read by Catmull–Rom interpolation (amplitude error < 0.1 % for wavelengths
//! ≥ 20 grid points). Broadband roughness is Gaussian with the one-third-octave band level
//! L(λ) = `level_db_at_100mm` + `slope_db_per_decade`·log10(λ/100 mm) dB re 1 µm between
//! `min_wavelength_mm` and `max_wavelength_mm`, i.e. one-sided PSD S(k) = r_b²/(0.2316·k)
//! m²/(cycles/m) with r_b = 10^(L/20) µm (a positive slope falls towards short wavelengths, the
//! shape of measured rail roughness spectra such as the ISO 3095 limit curve); it is made by
//! spectral shaping of seeded complex Gaussian noise with rustfft in segments of 2^18 points
//! joined by power-preserving cross-fades. Corrugation adds A·sin(2πx/λ + φ) over its section
//! with raised-cosine tapers of `taper_m` at both ends. Wheel roughness is a grid over one
//! circumference 2πR: out-of-roundness A·cos(nθ + φ) (wavelength 2πR/n) and wheel flats, a
//! raised-cosine dip of depth d and length l once per revolution (contact loss is not
//! modelled: the model stays linear).
//!
//! Axle-box acceleration = z̈_w + frequency-fixed components + gear mesh + white Gaussian
//! noise. A frequency-fixed component is A·(1 + a(t))·cos(2πft + φ(t)) while the wheelset is
//! in its section (0.5 m raised-cosine gates at the section ends), on the sensors whose wheel
//! runs on its rail; a(t) is an Ornstein–Uhlenbeck process (2 s time constant, rms
//! `amplitude_wander`), φ(t) a random walk (`phase_wander_rad_per_sqrt_s`), both updated once
//! per chunk and interpolated. Gear mesh is A·cos(2π·teeth·s/2πR + φ) on motored wheelsets
//! (wavelength 2πR/teeth along the track), both sides. No crosstalk between the two wheels of a
//! wheelset.
//!
//! Wayside rail sensor at chainage x_s on one side: a_s(t) = Σ_k z̈_r,k(t)·10^(−D·|x_k(t) −
//! x_s|/20) + noise, the sum over every wheelset k of the train on that side, z̈_r,k the
//! rail acceleration under wheel k from its own 2-DOF model and D = `decay_db_per_m` the
//! decay rate of rail vibration along the rail. It records one passage: whole chunks from when
//! the leading wheelset is `window_m` before x_s until the last wheelset is `window_m` past it.
//!
//! # Messages and time
//!
//! Samples are on one grid t_n = n/f_s from the start of the run (leading wheelset at
//! `start_m`). A chunk's `header.stamp` = `start_time_ns` + time of its first sample; its log
//! time (receive time) = `start_time_ns` + time of its last sample + `latency_ms`. Positions
//! are sampled at `position_rate_hz` with log time = stamp + latency. Each block of
//! `chunk_len` samples is emitted after the positions whose log time does not exceed it.
//!
//! # Scenario keys (YAML, unknown keys are errors)
//!
//! | key | default | meaning |
//! |---|---|---|
//! | `seed` | — | RNG seed; every random stream (roughness per rail, phases, wander, noise per sensor) is a ChaCha8 stream of it |
//! | `start_time_ns` | 0 | wall-clock time of the first sample, ns since the epoch |
//! | `sample_rate_hz` | 20480 | accelerometer sample rate, 1000..200000 |
//! | `chunk_len` | 2048 | samples per AccelChunk, 16..65536 |
//! | `oversample` | 2 | integration substeps per sample, 1..16 |
//! | `position_rate_hz` | 50 | TrackPosition rate, (0, 1000] |
//! | `latency_ms` | 2 | receive latency added to log times |
//! | `start_m`, `end_m` | line start/end | chainage of the leading wheelset at start and end of the run |
//! | `duration_s` | — | optional cap: the run ends at `end_m` or after this time, whichever is first |
//! | `speed_profile` | — | `[{chainage_m, speed_kmh}]`, strictly increasing chainage, 1..400 km/h, linear in chainage between points, constant outside |
//! | `track.p2_frequency_hz` | 70 | P2 resonance, 20..200 Hz |
//! | `track.p2_damping_ratio` | 0.4 | modal damping ratio of P2, 0.01..1 |
//! | `track.rail_mass_kg` | 120 | effective rail/track mass under a wheel, 10..2000 kg |
//! | `sensors.axle_box[]` | — | `{id, wheelset (1 = leading), side: left\|right, axis: vertical, noise_rms_mps2: 0}` |
//! | `sensors.rail[]` | — | `{id, side, chainage_m, axis: vertical, noise_rms_mps2: 0, decay_db_per_m: 1, window_m: 20}` |
//! | `roughness.grid_mm` | 1 | spacing of the roughness grids |
//! | `roughness.broadband` | none | `{level_db_at_100mm, slope_db_per_decade, min_wavelength_mm, max_wavelength_mm}` (see Physics), both rails, independent |
//! | `roughness.corrugation[]` | — | `{section, rail: inner\|outer\|left\|right, wavelength_mm, amplitude_um (half peak-to-peak), taper_m: 1}` |
//! | `frequency_fixed[]` | — | `{section, rail, frequency_hz, amplitude_mps2, amplitude_wander: 0.1, phase_wander_rad_per_sqrt_s: 0.3}` |
//! | `vehicle_signatures.wheel_oor[]` | — | `{wheelset, side, order, amplitude_um}` |
//! | `vehicle_signatures.gear_mesh` | none | `{amplitude_mps2, wheelsets: [..] (default all)}`; needs the vehicle's `gear_teeth` |
//! | `vehicle_signatures.wheel_flat[]` | — | `{wheelset, side, depth_mm, length_mm}` |
//! | `damage.dropouts[]` | — | `{sensor, start_s, duration_s}`: chunks whose first sample falls in the interval are not sent |
//! | `damage.nan_samples[]` | — | `{sensor, time_s, count}`: `count` samples from `time_s` are NaN |
//! | `damage.sample_rate_changes[]` | — | `{sensor, time_s, sample_rate_hz}`: from the first chunk starting at or after `time_s` the sensor delivers `sample_rate_hz` = f_s/n (plain decimation, n divides `chunk_len`; chunks shrink to `chunk_len`/n) |
//! | `damage.position_gaps[]` | — | `{start_s, duration_s}`: no TrackPosition in the interval |
//! | `damage.clock_jumps[]` | — | `{time_s, jump_s, sensor (or `position`; default every stream)}`: header stamps of messages from `time_s` on are `jump_s` earlier; log (receive) times are not affected |
//!
//! Times `*_s` in `damage` are run times from the first sample.

//!
//! # Files
//!
//! [`simulate`] (the run driver, `run.rs`) uses `scenario.rs` (the keys above and their
//! check), `motion.rs` (chainage and speed over time), `model.rs` (the 2-DOF contact model and
//! its exact discretisation), `roughness.rs` (rail and wheel roughness grids),
//! `signatures.rs` (wheel out-of-roundness, flats, gear mesh), `frequency_fixed.rs`,
//! `sensors.rs` (what each sensor measures), `messages.rs` (stamps, log times, the messages)
//! and `truth.rs` (the [`Truth`] types and their computation).

mod frequency_fixed;
mod messages;
mod model;
mod motion;
mod roughness;
mod run;
mod scenario;
mod sensors;
mod signatures;
mod truth;

pub use model::{hertz_stiffness, ContactModel};
pub use motion::Motion;
pub use roughness::{broadband_psd, THIRD_OCTAVE_REL_BW};
pub use run::simulate;
pub use scenario::*;
pub use truth::{
    Component, ComponentKind, Passage, RailPassage, SensorTruth, Truth, WaysidePassage,
};

use crate::config::{Line, Rail, Side};
use crate::msg::{AccelChunk, TrackPosition};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Errors of the simulator.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The scenario is invalid (alone or against the line): file, YAML key, what was expected.
    #[error("{file}: {key}: {message}")]
    Scenario {
        file: String,
        key: String,
        message: String,
    },
    /// The message sink refused a message (e.g. the recorder failed).
    #[error("sink: {message}")]
    Sink { message: String },
}

pub type Result<T> = std::result::Result<T, SimError>;

/// A message produced by the simulator.
#[derive(Debug, Clone, PartialEq)]
pub enum SimMessage {
    Accel(AccelChunk),
    Position(TrackPosition),
}

/// A message with its log (receive) time.
#[derive(Debug, Clone, PartialEq)]
pub struct Timed {
    pub log_time_ns: u64,
    pub msg: SimMessage,
}

fn rng_stream(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

const STREAM_RAIL: u64 = 1;
const STREAM_CORRUGATION: u64 = 3;
const STREAM_WHEEL: u64 = 4;
const STREAM_FF: u64 = 100;
const STREAM_NOISE: u64 = 1000;

fn side_idx(s: Side) -> usize {
    match s {
        Side::Left => 0,
        Side::Right => 1,
    }
}

fn side_of(line: &Line, section: usize, rail: Rail) -> Side {
    if line.sections[section].rail_for_side(Side::Left) == rail {
        Side::Left
    } else {
        Side::Right
    }
}

fn section_idx(line: &Line, id: &str) -> usize {
    // Checked by Scenario::check.
    line.sections.iter().position(|s| s.id == id).unwrap_or(0)
}
