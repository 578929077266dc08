//! Issue 10, item 12, first question: does a message larger than one datagram (RustDDS sends
//! it as DATA_FRAG submessages) reach an independent DDS implementation intact, in both
//! directions? `PairDistanceArray`s of 10, 100, 1 000 and 6 000 pairs (about 1.9 kB to 1.1 MB of
//! CDR) go from a RustDDS writer (ros2-client, what the node uses) to the Cyclone DDS reader of
//! `tests/peers/cyclone_peer.py` (the DDS behind rmw_cyclonedds), from a Cyclone writer to a
//! RustDDS reader, and from RustDDS to RustDDS; every field of every pair is compared bitwise
//! with what was sent. They do (and so did 11 MB to Cyclone). What does not work is a sample
//! larger than the reader's socket receive buffer (~8 MB here) from a RustDDS writer: the
//! fragments lost in the burst are repaired at about 200 kB/s, so a 12 MB sample takes minutes
//! and the writer's later samples to that reader wait behind it (docs/upstream/
//! rustdds_fragmentation.md, report 2). And a fragmented sample that carries inline QoS (a
//! `related_sample_identity`, as every service reply does) is malformed on the wire (report 1;
//! the ignored `fragmented_sample_with_related_sample_identity_rust_to_cyclone` shows it): the
//! service keeps every reply within one datagram.
//!
//! Every test runs in its own network namespace (tests/dds_support, docs/testing_dds.md).

mod dds_support;

use std::time::Duration;

use dds_support::*;
use link_distance_monitor::msgs::{Header, PairDistance, PairDistanceArray, Point, RosMessage, Time, Vector3};
use ros2_client::qos::{Durability, History};
use ros2_client::{Node, QosProfile};
use serde_json::Value;

const MATCH_TIMEOUT: Duration = Duration::from_secs(20);
/// Generous: a large sample crosses loopback in milliseconds; the Python reader converts every
/// field of it to JSON.
const DATA_TIMEOUT: Duration = Duration::from_secs(60);
const DISTANCES: &str = "/link_distance_monitor/distances";
/// The sizes sent (pairs, ~186 bytes of CDR each): one datagram's worth is about 8 (~1 400
/// bytes); 6 000 pairs are ~1.1 MB, ~4 400 DATA_FRAG fragments of RustDDS's 256 bytes, just
/// above the query service's reply limit (`query::MAX_REPLY_BYTES`, 1 MiB). `LDM_FRAG_BYTES=
/// 8000000,12000000` sends arrays of about those sizes (bytes of CDR) instead (an experiment on
/// demand: see docs/upstream/rustdds_fragmentation.md for what happens beyond ~8 MB).
const SIZES: [usize; 4] = [10, 100, 1000, 6000];
const PROBE: &str = "sync_probe";

fn distances_qos() -> QosProfile {
    QosProfile::publisher_default().durability(Durability::Volatile).history(History::KeepLast { depth: 10 })
}

fn distances_topic(node: &Node) -> rustdds::Topic {
    node.create_topic(&topic_name(DISTANCES), message_type(PairDistanceArray::TYPE_NAME), &distances_qos())
        .expect("create topic")
}

/// An array of `n` distinct pairs: every float different (no two fragments carry the same
/// bytes, so a fragment put in the wrong place cannot go unnoticed), names of varying length.
fn big_array(n: usize, tag: &str) -> PairDistanceArray {
    let pairs = (0..n)
        .map(|i| {
            let f = i as f64;
            PairDistance {
                body_a: format!("{tag}_link_{i}"),
                body_b: format!("obstacle_{}", "x".repeat(i % 17)),
                body_a_is_obstacle: false,
                body_b_is_obstacle: i % 2 == 0,
                status: (i % 4) as u8,
                a_inside_b: false,
                exact: i % 3 != 0,
                exit: "global_minimum".into(),
                distance: 0.001 * f + 1.0 / 3.0,
                signed_distance: -0.002 * f - 1.0 / 7.0,
                point_a: Point { x: f, y: -f / 7.0, z: f * 1e-3 },
                point_b: Point { x: f + 0.5, y: f / 11.0, z: -f * 1e-4 },
                normal: Vector3 { x: 0.6, y: 0.0, z: -0.8 },
                approximation_error: 1e-6 * f,
                pose_age: 0.01 * f,
                polygon_distances: i as u32,
                projections: (i * 3) as u32,
                swap_iterations: (i % 5) as u32,
                descent_steps: (i % 7) as u32,
                warm_started: i % 2 == 1,
                distance_lower_bound: 1e-3 * f,
                jacobian_status: PairDistance::JACOBIAN_SMOOTH,
                jacobian: vec![0.1 * f, -f / 3.0, 1e-3 * f],
                distance_rate: -1e-4 * f,
            }
        })
        .collect();
    PairDistanceArray {
        header: Header {
            stamp: Time { sec: 1_700_000_000, nanosec: n as u32 },
            frame_id: format!("base_link_{tag}_{n}"),
        },
        pairs,
        closest_index: 0,
        compute_time: 1e-5 * n as f64,
        joint_names: vec!["j1".into(), "j2".into(), "j3".into()],
        joint_positions: vec![0.1, -0.2, n as f64],
        joint_velocities: vec![],
    }
}

fn is_probe(v: &Value) -> bool {
    v["header"]["frame_id"] == PROBE
}

/// RustDDS writer -> Cyclone reader: every size arrives, whole and bitwise equal.
#[test]
fn fragmented_distances_rust_to_cyclone() {
    let Some(_iso) = isolated("fragmented_distances_rust_to_cyclone") else { return };
    let mut peer = CyclonePeer::spawn(&["--sub", "distances=rt/link_distance_monitor/distances"]);
    let ctx = ros_context();
    let mut node = spinning_node(&ctx, "frag_talker");
    let t = distances_topic(&node);
    let publisher = node.create_publisher::<PairDistanceArray>(&t, Some(distances_qos())).expect("publisher");
    peer.wait_matched("distances", "sub", 1, MATCH_TIMEOUT);
    wait_subscribers(&node, &publisher, 1, MATCH_TIMEOUT, "the Rust distances publisher (Cyclone reader)");
    let probe =
        PairDistanceArray { header: Header { frame_id: PROBE.into(), ..Default::default() }, ..Default::default() };
    peer.sync_reader(&publisher, &probe, is_probe, MATCH_TIMEOUT);
    let per_pair = link_distance_monitor::bag::cdr::encode(&big_array(1000, "rust")).len() as f64 / 1000.0;
    let sizes: Vec<usize> = match std::env::var("LDM_FRAG_BYTES") {
        Ok(v) => v.split(',').map(|b| (b.parse::<f64>().unwrap() / per_pair) as usize).collect(),
        Err(_) => SIZES.to_vec(),
    };
    for (k, &n) in sizes.iter().enumerate() {
        let want = big_array(n, "rust");
        let bytes = link_distance_monitor::bag::cdr::encode(&want).len();
        eprintln!("sending {n} pairs, {bytes} bytes of CDR, {} fragments of 256 bytes", bytes.div_ceil(256));
        publisher.publish(want.clone()).expect("publish");
        let what = format!("the {n}-pair PairDistanceArray at the Cyclone reader");
        peer.wait_samples(DATA_TIMEOUT, &what, |s| s.iter().filter(|s| !is_probe(&s["data"])).count() > k);
        let got: Vec<PairDistanceArray> = peer
            .samples()
            .iter()
            .filter(|s| !is_probe(&s["data"]))
            .map(|s| pair_distance_array_from_json(&s["data"]))
            .collect();
        assert_eq!(got.len(), k + 1, "arrays read by Cyclone after the {n}-pair one");
        assert_pair_distance_arrays_equal(&got[k], &want);
        eprintln!("fragmented_distances_rust_to_cyclone: {n} pairs arrived intact");
    }
    let stderr = peer.stderr();
    assert!(!stderr.contains("malformed"), "the Cyclone peer reported malformed packets:\n{stderr}");
    peer.quit();
}

/// Cyclone writer -> RustDDS reader: every size arrives, whole and bitwise equal.
#[test]
fn fragmented_distances_cyclone_to_rust() {
    let Some(_iso) = isolated("fragmented_distances_cyclone_to_rust") else { return };
    let ctx = ros_context();
    let mut node = spinning_node(&ctx, "frag_listener");
    let t = distances_topic(&node);
    let sub = node.create_subscription::<PairDistanceArray>(&t, Some(distances_qos())).expect("subscription");
    let mut peer = CyclonePeer::spawn(&["--pub", "distances=rt/link_distance_monitor/distances"]);
    peer.wait_matched("distances", "pub", 1, MATCH_TIMEOUT);
    wait_publishers(&node, &sub, 1, MATCH_TIMEOUT, "the Rust distances subscription (Cyclone writer)");
    for &n in &SIZES {
        let want = big_array(n, "cyclone");
        peer.publish("distances", vec![pair_distance_array_to_json(&want)], Duration::ZERO);
        let got = take_within(&sub, DATA_TIMEOUT, &format!("the {n}-pair PairDistanceArray from Cyclone"))
            .unwrap_or_else(|e| panic!("the {n}-pair PairDistanceArray from Cyclone did not decode: {e}"));
        assert_pair_distance_arrays_equal(&got, &want);
        eprintln!("fragmented_distances_cyclone_to_rust: {n} pairs arrived intact");
    }
    peer.quit();
}

/// RustDDS writer -> RustDDS reader (two participants, as the node and a ros2-client peer):
/// every size arrives, whole and bitwise equal.
#[test]
fn fragmented_distances_rust_to_rust() {
    let Some(_iso) = isolated("fragmented_distances_rust_to_rust") else { return };
    let ctx_w = ros_context();
    // LDM_FRAG_RCVBUF: the reader's requested SO_RCVBUF in bytes (experiment on demand).
    let ctx_r = match std::env::var("LDM_FRAG_RCVBUF") {
        Ok(b) => ros_context_with_receive_buffer(b.parse().expect("LDM_FRAG_RCVBUF is a byte count")),
        Err(_) => ros_context(),
    };
    let mut talker = spinning_node(&ctx_w, "frag_rust_talker");
    let mut listener = spinning_node(&ctx_r, "frag_rust_listener");
    let tw = distances_topic(&talker);
    let tr = distances_topic(&listener);
    let publisher = talker.create_publisher::<PairDistanceArray>(&tw, Some(distances_qos())).expect("publisher");
    let sub = listener.create_subscription::<PairDistanceArray>(&tr, Some(distances_qos())).expect("subscription");
    wait_subscribers(&talker, &publisher, 1, MATCH_TIMEOUT, "the Rust distances publisher (Rust reader)");
    wait_publishers(&listener, &sub, 1, MATCH_TIMEOUT, "the Rust distances subscription (Rust writer)");
    let per_pair = link_distance_monitor::bag::cdr::encode(&big_array(1000, "r2r")).len() as f64 / 1000.0;
    let sizes: Vec<usize> = match std::env::var("LDM_FRAG_BYTES") {
        Ok(v) => v.split(',').map(|b| (b.parse::<f64>().unwrap() / per_pair) as usize).collect(),
        Err(_) => SIZES.to_vec(),
    };
    for &n in &sizes {
        let want = big_array(n, "r2r");
        let bytes = link_distance_monitor::bag::cdr::encode(&want).len();
        eprintln!("sending {n} pairs, {bytes} bytes of CDR, {} fragments of 256 bytes", bytes.div_ceil(256));
        let t0 = std::time::Instant::now();
        publisher.publish(want.clone()).expect("publish");
        let got = take_within(&sub, DATA_TIMEOUT, &format!("the {n}-pair PairDistanceArray at the Rust reader"))
            .unwrap_or_else(|e| panic!("the {n}-pair PairDistanceArray did not decode: {e}"));
        assert_pair_distance_arrays_equal(&got, &want);
        eprintln!("fragmented_distances_rust_to_rust: {n} pairs arrived intact after {:?}", t0.elapsed());
    }
}

/// A fragmented sample written with a `related_sample_identity` (as ros2-client writes every
/// service reply) from a plain RustDDS writer to the Cyclone reader. Fails with RustDDS 0.15.1:
/// `DataFrag::write_to` writes the inline QoS as a speedy `Option`, with a stray presence byte
/// before the parameter list, so Cyclone logs "malformed packet received from vendor 1.18 ...
/// parse:shortmsg" for every DATA_FRAG (the lines issue 10 saw) and never gets the sample; a
/// RustDDS reader drops it too (docs/upstream/rustdds_fragmentation.md, report 1). The node
/// works around it by keeping replies within one datagram. Run it on demand
/// (`-- --ignored`) to check a new RustDDS: when it passes, that limit can go.
#[test]
#[ignore = "fails on RustDDS 0.15.1 (upstream bug, docs/upstream/rustdds_fragmentation.md report 1); run with --ignored to check a newer RustDDS"]
fn fragmented_sample_with_related_sample_identity_rust_to_cyclone() {
    let Some(_iso) = isolated("fragmented_sample_with_related_sample_identity_rust_to_cyclone") else { return };
    use rustdds::policy::{Durability as DdsDurability, History as DdsHistory, Reliability};
    let mut peer = CyclonePeer::spawn(&["--sub", "distances=rt/link_distance_monitor/distances"]);
    assert_isolated("a RustDDS participant");
    let domain: u16 = std::env::var("ROS_DOMAIN_ID").expect("ROS_DOMAIN_ID").parse().expect("ROS_DOMAIN_ID");
    let dp = rustdds::DomainParticipantBuilder::new(domain)
        .with_only_networks([std::net::IpAddr::from([127, 0, 0, 1])])
        .build()
        .expect("participant");
    let qos = rustdds::QosPolicyBuilder::new()
        .reliability(Reliability::Reliable { max_blocking_time: rustdds::Duration::from_secs(1) })
        .durability(DdsDurability::Volatile)
        .history(DdsHistory::KeepLast { depth: 10 })
        .build();
    let topic = dp
        .create_topic(
            "rt/link_distance_monitor/distances".into(),
            "link_distance_monitor::msg::dds_::PairDistanceArray_".into(),
            &qos,
            rustdds::TopicKind::NoKey,
        )
        .expect("topic");
    let writer = dp
        .create_publisher(&qos)
        .unwrap()
        .create_datawriter_no_key_cdr::<PairDistanceArray>(&topic, None)
        .expect("writer");
    peer.wait_matched("distances", "sub", 1, MATCH_TIMEOUT);
    // Sync the volatile Cyclone reader (see CyclonePeer::sync_reader) with small probes.
    let probe =
        PairDistanceArray { header: Header { frame_id: PROBE.into(), ..Default::default() }, ..Default::default() };
    wait_for(MATCH_TIMEOUT, "two probes at the Cyclone reader", || {
        writer.write(probe.clone(), None).expect("write probe");
        peer.pump(Duration::from_millis(20));
        (peer.samples().iter().filter(|s| is_probe(&s["data"])).count() >= 2).then_some(())
    });
    let rsi = rustdds::SampleIdentity {
        writer_guid: rustdds::GUID::GUID_UNKNOWN,
        sequence_number: rustdds::SequenceNumber::new(1),
    };
    let options = || rustdds::WriteOptionsBuilder::new().related_sample_identity(rsi).build();
    for n in [10, 6000] {
        let want = big_array(n, "rsi");
        writer.write_with_options(want.clone(), options()).expect("write with related_sample_identity");
        let what = format!("the {n}-pair array written with a related_sample_identity at the Cyclone reader");
        let frame = want.header.frame_id.clone();
        peer.wait_samples(Duration::from_secs(20), &what, |s| {
            s.iter().any(|s| s["data"]["header"]["frame_id"] == frame.as_str())
        });
        let got = peer
            .samples()
            .iter()
            .find(|s| s["data"]["header"]["frame_id"] == frame.as_str())
            .map(|s| pair_distance_array_from_json(&s["data"]))
            .unwrap();
        assert_pair_distance_arrays_equal(&got, &want);
        eprintln!("fragmented_sample_with_related_sample_identity_rust_to_cyclone: {n} pairs arrived intact");
    }
    let stderr = peer.stderr();
    assert!(
        !stderr.contains("malformed"),
        "the Cyclone peer reported malformed packets:\n{}",
        &stderr[..stderr.len().min(2000)]
    );
    peer.quit();
}
