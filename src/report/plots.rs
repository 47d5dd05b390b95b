//! SVG charts of the report and of `corrmon modes --plot`, drawn with `plotters`' SVG backend
//! (text as `<text>` elements, no fonts needed): a PSD on a logarithmic axis with its peaks
//! and mode lines, the one-third-octave roughness against its limit, a stability diagram
//! (frequency against ζ, the unstable half shaded, participation as colour) and a what-if
//! sweep.
//!
//! Role: pure transform — numbers in, SVG text out.

use crate::spectra::RoughnessBand;
use plotters::prelude::*;

/// A marked peak: its x (Hz or mm), height (dB) and label.
#[derive(Debug, Clone)]
pub struct PeakMark {
    pub x: f64,
    pub db: f64,
    pub label: String,
    /// A vehicle signature (drawn grey, not as a rail defect).
    pub signature: bool,
}

/// A vertical line at an unstable mode (x in the plot's unit) with its label.
#[derive(Debug, Clone)]
pub struct ModeLine {
    pub x: f64,
    pub label: String,
}

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;
type Drawn = Result<(), Box<dyn std::error::Error>>;

const FONT: &str = "sans-serif";
const CURVE: RGBColor = RGBColor(21, 101, 192);
const PEAK: RGBColor = RGBColor(198, 40, 40);
const SIGNATURE: RGBColor = RGBColor(120, 120, 120);
const MODE: RGBColor = RGBColor(106, 27, 154);
const LIMIT: RGBColor = RGBColor(198, 40, 40);

/// Draws into a fresh SVG of `w` × `h` pixels; a drawing error becomes the figure's text.
fn svg(w: u32, h: u32, draw: impl FnOnce(&Area) -> Drawn) -> String {
    let mut s = String::new();
    let res = {
        let root = SVGBackend::with_string(&mut s, (w, h)).into_drawing_area();
        let r = root
            .fill(&WHITE)
            .map_err(|e| e.into())
            .and_then(|_| draw(&root));
        let p = root.present();
        r.and(p.map_err(|e| e.into()))
    };
    match res {
        Ok(()) => s,
        Err(e) => format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"40\"><text x=\"4\" y=\"20\">plot failed: {}</text></svg>",
            super::html::esc(&e.to_string())
        ),
    }
}

fn no_data(root: &Area, title: &str, what: &str) -> Drawn {
    root.draw(&Text::new(
        format!("{title}: {what}"),
        (10, 20),
        (FONT, 14).into_font(),
    ))?;
    Ok(())
}

/// Range of `v` padded by `pad` on each side (a flat or empty set gets ±1).
fn padded(v: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) = v
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    if hi - lo < 1e-9 {
        return (lo - 1.0, hi + 1.0);
    }
    (lo - pad * (hi - lo), hi + pad * (hi - lo))
}

/// Text to the right of `x` in the left half of a logarithmic axis, to its left beyond.
fn anchor(x: f64, x0: f64, x1: f64) -> plotters::style::text_anchor::Pos {
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    let frac = (x / x0).ln() / (x1 / x0).ln().max(1e-12);
    Pos::new(
        if frac < 0.5 { HPos::Left } else { HPos::Right },
        VPos::Bottom,
    )
}

/// As [`anchor`] on a linear axis.
fn anchor_lin(x: f64, x0: f64, x1: f64) -> plotters::style::text_anchor::Pos {
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    let frac = (x - x0) / (x1 - x0).max(1e-12);
    Pos::new(if frac < 0.5 { HPos::Left } else { HPos::Right }, VPos::Top)
}

/// A PSD (x ascending, > 0) on a logarithmic x axis, its peaks marked and labelled, the
/// mode lines drawn with their labels.
pub fn spectrum_svg(
    title: &str,
    x_desc: &str,
    points: &[(f64, f64)],
    peaks: &[PeakMark],
    modes: &[ModeLine],
) -> String {
    svg(640, 300, |root| {
        let pts: Vec<(f64, f64)> = points.iter().copied().filter(|p| p.0 > 0.0).collect();
        if pts.len() < 2 {
            return no_data(root, title, "no spectrum");
        }
        let x0 = pts[0].0;
        let x1 = pts[pts.len() - 1].0;
        let (y0, y1) = padded(
            pts.iter().map(|p| p.1).chain(peaks.iter().map(|p| p.db)),
            0.08,
        );
        let y1 = y1 + 0.12 * (y1 - y0);
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FONT, 15))
            .margin(8)
            .x_label_area_size(34)
            .y_label_area_size(48)
            .build_cartesian_2d((x0..x1).log_scale(), y0..y1)?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc("PSD dB")
            .label_style((FONT, 11))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        for (i, m) in modes.iter().enumerate() {
            if !(m.x > x0 && m.x < x1) {
                continue;
            }
            chart.draw_series(DashedLineSeries::new(
                [(m.x, y0), (m.x, y1)],
                5,
                4,
                MODE.stroke_width(2),
            ))?;
            // Mode labels low in the plot, peak labels above their peaks: they do not meet.
            let y = y0 + (0.06 + 0.07 * (i % 3) as f64) * (y1 - y0);
            chart.draw_series(std::iter::once(Text::new(
                format!(" {} ", m.label),
                (m.x, y),
                (FONT, 12).into_font().color(&MODE).pos(anchor(m.x, x0, x1)),
            )))?;
        }
        chart.draw_series(LineSeries::new(pts.iter().copied(), CURVE.stroke_width(1)))?;
        for p in peaks {
            if !(p.x >= x0 && p.x <= x1) {
                continue;
            }
            let c = if p.signature { SIGNATURE } else { PEAK };
            chart.draw_series(std::iter::once(TriangleMarker::new(
                (p.x, p.db),
                6,
                c.filled(),
            )))?;
            chart.draw_series(std::iter::once(Text::new(
                format!(" {} ", p.label),
                (p.x, p.db + 0.05 * (y1 - y0)),
                (FONT, 12).into_font().color(&c).pos(anchor(p.x, x0, x1)),
            )))?;
        }
        Ok(())
    })
}

/// One-third-octave roughness levels (dB re 1 µm) against the ISO 3095 limit, wavelength on a
/// logarithmic axis; bands not resolved are left out.
pub fn roughness_svg(title: &str, bands: &[RoughnessBand]) -> String {
    svg(640, 260, |root| {
        let lv: Vec<(f64, f64)> = bands
            .iter()
            .filter_map(|b| b.level_db.map(|l| (b.wavelength_cm, l)))
            .filter(|p| p.0 > 0.0 && p.1.is_finite())
            .collect();
        let lim: Vec<(f64, f64)> = bands
            .iter()
            .map(|b| (b.wavelength_cm, b.limit_db))
            .filter(|p| p.0 > 0.0 && p.1.is_finite())
            .collect();
        if lim.len() < 2 {
            return no_data(root, title, "no roughness bands");
        }
        let (x0, x1) = lim.iter().fold((f64::INFINITY, 0.0f64), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        });
        let (y0, y1) = padded(lv.iter().chain(&lim).map(|p| p.1), 0.1);
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FONT, 15))
            .margin(8)
            .x_label_area_size(34)
            .y_label_area_size(48)
            .build_cartesian_2d((x0 * 0.9..x1 * 1.1).log_scale(), y0..y1)?;
        chart
            .configure_mesh()
            .x_desc("wavelength cm (1/3 octave)")
            .y_desc("L_r dB re 1 µm")
            .label_style((FONT, 11))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        chart
            .draw_series(DashedLineSeries::new(
                lim.iter().copied(),
                6,
                3,
                LIMIT.stroke_width(2),
            ))?
            .label("ISO 3095 limit")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], LIMIT.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(lv.iter().copied(), CURVE.stroke_width(2)))?
            .label("measured L_r")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], CURVE.stroke_width(2)));
        chart.draw_series(
            lv.iter()
                .map(|&p| Circle::new(p, 3, CURVE.filled()))
                .collect::<Vec<_>>(),
        )?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .label_font((FONT, 11))
            .draw()?;
        Ok(())
    })
}

/// A mode of a stability diagram: frequency, ζ and participation fractions (rails together,
/// wheelset, support).
#[derive(Debug, Clone, Copy)]
pub struct ModePoint {
    pub frequency_hz: f64,
    pub damping_ratio: f64,
    pub rails: f64,
    pub wheelset: f64,
    pub support: f64,
}

/// The colour of a participation mix: red rails, green wheelset, blue support.
pub fn participation_colour(m: &ModePoint) -> RGBColor {
    let s = (m.rails + m.wheelset + m.support).max(1e-12);
    let c = |f: f64| (40.0 + 200.0 * (f / s).clamp(0.0, 1.0)) as u8;
    RGBColor(c(m.rails), c(m.wheelset), c(m.support))
}

/// Frequency against ζ, the unstable half (ζ < 0) shaded, each mode a dot coloured by its
/// participation (red rails, green wheelset, blue support).
pub fn stability_svg(title: &str, modes: &[ModePoint]) -> String {
    svg(640, 320, |root| {
        if modes.is_empty() {
            return no_data(root, title, "no modes in the band");
        }
        let (x0, x1) = padded(modes.iter().map(|m| m.frequency_hz), 0.04);
        // Heavily damped modes (ζ > ZETA_SHOWN) would squeeze the ones near the boundary
        // into a line: drawn at the top edge instead.
        const ZETA_SHOWN: f64 = 0.05;
        let (z0, z1) = padded(modes.iter().map(|m| m.damping_ratio.min(ZETA_SHOWN)), 0.1);
        let (z0, z1) = (z0.min(-0.005), z1.max(0.005));
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FONT, 15))
            .margin(8)
            .x_label_area_size(34)
            .y_label_area_size(56)
            .build_cartesian_2d(x0.max(0.0)..x1, z0..z1)?;
        chart.draw_series(std::iter::once(Rectangle::new(
            [(x0.max(0.0), z0), (x1, 0.0)],
            RGBColor(255, 205, 210).filled(),
        )))?;
        chart
            .configure_mesh()
            .x_desc("frequency Hz")
            .y_desc("damping ratio ζ")
            .label_style((FONT, 11))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        chart.draw_series(std::iter::once(Text::new(
            "unstable (ζ < 0)",
            (x0.max(0.0) + 0.01 * (x1 - x0), z0 + 0.08 * (z1 - z0)),
            (FONT, 12).into_font().color(&PEAK),
        )))?;
        chart.draw_series(LineSeries::new(
            [(x0.max(0.0), 0.0), (x1, 0.0)],
            BLACK.stroke_width(1),
        ))?;
        chart.draw_series(
            modes
                .iter()
                .map(|m| {
                    Circle::new(
                        (m.frequency_hz, m.damping_ratio.min(ZETA_SHOWN)),
                        5,
                        participation_colour(m).filled(),
                    )
                })
                .collect::<Vec<_>>(),
        )?;
        for m in modes.iter().filter(|m| m.damping_ratio < -1e-5) {
            chart.draw_series(std::iter::once(Circle::new(
                (m.frequency_hz, m.damping_ratio),
                8,
                BLACK.stroke_width(2),
            )))?;
            chart.draw_series(std::iter::once(Text::new(
                format!(" {:.1} Hz, ζ {:.4}", m.frequency_hz, m.damping_ratio),
                (m.frequency_hz, m.damping_ratio),
                (FONT, 12)
                    .into_font()
                    .color(&BLACK)
                    .pos(anchor_lin(m.frequency_hz, x0, x1)),
            )))?;
        }
        root.draw(&Text::new(
            "colour: red rails, green wheelset, blue support (kinetic-energy share); ringed: unstable; ζ > 0.05 drawn at 0.05",
            (60, 306),
            (FONT, 11).into_font(),
        ))?;
        Ok(())
    })
}

/// An axis number: engineering notation for large or small magnitudes (2.0e7), else up to
/// three decimals.
pub fn axis_number(v: &f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-2..1e4).contains(&a) {
        format!("{v:.1e}")
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// One curve of a sweep plot.
#[derive(Debug, Clone)]
pub struct SweepCurve {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    /// Drawn dashed (a check, e.g. fresh solves).
    pub dashed: bool,
}

/// A what-if sweep: `y_desc` against the swept parameter, one curve per tracked mode; the
/// ζ = 0 line drawn when `zero_line` (below it: unstable).
pub fn sweep_svg(
    title: &str,
    x_desc: &str,
    y_desc: &str,
    curves: &[SweepCurve],
    zero_line: bool,
) -> String {
    svg(640, 320, |root| {
        let all = || curves.iter().flat_map(|c| c.points.iter());
        if all().count() == 0 {
            return no_data(root, title, "nothing to plot");
        }
        let (x0, x1) = padded(all().map(|p| p.0), 0.02);
        let (y0, y1) = padded(all().map(|p| p.1).chain(zero_line.then_some(0.0)), 0.1);
        let mut chart = ChartBuilder::on(root)
            .caption(title, (FONT, 15))
            .margin(8)
            .x_label_area_size(34)
            .y_label_area_size(56)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        if zero_line && y0 < 0.0 {
            chart.draw_series(std::iter::once(Rectangle::new(
                [(x0, y0), (x1, 0.0)],
                RGBColor(255, 205, 210).filled(),
            )))?;
        }
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .x_label_formatter(&axis_number)
            .y_label_formatter(&axis_number)
            .label_style((FONT, 11))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        for (i, c) in curves.iter().enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            let style = colour.stroke_width(2);
            if c.dashed {
                chart
                    .draw_series(c.points.iter().map(|&p| Cross::new(p, 6, style)))?
                    .label(c.label.clone())
                    .legend(move |(x, y)| Cross::new((x + 8, y), 5, style));
            } else {
                chart
                    .draw_series(LineSeries::new(c.points.iter().copied(), style))?
                    .label(c.label.clone())
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], style));
                chart.draw_series(c.points.iter().map(|&p| Circle::new(p, 3, colour.filled())))?;
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .label_font((FONT, 11))
            .draw()?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A spectrum plot is an SVG with the curve drawn and every label as text.
    #[test]
    fn spectrum_plot_has_curve_peak_and_mode_labels() {
        let pts: Vec<(f64, f64)> = (1..200).map(|i| (i as f64 * 5.0, -(i as f64))).collect();
        let s = spectrum_svg(
            "S02 inner: time PSD",
            "frequency Hz",
            &pts,
            &[PeakMark {
                x: 300.0,
                db: -60.0,
                label: "300 Hz wavelength-fixed".into(),
                signature: false,
            }],
            &[ModeLine {
                x: 420.0,
                label: "mode 420 Hz ζ=-0.010".into(),
            }],
        );
        assert!(s.starts_with("<svg"), "{}", &s[..80.min(s.len())]);
        assert!(s.contains("<polyline"));
        assert!(s.contains("300 Hz wavelength-fixed"));
        assert!(s.contains("mode 420 Hz ζ=-0.010"));
        assert!(!s.contains("plot failed"));
    }

    #[test]
    fn empty_inputs_say_so() {
        assert!(spectrum_svg("t", "x", &[], &[], &[]).contains("no spectrum"));
        assert!(stability_svg("t", &[]).contains("no modes"));
        assert!(roughness_svg("t", &[]).contains("no roughness"));
    }

    /// The participation colour is that of the dominant part.
    #[test]
    fn participation_colours() {
        let m = |r, w, s| ModePoint {
            frequency_hz: 1.0,
            damping_ratio: 0.0,
            rails: r,
            wheelset: w,
            support: s,
        };
        let c = participation_colour(&m(1.0, 0.0, 0.0));
        assert!(c.0 > 200 && c.1 < 50 && c.2 < 50);
        let c = participation_colour(&m(0.0, 0.0, 2.0));
        assert!(c.2 > 200 && c.0 < 50);
    }
}
