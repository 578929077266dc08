//! The exhaustive depth oracle for tests: every face normal of both bodies and the cross product
//! of every pair of edges, both signs, each evaluated with brute-force supports over all vertices
//! in the world frame. It shares no code with the methods it checks except the bodies.

use nalgebra::{Isometry3, Point3, Vector3};

use crate::geometry::polyhedron::ConvexPolyhedron;

/// The penetration depth `min_u h_A(u) + h_B(-u)` over all candidate directions (negative when the
/// bodies are apart: then it is minus the widest separating slab, not the distance) and the unit
/// direction reaching it, world frame.
pub fn exhaustive_depth(
    a: &ConvexPolyhedron,
    pose_a: &Isometry3<f64>,
    b: &ConvexPolyhedron,
    pose_b: &Isometry3<f64>,
) -> (f64, Vector3<f64>) {
    let va: Vec<Point3<f64>> = a.vertices().iter().map(|p| pose_a * p).collect();
    let vb: Vec<Point3<f64>> = b.vertices().iter().map(|p| pose_b * p).collect();
    let h =
        |pts: &[Point3<f64>], u: &Vector3<f64>| pts.iter().map(|p| u.dot(&p.coords)).fold(f64::NEG_INFINITY, f64::max);
    let overlap = |u: &Vector3<f64>| h(&va, u) + h(&vb, &(-u));
    let mut dirs: Vec<Vector3<f64>> = Vec::new();
    for f in 0..a.num_faces() as u32 {
        dirs.push(pose_a.rotation * a.plane(f).normal);
    }
    for g in 0..b.num_faces() as u32 {
        dirs.push(-(pose_b.rotation * b.plane(g).normal));
    }
    let edge_dirs = |body: &ConvexPolyhedron, pose: &Isometry3<f64>| {
        let mut out = Vec::new();
        for p in 0..body.num_vertices() as u32 {
            for &q in body.vertex_neighbors(p) {
                if p < q {
                    out.push(pose.rotation * (body.vertex(q) - body.vertex(p)));
                }
            }
        }
        out
    };
    let (ea, eb) = (edge_dirs(a, pose_a), edge_dirs(b, pose_b));
    for x in &ea {
        for y in &eb {
            let c = x.cross(y);
            dirs.push(c);
            dirs.push(-c);
        }
    }
    let mut best = (f64::INFINITY, Vector3::zeros());
    for u in dirs {
        let len = u.norm();
        if len == 0.0 || !len.is_finite() {
            continue;
        }
        let u = u / len;
        let value = overlap(&u);
        if value < best.0 {
            best = (value, u);
        }
    }
    best
}
