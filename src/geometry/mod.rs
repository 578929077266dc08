//! Pure geometry: convex polyhedra with face topology, hulls, and exact distance queries.
//! No I/O, no async, no ROS types.
//!
//! Frames: every body is stored in its own local frame; queries take each body's pose (local to
//! world, [`nalgebra::Isometry3`]) and compute in A's local frame; results are in the world frame.

pub mod bounds;
pub mod certificate;
pub(crate) mod contact;
pub mod exhaustive;
pub mod hull;
pub(crate) mod numerics;
pub(crate) mod pair;
pub mod penetration;
pub mod polygon;
pub mod polyhedron;
pub mod projection;
pub mod qldpa;
pub mod result;
pub mod shapes;
pub mod swap;

pub use bounds::BoundingSphere;
pub use certificate::{certify, Certificate};
pub use exhaustive::exhaustive_distance;
pub use hull::{convex_hull, HullError};
pub use polyhedron::{BodyKind, ConvexPolyhedron, FaceId, Feature, Plane, TopologyError, VertexId};
pub use projection::{project_point, Projection};
pub use qldpa::qldpa_distance;
pub use result::{
    ContactStatus, DepthBounds, DepthExit, DepthSeed, DistanceResult, Exit, QueryParams, QueryStats, WarmStart,
};
pub use swap::swap_distance;

use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

/// Which distance algorithm to run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// QLDPA (exact; the default).
    #[default]
    Qldpa,
    /// The swap algorithm alone (approximate to EPS).
    Sa,
    /// All face pairs (exact, O(F_A · F_B)).
    Exhaustive,
}

/// Distance between `a` at `pose_a` and `b` at `pose_b` (local-to-world poses) with `method`.
pub fn distance(
    a: &ConvexPolyhedron,
    pose_a: &Isometry3<f64>,
    b: &ConvexPolyhedron,
    pose_b: &Isometry3<f64>,
    method: Method,
    params: &QueryParams,
    warm: Option<WarmStart>,
) -> DistanceResult {
    match method {
        Method::Qldpa => qldpa_distance(a, pose_a, b, pose_b, params, warm),
        Method::Sa => swap_distance(a, pose_a, b, pose_b, params),
        Method::Exhaustive => exhaustive_distance(a, pose_a, b, pose_b),
    }
}
