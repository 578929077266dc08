//! The DDS participant, built here rather than by ros2-client so that the domain and the
//! discovery range come from the ROS environment and loopback-only really means loopback only.

use std::net::IpAddr;

use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::qos::{Durability, History, Reliability, WhenFull};
use ros2_client::{Context, MessageTypeName, QosProfile};

use crate::msgs::RosMessage;

/// How far discovery reaches (`ROS_AUTOMATIC_DISCOVERY_RANGE`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DiscoveryScope {
    /// Every interface (the DDS default; ROS's `SUBNET`).
    Network,
    /// 127.0.0.1 only: no packet leaves the machine (`LOCALHOST`, or `ROS_LOCALHOST_ONLY=1`).
    Localhost,
}

/// Why the participant could not be made.
#[derive(Debug, thiserror::Error)]
pub enum DdsError {
    #[error("cannot create the DDS participant on domain {domain}: {message}")]
    Participant { domain: u16, message: String },
}

/// A ros2-client context on `domain`, limited to loopback when `scope` says so.
pub fn make_context(domain: u16, scope: DiscoveryScope) -> Result<Context, DdsError> {
    let mut b = DomainParticipantBuilder::new(domain);
    if scope == DiscoveryScope::Localhost {
        b = b.with_only_networks([IpAddr::from([127, 0, 0, 1])]);
    }
    let dp = b.build().map_err(|e| DdsError::Participant { domain, message: e.to_string() })?;
    Context::from_domain_participant(dp).map_err(|e| DdsError::Participant { domain, message: e.to_string() })
}

/// MTU of every network interface that is up (`/sys/class/net/*/mtu`, `operstate` not
/// `down`), by name.
fn interface_mtus() -> Vec<(String, usize)> {
    let Ok(dir) = std::fs::read_dir("/sys/class/net") else { return Vec::new() };
    dir.filter_map(Result::ok)
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let state = std::fs::read_to_string(e.path().join("operstate")).unwrap_or_default();
            if state.trim() == "down" {
                return None;
            }
            let mtu = std::fs::read_to_string(e.path().join("mtu")).ok()?.trim().parse().ok()?;
            Some((name, mtu))
        })
        .collect()
}

/// The smallest path MTU the node's DDS traffic may take: loopback's for
/// [`DiscoveryScope::Localhost`], else the smallest of the interfaces that are up (1500, the
/// Ethernet MTU, when none can be read). RustDDS packs a datagram to its peer's path MTU and
/// fragments beyond it; the query service keeps its replies within one such datagram
/// (`pipeline::query::reply_limit_for_mtu`).
pub fn smallest_path_mtu(scope: DiscoveryScope) -> usize {
    let mtus = interface_mtus();
    let relevant = mtus.iter().filter(|(name, _)| (scope == DiscoveryScope::Localhost) == (name == "lo"));
    relevant.map(|(_, mtu)| *mtu).min().unwrap_or(1500)
}

/// QoS: reliable or best effort, transient-local or volatile, keeping the last `depth` samples.
pub fn qos(reliable: bool, transient_local: bool, depth: usize) -> QosProfile {
    let q = QosProfile::subscription_default().history(History::KeepLast { depth });
    let q = if reliable {
        q.reliability(Reliability::Reliable { when_full: WhenFull::DEFAULT })
    } else {
        q.reliability(Reliability::BestEffort)
    };
    q.durability(if transient_local { Durability::TransientLocal } else { Durability::Volatile })
}

/// The DDS type name of a ROS message type (`pkg/msg/Name` -> `pkg`, `Name`).
pub fn type_name<T: RosMessage>() -> MessageTypeName {
    let parts: Vec<&str> = T::TYPE_NAME.split('/').collect();
    MessageTypeName::new(parts[0], parts[parts.len() - 1])
}
