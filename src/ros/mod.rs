//! ROS 2 side: the command line and parameters, the DDS participant, and the node runtime.

pub mod args;
pub mod dds;
pub mod isolation;
pub mod latency;
pub mod launch;
pub mod log;
pub mod node;
pub mod params;
pub mod rate;
