//! The exhaustive face-pair method (Red, 1983): the least distance over all face pairs, plus the
//! containment and touching decisions formula (3) cannot make. O(F_A · F_B): the oracle for tests
//! and benchmarks, not for production use.
//!
//! To be an independent check on QLDPA it decides containment and touching by brute force
//! (every vertex against every face plane, every candidate separating axis against every vertex)
//! whenever the bodies are small enough for that to be affordable.

use nalgebra::{Isometry3, Point3, Vector3};

use super::contact::classify_common_point;
use super::pair::{normalize_or_zero, PairFrame};
use super::polygon::PolygonDistance;
use super::polyhedron::{BodyKind, ConvexPolyhedron};
use super::result::{ContactStatus, DistanceResult, Exit, QueryStats};

/// Above this many elementary operations the brute-force status decision defers to the local one.
const BRUTE_FORCE_BUDGET: usize = 50_000_000;

/// Distance between two placed bodies by examining every face pair.
pub fn exhaustive_distance(
    a: &ConvexPolyhedron,
    pose_a: &Isometry3<f64>,
    b: &ConvexPolyhedron,
    pose_b: &Isometry3<f64>,
) -> DistanceResult {
    let mut frame = PairFrame::new(a, pose_a, b, pose_b);
    let mut stats = QueryStats::default();
    let mut best: Option<(u32, u32, PolygonDistance)> = None;
    for f in 0..a.num_faces() as u32 {
        for g in 0..b.num_faces() as u32 {
            let pd = frame.face_distance(f, g, &mut stats);
            if best.is_none_or(|(_, _, bp)| pd.dist_sq < bp.dist_sq) {
                best = Some((f, g, pd));
            }
        }
    }
    let Some((fa, fb, pd)) = best else { unreachable!("every body has at least one face") };
    let (tol, touching) = (frame.tol(), frame.touching_tol());
    let contact =
        |frame: &PairFrame<'_>, status: ContactStatus, p: Point3<f64>, normal: Vector3<f64>, stats: QueryStats| {
            let exit = Exit::Exhaustive;
            frame.contact_result(status, &p, &normal, fa, fb, exit, stats)
        };

    // Touching first (a plane through the contact separates), as QLDPA decides it.
    let distance = pd.dist_sq.sqrt();
    if pd.intersecting || distance <= touching {
        let verdict = match brute_force_separation(&frame) {
            Some((sep, u)) if sep >= -touching => Some((ContactStatus::Touching, u)),
            Some(_) => Some((ContactStatus::Overlapping, Vector3::zeros())),
            None => None,
        };
        let (status, normal) = verdict.unwrap_or_else(|| {
            let v = classify_common_point(&frame, &pd.point_a, fa, fb, true, &mut stats);
            (v.status, v.normal)
        });
        if status == ContactStatus::Touching {
            if pd.intersecting {
                return contact(&frame, status, pd.point_a, normal, stats);
            }
            return frame.pair_result(status, &pd.point_a, &pd.point_b, Some(normal), fa, fb, Exit::Exhaustive, stats);
        }
    }
    // Containment: every vertex of one body inside the other (brute force over face planes).
    if a.kind() == BodyKind::Solid && b.vertices().iter().all(|v| a.max_face_height(&frame.to_a(v)) <= tol) {
        return contact(&frame, ContactStatus::ContainedBInA, frame.to_a(b.vertex(0)), Vector3::zeros(), stats);
    }
    if b.kind() == BodyKind::Solid && a.vertices().iter().all(|v| b.max_face_height(&frame.to_b(v)) <= tol) {
        return contact(&frame, ContactStatus::ContainedAInB, *a.vertex(0), Vector3::zeros(), stats);
    }
    if pd.intersecting || distance <= touching {
        return contact(&frame, ContactStatus::Overlapping, pd.point_a, Vector3::zeros(), stats);
    }
    frame.pair_result(ContactStatus::Separated, &pd.point_a, &pd.point_b, None, fa, fb, Exit::Exhaustive, stats)
}

/// Largest separation `min_B u·x - max_A u·x` over all separating-axis candidates (face normals
/// of both bodies, cross products of all edge pairs), scanning every vertex; A's frame. `None` when
/// the bodies are too large for the budget.
fn brute_force_separation(frame: &PairFrame<'_>) -> Option<(f64, Vector3<f64>)> {
    let (a, b) = (frame.a(), frame.b());
    let verts_a: Vec<Point3<f64>> = a.vertices().to_vec();
    let verts_b: Vec<Point3<f64>> = b.vertices().iter().map(|v| frame.to_a(v)).collect();
    let edges = |body: &ConvexPolyhedron, pts: &[Point3<f64>]| -> Vec<Vector3<f64>> {
        let mut out = Vec::new();
        for v in 0..body.num_vertices() as u32 {
            for &w in body.vertex_neighbors(v) {
                if w > v {
                    out.push(pts[w as usize] - pts[v as usize]);
                }
            }
        }
        out
    };
    let ea = edges(a, &verts_a);
    let eb = edges(b, &verts_b);
    let work = (ea.len() * eb.len() + a.num_faces() + b.num_faces()) * (verts_a.len() + verts_b.len());
    if work > BRUTE_FORCE_BUDGET {
        return None;
    }
    let mut axes: Vec<Vector3<f64>> = Vec::new();
    for f in 0..a.num_faces() as u32 {
        axes.push(a.plane(f).normal);
    }
    for g in 0..b.num_faces() as u32 {
        axes.push(-frame.dir_to_a(&b.plane(g).normal));
    }
    for x in &ea {
        for y in &eb {
            let c = normalize_or_zero(&x.cross(y));
            if c != Vector3::zeros() {
                axes.push(c);
                axes.push(-c);
            }
        }
    }
    // Lower-dimensional bodies: also their own edge directions' perpendiculars are covered by
    // the cross products above; a point-point pair has no axis, use the centre line.
    let cl = normalize_or_zero(&(centroid(&verts_b) - centroid(&verts_a)));
    if cl != Vector3::zeros() {
        axes.push(cl);
    }
    let mut best: Option<(f64, Vector3<f64>)> = None;
    for u in axes.into_iter().filter(|u| *u != Vector3::zeros()) {
        let max_a = verts_a.iter().map(|p| u.dot(&p.coords)).fold(f64::NEG_INFINITY, f64::max);
        let min_b = verts_b.iter().map(|p| u.dot(&p.coords)).fold(f64::INFINITY, f64::min);
        let sep = min_b - max_a;
        if best.is_none_or(|(s, _)| sep > s) {
            best = Some((sep, u));
        }
    }
    best
}

fn centroid(pts: &[Point3<f64>]) -> Point3<f64> {
    let mut s = Vector3::zeros();
    for p in pts {
        s += p.coords;
    }
    Point3::from(s / pts.len().max(1) as f64)
}
