//! The node's other inputs, over DDS with a Rust peer: the URDF from the latched
//! `/robot_description` topic (no `urdf_file`, and a copy of the demo config without `urdf:`), and poses from `/joint_states` through the URDF's
//! kinematics (`use_joint_states`). Distances are checked against the exhaustive oracle at the
//! poses forward kinematics gives; a bad URDF on the topic is refused and a good one still taken.
//! A DDS test: it re-runs itself in a private network namespace (tests/dds_support).

mod dds_support;

use std::time::Duration;

use dds_support::{
    demo_config_without_urdf, isolated, message_type, ros_context, spinning_node, take_within, topic_name,
    wait_publishers, wait_subscribers, NodeProcess,
};
use link_distance_monitor::geometry::{exhaustive_distance, ContactStatus};
use link_distance_monitor::msgs::{Header, JointState, PairDistance, PairDistanceArray, StringMsg, Time};
use link_distance_monitor::scene::Scene;
use ros2_client::qos::{Durability, History};
use ros2_client::QosProfile;

fn repo(p: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

#[test]
fn urdf_from_robot_description_and_poses_from_joint_states() {
    let Some(_iso) = isolated("urdf_from_robot_description_and_poses_from_joint_states") else { return };
    let scene =
        Scene::load(Some(&repo("robots/demo/demo_arm.urdf")), &repo("config/demo_pairs.yaml")).expect("demo scene");
    let k = scene.kinematics().expect("kinematics");

    let ctx = ros_context();
    let mut peer = spinning_node(&ctx, "inputs_peer");
    let latched =
        QosProfile::publisher_default().durability(Durability::TransientLocal).history(History::KeepLast { depth: 1 });
    let volatile =
        QosProfile::publisher_default().durability(Durability::Volatile).history(History::KeepLast { depth: 100 });
    let rd_topic =
        peer.create_topic(&topic_name("/robot_description"), message_type("std_msgs/msg/String"), &latched).unwrap();
    let js_topic =
        peer.create_topic(&topic_name("/joint_states"), message_type("sensor_msgs/msg/JointState"), &volatile).unwrap();
    let d_topic = peer
        .create_topic(
            &topic_name("/link_distance_monitor/distances"),
            message_type("link_distance_monitor/msg/PairDistanceArray"),
            &volatile,
        )
        .unwrap();
    let rd_pub = peer.create_publisher::<StringMsg>(&rd_topic, None).unwrap();
    let js_pub = peer.create_publisher::<JointState>(&js_topic, None).unwrap();
    let d_sub = peer.create_subscription::<PairDistanceArray>(&d_topic, None).unwrap();

    // A config without `urdf:`, which would come before the topic.
    let config = format!("config_file:={}", demo_config_without_urdf("urdf_from_robot_description").display());
    let mut node = NodeProcess::spawn(&[
        "node",
        "--ros-args",
        "-p",
        &config,
        "-p",
        "use_joint_states:=true",
        "-p",
        "max_pose_age:=0.0",
    ]);
    // A broken description first: the node must refuse it, say why, and wait for another.
    dds_support::wait_for(Duration::from_secs(30), "the node to wait for the URDF", || {
        node.stderr().contains("waiting for the URDF on /robot_description").then_some(())
    });
    wait_subscribers(&peer, &rd_pub, 1, Duration::from_secs(20), "/robot_description");
    rd_pub.publish(StringMsg { data: "<robot name='broken'><link name='a'/><joint".into() }).unwrap();
    dds_support::wait_for(Duration::from_secs(30), "the node to refuse the broken URDF", || {
        node.stderr().contains("the URDF on /robot_description is unusable").then_some(())
    });
    assert!(node.stderr().contains("malformed XML"), "the refusal does not say why: {}", node.stderr());
    // As robot_state_publisher sends it: mesh paths as package:// URIs (the config's
    // package_paths hold the demo_arm package); a relative path has no file to be relative to.
    let urdf = std::fs::read_to_string(repo("robots/demo/demo_arm.urdf"))
        .unwrap()
        .replace("filename=\"meshes/", "filename=\"package://demo_arm/meshes/");
    assert!(urdf.contains("package://demo_arm/meshes/"), "the demo URDF's mesh paths changed");
    rd_pub.publish(StringMsg { data: urdf }).unwrap();
    let ready = node.wait_ready(Duration::from_secs(30));
    assert!(ready.contains("robot \"demo_arm\""), "{ready}");
    wait_subscribers(&peer, &js_pub, 1, Duration::from_secs(20), "/joint_states");
    wait_publishers(&peer, &d_sub, 1, Duration::from_secs(20), "/link_distance_monitor/distances");

    for (step, q) in
        [vec![0.3, -0.4, 0.9, 0.2, 0.01, 0.012], vec![-1.1, 0.7, -0.5, 1.4, 0.0, 0.02]].into_iter().enumerate()
    {
        let q: Vec<f64> = q[..k.joint_names().len()].to_vec();
        let stamp = Time { sec: 100 + step as i32, nanosec: 0 };
        // Joint states as joint_state_publisher sends them, plus a joint of another robot
        // (ignored) — in reverse order, since names, not positions, say which joint is which.
        let mut names: Vec<String> = k.joint_names().to_vec();
        let mut positions = q.clone();
        names.reverse();
        positions.reverse();
        names.push("other_robot_joint".into());
        positions.push(3.0);
        js_pub
            .publish(JointState {
                header: Header { stamp, frame_id: String::new() },
                name: names,
                position: positions,
                ..Default::default()
            })
            .unwrap();
        let want_stamp = stamp.as_nanos();
        let msg = (0..50)
            .find_map(|_| {
                let m = take_within(&d_sub, Duration::from_secs(10), "a distance array after /joint_states")
                    .expect("decodes");
                (m.header.stamp.as_nanos() == want_stamp).then_some(m)
            })
            .unwrap_or_else(|| panic!("no distance array stamped {want_stamp} ns"));
        let poses = k.forward(&q).unwrap();
        assert_eq!(msg.pairs.len(), scene.pairs().len());
        for (i, p) in msg.pairs.iter().enumerate() {
            let sp = &scene.pairs()[i];
            let (pa, pb) = (scene.body_pose(sp.a, &poses).unwrap(), scene.body_pose(sp.b, &poses).unwrap());
            let o = exhaustive_distance(scene.hull(sp.a), &pa, scene.hull(sp.b), &pb);
            assert!(
                p.status <= PairDistance::STATUS_CONTAINED,
                "step {step} pair {}/{}: status {}",
                p.body_a,
                p.body_b,
                p.status
            );
            assert!(
                (p.distance - o.distance).abs() <= 1e-9,
                "step {step} pair {}/{}: {} vs oracle {}",
                p.body_a,
                p.body_b,
                p.distance,
                o.distance
            );
            if o.status == ContactStatus::Separated {
                assert_eq!(p.status, PairDistance::STATUS_SEPARATED, "step {step} pair {}/{}", p.body_a, p.body_b);
            }
        }
    }
    node.interrupt_and_check_exit(Duration::from_secs(10));
}

/// A URDF that does not parse (XML cut short).
const MALFORMED_URDF: &str = "<robot name='broken'><link name='a'/><joint";

/// The demo URDF as it would come on `/robot_description`. Mesh paths relative to the URDF file
/// would resolve against the config folder once the URDF is a string: they are given as
/// package:// URIs, as robot_state_publisher users do.
fn demo_urdf_as_published() -> String {
    std::fs::read_to_string(repo("robots/demo/demo_arm.urdf"))
        .unwrap()
        .replace("filename=\"meshes/", "filename=\"package://demo_arm/meshes/")
}

/// A peer that published `descriptions` on `/robot_description` (transient local, history as
/// long as the list), as a robot_state_publisher that has been up for a while has. They stay
/// latched while the value lives.
struct LatchedDescriptions {
    _publisher: ros2_client::Publisher<StringMsg>,
    _peer: ros2_client::Node,
    _ctx: ros2_client::Context,
}

fn latch_descriptions(descriptions: &[&str]) -> LatchedDescriptions {
    let ctx = ros_context();
    let mut peer = spinning_node(&ctx, "latched_peer");
    let latched = QosProfile::publisher_default()
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: descriptions.len() });
    let rd_topic =
        peer.create_topic(&topic_name("/robot_description"), message_type("std_msgs/msg/String"), &latched).unwrap();
    let publisher = peer.create_publisher::<StringMsg>(&rd_topic, None).unwrap();
    for d in descriptions {
        publisher.publish(StringMsg { data: d.to_string() }).unwrap();
    }
    LatchedDescriptions { _publisher: publisher, _peer: peer, _ctx: ctx }
}

#[test]
fn urdf_latched_before_the_node_starts() {
    let Some(_iso) = isolated("urdf_latched_before_the_node_starts") else { return };
    let _latched = latch_descriptions(&[&demo_urdf_as_published()]);
    let config = format!("config_file:={}", demo_config_without_urdf("urdf_latched_before_the_node_starts").display());
    let mut node = NodeProcess::spawn(&["node", "--ros-args", "-p", &config]);
    let ready = node.wait_ready(Duration::from_secs(30));
    assert!(ready.contains("robot \"demo_arm\""), "{ready}");
    node.interrupt_and_check_exit(Duration::from_secs(10));
}

/// Two descriptions latched before the node starts, the first malformed, the second good: the
/// node refuses the first with its reason and runs on the second.
#[test]
fn two_urdfs_latched_before_the_node_starts() {
    let Some(_iso) = isolated("two_urdfs_latched_before_the_node_starts") else { return };
    let _latched = latch_descriptions(&[MALFORMED_URDF, &demo_urdf_as_published()]);
    let config =
        format!("config_file:={}", demo_config_without_urdf("two_urdfs_latched_before_the_node_starts").display());
    let mut node = NodeProcess::spawn(&["node", "--ros-args", "-p", &config]);
    let ready = node.wait_ready(Duration::from_secs(30));
    assert!(ready.contains("robot \"demo_arm\""), "{ready}");
    assert!(node.stderr().contains("is unusable"), "the malformed description was not reported:\n{}", node.stderr());
    node.interrupt_and_check_exit(Duration::from_secs(10));
}

/// Only a malformed description latched: the node reports it, keeps reminding that it waits,
/// and still stops cleanly on SIGINT.
#[test]
fn only_a_malformed_urdf_latched_keeps_reminding() {
    let Some(_iso) = isolated("only_a_malformed_urdf_latched_keeps_reminding") else { return };
    let _latched = latch_descriptions(&[MALFORMED_URDF]);
    let config =
        format!("config_file:={}", demo_config_without_urdf("only_a_malformed_urdf_latched_keeps_reminding").display());
    let mut node = NodeProcess::spawn(&["node", "--ros-args", "-p", &config]);
    dds_support::wait_for(Duration::from_secs(12), "a reminder after the refusal", || {
        let e = node.stderr();
        let i = e.find("is unusable")?;
        e[i..].contains("still waiting for the URDF").then_some(())
    });
    node.interrupt_and_check_exit(Duration::from_secs(10));
}
