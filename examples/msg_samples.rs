//! Canonical sample messages and their CDR bytes, for the Python cross-checks in `tests/python`.
//!
//! Role: a test fixture source (no pipeline logic). Two modes:
//! - no argument: prints one JSON line per sample message,
//!   `{"name", "type", "schema", "value", "hex"}`, where `value` holds the field values in
//!   wire order, `schema` is `RosMessage::schema_text()` and `hex` is `corrmon::msg::encode`.
//! - `decode`: reads lines `TYPE HEX` on stdin, decodes each with `corrmon::msg::decode` and
//!   prints `{"type", "value", "hex"}` (hex re-encoded from the decoded value) or
//!   `{"type", "error"}`, one line per input line.
//!
//! JSON has no NaN or infinity, so a non-finite float is written as `{"float": "nan"}`,
//! `{"float": "inf"}` or `{"float": "-inf"}`. Values are in the units of the `.msg` files (SI).

use std::io::{self, BufRead, Write};

use corrmon::msg::{
    decode, encode, AccelChunk, CorrugationAlert, DiagnosticArray, DiagnosticStatus, Header,
    KeyValue, RosMessage, SectionSpectrum, SpectrumPlot, Time, TrackPosition,
};
use serde::{de::DeserializeOwned, Serialize};
use serde_json::{json, Value};

/// Turns a serde value into JSON with non-finite floats spelled out.
///
/// Two serialisations of the same value: serde_json's keeps every finite float exactly (an
/// `f32` widened to `f64`) but writes NaN and infinities as `null`; the YAML one
/// (serde-saphyr) spells them `.nan`, `.inf`, `-.inf`. The JSON value is walked along the
/// YAML's and takes its non-finite floats from there.
fn to_json<T: Serialize>(msg: &T) -> anyhow::Result<Value> {
    let exact = serde_json::to_value(msg)?;
    let text = corrmon::yaml::to_string(msg)?;
    let options = serde_saphyr::options! { non_finite_float_policy: serde_saphyr::NonFiniteFloatPolicy::PassThrough };
    let shape: Shape = serde_saphyr::from_str_with_options(&text, options)
        .map_err(|e| anyhow::anyhow!("{}", corrmon::yaml::one_line(&e)))?;
    merge(&shape, &exact)
}

/// The shape of a value: its mappings and sequences, and where the non-finite floats are.
enum Shape {
    NonFinite(f64),
    Leaf,
    Seq(Vec<Shape>),
    Map(Vec<(String, Shape)>),
}

impl<'de> serde::Deserialize<'de> for Shape {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Shape, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Shape;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("any YAML value")
            }
            fn visit_f64<E>(self, v: f64) -> Result<Shape, E> {
                Ok(if v.is_finite() {
                    Shape::Leaf
                } else {
                    Shape::NonFinite(v)
                })
            }
            fn visit_bool<E>(self, _: bool) -> Result<Shape, E> {
                Ok(Shape::Leaf)
            }
            fn visit_i64<E>(self, _: i64) -> Result<Shape, E> {
                Ok(Shape::Leaf)
            }
            fn visit_u64<E>(self, _: u64) -> Result<Shape, E> {
                Ok(Shape::Leaf)
            }
            fn visit_str<E>(self, _: &str) -> Result<Shape, E> {
                Ok(Shape::Leaf)
            }
            fn visit_unit<E>(self) -> Result<Shape, E> {
                Ok(Shape::Leaf)
            }
            fn visit_none<E>(self) -> Result<Shape, E> {
                Ok(Shape::Leaf)
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut a: A) -> Result<Shape, A::Error> {
                let mut out = Vec::new();
                while let Some(x) = a.next_element()? {
                    out.push(x);
                }
                Ok(Shape::Seq(out))
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(self, mut a: A) -> Result<Shape, A::Error> {
                let mut out = Vec::new();
                while let Some(kv) = a.next_entry::<String, Shape>()? {
                    out.push(kv);
                }
                Ok(Shape::Map(out))
            }
        }
        d.deserialize_any(V)
    }
}

fn merge(shape: &Shape, exact: &Value) -> anyhow::Result<Value> {
    Ok(match (shape, exact) {
        (Shape::NonFinite(f), Value::Null) => {
            let name = if f.is_nan() {
                "nan"
            } else if *f > 0.0 {
                "inf"
            } else {
                "-inf"
            };
            json!({ "float": name })
        }
        (Shape::Seq(items), Value::Array(values)) if items.len() == values.len() => Value::Array(
            items
                .iter()
                .zip(values)
                .map(|(s, v)| merge(s, v))
                .collect::<anyhow::Result<_>>()?,
        ),
        (Shape::Map(entries), Value::Object(values)) if entries.len() == values.len() => {
            let mut out = serde_json::Map::new();
            for (k, s) in entries {
                let v = values
                    .get(k)
                    .ok_or_else(|| anyhow::anyhow!("field {k} missing from the JSON value"))?;
                out.insert(k.clone(), merge(s, v)?);
            }
            Value::Object(out)
        }
        (Shape::Leaf, v) if !v.is_array() && !v.is_object() => v.clone(),
        // An empty sequence or mapping may serialise as a flow `[]` / `{}` either way.
        (Shape::Seq(items), v)
            if items.is_empty() && v.as_array().is_some_and(|a| a.is_empty()) =>
        {
            v.clone()
        }
        _ => anyhow::bail!("the YAML and JSON serialisations disagree on {exact}"),
    })
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn unhex(s: &str) -> anyhow::Result<Vec<u8>> {
    anyhow::ensure!(s.len().is_multiple_of(2), "odd hex length {}", s.len());
    (0..s.len())
        .step_by(2)
        .map(|i| {
            let pair = s
                .get(i..i + 2)
                .ok_or_else(|| anyhow::anyhow!("bad hex at {i}"))?;
            Ok(u8::from_str_radix(pair, 16)?)
        })
        .collect()
}

fn sample_line<T: RosMessage>(name: &str, msg: &T) -> anyhow::Result<String> {
    let line = json!({
        "name": name,
        "type": T::TYPE_NAME,
        "schema": T::schema_text(),
        "value": to_json(msg)?,
        "hex": hex(&encode(msg)?),
    });
    Ok(serde_json::to_string(&line)?)
}

fn header(sec: i32, nanosec: u32, frame_id: &str) -> Header {
    Header {
        stamp: Time { sec, nanosec },
        frame_id: frame_id.to_string(),
    }
}

/// Deterministic, non-trivial float32 samples: a decaying two-tone signal.
fn tone(n: usize) -> Vec<f32> {
    (0..n)
        .map(|i| {
            let t = i as f64 / 5120.0;
            ((2.0 * std::f64::consts::PI * 63.0 * t).sin() * 3.5
                + (2.0 * std::f64::consts::PI * 611.0 * t).cos() * 0.25
                - 1e-3 * i as f64) as f32
        })
        .collect()
}

fn samples() -> anyhow::Result<Vec<String>> {
    let out = vec![
        sample_line("accel_default", &AccelChunk::default())?,
        sample_line(
            "accel_odd",
            &AccelChunk {
                header: header(1_700_000_000, 123_456_789, "axlebox_L1"),
                sensor_id: "ab-L-1".into(),
                location: AccelChunk::LOCATION_AXLE_BOX,
                side: AccelChunk::SIDE_RIGHT,
                axis: AccelChunk::AXIS_LONGITUDINAL,
                wheelset: 65_535,
                chainage_m: f64::NAN,
                sample_rate_hz: 5120.0,
                samples: vec![
                    0.0,
                    -0.0,
                    1.5,
                    -3.25e-7,
                    f32::MAX,
                    f32::MIN_POSITIVE,
                    f32::NAN,
                    f32::INFINITY,
                    f32::NEG_INFINITY,
                ],
            },
        )?,
        sample_line(
            "accel_large_unicode",
            &AccelChunk {
                header: header(-5, 999_999_999, "rail/Schiene-ü-北京-🚆"),
                sensor_id: "rail-R-0117é".into(),
                location: AccelChunk::LOCATION_RAIL,
                side: AccelChunk::SIDE_LEFT,
                axis: AccelChunk::AXIS_VERTICAL,
                wheelset: 0,
                chainage_m: 1234.567,
                sample_rate_hz: 25_600.0,
                samples: tone(20_001),
            },
        )?,
        sample_line("position_default", &TrackPosition::default())?,
        sample_line(
            "position_inf",
            &TrackPosition {
                header: header(i32::MAX, u32::MAX, "x"),
                line_id: "L1".into(),
                chainage_m: -0.0,
                speed_mps: f64::INFINITY,
            },
        )?,
        sample_line(
            "position_unicode",
            &TrackPosition {
                header: header(1_700_000_001, 5, "odometry"),
                line_id: "Linie 4 — Nord \"quoted\"\n\ttab".into(),
                chainage_m: 1_200.000_000_1,
                speed_mps: f64::NEG_INFINITY,
            },
        )?,
        sample_line("alert_default", &CorrugationAlert::default())?,
        sample_line(
            "alert_full",
            &CorrugationAlert {
                header: header(1_700_000_100, 42, "map"),
                alert_id: "demo-line/S03/inner/0".into(),
                line_id: "demo-line".into(),
                section_id: "S03".into(),
                chainage_start_m: 1200.0,
                chainage_end_m: 1589.0,
                rail: "inner".into(),
                level: CorrugationAlert::LEVEL_CRITICAL,
                risk_score: 0.875,
                speed_mps: 16.666_666_666_666_668,
                dominant_frequency_hz: 468.75,
                wavelength_mm: 35.555_555_555_555_56,
                peak_psd_db: -12.345,
                peak_prominence_db: 18.0,
                matched_mode_frequency_hz: f64::NAN,
                matched_mode_damping_ratio: f64::NAN,
                summary: "Rail inner of S03 shows 35.6 mm corrugation (λ, ±0.1 mm) — critical ✓"
                    .into(),
            },
        )?,
        sample_line("spectrum_default", &SectionSpectrum::default())?,
        sample_line(
            "spectrum_odd_arrays",
            &SectionSpectrum {
                header: header(1_700_000_200, 1, "a"),
                line_id: "L".into(),
                section_id: "S1".into(),
                passage: u32::MAX,
                rail: "left".into(),
                sensor_id: "ab".into(),
                complete: true,
                samples_used: 3,
                speed_mps: 12.5,
                time_bin_hz: 1.25,
                time_psd: vec![1e-9, 2.5, 3.0],
                distance_bin_per_m: 0.1,
                distance_psd: vec![],
                peak_frequency_hz: vec![468.75],
                peak_wavelength_mm: vec![26.666, f64::NAN, f64::INFINITY],
                peak_psd_db: vec![],
                peak_prominence_db: vec![-1.0, 0.0],
                peak_kind: vec![
                    SectionSpectrum::KIND_WAVELENGTH_FIXED,
                    SectionSpectrum::KIND_FREQUENCY_FIXED,
                    SectionSpectrum::KIND_VEHICLE_SIGNATURE,
                ],
                roughness_band_wavelength_cm: vec![0.4, 0.5, 0.63, 0.8, 1.0],
                roughness_level_db: vec![-10.0, -5.5, 0.0, 3.25, 10.0],
                roughness_limit_db: vec![f64::NEG_INFINITY],
                level: 3,
            },
        )?,
        sample_line(
            "spectrum_large",
            &SectionSpectrum {
                header: header(1_700_000_300, 500_000_000, "spectra"),
                line_id: "demo-line".into(),
                section_id: "S03".into(),
                passage: 7,
                rail: "outer".into(),
                sensor_id: "axlebox_R1".into(),
                complete: false,
                samples_used: 131_072,
                speed_mps: 16.7,
                time_bin_hz: 0.625,
                time_psd: tone(4_097).iter().map(|x| x * x).collect(),
                distance_bin_per_m: 0.037_5,
                distance_psd: tone(2_049).iter().map(|x| x.abs() + 1e-12).collect(),
                peak_frequency_hz: (0..5).map(|k| 100.0 + 37.5 * k as f64).collect(),
                peak_wavelength_mm: (0..5).map(|k| 167.0 / (1.0 + k as f64)).collect(),
                peak_psd_db: vec![-3.0, -6.0, -9.0, -12.0, -15.0],
                peak_prominence_db: vec![20.0, 15.0, 10.0, 6.0, 3.0],
                peak_kind: vec![0, 1, 2, 3, 2],
                roughness_band_wavelength_cm: vec![1.0; 17],
                roughness_level_db: (0..17).map(|k| -20.0 + k as f64).collect(),
                roughness_limit_db: (0..17).map(|k| -10.0 - 0.5 * k as f64).collect(),
                level: 0,
            },
        )?,
        sample_line("spectrum_plot_default", &SpectrumPlot::default())?,
        sample_line(
            "spectrum_plot_large",
            &SpectrumPlot {
                header: header(1_700_000_350, 250_000_000, ""),
                line_id: "demo-line".into(),
                section_id: "S02".into(),
                passage: 1,
                rail: "inner".into(),
                sensor_id: "ab_w1_right".into(),
                speed_mps: 18.86,
                level: 3,
                frequency_hz: (1..2_049).map(|k| 5.0 * k as f64).collect(),
                time_psd_db: tone(2_048).iter().map(|x| 20.0 * x - 60.0).collect(),
                wavelength_mm: (1..4_097).map(|k| 8192.0 / k as f64).collect(),
                distance_psd_db: vec![-37.5, f32::NAN, f32::NEG_INFINITY],
                peak_frequency_hz: vec![419.1],
                peak_wavelength_mm: vec![45.0, 440.1],
                peak_psd_db: vec![],
            },
        )?,
        sample_line("diagnostics_default", &DiagnosticArray::default())?,
        sample_line(
            "diagnostics_full",
            &DiagnosticArray {
                header: header(1_700_000_400, 7, ""),
                status: vec![
                    DiagnosticStatus {
                        level: DiagnosticStatus::OK,
                        name: "corrmon: ingest".into(),
                        message: "".into(),
                        hardware_id: "".into(),
                        values: vec![],
                    },
                    DiagnosticStatus {
                        level: DiagnosticStatus::WARN,
                        name: "corrmon: sensor ab-L-1".into(),
                        message: "gap of 3 chunks — résumé".into(),
                        hardware_id: "ab-L-1".into(),
                        values: vec![
                            KeyValue {
                                key: "dropped_chunks".into(),
                                value: "3".into(),
                            },
                            KeyValue {
                                key: "".into(),
                                value: "".into(),
                            },
                            KeyValue {
                                key: "rate_hz".into(),
                                value: "5120.0".into(),
                            },
                        ],
                    },
                    DiagnosticStatus {
                        level: DiagnosticStatus::STALE,
                        name: "x".into(),
                        message: "odd".into(),
                        hardware_id: "hw".into(),
                        values: vec![KeyValue {
                            key: "k".into(),
                            value: "v".into(),
                        }],
                    },
                ],
            },
        )?,
    ];
    Ok(out)
}

/// Decodes one `TYPE HEX` line as the named type; reports values and re-encoded bytes.
fn decode_as<T: RosMessage + DeserializeOwned>(bytes: &[u8]) -> Value {
    match decode::<T>(bytes) {
        Ok(msg) => match (to_json(&msg), encode(&msg)) {
            (Ok(value), Ok(again)) => {
                json!({"type": T::TYPE_NAME, "value": value, "hex": hex(&again)})
            }
            (Err(e), _) => json!({"type": T::TYPE_NAME, "error": e.to_string()}),
            (_, Err(e)) => json!({"type": T::TYPE_NAME, "error": e.to_string()}),
        },
        Err(e) => json!({"type": T::TYPE_NAME, "error": e.to_string()}),
    }
}

fn decode_line(line: &str) -> Value {
    let mut parts = line.split_whitespace();
    let (Some(type_name), Some(hex_text), None) = (parts.next(), parts.next(), parts.next()) else {
        return json!({"error": format!("expected `TYPE HEX`, got {line:?}")});
    };
    let bytes = match unhex(hex_text) {
        Ok(b) => b,
        Err(e) => return json!({"type": type_name, "error": e.to_string()}),
    };
    match type_name {
        AccelChunk::TYPE_NAME => decode_as::<AccelChunk>(&bytes),
        TrackPosition::TYPE_NAME => decode_as::<TrackPosition>(&bytes),
        CorrugationAlert::TYPE_NAME => decode_as::<CorrugationAlert>(&bytes),
        SectionSpectrum::TYPE_NAME => decode_as::<SectionSpectrum>(&bytes),
        SpectrumPlot::TYPE_NAME => decode_as::<SpectrumPlot>(&bytes),
        DiagnosticArray::TYPE_NAME => decode_as::<DiagnosticArray>(&bytes),
        other => json!({"type": other, "error": "unknown message type"}),
    }
}

fn main() -> anyhow::Result<()> {
    let stdout = io::stdout();
    let mut out = stdout.lock();
    match std::env::args().nth(1).as_deref() {
        None => {
            for line in samples()? {
                writeln!(out, "{line}")?;
            }
        }
        Some("decode") => {
            for line in io::stdin().lock().lines() {
                let line = line?;
                if line.trim().is_empty() {
                    continue;
                }
                writeln!(out, "{}", serde_json::to_string(&decode_line(&line))?)?;
            }
        }
        Some(other) => anyhow::bail!("unknown mode {other:?}; expected no argument or `decode`"),
    }
    Ok(())
}
