//! The few numeric kernels the geometry would otherwise write several times: Newell's normal of a
//! vertex loop, the nearest point of a segment to a point, and the multiples of a rounding
//! tolerance, each named for the decision it makes.
//!
//! The kernels take their points through a closure (`vertex(i)`, `i < k`) so that a loop can be a
//! slice of points or a list of indices into a point table, in nalgebra or array coordinates:
//! `|i| pts[ids[i] as usize].coords`, `|i| Vector3::from(pts[ids[i] as usize])`. The closures
//! are inlined; nothing is allocated.

use nalgebra::{Point3, Vector3};

/// Distances at or below this multiple of a pair's rounding tolerance are contact: the bodies
/// touch to rounding (a separating slab may then be short by as much), and a local proof of a
/// positive distance is not attempted.
pub const TOUCHING: f64 = 4.0;

/// Radius (in multiples of the rounding tolerance) within which a witness point is read as lying
/// on a vertex or an edge of its face when a result is assembled or proven: the features that
/// fix its normal.
pub const WITNESS_FEATURE: f64 = 16.0;

/// Radius (in multiples of the rounding tolerance) within which a point is read as lying on a
/// vertex or an edge when choosing the faces to scan next. Classifying generously only costs a
/// few extra polygon distances (a face is scanned that need not be), while classifying too
/// tightly could skip a face that matters; so the margin is wide.
pub const FEATURE_CLASSIFICATION: f64 = 1024.0;

/// Vertex mean of the loop `vertex(0), ..., vertex(k - 1)` (`k >= 1`): the sum divided by `k`.
#[inline]
pub fn loop_mean(k: usize, vertex: impl Fn(usize) -> Vector3<f64>) -> Vector3<f64> {
    let mut c: Vector3<f64> = Vector3::zeros();
    for i in 0..k {
        c += vertex(i);
    }
    c / k as f64
}

/// Newell's unit normal of the closed loop `vertex(0), ..., vertex(k - 1)`, computed on
/// coordinates relative to `reference`; `None` when the loop has no area (or overflows).
///
/// Newell's sums are robust for nearly degenerate loops, and their products
/// `(p_y - q_y)(p_z + q_z)` carry rounding of `|p + q|`: relative to a point of the loop that is
/// the loop's size instead of its distance from the origin. The vertex mean ([`loop_mean`]) is
/// the most accurate reference, and the one the face planes of a
/// [`ConvexPolyhedron`](super::ConvexPolyhedron) are computed with; a vertex of the loop is
/// accurate to a factor of two and costs no extra pass.
#[inline]
pub fn newell_normal(
    k: usize,
    vertex: impl Fn(usize) -> Vector3<f64>,
    reference: &Vector3<f64>,
) -> Option<Vector3<f64>> {
    let mut n: Vector3<f64> = Vector3::zeros();
    for i in 0..k {
        let p = vertex(i) - reference;
        let q = vertex(if i + 1 == k { 0 } else { i + 1 }) - reference;
        n.x += (p.y - q.y) * (p.z + q.z);
        n.y += (p.z - q.z) * (p.x + q.x);
        n.z += (p.x - q.x) * (p.y + q.y);
    }
    let len = n.norm();
    if !(len > 0.0 && len.is_finite()) {
        return None;
    }
    Some(n / len)
}

/// Nearest point of segment `[a, b]` to `p`: `(t, a + t (b - a), squared distance)`, `t ∈ [0, 1]`.
///
/// The squared distance is taken from the local difference `(p - a) - t (b - a)`, so its error
/// scales with the segment's size, not with the coordinates' magnitude. A segment shorter than
/// the smallest normal number is its point `a` (no division by zero); a NaN parameter maps to 0.
#[inline]
pub fn point_segment(p: &Point3<f64>, a: &Point3<f64>, b: &Point3<f64>) -> (f64, Point3<f64>, f64) {
    let d = b - a;
    let w = p - a;
    let dd = d.norm_squared();
    let t = if dd > f64::MIN_POSITIVE { clamp01(w.dot(&d) / dd) } else { 0.0 };
    (t, a + d * t, (w - d * t).norm_squared())
}

/// `x` clamped to `[0, 1]`, NaN to 0.
#[inline(always)]
pub fn clamp01(x: f64) -> f64 {
    if x > 0.0 {
        if x < 1.0 {
            x
        } else {
            1.0
        }
    } else {
        0.0
    }
}
