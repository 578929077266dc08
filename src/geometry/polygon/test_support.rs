//! Polygons for the tests (regular, random, in a frame, rotated) and the check of one result
//! against the reference ([`super::oracle`]) and against the optimality certificate: with
//! `u = (b - a)/|b - a|`, `max_A u·x <= u·a + tol` and `min_B u·x >= u·b - tol`.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::basic::EPS;
use super::oracle as reference;
use super::{polygon_distance, PolygonDistance, Pt3, Vec3};
use crate::geometry::polyhedron::Plane;

pub(super) type Poly = (Vec<Pt3>, Plane);

pub(super) fn no_plane() -> Plane {
    Plane { normal: Vec3::zeros(), offset: 0.0 }
}

pub(super) fn p3(x: f64, y: f64, z: f64) -> Pt3 {
    Pt3::new(x, y, z)
}

/// Polygon from 2D coordinates in the frame (origin, e1, e2); CCW about e1 × e2.
pub(super) fn poly_in_frame(o: &Pt3, e1: &Vec3, e2: &Vec3, pts2: &[(f64, f64)]) -> Poly {
    let v: Vec<Pt3> = pts2.iter().map(|&(x, y)| o + e1 * x + e2 * y).collect();
    let n = e1.cross(e2).normalize();
    let plane = if v.len() >= 3 { Plane { normal: n, offset: n.dot(&o.coords) } } else { no_plane() };
    (v, plane)
}

pub(super) fn square_z(z: f64, half: f64, cx: f64, cy: f64) -> Poly {
    let v = vec![
        p3(cx - half, cy - half, z),
        p3(cx + half, cy - half, z),
        p3(cx + half, cy + half, z),
        p3(cx - half, cy + half, z),
    ];
    (v, Plane { normal: Vec3::z(), offset: z })
}

pub(super) fn regular_z(k: usize, z: f64, r: f64, phase: f64, c: (f64, f64)) -> Poly {
    let v = (0..k)
        .map(|i| {
            let t = phase + std::f64::consts::TAU * i as f64 / k as f64;
            p3(c.0 + r * t.cos(), c.1 + r * t.sin(), z)
        })
        .collect();
    (v, Plane { normal: Vec3::z(), offset: z })
}

pub(super) fn random_unit(rng: &mut ChaCha8Rng) -> Vec3 {
    loop {
        let v = Vec3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        let n = v.norm();
        if n > 0.1 && n <= 1.0 {
            return v / n;
        }
    }
}

pub(super) fn random_frame(rng: &mut ChaCha8Rng) -> (Vec3, Vec3, Vec3) {
    let n = random_unit(rng);
    let t = if n.x.abs() < 0.9 { Vec3::x() } else { Vec3::y() };
    let e1 = n.cross(&t).normalize();
    let e2 = n.cross(&e1);
    (e1, e2, n)
}

/// Random convex polygon: `k` sorted angles on a random ellipse, in a random plane.
pub(super) fn random_polygon(rng: &mut ChaCha8Rng, k: usize, center: &Pt3, size: f64) -> Poly {
    let (e1, e2, _) = random_frame(rng);
    let rx = size * rng.random_range(0.2..1.0);
    let ry = size * rng.random_range(0.2..1.0);
    let mut ang: Vec<f64> = (0..k).map(|_| rng.random_range(0.0..std::f64::consts::TAU)).collect();
    ang.sort_by(f64::total_cmp);
    let pts: Vec<(f64, f64)> = ang.iter().map(|t| (rx * t.cos(), ry * t.sin())).collect();
    if k >= 3 {
        poly_in_frame(center, &e1, &e2, &pts)
    } else {
        (pts.iter().map(|&(x, y)| center + e1 * x + e2 * y).collect(), no_plane())
    }
}

pub(super) fn rotate(poly: &Poly, rot: &nalgebra::Rotation3<f64>, shift: &Vec3) -> Poly {
    let v: Vec<Pt3> = poly.0.iter().map(|p| Pt3::from(rot * p.coords + shift)).collect();
    let n = rot * poly.1.normal;
    let plane = if v.len() >= 3 { Plane { normal: n, offset: poly.1.offset + n.dot(shift) } } else { no_plane() };
    (v, plane)
}

pub(super) fn scale_of(a: &[Pt3], b: &[Pt3]) -> f64 {
    a.iter().chain(b).map(|p| p.coords.amax()).fold(0.0, f64::max)
}

pub(super) fn check(a: &Poly, b: &Poly, slack: f64) -> PolygonDistance {
    let r = polygon_distance(&a.0, &a.1, &b.0, &b.1);
    check_result(a, b, &r, slack);
    // Symmetry: swapping the arguments gives the same distance.
    let s = polygon_distance(&b.0, &b.1, &a.0, &a.1);
    let scale = scale_of(&a.0, &b.0).max(1e-300);
    let tol = slack * 64.0 * EPS * scale;
    assert!(
        (s.dist_sq.sqrt() - r.dist_sq.sqrt()).abs() <= tol,
        "asymmetric: {} vs {}",
        s.dist_sq.sqrt(),
        r.dist_sq.sqrt()
    );
    r
}

thread_local! {
    /// Largest |distance - reference| seen by `check_result`, in units of ε·scale.
    static WORST: std::cell::Cell<f64> = const { std::cell::Cell::new(0.0) };
}

pub(super) fn worst_and_reset() -> f64 {
    WORST.with(|w| w.replace(0.0))
}

pub(super) fn check_result(a: &Poly, b: &Poly, r: &PolygonDistance, slack: f64) {
    let scale = scale_of(&a.0, &b.0).max(1e-300);
    let tol = slack * 64.0 * EPS * scale;
    assert!(
        r.dist_sq.is_finite()
            && r.point_a.coords.iter().all(|x| x.is_finite())
            && r.point_b.coords.iter().all(|x| x.is_finite()),
        "{r:?}"
    );
    let d = r.dist_sq.sqrt();
    // Points on their polygons.
    let (_, ea) = reference::point_polygon(&r.point_a, a);
    let (_, eb) = reference::point_polygon(&r.point_b, b);
    assert!(
        ea.sqrt() <= tol && eb.sqrt() <= tol,
        "points off polygons: {} {} (tol {tol:e}) {r:?}",
        ea.sqrt(),
        eb.sqrt()
    );
    // Consistency of dist_sq with the points.
    assert!(((r.point_b - r.point_a).norm() - d).abs() <= tol, "inconsistent {r:?}");
    if r.intersecting {
        assert_eq!(r.dist_sq, 0.0);
        assert_eq!(r.point_a, r.point_b);
    }
    // Reference distance.
    let (rd2, _, _) = reference::distance(a, b);
    let rd = rd2.sqrt();
    WORST.with(|w| {
        let e = (d - rd).abs() / (EPS * scale);
        if e > w.get() {
            w.set(e);
        }
    });
    assert!(
        (d - rd).abs() <= tol,
        "distance {d:e} vs reference {rd:e} (diff {:e}, tol {tol:e})\nA = {:?}\nB = {:?}\n{r:?}",
        d - rd,
        a,
        b
    );
    // Optimality certificate (independent of the reference).
    if d > 1e3 * tol {
        // The direction of the computed pair is known to ~2 tol / d radians; over the
        // diameter of the polygons that costs up to `diam · 2 tol / d` in the support values.
        let diam = a.0.iter().chain(&b.0).map(|p| (p - a.0[0]).norm()).fold(0.0, f64::max);
        let tol = tol * (1.0 + 2.0 * diam / d);
        let u = (r.point_b - r.point_a) / d;
        let amax = a.0.iter().map(|p| u.dot(&p.coords)).fold(f64::NEG_INFINITY, f64::max);
        let bmin = b.0.iter().map(|p| u.dot(&p.coords)).fold(f64::INFINITY, f64::min);
        assert!(
            amax <= u.dot(&r.point_a.coords) + tol,
            "not a supporting point on A: {:e}",
            amax - u.dot(&r.point_a.coords)
        );
        assert!(
            bmin >= u.dot(&r.point_b.coords) - tol,
            "not a supporting point on B: {:e}",
            u.dot(&r.point_b.coords) - bmin
        );
    }
}
