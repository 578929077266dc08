//! The node against a different DDS implementation: Eclipse Cyclone DDS (the DDS behind
//! rmw_cyclonedds) through the Python peer tests/peers/cyclone_peer.py.
//!
//! The peer publishes /tf_static (before the node starts: transient-local delivery to a late
//! joiner) and /tf for several joint configurations of the demo arm, and prints every
//! PairDistanceArray the node publishes. Every pair is checked against the exhaustive oracle on
//! the scene's hulls at poses this test composes itself from the URDF (its own joint
//! transforms, its own chain composition). Then faults over Cyclone: undecodable payloads under
//! TFMessage's type name, transforms the node must reject (NaN, zero quaternion), and poses that
//! stop (every pair that uses /tf must turn STATUS_POSE_STALE on the node's own timer).
//! Isolation: tests/dds_support (own network namespace, loopback only).

mod dds_support;

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::time::Duration;

use dds_support::*;
use link_distance_monitor::geometry::penetration::exhaustive_depth;
use link_distance_monitor::geometry::{exhaustive_distance, ContactStatus, ConvexPolyhedron, DistanceResult};
use link_distance_monitor::msgs::{PairDistance, PairDistanceArray};
use link_distance_monitor::scene::{BodyId, Scene};
use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use serde_json::{json, Value};

const URDF: &str = "robots/demo/demo_arm.urdf";
const CONFIG: &str = "config/demo_pairs.yaml";
const FIXED: &str = "base_link";
const MAX_POSE_AGE: f64 = 0.3;
const DISTANCES_TOPIC: &str = "rt/link_distance_monitor/distances";
/// Distances and lengths: relative to the pair's size (as tests/common does for the oracle).
const REL_TOL: f64 = 1e-9;
/// Joints published on /tf_static (fixed ones, like robot_state_publisher, plus the gripper,
/// held at one opening: a static transform that changes the results).
const STATIC_JOINTS: [&str; 3] = ["tool_joint", "j5", "j6"];
const GRIPPER_OPENING: f64 = 0.02;

// ---------------------------------------------------------------- the robot, independently

#[derive(Clone, Debug)]
struct JointDef {
    name: String,
    kind: urdf_rs::JointType,
    parent: String,
    child: String,
    origin: Isometry3<f64>,
    axis: Vector3<f64>,
    mimic: Option<(String, f64, f64)>,
}

fn read_joints() -> Vec<JointDef> {
    let robot = urdf_rs::read_file(repo().join(URDF)).expect("read the demo URDF");
    robot
        .joints
        .iter()
        .map(|j| {
            let (xyz, rpy) = (j.origin.xyz.0, j.origin.rpy.0);
            JointDef {
                name: j.name.clone(),
                kind: j.joint_type.clone(),
                parent: j.parent.link.clone(),
                child: j.child.link.clone(),
                // URDF rpy: fixed axes roll (x), pitch (y), yaw (z): R = Rz(y) Ry(p) Rx(r).
                origin: Isometry3::from_parts(
                    Translation3::new(xyz[0], xyz[1], xyz[2]),
                    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rpy[2])
                        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), rpy[1])
                        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), rpy[0]),
                ),
                axis: Vector3::from(j.axis.xyz.0),
                mimic: j
                    .mimic
                    .as_ref()
                    .map(|m| (m.joint.clone(), m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0))),
            }
        })
        .collect()
}

/// Child-in-parent transform of a joint at position `q`.
fn joint_transform(j: &JointDef, q: f64) -> Isometry3<f64> {
    use urdf_rs::JointType as T;
    let motion = match j.kind {
        T::Revolute | T::Continuous => Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Unit::new_normalize(j.axis), q),
        ),
        T::Prismatic => Isometry3::from_parts(Translation3::from(j.axis.normalize() * q), UnitQuaternion::identity()),
        T::Fixed => Isometry3::identity(),
        ref k => panic!("joint {} of kind {k:?} not handled by this test", j.name),
    };
    j.origin * motion
}

fn position(j: &JointDef, q: &BTreeMap<&str, f64>) -> f64 {
    match &j.mimic {
        Some((m, mul, off)) => mul * q[m.as_str()] + off,
        None => q.get(j.name.as_str()).copied().unwrap_or(0.0),
    }
}

/// One configuration: the transforms to publish and the link poses they imply.
struct Config {
    label: String,
    /// child frame → (parent, child-in-parent), /tf only.
    dynamic: Vec<(String, String, Isometry3<f64>)>,
    /// Link poses in the fixed frame, composed here from all transforms (static + dynamic).
    poses: HashMap<String, Isometry3<f64>>,
    /// The arm joints' positions it was made from (others 0).
    q: Vec<(&'static str, f64)>,
}

fn configuration(label: &str, joints: &[JointDef], q: &[(&'static str, f64)]) -> Config {
    let mut qm: BTreeMap<&str, f64> = q.iter().copied().collect();
    qm.insert("j5", GRIPPER_OPENING);
    let mut edges: HashMap<String, (String, Isometry3<f64>)> = HashMap::new();
    let mut dynamic = Vec::new();
    for j in joints {
        let t = joint_transform(j, position(j, &qm));
        edges.insert(j.child.clone(), (j.parent.clone(), t));
        if !STATIC_JOINTS.contains(&j.name.as_str()) {
            dynamic.push((j.parent.clone(), j.child.clone(), t));
        }
    }
    let mut poses = HashMap::new();
    for child in edges.keys() {
        let (mut frame, mut pose) = (child.clone(), Isometry3::identity());
        while frame != FIXED {
            let (parent, t) = &edges[&frame];
            pose = t * pose;
            frame = parent.clone();
        }
        poses.insert(child.clone(), pose);
    }
    poses.insert(FIXED.to_string(), Isometry3::identity());
    Config { label: label.to_string(), dynamic, poses, q: q.to_vec() }
}

fn static_transforms(joints: &[JointDef]) -> Vec<(String, String, Isometry3<f64>)> {
    let q: BTreeMap<&str, f64> = [("j5", GRIPPER_OPENING)].into_iter().collect();
    joints
        .iter()
        .filter(|j| STATIC_JOINTS.contains(&j.name.as_str()))
        .map(|j| (j.parent.clone(), j.child.clone(), joint_transform(j, position(j, &q))))
        .collect()
}

/// Links whose pose depends on a /tf (dynamic) transform.
fn dynamic_links(joints: &[JointDef]) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut changed = true;
    while changed {
        changed = false;
        for j in joints {
            let dynamic = !STATIC_JOINTS.contains(&j.name.as_str()) || out.contains(&j.parent);
            if dynamic && out.insert(j.child.clone()) {
                changed = true;
            }
        }
    }
    out
}

fn tf_sample(transforms: &[(String, String, Isometry3<f64>)]) -> Value {
    json!({"transforms": transforms.iter().map(|(parent, child, t)| {
        let q = t.rotation;
        json!({"stamp": "now", "parent": parent, "child": child,
               "xyz": [t.translation.x, t.translation.y, t.translation.z],
               "quaternion": [q.i, q.j, q.k, q.w]})
    }).collect::<Vec<_>>()})
}

/// The stamp (ns) the peer gave a published TF sample (all its transforms share it).
fn published_stamp(sent: &Value) -> i64 {
    let stamps: BTreeSet<i64> = sent["transforms"]
        .as_array()
        .expect("transforms")
        .iter()
        .map(|t| {
            let s = &t["header"]["stamp"];
            s["sec"].as_i64().unwrap() * 1_000_000_000 + s["nanosec"].as_i64().unwrap()
        })
        .collect();
    assert_eq!(stamps.len(), 1, "one stamp per published TF sample: {sent}");
    *stamps.iter().next().unwrap()
}

// ---------------------------------------------------------------- expectations

struct Expected {
    scene: Scene,
    dynamic: BTreeSet<String>,
    joints: Vec<JointDef>,
}

impl Expected {
    fn body(&self, id: BodyId) -> (String, bool) {
        match id {
            BodyId::Link(i) => (self.scene.links()[i].name.clone(), false),
            BodyId::Obstacle(i) => (self.scene.obstacles()[i].name.clone(), true),
        }
    }

    /// World pose of a body at the configuration's link poses (obstacles in `world`: the root
    /// link's frame, which is the fixed frame here).
    fn pose(&self, id: BodyId, cfg: &Config) -> Isometry3<f64> {
        match id {
            BodyId::Link(i) => cfg.poses[&self.scene.links()[i].name],
            BodyId::Obstacle(i) => {
                let o = &self.scene.obstacles()[i];
                let frame = if o.frame == "world" { Isometry3::identity() } else { cfg.poses[&o.frame] };
                frame * o.origin
            }
        }
    }

    fn uses_tf(&self, id: BodyId) -> bool {
        match id {
            BodyId::Link(i) => self.dynamic.contains(&self.scene.links()[i].name),
            BodyId::Obstacle(i) => self.dynamic.contains(&self.scene.obstacles()[i].frame),
        }
    }

    /// The scene's pair of bodies named `a`, `b` (in this order).
    fn pair_index(&self, p: &PairDistance) -> usize {
        let found: Vec<usize> = (0..self.scene.pairs().len())
            .filter(|&i| {
                let sp = &self.scene.pairs()[i];
                self.body(sp.a) == (p.body_a.clone(), p.body_a_is_obstacle)
                    && self.body(sp.b) == (p.body_b.clone(), p.body_b_is_obstacle)
            })
            .collect();
        assert_eq!(
            found.len(),
            1,
            "pair {} / {} (obstacle flags {} {}) is not one monitored pair of the scene",
            p.body_a,
            p.body_b,
            p.body_a_is_obstacle,
            p.body_b_is_obstacle
        );
        found[0]
    }

    fn oracle(&self, pair: usize, cfg: &Config) -> (DistanceResult, [&ConvexPolyhedron; 2], [Isometry3<f64>; 2], f64) {
        let sp = &self.scene.pairs()[pair];
        let (a, b) = (self.scene.hull(sp.a), self.scene.hull(sp.b));
        let (pa, pb) = (self.pose(sp.a, cfg), self.pose(sp.b, cfg));
        let scale = a.size().max(b.size()).max(a.magnitude()).max(b.magnitude())
            + pa.translation.vector.norm()
            + pb.translation.vector.norm();
        (exhaustive_distance(a, &pa, b, &pb), [a, b], [pa, pb], scale)
    }
}

fn status_code(s: ContactStatus) -> u8 {
    match s {
        ContactStatus::Separated => PairDistance::STATUS_SEPARATED,
        ContactStatus::Touching => PairDistance::STATUS_TOUCHING,
        ContactStatus::Overlapping => PairDistance::STATUS_OVERLAPPING,
        ContactStatus::ContainedAInB | ContactStatus::ContainedBInA => PairDistance::STATUS_CONTAINED,
    }
}

fn p3(p: &link_distance_monitor::msgs::Point) -> Point3<f64> {
    Point3::new(p.x, p.y, p.z)
}

/// Checks a computed pair against the oracle at `cfg`.
/// The node's gradient row (publish_jacobians) against central differences of the oracle's
/// signed distance in each arm joint, the configurations made by this test's own kinematics.
/// Rows where the one-sided differences disagree (a feature switch within ±h) are not compared.
/// Returns the entries compared.
fn check_row(exp: &Expected, p: &PairDistance, pair: usize, cfg: &Config, ctx: &str) -> usize {
    const H: f64 = 1e-6;
    assert_eq!(p.jacobian.len(), 5, "{ctx}: one entry per independent joint j1..j5\n{p:?}");
    assert!(p.distance_rate.is_nan(), "{ctx}: no /joint_states velocities, yet a rate {}", p.distance_rate);
    if p.jacobian_status != PairDistance::JACOBIAN_SMOOTH {
        assert_eq!(p.jacobian_status, PairDistance::JACOBIAN_FEATURE_SWITCH, "{ctx}: row status\n{p:?}");
        return 0;
    }
    let signed = |c: &Config| {
        let (o, hulls, poses, _) = exp.oracle(pair, c);
        if o.status.penetrates() {
            -exhaustive_depth(hulls[0], &poses[0], hulls[1], &poses[1]).0
        } else {
            o.distance
        }
    };
    let mut compared = 0;
    for (j, name) in ["j1", "j2", "j3", "j4"].into_iter().enumerate() {
        let at = |h: f64| {
            let mut q: BTreeMap<&'static str, f64> = cfg.q.iter().copied().collect();
            *q.entry(name).or_insert(0.0) += h;
            signed(&configuration("fd", &exp.joints, &q.into_iter().collect::<Vec<_>>()))
        };
        let (up, mid, down) = (at(H), at(0.0), at(-H));
        let (fwd, bwd) = ((up - mid) / H, (mid - down) / H);
        let row = p.jacobian[j];
        if (fwd - bwd).abs() > 1e-3 * (1.0 + row.abs()) {
            continue;
        }
        let fd = (up - down) / (2.0 * H);
        assert!(
            (fd - row).abs() <= 2e-5 * (1.0 + row.abs()),
            "{ctx}: d signed_distance / d {name} = {row} in the message, {fd} by central differences of the oracle\n{p:?}"
        );
        compared += 1;
    }
    compared
}

fn check_computed(exp: &Expected, p: &PairDistance, pair: usize, cfg: &Config, ctx: &str) {
    let (oracle, hulls, poses, scale) = exp.oracle(pair, cfg);
    let tol = REL_TOL * scale;
    let ctx = format!("{ctx}, config {}, pair {} / {}", cfg.label, p.body_a, p.body_b);
    assert_eq!(
        p.status,
        status_code(oracle.status),
        "{ctx}: status (oracle {:?}, distance {:e})\n{p:?}",
        oracle.status,
        oracle.distance
    );
    assert_eq!(p.a_inside_b, oracle.status == ContactStatus::ContainedAInB, "{ctx}: a_inside_b\n{p:?}");
    assert!(
        (p.distance - oracle.distance).abs() <= tol,
        "{ctx}: distance {:e} vs oracle {:e} (tol {tol:e})\n{p:?}",
        p.distance,
        oracle.distance
    );
    assert!(p.exact, "{ctx}: not flagged exact (exit {:?})", p.exit);
    assert!(!p.exit.is_empty(), "{ctx}: empty exit");
    let sp = &exp.scene.pairs()[pair];
    let want_err = exp.scene.approximation_error(sp.a) + exp.scene.approximation_error(sp.b);
    assert!(
        (p.approximation_error - want_err).abs() <= 1e-12,
        "{ctx}: approximation_error {} vs {want_err}",
        p.approximation_error
    );
    let dynamic = exp.uses_tf(sp.a) || exp.uses_tf(sp.b);
    if dynamic {
        assert!(
            p.pose_age >= 0.0 && p.pose_age <= MAX_POSE_AGE,
            "{ctx}: pose_age {} outside [0, max_pose_age]",
            p.pose_age
        );
    } else {
        assert_eq!(p.pose_age, 0.0, "{ctx}: pose_age of a pair that uses only static transforms");
    }
    // Witness points: on (or, in contact, inside) their hulls, as far apart as reported.
    let (wa, wb) = (p3(&p.point_a), p3(&p.point_b));
    let ha = hulls[0].max_face_height(&poses[0].inverse_transform_point(&wa));
    let hb = hulls[1].max_face_height(&poses[1].inverse_transform_point(&wb));
    assert!(
        ha <= tol && hb <= tol,
        "{ctx}: witness points not in their hulls (heights {ha:e}, {hb:e}, tol {tol:e})\n{p:?}"
    );
    let gap = (wb - wa).norm();
    // Every computed status: a unit normal and point_b - point_a = signed_distance · normal.
    let n = Vector3::new(p.normal.x, p.normal.y, p.normal.z);
    assert!((n.norm() - 1.0).abs() <= 1e-9, "{ctx}: normal not unit: {n:?}\n{p:?}");
    assert!(
        ((wb - wa) - p.signed_distance * n).norm() <= tol,
        "{ctx}: point_b - point_a is not signed_distance · normal\n{p:?}"
    );
    if oracle.status.penetrates() {
        // The depth against the exhaustive depth oracle (every face normal and edge pair).
        let (depth, _) = exhaustive_depth(hulls[0], &poses[0], hulls[1], &poses[1]);
        assert!(
            (p.signed_distance + depth).abs() <= tol,
            "{ctx}: signed distance {:e} vs oracle depth {depth:e} (tol {tol:e})\n{p:?}",
            p.signed_distance
        );
        assert!(ha >= -tol && hb >= -tol, "{ctx}: deepest points not on the hull boundaries ({ha:e}, {hb:e})\n{p:?}");
    } else {
        assert_eq!(p.signed_distance.to_bits(), p.distance.to_bits(), "{ctx}: signed distance of a pair apart\n{p:?}");
    }
    match oracle.status {
        ContactStatus::Separated => {
            assert!(
                ha >= -tol && hb >= -tol,
                "{ctx}: witness points not on the hull boundaries ({ha:e}, {hb:e})\n{p:?}"
            );
            assert!(
                (gap - p.distance).abs() <= tol,
                "{ctx}: |point_b - point_a| = {gap:e} but distance {:e}",
                p.distance
            );
            let n = Vector3::new(p.normal.x, p.normal.y, p.normal.z);
            assert!((n.norm() - 1.0).abs() <= 1e-9, "{ctx}: normal not unit: {n:?}");
            assert!((n - (wb - wa) / gap).norm() <= 1e-6, "{ctx}: normal {n:?} not along point_b - point_a");
        }
        ContactStatus::Overlapping => {
            assert_eq!(p.distance, 0.0, "{ctx}: overlapping with distance {}", p.distance);
            // The deepest points: as far apart as the depth (on the boundaries, checked above).
            assert!((gap + p.signed_distance).abs() <= tol, "{ctx}: deepest points {gap:e} apart\n{p:?}");
        }
        ContactStatus::ContainedAInB | ContactStatus::ContainedBInA => {
            assert_eq!(p.distance, 0.0, "{ctx}: contained with distance {}", p.distance)
        }
        ContactStatus::Touching => {
            assert!(gap <= tol.max(p.distance + tol), "{ctx}: touching with witness gap {gap:e}")
        }
    }
}

fn check_not_computed(p: &PairDistance, ctx: &str) {
    assert!(
        p.distance.is_nan()
            && p.signed_distance.is_nan()
            && p.point_a.x.is_nan()
            && p.point_b.z.is_nan()
            && p.normal.y.is_nan(),
        "{ctx}: pair {} / {} without a distance (status {}) must carry NaN distances, points and normal\n{p:?}",
        p.body_a,
        p.body_b,
        p.status
    );
}

/// What the checks of the received messages found.
#[derive(Default, Debug)]
struct Tally {
    checked_computed: usize,
    /// Gradient-row entries compared with central differences of the oracle.
    rows_compared: usize,
    configs_seen: BTreeSet<usize>,
    stale_messages: usize,
}

/// Checks one message. `configs[k]` was published with stamp `stamps[k]`; `seen_config` says
/// whether a message of a configuration was already seen (before that, dynamic pairs may be
/// POSE_MISSING).
fn check_message(
    exp: &Expected,
    m: &PairDistanceArray,
    configs: &[Config],
    stamps: &[i64],
    tally: &mut Tally,
    ctx: &str,
) {
    assert_eq!(m.header.frame_id, FIXED, "{ctx}: header.frame_id");
    // publish_jacobians: the joints of the rows, and the positions read off /tf (continuous j4
    // in (-π, π]; the gripper j5 from /tf_static).
    assert_eq!(m.joint_names, ["j1", "j2", "j3", "j4", "j5"], "{ctx}: joint_names");
    assert!(m.joint_velocities.is_empty(), "{ctx}: no velocities without /joint_states");
    let stamp_k = {
        let stamp = m.header.stamp.sec as i64 * 1_000_000_000 + m.header.stamp.nanosec as i64;
        stamps.iter().position(|&s| s == stamp)
    };
    if let Some(k) = stamp_k {
        for (i, name) in ["j1", "j2", "j3", "j4"].into_iter().enumerate() {
            let q = configs[k].q.iter().find(|(n, _)| *n == name).map_or(0.0, |x| x.1);
            let q = if q > std::f64::consts::PI { q - std::f64::consts::TAU } else { q };
            assert!(
                (m.joint_positions[i] - q).abs() < 1e-9,
                "{ctx}: joint_positions[{name}] = {} read off /tf, configuration {} has {q}",
                m.joint_positions[i],
                configs[k].label
            );
        }
        assert!((m.joint_positions[4] - GRIPPER_OPENING).abs() < 1e-12, "{ctx}: gripper {:?}", m.joint_positions);
    }
    assert_eq!(m.pairs.len(), exp.scene.pairs().len(), "{ctx}: number of pairs");
    let indices: BTreeSet<usize> = m.pairs.iter().map(|p| exp.pair_index(p)).collect();
    assert_eq!(indices.len(), m.pairs.len(), "{ctx}: a pair appears twice");
    let stamp = m.header.stamp.sec as i64 * 1_000_000_000 + m.header.stamp.nanosec as i64;
    let k = stamps.iter().position(|&s| s == stamp);
    let static_cfg = &configs[0]; // pairs that use no /tf transform are the same in every configuration
    let mut stale_here = 0;
    for p in &m.pairs {
        let pair = exp.pair_index(p);
        let sp = &exp.scene.pairs()[pair];
        let dynamic = exp.uses_tf(sp.a) || exp.uses_tf(sp.b);
        if !dynamic {
            assert!(
                p.has_distance(),
                "{ctx}: pair {} / {} uses only /tf_static and the URDF, yet status {}",
                p.body_a,
                p.body_b,
                p.status
            );
            check_computed(exp, p, pair, static_cfg, ctx);
            tally.rows_compared += check_row(exp, p, pair, static_cfg, ctx);
            tally.checked_computed += 1;
            continue;
        }
        match p.status {
            s if s <= PairDistance::STATUS_CONTAINED => {
                let k = k.unwrap_or_else(|| {
                    panic!("{ctx}: pair {} / {} has a distance but the header stamp {stamp} is the stamp of no configuration published", p.body_a, p.body_b)
                });
                check_computed(exp, p, pair, &configs[k], ctx);
                tally.rows_compared += check_row(exp, p, pair, &configs[k], ctx);
                tally.checked_computed += 1;
            }
            PairDistance::STATUS_POSE_STALE => {
                assert!(
                    p.pose_age > MAX_POSE_AGE,
                    "{ctx}: pair {} / {} stale with pose_age {} <= max_pose_age",
                    p.body_a,
                    p.body_b,
                    p.pose_age
                );
                assert_eq!(p.exit, "pose_stale", "{ctx}: exit of a stale pair");
                check_not_computed(p, ctx);
                stale_here += 1;
            }
            PairDistance::STATUS_POSE_MISSING => {
                assert!(
                    tally.configs_seen.is_empty(),
                    "{ctx}: pair {} / {} POSE_MISSING after the configurations arrived\n{p:?}",
                    p.body_a,
                    p.body_b
                );
                check_not_computed(p, ctx);
            }
            s => panic!("{ctx}: pair {} / {}: unexpected status {s}\n{p:?}", p.body_a, p.body_b),
        }
    }
    if let Some(k) = k {
        if stale_here == 0 {
            tally.configs_seen.insert(k);
        } else {
            tally.stale_messages += 1;
        }
    }
    // closest_index: the smallest computed signed distance (the deepest overlap, if any).
    let computed: Vec<(usize, f64)> =
        m.pairs.iter().enumerate().filter(|(_, p)| p.has_distance()).map(|(i, p)| (i, p.signed_distance)).collect();
    if computed.is_empty() {
        assert_eq!(m.closest_index, -1, "{ctx}: closest_index with no computed pair");
    } else {
        let min = computed.iter().map(|c| c.1).fold(f64::INFINITY, f64::min);
        assert!(
            m.closest_index >= 0 && (m.closest_index as usize) < m.pairs.len(),
            "{ctx}: closest_index {} out of range",
            m.closest_index
        );
        let c = &m.pairs[m.closest_index as usize];
        assert!(
            c.has_distance() && c.signed_distance == min,
            "{ctx}: closest_index {} has signed distance {} but the smallest is {min}",
            m.closest_index,
            c.signed_distance
        );
    }
}

fn distances_of(peer: &mut CyclonePeer, from: usize) -> Vec<PairDistanceArray> {
    peer.samples()[from..].iter().map(|s| pair_distance_array_from_json(&s["data"])).collect()
}

fn stamp_seen(peer: &mut CyclonePeer, stamp: i64) -> bool {
    peer.samples().iter().any(|s| {
        let st = &s["data"]["header"]["stamp"];
        st["sec"].as_i64().unwrap_or(0) * 1_000_000_000 + st["nanosec"].as_i64().unwrap_or(0) == stamp
            && s["data"]["pairs"]
                .as_array()
                .is_some_and(|ps| ps.iter().all(|p| p["status"].as_u64().is_some_and(|x| x <= 3)))
    })
}

#[test]
fn node_with_cyclone_peer_matches_oracle_and_survives_faults() {
    let Some(_iso) = isolated("node_with_cyclone_peer_matches_oracle_and_survives_faults") else { return };
    let joints = read_joints();
    let scene = Scene::load(Some(&repo().join(URDF)), &repo().join(CONFIG)).expect("load the demo scene");
    let exp = Expected { dynamic: dynamic_links(&joints), scene, joints: joints.clone() };
    assert!(exp.scene.pairs().len() >= 10, "the demo monitors {} pairs", exp.scene.pairs().len());
    assert!(
        exp.scene.pairs().iter().any(|p| !exp.uses_tf(p.a) && !exp.uses_tf(p.b)),
        "the demo has a pair that uses no /tf"
    );

    let configs = vec![
        configuration("zero", &joints, &[]),
        configuration("reach_ball", &joints, &[("j1", 0.6), ("j2", 1.1), ("j3", 0.9), ("j4", 0.3)]),
        configuration("toward_post", &joints, &[("j1", -2.3), ("j2", -0.7), ("j3", -1.2), ("j4", 2.0)]),
        configuration("into_table", &joints, &[("j1", 0.2), ("j2", 1.7), ("j3", 1.6), ("j4", -1.0)]),
        configuration("folded", &joints, &[("j1", 2.8), ("j2", -1.9), ("j3", 2.5), ("j4", 5.0)]),
    ];
    // The configurations exercise more than one status, and no pair is at a tie between them.
    let mut statuses = BTreeSet::new();
    for c in &configs {
        for i in 0..exp.scene.pairs().len() {
            let (o, _, _, scale) = exp.oracle(i, c);
            assert!(
                o.status != ContactStatus::Touching && (o.distance == 0.0 || o.distance > 1e-6 * scale),
                "config {}: pair {i} is at contact",
                c.label
            );
            statuses.insert(status_code(o.status));
        }
    }
    assert!(
        statuses.contains(&PairDistance::STATUS_SEPARATED) && statuses.len() >= 2,
        "statuses of the configurations: {statuses:?}"
    );

    let mut peer = CyclonePeer::spawn(&[
        "--pub",
        "tf=rt/tf",
        "--pub",
        "tf_static=rt/tf_static",
        "--pub",
        "garbage_tf=rt/tf",
        "--sub",
        &format!("distances={DISTANCES_TOPIC}"),
    ]);
    // Latched before the node exists: it must get it from the transient-local writer.
    peer.publish("tf_static", vec![tf_sample(&static_transforms(&joints))], Duration::ZERO);

    let mut node = NodeProcess::spawn_with_env(
        &[
            "node",
            "--ros-args",
            "-p",
            &format!("urdf_file:={URDF}"),
            "-p",
            &format!("config_file:={CONFIG}"),
            "-p",
            &format!("max_pose_age:={MAX_POSE_AGE}"),
            "-p",
            &format!("fixed_frame:={FIXED}"),
            "-p",
            "publish_jacobians:=true",
        ],
        &[("RMW_IMPLEMENTATION", "rmw_cyclonedds_cpp")],
    );
    node.wait_ready(Duration::from_secs(120));
    let match_timeout = Duration::from_secs(20);
    peer.wait_matched("tf", "pub", 1, match_timeout);
    peer.wait_matched("tf_static", "pub", 1, match_timeout);
    peer.wait_matched("garbage_tf", "pub", 1, match_timeout);
    peer.wait_matched("distances", "sub", 1, match_timeout);

    // ---- configurations
    let period = Duration::from_millis(150);
    let sent = peer.publish("tf", configs.iter().map(|c| tf_sample(&c.dynamic)).collect(), period);
    let mut stamps: Vec<i64> = sent.iter().map(published_stamp).collect();
    for (k, &s) in stamps.clone().iter().enumerate() {
        let what = format!(
            "a distances message with every pair computed, stamped as configuration {} ({s})",
            configs[k].label
        );
        wait_for(Duration::from_secs(10), &what, || stamp_seen(&mut peer, s).then_some(()));
    }
    let mut tally = Tally::default();
    let received = distances_of(&mut peer, 0);
    for (i, m) in received.iter().enumerate() {
        check_message(&exp, m, &configs, &stamps, &mut tally, &format!("message {i}"));
    }
    assert_eq!(tally.configs_seen.len(), configs.len(), "configurations answered: {:?}", tally.configs_seen);
    node.assert_running("after the configurations");

    // ---- undecodable payloads under TFMessage's type name
    let garbage = [
        format!("ffffffff{}", "ab".repeat(60)), // 2^32-1 transforms in 60 bytes
        format!("01000000{}", "ff".repeat(60)), // one transform whose frame_id length is 2^32-1
        // one transform, stamp, frame_id of 4 bytes that are not UTF-8
        "01000000010000000200000005000000fffe80c100".to_string(),
    ];
    peer.publish("garbage_tf", garbage.iter().map(|h| json!({"hex": h})).collect(), Duration::from_millis(20));
    peer.wait_acked("garbage_tf", Duration::from_secs(10));
    // ---- transforms the node must reject: non-finite, and not a unit quaternion
    let c1 = &configs[1];
    let mut bad = c1.dynamic.clone();
    bad[0].2.translation.vector.x = f64::NAN;
    let mut nan_sample = tf_sample(&bad[..1]);
    nan_sample["transforms"][0]["xyz"][0] = f64_to_json(f64::NAN);
    let mut zero_q = tf_sample(&c1.dynamic[1..2]);
    zero_q["transforms"][0]["quaternion"] = json!([0.0, 0.0, 0.0, 0.0]);
    let bad_sent = peer.publish("tf", vec![nan_sample, zero_q], Duration::from_millis(20));
    let bad_stamps: Vec<i64> = bad_sent.iter().map(published_stamp).collect();
    peer.wait_acked("tf", Duration::from_secs(10));
    node.assert_running("after undecodable and invalid /tf messages");

    // ---- still answering: a new configuration after the faults
    let recovery = configuration("after_faults", &joints, &[("j1", -0.4), ("j2", 0.8), ("j3", -1.1), ("j4", 1.0)]);
    let rs = published_stamp(&peer.publish("tf", vec![tf_sample(&recovery.dynamic)], Duration::ZERO)[0]);
    let mut configs = configs;
    configs.push(recovery);
    stamps.push(rs);
    wait_for(Duration::from_secs(10), "a distances message of the configuration sent after the faults", || {
        stamp_seen(&mut peer, rs).then_some(())
    });

    // ---- poses stop: pairs that use /tf must go stale on the node's own timer
    let stale_what =
        "a distances message with every pair that uses /tf in STATUS_POSE_STALE (after max_pose_age 0.3 s \
                      without /tf; the node must republish on its own timer)";
    let before_stale = peer.samples().len();
    peer.wait_samples(Duration::from_secs(5), stale_what, |s| {
        s[before_stale..].iter().any(|m| {
            m["data"]["pairs"]
                .as_array()
                .is_some_and(|ps| ps.iter().any(|p| p["status"] == PairDistance::STATUS_POSE_STALE))
        })
    });
    let received = distances_of(&mut peer, 0);
    let mut tally = Tally::default();
    for (i, m) in received.iter().enumerate() {
        let stamp = m.header.stamp.sec as i64 * 1_000_000_000 + m.header.stamp.nanosec as i64;
        assert!(
            !bad_stamps.contains(&stamp),
            "message {i} is stamped as a rejected transform ({stamp}): the node used it\n{m:?}"
        );
        check_message(&exp, m, &configs, &stamps, &mut tally, &format!("message {i}"));
    }
    assert!(tally.configs_seen.contains(&(configs.len() - 1)), "the configuration after the faults was answered");
    assert!(tally.stale_messages >= 1, "{stale_what}");
    // Every pair that uses /tf is stale in the last message, and it is stamped with the last poses.
    let last = received.last().unwrap();
    for p in &last.pairs {
        let sp = &exp.scene.pairs()[exp.pair_index(p)];
        if exp.uses_tf(sp.a) || exp.uses_tf(sp.b) {
            assert_eq!(
                p.status,
                PairDistance::STATUS_POSE_STALE,
                "last message: pair {} / {} not stale",
                p.body_a,
                p.body_b
            );
        }
    }
    let last_stamp = last.header.stamp.sec as i64 * 1_000_000_000 + last.header.stamp.nanosec as i64;
    assert_eq!(
        last_stamp, rs,
        "the stale message is stamped with the oldest transform used (the last configuration's)"
    );
    assert!(tally.rows_compared >= 100, "gradient-row entries compared: {}", tally.rows_compared);
    println!(
        "checked {} messages, {} computed pairs against the oracle ({} gradient-row entries against its central \
         differences), {} configurations, {} stale messages",
        received.len(),
        tally.checked_computed,
        tally.rows_compared,
        tally.configs_seen.len(),
        tally.stale_messages
    );

    node.interrupt_and_check_exit(Duration::from_secs(10));
    peer.quit();
}
