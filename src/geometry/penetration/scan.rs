//! The candidate scan: the least support overlap `h_M(u)` over every direction that can be a
//! facet normal of `M = A - B`: face normals of A, negated face normals of B, and the normals of
//! edge pairs whose Gauss-map arcs cross. Exact (the depth is the least facet offset, and every
//! direction's overlap is an upper bound, so extra candidates never hurt). The arc test keeps a
//! margin for that reason: a pair it lets through by rounding costs two support queries, a pair
//! it dropped would cost exactness. Bodies that are not solids (polygons, segments) have edges
//! whose normal cones are not arcs between two face normals; their edge pairs are all tried, both
//! signs.

use nalgebra::Vector3;

use super::{deepest_points, minkowski_support, Penetration};
use crate::geometry::pair::PairFrame;
use crate::geometry::polyhedron::{BodyKind, ConvexPolyhedron, VertexId};
use crate::geometry::result::{DepthBounds, DepthExit, DepthSeed, QueryStats};

/// Largest `E_A · E_B` the scan takes on (about 10 ms of arc tests).
pub(crate) const SCAN_BUDGET: usize = 4_000_000;

/// Margin of the arc-crossing test (products of unit vectors' triple products).
const ARC_MARGIN: f64 = 1e-9;

/// An edge `p -> q` with its direction and, for solids, its Gauss arc (the normals of its two
/// faces), all in A's frame; B's arcs are negated (arcs of `-B`).
struct Edge {
    p: VertexId,
    dir: Vector3<f64>,
    arc: Option<(Vector3<f64>, Vector3<f64>)>,
}

fn edges(body: &ConvexPolyhedron, rotate: impl Fn(&Vector3<f64>) -> Vector3<f64>, negate: bool) -> Vec<Edge> {
    let sign = if negate { -1.0 } else { 1.0 };
    let mut out = Vec::with_capacity(body.num_edges());
    if body.kind() == BodyKind::Solid {
        for f in 0..body.num_faces() as u32 {
            let verts = body.face(f);
            let opposite = body.face_edge_opposites(f);
            for k in 0..verts.len() {
                let (p, q) = (verts[k], verts[(k + 1) % verts.len()]);
                if p < q {
                    let (n1, n2) = (body.plane(f).normal, body.plane(opposite[k]).normal);
                    out.push(Edge {
                        p,
                        dir: rotate(&(body.vertex(q) - body.vertex(p))),
                        arc: Some((rotate(&n1) * sign, rotate(&n2) * sign)),
                    });
                }
            }
        }
    } else {
        for p in 0..body.num_vertices() as u32 {
            for &q in body.vertex_neighbors(p) {
                if p < q {
                    out.push(Edge { p, dir: rotate(&(body.vertex(q) - body.vertex(p))), arc: None });
                }
            }
        }
    }
    out
}

/// Whether the minor arcs `a b` and `c d` of the unit sphere may cross (with [`ARC_MARGIN`]).
fn arcs_may_cross((a, b): &(Vector3<f64>, Vector3<f64>), (c, d): &(Vector3<f64>, Vector3<f64>)) -> bool {
    let bxa = b.cross(a);
    let dxc = d.cross(c);
    let (cba, dba) = (c.dot(&bxa), d.dot(&bxa));
    let (adc, bdc) = (a.dot(&dxc), b.dot(&dxc));
    cba * dba <= ARC_MARGIN && adc * bdc <= ARC_MARGIN && cba * bdc >= -ARC_MARGIN
}

/// The exact depth by the candidate scan, or `None` when `E_A · E_B` exceeds [`SCAN_BUDGET`].
pub(crate) fn candidate_scan(frame: &PairFrame<'_>, stats: &mut QueryStats) -> Option<Penetration> {
    let (a, b) = (frame.a(), frame.b());
    let edges_a = edges(a, |v| *v, false);
    let edges_b = edges(b, |v| frame.dir_to_a(v), true);
    if edges_a.len().saturating_mul(edges_b.len()) > SCAN_BUDGET {
        return None;
    }
    let mut supports = 0u32;
    let mut best: Option<(Vector3<f64>, super::MinkowskiSupport)> = None;
    let mut consider = |u: Vector3<f64>, start: Option<(VertexId, VertexId)>, stats: &mut QueryStats| {
        let s = minkowski_support(frame, &u, start, stats);
        supports += 1;
        if best.is_none_or(|(_, b)| s.value < b.value) {
            best = Some((u, s));
        }
        s
    };
    let mut hint: Option<(VertexId, VertexId)> = None;
    for f in 0..a.num_faces() as u32 {
        let n = a.plane(f).normal;
        if n != Vector3::zeros() {
            let start = hint.map(|(_, vb)| (a.face(f)[0], vb));
            let s = consider(n, start, stats);
            hint = Some((s.va, s.vb));
        }
    }
    for g in 0..b.num_faces() as u32 {
        let n = -frame.dir_to_a(&b.plane(g).normal);
        if n != Vector3::zeros() {
            let start = hint.map(|(va, _)| (va, b.face(g)[0]));
            let s = consider(n, start, stats);
            hint = Some((s.va, s.vb));
        }
    }
    for ea in &edges_a {
        for eb in &edges_b {
            let c = ea.dir.cross(&eb.dir);
            let len = c.norm();
            if len <= f64::EPSILON * ea.dir.norm() * eb.dir.norm() {
                continue; // parallel edges span no facet of M
            }
            let c = c / len;
            match (&ea.arc, &eb.arc) {
                (Some(arc_a), Some(arc_b)) => {
                    if arcs_may_cross(arc_a, arc_b) {
                        let u = if c.dot(&(arc_a.0 + arc_a.1)) >= 0.0 { c } else { -c };
                        consider(u, Some((ea.p, eb.p)), stats);
                    }
                }
                _ => {
                    consider(c, Some((ea.p, eb.p)), stats);
                    consider(-c, Some((ea.p, eb.p)), stats);
                }
            }
        }
    }
    let (n, s) = best?;
    let depth = s.value.max(0.0);
    let (point_a, point_b) = deepest_points(frame, &n, depth, s.va, s.vb);
    let bounds = DepthBounds { lower: depth, upper: depth, exit: DepthExit::CandidateScan, supports };
    Some(Penetration { bounds, normal: n, point_a, point_b, seed: DepthSeed::default() })
}
