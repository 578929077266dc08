//! Issue 10, item 12: oversized `query_distances` requests (1e5 pairs; a 1 MB pair name) against
//! the node binary, over DDS from a ros2-client (RustDDS) client. Each must get a clear error
//! reply naming the limit, within a generous bound; the name must not come back (or go to the
//! log) whole; and the same client, and a new one, must still get answers afterwards.
//!
//! Every test runs in its own network namespace (tests/dds_support, docs/testing_dds.md).

mod dds_support;

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use dds_support::*;
use link_distance_monitor::msgs::{
    Header, PairDistanceArray, QueryDistancesRequest as Req, QueryDistancesResponse as Resp, TFMessage, Time,
    Transform, TransformStamped, Vector3,
};
use link_distance_monitor::scene::Scene;
use ros2_client::qos::{Durability, History};
use ros2_client::{Client, Node, QosProfile, ServiceMapping, ServiceTypeName};

const SERVICE: &str = "/link_distance_monitor/query_distances";
const MATCH_TIMEOUT: Duration = Duration::from_secs(20);
/// What the issue waited before calling it a hang: an oversized request must be answered
/// within this (its refusal is immediate; the bound is generous for a loaded machine).
const REPLY_TIMEOUT: Duration = Duration::from_secs(15);

/// The service mapping of the clients: `LDM_SERVICE_MAPPING=cyclone` (and the node started with
/// `RMW_IMPLEMENTATION=rmw_cyclonedds_cpp`) or the default Enhanced (rmw_fastrtps).
fn mapping() -> ServiceMapping {
    match std::env::var("LDM_SERVICE_MAPPING").as_deref() {
        Ok("cyclone") => ServiceMapping::Cyclone,
        _ => ServiceMapping::Enhanced,
    }
}

fn rmw_env() -> Vec<(&'static str, &'static str)> {
    match mapping() {
        ServiceMapping::Cyclone => vec![("RMW_IMPLEMENTATION", "rmw_cyclonedds_cpp")],
        _ => vec![],
    }
}

/// The node binary on the demo robot and config, with the RMW environment of the service mapping
/// under test, ready.
fn demo_node() -> NodeProcess {
    let mut node = NodeProcess::spawn_with_env(
        &[
            "node",
            "--ros-args",
            "-p",
            "urdf_file:=robots/demo/demo_arm.urdf",
            "-p",
            "config_file:=config/demo_pairs.yaml",
        ],
        &rmw_env(),
    );
    node.wait_ready(Duration::from_secs(120));
    node
}

fn client(node: &mut Node, rt: &tokio::runtime::Runtime) -> Client<Req, Resp> {
    let qos = QosProfile::publisher_default().durability(Durability::Volatile).history(History::KeepLast { depth: 10 });
    let c = node
        .create_client::<Req, Resp>(
            mapping(),
            &topic_name(SERVICE),
            &ServiceTypeName::new("link_distance_monitor", "QueryDistances"),
            qos.clone(),
            qos,
        )
        .expect("query_distances client");
    wait_for_service(node, &c, rt, MATCH_TIMEOUT, SERVICE);
    c
}

/// The first call of a client, resent while the server may still be matching our reply reader
/// (a request sent before that match is answered into the void).
fn first_call(rt: &tokio::runtime::Runtime, c: &Client<Req, Resp>, req: Req) -> Resp {
    for _ in 0..10 {
        if let Ok(Ok(r)) =
            rt.block_on(async { tokio::time::timeout(Duration::from_secs(2), c.async_call_service(req.clone())).await })
        {
            return r;
        }
    }
    panic!("no response to the first request of a client after 10 attempts of 2 s");
}

/// One call, no resend: the reply must come within [`REPLY_TIMEOUT`].
fn call(rt: &tokio::runtime::Runtime, c: &Client<Req, Resp>, req: Req, what: &str) -> Resp {
    match rt.block_on(async { tokio::time::timeout(REPLY_TIMEOUT, c.async_call_service(req)).await }) {
        Ok(Ok(r)) => r,
        Ok(Err(e)) => panic!("{what}: the call failed: {e:?}"),
        Err(_) => panic!("{what}: no reply within {REPLY_TIMEOUT:?}"),
    }
}

fn one_pair(a: &str, b: &str, n: usize) -> Req {
    Req {
        pairs_a: vec![a.to_string(); n],
        pairs_b: vec![b.to_string(); n],
        source: Req::SOURCE_CURRENT,
        ..Default::default()
    }
}

#[test]
fn bug_oversized_query_never_answered_and_client_stuck() {
    let Some(_iso) = isolated("bug_oversized_query_never_answered_and_client_stuck") else { return };
    let mut node = demo_node();
    let ctx = ros_context();
    let mut peer = spinning_node(&ctx, "issue10_query_client");
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().expect("client runtime");
    let c = client(&mut peer, &rt);

    // Every monitored pair (no poses yet: each says why it has no distance).
    let all = first_call(&rt, &c, Req { source: Req::SOURCE_CURRENT, ..Default::default() });
    assert!(all.success, "all pairs: {}", all.message);
    let monitored = all.distances.pairs.len();
    assert!(monitored > 0, "the demo monitors pairs");
    let (a, b) = (all.distances.pairs[0].body_a.clone(), all.distances.pairs[0].body_b.clone());
    let r = call(&rt, &c, one_pair(&a, &b, 1), "one pair");
    assert!(r.success && r.distances.pairs.len() == 1, "one pair {a}/{b}: {} {}", r.success, r.message);

    // 1e5 pairs (a valid pair repeated): refused, naming the limit.
    let r = call(&rt, &c, one_pair(&a, &b, 100_000), "a request for 1e5 pairs");
    assert!(!r.success, "a request for 1e5 pairs was accepted ({} pairs answered)", r.distances.pairs.len());
    assert!(r.message.contains("100000 pairs") && r.message.contains("at most"), "1e5 pairs: {}", r.message);
    assert!(r.distances.pairs.is_empty());

    // 1000 valid pairs: within the request limits, but the reply (~190 kB) is more than one
    // loopback datagram, which RustDDS would fragment and never deliver: refused, naming it.
    let r = call(&rt, &c, one_pair(&a, &b, 1000), "a request for 1000 pairs");
    assert!(!r.success, "a 1000-pair reply was sent ({} pairs)", r.distances.pairs.len());
    assert!(
        r.message.contains("the reply would be") && r.message.contains("at most 60000 bytes"),
        "1000 pairs: {}",
        r.message
    );

    // A 1 MB name: refused, the name cut short with the count of bytes left out.
    let huge = "n".repeat(1 << 20);
    let r = call(&rt, &c, one_pair(&huge, &b, 1), "a request with a 1 MB pair name");
    assert!(!r.success, "a 1 MB pair name was accepted");
    assert!(r.message.contains("bytes") && r.message.contains("at most"), "1 MB name: {}", r.message);
    assert!(r.message.len() < 4096, "the reply echoes {} bytes of message", r.message.len());
    assert!(r.message.contains("left out"), "the name is not marked as cut: {}", r.message);

    // 1 MB names in the other lists too.
    let r = call(
        &rt,
        &c,
        Req {
            source: Req::SOURCE_JOINT_POSITIONS,
            joint_names: vec![huge.clone()],
            joint_positions: vec![0.0],
            ..Default::default()
        },
        "a joint name of 1 MB",
    );
    assert!(
        !r.success && r.message.len() < 4096 && r.message.contains("left out"),
        "1 MB joint name: {}",
        &r.message[..r.message.len().min(300)]
    );

    // The same client is still answered, and so is a new one.
    let r = call(&rt, &c, one_pair(&b, &a, 3), "the same client after the oversized requests");
    assert!(r.success && r.distances.pairs.len() == 3, "after: {} {}", r.success, r.message);
    let c2 = client(&mut peer, &rt);
    let r = first_call(&rt, &c2, Req { source: Req::SOURCE_CURRENT, ..Default::default() });
    assert!(r.success && r.distances.pairs.len() == monitored, "a new client: {} {}", r.success, r.message);

    // The log never got a name whole.
    node.assert_running("after the oversized requests");
    let stderr = node.stderr();
    let longest = stderr.lines().map(str::len).max().unwrap_or(0);
    assert!(longest < 8192, "the node logged a line of {longest} bytes");
    assert!(stderr.contains("request refused"), "the refusals are logged:\n{stderr}");
    node.interrupt_and_check_exit(Duration::from_secs(10));
}

fn wall_ns() -> i64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).expect("clock after 1970").as_nanos() as i64
}

/// Every link's pose at joint positions `q`, as transforms from the root link (a flat tree: the
/// node composes nothing, each pair needs two lookups), stamped `ns`.
fn link_tf(scene: &Scene, q: &[f64], ns: i64) -> TFMessage {
    let k = scene.kinematics().expect("kinematics");
    let root = k.root_link().to_string();
    let poses = k.forward(q).expect("forward kinematics");
    let transforms = poses
        .iter()
        .filter(|(name, _)| *name != root)
        .map(|(name, iso)| {
            let (t, r) = (iso.translation.vector, iso.rotation.quaternion());
            TransformStamped {
                header: Header { stamp: Time::from_nanos(ns), frame_id: root.clone() },
                child_frame_id: name.to_string(),
                transform: Transform {
                    translation: Vector3 { x: t.x, y: t.y, z: t.z },
                    rotation: link_distance_monitor::msgs::Quaternion { x: r.i, y: r.j, z: r.k, w: r.w },
                },
            }
        })
        .collect();
    TFMessage { transforms }
}

fn quantile_ms(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(((v.len() as f64 - 1.0) * q).round() as usize).copied().unwrap_or(f64::NAN)
}

/// The query service runs on the node's main loop, the one that turns `/tf` into distances.
/// This measures (prints, asserts no time) the /tf -> distances latency seen by a subscriber
/// without and with a flood of the largest requests the limits answer on loopback (300 pairs at
/// given joint positions, back to back from a second client), and checks that `/tf` keeps being
/// answered and every request gets its reply during the flood.
#[test]
fn query_flood_keeps_tf_answered() {
    let Some(_iso) = isolated("query_flood_keeps_tf_answered") else { return };
    if let Ok(mtu) = std::env::var("LDM_LO_MTU") {
        // An experiment on demand: loopback with an Ethernet-sized MTU, in this test's namespace.
        let st = std::process::Command::new("ip").args(["link", "set", "lo", "mtu", &mtu]).status().expect("run ip");
        assert!(st.success(), "ip link set lo mtu {mtu}");
    }
    let urdf = repo().join("robots/demo/demo_arm.urdf");
    let scene = Scene::load(Some(&urdf), &repo().join("config/demo_pairs.yaml")).expect("demo scene");
    let dof = scene.kinematics().expect("kinematics").joint_names().len();
    let mut node = demo_node();
    let ctx = ros_context();
    let mut peer = spinning_node(&ctx, "issue10_flood_peer");
    let qos =
        QosProfile::publisher_default().durability(Durability::Volatile).history(History::KeepLast { depth: 100 });
    let tf_t = peer.create_topic(&topic_name("/tf"), message_type("tf2_msgs/msg/TFMessage"), &qos).expect("tf topic");
    let d_t = peer
        .create_topic(
            &topic_name("/link_distance_monitor/distances"),
            message_type("link_distance_monitor/msg/PairDistanceArray"),
            &qos,
        )
        .expect("distances topic");
    let tf = peer.create_publisher::<TFMessage>(&tf_t, None).expect("tf publisher");
    let distances = peer.create_subscription::<PairDistanceArray>(&d_t, None).expect("distances subscription");
    wait_subscribers(&peer, &tf, 1, MATCH_TIMEOUT, "the peer's /tf publisher (the node's reader)");
    wait_publishers(&peer, &distances, 1, MATCH_TIMEOUT, "the peer's distances reader (the node's writer)");
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().expect("client runtime");
    let c = client(&mut peer, &rt);
    let all = first_call(&rt, &c, Req { source: Req::SOURCE_CURRENT, ..Default::default() });
    let (a, b) = (all.distances.pairs[0].body_a.clone(), all.distances.pairs[0].body_b.clone());
    // 280 pairs: about the largest request whose reply (~58 kB) fits one loopback datagram.
    let n_pairs: usize = std::env::var("LDM_FLOOD_PAIRS").map_or(280, |v| v.parse().expect("LDM_FLOOD_PAIRS"));
    let flood_req = Req {
        pairs_a: vec![a; n_pairs],
        pairs_b: vec![b; n_pairs],
        source: Req::SOURCE_JOINT_POSITIONS,
        joint_names: scene.kinematics().unwrap().joint_names().to_vec(),
        joint_positions: vec![0.1; dof],
        ..Default::default()
    };
    let r = match rt
        .block_on(async { tokio::time::timeout(REPLY_TIMEOUT, c.async_call_service(flood_req.clone())).await })
    {
        Ok(Ok(r)) => r,
        other => panic!(
            "one {n_pairs}-pair request ({} bytes of CDR): {other:?}\nnode stderr:\n{}",
            link_distance_monitor::bag::cdr::encode(&flood_req).len(),
            node.stderr()
        ),
    };
    assert!(
        r.success && r.distances.pairs.len() == n_pairs && r.distances.pairs.iter().all(|p| p.has_distance()),
        "{}",
        r.message
    );
    eprintln!(
        "query_flood_keeps_tf_answered: one {n_pairs}-pair request ({} bytes of CDR; reply {} bytes): compute_time {:.3} ms",
        link_distance_monitor::bag::cdr::encode(&flood_req).len(),
        link_distance_monitor::bag::cdr::encode(&r).len(),
        r.distances.compute_time * 1e3
    );

    // One phase: 300 /tf messages at 100 Hz; the latency of each answered one.
    let phase = |label: &str, distances: &ros2_client::Subscription<PairDistanceArray>| -> Vec<f64> {
        let mut sent = std::collections::HashMap::new();
        let mut latencies = Vec::new();
        for i in 0..300 {
            let q: Vec<f64> = (0..dof).map(|j| 0.3 * ((i as f64) * 0.05 + j as f64).sin()).collect();
            let ns = wall_ns();
            tf.publish(link_tf(&scene, &q, ns)).expect("publish /tf");
            sent.insert(ns, Instant::now());
            let next = Instant::now() + Duration::from_millis(10);
            while Instant::now() < next {
                while let Ok(Some((m, _))) = distances.take() {
                    let s = m.header.stamp.sec as i64 * 1_000_000_000 + m.header.stamp.nanosec as i64;
                    if let Some(t) = sent.get(&s) {
                        latencies.push(t.elapsed().as_secs_f64() * 1e3);
                    }
                }
                std::thread::sleep(Duration::from_millis(1));
            }
        }
        let n = latencies.len();
        eprintln!(
            "query_flood_keeps_tf_answered: {label}: {n} of 300 /tf messages answered, latency p50 {:.2} ms, p99 {:.2} ms, max {:.2} ms",
            quantile_ms(&mut latencies, 0.5),
            quantile_ms(&mut latencies, 0.99),
            quantile_ms(&mut latencies, 1.0)
        );
        latencies
    };
    let quiet = phase("no requests", &distances);
    assert!(!quiet.is_empty(), "no /tf message was answered without requests");

    // The flood: a second client on its own thread, requests back to back.
    let stop = Arc::new(AtomicBool::new(false));
    let answered = Arc::new(AtomicU64::new(0));
    let flood = {
        let (stop, answered, flood_req) = (stop.clone(), answered.clone(), flood_req.clone());
        std::thread::spawn(move || {
            let ctx = ros_context();
            let mut n = spinning_node(&ctx, "issue10_flood_client");
            let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().expect("flood runtime");
            let c = client(&mut n, &rt);
            let _ = first_call(&rt, &c, flood_req.clone());
            while !stop.load(Ordering::Relaxed) {
                let r = call(&rt, &c, flood_req.clone(), "a flood request");
                assert!(
                    r.success && r.distances.pairs.len() == flood_req.pairs_a.len(),
                    "flood request: {}",
                    r.message
                );
                answered.fetch_add(1, Ordering::Relaxed);
            }
        })
    };
    wait_for(Duration::from_secs(30), "the flood client's first answers", || {
        (answered.load(Ordering::Relaxed) >= 3).then_some(())
    });
    let before = answered.load(Ordering::Relaxed);
    let flooded = phase(&format!("{n_pairs}-pair requests back to back"), &distances);
    let during = answered.load(Ordering::Relaxed) - before;
    stop.store(true, Ordering::Relaxed);
    flood.join().expect("the flood client failed");
    eprintln!(
        "query_flood_keeps_tf_answered: {during} requests of {n_pairs} pairs answered during the flooded phase (3 s)"
    );
    assert!(during > 0, "no request was answered during the flooded phase");
    assert!(!flooded.is_empty(), "no /tf message was answered during the flood");
    node.interrupt_and_check_exit(Duration::from_secs(10));
    let stopped = node.stdout();
    eprintln!(
        "query_flood_keeps_tf_answered: {}",
        stopped.lines().find(|l| l.starts_with(STOPPED_PREFIX)).unwrap_or("")
    );
}

/// With an Ethernet-sized MTU (1500) on the test's loopback, every reply larger than ~1.4 kB
/// (RustDDS's datagram budget for that path) is fragmented, and RustDDS 0.15 never delivers a
/// fragmented service reply (docs/upstream/rustdds_fragmentation.md): the all-pairs query of
/// the demo (26 pairs, ~4.7 kB) got no reply at all, and the client none afterwards. Now the
/// node keeps replies within one datagram of its smallest path MTU and says so.
#[test]
fn bug_fragmented_service_reply_never_arrived() {
    let Some(_iso) = isolated("bug_fragmented_service_reply_never_arrived") else { return };
    let st = std::process::Command::new("ip").args(["link", "set", "lo", "mtu", "1500"]).status().expect("run ip");
    assert!(st.success(), "ip link set lo mtu 1500 (in the test's own network namespace)");
    let mut node = demo_node();
    let ctx = ros_context();
    let mut peer = spinning_node(&ctx, "issue10_mtu_client");
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().expect("client runtime");
    let c = client(&mut peer, &rt);
    // A pair both ends know (from the demo config), in one small reply.
    let small = first_call(&rt, &c, one_pair("base_link", "upper_arm", 1));
    assert!(small.success && small.distances.pairs.len() == 1, "one pair: {} {}", small.success, small.message);

    let r =
        call(&rt, &c, Req { source: Req::SOURCE_CURRENT, ..Default::default() }, "every monitored pair at MTU 1500");
    assert!(!r.success, "a reply larger than one datagram was sent");
    assert!(r.message.contains("the reply would be") && r.message.contains("at most 1200 bytes"), "{}", r.message);
    let r = call(&rt, &c, one_pair("upper_arm", "base_link", 3), "three pairs after the refusal");
    assert!(r.success && r.distances.pairs.len() == 3, "three pairs: {} {}", r.success, r.message);
    assert!(node.stderr().contains("replies of at most 1200 bytes (path MTU 1500)"), "{}", node.stderr());
    node.interrupt_and_check_exit(Duration::from_secs(10));
}
