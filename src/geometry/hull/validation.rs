//! Stage 7: candidate bodies built from loops of representatives, the check each candidate must
//! pass, and the choice among them.

use nalgebra::Point3;

use crate::geometry::polyhedron::{BodyKind, ConvexPolyhedron, TopologyError};

use super::error::{body_error, HullError};
use super::input::Work;
use super::NONE;

/// Slack (in tolerances) with which a finished body is accepted: what callers validate with.
/// The float planes of [`ConvexPolyhedron`] (Newell's method) carry an error of about
/// `eps * magnitude * length / width` for a face, so genuinely skinny faces need this room.
const CHECK_SLACK: f64 = 4.0;

/// Above this `V * F` the O(V F) [`ConvexPolyhedron::validate`] is replaced by local checks.
const FULL_VALIDATE_LIMIT: usize = 1 << 23;

/// Builds a body from loops of representative ids: keeps only the representatives used,
/// numbered in representative order, with their original (bitwise) coordinates.
pub(super) fn build_body(
    points: &[Point3<f64>],
    work: &Work,
    kind: BodyKind,
    mut loops: Vec<Vec<u32>>,
) -> Result<ConvexPolyhedron, TopologyError> {
    let mut new_id = vec![NONE; work.pts.len()];
    for l in &loops {
        for &v in l {
            new_id[v as usize] = 0;
        }
    }
    let mut vertices = Vec::new();
    for (r, id) in new_id.iter_mut().enumerate() {
        if *id == 0 {
            *id = vertices.len() as u32;
            vertices.push(points[work.orig[r] as usize]);
        }
    }
    for l in &mut loops {
        for v in l.iter_mut() {
            *v = new_id[*v as usize];
        }
    }
    ConvexPolyhedron::from_faces(kind, vertices, &loops)
}

pub(super) fn point_body(points: &[Point3<f64>], work: &Work) -> Result<ConvexPolyhedron, HullError> {
    Ok(build_body(points, work, BodyKind::Point, vec![vec![0]])?)
}

pub(super) fn segment_body(points: &[Point3<f64>], work: &Work, lo: u32, hi: u32) -> Result<ConvexPolyhedron, HullError> {
    Ok(build_body(points, work, BodyKind::Segment, vec![vec![lo, hi]])?)
}

/// Bound on the angular error (radians) of the float normal [`ConvexPolyhedron::from_faces`]
/// computes for a face with vertices `ids` (Newell's method in f64): each Newell term carries an
/// absolute error of a few `eps * |edge| * magnitude`, against a normal of length twice the area.
/// A vertex at distance `d` from the face centroid may therefore appear `angle * d` off the plane
/// for purely numerical reasons; for a skinny face this exceeds any fixed tolerance although the
/// face is exact. Infinite for a face without area.
pub(super) fn plane_angle_error(pts: &[Point3<f64>], ids: &[u32]) -> f64 {
    let k = ids.len();
    let c = ids
        .iter()
        .fold(Point3::origin(), |acc: Point3<f64>, &v| acc + pts[v as usize].coords)
        / k.max(1) as f64;
    let mut area2 = nalgebra::Vector3::zeros();
    let mut perimeter = 0.0;
    let mut magnitude: f64 = 0.0;
    for i in 0..k {
        let p = pts[ids[i] as usize];
        let q = pts[ids[(i + 1) % k] as usize];
        area2 += (p - c).cross(&(q - c));
        perimeter += (q - p).norm();
        magnitude = magnitude.max(p.coords.amax());
    }
    let area2 = area2.norm();
    if area2 > 0.0 {
        8.0 * f64::EPSILON * magnitude * perimeter / area2
    } else {
        f64::INFINITY
    }
}

/// How far a flat or solid body is from passing [`ConvexPolyhedron::validate`], in units of its
/// tolerance, once each face is granted the numerical error of its own plane
/// ([`plane_angle_error`]): planarity of every face, and convexity (every vertex below every face
/// plane when `V * F` is small, otherwise every vertex next to an edge of the face; local
/// convexity of a closed surface implies global convexity). Structural failures (Euler's
/// formula, inward normals, a polygon's two faces not opposite) are errors.
pub(super) fn body_excess(poly: &ConvexPolyhedron) -> Result<f64, TopologyError> {
    let (nv, nf) = (poly.num_vertices(), poly.num_faces());
    let full = nv.saturating_mul(nf) <= FULL_VALIDATE_LIMIT;
    match poly.kind() {
        BodyKind::Point | BodyKind::Segment => return Ok(0.0),
        BodyKind::Polygon => poly.validate(f64::INFINITY)?,
        BodyKind::Solid => {
            let e = poly.num_edges();
            let chi = nv as i64 - e as i64 + nf as i64;
            if chi != 2 {
                return Err(TopologyError::Euler { v: nv, e, f: nf, chi });
            }
        }
    }
    let tol = poly.tolerance();
    let pts = poly.vertices();
    let solid = poly.kind() == BodyKind::Solid;
    // Per face: its plane's angular error and its vertex mean; planarity on the way.
    let mut worst: f64 = 0.0;
    let mut face_info: Vec<(f64, Point3<f64>)> = Vec::with_capacity(nf);
    for f in 0..nf as u32 {
        let ids = poly.face(f);
        let angle = plane_angle_error(pts, ids);
        let c = ids
            .iter()
            .fold(Point3::origin(), |acc: Point3<f64>, &v| acc + pts[v as usize].coords)
            / ids.len() as f64;
        let plane = poly.plane(f);
        for &v in ids {
            let p = &pts[v as usize];
            worst = worst.max((plane.height(p).abs() - angle * (p - c).norm()).max(0.0) / tol);
        }
        face_info.push((angle, c));
    }
    if !solid {
        return Ok(worst);
    }
    // Outward normals: the centroid strictly below every plane, up to the plane's own error
    // (beyond that a face is inside out, which no slack repairs).
    for (f, &(angle, c)) in face_info.iter().enumerate() {
        let hc = poly.plane(f as u32).height(poly.centroid());
        if hc >= 0.0 && hc >= angle * (poly.centroid() - c).norm() {
            return Err(TopologyError::InwardNormal { face: f, height: hc });
        }
    }
    let excess = |f: u32, p: &Point3<f64>| {
        let (angle, c) = face_info[f as usize];
        (poly.plane(f).height(p) - angle * (p - c).norm()).max(0.0) / tol
    };
    if full {
        for f in 0..nf as u32 {
            for p in pts {
                worst = worst.max(excess(f, p));
            }
        }
        return Ok(worst);
    }
    // Local convexity: across each edge `v[j] -> v[j+1]` of face `g`, the vertices of `g` next
    // to that edge must be below the plane of the face `f` on the other side.
    for g in 0..nf as u32 {
        let gl = poly.face(g);
        let m = gl.len();
        for (j, &f) in poly.face_edge_opposites(g).iter().enumerate() {
            for w in [gl[(j + 2) % m], gl[(j + m - 1) % m]] {
                worst = worst.max(excess(f, &pts[w as usize]));
            }
        }
    }
    Ok(worst)
}

/// Keeps the best of a sequence of candidate bodies: the first whose excess is within
/// [`CHECK_SLACK`] wins; otherwise the one with the smallest excess (its faces are as exact as
/// the input allows, only the float planes of skinny faces are off); structural failures are
/// remembered for the error report.
#[derive(Default)]
pub(super) struct BestBody {
    best: Option<(f64, ConvexPolyhedron)>,
    last_err: Option<TopologyError>,
}

impl BestBody {
    /// Offers a candidate; `true` if it is good enough to stop.
    pub(super) fn offer(&mut self, candidate: Result<ConvexPolyhedron, TopologyError>) -> bool {
        let poly = match candidate {
            Ok(poly) => poly,
            Err(e) => {
                self.last_err = Some(e);
                return false;
            }
        };
        match body_excess(&poly) {
            Ok(x) => {
                let good = x <= CHECK_SLACK;
                if self.best.as_ref().is_none_or(|(bx, _)| x < *bx) {
                    self.best = Some((x, poly));
                }
                good
            }
            Err(e) => {
                self.last_err = Some(e);
                false
            }
        }
    }

    pub(super) fn finish(self, work: &Work) -> Result<ConvexPolyhedron, HullError> {
        match self.best {
            Some((_, poly)) => Ok(poly),
            None => Err(body_error(
                work,
                self.last_err.unwrap_or(TopologyError::DegenerateNormal { face: 0 }),
            )),
        }
    }
}
