//! Fuzz targets, one per input surface a user or the network can feed: `query` lines, URDF, SRDF
//! and pairs-config text, mesh bytes (STL binary/ASCII, OBJ, COLLADA), bag files (MCAP, sqlite3,
//! with metadata.yaml) and the CDR payloads of every message the node decodes (TFMessage on /tf
//! and /tf_static, JointState, String on /robot_description, Clock, the QueryDistances request).
//!
//! Each target starts from valid seeds (the fixtures of `robots/`, `config/`, `tests/fixtures/`),
//! mutates them deterministically (tests/fuzz_support/mutate.rs), and runs each case through the
//! same code the program runs on that input, down to the distances. A case fails on a panic, a
//! hang (10 s), more than 512 MiB allocated above the baseline, a crash of the process (stack
//! overflow), or a result that breaks a promise (an accepted input giving a non-finite distance,
//! an error without a message). The default run is bounded (each target: its case count or 20 s);
//! `LDM_FUZZ_SECONDS=600` runs each target longer. See docs/fuzzing.md.

mod fuzz_support;
mod scene_support;

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};
use std::time::Instant;

use fuzz_support::mutate::{mutate_bytes, mutate_text, Nesting};
use fuzz_support::{fixture, repo, work_dir, Outcome, Target};
use link_distance_monitor::bag::{cdr, Bag, TopicFilter};
use link_distance_monitor::cli::query::{run_query, QueryOptions};
use link_distance_monitor::geometry::{convex_hull, DistanceResult};
use link_distance_monitor::msgs::Clock;
use link_distance_monitor::msgs::{
    Header, JointState, Point, Pose, Quaternion, QueryDistancesRequest, StringMsg, TFMessage, Time,
};
use link_distance_monitor::pipeline::{query, EvalTime, Monitor, MonitorSettings, PoseInput, Snapshot};
use link_distance_monitor::replay::run::{replay, ReplayObserver, ReplayOptions};
use link_distance_monitor::scene::config::SceneConfig;
use link_distance_monitor::scene::mesh::{mesh_points_from_bytes, MeshFormat, MeshLimits};
use link_distance_monitor::scene::resolve::PackageSearch;
use link_distance_monitor::scene::srdf::parse_srdf;
use link_distance_monitor::scene::urdf::RobotModel;
use link_distance_monitor::scene::Scene;
use nalgebra::Point3;
use rand_chacha::ChaCha8Rng;

#[global_allocator]
static ALLOC: fuzz_support::alloc::CountingAlloc = fuzz_support::alloc::CountingAlloc;

const XML_NESTING: &[Nesting] = &[
    Nesting { open: "<link name=\"n\">", close: "</link>" },
    Nesting { open: "<a>", close: "</a>" },
    Nesting { open: "<visual><geometry>", close: "</geometry></visual>" },
];
const JSON_NESTING: &[Nesting] = &[Nesting { open: "[", close: "]" }, Nesting { open: "{\"a\":", close: "}" }];
const YAML_NESTING: &[Nesting] =
    &[Nesting { open: "[", close: "]" }, Nesting { open: "{a: ", close: "}" }, Nesting { open: "- ", close: "" }];

fn text(b: &[u8]) -> Result<&str, Outcome> {
    std::str::from_utf8(b).map_err(|e| Outcome::Rejected(format!("not UTF-8: {e}")))
}

/// `Wrong` unless every computed distance is finite and not negative, and every point finite.
/// The message's first line names the class of the failure (failures are grouped by it), the
/// second the numbers.
fn check_results<'a>(what: &str, results: impl IntoIterator<Item = &'a DistanceResult>) -> Outcome {
    for (i, r) in results.into_iter().enumerate() {
        let pts = [r.point_a.x, r.point_a.y, r.point_a.z, r.point_b.x, r.point_b.y, r.point_b.z];
        let class = if r.distance.is_nan() {
            "NaN distance"
        } else if r.distance.is_infinite() {
            "infinite distance"
        } else if r.distance < 0.0 {
            "negative distance"
        } else if pts.iter().any(|v| !v.is_finite()) {
            "non-finite witness point"
        } else {
            continue;
        };
        return Outcome::Wrong(format!(
            "{what}: an accepted input gave a {class} with status {:?}, exit {:?}\npair {i}: distance {}, points {pts:?}",
            r.status, r.exit, r.distance
        ));
    }
    Outcome::Accepted
}

/// Adds `note` to a `Wrong` outcome's details.
fn with_note(o: Outcome, note: &str) -> Outcome {
    match o {
        Outcome::Wrong(m) => Outcome::Wrong(format!("{m}; {note}")),
        o => o,
    }
}

fn check_snapshot(what: &str, s: &Snapshot) -> Outcome {
    check_results(what, s.pairs.iter().filter_map(|p| p.result()))
}

// ---------------------------------------------------------------- shared fixtures

fn demo_urdf_path() -> PathBuf {
    repo().join("robots/demo/demo_arm.urdf")
}

fn demo_config_path() -> PathBuf {
    repo().join("config/demo_pairs.yaml")
}

fn demo_scene() -> Arc<Scene> {
    static SCENE: OnceLock<Arc<Scene>> = OnceLock::new();
    SCENE
        .get_or_init(|| Arc::new(Scene::load(Some(&demo_urdf_path()), &demo_config_path()).expect("the demo scene")))
        .clone()
}

fn demo_model() -> &'static RobotModel {
    static MODEL: OnceLock<RobotModel> = OnceLock::new();
    MODEL.get_or_init(|| RobotModel::from_file(demo_urdf_path()).expect("the demo URDF"))
}

fn demo_config() -> &'static SceneConfig {
    static CFG: OnceLock<SceneConfig> = OnceLock::new();
    CFG.get_or_init(|| SceneConfig::from_file(demo_config_path()).expect("the demo config"))
}

/// The package search of a config, as `Scene::load` builds it (without the ROS environment, so
/// the run does not depend on the caller's).
fn search_of(cfg: &SceneConfig) -> PackageSearch {
    PackageSearch::new(cfg.package_paths.iter().map(|p| cfg.resolve_path(p)).collect())
}

/// Every pair of the scene at the zero configuration, through the pipeline's monitor.
fn scene_distances(what: &str, scene: Scene) -> Outcome {
    let k = match scene.kinematics() {
        Ok(k) => k,
        Err(e) => return Outcome::Rejected(format!("no kinematics: {e}")),
    };
    let q = vec![0.0; k.joint_names().len()];
    let poses = match k.forward(&q) {
        Ok(p) => p,
        Err(e) => return Outcome::Rejected(format!("forward kinematics: {e}")),
    };
    match scene_support::monitor_distances(&Arc::new(scene), &poses) {
        Ok(rs) => check_results(what, &rs),
        Err(e) => Outcome::Rejected(format!("pose: {e}")),
    }
}

// ---------------------------------------------------------------- query lines

fn query_seeds() -> Vec<Vec<u8>> {
    let cube = "[[0,0,0],[1,0,0],[0,1,0],[1,1,0],[0,0,1],[1,0,1],[0,1,1],[1,1,1]]";
    let tetra = "[[0,0,0],[0.5,0,0],[0,0.5,0],[0,0,0.5]]";
    vec![
        format!("{{\"id\": \"c1\", \"a\": {{\"vertices\": {cube}}}, \"b\": {{\"vertices\": {tetra}}}, \"pose_b\": [2.5, 0.1, 0.2, 0, 0, 0.3826834323650898, 0.9238795325112867]}}\n"),
        format!("{{\"id\": 7, \"a\": {{\"vertices\": {tetra}}}, \"b\": {{\"vertices\": {cube}}}, \"pose_a\": [0.2, 0.2, 0.2, 0, 0, 0, 1], \"method\": \"exhaustive\"}}\n"),
        format!("{{\"a\": {{\"vertices\": {cube}}}, \"b\": {{\"vertices\": {cube}}}, \"pose_b\": [1.0, 0, 0, 0, 0, 0, 1], \"method\": \"sa\"}}\n{{\"id\": \"second\", \"a\": {{\"vertices\": {tetra}}}, \"b\": {{\"vertices\": {tetra}}}, \"pose_b\": [0, 0, 3, 0.5, 0.5, 0.5, 0.5]}}\n"),
    ]
    .into_iter()
    .map(String::into_bytes)
    .collect()
}

/// What `link_distance query` does with its input: every line answered, each answer either a
/// distance (finite, with a status) or an error with a message.
fn check_query(b: &[u8]) -> Outcome {
    // At most QUERY_LINES lines: a mutant repeating a line 20 000 times is valid input, but
    // answering every copy only costs time (seconds), near the hang bound on a busy machine.
    const QUERY_LINES: usize = 2000;
    let end = b.iter().enumerate().filter(|(_, &c)| c == b'\n').nth(QUERY_LINES - 1).map_or(b.len(), |(i, _)| i + 1);
    let b = &b[..end];
    let mut out = Vec::new();
    let (ok, failed) = match run_query(b, &mut out, &QueryOptions::default()) {
        Ok(n) => n,
        Err(e) => return Outcome::Wrong(format!("run_query failed on in-memory input: {e}")),
    };
    let out = String::from_utf8(out).expect("answers are UTF-8");
    let mut first_error = None;
    for l in out.lines() {
        let v: serde_json::Value = match serde_json::from_str(l) {
            Ok(v) => v,
            Err(e) => return Outcome::Wrong(format!("an answer line is not JSON ({e}): {l}")),
        };
        if let Some(e) = v.get("error") {
            match e.as_str() {
                // Issue 10 item 2: a bad input must be refused at the input, not found out as an
                // internal error after the computation.
                Some(s) if s.contains("internal error") => {
                    return Outcome::Wrong(format!("an internal error instead of a refusal: {s}"))
                }
                Some(s) if !s.trim().is_empty() => {
                    first_error.get_or_insert_with(|| s.chars().take(300).collect::<String>())
                }
                _ => return Outcome::Wrong(format!("an error answer without a message: {l}")),
            };
        } else {
            let d = v.get("distance").and_then(|d| d.as_f64());
            if !d.is_some_and(|d| d.is_finite() && d >= 0.0) || v.get("status").and_then(|s| s.as_str()).is_none() {
                return Outcome::Wrong(format!(
                    "an answer without a finite distance and a status: {}",
                    &l[..l.len().min(400)]
                ));
            }
        }
    }
    if out.lines().count() != ok + failed {
        return Outcome::Wrong(format!("{} answer lines for {ok} answered + {failed} failed", out.lines().count()));
    }
    match (ok, first_error) {
        (0, Some(e)) => Outcome::Rejected(e),
        (0, None) => Outcome::Rejected("no non-empty line".into()),
        _ => Outcome::Accepted,
    }
}

#[test]
fn fuzz_query_lines() {
    fuzz_support::run("fuzz_query_lines", || Target {
        name: "fuzz_query_lines",
        seeds: query_seeds(),
        mutate: Box::new(|rng: &mut ChaCha8Rng, b: &[u8], o: &[Vec<u8>]| mutate_text(rng, b, o, JSON_NESTING)),
        check: Arc::new(check_query),
        default_cases: 3000,
    });
}

// ---------------------------------------------------------------- URDF

/// Every link with collision geometry against every other (the URDF decides what is built).
fn all_links_config() -> &'static SceneConfig {
    static CFG: OnceLock<SceneConfig> = OnceLock::new();
    CFG.get_or_init(|| {
        let yaml = "package_paths: [robots/demo]\nuse_ros_env: false\ngroups:\n  - name: all\n    links: all\n";
        SceneConfig::from_yaml(yaml, Some(&repo()), "fuzz all-links config").expect("the all-links config")
    })
}

fn check_urdf(b: &[u8]) -> Outcome {
    let xml = match text(b) {
        Ok(t) => t,
        Err(o) => return o,
    };
    let model = match RobotModel::from_xml(xml, Some(&repo().join("robots/demo"))) {
        Ok(m) => m,
        Err(e) => return Outcome::Rejected(format!("URDF: {e}")),
    };
    let cfg = all_links_config();
    match Scene::build_with_srdf(&model, cfg, &[], &search_of(cfg)) {
        Ok(scene) => scene_distances("URDF", scene),
        Err(e) => Outcome::Rejected(format!("scene: {e}")),
    }
}

#[test]
fn fuzz_urdf_text() {
    fuzz_support::run("fuzz_urdf_text", || Target {
        name: "fuzz_urdf_text",
        seeds: vec![fixture("robots/demo/demo_arm.urdf"), fixture("tests/fixtures/kinematics_tree_mimic_rpy.urdf")],
        mutate: Box::new(|rng: &mut ChaCha8Rng, b: &[u8], o: &[Vec<u8>]| mutate_text(rng, b, o, XML_NESTING)),
        check: Arc::new(check_urdf),
        default_cases: 1500,
    });
}

// ---------------------------------------------------------------- SRDF

fn check_srdf(b: &[u8]) -> Outcome {
    let t = match text(b) {
        Ok(t) => t,
        Err(o) => return o,
    };
    let disabled = match parse_srdf(t, "fuzz.srdf") {
        Ok(d) => d,
        Err(e) => return Outcome::Rejected(format!("SRDF: {e}")),
    };
    let cfg = demo_config();
    match Scene::build_with_srdf(demo_model(), cfg, &disabled, &search_of(cfg)) {
        Ok(scene) => scene_distances("SRDF", scene),
        Err(e) => Outcome::Rejected(format!("scene: {e}")),
    }
}

#[test]
fn fuzz_srdf_text() {
    fuzz_support::run("fuzz_srdf_text", || Target {
        name: "fuzz_srdf_text",
        seeds: vec![fixture("robots/demo/demo_arm.srdf")],
        mutate: Box::new(|rng: &mut ChaCha8Rng, b: &[u8], o: &[Vec<u8>]| mutate_text(rng, b, o, XML_NESTING)),
        check: Arc::new(check_srdf),
        default_cases: 1500,
    });
}

// ---------------------------------------------------------------- pairs config

fn check_config(b: &[u8]) -> Outcome {
    let t = match text(b) {
        Ok(t) => t,
        Err(o) => return o,
    };
    let cfg = match SceneConfig::from_yaml(t, Some(&repo().join("config")), "fuzz.yaml") {
        Ok(c) => c,
        Err(e) => return Outcome::Rejected(format!("config: {e}")),
    };
    match Scene::build(demo_model(), &cfg, &search_of(&cfg)) {
        Ok(scene) => scene_distances("config", scene),
        Err(e) => Outcome::Rejected(format!("scene: {e}")),
    }
}

#[test]
fn fuzz_pairs_config() {
    fuzz_support::run("fuzz_pairs_config", || Target {
        name: "fuzz_pairs_config",
        seeds: vec![fixture("config/demo_pairs.yaml"), fixture("config/bench_50_pairs.yaml")],
        mutate: Box::new(|rng: &mut ChaCha8Rng, b: &[u8], o: &[Vec<u8>]| mutate_text(rng, b, o, YAML_NESTING)),
        check: Arc::new(check_config),
        default_cases: 1500,
    });
}

// ---------------------------------------------------------------- meshes

/// A mesh case: one tag byte (`s` STL, `o` OBJ, `d` COLLADA), then the file's bytes.
fn mesh_format(tag: u8) -> Option<(MeshFormat, &'static str)> {
    match tag {
        b's' => Some((MeshFormat::Stl, "fuzz.stl")),
        b'o' => Some((MeshFormat::Obj, "fuzz.obj")),
        b'd' => Some((MeshFormat::Collada, "fuzz.dae")),
        _ => None,
    }
}

fn tagged(tag: u8, body: &[u8]) -> Vec<u8> {
    let mut v = vec![tag];
    v.extend_from_slice(body);
    v
}

fn mesh_seeds() -> Vec<Vec<u8>> {
    let mut v = Vec::new();
    for (tag, rel) in [
        (b's', "robots/demo/meshes/finger.stl"),
        (b's', "robots/demo/meshes/post.stl"),
        (b's', "robots/demo/meshes/shoulder.stl"),
        (b'd', "robots/demo/meshes/forearm.dae"),
        (b'o', "robots/demo/meshes/upper_arm.obj"),
        (b's', "tests/fixtures/meshes/flat_plate.stl"),
    ] {
        v.push(tagged(tag, &fixture(rel)));
    }
    // An ASCII STL, written here from the binary one's triangles would need a writer: a small
    // tetrahedron instead.
    let ascii = "solid t\n facet normal 0 0 -1\n  outer loop\n   vertex 0 0 0\n   vertex 0 1 0\n   vertex 1 0 0\n  endloop\n endfacet\n \
                 facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 0\n   vertex 0 0 1\n  endloop\n endfacet\n \
                 facet normal 1 1 1\n  outer loop\n   vertex 1 0 0\n   vertex 0 1 0\n   vertex 0 0 1\n  endloop\n endfacet\nendsolid t\n";
    v.push(tagged(b's', ascii.as_bytes()));
    v
}

fn mutate_mesh(rng: &mut ChaCha8Rng, b: &[u8], others: &[Vec<u8>]) -> Vec<u8> {
    use rand::Rng;
    let (tag, body) = (b[0], &b[1..]);
    let same: Vec<Vec<u8>> = others.iter().filter(|o| o[0] == tag).map(|o| o[1..].to_vec()).collect();
    let m = if std::str::from_utf8(body).is_ok() && rng.random_bool(0.6) {
        let nest: &[Nesting] = if tag == b'd' { XML_NESTING } else { &[] };
        mutate_text(rng, body, &same, nest)
    } else {
        mutate_bytes(rng, body, &same)
    };
    tagged(tag, &m)
}

fn check_mesh(b: &[u8]) -> Outcome {
    let Some(&tag) = b.first() else { return Outcome::Rejected("empty case".into()) };
    let Some((format, name)) = mesh_format(tag) else { return Outcome::Rejected(format!("unknown mesh tag {tag}")) };
    let mp = match mesh_points_from_bytes(&b[1..], Path::new(name), format, &MeshLimits::default(), Instant::now()) {
        Ok(m) => m,
        Err(e) => return Outcome::Rejected(format!("mesh: {e}")),
    };
    let pts: Vec<Point3<f64>> = mp.points.iter().map(|p| Point3::new(p[0] as f64, p[1] as f64, p[2] as f64)).collect();
    match convex_hull(&pts) {
        Ok(h) => {
            if h.vertices().iter().any(|v| !v.iter().all(|c| c.is_finite())) {
                return Outcome::Wrong("the hull of finite points has a non-finite vertex".into());
            }
            Outcome::Accepted
        }
        Err(e) => Outcome::Rejected(format!("hull: {e}")),
    }
}

#[test]
fn fuzz_mesh_bytes() {
    fuzz_support::run("fuzz_mesh_bytes", || Target {
        name: "fuzz_mesh_bytes",
        seeds: mesh_seeds(),
        mutate: Box::new(mutate_mesh),
        check: Arc::new(check_mesh),
        default_cases: 1500,
    });
}

// ---------------------------------------------------------------- bags

/// A bag case: one tag byte, then the bag file (`m` .mcap, `q` .db3), or for `M` (a bag folder)
/// a 4-byte little-endian length, metadata.yaml, the .mcap. (File-compressed bags are left out:
/// the reader decompresses them to a temporary file outside target/.)
fn bag_seeds() -> Vec<Vec<u8>> {
    let b = "tests/fixtures/bags";
    let folder = |meta: &str, file: &str| {
        let meta = fixture(meta);
        let mut v = vec![b'M'];
        v.extend_from_slice(&(meta.len() as u32).to_le_bytes());
        v.extend_from_slice(&meta);
        v.extend_from_slice(&fixture(file));
        v
    };
    vec![
        tagged(b'm', &fixture(&format!("{b}/demo_mcap/demo_mcap.mcap"))),
        tagged(b'm', &fixture(&format!("{b}/demo_mcap_zstd/demo_mcap_zstd.mcap"))),
        tagged(b'q', &fixture(&format!("{b}/demo_sqlite3/demo_sqlite3.db3"))),
        tagged(b'q', &fixture(&format!("{b}/demo_sqlite3_humble/demo_sqlite3_humble_0.db3"))),
        folder(&format!("{b}/demo_mcap/metadata.yaml"), &format!("{b}/demo_mcap/demo_mcap.mcap")),
        tagged(b'm', &fixture(&format!("{b}/out_of_order_stamps/out_of_order_stamps.mcap"))),
    ]
}

fn split_folder_case(b: &[u8]) -> Option<(&[u8], &[u8])> {
    let n = u32::from_le_bytes(b.get(1..5)?.try_into().ok()?) as usize;
    let meta = b.get(5..5usize.checked_add(n)?)?;
    Some((meta, &b[5 + n..]))
}

fn mutate_bag(rng: &mut ChaCha8Rng, b: &[u8], others: &[Vec<u8>]) -> Vec<u8> {
    use rand::Rng;
    if b[0] == b'M' {
        if let Some((meta, file)) = split_folder_case(b) {
            let (meta, file) = if rng.random_bool(0.5) {
                (mutate_text(rng, meta, &[], YAML_NESTING), file.to_vec())
            } else {
                (meta.to_vec(), mutate_bytes(rng, file, &[]))
            };
            let mut v = vec![b'M'];
            v.extend_from_slice(&(meta.len() as u32).to_le_bytes());
            v.extend_from_slice(&meta);
            v.extend_from_slice(&file);
            return v;
        }
    }
    let same: Vec<Vec<u8>> = others.iter().filter(|o| o[0] == b[0]).map(|o| o[1..].to_vec()).collect();
    tagged(b[0], &mutate_bytes(rng, &b[1..], &same))
}

/// Writes the case as a bag under target/fuzz/ and returns the path to open.
fn write_bag_case(b: &[u8]) -> Option<PathBuf> {
    let dir = work_dir("fuzz_bag_files").join("bag");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("bag work folder");
    let write = |name: &str, bytes: &[u8]| std::fs::write(dir.join(name), bytes).expect("write the bag case");
    match b.first()? {
        b'm' => {
            write("case.mcap", &b[1..]);
            Some(dir.join("case.mcap"))
        }
        b'q' => {
            write("case.db3", &b[1..]);
            Some(dir.join("case.db3"))
        }
        b'M' => {
            let (meta, file) = split_folder_case(b)?;
            // metadata.yaml names the file: keep the seed's name.
            write("metadata.yaml", meta);
            write("demo_mcap.mcap", file);
            Some(dir)
        }
        _ => None,
    }
}

fn check_bag(b: &[u8]) -> Outcome {
    let Some(path) = write_bag_case(b) else { return Outcome::Rejected("not a bag case".into()) };
    let opts = ReplayOptions {
        bag: path,
        out: None,
        tf_topic: "/tf".into(),
        tf_static_topic: "/tf_static".into(),
        joint_states_topic: None,
        distances_topic: "/link_distance_monitor/distances".into(),
        markers_topic: None,
        marker_max_distance: 0.3,
        threshold: 0.01,
        settings: MonitorSettings::default(),
    };
    struct Check(Option<String>);
    impl ReplayObserver for Check {
        fn update(&mut self, s: &Snapshot, _t: i64) {
            if self.0.is_none() {
                if let Outcome::Wrong(m) = check_snapshot("replay", s) {
                    self.0 = Some(m);
                }
            }
        }
    }
    let mut obs = Check(None);
    match replay(demo_scene(), &opts, &mut obs) {
        Ok(r) => match obs.0 {
            Some(m) => Outcome::Wrong(m),
            None if r.updates > r.messages => {
                Outcome::Wrong(format!("{} updates from {} messages", r.updates, r.messages))
            }
            None => Outcome::Accepted,
        },
        Err(e) => Outcome::Rejected(format!("replay: {e}")),
    }
}

#[test]
fn fuzz_bag_files() {
    fuzz_support::run("fuzz_bag_files", || Target {
        name: "fuzz_bag_files",
        seeds: bag_seeds(),
        mutate: Box::new(mutate_bag),
        check: Arc::new(check_bag),
        default_cases: 600,
    });
}

// ---------------------------------------------------------------- CDR payloads

/// A CDR case: one tag byte naming the topic, then the serialised message (encapsulation header
/// and payload), as the node's reader gets it.
const TAG_TF: u8 = b't';
const TAG_TF_STATIC: u8 = b's';
const TAG_JOINT_STATE: u8 = b'j';
const TAG_ROBOT_DESCRIPTION: u8 = b'r';
const TAG_CLOCK: u8 = b'c';
const TAG_QUERY: u8 = b'q';

/// The demo bag's first /tf_static and a few /tf messages (raw CDR, as recorded).
fn demo_bag_tf() -> &'static (Vec<u8>, Vec<Vec<u8>>) {
    static TF: OnceLock<(Vec<u8>, Vec<Vec<u8>>)> = OnceLock::new();
    TF.get_or_init(|| {
        let bag = Bag::open(repo().join("tests/fixtures/bags/demo_mcap")).expect("demo bag");
        let mut stat = None;
        let mut tf = Vec::new();
        for m in bag.messages(&TopicFilter::topics(["/tf", "/tf_static"])) {
            let m = m.expect("demo bag message");
            if m.topic == "/tf_static" && stat.is_none() {
                stat = Some(m.data);
            } else if m.topic == "/tf" && (tf.len() < 3 || m.index % 500 == 0) && tf.len() < 6 {
                tf.push(m.data);
            }
        }
        (stat.expect("a /tf_static message in the demo bag"), tf)
    })
}

fn first_stamp_ns(m: &TFMessage) -> i64 {
    m.transforms.first().map(|t| t.header.stamp.as_nanos()).unwrap_or(0)
}

/// A monitor of the demo scene with the bag's static transforms and its first /tf applied.
fn fed_monitor(input: PoseInput) -> (Monitor, i64) {
    let (stat, tf) = demo_bag_tf();
    let settings = MonitorSettings { input, ..MonitorSettings::default() };
    let mut m = Monitor::new(demo_scene(), settings);
    let s: TFMessage = cdr::decode(stat).expect("static tf");
    m.apply_tf(&s, true);
    let mut now = 0;
    if input == PoseInput::Tf {
        let t: TFMessage = cdr::decode(&tf[0]).expect("tf");
        now = first_stamp_ns(&t);
        m.apply_tf(&t, false);
    }
    (m, now)
}

fn joint_state_seed() -> JointState {
    let k = demo_scene().kinematics().expect("demo kinematics").clone();
    let names = k.joint_names().to_vec();
    let position = (0..names.len()).map(|i| 0.1 * i as f64).collect();
    JointState {
        header: Header { stamp: Time { sec: 100, nanosec: 5 }, frame_id: String::new() },
        name: names,
        position,
        ..Default::default()
    }
}

fn demo_urdf_as_published() -> String {
    std::fs::read_to_string(demo_urdf_path())
        .expect("demo URDF")
        .replace("filename=\"meshes/", "filename=\"package://demo_arm/meshes/")
}

fn pose(x: f64, y: f64, z: f64) -> Pose {
    Pose { position: Point { x, y, z }, orientation: Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 } }
}

fn cdr_seeds() -> Vec<Vec<u8>> {
    let (stat, tf) = demo_bag_tf();
    let mut v: Vec<Vec<u8>> = tf.iter().map(|m| tagged(TAG_TF, m)).collect();
    v.push(tagged(TAG_TF_STATIC, stat));
    v.push(tagged(TAG_JOINT_STATE, &cdr::encode(&joint_state_seed())));
    v.push(tagged(TAG_ROBOT_DESCRIPTION, &cdr::encode(&StringMsg { data: demo_urdf_as_published() })));
    v.push(tagged(TAG_CLOCK, &cdr::encode(&Clock { clock: Time { sec: 1_700_000_000, nanosec: 5 } })));
    let scene = demo_scene();
    let pair = &scene.pairs()[0];
    let (a, b) = (scene.body_name(pair.a).plain().to_string(), scene.body_name(pair.b).plain().to_string());
    let k = scene.kinematics().expect("demo kinematics");
    let links: Vec<String> = k.link_names().to_vec();
    let requests = [
        QueryDistancesRequest::default(),
        QueryDistancesRequest { pairs_a: vec![a.clone()], pairs_b: vec![b.clone()], ..Default::default() },
        QueryDistancesRequest {
            source: QueryDistancesRequest::SOURCE_LINK_POSES,
            link_poses: links.iter().enumerate().map(|(i, _)| pose(0.0, 0.0, 0.05 * i as f64)).collect(),
            link_names: links.clone(),
            ..Default::default()
        },
        QueryDistancesRequest {
            pairs_a: vec![a],
            pairs_b: vec![b],
            source: QueryDistancesRequest::SOURCE_JOINT_POSITIONS,
            joint_names: k.joint_names().to_vec(),
            joint_positions: vec![0.2; k.joint_names().len()],
            ..Default::default()
        },
    ];
    v.extend(requests.iter().map(|r| tagged(TAG_QUERY, &cdr::encode(r))));
    v
}

/// Byte mutations of the payload (length fields, floats, truncation), or, for a description,
/// hostile text in a well-formed String.
fn mutate_cdr(rng: &mut ChaCha8Rng, b: &[u8], others: &[Vec<u8>]) -> Vec<u8> {
    use rand::Rng;
    let (tag, body) = (b[0], &b[1..]);
    if tag == TAG_ROBOT_DESCRIPTION && rng.random_bool(0.5) {
        if let Ok(s) = cdr::decode::<StringMsg>(body) {
            let m = mutate_text(rng, s.data.as_bytes(), &[], XML_NESTING);
            return tagged(tag, &cdr::encode(&StringMsg { data: String::from_utf8_lossy(&m).into_owned() }));
        }
    }
    let same: Vec<Vec<u8>> = others.iter().filter(|o| o[0] == tag).map(|o| o[1..].to_vec()).collect();
    tagged(tag, &mutate_bytes(rng, body, &same))
}

fn decode<T: serde::de::DeserializeOwned>(b: &[u8]) -> Result<T, Outcome> {
    cdr::decode::<T>(b).map_err(|e| Outcome::Rejected(format!("CDR: {e}")))
}

fn check_cdr(b: &[u8]) -> Outcome {
    let Some(&tag) = b.first() else { return Outcome::Rejected("empty case".into()) };
    let body = &b[1..];
    let r: Result<Outcome, Outcome> = (|| {
        Ok(match tag {
            TAG_TF | TAG_TF_STATIC => {
                let msg: TFMessage = decode(body)?;
                let (mut m, now) = fed_monitor(PoseInput::Tf);
                let up = m.apply_tf(&msg, tag == TAG_TF_STATIC);
                let _ = up;
                let now = first_stamp_ns(&msg).max(now);
                let largest = msg
                    .transforms
                    .iter()
                    .map(|t| t.transform.translation)
                    .flat_map(|v| [v.x, v.y, v.z])
                    .fold(0.0f64, |a, v| a.max(v.abs()));
                with_note(
                    check_snapshot("/tf", &m.evaluate(now)),
                    &format!("largest translation in the message: {largest:e} m"),
                )
            }
            TAG_JOINT_STATE => {
                let msg: JointState = decode(body)?;
                let (mut m, _) = fed_monitor(PoseInput::JointStates);
                if let Err(e) = m.apply_joint_state(&msg) {
                    return Err(Outcome::Rejected(format!("joint state: {e}")));
                }
                check_snapshot("/joint_states", &m.evaluate(msg.header.stamp.as_nanos()))
            }
            TAG_ROBOT_DESCRIPTION => {
                let msg: StringMsg = decode(body)?;
                match Scene::load_urdf_xml(&msg.data, &demo_config_path(), &[]) {
                    Ok(scene) => scene_distances("/robot_description", scene),
                    Err(e) => Outcome::Rejected(format!("URDF: {e}")),
                }
            }
            TAG_CLOCK => {
                let msg: Clock = decode(body)?;
                let (mut m, _) = fed_monitor(PoseInput::Tf);
                check_snapshot("/clock", &m.evaluate(EvalTime::At(msg.clock.as_nanos())))
            }
            TAG_QUERY => {
                let req: QueryDistancesRequest = decode(body)?;
                let (m, now) = fed_monitor(PoseInput::Tf);
                let resp = query::answer(&m, &req, now);
                let largest = req
                    .link_poses
                    .iter()
                    .flat_map(|p| [p.position.x, p.position.y, p.position.z])
                    .fold(0.0f64, |a, v| a.max(v.abs()));
                let note = format!(
                    "largest link_poses coordinate in the request: {largest:e} m; joint positions {:?}",
                    req.joint_positions
                );
                if !resp.success {
                    if resp.message.trim().is_empty() {
                        Outcome::Wrong("a failed query without a message".into())
                    } else {
                        Outcome::Rejected(resp.message.chars().take(300).collect())
                    }
                } else {
                    for p in &resp.distances.pairs {
                        if p.has_distance() && !(p.distance.is_finite() && p.distance >= 0.0) {
                            return Ok(Outcome::Wrong(format!(
                                "the query answered a pair with a non-finite or negative distance\n{}/{}: distance {} status {}; {note}",
                                p.body_a, p.body_b, p.distance, p.status
                            )));
                        }
                    }
                    Outcome::Accepted
                }
            }
            _ => Outcome::Rejected(format!("unknown tag {tag}")),
        })
    })();
    r.unwrap_or_else(|o| o)
}

#[test]
fn fuzz_cdr_payloads() {
    fuzz_support::run("fuzz_cdr_payloads", || Target {
        name: "fuzz_cdr_payloads",
        seeds: cdr_seeds(),
        mutate: Box::new(mutate_cdr),
        check: Arc::new(check_cdr),
        default_cases: 2000,
    });
}
