//! The truth of a simulated run (role: source, its answer key): the types of [`Truth`] — the
//! run's parameters, where each sensor is, and for every wheelset passing a section and for the
//! train passing each wayside sensor the hidden components with the frequency and amplitude at
//! which they must show up — and their computation from the line, the scenario, the contact
//! model and the motion. Frequencies in Hz, wavelengths in mm, roughness in µm, acceleration in
//! m/s².

use super::{ContactModel, Damage, Motion, Scenario, SideName};
use crate::config::{Line, Rail, Side};
use serde::Serialize;

/// Where a sensor is.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SensorTruth {
    pub id: String,
    /// `axle_box` | `rail`.
    pub location: &'static str,
    pub side: SideName,
    /// 1-based; 0 for rail sensors.
    pub wheelset: u16,
    /// Rail sensors: mounting chainage; axle box: None.
    pub chainage_m: Option<f64>,
}

/// Kind of a hidden spectral component.
#[derive(Debug, Clone, Copy, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ComponentKind {
    /// Rail corrugation: wavelength-fixed, f = v/λ.
    Corrugation,
    /// Frequency-fixed self-excited vibration.
    FrequencyFixed,
    /// P2 resonance of the wheel-track model (broadband response peak).
    P2Resonance,
    /// Wheel out-of-roundness of order n: f = v·n/(2πR).
    WheelOor,
    /// Wheel flat: once per revolution, f = v/(2πR) and harmonics.
    WheelFlat,
    /// Gear mesh: f = v·teeth/(2πR).
    GearMesh,
}

/// One hidden component as it must appear in one passage.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Component {
    pub kind: ComponentKind,
    /// At the passage's mean speed for wavelength-fixed kinds.
    pub frequency_hz: f64,
    /// Along the track (None for frequency-fixed kinds).
    pub wavelength_mm: Option<f64>,
    /// Roughness amplitude (corrugation, OOR; flat: depth), µm.
    pub amplitude_um: Option<f64>,
    /// Acceleration amplitude at the sensor: given (frequency-fixed, gear mesh) or expected
    /// from the closed-form transfer at `frequency_hz` (corrugation, OOR).
    pub amplitude_mps2: Option<f64>,
}

/// One rail of one passage.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct RailPassage {
    pub rail: Rail,
    pub side: SideName,
    /// Axle-box sensors of this wheelset on this side.
    pub sensor_ids: Vec<String>,
    pub components: Vec<Component>,
}

/// One wheelset passing one section.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Passage {
    pub section_id: String,
    pub wheelset: u16,
    /// The part of the section this wheelset covered during the run.
    pub start_m: f64,
    pub end_m: f64,
    /// True when the wheelset ran the whole section.
    pub complete: bool,
    pub t_enter_s: f64,
    pub t_exit_s: f64,
    /// (end_m − start_m)/(t_exit − t_enter).
    pub mean_speed_mps: f64,
    pub rails: Vec<RailPassage>,
}

/// The train passing a wayside rail sensor.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct WaysidePassage {
    pub sensor_id: String,
    pub section_id: Option<String>,
    pub rail: Option<Rail>,
    pub t_first_axle_s: f64,
    pub t_last_axle_s: f64,
    pub speed_mps: f64,
    pub components: Vec<Component>,
}

/// What the simulator hid and where it must be found.
#[derive(Debug, Clone, Serialize)]
pub struct Truth {
    pub line_id: String,
    pub seed: u64,
    pub start_time_ns: u64,
    pub sample_rate_hz: f64,
    pub chunk_len: usize,
    pub oversample: usize,
    pub position_rate_hz: f64,
    pub start_m: f64,
    pub end_m: f64,
    pub duration_s: f64,
    /// Samples per sensor stream before damage (axle-box sensors).
    pub n_samples: u64,
    pub model: ContactModel,
    /// rms of the broadband rail roughness (each rail), µm; None without broadband.
    pub broadband_rms_um: Option<f64>,
    pub sensors: Vec<SensorTruth>,
    pub passages: Vec<Passage>,
    pub wayside_passages: Vec<WaysidePassage>,
    /// Messages handed to the sink, by kind.
    pub n_accel_messages: u64,
    pub n_position_messages: u64,
    pub damage: Damage,
}

/// Wavelength-fixed and frequency-fixed components on `rail` of section `si` at speed `v`.
fn components(
    line: &Line,
    scenario: &Scenario,
    model: &ContactModel,
    si: usize,
    side: Side,
    wheelset: Option<u16>,
    v: f64,
) -> Vec<Component> {
    let sec = &line.sections[si];
    let rail = sec.rail_for_side(side);
    let vehicle = &line.vehicle;
    let circ = vehicle.wheel_circumference_m();
    let mut out = Vec::new();
    for c in &scenario.roughness.corrugation {
        if c.section == sec.id && c.rail == rail {
            let f = v / (c.wavelength_mm * 1e-3);
            out.push(Component {
                kind: ComponentKind::Corrugation,
                frequency_hz: f,
                wavelength_mm: Some(c.wavelength_mm),
                amplitude_um: Some(c.amplitude_um),
                amplitude_mps2: Some(model.transfer(f).0.norm() * c.amplitude_um * 1e-6),
            });
        }
    }
    let Some(k) = wheelset else {
        return out;
    };
    for f in &scenario.frequency_fixed {
        if f.section == sec.id && f.rail == rail {
            out.push(Component {
                kind: ComponentKind::FrequencyFixed,
                frequency_hz: f.frequency_hz,
                wavelength_mm: None,
                amplitude_um: None,
                amplitude_mps2: Some(f.amplitude_mps2),
            });
        }
    }
    out.push(Component {
        kind: ComponentKind::P2Resonance,
        frequency_hz: model.p2_frequency_hz,
        wavelength_mm: None,
        amplitude_um: None,
        amplitude_mps2: None,
    });
    let sig = &scenario.vehicle_signatures;
    for o in &sig.wheel_oor {
        if o.wheelset == k && o.side.side() == side {
            let lam = circ / o.order as f64;
            let f = v / lam;
            out.push(Component {
                kind: ComponentKind::WheelOor,
                frequency_hz: f,
                wavelength_mm: Some(lam * 1e3),
                amplitude_um: Some(o.amplitude_um),
                amplitude_mps2: Some(model.transfer(f).0.norm() * o.amplitude_um * 1e-6),
            });
        }
    }
    for fl in &sig.wheel_flat {
        if fl.wheelset == k && fl.side.side() == side {
            out.push(Component {
                kind: ComponentKind::WheelFlat,
                frequency_hz: v / circ,
                wavelength_mm: Some(circ * 1e3),
                amplitude_um: Some(fl.depth_mm * 1e3),
                amplitude_mps2: None,
            });
        }
    }
    if let (Some(g), Some(lam)) = (&sig.gear_mesh, vehicle.gear_mesh_wavelength_m()) {
        if g.wheelsets.as_ref().is_none_or(|w| w.contains(&k)) {
            out.push(Component {
                kind: ComponentKind::GearMesh,
                frequency_hz: v / lam,
                wavelength_mm: Some(lam * 1e3),
                amplitude_um: None,
                amplitude_mps2: Some(g.amplitude_mps2),
            });
        }
    }
    out
}

/// Every wheelset with an axle-box sensor passing every section it (partly) covered in the run.
pub(super) fn passages(
    line: &Line,
    scenario: &Scenario,
    model: &ContactModel,
    motion: &Motion,
    start_m: f64,
    duration: f64,
) -> Vec<Passage> {
    let mut ws: Vec<u16> = scenario
        .sensors
        .axle_box
        .iter()
        .map(|s| s.wheelset)
        .collect();
    ws.sort();
    ws.dedup();
    let x_end = motion.at(duration).0;
    let mut out = Vec::new();
    for &k in &ws {
        let off = line.vehicle.wheelset_offsets_m[k as usize - 1];
        let (lo, hi) = (start_m - off, x_end - off);
        for (si, sec) in line.sections.iter().enumerate() {
            let a = sec.start_m.max(lo);
            let b = sec.end_m.min(hi);
            if b <= a {
                continue;
            }
            let t_a = motion.time_at(a + off);
            let t_b = motion.time_at(b + off);
            let v = (b - a) / (t_b - t_a);
            let rails = [Side::Left, Side::Right]
                .into_iter()
                .map(|side| RailPassage {
                    rail: sec.rail_for_side(side),
                    side: match side {
                        Side::Left => SideName::Left,
                        Side::Right => SideName::Right,
                    },
                    sensor_ids: scenario
                        .sensors
                        .axle_box
                        .iter()
                        .filter(|s| s.wheelset == k && s.side.side() == side)
                        .map(|s| s.id.clone())
                        .collect(),
                    components: components(line, scenario, model, si, side, Some(k), v),
                })
                .collect();
            out.push(Passage {
                section_id: sec.id.clone(),
                wheelset: k,
                start_m: a,
                end_m: b,
                complete: a == sec.start_m && b == sec.end_m,
                t_enter_s: t_a,
                t_exit_s: t_b,
                mean_speed_mps: v,
                rails,
            });
        }
    }
    out
}

/// The train passing each wayside rail sensor.
pub(super) fn wayside(
    line: &Line,
    scenario: &Scenario,
    model: &ContactModel,
    motion: &Motion,
) -> Vec<WaysidePassage> {
    let max_offset = line
        .vehicle
        .wheelset_offsets_m
        .last()
        .copied()
        .unwrap_or(0.0);
    scenario
        .sensors
        .rail
        .iter()
        .map(|s| {
            let t_a = motion.time_at(s.chainage_m);
            let t_b = motion.time_at(s.chainage_m + max_offset);
            let si = line.section_at(s.chainage_m);
            let side = s.side.side();
            WaysidePassage {
                sensor_id: s.id.clone(),
                section_id: si.map(|i| line.sections[i].id.clone()),
                rail: si.map(|i| line.sections[i].rail_for_side(side)),
                t_first_axle_s: t_a,
                t_last_axle_s: t_b,
                speed_mps: if t_b > t_a {
                    max_offset / (t_b - t_a)
                } else {
                    0.0
                },
                components: si
                    .map(|i| {
                        let v = motion.at(t_a).1;
                        components(line, scenario, model, i, side, None, v)
                    })
                    .unwrap_or_default(),
            }
        })
        .collect()
}
