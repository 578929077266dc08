//! The ROS 2 environment variables a node reads at start-up, from an injectable lookup so tests
//! need not touch the process environment.

use std::collections::HashMap;

use thiserror::Error;

/// Largest domain id: DDS maps domains to UDP ports (7400 + 250 * id + ...), which run out
/// past 232 (the bound Fast DDS and the ROS 2 docs give).
pub const MAX_DOMAIN_ID: u32 = 232;

/// Which hosts automatic discovery reaches (`ROS_AUTOMATIC_DISCOVERY_RANGE`, Iron and later).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// No automatic discovery; only `ROS_STATIC_PEERS`.
    Off,
    /// This host only.
    Localhost,
    /// The local subnet (multicast): the default.
    Subnet,
    /// Whatever the middleware is configured to do.
    SystemDefault,
}

/// The RMW implementation named by `RMW_IMPLEMENTATION`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RmwImplementation {
    /// `rmw_fastrtps_cpp` (Jazzy's default when unset) or `rmw_fastrtps_dynamic_cpp`.
    FastDds,
    /// `rmw_cyclonedds_cpp`.
    CycloneDds,
    /// `rmw_connextdds`.
    ConnextDds,
}

/// How ROS services are laid over DDS topics for the peers of this node; the lead maps it onto
/// `ros2_client::ServiceMapping` (`Enhanced`, `Cyclone`, `Basic`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ServiceMappingKind {
    /// RPC-over-DDS "enhanced" mapping: Fast DDS, and Connext with its default `extended` mode.
    Enhanced,
    /// CycloneDDS's own request/reply header.
    Cyclone,
    /// RPC-over-DDS "basic" mapping: Connext with `RMW_CONNEXT_REQUEST_REPLY_MAPPING=basic`.
    Basic,
}

/// The environment as the node should use it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RosEnv {
    pub domain_id: u32,
    pub discovery_range: DiscoveryRange,
    /// `ROS_STATIC_PEERS`, `;`-separated host names or addresses.
    pub static_peers: Vec<String>,
    pub rmw: RmwImplementation,
    pub service_mapping: ServiceMappingKind,
    /// Deprecations and ignored settings, for the node to log at start-up.
    pub notes: Vec<String>,
}

#[derive(Debug, Error, PartialEq, Eq)]
pub enum EnvError {
    #[error("ROS_DOMAIN_ID='{value}' is not a domain id: expected an integer 0..={max}")]
    DomainId { value: String, max: u32 },
    #[error("ROS_AUTOMATIC_DISCOVERY_RANGE='{0}' is not one of SUBNET, LOCALHOST, OFF, SYSTEM_DEFAULT")]
    DiscoveryRange(String),
    #[error("ROS_LOCALHOST_ONLY='{0}' is not 0 or 1")]
    LocalhostOnly(String),
    #[error("RMW_IMPLEMENTATION='{0}' is not supported by this node's DDS back end (supported: rmw_fastrtps_cpp, rmw_fastrtps_dynamic_cpp, rmw_cyclonedds_cpp, rmw_connextdds)")]
    Rmw(String),
    #[error("RMW_CONNEXT_REQUEST_REPLY_MAPPING='{0}' is not 'extended' or 'basic'")]
    ConnextMapping(String),
}

impl RosEnv {
    /// Reads the process environment.
    pub fn from_process() -> Result<RosEnv, EnvError> {
        RosEnv::from_lookup(|k| std::env::var(k).ok())
    }

    /// Reads a map of variables (tests, or an environment captured elsewhere).
    pub fn from_map(vars: &HashMap<String, String>) -> Result<RosEnv, EnvError> {
        RosEnv::from_lookup(|k| vars.get(k).cloned())
    }

    /// Reads variables through `get`. An empty value counts as unset, as in rcutils/rcl.
    pub fn from_lookup(get: impl Fn(&str) -> Option<String>) -> Result<RosEnv, EnvError> {
        let get = |k: &str| get(k).filter(|v| !v.is_empty());
        let mut notes = Vec::new();

        let domain_id = match get("ROS_DOMAIN_ID") {
            None => 0,
            Some(v) => match v.trim().parse::<u32>() {
                Ok(id) if id <= MAX_DOMAIN_ID && v.trim() == v => id,
                _ => return Err(EnvError::DomainId { value: v, max: MAX_DOMAIN_ID }),
            },
        };

        let range_var = get("ROS_AUTOMATIC_DISCOVERY_RANGE");
        let mut discovery_range = match range_var.as_deref() {
            None | Some("SUBNET") => DiscoveryRange::Subnet,
            Some("LOCALHOST") => DiscoveryRange::Localhost,
            Some("OFF") => DiscoveryRange::Off,
            Some("SYSTEM_DEFAULT") => DiscoveryRange::SystemDefault,
            Some(other) => return Err(EnvError::DiscoveryRange(other.to_owned())),
        };
        let mut static_peers: Vec<String> = get("ROS_STATIC_PEERS")
            .map(|v| v.split(';').map(str::trim).filter(|p| !p.is_empty()).map(str::to_owned).collect())
            .unwrap_or_default();

        match get("ROS_LOCALHOST_ONLY").as_deref() {
            None | Some("0") => {}
            Some("1") => {
                // rcl (Jazzy) still honours it, and then ignores the newer variables.
                notes.push("ROS_LOCALHOST_ONLY is deprecated (use ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST); still honoured: discovery limited to this host".into());
                if range_var.is_some() || !static_peers.is_empty() {
                    notes.push("ROS_LOCALHOST_ONLY=1 is set, so ROS_AUTOMATIC_DISCOVERY_RANGE and ROS_STATIC_PEERS are ignored".into());
                }
                discovery_range = DiscoveryRange::Localhost;
                static_peers.clear();
            }
            Some(other) => return Err(EnvError::LocalhostOnly(other.to_owned())),
        }

        let (rmw, service_mapping) = match get("RMW_IMPLEMENTATION").as_deref() {
            None | Some("rmw_fastrtps_cpp") | Some("rmw_fastrtps_dynamic_cpp") => {
                (RmwImplementation::FastDds, ServiceMappingKind::Enhanced)
            }
            Some("rmw_cyclonedds_cpp") => (RmwImplementation::CycloneDds, ServiceMappingKind::Cyclone),
            Some("rmw_connextdds") => {
                let mapping = match get("RMW_CONNEXT_REQUEST_REPLY_MAPPING").as_deref() {
                    None | Some("extended") => ServiceMappingKind::Enhanced,
                    Some("basic") => ServiceMappingKind::Basic,
                    Some(other) => return Err(EnvError::ConnextMapping(other.to_owned())),
                };
                (RmwImplementation::ConnextDds, mapping)
            }
            Some(other) => return Err(EnvError::Rmw(other.to_owned())),
        };

        Ok(RosEnv { domain_id, discovery_range, static_peers, rmw, service_mapping, notes })
    }
}
