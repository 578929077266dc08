//! This package's own interfaces (`msg/PairDistance.msg`, `msg/PairDistanceArray.msg`,
//! `srv/QueryDistances.srv`) as serde structs. `tests/msg_definitions.rs` parses those files and
//! checks these structs field for field, constants included.

use serde::{Deserialize, Serialize};

use super::standard::{Header, Point, Pose, Vector3};

/// `link_distance_monitor/msg/PairDistance`: one monitored pair at one instant. See the `.msg`
/// file for the meaning of each field; distance, signed distance, points and normal are NaN
/// unless `status` is one of the computed statuses (`SEPARATED` .. `CONTAINED`). For those,
/// `point_b - point_a = signed_distance · normal` with a unit normal.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PairDistance {
    pub body_a: String,
    pub body_b: String,
    pub body_a_is_obstacle: bool,
    pub body_b_is_obstacle: bool,
    pub status: u8,
    pub a_inside_b: bool,
    pub exact: bool,
    pub exit: String,
    pub distance: f64,
    pub signed_distance: f64,
    pub point_a: Point,
    pub point_b: Point,
    pub normal: Vector3,
    pub approximation_error: f64,
    pub pose_age: f64,
    pub polygon_distances: u32,
    pub projections: u32,
    pub swap_iterations: u32,
    pub descent_steps: u32,
    pub warm_started: bool,
    /// Proven lower bound on `distance`: the bounding-sphere bound of a FAR pair, `distance`
    /// itself for the computed statuses, NaN otherwise.
    pub distance_lower_bound: f64,
    pub jacobian_status: u8,
    pub jacobian: Vec<f64>,
    pub distance_rate: f64,
}

impl PairDistance {
    pub const STATUS_SEPARATED: u8 = 0;
    pub const STATUS_TOUCHING: u8 = 1;
    pub const STATUS_OVERLAPPING: u8 = 2;
    pub const STATUS_CONTAINED: u8 = 3;
    pub const STATUS_POSE_MISSING: u8 = 4;
    pub const STATUS_POSE_STALE: u8 = 5;
    pub const STATUS_NOT_COMPUTED: u8 = 6;
    pub const STATUS_FAR: u8 = 7;
    pub const JACOBIAN_NONE: u8 = 0;
    pub const JACOBIAN_SMOOTH: u8 = 1;
    pub const JACOBIAN_FEATURE_SWITCH: u8 = 2;
    pub const JACOBIAN_INEXACT: u8 = 3;
    pub const JACOBIAN_UNAVAILABLE: u8 = 4;

    /// Whether `distance` holds a computed value (statuses `SEPARATED` .. `CONTAINED`).
    pub fn has_distance(&self) -> bool {
        self.status <= Self::STATUS_CONTAINED
    }

    /// The status constant's name in lower case (`separated`, `pose_stale`, ...), or `unknown`.
    pub fn status_name(status: u8) -> &'static str {
        match status {
            Self::STATUS_SEPARATED => "separated",
            Self::STATUS_TOUCHING => "touching",
            Self::STATUS_OVERLAPPING => "overlapping",
            Self::STATUS_CONTAINED => "contained",
            Self::STATUS_POSE_MISSING => "pose_missing",
            Self::STATUS_POSE_STALE => "pose_stale",
            Self::STATUS_NOT_COMPUTED => "not_computed",
            Self::STATUS_FAR => "far",
            _ => "unknown",
        }
    }
}

/// `link_distance_monitor/msg/PairDistanceArray`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PairDistanceArray {
    pub header: Header,
    pub pairs: Vec<PairDistance>,
    pub closest_index: i32,
    pub compute_time: f64,
    pub joint_names: Vec<String>,
    pub joint_positions: Vec<f64>,
    pub joint_velocities: Vec<f64>,
}

/// Request of `link_distance_monitor/srv/QueryDistances`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct QueryDistancesRequest {
    pub pairs_a: Vec<String>,
    pub pairs_b: Vec<String>,
    pub source: u8,
    pub link_names: Vec<String>,
    pub link_poses: Vec<Pose>,
    pub joint_names: Vec<String>,
    pub joint_positions: Vec<f64>,
    pub with_jacobians: bool,
}

impl QueryDistancesRequest {
    pub const SOURCE_CURRENT: u8 = 0;
    pub const SOURCE_LINK_POSES: u8 = 1;
    pub const SOURCE_JOINT_POSITIONS: u8 = 2;
}

/// Response of `link_distance_monitor/srv/QueryDistances`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct QueryDistancesResponse {
    pub success: bool,
    pub message: String,
    pub distances: PairDistanceArray,
}
