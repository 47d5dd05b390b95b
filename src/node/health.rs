//! What the node tells on `/diagnostics`: per-sensor rate, gaps, non-finite samples and
//! duplicate or out-of-order chunks; position freshness and the current section; the
//! pipeline's lag, outputs and warnings; undecodable messages per topic; matched publishers.
//!
//! Role: pure bookkeeping (inputs and receive times in, a `diagnostic_msgs/DiagnosticArray`
//! out), in diagnostic_updater's conventions: one status per thing watched, named
//! `corrmon: <thing>`, levels OK / WARN / ERROR / STALE, values as key–value strings. Counts
//! are since start; the rate is over the last report period.

use crate::config::Line;
use crate::msg::{
    AccelChunk, DiagnosticArray, DiagnosticStatus, Header, KeyValue, Time, TrackPosition,
};
use std::collections::BTreeMap;

/// A sensor silent this long (receive time) is STALE.
pub const SENSOR_STALE_NS: u64 = 2_000_000_000;
/// A position older than this (receive time) is a WARN ("position stalled").
pub const POSITION_STALE_NS: u64 = 1_000_000_000;
/// A pipeline lag above this is a WARN.
pub const LAG_WARN_NS: u64 = 1_000_000_000;

#[derive(Debug, Default, Clone)]
struct SensorHealth {
    chunks: u64,
    samples: u64,
    non_finite: u64,
    gaps: u64,
    largest_gap_s: f64,
    /// Chunks that start before the previous one ended (duplicates, reordering, clock jumps back).
    overlaps: u64,
    sample_rate_hz: f64,
    /// Data time (s) where the next chunk should start.
    next_t_s: Option<f64>,
    last_receive_ns: u64,
    window_samples: u64,
    window_issues: u64,
}

/// The node's health, fed as inputs arrive and as the monitor decides.
#[derive(Debug)]
pub struct Health {
    line: Line,
    started_ns: u64,
    sensors: BTreeMap<String, SensorHealth>,
    positions: u64,
    last_position: Option<(u64, TrackPosition)>,
    position_issues: u64,
    garbage: BTreeMap<String, (u64, String)>,
    garbage_window: u64,
    warnings: u64,
    last_warning: Option<String>,
    lag_ns: u64,
    records: u64,
    alerts: u64,
    withdrawals: u64,
    mode_tables: usize,
    window_start_ns: u64,
}

fn axis_name(axis: u8) -> &'static str {
    match axis {
        AccelChunk::AXIS_VERTICAL => "vertical",
        AccelChunk::AXIS_LATERAL => "lateral",
        AccelChunk::AXIS_LONGITUDINAL => "longitudinal",
        _ => "axis?",
    }
}

impl Health {
    pub fn new(line: &Line, mode_tables: usize, started_ns: u64) -> Health {
        Health {
            line: line.clone(),
            started_ns,
            sensors: BTreeMap::new(),
            positions: 0,
            last_position: None,
            position_issues: 0,
            garbage: BTreeMap::new(),
            garbage_window: 0,
            warnings: 0,
            last_warning: None,
            lag_ns: 0,
            records: 0,
            alerts: 0,
            withdrawals: 0,
            mode_tables,
            window_start_ns: started_ns,
        }
    }

    /// An accelerometer chunk received at `receive_ns`.
    pub fn on_accel(&mut self, receive_ns: u64, c: &AccelChunk) {
        let key = format!("{} {}", c.sensor_id, axis_name(c.axis));
        let s = self.sensors.entry(key).or_default();
        s.chunks += 1;
        s.samples += c.samples.len() as u64;
        s.window_samples += c.samples.len() as u64;
        let nf = c.samples.iter().filter(|x| !x.is_finite()).count() as u64;
        s.non_finite += nf;
        s.window_issues += nf.min(1);
        s.last_receive_ns = s.last_receive_ns.max(receive_ns);
        if c.sample_rate_hz.is_finite() && c.sample_rate_hz > 0.0 {
            let t0 = c.header.stamp.as_secs_f64();
            let dt = 1.0 / c.sample_rate_hz;
            if let Some(next) = s.next_t_s {
                if s.sample_rate_hz == c.sample_rate_hz {
                    let d = t0 - next;
                    if d > 1.5 * dt {
                        s.gaps += 1;
                        s.largest_gap_s = s.largest_gap_s.max(d);
                        s.window_issues += 1;
                    } else if d < -0.5 * dt {
                        s.overlaps += 1;
                        s.window_issues += 1;
                    }
                }
            }
            s.sample_rate_hz = c.sample_rate_hz;
            let end = t0 + c.samples.len() as f64 * dt;
            // A chunk from the past (a duplicate, reordering) does not move the expectation back.
            s.next_t_s = Some(s.next_t_s.map_or(end, |n| {
                if end > n || t0 >= n - 0.5 * dt {
                    end
                } else {
                    n
                }
            }));
        }
    }

    /// A position fix received at `receive_ns`.
    pub fn on_position(&mut self, receive_ns: u64, p: &TrackPosition) {
        self.positions += 1;
        if !(p.chainage_m.is_finite() && p.speed_mps.is_finite() && p.speed_mps >= 0.0) {
            self.position_issues += 1;
        }
        self.last_position = Some((receive_ns, p.clone()));
    }

    /// A message on `topic` that could not be decoded.
    pub fn on_garbage(&mut self, topic: &str, error: &str) {
        let e = self
            .garbage
            .entry(topic.to_string())
            .or_insert((0, String::new()));
        e.0 += 1;
        e.1 = error.to_string();
        self.garbage_window += 1;
    }

    /// A warning of the monitor.
    pub fn on_warning(&mut self, w: &str) {
        self.warnings += 1;
        self.last_warning = Some(w.to_string());
    }

    /// An input taken by the monitor at `now_ns` that was received at `receive_ns`.
    pub fn on_processed(&mut self, receive_ns: u64, now_ns: u64) {
        self.lag_ns = now_ns.saturating_sub(receive_ns);
    }

    /// The monitor's outputs so far.
    pub fn on_outputs(&mut self, records: u64, alerts: u64, withdrawals: u64) {
        (self.records, self.alerts, self.withdrawals) = (records, alerts, withdrawals);
    }

    fn section_at(&self, chainage_m: f64) -> String {
        self.line
            .sections
            .iter()
            .find(|s| chainage_m >= s.start_m.min(s.end_m) && chainage_m <= s.start_m.max(s.end_m))
            .map(|s| s.id.clone())
            .unwrap_or_else(|| "none (between sections)".into())
    }

    /// The report at `now_ns`; `matched` gives the matched publishers per input topic. Starts a
    /// new rate window.
    pub fn report(&mut self, now_ns: u64, matched: &[(String, usize)]) -> DiagnosticArray {
        let window_s = (now_ns.saturating_sub(self.window_start_ns) as f64 * 1e-9).max(1e-3);
        let kv = |k: &str, v: String| KeyValue {
            key: k.into(),
            value: v,
        };
        let mut status = Vec::new();
        let hw = self.line.line_id.clone();
        let publishers = |topic_hint: &str| {
            matched
                .iter()
                .filter(|(t, _)| t.contains(topic_hint))
                .map(|(t, n)| format!("{t}: {n}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        for (key, s) in &mut self.sensors {
            let age = now_ns.saturating_sub(s.last_receive_ns);
            let rate = s.window_samples as f64 / window_s;
            let (level, message) = if age > SENSOR_STALE_NS {
                (
                    DiagnosticStatus::STALE,
                    format!("no data for {:.1} s", age as f64 * 1e-9),
                )
            } else if s.window_issues > 0 {
                (
                    DiagnosticStatus::WARN,
                    format!(
                        "{} gaps, {} non-finite samples, {} duplicate or out-of-order chunks since start",
                        s.gaps, s.non_finite, s.overlaps
                    ),
                )
            } else {
                (DiagnosticStatus::OK, format!("{rate:.0} samples/s"))
            };
            status.push(DiagnosticStatus {
                level,
                name: format!("corrmon: sensor {key}"),
                message,
                hardware_id: hw.clone(),
                values: vec![
                    kv("rate_samples_per_s", format!("{rate:.1}")),
                    kv("sample_rate_hz", format!("{}", s.sample_rate_hz)),
                    kv("chunks", s.chunks.to_string()),
                    kv("samples", s.samples.to_string()),
                    kv("gaps", s.gaps.to_string()),
                    kv("largest_gap_s", format!("{:.3}", s.largest_gap_s)),
                    kv("non_finite_samples", s.non_finite.to_string()),
                    kv("duplicate_or_out_of_order_chunks", s.overlaps.to_string()),
                    kv("last_receive_age_s", format!("{:.3}", age as f64 * 1e-9)),
                ],
            });
            s.window_samples = 0;
            s.window_issues = 0;
        }
        let (level, message, mut values) = match &self.last_position {
            None => (
                DiagnosticStatus::STALE,
                "no position received".to_string(),
                vec![],
            ),
            Some((t, p)) => {
                let age = now_ns.saturating_sub(*t);
                let section = self.section_at(p.chainage_m);
                let level = if age > POSITION_STALE_NS || self.position_issues > 0 {
                    DiagnosticStatus::WARN
                } else {
                    DiagnosticStatus::OK
                };
                let message = if age > POSITION_STALE_NS {
                    format!(
                        "position stalled: last fix {:.1} s ago at {:.1} m",
                        age as f64 * 1e-9,
                        p.chainage_m
                    )
                } else {
                    format!(
                        "at {:.1} m, section {section}, {:.1} m/s",
                        p.chainage_m, p.speed_mps
                    )
                };
                (
                    level,
                    message,
                    vec![
                        kv("chainage_m", format!("{:.3}", p.chainage_m)),
                        kv("speed_mps", format!("{:.3}", p.speed_mps)),
                        kv("current_section", section),
                        kv("position_age_s", format!("{:.3}", age as f64 * 1e-9)),
                    ],
                )
            }
        };
        values.push(kv("fixes", self.positions.to_string()));
        values.push(kv("invalid_fixes", self.position_issues.to_string()));
        values.push(kv("matched_publishers", publishers("position")));
        status.push(DiagnosticStatus {
            level,
            name: "corrmon: position".into(),
            message,
            hardware_id: hw.clone(),
            values,
        });
        let garbage: u64 = self.garbage.values().map(|g| g.0).sum();
        let level = if self.garbage_window > 0 {
            DiagnosticStatus::ERROR
        } else if self.lag_ns > LAG_WARN_NS {
            DiagnosticStatus::WARN
        } else {
            DiagnosticStatus::OK
        };
        let message = if let Some((topic, (n, e))) = self
            .garbage
            .iter()
            .next_back()
            .filter(|_| self.garbage_window > 0)
        {
            format!("{n} undecodable messages on {topic}: {e}")
        } else if self.lag_ns > LAG_WARN_NS {
            format!(
                "lagging {:.1} s behind the inputs",
                self.lag_ns as f64 * 1e-9
            )
        } else {
            format!(
                "{} section records, {} alerts, {} withdrawals",
                self.records, self.alerts, self.withdrawals
            )
        };
        let mut values = vec![
            kv("lag_s", format!("{:.3}", self.lag_ns as f64 * 1e-9)),
            kv("section_records", self.records.to_string()),
            kv("alerts", self.alerts.to_string()),
            kv("withdrawals", self.withdrawals.to_string()),
            kv("mode_tables_loaded", self.mode_tables.to_string()),
            kv("warnings", self.warnings.to_string()),
            kv(
                "last_warning",
                self.last_warning.clone().unwrap_or_default(),
            ),
            kv("undecodable_messages", garbage.to_string()),
            kv("matched_accel_publishers", publishers("accel")),
            kv(
                "uptime_s",
                format!(
                    "{:.1}",
                    now_ns.saturating_sub(self.started_ns) as f64 * 1e-9
                ),
            ),
        ];
        for (topic, (n, _)) in &self.garbage {
            values.push(kv(&format!("undecodable_on {topic}"), n.to_string()));
        }
        status.push(DiagnosticStatus {
            level,
            name: "corrmon: pipeline".into(),
            message,
            hardware_id: hw,
            values,
        });
        self.garbage_window = 0;
        self.window_start_ns = now_ns;
        DiagnosticArray {
            header: Header {
                stamp: Time::from_nanos(now_ns),
                frame_id: String::new(),
            },
            status,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Libraries;

    fn line() -> Line {
        let libs = Libraries::builtin().unwrap();
        Line::load(
            std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/bags/demo_line.yaml")),
            &libs,
        )
        .unwrap()
    }

    fn chunk(t0_s: f64, n: usize, nan: bool) -> AccelChunk {
        let mut samples = vec![0.1f32; n];
        if nan {
            samples[3] = f32::NAN;
        }
        AccelChunk {
            header: Header {
                stamp: Time::from_nanos((t0_s * 1e9).round() as u64),
                frame_id: String::new(),
            },
            sensor_id: "ab1".into(),
            sample_rate_hz: 1000.0,
            samples,
            ..Default::default()
        }
    }

    fn status<'a>(d: &'a DiagnosticArray, name: &str) -> &'a DiagnosticStatus {
        d.status
            .iter()
            .find(|s| s.name == name)
            .unwrap_or_else(|| panic!("{name} in {d:?}"))
    }

    fn value(s: &DiagnosticStatus, k: &str) -> String {
        s.values
            .iter()
            .find(|v| v.key == k)
            .map(|v| v.value.clone())
            .unwrap()
    }

    #[test]
    fn gaps_nans_and_reordering_are_counted_and_warned_then_clear() {
        let l = line();
        let mut h = Health::new(&l, 5, 0);
        let s = 1_000_000_000u64;
        // 100-sample chunks at 1 kHz: 0.1 s each.
        h.on_accel(s, &chunk(10.0, 100, false));
        h.on_accel(s, &chunk(10.1, 100, false));
        h.on_accel(s, &chunk(10.5, 100, false)); // gap of 0.3 s
        h.on_accel(s, &chunk(10.5, 100, false)); // duplicate
        h.on_accel(s, &chunk(10.6, 100, true)); // one NaN
        let d = h.report(2 * s, &[]);
        let st = status(&d, "corrmon: sensor ab1 vertical");
        assert_eq!(st.level, DiagnosticStatus::WARN, "{st:?}");
        assert_eq!(value(st, "gaps"), "1");
        assert_eq!(value(st, "largest_gap_s"), "0.300");
        assert_eq!(value(st, "duplicate_or_out_of_order_chunks"), "1");
        assert_eq!(value(st, "non_finite_samples"), "1");
        assert_eq!(
            value(st, "rate_samples_per_s"),
            "250.0",
            "500 samples in 2 s"
        );
        // A clean next period is OK again; the counts stay.
        h.on_accel(2 * s, &chunk(10.7, 100, false));
        let d = h.report(3 * s, &[]);
        let st = status(&d, "corrmon: sensor ab1 vertical");
        assert_eq!(st.level, DiagnosticStatus::OK, "{st:?}");
        assert_eq!(value(st, "gaps"), "1");
        // Silent for longer than SENSOR_STALE_NS: STALE.
        let d = h.report(5 * s + 1, &[]);
        assert_eq!(
            status(&d, "corrmon: sensor ab1 vertical").level,
            DiagnosticStatus::STALE
        );
    }

    #[test]
    fn position_freshness_and_current_section() {
        let l = line();
        let sec = &l.sections[0];
        let mut h = Health::new(&l, 0, 0);
        let d = h.report(1, &[]);
        assert_eq!(
            status(&d, "corrmon: position").level,
            DiagnosticStatus::STALE
        );
        let mid = 0.5 * (sec.start_m + sec.end_m);
        let p = TrackPosition {
            chainage_m: mid,
            speed_mps: 10.0,
            ..Default::default()
        };
        h.on_position(1_000_000_000, &p);
        let d = h.report(1_500_000_000, &[("/corrmon/position".into(), 1)]);
        let st = status(&d, "corrmon: position");
        assert_eq!(st.level, DiagnosticStatus::OK);
        assert_eq!(value(st, "current_section"), sec.id);
        assert_eq!(value(st, "matched_publishers"), "/corrmon/position: 1");
        // 1.2 s without a fix: stalled.
        let d = h.report(2_200_000_001, &[]);
        let st = status(&d, "corrmon: position");
        assert_eq!(st.level, DiagnosticStatus::WARN);
        assert!(st.message.starts_with("position stalled"), "{}", st.message);
    }

    #[test]
    fn undecodable_messages_are_an_error_in_the_period_they_arrive() {
        let l = line();
        let mut h = Health::new(&l, 5, 0);
        h.on_garbage("/corrmon/accel", "CDR: unexpected end of input");
        let d = h.report(1_000_000_000, &[]);
        let st = status(&d, "corrmon: pipeline");
        assert_eq!(st.level, DiagnosticStatus::ERROR);
        assert!(
            st.message
                .contains("1 undecodable messages on /corrmon/accel"),
            "{}",
            st.message
        );
        assert_eq!(value(st, "mode_tables_loaded"), "5");
        let d = h.report(2_000_000_000, &[]);
        let st = status(&d, "corrmon: pipeline");
        assert_eq!(st.level, DiagnosticStatus::OK);
        assert_eq!(value(st, "undecodable_messages"), "1");
    }
}
