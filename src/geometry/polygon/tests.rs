//! Exactness of the polygon distance on hand cases, random pairs and near-degenerate families,
//! checked against the reference and the optimality certificate (see [`super::test_support`]).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::basic::EPS;
use super::oracle as reference;
use super::test_support::*;
use super::*;

// ---------------------------------------------------------------- closest_point_on_polygon

#[test]
fn closest_point_cases() {
    let sq = square_z(0.0, 1.0, 0.0, 0.0);
    let (q, d2) = closest_point_on_polygon(&p3(0.2, 0.3, 2.0), &sq.0, &sq.1);
    assert_eq!((q, d2), (p3(0.2, 0.3, 0.0), 4.0));
    let (q, d2) = closest_point_on_polygon(&p3(3.0, 0.5, 0.0), &sq.0, &sq.1);
    assert_eq!((q, d2), (p3(1.0, 0.5, 0.0), 4.0));
    let (q, d2) = closest_point_on_polygon(&p3(2.0, 2.0, 1.0), &sq.0, &sq.1);
    assert_eq!((q, d2), (p3(1.0, 1.0, 0.0), 3.0));
    // Segment and point loops ignore the (zero) plane.
    let seg = vec![p3(0., 0., 0.), p3(2., 0., 0.)];
    let (q, d2) = closest_point_on_polygon(&p3(1.0, 1.0, 0.0), &seg, &no_plane());
    assert_eq!((q, d2), (p3(1.0, 0.0, 0.0), 1.0));
    let (q, d2) = closest_point_on_polygon(&p3(1.0, 1.0, 0.0), &[p3(0., 0., 1.)], &no_plane());
    assert_eq!((q, d2), (p3(0.0, 0.0, 1.0), 3.0));
    // Clockwise loop works too; duplicate vertices too.
    let cw: Vec<Pt3> = sq.0.iter().rev().copied().collect();
    let (q, _) = closest_point_on_polygon(&p3(0.2, 0.3, -2.0), &cw, &Plane { normal: -Vec3::z(), offset: 0.0 });
    assert_eq!(q, p3(0.2, 0.3, 0.0));
    let dup = vec![sq.0[0], sq.0[0], sq.0[1], sq.0[2], sq.0[2], sq.0[3]];
    let (q, d2) = closest_point_on_polygon(&p3(0.2, -3.0, 0.0), &dup, &sq.1);
    assert!((q - p3(0.2, -1.0, 0.0)).norm() < 1e-15 && (d2 - 4.0).abs() < 1e-15);

    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for it in 0..3000 {
        let k = [3, 4, 5, 8, 17, 40][it % 6];
        let poly = random_polygon(&mut rng, k, &p3(0.3, -0.2, 0.1), 1.0);
        let p = p3(rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0));
        let (q, d2) = closest_point_on_polygon(&p, &poly.0, &poly.1);
        let (_, r2) = reference::point_polygon(&p, &poly);
        assert!((d2.sqrt() - r2.sqrt()).abs() <= 1e-14, "{} vs {}", d2.sqrt(), r2.sqrt());
        assert!(((p - q).norm() - d2.sqrt()).abs() <= 1e-14);
        assert!(reference::point_polygon(&q, &poly).1.sqrt() <= 1e-14);
    }
}

// ---------------------------------------------------------------- polygon_distance, hand cases

#[test]
fn parallel_faces_at_small_gaps() {
    for &gap in &[1.0, 1e-3, 1e-6, 1e-9, 1e-12] {
        // Squares (small path) and 32-gons (large path), overlapping in projection.
        let a = square_z(0.0, 1.0, 0.0, 0.0);
        let b = square_z(gap, 0.5, 0.3, 0.2);
        let r = check(&a, &b, 1.0);
        assert!(!r.intersecting);
        assert!((r.dist_sq.sqrt() - gap).abs() <= 1e-15, "gap {gap}: {}", r.dist_sq.sqrt());
        let a = regular_z(32, 0.0, 1.0, 0.1, (0.0, 0.0));
        let b = regular_z(32, gap, 0.7, 0.0, (0.2, 0.0));
        let r = check(&a, &b, 1.0);
        assert!(!r.intersecting);
        assert!((r.dist_sq.sqrt() - gap).abs() <= 1e-15, "gap {gap}: {}", r.dist_sq.sqrt());
        // Below, too, and the gap against a tilted polygon whose lowest vertex is at `gap`.
        let b = regular_z(64, -gap, 0.7, 0.0, (0.2, 0.0));
        let r = check(&a, &b, 1.0);
        assert!((r.dist_sq.sqrt() - gap).abs() <= 1e-15, "gap {gap}: {}", r.dist_sq.sqrt());
        let (e1, e2) = (Vec3::new(1.0, 0.0, 0.3).normalize(), Vec3::y());
        let t = poly_in_frame(&p3(0.1, 0.1, gap), &e1, &e2, &[(0.0, 0.0), (0.5, -0.2), (0.5, 0.3)]);
        let r = check(&a, &t, 1.0);
        assert!(!r.intersecting && (r.dist_sq.sqrt() - gap).abs() <= 1e-15, "vertex at {gap}: {r:?}");
    }
}

#[test]
fn vertex_touching_face_and_shared_edge() {
    let a = square_z(0.0, 1.0, 0.0, 0.0);
    // Vertex exactly on the face.
    let (e1, e2) = (Vec3::new(1.0, 0.0, 1.0).normalize(), Vec3::new(0.0, 1.0, 1.0).normalize());
    let t = poly_in_frame(&p3(0.2, 0.1, 0.0), &e1, &e2, &[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]);
    let r = check(&a, &t, 1.0);
    assert!(r.dist_sq.sqrt() <= 1e-15);
    // Vertex 1e-12 above the face: not touching, distance 1e-12.
    let t2 = poly_in_frame(&p3(0.2, 0.1, 1e-12), &e1, &e2, &[(0.0, 0.0), (1.0, 0.0), (0.0, 1.0)]);
    let r = check(&a, &t2, 1.0);
    assert!(!r.intersecting && (r.dist_sq.sqrt() - 1e-12).abs() <= 1e-15, "{r:?}");
    // Shared edge (hinge): two squares at an angle.
    let b = poly_in_frame(
        &p3(1.0, -1.0, 0.0),
        &Vec3::new(1.0, 0.0, 1.0).normalize(),
        &Vec3::y(),
        &[(0.0, 0.0), (1.0, 0.0), (1.0, 2.0), (0.0, 2.0)],
    );
    let r = check(&a, &b, 1.0);
    assert!(r.dist_sq.sqrt() <= 1e-15);
    // Edge-edge parallel contact at a gap and touching.
    for &g in &[0.5, 1e-9, 0.0] {
        let c = poly_in_frame(
            &p3(1.0 + g, -0.5, 0.0),
            &Vec3::new(1.0, 0.0, 1.0).normalize(),
            &Vec3::y(),
            &[(0.0, 0.0), (1.0, 0.0), (1.0, 2.0), (0.0, 2.0)],
        );
        let r = check(&a, &c, 1.0);
        assert!((r.dist_sq.sqrt() - g).abs() <= 1e-15, "{g}: {r:?}");
    }
}

#[test]
fn crossing_and_coplanar() {
    // X configuration: two triangles piercing each other.
    let a = poly_in_frame(&p3(0., 0., 0.), &Vec3::x(), &Vec3::y(), &[(-1.0, -1.0), (1.0, -1.0), (0.0, 1.0)]);
    let b = poly_in_frame(&p3(0., 0., 0.), &Vec3::x(), &Vec3::z(), &[(-0.5, -1.0), (0.5, -1.0), (0.0, 1.0)]);
    let r = check(&a, &b, 1.0);
    assert!(r.intersecting && r.dist_sq == 0.0);
    // Chain-link style: each pierces the other only through one edge.
    let b2 =
        poly_in_frame(&p3(0., 0.5, 0.), &Vec3::y(), &Vec3::z(), &[(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]);
    let r = check(&a, &b2, 1.0);
    assert!(r.intersecting);
    // Coplanar overlapping (star of David: no vertex inside the other... both ways).
    let t1 = regular_z(3, 0.0, 1.0, 0.0, (0.0, 0.0));
    let t2 = regular_z(3, 0.0, 1.0, std::f64::consts::PI, (0.0, 0.0));
    let r = check(&t1, &t2, 1.0);
    assert!(r.intersecting);
    let r = check(&regular_z(40, 0.0, 1.0, 0.0, (0.0, 0.0)), &regular_z(40, 0.0, 1.0, 0.05, (0.5, 0.5)), 1.0);
    assert!(r.intersecting);
    // Coplanar, one inside the other.
    let r = check(&square_z(0.0, 1.0, 0.0, 0.0), &square_z(0.0, 0.1, 0.2, 0.3), 1.0);
    assert!(r.intersecting);
    // Coplanar disjoint, gaps down to 1e-9.
    for &g in &[1.0, 1e-6, 1e-9] {
        let r = check(&square_z(0.0, 1.0, 0.0, 0.0), &square_z(0.0, 1.0, 2.0 + g, 0.5), 1.0);
        assert!(!r.intersecting && (r.dist_sq.sqrt() - g).abs() <= 1e-15, "{g}: {r:?}");
        let r = check(&regular_z(48, 0.0, 1.0, 0.0, (0.0, 0.0)), &regular_z(48, 0.0, 1.0, 0.0, (2.0 + g, 0.0)), 1.0);
        assert!(!r.intersecting && (r.dist_sq.sqrt() - g).abs() <= 2e-15, "{g}: {r:?}");
    }
}

#[test]
fn polygon_vs_segment_and_point() {
    let a = square_z(0.0, 1.0, 0.0, 0.0);
    let seg = |p: Pt3, q: Pt3| (vec![p, q], no_plane());
    // Segment piercing the face.
    let r = check(&a, &seg(p3(0.2, 0.1, -1.0), p3(0.3, 0.2, 1.0)), 1.0);
    assert!(r.intersecting);
    // Segment above, parallel; segment outside crossing the plane; segment lying in the face.
    let r = check(&a, &seg(p3(-0.5, 0.1, 0.25), p3(0.5, 0.2, 0.25)), 1.0);
    assert!((r.dist_sq.sqrt() - 0.25).abs() < 1e-15);
    let r = check(&a, &seg(p3(2.0, 0.0, -1.0), p3(2.0, 0.0, 1.0)), 1.0);
    assert!((r.dist_sq.sqrt() - 1.0).abs() < 1e-15);
    let r = check(&a, &seg(p3(-0.5, 0.0, 0.0), p3(2.5, 0.0, 0.0)), 1.0);
    assert!(r.intersecting);
    let r = check(&a, &seg(p3(1.5, 0.0, 0.0), p3(2.5, 0.0, 0.0)), 1.0);
    assert!(!r.intersecting && (r.dist_sq.sqrt() - 0.5).abs() < 1e-15);
    // Against a large polygon too.
    let big = regular_z(64, 0.0, 1.0, 0.0, (0.0, 0.0));
    let r = check(&big, &seg(p3(0.2, 0.1, -1.0), p3(0.3, 0.2, 1.0)), 1.0);
    assert!(r.intersecting);
    let r = check(&big, &seg(p3(1.5, 0.0, 1.0), p3(2.5, 0.3, -1.0)), 1.0);
    assert!(!r.intersecting);
    // Points.
    let pt = |p: Pt3| (vec![p], no_plane());
    let r = check(&a, &pt(p3(0.5, 0.5, 2.0)), 1.0);
    assert_eq!(r.dist_sq, 4.0);
    let r = check(&a, &pt(p3(0.5, 0.5, 0.0)), 1.0);
    assert!(r.intersecting);
    let r = check(&pt(p3(3.0, 0.0, 0.0)), &a, 1.0);
    assert_eq!(r.dist_sq, 4.0);
    let r = check(&pt(p3(3.0, 0.0, 0.0)), &seg(p3(0., 0., 0.), p3(1., 0., 0.)), 1.0);
    assert_eq!(r.dist_sq, 4.0);
    let r = check(&pt(p3(1.0, 0.0, 0.0)), &pt(p3(1.0, 0.0, 0.0)), 1.0);
    assert!(r.intersecting);
    // Segment–segment through polygon_distance.
    let r = check(&seg(p3(-1., 0., 0.), p3(1., 0., 0.)), &seg(p3(0., -1., 1.), p3(0., 1., 1.)), 1.0);
    assert_eq!(r.dist_sq, 1.0);
}

#[test]
fn offsets_sizes_slivers_duplicates() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let base_a = square_z(0.0, 1.0, 0.0, 0.0);
    let base_b = poly_in_frame(
        &p3(0.3, 0.2, 0.5),
        &Vec3::new(1.0, 0.2, 0.4).normalize(),
        &Vec3::new(-0.2, 1.0, 0.1).normalize(),
        &[(0.0, 0.0), (1.0, 0.0), (0.7, 0.8), (-0.1, 0.5)],
    );
    for &(off, size) in &[(0.0, 1.0), (1e6, 1.0), (0.0, 1e-4), (1e6, 1e-4), (-3e5, 1e3)] {
        for _ in 0..20 {
            let rot = nalgebra::Rotation3::from_axis_angle(
                &nalgebra::Unit::new_normalize(random_unit(&mut rng)),
                rng.random_range(0.0..6.0),
            );
            let shift = Vec3::new(off, -off, off * 0.5);
            let sc = |p: &Poly| -> Poly {
                let v: Vec<Pt3> = p.0.iter().map(|q| Pt3::from(q.coords * size)).collect();
                (v, Plane { normal: p.1.normal, offset: p.1.offset * size })
            };
            let a = rotate(&sc(&base_a), &rot, &shift);
            let b = rotate(&sc(&base_b), &rot, &shift);
            let r = check(&a, &b, 4.0);
            let expect = 0.5 * size;
            let scale = scale_of(&a.0, &b.0);
            assert!(
                (r.dist_sq.sqrt() - expect).abs() <= 64.0 * EPS * scale,
                "off {off} size {size}: {} vs {expect}",
                r.dist_sq.sqrt()
            );
        }
    }
    // Slivers and needles.
    let needle = poly_in_frame(&p3(0.0, 0.0, 0.3), &Vec3::x(), &Vec3::z(), &[(-1.0, 0.0), (1.0, -1e-9), (1.0, 1e-9)]);
    check(&base_a, &needle, 1.0);
    let sliver = poly_in_frame(
        &p3(0.0, 0.0, 0.0),
        &Vec3::x(),
        &Vec3::z(),
        &[(-3.0, -1e-12), (3.0, -1e-12), (3.0, 1e-12), (-3.0, 1e-12)],
    );
    let r = check(&base_a, &sliver, 1.0);
    assert!(r.intersecting);
    // Duplicate consecutive vertices (zero-length edges) in both loops, small and large.
    let dup = |p: &Poly| -> Poly {
        let mut v = Vec::new();
        for q in &p.0 {
            v.push(*q);
            v.push(*q);
        }
        (v, p.1)
    };
    check(&dup(&base_a), &dup(&base_b), 1.0);
    let big = regular_z(32, 0.3, 0.5, 0.0, (1.4, 0.0));
    check(&dup(&big), &dup(&base_a), 1.0);
    check(&dup(&base_b), &dup(&big), 1.0);
}

// ---------------------------------------------------------------- random

/// Random pairs of random convex polygons of 1..=80 vertices in random planes, at distances
/// from crossing to far apart.
#[test]
fn random_pairs_against_reference() {
    random_pairs(12345, 1500);
    println!("random pairs: worst |d - ref| = {:.1} eps*scale", worst_and_reset());
}

fn random_pairs(seed: u64, n: usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let sizes = [1usize, 2, 3, 3, 3, 4, 4, 5, 6, 8, 12, 17, 32, 64, 80];
    let mut crossing = 0;
    for it in 0..n {
        let ka = sizes[rng.random_range(0..sizes.len())];
        let kb = if it % 3 == 0 { ka } else { sizes[rng.random_range(0..sizes.len())] };
        let ka = ka.max(if it % 7 == 0 { 3 } else { 1 });
        let a = random_polygon(&mut rng, ka, &p3(0.0, 0.0, 0.0), 1.0);
        let dist = [0.0, 0.3, 0.8, 1.5, 3.0][it % 5];
        let c = Pt3::from(random_unit(&mut rng) * dist);
        let sz = rng.random_range(0.3..1.5);
        let b = random_polygon(&mut rng, kb, &c, sz);
        let r = check(&a, &b, 1.0);
        crossing += r.intersecting as usize;
    }
    assert!(crossing > n / 10, "too few crossing cases: {crossing}");
}

/// Near-degenerate families: parallel planes at tiny gaps, coplanar with tiny lateral gaps,
/// tiny tilts, nearly touching vertices and edges, all under random rotations (noise).
#[test]
fn random_near_degenerate() {
    near_degenerate(99, 1200);
    println!("near-degenerate: worst |d - ref| = {:.1} eps*scale", worst_and_reset());
}

fn near_degenerate(seed: u64, n: usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for it in 0..n {
        let ka = [3usize, 4, 6, 16, 32, 64][it % 6];
        let kb = [3usize, 4, 5, 24, 64, 4][(it / 6) % 6];
        let gap = [0.0, 1e-15, 1e-12, 1e-9, 1e-6, 1e-3][rng.random_range(0..6)];
        let tilt: f64 = [0.0, 0.0, 1e-12, 1e-8, 1e-4][rng.random_range(0..5)];
        let kind = it % 4;
        let a = regular_z(ka, 0.0, 1.0, rng.random_range(0.0..1.0), (0.0, 0.0));
        let (e1, e2) = (Vec3::new(tilt.cos(), 0.0, tilt.sin()), Vec3::y());
        let b = match kind {
            // stacked, overlapping in projection
            0 => {
                let pts: Vec<(f64, f64)> = regular_z(kb, 0.0, 0.6, rng.random_range(0.0..1.0), (0.0, 0.0))
                    .0
                    .iter()
                    .map(|p| (p.x, p.y))
                    .collect();
                poly_in_frame(&p3(0.2, -0.1, gap + tilt * 0.6), &e1, &e2, &pts)
            }
            // coplanar side by side (2D gap)
            1 => {
                let r = 0.5;
                let pts: Vec<(f64, f64)> =
                    regular_z(kb, 0.0, r, 0.0, (0.0, 0.0)).0.iter().map(|p| (p.x, p.y)).collect();
                // leftmost vertex of b at x = r cos(pi) = -r when kb even
                poly_in_frame(&p3(1.0 + r + gap, 0.0, 0.0), &e1, &e2, &pts)
            }
            // parallel planes, offset laterally (edge–edge or vertex–edge optimum)
            2 => {
                let pts: Vec<(f64, f64)> =
                    regular_z(kb, 0.0, 0.5, 0.3, (0.0, 0.0)).0.iter().map(|p| (p.x, p.y)).collect();
                poly_in_frame(&p3(1.6 + gap, 0.3, gap), &e1, &e2, &pts)
            }
            // tilted polygon touching / hovering by a vertex
            _ => {
                let f1 = Vec3::new(1.0, 0.0, 1.0).normalize();
                let f2 = Vec3::new(0.0, 1.0, 0.5).normalize();
                let pts: Vec<(f64, f64)> =
                    regular_z(kb, 0.0, 0.5, 0.0, (0.5, 0.0)).0.iter().map(|p| (p.x, p.y)).collect();
                // vertex 0 of b is at local (1.0, 0): place it at height `gap` above A
                let o = p3(0.1, 0.1, gap) - f1 * 1.0;
                poly_in_frame(&o, &f1, &f2, &pts)
            }
        };
        let rot = nalgebra::Rotation3::from_axis_angle(
            &nalgebra::Unit::new_normalize(random_unit(&mut rng)),
            rng.random_range(0.0..6.0),
        );
        let shift = if it % 5 == 0 { Vec3::new(1e6, 2e6, -1e6) } else { Vec3::zeros() };
        let a = rotate(&a, &rot, &shift);
        let b = rotate(&b, &rot, &shift);
        check(&a, &b, 1.0);
    }
}

/// Nearly coplanar polygons at tiny tilts: crossing through each other's interior (distance
/// 0), and straddling each other's plane while laterally apart (distance = the lateral gap,
/// to rounding). This is where the transversal test is ill-conditioned.
#[test]
fn near_coplanar_tilted() {
    coplanar_tilted(2024, 600);
    println!("near-coplanar tilted: worst |d - ref| = {:.1} eps*scale", worst_and_reset());
}

fn coplanar_tilted(seed: u64, n: usize) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for it in 0..n {
        let ka = [3usize, 4, 7, 32, 64][it % 5];
        let kb = [3usize, 4, 12, 48][(it / 5) % 4];
        let tilt: f64 = [1e-15, 1e-13, 1e-11, 1e-9, 1e-6, 1e-3][rng.random_range(0..6)];
        let lateral = [0.0, 0.0, 1e-12, 1e-9, 1e-6, 0.3][rng.random_range(0..6)];
        let a = regular_z(ka, 0.0, 1.0, rng.random_range(0.0..1.0), (0.0, 0.0));
        let rb = 0.5;
        let pts: Vec<(f64, f64)> =
            regular_z(kb, 0.0, rb, rng.random_range(0.0..1.0), (0.0, 0.0)).0.iter().map(|p| (p.x, p.y)).collect();
        // Tilt about the y axis through B's center; B's center at x = cx: inside A when
        // `lateral == 0` (crossing), beyond A's rightmost point otherwise.
        let cx = if lateral == 0.0 { rng.random_range(-0.3..0.3) } else { 1.0 + rb + lateral };
        let e1 = Vec3::new(tilt.cos(), 0.0, tilt.sin());
        let b = poly_in_frame(&p3(cx, rng.random_range(-0.2..0.2), 0.0), &e1, &Vec3::y(), &pts);
        let rot = nalgebra::Rotation3::from_axis_angle(
            &nalgebra::Unit::new_normalize(random_unit(&mut rng)),
            rng.random_range(0.0..6.0),
        );
        let shift = if it % 3 == 0 { Vec3::new(-2e5, 1e6, 3e5) } else { Vec3::zeros() };
        let (a, b) = (rotate(&a, &rot, &shift), rotate(&b, &rot, &shift));
        let r = check(&a, &b, 1.0);
        if lateral == 0.0 {
            let tol = 64.0 * EPS * scale_of(&a.0, &b.0);
            assert!(r.dist_sq.sqrt() <= tol, "crossing at tilt {tilt:e}: {r:?}");
        }
    }
}

/// A "merged CAD face": a rectangle whose sides carry many collinear vertices.
fn cad_rect(o: &Pt3, e1: &Vec3, e2: &Vec3, w: f64, h: f64, per_side: usize) -> Poly {
    let mut pts = Vec::new();
    for i in 0..per_side {
        pts.push((w * i as f64 / per_side as f64, 0.0));
    }
    for i in 0..per_side {
        pts.push((w, h * i as f64 / per_side as f64));
    }
    for i in 0..per_side {
        pts.push((w - w * i as f64 / per_side as f64, h));
    }
    for i in 0..per_side {
        pts.push((0.0, h - h * i as f64 / per_side as f64));
    }
    poly_in_frame(o, e1, e2, &pts)
}

/// Exact contacts (shared edge, crossing edges, vertex on edge, vertex on face) of random
/// polygons, then rotated and shifted: rounding-level distances; plus collinear-vertex faces
/// and near-duplicate vertices.
#[test]
fn contacts_cad_faces_near_duplicates() {
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let mut stats = (0u32, 0u32);
    let mut worst_contact: f64 = 0.0;
    for it in 0..800 {
        let k = [3usize, 4, 6, 20, 64][it % 5];
        let a = regular_z(k, 0.0, 1.0, 0.0, (0.0, 0.0));
        // Vertex 0 of `a` is (1, 0, 0); edge 0 runs from it towards vertex 1.
        let (v0, v1) = (a.0[0], a.0[1]);
        let tilt: f64 = rng.random_range(0.2..3.0);
        let b = match it % 4 {
            // hinge: share edge 0 exactly, other plane
            0 => {
                let e = (v1 - v0).normalize();
                let out = Vec3::new(v0.x + v1.x, v0.y + v1.y, 0.0).normalize();
                let f2 = out * tilt.cos() + Vec3::z() * tilt.sin();
                let len = (v1 - v0).norm();
                poly_in_frame(&v0, &e, &f2, &[(0.0, 0.0), (len, 0.0), (len * 0.6, 0.8), (0.1, 0.5)])
            }
            // edge crossing edge 0 at its midpoint, from above
            1 => {
                let m = nalgebra::center(&v0, &v1);
                let dir = Vec3::new(0.0, 0.0, 1.0) * tilt.sin() + (v1 - v0).normalize().cross(&Vec3::z()) * tilt.cos();
                let f2 = (v1 - v0).normalize().cross(&dir).normalize();
                poly_in_frame(&m, &dir, &f2, &[(0.0, 0.0), (0.7, -0.2), (0.6, 0.4)])
            }
            // vertex on edge 0 (midpoint), polygon above
            2 => {
                let m = nalgebra::center(&v0, &v1);
                let f1 = Vec3::new(0.3, 0.2, 1.0).normalize();
                let f2 = f1.cross(&Vec3::x()).normalize();
                poly_in_frame(&m, &f1, &f2, &[(0.0, 0.0), (0.7, -0.3), (0.8, 0.3)])
            }
            // CAD face against a polygon: near contact (vertex on face at small gaps)
            _ => {
                let f1 = Vec3::new(1.0, 0.1, 0.7).normalize();
                let f2 = f1.cross(&Vec3::y()).normalize();
                let gap = [0.0, 1e-12, 1e-6][rng.random_range(0..3)];
                cad_rect(&p3(0.2, 0.1, gap), &f1, &f2, 0.6, 0.4, rng.random_range(1..30))
            }
        };
        let a = if it % 5 == 4 && it % 4 == 3 {
            cad_rect(&p3(-0.5, -0.5, 0.0), &Vec3::x(), &Vec3::y(), 1.0, 1.0, 25)
        } else {
            a
        };
        // Near-duplicate vertices: split some vertices into two 1e-15-apart copies.
        let jitter = |p: &Poly, rng: &mut ChaCha8Rng| -> Poly {
            let mut v = Vec::new();
            for q in &p.0 {
                v.push(*q);
                if rng.random_range(0..4) == 0 {
                    v.push(q + Vec3::new(1e-15, -1e-15, 0.0));
                }
            }
            (v, p.1)
        };
        let (a, b) = if it % 3 == 0 { (jitter(&a, &mut rng), jitter(&b, &mut rng)) } else { (a, b) };
        let rot = nalgebra::Rotation3::from_axis_angle(
            &nalgebra::Unit::new_normalize(random_unit(&mut rng)),
            rng.random_range(0.0..6.0),
        );
        let shift = if it % 7 == 0 { Vec3::new(1e6, -1e6, 5e5) } else { Vec3::zeros() };
        let (a, b) = (rotate(&a, &rot, &shift), rotate(&b, &rot, &shift));
        let mut st = Stats::default();
        let r = distance_impl(&a.0, &a.1, &b.0, &b.1, &mut st);
        check_result(&a, &b, &r, 2.0);
        stats.0 = stats.0.max(st.refined_pairs);
        stats.1 += st.refine_ran as u32;
        if it % 4 != 3 {
            let es = EPS * scale_of(&a.0, &b.0);
            assert!(r.dist_sq.sqrt() <= 128.0 * es, "contact {}: {r:?}", it % 4);
            worst_contact = worst_contact.max(r.dist_sq.sqrt() / es);
        }
    }
    println!(
        "contacts: max refined members {}, fallbacks {}, worst contact distance {worst_contact:.1} eps*scale",
        stats.0, stats.1
    );
}

/// The large-polygon path must not degrade to the quadratic enumeration in the common cases.
#[test]
fn large_path_prunes() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut worst = 0;
    for it in 0..150 {
        let k = [32usize, 64, 100][it % 3];
        let a = random_polygon(&mut rng, k, &p3(0.0, 0.0, 0.0), 1.0);
        let c = Pt3::from(random_unit(&mut rng) * 2.5);
        let b = random_polygon(&mut rng, k, &c, 1.0);
        let mut st = Stats::default();
        let r = distance_impl(&a.0, &a.1, &b.0, &b.1, &mut st);
        check_result(&a, &b, &r, 1.0);
        assert!(st.large_path);
        // Disjoint random pairs: settled by the first certificate, without the heights pass.
        assert_eq!(st.stage, 1, "{st:?}");
        worst = worst.max(st.refined_pairs);
    }
    // Stacked coaxial caps and side-by-side coplanar caps, rotated (noisy).
    for it in 0..48 {
        let gap = [1.0, 1e-6, 1e-9, 0.0][it % 4];
        let a = regular_z(64, 0.0, 1.0, 0.0, (0.0, 0.0));
        let b = if it % 8 < 4 {
            regular_z(64, gap, 1.0, 0.0, (0.0, 0.0))
        } else {
            regular_z(64, 0.0, 1.0, 0.0, (2.0 + gap, 0.0))
        };
        let rot = nalgebra::Rotation3::from_axis_angle(
            &nalgebra::Unit::new_normalize(random_unit(&mut rng)),
            rng.random_range(0.0..6.0),
        );
        let (a, b) = (rotate(&a, &rot, &Vec3::zeros()), rotate(&b, &rot, &Vec3::zeros()));
        let mut st = Stats::default();
        let r = distance_impl(&a.0, &a.1, &b.0, &b.1, &mut st);
        check_result(&a, &b, &r, 1.0);
        if gap > 0.0 {
            assert!(!st.refine_ran, "gap {gap}: {st:?}");
        }
        worst = worst.max(st.refined_pairs);
    }
    assert!(worst <= 200, "pruned enumeration evaluated {worst} members");
}

#[test]
fn no_nan_on_degenerate_input() {
    let z = no_plane();
    let p = p3(1.0, 2.0, 3.0);
    // All vertices equal, collinear "polygons", zero plane for a polygon.
    let same = vec![p; 5];
    let line: Vec<Pt3> = (0..5).map(|i| p3(i as f64, 0.0, 0.0)).collect();
    let sq = square_z(0.0, 1.0, 0.0, 0.0);
    for (x, px) in [(&same, &z), (&line, &z), (&sq.0, &z), (&sq.0, &sq.1)] {
        for (y, py) in [(&same, &z), (&line, &z), (&sq.0, &z), (&sq.0, &sq.1)] {
            let r = polygon_distance(x, px, y, py);
            assert!(
                r.dist_sq.is_finite() && r.point_a.coords.iter().chain(r.point_b.coords.iter()).all(|c| c.is_finite()),
                "{r:?}"
            );
        }
    }
    let r = polygon_distance(&[], &z, &sq.0, &sq.1);
    assert!(r.dist_sq.is_infinite() && !r.intersecting);
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(400))]
    #[test]
    fn proptest_triangles_and_quads(seed in 0u64..u64::MAX, ka in 3usize..5, kb in 1usize..5, d in 0.0f64..3.0) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let a = random_polygon(&mut rng, ka, &p3(0.0, 0.0, 0.0), 1.0);
        let c = Pt3::from(random_unit(&mut rng) * d);
        let b = random_polygon(&mut rng, kb, &c, 1.0);
        check(&a, &b, 1.0);
    }
}

/// Long randomized run over many seeds: `cargo test --release soak -- --ignored`.
#[test]
#[ignore = "long soak run, opt-in: cargo test --release soak -- --ignored"]
fn soak() {
    let seeds: u64 = std::env::var("SOAK").ok().and_then(|s| s.parse().ok()).unwrap_or(20);
    for seed in 0..seeds {
        random_pairs(1000 + seed, 4000);
        near_degenerate(2000 + seed, 3000);
        coplanar_tilted(3000 + seed, 1500);
    }
    println!("soak ({seeds} seeds x 8500 pairs): worst |d - ref| = {:.1} eps*scale", worst_and_reset());
}
