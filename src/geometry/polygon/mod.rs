//! Exact distance between two convex polygons in 3D (the inner loop of QLDPA), the nearest point
//! of a convex polygon to a point, and closest points between two segments.
//!
//! What is computed, why the enumeration is complete, the intersection test, the two paths and
//! the robustness choices: `docs/qldpa.md`, section "Polygon distance".
//!
//! One algorithm per file, in the order a query meets them:
//! - `plane`: a loop's plane, the point-in-polygon test, the nearest point of a loop to a point;
//! - `segment`: closest points of two segments and the exact direction of an edge pair;
//! - `intersection`: heights against the other plane and the intersection test;
//! - `small`: the certified enumeration for small loops (triangles, quads);
//! - `gjk` and `simplex`: GJK on the Minkowski difference of two large loops;
//! - `polish`: exact closest points of the feature pair behind the GJK candidate;
//! - `duality`: the weak-duality bound along a direction, which certifies a candidate;
//! - `large`: the large-loop driver (GJK, polish, certificate, exact members);
//! - `refine`: the pruned exact enumeration, the large path's last resort;
//! - `basic`: the small helpers, the best pair so far and the pair's tolerances.
//!
//! Everything runs on the stack; there is no allocation.

// `!(x > t)` is used on purpose throughout: a NaN (which finite inputs do not produce, but
// garbage inputs might) then takes the conservative branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod basic;
mod duality;
mod gjk;
mod intersection;
mod large;
mod plane;
mod polish;
mod refine;
mod segment;
mod simplex;
mod small;

#[cfg(test)]
mod oracle;
#[cfg(test)]
mod test_support;
#[cfg(test)]
mod tests;

use nalgebra::{Point3, Vector3};

use super::polyhedron::Plane;
use basic::edge_count;
use large::large_impl;
use plane::{closest_on_poly, loop_plane};
use small::{small_impl, SMALL_MAX, SMALL_PAIRS};

pub use segment::segment_segment;

/// A point in the common frame of the two loops.
type Pt3 = Point3<f64>;
/// A vector in the common frame of the two loops.
type Vec3 = Vector3<f64>;

/// Nearest pair between two convex polygons in a common frame.
#[derive(Clone, Copy, Debug)]
pub struct PolygonDistance {
    /// Squared distance; exactly `0.0` when they intersect.
    pub dist_sq: f64,
    /// Nearest point on A.
    pub point_a: Point3<f64>,
    /// Nearest point on B (`== point_a` when intersecting).
    pub point_b: Point3<f64>,
    /// The polygons cross or touch (share a point). Touching cases: `docs/qldpa.md`, "Polygon
    /// distance".
    pub intersecting: bool,
}

impl PolygonDistance {
    /// A computed nearest pair; an exactly zero distance is reported as intersecting, at one
    /// common point (the two points then agree to rounding).
    #[inline]
    fn separated(point_a: Pt3, point_b: Pt3, dist_sq: f64) -> Self {
        if dist_sq == 0.0 {
            return Self::common(nalgebra::center(&point_a, &point_b));
        }
        PolygonDistance { dist_sq, point_a, point_b, intersecting: false }
    }
    #[inline]
    fn common(p: Pt3) -> Self {
        PolygonDistance { dist_sq: 0.0, point_a: p, point_b: p, intersecting: true }
    }
}

/// Counters for tests and tuning (which path ran, how much work the fallback did).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Stats {
    /// The GJK path ran (not the small-loop enumeration).
    pub large_path: bool,
    pub gjk_iters: u32,
    /// The pruned exact enumeration ran (no certificate was found).
    pub refine_ran: bool,
    /// Members it evaluated.
    pub refined_pairs: u32,
    /// The exact polishing of the GJK pair did not apply.
    pub polish_failed: bool,
    /// Large path: the stage that settled the query (1: certificate after GJK, 2: after the
    /// intersection test, 3: exact members, 4: pruned enumeration).
    pub stage: u8,
}

/// Nearest point of the convex polygon (or segment / point, same conventions as
/// [`polygon_distance`]) to `p`, and the squared distance.
///
/// For a polygon: the orthogonal projection onto its plane when it falls inside (squared
/// distance = squared height), otherwise the nearest point of the boundary edges. O(k).
pub(crate) fn closest_point_on_polygon(p: &Point3<f64>, poly: &[Point3<f64>], plane: &Plane) -> (Point3<f64>, f64) {
    let face = loop_plane(poly, plane);
    closest_on_poly(p, poly, face.as_ref())
}

/// Nearest pair between two convex polygons in a common frame. See `docs/qldpa.md`, "Polygon
/// distance", for the algorithm, its completeness and its robustness.
///
/// `a`, `b`: vertex loops (convex, counter-clockwise about their plane's normal; the orientation
/// is in fact not relied upon) with 1 vertex (a point), 2 (a segment) or >= 3 (a convex polygon
/// lying in `plane_*`, within rounding). For 1- or 2-vertex loops the plane has a zero normal and
/// is ignored. Empty loops give an infinite distance.
pub fn polygon_distance(a: &[Point3<f64>], plane_a: &Plane, b: &[Point3<f64>], plane_b: &Plane) -> PolygonDistance {
    let mut st = Stats::default();
    distance_impl(a, plane_a, b, plane_b, &mut st)
}

#[inline]
fn distance_impl(a: &[Pt3], plane_a: &Plane, b: &[Pt3], plane_b: &Plane, st: &mut Stats) -> PolygonDistance {
    let (ka, kb) = (a.len(), b.len());
    if ka == 0 || kb == 0 {
        let o = Pt3::origin();
        return PolygonDistance { dist_sq: f64::INFINITY, point_a: o, point_b: o, intersecting: false };
    }
    if ka == 1 {
        let (q, d2) = closest_on_poly(&a[0], b, loop_plane(b, plane_b).as_ref());
        return PolygonDistance::separated(a[0], q, d2);
    }
    if kb == 1 {
        let (q, d2) = closest_on_poly(&b[0], a, loop_plane(a, plane_a).as_ref());
        return PolygonDistance::separated(q, b[0], d2);
    }
    if ka == 2 && kb == 2 {
        let (_, _, pa, pb, d2) = segment_segment(&a[0], &a[1], &b[0], &b[1]);
        return PolygonDistance::separated(pa, pb, d2);
    }
    let fa = loop_plane(a, plane_a);
    let fb = loop_plane(b, plane_b);
    if ka <= SMALL_MAX && kb <= SMALL_MAX && edge_count(ka) * edge_count(kb) <= SMALL_PAIRS {
        small_impl(a, fa.as_ref(), b, fb.as_ref())
    } else {
        st.large_path = true;
        large_impl(a, fa.as_ref(), b, fb.as_ref(), st)
    }
}
