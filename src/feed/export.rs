//! CSV and GeoJSON renderings of the store's rows (pure: rows in, text or JSON out).
//!
//! CSV: RFC 4180 (a header line, fields quoted when they hold a comma, a quote or a line
//! break, CRLF line ends). GeoJSON (RFC 7946): one Feature per row; a line with a geometry
//! would give coordinates, otherwise `geometry` is null and the place is the linear
//! reference `line_id` + `chainage_start_m` / `chainage_end_m` in the properties.

use super::store::{AlertRow, Verdict};
use crate::config::Line;
use serde_json::{json, Value};

fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn num(f: Option<f64>) -> String {
    f.filter(|x| x.is_finite())
        .map(|x| x.to_string())
        .unwrap_or_default()
}

fn csv(header: &[&str], rows: impl Iterator<Item = Vec<String>>) -> String {
    let mut out = header.join(",") + "\r\n";
    for r in rows {
        let line: Vec<String> = r.iter().map(|f| field(f)).collect();
        out += &line.join(",");
        out += "\r\n";
    }
    out
}

pub fn alerts_csv(rows: &[AlertRow]) -> String {
    csv(
        &[
            "seq",
            "alert_id",
            "revision",
            "line_id",
            "section_id",
            "rail",
            "level",
            "stamp_ns",
            "chainage_start_m",
            "chainage_end_m",
            "dominant_frequency_hz",
            "wavelength_mm",
            "risk_score",
            "summary",
        ],
        rows.iter().map(|r| {
            let g = |k: &str| num(r.alert.get(k).and_then(Value::as_f64));
            vec![
                r.seq.to_string(),
                r.alert_id.clone(),
                r.revision.to_string(),
                r.line_id.clone(),
                r.section_id.clone(),
                r.rail.clone(),
                r.level.to_string(),
                r.stamp_ns.to_string(),
                num(r.chainage_start_m),
                num(r.chainage_end_m),
                g("dominant_frequency_hz"),
                g("wavelength_mm"),
                g("risk_score"),
                r.alert
                    .get("summary")
                    .and_then(Value::as_str)
                    .unwrap_or("")
                    .to_string(),
            ]
        }),
    )
}

pub fn verdicts_csv(rows: &[Verdict]) -> String {
    csv(
        &[
            "run_id",
            "line_id",
            "section_id",
            "rail",
            "passage",
            "sensor_id",
            "t_start_s",
            "level",
            "risk_score",
            "dominant_frequency_hz",
            "wavelength_mm",
            "roughness_excess_db",
            "chainage_start_m",
            "chainage_end_m",
            "complete",
        ],
        rows.iter().map(|v| {
            vec![
                v.run_id.clone(),
                v.line_id.clone(),
                v.section_id.clone(),
                v.rail.clone(),
                v.passage.to_string(),
                v.sensor_id.clone(),
                num(v.t_start_s),
                v.level.clone(),
                num(v.risk_score),
                num(v.dominant_frequency_hz),
                num(v.wavelength_mm),
                num(v.roughness_excess_db),
                num(v.chainage_start_m),
                num(v.chainage_end_m),
                v.complete.to_string(),
            ]
        }),
    )
}

fn collection(features: Vec<Value>) -> Value {
    json!({"type": "FeatureCollection", "features": features})
}

fn linear_ref(line_id: &str, start: Option<f64>, end: Option<f64>) -> Value {
    json!({"line_id": line_id, "chainage_start_m": start, "chainage_end_m": end})
}

/// The geometry of a chainage span on the row's line, or null.
fn geometry(lines: &[Line], line_id: &str, start: Option<f64>, end: Option<f64>) -> Value {
    let (Some(line), Some(a), Some(b)) = (lines.iter().find(|l| l.line_id == line_id), start, end)
    else {
        return Value::Null;
    };
    if a == b {
        return match line.position_at(a) {
            Some((lon, lat)) => json!({"type": "Point", "coordinates": [lon, lat]}),
            None => Value::Null,
        };
    }
    match line.path_between(a.min(b), a.max(b)) {
        Some(path) => json!({"type": "LineString",
            "coordinates": path.iter().map(|(lon, lat)| json!([lon, lat])).collect::<Vec<_>>()}),
        None => Value::Null,
    }
}

pub fn alerts_geojson(rows: &[AlertRow], lines: &[Line]) -> Value {
    collection(
        rows.iter()
            .map(|r| {
                let mut props = serde_json::to_value(r).unwrap_or(Value::Null);
                props["linear_reference"] =
                    linear_ref(&r.line_id, r.chainage_start_m, r.chainage_end_m);
                let g = geometry(lines, &r.line_id, r.chainage_start_m, r.chainage_end_m);
                json!({"type": "Feature", "id": format!("{}:{}", r.alert_id, r.revision),
                       "geometry": g, "properties": props})
            })
            .collect(),
    )
}

pub fn verdicts_geojson(rows: &[Verdict], lines: &[Line]) -> Value {
    collection(
        rows.iter()
            .map(|v| {
                let mut props = serde_json::to_value(v).unwrap_or(Value::Null);
                props["linear_reference"] =
                    linear_ref(&v.line_id, v.chainage_start_m, v.chainage_end_m);
                let g = geometry(lines, &v.line_id, v.chainage_start_m, v.chainage_end_m);
                json!({"type": "Feature", "id": format!("{}:{}:{}", v.line_id, v.section_id, v.rail),
                       "geometry": g, "properties": props})
            })
            .collect(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_quotes_commas_quotes_and_line_breaks() {
        let t = csv(
            &["a", "b"],
            vec![vec!["x,y".to_string(), "say \"hi\"\nnow".to_string()]].into_iter(),
        );
        assert_eq!(t, "a,b\r\n\"x,y\",\"say \"\"hi\"\"\nnow\"\r\n");
    }
}
