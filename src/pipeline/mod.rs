//! From poses to distances: the TF buffer, the monitor that runs QLDPA for every monitored pair
//! with warm starts, and the conversion of its results into messages. Shared by the ROS node,
//! the offline bag replay and the query service; no I/O, no clock, no DDS.

pub mod diagnostics;
pub mod gradient;
pub mod markers;
pub mod monitor;
pub mod output;
pub mod query;
pub mod tf_buffer;

pub use gradient::{GradientStatus, JointPositionSource, JointSnapshot, PairGradient};
pub use monitor::{
    EvalTime, JointStateError, Monitor, MonitorSettings, NotComputedReason, PairOutcome, PairReport,
    PairSelectionError, PoseInput, PoseMissingReason, Snapshot,
};
pub use tf_buffer::{LookupError, StampRange, StampedPose, Superseded, TfBuffer, TfRejected, TfUpdate};
