//! The DDS participant, built here rather than by ros2-client so that the domain and the
//! discovery range come from the ROS environment and loopback-only really means loopback only.

use std::net::IpAddr;

use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::Context;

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
