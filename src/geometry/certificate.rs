//! Optimality certificate of a distance result, checked independently of how it was computed.
//!
//! For a separated result with witness points `a`, `b` and `u = (b - a) / |b - a|`:
//! `|a - b|` is an upper bound on the distance (both points must lie on their bodies), and the
//! slab between the planes `u · x = max_A u · x` and `u · x = min_B u · x` gives a lower bound
//! `min_B u · x - max_A u · x` (support queries). The result is certified when the two bounds agree
//! to rounding. For distance-0 results the certificate is a common point (checked to lie in both)
//! and, for touching, the separating plane through it. For overlapping and nested bodies the bounds
//! are on the signed distance `-p`: the support overlap along the normal bounds the depth `p` from
//! above, the least overlap over every candidate direction from below (see `certify_depth`).

use nalgebra::{Isometry3, Point3, Vector3};
use serde::Serialize;

use super::contact::{frame_support_a, frame_support_b};
use super::pair::PairFrame;
use super::penetration;
use super::polyhedron::{BodyKind, ConvexPolyhedron, ROUNDING_FACTOR};
use super::projection::contains_point;
use super::result::{ContactStatus, DistanceResult, QueryStats};

/// Multiple of the pair's rounding tolerance allowed between the bounds.
pub const CERTIFICATE_SLACK: f64 = 64.0;

/// Outcome of [`certify`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Certificate {
    /// Every check passed.
    pub holds: bool,
    /// Proven upper bound on the signed distance (`|a - b|` when apart; minus the proven lower
    /// bound on the depth when the bodies overlap).
    pub upper: f64,
    /// Proven lower bound on the signed distance (the separating slab when apart; minus the
    /// support overlap along the normal when they overlap).
    pub lower: f64,
    /// What failed, if anything.
    pub failure: Option<String>,
}

/// Checks `result` for bodies `a` at `pose_a` and `b` at `pose_b`.
pub fn certify(
    a: &ConvexPolyhedron,
    pose_a: &Isometry3<f64>,
    b: &ConvexPolyhedron,
    pose_b: &Isometry3<f64>,
    result: &DistanceResult,
) -> Certificate {
    let frame = PairFrame::new(a, pose_a, b, pose_b);
    // World-frame witness points carry rounding of the world coordinates' magnitude (a body at
    // 1e6 has points accurate to ~1e-10), on top of the pair's own tolerance.
    let world = result.point_a.coords.amax().max(result.point_b.coords.amax())
        + pose_a.translation.vector.amax()
        + pose_b.translation.vector.amax();
    let tol = CERTIFICATE_SLACK * (frame.tol() + ROUNDING_FACTOR * world);
    let mut stats = QueryStats::default();
    let inv = pose_a.inverse();
    let pa = inv * result.point_a;
    let pb = inv * result.point_b;
    let fail = |upper: f64, lower: f64, why: String| Certificate { holds: false, upper, lower, failure: Some(why) };

    if !(result.distance.is_finite() && result.distance >= 0.0) {
        return fail(f64::NAN, f64::NAN, format!("distance {} is not a finite non-negative number", result.distance));
    }
    if !on_body(a, &pa, tol) {
        return fail(f64::NAN, f64::NAN, "witness point A does not lie on body A".into());
    }
    if !on_body(b, &frame.to_b(&pb), tol) {
        return fail(f64::NAN, f64::NAN, "witness point B does not lie on body B".into());
    }
    let upper = (pb - pa).norm();
    if !result.status.penetrates() && (upper - result.distance).abs() > tol {
        return fail(upper, 0.0, format!("distance {} differs from |a - b| = {}", result.distance, upper));
    }
    match result.status {
        ContactStatus::Overlapping | ContactStatus::ContainedAInB | ContactStatus::ContainedBInA => {
            if upper > tol && result.distance != 0.0 {
                return fail(upper, 0.0, "a penetrating status with a positive distance".into());
            }
            if result.status == ContactStatus::ContainedBInA {
                if let Some(v) = b.vertices().iter().find(|v| !contains_point(a, &frame.to_a(v), None, tol).0) {
                    return fail(0.0, 0.0, format!("status says B inside A, but B's vertex {:?} is outside A", v));
                }
            }
            if result.status == ContactStatus::ContainedAInB {
                if let Some(v) = a.vertices().iter().find(|v| !contains_point(b, &frame.to_b(v), None, tol).0) {
                    return fail(0.0, 0.0, format!("status says A inside B, but A's vertex {:?} is outside B", v));
                }
            }
            certify_depth(&frame, result, &pa, &pb, inv.rotation * result.normal, tol, &mut stats)
        }
        ContactStatus::Separated | ContactStatus::Touching => {
            let u = inv.rotation * result.normal;
            if (u.norm() - 1.0).abs() > 1e-9 {
                return fail(upper, 0.0, format!("normal {:?} is not a unit vector", result.normal));
            }
            if result.status == ContactStatus::Separated {
                // Compare vectors, not directions: at tiny distances the direction of b - a
                // recomputed from world points is dominated by their rounding.
                if upper <= 0.0 || ((pb - pa) - u * result.distance).norm() > tol {
                    return fail(upper, 0.0, "normal does not point from A's witness to B's".into());
                }
            }
            let lower = -frame_support_b(&frame, &(-u), &mut stats) - frame_support_a(&frame, &u, &mut stats);
            if upper - lower > tol {
                return fail(
                    upper,
                    lower,
                    format!("not optimal: |a - b| = {upper:e} but the slab along the normal only proves {lower:e}"),
                );
            }
            Certificate { holds: true, upper, lower, failure: None }
        }
    }
}

/// The certificate of a penetration depth `p = -signed_distance` along the unit normal `n` (A
/// frame): the rule `b - a = -p n`; the upper bound `h_A(n) + h_B(-n)` (translating B by it along
/// `n` separates the bodies), which must equal `p`; and a lower bound from every candidate
/// direction of `A - B` (the candidate scan, an exact method independent of the inner polytope
/// that produced most results), or for bodies beyond the scan's budget the result's own proven
/// lower bound (its inner polytope's nearest facet).
fn certify_depth(
    frame: &PairFrame<'_>,
    result: &DistanceResult,
    pa: &Point3<f64>,
    pb: &Point3<f64>,
    u: Vector3<f64>,
    tol: f64,
    stats: &mut QueryStats,
) -> Certificate {
    let fail = |upper: f64, lower: f64, why: String| Certificate { holds: false, upper, lower, failure: Some(why) };
    let sd = result.signed_distance;
    if !(sd.is_finite() && sd <= 0.0) {
        return fail(f64::NAN, f64::NAN, format!("signed distance {sd} of a penetrating status is not <= 0"));
    }
    let depth = -sd;
    if (u.norm() - 1.0).abs() > 1e-9 {
        return fail(sd, sd, format!("normal {:?} is not a unit vector", result.normal));
    }
    if ((pb - pa) - u * sd).norm() > tol {
        return fail(sd, sd, "point_b - point_a differs from signed_distance · normal".into());
    }
    let overlap = frame_support_a(frame, &u, stats) + frame_support_b(frame, &(-u), stats);
    if (overlap - depth).abs() > tol {
        return fail(
            -overlap,
            sd,
            format!("depth {depth:e} differs from the support overlap {overlap:e} along the normal"),
        );
    }
    let lower_depth = match penetration::candidate_depth(frame, stats) {
        Some(p) => p,
        None => match result.depth {
            Some(d) if d.exit.is_exact() => d.lower,
            Some(d) => {
                return fail(-d.lower, -d.upper, format!("depth not proven: between {:e} and {:e}", d.lower, d.upper))
            }
            None => return fail(0.0, sd, "a penetrating status without depth bounds".into()),
        },
    };
    if depth - lower_depth > tol {
        return fail(
            -lower_depth,
            sd,
            format!("not optimal: depth {depth:e} but a shallower way out exists ({lower_depth:e})"),
        );
    }
    Certificate { holds: true, upper: -lower_depth.min(depth), lower: sd, failure: None }
}

/// Whether `p` (local frame) lies on or in `body` within `tol`.
fn on_body(body: &ConvexPolyhedron, p: &Point3<f64>, tol: f64) -> bool {
    match body.kind() {
        BodyKind::Solid => body.max_face_height(p) <= tol,
        _ => contains_point(body, p, None, tol).0,
    }
}
