//! Tests of the hull builder, end to end through [`convex_hull`]: the checks every hull must
//! pass and the clouds several files use are here; one file per kind of cloud.

mod flat;
mod input;
mod proptests;
mod solid;

use nalgebra::{Point3, Quaternion, UnitQuaternion, Vector3};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::HashSet;
use std::time::Instant;

use crate::geometry::polyhedron::{BodyKind, ConvexPolyhedron, Slack, ROUNDING_FACTOR};

use super::input::binary_exponent;
use super::vec3::{cross_accurate, dot, norm, segment_distance, sub, V3};
use super::{convex_hull, HullError};

/// Containment slack (in tolerances) checked for every input point.
const CONTAIN: f64 = 4.0;

fn p(x: f64, y: f64, z: f64) -> Point3<f64> {
    Point3::new(x, y, z)
}

fn cloud_tol(points: &[Point3<f64>]) -> f64 {
    let mut m: f64 = 0.0;
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for q in points {
        m = m.max(q.coords.amax());
        lo = lo.inf(&q.coords);
        hi = hi.sup(&q.coords);
    }
    ROUNDING_FACTOR * m.max((hi - lo).amax()).max(f64::MIN_POSITIVE)
}

fn random_rotation(rng: &mut ChaCha8Rng) -> UnitQuaternion<f64> {
    loop {
        let q = Quaternion::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        if q.norm() > 0.1 {
            return UnitQuaternion::from_quaternion(q);
        }
    }
}

fn transform(points: &[Point3<f64>], rot: &UnitQuaternion<f64>, offset: Vector3<f64>) -> Vec<Point3<f64>> {
    points.iter().map(|q| rot * q + offset).collect()
}

fn on_sphere(rng: &mut ChaCha8Rng, n: usize) -> Vec<Point3<f64>> {
    (0..n)
        .map(|_| loop {
            let v = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            let l = v.norm();
            if l > 0.1 && l <= 1.0 {
                break Point3::from(v / l);
            }
        })
        .collect()
}

fn cube_corners(h: f64) -> Vec<Point3<f64>> {
    (0..8)
        .map(|i| p(if i & 1 == 0 { -h } else { h }, if i & 2 == 0 { -h } else { h }, if i & 4 == 0 { -h } else { h }))
        .collect()
}

/// Distance from `q` to the segment `a`-`b`.
fn seg_dist(q: &Point3<f64>, a: &Point3<f64>, b: &Point3<f64>) -> f64 {
    segment_distance(q.coords.into(), a.coords.into(), b.coords.into())
}

/// Distance from `q` to the triangle `a b c`: to its interior when `q` projects inside
/// (normal from the accurate cross product, so slivers are handled), else to its edges.
fn triangle_distance(q: V3, a: V3, b: V3, c: V3) -> f64 {
    let edges = segment_distance(q, a, b).min(segment_distance(q, b, c)).min(segment_distance(q, c, a));
    let n = cross_accurate(sub(b, a), sub(c, a));
    let nl = norm(n);
    if nl <= 0.0 {
        return edges;
    }
    let inside = [(a, b), (b, c), (c, a)].iter().all(|&(u, v)| dot(cross_accurate(sub(v, u), sub(q, u)), n) >= 0.0);
    if inside {
        edges.min(dot(sub(q, a), n).abs() / nl)
    } else {
        edges
    }
}

/// Distance from `q` to a polygon body (a fan of triangles), independent of its float normal.
/// Computed in coordinates scaled by `s` (a power of two keeping them near 1).
fn polygon_distance(poly: &ConvexPolyhedron, q: &Point3<f64>, s: f64) -> f64 {
    let f = poly.face(0);
    let v = |i: usize| -> V3 { (poly.vertex(f[i]).coords * s).into() };
    let q: V3 = (q.coords * s).into();
    (1..f.len() - 1).map(|i| triangle_distance(q, v(0), v(i), v(i + 1))).fold(f64::INFINITY, f64::min) / s
}

/// Every property a hull must have: vertices are bitwise input points, every input point is
/// inside within `CONTAIN` tolerances, and the body validates: strictly with
/// `validate(4.0)` when `strict`, otherwise up to the numerical error of each face's float
/// plane (skinny faces, see `ConvexPolyhedron::plane_angle_error`). Large hulls are checked on a
/// sample.
fn check_with(points: &[Point3<f64>], poly: &ConvexPolyhedron, strict: bool) {
    let tol = cloud_tol(points);
    let (v, f) = (poly.num_vertices(), poly.num_faces());
    if strict && v * f <= 4_000_000 {
        poly.validate(4.0).unwrap_or_else(|e| panic!("validate failed: {e} ({:?}, V {v} F {f})", poly.kind()));
    }
    let excess = poly.check(Slack::with_plane_error(f64::INFINITY)).unwrap_or_else(|e| panic!("invalid body: {e}"));
    assert!(excess <= 4.0, "excess {excess} (V {v} F {f})");
    let inputs: HashSet<[u64; 3]> = points.iter().map(|q| [q.x.to_bits(), q.y.to_bits(), q.z.to_bits()]).collect();
    for q in poly.vertices() {
        assert!(inputs.contains(&[q.x.to_bits(), q.y.to_bits(), q.z.to_bits()]), "vertex {q:?} is not an input point");
    }
    // Point and segment bodies may have any magnitude: measure in a frame scaled to ~1.
    let m = points.iter().fold(0.0f64, |m, q| m.max(q.coords.amax()));
    let s = if m > 0.0 { 2f64.powi(-(binary_exponent(m) + 1)) } else { 1.0 };
    let faces: Vec<(f64, Point3<f64>)> = (0..f as u32)
        .map(|fi| {
            let ids = poly.face(fi);
            let c = ids.iter().fold(Vector3::zeros(), |acc, &w| acc + poly.vertex(w).coords) / ids.len() as f64;
            (poly.plane_angle_error(fi), Point3::from(c))
        })
        .collect();
    let cost = match poly.kind() {
        BodyKind::Polygon => v,
        BodyKind::Solid => f,
        _ => 1,
    };
    let step = (points.len() * cost / 20_000_000).max(1);
    for q in points.iter().step_by(step) {
        let out = match poly.kind() {
            BodyKind::Point => ((q - poly.vertex(0)) * s).norm() / s,
            BodyKind::Segment => seg_dist(&(q * s), &(poly.vertex(0) * s), &(poly.vertex(1) * s)) / s,
            BodyKind::Polygon => polygon_distance(poly, q, s),
            BodyKind::Solid => (0..f)
                .map(|fi| poly.plane(fi as u32).height(q) - faces[fi].0 * (q - faces[fi].1).norm())
                .fold(f64::NEG_INFINITY, f64::max),
        };
        assert!(out <= CONTAIN * tol, "point {q:?} is {out:e} outside ({:?}, tol {tol:e})", poly.kind());
    }
}

fn check(points: &[Point3<f64>], poly: &ConvexPolyhedron) {
    check_with(points, poly, true)
}

/// A hull that must validate strictly.
fn hull_ok(points: &[Point3<f64>]) -> ConvexPolyhedron {
    let poly = convex_hull(points).unwrap_or_else(|e| panic!("hull failed: {e}"));
    check_with(points, &poly, true);
    poly
}

/// A hull that may contain skinny faces (random and thin clouds).
fn hull_conditioned(points: &[Point3<f64>]) -> ConvexPolyhedron {
    let poly = convex_hull(points).unwrap_or_else(|e| panic!("hull failed: {e}"));
    check_with(points, &poly, false);
    poly
}

/// A hull built with its own build time printed (checks excluded); `strict` as in
/// [`check_with`].
fn timed_hull(label: &str, points: &[Point3<f64>], strict: bool) -> ConvexPolyhedron {
    let start = Instant::now();
    let poly = convex_hull(points).unwrap_or_else(|e| panic!("hull failed: {e}"));
    eprintln!(
        "{label} ({} points): {:?}, V {} F {}",
        points.len(),
        start.elapsed(),
        poly.num_vertices(),
        poly.num_faces()
    );
    check_with(points, &poly, strict);
    poly
}

fn face_sizes(poly: &ConvexPolyhedron) -> Vec<usize> {
    let mut s: Vec<usize> = (0..poly.num_faces() as u32).map(|f| poly.face(f).len()).collect();
    s.sort_unstable();
    s
}

/// A triangulated cylinder as a mesh exporter writes it (vertex cloud of a robot link).
fn cylinder(segments: usize, radius: f64, length: f64) -> Vec<Point3<f64>> {
    let mut pts = Vec::new();
    for i in 0..segments {
        let t = i as f64 / segments as f64 * std::f64::consts::TAU;
        pts.push(p(radius * t.cos(), radius * t.sin(), 0.0));
        pts.push(p(radius * t.cos(), radius * t.sin(), length));
    }
    pts.push(p(0.0, 0.0, 0.0));
    pts.push(p(0.0, 0.0, length));
    pts
}
