//! Vehicle signatures: components fixed in wavelength on one wheel that appear on every
//! section — gear mesh (λ = 2πR/teeth), wheel out-of-roundness of order n (λ = 2πR/n), a
//! wheel flat (a comb of many orders of 2πR). They are learned over the run (the same
//! wavelength on the same sensor in most sections) and explained from the vehicle library
//! (wheel radius, gear teeth); they are reported separately and never judged rail defects.
//!
//! Role: pure; input is the peaks of every analysed passage, output a [`SignatureSet`].

use crate::config::{SignatureSettings, Vehicle};
use crate::spectra::PeakKind;
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};

/// What a signature is explained by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case", tag = "type")]
pub enum SignatureKind {
    GearMesh,
    WheelOutOfRound {
        order: u32,
    },
    /// One order of the comb a wheel flat makes.
    WheelFlat {
        order: u32,
    },
    /// Recurs on every section but matches no known vehicle wavelength.
    Recurring,
}

impl std::fmt::Display for SignatureKind {
    /// In words, as the report and the summary table say it: `wheel out-of-round, order 6`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SignatureKind::GearMesh => write!(f, "gear mesh"),
            SignatureKind::WheelOutOfRound { order } => {
                write!(f, "wheel out-of-round, order {order}")
            }
            SignatureKind::WheelFlat { order } => write!(f, "wheel flat, order {order}"),
            SignatureKind::Recurring => write!(f, "recurring on most sections, unexplained"),
        }
    }
}

/// A learned vehicle signature on one sensor.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Signature {
    pub sensor_id: String,
    pub wavelength_mm: f64,
    pub kind: SignatureKind,
    /// Distinct sections where it was seen, of `sections_analysed`.
    pub sections_seen: usize,
    pub sections_analysed: usize,
}

/// One passage's peaks as the learner sees them.
#[derive(Debug, Clone)]
pub struct Observation {
    pub sensor_id: String,
    pub section_idx: usize,
    /// (wavelength mm, kind) of each dominant peak.
    pub peaks: Vec<(f64, PeakKind)>,
}

/// All signatures of a run.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SignatureSet {
    pub signatures: Vec<Signature>,
    #[serde(skip)]
    tolerance: f64,
}

impl SignatureSet {
    /// The signature of `sensor_id` at `wavelength_mm`, if any.
    pub fn matching(&self, sensor_id: &str, wavelength_mm: f64) -> Option<&Signature> {
        self.signatures
            .iter()
            .filter(|s| s.sensor_id == sensor_id)
            .find(|s| {
                ((s.wavelength_mm - wavelength_mm) / s.wavelength_mm).abs() <= self.tolerance * 1.5
            })
    }
}

impl SignatureSet {
    /// True when a dominant peak on `sensor_id` is one of the sensor's signatures: at its
    /// wavelength (wavelength-fixed or indeterminate peaks), or — for a time-domain peak — a
    /// line of the signature's speed smear.
    pub fn explains(
        &self,
        sensor_id: &str,
        p: &crate::spectra::DominantPeak,
        passage_peaks: &[crate::spectra::DominantPeak],
        speeds: &crate::spectra::SpeedProfile,
    ) -> bool {
        if p.kind != PeakKind::FrequencyFixed
            && (p
                .distance_wavelength_mm
                .is_some_and(|l| self.matching(sensor_id, l).is_some())
                || self.matching(sensor_id, p.wavelength_mm).is_some())
        {
            return true;
        }
        if p.kind != PeakKind::FrequencyFixed && p.distance_wavelength_mm.is_some() {
            return false;
        }
        // A time-domain line that a signature's speed smear makes (its edges, or where the
        // train dwelt at a speed) and that is weaker than the signature's own distance-domain
        // line in this passage; a stronger line is a real vibration.
        let t_prom = p.time_prominence_db.unwrap_or(p.prominence_db);
        self.signatures
            .iter()
            .filter(|s| s.sensor_id == sensor_id)
            .any(|s| {
                let strength = passage_peaks
                    .iter()
                    .filter(|q| {
                        q.distance_wavelength_mm.is_some_and(|l| {
                            ((l - s.wavelength_mm) / s.wavelength_mm).abs() <= self.tolerance * 1.5
                        })
                    })
                    .filter_map(|q| q.distance_prominence_db)
                    .fold(f64::NEG_INFINITY, f64::max);
                strength >= t_prom - SMEAR_MARGIN_DB
                    && speeds.explains(p.frequency_hz, 1000.0 / s.wavelength_mm, self.tolerance)
            })
    }
}

/// A smear line may be up to this much more prominent in time than its component in distance
/// (a dwell concentrates it; a degraded position track blurs the distance line), dB.
const SMEAR_MARGIN_DB: f64 = 6.0;

/// The order n with 2πR/n within the tolerance of λ (tolerance below half the spacing of
/// neighbouring orders, so the order is unambiguous).
fn wheel_order(circumference_mm: f64, wavelength_mm: f64, s: &SignatureSettings) -> Option<u32> {
    let n = (circumference_mm / wavelength_mm).round();
    if n < 1.0 || n > s.max_order as f64 {
        return None;
    }
    let rel = ((circumference_mm / n - wavelength_mm) / wavelength_mm).abs();
    (rel <= s.wavelength_tolerance && s.wavelength_tolerance < 0.5 / n).then_some(n as u32)
}

/// Learns the run's vehicle signatures.
pub fn learn(
    observations: &[Observation],
    vehicle: &Vehicle,
    s: &SignatureSettings,
) -> SignatureSet {
    let circ_mm = vehicle.wheel_circumference_m() * 1000.0;
    let gear_mm = vehicle.gear_mesh_wavelength_m().map(|g| g * 1000.0);
    let mut by_sensor: BTreeMap<&str, Vec<&Observation>> = BTreeMap::new();
    for o in observations {
        by_sensor.entry(o.sensor_id.as_str()).or_default().push(o);
    }
    let mut out = Vec::new();
    for (sensor, obs) in by_sensor {
        let analysed: BTreeSet<usize> = obs.iter().map(|o| o.section_idx).collect();
        let n_sections = analysed.len();
        let mut hits: Vec<(f64, usize)> = obs
            .iter()
            .flat_map(|o| {
                o.peaks
                    .iter()
                    .filter(|(_, k)| {
                        matches!(k, PeakKind::WavelengthFixed | PeakKind::Indeterminate)
                    })
                    .map(move |(l, _)| (*l, o.section_idx))
            })
            .filter(|(l, _)| l.is_finite() && *l > 0.0)
            .collect();
        hits.sort_by(|a, b| a.0.total_cmp(&b.0));
        // Greedy clusters of wavelengths within the tolerance of the cluster's first member.
        let mut clusters: Vec<Vec<(f64, usize)>> = Vec::new();
        for h in hits {
            match clusters.last_mut() {
                Some(c) if (h.0 - c[0].0) / c[0].0 <= 2.0 * s.wavelength_tolerance => c.push(h),
                _ => clusters.push(vec![h]),
            }
        }
        let mut found = Vec::new();
        for c in clusters {
            let seen: BTreeSet<usize> = c.iter().map(|h| h.1).collect();
            let mut ls: Vec<f64> = c.iter().map(|h| h.0).collect();
            ls.sort_by(f64::total_cmp);
            let lambda = ls[ls.len() / 2];
            let gear = gear_mm.filter(|g| ((g - lambda) / lambda).abs() <= s.wavelength_tolerance);
            let order = wheel_order(circ_mm, lambda, s);
            let explained = gear.is_some() || order.is_some();
            // A wavelength the vehicle library explains needs to recur in two sections; an
            // unexplained one in `min_sections` and nearly all of them.
            let needed = if explained {
                2.max((s.recurrence_fraction * n_sections as f64).ceil() as usize)
            } else {
                s.min_sections
                    .max((s.unexplained_fraction * n_sections as f64).ceil() as usize)
            };
            if seen.len() < needed {
                continue;
            }
            let kind = match (gear, order) {
                (Some(_), _) => SignatureKind::GearMesh,
                (None, Some(n)) => SignatureKind::WheelOutOfRound { order: n },
                (None, None) => SignatureKind::Recurring,
            };
            found.push(Signature {
                sensor_id: sensor.to_string(),
                wavelength_mm: lambda,
                kind,
                sections_seen: seen.len(),
                sections_analysed: n_sections,
            });
        }
        // Many orders of the wheel circumference together: a wheel flat's comb.
        let orders = found
            .iter()
            .filter(|f| matches!(f.kind, SignatureKind::WheelOutOfRound { .. }))
            .count();
        if orders >= 4 {
            for f in &mut found {
                if let SignatureKind::WheelOutOfRound { order } = f.kind {
                    f.kind = SignatureKind::WheelFlat { order };
                }
            }
        }
        out.extend(found);
    }
    SignatureSet {
        signatures: out,
        tolerance: s.wavelength_tolerance,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Libraries;

    fn setup() -> (Vehicle, SignatureSettings) {
        let l = Libraries::builtin().unwrap();
        (
            l.vehicles.vehicles["metro_b"].clone(),
            l.analysis.signatures,
        )
    }

    fn obs(sensor: &str, section: usize, ls: &[f64]) -> Observation {
        Observation {
            sensor_id: sensor.into(),
            section_idx: section,
            peaks: ls.iter().map(|l| (*l, PeakKind::WavelengthFixed)).collect(),
        }
    }

    #[test]
    fn wheel_order_recurring_on_one_sensor_is_a_signature_and_corrugation_is_not() {
        let (v, s) = setup();
        let c = v.wheel_circumference_m() * 1000.0;
        let oor = c / 12.0;
        // Five sections; the OOR on every one (with 0.5 % scatter), corrugation 45 mm on two.
        let mut o = Vec::new();
        for k in 0..5 {
            let mut ls = vec![oor * (1.0 + 0.005 * (k as f64 - 2.0) / 2.0)];
            if k == 1 || k == 3 {
                ls.push(45.0);
            }
            o.push(obs("abL", k, &ls));
            o.push(obs("abR", k, &[]));
        }
        let set = learn(&o, &v, &s);
        assert_eq!(set.signatures.len(), 1, "{:?}", set.signatures);
        let sig = &set.signatures[0];
        assert_eq!(sig.kind, SignatureKind::WheelOutOfRound { order: 12 });
        assert!(set.matching("abL", oor).is_some());
        assert!(
            set.matching("abR", oor).is_none(),
            "only the wheel that has it"
        );
        assert!(set.matching("abL", 45.0).is_none());
    }

    #[test]
    fn gear_mesh_is_recognised_and_an_unexplained_line_needs_more_sections() {
        let (v, s) = setup();
        let g = v.gear_mesh_wavelength_m().unwrap() * 1000.0;
        let o: Vec<_> = (0..5)
            .map(|k| obs("ab", k, &[g, if k < 4 { 77.0 } else { 90.0 }]))
            .collect();
        let set = learn(&o, &v, &s);
        assert!(matches!(
            set.matching("ab", g).map(|s| s.kind),
            Some(SignatureKind::GearMesh)
        ));
        // 77 mm: 4 of 5 sections, explained by nothing: below the 90 % bar.
        assert!(set.matching("ab", 77.0).is_none());
    }

    #[test]
    fn a_comb_of_wheel_orders_is_a_wheel_flat() {
        let (v, s) = setup();
        let c = v.wheel_circumference_m() * 1000.0;
        let ls: Vec<f64> = (2..=7).map(|n| c / n as f64).collect();
        let o: Vec<_> = (0..4).map(|k| obs("ab", k, &ls)).collect();
        let set = learn(&o, &v, &s);
        assert_eq!(set.signatures.len(), 6);
        assert!(set
            .signatures
            .iter()
            .all(|s| matches!(s.kind, SignatureKind::WheelFlat { .. })));
    }
}
