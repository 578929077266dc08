//! Small vector helpers on plain `[f64; 3]` arrays (the hot loops avoid nalgebra's generic
//! machinery), with the two measures several stages share: point-segment distance and Newell's
//! normal of a loop.

use robust::Coord3D;

pub(super) type V3 = [f64; 3];

#[inline]
pub(super) fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline]
pub(super) fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
#[inline]
pub(super) fn scale(a: V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
#[inline]
pub(super) fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline]
pub(super) fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
/// `a * b - c * d` with Kahan's fused-multiply-add algorithm: accurate to a couple of ulps of
/// the *result*, where the naive formula errs by ulps of the products (fatal when they cancel).
#[inline]
fn diff_of_products(a: f64, b: f64, c: f64, d: f64) -> f64 {
    let w = c * d;
    let e = (-c).mul_add(d, w);
    let f = a.mul_add(b, -w);
    f + e
}
/// Cross product with each component accurate to its own magnitude: for nearly parallel `a`
/// and `b` the result stays perpendicular to both to within `eps * |a| * |b|`, which the
/// naive formula does not guarantee.
#[inline]
pub(super) fn cross_accurate(a: V3, b: V3) -> V3 {
    [
        diff_of_products(a[1], b[2], a[2], b[1]),
        diff_of_products(a[2], b[0], a[0], b[2]),
        diff_of_products(a[0], b[1], a[1], b[0]),
    ]
}
#[inline]
pub(super) fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}
#[inline]
pub(super) fn coord3(p: V3) -> Coord3D<f64> {
    Coord3D {
        x: p[0],
        y: p[1],
        z: p[2],
    }
}

/// Distance from `p` to the segment `a`-`b` (to `a` if the segment is degenerate).
pub(super) fn segment_distance(p: V3, a: V3, b: V3) -> f64 {
    let d = sub(b, a);
    let ap = sub(p, a);
    let dd = dot(d, d);
    let t = if dd > 0.0 {
        (dot(ap, d) / dd).clamp(0.0, 1.0)
    } else {
        0.0
    };
    norm(sub(ap, scale(d, t)))
}

/// Newell's normal and vertex mean of a loop, computed exactly as
/// [`ConvexPolyhedron::from_faces`](crate::geometry::ConvexPolyhedron::from_faces) does, so that
/// local checks see the planes the body will have.
pub(super) fn newell(pts: &[V3], ids: &[u32]) -> (V3, V3) {
    let mut n = [0.0; 3];
    let mut c = [0.0; 3];
    for i in 0..ids.len() {
        let p = pts[ids[i] as usize];
        let q = pts[ids[(i + 1) % ids.len()] as usize];
        n[0] += (p[1] - q[1]) * (p[2] + q[2]);
        n[1] += (p[2] - q[2]) * (p[0] + q[0]);
        n[2] += (p[0] - q[0]) * (p[1] + q[1]);
        c = add(c, p);
    }
    (n, scale(c, 1.0 / ids.len().max(1) as f64))
}
