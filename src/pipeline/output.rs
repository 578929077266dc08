//! [`Snapshot`] → `PairDistanceArray`, the one place results become messages, and the wire
//! names of statuses and exits that the diagnostics, the replay summary and its CSV share.

use crate::geometry::{ContactStatus, DepthExit, Exit};
use crate::msgs::{Header, PairDistance, PairDistanceArray, Point, Time, Vector3};
use crate::scene::BodyName;

use super::gradient::GradientStatus;
use super::monitor::{PairOutcome, PairReport, Snapshot};

const NAN_POINT: Point = Point { x: f64::NAN, y: f64::NAN, z: f64::NAN };
const NAN_VECTOR: Vector3 = Vector3 { x: f64::NAN, y: f64::NAN, z: f64::NAN };

fn is_obstacle(n: &BodyName) -> bool {
    matches!(n, BodyName::Obstacle(_))
}

/// The message entry of one pair. Without a computed distance, distance, signed distance, points
/// and normal are NaN and `status` says why (never a silent 0).
pub fn pair_to_msg(r: &PairReport) -> PairDistance {
    let mut m = PairDistance {
        body_a: r.body_a.plain().to_string(),
        body_b: r.body_b.plain().to_string(),
        body_a_is_obstacle: is_obstacle(&r.body_a),
        body_b_is_obstacle: is_obstacle(&r.body_b),
        approximation_error: r.approximation_error,
        pose_age: r.pose_age,
        distance: f64::NAN,
        signed_distance: f64::NAN,
        point_a: NAN_POINT,
        point_b: NAN_POINT,
        normal: NAN_VECTOR,
        distance_rate: f64::NAN,
        ..Default::default()
    };
    if let Some(g) = &r.gradient {
        m.jacobian_status = gradient_code(&g.status);
        m.jacobian = g.row.clone();
        m.distance_rate = g.rate.unwrap_or(f64::NAN);
    }
    match &r.outcome {
        PairOutcome::Computed { result, warm_started } => {
            m.status = status_code(result.status);
            m.a_inside_b = result.status == ContactStatus::ContainedAInB;
            m.exact = result.is_exact();
            m.distance = result.distance;
            m.signed_distance = result.signed_distance;
            m.point_a = Point { x: result.point_a.x, y: result.point_a.y, z: result.point_a.z };
            m.point_b = Point { x: result.point_b.x, y: result.point_b.y, z: result.point_b.z };
            m.normal = Vector3 { x: result.normal.x, y: result.normal.y, z: result.normal.z };
            m.polygon_distances = result.stats.polygon_distances;
            m.projections = result.stats.projections;
            m.swap_iterations = result.stats.swap_iterations;
            m.descent_steps = result.stats.descent_steps;
            m.warm_started = *warm_started;
        }
        PairOutcome::PoseMissing { .. } => m.status = PairDistance::STATUS_POSE_MISSING,
        PairOutcome::PoseStale { .. } | PairOutcome::PoseSuperseded { .. } => {
            m.status = PairDistance::STATUS_POSE_STALE
        }
        PairOutcome::NotComputed { .. } => m.status = PairDistance::STATUS_NOT_COMPUTED,
        PairOutcome::Far { .. } => m.status = PairDistance::STATUS_FAR,
    }
    m.distance_lower_bound = r.distance_lower_bound().unwrap_or(f64::NAN);
    m.exit = r.outcome.exit_name().to_string();
    m
}

/// The wire name of an exit (`global_minimum`, `common_point`, ...).
pub fn exit_name(e: Exit) -> &'static str {
    match e {
        Exit::GlobalMinimum => "global_minimum",
        Exit::CommonPoint => "common_point",
        Exit::Containment => "containment",
        Exit::SwapConverged => "swap_converged",
        Exit::Exhaustive => "exhaustive",
        Exit::IterationLimit => "iteration_limit",
    }
}

/// The wire name of a penetration-depth exit (`polytope_converged`, `candidate_scan`,
/// `iteration_limit`), as serde writes it in `query`'s output.
pub fn depth_exit_name(e: DepthExit) -> &'static str {
    match e {
        DepthExit::PolytopeConverged => "polytope_converged",
        DepthExit::CandidateScan => "candidate_scan",
        DepthExit::IterationLimit => "iteration_limit",
    }
}

/// Wire code of a gradient row's status.
pub fn gradient_code(s: &GradientStatus) -> u8 {
    use crate::msgs::PairDistance as P;
    match s {
        GradientStatus::Smooth => P::JACOBIAN_SMOOTH,
        GradientStatus::FeatureSwitch => P::JACOBIAN_FEATURE_SWITCH,
        GradientStatus::Inexact => P::JACOBIAN_INEXACT,
        GradientStatus::Unavailable { .. } => P::JACOBIAN_UNAVAILABLE,
    }
}

/// Wire status of a computed result.
pub fn status_code(s: ContactStatus) -> u8 {
    use crate::msgs::PairDistance as P;
    match s {
        ContactStatus::Separated => P::STATUS_SEPARATED,
        ContactStatus::Touching => P::STATUS_TOUCHING,
        ContactStatus::Overlapping => P::STATUS_OVERLAPPING,
        ContactStatus::ContainedAInB | ContactStatus::ContainedBInA => P::STATUS_CONTAINED,
    }
}

impl Snapshot {
    /// The `PairDistanceArray` message of this snapshot.
    pub fn to_msg(&self) -> PairDistanceArray {
        self.array(self.pairs.iter().map(pair_to_msg).collect(), self.closest)
    }

    /// The array of `pairs` (this snapshot's, all or some) with `closest` indexing them.
    fn array(&self, pairs: Vec<PairDistance>, closest: Option<usize>) -> PairDistanceArray {
        PairDistanceArray {
            header: Header { stamp: Time::from_nanos(self.stamp_ns), frame_id: self.frame_id.clone() },
            pairs,
            closest_index: closest.map_or(-1, |i| i as i32),
            compute_time: self.compute_time.as_secs_f64(),
            joint_names: self.joints.as_ref().map(|j| j.names.clone()).unwrap_or_default(),
            joint_positions: self.joints.as_ref().map(|j| j.positions.clone()).unwrap_or_default(),
            joint_velocities: self.joints.as_ref().map(|j| j.velocities.clone()).unwrap_or_default(),
        }
    }

    /// The message of this snapshot with the node's `publish_threshold` applied: `+inf`
    /// publishes every pair; any other value leaves out the computed pairs whose signed
    /// distance is at or above it, and the FAR pairs. Pairs without a distance for another
    /// reason (pose missing, stale, not computed) are always kept: their status is news.
    /// `closest_index` indexes the pairs published.
    pub fn to_msg_below(&self, publish_threshold: f64) -> PairDistanceArray {
        if publish_threshold == f64::INFINITY {
            return self.to_msg();
        }
        let kept: Vec<usize> =
            (0..self.pairs.len()).filter(|&k| is_published(&self.pairs[k], publish_threshold)).collect();
        let closest = self.closest.and_then(|c| kept.iter().position(|&k| k == c));
        self.array(kept.iter().map(|&k| pair_to_msg(&self.pairs[k])).collect(), closest)
    }
}

/// Why an absent pair under `publish_threshold` may still be closer than it: the pairs whose
/// `max_distance` is below it (a FAR pair is left out with a bound that may be below the
/// threshold). `None` when every absent pair is at least `publish_threshold` away.
pub fn publish_threshold_caveat(scene: &crate::scene::Scene, publish_threshold: f64) -> Option<String> {
    if publish_threshold == f64::INFINITY {
        return None;
    }
    let below: Vec<f64> =
        scene.pairs().iter().filter_map(|p| p.thresholds.max_distance).filter(|&m| m < publish_threshold).collect();
    let lowest = below.iter().copied().reduce(f64::min)?;
    Some(format!(
        "publish_threshold {publish_threshold} m is above the max_distance of {} pairs (lowest {lowest} m): such a pair \
         FAR is left out of the distances topic although it may be closer than {publish_threshold} m; set max_distance \
         at or above publish_threshold where absence must mean \"at least publish_threshold\" (docs/thresholds.md)",
        below.len()
    ))
}

/// Whether a pair is published under `publish_threshold` (see [`Snapshot::to_msg_below`]).
pub fn is_published(r: &PairReport, publish_threshold: f64) -> bool {
    match &r.outcome {
        _ if publish_threshold == f64::INFINITY => true,
        PairOutcome::Computed { result, .. } => result.signed_distance < publish_threshold,
        PairOutcome::Far { .. } => false,
        _ => true,
    }
}

impl PairOutcome {
    /// The `exit` of this pair's message: the algorithm's exit when computed, else why not
    /// (`pose_missing`, `pose_stale`, `pose_superseded`, `not_computed`).
    pub fn exit_name(&self) -> &'static str {
        match self {
            PairOutcome::Computed { result, .. } => exit_name(result.exit),
            PairOutcome::PoseMissing { .. } => "pose_missing",
            PairOutcome::PoseStale { .. } => "pose_stale",
            PairOutcome::NotComputed { .. } => "not_computed",
            PairOutcome::PoseSuperseded { .. } => "pose_superseded",
            PairOutcome::Far { .. } => "far",
        }
    }

    /// A one-line reason for a pair without a distance (for logs and diagnostics).
    pub fn reason(&self) -> Option<String> {
        match self {
            PairOutcome::Computed { .. } => None,
            PairOutcome::PoseMissing { frame, reason } => Some(format!("no pose for frame {frame:?}: {reason}")),
            PairOutcome::PoseStale { frame, age } if *age < 0.0 => Some(format!(
                "pose of frame {frame:?} is stamped {:.3} s ahead of the clock: its age cannot be told (clock skew or a wrong stamp)",
                -age
            )),
            PairOutcome::PoseStale { frame, age } => Some(format!("pose of frame {frame:?} is {age:.3} s old")),
            PairOutcome::NotComputed { reason } => Some(reason.to_string()),
            PairOutcome::PoseSuperseded { frame, reason } => Some(format!(
                "pose of frame {frame:?} is superseded: its newest transform was refused ({reason}), so the pose held is not where it is"
            )),
            PairOutcome::Far { lower_bound } => {
                Some(format!("beyond max_distance: the hulls are at least {lower_bound:.4} m apart (not computed exactly)"))
            }
        }
    }
}
