//! Solids: Quickhull, coplanar merging and edge simplification on known shapes.

use super::*;

fn platonic() -> Vec<(&'static str, Vec<Point3<f64>>, usize, usize)> {
    let phi = (1.0 + 5f64.sqrt()) / 2.0;
    let mut ico = Vec::new();
    let mut dod = cube_corners(1.0);
    for s1 in [-1.0, 1.0] {
        for s2 in [-1.0, 1.0] {
            ico.extend([p(0.0, s1, s2 * phi), p(s1, s2 * phi, 0.0), p(s1 * phi, 0.0, s2)]);
            dod.extend([p(0.0, s1 / phi, s2 * phi), p(s1 / phi, s2 * phi, 0.0), p(s1 * phi, 0.0, s2 / phi)]);
        }
    }
    let tet = vec![p(1.0, 1.0, 1.0), p(1.0, -1.0, -1.0), p(-1.0, 1.0, -1.0), p(-1.0, -1.0, 1.0)];
    let oct = vec![
        p(1.0, 0.0, 0.0),
        p(-1.0, 0.0, 0.0),
        p(0.0, 1.0, 0.0),
        p(0.0, -1.0, 0.0),
        p(0.0, 0.0, 1.0),
        p(0.0, 0.0, -1.0),
    ];
    vec![
        ("tetrahedron", tet, 4, 3),
        ("cube", cube_corners(1.0), 6, 4),
        ("octahedron", oct, 8, 3),
        ("dodecahedron", dod, 12, 5),
        ("icosahedron", ico, 20, 3),
    ]
}

#[test]
fn platonic_solids_have_their_faces() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for (name, pts, faces, size) in platonic() {
        for trial in 0..10 {
            let pts = if trial == 0 {
                pts.clone()
            } else {
                let o = if trial % 2 == 0 { Vector3::new(1e6, -2e6, 5e5) } else { Vector3::new(0.1, 0.2, 0.3) };
                transform(&pts, &random_rotation(&mut rng), o)
            };
            let poly = hull_ok(&pts);
            assert_eq!(poly.kind(), BodyKind::Solid);
            assert_eq!(poly.num_faces(), faces, "{name} trial {trial}");
            assert_eq!(poly.num_vertices(), pts.len(), "{name}");
            assert!(face_sizes(&poly).iter().all(|&s| s == size), "{name}: {:?}", face_sizes(&poly));
        }
    }
}

/// Rotated boxes of aspect up to 1e6 stay boxes. Their long faces are exact but so skinny
/// that the polyhedron's Newell planes drift by more than the fixed tolerance of
/// `validate(4.0)` from aspect ~1e3 on; the conditioned check grants that drift.
#[test]
fn thin_rods_are_boxes() {
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    for &w in &[1e-2, 1e-3, 1e-4, 1e-6] {
        for _ in 0..20 {
            let rod: Vec<_> =
                (0..8).map(|i| p((i & 1) as f64, ((i >> 1) & 1) as f64 * w, ((i >> 2) & 1) as f64 * w)).collect();
            let pts = transform(&rod, &random_rotation(&mut rng), Vector3::new(0.3, 0.2, 0.1));
            let poly = hull_conditioned(&pts);
            assert_eq!(face_sizes(&poly), vec![4; 6], "width {w}");
        }
    }
}

/// A cube with random points inside, on its faces and on its edges, and duplicated corners.
fn cube_with_extras(rng: &mut ChaCha8Rng, h: f64) -> Vec<Point3<f64>> {
    let mut pts = cube_corners(h);
    for _ in 0..300 {
        let mut v = [rng.random_range(-h..h), rng.random_range(-h..h), rng.random_range(-h..h)];
        let kind = rng.random_range(0..3);
        let a = rng.random_range(0..3);
        if kind >= 1 {
            v[a] = if rng.random_bool(0.5) { h } else { -h };
        }
        if kind == 2 {
            let b = (a + 1) % 3;
            v[b] = if rng.random_bool(0.5) { h } else { -h };
        }
        pts.push(p(v[0], v[1], v[2]));
    }
    pts.extend(cube_corners(h));
    pts
}

#[test]
fn cube_with_points_inside_and_on_faces_and_edges() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    for _ in 0..10 {
        let pts = cube_with_extras(&mut rng, 1.0);
        let poly = hull_ok(&pts);
        assert_eq!(face_sizes(&poly), vec![4; 6]);
        assert_eq!(poly.num_vertices(), 8);
        assert!((poly.volume() - 8.0).abs() < 1e-12);
    }
}

#[test]
fn rotated_and_translated_cubes_keep_six_faces() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for trial in 0..40 {
        let base = if trial % 2 == 0 { cube_corners(0.5) } else { cube_with_extras(&mut rng, 0.5) };
        let o = match trial % 4 {
            0 | 1 => Vector3::new(0.2, -0.1, 0.05),
            _ => Vector3::new(1e6, 1e6, -1e6),
        };
        let pts = transform(&base, &random_rotation(&mut rng), o);
        let poly = hull_ok(&pts);
        assert_eq!(face_sizes(&poly), vec![4; 6], "trial {trial}");
        assert_eq!(poly.num_vertices(), 8, "trial {trial}");
    }
}

#[test]
fn tiny_bodies_keep_their_shape() {
    let mut rng = ChaCha8Rng::seed_from_u64(10);
    for &size in &[1e-4, 1e-8] {
        for trial in 0..10 {
            let base = cube_with_extras(&mut rng, size / 2.0);
            let o = if trial < 5 { Vector3::zeros() } else { Vector3::new(3.0 * size, -size, 0.5) };
            let pts = transform(&base, &random_rotation(&mut rng), o);
            let poly = hull_ok(&pts);
            assert_eq!(face_sizes(&poly), vec![4; 6], "size {size} trial {trial}");
        }
    }
    // 1e-4 at an offset of 1e6: 1e-10 rounding on a 1e-8 tolerance, still a cube.
    for _ in 0..5 {
        let pts = transform(&cube_corners(0.5e-4), &random_rotation(&mut rng), Vector3::new(1e6, 2e6, -1e6));
        let poly = hull_ok(&pts);
        assert_eq!(face_sizes(&poly), vec![4; 6]);
    }
}

#[test]
fn prisms_have_n_plus_two_faces() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for &n in &[3usize, 4, 5, 7, 12, 50, 200, 1000] {
        let mut base = Vec::new();
        for i in 0..n {
            let t = i as f64 / n as f64 * std::f64::consts::TAU;
            base.push(p(t.cos(), t.sin(), 0.0));
            base.push(p(t.cos(), t.sin(), 1.5));
        }
        let poly = hull_ok(&base);
        assert_eq!(poly.num_faces(), n + 2, "n = {n}");
        let rotated = transform(&base, &random_rotation(&mut rng), Vector3::new(-0.5, 2.0, 1.0));
        let poly = hull_ok(&rotated);
        assert_eq!(poly.num_faces(), n + 2, "rotated n = {n}");
    }
}

fn grid_on_cube_faces(m: usize) -> Vec<Point3<f64>> {
    let mut pts = Vec::new();
    let c = |i: usize| i as f64 / (m - 1) as f64 * 2.0 - 1.0;
    for a in 0..3 {
        for s in [-1.0, 1.0] {
            for i in 0..m {
                for j in 0..m {
                    let mut v = [0.0; 3];
                    v[a] = s;
                    v[(a + 1) % 3] = c(i);
                    v[(a + 2) % 3] = c(j);
                    pts.push(p(v[0], v[1], v[2]));
                }
            }
        }
    }
    pts
}

#[test]
fn grid_on_cube_faces_merges_to_six_faces() {
    let pts = grid_on_cube_faces(200);
    let poly = timed_hull("grid on cube faces", &pts, true);
    assert_eq!(face_sizes(&poly), vec![4; 6]);
    assert_eq!(poly.num_vertices(), 8);
}

#[test]
fn rotated_grid_on_cube_faces_merges_to_six_faces() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    let grid = grid_on_cube_faces(60);
    for trial in 0..4 {
        let o = if trial % 2 == 0 { Vector3::zeros() } else { Vector3::new(1e6, 0.0, 1e6) };
        let pts = transform(&grid, &random_rotation(&mut rng), o);
        let poly = timed_hull("rotated grid", &pts, true);
        assert_eq!(poly.num_faces(), 6, "trial {trial}: {:?}", face_sizes(&poly));
    }
    let pts = transform(&grid_on_cube_faces(200), &random_rotation(&mut rng), Vector3::new(0.1, 0.2, 0.3));
    let poly = timed_hull("rotated grid", &pts, true);
    assert_eq!(poly.num_faces(), 6);
}

#[test]
fn random_points_on_a_sphere() {
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    for &n in &[10usize, 100, 2000] {
        let pts = on_sphere(&mut rng, n);
        let poly = hull_ok(&pts);
        assert_eq!(poly.num_vertices(), n);
    }
}

#[test]
fn hundred_thousand_points_on_a_sphere() {
    let mut rng = ChaCha8Rng::seed_from_u64(14);
    let pts = on_sphere(&mut rng, 100_000);
    let start = Instant::now();
    let poly = convex_hull(&pts).expect("hull");
    eprintln!("sphere of 100k points: {:?} ({} faces)", start.elapsed(), poly.num_faces());
    check(&pts, &poly);
    assert_eq!(poly.num_vertices(), 100_000);
}

#[test]
fn uv_sphere_with_repeated_poles() {
    let (rings, segs) = (200usize, 250usize);
    let mut pts = Vec::new();
    for i in 0..=rings {
        let th = i as f64 / rings as f64 * std::f64::consts::PI;
        for j in 0..segs {
            let ph = j as f64 / segs as f64 * std::f64::consts::TAU;
            pts.push(p(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()));
        }
    }
    let poly = timed_hull("uv sphere", &pts, true);
    // Poles collapse to one vertex each; every ring is a vertex ring.
    assert_eq!(poly.num_vertices(), (rings - 1) * segs + 2);
}

#[test]
fn integer_points_on_a_sphere_are_exactly_cospherical() {
    let r2 = 25 * 25;
    let mut pts = Vec::new();
    for x in -25i32..=25 {
        for y in -25i32..=25 {
            let z2 = r2 - x * x - y * y;
            if z2 >= 0 {
                let z = (z2 as f64).sqrt();
                if z == z.round() {
                    pts.push(p(x as f64, y as f64, z));
                    pts.push(p(x as f64, y as f64, -z));
                }
            }
        }
    }
    let poly = hull_ok(&pts);
    assert_eq!(poly.kind(), BodyKind::Solid);
}

#[test]
fn duplicates_and_near_duplicates_are_welded() {
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let tol = cloud_tol(&cube_corners(1.0));
    let mut pts = Vec::new();
    for _ in 0..5 {
        for c in cube_corners(1.0) {
            pts.push(c);
            pts.push(
                c + Vector3::new(rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3))
                    * tol,
            );
        }
    }
    let poly = hull_ok(&pts);
    assert_eq!(poly.num_vertices(), 8);
    assert_eq!(face_sizes(&poly), vec![4; 6]);
}

#[test]
fn random_clouds_of_many_shapes() {
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    for trial in 0..300 {
        let n = rng.random_range(1..400);
        let coarse = rng.random_range(0..3);
        let mut pts: Vec<_> = (0..n)
            .map(|_| {
                let mut v =
                    Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
                if coarse > 0 {
                    v = (v * 4.0 * coarse as f64).map(f64::round);
                }
                Point3::from(v)
            })
            .collect();
        if trial % 3 == 0 {
            pts = transform(&pts, &random_rotation(&mut rng), Vector3::new(1e3, 0.0, 0.0));
        }
        hull_conditioned(&pts);
    }
}

#[test]
fn cylinder_meshes_like_robot_links() {
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    for &segments in &[16usize, 64, 256] {
        for trial in 0..6 {
            let o = if trial < 3 { Vector3::new(0.3, -0.2, 0.8) } else { Vector3::new(1e3, 2e3, -5e2) };
            let pts = transform(&cylinder(segments, 0.05, 0.3), &random_rotation(&mut rng), o);
            let poly = hull_conditioned(&pts);
            assert_eq!(poly.num_faces(), segments + 2, "segments {segments} trial {trial}");
            assert_eq!(poly.num_vertices(), 2 * segments);
        }
    }
}

#[test]
fn random_points_on_rotated_cube_faces() {
    let mut rng = ChaCha8Rng::seed_from_u64(18);
    let mut base = cube_corners(1.0);
    for _ in 0..100_000 {
        let mut v = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
        v[rng.random_range(0..3)] = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        base.push(p(v[0], v[1], v[2]));
    }
    let pts = transform(&base, &random_rotation(&mut rng), Vector3::new(0.5, 0.25, -0.125));
    let poly = timed_hull("random points on rotated cube faces", &pts, true);
    assert_eq!(face_sizes(&poly), vec![4; 6]);
}

/// The unit cube's corners plus `n` points on its faces, each moved off its face by up to
/// `noise` (absolute).
fn noisy_cube(rng: &mut ChaCha8Rng, n: usize, noise: f64) -> Vec<Point3<f64>> {
    let mut pts = cube_corners(1.0);
    for _ in 0..n {
        let mut v = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
        let a = rng.random_range(0..3);
        let s = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        v[a] = s * (1.0 + rng.random_range(-1.0..1.0) * noise);
        pts.push(p(v[0], v[1], v[2]));
    }
    pts
}

#[test]
fn noise_below_the_tolerance_on_cube_faces_still_merges() {
    let mut rng = ChaCha8Rng::seed_from_u64(19);
    let tol = cloud_tol(&cube_corners(1.0));
    for &k in &[0.25, 0.5, 0.9] {
        let pts = noisy_cube(&mut rng, 5000, k * tol);
        let poly = hull_conditioned(&pts);
        assert_eq!(poly.num_faces(), 6, "noise {k} tol: {:?}", face_sizes(&poly));
    }
}

#[test]
fn noise_above_the_tolerance_on_cube_faces_is_valid() {
    let mut rng = ChaCha8Rng::seed_from_u64(20);
    let tol = cloud_tol(&cube_corners(1.0));
    for &k in &[1.5, 3.0, 10.0, 100.0] {
        let pts = noisy_cube(&mut rng, 3000, k * tol);
        let pts = transform(&pts, &random_rotation(&mut rng), Vector3::zeros());
        hull_conditioned(&pts);
    }
}

#[test]
fn large_clusters_weld_quickly() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let mut pts = cube_corners(1.0);
    let tol = cloud_tol(&pts);
    for c in cube_corners(1.0) {
        for _ in 0..20_000 {
            let d = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
            pts.push(c + d * 0.25 * tol);
        }
    }
    let poly = timed_hull("cube with clustered corners", &pts, true);
    assert_eq!(face_sizes(&poly), vec![4; 6]);
    // Clusters a few tolerances wide are tiny polytopes of their own: valid, not merged away.
    for q in pts.iter_mut().skip(8) {
        *q = Point3::from(q.coords.map(|c| c.signum()) + (q.coords - q.coords.map(|c| c.signum())) * 12.0);
    }
    timed_hull("cube with wider clusters", &pts, false);
}

/// Regression (found by `proptest_nearly_degenerate_clouds`): clusters on a line, so that
/// the hull has needle triangles and a point lies beyond a needle's tip, barely above its
/// plane. A margin-based "projects into the triangle" test let that point be dropped
/// although it is 0.23 outside.
#[test]
fn point_beyond_a_needle_tip_is_kept() {
    let raw = [
        [-1.1949191968573811, 0.17849742941818816, -0.7350556310054367],
        [-1.0483715185129217, -0.12680298032492882, -0.36720316359151617],
        [-0.9018238401685121, -0.4321033900680557, 0.0006493038224357761],
        [-0.7552761618240345, -0.7374037998111603, 0.3685017712364205],
        [-0.7552761618240711, -0.7374037998111923, 0.368501771236424],
        [-0.6087284834796187, -1.0427042095542842, 0.7363542386503469],
        [-0.6087284834796195, -1.0427042095543169, 0.736354238650365],
        [-0.6087284834795992, -1.0427042095542836, 0.7363542386503797],
        [-0.15781656339538241, -0.8266525145203067, 0.7360295867391365],
        [-0.15781656339539785, -0.8266525145202713, 0.7360295867391538],
        [-0.1578165633953641, -0.8266525145202602, 0.7360295867391609],
        [0.15781656339537142, 0.8266525145202595, -0.7360295867391539],
        [0.15781656339538497, 0.8266525145203023, -0.7360295867391463],
        [0.6087284834796333, 1.0427042095542842, -0.7363542386503688],
        [0.7552761618240507, 0.7374037998111694, -0.3685017712363786],
        [1.1949191968573545, -0.17849742941822946, 0.7350556310054475],
        [1.1949191968573833, -0.17849742941818644, 0.7350556310054452],
    ];
    let pts: Vec<_> = raw.iter().map(|c| p(c[0], c[1], c[2])).collect();
    let poly = hull_conditioned(&pts);
    let q = pts[13];
    assert!(poly.vertices().contains(&q), "the point beyond the tip must be a vertex");
}
