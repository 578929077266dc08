//! Criterion micro-benchmarks of the core's inner pieces. The side-by-side comparison with other
//! libraries is `examples/bench_report/` (docs/benchmarks.md); these track regressions.
//!
//!     cargo bench --bench micro
//!     cargo bench --bench micro -- 'polygon cases'   (the polygon distance per loop size)
//!     cargo bench --bench micro -- penetration       (overlapping robot-like hulls, cold and warm)

use std::f64::consts::TAU;
use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use link_distance_monitor::geometry::polygon::{polygon_distance, segment_segment};
use link_distance_monitor::geometry::shapes::{e_polyhedron, icosahedron, rigid_motion};
use link_distance_monitor::geometry::{convex_hull, project_point, qldpa_distance, Plane, QueryParams, WarmStart};
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn polygons(c: &mut Criterion) {
    let tri_a = [Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 0.0, 0.0), Point3::new(0.0, 1.0, 0.0)];
    let tri_b = [Point3::new(0.2, 0.3, 0.5), Point3::new(1.1, 0.4, 0.9), Point3::new(0.3, 1.2, 0.7)];
    let plane = |p: &[Point3<f64>]| {
        let n = (p[1] - p[0]).cross(&(p[2] - p[0])).normalize();
        Plane { normal: n, offset: n.dot(&p[0].coords) }
    };
    let (pa, pb) = (plane(&tri_a), plane(&tri_b));
    c.bench_function("polygon_distance tri-tri", |b| {
        b.iter(|| polygon_distance(black_box(&tri_a), &pa, black_box(&tri_b), &pb))
    });
    let ngon = |k: usize, z: f64, r: f64| {
        (0..k)
            .map(|i| {
                let t = i as f64 / k as f64 * std::f64::consts::TAU;
                Point3::new(r * t.cos(), r * t.sin(), z)
            })
            .collect::<Vec<_>>()
    };
    let (g_a, g_b) = (ngon(32, 0.0, 1.0), ngon(32, 0.3, 0.8));
    let up = Plane { normal: Vector3::z(), offset: 0.0 };
    let up_b = Plane { normal: Vector3::z(), offset: 0.3 };
    c.bench_function("polygon_distance 32-gon stacked", |b| {
        b.iter(|| polygon_distance(black_box(&g_a), &up, black_box(&g_b), &up_b))
    });
}

/// A vertex loop with its plane (a zero normal for points and segments).
type Loop = (Vec<Point3<f64>>, Plane);

/// A random direction, uniform on the sphere (rejection from the cube).
fn random_direction(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    let mut v = Vector3::zeros();
    while !(0.1..=1.0).contains(&v.norm()) {
        v = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
    }
    v.normalize()
}

/// A random convex loop of `k` vertices around `centre`: sorted random angles on an ellipse of
/// semi-axes up to `size`, in a random plane.
fn random_loop(rng: &mut ChaCha8Rng, k: usize, centre: Vector3<f64>, size: f64) -> Loop {
    let normal = random_direction(rng);
    let e1 = normal.cross(&if normal.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() }).normalize();
    let e2 = normal.cross(&e1);
    let (rx, ry) = (size * rng.random_range(0.2..1.0), size * rng.random_range(0.2..1.0));
    let mut angles: Vec<f64> = (0..k).map(|_| rng.random_range(0.0..TAU)).collect();
    angles.sort_by(f64::total_cmp);
    let pts = angles.iter().map(|t| Point3::from(centre + e1 * (rx * t.cos()) + e2 * (ry * t.sin()))).collect();
    let n = if k >= 3 { e1.cross(&e2) } else { Vector3::zeros() };
    (pts, Plane { normal: n, offset: n.dot(&centre) })
}

/// A regular `k`-gon of radius `r` in the plane `z`, centred at `(cx, cy)`, rotated by `rot`.
fn regular_loop(k: usize, z: f64, r: f64, phase: f64, (cx, cy): (f64, f64), rot: &Rotation3<f64>) -> Loop {
    let pts = (0..k)
        .map(|i| {
            rot * Point3::new(
                cx + r * (phase + TAU * i as f64 / k as f64).cos(),
                cy + r * (phase + TAU * i as f64 / k as f64).sin(),
                z,
            )
        })
        .collect();
    let n = rot * Vector3::z();
    (pts, Plane { normal: n, offset: z })
}

/// The polygon distance by loop size and configuration: random convex loops with centres 2.5
/// apart (disjoint) or 0.6 apart (a mix of crossing and disjoint), 256 pairs per case so that
/// branch prediction does not learn one configuration; stacked parallel caps and coplanar
/// side-by-side caps; and `segment_segment` alone. Throughput is in calls.
fn polygon_cases(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut group = c.benchmark_group("polygon cases");
    group.warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(2));
    let pts: Vec<Point3<f64>> =
        (0..64).map(|_| Point3::from(random_direction(&mut rng) * rng.random_range(0.0..1.7))).collect();
    group.throughput(Throughput::Elements(64));
    group.bench_function("segment_segment", |bch| {
        bch.iter(|| {
            (0..64)
                .map(|k| {
                    segment_segment(black_box(&pts[k]), &pts[(k + 1) & 63], &pts[(k + 7) & 63], &pts[(k + 9) & 63]).4
                })
                .sum::<f64>()
        })
    });
    let random: &[(&str, usize, usize, f64)] = &[
        ("tri-tri", 3, 3, 2.5),
        ("quad-quad", 4, 4, 2.5),
        ("6-gon vs 6-gon", 6, 6, 2.5),
        ("32-gon vs 32-gon", 32, 32, 2.5),
        ("64-gon vs 64-gon", 64, 64, 2.5),
        ("100-gon vs 100-gon", 100, 100, 2.5),
        ("tri-tri crossing mix", 3, 3, 0.6),
        ("quad-quad crossing mix", 4, 4, 0.6),
        ("64 vs 64 crossing mix", 64, 64, 0.6),
        ("tri vs 64-gon", 3, 64, 2.5),
        ("segment vs 64-gon", 2, 64, 2.5),
        ("point vs 64-gon", 1, 64, 2.5),
    ];
    let mut cases: Vec<(String, Vec<(Loop, Loop)>)> = Vec::new();
    for &(name, ka, kb, d) in random {
        let pairs = (0..256)
            .map(|_| {
                let a = random_loop(&mut rng, ka, Vector3::zeros(), 1.0);
                let centre = random_direction(&mut rng) * d;
                (a, random_loop(&mut rng, kb, centre, 1.0))
            })
            .collect();
        cases.push((name.to_string(), pairs));
    }
    let rot = Rotation3::from_axis_angle(&Unit::new_normalize(Vector3::new(0.3, 0.5, 0.8)), 0.7);
    for k in [4usize, 32, 64] {
        let base = regular_loop(k, 0.0, 1.0, 0.0, (0.0, 0.0), &rot);
        cases.push((
            format!("stacked {k}-gons"),
            vec![(base.clone(), regular_loop(k, 0.5, 0.8, 0.1, (0.1, 0.0), &rot))],
        ));
        cases.push((
            format!("coplanar side-by-side {k}-gons"),
            vec![(base, regular_loop(k, 0.0, 1.0, 0.1, (2.3, 0.4), &rot))],
        ));
    }
    for (name, pairs) in &cases {
        group.throughput(Throughput::Elements(pairs.len() as u64));
        group.bench_function(name.as_str(), |bch| {
            bch.iter(|| {
                pairs
                    .iter()
                    .map(|(a, b)| polygon_distance(black_box(&a.0), &a.1, black_box(&b.0), &b.1).dist_sq)
                    .sum::<f64>()
            })
        });
    }
    group.finish();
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
    c.bench_function("project_point icosahedron", |b| {
        b.iter(|| project_point(&ico, black_box(&x), None, tol, 1024.0 * tol))
    });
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

/// A robot-link-like hull: a capsule of radius `r` and half-length `h` along z, flattened by
/// `squash` along y, sampled on rings (about 100 vertices, like the Panda link hulls).
fn link_hull(r: f64, h: f64, squash: f64) -> link_distance_monitor::geometry::ConvexPolyhedron {
    let mut pts = Vec::new();
    for ring in 0..=8 {
        let phi = std::f64::consts::PI * ring as f64 / 8.0;
        let (z, rr) = (r * phi.cos(), r * phi.sin());
        let z = if z >= 0.0 { z + h } else { z - h };
        let k = if ring == 0 || ring == 8 { 1 } else { 12 };
        for i in 0..k {
            let t = TAU * (i as f64 + 0.5 * (ring % 2) as f64) / k as f64;
            pts.push(Point3::new(rr * t.cos(), squash * rr * t.sin(), z));
        }
    }
    convex_hull(&pts).unwrap()
}

/// Penetration depth of two overlapping robot-like hulls (3 mm deep): cold, warm from the same
/// pose, and tracked (warm from the result one step earlier, B moved by 0.1 mm and turned 1 mrad).
fn penetration_group(c: &mut Criterion) {
    let a = link_hull(0.06, 0.08, 0.8);
    let b = link_hull(0.05, 0.06, 1.0);
    let p = QueryParams::default();
    let pa = rigid_motion(Vector3::zeros(), Vector3::new(0.3, -0.2, 0.1));
    let pb_far = rigid_motion(Vector3::new(0.09, 0.05, 0.12), Vector3::new(1.1, 0.4, -0.6));
    let apart = qldpa_distance(&a, &pa, &b, &pb_far, &p, None);
    assert!(apart.distance > 0.0, "the placement must start apart");
    let pb = Translation3::from(-apart.normal * (apart.distance + 3e-3)) * pb_far;
    let prev =
        Translation3::new(1e-4, 0.0, -1e-4) * pb * UnitQuaternion::from_scaled_axis(Vector3::new(0.0, 1e-3, 0.0));
    let r = qldpa_distance(&a, &pa, &b, &pb, &p, None);
    assert!(r.status.penetrates() && r.is_exact(), "the pair must overlap: {r:?}");
    let same = Some(WarmStart::from(&r));
    let tracked = Some(WarmStart::from(&qldpa_distance(&a, &pa, &b, &prev, &p, None)));
    let mut group = c.benchmark_group("penetration");
    group.warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(2));
    group.bench_function("robot-like hulls 3 mm overlap, cold", |bch| {
        bch.iter(|| qldpa_distance(&a, &pa, &b, black_box(&pb), &p, None))
    });
    group.bench_function("robot-like hulls 3 mm overlap, warm (same pose)", |bch| {
        bch.iter(|| qldpa_distance(&a, &pa, &b, black_box(&pb), &p, same))
    });
    group.bench_function("robot-like hulls 3 mm overlap, tracked (warm from the previous pose)", |bch| {
        bch.iter(|| qldpa_distance(&a, &pa, &b, black_box(&pb), &p, tracked))
    });
    group.finish();
}

criterion_group!(benches, polygons, polygon_cases, queries, hulls, penetration_group);
criterion_main!(benches);
