//! Self-test of the DDS harness, independent of the node: CDR interop of our message types
//! between RustDDS (ros2-client, what the node uses) and Eclipse Cyclone DDS (the Python peer,
//! tests/peers/cyclone_peer.py) in both directions, the garbage injector the node's fault test
//! relies on, and the network isolation itself. Every test runs in its own network namespace
//! (see tests/dds_support/ and docs/testing_dds.md).

mod dds_support;

use std::time::Duration;

use dds_support::*;
use link_distance_monitor::msgs::{
    Header, PairDistance, PairDistanceArray, Point, Quaternion, RosMessage, TFMessage, Time, Transform,
    TransformStamped, Vector3,
};
use ros2_client::{
    qos::{Durability, History},
    Node, QosProfile,
};
use serde_json::{json, Value};

const MATCH_TIMEOUT: Duration = Duration::from_secs(20);
const DATA_TIMEOUT: Duration = Duration::from_secs(10);

fn tf_qos() -> QosProfile {
    QosProfile::publisher_default().durability(Durability::Volatile).history(History::KeepLast { depth: 100 })
}

fn distances_qos() -> QosProfile {
    QosProfile::publisher_default().durability(Durability::Volatile).history(History::KeepLast { depth: 10 })
}

fn topic(node: &Node, name: &str, type_name: &str, qos: &QosProfile) -> rustdds::Topic {
    node.create_topic(&topic_name(name), message_type(type_name), qos).expect("create topic")
}

/// A TF message that exercises the encoding: many transforms, non-ASCII and empty strings,
/// negative seconds, -0.0, subnormal and huge floats, values with no short decimal form.
fn tricky_tf() -> TFMessage {
    let mut transforms = Vec::new();
    for i in 0..40 {
        let f = i as f64;
        transforms.push(TransformStamped {
            header: Header {
                stamp: Time { sec: 1_700_000_000 + i, nanosec: 999_999_999 - i as u32 * 7 },
                frame_id: if i % 3 == 0 { "base_link".into() } else { format!("frame_{i}_ünïcödé") },
            },
            child_frame_id: if i == 5 { String::new() } else { format!("child/{i}") },
            transform: Transform {
                translation: Vector3 { x: 0.1 * f, y: -1.0 / 3.0 * f, z: 1e300 / (f + 1.0) },
                rotation: Quaternion { x: -0.0, y: 5e-324, z: (f * 0.7).sin(), w: (f * 0.7).cos() },
            },
        });
    }
    transforms.push(TransformStamped {
        header: Header { stamp: Time { sec: -5, nanosec: 0 }, frame_id: "neg".into() },
        child_frame_id: "x".repeat(300),
        transform: Transform::default(),
    });
    TFMessage { transforms }
}

fn assert_tf_equal(got: &TFMessage, want: &TFMessage) {
    assert_eq!(got.transforms.len(), want.transforms.len(), "number of transforms");
    for (i, (g, w)) in got.transforms.iter().zip(&want.transforms).enumerate() {
        assert_eq!(g.header, w.header, "transform {i}: header");
        assert_eq!(g.child_frame_id, w.child_frame_id, "transform {i}: child_frame_id");
        let (gt, wt) = (&g.transform, &w.transform);
        let gv = [
            gt.translation.x,
            gt.translation.y,
            gt.translation.z,
            gt.rotation.x,
            gt.rotation.y,
            gt.rotation.z,
            gt.rotation.w,
        ];
        let wv = [
            wt.translation.x,
            wt.translation.y,
            wt.translation.z,
            wt.rotation.x,
            wt.rotation.y,
            wt.rotation.z,
            wt.rotation.w,
        ];
        for (k, (a, b)) in gv.iter().zip(wv).enumerate() {
            assert!(
                same_f64(*a, b),
                "transform {i}: float #{k}: {a:e} vs {b:e} (bits {:x} vs {:x})",
                a.to_bits(),
                b.to_bits()
            );
        }
    }
}

/// The same message as the peer's compact TF input (stamp, parent, child, xyz, quaternion).
fn tf_to_peer_input(m: &TFMessage) -> Value {
    json!({"transforms": m.transforms.iter().map(|t| json!({
        "stamp": {"sec": t.header.stamp.sec, "nanosec": t.header.stamp.nanosec},
        "parent": t.header.frame_id,
        "child": t.child_frame_id,
        "xyz": [f64_to_json(t.transform.translation.x), f64_to_json(t.transform.translation.y), f64_to_json(t.transform.translation.z)],
        "quaternion": [f64_to_json(t.transform.rotation.x), f64_to_json(t.transform.rotation.y), f64_to_json(t.transform.rotation.z), f64_to_json(t.transform.rotation.w)],
    })).collect::<Vec<_>>()})
}

fn tf_from_peer_json(v: &Value) -> TFMessage {
    tf_message_from_json(v)
}

/// A PairDistanceArray with every status, NaN fields as the node sends them, extreme integers.
fn tricky_distances() -> PairDistanceArray {
    let mut pairs = Vec::new();
    for (i, status) in (0..=PairDistance::STATUS_NOT_COMPUTED).enumerate() {
        let f = i as f64;
        let computed = status <= PairDistance::STATUS_CONTAINED;
        let nan_or = |x: f64| if computed { x } else { f64::NAN };
        pairs.push(PairDistance {
            body_a: format!("link_{i}"),
            body_b: if i % 2 == 0 { "table".into() } else { "ünï_body".into() },
            body_a_is_obstacle: false,
            body_b_is_obstacle: i % 2 == 0,
            status,
            a_inside_b: status == PairDistance::STATUS_CONTAINED,
            exact: computed,
            exit: PairDistance::status_name(status).into(),
            distance: nan_or(0.1 * f + 1.0 / 3.0),
            // Negative for the penetrating statuses, as the node sends them.
            signed_distance: nan_or(if status >= PairDistance::STATUS_OVERLAPPING {
                -1e-3 * f - 1e-300
            } else {
                0.1 * f + 1.0 / 3.0
            }),
            point_a: Point { x: nan_or(-f), y: nan_or(1e-310), z: nan_or(-0.0) },
            point_b: Point { x: nan_or(f * 1e10), y: nan_or(2.5), z: nan_or(7.0 / 9.0) },
            normal: Vector3 { x: nan_or(0.6), y: nan_or(0.0), z: nan_or(-0.8) },
            approximation_error: 0.001 * f,
            pose_age: 0.25 + f,
            polygon_distances: u32::MAX - i as u32,
            projections: i as u32 * 1000,
            swap_iterations: 7,
            descent_steps: 0,
            warm_started: i % 3 == 0,
            distance_lower_bound: nan_or(0.5 * f),
            jacobian_status: if computed { PairDistance::JACOBIAN_SMOOTH } else { PairDistance::JACOBIAN_NONE },
            // Empty, one entry, and rows with NaN, subnormal and huge entries.
            jacobian: if computed { vec![0.25 * f, -1e-310, f64::NAN, 1e300][..i.min(4)].to_vec() } else { vec![] },
            distance_rate: nan_or(-0.125 * f),
        });
    }
    PairDistanceArray {
        header: Header { stamp: Time { sec: 1_712_345_678, nanosec: 123_456_789 }, frame_id: "base_link".into() },
        pairs,
        closest_index: 2,
        compute_time: 1.5e-5,
        joint_names: vec!["j1".into(), "ğripper_jöint".into(), String::new()],
        joint_positions: vec![0.5, f64::NAN, -3.0e-9],
        joint_velocities: vec![],
    }
}

#[test]
fn isolation_only_loopback() {
    let Some(iso) = isolated("isolation_only_loopback") else { return };
    assert_eq!(sys_class_net_interfaces(), ["lo"], "/sys/class/net inside the test");
    assert_eq!(proc_net_interfaces(), ["lo"], "/proc/self/net/dev inside the test");
    assert!(in_isolated_netns());
    // No IPv4 route at all (the loopback routes live in the local table, not shown here), and no
    // IPv6 route except via lo: nothing can be sent anywhere but loopback.
    let v4 = std::fs::read_to_string("/proc/self/net/route").expect("/proc/self/net/route");
    assert_eq!(v4.lines().count(), 1, "IPv4 routes inside the test namespace:\n{v4}");
    let v6 = std::fs::read_to_string("/proc/self/net/ipv6_route").unwrap_or_default();
    for l in v6.lines() {
        assert_eq!(l.split_whitespace().last(), Some("lo"), "IPv6 route not via lo: {l}");
    }
    assert_eq!(iso.domain, domain_for("isolation_only_loopback"));
    assert!((1..=200).contains(&iso.domain));
    assert_eq!(std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE").unwrap(), "LOCALHOST");
    assert!(cyclone_config().is_file(), "missing {}", cyclone_config().display());
    let xml = std::fs::read_to_string(cyclone_config()).unwrap();
    assert!(xml.contains("<AllowMulticast>false</AllowMulticast>") && xml.contains(r#"address="127.0.0.1""#), "{xml}");
}

#[test]
fn dds_helpers_refuse_outside_a_namespace() {
    // Runs un-isolated on purpose and starts nothing: the guard that every DDS helper calls
    // first must refuse here (so a test that forgot `isolated` fails instead of leaking).
    if std::env::var_os("LDM_DDS_ISOLATED").is_some() {
        panic!("this test must run in the parent, not in an isolated child");
    }
    let r = std::panic::catch_unwind(|| assert_isolated("a test participant"));
    let msg = r.expect_err("assert_isolated accepted an un-isolated process");
    let msg = msg.downcast_ref::<String>().cloned().unwrap_or_default();
    assert!(msg.contains("call dds_support::isolated"), "{msg}");
}

/// A Rust `/tf` publisher (node `node_name`) matched with a Cyclone reader that is in sync.
struct TfToCyclone {
    peer: CyclonePeer,
    publisher: ros2_client::Publisher<TFMessage>,
    _node: Node,
    _ctx: ros2_client::Context,
}

fn tf_to_cyclone(node_name: &str) -> TfToCyclone {
    let mut peer = CyclonePeer::spawn(&["--sub", "tf=rt/tf"]);
    let ctx = ros_context();
    let mut node = spinning_node(&ctx, node_name);
    let t = topic(&node, "/tf", TFMessage::TYPE_NAME, &tf_qos());
    let publisher = node.create_publisher::<TFMessage>(&t, Some(tf_qos())).expect("publisher");
    peer.wait_matched("tf", "sub", 1, MATCH_TIMEOUT);
    wait_subscribers(&node, &publisher, 1, MATCH_TIMEOUT, "the Rust /tf publisher (Cyclone reader)");
    peer.sync_reader(&publisher, &tf_probe(), is_tf_probe, MATCH_TIMEOUT);
    TfToCyclone { peer, publisher, _node: node, _ctx: ctx }
}

/// The TF samples Cyclone read, sync probes left out.
fn tf_read_by_cyclone(samples: &[Value]) -> Vec<TFMessage> {
    samples.iter().filter(|s| !is_tf_probe(&s["data"])).map(|s| tf_from_peer_json(&s["data"])).collect()
}

#[test]
fn rust_tf_to_cyclone() {
    let Some(_iso) = isolated("rust_tf_to_cyclone") else { return };
    // Binds every field: a `..` pattern would drop the node and its context here.
    let TfToCyclone { mut peer, publisher, _node, _ctx } = tf_to_cyclone("smoke_tf_talker");
    let sent = [tricky_tf(), TFMessage::default(), tricky_tf()];
    for m in &sent {
        publisher.publish(m.clone()).expect("publish");
    }
    peer.wait_samples(DATA_TIMEOUT, "3 TF samples at the Cyclone reader", |s| tf_read_by_cyclone(s).len() >= 3);
    let got = tf_read_by_cyclone(peer.samples());
    assert_eq!(got.len(), 3, "samples read by Cyclone");
    for (g, w) in got.iter().zip(&sent) {
        assert_tf_equal(g, w);
    }
    peer.quit();
}

/// Once the Cyclone reader is in sync, a burst of 50 samples (half the history depth of `/tf`
/// at both ends, so KEEP_LAST may not drop any) written as fast as the writer takes them arrives
/// complete and in order: RustDDS batches them, and Cyclone repairs any loss through the
/// heartbeats. (Before sync a burst loses samples: see `CyclonePeer::sync_reader`.)
#[test]
fn rust_burst_to_cyclone_after_sync() {
    let Some(_iso) = isolated("rust_burst_to_cyclone_after_sync") else { return };
    // Binds every field: a `..` pattern would drop the node and its context here.
    let TfToCyclone { mut peer, publisher, _node, _ctx } = tf_to_cyclone("smoke_burst_talker");
    let n = 50;
    for i in 0..n {
        let t = TransformStamped { child_frame_id: format!("burst/{i}"), ..Default::default() };
        publisher.publish(TFMessage { transforms: vec![t] }).expect("publish");
    }
    let burst = |s: &[Value]| -> Vec<String> {
        tf_read_by_cyclone(s).into_iter().map(|m| m.transforms[0].child_frame_id.clone()).collect()
    };
    peer.wait_samples(DATA_TIMEOUT, &format!("{n} burst samples at the Cyclone reader"), |s| burst(s).len() >= n);
    let got = burst(peer.samples());
    let want: Vec<String> = (0..n).map(|i| format!("burst/{i}")).collect();
    assert_eq!(got, want, "the burst as Cyclone read it");
    peer.quit();
}

/// Child frame of the probes that bring a Cyclone reader into sync (`CyclonePeer::sync_reader`).
const PROBE: &str = "sync_probe";

fn tf_probe() -> TFMessage {
    TFMessage { transforms: vec![TransformStamped { child_frame_id: PROBE.into(), ..Default::default() }] }
}

fn is_tf_probe(v: &Value) -> bool {
    v["transforms"][0]["child_frame_id"] == PROBE
}

#[test]
fn cyclone_tf_to_rust() {
    let Some(_iso) = isolated("cyclone_tf_to_rust") else { return };
    let ctx = ros_context();
    let mut node = spinning_node(&ctx, "smoke_tf_listener");
    let t = topic(&node, "/tf", TFMessage::TYPE_NAME, &tf_qos());
    let sub = node.create_subscription::<TFMessage>(&t, Some(tf_qos())).expect("subscription");
    let mut peer = CyclonePeer::spawn(&["--pub", "tf=rt/tf"]);
    peer.wait_matched("tf", "pub", 1, MATCH_TIMEOUT);
    wait_publishers(&node, &sub, 1, MATCH_TIMEOUT, "the Rust /tf subscription (Cyclone writer)");
    let want = tricky_tf();
    let sent = peer.publish("tf", vec![tf_to_peer_input(&want), json!({"transforms": []})], Duration::ZERO);
    // What the peer says it sent is the message we asked for.
    assert_tf_equal(&tf_from_peer_json(&sent[0]), &want);
    let first = take_within(&sub, DATA_TIMEOUT, "the first TF sample from Cyclone").expect("decode the TF sample");
    assert_tf_equal(&first, &want);
    let second = take_within(&sub, DATA_TIMEOUT, "the second TF sample from Cyclone").expect("decode the TF sample");
    assert_eq!(second, TFMessage::default());
    peer.quit();
}

#[test]
fn cyclone_pair_distance_array_to_rust() {
    let Some(_iso) = isolated("cyclone_pair_distance_array_to_rust") else { return };
    let ctx = ros_context();
    let mut node = spinning_node(&ctx, "smoke_distances_listener");
    let t = topic(&node, "/link_distance_monitor/distances", PairDistanceArray::TYPE_NAME, &distances_qos());
    let sub = node.create_subscription::<PairDistanceArray>(&t, Some(distances_qos())).expect("subscription");
    let mut peer = CyclonePeer::spawn(&["--pub", "distances=rt/link_distance_monitor/distances"]);
    peer.wait_matched("distances", "pub", 1, MATCH_TIMEOUT);
    wait_publishers(&node, &sub, 1, MATCH_TIMEOUT, "the Rust distances subscription (Cyclone writer)");
    let want = tricky_distances();
    let empty = PairDistanceArray { closest_index: -1, ..Default::default() };
    let sent = peer.publish(
        "distances",
        vec![pair_distance_array_to_json(&want), pair_distance_array_to_json(&empty)],
        Duration::ZERO,
    );
    assert_pair_distance_arrays_equal(&pair_distance_array_from_json(&sent[0]), &want);
    let got = take_within(&sub, DATA_TIMEOUT, "the PairDistanceArray from Cyclone").expect("decode PairDistanceArray");
    assert_pair_distance_arrays_equal(&got, &want);
    let got =
        take_within(&sub, DATA_TIMEOUT, "the empty PairDistanceArray from Cyclone").expect("decode PairDistanceArray");
    assert_pair_distance_arrays_equal(&got, &empty);
    peer.quit();
}

#[test]
fn rust_pair_distance_array_to_cyclone() {
    let Some(_iso) = isolated("rust_pair_distance_array_to_cyclone") else { return };
    let mut peer = CyclonePeer::spawn(&["--sub", "distances=rt/link_distance_monitor/distances"]);
    let ctx = ros_context();
    let mut node = spinning_node(&ctx, "smoke_distances_talker");
    let t = topic(&node, "/link_distance_monitor/distances", PairDistanceArray::TYPE_NAME, &distances_qos());
    let publisher = node.create_publisher::<PairDistanceArray>(&t, Some(distances_qos())).expect("publisher");
    peer.wait_matched("distances", "sub", 1, MATCH_TIMEOUT);
    wait_subscribers(&node, &publisher, 1, MATCH_TIMEOUT, "the Rust distances publisher (Cyclone reader)");
    let probe =
        PairDistanceArray { header: Header { frame_id: PROBE.into(), ..Default::default() }, ..Default::default() };
    let is_probe = |v: &Value| v["header"]["frame_id"] == PROBE;
    peer.sync_reader(&publisher, &probe, is_probe, MATCH_TIMEOUT);
    let want = tricky_distances();
    publisher.publish(want.clone()).expect("publish");
    peer.wait_samples(DATA_TIMEOUT, "the PairDistanceArray at the Cyclone reader", |s| {
        s.iter().any(|s| !is_probe(&s["data"]))
    });
    let got: Vec<PairDistanceArray> = peer
        .samples()
        .iter()
        .filter(|s| !is_probe(&s["data"]))
        .map(|s| pair_distance_array_from_json(&s["data"]))
        .collect();
    assert_pair_distance_arrays_equal(&got[0], &want);
    peer.quit();
}

#[test]
fn cyclone_garbage_reaches_a_rust_reader_as_a_decode_error() {
    // The node's fault test publishes undecodable bytes under TFMessage's type name; this checks
    // the injector: RustDDS matches the garbage writer, the bytes arrive and fail to decode, and
    // the reader then still decodes a valid sample.
    let Some(_iso) = isolated("cyclone_garbage_reaches_a_rust_reader_as_a_decode_error") else { return };
    let ctx = ros_context();
    let mut node = spinning_node(&ctx, "smoke_garbage_listener");
    let t = topic(&node, "/tf", TFMessage::TYPE_NAME, &tf_qos());
    let sub = node.create_subscription::<TFMessage>(&t, Some(tf_qos())).expect("subscription");
    let mut peer = CyclonePeer::spawn(&["--pub", "garbage_tf=rt/tf", "--pub", "tf=rt/tf"]);
    peer.wait_matched("garbage_tf", "pub", 1, MATCH_TIMEOUT);
    peer.wait_matched("tf", "pub", 1, MATCH_TIMEOUT);
    wait_publishers(&node, &sub, 2, MATCH_TIMEOUT, "the Rust /tf subscription (Cyclone garbage and TF writers)");
    // A sequence length of 2^32-1 with 60 bytes behind it.
    peer.publish("garbage_tf", vec![json!({"hex": format!("ffffffff{}", "ab".repeat(60))})], Duration::ZERO);
    peer.wait_acked("garbage_tf", DATA_TIMEOUT);
    let r = take_within(&sub, DATA_TIMEOUT, "the garbage sample at the Rust reader");
    assert!(r.is_err(), "garbage decoded as a TFMessage: {r:?}");
    let valid = TFMessage {
        transforms: vec![TransformStamped {
            header: Header { stamp: Time { sec: 10, nanosec: 20 }, frame_id: "base_link".into() },
            child_frame_id: "shoulder".into(),
            transform: Transform::default(),
        }],
    };
    peer.publish("tf", vec![tf_to_peer_input(&valid)], Duration::ZERO);
    let got =
        take_within(&sub, DATA_TIMEOUT, "the valid TF sample after the garbage").expect("decode TF after garbage");
    assert_tf_equal(&got, &valid);
    peer.quit();
}
