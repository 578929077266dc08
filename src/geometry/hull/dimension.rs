//! Stage 4: the affine dimension of the welded cloud at the tolerance (point, segment, flat
//! polygon or solid), with the extreme points each case starts from.

use robust::orient3d;

use super::input::Work;
use super::vec3::{coord3, cross, cross_accurate, dot, norm, scale, sub, V3};

pub(super) enum Dimension {
    Point,
    /// Representatives with the smallest and largest projection on the line.
    Segment {
        lo: u32,
        hi: u32,
    },
    /// Unit normal of the plane the cloud is flat in.
    Polygon {
        normal: V3,
    },
    /// Four representatives spanning a tetrahedron of non-zero (exact) volume.
    Solid {
        simplex: [u32; 4],
    },
}

/// Index of the representative maximising `f`.
fn argmax(n: usize, f: impl Fn(usize) -> f64) -> usize {
    let mut best = 0;
    let mut best_v = f64::NEG_INFINITY;
    for i in 0..n {
        let v = f(i);
        if v > best_v {
            best_v = v;
            best = i;
        }
    }
    best
}

/// Farthest-point construction: `p0` far from an arbitrary point, `p1` farthest from `p0`,
/// `p2` farthest from their line, then the cloud's thickness along the normal of that plane.
/// Each distance is computed from well-separated points, so its rounding error is a few ulps of
/// the coordinates, far below the tolerance: a cloud with 1e-9 relative noise is a solid, a
/// rotated exactly-planar cloud is flat.
pub(super) fn detect_dimension(work: &Work) -> Dimension {
    let pts = &work.pts;
    let n = pts.len();
    let tol = work.tol;
    if n <= 1 {
        return Dimension::Point;
    }
    let s = pts[0];
    let i0 = argmax(n, |i| norm(sub(pts[i], s)));
    let p0 = pts[i0];
    let i1 = argmax(n, |i| norm(sub(pts[i], p0)));
    let p1 = pts[i1];
    let d = sub(p1, p0);
    let dl = norm(d);
    // (Finite inputs: no NaN can reach these comparisons.)
    if dl <= tol {
        return Dimension::Point;
    }
    let line_dist = |p: V3| norm(cross(sub(p, p0), d)) / dl;
    let i2 = argmax(n, |i| line_dist(pts[i]));
    if line_dist(pts[i2]) <= tol {
        let lo = argmax(n, |i| -dot(pts[i], d));
        let hi = argmax(n, |i| dot(pts[i], d));
        let (lo, hi) = if lo == hi { (i0, i1) } else { (lo, hi) };
        return Dimension::Segment { lo: lo as u32, hi: hi as u32 };
    }
    // The accurate cross product keeps the normal perpendicular to the line even when p2 is
    // barely off it; heights are then accurate to a few eps * magnitude.
    let nrm = cross_accurate(d, sub(pts[i2], p0));
    let normal = scale(nrm, 1.0 / norm(nrm));
    let height = |i: usize| dot(normal, sub(pts[i], p0));
    let (mut hmin, mut hmax) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..n {
        let h = height(i);
        hmin = hmin.min(h);
        hmax = hmax.max(h);
    }
    if hmax - hmin <= 2.0 * tol {
        return Dimension::Polygon { normal };
    }
    // The farthest point from the plane; the exact predicate has the last word (a point exactly
    // in the plane cannot start a tetrahedron, whatever its float height says).
    let pt = |i: usize| coord3(pts[i]);
    let off_plane = |i: usize| orient3d(pt(i0), pt(i1), pt(i2), pt(i)) != 0.0;
    let i3 = argmax(n, |i| if off_plane(i) { height(i).abs() } else { f64::NEG_INFINITY });
    if !off_plane(i3) {
        return Dimension::Polygon { normal };
    }
    Dimension::Solid { simplex: [i0 as u32, i1 as u32, i2 as u32, i3 as u32] }
}
