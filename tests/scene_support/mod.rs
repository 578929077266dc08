//! Shared support of the scene tests: paths of the repository, the Python test environment
//! (Pinocchio and example-robot-data, made by `bash scripts/setup-python.sh`), scratch folders,
//! mesh writers for bad-input fixtures, and a scene's distances as the pipeline computes them.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Arc, OnceLock};

use link_distance_monitor::geometry::{ConvexPolyhedron, DistanceResult};
use link_distance_monitor::pipeline::{EvalTime, Monitor, MonitorSettings};
use link_distance_monitor::scene::{LinkPoses, PackageSearch, Scene};
use nalgebra::{Isometry3, Point3};

/// The repository root.
pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn fixture(name: &str) -> PathBuf {
    repo().join("tests/fixtures").join(name)
}

pub fn demo_urdf() -> PathBuf {
    repo().join("robots/demo/demo_arm.urdf")
}

pub fn demo_config() -> PathBuf {
    repo().join("config/demo_pairs.yaml")
}

/// Package search for the demo arm (no environment: tests must not depend on a ROS install).
pub fn demo_search() -> PackageSearch {
    PackageSearch::new(vec![repo().join("robots/demo")])
}

const SETUP: &str = "run `bash scripts/setup-python.sh` (creates .venv with Pinocchio (PyPI `pin`) and \
                     `example-robot-data`), or point LDM_PYTHON at a python that has both";

/// The Python with Pinocchio: `LDM_PYTHON`, else `.venv/bin/python` in the repository.
/// Panics (the test FAILS, it is not skipped) with the set-up command when it is missing.
pub fn python() -> PathBuf {
    static PY: OnceLock<PathBuf> = OnceLock::new();
    PY.get_or_init(|| {
        let py = match std::env::var_os("LDM_PYTHON") {
            Some(p) => PathBuf::from(p),
            None => repo().join(".venv/bin/python"),
        };
        if !py.exists() {
            panic!("the scene tests need the Python test environment, but {} does not exist: {SETUP}", py.display());
        }
        let ok = Command::new(&py)
            .args(["-c", "import pinocchio; assert pinocchio.__version__.startswith('4.'), pinocchio.__version__"])
            .status()
            .map(|s| s.success())
            .unwrap_or(false);
        if !ok {
            panic!("{} cannot import Pinocchio 4.x: {SETUP}", py.display());
        }
        py
    })
    .clone()
}

/// `share/example-robot-data` of the installed package: `LDM_EXAMPLE_ROBOT_DATA`, else found
/// through the test Python's site-packages (`cmeel.prefix/share/example-robot-data`).
pub fn example_robot_data() -> PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        if let Some(d) = std::env::var_os("LDM_EXAMPLE_ROBOT_DATA") {
            let d = PathBuf::from(d);
            assert!(d.join("robots").is_dir(), "LDM_EXAMPLE_ROBOT_DATA={} has no robots/ folder", d.display());
            return d;
        }
        let out = Command::new(python())
            .args(["-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"])
            .output()
            .expect("run the test python");
        let site = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim());
        let d = site.join("cmeel.prefix/share/example-robot-data");
        if !d.join("robots").is_dir() {
            panic!("example-robot-data is not installed ({} has no robots/): {SETUP}", d.display());
        }
        d
    })
    .clone()
}

/// The AMENT prefix that holds example-robot-data (its URDFs say `package://example-robot-data/...`).
pub fn example_robot_data_search() -> PackageSearch {
    let prefix = example_robot_data().parent().unwrap().parent().unwrap().to_path_buf();
    PackageSearch::with_env_values(vec![], None, Some(prefix.to_str().unwrap()))
}

pub fn robot_urdf(rel: &str) -> PathBuf {
    example_robot_data().join("robots").join(rel)
}

/// A fresh scratch folder for one test (under the system temp dir, removed first).
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ldm_scene_tests_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Binary STL of triangles.
pub fn write_binary_stl(path: &Path, tris: &[[[f32; 3]; 3]]) {
    let mut b = Vec::with_capacity(84 + 50 * tris.len());
    b.extend_from_slice(&[0u8; 80]);
    b.extend_from_slice(&(tris.len() as u32).to_le_bytes());
    for t in tris {
        b.extend_from_slice(&[0u8; 12]);
        for v in t {
            for c in v {
                b.extend_from_slice(&c.to_le_bytes());
            }
        }
        b.extend_from_slice(&[0, 0]);
    }
    std::fs::write(path, b).unwrap();
}

/// Triangles of a UV sphere of `radius` with `n` rings and `2n` segments (≈ 4n² triangles).
pub fn uv_sphere(radius: f32, n: usize) -> Vec<[[f32; 3]; 3]> {
    let p = |i: usize, j: usize| {
        let th = std::f32::consts::PI * i as f32 / n as f32;
        let ph = std::f32::consts::PI * j as f32 / n as f32;
        [radius * th.sin() * ph.cos(), radius * th.sin() * ph.sin(), radius * th.cos()]
    };
    let mut out = Vec::with_capacity(4 * n * n);
    for i in 0..n {
        for j in 0..2 * n {
            let (a, b, c, d) = (p(i, j), p(i + 1, j), p(i + 1, j + 1), p(i, j + 1));
            out.push([a, b, c]);
            out.push([a, c, d]);
        }
    }
    out
}

/// A minimal URDF with one fixed link `base` and one link `body` carrying `collision_xml`.
pub fn one_body_urdf(collision_xml: &str) -> String {
    format!(
        r#"<robot name="t">
  <link name="base"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
  <link name="body">{collision_xml}</link>
  <joint name="j" type="fixed"><parent link="base"/><child link="body"/><origin xyz="1 0 0"/></joint>
</robot>"#
    )
}

/// Asserts the hull checks the issue asks for: valid topology, every input point inside (within
/// `tol`), and every hull vertex one of the input points.
pub fn check_hull_against_points(what: &str, hull: &ConvexPolyhedron, points: &[Point3<f64>], tol: f64) {
    hull.validate(16.0).unwrap_or_else(|e| panic!("{what}: hull topology invalid: {e}"));
    let mut worst = f64::NEG_INFINITY;
    for p in points {
        worst = worst.max(hull.max_face_height(p));
    }
    assert!(worst <= tol, "{what}: a collision point lies {worst:e} outside the hull (tolerance {tol:e})");
    let mut sorted: Vec<[u64; 3]> = points.iter().map(|p| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]).collect();
    sorted.sort_unstable();
    for v in hull.vertices() {
        let key = [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
        if sorted.binary_search(&key).is_err() {
            // Not bit-identical: accept a point within rounding (a hull may re-round a vertex).
            let near = points.iter().map(|p| (p - v).norm()).fold(f64::INFINITY, f64::min);
            assert!(
                near <= 1e-12 * (1.0 + v.coords.norm()),
                "{what}: hull vertex {v:?} is not an input point (nearest {near:e})"
            );
        }
    }
}

/// Distances of every monitored pair of `scene` with its links at `poses`, as the pipeline
/// computes them (`Monitor::query_link_poses`: cold queries, in `Scene::pairs` order), or the
/// first pair without a distance and why.
pub fn monitor_distances(scene: &Arc<Scene>, poses: &LinkPoses) -> Result<Vec<DistanceResult>, String> {
    let monitor = Monitor::new(scene.clone(), MonitorSettings::default());
    let given: Vec<(String, Isometry3<f64>)> = poses.iter().map(|(n, p)| (n.to_string(), *p)).collect();
    let all: Vec<usize> = (0..scene.pairs().len()).collect();
    let snapshot = monitor.query_link_poses(&all, &given, false, EvalTime::ClockNotStarted);
    snapshot
        .pairs
        .iter()
        .map(|r| r.result().cloned().ok_or_else(|| format!("{} -- {}: {:?}", r.body_a, r.body_b, r.outcome)))
        .collect()
}
