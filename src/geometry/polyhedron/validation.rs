//! What a valid body is: one check, [`ConvexPolyhedron::check`], with a [`Slack`] that says how
//! much numerical room it grants. Tests and start-up checks call it through
//! [`ConvexPolyhedron::validate`] (a fixed number of tolerances); the hull builder calls it on
//! every candidate body with each face's plane error granted on top.

use nalgebra::Point3;

use super::{BodyKind, ConvexPolyhedron, FaceId, TopologyError};

/// Above this `V * F` a check that grants plane errors tests convexity locally (across each
/// edge) instead of every vertex against every plane: the hull builder checks every candidate
/// this way and must stay fast on hulls of a million points.
const FULL_CHECK_LIMIT: usize = 1 << 23;

/// The room a validity check grants a body, in units of its [`ConvexPolyhedron::tolerance`]
/// (itself a length in the body's local frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Slack {
    /// How far a vertex may lie off the plane of a face it belongs to (planarity) or above the
    /// plane of any face of a solid (convexity), in tolerances. Values below 1 count as 1: the
    /// tolerance is what "on a plane" means. Infinite: only measure (see
    /// [`ConvexPolyhedron::check`]).
    pub tolerances: f64,
    /// Whether each face is also granted the rounding error of its own float plane: a vertex
    /// at distance `d` from the face's vertex mean may be `angle * d` farther off, `angle` being
    /// [`ConvexPolyhedron::plane_angle_error`] (radians). Newell's normal of an exact but skinny
    /// face (a rotated 1 x 0.001 rod) is off by more than any fixed slack covers; with this grant
    /// such a body is valid. Convexity is then checked locally on bodies with `V * F` above
    /// [`FULL_CHECK_LIMIT`] (local convexity of a closed surface implies global convexity).
    pub plane_error: bool,
}

impl Slack {
    /// `tolerances` and nothing else: what [`ConvexPolyhedron::validate`] grants.
    pub(crate) const fn fixed(tolerances: f64) -> Self {
        Slack { tolerances, plane_error: false }
    }

    /// `tolerances` plus each face's own plane error: what the hull builder grants.
    pub(crate) const fn with_plane_error(tolerances: f64) -> Self {
        Slack { tolerances, plane_error: true }
    }
}

impl ConvexPolyhedron {
    /// Full topology check: closed (every edge in exactly two faces, opposite directions),
    /// Euler's formula, planar faces, outward normals, convexity (every vertex below every face
    /// plane within `slack` times the body's tolerance). O(V·F): for tests and start-up checks.
    pub fn validate(&self, slack: f64) -> Result<(), TopologyError> {
        self.check(Slack::fixed(slack)).map(|_| ())
    }

    /// Checks that the body is valid within `slack`, and measures how close it is to the limit.
    ///
    /// Whatever the slack, a valid body is closed (checked by [`Self::from_faces`]), a solid
    /// satisfies Euler's formula and has outward normals (the centroid strictly below every face
    /// plane, up to the plane's own error when granted: beyond that a face is inside out, which
    /// no slack repairs), and a polygon's two faces are opposite copies of one loop. Within the
    /// slack, every vertex of a face lies on its plane and, for a solid, every vertex lies below
    /// every face plane.
    ///
    /// Returns the excess: the largest height of a vertex off its face plane or above any face
    /// plane, less the plane errors granted, in tolerances (at least 0; 0 for points and
    /// segments). The first vertex beyond the slack is a [`TopologyError::NotPlanar`] or
    /// [`TopologyError::NotConvex`] error; other errors are structural.
    pub(crate) fn check(&self, slack: Slack) -> Result<f64, TopologyError> {
        let tol = self.tolerance * slack.tolerances.max(1.0);
        match self.kind {
            BodyKind::Point | BodyKind::Segment => return Ok(0.0),
            BodyKind::Polygon => {
                let (f0, f1) = (self.face(0), self.face(1));
                let rev: Vec<u32> = f1.iter().rev().copied().collect();
                let same = (0..f0.len()).any(|s| (0..f0.len()).all(|i| f0[(i + s) % f0.len()] == rev[i]));
                if f0.len() != f1.len() || !same {
                    return Err(TopologyError::FaceCount {
                        kind: self.kind,
                        expected: "two opposite copies of one polygon",
                        got: 2,
                    });
                }
            }
            BodyKind::Solid => {
                let v = self.vertices.len();
                let e = self.num_edges();
                let f = self.num_faces();
                let chi = v as i64 - e as i64 + f as i64;
                if chi != 2 {
                    return Err(TopologyError::Euler { v, e, f, chi });
                }
            }
        }
        let nf = self.num_faces();
        let solid = self.kind == BodyKind::Solid;
        // Per face, when granted: its plane's angular error and its vertex mean.
        let face_error: Vec<(f64, Point3<f64>)> = if slack.plane_error {
            (0..nf as FaceId)
                .map(|f| {
                    let ids = self.face(f);
                    let c = ids
                        .iter()
                        .fold(Point3::origin(), |acc: Point3<f64>, &v| acc + self.vertices[v as usize].coords)
                        / ids.len() as f64;
                    (self.plane_angle_error(f), c)
                })
                .collect()
        } else {
            Vec::new()
        };
        // The height of `p` above (or off) face `f` that its plane's error explains.
        let granted = |f: usize, p: &Point3<f64>| {
            if slack.plane_error {
                let (angle, c) = face_error[f];
                angle * (p - c).norm()
            } else {
                0.0
            }
        };
        let full = !slack.plane_error || self.vertices.len().saturating_mul(nf) <= FULL_CHECK_LIMIT;
        // Largest height beyond the granted error (a length; at most `tol` on success).
        let mut worst: f64 = 0.0;
        for f in 0..nf {
            let plane = self.planes[f];
            for &vid in self.face(f as u32) {
                let p = &self.vertices[vid as usize];
                let h = plane.height(p);
                let beyond = h.abs() - granted(f, p);
                if beyond > tol {
                    return Err(TopologyError::NotPlanar { face: f, vertex: vid, height: h, tolerance: tol });
                }
                worst = worst.max(beyond);
            }
            if solid {
                let hc = plane.height(&self.centroid);
                if hc >= 0.0 && hc >= granted(f, &self.centroid) {
                    return Err(TopologyError::InwardNormal { face: f, height: hc });
                }
                if full {
                    for (vi, p) in self.vertices.iter().enumerate() {
                        let h = plane.height(p);
                        let beyond = h - granted(f, p);
                        if beyond > tol {
                            return Err(TopologyError::NotConvex { face: f, vertex: vi, height: h, tolerance: tol });
                        }
                        worst = worst.max(beyond);
                    }
                }
            }
        }
        if solid && !full {
            // Local convexity: across each edge `v[j] -> v[j+1]` of face `g`, the vertices of `g`
            // next to that edge must be below the plane of the face `f` on the other side.
            for g in 0..nf as FaceId {
                let gl = self.face(g);
                let m = gl.len();
                for (j, &f) in self.face_edge_opposites(g).iter().enumerate() {
                    for w in [gl[(j + 2) % m], gl[(j + m - 1) % m]] {
                        let p = &self.vertices[w as usize];
                        let h = self.planes[f as usize].height(p);
                        let beyond = h - granted(f as usize, p);
                        if beyond > tol {
                            return Err(TopologyError::NotConvex {
                                face: f as usize,
                                vertex: w as usize,
                                height: h,
                                tolerance: tol,
                            });
                        }
                        worst = worst.max(beyond);
                    }
                }
            }
        }
        Ok(worst / self.tolerance)
    }

    /// Bound on the angular error (radians) of the float normal [`Self::from_faces`] computes for
    /// face `f` (Newell's method in f64): each Newell term carries an absolute error of a few
    /// `eps * |edge| * magnitude`, against a normal of length twice the area. A vertex at distance
    /// `d` from the face centroid may therefore appear `angle * d` off the plane for purely
    /// numerical reasons; for a skinny face this exceeds any fixed tolerance although the face is
    /// exact. Infinite for a face without area.
    pub(crate) fn plane_angle_error(&self, f: FaceId) -> f64 {
        let pts = &self.vertices;
        let ids = self.face(f);
        let k = ids.len();
        let c =
            ids.iter().fold(Point3::origin(), |acc: Point3<f64>, &v| acc + pts[v as usize].coords) / k.max(1) as f64;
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
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The unit cube with vertex 7 lifted by `lift` along z: three faces bent by `lift`.
    fn bent_cube(lift: f64) -> ConvexPolyhedron {
        let mut v: Vec<Point3<f64>> =
            (0..8).map(|i| Point3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64)).collect();
        v[7].z += lift;
        let faces: Vec<Vec<u32>> = crate::geometry::shapes::BOX_FACES.iter().map(|f| f.to_vec()).collect();
        ConvexPolyhedron::from_faces(BodyKind::Solid, v, &faces).unwrap()
    }

    #[test]
    fn validate_accepts_exactly_up_to_the_measured_excess() {
        assert_eq!(bent_cube(0.0).check(Slack::fixed(1.0)), Ok(0.0));
        let tol = bent_cube(0.0).tolerance();
        let bent = bent_cube(20.0 * tol);
        let excess = bent.check(Slack::fixed(f64::INFINITY)).unwrap();
        assert!(excess > 1.0 && excess < 20.0, "excess {excess}");
        for slack in [1.0, 2.0, 4.0, 8.0, 16.0, 64.0] {
            assert_eq!(bent.validate(slack).is_ok(), excess <= slack, "slack {slack}, excess {excess}");
        }
        assert!(matches!(bent.validate(1.0), Err(TopologyError::NotPlanar { .. } | TopologyError::NotConvex { .. })));
        // Granting each face its plane error can only lower the excess.
        let granted = bent.check(Slack::with_plane_error(f64::INFINITY)).unwrap();
        assert!(granted <= excess, "{granted} > {excess}");
    }
}
