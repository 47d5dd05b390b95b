//! The node's parameters: a ROS 2 parameters file (`corrmon: ros__parameters:`), validated
//! into [`NodeParams`], and flattened into the `name = value` list the ROS 2 parameter
//! services serve (`topics.accel`, `record.max_size_mb`, …).
//!
//! Role: pure (text in, typed parameters or a one-line error out). The file may hold several
//! nodes' sections; the node reads the one under its own name (`corrmon`, or
//! `/namespace/corrmon`) or under the wildcard `/**`, as `ros2 run --params-file` does. Unknown
//! keys are errors: a misspelt parameter must not silently keep its default.

use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Errors of a parameters file: one line naming the file, the place and the expectation.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {message}")]
pub struct ParamsError {
    pub file: String,
    pub message: String,
}

/// Quality of service of the input subscriptions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InputQos {
    /// ROS 2's sensor-data profile: best effort, volatile, keep last `depth`.
    SensorData,
    /// Reliable, volatile, keep last `depth` (no loss while the history has room).
    Reliable,
}

/// FE mode matching.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModesParam {
    Auto,
    Off,
}

/// Topic names (contract §2).
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct TopicParams {
    pub accel: String,
    pub position: String,
    pub alerts: String,
    pub diagnostics: String,
    pub spectra: String,
    /// The spectra as x/y arrays for plotting tools (`corrmon_msgs/msg/SpectrumPlot`).
    pub spectrum_plot: String,
    /// The standing alerts as GeoJSON (`foxglove_msgs/msg/GeoJSON`), when the line has
    /// coordinates.
    pub alerts_geojson: String,
}

impl Default for TopicParams {
    fn default() -> Self {
        TopicParams {
            accel: "/corrmon/accel".into(),
            position: "/corrmon/position".into(),
            alerts: "/corrmon/alerts".into(),
            diagnostics: "/diagnostics".into(),
            spectra: "/corrmon/section_spectra".into(),
            spectrum_plot: "/corrmon/spectrum_plot".into(),
            alerts_geojson: "/corrmon/alerts_geojson".into(),
        }
    }
}

/// QoS of the inputs.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QosParams {
    pub inputs: InputQos,
    /// History depth of the input subscriptions (samples kept per reader while the node
    /// takes them; RustDDS keeps at least 64).
    pub depth: usize,
    /// History depth of the alerts publisher (transient-local: late joiners get these).
    pub alerts_depth: usize,
}

impl Default for QosParams {
    fn default() -> Self {
        QosParams {
            inputs: InputQos::SensorData,
            depth: 1000,
            alerts_depth: 100,
        }
    }
}

/// Recording of inputs and outputs (contract §3).
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecordParams {
    /// Directory of the recording; empty: no recording.
    pub dir: String,
    /// A new file when the current one reaches this size, MB (0: no limit).
    pub max_size_mb: f64,
    /// A new file after this many seconds of receive time (0: no limit).
    pub max_duration_s: f64,
    /// Chunks are closed and flushed to disk at least this often (bounds the loss on a crash).
    pub flush_interval_s: f64,
}

impl Default for RecordParams {
    fn default() -> Self {
        RecordParams {
            dir: String::new(),
            max_size_mb: 1024.0,
            max_duration_s: 600.0,
            flush_interval_s: 1.0,
        }
    }
}

/// The maintenance feed (`src/feed/`): the store written before anything is published,
/// and, optionally, webhook delivery and the HTTP API in the node's process.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct FeedParams {
    /// The store: `sqlite:PATH`, a path, or `postgres://...`; "" = no feed.
    pub db: String,
    /// Webhook endpoints file (YAML, see config/feed.yaml); "" = no delivery.
    pub webhooks: String,
    /// Serve the API at this address (e.g. 127.0.0.1:8686); "" = no API.
    pub listen: String,
    /// Bearer tokens of the API, one per line (also $CORRMON_FEED_TOKEN).
    pub token_file: String,
    /// How often delivery looks for new events, s.
    pub poll_s: f64,
}

impl Default for FeedParams {
    fn default() -> Self {
        FeedParams {
            db: String::new(),
            webhooks: String::new(),
            listen: String::new(),
            token_file: String::new(),
            poll_s: 0.5,
        }
    }
}

/// The node's parameters, validated.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NodeParams {
    /// Node namespace ("/" or "/name").
    pub namespace: String,
    /// IPv4 address of the network interface DDS uses ("": every interface).
    pub dds_interface: String,
    /// Line description (contract §4); relative paths are relative to the working directory.
    pub line: String,
    /// Where `sections.jsonl`, `alerts.jsonl` and `modes.json` are written.
    pub output_dir: String,
    pub topics: TopicParams,
    pub qos: QosParams,
    /// Receive-time silence after which an open passage is judged, s.
    pub silence_timeout_s: f64,
    /// A node started within this long after the last input of the previous process (same
    /// output directory and line) resumes its run: the same `alert_id`s, files appended. s.
    pub run_resume_s: f64,
    pub record: RecordParams,
    pub modes: ModesParam,
    /// Mode-table cache directory; empty: the default ($CORRMON_CACHE, else ~/.cache).
    pub mode_cache: String,
    /// Period of `/diagnostics`, s.
    pub diagnostics_period_s: f64,
    /// A `log` filter (env_logger syntax), e.g. `info` or `corrmon=debug,rustdds=warn`.
    pub log_level: String,
    pub feed: FeedParams,
}

impl Default for NodeParams {
    fn default() -> Self {
        NodeParams {
            namespace: "/".into(),
            dds_interface: String::new(),
            line: String::new(),
            output_dir: "out/live".into(),
            topics: TopicParams::default(),
            qos: QosParams::default(),
            silence_timeout_s: 2.0,
            run_resume_s: 600.0,
            record: RecordParams::default(),
            modes: ModesParam::Auto,
            mode_cache: String::new(),
            diagnostics_period_s: 1.0,
            log_level: "info".into(),
            feed: FeedParams::default(),
        }
    }
}

/// The node's name.
pub const NODE_NAME: &str = "corrmon";

impl NodeParams {
    /// Reads the parameters of node `corrmon` from a ROS 2 parameters file.
    pub fn load(path: &Path) -> Result<NodeParams, ParamsError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ParamsError {
            file: file.clone(),
            message: format!("cannot read the parameters file: {e}"),
        })?;
        NodeParams::parse(&text, &file)
    }

    /// Parses the text of a parameters file (`file` names it in errors).
    pub fn parse(text: &str, file: &str) -> Result<NodeParams, ParamsError> {
        let err = |message: String| ParamsError {
            file: file.to_string(),
            message,
        };
        let doc: crate::yaml::Value = crate::yaml::from_str(text)
            .map_err(|e| err(format!("not YAML: {}", crate::yaml::one_line(&e))))?;
        let nodes = doc.as_object().ok_or_else(|| {
            err(
                "expected a mapping of node names to `ros__parameters` (ROS 2 parameters file)"
                    .into(),
            )
        })?;
        let own = nodes.iter().find(|(k, _)| {
            k.as_str() == "/**" || k.trim_start_matches('/').rsplit('/').next() == Some(NODE_NAME)
        });
        let Some((key, section)) = own else {
            return Err(err(format!(
                "no section for node `{NODE_NAME}` (expected `{NODE_NAME}:` or `/**:` with `ros__parameters:`)"
            )));
        };
        let key = key.to_string();
        let params = section
            .as_object()
            .and_then(|m| m.get("ros__parameters"))
            .ok_or_else(|| err(format!("`{key}`: expected a `ros__parameters:` mapping")))?;
        let p: NodeParams = serde_json::from_value(params.clone())
            .map_err(|e| err(format!("`{key}.ros__parameters`: {e}")))?;
        p.validate()
            .map_err(|m| err(format!("`{key}.ros__parameters`: {m}")))?;
        Ok(p)
    }

    fn validate(&self) -> Result<(), String> {
        let topics = [
            ("topics.accel", &self.topics.accel),
            ("topics.position", &self.topics.position),
            ("topics.alerts", &self.topics.alerts),
            ("topics.diagnostics", &self.topics.diagnostics),
            ("topics.spectra", &self.topics.spectra),
            ("topics.spectrum_plot", &self.topics.spectrum_plot),
            ("topics.alerts_geojson", &self.topics.alerts_geojson),
        ];
        for (name, t) in topics {
            if !t.starts_with('/') || t.len() < 2 || t.ends_with('/') || t.contains("//") {
                return Err(format!(
                    "{name} = {t:?}: expected an absolute topic name like /corrmon/accel"
                ));
            }
            if !t[1..].split('/').all(|p| {
                p.chars()
                    .next()
                    .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
                    && p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            }) {
                return Err(format!(
                    "{name} = {t:?}: expected letters, digits and _ between the slashes"
                ));
            }
        }
        if self.namespace != "/"
            && !(self.namespace.starts_with('/')
                && !self.namespace.ends_with('/')
                && self.namespace[1..].split('/').all(|p| {
                    !p.is_empty() && p.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
                }))
        {
            return Err(format!(
                "namespace = {:?}: expected \"/\" or an absolute name like /train1",
                self.namespace
            ));
        }
        if !self.dds_interface.is_empty()
            && self.dds_interface.parse::<std::net::Ipv4Addr>().is_err()
        {
            return Err(format!(
                "dds_interface = {:?}: expected an IPv4 address of this machine, or \"\" for every interface",
                self.dds_interface
            ));
        }
        let positive = [
            ("silence_timeout_s", self.silence_timeout_s),
            ("diagnostics_period_s", self.diagnostics_period_s),
            ("record.flush_interval_s", self.record.flush_interval_s),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!(
                    "{name} = {v}: expected a positive number of seconds"
                ));
            }
        }
        for (name, v) in [
            ("record.max_size_mb", self.record.max_size_mb),
            ("record.max_duration_s", self.record.max_duration_s),
            ("run_resume_s", self.run_resume_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!(
                    "{name} = {v}: expected a number >= 0 (0: no limit)"
                ));
            }
        }
        if !(self.feed.poll_s.is_finite() && self.feed.poll_s > 0.0 && self.feed.poll_s <= 60.0) {
            return Err(format!(
                "feed.poll_s = {}: expected 0 < s <= 60",
                self.feed.poll_s
            ));
        }
        if !self.feed.listen.is_empty() && self.feed.listen.parse::<std::net::SocketAddr>().is_err()
        {
            return Err(format!(
                "feed.listen = {:?}: expected IP:PORT like 127.0.0.1:8686, or \"\" for no API",
                self.feed.listen
            ));
        }
        if self.feed.db.is_empty()
            && !(self.feed.webhooks.is_empty() && self.feed.listen.is_empty())
        {
            return Err("feed.webhooks / feed.listen: need feed.db (the store they read)".into());
        }
        if self.qos.depth == 0 || self.qos.alerts_depth == 0 {
            return Err("qos.depth and qos.alerts_depth: expected at least 1".into());
        }
        Ok(())
    }

    /// The parameters as ROS 2 parameters: dotted names and YAML scalars, sorted by name
    /// (what `ros2 param list` / `get` show).
    pub fn flattened(&self) -> Vec<(String, ParamValue)> {
        #[derive(serde::Serialize)]
        struct Mirror<'a> {
            namespace: &'a str,
            dds_interface: &'a str,
            line: &'a str,
            output_dir: &'a str,
            topics: &'a TopicParams,
            qos: QosMirror,
            silence_timeout_s: f64,
            run_resume_s: f64,
            record: &'a RecordParams,
            modes: &'a str,
            mode_cache: &'a str,
            diagnostics_period_s: f64,
            log_level: &'a str,
            feed: &'a FeedParams,
        }
        #[derive(serde::Serialize)]
        struct QosMirror {
            inputs: &'static str,
            depth: u64,
            alerts_depth: u64,
        }
        let m = Mirror {
            namespace: &self.namespace,
            dds_interface: &self.dds_interface,
            line: &self.line,
            output_dir: &self.output_dir,
            topics: &self.topics,
            qos: QosMirror {
                inputs: match self.qos.inputs {
                    InputQos::SensorData => "sensor_data",
                    InputQos::Reliable => "reliable",
                },
                depth: self.qos.depth as u64,
                alerts_depth: self.qos.alerts_depth as u64,
            },
            silence_timeout_s: self.silence_timeout_s,
            run_resume_s: self.run_resume_s,
            record: &self.record,
            modes: match self.modes {
                ModesParam::Auto => "auto",
                ModesParam::Off => "off",
            },
            mode_cache: &self.mode_cache,
            diagnostics_period_s: self.diagnostics_period_s,
            log_level: &self.log_level,
            feed: &self.feed,
        };
        let v = serde_json::to_value(&m).unwrap_or(crate::yaml::Value::Null);
        let mut out = Vec::new();
        flatten("", &v, &mut out);
        out.sort_by(|a, b| a.0.cmp(&b.0));
        out
    }

    /// The line file as a path.
    pub fn line_path(&self) -> PathBuf {
        PathBuf::from(&self.line)
    }

    /// The interface address DDS is bound to, if one is set (validated by `parse`).
    pub fn interface(&self) -> Option<std::net::Ipv4Addr> {
        self.dds_interface.parse().ok()
    }
}

/// A ROS 2 parameter value (the kinds the node's parameters take).
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    Bool(bool),
    Integer(i64),
    Double(f64),
    String(String),
}

fn flatten(prefix: &str, v: &crate::yaml::Value, out: &mut Vec<(String, ParamValue)>) {
    use crate::yaml::Value;
    let value = match v {
        Value::Object(m) => {
            for (k, v) in m {
                let name = if prefix.is_empty() {
                    k.to_string()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&name, v, out);
            }
            return;
        }
        Value::Bool(b) => ParamValue::Bool(*b),
        Value::Number(n) if n.is_i64() || n.is_u64() => {
            ParamValue::Integer(n.as_i64().unwrap_or(i64::MAX))
        }
        Value::Number(n) => ParamValue::Double(n.as_f64().unwrap_or(f64::NAN)),
        Value::String(s) => ParamValue::String(s.clone()),
        _ => return,
    };
    out.push((prefix.to_string(), value));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_defaults_parse_and_equal_the_built_in_defaults_but_the_line() {
        let text =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/params.yaml"))
                .unwrap();
        let p = NodeParams::parse(&text, "config/params.yaml").unwrap();
        let d = NodeParams {
            line: p.line.clone(),
            ..NodeParams::default()
        };
        assert_eq!(p, d);
        assert_eq!(p.line, "bags/demo_line.yaml");
    }

    #[test]
    fn section_by_name_namespace_or_wildcard() {
        for key in ["corrmon", "/corrmon", "/train1/corrmon", "/**"] {
            let text = format!(
                "{key}:\n  ros__parameters:\n    line: l.yaml\n    qos:\n      inputs: reliable\n"
            );
            let p = NodeParams::parse(&text, "p.yaml").unwrap();
            assert_eq!(p.line, "l.yaml");
            assert_eq!(p.qos.inputs, InputQos::Reliable);
            assert_eq!(p.qos.depth, 1000, "the others keep their defaults");
        }
    }

    #[test]
    fn errors_name_the_file_the_place_and_the_expectation() {
        let cases = [
            (
                "other_node:\n  ros__parameters: {}\n",
                "no section for node `corrmon`",
            ),
            (
                "corrmon:\n  line: x\n",
                "`corrmon`: expected a `ros__parameters:` mapping",
            ),
            (
                "corrmon:\n  ros__parameters:\n    topcs: {}\n",
                "unknown field `topcs`",
            ),
            (
                "corrmon:\n  ros__parameters:\n    topics:\n      accel: corrmon/accel\n",
                "topics.accel = \"corrmon/accel\": expected an absolute topic name",
            ),
            (
                "corrmon:\n  ros__parameters:\n    dds_interface: eth0\n",
                "dds_interface = \"eth0\": expected an IPv4 address",
            ),
            (
                "corrmon:\n  ros__parameters:\n    silence_timeout_s: 0\n",
                "silence_timeout_s = 0: expected a positive number of seconds",
            ),
            (
                "corrmon:\n  ros__parameters:\n    qos:\n      inputs: fast\n",
                "unknown variant `fast`",
            ),
            ("- a\n- b\n", "expected a mapping of node names"),
        ];
        for (text, want) in cases {
            let e = NodeParams::parse(text, "p.yaml").unwrap_err().to_string();
            assert!(e.starts_with("p.yaml: "), "{e}");
            assert!(e.contains(want), "{e:?} lacks {want:?}");
            assert!(!e.contains('\n'), "one line: {e:?}");
        }
    }

    #[test]
    fn flattened_names_are_dotted_and_typed() {
        let p = NodeParams {
            line: "l.yaml".into(),
            ..NodeParams::default()
        };
        let f = p.flattened();
        let get = |n: &str| f.iter().find(|(k, _)| k == n).map(|(_, v)| v.clone());
        assert_eq!(
            get("topics.accel"),
            Some(ParamValue::String("/corrmon/accel".into()))
        );
        assert_eq!(get("qos.depth"), Some(ParamValue::Integer(1000)));
        assert_eq!(
            get("qos.inputs"),
            Some(ParamValue::String("sensor_data".into()))
        );
        assert_eq!(get("silence_timeout_s"), Some(ParamValue::Double(2.0)));
        assert_eq!(get("record.max_size_mb"), Some(ParamValue::Double(1024.0)));
        assert_eq!(get("line"), Some(ParamValue::String("l.yaml".into())));
        assert!(f.windows(2).all(|w| w[0].0 < w[1].0), "sorted, unique");
        // Every parameter, and only those, that the shipped parameters file sets.
        fn leaves(prefix: &str, v: &crate::yaml::Value, out: &mut Vec<String>) {
            match v.as_object() {
                Some(m) => m.iter().for_each(|(k, v)| {
                    let name = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    leaves(&name, v, out)
                }),
                None => out.push(prefix.to_string()),
            }
        }
        let text =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/config/params.yaml"))
                .unwrap();
        let doc: crate::yaml::Value = crate::yaml::from_str(&text).unwrap();
        let mut shipped = Vec::new();
        leaves("", &doc["corrmon"]["ros__parameters"], &mut shipped);
        shipped.sort();
        let names: Vec<String> = f.iter().map(|(k, _)| k.clone()).collect();
        assert_eq!(names, shipped);
    }
}
