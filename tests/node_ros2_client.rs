//! The node with ros2-client (RustDDS) peers: in-process (`run_node` on a tokio runtime, a Rust
//! peer in the same process) and two-process (the `link_distance node` binary).
//!
//! The peer publishes `/tf_static` (transient-local, before the node exists) and `/tf` the way
//! robot_state_publisher does (one transform per URDF joint, parent → child, computed here from
//! the link poses of `Kinematics::forward`), reads `PairDistanceArray`s and calls the query
//! service; every computed pair is checked against `exhaustive_distance` on the scene's hulls at
//! the poses sent (distance to 1e-9, status, witness points, normal), plus header, stamp,
//! closest_index and warm starts. Faults: the publisher stops (pairs go stale on the node's own
//! timer, then fresh again), a big pose discontinuity, the publisher's clock jumping back by more
//! than 1 s and a small out-of-order message, a 10 kHz burst, malformed payloads under
//! TFMessage's DDS type name. The two-process test checks remapped names, a `--params-file` in
//! launch_ros' format, the node's parameter services (`ros2 param list/get`) and SIGINT.
//!
//! Complements tests/node_cyclone_interop.rs (Cyclone DDS peer); no test here asserts a time or
//! a speed, every wait is bounded and names what it awaited.
//! Isolation: tests/dds_support (own network namespace, loopback only; see docs/testing_dds.md).

mod dds_support;

use std::collections::BTreeSet;
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use dds_support::*;
use link_distance_monitor::geometry::{exhaustive_distance, ContactStatus, DistanceResult};
use link_distance_monitor::msgs::{
    DiagnosticArray, Header, PairDistance, PairDistanceArray, Point, Pose, QueryDistancesRequest as Req,
    QueryDistancesResponse as Resp, TFMessage,
};
use link_distance_monitor::pipeline::tf_buffer::isometry_to_transform as transform;
use link_distance_monitor::ros::dds::DiscoveryScope;
use link_distance_monitor::ros::node::{run_node, NodeConfig, NodeError, NodeSummary, Topics};
use link_distance_monitor::ros::params::NodeParams;
use link_distance_monitor::scene::{BodyId, LinkPoses, Scene};
use nalgebra::{Isometry3, Point3};
use ros2_client::log::LogLevel;
use ros2_client::parameters::raw;
use ros2_client::qos::{Durability, History};
use ros2_client::rcl_interfaces::{
    GetParametersRequest, GetParametersResponse, ListParametersRequest, ListParametersResponse, SetParametersRequest,
    SetParametersResponse,
};
use ros2_client::{
    Client, Context, Message, Node, ParameterValue, Publisher, QosProfile, ServiceMapping, ServiceTypeName,
    Subscription,
};
use serde::{Deserialize, Serialize};

const URDF: &str = "robots/demo/demo_arm.urdf";
const CONFIG: &str = "config/demo_pairs.yaml";
const FIXED: &str = "base_link";
const MAX_POSE_AGE: f64 = 0.3;
/// Distances, witness heights and gaps: the demo's bodies are ~0.1 m, poses within ~1 m.
const TOL: f64 = 1e-9;
const MATCH_TIMEOUT: Duration = Duration::from_secs(20);
const DATA_TIMEOUT: Duration = Duration::from_secs(10);

// ---------------------------------------------------------------- the robot and the oracle

struct Robot {
    scene: Arc<Scene>,
    /// (parent link, child link, fixed) of every URDF joint.
    joints: Vec<(String, String, bool)>,
}

impl Robot {
    fn load() -> Robot {
        let scene = Arc::new(Scene::load(Some(&repo().join(URDF)), &repo().join(CONFIG)).expect("load the demo scene"));
        let urdf = urdf_rs::read_file(repo().join(URDF)).expect("read the demo URDF");
        let joints = urdf
            .joints
            .iter()
            .map(|j| (j.parent.link.clone(), j.child.link.clone(), matches!(j.joint_type, urdf_rs::JointType::Fixed)))
            .collect();
        let r = Robot { scene, joints };
        assert!(r.scene.pairs().len() >= 10, "the demo monitors {} pairs", r.scene.pairs().len());
        r
    }

    fn dof(&self) -> usize {
        self.scene.kinematics().expect("kinematics").joint_names().len()
    }

    fn poses(&self, q: &[f64]) -> LinkPoses {
        self.scene.kinematics().expect("kinematics").forward(q).expect("forward kinematics")
    }

    /// robot_state_publisher's messages for `poses`: the fixed joints (static) or the moving
    /// ones, every transform stamped `stamp_ns`.
    fn tf(&self, poses: &LinkPoses, stamp_ns: i64, fixed: bool) -> TFMessage {
        let transforms = self
            .joints
            .iter()
            .filter(|j| j.2 == fixed)
            .map(|(p, c, _)| {
                let rel = poses.get(p).expect("parent pose").inverse() * poses.get(c).expect("child pose");
                transform(p, c, &rel, stamp_ns)
            })
            .collect();
        TFMessage { transforms }
    }

    fn names(&self, pair: usize) -> (String, bool, String, bool) {
        let p = &self.scene.pairs()[pair];
        let name = |id: BodyId| match id {
            BodyId::Link(i) => (self.scene.links()[i].name.clone(), false),
            BodyId::Obstacle(i) => (self.scene.obstacles()[i].name.clone(), true),
        };
        let ((a, ao), (b, bo)) = (name(p.a), name(p.b));
        (a, ao, b, bo)
    }

    /// Whether a body's pose depends on a /tf transform (every link but the root, obstacles in
    /// a moving link's frame).
    fn moves(&self, id: BodyId) -> bool {
        match id {
            BodyId::Link(i) => self.scene.links()[i].name != FIXED,
            BodyId::Obstacle(i) => !matches!(self.scene.obstacles()[i].frame.as_str(), "world" | FIXED),
        }
    }

    fn pair_moves(&self, pair: usize) -> bool {
        let p = &self.scene.pairs()[pair];
        self.moves(p.a) || self.moves(p.b)
    }

    fn oracle(&self, pair: usize, poses: &LinkPoses) -> (DistanceResult, [Isometry3<f64>; 2]) {
        let p = &self.scene.pairs()[pair];
        let pa = self.scene.body_pose(p.a, poses).expect("pose of body a");
        let pb = self.scene.body_pose(p.b, poses).expect("pose of body b");
        (exhaustive_distance(self.scene.hull(p.a), &pa, self.scene.hull(p.b), &pb), [pa, pb])
    }

    /// The configuration is usable for exact comparisons: no pair at (or within 1e-6 of)
    /// contact, where the status would be a matter of rounding.
    fn assert_clear_of_contact(&self, q: &[f64], label: &str) -> BTreeSet<u8> {
        let poses = self.poses(q);
        let mut statuses = BTreeSet::new();
        for i in 0..self.scene.pairs().len() {
            let (o, _) = self.oracle(i, &poses);
            assert!(
                o.status != ContactStatus::Touching && (o.distance == 0.0 || o.distance > 1e-6),
                "test configuration {label} puts pair {i} {:?} at contact ({:?}, {:e}): choose another",
                self.names(i),
                o.status,
                o.distance
            );
            statuses.insert(status_code(o.status));
        }
        statuses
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

fn p3(p: &Point) -> Point3<f64> {
    Point3::new(p.x, p.y, p.z)
}

fn stamp_ns(h: &Header) -> i64 {
    h.stamp.sec as i64 * 1_000_000_000 + h.stamp.nanosec as i64
}

fn wall_ns() -> i64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).expect("clock after 1970").as_nanos() as i64
}

/// Checks one computed pair against the oracle at `poses`.
fn check_computed(robot: &Robot, p: &PairDistance, pair: usize, poses: &LinkPoses, ctx: &str) {
    let (o, [pa, pb]) = robot.oracle(pair, poses);
    let ctx = format!("{ctx}, pair {} / {}", p.body_a, p.body_b);
    assert_eq!(
        p.status,
        status_code(o.status),
        "{ctx}: status (oracle {:?}, distance {:e})\n{p:?}",
        o.status,
        o.distance
    );
    assert_eq!(p.a_inside_b, o.status == ContactStatus::ContainedAInB, "{ctx}: a_inside_b\n{p:?}");
    assert!(
        (p.distance - o.distance).abs() <= TOL,
        "{ctx}: distance {:e} vs oracle {:e}\n{p:?}",
        p.distance,
        o.distance
    );
    assert!(p.exact, "{ctx}: not flagged exact (exit {:?})", p.exit);
    let sp = &robot.scene.pairs()[pair];
    let want_err = robot.scene.approximation_error(sp.a) + robot.scene.approximation_error(sp.b);
    assert!(
        (p.approximation_error - want_err).abs() <= 1e-12,
        "{ctx}: approximation_error {} vs {want_err}",
        p.approximation_error
    );
    let (ha_hull, hb_hull) = (robot.scene.hull(sp.a), robot.scene.hull(sp.b));
    let (wa, wb) = (p3(&p.point_a), p3(&p.point_b));
    let ha = ha_hull.max_face_height(&pa.inverse_transform_point(&wa));
    let hb = hb_hull.max_face_height(&pb.inverse_transform_point(&wb));
    assert!(ha <= TOL && hb <= TOL, "{ctx}: witness points outside their hulls (heights {ha:e}, {hb:e})\n{p:?}");
    let gap = (wb - wa).norm();
    match o.status {
        ContactStatus::Separated => {
            assert!(
                ha >= -TOL && hb >= -TOL,
                "{ctx}: witness points not on the hull boundaries ({ha:e}, {hb:e})\n{p:?}"
            );
            assert!(
                (gap - p.distance).abs() <= TOL,
                "{ctx}: |point_b - point_a| = {gap:e} but distance {:e}",
                p.distance
            );
            let n = nalgebra::Vector3::new(p.normal.x, p.normal.y, p.normal.z);
            assert!((n.norm() - 1.0).abs() <= 1e-9, "{ctx}: normal not unit: {n:?}");
            assert!((n - (wb - wa) / gap).norm() <= 1e-6, "{ctx}: normal {n:?} not along point_b - point_a");
            // The oracle's witness points are where the minimum is: ours are that far apart too.
            assert!(((o.point_b - o.point_a).norm() - gap).abs() <= TOL, "{ctx}: witness gap {gap:e} vs oracle's");
        }
        ContactStatus::Overlapping => {
            assert_eq!(p.distance, 0.0, "{ctx}: overlapping with distance {}", p.distance);
            assert!(gap <= TOL, "{ctx}: overlapping but point_a != point_b ({gap:e})");
            let hba = hb_hull.max_face_height(&pb.inverse_transform_point(&wa));
            assert!(hba <= TOL, "{ctx}: the common point is not in body b ({hba:e})");
        }
        ContactStatus::ContainedAInB | ContactStatus::ContainedBInA => {
            assert_eq!(p.distance, 0.0, "{ctx}: contained with distance {}", p.distance)
        }
        ContactStatus::Touching => unreachable!("configurations at contact are refused by assert_clear_of_contact"),
    }
}

fn check_not_computed(p: &PairDistance, ctx: &str) {
    assert!(
        p.distance.is_nan() && p.point_a.x.is_nan() && p.point_b.z.is_nan() && p.normal.y.is_nan(),
        "{ctx}: pair {} / {} without a distance (status {}) must carry NaN distance, points and normal\n{p:?}",
        p.body_a,
        p.body_b,
        p.status
    );
}

fn check_closest(m: &PairDistanceArray, ctx: &str) {
    let computed: Vec<f64> = m.pairs.iter().filter(|p| p.has_distance()).map(|p| p.distance).collect();
    if computed.is_empty() {
        assert_eq!(m.closest_index, -1, "{ctx}: closest_index with no computed pair");
        return;
    }
    let min = computed.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(
        m.closest_index >= 0 && (m.closest_index as usize) < m.pairs.len(),
        "{ctx}: closest_index {} out of range",
        m.closest_index
    );
    let c = &m.pairs[m.closest_index as usize];
    assert!(
        c.has_distance() && c.distance == min,
        "{ctx}: closest_index {} has distance {} but the smallest is {min}",
        m.closest_index,
        c.distance
    );
}

/// What a message must hold for the pairs `pairs` (scene indices, in message order).
#[derive(Clone, Copy, PartialEq, Debug)]
enum Expect {
    /// Every pair computed, equal to the oracle at the poses.
    Computed,
    /// Pairs that use /tf stale (NaN), the others computed.
    Stale,
    /// Pairs that use /tf without a pose yet (only /tf_static received), the others computed.
    Missing,
}

/// Checks a whole array against the oracle at `poses`; returns the number of computed pairs.
fn check_array(
    robot: &Robot,
    m: &PairDistanceArray,
    pairs: &[usize],
    poses: &LinkPoses,
    expect: Expect,
    warm: Option<bool>,
    ctx: &str,
) -> usize {
    assert_eq!(m.header.frame_id, FIXED, "{ctx}: header.frame_id");
    assert_eq!(m.pairs.len(), pairs.len(), "{ctx}: number of pairs");
    let mut computed = 0;
    for (p, &i) in m.pairs.iter().zip(pairs) {
        let (a, ao, b, bo) = robot.names(i);
        assert_eq!(
            (&p.body_a, p.body_a_is_obstacle, &p.body_b, p.body_b_is_obstacle),
            (&a, ao, &b, bo),
            "{ctx}: pair order / names"
        );
        if expect == Expect::Stale && robot.pair_moves(i) {
            assert_eq!(
                p.status,
                PairDistance::STATUS_POSE_STALE,
                "{ctx}: pair {a} / {b} uses /tf and should be stale\n{p:?}"
            );
            assert_eq!(p.exit, "pose_stale", "{ctx}: exit of stale pair {a} / {b}");
            assert!(
                p.pose_age > MAX_POSE_AGE,
                "{ctx}: stale pair {a} / {b} with pose_age {} <= {MAX_POSE_AGE}",
                p.pose_age
            );
            check_not_computed(p, ctx);
            continue;
        }
        if expect == Expect::Missing && robot.pair_moves(i) {
            assert_eq!(
                p.status,
                PairDistance::STATUS_POSE_MISSING,
                "{ctx}: pair {a} / {b} uses /tf, none received yet\n{p:?}"
            );
            assert_eq!(p.exit, "pose_missing", "{ctx}: exit of pair {a} / {b} without a pose");
            check_not_computed(p, ctx);
            continue;
        }
        check_computed(robot, p, i, poses, ctx);
        if let Some(w) = warm {
            assert_eq!(p.warm_started, w, "{ctx}: pair {a} / {b}: warm_started");
        }
        if !robot.pair_moves(i) {
            assert_eq!(p.pose_age, 0.0, "{ctx}: pair {a} / {b} uses no /tf transform, yet pose_age {}", p.pose_age);
        }
        computed += 1;
    }
    check_closest(m, ctx);
    computed
}

// ---------------------------------------------------------------- the peer

fn tf_qos(depth: usize) -> QosProfile {
    QosProfile::publisher_default().durability(Durability::Volatile).history(History::KeepLast { depth })
}

fn latched_qos() -> QosProfile {
    QosProfile::publisher_default().durability(Durability::TransientLocal).history(History::KeepLast { depth: 10 })
}

/// The Rust peer: publishes TF, reads distances (and diagnostics), calls services.
struct Peer {
    _ctx: Context,
    node: Node,
    tf: Publisher<TFMessage>,
    tf_static: Publisher<TFMessage>,
    distances: Subscription<PairDistanceArray>,
    /// Every array read so far, in order.
    received: Vec<PairDistanceArray>,
    /// Async runtime for service calls (timeouts).
    rt: tokio::runtime::Runtime,
}

impl Peer {
    fn new(tf_topic: &str, distances_topic: &str, tf_depth: usize) -> Peer {
        let ctx = ros_context();
        let mut node = spinning_node(&ctx, "ldm_test_peer");
        let tf_t = node
            .create_topic(&topic_name(tf_topic), message_type("tf2_msgs/msg/TFMessage"), &tf_qos(tf_depth))
            .expect("tf topic");
        let st_t = node
            .create_topic(&topic_name("/tf_static"), message_type("tf2_msgs/msg/TFMessage"), &latched_qos())
            .expect("tf_static topic");
        let d_t = node
            .create_topic(
                &topic_name(distances_topic),
                message_type("link_distance_monitor/msg/PairDistanceArray"),
                &tf_qos(1000),
            )
            .expect("distances topic");
        let tf = node.create_publisher::<TFMessage>(&tf_t, None).expect("tf publisher");
        let tf_static = node.create_publisher::<TFMessage>(&st_t, None).expect("tf_static publisher");
        let distances = node.create_subscription::<PairDistanceArray>(&d_t, None).expect("distances subscription");
        let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().expect("client runtime");
        Peer { _ctx: ctx, node, tf, tf_static, distances, received: Vec::new(), rt }
    }

    fn wait_node_matched(&self) {
        wait_subscribers(&self.node, &self.tf, 1, MATCH_TIMEOUT, "the peer's /tf publisher (the node's TF reader)");
        wait_subscribers(&self.node, &self.tf_static, 1, MATCH_TIMEOUT, "the peer's /tf_static publisher");
        wait_publishers(
            &self.node,
            &self.distances,
            1,
            MATCH_TIMEOUT,
            "the peer's distances reader (the node's writer)",
        );
    }

    fn publish(&self, m: TFMessage) {
        self.tf.publish(m).unwrap_or_else(|e| panic!("publish /tf: {e:?}"));
    }

    /// Moves every array available into `received`; returns how many arrived.
    fn pump(&mut self) -> usize {
        let mut n = 0;
        loop {
            match self.distances.take() {
                Ok(Some((m, _))) => {
                    self.received.push(m);
                    n += 1;
                }
                Ok(None) => return n,
                Err(e) => panic!("the node's distances did not decode: {e:?}"),
            }
        }
    }

    /// Waits until an array received at index >= `from` satisfies `f`; returns its index.
    fn wait_array(
        &mut self,
        from: usize,
        what: &str,
        timeout: Duration,
        f: impl Fn(&PairDistanceArray) -> bool,
    ) -> usize {
        let deadline = Instant::now() + timeout;
        loop {
            self.pump();
            if let Some(k) = self.received.iter().enumerate().skip(from).find(|(_, m)| f(m)).map(|(k, _)| k) {
                return k;
            }
            if Instant::now() > deadline {
                let stamps: Vec<i64> = self.received.iter().skip(from).map(|m| stamp_ns(&m.header)).collect();
                panic!(
                    "timeout ({timeout:?}) waiting for {what}; {} array(s) since, stamps {stamps:?}",
                    self.received.len() - from
                );
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Waits for the array stamped `stamp` with every pair computed.
    fn wait_computed(&mut self, from: usize, stamp: i64, what: &str) -> usize {
        self.wait_array(
            from,
            &format!("a distances array stamped {stamp} ({what}) with every pair computed"),
            DATA_TIMEOUT,
            |m| stamp_ns(&m.header) == stamp && m.pairs.iter().all(|p| p.has_distance()),
        )
    }

    fn client<Q: Message + Clone + 'static, R: Message + 'static>(
        &mut self,
        mapping: ServiceMapping,
        service: &str,
        ty: (&str, &str),
    ) -> Client<Q, R> {
        let qos =
            QosProfile::publisher_default().durability(Durability::Volatile).history(History::KeepLast { depth: 10 });
        let c = self
            .node
            .create_client::<Q, R>(mapping, &topic_name(service), &ServiceTypeName::new(ty.0, ty.1), qos.clone(), qos)
            .unwrap_or_else(|e| panic!("client of {service}: {e:?}"));
        let node = &self.node;
        wait_for_service(node, &c, &self.rt, MATCH_TIMEOUT, &format!("{service} ({mapping:?} mapping)"));
        c
    }

    /// Calls the service, resending (the same request) when no response comes within 3 s: the
    /// server may match our response reader a little after we matched it.
    fn call<Q: Message + Clone + 'static, R: Message + 'static>(&self, c: &Client<Q, R>, req: Q, what: &str) -> R {
        let mut last = String::new();
        for _ in 0..5 {
            match self.rt.block_on(async {
                tokio::time::timeout(Duration::from_secs(3), c.async_call_service(req.clone())).await
            }) {
                Ok(Ok(r)) => return r,
                Ok(Err(e)) => last = format!("{e:?}"),
                Err(_) => last = "no response within 3 s".into(),
            }
        }
        panic!("no response to {what} after 5 attempts: {last}");
    }
}

// ---------------------------------------------------------------- the node in this process

fn in_process_config(domain: u16, max_pose_age: f64, mapping: ServiceMapping, diagnostics_rate: f64) -> NodeConfig {
    NodeConfig {
        node_name: "link_distance_monitor".into(),
        namespace: "/".into(),
        domain_id: domain,
        discovery: DiscoveryScope::Localhost,
        service_mapping: mapping,
        topics: Topics {
            tf: "/tf".into(),
            tf_static: "/tf_static".into(),
            joint_states: "/joint_states".into(),
            robot_description: "/robot_description".into(),
            clock: "/clock".into(),
            distances: "/link_distance_monitor/distances".into(),
            markers: "/link_distance_monitor/markers".into(),
            diagnostics: "/diagnostics".into(),
            query_service: "/link_distance_monitor/query_distances".into(),
        },
        urdf_file: Some(repo().join(URDF)),
        config_file: repo().join(CONFIG),
        params: NodeParams {
            fixed_frame: FIXED.into(),
            max_pose_age,
            publish_markers: false,
            diagnostics_rate,
            ..NodeParams::default()
        },
        log_level: LogLevel::Info,
        declared_parameters: vec![("max_pose_age".into(), ParameterValue::Double(max_pose_age))],
        print_status: false,
    }
}

/// `run_node` on its own thread and tokio runtime (as `node_main` runs it), stopped by a
/// oneshot in place of SIGINT.
struct InProcessNode {
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<JoinHandle<Result<NodeSummary, NodeError>>>,
}

impl InProcessNode {
    fn start(cfg: NodeConfig) -> InProcessNode {
        let (tx, rx) = tokio::sync::oneshot::channel::<()>();
        let thread = std::thread::spawn(move || {
            let rt = tokio::runtime::Builder::new_multi_thread()
                .worker_threads(2)
                .enable_all()
                .build()
                .expect("node runtime");
            rt.block_on(run_node(cfg, async move {
                let _ = rx.await;
            }))
        });
        InProcessNode { stop: Some(tx), thread: Some(thread) }
    }

    /// Panics, with what `run_node` returned, if the node has stopped.
    fn assert_running(&mut self, when: &str) {
        if self.thread.as_ref().is_some_and(|t| t.is_finished()) {
            let outcome = match self.thread.take().unwrap().join() {
                Ok(Ok(s)) => format!("returned Ok({s:?})"),
                Ok(Err(e)) => format!("failed: {e}"),
                Err(_) => "panicked".to_string(),
            };
            panic!("the in-process node stopped {when}: run_node {outcome}");
        }
        assert!(self.thread.is_some(), "the in-process node is gone {when}");
    }

    /// Waits until the peer and the node are matched, failing at once if the node stops.
    fn wait_matched(&mut self, peer: &Peer) {
        let what = "the node's /tf and /tf_static readers and its distances writer to match the peer";
        wait_for(MATCH_TIMEOUT, what, || {
            self.assert_running(&format!("while waiting for {what}"));
            (peer.tf.get_subscription_count(&peer.node) >= 1
                && peer.tf_static.get_subscription_count(&peer.node) >= 1
                && peer.distances.get_publisher_count(&peer.node) >= 1)
                .then_some(())
        });
    }

    /// Stops the node (its shutdown future resolves) and returns its summary.
    fn shutdown(mut self) -> NodeSummary {
        self.assert_running("before shutdown");
        let _ = self.stop.take().unwrap().send(());
        let t = self.thread.take().unwrap();
        wait_for(Duration::from_secs(10), "the in-process node to return after shutdown", || {
            t.is_finished().then_some(())
        });
        match t.join() {
            Ok(Ok(s)) => s,
            Ok(Err(e)) => panic!("run_node returned an error: {e}"),
            Err(_) => panic!("the in-process node panicked"),
        }
    }
}

impl Drop for InProcessNode {
    fn drop(&mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
    }
}

/// The peer up, `/tf_static` latched before the node exists, the node started and matched.
fn start_with_peer(robot: &Robot, cfg: NodeConfig) -> (Peer, InProcessNode) {
    let peer = Peer::new("/tf", "/link_distance_monitor/distances", 100);
    let zero = robot.poses(&vec![0.0; robot.dof()]);
    let st = robot.tf(&zero, 0, true);
    assert!(!st.transforms.is_empty(), "the demo has fixed joints");
    peer.tf_static.publish(st).expect("publish /tf_static");
    let mut node = InProcessNode::start(cfg);
    node.wait_matched(&peer);
    (peer, node)
}

fn all_pairs(robot: &Robot) -> Vec<usize> {
    (0..robot.scene.pairs().len()).collect()
}

/// A smooth walk, a big jump, and more: (label, q).
fn configurations(robot: &Robot) -> Vec<(String, Vec<f64>)> {
    let mut out = Vec::new();
    let base = [0.3, 0.5, 0.7, 0.2, 0.01];
    for k in 0..4 {
        let q: Vec<f64> = base.iter().map(|v| v + 0.03 * k as f64).collect();
        out.push((format!("walk_{k}"), q));
    }
    out.push(("jump_folded".into(), vec![2.8, -1.9, 2.5, 5.0, 0.025]));
    out.push(("reach_ball".into(), vec![0.6, 1.1, 0.9, 0.3, 0.02]));
    out.push(("into_table".into(), vec![0.2, 1.7, 1.6, -1.0, 0.0]));
    out.push(("toward_post".into(), vec![-2.3, -0.7, -1.2, 2.0, 0.03]));
    let mut statuses = BTreeSet::new();
    for (l, q) in &out {
        assert_eq!(q.len(), robot.dof(), "configuration {l}");
        statuses.extend(robot.assert_clear_of_contact(q, l));
    }
    assert!(
        statuses.contains(&PairDistance::STATUS_SEPARATED) && statuses.len() >= 2,
        "statuses of the configurations: {statuses:?}"
    );
    out
}

/// 1 if the first configuration's array came twice: the latched `/tf_static` reached the node
/// after the first `/tf` message (the writer delivers historical samples after the match, so it
/// can), completing the poses again (the node then publishes, stamped as that first `/tf`);
/// else 0. Any other repeated stamp fails.
fn extra_static_array(received: &[PairDistanceArray], first_stamp: i64) -> u64 {
    let n_first = received.iter().filter(|m| stamp_ns(&m.header) == first_stamp).count() as u64;
    assert!((1..=2).contains(&n_first), "{n_first} arrays stamped as the first /tf message");
    if n_first == 2 {
        let k = received.iter().rposition(|m| stamp_ns(&m.header) == first_stamp).unwrap();
        assert!(k == 1, "the repeated array of the first /tf message comes right after it, not at index {k}");
    }
    n_first - 1
}

fn pose_msg(iso: &Isometry3<f64>) -> Pose {
    let t = transform("x", "y", iso, 0).transform;
    Pose { position: Point { x: t.translation.x, y: t.translation.y, z: t.translation.z }, orientation: t.rotation }
}

// ---------------------------------------------------------------- 1 + 2: values and the query service

#[test]
fn in_process_node_distances_and_query_service_match_oracle() {
    let Some(iso) = isolated("in_process_node_distances_and_query_service_match_oracle") else { return };
    let robot = Robot::load();
    let configs = configurations(&robot);
    // max_pose_age 0: nothing goes stale, so the query of the current poses below does not
    // depend on how long discovery of the service takes (staleness has its own test).
    let (mut peer, mut node) =
        start_with_peer(&robot, in_process_config(iso.domain, 0.0, ServiceMapping::Enhanced, 1.0));
    let pairs = all_pairs(&robot);

    // ---- /tf configurations, one message each; every array checked against the oracle.
    let mut sent: Vec<(i64, LinkPoses)> = Vec::new();
    let mut checked = 0;
    for (k, (label, q)) in configs.iter().enumerate() {
        let poses = robot.poses(q);
        let stamp = wall_ns();
        let from = peer.received.len();
        peer.publish(robot.tf(&poses, stamp, false));
        let at = peer.wait_computed(from, stamp, label);
        let m = peer.received[at].clone();
        // Stamp = the tf stamp; warm starts from the second update on (the jump included: the
        // warm start is only a hint, the values must still be the oracle's).
        checked +=
            check_array(&robot, &m, &pairs, &poses, Expect::Computed, Some(k > 0), &format!("configuration {label}"));
        sent.push((stamp, poses));
    }
    // Every array the node published carries the poses of one configuration sent.
    peer.pump();
    for (i, m) in peer.received.iter().enumerate() {
        let s = stamp_ns(&m.header);
        let (_, poses) = sent
            .iter()
            .find(|(st, _)| *st == s)
            .unwrap_or_else(|| panic!("array {i} stamped {s}: no configuration had that stamp"));
        check_array(&robot, m, &pairs, poses, Expect::Computed, None, &format!("array {i}"));
    }
    for (s, _) in &sent[1..] {
        assert_eq!(peer.received.iter().filter(|m| stamp_ns(&m.header) == *s).count(), 1, "arrays stamped {s}");
    }
    let arrays = peer.received.len();
    node.assert_running("after the configurations");

    // ---- the query service (Enhanced mapping, as rmw_fastrtps)
    let client: Client<Req, Resp> = peer.client(
        ServiceMapping::Enhanced,
        "/link_distance_monitor/query_distances",
        ("link_distance_monitor", "QueryDistances"),
    );
    let (last_stamp, last_poses) = sent.last().unwrap();
    let mut requests = 0;
    let mut ask = |peer: &Peer, req: Req, what: &str| {
        requests += 1;
        peer.call(&client, req, what)
    };

    // SOURCE_CURRENT: the last configuration, stamped with its poses.
    let r = ask(&peer, Req { source: Req::SOURCE_CURRENT, ..Default::default() }, "SOURCE_CURRENT");
    assert!(r.success && r.message.is_empty(), "SOURCE_CURRENT: {} {:?}", r.success, r.message);
    assert_eq!(stamp_ns(&r.distances.header), *last_stamp, "SOURCE_CURRENT: stamped with the current poses");
    check_array(&robot, &r.distances, &pairs, last_poses, Expect::Computed, Some(true), "SOURCE_CURRENT");

    // SOURCE_LINK_POSES: every link at another configuration.
    let q_l = vec![-0.9, 0.4, 1.3, -0.6, 0.015];
    robot.assert_clear_of_contact(&q_l, "link poses query");
    let poses_l = robot.poses(&q_l);
    let link_names: Vec<String> = robot.scene.links().iter().map(|l| l.name.clone()).collect();
    let link_poses: Vec<Pose> = link_names.iter().map(|n| pose_msg(poses_l.get(n).unwrap())).collect();
    let r = ask(
        &peer,
        Req {
            source: Req::SOURCE_LINK_POSES,
            link_names: link_names.clone(),
            link_poses: link_poses.clone(),
            ..Default::default()
        },
        "SOURCE_LINK_POSES",
    );
    assert!(r.success, "SOURCE_LINK_POSES: {}", r.message);
    check_array(&robot, &r.distances, &pairs, &poses_l, Expect::Computed, None, "SOURCE_LINK_POSES");

    // SOURCE_JOINT_POSITIONS: two joints given, the others at 0 (no /joint_states received).
    let r = ask(
        &peer,
        Req {
            source: Req::SOURCE_JOINT_POSITIONS,
            joint_names: vec!["j2".into(), "j1".into()],
            joint_positions: vec![1.2, -0.5],
            ..Default::default()
        },
        "SOURCE_JOINT_POSITIONS",
    );
    assert!(r.success, "SOURCE_JOINT_POSITIONS: {}", r.message);
    let mut q_j = vec![0.0; robot.dof()];
    let names = robot.scene.kinematics().unwrap().joint_names().to_vec();
    q_j[names.iter().position(|n| n == "j1").unwrap()] = -0.5;
    q_j[names.iter().position(|n| n == "j2").unwrap()] = 1.2;
    robot.assert_clear_of_contact(&q_j, "joint positions query");
    check_array(&robot, &r.distances, &pairs, &robot.poses(&q_j), Expect::Computed, None, "SOURCE_JOINT_POSITIONS");

    // A chosen subset, one pair given in the other order: answered in the order asked, each
    // pair named as the node monitors it.
    let chosen = [2usize, pairs.len() - 1, 0];
    let mut pa = Vec::new();
    let mut pb = Vec::new();
    for (k, &i) in chosen.iter().enumerate() {
        let (a, _, b, _) = robot.names(i);
        if k == 1 {
            pa.push(b);
            pb.push(a);
        } else {
            pa.push(a);
            pb.push(b);
        }
    }
    let r = ask(
        &peer,
        Req {
            pairs_a: pa.clone(),
            pairs_b: pb.clone(),
            source: Req::SOURCE_LINK_POSES,
            link_names,
            link_poses,
            ..Default::default()
        },
        "a subset of pairs",
    );
    assert!(r.success, "subset: {}", r.message);
    check_array(&robot, &r.distances, &chosen, &poses_l, Expect::Computed, None, "subset of pairs");

    // Refused requests: success false, a message naming the problem.
    let r = ask(
        &peer,
        Req { pairs_a: vec!["base_link".into()], pairs_b: vec!["no_such_link".into()], ..Default::default() },
        "an unknown pair",
    );
    assert!(!r.success, "an unknown pair was accepted: {r:?}");
    assert!(r.message.contains("\"no_such_link\""), "unknown pair: message does not name it: {}", r.message);
    for i in &pairs {
        let (a, _, b, _) = robot.names(*i);
        assert!(
            r.message.contains(&format!("{a}/{b}")),
            "unknown pair: message does not list the valid pair {a}/{b}: {}",
            r.message
        );
    }
    assert!(r.distances.pairs.is_empty(), "a refused request carries no distances");
    let r = ask(&peer, Req { source: 7, ..Default::default() }, "a bad source");
    assert!(!r.success && r.message.contains("unknown source 7"), "bad source: {r:?}");
    let r = ask(
        &peer,
        Req {
            pairs_a: vec!["base_link".into(), "wrist".into()],
            pairs_b: vec!["finger_left".into()],
            ..Default::default()
        },
        "pairs_a/pairs_b of different lengths",
    );
    assert!(
        !r.success && r.message.contains("pairs_a has 2") && r.message.contains("pairs_b has 1"),
        "pair lengths: {r:?}"
    );
    let r = ask(
        &peer,
        Req {
            source: Req::SOURCE_LINK_POSES,
            link_names: vec!["wrist".into(), "forearm".into()],
            link_poses: vec![Pose::default()],
            ..Default::default()
        },
        "link_names/link_poses of different lengths",
    );
    assert!(
        !r.success && r.message.contains("link_names has 2") && r.message.contains("link_poses has 1"),
        "link pose lengths: {r:?}"
    );
    let r = ask(
        &peer,
        Req {
            source: Req::SOURCE_JOINT_POSITIONS,
            joint_names: vec!["j1".into()],
            joint_positions: vec![0.1, 0.2],
            ..Default::default()
        },
        "joint_names/joint_positions of different lengths",
    );
    assert!(
        !r.success && r.message.contains("joint_names has 1") && r.message.contains("joint_positions has 2"),
        "joint lengths: {r:?}"
    );

    // Still answering correctly after the refusals, and the refusals changed nothing.
    let r = ask(&peer, Req::default(), "SOURCE_CURRENT after the refused requests");
    assert!(r.success, "{}", r.message);
    assert_eq!(stamp_ns(&r.distances.header), *last_stamp);
    check_array(
        &robot,
        &r.distances,
        &pairs,
        last_poses,
        Expect::Computed,
        Some(true),
        "SOURCE_CURRENT after refusals",
    );

    peer.pump();
    let arrays_after = peer.received.len();
    let summary = node.shutdown();
    println!(
        "summary: {summary:?}; {checked} computed pairs checked on the topic, {arrays} arrays, {requests} requests"
    );
    assert_eq!(summary.tf_messages, configs.len() as u64, "tf messages counted by the node");
    assert_eq!(summary.rejected_transforms, 0);
    assert_eq!(summary.undecodable_messages, 0);
    assert!(summary.requests >= requests as u64, "the node counted {} requests, {requests} answered", summary.requests);
    // One array per /tf message (no staleness, so no timer republish; the queries publish
    // none), plus one when the latched /tf_static reached the node after the first /tf.
    assert_eq!(arrays_after as u64, summary.published, "arrays received (reliable) vs published");
    let first_twice = extra_static_array(&peer.received, sent[0].0);
    assert_eq!(summary.published, configs.len() as u64 + first_twice, "arrays published");
}

#[test]
fn in_process_query_service_cyclone_mapping() {
    let Some(iso) = isolated("in_process_query_service_cyclone_mapping") else { return };
    let robot = Robot::load();
    let (mut peer, node) = start_with_peer(&robot, in_process_config(iso.domain, 0.0, ServiceMapping::Cyclone, 1.0));
    let pairs = all_pairs(&robot);
    let q = vec![0.6, 1.1, 0.9, 0.3, 0.02];
    robot.assert_clear_of_contact(&q, "cyclone mapping");
    let poses = robot.poses(&q);
    let stamp = wall_ns();
    peer.publish(robot.tf(&poses, stamp, false));
    let at = peer.wait_computed(0, stamp, "the configuration");
    let m = peer.received[at].clone();
    check_array(&robot, &m, &pairs, &poses, Expect::Computed, Some(false), "topic");

    let client: Client<Req, Resp> = peer.client(
        ServiceMapping::Cyclone,
        "/link_distance_monitor/query_distances",
        ("link_distance_monitor", "QueryDistances"),
    );
    let r = peer.call(&client, Req::default(), "SOURCE_CURRENT (Cyclone mapping)");
    assert!(r.success, "{}", r.message);
    assert_eq!(stamp_ns(&r.distances.header), stamp);
    check_array(&robot, &r.distances, &pairs, &poses, Expect::Computed, Some(true), "SOURCE_CURRENT (Cyclone mapping)");
    let q_j = vec![-0.4, 0.8, -1.1, 1.0, 0.01];
    robot.assert_clear_of_contact(&q_j, "cyclone mapping joints");
    let names = robot.scene.kinematics().unwrap().joint_names().to_vec();
    let r = peer.call(
        &client,
        Req {
            source: Req::SOURCE_JOINT_POSITIONS,
            joint_names: names,
            joint_positions: q_j.clone(),
            ..Default::default()
        },
        "SOURCE_JOINT_POSITIONS (Cyclone mapping)",
    );
    assert!(r.success, "{}", r.message);
    check_array(
        &robot,
        &r.distances,
        &pairs,
        &robot.poses(&q_j),
        Expect::Computed,
        None,
        "SOURCE_JOINT_POSITIONS (Cyclone mapping)",
    );
    let r = peer.call(&client, Req { source: 3, ..Default::default() }, "a bad source (Cyclone mapping)");
    assert!(!r.success && r.message.contains("unknown source 3"), "{r:?}");
    let summary = node.shutdown();
    assert!(summary.requests >= 3, "{summary:?}");
}

// ---------------------------------------------------------------- 4: faults

#[test]
fn fault_publisher_stops_pairs_go_stale_then_fresh() {
    let Some(iso) = isolated("fault_publisher_stops_pairs_go_stale_then_fresh") else { return };
    let robot = Robot::load();
    let (mut peer, mut node) =
        start_with_peer(&robot, in_process_config(iso.domain, MAX_POSE_AGE, ServiceMapping::Enhanced, 1.0));
    let pairs = all_pairs(&robot);
    assert!(
        pairs.iter().any(|&i| !robot.pair_moves(i)) && pairs.iter().any(|&i| robot.pair_moves(i)),
        "the demo has pairs with and without /tf"
    );
    let q = vec![0.3, 0.5, 0.7, 0.2, 0.01];
    robot.assert_clear_of_contact(&q, "stale");
    let poses = robot.poses(&q);

    // Fresh poses at 50 Hz (as robot_state_publisher would), until a computed array arrives.
    let publish_until_fresh = |peer: &mut Peer, what: &str| -> (usize, i64) {
        let from = peer.received.len();
        let mut stamps = Vec::new();
        let deadline = Instant::now() + DATA_TIMEOUT;
        loop {
            let s = wall_ns();
            stamps.push(s);
            peer.publish(robot.tf(&poses, s, false));
            std::thread::sleep(Duration::from_millis(20));
            peer.pump();
            if let Some(k) = (from..peer.received.len()).find(|&k| {
                let m = &peer.received[k];
                stamps.contains(&stamp_ns(&m.header)) && m.pairs.iter().all(|p| p.has_distance())
            }) {
                return (k, *stamps.last().unwrap());
            }
            assert!(Instant::now() < deadline, "timeout ({DATA_TIMEOUT:?}) waiting for a fully computed array {what}");
        }
    };
    let (k, _) = publish_until_fresh(&mut peer, "at the start");
    let m = peer.received[k].clone();
    check_array(&robot, &m, &pairs, &poses, Expect::Computed, None, "fresh poses");

    // The publisher stops: the node must say so on its own, stamped with the last poses.
    let last_sent = {
        let s = wall_ns();
        peer.publish(robot.tf(&poses, s, false));
        s
    };
    let from = peer.received.len();
    let at = peer.wait_array(
        from,
        "an array with the pairs that use /tf STATUS_POSE_STALE (the node's own timer, max_pose_age 0.3 s)",
        DATA_TIMEOUT,
        |m| m.pairs.iter().any(|p| p.status == PairDistance::STATUS_POSE_STALE),
    );
    let stale = peer.received[at].clone();
    assert_eq!(stamp_ns(&stale.header), last_sent, "the stale array is stamped with the last poses received");
    let computed = check_array(&robot, &stale, &pairs, &poses, Expect::Stale, None, "stale array");
    assert!(computed >= 1, "pairs without /tf stay computed while the others are stale");
    // It keeps saying so (republish on the timer), and never makes up a distance.
    let at2 = peer.wait_array(at + 1, "a second stale array", DATA_TIMEOUT, |m| {
        m.pairs.iter().any(|p| p.status == PairDistance::STATUS_POSE_STALE)
    });
    for m in &peer.received[at..=at2] {
        check_array(&robot, m, &pairs, &poses, Expect::Stale, None, "stale arrays");
    }
    node.assert_running("while the poses are stale");

    // Poses resume: fresh distances again, warm-started or not (stale pairs lose their warm start).
    let (k, _) = publish_until_fresh(&mut peer, "after the poses resumed");
    let m = peer.received[k].clone();
    check_array(&robot, &m, &pairs, &poses, Expect::Computed, None, "after resuming");

    // The publisher's clock runs 10 s ahead: its poses' age cannot be told, so the pairs that
    // use /tf are stale with a negative pose_age (the lead), never computed as if fresh.
    let future = wall_ns() + 10_000_000_000;
    let from = peer.received.len();
    peer.publish(robot.tf(&poses, future, false));
    let at =
        peer.wait_array(from, "the array of poses stamped 10 s ahead", DATA_TIMEOUT, |m| stamp_ns(&m.header) == future);
    let ahead = peer.received[at].clone();
    assert_eq!(ahead.pairs.len(), pairs.len());
    for (p, &i) in ahead.pairs.iter().zip(&pairs) {
        let ctx = format!("poses 10 s ahead: pair {} / {}", p.body_a, p.body_b);
        if robot.pair_moves(i) {
            assert_eq!(p.status, PairDistance::STATUS_POSE_STALE, "{ctx}: {p:?}");
            // Beyond the default max_future_stamp (2 s), less than the 10 s lead at sending.
            assert!(p.pose_age < -2.0 && p.pose_age > -10.0, "{ctx}: pose_age {}", p.pose_age);
            check_not_computed(p, &ctx);
        } else {
            check_computed(&robot, p, i, &poses, &ctx);
            assert_eq!(p.pose_age, 0.0, "{ctx}: uses no /tf transform, yet pose_age {}", p.pose_age);
        }
    }
    peer.pump();
    let stale_arrays =
        peer.received.iter().filter(|m| m.pairs.iter().any(|p| p.status == PairDistance::STATUS_POSE_STALE)).count();
    let summary = node.shutdown();
    println!("summary: {summary:?}; {} arrays received, {stale_arrays} stale", peer.received.len());
    assert!(stale_arrays >= 2, "stale arrays: {stale_arrays}");
    assert!(summary.published >= peer.received.len() as u64, "published {summary:?}, received {}", peer.received.len());
    assert_eq!(summary.rejected_transforms, 0, "{summary:?}");
    assert_eq!(summary.undecodable_messages, 0, "{summary:?}");
}

#[test]
fn fault_big_jump_clock_jump_back_and_out_of_order() {
    let Some(iso) = isolated("fault_big_jump_clock_jump_back_and_out_of_order") else { return };
    let robot = Robot::load();
    // max_pose_age 0: no timer republish, so the one array after a message is that message's.
    // max_future_stamp 0: the publisher's clock runs 60 s ahead, and that is what this test
    // wants answered (poses stamped ahead go stale by default: see
    // fault_publisher_stops_pairs_go_stale_then_fresh).
    let mut cfg = in_process_config(iso.domain, 0.0, ServiceMapping::Enhanced, 1.0);
    cfg.params.max_future_stamp = 0.0;
    let (mut peer, node) = start_with_peer(&robot, cfg);
    let pairs = all_pairs(&robot);
    let configs = configurations(&robot);
    let (qa, qb, qc, qd) = (&configs[0].1, &configs[4].1, &configs[6].1, &configs[7].1);
    let (pa, pb, pc, pd) = (robot.poses(qa), robot.poses(qb), robot.poses(qc), robot.poses(qd));
    // The publisher's clock runs 60 s ahead, then jumps back by 30 s.
    let ahead = wall_ns() + 60_000_000_000;
    let s_a = ahead;
    peer.publish(robot.tf(&pa, s_a, false));
    let at = peer.wait_computed(0, s_a, "A, clock 60 s ahead");
    check_array(&robot, &peer.received[at].clone(), &pairs, &pa, Expect::Computed, Some(false), "A");

    // Big discontinuity and clock jump back by 30 s at once: B must be taken and computed.
    let s_b = ahead - 30_000_000_000;
    let from = peer.received.len();
    peer.publish(robot.tf(&pb, s_b, false));
    let at = peer.wait_computed(from, s_b, "B, clock jumped back 30 s, far from A");
    check_array(&robot, &peer.received[at].clone(), &pairs, &pb, Expect::Computed, Some(true), "B after the jump");

    // Small out-of-order: C is 0.5 s older than B. In the same message, one transform of an
    // unrelated frame that is new, so the node evaluates (and publishes) right after taking
    // the message: the array must still be B's (stamp and values).
    let s_c = s_b - 500_000_000;
    let mut mixed = robot.tf(&pc, s_c, false);
    let n_old = mixed.transforms.len();
    mixed.transforms.push(transform(
        FIXED,
        "ldm_test_unrelated_frame",
        &Isometry3::translation(0.0, 0.0, 2.0),
        s_b + 1_000_000,
    ));
    let from = peer.received.len();
    peer.publish(mixed);
    let at = peer.wait_array(from, "the array after the out-of-order message", DATA_TIMEOUT, |_| true);
    let after_c = peer.received[at].clone();
    assert_eq!(stamp_ns(&after_c.header), s_b, "after the out-of-order message, the poses are still B's (stamp)");
    check_array(
        &robot,
        &after_c,
        &pairs,
        &pb,
        Expect::Computed,
        Some(true),
        "after the out-of-order C (last good pose B stays)",
    );
    // The query of the current poses agrees.
    let client: Client<Req, Resp> = peer.client(
        ServiceMapping::Enhanced,
        "/link_distance_monitor/query_distances",
        ("link_distance_monitor", "QueryDistances"),
    );
    let r = peer.call(&client, Req::default(), "SOURCE_CURRENT after the out-of-order message");
    assert!(r.success, "{}", r.message);
    assert_eq!(stamp_ns(&r.distances.header), s_b, "SOURCE_CURRENT: still B's poses");
    check_array(&robot, &r.distances, &pairs, &pb, Expect::Computed, None, "SOURCE_CURRENT after C");

    // Newer than B: taken, answered correctly.
    let s_d = s_b + 100_000_000;
    let from = peer.received.len();
    peer.publish(robot.tf(&pd, s_d, false));
    let at = peer.wait_computed(from, s_d, "D, newer than B");
    check_array(&robot, &peer.received[at].clone(), &pairs, &pd, Expect::Computed, Some(true), "D");

    // No array ever carried C's stamp; every array is A's, B's or D's poses.
    peer.pump();
    for (i, m) in peer.received.iter().enumerate() {
        let s = stamp_ns(&m.header);
        let poses = match s {
            _ if s == s_a => &pa,
            _ if s == s_b => &pb,
            _ if s == s_d => &pd,
            _ => panic!("array {i} stamped {s}: not A ({s_a}), B ({s_b}) or D ({s_d}) (C was {s_c})"),
        };
        check_array(&robot, m, &pairs, poses, Expect::Computed, None, &format!("array {i}"));
    }
    let summary = node.shutdown();
    println!("summary: {summary:?}");
    assert_eq!(summary.tf_messages, 4, "{summary:?}");
    assert_eq!(peer.received.len() as u64, summary.published, "arrays received (reliable) vs published");
    let first_twice = extra_static_array(&peer.received, s_a);
    assert_eq!(summary.published, 4 + first_twice, "one array per message (A, B, after C, D): {summary:?}");
    assert_eq!(summary.rejected_transforms, n_old as u64, "every transform of C dropped as out of order: {summary:?}");
    assert_eq!(summary.undecodable_messages, 0, "{summary:?}");
}

/// A different serde layout under TFMessage's DDS type name: one byte.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct OneByte {
    b: u8,
}
impl Message for OneByte {}

/// Raw CDR bytes (a fixed-size array is serialized without a length): 12 bytes.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Raw12([u8; 12]);
impl Message for Raw12 {}

fn diag_value(d: &DiagnosticArray, key: &str) -> Option<String> {
    d.status
        .iter()
        .find(|s| s.name.ends_with(": summary"))?
        .values
        .iter()
        .find(|kv| kv.key == key)
        .map(|kv| kv.value.clone())
}

#[test]
fn fault_10khz_burst_and_malformed_payloads() {
    let Some(iso) = isolated("fault_10khz_burst_and_malformed_payloads") else { return };
    let robot = Robot::load();
    let pairs = all_pairs(&robot);
    // A publisher history deep enough for the burst (the node's reader keeps 100).
    let mut peer = Peer::new("/tf", "/link_distance_monitor/distances", 20_000);
    peer.tf_static.publish(robot.tf(&robot.poses(&vec![0.0; robot.dof()]), 0, true)).expect("publish /tf_static");
    // max_pose_age 0: however far behind the node falls, no pose is judged stale.
    let mut node = InProcessNode::start(in_process_config(iso.domain, 0.0, ServiceMapping::Enhanced, 5.0));
    node.wait_matched(&peer);
    let diag_t = peer
        .node
        .create_topic(&topic_name("/diagnostics"), message_type("diagnostic_msgs/msg/DiagnosticArray"), &tf_qos(100))
        .expect("diagnostics topic");
    let diag = peer.node.create_subscription::<DiagnosticArray>(&diag_t, None).expect("diagnostics subscription");
    wait_publishers(&peer.node, &diag, 1, MATCH_TIMEOUT, "the node's /diagnostics");

    // ---- burst: 10 000 messages at 10 kHz, a smooth walk, stamps strictly increasing.
    let n: usize = 10_000;
    let base = wall_ns();
    let q_of = |i: usize| -> Vec<f64> {
        let t = i as f64 / n as f64;
        vec![0.3 + 0.3 * t, 0.5 - 0.2 * t, 0.7 + 0.4 * t, 0.2 + t, 0.01 + 0.01 * t]
    };
    let q_last = q_of(n - 1);
    robot.assert_clear_of_contact(&q_last, "end of the burst");
    let start = Instant::now();
    let mut write_errors = 0;
    for i in 0..n {
        let due = start + Duration::from_micros(100 * i as u64);
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        }
        let poses = robot.poses(&q_of(i));
        if peer.tf.publish(robot.tf(&poses, base + i as i64 * 100_000, false)).is_err() {
            write_errors += 1;
        }
        if i % 500 == 0 {
            peer.pump();
        }
    }
    let burst_time = start.elapsed();
    let s_last = base + (n as i64 - 1) * 100_000;
    let at = peer.wait_array(
        0,
        &format!("the array of the burst's last configuration (stamp {s_last})"),
        Duration::from_secs(30),
        |m| stamp_ns(&m.header) == s_last,
    );
    let last = peer.received[at].clone();
    check_array(&robot, &last, &pairs, &robot.poses(&q_last), Expect::Computed, None, "last burst configuration");
    let burst_arrays = peer.received.len();
    println!(
        "burst: {n} messages written in {burst_time:?} ({:.0} Hz), {write_errors} write errors, {burst_arrays} arrays received by the peer",
        n as f64 / burst_time.as_secs_f64()
    );
    // Every array of the burst is one configuration sent (stamp); a sample of them (the
    // oracle is slow) equals the oracle there.
    for (i, m) in peer.received.iter().enumerate() {
        let k = (stamp_ns(&m.header) - base) / 100_000;
        assert!(
            (0..n as i64).contains(&k) && base + k * 100_000 == stamp_ns(&m.header),
            "array {i}: stamp {} is no burst message's",
            stamp_ns(&m.header)
        );
    }
    let sample = (peer.received.len() / 40).max(1);
    for (i, m) in peer.received.iter().enumerate().step_by(sample) {
        let k = (stamp_ns(&m.header) - base) / 100_000;
        assert!(
            (0..n as i64).contains(&k) && base + k * 100_000 == stamp_ns(&m.header),
            "array {i}: stamp {} is no burst message's",
            stamp_ns(&m.header)
        );
        check_array(
            &robot,
            m,
            &pairs,
            &robot.poses(&q_of(k as usize)),
            Expect::Computed,
            None,
            &format!("burst array {i}"),
        );
    }
    node.assert_running("after the burst");

    // ---- malformed payloads under TFMessage's DDS type name, from another participant.
    let gctx = ros_context();
    let mut gnode = spinning_node(&gctx, "ldm_test_garbage");
    let gt = gnode
        .create_topic(&topic_name("/tf"), message_type("tf2_msgs/msg/TFMessage"), &tf_qos(100))
        .expect("garbage topic");
    let one: Publisher<OneByte> = gnode.create_publisher(&gt, None).expect("one-byte publisher");
    let raw: Publisher<Raw12> = gnode.create_publisher(&gt, None).expect("raw publisher");
    wait_subscribers(&gnode, &one, 1, MATCH_TIMEOUT, "the one-byte /tf publisher (the node's TF reader)");
    wait_subscribers(&gnode, &raw, 1, MATCH_TIMEOUT, "the raw /tf publisher (the node's TF reader)");
    let undecodable_before = {
        let mut v = None;
        let t0 = Instant::now();
        while v.is_none() && t0.elapsed() < DATA_TIMEOUT {
            if let Ok(Some((d, _))) = diag.take() {
                v = diag_value(&d, "undecodable_messages");
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        v.expect("the node's diagnostics summary has undecodable_messages").parse::<u64>().expect("a count")
    };
    assert_eq!(undecodable_before, 0, "undecodable messages before any was sent");
    let garbage: [[u8; 12]; 3] = [
        [0xff, 0xff, 0xff, 0xff, 1, 2, 3, 4, 5, 6, 7, 8], // 2^32-1 transforms in 8 bytes
        [1, 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0],             // one transform, cut in its stamp
        [1, 0, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0].map(|b| b ^ 0x80), // nonsense counts
    ];
    one.publish(OneByte { b: 7 }).expect("publish one byte");
    for g in garbage {
        raw.publish(Raw12(g)).expect("publish raw bytes");
    }
    let sent_garbage = 1 + garbage.len() as u64;
    // The node counts them (its /diagnostics summary says so).
    let counted = wait_for(
        DATA_TIMEOUT,
        &format!("the node's /diagnostics to count {sent_garbage} undecodable messages"),
        || {
            while let Ok(Some((d, _))) = diag.take() {
                if let Some(v) = diag_value(&d, "undecodable_messages") {
                    let v: u64 = v.parse().expect("a count");
                    if v >= sent_garbage {
                        return Some(v);
                    }
                }
            }
            None
        },
    );
    assert_eq!(counted, sent_garbage, "undecodable messages counted");
    node.assert_running("after malformed payloads");

    // Still working: a new configuration, answered correctly.
    let q = vec![-0.4, 0.8, -1.1, 1.0, 0.0];
    robot.assert_clear_of_contact(&q, "after garbage");
    let poses = robot.poses(&q);
    let s = base + n as i64 * 100_000 + 1_000_000;
    let from = peer.received.len();
    peer.publish(robot.tf(&poses, s, false));
    let at = peer.wait_computed(from, s, "after malformed payloads");
    check_array(
        &robot,
        &peer.received[at].clone(),
        &pairs,
        &poses,
        Expect::Computed,
        Some(true),
        "after malformed payloads",
    );

    let summary = node.shutdown();
    println!("summary: {summary:?}");
    // Sane: every message counted once at most, the garbage counted exactly.
    assert_eq!(summary.undecodable_messages, sent_garbage, "{summary:?}");
    assert!(
        summary.tf_messages >= 1 + sent_garbage + 1 && summary.tf_messages <= n as u64 + sent_garbage + 1,
        "tf messages {summary:?}"
    );
    assert_eq!(summary.rejected_transforms, 0, "{summary:?}");
    let valid = summary.tf_messages - sent_garbage;
    // No staleness, so no timer republish: at most one array per valid /tf message taken (the
    // node may take several waiting messages before one evaluation), plus one if the latched
    // /tf_static came after the first /tf (see extra_static_array).
    assert!(summary.published <= valid + 1, "more arrays published than /tf messages taken: {summary:?}");
    assert!(summary.published >= burst_arrays as u64, "published {summary:?}, the peer received {burst_arrays}");
    println!(
        "the node took {valid} of {} valid /tf messages ({:.1} %) and published {} arrays",
        n + 1,
        100.0 * valid as f64 / (n + 1) as f64,
        summary.published
    );
}

// ---------------------------------------------------------------- 3: two processes

#[test]
fn two_process_remapped_params_file_parameter_services_sigint() {
    let Some(_iso) = isolated("two_process_remapped_params_file_parameter_services_sigint") else { return };
    let robot = Robot::load();
    let pairs = all_pairs(&robot);
    // launch_ros' format: `/**` (what it writes for a dict) and an entry for this node's FQN;
    // an entry for another node must not apply.
    let params_file = std::env::temp_dir().join(format!("ldm_node_ros2_client_{}.yaml", std::process::id()));
    std::fs::write(
        &params_file,
        format!(
            "/**:\n  ros__parameters:\n    urdf_file: {URDF}\n    config_file: {CONFIG}\n    fixed_frame: {FIXED}\n    warn_distance: 0.05\n    publish_markers: false\n\
             /robot1/mon:\n  ros__parameters:\n    diagnostics_rate: 4.0\n    max_swap_iterations: 20000\n\
             /robot2/mon:\n  ros__parameters:\n    warn_distance: 9.0\n"
        ),
    )
    .expect("write the params file");
    let mut node = NodeProcess::spawn(&[
        "node",
        "--ros-args",
        "-r",
        "__node:=mon",
        "-r",
        "__ns:=/robot1",
        "-r",
        "/tf:=/robot1/tf",
        "--params-file",
        params_file.to_str().unwrap(),
        "-p",
        &format!("max_pose_age:={MAX_POSE_AGE}"),
        "-p",
        "max_descent_steps:=200000",
    ]);
    let ready = node.wait_ready(Duration::from_secs(120));
    assert!(
        ready.contains("node /robot1/mon") && ready.contains("publishing /robot1/mon/distances"),
        "ready line: {ready}"
    );

    let mut peer = Peer::new("/robot1/tf", "/robot1/mon/distances", 100);
    let plain_tf_t = peer
        .node
        .create_topic(&topic_name("/tf"), message_type("tf2_msgs/msg/TFMessage"), &tf_qos(100))
        .expect("/tf topic");
    let plain_tf: Publisher<TFMessage> = peer.node.create_publisher(&plain_tf_t, None).expect("/tf publisher");
    peer.tf_static.publish(robot.tf(&robot.poses(&vec![0.0; robot.dof()]), 0, true)).expect("publish /tf_static");
    peer.wait_node_matched();
    // Discovery of the node's readers is done (its /robot1/tf and /tf_static readers matched):
    // it has none on /tf.
    assert_eq!(
        plain_tf.get_subscription_count(&peer.node),
        0,
        "the node reads /tf although /tf is remapped to /robot1/tf"
    );

    // Poses on /tf (ignored) and on /robot1/tf (used), interleaved.
    let configs = configurations(&robot);
    let mut ignored_stamps = Vec::new();
    let mut used = Vec::new();
    for (k, (label, q)) in configs.iter().take(4).enumerate() {
        let poses = robot.poses(q);
        let decoy = robot.poses(&configs[7 - k].1);
        let s_decoy = wall_ns();
        plain_tf.publish(robot.tf(&decoy, s_decoy, false)).expect("publish /tf");
        ignored_stamps.push(s_decoy);
        let from = peer.received.len();
        let mut s = wall_ns();
        // Fresh poses until answered (max_pose_age 0.3 s; retry rather than depend on speed).
        let at = loop {
            peer.publish(robot.tf(&poses, s, false));
            let deadline = Instant::now() + Duration::from_millis(500);
            let mut found = None;
            while found.is_none() && Instant::now() < deadline {
                peer.pump();
                found = (from..peer.received.len()).find(|&i| {
                    stamp_ns(&peer.received[i].header) == s && peer.received[i].pairs.iter().all(|p| p.has_distance())
                });
                std::thread::sleep(Duration::from_millis(5));
            }
            if let Some(i) = found {
                break i;
            }
            assert!(used.len() < 100, "no fully computed array on /robot1/mon/distances for configuration {label}");
            used.push((s, poses.clone()));
            s = wall_ns();
        };
        used.push((s, poses.clone()));
        check_array(
            &robot,
            &peer.received[at].clone(),
            &pairs,
            &poses,
            Expect::Computed,
            None,
            &format!("{label} via /robot1/tf"),
        );
    }
    // Every array: before the first /robot1/tf message, only /tf_static is known and the node
    // says so on its timer (pose missing); after it, the poses of one message sent on /robot1/tf.
    peer.pump();
    let mut seen_poses = false;
    let zero = robot.poses(&vec![0.0; robot.dof()]);
    for (i, m) in peer.received.iter().enumerate() {
        let st = stamp_ns(&m.header);
        assert!(
            !ignored_stamps.contains(&st),
            "array {i} is stamped as a message sent on /tf: the node read the unremapped topic"
        );
        if m.pairs.iter().any(|p| p.status == PairDistance::STATUS_POSE_MISSING) {
            assert!(!seen_poses, "array {i}: pose missing after poses were received\n{m:?}");
            check_array(&robot, m, &pairs, &zero, Expect::Missing, None, &format!("array {i} (before any /robot1/tf)"));
            continue;
        }
        seen_poses = true;
        let (_, poses) = used
            .iter()
            .find(|(s, _)| *s == st)
            .unwrap_or_else(|| panic!("array {i} stamped {st}: nothing sent with that stamp"));
        let expect = if m.pairs.iter().any(|p| p.status == PairDistance::STATUS_POSE_STALE) {
            Expect::Stale
        } else {
            Expect::Computed
        };
        check_array(&robot, m, &pairs, poses, expect, None, &format!("array {i}"));
    }

    // ---- parameters, as `ros2 param list` / `ros2 param get` see them
    let list: Client<ListParametersRequest, ListParametersResponse> =
        peer.client(ServiceMapping::Enhanced, "/robot1/mon/list_parameters", ("rcl_interfaces", "ListParameters"));
    let names = peer.call(&list, ListParametersRequest { prefixes: vec![], depth: 0 }, "list_parameters").result.names;
    let names: BTreeSet<String> = names.into_iter().collect();
    for n in link_distance_monitor::ros::params::NodeParams::list() {
        assert!(names.contains(n), "ros2 param list: {n:?} missing from {names:?}");
    }
    let get: Client<GetParametersRequest, GetParametersResponse> =
        peer.client(ServiceMapping::Enhanced, "/robot1/mon/get_parameters", ("rcl_interfaces", "GetParameters"));
    let want: Vec<(&str, ParameterValue)> = vec![
        ("urdf_file", ParameterValue::String(URDF.into())),
        ("config_file", ParameterValue::String(CONFIG.into())),
        ("fixed_frame", ParameterValue::String(FIXED.into())),
        ("warn_distance", ParameterValue::Double(0.05)),
        ("publish_markers", ParameterValue::Boolean(false)),
        ("diagnostics_rate", ParameterValue::Double(4.0)),
        ("max_swap_iterations", ParameterValue::Integer(20000)),
        ("max_pose_age", ParameterValue::Double(MAX_POSE_AGE)),
        ("max_descent_steps", ParameterValue::Integer(200000)),
        ("tf_topic", ParameterValue::String("/tf".into())),
        ("publish_rate", ParameterValue::Double(0.0)),
    ];
    let r = peer.call(
        &get,
        GetParametersRequest { names: want.iter().map(|w| w.0.to_string()).collect() },
        "get_parameters",
    );
    assert_eq!(r.values.len(), want.len(), "get_parameters: one value per name");
    for ((n, w), v) in want.iter().zip(r.values) {
        let got = ParameterValue::from(v);
        assert_eq!(&got, w, "ros2 param get /robot1/mon {n}");
    }
    // `ros2 param set`: whatever the node decides, what it reports is what `get` then shows.
    let set: Client<SetParametersRequest, SetParametersResponse> =
        peer.client(ServiceMapping::Enhanced, "/robot1/mon/set_parameters", ("rcl_interfaces", "SetParameters"));
    let r = peer.call(
        &set,
        SetParametersRequest {
            parameter: vec![raw::Parameter { name: "max_pose_age".into(), value: ParameterValue::Double(0.7).into() }],
        },
        "set_parameters",
    );
    assert_eq!(r.results.len(), 1, "set_parameters: one result per parameter");
    println!(
        "ros2 param set /robot1/mon max_pose_age 0.7: successful {}, reason {:?}",
        r.results[0].successful, r.results[0].reason
    );
    assert!(r.results[0].successful || !r.results[0].reason.is_empty(), "a refused set says why");
    let now = peer.call(&get, GetParametersRequest { names: vec!["max_pose_age".into()] }, "get_parameters after set");
    let want_now = if r.results[0].successful { 0.7 } else { MAX_POSE_AGE };
    assert_eq!(
        now.values.into_iter().map(ParameterValue::from).collect::<Vec<_>>(),
        vec![ParameterValue::Double(want_now)],
        "max_pose_age after the set"
    );

    // ---- SIGINT: exit 0, the stopped line, with only the /robot1/tf messages counted.
    node.interrupt_and_check_exit(Duration::from_secs(10));
    let out = node.stdout();
    let stopped = out.lines().find(|l| l.starts_with(STOPPED_PREFIX)).expect("stopped line").to_string();
    let tf_count: u64 = stopped
        .trim_start_matches(STOPPED_PREFIX)
        .split_whitespace()
        .next()
        .and_then(|w| w.parse().ok())
        .unwrap_or_else(|| panic!("no tf message count in {stopped:?}"));
    assert_eq!(
        tf_count,
        used.len() as u64,
        "the node counted {tf_count} tf messages; {} were sent on /robot1/tf and {} on /tf: {stopped}",
        used.len(),
        ignored_stamps.len()
    );
    let _ = std::fs::remove_file(&params_file);
}
