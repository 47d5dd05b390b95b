//! The scenario file of a synthetic run (YAML, `deny_unknown_fields`): timing, speed profile,
//! sensors, hidden roughness and vibrations, damage. Every key and its unit is documented in
//! the module docs of [`crate::sim`]. [`Scenario::parse`] checks the file on its own;
//! [`Scenario::check`] checks it against the line (sections, rails, wheelsets, aliasing).

use super::SimError;
use crate::config::{Line, Rail, Side};
use serde::{Deserialize, Serialize};

fn d_fs() -> f64 {
    20480.0
}
fn d_chunk() -> usize {
    2048
}
fn d_os() -> usize {
    2
}
fn d_pos() -> f64 {
    50.0
}
fn d_lat() -> f64 {
    2.0
}
fn d_grid() -> f64 {
    1.0
}
fn d_taper() -> f64 {
    1.0
}
fn d_window() -> f64 {
    20.0
}
fn d_decay() -> f64 {
    1.0
}
fn d_wander_amp() -> f64 {
    0.1
}
fn d_wander_phase() -> f64 {
    0.3
}

/// A validated scenario (construct with [`Scenario::parse`] or [`Scenario::load`]).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    #[serde(skip)]
    file: String,
    pub seed: u64,
    #[serde(default)]
    pub start_time_ns: u64,
    #[serde(default = "d_fs")]
    pub sample_rate_hz: f64,
    #[serde(default = "d_chunk")]
    pub chunk_len: usize,
    #[serde(default = "d_os")]
    pub oversample: usize,
    #[serde(default = "d_pos")]
    pub position_rate_hz: f64,
    #[serde(default = "d_lat")]
    pub latency_ms: f64,
    #[serde(default)]
    pub start_m: Option<f64>,
    #[serde(default)]
    pub end_m: Option<f64>,
    #[serde(default)]
    pub duration_s: Option<f64>,
    pub speed_profile: Vec<SpeedPoint>,
    #[serde(default)]
    pub track: TrackParams,
    pub sensors: Sensors,
    #[serde(default)]
    pub roughness: Roughness,
    #[serde(default)]
    pub frequency_fixed: Vec<FrequencyFixed>,
    #[serde(default)]
    pub vehicle_signatures: VehicleSignatures,
    #[serde(default)]
    pub damage: Damage,
}

/// One breakpoint of the piecewise-linear speed profile (speed of the train when its leading
/// wheelset is at `chainage_m`).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SpeedPoint {
    pub chainage_m: f64,
    pub speed_kmh: f64,
}

/// Track under the wheel: sets the P2 resonance.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TrackParams {
    #[serde(default = "d_p2")]
    pub p2_frequency_hz: f64,
    #[serde(default = "d_p2_zeta")]
    pub p2_damping_ratio: f64,
    #[serde(default = "d_rail_mass")]
    pub rail_mass_kg: f64,
}
fn d_p2() -> f64 {
    70.0
}
fn d_p2_zeta() -> f64 {
    0.4
}
fn d_rail_mass() -> f64 {
    120.0
}
impl Default for TrackParams {
    fn default() -> Self {
        TrackParams {
            p2_frequency_hz: d_p2(),
            p2_damping_ratio: d_p2_zeta(),
            rail_mass_kg: d_rail_mass(),
        }
    }
}

/// Side in the direction of increasing chainage, as written in the scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SideName {
    Left,
    Right,
}

impl SideName {
    pub fn side(self) -> Side {
        match self {
            SideName::Left => Side::Left,
            SideName::Right => Side::Right,
        }
    }
}

/// Sensor axis; only the vertical axis is modelled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum AxisName {
    #[default]
    Vertical,
}

#[derive(Debug, Clone, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Sensors {
    #[serde(default)]
    pub axle_box: Vec<AxleBoxSensor>,
    #[serde(default)]
    pub rail: Vec<RailSensor>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AxleBoxSensor {
    pub id: String,
    pub wheelset: u16,
    pub side: SideName,
    #[serde(default)]
    pub axis: AxisName,
    #[serde(default)]
    pub noise_rms_mps2: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RailSensor {
    pub id: String,
    pub side: SideName,
    pub chainage_m: f64,
    #[serde(default)]
    pub axis: AxisName,
    #[serde(default)]
    pub noise_rms_mps2: f64,
    #[serde(default = "d_decay")]
    pub decay_db_per_m: f64,
    #[serde(default = "d_window")]
    pub window_m: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Roughness {
    #[serde(default = "d_grid")]
    pub grid_mm: f64,
    #[serde(default)]
    pub broadband: Option<Broadband>,
    #[serde(default)]
    pub corrugation: Vec<Corrugation>,
}

impl Default for Roughness {
    fn default() -> Self {
        Roughness {
            grid_mm: d_grid(),
            broadband: None,
            corrugation: Vec::new(),
        }
    }
}

/// Broadband rail roughness: one-third-octave band level
/// L(λ) = level_db_at_100mm + slope_db_per_decade·log10(λ / 100 mm) dB re 1 µm.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Broadband {
    pub level_db_at_100mm: f64,
    pub slope_db_per_decade: f64,
    pub min_wavelength_mm: f64,
    pub max_wavelength_mm: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Corrugation {
    pub section: String,
    pub rail: Rail,
    pub wavelength_mm: f64,
    /// Half the peak-to-peak depth, µm.
    pub amplitude_um: f64,
    #[serde(default = "d_taper")]
    pub taper_m: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FrequencyFixed {
    pub section: String,
    pub rail: Rail,
    pub frequency_hz: f64,
    pub amplitude_mps2: f64,
    /// Relative rms of the slow amplitude wander (Ornstein–Uhlenbeck, 2 s time constant).
    #[serde(default = "d_wander_amp")]
    pub amplitude_wander: f64,
    /// Phase random walk, rad/√s.
    #[serde(default = "d_wander_phase")]
    pub phase_wander_rad_per_sqrt_s: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct VehicleSignatures {
    #[serde(default)]
    pub wheel_oor: Vec<WheelOor>,
    #[serde(default)]
    pub gear_mesh: Option<GearMesh>,
    #[serde(default)]
    pub wheel_flat: Vec<WheelFlat>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WheelOor {
    pub wheelset: u16,
    pub side: SideName,
    pub order: u32,
    pub amplitude_um: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GearMesh {
    pub amplitude_mps2: f64,
    /// Motored wheelsets (1-based); default: all.
    #[serde(default)]
    pub wheelsets: Option<Vec<u16>>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WheelFlat {
    pub wheelset: u16,
    pub side: SideName,
    pub depth_mm: f64,
    pub length_mm: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Damage {
    #[serde(default)]
    pub dropouts: Vec<Dropout>,
    #[serde(default)]
    pub nan_samples: Vec<NanSamples>,
    #[serde(default)]
    pub sample_rate_changes: Vec<RateChange>,
    #[serde(default)]
    pub position_gaps: Vec<PositionGap>,
    #[serde(default)]
    pub clock_jumps: Vec<ClockJump>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Dropout {
    pub sensor: String,
    pub start_s: f64,
    pub duration_s: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct NanSamples {
    pub sensor: String,
    pub time_s: f64,
    pub count: usize,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RateChange {
    pub sensor: String,
    pub time_s: f64,
    pub sample_rate_hz: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PositionGap {
    pub start_s: f64,
    pub duration_s: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ClockJump {
    pub time_s: f64,
    pub jump_s: f64,
    /// Only this sensor's stamps (or `position`); default: every stream.
    #[serde(default)]
    pub sensor: Option<String>,
}

fn in_range(v: f64, lo: f64, hi: f64) -> bool {
    v.is_finite() && v >= lo && v <= hi
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &std::path::Path) -> Result<Scenario, SimError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| SimError::Scenario {
            file: file.clone(),
            key: "(file)".into(),
            message: format!("cannot read: {e}"),
        })?;
        Scenario::parse(&file, &text)
    }

    /// Parses scenario YAML and checks everything that does not need the line.
    pub fn parse(file: &str, text: &str) -> Result<Scenario, SimError> {
        let mut s: Scenario = crate::yaml::from_str(text).map_err(|e| {
            let c = crate::config::yaml_error(file, e);
            SimError::Scenario {
                file: c.file,
                key: c.key,
                message: c.message,
            }
        })?;
        s.file = file.to_string();
        s.validate()?;
        Ok(s)
    }

    /// The file name used in error messages.
    pub fn file(&self) -> &str {
        &self.file
    }

    pub(crate) fn err(&self, key: impl Into<String>, message: impl Into<String>) -> SimError {
        SimError::Scenario {
            file: self.file.clone(),
            key: key.into(),
            message: message.into(),
        }
    }

    fn validate(&self) -> Result<(), SimError> {
        let e = |k: &str, m: String| Err(self.err(k, m));
        if !in_range(self.sample_rate_hz, 1000.0, 200_000.0) {
            return e(
                "sample_rate_hz",
                format!("must be in 1000..200000 Hz, got {}", self.sample_rate_hz),
            );
        }
        if !(16..=65536).contains(&self.chunk_len) {
            return e(
                "chunk_len",
                format!("must be in 16..65536 samples, got {}", self.chunk_len),
            );
        }
        if !(1..=16).contains(&self.oversample) {
            return e(
                "oversample",
                format!("must be in 1..16, got {}", self.oversample),
            );
        }
        if !(self.position_rate_hz > 0.0 && self.position_rate_hz <= 1000.0) {
            return e(
                "position_rate_hz",
                format!("must be in (0, 1000] Hz, got {}", self.position_rate_hz),
            );
        }
        if !in_range(self.latency_ms, 0.0, 1000.0) {
            return e(
                "latency_ms",
                format!("must be in 0..1000 ms, got {}", self.latency_ms),
            );
        }
        if let (Some(a), Some(b)) = (self.start_m, self.end_m) {
            if !(a.is_finite() && b.is_finite() && b > a) {
                return e(
                    "end_m",
                    format!("must be greater than start_m ({a} .. {b})"),
                );
            }
        }
        if let Some(d) = self.duration_s {
            if !(d.is_finite() && d > 0.0 && d <= 7200.0) {
                return e("duration_s", format!("must be in (0, 7200] s, got {d}"));
            }
        }
        if self.speed_profile.is_empty() {
            return e(
                "speed_profile",
                "must list at least one {chainage_m, speed_kmh} point".into(),
            );
        }
        for (i, p) in self.speed_profile.iter().enumerate() {
            if !p.chainage_m.is_finite() {
                return e(
                    &format!("speed_profile[{i}].chainage_m"),
                    "must be a finite number".into(),
                );
            }
            if i > 0 && p.chainage_m <= self.speed_profile[i - 1].chainage_m {
                return e(
                    &format!("speed_profile[{i}].chainage_m"),
                    "must be strictly increasing".into(),
                );
            }
            if !in_range(p.speed_kmh, 1.0, 400.0) {
                return e(
                    &format!("speed_profile[{i}].speed_kmh"),
                    format!(
                        "must be in 1..400 km/h (the train never stops), got {}",
                        p.speed_kmh
                    ),
                );
            }
        }
        let t = &self.track;
        if !in_range(t.p2_frequency_hz, 20.0, 200.0) {
            return e(
                "track.p2_frequency_hz",
                format!("must be in 20..200 Hz, got {}", t.p2_frequency_hz),
            );
        }
        if !in_range(t.p2_damping_ratio, 0.01, 1.0) {
            return e(
                "track.p2_damping_ratio",
                format!("must be in 0.01..1, got {}", t.p2_damping_ratio),
            );
        }
        if !in_range(t.rail_mass_kg, 10.0, 2000.0) {
            return e(
                "track.rail_mass_kg",
                format!("must be in 10..2000 kg, got {}", t.rail_mass_kg),
            );
        }
        let n_sensors = self.sensors.axle_box.len() + self.sensors.rail.len();
        if n_sensors == 0 {
            return e("sensors", "must list at least one sensor".into());
        }
        let mut ids: Vec<&str> = Vec::new();
        for (i, s) in self.sensors.axle_box.iter().enumerate() {
            let k = |f: &str| format!("sensors.axle_box[{i}].{f}");
            if s.id.trim().is_empty() || ids.contains(&s.id.as_str()) || s.id == "position" {
                return e(
                    &k("id"),
                    format!(
                        "must be a unique non-empty name other than `position`, got `{}`",
                        s.id
                    ),
                );
            }
            ids.push(&s.id);
            if s.wheelset == 0 {
                return e(&k("wheelset"), "must be >= 1 (1 = leading)".into());
            }
            if !in_range(s.noise_rms_mps2, 0.0, 1000.0) {
                return e(&k("noise_rms_mps2"), "must be in 0..1000 m/s^2".into());
            }
        }
        for (i, s) in self.sensors.rail.iter().enumerate() {
            let k = |f: &str| format!("sensors.rail[{i}].{f}");
            if s.id.trim().is_empty() || ids.contains(&s.id.as_str()) || s.id == "position" {
                return e(
                    &k("id"),
                    format!(
                        "must be a unique non-empty name other than `position`, got `{}`",
                        s.id
                    ),
                );
            }
            ids.push(&s.id);
            if !s.chainage_m.is_finite() {
                return e(&k("chainage_m"), "must be a finite number".into());
            }
            if !in_range(s.noise_rms_mps2, 0.0, 1000.0) {
                return e(&k("noise_rms_mps2"), "must be in 0..1000 m/s^2".into());
            }
            if !in_range(s.decay_db_per_m, 0.0, 40.0) {
                return e(&k("decay_db_per_m"), "must be in 0..40 dB/m".into());
            }
            if !(s.window_m > 0.0 && s.window_m <= 500.0) {
                return e(&k("window_m"), "must be in (0, 500] m".into());
            }
        }
        let r = &self.roughness;
        if !(r.grid_mm > 0.05 && r.grid_mm <= 10.0) {
            return e(
                "roughness.grid_mm",
                format!("must be in (0.05, 10] mm, got {}", r.grid_mm),
            );
        }
        if let Some(b) = &r.broadband {
            let k = |f: &str| format!("roughness.broadband.{f}");
            if !in_range(b.level_db_at_100mm, -60.0, 60.0) {
                return e(
                    &k("level_db_at_100mm"),
                    "must be in -60..60 dB re 1 um".into(),
                );
            }
            if !in_range(b.slope_db_per_decade, -40.0, 40.0) {
                return e(
                    &k("slope_db_per_decade"),
                    "must be in -40..40 dB/decade".into(),
                );
            }
            if !(b.min_wavelength_mm.is_finite() && b.min_wavelength_mm >= 4.0 * r.grid_mm) {
                return e(
                    &k("min_wavelength_mm"),
                    format!(
                        "must be at least 4 x roughness.grid_mm = {} mm, got {}",
                        4.0 * r.grid_mm,
                        b.min_wavelength_mm
                    ),
                );
            }
            if !(b.max_wavelength_mm.is_finite()
                && b.max_wavelength_mm > b.min_wavelength_mm
                && b.max_wavelength_mm <= 10_000.0)
            {
                return e(
                    &k("max_wavelength_mm"),
                    "must be greater than min_wavelength_mm and at most 10000 mm".into(),
                );
            }
        }
        for (i, c) in r.corrugation.iter().enumerate() {
            let k = |f: &str| format!("roughness.corrugation[{i}].{f}");
            if !(c.wavelength_mm.is_finite()
                && c.wavelength_mm >= 4.0 * r.grid_mm
                && c.wavelength_mm <= 2000.0)
            {
                return e(
                    &k("wavelength_mm"),
                    format!(
                        "must be in {}..2000 mm (at least 4 x roughness.grid_mm), got {}",
                        4.0 * r.grid_mm,
                        c.wavelength_mm
                    ),
                );
            }
            if !in_range(c.amplitude_um, 0.0, 1000.0) {
                return e(&k("amplitude_um"), "must be in 0..1000 um".into());
            }
            if !in_range(c.taper_m, 0.0, 100.0) {
                return e(&k("taper_m"), "must be in 0..100 m".into());
            }
        }
        for (i, f) in self.frequency_fixed.iter().enumerate() {
            let k = |x: &str| format!("frequency_fixed[{i}].{x}");
            if !(f.frequency_hz > 0.0 && f.frequency_hz < 0.45 * self.sample_rate_hz) {
                return e(
                    &k("frequency_hz"),
                    format!(
                        "must be in (0, {}) Hz (0.45 x sample rate), got {}",
                        0.45 * self.sample_rate_hz,
                        f.frequency_hz
                    ),
                );
            }
            if !in_range(f.amplitude_mps2, 0.0, 10_000.0) {
                return e(&k("amplitude_mps2"), "must be in 0..10000 m/s^2".into());
            }
            if !in_range(f.amplitude_wander, 0.0, 0.5) {
                return e(&k("amplitude_wander"), "must be in 0..0.5".into());
            }
            if !in_range(f.phase_wander_rad_per_sqrt_s, 0.0, 10.0) {
                return e(&k("phase_wander_rad_per_sqrt_s"), "must be in 0..10".into());
            }
        }
        let vs = &self.vehicle_signatures;
        for (i, o) in vs.wheel_oor.iter().enumerate() {
            let k = |x: &str| format!("vehicle_signatures.wheel_oor[{i}].{x}");
            if o.wheelset == 0 {
                return e(&k("wheelset"), "must be >= 1 (1 = leading)".into());
            }
            if !(1..=100).contains(&o.order) {
                return e(&k("order"), format!("must be in 1..100, got {}", o.order));
            }
            if !in_range(o.amplitude_um, 0.0, 1000.0) {
                return e(&k("amplitude_um"), "must be in 0..1000 um".into());
            }
        }
        for (i, f) in vs.wheel_flat.iter().enumerate() {
            let k = |x: &str| format!("vehicle_signatures.wheel_flat[{i}].{x}");
            if f.wheelset == 0 {
                return e(&k("wheelset"), "must be >= 1 (1 = leading)".into());
            }
            if !(f.depth_mm > 0.0 && f.depth_mm <= 5.0) {
                return e(&k("depth_mm"), "must be in (0, 5] mm".into());
            }
            if !(f.length_mm >= 4.0 * r.grid_mm && f.length_mm <= 200.0) {
                return e(
                    &k("length_mm"),
                    format!(
                        "must be in {}..200 mm (at least 4 x roughness.grid_mm)",
                        4.0 * r.grid_mm
                    ),
                );
            }
        }
        if let Some(g) = &vs.gear_mesh {
            if !in_range(g.amplitude_mps2, 0.0, 10_000.0) {
                return e(
                    "vehicle_signatures.gear_mesh.amplitude_mps2",
                    "must be in 0..10000 m/s^2".into(),
                );
            }
            if let Some(w) = &g.wheelsets {
                if w.contains(&0) {
                    return e(
                        "vehicle_signatures.gear_mesh.wheelsets",
                        "wheelsets are numbered from 1".into(),
                    );
                }
            }
        }
        let d = &self.damage;
        let known = |s: &str| ids.contains(&s);
        for (i, x) in d.dropouts.iter().enumerate() {
            let k = |f: &str| format!("damage.dropouts[{i}].{f}");
            if !known(&x.sensor) {
                return e(&k("sensor"), format!("unknown sensor `{}`", x.sensor));
            }
            if !(x.start_s >= 0.0 && x.duration_s > 0.0 && x.duration_s.is_finite()) {
                return e(
                    &k("duration_s"),
                    "needs start_s >= 0 and duration_s > 0".into(),
                );
            }
        }
        for (i, x) in d.nan_samples.iter().enumerate() {
            let k = |f: &str| format!("damage.nan_samples[{i}].{f}");
            if !known(&x.sensor) {
                return e(&k("sensor"), format!("unknown sensor `{}`", x.sensor));
            }
            if !(x.time_s >= 0.0 && x.time_s.is_finite()) {
                return e(&k("time_s"), "must be >= 0 s".into());
            }
            if x.count == 0 {
                return e(&k("count"), "must be >= 1".into());
            }
        }
        for (i, x) in d.sample_rate_changes.iter().enumerate() {
            let k = |f: &str| format!("damage.sample_rate_changes[{i}].{f}");
            if !known(&x.sensor) {
                return e(&k("sensor"), format!("unknown sensor `{}`", x.sensor));
            }
            if !(x.time_s >= 0.0 && x.time_s.is_finite()) {
                return e(&k("time_s"), "must be >= 0 s".into());
            }
            let ratio = self.sample_rate_hz / x.sample_rate_hz;
            let n = ratio.round();
            if !(x.sample_rate_hz > 0.0
                && (ratio - n).abs() < 1e-9
                && n >= 1.0
                && self.chunk_len.is_multiple_of(n as usize))
            {
                return e(
                    &k("sample_rate_hz"),
                    format!(
                        "must be sample_rate_hz / n with n an integer dividing chunk_len {}, got {}",
                        self.chunk_len, x.sample_rate_hz
                    ),
                );
            }
        }
        for (i, x) in d.position_gaps.iter().enumerate() {
            if !(x.start_s >= 0.0 && x.duration_s > 0.0 && x.duration_s.is_finite()) {
                return e(
                    &format!("damage.position_gaps[{i}].duration_s"),
                    "needs start_s >= 0 and duration_s > 0".into(),
                );
            }
        }
        for (i, x) in d.clock_jumps.iter().enumerate() {
            let k = |f: &str| format!("damage.clock_jumps[{i}].{f}");
            if !(x.time_s >= 0.0 && x.time_s.is_finite()) {
                return e(&k("time_s"), "must be >= 0 s".into());
            }
            if !(x.jump_s > 0.0 && x.jump_s.is_finite()) {
                return e(
                    &k("jump_s"),
                    "must be > 0 s (a jump backwards by this much)".into(),
                );
            }
            if let Some(s) = &x.sensor {
                if !(known(s) || s == "position") {
                    return e(
                        &k("sensor"),
                        format!("unknown sensor `{s}` (or `position`)"),
                    );
                }
            }
        }
        Ok(())
    }

    /// Checks the scenario against the line; returns the run's chainage range.
    pub(crate) fn check(&self, line: &Line) -> Result<(f64, f64), SimError> {
        let e = |k: &str, m: String| Err(self.err(k, m));
        let (Some(first), Some(last)) = (line.sections.first(), line.sections.last()) else {
            return e("(line)", "the line has no sections".into());
        };
        let start = self.start_m.unwrap_or(first.start_m);
        let end = self.end_m.unwrap_or(last.end_m);
        if start < first.start_m || start >= last.end_m {
            return e(
                "start_m",
                format!(
                    "must lie on the line ({} .. {} m), got {start}",
                    first.start_m, last.end_m
                ),
            );
        }
        if end > last.end_m || end <= start {
            return e(
                "end_m",
                format!(
                    "must lie on the line after start_m ({start} .. {} m), got {end}",
                    last.end_m
                ),
            );
        }
        let v = &line.vehicle;
        let n_ws = v.wheelset_offsets_m.len() as u16;
        let ws_ok = |w: u16| w >= 1 && w <= n_ws;
        for (i, s) in self.sensors.axle_box.iter().enumerate() {
            if !ws_ok(s.wheelset) {
                return e(
                    &format!("sensors.axle_box[{i}].wheelset"),
                    format!("the vehicle has wheelsets 1..{n_ws}, got {}", s.wheelset),
                );
            }
        }
        for (i, s) in self.sensors.rail.iter().enumerate() {
            if s.chainage_m < start || s.chainage_m > end {
                return e(
                    &format!("sensors.rail[{i}].chainage_m"),
                    format!(
                        "must lie in the run {start} .. {end} m, got {}",
                        s.chainage_m
                    ),
                );
            }
        }
        let section = |k: &str, id: &str| -> Result<usize, SimError> {
            line.sections
                .iter()
                .position(|s| s.id == id)
                .ok_or_else(|| {
                    let known: Vec<&str> = line.sections.iter().map(|s| s.id.as_str()).collect();
                    self.err(
                        k,
                        format!("unknown section `{id}`; the line has {}", known.join(", ")),
                    )
                })
        };
        let rail_ok = |k: &str, idx: usize, rail: Rail| -> Result<(), SimError> {
            let rails = line.sections[idx].rails();
            if rails.contains(&rail) {
                Ok(())
            } else {
                Err(self.err(
                    k,
                    format!(
                        "rail `{rail}` does not exist in section `{}`: expected {} or {}",
                        line.sections[idx].id, rails[0], rails[1]
                    ),
                ))
            }
        };
        let v_max = self
            .speed_profile
            .iter()
            .map(|p| p.speed_kmh / 3.6)
            .fold(0.0, f64::max);
        let f_lim = 0.45 * self.sample_rate_hz;
        for (i, c) in self.roughness.corrugation.iter().enumerate() {
            let k = format!("roughness.corrugation[{i}]");
            let idx = section(&format!("{k}.section"), &c.section)?;
            rail_ok(&format!("{k}.rail"), idx, c.rail)?;
            if 2.0 * c.taper_m > line.sections[idx].length_m() {
                return e(
                    &format!("{k}.taper_m"),
                    "two tapers are longer than the section".into(),
                );
            }
            if v_max / (c.wavelength_mm * 1e-3) > f_lim {
                return e(
                    &format!("{k}.wavelength_mm"),
                    format!(
                        "at the top speed {:.1} m/s it excites {:.0} Hz, above 0.45 x sample rate",
                        v_max,
                        v_max / (c.wavelength_mm * 1e-3)
                    ),
                );
            }
        }
        if let Some(b) = &self.roughness.broadband {
            let f = v_max / (b.min_wavelength_mm * 1e-3);
            if f > f_lim {
                return e(
                    "roughness.broadband.min_wavelength_mm",
                    format!(
                        "at the top speed {v_max:.1} m/s it excites {f:.0} Hz, above 0.45 x sample rate"
                    ),
                );
            }
        }
        for (i, f) in self.frequency_fixed.iter().enumerate() {
            let k = format!("frequency_fixed[{i}]");
            let idx = section(&format!("{k}.section"), &f.section)?;
            rail_ok(&format!("{k}.rail"), idx, f.rail)?;
        }
        let vs = &self.vehicle_signatures;
        let circ = v.wheel_circumference_m();
        for (i, o) in vs.wheel_oor.iter().enumerate() {
            if !ws_ok(o.wheelset) {
                return e(
                    &format!("vehicle_signatures.wheel_oor[{i}].wheelset"),
                    format!("the vehicle has wheelsets 1..{n_ws}, got {}", o.wheelset),
                );
            }
            if circ / (o.order as f64) < 4.0 * self.roughness.grid_mm * 1e-3 {
                return e(
                    &format!("vehicle_signatures.wheel_oor[{i}].order"),
                    "wavelength 2 pi R / order is below 4 x roughness.grid_mm".into(),
                );
            }
        }
        for (i, f) in vs.wheel_flat.iter().enumerate() {
            if !ws_ok(f.wheelset) {
                return e(
                    &format!("vehicle_signatures.wheel_flat[{i}].wheelset"),
                    format!("the vehicle has wheelsets 1..{n_ws}, got {}", f.wheelset),
                );
            }
        }
        if let Some(g) = &vs.gear_mesh {
            if v.gear_mesh_wavelength_m().is_none() {
                return e(
                    "vehicle_signatures.gear_mesh",
                    "the vehicle has no gear (gear_teeth is null): a trailer has no gear mesh"
                        .into(),
                );
            }
            for w in g.wheelsets.iter().flatten() {
                if !ws_ok(*w) {
                    return e(
                        "vehicle_signatures.gear_mesh.wheelsets",
                        format!("the vehicle has wheelsets 1..{n_ws}, got {w}"),
                    );
                }
            }
        }
        Ok((start, end))
    }
}
