//! Conservative hull simplification: the simplified hull contains the exact one, respects the
//! vertex budget or tolerance, and its reported bound is an upper bound of how far it reaches
//! beyond the exact hull.

mod scene_support;

use link_distance_monitor::geometry::{convex_hull, ConvexPolyhedron};
use link_distance_monitor::scene::simplify::{distance_to_hull, simplify_hull, SimplifyTarget};
use link_distance_monitor::scene::{RobotModel, Scene, SceneConfig};
use nalgebra::Point3;
use rand::{Rng, SeedableRng};
use scene_support as sup;

/// Checks containment, the budget and the bound of simplifying `h`.
fn check(name: &str, h: &ConvexPolyhedron, target: SimplifyTarget) -> f64 {
    let (s, r) = simplify_hull(h, &target);
    assert_eq!(r.vertices_before, h.num_vertices());
    if let Some(why) = &r.kept_exact {
        assert_eq!(s.num_vertices(), h.num_vertices(), "{name}: {why}");
        return 0.0;
    }
    s.validate(16.0).unwrap_or_else(|e| panic!("{name}: simplified hull invalid: {e}"));
    assert_eq!(r.vertices_after, s.num_vertices());
    if let Some(m) = target.max_vertices {
        assert!(s.num_vertices() <= m, "{name}: {} vertices over the budget {m}", s.num_vertices());
    }
    if let Some(t) = target.tolerance {
        if target.max_vertices.is_none() {
            assert!(r.bound <= t, "{name}: bound {} over the tolerance {t}", r.bound);
        }
    }
    // Contains the exact hull: every exact vertex is inside every simplified face plane.
    let worst_in = h.vertices().iter().map(|v| s.max_face_height(v)).fold(f64::NEG_INFINITY, f64::max);
    assert!(worst_in <= s.tolerance() * 4.0, "{name}: an exact vertex is {worst_in:e} outside the simplified hull");
    // The bound: the simplified vertices are the farthest points; none is farther than reported,
    // and neither is any sampled point of the simplified hull (convex combinations of vertices).
    let far = s.vertices().iter().map(|v| distance_to_hull(h, v)).fold(0.0, f64::max);
    assert!(far <= r.bound, "{name}: a vertex is {far} from the exact hull, bound {}", r.bound);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for _ in 0..200 {
        let (a, b) = (rng.random_range(0..s.num_vertices()), rng.random_range(0..s.num_vertices()));
        let t: f64 = rng.random_range(0.0..1.0);
        let p = Point3::from(s.vertices()[a].coords * t + s.vertices()[b].coords * (1.0 - t));
        assert!(distance_to_hull(h, &p) <= r.bound + 1e-12);
    }
    assert!(r.bound < h.size(), "{name}: bound {} is not useful", r.bound);
    eprintln!(
        "{name}: {} -> {} vertices, bound {:.3e} m (size {:.3} m)",
        h.num_vertices(),
        s.num_vertices(),
        r.bound,
        h.size()
    );
    r.bound
}

fn sphere_cloud(n: usize, seed: u64) -> ConvexPolyhedron {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let pts: Vec<Point3<f64>> = (0..n)
        .map(|_| {
            let v = nalgebra::Vector3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            Point3::from(v.normalize() * 0.1)
        })
        .collect();
    convex_hull(&pts).unwrap()
}

#[test]
fn budgets_and_tolerances_on_a_round_body() {
    let h = sphere_cloud(2000, 1);
    let b16 = check("sphere budget 16", &h, SimplifyTarget { max_vertices: Some(16), tolerance: None });
    let b64 = check("sphere budget 64", &h, SimplifyTarget { max_vertices: Some(64), tolerance: None });
    assert!(b64 < b16, "a larger budget must not be worse: {b64} vs {b16}");
    let bt = check("sphere tolerance 5 mm", &h, SimplifyTarget { max_vertices: None, tolerance: Some(0.005) });
    assert!(bt <= 0.005);
    check("sphere both", &h, SimplifyTarget { max_vertices: Some(40), tolerance: Some(0.002) });
}

#[test]
fn small_and_flat_hulls_are_kept() {
    let cube = convex_hull(
        &(0..8).map(|i| Point3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64)).collect::<Vec<_>>(),
    )
    .unwrap();
    let (s, r) = simplify_hull(&cube, &SimplifyTarget { max_vertices: Some(8), tolerance: None });
    assert!(r.kept_exact.is_some() && s.num_vertices() == 8);
    let flat =
        convex_hull(&[Point3::new(0.0, 0.0, 0.0), Point3::new(1.0, 0.0, 0.0), Point3::new(0.0, 1.0, 0.0)]).unwrap();
    let (_, r) = simplify_hull(&flat, &SimplifyTarget { max_vertices: Some(8), tolerance: None });
    assert_eq!(r.kept_exact.as_deref(), Some("not a solid"));
}

#[test]
fn real_link_hulls_simplify_conservatively() {
    let model = RobotModel::from_file(sup::robot_urdf("ur_description/urdf/ur5_robot.urdf")).unwrap();
    let cfg = SceneConfig::from_yaml("groups: [{links: all, skip_adjacent: false}]", None, "t.yaml").unwrap();
    let scene = Scene::build(&model, &cfg, &sup::example_robot_data_search()).unwrap();
    for l in scene.links() {
        if l.hull.num_vertices() > 24 {
            check(
                &format!("ur5 {} budget 24", l.name),
                &l.hull,
                SimplifyTarget { max_vertices: Some(24), tolerance: None },
            );
            check(
                &format!("ur5 {} tolerance 3 mm", l.name),
                &l.hull,
                SimplifyTarget { max_vertices: None, tolerance: Some(0.003) },
            );
        }
    }
}

#[test]
fn the_config_simplifies_and_reports_the_bound() {
    let yaml = "package_paths: [../robots/demo]\nsimplify: {max_vertices: 20}\ngroups: [{links: all}]";
    let cfg = SceneConfig::from_yaml(yaml, Some(&sup::repo().join("config")), "t.yaml").unwrap();
    let model = RobotModel::from_file(sup::demo_urdf()).unwrap();
    let exact = Scene::build(&model, &SceneConfig { simplify: None, ..cfg.clone() }, &sup::demo_search()).unwrap();
    let scene = Scene::build(&model, &cfg, &sup::demo_search()).unwrap();
    for (l, e) in scene.links().iter().zip(exact.links()) {
        let r = l.simplification.as_ref().unwrap();
        assert!(l.hull.num_vertices() <= 20 || r.kept_exact.is_some(), "{}", l.name);
        // The error adds up: primitives' error plus the simplification bound.
        assert!((l.approximation_error - (e.approximation_error + r.bound)).abs() < 1e-15, "{}", l.name);
        for v in e.hull.vertices() {
            assert!(l.hull.max_face_height(v) <= l.hull.tolerance() * 4.0, "{}: not contained", l.name);
        }
    }
}
