//! The case families: the paper's tables, relative positions, robot links, tracking.

use super::*;

pub(crate) fn pose(t: [f64; 3], r: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), UnitQuaternion::from_scaled_axis(Vector3::from(r)))
}

pub(crate) const POSITIONS: [([f64; 3], [f64; 3]); 5] = [
    ([1.6, 0.3, 0.1], [0.0, 0.0, 0.0]),
    ([0.4, 1.7, 0.3], [0.3, 0.2, 0.1]),
    ([-0.8, -0.6, 1.9], [1.2, -0.4, 0.8]),
    ([1.2, 1.2, 1.2], [-0.5, 2.0, 0.3]),
    ([0.1, -2.0, -0.5], [2.5, 1.0, -1.5]),
];

/// Tables 1–2: each body family at five relative positions, the last with the deformed body.
pub(crate) fn paper_cases(quick: bool) -> Vec<(String, usize, Vec<Case>)> {
    let mut families: Vec<(String, ConvexPolyhedron, ConvexPolyhedron)> = vec![
        ("tetrahedra".into(), tetrahedron(0.5), tetrahedron(0.5)),
        ("parallelepipeds".into(), parallelepiped(0.5, 0.4, 0.3), parallelepiped(0.5, 0.4, 0.3)),
        ("icosahedra".into(), icosahedron(0.3), icosahedron(0.3)),
    ];
    let table1 = [(7, 4), (7, 10), (13, 10), (17, 10), (23, 10), (27, 10), (37, 10)];
    let table2: &[(usize, usize)] = if quick {
        &[(53, 10), (203, 10)]
    } else {
        &[(53, 10), (103, 10), (203, 10), (403, 10), (603, 10), (803, 10), (1003, 10), (1203, 10)]
    };
    let table1: &[(usize, usize)] = if quick { &table1[..2] } else { &table1 };
    for &(m, n) in table1.iter().chain(table2) {
        families.push((format!("E({m},{n})"), e_polyhedron(m, n, 0.5, 0.5), e_polyhedron(m, n, 0.5, 0.5)));
    }
    families
        .into_iter()
        .map(|(name, a, b)| {
            let deformed = if name.starts_with('E') {
                let (m, n) = parse_mn(&name);
                e_polyhedron(m, n, 0.5, 10.0)
            } else {
                b.clone()
            };
            let cases: Vec<Case> = POSITIONS
                .iter()
                .enumerate()
                .map(|(k, (t, r))| {
                    let bb = if k == 4 { &deformed } else { &b };
                    let t = if k == 4 { [t[0], t[1], -11.0] } else { *t };
                    Case::new(format!("{name}/{k}"), &a, pose([0.0, 0.0, 0.0], [0.1, 0.2, 0.3]), bb, pose(t, *r))
                })
                .collect();
            let n = a.num_vertices() + b.num_vertices();
            (name, n, cases)
        })
        .collect()
}

pub(crate) fn parse_mn(name: &str) -> (usize, usize) {
    let inner = &name[2..name.len() - 1];
    let mut it = inner.split(',').map(|s| s.parse::<usize>().unwrap());
    (it.next().unwrap(), it.next().unwrap())
}

/// Tables 3–4: fixed pairs brought from distance 1 down to 1e-4 (parallel nearest faces).
pub(crate) fn relative_position_cases() -> Vec<(String, Vec<(f64, Case)>)> {
    let l = ladder(6.0, 1.0);
    let e = e_polyhedron(53, 10, 0.5, 0.5);
    let ds = [1.0, 0.5, 0.1, 0.01, 0.001, 0.0001];
    let ladders = ds
        .iter()
        .map(|&d| {
            (
                d,
                Case::new(
                    format!("ladder/{d}"),
                    &l,
                    Isometry3::identity(),
                    &l,
                    pose([0.7, 0.1, 0.75 + d], [0.0, 0.0, 0.0]),
                ),
            )
        })
        .collect();
    // E-polyhedra side by side, B rotated so that faces near the equator are nearly parallel.
    let epoly = ds
        .iter()
        .map(|&d| {
            (
                d,
                Case::new(
                    format!("E53/{d}"),
                    &e,
                    Isometry3::identity(),
                    &e,
                    pose([1.0 + d, 0.0, 0.0], [0.0, 0.0, std::f64::consts::PI / 10.0]),
                ),
            )
        })
        .collect();
    vec![("ladder pair (14 vertices each)".into(), ladders), ("E(53,10) pair (512 vertices each)".into(), epoly)]
}

/// Convex hulls of Panda collision meshes (example-robot-data) at nearby random poses.
/// The example-robot-data folder of the venv.
pub(crate) fn example_robot_data() -> Result<PathBuf, String> {
    let py = python().ok_or("no Python venv")?;
    let out = Command::new(&py)
        .args(["-c", "import sysconfig,os;print(os.path.join(sysconfig.get_paths()['purelib'],'cmeel.prefix','share','example-robot-data'))"])
        .output()
        .map_err(|e| e.to_string())?;
    Ok(PathBuf::from(String::from_utf8_lossy(&out.stdout).trim().to_string()))
}

pub(crate) type ReplayRow = (String, String, u64, u64, f64, f64);

/// (bag, storage, updates, pairs per update, best warm seconds, best cold seconds) per fixture.
pub(crate) fn replay_rows(quick: bool) -> Vec<Result<ReplayRow, String>> {
    use link_distance_monitor::pipeline::MonitorSettings;
    use link_distance_monitor::replay::run::{replay, Quiet, ReplayOptions};
    use link_distance_monitor::scene::Scene;
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let fixtures = repo.join("tests/fixtures/bags");
    let demo = Scene::load(Some(&repo.join("robots/demo/demo_arm.urdf")), &repo.join("config/demo_pairs.yaml"))
        .map(std::sync::Arc::new);
    let panda = example_robot_data().and_then(|erd| {
        Scene::load_with(
            Some(&erd.join("robots/panda_description/urdf/panda.urdf")),
            &fixtures.join("panda_pairs.yaml"),
            &[erd.parent().map(Path::to_path_buf).unwrap_or_default()],
        )
        .map(std::sync::Arc::new)
        .map_err(|e| e.to_string())
    });
    let runs = if quick { 1 } else { 5 };
    let mut rows = Vec::new();
    let bags = [
        "demo_mcap",
        "demo_mcap_zstd",
        "demo_sqlite3",
        "demo_sqlite3_zstd_file",
        "panda_mcap",
        "panda_mcap_zstd",
        "panda_sqlite3",
    ];
    for name in bags {
        let scene = if name.starts_with("demo") {
            demo.as_ref().map_err(|e| e.to_string())
        } else {
            panda.as_ref().map_err(|e| e.clone())
        };
        let scene = match scene {
            Ok(s) => s.clone(),
            Err(e) => {
                rows.push(Err(format!("{name}: not measured: {e}")));
                continue;
            }
        };
        let time = |warm: bool| -> Result<(f64, u64, u64), String> {
            let opts = ReplayOptions {
                bag: fixtures.join(name),
                out: None,
                tf_topic: "/tf".into(),
                tf_static_topic: "/tf_static".into(),
                joint_states_topic: None,
                distances_topic: "/d".into(),
                markers_topic: None,
                marker_max_distance: 0.3,
                threshold: 0.01,
                settings: MonitorSettings {
                    warm_start: warm,
                    max_pose_age: 0.0,
                    max_future_stamp: 0.0,
                    ..Default::default()
                },
            };
            let mut best = f64::INFINITY;
            let mut counts = (0, 0);
            for _ in 0..runs {
                let r = replay(scene.clone(), &opts, &mut Quiet).map_err(|e| e.to_string())?;
                best = best.min(r.wall_time.as_secs_f64());
                counts = (r.updates, r.pair_evaluations / r.updates.max(1));
            }
            Ok((best, counts.0, counts.1))
        };
        let storage = std::fs::read_to_string(fixtures.join(name).join("fixture.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v["storage"].as_str().map(String::from))
            .unwrap_or_default();
        rows.push(
            time(true)
                .and_then(|(w, u, p)| time(false).map(|(c, _, _)| (name.to_string(), storage.clone(), u, p, w, c))),
        );
    }
    rows
}

/// Convex hulls of the Panda collision meshes (example-robot-data), by mesh name, sorted.
pub(crate) fn robot_hulls() -> Result<Vec<(String, ConvexPolyhedron)>, String> {
    let root = example_robot_data()?;
    let dir = root.join("robots/panda_description/meshes/collision");
    let mut hulls = Vec::new();
    let mut entries: Vec<_> =
        std::fs::read_dir(&dir).map_err(|e| format!("{}: {e}", dir.display()))?.flatten().map(|e| e.path()).collect();
    entries.sort();
    for p in entries.iter().filter(|p| p.extension().is_some_and(|x| x == "stl")) {
        let mesh = mesh_loader::Loader::default().load(p).map_err(|e| format!("{}: {e}", p.display()))?;
        let pts: Vec<Point3<f64>> = mesh
            .meshes
            .iter()
            .flat_map(|m| m.vertices.iter().map(|v| Point3::new(v[0] as f64, v[1] as f64, v[2] as f64)))
            .collect();
        let h = convex_hull(&pts).map_err(|e| format!("{}: {e}", p.display()))?;
        hulls.push((p.file_stem().unwrap().to_string_lossy().to_string(), h));
    }
    if hulls.len() < 2 {
        return Err(format!("too few meshes in {}", dir.display()));
    }
    Ok(hulls)
}

pub(crate) fn robot_cases(quick: bool) -> Result<Vec<Case>, String> {
    let hulls = robot_hulls()?;
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
    let n = if quick { 10 } else { 120 };
    let mut cases = Vec::new();
    for k in 0..n {
        let i = rng.random_range(0..hulls.len());
        let j = rng.random_range(0..hulls.len());
        let (a, b) = (&hulls[i].1, &hulls[j].1);
        let reach = 0.5 * (a.size() + b.size());
        let dir = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0))
            .normalize();
        let t = dir * reach * rng.random_range(0.6..1.2);
        let r = |rng: &mut rand_chacha::ChaCha8Rng| {
            [rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0)]
        };
        let pa = pose([0.0; 3], r(&mut rng));
        let pb =
            Isometry3::from_parts(Translation3::from(t), UnitQuaternion::from_scaled_axis(Vector3::from(r(&mut rng))));
        // Move A's centroid to the origin of the placement so that `t` is a centre distance.
        let ca = pa * a.centroid();
        let cb = pb * b.centroid();
        let shift = Translation3::from((t - (cb - ca)).into_owned());
        let case = Case::new(format!("{}-{}/{k}", hulls[i].0, hulls[j].0), a, pa, b, shift * pb);
        if exhaustive_distance(&case.a, &case.pa, &case.b, &case.pb).status == ContactStatus::Separated {
            cases.push(case);
        }
    }
    Ok(cases)
}

/// A pair moving along a smooth trajectory in small steps (tracking).
pub(crate) fn tracking_cases(quick: bool) -> Vec<Case> {
    let a = e_polyhedron(23, 10, 0.5, 0.5);
    let b = icosahedron(0.3);
    let steps = if quick { 20 } else { 400 };
    (0..steps)
        .map(|k| {
            let s = k as f64 / steps as f64 * std::f64::consts::TAU;
            let t = [1.3 * s.cos(), 1.3 * s.sin(), 0.5 + 0.3 * (2.0 * s).sin()];
            Case::new(format!("track/{k}"), &a, Isometry3::identity(), &b, pose(t, [0.3 * s, 0.2 * s, 0.1]))
        })
        .collect()
}
