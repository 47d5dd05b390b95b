//! Rust mirrors of the `corrmon_msgs` interface package (`msg/*.msg`) and their CDR encoding.
//!
//! Role: data types shared by every stage. The structs are hand-mirrored from the `.msg` files
//! (field order is the wire order); `tests/python/test_msgs.py` parses the `.msg` files with the
//! ROS 2 IDL tools and checks our CDR bytes against an independent encoder. Units are SI.
//!
//! CDR is done by the `cdr-encoding` crate (the one RustDDS uses); this module only adds the
//! 4-byte encapsulation header (`CDR_LE` = `00 01 00 00`) that ROS 2 puts in front of every
//! serialized message, and the rosbag2-style schema text (definition plus dependencies).

use byteorder::LittleEndian;
use serde::{de::DeserializeOwned, Deserialize, Serialize};

/// Encapsulation header of little-endian plain CDR, as ROS 2 writes it.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Errors of encoding and decoding messages.
#[derive(Debug, thiserror::Error)]
pub enum MsgError {
    #[error("message too short for a CDR encapsulation header ({len} bytes)")]
    TooShort { len: usize },
    #[error("unsupported CDR encapsulation {kind:#06x} (expected CDR_LE 0x0001 or CDR_BE 0x0000)")]
    Encapsulation { kind: u16 },
    #[error("CDR: {0}")]
    Cdr(#[from] cdr_encoding::Error),
}

pub type Result<T> = std::result::Result<T, MsgError>;

/// `builtin_interfaces/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    pub fn from_nanos(ns: u64) -> Time {
        Time {
            sec: (ns / 1_000_000_000) as i32,
            nanosec: (ns % 1_000_000_000) as u32,
        }
    }
    /// Nanoseconds since the epoch; negative times clamp to 0.
    pub fn as_nanos(&self) -> u64 {
        if self.sec < 0 {
            0
        } else {
            self.sec as u64 * 1_000_000_000 + self.nanosec as u64
        }
    }
    pub fn as_secs_f64(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }
}

/// `std_msgs/Header`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

/// `corrmon_msgs/msg/AccelChunk`: consecutive samples of one accelerometer axis.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct AccelChunk {
    pub header: Header,
    pub sensor_id: String,
    pub location: u8,
    pub side: u8,
    pub axis: u8,
    pub wheelset: u16,
    pub chainage_m: f64,
    pub sample_rate_hz: f64,
    pub samples: Vec<f32>,
}

impl AccelChunk {
    pub const LOCATION_AXLE_BOX: u8 = 0;
    pub const LOCATION_RAIL: u8 = 1;
    pub const SIDE_LEFT: u8 = 0;
    pub const SIDE_RIGHT: u8 = 1;
    pub const AXIS_VERTICAL: u8 = 0;
    pub const AXIS_LATERAL: u8 = 1;
    pub const AXIS_LONGITUDINAL: u8 = 2;
}

/// `corrmon_msgs/msg/TrackPosition`: chainage and speed of the leading wheelset.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TrackPosition {
    pub header: Header,
    pub line_id: String,
    pub chainage_m: f64,
    pub speed_mps: f64,
}

/// `corrmon_msgs/msg/CorrugationAlert`: one rail of one section passage judged at risk.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct CorrugationAlert {
    pub header: Header,
    pub alert_id: String,
    pub line_id: String,
    pub section_id: String,
    pub chainage_start_m: f64,
    pub chainage_end_m: f64,
    pub rail: String,
    pub level: u8,
    pub risk_score: f64,
    pub speed_mps: f64,
    pub dominant_frequency_hz: f64,
    pub wavelength_mm: f64,
    pub peak_psd_db: f64,
    pub peak_prominence_db: f64,
    pub matched_mode_frequency_hz: f64,
    pub matched_mode_damping_ratio: f64,
    pub summary: String,
}

impl CorrugationAlert {
    /// A withdrawal: the earlier alert with this `alert_id` no longer stands.
    pub const LEVEL_NONE: u8 = 0;
    pub const LEVEL_ADVISORY: u8 = 1;
    pub const LEVEL_WARNING: u8 = 2;
    pub const LEVEL_CRITICAL: u8 = 3;
}

/// `corrmon_msgs/msg/SectionSpectrum`: the spectra and verdict of one (passage, rail, sensor).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SectionSpectrum {
    pub header: Header,
    pub line_id: String,
    pub section_id: String,
    pub passage: u32,
    pub rail: String,
    pub sensor_id: String,
    pub complete: bool,
    pub samples_used: u32,
    pub speed_mps: f64,
    pub time_bin_hz: f64,
    pub time_psd: Vec<f32>,
    pub distance_bin_per_m: f64,
    pub distance_psd: Vec<f32>,
    pub peak_frequency_hz: Vec<f64>,
    pub peak_wavelength_mm: Vec<f64>,
    pub peak_psd_db: Vec<f64>,
    pub peak_prominence_db: Vec<f64>,
    pub peak_kind: Vec<u8>,
    pub roughness_band_wavelength_cm: Vec<f64>,
    pub roughness_level_db: Vec<f64>,
    pub roughness_limit_db: Vec<f64>,
    pub level: u8,
}

impl SectionSpectrum {
    pub const KIND_WAVELENGTH_FIXED: u8 = 0;
    pub const KIND_FREQUENCY_FIXED: u8 = 1;
    pub const KIND_INDETERMINATE: u8 = 2;
    pub const KIND_VEHICLE_SIGNATURE: u8 = 3;
}

/// `corrmon_msgs/msg/SpectrumPlot`: a SectionSpectrum's PSDs as x/y arrays in dB, for plotting
/// tools (built by [`crate::report::foxglove::spectrum_plot`]).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct SpectrumPlot {
    pub header: Header,
    pub line_id: String,
    pub section_id: String,
    pub passage: u32,
    pub rail: String,
    pub sensor_id: String,
    pub speed_mps: f64,
    pub level: u8,
    pub frequency_hz: Vec<f64>,
    pub time_psd_db: Vec<f32>,
    pub wavelength_mm: Vec<f64>,
    pub distance_psd_db: Vec<f32>,
    pub peak_frequency_hz: Vec<f64>,
    pub peak_wavelength_mm: Vec<f64>,
    pub peak_psd_db: Vec<f64>,
}

/// `foxglove_msgs/msg/GeoJSON`: GeoJSON text (RFC 7946) for Foxglove's Map panel. The
/// definition is the `foxglove_msgs` package's: one field, `string geojson`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct GeoJson {
    pub geojson: String,
}

/// `diagnostic_msgs/KeyValue`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct KeyValue {
    pub key: String,
    pub value: String,
}

/// `diagnostic_msgs/DiagnosticStatus`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    pub level: u8,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    pub const OK: u8 = 0;
    pub const WARN: u8 = 1;
    pub const ERROR: u8 = 2;
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/DiagnosticArray`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DiagnosticArray {
    pub header: Header,
    pub status: Vec<DiagnosticStatus>,
}

/// A ROS 2 message type this crate knows: its full name and rosbag2-style schema text.
pub trait RosMessage: Serialize + DeserializeOwned {
    /// e.g. `corrmon_msgs/msg/AccelChunk`.
    const TYPE_NAME: &'static str;
    /// The `.msg` definition followed by every dependency, separated rosbag2-style.
    fn schema_text() -> String;
}

const TIME_MSG: &str = "int32 sec\nuint32 nanosec\n";
const HEADER_MSG: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const ACCEL_MSG: &str = include_str!("../msg/msg/AccelChunk.msg");
const POSITION_MSG: &str = include_str!("../msg/msg/TrackPosition.msg");
const ALERT_MSG: &str = include_str!("../msg/msg/CorrugationAlert.msg");
const SPECTRUM_MSG: &str = include_str!("../msg/msg/SectionSpectrum.msg");
const SPECTRUM_PLOT_MSG: &str = include_str!("../msg/msg/SpectrumPlot.msg");
/// `foxglove_msgs/msg/GeoJSON` as the foxglove_msgs package defines it (its only field).
const GEOJSON_MSG: &str = "# GeoJSON data, UTF-8 text\nstring geojson\n";
const KEY_VALUE_MSG: &str = "string key\nstring value\n";
const DIAG_STATUS_MSG: &str = "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\n\
byte level\nstring name\nstring message\nstring hardware_id\nKeyValue[] values\n";
const DIAG_ARRAY_MSG: &str = "std_msgs/Header header\nDiagnosticStatus[] status\n";

/// Joins a definition and its dependencies the way rosbag2 (and `ros2 bag record`) does:
/// an 80-character `=` line, then `MSG: pkg/Name`, then the dependency's text.
fn with_dependencies(main: &str, deps: &[(&str, &str)]) -> String {
    let mut out = String::from(main.trim_end());
    out.push('\n');
    for (name, text) in deps {
        out.push_str(&"=".repeat(80));
        out.push_str("\nMSG: ");
        out.push_str(name);
        out.push('\n');
        out.push_str(text.trim_end());
        out.push('\n');
    }
    out
}

const HEADER_DEPS: [(&str, &str); 2] = [
    ("std_msgs/Header", HEADER_MSG),
    ("builtin_interfaces/Time", TIME_MSG),
];

impl RosMessage for AccelChunk {
    const TYPE_NAME: &'static str = "corrmon_msgs/msg/AccelChunk";
    fn schema_text() -> String {
        with_dependencies(ACCEL_MSG, &HEADER_DEPS)
    }
}

impl RosMessage for TrackPosition {
    const TYPE_NAME: &'static str = "corrmon_msgs/msg/TrackPosition";
    fn schema_text() -> String {
        with_dependencies(POSITION_MSG, &HEADER_DEPS)
    }
}

impl RosMessage for CorrugationAlert {
    const TYPE_NAME: &'static str = "corrmon_msgs/msg/CorrugationAlert";
    fn schema_text() -> String {
        with_dependencies(ALERT_MSG, &HEADER_DEPS)
    }
}

impl RosMessage for SectionSpectrum {
    const TYPE_NAME: &'static str = "corrmon_msgs/msg/SectionSpectrum";
    fn schema_text() -> String {
        with_dependencies(SPECTRUM_MSG, &HEADER_DEPS)
    }
}

impl RosMessage for SpectrumPlot {
    const TYPE_NAME: &'static str = "corrmon_msgs/msg/SpectrumPlot";
    fn schema_text() -> String {
        with_dependencies(SPECTRUM_PLOT_MSG, &HEADER_DEPS)
    }
}

impl RosMessage for GeoJson {
    const TYPE_NAME: &'static str = "foxglove_msgs/msg/GeoJSON";
    fn schema_text() -> String {
        GEOJSON_MSG.to_string()
    }
}

impl RosMessage for DiagnosticArray {
    const TYPE_NAME: &'static str = "diagnostic_msgs/msg/DiagnosticArray";
    fn schema_text() -> String {
        with_dependencies(
            DIAG_ARRAY_MSG,
            &[
                ("std_msgs/Header", HEADER_MSG),
                ("builtin_interfaces/Time", TIME_MSG),
                ("diagnostic_msgs/DiagnosticStatus", DIAG_STATUS_MSG),
                ("diagnostic_msgs/KeyValue", KEY_VALUE_MSG),
            ],
        )
    }
}

/// Serializes a message as ROS 2 does: CDR_LE encapsulation header, then little-endian CDR.
pub fn encode<T: Serialize>(msg: &T) -> Result<Vec<u8>> {
    let body = cdr_encoding::to_vec::<T, LittleEndian>(msg)?;
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&CDR_LE_HEADER);
    out.extend_from_slice(&body);
    Ok(out)
}

/// Deserializes a ROS 2 CDR message (little- or big-endian encapsulation).
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T> {
    if bytes.len() < 4 {
        return Err(MsgError::TooShort { len: bytes.len() });
    }
    let kind = u16::from_be_bytes([bytes[0], bytes[1]]);
    let body = &bytes[4..];
    let (value, _) = match kind {
        0x0001 => cdr_encoding::from_bytes::<T, LittleEndian>(body)?,
        0x0000 => cdr_encoding::from_bytes::<T, byteorder::BigEndian>(body)?,
        _ => return Err(MsgError::Encapsulation { kind }),
    };
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-computed CDR of a TrackPosition: header (sec, nanosec, frame_id ""),
    /// line_id "L1", then two doubles aligned to 8 bytes of the body.
    #[test]
    fn track_position_bytes_by_hand() {
        let msg = TrackPosition {
            header: Header {
                stamp: Time { sec: 1, nanosec: 2 },
                frame_id: String::new(),
            },
            line_id: "L1".into(),
            chainage_m: 1.5,
            speed_mps: 2.0,
        };
        let bytes = encode(&msg).unwrap();
        let mut expected = vec![0, 1, 0, 0];
        expected.extend_from_slice(&1i32.to_le_bytes());
        expected.extend_from_slice(&2u32.to_le_bytes());
        expected.extend_from_slice(&1u32.to_le_bytes()); // "" + NUL
        expected.push(0);
        expected.extend_from_slice(&[0, 0, 0]); // pad to 4
        expected.extend_from_slice(&3u32.to_le_bytes()); // "L1" + NUL
        expected.extend_from_slice(b"L1\0");
        expected.extend_from_slice(&[0; 7]); // body offset 23 -> pad to 24... then 8-align
        expected.truncate(4 + 24);
        expected.extend_from_slice(&1.5f64.to_le_bytes());
        expected.extend_from_slice(&2.0f64.to_le_bytes());
        assert_eq!(bytes, expected);
        let back: TrackPosition = decode(&bytes).unwrap();
        assert_eq!(back, msg);
    }

    #[test]
    fn schema_text_has_dependencies_in_rosbag2_layout() {
        let s = AccelChunk::schema_text();
        assert!(s.starts_with("uint8 LOCATION_AXLE_BOX=0\n"));
        let sep = format!("\n{}\nMSG: std_msgs/Header\n", "=".repeat(80));
        assert!(s.contains(&sep), "{s}");
        assert!(s.contains("MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"));
    }

    #[test]
    fn truncated_message_is_an_error_not_a_panic() {
        let msg = AccelChunk {
            samples: vec![1.0; 16],
            ..Default::default()
        };
        let bytes = encode(&msg).unwrap();
        assert!(decode::<AccelChunk>(&bytes[..bytes.len() - 3]).is_err());
        assert!(decode::<AccelChunk>(&bytes[..2]).is_err());
    }

    /// Chunks decode exactly to the encoded chunks, and a sample count far beyond the bytes
    /// present is an error, not a huge reservation.
    #[test]
    fn sample_sequences_decode_exactly_and_a_huge_count_is_an_error() {
        let chunk = |n: usize, base: f32| AccelChunk {
            sensor_id: "s".into(),
            sample_rate_hz: 20480.0,
            samples: (0..n).map(|i| base + i as f32).collect(),
            ..Default::default()
        };
        for (n, base) in [(2048, 1.0), (100, -5.0), (5000, 0.5), (0, 0.0), (2048, 7.0)] {
            let want = chunk(n, base);
            let got: AccelChunk = decode(&encode(&want).unwrap()).unwrap();
            assert_eq!(got, want);
        }
        let mut bytes = encode(&chunk(4, 0.0)).unwrap();
        // The sequence length is the u32 before the four samples at the end.
        let at = bytes.len() - 4 * 4 - 4;
        bytes[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(decode::<AccelChunk>(&bytes).is_err());
    }
}
