//! What a distance query returns: distance, witness points, normal, status, the exit that ended
//! the query, and per-query statistics. Shared by QLDPA, the swap algorithm and the oracle.

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use super::polyhedron::{FaceId, Feature};

/// How two bodies relate. Every status except `Separated` has distance 0 (or, for `Touching`, a
/// distance at rounding level). For every status `point_b - point_a = signed_distance · normal`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactStatus {
    /// Positive distance; `normal` points from A's witness point to B's.
    Separated,
    /// The boundaries meet (distance 0 to rounding) and a plane separates the bodies; `normal` is
    /// that plane's normal, from A to B.
    Touching,
    /// The interiors intersect; distance 0, `signed_distance` is minus the penetration depth,
    /// `normal` the unit direction (from A to B) that separates them fastest: translating B by
    /// `depth · normal` separates the bodies; the witness points are the deepest points.
    Overlapping,
    /// Body A lies inside body B; the depth is that of the translation taking A out of B (as for
    /// `Overlapping`).
    ContainedAInB,
    /// Body B lies inside body A.
    ContainedBInA,
}

impl ContactStatus {
    /// Whether the interiors intersect (overlap or containment): the statuses with a penetration
    /// depth.
    pub fn penetrates(self) -> bool {
        matches!(self, ContactStatus::Overlapping | ContactStatus::ContainedAInB | ContactStatus::ContainedBInA)
    }

    /// The name used on the wire (JSON, messages): `separated`, `touching`, `overlapping`, `contained`.
    pub fn wire_name(self) -> &'static str {
        match self {
            ContactStatus::Separated => "separated",
            ContactStatus::Touching => "touching",
            ContactStatus::Overlapping => "overlapping",
            ContactStatus::ContainedAInB | ContactStatus::ContainedBInA => "contained",
        }
    }
}

/// Which branch ended a query. Every loop that iterates to convergence is bounded and names its exit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Exit {
    /// QLDPA: a reciprocally visible face pair with no improving neighbour (Theorem 1, the
    /// sufficient condition of global minimum). Exact.
    GlobalMinimum,
    /// A common point of the two bodies was found (faces crossing or touching, or a vertex of one
    /// body inside the other); the status was then decided exactly. Exact.
    CommonPoint,
    /// The face pairs are all apart but one body lies inside the other. Exact.
    Containment,
    /// The swap algorithm's criterion `|a - ap| < EPS` ended the query: the distance is an upper
    /// bound accurate to about EPS, not exact.
    SwapConverged,
    /// The exhaustive face-pair method (Red's) ended the query. Exact.
    Exhaustive,
    /// A descent or projection loop reached its bound; the distance is an upper bound only.
    IterationLimit,
}

impl Exit {
    /// Whether the distance is exact to floating-point accuracy by construction.
    pub fn is_exact(self) -> bool {
        matches!(self, Exit::GlobalMinimum | Exit::CommonPoint | Exit::Containment | Exit::Exhaustive)
    }
}

/// Which branch ended a penetration-depth computation (see `penetration.rs`). Bounded, like
/// every loop here.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DepthExit {
    /// The expanding inner polytope of `A - B` met the support plane of its nearest facet: the
    /// depth lies between that facet's offset and the support overlap, which agree to rounding.
    /// Exact.
    PolytopeConverged,
    /// Every candidate direction (face normals of both bodies, edge-pair normals whose Gauss arcs
    /// cross) was evaluated: the least support overlap is the depth. Exact.
    CandidateScan,
    /// The polytope expansion reached its bound (or rounding broke its surface) and the candidate
    /// scan was beyond its budget: `upper` is a translation that separates, `lower` a proven lower
    /// bound; the depth is not exact.
    IterationLimit,
}

impl DepthExit {
    /// Whether the depth is exact to floating-point accuracy.
    pub fn is_exact(self) -> bool {
        matches!(self, DepthExit::PolytopeConverged | DepthExit::CandidateScan)
    }
}

/// The certificate of a penetration depth `p`: `lower <= p <= upper`, both proven.
/// `upper = h_A(n) + h_B(-n)` is the support overlap along the reported normal `n` (translating B
/// by `upper · n` separates the bodies); `lower` is the distance from the origin to the nearest
/// facet of an inner polytope of `A - B` (vertices are differences of vertices of A and B, a closed
/// surface around the origin), or the least support overlap over every candidate direction.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DepthBounds {
    pub lower: f64,
    pub upper: f64,
    pub exit: DepthExit,
    /// Support queries of `A - B` evaluated.
    pub supports: u32,
}

/// Work done by one query.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct QueryStats {
    /// Polygon–polygon distances evaluated (the paper's NDP).
    pub polygon_distances: u32,
    /// Point-to-polyhedron projections (LSABF calls).
    pub projections: u32,
    /// Swap-algorithm iterations (each is two projections).
    pub swap_iterations: u32,
    /// Accepted descent moves between face pairs.
    pub descent_steps: u32,
    /// Hill-climbing and local-search steps inside projections and support queries.
    pub walk_steps: u32,
}

/// Result of a distance query between bodies A and B. Points and normal are in the world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DistanceResult {
    /// Euclidean distance (0 for overlapping and contained bodies).
    pub distance: f64,
    /// `distance` when separated or touching; minus the penetration depth when the interiors
    /// intersect (overlap, containment). Always `point_b - point_a = signed_distance · normal`.
    pub signed_distance: f64,
    /// Witness point on A (world frame); the deepest point of A in B when they overlap.
    pub point_a: Point3<f64>,
    /// Witness point on B (world frame); the deepest point of B in A when they overlap.
    pub point_b: Point3<f64>,
    /// Unit normal from A to B (world frame), for every status: the separating direction when
    /// apart or touching, the direction that pushes B out of A fastest when they overlap.
    pub normal: Vector3<f64>,
    pub status: ContactStatus,
    pub exit: Exit,
    /// Face of A containing `point_a` and face of B containing `point_b` (for warm starts).
    pub face_a: FaceId,
    pub face_b: FaceId,
    /// The lowest-dimensional feature of A / B containing the witness point.
    pub feature_a: Feature,
    pub feature_b: Feature,
    /// The penetration depth's certificate (overlap and containment only).
    pub depth: Option<DepthBounds>,
    /// Where the next depth computation of this pair should start (overlaps only).
    pub depth_seed: Option<DepthSeed>,
    pub stats: QueryStats,
}

impl DistanceResult {
    /// Whether the signed distance is exact to floating-point accuracy (see [`Exit::is_exact`]
    /// and [`DepthExit::is_exact`]).
    pub fn is_exact(&self) -> bool {
        self.exit.is_exact() && self.depth.is_none_or(|d| d.exit.is_exact())
    }

    /// The penetration depth (0 unless the interiors intersect).
    pub fn penetration_depth(&self) -> f64 {
        (-self.signed_distance).max(0.0)
    }
}

/// Parameters of QLDPA and of the swap algorithm.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct QueryParams {
    /// Convergence threshold of the swap-algorithm steps, `|a - ap| < eps` (absolute, in the
    /// bodies' length unit; never below the pair's rounding tolerance, since steps below that
    /// are rounding noise and would otherwise run to the iteration limit on large bodies).
    /// QLDPA only falls back on it after a WVD pair; its result is then marked
    /// [`Exit::SwapConverged`].
    pub eps: f64,
    /// Relaxation parameter of the swap step `a <- t a + (1 - t) ap`; the paper found 0 best.
    pub t: f64,
    /// Bound on descent moves (each strictly lowers the face-pair distance, so the true bound is
    /// the number of face pairs; this is a safety net).
    pub max_descent_steps: u32,
    /// Bound on swap iterations.
    pub max_swap_iterations: u32,
    /// Scan only the neighbour faces that contain the current witness points (see the notes on
    /// Theorem 1); `false` scans all of `N(A)` and `N(B)` as the paper does.
    pub prune_neighbors: bool,
    /// Before scanning neighbours, try to prove the current pair optimal from the supports of its
    /// witness features (a local separating-slab check, see `qldpa.rs`); `false` runs the descent
    /// exactly as the paper does.
    pub slab_proof: bool,
    /// Start from the faces of `p = π_A(v0)` and `π_B(p)` (one swap step after the paper's start)
    /// instead of the faces at `v0`; `false` is the paper's start strategy.
    pub polish_start: bool,
}

impl QueryParams {
    /// The paper's QLDPA: its start strategy, full neighbour scans, no local slab proof.
    pub fn paper() -> Self {
        QueryParams { prune_neighbors: false, slab_proof: false, polish_start: false, ..QueryParams::default() }
    }
}

impl Default for QueryParams {
    fn default() -> Self {
        QueryParams {
            eps: 1e-12,
            t: 0.0,
            max_descent_steps: 100_000,
            max_swap_iterations: 10_000,
            prune_neighbors: true,
            slab_proof: true,
            polish_start: true,
        }
    }
}

/// Capacity of [`DepthSeed`]: vertex pairs kept from one depth computation for the next.
pub const DEPTH_SEED_PAIRS: usize = 48;

/// Capacity of [`DepthSeed`]'s surface: a closed triangulated surface on `DEPTH_SEED_PAIRS`
/// vertices has at most `2 V - 4` facets.
pub const DEPTH_SEED_FACETS: usize = 2 * DEPTH_SEED_PAIRS - 4;

/// What the previous penetration-depth computation of a pair leaves for the next: its inner
/// polytope of `A - B`, as vertex pairs `(vertex of A, vertex of B)` and, when it fits, the surface
/// on them (facets and their neighbours). The next computation re-evaluates the surface at the new
/// pose and usually proves the depth with one support query (see `penetration/polytope.rs`); a
/// polytope too large to keep leaves the vertex pairs of its facets nearest the origin.
///
/// It is kept by value (about 1 KB) so that results and warm starts stay `Copy` and a warm start
/// allocates nothing; a copy costs tens of nanoseconds against microseconds per query.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DepthSeed {
    pub(crate) pairs: [[u32; 2]; DEPTH_SEED_PAIRS],
    pub(crate) len: u8,
    /// Per facet: three vertex indices into `pairs` (counter-clockwise from outside), then the
    /// facets across the edges `v0 v1`, `v1 v2`, `v2 v0`.
    pub(crate) facets: [[u8; 6]; DEPTH_SEED_FACETS],
    /// Facets stored (0: vertex pairs only).
    pub(crate) num_facets: u8,
}

impl Default for DepthSeed {
    fn default() -> Self {
        DepthSeed { pairs: [[0; 2]; DEPTH_SEED_PAIRS], len: 0, facets: [[0; 6]; DEPTH_SEED_FACETS], num_facets: 0 }
    }
}

impl DepthSeed {
    /// The stored vertex pairs.
    pub fn pairs(&self) -> &[[u32; 2]] {
        &self.pairs[..(self.len as usize).min(DEPTH_SEED_PAIRS)]
    }

    /// The stored surface (empty when only pairs were kept).
    pub(crate) fn facets(&self) -> &[[u8; 6]] {
        &self.facets[..(self.num_facets as usize).min(DEPTH_SEED_FACETS)]
    }
}

/// Face pair to start from: the previous result's faces (the paper's "with initialization"), and
/// for overlapping pairs the previous inner polytope (see [`DepthSeed`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WarmStart {
    pub face_a: FaceId,
    pub face_b: FaceId,
    pub depth_seed: Option<DepthSeed>,
}

impl WarmStart {
    /// A warm start from a face pair alone.
    pub fn faces(face_a: FaceId, face_b: FaceId) -> Self {
        WarmStart { face_a, face_b, depth_seed: None }
    }
}

impl From<&DistanceResult> for WarmStart {
    fn from(r: &DistanceResult) -> Self {
        WarmStart { face_a: r.face_a, face_b: r.face_b, depth_seed: r.depth_seed }
    }
}
