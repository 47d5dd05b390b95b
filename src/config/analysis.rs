//! Analysis settings (`config/analysis.yaml`): spectral estimation, peak finding, vehicle
//! signatures, judgement thresholds and the ISO 3095 roughness limit spectrum.

use super::{parse_yaml, ConfigError, Result};
use serde::{Deserialize, Serialize};

/// Spectral estimation and peak finding.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SpectraSettings {
    /// Welch segment length of the time-domain PSD, samples.
    pub time_segment_len: usize,
    /// Welch overlap of the time-domain PSD, samples.
    pub time_overlap: usize,
    /// Step of the uniform chainage grid of the distance-domain signal, m (1–2 mm).
    pub distance_step_m: f64,
    /// Welch segment length of the distance-domain PSD, samples of the chainage grid.
    pub distance_segment_len: usize,
    /// Welch overlap of the distance-domain PSD, samples.
    pub distance_overlap: usize,
    /// Frequency band searched for dominant peaks, Hz.
    pub band_hz: [f64; 2],
    /// Wavelength band searched for dominant peaks, mm.
    pub band_wavelength_mm: [f64; 2],
    /// Width of the smoothed local baseline, octaves.
    pub baseline_octaves: f64,
    /// A local maximum is a peak when it stands this far above the baseline, dB.
    pub min_prominence_db: f64,
    /// At most this many peaks per spectrum are reported.
    pub max_peaks: usize,
    /// Peaks of the two domains are the same component when their frequencies agree within
    /// this relative tolerance.
    pub same_peak_tolerance: f64,
    /// A component is classified by the domain where it is sharper by at least this much, dB;
    /// otherwise it is indeterminate.
    pub classify_margin_db: f64,
    /// Fewer samples than this in a passage: not analysed.
    pub min_samples: usize,
}

/// Recognition of vehicle signatures (gear mesh, wheel out-of-roundness, wheel flats).
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SignatureSettings {
    /// Relative wavelength tolerance of a match to 2πR/n or to a recurring wavelength.
    pub wavelength_tolerance: f64,
    /// Highest out-of-roundness order n considered (λ = 2πR/n).
    pub max_order: u32,
    /// A wavelength that recurs on the same sensor in at least this fraction of the run's
    /// analysed sections is a vehicle signature.
    pub recurrence_fraction: f64,
    /// ... and in at least this many distinct sections.
    pub min_sections: usize,
    /// A recurring wavelength that matches neither the gear mesh nor a wheel order must recur
    /// in at least this fraction of the sections to count as a vehicle signature.
    pub unexplained_fraction: f64,
}

/// Judgement thresholds.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct JudgeSettings {
    /// A rail peak at least this prominent is an advisory, dB.
    pub advisory_prominence_db: f64,
    /// Warning: prominence at least this, dB ...
    pub warning_prominence_db: f64,
    /// ... or roughness level above the limit by at least this, dB (with an advisory peak).
    pub warning_roughness_excess_db: f64,
    /// Critical: prominence at least this, dB, and roughness excess at least the next value.
    pub critical_prominence_db: f64,
    pub critical_roughness_excess_db: f64,
    /// A peak on one rail seen also on the other rail of the same wheelset within this many dB
    /// of... weaker by at least this many dB is cross-talk through the axle, not a defect.
    pub crosstalk_margin_db: f64,
    /// Relative frequency tolerance of mode matching (used once FE mode tables exist).
    pub mode_match_tolerance: f64,
}

/// One band of the ISO 3095 limit spectrum.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RoughnessLimitBand {
    pub wavelength_cm: f64,
    pub limit_db: f64,
}

/// All analysis settings.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Analysis {
    pub spectra: SpectraSettings,
    pub signatures: SignatureSettings,
    pub judge: JudgeSettings,
    /// ISO 3095 rail roughness limit, dB re 1 µm, by one-third-octave wavelength band.
    pub roughness_limit: Vec<RoughnessLimitBand>,
}

impl Analysis {
    pub fn parse(file: &str, text: &str) -> Result<Analysis> {
        let a: Analysis = parse_yaml(file, text)?;
        a.validate(file)?;
        Ok(a)
    }

    fn validate(&self, file: &str) -> Result<()> {
        let err = |k: &str, m: String| Err(ConfigError::new(file, k, m));
        let s = &self.spectra;
        if s.time_segment_len < 64 || s.time_overlap >= s.time_segment_len {
            return err(
                "spectra.time_segment_len",
                "needs >= 64 samples and overlap < segment length".into(),
            );
        }
        if s.distance_segment_len < 64 || s.distance_overlap >= s.distance_segment_len {
            return err(
                "spectra.distance_segment_len",
                "needs >= 64 samples and overlap < segment length".into(),
            );
        }
        if !(s.distance_step_m >= 0.0005 && s.distance_step_m <= 0.005) {
            return err(
                "spectra.distance_step_m",
                format!("must be in 0.0005..0.005 m, got {}", s.distance_step_m),
            );
        }
        if !(s.band_hz[0] > 0.0 && s.band_hz[1] > s.band_hz[0]) {
            return err(
                "spectra.band_hz",
                "must be [low, high] with 0 < low < high".into(),
            );
        }
        if !(s.band_wavelength_mm[0] > 0.0 && s.band_wavelength_mm[1] > s.band_wavelength_mm[0]) {
            return err(
                "spectra.band_wavelength_mm",
                "must be [low, high] with 0 < low < high".into(),
            );
        }
        if !(s.baseline_octaves > 0.05 && s.baseline_octaves < 4.0) {
            return err("spectra.baseline_octaves", "must be in (0.05, 4)".into());
        }
        if s.max_peaks == 0 {
            return err("spectra.max_peaks", "must be >= 1".into());
        }
        let j = &self.judge;
        if !(j.advisory_prominence_db <= j.warning_prominence_db
            && j.warning_prominence_db <= j.critical_prominence_db)
        {
            return err(
                "judge",
                "needs advisory <= warning <= critical prominence".into(),
            );
        }
        if self.roughness_limit.is_empty() {
            return err("roughness_limit", "must list the limit bands".into());
        }
        if self.roughness_limit.windows(2).any(|w| {
            w[1].wavelength_cm.partial_cmp(&w[0].wavelength_cm) != Some(std::cmp::Ordering::Less)
        }) {
            return err(
                "roughness_limit",
                "bands must be listed from long to short wavelength".into(),
            );
        }
        let g = &self.signatures;
        if !(g.wavelength_tolerance > 0.0 && g.wavelength_tolerance < 0.1) {
            return err(
                "signatures.wavelength_tolerance",
                "must be in (0, 0.1)".into(),
            );
        }
        if !(g.recurrence_fraction > 0.0 && g.recurrence_fraction <= 1.0) {
            return err("signatures.recurrence_fraction", "must be in (0, 1]".into());
        }
        Ok(())
    }
}
