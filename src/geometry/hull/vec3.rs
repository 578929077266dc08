//! Small vector helpers on plain `[f64; 3]` arrays (the hot loops avoid nalgebra's generic
//! machinery), and the point-segment distance several stages share.

use nalgebra::Point3;
use robust::Coord3D;

use crate::geometry::numerics;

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
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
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
    Coord3D { x: p[0], y: p[1], z: p[2] }
}

/// Distance from `p` to the segment `a`-`b` (to `a` if the segment is degenerate): the one
/// point-segment kernel of the geometry ([`numerics::point_segment`]) on working coordinates.
#[inline]
pub(super) fn segment_distance(p: V3, a: V3, b: V3) -> f64 {
    numerics::point_segment(&Point3::from(p), &Point3::from(a), &Point3::from(b)).2.sqrt()
}
