//! The hull builder's errors, and how a failed body check becomes one.

use crate::geometry::polyhedron::TopologyError;

use super::input::Work;

/// Why a convex hull could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HullError {
    #[error("cannot build the convex hull of an empty point set")]
    Empty,
    #[error("point {index} has a non-finite coordinate {coordinate:?}")]
    NonFinite { index: usize, coordinate: [f64; 3] },
    #[error("{count} points given; at most {max} are supported")]
    TooManyPoints { count: usize, max: usize },
    /// The hull exists but cannot be represented: the face normals of a
    /// [`ConvexPolyhedron`](crate::geometry::ConvexPolyhedron) (Newell's method, in f64) overflow
    /// or underflow at this scale (roughly beyond 1e75 or below 1e-75 for flat and solid bodies).
    #[error("coordinates of magnitude {magnitude:e} (extent {extent:e}) are out of the representable range")]
    OutOfRange { magnitude: f64, extent: f64 },
    /// Internal failure of the topology checks. Should never happen.
    #[error("internal hull failure: {0}")]
    Topology(#[from] TopologyError),
    /// Internal inconsistency of the hull construction. Should never happen.
    #[error("internal hull failure: {0}")]
    Internal(&'static str),
}

/// Maps a failure of a flat or solid body to an error: out-of-range magnitudes explain
/// degenerate normals (Newell's products overflow or underflow); anything else is internal.
pub(super) fn body_error(work: &Work, err: TopologyError) -> HullError {
    let extreme = work.magnitude > 1e70 || work.magnitude.max(work.extent) < 1e-70;
    if extreme {
        HullError::OutOfRange { magnitude: work.magnitude, extent: work.extent }
    } else {
        HullError::Topology(err)
    }
}
