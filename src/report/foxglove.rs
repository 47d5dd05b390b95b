//! Foxglove-ready renderings of the monitor's outputs, recorded (and, live, published) beside
//! the contract's own topics:
//!
//! - [`spectrum_plot`]: a `SectionSpectrum`'s two PSDs as explicit x/y arrays in dB
//!   (`corrmon_msgs/msg/SpectrumPlot`), which the Plot panel draws as an XY plot of the latest
//!   message; the contract message carries only the bin spacing.
//! - [`StandingAlerts`]: after every alert or withdrawal, the alerts standing on the line as
//!   one GeoJSON FeatureCollection (`foxglove_msgs/msg/GeoJSON`) placed by the line's
//!   coordinates, for the Map panel. Each message is the whole picture, so the latest one is
//!   the line as it stands; a withdrawn alert is absent from the next message.
//!
//! Role: pure transform — messages in, messages out; no file, no clock.

use super::stripmap::level_hex;
use super::{reduce, Curve};
use crate::config::Line;
use crate::judge::Level;
use crate::msg::{CorrugationAlert, GeoJson, SectionSpectrum, SpectrumPlot};
use serde_json::{json, Value};
use std::collections::BTreeMap;

/// Wavelengths the distance arrays cover (mm): the report's distance plot, around the
/// corrugation band of 20–1000 mm.
pub const WAVELENGTH_RANGE_MM: (f64, f64) = (10.0, 2000.0);

/// A reduced curve's points with x in `range`, as (x, dB) arrays.
fn arrays(c: Curve, range: (f64, f64)) -> (Vec<f64>, Vec<f32>) {
    c.points
        .into_iter()
        .filter(|(x, _)| (range.0..=range.1).contains(x))
        .map(|(x, y)| (x, y as f32))
        .unzip()
}

/// The plot-ready form of one spectrum message: both PSDs reduced as the report's curves are
/// ([`reduce`]: at most [`super::KEPT_POINTS`] points, each the maximum of a log-spaced group
/// of bins, so a narrow peak keeps its height), x ascending.
pub fn spectrum_plot(m: &SectionSpectrum) -> SpectrumPlot {
    let all = (f64::NEG_INFINITY, f64::INFINITY);
    let (frequency_hz, time_psd_db) = arrays(reduce(&m.time_psd, m.time_bin_hz, |f| f), all);
    let (wavelength_mm, distance_psd_db) = arrays(
        reduce(&m.distance_psd, m.distance_bin_per_m, |n| 1000.0 / n),
        WAVELENGTH_RANGE_MM,
    );
    SpectrumPlot {
        header: m.header.clone(),
        line_id: m.line_id.clone(),
        section_id: m.section_id.clone(),
        passage: m.passage,
        rail: m.rail.clone(),
        sensor_id: m.sensor_id.clone(),
        speed_mps: m.speed_mps,
        level: m.level,
        frequency_hz,
        time_psd_db,
        wavelength_mm,
        distance_psd_db,
        peak_frequency_hz: m.peak_frequency_hz.clone(),
        peak_wavelength_mm: m.peak_wavelength_mm.clone(),
        peak_psd_db: m.peak_psd_db.clone(),
    }
}

fn level_of(code: u8) -> Level {
    match code {
        0 => Level::None,
        1 => Level::Advisory,
        2 => Level::Warning,
        _ => Level::Critical,
    }
}

/// A finite number, or JSON null.
fn num(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

/// The alerts standing on one line, kept to render them as GeoJSON.
pub struct StandingAlerts {
    line: Line,
    standing: BTreeMap<String, CorrugationAlert>,
}

impl StandingAlerts {
    /// None when the line gives no coordinates (nothing could be placed on a map).
    pub fn new(line: &Line) -> Option<StandingAlerts> {
        (line.coordinates.len() >= 2).then(|| StandingAlerts {
            line: line.clone(),
            standing: BTreeMap::new(),
        })
    }

    /// Takes an alert (a withdrawal removes its alert) and returns the alerts standing now as
    /// one FeatureCollection, stamped with the alert's time.
    pub fn push(&mut self, a: &CorrugationAlert) -> GeoJson {
        if a.level == CorrugationAlert::LEVEL_NONE {
            self.standing.remove(&a.alert_id);
        } else {
            self.standing.insert(a.alert_id.clone(), a.clone());
        }
        let features: Vec<Value> = self.standing.values().map(|s| self.feature(s)).collect();
        let doc = json!({
            "type": "FeatureCollection",
            "features": features,
            "properties": {
                "line_id": self.line.line_id,
                "stamp_ns": a.header.stamp.as_nanos(),
                "event_alert_id": a.alert_id,
                "event_level": level_of(a.level).as_str(),
            },
        });
        GeoJson {
            geojson: doc.to_string(),
        }
    }

    fn feature(&self, a: &CorrugationAlert) -> Value {
        let (lo, hi) = (
            a.chainage_start_m.min(a.chainage_end_m),
            a.chainage_start_m.max(a.chainage_end_m),
        );
        let geometry = match self.line.path_between(lo, hi) {
            Some(path) if path.len() >= 2 => json!({
                "type": "LineString",
                "coordinates": path.iter().map(|(lon, lat)| json!([lon, lat])).collect::<Vec<_>>(),
            }),
            _ => Value::Null,
        };
        let level = level_of(a.level);
        json!({
            "type": "Feature",
            "id": a.alert_id,
            "geometry": geometry,
            "properties": {
                "name": format!("{} {} rail: {}", a.section_id, a.rail, level.as_str()),
                "alert_id": a.alert_id,
                "line_id": a.line_id,
                "section_id": a.section_id,
                "rail": a.rail,
                "level": level.as_str(),
                "risk_score": num(a.risk_score),
                "chainage_start_m": num(a.chainage_start_m),
                "chainage_end_m": num(a.chainage_end_m),
                "dominant_frequency_hz": num(a.dominant_frequency_hz),
                "wavelength_mm": num(a.wavelength_mm),
                "matched_mode_frequency_hz": num(a.matched_mode_frequency_hz),
                "summary": a.summary,
                "style": {"color": level_hex(Some(level)), "weight": 6, "opacity": 0.9},
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plot_arrays_keep_the_range_and_pair_lengths() {
        let m = SectionSpectrum {
            time_bin_hz: 2.0,
            time_psd: vec![5.0, 1.0, 0.0, 100.0, f32::NAN],
            distance_bin_per_m: 0.25,
            distance_psd: vec![1.0, 1.0, 3.0, 2.0],
            ..Default::default()
        };
        let p = spectrum_plot(&m);
        assert_eq!(p.frequency_hz, vec![2.0, 6.0]);
        assert_eq!(p.time_psd_db, vec![0.0, 20.0]);
        // bins 1..3 of 0.25 /m: 4000, 2000, 1333 mm; 4000 is outside 10 mm - 2 m, and bins 2
        // and 3 share a group (log spacing), of which bin 2 is the larger
        assert_eq!(p.wavelength_mm, vec![2000.0]);
        assert_eq!(p.distance_psd_db, vec![(10.0 * 3f64.log10()) as f32]);
        let empty = spectrum_plot(&SectionSpectrum::default());
        assert!(empty.frequency_hz.is_empty() && empty.wavelength_mm.is_empty());
    }
}
