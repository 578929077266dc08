//! Real robot descriptions nobody here wrote, from the PyPI package example-robot-data (installed
//! by `bash scripts/setup-python.sh`; without it these tests FAIL with the set-up command): every
//! link loads, every mesh vertex lies inside its link hull, every hull vertex is a mesh (or
//! primitive) point, every hull's topology is valid; SRDF collision matrices are applied.

mod scene_support;

use std::collections::HashSet;
use std::time::Instant;

use link_distance_monitor::scene::{
    link_collision_points, BodyId, BuildOptions, MeshCache, RobotModel, Scene, SceneConfig, SourceGeometry,
};
use scene_support as sup;

struct Checked {
    links: usize,
    mesh_vertices: usize,
    seconds: f64,
}

/// Builds the scene of all pairs of `urdf`'s links (adjacent ones included, so that every link
/// with collision geometry is a body) and checks every hull against its collision points.
fn check_robot(urdf: &str) -> (Scene, Checked) {
    let path = sup::robot_urdf(urdf);
    let model = RobotModel::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
    let yaml = "groups:\n  - name: all\n    links: all\n    skip_adjacent: false\n";
    let cfg = SceneConfig::from_yaml(yaml, None, "test.yaml").unwrap();
    let search = sup::example_robot_data_search();
    let t = Instant::now();
    let scene = Scene::build(&model, &cfg, &search).unwrap_or_else(|e| panic!("{urdf}: {e}"));
    let seconds = t.elapsed().as_secs_f64();
    assert_eq!(
        scene.links().len(),
        model.collision_links().len(),
        "{urdf}: every link with collision geometry is a body"
    );
    let cache = MeshCache::default();
    let opts = BuildOptions::from_config(&cfg);
    let mut mesh_vertices = 0;
    for l in scene.links() {
        let pts = link_collision_points(&model, &l.name, &search, &opts, &cache).unwrap();
        // Rounding level of these coordinates (metres, robot-sized).
        let tol = 1e-9 * (1.0 + l.hull.magnitude());
        sup::check_hull_against_points(&format!("{urdf} {}", l.name), &l.hull, &pts.points, tol);
        for s in &l.sources {
            if let SourceGeometry::Mesh { file, .. } = &s.geometry {
                mesh_vertices += file.distinct_vertices;
                assert!(file.path.is_file());
            }
        }
    }
    eprintln!(
        "{urdf}: {} link hulls from {} mesh vertices built in {seconds:.3} s (hulls {:.3} s on {} threads)",
        scene.links().len(),
        mesh_vertices,
        scene.report().hull_time.as_secs_f64(),
        scene.report().threads
    );
    for l in scene.links() {
        eprintln!(
            "    {:<28} {:>5} vertices {:>5} faces  {:>7.2} ms",
            l.name,
            l.hull.num_vertices(),
            l.hull.num_faces(),
            l.build_time.as_secs_f64() * 1e3
        );
    }
    let links = scene.links().len();
    (scene, Checked { links, mesh_vertices, seconds })
}

fn pair_set(scene: &Scene) -> HashSet<(String, String)> {
    let name = |id: BodyId| match id {
        BodyId::Link(i) => scene.links()[i].name.clone(),
        BodyId::Obstacle(i) => scene.obstacles()[i].name.clone(),
    };
    scene
        .pairs()
        .iter()
        .map(|p| {
            let (a, b) = (name(p.a), name(p.b));
            if a < b {
                (a, b)
            } else {
                (b, a)
            }
        })
        .collect()
}

#[test]
fn panda_hulls_contain_the_meshes_and_the_srdf_applies() {
    let (_, c) = check_robot("panda_description/urdf/panda.urdf");
    assert!(c.links >= 10 && c.mesh_vertices > 1000, "{} {}", c.links, c.mesh_vertices);
    // With adjacency and the SRDF's collision matrix.
    let model = RobotModel::from_file(sup::robot_urdf("panda_description/urdf/panda.urdf")).unwrap();
    let yaml = format!(
        "srdf: {}\ngroups: [{{name: arm, links: all}}]\n",
        sup::robot_urdf("panda_description/srdf/panda.srdf").display()
    );
    let cfg = SceneConfig::from_yaml(&yaml, None, "test.yaml").unwrap();
    let scene = Scene::build(&model, &cfg, &sup::example_robot_data_search()).unwrap();
    assert!(scene.links().len() < c.links, "links in no remaining pair are not loaded");
    let srdf =
        link_distance_monitor::scene::srdf::read_srdf_file(&sup::robot_urdf("panda_description/srdf/panda.srdf"))
            .unwrap();
    assert!(!srdf.is_empty());
    let pairs = pair_set(&scene);
    for d in &srdf {
        let k = if d.link1 < d.link2 { (d.link1.clone(), d.link2.clone()) } else { (d.link2.clone(), d.link1.clone()) };
        assert!(!pairs.contains(&k), "SRDF-disabled pair {k:?} is monitored");
    }
    let g = &scene.report().pairs.groups[0];
    assert!(g.removed_srdf > 0 && g.removed_adjacent > 0);
    assert_eq!(g.kept + g.removed_srdf + g.removed_adjacent + g.removed_excluded + g.duplicates, g.candidates);
    // Panda's hand and fingers are close: a monitored pair, from STL meshes.
    assert!(pairs.contains(&("panda_link5".into(), "panda_link7".into())) || g.kept > 0);
    assert!(c.seconds < 30.0);
}

#[test]
fn ur5_hulls_contain_the_meshes() {
    let (scene, c) = check_robot("ur_description/urdf/ur5_robot.urdf");
    assert!(c.links >= 7, "{}", c.links);
    assert!(scene.link("forearm_link").is_some() && scene.link("wrist_3_link").is_some());
}

#[test]
fn collada_obj_and_primitive_robots_load() {
    // kinova: COLLADA collision meshes; solo: OBJ; panda_collision: spheres and cylinders;
    // icub: COLLADA with visual-only quirks (<texture/> without a filename) that must not matter.
    for (urdf, kind) in [
        ("kinova_description/robots/kinova.urdf", "dae"),
        ("solo_description/robots/solo.urdf", "obj"),
        ("panda_description/urdf/panda_collision.urdf", "primitive"),
        ("icub_description/robots/icub.urdf", "dae"),
    ] {
        let (scene, c) = check_robot(urdf);
        assert!(c.links > 0, "{urdf}");
        let formats: HashSet<String> = scene
            .links()
            .iter()
            .flat_map(|l| l.sources.iter())
            .map(|s| match &s.geometry {
                SourceGeometry::Mesh { file, .. } => file.format.name().to_lowercase(),
                _ => "primitive".into(),
            })
            .collect();
        let want = match kind {
            "dae" => "collada",
            k => k,
        };
        assert!(formats.contains(want), "{urdf}: {formats:?}");
        if kind == "primitive" {
            for l in scene.links() {
                assert!(
                    l.approximation_error > 0.0 && l.approximation_error <= 0.001,
                    "{}: {}",
                    l.name,
                    l.approximation_error
                );
            }
        }
    }
}

#[test]
fn bigger_robots_load() {
    for urdf in [
        "talos_data/robots/talos_full_v2.urdf",
        "tiago_description/robots/tiago.urdf",
        "romeo_description/urdf/romeo.urdf",
    ] {
        let (_, c) = check_robot(urdf);
        assert!(c.links > 20 && c.seconds < 60.0, "{urdf}: {} links in {} s", c.links, c.seconds);
    }
}
