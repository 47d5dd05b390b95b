//! Pure signal processing (a transform stage): Welch power spectral density over cached FFT
//! plans, distance-domain resampling of time signals, dominant-peak finding and indicative rail
//! roughness levels.
//!
//! Units: signals are in their physical unit (m/s² for accelerations); a time signal is sampled
//! in Hz and its spectrum is in unit²/Hz with bins in Hz; a distance signal is sampled in
//! samples/m and its spectrum is in unit²/(cycle/m) with bins in cycles/m. Levels are in dB.
//!
//! This module knows nothing about MCAP, DDS, sections or configuration files: it takes slices
//! and options and returns values. Bad input (too short, non-finite, non-monotonic, invalid
//! options) is reported as a [`DspError`], never as a panic.
//!
//! State: the only process-wide stores are read-only tables built once (FFT plans and Hann
//! windows per segment length, resampling kernels per option set); everything mutable (Welch
//! buffers, resampling buffers and banks) is owned by the caller's [`WelchPlanner`] and
//! [`Resampler`]. All code outside safe Rust is in `simd` (the run-time-detected AVX2/FMA paths,
//! behind safe wrappers).

mod peaks;
pub mod resample;
mod roughness;
#[allow(unsafe_code)]
mod simd;
mod welch;

pub use peaks::{
    find_peaks, prominence_at, Peak, PeakOptions, GUARD_BINS, MERGE_BINS, MIN_SIDE_BINS,
};
pub use resample::{
    prepare_kernel, resample_many_to_distance, resample_to_distance, DistanceSignal,
    ResampleOptions, Resampler, Sample, TrackInterp, TrackPoint,
};
pub use roughness::{
    roughness_excess_db, roughness_levels, ONE_THIRD_OCTAVE_CENTRES_CM, ROUGHNESS_REFERENCE_M,
};
pub use welch::{Psd, WelchOptions, WelchPlanner};

/// Everything that can go wrong in [`dsp`](self); each variant names the input and the place.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DspError {
    /// An input has fewer samples or points than the operation needs.
    #[error("{what}: {len} samples or points, need at least {needed}")]
    TooShort {
        what: &'static str,
        len: usize,
        needed: usize,
    },
    /// A sequence that must increase (time strictly, chainage not decreasing) goes backwards.
    #[error("{what}: point {index} goes backwards (expected a monotonic increase)")]
    NonMonotonic { what: &'static str, index: usize },
    /// A sample or point is NaN or infinite.
    #[error("{what}: value at index {index} is not finite")]
    NonFinite { what: &'static str, index: usize },
    /// An option or scalar argument is out of its allowed range.
    #[error("option {name} = {value}: expected {expected}")]
    BadOption {
        name: &'static str,
        value: f64,
        expected: &'static str,
    },
    /// The signal and the position track share no time interval.
    #[error(
        "signal (t = {signal_start_s} .. {signal_end_s} s) and position track \
         (t = {track_start_s} .. {track_end_s} s) do not overlap in time"
    )]
    NoOverlap {
        signal_start_s: f64,
        signal_end_s: f64,
        track_start_s: f64,
        track_end_s: f64,
    },
}

/// Result alias of this module.
pub type Result<T, E = DspError> = std::result::Result<T, E>;

/// True for a finite value > 0 (false for NaN).
fn positive_finite(x: f64) -> bool {
    x.is_finite() && x > 0.0
}

/// True when `lo <= hi` (false if either is NaN).
fn ordered(lo: f64, hi: f64) -> bool {
    lo <= hi
}

/// The index of the first non-finite value, as a [`DspError::NonFinite`] naming `what`.
#[inline(always)]
fn check_finite<T: Copy + Into<f64>>(what: &'static str, x: &[T]) -> Result<()> {
    // v·0 is 0 for a finite v and NaN for ±∞ and NaN; eight running sums of it stay finite
    // exactly when every sample is (vectorisable, no early exit); the position is looked for
    // only then.
    let mut acc = [0.0f64; 8];
    let chunks = x.chunks_exact(8);
    let tail = chunks
        .remainder()
        .iter()
        .map(|&v| v.into() * 0.0)
        .sum::<f64>();
    for c in chunks {
        for j in 0..8 {
            acc[j] += c[j].into() * 0.0;
        }
    }
    if (acc.iter().sum::<f64>() + tail).is_finite() {
        return Ok(());
    }
    match x.iter().position(|&v| !v.into().is_finite()) {
        Some(index) => Err(DspError::NonFinite { what, index }),
        None => Ok(()),
    }
}
