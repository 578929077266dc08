//! Support for the DDS tests: network isolation that cannot be forgotten, loopback-only
//! participants, the node binary as a child process, and the Cyclone DDS peer.
//!
//! **Every DDS test calls [`isolated`] first.** DDS sends discovery and data as multicast out of
//! every interface by default, and no packet may leave the machine. [`isolated`] re-runs the
//! calling test alone in a fresh network namespace whose only interface is `lo` (and a private
//! mount namespace, so that `/sys/class/net` can be remounted to show that namespace), then
//! returns `None` in the parent after checking that the child ran the test and passed; in the
//! child it returns the test's [`Isolation`]. Everything that starts DDS here
//! ([`ros_context`], [`NodeProcess::spawn`], [`CyclonePeer::spawn`]) also refuses to run outside
//! such a namespace, and every participant is also configured loopback-only (RustDDS
//! `with_only_networks([127.0.0.1])`, Cyclone `tests/peers/cyclonedds-loopback.xml`).
//!
//! ```ignore
//! #[test]
//! fn my_dds_test() {
//!     let Some(_iso) = dds_support::isolated("my_dds_test") else { return };
//!     // ... from here on, inside the namespace
//! }
//! ```
//!
//! Every wait is bounded and its failure message names what was awaited. See docs/testing_dds.md.
#![allow(dead_code)]

mod cyclone;
mod isolation;
mod json;
mod node_process;
mod ros;
mod scene_files;

// Each test binary includes this module and uses a part of it (hence also `dead_code` above).
#[allow(unused_imports)]
pub use cyclone::*;
#[allow(unused_imports)]
pub use isolation::*;
#[allow(unused_imports)]
pub use json::*;
#[allow(unused_imports)]
pub use node_process::*;
#[allow(unused_imports)]
pub use ros::*;
#[allow(unused_imports)]
pub use scene_files::*;

use std::collections::VecDeque;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::IpAddr;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, ExitStatus, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex, Once};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use link_distance_monitor::msgs::{
    Header, PairDistance, PairDistanceArray, Point, Quaternion, TFMessage, Time, Transform, TransformStamped, Vector3,
};
use ros2_client::{
    Client, Context, Message, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, Subscription,
};
use rustdds::DomainParticipantBuilder;
use serde_json::{json, Value};

/// Env marker the parent sets for the isolated child (value: what the child must verify).
const MARKER: &str = "LDM_DDS_ISOLATED";
/// Line the node prints on stdout when it is ready.
pub const READY_PREFIX: &str = "link_distance_monitor ready:";
/// Line the node prints on stdout when it stops on SIGINT/SIGTERM.
pub const STOPPED_PREFIX: &str = "link_distance_monitor stopped:";

/// The repository (crate) root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The loopback-only Cyclone DDS configuration of the tests.
pub fn cyclone_config() -> PathBuf {
    repo().join("tests/peers/cyclonedds-loopback.xml")
}

/// `ROS_DOMAIN_ID` of a test: a hash of its name in 1..=200, so tests that share a network
/// (they don't, each has its own namespace) would still not see each other.
pub fn domain_for(test_name: &str) -> u16 {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in test_name.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    (h % 200) as u16 + 1
}

/// What a test learns inside its namespace.
#[derive(Clone, Debug)]
pub struct Isolation {
    pub test_name: String,
    pub domain: u16,
}
