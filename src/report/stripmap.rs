//! The strip map of the report: the line over chainage as two bands (left and right rail in
//! the direction of increasing chainage), each section's band coloured by the worst level
//! judged on that rail, the sections labelled with id, track form and radius, the alerts
//! marked where they stand.
//!
//! Role: pure transform — the line, records and alerts in, SVG text out.

use crate::config::{Geometry, Line, Side};
use crate::judge::Level;
use crate::monitor::SectionRecord;
use crate::msg::CorrugationAlert;
use plotters::prelude::*;

/// The colour of a level (grey: not judged).
pub fn level_colour(l: Option<Level>) -> RGBColor {
    match l {
        None => RGBColor(200, 200, 200),
        Some(Level::None) => RGBColor(102, 187, 106),
        Some(Level::Advisory) => RGBColor(253, 216, 53),
        Some(Level::Warning) => RGBColor(251, 140, 0),
        Some(Level::Critical) => RGBColor(211, 47, 47),
    }
}

/// CSS hex of [`level_colour`].
pub fn level_hex(l: Option<Level>) -> String {
    let c = level_colour(l);
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

/// The worst level judged on the rail of `side` in section `idx` (None: no record).
pub fn worst_level(
    line: &Line,
    records: &[SectionRecord],
    idx: usize,
    side: Side,
) -> Option<Level> {
    let s = &line.sections[idx];
    let rail = s.rail_for_side(side);
    records
        .iter()
        .filter(|r| r.section_id == s.id && r.rail == rail && r.error.is_none())
        .map(|r| r.level)
        .max()
}

/// What a section's label says: "S02 · ssfst_dtvi2 · R 350 m left".
pub fn section_label(s: &crate::config::Section) -> String {
    let g = match s.geometry {
        Geometry::Tangent => "tangent".to_string(),
        Geometry::Curve {
            radius_m,
            direction,
        } => format!(
            "R {radius_m:.0} m {}",
            match direction {
                crate::config::CurveDirection::Left => "left",
                crate::config::CurveDirection::Right => "right",
            }
        ),
    };
    format!("{} · {} · {g}", s.id, s.track_form_key)
}

/// The strip map (`width` pixels wide).
pub fn strip_map_svg(
    line: &Line,
    records: &[SectionRecord],
    alerts: &[CorrugationAlert],
    width: u32,
) -> String {
    let mut out = String::new();
    let res: Result<(), Box<dyn std::error::Error>> = (|| {
        let root = SVGBackend::with_string(&mut out, (width, 230)).into_drawing_area();
        root.fill(&WHITE)?;
        let (c0, c1) = match (line.sections.first(), line.sections.last()) {
            (Some(a), Some(b)) => (a.start_m, b.end_m),
            _ => (0.0, 1.0),
        };
        let mut chart = ChartBuilder::on(&root)
            .margin(10)
            .x_label_area_size(34)
            .y_label_area_size(70)
            .build_cartesian_2d(c0..c1, 0.0..5.0)?;
        chart
            .configure_mesh()
            .disable_y_mesh()
            .disable_y_axis()
            .x_desc("chainage m")
            .label_style(("sans-serif", 11))
            .light_line_style(RGBColor(240, 240, 240))
            .draw()?;
        // Rows: left rail at y 2.6..3.4, right rail at 1.1..1.9.
        let rows = [
            (Side::Left, 2.6, "left rail"),
            (Side::Right, 1.1, "right rail"),
        ];
        for (idx, s) in line.sections.iter().enumerate() {
            for &(side, y, _) in &rows {
                let l = worst_level(line, records, idx, side);
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(s.start_m, y), (s.end_m, y + 0.8)],
                    level_colour(l).filled(),
                )))?;
                chart.draw_series(std::iter::once(Text::new(
                    s.rail_for_side(side).as_str().to_string(),
                    (s.start_m + 0.01 * (c1 - c0), y + 0.55),
                    ("sans-serif", 11).into_font(),
                )))?;
            }
            chart.draw_series(std::iter::once(PathElement::new(
                [(s.start_m, 0.8), (s.start_m, 4.9)],
                BLACK.stroke_width(1),
            )))?;
            chart.draw_series(std::iter::once(Text::new(
                s.id.clone(),
                (s.start_m + 0.01 * (c1 - c0), 4.7),
                ("sans-serif", 13).into_font().style(FontStyle::Bold),
            )))?;
            let label = section_label(s);
            let detail = label
                .split_once(" · ")
                .map(|x| x.1)
                .unwrap_or("")
                .to_string();
            chart.draw_series(std::iter::once(Text::new(
                detail,
                (s.start_m + 0.01 * (c1 - c0), 4.15),
                ("sans-serif", 10).into_font(),
            )))?;
        }
        for a in alerts {
            let Some((idx, s)) = line
                .sections
                .iter()
                .enumerate()
                .find(|(_, s)| s.id == a.section_id)
            else {
                continue;
            };
            let side = [Side::Left, Side::Right]
                .into_iter()
                .find(|&sd| s.rail_for_side(sd).as_str() == a.rail);
            let Some(side) = side else { continue };
            let y = rows
                .iter()
                .find(|r| r.0 == side)
                .map(|r| r.1)
                .unwrap_or(0.0);
            let x = 0.5 * (a.chainage_start_m + a.chainage_end_m);
            let _ = idx;
            chart.draw_series(std::iter::once(TriangleMarker::new(
                (x, y + 0.4),
                9,
                BLACK.filled(),
            )))?;
            let matched = if a.matched_mode_frequency_hz.is_finite() {
                "mode matched"
            } else {
                "no unstable mode"
            };
            chart.draw_series(std::iter::once(Text::new(
                format!(
                    "{:.0} Hz · {:.0} mm · {matched}",
                    a.dominant_frequency_hz, a.wavelength_mm
                ),
                (
                    x - 0.06 * (c1 - c0),
                    if side == Side::Left { 3.7 } else { 0.55 },
                ),
                ("sans-serif", 11).into_font().style(FontStyle::Bold),
            )))?;
        }
        for &(_, y, name) in &rows {
            root.draw(&Text::new(
                name,
                (8, chart.backend_coord(&(c0, y + 0.55)).1),
                ("sans-serif", 11).into_font(),
            ))?;
        }
        root.present()?;
        Ok(())
    })();
    match res {
        Ok(()) => out,
        Err(e) => format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"40\"><text x=\"4\" y=\"20\">strip map failed: {}</text></svg>",
            super::html::esc(&e.to_string())
        ),
    }
}
