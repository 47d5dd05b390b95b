//! The DDS edge of the node and of `play`: the ROS 2 context, the node, topics and the QoS of
//! each topic, over `ros2-client` (RustDDS).
//!
//! Role: the one adapter to DDS (nothing else in the crate names ros2-client). The message
//! types are the `msg` module's serde mirrors — the same structs serve the MCAP path
//! (cdr-encoding) and DDS (RustDDS adds and strips the 4-byte encapsulation header itself).
//! ROS 2 names: `corrmon_msgs/msg/AccelChunk` on `/corrmon/accel` is DDS type
//! `corrmon_msgs::msg::dds_::AccelChunk_` on topic `rt/corrmon/accel`.
//!
//! QoS (default QoS is a trap: publisher KeepLast 1, subscription best effort KeepLast 1, so
//! every profile here sets history and reliability):
//! - inputs: ROS 2's sensor-data profile (best effort, volatile) or reliable, keep last
//!   `depth`: RustDDS's reader cache keeps max(64, depth) samples and drops the oldest beyond,
//!   taken or not, so `depth` is the backlog the node may fall behind by without loss;
//! - alerts: reliable, transient local, keep last `alerts_depth`: a maintenance subscriber
//!   that joins late still gets the recent alerts;
//! - diagnostics, spectra and spectrum plots: reliable, volatile, keep last 10;
//! - the standing alerts as GeoJSON: reliable, transient local, keep last 1 (a map that joins
//!   late gets the line as it stands).

use crate::msg::{
    AccelChunk, CorrugationAlert, DiagnosticArray, GeoJson, RosMessage, SectionSpectrum,
    SpectrumPlot, TrackPosition,
};
use ros2_client::qos::{Durability, History, QosProfile, WhenFull};
use ros2_client::{Context, ContextOptions, MessageTypeName, Name, Node, NodeName, NodeOptions};
use std::time::Duration;

impl ros2_client::Message for AccelChunk {}
impl ros2_client::Message for TrackPosition {}
impl ros2_client::Message for CorrugationAlert {}
impl ros2_client::Message for SectionSpectrum {}
impl ros2_client::Message for DiagnosticArray {}
impl ros2_client::Message for SpectrumPlot {}
impl ros2_client::Message for GeoJson {}

/// Errors of the DDS layer: one line saying what could not be made.
#[derive(Debug, thiserror::Error)]
#[error("DDS: {what}: {message}")]
pub struct DdsError {
    pub what: String,
    pub message: String,
}

fn dds_err(what: impl Into<String>, e: impl std::fmt::Display) -> DdsError {
    DdsError {
        what: what.into(),
        message: e.to_string(),
    }
}

/// The DDS domain: `ROS_DOMAIN_ID` as ROS 2 reads it (0 when unset); ros2-client does not
/// read it itself.
pub fn domain_id() -> Result<u16, DdsError> {
    match std::env::var("ROS_DOMAIN_ID") {
        Ok(s) if !s.trim().is_empty() => s
            .trim()
            .parse::<u16>()
            .ok()
            .filter(|d| *d <= 232)
            .ok_or_else(|| {
                dds_err(
                    "ROS_DOMAIN_ID",
                    format!("{s:?} is not a domain id (expected an integer 0..=232)"),
                )
            }),
        _ => Ok(0),
    }
}

/// A ROS 2 context on the domain of [`domain_id`]; with `interface` (an IPv4 address of this
/// machine, e.g. the train network's), DDS joins multicast, sends and advertises locators
/// only on that interface (RustDDS's `with_only_networks`; unicast sockets still bind to all
/// addresses).
pub fn context(interface: Option<std::net::Ipv4Addr>) -> Result<Context, DdsError> {
    let domain = domain_id()?;
    let err = |e: &dyn std::fmt::Display| dds_err(format!("cannot join DDS domain {domain}"), e);
    match interface {
        None => Context::with_options(ContextOptions::new().domain_id(domain)).map_err(|e| err(&e)),
        Some(ip) => {
            let dp = ros2_client::dds::rustdds::DomainParticipantBuilder::new(domain)
                .with_only_networks([ip])
                .build()
                .map_err(|e| err(&e))?;
            Context::from_domain_participant(dp).map_err(|e| err(&e))
        }
    }
}

/// Makes node `name` in `namespace` with its parameters declared (served by the parameter
/// services once the spinner runs) and rosout on.
pub fn node(
    ctx: &Context,
    namespace: &str,
    name: &str,
    params: &[(String, ros2_client::ParameterValue)],
) -> Result<Node, DdsError> {
    let node_name = NodeName::new(namespace, name)
        .map_err(|e| dds_err(format!("node name {namespace}/{name}"), e))?;
    let mut options = NodeOptions::new()
        .enable_rosout(true)
        .start_parameter_services(true);
    for (k, v) in params {
        options = options.declare_parameter(k, v.clone());
    }
    ctx.new_node(node_name, options)
        .map_err(|e| dds_err(format!("cannot create node {namespace}/{name}"), e))
}

/// `pkg/msg/Type` → ros2-client's type name.
fn type_name<T: RosMessage>() -> MessageTypeName {
    let mut parts = T::TYPE_NAME.split('/');
    let pkg = parts.next().unwrap_or_default();
    let ty = parts.next_back().unwrap_or_default();
    MessageTypeName::new(pkg, ty)
}

/// An absolute ROS 2 topic name (`/corrmon/accel`).
fn topic_name(topic: &str) -> Result<Name, DdsError> {
    Name::parse(topic).map_err(|e| dds_err(format!("topic name {topic:?}"), e))
}

/// The topic `topic` of message type `T` with `qos`.
pub fn topic<T: RosMessage>(
    node: &Node,
    topic: &str,
    qos: &QosProfile,
) -> Result<ros2_client::dds::rustdds::Topic, DdsError> {
    node.create_topic(&topic_name(topic)?, type_name::<T>(), qos)
        .map_err(|e| dds_err(format!("cannot create topic {topic}"), e))
}

/// A subscription to `topic` (type `T`) with `qos`.
pub fn subscription<T: RosMessage + 'static>(
    node: &mut Node,
    name: &str,
    qos: &QosProfile,
) -> Result<ros2_client::Subscription<T>, DdsError> {
    let t = topic::<T>(node, name, qos)?;
    node.create_subscription(&t, Some(qos.clone()))
        .map_err(|e| dds_err(format!("cannot subscribe to {name}"), e))
}

/// Hands each sample of `sub` as it arrives (or the error of one that could not be taken) to
/// `take`, until `take` returns false or the subscription's stream ends.
pub async fn for_each_sample<T: RosMessage + 'static>(
    sub: std::sync::Arc<ros2_client::Subscription<T>>,
    mut take: impl FnMut(Result<T, String>) -> bool,
) {
    use futures::StreamExt;
    let mut samples = std::pin::pin!(sub.async_stream());
    while let Some(r) = samples.next().await {
        if !take(r.map(|(m, _info)| m).map_err(|e| e.to_string())) {
            break;
        }
    }
}

/// A publisher on `topic` (type `T`) with `qos`.
pub fn publisher<T: RosMessage>(
    node: &mut Node,
    name: &str,
    qos: &QosProfile,
) -> Result<ros2_client::Publisher<T>, DdsError> {
    let t = topic::<T>(node, name, qos)?;
    node.create_publisher(&t, Some(qos.clone()))
        .map_err(|e| dds_err(format!("cannot publish on {name}"), e))
}

/// Inputs: ROS 2's sensor-data profile (best effort, volatile) or reliable, keep last `depth`.
pub fn input_qos(reliable: bool, depth: usize) -> QosProfile {
    let q = QosProfile::subscription_default()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth });
    if reliable {
        q.reliability_reliable(WhenFull::Wait(Duration::from_millis(100)))
    } else {
        q.reliability_best_effort()
    }
}

/// What `play` publishes with: reliable (so a reliable subscriber gets everything, a best-effort
/// one matches too), volatile, keep last `depth`; a full send window waits up to 1 s.
pub fn play_qos(depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_secs(1)))
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
}

/// Alerts: reliable, transient local, keep last `depth` (late joiners get them).
pub fn alerts_qos(depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_millis(500)))
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth })
}

/// Diagnostics and spectra: reliable, volatile, keep last 10.
pub fn status_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_millis(100)))
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// The node's parameters as ros2-client values.
pub fn param_values(
    flat: &[(String, super::params::ParamValue)],
) -> Vec<(String, ros2_client::ParameterValue)> {
    use super::params::ParamValue as P;
    use ros2_client::ParameterValue as V;
    flat.iter()
        .map(|(k, v)| {
            let v = match v {
                P::Bool(b) => V::Boolean(*b),
                P::Integer(i) => V::Integer(*i),
                P::Double(d) => V::Double(*d),
                P::String(s) => V::String(s.clone()),
            };
            (k.clone(), v)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ros2_type_names_of_the_contract() {
        // ros2-client's DDS spelling of a ROS 2 type (rmw's convention).
        assert_eq!(
            type_name::<AccelChunk>().dds_msg_type(),
            "corrmon_msgs::msg::dds_::AccelChunk_"
        );
        assert_eq!(
            type_name::<DiagnosticArray>().dds_msg_type(),
            "diagnostic_msgs::msg::dds_::DiagnosticArray_"
        );
    }

    #[test]
    fn every_profile_sets_history_and_reliability() {
        use ros2_client::qos::Reliability;
        let i = input_qos(false, 1000);
        assert!(matches!(i.reliability, Reliability::BestEffort));
        assert!(matches!(i.history, History::KeepLast { depth: 1000 }));
        assert!(matches!(
            input_qos(true, 5).reliability,
            Reliability::Reliable { .. }
        ));
        let a = alerts_qos(100);
        assert!(matches!(a.durability, Durability::TransientLocal));
        assert!(matches!(a.reliability, Reliability::Reliable { .. }));
        assert!(matches!(a.history, History::KeepLast { depth: 100 }));
    }
}
