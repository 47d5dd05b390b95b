//! Judging of analysed passages and the messages made from the verdicts: section records
//! (`sections.jsonl`), corrugation alerts and withdrawals (with the contract's `alert_id`
//! rule), per-section spectrum messages and the run's diagnostics.
//!
//! Role: pure; every function takes values and returns values. Used by the [`Monitor`]
//! (`super::Monitor`) for every front end.

use super::Analysed;
use crate::config::{Analysis, Line, Rail, Side};
use crate::judge::signatures::{self, SignatureSet};
use crate::judge::{self, JudgeInput, Level, ModeTable, Verdict};
use crate::msg::{
    CorrugationAlert, DiagnosticArray, DiagnosticStatus, Header, KeyValue, SectionSpectrum, Time,
};
use crate::section::{Location, Passage};
use crate::spectra::{DominantPeak, PassageSpectra, PeakKind};
use serde::Serialize;

/// One line of `sections.jsonl`.
#[derive(Debug, Clone, Serialize)]
pub struct SectionRecord {
    pub line_id: String,
    pub section_id: String,
    pub passage: u32,
    pub rail: Rail,
    pub sensor_id: String,
    pub location: &'static str,
    pub wheelset: u16,
    pub chainage_start_m: f64,
    pub chainage_end_m: f64,
    pub radius_m: Option<f64>,
    pub track_form: String,
    pub traction: crate::config::Traction,
    pub t_start_s: f64,
    pub t_end_s: f64,
    pub speed_mps: f64,
    pub samples_used: usize,
    pub complete: bool,
    pub issues: Vec<String>,
    pub peaks: Vec<PeakRecord>,
    pub vehicle_signatures: Vec<PeakRecord>,
    pub roughness: Vec<crate::spectra::RoughnessBand>,
    pub roughness_excess_db: Option<f64>,
    pub matched_mode: Option<judge::MatchedMode>,
    pub level: Level,
    pub risk_score: f64,
    /// The peak the level rests on (the strongest that is neither a vehicle signature nor
    /// cross-talk from the other rail); null when none.
    pub dominant: Option<PeakRecord>,
    pub summary: String,
    pub error: Option<String>,
}

/// A peak as written to `sections.jsonl`.
#[derive(Debug, Clone, Serialize)]
pub struct PeakRecord {
    pub frequency_hz: f64,
    pub wavelength_mm: f64,
    pub psd_db: f64,
    pub prominence_db: f64,
    pub kind: PeakKind,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub signature: Option<signatures::SignatureKind>,
}

/// The passage's peaks with the vehicle signatures of `sigs` marked
/// ([`PeakKind::VehicleSignature`]); every peak is tested against the unmarked list.
pub fn mark_signatures(
    s: &PassageSpectra,
    sensor_id: &str,
    sigs: &SignatureSet,
) -> Vec<DominantPeak> {
    let mut peaks = s.peaks.clone();
    for p in &mut peaks {
        if sigs.explains(sensor_id, p, &s.peaks, &s.speeds) {
            p.kind = PeakKind::VehicleSignature;
        }
    }
    peaks
}

/// The key under which an axle-box passage's counterpart on the other rail is found:
/// (section, passage, wheelset, axis, side).
pub type RailKey = (usize, u32, u16, u8, Side);

/// The rail key of `p` (axle-box passages only), and that of its counterpart on the other
/// rail of the same wheelset.
pub fn rail_keys(p: &Passage) -> Option<(RailKey, RailKey)> {
    (p.sensor.location == Location::AxleBox).then(|| {
        let other = match p.sensor.side {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        };
        let k = |side| {
            (
                p.section_idx,
                p.passage_idx,
                p.sensor.wheelset,
                p.sensor.axis,
                side,
            )
        };
        (k(p.sensor.side), k(other))
    })
}

/// Judges one analysed passage: `peaks` are its peaks with the signatures marked (empty when
/// it was not analysed), `other`
/// the marked peaks of the other rail's sensor of the same wheelset in the same passage.
pub fn judge_record(
    line: &Line,
    a: &Analysed,
    peaks: &[DominantPeak],
    other: Option<&[DominantPeak]>,
    sigs: &SignatureSet,
    analysis: &Analysis,
    mode_table: Option<&ModeTable>,
) -> SectionRecord {
    let p = &a.passage;
    let section = &line.sections[p.section_idx];
    let spectra = a.result.as_ref().ok();
    let (verdict, error) = match &a.result {
        Ok(s) => {
            let input = JudgeInput {
                rail: a.rail,
                peaks,
                roughness_excess_db: s.roughness_excess_db,
                other_rail_peaks: other,
                complete: p.complete,
                speed_mps: s.speed_mps,
            };
            (judge::judge(&input, mode_table, &analysis.judge), None)
        }
        Err(e) => (
            Verdict {
                level: Level::None,
                risk_score: 0.0,
                dominant: None,
                matched_mode: None,
                crosstalk: vec![],
                summary: format!("{} rail: not analysed ({e})", a.rail),
            },
            Some(e.clone()),
        ),
    };
    let peak_rec = |q: &DominantPeak| PeakRecord {
        frequency_hz: q.frequency_hz,
        wavelength_mm: q.wavelength_mm,
        psd_db: q.psd_db,
        prominence_db: q.prominence_db,
        kind: q.kind,
        signature: (q.kind == PeakKind::VehicleSignature)
            .then(|| {
                sigs.matching(&p.sensor.sensor_id, q.wavelength_mm)
                    .map(|s| s.kind)
            })
            .flatten(),
    };
    let all = peaks;
    let (c0, c1) = chainage_span(line, p);
    SectionRecord {
        line_id: line.line_id.clone(),
        section_id: section.id.clone(),
        passage: p.passage_idx,
        rail: a.rail,
        sensor_id: p.sensor.sensor_id.clone(),
        location: match p.sensor.location {
            Location::AxleBox => "axle_box",
            Location::Rail => "rail",
        },
        wheelset: p.sensor.wheelset,
        chainage_start_m: c0,
        chainage_end_m: c1,
        radius_m: section.radius_m(),
        track_form: section.track_form_key.clone(),
        traction: section.traction,
        t_start_s: p.t_start,
        t_end_s: p.t_end,
        speed_mps: spectra.map(|s| s.speed_mps).unwrap_or(p.mean_speed_mps),
        samples_used: a.samples_used,
        complete: p.complete,
        issues: p.issues.clone(),
        peaks: all
            .iter()
            .filter(|q| q.kind != PeakKind::VehicleSignature)
            .map(peak_rec)
            .collect(),
        vehicle_signatures: all
            .iter()
            .filter(|q| q.kind == PeakKind::VehicleSignature)
            .map(peak_rec)
            .collect(),
        roughness: spectra.map(|s| s.roughness.clone()).unwrap_or_default(),
        roughness_excess_db: spectra.and_then(|s| s.roughness_excess_db),
        matched_mode: verdict.matched_mode.clone(),
        level: verdict.level,
        risk_score: verdict.risk_score,
        dominant: verdict.dominant.as_ref().map(peak_rec),
        summary: verdict.summary,
        error,
    }
}

/// Chainage range covered: the section for axle-box sensors, the sensor's position for rail
/// sensors.
fn chainage_span(line: &Line, p: &Passage) -> (f64, f64) {
    let s = &line.sections[p.section_idx];
    match p.sensor.location {
        Location::AxleBox => (s.start_m, s.end_m),
        Location::Rail => (p.sensor.mount_chainage_m, p.sensor.mount_chainage_m),
    }
}

/// Contract §1: the same run, section and rail give the same id, whatever the passage (a
/// later passage's alert updates the earlier one; the passage is told by the stamp). The run
/// is named by its reference time (the first stamp received), so a restarted node that sees
/// the same run again gives the same ids.
pub fn alert_id(line: &Line, run_start_ns: u64, section_idx: usize, rail: Rail) -> String {
    format!(
        "{}:{}:{}:{}",
        line.line_id, run_start_ns, line.sections[section_idx].id, rail
    )
}

/// The alert of one (section passage, rail) resting on record `r` (the worst sensor's),
/// decided at `decided_ns`.
pub fn alert(
    line: &Line,
    section_idx: usize,
    r: &SectionRecord,
    decided_ns: u64,
    run_start_ns: u64,
) -> CorrugationAlert {
    let section = &line.sections[section_idx];
    let top = r.dominant.as_ref();
    CorrugationAlert {
        header: Header {
            stamp: Time::from_nanos(decided_ns),
            frame_id: String::new(),
        },
        alert_id: alert_id(line, run_start_ns, section_idx, r.rail),
        line_id: line.line_id.clone(),
        section_id: section.id.clone(),
        chainage_start_m: section.start_m,
        chainage_end_m: section.end_m,
        rail: r.rail.as_str().to_string(),
        level: r.level.as_msg(),
        risk_score: r.risk_score,
        speed_mps: r.speed_mps,
        dominant_frequency_hz: top.map(|p| p.frequency_hz).unwrap_or(f64::NAN),
        wavelength_mm: top.map(|p| p.wavelength_mm).unwrap_or(f64::NAN),
        peak_psd_db: top.map(|p| p.psd_db).unwrap_or(f64::NAN),
        peak_prominence_db: top.map(|p| p.prominence_db).unwrap_or(f64::NAN),
        matched_mode_frequency_hz: r
            .matched_mode
            .as_ref()
            .map(|m| m.frequency_hz)
            .unwrap_or(f64::NAN),
        matched_mode_damping_ratio: r
            .matched_mode
            .as_ref()
            .map(|m| m.damping_ratio)
            .unwrap_or(f64::NAN),
        summary: format!(
            "Section {} ({:.0}–{:.0} m): {}",
            section.id, section.start_m, section.end_m, r.summary
        ),
    }
}

/// The withdrawal of `earlier` (same `alert_id`, level none) decided at `decided_ns`, with
/// the reason in its summary.
pub fn withdrawal(earlier: &CorrugationAlert, decided_ns: u64, why: &str) -> CorrugationAlert {
    CorrugationAlert {
        header: Header {
            stamp: Time::from_nanos(decided_ns),
            frame_id: String::new(),
        },
        level: Level::None.as_msg(),
        risk_score: 0.0,
        summary: format!(
            "Section {} {} rail: the alert of the passage decided at {:.3} s is withdrawn: {why}",
            earlier.section_id,
            earlier.rail,
            earlier.header.stamp.as_nanos() as f64 * 1e-9
        ),
        ..earlier.clone()
    }
}

/// An alert as a JSON object with the CorrugationAlert field names (NaN -> null).
pub fn alert_json(a: &CorrugationAlert) -> serde_json::Value {
    serde_json::to_value(a).unwrap_or(serde_json::Value::Null)
}

/// The per-section spectrum message of one analysed passage and its record.
pub fn spectrum_msg(line: &Line, a: &Analysed, r: &SectionRecord) -> SectionSpectrum {
    let s = a.result.as_ref().ok();
    let to_f32 = |p: Option<&crate::dsp::Psd>| {
        p.map(|p| p.values.iter().map(|&v| v as f32).collect())
            .unwrap_or_default()
    };
    let all_peaks: Vec<&PeakRecord> = r.peaks.iter().chain(&r.vehicle_signatures).collect();
    SectionSpectrum {
        header: Header {
            stamp: Time::from_nanos(a.passage.decided_log_time_ns),
            frame_id: String::new(),
        },
        line_id: line.line_id.clone(),
        section_id: r.section_id.clone(),
        passage: r.passage,
        rail: r.rail.as_str().to_string(),
        sensor_id: r.sensor_id.clone(),
        complete: r.complete,
        samples_used: r.samples_used as u32,
        speed_mps: r.speed_mps,
        time_bin_hz: s
            .and_then(|s| s.time_psd.as_ref())
            .map(|p| p.bin_width)
            .unwrap_or(0.0),
        time_psd: to_f32(s.and_then(|s| s.time_psd.as_ref())),
        distance_bin_per_m: s
            .and_then(|s| s.distance_psd.as_ref())
            .map(|p| p.bin_width)
            .unwrap_or(0.0),
        distance_psd: to_f32(s.and_then(|s| s.distance_psd.as_ref())),
        peak_frequency_hz: all_peaks.iter().map(|p| p.frequency_hz).collect(),
        peak_wavelength_mm: all_peaks.iter().map(|p| p.wavelength_mm).collect(),
        peak_psd_db: all_peaks.iter().map(|p| p.psd_db).collect(),
        peak_prominence_db: all_peaks.iter().map(|p| p.prominence_db).collect(),
        peak_kind: all_peaks.iter().map(|p| p.kind.as_msg()).collect(),
        roughness_band_wavelength_cm: r.roughness.iter().map(|b| b.wavelength_cm).collect(),
        roughness_level_db: r
            .roughness
            .iter()
            .map(|b| b.level_db.unwrap_or(f64::NAN))
            .collect(),
        roughness_limit_db: r.roughness.iter().map(|b| b.limit_db).collect(),
        level: r.level.as_msg(),
    }
}

/// What a diagnostics message summarises.
#[derive(Debug, Clone, Default)]
pub struct RunCounts {
    pub messages_read: u64,
    pub section_records: usize,
    pub alerts: usize,
    pub withdrawals: usize,
    pub input_errors: usize,
    pub warnings: usize,
    pub vehicle_signatures: usize,
}

/// The run's diagnostics (`diagnostic_msgs/DiagnosticArray`), stamped `t_ns`.
pub fn diagnostics(line: &Line, name: &str, c: &RunCounts, t_ns: u64) -> DiagnosticArray {
    let level = if c.input_errors > 0 {
        DiagnosticStatus::ERROR
    } else if c.warnings > 0 {
        DiagnosticStatus::WARN
    } else {
        DiagnosticStatus::OK
    };
    let kv = |k: &str, v: String| KeyValue {
        key: k.into(),
        value: v,
    };
    DiagnosticArray {
        header: Header {
            stamp: Time::from_nanos(t_ns),
            frame_id: String::new(),
        },
        status: vec![DiagnosticStatus {
            level,
            name: name.into(),
            message: format!(
                "{} section records, {} alerts, {} input errors",
                c.section_records, c.alerts, c.input_errors
            ),
            hardware_id: line.line_id.clone(),
            values: vec![
                kv("messages_read", c.messages_read.to_string()),
                kv("warnings", c.warnings.to_string()),
                kv("vehicle_signatures", c.vehicle_signatures.to_string()),
                kv("withdrawals", c.withdrawals.to_string()),
            ],
        }],
    }
}
