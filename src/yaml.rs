//! YAML in and out, through `serde-saphyr` with one set of options for every document corrmon
//! reads (line descriptions, libraries, scenarios, webhook files, ROS 2 parameter files,
//! rosbag2 `metadata.yaml`).
//!
//! Role: the one adapter between YAML text and serde (no corrmon logic). What it guarantees:
//! - a hostile document is refused before it costs much: the parser's budget (serde-saphyr's
//!   defaults: nesting depth 64, 250 000 nodes, 1 000 000 events, 64 MiB of scalar text,
//!   1 024 documents, 50 000 anchors and aliases with an alias/anchor ratio check, alias
//!   replay capped at 1 000 000 events — a "billion laughs" stops there) and a cap of
//!   [`MAX_DOCUMENT_BYTES`] on the text itself;
//! - a key repeated in any mapping is an error with its line (typed maps such as
//!   `support_parameters` would otherwise keep the last value silently);
//! - errors come as one line, [`describe`]: the message and, apart, its line and column.
//!
//! The generic tree, where a document is read before its shape is known, is
//! `serde_json::Value`: serde-saphyr has no value type of its own. It refuses a non-finite
//! float it cannot type (`.nan` into a `Value`); typed `f64` fields take `.nan` and `.inf`,
//! and the validation of each file rejects them where a finite number is meant.

use serde::{de::DeserializeOwned, Serialize};

/// The generic YAML tree (see the module documentation).
pub type Value = serde_json::Value;

/// A YAML parse or type error.
pub type Error = serde_saphyr::Error;

/// Largest YAML text accepted (16 MiB; corrmon's files are kilobytes, a line with a
/// geometry of 100 000 points about 5 MB).
pub const MAX_DOCUMENT_BYTES: usize = 16 << 20;

fn options() -> serde_saphyr::Options {
    serde_saphyr::options! {
        duplicate_keys: serde_saphyr::options::DuplicateKeyPolicy::Error,
        with_snippet: false,
    }
}

/// Deserialises one YAML document with corrmon's options.
pub fn from_str<T: DeserializeOwned>(text: &str) -> Result<T, Error> {
    if text.len() > MAX_DOCUMENT_BYTES {
        return Err(<Error as serde::de::Error>::custom(format!(
            "document of {} bytes, larger than the {} MiB accepted",
            text.len(),
            MAX_DOCUMENT_BYTES >> 20
        )));
    }
    serde_saphyr::from_str_with_options(text, options())
}

/// Serialises a value as a YAML document.
pub fn to_string<T: Serialize>(value: &T) -> Result<String, serde_saphyr::SerializeError> {
    serde_saphyr::to_string(value)
}

/// An error as `(line and column, message)`: the location, when the parser knows it, as
/// "line L column C", and the message on one line without it.
pub fn describe(e: &Error) -> (Option<String>, String) {
    let place = e
        .location()
        .map(|l| format!("line {} column {}", l.line(), l.column()));
    // The user-facing wording ("duplicate mapping key `x` is not allowed here"), without the
    // location the default rendering appends.
    let formatter = serde_saphyr::UserMessageFormatter;
    let mut msg =
        serde_saphyr::MessageFormatter::format_message(&formatter, e.original_error()).into_owned();
    if let Some(i) = msg.rfind(" at line ") {
        if msg[i..].contains(", column ") {
            msg.truncate(i);
        }
    }
    let msg = msg.split_whitespace().collect::<Vec<_>>().join(" ");
    (place, msg)
}

/// [`describe`] as one string: "line L column C: message" (or the message alone).
pub fn one_line(e: &Error) -> String {
    match describe(e) {
        (Some(place), msg) => format!("{place}: {msg}"),
        (None, msg) => msg,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    #[derive(serde::Deserialize, Debug)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Doc {
        a: f64,
        #[serde(default)]
        m: BTreeMap<String, f64>,
    }

    #[test]
    fn errors_are_one_line_with_their_place() {
        let e = from_str::<Doc>("a: 1\nb: 2\n").unwrap_err();
        let (place, msg) = describe(&e);
        assert_eq!(place.as_deref(), Some("line 2 column 1"));
        assert!(msg.contains("unknown field `b`"), "{msg}");
        assert!(!msg.contains('\n') && !msg.contains(" at line "), "{msg}");
        let e = from_str::<Doc>("a: [1\n").unwrap_err();
        assert!(one_line(&e).starts_with("line "), "{}", one_line(&e));
        assert!(!one_line(&e).contains('\n'));
    }

    #[test]
    fn duplicate_keys_are_refused_in_typed_maps_too() {
        let e = from_str::<Doc>("a: 1\nm: {x: 1, x: 2}\n").unwrap_err();
        let (place, msg) = describe(&e);
        assert_eq!(place.as_deref(), Some("line 2 column 11"), "{msg}");
        assert!(msg.contains("duplicate") && msg.contains('x'), "{msg}");
        assert!(from_str::<Doc>("a: 1\na: 1\n").is_err());
    }

    /// A billion-laughs document (nine levels of ten aliases each: 10^9 nodes when expanded)
    /// is refused by the budget, quickly and without the memory it would take.
    #[test]
    fn alias_bombs_and_deep_nesting_are_refused() {
        let mut text = String::from("l0: &l0 [x, x, x, x, x, x, x, x, x, x]\n");
        for i in 1..10 {
            let p = i - 1;
            text += &format!("l{i}: &l{i} [*l{p}, *l{p}, *l{p}, *l{p}, *l{p}, *l{p}, *l{p}, *l{p}, *l{p}, *l{p}]\n");
        }
        let t0 = std::time::Instant::now();
        let e = from_str::<Value>(&text).unwrap_err();
        assert!(t0.elapsed().as_secs() < 10, "took {:?}", t0.elapsed());
        assert!(!one_line(&e).is_empty());
        let deep = format!("a: {}1{}\n", "[".repeat(10_000), "]".repeat(10_000));
        assert!(from_str::<Value>(&deep).is_err());
        let big = "a: 1\n".to_string() + &"#".repeat(MAX_DOCUMENT_BYTES);
        let e = from_str::<Value>(&big).unwrap_err();
        assert!(one_line(&e).contains("larger than"), "{}", one_line(&e));
    }

    #[test]
    fn non_finite_floats_reach_typed_fields_only() {
        let d: Doc = from_str("a: .nan\n").unwrap();
        assert!(d.a.is_nan());
        let d: Doc = from_str("a: -.inf\n").unwrap();
        assert_eq!(d.a, f64::NEG_INFINITY);
        assert!(from_str::<Value>("a: .nan\n").is_err());
    }

    #[test]
    fn round_trip_of_a_value() {
        let v: Value = from_str("a: 1\nb: [x, 2.5]\nc: {d: null}\n").unwrap();
        let back: Value = from_str(&to_string(&v).unwrap()).unwrap();
        assert_eq!(v, back);
    }
}
