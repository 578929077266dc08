//! Property tests: random, nearly degenerate, structured and extreme-magnitude clouds.

use super::*;

fn cloud_strategy() -> impl Strategy<Value = Vec<Point3<f64>>> {
    let pt = (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0);
    (
        prop::collection::vec(pt, 1..80),
        0u8..6,    // shape modifier
        -8i32..=8, // decimal scale exponent
        0u8..3,    // offset class
        any::<[u32; 4]>(),
    )
        .prop_map(|(raw, shape, exp, off, rot)| {
            let scale = 10f64.powi(exp);
            let mut v: Vec<Vector3<f64>> = raw.iter().map(|&(x, y, z)| Vector3::new(x, y, z)).collect();
            match shape {
                1 => v.iter_mut().for_each(|q| q.z = 0.0), // flat
                2 => v.iter_mut().for_each(|q| {
                    q.y = 0.0;
                    q.z = 0.0
                }), // collinear
                3 => v.iter_mut().for_each(|q| *q = q.map(|c| (c * 2.0).round())), // lattice
                4 => {
                    let dup: Vec<_> = v.iter().take(10).copied().collect();
                    v.extend(dup); // duplicates
                }
                5 => v.iter_mut().for_each(|q| {
                    let l = q.norm();
                    if l > 0.0 {
                        *q /= l
                    }
                }), // sphere
                _ => {}
            }
            let q = Quaternion::new(rot[0] as f64 + 1.0, rot[1] as f64, rot[2] as f64, rot[3] as f64);
            let r = UnitQuaternion::from_quaternion(q);
            let offset = match off {
                0 => Vector3::zeros(),
                1 => Vector3::new(3.0, -2.0, 1.0) * scale,
                _ => Vector3::new(1e6, -1e6, 5e5),
            };
            v.iter().map(|q| Point3::from(r * (q * scale) + offset)).collect()
        })
}

/// Clouds built to be nearly degenerate at the tolerance scale: points of a lattice of
/// `steps` values per axis with a few axes collapsed, perturbed by `noise` tolerances, then
/// rotated and offset.
fn degenerate_strategy() -> impl Strategy<Value = Vec<Point3<f64>>> {
    (
        prop::collection::vec((0u8..5, 0u8..5, 0u8..5), 1..120),
        0u8..8, // which axes collapse (bit mask)
        prop::sample::select(vec![0.0, 0.1, 0.5, 0.9, 1.1, 2.0, 5.0, 50.0]),
        any::<[u32; 4]>(),
        prop::sample::select(vec![0.0, 1.0, 1e6]),
        any::<u64>(),
    )
        .prop_map(|(cells, collapse, noise, rot, offset, seed)| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let tol = ROUNDING_FACTOR * (2.0 + offset);
            let q = Quaternion::new(rot[0] as f64 + 1.0, rot[1] as f64, rot[2] as f64, rot[3] as f64);
            let r = UnitQuaternion::from_quaternion(q);
            cells
                .iter()
                .map(|&(i, j, k)| {
                    let mut v = Vector3::new(i as f64, j as f64, k as f64) * 0.5 - Vector3::repeat(1.0);
                    for a in 0..3 {
                        if collapse & (1 << a) != 0 {
                            v[a] = 0.0;
                        }
                        v[a] += rng.random_range(-1.0..1.0) * noise * tol;
                    }
                    Point3::from(r * v + Vector3::repeat(offset))
                })
                .collect()
        })
}

/// A solid of a known shape: 0 box (random points on its faces, corners included), 1 prism,
/// 2 points on a sphere, 3 cylinder mesh. Returns the points and the face count expected
/// when the noise is well below the tolerance (`None`: no expectation).
fn shape_points(shape: u8, n: usize, aspect: f64, rng: &mut ChaCha8Rng) -> (Vec<Point3<f64>>, Option<usize>) {
    match shape {
        0 => {
            let h = Vector3::new(1.0, aspect, 0.5);
            let mut pts: Vec<_> = cube_corners(1.0).iter().map(|c| Point3::from(c.coords.component_mul(&h))).collect();
            for _ in 0..n {
                let mut v =
                    Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
                v[rng.random_range(0..3)] = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                pts.push(Point3::from(v.component_mul(&h)));
            }
            (pts, Some(6))
        }
        1 => {
            let k = 3 + n % 40;
            let mut pts = Vec::new();
            for i in 0..k {
                let t = i as f64 / k as f64 * std::f64::consts::TAU;
                pts.push(p(t.cos(), t.sin(), 0.0));
                pts.push(p(t.cos(), t.sin(), aspect));
            }
            (pts, Some(k + 2))
        }
        2 => (on_sphere(rng, n.max(4)), None),
        _ => (cylinder(8 + n % 64, aspect.min(1.0) * 0.2, 1.0), Some(8 + n % 64 + 2)),
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse::<u32>().ok()).map_or(100, |c| c / 4 + 1),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Known solids, perturbed by `noise` tolerances, rotated, scaled and offset: always
    /// valid, and with noise well below the tolerance they keep their faces.
    #[test]
    fn proptest_structured_solids(
        shape in 0u8..4,
        n in 4usize..1500,
        aspect in prop::sample::select(vec![1.0, 0.3, 0.05]),
        noise in prop::sample::select(vec![0.0, 0.05, 0.2, 1.0, 3.0, 30.0]),
        size_exp in -4i32..=4,
        offset in prop::sample::select(vec![0.0, 10.0, 1e6]),
        seed in any::<u64>(),
    ) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (base, faces) = shape_points(shape, n, aspect, &mut rng);
        let size = 10f64.powi(size_exp);
        let rot = random_rotation(&mut rng);
        let o = Vector3::new(offset, -0.5 * offset, 0.25 * offset);
        let exact: Vec<_> = base.iter().map(|q| rot * (q * size) + o).collect();
        let tol = cloud_tol(&exact);
        let pts: Vec<_> = exact
            .iter()
            .map(|q| {
                let jitter = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
                q + jitter * noise * tol
            })
            .collect();
        let poly = convex_hull(&pts).map_err(|e| TestCaseError::fail(format!("{e}")))?;
        check_with(&pts, &poly, false);
        // Faces stay faces when the jitter keeps every face within a fraction of the
        // tolerance of its plane (four points jittered by 0.05 tol in each coordinate are),
        // and when the shape's features are far above the tolerance: a 1e-4 body at 1e6 has
        // a tolerance of 1e-8, and vertices of its fine cylinders then stick out of their
        // neighbours' chord by less than that (they are legitimately dropped).
        if let (Some(f), true) = (faces, noise <= 0.05 && tol < 1e-9 * size) {
            prop_assert_eq!(poly.num_faces(), f, "faces {:?}", face_sizes(&poly));
        }
    }
}

proptest! {
    // 400 cases by default; PROPTEST_CASES overrides (the explicit config would hide it).
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(400),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn proptest_nearly_degenerate_clouds(pts in degenerate_strategy()) {
        let poly = convex_hull(&pts).map_err(|e| TestCaseError::fail(format!("{e}")))?;
        check_with(&pts, &poly, false);
    }

    #[test]
    fn proptest_random_clouds(pts in cloud_strategy()) {
        let poly = convex_hull(&pts).map_err(|e| TestCaseError::fail(format!("{e}")))?;
        check_with(&pts, &poly, false);
    }

    #[test]
    fn proptest_extreme_magnitudes_never_panic(
        raw in prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0), 1..40),
        exp in -300i32..=300,
        flat in any::<bool>(),
    ) {
        let s = 10f64.powi(exp);
        let pts: Vec<_> = raw.iter().map(|&(x, y, z)| p(x * s, y * s, if flat { 0.0 } else { z * s })).collect();
        match convex_hull(&pts) {
            Ok(poly) => check_with(&pts, &poly, false),
            Err(HullError::OutOfRange { .. }) => prop_assert!(exp.abs() > 60, "exp {}", exp),
            Err(e) => prop_assert!(false, "unexpected error {}", e),
        }
    }
}
