//! Low-dimensional clouds (points, segments, flat polygons) and clouds near the flat/solid
//! boundary of dimension detection.

use super::*;

#[test]
fn single_point_and_copies_give_a_point_body() {
    let poly = hull_ok(&[p(1.5, -2.0, 3.25)]);
    assert_eq!(poly.kind(), BodyKind::Point);
    assert_eq!(poly.num_faces(), 1);
    assert_eq!(poly.face(0), &[0]);
    assert_eq!(*poly.vertex(0), p(1.5, -2.0, 3.25));

    let copies = vec![p(1e6, 2e6, -3e6); 1000];
    let poly = hull_ok(&copies);
    assert_eq!((poly.kind(), poly.num_vertices()), (BodyKind::Point, 1));

    // A cluster within the tolerance of one point.
    let c = p(0.3, 0.1, -0.7);
    let tol = cloud_tol(&[c]);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let cluster: Vec<_> = (0..500)
        .map(|_| {
            c + Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))
                * 0.2
                * tol
        })
        .collect();
    let poly = hull_ok(&cluster);
    assert_eq!(poly.kind(), BodyKind::Point);
    let zero = hull_ok(&[p(0.0, 0.0, 0.0), p(-0.0, 0.0, 0.0)]);
    assert_eq!(zero.kind(), BodyKind::Point);
}

#[test]
fn two_points_give_a_segment() {
    let a = p(0.1, 0.2, 0.3);
    let b = p(-1.0, 4.0, 2.0);
    let poly = hull_ok(&[a, b, a, b]);
    assert_eq!(poly.kind(), BodyKind::Segment);
    assert_eq!(poly.num_vertices(), 2);
    assert_eq!(poly.face(0).len(), 2);
    let vs: HashSet<[u64; 3]> = poly.vertices().iter().map(|q| [q.x.to_bits(), q.y.to_bits(), q.z.to_bits()]).collect();
    assert!(vs.contains(&[a.x.to_bits(), a.y.to_bits(), a.z.to_bits()]));
    assert!(vs.contains(&[b.x.to_bits(), b.y.to_bits(), b.z.to_bits()]));
}

#[test]
fn collinear_points_give_the_extreme_segment() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for &offset in &[0.0, 1e6] {
        let rot = random_rotation(&mut rng);
        let o = Vector3::new(offset, -offset, 0.5 * offset);
        let line: Vec<_> = (0..200).map(|i| p(i as f64 / 199.0 * 3.0 - 1.0, 0.0, 0.0)).collect();
        let mut pts = transform(&line, &rot, o);
        pts.reverse();
        pts.swap(0, 100);
        let poly = hull_ok(&pts);
        assert_eq!(poly.kind(), BodyKind::Segment, "offset {offset}");
        let ends = [rot * line[0] + o, rot * line[199] + o];
        for q in poly.vertices() {
            assert!(ends.iter().any(|e| e == q), "{q:?} is not an end");
        }
    }
}

#[test]
fn three_points_give_a_triangle_polygon() {
    let pts = [p(0.0, 0.0, 0.0), p(1.0, 0.0, 0.0), p(0.0, 1.0, 0.5)];
    let poly = hull_ok(&pts);
    assert_eq!(poly.kind(), BodyKind::Polygon);
    assert_eq!(poly.num_faces(), 2);
    assert_eq!(face_sizes(&poly), vec![3, 3]);
    let (n0, n1) = (poly.plane(0).normal, poly.plane(1).normal);
    assert!((n0 + n1).norm() < 1e-12);
}

#[test]
fn coplanar_points_give_a_polygon_without_collinear_vertices() {
    let square = [p(0.0, 0.0, 1.0), p(1.0, 0.0, 1.0), p(1.0, 1.0, 1.0), p(0.0, 1.0, 1.0)];
    let poly = hull_ok(&square);
    assert_eq!(poly.kind(), BodyKind::Polygon);
    assert_eq!(face_sizes(&poly), vec![4, 4]);
    let mut more = square.to_vec();
    more.extend([p(0.5, 0.5, 1.0), p(0.5, 0.0, 1.0), p(1.0, 0.25, 1.0), p(0.0, 0.75, 1.0), p(0.5, 1.0, 1.0)]);
    let poly = hull_ok(&more);
    assert_eq!(face_sizes(&poly), vec![4, 4]);
    assert_eq!(poly.num_vertices(), 4);
}

#[test]
fn flat_clouds_give_polygons() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for trial in 0..20 {
        let flat: Vec<_> = (0..300).map(|_| p(rng.random_range(-1.0..1.0), rng.random_range(-2.0..2.0), 0.0)).collect();
        let poly = hull_ok(&flat);
        assert_eq!(poly.kind(), BodyKind::Polygon);
        // Rotated (planar only up to rounding) and translated.
        let offset = if trial % 2 == 0 { 0.0 } else { 1e6 };
        let pts = transform(&flat, &random_rotation(&mut rng), Vector3::new(offset, 0.3 * offset, -offset));
        let rotated = hull_ok(&pts);
        assert_eq!(rotated.kind(), BodyKind::Polygon, "trial {trial}");
        assert_eq!(rotated.num_faces(), 2);
        let (f0, f1) = (rotated.face(0), rotated.face(1));
        let rev: Vec<u32> = f1.iter().rev().copied().collect();
        assert!((0..f0.len()).any(|s| (0..f0.len()).all(|i| f0[(i + s) % f0.len()] == rev[i])));
    }
}

#[test]
fn rotated_grid_square_keeps_only_its_corners() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let grid: Vec<_> = (0..2500).map(|i| p((i % 50) as f64 / 49.0, (i / 50) as f64 / 49.0, 0.0)).collect();
    for _ in 0..5 {
        let pts = transform(&grid, &random_rotation(&mut rng), Vector3::new(3.0, -2.0, 1.0));
        let poly = hull_ok(&pts);
        assert_eq!(poly.kind(), BodyKind::Polygon);
        assert_eq!(face_sizes(&poly), vec![4, 4]);
    }
}

#[test]
fn circle_points_give_a_polygon_with_all_of_them() {
    let n = 100_000;
    let pts: Vec<_> = (0..n)
        .map(|i| {
            let t = i as f64 / n as f64 * std::f64::consts::TAU;
            p(t.cos(), t.sin(), 0.25)
        })
        .collect();
    let poly = timed_hull("circle", &pts, true);
    assert_eq!(poly.kind(), BodyKind::Polygon);
    assert_eq!(poly.num_vertices(), n);
}

#[test]
fn thin_clouds_with_noise_are_solids() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for trial in 0..20 {
        let rot = random_rotation(&mut rng);
        let noise = if trial < 10 { 1e-9 } else { 1e-11 };
        let thin: Vec<_> = (0..400)
            .map(|_| p(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-noise..noise)))
            .collect();
        let poly = hull_conditioned(&transform(&thin, &rot, Vector3::new(0.5, 0.0, -0.25)));
        assert_eq!(poly.kind(), BodyKind::Solid, "trial {trial}");
        assert!(poly.volume() > 0.0);
    }
}

#[test]
fn slabs_near_the_tolerance_are_valid_either_way() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    for trial in 0..40 {
        let k = 0.5 + trial as f64 * 0.25;
        let base: Vec<_> = (0..200).map(|_| p(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), 0.0)).collect();
        let tol = cloud_tol(&base);
        let mut pts: Vec<_> = base.iter().map(|q| p(q.x, q.y, rng.random_range(-1.0..1.0) * k * tol)).collect();
        if trial % 2 == 1 {
            pts = transform(&pts, &random_rotation(&mut rng), Vector3::zeros());
        }
        hull_conditioned(&pts);
    }
}
