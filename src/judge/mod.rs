//! Judgement: one rail of one section passage -> level, risk score, dominant peak, summary.
//!
//! Role: pure function with a stable interface ([`judge`]); the FE mode tables plug in
//! through [`ModeTable`] (empty until the eigen-solver provides them: `matched_mode` stays
//! null). Vehicle signatures are recognised over the whole run by [`signatures`] before
//! judgement. Units: dB, Hz, mm.
//!
//! Rules (thresholds in `config/analysis.yaml`, `judge:`):
//! - candidate peaks are the passage's dominant peaks that are not vehicle signatures and
//!   not cross-talk (the same component on the other rail of the same wheelset, stronger
//!   there by at least `crosstalk_margin_db`: the axle carries it across);
//! - `advisory`: a candidate at least `advisory_prominence_db` above its baseline (a strong
//!   narrowband peak on a rail is at least an advisory);
//! - `warning`: prominence ≥ `warning_prominence_db`, or an advisory peak with the roughness
//!   level ≥ `warning_roughness_excess_db` above the ISO 3095 limit;
//! - `critical`: prominence ≥ `critical_prominence_db` and roughness excess ≥
//!   `critical_roughness_excess_db`;
//! - risk score in 0..1 from prominence and roughness excess (and |ζ| of a matched mode).

pub mod signatures;

use crate::config::{JudgeSettings, Rail};
use crate::spectra::{DominantPeak, PeakKind};
use serde::Serialize;

/// Alert level (`none` is not an alert).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Level {
    None,
    Advisory,
    Warning,
    Critical,
}

impl Level {
    pub fn as_msg(&self) -> u8 {
        match self {
            Level::None => 0,
            Level::Advisory => 1,
            Level::Warning => 2,
            Level::Critical => 3,
        }
    }
    pub fn as_str(&self) -> &'static str {
        match self {
            Level::None => "none",
            Level::Advisory => "advisory",
            Level::Warning => "warning",
            Level::Critical => "critical",
        }
    }
}

/// Which part of the system a mode's kinetic energy is in (fractions sum to 1).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Participation {
    /// Per rail name (inner/outer or left/right).
    pub rails: Vec<(Rail, f64)>,
    pub wheelset: f64,
    pub support: f64,
}

/// One mode of a section's friction-coupled model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mode {
    pub frequency_hz: f64,
    pub damping_ratio: f64,
    pub unstable: bool,
    pub participation: Participation,
}

/// The mode table of a section (empty until the FE eigen-solver exists).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct ModeTable {
    pub modes: Vec<Mode>,
}

/// A matched unstable mode.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MatchedMode {
    pub frequency_hz: f64,
    pub damping_ratio: f64,
    /// Kinetic-energy fraction of the judged rail in the mode.
    pub rail_participation: f64,
    /// Fractions of the wheelset and the support.
    pub wheelset_participation: f64,
    pub support_participation: f64,
    /// What moves in the mode, e.g. "inner rail and wheelset" (parts with ≥ 20 % of the
    /// modal kinetic energy, largest first).
    pub moving: String,
}

/// What the judge sees of one rail of one passage.
#[derive(Debug, Clone)]
pub struct JudgeInput<'a> {
    pub rail: Rail,
    pub peaks: &'a [DominantPeak],
    pub roughness_excess_db: Option<f64>,
    /// Peaks of the other rail's sensor on the same wheelset in the same passage, if any.
    pub other_rail_peaks: Option<&'a [DominantPeak]>,
    pub complete: bool,
    pub speed_mps: f64,
}

/// The judgement of one rail of one passage.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    pub level: Level,
    pub risk_score: f64,
    /// The peak the verdict rests on (the strongest candidate), if any.
    pub dominant: Option<DominantPeak>,
    pub matched_mode: Option<MatchedMode>,
    /// Indices (into the input peaks) judged cross-talk from the other rail.
    pub crosstalk: Vec<usize>,
    pub summary: String,
}

/// True when `p` is the same component as a peak of the other rail that is stronger there by
/// at least `margin_db`.
fn is_crosstalk(p: &DominantPeak, other: &[DominantPeak], margin_db: f64) -> bool {
    other.iter().any(|q| {
        let same = ((q.frequency_hz - p.frequency_hz) / p.frequency_hz).abs() < 0.02
            && q.kind != PeakKind::VehicleSignature;
        // Compare levels where both have a time-domain PSD value; else the prominences.
        let stronger = if q.psd_db.is_finite() && p.psd_db.is_finite() {
            q.psd_db - p.psd_db >= margin_db
        } else {
            q.prominence_db - p.prominence_db >= margin_db
        };
        same && stronger
    })
}

/// Judges one rail of one passage.
pub fn judge(input: &JudgeInput, modes: Option<&ModeTable>, s: &JudgeSettings) -> Verdict {
    let mut crosstalk = Vec::new();
    let mut best: Option<&DominantPeak> = None;
    for (i, p) in input.peaks.iter().enumerate() {
        if p.kind == PeakKind::VehicleSignature {
            continue;
        }
        if let Some(other) = input.other_rail_peaks {
            if is_crosstalk(p, other, s.crosstalk_margin_db) {
                crosstalk.push(i);
                continue;
            }
        }
        if best.is_none_or(|b| p.prominence_db > b.prominence_db) {
            best = Some(p);
        }
    }
    let excess = input.roughness_excess_db;
    let matched_mode = best.and_then(|p| match_mode(p, input.rail, modes, s.mode_match_tolerance));
    let Some(p) = best else {
        return Verdict {
            level: Level::None,
            risk_score: 0.0,
            dominant: None,
            matched_mode: None,
            crosstalk,
            summary: format!("{} rail: no narrowband peak above the baseline", input.rail),
        };
    };
    let prom = p.prominence_db;
    let ex = excess.unwrap_or(f64::NEG_INFINITY);
    let level = if prom >= s.critical_prominence_db && ex >= s.critical_roughness_excess_db {
        Level::Critical
    } else if prom >= s.warning_prominence_db
        || (prom >= s.advisory_prominence_db && ex >= s.warning_roughness_excess_db)
    {
        Level::Warning
    } else if prom >= s.advisory_prominence_db {
        Level::Advisory
    } else {
        Level::None
    };
    let s_prom = ((prom - s.advisory_prominence_db * 0.5)
        / (s.critical_prominence_db + 8.0 - s.advisory_prominence_db * 0.5))
        .clamp(0.0, 1.0);
    let s_rough = excess
        .map(|e| ((e + 5.0) / (s.critical_roughness_excess_db + 10.0)).clamp(0.0, 1.0))
        .unwrap_or(0.0);
    let s_mode = matched_mode
        .as_ref()
        .map(|m| (-m.damping_ratio / 0.02).clamp(0.0, 1.0))
        .unwrap_or(0.0);
    let mut risk = if matched_mode.is_some() {
        0.55 * s_prom + 0.25 * s_rough + 0.20 * s_mode
    } else {
        0.7 * s_prom + 0.3 * s_rough
    };
    if level == Level::None {
        risk = risk.min(0.2);
    }
    if !input.complete {
        risk *= 0.9;
    }
    let kind = match p.kind {
        PeakKind::WavelengthFixed => "wavelength-fixed",
        PeakKind::FrequencyFixed => "frequency-fixed",
        PeakKind::Indeterminate => "narrowband",
        PeakKind::VehicleSignature => "vehicle",
    };
    let rough = match excess {
        Some(e) if e > 0.0 => format!(", roughness {e:.1} dB above the ISO 3095 limit"),
        Some(e) => format!(", roughness {:.1} dB below the ISO 3095 limit", -e),
        None => String::new(),
    };
    let mode = match &matched_mode {
        Some(m) => format!(
            "; unstable mode {:.1} Hz, ζ = {:.4}, {}",
            m.frequency_hz, m.damping_ratio, m.moving
        ),
        None => String::new(),
    };
    let summary = format!(
        "{}: {} rail, {kind} peak at {:.1} Hz ({:.1} mm at {:.1} km/h), {:.1} dB above baseline{rough}{mode}{}",
        level.as_str(),
        input.rail,
        p.frequency_hz,
        p.wavelength_mm,
        input.speed_mps * 3.6,
        prom,
        if input.complete { "" } else { " (incomplete passage)" }
    );
    Verdict {
        level,
        risk_score: risk.clamp(0.0, 1.0),
        dominant: Some(p.clone()),
        matched_mode,
        crosstalk,
        summary,
    }
}

/// Least kinetic-energy share of the rail for a mode to count as on that rail (a pure wheelset
/// or support mode, with no energy in either rail, matches no rail).
const MIN_RAIL_SHARE: f64 = 0.01;
/// A mode counts as mainly on a rail when that rail's share is at least this fraction of the
/// other rail's: a mode shared about equally by both rails (longitudinal saturation on both
/// wheels under braking or traction on tangent track) counts for both.
const RAIL_SHARE_RATIO: f64 = 0.9;

/// Whether a mode with kinetic-energy share `share` on a rail and `max_other` on the other rail
/// is mainly on the first: `share ≥ 0.01` and `share ≥ 0.9·max_other`.
pub fn mainly_on_rail(share: f64, max_other: f64) -> bool {
    share >= MIN_RAIL_SHARE && share >= RAIL_SHARE_RATIO * max_other
}

/// The unstable mode, mainly on `rail` ([`mainly_on_rail`]), nearest to the peak's frequency
/// within the tolerance.
fn match_mode(
    p: &DominantPeak,
    rail: Rail,
    modes: Option<&ModeTable>,
    tol: f64,
) -> Option<MatchedMode> {
    let table = modes?;
    table
        .modes
        .iter()
        .filter(|m| m.unstable)
        .filter_map(|m| {
            let share = m
                .participation
                .rails
                .iter()
                .find(|(r, _)| *r == rail)
                .map(|(_, f)| *f)
                .unwrap_or(0.0);
            let max_other = m
                .participation
                .rails
                .iter()
                .filter(|(r, _)| *r != rail)
                .map(|(_, f)| *f)
                .fold(0.0, f64::max);
            let rel = ((m.frequency_hz - p.frequency_hz) / p.frequency_hz).abs();
            (rel <= tol && mainly_on_rail(share, max_other)).then_some((rel, m, share))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, m, share)| {
            let mut parts: Vec<(String, f64)> = m
                .participation
                .rails
                .iter()
                .map(|(r, f)| (format!("{r} rail"), *f))
                .collect();
            parts.push(("wheelset".into(), m.participation.wheelset));
            parts.push(("support".into(), m.participation.support));
            parts.sort_by(|a, b| b.1.total_cmp(&a.1));
            // The parts with at least a fifth of the energy, and always the matched rail (the
            // reason for the match, even where the wheelset carries most of the energy).
            let own = format!("{rail} rail");
            let names: Vec<String> = parts
                .iter()
                .filter(|(n, f)| *f >= 0.2 || *n == own)
                .map(|(n, _)| n.clone())
                .collect();
            let moving = match names.len() {
                0 => parts.first().map(|p| p.0.clone()).unwrap_or_default(),
                1 => names[0].clone(),
                _ => format!(
                    "{} and {}",
                    names[..names.len() - 1].join(", "),
                    names[names.len() - 1]
                ),
            };
            MatchedMode {
                frequency_hz: m.frequency_hz,
                damping_ratio: m.damping_ratio,
                rail_participation: share,
                wheelset_participation: m.participation.wheelset,
                support_participation: m.participation.support,
                moving,
            }
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> JudgeSettings {
        crate::config::Libraries::builtin().unwrap().analysis.judge
    }

    fn peak(f: f64, prom: f64, psd: f64, kind: PeakKind) -> DominantPeak {
        DominantPeak {
            frequency_hz: f,
            wavelength_mm: 1000.0 * 16.0 / f,
            psd_db: psd,
            prominence_db: prom,
            kind,
            time_prominence_db: Some(prom),
            distance_prominence_db: Some(prom),
            distance_wavelength_mm: None,
        }
    }

    fn input<'a>(
        peaks: &'a [DominantPeak],
        other: Option<&'a [DominantPeak]>,
        excess: Option<f64>,
    ) -> JudgeInput<'a> {
        JudgeInput {
            rail: Rail::Inner,
            peaks,
            roughness_excess_db: excess,
            other_rail_peaks: other,
            complete: true,
            speed_mps: 16.0,
        }
    }

    #[test]
    fn levels_follow_the_thresholds() {
        let s = settings();
        let lv = |prom: f64, ex: Option<f64>| {
            judge(
                &input(
                    &[peak(400.0, prom, -10.0, PeakKind::WavelengthFixed)],
                    None,
                    ex,
                ),
                None,
                &s,
            )
            .level
        };
        assert_eq!(lv(s.advisory_prominence_db - 0.1, None), Level::None);
        assert_eq!(lv(s.advisory_prominence_db, None), Level::Advisory);
        assert_eq!(
            lv(
                s.advisory_prominence_db,
                Some(s.warning_roughness_excess_db)
            ),
            Level::Warning
        );
        assert_eq!(lv(s.warning_prominence_db, None), Level::Warning);
        assert_eq!(
            lv(
                s.critical_prominence_db,
                Some(s.critical_roughness_excess_db - 0.1)
            ),
            Level::Warning
        );
        assert_eq!(
            lv(
                s.critical_prominence_db,
                Some(s.critical_roughness_excess_db)
            ),
            Level::Critical
        );
    }

    #[test]
    fn vehicle_signatures_and_crosstalk_raise_nothing() {
        let s = settings();
        let sig = [peak(300.0, 30.0, 0.0, PeakKind::VehicleSignature)];
        let v = judge(&input(&sig, None, None), None, &s);
        assert_eq!(v.level, Level::None);
        assert!(v.dominant.is_none());
        // The same line 10 dB stronger on the other rail: cross-talk.
        let mine = [peak(400.0, 15.0, -20.0, PeakKind::WavelengthFixed)];
        let other = [peak(401.0, 25.0, -10.0, PeakKind::WavelengthFixed)];
        let v = judge(&input(&mine, Some(&other), None), None, &s);
        assert_eq!(v.level, Level::None);
        assert_eq!(v.crosstalk, vec![0]);
        // Equal strength on both rails: both are judged.
        let other = [peak(401.0, 15.0, -20.0, PeakKind::WavelengthFixed)];
        assert_eq!(
            judge(&input(&mine, Some(&other), None), None, &s).level,
            Level::Advisory
        );
    }

    #[test]
    fn risk_grows_with_prominence_and_stays_in_range() {
        let s = settings();
        let r = |prom: f64| {
            judge(
                &input(
                    &[peak(400.0, prom, -10.0, PeakKind::WavelengthFixed)],
                    None,
                    Some(3.0),
                ),
                None,
                &s,
            )
            .risk_score
        };
        let (a, b, c) = (r(11.0), r(18.0), r(60.0));
        assert!(
            a < b && b < c && (0.0..=1.0).contains(&a) && c <= 1.0,
            "{a} {b} {c}"
        );
    }

    #[test]
    fn an_unstable_mode_on_the_rail_matches_within_tolerance() {
        let s = settings();
        let table = ModeTable {
            modes: vec![
                Mode {
                    frequency_hz: 425.7,
                    damping_ratio: -0.0115,
                    unstable: true,
                    participation: Participation {
                        rails: vec![(Rail::Inner, 0.6), (Rail::Outer, 0.1)],
                        wheelset: 0.2,
                        support: 0.1,
                    },
                },
                Mode {
                    frequency_hz: 410.0,
                    damping_ratio: 0.02,
                    unstable: false,
                    participation: Participation {
                        rails: vec![(Rail::Inner, 0.9), (Rail::Outer, 0.0)],
                        wheelset: 0.1,
                        support: 0.0,
                    },
                },
            ],
        };
        let peaks = [peak(420.0, 14.0, -10.0, PeakKind::FrequencyFixed)];
        let v = judge(&input(&peaks, None, None), Some(&table), &s);
        let m = v.matched_mode.expect("425.7 Hz is within 10 % of 420 Hz");
        assert_eq!(m.frequency_hz, 425.7);
        assert!(
            v.summary
                .contains("unstable mode 425.7 Hz, ζ = -0.0115, inner rail and wheelset"),
            "{}",
            v.summary
        );
        let far = [peak(300.0, 14.0, -10.0, PeakKind::FrequencyFixed)];
        assert!(judge(&input(&far, None, None), Some(&table), &s)
            .matched_mode
            .is_none());
    }

    fn unstable(f: f64, inner: f64, outer: f64, wheelset: f64) -> Mode {
        Mode {
            frequency_hz: f,
            damping_ratio: -0.01,
            unstable: true,
            participation: Participation {
                rails: vec![(Rail::Inner, inner), (Rail::Outer, outer)],
                wheelset,
                support: 1.0 - inner - outer - wheelset,
            },
        }
    }

    /// "Mainly on the rail": a mode without energy in either rail (axle torsion) matches no
    /// rail; one shared about equally by both rails (braking on tangent track) matches both; one
    /// on the other rail does not match.
    #[test]
    fn mode_rail_share_decides_the_match() {
        let s = settings();
        let peaks = [peak(420.0, 14.0, -10.0, PeakKind::FrequencyFixed)];
        let on = |table: &ModeTable, rail: Rail| {
            let mut i = input(&peaks, None, None);
            i.rail = rail;
            judge(&i, Some(table), &s)
                .matched_mode
                .map(|m| m.frequency_hz)
        };
        let wheel_only = ModeTable {
            modes: vec![unstable(421.0, 0.0, 0.0, 1.0)],
        };
        assert_eq!(on(&wheel_only, Rail::Inner), None);
        assert_eq!(on(&wheel_only, Rail::Outer), None);
        let shared = ModeTable {
            modes: vec![unstable(421.0, 0.30, 0.32, 0.3)],
        };
        assert_eq!(on(&shared, Rail::Inner), Some(421.0));
        assert_eq!(on(&shared, Rail::Outer), Some(421.0));
        let outer = ModeTable {
            modes: vec![unstable(421.0, 0.05, 0.40, 0.5)],
        };
        assert_eq!(on(&outer, Rail::Inner), None);
        assert_eq!(on(&outer, Rail::Outer), Some(421.0));
        // A wheel-dominated mode (the demo's 455.5 Hz: 0.83 wheelset, 0.17 inner rail) names
        // the matched rail too.
        let wheel = ModeTable {
            modes: vec![unstable(421.0, 0.17, 0.0, 0.83)],
        };
        let v = judge(&input(&peaks, None, None), Some(&wheel), &s);
        assert!(
            v.summary.contains("ζ = -0.0100, wheelset and inner rail"),
            "{}",
            v.summary
        );
    }
}
