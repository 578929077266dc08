//! The node with ros2-client (RustDDS) peers: in-process (`run_node` on a tokio runtime, a Rust
//! peer in the same process) and two-process (the `link_distance node` binary).
//!
//! The peer publishes `/tf_static` (transient-local, before the node exists) and `/tf` the way
//! robot_state_publisher does (one transform per URDF joint, parent → child, computed here from
//! the link poses of `Kinematics::forward`), reads `PairDistanceArray`s and calls the query
//! service; every computed pair is checked against `exhaustive_distance` on the scene's hulls at
//! the poses sent (distance to 1e-9, status, witness points, normal), plus header, stamp,
//! closest_index and warm starts. Faults: the publisher stops (pairs go stale on the node's own
//! timer, then fresh again), a big pose discontinuity, the publisher's clock jumping back by more
//! than 1 s and a small out-of-order message, a 10 kHz burst, malformed payloads under
//! TFMessage's DDS type name. The two-process test checks remapped names, a `--params-file` in
//! launch_ros' format, the node's parameter services (`ros2 param list/get`) and SIGINT.
//!
//! Complements tests/node_cyclone_interop.rs (Cyclone DDS peer); no test here asserts a time or
//! a speed, every wait is bounded and names what it awaited.
//! Isolation: tests/dds_support (own network namespace, loopback only; see docs/testing_dds.md).

mod faults;
mod in_process;
mod oracle;
mod peer;
mod two_process;
mod values;

use crate::{in_process::*, oracle::*, peer::*};
use dds_support::*;
use link_distance_monitor::geometry::penetration::exhaustive_depth;
use link_distance_monitor::geometry::{exhaustive_distance, ContactStatus, DistanceResult};
use link_distance_monitor::msgs::{
    DiagnosticArray, Header, PairDistance, PairDistanceArray, Point, Pose, QueryDistancesRequest as Req,
    QueryDistancesResponse as Resp, TFMessage,
};
use link_distance_monitor::pipeline::tf_buffer::isometry_to_transform as transform;
use link_distance_monitor::ros::dds::DiscoveryScope;
use link_distance_monitor::ros::node::{run_node, NodeConfig, NodeError, NodeSummary, Topics};
use link_distance_monitor::ros::params::NodeParams;
use link_distance_monitor::scene::{BodyId, LinkPoses, Scene};
use nalgebra::{Isometry3, Point3};
use ros2_client::log::LogLevel;
use ros2_client::parameters::raw;
use ros2_client::qos::{Durability, History};
use ros2_client::rcl_interfaces::{
    GetParametersRequest, GetParametersResponse, ListParametersRequest, ListParametersResponse, SetParametersRequest,
    SetParametersResponse,
};
use ros2_client::{
    Client, Context, Message, Node, ParameterValue, Publisher, QosProfile, ServiceMapping, ServiceTypeName,
    Subscription,
};
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

#[path = "../dds_support/mod.rs"]
mod dds_support;

const URDF: &str = "robots/demo/demo_arm.urdf";
const CONFIG: &str = "config/demo_pairs.yaml";
const FIXED: &str = "base_link";
const MAX_POSE_AGE: f64 = 0.3;
/// Distances, witness heights and gaps: the demo's bodies are ~0.1 m, poses within ~1 m.
const TOL: f64 = 1e-9;
const MATCH_TIMEOUT: Duration = Duration::from_secs(20);
const DATA_TIMEOUT: Duration = Duration::from_secs(10);
