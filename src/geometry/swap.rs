//! The swap algorithm (SA, Llanas et al. 2000): `x <- t x + (1 - t) π_P(π_Q(x))` until
//! `|x - π_P(π_Q(x))| < EPS`. QLDPA's baseline. Converges to a nearest pair, but slowly when the
//! nearest parts of the boundaries are nearly parallel (the paper's Figure 1), and its result is
//! accurate only to about EPS: it is marked [`Exit::SwapConverged`], never as exact.

use nalgebra::{Isometry3, Point3};

use super::contact::classify_common_point;
use super::pair::PairFrame;
use super::polyhedron::ConvexPolyhedron;
use super::projection::project_point;
use super::result::{ContactStatus, DistanceResult, Exit, QueryParams, QueryStats};

/// Distance by the swap algorithm, starting from the projection of B's centroid onto A.
/// Uses `params.eps`, `params.t` and `params.max_swap_iterations`; the iteration count is in
/// `stats.swap_iterations`.
pub fn swap_distance(
    a: &ConvexPolyhedron,
    pose_a: &Isometry3<f64>,
    b: &ConvexPolyhedron,
    pose_b: &Isometry3<f64>,
    params: &QueryParams,
) -> DistanceResult {
    let mut frame = PairFrame::new(a, pose_a, b, pose_b);
    let mut stats = QueryStats::default();
    let (tol, ftol) = (frame.tol(), frame.feature_tol());

    let common = |frame: &PairFrame<'_>, p: Point3<f64>, fa: u32, fb: u32, stats: &mut QueryStats| {
        let v = classify_common_point(frame, &p, fa, fb, true, stats);
        let exit = if matches!(v.status, ContactStatus::ContainedAInB | ContactStatus::ContainedBInA) {
            Exit::Containment
        } else {
            Exit::CommonPoint
        };
        frame.contact_result_with(v.status, &v.point, &v.normal, (fa, fb), exit, *stats, v.penetration)
    };

    let cq = frame.to_a(b.centroid());
    stats.projections += 1;
    let first = project_point(a, &cq, None, tol, ftol);
    stats.walk_steps += first.steps;
    if first.inside {
        return common(&frame, cq, first.face, 0, &mut stats);
    }
    let mut x = first.point;
    let (mut fa, mut fb) = (first.face, 0u32);
    let mut exit = Exit::IterationLimit;
    let mut last = (x, x);
    for _ in 0..params.max_swap_iterations {
        stats.swap_iterations += 1;
        stats.projections += 2;
        let bp = project_point(b, &frame.to_b(&x), Some(fb), tol, ftol);
        if bp.inside {
            return common(&frame, x, fa, bp.face, &mut stats);
        }
        let bp_a = frame.to_a(&bp.point);
        let ap = project_point(a, &bp_a, Some(fa), tol, ftol);
        stats.walk_steps += bp.steps + ap.steps;
        if ap.inside {
            return common(&frame, bp_a, ap.face, bp.face, &mut stats);
        }
        fa = ap.face;
        fb = bp.face;
        last = (ap.point, bp_a);
        let step = (x - ap.point).norm();
        x = Point3::from(x.coords * params.t + ap.point.coords * (1.0 - params.t));
        if step < params.eps.max(tol) {
            exit = Exit::SwapConverged;
            break;
        }
    }
    let (pa, pb) = last;
    if (pb - pa).norm() <= frame.touching_tol() {
        // The iterates met to rounding: decide touching or overlapping (and the normal) as for
        // a common point, keeping the swap exit (the result is still not exact).
        let mid = Point3::from((pa.coords + pb.coords) * 0.5);
        let v = classify_common_point(&frame, &mid, fa, fb, true, &mut stats);
        return frame.contact_result_with(v.status, &v.point, &v.normal, (fa, fb), exit, stats, v.penetration);
    }
    frame.pair_result(ContactStatus::Separated, &pa, &pb, None, fa, fb, exit, stats)
}
