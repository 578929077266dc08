//! Regenerates `docs/benchmarks.md` and the speed–accuracy chart: QLDPA (cold and warm), the
//! swap algorithm, the exhaustive method, GJK from parry3d-f64 and parry3d (f32), and Coal (through
//! its Python bindings, `scripts/bench_coal.py`), all on the same cases in one run.
//!
//!     cargo run --release --example bench_report            # full report (~10 min on 2 cores)
//!     cargo run --release --example bench_report -- --quick # CI: checks the harness runs
//!
//! Times are medians of repeated batches on a shared machine: compare methods within a row
//! (same run, same cases), not across machines. No timing is asserted anywhere.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::hint::black_box;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use link_distance_monitor::geometry::shapes::{e_polyhedron, icosahedron, ladder, parallelepiped, tetrahedron};
use link_distance_monitor::geometry::{
    certify, convex_hull, exhaustive_distance, qldpa_distance, swap_distance, ContactStatus, ConvexPolyhedron, Exit, QueryParams,
    WarmStart,
};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

// ---------------------------------------------------------------------------------------------
// Cases and methods

#[derive(Clone)]
struct Case {
    id: String,
    a: ConvexPolyhedron,
    b: ConvexPolyhedron,
    pa: Isometry3<f64>,
    pb: Isometry3<f64>,
}

impl Case {
    fn new(id: impl Into<String>, a: &ConvexPolyhedron, pa: Isometry3<f64>, b: &ConvexPolyhedron, pb: Isometry3<f64>) -> Self {
        Case { id: id.into(), a: a.clone(), b: b.clone(), pa, pb }
    }
    fn scale(&self) -> f64 {
        self.a.size().max(self.b.size())
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Method {
    QldpaCold,
    QldpaWarm,
    Sa6,
    Sa10,
    Exhaustive,
    ParryF64,
    ParryF32,
    Coal,
}

impl Method {
    fn name(self) -> &'static str {
        match self {
            Method::QldpaCold => "QLDPA",
            Method::QldpaWarm => "QLDPA warm",
            Method::Sa6 => "SA eps=1e-6",
            Method::Sa10 => "SA eps=1e-10",
            Method::Exhaustive => "exhaustive",
            Method::ParryF64 => "parry3d-f64 GJK",
            Method::ParryF32 => "parry3d (f32) GJK",
            Method::Coal => "Coal (Python)",
        }
    }
}

/// One method on one case.
#[derive(Clone, Copy, Debug, Default)]
struct Measured {
    time_ns: f64,
    distance: f64,
    /// Polygon distances (QLDPA) or iterations (SA).
    work: u32,
    exit_ok: bool,
}

struct Timer {
    repeat: usize,
    batch: usize,
}

impl Timer {
    /// Median over `repeat` batches of `batch` calls, per call.
    fn time<F: FnMut()>(&self, mut f: F) -> f64 {
        f();
        let mut v: Vec<f64> = (0..self.repeat)
            .map(|_| {
                let t0 = Instant::now();
                for _ in 0..self.batch {
                    f();
                }
                t0.elapsed().as_nanos() as f64 / self.batch as f64
            })
            .collect();
        v.sort_by(|x, y| x.total_cmp(y));
        v[v.len() / 2]
    }
}

struct Parry {
    a64: parry3d_f64::shape::ConvexPolyhedron,
    b64: parry3d_f64::shape::ConvexPolyhedron,
    a32: parry3d::shape::ConvexPolyhedron,
    b32: parry3d::shape::ConvexPolyhedron,
}

fn parry_shapes(c: &Case) -> Option<Parry> {
    let v64 = |b: &ConvexPolyhedron| b.vertices().iter().map(|p| parry3d_f64::math::Vector::new(p.x, p.y, p.z)).collect::<Vec<_>>();
    let v32 = |b: &ConvexPolyhedron| b.vertices().iter().map(|p| parry3d::math::Vector::new(p.x as f32, p.y as f32, p.z as f32)).collect::<Vec<_>>();
    Some(Parry {
        a64: parry3d_f64::shape::ConvexPolyhedron::from_convex_hull(&v64(&c.a))?,
        b64: parry3d_f64::shape::ConvexPolyhedron::from_convex_hull(&v64(&c.b))?,
        a32: parry3d::shape::ConvexPolyhedron::from_convex_hull(&v32(&c.a))?,
        b32: parry3d::shape::ConvexPolyhedron::from_convex_hull(&v32(&c.b))?,
    })
}

fn pose64(p: &Isometry3<f64>) -> parry3d_f64::math::Pose {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    parry3d_f64::math::Pose::from_parts(parry3d_f64::math::Vector::new(t.x, t.y, t.z), parry3d_f64::math::Rotation::from_xyzw(q.i, q.j, q.k, q.w))
}

fn pose32(p: &Isometry3<f64>) -> parry3d::math::Pose {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    parry3d::math::Pose::from_parts(
        parry3d::math::Vector::new(t.x as f32, t.y as f32, t.z as f32),
        parry3d::math::Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

/// Runs `methods` on `case` (Coal is filled in later from the Python run).
fn measure(case: &Case, methods: &[Method], timer: &Timer) -> BTreeMap<Method, Measured> {
    let mut out = BTreeMap::new();
    let p = QueryParams::default();
    let parry = if methods.iter().any(|m| matches!(m, Method::ParryF64 | Method::ParryF32)) { parry_shapes(case) } else { None };
    for &m in methods {
        let r = match m {
            Method::QldpaCold => {
                let r = qldpa_distance(&case.a, &case.pa, &case.b, &case.pb, &p, None);
                let t = timer.time(|| {
                    black_box(qldpa_distance(&case.a, &case.pa, &case.b, &case.pb, &p, None));
                });
                Measured { time_ns: t, distance: r.distance, work: r.stats.polygon_distances, exit_ok: r.exit.is_exact() }
            }
            Method::QldpaWarm => {
                let cold = qldpa_distance(&case.a, &case.pa, &case.b, &case.pb, &p, None);
                let w = Some(WarmStart::from(&cold));
                let r = qldpa_distance(&case.a, &case.pa, &case.b, &case.pb, &p, w);
                let t = timer.time(|| {
                    black_box(qldpa_distance(&case.a, &case.pa, &case.b, &case.pb, &p, w));
                });
                Measured { time_ns: t, distance: r.distance, work: r.stats.polygon_distances, exit_ok: r.exit.is_exact() }
            }
            Method::Sa6 | Method::Sa10 => {
                let sp = QueryParams { eps: if m == Method::Sa6 { 1e-6 } else { 1e-10 }, ..p };
                let r = swap_distance(&case.a, &case.pa, &case.b, &case.pb, &sp);
                let t = timer.time(|| {
                    black_box(swap_distance(&case.a, &case.pa, &case.b, &case.pb, &sp));
                });
                Measured { time_ns: t, distance: r.distance, work: r.stats.swap_iterations, exit_ok: r.exit != Exit::IterationLimit }
            }
            Method::Exhaustive => {
                let r = exhaustive_distance(&case.a, &case.pa, &case.b, &case.pb);
                let small = Timer { repeat: 3, batch: 1 };
                let t = small.time(|| {
                    black_box(exhaustive_distance(&case.a, &case.pa, &case.b, &case.pb));
                });
                Measured { time_ns: t, distance: r.distance, work: r.stats.polygon_distances, exit_ok: true }
            }
            Method::ParryF64 => {
                let Some(s) = parry.as_ref() else { continue };
                let (p1, p2) = (pose64(&case.pa), pose64(&case.pb));
                let d = parry3d_f64::query::distance(&p1, &s.a64, &p2, &s.b64).map(|x| x.distance).unwrap_or(f64::NAN);
                let t = timer.time(|| {
                    black_box(parry3d_f64::query::distance(&p1, &s.a64, &p2, &s.b64).ok());
                });
                Measured { time_ns: t, distance: d, work: 0, exit_ok: true }
            }
            Method::ParryF32 => {
                let Some(s) = parry.as_ref() else { continue };
                let (p1, p2) = (pose32(&case.pa), pose32(&case.pb));
                let d = parry3d::query::distance(&p1, &s.a32, &p2, &s.b32).map(|x| x.distance as f64).unwrap_or(f64::NAN);
                let t = timer.time(|| {
                    black_box(parry3d::query::distance(&p1, &s.a32, &p2, &s.b32).ok());
                });
                Measured { time_ns: t, distance: d, work: 0, exit_ok: true }
            }
            Method::Coal => continue,
        };
        out.insert(m, r);
    }
    out
}

/// Reference distance: the exhaustive oracle when affordable, else QLDPA with its certificate
/// (a separating slab proving the distance; independent of how QLDPA got there).
fn reference(case: &Case) -> (f64, &'static str) {
    if case.a.num_faces() * case.b.num_faces() <= 200_000 {
        (exhaustive_distance(&case.a, &case.pa, &case.b, &case.pb).distance, "exhaustive")
    } else {
        let r = qldpa_distance(&case.a, &case.pa, &case.b, &case.pb, &QueryParams::default(), None);
        let c = certify(&case.a, &case.pa, &case.b, &case.pb, &r);
        assert!(c.holds, "{}: reference certificate fails: {c:?}", case.id);
        (r.distance, "certificate")
    }
}

// ---------------------------------------------------------------------------------------------
// Coal through Python

fn python() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("LDM_PYTHON") {
        return Some(PathBuf::from(p));
    }
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
    venv.exists().then_some(venv)
}

fn write_cases_jsonl(cases: &[&Case], path: &Path) {
    let mut f = std::fs::File::create(path).expect("create cases file");
    for c in cases {
        let verts = |b: &ConvexPolyhedron| b.vertices().iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>();
        let pose = |p: &Isometry3<f64>| {
            let q = p.rotation.quaternion();
            vec![p.translation.x, p.translation.y, p.translation.z, q.i, q.j, q.k, q.w]
        };
        let line = serde_json::json!({"id": c.id, "a": {"vertices": verts(&c.a)}, "b": {"vertices": verts(&c.b)}, "pose_a": pose(&c.pa), "pose_b": pose(&c.pb)});
        writeln!(f, "{line}").unwrap();
    }
}

/// Coal results by case id: (distance, time_ns); and the measured call overhead.
fn run_coal(cases: &[&Case], quick: bool, tmp: &Path) -> Result<(BTreeMap<String, (f64, f64)>, f64), String> {
    let py = python().ok_or("no Python with coal found (run scripts/setup-python.sh, or set LDM_PYTHON)")?;
    let input = tmp.join("coal_cases.jsonl");
    let output = tmp.join("coal_out.jsonl");
    write_cases_jsonl(cases, &input);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/bench_coal.py");
    let (repeat, batch) = if quick { ("3", "2") } else { ("15", "20") };
    let st = Command::new(&py)
        .arg(&script)
        .arg(&input)
        .arg(&output)
        .args(["--repeat", repeat, "--batch", batch])
        .status()
        .map_err(|e| format!("cannot run {}: {e}", py.display()))?;
    if !st.success() {
        return Err(format!("bench_coal.py failed: {st}"));
    }
    let text = std::fs::read_to_string(&output).map_err(|e| e.to_string())?;
    let mut out = BTreeMap::new();
    let mut overhead = f64::NAN;
    for line in text.lines() {
        let v: serde_json::Value = serde_json::from_str(line).map_err(|e| e.to_string())?;
        if let (Some(id), Some(d), Some(t)) = (v["id"].as_str(), v["distance"].as_f64(), v["time_ns"].as_f64()) {
            out.insert(id.to_string(), (d, t));
            overhead = v["overhead_ns"].as_f64().unwrap_or(f64::NAN);
        } else if let (Some(id), Some(_)) = (v["id"].as_str(), v["error"].as_str()) {
            // A case Coal could not take (it crashes on nearly flat clouds): NaN time marks it.
            out.insert(id.to_string(), (f64::NAN, f64::NAN));
        }
    }
    Ok((out, overhead))
}

// ---------------------------------------------------------------------------------------------
// Families

fn pose(t: [f64; 3], r: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), UnitQuaternion::from_scaled_axis(Vector3::from(r)))
}

const POSITIONS: [([f64; 3], [f64; 3]); 5] = [
    ([1.6, 0.3, 0.1], [0.0, 0.0, 0.0]),
    ([0.4, 1.7, 0.3], [0.3, 0.2, 0.1]),
    ([-0.8, -0.6, 1.9], [1.2, -0.4, 0.8]),
    ([1.2, 1.2, 1.2], [-0.5, 2.0, 0.3]),
    ([0.1, -2.0, -0.5], [2.5, 1.0, -1.5]),
];

/// Tables 1–2: each body family at five relative positions, the last with the deformed body.
fn paper_cases(quick: bool) -> Vec<(String, usize, Vec<Case>)> {
    let mut families: Vec<(String, ConvexPolyhedron, ConvexPolyhedron)> = vec![
        ("tetrahedra".into(), tetrahedron(0.5), tetrahedron(0.5)),
        ("parallelepipeds".into(), parallelepiped(0.5, 0.4, 0.3), parallelepiped(0.5, 0.4, 0.3)),
        ("icosahedra".into(), icosahedron(0.3), icosahedron(0.3)),
    ];
    let table1 = [(7, 4), (7, 10), (13, 10), (17, 10), (23, 10), (27, 10), (37, 10)];
    let table2: &[(usize, usize)] = if quick { &[(53, 10), (203, 10)] } else { &[(53, 10), (103, 10), (203, 10), (403, 10), (603, 10), (803, 10), (1003, 10), (1203, 10)] };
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

fn parse_mn(name: &str) -> (usize, usize) {
    let inner = &name[2..name.len() - 1];
    let mut it = inner.split(',').map(|s| s.parse::<usize>().unwrap());
    (it.next().unwrap(), it.next().unwrap())
}

/// Tables 3–4: fixed pairs brought from distance 1 down to 1e-4 (parallel nearest faces).
fn relative_position_cases() -> Vec<(String, Vec<(f64, Case)>)> {
    let l = ladder(6.0, 1.0);
    let e = e_polyhedron(53, 10, 0.5, 0.5);
    let ds = [1.0, 0.5, 0.1, 0.01, 0.001, 0.0001];
    let ladders = ds.iter().map(|&d| (d, Case::new(format!("ladder/{d}"), &l, Isometry3::identity(), &l, pose([0.7, 0.1, 0.75 + d], [0.0, 0.0, 0.0])))).collect();
    // E-polyhedra side by side, B rotated so that faces near the equator are nearly parallel.
    let epoly = ds.iter().map(|&d| (d, Case::new(format!("E53/{d}"), &e, Isometry3::identity(), &e, pose([1.0 + d, 0.0, 0.0], [0.0, 0.0, std::f64::consts::PI / 10.0])))).collect();
    vec![("ladder pair (14 vertices each)".into(), ladders), ("E(53,10) pair (512 vertices each)".into(), epoly)]
}

/// Convex hulls of Panda collision meshes (example-robot-data) at nearby random poses.
/// The example-robot-data folder of the venv.
fn example_robot_data() -> Result<PathBuf, String> {
    let py = python().ok_or("no Python venv")?;
    let out = Command::new(&py)
        .args(["-c", "import sysconfig,os;print(os.path.join(sysconfig.get_paths()['purelib'],'cmeel.prefix','share','example-robot-data'))"])
        .output()
        .map_err(|e| e.to_string())?;
    Ok(PathBuf::from(String::from_utf8_lossy(&out.stdout).trim().to_string()))
}

type ReplayRow = (String, String, u64, u64, f64, f64);

/// (bag, storage, updates, pairs per update, best warm seconds, best cold seconds) per fixture.
fn replay_rows(quick: bool) -> Vec<Result<ReplayRow, String>> {
    use link_distance_monitor::pipeline::MonitorSettings;
    use link_distance_monitor::replay::run::{replay, Quiet, ReplayOptions};
    use link_distance_monitor::scene::Scene;
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    let fixtures = repo.join("tests/fixtures/bags");
    let demo = Scene::load(Some(&repo.join("robots/demo/demo_arm.urdf")), &repo.join("config/demo_pairs.yaml")).map(std::sync::Arc::new);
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
    let bags = ["demo_mcap", "demo_mcap_zstd", "demo_sqlite3", "demo_sqlite3_zstd_file", "panda_mcap", "panda_mcap_zstd", "panda_sqlite3"];
    for name in bags {
        let scene = if name.starts_with("demo") { demo.as_ref().map_err(|e| e.to_string()) } else { panda.as_ref().map_err(|e| e.clone()) };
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
                settings: MonitorSettings { warm_start: warm, max_pose_age: 0.0, max_future_stamp: 0.0, ..Default::default() },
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
        let storage = std::fs::read_to_string(fixtures.join(name).join("fixture.json")).ok().and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok()).and_then(|v| v["storage"].as_str().map(String::from)).unwrap_or_default();
        rows.push(time(true).and_then(|(w, u, p)| time(false).map(|(c, _, _)| (name.to_string(), storage.clone(), u, p, w, c))));
    }
    rows
}

fn robot_cases(quick: bool) -> Result<Vec<Case>, String> {
    let py = python().ok_or("no Python venv")?;
    let out = Command::new(&py)
        .args(["-c", "import sysconfig,os;print(os.path.join(sysconfig.get_paths()['purelib'],'cmeel.prefix','share','example-robot-data'))"])
        .output()
        .map_err(|e| e.to_string())?;
    let root = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim().to_string());
    let dir = root.join("robots/panda_description/meshes/collision");
    let mut hulls = Vec::new();
    let mut entries: Vec<_> = std::fs::read_dir(&dir).map_err(|e| format!("{}: {e}", dir.display()))?.flatten().map(|e| e.path()).collect();
    entries.sort();
    for p in entries.iter().filter(|p| p.extension().is_some_and(|x| x == "stl")) {
        let mesh = mesh_loader::Loader::default().load(p).map_err(|e| format!("{}: {e}", p.display()))?;
        let pts: Vec<Point3<f64>> = mesh.meshes.iter().flat_map(|m| m.vertices.iter().map(|v| Point3::new(v[0] as f64, v[1] as f64, v[2] as f64))).collect();
        let h = convex_hull(&pts).map_err(|e| format!("{}: {e}", p.display()))?;
        hulls.push((p.file_stem().unwrap().to_string_lossy().to_string(), h));
    }
    if hulls.len() < 2 {
        return Err(format!("too few meshes in {}", dir.display()));
    }
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
    let n = if quick { 10 } else { 120 };
    let mut cases = Vec::new();
    for k in 0..n {
        let i = rng.random_range(0..hulls.len());
        let j = rng.random_range(0..hulls.len());
        let (a, b) = (&hulls[i].1, &hulls[j].1);
        let reach = 0.5 * (a.size() + b.size());
        let dir = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)).normalize();
        let t = dir * reach * rng.random_range(0.6..1.2);
        let r = |rng: &mut rand_chacha::ChaCha8Rng| [rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0)];
        let pa = pose([0.0; 3], r(&mut rng));
        let pb = Isometry3::from_parts(Translation3::from(t), UnitQuaternion::from_scaled_axis(Vector3::from(r(&mut rng))));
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
fn tracking_cases(quick: bool) -> Vec<Case> {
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

// ---------------------------------------------------------------------------------------------
// Stability map

/// Adversarial families: each entry is (family, cases, analytic distance or None).
fn stability_families(quick: bool) -> Vec<(&'static str, Vec<Case>)> {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let n = if quick { 4 } else { 40 };
    let cube = parallelepiped(0.5, 0.5, 0.5);
    let small = parallelepiped(0.1, 0.1, 0.1);
    let ico = icosahedron(0.3);
    let rot = |rng: &mut rand_chacha::ChaCha8Rng| [rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0)];
    let mut fam: Vec<(&'static str, Vec<Case>)> = Vec::new();
    let mut v = Vec::new();
    for k in 0..n {
        let m = pose([0.0; 3], rot(&mut rng));
        v.push(Case::new(format!("touch/{k}"), &cube, m, &cube, m * pose([0.3, -0.2, 1.0], [0.0, 0.0, 0.0])));
    }
    fam.push(("touching faces", v));
    let mut v = Vec::new();
    for k in 0..n {
        let gap = 10f64.powi(-(3 + (k as i32 % 7)));
        let m = pose([0.0; 3], rot(&mut rng));
        v.push(Case::new(format!("parallel/{k}"), &cube, m, &cube, m * pose([0.2, 0.1, 1.0 + gap], [0.0, 0.0, 0.0])));
    }
    fam.push(("parallel faces, gaps 1e-3..1e-9", v));
    let mut v = Vec::new();
    for k in 0..n {
        let m = pose([0.0; 3], rot(&mut rng));
        v.push(Case::new(format!("contain/{k}"), &ico, m, &small, m * pose([0.05, -0.02, 0.01], rot(&mut rng))));
    }
    fam.push(("containment", v));
    let mut v = Vec::new();
    for k in 0..n {
        let depth = 10f64.powi(-(3 + (k as i32 % 7)));
        let m = pose([0.0; 3], rot(&mut rng));
        v.push(Case::new(format!("overlap/{k}"), &cube, m, &cube, m * pose([0.2, 0.1, 1.0 - depth], [0.0, 0.0, 0.0])));
    }
    fam.push(("slight overlap 1e-3..1e-9", v));
    let mut v = Vec::new();
    for k in 0..n {
        let off = [1e6, -1e6, 1e6];
        v.push(Case::new(format!("offset/{k}"), &ico, pose(off, rot(&mut rng)), &cube, pose([off[0] + 1.2, off[1] + 0.1, off[2]], rot(&mut rng))));
    }
    fam.push(("offset 1e6", v));
    let tiny = parallelepiped(1e-4, 1e-4, 1e-4);
    let mut v = Vec::new();
    for k in 0..n {
        let gap = 10f64.powi(-(6 + (k as i32 % 4)));
        let m = pose([0.0; 3], rot(&mut rng));
        v.push(Case::new(format!("tiny/{k}"), &tiny, m, &tiny, m * pose([3e-5, 0.0, 2e-4 + gap], [0.0, 0.0, 0.0])));
    }
    fam.push(("size 1e-4, gaps 1e-6..1e-9", v));
    let flat = convex_hull(&[Point3::new(-1.0, -1.0, 0.0), Point3::new(1.0, -1.0, 0.0), Point3::new(1.0, 1.0, 0.0), Point3::new(-1.0, 1.0, 0.0)]).unwrap();
    let needle = convex_hull(&[Point3::new(0.0, 0.0, -1.0), Point3::new(0.0, 0.0, 1.0)]).unwrap();
    let mut v = Vec::new();
    for k in 0..n {
        let (a, b) = if k % 2 == 0 { (&flat, &needle) } else { (&needle, &cube) };
        v.push(Case::new(format!("flat/{k}"), a, pose([0.0; 3], rot(&mut rng)), b, pose([rng.random_range(-2.0..2.0), 0.3, 1.5], rot(&mut rng))));
    }
    fam.push(("flat and needle bodies", v));
    let mut v = Vec::new();
    for k in 0..n {
        let pts: Vec<Point3<f64>> = (0..40).map(|i| {
            let th = i as f64 * 0.157;
            Point3::new(th.cos(), th.sin(), if i % 3 == 0 { 1e-9 } else { 0.0 })
        }).collect();
        let thin = convex_hull(&pts).unwrap();
        let gap = 10f64.powi(-(3 + (k as i32 % 6)));
        v.push(Case::new(format!("coplanar/{k}"), &thin, Isometry3::identity(), &thin, pose([0.3, 0.1, 1e-9 + gap], [0.0, 0.0, 0.0])));
    }
    fam.push(("nearly coplanar clouds", v));
    fam
}

#[derive(Default, Clone, Copy)]
struct Failures {
    wrong: usize,
    nan: usize,
    panicked: usize,
    limit: usize,
    silent_zero: usize,
    cases: usize,
}

fn stability(quick: bool, methods: &[Method], coal: &BTreeMap<String, (f64, f64)>) -> Vec<(&'static str, BTreeMap<Method, Failures>)> {
    let timer = Timer { repeat: 1, batch: 1 };
    let mut rows = Vec::new();
    for (family, cases) in stability_families(quick) {
        let mut row: BTreeMap<Method, Failures> = BTreeMap::new();
        for case in &cases {
            let oracle = exhaustive_distance(&case.a, &case.pa, &case.b, &case.pb);
            let separated = oracle.status == ContactStatus::Separated;
            let tol = 1e-9 * case.scale().max(oracle.distance);
            let mut results: Vec<(Method, Result<Measured, ()>)> = Vec::new();
            for &m in methods {
                let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| measure(case, &[m], &timer).remove(&m)));
                match r {
                    Ok(Some(x)) => results.push((m, Ok(x))),
                    Ok(None) => {}
                    Err(_) => results.push((m, Err(()))),
                }
            }
            match coal.get(&case.id) {
                Some(&(_, t)) if t.is_nan() => results.push((Method::Coal, Err(()))),
                Some(&(d, _)) => results.push((Method::Coal, Ok(Measured { time_ns: 0.0, distance: d, work: 0, exit_ok: true }))),
                None => {}
            }
            for (m, r) in results {
                let f = row.entry(m).or_default();
                f.cases += 1;
                match r {
                    Err(()) => f.panicked += 1,
                    Ok(x) if x.distance.is_nan() => f.nan += 1,
                    Ok(x) => {
                        if !x.exit_ok {
                            f.limit += 1;
                        }
                        if separated && x.distance == 0.0 {
                            f.silent_zero += 1;
                        } else if (x.distance - oracle.distance).abs() > tol {
                            f.wrong += 1;
                        }
                    }
                }
            }
        }
        rows.push((family, row));
    }
    rows
}

// ---------------------------------------------------------------------------------------------
// Report

fn us(ns: f64) -> String {
    if ns.is_nan() {
        "–".into()
    } else if ns >= 100_000.0 {
        format!("{:.0}", ns / 1000.0)
    } else {
        format!("{:.2}", ns / 1000.0)
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| !x.is_nan());
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| s.lines().find(|l| l.starts_with("model name")).map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string()))
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let rustc = Command::new("rustc").arg("--version").output().ok().map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string()).unwrap_or_default();
    format!("{cpu}, {cores} cores (shared), {rustc}")
}

/// Per-method statistics over a set of cases: median time, worst and median relative error.
#[derive(Clone, Copy)]
struct Summary {
    time: f64,
    worst_err: f64,
    median_err: f64,
}

struct Row {
    label: String,
    n: usize,
    per_method: BTreeMap<Method, Summary>,
    ndp: f64,
    sa_iters: f64,
}

fn summarise(label: String, n: usize, cases: &[Case], methods: &[Method], timer: &Timer, coal: &BTreeMap<String, (f64, f64)>) -> Row {
    let mut times: BTreeMap<Method, Vec<f64>> = BTreeMap::new();
    let mut errs: BTreeMap<Method, Vec<f64>> = BTreeMap::new();
    let (mut ndp, mut iters) = (Vec::new(), Vec::new());
    for c in cases {
        let (reference, _) = reference(c);
        let mut res = measure(c, methods, timer);
        if let Some(&(d, t)) = coal.get(&c.id).filter(|x| !x.1.is_nan()) {
            res.insert(Method::Coal, Measured { time_ns: t, distance: d, work: 0, exit_ok: true });
        }
        for (m, r) in res {
            times.entry(m).or_default().push(r.time_ns);
            errs.entry(m).or_default().push((r.distance - reference).abs() / c.scale());
            if m == Method::QldpaCold {
                ndp.push(r.work as f64);
            }
            if m == Method::Sa6 {
                iters.push(r.work as f64);
            }
        }
    }
    let per_method = times
        .into_iter()
        .map(|(m, t)| {
            let e = errs.remove(&m).unwrap_or_default();
            let worst = e.iter().cloned().fold(0.0, f64::max);
            (m, Summary { time: median(t), worst_err: worst, median_err: median(e) })
        })
        .collect();
    Row { label, n, per_method, ndp: median(ndp), sa_iters: median(iters) }
}

fn table(rows: &[Row], methods: &[Method], out: &mut String) {
    write!(out, "| case | N |").unwrap();
    for m in methods {
        write!(out, " {} µs |", m.name()).unwrap();
    }
    writeln!(out, " NDP | SA iterations | worst error QLDPA | worst error parry-f64 | worst error Coal |").unwrap();
    write!(out, "|---|---:|").unwrap();
    for _ in methods {
        write!(out, "---:|").unwrap();
    }
    writeln!(out, "---:|---:|---:|---:|---:|").unwrap();
    for r in rows {
        write!(out, "| {} | {} |", r.label, r.n).unwrap();
        for m in methods {
            write!(out, " {} |", r.per_method.get(m).map_or("–".into(), |s| us(s.time))).unwrap();
        }
        let e = |m: Method| r.per_method.get(&m).map_or("–".into(), |s| format!("{:.1e}", s.worst_err));
        writeln!(out, " {:.0} | {:.0} | {} | {} | {} |", r.ndp, r.sa_iters, e(Method::QldpaCold), e(Method::ParryF64), e(Method::Coal)).unwrap();
    }
}

fn ratio(x: f64, y: f64) -> f64 {
    x / y
}

fn verdict(ok: bool) -> &'static str {
    if ok {
        "**met**"
    } else {
        "**not met**"
    }
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs");
    let out_md = if quick { std::env::temp_dir().join("ldm-benchmarks-quick.md") } else { docs.join("benchmarks.md") };
    let tmp = std::env::temp_dir().join("ldm-bench");
    std::fs::create_dir_all(&tmp).unwrap();
    let timer = if quick { Timer { repeat: 3, batch: 2 } } else { Timer { repeat: 15, batch: 20 } };
    let t_start = Instant::now();
    let progress = |msg: &str| eprintln!("[bench {:>5.0}s] {msg}", t_start.elapsed().as_secs_f64());

    progress("building cases");
    let paper = paper_cases(quick);
    let relpos = relative_position_cases();
    let robots = robot_cases(quick);
    let tracking = tracking_cases(quick);
    let stab = stability_families(quick);

    // Coal in one Python run over every case.
    let mut all: Vec<&Case> = Vec::new();
    for (_, _, cs) in &paper {
        all.extend(cs.iter());
    }
    for (_, cs) in &relpos {
        all.extend(cs.iter().map(|(_, c)| c));
    }
    if let Ok(r) = &robots {
        all.extend(r.iter());
    }
    all.extend(tracking.iter());
    for (_, cs) in &stab {
        all.extend(cs.iter());
    }
    progress(&format!("running Coal on {} cases", all.len()));
    let (coal, coal_overhead, coal_note) = match run_coal(&all, quick, &tmp) {
        Ok((c, o)) => (c, o, String::new()),
        Err(e) => {
            eprintln!("warning: Coal not measured: {e}");
            (BTreeMap::new(), f64::NAN, format!("Coal was not measured in this run: {e}."))
        }
    };

    let methods = [Method::QldpaCold, Method::QldpaWarm, Method::Sa6, Method::ParryF64, Method::ParryF32, Method::Coal];
    let mut md = String::new();
    writeln!(md, "# Benchmarks\n").unwrap();
    writeln!(md, "Regenerate with `cargo run --release --example bench_report` (needs `bash scripts/setup-python.sh` for Coal and the robot meshes).\n").unwrap();
    writeln!(md, "Profiling notes, the improvements they led to and why the unmet targets are unmet: [performance.md](performance.md).\n").unwrap();
    writeln!(md, "- Machine: {}", machine()).unwrap();
    writeln!(md, "- Mode: {}; times are medians of {} batches of {} calls (cold queries unless marked warm), in µs.", if quick { "quick (harness check only)" } else { "full" }, timer.repeat, timer.batch).unwrap();
    writeln!(md, "- Errors are |d − d_ref| / body size; d_ref is the exhaustive oracle, or for the largest bodies QLDPA's result proven by its separating-slab certificate.").unwrap();
    writeln!(md, "- Coal: `coal.distance` on `coal.Convex` hulls, GJK tolerance 1e-6 (its default), timed from Python; the call overhead of a trivial bound call is {:.0} ns and is included in Coal's figures. {coal_note}\n", coal_overhead).unwrap();

    // Tables 1–2.
    progress("tables 1-2");
    let mut rows = Vec::new();
    for (name, n, cases) in &paper {
        let mut ms = methods.to_vec();
        if cases[0].a.num_faces() * cases[0].b.num_faces() <= 50_000 {
            ms.push(Method::Exhaustive);
        }
        rows.push(summarise(name.clone(), *n, cases, &ms, &timer, &coal));
        progress(&format!("  {name}"));
    }
    let cols = [Method::QldpaCold, Method::QldpaWarm, Method::Sa6, Method::Exhaustive, Method::ParryF64, Method::ParryF32, Method::Coal];
    writeln!(md, "## 1. The paper's Tables 1 and 2 (five relative positions each, one with the c = 10 body)\n").unwrap();
    table(&rows, &cols, &mut md);

    // Tables 3–4.
    progress("tables 3-4");
    writeln!(md, "\n## 2. The paper's Tables 3 and 4: distance 1 down to 1e-4\n").unwrap();
    let mut relpos_ratio = Vec::new();
    for (name, seq) in &relpos {
        writeln!(md, "### {name}\n").unwrap();
        writeln!(md, "| distance | QLDPA µs | NDP | SA eps=1e-10 µs | SA iterations | parry3d-f64 µs | Coal µs | QLDPA error |").unwrap();
        writeln!(md, "|---:|---:|---:|---:|---:|---:|---:|---:|").unwrap();
        let mut t_first = f64::NAN;
        let mut t_last = f64::NAN;
        for (d, c) in seq {
            let (reference, _) = reference(c);
            let r = measure(c, &[Method::QldpaCold, Method::Sa10, Method::ParryF64], &timer);
            let q = r[&Method::QldpaCold];
            let s = r[&Method::Sa10];
            let p = r.get(&Method::ParryF64).map_or(f64::NAN, |x| x.time_ns);
            let coal_t = coal.get(&c.id).map_or(f64::NAN, |x| x.1);
            if t_first.is_nan() {
                t_first = q.time_ns;
            }
            t_last = q.time_ns;
            writeln!(md, "| {d} | {} | {} | {} | {} | {} | {} | {:.1e} |", us(q.time_ns), q.work, us(s.time_ns), s.work, us(p), us(coal_t), (q.distance - reference).abs()).unwrap();
        }
        relpos_ratio.push((name.clone(), t_last / t_first));
        writeln!(md).unwrap();
    }

    // Robot links.
    progress("robot links");
    writeln!(md, "## 3. Robot links: hulls of Panda collision meshes (example-robot-data) at nearby random poses\n").unwrap();
    let robot_row = match &robots {
        Ok(cases) if !cases.is_empty() => {
            let nmin = cases.iter().map(|c| c.a.num_vertices().min(c.b.num_vertices())).min().unwrap();
            let nmax = cases.iter().map(|c| c.a.num_vertices().max(c.b.num_vertices())).max().unwrap();
            let row = summarise(format!("{} pairs, {nmin}–{nmax} hull vertices", cases.len()), 0, cases, &methods, &timer, &coal);
            table(std::slice::from_ref(&row), &methods, &mut md);
            Some(row)
        }
        Ok(_) => {
            writeln!(md, "No separated robot-link pairs were generated.").unwrap();
            None
        }
        Err(e) => {
            writeln!(md, "Robot meshes not available in this run: {e}.").unwrap();
            None
        }
    };

    // Tracking.
    progress("tracking");
    writeln!(md, "\n## 4. Tracking: E(23,10) and an icosahedron along a smooth trajectory ({} steps)\n", tracking.len()).unwrap();
    let p = QueryParams::default();
    let mut warm: Option<WarmStart> = None;
    let t0 = Instant::now();
    let reps = if quick { 1 } else { 20 };
    let mut ndp_warm = 0u64;
    for _ in 0..reps {
        warm = None;
        for c in &tracking {
            let r = qldpa_distance(&c.a, &c.pa, &c.b, &c.pb, &p, warm);
            ndp_warm += r.stats.polygon_distances as u64;
            warm = Some(WarmStart::from(&r));
        }
    }
    let _ = warm;
    let steps = (reps * tracking.len()) as f64;
    let t_warm = t0.elapsed().as_nanos() as f64 / steps;
    let t0 = Instant::now();
    for _ in 0..reps {
        for c in &tracking {
            black_box(qldpa_distance(&c.a, &c.pa, &c.b, &c.pb, &p, None));
        }
    }
    let t_cold = t0.elapsed().as_nanos() as f64 / steps;
    let shapes = parry_shapes(&tracking[0]).expect("parry hulls");
    let t0 = Instant::now();
    for _ in 0..reps {
        for c in &tracking {
            black_box(parry3d_f64::query::distance(&pose64(&c.pa), &shapes.a64, &pose64(&c.pb), &shapes.b64).ok());
        }
    }
    let t_parry = t0.elapsed().as_nanos() as f64 / steps;
    let coal_track = median(tracking.iter().filter_map(|c| coal.get(&c.id).map(|x| x.1)).collect());
    writeln!(md, "| method | µs per step | polygon distances per step |").unwrap();
    writeln!(md, "|---|---:|---:|").unwrap();
    writeln!(md, "| QLDPA warm-started | {} | {:.1} |", us(t_warm), ndp_warm as f64 / steps).unwrap();
    writeln!(md, "| QLDPA cold | {} | |", us(t_cold)).unwrap();
    writeln!(md, "| parry3d-f64 GJK | {} | |", us(t_parry)).unwrap();
    writeln!(md, "| Coal (Python, cold) | {} | |", us(coal_track)).unwrap();

    // Speed–accuracy chart.
    progress("speed-accuracy");
    let mut points: Vec<(String, &'static str, f64, f64, f64)> = Vec::new();
    let groups: Vec<(&'static str, Vec<Case>)> = {
        let small: Vec<Case> = paper.iter().filter(|(_, n, _)| *n <= 104).flat_map(|(_, _, c)| c.clone()).collect();
        let large: Vec<Case> = paper.iter().filter(|(_, n, _)| *n >= 4000).flat_map(|(_, _, c)| c.clone()).collect();
        let mut g = vec![("small bodies", small)];
        if let Ok(r) = &robots {
            g.push(("robot links", r.clone()));
        }
        if !large.is_empty() {
            g.push(("large bodies", large));
        }
        g
    };
    let sa_eps = [1e-4, 1e-6, 1e-8, 1e-10];
    for (group, cases) in &groups {
        let row = summarise(group.to_string(), 0, cases, &[Method::QldpaCold, Method::ParryF64, Method::ParryF32, Method::Coal], &timer, &coal);
        for (m, s) in &row.per_method {
            points.push((m.name().to_string(), group, s.time, s.worst_err, s.median_err));
        }
        for eps in sa_eps {
            let mut t = Vec::new();
            let mut e = Vec::new();
            for c in cases {
                let (reference, _) = reference(c);
                let sp = QueryParams { eps, ..p };
                let r = swap_distance(&c.a, &c.pa, &c.b, &c.pb, &sp);
                t.push(timer.time(|| {
                    black_box(swap_distance(&c.a, &c.pa, &c.b, &c.pb, &sp));
                }));
                e.push((r.distance - reference).abs() / c.scale());
            }
            points.push((format!("SA eps={eps:e}"), group, median(t), e.iter().cloned().fold(0.0, f64::max), median(e)));
        }
    }
    writeln!(md, "\n## 5. Speed against accuracy\n").unwrap();
    writeln!(md, "![speed-accuracy](speed_accuracy.svg)\n").unwrap();
    writeln!(md, "| method | bodies | median µs | worst error | median error |").unwrap();
    writeln!(md, "|---|---|---:|---:|---:|").unwrap();
    for (m, g, t, w, me) in &points {
        writeln!(md, "| {m} | {g} | {} | {w:.1e} | {me:.1e} |", us(*t)).unwrap();
    }
    let chart_dir = if quick { tmp.clone() } else { docs.clone() };
    if let Err(e) = chart(&points, &chart_dir) {
        writeln!(md, "\n(chart not drawn: {e})").unwrap();
    }

    // Stability map.
    progress("stability map");
    let stab_methods = [Method::QldpaCold, Method::QldpaWarm, Method::Sa10, Method::ParryF64, Method::ParryF32];
    let map = stability(quick, &stab_methods, &coal);
    writeln!(md, "\n## 6. Stability map\n").unwrap();
    writeln!(md, "Per family and method: cases wrong beyond 1e-9 relative to the body size / NaN / panicked (caught; for Coal: cases it cannot take because its hull builder crashes the process) / iteration limit or inexact exit / 0 returned for separated bodies, out of N cases. The oracle is the exhaustive method.\n").unwrap();
    write!(md, "| family | N |").unwrap();
    let all_methods: Vec<Method> = stab_methods.iter().copied().chain(std::iter::once(Method::Coal)).collect();
    for m in &all_methods {
        write!(md, " {} |", m.name()).unwrap();
    }
    writeln!(md).unwrap();
    write!(md, "|---|---:|").unwrap();
    for _ in &all_methods {
        write!(md, "---|").unwrap();
    }
    writeln!(md).unwrap();
    let mut qldpa_failures = 0;
    for (family, row) in &map {
        let n = row.get(&Method::QldpaCold).map_or(0, |f| f.cases);
        write!(md, "| {family} | {n} |").unwrap();
        for m in &all_methods {
            match row.get(m) {
                Some(f) => {
                    if matches!(m, Method::QldpaCold | Method::QldpaWarm) {
                        qldpa_failures += f.wrong + f.nan + f.panicked + f.limit + f.silent_zero;
                    }
                    write!(md, " {}/{}/{}/{}/{} |", f.wrong, f.nan, f.panicked, f.limit, f.silent_zero).unwrap()
                }
                None => write!(md, " – |").unwrap(),
            }
        }
        writeln!(md).unwrap();
    }

    // Replay throughput.
    progress("replay throughput");
    writeln!(md, "\n## 7. Replay throughput on the fixture bags\n").unwrap();
    writeln!(md, "`link_distance replay`'s pipeline (decode CDR, TF buffer, QLDPA for every pair, summary) on the fixture bags of `tests/fixtures/bags` (written by `rosbags` with Pinocchio kinematics), in memory, no output bag; best of {} runs. Warm: each pair starts from the previous update's face pair (the node's default); cold: every query from scratch.\n", if quick { 1 } else { 5 }).unwrap();
    writeln!(md, "| bag | storage | updates | pairs | warm: updates/s | warm: pairs/s | cold: updates/s | warm / cold |").unwrap();
    writeln!(md, "|---|---|---:|---:|---:|---:|---:|---:|").unwrap();
    for row in replay_rows(quick) {
        match row {
            Ok((name, storage, updates, pairs, warm, cold)) => writeln!(
                md,
                "| {name} | {storage} | {updates} | {pairs} | {:.0} | {:.0} | {:.0} | {:.2} |",
                updates as f64 / warm,
                (updates * pairs) as f64 / warm,
                updates as f64 / cold,
                cold / warm
            )
            .unwrap(),
            Err(e) => writeln!(md, "| {e} | | | | | | | |").unwrap(),
        }
    }

    // Node latency: measured by its own harness (DDS, a private network namespace); quoted here.
    writeln!(md, "\n## 8. Node latency: /tf in, distances out (50 pairs at 1 kHz)\n").unwrap();
    writeln!(md, "Measured by `cargo run --release --example node_latency -- --rate 1000 --seconds 20 --repeat 3 --out docs/node_latency.md` (the real node runtime and a publisher over loopback DDS in a private network namespace); its result section is quoted from [node_latency.md](node_latency.md):\n").unwrap();
    match std::fs::read_to_string(docs.join("node_latency.md")) {
        Ok(text) => {
            let result = text.split("## Result").nth(1).and_then(|r| r.split("\n## ").next()).unwrap_or("(no result section found)");
            writeln!(md, "{}", result.trim()).unwrap();
        }
        Err(e) => writeln!(md, "(docs/node_latency.md not found: {e}; run the command above)").unwrap(),
    }

    // Targets.
    writeln!(md, "\n## Targets\n").unwrap();
    let get = |row: &Row, m: Method| row.per_method.get(&m).map_or(f64::NAN, |s| s.time);
    if let Some(r) = &robot_row {
        let q = get(r, Method::QldpaCold);
        writeln!(md, "- Robot-link hulls, cold: QLDPA {} µs vs parry3d-f64 {} µs (ratio {:.2}): {}; vs Coal {} µs (ratio {:.2}, Coal includes ~{:.0} ns of Python overhead): {}.", us(q), us(get(r, Method::ParryF64)), ratio(get(r, Method::ParryF64), q), verdict(q < get(r, Method::ParryF64)), us(get(r, Method::Coal)), ratio(get(r, Method::Coal), q), coal_overhead, verdict(q <= get(r, Method::Coal))).unwrap();
    }
    let find = |label: &str| rows.iter().find(|r| r.label == label);
    if let (Some(big), Some(mid)) = (find("E(1203,10)"), find("E(53,10)")) {
        let (qb, qm, pb) = (get(big, Method::QldpaCold), get(mid, Method::QldpaCold), get(big, Method::ParryF64));
        writeln!(md, "- E-polyhedra at N = 24 024: QLDPA {} µs vs parry3d-f64 {} µs, {:.1}× faster (target 10×): {}.", us(qb), us(pb), pb / qb, verdict(pb / qb >= 10.0)).unwrap();
        writeln!(md, "- Growth N = 1 024 → 24 024: QLDPA {:.2}× (target ≤ 3×; the paper measured 3.6×): {}.", qb / qm, verdict(qb / qm <= 3.0)).unwrap();
    }
    for (name, r) in &relpos_ratio {
        writeln!(md, "- Distance 1 → 1e-4, {name}: QLDPA time ratio {r:.2} (target ≤ 1.2): {}.", verdict(*r <= 1.2)).unwrap();
    }
    writeln!(md, "- Tracking: warm-started QLDPA {:.1}× faster than cold and {:.1}× faster than parry3d-f64 (target 3× each): {}.", t_cold / t_warm, t_parry / t_warm, verdict(t_cold / t_warm >= 3.0 && t_parry / t_warm >= 3.0)).unwrap();
    writeln!(md, "- Accuracy: QLDPA failures in the stability map: {qldpa_failures} (target 0): {}.", verdict(qldpa_failures == 0)).unwrap();
    writeln!(md, "\nTotal run time: {:.0} s.", t_start.elapsed().as_secs_f64()).unwrap();

    std::fs::write(&out_md, &md).expect("write report");
    progress(&format!("wrote {}", out_md.display()));
}

/// Speed–accuracy scatter: x = median time (log), y = worst error (log), one series per group.
fn chart(points: &[(String, &'static str, f64, f64, f64)], dir: &Path) -> Result<(), String> {
    use plotters::prelude::*;
    let font = ["/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf", "/usr/share/fonts/TTF/DejaVuSans.ttf"].iter().find_map(|p| std::fs::read(p).ok());
    // Text layout needs a font for both backends (plotters' pure-Rust ab_glyph renderer).
    let bytes = font.ok_or("no DejaVuSans.ttf found (install fonts-dejavu-core)")?;
    let leaked: &'static [u8] = Box::leak(bytes.into_boxed_slice());
    plotters::style::register_font("sans-serif", FontStyle::Normal, leaked).map_err(|_| "cannot register font".to_string())?;
    let svg = dir.join("speed_accuracy.svg");
    draw_chart(SVGBackend::new(&svg, (900, 600)).into_drawing_area(), points)?;
    let png = dir.join("speed_accuracy.png");
    draw_chart(BitMapBackend::new(&png, (900, 600)).into_drawing_area(), points)?;
    Ok(())
}

fn draw_chart<DB: plotters::prelude::DrawingBackend>(root: plotters::prelude::DrawingArea<DB, plotters::coord::Shift>, points: &[(String, &'static str, f64, f64, f64)]) -> Result<(), String> {
    use plotters::prelude::*;
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let floor = 1e-17;
    let xs: Vec<f64> = points.iter().map(|p| p.2 / 1000.0).filter(|x| x.is_finite() && *x > 0.0).collect();
    let (xmin, xmax) = (xs.iter().cloned().fold(f64::INFINITY, f64::min) / 2.0, xs.iter().cloned().fold(0.0, f64::max) * 2.0);
    let mut chart = ChartBuilder::on(&root)
        .caption("Speed against accuracy (worst error over the cases)", ("sans-serif", 20))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d((xmin.max(1e-3)..xmax.max(1.0)).log_scale(), (floor..1.0).log_scale())
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("median time per query (µs)")
        .y_desc("worst error / body size (zero errors drawn at 1e-17)")
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .x_label_formatter(&|v| format!("{v}"))
        .draw()
        .map_err(e)?;
    let groups = ["small bodies", "robot links", "large bodies"];
    let colors = [RED, BLUE, GREEN];
    for (g, color) in groups.iter().zip(colors) {
        let pts: Vec<(f64, f64, String)> = points.iter().filter(|p| p.1 == *g && p.2.is_finite()).map(|p| (p.2 / 1000.0, p.3.max(floor), p.0.clone())).collect();
        if pts.is_empty() {
            continue;
        }
        chart
            .draw_series(pts.iter().map(|(x, y, _)| Circle::new((*x, *y), 5, color.filled())))
            .map_err(e)?
            .label(*g)
            .legend(move |(x, y)| Circle::new((x, y), 5, color.filled()));
        chart
            .draw_series(pts.iter().map(|(x, y, name)| Text::new(name.clone(), (*x, *y), ("sans-serif", 11).into_font().color(&BLACK))))
            .map_err(e)?;
    }
    chart.configure_series_labels().position(SeriesLabelPosition::UpperLeft).background_style(WHITE.mix(0.8)).border_style(BLACK).draw().map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}
