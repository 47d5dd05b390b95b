//! The run report as one self-contained HTML page (`report.html`): a strip map of the line,
//! per section and rail the time and distance spectra with their peaks and the section's
//! unstable modes, the one-third-octave roughness against the ISO 3095 limit, the alerts and
//! withdrawals, and the run's metadata.
//!
//! Role: pure transform — data in, `String` out; no file, no clock. Both front ends (`replay`
//! and the live node at shutdown) collect the same final state into a [`ReportInput`] and
//! write what [`render_html`] returns. The spectra come from the monitor's
//! `SectionSpectrum` events, reduced on arrival by [`SpectrumStore::keep`] to what a plot can
//! show (a few hundred points per curve, peaks kept), so no passage's full arrays are held.
//! Files: `html` (the page, its tables with `data-` attributes), `plots` (SVG charts drawn
//! with `plotters`), `stripmap` (the line over chainage).

pub mod foxglove;
pub mod html;
pub mod plots;
pub mod stripmap;

use crate::config::Line;
use crate::judge::signatures::Signature;
use crate::judge::ModeTable;
use crate::monitor::SectionRecord;
use crate::msg::{CorrugationAlert, SectionSpectrum};
use std::collections::BTreeMap;

pub use html::render_html;

/// Points kept per spectrum curve: enough for a 700-pixel-wide plot.
pub const KEPT_POINTS: usize = 600;

/// A spectrum curve reduced for plotting: (x, PSD in dB) with x ascending.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Curve {
    pub points: Vec<(f64, f64)>,
}

/// The spectra of one (section passage, rail, sensor), reduced for plotting.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct KeptSpectrum {
    /// Time-domain PSD: (frequency Hz, dB re 1 (m/s²)²/Hz).
    pub time: Curve,
    /// Distance-domain PSD: (wavelength mm, dB re 1 (m/s²)²·m), wavelength ascending.
    pub distance: Curve,
}

/// Key of a record: (section_id, passage, rail, sensor_id).
pub type RecordKey = (String, u32, String, String);

/// The reduced spectra of a run, by record.
#[derive(Debug, Clone, Default)]
pub struct SpectrumStore {
    pub spectra: BTreeMap<RecordKey, KeptSpectrum>,
}

impl SpectrumStore {
    /// Keeps a reduced copy of a spectrum message's two PSDs (the latest per record).
    pub fn keep(&mut self, m: &SectionSpectrum) {
        let time = reduce(&m.time_psd, m.time_bin_hz, |f| f);
        let distance = reduce(&m.distance_psd, m.distance_bin_per_m, |k| 1000.0 / k);
        self.spectra.insert(
            (
                m.section_id.clone(),
                m.passage,
                m.rail.clone(),
                m.sensor_id.clone(),
            ),
            KeptSpectrum { time, distance },
        );
    }

    pub fn get(&self, r: &SectionRecord) -> Option<&KeptSpectrum> {
        self.spectra.get(&(
            r.section_id.clone(),
            r.passage,
            r.rail.as_str().to_string(),
            r.sensor_id.clone(),
        ))
    }
}

/// PSD values on bins `i · bin` (i ≥ 1; bin 0 is DC) to at most [`KEPT_POINTS`] points in dB,
/// x = `to_x(i · bin)`, sorted by x: bins are grouped on a logarithmic axis and each group
/// keeps its maximum, so a narrow peak stays at its height. Non-positive and non-finite values
/// are left out.
pub fn reduce(values: &[f32], bin: f64, to_x: impl Fn(f64) -> f64) -> Curve {
    let mut points = Vec::new();
    if bin.is_nan() || bin <= 0.0 || values.len() < 2 {
        return Curve { points };
    }
    let n = values.len() - 1;
    let (lo, hi) = (1.0f64.ln(), (n as f64).ln().max(1e-9));
    let groups = KEPT_POINTS.min(n);
    let mut g_start = 1usize;
    for g in 0..groups {
        let g_end = if g + 1 == groups {
            n + 1
        } else {
            ((lo + (hi - lo) * (g + 1) as f64 / groups as f64)
                .exp()
                .round() as usize)
                .clamp(g_start, n + 1)
        };
        let best = (g_start..g_end)
            .filter(|&i| values[i].is_finite() && values[i] > 0.0)
            .max_by(|&a, &b| values[a].total_cmp(&values[b]));
        if let Some(i) = best {
            points.push((to_x(i as f64 * bin), 10.0 * (values[i] as f64).log10()));
        }
        g_start = g_end;
    }
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    Curve { points }
}

/// What a run was: the facts of its metadata block.
#[derive(Debug, Clone, Default)]
pub struct RunInfo {
    /// `replay` or `run` (the live node).
    pub front_end: String,
    /// The bag replayed, or the input topics of the live node.
    pub source: String,
    pub line_file: String,
    pub messages_read: u64,
    /// First and last receive time of the inputs (ns).
    pub receive_span_ns: Option<(u64, u64)>,
    /// Damaged input: one line each, naming file and place.
    pub input_errors: Vec<String>,
    pub warnings: Vec<String>,
    /// Whether FE mode matching was on (mode tables given).
    pub modes_on: bool,
}

/// Everything the report shows: the final state of a run.
#[derive(Debug, Clone, Copy)]
pub struct ReportInput<'a> {
    pub line: &'a Line,
    pub records: &'a [SectionRecord],
    pub alerts: &'a [CorrugationAlert],
    pub withdrawals: &'a [CorrugationAlert],
    pub signatures: &'a [Signature],
    /// Per section index (line order); empty or None where there is no table.
    pub mode_tables: &'a [Option<ModeTable>],
    pub spectra: &'a SpectrumStore,
    pub run: &'a RunInfo,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A single narrow line keeps its height and place through the reduction, and the curve
    /// is sorted whatever the direction of the x mapping.
    #[test]
    fn reduction_keeps_a_narrow_peak() {
        let mut v = vec![1e-6f32; 20_001];
        v[12_345] = 1e-2;
        let c = reduce(&v, 0.25, |f| f);
        assert!(c.points.len() <= KEPT_POINTS);
        let top = c
            .points
            .iter()
            .cloned()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert_eq!(top.0, 12_345.0 * 0.25);
        assert!((top.1 - (-20.0)).abs() < 1e-5);
        let d = reduce(&v, 0.5, |k| 1000.0 / k);
        assert!(d.points.windows(2).all(|w| w[0].0 < w[1].0));
        let dtop = d.points.iter().max_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
        assert!((dtop.0 - 1000.0 / (12_345.0 * 0.5)).abs() < 1e-12);
    }

    #[test]
    fn reduction_of_nothing_is_empty() {
        assert!(reduce(&[], 1.0, |f| f).points.is_empty());
        assert!(reduce(&[1.0, 2.0], 0.0, |f| f).points.is_empty());
        assert_eq!(reduce(&[1.0, 0.0, -1.0], 1.0, |f| f).points.len(), 0);
    }
}
