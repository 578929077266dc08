//! Gradient rows of computed pairs: `J_d = n^T (J_b(p_b) - J_a(p_a))`, how the signed distance
//! changes with each independent joint, with a status that says when the row is a true gradient.
//!
//! Why the formula holds: for convex bodies apart, the distance is `n · (p_b - p_a)` at the
//! witness points, and moving the bodies rigidly changes it, to first order, by
//! `n · (v_b(p_b) - v_a(p_a))` (the witness points' own sliding is perpendicular to `n` or
//! along faces that stay supporting, so it does not count: the envelope theorem). With the
//! hulls overlapping, the signed distance is minus the penetration depth, the shortest
//! translation of B along `n` that separates them, and the same argument applies to its deepest
//! points. It can fail where the witness points are not unique: two parallel faces, a face and a
//! parallel edge, two parallel edges. There the distance is only directionally differentiable
//! (Danskin: its derivative is the least row over the witness set, which depends on the
//! direction of motion) unless the row is the same at every witness pair: a box edge parallel
//! to a face stays parallel under a joint turning about that edge's direction, so its row is
//! still a gradient; two parallel faces turned about an axis in their plane are not. A row that
//! differs over the witness set is what a controller must not be handed as a gradient without
//! being told ([`GradientStatus::FeatureSwitch`]).

use nalgebra::{Isometry3, Vector3};

use crate::geometry::{ConvexPolyhedron, DistanceResult};

/// What a gradient row is.
#[derive(Clone, Debug, PartialEq)]
pub enum GradientStatus {
    /// The signed distance is differentiable here and the row is its gradient in the joints.
    Smooth,
    /// The witness points are not unique (parallel supporting features within
    /// [`SUPPORT_TOLERANCE_M`]) and the row differs between them: the signed distance is not
    /// differentiable in the joints here; the row is the derivative for the reported witness
    /// points, one of its one-sided derivatives.
    FeatureSwitch,
    /// The distance is not exact (an iteration bound was hit): the row is of the reported
    /// points, not of the true witness points.
    Inexact,
    /// The row could not be formed (a link pose on the chain missing, no kinematics).
    Unavailable { reason: String },
}

impl GradientStatus {
    /// The name used in CSV, JSON and logs.
    pub fn name(&self) -> &'static str {
        match self {
            GradientStatus::Smooth => "smooth",
            GradientStatus::FeatureSwitch => "feature_switch",
            GradientStatus::Inexact => "inexact",
            GradientStatus::Unavailable { .. } => "unavailable",
        }
    }
}

/// The gradient of one computed pair.
#[derive(Clone, Debug, PartialEq)]
pub struct PairGradient {
    pub status: GradientStatus,
    /// `d signed_distance / d q_j` per independent joint (metres per radian or per metre), in
    /// the order of [`JointSnapshot::names`]; empty when [`GradientStatus::Unavailable`].
    pub row: Vec<f64>,
    /// `d signed_distance / dt = row · q_dot` (m/s) when every joint velocity the row depends
    /// on is known.
    pub rate: Option<f64>,
}

/// Where a snapshot's joint positions come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointPositionSource {
    /// `/joint_states` (joint-state input).
    JointStates,
    /// Read off the link poses the distances were computed from (TF input, or given link poses).
    LinkPoses,
    /// Given in a query.
    Given,
}

impl JointPositionSource {
    pub fn name(self) -> &'static str {
        match self {
            JointPositionSource::JointStates => "joint_states",
            JointPositionSource::LinkPoses => "link_poses",
            JointPositionSource::Given => "given",
        }
    }
}

/// The joints the gradient rows of a snapshot are over, and where the robot was.
#[derive(Clone, Debug, PartialEq)]
pub struct JointSnapshot {
    /// The robot's independent joints (mimic joints folded into their sources).
    pub names: Vec<String>,
    /// Position of each at the poses used (NaN where it could not be told).
    pub positions: Vec<f64>,
    pub position_source: JointPositionSource,
    /// Velocity of each from the newest `/joint_states` (NaN where it gave none); empty when no
    /// velocity is known at all.
    pub velocities: Vec<f64>,
}

/// Two vertices whose supports along a direction differ by less than this (metres) count as
/// one supporting feature. Rounding of the hull vertices and poses is ~1e-15 m; a robot's
/// boxes and cylinders placed parallel by design are degenerate to that level.
pub const SUPPORT_TOLERANCE_M: f64 = 1e-9;

/// The vertices (fixed frame) of `hull` at `pose` whose support along `dir` is within
/// [`SUPPORT_TOLERANCE_M`] of the maximum; at most 3 are returned (enough to tell a vertex, an
/// edge and a face apart).
///
/// The support vertex is found by hill climbing, and the others by a walk over the edges from
/// it: the vertices of a convex polytope above any level of a linear function are connected in
/// its edge graph, so the walk finds them without a scan of every vertex.
fn supporting_vertices(hull: &ConvexPolyhedron, pose: &Isometry3<f64>, dir: &Vector3<f64>) -> Vec<Vector3<f64>> {
    let local = pose.rotation.inverse() * dir;
    let (top, _) = hull.support_vertex(&local);
    let max = local.dot(&hull.vertex(top).coords);
    let mut found = vec![top];
    let mut stack = vec![top];
    'walk: while let Some(v) = stack.pop() {
        for &u in hull.vertex_neighbors(v) {
            if found.len() == 3 {
                break 'walk;
            }
            if !found.contains(&u) && local.dot(&hull.vertex(u).coords) >= max - SUPPORT_TOLERANCE_M {
                found.push(u);
                stack.push(u);
            }
        }
    }
    found.into_iter().map(|v| pose.rotation * hull.vertex(v).coords).collect()
}

/// The directions (unit vectors, fixed frame) along which the witness points of `result` can
/// slide and stay witness points: none when they are unique (one side supports with a single
/// vertex, or both with non-parallel edges), the common edge direction for an edge against a
/// face or a parallel edge, two directions spanning the contact plane for two faces.
pub fn witness_directions(
    hull_a: &ConvexPolyhedron,
    pose_a: &Isometry3<f64>,
    hull_b: &ConvexPolyhedron,
    pose_b: &Isometry3<f64>,
    result: &DistanceResult,
) -> Vec<Vector3<f64>> {
    let n = result.normal;
    let sa = supporting_vertices(hull_a, pose_a, &n);
    let sb = supporting_vertices(hull_b, pose_b, &-n);
    let edge = |s: &[Vector3<f64>]| (s[1] - s[0]).try_normalize(0.0);
    match (sa.len(), sb.len()) {
        (0 | 1, _) | (_, 0 | 1) => Vec::new(),
        (2, 2) => match (edge(&sa), edge(&sb)) {
            (Some(ea), Some(eb)) if ea.cross(&eb).norm() <= SUPPORT_TOLERANCE_M => vec![ea],
            _ => Vec::new(),
        },
        (2, _) => edge(&sa).into_iter().collect(),
        (_, 2) => edge(&sb).into_iter().collect(),
        _ => {
            // Two faces, both perpendicular to n: the contact plane.
            let u = n.cross(&Vector3::x()).try_normalize(1e-6).unwrap_or_else(|| n.cross(&Vector3::y()).normalize());
            vec![u, n.cross(&u)]
        }
    }
}

/// Whether the row is the same at every witness pair: the witness points slide along
/// `directions`, and a revolute joint's entry `n · (ω × (p - o))` changes along `u` by
/// `ω · (u × n)`, so the row is constant over the witness set (and the signed distance
/// differentiable in the joints, by Danskin's theorem) when `(ω_b - ω_a) · (u × n)` vanishes
/// for every joint and direction. A body that does not move with the joints has `ω = 0`.
pub fn row_is_smooth(
    directions: &[Vector3<f64>],
    omega_a: Option<&[Vector3<f64>]>,
    omega_b: Option<&[Vector3<f64>]>,
    normal: &Vector3<f64>,
    joints: usize,
) -> bool {
    let zero = Vector3::zeros();
    directions.iter().all(|u| {
        let w = u.cross(normal);
        (0..joints).all(|j| {
            let wa = omega_a.map_or(&zero, |o| &o[j]);
            let wb = omega_b.map_or(&zero, |o| &o[j]);
            ((wb - wa).dot(&w)).abs() <= ANGULAR_TOLERANCE
        })
    })
}

/// `(ω_b - ω_a) · (u × n)` below this (metres per radian per metre of sliding) counts as zero:
/// the axes are unit vectors and their rounding is ~1e-16.
pub const ANGULAR_TOLERANCE: f64 = 1e-9;

/// The status of a row computed for `result` (`smooth`: see [`row_is_smooth`]).
pub fn row_status(result: &DistanceResult, smooth: bool) -> GradientStatus {
    if !result.is_exact() {
        GradientStatus::Inexact
    } else if smooth {
        GradientStatus::Smooth
    } else {
        GradientStatus::FeatureSwitch
    }
}

/// `row · velocities`, or `None` when a velocity the row depends on (a non-zero entry) is not
/// known.
pub fn distance_rate(row: &[f64], velocities: &[f64]) -> Option<f64> {
    if velocities.len() != row.len() {
        return None;
    }
    let mut rate = 0.0;
    for (r, v) in row.iter().zip(velocities) {
        if *r != 0.0 {
            if !v.is_finite() {
                return None;
            }
            rate += r * v;
        }
    }
    Some(rate)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::convex_hull;
    use crate::geometry::shapes::parallelepiped;
    use nalgebra::{Point3, UnitQuaternion};

    /// The vertices within the tolerance of the maximum, by a scan of all of them.
    fn by_scan(hull: &ConvexPolyhedron, pose: &Isometry3<f64>, dir: &Vector3<f64>) -> usize {
        let local = pose.rotation.inverse() * dir;
        let max = hull.vertices().iter().map(|v| local.dot(&v.coords)).fold(f64::NEG_INFINITY, f64::max);
        hull.vertices().iter().filter(|v| local.dot(&v.coords) >= max - SUPPORT_TOLERANCE_M).count().min(3)
    }

    #[test]
    fn the_walk_finds_the_supporting_vertices_a_scan_finds() {
        let mut seed = 7u64;
        let mut rnd = move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let cloud: Vec<Point3<f64>> = (0..200).map(|_| Point3::new(rnd(), rnd(), rnd())).collect();
        let bodies = [parallelepiped(0.3, 0.2, 0.1), convex_hull(&cloud).unwrap()];
        let mut ties = 0;
        for body in &bodies {
            for k in 0..500 {
                let pose = Isometry3::from_parts(
                    Default::default(),
                    UnitQuaternion::from_euler_angles(0.3 * rnd(), 0.3 * rnd(), 0.3 * rnd()),
                );
                // Face normals of the box (ties of 4 and 2 vertices) and random directions.
                let dir = if k % 2 == 0 {
                    pose.rotation
                        * [Vector3::x(), Vector3::y(), -Vector3::z(), (Vector3::x() + Vector3::y()).normalize()][k % 4]
                } else {
                    Vector3::new(rnd(), rnd(), rnd()).normalize()
                };
                let walked = supporting_vertices(body, &pose, &dir).len();
                assert_eq!(walked, by_scan(body, &pose, &dir), "direction {dir:?}");
                ties += usize::from(walked > 1);
            }
        }
        assert!(ties > 200, "{ties} directions with a tie");
    }
}
