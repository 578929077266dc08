//! Conservative hull simplification: a polyhedron with fewer vertices that **contains** the exact
//! hull, so distances only get smaller (never overstated), by at most the reported bound.
//!
//! The simplified body is an intersection of supporting half-spaces of the exact hull `H`: the six
//! planes of its bounding box to start with, then, one at a time, the face plane of `H` that cuts
//! off most of the current worst vertex (the vertex farthest outside `H`). Any set of supporting
//! half-spaces contains `H`, so every intermediate body is conservative. The vertices of the
//! intersection come from the convex hull of the planes' polar duals about `H`'s centroid. The
//! loop stops at the vertex budget (the last body within budget is kept) or when the bound is
//! reached.
//!
//! The bound is the Hausdorff distance from the simplified body `S` to `H`, the largest distance
//! from a point of `S` to `H`; the distance to a convex set is convex, so the maximum is at a
//! vertex of `S` and is computed exactly (point to face polygons). Planes are pushed out by a
//! rounding margin (included in the bound) and containment is checked on every vertex of `H`.

use nalgebra::{Point3, Vector3};

use crate::geometry::{convex_hull, BodyKind, ConvexPolyhedron};

/// What simplification did to one hull.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SimplifyReport {
    pub vertices_before: usize,
    pub faces_before: usize,
    pub vertices_after: usize,
    pub faces_after: usize,
    /// Every point of the simplified hull is within this distance of the exact hull (metres);
    /// 0 when the hull was kept.
    pub bound: f64,
    /// Why the exact hull was kept, if it was.
    pub kept_exact: Option<String>,
}

/// Target of a simplification.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimplifyTarget {
    /// At most this many vertices (>= 8).
    pub max_vertices: Option<usize>,
    /// Stop once the bound is at most this.
    pub tolerance: Option<f64>,
}

/// Distance from `p` to the convex polygon `poly` (vertices in order, planar).
fn point_polygon_distance(p: &Point3<f64>, poly: &[Point3<f64>], normal: &Vector3<f64>) -> f64 {
    // Inside the polygon's prism: the plane distance.
    let n = poly.len();
    let mut inside = true;
    for i in 0..n {
        let a = poly[i];
        let b = poly[(i + 1) % n];
        if (b - a).cross(&(p - a)).dot(normal) < 0.0 {
            inside = false;
            break;
        }
    }
    if inside {
        return normal.dot(&(p - poly[0])).abs();
    }
    let mut best = f64::INFINITY;
    for i in 0..n {
        let a = poly[i];
        let b = poly[(i + 1) % n];
        let ab = b - a;
        let t = if ab.norm_squared() > 0.0 { ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0) } else { 0.0 };
        best = best.min((a + ab * t - p).norm());
    }
    best
}

/// Exact distance from `p` to the solid `h` (0 inside).
pub fn distance_to_hull(h: &ConvexPolyhedron, p: &Point3<f64>) -> f64 {
    if h.max_face_height(p) <= 0.0 {
        return 0.0;
    }
    (0..h.num_faces() as u32)
        .filter(|&f| h.plane(f).height(p) > 0.0)
        .map(|f| point_polygon_distance(p, h.face_points(f), &h.plane(f).normal))
        .fold(f64::INFINITY, f64::min)
}

/// Vertices of `{x : n_i · (x - c) <= d_i}` (bounded, `d_i > 0`) via the dual hull.
fn intersection_vertices(c: &Point3<f64>, planes: &[(Vector3<f64>, f64)]) -> Option<Vec<Point3<f64>>> {
    let dual: Vec<Point3<f64>> = planes.iter().map(|(n, d)| Point3::from(n / *d)).collect();
    let dh = convex_hull(&dual).ok()?;
    if dh.kind() != BodyKind::Solid {
        return None;
    }
    let mut out = Vec::with_capacity(dh.num_faces());
    for pl in dh.planes() {
        if pl.offset.is_nan() || pl.offset <= 0.0 {
            return None; // the origin is not inside the dual: unbounded
        }
        out.push(c + pl.normal / pl.offset);
    }
    Some(out)
}

fn keep(h: &ConvexPolyhedron, why: &str) -> (ConvexPolyhedron, SimplifyReport) {
    (
        h.clone(),
        SimplifyReport {
            vertices_before: h.num_vertices(),
            faces_before: h.num_faces(),
            vertices_after: h.num_vertices(),
            faces_after: h.num_faces(),
            bound: 0.0,
            kept_exact: Some(why.to_string()),
        },
    )
}

/// Simplifies `h` conservatively towards `target`; returns the body to use and the report.
pub fn simplify_hull(h: &ConvexPolyhedron, target: &SimplifyTarget) -> (ConvexPolyhedron, SimplifyReport) {
    if h.kind() != BodyKind::Solid {
        return keep(h, "not a solid");
    }
    let budget = target.max_vertices.unwrap_or(usize::MAX);
    let tol = target.tolerance.unwrap_or(0.0);
    if h.num_vertices() <= budget && target.tolerance.is_none() {
        return keep(h, "already within the vertex budget");
    }
    let c = *h.centroid();
    let margin = 1e-9 * h.size().max(h.magnitude());
    // Seed: the six planes of the bounding box (a richer k-DOP seed spends the vertex budget on
    // planes that are not the exact hull's and measured worse).
    let (lo, hi) = h.aabb();
    let mut planes: Vec<(Vector3<f64>, f64)> = Vec::new();
    for k in 0..3 {
        let mut e = Vector3::zeros();
        e[k] = 1.0;
        planes.push((e, hi[k] - c[k] + margin));
        planes.push((-e, c[k] - lo[k] + margin));
    }
    if planes.iter().any(|(_, d)| d.is_nan() || *d <= 0.0) {
        return keep(h, "degenerate bounding box");
    }
    let mut used = vec![false; h.num_faces()];
    let mut best: Option<Vec<Point3<f64>>> = None;
    for _ in 0..=h.num_faces() {
        let Some(verts) = intersection_vertices(&c, &planes) else { break };
        if verts.len() > budget {
            break;
        }
        // Worst vertex by the largest plane violation (a cheap proxy of its distance to h).
        let mut worst: Option<(usize, f64)> = None;
        let mut worst_dist = 0.0f64;
        for v in &verts {
            let mut fbest = None;
            let mut hbest = 0.0;
            for (f, &f_used) in used.iter().enumerate() {
                let ht = h.plane(f as u32).height(v);
                if ht > hbest && !f_used {
                    hbest = ht;
                    fbest = Some(f);
                }
            }
            if let Some(f) = fbest {
                if hbest > worst_dist {
                    worst_dist = hbest;
                    worst = Some((f, hbest));
                }
            }
        }
        let done = worst.is_none() || (target.tolerance.is_some() && bound_of(h, &verts, margin) <= tol);
        best = Some(verts);
        if done {
            break;
        }
        let (f, _) = worst.unwrap();
        used[f] = true;
        let pl = h.plane(f as u32);
        planes.push((pl.normal, pl.offset - pl.normal.dot(&c.coords) + margin));
    }
    let Some(verts) = best else { return keep(h, "no simplified body within the vertex budget") };
    let Ok(s) = convex_hull(&verts) else { return keep(h, "the simplified body could not be built") };
    if s.kind() != BodyKind::Solid || s.num_vertices() >= h.num_vertices() {
        return keep(h, "simplification would not reduce the vertex count");
    }
    // Containment check: every vertex of h inside s (to s's rounding tolerance).
    let slack = s.tolerance() * 4.0;
    if h.vertices().iter().any(|v| s.max_face_height(v) > slack) {
        return keep(h, "containment check failed");
    }
    let bound = bound_of(h, s.vertices(), margin);
    let report = SimplifyReport {
        vertices_before: h.num_vertices(),
        faces_before: h.num_faces(),
        vertices_after: s.num_vertices(),
        faces_after: s.num_faces(),
        bound,
        kept_exact: None,
    };
    (s, report)
}

fn bound_of(h: &ConvexPolyhedron, verts: &[Point3<f64>], margin: f64) -> f64 {
    verts.iter().map(|v| distance_to_hull(h, v)).fold(0.0, f64::max) + margin
}
