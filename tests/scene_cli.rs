//! `link_distance hull` end to end: the summary a newcomer sees, exported hulls that read back,
//! and errors with exit code 1 (2 for unusable options).

mod scene_support;

use std::process::Command;

use link_distance_monitor::scene::{mesh, MeshLimits, Scene};
use scene_support as sup;

fn hull_cmd() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_link_distance"));
    c.arg("hull").current_dir(sup::repo());
    c
}

#[test]
fn summary_of_the_demo_arm() {
    let out = hull_cmd().args(["--config", "config/demo_pairs.yaml"]).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    for want in [
        "robot \"demo_arm\": 7 link hulls, 3 obstacles, 26 monitored pairs",
        "built in",
        "link shoulder",
        "vertices",
        "faces",
        "volume",
        "bbox x [",
        "package://demo_arm/meshes/shoulder.stl -> ",
        "robots/demo/meshes/shoulder.stl (STL",
        "scale 0.001 0.001 0.001",
        "meshes/upper_arm.obj",
        "(OBJ",
        "(COLLADA",
        "sphere r 0.055",
        "obstacle ball in frame world",
        "group arm: 7 links, 21 pairs - 6 adjacent - 2 SRDF - 1 excluded - 1 duplicates = 11",
        "finger_left -- base_link  (explicit)",
        "kinematics: root base_link, 5 independent joints: j1, j2, j3, j4, j5",
    ] {
        assert!(stdout.contains(want), "missing {want:?} in:\n{stdout}");
    }
    assert!(!stdout.contains("link tool0"), "tool0 has no collision: not a body");
}

#[test]
fn exported_hulls_read_back_as_meshes() {
    let scene = Scene::load(None, &sup::demo_config()).unwrap();
    for format in ["stl", "obj"] {
        let dir = sup::scratch(&format!("export_{format}"));
        let out = hull_cmd()
            .args(["--urdf", "robots/demo/demo_arm.urdf", "--config", "config/demo_pairs.yaml", "--export-dir"])
            .arg(&dir)
            .args(["--format", format])
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        assert!(stdout.contains(&format!("exported 10 hulls ({format})")), "{stdout}");
        for l in scene.links() {
            let path = dir.join(format!("{}.{format}", l.name));
            let m = mesh::load_mesh_points(&path, &MeshLimits::default())
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert_eq!(m.points.len(), l.hull.num_vertices(), "{}", path.display());
            // Fan triangulation: V - 2 triangles a face, 2F - 4 in all... for a solid: 2V - 4.
            assert_eq!(m.triangles, 2 * l.hull.num_vertices() - 4, "{}", path.display());
            // Coordinates survive (to f32: STL stores f32, and mesh-loader reads f32).
            for p in &m.points {
                let near = l
                    .hull
                    .vertices()
                    .iter()
                    .map(|v| {
                        ((v.x - p[0] as f64).powi(2) + (v.y - p[1] as f64).powi(2) + (v.z - p[2] as f64).powi(2)).sqrt()
                    })
                    .fold(f64::INFINITY, f64::min);
                assert!(near < 1e-6, "{}: {near}", path.display());
            }
        }
        assert!(dir.join(format!("obstacle_ball.{format}")).is_file());
    }
}

#[test]
fn errors_exit_1_with_the_message() {
    let d = sup::scratch("cli_errors");
    let cfg = d.join("c.yaml");
    std::fs::write(&cfg, "pairs: [[base, missing_package_mesh]]\nuse_ros_env: false\n").unwrap();
    let out = hull_cmd().arg("--urdf").arg(sup::fixture("bad_meshes.urdf")).arg("--config").arg(&cfg).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("missing_package_mesh") && stderr.contains("package://no_such_pkg/meshes/part.stl"),
        "{stderr}"
    );
    std::fs::write(&cfg, "pairs: [[base, elbow]]\n").unwrap();
    let out = hull_cmd().arg("--urdf").arg(sup::fixture("bad_meshes.urdf")).arg("--config").arg(&cfg).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    assert!(stderr.contains("unknown link \"elbow\"") && stderr.contains("flat_plate"), "{stderr}");
    // No URDF anywhere, and an unusable option.
    let out = hull_cmd().arg("--config").arg(&cfg).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--urdf"));
    let out = hull_cmd().args(["--config", "config/demo_pairs.yaml", "--format", "ply"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}
