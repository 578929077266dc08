//! The query service's logic: a `QueryDistances` request in, a response out, every bad request
//! answered with `success: false` and a message naming what is wrong.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

use crate::msgs::{Pose, QueryDistancesRequest as Req, QueryDistancesResponse as Resp};

use super::monitor::{EvalTime, Monitor};
use super::tf_buffer::QUATERNION_NORM_TOLERANCE;

fn failure(message: String) -> Resp {
    Resp { success: false, message, ..Default::default() }
}

/// A pose of the request as an isometry, or why it is unusable.
pub fn pose_to_isometry(name: &str, p: &Pose) -> Result<Isometry3<f64>, String> {
    let (t, q) = (p.position, p.orientation);
    let all = [t.x, t.y, t.z, q.x, q.y, q.z, q.w];
    if all.iter().any(|v| !v.is_finite()) {
        return Err(format!("link_poses: the pose of {name:?} is not finite: {all:?}"));
    }
    let n2 = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w;
    if (n2 - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
        return Err(format!(
            "link_poses: the orientation of {name:?} is not a unit quaternion (x y z w = {} {} {} {}, squared norm {n2})",
            q.x, q.y, q.z, q.w
        ));
    }
    Ok(Isometry3::from_parts(
        Translation3::new(t.x, t.y, t.z),
        UnitQuaternion::from_quaternion(Quaternion::new(q.w, q.x, q.y, q.z)),
    ))
}

/// Answers one request at time `now`.
pub fn answer(monitor: &Monitor, req: &Req, now: impl Into<EvalTime>) -> Resp {
    let at: EvalTime = now.into();
    let pairs = match monitor.select_pairs(&req.pairs_a, &req.pairs_b) {
        Ok(p) => p,
        Err(e) => return failure(e.to_string()),
    };
    let snapshot = match req.source {
        Req::SOURCE_CURRENT => monitor.query_current(&pairs, at),
        Req::SOURCE_LINK_POSES => {
            if req.link_names.len() != req.link_poses.len() {
                return failure(format!(
                    "link_names has {} entries but link_poses has {}; give one pose per link",
                    req.link_names.len(),
                    req.link_poses.len()
                ));
            }
            let mut poses = Vec::with_capacity(req.link_names.len());
            for (n, p) in req.link_names.iter().zip(&req.link_poses) {
                match pose_to_isometry(n, p) {
                    Ok(iso) => poses.push((n.clone(), iso)),
                    Err(e) => return failure(e),
                }
            }
            monitor.query_link_poses(&pairs, &poses, at)
        }
        Req::SOURCE_JOINT_POSITIONS => {
            if req.joint_names.len() != req.joint_positions.len() {
                return failure(format!(
                    "joint_names has {} entries but joint_positions has {}",
                    req.joint_names.len(),
                    req.joint_positions.len()
                ));
            }
            let q: Vec<(String, f64)> = req.joint_names.iter().cloned().zip(req.joint_positions.iter().copied()).collect();
            match monitor.query_joint_positions(&pairs, &q, at) {
                Ok(s) => s,
                Err(e) => return failure(format!("joint_positions: {e}")),
            }
        }
        other => {
            return failure(format!(
                "unknown source {other}: use 0 (SOURCE_CURRENT), 1 (SOURCE_LINK_POSES) or 2 (SOURCE_JOINT_POSITIONS)"
            ))
        }
    };
    let missing: Vec<String> = snapshot.pairs.iter().filter_map(|r| r.outcome.reason()).collect();
    let message = if missing.is_empty() {
        String::new()
    } else {
        format!("{} of {} pairs without a distance: {}", missing.len(), snapshot.pairs.len(), missing.join("; "))
    };
    Resp { success: true, message, distances: snapshot.to_msg() }
}
