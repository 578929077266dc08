//! The offline replay (`replay::run::replay`) on every pose fixture bag, checked against an
//! independent truth: the link poses Pinocchio computed when the bag was written
//! (`expected_poses.json`, from scripts/make_fixture_bags.py) and the exhaustive face-pair
//! oracle on the hulls placed at those poses. Neither our TF buffer nor our kinematics is used
//! to know where the links were.
//!
//! Then the output bag: read back with our `Bag` reader, with the `mcap` crate directly, and with
//! Python `rosbags` (typestore built from the schema text in the file), compared field by field
//! with the snapshots the replay computed.
//!
//! Tolerances (one place, [`TOL_ABS`], [`TOL_REL`]): distances and witness points within
//! 1e-9 m + 1e-12 * distance. The poses in the bag are Pinocchio's, composed along chains of at
//! most 9 joints (rounding ~1e-15 m per step at a lever arm under 1.5 m), and both QLDPA and the
//! oracle end in the same closed-form polygon distance, so the true discrepancy is ~1e-14 m;
//! 1e-9 m is the project's standard accuracy claim (tests/pipeline_monitor.rs), five orders of
//! magnitude below the 1 mm clearances these bags are built around, so a wrong face pair, a
//! wrong pose (e.g. a transform applied inverted or a stale tick) or a wrong witness point cannot
//! hide in it. The relative term only matters for distances above ~1 m.
//!
//! Needs the test Python (LDM_PYTHON or .venv/bin/python with rosbags and example-robot-data);
//! without it these tests FAIL with the set-up command.

#[allow(unused_imports)] // bag_support re-exports message structs these tests do not use
mod bag_support;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

use bag_support as sup;
use link_distance_monitor::bag::{cdr, Bag, TopicFilter};
use link_distance_monitor::geometry::{exhaustive_distance, BodyKind, ContactStatus, ConvexPolyhedron, DistanceResult};
use link_distance_monitor::msgs::{PairDistance, PairDistanceArray};
use link_distance_monitor::pipeline::{MonitorSettings, PairOutcome, Snapshot};
use link_distance_monitor::replay::run::{replay, ReplayObserver, ReplayOptions, ReplayReport};
use link_distance_monitor::scene::{BodyId, Scene};
use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};
use serde::Deserialize;
use serde_json::{json, Value};

const TOL_ABS: f64 = 1e-9;
const TOL_REL: f64 = 1e-12;

fn tol(d: f64) -> f64 {
    TOL_ABS + TOL_REL * d.abs()
}

// ---------------------------------------------------------------- fixtures

#[derive(Clone, Copy, Debug, PartialEq)]
enum Robot {
    Demo,
    Panda,
}

/// The venv's `cmeel.prefix/share` (holds example-robot-data).
fn erd_share() -> PathBuf {
    static SHARE: OnceLock<PathBuf> = OnceLock::new();
    SHARE
        .get_or_init(|| {
            let out = std::process::Command::new(sup::python())
                .args(["-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"])
                .output()
                .expect("run the test python");
            assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
            let share = PathBuf::from(String::from_utf8_lossy(&out.stdout).trim()).join("cmeel.prefix/share");
            assert!(
                share.join("example-robot-data").is_dir(),
                "{} has no example-robot-data: run `bash scripts/setup-python.sh`",
                share.display()
            );
            share
        })
        .clone()
}

fn scene(robot: Robot) -> Arc<Scene> {
    let s = match robot {
        Robot::Demo => Scene::load(
            Some(&sup::repo().join("robots/demo/demo_arm.urdf")),
            &sup::repo().join("config/demo_pairs.yaml"),
        ),
        Robot::Panda => {
            let share = erd_share();
            let urdf = share.join("example-robot-data/robots/panda_description/urdf/panda.urdf");
            Scene::load_with(Some(&urdf), &sup::fixture("panda_pairs.yaml"), &[share])
        }
    };
    Arc::new(s.unwrap_or_else(|e| panic!("{robot:?} scene: {e}")))
}

#[derive(Debug, Deserialize)]
struct FixtureFacts {
    robot: String,
    rate_hz: f64,
    duration_s: f64,
    start_ns: i64,
}

fn facts(name: &str) -> FixtureFacts {
    let p = sup::fixture(name).join("fixture.json");
    serde_json::from_str(&std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display())))
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

impl FixtureFacts {
    /// Ticks in the bag: one /tf and one /joint_states message each.
    fn ticks(&self) -> u64 {
        (self.duration_s * self.rate_hz).round() as u64 + 1
    }
}

#[derive(Debug, Deserialize)]
struct Expected {
    robot: String,
    root_link: String,
    links: Vec<String>,
    pose_layout: Vec<String>,
    close_approaches: Vec<CloseApproach>,
    samples: Vec<Sample>,
}

#[derive(Debug, Deserialize)]
struct CloseApproach {
    bodies: [String; 2],
    about_m: f64,
    within_m: f64,
    when_s: [f64; 2],
}

#[derive(Debug, Deserialize)]
struct Sample {
    tick: u64,
    log_time_ns: i64,
    dwell: bool,
    poses: Vec<[f64; 7]>,
}

fn expected(name: &str) -> Expected {
    let p = sup::fixture(name).join("expected_poses.json");
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| {
        panic!("{}: {e} (regenerate with `.venv/bin/python scripts/make_fixture_bags.py`)", p.display())
    });
    let e: Expected = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    assert_eq!(e.pose_layout, ["x", "y", "z", "qx", "qy", "qz", "qw"], "{}", p.display());
    assert!(e.samples.iter().all(|s| s.poses.len() == e.links.len()), "{}: a sample without every link", p.display());
    e
}

impl Sample {
    fn pose(&self, e: &Expected, link: &str) -> Option<Isometry3<f64>> {
        let i = e.links.iter().position(|l| l == link)?;
        let p = self.poses[i];
        let q = UnitQuaternion::from_quaternion(Quaternion::new(p[6], p[3], p[4], p[5]));
        Some(Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), q))
    }

    /// A body's pose at this sample, from the expected link poses only (obstacles in `world`
    /// sit in the root link frame, others follow their link).
    fn body_pose(&self, e: &Expected, scene: &Scene, id: BodyId) -> Isometry3<f64> {
        match id {
            BodyId::Link(i) => {
                let name = &scene.links()[i].name;
                self.pose(e, name).unwrap_or_else(|| panic!("expected_poses.json has no link {name:?}"))
            }
            BodyId::Obstacle(i) => {
                let o = &scene.obstacles()[i];
                if o.frame == "world" {
                    o.origin
                } else {
                    self.pose(e, &o.frame).unwrap_or_else(|| panic!("expected_poses.json has no frame {:?}", o.frame))
                        * o.origin
                }
            }
        }
    }

    fn key(&self, robot: &str) -> String {
        let bits: Vec<String> = self.poses.iter().flatten().map(|v| format!("{:x}", v.to_bits())).collect();
        format!("{robot}@{}:{}", self.log_time_ns, bits.join(","))
    }
}

/// The oracle's results for every pair at one sample. Bags of the same robot and rate share
/// ticks (same times, same Pinocchio poses, bit for bit): the oracle runs once per distinct
/// (robot, poses) — the key holds every pose bit, so a differing pose is recomputed.
fn oracle(e: &Expected, s: &Sample, scene: &Scene) -> Arc<Vec<DistanceResult>> {
    type Cache = Mutex<HashMap<String, Arc<OnceLock<Arc<Vec<DistanceResult>>>>>>;
    static CACHE: OnceLock<Cache> = OnceLock::new();
    let cell = CACHE.get_or_init(Default::default).lock().unwrap().entry(s.key(&e.robot)).or_default().clone();
    cell.get_or_init(|| {
        Arc::new(
            scene
                .pairs()
                .iter()
                .map(|p| {
                    exhaustive_distance(
                        scene.hull(p.a),
                        &s.body_pose(e, scene, p.a),
                        scene.hull(p.b),
                        &s.body_pose(e, scene, p.b),
                    )
                })
                .collect(),
        )
    })
    .clone()
}

// ---------------------------------------------------------------- geometry checks (brute force, test-local)

/// Distance from `p` (world) to the solid hull placed at `pose`, and the largest face height
/// (> 0 outside, 0 on the boundary, < 0 inside): every face polygon examined.
fn point_to_hull(hull: &ConvexPolyhedron, pose: &Isometry3<f64>, p: &Point3<f64>) -> (f64, f64) {
    assert_eq!(hull.kind(), BodyKind::Solid, "test helper handles solid hulls only");
    let q = pose.inverse_transform_point(p);
    let h = (0..hull.num_faces() as u32).map(|f| hull.plane(f).height(&q)).fold(f64::NEG_INFINITY, f64::max);
    if h <= 0.0 {
        return (0.0, h);
    }
    let mut best = f64::INFINITY;
    for f in 0..hull.num_faces() as u32 {
        let pl = hull.plane(f);
        let pts = hull.face_points(f);
        let y = q - pl.normal * pl.height(&q);
        let inside = (0..pts.len()).all(|i| {
            let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
            (b - a).cross(&(y - a)).dot(&pl.normal) >= 0.0
        });
        let d = if inside {
            pl.height(&q).abs()
        } else {
            (0..pts.len())
                .map(|i| {
                    let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
                    let ab = b - a;
                    let t = ((q - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
                    (q - (a + ab * t)).norm()
                })
                .fold(f64::INFINITY, f64::min)
        };
        best = best.min(d);
    }
    (best, h)
}

fn kind(s: ContactStatus) -> &'static str {
    match s {
        ContactStatus::ContainedAInB | ContactStatus::ContainedBInA => "contained",
        other => other.wire_name(),
    }
}

// ---------------------------------------------------------------- the replay

#[derive(Default)]
struct Capture(Vec<(i64, Snapshot)>);
impl ReplayObserver for Capture {
    fn update(&mut self, s: &Snapshot, t: i64) {
        self.0.push((t, s.clone()));
    }
}

fn options(bag: &Path, joint_states: bool, out: Option<PathBuf>, markers: bool) -> ReplayOptions {
    ReplayOptions {
        bag: bag.to_path_buf(),
        out,
        tf_topic: "/tf".into(),
        tf_static_topic: "/tf_static".into(),
        joint_states_topic: joint_states.then(|| "/joint_states".to_string()),
        distances_topic: "/link_distance_monitor/distances".into(),
        markers_topic: markers.then(|| "/link_distance_monitor/markers".to_string()),
        marker_max_distance: 0.3,
        threshold: 0.01,
        settings: MonitorSettings::default(),
    }
}

fn run(scene: &Arc<Scene>, opts: &ReplayOptions) -> (ReplayReport, Vec<(i64, Snapshot)>) {
    let mut cap = Capture::default();
    let report =
        replay(scene.clone(), opts, &mut cap).unwrap_or_else(|e| panic!("replay of {}: {e}", opts.bag.display()));
    (report, cap.0)
}

/// Replays fixture `name` (TF or joint-state input) and checks everything against Pinocchio's
/// poses and the exhaustive oracle.
fn check_fixture(name: &str, robot: Robot, joint_states: bool) {
    let mode = if joint_states { "joint states" } else { "TF" };
    let ctx = format!("{name} ({mode})");
    let facts = facts(name);
    let exp = expected(name);
    let scene = scene(robot);
    assert_eq!(facts.robot, scene.robot_name(), "{ctx}: fixture robot");
    assert_eq!(exp.robot, scene.robot_name(), "{ctx}: expected_poses robot");
    let (report, updates) = run(&scene, &options(&sup::fixture(name), joint_states, None, false));

    // One update per tick (the /tf_static message alone completes no pose set), in bag order.
    assert_eq!(report.updates, facts.ticks(), "{ctx}: updates = ticks of the bag; warnings: {:?}", report.warnings);
    assert_eq!(updates.len() as u64, report.updates, "{ctx}: observer saw every update");
    assert_eq!(report.summary.updates, report.updates, "{ctx}");
    assert!(report.warnings.is_empty(), "{ctx}: a clean bag gave warnings: {:?}", report.warnings);
    for (i, (t, snap)) in updates.iter().enumerate() {
        let tick_ns = facts.start_ns + (i as f64 * 1e9 / facts.rate_hz).round() as i64;
        assert_eq!(*t, tick_ns, "{ctx}: update {i} log time");
        assert_eq!(snap.stamp_ns, tick_ns, "{ctx}: update {i} stamp (header stamps = log times in these bags)");
        assert_eq!(snap.frame_id, exp.root_link, "{ctx}: results in the root link frame");
        assert_eq!(snap.pairs.len(), scene.pairs().len(), "{ctx}: every pair reported");
        for r in &snap.pairs {
            assert!(matches!(r.outcome, PairOutcome::Computed { .. }), "{ctx}: update {i}: {r:?}");
        }
    }

    // Every sampled tick, every pair, against the oracle at Pinocchio's poses.
    let by_time: HashMap<i64, Vec<usize>> = updates.iter().enumerate().fold(HashMap::new(), |mut m, (i, (t, _))| {
        m.entry(*t).or_default().push(i);
        m
    });
    let mut checked = 0usize;
    for s in &exp.samples {
        let idx = by_time
            .get(&s.log_time_ns)
            .unwrap_or_else(|| panic!("{ctx}: no update at tick {} ({} ns)", s.tick, s.log_time_ns));
        assert_eq!(idx.len(), 1, "{ctx}: {} updates at tick {} ({} ns)", idx.len(), s.tick, s.log_time_ns);
        let snap = &updates[idx[0]].1;
        let truth = oracle(&exp, s, &scene);
        for (r, o) in snap.pairs.iter().zip(truth.iter()) {
            let p = &scene.pairs()[r.pair];
            let what = format!(
                "{ctx} tick {} ({} ns{}) {} / {}",
                s.tick,
                s.log_time_ns,
                if s.dwell { ", dwell" } else { "" },
                r.body_a,
                r.body_b
            );
            let PairOutcome::Computed { result: x, .. } = &r.outcome else { panic!("{what}: {:?}", r.outcome) };
            assert!(x.is_exact(), "{what}: inexact exit {:?}", x.exit);
            assert!(o.is_exact(), "{what}: oracle inexact {:?}", o.exit);
            let t = tol(o.distance);
            assert!(
                (x.distance - o.distance).abs() <= t,
                "{what}: distance {:.15e} vs oracle {:.15e} (diff {:.3e} > {t:.1e})",
                x.distance,
                o.distance,
                x.distance - o.distance
            );
            assert_eq!(
                kind(x.status),
                kind(o.status),
                "{what}: status (distance {:e}, oracle {:e})",
                x.distance,
                o.distance
            );
            // Witness points: on their hulls at the expected poses, as far apart as the distance.
            let (pa, pb) = (s.body_pose(&exp, &scene, p.a), s.body_pose(&exp, &scene, p.b));
            let (da, ha) = point_to_hull(scene.hull(p.a), &pa, &x.point_a);
            let (db, hb) = point_to_hull(scene.hull(p.b), &pb, &x.point_b);
            assert!(da <= t && db <= t, "{what}: witness points off their hulls by {da:e} / {db:e} m");
            let gap = (x.point_b - x.point_a).norm();
            assert!((gap - x.distance).abs() <= t, "{what}: |pa - pb| = {gap:.15e} but distance {:.15e}", x.distance);
            if x.status == ContactStatus::Separated {
                assert!(
                    ha >= -t && hb >= -t,
                    "{what}: a witness point is inside its hull (face heights {ha:e}, {hb:e})"
                );
                let dir = (x.point_b - x.point_a) / gap;
                assert!((x.normal - dir).norm() <= 1e-6, "{what}: normal {:?} is not pa -> pb {:?}", x.normal, dir);
            }
            checked += 1;
        }
    }
    assert_eq!(checked, exp.samples.len() * scene.pairs().len(), "{ctx}");
    assert!(exp.samples.len() >= 9, "{ctx}: only {} samples", exp.samples.len());

    // The summary's minimum per pair is the minimum over all updates (first time it is reached).
    for (i, ps) in report.summary.pairs.iter().enumerate() {
        let mut best: Option<(f64, i64, Point3<f64>, Point3<f64>)> = None;
        for (t, snap) in &updates {
            let r = snap.pairs.iter().find(|r| r.pair == i).unwrap();
            if let Some(x) = r.result() {
                if best.is_none_or(|b| x.distance < b.0) {
                    best = Some((x.distance, *t, x.point_a, x.point_b));
                }
            }
        }
        assert_eq!(ps.min, best, "{ctx}: summary minimum of {} / {}", ps.body_a, ps.body_b);
        assert_eq!(ps.statuses.values().sum::<u64>(), report.updates, "{ctx}: {} / {} statuses", ps.body_a, ps.body_b);
    }

    // The close approaches the trajectory was designed for.
    let within = |s: f64, w: &[f64; 2]| s >= w[0] - 1e-9 && s <= w[1] + 1e-9;
    for c in &exp.close_approaches {
        let pair = report
            .summary
            .pairs
            .iter()
            .position(|p| {
                (p.body_a == c.bodies[0] && p.body_b == c.bodies[1])
                    || (p.body_a == c.bodies[1] && p.body_b == c.bodies[0])
            })
            .unwrap_or_else(|| panic!("{ctx}: no monitored pair {:?}", c.bodies));
        let ps = &report.summary.pairs[pair];
        let (d, t, _, _) = ps.min.unwrap_or_else(|| panic!("{ctx}: {:?} never computed", c.bodies));
        let at_s = (t - facts.start_ns) as f64 * 1e-9;
        assert!(
            (d - c.about_m).abs() <= c.within_m,
            "{ctx}: {:?} came to {d:.6} m, designed for {} ± {} m",
            c.bodies,
            c.about_m,
            c.within_m
        );
        assert!(
            within(at_s, &c.when_s),
            "{ctx}: {:?} closest at {at_s:.3} s, outside the dwell {:?}",
            c.bodies,
            c.when_s
        );
        // And the oracle agrees at the dwell's sampled ticks: the clearance is really there.
        let dwell: Vec<&Sample> =
            exp.samples.iter().filter(|s| within((s.log_time_ns - facts.start_ns) as f64 * 1e-9, &c.when_s)).collect();
        assert!(!dwell.is_empty(), "{ctx}: no sample inside the dwell {:?}", c.when_s);
        for s in dwell {
            let o = &oracle(&exp, s, &scene)[pair];
            assert!(
                (o.distance - c.about_m).abs() <= c.within_m,
                "{ctx}: oracle {:?} at tick {}: {:.6} m",
                c.bodies,
                s.tick,
                o.distance
            );
        }
    }
    if robot == Robot::Demo && facts.duration_s >= 16.0 {
        assert_eq!(exp.close_approaches.len(), 5, "{ctx}: demo close approaches in expected_poses.json");
    }
}

macro_rules! fixture_tests {
    ($($tf:ident, $js:ident: $name:literal, $robot:expr;)*) => {$(
        #[test]
        fn $tf() {
            check_fixture($name, $robot, false);
        }
        #[test]
        fn $js() {
            check_fixture($name, $robot, true);
        }
    )*};
}

fixture_tests! {
    demo_mcap_tf, demo_mcap_joint_states: "demo_mcap", Robot::Demo;
    demo_mcap_zstd_tf, demo_mcap_zstd_joint_states: "demo_mcap_zstd", Robot::Demo;
    demo_sqlite3_tf, demo_sqlite3_joint_states: "demo_sqlite3", Robot::Demo;
    demo_sqlite3_humble_tf, demo_sqlite3_humble_joint_states: "demo_sqlite3_humble", Robot::Demo;
    demo_sqlite3_zstd_file_tf, demo_sqlite3_zstd_file_joint_states: "demo_sqlite3_zstd_file", Robot::Demo;
    panda_mcap_tf, panda_mcap_joint_states: "panda_mcap", Robot::Panda;
    panda_mcap_zstd_tf, panda_mcap_zstd_joint_states: "panda_mcap_zstd", Robot::Panda;
    panda_sqlite3_tf, panda_sqlite3_joint_states: "panda_sqlite3", Robot::Panda;
    panda_sqlite3_zstd_message_tf, panda_sqlite3_zstd_message_joint_states: "panda_sqlite3_zstd_message", Robot::Panda;
}

#[test]
fn every_pose_fixture_has_expected_poses_and_is_tested() {
    // A new pose fixture without expected poses or without a test here fails.
    let tested = [
        "demo_mcap",
        "demo_mcap_zstd",
        "demo_sqlite3",
        "demo_sqlite3_humble",
        "demo_sqlite3_zstd_file",
        "panda_mcap",
        "panda_mcap_zstd",
        "panda_sqlite3",
        "panda_sqlite3_zstd_message",
    ];
    let mut found: Vec<String> = std::fs::read_dir(sup::repo().join("tests/fixtures/bags"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("expected_poses.json").is_file())
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    found.sort();
    assert_eq!(found, tested, "pose fixtures with expected_poses.json vs the ones tested here");
    for name in tested {
        let size = std::fs::metadata(sup::fixture(name).join("expected_poses.json")).unwrap().len();
        assert!(size < 300_000, "{name}/expected_poses.json is {size} bytes");
    }
}

// ---------------------------------------------------------------- the output bag

const DISTANCES: &str = "/link_distance_monitor/distances";
const MARKERS: &str = "/link_distance_monitor/markers";

/// A float as JSON that compares exactly: its bit pattern, or "nan" for any NaN.
fn fj(v: f64) -> Value {
    if v.is_nan() {
        json!("nan")
    } else {
        json!(v.to_bits())
    }
}

fn point_json(x: f64, y: f64, z: f64) -> Value {
    json!({"x": fj(x), "y": fj(y), "z": fj(z)})
}

/// Every field of the message, in .msg order and names (what the rosbags dump below produces).
fn msg_json(m: &PairDistanceArray) -> Value {
    json!({
        "header": {"stamp": {"sec": m.header.stamp.sec, "nanosec": m.header.stamp.nanosec}, "frame_id": m.header.frame_id},
        "pairs": m.pairs.iter().map(|p: &PairDistance| json!({
            "body_a": p.body_a, "body_b": p.body_b,
            "body_a_is_obstacle": p.body_a_is_obstacle, "body_b_is_obstacle": p.body_b_is_obstacle,
            "status": p.status, "a_inside_b": p.a_inside_b, "exact": p.exact, "exit": p.exit,
            "distance": fj(p.distance), "signed_distance": fj(p.signed_distance),
            "point_a": point_json(p.point_a.x, p.point_a.y, p.point_a.z),
            "point_b": point_json(p.point_b.x, p.point_b.y, p.point_b.z),
            "normal": point_json(p.normal.x, p.normal.y, p.normal.z),
            "approximation_error": fj(p.approximation_error), "pose_age": fj(p.pose_age),
            "polygon_distances": p.polygon_distances, "projections": p.projections,
            "swap_iterations": p.swap_iterations, "descent_steps": p.descent_steps,
            "warm_started": p.warm_started, "distance_lower_bound": fj(p.distance_lower_bound),
            "jacobian_status": p.jacobian_status,
            "jacobian": p.jacobian.iter().map(|x| fj(*x)).collect::<Vec<_>>(),
            "distance_rate": fj(p.distance_rate),
        })).collect::<Vec<_>>(),
        "closest_index": m.closest_index,
        "compute_time": fj(m.compute_time),
        "joint_names": m.joint_names,
        "joint_positions": m.joint_positions.iter().map(|x| fj(*x)).collect::<Vec<_>>(),
        "joint_velocities": m.joint_velocities.iter().map(|x| fj(*x)).collect::<Vec<_>>(),
    })
}

/// rosbags' view of the output bag: topics, schema text as rosbags parsed it, and every
/// distance message deserialized with a typestore built from the file's own schema text, dumped
/// generically (every dataclass field by name).
const ROSBAGS_DUMP: &str = r#"
import dataclasses, json, math, struct, sys
import numpy as np
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore, get_types_from_msg
def conv(v):
    if isinstance(v, np.ndarray):
        return [conv(x) for x in v.tolist()]
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, bool) or isinstance(v, int) or isinstance(v, str):
        return v
    if isinstance(v, float):
        return "nan" if math.isnan(v) else struct.unpack("<Q", struct.pack("<d", v))[0]
    if isinstance(v, (list, tuple)):
        return [conv(x) for x in v]
    if dataclasses.is_dataclass(v):  # fields() leaves out the constants (ClassVar) and __msgtype__
        # rosbags keeps a .msg's constants as upper-case dataclass fields: not message data.
        return {f.name: conv(getattr(v, f.name)) for f in dataclasses.fields(v)
                if f.name != "__msgtype__" and not f.name.isupper()}
    raise TypeError(f"unexpected {type(v)}")
out = {"topics": {}, "messages": []}
with Reader(sys.argv[1]) as r:
    ts = get_typestore(Stores.EMPTY)
    for c in r.connections:
        ts.register(get_types_from_msg(c.msgdef.data, c.msgtype))
        out["topics"][c.topic] = {"type": c.msgtype, "count": c.msgcount, "format": c.msgdef.format.name,
                                  "serialization_format": c.ext.serialization_format, "digest": c.digest}
    out["message_count"] = r.message_count
    for c in r.connections:
        out["topics"][c.topic]["rihs01"] = ts.hash_rihs01(c.msgtype)
    pd = ts.types["link_distance_monitor/msg/PairDistance"]
    out["constants"] = {f.name: getattr(pd, f.name) for f in dataclasses.fields(pd) if f.name.isupper()}
    for c, t, raw in r.messages():
        m = ts.deserialize_cdr(raw, c.msgtype)
        if c.topic == sys.argv[2]:
            out["messages"].append({"t": t, "type": m.__msgtype__, "msg": conv(m)})
        else:
            out.setdefault("other", {}).setdefault(c.topic, 0)
            out["other"][c.topic] += 1
print(json.dumps(out))
"#;

/// The first difference between two JSON trees, with its path (`pairs[3].point_a.x`).
fn first_diff(a: &Value, b: &Value, path: &str) -> Option<String> {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let (kx, ky): (Vec<_>, Vec<_>) = (x.keys().collect(), y.keys().collect());
            if kx != ky {
                return Some(format!("{path}: fields {kx:?} vs {ky:?}"));
            }
            x.iter().find_map(|(k, v)| first_diff(v, &y[k], &format!("{path}.{k}")))
        }
        (Value::Array(x), Value::Array(y)) => {
            if x.len() != y.len() {
                return Some(format!("{path}: {} vs {} elements", x.len(), y.len()));
            }
            x.iter().zip(y).enumerate().find_map(|(i, (u, v))| first_diff(u, v, &format!("{path}[{i}]")))
        }
        _ if a == b => None,
        _ => Some(format!("{path}: {a} vs {b}")),
    }
}

fn check_output_bag(name: &str, robot: Robot, joint_states: bool, markers: bool) {
    let ctx = format!("{name} output bag");
    let scene = scene(robot);
    let dir = sup::scratch(&format!("replay_out_{name}_{joint_states}"));
    let out = dir.join("distances_bag");
    let (report, updates) = run(&scene, &options(&sup::fixture(name), joint_states, Some(out.clone()), markers));
    let file = report.output_file.clone().unwrap_or_else(|| panic!("{ctx}: no output file reported"));
    assert_eq!(file, out.join("distances_bag_0.mcap"), "{ctx}");
    assert!(updates.len() > 10, "{ctx}: {} updates", updates.len());
    let expected: Vec<(i64, PairDistanceArray)> = updates.iter().map(|(t, s)| (*t, s.to_msg())).collect();
    let expected_json: Vec<Value> = expected.iter().map(|(_, m)| msg_json(m)).collect();

    // 1. Our reader.
    let bag = Bag::open(&out).unwrap_or_else(|e| panic!("{ctx}: {e}"));
    let t = bag.topic(DISTANCES).unwrap_or_else(|| panic!("{ctx}: no {DISTANCES}"));
    assert_eq!(t.type_name, "link_distance_monitor/msg/PairDistanceArray", "{ctx}");
    assert_eq!(t.message_count, Some(updates.len() as u64), "{ctx}: distance count in metadata");
    assert_eq!(bag.topic(MARKERS).is_some(), markers, "{ctx}: markers topic");
    let ours: Vec<_> = bag
        .messages(&TopicFilter::topics([DISTANCES]))
        .map(|m| m.unwrap_or_else(|e| panic!("{ctx}: {e}")))
        .map(|m| (m.log_time_ns, cdr::decode::<PairDistanceArray>(&m.data).unwrap_or_else(|e| panic!("{ctx}: {e}"))))
        .collect();
    assert_eq!(ours.len(), expected.len(), "{ctx}: our reader's message count");
    for (i, ((t, m), (te, me))) in ours.iter().zip(&expected).enumerate() {
        assert_eq!(t, te, "{ctx}: message {i} log time");
        // NaN != NaN, so compare the exact JSON form (bits, "nan").
        assert_eq!(msg_json(m), msg_json(me), "{ctx}: message {i} (our reader)");
    }
    // ... and the messages carry the snapshots' numbers (checked against the snapshots
    // themselves, not only against `to_msg()`).
    for (i, ((_, m), (_, snap))) in ours.iter().zip(&updates).enumerate() {
        assert_eq!(
            m.header.stamp.sec as i64 * 1_000_000_000 + m.header.stamp.nanosec as i64,
            snap.stamp_ns,
            "{ctx}: message {i} stamp"
        );
        assert_eq!(m.header.frame_id, snap.frame_id, "{ctx}: message {i} frame");
        assert_eq!(m.closest_index, snap.closest.map_or(-1, |c| c as i32), "{ctx}: message {i} closest_index");
        assert_eq!(m.pairs.len(), snap.pairs.len(), "{ctx}: message {i} pairs");
        for (p, r) in m.pairs.iter().zip(&snap.pairs) {
            let what = format!("{ctx}: message {i} {} / {}", r.body_a, r.body_b);
            let x = r.result().unwrap_or_else(|| panic!("{what}: not computed"));
            assert_eq!((p.body_a.as_str(), p.body_b.as_str()), (r.body_a.plain(), r.body_b.plain()), "{what}");
            let code = match kind(x.status) {
                "separated" => PairDistance::STATUS_SEPARATED,
                "touching" => PairDistance::STATUS_TOUCHING,
                "overlapping" => PairDistance::STATUS_OVERLAPPING,
                _ => PairDistance::STATUS_CONTAINED,
            };
            assert_eq!(p.status, code, "{what}: status");
            assert_eq!(p.exact, x.is_exact(), "{what}: exact");
            assert_eq!(p.distance.to_bits(), x.distance.to_bits(), "{what}: distance");
            assert_eq!(p.signed_distance.to_bits(), x.signed_distance.to_bits(), "{what}: signed distance");
            for (w, v) in [(&p.point_a, &x.point_a), (&p.point_b, &x.point_b)] {
                assert_eq!(
                    [w.x, w.y, w.z].map(f64::to_bits),
                    [v.x, v.y, v.z].map(f64::to_bits),
                    "{what}: witness point"
                );
            }
            assert_eq!(
                [p.normal.x, p.normal.y, p.normal.z].map(f64::to_bits),
                [x.normal.x, x.normal.y, x.normal.z].map(f64::to_bits),
                "{what}: normal"
            );
        }
    }
    if markers {
        let n = bag.messages(&TopicFilter::topics([MARKERS])).filter(|m| m.is_ok()).count();
        assert_eq!(n, updates.len(), "{ctx}: one marker array per update");
    }

    // 2. The mcap crate directly, on the file.
    let bytes = std::fs::read(&file).unwrap();
    let summary =
        mcap::Summary::read(&bytes).unwrap_or_else(|e| panic!("{ctx}: mcap summary: {e}")).expect("a summary section");
    let stats = summary.stats.as_ref().expect("statistics record");
    assert_eq!(stats.message_count, updates.len() as u64 * if markers { 2 } else { 1 }, "{ctx}: mcap statistics");
    let mut n = 0usize;
    for m in mcap::MessageStream::new(&bytes).unwrap_or_else(|e| panic!("{ctx}: mcap: {e}")) {
        let m = m.unwrap_or_else(|e| panic!("{ctx}: mcap message: {e}"));
        let schema =
            m.channel.schema.as_ref().unwrap_or_else(|| panic!("{ctx}: channel {} without schema", m.channel.topic));
        assert_eq!(schema.encoding, "ros2msg", "{ctx}: schema encoding");
        assert_eq!(m.channel.message_encoding, "cdr", "{ctx}: message encoding");
        assert!(
            m.channel.metadata.contains_key("offered_qos_profiles"),
            "{ctx}: channel metadata {:?}",
            m.channel.metadata
        );
        if m.channel.topic != DISTANCES {
            assert_eq!(m.channel.topic, MARKERS, "{ctx}: unexpected channel");
            assert_eq!(schema.name, "visualization_msgs/msg/MarkerArray", "{ctx}");
            continue;
        }
        assert_eq!(schema.name, "link_distance_monitor/msg/PairDistanceArray", "{ctx}: schema name");
        let text = std::str::from_utf8(&schema.data).expect("schema text is UTF-8");
        assert!(
            text.starts_with("# Minimum distances")
                && text.contains("PairDistance[] pairs")
                && text.contains("MSG: link_distance_monitor/PairDistance"),
            "{ctx}: schema text:\n{text}"
        );
        let (te, me) = &expected[n];
        assert_eq!(m.log_time, *te as u64, "{ctx}: mcap message {n} log time");
        let decoded: PairDistanceArray =
            cdr::decode(&m.data).unwrap_or_else(|e| panic!("{ctx}: mcap message {n}: {e}"));
        assert_eq!(msg_json(&decoded), expected_json[n], "{ctx}: mcap message {n}");
        let _ = me;
        n += 1;
    }
    assert_eq!(n, expected.len(), "{ctx}: distance messages seen by the mcap crate");

    // 3. rosbags (Python), typestore from the file's schema text.
    let theirs = sup::python_json(ROSBAGS_DUMP, &[&out, Path::new(DISTANCES)]);
    let topic = &theirs["topics"][DISTANCES];
    assert_eq!(topic["type"], "link_distance_monitor/msg/PairDistanceArray", "{ctx}: rosbags {theirs:.200}");
    assert_eq!(topic["count"], updates.len(), "{ctx}: rosbags count");
    assert_eq!(topic["format"], "MSG", "{ctx}");
    assert_eq!(topic["serialization_format"], "cdr", "{ctx}");
    // metadata.yaml's type hash, as rosbags computes it from the schema text in the file.
    for (name, t) in theirs["topics"].as_object().expect("topics") {
        assert!(t["rihs01"].as_str().is_some_and(|h| h.starts_with("RIHS01_")), "{ctx}: {name}: {t}");
        assert_eq!(t["digest"], t["rihs01"], "{ctx}: {name}: type_description_hash in metadata.yaml");
    }
    // The status constants as rosbags parsed them from the schema text.
    assert_eq!(
        theirs["constants"],
        json!({
            "STATUS_SEPARATED": PairDistance::STATUS_SEPARATED, "STATUS_TOUCHING": PairDistance::STATUS_TOUCHING,
            "STATUS_OVERLAPPING": PairDistance::STATUS_OVERLAPPING, "STATUS_CONTAINED": PairDistance::STATUS_CONTAINED,
            "STATUS_POSE_MISSING": PairDistance::STATUS_POSE_MISSING, "STATUS_POSE_STALE": PairDistance::STATUS_POSE_STALE,
            "STATUS_NOT_COMPUTED": PairDistance::STATUS_NOT_COMPUTED, "STATUS_FAR": PairDistance::STATUS_FAR,
            "JACOBIAN_NONE": PairDistance::JACOBIAN_NONE, "JACOBIAN_SMOOTH": PairDistance::JACOBIAN_SMOOTH,
            "JACOBIAN_FEATURE_SWITCH": PairDistance::JACOBIAN_FEATURE_SWITCH,
            "JACOBIAN_INEXACT": PairDistance::JACOBIAN_INEXACT, "JACOBIAN_UNAVAILABLE": PairDistance::JACOBIAN_UNAVAILABLE,
        }),
        "{ctx}: PairDistance constants in the schema"
    );
    if markers {
        assert_eq!(theirs["other"][MARKERS], updates.len(), "{ctx}: rosbags deserialized every marker array");
    }
    let msgs = theirs["messages"].as_array().unwrap();
    assert_eq!(msgs.len(), expected.len(), "{ctx}: rosbags message count");
    for (i, (m, (te, _))) in msgs.iter().zip(&expected).enumerate() {
        assert_eq!(m["t"].as_i64(), Some(*te), "{ctx}: rosbags message {i} time");
        assert_eq!(m["type"], "link_distance_monitor/msg/PairDistanceArray", "{ctx}: rosbags message {i} type");
        if let Some(d) = first_diff(&m["msg"], &expected_json[i], "") {
            panic!("{ctx}: message {i} at {te} ns, rosbags vs ours: {d}");
        }
    }
    // The content carries NaN-free computed numbers here; make sure the comparison saw real values.
    assert!(
        expected.iter().all(|(_, m)| m.pairs.iter().all(|p| p.distance.is_finite() && p.exit != "pose_missing")),
        "{ctx}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn output_bag_demo_tf_with_markers_reads_back_everywhere() {
    check_output_bag("demo_mcap_zstd", Robot::Demo, false, true);
}

#[test]
fn output_bag_panda_joint_states_reads_back_everywhere() {
    check_output_bag("panda_sqlite3", Robot::Panda, true, false);
}

/// NaN entries (pairs without a distance) survive the round trip: the frame_never_appears
/// fixture leaves 17 of the demo's pairs without a pose.
#[test]
fn output_bag_with_pose_missing_pairs_keeps_nan_and_statuses() {
    let scene = scene(Robot::Demo);
    let dir = sup::scratch("replay_out_nan");
    let out = dir.join("nan_bag");
    let (_, updates) = run(&scene, &options(&sup::fixture("frame_never_appears"), false, Some(out.clone()), false));
    let expected: Vec<Value> = updates.iter().map(|(_, s)| msg_json(&s.to_msg())).collect();
    let missing = updates[0].1.pairs.iter().filter(|r| matches!(r.outcome, PairOutcome::PoseMissing { .. })).count();
    assert!(missing > 0 && missing < scene.pairs().len(), "{missing} pairs pose-missing");
    let theirs = sup::python_json(ROSBAGS_DUMP, &[&out, Path::new(DISTANCES)]);
    let msgs = theirs["messages"].as_array().unwrap();
    assert_eq!(msgs.len(), expected.len());
    let mut nan_seen = 0;
    for (i, (m, e)) in msgs.iter().zip(&expected).enumerate() {
        if let Some(d) = first_diff(&m["msg"], e, "") {
            panic!("message {i}, rosbags vs ours: {d}");
        }
        nan_seen += m["msg"]["pairs"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|p| p["distance"] == "nan" && p["status"] == PairDistance::STATUS_POSE_MISSING)
            .count();
    }
    assert_eq!(nan_seen, missing * updates.len());
    let _ = std::fs::remove_dir_all(&dir);
}
