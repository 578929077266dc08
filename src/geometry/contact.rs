//! Deciding what two bodies that share a point are: touching, overlapping, or one inside the other.
//!
//! Formula (3) of the paper (distance = least face-pair distance) fails for containment, and a
//! face pair at distance 0 does not tell touching from overlapping. Both are decided here exactly:
//!
//! - **Touching** means a plane through the common point `p` separates the bodies. The separating
//!   normals at `p` form the cone `N_A(p) ∩ -N_B(p)` (normal cones of the features containing `p`).
//!   When that cone is not empty, one of its extreme rays separates, and every extreme ray is either
//!   a face normal at `p` (of A, or of B negated) or the cross product of an edge of A at `p` with an
//!   edge of B at `p` (a facet of each cone). So the candidates are few, and each is checked with two
//!   support queries (hill climbing).
//! - **Containment** is checked vertex by vertex (each test warm-started from the previous one).

use nalgebra::{Point3, Vector3};

use super::pair::{classify_on_face, faces_of_feature_iter, normalize_or_zero, PairFrame};
use super::polyhedron::{ConvexPolyhedron, FaceId, Feature};
use super::projection::contains_point;
use super::result::{ContactStatus, QueryStats};

/// Upper bound on candidate separating axes examined at one common point.
const MAX_AXES: usize = 512;

/// What a common point of the two bodies turned out to be.
#[derive(Clone, Copy, Debug)]
pub struct CommonPointVerdict {
    pub status: ContactStatus,
    /// Normal from A to B in A's frame (touching only; zero otherwise).
    pub normal: Vector3<f64>,
    /// A common point in A's frame: `p` itself, or for containment a vertex of the inner body.
    pub point: Point3<f64>,
}

/// Classifies a common point `p` (A's frame) of the two bodies. `face_a` / `face_b` are faces
/// containing `p` when `on_boundary` is true (p lies on both boundaries); otherwise `p` is known to
/// be inside one body and only containment versus overlap is decided.
pub fn classify_common_point(
    frame: &PairFrame<'_>,
    p: &Point3<f64>,
    face_a: FaceId,
    face_b: FaceId,
    on_boundary: bool,
    stats: &mut QueryStats,
) -> CommonPointVerdict {
    if on_boundary {
        if let Some(normal) = separating_axis_at(frame, p, face_a, face_b, stats) {
            return CommonPointVerdict { status: ContactStatus::Touching, normal, point: *p };
        }
    }
    if let Some(v) = inside_all(frame.b, frame.a, |q| frame.to_a(q), frame.tol, stats) {
        return CommonPointVerdict { status: ContactStatus::ContainedBInA, normal: Vector3::zeros(), point: frame.to_a(&v) };
    }
    if let Some(v) = inside_all(frame.a, frame.b, |q| frame.to_b(q), frame.tol, stats) {
        return CommonPointVerdict { status: ContactStatus::ContainedAInB, normal: Vector3::zeros(), point: v };
    }
    CommonPointVerdict { status: ContactStatus::Overlapping, normal: Vector3::zeros(), point: *p }
}

/// When every vertex of `inner` (mapped into `outer`'s frame by `map`) lies in `outer`, returns
/// one of them (in `inner`'s frame). Stops at the first vertex outside.
pub fn inside_all(
    inner: &ConvexPolyhedron,
    outer: &ConvexPolyhedron,
    map: impl Fn(&Point3<f64>) -> Point3<f64>,
    tol: f64,
    stats: &mut QueryStats,
) -> Option<Point3<f64>> {
    let mut start = None;
    for v in inner.vertices() {
        let (inside, face, steps) = contains_point(outer, &map(v), start, tol);
        stats.walk_steps += steps;
        if !inside {
            return None;
        }
        start = Some(face);
    }
    inner.vertices().first().copied()
}

/// A separating plane normal (A frame, from A to B) through the common boundary point `p`, if one exists.
fn separating_axis_at(frame: &PairFrame<'_>, p: &Point3<f64>, face_a: FaceId, face_b: FaceId, stats: &mut QueryStats) -> Option<Vector3<f64>> {
    let axes = candidate_axes(frame, p, face_a, &frame.to_b(p), face_b, None);
    let tol = 4.0 * frame.tol;
    let mut best: Option<(f64, Vector3<f64>)> = None;
    for u in axes {
        let up = u.dot(&p.coords);
        let sep_a = frame_support_a(frame, &u, stats) - up;
        if sep_a > tol {
            continue;
        }
        let sep_b = up + frame_support_b(frame, &(-u), stats);
        if sep_b > tol {
            continue;
        }
        let worst = sep_a.max(sep_b);
        if best.map_or(true, |(w, _)| worst < w) {
            best = Some((worst, u));
        }
    }
    best.map(|(_, u)| u)
}

/// The normal (A frame) that best proves the distance between witness points `pa` (on face
/// `face_a`) and `pb` (A frame, on face `face_b`) of bodies a small distance apart.
///
/// Near contact, `(pb - pa) / |pb - pa|` is tilted by the points' rounding over the distance (1e-7
/// at a gap of 1e-9), and when the witness features are degenerate (a vertex where the true
/// nearest features are an edge running into it) that tilt opens the separating slab by the tilt
/// times the body size. The exact normal is one of the feature directions at the witness points
/// (face normals, edge cross products, the witness direction with an edge component removed);
/// this picks, among those within `max_tilt` of the witness direction, the one whose slab
/// `min_B u·y - max_A u·x` is largest. Two support queries per candidate.
pub fn best_slab_normal(frame: &PairFrame<'_>, pa: &Point3<f64>, face_a: FaceId, pb: &Point3<f64>, face_b: FaceId, initial: &Vector3<f64>, max_tilt: f64, stats: &mut QueryStats) -> Vector3<f64> {
    let u0 = normalize_or_zero(&(pb - pa));
    let mut candidates = candidate_axes(frame, pa, face_a, &frame.to_b(pb), face_b, Some(&u0));
    candidates.retain(|u| (u - u0).norm() <= max_tilt && (u - initial).norm() > 0.0);
    if candidates.is_empty() {
        // Nothing but the initial normal is compatible with the witness direction: no support
        // queries needed.
        return *initial;
    }
    let mut best = (slab(frame, initial, stats), *initial);
    for u in candidates {
        let l = slab(frame, &u, stats);
        if l > best.0 {
            best = (l, u);
        }
    }
    best.1
}

/// Lower bound on the distance from the slab between the bodies along unit `u` (A frame).
pub fn slab(frame: &PairFrame<'_>, u: &Vector3<f64>, stats: &mut QueryStats) -> f64 {
    -frame_support_b(frame, &(-u), stats) - frame_support_a(frame, u, stats)
}

/// Candidate separating normals (A frame) from the features of A at `pa` (on `face_a`, A frame)
/// and of B at `pb_local` (on `face_b`, B frame): face normals (B's negated), cross products of
/// edges (both signs), and, when `witness` is given, the witness direction with each edge's
/// component removed.
fn candidate_axes(frame: &PairFrame<'_>, pa: &Point3<f64>, face_a: FaceId, pb_local: &Point3<f64>, face_b: FaceId, witness: Option<&Vector3<f64>>) -> Vec<Vector3<f64>> {
    let (a, b) = (frame.a, frame.b);
    let feat_a = classify_on_face(a, face_a, pa, frame.feature_tol);
    let feat_b = classify_on_face(b, face_b, pb_local, frame.feature_tol);
    let rot = frame.b_to_a.rotation;
    let mut axes: Vec<Vector3<f64>> = Vec::with_capacity(32);
    for f in faces_of_feature_iter(a, face_a, feat_a) {
        axes.push(a.plane(f).normal);
    }
    for g in faces_of_feature_iter(b, face_b, feat_b) {
        axes.push(-(rot * b.plane(g).normal));
    }
    let edges_a = feature_edges(a, feat_a);
    let edges_b: Vec<Vector3<f64>> = feature_edges(b, feat_b).iter().map(|e| rot * e).collect();
    'outer: for ea in &edges_a {
        for eb in &edges_b {
            let c = normalize_or_zero(&ea.cross(eb));
            if c != Vector3::zeros() {
                axes.push(c);
                axes.push(-c);
            }
            if axes.len() >= MAX_AXES {
                break 'outer;
            }
        }
    }
    if let Some(w) = witness {
        for e in edges_a.iter().chain(edges_b.iter()) {
            let e = normalize_or_zero(e);
            axes.push(normalize_or_zero(&(w - e * w.dot(&e))));
        }
    }
    axes.retain(|u| *u != Vector3::zeros());
    axes
}

/// Directions of the edges of `body` (local frame) at a feature: all edges at a vertex, the edge
/// itself, none for a face interior.
fn feature_edges(body: &ConvexPolyhedron, feature: Feature) -> Vec<Vector3<f64>> {
    match feature {
        Feature::Vertex(v) => body.vertex_neighbors(v).iter().map(|&w| body.vertex(w) - body.vertex(v)).collect(),
        Feature::Edge(u, v) => vec![body.vertex(v) - body.vertex(u)],
        Feature::Face(_) => Vec::new(),
    }
}

/// `max_{x in A} u · x` with `u` in A's frame.
pub fn frame_support_a(frame: &PairFrame<'_>, u: &Vector3<f64>, stats: &mut QueryStats) -> f64 {
    let (v, steps) = frame.a.support_vertex(u);
    stats.walk_steps += steps as u32;
    u.dot(&frame.a.vertex(v).coords)
}

/// `max_{x in B} u · x` with `u` and `x` in A's frame.
pub fn frame_support_b(frame: &PairFrame<'_>, u: &Vector3<f64>, stats: &mut QueryStats) -> f64 {
    let u_b = frame.a_to_b.rotation * u;
    let (v, steps) = frame.b.support_vertex(&u_b);
    stats.walk_steps += steps as u32;
    u.dot(&frame.to_a(frame.b.vertex(v)).coords)
}
