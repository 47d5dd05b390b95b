//! Spectra of one passage: time-domain and distance-domain Welch PSDs, dominant peaks of both
//! merged and classified (wavelength-fixed, frequency-fixed, indeterminate), and the indicative
//! rail roughness level.
//!
//! Role: transform, pure (uses [`crate::dsp`]; no I/O). Units: time PSD in (m/s²)²/Hz,
//! distance PSD in (m/s²)²/(cycle/m), frequency Hz, wavelength mm, levels dB.
//!
//! Why two domains: rail corrugation is fixed in wavelength, so resampled on chainage its line
//! stays sharp whatever the speed does, while in time it smears over the speed range; a
//! self-excited vibration is fixed in frequency and behaves the other way round. A component is
//! classified by the domain in which it is sharper by at least `classify_margin_db`; at constant
//! speed the two cannot be told apart and the peak is `indeterminate`.

//!
//! Files: `analyser` (the passage analysis: [`Analyser`], both domains' PSDs, resampling,
//! roughness), `peaks` (merging the domains' peaks and classifying them), `speed` (the speed
//! profile), `smear` (speed-smear humps, indistinguishable wayside peaks), `comb` (wheel-flat
//! combs).

mod analyser;
mod comb;
mod peaks;
mod smear;
mod speed;
#[cfg(test)]
mod tests;

pub use analyser::{rail_segment_cap_m, Analyser};
pub use comb::{wheel_comb_contrast, COMB_MIN_CONTRAST_DB};
pub use peaks::merge_peaks;
pub use smear::{smear_hump, SMEAR_HUMP_MARGIN_DB};
pub use speed::SpeedProfile;

use crate::dsp::{self, Psd};
use serde::Serialize;

/// How a dominant component behaves between the two domains.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PeakKind {
    WavelengthFixed,
    FrequencyFixed,
    Indeterminate,
    /// Recurs at one wavelength on one wheel over the run: gear mesh, wheel out-of-roundness or
    /// a wheel flat; not a rail defect.
    VehicleSignature,
}

impl PeakKind {
    pub fn as_msg(&self) -> u8 {
        match self {
            PeakKind::WavelengthFixed => 0,
            PeakKind::FrequencyFixed => 1,
            PeakKind::Indeterminate => 2,
            PeakKind::VehicleSignature => 3,
        }
    }
}

/// A dominant spectral peak of a passage.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DominantPeak {
    pub frequency_hz: f64,
    pub wavelength_mm: f64,
    /// Time-domain PSD at the peak, dB re 1 (m/s²)²/Hz; where the passage has no time spectrum
    /// at that frequency, the distance-domain PSD there converted at the passage speed
    /// (S_t(f) = S_x(f/v)/v), so that the contract's number is always a number.
    pub psd_db: f64,
    /// Prominence over the local baseline in the sharper domain, dB.
    pub prominence_db: f64,
    pub kind: PeakKind,
    /// Prominence in the time domain at this component, dB (None: not resolved there).
    pub time_prominence_db: Option<f64>,
    /// Prominence in the distance domain at this component, dB.
    pub distance_prominence_db: Option<f64>,
    /// Wavelength of the distance-domain peak of this component, mm (None: time-only peak).
    pub distance_wavelength_mm: Option<f64>,
}

/// One-third-octave roughness band.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RoughnessBand {
    pub wavelength_cm: f64,
    /// Indicative L_r, dB re 1 µm (None: band not resolved).
    pub level_db: Option<f64>,
    pub limit_db: f64,
}

/// Everything computed from one passage.
#[derive(Debug, Clone)]
pub struct PassageSpectra {
    pub time_psd: Option<Psd>,
    pub distance_psd: Option<Psd>,
    /// Strongest (most prominent) first.
    pub peaks: Vec<DominantPeak>,
    pub roughness: Vec<RoughnessBand>,
    /// max over bands of (L_r − limit), dB.
    pub roughness_excess_db: Option<f64>,
    pub samples_used: usize,
    pub speed_mps: f64,
    /// 2nd and 98th percentile of the speed over the passage, m/s.
    pub speed_range_mps: Option<(f64, f64)>,
    /// The passage's speed profile (for telling speed smears from lines).
    pub speeds: SpeedProfile,
}

/// Why a passage could not be analysed.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    #[error("{samples} finite samples in the passage, need at least {needed}")]
    TooFewSamples { samples: usize, needed: usize },
    #[error("train not moving through the passage (mean speed {speed_mps:.3} m/s)")]
    NotMoving { speed_mps: f64 },
    #[error("dsp: {0}")]
    Dsp(#[from] dsp::DspError),
}
