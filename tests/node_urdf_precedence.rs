//! Where the node takes its URDF from, in order: the `urdf_file` parameter, the pairs config's
//! `urdf:`, the `/robot_description` topic. Each source holds a different robot (the demo arm
//! with its `shoulder` link under another name), a description is latched on the topic in every
//! case, and the pair names the node publishes on `~/distances` say which one it loaded; the
//! start-up log and the ready line must name the same source.
//! A DDS test: it re-runs itself in a private network namespace (tests/dds_support).

mod dds_support;

use std::collections::BTreeSet;
use std::path::Path;
use std::time::Duration;

use dds_support::{
    demo_config_without_urdf, demo_urdf_text, isolated, message_type, node_scratch, ros_context, spinning_node,
    take_within, topic_name, wait_publishers, wait_subscribers, NodeProcess,
};
use link_distance_monitor::msgs::{Header, JointState, PairDistanceArray, StringMsg, Time};
use link_distance_monitor::scene::Scene;
use ros2_client::qos::{Durability, History};
use ros2_client::{Publisher, QosProfile, Subscription};

/// The name of the shoulder link in the description latched on `/robot_description`.
const TOPIC_SHOULDER: &str = "shoulder_topic";

/// A peer with a robot description latched on `/robot_description` (before the node starts, as
/// a robot_state_publisher that is already up), a `/joint_states` publisher and a
/// `~/distances` subscription.
struct Peer {
    js_pub: Publisher<JointState>,
    distances: Subscription<PairDistanceArray>,
    _rd_pub: Publisher<StringMsg>,
    node: ros2_client::Node,
    _ctx: ros2_client::Context,
}

fn peer() -> Peer {
    let ctx = ros_context();
    let mut node = spinning_node(&ctx, "precedence_peer");
    let latched =
        QosProfile::publisher_default().durability(Durability::TransientLocal).history(History::KeepLast { depth: 1 });
    let volatile =
        QosProfile::publisher_default().durability(Durability::Volatile).history(History::KeepLast { depth: 100 });
    let rd_t =
        node.create_topic(&topic_name("/robot_description"), message_type("std_msgs/msg/String"), &latched).unwrap();
    let js_t =
        node.create_topic(&topic_name("/joint_states"), message_type("sensor_msgs/msg/JointState"), &volatile).unwrap();
    let d_t = node
        .create_topic(
            &topic_name("/link_distance_monitor/distances"),
            message_type("link_distance_monitor/msg/PairDistanceArray"),
            &volatile,
        )
        .unwrap();
    let rd_pub = node.create_publisher::<StringMsg>(&rd_t, None).unwrap();
    rd_pub.publish(StringMsg { data: demo_urdf_text(Some(TOPIC_SHOULDER)) }).unwrap();
    let js_pub = node.create_publisher::<JointState>(&js_t, None).unwrap();
    let distances = node.create_subscription::<PairDistanceArray>(&d_t, None).unwrap();
    Peer { js_pub, distances, _rd_pub: rd_pub, node, _ctx: ctx }
}

/// The node with `params` (joint-state poses, no age limit), ready.
fn start(params: &[&str]) -> NodeProcess {
    let fixed = ["use_joint_states:=true", "max_pose_age:=0.0"];
    let args: Vec<&str> =
        ["node", "--ros-args"].into_iter().chain(params.iter().chain(&fixed).flat_map(|p| ["-p", *p])).collect();
    let mut node = NodeProcess::spawn(&args);
    node.wait_ready(Duration::from_secs(60));
    node
}

/// The body names of one distance array the node publishes after a joint state.
fn published_bodies(peer: &Peer) -> BTreeSet<String> {
    let scene = Scene::load(None, &dds_support::repo().join("config/demo_pairs.yaml")).expect("demo scene");
    let joints = scene.kinematics().expect("kinematics").joint_names().to_vec();
    wait_subscribers(&peer.node, &peer.js_pub, 1, Duration::from_secs(20), "/joint_states");
    wait_publishers(&peer.node, &peer.distances, 1, Duration::from_secs(20), "/link_distance_monitor/distances");
    let msg = JointState {
        header: Header { stamp: Time { sec: 100, nanosec: 0 }, frame_id: String::new() },
        position: vec![0.2; joints.len()],
        name: joints,
        ..Default::default()
    };
    peer.js_pub.publish(msg).unwrap();
    let a = take_within(&peer.distances, Duration::from_secs(20), "a distance array after /joint_states").unwrap();
    assert!(!a.pairs.is_empty(), "no pairs published");
    a.pairs.iter().flat_map(|p| [p.body_a.clone(), p.body_b.clone()]).collect()
}

/// The demo config's bodies with the shoulder link called `shoulder`.
fn demo_bodies_with_shoulder(shoulder: &str) -> BTreeSet<String> {
    let scene = Scene::load(None, &dds_support::repo().join("config/demo_pairs.yaml")).expect("demo scene");
    let names: BTreeSet<String> = scene
        .pairs()
        .iter()
        .flat_map(|p| [scene.body_name(p.a).plain().to_string(), scene.body_name(p.b).plain().to_string()])
        .collect();
    assert!(names.contains("shoulder"), "the demo config monitors no pair of the shoulder");
    names.into_iter().map(|n| if n == "shoulder" { shoulder.to_string() } else { n }).collect()
}

fn write_urdf(dir: &Path, shoulder: &str) -> String {
    let path = dir.join(format!("demo_{shoulder}.urdf"));
    std::fs::write(&path, demo_urdf_text(Some(shoulder))).unwrap();
    path.display().to_string()
}

#[test]
fn urdf_file_beats_the_configs_urdf_and_the_topic() {
    let Some(_iso) = isolated("urdf_file_beats_the_configs_urdf_and_the_topic") else { return };
    let urdf = write_urdf(&node_scratch("urdf_file_beats"), "shoulder_param");
    let peer = peer();
    // config/demo_pairs.yaml names robots/demo/demo_arm.urdf (shoulder called `shoulder`).
    let mut node = start(&[&format!("urdf_file:={urdf}"), "config_file:=config/demo_pairs.yaml"]);
    assert_eq!(published_bodies(&peer), demo_bodies_with_shoulder("shoulder_param"));
    let ready = node.wait_ready(Duration::from_secs(1));
    assert!(ready.ends_with("URDF from parameter urdf_file"), "{ready}");
    let e = node.stderr();
    assert!(e.contains(&format!("URDF from the urdf_file parameter: {urdf}")), "{e}");
    assert!(!e.contains("waiting for the URDF"), "{e}");
    node.interrupt_and_check_exit(Duration::from_secs(10));
}

#[test]
fn the_configs_urdf_beats_the_topic() {
    let Some(_iso) = isolated("the_configs_urdf_beats_the_topic") else { return };
    let peer = peer();
    let mut node = start(&["config_file:=config/demo_pairs.yaml"]);
    assert_eq!(published_bodies(&peer), demo_bodies_with_shoulder("shoulder"));
    let ready = node.wait_ready(Duration::from_secs(1));
    assert!(ready.ends_with("URDF from config urdf:"), "{ready}");
    let e = node.stderr();
    let want = "URDF from the urdf: of the config config/demo_pairs.yaml (urdf_file is empty): config/../robots/demo/demo_arm.urdf";
    assert!(e.contains(want), "missing {want:?} in:\n{e}");
    node.interrupt_and_check_exit(Duration::from_secs(10));
}

#[test]
fn the_topic_is_used_when_urdf_file_and_the_configs_urdf_are_empty() {
    let Some(_iso) = isolated("the_topic_is_used_when_urdf_file_and_the_configs_urdf_are_empty") else { return };
    let config = demo_config_without_urdf("topic_when_both_empty");
    let peer = peer();
    let mut node = start(&[&format!("config_file:={}", config.display())]);
    assert_eq!(published_bodies(&peer), demo_bodies_with_shoulder(TOPIC_SHOULDER));
    let ready = node.wait_ready(Duration::from_secs(1));
    assert!(ready.ends_with("URDF from topic /robot_description"), "{ready}");
    let e = node.stderr();
    for want in [
        "URDF from the topic /robot_description (urdf_file is empty and the config has no urdf:)".to_string(),
        format!(
            "no urdf_file parameter and no urdf: in {}: waiting for the URDF on /robot_description",
            config.display()
        ),
    ] {
        assert!(e.contains(&want), "missing {want:?} in:\n{e}");
    }
    node.interrupt_and_check_exit(Duration::from_secs(10));
}
