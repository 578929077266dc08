//! An independent reference for the polygon distance, plain and slow, for the tests: every vertex
//! against the other polygon (projection along the caller's normal, inside test by triple
//! products), every edge pair (textbook Cramer solve plus endpoint candidates, a ternary search
//! when nearly parallel), and an explicit edge-pierces-polygon test.

use super::basic::EPS;
use super::test_support::{scale_of, Poly};
use super::{Pt3, Vec3};

pub(super) fn point_segment(p: &Pt3, a: &Pt3, b: &Pt3) -> (Pt3, f64) {
    let ab = b - a;
    let l2 = ab.dot(&ab);
    if l2 == 0.0 {
        return (*a, (p - a).norm_squared());
    }
    let t = ((p - a).dot(&ab) / l2).clamp(0.0, 1.0);
    let q = a + ab * t;
    (q, (p - q).norm_squared())
}

/// Point–polygon: projection along the caller's plane normal (a sliver's own normal is
/// ill-conditioned), measured from the mean vertex; inside test by 3D triple products;
/// else the nearest boundary point.
pub(super) fn point_polygon(p: &Pt3, poly: &Poly) -> (Pt3, f64) {
    let (poly, plane) = (&poly.0[..], &poly.1);
    match poly.len() {
        1 => (poly[0], (p - poly[0]).norm_squared()),
        2 => point_segment(p, &poly[0], &poly[1]),
        k => {
            let n = plane.normal;
            if n.norm_squared() > 0.5 {
                let c = poly.iter().fold(Vec3::zeros(), |s, v| s + v.coords) / k as f64;
                let q = p - n * (p.coords - c).dot(&n);
                // Edges of rounding length (near-duplicate vertices) have no direction.
                let scale = poly.iter().map(|v| v.coords.amax()).fold(0.0, f64::max);
                let inside = (0..k).all(|i| {
                    let e = poly[(i + 1) % k] - poly[i];
                    e.norm() <= 256.0 * EPS * scale || e.cross(&(q - poly[i])).dot(&n) >= 0.0
                });
                if inside {
                    return (q, (p - q).norm_squared());
                }
            }
            let mut best = (poly[0], f64::INFINITY);
            for i in 0..k {
                let r = point_segment(p, &poly[i], &poly[(i + 1) % k]);
                if r.1 < best.1 {
                    best = r;
                }
            }
            best
        }
    }
}

/// Segment–segment: four endpoint candidates plus the interior critical point from the
/// textbook 2x2 system (Cramer), when it lies inside the unit square.
pub(super) fn seg_seg(p0: &Pt3, p1: &Pt3, q0: &Pt3, q1: &Pt3) -> (Pt3, Pt3, f64) {
    let mut best = {
        let (q, d2) = point_segment(p0, q0, q1);
        (*p0, q, d2)
    };
    let mut consider = |pa: Pt3, pb: Pt3| {
        let d2 = (pa - pb).norm_squared();
        if d2 < best.2 {
            best = (pa, pb, d2);
        }
    };
    let (q, _) = point_segment(p1, q0, q1);
    consider(*p1, q);
    let (p, _) = point_segment(q0, p0, p1);
    consider(p, *q0);
    let (p, _) = point_segment(q1, p0, p1);
    consider(p, *q1);
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let (a, b, c, e, f) = (d1.dot(&d1), d1.dot(&d2), d1.dot(&r), d2.dot(&d2), d2.dot(&r));
    let den = a * e - b * b;
    if den > 1e-14 * a * e {
        let s = (b * f - c * e) / den;
        let t = (a * f - b * c) / den;
        if (0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&t) {
            consider(p0 + d1 * s, q0 + d2 * t);
        }
    } else if a > 0.0 && e > 0.0 {
        // Nearly parallel: the textbook system is ill-conditioned; minimize the convex
        // function s -> dist(P(s), Q) by ternary search instead.
        let g = |s: f64| {
            let p = p0 + d1 * s;
            let (q, d2) = point_segment(&p, q0, q1);
            (d2, p, q)
        };
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        for _ in 0..100 {
            let m1 = lo + (hi - lo) / 3.0;
            let m2 = hi - (hi - lo) / 3.0;
            if g(m1).0 <= g(m2).0 {
                hi = m2;
            } else {
                lo = m1;
            }
        }
        let (_, p, q) = g(0.5 * (lo + hi));
        consider(p, q);
    }
    best
}

pub(super) fn edges(p: &[Pt3]) -> Vec<(Pt3, Pt3)> {
    match p.len() {
        1 => vec![(p[0], p[0])],
        2 => vec![(p[0], p[1])],
        k => (0..k).map(|i| (p[i], p[(i + 1) % k])).collect(),
    }
}

/// Does edge (u, v) pierce polygon `poly`? Returns the crossing point.
pub(super) fn pierce(u: &Pt3, v: &Pt3, poly: &Poly, scale: f64) -> Option<Pt3> {
    if poly.0.len() < 3 {
        return None;
    }
    let n = poly.1.normal;
    let c = poly.0.iter().fold(Vec3::zeros(), |s, v| s + v.coords) / poly.0.len() as f64;
    let hu = n.dot(&(u.coords - c));
    let hv = n.dot(&(v.coords - c));
    if (hu > 0.0 && hv > 0.0) || (hu < 0.0 && hv < 0.0) || hu == hv {
        return None;
    }
    let c = u + (v - u) * (hu / (hu - hv));
    let (_, d2) = point_polygon(&c, poly);
    (d2.sqrt() <= 8.0 * EPS * scale).then_some(c)
}

/// Reference distance: vertex–polygon both ways, all edge pairs, and piercing.
pub(super) fn distance(pa: &Poly, pb: &Poly) -> (f64, Pt3, Pt3) {
    let (a, b) = (&pa.0[..], &pb.0[..]);
    let scale = scale_of(a, b);
    let mut best = (f64::INFINITY, a[0], b[0]);
    for p in a {
        let (q, d2) = point_polygon(p, pb);
        if d2 < best.0 {
            best = (d2, *p, q);
        }
    }
    for q in b {
        let (p, d2) = point_polygon(q, pa);
        if d2 < best.0 {
            best = (d2, p, *q);
        }
    }
    let (ea, eb) = (edges(a), edges(b));
    for (u, v) in &ea {
        for (w, x) in &eb {
            let (pa, pb, d2) = seg_seg(u, v, w, x);
            if d2 < best.0 {
                best = (d2, pa, pb);
            }
        }
    }
    for (u, v) in &ea {
        if let Some(c) = pierce(u, v, pb, scale) {
            return (0.0, c, c);
        }
    }
    for (u, v) in &eb {
        if let Some(c) = pierce(u, v, pa, scale) {
            return (0.0, c, c);
        }
    }
    best
}
