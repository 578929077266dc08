//! Criterion micro-benchmarks of the core's inner pieces. The side-by-side comparison with other
//! libraries is `examples/bench_report.rs` (docs/benchmarks.md); these track regressions.
//!
//!     cargo bench --bench micro

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use link_distance_monitor::geometry::polygon::polygon_distance;
use link_distance_monitor::geometry::shapes::{e_polyhedron, icosahedron, rigid_motion};
use link_distance_monitor::geometry::{convex_hull, project_point, qldpa_distance, Plane, QueryParams, WarmStart};
use nalgebra::{Isometry3, Point3, Vector3};

fn polygons(c: &mut Criterion) {
    let tri_a = [Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 0.0, 0.0), Point3::new(0.0, 1.0, 0.0)];
    let tri_b = [Point3::new(0.2, 0.3, 0.5), Point3::new(1.1, 0.4, 0.9), Point3::new(0.3, 1.2, 0.7)];
    let plane = |p: &[Point3<f64>]| {
        let n = (p[1] - p[0]).cross(&(p[2] - p[0])).normalize();
        Plane { normal: n, offset: n.dot(&p[0].coords) }
    };
    let (pa, pb) = (plane(&tri_a), plane(&tri_b));
    c.bench_function("polygon_distance tri-tri", |b| b.iter(|| polygon_distance(black_box(&tri_a), &pa, black_box(&tri_b), &pb)));
    let ngon = |k: usize, z: f64, r: f64| (0..k).map(|i| {
        let t = i as f64 / k as f64 * std::f64::consts::TAU;
        Point3::new(r * t.cos(), r * t.sin(), z)
    }).collect::<Vec<_>>();
    let (g_a, g_b) = (ngon(32, 0.0, 1.0), ngon(32, 0.3, 0.8));
    let up = Plane { normal: Vector3::z(), offset: 0.0 };
    let up_b = Plane { normal: Vector3::z(), offset: 0.3 };
    c.bench_function("polygon_distance 32-gon stacked", |b| b.iter(|| polygon_distance(black_box(&g_a), &up, black_box(&g_b), &up_b)));
}

fn queries(c: &mut Criterion) {
    let e = e_polyhedron(53, 10, 0.5, 0.5);
    let pa = rigid_motion(Vector3::zeros(), Vector3::new(0.1, 0.2, 0.3));
    let pb = rigid_motion(Vector3::new(0.4, 1.7, 0.3), Vector3::new(0.3, 0.2, 0.1));
    let p = QueryParams::default();
    c.bench_function("qldpa cold E(53,10) pair", |b| b.iter(|| qldpa_distance(&e, &pa, &e, black_box(&pb), &p, None)));
    let warm = Some(WarmStart::from(&qldpa_distance(&e, &pa, &e, &pb, &p, None)));
    c.bench_function("qldpa warm E(53,10) pair", |b| b.iter(|| qldpa_distance(&e, &pa, &e, black_box(&pb), &p, warm)));
    let ico = icosahedron(0.5);
    let x = Point3::new(1.3, -0.4, 0.8);
    let tol = ico.tolerance();
    c.bench_function("project_point icosahedron", |b| b.iter(|| project_point(&ico, black_box(&x), None, tol, 1024.0 * tol)));
    let _ = Isometry3::<f64>::identity();
}

fn hulls(c: &mut Criterion) {
    let pts: Vec<Point3<f64>> = (0..1000)
        .map(|i| {
            let (t, s) = (i as f64 * 2.399963, (i as f64 + 0.5) / 1000.0);
            let z = 1.0 - 2.0 * s;
            let r = (1.0 - z * z).sqrt();
            Point3::new(r * t.cos(), r * t.sin(), z)
        })
        .collect();
    c.bench_function("convex_hull 1000 points on a sphere", |b| b.iter(|| convex_hull(black_box(&pts)).unwrap()));
}

criterion_group!(benches, polygons, queries, hulls);
criterion_main!(benches);
