//! Primitives as polyhedra that contain the true shape and reach at most the tolerance beyond it
//! (the direction of the error: distances are never overstated).

use link_distance_monitor::geometry::convex_hull;
use link_distance_monitor::scene::primitives::{box_points, capsule_points, cylinder_points, sphere_points};
use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};

fn directions(n: usize, seed: u64) -> Vec<Vector3<f64>> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut out = vec![Vector3::x(), Vector3::y(), Vector3::z(), -Vector3::x(), -Vector3::y(), -Vector3::z()];
    while out.len() < n {
        let v = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        if v.norm() > 0.1 && v.norm() < 1.0 {
            out.push(v.normalize());
        }
    }
    out
}

/// Support of the true shape in direction `d` (unit), and of the polyhedron.
fn check(name: &str, pts: &[Point3<f64>], error: f64, tol: f64, support: impl Fn(&Vector3<f64>) -> f64) {
    assert!(error <= tol && error >= 0.0, "{name}: error {error} over tolerance {tol}");
    let hull = convex_hull(pts).unwrap();
    hull.validate(16.0).unwrap();
    // Contains the shape: every face plane is at least the shape's support away.
    for pl in hull.planes() {
        let s = support(&pl.normal);
        assert!(pl.offset >= s - 1e-12, "{name}: face plane at {} cuts the shape (support {s})", pl.offset);
    }
    // Within the error: no support exceeds the shape's by more than `error`.
    for d in directions(400, 7) {
        let h = hull.support_value_scan(&d);
        let s = support(&d);
        assert!(h >= s - 1e-12, "{name}: support {h} < shape {s} in {d:?}");
        assert!(h <= s + error + 1e-12, "{name}: support {h} > shape {s} + error {error} in {d:?}");
    }
}

#[test]
fn spheres_contain_the_ball_within_the_tolerance() {
    for (r, tol) in [(0.05, 1e-3), (0.08, 1e-3), (1.0, 1e-3), (0.01, 5e-3), (0.3, 3e-4)] {
        let p = sphere_points(r, tol).unwrap();
        eprintln!("sphere r {r} tol {tol}: {} points, error {:.3e}", p.points.len(), p.error);
        check(&format!("sphere {r} {tol}"), &p.points, p.error, tol, |_| r);
    }
}

#[test]
fn cylinders_contain_the_cylinder_within_the_tolerance() {
    for (r, l, tol) in [(0.045, 0.1, 1e-3), (0.5, 2.0, 1e-4), (0.02, 0.0, 1e-3)] {
        let p = cylinder_points(r, l, tol).unwrap();
        check(&format!("cylinder {r} {l}"), &p.points, p.error, tol, |d| {
            r * (d.x * d.x + d.y * d.y).sqrt() + 0.5 * l * d.z.abs()
        });
        if l == 0.0 {
            // A zero-length cylinder is a disc: flat.
            assert_eq!(convex_hull(&p.points).unwrap().kind(), link_distance_monitor::geometry::BodyKind::Polygon);
        }
    }
}

#[test]
fn capsules_contain_the_capsule_within_the_tolerance() {
    for (r, l, tol) in [(0.05, 0.3, 1e-3), (0.2, 0.0, 1e-3)] {
        let p = capsule_points(r, l, tol).unwrap();
        check(&format!("capsule {r} {l}"), &p.points, p.error, tol, |d| r + 0.5 * l * d.z.abs());
    }
}

#[test]
fn boxes_are_exact() {
    let p = box_points([0.2, 0.4, 0.6]).unwrap();
    assert_eq!(p.error, 0.0);
    check("box", &p.points, 0.0, 1e-9, |d| 0.1 * d.x.abs() + 0.2 * d.y.abs() + 0.3 * d.z.abs());
}
