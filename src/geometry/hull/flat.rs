//! Stage 5 for flat clouds: the exact 2D hull of a cloud that lies in a slab of width `2 tol`.

use nalgebra::Point3;
use robust::{orient2d, Coord};

use crate::geometry::polyhedron::{BodyKind, ConvexPolyhedron};

use super::error::HullError;
use super::input::Work;
use super::simplify::simplify_loop;
use super::validation::{build_body, point_body, segment_body, BestBody};
use super::vec3::V3;

/// A flat cloud: exact 2D hull (monotone chain with `orient2d`) in the coordinate plane most
/// aligned with the cloud's plane. Dropping a coordinate is exact and, for a normal whose
/// largest component is at least `1/sqrt(3)`, a bijection of the plane; so the 2D hull is the
/// projection of the cloud's hull. Stored as the loop and its reverse.
pub(super) fn polygon_body(points: &[Point3<f64>], work: &Work, normal: V3) -> Result<ConvexPolyhedron, HullError> {
    let pts = &work.pts;
    let k = (0..3).fold(0, |best, a| if normal[a].abs() > normal[best].abs() { a } else { best });
    let (iu, iv) = ((k + 1) % 3, (k + 2) % 3);
    let uv = |i: u32| Coord { x: pts[i as usize][iu], y: pts[i as usize][iv] };
    let hull = monotone_chain(pts.len(), uv);
    if hull.len() < 3 {
        // Exactly collinear in projection although not within tol of a line in 3D: cannot
        // happen for a genuinely flat cloud; the extreme points still bound it.
        let lo = *hull.first().unwrap_or(&0);
        let hi = *hull.last().unwrap_or(&0);
        return if lo == hi { point_body(points, work) } else { segment_body(points, work, lo, hi) };
    }
    let mut best = BestBody::default();
    for simplify in [true, false] {
        let lp = if simplify { simplify_loop(pts, &hull, work.tol) } else { hull.clone() };
        let rev: Vec<u32> = lp.iter().rev().copied().collect();
        if best.offer(build_body(points, work, BodyKind::Polygon, vec![lp, rev])) {
            break;
        }
    }
    best.finish(work)
}

/// Andrew's monotone chain on points `0..n` given by `uv`, with the exact `orient2d`: a
/// counter-clockwise loop without duplicate or collinear vertices.
fn monotone_chain(n: usize, uv: impl Fn(u32) -> Coord<f64>) -> Vec<u32> {
    let mut order: Vec<u32> = (0..n as u32).collect();
    order.sort_unstable_by(|&a, &b| {
        let (p, q) = (uv(a), uv(b));
        p.x.total_cmp(&q.x).then(p.y.total_cmp(&q.y)).then(a.cmp(&b))
    });
    order.dedup_by(|a, b| {
        let (p, q) = (uv(*a), uv(*b));
        p.x == q.x && p.y == q.y
    });
    if order.len() < 3 {
        return order;
    }
    let mut hull: Vec<u32> = Vec::with_capacity(order.len() + 1);
    let turn_left = |h: &[u32], c: u32| orient2d(uv(h[h.len() - 2]), uv(h[h.len() - 1]), uv(c)) > 0.0;
    for &i in &order {
        while hull.len() >= 2 && !turn_left(&hull, i) {
            hull.pop();
        }
        hull.push(i);
    }
    let lower_len = hull.len() + 1;
    for &i in order.iter().rev().skip(1) {
        while hull.len() >= lower_len && !turn_left(&hull, i) {
            hull.pop();
        }
        hull.push(i);
    }
    hull.pop(); // the first point, repeated
    hull
}
