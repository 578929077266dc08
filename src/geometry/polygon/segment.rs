//! Closest points between two segments, robust for nearly parallel ones, and the exact direction
//! of the nearest pair of two edges (for certificates).

use nalgebra::Point3;

use super::basic::TINY;
use super::{Pt3, Vec3};
use crate::geometry::numerics::clamp01;

/// Closest points between segments `[p0, p1]` and `[q0, q1]`:
/// `(s, t, p0 + s (p1 - p0), q0 + t (q1 - q0), squared distance)`, `s, t ∈ [0, 1]`.
///
/// Robustness: the unconstrained optimum of `s` is computed after projecting out the second
/// segment's direction (`u1 = P⊥ d1`, `ur = P⊥ (p0 - q0)`, `s* = -(ur·u1)/|u1|²`) instead of the
/// textbook `(bf - ce)/(ae - b²)`, whose cancellation error grows like `1/sin²α` for nearly
/// parallel segments. The remaining error in `s` lies along the flat valley of the distance
/// function and, with the clamping to `[0, 1]`, costs at most `O(ε · length)` in distance. Exactly
/// parallel segments (`|u1|` below `1e-15 |d1|`) take `s = 0`; the clamp-and-reproject steps
/// (`t` from `s`, then `s` from a clamped `t`) then return an exact nearest pair, including for
/// overlapping collinear segments. Zero-length segments are points; no division by zero occurs.
#[inline]
pub fn segment_segment(
    p0: &Point3<f64>,
    p1: &Point3<f64>,
    q0: &Point3<f64>,
    q1: &Point3<f64>,
) -> (f64, f64, Point3<f64>, Point3<f64>, f64) {
    seg_seg(p0, p1, q0, q1)
}

/// [`segment_segment`], always inlined (the hot loops).
#[inline(always)]
pub(super) fn seg_seg(p0: &Pt3, p1: &Pt3, q0: &Pt3, q1: &Pt3) -> (f64, f64, Pt3, Pt3, f64) {
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let a = d1.norm_squared();
    let e = d2.norm_squared();
    let f = d2.dot(&r);
    let (s, t);
    if !(a > TINY) {
        s = 0.0;
        t = if e > TINY { clamp01(f / e) } else { 0.0 };
    } else {
        let c = d1.dot(&r);
        if !(e > TINY) {
            t = 0.0;
            s = clamp01(-c / a);
        } else {
            let b = d1.dot(&d2);
            let u1 = d1 - d2 * (b / e);
            let uu = u1.norm_squared();
            let mut ss = if uu > a * 1e-30 {
                let ur = r - d2 * (f / e);
                clamp01(-ur.dot(&u1) / uu)
            } else {
                0.0
            };
            let mut tt = (b * ss + f) / e;
            if !(tt >= 0.0) {
                tt = 0.0;
                ss = clamp01(-c / a);
            } else if tt > 1.0 {
                tt = 1.0;
                ss = clamp01((b - c) / a);
            }
            s = ss;
            t = tt;
        }
    }
    let cp = p0 + d1 * s;
    let cq = q0 + d2 * t;
    // The squared distance from the local difference (error ~ε·length, not ε·|coordinates|).
    (s, t, cp, cq, (r + d1 * s - d2 * t).norm_squared())
}

/// Unit direction from A to B for the duality certificate of the pair `(p, q)` found by
/// [`seg_seg`] on edges with directions `d1`, `d2` at parameters `(s, t)`.
///
/// Any unit `u` gives a valid lower bound `min_B u·q - max_A u·p`; what matters is that it be
/// the exact optimal direction. `(q - p) / |q - p|` carries the points' rounding `ε·|p|` divided
/// by the distance, which at small distances tilts `u` enough to spoil the certificate over the
/// polygons' extent. For two edges meeting at interior points the optimal direction is the
/// common normal `d1 × d2`, known to full relative accuracy whatever the distance.
#[inline(always)]
pub(super) fn edge_pair_dir(p: &Pt3, q: &Pt3, d1: &Vec3, d2: &Vec3, s: f64, t: f64, dn: f64) -> Vec3 {
    let w = (q - p) * (1.0 / dn);
    if s > 0.0 && s < 1.0 && t > 0.0 && t < 1.0 {
        let n = d1.cross(d2);
        let nn = n.norm_squared();
        if nn > 1e-12 * d1.norm_squared() * d2.norm_squared() {
            let n = n * (1.0 / nn.sqrt());
            return if n.dot(&w) >= 0.0 { n } else { -n };
        }
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::polygon::basic::EPS;
    use crate::geometry::polygon::oracle as reference;
    use crate::geometry::polygon::test_support::p3;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn ternary_seg_seg(p0: &Pt3, p1: &Pt3, q0: &Pt3, q1: &Pt3) -> f64 {
        // Convex in s: minimize dist(P(s), segment Q) by ternary search.
        let g = |s: f64| reference::point_segment(&(p0 + (p1 - p0) * s), q0, q1).1;
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        for _ in 0..200 {
            let m1 = lo + (hi - lo) / 3.0;
            let m2 = hi - (hi - lo) / 3.0;
            if g(m1) <= g(m2) {
                hi = m2;
            } else {
                lo = m1;
            }
        }
        g(0.5 * (lo + hi)).min(g(0.0)).min(g(1.0))
    }

    fn check_seg(p0: Pt3, p1: Pt3, q0: Pt3, q1: Pt3, expect: Option<f64>) {
        let (s, t, cp, cq, d2) = segment_segment(&p0, &p1, &q0, &q1);
        let scale = [p0, p1, q0, q1].iter().map(|p| p.coords.amax()).fold(0.0, f64::max).max(1e-300);
        let tol = 16.0 * EPS * scale;
        assert!((0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&t), "s {s} t {t}");
        assert!((cp - (p0 + (p1 - p0) * s)).norm() <= tol && (cq - (q0 + (q1 - q0) * t)).norm() <= tol);
        assert!(((cp - cq).norm() - d2.sqrt()).abs() <= tol);
        let reference = ternary_seg_seg(&p0, &p1, &q0, &q1).sqrt();
        assert!(d2.sqrt() <= reference + tol, "{} > ternary {}", d2.sqrt(), reference);
        assert!(d2.sqrt() >= reference - tol, "{} < ternary {}", d2.sqrt(), reference);
        if let Some(e) = expect {
            assert!((d2.sqrt() - e).abs() <= tol, "{} vs expected {e}", d2.sqrt());
        }
    }

    #[test]
    fn segment_segment_hand_cases() {
        // Skew, crossing in projection.
        check_seg(p3(-1., 0., 0.), p3(1., 0., 0.), p3(0., -1., 2.), p3(0., 1., 2.), Some(2.0));
        // Skew, closest at an endpoint.
        check_seg(p3(0., 0., 0.), p3(1., 0., 0.), p3(3., -1., 1.), p3(3., 1., 1.), Some(5f64.sqrt()));
        // Parallel, overlapping in projection (the line distance, from any overlap point).
        check_seg(p3(0., 0., 0.), p3(4., 0., 0.), p3(1., 1., 0.), p3(6., 1., 0.), Some(1.0));
        check_seg(p3(0., 0., 0.), p3(4., 0., 0.), p3(6., 1., 0.), p3(1., 1., 0.), Some(1.0));
        check_seg(p3(1., 1., 0.), p3(2., 1., 0.), p3(0., 0., 0.), p3(4., 0., 0.), Some(1.0));
        // Parallel, disjoint in projection.
        check_seg(p3(0., 0., 0.), p3(1., 0., 0.), p3(3., 1., 0.), p3(5., 1., 0.), Some(5f64.sqrt()));
        // Collinear overlapping, collinear disjoint.
        check_seg(p3(0., 0., 0.), p3(2., 0., 0.), p3(1., 0., 0.), p3(3., 0., 0.), Some(0.0));
        check_seg(p3(0., 0., 0.), p3(1., 0., 0.), p3(3., 0., 0.), p3(2., 0., 0.), Some(1.0));
        // Crossing.
        check_seg(p3(-1., 0., 0.), p3(1., 0., 0.), p3(0., -1., 0.), p3(0., 1., 0.), Some(0.0));
        // Degenerate: point–segment, segment–point, point–point.
        check_seg(p3(0., 1., 0.), p3(0., 1., 0.), p3(-1., 0., 0.), p3(1., 0., 0.), Some(1.0));
        check_seg(p3(-1., 0., 0.), p3(1., 0., 0.), p3(2., 1., 0.), p3(2., 1., 0.), Some(2f64.sqrt()));
        check_seg(p3(1., 2., 3.), p3(1., 2., 3.), p3(1., 2., 5.), p3(1., 2., 5.), Some(2.0));
        // Nearly parallel at several angles, interior optimum.
        for &ang in &[1e-4, 1e-8, 1e-12, 1e-16, 0.0] {
            let (c, s) = (f64::cos(ang), f64::sin(ang));
            check_seg(p3(-1., 0., 0.), p3(1., 0., 0.), p3(-c, -s, 1e-3), p3(c, s, 1e-3), Some(1e-3));
            check_seg(p3(-1., 0., 0.), p3(1., 0., 0.), p3(-c + 0.5, -s + 1e-9, 0.0), p3(c + 0.5, s + 1e-9, 0.0), None);
        }
        // Offset 1e6 and size 1e-4.
        let o = Vec3::new(1e6, -1e6, 1e6);
        check_seg(p3(-1., 0., 0.) + o, p3(1., 0., 0.) + o, p3(0., -1., 2.) + o, p3(0., 1., 2.) + o, Some(2.0));
        let k = 1e-4;
        check_seg(p3(-k, 0., 0.), p3(k, 0., 0.), p3(0., -k, 2. * k), p3(0., k, 2. * k), Some(2.0 * k));
    }

    #[test]
    fn segment_segment_random() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for it in 0..1500 {
            let mut pt = |s: f64| p3(rng.random_range(-s..s), rng.random_range(-s..s), rng.random_range(-s..s));
            let (p0, p1, q0) = (pt(1.0), pt(1.0), pt(1.0));
            let q1 = match it % 4 {
                0 => pt(1.0),
                // nearly parallel
                1 => q0 + (p1 - p0) * 0.7 + Vec3::new(1e-9, -1e-9, 1e-10),
                // exactly parallel, maybe overlapping
                2 => q0 + (p1 - p0) * -1.3,
                // tiny
                _ => q0 + Vec3::new(1e-13, 0.0, 0.0),
            };
            check_seg(p0, p1, q0, q1, None);
        }
    }
}
