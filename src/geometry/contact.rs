//! Deciding what two bodies that share a point are: touching, overlapping, or one inside the other.
//!
//! Formula (3) of the paper (distance = least face-pair distance) fails for containment, and a
//! face pair at distance 0 does not tell touching from overlapping. Both are decided here exactly:
//!
//! - **Touching** means a plane separates the bodies to rounding: some axis `u` has a slab
//!   `min_B u·y - max_A u·x >= -4 tol` (the exhaustive oracle's test over every axis). Through a
//!   common point `p` the separating normals form the cone `N_A(p) ∩ -N_B(p)` (normal cones of the
//!   features containing `p`); when it is not empty one of its extreme rays separates, and every
//!   extreme ray is a face normal at `p` (of A, or of B negated) or the cross product of an edge
//!   of A at `p` with an edge of B at `p`. So the candidates are few, each checked with two support
//!   queries (hill climbing). Within the rounding band the separating features can lie a little
//!   away from `p`; `axis_search` follows them (support vertices, widening radii), bounded.
//! - **Containment** is checked vertex by vertex (each test warm-started from the previous one).

use nalgebra::{Point3, Vector3};

use super::pair::{classify_on_face, faces_of_feature_iter, normalize_or_zero, PairFrame};
use super::penetration::Penetration;
use super::polyhedron::{ConvexPolyhedron, FaceId, Feature, VertexId};
use super::projection::contains_point;
use super::result::{ContactStatus, QueryStats};

/// Upper bound on candidate separating axes examined at one common point.
const MAX_AXES: usize = 512;

/// What a common point of the two bodies turned out to be.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CommonPointVerdict {
    pub(crate) status: ContactStatus,
    /// Normal from A to B in A's frame (touching only; zero otherwise).
    pub(crate) normal: Vector3<f64>,
    /// A common point in A's frame: `p` itself, or for containment a vertex of the inner body.
    pub(crate) point: Point3<f64>,
    /// The penetration, when it was computed to decide the status (see [`classify_common_point`]).
    pub(crate) penetration: Option<Penetration>,
}

/// Classifies a common point `p` (A's frame) of the two bodies. `face_a` / `face_b` are faces
/// containing `p` when `on_boundary` is true (p lies on both boundaries); otherwise `p` is known to
/// be inside one body and only containment versus overlap is decided.
pub(crate) fn classify_common_point(
    frame: &PairFrame<'_>,
    p: &Point3<f64>,
    face_a: FaceId,
    face_b: FaceId,
    on_boundary: bool,
    stats: &mut QueryStats,
) -> CommonPointVerdict {
    // Touching means a slab of at least `-4 tol` along some axis, that is a penetration depth of at
    // most `4 tol`: an exact depth above that rules touching out without the axis search (the
    // costly part of classifying an overlap). At or below it, the axis search decides, as always.
    let mut penetration = None;
    if on_boundary {
        let pen = super::penetration::penetration(frame, frame.depth_seed(), stats);
        if pen.bounds.exit.is_exact() && pen.bounds.lower > frame.touching_tol() {
            penetration = Some(pen);
        } else if let Some(normal) = separating_axis_at(frame, p, face_a, face_b, stats) {
            return CommonPointVerdict { status: ContactStatus::Touching, normal, point: *p, penetration: None };
        }
    }
    if let Some(v) = inside_all(frame.b(), frame.a(), |q| frame.to_a(q), |q| frame.to_b(q), frame.tol(), stats) {
        return CommonPointVerdict {
            status: ContactStatus::ContainedBInA,
            normal: Vector3::zeros(),
            point: frame.to_a(&v),
            penetration,
        };
    }
    if let Some(v) = inside_all(frame.a(), frame.b(), |q| frame.to_b(q), |q| frame.to_a(q), frame.tol(), stats) {
        return CommonPointVerdict {
            status: ContactStatus::ContainedAInB,
            normal: Vector3::zeros(),
            point: v,
            penetration,
        };
    }
    CommonPointVerdict { status: ContactStatus::Overlapping, normal: Vector3::zeros(), point: *p, penetration }
}

/// When every vertex of `inner` (mapped into `outer`'s frame by `map`; `unmap` is the inverse)
/// lies in `outer`, returns
/// one of them (in `inner`'s frame). Stops at the first vertex outside.
///
/// Large inner bodies first try the vertices most likely to be outside (its support vertices
/// along the direction from the outer body's centroid to its own, and along the six axes): hull
/// vertices come in sorted order, so a plain scan of two overlapping dense hulls meets a long run
/// of inside vertices before the first outside one (it made the containment test 60 % of an
/// overlapping query on 20 000-vertex hulls).
pub(crate) fn inside_all(
    inner: &ConvexPolyhedron,
    outer: &ConvexPolyhedron,
    map: impl Fn(&Point3<f64>) -> Point3<f64>,
    unmap: impl Fn(&Point3<f64>) -> Point3<f64>,
    tol: f64,
    stats: &mut QueryStats,
) -> Option<Point3<f64>> {
    let mut start = None;
    let check = |v: &Point3<f64>, start: &mut Option<FaceId>, stats: &mut QueryStats| {
        let (inside, face, steps) = contains_point(outer, &map(v), *start, tol);
        stats.walk_steps += steps;
        *start = Some(face);
        inside
    };
    if inner.num_vertices() > LIKELY_OUTSIDE_FROM {
        // Directions in inner's frame: from the outer centroid towards inner's centroid.
        let away = inner.centroid() - unmap(outer.centroid());
        let (x, y, z) = (Vector3::x(), Vector3::y(), Vector3::z());
        let dirs = [away, x, -x, y, -y, z, -z];
        for u in dirs.iter().filter(|u| u.norm() > 0.0) {
            let (v, steps) = inner.support_vertex(u);
            stats.walk_steps += steps as u32;
            if !check(inner.vertex(v), &mut start, stats) {
                return None;
            }
        }
    }
    for v in inner.vertices() {
        if !check(v, &mut start, stats) {
            return None;
        }
    }
    inner.vertices().first().copied()
}

/// Inner bodies with more vertices than this try their likely-outside vertices first.
const LIKELY_OUTSIDE_FROM: usize = 32;

/// A separating plane normal (A frame, from A to B) at the common boundary point `p`, if one
/// exists to rounding: an axis `u` whose slab `min_B u·y - max_A u·x` is at least minus the
/// touching tolerance (`4 tol`), the same test the exhaustive oracle applies to every axis. See [`axis_search`] for where the
/// candidates come from.
fn separating_axis_at(
    frame: &PairFrame<'_>,
    p: &Point3<f64>,
    face_a: FaceId,
    face_b: FaceId,
    stats: &mut QueryStats,
) -> Option<Vector3<f64>> {
    let target = -frame.touching_tol();
    let search = AxisSearch {
        pa: p,
        face_a,
        pb_local: &frame.to_b(p),
        face_b,
        witness_gap: None,
        max_tilt: f64::INFINITY,
        target,
        align_tol: 0.0,
        give_up_below: -NEAR_CONTACT * frame.tol(),
    };
    let best = axis_search(frame, &search, None, stats);
    best.reached.then_some(best.axis)
}

/// Slab shortfall (in multiples of the pair tolerance) beyond which the touching search skips
/// the support-vertex moves, its costly part (60 µs instead of 4–7 µs on overlapping random
/// hulls). A short slab along the first candidates is no proof of overlap, so the widening radii
/// are still read.
const NEAR_CONTACT: f64 = 1.0e6;

/// Rounds of the support-feature search in [`axis_search`], per radius.
const MAX_SUPPORT_ROUNDS: usize = 8;

/// A candidate axis (unit, A frame) with its slab and the vertices supporting each body along it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SlabAxis {
    pub(crate) axis: Vector3<f64>,
    /// `min_B u·y - max_A u·x` (A frame).
    pub(crate) slab: f64,
    /// The axis meets the search's target: for [`best_slab_normal`], its slab proves the
    /// distance to rounding and `b - a` follows it.
    pub(crate) reached: bool,
    /// Vertex of A maximising `u·x`.
    pub(crate) support_a: VertexId,
    /// Vertex of B minimising `u·y`.
    pub(crate) support_b: VertexId,
}

fn widest_slab(
    frame: &PairFrame<'_>,
    axes: Vec<Vector3<f64>>,
    reaches: &dyn Fn(&Vector3<f64>, f64) -> bool,
    stats: &mut QueryStats,
) -> Option<SlabAxis> {
    axes.into_iter().map(|u| slab_axis(frame, u, None, reaches, stats)).fold(None, |best, c| wider(best, Some(c)))
}

/// The slab along `u`, the support climbs starting at `starts` (A's vertex, B's) or at the
/// direction-map hints.
fn slab_axis(
    frame: &PairFrame<'_>,
    u: Vector3<f64>,
    starts: Option<(VertexId, VertexId)>,
    reaches: &dyn Fn(&Vector3<f64>, f64) -> bool,
    stats: &mut QueryStats,
) -> SlabAxis {
    let u_b = frame.dir_to_b(&-u);
    let ((va, steps_a), (vb, steps_b)) = match starts {
        Some((sa, sb)) => (frame.a().support_vertex_from(&u, sa), frame.b().support_vertex_from(&u_b, sb)),
        None => (frame.a().support_vertex(&u), frame.b().support_vertex(&u_b)),
    };
    stats.walk_steps += (steps_a + steps_b) as u32;
    let slab = u.dot(&frame.to_a(frame.b().vertex(vb)).coords) - u.dot(&frame.a().vertex(va).coords);
    SlabAxis { axis: u, slab, reached: reaches(&u, slab), support_a: va, support_b: vb }
}

/// Candidate separating normals (A frame) from vertex `va` of A and vertex `vb` of B: the face
/// normals at each (B's negated) and the cross products of their edges (both signs).
fn vertex_pair_axes(frame: &PairFrame<'_>, va: VertexId, vb: VertexId) -> Vec<Vector3<f64>> {
    // A vertex feature's faces do not depend on the face it was read on.
    candidate_axes(frame, 0, Feature::Vertex(va), 0, Feature::Vertex(vb), None)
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
// The two witness points with their faces, the start axis, the tilt bound and the counters: one
// search, whose inputs do not form a type of their own.
#[allow(clippy::too_many_arguments)]
pub(crate) fn best_slab_normal(
    frame: &PairFrame<'_>,
    pa: &Point3<f64>,
    face_a: FaceId,
    pb: &Point3<f64>,
    face_b: FaceId,
    initial: &Vector3<f64>,
    max_tilt: f64,
    stats: &mut QueryStats,
) -> SlabAxis {
    let gap = pb - pa;
    // A slab this wide proves the distance to rounding, and `b - a` must follow the normal to
    // the points' rounding: a slab short by `8 tol` still admits normals tilted by
    // `sqrt(16 tol / d)`, far more than the witness points allow.
    let target = gap.norm() - 8.0 * frame.tol();
    let search = AxisSearch {
        pa,
        face_a,
        pb_local: &frame.to_b(pb),
        face_b,
        witness_gap: Some(&gap),
        max_tilt,
        target,
        align_tol: 16.0 * frame.tol(),
        give_up_below: f64::NEG_INFINITY,
    };
    axis_search(frame, &search, Some(initial), stats)
}

/// Where [`axis_search`] looks and what it looks for.
struct AxisSearch<'p> {
    /// Witness point on A (A frame) and a face of A containing it.
    pa: &'p Point3<f64>,
    face_a: FaceId,
    /// Witness point on B (B frame) and a face of B containing it.
    pb_local: &'p Point3<f64>,
    face_b: FaceId,
    /// `b - a` (A frame), when the bodies are apart.
    witness_gap: Option<&'p Vector3<f64>>,
    /// Candidates farther than this from the witness direction are not considered.
    max_tilt: f64,
    /// A slab at least this wide ends the search, for an axis that `witness_gap` (when given)
    /// follows to `align_tol`.
    target: f64,
    align_tol: f64,
    /// Below this best slab the support-vertex moves are skipped (they are the costly part, and
    /// a slab this short is not the near-tie they are for); the widening radii are still read.
    give_up_below: f64,
}

/// Features are read at these multiples of the classification tolerance, widening while no
/// candidate reaches the target: two feature pairs equally near to rounding (an edge pair
/// 1e-14 farther than the true one, both running into one vertex 1e-10 away) put the witness a
/// little beyond the first radius from the features whose normal proves the answer.
const WIDENING: [f64; 4] = [1.0, 16.0, 256.0, 4096.0];

/// The candidate axis with the widest slab: first the normals of the witness features (face
/// normals, edge cross products, the witness direction with an edge component removed), then,
/// while the slab falls short of the target, the normals at the vertices supporting the bodies
/// along the best axis so far (at most [`MAX_SUPPORT_ROUNDS`] moves, each strictly widening),
/// then the same at the next radius of [`WIDENING`]. Each candidate costs two support queries;
/// every loop is bounded by the fixed radius list and round count.
fn axis_search(
    frame: &PairFrame<'_>,
    search: &AxisSearch<'_>,
    initial: Option<&Vector3<f64>>,
    stats: &mut QueryStats,
) -> SlabAxis {
    let witness = search.witness_gap.map(normalize_or_zero);
    let compatible = |u: &Vector3<f64>| witness.is_none_or(|w| (u - w).norm() <= search.max_tilt);
    let reaches = |u: &Vector3<f64>, slab: f64| {
        slab >= search.target && search.witness_gap.is_none_or(|g| (g - u * g.norm()).norm() <= search.align_tol)
    };
    // The initial axis usually proves the answer: its support climbs start at the witness
    // faces, so then they only read those vertices' neighbours.
    let starts = (frame.a().face(search.face_a)[0], frame.b().face(search.face_b)[0]);
    let mut best = initial.map(|u| slab_axis(frame, *u, Some(starts), &reaches, stats));
    let reached = |b: &Option<SlabAxis>| b.as_ref().is_some_and(|b| b.reached);
    let mut read: Vec<(Feature, Feature)> = Vec::with_capacity(WIDENING.len());
    for k in WIDENING {
        if reached(&best) {
            break;
        }
        let r = k * frame.feature_tol();
        let features = (
            classify_on_face(frame.a(), search.face_a, search.pa, r),
            classify_on_face(frame.b(), search.face_b, search.pb_local, r),
        );
        if read.contains(&features) {
            continue;
        }
        read.push(features);
        let axes = candidate_axes(frame, search.face_a, features.0, search.face_b, features.1, witness.as_ref());
        best = wider(best, widest_slab(frame, axes.into_iter().filter(|u| compatible(u)).collect(), &reaches, stats));
        for _ in 0..MAX_SUPPORT_ROUNDS {
            let Some(b) = best.as_ref() else { break };
            if b.reached || b.slab < search.give_up_below {
                break;
            }
            let axes =
                vertex_pair_axes(frame, b.support_a, b.support_b).into_iter().filter(|u| compatible(u)).collect();
            match widest_slab(frame, axes, &reaches, stats) {
                Some(next) if (next.reached, next.slab) > (b.reached, b.slab) => best = Some(next),
                _ => break,
            }
        }
    }
    // No candidate at all (a point pair, say): the initial axis, or none, unproven.
    best.unwrap_or(SlabAxis {
        axis: initial.copied().unwrap_or_else(Vector3::zeros),
        slab: f64::NEG_INFINITY,
        reached: false,
        support_a: starts.0,
        support_b: starts.1,
    })
}

/// The better of two axes: one that reaches the search's target over one that does not, then
/// the wider slab.
fn wider(x: Option<SlabAxis>, y: Option<SlabAxis>) -> Option<SlabAxis> {
    match (x, y) {
        (Some(x), Some(y)) => Some(if (y.reached, y.slab) > (x.reached, x.slab) { y } else { x }),
        (x, y) => x.or(y),
    }
}

/// Candidate separating normals (A frame) from feature `feat_a` of A (on `face_a`) and feature
/// `feat_b` of B (on `face_b`): face normals (B's negated), cross products of edges (both signs),
/// and, when `witness` is given, the witness direction with each edge's component removed.
fn candidate_axes(
    frame: &PairFrame<'_>,
    face_a: FaceId,
    feat_a: Feature,
    face_b: FaceId,
    feat_b: Feature,
    witness: Option<&Vector3<f64>>,
) -> Vec<Vector3<f64>> {
    let (a, b) = (frame.a(), frame.b());
    let mut axes: Vec<Vector3<f64>> = Vec::with_capacity(32);
    for f in faces_of_feature_iter(a, face_a, feat_a) {
        axes.push(a.plane(f).normal);
    }
    for g in faces_of_feature_iter(b, face_b, feat_b) {
        axes.push(-frame.dir_to_a(&b.plane(g).normal));
    }
    let edges_a = feature_edges(a, feat_a);
    let edges_b: Vec<Vector3<f64>> = feature_edges(b, feat_b).iter().map(|e| frame.dir_to_a(e)).collect();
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
pub(crate) fn frame_support_a(frame: &PairFrame<'_>, u: &Vector3<f64>, stats: &mut QueryStats) -> f64 {
    let (v, steps) = frame.a().support_vertex(u);
    stats.walk_steps += steps as u32;
    u.dot(&frame.a().vertex(v).coords)
}

/// `max_{x in B} u · x` with `u` and `x` in A's frame.
pub(crate) fn frame_support_b(frame: &PairFrame<'_>, u: &Vector3<f64>, stats: &mut QueryStats) -> f64 {
    let u_b = frame.dir_to_b(u);
    let (v, steps) = frame.b().support_vertex(&u_b);
    stats.walk_steps += steps as u32;
    u.dot(&frame.to_a(frame.b().vertex(v)).coords)
}
