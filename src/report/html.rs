//! The report page: one self-contained HTML document (inline CSS and SVG, no script, no
//! external asset). Every number taken from a record or an alert is printed in a cell that
//! names its source: `data-field` (the JSON path in `sections.jsonl` / `alerts.jsonl`, e.g.
//! `dominant.frequency_hz`), `data-value` (the value, shortest round-trip) and, where the text
//! shows it in another unit, `data-scale` (text = value × scale). Record rows carry
//! `data-section`, `data-passage`, `data-rail`, `data-sensor`; alert rows `data-alert-id`.
//!
//! Role: pure transform — [`ReportInput`] in, HTML text out.

use super::plots::{self, ModeLine, PeakMark};
use super::stripmap::{self, level_hex};
use super::{KeptSpectrum, ReportInput};
use crate::config::Rail;
use crate::judge::Level;
use crate::monitor::{PeakRecord, SectionRecord};
use crate::msg::CorrugationAlert;
use crate::spectra::PeakKind;
use std::fmt::Write;

/// HTML-escapes text (also for attribute values).
pub fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

const STYLE: &str = "body{font-family:sans-serif;margin:16px 24px;color:#212121;max-width:1400px}\
h1{font-size:22px;margin:0 0 4px}h2{font-size:18px;margin:28px 0 6px;border-bottom:2px solid #ddd}\
h3{font-size:15px;margin:14px 0 4px}table{border-collapse:collapse;font-size:12px;margin:6px 0}\
td,th{border:1px solid #ccc;padding:2px 6px;text-align:left}td.n{text-align:right}\
th{background:#f2f2f2}.lvl{font-weight:bold;padding:1px 6px;border-radius:3px}\
.glance{display:flex;flex-wrap:wrap;gap:10px}.card{border:1px solid #bbb;border-left:8px solid #999;\
padding:6px 10px;min-width:320px;max-width:560px;font-size:13px}.card b{font-size:14px}\
.plots{display:flex;flex-wrap:wrap;gap:6px}figure{margin:0}figcaption{font-size:11px;color:#555}\
.muted{color:#666;font-size:12px}.err{color:#b71c1c}ul{font-size:12px}";

/// A number for a cell: `v` printed with `decimals` after scaling, source `field`.
fn num_cell(field: &str, v: f64, scale: f64, decimals: usize, unit: &str) -> String {
    if !v.is_finite() {
        return format!("<td class=\"n\" data-field=\"{field}\" data-value=\"null\">—</td>");
    }
    let scale_attr = if scale == 1.0 {
        String::new()
    } else {
        format!(" data-scale=\"{scale}\"")
    };
    let unit = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    format!(
        "<td class=\"n\" data-field=\"{field}\" data-value=\"{v:?}\"{scale_attr}>{:.*}{unit}</td>",
        decimals,
        v * scale
    )
}

fn opt_cell(field: &str, v: Option<f64>, scale: f64, decimals: usize, unit: &str) -> String {
    num_cell(field, v.unwrap_or(f64::NAN), scale, decimals, unit)
}

fn text_cell(field: &str, s: &str) -> String {
    format!(
        "<td data-field=\"{field}\" data-value=\"{0}\">{0}</td>",
        esc(s)
    )
}

fn level_cell(field: &str, l: Level) -> String {
    format!(
        "<td data-field=\"{field}\" data-value=\"{0}\"><span class=\"lvl\" style=\"background:{1}\">{0}</span></td>",
        l.as_str(),
        level_hex(Some(l))
    )
}

fn level_of_msg(level: u8) -> Level {
    match level {
        1 => Level::Advisory,
        2 => Level::Warning,
        3 => Level::Critical,
        _ => Level::None,
    }
}

/// The contract's spelling of a kind.
fn kind_name(k: &PeakKind) -> String {
    match serde_json::to_value(k) {
        Ok(serde_json::Value::String(s)) => s,
        _ => String::new(),
    }
}

fn peak_label(p: &PeakRecord, x: f64, unit: &str) -> String {
    let kind = match (&p.kind, &p.signature) {
        (PeakKind::VehicleSignature, Some(s)) => format!("vehicle signature ({s})"),
        (PeakKind::VehicleSignature, None) => "vehicle signature".to_string(),
        (k, _) => kind_name(k),
    };
    format!("{x:.0} {unit} {kind}")
}

/// The largest dB of the curve within ±4 % of x (where to put a peak's marker).
fn curve_db_near(points: &[(f64, f64)], x: f64) -> Option<f64> {
    points
        .iter()
        .filter(|p| (p.0 - x).abs() <= 0.04 * x)
        .map(|p| p.1)
        .max_by(f64::total_cmp)
}

/// The record a (section, rail) is shown by: the worst level, then the highest risk.
fn representative<'a>(rs: &[&'a SectionRecord]) -> Option<&'a SectionRecord> {
    rs.iter()
        .filter(|r| r.error.is_none())
        .max_by(|a, b| {
            a.level
                .cmp(&b.level)
                .then(a.risk_score.total_cmp(&b.risk_score))
                .then(b.passage.cmp(&a.passage))
        })
        .copied()
}

fn metadata(r: &ReportInput, o: &mut String) {
    let run = r.run;
    let recs = r.records;
    let _ = write!(o, "<h2>Run</h2><table id=\"run\">");
    let mut row = |k: &str, label: &str, v: String| {
        let _ = write!(o, "<tr><th>{label}</th><td data-key=\"{k}\">{v}</td></tr>");
    };
    row("front_end", "front end", esc(&run.front_end));
    row("source", "input", esc(&run.source));
    row(
        "line",
        "line",
        format!(
            "{} (<code>{}</code>, {} sections, {:.0} m, vehicle <code>{}</code>)",
            esc(&r.line.line_id),
            esc(&run.line_file),
            r.line.sections.len(),
            r.line
                .sections
                .iter()
                .map(|s| s.end_m - s.start_m)
                .sum::<f64>(),
            esc(&r.line.vehicle_key)
        ),
    );
    row(
        "messages_read",
        "messages read",
        run.messages_read.to_string(),
    );
    if let Some((a, b)) = run.receive_span_ns {
        row(
            "duration_s",
            "duration",
            format!("{:.1} s (receive time)", b.saturating_sub(a) as f64 * 1e-9),
        );
    }
    let speeds: Vec<f64> = recs
        .iter()
        .map(|x| x.speed_mps * 3.6)
        .filter(|v| v.is_finite())
        .collect();
    if !speeds.is_empty() {
        let mean = speeds.iter().sum::<f64>() / speeds.len() as f64;
        let (lo, hi) = speeds
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
        row(
            "speeds",
            "speeds (passage means)",
            format!("{lo:.1} – {hi:.1} km/h, mean {mean:.1} km/h"),
        );
    }
    let mut sensors: std::collections::BTreeMap<(&str, &str), usize> = Default::default();
    for x in recs {
        *sensors.entry((&x.sensor_id, x.location)).or_default() += 1;
    }
    row(
        "sensors",
        "sensors",
        format!(
            "{}: {}",
            sensors.len(),
            sensors
                .iter()
                .map(|((s, l), n)| format!("{} ({l}, {n} records)", esc(s)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
    );
    let covered: Vec<&crate::config::Section> = r
        .line
        .sections
        .iter()
        .filter(|s| {
            recs.iter()
                .any(|x| x.section_id == s.id && x.complete && x.error.is_none())
        })
        .collect();
    row(
        "coverage",
        "coverage",
        format!(
            "{} of {} sections with a complete analysed passage ({:.0} m of {:.0} m)",
            covered.len(),
            r.line.sections.len(),
            covered.iter().map(|s| s.end_m - s.start_m).sum::<f64>(),
            r.line
                .sections
                .iter()
                .map(|s| s.end_m - s.start_m)
                .sum::<f64>()
        ),
    );
    let gaps: Vec<&SectionRecord> = recs
        .iter()
        .filter(|x| !x.complete || x.error.is_some())
        .collect();
    row(
        "data_gaps",
        "data gaps",
        if gaps.is_empty() {
            "none: every passage complete".into()
        } else {
            let list: String = gaps
                .iter()
                .map(|x| {
                    format!(
                        "<li>{} passage {} {} {}: {}</li>",
                        esc(&x.section_id),
                        x.passage,
                        x.rail,
                        esc(&x.sensor_id),
                        esc(&x.error.clone().unwrap_or_else(|| x.issues.join("; ")))
                    )
                })
                .collect();
            format!(
                "{} incomplete or unanalysed record(s)<ul>{list}</ul>",
                gaps.len()
            )
        },
    );
    row(
        "modes",
        "FE mode matching",
        if run.modes_on {
            "on"
        } else {
            "off (no mode tables)"
        }
        .into(),
    );
    row(
        "input_errors",
        "damaged input",
        if run.input_errors.is_empty() {
            "none".into()
        } else {
            let list: String = run
                .input_errors
                .iter()
                .map(|e| format!("<li class=\"err\">{}</li>", esc(e)))
                .collect();
            format!("{} error(s)<ul>{list}</ul>", run.input_errors.len())
        },
    );
    const MAX_WARNINGS: usize = 50;
    row(
        "warnings",
        "warnings",
        if run.warnings.is_empty() {
            "none".into()
        } else {
            let list: String = run
                .warnings
                .iter()
                .take(MAX_WARNINGS)
                .map(|e| format!("<li>{}</li>", esc(e)))
                .collect();
            let more = run.warnings.len().saturating_sub(MAX_WARNINGS);
            let more = if more > 0 {
                format!("<li>… and {more} more (see the run's stderr)</li>")
            } else {
                String::new()
            };
            format!("{}<ul>{list}{more}</ul>", run.warnings.len())
        },
    );
    o.push_str("</table>");
}

fn alert_row(a: &CorrugationAlert) -> String {
    let mut o = format!("<tr data-alert-id=\"{}\">", esc(&a.alert_id));
    o += &text_cell("section_id", &a.section_id);
    o += &text_cell("rail", &a.rail);
    o += &format!(
        "<td data-field=\"level\" data-value=\"{}\"><span class=\"lvl\" style=\"background:{}\">{}</span></td>",
        a.level,
        level_hex(Some(level_of_msg(a.level))),
        level_of_msg(a.level).as_str()
    );
    o += &num_cell("risk_score", a.risk_score, 1.0, 2, "");
    o += &num_cell("chainage_start_m", a.chainage_start_m, 1.0, 1, "m");
    o += &num_cell("chainage_end_m", a.chainage_end_m, 1.0, 1, "m");
    o += &num_cell("speed_mps", a.speed_mps, 3.6, 1, "km/h");
    o += &num_cell(
        "dominant_frequency_hz",
        a.dominant_frequency_hz,
        1.0,
        1,
        "Hz",
    );
    o += &num_cell("wavelength_mm", a.wavelength_mm, 1.0, 1, "mm");
    o += &num_cell("peak_prominence_db", a.peak_prominence_db, 1.0, 1, "dB");
    o += &num_cell(
        "matched_mode_frequency_hz",
        a.matched_mode_frequency_hz,
        1.0,
        1,
        "Hz",
    );
    o += &num_cell(
        "matched_mode_damping_ratio",
        a.matched_mode_damping_ratio,
        1.0,
        4,
        "",
    );
    o += &text_cell("summary", &a.summary);
    o + "</tr>"
}

const ALERT_HEAD: &str = "<tr><th>section</th><th>rail</th><th>level</th><th>risk</th><th>from</th><th>to</th><th>speed</th><th>f</th><th>λ</th><th>prominence</th><th>matched mode</th><th>ζ</th><th>explanation</th></tr>";

/// The "at a glance" cards: one per alert, what it is and whether a mode explains it.
fn glance(r: &ReportInput, o: &mut String) {
    o.push_str("<h2>At a glance</h2><div class=\"glance\" id=\"glance\">");
    if r.alerts.is_empty() {
        o.push_str("<div class=\"card\" style=\"border-left-color:#66bb6a\"><b>No alert</b>: no rail judged at risk.</div>");
    }
    for a in r.alerts {
        let l = level_of_msg(a.level);
        let what = if a.matched_mode_frequency_hz.is_finite() {
            format!(
                "<b>corrugation, explained by an unstable mode</b>: λ {:.0} mm at {:.0} Hz; FE mode {:.1} Hz, ζ = {:.4} (unstable)",
                a.wavelength_mm,
                a.dominant_frequency_hz,
                a.matched_mode_frequency_hz,
                a.matched_mode_damping_ratio
            )
        } else {
            format!(
                "<b>vibration, no unstable mode matched</b>: {:.0} Hz (λ {:.0} mm); the FE model has no unstable mode there",
                a.dominant_frequency_hz, a.wavelength_mm
            )
        };
        let _ = write!(
            o,
            "<div class=\"card\" data-alert-id=\"{}\" style=\"border-left-color:{}\"><b>{} · {} rail</b> <span class=\"lvl\" style=\"background:{}\">{}</span><br>{what}<br><span class=\"muted\">{}</span></div>",
            esc(&a.alert_id),
            level_hex(Some(l)),
            esc(&a.section_id),
            esc(&a.rail),
            level_hex(Some(l)),
            l.as_str(),
            esc(&a.summary)
        );
    }
    o.push_str("</div>");
}

fn record_row(x: &SectionRecord) -> String {
    let mut o = format!(
        "<tr data-section=\"{}\" data-passage=\"{}\" data-rail=\"{}\" data-sensor=\"{}\">",
        esc(&x.section_id),
        x.passage,
        x.rail,
        esc(&x.sensor_id)
    );
    o += &format!(
        "<td>{}</td><td class=\"n\">{}</td><td>{}</td>",
        esc(&x.sensor_id),
        x.passage,
        x.location
    );
    o += &num_cell("speed_mps", x.speed_mps, 3.6, 1, "km/h");
    o += &level_cell("level", x.level);
    o += &num_cell("risk_score", x.risk_score, 1.0, 2, "");
    let d = x.dominant.as_ref();
    o += &opt_cell(
        "dominant.frequency_hz",
        d.map(|p| p.frequency_hz),
        1.0,
        1,
        "Hz",
    );
    o += &opt_cell(
        "dominant.wavelength_mm",
        d.map(|p| p.wavelength_mm),
        1.0,
        1,
        "mm",
    );
    o += &opt_cell(
        "dominant.prominence_db",
        d.map(|p| p.prominence_db),
        1.0,
        1,
        "dB",
    );
    o += &match d {
        Some(p) => text_cell("dominant.kind", &kind_name(&p.kind)),
        None => "<td data-field=\"dominant.kind\" data-value=\"null\">—</td>".to_string(),
    };
    let m = x.matched_mode.as_ref();
    o += &opt_cell(
        "matched_mode.frequency_hz",
        m.map(|m| m.frequency_hz),
        1.0,
        1,
        "Hz",
    );
    o += &opt_cell(
        "matched_mode.damping_ratio",
        m.map(|m| m.damping_ratio),
        1.0,
        4,
        "",
    );
    o += &opt_cell("roughness_excess_db", x.roughness_excess_db, 1.0, 1, "dB");
    o += &format!(
        "<td data-field=\"complete\" data-value=\"{}\">{}</td>",
        x.complete,
        if x.complete { "yes" } else { "no" }
    );
    o += &text_cell("summary", &x.summary);
    o + "</tr>"
}

const RECORD_HEAD: &str = "<tr><th>sensor</th><th>passage</th><th>location</th><th>speed</th><th>level</th><th>risk</th><th>f</th><th>λ</th><th>prominence</th><th>kind</th><th>matched mode</th><th>ζ</th><th>roughness excess</th><th>complete</th><th>summary</th></tr>";

/// The plots of one (section, rail): time PSD, distance PSD and roughness of its
/// representative record, with the section's unstable modes.
fn rail_block(
    r: &ReportInput,
    idx: usize,
    rail: Rail,
    rec: &SectionRecord,
    kept: Option<&KeptSpectrum>,
    o: &mut String,
) {
    let sec = &r.line.sections[idx];
    let unstable: Vec<&crate::judge::Mode> = r
        .mode_tables
        .get(idx)
        .and_then(|t| t.as_ref())
        .map(|t| t.modes.iter().filter(|m| m.unstable).collect())
        .unwrap_or_default();
    let peaks: Vec<&PeakRecord> = rec
        .peaks
        .iter()
        .take(4)
        .chain(rec.vehicle_signatures.iter().take(3))
        .collect();
    let empty = KeptSpectrum::default();
    let kept = kept.unwrap_or(&empty);
    let marks =
        |pts: &[(f64, f64)], x_of: &dyn Fn(&PeakRecord) -> f64, unit: &str| -> Vec<PeakMark> {
            peaks
                .iter()
                .map(|p| {
                    let x = x_of(p);
                    PeakMark {
                        x,
                        db: curve_db_near(pts, x).unwrap_or(p.psd_db),
                        label: peak_label(p, x, unit),
                        signature: p.kind == PeakKind::VehicleSignature,
                    }
                })
                .collect()
        };
    // The distance spectrum from 10 mm to 2 m: shorter is below the resampling's band,
    // longer is the track's curvature and speed changes, not roughness.
    let distance: Vec<(f64, f64)> = kept
        .distance
        .points
        .iter()
        .copied()
        .filter(|p| (10.0..=2000.0).contains(&p.0))
        .collect();
    let t_marks = marks(&kept.time.points, &|p| p.frequency_hz, "Hz");
    let d_marks = marks(&distance, &|p| p.wavelength_mm, "mm");
    let matched = |f: f64| {
        rec.matched_mode
            .as_ref()
            .is_some_and(|m| (m.frequency_hz - f).abs() < 1e-9)
    };
    let tag = |f: f64| if matched(f) { "matched " } else { "" };
    let t_modes: Vec<ModeLine> = unstable
        .iter()
        .map(|m| ModeLine {
            x: m.frequency_hz,
            label: format!(
                "{}mode {:.0} Hz ζ={:.4}",
                tag(m.frequency_hz),
                m.frequency_hz,
                m.damping_ratio
            ),
        })
        .collect();
    let v = rec.speed_mps;
    let d_modes: Vec<ModeLine> = unstable
        .iter()
        .filter(|_| v > 0.0)
        .map(|m| ModeLine {
            x: v / m.frequency_hz * 1000.0,
            label: format!(
                "{}mode {:.0} Hz → {:.0} mm at {:.1} km/h, ζ={:.4}",
                tag(m.frequency_hz),
                m.frequency_hz,
                v / m.frequency_hz * 1000.0,
                v * 3.6,
                m.damping_ratio
            ),
        })
        .collect();
    let head = format!("{} {} rail", sec.id, rail);
    let src = format!(
        "{} passage {} at {:.1} km/h",
        rec.sensor_id,
        rec.passage,
        rec.speed_mps * 3.6
    );
    let fig = |kind: &str, svg: String, caption: &str| {
        format!(
            "<figure class=\"plot\" data-plot=\"{kind}\" data-section=\"{}\" data-rail=\"{rail}\">{svg}<figcaption>{}</figcaption></figure>",
            esc(&sec.id),
            esc(caption)
        )
    };
    let _ = write!(
        o,
        "<h3 data-section=\"{}\" data-rail=\"{rail}\">{} <span class=\"lvl\" style=\"background:{}\">{}</span> <span class=\"muted\">shown: {}</span></h3><div class=\"plots\">",
        esc(&sec.id),
        esc(&head),
        level_hex(Some(rec.level)),
        rec.level.as_str(),
        esc(&src)
    );
    o.push_str(&fig(
        "time-psd",
        plots::spectrum_svg(
            &format!("{head}: time PSD"),
            "frequency Hz",
            &kept.time.points,
            &t_marks,
            &t_modes,
        ),
        "acceleration PSD over time; triangles: peaks (grey: vehicle signatures); dashed: unstable FE modes",
    ));
    o.push_str(&fig(
        "distance-psd",
        plots::spectrum_svg(
            &format!("{head}: distance spectrum"),
            "wavelength mm",
            &distance,
            &d_marks,
            &d_modes,
        ),
        "PSD over chainage (1 mm grid), 10 mm to 2 m; unstable modes at λ = v / f for this passage's speed",
    ));
    o.push_str(&fig(
        "roughness",
        plots::roughness_svg(&format!("{head}: roughness"), &rec.roughness),
        "one-third-octave roughness levels (indicative) against the ISO 3095 limit",
    ));
    o.push_str("</div>");
}

fn sections(r: &ReportInput, o: &mut String) {
    o.push_str("<h2>Sections</h2>");
    for (idx, sec) in r.line.sections.iter().enumerate() {
        let recs: Vec<&SectionRecord> = r
            .records
            .iter()
            .filter(|x| x.section_id == sec.id)
            .collect();
        let _ = write!(
            o,
            "<section class=\"section\" id=\"section-{0}\" data-section=\"{0}\"><h2>{1}</h2><p class=\"muted\">{2:.0} – {3:.0} m, {4}, speed limit {5:.0} km/h, μ {6}, saturated: {7}</p>",
            esc(&sec.id),
            esc(&stripmap::section_label(sec)),
            sec.start_m,
            sec.end_m,
            contract_traction(sec),
            sec.speed_limit_kmh,
            sec.friction_coefficient,
            if sec.saturation.is_empty() {
                "none".to_string()
            } else {
                sec.saturation.iter().map(|x| x.as_str()).collect::<Vec<_>>().join(", ")
            }
        );
        if let Some(t) = r.mode_tables.get(idx).and_then(|t| t.as_ref()) {
            let un: Vec<String> = t
                .modes
                .iter()
                .filter(|m| m.unstable)
                .map(|m| format!("{:.1} Hz (ζ {:.4})", m.frequency_hz, m.damping_ratio))
                .collect();
            let _ = write!(
                o,
                "<p class=\"muted\" data-unstable-modes=\"{}\">FE: {} modes in the band, unstable: {}</p>",
                un.len(),
                t.modes.len(),
                if un.is_empty() { "none".into() } else { un.join(", ") }
            );
        }
        if recs.is_empty() {
            o.push_str("<p>No passage recorded in this section.</p></section>");
            continue;
        }
        let mut rails: Vec<Rail> = recs.iter().map(|x| x.rail).collect();
        rails.sort_by_key(|x| x.as_str());
        rails.dedup();
        for rail in rails {
            let of_rail: Vec<&SectionRecord> =
                recs.iter().copied().filter(|x| x.rail == rail).collect();
            if let Some(rep) = representative(&of_rail) {
                rail_block(r, idx, rail, rep, r.spectra.get(rep), o);
            }
        }
        let _ = write!(
            o,
            "<table class=\"records\" data-section=\"{}\">{RECORD_HEAD}",
            esc(&sec.id)
        );
        for x in &recs {
            o.push_str(&record_row(x));
        }
        o.push_str("</table></section>");
    }
}

fn contract_traction(s: &crate::config::Section) -> String {
    match serde_json::to_value(s.traction) {
        Ok(serde_json::Value::String(t)) => t,
        _ => String::new(),
    }
}

/// The whole page.
pub fn render_html(r: &ReportInput) -> String {
    let mut o = String::with_capacity(1 << 20);
    let _ = write!(
        o,
        "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>corrmon report: {0}</title><style>{STYLE}</style></head><body><h1>corrmon report: line {0}</h1><p class=\"muted\">{1} of {2}: {3} alert(s) standing, {4} withdrawn, {5} section record(s)</p>",
        esc(&r.line.line_id),
        esc(&r.run.front_end),
        esc(&r.run.source),
        r.alerts.len(),
        r.withdrawals.len(),
        r.records.len()
    );
    glance(r, &mut o);
    let _ = write!(
        o,
        "<h2>Strip map</h2><figure class=\"plot\" data-plot=\"strip-map\">{}<figcaption>each rail coloured by the worst level judged: <span class=\"lvl\" style=\"background:{}\">none</span> <span class=\"lvl\" style=\"background:{}\">advisory</span> <span class=\"lvl\" style=\"background:{}\">warning</span> <span class=\"lvl\" style=\"background:{}\">critical</span> <span class=\"lvl\" style=\"background:{}\">no data</span>; ▲ alerts</figcaption></figure>",
        stripmap::strip_map_svg(r.line, r.records, r.alerts, 1300),
        level_hex(Some(Level::None)),
        level_hex(Some(Level::Advisory)),
        level_hex(Some(Level::Warning)),
        level_hex(Some(Level::Critical)),
        level_hex(None),
    );
    let _ = write!(o, "<h2>Alerts</h2><table id=\"alerts\">{ALERT_HEAD}");
    for a in r.alerts {
        o.push_str(&alert_row(a));
    }
    o.push_str("</table>");
    if r.alerts.is_empty() {
        o.push_str("<p>No alert stands at the end of the run.</p>");
    }
    let _ = write!(o, "<h2>Withdrawn during the run</h2><table id=\"withdrawals\"><tr><th>alert</th><th>section</th><th>rail</th><th>why</th></tr>");
    for a in r.withdrawals {
        let _ = write!(
            o,
            "<tr data-alert-id=\"{0}\"><td>{0}</td>{1}{2}{3}</tr>",
            esc(&a.alert_id),
            text_cell("section_id", &a.section_id),
            text_cell("rail", &a.rail),
            text_cell("summary", &a.summary)
        );
    }
    o.push_str("</table>");
    if !r.signatures.is_empty() {
        o.push_str("<h2>Vehicle signatures (not rail defects)</h2><table id=\"signatures\"><tr><th>sensor</th><th>λ</th><th>kind</th><th>seen</th></tr>");
        for g in r.signatures {
            let _ = write!(
                o,
                "<tr><td>{}</td><td class=\"n\">{:.1} mm</td><td>{}</td><td>{}/{} sections</td></tr>",
                esc(&g.sensor_id),
                g.wavelength_mm,
                g.kind,
                g.sections_seen,
                g.sections_analysed
            );
        }
        o.push_str("</table>");
    }
    sections(r, &mut o);
    metadata(r, &mut o);
    o.push_str("</body></html>\n");
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escaping() {
        assert_eq!(esc("a<b & \"c\"'"), "a&lt;b &amp; &quot;c&quot;&#39;");
    }

    /// A number cell carries its value exactly (round trip) and prints it scaled.
    #[test]
    fn number_cells_round_trip() {
        let c = num_cell("speed_mps", 12.345678901234567, 3.6, 1, "km/h");
        assert!(c.contains("data-value=\"12.345678901234567\""), "{c}");
        assert!(c.contains(">44.4 km/h<"), "{c}");
        let n = num_cell("x", f64::NAN, 1.0, 1, "");
        assert!(n.contains("data-value=\"null\""));
    }
}
