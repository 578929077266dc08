//! Penetration depth of two overlapping bodies: the length `p` of the shortest translation of B
//! that makes the interiors disjoint, its direction `n` (from A to B) and the deepest points.
//!
//! With `M = A - B` (the Minkowski difference, A's frame), B translated by `t` meets A iff `t ∈ M`,
//! and the bodies overlap iff the origin is inside `M`. The depth is the distance from the origin
//! to `M`'s boundary, which for a polytope is the least offset of a facet plane:
//! `p = min over facets f of h_M(n_f)`, where `h_M(u) = h_A(u) + h_B(-u)` is the support
//! function (the ball of that radius lies in `M` and touches the nearest facet). Any direction `u`
//! gives an upper bound `h_M(u) >= p` (translating B by `h_M(u) · u` separates), so the depth is
//! the minimum of `h_M` over the sphere, reached at a facet normal. The facet normals of `M` are
//! face normals of A, negated face normals of B, and cross products of an edge of A with an edge
//! of B whose Gauss-map arcs cross. `h_M` can have local minima over `M`'s facet graph, so a local
//! descent proves nothing; two global methods are used:
//!
//! 1. **Inner polytope** ([`polytope`]): an expanding polytope of support points of `M` (as in
//!    EPA), grown from its facet with the least offset until that facet's support plane is reached.
//!    Its nearest facet gives the lower bound and the support overlap along that facet's normal the
//!    upper bound. Unlike EPA it does not need a start simplex around the origin (a facet the
//!    origin lies beyond simply has a negative offset and is expanded first), and its lower bound
//!    is re-proven at the end from the surface alone (closed, every facet seen positively from the
//!    origin), whatever rounding did to the bookkeeping.
//! 2. **Candidate scan** ([`scan`]): every face normal and every edge pair whose Gauss arcs cross
//!    (with a margin, so rounding never drops one), each evaluated by support queries. Exact by the
//!    formula above; O(E_A · E_B) arc tests, so it is the fallback when the polytope cannot prove
//!    its bound, within a budget.
//!
//! The oracle for tests ([`exhaustive_depth`]) evaluates every face normal and the cross product
//! of every edge pair, both signs, with brute-force supports.

mod oracle;
mod polytope;
mod scan;
#[cfg(test)]
mod tests;

pub use oracle::exhaustive_depth;

use nalgebra::{Point3, Vector3};

use super::pair::PairFrame;
use super::polygon::polygon_distance;
use super::polyhedron::{Plane, VertexId};
use super::result::{DepthBounds, DepthExit, DepthSeed, QueryStats};

/// A penetration: depth bounds, push-out normal and deepest points, in A's frame.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Penetration {
    pub(crate) bounds: DepthBounds,
    /// Unit direction from A to B: translating B by `bounds.upper · normal` separates the bodies.
    pub(crate) normal: Vector3<f64>,
    /// Deepest point of A (on A's boundary, A frame).
    pub(crate) point_a: Point3<f64>,
    /// Deepest point of B: `point_a - bounds.upper · normal` (on B's boundary to rounding).
    pub(crate) point_b: Point3<f64>,
    pub(crate) seed: DepthSeed,
}

/// The penetration of the overlapping (or nested) bodies of `frame`, started from `seed` when
/// given. Bounded: the polytope stops at [`polytope::MAX_SUPPORTS`] support queries, the scan at
/// [`scan::SCAN_BUDGET`] arc tests; the exit says which method ended it.
pub(crate) fn penetration(frame: &PairFrame<'_>, seed: Option<DepthSeed>, stats: &mut QueryStats) -> Penetration {
    let grown = polytope::grow(frame, seed, stats);
    let grown = match grown {
        Ok(p) => return p,
        Err(partial) => partial,
    };
    if let Some(p) = scan::candidate_scan(frame, stats) {
        return Penetration { seed: grown.seed, ..p };
    }
    grown
}

/// The exact depth by the candidate scan alone (the certificate's independent lower bound), or
/// `None` beyond its budget.
pub(crate) fn candidate_depth(frame: &PairFrame<'_>, stats: &mut QueryStats) -> Option<f64> {
    scan::candidate_scan(frame, stats).map(|p| p.bounds.upper)
}

/// `h_M(u) = h_A(u) + h_B(-u)` for unit `u` in A's frame, with the support vertices (A's in A's
/// frame, B's id) and the support point `a - b` of `M`. Hill climbing from `start` hints.
#[derive(Clone, Copy, Debug)]
pub(crate) struct MinkowskiSupport {
    pub(crate) va: VertexId,
    pub(crate) vb: VertexId,
    /// `a - b` in A's frame.
    pub(crate) point: Vector3<f64>,
    /// `u · point`.
    pub(crate) value: f64,
}

pub(crate) fn minkowski_support(
    frame: &PairFrame<'_>,
    u: &Vector3<f64>,
    start: Option<(VertexId, VertexId)>,
    stats: &mut QueryStats,
) -> MinkowskiSupport {
    let (a, b) = (frame.a(), frame.b());
    let ub = frame.dir_to_b(&(-u));
    let (sa, sb) = start.unwrap_or_else(|| (a.support_start(u), b.support_start(&ub)));
    let (va, steps_a) = a.support_vertex_from(u, sa);
    let (vb, steps_b) = b.support_vertex_from(&ub, sb);
    stats.walk_steps += (steps_a + steps_b) as u32;
    let point = a.vertex(va).coords - frame.to_a(b.vertex(vb)).coords;
    MinkowskiSupport { va, vb, point, value: u.dot(&point) }
}

/// The deepest points along `n` for depth `depth`: a common point of A and of B translated by
/// `depth · n` (they touch), found among the faces at A's support vertex `va` and B's `vb`, whose
/// supporting features contain every such point. Returns `(point_a, point_b)` in A's frame with
/// `point_b = point_a - depth · n`.
pub(crate) fn deepest_points(
    frame: &PairFrame<'_>,
    n: &Vector3<f64>,
    depth: f64,
    va: VertexId,
    vb: VertexId,
) -> (Point3<f64>, Point3<f64>) {
    let (a, b) = (frame.a(), frame.b());
    let shift = n * depth;
    let mut best: Option<(f64, Point3<f64>)> = None;
    let mut pts = Vec::new();
    for &g in b.vertex_faces(vb) {
        pts.clear();
        pts.extend(b.face_points(g).iter().map(|p| frame.to_a(p) + shift));
        let pl = frame.plane_b_in_a(g);
        let plane_b = Plane { normal: pl.normal, offset: pl.offset + pl.normal.dot(&shift) };
        for &f in a.vertex_faces(va) {
            let pd = polygon_distance(a.face_points(f), a.plane(f), &pts, &plane_b);
            if best.is_none_or(|(d, _)| pd.dist_sq < d) {
                best = Some((pd.dist_sq, pd.point_a));
            }
        }
    }
    let point_a = best.map_or(*a.vertex(va), |(_, p)| p);
    (point_a, point_a - shift)
}

/// The most seed pairs worth keeping, nearest facets first (see [`DepthSeed`]).
pub(crate) fn seed_from(pairs: impl IntoIterator<Item = (VertexId, VertexId)>) -> DepthSeed {
    let mut seed = DepthSeed::default();
    for (va, vb) in pairs {
        let len = seed.len as usize;
        if len == seed.pairs.len() {
            break;
        }
        if !seed.pairs[..len].contains(&[va, vb]) {
            seed.pairs[len] = [va, vb];
            seed.len += 1;
        }
    }
    seed
}

/// The bounds of a result that no method could prove exact: `upper` is still a separating
/// translation, `lower` a proven bound (0 at worst, the bodies overlap).
pub(crate) fn inexact(lower: f64, upper: f64, supports: u32) -> DepthBounds {
    DepthBounds { lower: lower.max(0.0).min(upper), upper, exit: DepthExit::IterationLimit, supports }
}
